//! A lamp's light field as the paper measured it (Section VI): a photodiode carried through a box in front
//! of one LED, its pose tracked, each reading the amplifier's swing for that pose.
//!
//! The LED sits at the origin and points along `+x`; readings are taken at points drawn uniformly in the box
//! `[near, near + depth] x [-width/2, width/2] x [-height/2, height/2]` (metres), the photodiode's normal
//! aimed at the LED and then tilted by a random angle (the hand that holds it: up to `tilt_deg`, uniform over
//! the cone), so that readings near the lamp vary more, as the paper's Fig. 8 shows. Each reading is the
//! swing ([`super::received_swing_v`]) times `1 + noise * g` with `g` standard normal.

use super::optics::{Led, Photodiode, Pose, Vec3, received_swing_v};
use super::rng::Rng;
use crate::frame::BeaconId;
use crate::survey::{Fingerprint, Floor, Heard, PlanTransform, Survey, SurveyBeacon};

/// The scanned lamp's ID in [`light_field_survey`].
pub const SCANNED_BEACON: BeaconId = BeaconId::Manchester(0x0101);

/// Where and how the readings are taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightFieldScan {
    pub near_m: f64,
    /// The box's size along x, y and z.
    pub size_m: Vec3,
    pub tilt_deg: f64,
    /// Relative noise of a reading.
    pub noise: f64,
}

impl Default for LightFieldScan {
    /// The paper's box, 2.5 x 2.7 x 1.6 m, from 0.3 m in front of the lamp; a hand's 20 degrees; 3 % noise.
    fn default() -> Self {
        Self { near_m: 0.3, size_m: [2.5, 2.7, 1.6], tilt_deg: 20.0, noise: 0.03 }
    }
}

/// `count` readings: each a position (metres) and the swing there (volts), from `seed`.
pub fn light_field_readings(scan: &LightFieldScan, count: usize, seed: u64) -> Vec<(Vec3, f64)> {
    let led = Led { position_m: [0.0; 3], axis: [1.0, 0.0, 0.0], half_power_angle_deg: 60.0, optical_power_w: 1.0 };
    let pd = Photodiode::default();
    let mut rng = Rng::new(seed);
    let [dx, dy, dz] = scan.size_m;
    (0..count)
        .map(|_| {
            let p = [scan.near_m + rng.range(0.0, dx), rng.range(-0.5, 0.5) * dy, rng.range(-0.5, 0.5) * dz];
            let d = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let towards = [-p[0] / d, -p[1] / d, -p[2] / d];
            let normal = tilted(towards, scan.tilt_deg.to_radians(), &mut rng);
            let swing = received_swing_v(&led, &pd, &Pose { position_m: p, normal }, 1.0);
            (p, swing * (1.0 + scan.noise * rng.gaussian()))
        })
        .collect()
}

/// The readings as a survey: one lamp ([`SCANNED_BEACON`], at the origin) and a fingerprint a reading, its
/// amplitude `20 log10(swing / 1 V)` dBFS (a sound card whose full scale is 1 V), to 0.01 dB.
pub fn light_field_survey(scan: &LightFieldScan, count: usize, seed: u64) -> Survey {
    let mut survey = Survey::new("simulated light-field scan");
    survey.created = "2026-01-01T00:00:00Z".into();
    survey.modified = survey.created.clone();
    survey.notes = format!(
        "Simulated by lumisurvey: {count} readings of one lamp at the origin facing +x, in a {} x {} x {} m box from {} m, tilt up to {} degrees, {} % noise, seed {seed}.",
        scan.size_m[0],
        scan.size_m[1],
        scan.size_m[2],
        scan.near_m,
        scan.tilt_deg,
        scan.noise * 100.0
    );
    let scale = 100.0;
    survey.floors.push(Floor {
        id: "0".into(),
        name: "lab".into(),
        height_m: 0.0,
        plan: None,
        plan_from_floor: PlanTransform {
            origin_px: (20.0, 20.0 + scale * 0.5 * scan.size_m[1]),
            scale_px_per_m: scale,
            rotation_deg: 0.0,
        },
        plan_size_px: Some((
            (scale * (scan.near_m + scan.size_m[0]) + 40.0) as u32,
            (scale * scan.size_m[1] + 40.0) as u32,
        )),
    });
    survey.beacons.push(SurveyBeacon {
        position_m: Some((0.0, 0.0, 0.0)),
        floor: Some("0".into()),
        label: "scanned lamp".into(),
        ..SurveyBeacon::new(SCANNED_BEACON)
    });
    survey.fingerprints = light_field_readings(scan, count, seed)
        .into_iter()
        .filter(|(_, swing)| *swing > 0.0)
        .map(|(p, swing)| {
            let mean_dbfs = (20.0 * swing.log10() * 100.0).round() / 100.0;
            let heard = Heard { id: SCANNED_BEACON, mean_dbfs, std_db: 0.0, frames_ok: 0, frames_bad: 0 };
            Fingerprint::new((p[0], p[1], p[2]), "0", vec![heard])
        })
        .collect();
    survey
}

/// `axis` (a unit vector) tilted by an angle uniform over the cone of half-angle `max_rad`, in a random
/// direction.
fn tilted(axis: Vec3, max_rad: f64, rng: &mut Rng) -> Vec3 {
    let cos_theta = 1.0 - rng.uniform() * (1.0 - max_rad.cos());
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = rng.range(0.0, std::f64::consts::TAU);
    // Two unit vectors perpendicular to the axis.
    let helper = if axis[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let u = normalized(cross(axis, helper));
    let v = cross(axis, u);
    let (c, s) = (phi.cos() * sin_theta, phi.sin() * sin_theta);
    [0, 1, 2].map(|i| cos_theta * axis[i] + c * u[i] + s * v[i])
}

fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalized(a: Vec3) -> Vec3 {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readings_fall_with_distance_and_stay_in_the_box() {
        let scan = LightFieldScan::default();
        let readings = light_field_readings(&scan, 2000, 7);
        assert_eq!(readings.len(), 2000);
        assert!(readings.iter().all(|(p, _)| p[0] >= 0.3 && p[0] <= 2.8 && p[1].abs() <= 1.35 && p[2].abs() <= 0.8));
        let mean_at = |lo: f64, hi: f64| {
            let v: Vec<f64> =
                readings.iter().filter(|(p, _)| p[0] >= lo && p[0] < hi && p[1].abs() < 0.3).map(|r| r.1).collect();
            v.iter().sum::<f64>() / v.len() as f64
        };
        // On the axis, about 1/d^2: from 0.5 m to 2 m, a sixteenth (within the tilt's and the box's spread).
        let ratio = mean_at(0.4, 0.6) / mean_at(1.9, 2.1);
        assert!((8.0..32.0).contains(&ratio), "{ratio}");
        assert_eq!(light_field_readings(&scan, 10, 7), light_field_readings(&scan, 10, 7));
    }
}
