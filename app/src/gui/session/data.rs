//! The data the panels draw, kept by the window between frames: a copy of the capture's last seconds, the
//! table of beacons heard, the level meter, and the frozen window the debugger works on. No drawing here.

use std::collections::BTreeMap;

use lumisurvey_core::audio::{
    ChipMark, DecoderConfig, Detection, FrameMark, PaperDecoder, PaperTrace, Spectrum, amplitude_dbfs, frame_marks,
    guess_chip_rate_hz, spectrum,
};
use lumisurvey_core::frame::{BeaconId, Mode};

use crate::capture::Scope;

/// A stretch of the capture: its samples, the chips the decoder read and the frames it found, with times
/// as absolute sample indices from the capture's first sample.
#[derive(Debug, Clone, Default)]
pub struct Window {
    pub sample_rate_hz: f64,
    pub first_sample: u64,
    pub samples: Vec<f32>,
    pub chips: Vec<ChipMark>,
    pub detections: Vec<Detection>,
}

impl Window {
    /// Copies the last `seconds` of `scope` into `self`, reusing its buffers; chips and detections from a
    /// frame's length earlier too, so that a frame cut by the window's start is still drawn.
    pub fn copy_from(&mut self, scope: &Scope, seconds: f64) {
        self.sample_rate_hz = scope.sample_rate_hz;
        let end = scope.written();
        let start = end.saturating_sub((seconds * scope.sample_rate_hz).round() as u64);
        self.first_sample = scope.copy_samples(start, end, &mut self.samples);
        let (from, to) = (self.first_sample as f64 - LONGEST_FRAME_S * self.sample_rate_hz, end as f64);
        self.chips.clear();
        self.chips.extend(scope.chips_in(from, to));
        self.detections.clear();
        self.detections.extend(scope.detections_in(from / self.sample_rate_hz, to / self.sample_rate_hz));
    }

    pub fn start_s(&self) -> f64 {
        self.first_sample as f64 / self.sample_rate_hz.max(1.0)
    }

    pub fn end_s(&self) -> f64 {
        (self.first_sample + self.samples.len() as u64) as f64 / self.sample_rate_hz.max(1.0)
    }

    /// The sample at time `t_s`, if held.
    pub fn index_at(&self, t_s: f64) -> Option<usize> {
        let i = (t_s * self.sample_rate_hz).round() - self.first_sample as f64;
        (i >= 0.0 && (i as usize) < self.samples.len()).then_some(i as usize)
    }

    /// The samples between two times (clamped to the window).
    pub fn slice_s(&self, from_s: f64, to_s: f64) -> &[f32] {
        let clamp = |t: f64| {
            ((t * self.sample_rate_hz).round() - self.first_sample as f64).clamp(0.0, self.samples.len() as f64)
                as usize
        };
        let (a, b) = (clamp(from_s.min(to_s)), clamp(from_s.max(to_s)));
        &self.samples[a..b]
    }
}

/// The longest frame of FRAME.md: 64 pattern bits at 1000 chips a second.
const LONGEST_FRAME_S: f64 = 0.064;

/// Min/max decimation of the samples between `from_s` and `to_s` into `buckets` columns: two points a
/// column, `(t, min)` then `(t, max)`, which a line draws as the signal's envelope. With fewer samples than
/// columns, the samples themselves.
pub fn envelope(window: &Window, from_s: f64, to_s: f64, buckets: usize, out: &mut Vec<[f64; 2]>) {
    out.clear();
    let fs = window.sample_rate_hz;
    if window.samples.is_empty() || fs <= 0.0 || to_s <= from_s {
        return;
    }
    let first = window.first_sample as f64;
    let a = ((from_s * fs).floor() - first).max(0.0) as usize;
    let b = (((to_s * fs).ceil() - first).max(0.0) as usize + 1).min(window.samples.len());
    if a >= b {
        return;
    }
    let samples = &window.samples[a..b];
    let t = |i: usize| (first + (a + i) as f64) / fs;
    let buckets = buckets.max(1);
    if samples.len() <= 2 * buckets {
        out.extend(samples.iter().enumerate().map(|(i, &x)| [t(i), f64::from(x)]));
        return;
    }
    let per = samples.len() as f64 / buckets as f64;
    for k in 0..buckets {
        let (i0, i1) = ((k as f64 * per) as usize, (((k + 1) as f64 * per) as usize).min(samples.len()));
        let Some(part) = samples.get(i0..i1).filter(|p| !p.is_empty()) else { continue };
        let (lo, hi) = part.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let tk = t(i0);
        out.push([tk, f64::from(lo)]);
        out.push([tk, f64::from(hi)]);
    }
}

/// The level meter: the last 100 ms's peak and RMS, and whether anything clipped in the last two seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Meter {
    pub peak_dbfs: f64,
    pub rms_dbfs: f64,
    /// Capture time of the last clipped sample, seconds.
    pub clipped_at_s: Option<f64>,
}

/// A sample this close to full scale counts as clipped (16-bit full scale is 32767/32768).
pub const CLIP_LEVEL: f32 = 0.999;
/// How long the clipping indicator stays lit, seconds.
pub const CLIP_HOLD_S: f64 = 2.0;

impl Meter {
    pub fn update(&mut self, window: &Window) {
        let n = ((0.1 * window.sample_rate_hz) as usize).min(window.samples.len());
        let last = &window.samples[window.samples.len() - n..];
        if last.is_empty() {
            return;
        }
        let peak = last.iter().fold(0.0f32, |m, &x| m.max(x.abs()));
        let power = last.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>() / last.len() as f64;
        self.peak_dbfs = amplitude_dbfs(f64::from(peak));
        self.rms_dbfs = amplitude_dbfs(power.sqrt());
        if let Some(i) = last.iter().rposition(|x| x.abs() >= CLIP_LEVEL) {
            let at = window.first_sample + (window.samples.len() - n + i) as u64;
            self.clipped_at_s = Some(at as f64 / window.sample_rate_hz);
        }
    }

    pub fn is_clipping(&self, now_s: f64) -> bool {
        self.clipped_at_s.is_some_and(|t| now_s - t < CLIP_HOLD_S)
    }
}

/// One beacon in the table of beacons heard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeaconRow {
    pub frames_ok: u64,
    pub frames_bad: u64,
    /// Mean on-minus-off level of the last good frames (an exponential mean over about ten), full scale.
    pub amplitude: f64,
    /// Capture time of the last frame, seconds.
    pub last_heard_s: f64,
    pub chip_rate_hz: f64,
}

impl BeaconRow {
    pub fn amplitude_dbfs(&self) -> f64 {
        amplitude_dbfs(self.amplitude)
    }
}

/// The beacons heard since the capture started, in ID order.
#[derive(Debug, Clone, Default)]
pub struct BeaconTable {
    pub rows: BTreeMap<BeaconId, BeaconRow>,
}

impl BeaconTable {
    pub fn add(&mut self, d: &Detection) {
        let row = self.rows.entry(d.id).or_insert(BeaconRow {
            frames_ok: 0,
            frames_bad: 0,
            amplitude: d.amplitude,
            last_heard_s: d.t_s,
            chip_rate_hz: d.chip_rate_hz,
        });
        row.last_heard_s = row.last_heard_s.max(d.t_s);
        if d.crc_ok {
            row.frames_ok += 1;
            row.amplitude += 0.1 * (d.amplitude - row.amplitude);
            row.chip_rate_hz += 0.1 * (d.chip_rate_hz - row.chip_rate_hz);
        } else {
            row.frames_bad += 1;
        }
    }

    /// The chip rate of the beacon heard last, if any has chips.
    pub fn latest_chip_rate_hz(&self) -> Option<f64> {
        self.rows
            .iter()
            .filter(|(id, _)| !matches!(id, BeaconId::Tone(_)))
            .max_by(|a, b| a.1.last_heard_s.total_cmp(&b.1.last_heard_s))
            .map(|(_, r)| r.chip_rate_hz)
    }
}

/// A window held still for the debugger, with what the decoders make of it.
#[derive(Debug, Clone)]
pub struct Frozen {
    pub window: Window,
    pub frames: Vec<FrameMark>,
    /// The paper decoder's Eq. 2 score over start points (not for `tone`).
    pub paper: Option<PaperTrace>,
    pub spectrum: Spectrum,
    pub mode: Mode,
    /// "Guess chip rate": `None` until asked, then the guess or nothing found.
    pub guessed_chip_rate_hz: Option<Option<f64>>,
}

impl Frozen {
    pub fn new(window: Window, decoder: &DecoderConfig) -> Self {
        let fs = window.sample_rate_hz;
        let config = DecoderConfig { sample_rate_hz: fs, ..*decoder }.check();
        let tone_frame = config.as_ref().map_or(0.0, |c| c.frame_duration_s() * fs);
        let frames = frame_marks(&window.chips, &window.detections, fs, decoder.pattern_bits, tone_frame);
        let paper = config.ok().and_then(|c| PaperDecoder::new(&c).ok()).map(|p| p.trace(&window.samples));
        let spectrum = spectrum(&window.samples, fs);
        Self { window, frames, paper, spectrum, mode: decoder.mode, guessed_chip_rate_hz: None }
    }

    pub fn guess_chip_rate(&mut self) -> Option<f64> {
        let guess = guess_chip_rate_hz(&self.window.samples, self.window.sample_rate_hz);
        self.guessed_chip_rate_hz = Some(guess);
        guess
    }

    /// The frames' bits as text: one line a frame, its start time, ID, CRC verdict and bits.
    pub fn bits_text(&self) -> String {
        let fs = self.window.sample_rate_hz;
        let mut text = String::from("# start_s\tid\tcrc\tbits\n");
        for f in &self.frames {
            let verdict = if f.crc_ok { "ok" } else { "bad" };
            text.push_str(&format!("{:.6}\t{}\t{verdict}\t{}\n", f.start_sample / fs, f.id, f.bits_text()));
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(n: usize) -> Window {
        Window {
            sample_rate_hz: 1000.0,
            first_sample: 500,
            samples: (0..n).map(|i| i as f32 / n as f32).collect(),
            ..Window::default()
        }
    }

    #[test]
    fn envelope_keeps_every_extreme_and_few_points() {
        let mut w = ramp(10_000);
        w.samples[5_000] = 3.0;
        w.samples[7_777] = -2.0;
        let mut out = Vec::new();
        envelope(&w, w.start_s(), w.end_s(), 800, &mut out);
        assert!(out.len() <= 1600);
        let max = out.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        let min = out.iter().map(|p| p[1]).fold(f64::MAX, f64::min);
        assert_eq!((max, min), (3.0, -2.0));
        assert!(out.windows(2).all(|p| p[0][0] <= p[1][0]), "time goes forward");
        // Zoomed in, the samples themselves.
        envelope(&w, 1.0, 1.01, 800, &mut out);
        assert_eq!(out.len(), 11);
        assert!((out[0][0] - 1.0).abs() < 1e-12 && (out[0][1] - 0.05).abs() < 1e-6, "{:?}", out[0]);
        envelope(&Window::default(), 0.0, 1.0, 10, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn window_indexes_by_absolute_time() {
        let w = ramp(1000);
        assert_eq!(w.index_at(0.5), Some(0));
        assert_eq!(w.index_at(0.4), None);
        assert_eq!(w.slice_s(0.6, 0.5).len(), 100);
        assert_eq!(w.slice_s(0.0, 99.0).len(), 1000);
    }

    #[test]
    fn meter_reads_level_and_latches_clipping() {
        let mut w = Window { sample_rate_hz: 1000.0, samples: vec![0.5; 1000], ..Window::default() };
        w.samples[990] = -1.0;
        let mut m = Meter::default();
        m.update(&w);
        assert!((m.peak_dbfs - 0.0).abs() < 1e-9);
        assert!((m.rms_dbfs - amplitude_dbfs((0.99 * 0.25 + 0.01f64).sqrt())).abs() < 1e-6);
        assert!(m.is_clipping(1.5) && !m.is_clipping(3.0));
    }
}
