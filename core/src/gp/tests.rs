//! Checked against the textbook equations computed here independently (dense matrices, a plain Cholesky),
//! the gradient against finite differences, and fits against the parameters that drew the data.

use super::*;
use crate::sim::{LightFieldScan, Rng, light_field_readings};

/// A plain dense Cholesky, `A = L L'` (row-major `n x n`).
fn cholesky(a: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                l[i][j] = (a[i][i] - s).sqrt();
            } else {
                l[i][j] = (a[i][j] - s) / l[j][j];
            }
        }
    }
    l
}

/// `A^-1 b` through the Cholesky factor.
fn solve(l: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = l.len();
    let mut z = vec![0.0; n];
    for i in 0..n {
        z[i] = (b[i] - (0..i).map(|k| l[i][k] * z[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (z[i] - (i + 1..n).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    x
}

fn se(a: &[f64], b: &[f64], lengths: &[f64], signal_std: f64) -> f64 {
    let r: f64 = a.iter().zip(b).zip(lengths).map(|((a, b), l)| ((a - b) / l).powi(2)).sum();
    signal_std * signal_std * (-0.5 * r).exp()
}

/// `K = k(X, X) + diagonal I`, dense.
fn kernel_matrix(inputs: &Inputs, lengths: &[f64], sf: f64, diagonal: f64) -> Vec<Vec<f64>> {
    let n = inputs.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| se(inputs.row(i), inputs.row(j), lengths, sf) + if i == j { diagonal } else { 0.0 })
                .collect()
        })
        .collect()
}

fn random_inputs(n: usize, dims: usize, seed: u64, scale: f64) -> Inputs {
    let mut rng = Rng::new(seed);
    Inputs::new(dims, (0..n * dims).map(|_| rng.range(0.0, scale)).collect()).unwrap()
}

fn theta_of(lengths: &[f64], signal_std: f64, noise_std: f64) -> Vec<f64> {
    let mut t: Vec<f64> = lengths.iter().map(|l| l.ln()).collect();
    t.extend([signal_std.ln(), noise_std.ln()]);
    t
}

#[test]
fn likelihood_and_predictions_match_the_textbook_equations() {
    let inputs = random_inputs(12, 2, 3, 2.0);
    let mut rng = Rng::new(4);
    let targets: Vec<f64> = (0..12).map(|i| inputs.row(i)[0].sin() * 3.0 + rng.gaussian() * 0.2 - 40.0).collect();
    let (lengths, sf, sn) = ([0.7, 1.3], 2.5, 0.3);
    let n = inputs.len();
    let m = targets.iter().sum::<f64>() / n as f64;
    let k = kernel_matrix(&inputs, &lengths, sf, sn * sn);
    let l = cholesky(&k);
    let r: Vec<f64> = targets.iter().map(|y| y - m).collect();
    let alpha = solve(&l, &r);
    let expected = -0.5 * r.iter().zip(&alpha).map(|(r, a)| r * a).sum::<f64>()
        - (0..n).map(|i| l[i][i].ln()).sum::<f64>()
        - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    let (lml, _, mean) = fit::log_marginal_likelihood_and_gradient(
        &inputs,
        &targets,
        Lengths::PerAxis,
        Mean::Data,
        &theta_of(&lengths, sf, sn),
    );
    assert!((lml - expected).abs() < 1e-10 * expected.abs().max(1.0), "{lml} against {expected}");
    assert!((mean - m).abs() < 1e-12);

    let hyper = Hyperparameters { length_scales: vec![Some(0.7), Some(1.3)], signal_std: sf, noise_std: sn };
    let gp = Gp::with_hyperparameters(inputs.clone(), &targets, hyper, m).unwrap();
    assert!((gp.log_marginal_likelihood() - expected).abs() < 1e-10 * expected.abs());
    assert_eq!(gp.jitter(), 0.0);
    for x in [[0.3, 1.1], [1.9, 0.2], [5.0, 5.0]] {
        let ks: Vec<f64> = (0..n).map(|i| se(inputs.row(i), &x, &lengths, sf)).collect();
        let mean = m + ks.iter().zip(&alpha).map(|(k, a)| k * a).sum::<f64>();
        let v = solve(&l, &ks);
        let variance = sf * sf - ks.iter().zip(&v).map(|(k, v)| k * v).sum::<f64>();
        let p = gp.predict(&x);
        assert!((p.mean - mean).abs() < 1e-9, "{x:?}: {} against {mean}", p.mean);
        assert!((p.variance - variance).abs() < 1e-9, "{x:?}: {} against {variance}", p.variance);
    }
    // Far from every point the prior: the mean and the signal variance.
    let far = gp.predict(&[50.0, 50.0]);
    assert!((far.mean - m).abs() < 1e-9 && (far.variance - sf * sf).abs() < 1e-9);
}

#[test]
fn fitted_mean_is_the_generalized_least_squares_mean() {
    let inputs = random_inputs(15, 1, 5, 3.0);
    let targets: Vec<f64> = (0..15).map(|i| (inputs.row(i)[0] * 2.0).cos() + 10.0).collect();
    let (lengths, sf, sn) = ([0.5], 1.0, 0.1);
    let n = inputs.len();
    let k = kernel_matrix(&inputs, &lengths, sf, sn * sn);
    let l = cholesky(&k);
    let (u, v) = (solve(&l, &vec![1.0; n]), solve(&l, &targets));
    let expected = v.iter().sum::<f64>() / u.iter().sum::<f64>();
    let (_, _, mean) = fit::log_marginal_likelihood_and_gradient(
        &inputs,
        &targets,
        Lengths::PerAxis,
        Mean::Fitted,
        &theta_of(&lengths, sf, sn),
    );
    assert!((mean - expected).abs() < 1e-10, "{mean} against {expected}");
}

#[test]
fn gradient_matches_finite_differences() {
    let inputs = random_inputs(40, 3, 8, 2.0);
    let mut rng = Rng::new(9);
    let targets: Vec<f64> = (0..40).map(|i| inputs.row(i)[0] * inputs.row(i)[1] + rng.gaussian() * 0.3).collect();
    for (lengths, theta) in
        [(Lengths::PerAxis, theta_of(&[0.6, 1.1, 2.0], 1.4, 0.25)), (Lengths::Isotropic, theta_of(&[0.9], 0.8, 0.4))]
    {
        for mean in [Mean::Data, Mean::Fitted] {
            let (_, grad, _) = fit::log_marginal_likelihood_and_gradient(&inputs, &targets, lengths, mean, &theta);
            for p in 0..theta.len() {
                let h = 1e-5;
                let at = |d: f64| {
                    let mut t = theta.clone();
                    t[p] += d;
                    fit::log_marginal_likelihood_and_gradient(&inputs, &targets, lengths, mean, &t).0
                };
                let numeric = (at(h) - at(-h)) / (2.0 * h);
                assert!(
                    (grad[p] - numeric).abs() < 1e-6 * numeric.abs().max(1.0),
                    "{lengths:?} {mean:?} parameter {p}: {} against {numeric}",
                    grad[p]
                );
            }
        }
    }
}

/// `n` draws of a GP prior with these parameters, at random inputs (plain Cholesky of the kernel matrix).
fn drawn(n: usize, lengths: &[f64], sf: f64, sn: f64, seed: u64) -> (Inputs, Vec<f64>) {
    let inputs = random_inputs(n, lengths.len(), seed, 5.0);
    let l = cholesky(&kernel_matrix(&inputs, lengths, sf, 1e-8));
    let mut rng = Rng::new(seed + 1);
    let z: Vec<f64> = (0..n).map(|_| rng.gaussian()).collect();
    let targets = (0..n).map(|i| (0..=i).map(|k| l[i][k] * z[k]).sum::<f64>() + sn * rng.gaussian() - 50.0).collect();
    (inputs, targets)
}

#[test]
fn a_fit_recovers_the_parameters_that_drew_the_data() {
    let (inputs, targets) = drawn(300, &[0.8, 2.0], 3.0, 0.3, 11);
    let options = FitOptions { restarts: 2, ..FitOptions::default() };
    let (gp, report) = fit(inputs, &targets, &options).unwrap();
    let h = gp.hyperparameters();
    let [Some(l0), Some(l1)] = h.length_scales[..] else { panic!("{h:?}") };
    assert!((l0 / 0.8 - 1.0).abs() < 0.2 && (l1 / 2.0 - 1.0).abs() < 0.3, "{h:?}");
    assert!((h.noise_std / 0.3 - 1.0).abs() < 0.2, "{h:?}");
    assert!((h.signal_std / 3.0 - 1.0).abs() < 0.5, "{h:?}");
    assert_eq!(report.starts.len(), 3);
    assert!(report.subsample.is_none());
    // The fit is a maximum: every start ended at or below it.
    assert!(report.starts.iter().all(|s| *s <= report.log_marginal_likelihood + 1e-6), "{report:?}");
    assert!((gp.log_marginal_likelihood() - report.log_marginal_likelihood).abs() < 1e-9);
}

#[test]
fn a_subsampled_fit_polished_on_all_points_is_as_good_as_a_full_one() {
    let (inputs, targets) = drawn(500, &[1.0, 1.5], 2.0, 0.2, 21);
    let full = FitOptions { restarts: 1, subsample: 1000, ..FitOptions::default() };
    let sub = FitOptions { restarts: 1, subsample: 150, ..FitOptions::default() };
    let (a, _) = fit(inputs.clone(), &targets, &full).unwrap();
    let (b, report) = fit(inputs, &targets, &sub).unwrap();
    assert_eq!(report.subsample, Some(150));
    assert!(
        b.log_marginal_likelihood() > a.log_marginal_likelihood() - 1e-3 * a.log_marginal_likelihood().abs(),
        "{} against {}",
        b.log_marginal_likelihood(),
        a.log_marginal_likelihood()
    );
}

#[test]
fn a_light_field_is_predicted_within_its_noise_on_held_out_points() {
    let readings = light_field_readings(&LightFieldScan::default(), 700, 5);
    let db: Vec<f64> = readings.iter().map(|(_, v)| 20.0 * v.log10()).collect();
    let rows: Vec<[f64; 3]> = readings.iter().map(|(p, _)| *p).collect();
    let (train, test) = (500, 200);
    let inputs = Inputs::from_rows(&rows[..train]).unwrap();
    let (gp, _) = fit(inputs, &db[..train], &FitOptions::default()).unwrap();
    let mut out = vec![Prediction::default(); test];
    let flat: Vec<f64> = rows[train..].iter().flatten().copied().collect();
    gp.predict_into(&flat, &mut out);
    let rmse = (out.iter().zip(&db[train..]).map(|(p, y)| (p.mean - y).powi(2)).sum::<f64>() / test as f64).sqrt();
    let spread = {
        let m = db.iter().sum::<f64>() / db.len() as f64;
        (db.iter().map(|y| (y - m).powi(2)).sum::<f64>() / db.len() as f64).sqrt()
    };
    // 3 % noise is 0.26 dB; the tilt adds its own, unexplained by position.
    assert!(rmse < 0.15 * spread && rmse < 1.5, "held-out RMSE {rmse} dB, targets spread {spread} dB");
    let std_ok = out.iter().all(|p| p.variance >= 0.0 && p.std() < spread);
    assert!(std_ok);
    // Predictions one at a time agree with the blocks.
    let one = gp.predict(&flat[..3]);
    assert!((one.mean - out[0].mean).abs() < 1e-9 && (one.variance - out[0].variance).abs() < 1e-9);
}

#[test]
fn a_prediction_grid_agrees_with_the_model_within_its_interpolation_error() {
    let readings = light_field_readings(&LightFieldScan::default(), 400, 6);
    let rows: Vec<[f64; 3]> = readings.iter().map(|(p, _)| *p).collect();
    let db: Vec<f64> = readings.iter().map(|(_, v)| 20.0 * v.log10()).collect();
    let (gp, _) =
        fit(Inputs::from_rows(&rows).unwrap(), &db, &FitOptions { restarts: 0, ..FitOptions::default() }).unwrap();
    let grid = PredictionGrid::new(&gp, 0.1);
    assert!(grid.spacing_m().iter().all(|h| *h <= 0.1 + 1e-12), "{:?}", grid.spacing_m());
    let h = gp.hyperparameters();
    let shortest = h.length_scales.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    // The estimate of the module's docs, s_f h^2 / (8 l^2): the RMS error is of its size (measured 1.5 times
    // it, 0.026 dB), the worst, in front of the lamp where the field is steepest, ten times (0.16 dB).
    let estimate = h.signal_std * 0.01 / (8.0 * shortest * shortest);
    let mut rng = Rng::new(7);
    let (mut worst, mut squares): (f64, f64) = (0.0, 0.0);
    for _ in 0..500 {
        let x = [rng.range(0.4, 2.7), rng.range(-1.25, 1.25), rng.range(-0.7, 0.7)];
        let (a, b) = (grid.predict(&x), gp.predict(&x));
        worst = worst.max((a.mean - b.mean).abs());
        squares += (a.mean - b.mean).powi(2);
        // The standard deviation dips at each reading and rises between them, fastest where readings thin
        // out: within 10 % (measured 7 % at worst; a reading's own noise, 0.3 dB, adds to it when localizing).
        assert!((a.std() / b.std() - 1.0).abs() < 0.1, "{x:?}: {a:?} against {b:?}");
    }
    let rms = (squares / 500.0).sqrt();
    assert!(
        rms < 2.0 * estimate && worst < 12.0 * estimate && worst > 0.0,
        "RMS {rms} dB, worst {worst} dB, estimate {estimate} dB"
    );
    // Outside the grid, the model itself.
    assert_eq!(grid.predict(&[5.0, 0.0, 0.0]), gp.predict(&[5.0, 0.0, 0.0]));
}

#[test]
fn an_axis_without_spread_is_left_out() {
    let mut rng = Rng::new(31);
    let rows: Vec<[f64; 3]> = (0..60).map(|_| [rng.range(0.0, 4.0), rng.range(0.0, 4.0), 1.2]).collect();
    let targets: Vec<f64> = rows.iter().map(|p| -30.0 - 2.0 * (p[0] - 2.0).powi(2)).collect();
    let (gp, _) = fit(Inputs::from_rows(&rows).unwrap(), &targets, &FitOptions::default()).unwrap();
    let h = gp.hyperparameters();
    assert!(h.length_scales[0].is_some() && h.length_scales[1].is_some() && h.length_scales[2].is_none(), "{h:?}");
    // The height does not matter to the model.
    let (a, b) = (gp.predict(&[2.0, 2.0, 1.2]), gp.predict(&[2.0, 2.0, 3.0]));
    assert_eq!(a, b);
    assert!((a.mean + 30.0).abs() < 0.5, "{a:?}");
}

#[test]
fn duplicate_positions_fit_and_a_noiseless_kernel_gets_a_stated_jitter() {
    let rows: Vec<[f64; 2]> = (0..30).map(|i| [f64::from(i % 10), f64::from(i % 10) * 0.5]).collect();
    let targets: Vec<f64> = (0..30).map(|i| f64::from(i % 10).sin() + f64::from(i / 10) * 0.01).collect();
    let inputs = Inputs::from_rows(&rows).unwrap();
    assert!(fit(inputs.clone(), &targets, &FitOptions::default()).is_ok());
    let hyper = Hyperparameters { length_scales: vec![Some(2.0), Some(2.0)], signal_std: 1.0, noise_std: 0.0 };
    let gp = Gp::with_hyperparameters(inputs, &targets, hyper, 0.0).unwrap();
    assert!(gp.jitter() > 0.0 && gp.jitter() <= 1e-4, "{}", gp.jitter());
}

#[test]
fn bad_input_is_an_error() {
    let two = Inputs::from_rows(&[[0.0, 0.0], [1.0, 1.0]]).unwrap();
    assert_eq!(fit(two, &[1.0, 2.0], &FitOptions::default()).unwrap_err(), GpError::TooFewPoints { found: 2 });
    let three = Inputs::from_rows(&[[0.0, 0.0], [1.0, 1.0], [2.0, 0.5]]).unwrap();
    assert!(matches!(fit(three.clone(), &[1.0, 2.0], &FitOptions::default()), Err(GpError::Mismatch { .. })));
    assert_eq!(
        fit(three.clone(), &[1.0, f64::NAN, 2.0], &FitOptions::default()).unwrap_err(),
        GpError::NotFinite { index: 1 }
    );
    assert_eq!(Inputs::new(2, vec![0.0, 1.0, f64::INFINITY, 0.0]).unwrap_err(), GpError::NotFinite { index: 1 });
    assert!(Inputs::new(2, vec![0.0, 1.0, 2.0]).is_err());
    let same = Inputs::from_rows(&[[1.0, 1.0]; 5]).unwrap();
    assert_eq!(fit(same, &[1.0, 2.0, 3.0, 4.0, 5.0], &FitOptions::default()).unwrap_err(), GpError::NoSpread);
    let bad = Hyperparameters { length_scales: vec![Some(-1.0), Some(1.0)], signal_std: 1.0, noise_std: 0.1 };
    assert_eq!(Gp::with_hyperparameters(three, &[1.0, 2.0, 3.0], bad, 0.0).unwrap_err(), GpError::BadHyperparameters);
}

mod survey_models {
    use super::super::models::{self, ModelsFile};
    use super::*;
    use crate::sim::SurveyScene;

    fn office() -> crate::survey::Survey {
        SurveyScene { grid_m: 1.0, ..SurveyScene::default() }.ideal_survey()
    }

    #[test]
    fn models_of_a_survey_predict_its_beacons_and_round_trip_through_a_file() {
        let survey = office();
        let beacon = survey.beacons[0].id;
        let options = FitOptions { restarts: 1, ..FitOptions::default() };
        let (model, _) = models::fit_beacon(&survey, beacon, &options).unwrap();
        // Every point at one height: no z length scale.
        assert!(model.length_scales_m[2].is_none() && model.length_scales_m[0].is_some(), "{model:?}");
        // The survey's noise is 2 dB; the fitted noise says so.
        assert!((1.2..3.0).contains(&model.noise_std_db), "{model:?}");
        let gp = model.gp().unwrap();
        for &(x, y, z, a) in model.readings.iter().step_by(7) {
            let p = gp.predict(&[x, y, z]);
            assert!((p.mean - a).abs() < 3.0 * model.noise_std_db + 1.0, "at ({x}, {y}): {p:?} against {a}");
        }
        let mut file = ModelsFile::new(&survey);
        file.models.push(model);
        let dir = std::env::temp_dir().join(format!("lumisurvey-gp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = models::models_path(&dir.join("office.ron"));
        assert!(path.ends_with("office.models.ron"));
        models::save(&path, &file).unwrap();
        let loaded = models::load(&path).unwrap();
        assert_eq!(loaded, file);
        assert!(loaded.stale(&survey).is_empty());
        // A fingerprint re-recorded: the model is stale.
        let mut changed = survey.clone();
        let f = changed.fingerprints.iter_mut().find(|f| f.amplitude_dbfs(beacon).is_some()).unwrap();
        f.heard.iter_mut().find(|h| h.id == beacon).unwrap().mean_dbfs += 1.0;
        assert_eq!(loaded.stale(&changed), vec![beacon]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_models_file_is_a_clear_error() {
        let survey = office();
        let (model, _) =
            models::fit_beacon(&survey, survey.beacons[1].id, &FitOptions { restarts: 0, ..FitOptions::default() })
                .unwrap();
        let mut file = ModelsFile::new(&survey);
        file.models.push(model);
        let text = ron::ser::to_string(&file).unwrap();
        let newer = text.replacen("version:1", "version:7", 1);
        assert!(
            matches!(models::load_str(&newer, "m.ron"), Err(GpError::NewerVersion { found: 7, .. })),
            "{newer:.80}"
        );
        let edited = text.replacen("readings:[(", "readings:[(1", 1);
        assert!(matches!(models::load_str(&edited, "m.ron"), Err(GpError::Corrupt { .. })));
        let broken = &text[..text.len() / 2];
        let err = models::load_str(broken, "m.ron").unwrap_err();
        assert!(matches!(err, GpError::Parse { .. }), "{err}");
        assert!(matches!(models::load(std::path::Path::new("/nonexistent/m.ron")), Err(GpError::Read { .. })));
    }

    #[test]
    fn a_beacon_heard_at_too_few_points_gets_no_model() {
        let mut survey = office();
        let beacon = survey.beacons[2].id;
        let mut kept = 0;
        for f in &mut survey.fingerprints {
            if f.amplitude_dbfs(beacon).is_some() {
                kept += 1;
                if kept > 2 {
                    f.heard.retain(|h| h.id != beacon);
                }
            }
        }
        let err = models::fit_beacon(&survey, beacon, &FitOptions::default()).unwrap_err();
        assert_eq!(err, GpError::TooFewPoints { found: 2 });
    }
}
