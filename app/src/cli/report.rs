//! What the decoding commands share: the decoder options, a WAV file decoded a block at a time, and the
//! way a report is printed.

use anyhow::Context;
use clap::Args;
use lumisurvey_core::audio::{
    CHIP_RATE_LIMITS_HZ, DEFAULT_CANCELLATIONS, DecoderConfig, MAX_CANCELLATIONS, MAX_CHIP_RATES, MoreChipRates,
    Report, close_chip_rates,
};
use lumisurvey_core::text::Compact;

use super::args::number;
use lumisurvey_core::frame::{DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode};
use serde::Serialize;

/// How to decode, as both subcommands take it.
#[derive(Debug, Clone, Args)]
pub struct DecodeOptions {
    /// Nominal chip rate, chips a second; several, strongest first (`4000,2000`: manchester, each rate
    /// decoded from what the ones before leave); or `auto`, the rates found in the recording's first seconds.
    #[arg(long, value_name = "HZ", default_value_t = ChipRates::Given(vec![DEFAULT_CHIP_RATE_HZ]), value_parser = chip_rates)]
    pub chip_rate: ChipRates,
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

/// `--chip-rate`: the nominal rates, or `auto`.
#[derive(Debug, Clone, PartialEq)]
pub enum ChipRates {
    /// One rate or more, the first decoded first.
    Given(Vec<f64>),
    /// The rates found in the recording.
    Auto,
}

impl std::fmt::Display for ChipRates {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Auto => write!(f, "auto"),
            Self::Given(rates) => {
                let rates: Vec<String> = rates.iter().map(|r| Compact(*r).to_string()).collect();
                write!(f, "{}", rates.join(","))
            }
        }
    }
}

impl ChipRates {
    /// The nominal rate nearest `measured_hz` (`measured_hz` itself for `auto`, or with none given).
    pub fn nearest(&self, measured_hz: f64) -> f64 {
        match self {
            Self::Given(rates) => rates
                .iter()
                .copied()
                .min_by(|a, b| (a / measured_hz).ln().abs().total_cmp(&(b / measured_hz).ln().abs()))
                .unwrap_or(measured_hz),
            Self::Auto => measured_hz,
        }
    }

    /// The first rate, the one a single-rate decoder takes ([`DEFAULT_CHIP_RATE_HZ`] for `auto`, which is
    /// settled before decoding).
    pub fn first(&self) -> f64 {
        match self {
            Self::Given(rates) => rates.first().copied().unwrap_or(DEFAULT_CHIP_RATE_HZ),
            Self::Auto => DEFAULT_CHIP_RATE_HZ,
        }
    }
}

/// `auto`, or one to [`MAX_CHIP_RATES`] chip rates separated by commas.
fn chip_rates(text: &str) -> Result<ChipRates, String> {
    if text.trim().eq_ignore_ascii_case("auto") {
        return Ok(ChipRates::Auto);
    }
    let one = number(CHIP_RATE_LIMITS_HZ.0, CHIP_RATE_LIMITS_HZ.1);
    let rates = text.split(',').map(one).collect::<Result<Vec<f64>, String>>()?;
    if rates.len() > MAX_CHIP_RATES {
        return Err(format!("{} rates given; at most {MAX_CHIP_RATES} are decoded at once", rates.len()));
    }
    if let Some((a, b)) = close_chip_rates(&rates) {
        return Err(format!(
            "{} and {} are one rate to the decoder (its clock pulls in from 3 %): give it once",
            Compact(a),
            Compact(b)
        ));
    }
    Ok(ChipRates::Given(rates))
}

/// Seconds of a recording searched for its chip rates (`--chip-rate auto`): the spectrum takes at most
/// 2^18 samples, 5.5 s at 48 kHz.
const AUTO_SECONDS: f64 = 5.0;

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

    /// The decoder's settings for a stream at `sample_rate_hz` (not yet checked; `auto` not yet settled
    /// reads as the default rate).
    pub fn decoder_config(&self, sample_rate_hz: f64) -> DecoderConfig {
        let more = match &self.chip_rate {
            ChipRates::Given(rates) => MoreChipRates::new(rates.get(1..).unwrap_or_default()).unwrap_or_default(),
            ChipRates::Auto => MoreChipRates::default(),
        };
        DecoderConfig {
            mode: self.mode,
            chip_rate_hz: self.chip_rate.first(),
            more_chip_rates: more,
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
        mode => {
            let measured: Vec<String> = report.chip_rates_hz.iter().map(|r| format!("{r:.1}")).collect();
            let s = if measured.len() > 1 { "s" } else { "" };
            say!(
                "{} decoder, {mode}, chip rate{s} {} chips/s (nominal {})",
                report.decoder,
                measured.join(", "),
                options.chip_rate
            );
        }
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
    /// The options it decoded with, `--chip-rate auto` settled.
    pub options: DecodeOptions,
}

impl Decoded {
    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / f64::from(self.info.sample_rate_hz)
    }
}

impl DecodeOptions {
    /// These options with `--chip-rate auto` settled for the recording at `path`: the rates of the chip
    /// streams found in its first [`AUTO_SECONDS`] (manchester: every rate whose beacons decode, strongest
    /// first; nrz-pattern: the strongest). Other options come back as they are.
    pub fn settled_for(&self, path: &std::path::Path) -> anyhow::Result<Self> {
        use lumisurvey_core::audio::{find_chip_rates, guess_chip_rate_hz, wav::WavReader};
        if self.chip_rate != ChipRates::Auto || self.mode == Mode::Tone {
            return Ok(self.clone());
        }
        let mut reader = WavReader::open(path, self.channel())?;
        let fs = f64::from(reader.info().sample_rate_hz);
        let mut head = Vec::new();
        let want = (AUTO_SECONDS * fs) as usize;
        while head.len() < want {
            let left = want - head.len();
            if reader.read_into(&mut head, left)? == 0 {
                break;
            }
        }
        let rates: Vec<f64> = match self.mode {
            Mode::Manchester => find_chip_rates(&head, fs, usize::from(self.cancel), MAX_CHIP_RATES)
                .into_iter()
                .map(|line| line.rate_hz)
                .collect(),
            _ => guess_chip_rate_hz(&head, fs).into_iter().collect(),
        };
        let seconds = head.len() as f64 / fs;
        if rates.is_empty() {
            anyhow::bail!(
                "{}: no chip stream stands out in its first {seconds:.1} s, so --chip-rate auto found no rate; \
                 give the rate (--chip-rate 4000)",
                path.display()
            );
        }
        let rates: Vec<f64> = rates.iter().map(|r| (r * 10.0).round() / 10.0).collect();
        let settled = Self { chip_rate: ChipRates::Given(rates), ..self.clone() };
        note!("{}: chip rates found in its first {seconds:.1} s: {}", path.display(), settled.chip_rate);
        Ok(settled)
    }
}

/// Decodes `path` with `options` (`--chip-rate auto` settled for it first), calling `progress` with the
/// samples read so far.
pub fn decode_wav(path: &std::path::Path, options: &DecodeOptions, progress: &dyn Fn(u64)) -> anyhow::Result<Decoded> {
    use lumisurvey_core::audio::RobustDecoder;
    use lumisurvey_core::audio::wav::WavReader;
    let options = options.settled_for(path)?;
    let mut reader = WavReader::open(path, options.channel())?;
    let info = *reader.info();
    let config = options.decoder_config(f64::from(info.sample_rate_hz)).check()?;
    let mut decoder = RobustDecoder::new(&config);
    let mut detections = Vec::new();
    let samples = decoder.push_reader(&mut reader, &mut detections, progress)?;
    Ok(Decoded { detections, samples, info, decoder, options })
}
