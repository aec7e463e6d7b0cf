//! The app's surveying half: the survey view (plan and panel), the survey commands, and the two prompts
//! that keep work from being lost (recover a journal at start; save before quitting or replacing).

pub mod document;
pub mod panel;
pub mod plan;
pub mod tagging;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::{Change, Edit, Floor, PlanTransform, Receiver, Survey};

use self::document::Document;
use self::panel as survey_panel;
use crate::gui::views::survey::plan::decode_plan;
use crate::gui::views::survey::tagging::{Kind, Tagging};
use crate::gui::{Command, DialogPurpose, LumiApp, SourceKind, Then, UnsavedAnswer, View};

impl LumiApp {
    /// The open survey's beacon labels, for the table of beacons heard.
    pub fn labels(&self) -> BTreeMap<BeaconId, String> {
        self.doc.survey.beacons.iter().filter(|b| !b.label.is_empty()).map(|b| (b.id, b.label.clone())).collect()
    }

    pub(crate) fn survey_view_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        let now_s = self.live.end_s();
        egui::Panel::right("survey").resizable(true).default_size(380.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                let cx = survey_panel::Context {
                    doc: &self.doc,
                    plan: &mut self.plan,
                    settings: &mut self.settings,
                    tag_spot: &mut self.tag_spot,
                    tagging: self.tagging.as_ref(),
                    table: &self.table,
                    now_s,
                    capturing: self.capture.is_some(),
                };
                self.survey_panel.ui(ui, cx, commands);
            });
        });
        egui::CentralPanel::default().show(ui, |ui| {
            let spot = match self.tagging.as_ref().map(|t| &t.kind) {
                Some(Kind::Dwell { at_m, .. }) => Some(*at_m),
                Some(Kind::Walk { start_m, .. }) => Some(*start_m),
                None => self.tag_spot,
            };
            if let Some(c) = self.plan.ui(ui, &self.doc, spot) {
                commands.push(c);
            }
        });
    }

    /// The recovery prompt, the unsaved-changes prompt, and the window's close button.
    pub(crate) fn prompts_ui(&mut self, ctx: &egui::Context, commands: &mut Vec<Command>) {
        if ctx.input(|i| i.viewport().close_requested()) && self.doc.dirty && !self.allow_close {
            ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
            self.unsaved_prompt = Some(Then::Quit);
        }
        if let Some((path, recovered)) = &self.recovery {
            egui::Modal::new(egui::Id::unique("recover")).show(ctx, |ui| {
                ui.heading("Unsaved work from last time");
                match recovered {
                    Ok(r) => {
                        ui.label(format!("{} edits were not saved: {}", r.edits.len(), path.display()));
                        ui.horizontal(|ui| {
                            if ui.button("Recover").clicked() {
                                commands.push(Command::Recover(true));
                            }
                            if ui.button("Discard them").clicked() {
                                commands.push(Command::Recover(false));
                            }
                        });
                    }
                    Err(e) => {
                        ui.label(format!("{e:#}"));
                        if ui.button("Leave it").on_hover_text("The journal stays where it is").clicked() {
                            commands.push(Command::Recover(false));
                        }
                    }
                }
            });
        }
        if let Some(then) = &self.unsaved_prompt {
            egui::Modal::new(egui::Id::unique("unsaved")).show(ctx, |ui| {
                ui.heading("Save the survey?");
                let what = match then {
                    Then::Quit => "before quitting",
                    Then::New | Then::Open(_) | Then::ChooseOpen => "before closing it",
                };
                ui.label(format!("{} has unsaved changes: save them {what}?", self.doc.title()));
                ui.horizontal(|ui| {
                    if ui.button("Save").clicked() {
                        commands.push(Command::Unsaved(UnsavedAnswer::Save));
                    }
                    if ui.button("Don't save").clicked() {
                        commands.push(Command::Unsaved(UnsavedAnswer::Discard));
                    }
                    if ui.button("Cancel").clicked() {
                        commands.push(Command::Unsaved(UnsavedAnswer::Cancel));
                    }
                });
            });
        }
    }

    fn fail(&mut self, e: &anyhow::Error) {
        self.notice = Some((format!("{e:#}"), true));
    }

    fn replace_document(&mut self, doc: Document) {
        self.doc = doc;
        self.plan.reset(&self.doc);
        self.plan.heat_beacon = self.doc.survey.beacons.first().map(|b| b.id);
        self.tagging = None;
        self.tag_spot = None;
        if let Some(path) = self.doc.path.clone() {
            self.settings.remember_survey(&path);
        } else {
            self.settings.survey_path = None;
        }
    }

    /// Runs `then` now, or asks first if unsaved work would be lost.
    fn unless_unsaved(&mut self, then: Then) {
        if self.doc.dirty && then != Then::Quit {
            self.unsaved_prompt = Some(then);
        } else {
            self.run(then);
        }
    }

    /// Does what the prompt was asked before; unsaved work is dropped only once it is replaced.
    fn run(&mut self, then: Then) {
        match then {
            Then::Quit => {
                // Saved, or the user chose not to: nothing to recover next time.
                self.doc.discard_journal();
                self.allow_close = true;
                if let Some(ctx) = &self.repaint {
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
            Then::New => {
                self.doc.discard_journal();
                self.replace_document(Document::new(Survey::new("new survey"), None, self.data_dir.clone()));
            }
            Then::Open(path) => match Document::open(&path, self.data_dir.clone()) {
                Ok(doc) => {
                    self.doc.discard_journal();
                    self.recovery = document::pending_recovery(Some(&path), &self.data_dir);
                    self.replace_document(doc);
                }
                Err(e) => self.fail(&e),
            },
            Then::ChooseOpen => {
                // The prompt comes once a file is chosen (Open), not before the dialog.
                let start = self.doc.path.clone().or_else(|| self.settings.recent_surveys.first().cloned());
                self.open_dialog(DialogPurpose::OpenSurvey, start, "Open a survey", "ron");
            }
        }
    }

    fn open_dialog(&mut self, purpose: DialogPurpose, start: Option<PathBuf>, title: &str, extensions: &'static str) {
        if purpose != DialogPurpose::SaveSurveyAs {
            // A prompt's pending action belongs to its own Save as dialog only.
            self.after_save = None;
        }
        let filter = move |p: &Path| {
            p.is_dir() || p.extension().is_some_and(|e| extensions.split(',').any(|x| e.eq_ignore_ascii_case(x)))
        };
        let mut dialog = match purpose {
            DialogPurpose::SaveSurveyAs => egui_file::FileDialog::save_file().default_filename("survey.ron"),
            _ => egui_file::FileDialog::open_file(),
        };
        if let Some(start) = start {
            dialog = dialog.initial_path(start);
        }
        let mut dialog = dialog.title(title).show_files_filter(Box::new(filter)).show_rename(false);
        dialog.open();
        self.file_dialog = Some((purpose, dialog));
    }

    /// The receiver profile fingerprints are tagged with: what the samples come from.
    fn receiver(&self) -> Receiver {
        let s = &self.settings;
        let (name, rate) = match s.source {
            SourceKind::Simulated => ("simulated".to_owned(), Some(f64::from(s.sim.sample_rate_hz))),
            SourceKind::Wav => {
                let file = s.wav_path.as_ref().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned());
                (format!("WAV {}", file.unwrap_or_default()), None)
            }
            SourceKind::Auto | SourceKind::Device => (
                format!("input {}", s.device.clone().unwrap_or_else(|| "default".into())),
                s.sample_rate_hz.map(f64::from),
            ),
        };
        let rate = rate.or(match &self.status {
            crate::gui::Status::Running { sample_rate_hz, .. } => Some(f64::from(*sample_rate_hz)),
            _ => None,
        });
        Receiver { name, photodiode: String::new(), gain_v_per_a: None, sample_rate_hz: rate }
    }

    fn edit(&mut self, edit: Edit) {
        if let Err(e) = self.doc.apply(edit) {
            self.fail(&e);
        }
    }

    pub(crate) fn apply_survey(&mut self, command: Command) {
        match command {
            Command::NewSurvey => self.unless_unsaved(Then::New),
            Command::ChooseOpenSurvey => self.run(Then::ChooseOpen),
            Command::OpenSurvey(path) => self.unless_unsaved(Then::Open(path)),
            Command::SaveSurvey => match self.doc.path.clone() {
                Some(path) => self.apply_survey(Command::SaveSurveyAs(path)),
                None => self.apply_survey(Command::ChooseSaveSurveyAs),
            },
            Command::ChooseSaveSurveyAs => {
                let start = self.doc.path.clone().or_else(|| self.settings.export_dir.clone());
                self.open_dialog(DialogPurpose::SaveSurveyAs, start, "Save the survey as", "ron");
            }
            Command::SaveSurveyAs(path) => {
                let path = if path.extension().is_none() { path.with_extension("ron") } else { path };
                match self.doc.save(&path) {
                    Ok(()) => {
                        self.settings.remember_survey(&path);
                        self.notice = Some((
                            format!("Saved {} fingerprints to {}", self.doc.survey.fingerprints.len(), path.display()),
                            false,
                        ));
                        if let Some(then) = self.after_save.take() {
                            self.run(then);
                        }
                    }
                    Err(e) => {
                        self.after_save = None;
                        self.fail(&e);
                    }
                }
            }
            Command::Edit(edit) => self.edit(edit),
            Command::Undo | Command::Redo => {
                let result = if command == Command::Undo { self.doc.undo() } else { self.doc.redo() };
                if let Err(e) = result {
                    self.fail(&e);
                }
                // Indices picked before may name other items now.
                self.plan.forget_picks();
                self.survey_panel.forget();
            }
            Command::DeleteSelected => {
                if let Some(i) = self.plan.selected.take() {
                    let edit = Edit::remove_fingerprints(&self.doc.survey, "delete a fingerprint", &[i]);
                    self.edit(edit);
                }
            }
            Command::SetTagSpot(x, y) => self.tag_spot = Some((x, y)),
            Command::StartTag | Command::StartWalk => {
                if self.capture.is_none() {
                    self.notice = Some(("Start a capture to tag: nothing is listening.".into(), true));
                    return;
                }
                let (Some(at_m), Some((_, floor))) = (self.tag_spot, self.plan.current_floor(&self.doc)) else {
                    self.notice = Some(("Set the spot on a floor first.".into(), true));
                    return;
                };
                let kind = if command == Command::StartTag {
                    Kind::Dwell { at_m, dwell_s: self.settings.dwell_s }
                } else {
                    Kind::Walk { start_m: at_m, end_m: None, step_m: self.settings.walk_step_m }
                };
                let floor = floor.id.clone();
                self.tagging = Some(Tagging::new(kind, &floor, self.live.end_s()));
            }
            Command::EndWalk(x, y) => {
                let now_s = self.live.end_s();
                if let Some(t) = &mut self.tagging {
                    t.end_walk((x, y), now_s);
                }
                self.tag_spot = Some((x, y));
            }
            Command::AcceptTag => self.accept_tag(),
            Command::DiscardTag => self.tagging = None,
            Command::ChooseFloorPlan => {
                let start = self.doc.path.clone().or_else(|| self.settings.export_dir.clone());
                self.open_dialog(DialogPurpose::FloorPlan, start, "A floor plan (PNG or JPEG)", "png,jpg,jpeg");
            }
            Command::AddFloor(path) => self.add_floor(&path),
            Command::Recover(yes) => self.answer_recovery(yes),
            Command::Unsaved(answer) => {
                let Some(then) = self.unsaved_prompt.take() else { return };
                match answer {
                    UnsavedAnswer::Cancel => {}
                    UnsavedAnswer::Discard => self.run(then),
                    UnsavedAnswer::Save => {
                        self.after_save = Some(then);
                        self.apply_survey(Command::SaveSurvey);
                    }
                }
            }
            other => log::warn!("not a survey command: {other:?}"),
        }
    }

    fn accept_tag(&mut self) {
        let Some(tag) = self.tagging.take() else { return };
        let receiver = self.receiver();
        let time = lumisurvey_core::survey::utc_rfc3339(std::time::SystemTime::now());
        let fingerprints = tag.fingerprints(self.settings.receiver_height_m, &time, &receiver.name);
        if fingerprints.is_empty() {
            self.notice = Some(("Nothing was heard: no fingerprint made.".into(), true));
            return;
        }
        let n = fingerprints.len();
        let what = if n == 1 { "tag a fingerprint".to_owned() } else { format!("tag a walk of {n} fingerprints") };
        let mut edit = Edit::add_fingerprints(&self.doc.survey, &what, fingerprints);
        if !self.doc.survey.receivers.iter().any(|r| r.name == receiver.name) {
            let index = self.doc.survey.receivers.len();
            edit.changes.insert(0, Change::Receiver { index, before: None, after: Some(receiver) });
        }
        match self.doc.apply(edit) {
            Ok(()) => self.plan.selected = self.doc.survey.fingerprints.len().checked_sub(1),
            Err(e) => self.fail(&e),
        }
    }

    fn add_floor(&mut self, path: &Path) {
        let size = std::fs::read(path)
            .map_err(|e| format!("cannot read {} ({e})", path.display()))
            .and_then(|bytes| decode_plan(&bytes).map(|(_, size)| size));
        let (w, h) = match size {
            Ok(size) => size,
            Err(e) => {
                self.notice = Some((e, true));
                return;
            }
        };
        let plan = match &self.doc.path {
            Some(survey) => document::relative_to(path, survey.parent().unwrap_or(Path::new("."))),
            None => std::path::absolute(path).unwrap_or_else(|_| path.to_owned()).display().to_string(),
        };
        let n = self.doc.survey.floors.len();
        let id = (0..).map(|i: usize| i.to_string()).find(|id| self.doc.survey.floor(id).is_none()).unwrap_or_default();
        let name = path.file_stem().map_or_else(|| format!("floor {id}"), |s| s.to_string_lossy().into_owned());
        // Until calibrated: 50 px a metre, the origin at the plan's bottom-left corner.
        let transform = PlanTransform { origin_px: (0.0, f64::from(h)), scale_px_per_m: 50.0, rotation_deg: 0.0 };
        let floor = Floor {
            id: id.clone(),
            name,
            height_m: 0.0,
            plan: Some(plan),
            plan_from_floor: transform,
            plan_size_px: Some((w, h)),
        };
        let change = Change::Floor { index: n, before: None, after: Some(floor) };
        self.edit(Edit::new("add a floor", vec![change]));
        self.plan.show_floor(&id);
        self.settings.view = View::Survey;
    }

    fn answer_recovery(&mut self, recover: bool) {
        let Some((journal, recovered)) = self.recovery.take() else { return };
        match (recover, recovered) {
            (true, Ok(r)) => match Document::recover(&r, self.doc.path.as_deref(), self.data_dir.clone()) {
                Ok((doc, applied)) => {
                    let lost = r.edits.len() - applied;
                    self.notice = Some(if lost == 0 {
                        (format!("Recovered {applied} unsaved edits: save to keep them."), false)
                    } else {
                        (
                            format!(
                                "Recovered {applied} edits; {lost} no longer fit the survey file and were left out."
                            ),
                            true,
                        )
                    });
                    self.replace_document(doc);
                }
                Err(e) => {
                    self.fail(&e);
                    self.recovery = None;
                }
            },
            (false, Ok(_)) => {
                let _ = std::fs::remove_file(&journal);
            }
            (_, Err(_)) => {}
        }
    }
}
