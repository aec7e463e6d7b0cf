//! Error rates against signal strength (the paper's Fig. 9): frames sent by the simulator against frames a
//! decoder reported, the genie-aided matched-filter decoder that bounds what any receiver can do, and the
//! bit error rate of a decoded stream against its strength.
//!
//! **Bit error rate against strength** ([`sub_packages`], [`BerCurve`]), as the paper measures it: the
//! decoder's chips, read as Manchester bits (the sign of each data bit's two chips, sync chips left out),
//! cut into sub-packages of 32 consecutive bits, each compared with the beacon's known word; a
//! sub-package's strength is the mean of its bits' `|chip difference|` (the on-minus-off swing, in dBFS).
//! Where each chip sits in its frame comes from the nearest frame the decoder reported (chips are counted
//! from it), so where the chip clock slips between reported frames the bits are as random as the paper's
//! sensor output at low light. The *decode threshold* is the lowest strength above which no sub-package
//! has a wrong bit. The *repetition check* (Section VI: "only the repetitive patterns should be used")
//! accepts a sub-package whose 32 bits equal the 32 read one frame (24 bits) later; random output passes
//! with probability `2^-32`, so what passes is nearly always right, at any strength, without knowing the
//! word (a read shifted by whole bits, where the chip clock slipped, repeats too, and passes wrong).
//!
//! The genie knows each chip's exact interval from the simulator's clock, integrates the signal over each
//! chip (the matched filter of a rectangular chip), and decides each Manchester bit by the sign of the
//! difference of its two chips, in the known polarity. A frame is right when all 24 data bits are.

use crate::audio::ChipMark;
use crate::audio::Detection;
use crate::frame::{BeaconId, MANCHESTER_FRAME_BITS, MANCHESTER_FRAME_CHIPS, frame_word};
use crate::sim::Beacon;

/// Frames sent and frames in error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameCount {
    pub sent: usize,
    pub errors: usize,
}

impl FrameCount {
    /// The frame error rate, `errors / sent`.
    pub fn rate(&self) -> f64 {
        if self.sent == 0 { 0.0 } else { self.errors as f64 / self.sent as f64 }
    }
}

/// The genie's count over a capture of `beacon` (a Manchester beacon) sampled at `sample_rate_hz`.
/// `inverted` is the amplifier's polarity, which the genie is told.
pub fn genie_frames(samples: &[f32], sample_rate_hz: f64, beacon: &Beacon, inverted: bool) -> FrameCount {
    let BeaconId::Manchester(id) = beacon.id else {
        return FrameCount::default();
    };
    let word = frame_word(id);
    let duration_s = samples.len() as f64 / sample_rate_hz;
    // integral of the signal from sample 0 to position t (samples, fractional)
    let mut prefix = Vec::with_capacity(samples.len() + 1);
    prefix.push(0.0f64);
    for &x in samples {
        let last = prefix[prefix.len() - 1];
        prefix.push(last + f64::from(x));
    }
    let integral_to = |t: f64| {
        let t = t.clamp(0.0, samples.len() as f64);
        let n = t.floor() as usize;
        let frac = t - n as f64;
        prefix[n] + if n < samples.len() { frac * f64::from(samples[n]) } else { 0.0 }
    };
    let chip_mean = |phase: f64| {
        let a = beacon.time_of_phase(phase) * sample_rate_hz;
        let b = beacon.time_of_phase(phase + 1.0) * sample_rate_hz;
        (integral_to(b) - integral_to(a)) / (b - a)
    };
    let sign = if inverted { -1.0 } else { 1.0 };
    let mut count = FrameCount::default();
    for start_s in beacon.frame_start_times(duration_s) {
        let first = beacon.chip_phase(start_s).round();
        let mut ok = true;
        for m in 0..MANCHESTER_FRAME_BITS {
            let c0 = first + 6.0 + 2.0 * m as f64;
            let d = sign * (chip_mean(c0) - chip_mean(c0 + 1.0));
            let bit = u32::from(d < 0.0);
            ok &= bit == (word >> (MANCHESTER_FRAME_BITS - 1 - m)) & 1;
        }
        count.sent += 1;
        count.errors += usize::from(!ok);
    }
    count
}

/// A decoder's count: each frame the simulator sent is right when a good detection of the right ID starts
/// within a quarter frame of it. Good detections of another ID count as errors too (a frame misread into a
/// valid other ID). Frames sent before `from_s` are not counted.
pub fn decoder_frames(detections: &[Detection], beacon: &Beacon, duration_s: f64, from_s: f64) -> FrameCount {
    let sent: Vec<f64> = beacon.frame_start_times(duration_s).into_iter().filter(|&t| t >= from_s).collect();
    let frame_s = MANCHESTER_FRAME_CHIPS as f64 / beacon.true_chip_rate_hz();
    let good: Vec<f64> = detections.iter().filter(|d| d.crc_ok && d.id == beacon.id).map(|d| d.t_s).collect();
    let wrong = detections.iter().filter(|d| d.crc_ok && d.id != beacon.id && d.t_s >= from_s).count();
    let mut right = 0;
    let mut i = 0;
    for &t in &sent {
        while i < good.len() && good[i] < t - 0.25 * frame_s {
            i += 1;
        }
        if i < good.len() && (good[i] - t).abs() <= 0.25 * frame_s {
            right += 1;
            i += 1;
        }
    }
    FrameCount { sent: sent.len(), errors: sent.len() - right + wrong }
}

/// Bits a sub-package.
pub const SUB_PACKAGE_BITS: usize = 32;

/// 32 consecutive data bits of a decoded stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SubPackage {
    /// Start of its first chip, seconds.
    pub t_s: f64,
    /// Mean `|chip difference|` of its bits, full-scale units.
    pub amplitude: f64,
    /// Bits that differ from the beacon's word.
    pub errors: u32,
    /// Its bits equal those one frame later.
    pub repeats: bool,
}

/// The sub-packages of the Manchester beacon `id` in `chips` (the decoder's chips of the stage that heard
/// it, in order), placed in their frames by `detections` (the decoder's good frames of `id`). Empty when no
/// good frame of `id` lies on the chips.
pub fn sub_packages(chips: &[ChipMark], detections: &[Detection], id: u16, sample_rate_hz: f64) -> Vec<SubPackage> {
    let frame = MANCHESTER_FRAME_CHIPS;
    let anchors: Vec<usize> = detections
        .iter()
        // A frame read under a stronger beacon was read by a lower stage, not on these chips.
        .filter(|d| d.crc_ok && d.under == 0 && d.id == BeaconId::Manchester(id))
        .filter_map(|d| {
            let start = d.t_s * sample_rate_hz;
            let i = chips.partition_point(|c| c.start_sample < start - 0.5);
            chips.get(i).filter(|c| (c.start_sample - start).abs() <= 0.5 * c.period_samples).map(|_| i)
        })
        .collect();
    if anchors.is_empty() {
        return Vec::new();
    }
    // The polarity: on most anchors the sync's three high chips read above its three low ones.
    let level = |i: usize| f64::from(chips[i].level);
    let upright = anchors
        .iter()
        .filter(|&&a| a + 6 <= chips.len())
        .map(|&a| (level(a) + level(a + 1) + level(a + 2) - level(a + 3) - level(a + 4) - level(a + 5)).signum())
        .sum::<f64>()
        >= 0.0;
    let sign = if upright { 1.0 } else { -1.0 };
    let word = frame_word(id);
    // Every data bit on the chips: (first chip, decided, known, |difference|).
    let mut bits = Vec::with_capacity(chips.len() / 2);
    let mut nearest = 0;
    let mut i = 0;
    while i + 1 < chips.len() {
        while nearest + 1 < anchors.len() && anchors[nearest + 1].abs_diff(i) <= anchors[nearest].abs_diff(i) {
            nearest += 1;
        }
        let position = (i as i64 - anchors[nearest] as i64).rem_euclid(frame as i64) as usize;
        if position < 6 || (position - 6) % 2 == 1 {
            i += 1;
            continue;
        }
        let m = (position - 6) / 2;
        let d = sign * (level(i) - level(i + 1));
        let known = (word >> (MANCHESTER_FRAME_BITS - 1 - m)) & 1 == 1;
        bits.push((i, d < 0.0, known, d.abs()));
        i += 2;
    }
    let per_frame = MANCHESTER_FRAME_BITS;
    (0..bits.len() / SUB_PACKAGE_BITS)
        .map(|k| {
            let part = &bits[k * SUB_PACKAGE_BITS..(k + 1) * SUB_PACKAGE_BITS];
            let later = bits.get(k * SUB_PACKAGE_BITS + per_frame..(k + 1) * SUB_PACKAGE_BITS + per_frame);
            SubPackage {
                t_s: chips[part[0].0].start_sample / sample_rate_hz,
                amplitude: part.iter().map(|b| b.3).sum::<f64>() / SUB_PACKAGE_BITS as f64,
                errors: part.iter().filter(|b| b.1 != b.2).count() as u32,
                repeats: later.is_some_and(|l| l.iter().zip(part).all(|(a, b)| a.1 == b.1)),
            }
        })
        .collect()
}

/// Sub-packages whose strength falls in one bin.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BerBin {
    /// The bin's middle, dBFS.
    pub amplitude_dbfs: f64,
    pub sub_packages: usize,
    /// Wrong bits over all bits.
    pub ber: f64,
    /// Of the sub-packages, those the repetition check accepts, and their bit error rate.
    pub repetitive: usize,
    pub ber_repetitive: Option<f64>,
}

/// The bit error rate against strength, and the decode threshold.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BerCurve {
    pub sub_packages: usize,
    /// The lowest strength above which no sub-package has a wrong bit, dBFS; `None` when the strongest has
    /// one.
    pub threshold_dbfs: Option<f64>,
    /// Bins `bin_db` wide, weakest first; empty bins left out.
    pub bins: Vec<BerBin>,
}

fn dbfs(amplitude: f64) -> f64 {
    20.0 * amplitude.max(1e-12).log10()
}

impl BerCurve {
    pub fn of(packages: &[SubPackage], bin_db: f64) -> Self {
        let mut sorted: Vec<&SubPackage> = packages.iter().collect();
        sorted.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
        let clean = sorted.iter().take_while(|p| p.errors == 0).count();
        let threshold_dbfs = (clean > 0).then(|| dbfs(sorted[clean - 1].amplitude));
        let bin_db = if bin_db.is_finite() && bin_db > 0.0 { bin_db } else { 1.0 };
        let mut bins: Vec<BerBin> = Vec::new();
        for p in sorted.iter().rev() {
            let centre = ((dbfs(p.amplitude) / bin_db).floor() + 0.5) * bin_db;
            if bins.last().is_none_or(|b| b.amplitude_dbfs != centre) {
                bins.push(BerBin {
                    amplitude_dbfs: centre,
                    sub_packages: 0,
                    ber: 0.0,
                    repetitive: 0,
                    ber_repetitive: None,
                });
            }
            let Some(bin) = bins.last_mut() else { continue };
            bin.sub_packages += 1;
            bin.ber += f64::from(p.errors);
            if p.repeats {
                bin.repetitive += 1;
                *bin.ber_repetitive.get_or_insert(0.0) += f64::from(p.errors);
            }
        }
        for bin in &mut bins {
            bin.ber /= (bin.sub_packages * SUB_PACKAGE_BITS) as f64;
            if let Some(e) = bin.ber_repetitive.as_mut() {
                *e /= (bin.repetitive * SUB_PACKAGE_BITS) as f64;
            }
        }
        Self { sub_packages: packages.len(), threshold_dbfs, bins }
    }
}

/// Errors of counting a recording's bit errors ([`curve_of_wav`]).
#[derive(Debug, thiserror::Error)]
pub enum BerError {
    #[error(transparent)]
    Wav(#[from] crate::audio::wav::WavError),
    #[error(transparent)]
    Decoder(#[from] crate::audio::DecodeError),
    #[error("--id {0}: bit error rates are counted for Manchester beacons (0x0000 to 0xffff)")]
    NotManchester(BeaconId),
    #[error("{path} decoded no good frame of {id}: nothing places its bits")]
    NoFrame { path: String, id: BeaconId },
    #[error(
        "{0} was heard only under a stronger beacon: its bits are not counted (the first stage's chips are the stronger's)"
    )]
    OnlyUnder(BeaconId),
}

/// The bit error rate of `id` against strength in the WAV file at `path` (channel `channel`), decoded at
/// `chip_rate_hz` a block at a time with the decoder's chips traced, in `bin_db` bins: what `lumisurvey
/// ber` prints and the window's Light-field view plots.
pub fn curve_of_wav(
    path: &std::path::Path,
    id: BeaconId,
    chip_rate_hz: f64,
    channel: usize,
    bin_db: f64,
) -> Result<BerCurve, BerError> {
    let BeaconId::Manchester(word) = id else { return Err(BerError::NotManchester(id)) };
    let mut reader = crate::audio::wav::WavReader::open(path, channel)?;
    let fs = f64::from(reader.info().sample_rate_hz);
    let config = crate::audio::DecoderConfig { chip_rate_hz, ..crate::audio::DecoderConfig::new(fs) }.check()?;
    let mut decoder = crate::audio::RobustDecoder::new(&config);
    let (mut detections, mut chips, mut block) = (Vec::new(), Vec::new(), Vec::with_capacity(1 << 16));
    loop {
        block.clear();
        if reader.read_into(&mut block, 1 << 16)? == 0 {
            break;
        }
        decoder.push_traced(&block, &mut detections, &mut chips);
    }
    let own: Vec<&Detection> = detections.iter().filter(|d| d.crc_ok && d.id == id).collect();
    if own.is_empty() {
        return Err(BerError::NoFrame { path: path.display().to_string(), id });
    }
    if own.iter().all(|d| d.under > 0) {
        return Err(BerError::OnlyUnder(id));
    }
    Ok(BerCurve::of(&sub_packages(&chips, &detections, word, fs), bin_db))
}

/// The chip SNR (dB) at which a frame error rate curve crosses `target`, by log-linear interpolation between
/// the first pair of points that straddles it; `None` if none does. Points are `(snr_db, fer)` in rising SNR.
pub fn snr_at_rate(curve: &[(f64, f64)], target: f64) -> Option<f64> {
    curve.windows(2).find_map(|w| {
        let ((s0, f0), (s1, f1)) = (w[0], w[1]);
        if f0 >= target && f1 < target {
            let (l0, l1) = (f0.max(1e-9).log10(), f1.max(1e-9).log10());
            Some(s0 + (s1 - s0) * (target.log10() - l0) / (l1 - l0))
        } else {
            None
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bit_errors_rise_as_a_beacon_fades_and_the_repetition_check_keeps_only_right_bits() {
        use crate::audio::ChipMark;
        // From 16 dB chip SNR down by 30 dB over 20 s.
        let s = AudioScenario {
            seconds: 20.0,
            snr_db: Some(16.0),
            fade_db: 30.0,
            ..AudioScenario::new(Beacon::new(BeaconId::Manchester(0x1234)))
        };
        let x = s.render();
        let mut decoder = RobustDecoder::new(&DecoderConfig::new(48_000.0).check().unwrap());
        let (mut detections, mut chips): (Vec<Detection>, Vec<ChipMark>) = (Vec::new(), Vec::new());
        decoder.push_traced(&x, &mut detections, &mut chips);
        let packages = sub_packages(&chips, &detections, 0x1234, 48_000.0);
        // 20 s at 4000 chips/s: 80,000 chips, 35,555 data bits, 1111 sub-packages (more where the clock, lost at
        // the weak end, runs fast).
        assert!((1000..=1130).contains(&packages.len()), "{}", packages.len());
        let curve = BerCurve::of(&packages, 2.0);
        let strong = curve.bins.last().unwrap();
        let weak = curve.bins.first().unwrap();
        assert_eq!(strong.ber, 0.0, "{curve:?}");
        // At the weak end the bits are nearly coin tosses (the paper: up to 60 %).
        assert!(weak.ber > 0.2, "{curve:?}");
        // The threshold: every sub-package above it is clean; it lies between the two ends.
        let threshold = curve.threshold_dbfs.unwrap();
        assert!(packages.iter().filter(|p| dbfs(p.amplitude) >= threshold).all(|p| p.errors == 0));
        assert!(threshold > weak.amplitude_dbfs && threshold < strong.amplitude_dbfs + 2.0, "{threshold}");
        // What repeats is right, at every strength.
        let repeating: Vec<_> = packages.iter().filter(|p| p.repeats).collect();
        assert!(repeating.len() > packages.len() / 3);
        let wrong: u32 = repeating.iter().map(|p| p.errors).sum();
        assert!(
            wrong as usize * 1000 < repeating.len() * SUB_PACKAGE_BITS,
            "{wrong} wrong bits in repeating sub-packages"
        );
    }
    use crate::audio::{DecoderConfig, RobustDecoder};
    use crate::sim::AudioScenario;

    #[test]
    fn genie_matches_theory_on_white_noise() {
        // Bit error probability of the chip-difference decision: Q(sqrt(2 snr)); at 6 dB chip SNR,
        // Q(sqrt(2 x 3.98)) = 2.4e-3 a bit, 1 - (1 - p)^24 = 5.6 % a frame. No filters, so the theory holds.
        let s = AudioScenario {
            seconds: 30.0,
            snr_db: Some(6.0),
            high_pass_hz: None,
            ..AudioScenario::new(Beacon::new(BeaconId::Manchester(0x1234)))
        };
        let mut capture = s.capture();
        capture.anti_alias_fraction = None;
        let count = genie_frames(&capture.render(), 48_000.0, &s.beacon, false);
        let q = crate::audio::q_function((2.0 * 10f64.powf(0.6)).sqrt());
        let expected = 1.0 - (1.0 - q).powi(24);
        // 2222 frames: the standard error of the rate is sqrt(p (1 - p) / n) = 0.5 %.
        assert!((count.rate() - expected).abs() < 0.02, "{} vs {expected}", count.rate());
    }

    #[test]
    fn decoder_count_finds_every_frame_at_high_snr() {
        let s = AudioScenario { seconds: 2.0, ..AudioScenario::new(Beacon::new(BeaconId::Manchester(0x1234))) };
        let x = s.render();
        let d = RobustDecoder::new(&DecoderConfig::new(48_000.0).check().unwrap()).decode(&x);
        let from = d.detections[0].t_s;
        let count = decoder_frames(&d.detections, &s.beacon, s.seconds, from);
        assert_eq!(count.errors, 0);
        assert!(count.sent > 140);
    }

    #[test]
    fn crossing_is_interpolated_in_log_rate() {
        let curve = [(0.0, 0.5), (1.0, 0.1), (2.0, 0.001)];
        assert!((snr_at_rate(&curve, 0.01).unwrap() - 1.5).abs() < 1e-12);
        assert_eq!(snr_at_rate(&curve, 1e-5), None);
    }
}
