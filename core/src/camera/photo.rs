//! Reading a photo for the decoder: PNG or JPEG, any bit depth or colour, to 8-bit gray (the luma), with its
//! EXIF camera and exposure.
//!
//! A photo is refused before its pixels are decoded when its header claims more than [`MAX_PIXELS`]
//! (a 15-byte PNG can claim 4 billion pixels), and the decoder's allocations are capped besides. EXIF that
//! does not parse is ignored: the pixels are what matter, and the settings can be given by hand.

use std::io::Cursor;
use std::path::Path;

use image::{GrayImage, ImageReader, Limits};

use super::CameraError;

/// The most pixels a photo may have: 200 megapixels, above any phone's (the Lumia 1020 takes 34).
pub const MAX_PIXELS: u64 = 200_000_000;
/// The most bytes a photo file may have.
pub const MAX_FILE_BYTES: u64 = 512 * 1024 * 1024;

/// What EXIF says of the camera, where it says it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExifInfo {
    pub make: Option<String>,
    pub model: Option<String>,
    pub exposure_s: Option<f64>,
}

/// A photo ready for the decoder.
#[derive(Debug, Clone)]
pub struct Photo {
    pub image: GrayImage,
    pub exif: ExifInfo,
}

/// Reads a PNG or JPEG file.
pub fn load(path: &Path) -> Result<Photo, CameraError> {
    let name = path.display().to_string();
    let read_err = |source| CameraError::Read { path: name.clone(), source };
    let meta = std::fs::metadata(path).map_err(read_err)?;
    if meta.is_dir() {
        return Err(CameraError::Format { path: name, reason: "it is a folder".into() });
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(CameraError::Format {
            path: name,
            reason: format!("the file is {} MB, above {} MB", meta.len() >> 20, MAX_FILE_BYTES >> 20),
        });
    }
    let bytes = std::fs::read(path).map_err(read_err)?;
    decode_bytes(&bytes, &name)
}

/// Decodes a photo from its file's bytes; `name` is what messages call it.
pub fn decode_bytes(bytes: &[u8], name: &str) -> Result<Photo, CameraError> {
    let format_err = |reason: String| CameraError::Format { path: name.to_owned(), reason };
    if bytes.is_empty() {
        return Err(CameraError::Empty { path: name.to_owned() });
    }
    let reader = ImageReader::new(Cursor::new(bytes)).with_guessed_format().map_err(|e| format_err(e.to_string()))?;
    if reader.format().is_none() {
        return Err(format_err("not a PNG or JPEG file".into()));
    }
    let (width, height) = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format_err(e.to_string()))?
        .into_dimensions()
        .map_err(|e| format_err(e.to_string()))?;
    let pixels = u64::from(width) * u64::from(height);
    if pixels == 0 {
        return Err(CameraError::Empty { path: name.to_owned() });
    }
    if pixels > MAX_PIXELS {
        return Err(CameraError::TooLarge {
            path: name.to_owned(),
            width: u64::from(width),
            height: u64::from(height),
            max: MAX_PIXELS / 1_000_000,
        });
    }
    let mut reader = reader;
    let mut limits = Limits::default();
    // Room for the widest decoded form (16-bit RGBA) of the largest photo allowed.
    limits.max_alloc = Some(MAX_PIXELS * 8 + (64 << 20));
    reader.limits(limits);
    let image = reader.decode().map_err(|e| format_err(e.to_string()))?.into_luma8();
    Ok(Photo { image, exif: read_exif(bytes) })
}

/// The camera and exposure from a file's EXIF; anything missing or broken is `None`.
pub fn read_exif(bytes: &[u8]) -> ExifInfo {
    let Ok(exif) = exif::Reader::new().read_from_container(&mut Cursor::new(bytes)) else {
        return ExifInfo::default();
    };
    let text = |tag| {
        let field = exif.get_field(tag, exif::In::PRIMARY)?;
        match &field.value {
            exif::Value::Ascii(parts) => {
                let s: String = parts.first()?.iter().map(|&b| char::from(b)).filter(|c| !c.is_control()).collect();
                let s = s.trim().chars().take(64).collect::<String>();
                (!s.is_empty()).then_some(s)
            }
            _ => None,
        }
    };
    let exposure_s = exif.get_field(exif::Tag::ExposureTime, exif::In::PRIMARY).and_then(|f| match &f.value {
        exif::Value::Rational(v) => {
            v.first().filter(|r| r.denom != 0).map(exif::Rational::to_f64).filter(|&e| e > 0.0 && e <= 60.0)
        }
        _ => None,
    });
    ExifInfo { make: text(exif::Tag::Make), model: text(exif::Tag::Model), exposure_s }
}
