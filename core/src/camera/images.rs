//! The intermediates of Table I as images, drawn only when someone looks (the window, `--debug-dir`): the
//! decoder itself works on curves.

use image::GrayImage;

use super::curve::{gaussian_blur, percentiles};
use super::{PhotoTrace, StripeAxis};

/// Step 3a: the photo blurred by a Gaussian of `sigma` pixels both ways.
pub fn blurred(image: &GrayImage, sigma: f32) -> GrayImage {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let light: Vec<f32> = image.as_raw().iter().map(|&p| f32::from(p)).collect();
    let out = gaussian_blur_2d(&light, w, h, sigma).into_iter().map(|v| v.round().clamp(0.0, 255.0) as u8).collect();
    GrayImage::from_raw(w as u32, h as u32, out).unwrap_or_default()
}

/// A separable Gaussian blur of `sigma` pixels of a `w x h` image, row-major.
pub fn gaussian_blur_2d(x: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    if sigma <= 0.0 || w == 0 || h == 0 {
        return x.to_vec();
    }
    let mut rows = Vec::with_capacity(w * h);
    for row in x.chunks_exact(w) {
        rows.extend(gaussian_blur(row, sigma));
    }
    let mut out = vec![0.0f32; w * h];
    let mut column = vec![0.0f32; h];
    for cx in 0..w {
        for (y, slot) in column.iter_mut().enumerate() {
            *slot = rows[y * w + cx];
        }
        for (y, v) in gaussian_blur(&column, sigma).into_iter().enumerate() {
            out[y * w + cx] = v;
        }
    }
    out
}

/// Step 3b: the photo's gray levels stretched so that its 0.5th and 99.5th percentiles are black and white.
pub fn normalized(image: &GrayImage) -> GrayImage {
    let mut histogram = [0u64; 256];
    for &p in image.as_raw() {
        histogram[usize::from(p)] += 1;
    }
    let total = image.as_raw().len() as u64;
    let tail = total / 200;
    let level_at = |rank: u64| {
        let mut seen = 0;
        for (level, &count) in histogram.iter().enumerate() {
            seen += count;
            if seen > rank {
                return level as f32;
            }
        }
        255.0
    };
    let (lo, hi) = (level_at(tail), level_at(total.saturating_sub(tail + 1)));
    let span = (hi - lo).max(1.0);
    let lut: Vec<u8> = (0..256).map(|v| ((v as f32 - lo) / span * 255.0).round().clamp(0.0, 255.0) as u8).collect();
    let mut out = image.clone();
    for p in out.iter_mut() {
        *p = lut[usize::from(*p)];
    }
    out
}

/// Step 7: the binarized image rebuilt from the decoded stripes: each region's chips (or, where no chips
/// were read, its binary curve) painted across the region, white for a bright stripe; black elsewhere.
pub fn reconstructed(trace: &PhotoTrace) -> GrayImage {
    reconstructed_at(trace, trace.width, trace.height)
}

/// [`reconstructed`] drawn `w x h` pixels (the window's preview of a large photo): each pixel shows the
/// photo's pixel under its centre.
pub fn reconstructed_at(trace: &PhotoTrace, w: usize, h: usize) -> GrayImage {
    if w == 0 || h == 0 {
        return GrayImage::default();
    }
    let mut out = vec![0u8; w * h];
    let (sx, sy) = (trace.width as f64 / w as f64, trace.height as f64 / h as f64);
    // The preview's pixels whose centres fall in photo pixels `a..b` along one axis.
    let covered = |a: usize, b: usize, s: f64, n: usize| {
        ((a as f64 / s - 0.5).ceil().max(0.0) as usize)..((b as f64 / s - 0.5).ceil().max(0.0) as usize).min(n)
    };
    for region in &trace.regions {
        let r = region.rect;
        let value_at = |i: usize| -> u8 {
            // i is a sample of the curve (a row or a column from the curve's start).
            if let Some(stripes) = &region.stripes {
                let k = (i as f64 - stripes.start_row) / stripes.width_rows;
                if k >= 0.0 && (k as usize) < stripes.chips.len() {
                    return 255 * stripes.chips[k as usize];
                }
                return 64;
            }
            if (region.span.0..region.span.1).contains(&i) { 255 * region.curve.binary[i] } else { 64 }
        };
        for py in covered(r.y, r.y + r.h, sy, h) {
            let y = ((py as f64 + 0.5) * sy) as usize;
            for px in covered(r.x, r.x + r.w, sx, w) {
                let x = ((px as f64 + 0.5) * sx) as usize;
                let i = match region.axis {
                    StripeAxis::Rows => y.saturating_sub(region.curve.start),
                    StripeAxis::Columns => x.saturating_sub(region.curve.start),
                };
                out[py * w + px] = value_at(i);
            }
        }
    }
    GrayImage::from_raw(w as u32, h as u32, out).unwrap_or_default()
}

/// The level range a curve's plot should show: its 0.5th and 99.5th percentiles.
pub fn curve_range(x: &[f32]) -> (f32, f32) {
    percentiles(x, 0.005)
}
