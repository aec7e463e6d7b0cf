//! Tagging a fingerprint: the capture's detections gathered for a dwell at one spot, or over a walk from a
//! start to an end, then accepted into the survey or discarded. Time is the capture's own clock (seconds of
//! samples), so a dwell is as long in the samples as it says, whatever the frame rate. A finished tag's
//! fingerprints wait as [`Pending`], each checked against its neighbours in the survey (core's
//! [`check_tag`]) so that a doubtful reading is seen before it is accepted.

use lumisurvey_core::audio::Detection;
use lumisurvey_core::survey::check::{Doubt, check_tag};
use lumisurvey_core::survey::tally::{Tally, WalkSpan, spread_walk};
use lumisurvey_core::survey::{Fingerprint, Heard, Survey};

/// The fingerprints a finished tag would make, with the doubts about each, for the survey of `generation`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Pending {
    pub generation: u64,
    pub fingerprints: Vec<Fingerprint>,
    /// One list a fingerprint, empty where nothing is doubted.
    pub doubts: Vec<Vec<Doubt>>,
}

impl Pending {
    /// What `tag` would add to `survey` (of `generation`), checked against the survey's fingerprints.
    pub fn of(tag: &Tagging, survey: &Survey, generation: u64) -> Self {
        let fingerprints = tag.fingerprints(0.0, "", "");
        let doubts = fingerprints.iter().map(|f| check_tag(f, &survey.fingerprints)).collect();
        Self { generation, fingerprints, doubts }
    }

    /// The fingerprints doubted, by their place in the tag, with the doubts.
    pub fn doubted(&self) -> impl Iterator<Item = (usize, &Fingerprint, &[Doubt])> {
        self.fingerprints
            .iter()
            .zip(&self.doubts)
            .enumerate()
            .filter(|(_, (_, d))| !d.is_empty())
            .map(|(i, (f, d))| (i, f, d.as_slice()))
    }
}

/// What is being tagged.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// Standing at a spot for `dwell_s`.
    Dwell { at_m: (f64, f64), dwell_s: f64 },
    /// Walking from `start_m`; the end is given when the surveyor gets there.
    Walk { start_m: (f64, f64), end_m: Option<(f64, f64)>, step_m: f64 },
}

/// A tag in progress or waiting to be accepted.
#[derive(Debug, Clone)]
pub struct Tagging {
    pub kind: Kind,
    pub floor: String,
    /// Capture time the tag started and (once done) ended, seconds.
    pub start_s: f64,
    pub end_s: Option<f64>,
    pub tally: Tally,
    detections: Vec<Detection>,
}

impl Tagging {
    pub fn new(kind: Kind, floor: &str, now_s: f64) -> Self {
        Self {
            kind,
            floor: floor.to_owned(),
            start_s: now_s,
            end_s: None,
            tally: Tally::default(),
            detections: Vec::new(),
        }
    }

    pub fn is_done(&self) -> bool {
        self.end_s.is_some()
    }

    /// Takes the detections that started after the tag did (and, for a dwell, before it ended).
    pub fn add(&mut self, found: &[Detection]) {
        if self.is_done() {
            return;
        }
        for d in found.iter().filter(|d| d.t_s >= self.start_s) {
            if let Kind::Dwell { dwell_s, .. } = self.kind {
                if d.t_s >= self.start_s + dwell_s {
                    continue;
                }
            }
            self.tally.add(d);
            self.detections.push(*d);
        }
    }

    /// Moves the clock on: a dwell ends once the capture has passed its end.
    pub fn advance(&mut self, now_s: f64) {
        if let (Kind::Dwell { dwell_s, .. }, None) = (&self.kind, self.end_s) {
            if now_s >= self.start_s + dwell_s {
                self.end_s = Some(self.start_s + dwell_s);
            }
        }
    }

    /// Ends a walk at `end_m` now.
    pub fn end_walk(&mut self, end_m: (f64, f64), now_s: f64) {
        if let Kind::Walk { end_m: end, .. } = &mut self.kind {
            *end = Some(end_m);
            self.end_s = Some(now_s.max(self.start_s));
        }
    }

    /// How far along a dwell is, 0 to 1 (a walk has no end to measure against).
    pub fn progress(&self, now_s: f64) -> Option<f32> {
        match self.kind {
            Kind::Dwell { dwell_s, .. } => Some(((now_s - self.start_s) / dwell_s.max(1e-9)).clamp(0.0, 1.0) as f32),
            Kind::Walk { .. } => None,
        }
    }

    /// The fingerprints this tag makes, at height `z_m`, stamped `time` for `receiver`.
    pub fn fingerprints(&self, z_m: f64, time: &str, receiver: &str) -> Vec<Fingerprint> {
        let make = |(x_m, y_m): (f64, f64), dwell_s: f64, heard: Vec<Heard>| Fingerprint {
            time: time.into(),
            receiver: receiver.into(),
            dwell_s,
            ..Fingerprint::new((x_m, y_m, z_m), &self.floor, heard)
        };
        let Some(end_s) = self.end_s else { return Vec::new() };
        match self.kind {
            Kind::Dwell { at_m, dwell_s } => {
                let heard = self.tally.heard();
                if heard.is_empty() { Vec::new() } else { vec![make(at_m, dwell_s, heard)] }
            }
            Kind::Walk { start_m, end_m: Some(end_m), step_m } => {
                spread_walk(&self.detections, (self.start_s, end_s), start_m, end_m, step_m)
                    .into_iter()
                    .map(|WalkSpan { position_m, t_s, heard }| make(position_m, t_s.1 - t_s.0, heard))
                    .collect()
            }
            Kind::Walk { end_m: None, .. } => Vec::new(),
        }
    }
}
