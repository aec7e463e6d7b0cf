//! The decode debugger, on a frozen window: the waveform with its rows (chips, clock, each beacon's
//! frames), moved by the mouse; two cursors with the time between them, its inverse and the sample count;
//! the list of the window's frames (a click centres one; a CRC-bad frame with its wrong bits marked); the
//! paper decoder's score over start points, the spectrum, a chip-rate guess, and exports.

use egui_plot::{Line, Plot, PlotPoints, VLine};
use lumisurvey_core::audio::{FrameMark, MoreChipRates};
use lumisurvey_core::frame::Mode;

use super::frozen::{Analysis, Frozen, Residual};
use super::{LiveAction, LiveCommand, format_duration};
use crate::gui::actions::Action;
use crate::gui::context::Outbox;
use crate::gui::session::data::Window;
use crate::gui::theme::Palette;
use crate::gui::widgets::waveform::{Gesture, Shown, TimeView, waveform_ui};
use crate::words::count;

/// The debugger's own state: where the cursors are, the time and amplitude shown, the frame selected.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Debugger {
    /// Cursor positions, capture time in seconds.
    pub cursor_a_s: f64,
    pub cursor_b_s: f64,
    pub view: TimeView,
    /// The cursors before the last click: a double-click's first click moved them, and the fit puts them
    /// back.
    before_click: Option<(f64, f64)>,
    /// An index into the frozen window's frames.
    pub selected: Option<usize>,
    /// The frame list and the details under the plot are shown; closed, the plot takes their room.
    pub details_open: bool,
    /// Where the signal was drawn last frame (for a test's pointer).
    pub signal_rect: Option<egui::Rect>,
}

impl Default for Debugger {
    fn default() -> Self {
        Self {
            cursor_a_s: 0.0,
            cursor_b_s: 0.0,
            view: TimeView::new(0.0, 1.0),
            before_click: None,
            selected: None,
            details_open: true,
            signal_rect: None,
        }
    }
}

/// What the two cursors measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CursorReading {
    pub dt_s: f64,
    pub samples: i64,
}

impl CursorReading {
    pub fn text(&self) -> String {
        let inverse = if self.dt_s.abs() > 0.0 { format!("{:.2} Hz", 1.0 / self.dt_s.abs()) } else { "inf".into() };
        format!("Δt = {} · 1/Δt = {inverse} · {} samples", format_duration(self.dt_s.abs()), self.samples.abs())
    }
}

/// What the mouse does in the debugger, said under its toolbar and in the Help window.
pub const MOUSE_HINT: &str = "wheel: zoom time · Shift+wheel or drag: pan · Ctrl+wheel: amplitude · right-drag: zoom to a time range · double-click: fit · click / Shift+click: cursor A / B";

impl Debugger {
    /// Shows the last `view_s` of the frozen window, with the cursors a third and two thirds into it.
    pub fn reset(&mut self, window: &Window, view_s: f64) {
        let b = window.end_s();
        let a = (b - view_s).max(window.start_s());
        self.cursor_a_s = a + (b - a) / 3.0;
        self.cursor_b_s = a + 2.0 * (b - a) / 3.0;
        self.view = TimeView::new(a, b);
        (self.before_click, self.selected) = (None, None);
    }

    pub fn reading(&self, sample_rate_hz: f64) -> CursorReading {
        let dt_s = self.cursor_b_s - self.cursor_a_s;
        CursorReading { dt_s, samples: (dt_s * sample_rate_hz).round() as i64 }
    }

    /// Applies the mouse's `gesture` over `frozen`.
    pub fn apply(&mut self, gesture: Gesture, frozen: &Frozen) {
        let limits = (frozen.window.start_s(), frozen.window.end_s());
        match gesture {
            Gesture::Click { t_s, shift } => {
                self.before_click = Some((self.cursor_a_s, self.cursor_b_s));
                if shift { self.cursor_b_s = t_s } else { self.cursor_a_s = t_s }
            }
            Gesture::Fit => {
                if let Some((a, b)) = self.before_click.take() {
                    (self.cursor_a_s, self.cursor_b_s) = (a, b);
                }
                self.view.apply(gesture, limits, frozen.auto_half());
            }
            _ => self.view.apply(gesture, limits, frozen.auto_half()),
        }
    }

    /// Shows the time between the cursors (with a little room on each side).
    pub fn zoom_to_cursors(&mut self, frozen: &Frozen) {
        let (a, b) = (self.cursor_a_s.min(self.cursor_b_s), self.cursor_a_s.max(self.cursor_b_s));
        let room = 0.05 * (b - a);
        let limits = (frozen.window.start_s(), frozen.window.end_s());
        self.view.apply(Gesture::BoxTime { from_s: a - room, to_s: b + room }, limits, frozen.auto_half());
    }

    /// Selects frame `i` and centres the plot on it.
    pub fn select(&mut self, i: usize, frozen: &Frozen) {
        let Some(f) = frozen.frames().get(i) else { return };
        let fs = frozen.window.sample_rate_hz.max(1.0);
        let limits = (frozen.window.start_s(), frozen.window.end_s());
        self.view.centre_on(0.5 * (f.start_sample + f.end_sample) / fs, limits);
        self.selected = Some(i);
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, frozen: &Frozen, scratch: &mut Vec<[f64; 2]>, out: &mut Outbox) {
        toolbar_ui(ui, frozen, out);
        self.cursors_ui(ui, &frozen.window, out);
        let details_px = if self.details_open { (ui.available_height() * 0.38).max(120.0) } else { 28.0 };
        self.plot_ui(ui, frozen, scratch, (ui.available_height() - details_px).max(160.0));
        let toggle = if self.details_open { "Hide the frames and details" } else { "Show the frames and details" };
        if ui
            .selectable_label(self.details_open, toggle)
            .on_hover_text("show or hide the frame list, the paper decoder's score and the spectrum")
            .clicked()
        {
            self.details_open = !self.details_open;
        }
        if !self.details_open {
            return;
        }
        egui::ScrollArea::vertical().id_salt("debugger details").auto_shrink(false).show(ui, |ui| {
            match &frozen.analysis {
                Some(analysis) => {
                    if let Some(i) = frame_list_ui(ui, frozen, analysis, self.selected) {
                        self.select(i, frozen);
                    }
                    details_ui(ui, frozen, analysis);
                }
                None => {
                    ui.horizontal(|ui| {
                        ui.spinner();
                        ui.label("Finding the frames...");
                    });
                }
            }
        });
    }

    fn cursors_ui(&mut self, ui: &mut egui::Ui, window: &Window, out: &mut Outbox) {
        let palette = Palette::of(ui);
        ui.horizontal_wrapped(|ui| {
            let (lo, hi) = (window.start_s(), window.end_s());
            let speed = (hi - lo) / 1000.0;
            for (name, colour, value) in [
                ("Cursor A", palette.cursor_a, &mut self.cursor_a_s),
                ("Cursor B", palette.cursor_b, &mut self.cursor_b_s),
            ] {
                let label = ui.colored_label(colour, name);
                ui.add(egui::DragValue::new(value).range(lo..=hi).speed(speed).max_decimals(6).suffix(" s"))
                    .labelled_by(label.id);
            }
            ui.label(self.reading(window.sample_rate_hz).text());
            for (text, action, command) in [
                ("Zoom to cursors", LiveAction::ZoomToCursors, LiveCommand::ZoomToCursors),
                ("Fit", LiveAction::Fit, LiveCommand::Fit),
            ] {
                if ui.button(text).on_hover_text(Action::Live(action).hover_text()).clicked() {
                    out.ask(command);
                }
            }
        });
        ui.label(egui::RichText::new(MOUSE_HINT).color(palette.dim).small());
    }

    /// The waveform and its rows, `height` tall, moved by the mouse.
    fn plot_ui(&mut self, ui: &mut egui::Ui, frozen: &Frozen, scratch: &mut Vec<[f64; 2]>, height: f32) {
        let shown = Shown {
            from_s: self.view.from_s,
            to_s: self.view.to_s,
            half: self.view.fixed_half.unwrap_or_else(|| frozen.auto_half()),
            cursors: Some((self.cursor_a_s, self.cursor_b_s)),
            selected: self.selected,
            height,
        };
        let residual = frozen.analysis.as_ref().and_then(|a| a.residual.as_ref());
        let label = residual.map(Residual::label).unwrap_or_default();
        let traces = (&*frozen.window, residual.map(|r| (&r.window, label.as_str())));
        let response = waveform_ui(ui, "debugger", traces, frozen.frames(), shown, scratch);
        for gesture in response.gestures {
            self.apply(gesture, frozen);
        }
        if let Some(i) = response.clicked_frame {
            self.selected = Some(i);
        }
        self.signal_rect = Some(response.signal_rect);
    }
}

/// The frames inside the frozen window, a row each: its start, ID, CRC verdict and bits, a bad frame's bits
/// that differ from its beacon's good frame marked. Returns the row clicked.
fn frame_list_ui(ui: &mut egui::Ui, frozen: &Frozen, analysis: &Analysis, selected: Option<usize>) -> Option<usize> {
    let palette = Palette::of(ui);
    let fs = frozen.window.sample_rate_hz;
    let bad = analysis.frames.iter().filter(|f| !f.crc_ok).count();
    let title = format!("Frames ({} good, {bad} CRC bad)", analysis.frames.len() - bad);
    let mut clicked = None;
    egui::CollapsingHeader::new(title).id_salt("frames").default_open(true).show(ui, |ui| {
        if analysis.frames.is_empty() {
            ui.colored_label(palette.dim, "No frame in this window.");
        }
        for (i, f) in analysis.frames.iter().enumerate() {
            let job = frame_row(f, fs, palette, ui.visuals().text_color());
            let row = ui.add(egui::Button::selectable(selected == Some(i), job).frame_when_inactive(false));
            if row.on_hover_text("centre the plot on this frame").clicked() {
                clicked = Some(i);
            }
        }
    });
    clicked
}

/// A frame's row as text: `  0.123456 s  0x1234  CRC ok   0001 0010 ...`, the wrong bits marked.
pub fn frame_row(f: &FrameMark, fs: f64, palette: Palette, text: egui::Color32) -> egui::text::LayoutJob {
    let font = egui::FontId::monospace(13.0);
    let colour = if f.crc_ok { palette.frame_ok } else { palette.frame_bad };
    let plain = |c: egui::Color32| egui::TextFormat { font_id: font.clone(), color: c, ..Default::default() };
    let mut job = egui::text::LayoutJob::default();
    let verdict = if f.crc_ok { "CRC ok " } else { "CRC bad" };
    job.append(&format!("{:10.6} s  {:<8} {verdict}  ", f.start_sample / fs, f.id_text()), 0.0, plain(colour));
    for (k, bit) in f.bits.iter().enumerate() {
        if k > 0 && k % 8 == 0 {
            job.append(" ", 0.0, plain(text));
        }
        let digit = if bit.bit { "1" } else { "0" };
        if f.wrong_bits.contains(&k) {
            let marked = egui::TextFormat {
                background: palette.warning.gamma_multiply(0.35),
                underline: egui::Stroke::new(1.5, palette.warning),
                ..plain(palette.warning)
            };
            job.append(digit, 0.0, marked);
        } else {
            job.append(digit, 0.0, plain(text));
        }
    }
    if !f.wrong_bits.is_empty() {
        let off = count(f.wrong_bits.len(), "bit", "bits");
        job.append(&format!("  {off} off the nearest good frame"), 0.0, plain(palette.warning));
    }
    job
}

/// Resume, what is frozen, the chip-rate guess and the exports.
fn toolbar_ui(ui: &mut egui::Ui, frozen: &Frozen, out: &mut Outbox) {
    let palette = Palette::of(ui);
    let window = &frozen.window;
    let button = |ui: &mut egui::Ui, text: &str, action: LiveAction| {
        ui.button(text).on_hover_text(Action::Live(action).hover_text()).clicked()
    };
    ui.horizontal_wrapped(|ui| {
        if button(ui, "Resume", LiveAction::FreezeOrResume) {
            out.ask(LiveCommand::Resume);
        }
        let frames = frozen
            .analysis
            .as_ref()
            .map_or_else(|| "frames being found".into(), |a| format!("{} frames", a.frames.len()));
        ui.label(format!(
            "Frozen: {} from {:.3} s, {} samples at {} Hz, {frames}",
            format_duration(window.end_s() - window.start_s()),
            window.start_s(),
            window.samples.len(),
            window.sample_rate_hz,
        ));
        ui.separator();
        if button(ui, "Guess chip rate", LiveAction::GuessChipRate) {
            out.ask(LiveCommand::GuessChipRate);
        }
        match &frozen.guessed_chip_rates_hz {
            _ if frozen.guessing => {
                ui.spinner();
            }
            Some(rates) if !rates.is_empty() => {
                let written: Vec<String> = rates.iter().map(|hz| format!("{hz:.1}")).collect();
                ui.label(format!("{} chips/s", written.join(", ")));
                let (use_label, hover) = match rates.len() {
                    1 => ("Use it", "Set the decoder's chip rate and restart"),
                    _ => ("Use them", "Decode at these chip rates, strongest first, and restart"),
                };
                if ui.button(use_label).on_hover_text(hover).clicked() {
                    let more = MoreChipRates::new(&rates[1..]).unwrap_or_default();
                    out.ask(LiveCommand::UseChipRates(rates[0], more));
                }
            }
            Some(_) => {
                ui.colored_label(palette.warning, "none found");
            }
            None => {}
        }
        ui.separator();
        if button(ui, "Export WAV", LiveAction::ExportWindowWav) {
            out.ask(LiveCommand::ExportWindowWav);
        }
        let analysed = frozen.analysis.is_some();
        let bits = ui.add_enabled(analysed, egui::Button::new("Export bits"));
        if bits.on_hover_text(Action::Live(LiveAction::ExportBits).hover_text()).clicked() {
            out.ask(LiveCommand::ExportBits);
        }
    });
}

/// The paper decoder's score, the spectrum.
fn details_ui(ui: &mut egui::Ui, frozen: &Frozen, analysis: &Analysis) {
    let palette = Palette::of(ui);
    if let Some(paper) = &analysis.paper {
        egui::CollapsingHeader::new("Paper decoder: Eq. 2 score over start points").show(ui, |ui| {
            ui.label(format!(
                "unit {} samples, threshold {:.4}, chosen start point {}",
                paper.unit_samples, paper.threshold, paper.start
            ));
            let points: Vec<[f64; 2]> = paper.scores.iter().enumerate().map(|(n, &s)| [n as f64, s]).collect();
            Plot::new("paper scores").height(140.0).x_axis_label("start point n (samples)").show(ui, |plot_ui| {
                plot_ui.line(Line::new("score", PlotPoints::new(points)).color(palette.waveform));
                plot_ui.vline(VLine::new("chosen", paper.start as f64).color(palette.decision));
            });
        });
    }
    egui::CollapsingHeader::new("Spectrum").default_open(frozen.mode == Mode::Tone).show(ui, |ui| {
        spectrum_ui(ui, frozen, analysis);
    });
}

fn spectrum_ui(ui: &mut egui::Ui, frozen: &Frozen, analysis: &Analysis) {
    let palette = Palette::of(ui);
    let s = &analysis.spectrum;
    // At most a few thousand points: the strongest bin of each group.
    let group = s.amplitude_dbfs.len().div_ceil(4096).max(1);
    let points: Vec<[f64; 2]> = s
        .amplitude_dbfs
        .chunks(group)
        .enumerate()
        .map(|(g, bins)| {
            let (k, a) = bins.iter().enumerate().fold((0, f32::MIN), |m, (k, &a)| if a > m.1 { (k, a) } else { m });
            [s.frequency_hz(g * group + k), f64::from(a)]
        })
        .collect();
    Plot::new("spectrum").height(160.0).x_axis_label("frequency (Hz)").y_axis_label("dBFS").show(ui, |plot_ui| {
        plot_ui.line(Line::new("spectrum", PlotPoints::new(points)).color(palette.waveform));
        for &hz in frozen.guessed_chip_rates_hz.iter().flatten() {
            plot_ui.vline(VLine::new("guessed chip rate", hz).color(palette.decision));
        }
    });
}
