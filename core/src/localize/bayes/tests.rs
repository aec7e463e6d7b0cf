use super::*;
use crate::gp::{FitOptions, models};
use crate::localize::{Config, Map};
use crate::sim::SurveyScene;
use crate::survey::{Fingerprint, Heard};

/// The committed demo survey: the default office (`SurveyScene::default()`), recorded and decoded.
fn demo() -> Survey {
    crate::survey::load_str(include_str!("../../../../surveys/demo.ron"), "demo.ron").unwrap()
}

/// Every beacon's model of `survey` (one restart: the tests need a model, not the best one).
fn models_of(survey: &Survey) -> ModelsFile {
    let mut file = ModelsFile::new(survey);
    let options = FitOptions { restarts: 1, ..FitOptions::default() };
    for beacon in survey.beacons.iter().map(|b| b.id) {
        if let Ok((model, _)) = models::fit_beacon(survey, beacon, &options) {
            file.models.push(model);
        }
    }
    file
}

fn distance(a: (f64, f64, f64), b: (f64, f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn the_detection_model_matches_captures_the_survey_did_not_see() {
    // Random spots of the demo office, each a dwell rendered (every lamp summed) and decoded; the model was
    // fit on the survey's grid. What it gives each beacon at each spot against whether the decoder heard it.
    let survey = demo();
    let map = LightMap::new(&survey, &models_of(&survey), 0.1).unwrap();
    let queries = SurveyScene::default().rendered_queries(100).unwrap();
    // Bins of what the model says: (count, heard, sum of the probabilities).
    let mut bins = [(0usize, 0usize, 0.0f64); 3];
    let (mut loss, mut heard_count, mut total) = (0.0, 0, 0);
    for q in &queries {
        for &b in map.beacons() {
            let p = map.heard_probability(b, 0, q.position_m.0, q.position_m.1).unwrap();
            let heard = q.heard.iter().any(|h| h.0 == b);
            let bin = &mut bins[if p < 0.2 {
                0
            } else if p < 0.6 {
                1
            } else {
                2
            }];
            *bin = (bin.0 + 1, bin.1 + usize::from(heard), bin.2 + p);
            loss -= if heard { p.ln() } else { (1.0 - p).ln() };
            heard_count += usize::from(heard);
            total += 1;
        }
    }
    let share = heard_count as f64 / total as f64;
    let constant = -(share * share.ln() + (1.0 - share) * (1.0 - share).ln());
    let loss = loss / total as f64;
    let said_and_heard: Vec<(usize, f64, f64)> =
        bins.iter().map(|&(n, h, p)| (n, p / n.max(1) as f64, h as f64 / n.max(1) as f64)).collect();
    eprintln!(
        "detection, (spots, mean said, share heard) below 0.2, 0.2 to 0.6, above: {said_and_heard:.3?}; log loss \
         {loss:.3} (a constant {share:.2}: {constant:.3}), of {total}"
    );
    assert!(bins[0].0 + bins[2].0 > total * 2 / 3, "the model is undecided at most spots");
    for &(n, said, heard) in &[said_and_heard[0], said_and_heard[2]] {
        assert!(n > 50 && (said - heard).abs() < 0.1, "said {said:.3}, heard {heard:.3} at {n} spots");
    }
    assert!(loss < 0.6 * constant, "log loss {loss:.3} against a constant's {constant:.3}");
}

#[test]
fn one_observation_is_placed_better_than_by_nearest_match() {
    // The same kind of queries, placed by the grid posterior and by weighted kNN on the same survey.
    let survey = demo();
    let map = LightMap::new(&survey, &models_of(&survey), 0.1).unwrap();
    let knn = Map::from_survey(&survey, crate::localize::DEFAULT_FLOOR_DBFS);
    let queries = SurveyScene { seed: 7, ..SurveyScene::default() }.rendered_queries(60).unwrap();
    let (mut bayes, mut wknn) = (Vec::new(), Vec::new());
    for q in queries.iter().filter(|q| !q.heard.is_empty()) {
        let posterior = map.posterior(&q.heard).unwrap();
        let total: f64 = posterior.floors.iter().flat_map(|f| &f.probability).map(|&p| f64::from(p)).sum();
        assert!((total - 1.0).abs() < 1e-3, "the posterior sums to {total}");
        let e = &posterior.estimate;
        assert!(e.ellipse.is_some() && e.uncertainty_m > 0.0);
        bayes.push(distance(e.position_m, q.position_m));
        wknn.push(distance(knn.locate(&q.heard, &Config::default()).unwrap().position_m, q.position_m));
    }
    let (bayes, wknn) = (median(bayes), median(wknn));
    eprintln!("one observation: Bayes median {bayes:.3} m, weighted kNN {wknn:.3} m");
    assert!(bayes < 0.8 * wknn, "Bayes {bayes:.3} m, weighted kNN {wknn:.3} m");
}

/// A room of two beacons along x, each heard within 4 m of its lamp at `-40 - 5 d` dBFS.
fn two_lamp_survey() -> Survey {
    let mut survey = Survey::new("two lamps");
    for id in [1u16, 2] {
        survey.beacons.push(crate::survey::SurveyBeacon::new(BeaconId::Manchester(id)));
    }
    for i in 0..=20 {
        for j in 0..=4 {
            let (x, y) = (f64::from(i) * 0.5, f64::from(j) * 0.5);
            let heard: Vec<Heard> = [(1u16, 0.0), (2, 10.0)]
                .iter()
                .filter_map(|&(id, lamp_x)| {
                    let d = (x - lamp_x).hypot(y - 1.0);
                    (d < 4.0).then(|| Heard {
                        id: BeaconId::Manchester(id),
                        mean_dbfs: -40.0 - 5.0 * d,
                        std_db: 0.5,
                        frames_ok: 50,
                        frames_bad: 0,
                    })
                })
                .collect();
            survey.fingerprints.push(Fingerprint::new((x, y, 0.8), "0", heard));
        }
    }
    survey
}

#[test]
fn not_hearing_a_lamp_places_the_receiver_away_from_it() {
    // Beacon 1 heard at -52.5 dBFS: 2.5 m from its lamp, on either side. Beacon 2 is not heard, and it would
    // be within 4 m of its own lamp (x = 10): the receiver is on the side away from it.
    let survey = two_lamp_survey();
    let map = LightMap::new(&survey, &models_of(&survey), 0.1).unwrap();
    let posterior = map.posterior(&[(BeaconId::Manchester(1), -52.5)]).unwrap();
    let (x, y, _) = posterior.estimate.position_m;
    assert!(x < 2.5 && (y - 1.0).abs() < 1.0, "{x:.2}, {y:.2}");
    // Both heard, 2.5 m from each lamp's side towards the other: between them, at x = 5.
    let between = map.posterior(&[(BeaconId::Manchester(1), -65.0), (BeaconId::Manchester(2), -65.0)]).unwrap();
    assert!((between.estimate.position_m.0 - 5.0).abs() < 0.5, "{:?}", between.estimate.position_m);
    assert!(map.posterior(&[(BeaconId::Manchester(9), -40.0)]).is_none(), "a beacon without a model");
}

#[test]
fn models_of_another_survey_or_none_are_refused() {
    let survey = two_lamp_survey();
    let mut models = models_of(&survey);
    let mut other = survey.clone();
    other.name = "elsewhere".into();
    assert!(matches!(LightMap::new(&other, &models, 0.1), Err(BayesError::OtherSurvey { .. })));
    models.models.clear();
    assert!(matches!(LightMap::new(&survey, &models, 0.1), Err(BayesError::NoModels)));
}

#[test]
fn a_huge_floor_takes_a_coarser_grid() {
    // A fingerprint 100 km away: a 0.1 m grid over that floor would be 2.5 * 10^7 cells.
    let mut survey = two_lamp_survey();
    survey.fingerprints[0].x_m = -100_000.0;
    let models = models_of(&survey);
    let map = LightMap::new(&survey, &models, 0.1).unwrap();
    assert!(map.spacing_m() > 0.2, "{}", map.spacing_m());
}

#[test]
fn an_ellipse_is_of_its_covariance() {
    let e = Ellipse::of_covariance(4.0, 0.0, 1.0);
    assert!((e.semi_major_m - 2.0).abs() < 1e-12 && (e.semi_minor_m - 1.0).abs() < 1e-12);
    assert!(e.angle_deg.abs() < 1e-9);
    let tilted = Ellipse::of_covariance(2.5, 1.5, 2.5);
    assert!((tilted.semi_major_m - 2.0).abs() < 1e-12 && (tilted.semi_minor_m - 1.0).abs() < 1e-12);
    assert!((tilted.angle_deg - 45.0).abs() < 1e-9, "{}", tilted.angle_deg);
}

#[test]
fn the_floor_whose_lamps_are_heard_is_the_most_likely() {
    // Two floors 3.2 m apart, two lamps on each, every fingerprint hearing its own floor's lamps only.
    let mut survey = Survey::new("two floors");
    for id in [1u16, 2, 3, 4] {
        survey.beacons.push(crate::survey::SurveyBeacon::new(BeaconId::Manchester(id)));
    }
    for (floor, z, lamps) in [("ground", 0.8, [(1u16, 1.0), (2, 7.0)]), ("first", 4.0, [(3, 1.0), (4, 7.0)])] {
        for i in 0..=16 {
            for j in 0..=4 {
                let (x, y) = (f64::from(i) * 0.5, f64::from(j) * 0.5);
                let heard = lamps
                    .iter()
                    .map(|&(id, lamp_x)| Heard {
                        id: BeaconId::Manchester(id),
                        mean_dbfs: -30.0 - 4.0 * (x - lamp_x).hypot(y - 1.0),
                        std_db: 0.5,
                        frames_ok: 50,
                        frames_bad: 0,
                    })
                    .collect();
                survey.fingerprints.push(Fingerprint::new((x, y, z), floor, heard));
            }
        }
    }
    let map = LightMap::new(&survey, &models_of(&survey), 0.1).unwrap();
    assert_eq!(map.floor_names().collect::<Vec<_>>(), ["ground", "first"]);
    // Beacon 3 heard near its lamp: the first floor, near x = 1 (its level there 2 m from beacon 3's lamp).
    let posterior = map.posterior(&[(BeaconId::Manchester(3), -38.0), (BeaconId::Manchester(4), -50.0)]).unwrap();
    let e = &posterior.estimate;
    assert_eq!(e.floor, "first");
    assert!((e.position_m.2 - 4.0).abs() < 1e-9);
    let mass: Vec<f64> = posterior.floors.iter().map(|f| f.probability.iter().map(|&p| f64::from(p)).sum()).collect();
    assert!(mass[1] > 0.99, "{mass:?}");
    // On the ground floor, beacon 3 is never heard: its chance there is the least.
    assert!(map.heard_probability(BeaconId::Manchester(3), 0, 1.0, 1.0).unwrap() < 0.1);
    assert!(map.heard_probability(BeaconId::Manchester(3), 1, 1.0, 1.0).unwrap() > 0.5);
}
