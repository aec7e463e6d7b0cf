//! The open survey: the survey itself, where it is saved, its undo history and its journal.
//!
//! Every edit goes through [`Document::apply`]: the journal (beside the file, or in the data folder for a
//! survey with no file yet) gets the edit synced to disk before it counts, so a crash loses nothing accepted.
//! Saving is core's atomic save; after it the journal is removed. On opening, a journal left behind is
//! offered for recovery ([`pending_recovery`]).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use lumisurvey_core::survey::journal::{self, Base, Journal, Recovered};
use lumisurvey_core::survey::{self, Edit, History, Survey};

/// The plan of the embedded demo survey, for when it is opened from the binary rather than from a file.
const DEMO_PLAN_PATH: &str = "../assets/demo_floor.png";
const DEMO_PLAN_PNG: &[u8] = include_bytes!("../../../../../assets/demo_floor.png");

#[derive(Debug)]
pub struct Document {
    pub survey: Survey,
    /// Where it is saved; `None` until the first "Save as" (the embedded demo, a new survey).
    pub path: Option<PathBuf>,
    pub history: History,
    journal: Option<Journal>,
    data_dir: PathBuf,
    /// Changed since the last save.
    pub dirty: bool,
    /// New with every change and every document, for caches of what is drawn from the survey: drawn from
    /// one counter for the whole process, so that a survey opened in place of another never shares its
    /// generation (and a heatmap or map of the old one is never taken for the new).
    pub generation: u64,
    /// The journal failed: the next one starts from the survey as it is, whole, not from its file.
    rebase: bool,
}

/// The folder for what belongs to no survey file (the journal of an unsaved survey): `$LUMISURVEY_DATA_DIR`,
/// else `$XDG_DATA_HOME/lumisurvey`, else `~/.local/share/lumisurvey`.
pub fn default_data_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("LUMISURVEY_DATA_DIR") {
        return dir.into();
    }
    let base = std::env::var_os("XDG_DATA_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local").join("share")));
    base.unwrap_or_else(std::env::temp_dir).join("lumisurvey")
}

/// Where the journal of the survey at `path` (or of an unsaved one) goes.
pub fn journal_location(path: Option<&Path>, data_dir: &Path) -> PathBuf {
    match path {
        Some(p) => journal::journal_path(p),
        None => data_dir.join("untitled.ron.journal"),
    }
}

/// A journal left by a session that did not save: where it is and what it holds (at least one edit).
pub fn pending_recovery(path: Option<&Path>, data_dir: &Path) -> Option<(PathBuf, anyhow::Result<Recovered>)> {
    let at = journal_location(path, data_dir);
    if !at.exists() {
        return None;
    }
    match journal::read(&at) {
        Ok(r) if r.edits.is_empty() => {
            let _ = std::fs::remove_file(&at);
            None
        }
        Ok(r) => Some((at, Ok(r))),
        Err(e) => Some((at, Err(e.into()))),
    }
}

impl Document {
    pub fn new(survey: Survey, path: Option<PathBuf>, data_dir: PathBuf) -> Self {
        Self {
            survey,
            path,
            history: History::default(),
            journal: None,
            data_dir,
            dirty: false,
            generation: next_generation(),
            rebase: false,
        }
    }

    /// The survey at `path`.
    pub fn open(path: &Path, data_dir: PathBuf) -> anyhow::Result<Self> {
        let survey = survey::load(path)?;
        Ok(Self::new(survey, Some(path.to_owned()), data_dir))
    }

    /// The survey a journal rebuilds (for a file base, onto the file at `path` as it is now), with its edits
    /// in the undo history and the journal rewritten without a torn tail. Returns how many edits applied.
    pub fn recover(recovered: &Recovered, path: Option<&Path>, data_dir: PathBuf) -> anyhow::Result<(Self, usize)> {
        let start = match (&recovered.base, path) {
            (Base::File { modified, .. }, Some(p)) => {
                let file = survey::load(p)?;
                // Saved since the journal began (and its removal failed): its edits are in the file already.
                if &file.modified != modified {
                    anyhow::bail!(
                        "the survey was saved at {} after this journal began at {modified}: its edits are likely in the file; the journal is left as it is: {}",
                        file.modified,
                        journal_location(Some(p), &data_dir).display()
                    );
                }
                file
            }
            (Base::File { path: base, .. }, None) => anyhow::bail!("the journal belongs to a survey file: {base}"),
            (Base::Untitled(s), _) => s.clone(),
        };
        let mut doc = Self::new(start, path.map(Path::to_owned), data_dir);
        let mut applied = 0;
        for edit in &recovered.edits {
            if doc.history.apply(&mut doc.survey, edit.clone()).is_err() {
                break;
            }
            applied += 1;
        }
        // Rewritten beside it and renamed over it: a failure half-way leaves the old journal whole.
        let at = journal_location(doc.path.as_deref(), &doc.data_dir);
        let mut fresh = Journal::create(&at.with_extension("journal.tmp"), &recovered.base)?;
        for edit in &recovered.edits[..applied] {
            fresh.append(edit)?;
        }
        fresh.persist_as(&at)?;
        doc.journal = Some(fresh);
        doc.dirty = applied > 0;
        doc.generation = next_generation();
        Ok((doc, applied))
    }

    /// The name to write in a sentence: the file's, or the survey's with "(no file)".
    pub fn name(&self) -> String {
        match &self.path {
            Some(p) => p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned()),
            None => format!("{} (no file)", self.survey.name),
        }
    }

    /// The name for the heading, with "unsaved changes" after it (in words: a "*" reads as nothing).
    pub fn title(&self) -> String {
        let name = self.name();
        if self.dirty { format!("{name}, unsaved changes") } else { name }
    }

    fn journal(&mut self) -> anyhow::Result<&mut Journal> {
        if self.journal.is_none() {
            let at = journal_location(self.path.as_deref(), &self.data_dir);
            if let Some(dir) = at.parent() {
                std::fs::create_dir_all(dir).with_context(|| format!("cannot make the folder {}", dir.display()))?;
            }
            let base = match &self.path {
                Some(p) if !self.rebase => {
                    Base::File { path: p.display().to_string(), modified: self.survey.modified.clone() }
                }
                _ => Base::Untitled(self.survey.clone()),
            };
            // A journal this document did not write (a crash's, not recovered) is kept aside, not overwritten.
            if at.exists() {
                let aside = at.with_extension("journal.old");
                std::fs::rename(&at, &aside)
                    .with_context(|| format!("cannot move the old journal aside: {}", at.display()))?;
                log::warn!("an old journal was kept as {}", aside.display());
            }
            self.journal = Some(Journal::create(&at, &base)?);
            self.rebase = false;
        }
        self.journal.as_mut().context("no journal")
    }

    /// Records that `applied` was made: unsaved, and journaled (if the journal was ready for it).
    fn changed(&mut self, applied: &Edit, journal_ready: anyhow::Result<()>) -> anyhow::Result<()> {
        self.dirty = true;
        self.generation = next_generation();
        let journaled = journal_ready.and_then(|()| self.journal()?.append(applied).map_err(anyhow::Error::from));
        if journaled.is_err() {
            // The journal no longer matches: the next one starts from the survey as it is now.
            self.journal = None;
            self.rebase = true;
        }
        journaled.context("the edit is made but not journaled: save soon")
    }

    /// Applies `edit`, journaled before it returns. An edit of no changes is not made.
    pub fn apply(&mut self, edit: Edit) -> anyhow::Result<()> {
        if edit.changes.is_empty() {
            return Ok(());
        }
        // The journal's base is the survey before its first edit.
        let journal_ready = self.journal().map(|_| ());
        let applied = self.history.apply(&mut self.survey, edit)?.clone();
        self.changed(&applied, journal_ready)
    }

    pub fn undo(&mut self) -> anyhow::Result<()> {
        self.step(false)
    }

    pub fn redo(&mut self) -> anyhow::Result<()> {
        self.step(true)
    }

    /// Undoes (or redoes) one edit, journaling the edit that did it; nothing to undo writes no journal.
    fn step(&mut self, forward: bool) -> anyhow::Result<()> {
        let next = if forward { self.history.next_redo() } else { self.history.next_undo() };
        if next.is_none() {
            return Ok(());
        }
        let journal_ready = self.journal().map(|_| ());
        let done = if forward { self.history.redo(&mut self.survey) } else { self.history.undo(&mut self.survey) };
        match done {
            Some(Ok(applied)) => self.changed(&applied, journal_ready),
            Some(Err(e)) => Err(e.into()),
            None => Ok(()),
        }
    }

    /// Saves at `path` (atomically, the old file kept as `.bak`), plan paths made relative to its folder;
    /// then the journal is removed. Returns the plan images it wrote beside the survey (the embedded demo's,
    /// which has no file of its own).
    pub fn save(&mut self, path: &Path) -> anyhow::Result<Vec<PathBuf>> {
        let mut out = self.survey.clone();
        out.modified = modified_stamp(std::time::SystemTime::now());
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut written = Vec::new();
        for floor in &mut out.floors {
            let Some(plan) = &floor.plan else { continue };
            if let Some(absolute) = self.plan_file(plan) {
                floor.plan = Some(relative_to(&absolute, dir));
            } else if plan == DEMO_PLAN_PATH {
                // The embedded demo's plan has no file: it goes beside the survey.
                let file = dir.join("demo_floor.png");
                if !file.exists() {
                    crate::files::write_atomically(&file, DEMO_PLAN_PNG)?;
                    written.push(file);
                }
                floor.plan = Some("demo_floor.png".into());
            }
        }
        survey::save(path, &out)?;
        if out.floors != self.survey.floors {
            // Plan paths changed: the undo history's floor edits name the old ones and would no longer fit.
            self.history = History::default();
        }
        let old_journal = self.journal.take().map(|j| j.path().to_owned());
        self.survey = out;
        self.path = Some(path.to_owned());
        self.dirty = false;
        self.generation = next_generation();
        if let Some(old) = old_journal {
            if let Err(e) = std::fs::remove_file(&old) {
                // Left behind, it would be offered for recovery; its base names the old `modified`, so the
                // offer is refused rather than replayed twice.
                log::warn!("cannot remove the journal ({e}): {}", old.display());
            }
        }
        Ok(written)
    }

    /// Forgets the unsaved work: the journal is removed (when the user chose not to save).
    pub fn discard_journal(&mut self) {
        if let Some(j) = self.journal.take() {
            let _ = std::fs::remove_file(j.path());
        }
    }

    /// The file a plan path names: relative to the survey's folder, or absolute. `None` for the embedded
    /// demo's plan, which has no file.
    pub fn plan_file(&self, plan: &str) -> Option<PathBuf> {
        let p = Path::new(plan);
        if p.is_absolute() {
            return Some(p.to_owned());
        }
        let dir = self.path.as_ref()?.parent()?;
        Some(dir.join(p))
    }

    /// The bytes of a floor's plan image.
    pub fn plan_bytes(&self, plan: &str) -> anyhow::Result<Vec<u8>> {
        plan_bytes(self.path.as_deref(), plan)
    }
}

/// The bytes of the plan image `plan` of the survey saved at `survey_path` (relative to its folder; the
/// embedded demo's plan where the demo has no file yet).
pub fn plan_bytes(survey_path: Option<&Path>, plan: &str) -> anyhow::Result<Vec<u8>> {
    let p = Path::new(plan);
    let file = if p.is_absolute() { Some(p.to_owned()) } else { survey_path.and_then(Path::parent).map(|d| d.join(p)) };
    match file {
        Some(file) if file.exists() || plan != DEMO_PLAN_PATH => {
            std::fs::read(&file).with_context(|| format!("cannot read the floor plan {}", file.display()))
        }
        _ if plan == DEMO_PLAN_PATH => Ok(DEMO_PLAN_PNG.to_vec()),
        _ => anyhow::bail!("the plan {plan} is relative to a survey file: save the survey first"),
    }
}

/// A generation no document has had.
fn next_generation() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// `2026-12-14T20:11:11.123Z`: a save's `modified`, to the millisecond, so that a journal begun on the file
/// before a save never matches the file after it.
fn modified_stamp(now: std::time::SystemTime) -> String {
    let seconds = survey::utc_rfc3339(now);
    let millis = now.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_millis());
    format!("{}.{millis:03}Z", seconds.trim_end_matches('Z'))
}

/// `target` relative to `dir` when they share a root (`../assets/plan.png`), else `target` whole.
pub fn relative_to(target: &Path, dir: &Path) -> String {
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_owned());
    let (target_abs, dir_abs) = (absolute(target), absolute(dir));
    let t: Vec<_> = target_abs.components().collect();
    let d: Vec<_> = dir_abs.components().collect();
    let common = t.iter().zip(&d).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return target.display().to_string();
    }
    let mut out = PathBuf::new();
    for _ in common..d.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c);
    }
    out.to_string_lossy().replace('\\', "/")
}

#[cfg(test)]
mod tests {
    use super::*;

    use lumisurvey_core::frame::BeaconId;
    use lumisurvey_core::survey::{Fingerprint, Heard};

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("lumisurvey-doc-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn tag(doc: &Document, x_m: f64) -> Edit {
        let heard =
            vec![Heard { id: BeaconId::Manchester(5), mean_dbfs: -30.0, std_db: 0.5, frames_ok: 20, frames_bad: 0 }];
        let f = Fingerprint { dwell_s: 1.0, ..Fingerprint::new((x_m, 1.0, 0.8), "0", heard) };
        Edit::add_fingerprints(&doc.survey, "tag", vec![f])
    }

    #[test]
    fn a_journal_that_cannot_be_written_still_leaves_the_work_unsaved_and_the_next_one_whole() {
        let dir = scratch("broken-journal");
        // The data folder is a file: no journal can be made in it.
        let blocked = dir.join("data");
        std::fs::write(&blocked, "").unwrap();
        let mut doc = Document::new(Survey::new("s"), None, blocked.clone());
        let first = tag(&doc, 1.0);
        let error = doc.apply(first).unwrap_err();
        assert!(format!("{error:#}").contains("not journaled"), "{error:#}");
        assert!(doc.dirty, "quitting must still ask");
        // The folder is back: the next journal starts from the survey as it is, the first tag included.
        std::fs::remove_file(&blocked).unwrap();
        let second = tag(&doc, 2.0);
        doc.apply(second).unwrap();
        let (at, recovered) = pending_recovery(None, &blocked).unwrap();
        let (rebuilt, applied) = Document::recover(&recovered.unwrap(), None, blocked.clone()).unwrap();
        assert_eq!((applied, rebuilt.survey.fingerprints.len()), (1, 2));
        assert_eq!(rebuilt.survey, doc.survey);
        assert!(at.exists(), "the recovered journal goes on");
    }

    #[test]
    fn a_journal_older_than_the_saved_file_is_not_replayed_twice() {
        let dir = scratch("stale-journal");
        let path = dir.join("s.ron");
        survey::save(&path, &Survey::new("s")).unwrap();
        let mut doc = Document::open(&path, dir.clone()).unwrap();
        let edit = tag(&doc, 1.0);
        doc.apply(edit).unwrap();
        let journal = journal_location(Some(&path), &dir);
        let kept = std::fs::read(&journal).unwrap();
        doc.save(&path).unwrap();
        assert!(!journal.exists());
        // As if removing it had failed: the journal is back beside the saved file.
        std::fs::write(&journal, kept).unwrap();
        let (_, recovered) = pending_recovery(Some(&path), &dir).unwrap();
        let error = Document::recover(&recovered.unwrap(), Some(&path), dir.clone()).unwrap_err();
        assert!(format!("{error:#}").contains("after this journal began"), "{error:#}");
        assert!(journal.exists(), "the journal is left as it is");
    }

    #[test]
    fn plan_paths_are_written_relative_to_the_survey() {
        assert_eq!(relative_to(Path::new("/a/assets/p.png"), Path::new("/a/surveys")), "../assets/p.png");
        assert_eq!(relative_to(Path::new("/a/s/p.png"), Path::new("/a/s")), "p.png");
    }
}
