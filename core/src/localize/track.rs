//! Tracking a receiver through a recording: the recording is decoded once, then every `step_s` the good
//! frames that started in the window `(t - window_s, t]` are tallied as a tag's are (each beacon's mean level
//! in dBFS over its good frames, with at least `min_frames` of them) and that query is located on the map.
//! A step whose window heard nothing the map knows has no estimate.
//!
//! The estimate at `t` describes the whole window, so on a walk it lags the receiver by about half a window
//! (a 2 s window at 1 m/s: about 1 m); a shorter window lags less and hears fewer frames.

use super::{Config, Estimate, Map};
use crate::audio::Detection;
use crate::frame::BeaconId;
use crate::survey::tally::{DEFAULT_MIN_FRAMES, Tally};

/// How a recording is cut into queries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackConfig {
    /// Seconds of frames behind each estimate.
    pub window_s: f64,
    /// Seconds between estimates.
    pub step_s: f64,
    pub min_frames: u32,
    pub locate: Config,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self { window_s: 2.0, step_s: 0.5, min_frames: DEFAULT_MIN_FRAMES, locate: Config::default() }
    }
}

/// One estimate of a track.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The window's end, seconds from the recording's first sample.
    pub t_s: f64,
    /// What the window heard: each beacon and its mean level, dBFS, in ID order.
    pub heard: Vec<(BeaconId, f64)>,
    pub estimate: Option<Estimate>,
}

/// What the window `(end_s - window_s, end_s]` heard, from `detections` sorted by time.
pub fn window_query(detections: &[Detection], end_s: f64, window_s: f64, min_frames: u32) -> Vec<(BeaconId, f64)> {
    let first = detections.partition_point(|d| d.t_s <= end_s - window_s);
    let last = detections.partition_point(|d| d.t_s <= end_s);
    let mut tally = Tally::default();
    for d in detections.get(first..last).unwrap_or_default() {
        tally.add(d);
    }
    tally.heard_min(min_frames).into_iter().map(|h| (h.id, h.mean_dbfs)).collect()
}

/// The step times of a recording of `duration_s`: `step_s, 2 step_s, ...` up to its end.
pub fn step_times(duration_s: f64, step_s: f64) -> impl Iterator<Item = f64> {
    let steps = if step_s > 0.0 && duration_s.is_finite() { (duration_s / step_s + 1e-9).floor() as usize } else { 0 };
    (1..=steps).map(move |i| i as f64 * step_s)
}

/// The track of a recording of `duration_s` whose decoder found `detections`: a [`Step`] a step.
pub fn track(map: &Map, detections: &[Detection], duration_s: f64, config: &TrackConfig) -> Vec<Step> {
    let mut sorted = detections.to_vec();
    sorted.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let times: Vec<f64> = step_times(duration_s, config.step_s).collect();
    let queries: Vec<Vec<(BeaconId, f64)>> =
        times.iter().map(|&t| window_query(&sorted, t, config.window_s, config.min_frames)).collect();
    let estimates = map.locate_all(&queries, &config.locate);
    times
        .into_iter()
        .zip(queries)
        .zip(estimates)
        .map(|((t_s, heard), estimate)| Step { t_s, heard, estimate })
        .collect()
}

/// How long after a step's time it is taken: a frame that started just before it is decoded a frame later
/// (13.5 ms at 4000 chips/s) and then crosses the capture's ring.
pub const STEP_LAG_S: f64 = 0.1;

/// A track made as a capture comes in: detections are pushed as the decoder finds them, and each step is
/// taken once the capture's clock has passed its time by [`STEP_LAG_S`]. Only the last window of detections
/// is kept, so a track of hours holds no more than one of seconds.
#[derive(Debug, Clone)]
pub struct LiveTracker {
    config: TrackConfig,
    recent: std::collections::VecDeque<Detection>,
    next_step_s: f64,
}

impl LiveTracker {
    /// A tracker whose first step comes one step after `start_s` on the capture's clock.
    pub fn new(config: TrackConfig, start_s: f64) -> Self {
        Self { config, recent: std::collections::VecDeque::new(), next_step_s: start_s + config.step_s.max(1e-3) }
    }

    pub fn config(&self) -> &TrackConfig {
        &self.config
    }

    /// A new method, k, window or step, from the next step on.
    pub fn set_config(&mut self, config: TrackConfig) {
        self.config = config;
    }

    /// Takes the decoder's new detections (in any order).
    pub fn push(&mut self, found: &[Detection]) {
        for d in found {
            let at = self.recent.partition_point(|r| r.t_s <= d.t_s);
            self.recent.insert(at, *d);
        }
    }

    /// The steps due by `now_s`, each located on `map`; older detections are let go.
    pub fn advance(&mut self, now_s: f64, map: &Map) -> Vec<Step> {
        let locate = self.config.locate;
        self.advance_with(now_s, |heard| map.locate(heard, &locate))
    }

    /// The steps due by `now_s`, each located by `locate` from what its window heard (a particle filter
    /// takes them in order, one a step); older detections are let go.
    pub fn advance_with(
        &mut self,
        now_s: f64,
        mut locate: impl FnMut(&[(BeaconId, f64)]) -> Option<Estimate>,
    ) -> Vec<Step> {
        let mut steps = Vec::new();
        let step_s = self.config.step_s.max(1e-3);
        // A capture that jumped (a WAV seeked) resumes stepping from now, not from every step it skipped.
        if now_s - self.next_step_s > 10.0 * step_s.max(self.config.window_s) {
            self.next_step_s = (now_s / step_s).floor() * step_s;
        }
        while self.next_step_s + STEP_LAG_S <= now_s {
            let t = self.next_step_s;
            let recent = self.recent.make_contiguous();
            let heard = window_query(recent, t, self.config.window_s, self.config.min_frames);
            let estimate = locate(&heard);
            steps.push(Step { t_s: t, heard, estimate });
            self.next_step_s += step_s;
        }
        let keep_from = self.next_step_s - self.config.window_s - step_s;
        while self.recent.front().is_some_and(|d| d.t_s < keep_from) {
            self.recent.pop_front();
        }
        steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::localize::{DEFAULT_FLOOR_DBFS, Point};

    fn detection(t_s: f64, id: u16, dbfs: f64) -> Detection {
        Detection {
            t_s,
            id: BeaconId::Manchester(id),
            crc_ok: true,
            amplitude: 10f64.powf(dbfs / 20.0),
            confidence: 1.0,
            chip_rate_hz: 4000.0,
            under: 0,
        }
    }

    #[test]
    fn each_step_hears_its_window_and_nothing_older() {
        // Beacon 1 for the first 3 s at -30 dBFS, then beacon 2 at -40: a frame every 0.1 s.
        let detections: Vec<Detection> = (0..60)
            .map(|i| {
                let t = f64::from(i) * 0.1;
                if t < 3.0 { detection(t, 1, -30.0) } else { detection(t, 2, -40.0) }
            })
            .collect();
        let times: Vec<f64> = step_times(6.0, 0.5).collect();
        assert_eq!(times.len(), 12);
        assert!((times[11] - 6.0).abs() < 1e-12);
        assert_eq!(window_query(&detections, 2.0, 2.0, 2), vec![(BeaconId::Manchester(1), -30.0)]);
        let both = window_query(&detections, 4.0, 2.0, 2);
        assert_eq!(both.len(), 2, "{both:?}");
        assert!((both[1].1 + 40.0).abs() < 1e-9);
        // At 5.5 s the window (3.5, 5.5] holds beacon 2 only.
        assert_eq!(window_query(&detections, 5.5, 2.0, 2), vec![(BeaconId::Manchester(2), -40.0)]);
        // A beacon with one good frame in the window is not counted at min_frames 2.
        assert!(window_query(&detections, 3.0, 0.15, 2).is_empty());
    }

    #[test]
    fn a_track_follows_the_beacons_heard() {
        let points = [((0.0, 0.0, 0.0), 1u16), ((10.0, 0.0, 0.0), 2)].map(|(position_m, id)| Point {
            position_m,
            floor: "0",
            heard: vec![(BeaconId::Manchester(id), -30.0)],
        });
        let map = Map::new(points, DEFAULT_FLOOR_DBFS);
        let detections: Vec<Detection> =
            (0..80).map(|i| detection(f64::from(i) * 0.1, if i < 40 { 1 } else { 2 }, -30.0)).collect();
        let steps = track(
            &map,
            &detections,
            8.0,
            &TrackConfig { window_s: 1.0, locate: Config { k: 1, ..Config::default() }, ..TrackConfig::default() },
        );
        assert_eq!(steps.len(), 16);
        let x = |s: &Step| s.estimate.as_ref().map(|e| e.position_m.0);
        assert_eq!(x(&steps[2]), Some(0.0));
        assert_eq!(x(&steps[15]), Some(10.0));
        let nothing = track(&map, &[], 2.0, &TrackConfig::default());
        assert!(nothing.iter().all(|s| s.estimate.is_none() && s.heard.is_empty()));
    }

    #[test]
    fn a_live_track_is_the_offline_track_whatever_the_chunking() {
        let points = [((0.0, 0.0, 0.0), 1u16), ((10.0, 0.0, 0.0), 2)].map(|(position_m, id)| Point {
            position_m,
            floor: "0",
            heard: vec![(BeaconId::Manchester(id), -30.0)],
        });
        let map = Map::new(points, DEFAULT_FLOOR_DBFS);
        let detections: Vec<Detection> = (0..200)
            .map(|i| {
                detection(f64::from(i) * 0.05, if i % 3 == 0 || i > 120 { 2 } else { 1 }, -30.0 - f64::from(i % 7))
            })
            .collect();
        let config = TrackConfig { window_s: 1.0, ..TrackConfig::default() };
        let offline = track(&map, &detections, 10.0, &config);
        let mut live = LiveTracker::new(config, 0.0);
        let mut steps = Vec::new();
        // Frames arrive 30 ms after they start; the window looks every 20, 40 or 60 ms and takes what came.
        let (mut next, mut now, mut tick) = (0, 0.0, 0);
        while now < 10.0 + STEP_LAG_S {
            now = f64::min(now + [0.02, 0.04, 0.06][tick % 3], 10.0 + STEP_LAG_S);
            tick += 1;
            let ready = detections[next..].iter().take_while(|d| d.t_s + 0.03 <= now).count();
            live.push(&detections[next..next + ready]);
            next += ready;
            steps.extend(live.advance(now, &map));
        }
        assert_eq!(steps, offline);
        assert!(live.recent.len() < 40, "{} detections kept", live.recent.len());
    }
}
