//! Nearest-match localization (paper, Section IV's fingerprinting): a query's beacon amplitudes are matched
//! against the map's fingerprints, and the position is taken from the nearest.
//!
//! Distance, in dB, over the union of the beacons of query `q` and fingerprint `f`, a beacon not heard taking
//! the floor value `L` (default [`DEFAULT_FLOOR_DBFS`]):
//!
//! `d(q, f)^2 = sum_{b in Q or F} (q_b - f_b)^2`, with `q_b = L` for `b` not in `Q`, `f_b = L` for `b` not in `F`.
//!
//! Computed sparsely as `S_f + S_q + sum_{b in Q and F} [(q_b - f_b)^2 - (q_b - L)^2 - (f_b - L)^2]`, where
//! `S_f = sum_{b in F} (f_b - L)^2` is stored with the fingerprint and `S_q` is the query's own.
//!
//! - kNN: the mean position of the `k` nearest; weighted kNN: weights `1 / (d + 0.1 dB)`. The floor is the
//!   neighbours' (weighted) majority; the position averages the neighbours on that floor; the uncertainty is
//!   their (weighted) RMS distance from it.
//! - One beacon heard is answered the same way, and that is the point: the amplitude tells the distance to
//!   the lamp, and the distance above also counts every beacon a fingerprint heard and the query did not, so
//!   the nearest are the fingerprints that heard that lamp about as strongly and little else: the ring around
//!   the lamp, narrowed to where the other lamps are faint. The centroid of the lamp's cell (where it is the
//!   strongest), the fallback this replaced, throws the amplitude away; the nearest by that lamp's amplitude
//!   alone forgets the other lamps. Measured on a 12 x 9 m room of six lamps (seed 5, 3000 random queries,
//!   detection at -45 dBFS so that 804 hear one lamp), the one-lamp queries' median error: cell centroid
//!   1.55 m, nearest by that amplitude alone 1.55 m, weighted kNN 0.81 m (the test
//!   `one_beacon_heard_is_placed_by_its_amplitude` holds it).
//!
//! The search is exact but does not scan the map: an inverted index lists, for each beacon, the fingerprints
//! that heard it sorted by amplitude. Walking the list of the query's strongest beacon `b` outward from
//! `q_b`, `d^2 >= (q_b - f_b)^2` stops the walk once that exceeds the `k`-th best distance found; a
//! fingerprint that did not hear `b` is at least `(q_b - L)` away, so the next beacons' lists are walked
//! only while that bound could still beat the `k`-th best (and, in the end, the fingerprints that heard none
//! of the query's beacons, in order of `S_f`).

pub mod bayes;
mod kdtree;
pub mod track;

use std::cmp::Ordering;

use crate::frame::BeaconId;
use crate::survey::Survey;

/// The amplitude a beacon not heard counts as, dBFS: below anything a decoder reports from a 16-bit
/// sound card (its noise floor is about -100 dBFS a sample; a beacon is found from about -90).
pub const DEFAULT_FLOOR_DBFS: f64 = -100.0;
/// Weighted kNN's weights are `1 / (d + WEIGHT_EPSILON_DB)`.
const WEIGHT_EPSILON_DB: f64 = 0.1;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    Knn,
    Wknn,
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "knn" => Ok(Self::Knn),
            "wknn" => Ok(Self::Wknn),
            _ => Err(format!("unknown method {s:?}: expected knn or wknn")),
        }
    }
}

/// How a query is answered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    pub method: Method,
    pub k: usize,
}

impl Default for Config {
    fn default() -> Self {
        Self { method: Method::Wknn, k: 4 }
    }
}

/// One of the nearest fingerprints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// The fingerprint's index in the map (the survey's order).
    pub index: usize,
    pub distance_db: f64,
}

/// Where the query was heard.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub position_m: (f64, f64, f64),
    pub floor: String,
    /// Nearest first.
    pub neighbours: Vec<Neighbour>,
    /// The neighbours' (weighted) RMS distance from the estimate, or the posterior's RMS distance from its
    /// mean (the square root of its covariance's trace), metres.
    pub uncertainty_m: f64,
    /// The posterior's covariance in the plane as its one-sigma ellipse ([`bayes`]; `None` for nearest match).
    pub ellipse: Option<Ellipse>,
}

/// A covariance's one-sigma ellipse in the plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    pub semi_major_m: f64,
    pub semi_minor_m: f64,
    /// Of the major axis, from +x towards +y, degrees in `[-90, 90]`.
    pub angle_deg: f64,
}

impl Ellipse {
    /// The ellipse of the covariance `[[xx, xy], [xy, yy]]` (square metres): its eigenvalues' square roots
    /// along its eigenvectors.
    pub fn of_covariance(xx: f64, xy: f64, yy: f64) -> Self {
        let mean = (xx + yy) / 2.0;
        let radius = ((xx - yy) / 2.0).hypot(xy);
        Self {
            semi_major_m: (mean + radius).max(0.0).sqrt(),
            semi_minor_m: (mean - radius).max(0.0).sqrt(),
            angle_deg: (0.5 * (2.0 * xy).atan2(xx - yy)).to_degrees(),
        }
    }
}

/// The fingerprints, indexed for queries.
#[derive(Debug, Clone)]
pub struct Map {
    floor_dbfs: f64,
    /// Beacon IDs, sorted; entries name them by index.
    beacons: Vec<BeaconId>,
    /// Fingerprint `i`'s entries are `offsets[i]..offsets[i + 1]` of `entries`: `(beacon, dBFS)` sorted by
    /// beacon index.
    offsets: Vec<u32>,
    entries: Vec<(u16, f32)>,
    /// `S_f` of each fingerprint.
    self_term: Vec<f64>,
    positions: Vec<(f64, f64, f64)>,
    floors: Vec<u16>,
    floor_names: Vec<String>,
    /// For each beacon, the fingerprints that heard it, sorted by its amplitude there.
    postings: Vec<Vec<Posting>>,
    /// Fingerprints in order of `S_f`, for the last resort of a query heard by nothing nearby.
    by_self_term: Vec<u32>,
    /// For maps of few beacons: a k-d tree of the dense vectors (floor where not heard).
    tree: Option<kdtree::KdTree>,
}

/// A fingerprint in a beacon's list: the beacon's amplitude there, and what its distance needs, so that a
/// walk along the list reads the fingerprint's entries and nothing else.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Posting {
    dbfs: f32,
    fingerprint: u32,
    /// Its entries: `entries[start..start + len]`.
    start: u32,
    len: u32,
    self_term: f64,
}

/// One fingerprint as the map is built from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Point<'a> {
    pub position_m: (f64, f64, f64),
    pub floor: &'a str,
    pub heard: Vec<(BeaconId, f64)>,
}

impl Map {
    /// A map of a survey's fingerprints, in the survey's order.
    pub fn from_survey(survey: &Survey, floor_dbfs: f64) -> Self {
        let points = survey
            .fingerprints
            .iter()
            .map(|f| ((f.x_m, f.y_m, f.z_m), f.floor.as_str(), f.heard.iter().map(|h| (h.id, h.mean_dbfs))));
        Self::build(points, floor_dbfs)
    }

    /// A map of `points`; amplitudes below `floor_dbfs` count as the floor. At most 65,536 beacons.
    pub fn new<'a>(points: impl IntoIterator<Item = Point<'a>>, floor_dbfs: f64) -> Self {
        let points: Vec<Point<'a>> = points.into_iter().collect();
        Self::build(points.iter().map(|p| (p.position_m, p.floor, p.heard.iter().copied())), floor_dbfs)
    }

    /// The map of `points` (position, floor, what was heard), read twice: once for the beacons, once for the
    /// fingerprints.
    fn build<'a, H: Iterator<Item = (BeaconId, f64)>>(
        points: impl Iterator<Item = ((f64, f64, f64), &'a str, H)> + Clone,
        floor_dbfs: f64,
    ) -> Self {
        let count = points.clone().count();
        // Few beacons, many fingerprints: insert into the sorted list, rather than sort every mention.
        let mut beacons: Vec<BeaconId> = Vec::new();
        for (id, _) in points.clone().flat_map(|p| p.2) {
            if let Err(at) = beacons.binary_search(&id) {
                beacons.insert(at, id);
            }
        }
        beacons.truncate(usize::from(u16::MAX) + 1);
        let mut map = Self {
            floor_dbfs,
            postings: vec![Vec::new(); beacons.len()],
            beacons,
            offsets: vec![0],
            entries: Vec::new(),
            self_term: Vec::with_capacity(count),
            positions: Vec::with_capacity(count),
            floors: Vec::with_capacity(count),
            floor_names: Vec::new(),
            by_self_term: Vec::new(),
            tree: None,
        };
        let use_tree = (1..=kdtree::MAX_DIMENSIONS).contains(&map.beacons.len());
        let mut entries: Vec<(u16, f32)> = Vec::new();
        for (i, (position_m, floor_name, heard)) in points.enumerate() {
            entries.clear();
            for (id, dbfs) in heard {
                let Ok(b) = map.beacons.binary_search(&id) else { continue };
                if dbfs.is_finite() && dbfs > floor_dbfs {
                    entries.push((b as u16, dbfs as f32));
                }
            }
            // A beacon listed twice counts once, at its stronger value.
            entries.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
            entries.dedup_by_key(|e| e.0);
            let s: f64 = entries.iter().map(|&(_, dbfs)| (f64::from(dbfs) - floor_dbfs).powi(2)).sum();
            let start = map.entries.len() as u32;
            for &(b, dbfs) in &entries {
                map.entries.push((b, dbfs));
                let posting = Posting { dbfs, fingerprint: i as u32, start, len: entries.len() as u32, self_term: s };
                if !use_tree {
                    map.postings[usize::from(b)].push(posting);
                }
            }
            map.offsets.push(map.entries.len() as u32);
            map.self_term.push(s);
            map.positions.push(position_m);
            let floor = match map.floor_names.iter().position(|f| f == floor_name) {
                Some(f) => f,
                None => {
                    map.floor_names.push(floor_name.to_owned());
                    map.floor_names.len() - 1
                }
            };
            map.floors.push(floor as u16);
        }
        if use_tree {
            let dims = map.beacons.len();
            let mut dense = vec![floor_dbfs as f32; count * dims];
            for i in 0..count {
                for &(b, dbfs) in map.entries(i) {
                    dense[i * dims + usize::from(b)] = dbfs;
                }
            }
            map.tree = Some(kdtree::KdTree::new(dims, &dense));
            // The tree answers every query: the inverted index is not built.
            return map;
        }
        for list in &mut map.postings {
            list.sort_unstable_by(|a, b| a.dbfs.total_cmp(&b.dbfs));
        }
        map.by_self_term = (0..count as u32).collect();
        map.by_self_term.sort_unstable_by(|&a, &b| map.self_term[a as usize].total_cmp(&map.self_term[b as usize]));
        map
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    pub fn floor_dbfs(&self) -> f64 {
        self.floor_dbfs
    }

    fn entries(&self, i: usize) -> &[(u16, f32)] {
        &self.entries[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Fingerprint `i`'s amplitude of beacon `b` (an index), if heard.
    fn amplitude(&self, i: usize, b: u16) -> Option<f32> {
        heard_in(self.entries(i), b)
    }

    /// The query with its beacons as indices (those the map knows), strongest first, and `S_q`. A beacon
    /// listed twice counts once, at its stronger value.
    fn prepare(&self, heard: &[(BeaconId, f64)]) -> (Vec<(u16, f64)>, f64) {
        let mut valid: Vec<(BeaconId, f64)> =
            heard.iter().copied().filter(|&(_, dbfs)| dbfs.is_finite() && dbfs > self.floor_dbfs).collect();
        valid.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(b.1.total_cmp(&a.1)));
        valid.dedup_by_key(|q| q.0);
        let s_q = valid.iter().map(|&(_, dbfs)| (dbfs - self.floor_dbfs).powi(2)).sum();
        let mut known: Vec<(u16, f64)> = valid
            .iter()
            .filter_map(|&(id, dbfs)| self.beacons.binary_search(&id).ok().map(|b| (b as u16, dbfs)))
            .collect();
        known.sort_unstable_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        (known, s_q)
    }

    /// `d^2` between a prepared query and fingerprint `i`.
    fn distance_sq(&self, query_by_beacon: &[(u16, f64)], s_q: f64, i: usize) -> f64 {
        self.distance_sq_to(query_by_beacon, s_q, self.entries(i), self.self_term[i])
    }

    /// `d^2` between a prepared query and a fingerprint's entries and `S_f`.
    fn distance_sq_to(&self, query_by_beacon: &[(u16, f64)], s_q: f64, entries: &[(u16, f32)], self_term: f64) -> f64 {
        let l = self.floor_dbfs;
        let mut d = self_term + s_q;
        let (mut a, mut b) = (0, 0);
        while a < query_by_beacon.len() && b < entries.len() {
            match query_by_beacon[a].0.cmp(&entries[b].0) {
                Ordering::Less => a += 1,
                Ordering::Greater => b += 1,
                Ordering::Equal => {
                    let (q, f) = (query_by_beacon[a].1, f64::from(entries[b].1));
                    d += (q - f).powi(2) - (q - l).powi(2) - (f - l).powi(2);
                    a += 1;
                    b += 1;
                }
            }
        }
        d.max(0.0)
    }

    /// The `k` nearest fingerprints to `heard`, nearest first, found through the index.
    pub fn nearest(&self, heard: &[(BeaconId, f64)], k: usize) -> Vec<Neighbour> {
        let (query, s_q) = self.prepare(heard);
        self.nearest_prepared(&query, s_q, k)
    }

    fn nearest_prepared(&self, query: &[(u16, f64)], s_q: f64, k: usize) -> Vec<Neighbour> {
        if k == 0 || self.is_empty() {
            return Vec::new();
        }
        if let Some(tree) = &self.tree {
            return self.nearest_in_tree(tree, query, s_q, k);
        }
        let mut by_beacon = query.to_vec();
        by_beacon.sort_unstable_by_key(|q| q.0);
        let mut best = Best::new(k);
        let l = self.floor_dbfs;
        // Fingerprints hearing none of the query's first `i` beacons are at least `missing` away (squared).
        let mut missing = 0.0;
        for (i, &(b, q)) in query.iter().enumerate() {
            if best.is_full() && best.worst() <= missing {
                break;
            }
            let earlier = &query[..i];
            let list = &self.postings[usize::from(b)];
            let start = list.partition_point(|e| f64::from(e.dbfs) < q);
            let (mut lo, mut hi) = (start, start);
            // Walk outward from q, nearest amplitude first, until the bound exceeds the k-th best.
            loop {
                let down = (lo > 0).then(|| (q - f64::from(list[lo - 1].dbfs)).powi(2));
                let up = (hi < list.len()).then(|| (f64::from(list[hi].dbfs) - q).powi(2));
                let (gap, index) = match (down, up) {
                    (Some(d), Some(u)) if d <= u => (d, {
                        lo -= 1;
                        lo
                    }),
                    (Some(d), None) => (d, {
                        lo -= 1;
                        lo
                    }),
                    (_, Some(u)) => (u, {
                        hi += 1;
                        hi - 1
                    }),
                    (None, None) => break,
                };
                if best.is_full() && missing + gap > best.worst() {
                    break;
                }
                let p = &list[index];
                let entries = &self.entries[p.start as usize..(p.start + p.len) as usize];
                // Fingerprints that heard an earlier query beacon were met in its list.
                if earlier.iter().any(|&(e, _)| heard_in(entries, e).is_some()) {
                    continue;
                }
                best.offer(p.fingerprint as usize, self.distance_sq_to(&by_beacon, s_q, entries, p.self_term));
            }
            missing += (q - l).powi(2);
        }
        if !(best.is_full() && best.worst() <= missing) {
            // Last resort: fingerprints that heard none of the query's beacons, at `S_f + S_q`.
            for &f in &self.by_self_term {
                let f = f as usize;
                let d = self.self_term[f] + s_q;
                if best.is_full() && d > best.worst() {
                    break;
                }
                if query.iter().all(|&(b, _)| self.amplitude(f, b).is_none()) {
                    best.offer(f, d);
                }
            }
        }
        best.into_sorted()
    }

    /// The `k` nearest through the k-d tree: the dense query (the floor where not heard) over the map's
    /// beacons, plus the constant of the query's beacons the map does not know.
    fn nearest_in_tree(&self, tree: &kdtree::KdTree, query: &[(u16, f64)], s_q: f64, k: usize) -> Vec<Neighbour> {
        let l = self.floor_dbfs;
        let mut dense = vec![l; self.beacons.len()];
        let mut known = 0.0;
        for &(b, q) in query {
            dense[usize::from(b)] = q;
            known += (q - l).powi(2);
        }
        let unknown = (s_q - known).max(0.0);
        let mut best = Best::new(k);
        tree.search(&dense, &mut best);
        best.into_sorted_plus(unknown)
    }

    /// The `k` nearest by scanning every fingerprint: the reference the index is tested against.
    pub fn nearest_exhaustive(&self, heard: &[(BeaconId, f64)], k: usize) -> Vec<Neighbour> {
        let (mut query, s_q) = self.prepare(heard);
        query.sort_unstable_by_key(|q| q.0);
        let mut best = Best::new(k);
        for f in 0..self.len() {
            best.offer(f, self.distance_sq(&query, s_q, f));
        }
        best.into_sorted()
    }

    /// Where `heard` was heard; `None` if it heard nothing the map knows, or the map is empty.
    pub fn locate(&self, heard: &[(BeaconId, f64)], config: &Config) -> Option<Estimate> {
        let (query, s_q) = self.prepare(heard);
        if query.is_empty() {
            return None;
        }
        self.estimate_from_neighbours(&query, s_q, config)
    }

    /// [`Self::locate`] for many queries, spread over the machine's cores.
    pub fn locate_all(&self, queries: &[Vec<(BeaconId, f64)>], config: &Config) -> Vec<Option<Estimate>> {
        crate::parallel::map(queries, |_, q| self.locate(q, config))
    }

    fn estimate_from_neighbours(&self, query: &[(u16, f64)], s_q: f64, config: &Config) -> Option<Estimate> {
        let neighbours = self.nearest_prepared(query, s_q, config.k.max(1));
        let members: Vec<(usize, f64)> = neighbours
            .iter()
            .map(|n| {
                let w = match config.method {
                    Method::Knn => 1.0,
                    Method::Wknn => 1.0 / (n.distance_db + WEIGHT_EPSILON_DB),
                };
                (n.index, w)
            })
            .collect();
        let mut estimate = self.centroid(&members)?;
        estimate.neighbours = neighbours;
        Some(estimate)
    }

    /// The weighted centroid of `members` on their (weighted) majority floor, with its RMS spread.
    fn centroid(&self, members: &[(usize, f64)]) -> Option<Estimate> {
        let floor = if self.floor_names.len() == 1 {
            0
        } else {
            let mut floor_weight = vec![0.0; self.floor_names.len()];
            for &(f, w) in members {
                floor_weight[usize::from(self.floors[f])] += w;
            }
            floor_weight.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?.0
        };
        let on_floor = || members.iter().copied().filter(move |&(f, _)| usize::from(self.floors[f]) == floor);
        let total: f64 = on_floor().map(|m| m.1).sum();
        if total.is_nan() || total <= 0.0 {
            return None;
        }
        let mut p = (0.0, 0.0, 0.0);
        for (f, w) in on_floor() {
            let (x, y, z) = self.positions[f];
            p = (p.0 + w * x, p.1 + w * y, p.2 + w * z);
        }
        let p = (p.0 / total, p.1 / total, p.2 / total);
        let spread = on_floor()
            .map(|(f, w)| {
                let (x, y, z) = self.positions[f];
                w * ((x - p.0).powi(2) + (y - p.1).powi(2) + (z - p.2).powi(2))
            })
            .sum::<f64>()
            / total;
        Some(Estimate {
            position_m: p,
            floor: self.floor_names[floor].clone(),
            neighbours: Vec::new(),
            uncertainty_m: spread.sqrt(),
            ellipse: None,
        })
    }
}

/// The amplitude of beacon `b` in sorted entries, if heard.
fn heard_in(entries: &[(u16, f32)], b: u16) -> Option<f32> {
    entries.binary_search_by_key(&b, |e| e.0).ok().map(|k| entries[k].1)
}

/// The `k` best `(distance^2, index)` so far, sorted nearest first: `k` is small, so an insertion into a
/// short array beats a heap.
struct Best {
    k: usize,
    sorted: Vec<(f64, usize)>,
}

impl Best {
    fn new(k: usize) -> Self {
        Self { k, sorted: Vec::with_capacity(k + 1) }
    }

    fn is_full(&self) -> bool {
        self.sorted.len() >= self.k
    }

    fn worst(&self) -> f64 {
        if self.is_full() { self.sorted.last().map_or(f64::INFINITY, |c| c.0) } else { f64::INFINITY }
    }

    fn offer(&mut self, index: usize, distance_sq: f64) {
        let after = |c: &(f64, usize)| c.0 > distance_sq || (c.0 == distance_sq && c.1 > index);
        if self.is_full() {
            match self.sorted.last() {
                Some(w) if after(w) => {
                    self.sorted.pop();
                }
                _ => return,
            }
        }
        let mut at = self.sorted.len();
        while at > 0 && after(&self.sorted[at - 1]) {
            at -= 1;
        }
        self.sorted.insert(at, (distance_sq, index));
    }

    fn into_sorted(self) -> Vec<Neighbour> {
        self.into_sorted_plus(0.0)
    }

    /// The neighbours, `extra` added to every squared distance.
    fn into_sorted_plus(self, extra: f64) -> Vec<Neighbour> {
        self.sorted.into_iter().map(|c| Neighbour { index: c.1, distance_db: (c.0 + extra).sqrt() }).collect()
    }
}

impl kdtree::Collector for Best {
    fn offer(&mut self, fingerprint: usize, distance_sq: f64) {
        Best::offer(self, fingerprint, distance_sq);
    }

    fn worst(&self) -> f64 {
        Best::worst(self)
    }
}

#[cfg(test)]
mod tests;
