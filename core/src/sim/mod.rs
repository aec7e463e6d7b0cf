//! The physical simulator: beacons' chip streams, the optical channel, the photodiode and amplifier, the
//! sound card, noise and other lamps, and a rolling-shutter camera's photos ([`PhotoScene`]). Deterministic from a seed: every test, benchmark and demo that needs a
//! signal makes it here.
//!
//! The signal chain of one capture, in full-scale units of the ADC (1.0 = full scale):
//!
//! `x(t) = sum_b a_b(t) c_b(phi_b(t)) + f(t)` -> AC-coupling high-pass -> anti-alias low-pass
//! -> `+ n(t)` (white Gaussian: amplifier, ADC and ambient shot noise) -> `x_inv = -x` if the amplifier
//! inverts -> clip to `[-1, 1]` -> quantize to 16 bits,
//!
//! where `c_b` is beacon `b`'s chip level (1 on, 0 off), `a_b(t)` its on-minus-off swing as received (it
//! changes as the receiver walks), `phi_b(t)` its chip phase (nominal chip rate times `1 + clock error + slow
//! drift`), and `f(t)` the mains flicker of other lamps: a full-wave rectified sine at 100 or 120 Hz, which
//! carries all the even harmonics of the mains. Each sample is the mean of the chip waveform over the
//! sample's interval (area sampling), so a non-integer number of samples per chip is rendered exactly.
//!
//! The chip SNR that [`AudioScenario::snr_db`] sets is the matched filter's: `(a/2)^2 Ns / sigma^2`, with
//! `Ns = Fs / Fc` samples a chip and `sigma^2` the white noise's variance a sample.

mod camera;
mod light_field;
mod live;
mod optics;
mod rng;
mod soundcard;
mod survey;

pub use camera::{PhotoLamp, PhotoScene};
pub use light_field::{LightFieldScan, SCANNED_BEACON, light_field_readings, light_field_survey};
pub use live::{LiveScene, SWING_AT_1M_DBFS};
pub use optics::{Led, Photodiode, Pose, Vec3, channel_gain, received_swing_v, shot_noise_rms_v};
pub use rng::Rng;
pub use soundcard::{HighPass, LowPass};
pub use survey::{Recording, SimulatedQuery, SurveyScene};

use crate::frame::{BeaconId, DEFAULT_CHIP_RATE_HZ, MANCHESTER_FRAME_CHIPS, beacon_chips};

/// What a beacon's micro-controller does: its code, its chip clock and that clock's faults.
#[derive(Debug, Clone, PartialEq)]
pub struct Beacon {
    pub id: BeaconId,
    /// Nominal chip rate (chips/s) of `manchester` and `nrz-pattern`; ignored by `tone`, whose square wave
    /// runs at two chips a period of its frequency.
    pub chip_rate_hz: f64,
    /// Fixed clock error, parts per million (20,000 ppm = 2 %).
    pub clock_ppm: f64,
    /// Peak of a slow sinusoidal wander of the clock on top of the fixed error, parts per million.
    pub drift_ppm: f64,
    pub drift_period_s: f64,
    /// Chip phase at t = 0: where in its period the beacon is when the capture starts.
    pub start_chip: f64,
    /// Modulation depth: "off" is `1 - depth` of full drive.
    pub depth: f64,
}

impl Beacon {
    pub fn new(id: BeaconId) -> Self {
        Self {
            id,
            chip_rate_hz: DEFAULT_CHIP_RATE_HZ,
            clock_ppm: 0.0,
            drift_ppm: 0.0,
            drift_period_s: 7.0,
            start_chip: 0.0,
            depth: 1.0,
        }
    }

    /// The chips of one period (a tone is `1 0` at twice its frequency).
    pub fn period_chips(&self) -> Vec<u8> {
        beacon_chips(self.id).unwrap_or_else(|| vec![1, 0])
    }

    /// Nominal chips a second.
    pub fn nominal_chip_rate_hz(&self) -> f64 {
        match self.id {
            BeaconId::Tone(hz) => 2.0 * f64::from(hz),
            _ => self.chip_rate_hz,
        }
    }

    /// The real mean chip rate, with the fixed clock error.
    pub fn true_chip_rate_hz(&self) -> f64 {
        self.nominal_chip_rate_hz() * (1.0 + self.clock_ppm * 1e-6)
    }

    /// The chip phase at time `t_s`: chips elapsed since the start of a period, plus `start_chip`.
    pub fn chip_phase(&self, t_s: f64) -> f64 {
        let rate = self.nominal_chip_rate_hz();
        let wander = if self.drift_ppm == 0.0 {
            0.0
        } else {
            let w = 2.0 * std::f64::consts::PI / self.drift_period_s;
            rate * self.drift_ppm * 1e-6 * (1.0 - (w * t_s).cos()) / w
        };
        self.start_chip + self.true_chip_rate_hz() * t_s + wander
    }

    /// The time at which the chip phase reaches `phase` (Newton's method on the monotonic phase).
    pub fn time_of_phase(&self, phase: f64) -> f64 {
        let rate = self.true_chip_rate_hz();
        let mut t = (phase - self.start_chip) / rate;
        for _ in 0..8 {
            t -= (self.chip_phase(t) - phase) / rate;
        }
        t
    }

    /// Start times of the whole Manchester frames that lie inside `[0, duration_s]`: the truth against
    /// which a decoder's frame error rate is counted.
    pub fn frame_start_times(&self, duration_s: f64) -> Vec<f64> {
        let period = MANCHESTER_FRAME_CHIPS as f64;
        let first = (self.chip_phase(0.0) / period).ceil() as i64;
        (first..)
            .map(|k| (self.time_of_phase(k as f64 * period), self.time_of_phase((k + 1) as f64 * period)))
            .take_while(|&(_, end)| end <= duration_s)
            .map(|(start, _)| start)
            .collect()
    }
}

/// A beacon's chip waveform with its running "on" integral, so the mean level over any interval of chip
/// phase is two look-ups.
#[derive(Debug, Clone)]
struct ChipWave {
    chips: Vec<f64>,
    ones_before: Vec<f64>,
    ones_per_period: f64,
}

impl ChipWave {
    fn new(chips: &[u8]) -> Self {
        let chips: Vec<f64> = chips.iter().map(|&c| f64::from(c)).collect();
        let mut ones_before = Vec::with_capacity(chips.len());
        let mut acc = 0.0;
        for &c in &chips {
            ones_before.push(acc);
            acc += c;
        }
        Self { chips, ones_before, ones_per_period: acc }
    }

    /// `integral_0^phase c(p) dp` in chip units.
    fn on_integral(&self, phase: f64) -> f64 {
        let n = self.chips.len() as f64;
        let whole = phase.floor();
        let periods = (whole / n).floor();
        let index = (whole - periods * n) as usize;
        periods * self.ones_per_period + self.ones_before[index] + (phase - whole) * self.chips[index]
    }
}

/// A received swing that changes with time: piecewise linear between `(t_s, amplitude)` keys, constant past
/// either end.
#[derive(Debug, Clone, PartialEq)]
pub struct Envelope(pub Vec<(f64, f64)>);

impl Envelope {
    pub fn constant(amplitude: f64) -> Self {
        Self(vec![(0.0, amplitude)])
    }

    pub fn at(&self, t_s: f64) -> f64 {
        let keys = &self.0;
        let Some(&(t0, a0)) = keys.first() else {
            return 0.0;
        };
        if t_s <= t0 {
            return a0;
        }
        let i = keys.partition_point(|&(t, _)| t <= t_s);
        if i >= keys.len() {
            return keys[keys.len() - 1].1;
        }
        let (ta, aa) = keys[i - 1];
        let (tb, ab) = keys[i];
        aa + (ab - aa) * (t_s - ta) / (tb - ta)
    }
}

/// One beacon as a receiver hears it.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    pub beacon: Beacon,
    /// On-minus-off swing at the ADC's input, full-scale units, before the sound card's filters.
    pub amplitude: Envelope,
}

/// Mains flicker of other lamps: a full-wave rectified sine through the lamp's own smoothing (a driver's
/// capacitor, a phosphor's persistence), modelled as the rectified sine's first five harmonics
/// (`|sin| = 2/pi - 4/pi sum_k cos(2 k w t) / (4 k^2 - 1)`, so 100..500 Hz for 50 Hz mains).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flicker {
    /// 100 Hz (50 Hz mains) or 120 Hz (60 Hz mains).
    pub frequency_hz: f64,
    /// RMS of the flicker's varying part, full-scale units.
    pub ac_rms: f64,
}

/// Harmonics of the mains flicker kept.
const FLICKER_HARMONICS: usize = 5;

/// The flicker's varying part at `t_s`, unit RMS: the rectified sine's first harmonics.
fn flicker_wave(t_s: f64, flicker_hz: f64, phase: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * flicker_hz;
    let weight = |k: f64| 1.0 / (4.0 * k * k - 1.0);
    let rms = (1..=FLICKER_HARMONICS).map(|k| weight(k as f64).powi(2) / 2.0).sum::<f64>().sqrt();
    -(1..=FLICKER_HARMONICS)
        .map(|k| {
            let k = k as f64;
            weight(k) * (k * (w * t_s + phase)).cos()
        })
        .sum::<f64>()
        / rms
}

/// The sound card and everything else a capture adds to the beacons.
#[derive(Debug, Clone, PartialEq)]
pub struct Capture {
    pub sample_rate_hz: f64,
    pub duration_s: f64,
    pub sources: Vec<Source>,
    /// RMS of the white Gaussian noise a sample, full-scale units.
    pub noise_rms: f64,
    pub flicker: Option<Flicker>,
    /// Cutoff of the microphone input's AC coupling; `None` for a DC-coupled input.
    pub high_pass_hz: Option<f64>,
    /// Cutoff of the anti-alias filter as a fraction of the sample rate; `None` for none.
    pub anti_alias_fraction: Option<f64>,
    /// An inverting amplifier: more light, lower sample.
    pub inverting: bool,
    /// ADC resolution; `None` keeps full precision.
    pub adc_bits: Option<u32>,
    pub seed: u64,
}

impl Capture {
    /// A capture of `duration_s` at `sample_rate_hz` with a 16-bit ADC, a 10 Hz AC coupling and an anti-alias
    /// filter at 0.45 of the sample rate, and no sources or noise yet.
    pub fn new(sample_rate_hz: f64, duration_s: f64, seed: u64) -> Self {
        Self {
            sample_rate_hz,
            duration_s,
            sources: Vec::new(),
            noise_rms: 0.0,
            flicker: None,
            high_pass_hz: Some(10.0),
            anti_alias_fraction: Some(0.45),
            inverting: false,
            adc_bits: Some(16),
            seed,
        }
    }

    pub fn samples(&self) -> usize {
        (self.duration_s * self.sample_rate_hz).round().max(0.0) as usize
    }

    /// Renders the capture, as the ADC delivers it.
    pub fn render(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.samples()];
        Renderer::new(self).fill(&mut out);
        out
    }

    /// An endless stream of this capture's samples (its duration is ignored), for a simulated source that
    /// plays in real time. Its first `samples()` samples are exactly what [`Capture::render`] returns.
    pub fn renderer(&self) -> Renderer {
        Renderer::new(self)
    }
}

/// The state of a capture being rendered sample by sample: each beacon's chip phase, the filters, the noise.
#[derive(Debug, Clone)]
pub struct Renderer {
    capture: Capture,
    waves: Vec<ChipWave>,
    /// Each source's chip phase and "on" integral at the start of the next sample.
    phases: Vec<(f64, f64)>,
    next: u64,
    flicker_phase: f64,
    high_pass: Option<HighPass>,
    low_pass: Option<LowPass>,
    noise: Rng,
    full_scale: Option<f64>,
}

impl Renderer {
    fn new(capture: &Capture) -> Self {
        let fs = capture.sample_rate_hz;
        let waves: Vec<ChipWave> = capture.sources.iter().map(|s| ChipWave::new(&s.beacon.period_chips())).collect();
        let phases = capture
            .sources
            .iter()
            .zip(&waves)
            .map(|(s, w)| {
                let p = s.beacon.chip_phase(0.0);
                (p, w.on_integral(p))
            })
            .collect();
        let mut rng = Rng::new(capture.seed);
        let flicker_phase =
            if capture.flicker.is_some() { 2.0 * std::f64::consts::PI * rng.fork(1).uniform() } else { 0.0 };
        Self {
            waves,
            phases,
            next: 0,
            flicker_phase,
            high_pass: capture.high_pass_hz.map(|hz| HighPass::new(hz, fs)),
            low_pass: capture.anti_alias_fraction.map(|f| LowPass::new(f * fs, fs)),
            noise: rng.fork(2),
            full_scale: capture.adc_bits.map(|bits| f64::from((1u32 << (bits.clamp(2, 24) - 1)) - 1)),
            capture: capture.clone(),
        }
    }

    /// The capture being rendered (its sources may be changed between calls, as a slider moves).
    pub fn capture_mut(&mut self) -> &mut Capture {
        &mut self.capture
    }

    /// Renders the next `out.len()` samples.
    pub fn fill(&mut self, out: &mut [f32]) {
        let c = &self.capture;
        let fs = c.sample_rate_hz;
        let polarity = if c.inverting { -1.0 } else { 1.0 };
        for y in out.iter_mut() {
            let i = self.next;
            let t1 = (i + 1) as f64 / fs;
            let t_mid = (i as f64 + 0.5) / fs;
            let mut x = 0.0;
            for ((source, wave), (phase0, int0)) in c.sources.iter().zip(&self.waves).zip(&mut self.phases) {
                let beacon = &source.beacon;
                // The "off" level sits below "on" by the swing; the mean level is lost in the AC coupling but
                // matters for clipping of a DC-coupled input, so it is kept.
                let off_fraction = (1.0 - beacon.depth) / beacon.depth.max(1e-9);
                let phase1 = beacon.chip_phase(t1);
                let int1 = wave.on_integral(phase1);
                let level = (int1 - *int0) / (phase1 - *phase0);
                x += source.amplitude.at(t_mid) * (level + off_fraction);
                (*phase0, *int0) = (phase1, int1);
            }
            if let Some(flicker) = c.flicker {
                x += flicker.ac_rms * (1.0 + flicker_wave(t_mid, flicker.frequency_hz, self.flicker_phase));
            }
            let x = self.high_pass.as_mut().map_or(x, |f| f.process(x));
            let x = self.low_pass.as_mut().map_or(x, |f| f.process(x));
            let x = (polarity * x + c.noise_rms * self.noise.gaussian()).clamp(-1.0, 1.0);
            *y = match self.full_scale {
                Some(q) => ((x * q).round() / q) as f32,
                None => x as f32,
            };
            self.next += 1;
        }
    }
}

/// A capture described as the command line describes it: levels relative to the beacon, and any other
/// beacons heard with it at one photodiode (summed, each on its own clock and at its own level).
#[derive(Debug, Clone, PartialEq)]
pub struct AudioScenario {
    pub sample_rate_hz: f64,
    pub seconds: f64,
    pub beacon: Beacon,
    /// Other beacons in the same capture and their on-minus-off swings, dBFS. The noise is set by the
    /// first beacon's chip SNR.
    pub others: Vec<(Beacon, f64)>,
    /// The beacon's on-minus-off swing at the ADC, dB relative to full scale.
    pub level_dbfs: f64,
    /// Chip SNR of the matched filter, dB; `None` for no noise but the ADC's.
    pub snr_db: Option<f64>,
    /// Mains flicker's AC power over the beacon's AC power, dB; `None` for none.
    pub flicker_db: Option<f64>,
    pub flicker_hz: f64,
    pub high_pass_hz: Option<f64>,
    pub inverting: bool,
    pub seed: u64,
    /// The beacon fades by this many dB over the recording, evenly in dB (a receiver walking away); the
    /// noise stays as `snr_db` sets it at the start.
    pub fade_db: f64,
}

impl AudioScenario {
    pub fn new(beacon: Beacon) -> Self {
        Self {
            sample_rate_hz: 48_000.0,
            seconds: 2.0,
            beacon,
            others: Vec::new(),
            level_dbfs: -20.0,
            snr_db: Some(20.0),
            flicker_db: None,
            flicker_hz: 100.0,
            high_pass_hz: Some(10.0),
            inverting: false,
            seed: 1,
            fade_db: 0.0,
        }
    }

    /// The on-minus-off swing, full-scale units.
    pub fn amplitude(&self) -> f64 {
        10f64.powf(self.level_dbfs / 20.0)
    }

    /// White noise RMS a sample for the chip SNR: `sigma = (a / 2) sqrt(Ns / snr)`.
    pub fn noise_rms(&self) -> f64 {
        self.snr_db.map_or(0.0, |snr_db| {
            let samples_per_chip = self.sample_rate_hz / self.beacon.nominal_chip_rate_hz();
            0.5 * self.amplitude() * (samples_per_chip / 10f64.powf(snr_db / 10.0)).sqrt()
        })
    }

    pub fn capture(&self) -> Capture {
        let a = self.amplitude();
        let mut capture = Capture::new(self.sample_rate_hz, self.seconds, self.seed);
        let amplitude = if self.fade_db == 0.0 {
            Envelope::constant(a)
        } else {
            // Even in dB: 200 straight pieces, each within 0.01 dB of the curve for fades up to 60 dB.
            Envelope(
                (0..=200)
                    .map(|k| {
                        let f = f64::from(k) / 200.0;
                        (f * self.seconds, a * 10f64.powf(-self.fade_db * f / 20.0))
                    })
                    .collect(),
            )
        };
        capture.sources.push(Source { beacon: self.beacon.clone(), amplitude });
        for (beacon, level_dbfs) in &self.others {
            let amplitude = Envelope::constant(10f64.powf(level_dbfs / 20.0));
            capture.sources.push(Source { beacon: beacon.clone(), amplitude });
        }
        capture.noise_rms = self.noise_rms();
        capture.flicker = self
            .flicker_db
            .map(|db| Flicker { frequency_hz: self.flicker_hz, ac_rms: 0.5 * a * 10f64.powf(db / 20.0) });
        capture.high_pass_hz = self.high_pass_hz;
        capture.inverting = self.inverting;
        capture
    }

    pub fn render(&self) -> Vec<f32> {
        self.capture().render()
    }
}

/// The conditions of FRAME.md's table that every receiver must survive, alone and combined, for `beacon`:
/// 2 s captures at 20 dB chip SNR, named. (Flicker cases put the beacon at -30 dBFS, so that flicker 20 dB
/// stronger stays inside full scale.)
pub fn frame_md_conditions(beacon: &Beacon) -> Vec<(&'static str, AudioScenario)> {
    let base = || AudioScenario::new(beacon.clone());
    let with_clock = |ppm: f64, drift_ppm: f64| AudioScenario {
        beacon: Beacon { clock_ppm: ppm, drift_ppm, drift_period_s: 1.0, ..beacon.clone() },
        ..base()
    };
    vec![
        ("48 kHz", base()),
        ("44.1 kHz", AudioScenario { sample_rate_hz: 44_100.0, ..base() }),
        ("96 kHz", AudioScenario { sample_rate_hz: 96_000.0, ..base() }),
        ("clock +2 %", with_clock(20_000.0, 0.0)),
        ("clock -2 %", with_clock(-20_000.0, 0.0)),
        ("clock +1.8 % drifting 0.2 %", with_clock(18_000.0, 2_000.0)),
        ("AC coupling 50 Hz", AudioScenario { high_pass_hz: Some(50.0), ..base() }),
        ("AC coupling 5 Hz", AudioScenario { high_pass_hz: Some(5.0), ..base() }),
        ("flicker 100 Hz +20 dB", AudioScenario { flicker_db: Some(20.0), level_dbfs: -30.0, ..base() }),
        (
            "flicker 120 Hz +20 dB",
            AudioScenario { flicker_db: Some(20.0), flicker_hz: 120.0, level_dbfs: -30.0, ..base() },
        ),
        ("-70 dBFS", AudioScenario { level_dbfs: -70.0, ..base() }),
        ("full scale", AudioScenario { level_dbfs: 0.0, ..base() }),
        ("clipped 6 dB over", AudioScenario { level_dbfs: 6.0, ..base() }),
        ("inverting amplifier", AudioScenario { inverting: true, ..base() }),
        (
            "all at once, 44.1 kHz",
            AudioScenario {
                sample_rate_hz: 44_100.0,
                high_pass_hz: Some(50.0),
                flicker_db: Some(20.0),
                level_dbfs: -30.0,
                inverting: true,
                beacon: Beacon { clock_ppm: -19_000.0, drift_ppm: 1_000.0, ..beacon.clone() },
                ..base()
            },
        ),
    ]
}

/// A surveyor walking under ceiling beacons: the receiver's pose along a path, sampled in time, and each
/// beacon's received swing from the Lambertian channel.
#[derive(Debug, Clone, PartialEq)]
pub struct Walk {
    /// Each lamp and what its micro-controller sends.
    pub lamps: Vec<(Led, Beacon)>,
    pub photodiode: Photodiode,
    /// `(t_s, pose)` keys; the receiver moves in straight lines between them.
    pub path: Vec<(f64, Pose)>,
    /// The sound card's full scale, volts at its input (its gain, in effect).
    pub full_scale_v: f64,
    /// Photocurrent of daylight and other lamps on the photodiode, amperes: its shot noise is white.
    pub ambient_photocurrent_a: f64,
}

impl Walk {
    /// The sources of a capture of this walk, their envelopes sampled every `step_s`.
    pub fn sources(&self, duration_s: f64, step_s: f64) -> Vec<Source> {
        let steps = (duration_s / step_s).ceil() as usize + 1;
        self.lamps
            .iter()
            .map(|(led, beacon)| {
                let keys = (0..steps)
                    .map(|i| {
                        let t = i as f64 * step_s;
                        let swing = received_swing_v(led, &self.photodiode, &self.pose_at(t), beacon.depth);
                        (t, swing / self.full_scale_v)
                    })
                    .collect();
                Source { beacon: beacon.clone(), amplitude: Envelope(keys) }
            })
            .collect()
    }

    /// RMS of the ambient light's shot noise a sample, full-scale units, over the sound card's band.
    pub fn shot_noise_rms(&self, sample_rate_hz: f64) -> f64 {
        shot_noise_rms_v(self.ambient_photocurrent_a, sample_rate_hz / 2.0, &self.photodiode) / self.full_scale_v
    }

    /// The receiver's pose at `t_s`, interpolated along the path.
    pub fn pose_at(&self, t_s: f64) -> Pose {
        let keys = &self.path;
        let Some(&(t0, p0)) = keys.first() else {
            return Pose::facing_up([0.0; 3]);
        };
        if t_s <= t0 {
            return p0;
        }
        let i = keys.partition_point(|&(t, _)| t <= t_s);
        if i >= keys.len() {
            return keys[keys.len() - 1].1;
        }
        let ((ta, a), (tb, b)) = (keys[i - 1], keys[i]);
        let u = (t_s - ta) / (tb - ta);
        let lerp = |x: Vec3, y: Vec3| [x[0] + u * (y[0] - x[0]), x[1] + u * (y[1] - x[1]), x[2] + u * (y[2] - x[2])];
        Pose { position_m: lerp(a.position_m, b.position_m), normal: lerp(a.normal, b.normal) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::manchester_frame_chips;

    fn manchester(id: u16) -> Beacon {
        Beacon::new(BeaconId::manchester(id).unwrap())
    }

    #[test]
    fn several_beacons_render_as_the_sum_of_each_alone() {
        let other = Beacon { clock_ppm: 700.0, start_chip: 17.5, ..manchester(0x3c4d) };
        let quiet = |beacon: Beacon, others: Vec<(Beacon, f64)>, level_dbfs: f64| AudioScenario {
            snr_db: None,
            seconds: 0.5,
            level_dbfs,
            others,
            ..AudioScenario::new(beacon)
        };
        let both = quiet(manchester(0x1a2b), vec![(other.clone(), -32.0)], -20.0).render();
        let first = quiet(manchester(0x1a2b), Vec::new(), -20.0).render();
        let second = quiet(other, Vec::new(), -32.0).render();
        // Linear up to the ADC: within two 16-bit steps of rounding.
        let worst =
            both.iter().zip(first.iter().zip(&second)).map(|(s, (a, b))| (s - a - b).abs()).fold(0f32, f32::max);
        assert!(worst <= 2.0 / 32768.0 + 1e-7, "{worst}");
        assert!(second.iter().any(|&x| x.abs() > 0.01), "the second beacon is in it");
    }

    #[test]
    fn clean_capture_holds_the_chips() {
        // 48 kHz at 4000 chips/s: 12 samples a chip; no filters, no noise, no quantization.
        let mut capture = Capture::new(48_000.0, 54.0 / 4000.0, 3);
        capture.sources.push(Source { beacon: manchester(0x1234), amplitude: Envelope::constant(0.5) });
        capture.high_pass_hz = None;
        capture.anti_alias_fraction = None;
        capture.adc_bits = None;
        let x = capture.render();
        assert_eq!(x.len(), 648);
        let chips = manchester_frame_chips(0x1234);
        for (k, &chip) in chips.iter().enumerate() {
            for s in &x[k * 12..(k + 1) * 12] {
                assert!((f64::from(*s) - 0.5 * f64::from(chip)).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn fractional_chips_are_area_sampled() {
        // 44.1 kHz: 11.025 samples a chip. The mean of every sample is the on-fraction of its interval.
        let mut capture = Capture::new(44_100.0, 0.01, 3);
        capture.sources.push(Source { beacon: manchester(0xbeef), amplitude: Envelope::constant(1.0) });
        capture.high_pass_hz = None;
        capture.anti_alias_fraction = None;
        capture.adc_bits = None;
        let x = capture.render();
        let total: f64 = x.iter().map(|&s| f64::from(s)).sum::<f64>() / 44_100.0;
        let wave = ChipWave::new(&manchester_frame_chips(0xbeef));
        let expected = wave.on_integral(4000.0 * 0.01) / 4000.0;
        assert!((total - expected).abs() < 1e-6, "{total} vs {expected}");
    }

    #[test]
    fn noise_matches_the_chip_snr() {
        let mut s = AudioScenario::new(manchester(0x1234));
        s.snr_db = Some(10.0);
        // (a/2)^2 * 12 / sigma^2 = 10 -> sigma = 0.05 * sqrt(1.2)
        assert!((s.noise_rms() - 0.05 * 1.2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn clock_error_and_drift_move_the_frames() {
        let mut b = manchester(0x1234);
        b.clock_ppm = 20_000.0;
        let frames = b.frame_start_times(1.0);
        let expected = (4080.0 / 54.0) as usize;
        assert!((frames.len() as i64 - expected as i64).abs() <= 1);
        b.drift_ppm = 2000.0;
        b.drift_period_s = 0.5;
        for t in [0.1, 0.37, 0.9] {
            assert!((b.chip_phase(b.time_of_phase(1000.0 * t)) - 1000.0 * t).abs() < 1e-9);
        }
    }

    #[test]
    fn a_renderer_streams_what_render_returns() {
        let mut s = AudioScenario::new(manchester(0x1234));
        s.seconds = 0.1;
        s.flicker_db = Some(10.0);
        s.beacon.drift_ppm = 3000.0;
        let whole = s.render();
        let mut renderer = s.capture().renderer();
        let mut streamed = vec![0.0f32; whole.len()];
        for chunk in streamed.chunks_mut(333) {
            renderer.fill(chunk);
        }
        assert_eq!(streamed, whole);
    }

    #[test]
    fn same_seed_same_capture() {
        let mut s = AudioScenario::new(manchester(0x1234));
        s.seconds = 0.05;
        s.flicker_db = Some(20.0);
        assert_eq!(s.render(), s.render());
        let other = AudioScenario { seed: 2, ..s.clone() };
        assert_ne!(s.render(), other.render());
    }

    #[test]
    fn a_walk_passes_under_each_lamp() {
        let walk = Walk {
            lamps: vec![
                (Led::ceiling([0.0, 0.0, 3.0]), manchester(0x0101)),
                (Led::ceiling([4.0, 0.0, 3.0]), manchester(0x0202)),
            ],
            photodiode: Photodiode::default(),
            path: vec![(0.0, Pose::facing_up([0.0, 0.0, 1.0])), (4.0, Pose::facing_up([4.0, 0.0, 1.0]))],
            full_scale_v: 1.0,
            ambient_photocurrent_a: 10e-6,
        };
        // 10 uA of daylight: sqrt(2 q I B) = 0.277 nA over 24 kHz, 0.277 mV after 1e6 V/A.
        assert!((walk.shot_noise_rms(48_000.0) - 2.773e-4).abs() < 1e-6);
        let sources = walk.sources(4.0, 0.01);
        let (a, b) = (&sources[0].amplitude, &sources[1].amplitude);
        assert!(a.at(0.0) > 10.0 * b.at(0.0));
        assert!(b.at(4.0) > 10.0 * a.at(4.0));
        assert!((a.at(2.0) - b.at(2.0)).abs() < 1e-9);
    }
}
