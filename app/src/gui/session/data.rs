//! What the session keeps of the capture between frames: a copy of its last seconds, the table of beacons
//! heard, and the level meter. No drawing here.

use std::collections::BTreeMap;

use lumisurvey_core::audio::{ChipMark, Detection, amplitude_dbfs};
use lumisurvey_core::frame::BeaconId;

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

/// What the level meter says: nothing when no samples come (a stopped, failed or silent device), "silence"
/// for samples that are all zero (a muted input: not -200 dBFS), else the peak and RMS of the last 100 ms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    NoSignal,
    Silence,
    Level { peak_dbfs: f64, rms_dbfs: f64 },
}

impl Meter {
    /// The reading, given whether the source is delivering samples now.
    pub fn reading(&self, delivering: bool) -> Reading {
        if !delivering {
            Reading::NoSignal
        } else if self.peak_dbfs <= amplitude_dbfs(0.0) {
            Reading::Silence
        } else {
            Reading::Level { peak_dbfs: self.peak_dbfs, rms_dbfs: self.rms_dbfs }
        }
    }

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
    /// Stronger beacons cancelled before its last good frame was read: 0 when heard directly.
    pub under: u8,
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
            under: d.under,
        });
        row.last_heard_s = row.last_heard_s.max(d.t_s);
        if d.crc_ok {
            row.frames_ok += 1;
            row.amplitude += 0.1 * (d.amplitude - row.amplitude);
            row.chip_rate_hz += 0.1 * (d.chip_rate_hz - row.chip_rate_hz);
            row.under = d.under;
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

/// A window of `n` samples rising from 0 to 1 at 1 kHz, from sample 500: for tests of what reads a window.
#[cfg(test)]
pub fn ramp(n: usize) -> Window {
    Window {
        sample_rate_hz: 1000.0,
        first_sample: 500,
        samples: (0..n).map(|i| i as f32 / n as f32).collect(),
        ..Window::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!(matches!(m.reading(true), Reading::Level { .. }));
        assert_eq!(m.reading(false), Reading::NoSignal, "no samples coming: no level, whatever was last seen");
        let mut silent = Meter::default();
        silent.update(&Window { samples: vec![0.0; 4800], ..ramp(10) });
        assert_eq!(silent.reading(true), Reading::Silence, "digital silence is not -200 dBFS");
    }
}
