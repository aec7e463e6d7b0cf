//! A particle filter through a recording: every step, the frames of that step alone (none counted twice)
//! are one observation, weighed by the parent module's likelihood.
//!
//! **State** of a particle: position `(x, y)`, velocity `(v_x, v_y)` and floor. **Motion**, over a step of
//! `dt`: the velocity relaxes towards a fresh random one, `v <- r v + sqrt(1 - r^2) s w` with
//! `r = exp(-dt / tau)` ([`VELOCITY_MEMORY_S`]), `s = speed / sqrt(2)` per axis ([`FilterConfig::speed_mps`],
//! a walking speed) and `w` standard normal; the position moves by `v dt` plus a small diffusion
//! ([`DIFFUSION_M_PER_SQRT_S`]); a particle leaving its floor's box is reflected back; with a chance of
//! [`FLOOR_CHANGE_PER_S`] a second it moves to another floor (stairs, a lift).
//!
//! **Observation time.** A step's levels are means over its frames, so they describe the receiver at the
//! step's middle: a particle's likelihood is read at `x - v dt / 2`, and the estimate is of the step's end.
//!
//! **A step that heard nothing** moves the particles on but does not weigh them. On a walk such a step is
//! most often two lamps of about one level colliding, or the decoder locking again after a turn, in a
//! place where the survey's dwells (long enough for a trial lock) heard both: weighed by the detection model
//! it pushes the particles out of the right place, step after step. (Measured on the README's walk: the
//! median error 0.23 m skipping them, 0.21 to 0.33 m over filter seeds weighing them.)
//!
//! **Start.** The first step that hears a modelled beacon draws the particles from that observation's grid
//! posterior; until then there is no estimate. **Resampling**: systematic, when the effective sample size
//! falls below half the particles. The estimate is the weighted mean on the most probable floor, with its
//! covariance.
//!
//! **Smoothing** (a recording, [`track`]): the whole recording is known, so each step's estimate may use
//! the steps after it as well. Forward filtering, backward simulation (Godsill, Doucet and West 2004):
//! [`SMOOTHED_PATHS`] paths are drawn backwards through the filter's weighted particles, each step's
//! particle chosen with its filter weight times the motion model's density of moving from it to the path's
//! next state; a step's estimate is the paths' mean there. Where a stretch heard nothing (two lamps of one
//! level collide; nothing decodes between them), the steps either side of it place it.

use super::{LightMap, weighted_estimate};
use crate::audio::Detection;
use crate::frame::BeaconId;
use crate::localize::Estimate;
use crate::localize::track::{Step, TrackConfig, step_times, window_query};
use crate::sim::Rng;

/// How long a walker keeps a velocity, seconds.
pub const VELOCITY_MEMORY_S: f64 = 1.5;
/// The random spread of a position beyond its velocity, metres over a second's square root.
pub const DIFFUSION_M_PER_SQRT_S: f64 = 0.1;
/// The chance a second of moving to another floor.
pub const FLOOR_CHANGE_PER_S: f64 = 0.002;

/// How the filter runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterConfig {
    pub particles: usize,
    /// A typical walking speed, metres a second.
    pub speed_mps: f64,
    pub seed: u64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self { particles: 2000, speed_mps: 1.0, seed: 1 }
    }
}

#[derive(Debug, Clone, Copy)]
struct Particle {
    x: f64,
    y: f64,
    vx: f64,
    vy: f64,
    floor: usize,
}

/// The filter's particles and weights.
#[derive(Debug, Clone)]
pub struct ParticleFilter {
    config: FilterConfig,
    particles: Vec<Particle>,
    /// Log weights, up to a constant.
    log_weights: Vec<f64>,
    rng: Rng,
    /// Each step's weighted particles, when they are kept for smoothing (`None` before the start).
    history: Option<Vec<Option<Snapshot>>>,
}

/// The weighted particles of one step, before resampling, and the step's length.
#[derive(Debug, Clone)]
struct Snapshot {
    particles: Vec<Particle>,
    log_weights: Vec<f64>,
    dt_s: f64,
}

/// Paths drawn backwards through a recording's particles.
pub const SMOOTHED_PATHS: usize = 200;

/// The most particle states a track keeps for smoothing (each 40 bytes): an hour at 0.5 s steps of 2000
/// particles is 14 million. A longer track is filtered, not smoothed ([`smooths`] says which).
pub const MAX_SMOOTHED_STATES: f64 = 20e6;

/// Whether [`track`] smooths a recording of `duration_s` at `step_s` with `particles`.
pub fn smooths(particles: usize, duration_s: f64, step_s: f64) -> bool {
    particles.clamp(10, 1_000_000) as f64 * (duration_s / step_s.max(1e-3)) <= MAX_SMOOTHED_STATES
}

impl ParticleFilter {
    pub fn new(config: FilterConfig) -> Self {
        let config = FilterConfig {
            particles: config.particles.clamp(10, 1_000_000),
            speed_mps: if config.speed_mps.is_finite() && config.speed_mps > 0.0 { config.speed_mps } else { 1.0 },
            ..config
        };
        Self { config, particles: Vec::new(), log_weights: Vec::new(), rng: Rng::new(config.seed), history: None }
    }

    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// The particles as `(floor, x_m, y_m, weight)`, the weights summing to 1 (none before the start): the
    /// posterior to draw.
    pub fn cloud<'m>(&self, map: &'m LightMap) -> Vec<(&'m str, f64, f64, f64)> {
        let top = self.log_weights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let weights: Vec<f64> = self.log_weights.iter().map(|w| (w - top).exp()).collect();
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Vec::new();
        }
        self.particles.iter().zip(&weights).map(|(p, w)| (map.floor_name(p.floor), p.x, p.y, w / total)).collect()
    }

    /// Whether a beacon has been heard yet (the particles drawn).
    pub fn started(&self) -> bool {
        !self.particles.is_empty()
    }

    /// Moves the particles on by `dt_s` and weighs them by what the step heard; the estimate at the step's
    /// end, or `None` before the first step that heard a modelled beacon.
    pub fn step(&mut self, map: &LightMap, dt_s: f64, heard: &[(BeaconId, f64)]) -> Option<Estimate> {
        let observation = map.observation(heard);
        let dt = if dt_s.is_finite() { dt_s.clamp(0.0, 60.0) } else { 0.0 };
        if !self.started() {
            if !observation.heard_any() || self.start(map, heard).is_none() {
                if let Some(history) = &mut self.history {
                    history.push(None);
                }
                return None;
            }
        } else {
            self.predict(map, dt);
            // A step that heard nothing is not weighed (see the module's docs).
            let weigh = observation.heard_any();
            for (p, w) in self.particles.iter().zip(self.log_weights.iter_mut()).filter(|_| weigh) {
                let (x, y) = (p.x - p.vx * dt / 2.0, p.y - p.vy * dt / 2.0);
                *w += map.log_likelihood(&observation, p.floor, x, y);
            }
        }
        let estimate = self.estimate(map);
        if let Some(history) = &mut self.history {
            history.push(Some(Snapshot {
                particles: self.particles.clone(),
                log_weights: self.log_weights.clone(),
                dt_s: dt,
            }));
        }
        self.resample_if_needed();
        estimate
    }

    /// The motion model over a step of `dt`, for its density.
    fn motion(&self, map: &LightMap, dt: f64) -> Motion {
        let r = (-dt / VELOCITY_MEMORY_S).exp();
        let kick = ((1.0 - r * r).sqrt() * self.config.speed_mps / std::f64::consts::SQRT_2).max(1e-6);
        let diffusion = (DIFFUSION_M_PER_SQRT_S * dt.sqrt()).max(1e-6);
        let floors = map.floor_count();
        let change = 1.0 - (-FLOOR_CHANGE_PER_S * dt).exp();
        let other_floor = if floors > 1 { (change / (floors - 1) as f64).ln() } else { f64::NEG_INFINITY };
        Motion {
            dt,
            r,
            inverse_kick: 1.0 / kick,
            inverse_diffusion: 1.0 / diffusion,
            same_floor: (1.0 - change).ln(),
            other_floor,
        }
    }

    /// The smoothed estimate of every step kept (see the module's docs), `None` where the filter had not
    /// started.
    fn smoothed(&mut self, map: &LightMap) -> Vec<Option<Estimate>> {
        let Some(history) = self.history.take() else { return Vec::new() };
        let mut out: Vec<Option<Estimate>> = vec![None; history.len()];
        let Some(last) = history.iter().rposition(Option::is_some) else { return out };
        let draw = |weights: &[f64], rng: &mut Rng| -> usize {
            let total: f64 = weights.iter().sum();
            let mut u = rng.uniform() * total;
            for (i, w) in weights.iter().enumerate() {
                if u < *w {
                    return i;
                }
                u -= w;
            }
            weights.len() - 1
        };
        let normalized = |logs: &[f64]| -> Vec<f64> {
            let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            logs.iter().map(|l| if top.is_finite() { (l - top).exp() } else { 1.0 }).collect()
        };
        let Some(end) = &history[last] else { return out };
        let weights = normalized(&end.log_weights);
        let mut paths: Vec<Particle> =
            (0..SMOOTHED_PATHS).map(|_| end.particles[draw(&weights, &mut self.rng)]).collect();
        out[last] = self.paths_estimate(map, &paths);
        let mut scratch = Vec::new();
        for k in (0..last).rev() {
            let (Some(before), Some(after)) = (&history[k], &history[k + 1]) else { break };
            let motion = self.motion(map, after.dt_s);
            for state in &mut paths {
                scratch.clear();
                scratch.extend(
                    before.particles.iter().zip(&before.log_weights).map(|(p, w)| w + motion.log_density(p, state)),
                );
                let weights = normalized(&scratch);
                *state = before.particles[draw(&weights, &mut self.rng)];
            }
            out[k] = self.paths_estimate(map, &paths);
        }
        out
    }

    /// The mean of smoothed paths' states on their most common floor.
    fn paths_estimate(&self, map: &LightMap, paths: &[Particle]) -> Option<Estimate> {
        let mut by_floor = vec![0usize; map.floor_count()];
        for p in paths {
            by_floor[p.floor] += 1;
        }
        let floor = by_floor.iter().enumerate().max_by_key(|f| *f.1)?.0;
        let (_, z_m) = map.floor_box(floor);
        let on_floor = paths.iter().filter(move |p| p.floor == floor).map(|p| (p.x, p.y, 1.0));
        weighted_estimate(on_floor, map.floor_name(floor), z_m)
    }

    /// Particles drawn from the posterior of the first observation, with random velocities.
    fn start(&mut self, map: &LightMap, heard: &[(BeaconId, f64)]) -> Option<()> {
        let posterior = map.posterior(heard)?;
        let mut cumulative = Vec::new();
        let mut total = 0.0;
        for p in posterior.floors.iter().flat_map(|f| &f.probability) {
            total += f64::from(*p);
            cumulative.push(total);
        }
        let n = self.config.particles;
        let s = self.config.speed_mps / std::f64::consts::SQRT_2;
        self.particles = (0..n)
            .map(|_| {
                let (u, jx, jy) = (self.rng.uniform() * total, self.rng.uniform(), self.rng.uniform());
                let (floor, x, y) = map.draw(&posterior.floors, &cumulative, u, jx, jy);
                Particle { x, y, vx: s * self.rng.gaussian(), vy: s * self.rng.gaussian(), floor }
            })
            .collect();
        self.log_weights = vec![0.0; n];
        Some(())
    }

    fn predict(&mut self, map: &LightMap, dt: f64) {
        let r = (-dt / VELOCITY_MEMORY_S).exp();
        let kick = (1.0 - r * r).sqrt() * self.config.speed_mps / std::f64::consts::SQRT_2;
        let diffusion = DIFFUSION_M_PER_SQRT_S * dt.sqrt();
        let floors = map.floor_count();
        let change = 1.0 - (-FLOOR_CHANGE_PER_S * dt).exp();
        for p in &mut self.particles {
            p.vx = r * p.vx + kick * self.rng.gaussian();
            p.vy = r * p.vy + kick * self.rng.gaussian();
            p.x += p.vx * dt + diffusion * self.rng.gaussian();
            p.y += p.vy * dt + diffusion * self.rng.gaussian();
            if floors > 1 && self.rng.uniform() < change {
                let other = (self.rng.uniform() * (floors - 1) as f64) as usize % (floors - 1);
                p.floor = if other >= p.floor { other + 1 } else { other };
            }
            let ((x0, y0, x1, y1), _) = map.floor_box(p.floor);
            (p.x, p.vx) = reflect(p.x, p.vx, x0, x1);
            (p.y, p.vy) = reflect(p.y, p.vy, y0, y1);
        }
    }

    /// The weighted mean on the most probable floor.
    fn estimate(&self, map: &LightMap) -> Option<Estimate> {
        let top = self.log_weights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !top.is_finite() {
            return None;
        }
        let weights: Vec<f64> = self.log_weights.iter().map(|w| (w - top).exp()).collect();
        let mut by_floor = vec![0.0; map.floor_count()];
        for (p, w) in self.particles.iter().zip(&weights) {
            by_floor[p.floor] += w;
        }
        let floor = by_floor.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?.0;
        let (_, z_m) = map.floor_box(floor);
        let on_floor =
            self.particles.iter().zip(&weights).filter(move |(p, _)| p.floor == floor).map(|(p, &w)| (p.x, p.y, w));
        weighted_estimate(on_floor, map.floor_name(floor), z_m)
    }

    /// Systematic resampling when the effective sample size is below half the particles.
    fn resample_if_needed(&mut self) {
        let top = self.log_weights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let weights: Vec<f64> = self.log_weights.iter().map(|w| (w - top).exp()).collect();
        let total: f64 = weights.iter().sum();
        let squares: f64 = weights.iter().map(|w| w * w).sum();
        let n = self.particles.len();
        if !(total > 0.0 && total.is_finite()) {
            self.log_weights.fill(0.0);
            return;
        }
        if total * total / squares >= n as f64 / 2.0 {
            // Keep the weights near 0 so they never overflow.
            for w in &mut self.log_weights {
                *w -= top;
            }
            return;
        }
        let step = total / n as f64;
        let mut u = self.rng.uniform() * step;
        let mut cumulative = 0.0;
        let mut chosen = Vec::with_capacity(n);
        for (particle, w) in self.particles.iter().zip(&weights) {
            cumulative += w;
            while u < cumulative && chosen.len() < n {
                chosen.push(*particle);
                u += step;
            }
        }
        while chosen.len() < n {
            chosen.push(self.particles[n - 1]);
        }
        self.particles = chosen;
        self.log_weights.fill(0.0);
    }
}

/// The motion model over one step, its constants worked out once.
struct Motion {
    dt: f64,
    r: f64,
    inverse_kick: f64,
    inverse_diffusion: f64,
    same_floor: f64,
    other_floor: f64,
}

impl Motion {
    /// The log density, up to a constant, of moving `from` to `to` (the reflection at a wall left out).
    fn log_density(&self, from: &Particle, to: &Particle) -> f64 {
        let floor = if from.floor == to.floor { self.same_floor } else { self.other_floor };
        let kick = (to.vx - self.r * from.vx).powi(2) + (to.vy - self.r * from.vy).powi(2);
        let spread = (to.x - from.x - to.vx * self.dt).powi(2) + (to.y - from.y - to.vy * self.dt).powi(2);
        floor - 0.5 * (kick * self.inverse_kick.powi(2) + spread * self.inverse_diffusion.powi(2))
    }
}

/// A coordinate and its velocity reflected back into `[lo, hi]`.
fn reflect(x: f64, v: f64, lo: f64, hi: f64) -> (f64, f64) {
    if hi <= lo || hi.is_nan() || lo.is_nan() {
        return (lo, 0.0);
    }
    if x < lo {
        ((2.0 * lo - x).min(hi), -v)
    } else if x > hi {
        ((2.0 * hi - x).max(lo), -v)
    } else {
        (x, v)
    }
}

/// The track of a recording of `duration_s` whose decoder found `detections`, by the filter and then
/// smoothed (see the module's docs; not above [`MAX_SMOOTHED_STATES`]): a step every `config.step_s`, each weighed by the frames of that step
/// alone (`config.window_s` is not used), a beacon counting with at least `config.min_frames` good frames
/// there.
pub fn track(
    map: &LightMap,
    detections: &[Detection],
    duration_s: f64,
    config: &TrackConfig,
    filter: &FilterConfig,
) -> Vec<Step> {
    let mut sorted = detections.to_vec();
    sorted.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mut particles = ParticleFilter::new(*filter);
    if smooths(filter.particles, duration_s, config.step_s) {
        particles.history = Some(Vec::new());
    }
    let mut steps: Vec<Step> = step_times(duration_s, config.step_s)
        .map(|t_s| {
            let heard = window_query(&sorted, t_s, config.step_s, config.min_frames);
            let estimate = particles.step(map, config.step_s, &heard);
            Step { t_s, heard, estimate }
        })
        .collect();
    for (step, smoothed) in steps.iter_mut().zip(particles.smoothed(map)) {
        step.estimate = smoothed;
    }
    steps
}
