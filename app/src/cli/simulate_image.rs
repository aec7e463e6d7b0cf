//! `lumisurvey simulate image`: a rolling-shutter photo of beacons (a lit wall, or lamps seen directly), as
//! PNG or JPEG.

use std::path::PathBuf;

use anyhow::bail;
use clap::{Args, ValueEnum};
use lumisurvey_core::camera::StripeAxis;
use lumisurvey_core::frame::{BeaconId, CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, Mode};
use lumisurvey_core::sim::{Beacon, PhotoLamp, PhotoScene};

use super::args::number;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LampKind {
    /// The lamp lights a wall that fills the frame (one beacon), as the paper photographs it.
    Wall,
    /// Each lamp seen directly, a disc (several beacons side by side).
    Disc,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AxisArg {
    /// The sensor's rows are the image's rows (landscape).
    Rows,
    /// The sensor's rows are the image's columns (stored portrait).
    Columns,
}

#[derive(Debug, Args)]
pub struct ImageArgs {
    /// The photo to write: .png, or .jpg / .jpeg (JPEG at --jpeg-quality).
    #[arg(short = 'o', long = "output", value_name = "OUT.png")]
    output: PathBuf,
    #[arg(long, value_name = "W", default_value_t = 1920, value_parser = clap::value_parser!(u32).range(8..=16384))]
    width: u32,
    #[arg(long, value_name = "H", default_value_t = 1080, value_parser = clap::value_parser!(u32).range(8..=16384))]
    height: u32,
    /// Time between consecutive sensor rows, microseconds (phones: about 17 to 28).
    #[arg(long, value_name = "US", default_value_t = 20.0, value_parser = number(1.0, 1000.0))]
    row_time_us: f64,
    /// Exposure time, microseconds (1/16000 s by default).
    #[arg(long, value_name = "US", default_value_t = 62.5, value_parser = number(1.0, 1e6))]
    exposure_us: f64,
    /// When the photo's first row is exposed, seconds after the beacons started (frame k of a 30 fps
    /// video: k / 30); by default a time drawn from --seed.
    #[arg(long, value_name = "S", value_parser = number(0.0, 1e5))]
    time_s: Option<f64>,
    /// The camera's make written in the photo's EXIF (with its model and the exposure), as a phone writes it.
    #[arg(long, value_name = "MAKE")]
    camera_make: Option<String>,
    /// The camera's model written in the photo's EXIF.
    #[arg(long, value_name = "MODEL")]
    camera_model: Option<String>,
    /// Chips a second of manchester and nrz-pattern beacons.
    #[arg(long, value_name = "HZ", default_value_t = DEFAULT_CHIP_RATE_HZ, value_parser = number(CHIP_RATE_RANGE_HZ.0, CHIP_RATE_RANGE_HZ.1))]
    chip_rate: f64,
    /// manchester, nrz-pattern or tone; by default the mode of --id, else manchester.
    #[arg(long, value_name = "M")]
    mode: Option<Mode>,
    /// The beacons, comma-separated (0x1234, p:0f3a9c55, f:2500); several are drawn as discs side by side.
    #[arg(long, value_name = "ID,...", value_delimiter = ',')]
    id: Vec<BeaconId>,
    /// Each beacon's clock error, parts per million (one for all, or one for each).
    #[arg(long, value_name = "PPM,...", default_value = "0", value_delimiter = ',', allow_hyphen_values = true, value_parser = number(-50_000.0, 50_000.0))]
    clock_ppm: Vec<f64>,
    /// How the lamp appears (default: a wall for one beacon, discs for several).
    #[arg(long, value_enum)]
    lamp: Option<LampKind>,
    /// A disc's radius, pixels (default: a fifth of the shorter side, less with more lamps).
    #[arg(long, value_name = "PX", value_parser = number(2.0, 16384.0))]
    radius_px: Option<f64>,
    /// Gray levels a lamp adds when on.
    #[arg(long, value_name = "G", default_value_t = 180.0, value_parser = number(1.0, 1000.0))]
    brightness: f64,
    /// Light at the lamp's edge (or the frame's corner) is 1 - falloff of its centre's.
    #[arg(long, value_name = "F", default_value_t = 0.3, value_parser = number(0.0, 1.0))]
    falloff: f64,
    /// Modulation depth: "off" is 1 - depth of full drive.
    #[arg(long, value_name = "D", default_value_t = 1.0, value_parser = number(0.05, 1.0))]
    depth: f64,
    /// The corners are darker by this share.
    #[arg(long, value_name = "V", default_value_t = 0.2, value_parser = number(0.0, 1.0))]
    vignetting: f64,
    /// The scene's reflectance varies by this share.
    #[arg(long, value_name = "T", default_value_t = 0.05, value_parser = number(0.0, 0.9))]
    texture: f64,
    /// Lens blur, pixels (a Gaussian's standard deviation).
    #[arg(long, value_name = "PX", default_value_t = 1.0, value_parser = number(0.0, 50.0))]
    blur_px: f64,
    /// Read noise, gray levels.
    #[arg(long, value_name = "G", default_value_t = 2.0, value_parser = number(0.0, 100.0))]
    noise: f64,
    /// The dark scene's gray level.
    #[arg(long, value_name = "G", default_value_t = 12.0, value_parser = number(0.0, 255.0))]
    background: f64,
    /// JPEG quality (1 to 100); a .jpg output is JPEG at 90 unless told.
    #[arg(long, value_name = "Q", value_parser = clap::value_parser!(u8).range(1..=100))]
    jpeg_quality: Option<u8>,
    /// Along which image axis the sensor's rows follow one another.
    #[arg(long, value_enum, default_value_t = AxisArg::Rows)]
    stripes: AxisArg,
    /// Burn a clock-like overlay into a corner.
    #[arg(long)]
    overlay: bool,
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
}

/// The largest photo the simulator draws, pixels.
const MAX_PIXELS: u64 = 120_000_000;

pub fn image(args: &ImageArgs) -> anyhow::Result<()> {
    if u64::from(args.width) * u64::from(args.height) > MAX_PIXELS {
        bail!(
            "{} x {} is above the {} megapixels the simulator draws",
            args.width,
            args.height,
            MAX_PIXELS / 1_000_000
        );
    }
    let extension = args.output.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default();
    let jpeg = match extension.as_str() {
        "png" => false,
        "jpg" | "jpeg" => true,
        _ => bail!("the photo is written as PNG or JPEG: name it .png or .jpg: {}", args.output.display()),
    };
    let beacons = beacons(args)?;
    let kind = args.lamp.unwrap_or(if beacons.len() == 1 { LampKind::Wall } else { LampKind::Disc });
    let short = f64::from(args.width.min(args.height));
    let n = beacons.len();
    let lamps: Vec<PhotoLamp> = beacons
        .into_iter()
        .enumerate()
        .map(|(k, beacon)| {
            let mut lamp = match kind {
                LampKind::Wall => PhotoLamp::wall(beacon),
                LampKind::Disc => {
                    // Side by side along the image's longer axis.
                    let t = (k as f64 + 0.5) / n as f64;
                    let centre = if args.width >= args.height { (t, 0.5) } else { (0.5, t) };
                    let long = f64::from(args.width.max(args.height));
                    let radius = args.radius_px.unwrap_or_else(|| (short / 5.0).min(0.4 * long / n as f64));
                    PhotoLamp::disc(beacon, centre, radius)
                }
            };
            lamp.brightness = args.brightness;
            lamp.falloff = args.falloff;
            lamp
        })
        .collect();
    let mut scene = PhotoScene::new(args.width, args.height, lamps, args.seed);
    scene.row_time_s = args.row_time_us * 1e-6;
    scene.exposure_s = args.exposure_us * 1e-6;
    scene.stripes = match args.stripes {
        AxisArg::Rows => StripeAxis::Rows,
        AxisArg::Columns => StripeAxis::Columns,
    };
    scene.background = args.background;
    scene.texture = args.texture;
    scene.vignetting = args.vignetting;
    scene.blur_px = args.blur_px;
    scene.noise = args.noise;
    scene.overlay = args.overlay;
    scene.start_s = args.time_s;
    // A JPEG file is compressed once, by the writer below.
    scene.jpeg_quality = if jpeg { None } else { args.jpeg_quality };
    let photo = scene.render();
    let exif = (args.camera_make.is_some() || args.camera_model.is_some()).then(|| {
        lumisurvey_core::camera::photo::exif_bytes(&lumisurvey_core::camera::photo::ExifInfo {
            make: args.camera_make.clone(),
            model: args.camera_model.clone(),
            exposure_s: Some(scene.exposure_s),
        })
    });
    write_photo(&args.output, &photo, jpeg.then(|| args.jpeg_quality.unwrap_or(90)), exif.unwrap_or_default())?;
    note!("wrote {}", args.output.display());
    Ok(())
}

fn beacons(args: &ImageArgs) -> anyhow::Result<Vec<Beacon>> {
    let mode = args.mode.unwrap_or(args.id.first().map_or(Mode::Manchester, |id| id.mode()));
    let ids = if args.id.is_empty() { vec![super::simulate::default_id(mode)] } else { args.id.clone() };
    if let Some(id) = ids.iter().find(|id| id.mode() != mode) {
        bail!("--id {id} is not a {mode} beacon");
    }
    if args.clock_ppm.len() != 1 && args.clock_ppm.len() != ids.len() {
        bail!("--clock-ppm gives {} values for {} beacons: give one, or one for each", args.clock_ppm.len(), ids.len());
    }
    Ok(ids
        .into_iter()
        .enumerate()
        .map(|(k, id)| {
            let mut beacon = Beacon::new(id);
            beacon.chip_rate_hz = args.chip_rate;
            beacon.clock_ppm = args.clock_ppm[k.min(args.clock_ppm.len() - 1)];
            beacon.depth = args.depth;
            // With --time-s the time sets the phase: frames of one video, each its own seed, stay in step.
            let seed = if args.time_s.is_some() { 0 } else { args.seed };
            beacon.start_chip = (seed.wrapping_mul(31).wrapping_add(k as u64 * 17) % 54) as f64 + 0.37;
            beacon
        })
        .collect())
}

/// Writes the photo (with `exif`, when not empty) through a temporary file renamed into place.
fn write_photo(
    path: &std::path::Path,
    photo: &image::GrayImage,
    jpeg_quality: Option<u8>,
    exif: Vec<u8>,
) -> anyhow::Result<()> {
    use image::ImageEncoder as _;
    crate::files::write_with(path, |out| {
        match jpeg_quality {
            Some(q) => {
                let mut encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(out, q);
                encoder.set_exif_metadata(exif)?;
                photo.write_with_encoder(encoder)?;
            }
            None => {
                let mut encoder = image::codecs::png::PngEncoder::new(out);
                encoder.set_exif_metadata(exif)?;
                photo.write_with_encoder(encoder)?;
            }
        }
        Ok(())
    })
}
