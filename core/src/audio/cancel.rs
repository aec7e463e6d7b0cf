//! Successive interference cancellation: what a locked Manchester beacon adds to the samples, rebuilt so
//! that the stages below it decode the rest.
//!
//! One photodiode hears the sum of every lamp, each on its own clock. Once a stage of the decoder has locked
//! onto a beacon and two frames have passed their CRC, the beacon's chips are known for as long as it stays:
//! it repeats one 54-chip frame. Chip `k` of that stage's clock is `c_k = pattern[(k - k0) mod 54]` (1 on,
//! 0 off) with `k0` a frame's first chip, and the clock gives the chip's interval `[b_k, b_{k+1})` in
//! samples, so following the beacon's clock error and drift.
//!
//! The model of the beacon's level over chip `k`, in the stage's own chips `y_k` (their mean over the chip,
//! mains flicker taken out, less what the stages below cancel):
//!
//! `y_k = beta_0 + beta_1 p_k + beta_2 p_{k-1} + beta_3 p_{k+1} + beta_4 m_k(16) + beta_5 m_k(96) + e_k`,
//!
//! with `p_k = c_k - 1/2` (the neighbours' taps take the sound card's smear of each edge) and
//! `m_k(tau) = lambda m_{k-1}(tau) + (1 - lambda) p_{k-1}`, `lambda = exp(-1 / tau)`: the pattern low-passed
//! over `tau` chips. A sound card's AC coupling takes from each chip the low-passed past of the signal,
//! `x - LP(x)`; the two low-passed regressors span that droop for cut-offs from about 5 to 50 Hz at 4000
//! chips/s (time constants of 13 to 130 chips). The other beacons (on other clocks), the noise and the mean are
//! `e_k`, "everything else": uncorrelated with the regressors over the fit's memory, they average away. Six
//! coefficients cannot take up another beacon's pattern, so even a second beacon on the very same clock stays
//! in the residual.
//!
//! The coefficients are the least-squares fit over the chips with exponential forgetting over about eight
//! frames (`rho = 1 - 1 / 432` a chip; a walking receiver's level changes over seconds), the level solved at
//! each frame the stage reads and the shape at each of the first 16, then every fourth, on that frame's chips
//! less what the stages below cancel (a beacon found under this one a dB or two weaker, on a clock a few
//! hundred ppm away, stays in an average over eight frames, and would be fitted into this one's replica and
//! left, half cancelled, to the stages below); at the lock they are fitted on the two frames that made it. The
//! replica of chip `k` is the unsmeared step and the droop,
//! `(beta_1 + beta_2 + beta_3) p_k + beta_4 m_k(16) + beta_5 m_k(96)` (the mean is left: every decoder takes
//! its own baseline), constant over the chip's interval. The stages below read the samples less every replica
//! above them, as running integrals (`R(t) = sum over chips before t of value x length`, plus the part of the
//! chip `t` lies in), which is all a chip clock needs: two look-ups a chip, not a sample.
//!
//! What this leaves of the beacon: the edges. The replica steps at the clock's boundaries, where the sound
//! card's anti-alias filter smears an edge over a sample or two; a chip of the beacon below whose end falls
//! on such an edge keeps an error of at most an eighth of a sample of the swing, a hundredth of a 12-sample
//! chip. The sweep (`make sweep`) measures the depth reached.
//!
//! What the fit leaves of the stage's chips, their variance about it over the last few frames, is the
//! residual's power ([`Replica::residual_power`]): the noise and whatever lies under the beacon unfound. A
//! stage below that sleeps, having found nothing there, wakes when it grows.

use super::chips::{Chip, ChipRing, Plain, Signal, Window};
use crate::frame::{MANCHESTER_FRAME_CHIPS, manchester_frame_chips};

const FRAME: usize = MANCHESTER_FRAME_CHIPS;
/// Regressors: the mean, the pattern at the chip, before it and after it, and the pattern low-passed over
/// each of [`DROOP_CHIPS`].
const REGRESSORS: usize = 6;
/// Time constants of the low-passed patterns, chips.
const DROOP_CHIPS: [f64; 2] = [16.0, 96.0];
/// The memory of the synchronous average that sets the level, frames: a walking receiver's level changes
/// over seconds.
const LEVEL_MEMORY_FRAMES: f64 = 8.0;
/// The memory of the one that fits the shape (the smear and the droop relative to the swing), which belongs
/// to the sound card and changes little.
const SHAPE_MEMORY_FRAMES: f64 = 16.0;
/// The shape is fitted again at every this many solves (frames) once its average spans
/// [`SHAPE_MEMORY_FRAMES`].
const SHAPE_EVERY: u32 = 4;
/// The replica's own clock smooths the stage's: an alpha-beta tracker of the chip boundaries, its natural
/// frequency 1/450 of the chip rate (about 1.4 Hz at 4000 chips/s). Another beacon's chips disturb a timing
/// loop (a third of a sample RMS, wandering slowly, for one 10 dB weaker at 12 samples a chip), and an edge
/// placed that far off leaves a few percent of the swing; the beacon's clock is a crystal's. A clock that
/// drifts fast (FRAME.md's 0.2 % over a second) is followed with a lag that costs depth.
const CLOCK_GAINS: (f64, f64) = (0.0036, 5e-6);
/// The boundaries the stage's clock had read when the lock came count for this many in the smoothed clock's
/// start (its period is their mean).
const START_CHIPS: f64 = 54.0;
/// Frames the low-passed patterns are run over to reach their periodic steady state.
const WARM_UP_FRAMES: usize = 12;
/// The weight of each frame's variance in the residual's power ([`Replica::residual_power`]): about four
/// frames' average (one frame's, of 54 chips, scatters by a fifth).
const RESIDUAL_GAIN: f64 = 0.25;

/// One chip of a replica: its interval, its level and the running integral where it starts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Entry {
    start: f64,
    end: f64,
    value: f64,
    sum_before: f64,
}

/// The fitted model of one locked beacon.
#[derive(Debug, Clone, PartialEq)]
struct Model {
    /// `H = (X^T X)^-1 X^T`: the least-squares coefficients from the 54 averaged chips.
    solver: [[f64; FRAME]; REGRESSORS],
    /// The regressors at each place of the frame, in their periodic steady state.
    x: [[f64; REGRESSORS]; FRAME],
    /// The synchronous averages of the stage's chips at each place of the frame, over the level's memory and
    /// over the shape's.
    level_mean: [f64; FRAME],
    shape_mean: [f64; FRAME],
    /// The replica at each place: the fitted step and droop, without the mean or the smear.
    value: [f64; FRAME],
    /// The fitted chip at each place, smear included, without the mean: what the residual's power is
    /// measured against.
    fitted: [f64; FRAME],
    /// The place in the frame of the next chip laid, of the next chip averaged, and of the first chip
    /// averaged (a frame of averaging ends there).
    place: usize,
    observe_place: usize,
    first_place: usize,
    /// The next chip (of the stage's clock) to average.
    observed: u64,
    /// Frames averaged so far (the average is a plain mean until it reaches its memory), and the weights
    /// a chip takes in the level's and the shape's averages.
    frames: f64,
    level_gain: f64,
    shape_gain: f64,
    beta: [f64; REGRESSORS],
    /// The shape fitted last, and the solves so far.
    shape: Option<Shape>,
    solves: u32,
    /// The smoothed clock: where the next chip starts, and the period, samples.
    next_start: f64,
    period: f64,
    /// Boundaries the smoothed clock has taken in.
    chips: f64,
    /// What the fit leaves of the chips averaged: the sum and the sum of squares of `y - fitted` over the
    /// frame being averaged and how many chips it has had, and their variance over the whole frames before
    /// ([`Replica::residual_power`]).
    error_sum: f64,
    error_squares: f64,
    errors: usize,
    residual_power: Option<f64>,
}

impl Model {
    /// The model of beacon `id`, the next chip at `place` of its frame.
    fn new(id: u16, place: usize) -> Self {
        let mut p = [0.0; FRAME];
        for (p, c) in p.iter_mut().zip(manchester_frame_chips(id)) {
            *p = f64::from(c) - 0.5;
        }
        let mut droop = [0.0f64; 2];
        let mut x = [[0.0; REGRESSORS]; FRAME];
        for frame in 0..WARM_UP_FRAMES {
            for i in 0..FRAME {
                if frame + 1 == WARM_UP_FRAMES {
                    x[i] = [1.0, p[i], p[(i + FRAME - 1) % FRAME], p[(i + 1) % FRAME], droop[0], droop[1]];
                }
                for (m, tau) in droop.iter_mut().zip(DROOP_CHIPS) {
                    let lambda = (-1.0 / tau).exp();
                    *m = lambda * *m + (1.0 - lambda) * p[i];
                }
            }
        }
        Self {
            solver: least_squares_solver(&x),
            x,
            level_mean: [0.0; FRAME],
            shape_mean: [0.0; FRAME],
            value: [0.0; FRAME],
            fitted: [0.0; FRAME],
            place: place % FRAME,
            observe_place: place % FRAME,
            first_place: place % FRAME,
            observed: 0,
            frames: 0.0,
            level_gain: 1.0,
            shape_gain: 1.0,
            beta: [0.0; REGRESSORS],
            shape: None,
            solves: 0,
            next_start: 0.0,
            period: 0.0,
            chips: START_CHIPS,
            error_sum: 0.0,
            error_squares: 0.0,
            errors: 0,
            residual_power: None,
        }
    }

    /// The interval of the chip the stage's clock read as `[start, measured_end)`: the smoothed clock's,
    /// which then takes `measured_end` in.
    fn place_chip(&mut self, measured_end: f64) -> (f64, f64) {
        let start = self.next_start;
        let predicted = start + self.period;
        let innovation = measured_end - predicted;
        // The least-squares line through the boundaries so far (expanding memory) until its gains reach the
        // tracker's: a fresh lock settles in a few frames, a long one smooths over a second.
        self.chips += 1.0;
        let n = self.chips;
        // `6 / (n (n + 1)) > CLOCK_GAINS.1`, without a division a chip once the tracker's gains rule.
        let (g1, g2) = if n * (n + 1.0) < 6.0 / CLOCK_GAINS.1 {
            (2.0 * (2.0 * n - 1.0) / (n * (n + 1.0)), 6.0 / (n * (n + 1.0)))
        } else {
            CLOCK_GAINS
        };
        let end = predicted + g1 * innovation;
        self.period += g2 * innovation;
        self.next_start = end;
        (start, end)
    }

    /// Takes the next chips' values into the average, and what the fit as it stands leaves of them into the
    /// residual's power: a run of places at a time, up to the frame's end or the end of a frame of
    /// averaging, so that a chip costs its arithmetic and little more.
    fn observe(&mut self, values: impl IntoIterator<Item = f64>) {
        let mut values = values.into_iter();
        loop {
            let i = self.observe_place;
            let to_first = if self.first_place > i { self.first_place - i } else { self.first_place + FRAME - i };
            let end = FRAME.min(i + to_first);
            let (level_gain, shape_gain) = (self.level_gain, self.shape_gain);
            let (mut error_sum, mut error_squares, mut n) = (self.error_sum, self.error_squares, 0);
            let places = self.level_mean[i..end].iter_mut().zip(&mut self.shape_mean[i..end]).zip(&self.fitted[i..end]);
            // The places first: a zip takes from its first iterator first, so the run's end takes no value.
            for (((level, shape), fitted), y) in places.zip(values.by_ref()) {
                *level += level_gain * (y - *level);
                *shape += shape_gain * (y - *shape);
                let error = y - fitted;
                error_sum += error;
                error_squares += error * error;
                n += 1;
            }
            (self.error_sum, self.error_squares) = (error_sum, error_squares);
            self.errors += n;
            self.observed += n as u64;
            self.observe_place = if i + n == FRAME { 0 } else { i + n };
            if n > 0 && self.observe_place == self.first_place {
                self.end_averaging_frame();
            }
            if i + n < end {
                return;
            }
        }
    }

    /// A frame of averaging is in: the averages' weights move towards their memories, and the frame's
    /// variance about the fit goes into the residual's power.
    fn end_averaging_frame(&mut self) {
        self.frames += 1.0;
        self.level_gain = 1.0 / (self.frames + 1.0).min(LEVEL_MEMORY_FRAMES);
        self.shape_gain = 1.0 / (self.frames + 1.0).min(SHAPE_MEMORY_FRAMES);
        // A whole frame's variance (the mean is every decoder's own baseline), averaged over about four.
        if self.errors == FRAME {
            let mean = self.error_sum / FRAME as f64;
            let variance = (self.error_squares / FRAME as f64 - mean * mean).max(0.0);
            self.residual_power = Some(match self.residual_power {
                Some(p) => p + RESIDUAL_GAIN * (variance - p),
                None => variance,
            });
        }
        (self.error_sum, self.error_squares, self.errors) = (0.0, 0.0, 0);
    }

    /// The replica of the next chip laid; moves on to the one after.
    fn lay(&mut self) -> f64 {
        let i = self.place;
        self.place = if i + 1 == FRAME { 0 } else { i + 1 };
        self.value[i]
    }

    /// The replica of the next chip laid.
    fn predict(&self) -> f64 {
        self.value[self.place]
    }

    /// Scales the shape to the level's average and sets the replica's levels, the shape fitted again to its
    /// own average first: at every solve while that average is young (a fresh lock's first frames set how
    /// soon the beacons below are found), then every [`SHAPE_EVERY`] (the shape belongs to the sound card,
    /// and its average spans 16 frames: refitted each frame, it is most of the replica's cost).
    ///
    /// The level is the one-regressor least-squares scale of that whole fitted shape to the shorter average,
    /// which no collinearity between the taps can make noisy.
    fn solve(&mut self) {
        if self.frames < SHAPE_MEMORY_FRAMES || self.solves % SHAPE_EVERY == 0 {
            self.fit_shape();
        }
        self.solves = self.solves.wrapping_add(1);
        let Some(shape) = &self.shape else {
            self.value = [0.0; FRAME];
            self.fitted = [0.0; FRAME];
            return;
        };
        let y_mean = self.level_mean.iter().sum::<f64>() / FRAME as f64;
        let num: f64 = shape.centred.iter().zip(&self.level_mean).map(|(f, y)| f * (y - y_mean)).sum();
        let scale = if shape.power > 0.0 { num / shape.power } else { shape.swing };
        for (v, u) in self.value.iter_mut().zip(&shape.unit) {
            *v = scale * u;
        }
        for (f, c) in self.fitted.iter_mut().zip(&shape.centred) {
            *f = scale * c;
        }
    }

    /// Fits the shape to its average: the step's swing is the sum of the three pattern taps (the smear moves
    /// a chip's area to its neighbours, it does not make or take any), and the droop's and the smear's
    /// coefficients are taken relative to it. No shape while the swing is nothing.
    fn fit_shape(&mut self) {
        for (b, row) in self.beta.iter_mut().zip(&self.solver) {
            *b = row.iter().zip(&self.shape_mean).map(|(h, y)| h * y).sum();
        }
        let b = self.beta;
        let swing = b[1] + b[2] + b[3];
        if !swing.is_finite() || swing.abs() <= 1e-12 {
            self.shape = None;
            return;
        }
        // The fitted shape at each place (without the mean), per unit swing, centred.
        let per_swing = 1.0 / swing;
        let mut centred = [0.0; FRAME];
        for (f, x) in centred.iter_mut().zip(&self.x) {
            *f = (b[1] * x[1] + b[2] * x[2] + b[3] * x[3] + b[4] * x[4] + b[5] * x[5]) * per_swing;
        }
        let f_mean = centred.iter().sum::<f64>() / FRAME as f64;
        centred.iter_mut().for_each(|f| *f -= f_mean);
        let power = centred.iter().map(|f| f * f).sum();
        let mut unit = [0.0; FRAME];
        for (u, x) in unit.iter_mut().zip(&self.x) {
            *u = x[1] + (b[4] * x[4] + b[5] * x[5]) * per_swing;
        }
        self.shape = Some(Shape { centred, power, unit, swing });
    }
}

/// A beacon's fitted shape ([`Model::fit_shape`]).
#[derive(Debug, Clone, PartialEq)]
struct Shape {
    /// The fitted shape at each place of the frame per unit swing, less its mean, and its power.
    centred: [f64; FRAME],
    power: f64,
    /// The replica per unit scale: the unsmeared step and the droop.
    unit: [f64; FRAME],
    swing: f64,
}

/// `(X^T X)^-1 X^T` for the 54 x 6 regressors, by Gaussian elimination with partial pivoting on the normal
/// equations (with a whisper of ridge, so a regressor that adds nothing gets no weight).
fn least_squares_solver(x: &[[f64; REGRESSORS]; FRAME]) -> [[f64; FRAME]; REGRESSORS] {
    let mut a = [[0.0; REGRESSORS]; REGRESSORS];
    for row in x {
        for i in 0..REGRESSORS {
            for j in 0..REGRESSORS {
                a[i][j] += row[i] * row[j];
            }
        }
    }
    let scale = (0..REGRESSORS).map(|i| a[i][i]).fold(0.0, f64::max);
    for (i, r) in a.iter_mut().enumerate() {
        r[i] += 1e-9 * scale;
    }
    // The right-hand sides: X^T, one column a chip.
    let mut b = [[0.0; FRAME]; REGRESSORS];
    for (c, row) in x.iter().enumerate() {
        for i in 0..REGRESSORS {
            b[i][c] = row[i];
        }
    }
    for col in 0..REGRESSORS {
        let pivot = (col..REGRESSORS).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs())).unwrap_or(col);
        a.swap(col, pivot);
        b.swap(col, pivot);
        let d = a[col][col];
        if d.abs() < 1e-300 {
            continue;
        }
        for row in 0..REGRESSORS {
            if row == col {
                continue;
            }
            let f = a[row][col] / d;
            if f == 0.0 {
                continue;
            }
            let (pivot_a, pivot_b) = (a[col], b[col]);
            for (v, p) in a[row][col..].iter_mut().zip(&pivot_a[col..]) {
                *v -= f * p;
            }
            for (v, p) in b[row].iter_mut().zip(&pivot_b) {
                *v -= f * p;
            }
        }
    }
    for (row, r) in b.iter_mut().enumerate() {
        let d = a[row][row];
        for v in r.iter_mut() {
            *v = if d.abs() < 1e-300 { 0.0 } else { *v / d };
        }
    }
    b
}

/// What one stage's locked beacon adds to the samples, chip by chip: an entry for every chip the stage reads
/// while it cancels a beacon, kept for as long as the stages below may still read them.
#[derive(Debug, Clone)]
pub(crate) struct Replica {
    entries: Vec<Entry>,
    mask: usize,
    /// Entries ever pushed.
    count: u64,
    /// The running integral at the end of the last entry, and that end.
    sum: f64,
    end: f64,
    model: Option<Model>,
}

impl Replica {
    pub fn new(min_entries: usize) -> Self {
        let capacity = min_entries.next_power_of_two();
        Self {
            entries: vec![Entry::default(); capacity],
            mask: capacity - 1,
            count: 0,
            sum: 0.0,
            end: 0.0,
            model: None,
        }
    }

    /// Whether a beacon is being cancelled.
    pub fn is_active(&self) -> bool {
        self.model.is_some()
    }

    /// Starts cancelling beacon `id`, a frame of which starts at chip `frame_chip`, averaging chips `first..`
    /// of `chips` into the fit but the newest, whose entry [`Self::push`] is to push next.
    pub fn start(&mut self, id: u16, frame_chip: u64, chips: &ChipRing, first: u64) {
        let place = |k: u64| (i128::from(k) - i128::from(frame_chip)).rem_euclid(FRAME as i128) as usize;
        let mut model = Model::new(id, place(first));
        let newest = chips.count().saturating_sub(1);
        model.observed = first;
        model.observe((first..newest).map(|k| chips.value(k)));
        model.place = place(newest.max(first));
        model.solve();
        // What was averaged before there was a fit says nothing of what the fit leaves: the residual's power
        // starts with the first whole frame after it.
        (model.error_sum, model.error_squares, model.errors) = (0.0, 0.0, 0);
        let last = chips.get(newest.saturating_sub(1));
        let from = chips.get(first.min(newest.saturating_sub(1)));
        let span = newest.saturating_sub(1) - first.min(newest.saturating_sub(1)) + 1;
        model.period = (last.start + last.period - from.start) / span as f64;
        model.next_start = self.end;
        self.model = Some(model);
    }

    pub fn stop(&mut self) {
        self.model = None;
    }

    /// Averages the chips not yet averaged, up to chip `to`, from `read` (the stage's chips less what the
    /// stages below cancel, as its frame was read: locked frames follow one another, so these are that
    /// frame's, which `read` holds), and refits the coefficients.
    pub fn refit(&mut self, read: &ChipRing, to: u64) {
        if let Some(model) = &mut self.model {
            let from = model.observed;
            model.observe((from..to).map(|k| read.value(k)));
            model.solve();
        }
    }

    /// The power of what the fit leaves of the stage's chips (less the stages below), a chip's variance over
    /// the last few frames averaged: the noise, and any beacon under this one that no stage below has found
    /// yet (the beacon's own smear is fitted, and leaves little however strong it is). `None` while nothing
    /// is cancelled, or no whole frame has been averaged since the lock.
    pub fn residual_power(&self) -> Option<f64> {
        self.model.as_ref().and_then(|m| m.residual_power)
    }

    /// The replica of the next chip the stage reads (zero while it cancels nothing).
    pub fn predict(&self) -> f64 {
        self.model.as_ref().map_or(0.0, Model::predict)
    }

    /// Pushes the replica of the chip just read (`chip`; it is averaged once its frame is read,
    /// [`Self::refit`]). While nothing is cancelled no entry is written, only the end moved: an integral past
    /// the last entry is its end's, as over entries of zero.
    pub fn push(&mut self, chip: &Chip) {
        let measured_end = chip.start + chip.period;
        let Some(m) = self.model.as_mut() else {
            self.end = measured_end.max(self.end);
            return;
        };
        let (start, end) = m.place_chip(measured_end);
        let value = m.lay();
        // A beacon's first entry starts where the end stood when it was started (`Replica::start`): the
        // entries tile, less the stretches where nothing was cancelled.
        self.entries[self.count as usize & self.mask] = Entry { start, end, value, sum_before: self.sum };
        self.sum += value * (end - start);
        self.end = end;
        self.count += 1;
    }

    /// Where the last entry ends: the stages below read no further.
    pub fn end(&self) -> f64 {
        self.end
    }

    /// The replica's running integral at `t`, from the entry `cursor` names on (moved to the one holding `t`).
    /// Before the oldest entry kept it is that entry's start; past the last, its end.
    #[inline]
    pub fn integral(&self, cursor: &mut Cursor, t: f64) -> f64 {
        // Most often `t` lies in the entry the cursor last read (a chip clock reads forwards, two places a
        // chip, and the replica's chips are as long as the reader's), whose copy the cursor holds.
        let e = &cursor.entry;
        if e.start <= t && t < e.end {
            return e.sum_before + (t - e.start) * e.value;
        }
        // Else, most often, in the next. Its slot needs no check of its index: an entry's interval and
        // integral hold whichever slot it sits in, and a slot not yet laid again holds an entry too old for
        // `t` (a reader reads where the entries kept are; the intervals tile, so one holds `t` at most).
        let index = cursor.index.wrapping_add(1);
        let e = &self.entries[index as usize & self.mask];
        if e.start <= t && t < e.end {
            *cursor = Cursor { index, entry: *e };
            return e.sum_before + (t - e.start) * e.value;
        }
        self.integral_from_ring(cursor, t)
    }

    fn integral_from_ring(&self, cursor: &mut Cursor, t: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let entry = |i: u64| &self.entries[i as usize & self.mask];
        let oldest = self.count.saturating_sub(self.entries.len() as u64);
        let mut i = cursor.index.clamp(oldest, self.count - 1);
        while i + 1 < self.count && entry(i + 1).start <= t {
            i += 1;
        }
        while i > oldest && entry(i).start > t {
            i -= 1;
        }
        let e = entry(i);
        *cursor = Cursor { index: i, entry: *e };
        e.sum_before + (t.clamp(e.start, e.end) - e.start) * e.value
    }

    /// A cursor at the newest entry, where a stage starting now begins to read.
    pub fn newest_cursor(&self) -> Cursor {
        Cursor { index: self.count.saturating_sub(1), entry: Entry::default() }
    }
}

/// A reader's place in a [`Replica`]: the entry it read last, and a copy of it, so that a read within it
/// need not look in the ring (an entry never changes once pushed). The index may be off by a multiple of
/// the ring's size (the next slot is read unchecked, [`Replica::integral`]); the walk through the ring
/// clamps it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Cursor {
    index: u64,
    /// Empty until the first read: no time lies in it.
    entry: Entry,
}

/// The samples less the replicas of the stages above, read by a stage's chip clock up to `limit` (where the
/// nearest stage above has read to).
#[derive(Debug)]
pub(crate) struct Residual<'w, 'a, S> {
    pub plain: Plain<'w, 'a>,
    pub uppers: &'w [S],
    /// This stage's place in each replica above.
    pub cursors: &'w mut [Cursor],
    pub limit: f64,
}

impl<S: AsRef<Replica>> Signal for Residual<'_, '_, S> {
    fn end(&self) -> f64 {
        self.limit
    }

    #[inline]
    fn running_sum(&mut self, t: f64) -> f64 {
        let mut sum = self.plain.running_sum(t);
        for (upper, cursor) in self.uppers.iter().zip(self.cursors.iter_mut()) {
            sum -= upper.as_ref().integral(cursor, t);
        }
        sum
    }
}

/// The residual of samples `from..to` (each sample less the replicas' integral over it), for the trace.
pub(crate) fn residual_samples<S: AsRef<Replica>>(
    window: &Window<'_>,
    uppers: &[S],
    cursors: &mut [Cursor],
    from: u64,
    to: u64,
    out: &mut Vec<f32>,
) {
    let mut signal = Residual { plain: Plain { window }, uppers, cursors, limit: f64::INFINITY };
    let mut before = signal.running_sum(from as f64);
    for n in from + 1..=to {
        let after = signal.running_sum(n as f64);
        out.push((after - before) as f32);
        before = after;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_finds_a_known_pattern_with_its_neighbours_and_droop_under_another_beacon() {
        // Chips of beacon 0x1234 at swing 0.8 on a mean of 0.1, each chip losing 3 % of the swing to each
        // neighbour, a droop of -0.05 times the 16-chip low-passed pattern, and a second "beacon" of random
        // chips at a quarter of the swing with noise.
        let truth = Model::new(0x1234, 0);
        let mut fit = Model::new(0x1234, 0);
        let mut rng = crate::sim::Rng::new(5);
        let level = |x: &[f64; REGRESSORS]| 0.1 + 0.8 * (0.94 * x[1] + 0.03 * x[2] + 0.03 * x[3]) - 0.05 * x[4];
        let expected = |i: usize| 0.8 * truth.x[i][1] - 0.05 * truth.x[i][4];
        let (mut worst, mut mean_error) = (0.0f64, [0.0; FRAME]);
        let frames = 400;
        for k in 0..frames * FRAME {
            let other = if rng.uniform() < 0.5 { 0.1 } else { -0.1 };
            fit.observe([level(&truth.x[k % FRAME]) + other + 0.01 * rng.gaussian()]);
            if k % FRAME == FRAME - 1 {
                fit.solve();
                if k > 20 * FRAME {
                    for (i, e) in mean_error.iter_mut().enumerate() {
                        let error = fit.value[i] - expected(i);
                        worst = worst.max(error.abs());
                        *e += error / (frames - 21) as f64;
                    }
                }
            }
        }
        // The replica is the unsmeared step (the three taps' sum: the smear moves a chip's area to its
        // neighbours) and the droop: within 1 % of the swing on average (-40 dB), and off by at most 4 % in any
        // one frame with the other
        // beacon at -12 dB averaged over eight frames.
        let bias = mean_error.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        assert!(bias < 0.8 * 0.008, "biased by {bias}");
        assert!(worst < 0.8 * 0.04, "worst chip off by {worst}");
        assert!((fit.beta[0] - 0.1).abs() < 0.01, "{:?}", fit.beta);
    }

    #[test]
    fn chips_averaged_in_one_run_or_one_by_one_fit_alike() {
        // The averaging goes a run of places at a time: over frames of averaging that start mid-frame, in
        // one call or a chip a call, the averages, the residual's power and the counts agree exactly.
        let mut rng = crate::sim::Rng::new(9);
        let values: Vec<f64> = (0..7 * FRAME + 23).map(|_| rng.gaussian()).collect();
        let (mut whole, mut one_by_one) = (Model::new(0x1234, 17), Model::new(0x1234, 17));
        whole.fitted[3] = 0.25;
        one_by_one.fitted[3] = 0.25;
        whole.observe(values.iter().copied());
        for &y in &values {
            one_by_one.observe([y]);
        }
        one_by_one.observe([]);
        assert_eq!(whole, one_by_one);
        assert_eq!((whole.observed, whole.frames, whole.observe_place), (values.len() as u64, 7.0, (17 + 23) % FRAME));
        assert!(whole.residual_power.is_some_and(|p| p > 0.5), "{:?}", whole.residual_power);
    }

    #[test]
    fn integrals_follow_the_entries_backwards_and_forwards() {
        let mut r = Replica::new(8);
        // One chip read before the lock sets the clock's period: the chips then end where it predicts.
        let mut chips = ChipRing::new(8);
        let first = Chip { start: 0.0, period: 10.0, value: 0.0 };
        chips.push(first);
        r.push(&first);
        r.start(0x1234, 1, &chips, 1);
        if let Some(m) = r.model.as_mut() {
            m.value[0] = 1.0;
            m.value[1] = 0.5;
        }
        r.push(&Chip { start: 10.0, period: 10.0, value: 0.0 });
        r.push(&Chip { start: 20.0, period: 10.0, value: 0.0 });
        let mut cursor = Cursor::default();
        assert!((r.integral(&mut cursor, 5.0)).abs() < 1e-12);
        assert!((r.integral(&mut cursor, 25.0) - 12.5).abs() < 1e-9);
        assert!((r.integral(&mut cursor, 15.0) - 5.0).abs() < 1e-9);
        assert!((r.integral(&mut cursor, 99.0) - 15.0).abs() < 1e-9, "past the end holds the last end");
    }
}
