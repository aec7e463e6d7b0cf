//! The command line: one file a subcommand. Every subcommand returns `anyhow::Result`; [`run`] prints an
//! error once, on one line, and turns it into a non-zero exit.

mod decode_audio;
mod devices;
mod listen;
mod localize;
mod report;
mod simulate;
mod survey;

use std::ffi::OsString;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "lumisurvey",
    version,
    about = "Survey and debug visible-light (LED) beacons heard through a microphone input"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    window: WindowArgs,
}

/// With no subcommand, the window opens; these override its saved settings.
#[derive(Debug, Clone, clap::Args)]
struct WindowArgs {
    /// Where the window's samples come from.
    #[arg(long, value_enum, value_name = "SOURCE")]
    source: Option<SourceArg>,
    /// Open the window replaying this WAV file.
    #[arg(long, value_name = "FILE", conflicts_with = "source")]
    wav: Option<std::path::PathBuf>,
    /// The live view's width in seconds (0.01 to 10).
    #[arg(long, value_name = "S")]
    window: Option<f64>,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum SourceArg {
    /// The default microphone if it delivers samples, else the simulated beacon.
    Auto,
    /// The input device chosen last (or the default one).
    Device,
    /// The simulated beacon.
    Simulated,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Make test signals with the physical simulator.
    #[command(subcommand)]
    Simulate(simulate::Simulate),
    /// Decode the beacons in a WAV recording of the photodiode.
    DecodeAudio(decode_audio::Args),
    /// Capture from a sound card input and decode, as decode-audio does for a file.
    Listen(listen::Args),
    /// List the input devices.
    Devices,
    /// Survey files: import and export CSV, info, validate, merge.
    #[command(subcommand)]
    Survey(survey::SurveyCommand),
    /// Where each query of a CSV file was heard, from a survey.
    Localize(localize::Args),
}

/// Runs the command line given by `args` (the program name first).
pub fn run(args: impl IntoIterator<Item = impl Into<OsString> + Clone>) -> ExitCode {
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let result = match cli.command {
        Some(Command::Simulate(cmd)) => simulate::run(cmd),
        Some(Command::DecodeAudio(args)) => decode_audio::run(&args),
        Some(Command::Listen(args)) => listen::run(&args),
        Some(Command::Devices) => devices::run(),
        Some(Command::Survey(cmd)) => survey::run(cmd),
        Some(Command::Localize(args)) => localize::run(&args),
        None => {
            use crate::gui::{Overrides, SourceKind};
            let source = cli.window.source.map(|s| match s {
                SourceArg::Auto => SourceKind::Auto,
                SourceArg::Device => SourceKind::Device,
                SourceArg::Simulated => SourceKind::Simulated,
            });
            crate::gui::run(Overrides { source, wav: cli.window.wav, window_s: cli.window.window })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
