//! Gaussian-process regression at the paper's size: 1389 readings in a 2.5 x 2.7 x 1.6 m box in front of one
//! lamp (the simulator's light-field scan), targets in dB. The whole fit (ARD, 3 restarts on a subsample,
//! polished on every point), one likelihood with its gradient on all points (what a polishing step costs),
//! and 10,000 predictions of mean and variance, exact and from a grid cache of 0.1 m. The scikit-learn comparison: `docs/sklearn_gp.py`.

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lumisurvey_core::gp::{self, FitOptions, Inputs, Prediction};
use lumisurvey_core::sim::{LightFieldScan, light_field_readings};

/// The paper's 1389 readings, and the dB targets.
fn paper_scan() -> (Inputs, Vec<f64>) {
    let readings = light_field_readings(&LightFieldScan::default(), 1389, 1);
    let rows: Vec<[f64; 3]> = readings.iter().map(|(p, _)| *p).collect();
    let db = readings.iter().map(|(_, v)| 20.0 * v.log10()).collect();
    (Inputs::from_rows(&rows).expect("finite"), db)
}

fn fit(c: &mut Criterion) {
    let (inputs, targets) = paper_scan();
    let options = FitOptions::default();
    let (model, report) = gp::fit(inputs.clone(), &targets, &options).expect("fits");
    eprintln!("{:?} {report:?}", model.hyperparameters());
    let mut group = c.benchmark_group("gp");
    group.sample_size(10).measurement_time(Duration::from_secs(20));
    group.bench_function("fit 1389 points in 3-D, ARD, 3 restarts", |b| {
        b.iter(|| gp::fit(inputs.clone(), &targets, &options).expect("fits"));
    });
    let hyper = model.hyperparameters().clone();
    group.bench_function("exact inference at fitted parameters, 1389 points", |b| {
        b.iter(|| {
            gp::Gp::with_hyperparameters(inputs.clone(), &targets, hyper.clone(), model.mean()).expect("factors")
        });
    });
    let queries = light_field_readings(&LightFieldScan::default(), 10_000, 2);
    let flat: Vec<f64> = queries.iter().flat_map(|(p, _)| *p).collect();
    let mut out = vec![Prediction::default(); queries.len()];
    group.bench_function("10,000 predictions, mean and variance, exact", |b| {
        b.iter(|| model.predict_into(&flat, &mut out));
    });
    let grid = gp::PredictionGrid::new(&model, 0.1);
    group.bench_function("10,000 predictions, mean and variance, from the 0.1 m grid", |b| {
        b.iter(|| {
            for (p, o) in queries.iter().zip(out.iter_mut()) {
                *o = grid.predict(&p.0);
            }
        });
    });
    group.bench_function("the 0.1 m grid of the fitted model (20,160 exact predictions)", |b| {
        b.iter(|| gp::PredictionGrid::new(&model, 0.1));
    });
    group.finish();
}

criterion_group!(benches, fit);
criterion_main!(benches);
