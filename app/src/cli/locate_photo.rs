//! `lumisurvey locate-photo`: where the camera was, from the lamps one photo shows, named by a survey's
//! beacons (their positions), by their angles of arrival, as Luxapose does.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args as ClapArgs;
use lumisurvey_core::camera::pose::{self, SeenLamp};
use lumisurvey_core::camera::{self, CameraConfig, Decoder, photo};
use lumisurvey_core::frame::{BeaconId, CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode};
use lumisurvey_core::survey;
use serde_json::json;

use super::args::number;
use super::round;

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// The photo (PNG or JPEG).
    #[arg(value_name = "FILE")]
    file: PathBuf,
    /// The survey whose beacons (with positions) name the lamps.
    #[arg(long, value_name = "S.ron")]
    survey: PathBuf,
    /// The focal length in pixels of the full photo (default: the camera profile's).
    #[arg(long, value_name = "F", value_parser = number(1.0, 1e6))]
    focal_px: Option<f64>,
    /// The camera's row time, microseconds (default: the camera profile's).
    #[arg(long, value_name = "US", value_parser = number(0.1, 1000.0))]
    row_time_us: Option<f64>,
    /// Chips a second of the survey's manchester and nrz-pattern beacons.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ, value_parser = number(CHIP_RATE_RANGE_HZ.0, CHIP_RATE_RANGE_HZ.1))]
    chip_rate: f64,
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let survey = survey::load(&args.survey)?;
    let tones: Vec<f64> = survey
        .beacons
        .iter()
        .filter_map(|b| match b.id {
            BeaconId::Tone(hz) => Some(f64::from(hz)),
            _ => None,
        })
        .collect();
    // A survey of tone beacons is read as tones, one of pattern beacons as patterns, any other as Manchester
    // frames.
    let patterns: Vec<usize> = survey
        .beacons
        .iter()
        .filter_map(|b| if let BeaconId::Pattern(p) = b.id { Some(p.len()) } else { None })
        .collect();
    let mode = if !tones.is_empty() && tones.len() == survey.beacons.len() {
        Mode::Tone
    } else if !patterns.is_empty() && patterns.len() == survey.beacons.len() {
        Mode::NrzPattern
    } else {
        Mode::Manchester
    };
    let config = CameraConfig {
        mode,
        chip_rate_hz: args.chip_rate,
        row_time_s: args.row_time_us.map(|us| us * 1e-6),
        tones_hz: tones,
        pattern_bits: patterns.first().copied().unwrap_or(DEFAULT_PATTERN_BITS),
        ..CameraConfig::default()
    };
    let photo = photo::load(&args.file)?;
    let cameras = crate::cameras::load_or_warn(&crate::cameras::default_path());
    let decoded = camera::decode_photo(&photo, &config, Decoder::Robust, &cameras)?;
    let (w, h) = (photo.image.width(), photo.image.height());
    let focal = args
        .focal_px
        .or(decoded.profile.as_ref().and_then(|p| p.focal_px))
        .with_context(|| format!("the focal length of this camera is not known: give --focal-px ({w} x {h} pixels)"))?;
    let mut seen = Vec::new();
    let mut named = Vec::new();
    // One region a lamp: where two spell the same ID (a lamp and its reflection, a lamp split in two), the
    // surer one; the other would pull the fit to a place no lamp is.
    let mut beacons: Vec<_> = decoded.trace.beacons().collect();
    beacons.sort_by(|a, b| b.1.confidence.total_cmp(&a.1.confidence));
    let mut ids = std::collections::HashSet::new();
    beacons.retain(|(_, b)| ids.insert(b.id));
    for (region, beacon) in beacons {
        let position = survey.beacons.iter().find(|b| b.id == beacon.id).and_then(|b| b.position_m);
        let pixel = pose::lamp_centre(&photo.image, region.rect);
        named.push((beacon.id, pixel, position));
        if let Some((x, y, z)) = position {
            seen.push(SeenLamp { world_m: [x, y, z], pixel });
        }
    }
    let result = pose::solve(&seen, focal, [f64::from(w) / 2.0, f64::from(h) / 2.0]);
    if args.json { print_json(args, focal, &named, &result) } else { print_text(args, &named, seen.len(), &result) }
}

/// A lamp the photo names: its ID, where it is seen, and where the survey has it.
type Named = (BeaconId, [f64; 2], Option<(f64, f64, f64)>);

fn print_json(
    args: &Args,
    focal: f64,
    named: &[Named],
    result: &Result<pose::CameraPose, pose::PoseError>,
) -> anyhow::Result<()> {
    let lamps: Vec<_> = named
        .iter()
        .map(|(id, pixel, position)| {
            json!({"id": id.to_string(), "pixel": [round(pixel[0], 1), round(pixel[1], 1)],
                   "position_m": position.map(|(x, y, z)| [x, y, z])})
        })
        .collect();
    let mut out = json!({"file": args.file.display().to_string(), "focal_px": focal, "lamps": lamps});
    match result {
        Ok(p) => {
            out["position_m"] = json!(p.position_m.map(|v| round(v, 4)));
            out["heading_deg"] = json!(round(p.heading_deg, 2));
            out["tilt_deg"] = json!(round(p.tilt_deg, 2));
            out["rms_px"] = json!(round(p.rms_px, 2));
            out["mirrored"] = json!(p.mirrored);
            if p.mirrored {
                out["note"] = json!(MIRRORED);
            }
        }
        Err(e) => {
            out["position_m"] = serde_json::Value::Null;
            out["note"] = json!(e.to_string());
        }
    }
    say!("{out}");
    Ok(())
}

fn print_text(
    args: &Args,
    named: &[Named],
    placed: usize,
    result: &Result<pose::CameraPose, pose::PoseError>,
) -> anyhow::Result<()> {
    say!("{}: {} lamps named, {placed} with positions in {}", args.file.display(), named.len(), args.survey.display());
    for (id, pixel, position) in named {
        let at = position.map_or("not in the survey, or no position".to_owned(), |(x, y, z)| {
            format!("at ({x:.3}, {y:.3}, {z:.3}) m")
        });
        say!("  {id}  seen at ({:.0}, {:.0}) px, {at}", pixel[0], pixel[1]);
    }
    match result {
        Ok(p) => {
            let [x, y, z] = p.position_m;
            say!(
                "camera at ({x:.3}, {y:.3}, {z:.3}) m, heading {:.1} deg, tilt {:.1} deg, {:.1} px RMS",
                p.heading_deg,
                p.tilt_deg,
                p.rms_px
            );
            if p.mirrored {
                say!("note: {MIRRORED}");
            }
        }
        Err(e) => say!("no position: {e}"),
    }
    Ok(())
}

/// Said when the lamps fit only a mirrored photo.
const MIRRORED: &str =
    "the lamps fit only with the photo mirrored: it is stored transposed, or the survey's x and y are swapped";
