//! The line-of-sight optical channel, photodiode and transimpedance amplifier.
//!
//! Lambertian LED of order `m = -ln 2 / ln(cos(half_power_angle))`. For an LED at distance `d` whose axis
//! makes the angle `phi` with the line to the photodiode, and a photodiode whose normal makes the angle `psi`
//! with the line to the LED, the DC channel gain (received over emitted optical power) is
//!
//! `H = (m + 1) A / (2 pi d^2) cos^m(phi) cos(psi)` for `psi` inside the field of view, else 0,
//!
//! with `A` the photodiode's active area in m^2. Photocurrent `I = R P H` (`R` in A/W), voltage `V = G I`
//! (`G` the amplifier's transimpedance in V/A).

/// A point or direction in metres, in the building frame (z up).
pub type Vec3 = [f64; 3];

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// An LED lamp: where it is, where it points, how wide it shines, and its optical power at full drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Led {
    pub position_m: Vec3,
    /// Unit vector of the LED's axis (straight down is `[0, 0, -1]`).
    pub axis: Vec3,
    pub half_power_angle_deg: f64,
    /// Radiant flux at full drive ("on"), watts.
    pub optical_power_w: f64,
}

impl Led {
    /// A ceiling lamp pointing straight down, 60 degrees half-power angle (m = 1), 1 W optical.
    pub fn ceiling(position_m: Vec3) -> Self {
        Self { position_m, axis: [0.0, 0.0, -1.0], half_power_angle_deg: 60.0, optical_power_w: 1.0 }
    }

    pub fn lambertian_order(&self) -> f64 {
        let c = self.half_power_angle_deg.to_radians().cos();
        -std::f64::consts::LN_2 / c.ln()
    }
}

/// The receiver's photodiode and amplifier (the paper's: 0.21 A/W, 120 dB ohm = 1e6 V/A).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Photodiode {
    pub area_m2: f64,
    pub responsivity_a_per_w: f64,
    pub field_of_view_deg: f64,
    pub transimpedance_v_per_a: f64,
}

impl Default for Photodiode {
    fn default() -> Self {
        Self {
            area_m2: 7.5e-6, // a BPW34-class PIN photodiode
            responsivity_a_per_w: 0.21,
            field_of_view_deg: 90.0,
            transimpedance_v_per_a: 1e6,
        }
    }
}

/// The photodiode's pose: where it is and where its normal points (straight up is `[0, 0, 1]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position_m: Vec3,
    pub normal: Vec3,
}

impl Pose {
    pub fn facing_up(position_m: Vec3) -> Self {
        Self { position_m, normal: [0.0, 0.0, 1.0] }
    }
}

/// The line-of-sight channel gain `H` (dimensionless) from `led` to a photodiode at `pose`.
pub fn channel_gain(led: &Led, pd: &Photodiode, pose: &Pose) -> f64 {
    let to_pd = sub(pose.position_m, led.position_m);
    let d = norm(to_pd);
    if d < 1e-6 {
        return 0.0;
    }
    let cos_phi = dot(to_pd, led.axis) / (d * norm(led.axis));
    let cos_psi = -dot(to_pd, pose.normal) / (d * norm(pose.normal));
    if cos_phi <= 0.0 || cos_psi <= 0.0 || cos_psi < pd.field_of_view_deg.to_radians().cos() {
        return 0.0;
    }
    let m = led.lambertian_order();
    (m + 1.0) * pd.area_m2 / (2.0 * std::f64::consts::PI * d * d) * cos_phi.powf(m) * cos_psi
}

/// The voltage swing at the amplifier's output between the LED "on" and "off" (`depth` of full drive).
pub fn received_swing_v(led: &Led, pd: &Photodiode, pose: &Pose, depth: f64) -> f64 {
    led.optical_power_w * depth * channel_gain(led, pd, pose) * pd.responsivity_a_per_w * pd.transimpedance_v_per_a
}

/// The RMS voltage of the photodiode's shot noise for a DC photocurrent over `bandwidth_hz`:
/// `sqrt(2 q I B) G`.
pub fn shot_noise_rms_v(photocurrent_a: f64, bandwidth_hz: f64, pd: &Photodiode) -> f64 {
    const ELECTRON_CHARGE_C: f64 = 1.602_176_634e-19;
    (2.0 * ELECTRON_CHARGE_C * photocurrent_a.max(0.0) * bandwidth_hz).sqrt() * pd.transimpedance_v_per_a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gain_directly_below_follows_inverse_square() {
        let led = Led::ceiling([0.0, 0.0, 3.0]);
        let pd = Photodiode::default();
        let h1 = channel_gain(&led, &pd, &Pose::facing_up([0.0, 0.0, 1.0]));
        let h2 = channel_gain(&led, &pd, &Pose::facing_up([0.0, 0.0, 2.0]));
        // m = 1 at 60 degrees: H = 2 A / (2 pi d^2).
        let expected = 2.0 * pd.area_m2 / (2.0 * std::f64::consts::PI * 4.0);
        assert!((h1 - expected).abs() / expected < 1e-12);
        assert!((h2 / h1 - 4.0).abs() < 1e-12);
    }

    #[test]
    fn gain_falls_off_the_axis_and_behind() {
        let led = Led::ceiling([0.0, 0.0, 3.0]);
        let pd = Photodiode::default();
        let below = channel_gain(&led, &pd, &Pose::facing_up([0.0, 0.0, 1.0]));
        let aside = channel_gain(&led, &pd, &Pose::facing_up([2.0, 0.0, 1.0]));
        // d^2 doubles and cos(phi) = cos(psi) = 1/sqrt(2): half, then half again by the cosines.
        assert!((aside / below - 0.25).abs() < 1e-9);
        assert_eq!(channel_gain(&led, &pd, &Pose::facing_up([0.0, 0.0, 4.0])), 0.0);
        let narrow = Led { half_power_angle_deg: 15.0, ..led };
        assert!(narrow.lambertian_order() > 19.0);
    }

    #[test]
    fn paper_receiver_swing_is_plausible() {
        // 1 W lamp 2 m above a BPW34: about 0.6 uW received, 0.13 uA, 0.13 V after 1e6 V/A.
        let led = Led::ceiling([0.0, 0.0, 2.8]);
        let v = received_swing_v(&led, &Photodiode::default(), &Pose::facing_up([0.0, 0.0, 0.8]), 1.0);
        assert!((0.10..0.16).contains(&v), "{v}");
    }
}
