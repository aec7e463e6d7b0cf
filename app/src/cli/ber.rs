//! `lumisurvey ber`: the bit error rate of a Manchester beacon's decoded stream against its strength (the
//! paper's Fig. 9), the strength above which no bit is wrong, and what the repetition check keeps.

use std::path::PathBuf;

use clap::Args as ClapArgs;
use lumisurvey_core::ber::{BerCurve, SUB_PACKAGE_BITS};
use lumisurvey_core::frame::{BeaconId, DEFAULT_CHIP_RATE_HZ};

use super::args::number;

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

/// The recording decoded, its chips read as bits against the beacon's word, binned by strength.
pub fn curve_of(args: &Recording) -> anyhow::Result<BerCurve> {
    Ok(lumisurvey_core::ber::curve_of_wav(&args.file, args.id, args.chip_rate, usize::from(args.channel), args.bin_db)?)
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
