//! A survey made ready to locate against, off the UI thread: loaded and checked (a file), indexed, its
//! floors' plans decoded (those not decoded before), and its fingerprints drawn into an image per floor when
//! there are too many to draw as dots each frame. For the Bayes method, the survey's light-field models: read
//! from `S.models.ron` beside its file where they are its own and current, else fit (`core::gp`), then cached
//! on a grid.

use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::Arc;

use egui::{Color32, ColorImage};
use lumisurvey_core::gp::{FitOptions, ModelsFile, models};
use lumisurvey_core::localize::bayes::LightMap;
use lumisurvey_core::survey::{self, Severity, Survey, validate};

use super::tracking::LoadedMap;
use crate::gui::jobs::Cancel;
use crate::gui::views::survey::document::plan_bytes;
use crate::gui::widgets::floor_plot::{Extent, decode_plan};

/// More fingerprints on a floor than this are drawn as an image, not as dots.
pub const DOTS_AS_IMAGE: usize = 2000;
/// The image's longer side, pixels.
const DOTS_IMAGE_SIDE: usize = 1024;

/// Which map: the open survey at a generation, or a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MapKey {
    Open(u64),
    File(PathBuf),
}

/// What a job is given.
#[derive(Debug)]
pub enum Work {
    Open { survey: Arc<Survey>, path: Option<PathBuf> },
    File(PathBuf),
}

/// A floor's fingerprints as an image over the rectangle of metres it covers.
#[derive(Debug, Clone)]
pub struct DotsImage {
    pub floor: String,
    pub image: ColorImage,
    pub extent_m: Extent,
}

/// A survey made ready.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub key: MapKey,
    pub map: LoadedMap,
    /// Plans decoded here: the plan's path as the survey names it, the image, its size in its own pixels.
    pub plans: Vec<(String, ColorImage, (u32, u32))>,
    pub plan_problems: Vec<String>,
    pub dots: Vec<DotsImage>,
}

/// Loads, indexes and draws what `work` names; the plans in `known` are already decoded.
pub fn load(key: MapKey, work: Work, known: &HashSet<String>, cancel: &Cancel) -> Result<Loaded, String> {
    let (survey, path, name) = match work {
        Work::Open { survey, path } => (survey, path, "the open survey".to_owned()),
        Work::File(path) => {
            let survey = survey::load(&path).map_err(|e| format!("{e:#}"))?;
            let errors = validate(&survey).into_iter().filter(|i| i.severity == Severity::Error).count();
            if errors > 0 {
                return Err(format!(
                    "{} has {errors} error(s): `lumisurvey survey validate` lists them",
                    path.display()
                ));
            }
            let name = path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into());
            (Arc::new(survey), Some(path), name)
        }
    };
    if survey.fingerprints.is_empty() {
        return Err(format!("{name} holds no fingerprints to locate against"));
    }
    let map = LoadedMap::new(Arc::clone(&survey), name);
    if cancel.is_cancelled() {
        return Err("cancelled".into());
    }
    let (mut plans, mut plan_problems) = (Vec::new(), Vec::new());
    for plan in survey.floors.iter().filter_map(|f| f.plan.as_deref()) {
        if known.contains(plan) || plans.iter().any(|(p, _, _)| p == plan) {
            continue;
        }
        match plan_bytes(path.as_deref(), plan).map_err(|e| format!("{e:#}")).and_then(|b| decode_plan(&b)) {
            Ok((image, size)) => plans.push((plan.to_owned(), image, size)),
            Err(e) => plan_problems.push(format!("plan {plan}: {e}")),
        }
    }
    let dots = survey.floors.iter().filter_map(|f| dots_image(&survey, &f.id)).collect();
    Ok(Loaded { key, map, plans, plan_problems, dots })
}

/// The fingerprints of `floor` as grey pixels, when there are more than [`DOTS_AS_IMAGE`].
fn dots_image(survey: &Survey, floor: &str) -> Option<DotsImage> {
    let on: Vec<(f64, f64)> = survey.fingerprints.iter().filter(|f| f.floor == floor).map(|f| (f.x_m, f.y_m)).collect();
    if on.len() <= DOTS_AS_IMAGE {
        return None;
    }
    let fold = |f: fn(f64, f64) -> f64, pick: fn(&(f64, f64)) -> f64| on.iter().map(pick).reduce(f).unwrap_or(0.0);
    let (min, max) =
        ((fold(f64::min, |p| p.0), fold(f64::min, |p| p.1)), (fold(f64::max, |p| p.0), fold(f64::max, |p| p.1)));
    let span = (max.0 - min.0).max(max.1 - min.1).max(1e-3);
    let cell = span / DOTS_IMAGE_SIDE as f64;
    let (w, h) = (((max.0 - min.0) / cell) as usize + 1, ((max.1 - min.1) / cell) as usize + 1);
    let mut pixels = vec![Color32::TRANSPARENT; w * h];
    for &(x, y) in &on {
        let (c, r) = (((x - min.0) / cell) as usize, ((max.1 - y) / cell) as usize);
        if let Some(p) = pixels.get_mut(r.min(h - 1) * w + c.min(w - 1)) {
            *p = Color32::from_rgba_unmultiplied(140, 140, 140, 200);
        }
    }
    // Image rows go down from the top of the floor.
    let extent_m = ((min.0, max.1 - h as f64 * cell), (min.0 + w as f64 * cell, max.1));
    Some(DotsImage { floor: floor.to_owned(), image: ColorImage::new([w, h], pixels), extent_m })
}

/// The light map of `survey` (saved at `path`, if it is): its saved models where they are its own and
/// none is stale, else every beacon's model fit here (one length scale per axis, one restart), beacons that
/// cannot have one skipped.
pub fn light_map(survey: &Survey, path: Option<&std::path::Path>, cancel: &Cancel) -> Result<LightMap, String> {
    let saved = path
        .map(models::models_path)
        .filter(|p| p.exists())
        .and_then(|p| models::load(&p).ok())
        .filter(|m| m.survey == survey.name && m.stale(survey).is_empty() && !m.models.is_empty());
    let file = match saved {
        Some(file) => file,
        None => {
            let mut file = ModelsFile::new(survey);
            let options = FitOptions { restarts: 1, ..FitOptions::default() };
            for beacon in survey.beacons.iter().map(|b| b.id) {
                if cancel.is_cancelled() {
                    return Err("cancelled".into());
                }
                if let Ok((model, _)) = models::fit_beacon(survey, beacon, &options) {
                    file.models.push(model);
                }
            }
            if file.models.is_empty() {
                return Err("no beacon of the survey is heard at enough fingerprints for a light-field model".into());
            }
            file
        }
    };
    LightMap::new(survey, &file, lumisurvey_core::localize::bayes::DEFAULT_SPACING_M).map_err(|e| e.to_string())
}
