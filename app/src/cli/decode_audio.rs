//! `lumisurvey decode-audio`: the beacons in a WAV recording, as a short summary or as JSON.

use std::path::PathBuf;

use clap::Args as ClapArgs;
use lumisurvey_core::audio::PaperDecoder;
use lumisurvey_core::audio::wav::WavReader;
use lumisurvey_core::frame::Mode;

use super::args::DecoderKind;
use super::report::{DecodeOptions, ReportOptions, decode_wav, print_report};

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// The WAV file: 8, 16, 24 or 32-bit integer, or 32-bit float; mono or more channels.
    #[arg(value_name = "FILE.wav")]
    file: PathBuf,
    #[arg(long, value_enum, default_value_t = DecoderKind::Robust)]
    decoder: DecoderKind,
    #[command(flatten)]
    options: DecodeOptions,
    #[command(flatten)]
    report: ReportOptions,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let options = &args.options;
    let reader = WavReader::open(&args.file, options.channel())?;
    let wav = *reader.info();
    if wav.channels > 1 {
        note!("note: decoding channel {} of {} (choose with --channel N)", wav.channel, wav.channels);
    }
    let config = options.decoder_config(f64::from(wav.sample_rate_hz)).check()?;
    if options.mode != Mode::Tone && !config.chip_rate_in_range() {
        note!(
            "note: --chip-rate {} is outside the 1000 to 8000 chips/s beacons use; decoding anyway",
            options.chip_rate
        );
    }
    let report = match args.decoder {
        DecoderKind::Robust => {
            drop(reader);
            let decoded = decode_wav(&args.file, options, &|_| {})?;
            decoded.decoder.report(decoded.samples, decoded.detections)
        }
        DecoderKind::Paper => PaperDecoder::new(&config)?.decode(&reader.read_all()?.samples),
    };
    let source = format!("{} ({})", args.file.display(), wav.format);
    print_report(&report, options, args.report.json, wav.channels, &source)
}
