//! The wide CSV layout of DESIGN.md: `x_m,y_m,z_m[,floor]`, then one column a beacon headed by its ID
//! (`0x1234`), holding its amplitude in dBFS, empty where it was not heard. The same layout serves import,
//! export and localization queries (where `x_m,y_m,z_m` are the truth if known, or empty).

use std::path::Path;

use super::{Fingerprint, Floor, Heard, Name, PlanTransform, Survey, SurveyBeacon, SurveyError};
use crate::frame::BeaconId;
use crate::text::Escaped;

/// One row: a position (when known), a floor (when the file has the column), and the amplitudes.
#[derive(Debug, Clone, PartialEq)]
pub struct WideRow {
    pub position_m: Option<(f64, f64, f64)>,
    pub floor: Option<String>,
    /// One a column of [`WideTable::beacons`]; `None` where not heard.
    pub amplitudes_dbfs: Vec<Option<f64>>,
}

impl WideRow {
    /// The beacons heard, with their amplitudes.
    pub fn heard<'a>(&'a self, beacons: &'a [BeaconId]) -> impl Iterator<Item = (BeaconId, f64)> + 'a {
        beacons.iter().zip(&self.amplitudes_dbfs).filter_map(|(&id, a)| a.map(|a| (id, a)))
    }
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct WideTable {
    pub beacons: Vec<BeaconId>,
    pub has_floor: bool,
    pub rows: Vec<WideRow>,
}

/// Reads a wide CSV file.
pub fn read(path: &Path) -> Result<WideTable, SurveyError> {
    let text =
        std::fs::read_to_string(path).map_err(|cause| SurveyError::Read { path: path.display().to_string(), cause })?;
    parse(&text)
}

/// Parses wide CSV text. The header must start `x_m,y_m,z_m`; an optional `floor` column follows; every
/// other column is a beacon ID. Read by the `csv` crate: quoted cells, any line ending (`\n`, `\r\n`, `\r`),
/// and the byte-order mark that spreadsheets put at the start of "CSV UTF-8"; blank lines are skipped.
pub fn parse(text: &str) -> Result<WideTable, SurveyError> {
    let err = |line: usize, message: String| SurveyError::Csv { line, message };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(::csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut records = reader.records();
    // Lines counted from the byte offset, on error only: the csv crate counts `\n` alone, and a file of
    // lone `\r` endings would name line 1 for everything.
    let line_of = |r: &::csv::StringRecord| r.position().map_or(1, |p| line_at(text, p.byte()));
    let read_err = |e: ::csv::Error| {
        let line = e.position().map_or(1, |p| line_at(text, p.byte()));
        err(line, Escaped(&e.to_string()).to_string())
    };
    let header = loop {
        match records.next() {
            None => return Err(err(1, "the file is empty: expected a header x_m,y_m,z_m,...".into())),
            Some(r) => {
                let r = r.map_err(read_err)?;
                if !r.iter().all(str::is_empty) {
                    break r;
                }
            }
        }
    };
    let header_line = line_of(&header);
    let names: Vec<&str> = header.iter().collect();
    if names.len() < 3 || names[..3] != ["x_m", "y_m", "z_m"] {
        let shown: String = names.join(",").chars().take(80).collect();
        return Err(err(header_line, format!("the header must start x_m,y_m,z_m, not \"{}\"", Escaped(&shown))));
    }
    let has_floor = names.get(3) == Some(&"floor");
    let first_beacon = if has_floor { 4 } else { 3 };
    let beacons: Vec<BeaconId> = names[first_beacon..]
        .iter()
        .map(|n| n.parse::<BeaconId>().map_err(|e| err(header_line, format!("column {n:?} is not a beacon ID ({e})"))))
        .collect::<Result<_, _>>()?;
    let mut unique = beacons.clone();
    unique.sort();
    if let Some(w) = unique.windows(2).find(|w| w[0] == w[1]) {
        return Err(err(header_line, format!("beacon {} has two columns", w[0])));
    }
    let mut rows = Vec::new();
    for record in records {
        let record = record.map_err(read_err)?;
        if record.iter().all(str::is_empty) && record.len() <= 1 {
            continue;
        }
        let cells: Vec<&str> = record.iter().collect();
        let n = || line_of(&record);
        if cells.len() != names.len() {
            return Err(err(n(), format!("{} cells, the header has {}", cells.len(), names.len())));
        }
        let number = |i: usize| -> Result<Option<f64>, SurveyError> {
            if cells[i].is_empty() {
                return Ok(None);
            }
            match cells[i].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(Some(v)),
                _ => {
                    let shown: String = cells[i].chars().take(40).collect();
                    Err(err(n(), format!("{}: {shown:?} is not a finite number", names[i])))
                }
            }
        };
        let position_m = match (number(0)?, number(1)?, number(2)?) {
            (Some(x), Some(y), Some(z)) => Some((x, y, z)),
            (None, None, None) => None,
            _ => return Err(err(n(), "x_m, y_m and z_m must be all given or all empty".into())),
        };
        let floor = has_floor.then(|| cells[3].to_owned());
        let amplitudes_dbfs = (first_beacon..cells.len()).map(number).collect::<Result<_, _>>()?;
        rows.push(WideRow { position_m, floor, amplitudes_dbfs });
    }
    Ok(WideTable { beacons, has_floor, rows })
}

/// The line (from 1) of the record read from byte `at` of `text`, a line ending in `\n`, `\r\n` or a lone `\r`.
fn line_at(text: &str, at: u64) -> usize {
    // A record's position is where its reading began, before the blank lines it skipped.
    let bytes = text.as_bytes();
    let mut at = (at as usize).min(bytes.len());
    while at < bytes.len() && matches!(bytes[at], b'\n' | b'\r') {
        at += 1;
    }
    let head = &bytes[..at];
    let lone_cr =
        head.windows(2).filter(|w| w[0] == b'\r' && w[1] != b'\n').count() + usize::from(head.last() == Some(&b'\r'));
    1 + head.iter().filter(|&&b| b == b'\n').count() + lone_cr
}

/// A survey from a table of known positions: one fingerprint a row, the beacons from the header, the floors
/// named in the rows (`"0"` without a floor column).
pub fn to_survey(table: &WideTable, name: &str) -> Result<Survey, SurveyError> {
    if table.rows.is_empty() {
        return Err(SurveyError::Csv {
            line: 2,
            message: "the file has a header but no rows: nothing to import".into(),
        });
    }
    let mut survey = Survey::new(name);
    survey.beacons = table.beacons.iter().map(|&id| SurveyBeacon::new(id)).collect();
    for (i, row) in table.rows.iter().enumerate() {
        let Some((x_m, y_m, z_m)) = row.position_m else {
            return Err(SurveyError::Csv { line: i + 2, message: "a survey row needs its position".into() });
        };
        let floor = row.floor.clone().unwrap_or_else(|| "0".into());
        if survey.floor(&floor).is_none() {
            survey.floors.push(Floor {
                id: floor.clone(),
                name: format!("floor {floor}"),
                height_m: 0.0,
                plan: None,
                plan_from_floor: PlanTransform::default(),
                plan_size_px: None,
            });
        }
        let heard = row
            .heard(&table.beacons)
            .map(|(id, mean_dbfs)| Heard { id, mean_dbfs, std_db: 0.0, frames_ok: 0, frames_bad: 0 })
            .collect();
        survey.fingerprints.push(Fingerprint {
            x_m,
            y_m,
            z_m,
            floor: floor.into(),
            heading_deg: None,
            time: Name::default(),
            receiver: Name::default(),
            dwell_s: 0.0,
            heard,
        });
    }
    Ok(survey)
}

/// The wide CSV text of a survey's fingerprints: beacons in ID order (the survey's, then any heard but not
/// listed), with a floor column.
/// A text cell as CSV writes it: quoted (with quotes doubled) where it holds a comma, a quote or a line end.
pub fn field(text: &str) -> std::borrow::Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\"")).into()
    } else {
        text.into()
    }
}

pub fn from_survey(survey: &Survey) -> String {
    let mut beacons: Vec<BeaconId> = survey.beacons.iter().map(|b| b.id).collect();
    for f in &survey.fingerprints {
        for h in &f.heard {
            if !beacons.contains(&h.id) {
                beacons.push(h.id);
            }
        }
    }
    beacons.sort();
    let mut out = String::from("x_m,y_m,z_m,floor");
    for id in &beacons {
        out.push(',');
        out.push_str(&id.to_string());
    }
    out.push('\n');
    for f in &survey.fingerprints {
        out.push_str(&format!("{},{},{},{}", f.x_m, f.y_m, f.z_m, field(&f.floor)));
        for &id in &beacons {
            out.push(',');
            if let Some(a) = f.amplitude_dbfs(id) {
                out.push_str(&format!("{a}"));
            }
        }
        out.push('\n');
    }
    out
}
