//! The Photos view's side panel: opening photos, the decoder's settings (the alpha slider among them), what
//! the shown photo is and what each of its regions spelled, and the table of a folder's photos.

use lumisurvey_core::camera::Decoder;
use lumisurvey_core::frame::{CHIP_RATE_RANGE_HZ, Mode, TONE_RANGE_HZ};

use super::{PhotoAction, PhotoCommand, PhotoSettings, PhotoView};
use crate::gui::actions::Action;
use crate::gui::context::Context;

pub fn ui(ui: &mut egui::Ui, view: &mut PhotoView, cx: &mut Context<'_>) {
    ui.horizontal_wrapped(|ui| {
        for action in PhotoAction::ALL {
            let spec = action.spec();
            if ui.button(spec.text).on_hover_text(Action::Photos(*action).hover_text()).clicked() {
                cx.out.ask(spec.command);
            }
        }
    });
    ui.separator();
    settings_ui(ui, view, cx);
    ui.separator();
    photo_ui(ui, view, cx);
    table_ui(ui, view, cx);
}

fn settings_ui(ui: &mut egui::Ui, view: &mut PhotoView, cx: &mut Context<'_>) {
    ui.heading("Decoder");
    let old = view.settings.clone();
    let mut s = old.clone();
    egui::Grid::new("photo settings").num_columns(2).show(ui, |ui| {
        let label = ui.label("beacons");
        let combo = egui::ComboBox::from_id_salt("photo mode").selected_text(s.mode.as_str()).show_ui(ui, |ui| {
            for mode in Mode::ALL {
                ui.selectable_value(&mut s.mode, mode, mode.as_str());
            }
        });
        combo.response.labelled_by(label.id).on_hover_text("how the beacons modulate their LEDs (FRAME.md)");
        ui.end_row();
        if s.mode != Mode::Tone {
            let label = ui.label("chip rate");
            let (lo, hi) = CHIP_RATE_RANGE_HZ;
            ui.add(egui::DragValue::new(&mut s.chip_rate_hz).range(lo..=hi).speed(10.0).suffix(" Hz"))
                .labelled_by(label.id);
            ui.end_row();
        }
        if s.mode == Mode::NrzPattern {
            let label = ui.label("pattern bits");
            let mut bits = s.pattern_bits;
            ui.add(egui::DragValue::new(&mut bits).range(8..=64).speed(0.2)).labelled_by(label.id);
            // FRAME.md: a multiple of 4.
            s.pattern_bits = bits / 4 * 4;
            ui.end_row();
        }
        ui.label("row time");
        row_time_ui(ui, &mut s);
        ui.end_row();
        if s.mode == Mode::Tone {
            let label = ui.label("tones, Hz");
            tones_ui(ui, view, &mut s, label.id);
            ui.end_row();
        }
        ui.label("decoder");
        ui.horizontal(|ui| {
            ui.radio_value(&mut s.decoder, Decoder::Robust, "production")
                .on_hover_text("each lit region on its own, along its own stripe axis");
            ui.radio_value(&mut s.decoder, Decoder::Paper, "paper")
                .on_hover_text("the paper's Table I exactly: the whole image, stripes across its rows");
        });
        ui.end_row();
    });
    let alpha = egui::Slider::new(&mut s.alpha, 0.0..=1.0).text("alpha").fixed_decimals(2);
    ui.add(alpha).on_hover_text("L_thr = alpha L_max + (1 - alpha) L_min; the paper takes 0.7");
    if s != old {
        cx.out.ask(PhotoCommand::Set(s));
    }
}

fn row_time_ui(ui: &mut egui::Ui, s: &mut PhotoSettings) {
    ui.horizontal(|ui| {
        let mut given = s.row_time_us.is_some();
        ui.checkbox(&mut given, "given").on_hover_text(
            "unticked: a camera profile's (from EXIF), else estimated from the stripes of an OOK beacon",
        );
        match (given, s.row_time_us) {
            (true, None) => s.row_time_us = Some(20.0),
            (false, Some(_)) => s.row_time_us = None,
            _ => {}
        }
        if let Some(us) = &mut s.row_time_us {
            ui.add(egui::DragValue::new(us).range(0.1..=1000.0).speed(0.05).max_decimals(3).suffix(" us"))
                .on_hover_text("the camera's row time");
        }
    });
}

/// The tones as typed; the settings change once the text reads as tones in range.
fn tones_ui(ui: &mut egui::Ui, view: &mut PhotoView, s: &mut PhotoSettings, label: egui::Id) {
    let edit = ui
        .add(egui::TextEdit::singleline(&mut view.tones_text).desired_width(140.0).hint_text("2000, 3000"))
        .labelled_by(label);
    match parse_tones(&view.tones_text) {
        Ok(tones) => {
            if edit.changed() {
                s.tones_hz = tones;
            }
        }
        Err(e) => {
            edit.on_hover_text(&e);
            ui.colored_label(ui.visuals().warn_fg_color, "!").on_hover_text(e);
        }
    }
}

/// Tones written `2000, 3000 4000`, each from 1000 to 8000 Hz.
pub fn parse_tones(text: &str) -> Result<Vec<f64>, String> {
    let (lo, hi) = TONE_RANGE_HZ;
    text.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| match t.parse::<f64>() {
            Ok(f) if f.is_finite() && (lo..=hi).contains(&f) => Ok(f),
            _ => Err(format!("{t} is not a tone from {lo} to {hi} Hz")),
        })
        .collect()
}

fn photo_ui(ui: &mut egui::Ui, view: &PhotoView, cx: &mut Context<'_>) {
    if let Some(problem) = &view.problem {
        ui.colored_label(ui.visuals().error_fg_color, problem);
    }
    let Some(shown) = &view.shown else {
        if view.decoding.is_running() {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("reading the photo...");
            });
        }
        return;
    };
    let d = &shown.decode;
    if let Some(problem) = &shown.cameras_problem {
        ui.colored_label(ui.visuals().warn_fg_color, problem);
    }
    let name =
        shown.key.path.file_name().map_or_else(|| shown.key.path.display().to_string(), |n| n.to_string_lossy().into());
    ui.heading(name).on_hover_text(shown.key.path.display().to_string());
    let camera: Vec<&str> = [d.exif.make.as_deref(), d.exif.model.as_deref()].into_iter().flatten().collect();
    let camera = if camera.is_empty() { "no camera in EXIF".to_owned() } else { camera.join(" ") };
    ui.label(format!("{} x {}, {camera}", d.trace.width, d.trace.height));
    let row_time = d.row_time_s.map_or_else(
        || "row time unknown".to_owned(),
        |t| format!("row time {:.2} us ({})", t * 1e6, d.row_time_source.as_str()),
    );
    let exposure = d.exposure_s.map_or_else(String::new, |e| format!(", exposure {:.0} us", e * 1e6));
    ui.label(format!("{row_time}{exposure}"));
    if let Some(smear) = d.trace.smear_rows {
        ui.label(format!("the exposure smears the stripes over {smear:.1} rows"));
    }
    ui.label(format!(
        "decoded in {:.1} ms{}",
        shown.millis,
        if view.decoding.is_running() { ", again..." } else { "" }
    ));
    ui.add_space(4.0);
    ui.strong(crate::words::count(d.trace.regions.len(), "lit region", "lit regions"));
    for (i, region) in d.trace.regions.iter().enumerate() {
        let r = region.rect;
        let what = match (&region.beacon, &region.failure) {
            (Some(b), _) => format!("{}  ({:.2})", b.id, b.confidence),
            (None, Some(why)) => format!("-  {why}"),
            (None, None) => "-".to_owned(),
        };
        let text = format!("{}: {what}", i + 1);
        let hover = format!("{} x {} at {}, {}; stripes along the {}", r.w, r.h, r.x, r.y, region.axis.as_str());
        if ui.selectable_label(view.region == i, text).on_hover_text(hover).clicked() {
            cx.out.ask(PhotoCommand::Select(i));
        }
    }
    if d.trace.beacons().next().is_none() {
        ui.label("no beacon found");
    }
}

/// The table's rows at most this tall on screen; more scroll, and only those in sight are laid out.
const TABLE_HEIGHT: f32 = 320.0;

fn table_ui(ui: &mut egui::Ui, view: &PhotoView, cx: &mut Context<'_>) {
    let total = view.table.files.len();
    if total == 0 {
        return;
    }
    // Held while the table is drawn (the job only takes it to add a row), not copied each frame.
    let Ok(rows) = view.table.rows.lock() else { return };
    ui.separator();
    ui.strong(&view.table.title);
    if view.table.job.is_running() {
        ui.horizontal(|ui| {
            let share = rows.len() as f32 / total as f32;
            ui.add(egui::ProgressBar::new(share).text(format!("{} of {total} decoded", rows.len())));
            if ui.button("Stop").clicked() {
                cx.out.ask(PhotoCommand::CancelTable);
            }
        });
    } else {
        let named = rows.iter().filter(|r| r.outcome.as_ref().is_ok_and(|s| !s.beacons.is_empty())).count();
        let stopped =
            if rows.len() < total { format!(" (stopped after {} of {total})", rows.len()) } else { String::new() };
        ui.label(format!("{named} of {} photos name a beacon{stopped}", rows.len()));
    }
    if total == super::work::MAX_TABLE_PHOTOS {
        ui.weak(format!("the first {total} photos of the folder, by name"));
    }
    let row_height = ui.spacing().interact_size.y.max(ui.text_style_height(&egui::TextStyle::Body));
    let scroll = egui::ScrollArea::vertical().id_salt("photo table").max_height(TABLE_HEIGHT);
    scroll.show_rows(ui, row_height, rows.len(), |ui, range| {
        egui::Grid::new("photo table")
            .striped(true)
            .num_columns(2)
            .show(ui, |ui| table_rows(ui, view, &rows[range], cx));
    });
}

fn table_rows(ui: &mut egui::Ui, view: &PhotoView, rows: &[super::work::Row], cx: &mut Context<'_>) {
    for row in rows {
        let name = row.path.file_name().map_or_else(|| row.path.display().to_string(), |n| n.to_string_lossy().into());
        let shown = view.path.as_ref() == Some(&row.path);
        if ui.selectable_label(shown, name).on_hover_text(row.path.display().to_string()).clicked() {
            cx.out.ask(PhotoCommand::Open(row.path.clone()));
        }
        match &row.outcome {
            Ok(s) if s.beacons.is_empty() => ui.weak("none"),
            Ok(s) => ui.label(s.beacons.join(" ")),
            Err(e) => ui.colored_label(ui.visuals().error_fg_color, "unreadable").on_hover_text(e),
        };
        ui.end_row();
    }
}
