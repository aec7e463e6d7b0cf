//! What is wrong with a survey, or doubtful: errors make it unusable for localization, warnings deserve a
//! look. Each issue names the item (fingerprint `#12`, beacon `0x1234`).

use std::collections::BTreeSet;

use super::Survey;

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Error,
    Warning,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Issue {
    pub severity: Severity,
    pub message: String,
}

impl std::fmt::Display for Issue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let tag = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        write!(f, "{tag}: {}", self.message)
    }
}

/// Every issue of `survey`, errors first, each kind in file order.
pub fn validate(survey: &Survey) -> Vec<Issue> {
    let mut issues = Vec::new();
    let mut error = |message: String| issues.push(Issue { severity: Severity::Error, message });
    floor_errors(survey, &mut error);
    beacon_and_receiver_errors(survey, &mut error);
    fingerprint_errors(survey, &mut error);
    let mut warn = |message: String| issues.push(Issue { severity: Severity::Warning, message });
    warnings(survey, &mut warn);
    issues.sort_by_key(|i| i.severity);
    issues
}

fn finite(v: f64) -> bool {
    v.is_finite()
}

fn floor_errors(survey: &Survey, error: &mut impl FnMut(String)) {
    let mut seen = BTreeSet::new();
    for f in &survey.floors {
        if !seen.insert(f.id.as_str()) {
            error(format!("floor {:?} is listed twice", f.id));
        }
        let t = &f.plan_from_floor;
        if !finite(f.height_m) || !finite(t.scale_px_per_m) || t.scale_px_per_m <= 0.0 {
            error(format!("floor {:?} has a height or plan scale that is not a positive finite number", f.id));
        }
        if !(finite(t.origin_px.0) && finite(t.origin_px.1) && finite(t.rotation_deg)) {
            error(format!("floor {:?} has a plan origin or rotation that is not a finite number", f.id));
        }
    }
}

fn beacon_and_receiver_errors(survey: &Survey, error: &mut impl FnMut(String)) {
    let mut seen = BTreeSet::new();
    for b in &survey.beacons {
        if !seen.insert(b.id) {
            error(format!("beacon {} is listed twice", b.id));
        }
        if b.position_m.is_some_and(|(x, y, z)| !(finite(x) && finite(y) && finite(z))) {
            error(format!("beacon {} has a position that is not a finite number", b.id));
        }
        if b.rate_hz.is_some_and(|r| !(finite(r) && r > 0.0)) {
            error(format!("beacon {} has a rate that is not a positive finite number", b.id));
        }
        if b.orientation_deg.is_some_and(|(a, t)| !(finite(a) && finite(t))) {
            error(format!("beacon {} has an orientation that is not a finite number", b.id));
        }
    }
    let mut seen = BTreeSet::new();
    for r in &survey.receivers {
        if !seen.insert(r.name.as_str()) {
            error(format!("receiver {:?} is listed twice", r.name));
        }
    }
}

fn fingerprint_errors(survey: &Survey, error: &mut impl FnMut(String)) {
    for (i, f) in survey.fingerprints.iter().enumerate() {
        if !(finite(f.x_m) && finite(f.y_m) && finite(f.z_m)) {
            error(format!("fingerprint #{i} has a position that is not a finite number"));
        }
        if f.heading_deg.is_some_and(|h| !finite(h)) || !finite(f.dwell_s) {
            error(format!("fingerprint #{i} has a heading or dwell that is not a finite number"));
        }
        if survey.floor(&f.floor).is_none() {
            error(format!("fingerprint #{i} is on floor {:?}, which the survey does not list", f.floor));
        }
        let mut ids = BTreeSet::new();
        for h in &f.heard {
            if !(finite(h.mean_dbfs) && finite(h.std_db)) {
                error(format!("fingerprint #{i} holds a value for {} that is not a finite number", h.id));
            }
            if !ids.insert(h.id) {
                error(format!("fingerprint #{i} lists beacon {} twice", h.id));
            }
        }
    }
}

fn warnings(survey: &Survey, warn: &mut impl FnMut(String)) {
    let heard: BTreeSet<_> = survey.fingerprints.iter().flat_map(|f| f.heard.iter().map(|h| h.id)).collect();
    for b in &survey.beacons {
        if !heard.contains(&b.id) {
            warn(format!("beacon {} is never heard", b.id));
        }
    }
    let known: BTreeSet<_> = survey.beacons.iter().map(|b| b.id).collect();
    for id in heard.difference(&known) {
        warn(format!("beacon {id} is heard but not listed among the beacons"));
    }
    let receivers: BTreeSet<_> = survey.receivers.iter().map(|r| r.name.as_str()).collect();
    for (i, f) in survey.fingerprints.iter().enumerate() {
        if f.heard.is_empty() {
            warn(format!("fingerprint #{i} heard no beacon"));
        }
        if !f.receiver.is_empty() && !receivers.contains(f.receiver.as_str()) {
            warn(format!("fingerprint #{i} names receiver {:?}, which the survey does not list", f.receiver));
        }
        let Some(floor) = survey.floor(&f.floor) else { continue };
        if let Some((w, h)) = floor.plan_size_px {
            let (px, py) = floor.plan_from_floor.plan_from_floor(f.x_m, f.y_m);
            if !(0.0..=f64::from(w)).contains(&px) || !(0.0..=f64::from(h)).contains(&py) {
                warn(format!(
                    "fingerprint #{i} at ({:.2}, {:.2}) m lies outside the plan of floor {:?}",
                    f.x_m, f.y_m, floor.id
                ));
            }
        }
    }
}
