//! Light-field models end to end, through the built binary: `simulate light-field` scans one lamp, `gp fit`
//! models it (the `--json` contract), `gp predict` reads the model back at new points; the demo survey's
//! beacons each get a model, one refit keeps the others, a changed survey makes a model stale; bad input is
//! one clear line.

use lumisurvey_tests::{ok, run, scratch_dir, text, workspace_root};
use serde_json::Value;

fn refused(args: &[&str], what: &str) {
    let out = run(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(err.contains(what), "{args:?}: {err}");
    assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
}

/// The ideal reading of the scan's lamp at `x` metres straight ahead, facing it: the simulator's optics.
fn ideal_dbfs(x: f64) -> f64 {
    use lumisurvey_core::sim::{Led, Photodiode, Pose, received_swing_v};
    let led = Led { position_m: [0.0; 3], axis: [1.0, 0.0, 0.0], half_power_angle_deg: 60.0, optical_power_w: 1.0 };
    let pose = Pose { position_m: [x, 0.0, 0.0], normal: [-1.0, 0.0, 0.0] };
    20.0 * received_swing_v(&led, &Photodiode::default(), &pose, 1.0).log10()
}

#[test]
fn a_scanned_lamp_is_fit_and_predicted_at_new_points() {
    let dir = scratch_dir("gp-scan");
    let scan = dir.join("scan.ron");
    let scan_s = scan.to_str().unwrap();
    ok(&["simulate", "light-field", "-o", scan_s, "--points", "600", "--seed", "3"]);
    let out = ok(&["gp", "fit", "--survey", scan_s, "--ard", "--restarts", "2", "--json"]);
    let json: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let models = json["models"].as_array().expect("models");
    assert_eq!(models.len(), 1);
    let m = &models[0];
    assert_eq!(m["beacon"], "0x0101");
    assert_eq!(m["points"], 600);
    let scales: Vec<f64> = m["length_scales_m"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(scales.len(), 3);
    // The field changes over tenths of a metre to a metre in a 2.5 m box.
    assert!(scales.iter().all(|l| (0.2..3.0).contains(l)), "{scales:?}");
    // 3 % noise a reading is 0.26 dB; the hand's tilt adds to it.
    let noise = m["noise_std_db"].as_f64().unwrap();
    assert!((0.2..0.8).contains(&noise), "{m}");
    assert!(m["signal_std_db"].as_f64().unwrap() > 3.0 && m["log_marginal_likelihood"].is_f64() && m["fit_s"].is_f64());
    let models_file = dir.join("scan.models.ron");
    assert!(models_file.exists());

    let points = dir.join("p.csv");
    std::fs::write(&points, "x_m,y_m,z_m\n0.8,0,0\n1.6,0,0\n2.4,0,0\n").unwrap();
    let out_csv = dir.join("out.csv");
    let predict = ["gp", "predict", "--models", models_file.to_str().unwrap(), "--points", points.to_str().unwrap()];
    ok(&[&predict[..], &["-o", out_csv.to_str().unwrap(), "--survey", scan_s]].concat());
    let body = std::fs::read_to_string(&out_csv).unwrap();
    let mut lines = body.lines();
    assert_eq!(lines.next(), Some("x_m,y_m,z_m,0x0101_mean_dbfs,0x0101_std_db"));
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        // The scan's readings average the hand's tilt (up to 20 degrees: at most 0.6 dB less than facing), and
        // the model smooths the field's steep rise towards the lamp (measured: +0.37 dB at 0.8 m).
        let truth = ideal_dbfs(v[0]);
        assert!((v[3] - truth).abs() < 1.0, "{line}: ideal {truth:.2}");
        assert!(v[4] > 0.0 && v[4] < 0.5, "{line}");
    }
}

#[test]
fn every_demo_beacon_gets_a_model_and_a_changed_survey_makes_one_stale() {
    let dir = scratch_dir("gp-demo");
    let survey = dir.join("demo.ron");
    std::fs::copy(workspace_root().join("surveys/demo.ron"), &survey).unwrap();
    let survey_s = survey.to_str().unwrap();
    let out = ok(&["gp", "fit", "--survey", survey_s, "--restarts", "1", "--json"]);
    let json: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let models = json["models"].as_array().expect("models");
    assert_eq!(models.len(), 6, "{json}");
    for m in models {
        // Every point at the receiver's height: no length scale along z. Each point's level is a mean over
        // about 150 frames: a few tenths of a dB of noise (measured 0.24 to 0.44 dB).
        assert!(m["length_scales_m"][2].is_null() && m["length_scales_m"][0].is_f64(), "{m}");
        assert!((0.05..3.0).contains(&m["noise_std_db"].as_f64().unwrap()), "{m}");
    }
    let models_file = dir.join("demo.models.ron");
    let first = models[0]["beacon"].as_str().unwrap().to_owned();
    // One refit keeps the other five.
    let out = ok(&["gp", "fit", "--survey", survey_s, "--beacon", &first, "--json"]);
    let json: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["models"].as_array().unwrap().len(), 1);
    let saved = std::fs::read_to_string(&models_file).unwrap();
    assert_eq!(saved.matches("beacon:").count(), 6, "{saved:.300}");

    // A point re-recorded: predicting with the survey named says which model is stale.
    let body = std::fs::read_to_string(&survey).unwrap();
    let at = body.find("mean_dbfs:").unwrap() + "mean_dbfs:".len();
    let end = at + body[at..].find(',').unwrap();
    let changed = format!("{}{}{}", &body[..at], " -99.0", &body[end..]);
    std::fs::write(&survey, changed).unwrap();
    let points = dir.join("p.csv");
    std::fs::write(&points, "x_m,y_m,z_m\n5,4,0.8\n").unwrap();
    let out_csv = dir.join("out.csv");
    let out = ok(&[
        "gp",
        "predict",
        "--models",
        models_file.to_str().unwrap(),
        "--points",
        points.to_str().unwrap(),
        "-o",
        out_csv.to_str().unwrap(),
        "--survey",
        survey_s,
    ]);
    let err = text(&out.stderr);
    assert_eq!(err.matches("is stale").count(), 1, "{err}");
    let header = std::fs::read_to_string(&out_csv).unwrap();
    assert_eq!(header.lines().next().unwrap().split(',').count(), 3 + 2 * 6);
}

#[test]
fn bad_input_is_one_clear_line() {
    let dir = scratch_dir("gp-bad");
    let scan = dir.join("scan.ron");
    let scan_s = scan.to_str().unwrap();
    ok(&["simulate", "light-field", "-o", scan_s, "--points", "2"]);
    let out = run(&["gp", "fit", "--survey", scan_s]);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("0x0101: no model (2 points are too few") && err.contains("error: no beacon of"), "{err}");
    assert!(!dir.join("scan.models.ron").exists());
    refused(&["gp", "fit", "--survey", scan_s, "--beacon", "0x0202"], "0x0202 is heard at no fingerprint");
    ok(&["simulate", "light-field", "-o", scan_s, "--points", "50"]);
    ok(&["gp", "fit", "--survey", scan_s]);
    let models = dir.join("scan.models.ron");
    let models_s = models.to_str().unwrap();
    let points = dir.join("p.csv");
    let out_csv = dir.join("out.csv");
    let predict = |csv: &str| {
        std::fs::write(&points, csv).unwrap();
        vec![
            "gp",
            "predict",
            "--models",
            models_s,
            "--points",
            points.to_str().unwrap(),
            "-o",
            out_csv.to_str().unwrap(),
        ]
    };
    refused(&predict("x_m,y_m,z_m\n1,NaN,0\n"), "not a finite number");
    refused(&predict("x_m,y_m,z_m\n,,\n"), "has no position");
    refused(&predict("x_m,y_m,z_m\n"), "no points");
    assert!(!out_csv.exists());
    let saved = std::fs::read_to_string(&models).unwrap();
    std::fs::write(&models, saved.replacen("version: 1", "version: 9", 1)).unwrap();
    refused(&predict("x_m,y_m,z_m\n1,0,0\n"), "newer than this lumisurvey reads");
    // A refit never replaces what it cannot read whole.
    let newer = std::fs::read_to_string(&models).unwrap();
    for args in [vec!["gp", "fit", "--survey", scan_s], vec!["gp", "fit", "--survey", scan_s, "--beacon", "0x0101"]] {
        refused(&args, "newer than this lumisurvey reads");
        assert_eq!(std::fs::read_to_string(&models).unwrap(), newer);
    }
    std::fs::write(&models, &saved[..saved.len() / 2]).unwrap();
    refused(&predict("x_m,y_m,z_m\n1,0,0\n"), "malformed models file");
    let broken = std::fs::read_to_string(&models).unwrap();
    refused(&["gp", "fit", "--survey", scan_s, "--beacon", "0x0101"], "refit every beacon");
    assert_eq!(std::fs::read_to_string(&models).unwrap(), broken);
    std::fs::write(&models, b"(version: 1, survey: \"\xff\xfe\", models: [])").unwrap();
    refused(&predict("x_m,y_m,z_m\n1,0,0\n"), "not UTF-8 text");
    std::fs::write(&models, &saved.as_bytes()[..7]).unwrap();
    refused(&predict("x_m,y_m,z_m\n1,0,0\n"), "malformed models file");
    std::fs::write(&models, saved.replacen("readings: [(", "readings: [(9", 1)).unwrap();
    refused(&predict("x_m,y_m,z_m\n1,0,0\n"), "does not match its own readings");
    assert!(!out_csv.exists());
}

#[test]
fn bayes_refuses_models_it_cannot_use_and_warns_of_stale_ones() {
    let dir = scratch_dir("gp-bayes-bad");
    let (survey, other, queries) = (dir.join("office.ron"), dir.join("other.ron"), dir.join("q.csv"));
    let (survey_s, other_s, queries_s) = (survey.to_str().unwrap(), other.to_str().unwrap(), queries.to_str().unwrap());
    ok(&[
        "simulate",
        "survey",
        "-o",
        survey_s,
        "--grid-m",
        "1",
        "--ideal",
        "--queries",
        queries_s,
        "--query-count",
        "5",
    ]);
    fn localize<'a>(s: &'a str, queries: &'a str) -> Vec<&'a str> {
        vec!["localize", "--survey", s, "--query", queries, "--method", "bayes", "--json"]
    }
    refused(&localize(survey_s, queries_s), "needs the survey's light-field models: none at");
    ok(&["gp", "fit", "--survey", survey_s]);
    let models = dir.join("office.models.ron");
    let json = ok(&localize(survey_s, queries_s));
    assert!(text(&json.stdout).contains("\"queries\":5"), "{}", text(&json.stdout));
    // Another survey's models, named with --models.
    ok(&["simulate", "survey", "-o", other_s, "--grid-m", "1", "--ideal", "--seed", "9"]);
    let renamed = std::fs::read_to_string(other_s).unwrap().replacen("name: \"", "name: \"elsewhere ", 1);
    std::fs::write(other_s, renamed).unwrap();
    let mut args = localize(other_s, queries_s);
    args.extend(["--models", models.to_str().unwrap()]);
    refused(&args, "not of");
    // A survey changed since its models were fit: localized, with a warning naming the stale beacons.
    let changed = std::fs::read_to_string(survey_s).unwrap().replacen("mean_dbfs: -", "mean_dbfs: -1", 1);
    std::fs::write(survey_s, changed).unwrap();
    let out = ok(&localize(survey_s, queries_s));
    assert!(text(&out.stderr).contains("no longer match the survey's readings"), "{}", text(&out.stderr));
    // A broken models file: one line, no answer.
    let saved = std::fs::read_to_string(&models).unwrap();
    std::fs::write(&models, &saved[..saved.len() / 3]).unwrap();
    refused(&localize(survey_s, queries_s), "malformed models file");
    std::fs::write(&models, saved.replacen("models: [", "models: [], x: [", 1)).unwrap();
    refused(&localize(survey_s, queries_s), "malformed models file");
    let mut grid = localize(survey_s, queries_s);
    grid.extend(["--grid-m", "0"]);
    let out = run(&grid);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
}

/// Held-out RMSE of a model fit to the rows of `rows` not in every fifth, scored on every fifth.
fn held_out(rows: &[(Vec<f64>, f64)], ard: bool) -> (lumisurvey_core::gp::Hyperparameters, f64, f64) {
    use lumisurvey_core::gp::{FitOptions, Inputs, Lengths, Prediction, fit};
    let dims = rows[0].0.len();
    let (train, test): (Vec<_>, Vec<_>) = rows.iter().enumerate().partition(|(i, _)| i % 5 != 4);
    let inputs = Inputs::new(dims, train.iter().flat_map(|(_, r)| r.0.clone()).collect()).expect("finite inputs");
    let targets: Vec<f64> = train.iter().map(|(_, r)| r.1).collect();
    let lengths = if ard { Lengths::PerAxis } else { Lengths::Isotropic };
    let (gp, _) = fit(inputs, &targets, &FitOptions { lengths, ..FitOptions::default() }).expect("a fit");
    let points: Vec<f64> = test.iter().flat_map(|(_, r)| r.0.clone()).collect();
    let mut out = vec![Prediction::default(); test.len()];
    gp.predict_into(&points, &mut out);
    let rmse =
        (out.iter().zip(&test).map(|(p, (_, r))| (p.mean - r.1).powi(2)).sum::<f64>() / test.len() as f64).sqrt();
    let mean = test.iter().map(|(_, r)| r.1).sum::<f64>() / test.len() as f64;
    let spread = (test.iter().map(|(_, r)| (r.1 - mean).powi(2)).sum::<f64>() / test.len() as f64).sqrt();
    (gp.hyperparameters().clone(), rmse, spread)
}

/// VLP36: 200 measured fingerprints of 36 ceiling LEDs (normalised swing), one model an LED over (x, y) in
/// dB, from the points that heard it. `cargo test -p lumisurvey-tests --test gp -- --nocapture real` prints
/// the README's figures.
#[test]
fn real_fingerprints_of_36_leds_are_modelled() {
    let Some(dir) = lumisurvey_tests::shared_data("vlp36_rss_fingerprints") else { return };
    let body = std::fs::read_to_string(dir.join("vlp36_knn_refs_200.csv")).unwrap();
    let rows: Vec<Vec<f64>> =
        body.lines().skip(1).map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    let (mut scales, mut rmses, mut spreads) = (Vec::new(), Vec::new(), Vec::new());
    for led in 0..36 {
        let heard: Vec<(Vec<f64>, f64)> = rows
            .iter()
            .filter(|r| r[2 + led] > 0.0)
            .map(|r| (vec![r[0] / 1000.0, r[1] / 1000.0], 20.0 * r[2 + led].log10()))
            .collect();
        let (h, rmse, spread) = held_out(&heard, true);
        scales.extend(h.length_scales.iter().flatten().copied());
        rmses.push(rmse);
        spreads.push(spread);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (scale, rmse, spread) = (median(&mut scales), median(&mut rmses), median(&mut spreads));
    eprintln!(
        "VLP36: 36 LEDs, median length scale {scale:.2} m, held-out RMSE median {rmse:.2} dB (spread {spread:.2} dB)"
    );
    // LEDs 0.5 m apart at 1.7 m above the receiver: the field changes over about a metre.
    assert!((0.3..3.0).contains(&scale), "{scale}");
    assert!(rmse < 0.5 * spread, "{rmse} against {spread}");
}

/// Morales et al.: 6924 real photodiode readings of path loss against distance and the two angles. One
/// model over (distance m, irradiance angle, incidence angle), ARD, on the laboratory's runs after the first
/// (whose gain differs by 10 dB) with a distance read (0 is the ranger's "no echo"), a third of them, a fifth
/// of those held out. These readings hardly follow distance (a line in log distance: 0.7 dB a decade at
/// 0/0 degrees, residual 4 dB), so the model finds a length scale in distance at its lower bound (it
/// follows neighbours, which are neighbours in time) and explains a quarter of the spread: measured
/// held-out RMSE 3.1 dB of 4.1.
#[test]
fn real_path_loss_against_distance_and_angle_is_modelled() {
    let Some(dir) = lumisurvey_tests::shared_data("vlc_pathloss_morales") else { return };
    let body = std::fs::read_to_string(dir.join("vlc_pathloss_dataset.csv")).unwrap();
    let rows: Vec<(Vec<f64>, f64)> = body
        .lines()
        .skip(1)
        .enumerate()
        .filter_map(|(i, l)| {
            let c: Vec<&str> = l.split(',').collect();
            let v = |k: usize| c[k].parse::<f64>().ok();
            let (d, rad, inc, loss) = (v(1)?, v(2)?, v(3)?, v(8)?);
            (i >= 494 && c[7] == "laboratorio" && d > 0.0 && loss.is_finite())
                .then(|| (vec![d / 100.0, rad, inc], loss))
        })
        .step_by(3)
        .collect();
    let (h, rmse, spread) = held_out(&rows, true);
    let l = &h.length_scales;
    eprintln!(
        "Morales: {} readings, length scales {:.2} m, {:.1} and {:.1} degrees, noise {:.2} dB, held-out RMSE {rmse:.2} dB (spread {spread:.2} dB)",
        rows.len(),
        l[0].unwrap_or(f64::NAN),
        l[1].unwrap_or(f64::NAN),
        l[2].unwrap_or(f64::NAN),
        h.noise_std
    );
    assert!(rmse < 0.9 * spread, "{rmse} against {spread}");
}

#[test]
fn the_papers_figures_are_drawn_from_a_survey_its_models_and_a_recording() {
    let dir = scratch_dir("gp-plot");
    let scan = dir.join("scan.ron");
    let scan_s = scan.to_str().unwrap();
    ok(&["simulate", "light-field", "-o", scan_s, "--points", "300"]);
    ok(&["gp", "fit", "--survey", scan_s, "--ard", "--restarts", "0"]);
    let models = dir.join("scan.models.ron");
    let wav = dir.join("fade.wav");
    ok(&["simulate", "audio", "-o", wav.to_str().unwrap(), "--seconds", "6", "--snr-db", "16", "--fade-db", "30"]);
    let png = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let (fig7, fig8, fig9) = (png("fig7.png"), png("fig8.png"), png("fig9.png"));
    ok(&["plot", "gp", "--models", models.to_str().unwrap(), "-o", &fig7]);
    ok(&["plot", "strength", "--survey", scan_s, "-o", &fig8]);
    ok(&["plot", "ber", wav.to_str().unwrap(), "--id", "0x1234", "-o", &fig9]);
    for fig in [&fig7, &fig8, &fig9] {
        let bytes = std::fs::read(fig).unwrap();
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "{fig}: {} bytes", bytes.len());
    }
    let out = run(&["plot", "strength", "--survey", scan_s, "-o", &png("fig.jpg")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("name it .png"), "{}", text(&out.stderr));
    // A beacon with no position: no distances to measure.
    let body =
        std::fs::read_to_string(&scan).unwrap().replacen("position_m: Some((0.0, 0.0, 0.0))", "position_m: None", 1);
    std::fs::write(&scan, body).unwrap();
    let out = run(&["plot", "strength", "--survey", scan_s, "-o", &fig8]);
    assert!(text(&out.stderr).contains("has no position"), "{}", text(&out.stderr));
}
