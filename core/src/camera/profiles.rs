//! Camera profiles: a camera's row time, which no EXIF field holds. Keyed by make, model and the
//! resolution (the row time belongs to a sensor mode), as `OpenDroneMap` keeps rolling-shutter readout
//! times. The built-in ones come from measurements published with real photos; [`calibrate_photo`] makes
//! one from a photo of a lamp at a known frequency, and a user's own are kept in a RON file
//! ([`cameras_from_ron`], [`cameras_to_ron`]) searched before the built-in ones.

use image::GrayImage;
use serde::{Deserialize, Serialize};

use super::photo::ExifInfo;
use super::{CameraConfig, CameraError};
use crate::frame::Mode;

/// One camera in one sensor mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraProfile {
    pub make: String,
    pub model: String,
    /// The image's long and short sides, pixels (either orientation matches).
    pub long_side: u32,
    pub short_side: u32,
    pub row_time_s: f64,
    /// The focal length in pixels of the full image, where known (for `locate-photo`).
    #[serde(default)]
    pub focal_px: Option<f64>,
    /// Where the figure comes from.
    pub source: String,
}

/// Profiles measured by others, with their sources (made once).
pub fn built_in() -> &'static [CameraProfile] {
    static PROFILES: std::sync::LazyLock<Vec<CameraProfile>> = std::sync::LazyLock::new(measured);
    &PROFILES
}

fn measured() -> Vec<CameraProfile> {
    let profile =
        |make: &str, model: &str, (long, short): (u32, u32), row_time_s: f64, focal_px, source: &str| CameraProfile {
            make: make.into(),
            model: model.into(),
            long_side: long,
            short_side: short,
            row_time_s,
            focal_px,
            source: source.into(),
        };
    vec![
        profile(
            "Nokia",
            "Lumia 1020",
            (7712, 4352),
            1.0 / 47_540.0,
            Some(5620.0),
            "Luxapose (lab11/vlc-localization): 47.54 kHz rows, 5620 px focal length",
        ),
        profile(
            "Nikon",
            "J1",
            (1920, 1080),
            15.730e-3 / 1080.0,
            None,
            "gyroflow/rollingshutter: 15.730 ms readout at 1080p",
        ),
    ]
}

impl CameraProfile {
    /// Whether this profile is of the camera that took a photo of `width x height`: the same size either
    /// way round, the profile's model as whole words of EXIF's model (`J1` in `NIKON 1 J1`, not in
    /// `SM-J120F`), and its make in EXIF's make (`NIKON CORPORATION`), or in the model when EXIF has no make.
    pub fn matches(&self, exif: &ExifInfo, width: u32, height: u32) -> bool {
        let Some(model) = exif.model.as_deref() else { return false };
        let model_words = words(model);
        let make_ok = match exif.make.as_deref() {
            Some(make) => contains_words(&words(make), &words(&self.make)),
            None => contains_words(&model_words, &words(&self.make)),
        };
        make_ok
            && contains_words(&model_words, &words(&self.model))
            && width.max(height) == self.long_side
            && width.min(height) == self.short_side
    }
}

/// The words of a name, lower case: runs of letters and digits.
fn words(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(str::to_lowercase).collect()
}

/// Whether `needle`'s words stand in a row in `hay` (and `needle` has any).
fn contains_words(hay: &[String], needle: &[String]) -> bool {
    !needle.is_empty() && hay.windows(needle.len()).any(|w| w == needle)
}

/// The profile of the camera that took a photo, among `profiles`.
pub fn find<'a>(profiles: &'a [CameraProfile], exif: &ExifInfo, width: u32, height: u32) -> Option<&'a CameraProfile> {
    profiles.iter().find(|p| p.matches(exif, width, height))
}

/// The profile of the camera that took a photo: `own` (a user's calibrated cameras) first, then the
/// built-in ones.
pub fn find_in<'a>(own: &'a [CameraProfile], exif: &ExifInfo, width: u32, height: u32) -> Option<&'a CameraProfile> {
    find(own, exif, width, height).or_else(|| find(built_in(), exif, width, height))
}

/// A calibration photo measured: a lamp's tone and the row time it implies.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub row_time_s: f64,
    /// The tone's period in rows, and over how many periods it was measured.
    pub period_rows: f64,
    pub periods: f64,
}

/// The row time from a photo of a lamp blinking a `frequency_hz` tone (a 50 % square wave, FRAME.md's
/// `tone`): the period of its stripes, measured in the lit region with the most periods, is
/// `1 / (frequency x row time)` rows.
pub fn calibrate_photo(image: &GrayImage, frequency_hz: f64) -> Result<Option<Calibration>, CameraError> {
    let config = CameraConfig { mode: Mode::Tone, tones_hz: vec![frequency_hz], ..CameraConfig::default() };
    let trace = super::decode(image, &config)?;
    let best = trace
        .regions
        .iter()
        .filter_map(|r| Some((r.tone_period_rows?, r)))
        .filter(|(period, r)| regular(&r.curve.binary[r.span.0..r.span.1], *period))
        .map(|(period, r)| (period, (r.span.1 - r.span.0) as f64 / period))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    Ok(best.and_then(|(period_rows, periods)| {
        calibrate(period_rows, frequency_hz).map(|row_time_s| Calibration { row_time_s, period_rows, periods })
    }))
}

/// Whether a binary curve is a tone's stripes of `period` samples: every bright stripe with the dark one
/// after it (whatever the duty the smear and the threshold leave) spans the period, within a quarter. An
/// OOK beacon's stripes, one to three chips wide, do not.
fn regular(binary: &[u8], period: f64) -> bool {
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=binary.len() {
        if i == binary.len() || binary[i] != binary[start] {
            runs.push((i - start) as f64);
            start = i;
        }
    }
    // The first and last runs are cut by the span's ends.
    let inner = runs.get(1..runs.len().saturating_sub(1)).unwrap_or_default();
    inner.len() >= 6 && inner.windows(2).all(|w| ((w[0] + w[1]) / period - 1.0).abs() < 0.25)
}

/// A user's cameras as their file holds them.
pub fn cameras_from_ron(text: &str) -> Result<Vec<CameraProfile>, String> {
    let cameras: Vec<CameraProfile> = ron::from_str(text).map_err(|e| e.to_string())?;
    match cameras.iter().find(|c| !(1e-7..=1e-3).contains(&c.row_time_s) || c.long_side < c.short_side) {
        Some(c) => Err(format!(
            "{} {}: row time {} s or size {} x {} is not a camera's",
            c.make,
            c.model,
            crate::text::Compact(c.row_time_s),
            c.long_side,
            c.short_side
        )),
        None => Ok(cameras),
    }
}

/// A user's cameras as their file is written.
pub fn cameras_to_ron(cameras: &[CameraProfile]) -> Result<String, String> {
    ron::ser::to_string_pretty(cameras, ron::ser::PrettyConfig::new().struct_names(false)).map_err(|e| e.to_string())
}

/// The row time from a photo of a lamp whose tone is `frequency_hz`, given the tone's period in rows.
pub fn calibrate(period_rows: f64, frequency_hz: f64) -> Option<f64> {
    let t = 1.0 / (period_rows * frequency_hz);
    (period_rows > 1.0 && frequency_hz > 0.0 && t.is_finite()).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exif(make: Option<&str>, model: &str) -> ExifInfo {
        ExifInfo { make: make.map(Into::into), model: Some(model.into()), exposure_s: None }
    }

    #[test]
    fn a_profile_matches_its_camera_and_no_other() {
        let find = |e: &ExifInfo, w, h| find(built_in(), e, w, h).map(|p| p.model.as_str());
        assert_eq!(find(&exif(Some("NIKON CORPORATION"), "NIKON 1 J1"), 1920, 1080), Some("J1"));
        assert_eq!(find(&exif(Some("Nokia"), "Lumia 1020"), 4352, 7712), Some("Lumia 1020"), "portrait too");
        assert_eq!(find(&exif(None, "Nokia Lumia 1020"), 7712, 4352), Some("Lumia 1020"), "the make in the model");
        // A Samsung whose model holds the letters "J1", at the J1's size: not the J1.
        assert_eq!(find(&exif(Some("samsung"), "SM-J120F"), 1920, 1080), None);
        assert_eq!(find(&exif(Some("Canon"), "J1"), 1920, 1080), None, "another make");
        assert_eq!(find(&exif(None, "Lumia 1020"), 7712, 4352), None, "no make anywhere");
        assert_eq!(find(&exif(Some("Nokia"), "Lumia 1020"), 3840, 2160), None, "another sensor mode");
        assert_eq!(find(&ExifInfo::default(), 7712, 4352), None, "no EXIF");
    }

    #[test]
    fn a_calibration_photo_gives_the_row_time() {
        // A 2000 Hz lamp whose stripes repeat every 23.77 rows: 1 / (23.77 * 2000) = 21.03 us a row.
        let t = calibrate(23.77, 2000.0).unwrap();
        assert!((t * 1e6 - 21.035).abs() < 0.01, "{t}");
        assert_eq!(calibrate(0.5, 2000.0), None);
        assert_eq!(calibrate(20.0, 0.0), None);
        assert_eq!(calibrate(f64::NAN, 2000.0), None);
    }
}
