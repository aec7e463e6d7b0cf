//! A simulated survey: lamps on a ceiling, a receiver carried over a grid, and what it hears at each point,
//! by the Lambertian channel of [`super::optics`] and a noise in dB; plus query points at random places with
//! their true positions.
//!
//! Lamp `k` of `N` hangs at the centre of cell `k` of the most nearly square `cols x rows >= N` grid over the
//! room, pointing down (60 degrees half-power, 1 W); the photodiode faces up at `receiver_z_m`. Each value is
//! `20 log10(swing / full scale)` plus Gaussian noise of `noise_db`, to 0.01 dB; a beacon whose value falls
//! below `detection_dbfs` is not heard.

use super::optics::{Led, Photodiode, Pose, received_swing_v};
use super::rng::Rng;
use crate::frame::BeaconId;
use crate::survey::{Fingerprint, Floor, Heard, Name, PlanTransform, Receiver, Survey, SurveyBeacon};

#[derive(Debug, Clone, PartialEq)]
pub struct SurveyScene {
    pub width_m: f64,
    pub depth_m: f64,
    pub ceiling_m: f64,
    pub receiver_z_m: f64,
    pub beacons: usize,
    pub grid_m: f64,
    pub noise_db: f64,
    /// The sound card's full scale at its input, volts.
    pub full_scale_v: f64,
    pub detection_dbfs: f64,
    pub seed: u64,
}

impl Default for SurveyScene {
    fn default() -> Self {
        Self {
            width_m: 10.0,
            depth_m: 8.0,
            ceiling_m: 3.0,
            receiver_z_m: 0.8,
            beacons: 6,
            grid_m: 0.5,
            noise_db: 2.0,
            full_scale_v: 1.0,
            detection_dbfs: -70.0,
            seed: 1,
        }
    }
}

/// A query point: where it truly is and what it heard.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedQuery {
    pub position_m: (f64, f64, f64),
    pub heard: Vec<(BeaconId, f64)>,
}

impl SurveyScene {
    /// The lamps: their IDs (`0x0101`, `0x0102`, ...) and where they hang.
    pub fn lamps(&self) -> Vec<(BeaconId, Led)> {
        let n = self.beacons.max(1);
        let cols = ((n as f64 * self.width_m / self.depth_m.max(1e-9)).sqrt().ceil() as usize).clamp(1, n);
        let rows = n.div_ceil(cols);
        (0..n)
            .map(|k| {
                let (c, r) = (k % cols, k / cols);
                let x = (c as f64 + 0.5) * self.width_m / cols as f64;
                let y = (r as f64 + 0.5) * self.depth_m / rows as f64;
                (BeaconId::Manchester(0x0101 + k as u16), Led::ceiling([x, y, self.ceiling_m]))
            })
            .collect()
    }

    /// What a receiver at `(x, y)` hears, noise drawn from `rng`.
    fn hear(&self, lamps: &[(BeaconId, Led)], x: f64, y: f64, rng: &mut Rng) -> Vec<(BeaconId, f64)> {
        let pd = Photodiode::default();
        let pose = Pose::facing_up([x, y, self.receiver_z_m]);
        lamps
            .iter()
            .filter_map(|(id, led)| {
                let swing = received_swing_v(led, &pd, &pose, 1.0) / self.full_scale_v;
                let dbfs = 20.0 * swing.max(1e-12).log10() + self.noise_db * rng.gaussian();
                // To 0.01 dB, as a decoder's mean over a dwell is worth.
                (dbfs >= self.detection_dbfs).then_some((*id, (dbfs * 100.0).round() / 100.0))
            })
            .collect()
    }

    /// The survey: a fingerprint every `grid_m` over the room (from half a step in from the walls).
    pub fn survey(&self) -> Survey {
        let lamps = self.lamps();
        let mut rng = Rng::new(self.seed).fork(10);
        let mut survey = Survey::new("simulated office");
        survey.created = "2026-01-01T00:00:00Z".into();
        survey.modified = survey.created.clone();
        survey.notes = format!(
            "Simulated by lumisurvey: a {} x {} m room, {} lamps on a {} m ceiling, receiver at {} m, a {} m grid, {} dB noise, seed {}.",
            self.width_m,
            self.depth_m,
            self.beacons,
            self.ceiling_m,
            self.receiver_z_m,
            self.grid_m,
            self.noise_db,
            self.seed
        );
        let scale = 50.0;
        survey.floors.push(Floor {
            id: "0".into(),
            name: "ground floor".into(),
            height_m: 0.0,
            plan: None,
            plan_from_floor: PlanTransform {
                origin_px: (40.0, 40.0 + scale * self.depth_m),
                scale_px_per_m: scale,
                rotation_deg: 0.0,
            },
            plan_size_px: Some(((scale * self.width_m + 80.0) as u32, (scale * self.depth_m + 80.0) as u32)),
        });
        survey.beacons = lamps
            .iter()
            .enumerate()
            .map(|(k, (id, led))| SurveyBeacon {
                rate_hz: Some(crate::frame::DEFAULT_CHIP_RATE_HZ),
                position_m: Some((led.position_m[0], led.position_m[1], led.position_m[2])),
                floor: Some("0".into()),
                orientation_deg: Some((0.0, 0.0)),
                label: format!("lamp {}", k + 1),
                ..SurveyBeacon::new(*id)
            })
            .collect();
        survey.receivers.push(Receiver {
            name: "simulated".into(),
            photodiode: "BPW34-class, 7.5 mm2, 0.21 A/W".into(),
            gain_v_per_a: Some(1e6),
            sample_rate_hz: Some(48_000.0),
        });
        let step = self.grid_m.max(1e-3);
        let (nx, ny) = ((self.width_m / step).floor() as usize, (self.depth_m / step).floor() as usize);
        let (floor, receiver, time) = (Name::from("0"), Name::from("simulated"), Name::from(&survey.created));
        for j in 0..ny.max(1) {
            for i in 0..nx.max(1) {
                let (x, y) = ((i as f64 + 0.5) * step, (j as f64 + 0.5) * step);
                let heard = self.hear(&lamps, x, y, &mut rng);
                survey.fingerprints.push(Fingerprint {
                    x_m: x,
                    y_m: y,
                    z_m: self.receiver_z_m,
                    floor: floor.clone(),
                    heading_deg: None,
                    time: time.clone(),
                    receiver: receiver.clone(),
                    dwell_s: 2.0,
                    heard: heard
                        .into_iter()
                        .map(|(id, mean_dbfs)| Heard {
                            id,
                            mean_dbfs,
                            std_db: self.noise_db,
                            frames_ok: 148,
                            frames_bad: 0,
                        })
                        .collect(),
                });
            }
        }
        survey
    }

    /// `count` query points, uniformly at random over the room.
    pub fn queries(&self, count: usize) -> Vec<SimulatedQuery> {
        let lamps = self.lamps();
        let mut rng = Rng::new(self.seed).fork(11);
        (0..count)
            .map(|_| {
                let (x, y) = (rng.uniform() * self.width_m, rng.uniform() * self.depth_m);
                let heard = self.hear(&lamps, x, y, &mut rng);
                SimulatedQuery { position_m: (x, y, self.receiver_z_m), heard }
            })
            .collect()
    }
}
