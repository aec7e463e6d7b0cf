//! The whole `lumisurvey decode-audio --json` process on a 60 s, 48 kHz, 16-bit WAV file: start, read, decode,
//! print. Divide 60 s by the time for the multiple of real time.

use std::process::Command;

use criterion::{Criterion, criterion_group, criterion_main};
use lumisurvey_core::audio::wav::{SampleFormat, write_wav};
use lumisurvey_core::sim::{AudioScenario, Beacon};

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
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, process);
criterion_main!(benches);
