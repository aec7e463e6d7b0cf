//! A window held still for the debugger, and what the decoders make of it. The analysis (the frames laid
//! over their chips, the paper decoder's score, the spectrum) and the chip-rate guess are the slow parts:
//! they run as jobs, and the window is drawn frozen before they are done.

use std::sync::Arc;

use lumisurvey_core::audio::{
    DecoderConfig, FrameMark, PaperDecoder, PaperTrace, Spectrum, frame_marks, guess_chip_rate_hz, spectrum,
};
use lumisurvey_core::frame::Mode;

use crate::gui::jobs::Cancel;
use crate::gui::session::data::Window;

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
        Self { window: Arc::new(window), mode, analysis: None, guessed_chip_rate_hz: None, guessing: false }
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
            text.push_str(&format!("{:.6}\t{}\t{verdict}\t{}\n", f.start_sample / fs, f.id, f.bits_text()));
        }
        text
    }
}

impl Analysis {
    /// Analyses `window` as `decoder` would decode it; `None` if cancelled on the way.
    pub fn of(window: &Window, decoder: &DecoderConfig, cancel: &Cancel) -> Option<Self> {
        let fs = window.sample_rate_hz;
        let config = DecoderConfig { sample_rate_hz: fs, ..*decoder }.check();
        let tone_frame = config.as_ref().map_or(0.0, |c| c.frame_duration_s() * fs);
        let frames = frame_marks(&window.chips, &window.detections, fs, decoder.pattern_bits, tone_frame);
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
