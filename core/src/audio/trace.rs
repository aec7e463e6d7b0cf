//! What the production decoder saw, for a debugger to draw: every chip the chip clock read, and each frame
//! laid out as its bits over those chips.
//!
//! A chip's decision here is the display's, not the decoder's (a Manchester bit is read from the difference
//! of its two chips, never from sliced chips): a chip is `high` when its mean sits above the mid-level of a
//! slicer that follows the levels of high and low chips, `mid = (hi + lo) / 2`, each an exponential mean over
//! about 16 chips of its side. "High" is in the samples' sense; an inverting amplifier makes high mean dark.

use super::report::Detection;
use crate::frame::{BeaconId, MANCHESTER_FRAME_BITS, MANCHESTER_FRAME_CHIPS, frame_word};

/// One chip as the chip clock read it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ChipMark {
    /// Start of the chip, samples from the decoder's first sample.
    pub start_sample: f64,
    pub period_samples: f64,
    /// Mean over the chip after the flicker canceller, full-scale units.
    pub level: f32,
    pub high: bool,
}

impl ChipMark {
    pub fn end_sample(&self) -> f64 {
        self.start_sample + self.period_samples
    }
}

/// The display's chip slicer (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct ChipSlicer {
    levels: Option<(f64, f64)>,
}

impl ChipSlicer {
    const GAIN: f64 = 1.0 / 16.0;

    pub fn slice(&mut self, level: f64) -> bool {
        let (mut hi, mut lo) = self.levels.unwrap_or((level, level));
        let high = level > 0.5 * (hi + lo);
        if high {
            hi += Self::GAIN * (level - hi);
        } else {
            lo += Self::GAIN * (level - lo);
        }
        self.levels = Some((hi.max(lo), hi.min(lo)));
        high
    }
}

/// One data bit (a Manchester bit's two chips, or one NRZ chip) of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BitMark {
    pub start_sample: f64,
    pub end_sample: f64,
    pub bit: bool,
}

/// One detected frame, laid over the chips it was read from.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMark {
    pub start_sample: f64,
    pub end_sample: f64,
    pub id: BeaconId,
    pub crc_ok: bool,
    /// The data bits: for a good Manchester frame the word the CRC accepted; otherwise the bits as the
    /// display's slicer reads the chips (empty for `tone`, which has none).
    pub bits: Vec<BitMark>,
}

impl FrameMark {
    /// The bits as text, `0` and `1`, a space every eight.
    pub fn bits_text(&self) -> String {
        let mut text = String::with_capacity(self.bits.len() * 9 / 8 + 1);
        for (i, b) in self.bits.iter().enumerate() {
            if i > 0 && i % 8 == 0 {
                text.push(' ');
            }
            text.push(if b.bit { '1' } else { '0' });
        }
        text
    }
}

/// Lays each detection over the chips (sorted by start, as the decoder read them): its span and its bits.
/// `chips_per_frame` is 54 for `manchester`, the pattern length for `nrz-pattern`; detections of `tone`
/// span `tone_frame_samples` and have no bits. Detections whose chips are not all in `chips` are skipped.
pub fn frame_marks(
    chips: &[ChipMark],
    detections: &[Detection],
    sample_rate_hz: f64,
    pattern_bits: usize,
    tone_frame_samples: f64,
) -> Vec<FrameMark> {
    let mut marks = Vec::with_capacity(detections.len());
    for d in detections {
        let start = d.t_s * sample_rate_hz;
        let frame_chips = match d.id {
            BeaconId::Manchester(_) => MANCHESTER_FRAME_CHIPS,
            BeaconId::Pattern(_) => pattern_bits,
            BeaconId::Tone(_) => {
                marks.push(FrameMark {
                    start_sample: start,
                    end_sample: start + tone_frame_samples,
                    id: d.id,
                    crc_ok: d.crc_ok,
                    bits: Vec::new(),
                });
                continue;
            }
        };
        let i = chips.partition_point(|c| c.start_sample < start - 0.5);
        let Some(frame) = chips.get(i..i + frame_chips) else { continue };
        if (frame[0].start_sample - start).abs() > 0.5 * frame[0].period_samples {
            continue;
        }
        let bits = match d.id {
            BeaconId::Manchester(id) => manchester_bits(frame, id, d.crc_ok),
            _ => frame
                .iter()
                .map(|c| BitMark { start_sample: c.start_sample, end_sample: c.end_sample(), bit: c.high })
                .collect(),
        };
        marks.push(FrameMark {
            start_sample: frame[0].start_sample,
            end_sample: frame[frame_chips - 1].end_sample(),
            id: d.id,
            crc_ok: d.crc_ok,
            bits,
        });
    }
    marks
}

fn manchester_bits(frame: &[ChipMark], id: u16, crc_ok: bool) -> Vec<BitMark> {
    // Normal polarity: the sync's first three chips high. Bit 0 is chips `1 0`, bit 1 is `0 1`.
    let normal = frame[..3].iter().filter(|c| c.high).count() >= frame[3..6].iter().filter(|c| c.high).count();
    let word = frame_word(id);
    (0..MANCHESTER_FRAME_BITS)
        .map(|m| {
            let (c0, c1) = (&frame[6 + 2 * m], &frame[7 + 2 * m]);
            let bit = if crc_ok { (word >> (MANCHESTER_FRAME_BITS - 1 - m)) & 1 == 1 } else { c0.high != normal };
            BitMark { start_sample: c0.start_sample, end_sample: c1.end_sample(), bit }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::{DecoderConfig, RobustDecoder};
    use crate::frame::Mode;
    use crate::sim::{AudioScenario, Beacon};

    fn traced(scenario: &AudioScenario, mode: Mode) -> (Vec<ChipMark>, Vec<Detection>) {
        let signal = scenario.render();
        let config = DecoderConfig { mode, ..DecoderConfig::new(scenario.sample_rate_hz) }.check().unwrap();
        let mut decoder = RobustDecoder::new(&config);
        let (mut chips, mut detections) = (Vec::new(), Vec::new());
        for part in signal.chunks(1000) {
            decoder.push_traced(part, &mut detections, &mut chips);
        }
        (chips, detections)
    }

    #[test]
    fn chips_tile_the_signal_at_the_beacon_rate() {
        let mut beacon = Beacon::new("0x1234".parse().unwrap());
        beacon.clock_ppm = 15_000.0;
        let scenario = AudioScenario { seconds: 1.0, ..AudioScenario::new(beacon.clone()) };
        let (chips, _) = traced(&scenario, Mode::Manchester);
        // The clock reads about one chip per true chip period (4060 over the second), each starting where
        // the one before ended.
        let expected = beacon.true_chip_rate_hz();
        assert!((chips.len() as f64 - expected).abs() < 0.01 * expected, "{} chips", chips.len());
        for w in chips.windows(2) {
            assert!((w[1].start_sample - w[0].end_sample()).abs() < 1e-6);
        }
    }

    #[test]
    fn good_manchester_frames_show_their_word_and_slice_to_it() {
        let id = 0x1234;
        let scenario = AudioScenario { seconds: 1.0, ..AudioScenario::new(Beacon::new(BeaconId::Manchester(id))) };
        let (chips, detections) = traced(&scenario, Mode::Manchester);
        let marks = frame_marks(&chips, &detections, 48_000.0, 32, 0.0);
        assert!(marks.len() > 50, "{} frames", marks.len());
        let word = frame_word(id);
        let expected: String = (0..24).map(|m| if (word >> (23 - m)) & 1 == 1 { '1' } else { '0' }).collect();
        for mark in &marks {
            assert!(mark.crc_ok);
            assert_eq!(mark.bits_text().replace(' ', ""), expected);
            let span = mark.end_sample - mark.start_sample;
            assert!((span - 54.0 * 12.0).abs() < 0.05 * span, "span {span}");
        }
        // At 20 dB the slicer reads the same bits from the chips: re-read them as if the frames had failed.
        let sliced: Vec<_> = detections.iter().map(|d| Detection { crc_ok: false, ..*d }).collect();
        let wrong = frame_marks(&chips, &sliced, 48_000.0, 32, 0.0)
            .iter()
            .filter(|m| m.bits_text().replace(' ', "") != expected)
            .count();
        assert!(wrong <= 1, "{wrong} frames sliced wrong");
    }

    #[test]
    fn nrz_frames_hold_the_pattern() {
        let id: BeaconId = "p:0f3a9c55".parse().unwrap();
        let scenario = AudioScenario { seconds: 1.0, ..AudioScenario::new(Beacon::new(id)) };
        let (chips, detections) = traced(&scenario, Mode::NrzPattern);
        let marks = frame_marks(&chips, &detections, 48_000.0, 32, 0.0);
        assert!(marks.len() > 50, "{} frames", marks.len());
        let pattern: String = Beacon::new(id).period_chips().iter().map(|&c| if c == 1 { '1' } else { '0' }).collect();
        for mark in &marks {
            let bits = mark.bits_text().replace(' ', "");
            // The frame starts wherever the lock fell in the period: any rotation of the pattern.
            assert!(format!("{pattern}{pattern}").contains(&bits), "{bits} is no rotation of {pattern}");
        }
    }

    #[test]
    fn slicer_follows_levels_on_an_offset() {
        let mut slicer = ChipSlicer::default();
        let decisions: Vec<bool> = (0..200).map(|k| slicer.slice(5.0 + if k % 3 == 0 { 1.0 } else { -1.0 })).collect();
        assert!(decisions[20..].iter().enumerate().all(|(k, &h)| h == ((k + 20) % 3 == 0)));
    }
}
