//! `lumisurvey survey import|export|info|validate|build|merge`: survey files from and to CSV, what they hold,
//! what is wrong with them, one built from recordings (`survey_build.rs`), and two of them as one.

use std::path::PathBuf;

use anyhow::bail;
use clap::Subcommand;
use lumisurvey_core::survey::{self, Severity, Survey, csv, validate};
use lumisurvey_core::text::Escaped;

use crate::words::count;

#[derive(Debug, Subcommand)]
pub enum SurveyCommand {
    /// A survey from wide CSV (position, optional floor, then one column a beacon ID, in dBFS).
    Import {
        /// The CSV file.
        csv: PathBuf,
        #[arg(short = 'o', long = "output", value_name = "S.ron")]
        output: PathBuf,
        /// The survey's name (the CSV file's name if absent).
        #[arg(long)]
        name: Option<String>,
    },
    /// A survey's fingerprints as wide CSV.
    Export {
        survey: PathBuf,
        #[arg(short = 'o', long = "output", value_name = "FILE.csv")]
        output: PathBuf,
    },
    /// What a survey holds: counts, extent, beacons, warnings.
    Info { survey: PathBuf },
    /// Every error and warning; the exit status is 1 if there is an error.
    Validate { survey: PathBuf },
    /// A survey from recordings, one a surveyed point: each decoded and tallied as a tag in the window is.
    Build(super::survey_build::BuildArgs),
    /// Two surveys of one building as one.
    Merge {
        first: PathBuf,
        second: PathBuf,
        #[arg(short = 'o', long = "output", value_name = "C.ron")]
        output: PathBuf,
    },
}

pub fn run(cmd: SurveyCommand) -> anyhow::Result<()> {
    match cmd {
        SurveyCommand::Build(args) => super::survey_build::run(&args),
        SurveyCommand::Import { csv: path, output, name } => {
            let table = csv::read(&path)?;
            let name =
                name.unwrap_or_else(|| path.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned()));
            let survey = csv::to_survey(&table, &name)?;
            survey::save(&output, &survey)?;
            note!(
                "wrote {}: {}, {}",
                output.display(),
                count(survey.fingerprints.len(), "fingerprint", "fingerprints"),
                count(survey.beacons.len(), "beacon", "beacons")
            );
            Ok(())
        }
        SurveyCommand::Export { survey: path, output } => {
            let survey = survey::load(&path)?;
            crate::files::write_atomically(&output, csv::from_survey(&survey).as_bytes())?;
            note!("wrote {}: {} fingerprints", output.display(), survey.fingerprints.len());
            Ok(())
        }
        SurveyCommand::Info { survey: path } => {
            let survey = survey::load(&path)?;
            say!("{}", info(&survey).trim_end_matches('\n'));
            Ok(())
        }
        SurveyCommand::Validate { survey: path } => {
            let survey = survey::load(&path)?;
            let issues = validate(&survey);
            for issue in &issues {
                say!("{issue}");
            }
            let errors = issues.iter().filter(|i| i.severity == Severity::Error).count();
            let warnings = issues.len() - errors;
            say!("{errors} error(s), {warnings} warning(s)");
            if errors > 0 {
                bail!("{} has {errors} error(s)", path.display());
            }
            Ok(())
        }
        SurveyCommand::Merge { first, second, output } => {
            let (a, b) = (survey::load(&first)?, survey::load(&second)?);
            let (merged, notes) = survey::merge(&a, &b);
            for note in &notes {
                note!("note: {note}");
            }
            survey::save(&output, &merged)?;
            note!("wrote {}: {} fingerprints", output.display(), merged.fingerprints.len());
            Ok(())
        }
    }
}

/// The summary `survey info` prints. Text from the file is escaped: a name cannot write to the terminal.
pub fn info(survey: &Survey) -> String {
    let mut out = format!("{} (version {})\n", Escaped(&survey.name), survey.version);
    out.push_str(&format!("created {}, modified {}\n", Escaped(&survey.created), Escaped(&survey.modified)));
    out.push_str(&format!("{} fingerprints\n", survey.fingerprints.len()));
    out.push_str(&format!(
        "{} floors: {}\n",
        survey.floors.len(),
        survey
            .floors
            .iter()
            .map(|f| format!("{} ({})", Escaped(&f.id), Escaped(&f.name)))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if let Some((x0, y0, x1, y1)) = survey.extent_m() {
        out.push_str(&format!("extent x {x0:.2} to {x1:.2} m, y {y0:.2} to {y1:.2} m\n"));
    }
    out.push_str(&format!("{}\n", count(survey.beacons.len(), "beacon", "beacons")));
    // One pass over the fingerprints for every beacon's count.
    let mut heard_at: std::collections::HashMap<_, usize> = std::collections::HashMap::new();
    for f in &survey.fingerprints {
        for h in &f.heard {
            *heard_at.entry(h.id).or_default() += 1;
        }
    }
    for b in &survey.beacons {
        let heard = heard_at.get(&b.id).copied().unwrap_or(0);
        let label = if b.label.is_empty() { String::new() } else { format!(" \"{}\"", Escaped(&b.label)) };
        out.push_str(&format!("  {:<12} {}{label}, heard at {heard} fingerprints\n", b.id.to_string(), b.mode));
    }
    out.push_str(&format!("{} receivers\n", survey.receivers.len()));
    // The first few issues; `survey validate` lists them all.
    let issues = validate(survey);
    for issue in issues.iter().take(INFO_ISSUES) {
        out.push_str(&format!("{issue}\n"));
    }
    if issues.len() > INFO_ISSUES {
        out.push_str(&format!(
            "... and {} more (`lumisurvey survey validate` lists them)\n",
            issues.len() - INFO_ISSUES
        ));
    }
    out
}

/// Issues `survey info` shows.
const INFO_ISSUES: usize = 10;
