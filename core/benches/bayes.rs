//! Bayesian localization on the demo survey's light-field models (`surveys/demo.ron`, six lamps, 0.1 m
//! grid): building the light map from its models, the grid posterior of one observation, and the smoothed
//! particle track of a 60 s walk through the office (every lamp summed, decoded by the production decoder;
//! 2000 particles, 120 steps).

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lumisurvey_core::audio::RobustDecoder;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::gp::{FitOptions, ModelsFile, models};
use lumisurvey_core::localize::bayes::LightMap;
use lumisurvey_core::localize::bayes::filter::{FilterConfig, track};
use lumisurvey_core::localize::track::TrackConfig;
use lumisurvey_core::sim::SurveyScene;

fn bayes(c: &mut Criterion) {
    let survey =
        lumisurvey_core::survey::load_str(include_str!("../../surveys/demo.ron"), "demo.ron").expect("the demo");
    let mut file = ModelsFile::new(&survey);
    for beacon in survey.beacons.iter().map(|b| b.id) {
        file.models.push(models::fit_beacon(&survey, beacon, &FitOptions::default()).expect("a model").0);
    }
    let mut group = c.benchmark_group("bayes");
    group.sample_size(10).measurement_time(Duration::from_secs(10));
    group.bench_function("light map of the demo survey's six models, 0.1 m grid", |b| {
        b.iter(|| LightMap::new(&survey, &file, 0.1).expect("a map"));
    });
    let map = LightMap::new(&survey, &file, 0.1).expect("a map");
    let heard = [(BeaconId::Manchester(0x0102), -28.0), (BeaconId::Manchester(0x0103), -32.5)];
    group.bench_function("grid posterior of one observation", |b| b.iter(|| map.posterior(&heard)));
    let scene = SurveyScene::default();
    let walk = scene.random_walk(60.0, 0.8, 1);
    let samples = scene.walk_capture(&walk, 60.0, 1).render();
    let mut found = Vec::new();
    RobustDecoder::new(&scene.decoder_config().expect("a config")).push(&samples, &mut found);
    let config = TrackConfig::default();
    group.bench_function("smoothed particle track of a 60 s walk, 2000 particles", |b| {
        b.iter(|| track(&map, &found, 60.0, &config, &FilterConfig::default()));
    });
    group.finish();
}

criterion_group!(benches, bayes);
criterion_main!(benches);
