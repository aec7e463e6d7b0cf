//! A simulated survey: lamps on a ceiling, a receiver carried over a grid, and what it hears at each point;
//! walks through the same room; query points with their true positions.
//!
//! Lamp `k` of `N` hangs at the centre of cell `k` of the most nearly square `cols x rows >= N` grid over the
//! room, pointing down (60 degrees half-power, 1 W), sending Manchester ID `0x0101 + k` on its own clock (an
//! error drawn once a lamp from `+-clock_spread_ppm`); the photodiode faces up at `receiver_z_m`.
//!
//! Two ways of hearing:
//! - **Rendered** ([`SurveyScene::rendered_survey`]), what one photodiode really hears: at each point a
//!   `dwell_s` capture of the *sum* of every lamp (each on its own clock, starting at a random place in its
//!   frame) through the sound card (AC coupling, anti-alias filter, 16-bit ADC) with the ambient light's shot
//!   noise and the amplifier's own, decoded by the production decoder and tallied as the window tallies a
//!   tag ([`crate::survey::tally`]). Same-rate OOK lamps hide each other: where one lamp is much the
//!   strongest it alone is heard; where two are within about 3 dB often neither is.
//! - **Ideal** ([`SurveyScene::ideal_survey`]), a per-lamp model kept for comparison and for maps too large
//!   to record: every lamp heard by itself at `20 log10(swing / full scale)` plus Gaussian noise of
//!   `noise_db`, to 0.01 dB, if that is at least `detection_dbfs`. No photodiode hears this.
//!
//! Every random draw comes from the scene's seed, forked a stream per purpose and a point per index, so a
//! point renders the same whatever order (or thread) renders it.

use std::sync::atomic::{AtomicU64, Ordering};

use super::optics::{Led, Photodiode, Pose, received_swing_v, shot_noise_rms_v};
use super::rng::Rng;
use super::{Beacon, Capture, Envelope, Source, Walk};
use crate::audio::{DecodeError, DecoderConfig, Detection, RobustDecoder, ValidConfig};
use crate::frame::BeaconId;
use crate::survey::tally::Tally;
use crate::survey::{Fingerprint, Floor, Heard, Name, PlanTransform, Receiver, Survey, SurveyBeacon};

/// How a rendered point is recorded and decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub sample_rate_hz: f64,
    /// Seconds recorded at each grid point.
    pub dwell_s: f64,
    /// Daylight and other light on the photodiode, amperes: its shot noise is white.
    pub ambient_photocurrent_a: f64,
    /// The amplifier's and the ADC's own noise, volts RMS at the ADC's input.
    pub amplifier_noise_v: f64,
    /// Each lamp's clock error is drawn uniformly from `+-clock_spread_ppm`.
    pub clock_spread_ppm: f64,
    /// A beacon enters a fingerprint with at least this many good frames.
    pub min_frames: u32,
    /// Beacons the decoder cancels to hear the ones under them (0: only the strongest of lamps on one
    /// clock rate is heard).
    pub cancellations: usize,
}

impl Default for Recording {
    fn default() -> Self {
        Self {
            sample_rate_hz: 48_000.0,
            dwell_s: 2.0,
            ambient_photocurrent_a: 10e-6,
            amplifier_noise_v: 3e-4,
            clock_spread_ppm: 5_000.0,
            min_frames: crate::survey::tally::DEFAULT_MIN_FRAMES,
            cancellations: crate::audio::DEFAULT_CANCELLATIONS,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct SurveyScene {
    pub width_m: f64,
    pub depth_m: f64,
    pub ceiling_m: f64,
    pub receiver_z_m: f64,
    pub beacons: usize,
    pub grid_m: f64,
    /// The ideal model's noise on each level, dB.
    pub noise_db: f64,
    /// The sound card's full scale at its input, volts.
    pub full_scale_v: f64,
    /// The ideal model's detection threshold, dBFS.
    pub detection_dbfs: f64,
    pub recording: Recording,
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
            recording: Recording::default(),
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

/// What every fingerprint of a simulated survey shares: its floor, receiver and time.
struct Stamp {
    floor: Name,
    receiver: Name,
    time: Name,
}

impl Stamp {
    fn of(survey: &Survey) -> Self {
        Self { floor: Name::from("0"), receiver: Name::from("simulated"), time: Name::from(&survey.created) }
    }

    fn fingerprint(&self, (x_m, y_m): (f64, f64), z_m: f64, dwell_s: f64, heard: Vec<Heard>) -> Fingerprint {
        Fingerprint {
            x_m,
            y_m,
            z_m,
            floor: self.floor.clone(),
            heading_deg: None,
            time: self.time.clone(),
            receiver: self.receiver.clone(),
            dwell_s,
            heard,
        }
    }
}

/// A path for `seconds` at `speed_mps` from a random spot through random waypoints in `area`
/// (`(min x, min y, max x, max y)`), at height `z_m`, facing up.
fn random_path(area: (f64, f64, f64, f64), z_m: f64, seconds: f64, speed_mps: f64, rng: &mut Rng) -> Vec<(f64, Pose)> {
    let (x0, y0, x1, y1) = area;
    let spot = |rng: &mut Rng| [rng.range(x0, x1.max(x0)), rng.range(y0, y1.max(y0)), z_m];
    let mut at = spot(rng);
    let (mut t, mut path) = (0.0, vec![(0.0, Pose::facing_up(at))]);
    if x1 - x0 < 0.01 && y1 - y0 < 0.01 {
        // A single spot: stand there.
        path.push((seconds, Pose::facing_up(at)));
        return path;
    }
    while t < seconds && speed_mps > 0.0 {
        let next = spot(rng);
        let length = (next[0] - at[0]).hypot(next[1] - at[1]);
        if length < 1e-3 {
            continue;
        }
        t += length / speed_mps;
        path.push((t, Pose::facing_up(next)));
        at = next;
    }
    path
}

/// Random-draw streams of a scene's seed.
const STREAM_IDEAL_SURVEY: u64 = 10;
const STREAM_IDEAL_QUERIES: u64 = 11;
const STREAM_CLOCKS: u64 = 12;
const STREAM_POINTS: u64 = 13;
const STREAM_QUERY_POINTS: u64 = 14;
const STREAM_WALK: u64 = 15;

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

    /// The lamps with what each one's micro-controller sends: its ID, on its own clock.
    pub fn lamp_beacons(&self) -> Vec<(Led, Beacon)> {
        let mut rng = Rng::new(self.seed).fork(STREAM_CLOCKS);
        let spread = self.recording.clock_spread_ppm;
        self.lamps()
            .into_iter()
            .map(|(id, led)| (led, Beacon { clock_ppm: rng.range(-spread, spread), ..Beacon::new(id) }))
            .collect()
    }

    /// The white noise of a recording a sample, full-scale units: the ambient light's shot noise over the
    /// sound card's band and the amplifier's noise, added in power.
    pub fn noise_rms(&self) -> f64 {
        let r = &self.recording;
        let shot = shot_noise_rms_v(r.ambient_photocurrent_a, r.sample_rate_hz / 2.0, &Photodiode::default());
        shot.hypot(r.amplifier_noise_v) / self.full_scale_v
    }

    /// `seconds` at a still receiver at `at_m`: every lamp summed at the photodiode, each starting at a random
    /// place in its period.
    pub fn capture_at(&self, lamps: &[(Led, Beacon)], at_m: (f64, f64), seconds: f64, rng: &mut Rng) -> Capture {
        let pose = Pose::facing_up([at_m.0, at_m.1, self.receiver_z_m]);
        let pd = Photodiode::default();
        let mut capture = Capture::new(self.recording.sample_rate_hz, seconds, rng.next_u64());
        capture.sources = lamps
            .iter()
            .map(|(led, beacon)| {
                let swing = received_swing_v(led, &pd, &pose, beacon.depth) / self.full_scale_v;
                let start_chip = rng.range(0.0, beacon.period_chips().len() as f64);
                Source { beacon: Beacon { start_chip, ..beacon.clone() }, amplitude: Envelope::constant(swing) }
            })
            .collect();
        capture.noise_rms = self.noise_rms();
        capture
    }

    /// The decoder a recording of this scene is decoded with: the production decoder, Manchester, at the
    /// lamps' nominal chip rate.
    pub fn decoder_config(&self) -> Result<ValidConfig, DecodeError> {
        DecoderConfig {
            cancellations: self.recording.cancellations,
            ..DecoderConfig::new(self.recording.sample_rate_hz)
        }
        .check()
    }

    /// What a dwell at `at_m` hears: the capture rendered and decoded, its frames tallied, the beacons with
    /// at least `min_frames` good frames kept.
    fn record(&self, config: &ValidConfig, lamps: &[(Led, Beacon)], at_m: (f64, f64), rng: &mut Rng) -> Vec<Heard> {
        let samples = self.capture_at(lamps, at_m, self.recording.dwell_s, rng).render();
        let mut detections: Vec<Detection> = Vec::new();
        RobustDecoder::new(config).push(&samples, &mut detections);
        let mut tally = Tally::default();
        for d in &detections {
            tally.add(d);
        }
        tally.heard_min(self.recording.min_frames)
    }

    /// The surveyed points: every `grid_m` over the room, from half a step in from the walls.
    pub fn grid(&self) -> Vec<(f64, f64)> {
        let step = self.grid_m.max(1e-3);
        let (nx, ny) = ((self.width_m / step).floor() as usize, (self.depth_m / step).floor() as usize);
        (0..ny.max(1))
            .flat_map(|j| (0..nx.max(1)).map(move |i| ((i as f64 + 0.5) * step, (j as f64 + 0.5) * step)))
            .collect()
    }

    /// The survey as a photodiode records it: each grid point rendered and decoded (see the module's docs);
    /// a point that heard nothing makes no fingerprint, as a tag that heard nothing makes none.
    pub fn rendered_survey(&self) -> Result<Survey, DecodeError> {
        self.rendered_survey_counting(&AtomicU64::new(0))
    }

    /// [`Self::rendered_survey`], counting the points done into `done` as it goes (for a progress bar), spread
    /// over the machine's cores.
    pub fn rendered_survey_counting(&self, done: &AtomicU64) -> Result<Survey, DecodeError> {
        let grid = self.grid();
        let all: Vec<usize> = (0..grid.len()).collect();
        let heard = self.rendered_points(&all, done)?;
        let r = &self.recording;
        let mut survey = self.base_survey(format!(
            "Simulated by lumisurvey, rendered: a {} x {} m room, {} lamps on a {} m ceiling (clocks within +-{} ppm), receiver at {} m, a {} m grid, {} s recorded at each point at {} Hz and decoded, seed {}.",
            self.width_m,
            self.depth_m,
            self.beacons,
            self.ceiling_m,
            r.clock_spread_ppm,
            self.receiver_z_m,
            self.grid_m,
            r.dwell_s,
            r.sample_rate_hz,
            self.seed
        ));
        let stamp = Stamp::of(&survey);
        survey.fingerprints = grid
            .iter()
            .zip(heard)
            .filter(|(_, heard)| !heard.is_empty())
            .map(|(&at, heard)| stamp.fingerprint(at, self.receiver_z_m, r.dwell_s, heard))
            .collect();
        Ok(survey)
    }

    /// What grid points `indices` (of [`Self::grid`]) hear, rendered and decoded: each point's draws depend on
    /// its index alone, so a point hears the same alone or in the whole survey.
    pub fn rendered_points(&self, indices: &[usize], done: &AtomicU64) -> Result<Vec<Vec<Heard>>, DecodeError> {
        let config = self.decoder_config()?;
        let lamps = self.lamp_beacons();
        let grid = self.grid();
        Ok(crate::parallel::map(indices, |_, &i| {
            let Some(&at) = grid.get(i) else { return Vec::new() };
            let mut rng = Rng::new(self.seed).fork(STREAM_POINTS).fork(i as u64);
            let heard = self.record(&config, &lamps, at, &mut rng);
            done.fetch_add(1, Ordering::Relaxed);
            heard
        }))
    }

    /// The ideal model's hearing at `(x, y)`: each lamp by itself, noise drawn from `rng`.
    fn hear_ideally(&self, lamps: &[(BeaconId, Led)], x: f64, y: f64, rng: &mut Rng) -> Vec<(BeaconId, f64)> {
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

    /// The survey by the ideal per-lamp model (see the module's docs): a fingerprint every grid point.
    pub fn ideal_survey(&self) -> Survey {
        let lamps = self.lamps();
        let mut rng = Rng::new(self.seed).fork(STREAM_IDEAL_SURVEY);
        let mut survey = self.base_survey(format!(
            "Simulated by lumisurvey: a {} x {} m room, {} lamps on a {} m ceiling, receiver at {} m, a {} m grid, {} dB noise, seed {}.",
            self.width_m, self.depth_m, self.beacons, self.ceiling_m, self.receiver_z_m, self.grid_m, self.noise_db, self.seed
        ));
        let stamp = Stamp::of(&survey);
        survey.fingerprints = self
            .grid()
            .into_iter()
            .map(|(x, y)| {
                let heard = self
                    .hear_ideally(&lamps, x, y, &mut rng)
                    .into_iter()
                    .map(|(id, mean_dbfs)| Heard {
                        id,
                        mean_dbfs,
                        std_db: self.noise_db,
                        frames_ok: 148,
                        frames_bad: 0,
                    })
                    .collect();
                stamp.fingerprint((x, y), self.receiver_z_m, 2.0, heard)
            })
            .collect();
        survey
    }

    /// The survey's floor, beacons and receiver, with no fingerprints yet.
    fn base_survey(&self, notes: String) -> Survey {
        Survey { notes, ..self.empty_survey() }
    }

    /// The survey's floor (a plan of 50 pixels a metre), its lamps as beacons and its receiver: every
    /// simulated survey of this scene before its fingerprints and notes.
    pub fn empty_survey(&self) -> Survey {
        let mut survey = Survey::new("simulated office");
        survey.created = "2026-01-01T00:00:00Z".into();
        survey.modified = survey.created.clone();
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
        survey.beacons = self
            .lamps()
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
            sample_rate_hz: Some(self.recording.sample_rate_hz),
        });
        survey
    }

    /// `count` query points uniformly at random over the room, heard by the ideal model.
    pub fn ideal_queries(&self, count: usize) -> Vec<SimulatedQuery> {
        let lamps = self.lamps();
        let mut rng = Rng::new(self.seed).fork(STREAM_IDEAL_QUERIES);
        (0..count)
            .map(|_| {
                let (x, y) = (rng.uniform() * self.width_m, rng.uniform() * self.depth_m);
                let heard = self.hear_ideally(&lamps, x, y, &mut rng);
                SimulatedQuery { position_m: (x, y, self.receiver_z_m), heard }
            })
            .collect()
    }

    /// `count` query points uniformly at random over the room, each a dwell rendered and decoded as a grid
    /// point is (each beacon's mean level over its good frames).
    pub fn rendered_queries(&self, count: usize) -> Result<Vec<SimulatedQuery>, DecodeError> {
        let config = self.decoder_config()?;
        let lamps = self.lamp_beacons();
        let mut rng = Rng::new(self.seed).fork(STREAM_QUERY_POINTS);
        let spots: Vec<(f64, f64)> =
            (0..count).map(|_| (rng.uniform() * self.width_m, rng.uniform() * self.depth_m)).collect();
        Ok(crate::parallel::map(&spots, |i, &at| {
            let mut rng = Rng::new(self.seed).fork(STREAM_QUERY_POINTS).fork(i as u64 + 1);
            let heard = self.record(&config, &lamps, at, &mut rng);
            SimulatedQuery {
                position_m: (at.0, at.1, self.receiver_z_m),
                heard: heard.iter().map(|h| (h.id, h.mean_dbfs)).collect(),
            }
        }))
    }

    /// A walk through the room for `seconds` at `speed_mps`, from a random spot through random waypoints at
    /// least half a metre in from the walls (drawn from the scene's seed and `walk_seed`), under this scene's
    /// lamps, each starting at a random place in its period.
    pub fn random_walk(&self, seconds: f64, speed_mps: f64, walk_seed: u64) -> Walk {
        let mut rng = Rng::new(self.seed).fork(STREAM_WALK).fork(walk_seed);
        let inset = (self.width_m.min(self.depth_m) / 4.0).min(0.5);
        let area = (inset, inset, self.width_m - inset, self.depth_m - inset);
        let path = random_path(area, self.receiver_z_m, seconds, speed_mps, &mut rng);
        self.walk(self.lamp_beacons(), path, &mut rng)
    }

    /// A walk through a surveyed room, for a survey that says where its lamps hang: each beacon with a
    /// position simulated as this scene's lamps are (1 W, Lambertian, facing down, on its own clock), the path
    /// through random waypoints over the fingerprints' extent at their median height. `None` if no beacon has
    /// a position or there are no fingerprints. The levels are this simulator's, so they match a survey it
    /// made (the demo's), not one recorded with other lamps.
    pub fn walk_through(&self, survey: &Survey, seconds: f64, speed_mps: f64, walk_seed: u64) -> Option<Walk> {
        let mut rng = Rng::new(self.seed).fork(STREAM_WALK).fork(walk_seed);
        let spread = self.recording.clock_spread_ppm;
        let lamps: Vec<(Led, Beacon)> = survey
            .beacons
            .iter()
            .filter_map(|b| {
                let (x, y, z) = b.position_m?;
                let beacon = Beacon {
                    chip_rate_hz: b.rate_hz.unwrap_or(crate::frame::DEFAULT_CHIP_RATE_HZ),
                    clock_ppm: rng.range(-spread, spread),
                    ..Beacon::new(b.id)
                };
                Some((Led::ceiling([x, y, z]), beacon))
            })
            .collect();
        let area = survey.extent_m()?;
        if lamps.is_empty() {
            return None;
        }
        let mut heights: Vec<f64> = survey.fingerprints.iter().map(|f| f.z_m).collect();
        heights.sort_by(f64::total_cmp);
        let z = heights[heights.len() / 2];
        let path = random_path(area, z, seconds, speed_mps, &mut rng);
        Some(self.walk(lamps, path, &mut rng))
    }

    /// A walk along `path` under `lamps`, each starting at a random place in its period.
    fn walk(&self, lamps: Vec<(Led, Beacon)>, path: Vec<(f64, Pose)>, rng: &mut Rng) -> Walk {
        let lamps = lamps
            .into_iter()
            .map(|(led, beacon)| {
                let start_chip = rng.range(0.0, beacon.period_chips().len() as f64);
                (led, Beacon { start_chip, ..beacon })
            })
            .collect();
        Walk {
            lamps,
            photodiode: Photodiode::default(),
            path,
            full_scale_v: self.full_scale_v,
            ambient_photocurrent_a: self.recording.ambient_photocurrent_a,
        }
    }

    /// `seconds` of `walk` as this scene's sound card records it: every lamp summed at the moving photodiode
    /// (the levels followed every 10 ms), with the scene's noise.
    pub fn walk_capture(&self, walk: &Walk, seconds: f64, seed: u64) -> Capture {
        let mut capture = Capture::new(self.recording.sample_rate_hz, seconds, seed);
        capture.sources = walk.sources(seconds, 0.01);
        capture.noise_rms = self.noise_rms();
        capture
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The level lamp `led` swings at the ADC at `(x, y)`, dBFS.
    fn true_dbfs(scene: &SurveyScene, led: &Led, (x, y): (f64, f64)) -> f64 {
        let pose = Pose::facing_up([x, y, scene.receiver_z_m]);
        20.0 * (received_swing_v(led, &Photodiode::default(), &pose, 1.0) / scene.full_scale_v).log10()
    }

    /// Points of the default office (10 x 8 m, six Manchester lamps at 4000 chips/s, 1 m grid: 80) that
    /// hear no lamp, one, two and more, decoded with `cancellations`; checks that each lamp heard is there,
    /// at its level.
    fn lamps_heard(cancellations: usize) -> [usize; 4] {
        let scene = SurveyScene {
            grid_m: 1.0,
            recording: Recording { cancellations, ..Recording::default() },
            ..SurveyScene::default()
        };
        let survey = scene.rendered_survey().unwrap();
        let grid = scene.grid();
        assert_eq!(grid.len(), 80);
        let lamps = scene.lamps();
        let mut counts = [grid.len() - survey.fingerprints.len(), 0, 0, 0];
        for f in &survey.fingerprints {
            counts[f.heard.len().min(3)] += 1;
            for h in &f.heard {
                let truth = lamps.iter().find(|l| l.0 == h.id).map(|(_, led)| true_dbfs(&scene, led, (f.x_m, f.y_m)));
                let truth = truth.expect("a lamp of the room");
                // Within 3 dB: the front end's smear and the others' interference lower the measured swing, by
                // 0.8 dB on average and at most 2.6 dB here (the same with and without cancelling).
                assert!((h.mean_dbfs - truth).abs() < 3.0, "{}: heard {:.2}, swings {truth:.2}", h.id, h.mean_dbfs);
            }
        }
        counts
    }

    #[test]
    fn one_photodiode_under_same_rate_lamps_hears_one_without_cancelling_and_more_with() {
        // Measured (seed 1): without cancelling 10 points hear nothing and 70 one lamp; cancelling (4 stages)
        // 10 nothing, 13 one, 37 two, 20 three or more.
        let plain = lamps_heard(0);
        let cancelling = lamps_heard(crate::audio::DEFAULT_CANCELLATIONS);
        assert!(plain[1] >= 60 && plain[2] + plain[3] <= 4, "without cancelling: {plain:?}");
        assert!(cancelling[0] <= plain[0], "cancelling lost points: {cancelling:?} vs {plain:?}");
        assert!(cancelling[2] + cancelling[3] >= 40, "cancelling: {cancelling:?}");
    }

    #[test]
    fn a_point_renders_the_same_alone_or_in_a_survey() {
        let scene = SurveyScene { width_m: 3.0, depth_m: 2.0, grid_m: 1.0, beacons: 2, ..SurveyScene::default() };
        let survey = scene.rendered_survey().unwrap();
        assert_eq!(survey, scene.rendered_survey().unwrap());
        let config = scene.decoder_config().unwrap();
        let lamps = scene.lamp_beacons();
        for (i, &at) in scene.grid().iter().enumerate() {
            let mut rng = Rng::new(scene.seed).fork(STREAM_POINTS).fork(i as u64);
            let heard = scene.record(&config, &lamps, at, &mut rng);
            match survey.fingerprints.iter().find(|f| (f.x_m, f.y_m) == at) {
                Some(f) => assert_eq!(f.heard, heard),
                None => assert!(heard.is_empty()),
            }
        }
        assert!(!survey.fingerprints.is_empty());
        // Lamps on their own clocks, within the spread.
        assert!(lamps.iter().all(|(_, b)| b.clock_ppm.abs() <= scene.recording.clock_spread_ppm));
        assert_ne!(lamps[0].1.clock_ppm, lamps[1].1.clock_ppm);
    }

    #[test]
    fn a_walk_stays_in_the_room_at_its_speed() {
        let scene = SurveyScene::default();
        let walk = scene.random_walk(30.0, 0.8, 3);
        assert!(walk.path.last().unwrap().0 >= 30.0);
        for pair in walk.path.windows(2) {
            let ((t0, a), (t1, b)) = (pair[0], pair[1]);
            let d = (b.position_m[0] - a.position_m[0]).hypot(b.position_m[1] - a.position_m[1]);
            assert!((d / (t1 - t0) - 0.8).abs() < 1e-9);
            assert!((0.5..=9.5).contains(&b.position_m[0]) && (0.5..=7.5).contains(&b.position_m[1]));
        }
        assert_eq!(walk.lamps.len(), 6);
        // Through a survey: its positioned lamps, over its fingerprints.
        let demo = scene.ideal_survey();
        let through = scene.walk_through(&demo, 30.0, 0.8, 3).expect("the demo's lamps have positions");
        assert_eq!(through.lamps.len(), 6);
        assert!(through.path.iter().all(|(_, p)| (0.25..=9.75).contains(&p.position_m[0])));
        let mut bare = demo.clone();
        bare.beacons.iter_mut().for_each(|b| b.position_m = None);
        assert!(scene.walk_through(&bare, 30.0, 0.8, 3).is_none());
    }
}
