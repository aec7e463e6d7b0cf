//! `lumisurvey listen`: capture from a sound card input through the window's own capture path and print
//! what `decode-audio` prints for a file.

use std::time::{Duration, Instant};

use anyhow::{anyhow, bail};
use clap::Args as ClapArgs;

use lumisurvey_core::frame::{BeaconId, Mode};
use lumisurvey_core::sim::{AudioScenario, Beacon};

use super::args::number;
use super::report::{ChipRates, DecodeOptions, ReportOptions, print_report};
use crate::capture::{Capture, CaptureConfig, CaptureEvent, Source};

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// The input device, by name or ID (`lumisurvey devices` lists them); the default input if absent.
    #[arg(long, value_name = "NAME")]
    device: Option<String>,
    /// Seconds to capture, counted from the first sample that arrives.
    #[arg(long, value_name = "S", default_value_t = 5.0, value_parser = number(0.01, 86_400.0))]
    seconds: f64,
    /// Sample rate to ask of the device; its default if absent.
    #[arg(long, value_name = "HZ", value_parser = clap::value_parser!(u32).range(1000..=768_000))]
    sample_rate: Option<u32>,
    /// Listen to a simulated beacon of this ID, played in real time, instead of a device (and report on
    /// stderr the delay from each frame's last sample to its detection).
    #[arg(long, value_name = "ID", conflicts_with = "device")]
    simulate: Option<BeaconId>,
    #[command(flatten)]
    options: DecodeOptions,
    #[command(flatten)]
    report: ReportOptions,
}

/// How long to wait for the first sample: sound servers take a second or two to start a stream.
const FIRST_SAMPLE_TIMEOUT: Duration = Duration::from_secs(10);

pub fn run(args: &Args) -> anyhow::Result<()> {
    if args.options.chip_rate == ChipRates::Auto && args.options.mode != Mode::Tone {
        bail!("--chip-rate auto searches a recording; to listen live, give the rates (--chip-rate 4000,2000)");
    }
    let source = match args.simulate {
        Some(id) => {
            let beacon = Beacon { chip_rate_hz: args.options.chip_rate.first(), ..Beacon::new(id) };
            let rate = f64::from(args.sample_rate.unwrap_or(48_000));
            Source::Simulated(AudioScenario { sample_rate_hz: rate, ..AudioScenario::new(beacon) }.capture())
        }
        None => Source::Device { name: args.device.clone(), sample_rate_hz: args.sample_rate },
    };
    let config = CaptureConfig {
        source,
        channel: args.options.channel(),
        decoder: args.options.decoder_config(48_000.0),
        sample_limit_s: Some(args.seconds),
        scope_s: None,
    };
    let started = Instant::now();
    let capture = Capture::start(&config, None)?;
    let frame_s = args.options.decoder_config(48_000.0).check().map_or(0.0, |c| c.frame_duration_s());
    let mut delays_ms = Vec::new();
    let deadline = Instant::now() + FIRST_SAMPLE_TIMEOUT + Duration::from_secs_f64(args.seconds * 1.5);
    let (mut device, mut channels) = (String::from("the input"), 1usize);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            bail!("{device} gave too few samples for {} s (is it capturing?)", args.seconds);
        }
        match capture.next_event(left.min(Duration::from_millis(200))) {
            Some(CaptureEvent::Started { device: name, sample_rate_hz, channels: n }) => {
                note!("listening to {name} at {sample_rate_hz} Hz, channel {} of {n}", args.options.channel());
                device = name;
                channels = usize::from(n);
            }
            Some(CaptureEvent::Detections(found)) => {
                // The simulator's clock starts with the capture: a frame's last sample is due at its end.
                let now_s = started.elapsed().as_secs_f64();
                delays_ms.extend(found.iter().map(|d| 1e3 * (now_s - (d.t_s + frame_s))));
            }
            None | Some(CaptureEvent::RecordingFailed(_)) => {}
            Some(CaptureEvent::Failed(message)) => return Err(anyhow!(message)),
            Some(CaptureEvent::Finished(report)) => {
                if args.simulate.is_some() && !delays_ms.is_empty() {
                    delays_ms.sort_by(f64::total_cmp);
                    let median = delays_ms[delays_ms.len() / 2];
                    let max = delays_ms[delays_ms.len() - 1];
                    note!("delay from a frame's last sample to its detection: median {median:.1} ms, max {max:.1} ms");
                }
                let dropped = capture.dropped_samples();
                if dropped > 0 {
                    note!("note: {dropped} samples were dropped: the decoder fell behind the device");
                }
                return print_report(&report, &args.options, args.report.json, channels, &device);
            }
        }
    }
}
