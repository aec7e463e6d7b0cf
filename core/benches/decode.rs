//! Both decoders on 60 s of 48 kHz audio, and the production decoder cancelling: one beacon with
//! cancellation off (against the default, on), three beacons at 0 / -6 / -12 dB it must cancel to hear, and
//! beacons at two chip rates, the slower 10 dB under.
//! Throughput is in samples a second: divide by 48,000 for the multiple of real time.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lumisurvey_core::audio::{DecoderConfig, MoreChipRates, PaperDecoder, RobustDecoder};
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
    let x = minute_of("0x1234");
    group.throughput(Throughput::Elements(x.len() as u64));
    let plain = DecoderConfig { cancellations: 0, ..DecoderConfig::new(48_000.0) }.check().expect("a valid config");
    bench_robust(&mut group, "robust manchester, cancellation off", &plain, &x);
    let lamp = |id: &str, clock_ppm: f64, start_chip: f64| Beacon {
        clock_ppm,
        start_chip,
        ..Beacon::new(id.parse().expect("a valid ID"))
    };
    let three = AudioScenario {
        seconds: 60.0,
        level_dbfs: -32.0,
        snr_db: Some(20.0),
        others: vec![(lamp("0x0a01", 9_000.0, 3.1), -20.0), (lamp("0x0b02", -7_000.0, 20.6), -26.0)],
        ..AudioScenario::new(lamp("0x0c03", 2_500.0, 41.2))
    }
    .render();
    let config = DecoderConfig::new(48_000.0).check().expect("a valid config");
    bench_robust(&mut group, "robust manchester, three beacons 0 / -6 / -12 dB", &config, &three);
    let two_rates = AudioScenario {
        seconds: 60.0,
        level_dbfs: -30.0,
        snr_db: Some(13.0),
        others: vec![(Beacon { chip_rate_hz: 4000.0, ..lamp("0x1a2b", 6_000.0, 5.5) }, -20.0)],
        ..AudioScenario::new(Beacon { chip_rate_hz: 2000.0, ..lamp("0x3c4d", -11_000.0, 17.2) })
    }
    .render();
    let config = DecoderConfig {
        more_chip_rates: MoreChipRates::new(&[2000.0]).expect("one more rate"),
        ..DecoderConfig::new(48_000.0)
    }
    .check()
    .expect("a valid config");
    bench_robust(&mut group, "robust manchester, 4000 and 2000 chips/s, -10 dB", &config, &two_rates);
    group.finish();
}

fn bench_robust(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    config: &lumisurvey_core::audio::ValidConfig,
    x: &[f32],
) {
    let mut out = Vec::with_capacity(20_000);
    group.bench_function(name, |b| {
        b.iter(|| {
            out.clear();
            let mut d = RobustDecoder::new(config);
            for chunk in x.chunks(4096) {
                d.push(chunk, &mut out);
            }
            out.len()
        });
    });
}

criterion_group!(benches, decoders);
criterion_main!(benches);
