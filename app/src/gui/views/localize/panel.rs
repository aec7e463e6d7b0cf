//! The Localize view's side panel: which survey, which source, the method, and what the latest step found
//! (the estimate, the beacons it used with their strengths, its nearest fingerprints, the error where the
//! truth is known).

use std::path::Path;

use lumisurvey_core::localize::Method;
use lumisurvey_core::localize::track::Step;

use super::load::Loaded;
use super::tracking::Tracking;
use super::{FileTrack, LocalizeAction, LocalizeCommand};
use crate::gui::actions::Action;
use crate::gui::context::Context;
use crate::gui::session::SessionCommand;
use crate::gui::settings::SourceKind;

/// What the panel shows.
#[derive(Debug)]
pub struct Parts<'a> {
    pub follow_open: bool,
    pub file: Option<&'a Path>,
    pub loaded: Option<&'a Loaded>,
    pub loading: bool,
    pub problem: Option<&'a str>,
    pub tracking: &'a Tracking,
    pub file_track: Option<&'a FileTrack>,
    pub tracking_file: bool,
    /// The Bayes method chosen, its models being fit, and why they could not be.
    pub bayes: bool,
    pub fitting: bool,
    pub bayes_problem: Option<&'a str>,
}

pub fn ui(ui: &mut egui::Ui, parts: &Parts<'_>, cx: &mut Context<'_>) {
    survey_ui(ui, parts, cx);
    ui.separator();
    source_ui(ui, parts, cx);
    ui.separator();
    method_ui(ui, parts, cx);
    ui.separator();
    let step = parts.file_track.and_then(|t| t.steps.get(t.shown)).or_else(|| parts.tracking.latest());
    step_ui(ui, step, parts.loaded);
    error_ui(ui, parts.tracking);
}

fn survey_ui(ui: &mut egui::Ui, parts: &Parts<'_>, cx: &mut Context<'_>) {
    ui.heading("Map");
    if ui.radio(parts.follow_open, "The open survey").clicked() {
        cx.out.ask(LocalizeCommand::UseOpenSurvey);
    }
    ui.horizontal(|ui| {
        if ui.radio(!parts.follow_open, "A survey file").clicked() || ui.button("Choose...").clicked() {
            cx.out.ask(LocalizeCommand::ChooseSurvey);
        }
    });
    if let (false, Some(file)) = (parts.follow_open, parts.file) {
        ui.label(file.display().to_string());
    }
    if parts.loading {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("indexing the survey...");
        });
    }
    if let Some(problem) = parts.problem {
        ui.colored_label(ui.visuals().warn_fg_color, problem);
    }
    if let Some(l) = parts.loaded {
        let s = &l.map.survey;
        let (fingerprints, beacons) = (s.fingerprints.len(), s.beacons.len());
        ui.label(format!(
            "{}: {}, {}",
            l.map.name,
            crate::words::count(fingerprints, "fingerprint", "fingerprints"),
            crate::words::count(beacons, "beacon", "beacons")
        ));
        for p in &l.plan_problems {
            ui.colored_label(ui.visuals().warn_fg_color, p);
        }
    }
}

fn source_ui(ui: &mut egui::Ui, parts: &Parts<'_>, cx: &mut Context<'_>) {
    ui.heading("Source");
    let status = match cx.session.status() {
        crate::gui::session::Status::Running { device, .. } => format!("hearing {device}"),
        crate::gui::session::Status::Starting => "starting...".into(),
        crate::gui::session::Status::Stopped => "stopped".into(),
        crate::gui::session::Status::Failed(e) => format!("failed: {e}"),
    };
    ui.label(format!("{} ({status})", cx.settings.source.label()));
    if cx.settings.source == SourceKind::Walk {
        ui.label("Simulated: every lamp of the survey summed at one moving photodiode and decoded.");
    }
    let button = |ui: &mut egui::Ui, action: LocalizeAction, enabled: bool| {
        let spec = action.spec();
        ui.add_enabled(enabled, egui::Button::new(spec.text))
            .on_hover_text(Action::Localize(action).hover_text())
            .clicked()
    };
    let ready = parts.loaded.is_some();
    if button(ui, LocalizeAction::Walk, ready) {
        cx.out.ask(LocalizeCommand::Walk);
    }
    if ui.button("Replay a WAV file at real speed...").clicked() {
        cx.out.ask(SessionCommand::ChooseWav);
    }
    ui.horizontal(|ui| {
        if button(ui, LocalizeAction::TrackFile, ready) {
            cx.out.ask(LocalizeCommand::ChooseTrackFile);
        }
        if parts.tracking_file {
            ui.spinner();
        }
    });
    if let Some(t) = parts.file_track {
        file_track_ui(ui, t, cx);
    }
}

fn file_track_ui(ui: &mut egui::Ui, t: &FileTrack, cx: &mut Context<'_>) {
    let located = t.steps.iter().filter(|s| s.estimate.is_some()).count();
    let name = t.path.file_name().map_or_else(|| t.path.display().to_string(), |n| n.to_string_lossy().into());
    ui.label(format!("{name}: {:.1} s, {} steps, {located} located", t.duration_s, t.steps.len()));
    if !t.steps.is_empty() {
        let mut shown = t.shown;
        let slider = egui::Slider::new(&mut shown, 0..=t.steps.len() - 1).text("step");
        if ui.add(slider).changed() {
            cx.out.ask(LocalizeCommand::ShowStep(shown));
        }
    }
}

fn method_ui(ui: &mut egui::Ui, parts: &Parts<'_>, cx: &mut Context<'_>) {
    ui.heading("Method");
    let tracking: &Tracking = parts.tracking;
    let config = tracking.config();
    ui.horizontal(|ui| {
        for (method, text) in [(Method::Knn, "kNN"), (Method::Wknn, "weighted kNN")] {
            let on = !parts.bayes && config.locate.method == method;
            if ui.radio(on, text).clicked() && !on {
                cx.out.ask(LocalizeCommand::SetMethod(method));
            }
        }
        let hover = "the survey's light-field models (a Gaussian process a lamp), what was not heard counting too, \
                     through a particle filter";
        if ui.radio(parts.bayes, "GP Bayes").on_hover_text(hover).clicked() && !parts.bayes {
            cx.out.ask(LocalizeCommand::SetBayes);
        }
    });
    if parts.fitting {
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("fitting the light-field models...");
        });
    }
    if let Some(problem) = parts.bayes_problem {
        ui.colored_label(ui.visuals().warn_fg_color, format!("GP Bayes: {problem}"));
    }
    if let Some(b) = tracking.bayes() {
        ui.label(format!(
            "{} modelled, {} particles, each step's own frames every {} s",
            crate::words::count(b.light.beacons().len(), "beacon", "beacons"),
            lumisurvey_core::localize::bayes::filter::FilterConfig::default().particles,
            config.step_s
        ));
        return;
    }
    let mut k = config.locate.k;
    if ui.add(egui::Slider::new(&mut k, 1..=20).text("k, neighbours")).changed() {
        cx.out.ask(LocalizeCommand::SetK(k));
    }
    ui.label(format!("a {} s window every {} s", config.window_s, config.step_s));
}

fn step_ui(ui: &mut egui::Ui, step: Option<&Step>, loaded: Option<&Loaded>) {
    ui.heading("Estimate");
    let Some(step) = step else {
        ui.label("no step yet");
        return;
    };
    match &step.estimate {
        Some(e) => {
            let (x, y, _) = e.position_m;
            ui.label(format!("at {:.1} s: x {x:.2} m, y {y:.2} m, floor {}", step.t_s, e.floor));
            ui.label(format!("uncertainty {:.2} m", e.uncertainty_m));
            if let Some(el) = e.ellipse {
                ui.label(format!(
                    "ellipse {:.2} x {:.2} m at {:.0} deg",
                    el.semi_major_m, el.semi_minor_m, el.angle_deg
                ));
            }
        }
        None => {
            ui.label(format!("at {:.1} s: nothing heard that the map knows", step.t_s));
        }
    }
    egui::Grid::new("localize heard").striped(true).show(ui, |ui| {
        ui.strong("beacon");
        ui.strong("dBFS");
        ui.end_row();
        for (id, dbfs) in &step.heard {
            ui.label(id.to_string());
            ui.label(format!("{dbfs:.1}"));
            ui.end_row();
        }
    });
    if let (Some(e), Some(l)) = (&step.estimate, loaded) {
        ui.label("nearest fingerprints");
        for n in &e.neighbours {
            if let Some(f) = l.map.survey.fingerprints.get(n.index) {
                ui.label(format!("  ({:.2}, {:.2}) m, {:.1} dB away", f.x_m, f.y_m, n.distance_db));
            }
        }
    }
}

fn error_ui(ui: &mut egui::Ui, tracking: &Tracking) {
    ui.separator();
    ui.heading("Error");
    if let Some((median, n)) = tracking.median_error_m() {
        ui.label(format!("against the simulated walk: median {median:.2} m over {n} steps"));
    }
    match tracking.clicked_error_m() {
        Some(e) => ui.label(format!("{e:.2} m from the spot clicked")),
        None => ui.label("Click the plan where the receiver truly is to see the error."),
    };
}
