//! The surveying side panel: the survey file, its floors (add a plan, calibrate the scale, set the origin),
//! tagging (a spot and a dwell, or a walk; progress and live counts; accept or discard), the selected
//! fingerprint (move, delete), the beacons (label, place on the plan, add one heard but not listed) and the
//! coverage heatmap. A finished tag's fingerprints are shown with what their neighbours make doubtful.

use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::{Change, Edit, Floor, SurveyBeacon};

use super::document::Document;
use super::plan::{CALIBRATE_PROMPT, Calibration, ClickMode, PlanView};
use super::tagging::{Kind, Pending, Tagging};
use super::{SurveyAction, SurveyCommand};
use crate::gui::actions::Action;
use crate::gui::context::Context;
use crate::gui::session::data::BeaconTable;
use crate::gui::theme::Palette;
use crate::words::{count, position_m};

/// What the panel keeps between frames: text being typed.
#[derive(Debug, Default)]
pub struct SurveyPanel {
    /// A beacon's label being edited: its index and the text.
    label_edit: Option<(usize, String)>,
    /// Typed coordinates for the selected fingerprint, and which one they were for.
    move_to: (f64, f64),
    move_for: Option<usize>,
}

/// The survey view's parts the panel shows and edits.
#[derive(Debug)]
pub struct Parts<'a> {
    pub doc: &'a Document,
    pub plan: &'a mut PlanView,
    pub tag_spot: &'a mut Option<(f64, f64)>,
    pub tagging: Option<&'a Tagging>,
    pub pending: Option<&'a Pending>,
}

fn hover(action: SurveyAction) -> String {
    Action::Survey(action).hover_text()
}

impl SurveyPanel {
    /// Drops text typed for an item by index (after an undo or redo).
    pub fn forget(&mut self) {
        self.label_edit = None;
        self.move_for = None;
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, mut parts: Parts<'_>, cx: &mut Context<'_>) {
        let doc = parts.doc;
        file_ui(ui, doc, cx);
        progress_ui(ui, doc, parts.plan);
        ui.separator();
        egui::CollapsingHeader::new("Floors").default_open(true).show(ui, |ui| {
            floors_ui(ui, doc, parts.plan, cx);
        });
        egui::CollapsingHeader::new("Tag").default_open(true).show(ui, |ui| {
            tag_ui(ui, &mut parts, cx);
        });
        if let Some(i) = parts.plan.selected.filter(|&i| i < doc.survey.fingerprints.len()) {
            egui::CollapsingHeader::new("Selected fingerprint").default_open(true).show(ui, |ui| {
                self.selected_ui(ui, doc, parts.plan, i, cx);
            });
        }
        egui::CollapsingHeader::new("Beacons").default_open(true).show(ui, |ui| {
            self.beacons_ui(ui, doc, parts.plan, cx);
            heard_not_listed_ui(ui, doc, cx.session.table(), cx);
        });
        egui::CollapsingHeader::new("Coverage").default_open(true).show(ui, |ui| {
            coverage_ui(ui, doc, parts.plan);
        });
    }

    fn selected_ui(&mut self, ui: &mut egui::Ui, doc: &Document, plan: &mut PlanView, i: usize, cx: &mut Context<'_>) {
        let f = &doc.survey.fingerprints[i];
        if self.move_for != Some(i) {
            self.move_to = (f.x_m, f.y_m);
            self.move_for = Some(i);
        }
        let when = if f.time.is_empty() { String::new() } else { format!(", {}", f.time) };
        ui.label(format!("#{i} at {}, floor {}, {:.1} s{when}", position_m((f.x_m, f.y_m)), f.floor, f.dwell_s));
        for h in &f.heard {
            ui.label(format!(
                "  {}: {:.1} dBFS ± {:.1}, {} good, {} failed",
                h.id, h.mean_dbfs, h.std_db, h.frames_ok, h.frames_bad
            ));
        }
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(&mut self.move_to.0).speed(0.05).fixed_decimals(2).prefix("x ").suffix(" m"));
            ui.add(egui::DragValue::new(&mut self.move_to.1).speed(0.05).fixed_decimals(2).prefix("y ").suffix(" m"));
            if ui.button("Move").clicked() {
                cx.out.ask(SurveyCommand::MoveFingerprint { index: i, to_m: self.move_to });
            }
        });
        ui.horizontal(|ui| {
            if ui.button("Move on plan").on_hover_text(ClickMode::MoveSelected.hint()).clicked() {
                plan.mode = ClickMode::MoveSelected;
            }
            if ui.button("Delete").on_hover_text(hover(SurveyAction::DeleteSelected)).clicked() {
                cx.out.ask(SurveyCommand::DeleteSelected);
            }
        });
    }

    fn beacons_ui(&mut self, ui: &mut egui::Ui, doc: &Document, plan: &mut PlanView, cx: &mut Context<'_>) {
        egui::Grid::new("survey beacons").striped(true).show(ui, |ui| {
            ui.strong("ID");
            ui.strong("label");
            ui.strong("position");
            ui.end_row();
            for (i, b) in doc.survey.beacons.iter().enumerate() {
                let rate = b.rate_hz.map_or_else(String::new, |r| format!(", {r:.0} Hz"));
                let id_label = ui.label(b.id.to_string()).on_hover_text(format!("{}{rate}", b.mode));
                if let Some(label) = self.label_ui(ui, i, b, id_label.id) {
                    let edit = Edit::replace_beacon(&doc.survey, &format!("label {}", b.id), i, label);
                    cx.out.ask(SurveyCommand::Edit(edit));
                }
                let position = b
                    .position_m
                    .map_or_else(|| "not placed".to_owned(), |(x, y, z)| format!("({x:.2}, {y:.2}, {z:.2}) m"));
                ui.horizontal(|ui| {
                    ui.label(position);
                    if ui.small_button("Place").on_hover_text("Click on the plan where it is").clicked() {
                        plan.mode = ClickMode::PlaceBeacon(i);
                    }
                });
                ui.end_row();
            }
        });
    }

    /// Beacon `i`'s label field; the beacon relabelled once the typing is done.
    fn label_ui(&mut self, ui: &mut egui::Ui, i: usize, b: &SurveyBeacon, id: egui::Id) -> Option<SurveyBeacon> {
        let editing = self.label_edit.as_ref().is_some_and(|(j, _)| *j == i);
        let mut text =
            if editing { self.label_edit.as_ref().map(|e| e.1.clone()).unwrap_or_default() } else { b.label.clone() };
        // A grid cell offers a text field only last frame's column width: size it outright.
        let field = egui::TextEdit::singleline(&mut text).id_salt(("label", i));
        let edit = ui.add_sized([110.0, ui.spacing().interact_size.y], field).labelled_by(id);
        if edit.changed() || (edit.has_focus() && !editing) {
            self.label_edit = Some((i, text.clone()));
        }
        if edit.lost_focus() && editing {
            self.label_edit = None;
            if text != b.label {
                return Some(SurveyBeacon { label: text, ..b.clone() });
            }
        }
        None
    }
}

/// The file's name and size, and its buttons.
fn file_ui(ui: &mut egui::Ui, doc: &Document, cx: &mut Context<'_>) {
    ui.heading(doc.title());
    let s = &doc.survey;
    ui.label(format!(
        "{}, {}, {}",
        count(s.fingerprints.len(), "fingerprint", "fingerprints"),
        count(s.beacons.len(), "beacon", "beacons"),
        count(s.floors.len(), "floor", "floors")
    ));
    ui.horizontal(|ui| {
        if ui.button("New").on_hover_text(hover(SurveyAction::NewSurvey)).clicked() {
            cx.out.ask(SurveyCommand::New);
        }
        if ui.button("Open...").on_hover_text(hover(SurveyAction::OpenSurvey)).clicked() {
            cx.out.ask(SurveyCommand::ChooseOpen);
        }
        if ui.button("Save").on_hover_text(hover(SurveyAction::SaveSurvey)).clicked() {
            cx.out.ask(SurveyCommand::Save);
        }
        if ui.button("Save as...").on_hover_text(hover(SurveyAction::SaveSurveyAs)).clicked() {
            cx.out.ask(SurveyCommand::ChooseSaveAs);
        }
    });
}

fn floors_ui(ui: &mut egui::Ui, doc: &Document, plan: &mut PlanView, cx: &mut Context<'_>) {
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
        cx.out.ask(SurveyCommand::ChooseFloorPlan);
    }
    let Some((index, floor)) = current else { return };
    if let Some(e) = plan.plan_error(&floor) {
        ui.colored_label(Palette::of(ui).warning, e);
    }
    let t = floor.plan_from_floor;
    let guess = if plan.needs_calibration(&floor.id) { " (a guess)" } else { "" };
    ui.label(format!(
        "Scale {:.2} px/m{guess}, origin at pixel ({:.0}, {:.0})",
        t.scale_px_per_m, t.origin_px.0, t.origin_px.1
    ));
    if plan.needs_calibration(&floor.id) {
        ui.colored_label(Palette::of(ui).warning, CALIBRATE_PROMPT);
    }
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
    if (plan.calibration.a_px.is_some() || plan.mode == ClickMode::Calibrate)
        && calibration_ui(ui, doc, (index, &floor), &mut plan.calibration, cx)
    {
        plan.calibrated(&floor.id);
    }
}

/// The two picked points and the distance between them (at first, what the scale makes it); Apply sets the
/// floor's scale. True once applied.
fn calibration_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    (index, floor): (usize, &Floor),
    c: &mut Calibration,
    cx: &mut Context<'_>,
) -> bool {
    let mut applied = false;
    let show = |p: Option<(f64, f64)>| {
        p.map_or_else(|| "click on the plan".to_owned(), |p| format!("pixel ({:.1}, {:.1})", p.0, p.1))
    };
    ui.label(format!("A: {}", show(c.a_px)));
    ui.label(format!("B: {}", show(c.b_px)));
    ui.horizontal(|ui| {
        let label = ui.label("A to B is");
        let distance =
            egui::DragValue::new(&mut c.distance_m).range(0.001..=10_000.0).speed(0.01).max_decimals(2).suffix(" m");
        ui.add(distance).labelled_by(label.id);
        if let Some(new) = c.apply(&floor.plan_from_floor) {
            if ui.button("Apply").clicked() {
                let f = Floor { plan_from_floor: new, ..floor.clone() };
                cx.out.ask(SurveyCommand::Edit(Edit::replace_floor(&doc.survey, "calibrate the scale", index, f)));
                *c = Calibration { distance_m: c.distance_m, ..Default::default() };
                applied = true;
            }
        }
    });
    applied
}

/// The spot, the dwell and the walk's step; then the tag's start, or the tag in progress.
fn tag_ui(ui: &mut egui::Ui, parts: &mut Parts<'_>, cx: &mut Context<'_>) {
    ui.horizontal(|ui| {
        let mut spot = parts.tag_spot.unwrap_or_default();
        let label = ui.label("Spot x");
        let x =
            ui.add(egui::DragValue::new(&mut spot.0).speed(0.05).fixed_decimals(2).suffix(" m")).labelled_by(label.id);
        let label = ui.label("Spot y");
        let y =
            ui.add(egui::DragValue::new(&mut spot.1).speed(0.05).fixed_decimals(2).suffix(" m")).labelled_by(label.id);
        if x.changed() || y.changed() {
            *parts.tag_spot = Some(spot);
        }
        if ui.button("Pick on plan").on_hover_text(hover(SurveyAction::PickSpot)).clicked() {
            parts.plan.mode = ClickMode::Tag;
        }
    });
    ui.add(egui::Slider::new(&mut cx.settings.dwell_s, 0.5..=30.0).text("dwell, s"));
    ui.horizontal(|ui| {
        ui.add(egui::Slider::new(&mut cx.settings.walk_step_m, 0.1..=5.0).text("walk: a fingerprint every, m"));
    });
    match parts.tagging {
        None => start_tag_ui(ui, parts, cx),
        Some(t) => {
            tag_progress_ui(ui, t, parts, cx);
            tag_counts_ui(ui, t);
            if let Some(pending) = parts.pending {
                doubts_ui(ui, pending);
            }
            ui.horizontal(|ui| {
                let n = parts.pending.map_or(0, |p| p.fingerprints.len());
                let accept = ui.add_enabled(n > 0, egui::Button::new(format!("Accept ({n})")));
                let accept = accept.on_hover_text(hover(SurveyAction::AcceptTag));
                if accept.on_disabled_hover_text("Nothing heard yet, or still listening").clicked() {
                    cx.out.ask(SurveyCommand::AcceptTag);
                }
                if ui.button("Discard").on_hover_text(hover(SurveyAction::DiscardTag)).clicked() {
                    cx.out.ask(SurveyCommand::DiscardTag);
                }
            });
        }
    }
}

fn start_tag_ui(ui: &mut egui::Ui, parts: &Parts<'_>, cx: &mut Context<'_>) {
    let capturing = cx.session.is_capturing();
    let has_floor = parts.plan.current_floor(parts.doc).is_some();
    ui.horizontal(|ui| {
        let ready = parts.tag_spot.is_some() && capturing && has_floor;
        let why = if !capturing {
            "Start a capture first"
        } else if !has_floor {
            "Add a floor first"
        } else {
            "Set the spot first"
        };
        let tag = ui.add_enabled(ready, egui::Button::new("Tag here")).on_hover_text(hover(SurveyAction::StartTag));
        if tag.on_disabled_hover_text(why).clicked() {
            cx.out.ask(SurveyCommand::StartTag);
        }
        let walk = ui.add_enabled(ready, egui::Button::new("Start walk here")).on_disabled_hover_text(why);
        if walk.on_hover_text("Walk at a steady pace to the end, then click it").clicked() {
            cx.out.ask(SurveyCommand::StartWalk);
        }
    });
}

/// A dwell's progress, or the walk's time and its end buttons.
fn tag_progress_ui(ui: &mut egui::Ui, t: &Tagging, parts: &mut Parts<'_>, cx: &mut Context<'_>) {
    let now_s = cx.session.now_s();
    match (&t.kind, t.progress(now_s)) {
        (Kind::Dwell { .. }, Some(p)) if !t.is_done() => {
            ui.add(egui::ProgressBar::new(p).show_percentage().text(format!("listening {:.0} %", 100.0 * p)));
        }
        (Kind::Walk { .. }, _) if !t.is_done() => {
            ui.label(format!("Walking for {:.1} s.", (now_s - t.start_s).max(0.0)));
            ui.horizontal(|ui| {
                if ui.button("End walk on plan").on_hover_text(ClickMode::WalkEnd.hint()).clicked() {
                    parts.plan.mode = ClickMode::WalkEnd;
                }
                if let Some((x, y)) = *parts.tag_spot {
                    if ui.button("End walk at the spot").clicked() {
                        cx.out.ask(SurveyCommand::EndWalk(x, y));
                    }
                }
            });
        }
        _ => {}
    }
}

/// Frames good and failed so far, and the mean level, a beacon a row.
fn tag_counts_ui(ui: &mut egui::Ui, t: &Tagging) {
    egui::Grid::new("tag counts").striped(true).show(ui, |ui| {
        for title in ["beacon", "good", "failed", "mean"] {
            ui.strong(title);
        }
        ui.end_row();
        let heard = t.tally.heard();
        for (id, ok, bad) in t.tally.counts() {
            ui.label(id.to_string());
            ui.label(ok.to_string());
            ui.label(bad.to_string());
            let mean =
                heard.iter().find(|h| h.id == id).map_or_else(String::new, |h| format!("{:.1} dBFS", h.mean_dbfs));
            ui.label(mean);
            ui.end_row();
        }
    });
    if t.tally.counts().next().is_none() {
        ui.colored_label(Palette::of(ui).dim, "No frame yet.");
    }
}

/// The finished tag's fingerprints that their neighbours make doubtful, and why, in the warning colour; they
/// can still be accepted.
fn doubts_ui(ui: &mut egui::Ui, pending: &Pending) {
    let warning = Palette::of(ui).warning;
    let walk = pending.fingerprints.len() > 1;
    for (i, f, doubts) in pending.doubted() {
        let which = if walk { format!("Point {} of the walk", i + 1) } else { "This tag".to_owned() };
        for d in doubts {
            ui.colored_label(warning, format!("{which} at {} {d}.", position_m((f.x_m, f.y_m))));
        }
    }
    if pending.doubted().next().is_some() {
        ui.label(
            egui::RichText::new("Check the receiver and the spot; accept if it is right.").color(Palette::of(ui).dim),
        );
    }
}

/// The survey's progress: the points tagged, and the share of the floor shown that has a fingerprint within the
/// sparse distance (from the heatmap's grid, when one is drawn).
fn progress_ui(ui: &mut egui::Ui, doc: &Document, plan: &PlanView) {
    let tagged = count(doc.survey.fingerprints.len(), "point tagged", "points tagged");
    let covered = plan.covered_fraction().map_or_else(String::new, |covered| {
        format!(" · {:.0} % of floor {} covered at {} m spacing", 100.0 * covered, plan.floor, spacing(plan.sparse_m))
    });
    ui.label(format!("{tagged}{covered}"));
}

/// A spacing as people write it: "1", "0.5", "1.25".
fn spacing(m: f64) -> String {
    let s = format!("{m:.2}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// The beacons heard that the survey does not list, each with a button that adds it.
fn heard_not_listed_ui(ui: &mut egui::Ui, doc: &Document, table: &BeaconTable, cx: &mut Context<'_>) {
    let unknown: Vec<BeaconId> = table.rows.keys().copied().filter(|id| doc.survey.beacon(*id).is_none()).collect();
    if unknown.is_empty() {
        return;
    }
    ui.label("Heard, but not in the survey:");
    for id in unknown {
        ui.horizontal(|ui| {
            ui.label(id.to_string());
            if ui.button(format!("Add {id}")).clicked() {
                let mut beacon = SurveyBeacon::new(id);
                beacon.rate_hz = table.rows.get(&id).map(|r| r.chip_rate_hz).filter(|r| *r > 0.0);
                let index = doc.survey.beacons.len();
                let change = Change::Beacon { index, before: None, after: Some(beacon) };
                cx.out.ask(SurveyCommand::Edit(Edit::new(format!("add beacon {id}"), vec![change])));
            }
        });
    }
}

/// Which beacon's strength the plan shows, what counts as sparse, and the legend.
fn coverage_ui(ui: &mut egui::Ui, doc: &Document, plan: &mut PlanView) {
    let name = |b: Option<BeaconId>| b.map_or_else(|| "off".to_owned(), |b| b.to_string());
    egui::ComboBox::from_label("Heatmap").selected_text(name(plan.heat_beacon)).show_ui(ui, |ui| {
        ui.selectable_value(&mut plan.heat_beacon, None, "off");
        for b in &doc.survey.beacons {
            let text = if b.label.is_empty() { b.id.to_string() } else { format!("{} {}", b.id, b.label) };
            ui.selectable_value(&mut plan.heat_beacon, Some(b.id), text);
        }
    });
    ui.add(egui::Slider::new(&mut plan.sparse_m, 0.2..=5.0).text("sparse beyond, m"));
    if plan.heat_beacon.is_none() {
        return;
    }
    match plan.heat_legend() {
        Some(((lo, hi), sparse)) => {
            ui.label(format!("Strength {lo:.0} to {hi:.0} dBFS (dark to bright)"));
            let share = format!("{:.0} % of the floor is sparse (grey)", 100.0 * sparse);
            ui.label(egui::RichText::new(share).color(Palette::of(ui).dim));
        }
        None if plan.heat_pending() => {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("Working out the heatmap...");
            });
        }
        None => {}
    }
}
