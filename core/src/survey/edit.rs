//! Edits of a survey, undoable and replayable: every change a surveyor makes (a fingerprint tagged, moved or
//! deleted; a beacon added, placed or renamed; a floor added or calibrated) is an [`Edit`], a list of
//! [`Change`]s each replacing one item's `before` with its `after` (`None` on one side: an insertion or a
//! removal at that index). Undo applies the inverse (sides swapped, changes in reverse order). The same edits,
//! written to the journal as they happen, rebuild unsaved work after a crash.

use serde::{Deserialize, Serialize};

use super::{Fingerprint, Floor, Receiver, Survey, SurveyBeacon};

/// One item of a survey at an index, before and after.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Change {
    Fingerprint { index: usize, before: Option<Fingerprint>, after: Option<Fingerprint> },
    Beacon { index: usize, before: Option<SurveyBeacon>, after: Option<SurveyBeacon> },
    Floor { index: usize, before: Option<Floor>, after: Option<Floor> },
    Receiver { index: usize, before: Option<Receiver>, after: Option<Receiver> },
}

/// What one user action did, named for the undo menu.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Edit {
    pub what: String,
    pub changes: Vec<Change>,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the edit {what:?} does not fit this survey: {why}")]
pub struct EditError {
    pub what: String,
    pub why: String,
}

impl Edit {
    pub fn new(what: impl Into<String>, changes: Vec<Change>) -> Self {
        Self { what: what.into(), changes }
    }

    /// Fingerprints appended after the survey's last.
    pub fn add_fingerprints(survey: &Survey, what: &str, fingerprints: Vec<Fingerprint>) -> Self {
        let first = survey.fingerprints.len();
        let changes = fingerprints
            .into_iter()
            .enumerate()
            .map(|(i, f)| Change::Fingerprint { index: first + i, before: None, after: Some(f) })
            .collect();
        Self::new(what, changes)
    }

    /// The fingerprints at `indices` removed (highest index first, so that the others do not shift).
    pub fn remove_fingerprints(survey: &Survey, what: &str, indices: &[usize]) -> Self {
        let mut indices: Vec<usize> = indices.iter().copied().filter(|&i| i < survey.fingerprints.len()).collect();
        indices.sort_unstable();
        indices.dedup();
        let changes = indices
            .into_iter()
            .rev()
            .map(|index| Change::Fingerprint { index, before: Some(survey.fingerprints[index].clone()), after: None })
            .collect();
        Self::new(what, changes)
    }

    /// Item `index` of its kind replaced by `after` (read `before` from the survey).
    pub fn replace_fingerprint(survey: &Survey, what: &str, index: usize, after: Fingerprint) -> Self {
        let before = survey.fingerprints.get(index).cloned();
        Self::new(what, vec![Change::Fingerprint { index, before, after: Some(after) }])
    }

    pub fn replace_beacon(survey: &Survey, what: &str, index: usize, after: SurveyBeacon) -> Self {
        let before = survey.beacons.get(index).cloned();
        Self::new(what, vec![Change::Beacon { index, before, after: Some(after) }])
    }

    pub fn replace_floor(survey: &Survey, what: &str, index: usize, after: Floor) -> Self {
        let before = survey.floors.get(index).cloned();
        Self::new(what, vec![Change::Floor { index, before, after: Some(after) }])
    }

    /// The edit that undoes this one.
    pub fn inverse(&self) -> Self {
        let changes = self
            .changes
            .iter()
            .rev()
            .map(|c| match c.clone() {
                Change::Fingerprint { index, before, after } => {
                    Change::Fingerprint { index, before: after, after: before }
                }
                Change::Beacon { index, before, after } => Change::Beacon { index, before: after, after: before },
                Change::Floor { index, before, after } => Change::Floor { index, before: after, after: before },
                Change::Receiver { index, before, after } => Change::Receiver { index, before: after, after: before },
            })
            .collect();
        Self { what: self.what.clone(), changes }
    }

    /// Applies the edit, all or nothing: a change that does not match the survey (an index out of range,
    /// an item that is not its `before`) leaves the survey as it was.
    pub fn apply(&self, survey: &mut Survey) -> Result<(), EditError> {
        let mut trial = survey.clone();
        for change in &self.changes {
            let fits = match change {
                Change::Fingerprint { index, before, after } => {
                    apply_one(&mut trial.fingerprints, *index, before.as_ref(), after.as_ref())
                }
                Change::Beacon { index, before, after } => {
                    apply_one(&mut trial.beacons, *index, before.as_ref(), after.as_ref())
                }
                Change::Floor { index, before, after } => {
                    apply_one(&mut trial.floors, *index, before.as_ref(), after.as_ref())
                }
                Change::Receiver { index, before, after } => {
                    apply_one(&mut trial.receivers, *index, before.as_ref(), after.as_ref())
                }
            };
            fits.map_err(|why| EditError { what: self.what.clone(), why })?;
        }
        *survey = trial;
        Ok(())
    }
}

fn apply_one<T: Clone + PartialEq>(
    items: &mut Vec<T>,
    index: usize,
    before: Option<&T>,
    after: Option<&T>,
) -> Result<(), String> {
    match (before, after) {
        (None, Some(new)) if index <= items.len() => items.insert(index, new.clone()),
        (Some(old), None) if items.get(index) == Some(old) => {
            items.remove(index);
        }
        (Some(old), Some(new)) if items.get(index) == Some(old) => items[index] = new.clone(),
        (None, None) => {}
        _ => return Err(format!("item {index} of {} is not what the edit expects", items.len())),
    }
    Ok(())
}

/// The edits done and undone since the survey was opened.
#[derive(Debug, Clone, Default)]
pub struct History {
    done: Vec<Edit>,
    undone: Vec<Edit>,
}

impl History {
    /// Applies `edit` and records it (the redo list is cleared); returns it as recorded.
    pub fn apply(&mut self, survey: &mut Survey, edit: Edit) -> Result<&Edit, EditError> {
        edit.apply(survey)?;
        self.undone.clear();
        self.done.push(edit);
        Ok(&self.done[self.done.len() - 1])
    }

    /// Undoes the last edit; returns the edit that was applied to do so (its inverse), for the journal.
    pub fn undo(&mut self, survey: &mut Survey) -> Option<Result<Edit, EditError>> {
        let edit = self.done.pop()?;
        let inverse = edit.inverse();
        Some(match inverse.apply(survey) {
            Ok(()) => {
                self.undone.push(edit);
                Ok(inverse)
            }
            Err(e) => {
                self.done.push(edit);
                Err(e)
            }
        })
    }

    /// Redoes the last undone edit; returns it, for the journal.
    pub fn redo(&mut self, survey: &mut Survey) -> Option<Result<Edit, EditError>> {
        let edit = self.undone.pop()?;
        Some(match edit.apply(survey) {
            Ok(()) => {
                self.done.push(edit.clone());
                Ok(edit)
            }
            Err(e) => {
                self.undone.push(edit);
                Err(e)
            }
        })
    }

    /// What Undo and Redo would do, for their menu entries.
    pub fn next_undo(&self) -> Option<&str> {
        self.done.last().map(|e| e.what.as_str())
    }

    pub fn next_redo(&self) -> Option<&str> {
        self.undone.last().map(|e| e.what.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::BeaconId;
    use crate::survey::Heard;

    fn fingerprint(x_m: f64) -> Fingerprint {
        let heard = Heard { id: BeaconId::Manchester(5), mean_dbfs: -30.0, std_db: 1.0, frames_ok: 9, frames_bad: 0 };
        Fingerprint { dwell_s: 2.0, ..Fingerprint::new((x_m, 1.0, 0.8), "0", vec![heard]) }
    }

    #[test]
    fn undo_and_redo_walk_the_survey_back_and_forth() {
        let mut survey = Survey::new("t");
        let mut history = History::default();
        let add = Edit::add_fingerprints(&survey, "tag", vec![fingerprint(1.0), fingerprint(2.0)]);
        history.apply(&mut survey, add).unwrap();
        let moved = Fingerprint { x_m: 5.0, ..fingerprint(1.0) };
        let edit = Edit::replace_fingerprint(&survey, "move", 0, moved);
        history.apply(&mut survey, edit).unwrap();
        let edit = Edit::remove_fingerprints(&survey, "delete", &[1]);
        history.apply(&mut survey, edit).unwrap();
        assert_eq!(survey.fingerprints.iter().map(|f| f.x_m).collect::<Vec<_>>(), [5.0]);
        assert_eq!(history.next_undo(), Some("delete"));
        history.undo(&mut survey).unwrap().unwrap();
        assert_eq!(survey.fingerprints.iter().map(|f| f.x_m).collect::<Vec<_>>(), [5.0, 2.0]);
        history.undo(&mut survey).unwrap().unwrap();
        assert_eq!(survey.fingerprints.iter().map(|f| f.x_m).collect::<Vec<_>>(), [1.0, 2.0]);
        history.undo(&mut survey).unwrap().unwrap();
        assert!(survey.fingerprints.is_empty());
        assert!(history.undo(&mut survey).is_none());
        history.redo(&mut survey).unwrap().unwrap();
        history.redo(&mut survey).unwrap().unwrap();
        assert_eq!(survey.fingerprints.iter().map(|f| f.x_m).collect::<Vec<_>>(), [5.0, 2.0]);
        // A new edit clears what could be redone.
        let edit = Edit::add_fingerprints(&survey, "tag", vec![fingerprint(3.0)]);
        history.apply(&mut survey, edit).unwrap();
        assert!(history.redo(&mut survey).is_none());
    }

    #[test]
    fn an_edit_that_does_not_fit_changes_nothing() {
        let mut survey = Survey::new("t");
        Edit::add_fingerprints(&survey, "tag", vec![fingerprint(1.0)]).apply(&mut survey).unwrap();
        let stale = Edit::new(
            "delete",
            vec![
                Change::Fingerprint { index: 0, before: Some(fingerprint(1.0)), after: None },
                Change::Fingerprint { index: 0, before: Some(fingerprint(9.0)), after: None },
            ],
        );
        let before = survey.clone();
        let error = stale.apply(&mut survey).unwrap_err();
        assert!(error.to_string().contains("item 0 of 0"), "{error}");
        assert_eq!(survey, before);
    }
}
