//! From samples to soft chips: a ring of recent samples with integrals over fractional intervals, and a chip
//! clock that finds and follows the beacon's real chip rate.
//!
//! A chip's soft value is the mean of the signal over the chip's interval `[t, t + T)` (the matched filter
//! of a rectangular chip), `y_k = (1/T) integral x`, with `t` and `T` in samples and fractional: the signal
//! is taken as constant over each sample, so a fractional edge takes that fraction of its sample.
//!
//! The clock is a second-order timing loop with an integrate-and-dump Gardner detector. For the boundary
//! `t_k` between chips `k-1` and `k`, the straddling integral `S_k = (1/T) integral_{t_k - T/2}^{t_k + T/2} x`
//! equals the mean of its two neighbours `(y_{k-1} + y_k) / 2` when the boundary is in the right place (or
//! when there is no transition); a boundary that really lies `delta` later leaves
//! `S_k - (y_{k-1} + y_k)/2 = (y_{k-1} - y_k) delta / (2T)`. The error
//! `e_k = (S_k - (y_{k-1} + y_k)/2)(y_{k-1} - y_k)`, normalized by a running mean of `(y_{k-1} - y_k)^2`, is
//! therefore proportional to `delta / T` whatever the level, and a constant or linearly varying baseline
//! (flicker, AC-coupling droop) cancels from the first factor. The loop moves the next boundary by
//! `kp e T` and the period by `ki e T`.

/// The largest sample magnitude the decoders take (full scale is 1).
pub(crate) const MAX_SAMPLE: f32 = 1e6;

/// The samples of a stream, addressed by absolute sample index, with integrals over fractional intervals,
/// `integral_a^b x = P(b) - P(a)` with `P(t) = sum_{n < floor t} x_n + (t - floor t) x_{floor t}`.
///
/// Each sample is stored as it arrives with the running sum before it, `S_n = sum_{m < n} x_m`, summed in
/// `f64` in the same order from the start of the stream whatever the chunks: `P(t)` is then one slot's
/// look-up, however many readers (a decoder's stages, the residual trace) ask, and its value depends only
/// on the samples, never on how they were chunked. The ring keeps the last `capacity()` samples; a reader
/// may reach back as far as the ring holds less the chunk being appended.
#[derive(Debug, Clone)]
pub(crate) struct SampleRing {
    /// `[S_n, x_n]` at slot `n` (the sample widened once, as it is stored, not at every look-up).
    slots: Vec<[f64; 2]>,
    mask: usize,
    /// Samples ever written; the next sample's absolute index.
    written: u64,
    /// `S_written`: the sum of every sample; the sum before the current block of [`SUM_BLOCK`], and within it.
    total: f64,
    base: f64,
    within: f64,
}

/// Samples a block of the running sum.
const SUM_BLOCK: usize = 8;

/// A [`SampleRing`] being read, once a chunk is in.
#[derive(Debug)]
pub(crate) struct Window<'a> {
    ring: &'a SampleRing,
}

/// A stream as a chip clock reads it: its running integral, readable up to `end()`.
pub(crate) trait Signal {
    /// The last position, samples, whose running integral can be read.
    fn end(&self) -> f64;
    /// The running integral at `t`, `t <= end()`.
    fn running_sum(&mut self, t: f64) -> f64;
}

/// The samples as they came.
#[derive(Debug)]
pub(crate) struct Plain<'w, 'a> {
    pub window: &'w Window<'a>,
}

impl Signal for Plain<'_, '_> {
    fn end(&self) -> f64 {
        self.window.written() as f64
    }

    fn running_sum(&mut self, t: f64) -> f64 {
        self.window.running_sum(t)
    }
}

impl SampleRing {
    pub fn new(min_capacity: usize) -> Self {
        let capacity = min_capacity.next_power_of_two();
        Self { slots: vec![[0.0; 2]; capacity], mask: capacity - 1, written: 0, total: 0.0, base: 0.0, within: 0.0 }
    }

    /// The longest chunk [`SampleRing::append`] takes at once: the ring's size.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Appends `samples` (at most `capacity()`, less what the readers reach back) and reads them through
    /// `read`. A sample that is not a number counts as 0, and magnitudes are limited to [`MAX_SAMPLE`], so
    /// no sum can overflow.
    pub fn append(&mut self, samples: &[f32], read: impl FnOnce(&Window<'_>)) {
        debug_assert!(samples.len() <= self.slots.len());
        // One vectorized look for the rare bad sample; a chunk with one is cleaned as it is stored. On the
        // bits: NaN and infinity sort above every finite magnitude, so one integer compare finds all three.
        let limit = MAX_SAMPLE.to_bits();
        let bad = samples.iter().fold(0u32, |bad, x| bad | u32::from((x.to_bits() & 0x7fff_ffff) > limit)) != 0;
        if bad {
            self.store(samples, |x| if x.is_nan() { 0.0 } else { x.clamp(-MAX_SAMPLE, MAX_SAMPLE) });
        } else {
            self.store(samples, |x| x);
        }
        read(&Window { ring: self });
    }

    /// Stores `samples`, each as `clean` makes it, with the running sum before it: in the ring's at most two
    /// runs of slots, so that the loop needs no bounds check.
    ///
    /// The sum is kept as the sum before the current block of [`SUM_BLOCK`] samples (blocks counted from the
    /// stream's start) plus the sum within it, so that the additions chained one after another are one a
    /// block, not one a sample: a block's own additions start from zero and overlap the next block's.
    ///
    /// Whole blocks are stored in one unrolled loop each; the ring's size is a multiple of the block's, so no
    /// block straddles its end.
    #[inline(always)]
    fn store(&mut self, samples: &[f32], clean: impl Fn(f32) -> f32) {
        let (mut base, mut within) = (self.base, self.within);
        let mut at = self.written as usize & self.mask;
        let mut place = self.written as usize % SUM_BLOCK;
        let mut rest = samples;
        let one = |slot: &mut [f64; 2], x: f32, base: &mut f64, within: &mut f64, place: &mut usize| {
            let x = f64::from(clean(x));
            *slot = [*base + *within, x];
            *within += x;
            *place += 1;
            if *place == SUM_BLOCK {
                *base += *within;
                *within = 0.0;
                *place = 0;
            }
        };
        while !rest.is_empty() {
            let n = rest.len().min(self.slots.len() - at);
            let (part, next) = rest.split_at(n);
            let slots = &mut self.slots[at..at + n];
            // The samples up to the next block's start, one by one.
            let head = if place == 0 { 0 } else { (SUM_BLOCK - place).min(n) };
            for (slot, &x) in slots[..head].iter_mut().zip(&part[..head]) {
                one(slot, x, &mut base, &mut within, &mut place);
            }
            let whole = (n - head) / SUM_BLOCK * SUM_BLOCK;
            let blocks = slots[head..head + whole].chunks_exact_mut(SUM_BLOCK);
            for (block, x) in blocks.zip(part[head..head + whole].chunks_exact(SUM_BLOCK)) {
                let mut w = 0.0;
                for k in 0..SUM_BLOCK {
                    let v = f64::from(clean(x[k]));
                    block[k] = [base + w, v];
                    w += v;
                }
                base += w;
            }
            let tail = head + whole;
            for (slot, &x) in slots[tail..].iter_mut().zip(&part[tail..]) {
                one(slot, x, &mut base, &mut within, &mut place);
            }
            rest = next;
            at = 0;
        }
        (self.base, self.within) = (base, within);
        self.total = base + within;
        self.written += samples.len() as u64;
    }
}

impl Window<'_> {
    pub fn written(&self) -> u64 {
        self.ring.written
    }

    /// `P(t)` for `t <= written()`, within the samples the ring holds.
    pub fn running_sum(&self, t: f64) -> f64 {
        // Positions are never negative, so truncation is the floor (and, through `i64`, unlike `floor` or a
        // conversion to or from `u64`, one instruction on every x86-64, which is why `n` stays an `i64`).
        debug_assert!(t >= 0.0, "a position before the stream: {t}");
        let n = t as i64;
        let ring = self.ring;
        // (A position before the stream, which no reader asks for, reads as the total too.)
        if n as u64 >= ring.written {
            return ring.total;
        }
        let [sum, x] = ring.slots[n as usize & ring.mask];
        sum + (t - n as f64) * x
    }
}

/// Loop gains: per chip, the share of the measured timing error taken into the phase and into the period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Gains {
    pub kp: f64,
    pub ki: f64,
}

/// Wide gains for pulling in an unknown clock of up to a few percent.
pub(crate) const ACQUIRE: Gains = Gains { kp: 0.06, ki: 0.0025 };
/// Narrow gains once frames decode: little jitter, still follows a slow drift.
pub(crate) const TRACK: Gains = Gains { kp: 0.03, ki: 0.0006 };

/// How far the clock may stray from the nominal chip rate.
const MAX_CLOCK_ERROR: f64 = 0.035;

/// One soft chip.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Chip {
    /// Start of the chip, absolute samples.
    pub start: f64,
    /// The clock's period when the chip was read, samples.
    pub period: f64,
    /// Mean signal over the chip, full-scale units.
    pub value: f64,
}

/// The chip clock: a timing loop over a [`SampleRing`].
#[derive(Debug, Clone)]
pub(crate) struct ChipClock {
    nominal: f64,
    period: f64,
    /// Start of the next chip, and the running sum there.
    next_start: f64,
    start_sum: f64,
    /// The previous chip's value, mid-point and running sum there.
    prev: Option<(f64, f64, f64)>,
    /// Running mean of `(y_{k-1} - y_k)^2`.
    transition_power: f64,
    /// The last two timing errors, newest first: the older places the next boundary, so that placing it
    /// need not wait for the chip just read.
    corrections: [f64; 2],
    gains: Gains,
}

impl ChipClock {
    pub fn new(samples_per_chip: f64) -> Self {
        Self {
            nominal: samples_per_chip,
            period: samples_per_chip,
            next_start: 0.0,
            start_sum: 0.0,
            prev: None,
            transition_power: 0.0,
            corrections: [0.0; 2],
            gains: ACQUIRE,
        }
    }

    /// A clock whose first chip starts at `position`, where the signal's running integral is `sum`.
    pub fn starting_at(samples_per_chip: f64, position: f64, sum: f64) -> Self {
        Self { next_start: position, start_sum: sum, ..Self::new(samples_per_chip) }
    }

    /// Nominal samples a chip.
    pub fn nominal(&self) -> f64 {
        self.nominal
    }

    /// Where the next chip starts: every chip before it has been read.
    pub fn next_start(&self) -> f64 {
        self.next_start
    }

    pub fn set_gains(&mut self, gains: Gains) {
        self.gains = gains;
    }

    /// Samples of look-back and look-ahead the clock needs around the next chip.
    pub fn reach(&self) -> f64 {
        self.nominal * (1.0 + MAX_CLOCK_ERROR) * 2.0 + 2.0
    }

    /// The next chip, if the ring holds all the samples it needs.
    ///
    /// Chips tile the signal: chip `k` is `[b_k, b_{k+1})`, and the loop places each boundary from the
    /// error measured two chips before, `b_{k+1} = b_k + T (1 + kp e_{k-2})`. The straddling interval of
    /// boundary `b_k` runs between the two chips' mid-points (Gardner's mid-symbol sample), so the ring is
    /// read at two increasing positions a chip.
    #[inline]
    pub fn next_chip(&mut self, signal: &mut impl Signal) -> Option<Chip> {
        let t = self.next_start;
        let length = self.period * (1.0 + self.gains.kp * self.corrections[1]);
        let end = t + length;
        if end > signal.end() {
            return None;
        }
        let mid = t + 0.5 * length;
        let mid_sum = signal.running_sum(mid);
        let end_sum = signal.running_sum(end);
        let value = (end_sum - self.start_sum) / length;
        let mut correction = 0.0;
        if let Some((prev, prev_mid, prev_mid_sum)) = self.prev {
            // `(straddle - (prev + value) / 2) step / power`, the straddle's mean over its span taken in the
            // one division.
            let span = mid - prev_mid;
            let step = prev - value;
            let power = self.transition_power + 0.02 * (step * step - self.transition_power);
            if power > 1e-20 {
                let e = ((mid_sum - prev_mid_sum) - 0.5 * (prev + value) * span) * step / (span * power);
                if e.is_finite() {
                    correction = e.clamp(-1.0, 1.0);
                }
            }
            self.transition_power = power;
        }
        // The period too takes the error of two chips back, so no chip waits on the one before it.
        let older = self.corrections[1];
        self.prev = Some((value, mid, mid_sum));
        self.next_start = end;
        self.start_sum = end_sum;
        self.corrections = [correction, self.corrections[0]];
        let (lo, hi) = (self.nominal * (1.0 - MAX_CLOCK_ERROR), self.nominal * (1.0 + MAX_CLOCK_ERROR));
        self.period = (self.period * (1.0 + self.gains.ki * older)).clamp(lo, hi);
        Some(Chip { start: t, period: length, value })
    }
}

/// The last chips read, addressed by absolute chip index.
#[derive(Debug, Clone)]
pub(crate) struct ChipRing {
    buf: Vec<Chip>,
    mask: usize,
    /// Chips ever pushed; the next chip's index.
    count: u64,
}

impl ChipRing {
    pub fn new(min_capacity: usize) -> Self {
        let capacity = min_capacity.next_power_of_two();
        Self { buf: vec![Chip::default(); capacity], mask: capacity - 1, count: 0 }
    }

    pub fn push(&mut self, chip: Chip) {
        self.buf[self.count as usize & self.mask] = chip;
        self.count += 1;
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    /// Puts `chip` in chip `k`'s place (for a copy of another ring's chips, addressed as there).
    pub fn set(&mut self, k: u64, chip: Chip) {
        self.buf[k as usize & self.mask] = chip;
    }

    /// Forgets every chip (the next pushed is chip 0).
    pub fn clear(&mut self) {
        self.count = 0;
    }

    /// Chip `k`, which must be among the last `capacity` pushed.
    pub fn get(&self, k: u64) -> &Chip {
        &self.buf[k as usize & self.mask]
    }

    pub fn value(&self, k: u64) -> f64 {
        self.get(k).value
    }
}

/// Drives a chip consumer over pushed samples: feeds the ring in pieces it can hold beside the samples the
/// clock reaches back to, and reads every chip whose samples have arrived, so that the chips do not depend on
/// how the samples were chunked.
pub(crate) fn feed(
    ring: &mut SampleRing,
    clock: &mut ChipClock,
    samples: &[f32],
    mut on_chip: impl FnMut(Chip, &mut ChipClock),
) {
    let keep = 2 * clock.reach().ceil() as usize + 8;
    for part in samples.chunks(ring.capacity().saturating_sub(keep).max(1)) {
        ring.append(part, |window| {
            let mut signal = Plain { window };
            while let Some(chip) = clock.next_chip(&mut signal) {
                on_chip(chip, clock);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrals_take_fractions_of_edge_samples() {
        let mut ring = SampleRing::new(16);
        ring.append(&[1.0, 2.0, 3.0, 4.0], |w| {
            assert!((w.running_sum(4.0) - 10.0).abs() < 1e-12);
            assert!((w.running_sum(2.25) - w.running_sum(0.5) - (0.5 + 2.0 + 0.75)).abs() < 1e-12);
            assert!((w.running_sum(1.75) - w.running_sum(1.25) - 1.0).abs() < 1e-12);
        });
        // Reaching back across the chunk boundary into the samples kept.
        ring.append(&[0.0; 10], |w| {
            assert!((w.running_sum(14.0) - w.running_sum(2.5) - 5.5).abs() < 1e-12);
            assert!(w.running_sum(f64::from(u16::MAX)).is_finite());
        });
        // Not a number counts as 0, magnitudes stop at MAX_SAMPLE.
        ring.append(&[f32::NAN, f32::INFINITY, -1e30], |w| {
            let before = w.running_sum(14.0);
            assert!((w.running_sum(16.0) - before - 1e6).abs() < 1e-3);
            assert!((w.running_sum(17.0) - before).abs() < 1e-3);
        });
    }

    #[test]
    fn sums_do_not_depend_on_the_chunking() {
        let x: Vec<f32> = (0..5000).map(|i| ((i * 7919) % 1000) as f32 * 1e-3 - 0.5).collect();
        let positions: Vec<f64> = (1..700).map(|k| f64::from(k) * 7.137).collect();
        let read = |chunk: usize| {
            let mut ring = SampleRing::new(128);
            let mut out = Vec::new();
            let mut next = 0;
            for part in x.chunks(chunk) {
                ring.append(part, |w| {
                    while next < positions.len() && positions[next] <= w.written() as f64 {
                        out.push(w.running_sum(positions[next]));
                        next += 1;
                    }
                });
            }
            out
        };
        let whole = read(64);
        for chunk in [1, 3, 17, 63] {
            assert_eq!(read(chunk), whole, "chunks of {chunk}");
        }
        let last = positions[positions.len() - 1];
        let n = last as usize;
        let exact = x[..n].iter().map(|&v| f64::from(v)).sum::<f64>() + (last - n as f64) * f64::from(x[n]);
        assert!((whole[whole.len() - 1] - exact).abs() < 1e-9, "{} vs {exact}", whole[whole.len() - 1]);
    }

    #[test]
    fn clock_locks_onto_an_offset_square_wave() {
        // An alternating chip pattern 1.5 % fast at 11.025 nominal samples a chip: the clock must settle on
        // the true period, 11.025 / 1.015 samples.
        let true_period = 11.025 / 1.015;
        let x: Vec<f32> = (0..40_000)
            .map(|n| if ((f64::from(n) + 0.5) / true_period).floor() as i64 % 3 == 0 { 1.0 } else { -0.2 })
            .collect();
        let mut ring = SampleRing::new(1024);
        let mut clock = ChipClock::new(11.025);
        let mut periods = Vec::new();
        feed(&mut ring, &mut clock, &x, |chip, _| {
            periods.push(chip.period);
        });
        let settled = &periods[periods.len() - 500..];
        let mean = settled.iter().sum::<f64>() / settled.len() as f64;
        assert!((mean - true_period).abs() / true_period < 5e-4, "{mean} vs {true_period}");
    }
}
