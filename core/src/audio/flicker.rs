//! A canceller of mains flicker, run on the soft chips.
//!
//! Other lamps flicker at twice the mains frequency with harmonics: 100, 200, .. Hz (50 Hz mains) or 120,
//! 240, .. Hz (60 Hz mains). The canceller models the chip values as that Fourier series plus the beacon,
//! `y_k = c + sum_h (alpha_h cos(h w t_k) + beta_h sin(h w t_k)) + data_k`, for both mains families, and fits
//! the coefficients by least mean squares, `alpha_h += mu e_k cos(h w t_k)` with `e_k` the residual. The
//! beacon's data is zero-mean and uncorrelated with the references, so it only adds noise to the fit; with
//! `mu` = 0.0015 the fit averages over about 1300 chips (a third of a second at 4000 chips/s) and follows a
//! mains frequency that wanders by a few hundredths of a percent. A term is subtracted only where it stands
//! clear of its own estimation noise (variance about `mu var(e) / 4` a coefficient), so a capture without
//! flicker is left as it was. The fitted flicker (not its mean, which the decoders' own baselines take) is
//! subtracted from each chip before any decision.
//!
//! A beacon whose data repeats has spectral lines of its own, which a term sitting on one would fit and take
//! away: the decoder of such beacons aids the fit with its decisions ([`FlickerCanceller::process_aided`]),
//! so the residual holds no data.
//!
//! Phases come from a phasor per harmonic, advanced by each chip's own duration, so a chip clock that runs
//! fast or slow still sees the flicker at its true frequency.

/// Harmonics fitted for each mains family.
const HARMONICS: usize = 6;
/// The two families: 100 Hz and 120 Hz fundamentals.
const FAMILIES_HZ: [f64; 2] = [100.0, 120.0];
const TERMS: usize = HARMONICS * FAMILIES_HZ.len();
const MU: f64 = 0.0015;
/// A term is subtracted only when its fitted power stands this many times above its estimation noise.
const SIGNIFICANCE: f64 = 16.0;

/// Chips between two updates of the fit while no term stands out: watching for flicker costs little.
const IDLE_STRIDE: u64 = 16;
/// Chips at the start fitted one by one whatever the flicker, so strong flicker is found within the first
/// frames.
const WARM_UP_CHIPS: u64 = 2000;
/// The fit is kept as it stood at the start of every this many chips, for [`FlickerCanceller::fitted_at`]:
/// a decoder's stage below reads a chip or two behind the first, by how much depending on how the samples
/// came in, so it takes out the fit as it stood at a chip before its own, never the fit of the moment.
const SNAPSHOT_CHIPS: u64 = 64;
/// Snapshots kept: they reach 1024 chips back. A stage below lags the first by at most the piece of
/// 1024 samples the stages are handed at a time, and a chip is at least two samples (the chip rate is at most
/// half the sample rate), so 512 chips.
const SNAPSHOTS: usize = 16;

/// The fit at the start of a chip: what [`FlickerCanceller::fitted_at`] evaluates.
#[derive(Debug, Clone, Copy, Default)]
struct Snapshot {
    /// The chip's start, samples from the start of the stream.
    from_samples: f64,
    alpha: [f64; TERMS],
    beta: [f64; TERMS],
    /// A term's power must pass this to be taken out (the significance test's threshold then).
    noise: f64,
    active: bool,
}

/// The flicker canceller's state.
#[derive(Debug, Clone)]
pub(crate) struct FlickerCanceller {
    sample_rate_hz: f64,
    alpha: [f64; TERMS],
    beta: [f64; TERMS],
    mean: f64,
    /// Running mean of the squared residual of the unaided fit.
    error_power: f64,
    /// Samples since the start: the time base of the references.
    elapsed_samples: f64,
    /// Whether any term stood out at the last update.
    active: bool,
    chips: u64,
    updates: u64,
    snapshots: [Snapshot; SNAPSHOTS],
    /// Snapshots ever taken, and whether any kept has a term that stands out.
    taken: usize,
    any_active: bool,
}

impl FlickerCanceller {
    pub fn new(sample_rate_hz: f64) -> Self {
        Self {
            sample_rate_hz,
            alpha: [0.0; TERMS],
            beta: [0.0; TERMS],
            mean: 0.0,
            error_power: 0.0,
            elapsed_samples: 0.0,
            active: false,
            chips: 0,
            updates: 0,
            snapshots: [Snapshot::default(); SNAPSHOTS],
            taken: 0,
            any_active: false,
        }
    }

    /// Takes one chip of `value` lasting `period_samples` and removes the fitted flicker from it, decision-aided:
    /// `decide` gets the cleaned value and returns what it makes of it and the beacon's part of the chip (its
    /// data, less the mean), which the fit then leaves out, so data that repeats (and has spectral lines) is
    /// not fitted as flicker.
    #[inline]
    pub fn process_aided<R>(&mut self, value: f64, period_samples: f64, decide: impl FnOnce(f64) -> (R, f64)) -> R {
        if self.chips % SNAPSHOT_CHIPS == 0 {
            self.snapshot();
        }
        let mid_samples = self.elapsed_samples + 0.5 * period_samples;
        self.elapsed_samples += period_samples;
        self.chips += 1;
        let idle = !self.active && self.chips > WARM_UP_CHIPS;
        if idle && self.chips % IDLE_STRIDE != 0 {
            return decide(value).0;
        }
        self.update(value, mid_samples, idle, decide)
    }

    /// Takes the chip centred at `mid_samples` into the fit, and removes the fit from it.
    #[inline(never)]
    fn update<R>(&mut self, value: f64, mid_samples: f64, idle: bool, decide: impl FnOnce(f64) -> (R, f64)) -> R {
        let t_s = mid_samples / self.sample_rate_hz;
        let references = references(t_s);
        // A larger step at first, so the fit converges within the first frames, then the steady one. Idle,
        // every update stands for IDLE_STRIDE chips.
        let stride = if idle { IDLE_STRIDE as f64 } else { 1.0 };
        let mu = Self::step_size(self.updates, stride);
        let noise = SIGNIFICANCE * mu * self.error_power / 4.0;
        let (mut fitted, mut significant, mut any) = (0.0, 0.0, false);
        for (i, &(c, s)) in references.iter().enumerate() {
            let term = self.alpha[i] * c + self.beta[i] * s;
            fitted += term;
            if self.alpha[i] * self.alpha[i] + self.beta[i] * self.beta[i] > noise {
                significant += term;
                any = true;
            }
        }
        let (decision, data) = decide(value - significant);
        // The fit leaves the data out; the significance test weighs a term against the noise of a fit that
        // does not (the data's own power), so a capture without flicker stays idle, aided or not.
        let unaided = value - self.mean - fitted;
        let e = unaided - data;
        for (i, &(c, s)) in references.iter().enumerate() {
            self.alpha[i] += mu * e * c;
            self.beta[i] += mu * e * s;
        }
        self.mean += mu * e;
        self.error_power += mu.min(0.05) * (unaided * unaided - self.error_power);
        self.updates += 1;
        self.active = any;
        decision
    }
}

impl FlickerCanceller {
    /// Keeps the fit as it stands, at the start of the next chip.
    #[inline(never)]
    fn snapshot(&mut self) {
        let mu = Self::step_size(self.updates, 1.0);
        self.snapshots[self.taken % SNAPSHOTS] = Snapshot {
            from_samples: self.elapsed_samples,
            alpha: self.alpha,
            beta: self.beta,
            noise: SIGNIFICANCE * mu * self.error_power / 4.0,
            active: self.active,
        };
        self.taken += 1;
        self.any_active = self.snapshots.iter().any(|s| s.active);
    }

    /// The flicker this canceller takes out (its terms that stand out) at `t_samples` samples from the
    /// start of the stream it fits, which must be where its own chips began and which its chips must have
    /// passed; zero while none stands out. The fit is the one that stood at the start of the last chip a
    /// snapshot was kept at before `t_samples` (the oldest kept, if `t_samples` is older), so the value does
    /// not depend on how far past `t_samples` the fit has run.
    pub fn fitted_at(&self, t_samples: f64) -> f64 {
        if !self.any_active {
            return 0.0;
        }
        let kept = self.taken.min(SNAPSHOTS);
        let Some(snapshot) = (1..=kept)
            .map(|back| &self.snapshots[(self.taken - back) % SNAPSHOTS])
            .find(|s| s.from_samples <= t_samples)
            .or_else(|| kept.checked_sub(1).map(|oldest| &self.snapshots[(self.taken - 1 - oldest) % SNAPSHOTS]))
        else {
            return 0.0;
        };
        if !snapshot.active {
            return 0.0;
        }
        let references = references(t_samples.max(0.0) / self.sample_rate_hz);
        let mut significant = 0.0;
        for (i, &(c, s)) in references.iter().enumerate() {
            let (a, b) = (snapshot.alpha[i], snapshot.beta[i]);
            if a * a + b * b > snapshot.noise {
                significant += a * c + b * s;
            }
        }
        significant
    }

    /// The LMS step after `updates` updates, each standing for `stride` chips: larger at first, so the fit
    /// converges within the first frames, then the steady one.
    fn step_size(updates: u64, stride: f64) -> f64 {
        ((0.02 * 200.0 / (200.0 + updates as f64 * stride)).max(MU) * stride).min(0.05)
    }
}

/// `(cos, sin)` of every term's phase at `t_s`: one `sin_cos` a family, the harmonics by complex powers.
fn references(t_s: f64) -> [(f64, f64); TERMS] {
    let mut out = [(0.0, 0.0); TERMS];
    for (f, family_hz) in FAMILIES_HZ.iter().enumerate() {
        // The phase modulo one period keeps its precision however long the capture.
        let turns = family_hz * t_s; // never negative: truncation is the floor, without a call to libm
        let cycles = turns - (turns as i64) as f64;
        let (s1, c1) = sin_cos_turns(cycles);
        let (mut c, mut s) = (c1, s1);
        for h in 0..HARMONICS {
            out[f * HARMONICS + h] = (c, s);
            (c, s) = (c * c1 - s * s1, c * s1 + s * c1);
        }
    }
    out
}

/// The Taylor coefficients of `sin r / r` in powers of `r^2`, to the eleventh power of `r`, ...
const SIN_TAYLOR: [f64; 6] = [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0, -1.0 / 39_916_800.0];
/// ... and of `cos r`, to the tenth.
const COS_TAYLOR: [f64; 6] = [1.0, -1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0, -1.0 / 3_628_800.0];

/// `(sin, cos)` of `turns` whole turns (`2 pi turns` radians), to 2e-9: the angle is reduced to the nearest
/// quarter turn and the Taylor series taken over what is left, at most an eighth of a turn.
fn sin_cos_turns(turns: f64) -> (f64, f64) {
    // The nearest quarter turn, by truncation (one instruction, where `round` calls libm on plain x86-64).
    let shifted = turns * 4.0 + 0.5;
    let truncated = (shifted as i64) as f64;
    let quarters = if truncated > shifted { truncated - 1.0 } else { truncated };
    let r = (turns - 0.25 * quarters) * std::f64::consts::TAU;
    let r2 = r * r;
    // Horner's rule on the Taylor coefficients: products only (a division by a constant stays a division,
    // tens of cycles, unless the constant is a power of two).
    let horner = |coefficients: &[f64; 6]| coefficients.iter().rev().fold(0.0, |acc, &k| acc * r2 + k);
    let s = r * horner(&SIN_TAYLOR);
    let c = horner(&COS_TAYLOR);
    match (quarters as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn sin_cos_turns_matches_the_library() {
        for i in -2000..2000 {
            let turns = f64::from(i) * 0.001_37;
            let (s, c) = super::sin_cos_turns(turns);
            let (s0, c0) = (turns * std::f64::consts::TAU).sin_cos();
            assert!((s - s0).abs() < 2e-9 && (c - c0).abs() < 2e-9, "{turns}: {s} {c} vs {s0} {c0}");
        }
    }

    use super::*;
    use crate::sim::Rng;

    #[test]
    fn removes_flicker_and_keeps_random_data() {
        // Chips at 4000 a second, 12 samples each; flicker of 100 Hz and its 5th harmonic 10 times the
        // data's swing; the data random +-0.5.
        let mut c = FlickerCanceller::new(48_000.0);
        let mut rng = Rng::new(3);
        let mut worst: f64 = 0.0;
        for k in 0..40_000 {
            let t = (f64::from(k) + 0.5) / 4000.0;
            let w = 2.0 * std::f64::consts::PI * 100.0 * t;
            let flicker = 7.0 * (w + 0.3).cos() + 0.2 * (5.0 * w).sin() + 1.0;
            let data = if rng.uniform() < 0.5 { 0.5 } else { -0.5 };
            let out = c.process_aided(data + flicker, 12.0, |cleaned| (cleaned, 0.0));
            if k > 20_000 {
                // What is left is the data and the flicker's mean.
                worst = worst.max((out - data - 1.0).abs());
            }
        }
        assert!(worst < 0.2, "residual flicker {worst}");
    }
}
