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
        exif::Value::Rational(v) => v
            .first()
            .filter(|r| r.denom != 0)
            .map(exif::Rational::to_f64)
            .filter(|&e| e > 0.0 && e <= super::MAX_EXPOSURE_S),
        _ => None,
    });
    ExifInfo { make: text(exif::Tag::Make), model: text(exif::Tag::Model), exposure_s }
}

/// EXIF (a TIFF structure, as an encoder's `set_exif_metadata` takes it) saying `info`'s camera and
/// exposure: the simulator's photos carry them as a phone's do.
pub fn exif_bytes(info: &ExifInfo) -> Vec<u8> {
    use exif::{Field, In, Rational, Tag, Value};
    let ascii = |tag, text: &Option<String>| {
        text.as_ref().map(|t| Field { tag, ifd_num: In::PRIMARY, value: Value::Ascii(vec![t.as_bytes().to_vec()]) })
    };
    let exposure = info.exposure_s.filter(|e| e.is_finite() && *e > 0.0).map(|e| {
        // 1/N s as cameras write short exposures; microseconds otherwise.
        let r = if e < 1.0 && (1.0 / e).fract().abs() < 1e-9 {
            Rational { num: 1, denom: (1.0 / e).round() as u32 }
        } else {
            Rational { num: (e * 1e6).round().min(f64::from(u32::MAX)) as u32, denom: 1_000_000 }
        };
        Field { tag: Tag::ExposureTime, ifd_num: In::PRIMARY, value: Value::Rational(vec![r]) }
    });
    let fields: Vec<Field> =
        [ascii(Tag::Make, &info.make), ascii(Tag::Model, &info.model), exposure].into_iter().flatten().collect();
    if fields.is_empty() {
        return Vec::new();
    }
    let mut writer = exif::experimental::Writer::new();
    for f in &fields {
        writer.push_field(f);
    }
    let mut out = Cursor::new(Vec::new());
    match writer.write(&mut out, false) {
        Ok(()) => out.into_inner(),
        Err(_) => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exif_written_reads_back_from_png_and_jpeg() {
        use image::ImageEncoder;
        let info =
            ExifInfo { make: Some("Nokia".into()), model: Some("Lumia 1020".into()), exposure_s: Some(1.0 / 16000.0) };
        let image = GrayImage::from_pixel(8, 8, image::Luma([90]));
        let mut png = Vec::new();
        let mut encoder = image::codecs::png::PngEncoder::new(&mut png);
        encoder.set_exif_metadata(exif_bytes(&info)).unwrap();
        encoder.write_image(image.as_raw(), 8, 8, image::ExtendedColorType::L8).unwrap();
        assert_eq!(read_exif(&png), info);
        let mut jpeg = Vec::new();
        let mut encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90);
        encoder.set_exif_metadata(exif_bytes(&info)).unwrap();
        encoder.write_image(image.as_raw(), 8, 8, image::ExtendedColorType::L8).unwrap();
        assert_eq!(read_exif(&jpeg), info);
        // A long exposure, in microseconds.
        let long = ExifInfo { exposure_s: Some(2.5), ..ExifInfo::default() };
        assert_eq!(read_exif_of_png(&long).exposure_s, Some(2.5));
        assert!(exif_bytes(&ExifInfo::default()).is_empty());
    }

    fn read_exif_of_png(info: &ExifInfo) -> ExifInfo {
        use image::ImageEncoder;
        let mut png = Vec::new();
        let mut encoder = image::codecs::png::PngEncoder::new(&mut png);
        encoder.set_exif_metadata(exif_bytes(info)).unwrap();
        encoder.write_image(&[0u8; 4], 2, 2, image::ExtendedColorType::L8).unwrap();
        read_exif(&png)
    }
}
