//! Table I, steps 3 to 5, on the one-dimensional curve of a lit region: blur, contrast normalization, the
//! local maxima and minima, their envelopes `L_max` and `L_min`, the threshold
//! `L_thr = alpha L_max + (1 - alpha) L_min` and the binary curve.
//!
//! The paper blurs the image and then takes each row's mean; both are linear and the blur is separable, so
//! blurring the curve along the stripe axis is the same result at a thousandth of the cost (the blur across
//! the stripes is averaged away by the mean). The blurred and normalized *images* are drawn only when asked
//! ([`super::images`]).

/// How far (in normalized units, 0 to 1) the curve must climb back from a minimum before a maximum counts,
/// and fall back from a maximum before a minimum counts: smaller swings are noise, not stripes.
pub const EXTREMUM_DELTA: f32 = 0.08;

/// The share of the curve's samples clipped at each end by the contrast normalization.
const NORMALIZE_TAIL: f64 = 0.005;

/// The steps of Table I from the curve to its binary form, every result kept for the window to draw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CurveTrace {
    /// The first row (or column) of the image that `raw[0]` stands for.
    pub start: usize,
    /// The mean gray level (0 to 255) of each row across the lit part of the region.
    pub raw: Vec<f32>,
    /// `raw` after a Gaussian blur of `sigma` rows.
    pub blurred: Vec<f32>,
    pub sigma: f32,
    /// `blurred` stretched so that its 0.5th and 99.5th percentiles are 0 and 1 (the histogram
    /// normalization of the paper's step 3b).
    pub normalized: Vec<f32>,
    /// Indices of the local maxima and minima of `normalized`, alternating.
    pub maxima: Vec<usize>,
    pub minima: Vec<usize>,
    /// The envelopes through the maxima and the minima, linear between them and flat past the ends.
    pub l_max: Vec<f32>,
    pub l_min: Vec<f32>,
    /// `alpha l_max + (1 - alpha) l_min`.
    pub l_thr: Vec<f32>,
    pub alpha: f32,
    /// 1 where `normalized > l_thr`.
    pub binary: Vec<u8>,
}

impl CurveTrace {
    /// Runs steps 3a to 5 on `raw`, the mean of each row (or column) across the region. With `level_window`
    /// the extrema are looked for on the curve divided by its moving mean over that many samples, so that
    /// the small stripes of a lamp's dim rim count as well as the bright ones at its centre (the production
    /// decoder's); the envelopes still pass through the normalized curve at them.
    pub fn new(raw: Vec<f32>, start: usize, sigma: f32, alpha: f32, level_window: Option<usize>) -> Self {
        let blurred = gaussian_blur(&raw, sigma);
        let normalized = normalize(&blurred);
        let (maxima, minima) = match level_window {
            Some(window) => extrema(&normalize(&levelled(&blurred, window)), EXTREMUM_DELTA),
            None => extrema(&normalized, EXTREMUM_DELTA),
        };
        let l_max = envelope(&normalized, &maxima);
        let l_min = envelope(&normalized, &minima);
        let mut trace = Self {
            start,
            raw,
            blurred,
            sigma,
            normalized,
            maxima,
            minima,
            l_max,
            l_min,
            l_thr: Vec::new(),
            alpha,
            binary: Vec::new(),
        };
        trace.set_alpha(alpha);
        trace
    }

    /// Step 5 again with another `alpha` (the window's slider): the threshold and the binary curve.
    pub fn set_alpha(&mut self, alpha: f32) {
        self.alpha = alpha;
        self.l_thr = self.l_max.iter().zip(&self.l_min).map(|(&hi, &lo)| alpha * hi + (1.0 - alpha) * lo).collect();
        self.binary = self.normalized.iter().zip(&self.l_thr).map(|(&v, &t)| u8::from(v > t)).collect();
    }

    pub fn len(&self) -> usize {
        self.raw.len()
    }

    pub fn is_empty(&self) -> bool {
        self.raw.is_empty()
    }

    /// The stripes' swing at `i`: the distance between the envelopes.
    pub fn swing(&self, i: usize) -> f32 {
        self.l_max[i] - self.l_min[i]
    }
}

/// A Gaussian blur of standard deviation `sigma` samples, the curve mirrored at its ends. `sigma <= 0`
/// copies.
pub fn gaussian_blur(x: &[f32], sigma: f32) -> Vec<f32> {
    if sigma <= 0.0 || x.len() < 2 {
        return x.to_vec();
    }
    let radius = (3.0 * sigma).ceil() as usize;
    let kernel: Vec<f32> = (0..=radius).map(|k| (-((k * k) as f32) / (2.0 * sigma * sigma)).exp()).collect();
    let norm = kernel[0] + 2.0 * kernel[1..].iter().sum::<f32>();
    let n = x.len() as isize;
    let at = |i: isize| -> f32 {
        if (0..n).contains(&i) {
            return x[i as usize];
        }
        // Mirror without repeating the edge sample, folding as often as a short curve needs.
        let period = 2 * (n - 1);
        let mut j = i.rem_euclid(period.max(1));
        if j >= n {
            j = period - j;
        }
        x[j as usize]
    };
    (0..n)
        .map(|i| {
            let mut acc = kernel[0] * x[i as usize];
            for (k, &w) in kernel.iter().enumerate().skip(1) {
                let k = k as isize;
                acc += w * (at(i - k) + at(i + k));
            }
            acc / norm
        })
        .collect()
}

/// The curve above its floor (its 0.5th percentile) over its moving mean above that floor: the lamp's own
/// falloff divided out, the stripes left.
pub fn levelled(x: &[f32], window: usize) -> Vec<f32> {
    let (floor, _) = percentiles(x, NORMALIZE_TAIL);
    let n = x.len();
    let half = (window / 2).max(1);
    let mut prefix = vec![0.0f64; n + 1];
    for (i, &v) in x.iter().enumerate() {
        prefix[i + 1] = prefix[i] + f64::from(v - floor);
    }
    let peak = x.iter().copied().fold(floor, f32::max) - floor;
    x.iter()
        .enumerate()
        .map(|(i, &v)| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            let trend = ((prefix[b] - prefix[a]) / (b - a) as f64) as f32;
            (v - floor) / trend.max(0.02 * peak).max(f32::EPSILON)
        })
        .collect()
}

/// Histogram normalization of a curve: its 0.5th and 99.5th percentiles mapped to 0 and 1, clamped.
/// A flat curve maps to zeros.
pub fn normalize(x: &[f32]) -> Vec<f32> {
    let (lo, hi) = percentiles(x, NORMALIZE_TAIL);
    let span = hi - lo;
    if span.is_nan() || span <= f32::EPSILON {
        return vec![0.0; x.len()];
    }
    x.iter().map(|&v| ((v - lo) / span).clamp(0.0, 1.0)).collect()
}

/// The `tail` and `1 - tail` quantiles of `x`.
pub(super) fn percentiles(x: &[f32], tail: f64) -> (f32, f32) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let mut sorted: Vec<f32> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if sorted.is_empty() {
        return (0.0, 0.0);
    }
    // Two selections, not a sort: the same two values in linear time.
    let k = ((sorted.len() - 1) as f64 * tail).round() as usize;
    let top = sorted.len() - 1 - k;
    let high = *sorted.select_nth_unstable_by(top, f32::total_cmp).1;
    let low = *sorted[..=top].select_nth_unstable_by(k.min(top), f32::total_cmp).1;
    (low, high)
}

/// Local maxima and minima that stand at least `delta` above (below) the extremum of the other kind
/// before them: the alternating peak detection that keeps noise ripples out.
pub fn extrema(x: &[f32], delta: f32) -> (Vec<usize>, Vec<usize>) {
    let mut maxima = Vec::new();
    let mut minima = Vec::new();
    let Some(&first) = x.first() else {
        return (maxima, minima);
    };
    let (mut hi, mut hi_at, mut lo, mut lo_at) = (first, 0, first, 0);
    // None until the curve has moved by delta one way or the other.
    let mut seeking_max: Option<bool> = None;
    for (i, &v) in x.iter().enumerate() {
        if v > hi {
            hi = v;
            hi_at = i;
        }
        if v < lo {
            lo = v;
            lo_at = i;
        }
        match seeking_max {
            None => {
                if hi - v >= delta {
                    seeking_max = Some(false);
                    maxima.push(hi_at);
                    (lo, lo_at) = (v, i);
                } else if v - lo >= delta {
                    seeking_max = Some(true);
                    minima.push(lo_at);
                    (hi, hi_at) = (v, i);
                }
            }
            Some(true) => {
                if hi - v >= delta {
                    maxima.push(hi_at);
                    seeking_max = Some(false);
                    (lo, lo_at) = (v, i);
                }
            }
            Some(false) => {
                if v - lo >= delta {
                    minima.push(lo_at);
                    seeking_max = Some(true);
                    (hi, hi_at) = (v, i);
                }
            }
        }
    }
    (maxima, minima)
}

/// The envelope through `x` at `points`: linear between them, flat before the first and after the last.
/// With no points it is the curve's mean.
pub fn envelope(x: &[f32], points: &[usize]) -> Vec<f32> {
    let mut out = vec![0.0; x.len()];
    match points {
        [] => {
            let mean = x.iter().sum::<f32>() / x.len().max(1) as f32;
            out.fill(mean);
        }
        [only] => out.fill(x[*only]),
        _ => {
            let first = points[0];
            out[..=first].fill(x[first]);
            for pair in points.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                let (va, vb) = (x[a], x[b]);
                for (i, slot) in out.iter_mut().enumerate().take(b + 1).skip(a) {
                    *slot = va + (vb - va) * (i - a) as f32 / (b - a) as f32;
                }
            }
            let last = points[points.len() - 1];
            out[last..].fill(x[last]);
        }
    }
    out
}

/// Linear interpolation of `x` at a fractional index, clamped to the ends.
pub(super) fn interpolate(x: &[f32], at: f64) -> f32 {
    let last = x.len() - 1;
    if at <= 0.0 {
        return x[0];
    }
    // `at` is positive here: truncation is the floor, without a call to libm's `floor`; by way of `i32`,
    // which SSE2 converts in one instruction each way (a curve is far shorter than 2^31 samples).
    let whole = (at.min(f64::from(i32::MAX))) as i32;
    let i = whole as usize;
    if i >= last {
        return x[last];
    }
    let f = (at - f64::from(whole)) as f32;
    x[i] + f * (x[i + 1] - x[i])
}

/// The detail of a curve: each sample less the mean of the samples within `half` of it (fewer at the ends),
/// by one prefix sum. What is left once the lamp's slow profile is taken away.
pub(super) fn detail(x: &[f32], half: usize) -> Vec<f64> {
    let n = x.len();
    let mut prefix = vec![0.0f64; n + 1];
    for (i, &v) in x.iter().enumerate() {
        prefix[i + 1] = prefix[i] + f64::from(v);
    }
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            f64::from(x[i]) - (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}
