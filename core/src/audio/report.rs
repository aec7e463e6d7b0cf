//! What the decoders say: one [`Detection`] a frame, and per beacon a [`BeaconSummary`], gathered in a
//! [`Report`] whose JSON form is the `decode-audio --json` contract.

use serde::Serialize;

use crate::frame::{BeaconId, Mode};

/// One frame (or, for `nrz-pattern`, one period; for `tone`, one analysis block) of one beacon.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Detection {
    /// Start of the frame, seconds from the first sample.
    pub t_s: f64,
    pub id: BeaconId,
    /// The frame passed its check: CRC (`manchester`), agreement with the locked pattern (`nrz-pattern`),
    /// a stable frequency (`tone`). A failed frame names the beacon the decoder was locked on.
    pub crc_ok: bool,
    /// On-minus-off level of the beacon in this frame, full-scale units.
    pub amplitude: f64,
    /// Estimated probability that the frame was read right, from each bit's margin over the noise.
    pub confidence: f64,
    /// The chip rate the decoder measured over this frame, chips a second.
    pub chip_rate_hz: f64,
    /// How many stronger beacons were cancelled before this frame was read (manchester): 0 for a beacon
    /// heard directly, 1 for one found under another, and so on.
    pub under: u8,
}

/// One beacon over the whole capture.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BeaconSummary {
    pub id: BeaconId,
    pub frames_ok: usize,
    pub frames_bad: usize,
    /// Mean on-minus-off level over the good frames, full-scale units.
    pub amplitude: f64,
    /// `20 log10(amplitude)`.
    pub amplitude_dbfs: f64,
    pub first_s: f64,
    pub last_s: f64,
    /// The fewest stronger beacons cancelled before one of its good frames was read: 0 if it was heard
    /// directly at some point, 1 or more if only found under another.
    pub under: u8,
    /// The chip rate measured over its good frames, chips a second (for `tone`, twice its frequency).
    pub chip_rate_hz: f64,
}

/// The result of decoding one capture.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    pub sample_rate_hz: f64,
    pub samples: usize,
    pub decoder: &'static str,
    pub mode: Mode,
    /// The chip rate measured over the good frames (the nominal one if none was decoded); for `tone`, the
    /// nominal rate given. With several rates, the first.
    pub chip_rate_hz: f64,
    /// Each chip rate decoded, as `chip_rate_hz` (one entry unless several were asked for).
    pub chip_rates_hz: Vec<f64>,
    pub beacons: Vec<BeaconSummary>,
    pub detections: Vec<Detection>,
}

/// The mean chip rate over the good detections: frames' mean period, so the harmonic mean of their rates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct RateMeter {
    period_s_sum: f64,
    frames: u64,
}

impl RateMeter {
    /// Counts `d` if it is good.
    pub fn add(&mut self, d: &Detection) {
        if d.crc_ok && d.chip_rate_hz > 0.0 {
            self.period_s_sum += 1.0 / d.chip_rate_hz;
            self.frames += 1;
        }
    }

    /// The mean rate, once a good frame was counted.
    pub fn rate_hz(&self) -> Option<f64> {
        (self.frames > 0).then(|| self.frames as f64 / self.period_s_sum)
    }
}

/// `20 log10(amplitude)`, floored at -200 dBFS for a zero amplitude.
pub fn amplitude_dbfs(amplitude: f64) -> f64 {
    if amplitude > 0.0 { 20.0 * amplitude.log10() } else { -200.0 }
}

/// Gathers detections into one summary per beacon, in order of first appearance. A beacon appears only with
/// at least one good frame; its span runs from its first to its last frame, good or bad.
pub fn summarize(detections: &[Detection], frame_duration_s: f64) -> Vec<BeaconSummary> {
    summarize_with(detections, |_| frame_duration_s)
}

/// As [`summarize`], a beacon's frames lasting `frame_duration_s(its mean chip rate)`.
pub fn summarize_with(detections: &[Detection], frame_duration_s: impl Fn(f64) -> f64) -> Vec<BeaconSummary> {
    let mut order: Vec<BeaconId> = Vec::new();
    for d in detections.iter().filter(|d| d.crc_ok) {
        if !order.contains(&d.id) {
            order.push(d.id);
        }
    }
    order
        .into_iter()
        .map(|id| {
            let mine = || detections.iter().filter(move |d| d.id == id);
            let good: Vec<&Detection> = mine().filter(|d| d.crc_ok).collect();
            let amplitude = good.iter().map(|d| d.amplitude).sum::<f64>() / good.len() as f64;
            let first_s = mine().map(|d| d.t_s).fold(f64::INFINITY, f64::min);
            let mut rate = RateMeter::default();
            good.iter().for_each(|d| rate.add(d));
            let chip_rate_hz = rate.rate_hz().unwrap_or(0.0);
            let last_s = mine().map(|d| d.t_s).fold(f64::NEG_INFINITY, f64::max) + frame_duration_s(chip_rate_hz);
            BeaconSummary {
                id,
                frames_ok: good.len(),
                frames_bad: mine().count() - good.len(),
                amplitude,
                amplitude_dbfs: amplitude_dbfs(amplitude),
                first_s,
                last_s,
                under: good.iter().map(|d| d.under).min().unwrap_or(0),
                chip_rate_hz,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(t_s: f64, id: u16, crc_ok: bool, amplitude: f64) -> Detection {
        Detection {
            t_s,
            id: BeaconId::manchester(id).unwrap(),
            crc_ok,
            amplitude,
            confidence: 1.0,
            chip_rate_hz: 4000.0,
            under: 0,
        }
    }

    #[test]
    fn summaries_count_and_average_per_beacon() {
        let d = [
            det(0.0, 0x1234, true, 0.1),
            det(0.01, 0x1234, false, 0.5),
            det(0.02, 0x1234, true, 0.3),
            det(1.0, 0xbeef, true, 0.01),
            det(1.5, 0x0777, false, 0.01),
        ];
        let s = summarize(&d, 0.01);
        assert_eq!(s.len(), 2, "a beacon with no good frame is not a beacon");
        assert_eq!((s[0].frames_ok, s[0].frames_bad), (2, 1));
        assert!((s[0].amplitude - 0.2).abs() < 1e-12);
        assert!((s[0].amplitude_dbfs - 20.0 * 0.2f64.log10()).abs() < 1e-12);
        assert!((s[0].last_s - 0.03).abs() < 1e-12);
        assert_eq!(s[1].id.to_string(), "0xbeef");
        assert!((s[1].amplitude_dbfs + 40.0).abs() < 1e-9);
    }
}
