//! The survey's files: new, open, save, save as, a floor's plan added, a journal recovered, and the
//! unsaved-changes prompt's answer. Unsaved work is dropped only once it is replaced or the user says so.

use std::path::{Path, PathBuf};

use lumisurvey_core::survey::{Change, Edit, Floor, PlanTransform, Survey};

use super::document::{self, Document};
use super::{SurveyCommand, SurveyView, Then, UnsavedAnswer};
use crate::gui::command::AppCommand;
use crate::gui::context::Context;
use crate::gui::dialog::FileDialog;
use crate::gui::places;
use crate::gui::settings::Settings;
use crate::gui::views::ViewId;
use crate::gui::widgets::floor_plot::decode_plan;

impl SurveyView {
    /// Shows `doc` in place of the survey open now (whose journal the caller has dealt with).
    pub fn replace_document(&mut self, doc: Document, settings: &mut Settings) {
        self.doc = doc;
        self.plan.reset(&self.doc);
        self.tagging = None;
        self.pending = None;
        self.tag_spot = None;
        if let Some(path) = self.doc.path.clone() {
            settings.remember_survey(&path);
        } else {
            settings.survey_path = None;
        }
    }

    /// Shows `survey` as a new one with no file.
    pub fn open_unsaved(&mut self, survey: Survey, settings: &mut Settings) {
        let doc = Document::new(survey, None, self.data_dir.clone());
        self.replace_document(doc, settings);
    }

    /// Runs `then` now, or asks first if unsaved work would be lost.
    pub(super) fn unless_unsaved(&mut self, then: Then, cx: &mut Context<'_>) {
        if self.doc.dirty && then != Then::Quit {
            self.unsaved_prompt = Some(then);
        } else {
            self.run(then, cx);
        }
    }

    /// Does what the prompt was asked before.
    pub(super) fn run(&mut self, then: Then, cx: &mut Context<'_>) {
        match then {
            Then::Quit => {
                // Saved, or the user chose not to: nothing to recover next time.
                self.doc.discard_journal();
                self.allow_close = true;
                cx.out.ask(AppCommand::Close);
            }
            Then::New => {
                self.doc.discard_journal();
                let doc = Document::new(Survey::new("new survey"), None, self.data_dir.clone());
                self.replace_document(doc, cx.settings);
            }
            Then::Open(path) => match Document::open(&path, self.data_dir.clone()) {
                Ok(doc) => {
                    self.doc.discard_journal();
                    self.recovery = document::pending_recovery(Some(&path), &self.data_dir);
                    self.replace_document(doc, cx.settings);
                }
                Err(e) => cx.out.warn(format!("{e:#}")),
            },
            Then::ChooseOpen => {
                // The prompt comes once a file is chosen (Open), not before the dialog.
                let start = self.doc.path.clone().or_else(|| cx.settings.recent_surveys.first().cloned());
                // A prompt's pending action belongs to its own "Save as" dialog only.
                self.after_save = None;
                let dialog = FileDialog::open_file("Open a survey", start, "ron", |p| SurveyCommand::Open(p).into());
                cx.out.choose(dialog);
            }
        }
    }

    pub(super) fn save(&mut self, cx: &mut Context<'_>) {
        match self.doc.path.clone() {
            Some(path) => self.save_as(path, cx),
            None => self.choose_save_as(cx),
        }
    }

    pub(super) fn choose_save_as(&mut self, cx: &mut Context<'_>) {
        let start = self.doc.path.clone().or_else(|| cx.settings.recent_surveys.first().cloned());
        let chosen = |p| SurveyCommand::SaveAs(p).into();
        let dialog = FileDialog::save_file("Save the survey as", start, "ron", "survey.ron", chosen);
        cx.out.choose(dialog.on_cancel(SurveyCommand::SaveAsCancelled));
    }

    pub(super) fn save_as(&mut self, path: PathBuf, cx: &mut Context<'_>) {
        let path = if path.extension().is_none() { path.with_extension("ron") } else { path };
        let path = places::absolute(&path);
        match self.doc.save(&path) {
            Ok(plans) => {
                cx.settings.remember_survey(&path);
                let n = crate::words::count(self.doc.survey.fingerprints.len(), "fingerprint", "fingerprints");
                let beside: String = plans.iter().map(|p| format!(", and its plan image to {}", p.display())).collect();
                cx.out.say(format!("Saved {n} to {}{beside}", path.display()));
                if let Some(then) = self.after_save.take() {
                    self.run(then, cx);
                }
            }
            Err(e) => {
                self.after_save = None;
                cx.out.warn(format!("{e:#}"));
            }
        }
    }

    pub(super) fn answer_unsaved(&mut self, answer: UnsavedAnswer, cx: &mut Context<'_>) {
        let Some(then) = self.unsaved_prompt.take() else { return };
        match answer {
            UnsavedAnswer::Cancel => {}
            UnsavedAnswer::Discard => self.run(then, cx),
            UnsavedAnswer::Save => {
                self.after_save = Some(then);
                self.save(cx);
            }
        }
    }

    pub(super) fn choose_floor_plan(&mut self, cx: &mut Context<'_>) {
        let start = self.doc.path.clone();
        self.after_save = None;
        let chosen = |p| SurveyCommand::AddFloor(p).into();
        cx.out.choose(FileDialog::open_file("A floor plan (PNG or JPEG)", start, "png,jpg,jpeg", chosen));
    }

    /// The plan image at `path` as a floor names it (relative to the survey's folder once it has one), and
    /// its size in pixels; or why it cannot be a plan.
    fn plan_at(&self, path: &Path) -> Result<(String, (u32, u32)), String> {
        let size = std::fs::read(path)
            .map_err(|e| format!("cannot read {} ({e})", path.display()))
            .and_then(|bytes| decode_plan(&bytes).map(|(_, size)| size))?;
        let plan = match &self.doc.path {
            Some(survey) => document::relative_to(path, survey.parent().unwrap_or(Path::new("."))),
            None => places::absolute(path).display().to_string(),
        };
        Ok((plan, size))
    }

    /// A new floor with the plan at `path`, shown at once and asking for its scale (50 px a metre, a guess,
    /// until calibrated).
    pub(super) fn add_floor(&mut self, path: &Path, cx: &mut Context<'_>) {
        let (plan, (w, h)) = match self.plan_at(path) {
            Ok(found) => found,
            Err(e) => {
                cx.out.warn(e);
                return;
            }
        };
        let n = self.doc.survey.floors.len();
        let id = (0..).map(|i: usize| i.to_string()).find(|id| self.doc.survey.floor(id).is_none()).unwrap_or_default();
        let name = path.file_stem().map_or_else(|| format!("floor {id}"), |s| s.to_string_lossy().into_owned());
        let floor = Floor {
            id: id.clone(),
            name,
            height_m: 0.0,
            plan: Some(plan),
            plan_from_floor: uncalibrated(h),
            plan_size_px: Some((w, h)),
        };
        let change = Change::Floor { index: n, before: None, after: Some(floor) };
        // Shown even if the journal failed: the edit is made (and the warning says so).
        let _made = self.edit(Edit::new("add a floor", vec![change]), cx.out);
        self.plan.show_floor(&id);
        self.plan.ask_calibration(&id);
        cx.settings.view = ViewId::Survey;
    }

    /// An image dropped on the window: the plan of the floor shown if it has none yet, else a new floor (an
    /// edit like any other, undone by Undo), said so.
    pub(super) fn use_dropped_plan(&mut self, path: &Path, cx: &mut Context<'_>) {
        cx.settings.view = ViewId::Survey;
        if self.unsaved_prompt.is_some() {
            cx.out.warn(format!("Answer about the unsaved changes, then drop the plan again: {}", path.display()));
            return;
        }
        let Some((index, floor)) = self.plan.current_floor(&self.doc).map(|(i, f)| (i, f.clone())) else {
            self.add_floor(path, cx);
            return;
        };
        if floor.plan.is_some() {
            let floors = self.doc.survey.floors.len();
            self.add_floor(path, cx);
            if self.doc.survey.floors.len() > floors {
                cx.out.say(format!(
                    "Floor {} has a plan already: added {} as a new floor (Undo takes it back).",
                    floor.name,
                    places::absolute(path).display()
                ));
            }
            return;
        }
        let (plan, (w, h)) = match self.plan_at(path) {
            Ok(found) => found,
            Err(e) => {
                cx.out.warn(e);
                return;
            }
        };
        let after =
            Floor { plan: Some(plan), plan_from_floor: uncalibrated(h), plan_size_px: Some((w, h)), ..floor.clone() };
        let change = Change::Floor { index, before: Some(floor.clone()), after: Some(after) };
        self.edit(Edit::new("set the floor's plan", vec![change]), cx.out);
        cx.out.say(format!("Floor {} now has the plan {}", floor.name, places::absolute(path).display()));
    }

    pub(super) fn answer_recovery(&mut self, recover: bool, cx: &mut Context<'_>) {
        let Some((journal, recovered)) = self.recovery.take() else { return };
        match (recover, recovered) {
            (true, Ok(r)) => match Document::recover(&r, self.doc.path.as_deref(), self.data_dir.clone()) {
                Ok((doc, applied)) => {
                    let lost = r.edits.len() - applied;
                    if lost == 0 {
                        cx.out.say(format!(
                            "Recovered {}: save to keep them.",
                            crate::words::count(applied, "unsaved edit", "unsaved edits")
                        ));
                    } else {
                        cx.out.warn(format!(
                            "Recovered {}; {lost} no longer fit the survey file and were left out.",
                            crate::words::count(applied, "edit", "edits")
                        ));
                    }
                    self.replace_document(doc, cx.settings);
                }
                Err(e) => cx.out.warn(format!("{e:#}")),
            },
            (false, Ok(_)) => {
                let _ = std::fs::remove_file(&journal);
            }
            (_, Err(_)) => {}
        }
    }
}

/// Until calibrated: 50 px a metre, the origin at the bottom-left corner of a plan `height_px` high.
fn uncalibrated(height_px: u32) -> PlanTransform {
    PlanTransform { origin_px: (0.0, f64::from(height_px)), scale_px_per_m: 50.0, rotation_deg: 0.0 }
}
