//! The command line: one file a subcommand. Every subcommand returns `anyhow::Result`; [`run`] prints an
//! error once, on one line, and turns it into a non-zero exit.
//!
//! Output goes through `say!` (standard output) and `note!` (standard error), never `println!`, which panics
//! when its stream fails: a closed pipe (`lumisurvey survey info big.ron | head`) ends the command quietly,
//! as Unix tools do, and any other failure to write (`> /dev/full`) is a one-line error and exit 1.

/// A line on standard output; a failed write returns from the calling command as a [`StdoutError`].
macro_rules! say {
    ($($arg:tt)*) => { $crate::cli::write_stdout(format_args!($($arg)*))? };
}

/// A line on standard error, for notes and progress; a failed write is ignored (there is nowhere to say it).
macro_rules! note {
    ($($arg:tt)*) => { $crate::cli::write_stderr(format_args!($($arg)*)) };
}

mod args;
mod bayes;
mod ber;
mod calibrate_camera;

mod decode_audio;
mod decode_image;
mod devices;
mod gp;
mod listen;
mod localize;
mod locate_photo;
mod plot;
mod progress;
mod report;
mod simulate;
mod simulate_image;
mod survey;
mod survey_build;
mod track;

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
    #[arg(long, value_name = "S", value_parser = args::number(0.01, 10.0))]
    window: Option<f64>,
    /// The window's colours (kept for the next start).
    #[arg(long, value_enum, value_name = "THEME")]
    theme: Option<ThemeArg>,
    /// Open the window on the Photos view with these photos (PNG, JPEG; several fill its table).
    #[arg(long = "photo", value_name = "FILE", num_args = 1..)]
    photos: Vec<std::path::PathBuf>,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum ThemeArg {
    Dark,
    Light,
    /// As the desktop says.
    System,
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
    /// Decode the beacons in rolling-shutter photos (PNG or JPEG), every step of the paper's Table I kept.
    DecodeImage(decode_image::Args),
    /// Where a camera was, from the lamps one photo shows, named by a survey's beacons.
    LocatePhoto(locate_photo::Args),
    /// A camera's row time from its photo of a lamp at a known tone, kept for its later photos.
    CalibrateCamera(calibrate_camera::Args),
    /// Capture from a sound card input and decode, as decode-audio does for a file.
    Listen(listen::Args),
    /// List the input devices.
    Devices,
    /// Survey files: import and export CSV, info, validate, build from recordings, merge.
    #[command(subcommand)]
    Survey(survey::SurveyCommand),
    /// Where each query of a CSV file was heard, from a survey.
    Localize(localize::Args),
    /// Where a receiver was through a recording, every step, from a survey.
    Track(track::Args),
    /// A Manchester beacon's bit error rate against its strength in a recording, and the decode threshold.
    Ber(ber::Args),
    /// Light-field models: fit one Gaussian process a beacon to a survey, predict from them.
    #[command(subcommand)]
    Gp(gp::GpCommand),
    /// The paper's figures as PNG: strength against distance, bit error rate against strength, the field.
    #[command(subcommand)]
    Plot(plot::PlotCommand),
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
        Some(Command::DecodeImage(args)) => decode_image::run(&args),
        Some(Command::LocatePhoto(args)) => locate_photo::run(&args),
        Some(Command::CalibrateCamera(args)) => calibrate_camera::run(&args),
        Some(Command::Listen(args)) => listen::run(&args),
        Some(Command::Devices) => devices::run(),
        Some(Command::Survey(cmd)) => survey::run(cmd),
        Some(Command::Localize(args)) => localize::run(&args),
        Some(Command::Track(args)) => track::run(&args),
        Some(Command::Gp(cmd)) => gp::run(cmd),
        Some(Command::Ber(args)) => ber::run(&args),
        Some(Command::Plot(cmd)) => plot::run(cmd),
        None => {
            use crate::gui::{Overrides, SourceKind, Theme};
            let source = cli.window.source.map(|s| match s {
                SourceArg::Auto => SourceKind::Auto,
                SourceArg::Device => SourceKind::Device,
                SourceArg::Simulated => SourceKind::Simulated,
            });
            let theme = cli.window.theme.map(|t| match t {
                ThemeArg::Dark => Theme::Dark,
                ThemeArg::Light => Theme::Light,
                ThemeArg::System => Theme::System,
            });
            let window = cli.window;
            crate::gui::run(Overrides {
                source,
                wav: window.wav,
                window_s: window.window,
                theme,
                photos: window.photos,
            })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.chain().any(is_broken_pipe) => ExitCode::SUCCESS,
        Err(e) => {
            write_stderr(format_args!("error: {}", one_line(&format!("{e:#}"))));
            ExitCode::FAILURE
        }
    }
}

/// Standard output failed: the reader went away, or the disk is full.
#[derive(Debug)]
pub struct StdoutError(std::io::Error);

impl std::fmt::Display for StdoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write to standard output ({})", self.0)
    }
}

impl std::error::Error for StdoutError {}

fn is_broken_pipe(e: &(dyn std::error::Error + 'static)) -> bool {
    e.downcast_ref::<StdoutError>().is_some_and(|e| e.0.kind() == std::io::ErrorKind::BrokenPipe)
}

/// A number for a report, rounded to `digits` decimals (1.5, not 1.5000000000000002).
pub(crate) fn round(v: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    (v * k).round() / k
}

/// Writes one line to standard output and flushes it, so that a failure shows here and not at exit.
pub(crate) fn write_stdout(line: std::fmt::Arguments<'_>) -> Result<(), StdoutError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_fmt(line).and_then(|()| out.write_all(b"\n")).and_then(|()| out.flush()).map_err(StdoutError)
}

pub(crate) fn write_stderr(line: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = err.write_fmt(line).and_then(|()| err.write_all(b"\n"));
}

/// An error message as one line: control characters from files escaped, a long message cut.
fn one_line(message: &str) -> String {
    let escaped = lumisurvey_core::text::Escaped(message).to_string();
    if escaped.chars().count() <= 2000 {
        return escaped;
    }
    let cut: String = escaped.chars().take(2000).collect();
    format!("{cut}...")
}
