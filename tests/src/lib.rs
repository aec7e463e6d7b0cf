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

/// A process's output as text (lossy).
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs the binary with `args`, which must succeed (the test fails with its stderr otherwise).
pub fn ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
    out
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

/// The bytes of a PNG whose header claims `width x height` gray pixels and which holds none.
pub fn png_claiming(width: u32, height: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        !bytes.iter().fold(!0u32, |c, &b| {
            (0..8).fold(c ^ u32::from(b), |c, _| if c & 1 != 0 { (c >> 1) ^ 0xedb8_8320 } else { c >> 1 })
        })
    }
    let mut chunk = b"IHDR".to_vec();
    chunk.extend_from_slice(&width.to_be_bytes());
    chunk.extend_from_slice(&height.to_be_bytes());
    chunk.extend_from_slice(&[8, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(&13u32.to_be_bytes());
    png.extend_from_slice(&chunk);
    png.extend_from_slice(&crc32(&chunk).to_be_bytes());
    for name in [b"IDAT", b"IEND"] {
        png.extend_from_slice(&[0, 0, 0, 0]);
        png.extend_from_slice(name);
        png.extend_from_slice(&crc32(name).to_be_bytes());
    }
    png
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

/// A PulseAudio server for the capture tests: the real path from a sound server through ALSA's pulse plugin
/// to cpal. `make test` installs it; these start it when it is not running.
pub mod pulse {
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    /// Runs `program` quietly; whether it succeeded.
    pub fn sh(program: &str, args: &[&str]) -> bool {
        Command::new(program).args(args).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
    }

    /// Starts the server if none answers, and waits until it does.
    pub fn start_server() {
        if sh("pactl", &["info"]) {
            return;
        }
        assert!(
            sh("pulseaudio", &["-D", "--exit-idle-time=-1"]) || sh("pactl", &["info"]),
            "cannot start PulseAudio (make test installs it: pulseaudio pulseaudio-utils libasound2-plugins)"
        );
        let start = Instant::now();
        while !sh("pactl", &["info"]) {
            assert!(start.elapsed() < Duration::from_secs(10), "PulseAudio did not come up");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Leaves the server no source to move a capture to when its own goes away: unloads the fallback sink
    /// (`module-always-sink`) and every null sink of these tests (`lumisurvey*`); the tests that need theirs
    /// load them again.
    pub fn remove_fallbacks() {
        let _ = sh("pactl", &["unload-module", "module-always-sink"]);
        let modules = Command::new("pactl").args(["list", "short", "modules"]).output().expect("pactl runs");
        for line in String::from_utf8_lossy(&modules.stdout).lines() {
            let fields: Vec<&str> = line.split('\t').collect();
            if fields.len() >= 3 && fields[1] == "module-null-sink" && fields[2].contains("sink_name=lumisurvey") {
                let _ = sh("pactl", &["unload-module", fields[0]]);
            }
        }
    }

    /// A null sink named `name` (loaded unless there), its monitor the default source; the module's index
    /// when this call loaded it.
    pub fn null_sink_as_default_source(name: &str) -> Option<String> {
        let sinks = Command::new("pactl").args(["list", "short", "sinks"]).output().expect("pactl runs");
        let mut module = None;
        if !String::from_utf8_lossy(&sinks.stdout).split_whitespace().any(|w| w == name) {
            let out = Command::new("pactl")
                .args(["load-module", "module-null-sink", &format!("sink_name={name}")])
                .output()
                .expect("pactl runs");
            assert!(out.status.success(), "no null sink: {}", String::from_utf8_lossy(&out.stderr));
            module = Some(String::from_utf8_lossy(&out.stdout).trim().to_owned());
        }
        assert!(sh("pactl", &["set-default-source", &format!("{name}.monitor")]), "cannot set the default source");
        module
    }
}
