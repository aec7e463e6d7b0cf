//! `lumisurvey gp fit`: one Gaussian-process model a beacon of its amplitude over position, from the
//! fingerprints of a survey that heard it, saved beside the survey (`S.models.ron`).
//! `lumisurvey gp predict`: those models' mean and standard deviation at the points of a CSV file.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use lumisurvey_core::frame::BeaconId;
use lumisurvey_core::gp::{self, FitOptions, Lengths, ModelsFile, Prediction, models};
use lumisurvey_core::survey::{self, csv};

#[derive(Debug, Subcommand)]
pub enum GpCommand {
    /// Fit one model a beacon to the fingerprints that heard it, and save them beside the survey.
    Fit(FitArgs),
    /// The models' mean (dBFS) and standard deviation (dB) at every point of a CSV file.
    Predict(PredictArgs),
}

#[derive(Debug, Args)]
pub struct FitArgs {
    #[arg(long, value_name = "S.ron")]
    survey: PathBuf,
    /// Only these beacons (comma-separated or repeated); the file's other models are kept.
    #[arg(long, value_name = "ID", value_delimiter = ',')]
    beacon: Vec<BeaconId>,
    /// One length scale per axis (x, y, z) rather than one for all.
    #[arg(long)]
    ard: bool,
    /// Starts of the fit beyond the first, drawn from --seed.
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = clap::value_parser!(u16).range(0..=100))]
    restarts: u16,
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
    /// Where to save the models (default: beside the survey, S.models.ron).
    #[arg(short = 'o', long = "output", value_name = "MODELS.ron")]
    output: Option<PathBuf>,
    /// Print the fitted models as JSON on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct PredictArgs {
    #[arg(long, value_name = "MODELS.ron")]
    models: PathBuf,
    /// CSV with a header `x_m,y_m,z_m` (further columns are ignored), one point a row.
    #[arg(long, value_name = "P.csv")]
    points: PathBuf,
    /// The points again, and for each beacon `<id>_mean_dbfs` and `<id>_std_db` (the model's uncertainty of
    /// the mean there, without a reading's own noise).
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    output: PathBuf,
    /// The survey the models were fit to: a model it no longer matches is named as stale.
    #[arg(long, value_name = "S.ron")]
    survey: Option<PathBuf>,
}

pub fn run(cmd: GpCommand) -> anyhow::Result<()> {
    match cmd {
        GpCommand::Fit(args) => fit(&args),
        GpCommand::Predict(args) => predict(&args),
    }
}

/// The `--json` contract of `gp fit`, one a model, fields in this order.
#[derive(serde::Serialize)]
struct FitJson {
    beacon: String,
    points: usize,
    length_scales_m: Vec<Option<f64>>,
    signal_std_db: f64,
    noise_std_db: f64,
    log_marginal_likelihood: f64,
    fit_s: f64,
    /// Likelihood evaluations, in all and of those on every point (the others on a subsample).
    evaluations: usize,
    full_evaluations: usize,
}

fn fit(args: &FitArgs) -> anyhow::Result<()> {
    let survey = survey::load(&args.survey)?;
    let heard: BTreeSet<BeaconId> = survey.fingerprints.iter().flat_map(|f| f.heard.iter().map(|h| h.id)).collect();
    let beacons: Vec<BeaconId> = if args.beacon.is_empty() {
        survey.beacons.iter().map(|b| b.id).chain(heard.iter().copied()).collect::<BTreeSet<_>>().into_iter().collect()
    } else {
        if let Some(id) = args.beacon.iter().find(|id| !heard.contains(id)) {
            bail!("{id} is heard at no fingerprint of {}", args.survey.display());
        }
        args.beacon.clone()
    };
    if beacons.is_empty() {
        bail!("{} has no beacons to model", args.survey.display());
    }
    let output = args.output.clone().unwrap_or_else(|| gp::models_path(&args.survey));
    let mut file = existing_models(&output, &survey, args.beacon.is_empty())?;
    let options = FitOptions {
        lengths: if args.ard { Lengths::PerAxis } else { Lengths::Isotropic },
        restarts: usize::from(args.restarts),
        seed: args.seed,
        ..FitOptions::default()
    };
    let mut fitted = Vec::new();
    for &beacon in &beacons {
        let heard = models::heard_at(&survey, beacon);
        if heard > gp::MAX_POINTS {
            let step = heard.div_ceil(gp::MAX_POINTS);
            note!("{beacon}: heard at {heard} points; fit to one in {step} (at most {})", gp::MAX_POINTS);
        }
        let start = Instant::now();
        match models::fit_beacon(&survey, beacon, &options) {
            Ok((model, report)) => {
                fitted.push(FitJson {
                    beacon: beacon.to_string(),
                    points: model.readings.len(),
                    length_scales_m: model.length_scales_m.clone(),
                    signal_std_db: model.signal_std_db,
                    noise_std_db: model.noise_std_db,
                    log_marginal_likelihood: model.log_marginal_likelihood,
                    fit_s: start.elapsed().as_secs_f64(),
                    evaluations: report.evaluations,
                    full_evaluations: report.full_evaluations,
                });
                file.models.retain(|m| m.beacon != beacon);
                file.models.push(model);
            }
            Err(reason) => note!("{beacon}: no model ({reason})"),
        }
    }
    if fitted.is_empty() {
        bail!("no beacon of {} could be modelled", args.survey.display());
    }
    file.models.sort_by_key(|m| m.beacon);
    models::save(&output, &file)?;
    if args.json {
        #[derive(serde::Serialize)]
        struct Json {
            models: Vec<FitJson>,
        }
        say!("{}", serde_json::to_string(&Json { models: fitted })?);
    } else {
        for m in &fitted {
            let scales: Vec<String> =
                m.length_scales_m.iter().map(|l| l.map_or_else(|| "-".to_owned(), |l| format!("{l:.2}"))).collect();
            say!(
                "{}: {} points, length scales {} m (x, y, z), signal {:.2} dB, noise {:.2} dB, log likelihood {:.1}, {:.2} s",
                m.beacon,
                m.points,
                scales.join(" "),
                m.signal_std_db,
                m.noise_std_db,
                m.log_marginal_likelihood,
                m.fit_s
            );
        }
        note!("saved {} model(s) to {}", file.models.len(), output.display());
    }
    Ok(())
}

/// The models already at `path` for this survey, to add to (when only some beacons are refit), or none. A
/// file this lumisurvey cannot read whole is never replaced by a part of it: a newer version is refused,
/// and so is a broken file when only some beacons are refit (refitting them all replaces it, the old one
/// kept as `.bak`).
fn existing_models(path: &std::path::Path, survey: &survey::Survey, refit_all: bool) -> anyhow::Result<ModelsFile> {
    if !path.exists() {
        return Ok(ModelsFile::new(survey));
    }
    match models::load(path) {
        Ok(_) if refit_all => Ok(ModelsFile::new(survey)),
        Ok(file) if file.survey == survey.name => Ok(file),
        Ok(file) => {
            note!("{} holds models of survey {:?}: replaced (the old file stays as .bak)", path.display(), file.survey);
            Ok(ModelsFile::new(survey))
        }
        Err(e @ gp::GpError::NewerVersion { .. }) => Err(e.into()),
        Err(e) if refit_all => {
            note!("{e}: replaced (the old file stays as .bak)");
            Ok(ModelsFile::new(survey))
        }
        Err(e) => Err(anyhow::Error::new(e).context("refit every beacon (no --beacon) to replace it")),
    }
}

fn predict(args: &PredictArgs) -> anyhow::Result<()> {
    let file = models::load(&args.models)?;
    if file.models.is_empty() {
        bail!("{} holds no models", args.models.display());
    }
    if let Some(path) = &args.survey {
        let survey = survey::load(path)?;
        for beacon in file.stale(&survey) {
            note!(
                "the model of {beacon} is stale: {} has changed since it was fit (`lumisurvey gp fit`)",
                path.display()
            );
        }
    }
    let table = csv::read(&args.points)?;
    let mut points = Vec::with_capacity(table.rows.len() * 3);
    for (i, row) in table.rows.iter().enumerate() {
        let Some((x, y, z)) = row.position_m else {
            bail!("point {} (data row {}) has no position: {}", i + 1, i + 1, args.points.display());
        };
        points.extend([x, y, z]);
    }
    if table.rows.is_empty() {
        bail!("{} has a header but no points", args.points.display());
    }
    let mut columns: Vec<Vec<Prediction>> = Vec::with_capacity(file.models.len());
    for model in &file.models {
        let gp = model.gp().with_context(|| format!("the model of {}", model.beacon))?;
        let mut out = vec![Prediction::default(); table.rows.len()];
        gp.predict_into(&points, &mut out);
        columns.push(out);
    }
    let mut text = String::from("x_m,y_m,z_m");
    for model in &file.models {
        text.push_str(&format!(",{id}_mean_dbfs,{id}_std_db", id = model.beacon));
    }
    text.push('\n');
    for (i, p) in points.chunks_exact(3).enumerate() {
        text.push_str(&format!("{},{},{}", p[0], p[1], p[2]));
        for column in &columns {
            text.push_str(&format!(",{:.4},{:.4}", column[i].mean, column[i].std()));
        }
        text.push('\n');
    }
    crate::files::write_atomically(&args.output, text.as_bytes())?;
    note!("{} points, {} model(s): {}", table.rows.len(), file.models.len(), args.output.display());
    Ok(())
}
