//! Whether a beacon is heard at a position: a logistic model of the predicted levels of every lamp, fit to the
//! survey's own record of what was heard where (see the parent module's docs for the features).

/// The features of one beacon at one position: see [`features`].
pub const FEATURES: usize = 5;

/// A detection probability is kept within `[P_MIN, P_MAX]`: a map is never certain that a lamp is heard or
/// missed (a person stood in its light, a window of frames fell between two locks). The upper bound is
/// lower, as measured: where the model fit to the demo survey's grid says more than 0.8, dwells rendered at
/// random spots of that room heard the beacon 77 % of the time (the test
/// `the_detection_model_matches_captures_the_survey_did_not_see`); the features are read at the survey's
/// own points, where each model is surest.
pub const P_MIN: f64 = 0.03;
pub const P_MAX: f64 = 0.85;

/// What the model reads of one beacon at one position, from the Gaussian processes of all of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Levels {
    /// The beacon's predicted level, dBFS.
    pub mean_dbfs: f64,
    /// The latent standard deviation over the model's signal standard deviation: near 0 among its readings,
    /// 1 far from them (where the model knows nothing and predicts its mean).
    pub uncertainty: f64,
    /// The strongest other beacon predicted with some confidence there (uncertainty below 1/2): its level and
    /// its uncertainty; `None` where there is none.
    pub strongest_other: Option<(f64, f64)>,
}

/// `x` of the logistic model: `[1, level, uncertainty, collision, depth]` (see the parent module).
pub fn features(levels: &Levels) -> [f64; FEATURES] {
    let (collision, depth) = match levels.strongest_other {
        Some((other_dbfs, other_uncertainty)) => {
            let confidence = 1.0 - other_uncertainty;
            let delta = levels.mean_dbfs - other_dbfs;
            (confidence * (-(delta / COLLISION_DB).powi(2)).exp(), confidence * (-delta).max(0.0) / 10.0)
        }
        None => (0.0, 0.0),
    };
    [1.0, (levels.mean_dbfs + 60.0) / 10.0, levels.uncertainty, collision, depth]
}

/// Two beacons within about this many dB collide at the decoder.
const COLLISION_DB: f64 = 3.0;

/// The fitted model: `p = sigmoid(w . x)`, clamped to `[P_MIN, P_MAX]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionModel {
    pub weights: [f64; FEATURES],
}

impl DetectionModel {
    /// Heard at every position as likely as not: what a map with nothing to learn from uses.
    pub const UNINFORMED: Self = Self { weights: [0.0; FEATURES] };

    pub fn probability(&self, levels: &Levels) -> f64 {
        let x = features(levels);
        let z: f64 = self.weights.iter().zip(x).map(|(w, v)| w * v).sum();
        sigmoid(z).clamp(P_MIN, P_MAX)
    }

    /// Maximum likelihood, with a small ridge on all but the intercept, by Newton's method (iteratively
    /// reweighted least squares), from `(levels, heard)` examples. Fewer than 10 examples, or one class only,
    /// give [`Self::UNINFORMED`] shifted to the examples' share of heard.
    pub fn fit(examples: &[(Levels, bool)]) -> Self {
        let heard = examples.iter().filter(|e| e.1).count();
        if examples.len() < 10 || heard == 0 || heard == examples.len() {
            let share = ((heard as f64 + 0.5) / (examples.len() as f64 + 1.0)).clamp(P_MIN, P_MAX);
            let mut weights = [0.0; FEATURES];
            weights[0] = (share / (1.0 - share)).ln();
            return Self { weights };
        }
        let rows: Vec<([f64; FEATURES], f64)> =
            examples.iter().map(|(l, h)| (features(l), if *h { 1.0 } else { 0.0 })).collect();
        let mut w = [0.0; FEATURES];
        for _ in 0..50 {
            // Gradient g = X'(y - p) - lambda w, Hessian H = X' S X + lambda I.
            let mut g = [0.0; FEATURES];
            let mut h = [[0.0; FEATURES]; FEATURES];
            for (x, y) in &rows {
                let p = sigmoid(w.iter().zip(x).map(|(a, b)| a * b).sum());
                let s = (p * (1.0 - p)).max(1e-9);
                for i in 0..FEATURES {
                    g[i] += x[i] * (y - p);
                    for j in 0..FEATURES {
                        h[i][j] += s * x[i] * x[j];
                    }
                }
            }
            for i in 1..FEATURES {
                g[i] -= RIDGE * w[i];
                h[i][i] += RIDGE;
            }
            h[0][0] += 1e-9;
            let Some(step) = solve(h, g) else { break };
            for i in 0..FEATURES {
                w[i] += step[i];
            }
            if step.iter().map(|s| s.abs()).fold(0.0, f64::max) < 1e-8 {
                break;
            }
        }
        if w.iter().all(|v| v.is_finite()) { Self { weights: w } } else { Self::UNINFORMED }
    }
}

/// The ridge on the slopes: a feature that separates the examples perfectly (every beacon heard wherever its
/// model is confident) keeps a finite slope.
const RIDGE: f64 = 1e-2;

fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

/// `H^-1 g` by Gaussian elimination with partial pivoting; `None` if `H` is singular.
fn solve(mut h: [[f64; FEATURES]; FEATURES], mut g: [f64; FEATURES]) -> Option<[f64; FEATURES]> {
    for col in 0..FEATURES {
        let pivot = (col..FEATURES).max_by(|&a, &b| h[a][col].abs().total_cmp(&h[b][col].abs()))?;
        if h[pivot][col].abs() < 1e-12 {
            return None;
        }
        h.swap(col, pivot);
        g.swap(col, pivot);
        for row in col + 1..FEATURES {
            let f = h[row][col] / h[col][col];
            let pivot_row = h[col];
            for (a, b) in h[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *a -= f * b;
            }
            g[row] -= f * g[col];
        }
    }
    let mut x = [0.0; FEATURES];
    for row in (0..FEATURES).rev() {
        let rest: f64 = (row + 1..FEATURES).map(|k| h[row][k] * x[k]).sum();
        x[row] = (g[row] - rest) / h[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Rng;

    #[test]
    fn the_fit_recovers_a_known_logistic_model() {
        // Labels drawn from known weights; the fit finds them within the sampling error of 4000 examples.
        let truth = DetectionModel { weights: [-1.0, 1.5, -3.0, -2.0, -1.0] };
        let mut rng = Rng::new(3);
        let examples: Vec<(Levels, bool)> = (0..4000)
            .map(|_| {
                let levels = Levels {
                    mean_dbfs: rng.range(-80.0, -30.0),
                    uncertainty: rng.uniform(),
                    strongest_other: (rng.uniform() < 0.7).then(|| (rng.range(-70.0, -30.0), rng.range(0.0, 0.5))),
                };
                let x = features(&levels);
                let p = sigmoid(truth.weights.iter().zip(x).map(|(w, v)| w * v).sum());
                (levels, rng.uniform() < p)
            })
            .collect();
        let fitted = DetectionModel::fit(&examples);
        for (w, t) in fitted.weights.iter().zip(truth.weights) {
            assert!((w - t).abs() < 0.5, "fitted {:?}, truth {:?}", fitted.weights, truth.weights);
        }
    }

    #[test]
    fn one_class_or_too_few_examples_give_its_share() {
        let levels = Levels { mean_dbfs: -40.0, uncertainty: 0.1, strongest_other: None };
        let all_heard = DetectionModel::fit(&vec![(levels, true); 50]);
        assert!((all_heard.probability(&levels) - P_MAX).abs() < 1e-9);
        let none = DetectionModel::fit(&[]);
        assert!((none.probability(&levels) - 0.5).abs() < 1e-9);
    }
}
