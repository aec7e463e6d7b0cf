//! The survey view: the floor plan ([`plan`]) and the surveying panel ([`panel`]) over the open survey
//! ([`document`]), tagging fingerprints from the session's detections ([`tagging`]), and the two prompts that
//! keep work from being lost ([`prompts`]: recover a journal at start; save before quitting or replacing).

mod coverage;
pub mod document;
mod files;
pub mod panel;
pub mod plan;
mod prompts;
pub mod tagging;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::PathBuf;

use egui::Key;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::journal::Recovered;
use lumisurvey_core::survey::{Change, Edit, Fingerprint, Receiver, Survey};

use crate::gui::actions::{ActionStates, Menu, Spec, ctrl, ctrl_shift, plain};
use crate::gui::context::{Context, Outbox};
use crate::gui::session::Status;
use crate::gui::settings::{Settings, SourceKind};
use crate::gui::views::View;
use crate::words::{count, position_m};
use document::Document;
use plan::{ClickMode, PlanView};
use tagging::{Kind, Pending, Tagging};

/// The embedded default survey: `surveys/demo.ron`, built into the binary so that a fresh install opens it.
pub const DEMO_SURVEY: &str = include_str!("../../../../../surveys/demo.ron");

/// What the survey view is asked to do.
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub enum SurveyCommand {
    /// The survey's files; the unsaved-changes prompt comes first where work would be lost.
    New,
    ChooseOpen,
    Open(PathBuf),
    Save,
    ChooseSaveAs,
    SaveAs(PathBuf),
    /// The "Save as" dialog closed without a file.
    SaveAsCancelled,
    /// An edit of the open survey, journaled and undoable.
    Edit(Edit),
    Undo,
    Redo,
    DeleteSelected,
    /// Fingerprint `index` moved to `to_m` on its floor.
    MoveFingerprint {
        index: usize,
        to_m: (f64, f64),
    },
    /// The next click on the plan sets the spot to tag.
    PickSpot,
    SetTagSpot(f64, f64),
    StartTag,
    StartWalk,
    EndWalk(f64, f64),
    AcceptTag,
    DiscardTag,
    ChooseFloorPlan,
    AddFloor(PathBuf),
    /// An image dropped on the window: the shown floor's plan if it has none, else a new floor.
    DropPlan(PathBuf),
    /// The answer to the recovery prompt.
    Recover(bool),
    /// The answer to the unsaved-changes prompt.
    Unsaved(UnsavedAnswer),
}

/// What the unsaved-changes prompt was asked before.
#[derive(Debug, Clone, PartialEq)]
pub enum Then {
    Quit,
    New,
    Open(PathBuf),
    ChooseOpen,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnsavedAnswer {
    Save,
    Discard,
    Cancel,
}

/// The survey view's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SurveyAction {
    NewSurvey,
    OpenSurvey,
    SaveSurvey,
    SaveSurveyAs,
    Undo,
    Redo,
    DeleteSelected,
    PickSpot,
    StartTag,
    AcceptTag,
    DiscardTag,
}

impl SurveyAction {
    pub const ALL: &[Self] = &[
        Self::NewSurvey,
        Self::OpenSurvey,
        Self::SaveSurvey,
        Self::SaveSurveyAs,
        Self::Undo,
        Self::Redo,
        Self::DeleteSelected,
        Self::PickSpot,
        Self::StartTag,
        Self::AcceptTag,
        Self::DiscardTag,
    ];

    pub fn spec(self) -> Spec {
        let file = |place, spec: Spec| spec.in_menu(Menu::File, place);
        match self {
            Self::NewSurvey => file(0, Spec::new("New survey", "start a new survey", SurveyCommand::New))
                .keys(const { &[ctrl(Key::N)] }),
            Self::OpenSurvey => file(1, Spec::new("Open survey...", "open a survey", SurveyCommand::ChooseOpen))
                .keys(const { &[ctrl_shift(Key::O)] }),
            Self::SaveSurvey => file(2, Spec::new("Save survey", "save the survey", SurveyCommand::Save))
                .keys(const { &[ctrl(Key::S)] }),
            Self::SaveSurveyAs => {
                file(3, Spec::new("Save survey as...", "save the survey in a new file", SurveyCommand::ChooseSaveAs))
                    .keys(const { &[ctrl_shift(Key::S)] })
            }
            Self::Undo => Spec::new("Undo", "undo an edit of the survey", SurveyCommand::Undo)
                .keys(const { &[ctrl(Key::Z)] })
                .in_menu(Menu::Edit, 0),
            Self::Redo => Spec::new("Redo", "redo the edit undone", SurveyCommand::Redo)
                .keys(const { &[ctrl_shift(Key::Z), ctrl(Key::Y)] })
                .in_menu(Menu::Edit, 1),
            Self::DeleteSelected => {
                Spec::new("Delete", "delete the selected fingerprint", SurveyCommand::DeleteSelected)
                    .keys(const { &[plain(Key::Delete)] })
            }
            Self::PickSpot => Spec::new("Pick on plan", "pick the spot to tag on the plan", SurveyCommand::PickSpot)
                .keys(const { &[plain(Key::P)] }),
            Self::StartTag => {
                Spec::new("Tag here", "tag the spot", SurveyCommand::StartTag).keys(const { &[plain(Key::T)] })
            }
            Self::AcceptTag => {
                Spec::new("Accept", "accept the tag", SurveyCommand::AcceptTag).keys(const { &[plain(Key::Enter)] })
            }
            Self::DiscardTag => {
                Spec::new("Discard", "discard the tag", SurveyCommand::DiscardTag).keys(const { &[plain(Key::Escape)] })
            }
        }
    }
}

/// The survey view's state: the open survey, the plan and panel, the tag in progress, the prompts.
#[derive(Debug)]
pub struct SurveyView {
    doc: Document,
    plan: PlanView,
    panel: panel::SurveyPanel,
    tag_spot: Option<(f64, f64)>,
    tagging: Option<Tagging>,
    /// The finished tag's fingerprints and their doubts, before Accept.
    pending: Option<Pending>,
    /// A journal found at start (or on opening), waiting for the user's answer.
    recovery: Option<(PathBuf, anyhow::Result<Recovered>)>,
    /// Unsaved changes would be lost by this: the prompt is showing.
    unsaved_prompt: Option<Then>,
    /// What to do once a "Save as" started by the prompt has saved.
    after_save: Option<Then>,
    /// The user chose to quit: the next close request is let through.
    allow_close: bool,
    /// Where the journal of an unsaved survey goes.
    data_dir: PathBuf,
}

/// The embedded demo survey, with no file: "Save as" gives it one.
fn demo_document(data_dir: PathBuf) -> Document {
    let survey =
        lumisurvey_core::survey::load_str(DEMO_SURVEY, "surveys/demo.ron").unwrap_or_else(|_| Survey::new("demo"));
    Document::new(survey, None, data_dir)
}

impl SurveyView {
    /// Opens the last survey (the first time, the embedded demo) and offers to recover a journal left behind;
    /// unsaved surveys keep their journal in `data_dir`.
    pub fn open(settings: &Settings, data_dir: PathBuf, out: &mut Outbox) -> Self {
        let doc = match &settings.survey_path {
            Some(path) => Document::open(path, data_dir.clone()).unwrap_or_else(|e| {
                out.warn(format!("{e:#}: opened the demo survey instead"));
                demo_document(data_dir.clone())
            }),
            None => demo_document(data_dir.clone()),
        };
        let recovery = document::pending_recovery(doc.path.as_deref(), &data_dir);
        if let Some((path, found)) = &recovery {
            match found {
                Ok(r) => log::info!("offering to recover {} unsaved edits: {}", r.edits.len(), path.display()),
                Err(e) => log::warn!("a journal was left behind but cannot be read ({e:#}): {}", path.display()),
            }
        }
        let mut plan = PlanView::new();
        plan.reset(&doc);
        Self {
            doc,
            plan,
            panel: panel::SurveyPanel::default(),
            tag_spot: None,
            tagging: None,
            pending: None,
            recovery,
            unsaved_prompt: None,
            after_save: None,
            allow_close: false,
            data_dir,
        }
    }

    pub fn doc(&self) -> &Document {
        &self.doc
    }

    pub fn plan(&self) -> &PlanView {
        &self.plan
    }

    /// Selects fingerprint `i` as a click on it would.
    pub fn select(&mut self, i: Option<usize>) {
        self.plan.selected = i;
    }

    pub fn tag_spot(&self) -> Option<(f64, f64)> {
        self.tag_spot
    }

    pub fn tagging(&self) -> Option<&Tagging> {
        self.tagging.as_ref()
    }

    /// The finished tag's fingerprints, checked, waiting for Accept.
    pub fn pending(&self) -> Option<&Pending> {
        self.pending.as_ref()
    }

    /// A journal is offered for recovery.
    pub fn offers_recovery(&self) -> bool {
        self.recovery.is_some()
    }

    pub fn unsaved_prompt(&self) -> Option<&Then> {
        self.unsaved_prompt.as_ref()
    }

    /// The open survey's beacon labels, for the table of beacons heard.
    pub fn labels(&self) -> BTreeMap<BeaconId, String> {
        self.doc.survey.beacons.iter().filter(|b| !b.label.is_empty()).map(|b| (b.id, b.label.clone())).collect()
    }

    pub fn apply(&mut self, command: SurveyCommand, cx: &mut Context<'_>) {
        match command {
            SurveyCommand::New => self.unless_unsaved(Then::New, cx),
            SurveyCommand::ChooseOpen => self.run(Then::ChooseOpen, cx),
            SurveyCommand::Open(path) => self.unless_unsaved(Then::Open(path), cx),
            SurveyCommand::Save => self.save(cx),
            SurveyCommand::ChooseSaveAs => self.choose_save_as(cx),
            SurveyCommand::SaveAs(path) => self.save_as(path, cx),
            SurveyCommand::SaveAsCancelled => self.after_save = None,
            SurveyCommand::Edit(edit) => {
                self.edit(edit, cx.out);
            }
            SurveyCommand::Undo => self.step(false, cx.out),
            SurveyCommand::Redo => self.step(true, cx.out),
            SurveyCommand::DeleteSelected => self.delete_selected(cx.out),
            SurveyCommand::MoveFingerprint { index, to_m } => self.move_fingerprint(index, to_m, cx.out),
            SurveyCommand::PickSpot => self.plan.mode = ClickMode::Tag,
            SurveyCommand::SetTagSpot(x, y) => self.tag_spot = Some((x, y)),
            SurveyCommand::StartTag => self.start_tag(false, cx),
            SurveyCommand::StartWalk => self.start_tag(true, cx),
            SurveyCommand::EndWalk(x, y) => {
                if let Some(t) = &mut self.tagging {
                    t.end_walk((x, y), cx.session.now_s());
                }
                self.tag_spot = Some((x, y));
            }
            SurveyCommand::AcceptTag => self.accept_tag(cx),
            SurveyCommand::DiscardTag => {
                self.tagging = None;
                self.pending = None;
            }
            SurveyCommand::ChooseFloorPlan => self.choose_floor_plan(cx),
            SurveyCommand::AddFloor(path) => self.add_floor(&path, cx),
            SurveyCommand::DropPlan(path) => self.use_dropped_plan(&path, cx),
            SurveyCommand::Recover(yes) => self.answer_recovery(yes, cx),
            SurveyCommand::Unsaved(answer) => self.answer_unsaved(answer, cx),
        }
    }

    /// Applies `edit`; true if it was made and journaled, else the user is told what went wrong.
    fn edit(&mut self, edit: Edit, out: &mut Outbox) -> bool {
        let result = self.doc.apply(edit);
        if let Err(e) = &result {
            out.warn(format!("{e:#}"));
        }
        result.is_ok()
    }

    /// "8 fingerprints in the survey", for the end of a message.
    fn in_the_survey(&self) -> String {
        format!("{} in the survey", self.doc.survey.fingerprints.len())
    }

    fn delete_selected(&mut self, out: &mut Outbox) {
        let Some(i) = self.plan.selected.take() else { return };
        let Some(f) = self.doc.survey.fingerprints.get(i) else { return };
        let said = format!("Deleted fingerprint #{i} at {} on floor {}", position_m((f.x_m, f.y_m)), f.floor);
        let edit = Edit::remove_fingerprints(&self.doc.survey, "delete a fingerprint", &[i]);
        if self.edit(edit, out) {
            out.say(format!("{said}; {}", self.in_the_survey()));
        }
    }

    fn move_fingerprint(&mut self, i: usize, (x_m, y_m): (f64, f64), out: &mut Outbox) {
        let Some(f) = self.doc.survey.fingerprints.get(i) else { return };
        let said = format!(
            "Moved fingerprint #{i} from {} to {} on floor {}",
            position_m((f.x_m, f.y_m)),
            position_m((x_m, y_m)),
            f.floor
        );
        let moved = Fingerprint { x_m, y_m, ..f.clone() };
        if self.edit(Edit::replace_fingerprint(&self.doc.survey, "move a fingerprint", i, moved), out) {
            out.say(said);
        }
    }

    /// Undoes (or redoes) an edit.
    fn step(&mut self, forward: bool, out: &mut Outbox) {
        let result = if forward { self.doc.redo() } else { self.doc.undo() };
        if let Err(e) = result {
            out.warn(format!("{e:#}"));
        }
        // Indices picked before may name other items now.
        self.plan.forget_picks();
        self.panel.forget();
    }

    /// Starts a dwell at the spot (or a walk from it), timed by the capture's clock.
    fn start_tag(&mut self, walk: bool, cx: &mut Context<'_>) {
        if !cx.session.is_capturing() {
            cx.out.warn("Start a capture to tag: nothing is listening.");
            return;
        }
        let (Some(at_m), Some((_, floor))) = (self.tag_spot, self.plan.current_floor(&self.doc)) else {
            cx.out.warn("Set the spot on a floor first.");
            return;
        };
        let kind = if walk {
            Kind::Walk { start_m: at_m, end_m: None, step_m: cx.settings.walk_step_m }
        } else {
            Kind::Dwell { at_m, dwell_s: cx.settings.dwell_s }
        };
        self.tagging = Some(Tagging::new(kind, &floor.id, cx.session.now_s()));
    }

    fn accept_tag(&mut self, cx: &mut Context<'_>) {
        let Some(tag) = self.tagging.take() else { return };
        let receiver = receiver(cx.settings, cx.session.status());
        let time = lumisurvey_core::survey::utc_rfc3339(std::time::SystemTime::now());
        let fingerprints = tag.fingerprints(cx.settings.receiver_height_m, &time, &receiver.name);
        if fingerprints.is_empty() {
            cx.out.warn("Nothing was heard: no fingerprint made.");
            return;
        }
        let n = fingerprints.len();
        let what = if n == 1 { "tag a fingerprint".to_owned() } else { format!("tag a walk of {n} fingerprints") };
        let said = accepted(&fingerprints, &tag.floor);
        let mut edit = Edit::add_fingerprints(&self.doc.survey, &what, fingerprints);
        if !self.doc.survey.receivers.iter().any(|r| r.name == receiver.name) {
            let index = self.doc.survey.receivers.len();
            edit.changes.insert(0, Change::Receiver { index, before: None, after: Some(receiver) });
        }
        self.pending = None;
        if self.edit(edit, cx.out) {
            self.plan.selected = self.doc.survey.fingerprints.len().checked_sub(1);
            cx.out.say(format!("{said}; {}", self.in_the_survey()));
        }
    }
}

/// "Accepted 1 fingerprint at (3.25, 4.10) m on floor 0", or a walk's "5 fingerprints from .. to ..".
fn accepted(fingerprints: &[Fingerprint], floor: &str) -> String {
    let at = |f: &Fingerprint| position_m((f.x_m, f.y_m));
    match fingerprints {
        [one] => format!("Accepted 1 fingerprint at {} on floor {floor}", at(one)),
        [first, .., last] => format!(
            "Accepted {} from {} to {} on floor {floor}",
            count(fingerprints.len(), "fingerprint", "fingerprints"),
            at(first),
            at(last)
        ),
        [] => "Accepted no fingerprint".to_owned(),
    }
}

/// The receiver profile fingerprints are tagged with: what the samples come from.
fn receiver(s: &Settings, status: &Status) -> Receiver {
    let (name, rate) = match s.source {
        SourceKind::Simulated => ("simulated".to_owned(), Some(f64::from(s.sim.sample_rate_hz))),
        SourceKind::Walk => ("simulated walk".to_owned(), Some(48_000.0)),
        SourceKind::Wav => {
            let file = s.wav_path.as_ref().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned());
            (format!("WAV {}", file.unwrap_or_default()), None)
        }
        SourceKind::Auto | SourceKind::Device => {
            (format!("input {}", s.device.clone().unwrap_or_else(|| "default".into())), s.sample_rate_hz.map(f64::from))
        }
    };
    let rate = rate.or(match status {
        Status::Running { sample_rate_hz, .. } => Some(f64::from(*sample_rate_hz)),
        Status::Stopped | Status::Starting | Status::Failed(_) => None,
    });
    Receiver { name, photodiode: String::new(), gain_v_per_a: None, sample_rate_hz: rate }
}

impl View for SurveyView {
    /// A tag in progress gathers the frame's detections, and a dwell ends by the capture's clock.
    fn logic(&mut self, cx: &mut Context<'_>) {
        if let Some(t) = &mut self.tagging {
            t.add(cx.session.fresh_detections());
            t.advance(cx.session.now_s());
        }
        // Checked once the tag is done, and again if the survey changes under it.
        let generation = self.doc.generation;
        match &self.tagging {
            Some(t) if t.is_done() => {
                if self.pending.as_ref().is_none_or(|p| p.generation != generation) {
                    self.pending = Some(Pending::of(t, &self.doc.survey, generation));
                }
            }
            Some(_) | None => self.pending = None,
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>) {
        egui::Panel::right("survey").resizable(true).default_size(380.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                let parts = panel::Parts {
                    doc: &self.doc,
                    plan: &mut self.plan,
                    tag_spot: &mut self.tag_spot,
                    tagging: self.tagging.as_ref(),
                    pending: self.pending.as_ref(),
                };
                self.panel.ui(ui, parts, cx);
            });
        });
        egui::CentralPanel::default().show(ui, |ui| {
            let spot = match self.tagging.as_ref().map(|t| &t.kind) {
                Some(Kind::Dwell { at_m, .. }) => Some(*at_m),
                Some(Kind::Walk { start_m, .. }) => Some(*start_m),
                None => self.tag_spot,
            };
            self.plan.ui(ui, &self.doc, plan::Tag { spot, pending: self.pending.as_ref() }, cx);
        });
    }

    fn overlay_ui(&mut self, ctx: &egui::Context, cx: &mut Context<'_>) {
        self.prompts_ui(ctx, cx.out);
    }

    fn is_modal(&self) -> bool {
        self.recovery.is_some() || self.unsaved_prompt.is_some()
    }

    fn action_states(&self, states: &mut ActionStates) {
        let history = &self.doc.history;
        states.enable_if(SurveyAction::Undo, history.next_undo().is_some());
        if let Some(what) = history.next_undo() {
            states.set_text(SurveyAction::Undo, format!("Undo {what}"));
        }
        states.enable_if(SurveyAction::Redo, history.next_redo().is_some());
        if let Some(what) = history.next_redo() {
            states.set_text(SurveyAction::Redo, format!("Redo {what}"));
        }
        // The surveyor's hands are busy: tag, accept and discard from the keyboard, each when it applies.
        states.enable_if(SurveyAction::StartTag, self.tagging.is_none());
        states.enable_if(SurveyAction::AcceptTag, self.tagging.as_ref().is_some_and(Tagging::is_done));
        states.enable_if(SurveyAction::DiscardTag, self.tagging.is_some());
    }
}
