//! A grid of strengths as an image for a texture: the heat ramp from the weakest to the strongest value,
//! grey where the grid is sparse (no fingerprint near), clear where nothing is known. Pure: it runs on a
//! job's thread, and only the upload to a texture waits for the UI. Its colour bar, to draw beside it, is
//! coloured by the same [`cell_colour`].

use egui::{Color32, ColorImage};
use lumisurvey_core::survey::coverage::Grid;

use crate::gui::theme::{SPARSE, heat};
use crate::gui::widgets::floor_plot::Extent;

/// Between the colour bar's labels, this many strengths are marked.
const BAR_TICKS: usize = 3;

/// A cell's colour at `t` from 0 (the weakest) to 1 (the strongest): the heat ramp, a quarter seen through,
/// so that the plan shows under it.
pub fn cell_colour(t: f32) -> Color32 {
    heat(t).gamma_multiply(0.75)
}

/// The colour bar of a heatmap over `(lo, hi)` dBFS: the strongest at the top, labelled at both ends and
/// marked at [`BAR_TICKS`] strengths between.
pub fn colour_bar_ui(ui: &mut egui::Ui, (lo, hi): (f64, f64)) {
    ui.label(format!("{hi:.0} dBFS"));
    let height = (ui.available_height() - 2.0 * ui.spacing().interact_size.y).max(40.0);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(18.0, height), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let strips = 64;
    for i in 0..strips {
        let (top, bottom) = (i as f32 / strips as f32, (i + 1) as f32 / strips as f32);
        let strip =
            egui::Rect::from_x_y_ranges(rect.x_range(), rect.top() + top * height..=rect.top() + bottom * height);
        // Strips run from the top (strong) down; each is coloured at its middle.
        painter.rect_filled(strip.expand2(egui::vec2(0.0, 0.5)), 0.0, cell_colour(1.0 - (top + bottom) / 2.0));
    }
    let text = ui.visuals().text_color();
    let font = egui::TextStyle::Small.resolve(ui.style());
    for k in 1..=BAR_TICKS {
        let t = k as f32 / (BAR_TICKS + 1) as f32;
        let y = rect.bottom() - t * height;
        let dbfs = lo + f64::from(t) * (hi - lo);
        ui.painter().hline(rect.right()..=rect.right() + 4.0, y, egui::Stroke::new(1.0, text));
        let at = egui::pos2(rect.right() + 6.0, y);
        ui.painter().text(at, egui::Align2::LEFT_CENTER, format!("{dbfs:.0}"), font.clone(), text);
    }
    ui.label(format!("{lo:.0} dBFS"));
}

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
                pixels[at] = cell_colour(t);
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
