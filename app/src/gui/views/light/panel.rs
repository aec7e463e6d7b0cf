//! The Light-field view's side panel: fitting (progress, cancel), the beacon and its model's numbers, the
//! height and the layer drawn.

use super::{Layer, LightAction, LightCommand, LightView};
use crate::gui::actions::Action;
use crate::gui::context::Context;

pub fn ui(ui: &mut egui::Ui, view: &LightView, cx: &mut Context<'_>) {
    fit_ui(ui, view, cx);
    ui.separator();
    model_ui(ui, view, cx);
}

fn fit_ui(ui: &mut egui::Ui, view: &LightView, cx: &mut Context<'_>) {
    ui.heading("Models");
    match view.progress() {
        Some((done, total)) => {
            ui.horizontal(|ui| {
                let share = if total > 0 { done as f32 / total as f32 } else { 0.0 };
                ui.add(egui::ProgressBar::new(share).text(format!("fitting {done} of {total} beacons")));
                if ui.button("Cancel").clicked() {
                    cx.out.ask(LightCommand::CancelFit);
                }
            });
        }
        None => {
            let spec = LightAction::Fit.spec();
            let text = if view.fitted.is_some() { "Fit again" } else { spec.text };
            if ui.button(text).on_hover_text(Action::Light(LightAction::Fit).hover_text()).clicked() {
                cx.out.ask(LightCommand::Fit);
            }
        }
    }
    if let Some(f) = &view.fitted {
        ui.label(format!("{} fit to {}", crate::words::count(f.models.len(), "model", "models"), f.survey.name));
        for (id, why) in &f.skipped {
            ui.colored_label(ui.visuals().warn_fg_color, format!("{id}: no model ({why})"));
        }
        if view.stale() {
            ui.colored_label(ui.visuals().warn_fg_color, "the survey changed since: fit again");
        }
    }
    if let Some(problem) = &view.problem {
        ui.colored_label(ui.visuals().warn_fg_color, problem);
    }
}

fn model_ui(ui: &mut egui::Ui, view: &LightView, cx: &mut Context<'_>) {
    let Some(fitted) = &view.fitted else { return };
    ui.heading("Beacon");
    egui::ComboBox::from_id_salt("light beacon")
        .selected_text(view.beacon.map_or_else(|| "choose".to_owned(), |b| b.to_string()))
        .show_ui(ui, |ui| {
            for (m, _) in &fitted.models {
                if ui.selectable_label(view.beacon == Some(m.beacon), m.beacon.to_string()).clicked() {
                    cx.out.ask(LightCommand::Choose(m.beacon));
                }
            }
        });
    let Some((m, _)) = view.chosen() else { return };
    let lengths: Vec<String> =
        m.length_scales_m.iter().map(|l| l.map_or_else(|| "-".to_owned(), |v| format!("{v:.2}"))).collect();
    ui.label(format!(
        "{} readings; length scales {} m (x, y, z); signal {:.1} dB, noise {:.2} dB",
        m.readings.len(),
        lengths.join(" "),
        m.signal_std_db,
        m.noise_std_db
    ));
    let mut z = view.height();
    let (lo, hi) = m.readings.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| (lo.min(r.2), hi.max(r.2)));
    let slider = egui::Slider::new(&mut z, (lo - 1.0)..=(hi + 1.0)).text("height, m").fixed_decimals(2);
    if ui.add(slider).changed() {
        cx.out.ask(LightCommand::SetHeight(z));
    }
    ui.horizontal(|ui| {
        for (layer, text) in [(Layer::Mean, "mean, dBFS"), (Layer::Std, "standard deviation, dB")] {
            if ui.radio(view.layer == layer, text).clicked() && view.layer != layer {
                cx.out.ask(LightCommand::Show(layer));
            }
        }
    });
    if let Some((lo, hi)) = view.image.as_ref().map(|d| d.range) {
        let unit = if view.layer == Layer::Mean { "dBFS" } else { "dB" };
        ui.label(format!("the plan's colours: {lo:.1} (dark) to {hi:.1} {unit} (bright)"));
    }
}
