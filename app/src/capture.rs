//! Live capture from a sound card input, shared by the window and `lumisurvey listen`.
//!
//! The cpal callback only converts the chosen channel to `f32` and pushes it into a wait-free ring (rtrb);
//! what does not fit is counted in an atomic, never waited for. A named decode thread drains the ring into
//! core's streaming decoder and sends what it finds over a bounded channel. The callback never locks,
//! allocates, logs or decodes.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use cpal::{FromSample, SampleFormat, SizedSample};
use lumisurvey_core::audio::wav::WavRecorder;
use lumisurvey_core::audio::{ChipMark, DecoderConfig, Detection, Report, RobustDecoder};
use lumisurvey_core::sim;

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
#[derive(Debug, Clone)]
pub enum Source {
    /// A sound card input: by name or ID (`None` for the default input), at a rate (`None` for its default).
    Device { name: Option<String>, sample_rate_hz: Option<u32> },
    /// core's simulator, played in real time (its duration is ignored: it plays until stopped).
    Simulated(sim::Capture),
    /// A WAV file's samples, played in real time.
    Wav(WavSource),
}

/// A WAV file loaded for replay, and the controls of its player.
#[derive(Debug, Clone)]
pub struct WavSource {
    pub path: PathBuf,
    pub samples: Arc<[f32]>,
    pub sample_rate_hz: u32,
    pub player: Arc<Player>,
}

impl WavSource {
    pub fn new(path: PathBuf, audio: lumisurvey_core::audio::wav::WavAudio) -> Self {
        Self { path, samples: audio.samples.into(), sample_rate_hz: audio.sample_rate_hz, player: Arc::default() }
    }

    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / f64::from(self.sample_rate_hz)
    }
}

/// What a running WAV replay is told, and where it is. Shared between the window and the player thread.
#[derive(Debug, Default)]
pub struct Player {
    paused: AtomicBool,
    looping: AtomicBool,
    /// A position asked for, in samples; `u64::MAX` for none.
    seek: AtomicU64,
    /// The next sample the player will play.
    position: AtomicU64,
    /// The end was reached without looping.
    ended: AtomicBool,
    /// Samples played so far: the capture's own count (a file's samples are all it plays).
    played: AtomicU64,
    /// Times the file started over.
    loops: AtomicU64,
    /// The capture samples at which the last few seams fell (a loop's start, a seek): the signal jumps
    /// there, and a frame across one is the replay's doing, not the beacon's.
    seams: std::sync::Mutex<std::collections::VecDeque<u64>>,
}

/// How many seams are remembered.
const SEAMS_KEPT: usize = 16;

impl Player {
    pub fn set_paused(&self, paused: bool) {
        self.paused.store(paused, Ordering::Relaxed);
    }

    pub fn is_paused(&self) -> bool {
        self.paused.load(Ordering::Relaxed)
    }

    pub fn set_looping(&self, looping: bool) {
        self.looping.store(looping, Ordering::Relaxed);
    }

    pub fn is_looping(&self) -> bool {
        self.looping.load(Ordering::Relaxed)
    }

    /// Plays on from `sample` (and from the start again after the end).
    pub fn seek(&self, sample: u64) {
        self.ended.store(false, Ordering::Relaxed);
        self.seek.store(sample, Ordering::Relaxed);
    }

    pub fn position(&self) -> u64 {
        self.position.load(Ordering::Relaxed)
    }

    pub fn has_ended(&self) -> bool {
        self.ended.load(Ordering::Relaxed)
    }

    /// Times the file has started over from its end.
    pub fn loops(&self) -> u64 {
        self.loops.load(Ordering::Relaxed)
    }

    /// Where the replay is in the file, as the window says it: `file time 1.25 s of 6.00 s, loop 3`
    /// (the first pass is loop 1).
    pub fn file_time_text(&self, wav: &WavSource) -> String {
        let fs = f64::from(wav.sample_rate_hz.max(1));
        format!(
            "file time {:.2} s of {:.2} s, loop {}",
            self.position() as f64 / fs,
            wav.duration_s(),
            self.loops() + 1
        )
    }

    /// Whether a seam falls between capture samples `from` and `to`.
    pub fn seam_between(&self, from: f64, to: f64) -> bool {
        self.seams.lock().is_ok_and(|s| s.iter().any(|&seam| (from..=to).contains(&(seam as f64))))
    }

    fn mark_seam(&self, at: u64) {
        if let Ok(mut seams) = self.seams.lock() {
            if seams.len() == SEAMS_KEPT {
                seams.pop_front();
            }
            seams.push_back(at);
        }
    }
}

/// What to capture and how to decode it.
#[derive(Debug, Clone)]
pub struct CaptureConfig {
    pub source: Source,
    /// The channel decoded, from 0.
    pub channel: usize,
    /// The decoder's settings; its sample rate is replaced by the device's.
    pub decoder: DecoderConfig,
    /// Stop after this many samples, counted from the first that arrives; `None` to run until stopped.
    pub sample_limit_s: Option<f64>,
    /// Keep the last seconds of samples, chips and detections in a [`Scope`] for a window to draw.
    pub scope_s: Option<f64>,
}

/// Called by the decode thread when it has sent an event (the window's `request_repaint`).
pub type Waker = Arc<dyn Fn() + Send + Sync>;

/// The last seconds of what the decode thread saw, for the window: samples, chips and detections, by
/// absolute sample index from the capture's first sample. The decode thread holds the lock only to append;
/// a reader should `try_lock` and draw its last copy when that fails, so the window never waits on it.
#[derive(Debug)]
pub struct Scope {
    pub sample_rate_hz: f64,
    samples: Vec<f32>,
    /// Samples ever appended.
    written: u64,
    chips: VecDeque<ChipMark>,
    detections: VecDeque<Detection>,
}

impl Scope {
    fn new(sample_rate_hz: f64, seconds: f64) -> Self {
        let capacity = ((seconds * sample_rate_hz).ceil() as usize).max(1024);
        Self {
            sample_rate_hz,
            samples: vec![0.0; capacity],
            written: 0,
            chips: VecDeque::new(),
            detections: VecDeque::new(),
        }
    }

    fn append(&mut self, samples: &[f32], chips: &[ChipMark], detections: &[Detection]) {
        let capacity = self.samples.len();
        for part in samples.chunks(capacity) {
            let at = (self.written % capacity as u64) as usize;
            let first = part.len().min(capacity - at);
            self.samples[at..at + first].copy_from_slice(&part[..first]);
            self.samples[..part.len() - first].copy_from_slice(&part[first..]);
            self.written += part.len() as u64;
        }
        let oldest = self.oldest() as f64;
        self.chips.extend(chips);
        while self.chips.front().is_some_and(|c| c.start_sample < oldest) {
            self.chips.pop_front();
        }
        self.detections.extend(detections);
        let oldest_s = oldest / self.sample_rate_hz;
        while self.detections.front().is_some_and(|d| d.t_s < oldest_s) {
            self.detections.pop_front();
        }
    }

    /// Samples ever captured: the index of the next one.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// The oldest sample still held.
    pub fn oldest(&self) -> u64 {
        self.written.saturating_sub(self.samples.len() as u64)
    }

    /// Copies samples `from..to` (clamped to what is held) into `out`; returns the first index copied.
    pub fn copy_samples(&self, from: u64, to: u64, out: &mut Vec<f32>) -> u64 {
        let (from, to) = (from.max(self.oldest()), to.min(self.written));
        out.clear();
        let capacity = self.samples.len() as u64;
        let mut n = from;
        while n < to {
            let at = (n % capacity) as usize;
            let len = ((to - n) as usize).min(self.samples.len() - at);
            out.extend_from_slice(&self.samples[at..at + len]);
            n += len as u64;
        }
        from
    }

    /// The chips that start in `from..to` (samples).
    pub fn chips_in(&self, from: f64, to: f64) -> impl Iterator<Item = &ChipMark> {
        let first = self.chips.partition_point(|c| c.start_sample < from);
        self.chips.range(first..).take_while(move |c| c.start_sample < to)
    }

    /// The detections whose frames start in `from_s..to_s`.
    pub fn detections_in(&self, from_s: f64, to_s: f64) -> impl Iterator<Item = &Detection> {
        self.detections.iter().filter(move |d| d.t_s >= from_s && d.t_s < to_s)
    }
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
    Finished(Box<Report>),
    /// Writing the recording failed; it has stopped, and what was written before is kept.
    RecordingFailed(String),
}

/// What produces the samples: a device's stream, or a thread playing the simulator or a file.
enum Producer {
    /// The stream, taken when the capture is dropped.
    Device(Option<cpal::Stream>),
    Thread(Option<JoinHandle<()>>),
}

/// A running capture. Dropping it stops the stream and the decode thread.
pub struct Capture {
    producer: Producer,
    stop: Arc<AtomicBool>,
    /// Set by the decode thread when the device went silent after delivering samples.
    stalled: Arc<AtomicBool>,
    dropped: Arc<AtomicU64>,
    decode: Option<JoinHandle<()>>,
    events: Receiver<CaptureEvent>,
    scope: Option<Arc<Mutex<Scope>>>,
    /// New settings for the simulator thread.
    simulation: Option<SyncSender<sim::Capture>>,
    /// When a real-time producer (simulator) started: its sample `n` is due at `started + n / Fs`.
    clock: Option<(Instant, f64)>,
    /// The recording the decode thread writes the samples to, if one runs.
    recording: Arc<Mutex<Option<WavRecorder>>>,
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
/// How long a device that has delivered samples may go silent before the capture counts it as failed (a
/// sound card delivers every few milliseconds; a sound server starting up takes up to 2 s, but that is
/// before the first sample).
pub const DEVICE_STALL_LIMIT: Duration = Duration::from_secs(3);

impl Capture {
    /// Opens the source and starts capturing and decoding; `waker` is called after each event is sent.
    pub fn start(config: &CaptureConfig, waker: Option<Waker>) -> anyhow::Result<Self> {
        let (ring_in, ring_out) = rtrb::RingBuffer::<f32>::new(RING_SAMPLES);
        let dropped = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (events_tx, events) = sync_channel(EVENT_QUEUE);
        let feed = Feed { ring: ring_in, stop: Arc::clone(&stop), dropped: Arc::clone(&dropped) };
        let Opened { producer, name, sample_rate_hz, channels, simulation, clock } = match &config.source {
            Source::Device { name, sample_rate_hz } => {
                let (stream, name, rate, channels) = open_device(
                    name.as_deref(),
                    *sample_rate_hz,
                    config.channel,
                    (feed.ring, feed.dropped),
                    events_tx.clone(),
                    waker.clone(),
                )?;
                let producer = Producer::Device(Some(stream));
                Opened { producer, name, sample_rate_hz: rate, channels, simulation: None, clock: None }
            }
            Source::Simulated(capture) => start_simulator(capture, config.channel, feed)?,
            Source::Wav(wav) => start_wav_player(wav, config.channel, feed)?,
        };
        let decoder_config = DecoderConfig { sample_rate_hz: f64::from(sample_rate_hz), ..config.decoder }
            .check()
            .map_err(|e| anyhow!(e))?;
        let limit = config.sample_limit_s.map(|s| (s * f64::from(sample_rate_hz)).round() as u64);
        let decoder = RobustDecoder::new(&decoder_config);
        let scope = config.scope_s.map(|s| Arc::new(Mutex::new(Scope::new(f64::from(sample_rate_hz), s))));
        let thread_stop = Arc::clone(&stop);
        let stalled = Arc::new(AtomicBool::new(false));
        let started_tx = events_tx.clone();
        let recording = Arc::new(Mutex::new(None));
        let outlet = Outlet {
            events: events_tx,
            waker,
            scope: scope.clone(),
            recording: Arc::clone(&recording),
            stalled: Arc::clone(&stalled),
        };
        // A device that stops delivering (its sound server killed, a USB input pulled out) often reports
        // nothing through cpal: silence from it, once samples have flowed, is the failure.
        let stall = matches!(config.source, Source::Device { .. }).then_some(DEVICE_STALL_LIMIT);
        let decode = std::thread::Builder::new()
            .name("decode".into())
            .spawn(move || decode_loop(ring_out, decoder, &outlet, &thread_stop, (limit, stall)))
            .context("starting the decode thread")?;
        // The queue is empty this early, and nothing is decoded before the stream plays.
        let _ = started_tx.try_send(CaptureEvent::Started { device: name.clone(), sample_rate_hz, channels });
        let capture = Self {
            producer,
            stop,
            stalled,
            dropped,
            decode: Some(decode),
            events,
            scope,
            simulation,
            clock,
            recording,
        };
        if let Producer::Device(Some(stream)) = &capture.producer {
            stream.play().with_context(|| format!("starting the capture from {name}"))?;
        }
        Ok(capture)
    }

    /// What the decode thread keeps for drawing, if asked for.
    pub fn scope(&self) -> Option<&Arc<Mutex<Scope>>> {
        self.scope.as_ref()
    }

    /// Gives a simulated source new settings (of the same sample rate); nothing for other sources. Beacons
    /// whose codes and clocks are unchanged play on; otherwise the simulation starts again.
    pub fn update_simulation(&self, capture: sim::Capture) {
        if let Some(tx) = &self.simulation {
            let _ = tx.try_send(capture);
        }
    }

    /// Starts writing every sample captured from now on to a 16-bit WAV file at `path`.
    pub fn start_recording(&self, path: &std::path::Path) -> anyhow::Result<()> {
        let rate = self.scope.as_ref().and_then(|s| s.lock().ok().map(|s| s.sample_rate_hz));
        let Some(rate) = rate else { bail!("this capture keeps no samples to record") };
        let recorder = WavRecorder::create(path, rate.round() as u32)?;
        let mut slot = self.recording.lock().map_err(|_| anyhow!("the decode thread failed"))?;
        if slot.is_some() {
            bail!("a recording already runs");
        }
        *slot = Some(recorder);
        Ok(())
    }

    /// Completes the recording under its name; `None` if none ran.
    pub fn stop_recording(&self) -> anyhow::Result<Option<PathBuf>> {
        let recorder = self.recording.lock().map_err(|_| anyhow!("the decode thread failed"))?.take();
        recorder.map(WavRecorder::finish).transpose().map_err(Into::into)
    }

    /// When sample `n` was due, for a source with a clock of its own (the simulator).
    pub fn sample_due(&self, n: f64) -> Option<Instant> {
        self.clock.map(|(started, fs)| started + Duration::from_secs_f64((n / fs).max(0.0)))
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

/// Where a producer thread puts its samples, and the flags it shares with the capture.
struct Feed {
    ring: rtrb::Producer<f32>,
    stop: Arc<AtomicBool>,
    dropped: Arc<AtomicU64>,
}

/// A source opened: what produces its samples, what to call it, its rate and channels, and for the
/// simulator the channel of its new settings and its clock.
struct Opened {
    producer: Producer,
    name: String,
    sample_rate_hz: u32,
    channels: u16,
    simulation: Option<SyncSender<sim::Capture>>,
    clock: Option<(Instant, f64)>,
}

/// The simulator played in real time by a thread of its own, taking new settings as they come.
fn start_simulator(capture: &sim::Capture, channel: usize, feed: Feed) -> anyhow::Result<Opened> {
    if channel != 0 {
        bail!("the simulated beacon has one channel, 0; channel {channel} asked for");
    }
    let rate = capture.sample_rate_hz.round() as u32;
    let renderer = capture.renderer();
    let Feed { ring, stop, dropped } = feed;
    let (settings_tx, settings) = sync_channel(4);
    let started = Instant::now();
    let thread = std::thread::Builder::new()
        .name("simulator".into())
        .spawn(move || {
            let mut renderer = renderer;
            let mut render = |out: &mut [f32]| {
                if let Some(new) = settings.try_iter().last() {
                    update_renderer(&mut renderer, new);
                }
                renderer.fill(out);
                out.len()
            };
            play_in_real_time(&mut render, f64::from(rate), started, ring, &stop, &dropped);
        })
        .context("starting the simulator thread")?;
    Ok(Opened {
        producer: Producer::Thread(Some(thread)),
        name: "the simulated beacon".to_owned(),
        sample_rate_hz: rate,
        channels: 1,
        simulation: Some(settings_tx),
        clock: Some((started, f64::from(rate))),
    })
}

/// A WAV file played in real time by a thread of its own, steered through its `Player`.
fn start_wav_player(wav: &WavSource, channel: usize, feed: Feed) -> anyhow::Result<Opened> {
    if channel != 0 {
        bail!("a WAV source plays the channel it was loaded with; channel {channel} asked for");
    }
    let (rate, samples, player) = (wav.sample_rate_hz, Arc::clone(&wav.samples), Arc::clone(&wav.player));
    let Feed { ring, stop, dropped } = feed;
    let thread = std::thread::Builder::new()
        .name("wav player".into())
        .spawn(move || {
            let mut render = |out: &mut [f32]| replay(&samples, &player, out);
            play_in_real_time(&mut render, f64::from(rate), Instant::now(), ring, &stop, &dropped);
        })
        .context("starting the WAV player thread")?;
    let name =
        wav.path.file_name().map_or_else(|| wav.path.display().to_string(), |n| n.to_string_lossy().into_owned());
    Ok(Opened {
        producer: Producer::Thread(Some(thread)),
        name,
        sample_rate_hz: rate,
        channels: 1,
        simulation: None,
        clock: None,
    })
}

impl Drop for Capture {
    fn drop(&mut self) {
        // A recording still running is completed, not lost (its owner should have stopped it to hear why
        // a completion failed).
        if let Err(e) = self.stop_recording() {
            log::error!("{e:#}");
        }
        self.stop.store(true, Ordering::Relaxed);
        match &mut self.producer {
            Producer::Device(stream) => match stream.take() {
                // A device that went silent may have left its driver's thread stuck for good (ALSA's pulse
                // plugin deadlocks when its server dies): dropping the stream would join that thread and
                // hang the window or the command, so the stream is let go instead.
                Some(stream) if self.stalled.load(Ordering::Relaxed) => std::mem::forget(stream),
                Some(stream) => close_within(stream, STREAM_CLOSE_LIMIT),
                None => {}
            },
            Producer::Thread(thread) => {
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

/// How long dropping a capture waits for its device's stream to close.
const STREAM_CLOSE_LIMIT: Duration = Duration::from_millis(500);

/// Pauses and drops `stream` on a thread of its own, waiting at most `limit`: a device that died within the
/// last 3 s (before the capture counted it as failed) may hold its driver's thread stuck, and then the
/// window or the command goes on without it rather than hang.
fn close_within(stream: cpal::Stream, limit: Duration) {
    let (done_tx, done) = sync_channel::<()>(1);
    let spawned = std::thread::Builder::new().name("stream closer".into()).spawn(move || {
        let _ = stream.pause();
        drop(stream);
        let _ = done_tx.send(());
    });
    if spawned.is_ok() && done.recv_timeout(limit).is_err() {
        log::warn!("the input stream did not close within {} ms; left to its driver", limit.as_millis());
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
    waker: Option<Waker>,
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
        if events.try_send(CaptureEvent::Failed(format!("the input device failed: {e}"))).is_ok() {
            if let Some(wake) = &waker {
                wake();
            }
        }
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

/// Applies new simulator settings: in place if the beacons are the same, else from a new renderer.
fn update_renderer(renderer: &mut sim::Renderer, new: sim::Capture) {
    let old = renderer.capture_mut();
    let same_beacons = old.sources.len() == new.sources.len()
        && old.sources.iter().zip(&new.sources).all(|(a, b)| a.beacon == b.beacon)
        && old.sample_rate_hz == new.sample_rate_hz;
    if same_beacons {
        *old = new;
    } else {
        *renderer = new.renderer();
    }
}

/// Fills `out` from a WAV file at the player's position, following its controls; returns how many samples
/// it played (none while paused or past the end).
fn replay(samples: &[f32], player: &Player, out: &mut [f32]) -> usize {
    let played = player.played.load(Ordering::Relaxed);
    let seek = player.seek.swap(u64::MAX, Ordering::Relaxed);
    if seek != u64::MAX {
        player.position.store(seek.min(samples.len() as u64), Ordering::Relaxed);
        player.mark_seam(played);
    }
    if player.is_paused() || samples.is_empty() {
        return 0;
    }
    let mut at = player.position() as usize;
    let mut filled = 0;
    while filled < out.len() {
        if at >= samples.len() {
            if !player.is_looping() {
                player.ended.store(true, Ordering::Relaxed);
                break;
            }
            at = 0;
            player.loops.fetch_add(1, Ordering::Relaxed);
            player.mark_seam(played + filled as u64);
        }
        let n = (out.len() - filled).min(samples.len() - at);
        out[filled..filled + n].copy_from_slice(&samples[at..at + n]);
        filled += n;
        at += n;
    }
    player.position.store(at as u64, Ordering::Relaxed);
    player.played.fetch_add(filled as u64, Ordering::Relaxed);
    filled
}

/// Plays a producer in real time from `started`: every few milliseconds, asks `render` for the samples the
/// clock says are due. A producer that gives fewer (paused) is not owed them later.
fn play_in_real_time(
    render: &mut dyn FnMut(&mut [f32]) -> usize,
    sample_rate_hz: f64,
    started: Instant,
    mut ring: rtrb::Producer<f32>,
    stop: &AtomicBool,
    dropped: &AtomicU64,
) {
    let mut produced = 0u64;
    let mut block = vec![0.0f32; (sample_rate_hz * 0.05) as usize + 1];
    while !stop.load(Ordering::Relaxed) {
        let due = (started.elapsed().as_secs_f64() * sample_rate_hz) as u64;
        // Catch up block by block after a late wake-up (a busy machine): every due sample is played.
        while produced < due && !stop.load(Ordering::Relaxed) {
            let want = ((due - produced) as usize).min(block.len());
            let n = render(&mut block[..want]);
            let take = n.min(ring.slots());
            if let Ok(mut chunk) = ring.write_chunk(take) {
                let (first, second) = chunk.as_mut_slices();
                let split = first.len();
                first.copy_from_slice(&block[..split]);
                second.copy_from_slice(&block[split..take]);
                chunk.commit_all();
            }
            dropped.fetch_add((n - take) as u64, Ordering::Relaxed);
            if n < want {
                // Samples not given (a paused or finished file) are not owed: the clock moves on without them.
                produced = due;
            } else {
                produced += n as u64;
            }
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

/// Where the decode thread's results go.
struct Outlet {
    events: SyncSender<CaptureEvent>,
    waker: Option<Waker>,
    scope: Option<Arc<Mutex<Scope>>>,
    recording: Arc<Mutex<Option<WavRecorder>>>,
    /// Set when the device went silent after delivering samples.
    stalled: Arc<AtomicBool>,
}

impl Outlet {
    /// Appends samples to the recording, if one runs; a failure stops it and is reported.
    fn record(&self, first: &[f32], second: &[f32]) {
        let Ok(mut slot) = self.recording.lock() else { return };
        let Some(recorder) = slot.as_mut() else { return };
        if let Err(e) = recorder.write(first).and_then(|()| recorder.write(second)) {
            let message = match slot.take().map(WavRecorder::finish) {
                Some(Ok(path)) => format!("recording stopped: {e}; what came before is in {}", path.display()),
                _ => format!("recording stopped: {e}"),
            };
            let _ = self.try_send(CaptureEvent::RecordingFailed(message));
        }
    }

    fn try_send(&self, event: CaptureEvent) -> Result<(), TrySendError<CaptureEvent>> {
        self.events.try_send(event)?;
        if let Some(wake) = &self.waker {
            wake();
        }
        Ok(())
    }
}

/// Drains the ring into the decoder until `stop`, or until `limit` samples (then the report is sent), or
/// until the source has been silent for `stall` after its first sample (then the failure is sent).
fn decode_loop(
    mut consumer: rtrb::Consumer<f32>,
    mut decoder: RobustDecoder,
    outlet: &Outlet,
    stop: &AtomicBool,
    (limit, stall): (Option<u64>, Option<Duration>),
) {
    let mut all = Vec::new();
    let mut pending = Vec::new();
    let mut chips = Vec::new();
    let mut samples = 0u64;
    let mut last_sample: Option<Instant> = None;
    while !stop.load(Ordering::Relaxed) {
        let available = consumer.slots();
        let take = limit.map_or(available, |l| available.min((l - samples) as usize));
        if take == 0 {
            if let (Some(stall), Some(last)) = (stall, last_sample) {
                if last.elapsed() >= stall {
                    let message = format!(
                        "the input stopped delivering samples {:.0} s ago (unplugged, or its sound server stopped)",
                        stall.as_secs_f64()
                    );
                    // Before the event: its receiver may drop the capture at once.
                    outlet.stalled.store(true, Ordering::Relaxed);
                    send_last(outlet, stop, CaptureEvent::Failed(message));
                    return;
                }
            }
            std::thread::sleep(Duration::from_millis(2));
            continue;
        }
        last_sample = Some(Instant::now());
        let Ok(chunk) = consumer.read_chunk(take) else { continue };
        let (first, second) = chunk.as_slices();
        let before = pending.len();
        if let Some(scope) = &outlet.scope {
            chips.clear();
            decoder.push_traced(first, &mut pending, &mut chips);
            decoder.push_traced(second, &mut pending, &mut chips);
            // A poisoned lock means the window panicked while copying: nothing left to draw for.
            if let Ok(mut scope) = scope.lock() {
                scope.append(first, &[], &[]);
                scope.append(second, &chips, &pending[before..]);
            }
        } else {
            decoder.push(first, &mut pending);
            decoder.push(second, &mut pending);
        }
        outlet.record(first, second);
        chunk.commit_all();
        samples += take as u64;
        if limit.is_some() {
            all.extend_from_slice(&pending[before..]);
        }
        if !pending.is_empty() {
            match outlet.try_send(CaptureEvent::Detections(std::mem::take(&mut pending))) {
                Ok(()) | Err(TrySendError::Disconnected(_)) => {}
                Err(TrySendError::Full(CaptureEvent::Detections(back))) => pending = back,
                Err(TrySendError::Full(_)) => {}
            }
        }
        if limit.is_some_and(|l| samples >= l) {
            send_last(
                outlet,
                stop,
                CaptureEvent::Finished(Box::new(decoder.report(samples as usize, std::mem::take(&mut all)))),
            );
            return;
        }
    }
}

/// Sends the decode thread's last event, waiting for room in the queue but never blocking: an owner that
/// stops listening and drops the capture must not wait on this thread.
fn send_last(outlet: &Outlet, stop: &AtomicBool, mut event: CaptureEvent) {
    while !stop.load(Ordering::Relaxed) {
        match outlet.try_send(event) {
            Ok(()) | Err(TrySendError::Disconnected(_)) => return,
            Err(TrySendError::Full(back)) => event = back,
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
