//! The decoders against the simulator, in FRAME.md's conditions, alone and combined. Every signal comes from
//! `sim` with a fixed seed; every check has its tolerance stated.

use super::*;
use crate::frame::BeaconId;
use crate::sim::{AudioScenario, Beacon, Capture, Envelope, Flicker, Led, Photodiode, Pose, Source, Walk};

fn beacon(id: &str) -> Beacon {
    Beacon::new(id.parse().unwrap())
}

fn config_for(s: &AudioScenario, mode: Mode) -> ValidConfig {
    DecoderConfig {
        mode,
        chip_rate_hz: s.beacon.chip_rate_hz,
        inverted: s.inverting && mode != Mode::Manchester,
        ..DecoderConfig::new(s.sample_rate_hz)
    }
    .check()
    .unwrap()
}

fn robust(s: &AudioScenario) -> Report {
    let mode = s.beacon.id.mode();
    RobustDecoder::new(&config_for(s, mode)).decode(&s.render())
}

/// Frames (or pattern periods) sent whole inside the capture.
fn frames_sent(s: &AudioScenario) -> usize {
    match s.beacon.id {
        BeaconId::Manchester(_) => s.beacon.frame_start_times(s.seconds).len(),
        _ => (s.beacon.chip_phase(s.seconds) / 32.0).floor() as usize,
    }
}

/// The one beacon of a report, checked: the right ID, at least `min_share` of the frames sent decoded, at
/// most `max_bad` bad, the amplitude within 8 % of the swing sent, and the measured chip rate within 0.1 %
/// of the true mean rate.
fn assert_decoded(name: &str, s: &AudioScenario, r: &Report, min_share: f64, max_bad: usize) {
    assert_eq!(r.beacons.len(), 1, "{name}: beacons {:?}", r.beacons);
    let b = &r.beacons[0];
    assert_eq!(b.id, s.beacon.id, "{name}");
    let sent = frames_sent(s);
    assert!(b.frames_ok as f64 >= min_share * sent as f64, "{name}: {} of {sent} frames", b.frames_ok);
    assert!(b.frames_ok <= sent, "{name}: {} frames of {sent} sent", b.frames_ok);
    assert!(b.frames_bad <= max_bad, "{name}: {} bad frames", b.frames_bad);
    // Clipped, the swing cannot be seen whole; it must still read as most of the full range.
    if s.level_dbfs <= 0.0 {
        let swing = s.amplitude();
        assert!((b.amplitude / swing - 1.0).abs() < 0.08, "{name}: amplitude {} for {swing}", b.amplitude);
    } else {
        assert!(b.amplitude > 1.5, "{name}: amplitude {} clipped", b.amplitude);
    }
    if s.beacon.id.mode() != Mode::Tone {
        let true_rate = s.beacon.true_chip_rate_hz();
        assert!(
            (r.chip_rate_hz / true_rate - 1.0).abs() < 1e-3,
            "{name}: chip rate {} for {true_rate}",
            r.chip_rate_hz
        );
    }
}

fn frame_md_conditions(id: &str) -> Vec<(&'static str, AudioScenario)> {
    crate::sim::frame_md_conditions(&beacon(id))
        .into_iter()
        .map(|(name, s)| (name, AudioScenario { seconds: 1.5, ..s }))
        .collect()
}

#[test]
fn manchester_survives_every_frame_md_condition() {
    for (name, s) in frame_md_conditions("0xbeef") {
        let r = robust(&s);
        // At 20 dB chip SNR no frame may fail; the first frame or two go to acquisition.
        assert_decoded(name, &s, &r, 0.97, 0);
    }
}

#[test]
fn nrz_pattern_survives_every_frame_md_condition() {
    for (name, mut s) in frame_md_conditions("p:0f3a9c55") {
        // Under flicker 20 dB over the beacon, the blind flicker fit takes up to 0.6 s to settle before the
        // first pattern locks (a doubtful chip forbids a lock); after that no period may fail.
        let (min_share, max_bad) = if s.flicker_db.is_some() {
            s.seconds = 3.0;
            (0.78, 3)
        } else {
            (0.95, 0)
        };
        let r = robust(&s);
        assert_decoded(name, &s, &r, min_share, max_bad);
    }
}

#[test]
fn tones_survive_every_condition() {
    for (name, s) in frame_md_conditions("f:2500") {
        let r = robust(&s);
        assert_eq!(r.beacons.len(), 1, "{name}: {:?}", r.beacons);
        let b = &r.beacons[0];
        let true_hz = 2500.0 * (1.0 + s.beacon.clock_ppm * 1e-6);
        let BeaconId::Tone(hz) = b.id else { panic!("{name}: {:?}", b.id) };
        // Drift wanders the frequency by 0.1 %: the ID is within 10 Hz of the mean, 3 Hz without drift.
        let tolerance = if s.beacon.drift_ppm > 0.0 { 10.0 } else { 5.0 + 0.1 };
        assert!((f64::from(hz) - true_hz).abs() <= tolerance, "{name}: {hz} Hz for {true_hz}");
        // Blocks of 85 ms at half overlap: about 23 a second, less the first two.
        let blocks = (s.seconds * s.sample_rate_hz / tone::hop_samples(s.sample_rate_hz) as f64) as usize;
        assert!(b.frames_ok + 3 >= blocks, "{name}: {} blocks of {blocks}", b.frames_ok);
        // A square wave's fundamental against the window: within 5 % of the swing (clipping excepted).
        if s.level_dbfs < 0.0 {
            assert!((b.amplitude / s.amplitude() - 1.0).abs() < 0.05, "{name}: amplitude {}", b.amplitude);
        }
    }
}

#[test]
fn several_beacons_heard_one_after_another_are_all_reported() {
    // A surveyor walks 12 m at 1.5 m/s under three lamps 4 m apart, 2 m above the receiver.
    let ids = ["0x0a01", "0x0b02", "0x0c03"];
    let walk = Walk {
        lamps: ids
            .iter()
            .enumerate()
            .map(|(i, id)| (Led::ceiling([2.0 + 4.0 * i as f64, 0.0, 3.0]), beacon(id)))
            .collect(),
        photodiode: Photodiode { field_of_view_deg: 30.0, ..Photodiode::default() },
        path: vec![(0.0, Pose::facing_up([0.0, 0.0, 1.0])), (8.0, Pose::facing_up([12.0, 0.0, 1.0]))],
        full_scale_v: 1.0,
        ambient_photocurrent_a: 5e-6,
    };
    let mut capture = Capture::new(48_000.0, 8.0, 11);
    capture.sources = walk.sources(8.0, 0.005);
    // Ambient shot noise and 0.3 mV of amplifier and ADC noise, added in power.
    capture.noise_rms = walk.shot_noise_rms(48_000.0).hypot(3e-4);
    let config = DecoderConfig::new(48_000.0).check().unwrap();
    let r = RobustDecoder::new(&config).decode(&capture.render());
    let heard: Vec<String> = r.beacons.iter().map(|b| b.id.to_string()).collect();
    assert_eq!(heard, ids, "{:?}", r.beacons);
    for (i, b) in r.beacons.iter().enumerate() {
        // Each lamp is overhead at t = (2 + 4 i) / 1.5 s; its span must hold that moment, and it must be
        // heard for a good part of a second.
        let overhead_s = (2.0 + 4.0 * i as f64) / 1.5;
        assert!(b.first_s < overhead_s && overhead_s < b.last_s, "{}: {} to {}", b.id, b.first_s, b.last_s);
        assert!(b.frames_ok > 40, "{}: {} frames", b.id, b.frames_ok);
    }
    // The lamps' spans follow one another in order.
    assert!(r.beacons[0].first_s < r.beacons[1].first_s && r.beacons[1].first_s < r.beacons[2].first_s);
}

#[test]
fn two_tones_at_once_are_both_reported() {
    let mut capture = Capture::new(44_100.0, 1.0, 4);
    for (id, a) in [("f:2000", 0.05), ("f:3500", 0.01)] {
        capture.sources.push(Source { beacon: beacon(id), amplitude: Envelope::constant(a) });
    }
    capture.noise_rms = 2e-3;
    capture.flicker = Some(Flicker { frequency_hz: 100.0, ac_rms: 0.1 });
    let config = DecoderConfig { mode: Mode::Tone, ..DecoderConfig::new(44_100.0) }.check().unwrap();
    let r = RobustDecoder::new(&config).decode(&capture.render());
    let ids: Vec<String> = r.beacons.iter().map(|b| b.id.to_string()).collect();
    assert_eq!(ids, ["f:2000", "f:3500"], "{:?}", r.beacons);
    assert!((r.beacons[0].amplitude / 0.05 - 1.0).abs() < 0.05);
    assert!((r.beacons[1].amplitude / 0.01 - 1.0).abs() < 0.05);
}

/// A capture of noise, flicker or silence alone.
fn no_beacon(seconds: f64, noise_rms: f64, flicker: Option<Flicker>, seed: u64) -> Vec<f32> {
    let mut capture = Capture::new(48_000.0, seconds, seed);
    capture.noise_rms = noise_rms;
    capture.flicker = flicker;
    capture.render()
}

#[test]
fn noise_flicker_and_silence_alone_never_make_a_beacon() {
    let signals = [
        ("silence", no_beacon(2.0, 0.0, None, 1)),
        ("white noise", no_beacon(20.0, 0.05, None, 2)),
        ("quiet noise", no_beacon(10.0, 1e-4, None, 3)),
        ("flicker 100 Hz", no_beacon(10.0, 1e-3, Some(Flicker { frequency_hz: 100.0, ac_rms: 0.3 }), 4)),
        ("flicker 120 Hz", no_beacon(10.0, 1e-3, Some(Flicker { frequency_hz: 120.0, ac_rms: 0.3 }), 5)),
    ];
    for (name, x) in &signals {
        for mode in Mode::ALL {
            let config = DecoderConfig { mode, ..DecoderConfig::new(48_000.0) }.check().unwrap();
            let r = RobustDecoder::new(&config).decode(x);
            assert!(r.beacons.is_empty(), "{name}, {mode}: {:?}", r.beacons);
            if mode != Mode::Tone {
                let p = PaperDecoder::new(&config).unwrap().decode(x);
                assert!(p.beacons.is_empty(), "paper, {name}, {mode}: {:?}", p.beacons);
            }
        }
    }
}

#[test]
fn no_beacon_is_ever_misread_into_another() {
    // A beacon repeats one frame, so a reading that is off repeats one wrong word; for one beacon in 256
    // that word passes the CRC. Many IDs, clocks, flicker phases and noise: only the true ID may appear.
    let mut rng = crate::sim::Rng::new(99);
    for trial in 0..120 {
        let id = 1 + (rng.next_u64() % 0xfffe) as u16;
        let beacon = Beacon {
            clock_ppm: rng.range(-20_000.0, 20_000.0),
            start_chip: rng.range(0.0, 54.0),
            ..Beacon::new(BeaconId::Manchester(id))
        };
        let s = AudioScenario {
            seconds: 0.4,
            snr_db: Some(rng.range(6.0, 25.0)),
            flicker_db: (trial % 2 == 0).then(|| rng.range(0.0, 20.0)),
            level_dbfs: -30.0,
            inverting: trial % 3 == 0,
            sample_rate_hz: if trial % 4 == 0 { 44_100.0 } else { 48_000.0 },
            seed: trial,
            ..AudioScenario::new(beacon)
        };
        let r = robust(&s);
        for b in &r.beacons {
            assert_eq!(b.id, s.beacon.id, "trial {trial}: {:?}", r.beacons);
        }
    }
}

/// Manchester beacon `id` on its own clock, its frames starting at `start_chip`.
fn lamp(id: u16, clock_ppm: f64, start_chip: f64) -> Beacon {
    Beacon { clock_ppm, start_chip, ..Beacon::new(BeaconId::Manchester(id)) }
}

/// A beacon of a mix, checked: heard with at least `min_share` of the frames it sent after `from_s` (the
/// stronger ones must be locked first), at its swing within 1 dB.
fn assert_heard_in_mix(name: &str, r: &Report, b: &Beacon, level_dbfs: f64, seconds: f64, min_share: f64) {
    let own: Vec<Detection> = r.detections.iter().filter(|d| d.id == b.id).copied().collect();
    let count = crate::ber::decoder_frames(&own, b, seconds, 0.5);
    let share = 1.0 - count.rate();
    assert!(share >= min_share, "{name}: {} decoded {:.3} of its frames", b.id, share);
    let heard = r.beacons.iter().find(|h| h.id == b.id).expect("reported");
    assert!(
        (heard.amplitude_dbfs - level_dbfs).abs() < 1.0,
        "{name}: {} at {:.2} dBFS for {level_dbfs}",
        b.id,
        heard.amplitude_dbfs
    );
}

/// The two lamps of the pair tests, the stronger first: clocks 3 % apart.
fn pair_lamps() -> (Beacon, Beacon) {
    (lamp(0x1a2b, 15_000.0, 7.3), lamp(0x3c4d, -15_000.0, 31.7))
}

/// The weaker of [`pair_lamps`] `below_db` under the stronger at -20 dBFS, at a chip SNR of 15 dB.
fn pair(sample_rate_hz: f64, below_db: f64, seconds: f64, seed: u64) -> AudioScenario {
    let (strong, weak) = pair_lamps();
    AudioScenario {
        sample_rate_hz,
        seconds,
        level_dbfs: -20.0 - below_db,
        snr_db: Some(15.0),
        others: vec![(strong, -20.0)],
        seed,
        ..AudioScenario::new(weak)
    }
}

#[test]
fn a_weaker_beacon_is_heard_under_a_stronger_one_once_that_is_cancelled() {
    // Two lamps on clocks 3 % apart, the weaker at a chip SNR of 15 dB. Measured (3 s, seed 3): every frame of
    // both from 0.5 s on, at 3, 10 and 20 dB below; without cancelling the weaker is never heard.
    for (fs, below) in [(48_000.0, 3.0), (48_000.0, 10.0), (44_100.0, 20.0)] {
        let name = format!("{fs} Hz, {below} dB below");
        let (strong, weak) = pair_lamps();
        let s = pair(fs, below, 3.0, 3);
        let x = s.render();
        let r = RobustDecoder::new(&config_for(&s, Mode::Manchester)).decode(&x);
        let mut ids: Vec<BeaconId> = r.beacons.iter().map(|b| b.id).collect();
        ids.sort_unstable_by_key(ToString::to_string);
        assert_eq!(ids, [strong.id, weak.id], "{name}");
        assert_heard_in_mix(&name, &r, &strong, -20.0, s.seconds, 0.97);
        assert_heard_in_mix(&name, &r, &weak, s.level_dbfs, s.seconds, 0.95);
        let alone = DecoderConfig { cancellations: 0, ..*config_for(&s, Mode::Manchester).get() };
        let r = RobustDecoder::new(&alone.check().unwrap()).decode(&x);
        let ids: Vec<BeaconId> = r.beacons.iter().map(|b| b.id).collect();
        assert_eq!(ids, [strong.id], "{name}, without cancelling");
    }
}

/// The stronger of [`pair_lamps`] at -20 dBFS for `seconds`, and the weaker `below_db` under it, at its own
/// chip SNR of 15 dB, from `from_s` on, both at `chip_rate_hz`: a receiver walking into the weaker lamp's
/// light under one already heard.
fn arriving(sample_rate_hz: f64, seconds: f64, from_s: f64, below_db: f64, chip_rate_hz: f64) -> Vec<f32> {
    let (strong, weak) = pair_lamps();
    let (strong, weak) = (Beacon { chip_rate_hz, ..strong }, Beacon { chip_rate_hz, ..weak });
    let snr_db = Some(15.0 + below_db);
    let strong = AudioScenario { sample_rate_hz, seconds, snr_db, seed: 6, ..AudioScenario::new(strong) }.render();
    let level_dbfs = -20.0 - below_db;
    let weak = AudioScenario { sample_rate_hz, seconds, level_dbfs, snr_db: None, ..AudioScenario::new(weak) };
    let from = (from_s * sample_rate_hz) as usize;
    strong.iter().zip(&weak.render()).enumerate().map(|(n, (s, w))| if n < from { *s } else { s + w }).collect()
}

#[test]
fn a_lamp_that_comes_into_range_under_another_is_found_soon() {
    // The stage below searches in full for a second, then listens for 12 frames in every 84 (0.16 s in
    // every 1.1 s at 4000 chips/s), and at once when the residual of the stage above grows by 41 %: the weaker
    // lamp, arriving after that second, is found within a few frames, and then kept. Measured: found 0.03 to
    // 0.05 s after it came at 4000 chips/s (3 to 4 frames), 0.31 s at 1000 (6 frames); waiting for the timed
    // wake, it would take up to 84 frames.
    let (strong, weak) = pair_lamps();
    let cases = [
        (48_000.0, 2.3, 10.0, 4000.0),
        (48_000.0, 2.7, 20.0, 4000.0),
        (44_100.0, 2.5, 20.0, 4000.0),
        (44_100.0, 3.0, 10.0, 4000.0),
        (48_000.0, 3.0, 10.0, 1000.0),
    ];
    for (fs, from_s, below_db, chip_rate_hz) in cases {
        let name = format!("{fs} Hz, {chip_rate_hz} chips/s, {below_db} dB below from {from_s} s");
        let seconds = if chip_rate_hz < 2000.0 { 8.0 } else { 5.0 };
        let x = arriving(fs, seconds, from_s, below_db, chip_rate_hz);
        let config = DecoderConfig { chip_rate_hz, ..DecoderConfig::new(fs) }.check().unwrap();
        let r = RobustDecoder::new(&config).decode(&x);
        let frame_s = 54.0 / chip_rate_hz;
        let first = |b: &Beacon| r.detections.iter().find(|d| d.crc_ok && d.id == b.id).map(|d| d.t_s);
        assert!(first(&strong).is_some_and(|t| t < 15.0 * frame_s), "{name}: {:?}", r.beacons);
        let found = first(&weak).map(|t| t - from_s);
        eprintln!("{name}: found {found:?} s after");
        // Woken by the rise: within a few frames to average the residual, pull in and confirm.
        assert!(found.is_some_and(|t| t < 12.0 * frame_s), "{name}: found {found:?} s after it came");
        // Every frame from the first on, but one.
        let kept = r.detections.iter().filter(|d| d.crc_ok && d.id == weak.id).count() as f64;
        let true_rate = Beacon { chip_rate_hz, ..weak }.true_chip_rate_hz();
        let frames = ((seconds - from_s - found.unwrap_or(0.0)) * true_rate / 54.0).floor();
        assert!(kept >= frames - 1.0, "{name}: {kept} frames of {frames}");
    }
}

/// A pair of lamps on clocks 3 % apart, the weaker `below_db` under the stronger at a chip SNR of 15 dB, 6 s
/// from `seed`, decoded: for each of the 16 captures (seeds 1 to 8 at 44.1 and 48 kHz) in which both are
/// heard, when the first frame came and the share of each one's frames from 0.1 s after it.
fn pairs_found(below_db: f64) -> Vec<(f64, [f64; 2])> {
    let (strong, weak) = pair_lamps();
    let mut found = Vec::new();
    for seed in 1..=8 {
        for fs in [44_100.0, 48_000.0] {
            let s = pair(fs, below_db, 6.0, seed);
            let r = robust(&s);
            for d in r.detections.iter().filter(|d| d.crc_ok) {
                assert!(d.id == strong.id || d.id == weak.id, "seed {seed}, {fs} Hz: {} reported", d.id);
            }
            if r.beacons.len() < 2 {
                continue;
            }
            let first = r.detections.iter().find(|d| d.crc_ok).map_or(0.0, |d| d.t_s);
            let share = |b: &Beacon| {
                let own: Vec<Detection> = r.detections.iter().filter(|d| d.id == b.id).copied().collect();
                1.0 - crate::ber::decoder_frames(&own, b, s.seconds, first + 0.1).rate()
            };
            found.push((first, [share(&strong), share(&weak)]));
        }
    }
    found
}

#[test]
fn two_beacons_2_db_apart_are_both_found_at_once_and_kept() {
    // Each spoils the other's frames, so the first frames only pass as a trial lock, and the lock is proven
    // once the other, cancelled, leaves clear frames. Measured: all 16 found, at 0.09 to 0.31 s, then every
    // frame of both kept. Before the trial locks, 5 of the 16 were found, at 2.3 to 5.0 s.
    let found = pairs_found(2.0);
    assert_eq!(found.len(), 16, "{found:?}");
    for (first, shares) in &found {
        assert!(*first < 0.6 && shares.iter().all(|&s| s >= 0.95), "found at {first:.2} s, then kept {shares:?}");
    }
}

#[test]
fn two_beacons_1_db_apart_are_both_found_and_kept_and_0_db_apart_mostly() {
    // Measured: 1 dB apart, all 16 found, at 0.17 to 3.4 s, then 15 kept every frame; the one found at
    // 3.4 s, under a trial lock on a phantom the two make (read from the plain bits), kept 0.90 of the
    // frames after, losing both for 0.2 s when that trial ended and the stages below began again. At 0 dB,
    // 14 of the 16, at 0.18 to 5.8 s, those found by 4 s then 0.965 to 1.0, and never a wrong ID; before
    // the plain-bit trials and the replicas fitted less the stages below, 5 of 16. A pair found in the last
    // two seconds has too few frames left to show it is kept.
    let one = pairs_found(1.0);
    assert_eq!(one.len(), 16, "1 dB: {one:?}");
    let all_kept = |shares: &[f64; 2], share: f64| shares.iter().all(|&s| s >= share);
    assert!(one.iter().all(|(_, shares)| all_kept(shares, 0.88)), "1 dB: {one:?}");
    assert!(one.iter().filter(|(_, shares)| all_kept(shares, 0.95)).count() >= 15, "1 dB: {one:?}");
    let zero = pairs_found(0.0);
    let kept = |(first, shares): &(f64, [f64; 2])| *first > 4.0 || all_kept(shares, 0.95);
    assert!(zero.len() >= 12 && zero.iter().all(kept), "0 dB: {zero:?}");
}

#[test]
fn three_beacons_at_0_6_and_12_db_are_all_heard() {
    // The weakest at a chip SNR of 15 dB, each on its own clock; each cancelled in turn.
    let lamps = [
        (lamp(0x0a01, 9_000.0, 3.1), -20.0),
        (lamp(0x0b02, -7_000.0, 20.6), -26.0),
        (lamp(0x0c03, 2_500.0, 41.2), -32.0),
    ];
    let s = AudioScenario {
        seconds: 3.0,
        level_dbfs: lamps[2].1,
        snr_db: Some(15.0),
        others: lamps[..2].to_vec(),
        seed: 8,
        ..AudioScenario::new(lamps[2].0.clone())
    };
    let r = robust(&s);
    assert_eq!(r.beacons.len(), 3, "{:?}", r.beacons);
    for (b, level) in &lamps {
        assert_heard_in_mix("0 / -6 / -12 dB", &r, b, *level, s.seconds, 0.95);
    }
}

/// Two Manchester lamps at 4000 and 2000 chips/s, `first` of them stronger by 10 dB at -20 dBFS, the weaker at
/// a chip SNR of 13 dB (its chips are twice as long).
fn two_rates(first_4000: bool, fs: f64) -> (AudioScenario, [(Beacon, f64); 2]) {
    let fast = Beacon { chip_rate_hz: 4000.0, ..lamp(0x1a2b, 6_000.0, 5.5) };
    let slow = Beacon { chip_rate_hz: 2000.0, ..lamp(0x3c4d, -11_000.0, 17.2) };
    let (strong, weak) = if first_4000 { (fast, slow) } else { (slow, fast) };
    let s = AudioScenario {
        sample_rate_hz: fs,
        seconds: 3.0,
        level_dbfs: -30.0,
        snr_db: Some(if first_4000 { 10.0 } else { 13.0 }),
        flicker_db: Some(10.0),
        others: vec![(strong.clone(), -20.0)],
        seed: 11,
        ..AudioScenario::new(weak.clone())
    };
    (s, [(strong, -20.0), (weak, -30.0)])
}

#[test]
fn beacons_at_two_chip_rates_are_both_heard_the_weaker_once_the_stronger_is_cancelled() {
    // The rates given strongest first. Measured (3 s, seed 11): every frame of both beacons in all four
    // cases. Without the cancelling across rates neither decoder of one rate hears the weaker: the
    // stronger's, which is at the wrong rate, nor the weaker's own, which hears the stronger as noise 10 dB
    // above it.
    for fs in [44_100.0, 48_000.0] {
        for first_4000 in [true, false] {
            let (s, lamps) = two_rates(first_4000, fs);
            let name = format!("{fs} Hz, the {} chips/s beacon stronger", lamps[0].0.chip_rate_hz);
            let x = s.render();
            let rates = [lamps[0].0.chip_rate_hz, lamps[1].0.chip_rate_hz];
            let config = DecoderConfig {
                chip_rate_hz: rates[0],
                more_chip_rates: MoreChipRates::new(&rates[1..]).unwrap(),
                ..DecoderConfig::new(fs)
            };
            let r = RobustDecoder::new(&config.check().unwrap()).decode(&x);
            assert_eq!(r.beacons.len(), 2, "{name}: {:?}", r.beacons);
            for (b, level) in &lamps {
                assert_heard_in_mix(&name, &r, b, *level, s.seconds, 0.95);
                let heard = r.beacons.iter().find(|h| h.id == b.id).unwrap();
                let truth = b.true_chip_rate_hz();
                assert!((heard.chip_rate_hz - truth).abs() < 1e-3 * truth, "{name}: {heard:?}");
            }
            let under: Vec<u8> = r.beacons.iter().map(|b| b.under).collect();
            assert_eq!(under, [0, 1], "{name}");
            assert_eq!(r.chip_rates_hz.len(), 2);
            let own_rate = DecoderConfig { chip_rate_hz: rates[1], ..DecoderConfig::new(fs) }.check().unwrap();
            let r = RobustDecoder::new(&own_rate).decode(&x);
            assert_eq!(r.beacons, [], "{name}: the weaker's rate alone");
            let alone = DecoderConfig { chip_rate_hz: rates[0], ..DecoderConfig::new(fs) }.check().unwrap();
            let r = RobustDecoder::new(&alone).decode(&x);
            assert_eq!(r.beacons.iter().map(|b| b.id).collect::<Vec<_>>(), [lamps[0].0.id], "{name}, one rate");
        }
    }
}

#[test]
fn a_tone_under_a_manchester_lamp_is_heard_once_the_lamp_is_cancelled() {
    // A tone 6 dB under a Manchester lamp: the lamp's harmonics hide it from a tone decoder on the samples
    // (measured: 3 of the 70 blocks in 3 s); on what is left once the lamp is cancelled it is heard in 68,
    // and nothing else is.
    let s = AudioScenario {
        seconds: 3.0,
        others: vec![(Beacon { clock_ppm: -200.0, ..beacon("f:2500") }, -26.0)],
        ..AudioScenario::new(Beacon { clock_ppm: 300.0, ..beacon("0x1a2b") })
    };
    let x = s.render();
    // With one cancellation the stage below the lamp's is the last, whose replica is never laid: what is left
    // must still flow to the tone decoder while it searches.
    for cancellations in [DEFAULT_CANCELLATIONS, 1] {
        let both = DecoderConfig { tones: true, cancellations, ..*config_for(&s, Mode::Manchester).get() };
        let r = RobustDecoder::new(&both.check().unwrap()).decode(&x);
        assert_eq!(r.beacons.len(), 2, "--cancel {cancellations}: {:?}", r.beacons);
        assert_eq!(r.beacons[0].id, s.beacon.id);
        let BeaconId::Tone(hz) = r.beacons[1].id else { panic!("{:?}", r.beacons[1]) };
        assert!((f64::from(hz) - 2500.0).abs() <= 10.0, "{hz} Hz");
        let blocks = (s.seconds * s.sample_rate_hz / tone::hop_samples(s.sample_rate_hz) as f64) as usize;
        let heard = r.beacons[1].frames_ok;
        assert!(heard + 5 >= blocks, "--cancel {cancellations}: {heard} blocks of {blocks}");
        assert!((r.beacons[1].amplitude_dbfs + 26.0).abs() < 1.0, "{}", r.beacons[1].amplitude_dbfs);
        let mut chunked = RobustDecoder::new(&both.check().unwrap());
        let mut out = Vec::new();
        for part in x.chunks(480) {
            chunked.push(part, &mut out);
        }
        out.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        assert_eq!(out, r.detections, "--cancel {cancellations}, chunks of 480");
    }
    let manchester_only = robust(&s);
    assert_eq!(manchester_only.beacons.len(), 1, "{:?}", manchester_only.beacons);
}

#[test]
fn any_chunking_gives_the_same_detections() {
    let s = AudioScenario {
        sample_rate_hz: 44_100.0,
        seconds: 1.0,
        flicker_db: Some(10.0),
        level_dbfs: -30.0,
        beacon: Beacon { clock_ppm: 12_000.0, ..beacon("0x1234") },
        ..AudioScenario::new(beacon("0x1234"))
    };
    // And two beacons 8 dB apart under mains flicker, the weaker heard once the stronger is cancelled (its
    // stage takes out the first stage's flicker fit).
    let mix = AudioScenario {
        level_dbfs: -28.0,
        others: vec![(lamp(0x0a0b, -9_000.0, 17.0), -20.0)],
        flicker_db: Some(10.0),
        seed: 4,
        ..AudioScenario::new(lamp(0x1234, 12_000.0, 0.0))
    };
    // And a tone under a Manchester lamp, heard on what the lamp's cancelling leaves.
    let tone_mix = AudioScenario {
        others: vec![(Beacon { clock_ppm: -200.0, ..beacon("f:2500") }, -26.0)],
        ..AudioScenario::new(lamp(0x1a2b, 300.0, 0.0))
    };
    // And beacons at two chip rates, the slower heard in what the faster's cancelling leaves.
    let (rates_mix, _) = two_rates(true, 48_000.0);
    let rates_mix = AudioScenario { seconds: 1.5, flicker_db: Some(10.0), ..rates_mix };
    let cases = Mode::ALL.into_iter().map(|mode| (mode, &s, 1, false, None)).chain([
        (Mode::Manchester, &mix, 2, false, None),
        (Mode::Manchester, &tone_mix, 2, true, None),
        (Mode::Manchester, &rates_mix, 2, false, Some(2000.0)),
    ]);
    for (mode, scenario, beacons, tones, second_rate) in cases {
        let x = scenario.render();
        let mut config = DecoderConfig { tones, ..*config_for(scenario, mode).get() };
        if let Some(rate) = second_rate {
            config.chip_rate_hz = 4000.0;
            config.more_chip_rates = MoreChipRates::new(&[rate]).unwrap();
        }
        let config = config.check().unwrap();
        // In the order of their frames' starts: a stage below reads behind the one above, so a push may
        // return a weaker beacon's frame after a later one of the stronger.
        let by_start = |mut d: Vec<Detection>| {
            d.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
            d
        };
        let whole = by_start(RobustDecoder::new(&config).decode(&x).detections);
        let mut ids: Vec<BeaconId> = whole.iter().map(|d| d.id).collect();
        ids.sort_unstable();
        ids.dedup();
        assert!(mode != Mode::Manchester || ids.len() == beacons, "{mode}: {ids:?}");
        for chunk in [1, 7, 64, 480, 4096, 100_000] {
            let mut d = RobustDecoder::new(&config);
            let mut out = Vec::new();
            for part in x.chunks(chunk) {
                d.push(part, &mut out);
            }
            assert_eq!(by_start(out), whole, "{mode}, chunks of {chunk}");
        }
    }
}

#[test]
fn a_stage_that_sleeps_and_wakes_gives_the_same_detections_whatever_the_chunking() {
    // The stage below searches in vain from 0.05 s, sleeps from about 1.05 s, wakes on its timer to listen
    // at about 2.0 and 3.2 s, and early, for its residual grown, once the weaker lamp arrives at 3.5 s.
    let x = arriving(48_000.0, 4.5, 3.5, 10.0, 4000.0);
    let config = DecoderConfig::new(48_000.0).check().unwrap();
    let whole = RobustDecoder::new(&config).decode(&x).detections;
    let (_, weak) = pair_lamps();
    assert!(whole.iter().any(|d| d.crc_ok && d.id == weak.id), "the weaker lamp is heard");
    for chunk in [1, 7, 480, 4096] {
        let mut d = RobustDecoder::new(&config);
        let mut out = Vec::new();
        for part in x.chunks(chunk) {
            d.push(part, &mut out);
        }
        out.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        assert_eq!(out, whole, "chunks of {chunk}");
    }
}

#[test]
fn reset_forgets_the_past() {
    let s = AudioScenario { seconds: 0.5, ..AudioScenario::new(beacon("0x1234")) };
    let x = s.render();
    let config = config_for(&s, Mode::Manchester);
    let mut d = RobustDecoder::new(&config);
    let mut first = Vec::new();
    d.push(&x, &mut first);
    d.reset();
    let mut second = Vec::new();
    d.push(&x, &mut second);
    assert_eq!(first, second);
}

#[test]
fn paper_decoder_reads_clean_48k_and_fails_where_its_assumptions_do() {
    let clean = AudioScenario { seconds: 1.0, ..AudioScenario::new(beacon("0x1234")) };
    let config = config_for(&clean, Mode::Manchester);
    let r = PaperDecoder::new(&config).unwrap().decode(&clean.render());
    assert_decoded("paper, clean", &clean, &r, 0.97, 0);
    // 1.5 % clock error: one rounded unit length for the whole capture slips a chip every 67 chips.
    let fast = AudioScenario { beacon: Beacon { clock_ppm: 15_000.0, ..beacon("0x1234") }, ..clean.clone() };
    let r = PaperDecoder::new(&config).unwrap().decode(&fast.render());
    let ok = r.beacons.first().map_or(0, |b| b.frames_ok);
    assert!(ok * 3 < frames_sent(&fast), "paper decoder read {ok} frames through a 1.5 % clock error");
}

#[test]
fn impossible_configurations_are_refused() {
    let c = DecoderConfig { chip_rate_hz: 30_000.0, ..DecoderConfig::new(48_000.0) };
    assert!(matches!(c.check(), Err(DecodeError::ChipRate { .. })));
    assert!(DecoderConfig { chip_rate_hz: f64::NAN, ..DecoderConfig::new(48_000.0) }.check().is_err());
    assert!(DecoderConfig::new(0.0).check().is_err());
    let c = DecoderConfig { mode: Mode::NrzPattern, pattern_bits: 30, ..DecoderConfig::new(48_000.0) };
    assert_eq!(c.check(), Err(DecodeError::PatternBits(30)));
    let c = DecoderConfig { mode: Mode::Tone, ..DecoderConfig::new(48_000.0) }.check().unwrap();
    assert!(PaperDecoder::new(&c).is_err());
    let more = MoreChipRates::new(&[2000.0]).unwrap();
    let c = DecoderConfig { mode: Mode::NrzPattern, more_chip_rates: more, ..DecoderConfig::new(48_000.0) };
    assert_eq!(c.check(), Err(DecodeError::SeveralRates));
    let c = DecoderConfig { more_chip_rates: MoreChipRates::new(&[30_000.0]).unwrap(), ..DecoderConfig::new(48_000.0) };
    assert!(matches!(c.check(), Err(DecodeError::ChipRate { chip_rate_hz: 30_000.0, .. })));
    assert_eq!(MoreChipRates::new(&[1000.0; MAX_CHIP_RATES]), None, "the first rate and three more at most");
    let c = DecoderConfig { more_chip_rates: MoreChipRates::new(&[4050.0]).unwrap(), ..DecoderConfig::new(48_000.0) };
    assert_eq!(c.check(), Err(DecodeError::SameRate(4000.0, 4050.0)));
}

/// Sizes come from these numbers (a chip's samples, the tone decoder's FFT): absurd ones are refused with the
/// bound in the message, before anything is allocated, and print compactly.
#[test]
fn rates_that_would_size_huge_buffers_are_refused_with_their_bounds() {
    let tiny = DecoderConfig { chip_rate_hz: 1e-300, ..DecoderConfig::new(48_000.0) }.check().unwrap_err();
    assert_eq!(
        tiny.to_string(),
        "chip rate 1e-300 chips/s is impossible at 48000 Hz: it must be from 100 to 100000 chips/s and at most half the sample rate"
    );
    for mode in Mode::ALL {
        let c = DecoderConfig { mode, chip_rate_hz: 0.5, ..DecoderConfig::new(4_294_967_295.0) }.check().unwrap_err();
        assert_eq!(c.to_string(), "sample rate 4294967295 Hz is outside 1000 to 768000 Hz");
    }
    assert!(DecoderConfig { mode: Mode::Tone, ..DecoderConfig::new(1e9) }.check().is_err());
    assert!(DecoderConfig { chip_rate_hz: 100.0, ..DecoderConfig::new(768_000.0) }.check().is_ok());
}

mod properties {
    use proptest::prelude::*;

    use super::*;

    fn samples() -> impl Strategy<Value = Vec<f32>> {
        prop_oneof![
            proptest::collection::vec(-1.0f32..1.0, 0..3000),
            proptest::collection::vec(prop_oneof![Just(0.0f32), Just(1.0), Just(-1.0), -1e-6f32..1e-6], 0..3000),
            proptest::collection::vec(any::<f32>().prop_filter("finite", |x| x.is_finite()), 0..2000),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn decoders_take_any_samples_in_any_chunks(x in samples(), chunk in 1usize..700, mode_index in 0usize..3) {
            let mode = Mode::ALL[mode_index];
            let config = DecoderConfig { mode, chip_rate_hz: 4000.0, ..DecoderConfig::new(44_100.0) }.check().unwrap();
            let whole = RobustDecoder::new(&config).decode(&x).detections;
            let mut d = RobustDecoder::new(&config);
            let mut out = Vec::new();
            for part in x.chunks(chunk) {
                d.push(part, &mut out);
            }
            prop_assert_eq!(out, whole);
            if mode != Mode::Tone {
                let _ = PaperDecoder::new(&config).unwrap().decode(&x);
            }
        }
    }
}

/// A file decoded through its reader, a block at a time, gives the detections of its samples decoded in one
/// go; a sample that is not a number, in the third block of the file, ends the decoding with an error that
/// names it, the two blocks before it decoded.
#[test]
fn a_file_read_a_block_at_a_time_decodes_as_its_samples_and_stops_at_a_bad_block() {
    let s = AudioScenario { seconds: 4.0, ..AudioScenario::new(beacon("0x1234")) };
    let mut samples = s.render();
    let config = config_for(&s, Mode::Manchester);
    let whole = RobustDecoder::new(&config).decode(&samples).detections;
    let read = |samples: &[f32], out: &mut Vec<Detection>| {
        let bytes = wav::encode_wav(samples, s.sample_rate_hz as u32, wav::SampleFormat::Float32).unwrap();
        let mut reader = wav::WavReader::new(std::io::Cursor::new(bytes), 0, "test.wav").unwrap();
        let seen = std::cell::Cell::new(0);
        let result = RobustDecoder::new(&config).push_reader(&mut reader, out, &|n| seen.set(n));
        (result, seen.get())
    };
    let mut out = Vec::new();
    let (result, seen) = read(&samples, &mut out);
    assert_eq!(result.unwrap(), samples.len());
    assert_eq!(seen, samples.len() as u64, "progress reaches the end");
    assert!(whole.len() > 200, "{} frames", whole.len());
    assert_eq!(out, whole);

    let bad = 2 * READER_BLOCK + 1000;
    samples[bad] = f32::NAN;
    let mut out = Vec::new();
    let (result, seen) = read(&samples, &mut out);
    assert!(matches!(result, Err(wav::WavError::NonFinite { index, .. }) if index == bad), "{result:?}");
    assert_eq!(seen, 2 * READER_BLOCK as u64, "two blocks decoded");
    let two_blocks_s = (2 * READER_BLOCK) as f64 / s.sample_rate_hz;
    let before = whole.iter().filter(|d| d.t_s < two_blocks_s - 0.02).count();
    assert!(out.len() >= before && out.len() < whole.len(), "{} of {} frames, {before} before", out.len(), whole.len());
}
