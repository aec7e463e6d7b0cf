//! The decode debugger, on a frozen window: zoom and pan, two cursors with the time between them, its
//! inverse and the sample count, the bits and frames over the waveform (green or red by the CRC), the
//! paper decoder's score over start points, the spectrum, a chip-rate guess, and exports.

use egui_plot::{Line, Plot, PlotPoints, VLine};
use lumisurvey_core::frame::Mode;

use super::frozen::{Analysis, Frozen};
use super::{LiveAction, LiveCommand, format_duration};
use crate::gui::actions::Action;
use crate::gui::context::Outbox;
use crate::gui::session::data::Window;
use crate::gui::theme::Palette;
use crate::gui::widgets::waveform::{PlotOptions, waveform_ui};

/// The debugger's own state: where the cursors are.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Debugger {
    /// Cursor positions, capture time in seconds.
    pub cursor_a_s: f64,
    pub cursor_b_s: f64,
    /// The view to start from after a freeze (the live view's range), once.
    reset_to: Option<(f64, f64)>,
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

impl Debugger {
    /// Shows the last `view_s` of the frozen window, with the cursors a third and two thirds into it.
    pub fn reset(&mut self, window: &Window, view_s: f64) {
        let b = window.end_s();
        let a = (b - view_s).max(window.start_s());
        self.cursor_a_s = a + (b - a) / 3.0;
        self.cursor_b_s = a + 2.0 * (b - a) / 3.0;
        self.reset_to = Some((a, b));
    }

    pub fn reading(&self, sample_rate_hz: f64) -> CursorReading {
        let dt_s = self.cursor_b_s - self.cursor_a_s;
        CursorReading { dt_s, samples: (dt_s * sample_rate_hz).round() as i64 }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, frozen: &Frozen, scratch: &mut Vec<[f64; 2]>, out: &mut Outbox) {
        toolbar_ui(ui, frozen, out);
        self.cursors_ui(ui, &frozen.window);
        self.plot_ui(ui, frozen, scratch);
        egui::ScrollArea::vertical().id_salt("debugger details").show(ui, |ui| match &frozen.analysis {
            Some(analysis) => details_ui(ui, frozen, analysis),
            None => {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("Finding the frames...");
                });
            }
        });
    }

    fn cursors_ui(&mut self, ui: &mut egui::Ui, window: &Window) {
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
            ui.label(egui::RichText::new("(click: A, shift+click: B; drag to pan, scroll to zoom)").color(palette.dim));
        });
    }

    /// The waveform, zoomable; a click places cursor A, a shift+click cursor B.
    fn plot_ui(&mut self, ui: &mut egui::Ui, frozen: &Frozen, scratch: &mut Vec<[f64; 2]>) {
        let options = PlotOptions {
            follow: None,
            reset_to: self.reset_to.take(),
            cursors: Some((self.cursor_a_s, self.cursor_b_s)),
            height: (ui.available_height() * 0.55).max(160.0),
        };
        let response = waveform_ui(ui, "debugger", &frozen.window, frozen.frames(), options, scratch);
        if response.response.clicked() {
            if let Some(pos) = response.response.interact_pointer_pos() {
                let t = response.transform.value_from_position(pos).x;
                if ui.input(|i| i.modifiers.shift) {
                    self.cursor_b_s = t;
                } else {
                    self.cursor_a_s = t;
                }
            }
        }
    }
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
        match frozen.guessed_chip_rate_hz {
            _ if frozen.guessing => {
                ui.spinner();
            }
            Some(Some(hz)) => {
                ui.label(format!("{hz:.1} chips/s"));
                if ui.button("Use it").on_hover_text("Set the decoder's chip rate and restart").clicked() {
                    out.ask(LiveCommand::UseChipRate(hz));
                }
            }
            Some(None) => {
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

/// The frames and their bits, the paper decoder's score, the spectrum.
fn details_ui(ui: &mut egui::Ui, frozen: &Frozen, analysis: &Analysis) {
    let palette = Palette::of(ui);
    let fs = frozen.window.sample_rate_hz;
    egui::CollapsingHeader::new(format!("Frames and bits ({})", analysis.frames.len())).default_open(true).show(
        ui,
        |ui| {
            for f in &analysis.frames {
                let colour = if f.crc_ok { palette.frame_ok } else { palette.frame_bad };
                let verdict = if f.crc_ok { "CRC ok " } else { "CRC bad" };
                let t = f.start_sample / fs;
                let line = format!("{t:10.6} s  {:<12} {verdict}  {}", f.id.to_string(), f.bits_text());
                ui.colored_label(colour, egui::RichText::new(line).monospace());
            }
        },
    );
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
        if let Some(Some(hz)) = frozen.guessed_chip_rate_hz {
            plot_ui.vline(VLine::new("guessed chip rate", hz).color(palette.decision));
        }
    });
}
