//! The squared-exponential kernel over the inputs' spread axes: inputs, the pairs' squared differences
//! (cached once a fit, as every evaluation of the likelihood needs them), and predictions.

use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Mat, Par};

use super::{Gp, GpError, Lengths};

/// Training or query inputs: `len()` points of `dims()` coordinates each, row after row.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    dims: usize,
    data: Vec<f64>,
}

impl Inputs {
    /// Points of `dims` coordinates, row after row in `data`; every coordinate finite.
    pub fn new(dims: usize, data: Vec<f64>) -> Result<Self, GpError> {
        if dims == 0 || data.len() % dims != 0 {
            return Err(GpError::Dimensions {
                index: data.len() / dims.max(1),
                found: data.len() % dims.max(1),
                expected: dims,
            });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(GpError::NotFinite { index: i / dims });
        }
        Ok(Self { dims, data })
    }

    /// Points of `D` coordinates.
    pub fn from_rows<const D: usize>(rows: &[[f64; D]]) -> Result<Self, GpError> {
        Self::new(D, rows.iter().flatten().copied().collect())
    }

    pub fn len(&self) -> usize {
        self.data.len() / self.dims
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    pub fn dims(&self) -> usize {
        self.dims
    }

    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.dims..(i + 1) * self.dims]
    }

    /// The points at `indices`, in that order.
    pub(crate) fn select(&self, indices: &[usize]) -> Self {
        Self { dims: self.dims, data: indices.iter().flat_map(|&i| self.row(i).iter().copied()).collect() }
    }

    /// Largest less smallest coordinate along `axis` (0 for no points).
    pub(crate) fn range(&self, axis: usize) -> f64 {
        let values = (0..self.len()).map(|i| self.row(i)[axis]);
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if hi >= lo { hi - lo } else { 0.0 }
    }

    /// The axes the points spread along: a range above a billionth of the coordinates' size.
    pub(crate) fn spread_axes(&self) -> Vec<usize> {
        (0..self.dims)
            .filter(|&a| {
                let size = (0..self.len()).map(|i| self.row(i)[a].abs()).fold(1.0, f64::max);
                self.range(a) > 1e-9 * size
            })
            .collect()
    }
}

/// A posterior at one point: the mean, and the variance of the latent function there (without the noise).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Prediction {
    pub mean: f64,
    pub variance: f64,
}

impl Prediction {
    pub fn std(&self) -> f64 {
        self.variance.max(0.0).sqrt()
    }
}

/// How the kernel reads the inputs: which axes, and how many length scales.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Layout {
    /// The input axes the kernel uses.
    pub axes: Vec<usize>,
    pub lengths: Lengths,
}

impl Layout {
    /// Length scales the kernel has: one per axis, or one.
    pub fn components(&self) -> usize {
        match self.lengths {
            Lengths::Isotropic => 1,
            Lengths::PerAxis => self.axes.len(),
        }
    }
}

/// The squared differences of every pair of points, by kernel component, packed column by column of the
/// lower triangle: for column `j`, rows `j + 1 .. n`.
#[derive(Debug, Clone)]
pub(crate) struct Pairs {
    pub n: usize,
    pub components: usize,
    data: Vec<f64>,
}

impl Pairs {
    pub fn new(inputs: &Inputs, layout: &Layout) -> Self {
        let n = inputs.len();
        let components = layout.components();
        let mut data = Vec::with_capacity(n * n.saturating_sub(1) / 2 * components);
        for j in 0..n {
            let xj = inputs.row(j);
            for i in j + 1..n {
                let xi = inputs.row(i);
                let squared = layout.axes.iter().map(|&a| (xi[a] - xj[a]).powi(2));
                match layout.lengths {
                    Lengths::Isotropic => data.push(squared.sum()),
                    Lengths::PerAxis => data.extend(squared),
                }
            }
        }
        Self { n, components, data }
    }

    /// The squared differences of column `j`'s pairs (rows `j + 1 .. n`), `components` each.
    pub fn column(&self, j: usize) -> &[f64] {
        let start = (j * self.n - j * (j + 1) / 2) * self.components;
        &self.data[start..start + (self.n - j - 1) * self.components]
    }
}

/// Predictions for points taken this many at a time: one kernel block and one triangular solve each.
const BLOCK: usize = 256;

pub(super) fn predict(gp: &Gp, points: &[f64], out: &mut [Prediction]) {
    let dims = gp.inputs.dims();
    let n = gp.inputs.len();
    let signal_variance = gp.hyper.signal_std.powi(2);
    let count = (points.len() / dims).min(out.len());
    let mut k_star = Mat::<f64>::zeros(n, BLOCK.min(count).max(1));
    for first in (0..count).step_by(BLOCK) {
        let width = BLOCK.min(count - first);
        let mut k = k_star.as_mut().subcols_mut(0, width);
        for c in 0..width {
            let x = &points[(first + c) * dims..(first + c + 1) * dims];
            let mut mean = gp.mean;
            for i in 0..n {
                let d: f64 = gp
                    .axes
                    .iter()
                    .zip(&gp.inverse_squared)
                    .map(|(&a, s)| (x[a] - gp.inputs.row(i)[a]).powi(2) * s)
                    .sum();
                let value = signal_variance * (-0.5 * d).exp();
                k[(i, c)] = value;
                mean += value * gp.alpha[i];
            }
            out[first + c].mean = mean;
        }
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(gp.chol.as_ref(), k.rb_mut(), Par::Seq);
        for c in 0..width {
            let v = k.rb().col(c);
            let explained: f64 = (0..n).map(|i| v[i] * v[i]).sum();
            out[first + c].variance = (signal_variance - explained).max(0.0);
        }
    }
}
