//! The simulated beacon a user plays with: lamps overhead at a distance, as a few sliders describe them.
//!
//! Beacon `k` (from 0) hangs at `d_k = d (1 + k / 2)` straight above the receiver, facing it, so its swing at
//! the ADC falls as the inverse square of distance (Lambertian lamp and photodiode on axis:
//! `a_k = a_1m / d_k^2`), with `a_1m` the swing of a lamp one metre away. The nearest lamp is heard best and
//! the others interfere, as in a real room.

use super::{Beacon, Capture, Envelope, Flicker, Source};
use crate::frame::BeaconId;

/// A lamp one metre away swings this much at the ADC, dBFS.
pub const SWING_AT_1M_DBFS: f64 = -14.0;
/// How much faster each lamp's clock runs than the nearer one's, parts per million.
const LAMP_CLOCK_STEP_PPM: f64 = 3_700.0;

/// The few numbers a "simulated beacon" source is made of.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveScene {
    pub sample_rate_hz: f64,
    pub ids: Vec<BeaconId>,
    /// Nominal chip rate of every beacon, chips a second.
    pub chip_rate_hz: f64,
    /// Distance to the nearest lamp, metres.
    pub distance_m: f64,
    /// White noise a sample, dBFS (RMS).
    pub noise_dbfs: f64,
    /// The nearest beacon's clock error, parts per million; each further one runs 0.37 % faster than the one
    /// before (every lamp on its own clock: two on one clock, a few dB apart, can read as a third).
    pub clock_ppm: f64,
    /// Other lamps' mains flicker, RMS of its varying part in dBFS; `None` for none.
    pub flicker_dbfs: Option<f64>,
    pub flicker_hz: f64,
    pub seed: u64,
}

impl LiveScene {
    pub fn new(ids: Vec<BeaconId>) -> Self {
        Self {
            sample_rate_hz: 48_000.0,
            ids,
            chip_rate_hz: crate::frame::DEFAULT_CHIP_RATE_HZ,
            distance_m: 2.0,
            noise_dbfs: -60.0,
            clock_ppm: 0.0,
            flicker_dbfs: None,
            flicker_hz: 100.0,
            seed: 1,
        }
    }

    /// Beacon `k`'s swing at the ADC, full-scale units.
    pub fn swing(&self, k: usize) -> f64 {
        let d = self.distance_m.max(0.05) * (1.0 + 0.5 * k as f64);
        10f64.powf(SWING_AT_1M_DBFS / 20.0) / (d * d)
    }

    /// The capture these settings describe (its duration is one second; a live source plays it endlessly).
    pub fn capture(&self) -> Capture {
        let mut capture = Capture::new(self.sample_rate_hz, 1.0, self.seed);
        for (k, &id) in self.ids.iter().enumerate() {
            let mut beacon = Beacon::new(id);
            beacon.chip_rate_hz = self.chip_rate_hz;
            beacon.clock_ppm = self.clock_ppm + LAMP_CLOCK_STEP_PPM * k as f64;
            // Lamps are not in step: each starts somewhere else in its frame.
            beacon.start_chip = 17.0 * k as f64;
            capture.sources.push(Source { beacon, amplitude: Envelope::constant(self.swing(k)) });
        }
        capture.noise_rms = 10f64.powf(self.noise_dbfs / 20.0);
        capture.flicker =
            self.flicker_dbfs.map(|db| Flicker { frequency_hz: self.flicker_hz, ac_rms: 10f64.powf(db / 20.0) });
        capture
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::audio::{DecoderConfig, RobustDecoder};

    #[test]
    fn the_nearest_lamp_is_heard_and_swing_falls_with_the_square_of_distance() {
        let ids: Vec<BeaconId> = ["0x1234", "0x0042"].iter().map(|s| s.parse().unwrap()).collect();
        let mut scene = LiveScene::new(ids.clone());
        let near = scene.swing(0);
        scene.distance_m = 4.0;
        assert!((near / scene.swing(0) - 4.0).abs() < 1e-12);
        scene.distance_m = 2.0;
        let capture = Capture { duration_s: 1.0, ..scene.capture() };
        let config = DecoderConfig::new(48_000.0).check().unwrap();
        let report = RobustDecoder::new(&config).decode(&capture.render());
        assert_eq!(report.beacons[0].id, ids[0], "{:?}", report.beacons);
        // -14 dBFS at 1 m, -26 dBFS at 2 m; the decoder's amplitude is the on-minus-off level.
        assert!((report.beacons[0].amplitude_dbfs + 26.0).abs() < 1.5, "{}", report.beacons[0].amplitude_dbfs);
    }
}
