//! `lumisurvey simulate audio`: a WAV of one beacon as the photodiode on a sound card would record it.
//! `lumisurvey simulate survey`: a surveyed room with lamps on its ceiling, and query points; by default each
//! point recorded (every lamp summed at the photodiode) and decoded, `--ideal` by the per-lamp model.
//! `lumisurvey simulate walk`: a WAV of a receiver walking through that room, and where it was.
//! `lumisurvey simulate image` (in `simulate_image.rs`): a rolling-shutter photo of beacons.
//! `lumisurvey simulate light-field`: the paper's scan of one lamp's light (a photodiode carried through a box
//! in front of it), as a survey of one beacon.

use std::path::PathBuf;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};

use super::args::number;
use crate::words::count;
use lumisurvey_core::audio::wav::{SampleFormat, WavRecorder};
use lumisurvey_core::audio::{CHIP_RATE_LIMITS_HZ, DEFAULT_CANCELLATIONS, MAX_CANCELLATIONS};
use lumisurvey_core::frame::{BeaconId, CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, Mode};
use lumisurvey_core::sim::{AudioScenario, Beacon};
use lumisurvey_core::text::{Compact, Escaped};

#[derive(Debug, Subcommand)]
pub enum Simulate {
    /// A WAV of one beacon through the optical channel, photodiode and sound card.
    Audio(AudioArgs),
    /// A survey of a room with lamps on its ceiling, each point recorded and decoded, and query points.
    Survey(SurveyArgs),
    /// A WAV of a receiver walking through that room under its lamps, and the path it took.
    Walk(WalkArgs),
    /// Readings of one lamp's light through a box in front of it (the paper's Section VI scan), as a survey.
    LightField(LightFieldArgs),
    /// A rolling-shutter photo of beacons: a lit wall, or lamps seen directly.
    Image(super::simulate_image::ImageArgs),
}

#[derive(Debug, Args)]
pub struct LightFieldArgs {
    /// The survey to write (RON): one beacon, 0x0101, at the origin facing +x; a fingerprint a reading.
    #[arg(short = 'o', long = "output", value_name = "S.ron")]
    output: PathBuf,
    /// Readings (the paper took 1389).
    #[arg(long, value_name = "N", default_value_t = 1389, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    points: u32,
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
}

/// The simulated room, as `simulate survey` and `simulate walk` take it: the same options give the same
/// lamps on the same clocks.
#[derive(Debug, Clone, Args)]
pub struct RoomArgs {
    /// The room's width and depth, metres.
    #[arg(long, value_name = "WxH", default_value = "10x8")]
    room: String,
    /// Lamps on the ceiling, on the most nearly square grid.
    #[arg(long, value_name = "N", default_value_t = 6, value_parser = clap::value_parser!(u16).range(1..=10_000))]
    beacons: u16,
    /// The room's seed: the lamps' clocks and every noise.
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
}

impl RoomArgs {
    /// The scene these options describe, with the room's sides checked.
    fn scene(&self) -> anyhow::Result<lumisurvey_core::sim::SurveyScene> {
        let Some((w, h)) =
            self.room.split_once(['x', 'X']).and_then(|(w, h)| Some((w.parse::<f64>().ok()?, h.parse::<f64>().ok()?)))
        else {
            bail!("--room {:?} is not WIDTHxDEPTH in metres, as 10x8", self.room);
        };
        if !(w.is_finite() && h.is_finite() && (1.0..=10_000.0).contains(&w) && (1.0..=10_000.0).contains(&h)) {
            bail!("--room {}: both sides must be from 1 m to 10 km", Escaped(&self.room));
        }
        Ok(lumisurvey_core::sim::SurveyScene {
            width_m: w,
            depth_m: h,
            beacons: usize::from(self.beacons),
            seed: self.seed,
            ..Default::default()
        })
    }
}

#[derive(Debug, Args)]
pub struct SurveyArgs {
    /// The survey to write (RON).
    #[arg(short = 'o', long = "output", value_name = "S.ron")]
    output: PathBuf,
    #[command(flatten)]
    room: RoomArgs,
    /// Spacing of the surveyed grid, metres.
    #[arg(long, value_name = "G", default_value_t = 0.5, value_parser = number(0.01, 1000.0))]
    grid_m: f64,
    /// Seconds recorded at each point (not with --ideal).
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = number(0.1, 60.0), conflicts_with = "ideal")]
    dwell_s: f64,
    /// Each lamp heard by itself (its channel's level plus --noise-db), as no photodiode hears them: for
    /// comparison, and for maps too large to record.
    #[arg(long)]
    ideal: bool,
    /// Beacons the decoder cancels in turn to hear the weaker ones under them (manchester), 0 for none.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_CANCELLATIONS as u8, value_parser = clap::value_parser!(u8).range(0..=MAX_CANCELLATIONS as i64), conflicts_with = "ideal")]
    cancel: u8,
    /// With --ideal: the standard deviation of the noise on each amplitude, dB (default 2).
    #[arg(long, value_name = "D", requires = "ideal", value_parser = number(0.0, 30.0))]
    noise_db: Option<f64>,
    /// With --ideal: a beacon weaker than this at a point is not heard there, dBFS (default -70).
    #[arg(long, value_name = "DBFS", requires = "ideal", allow_negative_numbers = true, value_parser = number(-200.0, 0.0))]
    detection_dbfs: Option<f64>,
    /// Also write query points at random places, with their true positions, as wide CSV.
    #[arg(long, value_name = "Q.csv")]
    queries: Option<PathBuf>,
    /// How many query points.
    #[arg(long, value_name = "N", default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    query_count: u32,
}

#[derive(Debug, Args)]
pub struct WalkArgs {
    /// The WAV file to write (16-bit, 48 kHz).
    #[arg(short = 'o', long = "output", value_name = "OUT.wav")]
    output: PathBuf,
    /// Also write where the receiver was every 0.1 s: `t_s,x_m,y_m,z_m`.
    #[arg(long, value_name = "T.csv")]
    truth: Option<PathBuf>,
    #[command(flatten)]
    room: RoomArgs,
    #[arg(long, value_name = "S", default_value_t = 60.0, value_parser = number(1.0, 3600.0))]
    seconds: f64,
    /// Walking speed, metres a second.
    #[arg(long, value_name = "M/S", default_value_t = 0.8, value_parser = number(0.05, 5.0))]
    speed_mps: f64,
    /// The path's seed (the room's is --seed).
    #[arg(long, value_name = "N", default_value_t = 1)]
    walk_seed: u64,
}

#[derive(Debug, Args)]
pub struct AudioArgs {
    /// The WAV file to write.
    #[arg(short = 'o', long = "output", value_name = "OUT.wav")]
    output: PathBuf,
    #[arg(long, value_name = "HZ", default_value_t = 48_000, value_parser = clap::value_parser!(u32).range(1000..=384_000))]
    sample_rate: u32,
    /// Nominal chip rate of manchester and nrz-pattern beacons, chips a second: one for all, or one for each
    /// beacon of --id, comma-separated.
    #[arg(long, value_name = "HZ,...", value_delimiter = ',', default_values_t = [DEFAULT_CHIP_RATE_HZ], value_parser = number(CHIP_RATE_LIMITS_HZ.0, CHIP_RATE_LIMITS_HZ.1))]
    chip_rate: Vec<f64>,
    /// manchester, nrz-pattern or tone; by default the mode of --id, else manchester.
    #[arg(long, value_name = "M")]
    mode: Option<Mode>,
    /// The beacon: 0x1234, p:0f3a9c55 or f:2500 (by default one of these, for the mode); or several, comma-
    /// separated, summed at the one photodiode (each on its own clock, at a random place in its frame).
    #[arg(long, value_name = "ID,...", value_delimiter = ',')]
    id: Vec<BeaconId>,
    /// Chip SNR of the matched filter, dB ((a/2)^2 x samples a chip / noise variance).
    #[arg(long, value_name = "DB", default_value_t = 30.0, allow_negative_numbers = true, value_parser = number(-30.0, 120.0))]
    snr_db: f64,
    /// The beacon's clock error, parts per million (20000 = 2 %); with several beacons, one for each (or one
    /// for all).
    #[arg(long, value_name = "PPM,...", default_value = "0", value_delimiter = ',', allow_hyphen_values = true, value_parser = number(-200_000.0, 200_000.0))]
    clock_ppm: Vec<f64>,
    /// Peak of a slow wander of the clock on top of --clock-ppm, parts per million.
    #[arg(long, value_name = "PPM", default_value_t = 0.0, value_parser = number(0.0, 200_000.0))]
    drift_ppm: f64,
    /// The microphone input's AC-coupling cutoff; 0 for a DC-coupled input.
    #[arg(long, value_name = "HZ", default_value_t = 10.0, value_parser = number(0.0, 1000.0))]
    hpf_hz: f64,
    /// Mains flicker of other lamps, dB above the beacon (AC power); none by default.
    #[arg(long, value_name = "DB", allow_negative_numbers = true, value_parser = number(-60.0, 60.0))]
    flicker_db: Option<f64>,
    /// Flicker frequency: 100 (50 Hz mains) or 120 (60 Hz mains).
    #[arg(long, value_name = "HZ", default_value_t = 100.0, value_parser = number(1.0, 1000.0))]
    flicker_hz: f64,
    /// The beacon's on-minus-off swing at the sound card, dB of full scale; with several beacons, one for
    /// each. --snr-db is the first beacon's.
    #[arg(long, value_name = "DB,...", default_value = "-20", value_delimiter = ',', allow_hyphen_values = true, value_parser = number(-120.0, 6.0))]
    level_dbfs: Vec<f64>,
    /// The first beacon fades by this many dB over the recording, evenly in dB (a receiver walking away); the
    /// noise stays as --snr-db sets it at the start.
    #[arg(long, value_name = "DB", default_value_t = 0.0, value_parser = number(0.0, 120.0))]
    fade_db: f64,
    /// An inverting amplifier: more light, lower sample.
    #[arg(long)]
    invert: bool,
    /// Write 32-bit float samples instead of 16-bit integers.
    #[arg(long)]
    float: bool,
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = number(0.01, 3600.0))]
    seconds: f64,
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
}

pub fn run(cmd: Simulate) -> anyhow::Result<()> {
    match cmd {
        Simulate::Audio(args) => audio(&args),
        Simulate::Survey(args) => survey(&args),
        Simulate::Walk(args) => walk(&args),
        Simulate::LightField(args) => light_field(&args),
        Simulate::Image(args) => super::simulate_image::image(&args),
    }
}

fn light_field(args: &LightFieldArgs) -> anyhow::Result<()> {
    use lumisurvey_core::sim::{LightFieldScan, light_field_survey};
    let survey = light_field_survey(&LightFieldScan::default(), args.points as usize, args.seed);
    lumisurvey_core::survey::save(&args.output, &survey)?;
    note!("{} readings of one lamp: {}", survey.fingerprints.len(), args.output.display());
    Ok(())
}

pub(super) fn default_id(mode: Mode) -> BeaconId {
    let written = match mode {
        Mode::Manchester => "0x1234",
        Mode::NrzPattern => "p:0f3a9c55",
        Mode::Tone => "f:2500",
    };
    written.parse().unwrap_or(BeaconId::Manchester(0x1234))
}

fn audio(args: &AudioArgs) -> anyhow::Result<()> {
    let fs = f64::from(args.sample_rate);
    let beacons = audio_beacons(args)?;
    if args.hpf_hz >= fs / 2.0 {
        bail!("--hpf-hz {} must be below half the sample rate", Compact(args.hpf_hz));
    }
    let mut beacons = beacons.into_iter();
    let Some((beacon, level_dbfs)) = beacons.next() else { bail!("no beacon to simulate") };
    let scenario = AudioScenario {
        sample_rate_hz: fs,
        seconds: args.seconds,
        level_dbfs,
        others: beacons.collect(),
        snr_db: Some(args.snr_db),
        flicker_db: args.flicker_db,
        flicker_hz: args.flicker_hz,
        high_pass_hz: (args.hpf_hz > 0.0).then_some(args.hpf_hz),
        inverting: args.invert,
        seed: args.seed,
        fade_db: args.fade_db,
        ..AudioScenario::new(beacon)
    };
    // Rendered and written a block at a time: an hour at 384 kHz needs no more memory than a second.
    let capture = scenario.capture();
    let total = capture.samples();
    let format = if args.float { SampleFormat::Float32 } else { SampleFormat::Int(16) };
    let bytes = total as f64 * if args.float { 4.0 } else { 2.0 };
    if bytes > f64::from(u32::MAX) - 36.0 {
        bail!(
            "{} s at {} Hz in {format} samples is {:.1} GB, more than a WAV file holds (4 GiB): fewer --seconds",
            args.seconds,
            args.sample_rate,
            bytes / 1e9
        );
    }
    write_capture(&capture, &args.output, format)?;
    let heard: Vec<String> = std::iter::once((&scenario.beacon, scenario.level_dbfs))
        .chain(scenario.others.iter().map(|(b, l)| (b, *l)))
        .map(|(b, level)| format!("{} at {} dBFS", b.id, Compact(level)))
        .collect();
    let beacons = if heard.len() == 1 { "beacon" } else { "beacons" };
    note!(
        "wrote {}: {total} samples at {} Hz ({} s), {beacons} {}, {format}",
        args.output.display(),
        args.sample_rate,
        args.seconds,
        heard.join(", ")
    );
    Ok(())
}

/// The beacons of `simulate audio` with their levels: `--id`'s (or the mode's default), each with its own
/// `--level-dbfs` and `--clock-ppm` (one clock may serve all), checked against the sample rate. Beacons after
/// the first start at a place in their frame drawn from `--seed`, as lamps switched on at different times.
fn audio_beacons(args: &AudioArgs) -> anyhow::Result<Vec<(Beacon, f64)>> {
    let ids = if args.id.is_empty() { vec![default_id(args.mode.unwrap_or_default())] } else { args.id.clone() };
    let n = ids.len();
    if n > MAX_BEACONS {
        bail!("--id names {n} beacons: at most {MAX_BEACONS} are heard at one photodiode here");
    }
    if args.level_dbfs.len() != n {
        let beacons = if n == 1 { "beacon" } else { "beacons" };
        bail!("--level-dbfs gives {} for {n} {beacons}: give a level for each, in --id's order", args.level_dbfs.len());
    }
    if args.clock_ppm.len() != n && args.clock_ppm.len() != 1 {
        bail!("--clock-ppm gives {} clocks for {n} beacons: give one for each, or one for all", args.clock_ppm.len());
    }
    if args.chip_rate.len() != n && args.chip_rate.len() != 1 {
        bail!("--chip-rate gives {} rates for {n} beacons: give one for each, or one for all", args.chip_rate.len());
    }
    let fs = f64::from(args.sample_rate);
    let mut beacons = Vec::with_capacity(n);
    for (k, id) in ids.into_iter().enumerate() {
        if let Some(mode) = args.mode.filter(|&m| m != id.mode()) {
            bail!("--id {id} is a {} beacon, but --mode says {mode}", id.mode());
        }
        if ids_repeat(&beacons, id) {
            bail!("--id names {id} twice: a beacon is one lamp");
        }
        let chip_rate = args.chip_rate[k.min(args.chip_rate.len() - 1)];
        let rate = match id {
            BeaconId::Tone(hz) => 2.0 * f64::from(hz),
            _ => chip_rate,
        };
        if rate > fs / 2.0 {
            bail!(
                "a chip rate of {} chips/s is impossible at {fs} Hz: it must be at most half the sample rate",
                Compact(rate)
            );
        }
        if id.mode() != Mode::Tone && !(CHIP_RATE_RANGE_HZ.0..=CHIP_RATE_RANGE_HZ.1).contains(&chip_rate) {
            note!("--chip-rate {} is outside the 1000 to 8000 chips/s beacons use", Compact(chip_rate));
        }
        let clock_ppm = args.clock_ppm[k.min(args.clock_ppm.len() - 1)];
        if clock_ppm.abs() + args.drift_ppm > 200_000.0 {
            bail!("--clock-ppm and --drift-ppm together reach more than 200000 ppm (20 %) from the chip rate");
        }
        let beacon = Beacon { chip_rate_hz: chip_rate, clock_ppm, drift_ppm: args.drift_ppm, ..Beacon::new(id) };
        let start_chip = if k == 0 { 0.0 } else { unit(args.seed, k) * beacon.period_chips().len() as f64 };
        beacons.push((Beacon { start_chip, ..beacon }, args.level_dbfs[k.min(args.level_dbfs.len() - 1)]));
    }
    Ok(beacons)
}

/// The most beacons `simulate audio` sums: a ceiling's lamps in one photodiode's view, with room to spare
/// (each costs its share of the render, and the file's note names each).
const MAX_BEACONS: usize = 64;

fn ids_repeat(beacons: &[(Beacon, f64)], id: BeaconId) -> bool {
    beacons.iter().any(|(b, _)| b.id == id)
}

/// A number in `0..1` from `seed` and `k` (splitmix64): the same options give the same file.
fn unit(seed: u64, k: usize) -> f64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(k as u64 + 1));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Renders `capture` into `path` a block at a time: an hour at 384 kHz needs no more memory than a second.
fn write_capture(
    capture: &lumisurvey_core::sim::Capture,
    path: &std::path::Path,
    format: SampleFormat,
) -> anyhow::Result<()> {
    let total = capture.samples();
    let sample_rate = capture.sample_rate_hz.round() as u32;
    let mut out = WavRecorder::create_as(path, sample_rate, format).context("writing the simulated capture")?;
    let mut renderer = capture.renderer();
    let mut block = vec![0.0f32; 1 << 16];
    let mut written = 0;
    super::progress::counted("rendering", total as u64, |done| -> anyhow::Result<()> {
        while written < total {
            let n = block.len().min(total - written);
            renderer.fill(&mut block[..n]);
            out.write(&block[..n]).context("writing the simulated capture")?;
            written += n;
            done.store(written as u64, std::sync::atomic::Ordering::Relaxed);
        }
        Ok(())
    })?;
    out.finish().context("writing the simulated capture")?;
    Ok(())
}

/// The most grid points `simulate survey` makes: a million fingerprints, a campus.
const MAX_SURVEY_POINTS: f64 = 2e6;
/// The most point-beacon pairs the ideal model computes (a few seconds' work, and what memory holds).
const MAX_SURVEY_PAIRS: f64 = 5e7;
/// The most lamp-samples a rendered survey renders (points and queries x lamps x samples a dwell): about
/// ten minutes on two cores.
const MAX_RENDERED_SAMPLES: f64 = 1e11;

fn survey(args: &SurveyArgs) -> anyhow::Result<()> {
    let mut scene = args.room.scene()?;
    let (w, h) = (scene.width_m, scene.depth_m);
    if args.grid_m > w.min(h) {
        bail!(
            "--grid-m {} is wider than the room's {} m side: no point would lie inside it",
            Compact(args.grid_m),
            w.min(h)
        );
    }
    let points = (w / args.grid_m).floor() * (h / args.grid_m).floor();
    if points > MAX_SURVEY_POINTS {
        bail!(
            "--grid-m {} gives {} points over a {w} x {h} m room; at most {MAX_SURVEY_POINTS} are simulated",
            Compact(args.grid_m),
            Compact(points)
        );
    }
    let queries = if args.queries.is_some() { f64::from(args.query_count) } else { 0.0 };
    let beacons = f64::from(args.room.beacons);
    let work = points.max(queries) * beacons;
    if args.ideal && work > MAX_SURVEY_PAIRS {
        bail!(
            "{} points (or queries) x {} beacons is {} pairs to simulate; at most {} are (a larger --grid-m or fewer --beacons)",
            Compact(points.max(queries)),
            args.room.beacons,
            Compact(work),
            Compact(MAX_SURVEY_PAIRS)
        );
    }
    let rendered = (points + queries) * beacons * args.dwell_s * scene.recording.sample_rate_hz;
    if !args.ideal && rendered > MAX_RENDERED_SAMPLES {
        bail!(
            "recording {} points (and queries) for {} s each under {} lamps is {} lamp-samples to render; at most {} are (a larger --grid-m, a shorter --dwell-s, or --ideal)",
            Compact(points + queries),
            Compact(args.dwell_s),
            args.room.beacons,
            Compact(rendered),
            Compact(MAX_RENDERED_SAMPLES)
        );
    }
    scene.grid_m = args.grid_m;
    scene.noise_db = args.noise_db.unwrap_or(scene.noise_db);
    scene.detection_dbfs = args.detection_dbfs.unwrap_or(scene.detection_dbfs);
    scene.recording.dwell_s = args.dwell_s;
    scene.recording.cancellations = usize::from(args.cancel);
    let survey = if args.ideal {
        scene.ideal_survey()
    } else {
        let total = scene.grid().len() as u64;
        super::progress::counted("recording", total, |done| scene.rendered_survey_counting(done))?
    };
    lumisurvey_core::survey::save(&args.output, &survey)?;
    let heard_nothing = scene.grid().len() - survey.fingerprints.len();
    note!(
        "wrote {}: {}, {}, a {w} x {h} m room{}",
        args.output.display(),
        count(survey.fingerprints.len(), "fingerprint", "fingerprints"),
        count(survey.beacons.len(), "beacon", "beacons"),
        if heard_nothing > 0 {
            format!(" ({} heard no beacon)", count(heard_nothing, "point", "points"))
        } else {
            String::new()
        }
    );
    if let Some(path) = &args.queries {
        let n = args.query_count as usize;
        let queries = if args.ideal { scene.ideal_queries(n) } else { scene.rendered_queries(n)? };
        write_queries(path, &survey, &queries)?;
    }
    Ok(())
}

/// Query points as wide CSV, with their true positions.
fn write_queries(
    path: &std::path::Path,
    survey: &lumisurvey_core::survey::Survey,
    queries: &[lumisurvey_core::sim::SimulatedQuery],
) -> anyhow::Result<()> {
    let ids: Vec<BeaconId> = survey.beacons.iter().map(|b| b.id).collect();
    let mut text = String::from("x_m,y_m,z_m");
    for id in &ids {
        text.push_str(&format!(",{id}"));
    }
    text.push('\n');
    for q in queries {
        let (x, y, z) = q.position_m;
        text.push_str(&format!("{x},{y},{z}"));
        for id in &ids {
            text.push(',');
            if let Some((_, a)) = q.heard.iter().find(|(h, _)| h == id) {
                text.push_str(&format!("{a}"));
            }
        }
        text.push('\n');
    }
    crate::files::write_atomically(path, text.as_bytes())?;
    note!("wrote {}: {} queries with their true positions", path.display(), queries.len());
    Ok(())
}

fn walk(args: &WalkArgs) -> anyhow::Result<()> {
    let scene = args.room.scene()?;
    let walk = scene.random_walk(args.seconds, args.speed_mps, args.walk_seed);
    let capture = scene.walk_capture(&walk, args.seconds, args.room.seed ^ args.walk_seed.rotate_left(32));
    write_capture(&capture, &args.output, SampleFormat::Int(16))?;
    note!(
        "wrote {}: {} s of a walk at {} m/s through a {} x {} m room under {} lamps",
        args.output.display(),
        args.seconds,
        args.speed_mps,
        scene.width_m,
        scene.depth_m,
        args.room.beacons
    );
    if let Some(path) = &args.truth {
        let mut text = String::from("t_s,x_m,y_m,z_m\n");
        let steps = (args.seconds * 10.0).round() as usize;
        for i in 0..=steps {
            let t = i as f64 / 10.0;
            let [x, y, z] = walk.pose_at(t).position_m;
            text.push_str(&format!("{t:.1},{x:.4},{y:.4},{z:.4}\n"));
        }
        crate::files::write_atomically(path, text.as_bytes())?;
        note!("wrote {}: where the receiver was every 0.1 s", path.display());
    }
    Ok(())
}
