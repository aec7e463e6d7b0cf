//! The one pass over the pixels: every later step reads these sums, never the image.
//!
//! For a block size `B`, each row's sums over column blocks (`rows[y][bx]`, the sum of `B` pixels) and each
//! column's sums over row blocks (`cols[by][x]`). A block's mean is a sum of `B` entries of either; a lit
//! region's curve along the rows sums the `rows` entries of its lit blocks, along the columns the `cols`
//! entries. `u16` holds a sum of up to 257 pixels of 255.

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
}

/// The sum of eight gray levels, four lanes at a time in one word.
fn sum8(bytes: &[u8]) -> u16 {
    let mut word = [0u8; 8];
    word.copy_from_slice(bytes);
    let x = u64::from_le_bytes(word);
    let pairs = (x & 0x00ff_00ff_00ff_00ff) + ((x >> 8) & 0x00ff_00ff_00ff_00ff);
    (pairs.wrapping_mul(0x0001_0001_0001_0001) >> 48) as u16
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
        let mut rows = vec![0u16; height * blocks_x];
        let mut cols = vec![0u16; blocks_y * width];
        for (y, row) in pixels.chunks_exact(width.max(1)).enumerate().take(height) {
            let row_sums = &mut rows[y * blocks_x..(y + 1) * blocks_x];
            let whole = width / block;
            for (slot, chunk) in row_sums.iter_mut().zip(row.chunks_exact(block)) {
                *slot = chunk.chunks_exact(8).map(sum8).sum();
            }
            if whole < blocks_x {
                row_sums[whole] = row[whole * block..].iter().map(|&p| u16::from(p)).sum();
            }
            let by = y / block;
            let col_sums = &mut cols[by * width..(by + 1) * width];
            for (slot, &p) in col_sums.iter_mut().zip(row) {
                *slot += u16::from(p);
            }
        }
        Self { width, height, block, blocks_x, blocks_y, rows, cols }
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
        let mut means = vec![0.0f32; self.blocks_x * self.blocks_y];
        for by in 0..self.blocks_y {
            let y0 = by * self.block;
            let h = self.block_height(by);
            let out = &mut means[by * self.blocks_x..(by + 1) * self.blocks_x];
            for y in y0..y0 + h {
                for (slot, &s) in out.iter_mut().zip(&self.rows[y * self.blocks_x..(y + 1) * self.blocks_x]) {
                    *slot += f32::from(s);
                }
            }
            for (bx, slot) in out.iter_mut().enumerate() {
                *slot /= (h * self.block_width(bx)) as f32;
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
        for (w, h) in [(37usize, 21usize), (4100, 3)] {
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
        }
    }
}
