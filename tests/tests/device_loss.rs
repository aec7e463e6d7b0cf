//! A device that goes away while `listen` captures, through the real capture path (PulseAudio, ALSA's pulse
//! plugin, cpal): its sink's module unloaded, or its sound server killed. Either way `listen` ends within a
//! few seconds with one line on stderr and exit 1, instead of waiting for samples that never come. Its own
//! test binary: it kills the server, which no other test may be using at the time (the next binary that needs
//! one starts it again).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use lumisurvey_tests::binary;
use lumisurvey_tests::pulse::{self, sh, start_server};

/// A null sink of its own, its monitor the default source; returns the module's index.
fn sink(name: &str) -> String {
    pulse::null_sink_as_default_source(name).expect("a sink of this test's own")
}

/// `listen` for a long while, once its stream has started delivering.
fn listen() -> Child {
    let child = Command::new(binary())
        .args(["listen", "--seconds", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("listen starts");
    // The first samples come 1 to 2 s after the stream starts; the watch begins with them.
    std::thread::sleep(Duration::from_secs(4));
    child
}

/// Waits for `child` to end, at most `limit` after `from`; its exit code and stderr, and how long it took.
fn ended(mut child: Child, from: Instant, limit: Duration) -> (Option<i32>, String, Duration) {
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let took = from.elapsed();
            let out = child.wait_with_output().expect("output");
            return (status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), took);
        }
        if from.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!("listen still ran {limit:?} after its device went away: {}", String::from_utf8_lossy(&out.stderr));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn listen_fails_within_seconds_when_its_device_goes_away() {
    start_server();
    // With no other source the server cannot move the stream elsewhere when its own goes.
    pulse::remove_fallbacks();
    let module = sink("lumisurvey_unplugged");
    let child = listen();
    let unplugged = Instant::now();
    assert!(sh("pactl", &["unload-module", &module]), "cannot unload the sink");
    let (code, stderr, took) = ended(child, unplugged, Duration::from_secs(10));
    assert_eq!(code, Some(1), "{stderr}");
    let last = stderr.trim_end().lines().last().unwrap_or_default();
    assert!(last.starts_with("error: the input device failed") || last.contains("stopped delivering"), "{stderr}");
    assert!(took < Duration::from_secs(5), "took {took:?}");
    eprintln!("unloaded: exit 1 after {took:?}: {last}");

    // The server killed: nothing reports an error, the samples just stop.
    let _module = sink("lumisurvey_killed");
    let child = listen();
    let killed = Instant::now();
    assert!(sh("pulseaudio", &["-k"]), "cannot kill PulseAudio");
    let (code, stderr, took) = ended(child, killed, Duration::from_secs(10));
    assert_eq!(code, Some(1), "{stderr}");
    let last = stderr.trim_end().lines().last().unwrap_or_default();
    assert_eq!(last, "error: the input stopped delivering samples 3 s ago (unplugged, or its sound server stopped)");
    assert!(took < Duration::from_secs(6), "took {took:?}");
    eprintln!("killed: exit 1 after {took:?}");
    start_server();
    let _ = sh("pactl", &["load-module", "module-always-sink"]);
}
