//! The fingerprint map a surveyor's day produces: floors with their plans, beacons, receiver profiles, and
//! fingerprints (at a position: which beacons were heard, how strongly). Paper, Section IV: a pre-recorded map
//! of signal strength and beacon pattern, matched against an observation.
//!
//! Saved as pretty RON, fields in the order below, so that files diff well and open years later:
//! - [`file`]: atomic save (temporary file, sync, rename; the previous file kept as `NAME.ron.bak`) and a
//!   load that names the line and column of a malformed file, refuses a newer `version` and migrates older.
//! - [`validate`]: NaN values, duplicate beacons, fingerprints off their floor plan, beacons never heard.
//! - [`csv`]: the wide CSV layout of DESIGN.md, in and out. [`merge`]: two surveys of one building.
//! - [`edit`]: undoable edits; [`journal`]: the edits on disk as they happen, replayed after a crash.
//! - [`check`]: a tag doubted against its neighbours before it is accepted.
//! - [`tally`]: detections into a fingerprint's readings (and a walk into many); [`coverage`]: a beacon's
//!   strength over the floor and where the map is sparse.
//!
//! Amplitudes are the decoder's on-minus-off level in dBFS (`20 log10` of full-scale units).

pub mod check;
pub mod coverage;
pub mod csv;
pub mod edit;
pub mod file;
pub mod journal;
mod merge;
mod name;
pub mod tally;
mod time;
pub mod validate;

pub use edit::{Change, Edit, History};
pub use file::{load, load_str, save, save_with, to_ron};
pub use merge::merge;
pub use name::Name;
pub use time::utc_rfc3339;
pub use validate::{Issue, Severity, validate};

use serde::{Deserialize, Serialize};

use crate::frame::{BeaconId, Mode};
use crate::text::Escaped;

/// The version this code writes; files of older versions are migrated on load, newer ones refused (see
/// [`file`] for what changed).
pub const SURVEY_VERSION: u32 = 2;

/// Errors of surveys: loading, saving, importing.
#[derive(Debug, thiserror::Error)]
pub enum SurveyError {
    #[error("cannot read ({cause}): {path}")]
    Read { path: String, cause: std::io::Error },
    #[error("cannot save, the previous file is untouched ({cause}): {path}")]
    Save { path: String, cause: std::io::Error },
    #[error("malformed survey at line {line}, column {column}: {message}: {path}")]
    Parse { path: String, line: usize, column: usize, message: String },
    #[error(
        "this survey is version {found}, newer than this lumisurvey reads ({supported}): update lumisurvey to open it: {path}"
    )]
    NewerVersion { path: String, found: u32, supported: u32 },
    #[error(
        "field `version` is {}: a survey's version is a whole number from 1 to {SURVEY_VERSION}: {path}",
        Escaped(found)
    )]
    Version { path: String, found: String },
    #[error("CSV line {line}: {message}")]
    Csv { line: usize, message: String },
    #[error("cannot encode the survey: {0}")]
    Encode(String),
}

/// A whole survey.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Survey {
    pub version: u32,
    pub name: String,
    /// RFC 3339, UTC.
    pub created: String,
    pub modified: String,
    #[serde(default)]
    pub notes: String,
    #[serde(default)]
    pub floors: Vec<Floor>,
    #[serde(default)]
    pub beacons: Vec<SurveyBeacon>,
    #[serde(default)]
    pub receivers: Vec<Receiver>,
    #[serde(default)]
    pub fingerprints: Vec<Fingerprint>,
}

/// One floor of the building and its plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Floor {
    pub id: String,
    pub name: String,
    /// Height of the floor above the building's reference, metres.
    pub height_m: f64,
    /// The plan image (PNG or JPEG), relative to the survey file.
    #[serde(default)]
    pub plan: Option<String>,
    /// Between plan pixels and metres on this floor.
    #[serde(default)]
    pub plan_from_floor: PlanTransform,
    /// The plan's size in pixels, when known: fingerprints outside it are flagged.
    #[serde(default)]
    pub plan_size_px: Option<(u32, u32)>,
}

/// Plan pixels from floor metres: `px = origin_px + scale_px_per_m * R(rotation) (x, -y)`: x to the right,
/// y up on the floor and down in the image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanTransform {
    /// The pixel where the floor's origin lies.
    pub origin_px: (f64, f64),
    pub scale_px_per_m: f64,
    /// Counter-clockwise rotation of the floor's axes in the plan, degrees.
    #[serde(default)]
    pub rotation_deg: f64,
}

impl Default for PlanTransform {
    fn default() -> Self {
        Self { origin_px: (0.0, 0.0), scale_px_per_m: 100.0, rotation_deg: 0.0 }
    }
}

impl PlanTransform {
    pub fn plan_from_floor(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        let (u, v) = (c * x_m - s * y_m, s * x_m + c * y_m);
        (self.origin_px.0 + self.scale_px_per_m * u, self.origin_px.1 - self.scale_px_per_m * v)
    }

    pub fn floor_from_plan(&self, px: f64, py: f64) -> (f64, f64) {
        let scale = self.scale_px_per_m.max(1e-12);
        let (u, v) = ((px - self.origin_px.0) / scale, -(py - self.origin_px.1) / scale);
        let (s, c) = self.rotation_deg.to_radians().sin_cos();
        (c * u + s * v, -s * u + c * v)
    }
}

/// A beacon the survey knows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurveyBeacon {
    /// In FRAME.md's written form: `0x1234`, `p:0f3a9c55`, `f:2500`.
    pub id: BeaconId,
    pub mode: Mode,
    /// Chip rate of `manchester` and `nrz-pattern` beacons, or a tone's frequency, hertz.
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// Where the lamp hangs, metres, and on which floor.
    #[serde(default)]
    pub position_m: Option<(f64, f64, f64)>,
    #[serde(default)]
    pub floor: Option<String>,
    /// The lamp's facing: azimuth and tilt from straight down, degrees.
    #[serde(default)]
    pub orientation_deg: Option<(f64, f64)>,
    #[serde(default)]
    pub label: String,
}

impl SurveyBeacon {
    pub fn new(id: BeaconId) -> Self {
        let mode = match id {
            BeaconId::Manchester(_) => Mode::Manchester,
            BeaconId::Pattern(_) => Mode::NrzPattern,
            BeaconId::Tone(_) => Mode::Tone,
        };
        Self { id, mode, rate_hz: None, position_m: None, floor: None, orientation_deg: None, label: String::new() }
    }
}

/// A receiver's hardware, so that maps made with different hardware are not silently mixed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Receiver {
    pub name: String,
    #[serde(default)]
    pub photodiode: String,
    /// Transimpedance gain, volts per ampere.
    #[serde(default)]
    pub gain_v_per_a: Option<f64>,
    #[serde(default)]
    pub sample_rate_hz: Option<f64>,
}

/// What was heard at one spot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fingerprint {
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
    pub floor: Name,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_deg: Option<f64>,
    /// RFC 3339, UTC.
    #[serde(default)]
    pub time: Name,
    #[serde(default)]
    pub receiver: Name,
    #[serde(default)]
    pub dwell_s: f64,
    pub heard: Vec<Heard>,
}

/// One beacon at one fingerprint: its amplitude's mean and spread over the frames, and the frame counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heard {
    pub id: BeaconId,
    /// Version 1 called it `amplitude_dbfs`.
    #[serde(alias = "amplitude_dbfs")]
    pub mean_dbfs: f64,
    #[serde(default)]
    pub std_db: f64,
    #[serde(default)]
    pub frames_ok: u32,
    #[serde(default)]
    pub frames_bad: u32,
}

impl Fingerprint {
    /// A fingerprint at `(x_m, y_m, z_m)` on `floor` of what was `heard`; no heading, time or receiver, no dwell.
    pub fn new(position_m: (f64, f64, f64), floor: &str, heard: Vec<Heard>) -> Self {
        let (x_m, y_m, z_m) = position_m;
        Self {
            x_m,
            y_m,
            z_m,
            floor: floor.into(),
            heading_deg: None,
            time: Name::default(),
            receiver: Name::default(),
            dwell_s: 0.0,
            heard,
        }
    }

    /// The amplitude of `id` here, if heard.
    pub fn amplitude_dbfs(&self, id: BeaconId) -> Option<f64> {
        self.heard.iter().find(|h| h.id == id).map(|h| h.mean_dbfs)
    }
}

impl Survey {
    /// An empty survey named `name`, created now.
    pub fn new(name: &str) -> Self {
        let now = utc_rfc3339(std::time::SystemTime::now());
        Self {
            version: SURVEY_VERSION,
            name: name.to_owned(),
            created: now.clone(),
            modified: now,
            notes: String::new(),
            floors: Vec::new(),
            beacons: Vec::new(),
            receivers: Vec::new(),
            fingerprints: Vec::new(),
        }
    }

    pub fn beacon(&self, id: BeaconId) -> Option<&SurveyBeacon> {
        self.beacons.iter().find(|b| b.id == id)
    }

    pub fn floor(&self, id: &str) -> Option<&Floor> {
        self.floors.iter().find(|f| f.id == id)
    }

    /// The extent of the fingerprints, `(min x, min y, max x, max y)` in metres.
    pub fn extent_m(&self) -> Option<(f64, f64, f64, f64)> {
        let mut it = self.fingerprints.iter();
        let first = it.next()?;
        Some(it.fold((first.x_m, first.y_m, first.x_m, first.y_m), |(a, b, c, d), f| {
            (a.min(f.x_m), b.min(f.y_m), c.max(f.x_m), d.max(f.y_m))
        }))
    }
}

#[cfg(test)]
mod tests;
