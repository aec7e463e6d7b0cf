//! `lumisurvey listen` end to end through a real capture path: a PulseAudio null sink whose monitor is the
//! default source, reached by cpal through ALSA's pulse plugin; `paplay` plays a WAV that `simulate audio`
//! made into the sink while `listen --seconds 3 --json` captures. `make test` installs PulseAudio; this test
//! starts the server and the sink if they are not there yet.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lumisurvey_tests::{binary, pulse, run, scratch_dir};
use serde_json::Value;

const SINK: &str = "lumisurvey_test";

/// A PulseAudio server with a null sink whose monitor is the default source, set up once for this binary's
/// tests however many of them run at once.
fn audio_server() {
    static READY: std::sync::Once = std::sync::Once::new();
    READY.call_once(|| {
        pulse::start_server();
        pulse::null_sink_as_default_source(SINK);
    });
}

#[test]
fn listen_hears_a_beacon_played_into_the_default_source() {
    audio_server();
    let dir = scratch_dir("listen");
    let wav = dir.join("beacon.wav");
    let wav = wav.to_str().unwrap();
    let made = run(&["simulate", "audio", "-o", wav, "--id", "0x5a5a", "--seconds", "10", "--clock-ppm", "3000"]);
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));

    let listen = Command::new(binary())
        .args(["listen", "--seconds", "3", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("listen starts");
    std::thread::sleep(Duration::from_millis(300));
    let mut play = Command::new("paplay").args(["-d", SINK, wav]).spawn().expect("paplay starts");
    let out = listen.wait_with_output().expect("listen ends");
    let _ = play.kill();
    let _ = play.wait();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "listen failed: {stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["decoder"], "robust");
    let rate = v["sample_rate_hz"].as_f64().unwrap();
    // Three seconds from the first sample, to the sample.
    assert_eq!(v["samples"].as_f64().unwrap(), (3.0 * rate).round());
    let beacons = v["beacons"].as_array().unwrap();
    assert_eq!(beacons.len(), 1, "{beacons:?}\n{stderr}");
    assert_eq!(beacons[0]["id"], "0x5a5a");
    // About 220 frames in 3 s; the sound server's start-up may eat some of the window.
    assert!(beacons[0]["frames_ok"].as_u64().unwrap() > 100, "{:?}", beacons[0]);
    assert!((beacons[0]["amplitude_dbfs"].as_f64().unwrap() + 20.0).abs() < 1.0);
}

#[test]
fn listen_names_a_missing_device() {
    audio_server();
    let out = run(&["listen", "--device", "no such device", "--seconds", "1"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no input device named \"no such device\""), "{stderr}");
    let out = run(&["devices"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("(default)"));
}

#[test]
fn listen_to_the_simulated_beacon_in_real_time() {
    let started = Instant::now();
    let out = run(&["listen", "--simulate", "0xbeef", "--seconds", "2", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // Real time: two seconds of samples take about two seconds.
    let took = started.elapsed().as_secs_f64();
    assert!((1.9..6.0).contains(&took), "took {took} s");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["samples"], 96_000);
    assert_eq!(v["beacons"][0]["id"], "0xbeef");
    assert!(v["beacons"][0]["frames_ok"].as_u64().unwrap() > 140);
    assert!(stderr.contains("delay from a frame's last sample to its detection"), "{stderr}");
}
