//! What the Localize view follows, apart from its drawing: the map it locates against, the steps taken as
//! the session's capture comes in (`core::localize::track::LiveTracker`; for the Bayes method each step's
//! own frames through a particle filter on the survey's light-field models), a fading trail of the last
//! ones, and, where the truth is known (a simulated walk) or clicked, the error.

use std::collections::VecDeque;
use std::sync::Arc;

use lumisurvey_core::audio::Detection;
use lumisurvey_core::localize::bayes::LightMap;
use lumisurvey_core::localize::bayes::filter::{FilterConfig, ParticleFilter};
use lumisurvey_core::localize::track::{LiveTracker, Step, TrackConfig};
use lumisurvey_core::localize::{DEFAULT_FLOOR_DBFS, Map};
use lumisurvey_core::sim::Walk;
use lumisurvey_core::survey::Survey;

/// Estimates kept in the trail.
pub const TRAIL: usize = 24;
/// Errors against the truth kept for the running median.
const ERRORS_KEPT: usize = 600;

/// A survey made ready to locate against.
#[derive(Debug, Clone)]
pub struct LoadedMap {
    pub survey: Arc<Survey>,
    pub map: Arc<Map>,
    /// Where it came from: "the open survey" or a file's name.
    pub name: String,
}

impl LoadedMap {
    /// Indexes `survey` (a job's work for a large one: 100,000 fingerprints take tens of milliseconds).
    pub fn new(survey: Arc<Survey>, name: String) -> Self {
        let map = Arc::new(Map::from_survey(&survey, DEFAULT_FLOOR_DBFS));
        Self { survey, map, name }
    }
}

/// The truth of a simulated walk: where the receiver is at each moment of the capture.
#[derive(Debug, Clone)]
pub struct Truth {
    pub walk: Walk,
}

impl Truth {
    pub fn at(&self, t_s: f64) -> (f64, f64) {
        let p = self.walk.pose_at(t_s).position_m;
        (p[0], p[1])
    }
}

/// The track being followed.
#[derive(Debug, Clone)]
pub struct Tracking {
    tracker: LiveTracker,
    trail: VecDeque<Step>,
    truth: Option<Truth>,
    errors: VecDeque<f64>,
    /// The spot the user clicked as the truth, and the latest estimate's distance from it.
    clicked: Option<(f64, f64)>,
    /// The capture time the track started at; a capture that starts again (its clock goes back) restarts it.
    last_now_s: f64,
    /// The Bayes method: the particle filter on the light map, in place of nearest match.
    bayes: Option<Bayes>,
}

/// The Bayes method's state: the light map, the filter, and its particles on the latest estimate's floor.
#[derive(Debug, Clone)]
pub struct Bayes {
    pub light: Arc<LightMap>,
    filter: ParticleFilter,
    /// `(x_m, y_m, weight)` of the particles on `cloud_floor`, after the latest step; `cloud_version` counts
    /// the steps, for a drawing to know when to redraw.
    pub cloud: Vec<[f64; 3]>,
    pub cloud_floor: String,
    pub cloud_version: u64,
}

impl Bayes {
    fn new(light: Arc<LightMap>) -> Self {
        Self {
            light,
            filter: ParticleFilter::new(FilterConfig::default()),
            cloud: Vec::new(),
            cloud_floor: String::new(),
            cloud_version: 0,
        }
    }
}

impl Tracking {
    pub fn new(config: TrackConfig, now_s: f64) -> Self {
        Self {
            tracker: LiveTracker::new(config, now_s),
            trail: VecDeque::new(),
            truth: None,
            errors: VecDeque::new(),
            clicked: None,
            last_now_s: now_s,
            bayes: None,
        }
    }

    /// The Bayes method on `light` (a filter started afresh), or back to nearest match (`None`). Bayes weighs
    /// each step's own frames: the window is the step.
    pub fn set_bayes(&mut self, light: Option<Arc<LightMap>>) {
        let mut config = *self.config();
        config.window_s = if light.is_some() { config.step_s } else { TrackConfig::default().window_s };
        self.tracker.set_config(config);
        self.bayes = light.map(Bayes::new);
    }

    pub fn bayes(&self) -> Option<&Bayes> {
        self.bayes.as_ref()
    }

    pub fn config(&self) -> &TrackConfig {
        self.tracker.config()
    }

    /// A new method or k: the next steps use it, and the latest estimate is located again with it now.
    pub fn set_config(&mut self, config: TrackConfig, map: &Map) {
        self.tracker.set_config(config);
        if self.bayes.is_some() {
            return;
        }
        if let Some(last) = self.trail.back_mut() {
            last.estimate = map.locate(&last.heard, &config.locate);
        }
    }

    pub fn set_truth(&mut self, truth: Option<Truth>) {
        self.truth = truth;
        self.errors.clear();
    }

    pub fn truth(&self) -> Option<&Truth> {
        self.truth.as_ref()
    }

    pub fn click_truth(&mut self, at_m: (f64, f64)) {
        self.clicked = Some(at_m);
    }

    pub fn clicked(&self) -> Option<(f64, f64)> {
        self.clicked
    }

    /// Takes the frame's detections and the capture's clock; returns how many steps were taken.
    pub fn advance(&mut self, found: &[Detection], now_s: f64, map: &Map) -> usize {
        if now_s + 1e-9 < self.last_now_s {
            // The capture started again: its clock is new.
            let light = self.bayes.take().map(|b| b.light);
            *self = Self { truth: self.truth.take(), ..Self::new(*self.config(), now_s) };
            self.bayes = light.map(Bayes::new);
        }
        self.last_now_s = now_s;
        self.tracker.push(found);
        let step_s = self.config().step_s;
        let steps = match &mut self.bayes {
            Some(b) => {
                let (light, filter) = (&b.light, &mut b.filter);
                self.tracker.advance_with(now_s, |heard| filter.step(light, step_s, heard))
            }
            None => self.tracker.advance(now_s, map),
        };
        if let (Some(b), Some(e)) = (&mut self.bayes, steps.iter().rev().find_map(|s| s.estimate.as_ref())) {
            b.cloud =
                b.filter.cloud(&b.light).into_iter().filter(|c| c.0 == e.floor).map(|c| [c.1, c.2, c.3]).collect();
            b.cloud_floor.clone_from(&e.floor);
            b.cloud_version += 1;
        }
        let taken = steps.len();
        for step in steps {
            if let (Some(truth), Some(e)) = (&self.truth, &step.estimate) {
                let (x, y) = truth.at(step.t_s);
                if self.errors.len() == ERRORS_KEPT {
                    self.errors.pop_front();
                }
                self.errors.push_back((e.position_m.0 - x).hypot(e.position_m.1 - y));
            }
            if self.trail.len() == TRAIL {
                self.trail.pop_front();
            }
            self.trail.push_back(step);
        }
        taken
    }

    /// The recent steps, oldest first.
    pub fn trail(&self) -> &VecDeque<Step> {
        &self.trail
    }

    /// The latest step.
    pub fn latest(&self) -> Option<&Step> {
        self.trail.back()
    }

    /// The latest estimate's distance from the clicked spot, metres.
    pub fn clicked_error_m(&self) -> Option<f64> {
        let (x, y) = self.clicked?;
        let e = self.trail.iter().rev().find_map(|s| s.estimate.as_ref())?;
        Some((e.position_m.0 - x).hypot(e.position_m.1 - y))
    }

    /// The median error against a simulated walk's truth over the last steps, and how many.
    pub fn median_error_m(&self) -> Option<(f64, usize)> {
        let mut e: Vec<f64> = self.errors.iter().copied().collect();
        e.sort_by(f64::total_cmp);
        Some((*e.get(e.len() / 2)?, e.len()))
    }
}
