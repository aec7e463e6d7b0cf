//! The chip rates of the Manchester beacons in a capture, found as the decoder hears them: strongest first,
//! each in what is left once the beacons at the rates before are cancelled.
//!
//! The edge energy's spectrum gives candidate rates ([`super::spectrum::chip_rate_lines`]), most prominent
//! first. A candidate is kept where the decoder at that rate confirms a beacon in the capture (two frames by
//! their CRC, as always), at the rate it measures; lines of mains flicker, or of two streams mixed by the
//! squaring, decode nothing. The capture is then taken less the beacons that decoder cancels, and searched
//! again: cancelling a stream takes the mixed lines out with it, so a weaker stream's own line is the
//! strongest left.

use super::manchester::ManchesterDecoder;
use super::spectrum::{ChipRateLine, chip_rate_lines, frame_comb_lines};
use crate::frame::MANCHESTER_FRAME_CHIPS;

/// Candidate lines tried a round.
const CANDIDATES: usize = 6;

/// The chip rates of up to `max` Manchester streams in `samples`, in the order a decoder should take them
/// (most prominent first), each found after cancelling up to `cancellations` beacons (at least one) at every
/// rate before it. A few seconds of the capture are enough: the lines sharpen with the length, up to the
/// 2^18 samples the spectrum takes.
pub fn find_chip_rates(samples: &[f32], sample_rate_hz: f64, cancellations: usize, max: usize) -> Vec<ChipRateLine> {
    let mut found: Vec<ChipRateLine> = Vec::new();
    let mut residual = samples.to_vec();
    'rounds: while found.len() < max {
        let rates: Vec<f64> = found.iter().map(|l| l.rate_hz).collect();
        let edges = chip_rate_lines(&residual, sample_rate_hz, MANCHESTER_FRAME_CHIPS, &rates, CANDIDATES);
        let combs = frame_comb_lines(&residual, sample_rate_hz, MANCHESTER_FRAME_CHIPS, &rates, CANDIDATES);
        for line in edges.into_iter().chain(combs) {
            let mut decoder = ManchesterDecoder::with_cancellations(sample_rate_hz, line.rate_hz, cancellations.max(1));
            let (mut detections, mut next) = (Vec::new(), Vec::with_capacity(residual.len()));
            decoder.push_residual(&residual, &mut detections, &mut next, usize::MAX);
            if let Some(rate_hz) = decoder.chip_rate_hz() {
                found.push(ChipRateLine { rate_hz, ..line });
                residual = next;
                continue 'rounds;
            }
        }
        break;
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::BeaconId;
    use crate::sim::{AudioScenario, Beacon};

    /// A capture of beacons `(id, nominal rate, clock ppm, level dBFS)`, the first's chip SNR 20 dB, mains
    /// flicker 10 dB above it, and the beacons' true rates.
    fn mix(beacons: &[(&str, f64, f64, f64)], fs: f64, seconds: f64) -> (Vec<f32>, Vec<f64>) {
        let lamp = |&(id, rate, ppm, _): &(&str, f64, f64, f64)| Beacon {
            chip_rate_hz: rate,
            clock_ppm: ppm,
            ..Beacon::new(id.parse::<BeaconId>().unwrap())
        };
        let truth = beacons.iter().map(|b| lamp(b).true_chip_rate_hz()).collect();
        let scenario = AudioScenario {
            seconds,
            sample_rate_hz: fs,
            level_dbfs: beacons[0].3,
            snr_db: Some(20.0),
            flicker_db: Some(10.0),
            others: beacons[1..].iter().map(|b| (lamp(b), b.3)).collect(),
            ..AudioScenario::new(lamp(&beacons[0]))
        };
        (scenario.render(), truth)
    }

    #[test]
    fn the_rates_of_a_mix_are_found_strongest_first_and_one_rate_once() {
        // Tolerance: 0.2 % of each rate, as for the guess (the decoder's clock pulls in from 3.5 %).
        let cases: [&[(&str, f64, f64, f64)]; 4] = [
            &[("0x1234", 4000.0, 8_000.0, -20.0)],
            &[("0x1234", 4000.0, 8_000.0, -20.0), ("0x0bee", 2000.0, -6_000.0, -30.0)],
            &[("0x0bee", 2000.0, 12_000.0, -20.0), ("0x1234", 4000.0, -3_000.0, -26.0), ("0x0777", 3000.0, 0.0, -32.0)],
            // Two lamps of one nominal rate, on clocks 0.5 % apart: one rate, whose decoder hears both.
            &[("0x1234", 4000.0, 2_000.0, -20.0), ("0x0bee", 4000.0, -3_000.0, -26.0)],
        ];
        for (n, beacons) in cases.iter().enumerate() {
            for fs in [44_100.0, 48_000.0] {
                let (x, truth) = mix(beacons, fs, 3.0);
                let found = find_chip_rates(&x, fs, 4, 4);
                let rates: Vec<f64> = found.iter().map(|l| l.rate_hz).collect();
                if n == 3 {
                    // The rate the decoder measured over both beacons' frames: between their two.
                    let (lo, hi) = (truth[1] * (1.0 - 2e-3), truth[0] * (1.0 + 2e-3));
                    assert!(rates.len() == 1 && (lo..=hi).contains(&rates[0]), "at {fs} Hz: {rates:?} for {truth:?}");
                    continue;
                }
                assert_eq!(rates.len(), truth.len(), "case {n} at {fs} Hz: {found:?} for {truth:?}");
                for (r, t) in rates.iter().zip(&truth) {
                    assert!((r - t).abs() < 2e-3 * t, "case {n} at {fs} Hz: {rates:?} for {truth:?}");
                }
            }
        }
    }

    #[test]
    fn noise_alone_has_no_rate() {
        let mut rng = crate::sim::Rng::new(3);
        let x: Vec<f32> = (0..48_000).map(|_| (0.1 * rng.gaussian()) as f32).collect();
        assert_eq!(find_chip_rates(&x, 48_000.0, 4, 4), []);
        assert_eq!(find_chip_rates(&x[..10], 48_000.0, 4, 4), []);
        // A short capture at a high rate: spectral bins wider than a frame rate's comb.
        assert_eq!(find_chip_rates(&x[..1100], 384_000.0, 4, 4), []);
        assert_eq!(find_chip_rates(&x[..1100], 768_000.0, 4, 4), []);
    }
}
