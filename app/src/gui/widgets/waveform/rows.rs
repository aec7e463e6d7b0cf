//! The logic rows under the signal, as PulseView stacks a decoder's rows: the chip decisions, the chip
//! clock's ruler, and a row of frames for each beacon heard (and one for CRC-bad frames), each labelled on
//! the left. A frame's ID and bits are written at the body's size where they fit and elided where they
//! don't. The plot's y axis is in points, so each row keeps its height whatever the window's.

use egui::{Align2, FontId, RichText};
use egui_plot::{Line, Plot, PlotPoint, PlotPoints, PlotResponse, Polygon, Text, VLine};
use lumisurvey_core::audio::{ChipMark, FrameMark};
use lumisurvey_core::frame::BeaconId;

use super::Drawn;
use crate::gui::session::data::Window;
use crate::gui::theme::Palette;

/// Chips are drawn when each gets at least this many points.
const MIN_PX_PER_CHIP: f64 = 3.0;
/// The font of a frame's ID and bits, and of the row labels.
const TEXT_SIZE: f32 = 13.0;
/// A character of that monospace font is about this wide, points.
const CHAR_PX: f64 = 0.62 * TEXT_SIZE as f64;
/// The height under the rows the time axis takes, points.
pub const TIME_AXIS_PX: f32 = 40.0;

/// What a row shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// The chips' high/low decisions, as a digital trace.
    Chips,
    /// The chip clock: a tick at each chip's start.
    Clock,
    /// The good frames of one beacon.
    Beacon(BeaconId),
    /// The frames whose CRC failed.
    Bad,
}

impl RowKind {
    fn height(self) -> f64 {
        match self {
            Self::Chips => 26.0,
            Self::Clock => 14.0,
            Self::Beacon(_) | Self::Bad => 40.0,
        }
    }

    pub fn label(self) -> String {
        match self {
            Self::Chips => "chips".into(),
            Self::Clock => "clock".into(),
            Self::Beacon(id) => id.to_string(),
            Self::Bad => "CRC bad".into(),
        }
    }

    fn holds(self, frame: &FrameMark) -> bool {
        match self {
            Self::Beacon(id) => frame.crc_ok && frame.id == Some(id),
            Self::Bad => !frame.crc_ok,
            Self::Chips | Self::Clock => false,
        }
    }
}

/// The rows for `window` and `frames`: chips and clock when there are chips, then a row for each beacon in
/// the order first heard, then the bad frames'.
pub fn rows_of(window: &Window, frames: &[FrameMark]) -> Vec<RowKind> {
    let mut rows = Vec::new();
    if !window.chips.is_empty() {
        rows.extend([RowKind::Chips, RowKind::Clock]);
    }
    for f in frames.iter().filter(|f| f.crc_ok) {
        if let Some(id) = f.id.filter(|&id| !rows.contains(&RowKind::Beacon(id))) {
            rows.push(RowKind::Beacon(id));
        }
    }
    if frames.iter().any(|f| !f.crc_ok) {
        rows.push(RowKind::Bad);
    }
    rows
}

/// The rows' height together, points (the time axis not counted).
pub fn rows_height(rows: &[RowKind]) -> f32 {
    rows.iter().map(|r| r.height()).sum::<f64>() as f32
}

/// Each row's band in the plot's y (points from the bottom), top row first.
fn bands(rows: &[RowKind]) -> Vec<(f64, f64)> {
    let mut top = rows.iter().map(|r| r.height()).sum::<f64>();
    rows.iter()
        .map(|r| {
            let band = (top - r.height(), top);
            top -= r.height();
            band
        })
        .collect()
}

/// What the rows ask of the frame list: the frame under a click.
pub struct RowsResponse {
    pub plot: PlotResponse<()>,
    pub clicked_frame: Option<usize>,
}

/// Draws the rows over `drawn`'s time range; `selected` is a frame index to mark.
pub fn rows_ui(
    ui: &mut egui::Ui,
    plot: Plot<'_>,
    (window, frames, rows): (&Window, &[FrameMark], &[RowKind]),
    drawn: &Drawn,
    selected: Option<usize>,
) -> RowsResponse {
    let palette = Palette::of(ui);
    let bands = bands(rows);
    let chips = visible_chips(window, drawn);
    let total = f64::from(rows_height(rows)).max(1.0);
    let d = *drawn;
    let plot = plot.height(rows_height(rows) + TIME_AXIS_PX).y_axis_formatter(|_, _| String::new()).show(ui, |p| {
        p.set_plot_bounds_x(d.from_s..=d.to_s);
        p.set_plot_bounds_y(0.0..=total);
        for (row, &band) in rows.iter().zip(&bands) {
            match row {
                RowKind::Chips => chips_ui(p, chips, &d, band, palette),
                RowKind::Clock => clock_ui(p, chips, &d, band, palette),
                RowKind::Beacon(_) | RowKind::Bad => frames_ui(p, frames, *row, &d, band, selected, palette),
            }
        }
        if let Some((a, b)) = d.cursors {
            p.vline(VLine::new("cursor A", a).color(palette.cursor_a).width(1.5));
            p.vline(VLine::new("cursor B", b).color(palette.cursor_b).width(1.5));
        }
    });
    labels_ui(ui, &plot, rows, &bands, palette);
    let clicked_frame = clicked_frame(&plot, rows, &bands, frames, d.fs);
    RowsResponse { plot, clicked_frame }
}

/// The rows' names, on the left of the plot where an amplitude axis would be.
fn labels_ui(ui: &egui::Ui, plot: &PlotResponse<()>, rows: &[RowKind], bands: &[(f64, f64)], palette: Palette) {
    let frame = *plot.transform.frame();
    let colour = ui.visuals().text_color();
    for (row, (lo, hi)) in rows.iter().zip(bands) {
        let y = plot.transform.position_from_point(&PlotPoint::new(0.0, 0.5 * (lo + hi))).y;
        let text = row.label();
        let colour = if *row == RowKind::Bad { palette.frame_bad } else { colour };
        ui.painter().text(
            egui::pos2(frame.left() - 6.0, y),
            Align2::RIGHT_CENTER,
            text,
            FontId::proportional(TEXT_SIZE),
            colour,
        );
    }
}

/// The frame under a click on a frame row.
fn clicked_frame(
    plot: &PlotResponse<()>,
    rows: &[RowKind],
    bands: &[(f64, f64)],
    frames: &[FrameMark],
    fs: f64,
) -> Option<usize> {
    if !plot.response.clicked() {
        return None;
    }
    let at = plot.transform.value_from_position(plot.response.interact_pointer_pos()?);
    let row = rows.iter().zip(bands).find(|(_, (lo, hi))| (*lo..=*hi).contains(&at.y))?.0;
    frames.iter().position(|f| row.holds(f) && (f.start_sample / fs..=f.end_sample / fs).contains(&at.x))
}

/// The chips in view: the window's are in time order, so two binary searches find them.
fn visible_chips<'a>(window: &'a Window, d: &Drawn) -> &'a [ChipMark] {
    let (from, to) = (d.from_s * d.fs, d.to_s * d.fs);
    let a = window.chips.partition_point(|c| c.end_sample() < from);
    let b = window.chips.partition_point(|c| c.start_sample <= to);
    &window.chips[a..b.max(a)]
}

fn chips_ui(p: &mut egui_plot::PlotUi<'_>, chips: &[ChipMark], d: &Drawn, (lo, hi): (f64, f64), palette: Palette) {
    let fs = d.fs;
    let Some(first) = chips.first() else { return };
    if first.period_samples / fs * d.px_per_s < MIN_PX_PER_CHIP {
        let text = RichText::new("zoom in to see the chips").size(TEXT_SIZE).color(palette.dim);
        p.text(Text::new("chips", PlotPoint::new(0.5 * (d.from_s + d.to_s), 0.5 * (lo + hi)), text));
        return;
    }
    let (y_hi, y_lo) = (hi - 5.0, lo + 5.0);
    let mut steps = Vec::with_capacity(2 * chips.len());
    for c in chips {
        let y = if c.high { y_hi } else { y_lo };
        steps.push([c.start_sample / fs, y]);
        steps.push([c.end_sample() / fs, y]);
    }
    p.line(Line::new("chip decisions", PlotPoints::new(steps)).color(palette.decision).width(1.5).allow_band(false));
}

fn clock_ui(p: &mut egui_plot::PlotUi<'_>, chips: &[ChipMark], d: &Drawn, (lo, hi): (f64, f64), palette: Palette) {
    let fs = d.fs;
    let Some(first) = chips.first() else { return };
    if first.period_samples / fs * d.px_per_s < MIN_PX_PER_CHIP {
        return;
    }
    let mut ruler = Vec::with_capacity(3 * chips.len());
    for c in chips {
        let x = c.start_sample / fs;
        ruler.extend([[x, hi - 2.0], [x, lo + 2.0], [x, hi - 2.0]]);
    }
    p.line(Line::new("chip clock", PlotPoints::new(ruler)).color(palette.chip_edge).allow_band(false));
}

/// One row's frames: a box each, green or red by the CRC, its ID on top where it fits, its bits below where
/// each bit has room (a bad frame's bits that differ from its beacon's good frame in the warning colour).
fn frames_ui(
    p: &mut egui_plot::PlotUi<'_>,
    frames: &[FrameMark],
    row: RowKind,
    d: &Drawn,
    (lo, hi): (f64, f64),
    selected: Option<usize>,
    palette: Palette,
) {
    let fs = d.fs;
    for (i, f) in frames.iter().enumerate().filter(|(_, f)| row.holds(f)) {
        let (a, b) = (f.start_sample / fs, f.end_sample / fs);
        if !d.visible(a, b) {
            continue;
        }
        let colour = if f.crc_ok { palette.frame_ok } else { palette.frame_bad };
        let (fill, stroke) = if selected == Some(i) { (0.55, 2.5) } else { (0.2, 1.0) };
        let rect = vec![[a, lo + 2.0], [b, lo + 2.0], [b, hi - 2.0], [a, hi - 2.0]];
        p.polygon(
            Polygon::new("frames", PlotPoints::new(rect))
                .fill_color(colour.gamma_multiply(fill))
                .stroke((stroke, colour)),
        );
        let width_px = (b.min(d.to_s) - a.max(d.from_s)) * d.px_per_s;
        if let Some(label) = elide(&f.id_text(), width_px - 4.0) {
            let x = 0.5 * (a.max(d.from_s) + b.min(d.to_s));
            p.text(Text::new(
                "frames",
                PlotPoint::new(x, hi - 11.0),
                RichText::new(label).size(TEXT_SIZE).color(colour),
            ));
        }
        let bit_px = f.bits.first().map_or(0.0, |bit| (bit.end_sample - bit.start_sample) / fs * d.px_per_s);
        if bit_px >= CHAR_PX + 2.0 {
            for (k, bit) in f.bits.iter().enumerate() {
                let x = 0.5 * (bit.start_sample + bit.end_sample) / fs;
                let wrong = f.wrong_bits.contains(&k);
                let text = RichText::new(if bit.bit { "1" } else { "0" }).size(TEXT_SIZE).monospace();
                let text = if wrong { text.color(palette.warning).strong().underline() } else { text.color(colour) };
                p.text(Text::new("bits", PlotPoint::new(x, lo + 11.0), text));
            }
        }
    }
}

/// `text` if it fits in `width_px`, else its start and an ellipsis, else nothing.
pub fn elide(text: &str, width_px: f64) -> Option<String> {
    let fits = (width_px / CHAR_PX).floor() as usize;
    let chars = text.chars().count();
    if chars <= fits {
        Some(text.to_owned())
    } else if fits >= 2 {
        Some(text.chars().take(fits - 1).chain(['…']).collect())
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_label_too_long_for_its_frame_is_elided_then_dropped() {
        assert_eq!(elide("0x1a2b", 100.0).as_deref(), Some("0x1a2b"));
        assert_eq!(elide("0x1a2b", 4.0 * CHAR_PX).as_deref(), Some("0x1…"));
        assert_eq!(elide("0x1a2b", CHAR_PX), None);
    }
}
