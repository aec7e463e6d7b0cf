//! A model's predictions cached on a regular grid, for what asks for them over and over (a posterior over a
//! floor, a filter's particles): exact at the grid's nodes, multilinear between them, exact again outside
//! the grid (which reaches a little beyond the readings). Between nodes `h` apart the error of linear
//! interpolation is at most `h^2/8` times the field's
//! second derivative; for a squared-exponential field of standard deviation `s_f` and length scale `l` that
//! of the size of `s_f h^2 / (8 l^2)`: 0.02 dB for the paper's lamp (7.6 dB, 0.6 m) on a 0.1 m grid (measured
//! RMS 0.026 dB), and ten times it where the field is steepest, in front of the lamp (0.16 dB at worst). The
//! variance dips at every reading and rises between them, so it is interpolated less closely: within 10 %
//! on that grid.

use super::{Gp, Prediction};

/// Predictions on a grid over the box of a model's inputs (along the axes the kernel reads; the others do
/// not change a prediction).
#[derive(Debug, Clone)]
pub struct PredictionGrid {
    /// The input axes the grid spans, with each one's first node, spacing and node count.
    axes: Vec<(usize, f64, f64, usize)>,
    dims: usize,
    /// Node values, the first axis fastest.
    nodes: Vec<Prediction>,
    gp: Gp,
}

/// The most nodes a grid holds (about 32 MB of predictions).
pub const MAX_GRID_NODES: usize = 2_000_000;

impl PredictionGrid {
    /// The grid of `gp` with nodes at most `spacing_m` apart over its inputs' box and two spacings beyond it
    /// on every side (fewer nodes where they would pass [`MAX_GRID_NODES`]).
    pub fn new(gp: &Gp, spacing_m: f64) -> Self {
        let inputs = gp.inputs();
        let spacing_m = if spacing_m.is_finite() && spacing_m > 0.0 { spacing_m } else { 0.1 };
        let ranges: Vec<(usize, f64, f64)> = gp
            .axes
            .iter()
            .map(|&a| {
                let (lo, hi) = (0..inputs.len())
                    .map(|i| inputs.row(i)[a])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
                (a, lo - 2.0 * spacing_m, hi + 2.0 * spacing_m)
            })
            .collect();
        let mut h = spacing_m;
        let counts =
            |h: f64| -> Vec<usize> { ranges.iter().map(|(_, lo, hi)| ((hi - lo) / h).ceil() as usize + 1).collect() };
        while counts(h).iter().product::<usize>() > MAX_GRID_NODES {
            h *= 1.25;
        }
        let axes: Vec<(usize, f64, f64, usize)> = ranges
            .iter()
            .zip(counts(h))
            .map(|(&(a, lo, hi), n)| (a, lo, if n > 1 { (hi - lo) / (n - 1) as f64 } else { 1.0 }, n))
            .collect();
        let total: usize = axes.iter().map(|a| a.3).product();
        let dims = inputs.dims();
        let mut points = vec![0.0; total * dims];
        for (k, point) in points.chunks_exact_mut(dims).enumerate() {
            let mut rest = k;
            for &(a, lo, step, n) in &axes {
                point[a] = lo + step * (rest % n) as f64;
                rest /= n;
            }
        }
        let mut nodes = vec![Prediction::default(); total];
        gp.predict_into(&points, &mut nodes);
        Self { axes, dims, nodes, gp: gp.clone() }
    }

    /// The spacing of the grid's nodes along each axis it spans.
    pub fn spacing_m(&self) -> Vec<f64> {
        self.axes.iter().map(|a| a.2).collect()
    }

    /// The prediction at `x` (one coordinate per input axis).
    pub fn predict(&self, x: &[f64]) -> Prediction {
        debug_assert_eq!(x.len(), self.dims);
        // The cell and the place within it along each axis; outside the grid, the model itself.
        let mut base = 0;
        let mut stride = 1;
        let mut cell = [(0usize, 0.0f64); 8];
        for (k, &(a, lo, step, n)) in self.axes.iter().enumerate() {
            let u = (x[a] - lo) / step;
            if !(u >= 0.0 && u <= (n - 1) as f64) || k >= cell.len() {
                return self.gp.predict(x);
            }
            let i = (u as usize).min(n.saturating_sub(2));
            base += i * stride;
            cell[k] = (stride, u - i as f64);
            stride *= n;
        }
        let spanned = self.axes.len();
        let mut out = Prediction::default();
        for corner in 0..1usize << spanned {
            let mut index = base;
            let mut weight = 1.0;
            for (k, &(stride, t)) in cell[..spanned].iter().enumerate() {
                if corner >> k & 1 == 1 {
                    index += stride;
                    weight *= t;
                } else {
                    weight *= 1.0 - t;
                }
            }
            if weight != 0.0 {
                let node = self.nodes[index];
                out.mean += weight * node.mean;
                out.variance += weight * node.variance;
            }
        }
        out
    }
}
