//! `nrz-pattern` beacons: plain on-off keying of one `P`-bit pattern repeated forever.
//!
//! The production decoder reads soft chips with the chip clock, takes the mains flicker out of them
//! ([`super::flicker`], blind until a pattern locks and then aided by the decisions, since a repeating
//! pattern has spectral lines the blind fit would take for flicker), and decides each chip against a
//! baseline that follows the remaining slow wander (AC-coupling droop): an alpha-beta tracker of level and
//! slope whose input has the data removed by the decision itself, `r_k = y_k - (b_k + a (c_k - 1/2))`.
//!
//! The [`PatternTracker`] turns hard chips into detections, for this decoder and the paper's alike: a
//! pattern is reported once `3 P` chips hold three agreeing periods (FRAME.md, after the paper's Section VI),
//! then once a period while the periods keep agreeing.

use super::chips::{ACQUIRE, Chip, ChipClock, ChipRing, SampleRing, TRACK, feed};
use super::flicker::FlickerCanceller;
use super::manchester::q_function;
use super::report::{Detection, RateMeter};
use super::trace::ChipMark;
use crate::frame::{BeaconId, Pattern};

/// Misses in a row that end a lock.
const MAX_MISSES: u32 = 3;
/// The least margin over the swing a chip may have in the periods that make a lock.
const MIN_LOCK_MARGIN: f64 = 0.1;

/// Soft facts about one chip, for the tracker's detections.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct ChipInfo {
    pub start_s: f64,
    pub chip_rate_hz: f64,
    /// On-minus-off level around this chip.
    pub amplitude: f64,
    /// Probability this chip was decided right.
    pub reliability: f64,
    /// The chip's distance from the threshold over the swing: 0.5 for a clean chip, near 0 for a doubtful one.
    pub margin: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Lock {
    id: BeaconId,
    /// The chips of the last good period, in the order heard.
    chips: Vec<u8>,
    /// Chip index at which the next period ends.
    next_end: u64,
    misses: u32,
}

/// Finds and follows a repeating pattern in a stream of hard chips.
#[derive(Debug, Clone)]
pub(crate) struct PatternTracker {
    period: usize,
    history: Vec<u8>,
    info: Vec<ChipInfo>,
    count: u64,
    agree_run: usize,
    lock: Option<Lock>,
}

impl PatternTracker {
    pub fn new(period: usize) -> Self {
        let capacity = (4 * period).next_power_of_two();
        Self {
            period,
            history: vec![0; capacity],
            info: vec![ChipInfo::default(); capacity],
            count: 0,
            agree_run: 0,
            lock: None,
        }
    }

    fn chip(&self, k: u64) -> u8 {
        self.history[k as usize & (self.history.len() - 1)]
    }

    fn chip_info(&self, k: u64) -> ChipInfo {
        self.info[k as usize & (self.info.len() - 1)]
    }

    /// The last period's chips, oldest first, into `into`.
    fn last_period(&self, into: &mut Vec<u8>) {
        into.clear();
        let p = self.period as u64;
        into.extend((self.count - p..self.count).map(|k| self.chip(k)));
    }

    /// A detection for the period that ends with the newest chip.
    fn detection(&self, id: BeaconId, crc_ok: bool) -> Detection {
        let p = self.period as u64;
        let first = self.chip_info(self.count - p);
        let (mut amplitude, mut confidence, mut rate) = (0.0, 1.0, 0.0);
        for k in self.count - p..self.count {
            let info = self.chip_info(k);
            amplitude += info.amplitude;
            rate += info.chip_rate_hz;
            confidence *= info.reliability;
        }
        Detection {
            t_s: first.start_s,
            id,
            crc_ok,
            amplitude: amplitude / p as f64,
            confidence: if crc_ok { confidence } else { 0.0 },
            chip_rate_hz: rate / p as f64,
            under: 0,
        }
    }

    /// Takes one hard chip; `present` says whether a beacon's signal is there at all (a failed period is
    /// reported as bad only then).
    pub fn push(&mut self, chip: u8, info: ChipInfo, present: bool, scratch: &mut Vec<u8>, out: &mut Vec<Detection>) {
        let mask = self.history.len() - 1;
        self.history[self.count as usize & mask] = chip;
        self.info[self.count as usize & mask] = info;
        self.count += 1;
        let p = self.period as u64;
        if self.count > p {
            let k = self.count - 1;
            self.agree_run = if self.chip(k) == self.chip(k - p) { self.agree_run + 1 } else { 0 };
        }
        if let Some(lock) = &self.lock {
            if self.count != lock.next_end {
                return;
            }
            self.last_period(scratch);
            let id = lock.id;
            let mut lock = self.lock.take().unwrap_or_else(|| unreachable!());
            if *scratch == lock.chips {
                out.push(self.detection(id, true));
                lock.misses = 0;
            } else {
                if present {
                    out.push(self.detection(id, false));
                }
                lock.misses += 1;
            }
            lock.next_end += p;
            if lock.misses < MAX_MISSES {
                self.lock = Some(lock);
            }
            return;
        }
        if self.agree_run < 2 * self.period || !present {
            return;
        }
        // No doubtful chip in the three periods: a chip that a slow error pushes the same wrong way every
        // period would otherwise make a wrong pattern agree with itself.
        if (self.count - 3 * p..self.count).any(|k| self.chip_info(k).margin < MIN_LOCK_MARGIN) {
            return;
        }
        self.last_period(scratch);
        let Ok(pattern) = Pattern::from_chips(scratch) else {
            return;
        };
        let id = BeaconId::Pattern(pattern);
        // The three agreeing periods are three good frames.
        let mut detections = [self.detection(id, true), self.detection(id, true), self.detection(id, true)];
        let period_s = p as f64 / detections[2].chip_rate_hz.max(1e-9);
        detections[0].t_s -= 2.0 * period_s;
        detections[1].t_s -= period_s;
        out.extend_from_slice(&detections);
        self.lock = Some(Lock { id, chips: scratch.clone(), next_end: self.count + p, misses: 0 });
    }

    pub fn is_locked(&self) -> bool {
        self.lock.is_some()
    }
}

/// The streaming `nrz-pattern` decoder.
#[derive(Debug, Clone)]
pub struct NrzDecoder {
    sample_rate_hz: f64,
    chip_rate_hz: f64,
    pattern_bits: usize,
    inverted: bool,
    ring: SampleRing,
    clock: ChipClock,
    chips: ChipRing,
    baseline: Baseline,
    flicker: FlickerCanceller,
    tracker: PatternTracker,
    scratch: Vec<u8>,
    rate: RateMeter,
}

/// The decision threshold: an alpha-beta tracker of the baseline's level and slope, fed each chip's
/// baseline `u_k = y_k - a (c_k - 1/2)` (its soft value less its decided data), so the data does not pull the
/// threshold. The swing `a` is measured at transitions: the step between two chips decided apart, signed by
/// the decisions, to which a baseline's slope adds on rising steps what it takes on falling ones.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Baseline {
    level: f64,
    slope: f64,
    /// The last chip's soft value and decision.
    last: Option<(f64, u8)>,
    swing: f64,
    noise_power: f64,
}

impl Baseline {
    const ALPHA: f64 = 0.3;
    const BETA: f64 = 0.06;
    const GAMMA: f64 = 0.05;

    /// Decides one chip: 1 if above the predicted baseline. Returns the chip and its margin.
    fn decide(&mut self, y: f64) -> (u8, f64) {
        let Some((y_last, c_last)) = self.last else {
            *self = Self { level: y, last: Some((y, 0)), ..Self::default() };
            return (0, 0.0);
        };
        let predicted = self.level + self.slope;
        let chip = u8::from(y > predicted);
        let margin = (y - predicted).abs();
        let residual = y - self.swing * (f64::from(chip) - 0.5) - predicted;
        self.level = predicted + Self::ALPHA * residual;
        self.slope += Self::BETA * residual;
        if c_last != chip {
            let step = (y - y_last) * (f64::from(chip) - f64::from(c_last));
            self.swing += Self::GAMMA * (step - self.swing);
        }
        self.last = Some((y, chip));
        self.noise_power += Self::GAMMA * (residual * residual - self.noise_power);
        (chip, margin)
    }

    fn snr(&self) -> f64 {
        0.5 * self.swing / self.noise_power.sqrt().max(1e-30)
    }
}

impl NrzDecoder {
    pub fn new(sample_rate_hz: f64, chip_rate_hz: f64, pattern_bits: usize, inverted: bool) -> Self {
        let clock = ChipClock::new(sample_rate_hz / chip_rate_hz);
        let ring = SampleRing::new((clock.reach() * 4.0) as usize + 4096);
        Self {
            sample_rate_hz,
            chip_rate_hz,
            pattern_bits,
            inverted,
            ring,
            clock,
            chips: ChipRing::new(16),
            baseline: Baseline::default(),
            flicker: FlickerCanceller::new(sample_rate_hz),
            tracker: PatternTracker::new(pattern_bits),
            scratch: Vec::with_capacity(pattern_bits),
            rate: RateMeter::default(),
        }
    }

    pub fn reset(&mut self) {
        *self = Self::new(self.sample_rate_hz, self.chip_rate_hz, self.pattern_bits, self.inverted);
    }

    pub(crate) fn config(&self) -> super::ValidConfig {
        super::ValidConfig(super::DecoderConfig {
            mode: crate::frame::Mode::NrzPattern,
            chip_rate_hz: self.chip_rate_hz,
            pattern_bits: self.pattern_bits,
            inverted: self.inverted,
            ..super::DecoderConfig::new(self.sample_rate_hz)
        })
    }

    pub fn chip_rate_hz(&self) -> Option<f64> {
        self.rate.rate_hz()
    }

    pub fn push(&mut self, samples: &[f32], out: &mut Vec<Detection>) {
        self.push_observed(samples, out, |_, _| {});
    }

    /// As [`Self::push`], also appending every chip read to `chips` (with the decoder's own decision).
    pub fn push_traced(&mut self, samples: &[f32], out: &mut Vec<Detection>, chips: &mut Vec<ChipMark>) {
        let inverted = self.inverted;
        self.push_observed(samples, out, |chip, light| {
            chips.push(ChipMark {
                start_sample: chip.start,
                period_samples: chip.period,
                level: chip.value as f32,
                high: (light == 1) != inverted,
            });
        });
    }

    fn push_observed(&mut self, samples: &[f32], out: &mut Vec<Detection>, mut observe: impl FnMut(&Chip, u8)) {
        let Self { ring, clock, chips, baseline, flicker, tracker, scratch, sample_rate_hz, inverted, rate, .. } = self;
        let fs = *sample_rate_hz;
        let sign = if *inverted { -1.0 } else { 1.0 };
        feed(ring, clock, samples, |chip, clock| {
            chips.push(chip);
            // Blind until a pattern locks, then aided by the decisions.
            let aided = tracker.is_locked();
            let (hard, margin) = flicker.process_aided(sign * chip.value, chip.period, |cleaned| {
                let (hard, margin) = baseline.decide(cleaned);
                let data = if aided { baseline.swing * (f64::from(hard) - 0.5) } else { 0.0 };
                ((hard, margin), data)
            });
            observe(&chip, hard);
            let snr = baseline.snr();
            let info = ChipInfo {
                start_s: chip.start / fs,
                chip_rate_hz: fs / chip.period,
                amplitude: baseline.swing,
                reliability: 1.0 - q_function(margin / baseline.noise_power.sqrt().max(1e-30)),
                margin: margin / baseline.swing.max(1e-30),
            };
            let before = out.len();
            tracker.push(hard, info, snr > 1.5, scratch, out);
            for d in &out[before..] {
                rate.add(d);
            }
            clock.set_gains(if tracker.is_locked() { TRACK } else { ACQUIRE });
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracker_reports_after_three_agreeing_periods_then_each_period() {
        let pattern = Pattern::new(0x0f3a_9c55, 32).unwrap();
        let chips: Vec<u8> = pattern.chips().collect();
        let mut tracker = PatternTracker::new(32);
        let mut out = Vec::new();
        let mut scratch = Vec::new();
        let info = ChipInfo { start_s: 0.0, chip_rate_hz: 4000.0, amplitude: 0.1, reliability: 1.0, margin: 0.5 };
        // Start mid-pattern, as a receiver does.
        let stream: Vec<u8> = chips.iter().cycle().skip(7).take(32 * 5).copied().collect();
        for (i, &c) in stream.iter().enumerate() {
            tracker.push(c, info, true, &mut scratch, &mut out);
            if i + 1 < 3 * 32 {
                assert!(out.is_empty(), "reported after {} chips", i + 1);
            }
        }
        assert_eq!(out.len(), 5);
        assert!(out.iter().all(|d| d.crc_ok && d.id == BeaconId::Pattern(pattern)));
        assert_eq!(out[0].id.to_string(), "p:0f3a9c55");
    }

    #[test]
    fn random_chips_never_make_a_pattern() {
        let mut rng = crate::sim::Rng::new(5);
        let mut tracker = PatternTracker::new(8);
        let mut out = Vec::new();
        let mut scratch = Vec::new();
        for _ in 0..100_000 {
            let c = u8::from(rng.uniform() < 0.5);
            tracker.push(c, ChipInfo { margin: 0.5, ..ChipInfo::default() }, true, &mut scratch, &mut out);
        }
        // Three agreeing periods of 8 random chips: 2^-16 a position, so about 1.5 chance hits in 1e5
        // chips; each would be a single lock. Far fewer than the 12,500 periods heard.
        assert!(out.len() < 40, "{} detections from noise", out.len());
    }
}
