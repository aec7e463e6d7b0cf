//! The rolling-shutter photo decoder: the paper's Table I with every intermediate kept.
//!
//! A phone's CMOS sensor exposes its rows one after another, `Tr` (the row time) apart, each for the
//! exposure time `E`. A lamp blinking at kHz therefore paints bright and dark stripes across the rows: a
//! chip of `Tc = 1 / Fc` seconds is `Tc / Tr` rows wide (the stripe width), and each row averages the light
//! over `E`, which smears the stripes over `E / Tr` rows. Phones store portrait and landscape photos alike
//! with no EXIF orientation to tell, so the stripes run along the image's rows or its columns, found per lamp.
//!
//! Two decoders share the steps:
//! - [`decode_paper`], the paper's version exactly, as a baseline: the whole image's row means, blurred and
//!   normalized, the envelopes of the local extrema, the `alpha` threshold, a whole number of rows a chip
//!   and the start point of its equation 2.
//! - [`decode`], the production version: one pass over the pixels ([`reduce::Strips`]); the lit regions
//!   ([`regions`]), each decoded on its own along its own stripe axis, from the lit blocks only; a fractional
//!   stripe width refined within the beacon's clock tolerance, or estimated from the stripes when no row
//!   time is known; each chip read at its centre; Manchester frames found by sync, Manchester pairs and CRC,
//!   patterns by FRAME.md's repetition check, tones by the period of their stripes.
//!
//! [`photo`] reads files (size limits, EXIF) and [`profiles`] maps a camera to its row time. [`pose`] places
//! the camera from three or more lamps it names. [`images`]
//! draws the intermediates as images for the window and `decode-image --debug-dir`.

mod assemble;
mod chips;
mod curve;
pub mod images;
mod paper;
pub mod photo;
pub mod pose;
pub mod profiles;
mod reduce;
mod regions;
#[cfg(test)]
mod tests;

pub use assemble::{Assembled, assemble};
pub use chips::{StripeTrace, WIDTH_SEARCH, estimate_width, find_manchester, find_pattern, paper_chips, tone_period};
pub use curve::{CurveTrace, EXTREMUM_DELTA, envelope, extrema, gaussian_blur, normalize};
pub use paper::decode_paper;
pub use reduce::Strips;
pub use regions::{MAX_REGIONS, Rect, Region};

use image::GrayImage;
use serde::Serialize;

use crate::frame::{
    BeaconId, CHIP_RATE_RANGE_HZ, DEFAULT_CHIP_RATE_HZ, DEFAULT_PATTERN_BITS, MANCHESTER_FRAME_CHIPS, Mode,
    TONE_RANGE_HZ,
};

/// The paper's trade-off between the envelopes (its footnote 2: "chosen as 0.7 empirically, considering
/// the spreading tendency of the bright stripes").
pub const DEFAULT_ALPHA: f64 = 0.7;
/// A tone needs at least this many periods in a photo (FRAME.md).
pub const MIN_TONE_PERIODS: usize = 4;
/// A tone is named after the nearest of the known tones within this share of its frequency (FRAME.md).
pub const TONE_SNAP: f64 = 0.03;
/// The longest exposure taken, seconds: EXIF's longest that [`photo::read_exif`] reads. (Stripes are gone
/// long before: an exposure of many chips averages them away, and the region then finds no beacon.)
pub const MAX_EXPOSURE_S: f64 = 60.0;
/// The least correlation between the halves of a region for its pattern to be stripes.
const MIN_COHERENCE: f64 = 0.5;
/// The dark gap inside a lamp that region finding fills when no stripe width is known, pixels (a 1000 Hz
/// tone at 10 us a row has dark stripes of 50 rows).
const DEFAULT_GAP_PX: usize = 64;

/// Errors of the camera decoder: unreadable or unreasonable photos, and settings out of range.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    #[error("cannot read {path}: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path} is not a photo this tool reads (PNG or JPEG): {reason}")]
    Format { path: String, reason: String },
    #[error("{path} is {width} x {height} pixels, above the {max} megapixels this tool decodes")]
    TooLarge { path: String, width: u64, height: u64, max: u64 },
    #[error("{path} holds no pixels")]
    Empty { path: String },
    #[error("{0}")]
    Config(String),
}

/// Which way the stripes change: along the image's rows (a landscape photo of a sensor read top to bottom)
/// or along its columns (the same sensor stored portrait).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StripeAxis {
    Rows,
    Columns,
}

impl StripeAxis {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Rows => "rows",
            Self::Columns => "columns",
        }
    }
}

/// Which decoder reads a photo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Decoder {
    /// The production decoder ([`decode`]).
    #[default]
    Robust,
    /// The paper's Table I exactly ([`decode_paper`]).
    Paper,
}

/// What the decoder knows of the beacons and the camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraConfig {
    pub mode: Mode,
    /// Chips a second of `manchester` and `nrz-pattern` beacons.
    pub chip_rate_hz: f64,
    /// Seconds between the starts of consecutive sensor rows; `None` to estimate it from the stripes (OOK
    /// beacons) or to take it from a camera profile.
    pub row_time_s: Option<f64>,
    /// The exposure time, from EXIF: the stripes are smeared over `exposure / row_time` rows.
    pub exposure_s: Option<f64>,
    /// `L_thr = alpha L_max + (1 - alpha) L_min`.
    pub alpha: f64,
    /// The tone beacons known (a survey's): a measured tone is named after the nearest within 3 %.
    pub tones_hz: Vec<f64>,
    /// Chips a period of `nrz-pattern` beacons.
    pub pattern_bits: usize,
}

impl Default for CameraConfig {
    fn default() -> Self {
        Self {
            mode: Mode::Manchester,
            chip_rate_hz: DEFAULT_CHIP_RATE_HZ,
            row_time_s: None,
            exposure_s: None,
            alpha: DEFAULT_ALPHA,
            tones_hz: Vec::new(),
            pattern_bits: DEFAULT_PATTERN_BITS,
        }
    }
}

impl CameraConfig {
    /// Refuses settings no beacon or camera of FRAME.md has.
    pub fn validate(&self) -> Result<(), CameraError> {
        let bad = |m: String| Err(CameraError::Config(m));
        let (lo, hi) = CHIP_RATE_RANGE_HZ;
        if !(lo..=hi).contains(&self.chip_rate_hz) {
            return bad(format!("chip rate {} is outside {lo} to {hi} chips/s", self.chip_rate_hz));
        }
        if let Some(tr) = self.row_time_s
            && !(1e-7..=1e-3).contains(&tr)
        {
            return bad(format!("row time {} us is outside 0.1 to 1000 us", tr * 1e6));
        }
        if let Some(e) = self.exposure_s
            && !(e > 0.0 && e <= MAX_EXPOSURE_S)
        {
            return bad(format!("exposure {e} s is not between 0 and {MAX_EXPOSURE_S} s"));
        }
        if !(0.0..=1.0).contains(&self.alpha) {
            return bad(format!("alpha {} is outside 0 to 1", self.alpha));
        }
        if let Some(&t) = self.tones_hz.iter().find(|t| !(TONE_RANGE_HZ.0..=TONE_RANGE_HZ.1).contains(*t)) {
            return bad(format!("tone {t} Hz is outside 1000 to 8000 Hz"));
        }
        if self.pattern_bits % 4 != 0 || !(8..=64).contains(&self.pattern_bits) {
            return bad(format!("pattern length {} is not a multiple of 4 from 8 to 64", self.pattern_bits));
        }
        Ok(())
    }

    /// Rows a chip, when the row time is known (a tone's "chip" is half its period).
    fn chip_rows(&self) -> Option<f64> {
        self.row_time_s.map(|tr| 1.0 / (self.chip_rate_hz * tr))
    }

    /// Samples of the moving mean that levels a region's curve: 24 chips (a Manchester stream is balanced
    /// over whole bits, and a region must hold a 54-chip frame anyway), two periods of the lowest tone listed
    /// (1000 Hz when none is), or, with no row time, an eighth of the curve (an OOK region is levelled again
    /// over 24 chips of the width its stripes show).
    fn level_window(&self, len: usize) -> usize {
        let rows = match (self.mode, self.row_time_s) {
            (Mode::Tone, Some(tr)) => {
                let lowest = self.tones_hz.iter().copied().reduce(f64::min).unwrap_or(TONE_RANGE_HZ.0);
                2.0 / (lowest * tr)
            }
            (_, Some(_)) => 24.0 * self.chip_rows().unwrap_or(0.0),
            _ => len as f64 / 8.0,
        };
        (rows.round() as usize).clamp(8, len.max(8))
    }

    /// The longest dark stripe a lamp of this configuration paints, pixels: what region finding must fill.
    fn longest_dark_px(&self) -> usize {
        let longest_run_chips = match self.mode {
            Mode::Manchester => 3.0,
            Mode::NrzPattern => self.pattern_bits as f64 / 2.0,
            Mode::Tone => 0.0,
        };
        let px = match (self.mode, self.row_time_s) {
            (Mode::Tone, Some(tr)) => {
                // Half a period of the lowest tone any lamp may send, listed or not: an unlisted lamp's dark
                // stripes are filled too.
                let lowest = TONE_RANGE_HZ.0;
                0.5 / (lowest * tr)
            }
            (_, Some(_)) => longest_run_chips * self.chip_rows().unwrap_or(0.0),
            _ => 0.0,
        };
        if px > 0.0 { (px * 1.3).ceil().min(4096.0) as usize } else { DEFAULT_GAP_PX }
    }
}

/// A beacon found in a photo.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoBeacon {
    pub id: BeaconId,
    /// The frame's CRC held (`manchester`); patterns and tones carry no CRC and say `false`.
    pub crc_ok: bool,
    /// A tone's measured frequency.
    pub frequency_hz: Option<f64>,
    /// The mean margin of the chips that spell it (or the regularity of a tone's stripes), 0 to 1.
    pub confidence: f64,
    /// Chips from the start of the region's chips to the frame's sync (or the pattern's first period).
    pub first_chip: usize,
}

/// One lit region through every step.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionTrace {
    pub rect: Rect,
    pub axis: StripeAxis,
    /// Steps 3 to 5.
    pub curve: CurveTrace,
    /// The samples of the curve where the stripes are clear enough to read.
    pub span: (usize, usize),
    /// Step 6 (`None` for a tone, whose stripes are measured, not read).
    pub stripes: Option<StripeTrace>,
    /// A tone's period in rows.
    pub tone_period_rows: Option<f64>,
    /// The row time the stripes imply, when it was not given.
    pub row_time_estimate_s: Option<f64>,
    pub beacon: Option<PhotoBeacon>,
    /// Why no beacon was found, when none was.
    pub failure: Option<String>,
}

impl RegionTrace {
    /// Rows a stripe: a chip's width, or half a tone's period.
    pub fn stripe_width_rows(&self) -> Option<f64> {
        self.stripes.as_ref().map(|s| s.width_rows).or(self.tone_period_rows.map(|p| p / 2.0))
    }

    /// The chips read, as a string of `0` and `1`; empty for a tone, whose stripes are measured, not read.
    pub fn bits(&self) -> String {
        self.stripes
            .as_ref()
            .map(|s| s.chips.iter().map(|&c| if c == 1 { '1' } else { '0' }).collect())
            .unwrap_or_default()
    }
}

/// A photo through the decoder.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoTrace {
    pub width: usize,
    pub height: usize,
    pub decoder: Decoder,
    /// The smear of the stripes in rows (`exposure / row_time`), when both are known.
    pub smear_rows: Option<f64>,
    pub regions: Vec<RegionTrace>,
}

impl PhotoTrace {
    /// The beacons found, one a region that spelled one.
    pub fn beacons(&self) -> impl Iterator<Item = (&RegionTrace, &PhotoBeacon)> {
        self.regions.iter().filter_map(|r| r.beacon.as_ref().map(|b| (r, b)))
    }

    /// The region the photo's summary speaks of: the first that spelled a beacon, else the largest.
    pub fn main_region(&self) -> Option<&RegionTrace> {
        self.regions.iter().find(|r| r.beacon.is_some()).or(self.regions.first())
    }
}

/// The production decoder on a gray image (see the module's documentation).
pub fn decode(image: &GrayImage, config: &CameraConfig) -> Result<PhotoTrace, CameraError> {
    config.validate()?;
    let (width, height) = (image.width() as usize, image.height() as usize);
    let strips = Strips::new(image.as_raw(), width, height);
    let found = regions::find(&strips, config.longest_dark_px());
    let regions = found.iter().map(|region| decode_region(&strips, region, config)).collect();
    Ok(PhotoTrace { width, height, decoder: Decoder::Robust, smear_rows: smear_rows(config), regions })
}

fn smear_rows(config: &CameraConfig) -> Option<f64> {
    Some(config.exposure_s? / config.row_time_s?)
}

/// One region: its stripe axis, its curve from the lit blocks, and what the curve spells.
fn decode_region(strips: &Strips, region: &Region, config: &CameraConfig) -> RegionTrace {
    let row_sums = AxisSums::new(strips, region, StripeAxis::Rows);
    let col_sums = AxisSums::new(strips, region, StripeAxis::Columns);
    let (rows, row_weight) = row_sums.curve();
    let (cols, col_weight) = col_sums.curve();
    let axis = if striping(&cols) > striping(&rows) { StripeAxis::Columns } else { StripeAxis::Rows };
    let (raw, weight, start, sums) = match axis {
        StripeAxis::Rows => (rows, row_weight, region.rect.y, row_sums),
        StripeAxis::Columns => (cols, col_weight, region.rect.x, col_sums),
    };
    let expected = match config.mode {
        Mode::Tone => None,
        _ => config.chip_rows(),
    };
    let sigma = expected.map_or(1.0, |p| (p / 8.0).clamp(0.5, 1.5)) as f32;
    let mut window = config.level_window(raw.len());
    let mut curve = CurveTrace::new(raw, start, sigma, config.alpha as f32, Some(window));
    let mut span = clear_span(&curve, &weight);
    // No chip width known: the curve was levelled over an eighth of itself, which can be too few chips for
    // a Manchester stream to balance, so that the envelopes sag and the span read shrinks. Levelled again
    // over 24 chips of the width its stripes show.
    if config.mode != Mode::Tone
        && expected.is_none()
        && span.1 > span.0 + 8
        && let Some(width) = estimate_width(&half_binary(&curve, span), max_run(config))
    {
        window = ((24.0 * width).round() as usize).clamp(8, curve.len().max(8));
        curve = CurveTrace::new(std::mem::take(&mut curve.raw), start, sigma, config.alpha as f32, Some(window));
        span = clear_span(&curve, &weight);
    }
    let mut trace = RegionTrace {
        rect: region.rect,
        axis,
        curve,
        span,
        stripes: None,
        tone_period_rows: None,
        row_time_estimate_s: None,
        beacon: None,
        failure: None,
    };
    if span.1 <= span.0 + 8 {
        trace.failure = Some("no stripes".into());
        return trace;
    }
    let coherence = coherence(&sums.half_curves(), span, window);
    if coherence < MIN_COHERENCE {
        trace.failure = Some(format!(
            "the pattern differs across the region (correlation {coherence:.2} between its halves): not stripes"
        ));
        return trace;
    }
    match config.mode {
        Mode::Tone => read_tone(&mut trace, config),
        Mode::Manchester | Mode::NrzPattern => read_ook(&mut trace, config, expected),
    }
    trace
}

/// The longest run of equal chips a beacon of this mode sends.
fn max_run(config: &CameraConfig) -> usize {
    match config.mode {
        Mode::NrzPattern => config.pattern_bits / 2,
        _ => 3,
    }
}

/// The curve over `span` thresholded half way between its envelopes.
fn half_binary(curve: &CurveTrace, (a, b): (usize, usize)) -> Vec<u8> {
    (a..b).map(|i| u8::from(curve.normalized[i] > 0.5 * (curve.l_max[i] + curve.l_min[i]))).collect()
}

fn read_ook(trace: &mut RegionTrace, config: &CameraConfig, expected: Option<f64>) {
    let (width, search, estimated) = match expected {
        Some(p) => (p, WIDTH_SEARCH, false),
        None => match estimate_width(&half_binary(&trace.curve, trace.span), max_run(config)) {
            Some(p) => (p, 0.1, true),
            None => {
                trace.failure = Some("no stripe width: give the row time".into());
                return;
            }
        },
    };
    let mut stripes = chips::read_chips(&trace.curve, trace.span, width, search);
    stripes.width_estimated = estimated;
    if estimated {
        trace.row_time_estimate_s = Some(1.0 / (config.chip_rate_hz * stripes.width_rows));
    }
    let found = match config.mode {
        Mode::NrzPattern => find_pattern(&stripes.chips, config.pattern_bits).map(|(p, s)| {
            let confidence = stripes.confidence(s, s + 3 * config.pattern_bits);
            PhotoBeacon { id: BeaconId::Pattern(p), crc_ok: false, frequency_hz: None, confidence, first_chip: s }
        }),
        _ => find_manchester(&stripes.chips).map(|(id, s)| {
            let confidence = stripes.confidence(s, s + MANCHESTER_FRAME_CHIPS);
            PhotoBeacon { id: BeaconId::Manchester(id), crc_ok: true, frequency_hz: None, confidence, first_chip: s }
        }),
    };
    if found.is_none() {
        let need = match config.mode {
            Mode::NrzPattern => 3 * config.pattern_bits,
            _ => MANCHESTER_FRAME_CHIPS,
        };
        trace.failure = Some(if stripes.chips.len() < need {
            format!("{} chips in view, a frame needs {need}", stripes.chips.len())
        } else {
            "no valid frame in the chips".into()
        });
    }
    trace.beacon = found;
    trace.stripes = Some(stripes);
}

fn read_tone(trace: &mut RegionTrace, config: &CameraConfig) {
    // The crossings measure the period finely; the autocorrelation says which stripes are the lamp's.
    let dominant = chips::dominant_period(&trace.curve.normalized, trace.span);
    let fine = tone_period(&trace.curve, trace.span, MIN_TONE_PERIODS);
    let (period, periods) = match (fine, dominant) {
        (Some((p, n)), Some(d)) if (p / d - 1.0).abs() <= 0.1 => (p, n),
        (_, Some(d)) if (trace.span.1 - trace.span.0) as f64 / d >= MIN_TONE_PERIODS as f64 => {
            (d, ((trace.span.1 - trace.span.0) as f64 / d) as usize)
        }
        _ => {
            trace.failure = Some(format!("fewer than {MIN_TONE_PERIODS} regular periods"));
            return;
        }
    };
    trace.tone_period_rows = Some(period);
    let Some(tr) = config.row_time_s else {
        trace.failure = Some("a tone's frequency needs the row time".into());
        return;
    };
    let measured = 1.0 / (period * tr);
    let (lo, hi) = TONE_RANGE_HZ;
    if !(lo * (1.0 - TONE_SNAP)..=hi * (1.0 + TONE_SNAP)).contains(&measured) {
        trace.failure = Some(format!("stripes at {measured:.0} Hz, outside the tones' 1000 to 8000 Hz"));
        return;
    }
    let id = snap_tone(measured, &config.tones_hz);
    trace.beacon = Some(PhotoBeacon {
        id,
        crc_ok: false,
        frequency_hz: Some(measured),
        confidence: (periods as f64 / (4.0 * MIN_TONE_PERIODS as f64)).min(1.0),
        first_chip: 0,
    });
}

/// A measured tone named after the nearest known tone within [`TONE_SNAP`], else rounded to 10 Hz.
pub fn snap_tone(measured_hz: f64, tones_hz: &[f64]) -> BeaconId {
    let nearest = tones_hz.iter().copied().min_by(|a, b| (a - measured_hz).abs().total_cmp(&(b - measured_hz).abs()));
    match nearest {
        Some(t) if (t - measured_hz).abs() <= TONE_SNAP * t => BeaconId::Tone(t.round() as u32),
        _ => BeaconId::tone_from_measured(measured_hz),
    }
}

/// How alike the two halves of a region (across its stripe axis) vary along it over `span`: the
/// correlation of their detail (each less its moving mean over `window`). A rolling shutter's stripe is one
/// level all along a sensor row, so the halves of a lamp agree; text, edges and textures do not.
fn coherence([first, second]: &[Vec<f32>; 2], span: (usize, usize), window: usize) -> f64 {
    let half = (window / 2).max(1);
    let (a, b) = (curve::detail(&first[span.0..span.1], half), curve::detail(&second[span.0..span.1], half));
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(&b) {
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    if aa <= 0.0 || bb <= 0.0 { 0.0 } else { ab / (aa * bb).sqrt() }
}

/// A region's sums along one axis (each row's, or each column's, over the lit blocks), kept for each half
/// of the region across that axis: the two halves' curves tell stripes from texture ([`coherence`]), and
/// together they are the region's curve.
#[derive(Debug)]
struct AxisSums {
    halves: [(Vec<u32>, Vec<u32>); 2],
}

impl AxisSums {
    fn new(strips: &Strips, region: &Region, axis: StripeAxis) -> Self {
        let (lo, n) = match axis {
            StripeAxis::Rows => (region.bx0, region.bw),
            StripeAxis::Columns => (region.by0, region.bh),
        };
        let first = region_sums(strips, region, axis, lo..lo + n / 2);
        let second = region_sums(strips, region, axis, lo + n / 2..lo + n);
        Self { halves: [first, second] }
    }

    /// The mean level of each row (or column) and how many pixels went into it.
    fn curve(&self) -> (Vec<f32>, Vec<f32>) {
        let [(s0, c0), (s1, c1)] = &self.halves;
        let sums: Vec<u32> = s0.iter().zip(s1).map(|(a, b)| a + b).collect();
        let counts: Vec<u32> = c0.iter().zip(c1).map(|(a, b)| a + b).collect();
        (means(&sums, &counts), counts.iter().map(|&c| c as f32).collect())
    }

    fn half_curves(&self) -> [Vec<f32>; 2] {
        [means(&self.halves[0].0, &self.halves[0].1), means(&self.halves[1].0, &self.halves[1].1)]
    }
}

/// Sums over counts; a sample with no pixels (a round lamp's corners) takes the level of the one before.
fn means(sums: &[u32], counts: &[u32]) -> Vec<f32> {
    let mut out: Vec<f32> =
        sums.iter().zip(counts).map(|(&s, &c)| if c > 0 { s as f32 / c as f32 } else { f32::NAN }).collect();
    let mut last = out.iter().copied().find(|v| v.is_finite()).unwrap_or(0.0);
    for v in &mut out {
        if v.is_finite() {
            last = *v;
        } else {
            *v = last;
        }
    }
    out
}

/// Each row's (or column's) sum over the region's lit blocks among `across` (block columns for rows, block
/// rows for columns), and how many pixels went into it: runs of lit blocks summed as slices.
fn region_sums(
    strips: &Strips,
    region: &Region,
    axis: StripeAxis,
    across: std::ops::Range<usize>,
) -> (Vec<u32>, Vec<u32>) {
    let r = region.rect;
    let b = strips.block;
    match axis {
        StripeAxis::Rows => {
            let (mut sums, mut counts) = (vec![0u32; r.h], vec![0u32; r.h]);
            let runs: Vec<Vec<(usize, usize)>> =
                (region.by0..region.by0 + region.bh).map(|by| lit_runs(region, by, across.clone())).collect();
            for y in r.y..r.y + r.h {
                let (sum, count) = (&mut sums[y - r.y], &mut counts[y - r.y]);
                for &(s, e) in &runs[y / b - region.by0] {
                    *sum += strips.row_sums(y)[s..e].iter().map(|&v| u32::from(v)).sum::<u32>();
                    *count += ((e * b).min(strips.width) - s * b) as u32;
                }
            }
            (sums, counts)
        }
        StripeAxis::Columns => {
            let (mut sums, mut counts) = (vec![0u32; r.w], vec![0u32; r.w]);
            for by in across.clone() {
                let height = strips.block_height(by) as u32;
                let cols = strips.col_sums(by);
                for (s, e) in lit_runs(region, by, region.bx0..region.bx0 + region.bw) {
                    let (x0, x1) = (s * b, (e * b).min(strips.width));
                    for (sum, &v) in sums[x0 - r.x..x1 - r.x].iter_mut().zip(&cols[x0..x1]) {
                        *sum += u32::from(v);
                    }
                    for count in &mut counts[x0 - r.x..x1 - r.x] {
                        *count += height;
                    }
                }
            }
            (sums, counts)
        }
    }
}

/// The runs of lit blocks of `region`'s block row `by` among the block columns `across` (inside the
/// region's box), as half-open ranges of block columns.
fn lit_runs(region: &Region, by: usize, across: std::ops::Range<usize>) -> Vec<(usize, usize)> {
    let row = &region.lit[(by - region.by0) * region.bw..][..region.bw];
    let row = &row[across.start - region.bx0..across.end - region.bx0];
    regions::runs(row).map(|(s, e)| (across.start + s, across.start + e)).collect()
}

/// How striped a curve is: the RMS of its detail (the curve less its moving mean over an eighth of its
/// length) over its mean level. The lamp's own profile is smooth; stripes are all detail.
fn striping(curve: &[f32]) -> f64 {
    let n = curve.len();
    if n < 8 {
        return 0.0;
    }
    let half = (n / 16).clamp(2, 200);
    let detail: f64 = curve::detail(curve, half).iter().map(|d| d * d).sum();
    let level = curve.iter().map(|&v| f64::from(v)).sum::<f64>() / n as f64;
    (detail / n as f64).sqrt() / level.max(1.0)
}

/// The least swing of stripes worth reading, as a share of the region's typical swing.
const CLEAR_SWING: f32 = 0.12;

/// The samples of the curve where the stripes can be read: enough of the region lit across (a quarter of its
/// widest) and a swing of at least [`CLEAR_SWING`] of the typical one, the longest such run.
fn clear_span(curve: &CurveTrace, weight: &[f32]) -> (usize, usize) {
    let widest = weight.iter().copied().fold(0.0, f32::max);
    let mut swings: Vec<f32> = (0..curve.len()).map(|i| curve.swing(i)).collect();
    let typical = if swings.is_empty() {
        0.0
    } else {
        let middle = swings.len() / 2;
        *swings.select_nth_unstable_by(middle, f32::total_cmp).1
    };
    let ok = |i: usize| weight[i] >= 0.25 * widest && curve.swing(i) >= CLEAR_SWING * typical && typical > 0.0;
    let (mut best, mut run_start) = ((0, 0), None);
    for i in 0..=curve.len() {
        match (i < curve.len() && ok(i), run_start) {
            (true, None) => run_start = Some(i),
            (false, Some(s)) => {
                if i - s > best.1 - best.0 {
                    best = (s, i);
                }
                run_start = None;
            }
            _ => {}
        }
    }
    best
}

/// Where a photo's row time came from.
#[derive(Debug, Clone, PartialEq)]
pub enum RowTimeSource {
    /// The caller gave it.
    Given,
    /// A camera profile matched the photo's EXIF and size (its source named).
    Profile(String),
    /// The stripes of an OOK beacon at the known chip rate implied it.
    Estimated,
    /// Nothing told it.
    Unknown,
}

impl RowTimeSource {
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Given => "given",
            Self::Profile(_) => "profile",
            Self::Estimated => "estimated",
            Self::Unknown => "unknown",
        }
    }
}

/// A photo file through a decoder, with the camera settings it was read with.
#[derive(Debug, Clone)]
pub struct PhotoDecode {
    pub trace: PhotoTrace,
    pub row_time_s: Option<f64>,
    pub row_time_source: RowTimeSource,
    pub exposure_s: Option<f64>,
    pub exif: photo::ExifInfo,
    /// The camera profile that matched, if one did.
    pub profile: Option<profiles::CameraProfile>,
}

/// Decodes a photo: the row time as given, else from a camera profile of its EXIF and size (`cameras`, a
/// user's own, before the built-in ones), else (OOK beacons) estimated from its stripes; the exposure as
/// given, else from EXIF.
pub fn decode_photo(
    photo: &photo::Photo,
    config: &CameraConfig,
    decoder: Decoder,
    cameras: &[profiles::CameraProfile],
) -> Result<PhotoDecode, CameraError> {
    let mut config = config.clone();
    let mut source = RowTimeSource::Given;
    let profile = profiles::find_in(cameras, &photo.exif, photo.image.width(), photo.image.height()).cloned();
    if config.row_time_s.is_none() {
        match &profile {
            Some(p) => {
                config.row_time_s = Some(p.row_time_s);
                source = RowTimeSource::Profile(format!("{} {}", p.make, p.model));
            }
            None => source = RowTimeSource::Unknown,
        }
    }
    config.exposure_s = config.exposure_s.or(photo.exif.exposure_s);
    let trace = match decoder {
        Decoder::Robust => decode(&photo.image, &config)?,
        Decoder::Paper => decode_paper(&photo.image, &config)?,
    };
    let mut row_time_s = config.row_time_s;
    if row_time_s.is_none()
        && let Some(estimate) = trace.main_region().and_then(|r| r.row_time_estimate_s)
    {
        row_time_s = Some(estimate);
        source = RowTimeSource::Estimated;
    }
    Ok(PhotoDecode {
        trace,
        row_time_s,
        row_time_source: source,
        exposure_s: config.exposure_s,
        exif: photo.exif.clone(),
        profile,
    })
}
