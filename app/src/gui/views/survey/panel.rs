//! The surveying side panel: the survey file, its floors (add a plan, calibrate the scale, set the origin),
//! tagging (a spot and a dwell, or a walk; progress and live counts; accept or discard), the selected
//! fingerprint (move, delete), the beacons (label, place on the plan, add one heard but not listed) and the
//! coverage heatmap.

use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::{Change, Edit, SurveyBeacon};

use crate::gui::Command;
use crate::gui::session::data::BeaconTable;
use crate::gui::settings::Settings;
use crate::gui::theme::Palette;
use crate::gui::views::survey::document::Document;
use crate::gui::views::survey::plan::{ClickMode, PlanPanel};
use crate::gui::views::survey::tagging::{Kind, Tagging};

/// What the panel keeps between frames: text being typed.
#[derive(Debug, Default)]
pub struct SurveyPanel {
    /// A beacon's label being edited: its index and the text.
    label_edit: Option<(usize, String)>,
    /// Typed coordinates for the selected fingerprint, and which one they were for.
    move_to: (f64, f64),
    move_for: Option<usize>,
}

/// What the panel shows besides the survey.
pub struct Context<'a> {
    pub doc: &'a Document,
    pub plan: &'a mut PlanPanel,
    pub settings: &'a mut Settings,
    pub tag_spot: &'a mut Option<(f64, f64)>,
    pub tagging: Option<&'a Tagging>,
    pub table: &'a BeaconTable,
    pub now_s: f64,
    pub capturing: bool,
}

impl SurveyPanel {
    /// Drops text typed for an item by index (after an undo or redo).
    pub fn forget(&mut self) {
        self.label_edit = None;
        self.move_for = None;
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, cx: Context<'_>, commands: &mut Vec<Command>) {
        let Context { doc, plan, settings, tag_spot, tagging, table, now_s, capturing } = cx;
        let palette = Palette::of(ui);
        ui.heading(doc.title());
        let floors = doc.survey.floors.len();
        ui.label(format!(
            "{} fingerprints, {} beacons, {floors} floors",
            doc.survey.fingerprints.len(),
            doc.survey.beacons.len()
        ));
        ui.horizontal(|ui| {
            if ui.button("New").clicked() {
                commands.push(Command::NewSurvey);
            }
            if ui.button("Open...").clicked() {
                commands.push(Command::ChooseOpenSurvey);
            }
            if ui.button("Save").on_hover_text("Ctrl+S").clicked() {
                commands.push(Command::SaveSurvey);
            }
            if ui.button("Save as...").on_hover_text("Ctrl+Shift+S").clicked() {
                commands.push(Command::ChooseSaveSurveyAs);
            }
        });
        ui.separator();

        egui::CollapsingHeader::new("Floors").default_open(true).show(ui, |ui| {
            Self::floors_ui(ui, doc, plan, commands);
        });
        egui::CollapsingHeader::new("Tag").default_open(true).show(ui, |ui| {
            Self::tag_ui(ui, doc, plan, settings, tag_spot, tagging, now_s, capturing, commands);
        });
        if let Some(i) = plan.selected.filter(|&i| i < doc.survey.fingerprints.len()) {
            egui::CollapsingHeader::new("Selected fingerprint").default_open(true).show(ui, |ui| {
                self.selected_ui(ui, doc, plan, i, commands);
            });
        }
        egui::CollapsingHeader::new("Beacons").default_open(true).show(ui, |ui| {
            self.beacons_ui(ui, doc, plan, table, commands);
        });
        egui::CollapsingHeader::new("Coverage").default_open(true).show(ui, |ui| {
            let name = |b: Option<BeaconId>| b.map_or_else(|| "off".to_owned(), |b| b.to_string());
            egui::ComboBox::from_label("Heatmap").selected_text(name(plan.heat_beacon)).show_ui(ui, |ui| {
                ui.selectable_value(&mut plan.heat_beacon, None, "off");
                for b in &doc.survey.beacons {
                    let text = if b.label.is_empty() { b.id.to_string() } else { format!("{} {}", b.id, b.label) };
                    ui.selectable_value(&mut plan.heat_beacon, Some(b.id), text);
                }
            });
            ui.add(egui::Slider::new(&mut plan.sparse_m, 0.2..=5.0).text("sparse beyond, m"));
            if let (Some(_), Some(((lo, hi), sparse))) = (plan.heat_beacon, plan.heat_legend()) {
                ui.label(format!("Strength {lo:.0} to {hi:.0} dBFS (dark to bright)"));
                ui.label(
                    egui::RichText::new(format!("{:.0} % of the floor is sparse (grey)", 100.0 * sparse))
                        .color(palette.dim),
                );
            }
        });
    }

    fn floors_ui(ui: &mut egui::Ui, doc: &Document, plan: &mut PlanPanel, commands: &mut Vec<Command>) {
        let current = plan.current_floor(doc).map(|(i, f)| (i, f.clone()));
        let name = current.as_ref().map_or_else(|| "none".to_owned(), |(_, f)| f.name.clone());
        egui::ComboBox::from_label("Floor").selected_text(name).show_ui(ui, |ui| {
            for f in &doc.survey.floors {
                if ui.selectable_label(f.id == plan.floor, &f.name).clicked() {
                    plan.show_floor(&f.id);
                }
            }
        });
        if ui.button("Add a floor from a plan...").on_hover_text("A PNG or JPEG image").clicked() {
            commands.push(Command::ChooseFloorPlan);
        }
        let Some((index, floor)) = current else { return };
        if let Some(e) = plan.plan_error(&floor) {
            ui.colored_label(Palette::of(ui).warning, e);
        }
        let t = floor.plan_from_floor;
        ui.label(format!(
            "Scale {:.2} px/m, origin at pixel ({:.0}, {:.0})",
            t.scale_px_per_m, t.origin_px.0, t.origin_px.1
        ));
        ui.horizontal(|ui| {
            if ui.button("Calibrate scale").on_hover_text(ClickMode::Calibrate.hint()).clicked() {
                plan.calibration.a_px = None;
                plan.calibration.b_px = None;
                plan.mode = ClickMode::Calibrate;
            }
            if ui.button("Set origin").on_hover_text(ClickMode::Origin.hint()).clicked() {
                plan.mode = ClickMode::Origin;
            }
        });
        let c = &mut plan.calibration;
        if c.a_px.is_some() || plan.mode == ClickMode::Calibrate {
            let show = |p: Option<(f64, f64)>| {
                p.map_or_else(|| "click on the plan".to_owned(), |p| format!("pixel ({:.1}, {:.1})", p.0, p.1))
            };
            ui.label(format!("A: {}", show(c.a_px)));
            ui.label(format!("B: {}", show(c.b_px)));
            ui.horizontal(|ui| {
                let label = ui.label("A to B is");
                let distance = egui::DragValue::new(&mut c.distance_m).range(0.001..=10_000.0).speed(0.05).suffix(" m");
                ui.add(distance).labelled_by(label.id);
                if let Some(new) = c.apply(&t) {
                    if ui.button("Apply").clicked() {
                        let f = lumisurvey_core::survey::Floor { plan_from_floor: new, ..floor.clone() };
                        commands.push(Command::Edit(Edit::replace_floor(&doc.survey, "calibrate the scale", index, f)));
                        *c = crate::gui::views::survey::plan::Calibration {
                            distance_m: c.distance_m,
                            ..Default::default()
                        };
                    }
                }
            });
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn tag_ui(
        ui: &mut egui::Ui,
        doc: &Document,
        plan: &mut PlanPanel,
        settings: &mut Settings,
        tag_spot: &mut Option<(f64, f64)>,
        tagging: Option<&Tagging>,
        now_s: f64,
        capturing: bool,
        commands: &mut Vec<Command>,
    ) {
        let palette = Palette::of(ui);
        ui.horizontal(|ui| {
            let mut spot = tag_spot.unwrap_or_default();
            let label = ui.label("Spot x");
            let x = ui.add(egui::DragValue::new(&mut spot.0).speed(0.05).suffix(" m")).labelled_by(label.id);
            let label = ui.label("Spot y");
            let y = ui.add(egui::DragValue::new(&mut spot.1).speed(0.05).suffix(" m")).labelled_by(label.id);
            if x.changed() || y.changed() {
                *tag_spot = Some(spot);
            }
            if ui.button("Pick on plan").on_hover_text(ClickMode::Tag.hint()).clicked() {
                plan.mode = ClickMode::Tag;
            }
        });
        ui.add(egui::Slider::new(&mut settings.dwell_s, 0.5..=30.0).text("dwell, s"));
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut settings.walk_step_m, 0.1..=5.0).text("walk: a fingerprint every, m"));
        });
        let has_floor = plan.current_floor(doc).is_some();
        match tagging {
            None => {
                ui.horizontal(|ui| {
                    let ready = tag_spot.is_some() && capturing && has_floor;
                    let why = if !capturing {
                        "Start a capture first"
                    } else if !has_floor {
                        "Add a floor first"
                    } else {
                        "Set the spot first"
                    };
                    let tag = ui.add_enabled(ready, egui::Button::new("Tag here")).on_disabled_hover_text(why);
                    if tag.clicked() {
                        commands.push(Command::StartTag);
                    }
                    let walk = ui.add_enabled(ready, egui::Button::new("Start walk here")).on_disabled_hover_text(why);
                    if walk.on_hover_text("Walk at a steady pace to the end, then click it").clicked() {
                        commands.push(Command::StartWalk);
                    }
                });
            }
            Some(t) => {
                match (&t.kind, t.progress(now_s)) {
                    (Kind::Dwell { .. }, Some(p)) if !t.is_done() => {
                        ui.add(
                            egui::ProgressBar::new(p).show_percentage().text(format!("listening {:.0} %", 100.0 * p)),
                        );
                    }
                    (Kind::Walk { .. }, _) if !t.is_done() => {
                        ui.label(format!("Walking for {:.1} s.", (now_s - t.start_s).max(0.0)));
                        ui.horizontal(|ui| {
                            if ui.button("End walk on plan").on_hover_text(ClickMode::WalkEnd.hint()).clicked() {
                                plan.mode = ClickMode::WalkEnd;
                            }
                            if let Some((x, y)) = *tag_spot {
                                if ui.button("End walk at the spot").clicked() {
                                    commands.push(Command::EndWalk(x, y));
                                }
                            }
                        });
                    }
                    _ => {}
                }
                egui::Grid::new("tag counts").striped(true).show(ui, |ui| {
                    ui.strong("beacon");
                    ui.strong("good");
                    ui.strong("failed");
                    ui.strong("mean");
                    ui.end_row();
                    let heard = t.tally.heard();
                    for (id, ok, bad) in t.tally.counts() {
                        ui.label(id.to_string());
                        ui.label(ok.to_string());
                        ui.label(bad.to_string());
                        let mean = heard
                            .iter()
                            .find(|h| h.id == id)
                            .map_or_else(String::new, |h| format!("{:.1} dBFS", h.mean_dbfs));
                        ui.label(mean);
                        ui.end_row();
                    }
                });
                if t.tally.counts().next().is_none() {
                    ui.colored_label(palette.dim, "No frame yet.");
                }
                ui.horizontal(|ui| {
                    let n = if t.is_done() { t.fingerprints(0.0, "", "").len() } else { 0 };
                    let accept = ui.add_enabled(n > 0, egui::Button::new(format!("Accept ({n})")));
                    if accept.on_disabled_hover_text("Nothing heard yet, or still listening").clicked() {
                        commands.push(Command::AcceptTag);
                    }
                    if ui.button("Discard").clicked() {
                        commands.push(Command::DiscardTag);
                    }
                });
            }
        }
    }

    fn selected_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        plan: &mut PlanPanel,
        i: usize,
        commands: &mut Vec<Command>,
    ) {
        let f = &doc.survey.fingerprints[i];
        if self.move_for != Some(i) {
            self.move_to = (f.x_m, f.y_m);
            self.move_for = Some(i);
        }
        ui.label(format!("#{i} at ({:.2}, {:.2}) m, floor {}, {} s, {}", f.x_m, f.y_m, f.floor, f.dwell_s, f.time));
        for h in &f.heard {
            ui.label(format!(
                "  {}: {:.1} dBFS ± {:.1}, {} good, {} failed",
                h.id, h.mean_dbfs, h.std_db, h.frames_ok, h.frames_bad
            ));
        }
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(&mut self.move_to.0).speed(0.05).prefix("x ").suffix(" m"));
            ui.add(egui::DragValue::new(&mut self.move_to.1).speed(0.05).prefix("y ").suffix(" m"));
            if ui.button("Move").clicked() {
                let moved =
                    lumisurvey_core::survey::Fingerprint { x_m: self.move_to.0, y_m: self.move_to.1, ..f.clone() };
                commands.push(Command::Edit(Edit::replace_fingerprint(&doc.survey, "move a fingerprint", i, moved)));
            }
        });
        ui.horizontal(|ui| {
            if ui.button("Move on plan").on_hover_text(ClickMode::MoveSelected.hint()).clicked() {
                plan.mode = ClickMode::MoveSelected;
            }
            if ui.button("Delete").on_hover_text("Delete key").clicked() {
                commands.push(Command::Edit(Edit::remove_fingerprints(&doc.survey, "delete a fingerprint", &[i])));
                plan.selected = None;
            }
        });
    }

    fn beacons_ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &Document,
        plan: &mut PlanPanel,
        table: &BeaconTable,
        commands: &mut Vec<Command>,
    ) {
        egui::Grid::new("survey beacons").striped(true).show(ui, |ui| {
            ui.strong("ID");
            ui.strong("label");
            ui.strong("position");
            ui.end_row();
            for (i, b) in doc.survey.beacons.iter().enumerate() {
                let rate = b.rate_hz.map_or_else(String::new, |r| format!(", {r:.0} Hz"));
                let id_label = ui.label(b.id.to_string()).on_hover_text(format!("{}{rate}", b.mode));
                let editing = self.label_edit.as_ref().is_some_and(|(j, _)| *j == i);
                let mut text = if editing {
                    self.label_edit.as_ref().map(|e| e.1.clone()).unwrap_or_default()
                } else {
                    b.label.clone()
                };
                // A grid cell offers a text field only last frame's column width: size it outright.
                let field = egui::TextEdit::singleline(&mut text).id_salt(("label", i));
                let edit = ui.add_sized([110.0, ui.spacing().interact_size.y], field);
                let edit = edit.labelled_by(id_label.id);
                if edit.changed() || (edit.has_focus() && !editing) {
                    self.label_edit = Some((i, text.clone()));
                }
                if edit.lost_focus() && editing {
                    self.label_edit = None;
                    if text != b.label {
                        let after = SurveyBeacon { label: text, ..b.clone() };
                        commands.push(Command::Edit(Edit::replace_beacon(
                            &doc.survey,
                            &format!("label {}", b.id),
                            i,
                            after,
                        )));
                    }
                }
                let position = b
                    .position_m
                    .map_or_else(|| "not placed".to_owned(), |(x, y, z)| format!("({x:.1}, {y:.1}, {z:.1})"));
                ui.horizontal(|ui| {
                    ui.label(position);
                    if ui.small_button("Place").on_hover_text("Click on the plan where it is").clicked() {
                        plan.mode = ClickMode::PlaceBeacon(i);
                    }
                });
                ui.end_row();
            }
        });
        let unknown: Vec<BeaconId> = table.rows.keys().copied().filter(|id| doc.survey.beacon(*id).is_none()).collect();
        if !unknown.is_empty() {
            ui.label("Heard, but not in the survey:");
            for id in unknown {
                ui.horizontal(|ui| {
                    ui.label(id.to_string());
                    if ui.button(format!("Add {id}")).clicked() {
                        let mut beacon = SurveyBeacon::new(id);
                        beacon.rate_hz = table.rows.get(&id).map(|r| r.chip_rate_hz).filter(|r| *r > 0.0);
                        let index = doc.survey.beacons.len();
                        let change = Change::Beacon { index, before: None, after: Some(beacon) };
                        commands.push(Command::Edit(Edit::new(format!("add beacon {id}"), vec![change])));
                    }
                });
            }
        }
    }
}
