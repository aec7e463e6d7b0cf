//! A rolling-shutter photo of beacons, from a seed.
//!
//! Sensor row `s` starts its exposure at `t_s = t0 + s Tr` and integrates the light until `t_s + E`, so its
//! level from a lamp is the lamp's mean output over that window: `(1 - depth) + depth * on(t_s, t_s + E)`,
//! with `on` the share of the window the LED is on (the chip wave's running integral makes it exact for any
//! exposure, smear included). A pixel is the scene's reflectance (1 plus a smooth texture) times the sum of
//! the dark background and each lamp's brightness, spatial profile (a disc with a soft edge, or a lit wall
//! filling the frame, either falling off from its centre) and row level; then vignetting, a Gaussian lens
//! blur, sensor noise (read noise and shot noise), 8-bit quantization and, optionally, JPEG compression.
//! With [`StripeAxis::Columns`] the sensor's rows are the image's columns: a photo stored portrait.

use image::GrayImage;

use super::{Beacon, ChipWave, Rng};
use crate::camera::StripeAxis;
use crate::camera::images::gaussian_blur_2d;

/// One lamp in a photo.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoLamp {
    pub beacon: Beacon,
    /// The lamp's centre, as shares of the image's width and height.
    pub centre: (f64, f64),
    /// The lamp's radius in pixels; `None` lights the whole frame (a wall lit by the lamp).
    pub radius_px: Option<f64>,
    /// Gray levels the lamp adds at its centre when on.
    pub brightness: f64,
    /// How much the light falls off from the centre: at the disc's edge (or the frame's corner) it is
    /// `1 - falloff` of the centre's.
    pub falloff: f64,
}

impl PhotoLamp {
    /// A wall lit evenly but for a mild falloff, as the paper photographs its beacons.
    pub fn wall(beacon: Beacon) -> Self {
        Self { beacon, centre: (0.5, 0.5), radius_px: None, brightness: 180.0, falloff: 0.3 }
    }

    /// A lamp seen directly: a disc of `radius_px` at `centre`.
    pub fn disc(beacon: Beacon, centre: (f64, f64), radius_px: f64) -> Self {
        Self { beacon, centre, radius_px: Some(radius_px), brightness: 200.0, falloff: 0.3 }
    }
}

/// A photo's camera and scene.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoScene {
    pub width: u32,
    pub height: u32,
    /// Seconds between consecutive sensor rows.
    pub row_time_s: f64,
    pub exposure_s: f64,
    /// Along which of the image's axes the sensor's rows follow one another.
    pub stripes: StripeAxis,
    pub lamps: Vec<PhotoLamp>,
    /// The dark scene's gray level.
    pub background: f64,
    /// How far the scene's reflectance varies about 1 (a textured wall or floor): six waves summed over
    /// the square root of six, so its standard deviation is 0.71 times this and its extremes 2.45 times.
    pub texture: f64,
    /// The corners are darker by this share.
    pub vignetting: f64,
    /// The lens blur's standard deviation, pixels.
    pub blur_px: f64,
    /// Read noise, gray levels (shot noise adds `sqrt(level / 50)`).
    pub noise: f64,
    /// JPEG quality 1 to 100, or `None` for a lossless image.
    pub jpeg_quality: Option<u8>,
    /// A clock-like overlay burnt into a corner, as some cameras print the time.
    pub overlay: bool,
    /// When the first row's exposure starts, seconds after the beacons started (a video's frame `k` at
    /// `k / fps`); `None`: a time drawn from the seed.
    pub start_s: Option<f64>,
    pub seed: u64,
}

impl PhotoScene {
    /// A clean photo of `width x height` at 20 us a row and 1/16000 s.
    pub fn new(width: u32, height: u32, lamps: Vec<PhotoLamp>, seed: u64) -> Self {
        Self {
            width,
            height,
            row_time_s: 20e-6,
            exposure_s: 1.0 / 16_000.0,
            stripes: StripeAxis::Rows,
            lamps,
            background: 12.0,
            texture: 0.05,
            vignetting: 0.2,
            blur_px: 1.0,
            noise: 2.0,
            jpeg_quality: None,
            overlay: false,
            start_s: None,
            seed,
        }
    }

    /// Sensor rows of the image.
    pub fn sensor_rows(&self) -> usize {
        match self.stripes {
            StripeAxis::Rows => self.height as usize,
            StripeAxis::Columns => self.width as usize,
        }
    }

    /// The photo.
    pub fn render(&self) -> GrayImage {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut rng = Rng::new(self.seed);
        // Each lamp's level at each sensor row, from the exposure window's share of "on".
        let drawn = rng.range(0.0, 0.05);
        let t0 = self.start_s.unwrap_or(drawn);
        let levels: Vec<Vec<f64>> = self.lamps.iter().map(|lamp| self.row_levels(&lamp.beacon, t0)).collect();
        let texture = Texture::new(&mut rng.fork(1), w.max(h) as f64);
        let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
        let corner = (cx * cx + cy * cy).sqrt().max(1.0);
        let mut light = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                let s = match self.stripes {
                    StripeAxis::Rows => y,
                    StripeAxis::Columns => x,
                };
                let mut v = self.background;
                for (lamp, level) in self.lamps.iter().zip(&levels) {
                    v += lamp.brightness * self.profile(lamp, fx, fy) * level[s];
                }
                let reflect = 1.0 + self.texture * texture.at(fx, fy);
                let r = ((fx - cx).powi(2) + (fy - cy).powi(2)).sqrt() / corner;
                let vignette = 1.0 - self.vignetting * r * r;
                light[y * w + x] = (v * reflect * vignette) as f32;
            }
        }
        if self.overlay {
            burn_overlay(&mut light, w, h);
        }
        let light = gaussian_blur_2d(&light, w, h, self.blur_px as f32);
        let mut noise = rng.fork(2);
        let pixels: Vec<u8> = light
            .iter()
            .map(|&v| {
                let v = f64::from(v);
                let sigma = (self.noise * self.noise + v.max(0.0) / 50.0).sqrt();
                (v + sigma * noise.gaussian()).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let image = GrayImage::from_raw(self.width, self.height, pixels).unwrap_or_default();
        match self.jpeg_quality {
            Some(q) => jpeg_round_trip(&image, q).unwrap_or(image),
            None => image,
        }
    }

    /// A lamp's mean output over each sensor row's exposure window: `(1 - depth) + depth * on share`.
    fn row_levels(&self, beacon: &Beacon, t0: f64) -> Vec<f64> {
        let wave = ChipWave::new(&beacon.period_chips());
        (0..self.sensor_rows())
            .map(|s| {
                let t = t0 + s as f64 * self.row_time_s;
                let (p0, p1) = (beacon.chip_phase(t), beacon.chip_phase(t + self.exposure_s));
                let on = if p1 > p0 { (wave.on_integral(p1) - wave.on_integral(p0)) / (p1 - p0) } else { 0.0 };
                (1.0 - beacon.depth) + beacon.depth * on
            })
            .collect()
    }

    /// A lamp's light at a pixel, 0 to 1.
    fn profile(&self, lamp: &PhotoLamp, x: f64, y: f64) -> f64 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let (cx, cy) = (lamp.centre.0 * w, lamp.centre.1 * h);
        let d = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
        match lamp.radius_px {
            Some(radius) => {
                let edge = ((radius - d) / 2.0 + 0.5).clamp(0.0, 1.0);
                edge * (1.0 - lamp.falloff * (d / radius.max(1.0)).min(1.0).powi(2))
            }
            None => {
                let reach = (w * w + h * h).sqrt() / 2.0;
                1.0 - lamp.falloff * (d / reach).min(1.0).powi(2)
            }
        }
    }
}

/// A smooth random pattern from -1 to 1: a few plane waves of long wavelengths.
#[derive(Debug)]
struct Texture {
    waves: Vec<(f64, f64, f64)>,
}

impl Texture {
    fn new(rng: &mut Rng, size: f64) -> Self {
        let waves = (0..6)
            .map(|_| {
                let angle = rng.range(0.0, std::f64::consts::TAU);
                let k = std::f64::consts::TAU / rng.range(size / 40.0, size / 3.0).max(8.0);
                (k * angle.cos(), k * angle.sin(), rng.range(0.0, std::f64::consts::TAU))
            })
            .collect();
        Self { waves }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        self.waves.iter().map(|&(kx, ky, phase)| (kx * x + ky * y + phase).sin()).sum::<f64>() / 6.0_f64.sqrt()
    }
}

/// A clock's digits burnt in near the bottom-left corner: small bright bars.
fn burn_overlay(light: &mut [f32], w: usize, h: usize) {
    let (x0, y0) = (w / 40, h.saturating_sub(h / 20 + 12));
    for digit in 0..10 {
        for bar in 0..3 {
            let (x, y) = (x0 + digit * 9 + bar * 2, y0 + (bar * 3) % 7);
            for yy in y..(y + 10).min(h) {
                for xx in x..(x + 2).min(w) {
                    light[yy * w + xx] = 250.0;
                }
            }
        }
    }
}

/// The image through a JPEG encoder and decoder at `quality`.
fn jpeg_round_trip(image: &GrayImage, quality: u8) -> Option<GrayImage> {
    let mut bytes = Vec::new();
    let encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality.clamp(1, 100));
    image.write_with_encoder(encoder).ok()?;
    Some(image::load_from_memory(&bytes).ok()?.into_luma8())
}
