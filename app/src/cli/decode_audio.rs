//! `lumisurvey decode-audio`: the beacons in a WAV recording, as a short summary or as JSON.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args as ClapArgs, ValueEnum};
use lumisurvey_core::audio::wav::WavReader;
use lumisurvey_core::audio::{DecoderConfig, PaperDecoder, Report, RobustDecoder};
use lumisurvey_core::frame::{DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DecoderKind {
    /// The production decoder.
    Robust,
    /// The paper's algorithm, exactly: the baseline.
    Paper,
}

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// The WAV file: 8, 16, 24 or 32-bit integer, or 32-bit float; mono or more channels.
    #[arg(value_name = "FILE.wav")]
    file: PathBuf,
    /// Nominal chip rate, chips a second.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ)]
    chip_rate: f64,
    #[arg(long, value_name = "M", default_value_t = Mode::Manchester)]
    mode: Mode,
    /// Pattern length of nrz-pattern beacons, bits.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_PATTERN_BITS)]
    pattern_bits: usize,
    #[arg(long, value_enum, default_value_t = DecoderKind::Robust)]
    decoder: DecoderKind,
    /// The channel to decode, counting from 0.
    #[arg(long, value_name = "N", default_value_t = 0)]
    channel: usize,
    /// The amplifier inverts (more light, lower sample); manchester finds out by itself.
    #[arg(long)]
    invert: bool,
    /// Print the report as JSON on standard output.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    #[serde(flatten)]
    report: &'a Report,
    channel: usize,
    channels: usize,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut reader = WavReader::open(&args.file, args.channel)?;
    let wav = *reader.info();
    if wav.channels > 1 {
        eprintln!("note: decoding channel {} of {} (choose with --channel N)", wav.channel, wav.channels);
    }
    let config = DecoderConfig {
        mode: args.mode,
        chip_rate_hz: args.chip_rate,
        pattern_bits: args.pattern_bits,
        inverted: args.invert,
        ..DecoderConfig::new(f64::from(wav.sample_rate_hz))
    }
    .check()?;
    if args.mode != Mode::Tone && !config.chip_rate_in_range() {
        eprintln!("note: --chip-rate {} is outside FRAME.md's 1000 to 8000 chips/s; decoding anyway", args.chip_rate);
    }
    let report = match args.decoder {
        DecoderKind::Robust => {
            // Streamed a block at a time: memory stays small however long the file.
            let mut decoder = RobustDecoder::new(&config);
            let (mut detections, mut block, mut samples) = (Vec::new(), Vec::with_capacity(1 << 16), 0);
            loop {
                block.clear();
                let n = reader.read_into(&mut block, 1 << 16)?;
                if n == 0 {
                    break;
                }
                samples += n;
                decoder.push(&block, &mut detections);
            }
            decoder.report(samples, detections)
        }
        DecoderKind::Paper => PaperDecoder::new(&config)?.decode(&reader.read_all()?.samples),
    };
    if args.json {
        let json = JsonReport { report: &report, channel: wav.channel, channels: wav.channels };
        println!("{}", serde_json::to_string(&json).context("writing JSON")?);
        return Ok(());
    }
    let seconds = report.samples as f64 / report.sample_rate_hz;
    println!(
        "{}: {} samples at {} Hz ({seconds:.2} s), channel {} of {}, {}",
        args.file.display(),
        report.samples,
        report.sample_rate_hz,
        wav.channel,
        wav.channels,
        wav.format
    );
    match report.mode {
        Mode::Tone => println!("{} decoder, tone", report.decoder),
        mode => println!(
            "{} decoder, {mode}, chip rate {:.1} chips/s (nominal {})",
            report.decoder, report.chip_rate_hz, args.chip_rate
        ),
    }
    if report.beacons.is_empty() {
        println!("no beacon decoded");
    }
    for b in &report.beacons {
        println!(
            "{:<12} {:>6} frames ok {:>5} bad  {:>6.1} dBFS  {:.3} s to {:.3} s",
            b.id.to_string(),
            b.frames_ok,
            b.frames_bad,
            b.amplitude_dbfs,
            b.first_s,
            b.last_s
        );
    }
    Ok(())
}
