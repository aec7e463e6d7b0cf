//! The table of beacons heard: ID, label from the open survey, how it was heard (directly, or under
//! stronger beacons the decoder cancelled), frames good and bad, amplitude (with a bar), and when each was
//! last heard.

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
        egui::Grid::new("beacons").striped(true).num_columns(7).spacing([16.0, 4.0]).show(ui, |ui| {
            for title in ["ID", "Label"] {
                ui.strong(title);
            }
            ui.strong("Heard").on_hover_text(
                "direct: the strongest, read from the samples; under 1, under 2: read after cancelling that many stronger beacons",
            );
            for title in ["Good", "Bad"] {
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
                if row.under == 0 {
                    ui.label(text("direct".into()));
                } else {
                    let under = text(format!("under {}", row.under));
                    let under = if age > STALE_S { under } else { under.color(palette.beacon) };
                    ui.label(under).on_hover_text(format!(
                        "found after cancelling {} stronger beacon{}",
                        row.under,
                        if row.under == 1 { "" } else { "s" }
                    ));
                }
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

#[cfg(test)]
mod tests {
    use egui_kittest::Harness;
    use egui_kittest::kittest::Queryable;
    use lumisurvey_core::audio::{DecoderConfig, RobustDecoder};
    use lumisurvey_core::sim::{AudioScenario, Beacon};

    use super::*;

    #[test]
    fn a_beacon_found_under_another_is_marked_so() {
        // 0x3c4d 10 dB under 0x1a2b, on clocks 3 % apart: heard once 0x1a2b is cancelled.
        let lamp = |id: &str, clock_ppm: f64, start_chip: f64| Beacon {
            clock_ppm,
            start_chip,
            ..Beacon::new(id.parse().unwrap())
        };
        let s = AudioScenario {
            seconds: 1.5,
            level_dbfs: -30.0,
            others: vec![(lamp("0x1a2b", 15_000.0, 7.3), -20.0)],
            seed: 3,
            ..AudioScenario::new(lamp("0x3c4d", -15_000.0, 31.7))
        };
        let config = DecoderConfig::new(48_000.0).check().unwrap();
        let mut table = BeaconTable::default();
        for d in &RobustDecoder::new(&config).decode(&s.render()).detections {
            table.add(d);
        }
        let under: Vec<(String, u8)> = table.rows.iter().map(|(id, r)| (id.to_string(), r.under)).collect();
        assert_eq!(under, [("0x1a2b".to_owned(), 0), ("0x3c4d".to_owned(), 1)]);
        let labels = BTreeMap::new();
        let mut h = Harness::new_ui(|u| {
            let _ = super::ui(u, &table, &labels, 1.5);
        });
        h.run();
        h.get_by_label("direct");
        h.get_by_label("under 1");
    }
}
