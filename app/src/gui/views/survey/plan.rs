//! The floor plan: the plan image in floor metres (zoom with the wheel or Ctrl+wheel, pan by dragging,
//! double-click to fit), the fingerprints as dots, the beacons as diamonds, the spot being tagged, and a
//! beacon's strength as a heatmap with the sparse places greyed. A click does what the mode says: select
//! the nearest fingerprint, set the spot to tag, end a walk, place a beacon, pick a calibration point, set
//! the origin, or move the selected fingerprint.

use std::collections::HashMap;

use egui_plot::{MarkerShape, Plot, PlotImage, PlotPoint, PlotPoints, Points, Text};
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::localize::DEFAULT_FLOOR_DBFS;
use lumisurvey_core::survey::coverage::{Grid, strength_grid};
use lumisurvey_core::survey::{Edit, Fingerprint, Floor, PlanTransform};

use crate::gui::Command;
use crate::gui::theme::{Palette, heat};
use crate::gui::views::survey::document::Document;

/// The largest plan drawn at full resolution, pixels a side; a larger one is drawn scaled down.
const MAX_TEXTURE_SIDE: u32 = 4096;
/// A plan of more pixels than this is refused rather than decoded.
const MAX_PLAN_PIXELS: u64 = 200_000_000;
/// A click selects a fingerprint within this many points of the pointer.
const PICK_RADIUS_PT: f32 = 12.0;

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
    /// The floor's transform with the scale that puts A and B `distance_m` apart (origin kept).
    pub fn apply(&self, transform: &PlanTransform) -> Option<PlanTransform> {
        let (a, b) = (self.a_px?, self.b_px?);
        let px = (b.0 - a.0).hypot(b.1 - a.1);
        (px > 0.0 && self.distance_m > 0.0 && self.distance_m.is_finite())
            .then(|| PlanTransform { scale_px_per_m: px / self.distance_m, ..*transform })
    }
}

struct PlanImage {
    texture: egui::TextureHandle,
    size_px: (u32, u32),
}

struct HeatCache {
    key: (u64, String, BeaconId, u32),
    texture: egui::TextureHandle,
    grid: Grid,
    range_dbfs: (f64, f64),
}

/// The plan view's state.
#[derive(Default)]
pub struct PlanPanel {
    /// The floor shown, by ID.
    pub floor: String,
    pub mode: ClickMode,
    pub selected: Option<usize>,
    /// The beacon whose strength is drawn, if any.
    pub heat_beacon: Option<BeaconId>,
    /// Cells farther than this from any fingerprint are greyed, metres.
    pub sparse_m: f64,
    pub calibration: Calibration,
    plans: HashMap<String, Result<PlanImage, String>>,
    heat: Option<HeatCache>,
    /// The last frame's plot transform: where a floor point is on the screen (tests click through it).
    pub transform: Option<egui_plot::PlotTransform>,
    fit: bool,
}

impl std::fmt::Debug for PlanPanel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlanPanel").field("floor", &self.floor).field("mode", &self.mode).finish_non_exhaustive()
    }
}

/// Decodes a plan image, refusing one too large to hold and scaling down one too large to draw.
pub fn decode_plan(bytes: &[u8]) -> Result<(egui::ColorImage, (u32, u32)), String> {
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("not an image: {e}"))?;
    let (w, h) = reader.into_dimensions().map_err(|e| format!("not a PNG or JPEG image: {e}"))?;
    if u64::from(w) * u64::from(h) > MAX_PLAN_PIXELS {
        return Err(format!("the plan is {w} x {h} pixels, more than this tool draws: scale it down first"));
    }
    let mut image = image::load_from_memory(bytes).map_err(|e| format!("cannot decode the plan: {e}"))?;
    if w.max(h) > MAX_TEXTURE_SIDE {
        image = image.thumbnail(MAX_TEXTURE_SIDE, MAX_TEXTURE_SIDE);
    }
    let rgba = image.to_rgba8();
    let size = [rgba.width() as usize, rgba.height() as usize];
    Ok((egui::ColorImage::from_rgba_unmultiplied(size, rgba.as_raw()), (w, h)))
}

impl PlanPanel {
    pub fn new() -> Self {
        Self { sparse_m: 1.0, fit: true, ..Self::default() }
    }

    /// Shows `floor` (by ID), fitting the view to it.
    pub fn show_floor(&mut self, floor: &str) {
        self.floor = floor.to_owned();
        self.selected = None;
        self.fit = true;
    }

    /// Forgets the selection and a pending pick of an item by index (after an undo or redo).
    pub fn forget_picks(&mut self) {
        self.selected = None;
        if matches!(self.mode, ClickMode::PlaceBeacon(_) | ClickMode::MoveSelected) {
            self.mode = ClickMode::Select;
        }
    }

    /// Forgets what was drawn from the previous survey.
    pub fn reset(&mut self, doc: &Document) {
        self.plans.clear();
        self.heat = None;
        self.selected = None;
        self.mode = ClickMode::Select;
        self.calibration = Calibration::default();
        self.show_floor(doc.survey.floors.first().map_or("0", |f| f.id.as_str()));
    }

    pub fn current_floor<'a>(&self, doc: &'a Document) -> Option<(usize, &'a Floor)> {
        doc.survey.floors.iter().enumerate().find(|(_, f)| f.id == self.floor)
    }

    /// The plan's problem, if its image could not be shown.
    pub fn plan_error(&self, floor: &Floor) -> Option<&str> {
        let plan = floor.plan.as_ref()?;
        self.plans.get(plan)?.as_ref().err().map(String::as_str)
    }

    fn plan_image(&mut self, ctx: &egui::Context, doc: &Document, floor: &Floor) -> Option<&PlanImage> {
        let plan = floor.plan.clone()?;
        let entry = self.plans.entry(plan.clone()).or_insert_with(|| {
            let bytes = doc.plan_bytes(&plan).map_err(|e| format!("{e:#}"))?;
            let (image, size_px) = decode_plan(&bytes)?;
            let texture = ctx.load_texture(format!("plan {plan}"), image, egui::TextureOptions::LINEAR);
            Ok(PlanImage { texture, size_px })
        });
        entry.as_ref().ok()
    }

    /// The rectangle of floor metres the plan covers (`(min, max)`), or around the fingerprints.
    fn extent_m(
        &self,
        floor: &Floor,
        size_px: Option<(u32, u32)>,
        fingerprints: &[&Fingerprint],
    ) -> ((f64, f64), (f64, f64)) {
        if let Some((w, h)) = size_px.or(floor.plan_size_px) {
            let t = &floor.plan_from_floor;
            let corners = [(0.0, 0.0), (f64::from(w), 0.0), (0.0, f64::from(h)), (f64::from(w), f64::from(h))]
                .map(|(x, y)| t.floor_from_plan(x, y));
            let fold = |f: fn(f64, f64) -> f64, pick: fn(&(f64, f64)) -> f64| {
                corners.iter().map(pick).reduce(f).unwrap_or(0.0)
            };
            return (
                (fold(f64::min, |c| c.0), fold(f64::min, |c| c.1)),
                (fold(f64::max, |c| c.0), fold(f64::max, |c| c.1)),
            );
        }
        let mut lo = (0.0f64, 0.0f64);
        let mut hi = (1.0f64, 1.0f64);
        for f in fingerprints {
            lo = (lo.0.min(f.x_m - 1.0), lo.1.min(f.y_m - 1.0));
            hi = (hi.0.max(f.x_m + 1.0), hi.1.max(f.y_m + 1.0));
        }
        (lo, hi)
    }

    fn heat_cache(
        &mut self,
        ctx: &egui::Context,
        doc: &Document,
        extent: ((f64, f64), (f64, f64)),
        beacon: BeaconId,
    ) -> Option<&HeatCache> {
        let key = (doc.generation, self.floor.clone(), beacon, (self.sparse_m * 1000.0) as u32);
        if self.heat.as_ref().is_some_and(|h| h.key == key) {
            return self.heat.as_ref();
        }
        let on_floor: Vec<&Fingerprint> = doc.survey.fingerprints.iter().filter(|f| f.floor == self.floor).collect();
        let values: Vec<f64> = on_floor.iter().filter_map(|f| f.amplitude_dbfs(beacon)).collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            self.heat = None;
            return None;
        }
        let (min, max) = extent;
        let cell_m = ((max.0 - min.0).max(max.1 - min.1) / 200.0).max(0.05);
        let sparse_m = self.sparse_m.max(0.05);
        let grid = strength_grid(on_floor.iter().copied(), beacon, extent, cell_m, 2.0 * sparse_m, DEFAULT_FLOOR_DBFS);
        let mut pixels = vec![egui::Color32::TRANSPARENT; grid.columns * grid.rows];
        for row in 0..grid.rows {
            for column in 0..grid.columns {
                let i = row * grid.columns + column;
                // Image rows go down; grid rows go up the floor.
                let at = (grid.rows - 1 - row) * grid.columns + column;
                if grid.nearest_m[i] > sparse_m {
                    pixels[at] = egui::Color32::from_rgba_unmultiplied(128, 128, 128, 150);
                } else if let Some(v) = grid.strength_dbfs[i] {
                    let t = ((v - lo) / (hi - lo).max(1e-6)) as f32;
                    pixels[at] = heat(t).gamma_multiply(0.75);
                }
            }
        }
        let image = egui::ColorImage::new([grid.columns, grid.rows], pixels);
        let texture = ctx.load_texture("heatmap", image, egui::TextureOptions::NEAREST);
        self.heat = Some(HeatCache { key, texture, grid, range_dbfs: (lo, hi) });
        self.heat.as_ref()
    }

    /// The strength range and sparse share of the heatmap last drawn, for the legend.
    pub fn heat_legend(&self) -> Option<((f64, f64), f64)> {
        self.heat.as_ref().map(|h| (h.range_dbfs, h.grid.sparse_fraction(self.sparse_m)))
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, doc: &Document, tag_spot: Option<(f64, f64)>) -> Option<Command> {
        let palette = Palette::of(ui);
        let Some((floor_index, floor)) = self.current_floor(doc).map(|(i, f)| (i, f.clone())) else {
            ui.label("This survey has no floor yet: add one with a plan (Survey panel, Floors).");
            return None;
        };
        ui.horizontal(|ui| {
            ui.label(egui::RichText::new(self.mode.hint()).color(palette.dim));
            if self.mode != ClickMode::Select && ui.small_button("Cancel").clicked() {
                self.mode = ClickMode::Select;
            }
        });
        let plan = self.plan_image(ui.ctx(), doc, &floor).map(|p| (p.texture.id(), p.size_px));
        let fps: Vec<&Fingerprint> = doc.survey.fingerprints.iter().filter(|f| f.floor == floor.id).collect();
        let extent = self.extent_m(&floor, plan.map(|p| p.1), &fps);
        let heat = self.heat_beacon.and_then(|b| self.heat_cache(ui.ctx(), doc, extent, b)).map(|h| {
            let g = &h.grid;
            let size = (g.columns as f64 * g.cell_m, g.rows as f64 * g.cell_m);
            (h.texture.id(), (g.min_m.0 + size.0 / 2.0, g.min_m.1 + size.1 / 2.0), size)
        });
        let mut plot =
            Plot::new("plan").data_aspect(1.0).x_axis_label("x, m").y_axis_label("y, m").allow_double_click_reset(true);
        if std::mem::take(&mut self.fit) {
            plot = plot.reset().include_x(extent.0.0).include_x(extent.1.0).include_y(extent.0.1).include_y(extent.1.1);
        }
        let selected = self.selected;
        let calibration = self.calibration.clone();
        let response = plot.show(ui, |plot_ui| {
            if let Some((texture, (w, h))) = plan {
                let t = &floor.plan_from_floor;
                let centre = t.floor_from_plan(f64::from(w) / 2.0, f64::from(h) / 2.0);
                let scale = t.scale_px_per_m.max(1e-9);
                let size = egui::vec2((f64::from(w) / scale) as f32, (f64::from(h) / scale) as f32);
                plot_ui.image(PlotImage::new("plan", texture, PlotPoint::new(centre.0, centre.1), size));
            }
            if let Some((texture, centre, size)) = heat {
                let size = egui::vec2(size.0 as f32, size.1 as f32);
                plot_ui.image(PlotImage::new("heatmap", texture, PlotPoint::new(centre.0, centre.1), size));
            }
            let dots: Vec<[f64; 2]> = fps.iter().map(|f| [f.x_m, f.y_m]).collect();
            plot_ui.points(Points::new("fingerprints", PlotPoints::from(dots)).radius(2.5).color(palette.fingerprint));
            if let Some(f) = selected.and_then(|i| doc.survey.fingerprints.get(i)) {
                let at = vec![[f.x_m, f.y_m]];
                plot_ui.points(
                    Points::new("selected", PlotPoints::from(at)).radius(6.0).filled(false).color(palette.selected),
                );
            }
            for b in doc.survey.beacons.iter().filter(|b| b.floor.as_deref().is_none_or(|f| f == floor.id)) {
                let Some((x, y, _)) = b.position_m else { continue };
                let marker = Points::new(b.id.to_string(), PlotPoints::from(vec![[x, y]]))
                    .shape(MarkerShape::Diamond)
                    .radius(6.0)
                    .color(palette.beacon);
                plot_ui.points(marker);
                let label = if b.label.is_empty() { b.id.to_string() } else { b.label.clone() };
                plot_ui.text(Text::new(b.id.to_string(), PlotPoint::new(x, y + 0.35), label).color(palette.beacon));
            }
            if let Some((x, y)) = tag_spot {
                let spot = Points::new("spot", PlotPoints::from(vec![[x, y]])).shape(MarkerShape::Plus).radius(9.0);
                plot_ui.points(spot.color(palette.tag_spot));
            }
            let t = &floor.plan_from_floor;
            for (name, p) in [("A", calibration.a_px), ("B", calibration.b_px)] {
                if let Some(p) = p {
                    let (x, y) = t.floor_from_plan(p.0, p.1);
                    let mark = Points::new(name, PlotPoints::from(vec![[x, y]])).shape(MarkerShape::Cross).radius(7.0);
                    plot_ui.points(mark.color(palette.cursor_a));
                    plot_ui.text(Text::new(name, PlotPoint::new(x, y + 0.3), name).color(palette.cursor_a));
                }
            }
        });
        self.transform = Some(response.transform);
        if !response.response.clicked() {
            return None;
        }
        let pos = response.response.interact_pointer_pos()?;
        let at = response.transform.value_from_position(pos);
        let (x, y) = (at.x, at.y);
        self.click(doc, floor_index, &floor, (x, y), |f: &Fingerprint| {
            let p = response.transform.position_from_point(&PlotPoint::new(f.x_m, f.y_m));
            p.distance(pos)
        })
    }

    /// What a click at floor point `at_m` does in the current mode.
    fn click(
        &mut self,
        doc: &Document,
        floor_index: usize,
        floor: &Floor,
        at_m: (f64, f64),
        screen_distance: impl Fn(&Fingerprint) -> f32,
    ) -> Option<Command> {
        let (x, y) = at_m;
        match self.mode {
            ClickMode::Select => {
                let nearest = doc
                    .survey
                    .fingerprints
                    .iter()
                    .enumerate()
                    .filter(|(_, f)| f.floor == floor.id)
                    .map(|(i, f)| (i, screen_distance(f)))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                self.selected = nearest.filter(|n| n.1 <= PICK_RADIUS_PT).map(|n| n.0);
                None
            }
            ClickMode::Tag => {
                self.mode = ClickMode::Select;
                Some(Command::SetTagSpot(x, y))
            }
            ClickMode::WalkEnd => {
                self.mode = ClickMode::Select;
                Some(Command::EndWalk(x, y))
            }
            ClickMode::PlaceBeacon(i) => {
                self.mode = ClickMode::Select;
                let mut beacon = doc.survey.beacons.get(i)?.clone();
                let z = beacon.position_m.map_or(floor.height_m + 3.0, |p| p.2);
                beacon.position_m = Some((x, y, z));
                beacon.floor = Some(floor.id.clone());
                Some(Command::Edit(Edit::replace_beacon(&doc.survey, &format!("place {}", beacon.id), i, beacon)))
            }
            ClickMode::Calibrate => {
                let p = floor.plan_from_floor.plan_from_floor(x, y);
                let c = &mut self.calibration;
                if c.a_px.is_none() || c.b_px.is_some() {
                    *c = Calibration { a_px: Some(p), b_px: None, distance_m: c.distance_m };
                } else {
                    c.b_px = Some(p);
                    self.mode = ClickMode::Select;
                }
                None
            }
            ClickMode::Origin => {
                self.mode = ClickMode::Select;
                let mut f = floor.clone();
                f.plan_from_floor.origin_px = floor.plan_from_floor.plan_from_floor(x, y);
                self.fit = true;
                Some(Command::Edit(Edit::replace_floor(&doc.survey, "set the origin", floor_index, f)))
            }
            ClickMode::MoveSelected => {
                self.mode = ClickMode::Select;
                let i = self.selected?;
                let f = Fingerprint { x_m: x, y_m: y, ..doc.survey.fingerprints.get(i)?.clone() };
                Some(Command::Edit(Edit::replace_fingerprint(&doc.survey, "move a fingerprint", i, f)))
            }
        }
    }
}
