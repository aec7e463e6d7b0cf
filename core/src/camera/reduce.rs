//! The one pass over the pixels: every later step reads these sums, never the image.
//!
//! For a block size `B`, each row's sums over column blocks (`rows[y][bx]`, the sum of `B` pixels), each
//! column's sums over row blocks (`cols[by][x]`), and each block's sum (`totals`, gathered in the same pass).
//! A lit region's curve along the rows sums the `rows` entries of its lit blocks, along the columns the
//! `cols` entries. `u16` holds a sum of up to 257 pixels of 255.

/// The sums of one pass over a gray image.
#[derive(Debug, Clone)]
pub struct Strips {
    pub width: usize,
    pub height: usize,
    /// Pixels a block a side.
    pub block: usize,
    /// Blocks across and down (the last ones may be partial).
    pub blocks_x: usize,
    pub blocks_y: usize,
    /// `rows[y * blocks_x + bx]`: the sum of row `y` over column block `bx`.
    rows: Vec<u16>,
    /// `cols[by * width + x]`: the sum of column `x` over row block `by`.
    cols: Vec<u16>,
    /// `totals[by * blocks_x + bx]`: the sum of block (`bx`, `by`).
    totals: Vec<u32>,
}

/// The sums of `row`'s whole blocks of `block` (8 or 16) pixels into `out`. Written for a fixed block so that
/// the compiler makes each sum one instruction (SSE2's sum of absolute differences from zero, on x86-64).
fn block_sums(row: &[u8], block: usize, out: &mut [u16]) {
    fn sums<const N: usize>(row: &[u8], out: &mut [u16]) {
        for (slot, chunk) in out.iter_mut().zip(row.chunks_exact(N)) {
            let chunk: &[u8; N] = chunk.try_into().expect("chunks of N");
            *slot = chunk.iter().map(|&p| u32::from(p)).sum::<u32>() as u16;
        }
    }
    match block {
        8 => sums::<8>(row, out),
        16 => sums::<16>(row, out),
        _ => {
            for (slot, chunk) in out.iter_mut().zip(row.chunks_exact(block)) {
                *slot = chunk.iter().map(|&p| u16::from(p)).sum();
            }
        }
    }
}

/// The block size for an image: 8 pixels up to about 4 megapixels' long side, 16 above, so that the
/// block grid stays near 500 blocks a side.
pub fn block_size(width: usize, height: usize) -> usize {
    if width.max(height) > 4096 { 16 } else { 8 }
}

impl Strips {
    /// One pass over `pixels` (row-major, `width * height` gray levels).
    pub fn new(pixels: &[u8], width: usize, height: usize) -> Self {
        debug_assert_eq!(pixels.len(), width * height);
        let block = block_size(width, height);
        let blocks_x = width.div_ceil(block);
        let blocks_y = height.div_ceil(block);
        // Nothing is zeroed first: a block row's first pixel row starts its sums, the others add to them.
        let mut rows = Vec::with_capacity(height * blocks_x);
        let mut cols: Vec<u16> = Vec::with_capacity(blocks_y * width);
        let mut totals: Vec<u32> = Vec::with_capacity(blocks_y * blocks_x);
        let whole = width / block;
        for (y, row) in pixels.chunks_exact(width.max(1)).enumerate().take(height) {
            rows.resize(rows.len() + blocks_x, 0);
            let row_sums = &mut rows[y * blocks_x..];
            block_sums(row, block, &mut row_sums[..whole]);
            if whole < blocks_x {
                row_sums[whole] = row[whole * block..].iter().map(|&p| u16::from(p)).sum();
            }
            let by = y / block;
            if y % block == 0 {
                totals.extend(row_sums.iter().map(|&s| u32::from(s)));
                cols.extend(row.iter().map(|&p| u16::from(p)));
                continue;
            }
            for (total, &s) in totals[by * blocks_x..].iter_mut().zip(&*row_sums) {
                *total += u32::from(s);
            }
            for (slot, &p) in cols[by * width..].iter_mut().zip(row) {
                *slot += u16::from(p);
            }
        }
        Self { width, height, block, blocks_x, blocks_y, rows, cols, totals }
    }

    /// Pixel columns of block `bx` (the last may be narrower).
    pub fn block_width(&self, bx: usize) -> usize {
        self.block.min(self.width - bx * self.block)
    }

    /// Pixel rows of block `by`.
    pub fn block_height(&self, by: usize) -> usize {
        self.block.min(self.height - by * self.block)
    }

    /// Each block's mean gray level, `blocks_y` rows of `blocks_x`.
    pub fn block_means(&self) -> Vec<f32> {
        let mut means = Vec::with_capacity(self.totals.len());
        for by in 0..self.blocks_y {
            let h = self.block_height(by);
            let totals = &self.totals[by * self.blocks_x..(by + 1) * self.blocks_x];
            let whole = self.width / self.block;
            let area = (h * self.block) as f32;
            means.extend(totals[..whole].iter().map(|&s| s as f32 / area));
            if whole < self.blocks_x {
                means.push(totals[whole] as f32 / (h * self.block_width(whole)) as f32);
            }
        }
        means
    }

    /// Row `y`'s sum over column block `bx`.
    pub fn row_sum(&self, y: usize, bx: usize) -> u16 {
        self.rows[y * self.blocks_x + bx]
    }

    /// Row `y`'s sums over every column block.
    pub fn row_sums(&self, y: usize) -> &[u16] {
        &self.rows[y * self.blocks_x..(y + 1) * self.blocks_x]
    }

    /// Every column's sum over row block `by`.
    pub fn col_sums(&self, by: usize) -> &[u16] {
        &self.cols[by * self.width..(by + 1) * self.width]
    }

    /// Column `x`'s sum over row block `by`.
    pub fn col_sum(&self, by: usize, x: usize) -> u16 {
        self.cols[by * self.width + x]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sums_are_those_of_the_pixels() {
        // Sizes that leave partial blocks, and both block sizes.
        for (w, h) in [(37usize, 21usize), (4100, 3), (1, 1), (16, 8), (24, 9), (4112, 17), (5, 40)] {
            let pixels: Vec<u8> = (0..w * h).map(|i| ((i * 7919 + i / 13) % 256) as u8).collect();
            let s = Strips::new(&pixels, w, h);
            for y in 0..h {
                for bx in 0..s.blocks_x {
                    let naive: u16 =
                        (bx * s.block..(bx * s.block + s.block).min(w)).map(|x| u16::from(pixels[y * w + x])).sum();
                    assert_eq!(s.row_sum(y, bx), naive, "row {y}, block {bx}");
                }
            }
            for by in 0..s.blocks_y {
                for x in 0..w {
                    let naive: u16 =
                        (by * s.block..(by * s.block + s.block).min(h)).map(|y| u16::from(pixels[y * w + x])).sum();
                    assert_eq!(s.col_sum(by, x), naive, "block row {by}, column {x}");
                }
            }
            let means = s.block_means();
            for by in 0..s.blocks_y {
                for bx in 0..s.blocks_x {
                    let (xs, ys) =
                        (bx * s.block..(bx * s.block + s.block).min(w), by * s.block..(by * s.block + s.block).min(h));
                    let sum: u32 =
                        ys.clone().flat_map(|y| xs.clone().map(move |x| y * w + x)).map(|i| u32::from(pixels[i])).sum();
                    let naive = sum as f32 / (xs.len() * ys.len()) as f32;
                    assert_eq!(means[by * s.blocks_x + bx], naive, "{w}x{h}: block ({bx}, {by})");
                }
            }
        }
    }
}
