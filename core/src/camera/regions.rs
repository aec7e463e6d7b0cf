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
    let histogram = histogram(&means);
    let background = quantile(&means, &histogram, BACKGROUND_QUANTILE);
    let threshold = otsu(&histogram, means.len()).max(background + MIN_CONTRAST);
    // Hysteresis: a region is the blocks above a low threshold connected to one above the high one, so
    // that a lamp's dim rim (where its stripes are still clear) belongs to it.
    let low = background + (MIN_CONTRAST / 3.0).max(RIM_SHARE * (threshold - background));
    let bright: Vec<bool> = means.iter().map(|&m| m > threshold).collect();
    let mut lit: Vec<bool> = means.iter().map(|&m| m > low).collect();
    let gap = gap_px.div_ceil(strips.block).max(1);
    fill_gaps(&mut lit, bw, bh, gap);

    // Connected runs: each row of blocks cut into runs of lit blocks, a run joined to each run of the row
    // above that it touches (a union-find over runs). A lit wall is one run a row; a flood fill visiting
    // each block took a quarter of the whole decode.
    let runs = lit_runs(&lit, bw, bh);
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    let mut above = 0..0;
    let mut here_start = 0;
    for (i, run) in runs.iter().enumerate() {
        if i == here_start || runs[i - 1].y != run.y {
            above = if i > 0 && runs[i - 1].y + 1 == run.y { here_start..i } else { i..i };
            here_start = i;
        }
        for j in above.clone() {
            if runs[j].x0 < run.x1 && run.x0 < runs[j].x1 {
                union(&mut parent, i, j);
            }
        }
    }
    // Each component's extent, its blocks, and the first bright block in raster order (the order a scan
    // meets the regions in, which breaks ties of size).
    let mut parts: Vec<Part> = Vec::new();
    let mut part_of = vec![usize::MAX; runs.len()];
    for (i, run) in runs.iter().enumerate() {
        let root = find_root(&mut parent, i);
        if part_of[root] == usize::MAX {
            part_of[root] = parts.len();
            parts.push(Part::default());
        }
        part_of[i] = part_of[root];
        parts[part_of[i]].add(run, &bright[run.y * bw..(run.y + 1) * bw], &means[run.y * bw..(run.y + 1) * bw]);
    }
    let mut masks: Vec<Vec<bool>> = parts.iter().map(|p| vec![false; p.w() * p.h()]).collect();
    for (i, run) in runs.iter().enumerate() {
        let (part, mask) = (&parts[part_of[i]], &mut masks[part_of[i]]);
        let row = (run.y - part.y0) * part.w();
        mask[row + run.x0 - part.x0..row + run.x1 - part.x0].fill(true);
    }
    let mut regions: Vec<(usize, Region)> = parts
        .iter()
        .zip(masks)
        .filter(|(p, _)| p.first_bright != usize::MAX)
        .map(|(p, mask)| {
            let (px0, py0) = (p.x0 * strips.block, p.y0 * strips.block);
            let rect = Rect {
                x: px0,
                y: py0,
                w: (p.x1 * strips.block).min(strips.width) - px0,
                h: (p.y1 * strips.block).min(strips.height) - py0,
            };
            let region = Region {
                rect,
                bx0: p.x0,
                by0: p.y0,
                bw: p.w(),
                bh: p.h(),
                lit: mask,
                blocks: p.blocks,
                level: (p.sum / p.blocks as f64) as f32,
                background,
            };
            (p.first_bright, region)
        })
        .collect();
    regions.sort_by_key(|(first, _)| *first);
    let mut regions: Vec<Region> = regions.into_iter().map(|(_, r)| r).collect();
    regions.retain(|r| r.bw >= MIN_SIDE_BLOCKS && r.bh >= MIN_SIDE_BLOCKS);
    regions.sort_by_key(|r| std::cmp::Reverse(r.blocks));
    regions.truncate(MAX_REGIONS);
    regions
}

/// A run of lit blocks in block row `y`, columns `x0..x1`.
#[derive(Debug, Clone, Copy)]
struct Run {
    y: usize,
    x0: usize,
    x1: usize,
}

/// Every row's runs of lit blocks, row by row.
fn lit_runs(lit: &[bool], w: usize, h: usize) -> Vec<Run> {
    (0..h).flat_map(|y| runs(&lit[y * w..(y + 1) * w]).map(move |(x0, x1)| Run { y, x0, x1 })).collect()
}

/// The runs of `true` in `row`, as half-open ranges of its indices.
pub(super) fn runs(row: &[bool]) -> impl Iterator<Item = (usize, usize)> + '_ {
    let mut k = 0;
    std::iter::from_fn(move || {
        let start = k + row[k..].iter().position(|&lit| lit)?;
        let end = row[start..].iter().position(|&lit| !lit).map_or(row.len(), |i| start + i);
        k = end;
        Some((start, end))
    })
}

fn find_root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Joins the sets of runs `a` and `b`; a set's root is its earliest run.
fn union(parent: &mut [usize], a: usize, b: usize) {
    let (ra, rb) = (find_root(parent, a), find_root(parent, b));
    if ra != rb {
        parent[ra.max(rb)] = ra.min(rb);
    }
}

/// One connected set of runs, as it is gathered: its box in blocks (half-open), its blocks, the sum of their
/// means, and the raster index of its first bright block (`usize::MAX` for none).
#[derive(Debug)]
struct Part {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
    blocks: usize,
    sum: f64,
    first_bright: usize,
}

impl Default for Part {
    fn default() -> Self {
        Self { x0: usize::MAX, y0: usize::MAX, x1: 0, y1: 0, blocks: 0, sum: 0.0, first_bright: usize::MAX }
    }
}

impl Part {
    /// Adds `run`, given its row's bright flags and means.
    fn add(&mut self, run: &Run, bright: &[bool], means: &[f32]) {
        (self.x0, self.y0) = (self.x0.min(run.x0), self.y0.min(run.y));
        (self.x1, self.y1) = (self.x1.max(run.x1), self.y1.max(run.y + 1));
        self.blocks += run.x1 - run.x0;
        self.sum += means[run.x0..run.x1].iter().map(|&m| f64::from(m)).sum::<f64>();
        if let Some(x) = (run.x0..run.x1).find(|&x| bright[x]) {
            self.first_bright = self.first_bright.min(run.y * bright.len() + x);
        }
    }

    fn w(&self) -> usize {
        self.x1 - self.x0
    }

    fn h(&self) -> usize {
        self.y1 - self.y0
    }
}

/// Fills each run of at most `gap` unlit blocks that has lit blocks at both ends, along every row and every
/// column of the block grid (the dark stripes inside a lamp run along one or the other).
fn fill_gaps(lit: &mut [bool], w: usize, h: usize, gap: usize) {
    let original = lit.to_vec();
    for y in 0..h {
        let mut last_lit: Option<usize> = None;
        for x in 0..w {
            if original[y * w + x] {
                if let Some(prev) = last_lit
                    && x - prev > 1
                    && x - prev - 1 <= gap
                {
                    lit[y * w + prev + 1..y * w + x].fill(true);
                }
                last_lit = Some(x);
            }
        }
    }
    // The columns row by row, each column's last lit block kept: the grid is read in memory order.
    let mut last_lit: Vec<Option<usize>> = vec![None; w];
    for y in 0..h {
        for (x, last) in last_lit.iter_mut().enumerate() {
            if !original[y * w + x] {
                continue;
            }
            if let Some(prev) = *last
                && y - prev > 1
                && y - prev - 1 <= gap
            {
                for j in prev + 1..y {
                    lit[j * w + x] = true;
                }
            }
            *last = Some(y);
        }
    }
}

/// How many of `x` fall in each gray level 0 to 255 (clamped).
fn histogram(x: &[f32]) -> [u32; 256] {
    // Four counts kept apart and added at the end: a lit wall puts most blocks in a few levels, and one
    // count would wait on its own last increment.
    let mut parts = [[0u32; 256]; 4];
    let quads = x.chunks_exact(4);
    let rest = quads.remainder();
    for quad in quads {
        for (part, &v) in parts.iter_mut().zip(quad) {
            part[gray_bin(v)] += 1;
        }
    }
    for &v in rest {
        parts[0][gray_bin(v)] += 1;
    }
    std::array::from_fn(|i| parts.iter().map(|p| p[i]).sum())
}

/// A level's bin, 0 to 255; NaN goes to 0. By way of `i32`, which SSE2 converts in one instruction.
fn gray_bin(v: f32) -> usize {
    (v as i32).clamp(0, 255) as usize
}

/// The `q` quantile of `x` (0 when empty), given its [`histogram`]: the gray level that holds it found from
/// the counts, then the value chosen among that level's values alone.
fn quantile(x: &[f32], histogram: &[u32; 256], q: f64) -> f32 {
    if x.is_empty() {
        return 0.0;
    }
    let k = (((x.len() - 1) as f64 * q).round() as usize).min(x.len() - 1);
    let mut below = 0usize;
    let mut level = 0;
    for (bin, &count) in histogram.iter().enumerate() {
        if below + count as usize > k {
            level = bin;
            break;
        }
        below += count as usize;
    }
    let mut values: Vec<f32> = x.iter().copied().filter(|&v| gray_bin(v) == level).collect();
    *values.select_nth_unstable_by(k - below, f32::total_cmp).1
}

/// Otsu's threshold of gray levels 0 to 255: the level that best splits `total` values, counted in
/// `histogram`, into two classes.
fn otsu(histogram: &[u32; 256], total: usize) -> f32 {
    let total = total as f64;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A gray image of 8-pixel blocks: `grid` rows of `#` (lit, 200) and `.` (dark, 20).
    fn strips(grid: &[&str]) -> Strips {
        let (bw, bh) = (grid[0].len(), grid.len());
        let (w, h) = (bw * 8, bh * 8);
        let pixels: Vec<u8> =
            (0..w * h).map(|i| if grid[i / w / 8].as_bytes()[i % w / 8] == b'#' { 200 } else { 20 }).collect();
        Strips::new(&pixels, w, h)
    }

    #[test]
    fn a_region_joined_below_its_arms_is_one_and_separate_ones_are_ordered_by_size() {
        // A U whose arms meet only in its last row (two runs a row above it), and a smaller square apart.
        let s = strips(&[
            "#...#.......", //
            "#...#.......",
            "#...#...###.",
            "#...#...###.",
            "#####...###.",
            "............",
        ]);
        let regions = find(&s, 0);
        assert_eq!(regions.len(), 2, "{regions:?}");
        let u = &regions[0];
        assert_eq!((u.bx0, u.by0, u.bw, u.bh, u.blocks), (0, 0, 5, 5, 13));
        assert_eq!(u.rect, Rect { x: 0, y: 0, w: 40, h: 40 });
        assert!(u.is_lit(0, 0) && u.is_lit(4, 0) && u.is_lit(2, 4) && !u.is_lit(2, 2));
        let square = &regions[1];
        assert_eq!((square.bx0, square.by0, square.bw, square.bh, square.blocks), (8, 2, 3, 3, 9));
        assert!((u.level - 200.0).abs() < 1e-3 && (u.background - 20.0).abs() < 1e-3);
    }

    #[test]
    fn gaps_no_longer_than_asked_are_filled_along_rows_and_columns() {
        let s = strips(&[
            "#.#..#", //
            "......", "#.....", "#.....",
        ]);
        // A gap of one block (8 px) is filled, one of two is not: (0, 0) joins (2, 0) across a row and
        // (0, 2) across the column; (5, 0) stays apart and, at one block, is too small to be a region.
        let regions = find(&s, 8);
        assert_eq!(regions.len(), 1, "{regions:?}");
        assert_eq!((regions[0].bx0, regions[0].by0, regions[0].bw, regions[0].bh), (0, 0, 3, 4));
        assert!(regions[0].is_lit(0, 1) && regions[0].is_lit(1, 0) && !regions[0].is_lit(1, 1));
    }
}
