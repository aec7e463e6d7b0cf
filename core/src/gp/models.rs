//! A survey's light-field models: one Gaussian process a beacon, of its amplitude (dBFS) over position
//! (metres), fit to the fingerprints that heard it, and saved beside the survey as `S.models.ron` so that
//! localizing later needs no fit (loading factors the kernel matrix again at the saved parameters).
//!
//! Each model keeps the readings it was fit to and a digest of them (64-bit FNV-1a of every position to a
//! micrometre and amplitude to a thousandth of a dB): a model whose survey no longer holds those readings (a
//! point added, moved or re-recorded) is stale, and [`ModelsFile::stale`] names it. Readings that are not
//! finite numbers are left out (`lumisurvey survey validate` names them).
//!
//! The file is RON with a `version` (this code writes [`MODELS_VERSION`]; a newer one is refused), saved
//! atomically as surveys are.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{FitOptions, FitReport, Gp, GpError, Hyperparameters, Inputs, Lengths, MAX_POINTS, fit};
use crate::frame::BeaconId;
use crate::survey::Survey;

/// The version this code writes.
pub const MODELS_VERSION: u32 = 1;

/// The largest models file read.
pub const MAX_MODELS_FILE_BYTES: u64 = 1 << 30;

/// A survey's models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelsFile {
    pub version: u32,
    /// The survey's name.
    pub survey: String,
    pub models: Vec<BeaconModel>,
}

/// One beacon's model and the readings it was fit to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeaconModel {
    pub beacon: BeaconId,
    /// One length scale per axis (x, y, z), or one for all.
    pub ard: bool,
    /// Along x, y and z; `None` along an axis the readings do not spread along.
    pub length_scales_m: Vec<Option<f64>>,
    pub signal_std_db: f64,
    pub noise_std_db: f64,
    pub mean_dbfs: f64,
    pub log_marginal_likelihood: f64,
    /// Of `readings`, in hex (see the module's docs).
    pub digest: String,
    /// `(x_m, y_m, z_m, mean_dbfs)` of every fingerprint that heard the beacon.
    pub readings: Vec<(f64, f64, f64, f64)>,
}

impl BeaconModel {
    /// The model, ready to predict: exact inference at the saved parameters.
    pub fn gp(&self) -> Result<Gp, GpError> {
        let (inputs, targets) = split(&self.readings)?;
        let hyper = Hyperparameters {
            length_scales: self.length_scales_m.clone(),
            signal_std: self.signal_std_db,
            noise_std: self.noise_std_db,
        };
        Gp::with_hyperparameters(inputs, &targets, hyper, self.mean_dbfs)
    }
}

/// A beacon of the survey that got no model, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    pub beacon: BeaconId,
    pub reason: GpError,
}

/// `(x_m, y_m, z_m, mean_dbfs)` of the fingerprints of `survey` that heard `beacon`, in the survey's order:
/// every one, or where there are more than [`MAX_POINTS`], every `k`-th for the fewest `k` that keeps at
/// most that many (see [`heard_at`] for how many there were).
pub fn readings(survey: &Survey, beacon: BeaconId) -> Vec<(f64, f64, f64, f64)> {
    let all = survey
        .fingerprints
        .iter()
        .filter_map(|f| f.amplitude_dbfs(beacon).map(|a| (f.x_m, f.y_m, f.z_m, a)))
        .filter(|r| [r.0, r.1, r.2, r.3].iter().all(|v| v.is_finite()));
    let step = heard_at(survey, beacon).div_ceil(MAX_POINTS).max(1);
    all.step_by(step).collect()
}

/// How many fingerprints of `survey` heard `beacon` (with a finite position and amplitude).
pub fn heard_at(survey: &Survey, beacon: BeaconId) -> usize {
    let finite = |f: &&crate::survey::Fingerprint| [f.x_m, f.y_m, f.z_m].iter().all(|v| v.is_finite());
    survey.fingerprints.iter().filter(finite).filter(|f| f.amplitude_dbfs(beacon).is_some_and(f64::is_finite)).count()
}

/// Fits `beacon`'s model to the fingerprints of `survey` that heard it.
pub fn fit_beacon(
    survey: &Survey,
    beacon: BeaconId,
    options: &FitOptions,
) -> Result<(BeaconModel, FitReport), GpError> {
    let readings = readings(survey, beacon);
    let (inputs, targets) = split(&readings)?;
    let (gp, report) = fit(inputs, &targets, options)?;
    let h = gp.hyperparameters();
    let model = BeaconModel {
        beacon,
        ard: options.lengths == Lengths::PerAxis,
        length_scales_m: h.length_scales.clone(),
        signal_std_db: h.signal_std,
        noise_std_db: h.noise_std,
        mean_dbfs: gp.mean(),
        log_marginal_likelihood: gp.log_marginal_likelihood(),
        digest: digest(&readings),
        readings,
    };
    Ok((model, report))
}

impl ModelsFile {
    /// No models yet, for `survey`.
    pub fn new(survey: &Survey) -> Self {
        Self { version: MODELS_VERSION, survey: survey.name.to_string(), models: Vec::new() }
    }

    pub fn model(&self, beacon: BeaconId) -> Option<&BeaconModel> {
        self.models.iter().find(|m| m.beacon == beacon)
    }

    /// The models whose readings `survey` no longer holds as they were fit (see the module's docs).
    pub fn stale(&self, survey: &Survey) -> Vec<BeaconId> {
        self.models.iter().filter(|m| digest(&readings(survey, m.beacon)) != m.digest).map(|m| m.beacon).collect()
    }
}

/// `S.ron` -> `S.models.ron`, beside it.
pub fn models_path(survey_path: &Path) -> PathBuf {
    let stem = survey_path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    survey_path.with_file_name(format!("{stem}.models.ron"))
}

/// Saves `models` at `path` atomically (the old file kept as `NAME.bak`).
pub fn save(path: &Path, models: &ModelsFile) -> Result<(), GpError> {
    let config = ron::ser::PrettyConfig::new().depth_limit(2).struct_names(false);
    let models = ModelsFile { version: MODELS_VERSION, ..models.clone() };
    let mut text = ron::ser::to_string_pretty(&models, config).map_err(|e| GpError::Encode(e.to_string()))?;
    text.push('\n');
    crate::survey::file::write_atomically(path, text.as_bytes(), |tmp| std::fs::File::create(tmp))
        .map_err(|cause| GpError::Save { path: path.display().to_string(), cause: cause.to_string() })
}

/// Loads the models at `path`; a newer version is refused, and so is a model whose readings do not match
/// its digest (a hand edit). Whether the models are of a given survey is [`ModelsFile::stale`]'s to say.
pub fn load(path: &Path) -> Result<ModelsFile, GpError> {
    let name = path.display().to_string();
    let read_err = |cause: String| GpError::Read { path: name.clone(), cause };
    // Never more than a models file can hold, whatever the file is: a model keeps at most MAX_POINTS
    // readings of about 100 bytes each.
    let file = std::fs::File::open(path).map_err(|e| read_err(e.to_string()))?;
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut std::io::Read::take(file, MAX_MODELS_FILE_BYTES + 1), &mut bytes)
        .map_err(|e| read_err(e.to_string()))?;
    if bytes.len() as u64 > MAX_MODELS_FILE_BYTES {
        return Err(read_err(format!("larger than {} MB, more than a models file holds", MAX_MODELS_FILE_BYTES >> 20)));
    }
    let text = String::from_utf8(bytes).map_err(|_| read_err("not UTF-8 text".to_owned()))?;
    load_str(&text, &name)
}

/// As [`load`], from the file's text; `path` names it in errors.
pub fn load_str(text: &str, path: &str) -> Result<ModelsFile, GpError> {
    #[derive(Deserialize)]
    struct Version {
        version: u32,
    }
    let parse_error = |e: ron::error::SpannedError| GpError::Parse {
        path: path.to_owned(),
        line: e.span.start.line,
        column: e.span.start.col,
        message: e.code.to_string(),
    };
    let options = ron::Options::default();
    let version: Version = options.from_str(text).map_err(parse_error)?;
    if version.version > MODELS_VERSION {
        return Err(GpError::NewerVersion { path: path.to_owned(), found: version.version });
    }
    let file: ModelsFile = options.from_str(text).map_err(parse_error)?;
    if let Some(m) = file.models.iter().find(|m| digest(&m.readings) != m.digest) {
        return Err(GpError::Corrupt { path: path.to_owned(), beacon: m.beacon.to_string() });
    }
    Ok(file)
}

/// Positions as inputs, amplitudes as targets.
fn split(readings: &[(f64, f64, f64, f64)]) -> Result<(Inputs, Vec<f64>), GpError> {
    let inputs = Inputs::new(3, readings.iter().flat_map(|r| [r.0, r.1, r.2]).collect())?;
    Ok((inputs, readings.iter().map(|r| r.3).collect()))
}

/// 64-bit FNV-1a of the readings, each number to a micrometre or a thousandth of a dB, in hex.
fn digest(readings: &[(f64, f64, f64, f64)]) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &(x, y, z, a) in readings {
        for v in [x * 1e6, y * 1e6, z * 1e6, a * 1e3] {
            for byte in (v.round() as i64).to_le_bytes() {
                hash ^= u64::from(byte);
                hash = hash.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    format!("{hash:016x}")
}
