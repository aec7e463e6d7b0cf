//! The waveform as a logic analyser stacks it (PulseView): the signal with its amplitude axis on top and,
//! under it on the same time axis, rows of their own ([`rows`]) for the chips, the chip clock and each
//! beacon's frames. The caller says which time and amplitude range to show; the mouse's gestures come back
//! ([`navigation`]) for it to apply. Only what is visible is built, decimated to the plot's width. The
//! amplitude axis has a fixed width, so the plot never shifts sideways as its labels change.

pub mod navigation;
pub mod rows;

use egui_plot::{HoverPosition, Line, Plot, PlotPoint, PlotPoints, Polygon, Text, VLine};
use lumisurvey_core::audio::FrameMark;

use crate::gui::session::data::Window;
use crate::gui::theme::Palette;
pub use navigation::{Gesture, SteadyRange, TimeView};
use rows::{RowsResponse, rows_ui};

/// The amplitude axis's width, and the rows' label column's: points.
const Y_AXIS_PX: f32 = 64.0;
/// The signal plot is never shorter than this, points.
const MIN_SIGNAL_PX: f32 = 80.0;
/// A residual under the signal takes this share of their height, and never less than this, points.
const RESIDUAL_SHARE: f32 = 0.4;
const MIN_RESIDUAL_PX: f32 = 60.0;

/// What to draw: a time range, the amplitude shown (`-half..half`), the cursors and a frame to mark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shown {
    pub from_s: f64,
    pub to_s: f64,
    pub half: f64,
    pub cursors: Option<(f64, f64)>,
    /// An index into the frames, drawn marked.
    pub selected: Option<usize>,
    /// The height for the signal and its rows together, points.
    pub height: f32,
}

/// What the mouse did, and where the signal was drawn (for a label over it).
pub struct WaveformResponse {
    pub gestures: Vec<Gesture>,
    /// A frame clicked on its row.
    pub clicked_frame: Option<usize>,
    pub signal_rect: egui::Rect,
}

/// What is on screen: the time range drawn and the scale.
#[derive(Debug, Clone, Copy)]
pub struct Drawn {
    from_s: f64,
    to_s: f64,
    fs: f64,
    px_per_s: f64,
    cursors: Option<(f64, f64)>,
}

impl Drawn {
    fn visible(&self, a_s: f64, b_s: f64) -> bool {
        b_s >= self.from_s && a_s <= self.to_s
    }
}

/// A plot with the plot's own zoom, pan and reset off (the gestures are read by [`navigation`]), its
/// amplitude axis a fixed width, sharing the time grid of its stack.
fn still_plot(salt: (&str, &str)) -> Plot<'static> {
    Plot::new(salt)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .allow_boxed_zoom(false)
        .allow_double_click_reset(false)
        .allow_axis_zoom_drag(false)
        .y_axis_min_width(Y_AXIS_PX)
        .show_grid([true, false])
}

/// Draws `window` with its `frames` as `shown` says, and under it a `residual` (samples for samples, with
/// its label) if given.
pub fn waveform_ui(
    ui: &mut egui::Ui,
    id: &str,
    (window, residual): (&Window, Option<(&Window, &str)>),
    frames: &[FrameMark],
    shown: Shown,
    scratch: &mut Vec<[f64; 2]>,
) -> WaveformResponse {
    let palette = Palette::of(ui);
    let row_kinds = rows::rows_of(window, frames);
    let rows_px = rows::rows_height(&row_kinds) + rows::TIME_AXIS_PX;
    let traces_px = (shown.height - rows_px).max(MIN_SIGNAL_PX);
    let residual_px = residual.map_or(0.0, |_| (RESIDUAL_SHARE * traces_px).max(MIN_RESIDUAL_PX));
    let signal_px = (traces_px - residual_px).max(MIN_SIGNAL_PX);
    let width_px = f64::from(ui.available_width() - Y_AXIS_PX).max(1.0);
    let (from_s, to_s) = (shown.from_s, shown.to_s.max(shown.from_s + 1e-9));
    let drawn = Drawn {
        from_s,
        to_s,
        fs: window.sample_rate_hz.max(1.0),
        px_per_s: width_px / (to_s - from_s),
        cursors: shown.cursors,
    };
    envelope(window, from_s, to_s, width_px as usize, scratch);
    let box_key = ui.make_persistent_id((id, "box"));
    let boxed: Option<(f64, f64)> = ui.data(|d| d.get_temp(box_key));
    let (signal, residual_plot, rows) = ui
        .scope(|ui| {
            ui.spacing_mut().item_spacing.y = 0.0;
            let signal = signal_plot((id, "signal"), signal_px)
                .show(ui, |p| signal_ui(p, scratch, frames, &drawn, (shown, boxed), palette));
            let residual = residual.map(|(residual, label)| {
                envelope(residual, from_s, to_s, width_px as usize, scratch);
                // The axis says what the trace is; its label (what was taken out) is written in the plot, where
                // a long one does not run into the signal's axis label.
                signal_plot((id, "residual"), residual_px)
                    .y_axis_label("residual")
                    .show(ui, |p| residual_ui(p, scratch, (&drawn, shown.half, label), palette))
            });
            let plot = still_plot((id, "rows")).x_axis_label("capture time (s)").y_axis_label(" ");
            let rows = rows_ui(ui, plot, (window, frames, &row_kinds), &drawn, shown.selected);
            (signal, residual, rows)
        })
        .inner;
    let residual_plot = residual_plot.map(|r| (r.response, r.transform));
    let RowsResponse { plot: rows_plot, clicked_frame } = rows;
    let mut gestures = Vec::new();
    let plots = [(&signal.response, &signal.transform), (&rows_plot.response, &rows_plot.transform)];
    for (response, transform) in plots.into_iter().chain(residual_plot.as_ref().map(|(r, t)| (r, t))) {
        let x_of = |x: f32| transform.value_from_position(egui::pos2(x, 0.0)).x;
        let s_per_px = 1.0 / drawn.px_per_s;
        gestures.extend(navigation::gestures(ui, response, x_of, s_per_px, to_s - from_s));
    }
    if clicked_frame.is_some() {
        gestures.retain(|g| !matches!(g, Gesture::Click { .. }));
    }
    let dragging = signal.response.dragged() || rows_plot.response.dragged();
    if dragging || signal.response.hovered() || rows_plot.response.hovered() {
        ui.ctx().request_repaint();
    }
    let box_zoom = [(&signal.response, &signal.transform), (&rows_plot.response, &rows_plot.transform)]
        .into_iter()
        .find_map(|(r, t)| navigation::box_in_progress(ui, r, |x| t.value_from_position(egui::pos2(x, 0.0)).x));
    ui.data_mut(|d| match box_zoom {
        Some(range) => {
            d.insert_temp(box_key, range);
        }
        None => d.remove::<(f64, f64)>(box_key),
    });
    WaveformResponse { gestures, clicked_frame, signal_rect: signal.response.rect }
}
fn signal_plot(salt: (&str, &str), height: f32) -> Plot<'static> {
    still_plot(salt)
        .height(height)
        .show_axes([false, true])
        .y_axis_label("full scale")
        .y_axis_formatter(|mark, _| {
            let decimals = (-mark.step_size.log10().floor()).clamp(0.0, 6.0) as usize;
            format!("{:.decimals$}", mark.value)
        })
        .label_formatter(|hover| {
            let (HoverPosition::NearDataPoint { position: p, .. } | HoverPosition::Elsewhere { position: p }) = hover;
            Some(format!("{:.6} s\n{:.4} of full scale", p.x, p.y))
        })
}

/// The residual's envelope on the signal's scale, with its label at the top left and the cursors.
fn residual_ui(
    p: &mut egui_plot::PlotUi<'_>,
    scratch: &[[f64; 2]],
    (d, half, label): (&Drawn, f64, &str),
    palette: Palette,
) {
    p.set_plot_bounds_x(d.from_s..=d.to_s);
    p.set_plot_bounds_y(-half..=half);
    let text = egui::RichText::new(label).color(palette.dim);
    p.text(Text::new("residual label", PlotPoint::new(d.from_s, half), text).anchor(egui::Align2::LEFT_TOP));
    p.line(Line::new("residual", PlotPoints::new(scratch.to_vec())).color(palette.decision).width(1.0));
    if let Some((a, b)) = d.cursors {
        p.vline(VLine::new("cursor A", a).color(palette.cursor_a).width(1.5));
        p.vline(VLine::new("cursor B", b).color(palette.cursor_b).width(1.5));
    }
}

/// The samples' envelope, the selected frame's span, the cursors and a right-drag's range.
fn signal_ui(
    p: &mut egui_plot::PlotUi<'_>,
    scratch: &[[f64; 2]],
    frames: &[FrameMark],
    d: &Drawn,
    (shown, boxed): (Shown, Option<(f64, f64)>),
    palette: Palette,
) {
    p.set_plot_bounds_x(d.from_s..=d.to_s);
    p.set_plot_bounds_y(-shown.half..=shown.half);
    let span = |a: f64, b: f64| vec![[a, -shown.half], [b, -shown.half], [b, shown.half], [a, shown.half]];
    if let Some(f) = shown.selected.and_then(|i| frames.get(i)) {
        let colour = if f.crc_ok { palette.frame_ok } else { palette.frame_bad };
        let rect = span(f.start_sample / d.fs, f.end_sample / d.fs);
        p.polygon(
            Polygon::new("selected frame", PlotPoints::new(rect))
                .fill_color(colour.gamma_multiply(0.12))
                .stroke((0.0, colour)),
        );
    }
    if let Some((a, b)) = boxed {
        let rect = span(a.min(b), a.max(b));
        p.polygon(
            Polygon::new("zoom to", PlotPoints::new(rect))
                .fill_color(palette.dim.gamma_multiply(0.25))
                .stroke((1.0, palette.dim)),
        );
    }
    p.line(Line::new("signal", PlotPoints::new(scratch.to_vec())).color(palette.waveform).width(1.0));
    if let Some((a, b)) = d.cursors {
        p.vline(VLine::new("cursor A", a).color(palette.cursor_a).width(1.5));
        p.vline(VLine::new("cursor B", b).color(palette.cursor_b).width(1.5));
    }
}

/// The highest absolute sample between two times, for an amplitude range that holds them.
pub fn peak_between(window: &Window, from_s: f64, to_s: f64) -> f64 {
    f64::from(window.slice_s(from_s, to_s).iter().fold(0f32, |m, &x| m.max(x.abs())))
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
