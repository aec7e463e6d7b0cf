//! `lumisurvey simulate audio`: a WAV of one beacon as the photodiode on a sound card would record it.
//! `lumisurvey simulate survey`: a surveyed room with lamps on its ceiling, and query points.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use super::args::number;
use lumisurvey_core::audio::CHIP_RATE_LIMITS_HZ;
use lumisurvey_core::audio::wav::{SampleFormat, WavRecorder};
use lumisurvey_core::frame::{BeaconId, CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, Mode};
use lumisurvey_core::sim::{AudioScenario, Beacon};
use lumisurvey_core::text::{Compact, Escaped};

#[derive(Debug, Subcommand)]
pub enum Simulate {
    /// A WAV of one beacon through the optical channel, photodiode and sound card.
    Audio(AudioArgs),
    /// A survey of a room with lamps on its ceiling (Lambertian channel, dB noise), and query points.
    Survey(SurveyArgs),
}

#[derive(Debug, Args)]
pub struct SurveyArgs {
    /// The survey to write (RON).
    #[arg(short = 'o', long = "output", value_name = "S.ron")]
    output: PathBuf,
    /// The room's width and depth, metres.
    #[arg(long, value_name = "WxH", default_value = "10x8")]
    room: String,
    /// Lamps on the ceiling, on the most nearly square grid.
    #[arg(long, value_name = "N", default_value_t = 6, value_parser = clap::value_parser!(u16).range(1..=10_000))]
    beacons: u16,
    /// Spacing of the surveyed grid, metres.
    #[arg(long, value_name = "G", default_value_t = 0.5, value_parser = number(0.01, 1000.0))]
    grid_m: f64,
    /// Standard deviation of the noise on each amplitude, dB.
    #[arg(long, value_name = "D", default_value_t = 2.0, value_parser = number(0.0, 30.0))]
    noise_db: f64,
    /// A beacon weaker than this at a point is not heard there, dBFS.
    #[arg(long, value_name = "DBFS", default_value_t = -70.0, allow_negative_numbers = true, value_parser = number(-200.0, 0.0))]
    detection_dbfs: f64,
    /// Also write query points at random places, with their true positions, as wide CSV.
    #[arg(long, value_name = "Q.csv")]
    queries: Option<PathBuf>,
    /// How many query points.
    #[arg(long, value_name = "N", default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    query_count: u32,
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
}

#[derive(Debug, Args)]
pub struct AudioArgs {
    /// The WAV file to write.
    #[arg(short = 'o', long = "output", value_name = "OUT.wav")]
    output: PathBuf,
    #[arg(long, value_name = "HZ", default_value_t = 48_000, value_parser = clap::value_parser!(u32).range(1000..=384_000))]
    sample_rate: u32,
    /// Nominal chip rate of manchester and nrz-pattern beacons, chips a second.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ, value_parser = number(CHIP_RATE_LIMITS_HZ.0, CHIP_RATE_LIMITS_HZ.1))]
    chip_rate: f64,
    /// manchester, nrz-pattern or tone; by default the mode of --id, else manchester.
    #[arg(long, value_name = "M")]
    mode: Option<Mode>,
    /// The beacon: 0x1234, p:0f3a9c55 or f:2500 (by default one of these, for the mode).
    #[arg(long, value_name = "ID")]
    id: Option<BeaconId>,
    /// Chip SNR of the matched filter, dB ((a/2)^2 x samples a chip / noise variance).
    #[arg(long, value_name = "DB", default_value_t = 30.0, allow_negative_numbers = true, value_parser = number(-30.0, 120.0))]
    snr_db: f64,
    /// The beacon's clock error, parts per million (20000 = 2 %).
    #[arg(long, value_name = "PPM", default_value_t = 0.0, allow_negative_numbers = true, value_parser = number(-200_000.0, 200_000.0))]
    clock_ppm: f64,
    /// Peak of a slow wander of the clock on top of --clock-ppm, parts per million.
    #[arg(long, value_name = "PPM", default_value_t = 0.0, value_parser = number(0.0, 200_000.0))]
    drift_ppm: f64,
    /// The microphone input's AC-coupling cutoff; 0 for a DC-coupled input.
    #[arg(long, value_name = "HZ", default_value_t = 10.0, value_parser = number(0.0, 1000.0))]
    hpf_hz: f64,
    /// Mains flicker of other lamps, dB above the beacon (AC power); none by default.
    #[arg(long, value_name = "DB", allow_negative_numbers = true, value_parser = number(-60.0, 60.0))]
    flicker_db: Option<f64>,
    /// Flicker frequency: 100 (50 Hz mains) or 120 (60 Hz mains).
    #[arg(long, value_name = "HZ", default_value_t = 100.0, value_parser = number(1.0, 1000.0))]
    flicker_hz: f64,
    /// The beacon's on-minus-off swing at the sound card, dB of full scale.
    #[arg(long, value_name = "DB", default_value_t = -20.0, allow_negative_numbers = true, value_parser = number(-120.0, 6.0))]
    level_dbfs: f64,
    /// An inverting amplifier: more light, lower sample.
    #[arg(long)]
    invert: bool,
    /// Write 32-bit float samples instead of 16-bit integers.
    #[arg(long)]
    float: bool,
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = number(0.01, 3600.0))]
    seconds: f64,
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
}

pub fn run(cmd: Simulate) -> anyhow::Result<()> {
    match cmd {
        Simulate::Audio(args) => audio(&args),
        Simulate::Survey(args) => survey(&args),
    }
}

fn default_id(mode: Mode) -> BeaconId {
    let written = match mode {
        Mode::Manchester => "0x1234",
        Mode::NrzPattern => "p:0f3a9c55",
        Mode::Tone => "f:2500",
    };
    written.parse().unwrap_or(BeaconId::Manchester(0x1234))
}

fn audio(args: &AudioArgs) -> anyhow::Result<()> {
    let id = match (args.mode, args.id) {
        (Some(mode), Some(id)) if id.mode() != mode => {
            bail!("--id {id} is a {} beacon, but --mode says {mode}", id.mode())
        }
        (_, Some(id)) => id,
        (mode, None) => default_id(mode.unwrap_or_default()),
    };
    let fs = f64::from(args.sample_rate);
    let rate = match id {
        BeaconId::Tone(hz) => 2.0 * f64::from(hz),
        _ => args.chip_rate,
    };
    if rate > fs / 2.0 {
        bail!(
            "a chip rate of {} chips/s is impossible at {fs} Hz: it must be at most half the sample rate",
            Compact(rate)
        );
    }
    if id.mode() != Mode::Tone && !(CHIP_RATE_RANGE_HZ.0..=CHIP_RATE_RANGE_HZ.1).contains(&args.chip_rate) {
        note!("--chip-rate {} is outside the 1000 to 8000 chips/s beacons use", Compact(args.chip_rate));
    }
    if args.clock_ppm.abs() + args.drift_ppm > 200_000.0 {
        bail!("--clock-ppm and --drift-ppm together reach more than 200000 ppm (20 %) from the chip rate");
    }
    if args.hpf_hz >= fs / 2.0 {
        bail!("--hpf-hz {} must be below half the sample rate", Compact(args.hpf_hz));
    }
    let beacon = Beacon {
        chip_rate_hz: args.chip_rate,
        clock_ppm: args.clock_ppm,
        drift_ppm: args.drift_ppm,
        ..Beacon::new(id)
    };
    let scenario = AudioScenario {
        sample_rate_hz: fs,
        seconds: args.seconds,
        level_dbfs: args.level_dbfs,
        snr_db: Some(args.snr_db),
        flicker_db: args.flicker_db,
        flicker_hz: args.flicker_hz,
        high_pass_hz: (args.hpf_hz > 0.0).then_some(args.hpf_hz),
        inverting: args.invert,
        seed: args.seed,
        ..AudioScenario::new(beacon)
    };
    // Rendered and written a block at a time: an hour at 384 kHz needs no more memory than a second.
    let capture = scenario.capture();
    let total = capture.samples();
    let format = if args.float { SampleFormat::Float32 } else { SampleFormat::Int(16) };
    let bytes = total as f64 * if args.float { 4.0 } else { 2.0 };
    if bytes > f64::from(u32::MAX) - 36.0 {
        bail!(
            "{} s at {} Hz in {format} samples is {:.1} GB, more than a WAV file holds (4 GiB): fewer --seconds",
            args.seconds,
            args.sample_rate,
            bytes / 1e9
        );
    }
    let mut out =
        WavRecorder::create_as(&args.output, args.sample_rate, format).context("writing the simulated capture")?;
    let mut renderer = capture.renderer();
    let mut block = vec![0.0f32; 1 << 16];
    let mut written = 0;
    while written < total {
        let n = block.len().min(total - written);
        renderer.fill(&mut block[..n]);
        out.write(&block[..n]).context("writing the simulated capture")?;
        written += n;
    }
    out.finish().context("writing the simulated capture")?;
    note!(
        "wrote {}: {total} samples at {} Hz ({} s), beacon {id}, {format}",
        args.output.display(),
        args.sample_rate,
        args.seconds
    );
    Ok(())
}

/// The most grid points `simulate survey` makes: a million fingerprints, a campus.
const MAX_SURVEY_POINTS: f64 = 2e6;
/// The most point-beacon pairs it computes (a few seconds' work, and what memory holds).
const MAX_SURVEY_PAIRS: f64 = 5e7;

fn survey(args: &SurveyArgs) -> anyhow::Result<()> {
    use lumisurvey_core::sim::SurveyScene;
    let Some((w, h)) =
        args.room.split_once(['x', 'X']).and_then(|(w, h)| Some((w.parse::<f64>().ok()?, h.parse::<f64>().ok()?)))
    else {
        bail!("--room {:?} is not WIDTHxDEPTH in metres, as 10x8", args.room);
    };
    if !(w.is_finite() && h.is_finite() && (1.0..=10_000.0).contains(&w) && (1.0..=10_000.0).contains(&h)) {
        bail!("--room {}: both sides must be from 1 m to 10 km", Escaped(&args.room));
    }
    if args.grid_m > w.min(h) {
        bail!(
            "--grid-m {} is wider than the room's {} m side: no point would lie inside it",
            Compact(args.grid_m),
            w.min(h)
        );
    }
    let points = (w / args.grid_m).floor() * (h / args.grid_m).floor();
    if points > MAX_SURVEY_POINTS {
        bail!(
            "--grid-m {} gives {} points over a {w} x {h} m room; at most {MAX_SURVEY_POINTS} are simulated",
            Compact(args.grid_m),
            Compact(points)
        );
    }
    let work = points.max(f64::from(args.query_count)) * f64::from(args.beacons);
    if work > MAX_SURVEY_PAIRS {
        bail!(
            "{} points (or queries) x {} beacons is {} pairs to simulate; at most {} are (a larger --grid-m or fewer --beacons)",
            Compact(points.max(f64::from(args.query_count))),
            args.beacons,
            Compact(work),
            Compact(MAX_SURVEY_PAIRS)
        );
    }
    let scene = SurveyScene {
        width_m: w,
        depth_m: h,
        beacons: usize::from(args.beacons),
        grid_m: args.grid_m,
        noise_db: args.noise_db,
        detection_dbfs: args.detection_dbfs,
        seed: args.seed,
        ..SurveyScene::default()
    };
    let survey = scene.survey();
    lumisurvey_core::survey::save(&args.output, &survey)?;
    note!(
        "wrote {}: {} fingerprints, {} beacons, a {w} x {h} m room",
        args.output.display(),
        survey.fingerprints.len(),
        survey.beacons.len()
    );
    if let Some(path) = &args.queries {
        let queries = scene.queries(args.query_count as usize);
        let ids: Vec<BeaconId> = survey.beacons.iter().map(|b| b.id).collect();
        let mut text = String::from("x_m,y_m,z_m");
        for id in &ids {
            text.push_str(&format!(",{id}"));
        }
        text.push('\n');
        for q in &queries {
            let (x, y, z) = q.position_m;
            text.push_str(&format!("{x},{y},{z}"));
            for id in &ids {
                text.push(',');
                if let Some((_, a)) = q.heard.iter().find(|(h, _)| h == id) {
                    text.push_str(&format!("{a}"));
                }
            }
            text.push('\n');
        }
        crate::files::write_atomically(path, text.as_bytes())?;
        note!("wrote {}: {} queries with their true positions", path.display(), queries.len());
    }
    Ok(())
}
