//! Helpers for the end-to-end tests: where the built `lumisurvey` binary is, and where the shared real data
//! sets are (they are absent from a user's clone, and tests that need them then skip, saying so).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `lumisurvey` binary of this build (`target/<profile>/lumisurvey`), beside the test executable's
/// `deps` folder. `make test` builds it before the tests run.
pub fn binary() -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable's path");
    let profile_dir = exe.parent().and_then(Path::parent).expect("target/<profile>/deps/<test>");
    let bin = profile_dir.join(format!("lumisurvey{}", std::env::consts::EXE_SUFFIX));
    assert!(bin.exists(), "{} is missing: build it first (cargo build -p lumisurvey)", bin.display());
    bin
}

/// Runs the binary with `args`.
pub fn run(args: &[&str]) -> Output {
    Command::new(binary()).args(args).output().expect("the binary starts")
}

/// A fresh folder for one test's files.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lumisurvey-tests-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

/// `../shared/data/<name>` from the workspace, if it is there.
pub fn shared_data(name: &str) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data").join(name);
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipped: {} is absent (it ships beside the project, not in it)", dir.display());
        None
    }
}

/// The repository's root folder.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Registers the font in `assets/fonts` as plotters' "sans-serif", for the figures the tests draw.
pub fn register_plot_font() {
    plotters::style::register_font(
        "sans-serif",
        plotters::style::FontStyle::Normal,
        include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
    )
    .map_err(|_| "the font")
    .expect("DejaVu Sans loads");
}
