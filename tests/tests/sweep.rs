//! The frame error rate sweeps: the paper's decoder, the production decoder and the genie-aided bound against
//! chip SNR, in two conditions; the production decoder at 20 dB in every FRAME.md condition; and a weaker
//! beacon under a stronger one against how far below it is, with the depth the stronger is cancelled to.
//! Heavy, so ignored by default: `make sweep` runs them in release and writes `docs/fer_sweep.{csv,png,txt}`,
//! `docs/fer_at_20db.csv` and `docs/sic_sweep.{csv,png,txt}`.

use std::fmt::Write as _;

use lumisurvey_core::audio::{DecoderConfig, ManchesterDecoder, PaperDecoder, RobustDecoder};
use lumisurvey_core::ber::{FrameCount, decoder_frames, genie_frames, snr_at_rate};
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::sim::{AudioScenario, Beacon, frame_md_conditions};
use lumisurvey_tests::workspace_root;
use plotters::prelude::*;

const SECONDS_A_POINT: f64 = 40.0;
const DECODERS: [&str; 3] = ["paper", "robust", "genie"];

struct Condition {
    name: &'static str,
    sample_rate_hz: f64,
    clock_ppm: f64,
    high_pass_hz: f64,
}

const CONDITIONS: [Condition; 2] = [
    Condition { name: "48 kHz", sample_rate_hz: 48_000.0, clock_ppm: 0.0, high_pass_hz: 10.0 },
    Condition {
        name: "44.1 kHz, +1.5 % clock, 30 Hz high-pass",
        sample_rate_hz: 44_100.0,
        clock_ppm: 15_000.0,
        high_pass_hz: 30.0,
    },
];

fn scenario(c: &Condition, snr_db: f64, seed: u64) -> AudioScenario {
    let beacon = Beacon { clock_ppm: c.clock_ppm, ..Beacon::new(BeaconId::Manchester(0x1234)) };
    AudioScenario {
        sample_rate_hz: c.sample_rate_hz,
        seconds: SECONDS_A_POINT,
        snr_db: Some(snr_db),
        high_pass_hz: Some(c.high_pass_hz),
        seed,
        ..AudioScenario::new(beacon)
    }
}

/// Frame counts of the three decoders on one scenario.
fn measure(s: &AudioScenario) -> [FrameCount; 3] {
    let x = s.render();
    let config = DecoderConfig::new(s.sample_rate_hz).check().expect("a valid config");
    let robust = RobustDecoder::new(&config).decode(&x);
    let paper = PaperDecoder::new(&config).expect("manchester").decode(&x);
    [
        decoder_frames(&paper.detections, &s.beacon, s.seconds, 0.0),
        decoder_frames(&robust.detections, &s.beacon, s.seconds, 0.0),
        genie_frames(&x, s.sample_rate_hz, &s.beacon, false),
    ]
}

#[test]
#[ignore = "heavy: run by `make sweep`"]
fn frame_error_rate_sweep() {
    let snrs: Vec<f64> = (0..=30).map(|i| f64::from(i) * 0.5).collect();
    let mut csv = String::from("condition,snr_db,decoder,frames,errors,fer\n");
    let mut curves: Vec<Vec<Vec<(f64, f64)>>> = Vec::new();
    let mut summary = String::new();
    for (ci, c) in CONDITIONS.iter().enumerate() {
        let mut per_decoder = vec![Vec::new(); 3];
        for (si, &snr) in snrs.iter().enumerate() {
            let counts = measure(&scenario(c, snr, 1000 * ci as u64 + si as u64));
            for (d, count) in counts.iter().enumerate() {
                writeln!(
                    csv,
                    "\"{}\",{snr},{},{},{},{:.6}",
                    c.name,
                    DECODERS[d],
                    count.sent,
                    count.errors,
                    count.rate()
                )
                .unwrap();
                per_decoder[d].push((snr, count.rate()));
            }
        }
        let at = |d: usize| snr_at_rate(&per_decoder[d], 1e-2);
        let (robust, genie) = (at(1), at(2));
        let db = |v: Option<f64>| v.map_or_else(|| "not reached".to_owned(), |v| format!("{v:.2} dB"));
        writeln!(
            summary,
            "{}: FER 1e-2 at paper {}, robust {}, genie {}; robust - genie = {}",
            c.name,
            db(at(0)),
            db(robust),
            db(genie),
            db(robust.zip(genie).map(|(r, g)| r - g)),
        )
        .unwrap();
        let gap = robust.zip(genie).map(|(r, g)| r - g);
        assert!(gap.is_some_and(|g| g <= 1.5), "{}: the production decoder is {gap:?} dB from the bound", c.name);
        curves.push(per_decoder);
    }
    let docs = workspace_root().join("docs");
    std::fs::write(docs.join("fer_sweep.csv"), &csv).expect("docs/fer_sweep.csv");
    std::fs::write(docs.join("fer_sweep.txt"), &summary).expect("docs/fer_sweep.txt");
    plot(&curves, &docs.join("fer_sweep.png"));
    print!("{summary}");
}

fn plot(curves: &[Vec<Vec<(f64, f64)>>], path: &std::path::Path) {
    lumisurvey_tests::register_plot_font();
    let root = BitMapBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE).expect("draw");
    let panels = root.split_evenly((1, 2));
    let colours = [RED, BLUE, BLACK];
    for ((panel, condition), per_decoder) in panels.iter().zip(&CONDITIONS).zip(curves) {
        let mut chart = ChartBuilder::on(panel)
            .caption(condition.name, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0f64..15.0, (1e-4f64..1.0).log_scale())
            .expect("chart");
        chart
            .configure_mesh()
            .x_desc("chip SNR, dB")
            .y_desc("frame error rate")
            .label_style(("sans-serif", 14))
            .draw()
            .expect("mesh");
        for ((d, curve), colour) in per_decoder.iter().enumerate().zip(colours) {
            let points: Vec<(f64, f64)> = curve.iter().map(|&(s, f)| (s, f.max(1e-4))).collect();
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .expect("series")
                .label(DECODERS[d])
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
        legend(&mut chart);
    }
    root.present().expect("the PNG written");
}

/// A chart's legend, as every sweep's plot draws it.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(chart: &mut ChartContext<'a, DB, CT>) {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .expect("legend");
}

#[test]
#[ignore = "heavy: run by `make sweep`"]
fn no_frame_errors_at_20_db_in_any_condition() {
    let beacon = Beacon::new(BeaconId::Manchester(0xbeef));
    let cases = frame_md_conditions(&beacon).into_iter().map(|(name, s)| (name, AudioScenario { seconds: 20.0, ..s }));
    let mut csv = String::from("condition,frames,errors_after_lock,first_frame_s\n");
    let mut failures = Vec::new();
    for (name, s) in cases {
        let x = s.render();
        let config = DecoderConfig::new(s.sample_rate_hz).check().expect("a valid config");
        let r = RobustDecoder::new(&config).decode(&x);
        let first = r.detections.first().map_or(f64::INFINITY, |d| d.t_s);
        let count = decoder_frames(&r.detections, &s.beacon, s.seconds, first);
        writeln!(csv, "\"{name}\",{},{},{first:.4}", count.sent, count.errors).unwrap();
        if count.errors > 0 || first > 0.1 {
            failures.push(format!("{name}: {} errors of {}, first frame at {first} s", count.errors, count.sent));
        }
    }
    std::fs::write(workspace_root().join("docs/fer_at_20db.csv"), &csv).expect("docs/fer_at_20db.csv");
    print!("{csv}");
    assert!(failures.is_empty(), "{failures:?}");
}

/// The two-beacon sweep's conditions: the sample rate and the stronger's and the weaker's clock offsets.
const MIX_CONDITIONS: [(&str, f64, f64, f64); 2] = [
    ("48 kHz, clocks +1.5 % / -1.5 %", 48_000.0, 15_000.0, -15_000.0),
    ("44.1 kHz, clocks -1.5 % / +1.5 %", 44_100.0, -15_000.0, 15_000.0),
];
const MIX_SECONDS: f64 = 10.0;
const MIX_SNRS: [f64; 2] = [15.0, 20.0];

/// The weaker beacon (the scenario's, its chip SNR setting the noise) `below_db` under the stronger at
/// -20 dBFS, each frame phase drawn from `seed`.
fn mix(condition: usize, snr_db: f64, below_db: f64, seed: u64) -> AudioScenario {
    let (_, fs, strong_ppm, weak_ppm) = MIX_CONDITIONS[condition];
    let phase = |k: u64| (seed.wrapping_mul(2_654_435_761).wrapping_add(k) % 5_400) as f64 / 100.0;
    let strong = Beacon { clock_ppm: strong_ppm, start_chip: phase(1), ..Beacon::new(BeaconId::Manchester(0x1a2b)) };
    let weak = Beacon { clock_ppm: weak_ppm, start_chip: phase(2), ..Beacon::new(BeaconId::Manchester(0x3c4d)) };
    AudioScenario {
        sample_rate_hz: fs,
        seconds: MIX_SECONDS,
        level_dbfs: -20.0 - below_db,
        snr_db: Some(snr_db),
        others: vec![(strong, -20.0)],
        seed,
        ..AudioScenario::new(weak)
    }
}

/// How deep the first stage cancels the stronger beacon: the power of what is left of it in the residual,
/// dB below its own, both integrated over chip-long windows (what the stage below reads) less their mean over
/// a frame, from 0.5 s on.
fn cancellation_depth_db(s: &AudioScenario) -> f64 {
    let mut capture = s.capture();
    capture.adc_bits = None;
    let sum = capture.render();
    let mut weak = capture.clone();
    weak.sources.truncate(1);
    let weak = weak.render();
    let mut strong = capture.clone();
    strong.sources.remove(0);
    strong.noise_rms = 0.0;
    let strong = strong.render();
    let mut decoder = ManchesterDecoder::new(s.sample_rate_hz, 4000.0);
    let (mut out, mut residual) = (Vec::new(), Vec::new());
    decoder.push_residual(&sum, &mut out, &mut residual, 1);
    let left: Vec<f64> = residual.iter().zip(&weak).map(|(r, w)| f64::from(r - w)).collect();
    let own: Vec<f64> = strong.iter().map(|&a| f64::from(a)).collect();
    let spc = (s.sample_rate_hz / 4000.0).round() as usize;
    let frame = 54 * spc;
    let chip_power = |x: &[f64]| {
        let mut integral = vec![0.0; x.len() + 1];
        for (n, v) in x.iter().enumerate() {
            integral[n + 1] = integral[n] + v;
        }
        let from = (0.5 * s.sample_rate_hz) as usize;
        let mut power = 0.0;
        for n in (from..x.len() - frame).step_by(3) {
            let box_sum = integral[n + spc] - integral[n];
            let mean = (integral[n + frame / 2 + spc / 2] - integral[n + spc / 2 - frame / 2]) / frame as f64;
            power += (box_sum - mean * spc as f64).powi(2);
        }
        power
    };
    10.0 * (chip_power(&left) / chip_power(&own)).log10()
}

#[test]
#[ignore = "heavy: run by `make sweep`"]
fn second_beacon_sweep() {
    let belows: Vec<f64> = (0..=25).map(f64::from).collect();
    let mut csv = String::from(
        "condition,snr_db,below_db,frames,errors,fer,first_frame_s,level_error_db,strong_fer,cancellation_depth_db\n",
    );
    let mut summary = String::new();
    let mut failures = Vec::new();
    let mut curves = Vec::new();
    for (ci, (name, fs, _, _)) in MIX_CONDITIONS.iter().enumerate() {
        let mut per_snr = Vec::new();
        for (si, &snr) in MIX_SNRS.iter().enumerate() {
            let mut curve = Vec::new();
            for (bi, &below) in belows.iter().enumerate() {
                let s = mix(ci, snr, below, 10_000 * ci as u64 + 100 * si as u64 + bi as u64);
                let config = DecoderConfig::new(*fs).check().expect("a valid config");
                let r = RobustDecoder::new(&config).decode(&s.render());
                let strong = &s.others[0].0;
                let only = |b: &Beacon| r.detections.iter().filter(|d| d.id == b.id).copied().collect::<Vec<_>>();
                let weak = decoder_frames(&only(&s.beacon), &s.beacon, s.seconds, 0.0);
                let strong_count = decoder_frames(&only(strong), strong, s.seconds, 0.0);
                let wrong =
                    r.detections.iter().filter(|d| d.crc_ok && d.id != s.beacon.id && d.id != strong.id).count();
                let first = only(&s.beacon).iter().find(|d| d.crc_ok).map_or(f64::NAN, |d| d.t_s);
                let level = r.beacons.iter().find(|b| b.id == s.beacon.id).map_or(f64::NAN, |b| b.amplitude_dbfs);
                let level_error = level - s.level_dbfs;
                let depth = cancellation_depth_db(&s);
                writeln!(
                    csv,
                    "\"{name}\",{snr},{below},{},{},{:.6},{first:.3},{level_error:.2},{:.6},{depth:.1}",
                    weak.sent,
                    weak.errors,
                    weak.rate(),
                    strong_count.rate()
                )
                .unwrap();
                curve.push((below, weak.rate(), depth));
                if wrong > 0 {
                    failures.push(format!("{name}, {snr} dB, {below} dB below: {wrong} wrong IDs"));
                }
                if (3.0..=20.0).contains(&below) && !(weak.rate() <= 0.05 && level_error.abs() <= 1.0) {
                    failures.push(format!(
                        "{name}, {snr} dB, {below} dB below: FER {:.3}, level off by {level_error:.2} dB",
                        weak.rate()
                    ));
                }
            }
            let worst = curve.iter().filter(|c| (3.0..=20.0).contains(&c.0)).map(|c| c.1).fold(0.0, f64::max);
            // The depth where there was something to cancel: where the two were told apart.
            let depths: Vec<f64> = curve.iter().filter(|c| c.1 < 0.5).map(|c| c.2).collect();
            let (shallowest, deepest) =
                (depths.iter().copied().fold(f64::MIN, f64::max), depths.iter().copied().fold(f64::MAX, f64::min));
            writeln!(
                summary,
                "{name}, weaker at chip SNR {snr} dB: worst FER from 3 to 20 dB below {worst:.3}; cancellation depth {deepest:.1} to {shallowest:.1} dB where it decodes"
            )
            .unwrap();
            per_snr.push(curve);
        }
        curves.push(per_snr);
    }
    let three = three_beacons();
    summary.push_str(&three);
    let docs = workspace_root().join("docs");
    std::fs::write(docs.join("sic_sweep.csv"), &csv).expect("docs/sic_sweep.csv");
    std::fs::write(docs.join("sic_sweep.txt"), &summary).expect("docs/sic_sweep.txt");
    plot_mix(&curves, &docs.join("sic_sweep.png"));
    print!("{summary}");
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Three beacons at 0 / -6 / -12 dB, the weakest at a chip SNR of 15 dB, 10 s: each one's frames decoded
/// and level error, as a line of the summary; asserts all are heard at 95 % within 1 dB.
fn three_beacons() -> String {
    let lamp = |id: u16, ppm: f64, phase: f64| Beacon {
        clock_ppm: ppm,
        start_chip: phase,
        ..Beacon::new(BeaconId::Manchester(id))
    };
    let lamps = [
        (lamp(0x0a01, 9_000.0, 3.1), -20.0),
        (lamp(0x0b02, -7_000.0, 20.6), -26.0),
        (lamp(0x0c03, 2_500.0, 41.2), -32.0),
    ];
    let s = AudioScenario {
        seconds: MIX_SECONDS,
        level_dbfs: lamps[2].1,
        snr_db: Some(15.0),
        others: lamps[..2].to_vec(),
        seed: 8,
        ..AudioScenario::new(lamps[2].0.clone())
    };
    let config = DecoderConfig::new(s.sample_rate_hz).check().expect("a valid config");
    let r = RobustDecoder::new(&config).decode(&s.render());
    let mut line = String::from("three beacons at 0 / -6 / -12 dB (48 kHz, the weakest at 15 dB):");
    for (b, level) in &lamps {
        let own: Vec<_> = r.detections.iter().filter(|d| d.id == b.id).copied().collect();
        let count = decoder_frames(&own, b, s.seconds, 0.0);
        let heard = r.beacons.iter().find(|h| h.id == b.id).map_or(f64::NAN, |h| h.amplitude_dbfs);
        write!(line, " {} {:.3} of frames, level {:+.2} dB;", b.id, 1.0 - count.rate(), heard - level)
            .expect("a String takes text");
        assert!(count.rate() <= 0.05 && (heard - level).abs() <= 1.0, "{line}");
    }
    line.push('\n');
    line
}

/// `(dB below, frame error rate, cancellation depth)` at each level of one condition and chip SNR.
type MixCurve = Vec<(f64, f64, f64)>;

/// The weaker beacon's frame error rate (top) and the cancellation depth (bottom) against its level below
/// the stronger, a panel per condition, a line per chip SNR.
fn plot_mix(curves: &[Vec<MixCurve>], path: &std::path::Path) {
    lumisurvey_tests::register_plot_font();
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE).expect("draw");
    let panels = root.split_evenly((2, 2));
    let colours = [RED, BLUE];
    for (ci, ((name, ..), per_snr)) in MIX_CONDITIONS.iter().zip(curves).enumerate() {
        let mut fer = ChartBuilder::on(&panels[ci])
            .caption(*name, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0f64..25.0, (1e-3f64..1.0).log_scale())
            .expect("chart");
        fer.configure_mesh()
            .x_desc("weaker beacon below the stronger, dB")
            .y_desc("weaker beacon's frame error rate")
            .label_style(("sans-serif", 14))
            .draw()
            .expect("mesh");
        let mut depth = ChartBuilder::on(&panels[2 + ci])
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0f64..25.0, -50.0f64..0.0)
            .expect("chart");
        depth
            .configure_mesh()
            .x_desc("weaker beacon below the stronger, dB")
            .y_desc("cancellation depth, dB")
            .label_style(("sans-serif", 14))
            .draw()
            .expect("mesh");
        for ((curve, snr), colour) in per_snr.iter().zip(MIX_SNRS).zip(colours) {
            let label = format!("weaker at chip SNR {snr} dB");
            let points: Vec<(f64, f64)> = curve.iter().map(|&(b, f, _)| (b, f.max(1e-3))).collect();
            fer.draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .expect("series")
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
            let points: Vec<(f64, f64)> = curve.iter().map(|&(b, _, d)| (b, d.max(-50.0))).collect();
            depth
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                .expect("series")
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
        legend(&mut fer);
    }
    root.present().expect("the PNG written");
}
