//! `lumisurvey ber`: the bit error rate of a Manchester beacon's decoded stream against its strength (the
//! paper's Fig. 9), the strength above which no bit is wrong, and what the repetition check keeps.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args as ClapArgs;
use lumisurvey_core::audio::wav::WavReader;
use lumisurvey_core::audio::{DEFAULT_CANCELLATIONS, RobustDecoder};
use lumisurvey_core::ber::{BerCurve, SUB_PACKAGE_BITS, sub_packages};
use lumisurvey_core::frame::{BeaconId, DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode};

use super::args::number;
use super::report::{ChipRates, DecodeOptions};

#[derive(Debug, ClapArgs)]
pub struct Args {
    #[command(flatten)]
    pub recording: Recording,
    /// Print the curve as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The recording and the beacon whose bits are counted (what `plot ber` takes too).
#[derive(Debug, Clone, ClapArgs)]
pub struct Recording {
    /// The WAV file of one Manchester beacon (the strongest, if there are more).
    #[arg(value_name = "FILE.wav")]
    pub file: PathBuf,
    /// The beacon whose bits are counted (its word is the truth they are compared with).
    #[arg(long, value_name = "ID")]
    pub id: BeaconId,
    /// Nominal chip rate, chips a second.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ, value_parser = number(100.0, 100_000.0))]
    chip_rate: f64,
    /// The channel to decode, counting from 0.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u16))]
    channel: u16,
    /// Width of the strength bins, dB.
    #[arg(long, value_name = "DB", default_value_t = 2.0, value_parser = number(0.1, 20.0))]
    bin_db: f64,
}

/// [`curve_of`] with the command line's defaults (4000 chips/s, channel 0, 2 dB bins): what the window's
/// Light-field view plots for a recording it is given.
pub fn curve_with_defaults(file: &std::path::Path, id: BeaconId) -> anyhow::Result<BerCurve> {
    let recording = Recording { file: file.to_owned(), id, chip_rate: DEFAULT_CHIP_RATE_HZ, channel: 0, bin_db: 2.0 };
    curve_of(&recording)
}

/// The recording decoded, its chips read as bits against the beacon's word, binned by strength.
pub fn curve_of(args: &Recording) -> anyhow::Result<BerCurve> {
    let BeaconId::Manchester(id) = args.id else {
        bail!("--id {}: bit error rates are counted for Manchester beacons (0x0000 to 0xffff)", args.id);
    };
    let options = DecodeOptions {
        chip_rate: ChipRates::Given(vec![args.chip_rate]),
        mode: Mode::Manchester,
        pattern_bits: DEFAULT_PATTERN_BITS,
        channel: args.channel,
        invert: false,
        cancel: DEFAULT_CANCELLATIONS as u8,
        tones: false,
    };
    let mut reader = WavReader::open(&args.file, options.channel())?;
    let fs = f64::from(reader.info().sample_rate_hz);
    let config = options.decoder_config(fs).check()?;
    let mut decoder = RobustDecoder::new(&config);
    let (mut detections, mut chips, mut block) = (Vec::new(), Vec::new(), Vec::with_capacity(1 << 16));
    loop {
        block.clear();
        if reader.read_into(&mut block, 1 << 16)? == 0 {
            break;
        }
        decoder.push_traced(&block, &mut detections, &mut chips);
    }
    let own: Vec<_> = detections.iter().filter(|d| d.crc_ok && d.id == args.id).collect();
    if own.is_empty() {
        bail!("{} decoded no good frame of {}: nothing places its bits", args.file.display(), args.id);
    }
    if own.iter().all(|d| d.under > 0) {
        bail!(
            "{} was heard only under a stronger beacon: its bits are not counted (the first stage's chips are the stronger's)",
            args.id
        );
    }
    Ok(BerCurve::of(&sub_packages(&chips, &detections, id, fs), args.bin_db))
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let curve = curve_of(&args.recording)?;
    let id = args.recording.id;
    if args.json {
        #[derive(serde::Serialize)]
        struct Json<'a> {
            id: String,
            #[serde(flatten)]
            curve: &'a BerCurve,
        }
        say!("{}", serde_json::to_string(&Json { id: id.to_string(), curve: &curve })?);
        return Ok(());
    }
    let threshold = curve
        .threshold_dbfs
        .map_or_else(|| "a wrong bit even at the strongest".to_owned(), |t| format!("no wrong bit above {t:.1} dBFS"));
    say!("{}: {} sub-packages of {SUB_PACKAGE_BITS} bits; {threshold}", id, curve.sub_packages);
    say!("  strength dBFS   sub-packages   BER      repetitive   BER of those");
    for b in &curve.bins {
        let of_those = b.ber_repetitive.map_or_else(|| "-".to_owned(), |e| format!("{e:.4}"));
        say!(
            "  {:>13.1}   {:>12}   {:.4}   {:>10}   {of_those}",
            b.amplitude_dbfs,
            b.sub_packages,
            b.ber,
            b.repetitive
        );
    }
    Ok(())
}
