//! The status bar: the capture's state (and its restart after a failure), dropped samples (always shown),
//! the UI's frame time and the detection delay, and the last notice.

use crate::gui::context::Notice;
use crate::gui::session::{Session, SessionCommand, Status};
use crate::gui::settings::Settings;
use crate::gui::theme::Palette;

pub fn ui(
    ui: &mut egui::Ui,
    session: &Session,
    settings: &Settings,
    notice: Option<&Notice>,
) -> Option<SessionCommand> {
    let mut command = None;
    ui.horizontal_wrapped(|ui| {
        command = status_ui(ui, session, settings);
        ui.separator();
        let palette = Palette::of(ui);
        let dropped = session.dropped_samples();
        let text = format!("dropped samples: {dropped}");
        if dropped > 0 {
            ui.colored_label(palette.warning, text)
        } else {
            ui.label(text)
        };
        if let Some((median, max)) = session.perf().frame_stats() {
            ui.separator();
            ui.label(format!("frame {median:.1} ms (max {max:.1})"));
        }
        if let Some((median, max)) = session.perf().delay_stats() {
            ui.separator();
            ui.label(format!("frame to table {median:.0} ms (max {max:.0})"));
        }
        if let Some(notice) = notice {
            ui.separator();
            if notice.is_error {
                ui.colored_label(palette.warning, &notice.text)
            } else {
                ui.label(&notice.text)
            };
        }
    });
    command
}

/// The capture's state; Restart where it failed or went silent.
fn status_ui(ui: &mut egui::Ui, session: &Session, settings: &Settings) -> Option<SessionCommand> {
    let palette = Palette::of(ui);
    match session.status() {
        Status::Stopped => {
            ui.label("Stopped.");
        }
        Status::Starting => {
            ui.label("Starting...");
        }
        Status::Running { device, sample_rate_hz, channels } => {
            ui.label(format!("{device} · {sample_rate_hz} Hz · channel {} of {channels}", settings.channel));
            if let Some(silent_s) = session.stalled_s(settings) {
                ui.colored_label(
                    palette.warning,
                    format!("no samples for {silent_s:.0} s: is the device still there?"),
                );
                if ui.button("Restart").clicked() {
                    return Some(SessionCommand::Restart);
                }
            }
        }
        Status::Failed(message) => {
            ui.colored_label(palette.clip, format!("Capture stopped: {message}"));
            if ui.button("Restart").clicked() {
                return Some(SessionCommand::Restart);
            }
        }
    }
    None
}
