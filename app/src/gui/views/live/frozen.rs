//! A window held still for the debugger, and what the decoders make of it. The analysis (the frames laid
//! over their chips, the paper decoder's score, the spectrum) and the chip-rate guess are the slow parts:
//! they run as jobs, and the window is drawn frozen before they are done.

use std::sync::Arc;

use lumisurvey_core::audio::{
    DecoderConfig, FrameMark, PaperDecoder, PaperTrace, Spectrum, frame_marks, guess_chip_rate_hz,
    missed_manchester_frames, spectrum,
};
use lumisurvey_core::frame::Mode;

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
    /// "Guess chip rate": `None` until a guess came, then the guess or nothing found.
    pub guessed_chip_rate_hz: Option<Option<f64>>,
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
}

impl Frozen {
    pub fn new(window: Window, mode: Mode) -> Self {
        let peak = f64::from(window.samples.iter().fold(0f32, |m, &x| m.max(x.abs())));
        Self { window: Arc::new(window), mode, analysis: None, guessed_chip_rate_hz: None, guessing: false, peak }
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
        Some(Self { frames, paper, spectrum })
    }
}

/// The chip rate that stands out in `window`'s edges, if one does.
pub fn guess_chip_rate(window: &Window) -> Option<f64> {
    guess_chip_rate_hz(&window.samples, window.sample_rate_hz)
}
