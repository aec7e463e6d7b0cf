//! The production decoder of `manchester` beacons: streaming, one pass, allocation-free after construction.
//!
//! Samples become soft chips through the chip clock ([`super::chips`]). Frames are read from the chips:
//!
//! - Bits: for data bit `m` with chips `(c0, c1)`, `d_m = y_c0 - y_c1` (positive for bit 0 in normal
//!   polarity). Its pair sum `s_m = y_c0 + y_c1` holds no data (every Manchester bit has one chip on and one
//!   off), only twice the baseline, so the baseline's slope under the bit is `(s_{m+1} - s_{m-1}) / 8` a chip
//!   and `d_m + slope` is free of any baseline that is quadratic over three bits: mains flicker 20 dB above
//!   the beacon and AC-coupling droop leave only third-order residue. The first and last bits take their
//!   outer neighbour from the sync chips around the frame (`0 0` before, the next frame's `1 1` after), less
//!   their known data.
//! - Noise: the third difference `r_m = s_{m-1} - 3 s_m + 3 s_{m+1} - s_{m+2}` is data-free too and blind to
//!   a baseline curved like flicker; `sigma_d^2 = mean(r^2) / 20` estimates the noise on `d_m` (chip noise
//!   `sigma_c`: `var s = 2 sigma_c^2`, `var r = 20 var s`, `var d = 2 sigma_c^2`). Confidence is
//!   `prod_m (1 - Q(|d_m| / sigma_d))`.
//! - Sync: the six sync chips, less the baseline drawn by the cubic through the two bits before the frame
//!   and the first two bits, against `+1 +1 +1 -1 -1 -1`; its sign gives the polarity.
//!
//! A frame counts only by its CRC. Searching, the decoder tries every chip position; a frame that passes is
//! held until the next frame, 54 chips on, passes with the same ID, and only then are both reported, as is a
//! frame of another ID while locked (noise passes one CRC in 256, two in a row at the right spacing with the
//! same ID practically never). Locked, it reads every 54 chips; a frame that fails while the beacon is still there is reported as bad, and three
//! misses in a row return it to searching.

use super::chips::{ACQUIRE, Chip, ChipClock, ChipRing, SampleRing, TRACK, feed};
use super::flicker::FlickerCanceller;
use super::report::{Detection, RateMeter};
use super::trace::{ChipMark, ChipSlicer};
use crate::frame::{BeaconId, MANCHESTER_FRAME_BITS, MANCHESTER_FRAME_CHIPS, check_frame_word};

const FRAME: u64 = MANCHESTER_FRAME_CHIPS as u64;
/// Chips before the frame that its reading uses (the last two bits of the previous frame).
const LEAD: u64 = 4;
/// Chips after the frame that its reading uses (the first two sync chips of the next frame).
const TRAIL: u64 = 2;
/// A frame needs this bit SNR (`mean |d| / sigma_d`) to be taken while searching.
const ACQUIRE_MIN_SNR: f64 = 2.0;
/// While searching, every bit's `|d_m|` must reach this share of the frame's mean.
const ACQUIRE_MIN_BIT: f64 = 0.3;
/// Misses in a row that end a lock.
const MAX_MISSES: u32 = 3;

/// What reading 54 chips as a frame gave.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FrameRead {
    /// The decoded ID if the CRC matched and the ID is not reserved.
    id: Option<u16>,
    /// Sync correlation over `3 a`: near +1 or -1 (inverted) for a real frame.
    sync: f64,
    /// Mean `|d_m|`: the on-minus-off level.
    amplitude: f64,
    /// Noise on `d_m`.
    sigma: f64,
    confidence: f64,
    /// The weakest bit, `min |d_m|` over the mean: near 1 for a frame read in the right place, near 0 for
    /// one read a chip off (half its "bits" then straddle two real ones and hold equal chips).
    weakest: f64,
}

impl FrameRead {
    fn snr(&self) -> f64 {
        self.amplitude / self.sigma.max(1e-30)
    }

    /// Whether the chips look like a frame of a beacon of about `amplitude`, readable or not.
    fn is_present(&self, amplitude: f64) -> bool {
        self.sync.abs() > 0.4 && self.amplitude > 0.4 * amplitude && self.snr() > 1.0
    }
}

/// Reads the frame whose first sync chip is chip `j` (chips `j - LEAD .. j + 54 + TRAIL` must be in the
/// ring).
fn read_frame(chips: &ChipRing, j: u64) -> FrameRead {
    let y = |k: u64| chips.value(k);
    let mut d = [0.0f64; MANCHESTER_FRAME_BITS];
    let mut s = [0.0f64; MANCHESTER_FRAME_BITS];
    for m in 0..MANCHESTER_FRAME_BITS {
        let c0 = j + 6 + 2 * m as u64;
        d[m] = y(c0) - y(c0 + 1);
        s[m] = y(c0) + y(c0 + 1);
    }
    let last = MANCHESTER_FRAME_BITS - 1;
    let mut corrected = [0.0f64; MANCHESTER_FRAME_BITS];
    for m in 1..last {
        corrected[m] = d[m] + (s[m + 1] - s[m - 1]) / 8.0;
    }
    let interior_amplitude = corrected[1..last].iter().map(|v| v.abs()).sum::<f64>() / (last - 1) as f64;
    let z = sync_chips(chips, j);
    let sync_sum = z[0] + z[1] + z[2] - z[3] - z[4] - z[5];
    // The edge bits' slopes reach into the sync chips around the frame, whose data is known: the last two
    // sync chips are off (`0 0`), the next frame's first two on (`1 1`).
    let polarity = if sync_sum < 0.0 { -1.0 } else { 1.0 };
    let sync_before = y(j + 4) + y(j + 5) + polarity * interior_amplitude;
    let sync_after = y(j + FRAME) + y(j + FRAME + 1) - polarity * interior_amplitude;
    corrected[0] = d[0] + (s[1] - sync_before) / 8.0;
    corrected[last] = d[last] + (sync_after - s[last - 1]) / 8.0;
    let residual_power =
        (1..last - 1).map(|m| (s[m - 1] - 3.0 * s[m] + 3.0 * s[m + 1] - s[m + 2]).powi(2)).sum::<f64>()
            / (last - 2) as f64;
    let sigma = (residual_power / 20.0).sqrt();
    let amplitude = corrected.iter().map(|v| v.abs()).sum::<f64>() / MANCHESTER_FRAME_BITS as f64;
    let sync = sync_sum / (3.0 * amplitude).max(1e-30);

    let inverted = sync < 0.0;
    let mut word = 0u32;
    let mut confidence = 1.0;
    for &v in &corrected {
        let bit = (v < 0.0) != inverted;
        word = (word << 1) | u32::from(bit);
        confidence *= 1.0 - q_function(v.abs() / sigma.max(1e-30));
    }
    let weakest = corrected.iter().map(|v| v.abs()).fold(f64::INFINITY, f64::min) / amplitude.max(1e-30);
    FrameRead { id: check_frame_word(word), sync, amplitude, sigma, confidence, weakest }
}

/// Lagrange weights of the cubic through bit centres `-3, -1, 7, 9` (chips from the sync's start),
/// evaluated at the six sync chips' centres `0.5 .. 5.5`.
const SYNC_BASELINE_WEIGHTS: [[f64; 4]; 6] = {
    const NODES: [f64; 4] = [-3.0, -1.0, 7.0, 9.0];
    let mut w = [[0.0; 4]; 6];
    let mut i = 0;
    while i < 6 {
        let u = i as f64 + 0.5;
        let mut n = 0;
        while n < 4 {
            let mut p = 1.0;
            let mut m = 0;
            while m < 4 {
                if m != n {
                    p *= (u - NODES[m]) / (NODES[n] - NODES[m]);
                }
                m += 1;
            }
            w[i][n] = p;
            n += 1;
        }
        i += 1;
    }
    w
};

/// The six sync chips of the frame at `j`, less the baseline under them.
fn sync_chips(chips: &ChipRing, j: u64) -> [f64; 6] {
    let pair = |k: u64| 0.5 * (chips.value(k) + chips.value(k + 1));
    let nodes = [pair(j - 4), pair(j - 2), pair(j + 6), pair(j + 8)];
    let mut z = [0.0; 6];
    for (i, (z, w)) in z.iter_mut().zip(&SYNC_BASELINE_WEIGHTS).enumerate() {
        let baseline: f64 = w.iter().zip(&nodes).map(|(w, b)| w * b).sum();
        *z = chips.value(j + i as u64) - baseline;
    }
    z
}

/// The tail probability of the standard normal, `Q(x) = erfc(x / sqrt 2) / 2`, for `x >= 0`
/// (Abramowitz and Stegun 7.1.26, absolute error below 1.5e-7).
pub fn q_function(x: f64) -> f64 {
    if x > 8.5 {
        return 0.0; // below 1e-17: nothing a probability of success can show
    }
    let z = x / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    0.5 * poly * (-z * z).exp()
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// Trying every chip position.
    Search,
    /// One good frame at `next - 54`, waiting for the next to confirm it.
    Candidate { next: u64, id: u16, first: Detection },
    /// Reading every 54 chips.
    Locked { next: u64, id: u16, amplitude: f64, misses: u32 },
}

/// The streaming Manchester decoder.
#[derive(Debug, Clone)]
pub struct ManchesterDecoder {
    sample_rate_hz: f64,
    chip_rate_hz: f64,
    ring: SampleRing,
    clock: ChipClock,
    chips: ChipRing,
    flicker: FlickerCanceller,
    state: State,
    rate: RateMeter,
    slicer: ChipSlicer,
}

impl ManchesterDecoder {
    pub fn new(sample_rate_hz: f64, chip_rate_hz: f64) -> Self {
        let samples_per_chip = sample_rate_hz / chip_rate_hz;
        let clock = ChipClock::new(samples_per_chip);
        let ring = SampleRing::new((clock.reach() * 4.0) as usize + 4096);
        Self {
            sample_rate_hz,
            chip_rate_hz,
            ring,
            clock,
            chips: ChipRing::new(2 * MANCHESTER_FRAME_CHIPS + 16),
            flicker: FlickerCanceller::new(sample_rate_hz),
            state: State::Search,
            rate: RateMeter::default(),
            slicer: ChipSlicer::default(),
        }
    }

    /// Forgets everything heard, as if new.
    pub fn reset(&mut self) {
        *self = Self::new(self.sample_rate_hz, self.chip_rate_hz);
    }

    pub(crate) fn config(&self) -> super::ValidConfig {
        super::ValidConfig(super::DecoderConfig {
            chip_rate_hz: self.chip_rate_hz,
            ..super::DecoderConfig::new(self.sample_rate_hz)
        })
    }

    /// The chip rate measured over the good frames so far.
    pub fn chip_rate_hz(&self) -> Option<f64> {
        self.rate.rate_hz()
    }

    /// Decodes more samples; detections are appended to `out` in time order.
    pub fn push(&mut self, samples: &[f32], out: &mut Vec<Detection>) {
        self.push_observed(samples, out, |_| {});
    }

    /// As [`Self::push`], also appending every chip read to `chips`.
    pub fn push_traced(&mut self, samples: &[f32], out: &mut Vec<Detection>, chips: &mut Vec<ChipMark>) {
        let mut slicer = self.slicer;
        self.push_observed(samples, out, |chip| {
            let high = slicer.slice(chip.value);
            chips.push(ChipMark {
                start_sample: chip.start,
                period_samples: chip.period,
                level: chip.value as f32,
                high,
            });
        });
        self.slicer = slicer;
    }

    fn push_observed(&mut self, samples: &[f32], out: &mut Vec<Detection>, mut observe: impl FnMut(&Chip)) {
        let Self { ring, clock, chips, flicker, state, sample_rate_hz, rate, .. } = self;
        let fs = *sample_rate_hz;
        feed(ring, clock, samples, |chip, clock| {
            let chip = Chip { value: flicker.process(chip.value, chip.period), ..chip };
            observe(&chip);
            chips.push(chip);
            let count = chips.count();
            if count < LEAD + FRAME + TRAIL {
                return;
            }
            let j = count - FRAME - TRAIL; // the frame whose reading this chip completes
            step(state, chips, j, fs, clock, out, rate);
        });
    }
}

fn detection(chips: &ChipRing, j: u64, id: u16, read: &FrameRead, fs: f64, crc_ok: bool) -> Detection {
    let start: &Chip = chips.get(j);
    let end = chips.get(j + FRAME - 1);
    let period = (end.start + end.period - start.start) / FRAME as f64;
    Detection {
        t_s: start.start / fs,
        id: BeaconId::Manchester(id),
        crc_ok,
        amplitude: read.amplitude,
        confidence: if crc_ok { read.confidence } else { 0.0 },
        chip_rate_hz: fs / period,
    }
}

fn step(
    state: &mut State,
    chips: &ChipRing,
    j: u64,
    fs: f64,
    clock: &mut ChipClock,
    out: &mut Vec<Detection>,
    rate: &mut RateMeter,
) {
    let mut good = |d: Detection, out: &mut Vec<Detection>| {
        rate.add(&d);
        out.push(d);
    };
    match *state {
        State::Search => {
            // Cheap gate first: the six sync chips, less their baseline, must show a run of three and
            // three: every one of the first three above every one of the last three (or, inverted, below).
            let z = sync_chips(chips, j);
            let (lo_first, hi_first) = (z[0].min(z[1]).min(z[2]), z[0].max(z[1]).max(z[2]));
            let (lo_last, hi_last) = (z[3].min(z[4]).min(z[5]), z[3].max(z[4]).max(z[5]));
            if lo_first <= hi_last && hi_first >= lo_last {
                return;
            }
            let read = read_frame(chips, j);
            if let Some(id) = read.id {
                // A beacon repeats one frame: a reading a chip off repeats the same wrong word, which passes the
                // CRC once in 256 beacons; every bit must be clearly Manchester to be taken.
                if read.sync.abs() > 0.6 && read.snr() > ACQUIRE_MIN_SNR && read.weakest > ACQUIRE_MIN_BIT {
                    let first = detection(chips, j, id, &read, fs, true);
                    *state = State::Candidate { next: j + FRAME, id, first };
                }
            }
        }
        State::Candidate { next, id, first } => {
            if j < next {
                return;
            }
            let read = read_frame(chips, j);
            if read.id == Some(id) {
                good(first, out);
                good(detection(chips, j, id, &read, fs, true), out);
                clock.set_gains(TRACK);
                *state = State::Locked { next: j + FRAME, id, amplitude: read.amplitude, misses: 0 };
            } else {
                *state = State::Search;
                step(state, chips, j, fs, clock, out, rate);
            }
        }
        State::Locked { next, id, amplitude, misses } => {
            if j < next {
                return;
            }
            let read = read_frame(chips, j);
            if read.id == Some(id) {
                good(detection(chips, j, id, &read, fs, true), out);
                let amplitude = amplitude + 0.1 * (read.amplitude - amplitude);
                *state = State::Locked { next: j + FRAME, id, amplitude, misses: 0 };
                return;
            }
            if let Some(new_id) = read.id {
                // Another beacon, or a misread that passed the CRC: like any first frame, it counts only once
                // the next frame confirms it.
                let first = detection(chips, j, new_id, &read, fs, true);
                clock.set_gains(ACQUIRE);
                *state = State::Candidate { next: j + FRAME, id: new_id, first };
                return;
            }
            if read.is_present(amplitude) {
                out.push(detection(chips, j, id, &read, fs, false));
            }
            if misses + 1 >= MAX_MISSES {
                clock.set_gains(ACQUIRE);
                *state = State::Search;
            } else {
                *state = State::Locked { next: j + FRAME, id, amplitude, misses: misses + 1 };
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn q_function_matches_known_values() {
        for (x, q) in [(0.0, 0.5), (1.0, 0.158_655_25), (2.0, 0.022_750_13), (3.0, 0.001_349_898)] {
            assert!((q_function(x) - q).abs() < 2e-7, "Q({x})");
        }
    }
}
