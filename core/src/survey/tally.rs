//! From a decoder's detections to what a fingerprint records: per beacon, the mean and standard deviation of
//! its good frames' level in dBFS (`20 log10` of the on-minus-off amplitude), and its counts of good and
//! failed frames. A failed frame counts for the beacon the decoder was locked on.
//!
//! Walk mode: the surveyor tags a start and an end and walks between them at a steady pace; the walk's
//! detections are cut into equal spans of time, one a `step_m` of path, and each span becomes a fingerprint
//! at the point the walk had reached at the span's middle (linear in time from start to end).

use std::collections::BTreeMap;

use super::Heard;
use crate::audio::{Detection, amplitude_dbfs};
use crate::frame::BeaconId;

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Counts {
    sum_db: f64,
    sum_sq_db: f64,
    ok: u32,
    bad: u32,
}

/// A beacon enters a fingerprint (or a tracked window) with at least this many good frames, about a tenth
/// of a second of a lamp's 74 frames a second. Fewer are more likely a misreading than a lamp: where two
/// same-rate lamps are about as strong, their sum can read as a third ID that passes its CRC, frame after
/// frame while their phases hold. Measured on three rendered demo offices (seeds 1 to 3, 960 points of 2 s):
/// such IDs reached at most 4 good frames; of the 856 real readings, 14 had 6 or fewer, all where two lamps
/// collide. 8 keeps every other one and no false ID.
pub const DEFAULT_MIN_FRAMES: u32 = 8;

/// Detections gathered beacon by beacon.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tally {
    beacons: BTreeMap<BeaconId, Counts>,
}

impl Tally {
    pub fn add(&mut self, detection: &Detection) {
        let counts = self.beacons.entry(detection.id).or_default();
        if detection.crc_ok {
            let db = amplitude_dbfs(detection.amplitude);
            counts.sum_db += db;
            counts.sum_sq_db += db * db;
            counts.ok += 1;
        } else {
            counts.bad += 1;
        }
    }

    pub fn is_empty(&self) -> bool {
        self.beacons.values().all(|c| c.ok == 0)
    }

    /// `(beacon, good frames, failed frames)`, in ID order.
    pub fn counts(&self) -> impl Iterator<Item = (BeaconId, u32, u32)> + '_ {
        self.beacons.iter().map(|(&id, c)| (id, c.ok, c.bad))
    }

    /// The beacons with at least [`DEFAULT_MIN_FRAMES`] good frames, as a fingerprint records them, in ID
    /// order.
    pub fn heard(&self) -> Vec<Heard> {
        self.heard_min(DEFAULT_MIN_FRAMES)
    }

    /// The beacons with at least `min_frames` good frames (at least one), in ID order.
    pub fn heard_min(&self, min_frames: u32) -> Vec<Heard> {
        self.beacons
            .iter()
            .filter(|(_, c)| c.ok >= min_frames.max(1))
            .map(|(&id, c)| {
                let n = f64::from(c.ok);
                let mean = c.sum_db / n;
                let variance = (c.sum_sq_db / n - mean * mean).max(0.0);
                Heard { id, mean_dbfs: mean, std_db: variance.sqrt(), frames_ok: c.ok, frames_bad: c.bad }
            })
            .collect()
    }
}

/// One stretch of a walk: where it was, over which seconds, and what was heard.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkSpan {
    pub position_m: (f64, f64),
    pub t_s: (f64, f64),
    pub heard: Vec<Heard>,
}

/// A walk from `start_m` at `t_s.0` to `end_m` at `t_s.1`, its detections (times on the same clock) cut into
/// spans of about `step_m` of path each (at least one). Spans that heard nothing are left out.
pub fn spread_walk(
    detections: &[Detection],
    t_s: (f64, f64),
    start_m: (f64, f64),
    end_m: (f64, f64),
    step_m: f64,
) -> Vec<WalkSpan> {
    let (t0, t1) = t_s;
    if t1 <= t0 || !t0.is_finite() || !t1.is_finite() {
        return Vec::new();
    }
    let length = (end_m.0 - start_m.0).hypot(end_m.1 - start_m.1);
    let spans =
        if step_m > 0.0 && length.is_finite() { ((length / step_m).ceil() as usize).clamp(1, 100_000) } else { 1 };
    let span_s = (t1 - t0) / spans as f64;
    let mut tallies = vec![Tally::default(); spans];
    for d in detections.iter().filter(|d| d.t_s >= t0 && d.t_s < t1) {
        let i = (((d.t_s - t0) / span_s) as usize).min(spans - 1);
        tallies[i].add(d);
    }
    tallies
        .into_iter()
        .enumerate()
        .map(|(i, tally)| (i, tally.heard()))
        .filter(|(_, heard)| !heard.is_empty())
        .map(|(i, heard)| {
            let fraction = (i as f64 + 0.5) / spans as f64;
            let at = |a: f64, b: f64| a + (b - a) * fraction;
            WalkSpan {
                position_m: (at(start_m.0, end_m.0), at(start_m.1, end_m.1)),
                t_s: (t0 + i as f64 * span_s, t0 + (i + 1) as f64 * span_s),
                heard,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detection(t_s: f64, id: u16, dbfs: f64, crc_ok: bool) -> Detection {
        Detection {
            t_s,
            id: BeaconId::Manchester(id),
            crc_ok,
            amplitude: 10f64.powf(dbfs / 20.0),
            confidence: 1.0,
            chip_rate_hz: 4000.0,
            under: 0,
        }
    }

    #[test]
    fn a_tally_keeps_the_mean_and_spread_of_good_frames_in_db() {
        let mut tally = Tally::default();
        for (i, db) in [-30.0, -32.0, -28.0, -30.0].into_iter().enumerate() {
            tally.add(&detection(i as f64, 5, db, true));
        }
        tally.add(&detection(5.0, 5, -90.0, false));
        tally.add(&detection(6.0, 7, -90.0, false));
        assert!(tally.heard().is_empty(), "four good frames are fewer than DEFAULT_MIN_FRAMES");
        let heard = tally.heard_min(1);
        assert_eq!(heard.len(), 1, "a beacon with only failed frames is not heard");
        let h = &heard[0];
        assert!((h.mean_dbfs + 30.0).abs() < 1e-9);
        assert!((h.std_db - 2f64.sqrt()).abs() < 1e-9);
        assert_eq!((h.frames_ok, h.frames_bad), (4, 1));
        assert_eq!(tally.counts().collect::<Vec<_>>().len(), 2);
    }

    #[test]
    fn a_walk_spreads_its_frames_over_the_path_by_time() {
        // 4 m in 8 s, a frame every 0.1 s whose level says where it was (the x coordinate, in dB).
        let detections: Vec<Detection> = (0..80)
            .map(|i| {
                let t = 10.0 + f64::from(i) * 0.1;
                detection(t, 5, -50.0 + (t - 10.0) / 2.0, true)
            })
            .collect();
        let spans = spread_walk(&detections, (10.0, 18.0), (0.0, 1.0), (4.0, 1.0), 1.0);
        assert_eq!(spans.len(), 4);
        for (i, span) in spans.iter().enumerate() {
            let x = i as f64 + 0.5;
            assert!((span.position_m.0 - x).abs() < 1e-9 && (span.position_m.1 - 1.0).abs() < 1e-9);
            // The level at the span's middle, within the 0.05 dB of the frame grid.
            assert!((span.heard[0].mean_dbfs - (-50.0 + x)).abs() < 0.06, "{span:?}");
            assert_eq!(span.heard[0].frames_ok, 20);
        }
        assert!(spread_walk(&detections, (18.0, 10.0), (0.0, 0.0), (1.0, 0.0), 1.0).is_empty());
    }
}
