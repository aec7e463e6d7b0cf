//! The Light-field view (F6): each lamp's light as the open survey's Gaussian-process models see it
//! (`core::gp`; the paper's Section VI, Figures 7 to 9). The models are fit by a job, one beacon after
//! another, with its progress and a cancel; the plan shows the chosen beacon's fitted mean or standard
//! deviation at a chosen height (one texture, made by a job too); beside it, the readings' strength against
//! the distance to the lamp with the model's mean and two standard deviations there (Fig. 8), and, for a
//! recording of that beacon, its bit error rate against strength with the decode threshold (Fig. 9).

mod field;
mod panel;
mod plots;
#[cfg(test)]
mod tests;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use egui::{Key, TextureHandle, TextureOptions};
use lumisurvey_core::ber::BerCurve;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::Survey;

use crate::gui::actions::{ActionStates, Spec, plain};
use crate::gui::context::Context;
use crate::gui::dialog::FileDialog;
use crate::gui::jobs::Latest;
use crate::gui::theme::Palette;
use crate::gui::views::View;
use crate::gui::widgets::floor_plot::{Extent, FloorPlot, Mark, Shape};
pub use field::Layer;
use field::{FieldImage, Fitted, ImageKey};

/// What the Light-field view is asked to do.
#[derive(Debug, Clone, PartialEq)]
#[must_use]
pub enum LightCommand {
    /// Fit the open survey's models (again).
    Fit,
    CancelFit,
    Choose(BeaconId),
    SetHeight(f64),
    Show(Layer),
    ChooseRecording,
    /// The bit error rate of the chosen beacon in this recording.
    Recording(PathBuf),
}

/// The Light-field view's actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LightAction {
    Fit,
}

impl LightAction {
    pub const ALL: &[Self] = &[Self::Fit];

    pub fn spec(self) -> Spec {
        match self {
            Self::Fit => Spec::new(
                "Fit the light-field models",
                "fit one Gaussian process a beacon to the open survey's fingerprints",
                LightCommand::Fit,
            )
            .keys(const { &[plain(Key::G)] }),
        }
    }
}

/// The view's state.
#[derive(Debug, Default)]
pub struct LightView {
    /// The open survey as last offered: its generation and the survey.
    open: Option<(u64, Arc<Survey>)>,
    fitting: Latest<u64, Option<Fitted>>,
    done: Arc<AtomicUsize>,
    fitted: Option<Fitted>,
    beacon: Option<BeaconId>,
    height_m: Option<f64>,
    layer: Layer,
    image_job: Latest<ImageKey, FieldImage>,
    image: Option<Drawn>,
    ber_job: Latest<(PathBuf, BeaconId), Result<BerCurve, String>>,
    curve: Option<(PathBuf, BeaconId, BerCurve)>,
    problem: Option<String>,
    /// The view has been drawn: the open survey is copied on every edit from then on.
    shown: bool,
    /// Beacons the fit in flight has to fit.
    fit_total: usize,
}

impl LightView {
    /// The window offers the open survey every frame; the models are of the generation they were fit on.
    /// It is copied only once this view has shown (an edit of a large survey costs a copy only if it may be
    /// fit).
    pub fn offer_open_survey(&mut self, generation: u64, survey: &Survey) {
        if (self.shown || self.open.is_none()) && self.open.as_ref().is_none_or(|(g, _)| *g != generation) {
            self.open = Some((generation, Arc::new(survey.clone())));
        }
    }

    /// Whether the fitted models are of an older generation of the open survey.
    pub fn stale(&self) -> bool {
        match (&self.fitted, &self.open) {
            (Some(f), Some((g, _))) => f.generation != *g,
            _ => false,
        }
    }

    /// Beacons fit so far by the job in flight, of how many.
    pub fn progress(&self) -> Option<(usize, usize)> {
        self.fitting.is_running().then(|| (self.done.load(Ordering::Relaxed), self.fit_total))
    }

    /// The chosen beacon's model.
    fn chosen(&self) -> Option<&(lumisurvey_core::gp::BeaconModel, lumisurvey_core::gp::Gp)> {
        let fitted = self.fitted.as_ref()?;
        let beacon = self.beacon?;
        fitted.models.iter().find(|(m, _)| m.beacon == beacon)
    }

    /// The height the field is drawn at: as chosen, else the chosen model's readings' median.
    fn height(&self) -> f64 {
        self.height_m.or_else(|| self.chosen().map(|(m, _)| median_height(&m.readings))).unwrap_or(0.0)
    }

    pub fn apply(&mut self, command: LightCommand, cx: &mut Context<'_>) {
        match command {
            LightCommand::Fit => self.start_fit(cx),
            LightCommand::CancelFit => {
                self.fitting.cancel();
                cx.out.say("fitting cancelled");
            }
            LightCommand::Choose(beacon) => {
                self.beacon = Some(beacon);
                self.height_m = None;
            }
            LightCommand::SetHeight(z) => self.height_m = Some(z),
            LightCommand::Show(layer) => self.layer = layer,
            LightCommand::ChooseRecording => {
                let start = cx.settings.wav_path.clone();
                cx.out.choose(FileDialog::open_file("Recording of the beacon", start, "wav", |path| {
                    LightCommand::Recording(path).into()
                }));
            }
            LightCommand::Recording(path) => {
                let Some(beacon) = self.beacon else {
                    cx.out.warn("choose a beacon first: its bits are counted against its word");
                    return;
                };
                let key = (path.clone(), beacon);
                self.ber_job.start(cx.jobs, "bit error rate", key, move |_| Some(field::ber(&path, beacon)));
            }
        }
    }

    fn start_fit(&mut self, cx: &mut Context<'_>) {
        let Some((generation, survey)) = self.open.clone() else {
            cx.out.warn("no survey is open to fit");
            return;
        };
        self.done = Arc::new(AtomicUsize::new(0));
        self.fit_total = survey.beacons.len();
        self.problem = None;
        let done = Arc::clone(&self.done);
        self.fitting.start(cx.jobs, "light-field models", generation, move |cancel| {
            Some(field::fit(generation, survey, &done, cancel))
        });
    }

    /// Takes finished jobs, and starts the field image when what is asked changed.
    fn take_jobs(&mut self, ctx: Option<&egui::Context>, cx: &Context<'_>) {
        if let Some(generation) = self.fitting.asked().copied() {
            match self.fitting.take(&generation) {
                Some(Some(fitted)) if fitted.models.is_empty() => {
                    self.problem = Some("no beacon of the survey is heard at enough fingerprints for a model".into());
                }
                Some(Some(fitted)) => {
                    if self.beacon.is_none_or(|b| fitted.models.iter().all(|(m, _)| m.beacon != b)) {
                        self.beacon = fitted.models.first().map(|(m, _)| m.beacon);
                        self.height_m = None;
                    }
                    self.fitted = Some(fitted);
                }
                _ => {}
            }
        }
        if let Some(key) = self.ber_job.asked().cloned() {
            match self.ber_job.take(&key) {
                Some(Ok(curve)) => self.curve = Some((key.0, key.1, curve)),
                Some(Err(e)) => self.problem = Some(e),
                None => {}
            }
        }
        let Some((model, gp)) = self.chosen() else { return };
        let (generation, beacon, layer) = (self.fitted.as_ref().map_or(0, |f| f.generation), model.beacon, self.layer);
        let key: ImageKey = (generation, beacon, (self.height() * 1000.0).round() as i64, layer);
        if self.image.as_ref().is_none_or(|i| i.key != key) && self.image_job.wants(&key) {
            let (gp, extent, z) = (gp.clone(), readings_extent(&model.readings), self.height());
            self.image_job
                .start(cx.jobs, "light field", key, move |cancel| field::field_image(&gp, extent, z, layer, cancel));
        }
        // Taken where there is a context to upload it to (the frame's drawing, not its logic).
        if let Some(ctx) = ctx {
            if let Some(done) = self.image_job.take(&key) {
                let texture = ctx.load_texture("light field", done.image, TextureOptions::LINEAR);
                self.image = Some(Drawn { key, texture, extent_m: done.extent_m, range: done.range });
            }
        }
    }

    fn plan_ui(&mut self, ui: &mut egui::Ui) {
        let palette = Palette::of(ui);
        let Some((model, _)) = self.chosen() else {
            ui.centered_and_justified(|ui| {
                ui.label("Fit the open survey's light-field models (G) to see each lamp's light.")
            });
            return;
        };
        let overlay = self
            .image
            .as_ref()
            .map(|d| crate::gui::widgets::floor_plot::Overlay { texture: d.texture.id(), extent_m: d.extent_m });
        let lamp = self.fitted.as_ref().and_then(|f| f.survey.beacon(model.beacon)).and_then(|b| b.position_m);
        let marks = lamp
            .map(|(x, y, _)| Mark {
                name: format!("beacon {}", model.beacon),
                at_m: (x, y),
                shape: Shape::Diamond,
                radius: 6.0,
                colour: palette.beacon,
                label: Some((model.beacon.to_string(), 0.35)),
            })
            .into_iter()
            .collect();
        let plot = FloorPlot {
            plan: None,
            overlay,
            dots: model.readings.iter().map(|r| [r.0, r.1]).collect(),
            dot_colour: palette.dim,
            hollow_dots: Vec::new(),
            lines: Vec::new(),
            marks,
            fit_m: None,
        };
        plot.ui(ui, "light field plan");
    }
}

/// The field image drawn: what it shows, its texture, where, and the range its colours span.
#[derive(Clone)]
struct Drawn {
    key: ImageKey,
    texture: TextureHandle,
    extent_m: Extent,
    range: (f64, f64),
}

impl std::fmt::Debug for Drawn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Drawn").field("key", &self.key).field("range", &self.range).finish_non_exhaustive()
    }
}

/// The median height of readings.
fn median_height(readings: &[(f64, f64, f64, f64)]) -> f64 {
    let mut z: Vec<f64> = readings.iter().map(|r| r.2).collect();
    z.sort_by(f64::total_cmp);
    z.get(z.len() / 2).copied().unwrap_or(0.0)
}

/// The readings' rectangle in the plane and half a metre round it.
fn readings_extent(readings: &[(f64, f64, f64, f64)]) -> Extent {
    let fold = |pick: fn(&(f64, f64, f64, f64)) -> f64| {
        readings.iter().map(pick).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let ((x0, x1), (y0, y1)) = (fold(|r| r.0), fold(|r| r.1));
    ((x0 - 0.5, y0 - 0.5), (x1 + 0.5, y1 + 0.5))
}

impl View for LightView {
    fn logic(&mut self, cx: &mut Context<'_>) {
        self.take_jobs(None, cx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut Context<'_>) {
        self.shown = true;
        self.take_jobs(Some(ui.ctx()), cx);
        egui::Panel::right("light field").resizable(true).default_size(300.0).size_range(240.0..=400.0).show(
            ui,
            |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| panel::ui(ui, self, cx));
            },
        );
        egui::CentralPanel::default().show(ui, |ui| {
            let (width, height) = (ui.available_width(), ui.available_height());
            let plots = (height * 0.4).clamp(120.0, 280.0);
            ui.allocate_ui(egui::vec2(width, height - plots - 8.0), |ui| self.plan_ui(ui));
            ui.separator();
            ui.columns(2, |columns| {
                columns[0].strong("Strength against distance (Fig. 8)");
                plots::strength_ui(&mut columns[0], self);
                columns[1].strong("Bit error rate against strength (Fig. 9)");
                let hover = "count the chosen beacon's bit errors in a WAV file";
                if columns[1].button("Count a recording's bit errors...").on_hover_text(hover).clicked() {
                    cx.out.ask(LightCommand::ChooseRecording);
                }
                plots::ber_ui(&mut columns[1], self);
            });
        });
        if self.fitting.is_running() || self.image_job.is_running() || self.ber_job.is_running() {
            ui.ctx().request_repaint_after(std::time::Duration::from_millis(100));
        }
    }

    fn action_states(&self, states: &mut ActionStates) {
        states.enable_if(LightAction::Fit, self.open.is_some() && !self.fitting.is_running());
    }
}
