//! The decoders against the simulator, in FRAME.md's conditions, alone and combined.

use super::*;
use crate::frame::BeaconId;
use crate::sim::{AudioScenario, Beacon};

fn manchester(id: u16) -> Beacon {
    Beacon::new(BeaconId::manchester(id).unwrap())
}

fn robust(s: &AudioScenario, mode: Mode) -> Report {
    let mut config = DecoderConfig::new(s.sample_rate_hz);
    config.mode = mode;
    config.chip_rate_hz = s.beacon.chip_rate_hz;
    RobustDecoder::new(&config.check().unwrap()).decode(&s.render())
}

/// Frames transmitted whole inside the capture.
fn frames_sent(s: &AudioScenario) -> usize {
    s.beacon.frame_start_times(s.seconds).len()
}

#[test]
fn explore() {
    let cases: Vec<(&str, AudioScenario)> = vec![
        ("clean 48k", AudioScenario::new(manchester(0x1234))),
        ("44.1k", AudioScenario { sample_rate_hz: 44_100.0, ..AudioScenario::new(manchester(0x1234)) }),
        ("+2%", AudioScenario::new(Beacon { clock_ppm: 20_000.0, ..manchester(0x1234) })),
        ("-2%", AudioScenario::new(Beacon { clock_ppm: -20_000.0, ..manchester(0x1234) })),
        ("+2% drift", AudioScenario::new(Beacon { clock_ppm: 18_000.0, drift_ppm: 2000.0, drift_period_s: 1.0, ..manchester(0x1234) })),
        ("hpf 50", AudioScenario { high_pass_hz: Some(50.0), ..AudioScenario::new(manchester(0x1234)) }),
        ("flicker 20", AudioScenario { flicker_db: Some(20.0), level_dbfs: -30.0, ..AudioScenario::new(manchester(0x1234)) }),
        ("flicker 20 120Hz", AudioScenario { flicker_db: Some(20.0), level_dbfs: -30.0, flicker_hz: 120.0, ..AudioScenario::new(manchester(0x1234)) }),
        ("-70 dBFS", AudioScenario { level_dbfs: -70.0, ..AudioScenario::new(manchester(0x1234)) }),
        ("clip", AudioScenario { level_dbfs: 6.0, ..AudioScenario::new(manchester(0x1234)) }),
        ("inverted", AudioScenario { inverting: true, ..AudioScenario::new(manchester(0x1234)) }),
        ("snr 8", AudioScenario { snr_db: Some(8.0), ..AudioScenario::new(manchester(0x1234)) }),
        ("combined 44.1", AudioScenario {
            sample_rate_hz: 44_100.0, high_pass_hz: Some(50.0), flicker_db: Some(20.0), inverting: true,
            ..AudioScenario::new(Beacon { clock_ppm: -19_000.0, drift_ppm: 1000.0, ..manchester(0xbeef) }) }),
    ];
    for (name, s) in cases {
        let r = robust(&s, Mode::Manchester);
        let sent = frames_sent(&s);
        let b: Vec<String> = r.beacons.iter().map(|b| format!("{} ok {} bad {} amp {:.4}", b.id, b.frames_ok, b.frames_bad, b.amplitude)).collect();
        println!("{name:20} sent {sent} rate {:.1} -> {b:?}", r.chip_rate_hz);
    }
}
