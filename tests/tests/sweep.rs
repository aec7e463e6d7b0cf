//! The frame error rate sweep: the paper's decoder, the production decoder and the genie-aided bound against
//! chip SNR, in two conditions, and the production decoder at 20 dB in every FRAME.md condition. Heavy, so
//! ignored by default: `make sweep` runs it in release and writes `docs/fer_sweep.csv`,
//! `docs/fer_sweep.png` and `docs/fer_at_20db.csv`.

use std::fmt::Write as _;

use lumisurvey_core::audio::{DecoderConfig, PaperDecoder, RobustDecoder};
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
                writeln!(csv, "{},{snr},{},{},{},{:.6}", c.name, DECODERS[d], count.sent, count.errors, count.rate())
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
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .expect("legend");
    }
    root.present().expect("the PNG written");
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
        writeln!(csv, "{name},{},{},{first:.4}", count.sent, count.errors).unwrap();
        if count.errors > 0 || first > 0.1 {
            failures.push(format!("{name}: {} errors of {}, first frame at {first} s", count.errors, count.sent));
        }
    }
    std::fs::write(workspace_root().join("docs/fer_at_20db.csv"), &csv).expect("docs/fer_at_20db.csv");
    print!("{csv}");
    assert!(failures.is_empty(), "{failures:?}");
}
