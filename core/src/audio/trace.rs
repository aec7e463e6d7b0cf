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

/// One frame, laid over the chips it was read from: a detected one, or (CRC bad) a slot where a beacon's
/// next frame should have been ([`missed_manchester_frames`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameMark {
    pub start_sample: f64,
    pub end_sample: f64,
    /// A good frame's beacon; for a CRC-bad one the ID its bits spell, `None` when a Manchester violation
    /// (two equal chips in a bit) leaves its ID unreadable.
    pub id: Option<BeaconId>,
    pub crc_ok: bool,
    /// The data bits: for a good Manchester frame the word the CRC accepted; otherwise the bits as the
    /// display's slicer reads the chips (empty for `tone`, which has none).
    pub bits: Vec<BitMark>,
    /// For a CRC-bad frame: the indices of its bits that differ from the nearest good frame of the beacon
    /// expected there. Empty for a good frame.
    pub wrong_bits: Vec<usize>,
}

impl FrameMark {
    /// The ID as a list writes it: `0x1234`, or `no ID`.
    pub fn id_text(&self) -> String {
        self.id.map_or_else(|| "no ID".to_owned(), |id| id.to_string())
    }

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
                    id: Some(d.id),
                    crc_ok: d.crc_ok,
                    bits: Vec::new(),
                    wrong_bits: Vec::new(),
                });
                continue;
            }
        };
        let i = chips.partition_point(|c| c.start_sample < start - 0.5);
        let Some(frame) = chips.get(i..i + frame_chips) else { continue };
        if (frame[0].start_sample - start).abs() > 0.5 * frame[0].period_samples {
            continue;
        }
        let (bits, id, wrong_bits) = match d.id {
            BeaconId::Manchester(id) if d.crc_ok => (manchester_bits(frame, id), Some(d.id), Vec::new()),
            // A frame the decoder expected of a locked beacon, CRC bad: what its chips spell.
            BeaconId::Manchester(id) => read_bad_frame(frame, Some(id)),
            _ => {
                let bits = frame
                    .iter()
                    .map(|c| BitMark { start_sample: c.start_sample, end_sample: c.end_sample(), bit: c.high })
                    .collect();
                (bits, Some(d.id), Vec::new())
            }
        };
        marks.push(FrameMark {
            start_sample: frame[0].start_sample,
            end_sample: frame[frame_chips - 1].end_sample(),
            id,
            crc_ok: d.crc_ok,
            bits,
            wrong_bits,
        });
    }
    marks
}

/// How many frame slots on from a good frame are looked at for a missed one, each way.
const MISSED_SLOTS: usize = 4;

/// The frames the decoder did not report in the runs of good Manchester frames in `frames` (the decoder's,
/// sorted by start):
/// the slots one frame period after and before each good frame (up to [`MISSED_SLOTS`] on, while none is
/// reported there) whose chips hold the sync (at most one chip wrong, either polarity) but no frame the CRC
/// accepts. Each is read as a CRC-bad frame: the bits its chips spell, the ID they spell (or none), and the
/// bits that differ from the nearest good frame of the beacon expected there. A random chip stream spells a
/// sync every few dozen chips, so only slots in a beacon's run are looked at, never the gaps between runs.
/// (A locked decoder reports most of its beacon's bad frames itself: [`frame_marks`] reads those alike.)
pub fn missed_manchester_frames(chips: &[ChipMark], frames: &[FrameMark]) -> Vec<FrameMark> {
    let index = |f: &FrameMark| {
        let i = chips.partition_point(|c| c.start_sample < f.start_sample - 0.5);
        chips.get(i).is_some_and(|c| (c.start_sample - f.start_sample).abs() < 0.5).then_some(i)
    };
    let manchester = |f: &&FrameMark| matches!(f.id, Some(BeaconId::Manchester(_))) || !f.crc_ok;
    let mut reported: Vec<usize> = frames.iter().filter(manchester).filter_map(index).collect();
    reported.sort_unstable();
    let goods: Vec<(usize, u16)> = frames
        .iter()
        .filter_map(|f| match f.id {
            Some(BeaconId::Manchester(id)) if f.crc_ok => Some((index(f)?, id)),
            _ => None,
        })
        .collect();
    // A reported frame within a frame's length of `i`: the nearest reported on either side.
    let covered = |i: usize| {
        let at = reported.partition_point(|&r| r < i);
        [at.checked_sub(1), Some(at)]
            .into_iter()
            .flatten()
            .any(|j| reported.get(j).is_some_and(|&r| r.abs_diff(i) < MANCHESTER_FRAME_CHIPS))
    };
    // Every slot with how many frames it is from its good frame, and that frame's beacon.
    let mut slots: Vec<(usize, isize, u16)> = Vec::new();
    for &(g, id) in &goods {
        for step in [1isize, -1] {
            for k in 1..=MISSED_SLOTS as isize {
                let Some(i) = g.checked_add_signed(step * k * MANCHESTER_FRAME_CHIPS as isize) else { break };
                if i + MANCHESTER_FRAME_CHIPS > chips.len() || covered(i) {
                    break;
                }
                slots.push((i, k, id));
            }
        }
    }
    // A slot reached from two good frames expects the nearer one's beacon.
    slots.sort_unstable();
    slots.dedup_by_key(|slot| slot.0);
    let mut missed = Vec::new();
    for (i, _, expected) in slots {
        let frame = &chips[i..i + MANCHESTER_FRAME_CHIPS];
        if sync_polarity(frame).is_none() {
            continue;
        }
        let (bits, id, wrong_bits) = read_bad_frame(frame, Some(expected));
        let word = bits.iter().fold(0u32, |w, b| (w << 1) | u32::from(b.bit));
        if crate::frame::check_frame_word(word).is_some() {
            continue;
        }
        missed.push(FrameMark {
            start_sample: frame[0].start_sample,
            end_sample: frame[MANCHESTER_FRAME_CHIPS - 1].end_sample(),
            id,
            crc_ok: false,
            bits,
            wrong_bits,
        });
    }
    missed
}

/// The polarity a slot's first six chips give as a sync (`true` normal, `1 1 1 0 0 0`), with at most one
/// chip wrong; `None` if neither polarity fits.
fn sync_polarity(frame: &[ChipMark]) -> Option<bool> {
    let wrong = |normal: bool| frame[..6].iter().enumerate().filter(|(k, c)| c.high != ((*k < 3) == normal)).count();
    if wrong(true) <= 1 {
        Some(true)
    } else if wrong(false) <= 1 {
        Some(false)
    } else {
        None
    }
}

/// A good frame's bits: the word the CRC accepted, laid over its chips.
fn manchester_bits(frame: &[ChipMark], id: u16) -> Vec<BitMark> {
    let word = frame_word(id);
    (0..MANCHESTER_FRAME_BITS)
        .map(|m| {
            let (c0, c1) = (&frame[6 + 2 * m], &frame[7 + 2 * m]);
            let bit = (word >> (MANCHESTER_FRAME_BITS - 1 - m)) & 1 == 1;
            BitMark { start_sample: c0.start_sample, end_sample: c1.end_sample(), bit }
        })
        .collect()
}

/// A CRC-bad frame's chips read as bits (the first chip of each bit, in the polarity its sync gives), the
/// ID they spell (none with a Manchester violation in the ID's bits), and the bits that differ from the
/// frame of `expected`.
fn read_bad_frame(frame: &[ChipMark], expected: Option<u16>) -> (Vec<BitMark>, Option<BeaconId>, Vec<usize>) {
    // Normal polarity: the sync's first three chips high. Bit 0 is chips `1 0`, bit 1 is `0 1`.
    let normal = frame[..3].iter().filter(|c| c.high).count() >= frame[3..6].iter().filter(|c| c.high).count();
    let bits: Vec<BitMark> = (0..MANCHESTER_FRAME_BITS)
        .map(|m| {
            let (c0, c1) = (&frame[6 + 2 * m], &frame[7 + 2 * m]);
            BitMark { start_sample: c0.start_sample, end_sample: c1.end_sample(), bit: c0.high != normal }
        })
        .collect();
    let word = bits.iter().fold(0u32, |w, b| (w << 1) | u32::from(b.bit));
    let readable = (0..16).all(|m| frame[6 + 2 * m].high != frame[7 + 2 * m].high);
    let wrong_bits = expected.map_or_else(Vec::new, |id| {
        let good = frame_word(id);
        (0..MANCHESTER_FRAME_BITS)
            .filter(|&m| bits[m].bit != ((good >> (MANCHESTER_FRAME_BITS - 1 - m)) & 1 == 1))
            .collect()
    });
    (bits, readable.then_some(BeaconId::Manchester((word >> 8) as u16)), wrong_bits)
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
    fn a_frame_with_a_bit_turned_over_reads_bad_with_that_bit_marked_reported_or_not() {
        let id = 0x1234;
        let scenario = AudioScenario { seconds: 1.0, ..AudioScenario::new(Beacon::new(BeaconId::Manchester(id))) };
        let clean = scenario.render();
        let config = DecoderConfig::new(scenario.sample_rate_hz).check().unwrap();
        let decode = |signal: &[f32]| {
            let mut decoder = RobustDecoder::new(&config);
            let (mut chips, mut detections) = (Vec::new(), Vec::new());
            decoder.push_traced(signal, &mut detections, &mut chips);
            (chips, detections)
        };
        let (chips, detections) = decode(&clean);
        let good = frame_marks(&chips, &detections, 48_000.0, 32, 0.0);
        assert!(good.len() > 60 && good.iter().all(|f| f.crc_ok));
        assert!(missed_manchester_frames(&chips, &good).is_empty(), "a clean capture misses nothing");
        // In five frames far apart, one bit turned over (both its chips), as a glitch of light would.
        let flipped: Vec<(f64, usize)> =
            [(10, 3), (20, 9), (30, 15), (40, 19), (50, 22)].map(|(k, m)| (good[k].start_sample, m)).to_vec();
        let mut hit = clean.clone();
        for (k, m) in [(10usize, 3usize), (20, 9), (30, 15), (40, 19), (50, 22)] {
            let bit = good[k].bits[m];
            hit[bit.start_sample.round() as usize..bit.end_sample.round() as usize].iter_mut().for_each(|x| *x = -*x);
        }
        let (chips, detections) = decode(&hit);
        let reported = frame_marks(&chips, &detections, 48_000.0, 32, 0.0);
        // The decoder locked on 0x1234 reports its bad frames; had it not, the run of good ones finds them.
        let good_only: Vec<FrameMark> = reported.iter().filter(|f| f.crc_ok).cloned().collect();
        let missed = missed_manchester_frames(&chips, &good_only);
        assert!(missed_manchester_frames(&chips, &reported).is_empty(), "none missed besides those reported");
        for bad in [reported.iter().filter(|f| !f.crc_ok).cloned().collect::<Vec<_>>(), missed] {
            assert_eq!(bad.len(), flipped.len(), "only the frames turned over are bad: {bad:?}");
            for (start, m) in &flipped {
                let f = bad.iter().find(|f| (f.start_sample - start).abs() < 6.0);
                let f = f.unwrap_or_else(|| panic!("the frame at {start} with bit {m} turned over: {bad:?}"));
                assert_eq!(f.wrong_bits, vec![*m]);
                let spelled = if *m < 16 { id ^ (0x8000 >> m) } else { id };
                assert_eq!(f.id, Some(BeaconId::Manchester(spelled)));
            }
        }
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
