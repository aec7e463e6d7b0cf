//! L-BFGS within bounds (Nocedal and Wright, Algorithm 7.4 and the two-loop recursion 7.5): the last
//! [`MEMORY`] steps and gradient changes stand in for the inverse Hessian; each step is projected onto the
//! bounds, and a backtracking line search takes the first step length with sufficient decrease (Armijo,
//! `c1 = 1e-4`), halving (or cut by the quadratic through `f(0)`, `f'(0)` and the failed point). A step
//! whose curvature `s'y` is not positive is not remembered. It stops when the projected gradient's largest
//! component is below [`GRADIENT_TOLERANCE`], when an iteration lowers `f` by less than a given tolerance
//! or the quasi-Newton model says the next one would, or after a given number of iterations.

/// Steps remembered.
const MEMORY: usize = 8;
/// Largest projected gradient component at a minimum.
const GRADIENT_TOLERANCE: f64 = 1e-6;
/// Step lengths tried a line search.
const LINE_SEARCH_TRIES: usize = 30;

/// Where a minimization ended.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Minimum {
    pub x: Vec<f64>,
    pub f: f64,
    pub evaluations: usize,
    pub iterations: usize,
    /// The steps remembered at the end, to start a related minimization with (see [`minimize`]).
    pub memory: Memory,
}

/// Remembered steps `s`, gradient changes `y` and `1 / s'y`, oldest first.
pub(crate) type Memory = Vec<(Vec<f64>, Vec<f64>, f64)>;

/// `f(x)` and its gradient, or `None` where it cannot be evaluated.
pub(crate) type Objective<'a> = dyn FnMut(&[f64]) -> Option<(f64, Vec<f64>)> + 'a;

/// `objective(x)` is `f(x)` and its gradient, or `None` where it cannot be evaluated (the line search then
/// steps back). `None` when it cannot be evaluated at `x0` either. `memory` is the curvature known at the
/// start: empty, or what a minimization of a similar function ended with (the same likelihood on fewer
/// points), so that the first steps are already quasi-Newton steps. It stops after `max_iterations`, or
/// once an iteration lowers `f` by less than `f_tolerance`.
pub(crate) fn minimize(
    objective: &mut Objective<'_>,
    x0: &[f64],
    (lo, hi): (&[f64], &[f64]),
    (max_iterations, f_tolerance): (usize, f64),
    memory: Memory,
) -> Option<Minimum> {
    let project = |x: &mut [f64]| {
        for ((v, l), h) in x.iter_mut().zip(lo).zip(hi) {
            *v = v.clamp(*l, *h);
        }
    };
    let mut x = x0.to_vec();
    project(&mut x);
    let (mut f, mut g) = objective(&x)?;
    let mut evaluations = 1;
    let mut memory = memory;
    let mut iterations = 0;
    while iterations < max_iterations {
        // Components held at a bound by the gradient are left alone.
        let free: Vec<bool> =
            (0..x.len()).map(|i| !((x[i] <= lo[i] && g[i] > 0.0) || (x[i] >= hi[i] && g[i] < 0.0))).collect();
        let projected = g.iter().zip(&free).map(|(g, &free)| if free { g.abs() } else { 0.0 }).fold(0.0, f64::max);
        if projected < GRADIENT_TOLERANCE {
            break;
        }
        iterations += 1;
        let mut d = direction(&g, &memory);
        for (d, &free) in d.iter_mut().zip(&free) {
            if !free {
                *d = 0.0;
            }
        }
        let mut slope = dot(&g, &d);
        if slope >= 0.0 {
            memory.clear();
            d = g.iter().zip(&free).map(|(g, &free)| if free { -g } else { 0.0 }).collect();
            slope = dot(&g, &d);
        } else if !memory.is_empty() && -0.5 * slope <= f_tolerance {
            // The quasi-Newton step would gain `-slope / 2` on its quadratic model: too little to take.
            break;
        }
        // Without memory the step is the bare gradient: keep the first one within a unit in log space.
        let largest = d.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let mut step = if memory.is_empty() && largest > 1.0 { 1.0 / largest } else { 1.0 };
        let mut accepted = None;
        for _ in 0..LINE_SEARCH_TRIES {
            let mut trial: Vec<f64> = x.iter().zip(&d).map(|(x, d)| x + step * d).collect();
            project(&mut trial);
            let moved: Vec<f64> = trial.iter().zip(&x).map(|(t, x)| t - x).collect();
            if moved.iter().all(|m| *m == 0.0) {
                break;
            }
            evaluations += 1;
            match objective(&trial) {
                Some((ft, gt)) if ft.is_finite() && ft <= f + 1e-4 * dot(&g, &moved) => {
                    accepted = Some((trial, moved, ft, gt));
                    break;
                }
                Some((ft, _)) if ft.is_finite() => {
                    // The minimum of the quadratic through f(0), f'(0) and f(step), kept within [0.1, 0.5].
                    let q = -slope * step * step / (2.0 * (ft - f - slope * step));
                    step = if q.is_finite() { q.clamp(0.1 * step, 0.5 * step) } else { 0.5 * step };
                }
                _ => step *= 0.5,
            }
        }
        let Some((trial, s, ft, gt)) = accepted else { break };
        let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if memory.len() == MEMORY {
                memory.remove(0);
            }
            memory.push((s, y, 1.0 / sy));
        }
        let decrease = f - ft;
        x = trial;
        f = ft;
        g = gt;
        if decrease <= f_tolerance {
            break;
        }
    }
    Some(Minimum { x, f, evaluations, iterations, memory })
}

/// `-H g` by the two-loop recursion, with `H0 = s'y / y'y` of the newest step.
fn direction(g: &[f64], memory: &[(Vec<f64>, Vec<f64>, f64)]) -> Vec<f64> {
    let mut q = g.to_vec();
    let mut alphas = Vec::with_capacity(memory.len());
    for (s, y, rho) in memory.iter().rev() {
        let a = rho * dot(s, &q);
        for (q, y) in q.iter_mut().zip(y) {
            *q -= a * y;
        }
        alphas.push(a);
    }
    if let Some((s, y, _)) = memory.last() {
        let gamma = dot(s, y) / dot(y, y);
        for q in &mut q {
            *q *= gamma;
        }
    }
    for ((s, y, rho), a) in memory.iter().zip(alphas.iter().rev()) {
        let b = rho * dot(y, &q);
        for (q, s) in q.iter_mut().zip(s) {
            *q += (a - b) * s;
        }
    }
    q.iter().map(|v| -v).collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_minimum_of_rosenbrock_within_bounds() {
        let mut rosenbrock = |x: &[f64]| {
            let (a, b) = (x[0], x[1]);
            let f = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
            Some((f, vec![-2.0 * (1.0 - a) - 400.0 * a * (b - a * a), 200.0 * (b - a * a)]))
        };
        let m =
            minimize(&mut rosenbrock, &[-1.2, 1.0], (&[-5.0, -5.0], &[5.0, 5.0]), (500, 1e-15), Vec::new()).unwrap();
        assert!((m.x[0] - 1.0).abs() < 1e-4 && (m.x[1] - 1.0).abs() < 1e-4, "{m:?}");
        // A bound that cuts the minimum off: the minimum on the bound.
        let m =
            minimize(&mut rosenbrock, &[-1.2, 1.0], (&[-5.0, -5.0], &[0.5, 5.0]), (500, 1e-15), Vec::new()).unwrap();
        assert!((m.x[0] - 0.5).abs() < 1e-9 && (m.x[1] - 0.25).abs() < 1e-4, "{m:?}");
    }

    #[test]
    fn steps_back_where_the_objective_cannot_be_evaluated() {
        // Undefined beyond x = 2; the minimum of (x - 3)^2 on what is defined is at the edge.
        let mut partial = |x: &[f64]| (x[0] < 2.0).then(|| ((x[0] - 3.0).powi(2), vec![2.0 * (x[0] - 3.0)]));
        let m = minimize(&mut partial, &[0.0], (&[-10.0], &[10.0]), (200, 1e-15), Vec::new()).unwrap();
        assert!(m.x[0] < 2.0 && m.x[0] > 1.99, "{m:?}");
        assert!(minimize(&mut partial, &[5.0], (&[-10.0], &[10.0]), (200, 1e-15), Vec::new()).is_none());
    }
}
