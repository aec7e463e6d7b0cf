//! The sound card's analogue front end as digital filters: the AC-coupling capacitor (first-order high-pass)
//! and the anti-alias low-pass (second-order Butterworth), both by the bilinear transform with pre-warping.

/// First-order high-pass, `H(s) = s / (s + 2 pi fc)`.
#[derive(Debug, Clone)]
pub struct HighPass {
    b0: f64,
    a1: f64,
    x1: Option<f64>,
    y1: f64,
}

impl HighPass {
    pub fn new(cutoff_hz: f64, sample_rate_hz: f64) -> Self {
        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        Self { b0: 1.0 / (1.0 + k), a1: (k - 1.0) / (k + 1.0), x1: None, y1: 0.0 }
    }

    /// The next output. The first input is taken as the level the capacitor had settled on, so a capture
    /// does not open with a step.
    pub fn process(&mut self, x: f64) -> f64 {
        let x1 = *self.x1.get_or_insert(x);
        let y = self.b0 * (x - x1) - self.a1 * self.y1;
        self.x1 = Some(x);
        self.y1 = y;
        y
    }
}

/// Second-order Butterworth low-pass.
#[derive(Debug, Clone)]
pub struct LowPass {
    b0: f64,
    a1: f64,
    a2: f64,
    x: [f64; 2],
    y: [f64; 2],
    primed: bool,
}

impl LowPass {
    pub fn new(cutoff_hz: f64, sample_rate_hz: f64) -> Self {
        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
        Self {
            b0: k * k * norm,
            a1: 2.0 * (k * k - 1.0) * norm,
            a2: (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm,
            x: [0.0; 2],
            y: [0.0; 2],
            primed: false,
        }
    }

    pub fn process(&mut self, x: f64) -> f64 {
        if !self.primed {
            self.x = [x; 2];
            self.y = [x; 2];
            self.primed = true;
        }
        let y = self.b0 * (x + 2.0 * self.x[0] + self.x[1]) - self.a1 * self.y[0] - self.a2 * self.y[1];
        self.x = [x, self.x[0]];
        self.y = [y, self.y[0]];
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gain_at(mut f: impl FnMut(f64) -> f64, freq_hz: f64, fs: f64) -> f64 {
        let n = (fs * 2.0) as usize;
        let mut peak: f64 = 0.0;
        for i in 0..n {
            let y = f((2.0 * std::f64::consts::PI * freq_hz * i as f64 / fs).sin());
            if i > n / 2 {
                peak = peak.max(y.abs());
            }
        }
        peak
    }

    #[test]
    fn high_pass_is_3_db_down_at_cutoff_and_blocks_dc() {
        let fs = 48_000.0;
        let mut hp = HighPass::new(30.0, fs);
        let g = gain_at(|x| hp.process(x), 30.0, fs);
        assert!((g - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.01, "{g}");
        let mut hp = HighPass::new(30.0, fs);
        let mut y = 0.0;
        for _ in 0..48_000 {
            y = hp.process(1.0);
        }
        assert!(y.abs() < 1e-12);
    }

    #[test]
    fn low_pass_passes_the_band_and_is_3_db_down_at_cutoff() {
        let fs = 48_000.0;
        let mut lp = LowPass::new(0.45 * fs, fs);
        assert!((gain_at(|x| lp.process(x), 1000.0, fs) - 1.0).abs() < 0.01);
        let mut lp = LowPass::new(0.45 * fs, fs);
        let g = gain_at(|x| lp.process(x), 0.45 * fs, fs);
        assert!((g - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.03, "{g}");
    }
}
