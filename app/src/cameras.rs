//! The user's own camera profiles (`core::camera::profiles`): row times measured by `lumisurvey
//! calibrate-camera`, kept in `cameras.ron` in the data folder (`$LUMISURVEY_DATA_DIR`, else
//! `$XDG_DATA_HOME/lumisurvey`, else `~/.local/share/lumisurvey`), and searched before the built-in
//! profiles by `decode-image`, `locate-photo` and the Photos view.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use lumisurvey_core::camera::profiles::{self, CameraProfile};

/// The file's name in the data folder.
const FILE_NAME: &str = "cameras.ron";
/// The largest cameras file read: a profile is a few hundred bytes.
const MAX_FILE_BYTES: u64 = 4 << 20;

/// Where the user's cameras are kept.
pub fn default_path() -> PathBuf {
    crate::gui::document::default_data_dir().join(FILE_NAME)
}

/// The cameras in `path`; none when it does not exist.
pub fn load(path: &Path) -> anyhow::Result<Vec<CameraProfile>> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    if meta.len() > MAX_FILE_BYTES {
        anyhow::bail!("{} is {} MB: not a cameras file", path.display(), meta.len() >> 20);
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    profiles::cameras_from_ron(&text).map_err(|e| anyhow::anyhow!("{} is not a cameras file: {e}", path.display()))
}

/// The user's cameras for a decode: a broken file is said once on standard error and left alone (the
/// built-in profiles still serve), never fatal.
pub fn load_or_warn(path: &Path) -> Vec<CameraProfile> {
    load(path).unwrap_or_else(|e| {
        let _ = writeln!(std::io::stderr(), "warning: {e:#}; its camera profiles are not used");
        Vec::new()
    })
}

/// Adds `camera` to the file at `path` (replacing a profile of the same make, model and size), written
/// whole. A file that does not read is not overwritten.
pub fn save(path: &Path, camera: CameraProfile) -> anyhow::Result<Vec<CameraProfile>> {
    let mut cameras = load(path).context("the cameras file is kept as it is")?;
    let same = |c: &CameraProfile| {
        c.make.eq_ignore_ascii_case(&camera.make)
            && c.model.eq_ignore_ascii_case(&camera.model)
            && (c.long_side, c.short_side) == (camera.long_side, camera.short_side)
    };
    cameras.retain(|c| !same(c));
    cameras.push(camera);
    let text = profiles::cameras_to_ron(&cameras).map_err(anyhow::Error::msg)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot make {}", dir.display()))?;
    }
    crate::files::write_atomically(path, text.as_bytes())?;
    Ok(cameras)
}
