//! A Manchester frame that no one photo holds whole, assembled from several photos of the same lamp
//! (photos taken one after another, or a video's frames).
//!
//! A beacon sends its frame back to back, so every photo of it reads a window of one cyclic 54-chip
//! sequence, at a rotation set by when the photo was taken, which is not known to the chip (a phone's
//! frame period is not that exact). The windows are laid on the circle at every rotation where each agrees
//! with those laid before, over at least [`MIN_OVERLAP`] chips where one can be (else anywhere it does
//! not disagree), and also with each left out in turn; each way found that covers the whole circle is read
//! as one photo's chips are (sync, 24 Manchester pairs, CRC). The lamp is named only when every way found
//! that reads as a frame names the same ID, every window of the lamp agrees with that frame somewhere
//! (none is left over that contradicts it), and no photo named another ID there: windows that do not fix
//! their places name none rather than a wrong one. The search is bounded ([`MAX_STEPS`]); one cut short
//! names nothing.
//!
//! The same lamp is the region at the same place in each photo (their rectangles overlap by half), as a
//! handheld camera or a video holds it from one photo to the next.

use crate::frame::{BeaconId, MANCHESTER_FRAME_CHIPS};

use super::chips::find_manchester;
use super::{PhotoTrace, Rect};

/// The least number of chips a window must share with the windows laid before it.
pub const MIN_OVERLAP: usize = 6;
/// A chip read with a smaller margin (of the swing) is left unknown: a photo's uncertain chip must not
/// forbid the right rotation.
const MIN_MARGIN: f32 = 0.08;
/// The most windows of one lamp tried (the longest).
const MAX_WINDOWS: usize = 8;
/// The least chips a window holds to be used.
const MIN_WINDOW: usize = 10;
/// The most steps (a window laid, or left out) of one search: a few hundred suffice where the windows meet
/// by [`MIN_OVERLAP`]; windows laid freely at many rotations each use up the rest, and then nothing is named.
pub const MAX_STEPS: usize = 20_000;
/// The share of the smaller rectangle two regions must share to be one lamp.
const SAME_LAMP: f64 = 0.5;

/// A lamp named from several photos.
#[derive(Debug, Clone, PartialEq)]
pub struct Assembled {
    pub id: BeaconId,
    /// The photos (indices into the traces given) and their regions that hold it.
    pub parts: Vec<(usize, usize)>,
    /// The frame's 54 chips, from its sync.
    pub chips: Vec<u8>,
}

/// One photo's chips of a lamp: each known (`Some`) or too uncertain to say.
type Window = Vec<Option<u8>>;

/// The lamps no one photo of `traces` names but several do together. Only regions that named nothing
/// and read fewer chips than a frame take part.
pub fn assemble(traces: &[PhotoTrace]) -> Vec<Assembled> {
    // Where a photo named a lamp by itself: an assembly there must agree with it.
    let named: Vec<(Rect, BeaconId)> = traces.iter().flat_map(|t| t.beacons().map(|(r, b)| (r.rect, b.id))).collect();
    let mut parts: Vec<((usize, usize), Rect, Window)> = Vec::new();
    for (p, trace) in traces.iter().enumerate() {
        for (r, region) in trace.regions.iter().enumerate() {
            let Some(stripes) = region.stripes.as_ref().filter(|_| region.beacon.is_none()) else { continue };
            let n = stripes.chips.len();
            if !(MIN_WINDOW + 2..MANCHESTER_FRAME_CHIPS).contains(&n) {
                continue;
            }
            // The first and last chips are cut by the span's ends.
            let window: Window = (1..n - 1)
                .map(|k| (stripes.margins.get(k).copied().unwrap_or(0.0) >= MIN_MARGIN).then_some(stripes.chips[k]))
                .collect();
            parts.push(((p, r), region.rect, window));
        }
    }
    let mut found = Vec::new();
    for group in same_lamps(&parts) {
        let mut members: Vec<&((usize, usize), Rect, Window)> = group.iter().map(|&i| &parts[i]).collect();
        // One window a photo: the longest, when a photo has two regions of the lamp.
        members.sort_by_key(|m| (m.0.0, std::cmp::Reverse(m.2.len())));
        members.dedup_by_key(|m| m.0.0);
        if members.len() < 2 {
            continue;
        }
        members.sort_by_key(|m| std::cmp::Reverse(m.2.len()));
        members.truncate(MAX_WINDOWS);
        let windows: Vec<&Window> = members.iter().map(|m| &m.2).collect();
        let contradicted = |id: BeaconId| {
            named.iter().any(|&(rect, other)| other != id && members.iter().any(|m| overlap(m.1, rect) >= SAME_LAMP))
        };
        if let Some((id, chips)) = read_circle(&windows).filter(|(id, _)| !contradicted(BeaconId::Manchester(*id))) {
            let mut parts: Vec<(usize, usize)> = members.iter().map(|m| m.0).collect();
            parts.sort_unstable();
            found.push(Assembled { id: BeaconId::Manchester(id), parts, chips });
        }
    }
    found
}

/// Groups of parts at the same place, photos apart.
fn same_lamps(parts: &[((usize, usize), Rect, Window)]) -> Vec<Vec<usize>> {
    let mut group: Vec<usize> = (0..parts.len()).collect();
    fn root(group: &mut [usize], mut i: usize) -> usize {
        while group[i] != i {
            group[i] = group[group[i]];
            i = group[i];
        }
        i
    }
    for i in 0..parts.len() {
        for j in i + 1..parts.len() {
            if parts[i].0.0 != parts[j].0.0 && overlap(parts[i].1, parts[j].1) >= SAME_LAMP {
                let (a, b) = (root(&mut group, i), root(&mut group, j));
                group[a] = b;
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = std::collections::BTreeMap::new();
    for i in 0..parts.len() {
        let r = root(&mut group, i);
        groups.entry(r).or_default().push(i);
    }
    groups.into_values().filter(|g| g.len() > 1).collect()
}

/// The share of the smaller of two rectangles that they share.
fn overlap(a: Rect, b: Rect) -> f64 {
    let w = (a.x + a.w).min(b.x + b.w).saturating_sub(a.x.max(b.x));
    let h = (a.y + a.h).min(b.y + b.h).saturating_sub(a.y.max(b.y));
    let smaller = (a.w * a.h).min(b.w * b.h).max(1);
    (w * h) as f64 / smaller as f64
}

/// Every way of laying `windows` on the circle (the first at rotation 0) that covers it, read as frames:
/// the ID and its chips from the sync when all the ways that read as a frame name the same ID.
fn read_circle(windows: &[&Window]) -> Option<(u16, Vec<u8>)> {
    let n = MANCHESTER_FRAME_CHIPS;
    let mut circle: Vec<Option<u8>> = vec![None; n];
    lay(&mut circle, windows[0], 0);
    let mut named: Option<(u16, Vec<u8>)> = None;
    let mut ambiguous = false;
    let mut budget = MAX_STEPS;
    search(&mut circle, &windows[1..], &mut budget, &mut |circle| {
        let chips: Option<Vec<u8>> = circle.iter().copied().collect();
        let Some(chips) = chips else { return };
        if let Some((id, s)) = find_manchester(&chips) {
            let from_sync: Vec<u8> = (0..n).map(|k| chips[(s + k) % n]).collect();
            match &named {
                None => named = Some((id, from_sync)),
                Some((other, _)) if *other != id => ambiguous = true,
                Some(_) => {}
            }
        }
    });
    // A search cut short may have missed another reading: no name rather than a doubtful one. Nor when a
    // window agrees with the frame nowhere: it holds a misread chip that may have forced the arrangement.
    if ambiguous || budget == 0 {
        return None;
    }
    let (id, chips) = named?;
    let circle: Vec<Option<u8>> = chips.iter().map(|&c| Some(c)).collect();
    windows.iter().all(|w| (0..n).any(|r| shared(&circle, w, r).is_some())).then_some((id, chips))
}

/// Lays the window of `rest` that shares the most chips with the circle, at each rotation where it fits
/// over at least [`MIN_OVERLAP`], then the others the same way (one that fits nowhere yet may fit once
/// more of the circle is known), and calls `done` with each circle so made. When none shares that many
/// (photos far apart in time hold windows that barely meet), the longest left is laid at every rotation
/// where it does not disagree: the frame's sync, pairs and CRC, and the rule that all readings agree, then
/// say which rotation was right. Each window is also left out in turn (its true place may not meet the
/// circle yet, while a place it matches by chance does); one that fits nowhere is left out (a wrong chip in
/// it, or another lamp's).
fn search(circle: &mut Vec<Option<u8>>, rest: &[&Window], budget: &mut usize, done: &mut dyn FnMut(&[Option<u8>])) {
    if *budget == 0 {
        return;
    }
    *budget -= 1;
    let mut best: Option<(usize, usize, Vec<usize>)> = None;
    for (i, window) in rest.iter().enumerate() {
        let fitting: Vec<(usize, usize)> =
            (0..circle.len()).filter_map(|r| shared(circle, window, r).map(|n| (r, n))).collect();
        let most = fitting.iter().map(|&(_, n)| n).max().unwrap_or(0);
        if most >= MIN_OVERLAP && best.as_ref().is_none_or(|b| most > b.1) {
            best = Some((i, most, fitting.into_iter().filter(|&(_, n)| n >= MIN_OVERLAP).map(|(r, _)| r).collect()));
        }
    }
    let free = || {
        let mut by_length: Vec<(usize, &&Window)> = rest.iter().enumerate().collect();
        by_length.sort_by_key(|(_, w)| std::cmp::Reverse(w.len()));
        by_length.into_iter().find_map(|(i, window)| {
            let rotations: Vec<usize> = (0..circle.len()).filter(|&r| shared(circle, window, r).is_some()).collect();
            (!rotations.is_empty()).then_some((i, 0, rotations))
        })
    };
    let Some((i, _, rotations)) = best.or_else(free) else {
        done(circle);
        return;
    };
    let others: Vec<&Window> = rest.iter().enumerate().filter(|&(j, _)| j != i).map(|(_, w)| *w).collect();
    for rotation in rotations {
        let saved = circle.clone();
        lay(circle, rest[i], rotation);
        search(circle, &others, budget, done);
        *circle = saved;
    }
    // Its true place may share nothing with the circle yet, and the chips it matched by chance mislead:
    // the others are tried without it too.
    search(circle, &others, budget, done);
}

/// How many chips `window` at `rotation` shares with those the circle knows, if it agrees with them all.
fn shared(circle: &[Option<u8>], window: &Window, rotation: usize) -> Option<usize> {
    let n = circle.len();
    let mut shared = 0;
    for (k, chip) in window.iter().enumerate() {
        if let (Some(a), Some(b)) = (circle[(rotation + k) % n], chip) {
            if a != *b {
                return None;
            }
            shared += 1;
        }
    }
    Some(shared)
}

fn lay(circle: &mut [Option<u8>], window: &Window, rotation: usize) {
    let n = circle.len();
    for (k, chip) in window.iter().enumerate() {
        if chip.is_some() {
            circle[(rotation + k) % n] = *chip;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::manchester_frame_chips;

    fn window(frame: &[u8], from: usize, len: usize) -> Window {
        (0..len).map(|k| Some(frame[(from + k) % frame.len()])).collect()
    }

    #[test]
    fn windows_of_one_frame_make_it_whole_and_too_short_ones_make_nothing() {
        let frame = manchester_frame_chips(0x1a2b);
        let parts = [window(&frame, 5, 24), window(&frame, 22, 24), window(&frame, 40, 24)];
        let refs: Vec<&Window> = parts.iter().collect();
        let (id, chips) = read_circle(&refs).expect("named");
        assert_eq!(id, 0x1a2b);
        assert_eq!(chips, frame.to_vec());
        // Two windows that do not cover the circle name nothing.
        assert_eq!(read_circle(&refs[..2]), None);
        // A wrong chip in any window, anywhere: the frame is named right or not at all, never wrong.
        for w in 0..3 {
            for k in 0..24 {
                let mut bad = parts.clone();
                bad[w][k] = bad[w][k].map(|c| 1 - c);
                let refs: Vec<&Window> = bad.iter().collect();
                let named = read_circle(&refs).map(|r| r.0);
                assert!(matches!(named, None | Some(0x1a2b)), "window {w} chip {k}: {named:?}");
            }
        }
    }
}
