//! Surveys on disk: pretty RON, saved atomically, loaded with a line and column for what is wrong.
//!
//! Save: the RON goes to `NAME.ron.tmp` in the same folder and is synced; the file it replaces is copied to
//! `NAME.ron.bak`; then the temporary file is renamed over `NAME.ron` (a rename within a folder is atomic),
//! and the folder is synced. A failure at any step leaves `NAME.ron` as it was and removes the temporary file.
//!
//! Versions: 1 (the first draft) named a heard beacon's mean `amplitude_dbfs`; 2 names it `mean_dbfs`. A
//! version 1 file loads (the old name is accepted) and saves as version 2; a newer version is refused.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::{SURVEY_VERSION, Survey, SurveyError};

/// Something a survey can be written to and then made durable: a file, or a test's failing writer.
pub trait SyncWrite: Write {
    fn sync(&mut self) -> std::io::Result<()>;
}

impl SyncWrite for std::fs::File {
    fn sync(&mut self) -> std::io::Result<()> {
        self.sync_all()
    }
}

/// The RON text of a survey: one line a field at the top, one line a floor, beacon, receiver and fingerprint.
pub fn to_ron(survey: &Survey) -> Result<String, SurveyError> {
    let config = ron::ser::PrettyConfig::new().depth_limit(2).struct_names(false);
    let survey = Survey { version: SURVEY_VERSION, ..survey.clone() };
    ron::ser::to_string_pretty(&survey, config).map(|mut s| {
        s.push('\n');
        s
    })
    .map_err(|e| SurveyError::Encode(e.to_string()))
}

/// Saves `survey` at `path` atomically, keeping the file it replaces as `NAME.ron.bak`.
pub fn save(path: &Path, survey: &Survey) -> Result<(), SurveyError> {
    save_with(path, survey, |tmp| std::fs::File::create(tmp))
}

/// As [`save`], with the temporary file opened by `open` (tests pass a writer that fails half-way).
pub fn save_with<W: SyncWrite>(
    path: &Path,
    survey: &Survey,
    open: impl FnOnce(&Path) -> std::io::Result<W>,
) -> Result<(), SurveyError> {
    let text = to_ron(survey)?;
    let tmp = sibling(path, "tmp");
    let result = (|| {
        let mut out = open(&tmp)?;
        out.write_all(text.as_bytes())?;
        out.flush()?;
        out.sync()?;
        drop(out);
        if path.exists() {
            let bak = sibling(path, "bak");
            let bak_tmp = sibling(path, "bak.tmp");
            std::fs::copy(path, &bak_tmp)?;
            std::fs::rename(&bak_tmp, &bak)?;
        }
        std::fs::rename(&tmp, path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            // Makes the rename durable where the platform allows opening a folder.
            if let Ok(dir) = std::fs::File::open(dir) {
                let _ = dir.sync_all();
            }
        }
        Ok(())
    })();
    result.map_err(|cause| {
        let _ = std::fs::remove_file(&tmp);
        let _ = std::fs::remove_file(sibling(path, "bak.tmp"));
        SurveyError::Save { path: path.display().to_string(), cause }
    })
}

/// `NAME.ron` -> `NAME.ron.<suffix>`.
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.file_name().map(std::ffi::OsStr::to_os_string).unwrap_or_default();
    name.push(format!(".{suffix}"));
    path.with_file_name(name)
}

/// Loads the survey at `path`.
pub fn load(path: &Path) -> Result<Survey, SurveyError> {
    let text = std::fs::read_to_string(path)
        .map_err(|cause| SurveyError::Read { path: path.display().to_string(), cause })?;
    load_str(&text, &path.display().to_string())
}

/// Loads a survey from its RON text; `path` names it in errors.
pub fn load_str(text: &str, path: &str) -> Result<Survey, SurveyError> {
    #[derive(Deserialize)]
    struct Versioned {
        version: u32,
    }
    let parse_error = |e: ron::error::SpannedError| SurveyError::Parse {
        path: path.to_owned(),
        line: e.span.start.line,
        column: e.span.start.col,
        message: e.code.to_string(),
    };
    // The version first: a newer file may not parse as this version, and should say so rather than fail.
    if let Ok(Versioned { version }) = ron::from_str::<Versioned>(text) {
        if version > SURVEY_VERSION {
            return Err(SurveyError::NewerVersion { path: path.to_owned(), found: version, supported: SURVEY_VERSION });
        }
    }
    let mut survey: Survey = ron::from_str(text).map_err(parse_error)?;
    survey.version = SURVEY_VERSION;
    Ok(survey)
}
