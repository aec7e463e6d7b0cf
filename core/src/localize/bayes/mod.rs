//! Bayesian localization with the survey's light-field models (paper, Section VI): the posterior over
//! position on a grid for one observation, and a particle filter for a recording ([`filter`]).
//!
//! **Observation.** What a window of frames heard: a level `a_b` (dBFS, the mean over its good frames) for
//! each beacon `b` heard; every other beacon that has a model was *not* heard, and that says something too.
//!
//! **Likelihood.** For a position `x`, with each beacon's Gaussian process giving a mean `mu_b(x)` and a
//! latent standard deviation `s_b(x)`, its noise `s_n,b` and an observation's own spread `s_o`
//! ([`OBSERVATION_STD_DB`]):
//!
//! `p(obs | x) = prod_{b heard} P_b(x) p(a_b | x) * prod_{b not heard} (1 - P_b(x))`, where
//! `p(a | x) = (1 - e) N(a; mu_b(x), s_b(x)^2 + s_n,b^2 + s_o^2) + e / W` is the GP density with a small
//! chance `e` ([`OUTLIER_SHARE`]) of a reading off the model anywhere in a `W` dB range ([`OUTLIER_RANGE_DB`]).
//!
//! **Detection model** `P_b(x)`, the chance that the decoder reports `b` at `x`: a lamp goes unheard when it
//! is below the decoder's threshold, when it is far from where it was ever heard, or when it sits under a
//! stronger lamp (at about the same level the two collide; far below, cancellation may not reach it). It is
//! a logistic model, `P_b(x) = sigmoid(w . f_b(x))`, clamped to `[0.03, 0.85]` (see
//! [`detection::P_MAX`]), of the features
//!
//! - `1`;
//! - the level, `(mu_b(x) + 60) / 10`;
//! - the uncertainty `u_b(x) = s_b(x) / s_f,b` (0 among its readings, 1 far from them, where `mu_b` is just
//!   the model's mean);
//! - the collision with the strongest other beacon `c` predicted with `u_c < 1/2` there:
//!   `(1 - u_c) exp(-((mu_b - mu_c) / 3 dB)^2)`;
//! - the depth under it: `(1 - u_c) max(0, mu_c - mu_b) / 10 dB`;
//!
//! with `w` fit by maximum likelihood to the survey itself: every fingerprint and every modelled beacon is
//! an example, heard there or not. The decoder's threshold and its reach of cancellation are learned from
//! what it did while surveying, not assumed (the `bayes` tests check the model against captures of a room
//! the survey did not see).
//!
//! **Posterior.** A uniform prior over each floor's box (its fingerprints' extent and [`MARGIN_M`] beyond),
//! on a grid of [`LightMap::spacing_m`] at the floor's median fingerprint height. The estimate is the
//! posterior mean on the most probable floor, its covariance in the plane an ellipse, and `uncertainty_m`
//! the RMS distance from the mean (the square root of the covariance's trace).
//!
//! Each beacon's predictions are cached on the grid, within a window of its readings (three length scales
//! round them); outside, the model predicts its mean with its whole variance and one value stands for the
//! rest of the floor. A floor with none of a beacon's readings within [`FLOOR_REACH_M`] of its height is all
//! "far" for it. Between nodes, the cached values are interpolated bilinearly.

pub mod detection;
pub mod filter;
#[cfg(test)]
mod tests;

use detection::{DetectionModel, Levels};

use super::{Ellipse, Estimate};
use crate::frame::BeaconId;
use crate::gp::{Gp, GpError, ModelsFile, Prediction};
use crate::survey::Survey;

/// The spread of one observation's level about the field at its position, dB, beyond the model's noise: a
/// window's mean over fewer frames than a fingerprint's, a receiver held differently.
pub const OBSERVATION_STD_DB: f64 = 1.0;
/// The share of readings off the model.
pub const OUTLIER_SHARE: f64 = 0.02;
/// The range an off-model reading falls in, dB.
pub const OUTLIER_RANGE_DB: f64 = 60.0;
/// A floor's box reaches this far beyond its fingerprints.
pub const MARGIN_M: f64 = 0.5;
/// The default grid spacing.
pub const DEFAULT_SPACING_M: f64 = 0.1;
/// The most nodes a map caches, over all floors and beacons (each 16 bytes, though only within each beacon's
/// window), and the most cells of all floors together (a posterior holds a number a cell): a coarser grid is
/// taken above either.
pub const MAX_NODES: usize = 20_000_000;
pub const MAX_CELLS: usize = 4_000_000;

/// Errors of building a map from models.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BayesError {
    #[error("the models are of survey {models:?}, not of {survey:?}: fit this survey's with `lumisurvey gp fit`")]
    OtherSurvey { models: String, survey: String },
    #[error("the models file holds no models")]
    NoModels,
    #[error("the survey has no fingerprints with a position")]
    NoFingerprints,
    #[error("the model of {beacon}: {cause}")]
    Model { beacon: String, cause: GpError },
}

/// Cached values of one beacon at one grid node.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Node {
    mean_dbfs: f32,
    /// Of a reading: the latent, the model's noise and [`OBSERVATION_STD_DB`] together.
    std_db: f32,
    log_heard: f32,
    log_missed: f32,
}

impl Node {
    fn lerp(a: Self, b: Self, t: f32) -> Self {
        let l = |p: f32, q: f32| p + (q - p) * t;
        Self {
            mean_dbfs: l(a.mean_dbfs, b.mean_dbfs),
            std_db: l(a.std_db, b.std_db),
            log_heard: l(a.log_heard, b.log_heard),
            log_missed: l(a.log_missed, b.log_missed),
        }
    }

    /// The log likelihood of this beacon's part of an observation: heard at `level`, or not heard.
    fn log_likelihood(&self, level_dbfs: Option<f64>) -> f64 {
        match level_dbfs {
            None => f64::from(self.log_missed),
            Some(a) => {
                let s = f64::from(self.std_db);
                let z = (a - f64::from(self.mean_dbfs)) / s;
                let gauss = (-0.5 * z * z).exp() / (s * (2.0 * std::f64::consts::PI).sqrt());
                f64::from(self.log_heard) + ((1.0 - OUTLIER_SHARE) * gauss + OUTLIER_SHARE / OUTLIER_RANGE_DB).ln()
            }
        }
    }
}

/// One beacon on one floor: its nodes within a window of the floor's grid, and the value beyond.
#[derive(Debug, Clone)]
struct BeaconField {
    /// The window's first node and its size, in the floor's node indices.
    ix0: usize,
    iy0: usize,
    nx: usize,
    ny: usize,
    nodes: Vec<Node>,
    far: Node,
}

impl BeaconField {
    fn node(&self, ix: usize, iy: usize) -> Node {
        if ix >= self.ix0 && iy >= self.iy0 && ix < self.ix0 + self.nx && iy < self.iy0 + self.ny {
            self.nodes[(iy - self.iy0) * self.nx + (ix - self.ix0)]
        } else {
            self.far
        }
    }
}

/// A floor's grid.
#[derive(Debug, Clone)]
struct FloorGrid {
    name: String,
    z_m: f64,
    x0: f64,
    y0: f64,
    nx: usize,
    ny: usize,
    /// One a modelled beacon, in [`LightMap::beacons`]' order.
    fields: Vec<BeaconField>,
}

impl FloorGrid {
    fn position(&self, ix: usize, iy: usize, spacing: f64) -> (f64, f64) {
        (self.x0 + ix as f64 * spacing, self.y0 + iy as f64 * spacing)
    }
}

/// A survey's light-field models, cached on each floor's grid for localizing.
#[derive(Debug, Clone)]
pub struct LightMap {
    beacons: Vec<BeaconId>,
    floors: Vec<FloorGrid>,
    spacing_m: f64,
    detection: DetectionModel,
}

/// One observation, prepared: the level of each modelled beacon heard, in [`LightMap::beacons`]' order.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    levels: Vec<Option<f64>>,
    /// Beacons heard that have no model (left out).
    pub unmodelled: usize,
}

impl Observation {
    /// Whether any modelled beacon was heard.
    pub fn heard_any(&self) -> bool {
        self.levels.iter().any(Option::is_some)
    }
}

/// The posterior over one floor's grid.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorPosterior {
    pub floor: String,
    /// The first node's position and the spacing, metres; nodes row after row (`x` fastest).
    pub origin_m: (f64, f64),
    pub spacing_m: f64,
    pub nx: usize,
    pub ny: usize,
    /// Of each node; over every floor they sum to 1.
    pub probability: Vec<f32>,
}

/// The posterior for one observation, and the estimate it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPosterior {
    pub floors: Vec<FloorPosterior>,
    pub estimate: Estimate,
}

impl LightMap {
    /// The map of `survey`'s `models` on grids of `spacing_m` (coarser where a map would pass
    /// [`MAX_NODES`]). Models that are stale are used as they are: the caller says so ([`ModelsFile::stale`]).
    pub fn new(survey: &Survey, models: &ModelsFile, spacing_m: f64) -> Result<Self, BayesError> {
        if models.survey != survey.name.as_str() {
            return Err(BayesError::OtherSurvey { models: models.survey.clone(), survey: survey.name.to_string() });
        }
        if models.models.is_empty() {
            return Err(BayesError::NoModels);
        }
        let mut ordered: Vec<_> = models.models.iter().collect();
        ordered.sort_by_key(|m| m.beacon);
        ordered.dedup_by_key(|m| m.beacon);
        let gps: Vec<(BeaconId, Gp)> = ordered
            .iter()
            .map(|m| {
                m.gp()
                    .map(|gp| (m.beacon, gp))
                    .map_err(|cause| BayesError::Model { beacon: m.beacon.to_string(), cause })
            })
            .collect::<Result<_, _>>()?;
        let spacing_m = if spacing_m.is_finite() && spacing_m > 0.0 { spacing_m } else { DEFAULT_SPACING_M };
        let boxes = floor_boxes(survey);
        if boxes.is_empty() {
            return Err(BayesError::NoFingerprints);
        }
        let mut spacing = spacing_m;
        let cells = |h: f64| -> f64 { boxes.iter().map(|b| ((b.3 - b.1) / h + 1.0) * ((b.5 - b.4) / h + 1.0)).sum() };
        while cells(spacing) > MAX_CELLS as f64 || cells(spacing) * gps.len() as f64 > MAX_NODES as f64 {
            spacing *= 1.25;
        }
        let floors: Vec<FloorGrid> = boxes
            .iter()
            .map(|(name, x0, z, x1, y0, y1)| FloorGrid {
                name: name.clone(),
                z_m: *z,
                x0: *x0,
                y0: *y0,
                nx: ((x1 - x0) / spacing).ceil() as usize + 1,
                ny: ((y1 - y0) / spacing).ceil() as usize + 1,
                fields: Vec::new(),
            })
            .collect();
        let detection = fit_detection(survey, &gps);
        let mut map = Self { beacons: gps.iter().map(|g| g.0).collect(), floors, spacing_m: spacing, detection };
        for floor in &mut map.floors {
            let predicted = crate::parallel::map(&gps, |_, (_, gp)| predict_window(gp, floor, spacing));
            let windows: Vec<Window<'_>> = predicted
                .iter()
                .zip(&gps)
                .map(|((field, predictions), (_, gp))| Window {
                    field,
                    predictions,
                    mean_dbfs: gp.mean(),
                    signal_std: gp.hyperparameters().signal_std,
                    noise_std: gp.hyperparameters().noise_std,
                })
                .collect();
            floor.fields = finish_fields(&windows, &map.detection);
        }
        Ok(map)
    }

    /// The modelled beacons, sorted.
    pub fn beacons(&self) -> &[BeaconId] {
        &self.beacons
    }

    /// The grid spacing used (coarser than asked where the map would have been too large).
    pub fn spacing_m(&self) -> f64 {
        self.spacing_m
    }

    pub fn detection(&self) -> &DetectionModel {
        &self.detection
    }

    /// The floors' names, in the survey's order of first fingerprint.
    pub fn floor_names(&self) -> impl Iterator<Item = &str> {
        self.floors.iter().map(|f| f.name.as_str())
    }

    /// `heard` as this map reads it: each modelled beacon's level (a beacon listed twice counts at its
    /// stronger), the rest counted as unmodelled. Levels that are not finite are left out.
    pub fn observation(&self, heard: &[(BeaconId, f64)]) -> Observation {
        let mut levels = vec![None; self.beacons.len()];
        let mut unmodelled = 0;
        for &(id, dbfs) in heard.iter().filter(|h| h.1.is_finite()) {
            match self.beacons.binary_search(&id) {
                Ok(b) => levels[b] = Some(levels[b].map_or(dbfs, |l: f64| l.max(dbfs))),
                Err(_) => unmodelled += 1,
            }
        }
        Observation { levels, unmodelled }
    }

    /// The chance that `beacon` is heard at `(x, y)` on floor `floor` (an index); `None` for a beacon
    /// without a model or a floor the map does not have.
    pub fn heard_probability(&self, beacon: BeaconId, floor: usize, x_m: f64, y_m: f64) -> Option<f64> {
        let b = self.beacons.binary_search(&beacon).ok()?;
        let field = &self.floors.get(floor)?.fields[b];
        Some(f64::from(self.interpolate(floor, field, x_m, y_m).log_heard).exp())
    }

    /// `field`'s node values at `(x, y)` of floor `floor`, bilinearly between nodes (the edge's beyond).
    fn interpolate(&self, floor: usize, field: &BeaconField, x_m: f64, y_m: f64) -> Node {
        let (ix, iy, ix1, iy1, tx, ty) = self.cell(floor, x_m, y_m);
        let bottom = Node::lerp(field.node(ix, iy), field.node(ix1, iy), tx);
        let top = Node::lerp(field.node(ix, iy1), field.node(ix1, iy1), tx);
        Node::lerp(bottom, top, ty)
    }

    /// The grid cell holding `(x, y)` on floor `floor` and the place within it.
    fn cell(&self, floor: usize, x_m: f64, y_m: f64) -> (usize, usize, usize, usize, f32, f32) {
        let f = &self.floors[floor];
        let place = |offset: f64, count: usize| {
            let u = (offset / self.spacing_m).clamp(0.0, (count - 1) as f64);
            if u.is_nan() { 0.0 } else { u }
        };
        let (u, v) = (place(x_m - f.x0, f.nx), place(y_m - f.y0, f.ny));
        let (ix, iy) = ((u as usize).min(f.nx.saturating_sub(2)), (v as usize).min(f.ny.saturating_sub(2)));
        let (ix1, iy1) = ((ix + 1).min(f.nx - 1), (iy + 1).min(f.ny - 1));
        (ix, iy, ix1, iy1, (u - ix as f64) as f32, (v - iy as f64) as f32)
    }

    /// The log likelihood of `observation` at `(x, y)` on floor `floor` (an index).
    pub(crate) fn log_likelihood(&self, observation: &Observation, floor: usize, x_m: f64, y_m: f64) -> f64 {
        let f = &self.floors[floor];
        f.fields
            .iter()
            .zip(&observation.levels)
            .map(|(field, &level)| self.interpolate(floor, field, x_m, y_m).log_likelihood(level))
            .sum()
    }

    /// The posterior over every floor's grid for `heard`, and its estimate; `None` if it heard no beacon
    /// with a model.
    pub fn posterior(&self, heard: &[(BeaconId, f64)]) -> Option<GridPosterior> {
        let observation = self.observation(heard);
        if !observation.heard_any() {
            return None;
        }
        let mut logs: Vec<Vec<f64>> = self.floors.iter().map(|f| self.floor_log_likelihood(f, &observation)).collect();
        let top = logs.iter().flatten().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut total = 0.0;
        for l in logs.iter_mut().flatten() {
            *l = (*l - top).exp();
            total += *l;
        }
        let floors: Vec<FloorPosterior> = self
            .floors
            .iter()
            .zip(&logs)
            .map(|(f, w)| FloorPosterior {
                floor: f.name.clone(),
                origin_m: (f.x0, f.y0),
                spacing_m: self.spacing_m,
                nx: f.nx,
                ny: f.ny,
                probability: w.iter().map(|&p| (p / total) as f32).collect(),
            })
            .collect();
        let (best, _) =
            logs.iter().enumerate().map(|(i, w)| (i, w.iter().sum::<f64>())).max_by(|a, b| a.1.total_cmp(&b.1))?;
        let f = &self.floors[best];
        let points =
            (0..f.ny).flat_map(|iy| (0..f.nx).map(move |ix| (ix, iy))).zip(&logs[best]).map(|((ix, iy), &w)| {
                let (x, y) = f.position(ix, iy, self.spacing_m);
                (x, y, w)
            });
        let estimate = weighted_estimate(points, &f.name, f.z_m)?;
        Some(GridPosterior { floors, estimate })
    }

    /// The log likelihood at every node of floor `f`: the far values of every beacon, corrected within each
    /// beacon's window.
    fn floor_log_likelihood(&self, f: &FloorGrid, observation: &Observation) -> Vec<f64> {
        let base: f64 = f.fields.iter().zip(&observation.levels).map(|(field, &l)| field.far.log_likelihood(l)).sum();
        let mut logs = vec![base; f.nx * f.ny];
        for (field, &level) in f.fields.iter().zip(&observation.levels) {
            let far = field.far.log_likelihood(level);
            for wy in 0..field.ny {
                let row = (field.iy0 + wy) * f.nx + field.ix0;
                for (wx, node) in field.nodes[wy * field.nx..(wy + 1) * field.nx].iter().enumerate() {
                    logs[row + wx] += node.log_likelihood(level) - far;
                }
            }
        }
        logs
    }

    /// A node drawn from the posterior's weights `floors` (as [`Self::posterior`] gives them), as a floor index
    /// and a position spread uniformly over its cell, from `u`, `jx`, `jy` in `[0, 1)`.
    pub(crate) fn draw(
        &self,
        floors: &[FloorPosterior],
        cumulative: &[f64],
        u: f64,
        jx: f64,
        jy: f64,
    ) -> (usize, f64, f64) {
        let k = cumulative.partition_point(|&c| c < u).min(cumulative.len().saturating_sub(1));
        let mut rest = k;
        for (i, f) in floors.iter().enumerate() {
            if rest < f.probability.len() {
                let (ix, iy) = (rest % f.nx, rest / f.nx);
                let (x, y) = self.floors[i].position(ix, iy, self.spacing_m);
                return (i, x + (jx - 0.5) * self.spacing_m, y + (jy - 0.5) * self.spacing_m);
            }
            rest -= f.probability.len();
        }
        (0, self.floors[0].x0, self.floors[0].y0)
    }

    pub fn floor_count(&self) -> usize {
        self.floors.len()
    }

    /// Floor `i`'s box: `(x0, y0, x1, y1)`, metres, and its height.
    pub fn floor_box(&self, i: usize) -> ((f64, f64, f64, f64), f64) {
        let f = &self.floors[i];
        let (x1, y1) = f.position(f.nx - 1, f.ny - 1, self.spacing_m);
        ((f.x0, f.y0, x1, y1), f.z_m)
    }

    /// Floor `i`'s name (as the survey's fingerprints name it).
    pub fn floor_name(&self, i: usize) -> &str {
        &self.floors[i].name
    }
}

/// The weighted mean, covariance and ellipse of `(x, y, weight)`; `None` if the weights are all 0.
pub(crate) fn weighted_estimate(
    points: impl Iterator<Item = (f64, f64, f64)> + Clone,
    floor: &str,
    z_m: f64,
) -> Option<Estimate> {
    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for (x, y, w) in points.clone() {
        sw += w;
        sx += w * x;
        sy += w * y;
    }
    if !(sw > 0.0 && sw.is_finite()) {
        return None;
    }
    let (mx, my) = (sx / sw, sy / sw);
    let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
    for (x, y, w) in points {
        cxx += w * (x - mx) * (x - mx);
        cxy += w * (x - mx) * (y - my);
        cyy += w * (y - my) * (y - my);
    }
    let (cxx, cxy, cyy) = (cxx / sw, cxy / sw, cyy / sw);
    Some(Estimate {
        position_m: (mx, my, z_m),
        floor: floor.to_owned(),
        neighbours: Vec::new(),
        uncertainty_m: (cxx + cyy).max(0.0).sqrt(),
        ellipse: Some(Ellipse::of_covariance(cxx, cxy, cyy)),
    })
}

/// A floor's name and its fingerprints' positions.
type FloorPoints = (String, Vec<(f64, f64, f64)>);

/// Each floor's `(name, x0, z, x1, y0, y1)`: its fingerprints' extent with [`MARGIN_M`] round it, at their
/// median height, in the order the floors first appear.
fn floor_boxes(survey: &Survey) -> Vec<(String, f64, f64, f64, f64, f64)> {
    let mut floors: Vec<FloorPoints> = Vec::new();
    for f in survey.fingerprints.iter().filter(|f| [f.x_m, f.y_m, f.z_m].iter().all(|v| v.is_finite())) {
        match floors.iter_mut().find(|(name, _)| name == f.floor.as_str()) {
            Some((_, points)) => points.push((f.x_m, f.y_m, f.z_m)),
            None => floors.push((f.floor.to_string(), vec![(f.x_m, f.y_m, f.z_m)])),
        }
    }
    floors
        .into_iter()
        .map(|(name, points)| {
            let fold = |pick: fn(&(f64, f64, f64)) -> f64| {
                points.iter().map(pick).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
            };
            let (x0, x1) = fold(|p| p.0);
            let (y0, y1) = fold(|p| p.1);
            let mut z: Vec<f64> = points.iter().map(|p| p.2).collect();
            z.sort_by(f64::total_cmp);
            (name, x0 - MARGIN_M, z[z.len() / 2], x1 + MARGIN_M, y0 - MARGIN_M, y1 + MARGIN_M)
        })
        .collect()
}

/// A beacon's window on `floor` (its readings' extent and three length scales round it) and its predictions
/// there, row after row.
fn predict_window(gp: &Gp, floor: &FloorGrid, spacing: f64) -> (BeaconField, Vec<Prediction>) {
    let inputs = gp.inputs();
    let lengths = &gp.hyperparameters().length_scales;
    let reach = |axis: usize| lengths.get(axis).copied().flatten().map(|l| 3.0 * l);
    let extent = |axis: usize| {
        (0..inputs.len())
            .map(|i| inputs.row(i)[axis])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let index_range = |axis: usize, origin: f64, count: usize| -> (usize, usize) {
        let Some(r) = reach(axis) else { return (0, count) };
        let (lo, hi) = extent(axis);
        let first = (((lo - r - origin) / spacing).floor().max(0.0) as usize).min(count);
        let last = ((((hi + r - origin) / spacing).ceil() + 1.0).max(0.0) as usize).min(count);
        (first, last.max(first))
    };
    let ((ix0, ix1), (iy0, iy1)) = if heard_near_height(gp, floor.z_m) {
        (index_range(0, floor.x0, floor.nx), index_range(1, floor.y0, floor.ny))
    } else {
        // Never heard on this floor: far everywhere on it, whatever a model blind to height would say.
        ((0, 0), (0, 0))
    };
    let (nx, ny) = (ix1 - ix0, iy1 - iy0);
    let mut points = Vec::with_capacity(nx * ny * 3);
    for iy in iy0..iy1 {
        for ix in ix0..ix1 {
            let (x, y) = floor.position(ix, iy, spacing);
            points.extend([x, y, floor.z_m]);
        }
    }
    let mut predictions = vec![Prediction::default(); nx * ny];
    gp.predict_into(&points, &mut predictions);
    (BeaconField { ix0, iy0, nx, ny, nodes: Vec::new(), far: Node::default() }, predictions)
}

/// Readings more than this far above or below a floor's height are of another floor.
pub const FLOOR_REACH_M: f64 = 1.5;

/// Whether `gp` has a reading within [`FLOOR_REACH_M`] of height `z_m`. A beacon heard on one floor only has
/// readings at one height, and a model that leaves that axis out would carry it to every floor.
fn heard_near_height(gp: &Gp, z_m: f64) -> bool {
    let inputs = gp.inputs();
    (0..inputs.len()).any(|i| (inputs.row(i)[2] - z_m).abs() <= FLOOR_REACH_M)
}

/// What the detection model reads of beacon `b` where the beacons' predictions are `predicted` (`(mean,
/// uncertainty)` of each, in order).
fn levels_of(b: usize, predicted: &[(f64, f64)]) -> Levels {
    let strongest_other = predicted
        .iter()
        .enumerate()
        .filter(|&(c, &(_, u))| c != b && u < 0.5)
        .map(|(_, &p)| p)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    Levels { mean_dbfs: predicted[b].0, uncertainty: predicted[b].1, strongest_other }
}

fn uncertainty(p: &Prediction, signal_std: f64) -> f64 {
    (p.std() / signal_std.max(1e-9)).clamp(0.0, 1.0)
}

/// Fits the detection model to every fingerprint of `survey` and every modelled beacon (at most 200,000
/// examples, every `k`-th fingerprint above that).
fn fit_detection(survey: &Survey, gps: &[(BeaconId, Gp)]) -> DetectionModel {
    let usable: Vec<_> =
        survey.fingerprints.iter().filter(|f| [f.x_m, f.y_m, f.z_m].iter().all(|v| v.is_finite())).collect();
    let step = (usable.len() * gps.len()).div_ceil(200_000).max(1);
    let chosen: Vec<_> = usable.iter().step_by(step).collect();
    let points: Vec<f64> = chosen.iter().flat_map(|f| [f.x_m, f.y_m, f.z_m]).collect();
    let predicted: Vec<Vec<(f64, f64)>> = crate::parallel::map(gps, |_, (_, gp)| {
        let mut out = vec![Prediction::default(); chosen.len()];
        gp.predict_into(&points, &mut out);
        let sf = gp.hyperparameters().signal_std;
        // At a fingerprint of a floor the beacon was never heard on, its far value.
        out.iter()
            .zip(&chosen)
            .map(|(p, f)| if heard_near_height(gp, f.z_m) { (p.mean, uncertainty(p, sf)) } else { (gp.mean(), 1.0) })
            .collect()
    });
    let mut examples = Vec::with_capacity(chosen.len() * gps.len());
    let mut at = vec![(0.0, 0.0); gps.len()];
    for (i, f) in chosen.iter().enumerate() {
        for (b, p) in predicted.iter().enumerate() {
            at[b] = p[i];
        }
        for (b, (id, _)) in gps.iter().enumerate() {
            let heard = f.amplitude_dbfs(*id).is_some_and(f64::is_finite);
            examples.push((levels_of(b, &at), heard));
        }
    }
    DetectionModel::fit(&examples)
}

/// One beacon's predictions within its window on a floor, and its model's scales.
struct Window<'a> {
    field: &'a BeaconField,
    predictions: &'a [Prediction],
    mean_dbfs: f64,
    signal_std: f64,
    noise_std: f64,
}

impl Window<'_> {
    /// The prediction at node `(ix, iy)` as `(mean, uncertainty)`: the far value outside the window.
    fn at(&self, ix: usize, iy: usize) -> (f64, f64) {
        let f = self.field;
        if ix >= f.ix0 && iy >= f.iy0 && ix < f.ix0 + f.nx && iy < f.iy0 + f.ny {
            let p = &self.predictions[(iy - f.iy0) * f.nx + (ix - f.ix0)];
            (p.mean, uncertainty(p, self.signal_std))
        } else {
            (self.mean_dbfs, 1.0)
        }
    }

    fn node(&self, p: &Prediction, levels: &Levels, detection: &DetectionModel) -> Node {
        let probability = detection.probability(levels);
        let variance = p.variance.max(0.0) + self.noise_std.powi(2) + OBSERVATION_STD_DB.powi(2);
        Node {
            mean_dbfs: p.mean as f32,
            std_db: variance.sqrt() as f32,
            log_heard: probability.ln() as f32,
            log_missed: (1.0 - probability).ln() as f32,
        }
    }
}

/// The nodes of every beacon on a floor from their predictions: the detection model reads every beacon's
/// prediction at each node. Beyond its window a beacon has its mean with all of its variance.
fn finish_fields(windows: &[Window<'_>], detection: &DetectionModel) -> Vec<BeaconField> {
    let mut at = vec![(0.0, 0.0); windows.len()];
    windows
        .iter()
        .enumerate()
        .map(|(b, w)| {
            let field = w.field;
            let nodes = w
                .predictions
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    let (ix, iy) = (field.ix0 + k % field.nx, field.iy0 + k / field.nx);
                    for (slot, other) in at.iter_mut().zip(windows) {
                        *slot = other.at(ix, iy);
                    }
                    w.node(p, &levels_of(b, &at), detection)
                })
                .collect();
            let far_prediction = Prediction { mean: w.mean_dbfs, variance: w.signal_std.powi(2) };
            let far_levels = Levels { mean_dbfs: w.mean_dbfs, uncertainty: 1.0, strongest_other: None };
            BeaconField { nodes, far: w.node(&far_prediction, &far_levels, detection), ..field.clone() }
        })
        .collect()
}
