//! Survey files and localization through the command line, as a user runs them: `simulate survey`, `survey
//! import|export|info|validate|merge`, `localize`, on simulated rooms and on two public data sets (when
//! `../shared/data` is there).

use std::path::Path;

use lumisurvey_tests::{binary, run, scratch_dir, shared_data};

fn ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn fails(args: &[&str]) -> String {
    let out = run(args);
    assert_eq!(out.status.code(), Some(1), "{args:?} should fail with status 1");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(stderr.trim().lines().count(), 1, "one line: {stderr}");
    stderr
}

fn p(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

fn summary(json: &str) -> (usize, f64, f64, f64) {
    let v: serde_json::Value = serde_json::from_str(json).expect("JSON");
    let get = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    (v["queries"].as_u64().unwrap_or(0) as usize, get("mean_error_m"), get("median_error_m"), get("p90_error_m"))
}

#[test]
fn the_simulated_office_localizes_through_the_command_line() {
    let dir = scratch_dir("survey-office");
    let (s, q) = (dir.join("office.ron"), dir.join("q.csv"));
    ok(&[
        "simulate",
        "survey",
        "-o",
        p(&s),
        "--room",
        "10x8",
        "--beacons",
        "6",
        "--grid-m",
        "0.5",
        "--ideal",
        "--noise-db",
        "2",
        "--queries",
        p(&q),
        "--query-count",
        "400",
        "--seed",
        "5",
    ]);
    let info = ok(&["survey", "info", p(&s)]);
    assert!(info.contains("320 fingerprints"), "{info}");
    assert!(info.contains("6 beacons"), "{info}");
    let json = ok(&["localize", "--survey", p(&s), "--query", p(&q), "--json"]);
    let keys: Vec<&str> = ["\"queries\"", "\"mean_error_m\"", "\"median_error_m\"", "\"p90_error_m\""].to_vec();
    let at: Vec<usize> = keys.iter().map(|k| json.find(k).unwrap()).collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "field order: {json}");
    let (n, mean, median, p90) = summary(&json);
    assert_eq!(n, 400);
    // Target: weighted kNN's median at most 0.35 m.
    assert!(median <= 0.35 && mean < p90, "{json}");
    let out = dir.join("out.csv");
    ok(&["localize", "--survey", p(&s), "--query", p(&q), "--method", "knn", "-k", "3", "-o", p(&out)]);
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x_m,y_m,z_m,floor,uncertainty_m,error_m"));
    // Every cell filled (the truth is known, so error_m too); the floor is "0".
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|c| c.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 400);
    assert!(rows.iter().all(|r| r.len() == 6 && (0.0..=10.0).contains(&r[0]) && r[5] >= 0.0));
}

#[test]
fn import_export_validate_and_merge() {
    let dir = scratch_dir("survey-files");
    let csv = dir.join("walk.csv");
    std::fs::write(&csv, "x_m,y_m,z_m,floor,0x1234,0x0042\n1,1,0.8,2,-30,-45\n2,1,0.8,2,-33,\n3,2,0.8,2,,-36\n")
        .unwrap();
    let s = dir.join("walk.ron");
    ok(&["survey", "import", p(&csv), "-o", p(&s)]);
    let info = ok(&["survey", "info", p(&s)]);
    assert!(
        info.contains("3 fingerprints") && info.contains("2 beacons") && info.contains("x 1.00 to 3.00 m"),
        "{info}"
    );
    let back = dir.join("back.csv");
    ok(&["survey", "export", p(&s), "-o", p(&back)]);
    assert_eq!(
        std::fs::read_to_string(&back).unwrap(),
        "x_m,y_m,z_m,floor,0x0042,0x1234\n1,1,0.8,2,-45,-30\n2,1,0.8,2,,-33\n3,2,0.8,2,-36,\n"
    );
    let validate = ok(&["survey", "validate", p(&s)]);
    assert!(validate.ends_with("0 error(s), 0 warning(s)\n"), "{validate}");
    let merged = dir.join("merged.ron");
    let other = dir.join("other.ron");
    ok(&["simulate", "survey", "-o", p(&other), "--room", "2x2", "--grid-m", "1", "--ideal"]);
    ok(&["survey", "merge", p(&s), p(&other), "-o", p(&merged)]);
    assert!(ok(&["survey", "info", p(&merged)]).contains("7 fingerprints"));

    // A survey with an error: validate exits 1 and says which fingerprint.
    let text = std::fs::read_to_string(&s).unwrap().replacen("floor: \"2\"", "floor: \"9\"", 2);
    let broken = dir.join("broken.ron");
    std::fs::write(&broken, text).unwrap();
    let out = run(&["survey", "validate", p(&broken)]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stdout).contains("error: fingerprint #0 is on floor \"9\""));
}

#[test]
fn bad_files_are_one_line_and_status_1() {
    let dir = scratch_dir("survey-bad");
    let s = dir.join("s.ron");
    // One lamp, heard at every point (six in a 3 x 3 m room collide, near-equal, and few points hear one).
    ok(&["simulate", "survey", "-o", p(&s), "--room", "3x3", "--grid-m", "1", "--beacons", "1"]);
    let text = std::fs::read_to_string(&s).unwrap();
    assert!(text.contains("z_m: 0.8"), "a fingerprint to corrupt: {text}");
    let corrupt = dir.join("corrupt.ron");
    std::fs::write(&corrupt, text.replacen("z_m: 0.8", "z_m: high", 1)).unwrap();
    let err = fails(&["survey", "info", p(&corrupt)]);
    assert!(err.contains("line ") && err.contains("column ") && err.contains("corrupt.ron"), "{err}");
    let newer = dir.join("newer.ron");
    std::fs::write(&newer, text.replacen("version: 2", "version: 3", 1)).unwrap();
    assert!(fails(&["survey", "info", p(&newer)]).contains("version 3"));
    assert!(fails(&["survey", "info", p(&dir.join("absent.ron"))]).contains("absent.ron"));
    let q = dir.join("q.csv");
    std::fs::write(&q, "x_m,y_m,z_m,0x1234\n1,2,3,loud\n").unwrap();
    let err = fails(&["localize", "--survey", p(&s), "--query", p(&q)]);
    assert!(err.contains("CSV line 2"), "{err}");
    assert!(fails(&["simulate", "survey", "-o", p(&s), "--room", "ten"]).contains("--room"));
    // The failed commands left the survey as it was.
    assert_eq!(std::fs::read_to_string(&s).unwrap(), text);
    assert!(binary().exists());
}

/// A point of a data set: `x`, `y` in metres and one amplitude a beacon (`None`: not heard).
type Row = (f64, f64, Vec<Option<f64>>);

/// Writes rows as DESIGN.md's wide CSV.
fn write_wide(path: &Path, ids: &[String], rows: &[Row]) {
    let mut text = format!("x_m,y_m,z_m,{}\n", ids.join(","));
    for (x, y, values) in rows {
        text.push_str(&format!("{x},{y},0"));
        for v in values {
            text.push(',');
            if let Some(v) = v {
                text.push_str(&format!("{v}"));
            }
        }
        text.push('\n');
    }
    std::fs::write(path, text).expect("the CSV written");
}

fn import_and_localize(
    name: &str,
    ids: &[String],
    train: &[(f64, f64, Vec<Option<f64>>)],
    test: &[(f64, f64, Vec<Option<f64>>)],
    floor_dbfs: &str,
) -> (usize, f64, f64, f64) {
    let dir = scratch_dir(name);
    let (train_csv, test_csv, s) = (dir.join("train.csv"), dir.join("test.csv"), dir.join("map.ron"));
    write_wide(&train_csv, ids, train);
    write_wide(&test_csv, ids, test);
    ok(&["survey", "import", p(&train_csv), "-o", p(&s)]);
    let json = ok(&["localize", "--survey", p(&s), "--query", p(&test_csv), "--floor-dbfs", floor_dbfs, "--json"]);
    eprintln!("{name}: {json}");
    summary(&json)
}

/// The median error of `localize --method bayes` on the survey and queries [`import_and_localize`] made in
/// the scratch folder of `name`, its models fit first (one length scale per axis).
fn bayes_median(name: &str, grid_m: &str) -> f64 {
    let dir = std::env::temp_dir().join(format!("lumisurvey-tests-{}-{name}", std::process::id()));
    let (test_csv, s) = (dir.join("test.csv"), dir.join("map.ron"));
    ok(&["gp", "fit", "--survey", p(&s), "--ard"]);
    let json = ok(&[
        "localize",
        "--survey",
        p(&s),
        "--query",
        p(&test_csv),
        "--method",
        "bayes",
        "--grid-m",
        grid_m,
        "--json",
    ]);
    eprintln!("{name}, Bayes: {json}");
    summary(&json).2
}

#[test]
fn vlp36_real_fingerprints_localize_held_out_points() {
    let Some(dir) = shared_data("vlp36_rss_fingerprints") else { return };
    let text = std::fs::read_to_string(dir.join("vlp36_knn_refs_200.csv")).unwrap();
    // led_i is a normalised swing in 0..1 (0: not detected), as dB: 20 log10; LED i is beacon 0x0100 + i.
    let rows: Vec<Row> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().unwrap()).collect();
            let db = v[2..].iter().map(|&x| (x > 0.0).then(|| 20.0 * x.log10())).collect();
            (v[0] / 1000.0, v[1] / 1000.0, db)
        })
        .collect();
    assert_eq!(rows.len(), 200);
    let ids: Vec<String> = (0..36).map(|i| format!("0x{:04x}", 0x0100 + i)).collect();
    // Every fifth point held out.
    let (test, train): (Vec<_>, Vec<_>) = rows.into_iter().enumerate().partition(|(i, _)| i % 5 == 0);
    let strip = |v: Vec<(usize, Row)>| v.into_iter().map(|(_, r)| r).collect::<Vec<_>>();
    let (n, _, median, p90) = import_and_localize("vlp36", &ids, &strip(train), &strip(test), "-100");
    assert_eq!(n, 40);
    // 160 reference points over 2.8 x 2.75 m (one per 0.05 m2, about 0.22 m apart): stated tolerance.
    assert!(median < 0.25 && p90 < 0.5, "median {median:.3} m, p90 {p90:.3} m");
    // Target: the light-field models' posterior at most 0.8 times weighted kNN's median.
    let bayes = bayes_median("vlp36", "0.02");
    assert!(bayes <= 0.8 * median, "Bayes median {bayes:.3} m, weighted kNN {median:.3} m");
}

#[test]
fn ble_real_fingerprints_localize_the_robots_test_run() {
    let Some(dir) = shared_data("ble_rss_kolakowski") else { return };
    let read = |file: &str| -> Vec<Row> {
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        text.lines()
            .skip(1)
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                let num = |s: &str| s.parse::<f64>().ok().filter(|v| v.is_finite());
                let rssi = c[5..11].iter().map(|s| num(s)).collect();
                (num(c[2]).unwrap(), num(c[4]).unwrap(), rssi)
            })
            .collect()
    };
    let (train, test) = (read("calibration_df.csv"), read("test_robot_df.csv"));
    assert_eq!((train.len(), test.len()), (4104, 719));
    let ids: Vec<String> = (1..=6).map(|i| format!("0x0b{i:02x}")).collect();
    // BLE powers are dBm, down to about -100: the floor goes below them.
    let (n, _, median, p90) = import_and_localize("ble", &ids, &train, &test, "-110");
    assert_eq!(n, 719);
    // Room-level BLE in a furnished flat: the paper behind the data reports about 1 to 1.5 m for kNN.
    assert!(median < 1.6 && p90 < 3.5, "median {median:.3} m, p90 {p90:.3} m");
}
