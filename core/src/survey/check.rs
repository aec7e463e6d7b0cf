//! A tag checked against the map around it before it is accepted: a fingerprint that hears far fewer lamps
//! than its neighbours, or hears a lamp many dB stronger or weaker than they do, is more likely a covered
//! photodiode, a wrong gain or a spot clicked in the wrong place than a true reading. The check only
//! doubts; the surveyor decides.
//!
//! The neighbours are the [`NEIGHBOURS`] nearest fingerprints of the same floor within [`NEIGHBOUR_RADIUS_M`]
//! (floor distance, `sqrt(dx^2 + dy^2)`). A beacon's expected strength is their inverse-distance-weighted
//! mean, weights `1 / (d^2 + 0.25 m^2)`, over the neighbours that heard it; the tag's is compared with it in
//! dB.

use std::fmt;

use super::Fingerprint;
use crate::frame::BeaconId;

/// Neighbours farther than this say little about a spot: 3 m is about a lamp's spacing in an office, so the
/// neighbours sit under the same lamps as the tag.
pub const NEIGHBOUR_RADIUS_M: f64 = 3.0;

/// The nearest this many within [`NEIGHBOUR_RADIUS_M`]: on a 0.5 m to 1 m grid, the ring of points around
/// the tag, near enough that its readings should be theirs.
pub const NEIGHBOURS: usize = 5;

/// Fewer neighbours (hearing the beacon, for a strength) than this and there is no map to doubt by: the
/// first points of a survey, or the edge of what is surveyed, are never flagged.
pub const MIN_NEIGHBOURS: usize = 3;

/// A tag is flagged for the lamps it hears when it hears this many fewer than its neighbours on average and
/// at most half as many. A lamp at the edge of its cone, or one the decoder loses to a stronger lamp of the
/// same rate, comes and goes from point to point, so one fewer is normal; half of them missing is a hand
/// over the photodiode or a receiver at the wrong gain. Or, rarely, the physics: two lamps of one rate
/// within a dB of each other hide each other, and under a third both go (two points of the demo survey's 294
/// are doubted so, true readings the surveyor keeps).
pub const FEWER_BEACONS_BY: f64 = 2.0;

/// A tag is flagged for a beacon whose strength is more than this from its neighbours' mean. In the demo
/// survey (simulated and decoded, a 0.5 m grid), each of its 294 points checked against the rest is at most
/// 4.8 dB from its neighbours' mean, at a lamp's cone edge; a hand, a body or a changed gain moves a reading
/// 10 to 20 dB.
pub const STRENGTH_OFF_DB: f64 = 10.0;

/// Why a tag is doubted.
#[derive(Debug, Clone, PartialEq)]
pub enum Doubt {
    /// It hears `heard` beacons where its `neighbours` within `radius_m` hear `mean_heard` on average.
    FewerBeacons { heard: usize, neighbours: usize, radius_m: f64, mean_heard: f64 },
    /// It hears `id` at `dbfs` where its `neighbours` that heard it read `expected_dbfs`.
    Strength { id: BeaconId, dbfs: f64, expected_dbfs: f64, neighbours: usize },
}

impl fmt::Display for Doubt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::FewerBeacons { heard, neighbours, radius_m, mean_heard } => {
                let beacons = if heard == 1 { "beacon" } else { "beacons" };
                // A whole mean reads as one ("6"), else to a tenth ("4.6").
                let mean = if (mean_heard - mean_heard.round()).abs() < 0.05 {
                    format!("{mean_heard:.0}")
                } else {
                    format!("{mean_heard:.1}")
                };
                write!(
                    f,
                    "hears {heard} {beacons}; its {neighbours} neighbours within {radius_m:.0} m hear {mean} on average"
                )
            }
            Self::Strength { id, dbfs, expected_dbfs, neighbours } => {
                let off = dbfs - expected_dbfs;
                let (by, way) = (off.abs(), if off > 0.0 { "stronger" } else { "weaker" });
                write!(
                    f,
                    "hears {id} at {dbfs:.1} dBFS, {by:.1} dB {way} than its {neighbours} neighbours ({expected_dbfs:.1} dBFS)"
                )
            }
        }
    }
}

/// The doubts about `tag` from the fingerprints of `map` on its floor (the tag itself, if in `map`, is
/// skipped by position: a fingerprint at the very spot is not its own neighbour).
pub fn check_tag<'a>(tag: &Fingerprint, map: impl IntoIterator<Item = &'a Fingerprint>) -> Vec<Doubt> {
    let neighbours = neighbours(tag, map);
    let mut doubts = Vec::new();
    if neighbours.len() >= MIN_NEIGHBOURS {
        let mean_heard = neighbours.iter().map(|(_, f)| f.heard.len() as f64).sum::<f64>() / neighbours.len() as f64;
        let heard = tag.heard.len();
        if mean_heard - heard as f64 >= FEWER_BEACONS_BY && heard as f64 <= mean_heard / 2.0 {
            doubts.push(Doubt::FewerBeacons {
                heard,
                neighbours: neighbours.len(),
                radius_m: NEIGHBOUR_RADIUS_M,
                mean_heard,
            });
        }
    }
    for h in &tag.heard {
        let (mut sum, mut weight, mut n) = (0.0, 0.0, 0);
        for (d2, f) in &neighbours {
            let Some(v) = f.amplitude_dbfs(h.id) else { continue };
            let w = 1.0 / (d2 + 0.25);
            sum += w * v;
            weight += w;
            n += 1;
        }
        if n < MIN_NEIGHBOURS {
            continue;
        }
        let expected_dbfs = sum / weight;
        if (h.mean_dbfs - expected_dbfs).abs() > STRENGTH_OFF_DB {
            doubts.push(Doubt::Strength { id: h.id, dbfs: h.mean_dbfs, expected_dbfs, neighbours: n });
        }
    }
    doubts
}

/// The [`NEIGHBOURS`] nearest of `map` to `tag` on its floor within [`NEIGHBOUR_RADIUS_M`], with their squared
/// distances, nearest first.
fn neighbours<'a>(tag: &Fingerprint, map: impl IntoIterator<Item = &'a Fingerprint>) -> Vec<(f64, &'a Fingerprint)> {
    let mut near: Vec<(f64, &Fingerprint)> = map
        .into_iter()
        .filter(|f| f.floor == tag.floor)
        .map(|f| ((f.x_m - tag.x_m).powi(2) + (f.y_m - tag.y_m).powi(2), f))
        .filter(|(d2, _)| *d2 > 1e-12 && *d2 <= NEIGHBOUR_RADIUS_M * NEIGHBOUR_RADIUS_M)
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    near.truncate(NEIGHBOURS);
    near
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::Heard;

    fn at(x_m: f64, y_m: f64, heard: &[(u16, f64)]) -> Fingerprint {
        let heard = heard
            .iter()
            .map(|&(id, mean_dbfs)| Heard {
                id: BeaconId::Manchester(id),
                mean_dbfs,
                std_db: 0.5,
                frames_ok: 20,
                frames_bad: 0,
            })
            .collect();
        Fingerprint::new((x_m, y_m, 0.8), "0", heard)
    }

    const SIX: [(u16, f64); 6] = [(1, -20.0), (2, -25.0), (3, -30.0), (4, -32.0), (5, -35.0), (6, -38.0)];

    /// Five fingerprints a metre round (2, 2), each hearing the six lamps of `SIX`.
    fn ring() -> Vec<Fingerprint> {
        [(1.0, 2.0), (3.0, 2.0), (2.0, 1.0), (2.0, 3.0), (3.0, 3.0)].map(|(x, y)| at(x, y, &SIX)).to_vec()
    }

    #[test]
    fn a_tag_hearing_one_lamp_among_neighbours_hearing_six_is_doubted_in_plain_words() {
        let doubts = check_tag(&at(2.0, 2.0, &[(1, -21.0)]), &ring());
        assert_eq!(doubts, vec![Doubt::FewerBeacons { heard: 1, neighbours: 5, radius_m: 3.0, mean_heard: 6.0 }]);
        assert_eq!(doubts[0].to_string(), "hears 1 beacon; its 5 neighbours within 3 m hear 6 on average");
    }

    #[test]
    fn a_tag_that_agrees_with_its_neighbours_or_hears_one_fewer_is_not_doubted() {
        assert_eq!(check_tag(&at(2.0, 2.0, &SIX), &ring()), vec![]);
        assert_eq!(check_tag(&at(2.0, 2.0, &SIX[..5]), &ring()), vec![]);
    }

    #[test]
    fn a_strength_many_db_off_its_neighbours_is_doubted_and_a_few_db_is_not() {
        let mut heard = SIX;
        heard[1].1 = -40.0; // 15 dB weaker than all five read it
        heard[2].1 = -34.0; // 4 dB: within what half a metre changes
        let doubts = check_tag(&at(2.0, 2.0, &heard), &ring());
        assert_eq!(doubts.len(), 1, "{doubts:?}");
        let Doubt::Strength { id, expected_dbfs, neighbours, .. } = doubts[0] else { panic!("{doubts:?}") };
        assert_eq!((id, neighbours), (BeaconId::Manchester(2), 5));
        assert!((expected_dbfs + 25.0).abs() < 1e-9);
        assert_eq!(
            doubts[0].to_string(),
            "hears 0x0002 at -40.0 dBFS, 15.0 dB weaker than its 5 neighbours (-25.0 dBFS)"
        );
    }

    #[test]
    fn too_few_neighbours_or_another_floor_or_far_ones_give_no_doubt() {
        let lonely = at(2.0, 2.0, &[(1, -60.0)]);
        assert_eq!(check_tag(&lonely, &ring()[..2]), vec![], "two neighbours are no map");
        let upstairs: Vec<Fingerprint> = ring().into_iter().map(|f| Fingerprint { floor: "1".into(), ..f }).collect();
        assert_eq!(check_tag(&lonely, &upstairs), vec![]);
        let far: Vec<Fingerprint> = ring().into_iter().map(|f| Fingerprint { x_m: f.x_m + 5.0, ..f }).collect();
        assert_eq!(check_tag(&lonely, &far), vec![]);
        assert_eq!(check_tag(&lonely, &[]), vec![]);
    }

    /// The demo survey is what one photodiode hears, decoded: no hand, no wrong gain, no misplaced tag. Checked
    /// point by point against the rest, at most one point in a hundred is doubted, and only where the physics
    /// hides lamps: a doubted point hears fewer beacons (never a strength off), and among the lamps it misses
    /// within 20 dB of its strongest are two within 1 dB of each other (by the per-lamp model at that spot),
    /// which on one clock rate hide each other from one photodiode. Its strengths keep a margin to the
    /// threshold.
    #[test]
    fn the_demo_survey_checked_point_by_point_doubts_only_where_equal_lamps_hide_each_other() {
        let demo = crate::survey::load_str(include_str!("../../../surveys/demo.ron"), "demo.ron").unwrap();
        let truth = crate::sim::SurveyScene { noise_db: 0.0, ..crate::sim::SurveyScene::default() }.ideal_survey();
        let (mut worst_db, mut doubted) = (0.0f64, 0);
        for (i, f) in demo.fingerprints.iter().enumerate() {
            let rest = demo.fingerprints.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, g)| g);
            let near = neighbours(f, rest.clone());
            for h in &f.heard {
                let (mut sum, mut weight) = (0.0, 0.0);
                for (d2, g) in &near {
                    if let Some(v) = g.amplitude_dbfs(h.id) {
                        sum += v / (d2 + 0.25);
                        weight += 1.0 / (d2 + 0.25);
                    }
                }
                if weight > 0.0 {
                    worst_db = worst_db.max((h.mean_dbfs - sum / weight).abs());
                }
            }
            let doubts = check_tag(f, rest);
            if doubts.is_empty() {
                continue;
            }
            doubted += 1;
            assert!(doubts.iter().all(|d| matches!(d, Doubt::FewerBeacons { .. })), "fingerprint {i}: {doubts:?}");
            let spot = truth.fingerprints.iter().find(|g| (g.x_m, g.y_m) == (f.x_m, f.y_m)).expect("a grid point");
            let strongest = spot.heard.iter().map(|h| h.mean_dbfs).fold(f64::MIN, f64::max);
            let missed: Vec<f64> = spot
                .heard
                .iter()
                .filter(|h| f.amplitude_dbfs(h.id).is_none() && h.mean_dbfs > strongest - 20.0)
                .map(|h| h.mean_dbfs)
                .collect();
            let hidden_pair =
                missed.iter().enumerate().any(|(k, a)| missed[k + 1..].iter().any(|b| (a - b).abs() < 1.0));
            assert!(
                hidden_pair,
                "fingerprint {i} at ({}, {}): {doubts:?}, it misses lamps at {missed:?} dBFS",
                f.x_m, f.y_m
            );
        }
        eprintln!("{doubted} of the demo's {} points doubted; worst gap {worst_db:.1} dB", demo.fingerprints.len());
        assert!(doubted * 100 <= demo.fingerprints.len(), "{doubted} of {} doubted", demo.fingerprints.len());
        assert!(worst_db < STRENGTH_OFF_DB - 2.0, "the threshold leaves a margin: {worst_db:.1} dB");
    }
}
