//! A window's spectrum, and the chip rates of the streams in it.
//!
//! - Spectrum: Hann window over the last power-of-two samples (at most 2^18), `|X_k|` scaled so that a
//!   full-scale sine reads 0 dBFS: `A_k = 2 |X_k| / sum(w)`, in dB `20 log10 A_k`.
//! - Chip rate: chips change only on chip boundaries, so the edge energy (the squared step across each
//!   sample, `e_n = (mean(x_n .. x_{n+h}) - mean(x_{n-h} .. x_n))^2`, averaged over `h` samples a side so
//!   its noise falls with them) is periodic with the chip period and its spectrum has lines at multiples of
//!   the chip rate. (A Manchester signal has a line at half the chip rate too, from the transition every
//!   bit has mid-bit, but one a third of the line at the chip rate.) The guess is the lowest line in
//!   FRAME.md's range at least [`FUNDAMENTAL_SHARE`] of the strongest, refined by a parabola through the
//!   log magnitudes of its bin and its neighbours; no guess when that line does not stand
//!   [`MIN_PROMINENCE`] times above the median.
//! - Several streams: candidate rates from the edge energy's lines that no stream found explains
//!   ([`chip_rate_lines`]), and from the frame combs of the spectrum itself, which grow with a stream's
//!   level rather than its square ([`frame_comb_lines`]); [`super::find_chip_rates`] keeps those whose
//!   frames decode.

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
    let lines = EdgeLines::of(samples, sample_rate_hz, edge_half_width(sample_rate_hz))?;
    let (peak, strongest) = lines.strongest()?;
    let chosen = lines.fundamental(peak, strongest);
    (lines.magnitude[chosen] >= MIN_PROMINENCE * lines.median).then(|| lines.refined_hz(chosen))
}

/// One chip stream's line in the edge energy's spectrum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChipRateLine {
    /// The chip rate, chips a second.
    pub rate_hz: f64,
    /// The line's magnitude over the median of the band searched: how clearly the stream stands out.
    pub prominence: f64,
}

/// Up to `max` lines of chip streams in `samples` that none of the streams at `found` (chips a second)
/// explains, for beacons whose chips repeat every `frame_chips` chips (54 for `manchester`): each its
/// stream's chip rate, the most prominent first. Candidates: a line can also come from mains flicker or from
/// two streams mixed by the squaring, so [`super::find_chip_rates`] keeps a rate only where frames decode.
///
/// A stream's edge energy repeats with its frame, so its spectrum holds lines at every multiple of its frame
/// rate `R / frame_chips` (among them the Manchester mid-bit line at `R / 2`), each at the exact multiple of
/// that stream's own clock (and, as the edges change within a sample, folded back from above half the sample
/// rate). A line at a multiple of a stream found (within [`LINE_TOLERANCE_BINS`]) is that stream's; another
/// is a stream at its fundamental, as for [`guess_chip_rate_hz`], unless that lies within [`SAME_RATE`] of
/// a rate found, where one decoder's clock hears both (two lamps of one nominal rate on their own clocks).
/// The edges are taken at three widths, 2, 4 and 8 samples a side at 48 kHz (a slow stream stands out at a
/// wide one), each for the rates whose chips hold two of its widths.
pub fn chip_rate_lines(
    samples: &[f32],
    sample_rate_hz: f64,
    frame_chips: usize,
    found: &[f64],
    max: usize,
) -> Vec<ChipRateLine> {
    let base = edge_half_width(sample_rate_hz);
    let mut lines: Vec<ChipRateLine> = Vec::new();
    for h in [base, 2 * base, 4 * base] {
        let Some(edges) = EdgeLines::of(samples, sample_rate_hz, h) else { continue };
        for line in edges.new_lines(frame_chips, found, sample_rate_hz / (4 * h) as f64, max) {
            match lines.iter_mut().find(|l| (l.rate_hz - line.rate_hz).abs() <= SAME_RATE * l.rate_hz) {
                Some(same) if same.prominence < line.prominence => *same = line,
                Some(_) => {}
                None => lines.push(line),
            }
        }
    }
    lines.sort_by(|a, b| b.prominence.total_cmp(&a.prominence));
    lines.truncate(max);
    lines
}

/// Up to `max` chip rates whose frame combs stand out in the spectrum of `samples` itself, none within
/// [`SAME_RATE`] of a rate of `found` (chips a second), for beacons whose chips repeat every `frame_chips`
/// chips: candidates, the clearest first, for [`super::find_chip_rates`] to confirm by decoding.
///
/// A beacon repeats its frame, so all its power lies in lines at the multiples of its frame rate
/// `F = R / frame_chips`, most of it in the first `frame_chips` (up to the chip rate, where a Manchester
/// spectrum has its null). Unlike the edge energy, whose lines grow with the square of a stream's level and
/// sink into the noise squared, these grow with the level: a stream 10 dB under another at another rate
/// shows here. For each frame rate on a grid fine enough that its `frame_chips`-th line moves half a bin a
/// step, the comb's statistic is the sum over its first `frame_chips` lines of the power at each (the
/// strongest of three bins, so a slowly drifting clock still counts), less the mean of that sum over the
/// grid, in median absolute deviations over the grid; a rate is a local maximum at least
/// [`MIN_COMB_SCORE`] of them. A bin counts at most [`COMB_LINE_CLIP`] times the median bin (a comb stands
/// out by its many lines, not by one strong line it happens to touch), and bins at mains flicker's lines
/// (multiples of 100 Hz and 120 Hz) and at the lines of the rates found count as the median.
pub fn frame_comb_lines(
    samples: &[f32],
    sample_rate_hz: f64,
    frame_chips: usize,
    found: &[f64],
    max: usize,
) -> Vec<ChipRateLine> {
    if samples.len() < 1024 {
        return Vec::new();
    }
    let mean = samples.iter().map(|&x| f64::from(x)).sum::<f64>() / samples.len() as f64;
    let Some((n, magnitude)) = hann_magnitudes(samples, |x| f64::from(x) - mean) else { return Vec::new() };
    let bin_hz = sample_rate_hz / n as f64;
    let mut power: Vec<f64> = magnitude.iter().map(|m| m * m).collect();
    let top = ((0.5 * sample_rate_hz).min(1.1 * CHIP_RATE_RANGE_HZ.1) / bin_hz) as usize;
    let top = top.min(power.len() - 2);
    let mut sorted = power[(200.0 / bin_hz) as usize..top].to_vec();
    if sorted.is_empty() {
        return Vec::new();
    }
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    // No one line weighs more than a clear line of a comb's: a comb stands out by its many lines, and a
    // mains line, or what a cancelled beacon left, not by one.
    for p in &mut power {
        *p = p.min(COMB_LINE_CLIP * median);
    }
    // The lines of flicker and of the rates found count as the noise does.
    let mut quiet = |spacing_hz: f64| {
        let mut f = spacing_hz;
        while f / bin_hz < (power.len() - 3) as f64 {
            let centre = (f / bin_hz).round() as usize;
            for p in &mut power[centre.saturating_sub(2)..=centre + 2] {
                *p = p.min(median);
            }
            f += spacing_hz;
        }
    };
    quiet(100.0);
    quiet(120.0);
    for &rate in found {
        quiet(rate / frame_chips as f64);
    }
    // The comb's statistic over the grid of frame rates.
    let rate_lo = 0.9 * CHIP_RATE_RANGE_HZ.0;
    let rate_hi = (1.1 * CHIP_RATE_RANGE_HZ.1).min(0.25 * sample_rate_hz);
    let step_hz = 0.5 * bin_hz; // of the chip rate: its frame_chips-th line moves half a bin
    let steps = ((rate_hi - rate_lo) / step_hz) as usize;
    // The slowest comb's lines must lie bins apart (a short capture at a high sample rate has bins wider
    // than a frame rate).
    if steps < 8 || rate_lo / frame_chips as f64 / bin_hz < 2.0 {
        return Vec::new();
    }
    let score: Vec<f64> = (0..steps)
        .map(|i| {
            let spacing = (rate_lo + i as f64 * step_hz) / frame_chips as f64 / bin_hz;
            (1..=frame_chips)
                .map(|k| {
                    let c = (k as f64 * spacing).round() as usize;
                    power[c - 1].max(power[c]).max(power[c + 1])
                })
                .sum::<f64>()
        })
        .collect();
    let mut sorted = score.clone();
    sorted.sort_by(f64::total_cmp);
    let centre = sorted[sorted.len() / 2];
    let mut deviations: Vec<f64> = sorted.iter().map(|s| (s - centre).abs()).collect();
    deviations.sort_by(f64::total_cmp);
    let mad = deviations[deviations.len() / 2].max(1e-300);
    let z = |i: usize| (score[i] - centre) / mad;
    let mut peaks: Vec<usize> = (1..steps - 1)
        .filter(|&i| z(i) >= MIN_COMB_SCORE && score[i] >= score[i - 1] && score[i] >= score[i + 1])
        .collect();
    peaks.sort_by(|&a, &b| score[b].total_cmp(&score[a]));
    let mut lines: Vec<ChipRateLine> = Vec::new();
    for i in peaks {
        let rate_hz = rate_lo + i as f64 * step_hz;
        let near = |r: f64| (rate_hz - r).abs() <= SAME_RATE * r;
        if found.iter().any(|&r| near(r)) || lines.iter().any(|l| near(l.rate_hz)) {
            continue;
        }
        lines.push(ChipRateLine { rate_hz, prominence: z(i) });
        if lines.len() >= max {
            break;
        }
    }
    lines
}

/// A bin's power counts up to this many times the median's.
const COMB_LINE_CLIP: f64 = 25.0;
/// A frame comb stands out by this many median absolute deviations of the statistic over the grid.
const MIN_COMB_SCORE: f64 = 12.0;

/// Lines of one stream lie this close to the multiples of its frame rate, bins (the clock's slow drift
/// within the capture smears them).
const LINE_TOLERANCE_BINS: f64 = 3.0;
/// Foldings of the sample rate looked through for a line's origin.
const ALIASES: usize = 8;
/// Rates this close, as a share, are one decoder's.
const SAME_RATE: f64 = super::SAME_RATE_SHARE;

/// The spectrum of a capture's edge energy (the squared step across each sample, over `h` samples a side)
/// over FRAME.md's chip rates.
struct EdgeLines {
    magnitude: Vec<f64>,
    bin_hz: f64,
    /// The band searched, bins.
    lo: usize,
    hi: usize,
    /// The median magnitude over the band.
    median: f64,
}

impl EdgeLines {
    /// The lines of `samples` with edges `h` samples a side.
    fn of(samples: &[f32], sample_rate_hz: f64, h: usize) -> Option<Self> {
        if samples.len() < 64 {
            return None;
        }
        let edges = box_edges(samples, h);
        let mean = edges.iter().map(|&e| f64::from(e)).sum::<f64>() / edges.len() as f64;
        let (n, magnitude) = hann_magnitudes(&edges, |e| f64::from(e) - mean)?;
        let bin_hz = sample_rate_hz / n as f64;
        let lo = ((0.9 * CHIP_RATE_RANGE_HZ.0 / bin_hz).floor() as usize).max(2);
        let hi = ((1.1 * CHIP_RATE_RANGE_HZ.1).min(0.5 * sample_rate_hz) / bin_hz) as usize;
        let hi = hi.min(magnitude.len().saturating_sub(2));
        if hi <= lo + 4 {
            return None;
        }
        let mut sorted = magnitude[lo..=hi].to_vec();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        Some(Self { magnitude, bin_hz, lo, hi, median })
    }

    /// Up to `max` lines no rate of `found` explains, at rates of at most `max_rate_hz`, strongest first
    /// (see [`chip_rate_lines`]).
    fn new_lines(&self, frame_chips: usize, found: &[f64], max_rate_hz: f64, max: usize) -> Vec<ChipRateLine> {
        let m = &self.magnitude;
        let floor = MIN_PROMINENCE * self.median;
        let mut peaks: Vec<usize> = (self.lo..=self.hi)
            .filter(|&i| m[i] >= floor && (i.saturating_sub(3)..=(i + 3).min(m.len() - 1)).all(|j| m[j] <= m[i]))
            .collect();
        peaks.sort_by(|&a, &b| m[b].total_cmp(&m[a]));
        let found: Vec<f64> = found.iter().map(|r| r / self.bin_hz).collect();
        let mut lines: Vec<f64> = Vec::new(); // rates, bins
        for &peak in &peaks {
            if lines.len() >= max {
                break;
            }
            if found.iter().any(|&rate| self.on_comb(peak, rate / frame_chips as f64)) {
                continue;
            }
            let chosen = self.fundamental(peak, m[peak]);
            let rate = self.refined_bin(chosen);
            let near = |r: &f64| (rate - r).abs() <= SAME_RATE * r;
            if m[chosen] < floor || rate * self.bin_hz > max_rate_hz || found.iter().chain(&lines).any(near) {
                continue;
            }
            lines.push(rate);
        }
        lines
            .into_iter()
            .map(|rate| ChipRateLine {
                rate_hz: rate * self.bin_hz,
                prominence: m[rate.round() as usize] / self.median,
            })
            .collect()
    }

    /// Whether bin `peak` holds a multiple of `spacing` (bins), or one folded back by the sampling: the edge
    /// energy changes within a sample, so its lines reach past half the sample rate (`n` bins) and return
    /// at `|k spacing - j n|`.
    fn on_comb(&self, peak: usize, spacing: f64) -> bool {
        let n = 2.0 * (self.magnitude.len() - 1) as f64;
        let near = |f: f64| {
            let k = (f / spacing).round();
            k >= 1.0 && (f - k * spacing).abs() <= LINE_TOLERANCE_BINS
        };
        let peak = peak as f64;
        (0..=ALIASES).any(|j| near(peak + j as f64 * n) || (j > 0 && near(j as f64 * n - peak)))
    }

    /// The strongest bin of the band and its magnitude.
    fn strongest(&self) -> Option<(usize, f64)> {
        let band = &self.magnitude[self.lo..=self.hi];
        let (peak, &strongest) = band.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
        Some((self.lo + peak, strongest))
    }

    /// The lowest sub-multiple of the line at `peak` (of magnitude `strength`) that is itself a strong line:
    /// its stream's chip rate.
    fn fundamental(&self, peak: usize, strength: f64) -> usize {
        let magnitude = &self.magnitude;
        let local_peak = |centre: usize| {
            let from = centre.saturating_sub(2).max(self.lo);
            let to = (centre + 2).min(self.hi);
            (from..=to).max_by(|&a, &b| magnitude[a].total_cmp(&magnitude[b]))
        };
        for k in (2..=8).rev() {
            let centre = (peak as f64 / f64::from(k)).round() as usize;
            if centre < self.lo {
                continue;
            }
            if let Some(p) = local_peak(centre)
                && magnitude[p] >= FUNDAMENTAL_SHARE * strength
            {
                return p;
            }
        }
        peak
    }

    /// The line at bin `chosen`, refined by a parabola through the log magnitudes of its bin and its
    /// neighbours, bins.
    fn refined_bin(&self, chosen: usize) -> f64 {
        let m = &self.magnitude;
        let (a, b, c) = (m[chosen - 1].ln(), m[chosen].ln(), m[chosen + 1].ln());
        let denominator = a - 2.0 * b + c;
        let offset = if denominator.abs() > 1e-12 { (0.5 * (a - c) / denominator).clamp(-0.5, 0.5) } else { 0.0 };
        chosen as f64 + offset
    }

    fn refined_hz(&self, chosen: usize) -> f64 {
        self.refined_bin(chosen) * self.bin_hz
    }
}

/// Samples on each side of an edge that the edge energy averages: two at 44.1 and 48 kHz (a chip at FRAME.md's
/// fastest rate is 5.5 samples there), more at higher rates, so the noise in `e_n` falls with the samples.
fn edge_half_width(sample_rate_hz: f64) -> usize {
    ((sample_rate_hz / 20_000.0) as usize).clamp(1, 8)
}

/// The edge energy `e_n = (mean(x_n .. x_{n+h}) - mean(x_{n-h} .. x_n))^2`, the squared step across `n`.
fn box_edges(samples: &[f32], h: usize) -> Vec<f32> {
    if samples.len() < 2 * h + 1 {
        return Vec::new();
    }
    let mut prefix = Vec::with_capacity(samples.len() + 1);
    let mut sum = 0.0f64;
    prefix.push(0.0);
    for &x in samples {
        sum += f64::from(x);
        prefix.push(sum);
    }
    let scale = 1.0 / h as f64;
    (h..=samples.len() - h)
        .map(|n| {
            let step = (prefix[n + h] - 2.0 * prefix[n] + prefix[n - h]) * scale;
            (step * step) as f32
        })
        .collect()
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
