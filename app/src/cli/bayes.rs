//! What `localize` and `track` share: the method, and for `--method bayes` the survey's light-field models
//! (`lumisurvey gp fit`) cached on a grid (`core::localize::bayes`).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args as ClapArgs;
use lumisurvey_core::gp::{ModelsFile, models, models_path};
use lumisurvey_core::localize::Method;
use lumisurvey_core::localize::bayes::LightMap;
use lumisurvey_core::survey::Survey;

use super::args::number;

/// How a query is placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LocateMethod {
    /// The mean of the k nearest fingerprints (in dB).
    Knn,
    /// The same, weighted by closeness.
    Wknn,
    /// The posterior of the light-field models (`gp fit`), with what was not heard.
    Bayes,
}

impl LocateMethod {
    /// The nearest-match method, if this is one.
    pub fn nearest(self) -> Option<Method> {
        match self {
            Self::Knn => Some(Method::Knn),
            Self::Wknn => Some(Method::Wknn),
            Self::Bayes => None,
        }
    }
}

/// The options of `--method bayes`.
#[derive(Debug, Clone, ClapArgs)]
pub struct BayesArgs {
    /// With --method bayes: the light-field models (default: beside the survey, S.models.ron, as `gp fit`
    /// saves them).
    #[arg(long, value_name = "M.ron")]
    models: Option<PathBuf>,
    /// With --method bayes: the spacing of the grid the posterior is taken on, metres.
    #[arg(long, value_name = "M", default_value_t = 0.1, value_parser = number(0.01, 10.0))]
    grid_m: f64,
}

/// The light map of `survey` (read from `survey_path`) from its models: refused if they are of another
/// survey, with a note naming the models that are stale.
pub fn light_map(survey_path: &Path, survey: &Survey, args: &BayesArgs) -> anyhow::Result<LightMap> {
    let path = args.models.clone().unwrap_or_else(|| models_path(survey_path));
    if args.models.is_none() && !path.exists() {
        anyhow::bail!(
            "--method bayes needs the survey's light-field models: none at {} (make them with `lumisurvey gp fit \
             --survey {}`, or name them with --models)",
            path.display(),
            survey_path.display()
        );
    }
    let file: ModelsFile = models::load(&path)?;
    let map = LightMap::new(survey, &file, args.grid_m).with_context(|| path.display().to_string())?;
    let stale = file.stale(survey);
    if !stale.is_empty() {
        let ids: Vec<String> = stale.iter().map(ToString::to_string).collect();
        note!(
            "warning: the models of {} no longer match the survey's readings (it changed since they were fit): \
             refit with `lumisurvey gp fit`",
            ids.join(", ")
        );
    }
    if map.spacing_m() > args.grid_m * 1.01 {
        note!(
            "note: the posterior's grid is {:.2} m, not {} m: the floors are too large for a finer one",
            map.spacing_m(),
            args.grid_m
        );
    }
    Ok(map)
}
