//! The log marginal likelihood with its gradient, and the fit that maximizes it (see the module's docs).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Mat, Par};

use super::kernel::{Inputs, Layout, Pairs};
use super::{FitOptions, Gp, GpError, Hyperparameters, Lengths, MAX_POINTS, MIN_POINTS, Mean, lbfgs};
use crate::sim::Rng;

/// How a fit went.
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// Of the fitted model on every point.
    pub log_marginal_likelihood: f64,
    /// Where each start ended, in order: its log marginal likelihood (on the subsample, when one was used).
    pub starts: Vec<f64>,
    /// The subsample's size, when the starts ran on one.
    pub subsample: Option<usize>,
    /// Likelihood evaluations in all, starts and polish (each with its gradient but perhaps the last).
    pub evaluations: usize,
    /// Of those, on every point: the polish (and the starts, when they ran on every point).
    pub full_evaluations: usize,
}

/// The kernel's parameters as the optimizer sees them: `[log l_c .., log s_f, log s_n]`.
type Theta = Vec<f64>;

/// The targets and the cached pairs of one set of points, and how the mean is set.
struct Problem {
    targets: Vec<f64>,
    pairs: Pairs,
    mean: Mean,
}

/// What one evaluation leaves: the factor, `alpha`, the mean, the jitter used.
struct Workspace {
    /// `k(x_i, x_j)` without noise, packed as [`Pairs`] is.
    kernel: Vec<f64>,
    factor: Mat<f64>,
    inverse: Mat<f64>,
    rhs: Mat<f64>,
    stack: MemBuffer,
    alpha: Vec<f64>,
    mean: f64,
    jitter: f64,
    /// Where the factor and `alpha` were last computed, and the likelihood there.
    theta: Vec<f64>,
    lml: f64,
}

impl Workspace {
    fn new(n: usize, par: Par) -> Self {
        let scratch = llt::factor::cholesky_in_place_scratch::<f64>(n, par, Default::default())
            .or(llt::inverse::inverse_scratch::<f64>(n, par));
        Self {
            kernel: Vec::new(),
            factor: Mat::zeros(n, n),
            inverse: Mat::zeros(0, 0),
            rhs: Mat::zeros(n, 2),
            stack: MemBuffer::new(scratch),
            alpha: vec![0.0; n],
            mean: 0.0,
            jitter: 0.0,
            theta: Vec::new(),
            lml: f64::NAN,
        }
    }
}

/// Jitters tried on the diagonal, as multiples of the signal variance, after none.
const JITTERS: [f64; 7] = [1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4];

impl Problem {
    fn n(&self) -> usize {
        self.targets.len()
    }

    /// The log marginal likelihood at `theta`, and its gradient in `theta` when `gradient`; the factor and
    /// `alpha` are left in `ws`.
    fn evaluate(&self, theta: &[f64], ws: &mut Workspace, par: Par, gradient: bool) -> Result<(f64, Theta), GpError> {
        // Only a whole evaluation says where the factor stands.
        ws.theta.clear();
        let n = self.n();
        let c = self.pairs.components;
        let inverse_squared: Vec<f64> = theta[..c].iter().map(|l| (-2.0 * l).exp()).collect();
        let signal_variance = (2.0 * theta[c]).exp();
        let noise_variance = (2.0 * theta[c + 1]).exp();
        let finite = inverse_squared.iter().all(|s| s.is_finite() && *s > 0.0);
        if !(finite && signal_variance.is_finite() && noise_variance.is_finite() && signal_variance > 0.0) {
            return Err(GpError::BadHyperparameters);
        }
        ws.kernel.clear();
        for j in 0..n {
            for d in self.pairs.column(j).chunks_exact(c) {
                let r: f64 = d.iter().zip(&inverse_squared).map(|(d, s)| d * s).sum();
                ws.kernel.push(signal_variance * (-0.5 * r).exp());
            }
        }
        self.factor(ws, signal_variance, noise_variance, par)?;
        self.solve_alpha(ws, par);
        let r: Vec<f64> = self.targets.iter().map(|y| y - ws.mean).collect();
        let fit: f64 = r.iter().zip(&ws.alpha).map(|(r, a)| r * a).sum();
        let log_det: f64 = (0..n).map(|i| ws.factor[(i, i)].ln()).sum();
        let lml = -0.5 * fit - log_det - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        ws.theta.clear();
        ws.theta.extend_from_slice(theta);
        ws.lml = lml;
        if !gradient {
            return Ok((lml, Vec::new()));
        }
        // K^-1 from the factor (lower triangle), then 1/2 tr((alpha alpha' - K^-1) dK/dt), each pair once.
        if ws.inverse.nrows() != n {
            ws.inverse = Mat::zeros(n, n);
        }
        let stack = MemStack::new(&mut ws.stack);
        llt::inverse::inverse(ws.inverse.as_mut(), ws.factor.as_ref(), par, stack);
        let mut grad = vec![0.0; c + 2];
        let (mut g_signal, mut g_noise) = (0.0, 0.0);
        let mut p = 0;
        for j in 0..n {
            let aj = ws.alpha[j];
            let w = aj * aj - ws.inverse[(j, j)];
            g_signal += 0.5 * w * 2.0 * signal_variance;
            g_noise += 0.5 * w * 2.0 * noise_variance;
            let column = ws.inverse.col(j);
            let pairs = self.pairs.column(j);
            for (k, i) in (j + 1..n).enumerate() {
                let w = ws.alpha[i] * aj - column[i];
                let kw = w * ws.kernel[p + k];
                g_signal += 2.0 * kw;
                for (g, (d, s)) in grad[..c].iter_mut().zip(pairs[k * c..(k + 1) * c].iter().zip(&inverse_squared)) {
                    *g += kw * d * s;
                }
            }
            p += n - j - 1;
        }
        grad[c] = g_signal;
        grad[c + 1] = g_noise;
        Ok((lml, grad))
    }

    /// Factors `K` into `ws.factor`, with the least jitter that works.
    fn factor(&self, ws: &mut Workspace, signal_variance: f64, noise_variance: f64, par: Par) -> Result<(), GpError> {
        let n = self.n();
        for jitter in std::iter::once(0.0).chain(JITTERS.iter().map(|j| j * signal_variance)) {
            let mut p = 0;
            for j in 0..n {
                ws.factor[(j, j)] = signal_variance + noise_variance + jitter;
                for i in j + 1..n {
                    ws.factor[(i, j)] = ws.kernel[p];
                    p += 1;
                }
            }
            let stack = MemStack::new(&mut ws.stack);
            let factored =
                llt::factor::cholesky_in_place(ws.factor.as_mut(), Default::default(), par, stack, Default::default());
            if factored.is_ok() && (0..n).all(|i| ws.factor[(i, i)] > 0.0 && ws.factor[(i, i)].is_finite()) {
                ws.jitter = jitter;
                return Ok(());
            }
        }
        Err(GpError::NotPositiveDefinite { jitter: JITTERS[JITTERS.len() - 1] * signal_variance })
    }

    /// `alpha = K^-1 (y - m)`, and the mean `m` itself where it is fitted.
    fn solve_alpha(&self, ws: &mut Workspace, par: Par) {
        let n = self.n();
        for (i, y) in self.targets.iter().enumerate() {
            ws.rhs[(i, 0)] = *y;
            ws.rhs[(i, 1)] = 1.0;
        }
        let stack = MemStack::new(&mut ws.stack);
        llt::solve::solve_in_place(ws.factor.as_ref(), ws.rhs.as_mut(), par, stack);
        // K^-1 y and K^-1 1: alpha = K^-1 y - m K^-1 1.
        ws.mean = match self.mean {
            Mean::Data => ws.mean,
            Mean::Fitted => {
                let (v, u): (f64, f64) =
                    (0..n).map(|i| (ws.rhs[(i, 0)], ws.rhs[(i, 1)])).fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
                v / u
            }
        };
        for i in 0..n {
            ws.alpha[i] = ws.rhs[(i, 0)] - ws.mean * ws.rhs[(i, 1)];
        }
    }
}

/// Fits a model to `targets` at `inputs` (see the module's docs).
pub fn fit(inputs: Inputs, targets: &[f64], options: &FitOptions) -> Result<(Gp, FitReport), GpError> {
    check(&inputs, targets)?;
    let axes = inputs.spread_axes();
    if axes.is_empty() {
        return Err(GpError::NoSpread);
    }
    let layout = Layout { axes, lengths: options.lengths };
    let scales = Scales::of(&inputs, targets, &layout);
    let (lo, hi) = scales.bounds();
    let mut rng = Rng::new(options.seed);
    let first = scales.start();
    let starts = starts(&first, options.restarts, (&lo, &hi), &mut rng);
    let data_mean = targets.iter().sum::<f64>() / targets.len() as f64;
    let n = inputs.len();
    let subsample = (n > options.subsample.max(MIN_POINTS)).then_some(options.subsample.max(MIN_POINTS));
    let problem_of = |indices: &[usize]| Problem {
        targets: indices.iter().map(|&i| targets[i]).collect(),
        pairs: Pairs::new(&inputs.select(indices), &layout),
        mean: options.mean,
    };
    // The starts run on a subsample; the best is polished on every point, its curvature carried along. (A
    // polish on a subsample twice as large first does not help: its maximum is no nearer the full one.)
    let order = shuffled(n, &mut rng);
    let full = problem_of(&(0..n).collect::<Vec<_>>());
    let search = subsample.map(|m| {
        let mut indices = order[..m].to_vec();
        indices.sort_unstable();
        problem_of(&indices)
    });
    let search_problem = search.as_ref().unwrap_or(&full);
    let ends = crate::parallel::map(&starts, |_, start| {
        let mut ws = Workspace::new(search_problem.n(), Par::Seq);
        ws.mean = data_mean;
        minimize(search_problem, start, (&lo, &hi), options.max_iterations, &mut ws, Par::Seq, Vec::new())
    });
    let start_evaluations: usize = ends.iter().flatten().map(|m| m.evaluations).sum();
    let mut evaluations = start_evaluations;
    let starts_lml: Vec<f64> =
        ends.iter().map(|m| m.as_ref().map_or(f64::NEG_INFINITY, |m| -m.f * search_problem.n() as f64)).collect();
    let best = ends.into_iter().flatten().min_by(|a, b| a.f.total_cmp(&b.f));
    let (theta, memory) = match best {
        Some(m) => (m.x, m.memory),
        None => (first, Vec::new()),
    };
    let par = Par::rayon(0);
    let mut ws = Workspace::new(n, par);
    ws.mean = data_mean;
    let mut theta = theta;
    let mut full_evaluations = 0;
    if search.is_some()
        && let Some(polished) = minimize(&full, &theta, (&lo, &hi), options.max_iterations, &mut ws, par, memory)
    {
        full_evaluations += polished.evaluations;
        theta = polished.x;
    }
    // The workspace holds the last point evaluated, nearly always the polished one.
    let lml = if ws.theta == theta {
        ws.lml
    } else {
        full_evaluations += 1;
        full.evaluate(&theta, &mut ws, par, false)?.0
    };
    evaluations += full_evaluations;
    if subsample.is_none() {
        // The starts ran on every point.
        full_evaluations += start_evaluations;
    }
    let hyper = scales.hyperparameters(&theta);
    let report =
        FitReport { log_marginal_likelihood: lml, starts: starts_lml, subsample, evaluations, full_evaluations };
    Ok((gp_of(inputs, &layout, hyper, &theta, ws, lml), report))
}

/// The first start, and `restarts` more drawn log-uniformly within a decade of it, within the bounds.
fn starts(first: &[f64], restarts: usize, (lo, hi): (&[f64], &[f64]), rng: &mut Rng) -> Vec<Theta> {
    let mut starts = vec![first.to_vec()];
    for _ in 0..restarts {
        let start = first
            .iter()
            .zip(lo.iter().zip(hi))
            .map(|(t, (l, h))| (t + rng.range(-std::f64::consts::LN_10, std::f64::consts::LN_10)).clamp(*l, *h));
        starts.push(start.collect());
    }
    starts
}

/// Exact inference at given hyperparameters and mean.
pub(super) fn condition(inputs: Inputs, targets: &[f64], hyper: Hyperparameters, mean: f64) -> Result<Gp, GpError> {
    check(&inputs, targets)?;
    if hyper.length_scales.len() != inputs.dims() {
        return Err(GpError::LengthScales { found: hyper.length_scales.len(), axes: inputs.dims() });
    }
    let positive = |v: f64| v.is_finite() && v > 0.0;
    let noise_ok = hyper.noise_std.is_finite() && hyper.noise_std >= 0.0;
    if !(positive(hyper.signal_std) && noise_ok && mean.is_finite()) {
        return Err(GpError::BadHyperparameters);
    }
    let axes: Vec<usize> = (0..inputs.dims()).filter(|&a| hyper.length_scales[a].is_some()).collect();
    if axes.is_empty() {
        return Err(GpError::NoSpread);
    }
    if axes.iter().any(|&a| !hyper.length_scales[a].is_some_and(positive)) {
        return Err(GpError::BadHyperparameters);
    }
    let layout = Layout { axes, lengths: Lengths::PerAxis };
    let mut theta: Theta = layout.axes.iter().filter_map(|&a| hyper.length_scales[a]).map(f64::ln).collect();
    theta.push(hyper.signal_std.ln());
    theta.push(hyper.noise_std.max(f64::MIN_POSITIVE).ln());
    let problem = Problem { targets: targets.to_vec(), pairs: Pairs::new(&inputs, &layout), mean: Mean::Data };
    let par = Par::rayon(0);
    let mut ws = Workspace::new(inputs.len(), par);
    ws.mean = mean;
    let (lml, _) = problem.evaluate(&theta, &mut ws, par, false)?;
    Ok(gp_of(inputs, &layout, hyper, &theta, ws, lml))
}

fn gp_of(inputs: Inputs, layout: &Layout, hyper: Hyperparameters, theta: &[f64], ws: Workspace, lml: f64) -> Gp {
    let c = layout.components();
    let inverse_squared: Vec<f64> =
        layout.axes.iter().enumerate().map(|(k, _)| (-2.0 * theta[if c == 1 { 0 } else { k }]).exp()).collect();
    Gp {
        inputs,
        hyper,
        mean: ws.mean,
        alpha: ws.alpha,
        chol: ws.factor,
        jitter: ws.jitter,
        log_marginal_likelihood: lml,
        axes: layout.axes.clone(),
        inverse_squared,
    }
}

fn check(inputs: &Inputs, targets: &[f64]) -> Result<(), GpError> {
    if inputs.len() != targets.len() {
        return Err(GpError::Mismatch { inputs: inputs.len(), targets: targets.len() });
    }
    if inputs.len() < MIN_POINTS {
        return Err(GpError::TooFewPoints { found: inputs.len() });
    }
    if inputs.len() > MAX_POINTS {
        return Err(GpError::TooManyPoints { found: inputs.len() });
    }
    if let Some(index) = targets.iter().position(|y| !y.is_finite()) {
        return Err(GpError::NotFinite { index });
    }
    Ok(())
}

/// A fit stops when an iteration gains less than this in log marginal likelihood (nats): the parameters are
/// then within about a percent of the maximum, and the predictions within a hundredth of their spread.
const LIKELIHOOD_TOLERANCE: f64 = 1e-3;

/// Minimizes `-log p / n` from `start`.
fn minimize(
    problem: &Problem,
    start: &[f64],
    bounds: (&[f64], &[f64]),
    max_iterations: usize,
    ws: &mut Workspace,
    par: Par,
    memory: lbfgs::Memory,
) -> Option<lbfgs::Minimum> {
    let n = problem.n() as f64;
    let mut objective = |theta: &[f64]| {
        let (lml, grad) = problem.evaluate(theta, ws, par, true).ok()?;
        Some((-lml / n, grad.iter().map(|g| -g / n).collect()))
    };
    lbfgs::minimize(&mut objective, start, bounds, (max_iterations, LIKELIHOOD_TOLERANCE / n), memory)
}

/// `0 .. n` in a random order (Fisher-Yates), so that any first `m` are a draw without replacement.
fn shuffled(n: usize, rng: &mut Rng) -> Vec<usize> {
    let mut all: Vec<usize> = (0..n).collect();
    for i in 0..n {
        let j = i + (rng.next_u64() % (n - i) as u64) as usize;
        all.swap(i, j);
    }
    all
}

/// The data's scales: where the fit starts and the bounds it stays in.
struct Scales {
    dims: usize,
    layout: Layout,
    /// Each kernel component's input range.
    ranges: Vec<f64>,
    targets_std: f64,
}

impl Scales {
    fn of(inputs: &Inputs, targets: &[f64], layout: &Layout) -> Self {
        let per_axis: Vec<f64> = layout.axes.iter().map(|&a| inputs.range(a)).collect();
        let ranges = match layout.lengths {
            Lengths::Isotropic => vec![per_axis.iter().copied().fold(0.0, f64::max)],
            Lengths::PerAxis => per_axis,
        };
        let n = targets.len() as f64;
        let mean = targets.iter().sum::<f64>() / n;
        let var = targets.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / n;
        let size = targets.iter().fold(1.0, |m: f64, y| m.max(y.abs()));
        Self { dims: inputs.dims(), layout: layout.clone(), ranges, targets_std: var.sqrt().max(1e-9 * size) }
    }

    fn start(&self) -> Theta {
        let mut theta: Theta = self.ranges.iter().map(|r| (r / 3.0).max(f64::MIN_POSITIVE).ln()).collect();
        theta.push(self.targets_std.ln());
        theta.push((0.1 * self.targets_std).ln());
        theta
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let s = self.targets_std;
        let mut lo: Theta = self.ranges.iter().map(|r| (1e-3 * r).max(f64::MIN_POSITIVE).ln()).collect();
        let mut hi: Theta = self.ranges.iter().map(|r| (1e2 * r).max(f64::MIN_POSITIVE).ln()).collect();
        lo.extend([(1e-3 * s).ln(), (1e-6 * s).ln()]);
        hi.extend([(1e2 * s).ln(), (1e1 * s).ln()]);
        (lo, hi)
    }

    fn hyperparameters(&self, theta: &[f64]) -> Hyperparameters {
        let c = self.layout.components();
        let mut length_scales = vec![None; self.dims];
        for (k, &a) in self.layout.axes.iter().enumerate() {
            length_scales[a] = Some(theta[if c == 1 { 0 } else { k }].exp());
        }
        Hyperparameters { length_scales, signal_std: theta[c].exp(), noise_std: theta[c + 1].exp() }
    }
}

#[cfg(test)]
pub(super) fn log_marginal_likelihood_and_gradient(
    inputs: &Inputs,
    targets: &[f64],
    lengths: Lengths,
    mean: Mean,
    theta: &[f64],
) -> (f64, Vec<f64>, f64) {
    let layout = Layout { axes: inputs.spread_axes(), lengths };
    let problem = Problem { targets: targets.to_vec(), pairs: Pairs::new(inputs, &layout), mean };
    let mut ws = Workspace::new(inputs.len(), Par::Seq);
    ws.mean = targets.iter().sum::<f64>() / targets.len() as f64;
    let (lml, grad) = problem.evaluate(theta, &mut ws, Par::Seq, true).expect("evaluates");
    (lml, grad, ws.mean)
}
