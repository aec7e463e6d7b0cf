//! `lumisurvey plot`: the paper's figures as PNG files. `strength`: a beacon's readings against the
//! distance to its lamp, with its model's mean and two standard deviations there (Fig. 8); `ber`: bit error
//! rate against strength (Fig. 9); `gp`: a model's mean over two slices through the readings (Fig. 7),
//! a horizontal one and a vertical one (or, for readings all at one height, the mean and its standard
//! deviation over the horizontal slice).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::gp::{BeaconModel, Gp, Prediction, models};
use lumisurvey_core::survey;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::args::number;

#[derive(Debug, Subcommand)]
pub enum PlotCommand {
    /// A beacon's readings against the distance to its lamp, and its model there (the paper's Fig. 8).
    Strength(StrengthArgs),
    /// Bit error rate against strength in a recording (the paper's Fig. 9).
    Ber(BerArgs),
    /// A model's mean over a horizontal and a vertical slice through its readings (the paper's Fig. 7).
    Gp(GpArgs),
}

#[derive(Debug, Args)]
pub struct StrengthArgs {
    /// The survey; its beacon's position is where distances are measured from.
    #[arg(long, value_name = "S.ron")]
    survey: PathBuf,
    /// The models (default: S.models.ron beside the survey, if it is there).
    #[arg(long, value_name = "MODELS.ron")]
    models: Option<PathBuf>,
    /// The beacon (default: the one heard at the most fingerprints).
    #[arg(long, value_name = "ID")]
    beacon: Option<BeaconId>,
    #[arg(short = 'o', long = "output", value_name = "FIG.png")]
    output: PathBuf,
}

#[derive(Debug, Args)]
pub struct BerArgs {
    #[command(flatten)]
    recording: super::ber::Recording,
    #[arg(short = 'o', long = "output", value_name = "FIG.png")]
    output: PathBuf,
}

#[derive(Debug, Args)]
pub struct GpArgs {
    #[arg(long, value_name = "MODELS.ron")]
    models: PathBuf,
    /// The beacon (default: the file's first model).
    #[arg(long, value_name = "ID")]
    beacon: Option<BeaconId>,
    /// Cell size of the slices, metres.
    #[arg(long, value_name = "M", default_value_t = 0.05, value_parser = number(0.001, 100.0))]
    resolution_m: f64,
    #[arg(short = 'o', long = "output", value_name = "FIG.png")]
    output: PathBuf,
}

pub fn run(cmd: PlotCommand) -> anyhow::Result<()> {
    register_font()?;
    match cmd {
        PlotCommand::Strength(args) => strength(&args),
        PlotCommand::Ber(args) => ber(&args),
        PlotCommand::Gp(args) => gp(&args),
    }
}

pub(super) fn register_font() -> anyhow::Result<()> {
    plotters::style::register_font(
        "sans-serif",
        plotters::style::FontStyle::Normal,
        include_bytes!("../../../assets/fonts/DejaVuSans.ttf"),
    )
    .map_err(|_| anyhow::anyhow!("the plots' font does not load"))
}

/// A plotters failure as an error naming the figure.
pub(super) fn drawing<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("cannot draw {} ({e:?})", path.display())
}

/// Draws into `path` through a temporary file renamed into place, so a failed drawing leaves nothing half.
pub(super) fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    if path.extension().is_none_or(|e| !e.eq_ignore_ascii_case("png")) {
        bail!("the figure is written as PNG: name it .png: {}", path.display());
    }
    crate::files::replace_with(path, ".partial.png", |partial| {
        let root = BitMapBackend::new(partial, size).into_drawing_area();
        root.fill(&WHITE).map_err(drawing(path))?;
        draw(&root)?;
        root.present().map_err(drawing(path))?;
        Ok(())
    })?;
    note!("wrote {}", path.display());
    Ok(())
}

/// A beacon, each reading's distance and amplitude, and its model's prediction at each (when there is one).
type StrengthData = (BeaconId, Vec<(f64, f64)>, Vec<(f64, Prediction)>);

fn strength_data(args: &StrengthArgs) -> anyhow::Result<StrengthData> {
    let survey = survey::load(&args.survey)?;
    let beacon = match args.beacon {
        Some(b) => b,
        None => {
            let ids = survey.beacons.iter().map(|b| b.id);
            let Some(best) = ids.max_by_key(|&id| models::heard_at(&survey, id)) else {
                bail!("{} lists no beacons", args.survey.display());
            };
            best
        }
    };
    let Some((lx, ly, lz)) = survey.beacon(beacon).and_then(|b| b.position_m) else {
        bail!("{beacon} has no position in {}: distances cannot be measured", args.survey.display());
    };
    let readings = models::readings(&survey, beacon);
    if readings.is_empty() {
        bail!("{beacon} is heard at no fingerprint of {}", args.survey.display());
    }
    let models_path = args.models.clone().unwrap_or_else(|| models::models_path(&args.survey));
    let model = if args.models.is_some() || models_path.exists() {
        let file = models::load(&models_path)?;
        if file.stale(&survey).contains(&beacon) {
            note!("the model of {beacon} is stale: {} has changed since it was fit", args.survey.display());
        }
        file.model(beacon).map(BeaconModel::gp).transpose()?
    } else {
        None
    };
    let distance = |r: &(f64, f64, f64, f64)| ((r.0 - lx).powi(2) + (r.1 - ly).powi(2) + (r.2 - lz).powi(2)).sqrt();
    let measured: Vec<(f64, f64)> = readings.iter().map(|r| (distance(r), r.3)).collect();
    let fitted: Vec<(f64, Prediction)> = model.as_ref().map_or_else(Vec::new, |gp| {
        let points: Vec<f64> = readings.iter().flat_map(|r| [r.0, r.1, r.2]).collect();
        let mut out = vec![Prediction::default(); readings.len()];
        gp.predict_into(&points, &mut out);
        measured.iter().map(|m| m.0).zip(out).collect()
    });
    Ok((beacon, measured, fitted))
}

fn strength(args: &StrengthArgs) -> anyhow::Result<()> {
    let (beacon, measured, fitted) = strength_data(args)?;
    let (d_max, (y_lo, y_hi)) = (
        measured.iter().map(|m| m.0).fold(0.0, f64::max) * 1.05,
        span(
            measured
                .iter()
                .map(|m| m.1)
                .chain(fitted.iter().flat_map(|f| [f.1.mean - 2.0 * f.1.std(), f.1.mean + 2.0 * f.1.std()])),
        ),
    );
    draw_png(&args.output, (1000, 640), |root| {
        let err = drawing(&args.output);
        let title = format!("{beacon}: strength against distance to the lamp");
        let axes = ("distance to the lamp, m", "amplitude, dBFS");
        let mut chart = xy_chart(root, &title, (0.0..d_max.max(1e-3), y_lo..y_hi), axes, &args.output)?;
        let blue = RGBColor(40, 90, 200);
        chart
            .draw_series(measured.iter().map(|&(d, a)| Circle::new((d, a), 2, blue.mix(0.6).filled())))
            .map_err(&err)?
            .label(format!("readings ({})", measured.len()))
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, blue.filled()));
        if !fitted.is_empty() {
            let red = RGBColor(210, 60, 40);
            chart
                .draw_series(fitted.iter().map(|&(d, p)| {
                    PathElement::new(vec![(d, p.mean - 2.0 * p.std()), (d, p.mean + 2.0 * p.std())], red.mix(0.35))
                }))
                .map_err(&err)?
                .label("model: mean +- 2 std there")
                .legend(move |(x, y)| PathElement::new(vec![(x + 10, y - 6), (x + 10, y + 6)], red));
            chart.draw_series(fitted.iter().map(|&(d, p)| Cross::new((d, p.mean), 2, red))).map_err(&err)?;
        }
        legend(&mut chart, &args.output)
    })
}

/// Fig. 8's and Fig. 9's kind of chart: the plane of `x` and `y`, with its axes described.
pub(super) type XyChart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A titled chart over `x` and `y` with its axes described, as Figs. 8 and 9 draw theirs.
pub(super) fn xy_chart<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    title: &str,
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (x_desc, y_desc): (&str, &str),
    path: &Path,
) -> anyhow::Result<XyChart<'a, 'b>> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(x, y)
        .map_err(drawing(path))?;
    let mesh = chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).label_style(("sans-serif", 15)).draw();
    mesh.map_err(drawing(path))?;
    Ok(chart)
}

/// The series' legend, in the upper right.
pub(super) fn legend<'a, 'b: 'a>(chart: &mut XyChart<'a, 'b>, path: &Path) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(drawing(path))
}

/// Lowest and highest of `values`, padded by a twentieth (or by 1 when they are all one value).
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
    (lo - pad, hi + pad)
}

fn ber(args: &BerArgs) -> anyhow::Result<()> {
    let curve = super::ber::curve_of(&args.recording)?;
    let (x_lo, x_hi) = span(curve.bins.iter().map(|b| b.amplitude_dbfs));
    draw_png(&args.output, (1000, 640), |root| {
        let err = drawing(&args.output);
        let title = format!("{}: bit error rate against strength", args.recording.id);
        let axes = ("strength of a 32-bit sub-package, dBFS", "bit error rate");
        let mut chart = xy_chart(root, &title, (x_lo..x_hi, 0.0..0.7), axes, &args.output)?;
        let blue = RGBColor(40, 90, 200);
        let points: Vec<(f64, f64)> = curve.bins.iter().map(|b| (b.amplitude_dbfs, b.ber)).collect();
        chart
            .draw_series(LineSeries::new(points.clone(), blue.stroke_width(2)))
            .map_err(&err)?
            .label(format!("every sub-package ({})", curve.sub_packages))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], blue.stroke_width(2)));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, blue.filled()))).map_err(&err)?;
        let green = RGBColor(30, 150, 60);
        let kept: Vec<(f64, f64)> =
            curve.bins.iter().filter_map(|b| Some((b.amplitude_dbfs, b.ber_repetitive?))).collect();
        let kept_count: usize = curve.bins.iter().map(|b| b.repetitive).sum();
        chart
            .draw_series(kept.iter().map(|&p| TriangleMarker::new(p, 6, green.filled())))
            .map_err(&err)?
            .label(format!("those the repetition check keeps ({kept_count})"))
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, green.filled()));
        if let Some(t) = curve.threshold_dbfs {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(t, 0.0), (t, 0.7)], BLACK.mix(0.6))))
                .map_err(&err)?
                .label(format!("no wrong bit above {t:.1} dBFS"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        legend(&mut chart, &args.output)
    })
}

/// A slice of a model: `cells` values on a grid over two axes, the others held.
struct Slice {
    title: String,
    axes: (usize, usize),
    extent: ((f64, f64), (f64, f64)),
    cells: (usize, usize),
    values: Vec<f64>,
    unit: &'static str,
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];

/// Predictions of `gp` over `axes` of the readings' box at `resolution_m` (at most 400 cells a side),
/// the third axis at `held`; `std` for the standard deviation rather than the mean.
fn slice(
    gp: &Gp,
    readings: &[(f64, f64, f64, f64)],
    axes: (usize, usize),
    held: [f64; 3],
    resolution_m: f64,
    std: bool,
) -> Slice {
    let coordinate = |r: &(f64, f64, f64, f64), a: usize| [r.0, r.1, r.2][a];
    let range = |a: usize| span(readings.iter().map(|r| coordinate(r, a)));
    let (ex, ey) = (range(axes.0), range(axes.1));
    let count = |(lo, hi): (f64, f64)| (((hi - lo) / resolution_m).ceil() as usize).clamp(2, 400);
    let (nx, ny) = (count(ex), count(ey));
    let mut points = Vec::with_capacity(nx * ny * 3);
    for j in 0..ny {
        for i in 0..nx {
            let mut p = held;
            p[axes.0] = ex.0 + (ex.1 - ex.0) * (i as f64 + 0.5) / nx as f64;
            p[axes.1] = ey.0 + (ey.1 - ey.0) * (j as f64 + 0.5) / ny as f64;
            points.extend(p);
        }
    }
    let mut out = vec![Prediction::default(); nx * ny];
    gp.predict_into(&points, &mut out);
    let at = AXIS_NAMES
        .iter()
        .enumerate()
        .filter(|(a, _)| *a != axes.0 && *a != axes.1)
        .map(|(a, n)| format!("{n} = {:.2} m", held[a] + 0.0));
    let what = if std { "standard deviation" } else { "mean" };
    Slice {
        title: format!("{what}, {}", at.collect::<Vec<_>>().join(", ")),
        axes,
        extent: (ex, ey),
        cells: (nx, ny),
        values: out.iter().map(|p| if std { p.std() } else { p.mean }).collect(),
        unit: if std { "dB" } else { "dBFS" },
    }
}

/// Dark blue through green to yellow, for `t` in 0..1.
fn colour(t: f64) -> RGBColor {
    let stops =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * (stops.len() - 1) as f64;
    let (i, f) = ((t as usize).min(stops.len() - 2), t - (t as usize).min(stops.len() - 2) as f64);
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn gp(args: &GpArgs) -> anyhow::Result<()> {
    let file = models::load(&args.models)?;
    let model = match args.beacon {
        Some(b) => file.model(b).with_context(|| format!("{} holds no model of {b}", args.models.display()))?,
        None => file.models.first().with_context(|| format!("{} holds no models", args.models.display()))?,
    };
    let gp = model.gp()?;
    let r = &model.readings;
    let median = |a: usize| {
        let mut v: Vec<f64> = r.iter().map(|x| [x.0, x.1, x.2][a]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let held = [median(0), median(1), median(2)];
    let slices = if model.length_scales_m.get(2).is_some_and(Option::is_some) {
        [slice(&gp, r, (0, 1), held, args.resolution_m, false), slice(&gp, r, (0, 2), held, args.resolution_m, false)]
    } else {
        [slice(&gp, r, (0, 1), held, args.resolution_m, false), slice(&gp, r, (0, 1), held, args.resolution_m, true)]
    };
    draw_png(&args.output, (1400, 620), |root| {
        let err = drawing(&args.output);
        let root =
            root.titled(&format!("{}: the fitted light field", model.beacon), ("sans-serif", 24)).map_err(&err)?;
        for (panel, s) in root.split_evenly((1, 2)).iter().zip(&slices) {
            let (body, bar) = panel.split_horizontally(panel.dim_in_pixel().0.saturating_sub(90));
            let ((x0, x1), (y0, y1)) = s.extent;
            let mut chart = ChartBuilder::on(&body)
                .caption(&s.title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(&err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(format!("{}, m", AXIS_NAMES[s.axes.0]))
                .y_desc(format!("{}, m", AXIS_NAMES[s.axes.1]))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(&err)?;
            let (lo, hi) = s.values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(*v), h.max(*v)));
            let scale = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
            let (nx, ny) = s.cells;
            let (dx, dy) = ((x1 - x0) / nx as f64, (y1 - y0) / ny as f64);
            chart
                .draw_series((0..nx * ny).map(|k| {
                    let (i, j) = (k % nx, k / nx);
                    let (x, y) = (x0 + dx * i as f64, y0 + dy * j as f64);
                    Rectangle::new([(x, y), (x + dx, y + dy)], colour(scale(s.values[k])).filled())
                }))
                .map_err(&err)?;
            let mut legend = ChartBuilder::on(&bar)
                .margin_top(40)
                .margin_bottom(50)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..1.0, lo..hi.max(lo + 1e-9))
                .map_err(&err)?;
            legend
                .configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_desc(s.unit)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(&err)?;
            let steps = 100u32;
            let at = |k: u32| f64::from(k) / f64::from(steps);
            legend
                .draw_series((0..steps).map(|k| {
                    let (a, b) = (lo + (hi - lo) * at(k), lo + (hi - lo) * at(k + 1));
                    Rectangle::new([(0.0, a), (1.0, b)], colour(at(k)).filled())
                }))
                .map_err(&err)?;
        }
        Ok(())
    })
}
