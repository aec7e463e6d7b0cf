//! The Localize view (F4): where the receiver is, against a saved survey. The map is the open survey by
//! default, or any survey file; the source is whatever the session captures (the live input, a WAV replayed
//! at real speed) or a simulated walk through the survey's room that this view starts, or a WAV file tracked
//! all at once by a job. Every step (0.5 s) the beacons heard in the last window (2 s) are located
//! ([`tracking`], over `core::localize::track`): the plan shows the estimate with its uncertainty as a circle,
//! the k nearest fingerprints, a fading trail, and the truth where it is known (a simulated walk's, or a
//! clicked spot) with the error. Indexing a survey, decoding its plans and tracking a file run as jobs.
//! The Bayes method follows the capture with a particle filter on the survey's light-field models (read
//! beside its file, or fit by a job): the plan then shows the estimate's covariance as an ellipse and the
//! particles as a faint heatmap.

mod load;
mod panel;
mod plot;
#[cfg(test)]
mod tests;
pub mod tracking;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui::Key;
use lumisurvey_core::audio::{DecoderConfig, RobustDecoder};
use lumisurvey_core::localize::Method;
use lumisurvey_core::localize::bayes::LightMap;
use lumisurvey_core::localize::bayes::filter::{FilterConfig, track as bayes_track};
use lumisurvey_core::localize::track::{Step, TrackConfig, track};
use lumisurvey_core::sim::SurveyScene;
use lumisurvey_core::survey::Survey;

use crate::gui::actions::{ActionStates, Spec, plain};
use crate::gui::context::Context;
use crate::gui::dialog::FileDialog;
use crate::gui::jobs::Latest;
use crate::gui::session::SessionCommand;
use crate::gui::settings::SourceKind;
use crate::gui::views::View;
use load::{Loaded, MapKey};
use tracking::{Tracking, Truth};

/// Seconds of a simulated walk (it then stands at its last waypoint).
const WALK_S: f64 = 600.0;
/// A simulated walk's pace, metres a second.
const WALK_SPEED_MPS: f64 = 0.8;

/// What the Localize view is asked to do.
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub enum LocalizeCommand {
    /// Locate against the survey open in the Survey view (and follow its edits).
    UseOpenSurvey,
    ChooseSurvey,
    OpenSurvey(PathBuf),
    /// A simulated walk through the survey's room, played as the session's source.
    Walk,
    /// A WAV file tracked all at once, off the UI thread.
    ChooseTrackFile,
    TrackFile(PathBuf),
    /// Which step of a file's track to show.
    ShowStep(usize),
    SetMethod(Method),
    /// The light-field models' posterior (a particle filter), fit first if need be.
    SetBayes,
    /// kNN, weighted kNN, GP Bayes in turn.
    NextMethod,
    SetK(usize),
    /// The true spot, clicked on the plan.
    ClickTruth(f64, f64),
    ClearTrail,
}

/// The Localize view's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LocalizeAction {
    Walk,
    TrackFile,
    ClearTrail,
    ToggleMethod,
}

impl LocalizeAction {
    pub const ALL: &[Self] = &[Self::Walk, Self::TrackFile, Self::ClearTrail, Self::ToggleMethod];

    pub fn spec(self) -> Spec {
        match self {
            Self::Walk => Spec::new(
                "Simulated walk",
                "walk through the survey's room, simulated (every lamp summed at one photodiode)",
                LocalizeCommand::Walk,
            )
            .keys(const { &[plain(Key::W)] }),
            Self::TrackFile => {
                Spec::new("Track a WAV file...", "track a recording all at once", LocalizeCommand::ChooseTrackFile)
                    .keys(const { &[plain(Key::T)] })
            }
            Self::ClearTrail => {
                Spec::new("Clear the trail", "clear the trail and the errors", LocalizeCommand::ClearTrail)
                    .keys(const { &[plain(Key::C)] })
            }
            Self::ToggleMethod => {
                Spec::new("Switch method", "switch kNN, weighted kNN, GP Bayes in turn", LocalizeCommand::NextMethod)
                    .keys(const { &[plain(Key::M)] })
            }
        }
    }
}

/// A WAV file tracked all at once.
#[derive(Debug, Clone, PartialEq)]
pub struct FileTrack {
    pub path: PathBuf,
    pub duration_s: f64,
    pub steps: Vec<Step>,
    /// The step shown.
    pub shown: usize,
    /// Tracked by the Bayes method (else by nearest match).
    pub bayes: bool,
}

/// The view's state.
#[derive(Debug)]
pub struct LocalizeView {
    /// Locate against the open survey (else `file`).
    follow_open: bool,
    file: Option<PathBuf>,
    /// The open survey as last offered by the window: its generation, the survey and its file.
    open: Option<(u64, Arc<Survey>, Option<PathBuf>)>,
    loaded: Option<Loaded>,
    loading: Latest<MapKey, Result<Loaded, String>>,
    problem: Option<String>,
    tracking: Tracking,
    file_track: Option<FileTrack>,
    tracking_file: Latest<PathBuf, Result<FileTrack, String>>,
    plot: plot::PlotState,
    walks: u64,
    /// The Bayes method is chosen: its light map is wanted for the map loaded.
    bayes: bool,
    light: Latest<MapKey, Result<Arc<LightMap>, String>>,
    /// The map the light map in use was made for.
    light_key: Option<MapKey>,
    /// The last light map made, kept for choosing Bayes again.
    light_ready: Option<(MapKey, Arc<LightMap>)>,
    light_problem: Option<String>,
}

impl Default for LocalizeView {
    fn default() -> Self {
        Self {
            follow_open: true,
            file: None,
            open: None,
            loaded: None,
            loading: Latest::default(),
            problem: None,
            tracking: Tracking::new(TrackConfig::default(), 0.0),
            file_track: None,
            tracking_file: Latest::default(),
            plot: plot::PlotState::default(),
            walks: 0,
            bayes: false,
            light: Latest::default(),
            light_key: None,
            light_ready: None,
            light_problem: None,
        }
    }
}

impl LocalizeView {
    /// The window offers the open survey every frame; a new generation is indexed again (by a job) while
    /// this view follows it.
    pub fn offer_open_survey(&mut self, generation: u64, survey: &Survey, path: Option<&Path>) {
        // Copied only while followed: an edit of a large survey costs a copy only if it will be indexed.
        if self.follow_open && self.open.as_ref().is_none_or(|(g, _, _)| *g != generation) {
            self.open = Some((generation, Arc::new(survey.clone()), path.map(Path::to_owned)));
        }
    }

    /// What the view follows: its map, its track and the file tracked.
    pub fn loaded(&self) -> Option<&Loaded> {
        self.loaded.as_ref()
    }

    pub fn tracking(&self) -> &Tracking {
        &self.tracking
    }

    pub fn file_track(&self) -> Option<&FileTrack> {
        self.file_track.as_ref()
    }

    /// The map to load now: the open survey's generation, or the file.
    fn wanted(&self) -> Option<MapKey> {
        if self.follow_open {
            self.open.as_ref().map(|(g, _, _)| MapKey::Open(*g))
        } else {
            self.file.clone().map(MapKey::File)
        }
    }

    /// Each frame's logic but following the capture: the map and its light map loaded, a tracked file's
    /// result taken, the simulated walk's truth dropped once the source is another.
    pub(super) fn keep_current(&mut self, cx: &mut Context<'_>) {
        self.load_map(cx);
        self.load_light(cx);
        self.take_file_track(cx);
        if cx.settings.source != SourceKind::Walk && self.tracking.truth().is_some() {
            self.tracking.set_truth(None);
        }
    }

    /// Starts indexing the wanted map if it is not loaded or loading, and takes a finished one.
    fn load_map(&mut self, cx: &Context<'_>) {
        let Some(key) = self.wanted() else { return };
        if self.loading.wants(&key) && self.loaded.as_ref().is_none_or(|l| l.key != key) {
            let known = self.plot.known_plans();
            let work = match &key {
                MapKey::Open(_) => self.open.clone().map(|(_, survey, path)| load::Work::Open { survey, path }),
                MapKey::File(path) => Some(load::Work::File(path.clone())),
            };
            if let Some(work) = work {
                let k = key.clone();
                self.loading.start(cx.jobs, "localize map", key.clone(), move |cancel| {
                    Some(load::load(k, work, &known, cancel))
                });
            }
        }
        match self.loading.take(&key) {
            Some(Ok(loaded)) => {
                self.problem = None;
                self.plot.take_plans(&loaded);
                self.loaded = Some(loaded);
            }
            Some(Err(e)) => self.problem = Some(e),
            None => {}
        }
    }

    /// With the Bayes method chosen, puts the loaded map's light map to use: the one made last if it is of
    /// this map, else one a job makes. A file tracked by the other method is tracked again.
    fn load_light(&mut self, cx: &mut Context<'_>) {
        let Some(loaded) = self.loaded.as_ref().filter(|_| self.bayes) else { return };
        let key = loaded.key.clone();
        if self.tracking.bayes().is_some() && self.light_key.as_ref() == Some(&key) {
            return;
        }
        if let Some((_, light)) = self.light_ready.as_ref().filter(|(k, _)| *k == key) {
            let light = Arc::clone(light);
            self.use_light(key, light, cx);
            return;
        }
        if self.light.wants(&key) {
            let survey = Arc::clone(&loaded.map.survey);
            let path = match &key {
                MapKey::File(path) => Some(path.clone()),
                MapKey::Open(_) => self.open.as_ref().and_then(|(_, _, p)| p.clone()),
            };
            self.light_problem = None;
            self.light.start(cx.jobs, "light-field models", key.clone(), move |cancel| {
                let made = load::light_map(&survey, path.as_deref(), cancel).map(Arc::new);
                (!cancel.is_cancelled()).then_some(made)
            });
        }
        match self.light.take(&key) {
            Some(Ok(light)) => {
                self.light_ready = Some((key.clone(), Arc::clone(&light)));
                self.use_light(key, light, cx);
            }
            Some(Err(e)) => {
                self.light_problem = Some(e);
                self.bayes = false;
                // Asked again, it is tried again.
                self.light.cancel();
            }
            None => {}
        }
    }

    fn use_light(&mut self, key: MapKey, light: Arc<LightMap>, cx: &mut Context<'_>) {
        self.tracking.set_bayes(Some(light));
        self.light_key = Some(key);
        self.retrack_if_other_method(cx);
    }

    /// A file tracked by the method not in use now is tracked again (its steps' windows differ too).
    fn retrack_if_other_method(&mut self, cx: &mut Context<'_>) {
        let Some(t) = &self.file_track else { return };
        if t.bayes != self.tracking.bayes().is_some() {
            let path = t.path.clone();
            self.track_file(path, cx);
        }
    }

    /// Whether the Bayes method is chosen, and whether its light map is being made.
    pub fn bayes(&self) -> (bool, bool) {
        (self.bayes, self.light.is_running())
    }

    /// Follows the session's capture: its new detections and its clock (a test feeds them itself).
    pub fn follow(&mut self, found: &[lumisurvey_core::audio::Detection], now_s: f64) {
        let Some(loaded) = &self.loaded else { return };
        self.tracking.advance(found, now_s, &loaded.map.map);
    }

    fn config(&self) -> TrackConfig {
        *self.tracking.config()
    }

    pub fn apply(&mut self, command: LocalizeCommand, cx: &mut Context<'_>) {
        match command {
            LocalizeCommand::UseOpenSurvey => self.follow_open = true,
            LocalizeCommand::ChooseSurvey => {
                cx.out.choose(FileDialog::open_file("Survey to locate against", None, "ron", |path| {
                    LocalizeCommand::OpenSurvey(path).into()
                }));
            }
            LocalizeCommand::OpenSurvey(path) => {
                self.follow_open = false;
                self.file = Some(path);
            }
            LocalizeCommand::Walk => self.start_walk(cx),
            LocalizeCommand::ChooseTrackFile => {
                let start = cx.settings.wav_path.clone();
                cx.out.choose(FileDialog::open_file("WAV file to track", start, "wav", |path| {
                    LocalizeCommand::TrackFile(path).into()
                }));
            }
            LocalizeCommand::TrackFile(path) => self.track_file(path, cx),
            LocalizeCommand::ShowStep(i) => {
                if let Some(t) = &mut self.file_track {
                    t.shown = i.min(t.steps.len().saturating_sub(1));
                }
            }
            LocalizeCommand::SetMethod(method) => self.set_method(method, cx),
            LocalizeCommand::SetBayes => self.bayes = true,
            LocalizeCommand::NextMethod => match (self.bayes, self.config().locate.method) {
                (true, _) => self.set_method(Method::Knn, cx),
                (false, Method::Knn) => self.set_method(Method::Wknn, cx),
                (false, Method::Wknn) => self.bayes = true,
            },
            LocalizeCommand::SetK(k) => {
                let mut config = self.config();
                config.locate.k = k.clamp(1, 50);
                self.reconfigure(config);
            }
            LocalizeCommand::ClickTruth(x, y) => self.tracking.click_truth((x, y)),
            LocalizeCommand::ClearTrail => {
                let truth = self.tracking.truth().cloned();
                self.restart_tracking(cx.session.now_s());
                self.tracking.set_truth(truth);
            }
        }
    }

    /// A nearest-match method, leaving Bayes.
    fn set_method(&mut self, method: Method, cx: &mut Context<'_>) {
        if self.bayes {
            self.leave_bayes();
        }
        let mut config = self.config();
        config.locate.method = method;
        self.reconfigure(config);
        self.retrack_if_other_method(cx);
    }

    /// A new track from `now_s`, by the method in use (a Bayes filter starts afresh).
    fn restart_tracking(&mut self, now_s: f64) {
        let light = self.tracking.bayes().map(|b| Arc::clone(&b.light));
        self.tracking = Tracking::new(self.config(), now_s);
        self.tracking.set_bayes(light);
    }

    fn leave_bayes(&mut self) {
        self.bayes = false;
        self.light_key = None;
        self.tracking.set_bayes(None);
    }

    fn reconfigure(&mut self, config: TrackConfig) {
        if let Some(loaded) = &self.loaded {
            self.tracking.set_config(config, &loaded.map.map);
        }
        // A file tracked by nearest match is located again; one tracked by Bayes is tracked again instead.
        if let (Some(t), Some(loaded)) = (self.file_track.as_mut().filter(|t| !t.bayes), &self.loaded) {
            for step in &mut t.steps {
                step.estimate = loaded.map.map.locate(&step.heard, &config.locate);
            }
        }
    }

    /// Starts a simulated walk through the map's room as the session's source.
    fn start_walk(&mut self, cx: &mut Context<'_>) {
        let Some(loaded) = &self.loaded else {
            cx.out.warn("no survey to walk through yet");
            return;
        };
        self.walks += 1;
        let scene = SurveyScene { seed: self.walks, ..SurveyScene::default() };
        let Some(walk) = scene.walk_through(&loaded.map.survey, WALK_S, WALK_SPEED_MPS, self.walks) else {
            cx.out.warn("the survey does not say where its lamps hang: a walk cannot be simulated through it");
            return;
        };
        let capture = scene.walk_capture(&walk, WALK_S, self.walks);
        self.restart_tracking(0.0);
        self.tracking.set_truth(Some(Truth { walk }));
        self.file_track = None;
        cx.out.ask(SessionCommand::PlayWalk(Box::new(capture)));
        cx.out.say("walking through the survey's room, simulated: every lamp summed at one photodiode");
    }

    /// Decodes and tracks `path` on a job.
    fn track_file(&mut self, path: PathBuf, cx: &mut Context<'_>) {
        let Some(loaded) = &self.loaded else {
            cx.out.warn("no survey to track against yet");
            return;
        };
        let (map, config, file) = (Arc::clone(&loaded.map.map), self.config(), path.clone());
        let light = self.tracking.bayes().map(|b| Arc::clone(&b.light));
        self.tracking_file.start(cx.jobs, "track file", path, move |cancel| {
            let result = (|| {
                // Streamed a block at a time, as the command line's `track` reads it.
                let mut reader = lumisurvey_core::audio::wav::WavReader::open(&file, 0).map_err(|e| format!("{e}"))?;
                let rate = reader.info().sample_rate_hz;
                let decoder = DecoderConfig::new(f64::from(rate)).check().map_err(|e| format!("{e}"))?;
                let mut detections = Vec::new();
                let samples = RobustDecoder::new(&decoder)
                    .push_reader(&mut reader, &mut detections, &|_| ())
                    .map_err(|e| format!("{e}"))?;
                if cancel.is_cancelled() {
                    return Err("cancelled".to_owned());
                }
                let duration_s = samples as f64 / f64::from(rate);
                let steps = match &light {
                    Some(light) => bayes_track(light, &detections, duration_s, &config, &FilterConfig::default()),
                    None => track(&map, &detections, duration_s, &config),
                };
                let shown = steps.len().saturating_sub(1);
                Ok(FileTrack { path: file.clone(), duration_s, shown, steps, bayes: light.is_some() })
            })();
            (!cancel.is_cancelled()).then_some(result)
        });
    }

    fn take_file_track(&mut self, cx: &mut Context<'_>) {
        let Some(path) = self.tracking_file.asked().cloned() else { return };
        match self.tracking_file.take(&path) {
            Some(Ok(track)) => {
                let located = track.steps.iter().filter(|s| s.estimate.is_some()).count();
                cx.out.say(format!("tracked {}: {} steps, {located} located", track.path.display(), track.steps.len()));
                self.file_track = Some(track);
            }
            Some(Err(e)) => cx.out.warn(format!("cannot track {}: {e}", path.display())),
            None => {}
        }
    }
}

impl View for LocalizeView {
    /// The map is kept current, and the track follows the capture (whether this view shows or not).
    fn logic(&mut self, cx: &mut Context<'_>) {
        self.keep_current(cx);
        self.follow(cx.session.fresh_detections(), cx.session.now_s());
    }

    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>) {
        egui::Panel::right("localize").resizable(true).default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                let parts = panel::Parts {
                    follow_open: self.follow_open,
                    file: self.file.as_deref(),
                    loaded: self.loaded.as_ref(),
                    loading: self.loading.is_running(),
                    problem: self.problem.as_deref(),
                    tracking: &self.tracking,
                    file_track: self.file_track.as_ref(),
                    tracking_file: self.tracking_file.is_running(),
                    bayes: self.bayes,
                    fitting: self.light.is_running(),
                    bayes_problem: self.light_problem.as_deref(),
                };
                panel::ui(ui, &parts, cx);
            });
        });
        egui::CentralPanel::default().show(ui, |ui| {
            let shown = self.file_track.as_ref().and_then(|t| t.steps.get(t.shown));
            self.plot.ui(ui, self.loaded.as_ref(), &self.tracking, shown, self.file_track.as_ref(), cx);
        });
    }

    fn action_states(&self, states: &mut ActionStates) {
        let ready = self.loaded.is_some();
        states.enable_if(LocalizeAction::Walk, ready);
        states.enable_if(LocalizeAction::TrackFile, ready);
        let other = match (self.bayes, self.tracking.config().locate.method) {
            (true, _) => "Switch to kNN",
            (false, Method::Knn) => "Switch to weighted kNN",
            (false, Method::Wknn) => "Switch to GP Bayes",
        };
        states.set_text(LocalizeAction::ToggleMethod, other);
    }
}
