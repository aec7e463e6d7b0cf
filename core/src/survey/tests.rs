use super::*;
use crate::frame::BeaconId;

fn id(s: &str) -> BeaconId {
    s.parse().unwrap()
}

/// A small survey: one floor, two beacons, three fingerprints.
fn small() -> Survey {
    let mut s = Survey::new("office");
    s.created = "2026-12-14T09:00:00Z".into();
    s.modified = s.created.clone();
    s.floors.push(Floor {
        id: "1".into(),
        name: "first floor".into(),
        height_m: 3.5,
        plan: Some("plans/first.png".into()),
        plan_from_floor: PlanTransform { origin_px: (10.0, 790.0), scale_px_per_m: 50.0, rotation_deg: 0.0 },
        plan_size_px: Some((1000, 800)),
    });
    s.beacons = vec![SurveyBeacon::new(id("0x1234")), SurveyBeacon::new(id("0x0042"))];
    s.receivers.push(Receiver {
        name: "pd-a".into(),
        photodiode: "BPW34".into(),
        gain_v_per_a: Some(1e6),
        sample_rate_hz: Some(48_000.0),
    });
    for (x, y, a, b) in [(1.0, 1.0, -30.0, -45.0), (2.0, 1.0, -33.5, -41.25), (3.0, 2.0, -38.0, -36.0)] {
        s.fingerprints.push(Fingerprint {
            x_m: x,
            y_m: y,
            z_m: 0.8,
            floor: "1".into(),
            heading_deg: Some(90.0),
            time: "2026-12-14T09:05:00Z".into(),
            receiver: "pd-a".into(),
            dwell_s: 3.0,
            heard: vec![
                Heard { id: id("0x1234"), mean_dbfs: a, std_db: 0.7, frames_ok: 200, frames_bad: 1 },
                Heard { id: id("0x0042"), mean_dbfs: b, std_db: 1.1, frames_ok: 190, frames_bad: 4 },
            ],
        });
    }
    s
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("lumisurvey-survey-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn save_and_load_round_trip_keeps_every_field_and_a_backup() {
    let dir = scratch("round-trip");
    let path = dir.join("office.ron");
    let survey = small();
    save(&path, &survey).unwrap();
    assert_eq!(load(&path).unwrap(), survey);
    assert!(!dir.join("office.ron.bak").exists(), "nothing to back up the first time");
    let mut changed = survey.clone();
    changed.notes = "second visit".into();
    save(&path, &changed).unwrap();
    assert_eq!(load(&path).unwrap(), changed);
    assert_eq!(load(&dir.join("office.ron.bak")).unwrap(), survey);
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 2, "{leftovers:?}");
    // Stable and diffable: saving the same survey twice writes the same bytes, one fingerprint a line.
    let text = to_ron(&changed).unwrap();
    assert_eq!(text, to_ron(&load(&path).unwrap()).unwrap());
    assert_eq!(text.lines().filter(|l| l.trim_start().starts_with("(x_m:")).count(), 3, "{text}");
    let order: Vec<usize> =
        ["version:", "name:", "created:", "modified:", "notes:", "floors:", "beacons:", "receivers:", "fingerprints:"]
            .iter()
            .map(|k| text.find(k).unwrap())
            .collect();
    assert!(order.windows(2).all(|w| w[0] < w[1]), "{text}");
}

/// A writer that accepts `budget` bytes and then fails, as a full disk does.
struct FailingWriter {
    inner: std::fs::File,
    budget: usize,
}

impl std::io::Write for FailingWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.budget == 0 {
            return Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "no space left on device"));
        }
        let n = buf.len().min(self.budget);
        self.budget -= n;
        self.inner.write(&buf[..n])
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl file::SyncWrite for FailingWriter {
    fn sync(&mut self) -> std::io::Result<()> {
        self.inner.sync_all()
    }
}

#[test]
fn a_save_that_fails_half_way_leaves_the_old_survey_intact() {
    let dir = scratch("failing");
    let path = dir.join("office.ron");
    let old = small();
    save(&path, &old).unwrap();
    let before = std::fs::read(&path).unwrap();
    let mut new = old.clone();
    new.fingerprints.truncate(1);
    new.notes = "this save dies half-way".into();
    let half = to_ron(&new).unwrap().len() / 2;
    let err = save_with(&path, &new, |tmp| Ok(FailingWriter { inner: std::fs::File::create(tmp)?, budget: half }))
        .unwrap_err();
    let message = err.to_string();
    assert!(message.contains("no space left") && message.contains("untouched"), "{message}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(load(&path).unwrap(), old);
    let files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(files, vec![std::ffi::OsString::from("office.ron")], "no temporary file left");
    // A folder that does not exist: the error says why and names the file.
    let err = save(&dir.join("missing/office.ron"), &old).unwrap_err().to_string();
    assert!(err.contains("missing/office.ron"), "{err}");
}

#[test]
fn malformed_files_name_line_and_column_and_newer_versions_are_refused() {
    let text = to_ron(&small()).unwrap();
    let broken = text.replacen("x_m: 2.0", "x_m: two", 1);
    let line = broken.lines().position(|l| l.contains("x_m: two")).unwrap() + 1;
    match load_str(&broken, "broken.ron") {
        Err(SurveyError::Parse { line: l, column, .. }) => {
            assert_eq!(l, line);
            assert!(column > 1);
        }
        other => panic!("{other:?}"),
    }
    let newer = text.replacen(&format!("version: {SURVEY_VERSION}"), "version: 9", 1);
    let err = load_str(&newer, "future.ron").unwrap_err().to_string();
    assert!(err.contains("version 9") && err.contains("update lumisurvey"), "{err}");
    assert!(matches!(load_str("", "empty.ron"), Err(SurveyError::Parse { .. })));
    assert!(load(std::path::Path::new("/nonexistent/s.ron")).unwrap_err().to_string().contains("/nonexistent/s.ron"));
}

#[test]
fn a_version_1_file_is_migrated() {
    let v1 = r#"(version: 1, name: "old", created: "2026-01-01T00:00:00Z", modified: "2026-01-01T00:00:00Z",
        floors: [(id: "0", name: "ground", height_m: 0.0)],
        beacons: [(id: "0x1234", mode: manchester)],
        fingerprints: [(x_m: 1.0, y_m: 2.0, z_m: 0.0, floor: "0", heard: [(id: "0x1234", amplitude_dbfs: -31.5)])])"#;
    let s = load_str(v1, "v1.ron").unwrap();
    assert_eq!(s.version, SURVEY_VERSION);
    assert_eq!(s.fingerprints[0].heard[0].mean_dbfs, -31.5);
    assert!(to_ron(&s).unwrap().contains("mean_dbfs: -31.5"));
}

#[test]
fn validation_finds_each_kind_of_problem() {
    assert!(validate(&small()).is_empty(), "{:?}", validate(&small()));
    let mut s = small();
    s.fingerprints[0].x_m = f64::NAN;
    s.beacons.push(SurveyBeacon::new(id("0x1234")));
    s.beacons.push(SurveyBeacon::new(id("0x0777")));
    s.fingerprints[1].x_m = 100.0; // 5000 px: off the 1000 px plan
    s.fingerprints[2].floor = "9".into();
    let issues = validate(&s);
    let has = |severity, text: &str| issues.iter().any(|i| i.severity == severity && i.message.contains(text));
    assert!(has(Severity::Error, "fingerprint #0 has a position that is not a finite number"), "{issues:?}");
    assert!(has(Severity::Error, "beacon 0x1234 is listed twice"), "{issues:?}");
    assert!(has(Severity::Error, "floor \"9\""), "{issues:?}");
    assert!(has(Severity::Warning, "beacon 0x0777 is never heard"), "{issues:?}");
    assert!(has(Severity::Warning, "fingerprint #1 at (100.00, 1.00) m lies outside the plan"), "{issues:?}");
    assert!(issues.windows(2).all(|w| w[0].severity <= w[1].severity), "errors first");
}

#[test]
fn plan_transform_round_trips() {
    let t = PlanTransform { origin_px: (120.0, 640.0), scale_px_per_m: 37.5, rotation_deg: 12.0 };
    for (x, y) in [(0.0, 0.0), (3.2, -1.5), (10.0, 8.0)] {
        let (px, py) = t.plan_from_floor(x, y);
        let (bx, by) = t.floor_from_plan(px, py);
        assert!((bx - x).abs() < 1e-9 && (by - y).abs() < 1e-9);
    }
    // y up on the floor is up (smaller y) in the image.
    let flat = PlanTransform { rotation_deg: 0.0, ..t };
    assert!(flat.plan_from_floor(0.0, 1.0).1 < flat.plan_from_floor(0.0, 0.0).1);
}

#[test]
fn csv_round_trips_and_names_bad_lines() {
    let s = small();
    let text = csv::from_survey(&s);
    assert!(text.starts_with("x_m,y_m,z_m,floor,0x0042,0x1234\n"), "{text}");
    let table = csv::parse(&text).unwrap();
    let back = csv::to_survey(&table, "back").unwrap();
    assert_eq!(back.fingerprints.len(), 3);
    for (a, b) in s.fingerprints.iter().zip(&back.fingerprints) {
        assert_eq!((a.x_m, a.y_m, a.z_m, &a.floor), (b.x_m, b.y_m, b.z_m, &b.floor));
        for h in &a.heard {
            assert_eq!(b.amplitude_dbfs(h.id), Some(h.mean_dbfs));
        }
    }
    let query = csv::parse("x_m,y_m,z_m,0x1234\n,,,-30\n1,2,0,\n").unwrap();
    assert_eq!(query.rows[0].position_m, None);
    assert_eq!(query.rows[1].amplitudes_dbfs, vec![None]);
    for (bad, line, what) in [
        ("x,y,z\n", 1, "must start x_m,y_m,z_m"),
        ("x_m,y_m,z_m,0x12\n", 1, "not a beacon ID"),
        ("x_m,y_m,z_m,0x1234\n1,2,3,loud\n", 2, "not a finite number"),
        ("x_m,y_m,z_m,0x1234\n1,2,3\n", 2, "3 cells"),
        ("x_m,y_m,z_m,0x1234\n1,,3,-20\n", 2, "all given or all empty"),
        ("x_m,y_m,z_m,0x1234,0x1234\n", 1, "two columns"),
    ] {
        match csv::parse(bad) {
            Err(SurveyError::Csv { line: l, message }) => {
                assert_eq!(l, line, "{bad:?}");
                assert!(message.contains(what), "{bad:?}: {message}");
            }
            other => panic!("{bad:?}: {other:?}"),
        }
    }
}

/// Spreadsheets write a byte-order mark, quote cells and end lines in three ways; all read the same.
#[test]
fn csv_reads_what_spreadsheets_write_and_refuses_a_header_without_rows() {
    let plain = csv::parse("x_m,y_m,z_m,floor,0x1234\n1,2,0,a,-30\n3,4,0,b,\n").unwrap();
    for text in [
        "\u{feff}x_m,y_m,z_m,floor,0x1234\r\n1,2,0,a,-30\r\n3,4,0,b,\r\n",
        "x_m,y_m,z_m,floor,0x1234\r1,2,0,a,-30\r3,4,0,b,\r",
        "\"x_m\",\"y_m\",\"z_m\",\"floor\",\"0x1234\"\n\n1,2,0,\"a\",\"-30\"\n3, 4 ,0,b,\n",
    ] {
        assert_eq!(csv::parse(text).unwrap(), plain, "{text:?}");
    }
    let header_only = csv::parse("x_m,y_m,z_m,0x1234\n").unwrap();
    let e = csv::to_survey(&header_only, "empty").unwrap_err();
    assert!(e.to_string().contains("header but no rows"), "{e}");
    for ending in ["\n", "\r\n", "\r"] {
        let text = ["x_m,y_m,z_m,0x1234", "1,2,0,-30", "", "3,4,0,loud", ""].join(ending);
        let e = csv::parse(&text).unwrap_err();
        assert!(matches!(e, SurveyError::Csv { line: 4, .. }), "{ending:?}: {e}");
    }
    let e = csv::parse("x_m,y_m,z_m\n1,2,\u{1b}[2J\n").unwrap_err().to_string();
    assert!(e.contains("line 2") && !e.contains('\u{1b}'), "{e}");
}

#[test]
fn merging_two_days_keeps_everything_once() {
    let a = small();
    let mut b = small();
    b.fingerprints.remove(0);
    b.fingerprints[0].time = "2026-12-15T10:00:00Z".into(); // measured again the next day
    b.beacons.push(SurveyBeacon::new(id("0x0999")));
    let (m, notes) = merge(&a, &b);
    assert_eq!(m.fingerprints.len(), 4);
    assert_eq!(m.beacons.len(), 3);
    assert_eq!(m.floors.len(), 1);
    assert!(notes.iter().any(|n| n.contains("1 fingerprint(s)")), "{notes:?}");
}

#[test]
fn the_line_by_line_loader_and_the_plain_parser_agree_even_on_errors() {
    let mut s = small();
    for i in 0..50 {
        let mut f = s.fingerprints[i % 3].clone();
        f.x_m += i as f64;
        f.heading_deg = None;
        s.fingerprints.push(f);
    }
    let text = to_ron(&s).unwrap();
    // Re-indenting defeats the fast path; both read the same survey.
    let plain = text.replace("\n        (", "\n       (");
    assert_eq!(load_str(&text, "a").unwrap(), s);
    assert_eq!(load_str(&plain, "b").unwrap(), s);
    // A bad value in a fingerprint, and one after the list: the same line and column either way.
    for (from, to) in [("y_m: 1.0", "y_m: one"), ("mode: manchester,", "mode: morse,")] {
        let line_of = |t: &str| t.lines().position(|l| l.contains(to)).unwrap() + 1;
        let (fast, slow) = (text.replacen(from, to, 1), plain.replacen(from, to, 1));
        let position = |t: &str| match load_str(t, "x") {
            Err(SurveyError::Parse { line, column, .. }) => (line, column),
            other => panic!("{other:?}"),
        };
        let (lf, cf) = position(&fast);
        let (ls, cs) = position(&slow);
        assert_eq!(lf, line_of(&fast), "{from}");
        assert_eq!(ls, line_of(&slow), "{from}");
        assert_eq!(lf, ls, "{from}");
        assert!(cf.abs_diff(cs) <= 1, "{from}: column {cf} vs {cs}");
    }
}

#[test]
fn the_fast_line_reader_reads_what_ron_reads_and_declines_the_rest() {
    let mut s = small();
    s.fingerprints[1].heading_deg = None;
    s.fingerprints[2].heard.clear();
    s.fingerprints[2].x_m = -1.5e-7;
    s.fingerprints[0].floor = "ground \"east\"".into(); // escaped: the RON parser's
    let text = to_ron(&s).unwrap();
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("        (x_m:")).collect();
    assert_eq!(lines.len(), 3);
    for (line, expected) in lines.iter().zip(&s.fingerprints) {
        let item = &line[8..line.len() - 1];
        let plain: Fingerprint = ron::from_str(item).unwrap();
        assert_eq!(&plain, expected);
        match file::fast_fingerprint_for_tests(item) {
            Some(fast) => assert_eq!(&fast, expected),
            None => assert!(item.contains("\\\""), "declined only the escaped one: {item}"),
        }
    }
    assert_eq!(load_str(&text, "s").unwrap(), s);
    assert!(file::fast_fingerprint_for_tests("(y_m: 1.0, x_m: 2.0)").is_none());
}

/// Surveys are written in many languages: a label or note whose characters straddle any byte offset loads.
#[test]
fn multi_byte_text_at_any_offset_loads() {
    for pad in 4080..4100 {
        let mut s = small();
        s.name = "é".repeat(pad / 2 % 7 + 1);
        s.notes = format!("{}{}", "a".repeat(pad % 3), "Ünïcødé 日本語 🚀".repeat(pad / 10));
        s.beacons[0].label = "Lampe über der Tür".into();
        let text = to_ron(&s).unwrap();
        assert_eq!(load_str(&text, "x.ron").unwrap(), s, "pad {pad}");
    }
}

/// A misspelled field would load as an empty list and the next save would make the loss permanent.
#[test]
fn unknown_fields_are_refused_with_their_line_and_name() {
    let text = to_ron(&small()).unwrap();
    for (from, to) in [("fingerprints:", "fingerprintz:"), ("mean_dbfs:", "mean_dbfz:"), ("scale_px_per_m", "scale_px")]
    {
        let broken = text.replacen(from, to, 1);
        let line = broken.lines().position(|l| l.contains(to)).unwrap() + 1;
        let e = load_str(&broken, "x.ron").unwrap_err();
        let SurveyError::Parse { line: at, message, .. } = &e else { panic!("{e}") };
        assert_eq!(*at, line, "{e}");
        assert!(message.contains(to.trim_end_matches(':')), "{e}");
    }
}

#[test]
fn a_byte_order_mark_is_skipped_and_odd_versions_name_the_field() {
    let text = to_ron(&small()).unwrap();
    assert_eq!(load_str(&format!("\u{feff}{text}"), "x.ron").unwrap(), small());
    for bad in ["-1", "0", "99999999999"] {
        let e = load_str(&text.replacen("version: 2", &format!("version: {bad}"), 1), "x.ron").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("field `version` is {bad}: a survey's version is a whole number from 1 to 2: x.ron")
        );
    }
    // Deep nesting where a value is expected, and the parser's own word for it.
    for deep in [
        format!("(version: 2, name: {}{})", "[".repeat(10_000), "]".repeat(10_000)),
        format!("(version: 2, extra: {}{})", "(".repeat(10_000), ")".repeat(10_000)),
    ] {
        let e = load_str(&deep, "x.ron").unwrap_err().to_string();
        assert!(e.starts_with("malformed survey at line 1") && !e.contains("serde_stacker"), "{e}");
    }
    let at = ron::error::Position { line: 3, col: 7 };
    let code = ron::Error::ExceededRecursionLimit;
    let e =
        file::parse_error_for_tests(&ron::error::SpannedError { code, span: ron::error::Span { start: at, end: at } });
    assert_eq!(e.to_string(), "malformed survey at line 3, column 7: nested too deeply: x.ron");
}

#[test]
fn what_a_killed_save_leaves_is_removed_at_the_next_open_and_the_backup_is_whole() {
    let dir = scratch("leftovers");
    let path = dir.join("office.ron");
    save(&path, &small()).unwrap();
    let mut second = small();
    second.name = "second".into();
    save(&path, &second).unwrap();
    assert_eq!(load(&dir.join("office.ron.bak")).unwrap(), small());
    std::fs::write(dir.join("office.ron.tmp"), "(version: 2, name: \"half").unwrap();
    std::fs::write(dir.join("office.ron.bak.tmp"), "(vers").unwrap();
    // Just written: perhaps another program's save in progress, so kept.
    assert_eq!(load(&path).unwrap(), second);
    assert!(dir.join("office.ron.tmp").exists());
    let two_minutes_ago = std::time::SystemTime::now() - std::time::Duration::from_secs(120);
    for name in ["office.ron.tmp", "office.ron.bak.tmp"] {
        let file = std::fs::File::options().write(true).open(dir.join(name)).unwrap();
        file.set_modified(two_minutes_ago).unwrap();
    }
    assert_eq!(load(&path).unwrap(), second);
    assert!(!dir.join("office.ron.tmp").exists() && !dir.join("office.ron.bak.tmp").exists());
}

/// The streamed load of a file and the load of its text in memory give the same survey, or the same error at
/// the same line and column, however the file is laid out, in whatever batch its lines fall.
#[test]
fn the_streamed_file_loader_reads_what_the_text_loader_reads() {
    let mut s = small();
    for i in 0..40 {
        let mut f = s.fingerprints[i % 3].clone();
        f.x_m += i as f64;
        f.heard.truncate(i % 3);
        s.fingerprints.push(f);
    }
    let text = to_ron(&s).unwrap();
    let second = text.lines().position(|l| l.starts_with("        (")).unwrap() + 2;
    let with_blank: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == second { format!("\n{l}\n") } else { format!("{l}\n") })
        .collect();
    let variants = [
        ("written", text.clone()),
        ("crlf", text.replace('\n', "\r\n")),
        ("bom", format!("\u{feff}{text}")),
        ("blank line in the list", with_blank),
        ("hand-indented", text.replace("\n        (", "\n       (")),
        ("bad value in the list", text.replacen("y_m: 2.0", "y_m: two", 1)),
        ("bad value before the list", text.replacen("mode: manchester,", "mode: morse,", 1)),
        (
            "bad values in and before the list",
            text.replacen("mode: manchester,", "mode: morse,", 1).replacen("y_m: 2.0", "y_m: two", 1),
        ),
        ("unknown field after the list", format!("{}    extra: 1,\n)\n", text.trim_end().trim_end_matches(')'))),
        ("unclosed list", text.replacen("\n    ],", "\n", 1)),
        ("cut after the list's close", text[..text.find("\n    ],").unwrap() + 7].to_owned()),
        (
            "empty list over two lines",
            text[..text.find("    fingerprints: [\n").unwrap()].to_owned() + "    fingerprints: [\n    ],\n)\n",
        ),
        (
            "newer version after the list",
            text.replacen("    version: 2,\n", "", 1).replacen("\n    ],\n", "\n    ],\n    version: 9,\n", 1),
        ),
        ("newer", text.replacen("version: 2", "version: 3", 1)),
    ];
    let dir = scratch("streamed");
    for (what, variant) in variants {
        let path = dir.join("v.ron");
        std::fs::write(&path, &variant).unwrap();
        let name = path.display().to_string();
        match (load(&path), load_str(&variant, &name)) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a, b, "{what}");
                assert_eq!(a.fingerprints.len(), if what.starts_with("empty") { 0 } else { 43 }, "{what}");
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{what}"),
            (a, b) => panic!("{what}: streamed {a:?}, in memory {b:?}"),
        }
    }
    let bad = text.replacen("y_m: 2.0", "y_m: two", 1);
    let line = bad.lines().position(|l| l.contains("y_m: two")).unwrap() + 1;
    assert!(load_str(&bad, "x").unwrap_err().to_string().starts_with(&format!("malformed survey at line {line},")));
    let after = format!("{}    extra: 1,\n)\n", text.trim_end().trim_end_matches(')'));
    let line = after.lines().position(|l| l.contains("extra")).unwrap() + 1;
    let e = load_str(&after, "x").unwrap_err().to_string();
    assert!(e.starts_with(&format!("malformed survey at line {line},")) && e.contains("extra"), "{e}");
}

/// More fingerprints than one batch of the streamed loader: every one arrives, in order.
#[test]
fn a_survey_of_several_batches_loads_whole_and_in_order() {
    let mut s = small();
    let f = s.fingerprints[0].clone();
    s.fingerprints = (0..(1 << 16) + 1234).map(|i| Fingerprint { x_m: f64::from(i), ..f.clone() }).collect();
    let dir = scratch("batches");
    let path = dir.join("big.ron");
    save(&path, &s).unwrap();
    assert_eq!(load(&path).unwrap(), s);
}
