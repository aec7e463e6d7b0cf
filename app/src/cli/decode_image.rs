//! `lumisurvey decode-image`: the beacons in rolling-shutter photos, as a summary or as JSON, and with
//! `--debug-dir` every intermediate of the paper's Table I as PNG and CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args as ClapArgs;
use lumisurvey_core::camera::profiles::CameraProfile;
use lumisurvey_core::camera::{
    self, CameraConfig, DEFAULT_ALPHA, Decoder, PhotoBeacon, PhotoDecode, RegionTrace, images, photo,
};
use lumisurvey_core::frame::{
    BeaconId, CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, Mode, TONE_RANGE_HZ,
};
use plotters::prelude::*;
use serde_json::{Value, json};

use super::args::{DecoderKind, number};
use super::plot::{draw_png, drawing, legend, register_font, xy_chart};
use super::round;
use crate::files::write_with;

#[derive(Debug, ClapArgs)]
pub struct Args {
    /// Photos: PNG or JPEG, any size up to 200 megapixels.
    #[arg(value_name = "FILE", required = true)]
    files: Vec<PathBuf>,
    /// Chips a second of manchester and nrz-pattern beacons.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ, value_parser = number(CHIP_RATE_RANGE_HZ.0, CHIP_RATE_RANGE_HZ.1))]
    chip_rate: f64,
    /// The camera's row time, microseconds (default: a camera profile's, from EXIF; for OOK beacons,
    /// estimated from the stripes).
    #[arg(long, value_name = "US", value_parser = number(0.1, 1000.0))]
    row_time_us: Option<f64>,
    /// The exposure time, microseconds (default: from EXIF).
    #[arg(long, value_name = "US", value_parser = number(0.1, 1e6))]
    exposure_us: Option<f64>,
    /// manchester, nrz-pattern or tone (tone when --tones is given).
    #[arg(long, value_name = "M")]
    mode: Option<Mode>,
    /// The tone beacons there are: a measured tone is named after the nearest within 3 %.
    #[arg(long, value_name = "HZ,...", value_delimiter = ',', value_parser = number(TONE_RANGE_HZ.0, TONE_RANGE_HZ.1))]
    tones: Vec<f64>,
    /// Chips a period of nrz-pattern beacons.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_PATTERN_BITS as u32, value_parser = clap::value_parser!(u32).range(8..=64))]
    pattern_bits: u32,
    /// How far the threshold sits from the lower envelope to the upper: `L_thr = alpha L_max + (1 - alpha) L_min`.
    #[arg(long, value_name = "A", default_value_t = DEFAULT_ALPHA, value_parser = number(0.0, 1.0))]
    alpha: f64,
    #[arg(long, value_enum, default_value_t = DecoderKind::Robust)]
    decoder: DecoderKind,
    /// One JSON object a photo (a list for several) on standard output.
    #[arg(long)]
    json: bool,
    /// The photos are of the same lamps, one after another (or a video's frames): a Manchester frame that
    /// no one photo holds whole is assembled from the windows of it they each hold.
    #[arg(long)]
    assemble: bool,
    /// Camera profiles to use before the built-in ones (default: those `calibrate-camera` kept).
    #[arg(long, value_name = "FILE")]
    cameras: Option<PathBuf>,
    /// Write each photo's intermediates here: blurred, normalized and binary images, the curve with its
    /// envelopes and threshold as a plot, and the curves as CSV.
    #[arg(long, value_name = "DIR")]
    debug_dir: Option<PathBuf>,
}

impl Args {
    fn config(&self) -> anyhow::Result<CameraConfig> {
        let mode = self.mode.unwrap_or(if self.tones.is_empty() { Mode::Manchester } else { Mode::Tone });
        if mode == Mode::NrzPattern && self.pattern_bits % 4 != 0 {
            anyhow::bail!("--pattern-bits {} is not a multiple of 4", self.pattern_bits);
        }
        let config = CameraConfig {
            mode,
            chip_rate_hz: self.chip_rate,
            row_time_s: self.row_time_us.map(|us| us * 1e-6),
            exposure_s: self.exposure_us.map(|us| us * 1e-6),
            alpha: self.alpha,
            tones_hz: self.tones.clone(),
            pattern_bits: self.pattern_bits as usize,
        };
        config.validate()?;
        Ok(config)
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let config = args.config()?;
    let decoder = match args.decoder {
        DecoderKind::Robust => Decoder::Robust,
        DecoderKind::Paper => Decoder::Paper,
    };
    if let Some(dir) = &args.debug_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot make {}", dir.display()))?;
        register_font()?;
    }
    if args.assemble && config.mode != Mode::Manchester {
        anyhow::bail!("--assemble reads manchester frames, not {} beacons", config.mode);
    }
    let mut objects = Vec::new();
    // With --assemble, every photo's trace (an empty one for a photo that could not be read).
    let mut traces = Vec::new();
    let mut failed = 0usize;
    let several = args.files.len() > 1;
    let stems = debug_stems(&args.files);
    let cameras = crate::cameras::load_or_warn(&args.cameras.clone().unwrap_or_else(crate::cameras::default_path));
    for (file, stem) in args.files.iter().zip(&stems) {
        let debug = args.debug_dir.as_deref().map(|dir| (dir, stem.as_str()));
        let result = decode_file(file, &config, decoder, &cameras, debug);
        if args.assemble {
            traces.push(result.as_ref().map_or_else(|_| empty_trace(decoder), |d| d.trace.clone()));
        }
        match result {
            Ok(decoded) => {
                if args.json {
                    objects.push(photo_json(file, &decoded));
                } else {
                    print_summary(file, &decoded)?;
                }
            }
            // One photo that cannot be read does not stop the others; alone, it is the command's error.
            Err(e) if several => {
                failed += 1;
                if args.json {
                    objects.push(json!({"file": file.display().to_string(), "error": format!("{e:#}")}));
                } else {
                    note!("error: {e:#}");
                }
            }
            Err(e) => return Err(e),
        }
    }
    if args.assemble {
        report_assembled(&args.files, &traces, args.json.then_some(&mut objects))?;
    }
    if args.json {
        let value = if several { Value::Array(objects) } else { objects.pop().unwrap_or(Value::Null) };
        say!("{value}");
    }
    if failed > 0 {
        anyhow::bail!("{failed} of {} photos could not be read", args.files.len());
    }
    Ok(())
}

fn empty_trace(decoder: Decoder) -> camera::PhotoTrace {
    camera::PhotoTrace { width: 0, height: 0, decoder, smear_rows: None, regions: Vec::new() }
}

/// The frames assembled across the photos: a line each, or (JSON) a beacon in each photo that holds a
/// part of it, `assembled_from` naming them all.
fn report_assembled(
    files: &[PathBuf],
    traces: &[camera::PhotoTrace],
    objects: Option<&mut Vec<Value>>,
) -> anyhow::Result<()> {
    let found = camera::assemble(traces);
    let names = |a: &camera::Assembled| -> Vec<String> {
        a.parts.iter().map(|&(p, _)| files[p].display().to_string()).collect()
    };
    match objects {
        None => {
            for a in &found {
                say!("assembled: {} from {}", a.id, names(a).join(", "));
            }
            if found.is_empty() {
                say!("assembled: no frame");
            }
        }
        Some(objects) => {
            for a in &found {
                for &(p, r) in &a.parts {
                    let region = &traces[p].regions[r];
                    let confidence = region.stripes.as_ref().map_or(0.0, |s| s.confidence(0, s.chips.len()));
                    let found = PhotoBeacon { id: a.id, crc_ok: true, frequency_hz: None, confidence, first_chip: 0 };
                    let mut beacon = beacon_json(region, &found);
                    beacon["assembled_from"] = json!(names(a));
                    if let Some(list) = objects.get_mut(p).and_then(|o| o["beacons"].as_array_mut()) {
                        list.push(beacon);
                    }
                }
            }
        }
    }
    Ok(())
}

fn decode_file(
    file: &Path,
    config: &CameraConfig,
    decoder: Decoder,
    cameras: &[CameraProfile],
    debug: Option<(&Path, &str)>,
) -> anyhow::Result<PhotoDecode> {
    let photo = photo::load(file)?;
    let decoded = camera::decode_photo(&photo, config, decoder, cameras)?;
    if let Some((dir, stem)) = debug {
        write_debug(dir, stem, &photo.image, &decoded)
            .with_context(|| format!("writing the intermediates of {}", file.display()))?;
    }
    Ok(decoded)
}

fn print_summary(file: &Path, decoded: &PhotoDecode) -> anyhow::Result<()> {
    let trace = &decoded.trace;
    let mut line = format!("{}: {} x {}", file.display(), trace.width, trace.height);
    if let Some(region) = trace.main_region() {
        line += &format!(", stripes along the {}", region.axis.as_str());
        if let Some(w) = region.stripe_width_rows() {
            line += &format!(", {w:.2} rows a stripe");
        }
    }
    if let Some(tr) = decoded.row_time_s {
        line += &format!(", row time {:.2} us ({})", tr * 1e6, decoded.row_time_source.as_str());
    }
    say!("{line}");
    let mut any = false;
    for region in &trace.regions {
        let r = region.rect;
        let place = format!("region {},{} {}x{}", r.x, r.y, r.w, r.h);
        match (&region.beacon, &region.failure) {
            (Some(beacon), _) => {
                any = true;
                let frequency = beacon.frequency_hz.map(|f| format!(" at {f:.0} Hz")).unwrap_or_default();
                let crc = if beacon.crc_ok { "  crc ok" } else { "" };
                say!("  {}{frequency}  {place}  confidence {:.2}{crc}", beacon.id, beacon.confidence);
            }
            (None, Some(why)) => say!("  -  {place}: {why}"),
            (None, None) => say!("  -  {place}"),
        }
    }
    if !any {
        say!("  no beacon found{}", if trace.regions.is_empty() { " (no lit region)" } else { "" });
    }
    Ok(())
}

/// The JSON of one photo (the contract of issue 15; fields may be added, none taken away).
/// One beacon of a photo's JSON: what it is and the region that spelled it.
fn beacon_json(region: &RegionTrace, beacon: &PhotoBeacon) -> Value {
    let r = region.rect;
    json!({
        "id": beacon_id(beacon.id),
        "crc_ok": beacon.crc_ok,
        "region": [r.x, r.y, r.w, r.h],
        "frequency_hz": beacon.frequency_hz,
        "confidence": round(beacon.confidence, 3),
        "stripe_axis": region.axis.as_str(),
        "stripe_width_rows": region.stripe_width_rows().map(|w| round(w, 3)),
    })
}

fn photo_json(file: &Path, decoded: &PhotoDecode) -> Value {
    let trace = &decoded.trace;
    let main = trace.main_region();
    let beacons: Vec<Value> = trace.beacons().map(|(region, beacon)| beacon_json(region, beacon)).collect();
    json!({
        "file": file.display().to_string(),
        "width": trace.width,
        "height": trace.height,
        "stripe_axis": main.map(|r| r.axis.as_str()),
        "stripe_width_rows": main.and_then(RegionTrace::stripe_width_rows).map(|w| round(w, 3)),
        "bits": main.map(RegionTrace::bits).unwrap_or_default(),
        "row_time_us": decoded.row_time_s.map(|t| round(t * 1e6, 4)),
        "row_time_source": decoded.row_time_source.as_str(),
        "exposure_us": decoded.exposure_s.map(|e| round(e * 1e6, 2)),
        "smear_rows": decoded.exposure_s.zip(decoded.row_time_s).map(|(e, t)| round(e / t, 2)),
        "camera": decoded.exif.model.clone(),
        "regions": trace.regions.len(),
        "beacons": beacons,
    })
}

/// A tone's written ID carries its frequency; the rest as FRAME.md writes them.
fn beacon_id(id: BeaconId) -> String {
    id.to_string()
}

/// The name each photo's intermediates start with: its file's stem, with `-2`, `-3`... after a stem met
/// before (`a/x.jpg` and `b/x.png` would otherwise overwrite each other's).
fn debug_stems(files: &[PathBuf]) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    files
        .iter()
        .map(|file| {
            let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "photo".into());
            let mut name = stem.clone();
            let mut n = 1;
            while !seen.insert(name.clone()) {
                n += 1;
                name = format!("{stem}-{n}");
            }
            name
        })
        .collect()
}

/// Every intermediate of one photo into `dir`, named from `stem`, each file written whole or not at all.
fn write_debug(dir: &Path, stem: &str, image: &image::GrayImage, decoded: &PhotoDecode) -> anyhow::Result<()> {
    let trace = &decoded.trace;
    let sigma = trace.main_region().map_or(1.0, |r| r.curve.sigma);
    let pngs = [
        ("blurred", images::blurred(image, sigma)),
        ("normalized", images::normalized(image)),
        ("binary", images::reconstructed(trace)),
    ];
    for (what, picture) in pngs {
        let path = dir.join(format!("{stem}_{what}.png"));
        write_with(&path, |out| Ok(picture.write_with_encoder(image::codecs::png::PngEncoder::new(out))?))?;
    }
    let csv = dir.join(format!("{stem}_curve.csv"));
    write_with(&csv, |out| {
        writeln!(out, "region,sample,position,raw,blurred,normalized,l_max,l_min,l_thr,binary")?;
        for (k, region) in trace.regions.iter().enumerate() {
            let c = &region.curve;
            for i in 0..c.len() {
                writeln!(
                    out,
                    "{k},{i},{},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{}",
                    c.start + i,
                    c.raw[i],
                    c.blurred[i],
                    c.normalized[i],
                    c.l_max[i],
                    c.l_min[i],
                    c.l_thr[i],
                    c.binary[i]
                )?;
            }
        }
        Ok(())
    })?;
    if let Some(region) = trace.main_region() {
        curve_plot(&dir.join(format!("{stem}_curve.png")), stem, region)?;
    }
    Ok(())
}

/// The curve of Table I's steps 3 to 5 with its envelopes and threshold, the binary curve under them.
fn curve_plot(path: &Path, stem: &str, region: &RegionTrace) -> anyhow::Result<()> {
    let c = &region.curve;
    let n = c.len().max(2) as f64;
    let at = |i: usize| (c.start + i) as f64;
    draw_png(path, (1400, 600), |root| {
        let err = drawing(path);
        let title = format!("{stem}: the curve along the {} (alpha {:.2})", region.axis.as_str(), c.alpha);
        let axes = (if region.axis == camera::StripeAxis::Rows { "row" } else { "column" }, "normalized level");
        let mut chart = xy_chart(root, &title, (at(0)..at(0) + n, -0.25..1.1), axes, path)?;
        let series = |values: &[f32]| -> Vec<(f64, f64)> {
            values.iter().enumerate().map(|(i, &v)| (at(i), f64::from(v))).collect()
        };
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(LineSeries::new(series(&c.normalized), grey))
            .map_err(&err)?
            .label("normalized curve")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
        for (values, colour, label) in [
            (&c.l_max, RGBColor(210, 60, 40), "L_max"),
            (&c.l_min, RGBColor(40, 90, 200), "L_min"),
            (&c.l_thr, RGBColor(20, 150, 60), "L_thr"),
        ] {
            chart
                .draw_series(LineSeries::new(series(values), colour.stroke_width(2)))
                .map_err(&err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        }
        let binary: Vec<(f64, f64)> =
            c.binary.iter().enumerate().map(|(i, &b)| (at(i), -0.22 + 0.15 * f64::from(b))).collect();
        chart
            .draw_series(LineSeries::new(binary, BLACK))
            .map_err(&err)?
            .label("binary")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        legend(&mut chart, path)
    })
}
