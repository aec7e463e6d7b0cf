//! The Light-field view's two plots: the chosen beacon's readings against the distance to its lamp with
//! the model's mean and two standard deviations at each (Fig. 8), and a recording's bit error rate against
//! strength with the decode threshold (Fig. 9).

use egui_plot::{Legend, Line, Plot, PlotPoints, Points, VLine};

use super::LightView;
use crate::gui::theme::Palette;

const PLOT_HEIGHT: f32 = 190.0;

pub fn strength_ui(ui: &mut egui::Ui, view: &LightView) {
    let Some(fitted) = &view.fitted else {
        ui.label("no models yet");
        return;
    };
    let Some(rows) = fitted
        .models
        .iter()
        .zip(&fitted.strength)
        .find(|((m, _), _)| Some(m.beacon) == view.beacon)
        .map(|(_, rows)| rows)
        .filter(|rows| !rows.is_empty())
    else {
        ui.label("the survey does not say where this lamp hangs: no distances");
        return;
    };
    let palette = Palette::of(ui);
    let column = |k: usize| -> Vec<[f64; 2]> { rows.iter().map(|r| [r[0], r[k]]).collect() };
    let band = |sign: f64| -> Vec<[f64; 2]> { rows.iter().map(|r| [r[0], r[2] + sign * 2.0 * r[3]]).collect() };
    Plot::new("light strength")
        .height(PLOT_HEIGHT)
        .x_axis_label("distance to the lamp, m")
        .y_axis_label("dBFS")
        .legend(Legend::default())
        .show(ui, |plot| {
            plot.points(Points::new("readings", PlotPoints::from(column(1))).radius(2.0).color(palette.dim));
            plot.points(Points::new("model mean", PlotPoints::from(column(2))).radius(1.5).color(palette.estimate));
            let faint = palette.estimate.gamma_multiply(0.35);
            plot.points(Points::new("mean +- 2 std", PlotPoints::from(band(1.0))).radius(1.0).color(faint));
            plot.points(Points::new("mean +- 2 std", PlotPoints::from(band(-1.0))).radius(1.0).color(faint));
        });
}

pub fn ber_ui(ui: &mut egui::Ui, view: &LightView) {
    if view.ber_job.is_running() {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("counting bit errors...");
        });
    }
    let Some((path, id, curve)) = &view.curve else {
        ui.label("Choose a recording of the chosen beacon (alone, or the strongest) to count its bit errors.");
        return;
    };
    let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into());
    let threshold = curve
        .threshold_dbfs
        .map_or_else(|| "a wrong bit even at the strongest".to_owned(), |t| format!("no wrong bit above {t:.1} dBFS"));
    ui.label(format!("{id} in {name}: {} sub-packages; {threshold}", curve.sub_packages));
    let palette = Palette::of(ui);
    let points: Vec<[f64; 2]> = curve.bins.iter().map(|b| [b.amplitude_dbfs, b.ber]).collect();
    let kept: Vec<[f64; 2]> = curve.bins.iter().filter_map(|b| Some([b.amplitude_dbfs, b.ber_repetitive?])).collect();
    Plot::new("light ber")
        .height(PLOT_HEIGHT)
        .x_axis_label("strength of a 32-bit sub-package, dBFS")
        .y_axis_label("bit error rate")
        .legend(Legend::default())
        .show(ui, |plot| {
            plot.line(Line::new("every sub-package", PlotPoints::from(points)).color(palette.estimate));
            plot.points(Points::new("repetition check kept", PlotPoints::from(kept)).radius(3.0).color(palette.truth));
            if let Some(t) = curve.threshold_dbfs {
                plot.vline(VLine::new("decode threshold", t).color(palette.dim));
            }
        });
}
