//! Lit regions: where a lamp, or the wall it lights, fills the picture with stripes.
//!
//! On the block means of [`Strips`]: a threshold between the dark background and the lit blocks (Otsu's,
//! never less than [`MIN_CONTRAST`] gray levels above the background, the blocks' 10th percentile), the dark stripes inside a lamp
//! filled (a gap of unlit blocks no longer than the longest dark stripe expected, between lit blocks along a
//! row or a column of blocks), then the blocks connected to a lit one that are above a lower threshold (a
//! lamp's dim rim still carries stripes). Regions too small to hold stripes (a clock
//! overlay, a reflection, a hot pixel) are dropped. Regions touching the border are kept: a lit wall fills
//! the whole frame.

use serde::Serialize;

use super::reduce::Strips;

/// The least difference, in gray levels, between the lit threshold and the background's median.
pub const MIN_CONTRAST: f32 = 12.0;
/// The share of blocks darker than the background level: a lamp rarely fills nine tenths of a photo.
const BACKGROUND_QUANTILE: f64 = 0.1;
/// A region reaches out to the blocks this share of the way from the background to the lit threshold.
const RIM_SHARE: f32 = 0.15;
/// The least size of a region, in blocks along each side.
const MIN_SIDE_BLOCKS: usize = 3;
/// At most this many regions a photo, the largest first.
pub const MAX_REGIONS: usize = 16;

/// A rectangle of the image in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Rect {
    pub x: usize,
    pub y: usize,
    pub w: usize,
    pub h: usize,
}

/// One lit region: its bounding box and which blocks of it are lit.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub rect: Rect,
    /// The bounding box in blocks.
    pub bx0: usize,
    pub by0: usize,
    pub bw: usize,
    pub bh: usize,
    /// `lit[(by - by0) * bw + (bx - bx0)]`.
    pub lit: Vec<bool>,
    /// Lit blocks.
    pub blocks: usize,
    /// The region's mean gray level and the background's (the blocks' 10th percentile).
    pub level: f32,
    pub background: f32,
}

impl Region {
    pub fn is_lit(&self, bx: usize, by: usize) -> bool {
        bx >= self.bx0
            && by >= self.by0
            && bx < self.bx0 + self.bw
            && by < self.by0 + self.bh
            && self.lit[(by - self.by0) * self.bw + (bx - self.bx0)]
    }
}

/// The lit regions of a photo, the largest first. `gap_px` is the longest dark stripe to fill, in pixels.
pub fn find(strips: &Strips, gap_px: usize) -> Vec<Region> {
    let (bw, bh) = (strips.blocks_x, strips.blocks_y);
    if bw == 0 || bh == 0 {
        return Vec::new();
    }
    let means = strips.block_means();
    let background = quantile(&means, BACKGROUND_QUANTILE);
    let threshold = otsu(&means).max(background + MIN_CONTRAST);
    // Hysteresis: a region is the blocks above a low threshold connected to one above the high one, so
    // that a lamp's dim rim (where its stripes are still clear) belongs to it.
    let low = background + (MIN_CONTRAST / 3.0).max(RIM_SHARE * (threshold - background));
    let bright: Vec<bool> = means.iter().map(|&m| m > threshold).collect();
    let mut lit: Vec<bool> = means.iter().map(|&m| m > low).collect();
    let gap = gap_px.div_ceil(strips.block).max(1);
    fill_gaps(&mut lit, bw, bh, gap);

    let mut label = vec![usize::MAX; lit.len()];
    let mut regions = Vec::new();
    let mut stack = Vec::new();
    for start in 0..lit.len() {
        if !bright[start] || label[start] != usize::MAX {
            continue;
        }
        let id = regions.len();
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        let mut members = Vec::new();
        label[start] = id;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % bw, i / bw);
            members.push(i);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
            let mut visit = |j: usize| {
                if lit[j] && label[j] == usize::MAX {
                    label[j] = id;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < bw {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - bw);
            }
            if y + 1 < bh {
                visit(i + bw);
            }
        }
        let (w, h) = (x1 + 1 - x0, y1 + 1 - y0);
        let mut mask = vec![false; w * h];
        let mut sum = 0.0;
        for &i in &members {
            mask[(i / bw - y0) * w + (i % bw - x0)] = true;
            sum += means[i];
        }
        let px0 = x0 * strips.block;
        let py0 = y0 * strips.block;
        let rect = Rect {
            x: px0,
            y: py0,
            w: ((x1 + 1) * strips.block).min(strips.width) - px0,
            h: ((y1 + 1) * strips.block).min(strips.height) - py0,
        };
        regions.push(Region {
            rect,
            bx0: x0,
            by0: y0,
            bw: w,
            bh: h,
            lit: mask,
            blocks: members.len(),
            level: sum / members.len() as f32,
            background,
        });
    }
    regions.retain(|r| r.bw >= MIN_SIDE_BLOCKS && r.bh >= MIN_SIDE_BLOCKS);
    regions.sort_by_key(|r| std::cmp::Reverse(r.blocks));
    regions.truncate(MAX_REGIONS);
    regions
}

/// Fills each run of at most `gap` unlit blocks that has lit blocks at both ends, along every row and every
/// column of the block grid (the dark stripes inside a lamp run along one or the other).
fn fill_gaps(lit: &mut [bool], w: usize, h: usize, gap: usize) {
    let original = lit.to_vec();
    let fill_line = |index: &dyn Fn(usize) -> usize, len: usize, lit: &mut [bool]| {
        let mut last_lit: Option<usize> = None;
        for k in 0..len {
            if original[index(k)] {
                if let Some(prev) = last_lit
                    && k - prev > 1
                    && k - prev - 1 <= gap
                {
                    for j in prev + 1..k {
                        lit[index(j)] = true;
                    }
                }
                last_lit = Some(k);
            }
        }
    };
    for y in 0..h {
        fill_line(&|k| y * w + k, w, lit);
    }
    for x in 0..w {
        fill_line(&|k| k * w + x, h, lit);
    }
}

/// The `q` quantile of `x` (0 when empty).
fn quantile(x: &[f32], q: f64) -> f32 {
    if x.is_empty() {
        return 0.0;
    }
    let mut values = x.to_vec();
    let k = (((values.len() - 1) as f64 * q).round() as usize).min(values.len() - 1);
    *values.select_nth_unstable_by(k, f32::total_cmp).1
}

/// Otsu's threshold of gray levels 0 to 255: the level that best splits `x` into two classes.
fn otsu(x: &[f32]) -> f32 {
    let mut histogram = [0u32; 256];
    for &v in x {
        histogram[v.clamp(0.0, 255.0) as usize] += 1;
    }
    let total = x.len() as f64;
    let sum_all: f64 = histogram.iter().enumerate().map(|(i, &c)| i as f64 * f64::from(c)).sum();
    let (mut weight_low, mut sum_low) = (0.0, 0.0);
    let (mut best, mut best_t) = (-1.0, 0usize);
    for (t, &count) in histogram.iter().enumerate() {
        weight_low += f64::from(count);
        sum_low += t as f64 * f64::from(count);
        let weight_high = total - weight_low;
        if weight_low == 0.0 || weight_high == 0.0 {
            continue;
        }
        let mean_low = sum_low / weight_low;
        let mean_high = (sum_all - sum_low) / weight_high;
        let between = weight_low * weight_high * (mean_low - mean_high).powi(2);
        if between > best {
            best = between;
            best_t = t;
        }
    }
    best_t as f32 + 0.5
}
