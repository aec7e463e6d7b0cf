//! The rolling-shutter photo decoders on simulated photos of a Manchester beacon (a lit wall at 4000
//! chips/s, 20 us a row, 1/16000 s, mild blur and noise; the 7712 x 4352 photo is the Lumia 1020's size,
//! with five lamps seen directly, as Luxapose photographs them). The photo is decoded from its gray pixels:
//! reading the file is not counted. One thread.

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use lumisurvey_core::camera::{CameraConfig, decode, decode_paper};
use lumisurvey_core::frame::{BeaconId, Mode};
use lumisurvey_core::sim::{Beacon, PhotoLamp, PhotoScene};

fn camera(c: &mut Criterion) {
    let mut group = c.benchmark_group("camera");
    group.sample_size(20).measurement_time(Duration::from_secs(8));
    let config = CameraConfig { row_time_s: Some(20e-6), ..CameraConfig::default() };
    for (w, h) in [(640u32, 480u32), (1920, 1080)] {
        let image = PhotoScene::new(w, h, vec![PhotoLamp::wall(Beacon::new(BeaconId::Manchester(0x1234)))], 1).render();
        group.bench_function(format!("production decoder, {w}x{h} lit wall"), |b| b.iter(|| decode(&image, &config)));
        group.bench_function(format!("paper decoder, {w}x{h} lit wall"), |b| b.iter(|| decode_paper(&image, &config)));
    }
    let lamps: Vec<PhotoLamp> =
        [(0.3, 0.3, 2000), (0.7, 0.3, 2500), (0.7, 0.7, 3000), (0.3, 0.7, 3500), (0.5, 0.5, 4000)]
            .iter()
            .map(|&(x, y, f)| PhotoLamp::disc(Beacon::new(BeaconId::Tone(f)), (x, y), 300.0))
            .collect();
    let mut scene = PhotoScene::new(7712, 4352, lamps, 2);
    scene.row_time_s = 1.0 / 47_540.0;
    let image = scene.render();
    let tones = CameraConfig {
        mode: Mode::Tone,
        row_time_s: Some(scene.row_time_s),
        tones_hz: vec![2000.0, 2500.0, 3000.0, 3500.0, 4000.0],
        ..CameraConfig::default()
    };
    group.bench_function("production decoder, 7712x4352 five tone lamps", |b| b.iter(|| decode(&image, &tones)));
    group.finish();
}

criterion_group!(benches, camera);
criterion_main!(benches);
