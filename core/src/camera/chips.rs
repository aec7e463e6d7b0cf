//! Table I, step 6: the stripe width, the start point, the chips, and what they spell.
//!
//! The paper reads the binary curve in intervals of a whole number of rows `L_u` from the start point `n`
//! that maximizes `sum_i |S_o(i) - L_u / 2|` (its equation 2, shared with the photodiode decoder), each
//! interval's majority a chip ([`paper_chips`]). The production decoder keeps the width fractional (a chip is
//! 12.5 rows at 4000 chips/s and 20 us a row), refines it within the beacon's clock tolerance, and reads each
//! chip at its centre ([`read_chips`]): an exposure no longer than a chip leaves the centre of each chip its
//! own level, whatever its neighbours, so the smear of the stripes costs nothing there.

use crate::frame::{
    MANCHESTER_FRAME_BITS, MANCHESTER_FRAME_CHIPS, Pattern, SYNC_CHIPS, check_frame_word, manchester_frame_chips,
};

use super::curve::{CurveTrace, interpolate};

/// How far the production decoder searches around the expected stripe width: a beacon's clock is within
/// 2 % of nominal (FRAME.md), and a camera profile's row time within about 1 %.
pub const WIDTH_SEARCH: f64 = 0.035;
/// The search step of the width, relative.
const WIDTH_STEP: f64 = 0.0025;
/// Start points tried a chip.
const PHASES: usize = 24;

/// Step 6 of one region: the chip grid and the chips read on it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StripeTrace {
    /// Rows a chip (the stripe width).
    pub width_rows: f64,
    /// Where chip 0 starts, in rows from the curve's start.
    pub start_row: f64,
    /// The chips read, 1 for a bright stripe.
    pub chips: Vec<u8>,
    /// Each chip's margin: how far its level is from the threshold, in units of the local swing (0 at the
    /// threshold, about 0.5 for a clean chip at `alpha` 0.5).
    pub margins: Vec<f32>,
    /// The width came from the stripes themselves (no row time, or no chip rate, was known).
    pub width_estimated: bool,
}

impl StripeTrace {
    /// The rows of the curve where chip `k` lies.
    pub fn chip_span(&self, k: usize) -> (f64, f64) {
        let a = self.start_row + k as f64 * self.width_rows;
        (a, a + self.width_rows)
    }

    /// The mean margin of chips `a..b`, 0 to 1.
    pub fn confidence(&self, a: usize, b: usize) -> f64 {
        let m = &self.margins[a.min(self.margins.len())..b.min(self.margins.len())];
        if m.is_empty() {
            return 0.0;
        }
        (m.iter().map(|&v| f64::from(v)).sum::<f64>() / m.len() as f64 * 2.0).clamp(0.0, 1.0)
    }
}

/// The paper's step 6: interval `L_u = unit` rows, the start point of equation 2, each interval's majority.
/// Returns the start point and the chips.
pub fn paper_chips(binary: &[u8], unit: usize) -> (usize, Vec<u8>) {
    let unit = unit.max(1);
    let mut ones = Vec::with_capacity(binary.len() + 1);
    ones.push(0u32);
    for &b in binary {
        ones.push(ones[ones.len() - 1] + u32::from(b));
    }
    let half = unit as f64 / 2.0;
    let score = |n: usize| -> f64 {
        (n..)
            .step_by(unit)
            .take_while(|&a| a + unit <= binary.len())
            .map(|a| (f64::from(ones[a + unit] - ones[a]) - half).abs())
            .sum()
    };
    let best = (0..unit.min(binary.len().max(1))).max_by(|&a, &b| score(a).total_cmp(&score(b))).unwrap_or(0);
    let chips = (best..)
        .step_by(unit)
        .take_while(|&a| a + unit <= binary.len())
        .map(|a| u8::from(f64::from(ones[a + unit] - ones[a]) > half))
        .collect();
    (best, chips)
}

/// The production decoder's step 6 over `span` (a range of the curve's samples where the stripes are clear):
/// the width within [`WIDTH_SEARCH`] of `width` (or within `search` when it is only an estimate) and the
/// start point that together give the chips the largest mean margin, each chip read at its centre against
/// `L_thr`.
pub fn read_chips(curve: &CurveTrace, span: (usize, usize), width: f64, search: f64) -> StripeTrace {
    let (a, b) = span;
    if b <= a + 1 || width.is_nan() || width <= 0.5 {
        return StripeTrace { width_rows: width, ..StripeTrace::default() };
    }
    // Each sample's signed margin, once: how far above the threshold in units of the local swing.
    let mut signed: Vec<f32> = (0..curve.len())
        .map(|i| (curve.normalized[i] - curve.l_thr[i]) / (curve.l_max[i] - curve.l_min[i]).max(1e-3))
        .collect();
    // The last margin once more, so that a chip centred in the last sample interpolates without a test.
    signed.push(signed[signed.len() - 1]);
    // Each sample with the step to the next, side by side: what an interpolation reads, in one load.
    let knots: Vec<[f32; 2]> = signed.windows(2).map(|w| [w[0], w[1] - w[0]]).collect();
    let steps = (search / WIDTH_STEP).ceil() as i32;
    let mut best = (f64::NEG_INFINITY, width, a as f64);
    for s in -steps..=steps {
        let p = width * (1.0 + f64::from(s) * WIDTH_STEP);
        let starts: [f64; PHASES] = std::array::from_fn(|k| a as f64 + p * k as f64 / PHASES as f64);
        for (score, start) in mean_margins(&knots, &starts, p, b).into_iter().zip(starts) {
            if score > best.0 {
                best = (score, p, start);
            }
        }
    }
    let (_, p, start) = best;
    // Chip 0 is the first whole chip in the span.
    let mut chips = Vec::new();
    let mut margins = Vec::new();
    let mut k = 0usize;
    while start + (k as f64 + 1.0) * p <= b as f64 {
        let m = interpolate(&signed, start + (k as f64 + 0.5) * p);
        chips.push(u8::from(m > 0.0));
        margins.push(m.abs());
        k += 1;
    }
    StripeTrace { width_rows: p, start_row: start, chips, margins, width_estimated: false }
}

/// The mean margin of the chips of width `p` from each of `starts` (rising) up to `end`. The phases step
/// together, chip by chip, so that their sums do not wait on one another; each phase's arithmetic is the
/// same as reading it alone. A later start runs out of whole chips no later than an earlier one, so the
/// phases still in play are always the first `live`.
fn mean_margins(knots: &[[f32; 2]], starts: &[f64; PHASES], p: f64, end: usize) -> [f64; PHASES] {
    let mut centres: [f64; PHASES] = std::array::from_fn(|k| starts[k] + 0.5 * p);
    let mut sums = [0.0f64; PHASES];
    let mut counts = [0usize; PHASES];
    let mut live = PHASES;
    loop {
        while live > 0 && centres[live - 1] + 0.5 * p > end as f64 {
            live -= 1;
        }
        if live == 0 {
            break;
        }
        for k in 0..live {
            // Inside the span: 0 < centre < len, and the last sample's step is 0 (`signed` ends with the
            // last margin twice), so this is `interpolate` without its tests.
            // By way of `i32`: SSE2 converts it in one instruction each way, not `usize`.
            let at = centres[k];
            let whole = at as i32;
            let f = (at - f64::from(whole)) as f32;
            let i = whole as usize;
            let [value, step] = knots[i];
            let value = value + f * step;
            sums[k] += f64::from(value.abs());
            counts[k] += 1;
            centres[k] += p;
        }
    }
    std::array::from_fn(|k| if counts[k] == 0 { f64::NEG_INFINITY } else { sums[k] / counts[k] as f64 })
}

/// The stripe width estimated from the binary curve's runs, for a code whose runs are 1 to `max_run` chips
/// (Manchester: 3, the sync): the largest width that explains most runs as whole numbers of chips.
pub fn estimate_width(binary: &[u8], max_run: usize) -> Option<f64> {
    let mut runs = Vec::new();
    let mut len = 0usize;
    for (i, &b) in binary.iter().enumerate() {
        len += 1;
        if i + 1 == binary.len() || binary[i + 1] != b {
            runs.push(len);
            len = 0;
        }
    }
    // The first and last runs are cut by the region's edges.
    if runs.len() < 6 {
        return None;
    }
    let runs = &runs[1..runs.len() - 1];
    let mut best: Option<(f64, f64)> = None;
    for &r in runs {
        for k in 1..=max_run {
            let p = r as f64 / k as f64;
            if p < 1.5 {
                continue;
            }
            // A run explains p when it is within a quarter chip of a whole number of chips, at most max_run.
            let fit: f64 = runs
                .iter()
                .map(|&q| {
                    let chips = q as f64 / p;
                    let whole = chips.round();
                    if (1.0..=max_run as f64).contains(&whole) && (chips - whole).abs() < 0.25 { 1.0 } else { 0.0 }
                })
                .sum::<f64>()
                / runs.len() as f64;
            let better = match best {
                None => true,
                Some((f, q)) => fit > f + 0.02 || ((fit - f).abs() <= 0.02 && p > q),
            };
            if better {
                best = Some((fit, p));
            }
        }
    }
    let (fit, p) = best?;
    (fit >= 0.8).then_some(p)
}

/// A Manchester frame in the chips: where its sync starts and its ID. Frames repeat back to back, so 54
/// chips in a row hold one whole frame in some rotation: a frame whose end lies past the chips read is
/// completed from the frame before it. The sync's run of three, the 24 valid Manchester pairs and the CRC
/// must all hold.
pub fn find_manchester(chips: &[u8]) -> Option<(u16, usize)> {
    let n = MANCHESTER_FRAME_CHIPS;
    if chips.len() < n {
        return None;
    }
    let at = |i: usize| if i < chips.len() { chips[i] } else { chips[i - n] };
    'start: for s in 0..chips.len() {
        for (o, &c) in SYNC_CHIPS.iter().enumerate() {
            if at(s + o) != c {
                continue 'start;
            }
        }
        let mut word = 0u32;
        for bit in 0..MANCHESTER_FRAME_BITS {
            let (a, b) = (at(s + 6 + 2 * bit), at(s + 7 + 2 * bit));
            word = (word << 1)
                | match (a, b) {
                    (1, 0) => 0,
                    (0, 1) => 1,
                    _ => continue 'start,
                };
        }
        if let Some(id) = check_frame_word(word) {
            debug_assert_eq!(manchester_frame_chips(id)[..6], SYNC_CHIPS);
            return Some((id, s));
        }
    }
    None
}

/// An `nrz-pattern` beacon of `bits` chips a period: three periods in a row that agree (FRAME.md's
/// repetition check), and a valid pattern. Returns it and where its first period starts.
pub fn find_pattern(chips: &[u8], bits: usize) -> Option<(Pattern, usize)> {
    if bits == 0 || chips.len() < 3 * bits {
        return None;
    }
    (0..=chips.len() - 3 * bits).find_map(|s| {
        let agree = (0..2 * bits).all(|i| chips[s + i] == chips[s + i + bits]);
        if !agree {
            return None;
        }
        Pattern::from_chips(&chips[s..s + bits]).ok().map(|p| (p, s))
    })
}

/// A tone's period in rows from the curve over `span`: a straight line through the rising crossings of the
/// half-way level, each crossing placed between samples. The span must cover at least `min_periods`
/// periods (FRAME.md's observation window), with at least three between crossings.
pub fn tone_period(curve: &CurveTrace, span: (usize, usize), min_periods: usize) -> Option<(f64, usize)> {
    let (a, b) = span;
    let level = |i: usize| curve.normalized[i] - 0.5 * (curve.l_max[i] + curve.l_min[i]);
    let mut crossings = Vec::new();
    for i in a + 1..b {
        let (u, v) = (level(i - 1), level(i));
        if u <= 0.0 && v > 0.0 {
            crossings.push((i - 1) as f64 + f64::from(u / (u - v)));
        }
    }
    if crossings.len() < 4 {
        return None;
    }
    let gaps: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sorted = gaps.clone();
    sorted.sort_unstable_by(f64::total_cmp);
    let typical = sorted[sorted.len() / 2];
    if typical.is_nan() || typical <= 1.0 {
        return None;
    }
    // Number each crossing by whole periods from the first (a missed one leaves a gap of two), then fit.
    let index: Vec<f64> = crossings.iter().map(|&c| ((c - crossings[0]) / typical).round()).collect();
    let n = crossings.len() as f64;
    let (mi, mc) = (index.iter().sum::<f64>() / n, crossings.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (&i, &c) in index.iter().zip(&crossings) {
        sxy += (i - mi) * (c - mc);
        sxx += (i - mi) * (i - mi);
    }
    if sxx <= 0.0 {
        return None;
    }
    // The crossings must keep to the line: a ragged run is not one tone.
    let period = sxy / sxx;
    let rms =
        (index.iter().zip(&crossings).map(|(&i, &c)| (c - mc - period * (i - mi)).powi(2)).sum::<f64>() / n).sqrt();
    let periods = ((b - a) as f64 / period).floor() as usize;
    (period > 1.0 && rms < 0.2 * period && periods >= min_periods).then_some((period, periods))
}

/// The period of the strongest stripes of `x` over `span`, in samples: the shortest lag whose autocorrelation
/// (of the curve less its moving mean over a third of the span) peaks within a fifth of the highest peak,
/// from 2 samples to a third of the span. Text, texture and a thumbnail's fine stripes are weaker than a
/// lamp's own, so this keeps the crossings honest.
pub fn dominant_period(x: &[f32], span: (usize, usize)) -> Option<f64> {
    let x = &x[span.0..span.1];
    let n = x.len();
    let max_lag = n / 3;
    if max_lag < 4 {
        return None;
    }
    let d = super::curve::detail(x, (n / 6).max(1));
    let r0: f64 = d.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if r0 <= 0.0 {
        return None;
    }
    let r: Vec<f64> = (0..=max_lag + 1)
        .map(|k| d.iter().zip(&d[k..]).map(|(a, b)| a * b).sum::<f64>() / ((n - k) as f64 * r0))
        .collect();
    let peaks: Vec<(usize, f64)> =
        (2..=max_lag).filter(|&k| r[k] > r[k - 1] && r[k] >= r[k + 1] && r[k] > 0.0).map(|k| (k, r[k])).collect();
    let highest = peaks.iter().map(|p| p.1).fold(0.0, f64::max);
    let &(k, _) = peaks.iter().find(|p| p.1 >= 0.8 * highest)?;
    // The peak placed between lags by a parabola through its neighbours.
    let (a, b, c) = (r[k - 1], r[k], r[k + 1]);
    let shift = if a - 2.0 * b + c < 0.0 { 0.5 * (a - c) / (a - 2.0 * b + c) } else { 0.0 };
    Some(k as f64 + shift.clamp(-0.5, 0.5))
}
