//! Live capture from a sound card input, shared by the window and `lumisurvey listen`.
//!
//! The cpal callback only converts the chosen channel to `f32` and pushes it into a wait-free ring (rtrb);
//! what does not fit is counted in an atomic, never waited for. A named decode thread drains the ring into
//! core's streaming decoder and sends what it finds over a bounded channel. The callback never locks,
//! allocates, logs or decodes.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context, anyhow, bail};
use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use cpal::{FromSample, SampleFormat, SizedSample};
use lumisurvey_core::audio::{DecoderConfig, Detection, Report, RobustDecoder};

/// An input device and what it can do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceInfo {
    pub name: String,
    pub id: String,
    pub is_default: bool,
    /// `(min, max)` sample rates of each supported configuration, hertz.
    pub sample_rates: Vec<(u32, u32)>,
    pub channels: Vec<u16>,
    /// The device's default: sample rate, channels, sample format.
    pub default_config: Option<(u32, u16, String)>,
}

/// The input devices of the default host.
pub fn input_devices() -> anyhow::Result<Vec<DeviceInfo>> {
    let host = cpal::default_host();
    let default_id = host.default_input_device().and_then(|d| d.id().ok()).map(|id| id.to_string());
    let devices = host.input_devices().context("listing the input devices")?;
    Ok(devices
        .map(|d| {
            let id = d.id().map(|id| id.to_string()).unwrap_or_default();
            let mut sample_rates = Vec::new();
            let mut channels = Vec::new();
            if let Ok(configs) = d.supported_input_configs() {
                for c in configs {
                    let rates = (c.min_sample_rate(), c.max_sample_rate());
                    if !sample_rates.contains(&rates) {
                        sample_rates.push(rates);
                    }
                    if !channels.contains(&c.channels()) {
                        channels.push(c.channels());
                    }
                }
            }
            let default_config =
                d.default_input_config().ok().map(|c| (c.sample_rate(), c.channels(), c.sample_format().to_string()));
            DeviceInfo {
                name: d.to_string(),
                is_default: default_id.as_deref() == Some(id.as_str()),
                id,
                sample_rates,
                channels,
                default_config,
            }
        })
        .collect())
}

/// Where the samples come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// A sound card input: by name or ID (`None` for the default input), at a rate (`None` for its default).
    Device { name: Option<String>, sample_rate_hz: Option<u32> },
    /// core's simulator, played in real time (its duration is ignored: it plays until stopped).
    Simulated(lumisurvey_core::sim::Capture),
}

/// What to capture and how to decode it.
#[derive(Debug, Clone, PartialEq)]
pub struct CaptureConfig {
    pub source: Source,
    /// The channel decoded, from 0.
    pub channel: usize,
    /// The decoder's settings; its sample rate is replaced by the device's.
    pub decoder: DecoderConfig,
    /// Stop after this many samples, counted from the first that arrives; `None` to run until stopped.
    pub sample_limit_s: Option<f64>,
}

/// What the capture tells its owner.
#[derive(Debug)]
pub enum CaptureEvent {
    /// The stream runs: which device, at what rate, with how many channels.
    Started { device: String, sample_rate_hz: u32, channels: u16 },
    /// Frames decoded since the last event.
    Detections(Vec<Detection>),
    /// The device failed (unplugged, changed): the capture has stopped and may be started again.
    Failed(String),
    /// The sample limit was reached: the whole report.
    Finished(Report),
}

/// What produces the samples: a device's stream, or the simulator's thread.
enum Producer {
    Device(cpal::Stream),
    Simulator(Option<JoinHandle<()>>),
}

/// A running capture. Dropping it stops the stream and the decode thread.
pub struct Capture {
    producer: Producer,
    stop: Arc<AtomicBool>,
    dropped: Arc<AtomicU64>,
    decode: Option<JoinHandle<()>>,
    events: Receiver<CaptureEvent>,
}

impl std::fmt::Debug for Capture {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Capture").field("dropped", &self.dropped_samples()).finish_non_exhaustive()
    }
}

/// Ring capacity: two seconds at 192 kHz.
const RING_SAMPLES: usize = 1 << 19;
/// Events in flight before the decode thread holds back detections (it keeps them for the next send).
const EVENT_QUEUE: usize = 256;

impl Capture {
    /// Opens the source and starts capturing and decoding.
    pub fn start(config: &CaptureConfig) -> anyhow::Result<Self> {
        let (ring_in, ring_out) = rtrb::RingBuffer::<f32>::new(RING_SAMPLES);
        let dropped = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (events_tx, events) = sync_channel(EVENT_QUEUE);
        let (producer, name, sample_rate_hz, channels) = match &config.source {
            Source::Device { name, sample_rate_hz } => {
                let (stream, name, rate, channels) = open_device(
                    name.as_deref(),
                    *sample_rate_hz,
                    config.channel,
                    (ring_in, Arc::clone(&dropped)),
                    events_tx.clone(),
                )?;
                (Producer::Device(stream), name, rate, channels)
            }
            Source::Simulated(capture) => {
                if config.channel != 0 {
                    bail!("the simulated beacon has one channel, 0; channel {} asked for", config.channel);
                }
                let rate = capture.sample_rate_hz.round() as u32;
                let renderer = capture.renderer();
                let (stop, dropped) = (Arc::clone(&stop), Arc::clone(&dropped));
                let thread = std::thread::Builder::new()
                    .name("simulator".into())
                    .spawn(move || simulate(renderer, f64::from(rate), ring_in, &stop, &dropped))
                    .context("starting the simulator thread")?;
                (Producer::Simulator(Some(thread)), "the simulated beacon".to_owned(), rate, 1)
            }
        };
        let decoder_config = DecoderConfig { sample_rate_hz: f64::from(sample_rate_hz), ..config.decoder }
            .check()
            .map_err(|e| anyhow!(e))?;
        let limit = config.sample_limit_s.map(|s| (s * f64::from(sample_rate_hz)).round() as u64);
        let decoder = RobustDecoder::new(&decoder_config);
        let thread_stop = Arc::clone(&stop);
        let started_tx = events_tx.clone();
        let decode = std::thread::Builder::new()
            .name("decode".into())
            .spawn(move || decode_loop(ring_out, decoder, &events_tx, &thread_stop, limit))
            .context("starting the decode thread")?;
        // The queue is empty this early, and nothing is decoded before the stream plays.
        let _ = started_tx.try_send(CaptureEvent::Started { device: name.clone(), sample_rate_hz, channels });
        if let Producer::Device(stream) = &producer {
            stream.play().with_context(|| format!("starting the capture from {name}"))?;
        }
        Ok(Self { producer, stop, dropped, decode: Some(decode), events })
    }

    /// The events that came since the last call, without waiting.
    pub fn events(&self) -> impl Iterator<Item = CaptureEvent> + '_ {
        self.events.try_iter()
    }

    /// The next event, waiting at most `timeout`.
    pub fn next_event(&self, timeout: Duration) -> Option<CaptureEvent> {
        self.events.recv_timeout(timeout).ok()
    }

    /// Samples the callback could not store because the decoder fell behind.
    pub fn dropped_samples(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

impl Drop for Capture {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        match &mut self.producer {
            Producer::Device(stream) => {
                let _ = stream.pause();
            }
            Producer::Simulator(thread) => {
                if let Some(handle) = thread.take() {
                    let _ = handle.join();
                }
            }
        }
        if let Some(handle) = self.decode.take() {
            let _ = handle.join();
        }
    }
}

/// Opens a device's input stream (not yet playing) that feeds `ring`, counting in `dropped` what does not
/// fit: the stream, the device's name, the sample rate and the channel count.
fn open_device(
    wanted: Option<&str>,
    sample_rate_hz: Option<u32>,
    channel: usize,
    (producer, dropped): (rtrb::Producer<f32>, Arc<AtomicU64>),
    events: SyncSender<CaptureEvent>,
) -> anyhow::Result<(cpal::Stream, String, u32, u16)> {
    let host = cpal::default_host();
    let device = find_device(&host, wanted)?;
    let name = device.to_string();
    let default = device.default_input_config().with_context(|| format!("asking {name} for its input format"))?;
    let rate = sample_rate_hz.unwrap_or(default.sample_rate());
    let channels = default.channels();
    if channel >= usize::from(channels) {
        bail!("channel {channel} asked for, but {name} has {channels} channel(s) (channels count from 0)");
    }
    let input = Input { producer, dropped, channel, channels: usize::from(channels) };
    let config = cpal::StreamConfig { channels, sample_rate: rate, buffer_size: cpal::BufferSize::Default };
    let on_error = move |e: cpal::Error| {
        // Not the data callback: this one may allocate.
        let _ = events.try_send(CaptureEvent::Failed(format!("the input device failed: {e}")));
    };
    let stream = match default.sample_format() {
        SampleFormat::I8 => build::<i8>(&device, config, input, on_error),
        SampleFormat::I16 => build::<i16>(&device, config, input, on_error),
        SampleFormat::I32 => build::<i32>(&device, config, input, on_error),
        SampleFormat::U8 => build::<u8>(&device, config, input, on_error),
        SampleFormat::U16 => build::<u16>(&device, config, input, on_error),
        SampleFormat::F32 => build::<f32>(&device, config, input, on_error),
        SampleFormat::F64 => build::<f64>(&device, config, input, on_error),
        other => bail!("{name} delivers {other} samples, which lumisurvey does not read yet"),
    }
    .with_context(|| format!("opening {name} at {rate} Hz"))?;
    Ok((stream, name, rate, channels))
}

/// Plays the simulator in real time: every few milliseconds, renders the samples the clock says are due.
fn simulate(
    mut renderer: lumisurvey_core::sim::Renderer,
    sample_rate_hz: f64,
    mut ring: rtrb::Producer<f32>,
    stop: &AtomicBool,
    dropped: &AtomicU64,
) {
    let started = std::time::Instant::now();
    let mut produced = 0u64;
    let mut block = vec![0.0f32; (sample_rate_hz * 0.05) as usize + 1];
    while !stop.load(Ordering::Relaxed) {
        let due = (started.elapsed().as_secs_f64() * sample_rate_hz) as u64;
        let n = ((due - produced.min(due)) as usize).min(block.len());
        if n > 0 {
            renderer.fill(&mut block[..n]);
            let take = n.min(ring.slots());
            if let Ok(mut chunk) = ring.write_chunk(take) {
                let (first, second) = chunk.as_mut_slices();
                let split = first.len();
                first.copy_from_slice(&block[..split]);
                second.copy_from_slice(&block[split..take]);
                chunk.commit_all();
            }
            dropped.fetch_add((n - take) as u64, Ordering::Relaxed);
            produced += n as u64;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn find_device(host: &cpal::Host, wanted: Option<&str>) -> anyhow::Result<cpal::Device> {
    let Some(wanted) = wanted else {
        return host
            .default_input_device()
            .ok_or_else(|| anyhow!("no input device: is a microphone or sound card there?"));
    };
    let devices: Vec<cpal::Device> = host.input_devices().context("listing the input devices")?.collect();
    let matches = |d: &cpal::Device| d.to_string() == wanted || d.id().is_ok_and(|id| id.to_string() == wanted);
    if let Some(d) = devices.iter().find(|d| matches(d)) {
        return Ok(d.clone());
    }
    let names: Vec<String> = devices.iter().map(ToString::to_string).collect();
    bail!("no input device named {wanted:?}; there are: {}", names.join(", "))
}

/// What the audio callback owns.
struct Input {
    producer: rtrb::Producer<f32>,
    dropped: Arc<AtomicU64>,
    channel: usize,
    channels: usize,
}

fn build<T>(
    device: &cpal::Device,
    config: cpal::StreamConfig,
    mut input: Input,
    on_error: impl FnMut(cpal::Error) + Send + 'static,
) -> Result<cpal::Stream, cpal::Error>
where
    T: SizedSample + Send + 'static,
    f32: FromSample<T>,
{
    let data = move |data: &[T], _: &cpal::InputCallbackInfo| {
        let frames = data.len() / input.channels;
        let free = input.producer.slots();
        let take = frames.min(free);
        if let Ok(mut chunk) = input.producer.write_chunk(take) {
            let (first, second) = chunk.as_mut_slices();
            let picked = data.iter().skip(input.channel).step_by(input.channels);
            for (slot, &s) in first.iter_mut().chain(second.iter_mut()).zip(picked) {
                *slot = f32::from_sample_(s);
            }
            chunk.commit_all();
        }
        if take < frames {
            input.dropped.fetch_add((frames - take) as u64, Ordering::Relaxed);
        }
    };
    device.build_input_stream(config, data, on_error, None)
}

fn decode_loop(
    mut consumer: rtrb::Consumer<f32>,
    mut decoder: RobustDecoder,
    events: &SyncSender<CaptureEvent>,
    stop: &AtomicBool,
    limit: Option<u64>,
) {
    let mut all = Vec::new();
    let mut pending = Vec::new();
    let mut samples = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let available = consumer.slots();
        let take = limit.map_or(available, |l| available.min((l - samples) as usize));
        if take == 0 {
            std::thread::sleep(Duration::from_millis(2));
            continue;
        }
        let Ok(chunk) = consumer.read_chunk(take) else { continue };
        let (first, second) = chunk.as_slices();
        let before = pending.len();
        decoder.push(first, &mut pending);
        decoder.push(second, &mut pending);
        chunk.commit_all();
        samples += take as u64;
        if limit.is_some() {
            all.extend_from_slice(&pending[before..]);
        }
        if !pending.is_empty() {
            match events.try_send(CaptureEvent::Detections(std::mem::take(&mut pending))) {
                Ok(()) | Err(TrySendError::Disconnected(_)) => {}
                Err(TrySendError::Full(CaptureEvent::Detections(back))) => pending = back,
                Err(TrySendError::Full(_)) => {}
            }
        }
        if limit.is_some_and(|l| samples >= l) {
            let mut event = CaptureEvent::Finished(decoder.report(samples as usize, std::mem::take(&mut all)));
            // Never block: an owner that stops listening and drops the capture must not wait on this thread.
            while !stop.load(Ordering::Relaxed) {
                match events.try_send(event) {
                    Ok(()) | Err(TrySendError::Disconnected(_)) => return,
                    Err(TrySendError::Full(back)) => event = back,
                }
                std::thread::sleep(Duration::from_millis(2));
            }
            return;
        }
    }
}
