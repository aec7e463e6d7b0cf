use super::*;
use crate::sim::{Rng, SurveyScene};

fn errors(map: &Map, queries: &[crate::sim::SimulatedQuery], config: &Config) -> Vec<f64> {
    let mut e: Vec<f64> = queries
        .iter()
        .map(|q| {
            let est = map.locate(&q.heard, config).unwrap();
            let (x, y, _) = est.position_m;
            ((x - q.position_m.0).powi(2) + (y - q.position_m.1).powi(2)).sqrt()
        })
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

#[test]
fn the_simulated_office_localizes_within_the_target() {
    // 10 x 8 m, 6 lamps, a 0.5 m grid, 2 dB noise: weighted kNN's median error at most 0.35 m.
    let scene = SurveyScene::default();
    let map = Map::from_survey(&scene.ideal_survey(), DEFAULT_FLOOR_DBFS);
    assert_eq!(map.len(), 20 * 16);
    let queries = scene.ideal_queries(500);
    let wknn = errors(&map, &queries, &Config { method: Method::Wknn, k: 4 });
    let knn = errors(&map, &queries, &Config { method: Method::Knn, k: 4 });
    let median = |e: &[f64]| e[e.len() / 2];
    assert!(median(&wknn) <= 0.35, "wknn median {:.3} m", median(&wknn));
    assert!(median(&knn) <= 0.45, "knn median {:.3} m", median(&knn));
}

/// A random sparse map: `n` fingerprints over `beacons` beacons, each hearing about `per` of them.
fn random_map(n: usize, beacons: u16, per: usize, seed: u64) -> (Map, Vec<Vec<(BeaconId, f64)>>) {
    let mut rng = Rng::new(seed);
    let mut all = Vec::new();
    let points: Vec<_> = (0..n)
        .map(|i| {
            let heard: Vec<(BeaconId, f64)> = (0..per)
                .map(|_| {
                    let b = 1 + (rng.uniform() * f64::from(beacons)) as u16;
                    (BeaconId::Manchester(b), -20.0 - 50.0 * rng.uniform())
                })
                .collect();
            all.push(heard.clone());
            Point { position_m: (i as f64, 0.0, 0.0), floor: if i % 7 == 0 { "1" } else { "0" }, heard }
        })
        .collect();
    (Map::new(points, DEFAULT_FLOOR_DBFS), all)
}

/// Random queries of up to `max_heard` beacons drawn from `1..=id_range` (some the map never heard) get the
/// same nearest distances from `map.nearest` as from a full scan (ties may pick another fingerprint).
fn assert_matches_full_scan(map: &Map, id_range: f64, max_heard: usize, seed: u64) {
    let mut rng = Rng::new(seed);
    for trial in 0..300 {
        let n = 1 + trial % max_heard;
        let query: Vec<(BeaconId, f64)> = (0..n)
            .map(|_| (BeaconId::Manchester(1 + (rng.uniform() * id_range) as u16), -15.0 - 60.0 * rng.uniform()))
            .collect();
        for k in [1, 4, 9] {
            let fast = map.nearest(&query, k);
            let slow = map.nearest_exhaustive(&query, k);
            assert_eq!(fast.len(), slow.len());
            for (a, b) in fast.iter().zip(&slow) {
                assert!((a.distance_db - b.distance_db).abs() < 1e-3, "trial {trial}, k {k}: {fast:?} vs {slow:?}");
            }
        }
    }
}

#[test]
fn the_index_finds_exactly_what_a_full_scan_finds() {
    let (map, _) = random_map(3000, 40, 5, 7);
    assert!(map.tree.is_none());
    assert_matches_full_scan(&map, 45.0, 6, 99);
}

#[test]
fn distance_counts_the_floor_for_beacons_heard_by_one_side_only() {
    let a = BeaconId::Manchester(0x0a0a);
    let b = BeaconId::Manchester(0x0b0b);
    let c = BeaconId::Manchester(0x0c0c);
    let points = vec![
        Point { position_m: (0.0, 0.0, 0.0), floor: "0", heard: vec![(a, -30.0), (b, -40.0)] },
        Point { position_m: (5.0, 0.0, 0.0), floor: "0", heard: vec![(a, -30.0)] },
    ];
    let map = Map::new(points, -100.0);
    // Query hears a at -31 and c at -90: to point 0, 1 + (-40 - -100)^2 + (-90 - -100)^2.
    let n = map.nearest(&[(a, -31.0), (c, -90.0)], 2);
    let d0 = (1.0f64 + 3600.0 + 100.0).sqrt();
    let d1 = (1.0f64 + 100.0).sqrt();
    assert_eq!(n[0].index, 1);
    assert!((n[0].distance_db - d1).abs() < 1e-4 && (n[1].distance_db - d0).abs() < 1e-4, "{n:?}");
}

/// One lamp heard: placed by its amplitude among all fingerprints (weighted kNN), not at its cell's centroid.
/// A room the other tests do not use, with the detection threshold high enough that a quarter of the queries
/// hear one lamp; the median error of those was 1.55 m at the cell's centroid, 0.81 m now.
#[test]
fn one_beacon_heard_is_placed_by_its_amplitude() {
    let scene = SurveyScene { width_m: 12.0, depth_m: 9.0, detection_dbfs: -45.0, seed: 5, ..SurveyScene::default() };
    let survey = scene.ideal_survey();
    let map = Map::from_survey(&survey, DEFAULT_FLOOR_DBFS);
    let one: Vec<_> = scene.ideal_queries(3000).into_iter().filter(|q| q.heard.len() == 1).collect();
    assert!(one.len() > 500, "{} one-lamp queries", one.len());
    let e = errors(&map, &one, &Config { method: Method::Wknn, k: 4 });
    assert!(e[e.len() / 2] <= 1.0, "median {:.2} m over {} one-lamp queries", e[e.len() / 2], e.len());
    assert!(map.locate(&[], &Config::default()).is_none());
    assert!(map.locate(&[(BeaconId::Manchester(0x7777), -20.0)], &Config::default()).is_none());
}

#[test]
fn the_floor_is_the_neighbours_majority() {
    let (map, heard) = random_map(700, 30, 6, 3);
    for i in (0..700).step_by(7) {
        let est = map.locate(&heard[i], &Config { method: Method::Wknn, k: 1 }).unwrap();
        assert_eq!(est.floor, "1", "fingerprint {i} is on floor 1");
        assert_eq!(est.neighbours[0].index, i);
        assert!(est.neighbours[0].distance_db < 1e-2, "{:?}", est.neighbours[0]);
    }
}

#[test]
fn a_map_of_few_beacons_searches_its_tree_exactly() {
    // 12 beacons: the k-d tree answers; it must agree with a full scan, with unknown and missing beacons.
    let (map, _) = random_map(4000, 12, 5, 11);
    assert!(map.tree.is_some());
    assert_matches_full_scan(&map, 14.0, 5, 5);
}
