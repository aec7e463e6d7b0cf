//! Localization at campus scale: 200 lamps on a 20 x 10 grid 5 m apart (100 x 50 m), the receiver hearing
//! those within about 7 m (about 6 of them), surveyed on a grid of 1e3, 1e5 and 1e6 points with 2 dB noise.
//! Query time through the index, the whole job of building a map of 1e5 and answering 10,000 queries (the
//! scikit-learn comparison), and RON save and load.

use std::time::Duration;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use lumisurvey_core::localize::{Config, DEFAULT_FLOOR_DBFS, Map, Method};
use lumisurvey_core::sim::{SimulatedQuery, SurveyScene};
use lumisurvey_core::survey::{self, Survey};

/// The campus surveyed with about `points` fingerprints.
fn campus(points: usize) -> SurveyScene {
    let area = 100.0 * 50.0;
    SurveyScene {
        width_m: 100.0,
        depth_m: 50.0,
        beacons: 200,
        grid_m: (area / points as f64).sqrt(),
        noise_db: 2.0,
        detection_dbfs: -61.0,
        ..SurveyScene::default()
    }
}

fn queries(scene: &SurveyScene, n: usize) -> Vec<SimulatedQuery> {
    scene.ideal_queries(n)
}

fn query_time(c: &mut Criterion) {
    let mut group = c.benchmark_group("localize: one query, wknn k=4");
    for points in [1_000usize, 100_000, 1_000_000] {
        let scene = campus(points);
        let survey = scene.ideal_survey();
        let heard: usize = survey.fingerprints.iter().map(|f| f.heard.len()).sum();
        eprintln!(
            "{} fingerprints, {:.1} beacons heard a point",
            survey.fingerprints.len(),
            heard as f64 / survey.fingerprints.len() as f64
        );
        let map = Map::from_survey(&survey, DEFAULT_FLOOR_DBFS);
        drop(survey);
        let qs = queries(&scene, 1000);
        let config = Config { method: Method::Wknn, k: 4 };
        let mut i = 0;
        group.bench_function(format!("{points} fingerprints"), |b| {
            b.iter(|| {
                i = (i + 1) % qs.len();
                map.locate(&qs[i].heard, &config)
            });
        });
    }
    group.finish();
}

fn whole_job(c: &mut Criterion) {
    // Compared with scikit-learn's KNeighborsRegressor (k = 5, uniform) on the same data: docs/sklearn_knn.py.
    // The campus (200 beacons, 5.5 heard a point) and the office of the accuracy target (6 beacons, all
    // heard everywhere) on a grid fine enough for 1e5 fingerprints.
    let office = SurveyScene { grid_m: (80.0f64 / 100_000.0).sqrt(), ..SurveyScene::default() };
    let mut group = c.benchmark_group("localize: build 1e5 + 10,000 queries, knn k=5");
    group.sample_size(10);
    for (name, scene) in [("campus", campus(100_000)), ("office", office)] {
        let survey = scene.ideal_survey();
        let qs: Vec<_> = queries(&scene, 10_000).into_iter().map(|q| q.heard).collect();
        let config = Config { method: Method::Knn, k: 5 };
        group.bench_function(format!("whole job, {name}"), |b| {
            b.iter(|| {
                let map = Map::from_survey(&survey, DEFAULT_FLOOR_DBFS);
                map.locate_all(&qs, &config).len()
            });
        });
        // Its two parts: the map (one core) and the queries (all cores).
        group.bench_function(format!("build, {name}"), |b| {
            b.iter(|| Map::from_survey(&survey, DEFAULT_FLOOR_DBFS).len());
        });
        let map = Map::from_survey(&survey, DEFAULT_FLOOR_DBFS);
        group.bench_function(format!("queries, {name}"), |b| b.iter(|| map.locate_all(&qs, &config).len()));
    }
    group.finish();
}

fn ron_files(c: &mut Criterion) {
    let mut group = c.benchmark_group("survey RON");
    group.sample_size(10);
    for points in [100_000usize, 1_000_000] {
        let survey: Survey = campus(points).ideal_survey();
        let text = survey::to_ron(&survey).expect("RON");
        eprintln!("{} fingerprints: {:.0} MB of RON", survey.fingerprints.len(), text.len() as f64 / 1e6);
        let dir = std::env::temp_dir().join(format!("lumisurvey-bench-ron-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a folder");
        let path = dir.join("campus.ron");
        survey::save(&path, &survey).expect("saved");
        group.bench_function(format!("save {points}"), |b| {
            b.iter(|| survey::save(&path, &survey).expect("saved"));
        });
        group.bench_function(format!("load {points}"), |b| {
            b.iter_batched(|| (), |()| survey::load(&path).expect("loaded"), BatchSize::PerIteration);
        });
        let _ = std::fs::remove_dir_all(&dir);
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(5)).warm_up_time(Duration::from_secs(1));
    targets = query_time, whole_job, ron_files
}
criterion_main!(benches);
