//! `lumisurvey calibrate-camera`: a camera's row time from its photo of a lamp blinking a known tone, kept
//! as a camera profile (make, model and size from EXIF) in the user's cameras file, which `decode-image`,
//! `locate-photo` and the Photos view then use for that camera's photos.

use std::path::PathBuf;

use clap::Args as ClapArgs;
use lumisurvey_core::camera::photo;
use lumisurvey_core::camera::profiles::{self, CameraProfile};
use lumisurvey_core::frame::TONE_RANGE_HZ;
use serde_json::json;

use super::args::number;

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// A photo (PNG or JPEG) of a lamp blinking a 50 % square wave at --tone, its stripes across the frame.
    #[arg(value_name = "FILE")]
    file: PathBuf,
    /// The lamp's frequency, Hz.
    #[arg(long, value_name = "HZ", value_parser = number(TONE_RANGE_HZ.0, TONE_RANGE_HZ.1))]
    tone: f64,
    /// The camera's make (default: EXIF's).
    #[arg(long)]
    make: Option<String>,
    /// The camera's model (default: EXIF's).
    #[arg(long)]
    model: Option<String>,
    /// The cameras file to add the profile to (default: cameras.ron in the data folder).
    #[arg(long, value_name = "FILE")]
    cameras: Option<PathBuf>,
    /// Measure and print, but keep nothing.
    #[arg(long)]
    dry_run: bool,
    /// The profile as one JSON object on standard output.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let photo = photo::load(&args.file)?;
    let (w, h) = (photo.image.width(), photo.image.height());
    let Some(measured) = profiles::calibrate_photo(&photo.image, args.tone)? else {
        anyhow::bail!(
            "{}: no tone's stripes found: a lamp blinking a 50 % square wave, its stripes evenly spaced over at \
             least 4 periods of a lit region, is needed",
            args.file.display()
        );
    };
    let named = |given: &Option<String>, exif: &Option<String>, what: &str| {
        given
            .clone()
            .or_else(|| exif.clone())
            .filter(|s| !s.trim().is_empty())
            .ok_or_else(|| anyhow::anyhow!("the photo's EXIF names no camera {what}: give --make and --model"))
    };
    let camera = CameraProfile {
        make: named(&args.make, &photo.exif.make, "make")?,
        model: named(&args.model, &photo.exif.model, "model")?,
        long_side: w.max(h),
        short_side: w.min(h),
        row_time_s: measured.row_time_s,
        focal_px: None,
        source: format!(
            "calibrate-camera: {} at {} Hz, {:.3} rows a period over {:.0} periods",
            args.file.file_name().map_or_else(|| args.file.display().to_string(), |n| n.to_string_lossy().into()),
            args.tone,
            measured.period_rows,
            measured.periods
        ),
    };
    if !(0.1..=1000.0).contains(&(camera.row_time_s * 1e6)) {
        anyhow::bail!(
            "{}: {:.4} us a row is no camera's (0.1 to 1000 us): is the lamp at {} Hz?",
            args.file.display(),
            camera.row_time_s * 1e6,
            args.tone
        );
    }
    if !camera.matches(&photo.exif, w, h) {
        note!(
            "warning: this photo's EXIF does not name {} {}: the profile serves only photos whose EXIF does",
            camera.make,
            camera.model
        );
    }
    let path = args.cameras.clone().unwrap_or_else(crate::cameras::default_path);
    if !args.dry_run {
        crate::cameras::save(&path, camera.clone())?;
    }
    if args.json {
        say!(
            "{}",
            json!({
                "make": camera.make, "model": camera.model, "width": w, "height": h,
                "row_time_us": (camera.row_time_s * 1e9).round() / 1e3,
                "period_rows": super::round(measured.period_rows, 3),
                "periods": measured.periods.round(),
                "cameras": if args.dry_run { serde_json::Value::Null } else { json!(path.display().to_string()) },
            })
        );
    } else {
        say!(
            "{} {} at {} x {}: row time {:.3} us ({:.3} rows a period of {} Hz, over {:.0} periods)",
            camera.make,
            camera.model,
            camera.long_side,
            camera.short_side,
            camera.row_time_s * 1e6,
            measured.period_rows,
            args.tone,
            measured.periods
        );
        if !args.dry_run {
            say!("kept in {}", path.display());
        }
    }
    Ok(())
}
