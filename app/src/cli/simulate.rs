//! `lumisurvey simulate audio`: a WAV of one beacon as the photodiode on a sound card would record it.
//! `lumisurvey simulate survey`: a surveyed room with lamps on its ceiling, and query points.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use lumisurvey_core::audio::wav::{SampleFormat, write_wav};
use lumisurvey_core::frame::{BeaconId, CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, Mode};
use lumisurvey_core::sim::{AudioScenario, Beacon};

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
    #[arg(long, value_name = "N", default_value_t = 6)]
    beacons: usize,
    /// Spacing of the surveyed grid, metres.
    #[arg(long, value_name = "G", default_value_t = 0.5)]
    grid_m: f64,
    /// Standard deviation of the noise on each amplitude, dB.
    #[arg(long, value_name = "D", default_value_t = 2.0)]
    noise_db: f64,
    /// A beacon weaker than this at a point is not heard there, dBFS.
    #[arg(long, value_name = "DBFS", default_value_t = -70.0, allow_negative_numbers = true)]
    detection_dbfs: f64,
    /// Also write query points at random places, with their true positions, as wide CSV.
    #[arg(long, value_name = "Q.csv")]
    queries: Option<PathBuf>,
    /// How many query points.
    #[arg(long, value_name = "N", default_value_t = 200)]
    query_count: usize,
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
}

#[derive(Debug, Args)]
pub struct AudioArgs {
    /// The WAV file to write.
    #[arg(short = 'o', long = "output", value_name = "OUT.wav")]
    output: PathBuf,
    #[arg(long, value_name = "HZ", default_value_t = 48_000)]
    sample_rate: u32,
    /// Nominal chip rate of manchester and nrz-pattern beacons, chips a second.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ)]
    chip_rate: f64,
    /// manchester, nrz-pattern or tone; by default the mode of --id, else manchester.
    #[arg(long, value_name = "M")]
    mode: Option<Mode>,
    /// The beacon: 0x1234, p:0f3a9c55 or f:2500 (by default one of these, for the mode).
    #[arg(long, value_name = "ID")]
    id: Option<BeaconId>,
    /// Chip SNR of the matched filter, dB ((a/2)^2 x samples a chip / noise variance).
    #[arg(long, value_name = "DB", default_value_t = 30.0)]
    snr_db: f64,
    /// The beacon's clock error, parts per million (20000 = 2 %).
    #[arg(long, value_name = "PPM", default_value_t = 0.0, allow_negative_numbers = true)]
    clock_ppm: f64,
    /// Peak of a slow wander of the clock on top of --clock-ppm, parts per million.
    #[arg(long, value_name = "PPM", default_value_t = 0.0)]
    drift_ppm: f64,
    /// The microphone input's AC-coupling cutoff; 0 for a DC-coupled input.
    #[arg(long, value_name = "HZ", default_value_t = 10.0)]
    hpf_hz: f64,
    /// Mains flicker of other lamps, dB above the beacon (AC power); none by default.
    #[arg(long, value_name = "DB", allow_negative_numbers = true)]
    flicker_db: Option<f64>,
    /// Flicker frequency: 100 (50 Hz mains) or 120 (60 Hz mains).
    #[arg(long, value_name = "HZ", default_value_t = 100.0)]
    flicker_hz: f64,
    /// The beacon's on-minus-off swing at the sound card, dB of full scale.
    #[arg(long, value_name = "DB", default_value_t = -20.0, allow_negative_numbers = true)]
    level_dbfs: f64,
    /// An inverting amplifier: more light, lower sample.
    #[arg(long)]
    invert: bool,
    /// Write 32-bit float samples instead of 16-bit integers.
    #[arg(long)]
    float: bool,
    #[arg(long, value_name = "S", default_value_t = 2.0)]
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
    if !(1000.0..=384_000.0).contains(&fs) {
        bail!("--sample-rate {} Hz is outside 1000 to 384000 Hz", args.sample_rate);
    }
    let rate = match id {
        BeaconId::Tone(hz) => 2.0 * f64::from(hz),
        _ => args.chip_rate,
    };
    if !(rate.is_finite() && rate > 0.0 && rate <= fs / 2.0) {
        bail!(
            "a chip rate of {rate} chips/s is impossible at {fs} Hz: it must be positive and at most half the sample rate"
        );
    }
    if id.mode() != Mode::Tone && !(CHIP_RATE_RANGE_HZ.0..=CHIP_RATE_RANGE_HZ.1).contains(&args.chip_rate) {
        log::warn!("--chip-rate {} is outside FRAME.md's 1000 to 8000 chips/s", args.chip_rate);
    }
    if !(args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= 3600.0) {
        bail!("--seconds {} is outside (0, 3600]", args.seconds);
    }
    for (name, v) in [("--snr-db", args.snr_db), ("--clock-ppm", args.clock_ppm), ("--level-dbfs", args.level_dbfs)] {
        if !v.is_finite() {
            bail!("{name} {v} is not a number");
        }
    }
    if args.clock_ppm.abs() >= 500_000.0 {
        bail!("--clock-ppm {} is more than half the chip rate", args.clock_ppm);
    }
    if !(args.hpf_hz.is_finite() && args.hpf_hz >= 0.0 && args.hpf_hz < fs / 2.0) {
        bail!("--hpf-hz {} must be from 0 to half the sample rate", args.hpf_hz);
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
    let samples = scenario.render();
    let format = if args.float { SampleFormat::Float32 } else { SampleFormat::Int(16) };
    write_wav(&args.output, &samples, args.sample_rate, format).context("writing the simulated capture")?;
    eprintln!(
        "wrote {}: {} samples at {} Hz ({} s), beacon {id}, {format}",
        args.output.display(),
        samples.len(),
        args.sample_rate,
        args.seconds
    );
    Ok(())
}

fn survey(args: &SurveyArgs) -> anyhow::Result<()> {
    use lumisurvey_core::sim::SurveyScene;
    let Some((w, h)) =
        args.room.split_once(['x', 'X']).and_then(|(w, h)| Some((w.parse::<f64>().ok()?, h.parse::<f64>().ok()?)))
    else {
        bail!("--room {:?} is not WIDTHxDEPTH in metres, as 10x8", args.room);
    };
    let positive = |v: f64| v.is_finite() && v > 0.0;
    if !(positive(w) && positive(h) && w <= 10_000.0 && h <= 10_000.0) {
        bail!("--room {}: both sides must be positive, at most 10 km", args.room);
    }
    if !(positive(args.grid_m) && (w / args.grid_m) * (h / args.grid_m) <= 5e7) {
        bail!("--grid-m {} gives no grid or more than 50 million points over a {w} x {h} m room", args.grid_m);
    }
    if !(1..=10_000).contains(&args.beacons) {
        bail!("--beacons {} is outside 1 to 10000", args.beacons);
    }
    if !(args.noise_db.is_finite() && args.noise_db >= 0.0) {
        bail!("--noise-db {} is not a non-negative number", args.noise_db);
    }
    let scene = SurveyScene {
        width_m: w,
        depth_m: h,
        beacons: args.beacons,
        grid_m: args.grid_m,
        noise_db: args.noise_db,
        detection_dbfs: args.detection_dbfs,
        seed: args.seed,
        ..SurveyScene::default()
    };
    let survey = scene.survey();
    lumisurvey_core::survey::save(&args.output, &survey)?;
    eprintln!(
        "wrote {}: {} fingerprints, {} beacons, a {w} x {h} m room",
        args.output.display(),
        survey.fingerprints.len(),
        survey.beacons.len()
    );
    if let Some(path) = &args.queries {
        let queries = scene.queries(args.query_count);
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
        eprintln!("wrote {}: {} queries with their true positions", path.display(), queries.len());
    }
    Ok(())
}
