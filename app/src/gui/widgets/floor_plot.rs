//! The floor plot any view of a floor draws: the plan image placed in floor metres, an image over it (a
//! heatmap), dots (fingerprints) and marks (beacons, a spot, picked points), with zoom (the wheel or
//! Ctrl+wheel), pan (drag) and fit (double-click). It knows nothing of surveys: the caller says what to draw
//! and reads the clicks from the response.

use egui::{Color32, TextureId};
use egui_plot::{MarkerShape, Plot, PlotImage, PlotPoint, PlotPoints, PlotResponse, Points, Text};
use lumisurvey_core::survey::PlanTransform;

/// The largest plan drawn at full resolution, pixels a side; a larger one is drawn scaled down.
const MAX_TEXTURE_SIDE: u32 = 4096;
/// A plan of more pixels than this is refused rather than decoded.
const MAX_PLAN_PIXELS: u64 = 200_000_000;

/// A rectangle of floor metres, `(min, max)`.
pub type Extent = ((f64, f64), (f64, f64));

/// Decodes a plan image, refusing one too large to hold and scaling down one too large to draw. Returns
/// the image and the plan's size in its own pixels (before any scaling).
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

/// A plan uploaded as a texture, with its size in its own pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    pub texture: TextureId,
    pub size_px: (u32, u32),
    pub transform: PlanTransform,
}

/// The rectangle of floor metres a plan of `size_px` covers under `transform`.
pub fn plan_extent_m(transform: &PlanTransform, (w, h): (u32, u32)) -> Extent {
    let corners = [(0.0, 0.0), (f64::from(w), 0.0), (0.0, f64::from(h)), (f64::from(w), f64::from(h))]
        .map(|(x, y)| transform.floor_from_plan(x, y));
    let fold = |f: fn(f64, f64) -> f64, pick: fn(&(f64, f64)) -> f64| corners.iter().map(pick).reduce(f).unwrap_or(0.0);
    ((fold(f64::min, |c| c.0), fold(f64::min, |c| c.1)), (fold(f64::max, |c| c.0), fold(f64::max, |c| c.1)))
}

/// An image laid over the floor: its texture and the rectangle of metres it covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Overlay {
    pub texture: TextureId,
    pub extent_m: Extent,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    Ring,
    Diamond,
    Plus,
    Cross,
    /// A hollow square: a point not yet in the map (a tag waiting for Accept).
    Square,
}

/// A marked point, with a label above it if any.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    pub name: String,
    pub at_m: (f64, f64),
    pub shape: Shape,
    pub radius: f32,
    pub colour: Color32,
    /// The text, and how far above the point it is written, metres.
    pub label: Option<(String, f64)>,
}

/// A line in floor metres: a trail, a circle of uncertainty.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub name: String,
    pub points: Vec<[f64; 2]>,
    pub colour: Color32,
    pub width: f32,
}

impl Path {
    /// A circle of `radius_m` round `centre_m`, as a closed line of 48 segments.
    pub fn circle(name: &str, centre_m: (f64, f64), radius_m: f64, colour: Color32) -> Self {
        let points = (0..=48)
            .map(|i| {
                let a = f64::from(i) / 48.0 * std::f64::consts::TAU;
                [centre_m.0 + radius_m * a.cos(), centre_m.1 + radius_m * a.sin()]
            })
            .collect();
        Self { name: name.to_owned(), points, colour, width: 1.5 }
    }
}

/// More simulated fingerprints than this are drawn as faint dots, not rings (see [`FloorPlot::ui`]).
pub const MAX_RINGS: usize = 2_000;

/// What to draw, bottom to top.
#[derive(Debug, Clone, PartialEq)]
pub struct FloorPlot {
    pub plan: Option<Plan>,
    pub overlay: Option<Overlay>,
    pub dots: Vec<[f64; 2]>,
    pub dot_colour: Color32,
    /// Fingerprints drawn as rings: those a simulator made (faint dots when more than [`MAX_RINGS`]).
    pub hollow_dots: Vec<[f64; 2]>,
    pub lines: Vec<Path>,
    pub marks: Vec<Mark>,
    /// Fit the view to this rectangle (a new floor), forgetting zoom and pan.
    pub fit_m: Option<Extent>,
}

impl FloorPlot {
    pub fn ui(self, ui: &mut egui::Ui, id: &str) -> PlotResponse<()> {
        let mut plot =
            Plot::new(id).data_aspect(1.0).x_axis_label("x, m").y_axis_label("y, m").allow_double_click_reset(true);
        if let Some((min, max)) = self.fit_m {
            plot = plot.reset().include_x(min.0).include_x(max.0).include_y(min.1).include_y(max.1);
        }
        plot.show(ui, |plot_ui| {
            if let Some(plan) = self.plan {
                let (w, h) = (f64::from(plan.size_px.0), f64::from(plan.size_px.1));
                let t = &plan.transform;
                let centre = t.floor_from_plan(w / 2.0, h / 2.0);
                let scale = t.scale_px_per_m.max(1e-9);
                let size = egui::vec2((w / scale) as f32, (h / scale) as f32);
                plot_ui.image(PlotImage::new("plan", plan.texture, PlotPoint::new(centre.0, centre.1), size));
            }
            if let Some(Overlay { texture, extent_m: (min, max) }) = self.overlay {
                let centre = PlotPoint::new((min.0 + max.0) / 2.0, (min.1 + max.1) / 2.0);
                let size = egui::vec2((max.0 - min.0) as f32, (max.1 - min.1) as f32);
                plot_ui.image(PlotImage::new("heatmap", texture, centre, size));
            }
            if !self.dots.is_empty() {
                let dots = Points::new("fingerprints", PlotPoints::from(self.dots));
                plot_ui.points(dots.radius(2.5).color(self.dot_colour));
            }
            if self.hollow_dots.len() > MAX_RINGS {
                // A ring is a stroked circle, tessellated with its feathering: 10,000 of them cost 18 ms a
                // frame against 1 ms for dots. Many are drawn as faint dots instead.
                let dots = Points::new("simulated fingerprints", PlotPoints::from(self.hollow_dots));
                plot_ui.points(dots.radius(2.0).color(self.dot_colour.gamma_multiply(0.45)));
            } else if !self.hollow_dots.is_empty() {
                let dots = Points::new("simulated fingerprints", PlotPoints::from(self.hollow_dots));
                plot_ui.points(dots.radius(3.0).filled(false).color(self.dot_colour));
            }
            for path in self.lines {
                let line = egui_plot::Line::new(path.name, PlotPoints::from(path.points));
                plot_ui.line(line.color(path.colour).width(path.width));
            }
            for mark in self.marks {
                mark_ui(plot_ui, mark);
            }
        })
    }
}

fn mark_ui(plot_ui: &mut egui_plot::PlotUi<'_>, mark: Mark) {
    let (x, y) = mark.at_m;
    let points = Points::new(mark.name.clone(), PlotPoints::from(vec![[x, y]])).radius(mark.radius).color(mark.colour);
    plot_ui.points(match mark.shape {
        Shape::Ring => points.filled(false),
        Shape::Diamond => points.shape(MarkerShape::Diamond),
        Shape::Plus => points.shape(MarkerShape::Plus),
        Shape::Cross => points.shape(MarkerShape::Cross),
        Shape::Square => points.shape(MarkerShape::Square).filled(false),
    });
    if let Some((text, above_m)) = mark.label {
        plot_ui.text(Text::new(mark.name, PlotPoint::new(x, y + above_m), text).color(mark.colour));
    }
}
