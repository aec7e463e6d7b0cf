//! What the window remembers between runs (eframe's persistence). Every field has a default, so settings
//! saved by an older version still load.

use std::path::PathBuf;

use lumisurvey_core::audio::{CHIP_RATE_LIMITS_HZ, MAX_CHIP_RATES};
use lumisurvey_core::frame::{BeaconId, DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode};
use lumisurvey_core::sim::LiveScene;
use serde::{Deserialize, Serialize};

use crate::gui::theme::Theme;
use crate::gui::views::ViewId;

/// Where the samples come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SourceKind {
    /// The default microphone if it delivers samples, else the simulated beacon (the first run).
    #[default]
    Auto,
    Device,
    Simulated,
    Wav,
    /// A simulated walk through the Localize view's survey: not offered in the source panel (the Localize
    /// view starts it), and not restored at start (the walk is gone).
    Walk,
}

impl SourceKind {
    pub const ALL: [Self; 4] = [Self::Auto, Self::Device, Self::Simulated, Self::Wav];

    pub fn label(self) -> &'static str {
        match self {
            Self::Auto => "Microphone, else simulated",
            Self::Device => "Input device",
            Self::Simulated => "Simulated beacon",
            Self::Wav => "WAV file",
            Self::Walk => "Simulated walk",
        }
    }
}

/// How many recent surveys the File menu lists.
pub const RECENT_SURVEYS: usize = 8;
/// How many recent folders a file dialog offers.
pub const RECENT_FOLDERS: usize = 5;

/// The simulated beacon's sliders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimSettings {
    /// Beacon IDs in FRAME.md's written form, separated by commas or spaces; the first is the nearest.
    pub ids: String,
    pub distance_m: f64,
    pub noise_dbfs: f64,
    pub clock_ppm: f64,
    pub flicker: bool,
    pub flicker_dbfs: f64,
    pub flicker_hz: f64,
    pub sample_rate_hz: u32,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            // Lamp 5 of the demo survey, in the middle of its office.
            ids: "0x0105".into(),
            distance_m: 2.0,
            noise_dbfs: -60.0,
            clock_ppm: 0.0,
            flicker: false,
            flicker_dbfs: -30.0,
            flicker_hz: 100.0,
            sample_rate_hz: 48_000,
        }
    }
}

impl SimSettings {
    /// The IDs, or what is wrong with them.
    pub fn parse_ids(&self) -> Result<Vec<BeaconId>, String> {
        let ids: Result<Vec<BeaconId>, _> =
            self.ids.split([',', ' ']).filter(|s| !s.is_empty()).map(str::parse::<BeaconId>).collect();
        match ids {
            Ok(ids) if ids.is_empty() => Err("give at least one beacon ID, as 0x1234".into()),
            Ok(ids) => Ok(ids),
            Err(e) => Err(e.to_string()),
        }
    }

    pub fn scene(&self, chip_rate_hz: f64) -> Result<LiveScene, String> {
        let mut scene = LiveScene::new(self.parse_ids()?);
        scene.sample_rate_hz = f64::from(self.sample_rate_hz);
        scene.chip_rate_hz = chip_rate_hz;
        scene.distance_m = self.distance_m;
        scene.noise_dbfs = self.noise_dbfs;
        scene.clock_ppm = self.clock_ppm;
        scene.flicker_dbfs = self.flicker.then_some(self.flicker_dbfs);
        scene.flicker_hz = self.flicker_hz;
        Ok(scene)
    }
}

/// Everything saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub source: SourceKind,
    /// The input device by name; `None` for the default input.
    pub device: Option<String>,
    /// The sample rate asked of the device; `None` for its default.
    pub sample_rate_hz: Option<u32>,
    pub channel: usize,
    pub wav_path: Option<PathBuf>,
    pub wav_loop: bool,
    pub sim: SimSettings,
    pub mode: Mode,
    pub chip_rate_hz: f64,
    /// Manchester beacons at these chip rates too, each decoded from what the rates before leave.
    pub more_chip_rates_hz: Vec<f64>,
    pub pattern_bits: usize,
    pub inverted: bool,
    /// The live view's width, seconds.
    pub window_s: f64,
    pub theme: Theme,
    /// Where recordings and exports go; `None` for `lumisurvey` in the documents folder
    /// ([`crate::gui::places::default_export_dir`]).
    pub export_dir: Option<PathBuf>,
    pub view: ViewId,
    /// The source panel shown or hidden by the user; `None` shows it in a window at least
    /// [`WIDE_WINDOW_PX`] wide, so that a small screen starts with room for the view.
    pub source_panel: Option<bool>,
    /// The survey open last; `None` for the embedded demo.
    pub survey_path: Option<PathBuf>,
    /// Most recent first.
    pub recent_surveys: Vec<PathBuf>,
    /// The folders files were last chosen in by a file dialog, most recent first.
    pub recent_folders: Vec<PathBuf>,
    /// How long a tag listens, seconds.
    pub dwell_s: f64,
    /// A walk makes a fingerprint every this many metres.
    pub walk_step_m: f64,
    /// The receiver's height above its floor, metres (a fingerprint's `z_m`).
    pub receiver_height_m: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            source: SourceKind::Auto,
            device: None,
            sample_rate_hz: None,
            channel: 0,
            wav_path: None,
            wav_loop: true,
            sim: SimSettings::default(),
            mode: Mode::Manchester,
            chip_rate_hz: DEFAULT_CHIP_RATE_HZ,
            more_chip_rates_hz: Vec::new(),
            pattern_bits: DEFAULT_PATTERN_BITS,
            inverted: false,
            window_s: 0.02,
            theme: Theme::Dark,
            export_dir: None,
            view: ViewId::Live,
            source_panel: None,
            survey_path: None,
            recent_surveys: Vec::new(),
            recent_folders: Vec::new(),
            dwell_s: 2.0,
            walk_step_m: 0.5,
            receiver_height_m: 0.8,
        }
    }
}

/// `v` within `lo..=hi`; a value that is not a number becomes `default`.
fn bounded(v: f64, (lo, hi): (f64, f64), default: f64) -> f64 {
    if v.is_finite() { v.clamp(lo, hi) } else { default }
}

impl Settings {
    /// These settings with every number within the range its control offers: a settings file edited by hand
    /// (or from a future version) cannot size a buffer from `window_s: 1e300` or decode at a NaN chip rate.
    pub fn sanitized(mut self) -> Self {
        let d = Self::default();
        self.window_s = bounded(self.window_s, WINDOW_RANGE_S, d.window_s);
        self.chip_rate_hz = bounded(self.chip_rate_hz, CHIP_RATE_LIMITS_HZ, d.chip_rate_hz);
        self.more_chip_rates_hz
            .retain(|r| r.is_finite() && (CHIP_RATE_LIMITS_HZ.0..=CHIP_RATE_LIMITS_HZ.1).contains(r));
        self.more_chip_rates_hz.truncate(MAX_CHIP_RATES - 1);
        self.dwell_s = bounded(self.dwell_s, (0.5, 30.0), d.dwell_s);
        self.walk_step_m = bounded(self.walk_step_m, (0.1, 5.0), d.walk_step_m);
        self.receiver_height_m = bounded(self.receiver_height_m, (0.0, 10.0), d.receiver_height_m);
        self.sample_rate_hz = self.sample_rate_hz.filter(|r| (1000..=768_000).contains(r));
        self.channel = self.channel.min(usize::from(u16::MAX));
        if self.source == SourceKind::Walk {
            self.source = SourceKind::Auto;
        }
        let (sim, ds) = (&mut self.sim, SimSettings::default());
        sim.distance_m = bounded(sim.distance_m, (0.3, 10.0), ds.distance_m);
        sim.noise_dbfs = bounded(sim.noise_dbfs, (-90.0, -20.0), ds.noise_dbfs);
        sim.clock_ppm = bounded(sim.clock_ppm, (-30_000.0, 30_000.0), ds.clock_ppm);
        sim.flicker_dbfs = bounded(sim.flicker_dbfs, (-60.0, -6.0), ds.flicker_dbfs);
        sim.flicker_hz = if sim.flicker_hz == 120.0 { 120.0 } else { 100.0 };
        if !matches!(sim.sample_rate_hz, 44_100 | 48_000) {
            sim.sample_rate_hz = ds.sample_rate_hz;
        }
        self
    }

    /// Puts `path` first in the recent surveys.
    pub fn remember_survey(&mut self, path: &std::path::Path) {
        self.recent_surveys.retain(|p| p != path);
        self.recent_surveys.insert(0, path.to_owned());
        self.recent_surveys.truncate(RECENT_SURVEYS);
        self.survey_path = Some(path.to_owned());
    }

    /// Puts `dir` first in the recent folders.
    pub fn remember_folder(&mut self, dir: &std::path::Path) {
        self.recent_folders.retain(|p| p != dir);
        self.recent_folders.insert(0, dir.to_owned());
        self.recent_folders.truncate(RECENT_FOLDERS);
    }

    /// Where recordings and exports go: the folder chosen, else the default.
    pub fn export_folder(&self) -> PathBuf {
        self.export_dir.clone().unwrap_or_else(crate::gui::places::default_export_dir)
    }
}

/// A window this wide (points) shows the source panel unless told not to.
pub const WIDE_WINDOW_PX: f32 = 1200.0;

/// The live view's shortest and longest window, seconds.
pub const WINDOW_RANGE_S: (f64, f64) = (0.01, 10.0);

#[cfg(test)]
mod tests {
    use super::*;

    /// A settings file edited by hand cannot size a buffer or decode at a rate no control offers.
    #[test]
    fn hand_edited_settings_are_brought_into_range() {
        let wild = r#"(window_s: 1e300, chip_rate_hz: NaN, dwell_s: -5, sample_rate_hz: Some(4294967295),
            sim: (distance_m: inf, clock_ppm: 1e30, sample_rate_hz: 7), walk_step_m: 0,
            more_chip_rates_hz: [2000, NaN, 1e300, 3000, 5000, 6000])"#;
        let s = ron::from_str::<Settings>(wild).unwrap().sanitized();
        assert_eq!((s.window_s, s.chip_rate_hz, s.dwell_s, s.sample_rate_hz), (10.0, 4000.0, 0.5, None));
        assert_eq!(s.more_chip_rates_hz, [2000.0, 3000.0, 5000.0], "rates in range, three at most");
        assert_eq!(
            (s.sim.distance_m, s.sim.clock_ppm, s.sim.sample_rate_hz, s.walk_step_m),
            (2.0, 30_000.0, 48_000, 0.1)
        );
        assert_eq!(Settings::default().sanitized(), Settings::default());
    }

    #[test]
    fn old_settings_with_missing_and_unknown_fields_still_load() {
        let old = r#"(source: Simulated, window_s: 2.5, retired_field: 3)"#;
        let settings: Settings = ron::from_str(old).unwrap();
        assert_eq!(settings.source, SourceKind::Simulated);
        assert_eq!(settings.window_s, 2.5);
        assert_eq!(settings.sim, SimSettings::default());
        let back: Settings = ron::from_str(&ron::to_string(&settings).unwrap()).unwrap();
        assert_eq!(back, settings);
    }

    #[test]
    fn ids_parse_or_say_what_is_wrong() {
        let sim = SimSettings { ids: "0x1234, 0x0042 p:0f3a9c55".into(), ..SimSettings::default() };
        assert_eq!(sim.parse_ids().unwrap().len(), 3);
        let bad = SimSettings { ids: "0x12".into(), ..SimSettings::default() };
        assert!(bad.parse_ids().unwrap_err().contains("0x12"));
        assert!(SimSettings { ids: " ".into(), ..SimSettings::default() }.parse_ids().is_err());
    }
}
