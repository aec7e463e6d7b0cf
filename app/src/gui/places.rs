//! Where files go and where the file dialogs open: the home and documents folders, the export folder's
//! default, and the folders offered one click away in a dialog.

use std::path::{Path, PathBuf};

use anyhow::Context as _;

use crate::gui::settings::Settings;

/// The user's home folder (`$HOME`).
pub fn home_dir() -> Option<PathBuf> {
    std::env::var_os("HOME").filter(|h| !h.is_empty()).map(PathBuf::from)
}

/// The user's documents folder: `$XDG_DOCUMENTS_DIR`, else the one `user-dirs.dirs` names, else `~/Documents`;
/// only if it exists.
pub fn documents_dir() -> Option<PathBuf> {
    let home = home_dir()?;
    let config = std::env::var_os("XDG_CONFIG_HOME").map_or_else(|| home.join(".config"), PathBuf::from);
    let user_dirs = std::fs::read_to_string(config.join("user-dirs.dirs")).unwrap_or_default();
    let env = std::env::var_os("XDG_DOCUMENTS_DIR").map(PathBuf::from);
    documents_dir_from(env, &user_dirs, &home).filter(|d| d.is_dir())
}

/// The documents folder the environment (`XDG_DOCUMENTS_DIR`) or `user-dirs.dirs` (a line
/// `XDG_DOCUMENTS_DIR="$HOME/Documents"`) names, else `home/Documents`. A folder that is the home folder
/// itself (the way `user-dirs.dirs` says there is none) is no documents folder.
fn documents_dir_from(env: Option<PathBuf>, user_dirs: &str, home: &Path) -> Option<PathBuf> {
    let from_file = user_dirs.lines().find_map(|line| {
        let value = line.trim().strip_prefix("XDG_DOCUMENTS_DIR=")?.trim().trim_matches('"');
        Some(match value.strip_prefix("$HOME") {
            Some(rest) => home.join(rest.trim_start_matches('/')),
            None => PathBuf::from(value),
        })
    });
    let dir = env.filter(|d| d.is_absolute()).or(from_file).unwrap_or_else(|| home.join("Documents"));
    (dir.is_absolute() && dir != home).then_some(dir)
}

/// Where recordings and exports go unless the user chose a folder: `lumisurvey` in the documents folder if
/// there is one, else in the home folder (the working directory only where there is no home). Found once
/// a run: the File menu asks every frame.
pub fn default_export_dir() -> PathBuf {
    static FOUND: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    FOUND
        .get_or_init(|| {
            let base = documents_dir().or_else(home_dir).unwrap_or_else(|| std::env::current_dir().unwrap_or_default());
            absolute(&base.join("lumisurvey"))
        })
        .clone()
}

/// The export folder now, made if it is not there yet, as an absolute path.
pub fn export_folder(settings: &Settings) -> anyhow::Result<PathBuf> {
    let dir = absolute(&settings.export_folder());
    std::fs::create_dir_all(&dir).with_context(|| {
        format!("cannot make the export folder (choose another in File > Export folder...): {}", dir.display())
    })?;
    Ok(dir)
}

/// `path` made absolute against the working directory (unchanged if it is already, or if that fails).
pub fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_owned())
}

/// The folder a dialog shows for `path`: the folder itself, a file's folder, or the nearest folder above
/// one that is gone.
pub fn existing_folder(path: &Path) -> Option<PathBuf> {
    absolute(path).ancestors().find(|p| p.is_dir()).map(Path::to_owned)
}

/// The folders a file dialog offers one click away, with their names: home, documents, the export folder,
/// the open survey's folder, then the folders used last. Each once, only those that exist.
pub fn shortcuts(settings: &Settings) -> Vec<(String, PathBuf)> {
    let survey_dir = settings.survey_path.as_deref().and_then(Path::parent).map(Path::to_owned);
    let named = [
        ("Home".to_owned(), home_dir()),
        ("Documents".to_owned(), documents_dir()),
        ("Export folder".to_owned(), Some(settings.export_folder())),
        ("Survey's folder".to_owned(), survey_dir),
    ];
    let recent = settings.recent_folders.iter().map(|dir| (folder_name(dir), Some(dir.clone())));
    let mut places: Vec<(String, PathBuf)> = Vec::new();
    for (name, dir) in named.into_iter().chain(recent) {
        let Some(dir) = dir.map(|d| absolute(&d)).filter(|d| d.is_dir()) else { continue };
        if !places.iter().any(|(_, d)| *d == dir) {
            places.push((name, dir));
        }
    }
    places
}

/// A folder's last name (`/` for the root).
fn folder_name(dir: &Path) -> String {
    dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documents_folder_comes_from_the_environment_then_user_dirs_then_home() {
        let home = Path::new("/home/ada");
        let user_dirs = "# written by xdg-user-dirs-update\nXDG_DESKTOP_DIR=\"$HOME/Desktop\"\nXDG_DOCUMENTS_DIR=\"$HOME/Dokumente\"\n";
        assert_eq!(documents_dir_from(None, user_dirs, home), Some(PathBuf::from("/home/ada/Dokumente")));
        let env = Some(PathBuf::from("/data/docs"));
        assert_eq!(documents_dir_from(env, user_dirs, home), Some(PathBuf::from("/data/docs")));
        assert_eq!(documents_dir_from(None, "", home), Some(PathBuf::from("/home/ada/Documents")));
        // `user-dirs.dirs` sets a folder to the home folder to say there is none.
        assert_eq!(documents_dir_from(None, "XDG_DOCUMENTS_DIR=\"$HOME/\"", home), None);
    }

    #[test]
    fn a_dialog_opens_in_the_nearest_folder_that_exists() {
        let dir = std::env::temp_dir().join(format!("lumisurvey-places-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(existing_folder(&dir.join("gone/deeper/survey.ron")), Some(dir.clone()));
        std::fs::write(dir.join("a.ron"), "").unwrap();
        assert_eq!(existing_folder(&dir.join("a.ron")), Some(dir.clone()));
    }

    #[test]
    fn the_export_folder_is_made_on_first_use_and_a_file_in_its_way_is_a_clear_error() {
        let dir = std::env::temp_dir().join(format!("lumisurvey-export-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let settings = Settings { export_dir: Some(dir.join("new")), ..Settings::default() };
        assert_eq!(export_folder(&settings).unwrap(), dir.join("new"));
        assert!(dir.join("new").is_dir());
        std::fs::write(dir.join("file"), "").unwrap();
        let blocked = Settings { export_dir: Some(dir.join("file/sub")), ..Settings::default() };
        let error = format!("{:#}", export_folder(&blocked).unwrap_err());
        assert!(error.contains("cannot make the export folder") && error.contains("file/sub"), "{error}");
    }

    #[test]
    fn the_default_export_folder_is_never_the_working_directory_when_there_is_a_home() {
        if home_dir().is_some() {
            let dir = default_export_dir();
            assert!(dir.is_absolute() && dir.ends_with("lumisurvey"), "{}", dir.display());
        }
    }
}
