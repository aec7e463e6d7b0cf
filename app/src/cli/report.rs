//! What the decoding commands share: the decoder options, a WAV file decoded a block at a time, and the
//! way a report is printed.

use anyhow::Context;
use clap::Args;
use lumisurvey_core::audio::{CHIP_RATE_LIMITS_HZ, DEFAULT_CANCELLATIONS, DecoderConfig, MAX_CANCELLATIONS, Report};

use super::args::number;
use lumisurvey_core::frame::{DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode};
use serde::Serialize;

/// How to decode, as both subcommands take it.
#[derive(Debug, Clone, Args)]
pub struct DecodeOptions {
    /// Nominal chip rate, chips a second.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ, value_parser = number(CHIP_RATE_LIMITS_HZ.0, CHIP_RATE_LIMITS_HZ.1))]
    pub chip_rate: f64,
    #[arg(long, value_name = "M", default_value_t = Mode::Manchester)]
    pub mode: Mode,
    /// Pattern length of nrz-pattern beacons, bits.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_PATTERN_BITS, value_parser = pattern_bits)]
    pub pattern_bits: usize,
    /// The channel to decode, counting from 0.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u16))]
    pub channel: u16,
    /// The amplifier inverts (more light, lower sample); manchester finds out by itself.
    #[arg(long)]
    pub invert: bool,
    /// Beacons cancelled in turn to hear the weaker ones under them (manchester), 0 for none.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_CANCELLATIONS as u8, value_parser = clap::value_parser!(u8).range(0..=MAX_CANCELLATIONS as i64))]
    pub cancel: u8,
    /// Manchester: also hear tone beacons, once the Manchester beacons are cancelled (a capture of both kinds).
    #[arg(long)]
    pub tones: bool,
}

/// A report's form on standard output.
#[derive(Debug, Clone, Args)]
pub struct ReportOptions {
    /// Print the report as JSON on standard output.
    #[arg(long)]
    pub json: bool,
}

/// A pattern length: a multiple of 4 from 8 to 64.
fn pattern_bits(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if (8..=64).contains(&n) && n % 4 == 0 => Ok(n),
        _ => Err("expected a multiple of 4 from 8 to 64".into()),
    }
}

impl DecodeOptions {
    /// The channel to decode, as an index.
    pub fn channel(&self) -> usize {
        usize::from(self.channel)
    }

    /// The decoder's settings for a stream at `sample_rate_hz` (not yet checked).
    pub fn decoder_config(&self, sample_rate_hz: f64) -> DecoderConfig {
        DecoderConfig {
            mode: self.mode,
            chip_rate_hz: self.chip_rate,
            pattern_bits: self.pattern_bits,
            inverted: self.invert,
            cancellations: usize::from(self.cancel),
            tones: self.tones,
            ..DecoderConfig::new(sample_rate_hz)
        }
    }
}

#[derive(Serialize)]
struct JsonReport<'a> {
    #[serde(flatten)]
    report: &'a Report,
    channel: usize,
    channels: usize,
}

/// Prints `report` as JSON, or as a short summary under the line `source`.
pub fn print_report(
    report: &Report,
    options: &DecodeOptions,
    json: bool,
    channels: usize,
    source: &str,
) -> anyhow::Result<()> {
    if json {
        let json = JsonReport { report, channel: options.channel(), channels };
        say!("{}", serde_json::to_string(&json).context("writing JSON")?);
        return Ok(());
    }
    let seconds = report.samples as f64 / report.sample_rate_hz;
    say!(
        "{source}: {} samples at {} Hz ({seconds:.2} s), channel {} of {channels}",
        report.samples,
        report.sample_rate_hz,
        options.channel
    );
    match report.mode {
        Mode::Tone => say!("{} decoder, tone", report.decoder),
        mode => say!(
            "{} decoder, {mode}, chip rate {:.1} chips/s (nominal {})",
            report.decoder,
            report.chip_rate_hz,
            options.chip_rate
        ),
    }
    if report.beacons.is_empty() {
        say!("no beacon decoded");
    }
    for b in &report.beacons {
        say!(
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

/// A WAV recording decoded by the production decoder, a block at a time (memory stays small however long
/// the file): its detections and how long it is.
#[derive(Debug)]
pub struct Decoded {
    pub detections: Vec<lumisurvey_core::audio::Detection>,
    pub samples: usize,
    pub info: lumisurvey_core::audio::wav::WavInfo,
    /// The decoder as it ended (its measured chip rate is the report's).
    pub decoder: lumisurvey_core::audio::RobustDecoder,
}

impl Decoded {
    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / f64::from(self.info.sample_rate_hz)
    }
}

/// Decodes `path` with `options`, calling `progress` with the samples read so far.
pub fn decode_wav(path: &std::path::Path, options: &DecodeOptions, progress: &dyn Fn(u64)) -> anyhow::Result<Decoded> {
    use lumisurvey_core::audio::RobustDecoder;
    use lumisurvey_core::audio::wav::WavReader;
    let mut reader = WavReader::open(path, options.channel())?;
    let info = *reader.info();
    let config = options.decoder_config(f64::from(info.sample_rate_hz)).check()?;
    let mut decoder = RobustDecoder::new(&config);
    let mut detections = Vec::new();
    let samples = decoder.push_reader(&mut reader, &mut detections, progress)?;
    Ok(Decoded { detections, samples, info, decoder })
}
