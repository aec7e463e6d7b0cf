//! `lumisurvey localize`: where each query of a wide CSV file was heard, from a survey's fingerprints.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args as ClapArgs;
use lumisurvey_core::localize::{Config, DEFAULT_FLOOR_DBFS, Estimate, Map};
use lumisurvey_core::survey::{self, Severity, csv, validate};

use super::args::number;
use super::bayes::{BayesArgs, LocateMethod, light_map};

#[derive(Debug, ClapArgs)]
pub struct Args {
    #[arg(long, value_name = "S.ron")]
    survey: PathBuf,
    /// Wide CSV; where its position columns are filled they are the truth.
    #[arg(long, value_name = "Q.csv")]
    query: PathBuf,
    /// knn, wknn (weighted by closeness in dB), or bayes (the light-field models' posterior, with what was
    /// not heard: `gp fit` first).
    #[arg(long, value_enum, value_name = "M", default_value = "wknn")]
    method: LocateMethod,
    #[command(flatten)]
    bayes: BayesArgs,
    /// Neighbours (knn, wknn).
    #[arg(short = 'k', value_name = "N", default_value_t = 4, value_parser = clap::value_parser!(u16).range(1..=1000))]
    k: u16,
    /// The amplitude a beacon not heard counts as, dBFS.
    #[arg(long, value_name = "DBFS", default_value_t = DEFAULT_FLOOR_DBFS, allow_negative_numbers = true, value_parser = number(-200.0, 0.0))]
    floor_dbfs: f64,
    /// Write one row a query: position, floor, uncertainty, and the error where the truth is known.
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    output: Option<PathBuf>,
    /// Print a JSON summary on stdout: queries, mean, median and 90th-percentile error (metres).
    #[arg(long)]
    json: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let survey = load_for_locating(&args.survey)?;
    let table = csv::read(&args.query)?;
    if table.rows.is_empty() {
        bail!("{} has a header but no queries", args.query.display());
    }
    let queries: Vec<Vec<_>> = table.rows.iter().map(|row| row.heard(&table.beacons).collect()).collect();
    let estimates: Vec<Option<Estimate>> = match args.method.nearest() {
        Some(method) => {
            let map = Map::from_survey(&survey, args.floor_dbfs);
            map.locate_all(&queries, &Config { method, k: usize::from(args.k) })
        }
        None => {
            let map = light_map(&args.survey, &survey, &args.bayes)?;
            lumisurvey_core::parallel::map(&queries, |_, q| map.posterior(q).map(|p| p.estimate))
        }
    };
    let mut out = String::from("x_m,y_m,z_m,floor,uncertainty_m,error_m\n");
    let mut errors = Vec::new();
    let mut unplaced = 0;
    for (row, est) in table.rows.iter().zip(estimates) {
        let Some(est) = est else {
            unplaced += 1;
            out.push_str(",,,,,\n");
            continue;
        };
        let (x, y, z) = est.position_m;
        let error = row.position_m.map(|(tx, ty, tz)| ((x - tx).powi(2) + (y - ty).powi(2) + (z - tz).powi(2)).sqrt());
        if let Some(e) = error {
            errors.push(e);
        }
        let error = error.map_or_else(String::new, |e| format!("{e:.4}"));
        out.push_str(&format!("{x:.4},{y:.4},{z:.4},{},{:.4},{error}\n", est.floor, est.uncertainty_m));
    }
    if let Some(path) = &args.output {
        crate::files::write_atomically(path, out.as_bytes())?;
    }
    if unplaced > 0 {
        note!(
            "note: {unplaced} of {} queries heard no beacon the survey {}",
            table.rows.len(),
            if args.method == LocateMethod::Bayes { "has a model of" } else { "knows" }
        );
    }
    errors.sort_by(f64::total_cmp);
    let stats = Stats::of(&errors);
    if args.json {
        /// The `--json` contract, fields in this order.
        #[derive(serde::Serialize)]
        struct Summary {
            queries: usize,
            mean_error_m: Option<f64>,
            median_error_m: Option<f64>,
            p90_error_m: Option<f64>,
        }
        let summary = Summary {
            queries: table.rows.len(),
            mean_error_m: stats.map(|s| s.mean),
            median_error_m: stats.map(|s| s.median),
            p90_error_m: stats.map(|s| s.p90),
        };
        say!("{}", serde_json::to_string(&summary)?);
    } else {
        match stats {
            Some(s) => say!(
                "{} queries, {} with truth: error mean {:.3} m, median {:.3} m, 90th percentile {:.3} m",
                table.rows.len(),
                errors.len(),
                s.mean,
                s.median,
                s.p90
            ),
            None => say!("{} queries (no true positions to score against)", table.rows.len()),
        }
    }
    Ok(())
}

#[derive(Debug, Clone, Copy)]
struct Stats {
    mean: f64,
    median: f64,
    p90: f64,
}

impl Stats {
    /// Of sorted errors; the percentiles are the nearest rank.
    fn of(sorted: &[f64]) -> Option<Self> {
        let n = sorted.len();
        let rank = |p: f64| sorted[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        (n > 0).then(|| Self { mean: sorted.iter().sum::<f64>() / n as f64, median: rank(0.5), p90: rank(0.9) })
    }
}

/// A survey to locate against: loaded, refused with its first error if `validate` finds any, and refused if
/// it holds no fingerprints.
pub fn load_for_locating(path: &std::path::Path) -> anyhow::Result<survey::Survey> {
    let survey = survey::load(path)?;
    let errors: Vec<_> = validate(&survey).into_iter().filter(|i| i.severity == Severity::Error).collect();
    if let Some(first) = errors.first() {
        bail!(
            "{} has {} error(s) (`lumisurvey survey validate` lists them), the first: {}",
            path.display(),
            errors.len(),
            first.message
        );
    }
    if survey.fingerprints.is_empty() {
        bail!("{} holds no fingerprints to localize against", path.display());
    }
    Ok(survey)
}
