//! Hostile input through the built binary, one test a class: whatever a user or a file throws at it, the
//! command never panics (exit 101), never runs out of memory, and never succeeds while losing data. Every
//! failure is one line on stderr and exit 1 (2 for a malformed command line).

use std::io::Read;
use std::process::{Command, Stdio};

use lumisurvey_tests::{binary, run, scratch_dir};

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs `args` and expects a refusal: exit `code`, one line on stderr that contains `what`, nothing on stdout.
fn refused(args: &[&str], code: i32, what: &str) {
    let out = run(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(err.contains(what), "{args:?}: wanted {what:?} in {err:?}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    if code == 1 {
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err:?}");
    }
}

/// A simulated survey of a 10 x 8 m room at a 1 m grid, written to `dir/office.ron`.
fn office(dir: &std::path::Path) -> String {
    let path = dir.join("office.ron").to_str().expect("a UTF-8 temporary folder").to_owned();
    let out = run(&["simulate", "survey", "-o", &path, "--grid-m", "1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    path
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_disk_is_one_line() {
    let dir = scratch_dir("pipes");
    let survey = office(&dir);
    // `survey info big.ron | head -c 16`: the reader leaves after 16 bytes.
    let mut child = Command::new(binary())
        .args(["survey", "info", &survey])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(text(&out.stderr), "");
    if std::path::Path::new("/dev/full").exists() {
        for args in [vec!["survey", "info", &survey], vec!["survey", "validate", &survey]] {
            let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
            let out = Command::new(binary()).args(&args).stdout(full).output().unwrap();
            let err = text(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{err}");
            assert_eq!(
                err.trim_end(),
                "error: cannot write to standard output (No space left on device (os error 28))"
            );
        }
    }
}

/// Numbers that used to overflow a capacity, index past an array or ask for petabytes.
#[test]
fn absurd_numbers_are_refused_with_their_range_before_anything_is_allocated() {
    let dir = scratch_dir("numbers");
    let wav = dir.join("a.wav");
    let wav = wav.to_str().unwrap();
    let ok = run(&["simulate", "audio", "-o", wav, "--seconds", "0.2"]);
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let o = ["-o", wav];
    for (args, what) in [
        (vec!["decode-audio", wav, "--decoder", "paper", "--chip-rate", "1e-300"], "1e-300 is outside 100 to 100000"),
        (vec!["decode-audio", wav, "--chip-rate", "1e-9"], "outside 100 to 100000"),
        (vec!["decode-audio", wav, "--chip-rate", "nan"], "not a finite number"),
        (vec!["simulate", "audio", o[0], o[1], "--drift-ppm", "1e300"], "1e300 is outside 0 to 200000"),
        (vec!["simulate", "audio", o[0], o[1], "--drift-ppm", "nan"], "not a finite number"),
        (vec!["simulate", "audio", o[0], o[1], "--flicker-db", "inf"], "not a finite number"),
        (vec!["simulate", "audio", o[0], o[1], "--level-dbfs", "1e308"], "outside -120 to 6"),
        (vec!["simulate", "audio", o[0], o[1], "--flicker-hz=-5"], "outside 1 to 1000"),
        (vec!["simulate", "audio", o[0], o[1], "--seconds", "0.00001"], "outside 0.01 to 3600"),
        (vec!["simulate", "audio", o[0], o[1], "--sample-rate", "4294967295"], "1000..=384000"),
        (vec!["simulate", "survey", o[0], o[1], "--noise-db", "1e308"], "outside 0 to 30"),
        (vec!["simulate", "survey", o[0], o[1], "--detection-dbfs", "nan"], "not a finite number"),
        (vec!["simulate", "survey", o[0], o[1], "--query-count", "100000000000"], "1..=1000000"),
        (vec!["localize", "--survey", wav, "--query", wav, "-k", "0"], "1..=1000"),
        (vec!["simulate", "survey", o[0], o[1], "--noise-db", "3"], "--ideal"),
        (vec!["track", "--survey", wav, wav, "--step-s", "0"], "outside 0.01 to 3600"),
        (vec!["track", "--survey", wav, wav, "--window-s", "nan"], "not a finite number"),
        (vec!["simulate", "audio", o[0], o[1], "--fade-db", "1e300"], "outside 0 to 120"),
        (vec!["simulate", "light-field", o[0], o[1], "--points", "0"], "1..=1000000"),
        (vec!["gp", "fit", "--survey", wav, "--restarts", "1000"], "0..=100"),
        (vec!["ber", wav, "--id", "0x1234", "--bin-db", "0"], "outside 0.1 to 20"),
        (vec!["ber", wav, "--id", "0x1234", "--chip-rate", "nan"], "not a finite number"),
    ] {
        refused(&args, 2, what);
    }
    for (args, what) in [
        (vec!["simulate", "survey", o[0], o[1], "--grid-m", "0.01", "--room", "100x100"], "at most 2000000"),
        (
            vec!["simulate", "survey", o[0], o[1], "--beacons", "10000", "--room", "100x100", "--ideal"],
            "pairs to simulate",
        ),
        (vec!["simulate", "survey", o[0], o[1], "--beacons", "100", "--room", "100x100"], "lamp-samples to render"),
        (vec!["simulate", "survey", o[0], o[1], "--grid-m", "20"], "wider than the room"),
        (vec!["simulate", "audio", o[0], o[1], "--clock-ppm", "150000", "--drift-ppm", "100000"], "200000 ppm"),
        (vec!["simulate", "audio", o[0], o[1], "--seconds", "3600", "--sample-rate", "384000", "--float"], "5.5 GB"),
    ] {
        refused(&args, 1, what);
    }
    // A header that claims 4294967295 Hz, read with a tiny chip rate.
    let mut huge = lumisurvey_core::audio::wav::wav_header(1, 1, 16, 4_294_967_295, 4);
    huge.extend([0u8; 4]);
    let path = dir.join("huge.wav");
    std::fs::write(&path, huge).unwrap();
    for mode in ["manchester", "tone"] {
        let args = ["decode-audio", path.to_str().unwrap(), "--chip-rate", "100", "--mode", mode];
        refused(&args, 1, "sample rate 4294967295 Hz is outside 1000 to 768000 Hz");
    }
}

/// Exit 0 while dropping data, or writing what its own reader refuses, is the worst failure of all.
#[test]
fn no_command_succeeds_while_losing_or_inventing_data() {
    let dir = scratch_dir("loss");
    let survey = office(&dir);
    let good = std::fs::read_to_string(&survey).unwrap();
    // One flipped byte in a field name: refused with the line and the field, not loaded as an empty list.
    let typo = dir.join("typo.ron");
    std::fs::write(&typo, good.replacen("fingerprints:", "fingerprintz:", 1)).unwrap();
    let line = good.lines().position(|l| l.contains("fingerprints:")).unwrap() + 1;
    for cmd in [vec!["survey", "info"], vec!["survey", "validate"], vec!["survey", "export"]] {
        let mut args = cmd.clone();
        args.push(typo.to_str().unwrap());
        if cmd[1] == "export" {
            args.extend(["-o", "/dev/null"]);
        }
        refused(&args, 1, &format!("line {line}"));
        refused(&args, 1, "fingerprintz");
    }
    // NaN positions: localize refuses the survey instead of answering NaN.
    let nan = dir.join("nan.ron");
    let at = good.find("(x_m: ").unwrap() + "(x_m: ".len();
    let end = at + good[at..].find(',').unwrap();
    std::fs::write(&nan, format!("{}NaN{}", &good[..at], &good[end..])).unwrap();
    let queries = dir.join("q.csv");
    std::fs::write(&queries, "x_m,y_m,z_m,0x0101\n1,1,0.8,-40\n").unwrap();
    let args = ["localize", "--survey", nan.to_str().unwrap(), "--query", queries.to_str().unwrap(), "--json"];
    refused(&args, 1, "fingerprint #0 has a position that is not a finite number");
    // A CSV with a header and no rows imports nothing, and says so.
    let empty = dir.join("empty.csv");
    std::fs::write(&empty, "x_m,y_m,z_m,0x1234\n").unwrap();
    let out = dir.join("out.ron");
    refused(&["survey", "import", empty.to_str().unwrap(), "-o", out.to_str().unwrap()], 1, "no rows");
    assert!(!out.exists());
    // What `simulate audio` writes, `decode-audio` reads: the shortest capture allowed is not empty.
    let wav = dir.join("short.wav");
    let ok = run(&["simulate", "audio", "-o", wav.to_str().unwrap(), "--seconds", "0.01", "--float"]);
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let back = run(&["decode-audio", wav.to_str().unwrap(), "--json"]);
    assert!(back.status.success(), "{}", text(&back.stderr));
    // Every fingerprint of a simulated survey lies in its room.
    let small = dir.join("small.ron");
    let ok = run(&["simulate", "survey", "-o", small.to_str().unwrap(), "--room", "3x2", "--grid-m", "1.5"]);
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let s = lumisurvey_core::survey::load(&small).unwrap();
    assert!(s.fingerprints.iter().all(|f| (0.0..=3.0).contains(&f.x_m) && (0.0..=2.0).contains(&f.y_m)));
}

#[test]
fn messages_are_one_readable_line() {
    let dir = scratch_dir("messages");
    // A WAV whose chunk ID holds a newline and an escape, and a 64-bit WAV.
    let mut odd = lumisurvey_core::audio::wav::wav_header(1, 1, 16, 48_000, 4);
    odd.splice(12..12, *b"\n\x1b[2J\xff\xff\xff\x7f");
    let rf64 = {
        let mut w = lumisurvey_core::audio::wav::wav_header(1, 1, 16, 48_000, 4);
        w.extend([0u8; 4]);
        w[0..4].copy_from_slice(b"RF64");
        w
    };
    for (name, bytes, what) in
        [("odd.wav", odd, r#"the "\n\u{1b}[2" chunk declares"#), ("rf64.wav", rf64, "unsupported")]
    {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        refused(&["decode-audio", path.to_str().unwrap()], 1, what);
    }
    // `-o` naming a folder says so, and writes nothing.
    let survey = office(&dir);
    let folder = dir.to_str().unwrap();
    refused(&["survey", "export", &survey, "-o", folder], 1, "it is a folder");
    refused(&["simulate", "survey", "-o", folder], 1, "it is a folder");
    refused(&["simulate", "audio", "-o", folder], 1, "it is a folder");
    // A byte-order mark from a spreadsheet's "CSV UTF-8" is read.
    let bom = dir.join("bom.csv");
    std::fs::write(&bom, "\u{feff}x_m,y_m,z_m,0x1234\r\n1,2,0,-30\r\n").unwrap();
    let out = run(&["survey", "import", bom.to_str().unwrap(), "-o", dir.join("bom.ron").to_str().unwrap()]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // `version: -1` names the field and its range.
    let text_ron = std::fs::read_to_string(&survey).unwrap();
    let negative = dir.join("negative.ron");
    std::fs::write(&negative, text_ron.replacen("version: 2", "version: -1", 1)).unwrap();
    refused(&["survey", "info", negative.to_str().unwrap()], 1, "field `version` is -1");
    // A label that would clear the screen is printed escaped.
    let loud = dir.join("loud.ron");
    std::fs::write(&loud, text_ron.replacen("label: \"lamp 1\"", "label: \"lamp\\u{1b}[2J 1\"", 1)).unwrap();
    let out = run(&["survey", "info", loud.to_str().unwrap()]);
    let shown = text(&out.stdout);
    assert!(out.status.success() && shown.contains("lamp\\u{1b}[2J 1") && !shown.contains('\u{1b}'), "{shown}");
}
