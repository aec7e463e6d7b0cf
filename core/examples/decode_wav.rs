//! The production decoder alone on a WAV file, for profilers (`valgrind --tool=callgrind`, `perf`) and for
//! checking that a change to the decoder leaves its detections as they were: prints one line a detection,
//! or with `--count` only how many there were and how long the decoding took (the file read apart).
//!
//! `cargo run --release -p lumisurvey-core --example decode_wav -- FILE [--cancel N] [--rates R,R..] [--count]`

use std::io::Write;

use lumisurvey_core::audio::wav::read_wav;
use lumisurvey_core::audio::{DecoderConfig, MoreChipRates, RobustDecoder};

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("decode_wav: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let usage = "usage: FILE [--cancel N] [--rates R,R..] [--count]";
    let mut args_os = std::env::args_os().skip(1);
    // The file's name may be any bytes; an option must be text.
    let path = std::path::PathBuf::from(args_os.next().ok_or(usage)?);
    let options: Vec<String> = args_os
        .map(|a| a.into_string().map_err(|a| format!("an option that is not text: {}", a.to_string_lossy())))
        .collect::<Result<_, _>>()?;
    let mut args = options.into_iter();
    let audio = read_wav(&path, 0)?;
    let mut config = DecoderConfig::new(f64::from(audio.sample_rate_hz));
    let mut count = false;
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--cancel" => {
                let n = args.next().ok_or(usage)?;
                config.cancellations = n.parse().map_err(|e| format!("--cancel {n}: {e}"))?;
            }
            "--rates" => {
                let list = args.next().ok_or(usage)?;
                let rates: Vec<f64> = list
                    .split(',')
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .map_err(|e| format!("--rates {list}: {e}"))?;
                let (&first, more) = rates.split_first().ok_or(usage)?;
                config.chip_rate_hz = first;
                config.more_chip_rates = MoreChipRates::new(more).ok_or("too many rates")?;
            }
            "--count" => count = true,
            other => return Err(format!("unknown argument {other}; {usage}").into()),
        }
    }
    let mut decoder = RobustDecoder::new(&config.check()?);
    let mut out = Vec::new();
    let started = std::time::Instant::now();
    for chunk in audio.samples.chunks(4096) {
        decoder.push(chunk, &mut out);
    }
    let took = started.elapsed();
    // Written, not printed: a reader that stops early (`| head`) ends the output, not in a panic.
    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
    let written = if count {
        writeln!(stdout, "{} detections in {:.2} ms", out.len(), took.as_secs_f64() * 1e3)
    } else {
        out.iter().try_for_each(|d| writeln!(stdout, "{d:?}"))
    };
    match written.and_then(|()| stdout.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(format!("writing the detections: {e}").into()),
        _ => Ok(()),
    }
}
