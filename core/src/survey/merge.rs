//! Two surveys of one building (different days, different surveyors) as one.

use super::{Survey, utc_rfc3339};

/// `a` with what `b` adds: floors, beacons and receivers `a` lacks (by ID or name; where both have one, `a`'s
/// is kept and the difference noted), and every fingerprint of `b` that `a` does not already hold.
pub fn merge(a: &Survey, b: &Survey) -> (Survey, Vec<String>) {
    let mut out = a.clone();
    let mut notes = Vec::new();
    add_missing(&mut out.floors, &b.floors, |f| f.id.clone(), |id| format!("floor {id:?}"), &mut notes);
    add_missing(&mut out.beacons, &b.beacons, |b| b.id, |id| format!("beacon {id}"), &mut notes);
    add_missing(&mut out.receivers, &b.receivers, |r| r.name.clone(), |n| format!("receiver {n:?}"), &mut notes);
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

/// Appends the items of `theirs` whose key `ours` lacks; where both have one and they differ, keeps ours and
/// notes it.
fn add_missing<T: Clone + PartialEq, K: PartialEq>(
    ours: &mut Vec<T>,
    theirs: &[T],
    key: impl Fn(&T) -> K,
    name: impl Fn(&K) -> String,
    notes: &mut Vec<String>,
) {
    for item in theirs {
        let k = key(item);
        match ours.iter().find(|o| key(o) == k) {
            None => ours.push(item.clone()),
            Some(o) if o != item => {
                notes.push(format!("{} differs between the surveys; the first's is kept", name(&k)));
            }
            Some(_) => {}
        }
    }
}
