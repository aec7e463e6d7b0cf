//! Two surveys of one building (different days, different surveyors) as one.

use super::{Survey, utc_rfc3339};

/// `a` with what `b` adds: floors, beacons and receivers `a` lacks (by ID or name; where both have one, `a`'s
/// is kept and the difference noted), and every fingerprint of `b` that `a` does not already hold.
pub fn merge(a: &Survey, b: &Survey) -> (Survey, Vec<String>) {
    let mut out = a.clone();
    let mut notes = Vec::new();
    for f in &b.floors {
        match out.floors.iter().find(|g| g.id == f.id) {
            None => out.floors.push(f.clone()),
            Some(g) if g != f => {
                notes.push(format!("floor {:?} differs between the surveys; the first's is kept", f.id));
            }
            Some(_) => {}
        }
    }
    for beacon in &b.beacons {
        match out.beacons.iter().find(|c| c.id == beacon.id) {
            None => out.beacons.push(beacon.clone()),
            Some(c) if c != beacon => {
                notes.push(format!("beacon {} differs between the surveys; the first's is kept", beacon.id));
            }
            Some(_) => {}
        }
    }
    for r in &b.receivers {
        match out.receivers.iter().find(|s| s.name == r.name) {
            None => out.receivers.push(r.clone()),
            Some(s) if s != r => {
                notes.push(format!("receiver {:?} differs between the surveys; the first's is kept", r.name));
            }
            Some(_) => {}
        }
    }
    let before = out.fingerprints.len();
    for f in &b.fingerprints {
        if !a.fingerprints.contains(f) {
            out.fingerprints.push(f.clone());
        }
    }
    let skipped = b.fingerprints.len() - (out.fingerprints.len() - before);
    if skipped > 0 {
        notes.push(format!("{skipped} fingerprint(s) of the second survey were already in the first"));
    }
    if !b.notes.is_empty() && b.notes != a.notes {
        out.notes = if a.notes.is_empty() { b.notes.clone() } else { format!("{}\n{}", a.notes, b.notes) };
    }
    out.created = a.created.clone().min(b.created.clone());
    out.modified = utc_rfc3339(std::time::SystemTime::now());
    (out, notes)
}
