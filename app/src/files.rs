//! Files the app writes whole (CSV, text, PNG and JPEG images, figures): written beside their final name,
//! flushed, synced and renamed into place, so that a failed write never leaves a half file under that name.
//! (A recording, which grows while it is made, has its own journal: `audio::wav::WavRecorder`.)

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context as _;

/// Writes `bytes` to `path` atomically.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_with(path, |out| Ok(out.write_all(bytes)?))
}

/// Writes `path` atomically through `write`, given a buffered writer on the temporary file.
pub fn write_with(path: &Path, write: impl FnOnce(&mut BufWriter<File>) -> anyhow::Result<()>) -> anyhow::Result<()> {
    replace_with(path, ".partial", |partial| {
        let mut out = BufWriter::new(File::create(partial)?);
        write(&mut out)?;
        // The last of the buffer is written here: its error is this write's, not lost in a drop.
        out.into_inner().map_err(std::io::IntoInnerError::into_error)?;
        Ok(())
    })
}

/// Makes `path` atomically by `make`, which writes the temporary file it is given (named `path` with
/// `suffix` appended: a library that picks the format by extension wants it to end alike). The file is
/// synced before the rename; on any error it is removed and `path` left as it was.
pub fn replace_with(path: &Path, suffix: &str, make: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    if path.is_dir() {
        anyhow::bail!("cannot write: it is a folder; name a file in it: {}", path.display());
    }
    let partial = partial_path(path, suffix);
    let result = make(&partial).and_then(|()| {
        File::open(&partial)?.sync_all()?;
        std::fs::rename(&partial, path)?;
        Ok(())
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

fn partial_path(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.file_name().map(std::ffi::OsStr::to_os_string).unwrap_or_default();
    name.push(suffix);
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_partial() {
        let dir = std::env::temp_dir().join(format!("lumisurvey-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.csv");
        write_atomically(&path, b"old").unwrap();
        let failed = write_with(&path, |out| {
            out.write_all(b"half")?;
            anyhow::bail!("the disk is full")
        });
        assert!(format!("{:#}", failed.unwrap_err()).contains("the disk is full"));
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert!(!partial_path(&path, ".partial").exists());
        write_with(&path, |out| Ok(out.write_all(b"new")?)).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert!(write_atomically(&dir, b"x").is_err(), "a folder is not overwritten");
        let _ = std::fs::remove_dir_all(dir);
    }
}
