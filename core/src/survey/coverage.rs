//! Coverage of a floor: one beacon's strength interpolated over a grid of cells from the fingerprints, and
//! how far each cell is from the nearest fingerprint (where the map is sparse).
//!
//! A cell's strength is the inverse-distance-weighted mean (weights `1 / (d^2 + (cell/2)^2)`) of the
//! fingerprints within `radius_m` of its centre, a fingerprint that did not hear the beacon counting as
//! `floor_dbfs`; a cell with no fingerprint that close has none. Fingerprints are bucketed by `radius_m`
//! so that each cell looks at its 3 x 3 buckets only.

use super::Fingerprint;
use crate::frame::BeaconId;

/// A grid of cells over a rectangle of the floor, row 0 at `min_m.1` (the plan's bottom in floor metres).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub min_m: (f64, f64),
    pub cell_m: f64,
    pub columns: usize,
    pub rows: usize,
    /// Row-major strengths, dBFS.
    pub strength_dbfs: Vec<Option<f64>>,
    /// Row-major distance from the cell's centre to the nearest fingerprint, metres (infinite beyond
    /// `radius_m`).
    pub nearest_m: Vec<f64>,
}

impl Grid {
    /// The fraction of cells farther than `sparse_m` from any fingerprint.
    pub fn sparse_fraction(&self, sparse_m: f64) -> f64 {
        let n = self.nearest_m.len().max(1);
        self.nearest_m.iter().filter(|&&d| d > sparse_m).count() as f64 / n as f64
    }

    pub fn centre_m(&self, column: usize, row: usize) -> (f64, f64) {
        (self.min_m.0 + (column as f64 + 0.5) * self.cell_m, self.min_m.1 + (row as f64 + 0.5) * self.cell_m)
    }
}

/// The grid of `beacon` over `min_m..max_m` in cells of `cell_m` (at most 1,000,000 cells: a larger request
/// gets larger cells) from `fingerprints` (those of one floor).
pub fn strength_grid<'a>(
    fingerprints: impl IntoIterator<Item = &'a Fingerprint>,
    beacon: BeaconId,
    (min_m, max_m): ((f64, f64), (f64, f64)),
    cell_m: f64,
    radius_m: f64,
    floor_dbfs: f64,
) -> Grid {
    let (w, h) = ((max_m.0 - min_m.0).max(0.0), (max_m.1 - min_m.1).max(0.0));
    let mut cell_m = if cell_m.is_finite() && cell_m > 0.0 { cell_m } else { 0.25 };
    if (w / cell_m) * (h / cell_m) > 1e6 {
        cell_m = (w * h / 1e6).sqrt();
    }
    let columns = ((w / cell_m).ceil() as usize).max(1);
    let rows = ((h / cell_m).ceil() as usize).max(1);
    let radius_m = if radius_m.is_finite() && radius_m > 0.0 { radius_m } else { 1.5 };
    let points: Vec<(f64, f64, f64)> = fingerprints
        .into_iter()
        .filter(|f| f.x_m.is_finite() && f.y_m.is_finite())
        .map(|f| (f.x_m, f.y_m, f.amplitude_dbfs(beacon).unwrap_or(floor_dbfs)))
        .collect();
    // Buckets of radius_m over the same rectangle, a little wider to hold points just outside it.
    let bucket = |v: f64, min: f64| ((v - min) / radius_m).floor() as i64;
    let (bx, by) = (bucket(max_m.0, min_m.0) + 1, bucket(max_m.1, min_m.1) + 1);
    let mut buckets: std::collections::HashMap<(i64, i64), Vec<usize>> = std::collections::HashMap::new();
    for (i, p) in points.iter().enumerate() {
        let key = (bucket(p.0, min_m.0), bucket(p.1, min_m.1));
        if (-1..=bx).contains(&key.0) && (-1..=by).contains(&key.1) {
            buckets.entry(key).or_default().push(i);
        }
    }
    let mut grid = Grid {
        min_m,
        cell_m,
        columns,
        rows,
        strength_dbfs: Vec::with_capacity(columns * rows),
        nearest_m: Vec::with_capacity(columns * rows),
    };
    let soft = (cell_m / 2.0).powi(2);
    for row in 0..rows {
        for column in 0..columns {
            let (cx, cy) = grid.centre_m(column, row);
            let (kx, ky) = (bucket(cx, min_m.0), bucket(cy, min_m.1));
            let (mut sum, mut weight, mut nearest) = (0.0, 0.0, f64::INFINITY);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for &i in buckets.get(&(kx + dx, ky + dy)).map_or(&[][..], Vec::as_slice) {
                        let (x, y, v) = points[i];
                        let d2 = (x - cx).powi(2) + (y - cy).powi(2);
                        if d2 <= radius_m * radius_m {
                            let w = 1.0 / (d2 + soft);
                            sum += w * v;
                            weight += w;
                            nearest = nearest.min(d2.sqrt());
                        }
                    }
                }
            }
            grid.strength_dbfs.push((weight > 0.0).then(|| sum / weight));
            grid.nearest_m.push(nearest);
        }
    }
    grid
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::Heard;

    fn at(x_m: f64, y_m: f64, dbfs: Option<f64>) -> Fingerprint {
        let heard = dbfs
            .map(|d| Heard { id: BeaconId::Manchester(1), mean_dbfs: d, std_db: 0.0, frames_ok: 1, frames_bad: 0 })
            .into_iter()
            .collect();
        Fingerprint::new((x_m, y_m, 0.0), "0", heard)
    }

    #[test]
    fn the_grid_interpolates_near_fingerprints_and_marks_the_far_cells_sparse() {
        // Strength falling 10 dB a metre along x, fingerprints on a 0.5 m grid over the left half of 4 x 2 m.
        let mut fps = Vec::new();
        for i in 0..=4 {
            for j in 0..=4 {
                let (x, y) = (f64::from(i) * 0.5, f64::from(j) * 0.5);
                fps.push(at(x, y, Some(-20.0 - 10.0 * x)));
            }
        }
        fps.push(at(1.0, 1.0, None)); // heard nothing there: counts as the floor, pulls the cell down
        let grid = strength_grid(&fps, BeaconId::Manchester(1), ((0.0, 0.0), (4.0, 2.0)), 0.25, 0.75, -100.0);
        assert_eq!((grid.columns, grid.rows), (16, 8));
        // A cell between fingerprints reads between them, within 2 dB of the line.
        let value = |c: usize, r: usize| grid.strength_dbfs[r * grid.columns + c];
        let (x, _) = grid.centre_m(1, 6);
        assert!((value(1, 6).unwrap() - (-20.0 - 10.0 * x)).abs() < 2.0, "{:?} at x {x}", value(1, 6));
        assert!(value(3, 3).unwrap() < value(3, 6).unwrap() - 5.0, "the silent point pulls its cell down");
        // The right edge is 2 m from any fingerprint: no strength, and sparse.
        assert_eq!(value(15, 4), None);
        assert!(grid.nearest_m[4 * grid.columns + 15].is_infinite());
        let sparse = grid.sparse_fraction(0.5);
        assert!((0.35..0.55).contains(&sparse), "sparse fraction {sparse}");
    }

    #[test]
    fn a_huge_request_gets_coarser_cells_not_a_huge_grid() {
        let grid = strength_grid(&[], BeaconId::Manchester(1), ((0.0, 0.0), (10_000.0, 10_000.0)), 0.01, 1.0, -100.0);
        assert!(grid.columns * grid.rows <= 1_000_000);
        assert!(grid.strength_dbfs.iter().all(Option::is_none));
    }
}
