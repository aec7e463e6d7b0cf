//! `lumisurvey listen`: capture from a sound card input through the window's own capture path and print
//! what `decode-audio` prints for a file.

use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use clap::Args as ClapArgs;

use super::report::{DecodeOptions, print_report};
use crate::capture::{Capture, CaptureConfig, CaptureEvent};

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// The input device, by name or ID (`lumisurvey devices` lists them); the default input if absent.
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
    /// Seconds to capture, counted from the first sample that arrives.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    seconds: f64,
    /// Sample rate to ask of the device; its default if absent.
    #[arg(long, value_name = "HZ")]
    sample_rate: Option<u32>,
    #[command(flatten)]
    options: DecodeOptions,
}

/// How long to wait for the first sample: sound servers take a second or two to start a stream.
const FIRST_SAMPLE_TIMEOUT: Duration = Duration::from_secs(10);

pub fn run(args: &Args) -> anyhow::Result<()> {
    if !(args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= 86_400.0) {
        bail!("--seconds {} is outside (0, 86400]", args.seconds);
    }
    let config = CaptureConfig {
        device: args.device.clone(),
        sample_rate_hz: args.sample_rate,
        channel: args.options.channel,
        decoder: args.options.decoder_config(48_000.0),
        sample_limit_s: Some(args.seconds),
    };
    let capture = Capture::start(&config)?;
    let deadline = Instant::now() + FIRST_SAMPLE_TIMEOUT + Duration::from_secs_f64(args.seconds * 1.5);
    let (mut device, mut channels) = (String::from("the input"), 1usize);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            bail!("{device} gave too few samples for {} s (is it capturing?)", args.seconds);
        }
        match capture.next_event(left.min(Duration::from_millis(200))) {
            Some(CaptureEvent::Started { device: name, sample_rate_hz, channels: n }) => {
                eprintln!("listening to {name} at {sample_rate_hz} Hz, channel {} of {n}", args.options.channel);
                device = name;
                channels = usize::from(n);
            }
            Some(CaptureEvent::Detections(_)) | None => {}
            Some(CaptureEvent::Failed(message)) => return Err(anyhow!(message)),
            Some(CaptureEvent::Finished(report)) => {
                let dropped = capture.dropped_samples();
                if dropped > 0 {
                    eprintln!("note: {dropped} samples were dropped: the decoder fell behind the device");
                }
                return print_report(&report, &args.options, channels, &device);
            }
        }
    }
}
