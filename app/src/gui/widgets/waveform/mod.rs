//! The waveform plot both the live view and the debugger draw: the min/max envelope of the samples, the
//! decoder's chips (their high/low decision as a step line and their boundaries as a ruler), the frames as
//! coloured bands with their IDs and bits, and the debugger's two cursors. Only what is visible is built,
//! decimated to the plot's width.

use egui_plot::{HoverPosition, Line, Plot, PlotPoint, PlotPoints, PlotResponse, Polygon, Text, VLine};
use lumisurvey_core::audio::FrameMark;

use crate::gui::session::data::Window;
use crate::gui::theme::Palette;

/// Chips are drawn when each gets at least this many pixels.
const MIN_PX_PER_CHIP: f64 = 3.0;
/// Bits are written when each gets at least this many pixels.
const MIN_PX_PER_BIT: f64 = 8.0;

/// How the plot behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotOptions {
    /// `Some((from_s, to_s, y_half_span))`: follow the capture, no zoom or pan; `None`: free zoom and pan.
    pub follow: Option<(f64, f64, f64)>,
    /// For a free plot: start over from this time range, forgetting any zoom and pan.
    pub reset_to: Option<(f64, f64)>,
    pub cursors: Option<(f64, f64)>,
    pub height: f32,
}

/// What is on screen: the time range drawn, the samples' range in it, and the scale.
struct Drawn {
    from_s: f64,
    to_s: f64,
    fs: f64,
    px_per_s: f64,
    /// The signal's lowest and highest value in view.
    lo: f64,
    hi: f64,
}

impl Drawn {
    fn visible(&self, a_s: f64, b_s: f64) -> bool {
        b_s >= self.from_s && a_s <= self.to_s
    }
}

/// Draws `window` with its `frames`.
pub fn waveform_ui(
    ui: &mut egui::Ui,
    id: &str,
    window: &Window,
    frames: &[FrameMark],
    options: PlotOptions,
    scratch: &mut Vec<[f64; 2]>,
) -> PlotResponse<()> {
    let palette = Palette::of(ui);
    let response = plot(id, window, options).show(ui, |plot_ui| {
        let drawn = signal_ui(plot_ui, window, options, scratch, palette);
        chips_ui(plot_ui, window, &drawn, palette);
        frames_ui(plot_ui, frames, &drawn, palette);
        if let Some((a, b)) = options.cursors {
            plot_ui.vline(VLine::new("cursor A", a).color(palette.cursor_a).width(1.5));
            plot_ui.vline(VLine::new("cursor B", b).color(palette.cursor_b).width(1.5));
        }
    });
    if options.follow.is_none() && (response.response.hovered() || response.response.dragged()) {
        ui.ctx().request_repaint();
    }
    response
}

fn plot(id: &str, window: &Window, options: PlotOptions) -> Plot<'static> {
    let plot = Plot::new(id)
        .height(options.height)
        .x_axis_label("capture time (s)")
        .y_axis_label("full scale")
        .show_grid(true)
        .label_formatter(|hover| {
            let (HoverPosition::NearDataPoint { position: p, .. } | HoverPosition::Elsewhere { position: p }) = hover;
            Some(format!("{:.6} s\n{:.4}", p.x, p.y))
        });
    if options.follow.is_some() {
        return plot.allow_drag(false).allow_zoom(false).allow_scroll(false).allow_boxed_zoom(false);
    }
    let (from, to) = options.reset_to.unwrap_or((window.start_s(), window.end_s()));
    let plot = plot.allow_boxed_zoom(true).allow_double_click_reset(true).default_x_bounds(from, to.max(from + 1e-3));
    if options.reset_to.is_some() { plot.reset() } else { plot }
}

/// The samples' envelope over what is visible.
fn signal_ui(
    plot_ui: &mut egui_plot::PlotUi<'_>,
    window: &Window,
    options: PlotOptions,
    scratch: &mut Vec<[f64; 2]>,
    palette: Palette,
) -> Drawn {
    // Bounds set here apply after this closure, so the visible range is computed, not read back: the
    // followed one exactly, a free one as last frame's widened by half on each side (a pan or zoom in
    // progress then shows no gap, and the repaint after it draws it exact).
    let (from_s, to_s) = if let Some((from, to, half_span)) = options.follow {
        plot_ui.set_plot_bounds_x(from..=to);
        plot_ui.set_plot_bounds_y(-half_span * 2.1..=half_span * 1.8);
        (from, to)
    } else {
        let bounds = plot_ui.plot_bounds();
        let (a, b) = (bounds.min()[0], bounds.max()[0]);
        (a - 0.5 * (b - a), b + 0.5 * (b - a))
    };
    let widening = if options.follow.is_some() { 1.0 } else { 2.0 };
    let width_px = widening * f64::from(plot_ui.transform().frame().width()).max(1.0);
    envelope(window, from_s, to_s, width_px as usize, scratch);
    let (lo, hi) = scratch.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
    let (lo, hi) = if lo.is_finite() { (lo, hi.max(lo + 1e-6)) } else { (-1.0, 1.0) };
    plot_ui.line(Line::new("signal", PlotPoints::new(scratch.clone())).color(palette.waveform).width(1.0));
    let px_per_s = width_px / (to_s - from_s).max(1e-12);
    Drawn { from_s, to_s, fs: window.sample_rate_hz.max(1.0), px_per_s, lo, hi }
}

/// Chips, as a logic analyser draws them: the decision as a digital trace under the signal, and the chip
/// boundaries as a ruler under that.
fn chips_ui(plot_ui: &mut egui_plot::PlotUi<'_>, window: &Window, d: &Drawn, palette: Palette) {
    let fs = d.fs;
    let chips: Vec<_> = window.chips.iter().filter(|c| d.visible(c.start_sample / fs, c.end_sample() / fs)).collect();
    let Some(first) = chips.first() else { return };
    if first.period_samples / fs * d.px_per_s < MIN_PX_PER_CHIP {
        return;
    }
    let span = d.hi - d.lo;
    let (y_hi, y_lo) = (d.lo - 0.12 * span, d.lo - 0.38 * span);
    let ruler_y = d.lo - 0.45 * span;
    let mut steps = Vec::with_capacity(2 * chips.len());
    let mut ruler = Vec::with_capacity(3 * chips.len());
    for c in &chips {
        let y = if c.high { y_hi } else { y_lo };
        steps.push([c.start_sample / fs, y]);
        steps.push([c.end_sample() / fs, y]);
        let x = c.start_sample / fs;
        ruler.extend([[x, ruler_y], [x, ruler_y - 0.05 * span], [x, ruler_y]]);
    }
    plot_ui.line(Line::new("decision", PlotPoints::new(steps)).color(palette.decision).width(1.5).allow_band(false));
    plot_ui.line(Line::new("chip boundaries", PlotPoints::new(ruler)).color(palette.chip_edge).allow_band(false));
}

/// Frames: a band above the signal, green or red by the CRC, with the ID and (zoomed in) the bits.
fn frames_ui(plot_ui: &mut egui_plot::PlotUi<'_>, frames: &[FrameMark], d: &Drawn, palette: Palette) {
    let (fs, span) = (d.fs, d.hi - d.lo);
    let (band_lo, band_hi) = (d.hi + 0.05 * span, d.hi + 0.25 * span);
    for f in frames.iter().filter(|f| d.visible(f.start_sample / fs, f.end_sample / fs)) {
        let (a, b) = (f.start_sample / fs, f.end_sample / fs);
        let colour = if f.crc_ok { palette.frame_ok } else { palette.frame_bad };
        let rect = vec![[a, band_lo], [b, band_lo], [b, band_hi], [a, band_hi]];
        plot_ui.polygon(
            Polygon::new("frames", PlotPoints::new(rect)).fill_color(colour.gamma_multiply(0.25)).stroke((1.0, colour)),
        );
        let bit_px = f.bits.first().map_or(0.0, |bit| (bit.end_sample - bit.start_sample) / fs * d.px_per_s);
        if (b - a) * d.px_per_s > 40.0 {
            let label = format!("{}{}", f.id, if f.crc_ok { "" } else { " CRC bad" });
            plot_ui
                .text(Text::new("frames", PlotPoint::new(0.5 * (a + b), band_hi + 0.06 * span), label).color(colour));
        }
        if bit_px >= MIN_PX_PER_BIT {
            for bit in &f.bits {
                let x = 0.5 * (bit.start_sample + bit.end_sample) / fs;
                let text = if bit.bit { "1" } else { "0" };
                plot_ui.text(Text::new("bits", PlotPoint::new(x, 0.5 * (band_lo + band_hi)), text).color(colour));
            }
        }
    }
}

/// Min/max decimation of the samples between `from_s` and `to_s` into `buckets` columns: two points a
/// column, `(t, min)` then `(t, max)`, which a line draws as the signal's envelope. With fewer samples than
/// columns, the samples themselves.
pub fn envelope(window: &Window, from_s: f64, to_s: f64, buckets: usize, out: &mut Vec<[f64; 2]>) {
    out.clear();
    let fs = window.sample_rate_hz;
    if window.samples.is_empty() || fs <= 0.0 || to_s <= from_s {
        return;
    }
    let first = window.first_sample as f64;
    let a = ((from_s * fs).floor() - first).max(0.0) as usize;
    let b = (((to_s * fs).ceil() - first).max(0.0) as usize + 1).min(window.samples.len());
    if a >= b {
        return;
    }
    let samples = &window.samples[a..b];
    let t = |i: usize| (first + (a + i) as f64) / fs;
    let buckets = buckets.max(1);
    if samples.len() <= 2 * buckets {
        out.extend(samples.iter().enumerate().map(|(i, &x)| [t(i), f64::from(x)]));
        return;
    }
    let per = samples.len() as f64 / buckets as f64;
    for k in 0..buckets {
        let (i0, i1) = ((k as f64 * per) as usize, (((k + 1) as f64 * per) as usize).min(samples.len()));
        let Some(part) = samples.get(i0..i1).filter(|p| !p.is_empty()) else { continue };
        let (lo, hi) = part.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        let tk = t(i0);
        out.push([tk, f64::from(lo)]);
        out.push([tk, f64::from(hi)]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gui::session::data::ramp;

    #[test]
    fn envelope_keeps_every_extreme_and_few_points() {
        let mut w = ramp(10_000);
        w.samples[5_000] = 3.0;
        w.samples[7_777] = -2.0;
        let mut out = Vec::new();
        envelope(&w, w.start_s(), w.end_s(), 800, &mut out);
        assert!(out.len() <= 1600);
        let max = out.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        let min = out.iter().map(|p| p[1]).fold(f64::MAX, f64::min);
        assert_eq!((max, min), (3.0, -2.0));
        assert!(out.windows(2).all(|p| p[0][0] <= p[1][0]), "time goes forward");
        // Zoomed in, the samples themselves.
        envelope(&w, 1.0, 1.01, 800, &mut out);
        assert_eq!(out.len(), 11);
        assert!((out[0][0] - 1.0).abs() < 1e-12 && (out[0][1] - 0.05).abs() < 1e-6, "{:?}", out[0]);
        envelope(&Window::default(), 0.0, 1.0, 10, &mut out);
        assert!(out.is_empty());
    }
}
