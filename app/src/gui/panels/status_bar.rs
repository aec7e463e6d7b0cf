//! The status bar: the capture's state (and its restart after a failure), dropped samples (always shown),
//! the UI's frame time and the detection delay, and the last notice.

use crate::gui::theme::Palette;
use crate::gui::{Command, LumiApp, Status};

pub fn ui(ui: &mut egui::Ui, app: &LumiApp, commands: &mut Vec<Command>) {
    let palette = Palette::of(ui);
    ui.horizontal_wrapped(|ui| {
        match &app.status {
            Status::Stopped => {
                ui.label("Stopped.");
            }
            Status::Starting => {
                ui.label("Starting...");
            }
            Status::Running { device, sample_rate_hz, channels } => {
                ui.label(format!("{device} · {sample_rate_hz} Hz · channel {} of {channels}", app.settings.channel));
                if let Some(silent_s) = app.stalled_s() {
                    ui.colored_label(
                        palette.warning,
                        format!("no samples for {silent_s:.0} s: is the device still there?"),
                    );
                    if ui.button("Restart").clicked() {
                        commands.push(Command::Restart);
                    }
                }
            }
            Status::Failed(message) => {
                ui.colored_label(palette.clip, format!("Capture stopped: {message}"));
                if ui.button("Restart").clicked() {
                    commands.push(Command::Restart);
                }
            }
        }
        ui.separator();
        let dropped = app.dropped_samples();
        let text = format!("dropped samples: {dropped}");
        if dropped > 0 {
            ui.colored_label(palette.warning, text)
        } else {
            ui.label(text)
        };
        if let Some((median, max)) = app.perf.frame_stats() {
            ui.separator();
            ui.label(format!("frame {median:.1} ms (max {max:.1})"));
        }
        if let Some((median, max)) = app.perf.delay_stats() {
            ui.separator();
            ui.label(format!("frame to table {median:.0} ms (max {max:.0})"));
        }
        if let Some((message, is_error)) = &app.notice {
            ui.separator();
            if *is_error {
                ui.colored_label(palette.warning, message)
            } else {
                ui.label(message)
            };
        }
    });
}
