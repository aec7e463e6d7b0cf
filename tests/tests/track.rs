//! Offline localization end to end, through the built binary: `simulate walk` records a walk through the
//! demo office, `track` follows it against the committed demo survey (recorded and decoded, as a photodiode
//! hears); `survey build` makes a survey from recordings and refuses a bad line without writing.

use lumisurvey_tests::{ok, run, scratch_dir, text, workspace_root};
use serde_json::Value;

/// `(t_s, x_m, y_m)` of a truth CSV.
fn truth(path: &std::path::Path) -> Vec<(f64, f64, f64)> {
    let body = std::fs::read_to_string(path).expect("the truth CSV");
    body.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().expect("a number")).collect();
            (v[0], v[1], v[2])
        })
        .collect()
}

/// The walk's errors: each located step against where the receiver was at that moment.
fn errors(track: &Value, truth: &[(f64, f64, f64)]) -> Vec<f64> {
    let number = |v: &Value| v.as_f64().expect("a number");
    let mut e: Vec<f64> = track["track"]
        .as_array()
        .expect("a track")
        .iter()
        .map(|s| {
            let t = number(&s["t_s"]);
            let nearest = truth.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()));
            let &(_, x, y) = nearest.expect("a truth");
            (number(&s["x_m"]) - x).hypot(number(&s["y_m"]) - y)
        })
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

#[test]
fn a_walk_through_the_demo_office_is_tracked() {
    let dir = scratch_dir("track");
    let (wav, truth_csv, track_csv) = (dir.join("walk.wav"), dir.join("truth.csv"), dir.join("track.csv"));
    ok(&[
        "simulate",
        "walk",
        "-o",
        wav.to_str().unwrap(),
        "--truth",
        truth_csv.to_str().unwrap(),
        "--seconds",
        "30",
        "--walk-seed",
        "2",
    ]);
    let demo = workspace_root().join("surveys/demo.ron");
    let out = ok(&[
        "track",
        "--survey",
        demo.to_str().unwrap(),
        wav.to_str().unwrap(),
        "--json",
        "-o",
        track_csv.to_str().unwrap(),
    ]);
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["windows"], 60, "30 s in steps of 0.5 s");
    let located = v["located"].as_u64().unwrap();
    assert_eq!(located as usize, v["track"].as_array().unwrap().len());
    assert!(located >= 50, "{located} of 60 steps located");
    for key in ["t_s", "x_m", "y_m", "z_m", "floor", "uncertainty_m"] {
        assert!(v["track"][0].get(key).is_some(), "{key} missing");
    }
    let e = errors(&v, &truth(&truth_csv));
    let (median, p90) = (e[e.len() / 2], e[e.len() * 9 / 10]);
    // Measured 2026-12-16: median 1.08 m, 90th percentile 2.57 m. One lamp is heard at a time, so a
    // fingerprint places the receiver on a ring round it, and a 2 s window at 0.8 m/s lags by about 0.8 m.
    assert!(median < 1.6 && p90 < 3.0, "median {median:.2} m, 90th percentile {p90:.2} m");
    let rows = std::fs::read_to_string(&track_csv).unwrap();
    let mut lines = rows.lines();
    assert_eq!(lines.next(), Some("t_s,x_m,y_m,z_m,floor,uncertainty_m,beacons"));
    assert_eq!(lines.clone().count(), 60);
    let first_located = lines.find(|l| !l.contains(",,")).expect("a located row");
    assert!(first_located.split(',').nth(6).unwrap().starts_with("0x01"), "{first_located}");
}

#[test]
fn a_survey_is_built_from_recordings_and_a_bad_line_writes_nothing() {
    let dir = scratch_dir("build");
    for (name, id, level) in [("a", "0x0a01", "-30"), ("b", "0x0b02", "-40"), ("c", "0x0c03", "-50")] {
        let wav = dir.join(format!("{name}.wav"));
        ok(&["simulate", "audio", "-o", wav.to_str().unwrap(), "--id", id, "--level-dbfs", level, "--seconds", "1"]);
    }
    let points = dir.join("points.csv");
    std::fs::write(&points, "file,x_m,y_m,z_m,floor\na.wav,1,2,0.8,0\nb.wav,3,2,0.8,0\nc.wav,5,2,0.8,1\n").unwrap();
    let survey = dir.join("s.ron");
    ok(&["survey", "build", "--points", points.to_str().unwrap(), "-o", survey.to_str().unwrap()]);
    let s = lumisurvey_core::survey::load(&survey).unwrap();
    assert_eq!(s.fingerprints.len(), 3);
    assert_eq!(s.floors.len(), 2);
    for (f, (id, level)) in s.fingerprints.iter().zip([("0x0a01", -30.0), ("0x0b02", -40.0), ("0x0c03", -50.0)]) {
        assert_eq!(f.heard.len(), 1);
        assert_eq!(f.heard[0].id.to_string(), id);
        assert!((f.heard[0].mean_dbfs - level).abs() < 1.0, "{f:?}");
        assert!(f.heard[0].frames_ok > 50 && (f.dwell_s - 1.0).abs() < 1e-3);
    }
    // A missing file on line 3: the error names it, and no survey is written.
    std::fs::write(&points, "file,x_m,y_m,z_m\na.wav,1,2,0.8\nmissing.wav,3,2,0.8\n").unwrap();
    let other = dir.join("other.ron");
    let out = run(&["survey", "build", "--points", points.to_str().unwrap(), "-o", other.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(err.contains("line 3") && err.contains("missing.wav"), "{err}");
    assert!(!other.exists());
    // A file that is not a WAV fails the same way.
    std::fs::write(dir.join("junk.wav"), b"not a wav at all").unwrap();
    std::fs::write(&points, "file,x_m,y_m,z_m\njunk.wav,1,2,0.8\n").unwrap();
    let out = run(&["survey", "build", "--points", points.to_str().unwrap(), "-o", other.to_str().unwrap()]);
    assert!(!out.status.success() && text(&out.stderr).contains("line 2"), "{}", text(&out.stderr));
    assert!(!other.exists());
    // NaN and a position a typo put 10^308 m away are refused with their line, and nothing is written.
    for (cell, says) in [("nan", "\"nan\" is not a finite number"), ("1e308", "1e308 is farther than 1000 km")] {
        std::fs::write(&points, format!("file,x_m,y_m,z_m\na.wav,{cell},2,0.8\n")).unwrap();
        let out = run(&["survey", "build", "--points", points.to_str().unwrap(), "-o", other.to_str().unwrap()]);
        let err = text(&out.stderr);
        assert!(!out.status.success() && err.contains("line 2") && err.contains(says), "{err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!other.exists());
    }
}

#[test]
fn the_light_field_tracks_the_walk_far_closer_than_nearest_match() {
    // The same kind of walk, tracked by the particle filter on the demo survey's light-field models and by
    // weighted kNN, from one recording.
    let dir = scratch_dir("track-bayes");
    let (wav, truth_csv, survey) = (dir.join("walk.wav"), dir.join("truth.csv"), dir.join("demo.ron"));
    std::fs::copy(workspace_root().join("surveys/demo.ron"), &survey).unwrap();
    let (wav, truth_csv, survey) = (wav.to_str().unwrap(), truth_csv.to_str().unwrap(), survey.to_str().unwrap());
    ok(&["simulate", "walk", "-o", wav, "--truth", truth_csv, "--seconds", "30", "--walk-seed", "3"]);
    // Without models, bayes says how to make them.
    let missing = run(&["track", "--survey", survey, wav, "--method", "bayes"]);
    assert!(!missing.status.success() && text(&missing.stderr).contains("gp fit"), "{}", text(&missing.stderr));
    ok(&["gp", "fit", "--survey", survey, "--ard"]);
    let truth = truth(std::path::Path::new(truth_csv));
    let track = |method: &str| {
        let out = ok(&["track", "--survey", survey, wav, "--method", method, "--json"]);
        serde_json::from_slice::<Value>(&out.stdout).expect("JSON on stdout")
    };
    let (bayes, wknn) = (track("bayes"), track("wknn"));
    assert!(bayes["located"].as_u64().unwrap() >= 55, "{} of 60 steps located", bayes["located"]);
    let ellipse = &bayes["track"][10]["ellipse"];
    assert!(ellipse["semi_major_m"].as_f64().unwrap() >= ellipse["semi_minor_m"].as_f64().unwrap(), "{ellipse}");
    let median = |v: &Value| {
        let e = errors(v, &truth);
        e[e.len() / 2]
    };
    let (bayes, wknn) = (median(&bayes), median(&wknn));
    // The README's tracking table gives these (the target: at most 0.35 m, a third of wknn's).
    eprintln!("the 30 s walk: GP Bayes median {bayes:.3} m, weighted kNN {wknn:.3} m");
    assert!(bayes <= 0.35 && bayes <= wknn / 3.0, "Bayes median {bayes:.3} m, weighted kNN {wknn:.3} m");
}
