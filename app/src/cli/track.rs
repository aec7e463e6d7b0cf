//! `lumisurvey track`: where a receiver was through a recording, against a saved survey. The recording is
//! decoded once; then every step the window of frames ending there is located (`core::localize::track`), or,
//! with `--method bayes`, a particle filter weighs each step's own frames by the light-field models
//! (`core::localize::bayes::filter`).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

use anyhow::{Context, bail};
use clap::Args as ClapArgs;
use lumisurvey_core::localize::bayes::filter::{self, FilterConfig};
use lumisurvey_core::localize::track::{Step, TrackConfig, track};
use lumisurvey_core::localize::{Config, DEFAULT_FLOOR_DBFS, Map, Method};
use lumisurvey_core::survey::tally::DEFAULT_MIN_FRAMES;
use lumisurvey_core::text::Compact;
use serde::Serialize;

use super::args::number;
use super::bayes::{BayesArgs, LocateMethod, light_map};
use super::report::{DecodeOptions, decode_wav};

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// The survey to locate against.
    #[arg(long, value_name = "S.ron")]
    survey: PathBuf,
    /// The recording of the photodiode.
    #[arg(value_name = "FILE.wav")]
    file: PathBuf,
    /// knn, wknn (weighted by closeness in dB), or bayes (a particle filter on the light-field models, with
    /// what was not heard: `gp fit` first).
    #[arg(long, value_enum, value_name = "M", default_value = "wknn")]
    method: LocateMethod,
    #[command(flatten)]
    bayes: BayesArgs,
    /// With --method bayes: particles.
    #[arg(long, value_name = "N", default_value_t = 2000, value_parser = clap::value_parser!(u32).range(10..=1_000_000))]
    particles: u32,
    /// With --method bayes: a typical walking speed, metres a second.
    #[arg(long, value_name = "V", default_value_t = 1.0, value_parser = number(0.01, 20.0))]
    speed_mps: f64,
    /// With --method bayes: the filter's random seed.
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
    /// Neighbours (knn, wknn).
    #[arg(short = 'k', value_name = "N", default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=1000))]
    k: u16,
    /// Seconds of frames behind each estimate (knn, wknn; bayes weighs each step's own frames).
    #[arg(long, value_name = "S", default_value_t = 2.0, value_parser = number(0.05, 3600.0))]
    window_s: f64,
    /// Seconds between estimates.
    #[arg(long, value_name = "S", default_value_t = 0.5, value_parser = number(0.01, 3600.0))]
    step_s: f64,
    /// A beacon counts in a window with at least this many good frames there.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MIN_FRAMES, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    min_frames: u32,
    /// The amplitude a beacon not heard counts as, dBFS.
    #[arg(long, value_name = "DBFS", default_value_t = DEFAULT_FLOOR_DBFS, allow_negative_numbers = true, value_parser = number(-200.0, 0.0))]
    floor_dbfs: f64,
    #[command(flatten)]
    decode: DecodeOptions,
    /// Write a CSV row a step: its time, position, floor, uncertainty and the beacons used (the position
    /// empty where nothing was heard). Without -o or --json the rows go to standard output.
    #[arg(short = 'o', long = "output", value_name = "TRACK.csv")]
    output: Option<PathBuf>,
    /// Print the windows, the located steps' count and the located steps as JSON on standard output.
    #[arg(long)]
    json: bool,
}

/// The most steps a track makes (an hour at 2 ms steps).
const MAX_STEPS: f64 = 2e6;

pub fn run(args: &Args) -> anyhow::Result<()> {
    let frames = lumisurvey_core::audio::wav::WavReader::open(&args.file, args.decode.channel())?.info().frames;
    // The survey is loaded and indexed on a thread of its own while the recording decodes: a machine of two
    // cores does both in the time of the longer.
    enum Located {
        Nearest(Box<Map>),
        Bayes(lumisurvey_core::localize::bayes::LightMap),
    }
    let load = || -> anyhow::Result<Located> {
        let survey = super::localize::load_for_locating(&args.survey)?;
        Ok(match args.method.nearest() {
            Some(_) => Located::Nearest(Box::new(Map::from_survey(&survey, args.floor_dbfs))),
            None => Located::Bayes(light_map(&args.survey, &survey, &args.bayes)?),
        })
    };
    let (map, decoded) = std::thread::scope(|scope| {
        let map = std::thread::Builder::new().name("survey".into()).spawn_scoped(scope, load);
        let decoded = super::progress::counted("decoding", frames, |done| {
            decode_wav(&args.file, &args.decode, &|n| done.store(n, Ordering::Relaxed))
                .with_context(|| args.file.display().to_string())
        });
        let map = match map {
            Ok(handle) => handle.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
            Err(e) => Err(anyhow::anyhow!("cannot start a thread: {e}")),
        };
        (map, decoded)
    });
    let (map, decoded) = (map?, decoded?);
    let duration_s = decoded.duration_s();
    if duration_s / args.step_s > MAX_STEPS {
        bail!(
            "{} s in steps of {} s is more than {} steps: a longer --step-s",
            Compact(duration_s),
            Compact(args.step_s),
            Compact(MAX_STEPS)
        );
    }
    let config = TrackConfig {
        window_s: args.window_s,
        step_s: args.step_s,
        min_frames: args.min_frames,
        locate: Config { method: args.method.nearest().unwrap_or(Method::Wknn), k: usize::from(args.k) },
    };
    let steps = match &map {
        Located::Nearest(map) => track(map, &decoded.detections, duration_s, &config),
        Located::Bayes(map) => {
            let filter =
                FilterConfig { particles: args.particles as usize, speed_mps: args.speed_mps, seed: args.seed };
            if !filter::smooths(filter.particles, duration_s, args.step_s) {
                note!(
                    "note: {} particles over {} steps are more than a track smooths: filtered only (fewer --particles \
                     or a longer --step-s to smooth)",
                    filter.particles,
                    (duration_s / args.step_s).round()
                );
            }
            filter::track(map, &decoded.detections, duration_s, &config, &filter)
        }
    };
    let located = steps.iter().filter(|s| s.estimate.is_some()).count();
    let how = match args.method {
        LocateMethod::Bayes => format!("{} particles, each step's own frames", args.particles),
        method => format!("{method:?}, k = {}, windows of {} s", args.k, Compact(args.window_s)),
    };
    note!(
        "{}: {:.2} s, {} steps of {} s, {located} located ({how})",
        args.file.display(),
        duration_s,
        steps.len(),
        Compact(args.step_s)
    );
    if let Some(path) = &args.output {
        crate::files::write_atomically(path, track_csv(&steps).as_bytes())?;
        note!("wrote {}: {} rows", path.display(), steps.len());
    }
    if args.json {
        say!("{}", serde_json::to_string(&json(&steps)).context("writing JSON")?);
    } else if args.output.is_none() {
        say!("{}", track_csv(&steps).trim_end());
    }
    Ok(())
}

/// A time on the step grid without the float's noise (1.5, not 1.5000000000000002).
fn tidy(t_s: f64) -> f64 {
    super::round(t_s, 6)
}

/// The beacons a step used, `;`-separated.
fn beacons(step: &Step) -> String {
    step.heard.iter().map(|(id, _)| id.to_string()).collect::<Vec<_>>().join(";")
}

fn track_csv(steps: &[Step]) -> String {
    let mut out = String::from("t_s,x_m,y_m,z_m,floor,uncertainty_m,beacons\n");
    for s in steps {
        let t = tidy(s.t_s);
        let _ = match &s.estimate {
            Some(e) => {
                let (x, y, z) = e.position_m;
                let floor = lumisurvey_core::survey::csv::field(&e.floor);
                writeln!(out, "{t},{x:.3},{y:.3},{z:.3},{floor},{:.3},{}", e.uncertainty_m, beacons(s))
            }
            None => writeln!(out, "{t},,,,,,{}", beacons(s)),
        };
    }
    out
}

#[derive(Debug, Serialize)]
struct JsonTrack<'a> {
    windows: usize,
    located: usize,
    track: Vec<JsonStep<'a>>,
}

#[derive(Debug, Serialize)]
struct JsonStep<'a> {
    t_s: f64,
    x_m: f64,
    y_m: f64,
    z_m: f64,
    floor: &'a str,
    uncertainty_m: f64,
    beacons: Vec<String>,
    /// `--method bayes`: the covariance's one-sigma ellipse in the plane.
    #[serde(skip_serializing_if = "Option::is_none")]
    ellipse: Option<JsonEllipse>,
}

#[derive(Debug, Serialize)]
struct JsonEllipse {
    semi_major_m: f64,
    semi_minor_m: f64,
    /// Of the major axis, from +x towards +y.
    angle_deg: f64,
}

fn json(steps: &[Step]) -> JsonTrack<'_> {
    let track: Vec<JsonStep<'_>> = steps
        .iter()
        .filter_map(|s| {
            let e = s.estimate.as_ref()?;
            let r = |v: f64| super::round(v, 4);
            Some(JsonStep {
                t_s: tidy(s.t_s),
                x_m: r(e.position_m.0),
                y_m: r(e.position_m.1),
                z_m: r(e.position_m.2),
                floor: &e.floor,
                uncertainty_m: r(e.uncertainty_m),
                beacons: s.heard.iter().map(|(id, _)| id.to_string()).collect(),
                ellipse: e.ellipse.map(|e| JsonEllipse {
                    semi_major_m: r(e.semi_major_m),
                    semi_minor_m: r(e.semi_minor_m),
                    angle_deg: super::round(e.angle_deg, 2),
                }),
            })
        })
        .collect();
    JsonTrack { windows: steps.len(), located: track.len(), track }
}
