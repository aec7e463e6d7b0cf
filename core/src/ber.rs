//! Error rates against signal strength (the paper's Fig. 9): frames sent by the simulator against frames a
//! decoder reported, and the genie-aided matched-filter decoder that bounds what any receiver can do.
//!
//! The genie knows each chip's exact interval from the simulator's clock, integrates the signal over each
//! chip (the matched filter of a rectangular chip), and decides each Manchester bit by the sign of the
//! difference of its two chips, in the known polarity. A frame is right when all 24 data bits are.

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
