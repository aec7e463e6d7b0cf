//! Camera profiles: a camera's row time, which no EXIF field holds. Keyed by make, model and the
//! resolution (the row time belongs to a sensor mode), as `OpenDroneMap` keeps rolling-shutter readout
//! times. The built-in ones come from measurements published with real photos; [`calibrate`] makes one from
//! a photo of a lamp at a known frequency.

use super::photo::ExifInfo;

/// One camera in one sensor mode.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraProfile {
    pub make: String,
    pub model: String,
    /// The image's long and short sides, pixels (either orientation matches).
    pub long_side: u32,
    pub short_side: u32,
    pub row_time_s: f64,
    /// The focal length in pixels of the full image, where known (for `locate-photo`).
    pub focal_px: Option<f64>,
    /// Where the figure comes from.
    pub source: String,
}

/// Profiles measured by others, with their sources.
pub fn built_in() -> Vec<CameraProfile> {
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
    /// Whether this profile is of the camera that took a photo of `width x height`.
    pub fn matches(&self, exif: &ExifInfo, width: u32, height: u32) -> bool {
        let same =
            |a: &Option<String>, b: &str| a.as_deref().is_some_and(|a| a.to_lowercase().contains(&b.to_lowercase()));
        let model_ok = same(&exif.model, &self.model);
        let make_ok = exif.make.is_none() || same(&exif.make, &self.make) || model_ok;
        model_ok && make_ok && width.max(height) == self.long_side && width.min(height) == self.short_side
    }
}

/// The profile of the camera that took a photo, among `profiles`.
pub fn find<'a>(profiles: &'a [CameraProfile], exif: &ExifInfo, width: u32, height: u32) -> Option<&'a CameraProfile> {
    profiles.iter().find(|p| p.matches(exif, width, height))
}

/// The row time from a photo of a lamp whose tone is `frequency_hz`, given the tone's period in rows.
pub fn calibrate(period_rows: f64, frequency_hz: f64) -> Option<f64> {
    let t = 1.0 / (period_rows * frequency_hz);
    (period_rows > 1.0 && frequency_hz > 0.0 && t.is_finite()).then_some(t)
}
