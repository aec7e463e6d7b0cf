//! The Photos view's work off the UI thread: a photo read, decoded and drawn at preview size; a table of
//! photos decoded one after another.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use egui::ColorImage;
use image::GrayImage;
use lumisurvey_core::camera::{self, PhotoDecode, images, photo};

use super::{DecodeKey, PHOTO_EXTENSIONS, PhotoSettings};
use crate::gui::jobs::Cancel;

/// The largest side the photo is shown at, whatever the GPU allows: a 7712x4352 photo's texture at full
/// size would take 134 MB of video memory to show a window's worth of it.
pub const MAX_SHOWN_SIDE: usize = 4096;
/// The side the intermediates are drawn at.
pub const PREVIEW_SIDE: usize = 1024;
/// The side each region's enlargement is drawn at, at most.
pub const CROP_SIDE: usize = 512;
/// The most photos one table lists.
pub const MAX_TABLE_PHOTOS: usize = 10_000;

/// A photo through the decoder, with what the window draws of it.
#[derive(Debug, Clone)]
pub struct Decoded {
    pub key: DecodeKey,
    pub photo: Arc<photo::Photo>,
    pub decode: PhotoDecode,
    /// How long the decoder took, milliseconds (reading the file not counted).
    pub millis: f64,
    /// The photo and its intermediates at preview size; `None` in a decode of a photo already shown,
    /// which keeps the previews it had.
    pub previews: Option<Previews>,
    /// Step 7, the binary image rebuilt from the chips, at the previews' size.
    pub binary: ColorImage,
    /// Each lit region cut from the photo at full resolution (shrunk to at most [`CROP_SIDE`] a side).
    pub crops: Vec<ColorImage>,
    /// Why the user's camera profiles could not be used, if they could not.
    pub cameras_problem: Option<String>,
}

/// The photo as shown, and steps 3a and 3b drawn from it.
#[derive(Debug, Clone)]
pub struct Previews {
    /// The photo in gray, as the decoder sees it, at most the texture limit a side.
    pub photo: ColorImage,
    pub blurred: ColorImage,
    pub normalized: ColorImage,
    /// The blur drawn, in the preview's pixels.
    pub sigma_px: f32,
}

/// Reads (unless `photo` is given: the same photo decoded again) and decodes the photo of `key` with the
/// cameras of the file `cameras` (read again each time: a calibration made meanwhile counts), and draws its
/// previews, the photo no larger than `max_side` a side.
pub fn decode(
    key: DecodeKey,
    photo: Option<Arc<photo::Photo>>,
    max_side: usize,
    cameras: &Path,
    cancel: &Cancel,
) -> Result<Decoded, String> {
    let reuse = photo.is_some();
    let photo = match photo {
        Some(p) => p,
        None => Arc::new(photo::load(&key.path).map_err(|e| e.to_string())?),
    };
    if cancel.is_cancelled() {
        return Err("cancelled".into());
    }
    let config = key.settings.config();
    let started = Instant::now();
    let (cameras, cameras_problem) = match crate::cameras::load(cameras) {
        Ok(c) => (c, None),
        Err(e) => (Vec::new(), Some(format!("{e:#}; its camera profiles are not used"))),
    };
    let decode = camera::decode_photo(&photo, &config, key.settings.decoder, &cameras).map_err(|e| e.to_string())?;
    let millis = started.elapsed().as_secs_f64() * 1e3;
    let (w, h) = preview_size(&photo.image, PREVIEW_SIDE);
    let binary = gray(&images::reconstructed_at(&decode.trace, w, h));
    let previews = (!reuse).then(|| previews(&photo.image, &decode, max_side.min(MAX_SHOWN_SIDE)));
    let crops = decode.trace.regions.iter().map(|r| crop(&photo.image, r.rect)).collect();
    Ok(Decoded { key, photo, decode, millis, previews, binary, crops, cameras_problem })
}

/// `rect` of `image`, at most [`CROP_SIDE`] a side.
fn crop(image: &GrayImage, rect: camera::Rect) -> ColorImage {
    if image.width() == 0 || image.height() == 0 {
        return ColorImage::default();
    }
    let x = (rect.x as u32).min(image.width().saturating_sub(1));
    let y = (rect.y as u32).min(image.height().saturating_sub(1));
    let w = (rect.w as u32).clamp(1, image.width() - x);
    let h = (rect.h as u32).clamp(1, image.height() - y);
    let cut = image::imageops::crop_imm(image, x, y, w, h).to_image();
    gray(&downscale(&cut, CROP_SIDE))
}

fn previews(image: &GrayImage, decode: &PhotoDecode, max_side: usize) -> Previews {
    let shown = downscale(image, max_side);
    let small = downscale(&shown, PREVIEW_SIDE);
    let scale = small.width() as f32 / image.width().max(1) as f32;
    let sigma = decode.trace.main_region().map_or(2.0, |r| r.curve.sigma);
    let sigma_px = (sigma * scale).max(0.5);
    let blurred = images::blurred(&small, sigma_px);
    let normalized = images::normalized(&blurred);
    Previews { photo: gray(&shown), blurred: gray(&blurred), normalized: gray(&normalized), sigma_px }
}

/// The size of `image` shrunk, keeping its shape, to at most `max_side` a side.
fn preview_size(image: &GrayImage, max_side: usize) -> (usize, usize) {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let longest = w.max(h).max(1);
    if longest <= max_side {
        return (w, h);
    }
    let s = max_side as f64 / longest as f64;
    (((w as f64 * s).round() as usize).max(1), ((h as f64 * s).round() as usize).max(1))
}

fn downscale(image: &GrayImage, max_side: usize) -> GrayImage {
    let (w, h) = preview_size(image, max_side);
    if (w, h) == (image.width() as usize, image.height() as usize) {
        return image.clone();
    }
    image::imageops::thumbnail(image, w as u32, h as u32)
}

fn gray(image: &GrayImage) -> ColorImage {
    ColorImage::from_gray([image.width() as usize, image.height() as usize], image.as_raw())
}

/// One photo of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub path: PathBuf,
    pub outcome: Result<Summary, String>,
}

/// What a table says of a photo.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub width: usize,
    pub height: usize,
    /// The beacons named, as written (`0x1234`, `f:2000`).
    pub beacons: Vec<String>,
    /// The row time read with, microseconds, and where it came from.
    pub row_time: Option<(f64, &'static str)>,
    pub millis: f64,
}

/// Decodes `files` in turn, each row added to `rows` as it is done. `None` when cancelled.
pub fn table(
    files: &[PathBuf],
    settings: &PhotoSettings,
    cameras: &Path,
    rows: &Mutex<Vec<Row>>,
    cancel: &Cancel,
) -> Option<()> {
    let config = settings.config();
    let cameras = crate::cameras::load(cameras).unwrap_or_default();
    for path in files {
        if cancel.is_cancelled() {
            return None;
        }
        let outcome = photo::load(path).map_err(|e| e.to_string()).and_then(|p| {
            let started = Instant::now();
            let d = camera::decode_photo(&p, &config, settings.decoder, &cameras).map_err(|e| e.to_string())?;
            Ok(Summary {
                width: d.trace.width,
                height: d.trace.height,
                beacons: d.trace.beacons().map(|(_, b)| b.id.to_string()).collect(),
                row_time: d.row_time_s.map(|t| (t * 1e6, d.row_time_source.as_str())),
                millis: started.elapsed().as_secs_f64() * 1e3,
            })
        });
        let Ok(mut rows) = rows.lock() else { return None };
        rows.push(Row { path: path.clone(), outcome });
    }
    Some(())
}

/// The photos of `folder` (PNG, JPEG; not its subfolders), by name, at most [`MAX_TABLE_PHOTOS`].
pub fn list_photos(folder: &Path) -> Result<Vec<PathBuf>, String> {
    let entries = std::fs::read_dir(folder).map_err(|e| format!("cannot read the folder {}: {e}", folder.display()))?;
    // The name first, then the entry's own type (no call to the file system on most), and only a link's
    // target looked up: a folder on a network drive is not asked about every file in it.
    let mut photos: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .filter(|e| is_photo(Path::new(&e.file_name())))
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file() || (t.is_symlink() && e.path().is_file())))
        .map(|e| e.path())
        .collect();
    photos.sort();
    photos.truncate(MAX_TABLE_PHOTOS);
    Ok(photos)
}

/// Whether `path` has a photo's extension.
pub fn is_photo(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| PHOTO_EXTENSIONS.split(',').any(|x| e.eq_ignore_ascii_case(x)))
}
