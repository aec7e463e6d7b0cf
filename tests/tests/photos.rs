//! `simulate image` and `decode-image` through the built binary: the JSON contract of issue 15, the
//! intermediates of `--debug-dir`, bad files, and the real rolling-shutter photos of `../shared/data`
//! (skipped, saying so, where that folder is absent).

use std::path::Path;

use lumisurvey_tests::{ok, png_claiming, run, scratch_dir, shared_data, text};
use serde_json::Value;

fn json_of(args: &[&str]) -> Value {
    let out = ok(args);
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{args:?} printed no JSON ({e}): {}", text(&out.stdout)))
}

fn ids(photo: &Value) -> Vec<String> {
    let mut ids: Vec<String> = photo["beacons"]
        .as_array()
        .expect("a beacons list")
        .iter()
        .map(|b| b["id"].as_str().expect("an id").to_owned())
        .collect();
    ids.sort();
    ids
}

#[test]
fn a_simulated_photo_decodes_to_the_json_of_the_contract() {
    let dir = scratch_dir("photo-json");
    let png = dir.join("wall.png");
    let png = png.to_str().unwrap();
    ok(&["simulate", "image", "-o", png, "--id", "0xbeef", "--row-time-us", "18", "--seed", "3"]);
    let photo = json_of(&["decode-image", png, "--row-time-us", "18", "--json"]);
    assert_eq!(photo["file"], png);
    assert_eq!((photo["width"].as_u64(), photo["height"].as_u64()), (Some(1920), Some(1080)));
    assert_eq!(photo["stripe_axis"], "rows");
    // 4000 chips/s at 18 us a row: 13.9 rows a chip.
    let width = photo["stripe_width_rows"].as_f64().unwrap();
    assert!((width - 13.889).abs() < 0.1, "stripe width {width}");
    let bits = photo["bits"].as_str().unwrap();
    assert!(bits.len() >= 54 && bits.bytes().all(|b| b == b'0' || b == b'1'), "bits {bits}");
    assert!(bits.contains("111000"), "the sync is among the chips: {bits}");
    let beacon = &photo["beacons"][0];
    assert_eq!(beacon["id"], "0xbeef");
    assert_eq!(beacon["crc_ok"], true);
    assert_eq!(beacon["frequency_hz"], Value::Null);
    assert_eq!(beacon["region"].as_array().unwrap().len(), 4);
    let confidence = beacon["confidence"].as_f64().unwrap();
    assert!((0.5..=1.0).contains(&confidence), "confidence {confidence}");

    // Several files: a list, in order. Portrait, without a row time (estimated from the stripes), JPEG.
    let jpg = dir.join("portrait.jpg");
    let jpg = jpg.to_str().unwrap();
    ok(&[
        "simulate",
        "image",
        "-o",
        jpg,
        "--id",
        "0x1a2b",
        "--stripes",
        "columns",
        "--row-time-us",
        "25",
        "--seed",
        "4",
    ]);
    let both = json_of(&["decode-image", png, jpg, "--json"]);
    let both = both.as_array().expect("a list for several files");
    assert_eq!(both.len(), 2);
    assert_eq!(ids(&both[0]), ["0xbeef"]);
    assert_eq!(ids(&both[1]), ["0x1a2b"]);
    assert_eq!(both[1]["stripe_axis"], "columns");
    assert_eq!(both[1]["row_time_source"], "estimated");
    let row_time = both[1]["row_time_us"].as_f64().unwrap();
    assert!((row_time / 25.0 - 1.0).abs() < 0.01, "row time {row_time} us");

    // The paper's decoder reads the clean landscape wall too.
    let paper = json_of(&["decode-image", png, "--row-time-us", "18", "--decoder", "paper", "--json"]);
    assert_eq!(ids(&paper), ["0xbeef"]);
}

#[test]
fn tones_are_named_after_the_nearest_known_tone() {
    let dir = scratch_dir("photo-tones");
    let png = dir.join("tones.png");
    let png = png.to_str().unwrap();
    ok(&[
        "simulate",
        "image",
        "-o",
        png,
        "--id",
        "f:2500,f:3500",
        "--row-time-us",
        "21",
        "--width",
        "1600",
        "--height",
        "900",
    ]);
    let photo = json_of(&["decode-image", png, "--row-time-us", "21", "--tones", "2000,2500,3000,3500,4000", "--json"]);
    assert_eq!(ids(&photo), ["f:2500", "f:3500"]);
    for beacon in photo["beacons"].as_array().unwrap() {
        let named: f64 = beacon["id"].as_str().unwrap()[2..].parse().unwrap();
        let measured = beacon["frequency_hz"].as_f64().unwrap();
        assert!((measured / named - 1.0).abs() < 0.01, "{measured} Hz for {named}");
    }
}

#[test]
fn debug_dir_holds_every_intermediate() {
    let dir = scratch_dir("photo-debug");
    let png = dir.join("p.png");
    let png = png.to_str().unwrap();
    ok(&["simulate", "image", "-o", png, "--width", "640", "--height", "800", "--seed", "5"]);
    let debug = dir.join("steps");
    ok(&["decode-image", png, "--row-time-us", "20", "--debug-dir", debug.to_str().unwrap()]);
    for name in ["p_blurred.png", "p_normalized.png", "p_binary.png", "p_curve.png", "p_curve.csv"] {
        let path = debug.join(name);
        assert!(path.metadata().is_ok_and(|m| m.len() > 100), "{} is missing or empty", path.display());
    }
    let csv = std::fs::read_to_string(debug.join("p_curve.csv")).unwrap();
    assert!(csv.starts_with("region,sample,position,raw,blurred,normalized,l_max,l_min,l_thr,binary"));
    assert!(csv.lines().count() > 700, "one line a row of the lit region");
    let leftovers: Vec<_> = std::fs::read_dir(&debug)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    // Two photos of one name from two folders: the second's files say so, neither overwrites the other.
    let other = dir.join("b");
    std::fs::create_dir_all(&other).unwrap();
    let second = other.join("p.png");
    ok(&["simulate", "image", "-o", second.to_str().unwrap(), "--width", "640", "--height", "800", "--seed", "6"]);
    let both = dir.join("both");
    ok(&["decode-image", png, second.to_str().unwrap(), "--row-time-us", "20", "--debug-dir", both.to_str().unwrap()]);
    let first = std::fs::read(both.join("p_binary.png")).unwrap();
    let again = std::fs::read(both.join("p-2_binary.png")).unwrap();
    assert_ne!(first, again, "two photos, two binary images");
}

#[test]
fn a_photo_without_stripes_finds_no_beacon_and_says_so() {
    let dir = scratch_dir("photo-none");
    let png = dir.join("steady.png");
    let png = png.to_str().unwrap();
    ok(&["simulate", "image", "-o", png, "--depth", "0.05", "--width", "320", "--height", "240"]);
    let out = ok(&["decode-image", png, "--row-time-us", "20"]);
    assert!(text(&out.stdout).contains("no beacon found"), "{}", text(&out.stdout));
    let photo = json_of(&["decode-image", png, "--row-time-us", "20", "--json"]);
    assert_eq!(photo["beacons"], Value::Array(Vec::new()));
}

#[test]
fn bad_photos_are_one_line_errors() {
    let dir = scratch_dir("photo-bad");
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path.to_str().unwrap().to_owned()
    };
    let empty = write("empty.png", b"");
    let text_file = write("notes.png", b"just some words, not a picture");
    let huge = write("huge.png", &png_claiming(90_000, 90_000));
    let folder = dir.to_str().unwrap().to_owned();
    let missing = dir.join("absent.jpg").to_str().unwrap().to_owned();
    for (file, says) in [
        (&empty, "holds no pixels"),
        (&text_file, "not a photo"),
        (&huge, "megapixels"),
        (&folder, "folder"),
        (&missing, "cannot read"),
    ] {
        let out = run(&["decode-image", file]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{file}: {err}");
        assert!(err.contains(says) && err.lines().count() == 1, "{file}: {err}");
    }
    // Among several, the readable ones are still decoded and the bad one is named in the JSON.
    let good = dir.join("good.png");
    let good = good.to_str().unwrap();
    ok(&["simulate", "image", "-o", good, "--width", "480", "--height", "800"]);
    let out = run(&["decode-image", good, &text_file, "--row-time-us", "20", "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let list: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(ids(&list[0]), ["0x1234"]);
    assert!(list[1]["error"].as_str().unwrap().contains("not a photo"));
    // Settings out of range are refused before any file is read.
    for bad in [["--alpha", "1.5"], ["--row-time-us", "0"], ["--chip-rate", "nan"], ["--tones", "500"]] {
        let out = run(&["decode-image", good, bad[0], bad[1]]);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

/// `decode-image --json` of a shared photo.
fn decode_shared(file: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["decode-image", file.to_str().expect("a UTF-8 path"), "--json"];
    args.extend_from_slice(extra);
    json_of(&args)
}

#[test]
fn luxapose_test_rig_photos_name_every_lamp_in_view() {
    let Some(dir) = shared_data("luxapose_lab11") else { return };
    let tones = ["--tones", "2000,2500,3000,3500,4000"];
    // The row time comes from the Lumia 1020's profile, found by the photos' EXIF and size.
    for (file, expected) in [
        ("x_0_y_1.27.jpg", &["f:2000", "f:2500", "f:3000", "f:3500", "f:4000"][..]),
        ("2014-02-27--18-15-03-62.jpg", &["f:3000", "f:3500", "f:4000"][..]),
        ("2014-02-27--18-16-34-97.jpg", &["f:2000", "f:3000", "f:3500", "f:4000"][..]),
    ] {
        let photo = decode_shared(&dir.join(file), &tones);
        assert_eq!(photo["row_time_source"], "profile", "{file}");
        assert_eq!(ids(&photo), expected, "{file}: {photo}");
        for beacon in photo["beacons"].as_array().unwrap() {
            let named: f64 = beacon["id"].as_str().unwrap()[2..].parse().unwrap();
            let measured = beacon["frequency_hz"].as_f64().unwrap();
            assert!((measured / named - 1.0).abs() < 0.03, "{file}: {measured} Hz named {named}");
        }
    }
}

#[test]
fn the_gyroflow_frame_is_a_1000_hz_tone_and_horshack_bands_measure_right() {
    if let Some(dir) = shared_data("gyroflow_rollingshutter") {
        // 15.730 ms over 1080 rows (DATA.md): 68.66 rows a period.
        let photo = decode_shared(&dir.join("frame_example.png"), &["--mode", "tone", "--row-time-us", "14.565"]);
        assert_eq!(ids(&photo), ["f:1000"], "{photo}");
        let half = photo["stripe_width_rows"].as_f64().unwrap();
        assert!((2.0 * half / 68.66 - 1.0).abs() < 0.01, "period {} rows", 2.0 * half);
    }
    if let Some(dir) = shared_data("horshack_rollingshutter") {
        // 500 Hz is below the tones' range: no beacon, but the bands are measured (DATA.md: 158 and 167 px
        // a cycle by the author, 159.8 and 168.1 by FFT). These are screenshots: panels of text cover part
        // of the bands, hence 5 %.
        for (file, band) in [("Z6_14bit_NEF.jpg", 159.0), ("Z7_14bit_NEF.jpg", 167.5)] {
            let photo = decode_shared(&dir.join(file), &["--mode", "tone", "--row-time-us", "12.6"]);
            assert_eq!(ids(&photo), Vec::<String>::new(), "{file}");
            let half = photo["stripe_width_rows"].as_f64().unwrap();
            assert!((2.0 * half / band - 1.0).abs() < 0.05, "{file}: band {} px", 2.0 * half);
        }
    }
}

/// Six frames of a 30 fps video of a lamp too small for a whole frame: alone each names nothing; with
/// `--assemble` the frame is pieced together from their windows and every photo holding a part names it.
#[test]
fn assemble_names_a_lamp_no_one_photo_holds_a_frame_of() {
    let dir = scratch_dir("photo-assemble");
    let mut files = Vec::new();
    for k in 0..6 {
        let file = dir.join(format!("frame{k}.png")).to_str().unwrap().to_owned();
        let time = format!("{}", 0.002 + f64::from(k) / 30.0);
        ok(&[
            "simulate",
            "image",
            "-o",
            &file,
            "--id",
            "0x3c4d",
            "--lamp",
            "disc",
            "--radius-px",
            "170",
            "--width",
            "640",
            "--height",
            "480",
            "--time-s",
            &time,
            "--seed",
            &format!("{}", 40 + k),
        ]);
        files.push(file);
    }
    let files: Vec<&str> = files.iter().map(String::as_str).collect();
    let alone = json_of(&[&["decode-image"][..], &files, &["--row-time-us", "20", "--json"]].concat());
    assert!(alone.as_array().unwrap().iter().all(|p| ids(p).is_empty()), "{alone}");
    let together = json_of(&[&["decode-image"][..], &files, &["--row-time-us", "20", "--assemble", "--json"]].concat());
    let photos = together.as_array().unwrap();
    let naming: Vec<&Value> = photos.iter().filter(|p| ids(p) == ["0x3c4d"]).collect();
    assert!(naming.len() >= 3, "{together}");
    let beacon = &naming[0]["beacons"][0];
    assert_eq!(beacon["crc_ok"], true);
    assert!(beacon["assembled_from"].as_array().unwrap().len() >= 3, "{beacon}");
    let text_out = ok(&[&["decode-image"][..], &files, &["--row-time-us", "20", "--assemble"]].concat());
    assert!(text(&text_out.stdout).contains("assembled: 0x3c4d from"), "{}", text(&text_out.stdout));
    // Two frames are not enough, and say so; tones are not assembled.
    let two = ok(&[&["decode-image"][..], &files[..2], &["--row-time-us", "20", "--assemble"]].concat());
    assert!(text(&two.stdout).contains("assembled: no frame"));
    let out = run(&[&["decode-image"][..], &files[..2], &["--mode", "tone", "--assemble"]].concat());
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("--assemble reads manchester frames"), "{}", text(&out.stderr));
}

/// A camera calibrated from its photo of a 2000 Hz lamp: the row time kept in a cameras file under the
/// make and model of the photo's EXIF, and used for that camera's next photo, of a Manchester beacon.
#[test]
fn calibrate_camera_keeps_a_row_time_that_the_next_photo_uses() {
    let dir = scratch_dir("photo-calibrate");
    let path = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let (tone, frame, cameras) = (path("tone.jpg"), path("frame.jpg"), path("cameras.ron"));
    let camera = ["--camera-make", "ACME", "--camera-model", "Phone 7", "--row-time-us", "21.5"];
    ok(&[&["simulate", "image", "-o", &tone, "--id", "f:2000", "--seed", "8"][..], &camera].concat());
    let measured = json_of(&["calibrate-camera", &tone, "--tone", "2000", "--cameras", &cameras, "--json"]);
    assert_eq!((measured["make"].as_str(), measured["model"].as_str()), (Some("ACME"), Some("Phone 7")));
    let row_time = measured["row_time_us"].as_f64().unwrap();
    assert!((row_time / 21.5 - 1.0).abs() < 0.002, "row time {row_time} us against 21.5");
    assert!(measured["periods"].as_f64().unwrap() >= 40.0, "{measured}");
    ok(&[&["simulate", "image", "-o", &frame, "--id", "0x1234", "--seed", "9"][..], &camera].concat());
    let photo = json_of(&["decode-image", &frame, "--cameras", &cameras, "--json"]);
    assert_eq!(photo["row_time_source"], "profile", "{photo}");
    assert_eq!(photo["camera"], "Phone 7", "EXIF's model: {photo}");
    assert!((photo["row_time_us"].as_f64().unwrap() / 21.5 - 1.0).abs() < 0.002);
    assert_eq!(photo["exposure_us"].as_f64(), Some(62.5), "the exposure from EXIF");
    assert_eq!(ids(&photo), ["0x1234"]);
    // Calibrated again, the camera's profile is replaced, not repeated.
    ok(&["calibrate-camera", &tone, "--tone", "2000", "--cameras", &cameras]);
    let kept = std::fs::read_to_string(&cameras).unwrap();
    assert_eq!(kept.matches("Phone 7").count(), 1, "{kept}");

    // A photo of a Manchester beacon is no calibration; nor is one whose EXIF names no camera.
    let out = run(&["calibrate-camera", &frame, "--tone", "2000", "--cameras", &cameras]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("no tone's stripes"), "{}", text(&out.stderr));
    let bare = path("bare.png");
    ok(&["simulate", "image", "-o", &bare, "--id", "f:2000"]);
    let out = run(&["calibrate-camera", &bare, "--tone", "2000", "--cameras", &cameras]);
    assert!(text(&out.stderr).contains("give --make and --model"), "{}", text(&out.stderr));
    ok(&["calibrate-camera", &bare, "--tone", "2000", "--cameras", &cameras, "--make", "ACME", "--model", "Cam 2"]);
    // A broken cameras file: decoding goes on without it, saying so; calibrating leaves it as it was.
    let broken = path("broken.ron");
    std::fs::write(&broken, "not a list").unwrap();
    let out = ok(&["decode-image", &frame, "--cameras", &broken]);
    assert!(text(&out.stderr).contains("not a cameras file"), "{}", text(&out.stderr));
    let out = run(&["calibrate-camera", &tone, "--tone", "2000", "--cameras", &broken]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&broken).unwrap(), "not a list");
    if let Some(dir) = shared_data("gyroflow_rollingshutter") {
        // The Nikon's 1000 Hz frame: 15.730 ms over 1080 rows is 14.565 us a row (DATA.md).
        let frame = dir.join("frame_example.png");
        let args = ["calibrate-camera", frame.to_str().unwrap(), "--tone", "1000", "--make", "Nikon", "--model", "J1"];
        let measured = json_of(&[&args[..], &["--dry-run", "--json"]].concat());
        let row_time = measured["row_time_us"].as_f64().unwrap();
        assert!((row_time / 14.565 - 1.0).abs() < 0.01, "row time {row_time} us against 14.565");
    }
}

/// The Luxapose test rig (`rooms/test_rig.py`, DATA.md) as a survey: five tone lamps, metres.
const TEST_RIG: &str = r#"(
    version: 2,
    name: "Luxapose test rig",
    created: "2014-02-27T00:00:00Z",
    modified: "2014-02-27T00:00:00Z",
    beacons: [
        (id: "f:2000", mode: tone, rate_hz: Some(2000.0), position_m: Some((-0.3556, 0.3683, 2.46))),
        (id: "f:2500", mode: tone, rate_hz: Some(2500.0), position_m: Some((0.3556, 0.3683, 2.46))),
        (id: "f:3000", mode: tone, rate_hz: Some(3000.0), position_m: Some((0.3556, -0.3683, 2.46))),
        (id: "f:3500", mode: tone, rate_hz: Some(3500.0), position_m: Some((-0.3556, -0.3683, 2.46))),
        (id: "f:4000", mode: tone, rate_hz: Some(4000.0), position_m: Some((0.0, 0.0, 2.46))),
    ],
)"#;

#[test]
fn locate_photo_places_the_luxapose_camera_under_the_rig() {
    let Some(dir) = shared_data("luxapose_lab11") else { return };
    let scratch = scratch_dir("locate-photo");
    let survey = scratch.join("rig.ron");
    std::fs::write(&survey, TEST_RIG).unwrap();
    let survey = survey.to_str().unwrap();
    let photo = dir.join("x_0_y_1.27.jpg");
    let out = json_of(&["locate-photo", photo.to_str().unwrap(), "--survey", survey, "--json"]);
    assert_eq!(out["lamps"].as_array().unwrap().len(), 5, "{out}");
    let p: Vec<f64> = out["position_m"].as_array().expect("a position").iter().map(|v| v.as_f64().unwrap()).collect();
    // The file's name says x 0, y 1.27, in unstated units (DATA.md); the lamps 2.46 m up appear ~1690 px
    // apart at 5620 px, so the camera is about 2.4 m below them and, the centre lamp near the photo's centre,
    // nearly under it: within 0.1 m of (0, 0.0127) on the floor plane (1.27 cm).
    assert!(p[0].abs() < 0.1 && (p[1] - 0.0127).abs() < 0.1, "camera at {p:?}");
    assert!((0.0..0.3).contains(&p[2]), "camera height {}", p[2]);
    assert!(out["rms_px"].as_f64().unwrap() < 20.0, "{out}");
    // With only two of the lamps in the survey it says it cannot.
    let two = TEST_RIG
        .lines()
        .filter(|l| !l.contains("f:3000") && !l.contains("f:3500") && !l.contains("f:4000"))
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(scratch.join("two.ron"), two).unwrap();
    let out = json_of(&[
        "locate-photo",
        photo.to_str().unwrap(),
        "--survey",
        scratch.join("two.ron").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out["position_m"], Value::Null);
    assert!(out["note"].as_str().unwrap().contains("at least 3"), "{out}");
}
