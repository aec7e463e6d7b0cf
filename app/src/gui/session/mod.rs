//! The session: the capture and what the window keeps of it, apart from the views that draw it (PulseView's
//! `Session` beside its views). It owns the source (a device, the simulated beacon, a WAV file), the status,
//! a copy of the capture's last seconds, the meter, the table of beacons heard and the recording; every view
//! reads it, none owns it. Its commands ([`SessionCommand`]) start and stop the capture, load and steer a
//! WAV file, record, and choose the export folder.

pub mod data;
mod perf;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::Key;
use lumisurvey_core::audio::wav::read_wav;
use lumisurvey_core::audio::{DecoderConfig, Detection, MoreChipRates};
use lumisurvey_core::frame::Mode;

use crate::capture::{Capture, CaptureConfig, CaptureEvent, DeviceInfo, Source, WavSource, input_devices};
use crate::gui::actions::{ActionStates, Menu, Spec, ctrl, plain};
use crate::gui::context::Outbox;
use crate::gui::dialog::FileDialog;
use crate::gui::settings::{Settings, SourceKind};
use data::{BeaconTable, Meter, Window};
pub use perf::Perf;

/// Seconds of samples the capture keeps for the window: the longest view and some to spare.
const SCOPE_S: f64 = 12.0;
/// With the "microphone, else simulated" source: how long a device may take to deliver its first sample.
const AUTO_FIRST_SAMPLE: Duration = Duration::from_secs(4);

/// What the session is asked to do.
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub enum SessionCommand {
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
    ToggleRecording,
    ClearTable,
    /// Open the file dialog for a WAV file to replay.
    ChooseWav,
    /// Open the folder dialog for where recordings and exports go.
    ChooseExportFolder,
    SetExportFolder(PathBuf),
    /// Play a simulated walk (boxed: a capture is large beside the other commands).
    PlayWalk(Box<lumisurvey_core::sim::Capture>),
}

/// The session's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SessionAction {
    ToggleRecording,
    ChooseWav,
    ChooseExportFolder,
    ClearTable,
    Restart,
}

impl SessionAction {
    pub const ALL: &[Self] =
        &[Self::ToggleRecording, Self::ChooseWav, Self::ChooseExportFolder, Self::ClearTable, Self::Restart];

    pub fn spec(self) -> Spec {
        match self {
            Self::ToggleRecording => {
                Spec::new("Record to WAV", "start / stop recording to WAV", SessionCommand::ToggleRecording)
                    .keys(const { &[ctrl(Key::R)] })
                    .in_menu(Menu::File, 10)
            }
            Self::ChooseWav => Spec::new("Open WAV file...", "open a WAV file to replay", SessionCommand::ChooseWav)
                .keys(const { &[ctrl(Key::O)] })
                .in_menu(Menu::File, 20),
            Self::ChooseExportFolder => Spec::new(
                "Export folder...",
                "choose where recordings and exports go",
                SessionCommand::ChooseExportFolder,
            )
            .in_menu(Menu::File, 21),
            Self::ClearTable => {
                Spec::new("Clear the beacon table", "clear the beacon table", SessionCommand::ClearTable)
                    .keys(const { &[ctrl(Key::L)] })
                    .in_menu(Menu::View, 11)
            }
            Self::Restart => {
                Spec::new("Restart", "restart the capture", SessionCommand::Restart).keys(const { &[plain(Key::F5)] })
            }
        }
    }
}

/// How the capture is doing.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    Stopped,
    Starting,
    Running { device: String, sample_rate_hz: u32, channels: u16 },
    Failed(String),
}

/// The capture and what the window keeps of it.
#[derive(Debug)]
pub struct Session {
    devices: Option<Result<Vec<DeviceInfo>, String>>,
    capture: Option<Capture>,
    status: Status,
    /// When the capture started, and whether a sample has come since.
    started_at: Option<Instant>,
    first_sample: bool,
    wav: Option<WavSource>,
    /// Why the "microphone, else simulated" source fell back to the simulator, while it still plays.
    fallback: Option<String>,
    /// The simulated walk the Localize view started, for the walk source.
    walk: Option<lumisurvey_core::sim::Capture>,
    window: Window,
    meter: Meter,
    table: BeaconTable,
    recording: Option<PathBuf>,
    perf: Perf,
    /// The sample count last seen, and when it last grew: a device that stops delivering shows.
    samples_seen: (u64, Option<Instant>),
    /// The detections this frame brought, for the views (a tag in progress gathers them).
    fresh: Vec<Detection>,
    /// Woken by the capture when it has news (the window, or a test's harness).
    repaint: Option<egui::Context>,
}

impl Default for Session {
    fn default() -> Self {
        Self {
            devices: None,
            capture: None,
            status: Status::Stopped,
            started_at: None,
            first_sample: false,
            wav: None,
            walk: None,
            fallback: None,
            window: Window::default(),
            meter: Meter::default(),
            table: BeaconTable::default(),
            recording: None,
            perf: Perf::default(),
            samples_seen: (0, None),
            fresh: Vec::new(),
            repaint: None,
        }
    }
}

/// Reading the session: what the views draw.
impl Session {
    /// A session with no capture that shows `window` and `table`: a view tested alone draws it.
    #[cfg(test)]
    pub fn canned(window: Window, table: BeaconTable) -> Self {
        let mut meter = Meter::default();
        meter.update(&window);
        Self { window, table, meter, ..Self::default() }
    }

    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The copy of the capture's last seconds (as long as the live view's window).
    pub fn window(&self) -> &Window {
        &self.window
    }

    /// The capture's clock: seconds of samples since it started.
    pub fn now_s(&self) -> f64 {
        self.window.end_s()
    }

    pub fn meter(&self) -> &Meter {
        &self.meter
    }

    pub fn table(&self) -> &BeaconTable {
        &self.table
    }

    pub fn devices(&self) -> Option<&Result<Vec<DeviceInfo>, String>> {
        self.devices.as_ref()
    }

    pub fn wav(&self) -> Option<&WavSource> {
        self.wav.as_ref()
    }

    pub fn is_capturing(&self) -> bool {
        self.capture.is_some()
    }

    /// Why the window plays a simulated beacon instead of the microphone, while it does.
    pub fn fallback(&self) -> Option<&str> {
        self.fallback.as_deref()
    }

    /// Whether the source is delivering samples now: running, a sample seen, none missing for a second.
    pub fn is_delivering(&self, settings: &Settings) -> bool {
        matches!(self.status, Status::Running { .. }) && self.first_sample && self.stalled_s(settings).is_none()
    }

    pub fn is_recording(&self) -> bool {
        self.recording.is_some()
    }

    pub fn dropped_samples(&self) -> u64 {
        self.capture.as_ref().map_or(0, Capture::dropped_samples)
    }

    /// Samples the capture has delivered, as last seen.
    pub fn samples_seen(&self) -> u64 {
        self.samples_seen.0
    }

    pub fn perf(&self) -> &Perf {
        &self.perf
    }

    /// The detections of this frame.
    pub fn fresh_detections(&self) -> &[Detection] {
        &self.fresh
    }

    /// Seconds since the source last delivered a sample, when it should be delivering (not a paused or
    /// finished WAV file) and has been silent for more than a second.
    pub fn stalled_s(&self, settings: &Settings) -> Option<f64> {
        if !matches!(self.status, Status::Running { .. }) {
            return None;
        }
        let waiting = settings.source == SourceKind::Wav
            && self.wav.as_ref().is_some_and(|w| w.player.is_paused() || w.player.has_ended());
        let since = self.samples_seen.1.or(self.started_at)?;
        let silent = since.elapsed().as_secs_f64();
        (!waiting && silent > 1.0).then_some(silent)
    }

    /// The recording's text, and where exports go now.
    pub fn action_states(&self, settings: &Settings, states: &mut ActionStates) {
        if self.recording.is_some() {
            states.set_text(SessionAction::ToggleRecording, "Stop recording");
        }
        let folder = crate::gui::places::absolute(&settings.export_folder());
        states.set_hover(SessionAction::ChooseExportFolder, format!("Now: {}", folder.display()));
    }

    /// The last `seconds` of the capture (at least what the window holds now), copied for a view to keep.
    pub fn copy_last(&self, seconds: f64) -> Window {
        let mut window = self.window.clone();
        if let Some(Ok(scope)) = self.capture.as_ref().and_then(|c| c.scope()).map(|s| s.try_lock()) {
            window.copy_from(&scope, seconds);
        }
        window
    }
}

/// The decoder settings, at the rate the source delivers (the decoder is told the real one at start).
pub fn decoder_config(s: &Settings) -> DecoderConfig {
    DecoderConfig {
        mode: s.mode,
        chip_rate_hz: s.chip_rate_hz,
        more_chip_rates: match s.mode {
            Mode::Manchester => MoreChipRates::new(&s.more_chip_rates_hz).unwrap_or_default(),
            _ => MoreChipRates::default(),
        },
        pattern_bits: s.pattern_bits,
        inverted: s.inverted,
        ..DecoderConfig::new(48_000.0)
    }
}

/// Frames around a replay's seam whose bad CRC is not counted: the one across it, and the decoder's
/// three misses before it gives up the old phase, with one to spare.
const SEAM_FRAMES: f64 = 5.0;

/// A new file in the export folder (made if it is not there yet), named by what it holds and the time (UTC),
/// never an existing one; an absolute path, for the message that names it.
pub fn export_path(settings: &Settings, what: &str, extension: &str) -> anyhow::Result<PathBuf> {
    let dir = crate::gui::places::export_folder(settings)?;
    let stamp = utc_stamp(std::time::SystemTime::now());
    let mut path = dir.join(format!("lumisurvey-{what}-{stamp}.{extension}"));
    let mut n = 2;
    while path.exists() || path.with_extension(format!("{extension}.partial")).exists() {
        path = dir.join(format!("lumisurvey-{what}-{stamp}-{n}.{extension}"));
        n += 1;
    }
    Ok(path)
}

/// `20261214-163012`: a UTC time for file names.
pub fn utc_stamp(time: std::time::SystemTime) -> String {
    // From `2026-12-14T16:30:12Z`.
    let rfc3339 = lumisurvey_core::survey::utc_rfc3339(time);
    rfc3339.chars().filter(|c| !matches!(c, '-' | ':' | 'Z')).map(|c| if c == 'T' { '-' } else { c }).collect()
}

/// Steering the capture.
impl Session {
    /// Wakes `ctx` when the capture has news.
    pub fn set_repaint_context(&mut self, ctx: egui::Context) {
        self.repaint = Some(ctx);
    }

    pub fn apply(&mut self, command: SessionCommand, settings: &mut Settings, out: &mut Outbox) {
        match command {
            SessionCommand::Start | SessionCommand::Restart => self.start(settings, out),
            SessionCommand::Stop => self.stop(out),
            SessionCommand::RefreshDevices => {
                self.devices = Some(input_devices().map_err(|e| format!("{e:#}")));
            }
            SessionCommand::UpdateSimulation => {
                if let (Some(capture), SourceKind::Simulated) = (&self.capture, settings.source) {
                    match settings.sim.scene(settings.chip_rate_hz) {
                        Ok(scene) => capture.update_simulation(scene.capture()),
                        Err(e) => out.warn(format!("simulated beacon: {e}")),
                    }
                }
            }
            SessionCommand::LoadWav(path) => {
                self.load_wav(&path, settings, out);
                if self.wav.is_some() {
                    settings.source = SourceKind::Wav;
                    self.start(settings, out);
                }
            }
            SessionCommand::WavPause(paused) => {
                if let Some(w) = &self.wav {
                    w.player.set_paused(paused);
                }
            }
            SessionCommand::WavLoop(looping) => {
                settings.wav_loop = looping;
                if let Some(w) = &self.wav {
                    w.player.set_looping(looping);
                }
            }
            SessionCommand::WavSeek(t_s) => {
                if let Some(w) = &self.wav {
                    w.player.seek((t_s.max(0.0) * f64::from(w.sample_rate_hz)) as u64);
                }
            }
            SessionCommand::ToggleRecording => self.toggle_recording(settings, out),
            SessionCommand::ClearTable => self.table = BeaconTable::default(),
            SessionCommand::ChooseWav => out.choose(wav_dialog(settings)),
            SessionCommand::ChooseExportFolder => {
                let start = Some(settings.export_folder());
                out.choose(FileDialog::folder("Where recordings and exports go", start, |dir| {
                    SessionCommand::SetExportFolder(dir).into()
                }));
            }
            SessionCommand::SetExportFolder(dir) => {
                let dir = crate::gui::places::absolute(&dir);
                out.say(format!("Recordings and exports now go to {}", dir.display()));
                settings.export_dir = Some(dir);
            }
            SessionCommand::PlayWalk(capture) => {
                self.walk = Some(*capture);
                settings.source = SourceKind::Walk;
                self.start(settings, out);
            }
        }
    }

    fn source(&self, kind: SourceKind, s: &Settings) -> anyhow::Result<Source> {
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
            SourceKind::Walk => match &self.walk {
                Some(walk) => Source::Simulated(walk.clone()),
                None => anyhow::bail!("no simulated walk: start one in the Localize view (F4)"),
            },
        })
    }

    fn start(&mut self, settings: &mut Settings, out: &mut Outbox) {
        self.stop(out);
        if settings.source != SourceKind::Simulated {
            self.fallback = None;
        }
        if settings.source == SourceKind::Wav && self.wav.is_none() {
            if let Some(path) = settings.wav_path.clone() {
                self.load_wav(&path, settings, out);
            }
        }
        let kind = settings.source;
        let result = self.source(kind, settings).and_then(|source| self.start_source(source, settings));
        match result {
            Ok(()) => {}
            Err(e) if kind == SourceKind::Auto => self.fall_back_to_simulated(&format!("{e:#}"), settings, out),
            Err(e) => self.status = Status::Failed(format!("{e:#}")),
        }
    }

    fn start_source(&mut self, source: Source, settings: &Settings) -> anyhow::Result<()> {
        let config = CaptureConfig {
            source,
            channel: settings.channel,
            decoder: decoder_config(settings),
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
        self.window = Window::default();
        Ok(())
    }

    fn fall_back_to_simulated(&mut self, why: &str, settings: &mut Settings, out: &mut Outbox) {
        self.stop(out);
        out.say(format!("No microphone ({why}): playing a simulated beacon."));
        self.fallback = Some(why.to_owned());
        match self.source(SourceKind::Simulated, settings).and_then(|s| self.start_source(s, settings)) {
            Ok(()) => settings.source = SourceKind::Simulated,
            Err(e) => self.status = Status::Failed(format!("{e:#}")),
        }
    }

    fn stop(&mut self, out: &mut Outbox) {
        self.finish_recording(out);
        self.capture = None;
        self.status = Status::Stopped;
    }

    fn load_wav(&mut self, path: &Path, settings: &mut Settings, out: &mut Outbox) {
        match read_wav(path, settings.channel) {
            Ok(audio) => {
                let wav = WavSource::new(path.to_owned(), audio);
                wav.player.set_looping(settings.wav_loop);
                self.wav = Some(wav);
                settings.wav_path = Some(path.to_owned());
            }
            Err(e) => {
                self.wav = None;
                out.warn(format!("{e}"));
            }
        }
    }

    /// Completes a recording in progress (at the window's exit too: it is kept, not lost).
    pub fn finish_recording(&mut self, out: &mut Outbox) {
        let Some(capture) = &self.capture else { return };
        if self.recording.take().is_some() {
            match capture.stop_recording() {
                Ok(Some(path)) => out.say(format!("Recorded to {}", crate::gui::places::absolute(&path).display())),
                Ok(None) => out.warn("The recording had already stopped."),
                Err(e) => out.warn(format!("{e:#}")),
            }
        }
    }

    fn toggle_recording(&mut self, settings: &Settings, out: &mut Outbox) {
        if self.recording.is_some() {
            self.finish_recording(out);
            return;
        }
        let Some(capture) = &self.capture else {
            out.warn("Start a capture to record it.");
            return;
        };
        let started = export_path(settings, "recording", "wav").and_then(|path| {
            capture.start_recording(&path)?;
            Ok(path)
        });
        match started {
            Ok(path) => {
                out.say(format!("Recording to {}", path.display()));
                self.recording = Some(path);
            }
            Err(e) => out.warn(format!("{e:#}")),
        }
    }
}

/// The dialog for a WAV file to replay, starting where the last one was.
fn wav_dialog(settings: &Settings) -> FileDialog {
    let start = settings.wav_path.clone().or_else(|| settings.recent_folders.first().cloned());
    FileDialog::open_file("Open a WAV file", start, "wav", |path| SessionCommand::LoadWav(path).into())
        .without_new_folder()
}

/// Each frame: what the capture sent.
impl Session {
    /// Takes what the capture sent: detections into the table, a failure into the status, a copy of the last
    /// `settings.window_s` into the window. Never waits.
    pub fn logic(&mut self, settings: &mut Settings, out: &mut Outbox) {
        self.fresh.clear();
        let events: Vec<CaptureEvent> = self.capture.as_ref().map(|c| c.events().collect()).unwrap_or_default();
        for event in events {
            self.take_event(event, settings, out);
        }
        if let Some(scope) = self.capture.as_ref().and_then(|c| c.scope()) {
            // Never wait on the decode thread: if it holds the lock, draw last frame's copy.
            if let Ok(scope) = scope.try_lock() {
                self.window.copy_from(&scope, settings.window_s);
                if scope.written() != self.samples_seen.0 {
                    self.samples_seen = (scope.written(), Some(Instant::now()));
                }
            }
            if !self.window.samples.is_empty() {
                self.first_sample = true;
                self.meter.update(&self.window);
            }
        }
        let waiting = settings.source == SourceKind::Auto && !self.first_sample && self.capture.is_some();
        if waiting && self.started_at.is_some_and(|t| t.elapsed() > AUTO_FIRST_SAMPLE) {
            self.fall_back_to_simulated("the default input gave no samples", settings, out);
        }
        let dropped = self.dropped_samples();
        self.perf.log(dropped);
    }

    /// Whether a frame at `t_s` falls at a WAV replay's seam (its loop, a seek): across one, and for the few
    /// frames a locked decoder takes to give up the old phase, a bad frame is the replay's, not the beacon's.
    fn at_a_seam(&self, t_s: f64, frame_s: f64) -> bool {
        let Some(wav) = self.wav() else { return false };
        let fs = f64::from(wav.sample_rate_hz);
        let frame_s = frame_s.max(1e-3);
        wav.player.seam_between((t_s - (SEAM_FRAMES - 1.0) * frame_s) * fs, (t_s + frame_s) * fs)
    }

    fn take_event(&mut self, event: CaptureEvent, settings: &Settings, out: &mut Outbox) {
        match event {
            CaptureEvent::Started { device, sample_rate_hz, channels } => {
                let device = if settings.source == SourceKind::Walk { "a simulated walk".to_owned() } else { device };
                self.status = Status::Running { device, sample_rate_hz, channels };
            }
            CaptureEvent::Detections(found) => {
                let now = Instant::now();
                for d in &found {
                    let frame_s = frame_duration_s(settings, d.chip_rate_hz);
                    if d.crc_ok || !self.at_a_seam(d.t_s, frame_s) {
                        self.table.add(d);
                    }
                    let end = (d.t_s + frame_s) * self.window.sample_rate_hz.max(1.0);
                    if let Some(due) = self.capture.as_ref().and_then(|c| c.sample_due(end)) {
                        self.perf.push_delay(now.checked_duration_since(due).unwrap_or_default());
                    }
                }
                self.fresh.extend(found);
            }
            CaptureEvent::Failed(message) => {
                self.finish_recording(out);
                self.capture = None;
                self.status = Status::Failed(message);
            }
            CaptureEvent::RecordingFailed(message) => {
                self.recording = None;
                out.warn(message);
            }
            CaptureEvent::Finished(_) => {}
        }
    }

    /// Adds a frame's CPU time (its `logic` and `ui`), for the status bar and the log.
    pub fn add_frame_time(&mut self, spent: Duration, new_frame: bool) {
        self.perf.add_frame_time(spent, new_frame);
    }
}

fn frame_duration_s(settings: &Settings, chip_rate_hz: f64) -> f64 {
    let config = DecoderConfig { chip_rate_hz, ..decoder_config(settings) };
    config.check().map_or(0.0, |c| c.frame_duration_s())
}
