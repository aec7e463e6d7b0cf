//! The paper's Table I exactly, kept as the baseline the production decoder is measured against.
//!
//! The whole image is one region and its stripes are taken to run across the rows, as in the paper's
//! Fig. 5 and 6: the curve is each row's mean over every column, blurred (sigma 1 row) and normalized; the
//! threshold is `alpha` between the envelopes; the stripe width is the whole number of rows nearest
//! `Tc / Tr` (or, with no row time, the width the binary curve's runs suggest); the start point is that of
//! equation 2 and each interval's majority is a chip. The chips are then searched for a frame, a pattern or
//! a tone as the production decoder does, so that both are scored alike.

use image::GrayImage;

use crate::frame::{BeaconId, MANCHESTER_FRAME_CHIPS, Mode};

use super::{
    CameraConfig, CameraError, CurveTrace, Decoder, PhotoBeacon, PhotoTrace, Rect, RegionTrace, StripeAxis,
    StripeTrace, Strips, estimate_width, find_manchester, find_pattern, paper_chips, smear_rows, snap_tone,
};

/// The paper's image blur, rows.
const PAPER_SIGMA: f32 = 1.0;

/// The paper's decoder on a gray image.
pub fn decode_paper(image: &GrayImage, config: &CameraConfig) -> Result<PhotoTrace, CameraError> {
    config.validate()?;
    let (width, height) = (image.width() as usize, image.height() as usize);
    let mut trace =
        PhotoTrace { width, height, decoder: Decoder::Paper, smear_rows: smear_rows(config), regions: Vec::new() };
    if width == 0 || height == 0 {
        return Ok(trace);
    }
    let strips = Strips::new(image.as_raw(), width, height);
    let raw: Vec<f32> = (0..height)
        .map(|y| (0..strips.blocks_x).map(|bx| f32::from(strips.row_sum(y, bx))).sum::<f32>() / width as f32)
        .collect();
    let curve = CurveTrace::new(raw, 0, PAPER_SIGMA, config.alpha as f32, None);
    let mut region = RegionTrace {
        rect: Rect { x: 0, y: 0, w: width, h: height },
        axis: StripeAxis::Rows,
        span: (0, curve.len()),
        curve,
        stripes: None,
        tone_period_rows: None,
        row_time_estimate_s: None,
        beacon: None,
        failure: None,
    };
    let max_run = match config.mode {
        Mode::NrzPattern => config.pattern_bits / 2,
        _ => 3,
    };
    let known = match config.mode {
        Mode::Tone => None,
        _ => config.chip_rows(),
    };
    let width_rows = known.or_else(|| estimate_width(&region.curve.binary, max_run));
    let Some(width_rows) = width_rows else {
        region.failure = Some("no stripe width".into());
        trace.regions.push(region);
        return Ok(trace);
    };
    let unit = width_rows.round().max(1.0) as usize;
    let (start, chips) = paper_chips(&region.curve.binary, unit);
    let margins = chips_margins(&region.curve.binary, start, unit);
    let stripes = StripeTrace {
        width_rows: unit as f64,
        start_row: start as f64,
        chips,
        margins,
        width_estimated: known.is_none(),
    };
    region.beacon = match config.mode {
        Mode::Manchester => find_manchester(&stripes.chips).map(|(id, s)| PhotoBeacon {
            id: BeaconId::Manchester(id),
            crc_ok: true,
            frequency_hz: None,
            confidence: stripes.confidence(s, s + MANCHESTER_FRAME_CHIPS),
            first_chip: s,
        }),
        Mode::NrzPattern => find_pattern(&stripes.chips, config.pattern_bits).map(|(p, s)| PhotoBeacon {
            id: BeaconId::Pattern(p),
            crc_ok: false,
            frequency_hz: None,
            confidence: stripes.confidence(s, s + 3 * config.pattern_bits),
            first_chip: s,
        }),
        // A tone's stripes are each half a period: the estimated width is the half period.
        Mode::Tone => config.row_time_s.map(|tr| {
            let measured = 1.0 / (2.0 * width_rows * tr);
            PhotoBeacon {
                id: snap_tone(measured, &config.tones_hz),
                crc_ok: false,
                frequency_hz: Some(measured),
                confidence: stripes.confidence(0, stripes.chips.len()),
                first_chip: 0,
            }
        }),
    };
    if region.beacon.is_none() {
        region.failure = Some("no valid frame in the chips".into());
    }
    region.stripes = Some(stripes);
    trace.regions.push(region);
    Ok(trace)
}

/// Each interval's margin: how far its share of ones is from a half, 0 to 0.5.
fn chips_margins(binary: &[u8], start: usize, unit: usize) -> Vec<f32> {
    (start..)
        .step_by(unit)
        .take_while(|&a| a + unit <= binary.len())
        .map(|a| {
            let ones = binary[a..a + unit].iter().filter(|&&b| b == 1).count();
            (ones as f32 / unit as f32 - 0.5).abs()
        })
        .collect()
}
