//! The fuzz regressions on stable: every file of `fuzz/regressions/NAME/` through fuzz target `NAME`, the
//! same body `cargo fuzz` runs (`fuzz/src/targets.rs`). Each file runs in a child process (this test again,
//! told the one file) with 4 GiB of address space and a time limit, so that an abort, an allocation too
//! large or a hang fails naming its file rather than taking the test down. Every target must have its
//! folder, with at least one file, and every folder and fuzz target its function: the test cannot pass
//! by finding nothing.

#[path = "../../fuzz/src/targets.rs"]
mod targets;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Set in a child: the one regression file it replays.
const ONE_FILE: &str = "LUMISURVEY_FUZZ_REGRESSION";
/// The child's address space, KiB (`ulimit -v`).
const ADDRESS_SPACE_KIB: u64 = 4 << 20;
const TIME_LIMIT: Duration = Duration::from_secs(60);

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

/// The names in `dir`: files with `extension` (without it), or folders when `extension` is `None`.
fn names_in(dir: &Path, extension: Option<&str>) -> Vec<String> {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot list ({e}): {}", dir.display()));
    let mut names: Vec<String> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| match extension {
            Some(ext) => p.is_file() && p.extension().is_some_and(|x| x == ext),
            None => p.is_dir(),
        })
        .filter_map(|p| Some(p.file_stem()?.to_str()?.to_owned()))
        .collect();
    names.sort();
    names
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot list ({e}): {}", dir.display()));
    let mut files: Vec<PathBuf> = entries.filter_map(Result::ok).map(|e| e.path()).filter(|p| p.is_file()).collect();
    files.sort();
    files
}

/// In a child: the target of the file's folder on the file's bytes.
fn replay_one(path: &Path) {
    let target = path.parent().and_then(Path::file_name).and_then(|n| n.to_str()).unwrap_or_default();
    let Some((_, body)) = targets::ALL.iter().find(|(name, _)| *name == target) else {
        panic!("no fuzz target {target:?}: {}", path.display());
    };
    let data = std::fs::read(path).unwrap_or_else(|e| panic!("cannot read ({e}): {}", path.display()));
    body(&data);
}

/// Runs this test again for the one file `path`; `Err` holds why it failed and the end of its output.
fn replay_in_child(path: &Path) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the test binary ({e})"))?;
    let mut child = Command::new("sh")
        .args(["-c", &format!("ulimit -v {ADDRESS_SPACE_KIB} && exec \"$0\" \"$@\"")])
        .arg(exe)
        .args(["every_fuzz_regression_replays", "--exact", "--nocapture", "--test-threads=1"])
        .env(ONE_FILE, path)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the child ({e})"))?;
    let mut stderr = child.stderr.take().ok_or("no stderr")?;
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr.read_to_string(&mut text);
        text
    });
    let started = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break Some(status),
            Ok(None) if started.elapsed() > TIME_LIMIT => {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Err(format!("cannot wait for the child ({e})")),
        }
    };
    let output = reader.join().unwrap_or_default();
    // From the panic message on, else the end of what the child said.
    let lines: Vec<&str> = output.lines().filter(|l| !l.trim().is_empty()).collect();
    let from = lines.iter().position(|l| l.contains("panicked at")).unwrap_or(lines.len().saturating_sub(8));
    let tail = lines[from..lines.len().min(from + 8)].join("\n    ");
    match status {
        Some(s) if s.success() => Ok(()),
        Some(s) if s.code().is_some() => Err(format!("{s}:\n    {tail}")),
        Some(s) => {
            Err(format!("{s} (an abort is often an allocation past {} GiB):\n    {tail}", ADDRESS_SPACE_KIB >> 20))
        }
        None => Err(format!("still running after {} s, killed", TIME_LIMIT.as_secs())),
    }
}

#[test]
fn every_fuzz_regression_replays() {
    if let Some(path) = std::env::var_os(ONE_FILE) {
        replay_one(Path::new(&path));
        return;
    }
    let fuzz = fuzz_dir();
    let mut known: Vec<String> = targets::ALL.iter().map(|(name, _)| (*name).to_owned()).collect();
    known.sort();
    assert_eq!(names_in(&fuzz.join("fuzz_targets"), Some("rs")), known, "fuzz/fuzz_targets/*.rs and targets::ALL");
    assert_eq!(names_in(&fuzz.join("regressions"), None), known, "fuzz/regressions/*/ and targets::ALL");

    let mut failures = Vec::new();
    let mut replayed = 0;
    for name in &known {
        let files = files_in(&fuzz.join("regressions").join(name));
        assert!(!files.is_empty(), "fuzz/regressions/{name}/ holds no file");
        for file in files {
            replayed += 1;
            if let Err(why) = replay_in_child(&file) {
                let shown = file.strip_prefix(&fuzz).unwrap_or(&file).display().to_string();
                failures.push(format!("fuzz/{shown}: {why}"));
            }
        }
    }
    assert!(failures.is_empty(), "{} of {replayed} fuzz regressions fail:\n{}", failures.len(), failures.join("\n"));
}
