//! `lumisurvey survey build --points P.csv -o S.ron`: a survey from recordings, one a surveyed point. Each
//! recording is decoded and tallied into a fingerprint exactly as a tag in the window is (each beacon's mean
//! level over its good frames, with at least `--min-frames` of them). Every file is opened before any is
//! decoded and every one decoded before the survey is written, so a bad line writes nothing.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, bail};
use clap::Args as ClapArgs;

use crate::words::count;
use lumisurvey_core::audio::wav::WavReader;
use lumisurvey_core::frame::Mode;
use lumisurvey_core::survey::tally::{DEFAULT_MIN_FRAMES, Tally};
use lumisurvey_core::survey::{self, Fingerprint, Floor, PlanTransform, Receiver, Survey, SurveyBeacon};
use lumisurvey_core::text::{Compact, Escaped};

use super::report::{DecodeOptions, decode_wav};

#[derive(Debug, ClapArgs)]
pub struct BuildArgs {
    /// The points: a header `file,x_m,y_m,z_m[,floor]`, then a row a recording (files relative to P.csv's
    /// folder).
    #[arg(long, value_name = "P.csv")]
    points: PathBuf,
    #[arg(short = 'o', long = "output", value_name = "S.ron")]
    output: PathBuf,
    /// A beacon enters a fingerprint with at least this many good frames.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MIN_FRAMES, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    min_frames: u32,
    /// The survey's name (P.csv's file name if absent).
    #[arg(long)]
    name: Option<String>,
    #[command(flatten)]
    decode: DecodeOptions,
}

/// One row of P.csv.
#[derive(Debug, Clone, PartialEq)]
struct PointRow {
    line: u64,
    file: PathBuf,
    position_m: (f64, f64, f64),
    floor: String,
}

/// The farthest a point may lie from the floor's origin, metres (1000 km): farther is a typo, and would
/// overflow the extents drawn from it.
const MAX_COORDINATE_M: f64 = 1e6;

/// The most rows P.csv may hold.
const MAX_POINTS: usize = 1_000_000;

pub fn run(args: &BuildArgs) -> anyhow::Result<()> {
    let rows = read_points(&args.points)?;
    let mut frames = 0;
    let mut sample_rate_hz = None;
    for row in &rows {
        let reader = WavReader::open(&row.file, args.decode.channel())
            .with_context(|| format!("{} line {}: {}", args.points.display(), row.line, row.file.display()))?;
        frames += reader.info().frames;
        sample_rate_hz.get_or_insert(reader.info().sample_rate_hz);
    }
    let tallies = super::progress::counted("decoding", frames, |progress| {
        lumisurvey_core::parallel::map(&rows, |_, row| {
            // This file's samples read so far, so that each call adds only what is new.
            let before = AtomicU64::new(0);
            let decoded = decode_wav(&row.file, &args.decode, &|n| {
                progress.fetch_add(n - before.swap(n, Ordering::Relaxed), Ordering::Relaxed);
            })
            .with_context(|| format!("{} line {}: {}", args.points.display(), row.line, row.file.display()))?;
            let mut tally = Tally::default();
            let mut rates = BTreeMap::new();
            for d in &decoded.detections {
                tally.add(d);
                if d.crc_ok && d.id.mode() != Mode::Tone {
                    rates.entry(d.id).or_insert_with(|| decoded.options.chip_rate.nearest(d.chip_rate_hz));
                }
            }
            anyhow::Ok((tally, decoded.duration_s(), rates))
        })
    });
    let mut survey = empty_survey(args, &rows, sample_rate_hz.map(f64::from));
    let mut heard_ids = BTreeSet::new();
    // Each beacon's nominal chip rate: the one given nearest what it was heard at (with several rates, or
    // `auto`, each file's own).
    let mut beacon_rates = BTreeMap::new();
    for (row, result) in rows.iter().zip(tallies) {
        let (tally, dwell_s, rates) = result?;
        for (id, rate) in rates {
            beacon_rates.entry(id).or_insert(rate);
        }
        let heard = tally.heard_min(args.min_frames);
        if heard.is_empty() {
            note!("line {}: {} heard no beacon (no fingerprint)", row.line, row.file.display());
            continue;
        }
        heard_ids.extend(heard.iter().map(|h| h.id));
        survey.fingerprints.push(Fingerprint {
            time: survey.created.as_str().into(),
            receiver: "recorded".into(),
            dwell_s,
            ..Fingerprint::new(row.position_m, &row.floor, heard)
        });
    }
    if survey.fingerprints.is_empty() {
        bail!(
            "none of the {} recordings heard a beacon (is --mode {} at --chip-rate {} right?); nothing written",
            rows.len(),
            args.decode.mode,
            args.decode.chip_rate
        );
    }
    let rate = |id| (args.decode.mode != Mode::Tone).then(|| beacon_rates.get(&id).copied()).flatten();
    survey.beacons =
        heard_ids.into_iter().map(|id| SurveyBeacon { rate_hz: rate(id), ..SurveyBeacon::new(id) }).collect();
    survey::save(&args.output, &survey)?;
    note!(
        "wrote {}: {} from {}, {}",
        args.output.display(),
        count(survey.fingerprints.len(), "fingerprint", "fingerprints"),
        count(rows.len(), "recording", "recordings"),
        count(survey.beacons.len(), "beacon", "beacons")
    );
    Ok(())
}

/// The survey's name, floors and receiver, before its fingerprints.
fn empty_survey(args: &BuildArgs, rows: &[PointRow], sample_rate_hz: Option<f64>) -> Survey {
    let name = args.name.clone().unwrap_or_else(|| {
        args.points.file_stem().map_or_else(|| "survey".into(), |s| s.to_string_lossy().into_owned())
    });
    let mut survey = Survey::new(&name);
    survey.notes = format!("Built by lumisurvey from the recordings listed in {}.", args.points.display());
    let floors: BTreeSet<&str> = rows.iter().map(|r| r.floor.as_str()).collect();
    survey.floors = floors
        .into_iter()
        .map(|id| Floor {
            id: id.into(),
            name: id.into(),
            height_m: 0.0,
            plan: None,
            plan_from_floor: PlanTransform::default(),
            plan_size_px: None,
        })
        .collect();
    survey.receivers.push(Receiver {
        name: "recorded".into(),
        photodiode: String::new(),
        gain_v_per_a: None,
        sample_rate_hz,
    });
    survey
}

/// P.csv's rows, each file resolved against P.csv's folder; a bad row is an error naming its line.
fn read_points(path: &Path) -> anyhow::Result<Vec<PointRow>> {
    let folder = path.parent().unwrap_or(Path::new(""));
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let headers = reader.headers().with_context(|| format!("{}: its header", path.display()))?.clone();
    let column = |name: &str| headers.iter().position(|h| h.trim_start_matches('\u{feff}').eq_ignore_ascii_case(name));
    let (Some(file), Some(x), Some(y), Some(z)) = (column("file"), column("x_m"), column("y_m"), column("z_m")) else {
        bail!(
            "{}: the header must name file,x_m,y_m,z_m (and may name floor); it is {}",
            path.display(),
            Escaped(&headers.iter().collect::<Vec<_>>().join(","))
        );
    };
    let floor = column("floor");
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.with_context(|| format!("{}", path.display()))?;
        let line = record.position().map_or(0, csv::Position::line);
        let cell = |i: usize| record.get(i).unwrap_or("");
        let number = |i: usize, name: &str| -> anyhow::Result<f64> {
            match cell(i).parse::<f64>() {
                Ok(v) if v.is_finite() && v.abs() <= MAX_COORDINATE_M => Ok(v),
                Ok(v) if v.is_finite() => {
                    bail!(
                        "{} line {line}: {name} {} is farther than 1000 km from the origin",
                        path.display(),
                        Compact(v)
                    )
                }
                _ => bail!("{} line {line}: {name} \"{}\" is not a finite number", path.display(), Escaped(cell(i))),
            }
        };
        if cell(file).is_empty() {
            bail!("{} line {line}: no file named", path.display());
        }
        let floor = floor.map(cell).filter(|f| !f.is_empty()).unwrap_or("0");
        rows.push(PointRow {
            line,
            file: folder.join(cell(file)),
            position_m: (number(x, "x_m")?, number(y, "y_m")?, number(z, "z_m")?),
            floor: floor.to_owned(),
        });
        if rows.len() > MAX_POINTS {
            bail!("{} holds more than {MAX_POINTS} points", path.display());
        }
    }
    if rows.is_empty() {
        bail!("{} lists no recordings", path.display());
    }
    Ok(rows)
}
