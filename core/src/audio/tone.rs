//! `tone` beacons: each LED a 50 % square wave at a frequency of its own, 1000 to 8000 Hz.
//!
//! The signal is cut into blocks of about 43 ms (a power of two of samples, back to back, at absolute
//! positions so any chunking gives the same blocks), Hann-windowed and transformed. A peak is a beacon's
//! tone when it stands 18 dB above the band's median (the noise floor), stands 10 dB above the spectrum at
//! 100 and 120 Hz on either side (mains flicker is a comb of harmonics 100 or 120 Hz apart, a beacon a lone
//! line), and is not the 3rd or 5th harmonic of a stronger tone (a square wave has them), nor of a local
//! maximum of the spectrum stronger than itself at a third or a fifth of its frequency (a fundamental refused
//! for what surrounds it, as under a Manchester lamp, still makes its harmonics). Its frequency is
//! refined by a parabola through the log magnitudes of the peak bin and its neighbours; its amplitude is the
//! peak over the Hann window's gain at that offset, `W(delta) = sinc(delta) / (1 - delta^2)`. A square wave of
//! on-minus-off swing `a` has a fundamental of amplitude `2a / pi`, so `a = (pi / 2) A`.
//!
//! A tone is reported once its frequency holds within 0.5 % over two blocks in a row (at least 85 periods,
//! more than FRAME.md's 20), then once a block while it lasts. Several tones at once are all reported.

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use super::report::Detection;
use crate::frame::{BeaconId, TONE_RANGE_HZ};

const PEAK_OVER_FLOOR_DB: f64 = 18.0;
const PEAK_OVER_COMB_DB: f64 = 10.0;
const MAX_TRACKS: usize = 32;

/// Samples in an analysis block at `sample_rate_hz`: the power of two nearest above 40 ms.
pub(crate) fn block_samples(sample_rate_hz: f64) -> usize {
    ((0.04 * sample_rate_hz).ceil() as usize).next_power_of_two().max(256)
}

/// Samples between the starts of two blocks: blocks follow one another without overlap.
pub(crate) fn hop_samples(sample_rate_hz: f64) -> usize {
    block_samples(sample_rate_hz)
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Peak {
    frequency_hz: f64,
    amplitude: f64,
    over_floor_db: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    frequency_hz: f64,
    id: Option<BeaconId>,
    seen: u32,
    missed: u32,
    matched: bool,
}

/// The streaming tone decoder.
pub struct ToneDecoder {
    sample_rate_hz: f64,
    inverted: bool,
    block: usize,
    ring: Vec<f32>,
    written: u64,
    next_block_end: u64,
    fft: Arc<dyn Fft<f32>>,
    window: Vec<f32>,
    spectrum: Vec<Complex<f32>>,
    scratch: Vec<Complex<f32>>,
    magnitudes: Vec<f32>,
    sorted: Vec<f32>,
    peaks: Vec<Peak>,
    tracks: Vec<Track>,
}

impl std::fmt::Debug for ToneDecoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ToneDecoder")
            .field("sample_rate_hz", &self.sample_rate_hz)
            .field("block", &self.block)
            .field("tracks", &self.tracks)
            .finish_non_exhaustive()
    }
}

impl Clone for ToneDecoder {
    fn clone(&self) -> Self {
        let mut d = Self::new(self.sample_rate_hz, self.inverted);
        d.ring.clone_from(&self.ring);
        d.written = self.written;
        d.next_block_end = self.next_block_end;
        d.tracks.clone_from(&self.tracks);
        d
    }
}

impl ToneDecoder {
    pub fn new(sample_rate_hz: f64, inverted: bool) -> Self {
        let block = block_samples(sample_rate_hz);
        let fft = FftPlanner::<f32>::new().plan_fft_forward(block);
        let window = (0..block)
            .map(|i| (0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / block as f64).cos()) as f32)
            .collect();
        let scratch = vec![Complex::default(); fft.get_inplace_scratch_len()];
        Self {
            sample_rate_hz,
            inverted,
            block,
            ring: vec![0.0; block],
            written: 0,
            next_block_end: block as u64,
            fft,
            window,
            spectrum: vec![Complex::default(); block],
            scratch,
            magnitudes: vec![0.0; block / 2],
            sorted: Vec::with_capacity(block / 2),
            peaks: Vec::with_capacity(MAX_TRACKS * 2),
            tracks: Vec::with_capacity(MAX_TRACKS),
        }
    }

    pub fn reset(&mut self) {
        *self = Self::new(self.sample_rate_hz, self.inverted);
    }

    pub(crate) fn config(&self) -> super::ValidConfig {
        super::ValidConfig(super::DecoderConfig {
            mode: crate::frame::Mode::Tone,
            inverted: self.inverted,
            ..super::DecoderConfig::new(self.sample_rate_hz)
        })
    }

    pub fn push(&mut self, samples: &[f32], out: &mut Vec<Detection>) {
        for &x in samples {
            let at = self.written as usize % self.block;
            self.ring[at] = if x.is_nan() { 0.0 } else { x.clamp(-super::chips::MAX_SAMPLE, super::chips::MAX_SAMPLE) };
            self.written += 1;
            if self.written == self.next_block_end {
                self.analyse_block(out);
                self.next_block_end += hop_samples(self.sample_rate_hz) as u64;
            }
        }
    }

    fn bin_hz(&self) -> f64 {
        self.sample_rate_hz / self.block as f64
    }

    fn analyse_block(&mut self, out: &mut Vec<Detection>) {
        let n = self.block;
        let start = self.written as usize % n; // the oldest sample of the block
        for i in 0..n {
            self.spectrum[i] = Complex::new(self.ring[(start + i) % n] * self.window[i], 0.0);
        }
        self.fft.process_with_scratch(&mut self.spectrum, &mut self.scratch);
        for (m, c) in self.magnitudes.iter_mut().zip(&self.spectrum) {
            *m = c.norm_sqr().sqrt();
        }
        self.find_peaks();
        let block_start_s = (self.written - n as u64) as f64 / self.sample_rate_hz;
        self.follow_tracks(block_start_s, out);
    }

    fn find_peaks(&mut self) {
        let bin_hz = self.bin_hz();
        let lo = ((TONE_RANGE_HZ.0 * 0.97 / bin_hz).floor() as usize).max(2);
        let hi = ((TONE_RANGE_HZ.1 * 1.03).min(0.45 * self.sample_rate_hz) / bin_hz).ceil() as usize;
        let hi = hi.min(self.magnitudes.len() - 3);
        self.peaks.clear();
        if hi <= lo {
            return;
        }
        self.sorted.clear();
        self.sorted.extend_from_slice(&self.magnitudes[lo..hi]);
        let mid = self.sorted.len() / 2;
        let floor = f64::from(*self.sorted.select_nth_unstable_by(mid, f32::total_cmp).1).max(1e-12);
        let m = |k: usize| f64::from(self.magnitudes[k]);
        let near = |hz: f64| -> f64 {
            let k = (hz / bin_hz).round() as usize;
            if k < 1 || k + 1 >= self.magnitudes.len() { 0.0 } else { m(k - 1).max(m(k)).max(m(k + 1)) }
        };
        let min_peak = floor * 10f64.powf(PEAK_OVER_FLOOR_DB / 20.0);
        for k in lo..hi {
            let c = m(k);
            if c < min_peak || c <= m(k - 1) || c < m(k + 1) {
                continue;
            }
            let (l, r) = (m(k - 1).max(1e-30).ln(), m(k + 1).max(1e-30).ln());
            let cl = c.ln();
            let denom = l - 2.0 * cl + r;
            let delta = if denom.abs() > 1e-12 { (0.5 * (l - r) / denom).clamp(-0.5, 0.5) } else { 0.0 };
            let frequency_hz = (k as f64 + delta) * bin_hz;
            let comb = [-120.0, -100.0, 100.0, 120.0].iter().map(|d| near(frequency_hz + d)).fold(0.0, f64::max);
            if comb > 0.0 && 20.0 * (c / comb).log10() < PEAK_OVER_COMB_DB {
                continue;
            }
            let gain = hann_gain(delta) * self.block as f64 / 4.0;
            if self.peaks.len() < self.peaks.capacity() {
                self.peaks.push(Peak { frequency_hz, amplitude: c / gain, over_floor_db: 20.0 * (c / floor).log10() });
            }
        }
        // Odd harmonics of a stronger tone (a square wave has them, and those above half the sample rate
        // fold back into the band) are not tones of their own.
        let peaks = &self.peaks;
        let fs = self.sample_rate_hz;
        let is_harmonic = |p: &Peak| {
            peaks.iter().any(|q| {
                q.amplitude > 1.5 * p.amplitude
                    && (3..64).step_by(2).any(|h| {
                        let folded = (f64::from(h) * q.frequency_hz).rem_euclid(fs);
                        let folded = folded.min(fs - folded);
                        (folded - p.frequency_hz).abs() < 0.005 * p.frequency_hz
                    })
            })
        };
        // A fundamental refused for its surroundings (another beacon's spectrum around it, as a Manchester
        // lamp's is around 2 kHz) still makes its harmonics: a peak with a local maximum at a third or a fifth
        // of its frequency stronger than itself is one of them, not a tone of its own.
        let below = |p: &Peak| {
            [3.0, 5.0].iter().any(|h| {
                let k = (p.frequency_hz / h / bin_hz).round() as usize;
                let lowest = (TONE_RANGE_HZ.0 * 0.97 / bin_hz).floor() as usize;
                let at = p.amplitude * hann_gain(0.0) * self.block as f64 / 4.0;
                k >= lowest.max(1) && k + 1 < self.magnitudes.len() && {
                    let c = (k - 1..=k + 1).map(m).fold(0.0, f64::max);
                    let local = (k - 1..=k + 1).any(|j| m(j) == c && m(j) >= m(j - 1) && m(j) >= m(j + 1));
                    local && c > 1.5 * at
                }
            })
        };
        let mut keep = [true; MAX_TRACKS * 2];
        for (k, p) in keep.iter_mut().zip(peaks) {
            *k = !is_harmonic(p) && !below(p);
        }
        let mut i = 0;
        self.peaks.retain(|_| {
            i += 1;
            keep[i - 1]
        });
    }

    fn follow_tracks(&mut self, block_start_s: f64, out: &mut Vec<Detection>) {
        for t in &mut self.tracks {
            t.matched = false;
        }
        for peak in &self.peaks {
            let close =
                self.tracks.iter().position(|t| (t.frequency_hz - peak.frequency_hz).abs() < 0.015 * peak.frequency_hz);
            let index = match close {
                Some(i) => {
                    let t = &mut self.tracks[i];
                    let stable = (t.frequency_hz - peak.frequency_hz).abs() < 0.005 * peak.frequency_hz;
                    t.seen = if stable { t.seen + 1 } else { 1 };
                    t.frequency_hz = peak.frequency_hz;
                    t.missed = 0;
                    t.matched = true;
                    i
                }
                None if self.tracks.len() < MAX_TRACKS => {
                    let t = Track { frequency_hz: peak.frequency_hz, id: None, seen: 1, missed: 0, matched: true };
                    self.tracks.push(t);
                    self.tracks.len() - 1
                }
                None => continue,
            };
            let track = &mut self.tracks[index];
            if track.seen >= 2 {
                let id = *track.id.get_or_insert_with(|| BeaconId::tone_from_measured(track.frequency_hz));
                out.push(Detection {
                    t_s: block_start_s,
                    id,
                    crc_ok: true,
                    amplitude: peak.amplitude * std::f64::consts::FRAC_PI_2,
                    confidence: (1.0 - 10f64.powf(-(peak.over_floor_db - 12.0) / 10.0)).clamp(0.0, 1.0),
                    chip_rate_hz: 2.0 * track.frequency_hz,
                    under: 0,
                });
            }
        }
        for t in &mut self.tracks {
            if !t.matched {
                t.missed += 1;
            }
        }
        self.tracks.retain(|t| t.missed <= 2);
    }
}

/// The Hann window's response to a sinusoid `delta` bins off a bin centre, relative to on the centre.
fn hann_gain(delta: f64) -> f64 {
    if delta.abs() < 1e-9 {
        return 1.0;
    }
    let x = std::f64::consts::PI * delta;
    (x.sin() / x) / (1.0 - delta * delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hann_gain_is_the_known_scalloping() {
        // Half a bin off: the Hann window loses 1.42 dB.
        assert!((20.0 * hann_gain(0.5).log10() + 1.424).abs() < 0.01);
    }

    #[test]
    fn a_tone_under_a_stronger_manchester_lamp_is_never_read_as_its_harmonic() {
        use crate::sim::{AudioScenario, Beacon};
        // f:2500 6 dB under 0x1a2b: the Manchester lamp's spectrum round 2 kHz hides the fundamental, and its
        // third harmonic, 7500 Hz, stands alone. Seen before the check: f:7500 in 62 blocks of 3 s.
        for seed in 1..=4 {
            let manchester = Beacon { clock_ppm: 300.0, ..Beacon::new(BeaconId::Manchester(0x1a2b)) };
            let tone = Beacon { clock_ppm: -200.0, start_chip: 0.3, ..Beacon::new(BeaconId::Tone(2500)) };
            let scenario =
                AudioScenario { seconds: 3.0, seed, others: vec![(tone, -26.0)], ..AudioScenario::new(manchester) };
            let mut decoder = ToneDecoder::new(48_000.0, false);
            let mut found = Vec::new();
            decoder.push(&scenario.render(), &mut found);
            let wrong: Vec<_> = found.iter().filter(|d| d.id != BeaconId::Tone(2500)).map(|d| d.id).collect();
            assert!(wrong.is_empty(), "seed {seed}: tones never sent: {wrong:?}");
        }
    }
}
