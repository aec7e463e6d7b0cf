//! The live view: the scrolling waveform with the decoder's chips and frames over it, the window length,
//! the level meter with its clipping light, the measured chip rate, freeze and record.

pub mod debugger;

use crate::gui::Command;
use crate::gui::session::data::{BeaconTable, Meter, Window};
use crate::gui::settings::{Settings, WINDOW_RANGE_S};
use crate::gui::theme::Palette;
use crate::gui::widgets::waveform::{PlotOptions, waveform_ui};

/// The meter's scale, dBFS.
const METER_FLOOR_DBFS: f64 = -60.0;

pub fn ui(
    ui: &mut egui::Ui,
    settings: &mut Settings,
    live: &Window,
    meter: &Meter,
    table: &BeaconTable,
    recording: bool,
    scratch: &mut Vec<[f64; 2]>,
) -> Option<Command> {
    let mut command = None;
    ui.horizontal_wrapped(|ui| {
        if ui.button("Freeze").on_hover_text("Space: hold this window for the decode debugger").clicked() {
            command = Some(Command::Freeze);
        }
        let record = if recording { "Stop recording" } else { "Record" };
        let button = egui::Button::new(record).selected(recording);
        if ui.add(button).on_hover_text("Ctrl+R: record the capture to a WAV file").clicked() {
            command = Some(Command::ToggleRecording);
        }
        ui.separator();
        let (lo, hi) = WINDOW_RANGE_S;
        ui.add(
            egui::Slider::new(&mut settings.window_s, lo..=hi)
                .logarithmic(true)
                .text("window")
                .custom_formatter(|s, _| format_duration(s)),
        );
        ui.separator();
        meter_ui(ui, meter, live.end_s());
        ui.separator();
        match table.latest_chip_rate_hz() {
            Some(hz) => ui.label(format!("chip rate {hz:.1} chips/s")),
            None => ui.label(format!("chip rate {:.0} chips/s (nominal)", settings.chip_rate_hz)),
        };
    });
    let (to, from) = (live.end_s(), live.end_s() - settings.window_s);
    let half_span = live.samples.iter().fold(1e-3f32, |m, &x| m.max(x.abs()));
    let options = PlotOptions {
        follow: Some((from, to, f64::from(half_span))),
        reset_to: None,
        cursors: None,
        height: ui.available_height().max(120.0),
    };
    let frames = lumisurvey_core::audio::frame_marks(
        &live.chips,
        &live.detections,
        live.sample_rate_hz,
        settings.pattern_bits,
        0.0,
    );
    waveform_ui(ui, "live", live, &frames, options, scratch);
    command
}

fn meter_ui(ui: &mut egui::Ui, meter: &Meter, now_s: f64) {
    let palette = Palette::of(ui);
    let fraction = ((meter.peak_dbfs - METER_FLOOR_DBFS) / -METER_FLOOR_DBFS).clamp(0.0, 1.0) as f32;
    let colour = if meter.peak_dbfs > -6.0 { palette.meter_hot } else { palette.meter };
    ui.label("level");
    ui.add(
        egui::ProgressBar::new(fraction)
            .desired_width(120.0)
            .fill(colour)
            .text(format!("peak {:.1} dBFS", meter.peak_dbfs)),
    )
    .on_hover_text(format!("RMS {:.1} dBFS over the last 100 ms", meter.rms_dbfs));
    if meter.is_clipping(now_s) {
        ui.colored_label(palette.clip, "CLIP");
    } else {
        ui.colored_label(palette.dim, "clip");
    }
}

/// `12.5 ms`, `1.20 s`.
pub fn format_duration(seconds: f64) -> String {
    if seconds < 1.0 { format!("{:.1} ms", seconds * 1e3) } else { format!("{seconds:.2} s") }
}
