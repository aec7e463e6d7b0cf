//! The photodiode-through-microphone receiver: WAV files, the paper's decoder (the baseline every figure
//! compares to), and the production streaming decoder of all three modes of `FRAME.md`.
//!
//! ```
//! use lumisurvey_core::audio::{DecoderConfig, RobustDecoder};
//! use lumisurvey_core::frame::BeaconId;
//! use lumisurvey_core::sim::{AudioScenario, Beacon};
//!
//! let signal = AudioScenario::new(Beacon::new("0x1234".parse().unwrap())).render();
//! let config = DecoderConfig::new(48_000.0).check().unwrap();
//! let report = RobustDecoder::new(&config).decode(&signal);
//! assert_eq!(report.beacons[0].id, BeaconId::Manchester(0x1234));
//! ```

mod cancel;
mod chips;
mod flicker;
mod manchester;
mod nrz;
mod paper;
mod rates;
mod report;
mod spectrum;
mod tone;
mod trace;
pub mod wav;

pub use manchester::{DEFAULT_CANCELLATIONS, MAX_CANCELLATIONS, ManchesterDecoder, q_function};
pub use nrz::NrzDecoder;
pub use paper::{PaperDecoder, PaperTrace};
pub use rates::find_chip_rates;
pub use report::{BeaconSummary, Detection, Report, amplitude_dbfs, summarize, summarize_with};
pub use spectrum::{ChipRateLine, Spectrum, chip_rate_lines, guess_chip_rate_hz, spectrum};
pub use tone::ToneDecoder;
pub use trace::{BitMark, ChipMark, FrameMark, frame_marks, missed_manchester_frames};

use crate::frame::{CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, MANCHESTER_FRAME_CHIPS, Mode};
use crate::text::Compact;

/// Sample rates the decoders take, hertz: every sound card's, with room to spare. The bound keeps a buffer
/// sized from a rate (the tone decoder's FFT, a chip's samples) small whatever a file's header claims.
pub const SAMPLE_RATE_LIMITS_HZ: (f64, f64) = (1000.0, 768_000.0);
/// Chip rates the chip decoders attempt, chips a second (FRAME.md allows 1000 to 8000; a beacon outside that
/// is still decoded, within these): at most 7680 samples a chip, at most half the sample rate.
pub const CHIP_RATE_LIMITS_HZ: (f64, f64) = (100.0, 100_000.0);

/// Errors of decoder configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("sample rate {} Hz is outside {} to {} Hz", Compact(*.0), SAMPLE_RATE_LIMITS_HZ.0, SAMPLE_RATE_LIMITS_HZ.1)]
    SampleRate(f64),
    #[error(
        "chip rate {} chips/s is impossible at {} Hz: it must be from {} to {} chips/s and at most half the sample rate",
        Compact(*chip_rate_hz), Compact(*sample_rate_hz), CHIP_RATE_LIMITS_HZ.0, CHIP_RATE_LIMITS_HZ.1
    )]
    ChipRate { chip_rate_hz: f64, sample_rate_hz: f64 },
    #[error("pattern length {0} is not a multiple of 4 from 8 to 64")]
    PatternBits(usize),
    #[error("{0} cancellations asked for; the decoder cancels at most {MAX_CANCELLATIONS} beacons")]
    Cancellations(usize),
    #[error("several chip rates are decoded only in manchester mode")]
    SeveralRates,
    #[error("chip rates {} and {} are one rate to the decoder (its clock pulls in from 3 %)", Compact(*.0), Compact(*.1))]
    SameRate(f64, f64),
}

/// Chip rates decoded at once, at most.
pub const MAX_CHIP_RATES: usize = 4;
/// Chip rates this close, as a share of the lower, are one to a decoder: its clock pulls in from 3.5 %.
pub const SAME_RATE_SHARE: f64 = 0.03;

/// Two of `rates` within [`SAME_RATE_SHARE`] of each other, if any: one decoder's clock hears both, and a
/// second decoder at the other would only read what the first leaves of the same beacons.
pub fn close_chip_rates(rates: &[f64]) -> Option<(f64, f64)> {
    rates.iter().enumerate().find_map(|(i, &a)| {
        rates[i + 1..].iter().find(|&&b| (a - b).abs() <= SAME_RATE_SHARE * a.min(b)).map(|&b| (a, b))
    })
}

/// The chip rates after the first that a `manchester` decoder also hears (at most [`MAX_CHIP_RATES`] in all),
/// in the order they are decoded: each from what the ones before leave once their beacons are cancelled.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MoreChipRates {
    rates_hz: [f64; MAX_CHIP_RATES - 1],
    len: usize,
}

impl MoreChipRates {
    /// The rates, at most `MAX_CHIP_RATES - 1` of them; `None` if there are more.
    pub fn new(rates_hz: &[f64]) -> Option<Self> {
        let mut more = Self::default();
        if rates_hz.len() > more.rates_hz.len() {
            return None;
        }
        more.rates_hz[..rates_hz.len()].copy_from_slice(rates_hz);
        more.len = rates_hz.len();
        Some(more)
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.rates_hz[..self.len]
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// What the decoder is told about the beacons and the sound card.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecoderConfig {
    pub sample_rate_hz: f64,
    pub mode: Mode,
    /// Nominal chip rate of `manchester` and `nrz-pattern` beacons; the real one may differ by a few percent.
    pub chip_rate_hz: f64,
    /// Pattern length of `nrz-pattern` beacons, bits.
    pub pattern_bits: usize,
    /// The amplifier inverts (more light, lower sample); `manchester` finds out by itself from the sync.
    pub inverted: bool,
    /// `manchester`: how many beacons to cancel, each to hear the ones under it on one photodiode (0 hears
    /// only the strongest of beacons at one chip rate).
    pub cancellations: usize,
    /// `manchester`: also hear tone beacons, on what is left once the Manchester beacons are cancelled (a
    /// capture that mixes both kinds). Their summaries' spans end a Manchester frame after their last block.
    pub tones: bool,
    /// `manchester`: beacons at these chip rates too, each rate on its own clocks, decoded in turn from what
    /// the rates before leave (so list the strongest rate first; [`find_chip_rates`] gives that order).
    pub more_chip_rates: MoreChipRates,
}

impl DecoderConfig {
    pub fn new(sample_rate_hz: f64) -> Self {
        Self {
            sample_rate_hz,
            mode: Mode::Manchester,
            chip_rate_hz: DEFAULT_CHIP_RATE_HZ,
            pattern_bits: DEFAULT_PATTERN_BITS,
            inverted: false,
            cancellations: DEFAULT_CANCELLATIONS,
            tones: false,
            more_chip_rates: MoreChipRates::default(),
        }
    }

    /// Every chip rate decoded, the first one first.
    pub fn chip_rates_hz(&self) -> impl Iterator<Item = f64> + '_ {
        std::iter::once(self.chip_rate_hz).chain(self.more_chip_rates.as_slice().iter().copied())
    }

    /// Checks the configuration once, into the form the decoders take.
    pub fn check(self) -> Result<ValidConfig, DecodeError> {
        if !(SAMPLE_RATE_LIMITS_HZ.0..=SAMPLE_RATE_LIMITS_HZ.1).contains(&self.sample_rate_hz) {
            return Err(DecodeError::SampleRate(self.sample_rate_hz));
        }
        if !self.more_chip_rates.is_empty() && self.mode != Mode::Manchester {
            return Err(DecodeError::SeveralRates);
        }
        let rates: Vec<f64> = self.chip_rates_hz().collect();
        if let Some((a, b)) = close_chip_rates(&rates) {
            return Err(DecodeError::SameRate(a, b));
        }
        for chip_rate_hz in self.chip_rates_hz() {
            let chip_ok = (CHIP_RATE_LIMITS_HZ.0..=CHIP_RATE_LIMITS_HZ.1).contains(&chip_rate_hz);
            if self.mode != Mode::Tone && !(chip_ok && chip_rate_hz <= 0.5 * self.sample_rate_hz) {
                return Err(DecodeError::ChipRate { chip_rate_hz, sample_rate_hz: self.sample_rate_hz });
            }
        }
        if self.cancellations > MAX_CANCELLATIONS {
            return Err(DecodeError::Cancellations(self.cancellations));
        }
        if self.mode == Mode::NrzPattern && (!(8..=64).contains(&self.pattern_bits) || self.pattern_bits % 4 != 0) {
            return Err(DecodeError::PatternBits(self.pattern_bits));
        }
        Ok(ValidConfig(self))
    }
}

/// A [`DecoderConfig`] that passed [`DecoderConfig::check`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidConfig(DecoderConfig);

impl ValidConfig {
    pub fn get(&self) -> &DecoderConfig {
        &self.0
    }

    /// Whether every chip rate lies in FRAME.md's allowed range (decoding outside it is still attempted).
    pub fn chip_rate_in_range(&self) -> bool {
        self.0.chip_rates_hz().all(|r| (CHIP_RATE_RANGE_HZ.0..=CHIP_RATE_RANGE_HZ.1).contains(&r))
    }

    /// The duration of one frame as the detections count it: a Manchester frame, a pattern period, or a
    /// tone's analysis hop.
    pub fn frame_duration_s(&self) -> f64 {
        let c = &self.0;
        match c.mode {
            Mode::Manchester => MANCHESTER_FRAME_CHIPS as f64 / c.chip_rate_hz,
            Mode::NrzPattern => c.pattern_bits as f64 / c.chip_rate_hz,
            Mode::Tone => tone::hop_samples(c.sample_rate_hz) as f64 / c.sample_rate_hz,
        }
    }
}

/// The production decoder of any mode: streaming, `push(&[f32])` with any chunking gives the same
/// detections as one call on the whole signal.
// A Manchester decoder holds its stages inline (a few kilobytes): made once per stream, it is not moved often
// enough to box.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum RobustDecoder {
    Manchester(ManchesterDecoder),
    NrzPattern(NrzDecoder),
    Tone(ToneDecoder),
}

impl RobustDecoder {
    pub fn new(config: &ValidConfig) -> Self {
        let c = config.get();
        match c.mode {
            Mode::Manchester => Self::Manchester(
                ManchesterDecoder::with_rates(
                    c.sample_rate_hz,
                    c.chip_rate_hz,
                    c.more_chip_rates.as_slice(),
                    c.cancellations,
                )
                .hearing_tones(c.tones),
            ),
            Mode::NrzPattern => {
                Self::NrzPattern(NrzDecoder::new(c.sample_rate_hz, c.chip_rate_hz, c.pattern_bits, c.inverted))
            }
            Mode::Tone => Self::Tone(ToneDecoder::new(c.sample_rate_hz, c.inverted)),
        }
    }

    /// Decodes more samples; new detections are appended to `out`.
    pub fn push(&mut self, samples: &[f32], out: &mut Vec<Detection>) {
        match self {
            Self::Manchester(d) => d.push(samples, out),
            Self::NrzPattern(d) => d.push(samples, out),
            Self::Tone(d) => d.push(samples, out),
        }
    }

    /// As [`Self::push`], also appending every chip the chip clock read to `chips` (`tone` has none).
    pub fn push_traced(&mut self, samples: &[f32], out: &mut Vec<Detection>, chips: &mut Vec<ChipMark>) {
        match self {
            Self::Manchester(d) => d.push_traced(samples, out, chips),
            Self::NrzPattern(d) => d.push_traced(samples, out, chips),
            Self::Tone(d) => d.push(samples, out),
        }
    }

    pub fn reset(&mut self) {
        match self {
            Self::Manchester(d) => d.reset(),
            Self::NrzPattern(d) => d.reset(),
            Self::Tone(d) => d.reset(),
        }
    }

    /// The chip rate measured so far, for the modes that have chips.
    pub fn chip_rate_hz(&self) -> Option<f64> {
        match self {
            Self::Manchester(d) => d.chip_rate_hz(),
            Self::NrzPattern(d) => d.chip_rate_hz(),
            Self::Tone(_) => None,
        }
    }

    /// Decodes a whole capture at once.
    pub fn decode(mut self, samples: &[f32]) -> Report {
        let mut detections = Vec::new();
        self.push(samples, &mut detections);
        self.report(samples.len(), detections)
    }

    /// Decodes what `reader` holds a block of 65,536 samples at a time (memory stays small however long the
    /// file), appending to `out` and calling `progress` with the samples read so far; returns how many there
    /// were.
    pub fn push_reader<R: std::io::Read + std::io::Seek>(
        &mut self,
        reader: &mut wav::WavReader<R>,
        out: &mut Vec<Detection>,
        progress: &dyn Fn(u64),
    ) -> Result<usize, wav::WavError> {
        let (mut block, mut samples) = (Vec::with_capacity(READER_BLOCK), 0);
        loop {
            block.clear();
            let n = reader.read_into(&mut block, READER_BLOCK)?;
            if n == 0 {
                return Ok(samples);
            }
            samples += n;
            self.push(&block, out);
            progress(samples as u64);
        }
    }

    /// The report of a stream of `samples` samples that gave `detections`.
    pub fn report(&self, samples: usize, detections: Vec<Detection>) -> Report {
        let mut report = build_report(&self.config(), samples, "robust", self.chip_rate_hz(), detections);
        if let Self::Manchester(d) = self {
            let nominal = self.config().get().chip_rates_hz().collect::<Vec<_>>();
            report.chip_rates_hz = d.chip_rates_hz().zip(nominal).map(|(m, n)| m.unwrap_or(n)).collect();
        }
        report
    }

    fn config(&self) -> ValidConfig {
        match self {
            Self::Manchester(d) => d.config(),
            Self::NrzPattern(d) => d.config(),
            Self::Tone(d) => d.config(),
        }
    }
}

/// Samples [`RobustDecoder::push_reader`] reads and decodes at a time.
const READER_BLOCK: usize = 1 << 16;

/// A report from detections, which it puts in the order of their frames' starts (the stages of a cancelling
/// decoder read one behind another, so a weaker beacon's frame may come after a later one of the stronger,
/// by how the samples were chunked).
pub fn build_report(
    config: &ValidConfig,
    samples: usize,
    decoder: &'static str,
    measured_chip_rate_hz: Option<f64>,
    mut detections: Vec<Detection>,
) -> Report {
    detections.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let c = config.get();
    let chip_rate_hz = measured_chip_rate_hz.unwrap_or(c.chip_rate_hz);
    // With several rates, a beacon's frame lasts by its own.
    let beacons = if c.more_chip_rates.is_empty() {
        summarize(&detections, config.frame_duration_s())
    } else {
        summarize_with(&detections, |rate| MANCHESTER_FRAME_CHIPS as f64 / rate.max(1e-9))
    };
    Report {
        sample_rate_hz: c.sample_rate_hz,
        samples,
        decoder,
        mode: c.mode,
        chip_rate_hz,
        chip_rates_hz: std::iter::once(chip_rate_hz).chain(c.more_chip_rates.as_slice().iter().copied()).collect(),
        beacons,
        detections,
    }
}

#[cfg(test)]
mod tests;
