//! The status bar: the capture's state (and its restart after a failure), dropped samples (always shown),
//! the UI's frame time and the detection delay, and the last notice.

use crate::gui::context::Notice;
use crate::gui::session::{Session, SessionCommand, Status};
use crate::gui::settings::Settings;
use crate::gui::theme::Palette;

/// What each figure means, for its tooltip.
pub const SOURCE_HELP: &str = "The source playing, the rate it delivers samples at, and the channel decoded \
(counted from 0) of the channels it delivers.";
pub const DROPPED_HELP: &str = "Samples the sound card delivered that the decoder could not take in time (its \
buffer was full), since the capture started. Above 0, frames were lost: close other programs or lower \
the sample rate.";
pub const FRAME_HELP: &str = "CPU time this window spends drawing a frame, milliseconds: the median and the \
longest of the last 600 frames. Under 16 ms keeps up with a 60 Hz screen.";
pub const DELAY_HELP: &str = "Latency from the last sample of a beacon's frame arriving to its row in the table \
of beacons heard, milliseconds: the median and the longest of the last 600 detections.";

pub fn ui(
    ui: &mut egui::Ui,
    session: &Session,
    settings: &Settings,
    notice: Option<&Notice>,
) -> Option<SessionCommand> {
    let mut command = None;
    // One line, so the bar never grows over the view: a long notice is cut at the window's edge, whole on
    // hover.
    ui.horizontal(|ui| {
        command = status_ui(ui, session, settings);
        ui.separator();
        let palette = Palette::of(ui);
        let dropped = session.dropped_samples();
        let text = format!("dropped samples: {dropped}");
        if dropped > 0 { ui.colored_label(palette.warning, text) } else { ui.label(text) }.on_hover_text(DROPPED_HELP);
        if let Some((median, max)) = session.perf().frame_stats() {
            ui.separator();
            ui.label(format!("frame {median:.1} ms (max {max:.1})")).on_hover_text(FRAME_HELP);
        }
        if let Some((median, max)) = session.perf().delay_stats() {
            ui.separator();
            ui.label(format!("frame to table {median:.0} ms (max {max:.0})")).on_hover_text(DELAY_HELP);
        }
        if let Some(notice) = notice {
            ui.separator();
            let text = egui::RichText::new(&notice.text);
            let text = if notice.is_error { text.color(palette.warning) } else { text };
            ui.add(egui::Label::new(text).truncate());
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
            // A listed device by its plain name, as the source panel shows it.
            let listed =
                session.devices().and_then(|d| d.as_ref().ok()).and_then(|l| l.iter().find(|d| &d.name == device));
            let (shown, raw) = match listed {
                Some(d) => (super::devices::plain_name(&d.id, &d.name).0, format!("\n\n{}\n{}", d.name, d.id)),
                None => (device.clone(), String::new()),
            };
            ui.label(format!("{shown} · {sample_rate_hz} Hz · channel {} of {channels}", settings.channel))
                .on_hover_text(format!("{SOURCE_HELP}{raw}"));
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

#[cfg(test)]
mod tests {
    use egui_kittest::Harness;
    use egui_kittest::kittest::Queryable;

    use super::*;

    #[test]
    fn a_figure_says_what_it_means_when_hovered() {
        let (session, settings) = (Session::default(), Settings::default());
        let mut h = Harness::new_ui_state(
            |ui, (): &mut ()| {
                let _ = super::ui(ui, &session, &settings, None);
            },
            (),
        );
        h.get_by_label("dropped samples: 0").hover();
        // Past egui's tooltip delay (half a second, at 60 frames a second).
        h.run_steps(60);
        h.get_by_label(DROPPED_HELP);
    }
}
