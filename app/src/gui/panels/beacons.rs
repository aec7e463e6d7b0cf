//! The table of beacons heard: ID, label from the open survey, frames good and bad, amplitude (with a
//! bar), and when each was last heard.

use std::collections::BTreeMap;

use lumisurvey_core::frame::BeaconId;

use crate::gui::actions::Action;
use crate::gui::session::data::BeaconTable;
use crate::gui::session::{SessionAction, SessionCommand};
use crate::gui::theme::Palette;

/// The amplitude bar's scale, dBFS.
const BAR_RANGE_DBFS: (f64, f64) = (-70.0, 0.0);
/// A beacon not heard for this long is drawn dim.
const STALE_S: f64 = 2.0;

pub fn ui(
    ui: &mut egui::Ui,
    table: &BeaconTable,
    labels: &BTreeMap<BeaconId, String>,
    now_s: f64,
) -> Option<SessionCommand> {
    let mut command = None;
    let palette = Palette::of(ui);
    ui.horizontal(|ui| {
        ui.heading("Beacons heard");
        if ui.small_button("Clear").on_hover_text(Action::Session(SessionAction::ClearTable).hover_text()).clicked() {
            command = Some(SessionCommand::ClearTable);
        }
    });
    if table.rows.is_empty() {
        ui.label("None yet.");
        return command;
    }
    egui::ScrollArea::vertical().show(ui, |ui| {
        egui::Grid::new("beacons").striped(true).num_columns(6).spacing([16.0, 4.0]).show(ui, |ui| {
            for title in ["ID", "Label", "Good", "Bad"] {
                ui.strong(title);
            }
            ui.strong("Amplitude (on-off swing)").on_hover_text(
                "each beacon's on level minus its off level, over its last good frames, dBFS: not the level meter's peak sample",
            );
            ui.strong("Last heard");
            ui.end_row();
            for (id, row) in &table.rows {
                let age = (now_s - row.last_heard_s).max(0.0);
                let text = |s: String| {
                    let t = egui::RichText::new(s);
                    if age > STALE_S { t.color(palette.dim) } else { t }
                };
                ui.label(text(id.to_string()).monospace());
                ui.label(text(labels.get(id).cloned().unwrap_or_else(|| "—".into())));
                ui.label(text(row.frames_ok.to_string()));
                let bad = text(row.frames_bad.to_string());
                ui.label(if row.frames_bad > 0 { bad.color(palette.frame_bad) } else { bad });
                let dbfs = row.amplitude_dbfs();
                let fraction = ((dbfs - BAR_RANGE_DBFS.0) / (BAR_RANGE_DBFS.1 - BAR_RANGE_DBFS.0)).clamp(0.0, 1.0);
                ui.add(
                    egui::ProgressBar::new(fraction as f32)
                        .desired_width(160.0)
                        .fill(palette.meter)
                        .text(format!("{dbfs:.1} dBFS")),
                );
                ui.label(text(format!("{age:.1} s ago")));
                ui.end_row();
            }
        });
    });
    command
}
