//! A window's spectrum, and a guess of its chip rate from it.
//!
//! - Spectrum: Hann window over the last power-of-two samples (at most 2^18), `|X_k|` scaled so that a
//!   full-scale sine reads 0 dBFS: `A_k = 2 |X_k| / sum(w)`, in dB `20 log10 A_k`.
//! - Chip rate: chips change only on chip boundaries, so the edge energy `e_n = (x_n - x_{n-1})^2` is
//!   periodic with the chip period and its spectrum has lines at multiples of the chip rate. (A Manchester
//!   signal has a line at half the chip rate too, from the transition every bit has mid-bit, but one a
//!   third of the line at the chip rate.) The guess is the lowest line in FRAME.md's range at least
//!   [`FUNDAMENTAL_SHARE`] of the strongest, refined by a parabola through the log magnitudes of its bin and
//!   its neighbours; no guess when that line does not stand [`MIN_PROMINENCE`] times above the median.

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

use crate::frame::CHIP_RATE_RANGE_HZ;

/// Longest transform taken.
const MAX_FFT: usize = 1 << 18;
/// A line at a fraction of the strongest one's frequency is its fundamental if at least this share as strong.
const FUNDAMENTAL_SHARE: f64 = 0.6;
/// The chosen line's magnitude over the median of the searched band.
const MIN_PROMINENCE: f64 = 6.0;

/// Magnitudes of a window's spectrum, from 0 Hz up to half the sample rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    pub bin_hz: f64,
    /// `20 log10` of the amplitude of each bin, full scale = 0 dBFS.
    pub amplitude_dbfs: Vec<f32>,
}

impl Spectrum {
    pub fn frequency_hz(&self, bin: usize) -> f64 {
        bin as f64 * self.bin_hz
    }
}

/// The spectrum of the last power-of-two samples of `samples` (nothing for fewer than 16).
pub fn spectrum(samples: &[f32], sample_rate_hz: f64) -> Spectrum {
    let magnitudes = hann_magnitudes(samples, f64::from);
    let n = magnitudes.as_ref().map_or(0, |(n, _)| *n);
    let amplitude_dbfs =
        magnitudes.map_or_else(Vec::new, |(_, m)| m.iter().map(|&a| (20.0 * a.max(1e-12).log10()) as f32).collect());
    Spectrum { bin_hz: if n == 0 { 0.0 } else { sample_rate_hz / n as f64 }, amplitude_dbfs }
}

/// The chip rate of the strongest chip stream in `samples`, chips a second, if one stands out.
pub fn guess_chip_rate_hz(samples: &[f32], sample_rate_hz: f64) -> Option<f64> {
    if samples.len() < 64 {
        return None;
    }
    let edges: Vec<f32> = samples.windows(2).map(|w| (w[1] - w[0]) * (w[1] - w[0])).collect();
    let mean = edges.iter().map(|&e| f64::from(e)).sum::<f64>() / edges.len() as f64;
    let (n, magnitude) = hann_magnitudes(&edges, |e| f64::from(e) - mean)?;
    let bin_hz = sample_rate_hz / n as f64;
    let lo = ((0.9 * CHIP_RATE_RANGE_HZ.0 / bin_hz).floor() as usize).max(2);
    let hi = ((1.1 * CHIP_RATE_RANGE_HZ.1).min(0.5 * sample_rate_hz) / bin_hz) as usize;
    let hi = hi.min(magnitude.len().saturating_sub(2));
    if hi <= lo + 4 {
        return None;
    }
    let band = &magnitude[lo..=hi];
    let (peak, &strongest) = band.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let peak = lo + peak;
    let mut sorted = band.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    // The lowest sub-multiple of the strongest line that is itself a strong line.
    let local_peak = |centre: usize| {
        let from = centre.saturating_sub(2).max(lo);
        let to = (centre + 2).min(hi);
        (from..=to).max_by(|&a, &b| magnitude[a].total_cmp(&magnitude[b]))
    };
    let mut chosen = peak;
    for k in (2..=8).rev() {
        let centre = (peak as f64 / f64::from(k)).round() as usize;
        if centre < lo {
            continue;
        }
        if let Some(p) = local_peak(centre) {
            if magnitude[p] >= FUNDAMENTAL_SHARE * strongest {
                chosen = p;
                break;
            }
        }
    }
    if magnitude[chosen] < MIN_PROMINENCE * median {
        return None;
    }
    let (a, b, c) = (magnitude[chosen - 1].ln(), magnitude[chosen].ln(), magnitude[chosen + 1].ln());
    let denominator = a - 2.0 * b + c;
    let offset = if denominator.abs() > 1e-12 { (0.5 * (a - c) / denominator).clamp(-0.5, 0.5) } else { 0.0 };
    Some((chosen as f64 + offset) * bin_hz)
}

/// `(n, A_k)` for the Hann-windowed last `n` values (the largest power of two that fits, at most
/// [`MAX_FFT`]), `k` in `0..=n/2`; `None` for fewer than 16 values.
fn hann_magnitudes<T: Copy>(values: &[T], value: impl Fn(T) -> f64) -> Option<(usize, Vec<f64>)> {
    if values.len() < 16 {
        return None;
    }
    let n = (1usize << values.len().ilog2()).min(MAX_FFT);
    let tail = &values[values.len() - n..];
    let window = |i: usize| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
    let mut buffer: Vec<Complex<f64>> =
        tail.iter().enumerate().map(|(i, &v)| Complex::new(value(v) * window(i), 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buffer);
    let scale = 2.0 / (0.5 * n as f64);
    Some((n, buffer[..=n / 2].iter().map(|c| c.norm() * scale).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::BeaconId;
    use crate::sim::{AudioScenario, Beacon};

    #[test]
    fn a_full_scale_sine_reads_zero_dbfs_at_its_frequency() {
        let fs = 48_000.0;
        let f = 3_000.0; // on a bin of a 2^15 transform: 3000 / (48000 / 32768) = 2048
        let x: Vec<f32> =
            (0..40_000).map(|i| (2.0 * std::f64::consts::PI * f * f64::from(i) / fs).sin() as f32).collect();
        let s = spectrum(&x, fs);
        assert_eq!(s.amplitude_dbfs.len(), (1 << 15) / 2 + 1);
        let (bin, &peak) = s.amplitude_dbfs.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap();
        assert!((s.frequency_hz(bin) - f).abs() < s.bin_hz, "peak at {} Hz", s.frequency_hz(bin));
        assert!(peak.abs() < 0.05, "{peak} dBFS");
        assert!(spectrum(&x[..10], fs).amplitude_dbfs.is_empty());
    }

    #[test]
    fn chip_rate_guess_finds_the_true_rate_of_each_mode() {
        // Tolerance: 0.2 % of the rate (the decoder's clock pulls in from 3.5 %).
        for (id, ppm) in [("0x1234", 15_000.0), ("0xbeef", -20_000.0), ("p:0f3a9c55", 8_000.0)] {
            for fs in [44_100.0, 48_000.0] {
                let mut beacon = Beacon::new(id.parse::<BeaconId>().unwrap());
                beacon.chip_rate_hz = 3_000.0;
                beacon.clock_ppm = ppm;
                let truth = beacon.true_chip_rate_hz();
                let scenario = AudioScenario {
                    seconds: 1.0,
                    sample_rate_hz: fs,
                    flicker_db: Some(10.0),
                    ..AudioScenario::new(beacon)
                };
                let guess = guess_chip_rate_hz(&scenario.render(), fs).unwrap();
                assert!((guess - truth).abs() < 2e-3 * truth, "{id} at {fs} Hz: {guess} for {truth}");
            }
        }
    }

    #[test]
    fn noise_alone_gives_no_guess() {
        let mut rng = crate::sim::Rng::new(3);
        let x: Vec<f32> = (0..48_000).map(|_| (0.1 * rng.gaussian()) as f32).collect();
        assert_eq!(guess_chip_rate_hz(&x, 48_000.0), None);
        assert_eq!(guess_chip_rate_hz(&x[..10], 48_000.0), None);
    }
}
