//! A window held still for the debugger, and what the decoders make of it. The analysis (the frames laid
//! over their chips, the paper decoder's score, the spectrum) and the chip-rate guess are the slow parts:
//! they run as jobs, and the window is drawn frozen before they are done.

use std::sync::Arc;

use lumisurvey_core::audio::{
    DecoderConfig, FrameMark, MAX_CHIP_RATES, ManchesterDecoder, PaperDecoder, PaperTrace, Spectrum, find_chip_rates,
    frame_marks, guess_chip_rate_hz, missed_manchester_frames, spectrum,
};
use lumisurvey_core::frame::{BeaconId, Mode};

use crate::gui::jobs::Cancel;
use crate::gui::session::data::Window;
use crate::gui::widgets::waveform::navigation::nice_ceil;

/// A window held still.
#[derive(Debug, Clone)]
pub struct Frozen {
    /// Shared with the jobs that work on it.
    pub window: Arc<Window>,
    pub mode: Mode,
    /// `None` until the analysis job is done.
    pub analysis: Option<Analysis>,
    /// "Guess chip rate": `None` until a guess came, then the rates found, strongest first (none: empty).
    pub guessed_chip_rates_hz: Option<Vec<f64>>,
    /// A guess is being made.
    pub guessing: bool,
    /// The highest absolute sample, for the amplitude range.
    peak: f64,
}

/// What the decoders make of a frozen window.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub frames: Vec<FrameMark>,
    /// The paper decoder's Eq. 2 score over start points (not for `tone`).
    pub paper: Option<PaperTrace>,
    pub spectrum: Spectrum,
    /// Manchester with a beacon found: what is left once the beacons found are cancelled.
    pub residual: Option<Residual>,
}

/// The window's samples less the Manchester beacons the decoder cancelled, re-decoded from the window's
/// start: until the decoder locks on the first, the samples themselves.
#[derive(Debug, Clone)]
pub struct Residual {
    /// The residual as a window of its own (no chips or frames), sample for sample with the frozen one.
    pub window: Window,
    /// The beacons cancelled by the window's end, strongest first.
    pub cancelled: Vec<BeaconId>,
}

impl Residual {
    /// The window re-decoded with `decoder`'s chip rates and cancellations, less every beacon cancelled at
    /// every rate; `None` where the window has no good Manchester frame or the decoder cancels nothing.
    fn of(window: &Window, decoder: &DecoderConfig) -> Option<Self> {
        let heard = window.detections.iter().any(|d| d.crc_ok && matches!(d.id, BeaconId::Manchester(_)));
        if !heard || decoder.cancellations == 0 || window.samples.is_empty() {
            return None;
        }
        let fs = window.sample_rate_hz;
        let more = decoder.more_chip_rates.as_slice();
        let mut d = ManchesterDecoder::with_rates(fs, decoder.chip_rate_hz, more, decoder.cancellations);
        let (mut detections, mut samples) = (Vec::new(), Vec::with_capacity(window.samples.len()));
        // Less every beacon cancelled at every chip rate.
        d.push_residual_of_all(&window.samples, &mut detections, &mut samples);
        // The residual trails the input by the chip or two the stages have not read yet.
        samples.resize(window.samples.len(), 0.0);
        let cancelled = d.cancelled().collect();
        let window = Window { sample_rate_hz: fs, first_sample: window.first_sample, samples, ..Window::default() };
        Some(Self { window, cancelled })
    }

    /// The residual plot's label: `residual: less 0x1a2b, 0x3c4d`.
    pub fn label(&self) -> String {
        if self.cancelled.is_empty() {
            return "residual: nothing cancelled".to_owned();
        }
        let ids: Vec<String> = self.cancelled.iter().map(BeaconId::to_string).collect();
        format!("residual: less {}", ids.join(", "))
    }
}

impl Frozen {
    pub fn new(window: Window, mode: Mode) -> Self {
        let peak = f64::from(window.samples.iter().fold(0f32, |m, &x| m.max(x.abs())));
        Self { window: Arc::new(window), mode, analysis: None, guessed_chip_rates_hz: None, guessing: false, peak }
    }

    /// The amplitude range (half of it) that holds the whole window: steady however it is zoomed.
    pub fn auto_half(&self) -> f64 {
        nice_ceil(1.1 * self.peak.max(1e-4))
    }

    /// The frames found, once analysed.
    pub fn frames(&self) -> &[FrameMark] {
        self.analysis.as_ref().map_or(&[], |a| &a.frames)
    }

    /// The frames' bits as text: one line a frame, its start time, ID, CRC verdict and bits.
    pub fn bits_text(&self) -> String {
        let fs = self.window.sample_rate_hz;
        let mut text = String::from("# start_s\tid\tcrc\tbits\n");
        for f in self.frames() {
            let verdict = if f.crc_ok { "ok" } else { "bad" };
            text.push_str(&format!("{:.6}\t{}\t{verdict}\t{}\n", f.start_sample / fs, f.id_text(), f.bits_text()));
        }
        text
    }
}

impl Analysis {
    /// Analyses `window` as `decoder` would decode it; `None` if cancelled on the way. The frames are those
    /// wholly inside the window: the decoder's, and in Manchester mode the ones it missed in a beacon's run
    /// (CRC bad), in time order.
    pub fn of(window: &Window, decoder: &DecoderConfig, cancel: &Cancel) -> Option<Self> {
        let fs = window.sample_rate_hz;
        let config = DecoderConfig { sample_rate_hz: fs, ..*decoder }.check();
        let tone_frame = config.as_ref().map_or(0.0, |c| c.frame_duration_s() * fs);
        let mut frames = frame_marks(&window.chips, &window.detections, fs, decoder.pattern_bits, tone_frame);
        if decoder.mode == Mode::Manchester {
            frames.extend(missed_manchester_frames(&window.chips, &frames));
        }
        let (first, end) = (window.first_sample as f64, (window.first_sample + window.samples.len() as u64) as f64);
        frames.retain(|f| f.start_sample >= first - 0.5 && f.end_sample <= end + 0.5);
        frames.sort_by(|a, b| a.start_sample.total_cmp(&b.start_sample));
        if cancel.is_cancelled() {
            return None;
        }
        let paper = config.ok().and_then(|c| PaperDecoder::new(&c).ok()).map(|p| p.trace(&window.samples));
        if cancel.is_cancelled() {
            return None;
        }
        let spectrum = spectrum(&window.samples, fs);
        if cancel.is_cancelled() {
            return None;
        }
        let residual = (decoder.mode == Mode::Manchester).then(|| Residual::of(window, decoder)).flatten();
        Some(Self { frames, paper, spectrum, residual })
    }
}

/// The chip rates in `window`: for `manchester`, every rate whose beacons decode there, strongest first,
/// each found in what cancelling up to `cancellations` beacons at the rates before leaves; for the other
/// chip mode, the one that stands out in its edges, if one does.
pub fn guess_chip_rates(window: &Window, mode: Mode, cancellations: usize) -> Vec<f64> {
    let (x, fs) = (&window.samples, window.sample_rate_hz);
    match mode {
        Mode::Manchester => find_chip_rates(x, fs, cancellations, MAX_CHIP_RATES).iter().map(|l| l.rate_hz).collect(),
        _ => guess_chip_rate_hz(x, fs).into_iter().collect(),
    }
}

#[cfg(test)]
mod tests {
    use lumisurvey_core::audio::RobustDecoder;
    use lumisurvey_core::sim::{AudioScenario, Beacon};

    use super::*;

    #[test]
    fn the_residual_is_the_window_less_the_beacons_cancelled() {
        // 0x3c4d 10 dB under 0x1a2b, clocks 3 % apart: once both are cancelled, what is left is the noise and
        // what the cancelling missed, where it has settled.
        let lamp = |id: &str, clock_ppm: f64, start_chip: f64| Beacon {
            clock_ppm,
            start_chip,
            ..Beacon::new(id.parse().unwrap())
        };
        let s = AudioScenario {
            seconds: 1.0,
            level_dbfs: -30.0,
            snr_db: Some(25.0),
            others: vec![(lamp("0x1a2b", 15_000.0, 7.3), -20.0)],
            seed: 3,
            ..AudioScenario::new(lamp("0x3c4d", -15_000.0, 31.7))
        };
        let samples = s.render();
        let decoder = DecoderConfig::new(48_000.0);
        let (mut detections, mut chips) = (Vec::new(), Vec::new());
        RobustDecoder::new(&decoder.check().unwrap()).push_traced(&samples, &mut detections, &mut chips);
        let window = Window { sample_rate_hz: 48_000.0, first_sample: 0, samples, chips, detections };
        let analysis = Analysis::of(&window, &decoder, &Cancel::default()).unwrap();
        let residual = analysis.residual.expect("two beacons heard, one cancelled");
        // Both heard, so both cancelled by the end; the label names them.
        assert_eq!(residual.label(), "residual: less 0x1a2b, 0x3c4d");
        assert_eq!(residual.window.samples.len(), window.samples.len());
        let rms = |x: &[f32]| (x.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
        let (from, to) = (24_000, 47_000);
        let ratio = rms(&residual.window.samples[from..to]) / rms(&window.samples[from..to]);
        assert!(ratio < 0.2, "residual RMS {ratio:.3} of the samples'");
    }

    #[test]
    fn a_window_of_beacons_at_two_chip_rates_gives_both_rates_strongest_first() {
        // 0x3c4d at 2000 chips/s 10 dB under 0x1a2b at 4000, in a 2 s window: both rates within 0.2 %.
        let lamp = |id: &str, rate: f64, clock_ppm: f64| Beacon {
            chip_rate_hz: rate,
            clock_ppm,
            ..Beacon::new(id.parse().unwrap())
        };
        let (fast, slow) = (lamp("0x1a2b", 4000.0, 6_000.0), lamp("0x3c4d", 2000.0, -11_000.0));
        let truth = [fast.true_chip_rate_hz(), slow.true_chip_rate_hz()];
        let s = AudioScenario {
            seconds: 2.0,
            level_dbfs: -30.0,
            snr_db: Some(13.0),
            others: vec![(fast, -20.0)],
            ..AudioScenario::new(slow)
        };
        let samples = s.render();
        let window = Window { sample_rate_hz: 48_000.0, first_sample: 0, samples, chips: vec![], detections: vec![] };
        let rates = guess_chip_rates(&window, Mode::Manchester, 4);
        assert_eq!(rates.len(), 2, "{rates:?}");
        for (r, t) in rates.iter().zip(truth) {
            assert!((r / t - 1.0).abs() < 2e-3, "{rates:?} for {truth:?}");
        }
        assert_eq!(guess_chip_rates(&window, Mode::NrzPattern, 4).len(), 1, "one guess in the other chip mode");
        // Told both rates, the residual is the window less both beacons, each cancelled at its own rate.
        let config = DecoderConfig {
            more_chip_rates: lumisurvey_core::audio::MoreChipRates::new(&[2000.0]).unwrap(),
            ..DecoderConfig::new(48_000.0)
        };
        let (mut detections, mut chips) = (Vec::new(), Vec::new());
        RobustDecoder::new(&config.check().unwrap()).push_traced(&window.samples, &mut detections, &mut chips);
        let window = Window { chips, detections, ..window };
        let residual = Analysis::of(&window, &config, &Cancel::default()).unwrap().residual.expect("a residual");
        assert_eq!(residual.label(), "residual: less 0x1a2b, 0x3c4d");
        let rms = |x: &[f32]| (x.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / x.len() as f64).sqrt();
        let (from, to) = (48_000, 95_000);
        let ratio = rms(&residual.window.samples[from..to]) / rms(&window.samples[from..to]);
        // Measured: 0.33 (the noise: the weaker's chip SNR is 13 dB); less the faster alone, 0.44.
        assert!(ratio < 0.38, "residual RMS {ratio:.3} of the samples'");
    }
}
