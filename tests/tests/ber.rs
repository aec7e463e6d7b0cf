//! `lumisurvey ber` end to end: a beacon fading through the decoder's threshold (`simulate audio
//! --fade-db`), its bit error rate against strength as the paper's Fig. 9 has it, and bad input.

use lumisurvey_tests::{run, scratch_dir, text};
use serde_json::Value;

#[test]
fn a_fading_beacon_has_a_threshold_above_which_no_bit_is_wrong() {
    let dir = scratch_dir("ber");
    let wav = dir.join("fade.wav");
    let wav_s = wav.to_str().unwrap();
    let out = run(&["simulate", "audio", "-o", wav_s, "--seconds", "12", "--snr-db", "16", "--fade-db", "30"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let out = run(&["ber", wav_s, "--id", "0x1234", "--json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let json: Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(json["id"], "0x1234");
    // 12 s at 4000 chips/s: 48,000 chips, 21,333 data bits, 666 sub-packages (a few more where the clock,
    // lost at the weak end, runs fast).
    let n = json["sub_packages"].as_u64().unwrap();
    assert!((600..=680).contains(&n), "{n}");
    // Starting at -20 dBFS, 16 dB chip SNR: frames decode down to about 10 dB below (measured -29.6 dBFS).
    let threshold = json["threshold_dbfs"].as_f64().unwrap();
    assert!((-36.0..-24.0).contains(&threshold), "{threshold}");
    let bins = json["bins"].as_array().unwrap();
    let ber = |b: &Value| b["ber"].as_f64().unwrap();
    assert_eq!(ber(bins.last().unwrap()), 0.0);
    assert!(ber(&bins[0]) > 0.3, "{bins:?}");
    // The repetition check keeps only right bits, at every strength.
    for b in bins {
        assert!(b["ber_repetitive"].is_null() || b["ber_repetitive"].as_f64() == Some(0.0), "{b}");
    }
    let counted: u64 = bins.iter().map(|b| b["sub_packages"].as_u64().unwrap()).sum();
    assert_eq!(counted, n);

    for (args, what) in [
        (vec!["ber", wav_s, "--id", "0x4321"], "decoded no good frame of 0x4321"),
        (vec!["ber", wav_s, "--id", "f:2500"], "counted for Manchester beacons"),
        (vec!["ber", "/nonexistent.wav", "--id", "0x1234"], "nonexistent.wav"),
    ] {
        let out = run(&args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(what) && err.trim().lines().count() == 1, "{args:?}: {err}");
    }
}
