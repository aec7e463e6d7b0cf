//! Whole processes, start to output:
//! - `lumisurvey decode-audio --json` on a 60 s, 48 kHz, 16-bit WAV file: divide 60 s by the time for the
//!   multiple of real time;
//! - `lumisurvey track --json` of a 10 minute walk (48 kHz, 16-bit, six lamps summed) against a survey of
//!   100,000 fingerprints (the office at a 2.81 cm grid, by the ideal model: recording that many is hours).

use std::process::Command;

use criterion::{Criterion, criterion_group, criterion_main};
use lumisurvey_core::audio::wav::{SampleFormat, write_wav};
use lumisurvey_core::sim::{AudioScenario, Beacon, SurveyScene};

fn process(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("lumisurvey-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let wav = dir.join("minute.wav");
    let beacon = Beacon { clock_ppm: 5_000.0, ..Beacon::new("0x1234".parse().expect("a valid ID")) };
    let x = AudioScenario { seconds: 60.0, snr_db: Some(20.0), ..AudioScenario::new(beacon) }.render();
    write_wav(&wav, &x, 48_000, SampleFormat::Int(16)).expect("the WAV written");
    let exe = env!("CARGO_BIN_EXE_lumisurvey");
    let mut group = c.benchmark_group("process");
    group.sample_size(20);
    group.bench_function("decode-audio --json, 60 s file", |b| {
        b.iter(|| {
            let out = Command::new(exe).arg("decode-audio").arg(&wav).arg("--json").output().expect("the binary runs");
            assert!(out.status.success());
            out.stdout.len()
        });
    });
    let scene = SurveyScene::default();
    let walk_wav = dir.join("walk.wav");
    let walk = scene.random_walk(600.0, 0.8, 1);
    let samples = scene.walk_capture(&walk, 600.0, 1).render();
    write_wav(&walk_wav, &samples, 48_000, SampleFormat::Int(16)).expect("the WAV written");
    let survey_path = dir.join("office-100k.ron");
    let big = SurveyScene { grid_m: (80.0f64 / 101_000.0).sqrt(), ..scene }.ideal_survey();
    assert!(big.fingerprints.len() >= 100_000, "{}", big.fingerprints.len());
    lumisurvey_core::survey::save(&survey_path, &big).expect("the survey written");
    group.sample_size(10);
    group.bench_function("track --json, 10 min walk, 100,000 fingerprints", |b| {
        b.iter(|| {
            let out = Command::new(exe)
                .args(["track", "--json", "--survey"])
                .arg(&survey_path)
                .arg(&walk_wav)
                .output()
                .expect("the binary runs");
            assert!(out.status.success());
            out.stdout.len()
        });
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, process);
criterion_main!(benches);
