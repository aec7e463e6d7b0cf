//! `lumisurvey simulate audio`: a WAV of one beacon as the photodiode on a sound card would record it.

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
