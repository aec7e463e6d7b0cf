//! The Light-field view's work off the UI thread: a survey's models fit one beacon after another (counted,
//! cancellable), a beacon's field predicted over the plan at a height as an image, and a recording's bit
//! error rate against strength.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use egui::{Color32, ColorImage};
use lumisurvey_core::ber::BerCurve;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::gp::{BeaconModel, FitOptions, Gp, Prediction, models};
use lumisurvey_core::survey::Survey;

use crate::gui::jobs::Cancel;
use crate::gui::widgets::floor_plot::Extent;
use crate::gui::widgets::heatmap::cell_colour;

/// The field image's cells a side at most.
const MAX_CELLS_A_SIDE: usize = 160;

/// A survey's models, fit.
#[derive(Debug, Clone)]
pub struct Fitted {
    pub generation: u64,
    pub survey: Arc<Survey>,
    /// Each beacon's model, ready to predict, in the survey's order of beacons.
    pub models: Vec<(BeaconModel, Gp)>,
    /// The beacons that got none, and why.
    pub skipped: Vec<(BeaconId, String)>,
    /// For each model whose lamp has a position: each reading's distance to it, the reading, and the
    /// model's mean and standard deviation there (Fig. 8), nearest first.
    pub strength: Vec<Vec<[f64; 4]>>,
}

/// Fits every beacon of `survey` (one length scale per axis, the command line's three restarts), counting
/// the beacons done into `done`; `None` if cancelled.
pub fn fit(generation: u64, survey: Arc<Survey>, done: &AtomicUsize, cancel: &Cancel) -> Option<Fitted> {
    let (mut fitted, mut skipped, mut strength) = (Vec::new(), Vec::new(), Vec::new());
    for id in survey.beacons.iter().map(|b| b.id) {
        if cancel.is_cancelled() {
            return None;
        }
        match models::fit_beacon(&survey, id, &FitOptions::default()).and_then(|(m, _)| m.gp().map(|gp| (m, gp))) {
            Ok(model) => {
                strength.push(strength_of(&survey, &model.0, &model.1));
                fitted.push(model);
            }
            Err(e) => skipped.push((id, e.to_string())),
        }
        done.fetch_add(1, Ordering::Relaxed);
    }
    Some(Fitted { generation, survey, models: fitted, skipped, strength })
}

/// Each reading of `model` against the distance to its lamp, with the model there; empty if the survey
/// does not say where the lamp hangs.
fn strength_of(survey: &Survey, model: &BeaconModel, gp: &Gp) -> Vec<[f64; 4]> {
    let Some((lx, ly, lz)) = survey.beacon(model.beacon).and_then(|b| b.position_m) else { return Vec::new() };
    let points: Vec<f64> = model.readings.iter().flat_map(|r| [r.0, r.1, r.2]).collect();
    let mut out = vec![Prediction::default(); model.readings.len()];
    gp.predict_into(&points, &mut out);
    let mut rows: Vec<[f64; 4]> = model
        .readings
        .iter()
        .zip(&out)
        .map(|(r, p)| {
            let d = ((r.0 - lx).powi(2) + (r.1 - ly).powi(2) + (r.2 - lz).powi(2)).sqrt();
            [d, r.3, p.mean, p.std()]
        })
        .collect();
    rows.sort_by(|a, b| a[0].total_cmp(&b[0]));
    rows
}

/// What a field image shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layer {
    /// The fitted mean, dBFS.
    #[default]
    Mean,
    /// Its standard deviation, dB.
    Std,
}

/// Which image: the models' generation, the beacon, the height in millimetres, the layer.
pub type ImageKey = (u64, BeaconId, i64, Layer);

/// A beacon's field over a rectangle, as an image, with the range its colours span.
#[derive(Debug, Clone)]
pub struct FieldImage {
    pub image: ColorImage,
    pub extent_m: Extent,
    pub range: (f64, f64),
}

/// `gp`'s mean or standard deviation over `extent_m` at `height_m`, on at most [`MAX_CELLS_A_SIDE`] cells a
/// side, coloured from its lowest to its highest value.
pub fn field_image(gp: &Gp, extent_m: Extent, height_m: f64, layer: Layer, cancel: &Cancel) -> Option<FieldImage> {
    let ((x0, y0), (x1, y1)) = extent_m;
    let cell = ((x1 - x0).max(y1 - y0) / MAX_CELLS_A_SIDE as f64).max(0.02);
    let (w, h) = ((((x1 - x0) / cell).ceil() as usize).max(1), (((y1 - y0) / cell).ceil() as usize).max(1));
    let mut points = Vec::with_capacity(w * h * 3);
    for r in 0..h {
        for c in 0..w {
            // Rows go down from the top of the rectangle.
            points.extend([x0 + (c as f64 + 0.5) * cell, y1 - (r as f64 + 0.5) * cell, height_m]);
        }
    }
    let mut out = vec![Prediction::default(); w * h];
    for (chunk, into) in points.chunks(3 * 1024).zip(out.chunks_mut(1024)) {
        if cancel.is_cancelled() {
            return None;
        }
        gp.predict_into(chunk, into);
    }
    let values: Vec<f64> = out.iter().map(|p| if layer == Layer::Mean { p.mean } else { p.std() }).collect();
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let span = (hi - lo).max(1e-9);
    let pixels: Vec<Color32> = values.iter().map(|&v| cell_colour(((v - lo) / span) as f32)).collect();
    let extent_m = ((x0, y1 - h as f64 * cell), (x0 + w as f64 * cell, y1));
    Some(FieldImage { image: ColorImage::new([w, h], pixels), extent_m, range: (lo, hi) })
}

/// The bit error rate of `id` against strength in the recording at `path` (a WAV of that beacon, the
/// strongest if there are more), as `lumisurvey ber` counts it with its defaults (the default chip rate,
/// channel 0, 2 dB bins).
pub fn ber(path: &std::path::Path, id: BeaconId) -> Result<BerCurve, String> {
    lumisurvey_core::ber::curve_of_wav(path, id, lumisurvey_core::frame::DEFAULT_CHIP_RATE_HZ, 0, 2.0)
        .map_err(|e| e.to_string())
}
