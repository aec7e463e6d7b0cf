//! The window: one eframe `App` over one file a panel. Panels draw and return a [`Command`]; the app applies
//! the commands after drawing. Saved settings ([`Settings`]) live apart from the runtime state (the capture,
//! its copies, the frozen window, the open survey), which is never saved.
//!
//! Two views share the window: Live (the signal, or frozen, the debugger) and Survey (the floor plan and
//! the surveying panel); the source panel and the table of beacons heard stay with both.

mod panels;
mod session;
mod settings;
mod theme;
mod views;
mod widgets;

use panels::beacons as beacons_panel;
use panels::source as source_panel;
use panels::status_bar;
use session::data as view;
use views::live as live_panel;
use views::live::debugger as debugger_panel;
pub use views::survey::document;
use views::survey::panel as survey_panel;
pub use views::survey::plan as plan_panel;
use views::survey::tagging;

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use lumisurvey_core::audio::DecoderConfig;
use lumisurvey_core::audio::wav::{read_wav, write_wav};
use lumisurvey_core::survey::journal::Recovered;
use lumisurvey_core::survey::{Edit, Survey};

use crate::capture::{Capture, CaptureConfig, CaptureEvent, DeviceInfo, Source, WavSource, input_devices};
use document::Document;
pub use settings::{Settings, SimSettings, SourceKind, View};
use tagging::Tagging;
pub use theme::Theme;
use view::{BeaconTable, Frozen, Meter, Window};

/// The key eframe saves the settings under.
const SETTINGS_KEY: &str = "lumisurvey-settings";
/// Seconds of samples the capture keeps for the window: the longest view and some to spare.
const SCOPE_S: f64 = 12.0;
/// A frozen window holds at least this much, seconds.
const FREEZE_MIN_S: f64 = 0.5;
/// With the "microphone, else simulated" source: how long a device may take to deliver its first sample.
const AUTO_FIRST_SAMPLE: Duration = Duration::from_secs(4);

/// What a panel asks the app to do.
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub enum Command {
    Start,
    Stop,
    /// Stop and start again with the current settings (after a device error, or new decoder settings).
    Restart,
    RefreshDevices,
    /// The simulated beacon's sliders moved.
    UpdateSimulation,
    LoadWav(PathBuf),
    WavPause(bool),
    WavLoop(bool),
    WavSeek(f64),
    Freeze,
    Resume,
    ToggleRecording,
    GuessChipRate,
    UseChipRate(f64),
    ExportWindowWav,
    ExportBits,
    ClearTable,
    /// Open the file dialog for a WAV file to replay.
    ChooseWav,
    /// Open the folder dialog for where recordings and exports go.
    ChooseExportFolder,
    SetExportFolder(PathBuf),
    ShowView(View),
    /// Survey files; the unsaved-changes prompt comes first where work would be lost.
    NewSurvey,
    ChooseOpenSurvey,
    OpenSurvey(PathBuf),
    SaveSurvey,
    ChooseSaveSurveyAs,
    SaveSurveyAs(PathBuf),
    /// An edit of the open survey, journaled and undoable.
    Edit(Edit),
    Undo,
    Redo,
    DeleteSelected,
    SetTagSpot(f64, f64),
    StartTag,
    StartWalk,
    EndWalk(f64, f64),
    AcceptTag,
    DiscardTag,
    ChooseFloorPlan,
    AddFloor(PathBuf),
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

/// What an open file dialog is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DialogPurpose {
    OpenWav,
    ExportFolder,
    OpenSurvey,
    SaveSurveyAs,
    FloorPlan,
}

/// How the capture is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    Stopped,
    Starting,
    Running { device: String, sample_rate_hz: u32, channels: u16 },
    Failed(String),
}

/// Frame times and detection delays, for the status bar and the log.
#[derive(Debug, Default)]
pub struct Perf {
    /// CPU time of the last frames' `logic` and `ui`, milliseconds.
    frame_ms: VecDeque<f64>,
    /// Delay from a frame's last sample to its row in the table, milliseconds (sources with a clock).
    delay_ms: VecDeque<f64>,
    last_log: Option<Instant>,
}

const PERF_HISTORY: usize = 600;

impl Perf {
    fn push(queue: &mut VecDeque<f64>, value: f64) {
        if queue.len() == PERF_HISTORY {
            queue.pop_front();
        }
        queue.push_back(value);
    }

    /// `(median, max)` of the last values.
    pub fn stats(queue: &VecDeque<f64>) -> Option<(f64, f64)> {
        let mut v: Vec<f64> = queue.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        Some((*v.get(v.len() / 2)?, *v.last()?))
    }

    pub fn frame_stats(&self) -> Option<(f64, f64)> {
        Self::stats(&self.frame_ms)
    }

    pub fn delay_stats(&self) -> Option<(f64, f64)> {
        Self::stats(&self.delay_ms)
    }
}

/// The application.
pub struct LumiApp {
    pub settings: Settings,
    devices: Option<Result<Vec<DeviceInfo>, String>>,
    capture: Option<Capture>,
    pub status: Status,
    /// When the capture started, and whether a sample has come since.
    started_at: Option<Instant>,
    first_sample: bool,
    wav: Option<WavSource>,
    live: Window,
    meter: Meter,
    pub table: BeaconTable,
    pub frozen: Option<Frozen>,
    source_panel: source_panel::SourcePanel,
    pub debugger: debugger_panel::DebuggerPanel,
    /// A message for the user: what was saved where, or what went wrong.
    pub notice: Option<(String, bool)>,
    recording: Option<PathBuf>,
    pub perf: Perf,
    /// The open survey, its plan view and surveying panel, and the tag in progress.
    pub doc: Document,
    pub plan: plan_panel::PlanPanel,
    survey_panel: survey_panel::SurveyPanel,
    pub tag_spot: Option<(f64, f64)>,
    pub tagging: Option<Tagging>,
    /// A journal found at start, waiting for the user's answer.
    pub recovery: Option<(PathBuf, anyhow::Result<Recovered>)>,
    /// Unsaved changes would be lost by this: the prompt is showing.
    pub unsaved_prompt: Option<Then>,
    /// What to do once a "Save as" started by the prompt has saved.
    after_save: Option<Then>,
    /// The user chose to quit: the next close request is let through.
    allow_close: bool,
    data_dir: PathBuf,
    scratch: Vec<[f64; 2]>,
    repaint: Option<egui::Context>,
    show_shortcuts: bool,
    file_dialog: Option<(DialogPurpose, egui_file::FileDialog)>,
    /// The sample count last seen, and when it last grew: a device that stops delivering shows.
    samples_seen: (u64, Option<Instant>),
}

impl std::fmt::Debug for LumiApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LumiApp")
            .field("settings", &self.settings)
            .field("status", &self.status)
            .finish_non_exhaustive()
    }
}

impl LumiApp {
    /// The app with these settings; nothing runs until [`Self::apply`]`(Command::Start)` or the first frame.
    pub fn new(settings: Settings) -> Self {
        Self::with_data_dir(settings, document::default_data_dir())
    }

    /// The app keeping its journal of unsaved surveys in `data_dir`. Opens the last survey (the first time,
    /// the embedded demo) and offers to recover a journal left behind.
    pub fn with_data_dir(settings: Settings, data_dir: PathBuf) -> Self {
        let mut notice = None;
        let doc = match &settings.survey_path {
            Some(path) => Document::open(path, data_dir.clone()).unwrap_or_else(|e| {
                notice = Some((format!("{e:#}: opened the demo survey instead"), true));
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
        let mut plan = plan_panel::PlanPanel::new();
        plan.reset(&doc);
        plan.heat_beacon = doc.survey.beacons.first().map(|b| b.id);
        Self {
            source_panel: source_panel::SourcePanel::new(&settings),
            settings,
            devices: None,
            capture: None,
            status: Status::Stopped,
            started_at: None,
            first_sample: false,
            wav: None,
            live: Window::default(),
            meter: Meter::default(),
            table: BeaconTable::default(),
            frozen: None,
            debugger: debugger_panel::DebuggerPanel::default(),
            notice,
            recording: None,
            perf: Perf::default(),
            doc,
            plan,
            survey_panel: survey_panel::SurveyPanel::default(),
            tag_spot: None,
            tagging: None,
            recovery,
            unsaved_prompt: None,
            after_save: None,
            allow_close: false,
            data_dir,
            scratch: Vec::new(),
            repaint: None,
            show_shortcuts: false,
            file_dialog: None,
            samples_seen: (0, None),
        }
    }

    /// Seconds since the source last delivered a sample, when it should be delivering (not a paused or
    /// finished WAV file) and has been silent for more than a second.
    pub fn stalled_s(&self) -> Option<f64> {
        if !matches!(self.status, Status::Running { .. }) {
            return None;
        }
        let waiting = self.settings.source == SourceKind::Wav
            && self.wav.as_ref().is_some_and(|w| w.player.is_paused() || w.player.has_ended());
        let since = self.samples_seen.1.or(self.started_at)?;
        let silent = since.elapsed().as_secs_f64();
        (!waiting && silent > 1.0).then_some(silent)
    }

    /// The app as eframe creates it: the saved settings (less what the command line overrides), the
    /// theme, and the capture started.
    pub fn from_storage(cc: &eframe::CreationContext<'_>, overrides: Overrides) -> Self {
        let mut settings: Settings =
            cc.storage.and_then(|s| eframe::get_value::<Settings>(s, SETTINGS_KEY)).unwrap_or_default().sanitized();
        if let Some(source) = overrides.source {
            settings.source = source;
        }
        if let Some(wav) = overrides.wav {
            settings.source = SourceKind::Wav;
            settings.wav_path = Some(wav);
        }
        if let Some(window_s) = overrides.window_s.filter(|w| w.is_finite()) {
            settings.window_s = window_s.clamp(settings::WINDOW_RANGE_S.0, settings::WINDOW_RANGE_S.1);
        }
        settings.theme.apply(&cc.egui_ctx);
        let mut app = Self::new(settings);
        app.repaint = Some(cc.egui_ctx.clone());
        app.apply(Command::Start);
        app
    }

    /// Wakes this context when the capture has news (the window, or a test's harness).
    pub fn set_repaint_context(&mut self, ctx: egui::Context) {
        self.repaint = Some(ctx);
    }

    pub fn is_capturing(&self) -> bool {
        self.capture.is_some()
    }

    pub fn dropped_samples(&self) -> u64 {
        self.capture.as_ref().map_or(0, Capture::dropped_samples)
    }

    /// The decoder settings, at the rate the source delivers (the decoder is told the real one at start).
    fn decoder_config(&self) -> DecoderConfig {
        let s = &self.settings;
        DecoderConfig {
            mode: s.mode,
            chip_rate_hz: s.chip_rate_hz,
            pattern_bits: s.pattern_bits,
            inverted: s.inverted,
            ..DecoderConfig::new(48_000.0)
        }
    }

    fn source(&self, kind: SourceKind) -> anyhow::Result<Source> {
        let s = &self.settings;
        Ok(match kind {
            SourceKind::Auto | SourceKind::Device => {
                Source::Device { name: s.device.clone(), sample_rate_hz: s.sample_rate_hz }
            }
            SourceKind::Simulated => {
                let scene = s.sim.scene(s.chip_rate_hz).map_err(|e| anyhow::anyhow!("simulated beacon: {e}"))?;
                Source::Simulated(scene.capture())
            }
            SourceKind::Wav => match &self.wav {
                Some(wav) => Source::Wav(wav.clone()),
                None => anyhow::bail!("no WAV file loaded: give its path and press Load"),
            },
        })
    }

    fn start(&mut self) {
        self.stop();
        if self.settings.source == SourceKind::Wav && self.wav.is_none() {
            if let Some(path) = self.settings.wav_path.clone() {
                self.load_wav(&path);
            }
        }
        let kind = self.settings.source;
        let result = self.source(kind).and_then(|source| self.start_source(source));
        match result {
            Ok(()) => {}
            Err(e) if kind == SourceKind::Auto => self.fall_back_to_simulated(&format!("{e:#}")),
            Err(e) => self.status = Status::Failed(format!("{e:#}")),
        }
    }

    fn start_source(&mut self, source: Source) -> anyhow::Result<()> {
        let config = CaptureConfig {
            source,
            channel: self.settings.channel,
            decoder: self.decoder_config(),
            sample_limit_s: None,
            scope_s: Some(SCOPE_S),
        };
        let waker = self.repaint.clone().map(|ctx| Arc::new(move || ctx.request_repaint()) as crate::capture::Waker);
        let capture = Capture::start(&config, waker)?;
        self.capture = Some(capture);
        self.status = Status::Starting;
        self.started_at = Some(Instant::now());
        self.first_sample = false;
        self.samples_seen = (0, None);
        self.table = BeaconTable::default();
        self.meter = Meter::default();
        self.live = Window::default();
        Ok(())
    }

    fn fall_back_to_simulated(&mut self, why: &str) {
        self.stop();
        self.notice = Some((format!("No microphone ({why}): playing a simulated beacon."), false));
        match self.source(SourceKind::Simulated).and_then(|s| self.start_source(s)) {
            Ok(()) => self.settings.source = SourceKind::Simulated,
            Err(e) => self.status = Status::Failed(format!("{e:#}")),
        }
    }

    fn stop(&mut self) {
        self.finish_recording();
        self.capture = None;
        self.status = Status::Stopped;
    }

    fn load_wav(&mut self, path: &Path) {
        match read_wav(path, self.settings.channel) {
            Ok(audio) => {
                let wav = WavSource::new(path.to_owned(), audio);
                wav.player.set_looping(self.settings.wav_loop);
                self.wav = Some(wav);
                self.settings.wav_path = Some(path.to_owned());
            }
            Err(e) => {
                self.wav = None;
                self.notice = Some((format!("{e}"), true));
            }
        }
    }

    fn finish_recording(&mut self) {
        let Some(capture) = &self.capture else { return };
        if self.recording.take().is_some() {
            self.notice = Some(match capture.stop_recording() {
                Ok(Some(path)) => (format!("Recorded to {}", path.display()), false),
                Ok(None) => ("The recording had already stopped.".into(), true),
                Err(e) => (format!("{e:#}"), true),
            });
        }
    }

    /// A new file in the export folder, named by what it holds and the time (UTC), never an existing one.
    fn export_path(&self, what: &str, extension: &str) -> PathBuf {
        let dir = self.settings.export_dir.clone().unwrap_or_default();
        let stamp = utc_stamp(std::time::SystemTime::now());
        let mut path = dir.join(format!("lumisurvey-{what}-{stamp}.{extension}"));
        let mut n = 2;
        while path.exists() || path.with_extension(format!("{extension}.partial")).exists() {
            path = dir.join(format!("lumisurvey-{what}-{stamp}-{n}.{extension}"));
            n += 1;
        }
        path
    }

    /// Applies a command a panel or a shortcut gave.
    pub fn apply(&mut self, command: Command) {
        match command {
            Command::Start | Command::Restart => self.start(),
            Command::Stop => self.stop(),
            Command::RefreshDevices => {
                self.devices = Some(input_devices().map_err(|e| format!("{e:#}")));
            }
            Command::UpdateSimulation => {
                if let (Some(capture), SourceKind::Simulated) = (&self.capture, self.settings.source) {
                    match self.settings.sim.scene(self.settings.chip_rate_hz) {
                        Ok(scene) => capture.update_simulation(scene.capture()),
                        Err(e) => self.notice = Some((format!("simulated beacon: {e}"), true)),
                    }
                }
            }
            Command::LoadWav(path) => {
                self.load_wav(&path);
                if self.wav.is_some() {
                    self.settings.source = SourceKind::Wav;
                    self.start();
                }
            }
            Command::WavPause(paused) => {
                if let Some(w) = &self.wav {
                    w.player.set_paused(paused);
                }
            }
            Command::WavLoop(looping) => {
                self.settings.wav_loop = looping;
                if let Some(w) = &self.wav {
                    w.player.set_looping(looping);
                }
            }
            Command::WavSeek(t_s) => {
                if let Some(w) = &self.wav {
                    w.player.seek((t_s.max(0.0) * f64::from(w.sample_rate_hz)) as u64);
                }
            }
            Command::Freeze => {
                // Hold more than the view shows, so that whole frames around it can be panned to.
                let mut window = self.live.clone();
                if let Some(Ok(scope)) = self.capture.as_ref().and_then(|c| c.scope()).map(|s| s.try_lock()) {
                    window.copy_from(&scope, self.settings.window_s.max(FREEZE_MIN_S));
                }
                if !window.samples.is_empty() {
                    let frozen = Frozen::new(window, &self.decoder_config());
                    self.debugger.reset(&frozen, self.settings.window_s);
                    self.frozen = Some(frozen);
                }
            }
            Command::Resume => self.frozen = None,
            Command::ToggleRecording => self.toggle_recording(),
            Command::GuessChipRate => {
                if let Some(f) = &mut self.frozen {
                    if f.guess_chip_rate().is_none() {
                        self.notice = Some(("No chip rate stands out in this window.".into(), true));
                    }
                }
            }
            Command::UseChipRate(hz) => {
                self.settings.chip_rate_hz = hz.round();
                self.source_panel = source_panel::SourcePanel::new(&self.settings);
                self.start();
            }
            Command::ExportWindowWav => self.export_window_wav(),
            Command::ExportBits => self.export_bits(),
            Command::ClearTable => self.table = BeaconTable::default(),
            Command::ChooseWav => {
                let start = self.settings.wav_path.clone().or_else(|| self.settings.export_dir.clone());
                let is_wav = |p: &Path| p.is_dir() || p.extension().is_some_and(|e| e.eq_ignore_ascii_case("wav"));
                let mut dialog = egui_file::FileDialog::open_file();
                if let Some(start) = start {
                    dialog = dialog.initial_path(start);
                }
                let mut dialog = dialog
                    .title("Open a WAV file")
                    .show_files_filter(Box::new(move |p: &Path| is_wav(p)))
                    .show_rename(false)
                    .show_new_folder(false);
                dialog.open();
                self.file_dialog = Some((DialogPurpose::OpenWav, dialog));
            }
            Command::ChooseExportFolder => {
                let mut dialog = egui_file::FileDialog::select_folder().title("Where recordings and exports go");
                if let Some(dir) = self.settings.export_dir.clone() {
                    dialog = dialog.initial_path(dir);
                }
                dialog.open();
                self.file_dialog = Some((DialogPurpose::ExportFolder, dialog));
            }
            Command::SetExportFolder(dir) => self.settings.export_dir = Some(dir),
            Command::ShowView(view) => self.settings.view = view,
            survey => self.apply_survey(survey),
        }
    }

    fn dialog_ui(&mut self, ctx: &egui::Context, commands: &mut Vec<Command>) {
        let Some((purpose, dialog)) = &mut self.file_dialog else { return };
        dialog.show(ctx);
        if dialog.selected() {
            if let Some(path) = dialog.path().map(Path::to_path_buf) {
                commands.push(match purpose {
                    DialogPurpose::OpenWav => {
                        self.source_panel.set_wav_path(&path);
                        Command::LoadWav(path)
                    }
                    DialogPurpose::ExportFolder => Command::SetExportFolder(path),
                    DialogPurpose::OpenSurvey => Command::OpenSurvey(path),
                    DialogPurpose::SaveSurveyAs => Command::SaveSurveyAs(path),
                    DialogPurpose::FloorPlan => Command::AddFloor(path),
                });
            }
            self.file_dialog = None;
        } else if !dialog.visible() {
            if *purpose == DialogPurpose::SaveSurveyAs {
                self.after_save = None;
            }
            self.file_dialog = None;
        }
    }

    fn toggle_recording(&mut self) {
        if self.recording.is_some() {
            self.finish_recording();
            return;
        }
        let Some(capture) = &self.capture else {
            self.notice = Some(("Start a capture to record it.".into(), true));
            return;
        };
        let path = self.export_path("recording", "wav");
        match capture.start_recording(&path) {
            Ok(()) => self.recording = Some(path),
            Err(e) => self.notice = Some((format!("{e:#}"), true)),
        }
    }

    fn export_window_wav(&mut self) {
        let Some(f) = &self.frozen else { return };
        let path = self.export_path("window", "wav");
        let rate = f.window.sample_rate_hz.round() as u32;
        let result = write_wav(&path, &f.window.samples, rate, lumisurvey_core::audio::wav::SampleFormat::Float32);
        self.notice = Some(match result {
            Ok(()) => (format!("Saved the window to {}", path.display()), false),
            Err(e) => (e.to_string(), true),
        });
    }

    fn export_bits(&mut self) {
        let Some(f) = &self.frozen else { return };
        let path = self.export_path("bits", "txt");
        let result = crate::files::write_atomically(&path, f.bits_text().as_bytes());
        self.notice = Some(match result {
            Ok(()) => (format!("Saved the bits to {}", path.display()), false),
            Err(e) => (format!("{e:#}"), true),
        });
    }

    /// Takes what the capture sent: detections into the table, a failure into the status. Never waits.
    pub fn logic(&mut self, ctx: &egui::Context) {
        let started = Instant::now();
        let mut events = Vec::new();
        if let Some(capture) = &self.capture {
            events.extend(capture.events());
        }
        for event in events {
            match event {
                CaptureEvent::Started { device, sample_rate_hz, channels } => {
                    self.status = Status::Running { device, sample_rate_hz, channels };
                }
                CaptureEvent::Detections(found) => {
                    if let Some(t) = &mut self.tagging {
                        t.add(&found);
                    }
                    let now = Instant::now();
                    for d in &found {
                        self.table.add(d);
                        let frame_s = self.frame_duration_s(d.chip_rate_hz);
                        let end = (d.t_s + frame_s) * self.live.sample_rate_hz.max(1.0);
                        if let Some(due) = self.capture.as_ref().and_then(|c| c.sample_due(end)) {
                            let delay = now.checked_duration_since(due).unwrap_or_default();
                            Perf::push(&mut self.perf.delay_ms, delay.as_secs_f64() * 1e3);
                        }
                    }
                }
                CaptureEvent::Failed(message) => {
                    self.finish_recording();
                    self.capture = None;
                    self.status = Status::Failed(message);
                }
                CaptureEvent::RecordingFailed(message) => {
                    self.recording = None;
                    self.notice = Some((message, true));
                }
                CaptureEvent::Finished(_) => {}
            }
        }
        if let Some(scope) = self.capture.as_ref().and_then(|c| c.scope()) {
            // Never wait on the decode thread: if it holds the lock, draw last frame's copy.
            if let Ok(scope) = scope.try_lock() {
                self.live.copy_from(&scope, self.settings.window_s);
                if scope.written() != self.samples_seen.0 {
                    self.samples_seen = (scope.written(), Some(Instant::now()));
                }
            }
            if !self.live.samples.is_empty() {
                self.first_sample = true;
                self.meter.update(&self.live);
            }
        }
        if let Some(t) = &mut self.tagging {
            t.advance(self.live.end_s());
        }
        let waiting = self.settings.source == SourceKind::Auto && !self.first_sample && self.capture.is_some();
        if waiting && self.started_at.is_some_and(|t| t.elapsed() > AUTO_FIRST_SAMPLE) {
            self.fall_back_to_simulated("the default input gave no samples");
        }
        if self.capture.is_some() && self.frozen.is_none() {
            ctx.request_repaint_after(Duration::from_millis(16));
        }
        self.log_perf();
        Perf::push(&mut self.perf.frame_ms, started.elapsed().as_secs_f64() * 1e3);
    }

    fn frame_duration_s(&self, chip_rate_hz: f64) -> f64 {
        let config = DecoderConfig { chip_rate_hz, ..self.decoder_config() };
        config.check().map_or(0.0, |c| c.frame_duration_s())
    }

    fn log_perf(&mut self) {
        let now = Instant::now();
        if self.perf.last_log.is_some_and(|t| now - t < Duration::from_secs(10)) {
            return;
        }
        self.perf.last_log = Some(now);
        if let (Some((frame_median, frame_max)), rss) = (self.perf.frame_stats(), resident_memory_bytes()) {
            let delay = self
                .perf
                .delay_stats()
                .map_or_else(String::new, |(m, x)| format!(", detection to table: median {m:.1} ms, max {x:.1} ms"));
            log::info!(
                "ui: frame CPU median {frame_median:.2} ms, max {frame_max:.2} ms{delay}, resident memory {:.1} MiB, dropped samples {}",
                rss.unwrap_or(0) as f64 / (1024.0 * 1024.0),
                self.dropped_samples()
            );
        }
    }

    /// Draws the whole window.
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let started = Instant::now();
        let mut commands = Vec::new();
        self.shortcuts(ui.ctx(), &mut commands);
        let wants_devices = matches!(self.settings.source, SourceKind::Auto | SourceKind::Device);
        if wants_devices && self.devices.is_none() {
            commands.push(Command::RefreshDevices);
        }
        egui::Panel::top("menu").show(ui, |ui| {
            egui::MenuBar::new().ui(ui, |ui| self.menu_ui(ui, &mut commands));
        });
        egui::Panel::bottom("status").show(ui, |ui| {
            status_bar::ui(ui, self, &mut commands);
        });
        egui::Panel::left("source").resizable(true).default_size(290.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                let running = self.capture.is_some();
                if let Some(c) =
                    self.source_panel.ui(ui, &mut self.settings, self.devices.as_ref(), self.wav.as_ref(), running)
                {
                    commands.push(c);
                }
            });
        });
        let labels = self.labels();
        egui::Panel::bottom("beacons").resizable(true).default_size(170.0).show(ui, |ui| {
            if let Some(c) = beacons_panel::ui(ui, &self.table, &labels, self.live.end_s()) {
                commands.push(c);
            }
        });
        if self.settings.view == View::Survey {
            self.survey_view_ui(ui, &mut commands);
        } else {
            self.live_view_ui(ui, &mut commands);
        }
        if self.show_shortcuts {
            egui::Window::new("Shortcuts").open(&mut self.show_shortcuts).show(ui.ctx(), |ui| {
                egui::Grid::new("shortcuts").show(ui, |ui| {
                    for (keys, what) in SHORTCUTS {
                        ui.monospace(*keys);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
            });
        }
        self.prompts_ui(ui.ctx(), &mut commands);
        self.dialog_ui(ui.ctx(), &mut commands);
        let theme = self.settings.theme;
        for c in commands {
            self.apply(c);
        }
        if theme != self.settings.theme {
            self.settings.theme.apply(ui.ctx());
        }
        if let Some(last) = self.perf.frame_ms.back_mut() {
            *last += started.elapsed().as_secs_f64() * 1e3;
        }
    }

    fn live_view_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        egui::CentralPanel::default().show(ui, |ui| {
            let command = match &mut self.frozen {
                Some(frozen) => self.debugger.ui(ui, frozen, &mut self.scratch),
                None => live_panel::ui(
                    ui,
                    &mut self.settings,
                    &self.live,
                    &self.meter,
                    &self.table,
                    self.recording.is_some(),
                    &mut self.scratch,
                ),
            };
            if let Some(c) = command {
                commands.push(c);
            }
        });
    }

    fn menu_ui(&mut self, ui: &mut egui::Ui, commands: &mut Vec<Command>) {
        ui.menu_button("File", |ui| {
            if ui.add(egui::Button::new("New survey").shortcut_text("Ctrl+N")).clicked() {
                commands.push(Command::NewSurvey);
            }
            if ui.add(egui::Button::new("Open survey...").shortcut_text("Ctrl+Shift+O")).clicked() {
                commands.push(Command::ChooseOpenSurvey);
            }
            ui.menu_button("Open recent", |ui| {
                if self.settings.recent_surveys.is_empty() {
                    ui.label("None yet.");
                }
                for path in &self.settings.recent_surveys {
                    if ui.button(path.display().to_string()).clicked() {
                        commands.push(Command::OpenSurvey(path.clone()));
                    }
                }
            });
            if ui.add(egui::Button::new("Save survey").shortcut_text("Ctrl+S")).clicked() {
                commands.push(Command::SaveSurvey);
            }
            if ui.add(egui::Button::new("Save survey as...").shortcut_text("Ctrl+Shift+S")).clicked() {
                commands.push(Command::ChooseSaveSurveyAs);
            }
            ui.separator();
            let recording = if self.recording.is_some() { "Stop recording" } else { "Record to WAV" };
            if ui.add(egui::Button::new(recording).shortcut_text("Ctrl+R")).clicked() {
                commands.push(Command::ToggleRecording);
            }
            ui.add_enabled_ui(self.frozen.is_some(), |ui| {
                if ui.add(egui::Button::new("Export window as WAV").shortcut_text("Ctrl+E")).clicked() {
                    commands.push(Command::ExportWindowWav);
                }
                if ui.add(egui::Button::new("Export bits as text").shortcut_text("Ctrl+B")).clicked() {
                    commands.push(Command::ExportBits);
                }
            });
            ui.separator();
            if ui.add(egui::Button::new("Open WAV file...").shortcut_text("Ctrl+O")).clicked() {
                commands.push(Command::ChooseWav);
            }
            let folder = self
                .settings
                .export_dir
                .as_ref()
                .map_or_else(|| "the start folder".into(), |d| d.display().to_string());
            if ui.button("Export folder...").on_hover_text(format!("Now: {folder}")).clicked() {
                commands.push(Command::ChooseExportFolder);
            }
            ui.separator();
            if ui.button("Quit").clicked() {
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
        });
        ui.menu_button("Edit", |ui| {
            let undo = self.doc.history.next_undo().map_or_else(|| "Undo".to_owned(), |w| format!("Undo {w}"));
            if ui
                .add_enabled(self.doc.history.next_undo().is_some(), egui::Button::new(undo).shortcut_text("Ctrl+Z"))
                .clicked()
            {
                commands.push(Command::Undo);
            }
            let redo = self.doc.history.next_redo().map_or_else(|| "Redo".to_owned(), |w| format!("Redo {w}"));
            if ui
                .add_enabled(
                    self.doc.history.next_redo().is_some(),
                    egui::Button::new(redo).shortcut_text("Ctrl+Shift+Z"),
                )
                .clicked()
            {
                commands.push(Command::Redo);
            }
        });
        ui.menu_button("View", |ui| {
            ui.radio_value(&mut self.settings.view, View::Live, "Live signal (F2)");
            ui.radio_value(&mut self.settings.view, View::Survey, "Survey plan (F3)");
            ui.separator();
            let freeze = if self.frozen.is_some() { "Resume" } else { "Freeze" };
            if ui.add(egui::Button::new(freeze).shortcut_text("Space")).clicked() {
                commands.push(if self.frozen.is_some() { Command::Resume } else { Command::Freeze });
            }
            if ui.add(egui::Button::new("Clear the beacon table").shortcut_text("Ctrl+L")).clicked() {
                commands.push(Command::ClearTable);
            }
            ui.separator();
            for theme in Theme::ALL {
                ui.radio_value(&mut self.settings.theme, theme, theme.label());
            }
        });
        ui.menu_button("Help", |ui| {
            if ui.button("Keyboard shortcuts").clicked() {
                self.show_shortcuts = true;
            }
            ui.label(concat!("lumisurvey ", env!("CARGO_PKG_VERSION")));
        });
        ui.separator();
        ui.selectable_value(&mut self.settings.view, View::Live, "Live");
        ui.selectable_value(&mut self.settings.view, View::Survey, "Survey");
    }

    fn shortcuts(&mut self, ctx: &egui::Context, commands: &mut Vec<Command>) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        if self.recovery.is_some() || self.unsaved_prompt.is_some() {
            // A prompt is waiting for its answer: no edit may change what it is about.
            return;
        }
        // Plain keys act only when no text field has the keyboard.
        let typing = ctx.memory(|m| m.focused().is_some());
        let ctrl = |key| KeyboardShortcut::new(Modifiers::COMMAND, key);
        let plain = |key| KeyboardShortcut::new(Modifiers::NONE, key);
        ctx.input_mut(|i| {
            let ctrl_shift = |key| KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, key);
            // The shifted ones first: consume_shortcut ignores extra modifiers.
            if i.consume_shortcut(&ctrl_shift(Key::Z)) || i.consume_shortcut(&ctrl(Key::Y)) {
                commands.push(Command::Redo);
            }
            if i.consume_shortcut(&ctrl(Key::Z)) {
                commands.push(Command::Undo);
            }
            if i.consume_shortcut(&ctrl_shift(Key::S)) {
                commands.push(Command::ChooseSaveSurveyAs);
            }
            if i.consume_shortcut(&ctrl(Key::S)) {
                commands.push(Command::SaveSurvey);
            }
            if i.consume_shortcut(&ctrl_shift(Key::O)) {
                commands.push(Command::ChooseOpenSurvey);
            }
            if i.consume_shortcut(&ctrl(Key::N)) {
                commands.push(Command::NewSurvey);
            }
            if i.consume_shortcut(&plain(Key::F2)) {
                commands.push(Command::ShowView(View::Live));
            }
            if i.consume_shortcut(&plain(Key::F3)) {
                commands.push(Command::ShowView(View::Survey));
            }
            if i.consume_shortcut(&ctrl(Key::R)) {
                commands.push(Command::ToggleRecording);
            }
            if i.consume_shortcut(&ctrl(Key::E)) {
                commands.push(Command::ExportWindowWav);
            }
            if i.consume_shortcut(&ctrl(Key::B)) {
                commands.push(Command::ExportBits);
            }
            if i.consume_shortcut(&ctrl(Key::G)) {
                commands.push(Command::GuessChipRate);
            }
            if i.consume_shortcut(&ctrl(Key::L)) {
                commands.push(Command::ClearTable);
            }
            if i.consume_shortcut(&ctrl(Key::O)) {
                commands.push(Command::ChooseWav);
            }
            if i.consume_shortcut(&plain(Key::F5)) {
                commands.push(Command::Restart);
            }
            if typing {
                return;
            }
            if self.settings.view == View::Survey {
                if i.consume_shortcut(&plain(Key::Delete)) {
                    commands.push(Command::DeleteSelected);
                }
                if i.consume_shortcut(&plain(Key::P)) {
                    self.plan.mode = plan_panel::ClickMode::Tag;
                }
                // The surveyor's hands are busy: tag, accept and discard from the keyboard.
                match &self.tagging {
                    None if i.consume_shortcut(&plain(Key::T)) => commands.push(Command::StartTag),
                    Some(t) if t.is_done() && i.consume_shortcut(&plain(Key::Enter)) => {
                        commands.push(Command::AcceptTag);
                    }
                    Some(_) if i.consume_shortcut(&plain(Key::Escape)) => commands.push(Command::DiscardTag),
                    _ => {}
                }
            }
            if i.consume_shortcut(&plain(Key::Space)) {
                commands.push(if self.frozen.is_some() { Command::Resume } else { Command::Freeze });
            }
            let (lo, hi) = settings::WINDOW_RANGE_S;
            if i.consume_shortcut(&plain(Key::Plus)) || i.consume_shortcut(&plain(Key::Equals)) {
                self.settings.window_s = (self.settings.window_s * 2.0).min(hi);
            }
            if i.consume_shortcut(&plain(Key::Minus)) {
                self.settings.window_s = (self.settings.window_s / 2.0).max(lo);
            }
        });
    }
}

/// The keyboard shortcuts, as the Help menu lists them.
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("F2 / F3", "the live signal / the survey plan"),
    ("Ctrl+N", "new survey"),
    ("Ctrl+Shift+O", "open a survey"),
    ("Ctrl+S / Ctrl+Shift+S", "save the survey / save it as"),
    ("Ctrl+Z / Ctrl+Shift+Z", "undo / redo an edit of the survey"),
    ("Delete", "delete the selected fingerprint"),
    ("P", "pick the spot to tag on the plan"),
    ("T / Enter / Esc", "tag the spot / accept the tag / discard it"),
    ("Space", "freeze the view / resume"),
    ("+ / -", "longer / shorter window"),
    ("F5", "restart the capture"),
    ("Ctrl+R", "start / stop recording to WAV"),
    ("Ctrl+G", "guess the chip rate of the frozen window"),
    ("Ctrl+E", "export the frozen window as WAV"),
    ("Ctrl+B", "export the frozen window's bits as text"),
    ("Ctrl+L", "clear the beacon table"),
    ("Ctrl+O", "open a WAV file to replay"),
    ("Click / Shift+click", "place cursor A / B on a frozen window"),
];

impl eframe::App for LumiApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        LumiApp::logic(self, ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, SETTINGS_KEY, &self.settings);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        // A recording in progress is completed, not lost.
        self.finish_recording();
    }
}

/// The embedded default survey: `surveys/demo.ron`, built into the binary so that a fresh install opens it.
pub const DEMO_SURVEY: &str = include_str!("../../../surveys/demo.ron");

/// The embedded demo survey, with no file: "Save as" gives it one.
fn demo_document(data_dir: PathBuf) -> Document {
    let survey =
        lumisurvey_core::survey::load_str(DEMO_SURVEY, "surveys/demo.ron").unwrap_or_else(|_| Survey::new("demo"));
    Document::new(survey, None, data_dir)
}

/// `20261214-163012`: a UTC time for file names.
fn utc_stamp(time: std::time::SystemTime) -> String {
    // From `2026-12-14T16:30:12Z`.
    let rfc3339 = lumisurvey_core::survey::utc_rfc3339(time);
    rfc3339.chars().filter(|c| !matches!(c, '-' | ':' | 'Z')).map(|c| if c == 'T' { '-' } else { c }).collect()
}

/// The process's resident memory, from `/proc/self/statm` (Linux).
pub fn resident_memory_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// What the command line says over the saved settings.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub source: Option<SourceKind>,
    pub wav: Option<PathBuf>,
    pub window_s: Option<f64>,
}

/// Opens the window on the saved settings (the first time: the microphone, else a simulated beacon).
pub fn run(overrides: Overrides) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("lumisurvey")
            .with_app_id("lumisurvey")
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([640.0, 420.0]),
        ..Default::default()
    };
    eframe::run_native("lumisurvey", options, Box::new(|cc| Ok(Box::new(LumiApp::from_storage(cc, overrides)))))
        .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}

#[cfg(test)]
mod survey_tests;
#[cfg(test)]
mod tests;
