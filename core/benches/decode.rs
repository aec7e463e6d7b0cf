//! Both decoders on 60 s of 48 kHz audio. Throughput is in samples a second: divide by 48,000 for the
//! multiple of real time.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lumisurvey_core::audio::{DecoderConfig, PaperDecoder, RobustDecoder};
use lumisurvey_core::frame::Mode;
use lumisurvey_core::sim::{AudioScenario, Beacon};

fn minute_of(id: &str) -> Vec<f32> {
    let beacon = Beacon { clock_ppm: 5_000.0, ..Beacon::new(id.parse().expect("a valid ID")) };
    AudioScenario { seconds: 60.0, snr_db: Some(20.0), ..AudioScenario::new(beacon) }.render()
}

fn decoders(c: &mut Criterion) {
    let mut group = c.benchmark_group("decode 60 s at 48 kHz");
    group.sample_size(20);
    for (mode, id) in [(Mode::Manchester, "0x1234"), (Mode::NrzPattern, "p:0f3a9c55"), (Mode::Tone, "f:2500")] {
        let x = minute_of(id);
        group.throughput(Throughput::Elements(x.len() as u64));
        let config = DecoderConfig { mode, ..DecoderConfig::new(48_000.0) }.check().expect("a valid config");
        let mut out = Vec::with_capacity(10_000);
        group.bench_function(format!("robust {mode}"), |b| {
            b.iter(|| {
                out.clear();
                let mut d = RobustDecoder::new(&config);
                for chunk in x.chunks(4096) {
                    d.push(chunk, &mut out);
                }
                out.len()
            });
        });
        if mode != Mode::Tone {
            let paper = PaperDecoder::new(&config).expect("a chip mode");
            group.bench_function(format!("paper {mode}"), |b| {
                b.iter(|| paper.decode(&x).detections.len());
            });
        }
    }
    group.finish();
}

criterion_group!(benches, decoders);
criterion_main!(benches);
