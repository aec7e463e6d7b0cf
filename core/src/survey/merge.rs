//! Two surveys of one building (different days, different surveyors) as one.
//!
//! Near-linear: what the first survey holds is hashed once (a fingerprint by its position bits, floor and
//! time; equality then decides), so two surveys of 10^5 fingerprints and as many beacons merge in well under
//! a second.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};

use super::{Fingerprint, Survey, utc_rfc3339};

/// `a` with what `b` adds: floors, beacons and receivers `a` lacks (by ID or name; where both have one, `a`'s
/// is kept and the difference noted), and every fingerprint of `b` that `a` does not already hold.
pub fn merge(a: &Survey, b: &Survey) -> (Survey, Vec<String>) {
    let mut out = a.clone();
    let mut notes = Vec::new();
    add_missing(&mut out.floors, &b.floors, |f| f.id.clone(), |id| format!("floor {id:?}"), &mut notes);
    add_missing(&mut out.beacons, &b.beacons, |b| b.id, |id| format!("beacon {id}"), &mut notes);
    add_missing(&mut out.receivers, &b.receivers, |r| r.name.clone(), |n| format!("receiver {n:?}"), &mut notes);
    let before = out.fingerprints.len();
    let mut held: HashMap<u64, Vec<usize>> = HashMap::with_capacity(a.fingerprints.len());
    for (i, f) in a.fingerprints.iter().enumerate() {
        held.entry(fingerprint_key(f)).or_default().push(i);
    }
    for f in &b.fingerprints {
        let same = held.get(&fingerprint_key(f)).is_some_and(|at| at.iter().any(|&i| a.fingerprints[i] == *f));
        if !same {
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

/// A hash that equal fingerprints share: of the position (`-0.0` as `0.0`, which `==` holds equal), floor and
/// time.
fn fingerprint_key(f: &Fingerprint) -> u64 {
    let bits = |v: f64| if v == 0.0 { 0 } else { v.to_bits() };
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (bits(f.x_m), bits(f.y_m), bits(f.z_m), &f.floor, &f.time).hash(&mut h);
    h.finish()
}

/// Appends the items of `theirs` whose key `ours` lacks; where both have one and they differ, keeps ours and
/// notes it.
fn add_missing<T: Clone + PartialEq, K: Eq + Hash>(
    ours: &mut Vec<T>,
    theirs: &[T],
    key: impl Fn(&T) -> K,
    name: impl Fn(&K) -> String,
    notes: &mut Vec<String>,
) {
    let mut index: HashMap<K, usize> = HashMap::with_capacity(ours.len() + theirs.len());
    for (i, o) in ours.iter().enumerate() {
        index.entry(key(o)).or_insert(i);
    }
    for item in theirs {
        let k = key(item);
        match index.get(&k) {
            None => {
                index.insert(k, ours.len());
                ours.push(item.clone());
            }
            Some(&i) if ours[i] != *item => {
                notes.push(format!("{} differs between the surveys; the first's is kept", name(&k)));
            }
            Some(_) => {}
        }
    }
}
