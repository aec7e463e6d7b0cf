//! Exact Gaussian-process regression (the paper's Section VI, after GPML): a squared-exponential kernel, a
//! Gaussian likelihood, a constant mean, and hyperparameters that maximize the log marginal likelihood.
//!
//! **Model.** Targets `y_i = m + f(x_i) + e_i` at inputs `x_i` (metres), with `f ~ GP(0, k)`,
//! `e_i ~ N(0, s_n^2)` and the squared-exponential kernel
//!
//! `k(x, x') = s_f^2 exp(-1/2 sum_d (x_d - x'_d)^2 / l_d^2)`,
//!
//! one length scale `l_d` per axis ([`Lengths::PerAxis`], "ARD") or one for all ([`Lengths::Isotropic`]).
//! `s_f^2` is the signal variance, `s_n^2` the noise variance. The mean `m` is the data's mean
//! ([`Mean::Data`], as the paper sets it) or fitted ([`Mean::Fitted`]: the generalized-least-squares
//! `m = 1'K^-1 y / 1'K^-1 1`, which maximizes the likelihood for given kernel parameters).
//!
//! **Inference.** With `K = k(X, X) + s_n^2 I = L L'` (Cholesky), `r = y - m` and `alpha = K^-1 r`:
//!
//! - log marginal likelihood `log p(y | X) = -1/2 r' alpha - sum_i log L_ii - n/2 log(2 pi)`;
//! - its gradient, for each parameter `t`, `d log p / d t = 1/2 tr((alpha alpha' - K^-1) dK/dt)`, with, in
//!   log parameters, `dK/d log l_d = k(x, x') (x_d - x'_d)^2 / l_d^2`, `dK/d log s_f = 2 k(x, x')` and
//!   `dK/d log s_n = 2 s_n^2 I` (for a fitted mean the same: the mean is at its optimum, so its own change
//!   adds nothing);
//! - at a new input `x*`, with `k* = k(X, x*)`: mean `m + k*' alpha`, and variance of `f(x*)`
//!   `s_f^2 - v'v` with `v = L^-1 k*` (add `s_n^2` for a new reading's variance).
//!
//! Where `K` is not numerically positive definite, a jitter is added to its diagonal, from `1e-10 s_f^2` up
//! by tens, and the fit says how much ([`Gp::jitter`]).
//!
//! **Fitting.** L-BFGS on the log parameters ([`lbfgs`]), within bounds around the data's scales, from a
//! first start set by the data (length scales a third of each axis's range, `s_f` the targets' standard
//! deviation, `s_n` a tenth of it) and `restarts` more drawn log-uniformly within a decade of it, from a
//! seed. Above [`FitOptions::subsample`] points, every start runs on a seeded subsample and the best is
//! then polished on all of them: a likelihood with its gradient costs `n^3` (a Cholesky and an inverse),
//! so the starts cost little and the polish a few full evaluations.
//!
//! Axes along which the inputs do not spread (every survey point at one height) carry no information:
//! they are left out of the kernel, and their length scale reads as `None`.

mod fit;
mod grid;
mod kernel;
mod lbfgs;
pub mod models;
#[cfg(test)]
mod tests;

pub use fit::{FitReport, fit};
pub use grid::{MAX_GRID_NODES, PredictionGrid};
pub use kernel::{Inputs, Prediction};
pub use models::{BeaconModel, ModelsFile, models_path};

use faer::Mat;

/// Length scales: one for every axis, or one each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lengths {
    Isotropic,
    /// Automatic relevance determination: one length scale per axis.
    #[default]
    PerAxis,
}

/// The constant mean function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mean {
    /// The targets' mean, as the paper (GPML's `meanConst` at the data's mean).
    #[default]
    Data,
    /// The generalized-least-squares mean, which maximizes the likelihood.
    Fitted,
}

/// The kernel's parameters, in the inputs' and targets' units.
#[derive(Debug, Clone, PartialEq)]
pub struct Hyperparameters {
    /// One per input axis; `None` for an axis the inputs do not spread along (left out of the kernel).
    /// Isotropic kernels repeat one value.
    pub length_scales: Vec<Option<f64>>,
    pub signal_std: f64,
    pub noise_std: f64,
}

/// How to fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    pub lengths: Lengths,
    pub mean: Mean,
    /// Starts beyond the first (scikit-learn's `n_restarts_optimizer`).
    pub restarts: usize,
    pub seed: u64,
    /// Above this many points the starts run on a subsample of this size, and the best is polished on all.
    pub subsample: usize,
    /// L-BFGS iterations at most, per start and for the polish.
    pub max_iterations: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self { lengths: Lengths::PerAxis, mean: Mean::Data, restarts: 3, seed: 1, subsample: 400, max_iterations: 200 }
    }
}

/// The fewest points a model is fit to.
pub const MIN_POINTS: usize = 3;

/// The most points exact inference takes: its memory grows as `n^2` (a fit with one length scale per axis
/// in 3-D holds about four `n x n` matrices' worth: 512 MB here) and a likelihood evaluation as `n^3`
/// (about 2 s here).
pub const MAX_POINTS: usize = 4000;

/// Errors of Gaussian-process regression.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpError {
    #[error("{found} points are too few for a model: at least {MIN_POINTS} are needed")]
    TooFewPoints { found: usize },
    #[error("{found} points are more than exact inference takes ({MAX_POINTS}): thin them first")]
    TooManyPoints { found: usize },
    #[error("{inputs} inputs but {targets} targets")]
    Mismatch { inputs: usize, targets: usize },
    #[error("input {index} has {found} coordinates; the others have {expected}")]
    Dimensions { index: usize, found: usize, expected: usize },
    #[error("{found} length scales for points of {axes} coordinates")]
    LengthScales { found: usize, axes: usize },
    #[error("point {index} is not a finite number")]
    NotFinite { index: usize },
    #[error("the kernel matrix is not positive definite, even with a jitter of {jitter:.1e} on its diagonal")]
    NotPositiveDefinite { jitter: f64 },
    #[error("the points do not spread along any axis: they are all at one position")]
    NoSpread,
    #[error("a hyperparameter is not a positive finite number")]
    BadHyperparameters,
    #[error("cannot read ({cause}): {path}")]
    Read { path: String, cause: String },
    #[error("cannot save, the previous file is untouched ({cause}): {path}")]
    Save { path: String, cause: String },
    #[error("malformed models file at line {line}, column {column}: {message}: {path}")]
    Parse { path: String, line: usize, column: usize, message: String },
    #[error(
        "these models are version {found}, newer than this lumisurvey reads ({}): update lumisurvey to open them: {path}",
        models::MODELS_VERSION
    )]
    NewerVersion { path: String, found: u32 },
    #[error("the model of {beacon} does not match its own readings (edited by hand?): {path}")]
    Corrupt { path: String, beacon: String },
    #[error("cannot encode the models: {0}")]
    Encode(String),
}

/// A fitted model: the training inputs, the kernel, and what exact inference keeps for predictions.
#[derive(Debug, Clone)]
pub struct Gp {
    inputs: Inputs,
    hyper: Hyperparameters,
    mean: f64,
    /// `K^-1 (y - m)`.
    alpha: Vec<f64>,
    /// The Cholesky factor of `K` (lower triangle).
    chol: Mat<f64>,
    jitter: f64,
    log_marginal_likelihood: f64,
    /// The input axes the kernel reads, and `1 / l^2` along each.
    axes: Vec<usize>,
    inverse_squared: Vec<f64>,
}

impl Gp {
    /// Exact inference at given hyperparameters (no fitting): how a saved model is brought back.
    /// `mean` is the constant mean to use.
    pub fn with_hyperparameters(
        inputs: Inputs,
        targets: &[f64],
        hyper: Hyperparameters,
        mean: f64,
    ) -> Result<Self, GpError> {
        fit::condition(inputs, targets, hyper, mean)
    }

    pub fn hyperparameters(&self) -> &Hyperparameters {
        &self.hyper
    }

    /// The constant mean.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// What was added to the kernel matrix's diagonal to factor it (0 when nothing was).
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    pub fn log_marginal_likelihood(&self) -> f64 {
        self.log_marginal_likelihood
    }

    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    /// The posterior at `x` (one coordinate per input axis).
    pub fn predict(&self, x: &[f64]) -> Prediction {
        let mut out = [Prediction::default()];
        self.predict_into(x, &mut out);
        out[0]
    }

    /// The posterior at every point of `points` (row after row of the inputs' dimensions) into `out`, one
    /// each. Points are taken in blocks, so the variances are one triangular solve per block.
    pub fn predict_into(&self, points: &[f64], out: &mut [Prediction]) {
        kernel::predict(self, points, out);
    }
}
