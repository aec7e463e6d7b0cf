//! The middle of the Photos view: the photo with its lit regions and the intermediates of Table I side by
//! side; the chosen region's curve with `L_max`, `L_min` and `L_thr`; its chips with the frame marked.

use egui::{Color32, FontId, Rect, Sense, Stroke, StrokeKind, TextureHandle, pos2, vec2};
use egui_plot::{Line, Plot, PlotPoints, Points, VLine};
use lumisurvey_core::camera::{RegionTrace, StripeAxis};
use lumisurvey_core::frame::{BeaconId, MANCHESTER_FRAME_CHIPS};

use super::{PhotoCommand, PhotoView};
use crate::gui::context::Context;
use crate::gui::theme::Palette;

/// The narrowest and widest a chip is drawn, points.
const CHIP_PX: (f32, f32) = (4.0, 14.0);

pub fn ui(ui: &mut egui::Ui, view: &PhotoView, cx: &mut Context<'_>) {
    let (Some(shown), Some(textures)) = (&view.shown, &view.textures) else {
        ui.centered_and_justified(|ui| {
            let text = if view.decoding.is_running() {
                "reading the photo..."
            } else {
                "Open a rolling-shutter photo (O) or a folder of them, or drop photos on the window: each lit \
                 region is decoded and every step of the decoder drawn here."
            };
            ui.label(text);
        });
        return;
    };
    let (width, height) = (ui.available_width(), ui.available_height());
    let chips_h = 46.0;
    let tiles_h = ((height - chips_h) * 0.45).clamp(90.0, 520.0);
    let region = shown.decode.trace.regions.get(view.region);
    ui.allocate_ui(vec2(width, tiles_h), |ui| {
        ui.horizontal_top(|ui| tiles_ui(ui, view, textures, tiles_h, cx));
    });
    ui.separator();
    let curve_h = (ui.available_height() - chips_h - 8.0).max(80.0);
    match region {
        Some(region) => {
            curve_ui(ui, region, curve_h);
            chips_ui(ui, region);
        }
        None => {
            ui.label("no lit region in this photo: nothing to draw a curve of");
        }
    }
}

/// The photo with its regions (clicking one chooses it), then blurred, normalized and binary: beside it in
/// a column for a landscape photo, in a row for a portrait one.
fn tiles_ui(ui: &mut egui::Ui, view: &PhotoView, textures: &super::Textures, height: f32, cx: &mut Context<'_>) {
    let Some(shown) = &view.shown else { return };
    let trace = &shown.decode.trace;
    let aspect = trace.width.max(1) as f32 / trace.height.max(1) as f32;
    let gap = ui.spacing().item_spacing;
    let available = ui.available_width() - gap.x;
    let caption_h = 16.0;
    // The largest size of the photo's shape within `w x h`, its caption under it.
    let fit = |w: f32, h: f32| {
        let h = (h - caption_h).min(w / aspect).max(1.0);
        vec2(h * aspect, h)
    };
    let photo = fit(available * 0.45, height);
    let sigma = shown.previews.as_ref().map_or(0.0, |p| p.sigma_px);
    let steps = [
        (&textures.blurred, format!("3a: blurred ({sigma:.1} px here)")),
        (&textures.normalized, "3b: normalized".to_owned()),
        (&textures.binary, "7: binary, from the chips".to_owned()),
    ];
    let photo_rect = tile(ui, &textures.photo, photo, "the photo, as the decoder sees it");
    regions_overlay(ui, view, photo_rect, cx);
    let mut rest = available - photo.x - gap.x;
    if let Some((i, crop)) = &textures.crop {
        let [w, h] = crop.size();
        let shape = w.max(1) as f32 / h.max(1) as f32;
        let hh = (height - caption_h).min(rest * 0.45 / shape).max(1.0);
        tile(ui, crop, vec2(hh * shape, hh), &format!("region {} at full resolution", i + 1));
        rest -= hh * shape + gap.x;
    }
    if aspect >= 1.0 {
        let each = fit(rest, (height - 2.0 * gap.y) / 3.0);
        ui.vertical(|ui| {
            for (texture, caption) in &steps {
                tile(ui, texture, each, caption);
            }
        });
    } else {
        let each = fit((rest - 2.0 * gap.x) / 3.0, height);
        for (texture, caption) in &steps {
            tile(ui, texture, each, caption);
        }
    }
}

/// Draws `texture` at `size` with `caption` under it; returns where the image is.
fn tile(ui: &mut egui::Ui, texture: &TextureHandle, size: egui::Vec2, caption: &str) -> Rect {
    let mut rect = Rect::NOTHING;
    ui.vertical(|ui| {
        rect = ui.add(egui::Image::new((texture.id(), size))).rect;
        ui.add(egui::Label::new(egui::RichText::new(caption).small()).truncate()).on_hover_text(caption);
    });
    rect
}

fn regions_overlay(ui: &mut egui::Ui, view: &PhotoView, image: Rect, cx: &mut Context<'_>) {
    let Some(shown) = &view.shown else { return };
    let trace = &shown.decode.trace;
    let palette = Palette::of(ui);
    let (sx, sy) = (image.width() / trace.width.max(1) as f32, image.height() / trace.height.max(1) as f32);
    let painter = ui.painter_at(image);
    let response = ui.interact(image, ui.make_persistent_id("photo regions"), Sense::click());
    for (i, region) in trace.regions.iter().enumerate() {
        let r = region.rect;
        let on_screen = Rect::from_min_size(
            image.min + vec2(r.x as f32 * sx, r.y as f32 * sy),
            vec2((r.w as f32 * sx).max(2.0), (r.h as f32 * sy).max(2.0)),
        );
        let colour = if region.beacon.is_some() { palette.frame_ok } else { palette.frame_bad };
        let width = if i == view.region { 3.0 } else { 1.5 };
        painter.rect_stroke(on_screen, 0.0, Stroke::new(width, colour), StrokeKind::Inside);
        let name = region.beacon.as_ref().map_or_else(|| format!("{}", i + 1), |b| format!("{}: {}", i + 1, b.id));
        let at = on_screen.left_top() + vec2(3.0, 2.0);
        let galley = painter.layout_no_wrap(name, FontId::proportional(12.0), colour);
        painter.rect_filled(Rect::from_min_size(at, galley.size()).expand(1.0), 2.0, Color32::from_black_alpha(170));
        painter.galley(at, galley, colour);
        if response.clicked() && response.interact_pointer_pos().is_some_and(|p| on_screen.contains(p)) {
            cx.out.ask(PhotoCommand::Select(i));
        }
    }
}

/// Steps 3 to 5 of the chosen region: the normalized curve, its extrema, the envelopes, the threshold,
/// the binary curve under it, and the span read.
fn curve_ui(ui: &mut egui::Ui, region: &RegionTrace, height: f32) {
    let palette = Palette::of(ui);
    let c = &region.curve;
    let at = |i: usize| (c.start + i) as f64;
    let line =
        |v: &[f32]| PlotPoints::from(v.iter().enumerate().map(|(i, &y)| [at(i), f64::from(y)]).collect::<Vec<_>>());
    let points = |idx: &[usize]| -> PlotPoints {
        idx.iter().filter(|&&i| i < c.normalized.len()).map(|&i| [at(i), f64::from(c.normalized[i])]).collect()
    };
    let binary: PlotPoints = c.binary.iter().enumerate().map(|(i, &b)| [at(i), -0.35 + 0.25 * f64::from(b)]).collect();
    let axis = match region.axis {
        StripeAxis::Rows => "row",
        StripeAxis::Columns => "column",
    };
    ui.horizontal_wrapped(|ui| {
        let named = [
            (palette.waveform, "curve".to_owned()),
            (palette.dim, "L_max, L_min".to_owned()),
            (palette.decision, format!("L_thr = {:.2} L_max + {:.2} L_min", c.alpha, 1.0 - c.alpha)),
            (palette.cursor_a, "maxima, minima".to_owned()),
            (palette.chip_edge, "binary".to_owned()),
        ];
        for (colour, name) in named {
            ui.label(egui::RichText::new(format!("\u{25a0} {name}")).color(colour).small());
        }
    });
    Plot::new("photo curve")
        .height((height - 18.0).max(60.0))
        .x_axis_label(format!("{axis} of the photo"))
        .y_axis_label("normalized level")
        .show(ui, |plot| {
            plot.line(Line::new("curve", line(&c.normalized)).color(palette.waveform));
            plot.line(Line::new("L_max", line(&c.l_max)).color(palette.dim));
            plot.line(Line::new("L_min", line(&c.l_min)).color(palette.dim));
            plot.line(Line::new("L_thr", line(&c.l_thr)).color(palette.decision));
            plot.points(Points::new("maxima", points(&c.maxima)).radius(2.5).color(palette.cursor_a));
            plot.points(Points::new("minima", points(&c.minima)).radius(2.5).color(palette.cursor_a));
            plot.line(Line::new("binary", binary).color(palette.chip_edge));
            for edge in [region.span.0, region.span.1] {
                plot.vline(
                    VLine::new("span read", at(edge)).color(palette.dim).style(egui_plot::LineStyle::dashed_loose()),
                );
            }
        });
}

/// What a chip is in its frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    Sync,
    Id,
    Crc,
}

/// Where chip `k` falls in the Manchester frames that start `first` chips in, repeating back to back:
/// 6 chips of sync, 32 of the ID, 16 of the CRC (FRAME.md).
pub fn field(k: usize, first: usize) -> Field {
    match (k as i64 - first as i64).rem_euclid(MANCHESTER_FRAME_CHIPS as i64) {
        0..6 => Field::Sync,
        6..38 => Field::Id,
        _ => Field::Crc,
    }
}

/// The chips read, each a cell, bright or dark; under each, the frame field it belongs to.
fn chips_ui(ui: &mut egui::Ui, region: &RegionTrace) {
    let palette = Palette::of(ui);
    let Some(stripes) = &region.stripes else {
        let text = match (region.tone_period_rows, &region.beacon) {
            (Some(p), Some(b)) => format!(
                "a tone: stripes {p:.2} rows a period, {:.1} Hz, named {}",
                b.frequency_hz.unwrap_or_default(),
                b.id
            ),
            (Some(p), None) => format!("stripes {p:.2} rows a period; no tone named"),
            _ => region.failure.clone().unwrap_or_else(|| "no chips read".into()),
        };
        ui.label(text);
        return;
    };
    let manchester = match region.beacon.as_ref().map(|b| (b.id, b.first_chip, b.crc_ok)) {
        Some((BeaconId::Manchester(_), first, crc)) => Some((first, crc)),
        _ => None,
    };
    let summary = match (&region.beacon, manchester) {
        (Some(b), Some((first, crc))) => format!(
            "{} chips, {:.2} rows each; sync at chip {first}, ID {}, CRC {}",
            stripes.chips.len(),
            stripes.width_rows,
            b.id,
            if crc { "ok" } else { "bad" }
        ),
        (Some(b), None) => format!(
            "{} chips, {:.2} rows each; {} from chip {}",
            stripes.chips.len(),
            stripes.width_rows,
            b.id,
            b.first_chip
        ),
        (None, _) => format!(
            "{} chips, {:.2} rows each; {}",
            stripes.chips.len(),
            stripes.width_rows,
            region.failure.as_deref().unwrap_or("no frame found")
        ),
    };
    ui.horizontal_wrapped(|ui| {
        ui.label(summary);
        if manchester.is_some() {
            for (colour, name) in [(palette.cursor_a, "sync"), (palette.beacon, "ID"), (palette.cursor_b, "CRC")] {
                ui.label(egui::RichText::new(format!("\u{25a0} {name}")).color(colour).small());
            }
        }
    });
    let n = stripes.chips.len().max(1);
    let chip_px = (ui.available_width() / n as f32).clamp(CHIP_PX.0, CHIP_PX.1).floor();
    egui::ScrollArea::horizontal().id_salt("photo chips").show(ui, |ui| {
        let size = vec2(chip_px * n as f32, 20.0);
        let (rect, response) = ui.allocate_exact_size(size, Sense::hover());
        let painter = ui.painter_at(rect);
        for (k, &chip) in stripes.chips.iter().enumerate() {
            let x = rect.left() + k as f32 * chip_px;
            let cell = Rect::from_min_size(pos2(x, rect.top()), vec2(chip_px - 1.0, 12.0));
            let margin = stripes.margins.get(k).copied().unwrap_or(0.0).clamp(0.0, 0.5) * 2.0;
            let level = if chip == 1 { 140.0 + 115.0 * margin } else { 90.0 - 90.0 * margin } as u8;
            painter.rect_filled(cell, 1.0, Color32::from_gray(level));
            let colour = match manchester.map(|(first, _)| field(k, first)) {
                Some(Field::Sync) => palette.cursor_a,
                Some(Field::Id) => palette.beacon,
                Some(Field::Crc) => palette.cursor_b,
                _ => palette.dim,
            };
            painter.rect_filled(Rect::from_min_size(pos2(x, rect.top() + 14.0), vec2(chip_px - 1.0, 4.0)), 0.0, colour);
        }
        response.on_hover_text(
            "each chip read, brighter or darker the surer; the bar under it: the frame's sync, ID and CRC",
        );
    });
}
