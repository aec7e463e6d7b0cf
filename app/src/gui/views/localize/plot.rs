//! The Localize view's floor plot: the plan, the fingerprints (an image when there are many), the lamps, the
//! estimate with its circle of uncertainty and its k nearest fingerprints, a trail that fades with age, and
//! the truth (a simulated walk's, with its last seconds of path) or the spot clicked. A click sets the truth.
//! With the Bayes method the estimate's covariance is drawn as its ellipse, and the filter's particles as a
//! faint heatmap (where the fingerprints are not already an image).

use std::collections::{HashMap, HashSet};

use egui::{Color32, ColorImage, TextureHandle, TextureOptions};
use lumisurvey_core::localize::Ellipse;
use lumisurvey_core::localize::track::Step;
use lumisurvey_core::survey::Survey;

use super::load::{Loaded, MapKey};
use super::tracking::Tracking;
use super::{FileTrack, LocalizeCommand};
use crate::gui::context::Context;
use crate::gui::theme::Palette;
use crate::gui::widgets::floor_plot::{Extent, FloorPlot, Mark, Overlay, Path, Plan, Shape, plan_extent_m};

/// Seconds of a simulated walk's true path drawn behind the receiver.
const TRUTH_TAIL_S: f64 = 8.0;

/// Textures of the plot, and what is waiting to become one.
#[derive(Default)]
pub struct PlotState {
    plans: HashMap<String, (TextureHandle, (u32, u32))>,
    dots: HashMap<String, (TextureHandle, Extent)>,
    /// Images decoded by the load job, uploaded at the next frame.
    pending_plans: Vec<(String, ColorImage, (u32, u32))>,
    pending_dots: Vec<(String, ColorImage, Extent)>,
    /// The map the view was last fitted to.
    fitted: Option<MapKey>,
    /// The Bayes method's particles as an image, and the step they are of.
    posterior: Option<(TextureHandle, Extent, u64)>,
}

impl std::fmt::Debug for PlotState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlotState").field("plans", &self.plans.len()).finish_non_exhaustive()
    }
}

impl PlotState {
    /// The plans decoded already, by the path the survey names them with.
    pub fn known_plans(&self) -> HashSet<String> {
        self.plans.keys().chain(self.pending_plans.iter().map(|p| &p.0)).cloned().collect()
    }

    /// Takes a load's images for upload at the next frame; the last map's fingerprint images go.
    pub fn take_plans(&mut self, loaded: &Loaded) {
        self.pending_plans.extend(loaded.plans.iter().cloned());
        self.dots.clear();
        self.pending_dots = loaded.dots.iter().map(|d| (d.floor.clone(), d.image.clone(), d.extent_m)).collect();
    }

    fn upload(&mut self, ctx: &egui::Context) {
        for (plan, image, size) in self.pending_plans.drain(..) {
            let texture = ctx.load_texture(format!("localize plan {plan}"), image, TextureOptions::LINEAR);
            self.plans.insert(plan, (texture, size));
        }
        for (floor, image, extent) in self.pending_dots.drain(..) {
            let texture = ctx.load_texture(format!("localize dots {floor}"), image, TextureOptions::NEAREST);
            self.dots.insert(floor, (texture, extent));
        }
    }

    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        loaded: Option<&Loaded>,
        tracking: &Tracking,
        shown: Option<&Step>,
        file_track: Option<&FileTrack>,
        cx: &mut Context<'_>,
    ) {
        self.upload(ui.ctx());
        let Some(loaded) = loaded else {
            ui.centered_and_justified(|ui| ui.label("No survey to locate against yet."));
            return;
        };
        let survey = &loaded.map.survey;
        let palette = Palette::of(ui);
        let step = shown.or_else(|| tracking.latest());
        let floor = step
            .and_then(|s| s.estimate.as_ref())
            .map(|e| e.floor.clone())
            .or_else(|| survey.floors.first().map(|f| f.id.clone()))
            .unwrap_or_default();
        let fit = (self.fitted.as_ref() != Some(&loaded.key)).then(|| extent_of(survey, &floor));
        self.fitted = Some(loaded.key.clone());
        let plan = self.plan_of(survey, &floor);
        let mut marks = beacon_marks(survey, &floor, plan.is_none(), palette);
        let mut lines = Vec::new();
        match file_track {
            Some(t) => lines.extend(file_trail(t, &floor, palette)),
            None => lines.extend(trail(tracking, &floor, palette)),
        }
        if let Some(step) = step {
            estimate_marks(loaded, step, &floor, palette, &mut marks, &mut lines);
        }
        truth_marks(tracking, step, palette, &mut marks, &mut lines);
        let on_floor = survey.fingerprints.iter().filter(|f| f.floor == floor.as_str());
        let dots_image = self.dots.get(&floor).map(|(t, extent)| Overlay { texture: t.id(), extent_m: *extent });
        // The particles' heatmap where the fingerprints are not an image already (one overlay a plot).
        let posterior =
            if dots_image.is_none() { self.posterior_overlay(ui.ctx(), tracking, &floor, palette) } else { None };
        let plot = FloorPlot {
            plan,
            overlay: dots_image.or(posterior),
            dots: if dots_image.is_some() { Vec::new() } else { on_floor.map(|f| [f.x_m, f.y_m]).collect() },
            dot_colour: palette.dim,
            hollow_dots: Vec::new(),
            lines,
            marks,
            fit_m: fit.flatten(),
        };
        let response = plot.ui(ui, "localize plan");
        if response.response.clicked() {
            if let Some(pos) = response.response.interact_pointer_pos() {
                let at = response.transform.value_from_position(pos);
                cx.out.ask(LocalizeCommand::ClickTruth(at.x, at.y));
            }
        }
    }

    /// The filter's particles on `floor` as a faint heatmap, redrawn when a step is taken.
    fn posterior_overlay(
        &mut self,
        ctx: &egui::Context,
        tracking: &Tracking,
        floor: &str,
        palette: Palette,
    ) -> Option<Overlay> {
        let Some(b) = tracking.bayes().filter(|b| b.cloud_floor == floor && !b.cloud.is_empty()) else {
            self.posterior = None;
            return None;
        };
        if self.posterior.as_ref().is_none_or(|p| p.2 != b.cloud_version) {
            let light = &b.light;
            let index = (0..light.floor_count()).find(|&i| light.floor_name(i) == floor)?;
            let ((x0, y0, x1, y1), _) = light.floor_box(index);
            let (image, extent) = heat_image(&b.cloud, (x0, y0, x1, y1), palette.estimate);
            match &mut self.posterior {
                Some((texture, e, version)) => {
                    texture.set(image, TextureOptions::LINEAR);
                    (*e, *version) = (extent, b.cloud_version);
                }
                None => {
                    let texture = ctx.load_texture("localize posterior", image, TextureOptions::LINEAR);
                    self.posterior = Some((texture, extent, b.cloud_version));
                }
            }
        }
        self.posterior.as_ref().map(|(t, extent, _)| Overlay { texture: t.id(), extent_m: *extent })
    }

    fn plan_of(&self, survey: &Survey, floor: &str) -> Option<Plan> {
        let f = survey.floor(floor)?;
        let (texture, size) = self.plans.get(f.plan.as_deref()?)?;
        Some(Plan { texture: texture.id(), size_px: f.plan_size_px.unwrap_or(*size), transform: f.plan_from_floor })
    }
}

/// Cells of the posterior's heatmap, metres.
const HEAT_CELL_M: f64 = 0.1;

/// Weighted points `[x, y, w]` binned on `HEAT_CELL_M` cells over the box `(x0, y0, x1, y1)`, spread over
/// each cell's neighbours, as `colour` faint where little weight is and stronger where much is.
fn heat_image(points: &[[f64; 3]], (x0, y0, x1, y1): (f64, f64, f64, f64), colour: Color32) -> (ColorImage, Extent) {
    let w = (((x1 - x0) / HEAT_CELL_M).ceil() as usize).clamp(1, 2048);
    let h = (((y1 - y0) / HEAT_CELL_M).ceil() as usize).clamp(1, 2048);
    let (cw, ch) = ((x1 - x0) / w as f64, (y1 - y0) / h as f64);
    let mut bins = vec![0.0f64; w * h];
    for &[x, y, weight] in points {
        let (c, r) = (((x - x0) / cw).floor(), ((y1 - y) / ch).floor());
        if c < 0.0 || r < 0.0 || !weight.is_finite() {
            continue;
        }
        let (c, r) = ((c as usize).min(w - 1), (r as usize).min(h - 1));
        for (dc, dr, share) in [(0, 0, 0.4), (1, 0, 0.15), (-1, 0, 0.15), (0, 1, 0.15), (0, -1, 0.15)] {
            let (cc, rr) = (c as i64 + dc, r as i64 + dr);
            if (0..w as i64).contains(&cc) && (0..h as i64).contains(&rr) {
                bins[rr as usize * w + cc as usize] += share * weight;
            }
        }
    }
    let top = bins.iter().copied().fold(0.0, f64::max);
    let pixels = bins
        .iter()
        .map(|&b| {
            let a = if top > 0.0 { (b / top).sqrt() } else { 0.0 };
            Color32::from_rgba_unmultiplied(colour.r(), colour.g(), colour.b(), (150.0 * a) as u8)
        })
        .collect();
    (ColorImage::new([w, h], pixels), ((x0, y1 - h as f64 * ch), (x0 + w as f64 * cw, y1)))
}

/// The one-sigma ellipse of a covariance, as a closed path.
fn ellipse_path(name: &str, at: (f64, f64), e: &Ellipse, colour: Color32) -> Path {
    let (s, c) = e.angle_deg.to_radians().sin_cos();
    let (a, b) = (e.semi_major_m.max(0.05), e.semi_minor_m.max(0.05));
    let points = (0..=48)
        .map(|i| {
            let t = f64::from(i) / 48.0 * std::f64::consts::TAU;
            let (u, v) = (a * t.cos(), b * t.sin());
            [at.0 + u * c - v * s, at.1 + u * s + v * c]
        })
        .collect();
    Path { name: name.to_owned(), points, colour, width: 1.5 }
}

/// The rectangle to fit a floor in: its plan, else its fingerprints.
fn extent_of(survey: &Survey, floor: &str) -> Option<Extent> {
    let f = survey.floor(floor)?;
    if let Some(size) = f.plan_size_px.filter(|_| f.plan.is_some()) {
        return Some(plan_extent_m(&f.plan_from_floor, size));
    }
    survey.extent_m().map(|(x0, y0, x1, y1)| ((x0 - 0.5, y0 - 0.5), (x1 + 0.5, y1 + 0.5)))
}

/// The lamps, labelled where there is no plan to label them.
fn beacon_marks(survey: &Survey, floor: &str, labelled: bool, palette: Palette) -> Vec<Mark> {
    survey
        .beacons
        .iter()
        .filter(|b| b.floor.as_deref().is_none_or(|f| f == floor))
        .filter_map(|b| {
            let (x, y, _) = b.position_m?;
            let label = if b.label.is_empty() { b.id.to_string() } else { format!("{} {}", b.label, b.id) };
            Some(Mark {
                name: format!("beacon {}", b.id),
                at_m: (x, y),
                shape: Shape::Diamond,
                radius: 6.0,
                colour: palette.beacon,
                label: labelled.then_some((label, 0.35)),
            })
        })
        .collect()
}

/// The live trail: a segment between each pair of estimates, fainter the older.
fn trail(tracking: &Tracking, floor: &str, palette: Palette) -> Vec<Path> {
    let points: Vec<[f64; 2]> = tracking
        .trail()
        .iter()
        .filter_map(|s| s.estimate.as_ref())
        .filter(|e| e.floor == floor)
        .map(|e| [e.position_m.0, e.position_m.1])
        .collect();
    let n = points.len().max(1) as f32;
    points
        .windows(2)
        .enumerate()
        .map(|(i, pair)| Path {
            name: "trail".into(),
            points: pair.to_vec(),
            colour: palette.estimate.gamma_multiply(0.15 + 0.7 * (i as f32 + 1.0) / n),
            width: 2.0,
        })
        .collect()
}

/// A tracked file's whole path, faint.
fn file_trail(track: &FileTrack, floor: &str, palette: Palette) -> Option<Path> {
    let points: Vec<[f64; 2]> = track
        .steps
        .iter()
        .filter_map(|s| s.estimate.as_ref())
        .filter(|e| e.floor == floor)
        .map(|e| [e.position_m.0, e.position_m.1])
        .collect();
    (points.len() > 1).then(|| Path {
        name: "track".into(),
        points,
        colour: palette.estimate.gamma_multiply(0.4),
        width: 1.5,
    })
}

/// The estimate, its circle and its nearest fingerprints.
fn estimate_marks(
    loaded: &Loaded,
    step: &Step,
    floor: &str,
    palette: Palette,
    marks: &mut Vec<Mark>,
    lines: &mut Vec<Path>,
) {
    let Some(e) = step.estimate.as_ref().filter(|e| e.floor == floor) else { return };
    let at = (e.position_m.0, e.position_m.1);
    for n in &e.neighbours {
        let Some(f) = loaded.map.survey.fingerprints.get(n.index) else { continue };
        marks.push(Mark {
            name: "nearest fingerprints".into(),
            at_m: (f.x_m, f.y_m),
            shape: Shape::Ring,
            radius: 6.0,
            colour: palette.tag_spot,
            label: None,
        });
    }
    lines.push(match &e.ellipse {
        Some(ellipse) => ellipse_path("uncertainty ellipse", at, ellipse, palette.estimate),
        None => Path::circle("uncertainty", at, e.uncertainty_m.max(0.05), palette.estimate),
    });
    marks.push(Mark {
        name: "estimate".into(),
        at_m: at,
        shape: Shape::Cross,
        radius: 9.0,
        colour: palette.estimate,
        label: Some(("estimate".into(), 0.3)),
    });
}

/// A simulated walk's receiver and its last seconds of path, or the spot clicked.
fn truth_marks(
    tracking: &Tracking,
    step: Option<&Step>,
    palette: Palette,
    marks: &mut Vec<Mark>,
    lines: &mut Vec<Path>,
) {
    if let (Some(truth), Some(step)) = (tracking.truth(), step) {
        let t = step.t_s;
        let points = (0..=40).map(|i| {
            let (x, y) = truth.at(t - TRUTH_TAIL_S * f64::from(40 - i) / 40.0);
            [x, y]
        });
        lines.push(Path { name: "true path".into(), points: points.collect(), colour: palette.truth, width: 1.0 });
        marks.push(Mark {
            name: "true position".into(),
            at_m: truth.at(t),
            shape: Shape::Plus,
            radius: 9.0,
            colour: palette.truth,
            label: Some(("truth".into(), 0.3)),
        });
    }
    if let Some(at) = tracking.clicked() {
        marks.push(Mark {
            name: "clicked".into(),
            at_m: at,
            shape: Shape::Plus,
            radius: 9.0,
            colour: palette.warning,
            label: Some(("clicked".into(), 0.3)),
        });
    }
}
