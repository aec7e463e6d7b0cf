//! The journal: unsaved work, on disk as it happens. Beside `NAME.ron` it is `NAME.ron.journal`; a text file
//! of one compact RON value a line: first a [`Base`] (the file the edits apply to, or the whole survey when
//! it has no file yet), then every [`Edit`] in the order it was applied (an undo is written as the inverse
//! edit it applied). Each line is synced before the edit counts as done, so a crash or a kill loses at most
//! the line being written; [`read`] drops a torn last line. A successful save removes the journal.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::Survey;
use super::edit::Edit;

/// What the journal's edits apply to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Base {
    /// The survey file as it was when the first edit was made: its path and `modified` time.
    File { path: String, modified: String },
    /// A survey not saved anywhere yet, whole.
    Untitled(Survey),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum Line {
    Base(Base),
    Edit(Edit),
}

#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    #[error("cannot write the journal ({cause}): {path}")]
    Write { path: String, cause: std::io::Error },
    #[error("cannot read the journal ({cause}): {path}")]
    Read { path: String, cause: std::io::Error },
    #[error("the journal's line {line} is malformed ({message}): {path}")]
    Parse { path: String, line: usize, message: String },
    #[error("the journal does not start with what its edits apply to: {path}")]
    NoBase { path: String },
}

/// `NAME.ron.journal` beside `NAME.ron`.
pub fn journal_path(survey_path: &Path) -> PathBuf {
    let mut name = survey_path.file_name().unwrap_or_default().to_os_string();
    name.push(".journal");
    survey_path.with_file_name(name)
}

/// An open journal, appended to edit by edit.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: std::fs::File,
}

impl Journal {
    /// Starts a journal at `path` (replacing any there) with its base.
    pub fn create(path: &Path, base: &Base) -> Result<Self, JournalError> {
        let write_error = |cause| JournalError::Write { path: path.display().to_string(), cause };
        let file = std::fs::File::create(path).map_err(write_error)?;
        let mut journal = Self { path: path.to_owned(), file };
        journal.write_line(&Line::Base(base.clone()))?;
        Ok(journal)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames the journal to `path` (replacing what is there) and goes on writing it there.
    pub fn persist_as(&mut self, path: &Path) -> Result<(), JournalError> {
        std::fs::rename(&self.path, path)
            .map_err(|cause| JournalError::Write { path: path.display().to_string(), cause })?;
        self.path = path.to_owned();
        Ok(())
    }

    /// Appends `edit` and syncs it to disk.
    pub fn append(&mut self, edit: &Edit) -> Result<(), JournalError> {
        self.write_line(&Line::Edit(edit.clone()))
    }

    fn write_line(&mut self, line: &Line) -> Result<(), JournalError> {
        let write_error = |cause| JournalError::Write { path: self.path.display().to_string(), cause };
        let mut text = ron::to_string(line).map_err(|e| write_error(std::io::Error::other(e.to_string())))?;
        text.push('\n');
        self.file.write_all(text.as_bytes()).map_err(write_error)?;
        self.file.sync_data().map_err(write_error)
    }
}

/// A journal read back: its base and its edits, and whether a torn last line was dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    pub base: Base,
    pub edits: Vec<Edit>,
    pub torn_tail: bool,
}

/// Reads the journal at `path`. A last line cut short (no newline, or not valid) is dropped; any other
/// malformed line is an error with its number.
pub fn read(path: &Path) -> Result<Recovered, JournalError> {
    let text = std::fs::read_to_string(path)
        .map_err(|cause| JournalError::Read { path: path.display().to_string(), cause })?;
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let mut base = None;
    let mut edits = Vec::new();
    let mut torn_tail = false;
    for (i, raw) in lines.iter().enumerate() {
        let last = i + 1 == lines.len();
        let parsed = if raw.ends_with('\n') { ron::from_str::<Line>(raw.trim_end()).ok() } else { None };
        match parsed {
            Some(Line::Base(b)) if i == 0 => base = Some(b),
            Some(Line::Edit(e)) if i > 0 => edits.push(e),
            None if last => torn_tail = true,
            _ => {
                let message = match ron::from_str::<Line>(raw.trim_end()) {
                    Err(e) => e.to_string(),
                    Ok(_) => "a base after the first line, or an edit before it".into(),
                };
                return Err(JournalError::Parse { path: path.display().to_string(), line: i + 1, message });
            }
        }
    }
    let base = base.ok_or_else(|| JournalError::NoBase { path: path.display().to_string() })?;
    Ok(Recovered { base, edits, torn_tail })
}

/// The survey a journal rebuilds: its base (for a file base, `file` as loaded now) with the edits applied in
/// order, and how many applied (an edit that no longer fits stops the replay).
pub fn replay(recovered: &Recovered, file: Option<Survey>) -> Option<(Survey, usize)> {
    let mut survey = match &recovered.base {
        Base::Untitled(s) => s.clone(),
        Base::File { .. } => file?,
    };
    let applied = recovered.edits.iter().take_while(|e| e.apply(&mut survey).is_ok()).count();
    Some((survey, applied))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::BeaconId;
    use crate::survey::{Fingerprint, Heard};

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lumisurvey-journal-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("s.ron.journal")
    }

    fn tag(survey: &Survey, x_m: f64) -> Edit {
        let heard = vec![Heard {
            id: BeaconId::Manchester(0x105),
            mean_dbfs: -26.5,
            std_db: 0.3,
            frames_ok: 30,
            frames_bad: 1,
        }];
        let f = Fingerprint {
            time: "2026-12-14T20:00:00Z".into(),
            receiver: "simulated".into(),
            dwell_s: 2.0,
            ..Fingerprint::new((x_m, 2.0, 0.8), "0", heard)
        };
        Edit::add_fingerprints(survey, "tag", vec![f])
    }

    #[test]
    fn a_journal_replays_to_the_survey_it_recorded_and_drops_a_torn_line() {
        let path = scratch("replay");
        let mut survey = Survey::new("unsaved \"day\"\nwith a newline in its name");
        let mut journal = Journal::create(&path, &Base::Untitled(survey.clone())).unwrap();
        for x in [1.0, 2.0] {
            let edit = tag(&survey, x);
            edit.apply(&mut survey).unwrap();
            journal.append(&edit).unwrap();
        }
        drop(journal);
        // A kill in the middle of the third line.
        let mut text = std::fs::read_to_string(&path).unwrap();
        let third = ron::to_string(&Line::Edit(tag(&survey, 3.0))).unwrap();
        text.push_str(&third[..third.len() / 2]);
        std::fs::write(&path, text).unwrap();

        let recovered = read(&path).unwrap();
        assert!(recovered.torn_tail);
        assert_eq!(recovered.edits.len(), 2);
        let (rebuilt, applied) = replay(&recovered, None).unwrap();
        assert_eq!(applied, 2);
        assert_eq!(rebuilt, survey);
    }

    #[test]
    fn a_malformed_line_in_the_middle_is_an_error_with_its_number() {
        let path = scratch("malformed");
        let survey = Survey::new("s");
        let mut journal =
            Journal::create(&path, &Base::File { path: "s.ron".into(), modified: survey.modified.clone() }).unwrap();
        journal.append(&tag(&survey, 1.0)).unwrap();
        drop(journal);
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines: Vec<&str> = text.lines().collect();
        lines.insert(1, "Edit((what: \"broken\"");
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        let error = read(&path).unwrap_err().to_string();
        assert!(error.contains("line 2"), "{error}");
        // A file base needs the file: without it, nothing to replay onto.
        std::fs::write(&path, text).unwrap();
        let recovered = read(&path).unwrap();
        assert!(replay(&recovered, None).is_none());
        assert_eq!(replay(&recovered, Some(survey)).unwrap().1, 1);
    }

    #[test]
    fn the_journal_sits_beside_its_survey() {
        assert_eq!(journal_path(Path::new("/a/b/day 1.ron")), Path::new("/a/b/day 1.ron.journal"));
    }
}
