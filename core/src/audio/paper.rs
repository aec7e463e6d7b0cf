//! The paper's decoder (Liu et al., Section IV), exactly, kept as the baseline every figure compares to.
//!
//! 1. Global binarization: a sample is 1 when above the mean of the whole capture.
//! 2. Unit length `Lu = Fs / Fm`, rounded to whole samples.
//! 3. For each start point `n` in `0..Lu`, cut the binary signal into intervals of `Lu` from `n`; with
//!    `S_o^n(i)` the number of ones in interval `i`, the start point is `n^ = argmax_n sum_i |S_o^n(i) - Lu/2|`
//!    (Eq. 2), counted with a prefix sum of the binary signal, one pass for all start points.
//! 4. Each interval of the chosen start point is a chip: 1 when `S_o > Lu/2` (majority vote).
//!
//! The chips are then read as FRAME.md frames: `manchester` by sync and CRC (both polarities are tried, as
//! FRAME.md requires of every Manchester receiver), `nrz-pattern` by three agreeing periods.

use super::nrz::{ChipInfo, PatternTracker};
use super::report::Detection;
use super::{Report, ValidConfig, build_report};
use crate::frame::{BeaconId, MANCHESTER_FRAME_BITS, MANCHESTER_FRAME_CHIPS, Mode, SYNC_CHIPS, check_frame_word};

/// Errors of the paper's decoder.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PaperError {
    #[error("the paper's decoder reads chips, and tone beacons have none: use the robust decoder")]
    ToneUnsupported,
}

/// The intermediate results, for a debugger to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperTrace {
    pub threshold: f64,
    pub unit_samples: usize,
    /// Eq. 2's sum for each start point.
    pub scores: Vec<f64>,
    pub start: usize,
    pub chips: Vec<u8>,
}

/// The paper's decoder: a whole capture at once.
#[derive(Debug, Clone)]
pub struct PaperDecoder {
    config: ValidConfig,
}

impl PaperDecoder {
    pub fn new(config: &ValidConfig) -> Result<Self, PaperError> {
        if config.get().mode == Mode::Tone {
            return Err(PaperError::ToneUnsupported);
        }
        Ok(Self { config: *config })
    }

    /// Steps 1 to 4: the chips.
    pub fn trace(&self, samples: &[f32]) -> PaperTrace {
        let c = self.config.get();
        let unit = (c.sample_rate_hz / c.chip_rate_hz).round().max(1.0) as usize;
        let threshold = if samples.is_empty() {
            0.0
        } else {
            samples.iter().map(|&x| f64::from(x)).sum::<f64>() / samples.len() as f64
        };
        let mut ones_before = Vec::with_capacity(samples.len() + 1);
        ones_before.push(0u32);
        let mut acc = 0u32;
        for &x in samples {
            acc += u32::from(f64::from(x) > threshold);
            ones_before.push(acc);
        }
        let ones = |from: usize| ones_before[from + unit] - ones_before[from];
        let half = unit as f64 / 2.0;
        // Eq. 2 for every start point in one pass: interval i of start point n begins at n + i Lu, so each
        // position belongs to the start point it is congruent to.
        let mut scores = vec![0.0f64; unit];
        let twice_half = unit as i64; // |S - Lu/2| = |2S - Lu| / 2, in integers
        let mut sums = vec![0i64; unit];
        if samples.len() >= unit {
            let mut n = 0;
            for from in 0..=samples.len() - unit {
                sums[n] += (2 * i64::from(ones(from)) - twice_half).abs();
                n = if n + 1 == unit { 0 } else { n + 1 };
            }
        }
        for (score, sum) in scores.iter_mut().zip(&sums) {
            *score = *sum as f64 / 2.0;
        }
        let start =
            scores.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0))).map_or(0, |(n, _)| n);
        let count = samples.len().saturating_sub(start) / unit;
        let chips = (0..count).map(|k| u8::from(f64::from(ones(start + k * unit)) > half)).collect();
        PaperTrace { threshold, unit_samples: unit, scores, start, chips }
    }

    pub fn decode(&self, samples: &[f32]) -> Report {
        let trace = self.trace(samples);
        let c = self.config.get();
        let chip_time = |k: usize| (trace.start + k * trace.unit_samples) as f64 / c.sample_rate_hz;
        // On-minus-off level of the chips from `k` for `len` chips: mean of the "on" samples less the "off".
        let level = |k: usize, len: usize, inverted: bool| {
            let (mut sum, mut count) = ([0.0f64; 2], [0usize; 2]);
            for chip in k..k + len {
                let on = usize::from((trace.chips[chip] == 1) != inverted);
                let from = trace.start + chip * trace.unit_samples;
                for &x in &samples[from..from + trace.unit_samples] {
                    sum[on] += f64::from(x);
                    count[on] += 1;
                }
            }
            let mean = |i: usize| sum[i] / count[i].max(1) as f64;
            (mean(1) - mean(0)).abs()
        };
        let rate = c.sample_rate_hz / trace.unit_samples as f64;
        let detections = match c.mode {
            Mode::NrzPattern => {
                let mut tracker = PatternTracker::new(c.pattern_bits);
                let (mut out, mut scratch) = (Vec::new(), Vec::new());
                for (k, &chip) in trace.chips.iter().enumerate() {
                    let chip = chip ^ u8::from(c.inverted);
                    let info = ChipInfo {
                        start_s: chip_time(k),
                        chip_rate_hz: rate,
                        amplitude: 0.0,
                        reliability: 1.0,
                        margin: 0.5,
                    };
                    tracker.push(chip, info, true, &mut scratch, &mut out);
                }
                for d in &mut out {
                    let k = ((d.t_s * c.sample_rate_hz) as usize).saturating_sub(trace.start) / trace.unit_samples;
                    let k = k.min(trace.chips.len().saturating_sub(c.pattern_bits));
                    d.amplitude = level(k, c.pattern_bits.min(trace.chips.len() - k), false);
                }
                out
            }
            _ => {
                let normal = manchester_frames(&trace.chips, false);
                let inverted = manchester_frames(&trace.chips, true);
                let (frames, inv) =
                    if count_good(&inverted) > count_good(&normal) { (inverted, true) } else { (normal, false) };
                frames
                    .into_iter()
                    .map(|(k, id, ok)| Detection {
                        t_s: chip_time(k),
                        id: BeaconId::Manchester(id),
                        crc_ok: ok,
                        amplitude: level(k, MANCHESTER_FRAME_CHIPS, inv),
                        confidence: if ok { 1.0 } else { 0.0 },
                        chip_rate_hz: rate,
                        under: 0,
                    })
                    .collect()
            }
        };
        build_report(&self.config, samples.len(), "paper", None, detections)
    }
}

fn count_good(frames: &[(usize, u16, bool)]) -> usize {
    frames.iter().filter(|f| f.2).count()
}

/// Every sync in hard chips read as a frame: `(first chip, ID, CRC ok)`. A frame that fails names the last
/// good ID before it (none before the first good frame is reported).
fn manchester_frames(chips: &[u8], inverted: bool) -> Vec<(usize, u16, bool)> {
    let c = |k: usize| chips[k] ^ u8::from(inverted);
    let mut frames = Vec::new();
    let mut last_good = None;
    let mut k = 0;
    while k + MANCHESTER_FRAME_CHIPS <= chips.len() {
        if (0..6).any(|i| c(k + i) != SYNC_CHIPS[i]) {
            k += 1;
            continue;
        }
        let mut word = 0u32;
        let mut valid = true;
        for m in 0..MANCHESTER_FRAME_BITS {
            let (a, b) = (c(k + 6 + 2 * m), c(k + 7 + 2 * m));
            valid &= a != b;
            word = (word << 1) | u32::from(b);
        }
        match check_frame_word(word).filter(|_| valid) {
            Some(id) => {
                frames.push((k, id, true));
                last_good = Some(id);
                k += MANCHESTER_FRAME_CHIPS;
            }
            None => {
                if let Some(id) = last_good {
                    frames.push((k, id, false));
                }
                k += 1;
            }
        }
    }
    frames
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::DecoderConfig;
    use crate::sim::{AudioScenario, Beacon};

    #[test]
    fn start_point_score_peaks_at_the_chip_boundary() {
        // 12 samples a chip, the first chip boundary 5 samples in: Eq. 2 is largest at n = 5.
        let mut s = AudioScenario::new(Beacon { start_chip: 7.0 / 12.0, ..Beacon::new("0x1234".parse().unwrap()) });
        s.snr_db = None;
        s.seconds = 0.1;
        let x = s.render();
        let config = DecoderConfig::new(48_000.0).check().unwrap();
        let trace = PaperDecoder::new(&config).unwrap().trace(&x);
        assert_eq!(trace.unit_samples, 12);
        assert_eq!(trace.start, 5);
        let report = PaperDecoder::new(&config).unwrap().decode(&x);
        assert_eq!(report.beacons.len(), 1);
        assert_eq!(report.beacons[0].id.to_string(), "0x1234");
        assert!(report.beacons[0].frames_ok >= 6);
    }
}
