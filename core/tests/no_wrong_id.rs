//! No ID is ever reported that was not sent: 10,000 random mixes of one to four Manchester beacons, each on
//! its own clock and frame phase at its own level, with noise, mains flicker and sometimes an inverting
//! amplifier, decoded with cancellation on. A beacon repeats one frame, so a misreading repeats one wrong
//! word, and for one reading in 256 that word passes the CRC; a residual left by cancelling is another
//! chance. (Its own test binary: heavy enough to run beside the others.)

use lumisurvey_core::audio::{DecoderConfig, RobustDecoder};
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::sim::{AudioScenario, Beacon, Rng};

const MIXES: u64 = 10_000;

/// Mix `trial`: its beacons (the first sets the noise by its chip SNR) and the scenario.
fn mix(trial: u64) -> AudioScenario {
    let mut rng = Rng::new(2026).fork(trial);
    let count = 1 + (rng.next_u64() % 4) as usize;
    let mut beacons: Vec<(Beacon, f64)> = Vec::new();
    let loudest = rng.range(-40.0, -6.0);
    while beacons.len() < count {
        let id = 1 + (rng.next_u64() % 0xfffe) as u16;
        if beacons.iter().any(|(b, _)| b.id == BeaconId::Manchester(id)) {
            continue;
        }
        let beacon = Beacon {
            clock_ppm: rng.range(-20_000.0, 20_000.0),
            start_chip: rng.range(0.0, 54.0),
            ..Beacon::new(BeaconId::Manchester(id))
        };
        let level = if beacons.is_empty() { loudest } else { loudest - rng.range(0.0, 30.0) };
        beacons.push((beacon, level));
    }
    let (beacon, level_dbfs) = beacons.remove(0);
    AudioScenario {
        sample_rate_hz: if trial % 4 == 0 { 44_100.0 } else { 48_000.0 },
        seconds: 0.3,
        level_dbfs,
        snr_db: Some(rng.range(3.0, 30.0)),
        flicker_db: (trial % 2 == 0).then(|| rng.range(-10.0, 20.0)),
        flicker_hz: if trial % 3 == 0 { 120.0 } else { 100.0 },
        inverting: trial % 5 == 0,
        seed: trial,
        others: beacons,
        ..AudioScenario::new(beacon)
    }
}

#[test]
fn no_id_is_reported_that_was_not_sent() {
    // Beacons the decoder should hear: their own chip SNR at least 12 dB, no other within 3 dB of them.
    let (mut hearable, mut heard) = (0u32, 0u32);
    for trial in 0..MIXES {
        let s = mix(trial);
        let sent: Vec<(BeaconId, f64)> =
            std::iter::once((s.beacon.id, s.level_dbfs)).chain(s.others.iter().map(|(b, l)| (b.id, *l))).collect();
        let config = DecoderConfig::new(s.sample_rate_hz).check().expect("a valid config");
        let r = RobustDecoder::new(&config).decode(&s.render());
        for d in r.detections.iter().filter(|d| d.crc_ok) {
            assert!(
                sent.iter().any(|b| b.0 == d.id),
                "mix {trial}: {} reported at {:.3} s, sent {sent:?}",
                d.id,
                d.t_s
            );
        }
        for &(id, level) in &sent {
            let own_snr = s.snr_db.unwrap_or(f64::INFINITY) + level - s.level_dbfs;
            let clear = sent.iter().all(|&(other, l)| other == id || (l - level).abs() > 3.0);
            if own_snr >= 12.0 && clear {
                hearable += 1;
                heard += u32::from(r.beacons.iter().any(|b| b.id == id));
            }
        }
    }
    // The test reads the decoder at work, not a silent one. Measured: 6,244 of the 7,247 such beacons heard
    // (86 %) in 0.3 s; those lost are mostly under a stronger one that took the first frames to lock.
    eprintln!("{heard} of {hearable} hearable beacons heard");
    assert!(f64::from(heard) >= 0.7 * f64::from(hearable), "{heard} of {hearable} hearable beacons heard");
}
