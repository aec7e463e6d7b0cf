//! A grid of strengths as an image for a texture: the heat ramp from the weakest to the strongest value,
//! grey where the grid is sparse (no fingerprint near), clear where nothing is known. Pure: it runs on a
//! job's thread, and only the upload to a texture waits for the UI.

use egui::{Color32, ColorImage};
use lumisurvey_core::survey::coverage::Grid;

use crate::gui::theme::{SPARSE, heat};
use crate::gui::widgets::floor_plot::Extent;

/// `grid` coloured over `range_dbfs`, its cells farther than `sparse_m` from a fingerprint grey.
pub fn heat_image(grid: &Grid, (lo, hi): (f64, f64), sparse_m: f64) -> ColorImage {
    let mut pixels = vec![Color32::TRANSPARENT; grid.columns * grid.rows];
    for row in 0..grid.rows {
        for column in 0..grid.columns {
            let i = row * grid.columns + column;
            // Image rows go down; grid rows go up the floor.
            let at = (grid.rows - 1 - row) * grid.columns + column;
            if grid.nearest_m[i] > sparse_m {
                pixels[at] = SPARSE;
            } else if let Some(v) = grid.strength_dbfs[i] {
                let t = ((v - lo) / (hi - lo).max(1e-6)) as f32;
                pixels[at] = heat(t).gamma_multiply(0.75);
            }
        }
    }
    ColorImage::new([grid.columns, grid.rows], pixels)
}

/// The rectangle of floor metres the grid covers.
pub fn grid_extent_m(grid: &Grid) -> Extent {
    let size = (grid.columns as f64 * grid.cell_m, grid.rows as f64 * grid.cell_m);
    (grid.min_m, (grid.min_m.0 + size.0, grid.min_m.1 + size.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_image_is_upside_down_to_the_grid_and_greys_the_sparse_cells() {
        // Two rows: the bottom one strong and near, the top one far from any fingerprint.
        let grid = Grid {
            min_m: (0.0, 0.0),
            cell_m: 1.0,
            columns: 2,
            rows: 2,
            strength_dbfs: vec![Some(-20.0), Some(-40.0), None, None],
            nearest_m: vec![0.0, 0.0, 9.0, 9.0],
        };
        let image = heat_image(&grid, (-40.0, -20.0), 1.0);
        assert_eq!(image.size, [2, 2]);
        assert_eq!(image.pixels[0], SPARSE, "the grid's top row is the image's first");
        assert_eq!(image.pixels[2], heat(1.0).gamma_multiply(0.75));
        assert_eq!(image.pixels[3], heat(0.0).gamma_multiply(0.75));
        assert_eq!(grid_extent_m(&grid), ((0.0, 0.0), (2.0, 2.0)));
    }
}
