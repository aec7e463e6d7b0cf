//! A beacon's coverage of a floor, worked out by a job: its strength over a grid of the floor (core's
//! `strength_grid`), and that grid as a heatmap image. Slow for a large survey, so never on the UI thread.

use egui::ColorImage;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::localize::DEFAULT_FLOOR_DBFS;
use lumisurvey_core::survey::Fingerprint;
use lumisurvey_core::survey::coverage::{Grid, strength_grid};

use crate::gui::jobs::Cancel;
use crate::gui::widgets::floor_plot::Extent;
use crate::gui::widgets::heatmap::heat_image;

/// The grid and its image.
#[derive(Debug, Clone)]
pub struct Coverage {
    pub grid: Grid,
    /// The weakest and strongest reading of the beacon, the ends of the colour ramp.
    pub range_dbfs: (f64, f64),
    pub image: ColorImage,
}

/// What was asked: the floor's fingerprints, the beacon, the extent and the sparse distance.
#[derive(Debug, Clone)]
pub struct Ask {
    pub fingerprints: Vec<Fingerprint>,
    pub beacon: BeaconId,
    pub extent_m: Extent,
    pub sparse_m: f64,
}

/// `Some(None)` when no fingerprint heard the beacon (nothing to draw); `None` when cancelled.
pub fn coverage(ask: &Ask, cancel: &Cancel) -> Option<Option<Coverage>> {
    let values = ask.fingerprints.iter().filter_map(|f| f.amplitude_dbfs(ask.beacon));
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return Some(None);
    }
    let (min, max) = ask.extent_m;
    let cell_m = ((max.0 - min.0).max(max.1 - min.1) / 200.0).max(0.05);
    let sparse_m = ask.sparse_m.max(0.05);
    let grid = strength_grid(&ask.fingerprints, ask.beacon, ask.extent_m, cell_m, 2.0 * sparse_m, DEFAULT_FLOOR_DBFS);
    if cancel.is_cancelled() {
        return None;
    }
    let image = heat_image(&grid, (lo, hi), sparse_m);
    Some(Some(Coverage { grid, range_dbfs: (lo, hi), image }))
}
