//! The floor plan of the survey view: the floor plot (plan image, fingerprints as dots, beacons as
//! diamonds, the spot being tagged, a beacon's coverage as a heatmap with the sparse places greyed) and what
//! a click on it does in the current mode: select the nearest fingerprint, set the spot to tag, end a walk,
//! place a beacon, pick a calibration point, set the origin, or move the selected fingerprint. The heatmap
//! is worked out by a job, for the survey's generation; the last one stays drawn until the next lands.
//! Beside it, the heatmap's colour bar; over it, a finished tag's points (hollow squares) before Accept,
//! the calibration's line from A to B, and a dot's readings on hover.

use std::collections::{BTreeSet, HashMap};

use egui_plot::PlotPoint;
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::survey::coverage::Grid;
use lumisurvey_core::survey::{Edit, Fingerprint, Floor, PlanTransform};

use super::SurveyCommand;
use super::coverage::{Ask, Coverage, coverage};
use super::document::Document;
use super::tagging::Pending;
use crate::gui::context::Context;
use crate::gui::jobs::{Latest, Spawner};
use crate::gui::theme::Palette;
use crate::gui::widgets::floor_plot::{
    Extent, FloorPlot, Mark, Overlay, Path, Plan, Shape, decode_plan, plan_extent_m,
};
use crate::gui::widgets::heatmap::{colour_bar_ui, grid_extent_m};
use crate::words::position_m;

/// A fingerprint a simulator made (its receiver is the simulator, as a tag from a simulated source records):
/// drawn as a ring, not a dot, so a map of simulated readings is never taken for a measured one.
pub fn is_simulated(f: &Fingerprint) -> bool {
    f.receiver.starts_with("simulated")
}

/// A click selects a fingerprint within this many points of the pointer.
const PICK_RADIUS_PT: f32 = 12.0;

/// What a new floor asks for until its scale is set.
pub const CALIBRATE_PROMPT: &str = "Calibrate the scale: click two points a known distance apart.";

/// The tag drawn over the plan: the spot, and the points a finished tag would add.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tag<'a> {
    pub spot: Option<(f64, f64)>,
    pub pending: Option<&'a Pending>,
}

/// What a click on the plan does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ClickMode {
    #[default]
    Select,
    /// Sets the spot to tag (and, walking, the start).
    Tag,
    /// Ends the walk in progress here.
    WalkEnd,
    PlaceBeacon(usize),
    Calibrate,
    Origin,
    MoveSelected,
}

impl ClickMode {
    pub fn hint(self) -> &'static str {
        match self {
            Self::Select => "Click a dot to select it; drag to pan, scroll to zoom, double-click to fit.",
            Self::Tag => "Click where you stand.",
            Self::WalkEnd => "Click where the walk ended.",
            Self::PlaceBeacon(_) => "Click where the beacon is.",
            Self::Calibrate => "Click two points a known distance apart.",
            Self::Origin => "Click the point that is x = 0, y = 0.",
            Self::MoveSelected => "Click where the selected fingerprint belongs.",
        }
    }
}

/// Two plan points (pixels) a typed distance apart.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub a_px: Option<(f64, f64)>,
    pub b_px: Option<(f64, f64)>,
    pub distance_m: f64,
}

impl Default for Calibration {
    fn default() -> Self {
        Self { a_px: None, b_px: None, distance_m: 1.0 }
    }
}

impl Calibration {
    /// How far apart A and B are at `transform`'s scale, metres.
    pub fn distance_at(&self, transform: &PlanTransform) -> Option<f64> {
        let (a, b) = (self.a_px?, self.b_px?);
        let px = (b.0 - a.0).hypot(b.1 - a.1);
        (transform.scale_px_per_m > 0.0).then(|| px / transform.scale_px_per_m)
    }

    /// The floor's transform with the scale that puts A and B `distance_m` apart (origin kept).
    pub fn apply(&self, transform: &PlanTransform) -> Option<PlanTransform> {
        let (a, b) = (self.a_px?, self.b_px?);
        let px = (b.0 - a.0).hypot(b.1 - a.1);
        (px > 0.0 && self.distance_m > 0.0 && self.distance_m.is_finite())
            .then(|| PlanTransform { scale_px_per_m: px / self.distance_m, ..*transform })
    }
}

/// What the heatmap was made for: the survey's generation, the floor, the beacon, the sparse distance
/// (millimetres).
type HeatKey = (u64, String, BeaconId, u32);

/// A plan image uploaded, with its size in its own pixels; or why it could not be.
type PlanImage = Result<(egui::TextureHandle, (u32, u32)), String>;

/// A heatmap uploaded.
struct HeatTexture {
    key: HeatKey,
    texture: egui::TextureHandle,
    grid: Grid,
    range_dbfs: (f64, f64),
}

/// The plan view's state.
#[derive(Default)]
pub struct PlanView {
    /// The floor shown, by ID.
    pub floor: String,
    pub mode: ClickMode,
    pub selected: Option<usize>,
    /// The beacon whose strength is drawn, if any.
    pub heat_beacon: Option<BeaconId>,
    /// Cells farther than this from any fingerprint are greyed, metres.
    pub sparse_m: f64,
    pub calibration: Calibration,
    /// Plan images by their path, uploaded, or why not.
    plans: HashMap<String, PlanImage>,
    heat: Option<HeatTexture>,
    heat_job: Latest<HeatKey, Option<Coverage>>,
    /// The last frame's plot transform: where a floor point is on the screen (tests click through it).
    pub transform: Option<egui_plot::PlotTransform>,
    /// The last frame's marks, as drawn (tests read them).
    pub marks_drawn: Vec<Mark>,
    /// Floors (by ID) added here whose scale is still the guess they were added with.
    uncalibrated: BTreeSet<String>,
    fit: bool,
}

impl std::fmt::Debug for PlanView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlanView").field("floor", &self.floor).field("mode", &self.mode).finish_non_exhaustive()
    }
}

impl PlanView {
    pub fn new() -> Self {
        Self { sparse_m: 1.0, fit: true, ..Self::default() }
    }

    /// Shows `floor` (by ID), fitting the view to it.
    pub fn show_floor(&mut self, floor: &str) {
        self.floor = floor.to_owned();
        self.selected = None;
        self.fit = true;
    }

    /// Asks for `floor`'s scale: it was added with a guess. The next two clicks are the calibration's.
    pub fn ask_calibration(&mut self, floor: &str) {
        self.uncalibrated.insert(floor.to_owned());
        self.calibration = Calibration::default();
        self.mode = ClickMode::Calibrate;
    }

    /// `floor`'s scale is still a guess.
    pub fn needs_calibration(&self, floor: &str) -> bool {
        self.uncalibrated.contains(floor)
    }

    /// `floor`'s scale was set.
    pub fn calibrated(&mut self, floor: &str) {
        self.uncalibrated.remove(floor);
    }

    /// Forgets the selection and a pending pick of an item by index (after an undo or redo).
    pub fn forget_picks(&mut self) {
        self.selected = None;
        if matches!(self.mode, ClickMode::PlaceBeacon(_) | ClickMode::MoveSelected) {
            self.mode = ClickMode::Select;
        }
    }

    /// Forgets what was drawn from the previous survey, and shows the new one's first floor with its first
    /// beacon's heatmap.
    pub fn reset(&mut self, doc: &Document) {
        self.plans.clear();
        self.heat = None;
        self.heat_job.cancel();
        self.selected = None;
        self.mode = ClickMode::Select;
        self.calibration = Calibration::default();
        self.uncalibrated.clear();
        self.show_floor(doc.survey.floors.first().map_or("0", |f| f.id.as_str()));
        self.heat_beacon = doc.survey.beacons.first().map(|b| b.id);
    }

    pub fn current_floor<'a>(&self, doc: &'a Document) -> Option<(usize, &'a Floor)> {
        doc.survey.floors.iter().enumerate().find(|(_, f)| f.id == self.floor)
    }

    /// The plan's problem, if its image could not be shown.
    pub fn plan_error(&self, floor: &Floor) -> Option<&str> {
        let plan = floor.plan.as_ref()?;
        self.plans.get(plan)?.as_ref().err().map(String::as_str)
    }

    /// The strength range and sparse share of the heatmap drawn, for the legend.
    pub fn heat_legend(&self) -> Option<((f64, f64), f64)> {
        self.heat.as_ref().map(|h| (h.range_dbfs, h.grid.sparse_fraction(self.sparse_m)))
    }

    /// The share of the floor shown that has a fingerprint within the sparse distance, from the heatmap's grid
    /// when it is this floor's at this distance.
    pub fn covered_fraction(&self) -> Option<f64> {
        let h = self.heat.as_ref().filter(|h| h.key.1 == self.floor && h.key.3 == sparse_mm(self.sparse_m))?;
        Some(1.0 - h.grid.sparse_fraction(self.sparse_m))
    }

    /// A heatmap is being worked out.
    pub fn heat_pending(&self) -> bool {
        self.heat_job.is_running()
    }

    /// The floor's plan, decoded and uploaded the first time it is drawn.
    fn plan_image(&mut self, ctx: &egui::Context, doc: &Document, floor: &Floor) -> Option<Plan> {
        let plan = floor.plan.clone()?;
        let entry = self.plans.entry(plan.clone()).or_insert_with(|| {
            let bytes = doc.plan_bytes(&plan).map_err(|e| format!("{e:#}"))?;
            let (image, size_px) = decode_plan(&bytes)?;
            Ok((ctx.load_texture(format!("plan {plan}"), image, egui::TextureOptions::LINEAR), size_px))
        });
        let (texture, size_px) = entry.as_ref().ok()?;
        Some(Plan { texture: texture.id(), size_px: *size_px, transform: floor.plan_from_floor })
    }

    /// The heatmap to draw: the one for now once its job is done, until then the last one of this floor and
    /// beacon. Starts the job when what is asked changed.
    fn heat_overlay(
        &mut self,
        ctx: &egui::Context,
        doc: &Document,
        extent_m: Extent,
        jobs: &Spawner,
    ) -> Option<Overlay> {
        let Some(beacon) = self.heat_beacon else {
            self.heat = None;
            self.heat_job.cancel();
            return None;
        };
        let key = (doc.generation, self.floor.clone(), beacon, sparse_mm(self.sparse_m));
        let drawn = self.heat.as_ref().is_some_and(|h| h.key == key);
        if !drawn && self.heat_job.wants(&key) {
            let fingerprints = doc.survey.fingerprints.iter().filter(|f| f.floor == self.floor).cloned().collect();
            let ask = Ask { fingerprints, beacon, extent_m, sparse_m: self.sparse_m };
            self.heat_job.start(jobs, "heatmap", key.clone(), move |cancel| coverage(&ask, cancel));
        }
        if let Some(done) = self.heat_job.take(&key) {
            self.heat = done.map(|c| HeatTexture {
                key: key.clone(),
                texture: ctx.load_texture("heatmap", c.image, egui::TextureOptions::NEAREST),
                grid: c.grid,
                range_dbfs: c.range_dbfs,
            });
        }
        let heat = self.heat.as_ref().filter(|h| (&h.key.1, h.key.2) == (&key.1, key.2))?;
        Some(Overlay { texture: heat.texture.id(), extent_m: grid_extent_m(&heat.grid) })
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, doc: &Document, tag: Tag<'_>, cx: &mut Context<'_>) {
        let palette = Palette::of(ui);
        let Some((floor_index, floor)) = self.current_floor(doc).map(|(i, f)| (i, f.clone())) else {
            ui.label("This survey has no floor yet: add one with a plan (Survey panel, Floors).");
            return;
        };
        self.hint_ui(ui, &floor.id, palette);
        let plan = self.plan_image(ui.ctx(), doc, &floor);
        let fps: Vec<&Fingerprint> = doc.survey.fingerprints.iter().filter(|f| f.floor == floor.id).collect();
        let extent = extent_m(&floor, plan.map(|p| p.size_px), &fps);
        let overlay = self.heat_overlay(ui.ctx(), doc, extent, cx.jobs);
        // The bar's room is kept while a heatmap is asked for, so that the plan does not jump when it lands.
        if self.heat_beacon.is_some() {
            let legend = overlay.and(self.heat_legend());
            egui::Panel::right("heat scale").resizable(false).exact_size(72.0).show(ui, |ui| {
                if let Some((range_dbfs, _)) = legend {
                    colour_bar_ui(ui, range_dbfs);
                }
            });
        }
        self.marks_drawn = self.marks(doc, &floor, tag, palette);
        let plot = FloorPlot {
            plan,
            overlay,
            dots: fps.iter().filter(|f| !is_simulated(f)).map(|f| [f.x_m, f.y_m]).collect(),
            dot_colour: palette.fingerprint,
            hollow_dots: fps.iter().filter(|f| is_simulated(f)).map(|f| [f.x_m, f.y_m]).collect(),
            lines: self.calibration_line(&floor, palette).into_iter().collect(),
            marks: self.marks_drawn.clone(),
            fit_m: std::mem::take(&mut self.fit).then_some(extent),
        };
        let response = plot.ui(ui, "plan");
        self.transform = Some(response.transform);
        let screen_distance = |f: &Fingerprint, pos: egui::Pos2| {
            response.transform.position_from_point(&PlotPoint::new(f.x_m, f.y_m)).distance(pos)
        };
        if let Some(pos) = response.response.hover_pos() {
            if let Some(f) = nearest(&fps, |f| screen_distance(f, pos)) {
                response.response.clone().on_hover_ui_at_pointer(|ui| readings_ui(ui, doc, f));
            }
        }
        if !response.response.clicked() {
            return;
        }
        let Some(pos) = response.response.interact_pointer_pos() else { return };
        let at = response.transform.value_from_position(pos);
        let command = self.click(doc, floor_index, &floor, (at.x, at.y), |f: &Fingerprint| screen_distance(f, pos));
        if let Some(command) = command {
            cx.out.ask(command);
        }
    }

    /// What a click does now, and (for a floor added with a guessed scale) the request to calibrate it.
    fn hint_ui(&mut self, ui: &mut egui::Ui, floor: &str, palette: Palette) {
        if self.needs_calibration(floor) {
            ui.colored_label(palette.warning, CALIBRATE_PROMPT);
        }
        ui.horizontal(|ui| {
            ui.label(egui::RichText::new(self.mode.hint()).color(palette.dim));
            if self.mode != ClickMode::Select && ui.small_button("Cancel").clicked() {
                self.mode = ClickMode::Select;
            }
        });
    }

    /// The line from calibration point A to B, once both are picked.
    fn calibration_line(&self, floor: &Floor, palette: Palette) -> Option<Path> {
        let (a, b) = (self.calibration.a_px?, self.calibration.b_px?);
        let t = &floor.plan_from_floor;
        let (a, b) = (t.floor_from_plan(a.0, a.1), t.floor_from_plan(b.0, b.1));
        Some(Path { name: "A to B".into(), points: vec![[a.0, a.1], [b.0, b.1]], colour: palette.cursor_a, width: 2.0 })
    }

    /// The selected fingerprint (ringed twice, to be found at a glance), the floor's beacons, the spot (a
    /// ringed cross), the tag's points waiting for Accept (those doubted in the warning colour), the
    /// calibration's points.
    fn marks(&self, doc: &Document, floor: &Floor, tag: Tag<'_>, palette: Palette) -> Vec<Mark> {
        let mark = |name: &str, at_m, shape, radius, colour| Mark {
            name: name.into(),
            at_m,
            shape,
            radius,
            colour,
            label: None,
        };
        let mut marks = Vec::new();
        let pending = tag.pending.map(|p| p.fingerprints.iter().zip(&p.doubts)).into_iter().flatten();
        for (f, doubts) in pending.filter(|(f, _)| f.floor == floor.id) {
            let (name, colour) =
                if doubts.is_empty() { ("pending", palette.tag_spot) } else { ("doubted", palette.warning) };
            marks.push(mark(name, (f.x_m, f.y_m), Shape::Square, 5.0, colour));
        }
        if let Some(f) = self.selected.and_then(|i| doc.survey.fingerprints.get(i)) {
            marks.push(mark("selected", (f.x_m, f.y_m), Shape::Ring, 6.0, palette.selected));
            marks.push(mark("selected", (f.x_m, f.y_m), Shape::Ring, 10.0, palette.selected));
        }
        for b in doc.survey.beacons.iter().filter(|b| b.floor.as_deref().is_none_or(|f| f == floor.id)) {
            let Some((x, y, _)) = b.position_m else { continue };
            let label = if b.label.is_empty() { b.id.to_string() } else { b.label.clone() };
            let diamond = mark(&b.id.to_string(), (x, y), Shape::Diamond, 6.0, palette.beacon);
            marks.push(Mark { label: Some((label, 0.35)), ..diamond });
        }
        if let Some(spot) = tag.spot {
            marks.push(mark("spot", spot, Shape::Plus, 12.0, palette.tag_spot));
            marks.push(mark("spot", spot, Shape::Ring, 8.0, palette.tag_spot));
        }
        let t = &floor.plan_from_floor;
        for (name, p) in [("A", self.calibration.a_px), ("B", self.calibration.b_px)] {
            let Some(p) = p else { continue };
            let cross = mark(name, t.floor_from_plan(p.0, p.1), Shape::Cross, 7.0, palette.cursor_a);
            marks.push(Mark { label: Some((name.to_owned(), 0.3)), ..cross });
        }
        marks
    }

    /// What a click at floor point `at_m` does in the current mode.
    fn click(
        &mut self,
        doc: &Document,
        floor_index: usize,
        floor: &Floor,
        at_m: (f64, f64),
        screen_distance: impl Fn(&Fingerprint) -> f32,
    ) -> Option<SurveyCommand> {
        let (x, y) = at_m;
        match self.mode {
            ClickMode::Select => {
                let on_floor: Vec<(usize, &Fingerprint)> =
                    doc.survey.fingerprints.iter().enumerate().filter(|(_, f)| f.floor == floor.id).collect();
                self.selected = nearest(&on_floor, |(_, f)| screen_distance(f)).map(|(i, _)| *i);
                None
            }
            ClickMode::Tag => {
                self.mode = ClickMode::Select;
                Some(SurveyCommand::SetTagSpot(x, y))
            }
            ClickMode::WalkEnd => {
                self.mode = ClickMode::Select;
                Some(SurveyCommand::EndWalk(x, y))
            }
            ClickMode::PlaceBeacon(i) => {
                self.mode = ClickMode::Select;
                let mut beacon = doc.survey.beacons.get(i)?.clone();
                let z = beacon.position_m.map_or(floor.height_m + 3.0, |p| p.2);
                beacon.position_m = Some((x, y, z));
                beacon.floor = Some(floor.id.clone());
                Some(SurveyCommand::Edit(Edit::replace_beacon(&doc.survey, &format!("place {}", beacon.id), i, beacon)))
            }
            ClickMode::Calibrate => {
                let p = floor.plan_from_floor.plan_from_floor(x, y);
                let c = &mut self.calibration;
                if c.a_px.is_none() || c.b_px.is_some() {
                    *c = Calibration { a_px: Some(p), b_px: None, distance_m: c.distance_m };
                } else {
                    c.b_px = Some(p);
                    // The distance starts at what the scale says now, to the centimetre: right if the scale is.
                    c.distance_m =
                        c.distance_at(&floor.plan_from_floor).map_or(c.distance_m, |d| (d * 100.0).round() / 100.0);
                    self.mode = ClickMode::Select;
                }
                None
            }
            ClickMode::Origin => {
                self.mode = ClickMode::Select;
                let mut f = floor.clone();
                f.plan_from_floor.origin_px = floor.plan_from_floor.plan_from_floor(x, y);
                self.fit = true;
                Some(SurveyCommand::Edit(Edit::replace_floor(&doc.survey, "set the origin", floor_index, f)))
            }
            ClickMode::MoveSelected => {
                self.mode = ClickMode::Select;
                Some(SurveyCommand::MoveFingerprint { index: self.selected?, to_m: (x, y) })
            }
        }
    }
}

/// The sparse distance in whole millimetres, for a heatmap's key.
fn sparse_mm(sparse_m: f64) -> u32 {
    (sparse_m * 1000.0) as u32
}

/// The rectangle of floor metres the plan covers, or around the fingerprints when there is no plan.
fn extent_m(floor: &Floor, size_px: Option<(u32, u32)>, fingerprints: &[&Fingerprint]) -> Extent {
    if let Some(size_px) = size_px.or(floor.plan_size_px) {
        return plan_extent_m(&floor.plan_from_floor, size_px);
    }
    let mut lo = (0.0f64, 0.0f64);
    let mut hi = (1.0f64, 1.0f64);
    for f in fingerprints {
        lo = (lo.0.min(f.x_m - 1.0), lo.1.min(f.y_m - 1.0));
        hi = (hi.0.max(f.x_m + 1.0), hi.1.max(f.y_m + 1.0));
    }
    (lo, hi)
}

/// The item nearest the pointer by `screen_distance`, if within [`PICK_RADIUS_PT`].
fn nearest<T>(items: &[T], screen_distance: impl Fn(&T) -> f32) -> Option<&T> {
    let (item, d) = items.iter().map(|t| (t, screen_distance(t))).min_by(|a, b| a.1.total_cmp(&b.1))?;
    (d <= PICK_RADIUS_PT).then_some(item)
}

/// A fingerprint's readings, for the tooltip of its dot: where, how long, and each beacon heard.
fn readings_ui(ui: &mut egui::Ui, doc: &Document, f: &Fingerprint) {
    ui.strong(format!("{} on floor {}", position_m((f.x_m, f.y_m)), f.floor));
    ui.label(format!("dwell {:.1} s, {}", f.dwell_s, crate::words::count(f.heard.len(), "beacon", "beacons")));
    for h in &f.heard {
        let label = doc.survey.beacon(h.id).map(|b| b.label.as_str()).filter(|l| !l.is_empty());
        let name = label.map_or_else(|| h.id.to_string(), |l| format!("{} ({l})", h.id));
        ui.label(format!("{name}: {:.1} dBFS", h.mean_dbfs));
    }
}
