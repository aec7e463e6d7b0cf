//! Where the waveform looks and how the mouse moves it. The plot's own zoom and pan are off: the mouse's
//! gestures are read here and handed back as [`Gesture`]s, for the caller to apply to its [`TimeView`] (the
//! debugger) or to what it follows (the live view, whose time runs on).
//!
//! - wheel: zoom time around the pointer; Shift+wheel (or a sideways scroll): pan time;
//!   Ctrl+wheel: zoom amplitude;
//! - drag: pan time; right-drag: zoom to the time range dragged over (time only);
//! - double-click: fit; click, Shift+click: place cursor A, B.

use egui::{Event, MouseWheelUnit, PointerButton, Response};

/// One wheel notch zooms by this factor.
const ZOOM_PER_NOTCH: f64 = 1.25;
/// One wheel notch pans this share of the time shown.
const PAN_PER_NOTCH: f64 = 0.1;
/// Points of scrolling that make one notch (a trackpad's or a high-resolution wheel's).
const POINTS_PER_NOTCH: f32 = 50.0;
/// The shortest time range a zoom reaches, seconds (a few samples).
const MIN_SPAN_S: f64 = 1e-4;

/// What the mouse did over the waveform this frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gesture {
    /// Multiply the time range by `factor` (below 1 zooms in), keeping `about_s` where it is.
    ZoomTime { factor: f64, about_s: f64 },
    /// Move the time range later by `by_s`.
    PanTime { by_s: f64 },
    /// Multiply the amplitude range by `factor`.
    ZoomAmplitude { factor: f64 },
    /// Show this time range (a right-drag over it).
    BoxTime { from_s: f64, to_s: f64 },
    /// Fit the whole signal, amplitude back to following the level.
    Fit,
    /// A click at `t_s`, with Shift held or not.
    Click { t_s: f64, shift: bool },
}

/// The time range the debugger shows and the amplitude range, fixed or following the signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeView {
    pub from_s: f64,
    pub to_s: f64,
    /// The amplitude shown is `-half..half`: `None` follows the signal's level ([`SteadyRange`]).
    pub fixed_half: Option<f64>,
}

impl TimeView {
    pub fn new(from_s: f64, to_s: f64) -> Self {
        Self { from_s, to_s: to_s.max(from_s + MIN_SPAN_S), fixed_half: None }
    }

    pub fn span_s(&self) -> f64 {
        self.to_s - self.from_s
    }

    /// Applies `gesture` within `limits` (the time the signal covers; a view never leaves it). A click
    /// and a fit's whole range are the caller's to act on; here a fit only frees the amplitude.
    pub fn apply(&mut self, gesture: Gesture, limits: (f64, f64), auto_half: f64) {
        match gesture {
            Gesture::ZoomTime { factor, about_s } => {
                let span = (self.span_s() * factor).clamp(MIN_SPAN_S, (limits.1 - limits.0).max(MIN_SPAN_S));
                let share = ((about_s - self.from_s) / self.span_s()).clamp(0.0, 1.0);
                self.from_s = about_s - share * span;
                self.to_s = self.from_s + span;
            }
            Gesture::PanTime { by_s } => {
                self.from_s += by_s;
                self.to_s += by_s;
            }
            Gesture::ZoomAmplitude { factor } => {
                self.fixed_half = Some((self.fixed_half.unwrap_or(auto_half) * factor).clamp(1e-6, 1e3));
            }
            Gesture::BoxTime { from_s, to_s } => {
                (self.from_s, self.to_s) = (from_s.min(to_s), from_s.max(to_s).max(from_s.min(to_s) + MIN_SPAN_S));
            }
            Gesture::Fit => {
                (self.from_s, self.to_s) = limits;
                self.fixed_half = None;
            }
            Gesture::Click { .. } => {}
        }
        self.keep_within(limits);
    }

    /// Centres the view on `t_s`, keeping its span.
    pub fn centre_on(&mut self, t_s: f64, limits: (f64, f64)) {
        let half = 0.5 * self.span_s();
        (self.from_s, self.to_s) = (t_s - half, t_s + half);
        self.keep_within(limits);
    }

    fn keep_within(&mut self, (lo, hi): (f64, f64)) {
        let span = self.span_s().min((hi - lo).max(MIN_SPAN_S));
        let from = self.from_s.clamp(lo, (hi - span).max(lo));
        (self.from_s, self.to_s) = (from, from + span);
    }
}

/// An amplitude range that follows the level without jumping every frame: it grows at once to hold the
/// peak (never clipping the trace), on a 1-2-5 scale so the axis keeps its labels, and shrinks a step only
/// once the peak has stayed under the smaller step for [`SteadyRange::SHRINK_AFTER_S`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SteadyRange {
    half: f64,
    smaller_since_s: Option<f64>,
}

impl SteadyRange {
    pub const SHRINK_AFTER_S: f64 = 2.0;

    /// The range's half span at `now_s` for a signal peaking at `peak`.
    pub fn follow(&mut self, peak: f64, now_s: f64) -> f64 {
        let wanted = nice_ceil(1.1 * peak.max(1e-4));
        if wanted >= self.half {
            (self.half, self.smaller_since_s) = (wanted, None);
        } else {
            let since = *self.smaller_since_s.get_or_insert(now_s);
            if now_s - since >= Self::SHRINK_AFTER_S || now_s < since {
                (self.half, self.smaller_since_s) = (wanted, None);
            }
        }
        self.half
    }
}

/// The least of 1, 2, 5 times a power of ten at or above `x` (positive).
pub fn nice_ceil(x: f64) -> f64 {
    let decade = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * decade).find(|&v| v >= x * (1.0 - 1e-12)).unwrap_or(10.0 * decade)
}

/// The gestures of this frame over a plot whose `response` it is, `x_of` mapping a screen x to time and
/// `s_per_px` the time a point of screen is.
pub fn gestures(
    ui: &egui::Ui,
    response: &Response,
    x_of: impl Fn(f32) -> f64,
    s_per_px: f64,
    span_s: f64,
) -> Vec<Gesture> {
    let mut out = Vec::new();
    if let Some(pointer) = response.hover_pos() {
        wheel_gestures(ui, x_of(pointer.x), span_s, &mut out);
    }
    if response.dragged_by(PointerButton::Primary) {
        let dx = f64::from(response.drag_delta().x);
        if dx != 0.0 {
            out.push(Gesture::PanTime { by_s: -dx * s_per_px });
        }
    }
    if response.drag_stopped_by(PointerButton::Secondary) {
        if let (Some(from), Some(to)) = (ui.input(|i| i.pointer.press_origin()), response.interact_pointer_pos()) {
            let (a, b) = (x_of(from.x), x_of(to.x));
            if (b - a).abs() > 2.0 * s_per_px {
                out.push(Gesture::BoxTime { from_s: a, to_s: b });
            }
        }
    }
    if response.double_clicked() || response.triple_clicked() {
        out.push(Gesture::Fit);
    } else if response.clicked() {
        if let Some(pos) = response.interact_pointer_pos() {
            out.push(Gesture::Click { t_s: x_of(pos.x), shift: ui.input(|i| i.modifiers.shift) });
        }
    }
    out
}

/// The right-drag in progress, as a time range, to shade.
pub fn box_in_progress(ui: &egui::Ui, response: &Response, x_of: impl Fn(f32) -> f64) -> Option<(f64, f64)> {
    if !response.dragged_by(PointerButton::Secondary) {
        return None;
    }
    let from = ui.input(|i| i.pointer.press_origin())?;
    let to = response.interact_pointer_pos()?;
    Some((x_of(from.x), x_of(to.x)))
}

/// The wheel's notches this frame, read from the raw events so that the plot's own handling (off) and
/// egui's smoothing do not get between them and the view.
fn wheel_gestures(ui: &egui::Ui, pointer_s: f64, span_s: f64, out: &mut Vec<Gesture>) {
    ui.input(|i| {
        for event in &i.events {
            let Event::MouseWheel { unit, delta, modifiers, .. } = event else { continue };
            let per_notch = match unit {
                MouseWheelUnit::Point => POINTS_PER_NOTCH,
                MouseWheelUnit::Line => 1.0,
                MouseWheelUnit::Page => 0.1,
            };
            let sideways = delta.x.abs() > delta.y.abs();
            let notches = f64::from(if sideways { delta.x } else { delta.y } / per_notch);
            if notches == 0.0 {
                continue;
            }
            // Up (content down, positive) zooms in, as in PulseView and a map.
            if modifiers.command || modifiers.ctrl {
                out.push(Gesture::ZoomAmplitude { factor: ZOOM_PER_NOTCH.powf(-notches) });
            } else if modifiers.shift || sideways {
                out.push(Gesture::PanTime { by_s: -notches * PAN_PER_NOTCH * span_s });
            } else {
                out.push(Gesture::ZoomTime { factor: ZOOM_PER_NOTCH.powf(-notches), about_s: pointer_s });
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zooming_time_keeps_the_pointed_time_in_place_and_stays_within_the_signal() {
        let mut view = TimeView::new(0.0, 1.0);
        view.apply(Gesture::ZoomTime { factor: 0.5, about_s: 0.8 }, (0.0, 1.0), 0.1);
        assert!((view.from_s - 0.4).abs() < 1e-12 && (view.to_s - 0.9).abs() < 1e-12, "{view:?}");
        view.apply(Gesture::PanTime { by_s: 1.0 }, (0.0, 1.0), 0.1);
        assert!((view.from_s - 0.5).abs() < 1e-12 && (view.to_s - 1.0).abs() < 1e-12, "{view:?}");
        view.apply(Gesture::ZoomTime { factor: 100.0, about_s: 0.7 }, (0.0, 1.0), 0.1);
        assert_eq!((view.from_s, view.to_s), (0.0, 1.0));
        view.apply(Gesture::ZoomAmplitude { factor: 0.5 }, (0.0, 1.0), 0.1);
        assert_eq!(view.fixed_half, Some(0.05));
        view.apply(Gesture::BoxTime { from_s: 0.6, to_s: 0.2 }, (0.0, 1.0), 0.1);
        assert_eq!((view.from_s, view.to_s, view.fixed_half), (0.2, 0.6, Some(0.05)));
        view.apply(Gesture::Fit, (0.0, 1.0), 0.1);
        assert_eq!((view.from_s, view.to_s, view.fixed_half), (0.0, 1.0, None));
    }

    #[test]
    fn the_steady_range_grows_at_once_and_shrinks_only_after_a_while() {
        assert_eq!([0.013, 0.2, 0.21, 0.9, 1.0].map(nice_ceil), [0.02, 0.2, 0.5, 1.0, 1.0]);
        let mut range = SteadyRange::default();
        assert_eq!(range.follow(0.1, 0.0), 0.2);
        assert_eq!(range.follow(0.4, 0.1), 0.5, "grows at once");
        assert_eq!(range.follow(0.1, 0.2), 0.5, "holds");
        assert_eq!(range.follow(0.12, 1.0), 0.5);
        assert_eq!(range.follow(0.1, 2.3), 0.2, "shrinks after two seconds under");
    }
}
