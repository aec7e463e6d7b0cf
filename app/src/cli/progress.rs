//! Progress on standard error for work that runs longer than a second, as cargo-style tools show it
//! (indicatif); nothing at all when standard error is not a terminal, so logs and pipes stay clean.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// How long work runs before its bar appears.
const QUIET_FOR: Duration = Duration::from_secs(1);

/// Runs `work`, handing it a counter of the `total` units it does; a thread named `progress` draws the bar
/// once `work` has run for a second, if standard error is a terminal.
pub fn counted<R>(label: &str, total: u64, work: impl FnOnce(&AtomicU64) -> R) -> R {
    let done = AtomicU64::new(0);
    if !std::io::stderr().is_terminal() {
        return work(&done);
    }
    let finished = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let (done, finished) = (&done, &finished);
        let drawer = std::thread::Builder::new()
            .name("progress".into())
            .spawn_scoped(scope, move || draw(label, total, done, finished));
        let result = work(done);
        finished.store(true, Ordering::Relaxed);
        if let Ok(handle) = drawer {
            let _ = handle.join();
        }
        result
    })
}

fn draw(label: &str, total: u64, done: &AtomicU64, finished: &AtomicBool) {
    let start = Instant::now();
    let mut bar: Option<ProgressBar> = None;
    while !finished.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
        if bar.is_none() && start.elapsed() >= QUIET_FOR {
            let b = ProgressBar::new(total);
            if let Ok(style) =
                ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} {wide_msg} ({eta} left)")
            {
                b.set_style(style.progress_chars("=> "));
            }
            b.set_prefix(label.to_owned());
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position(done.load(Ordering::Relaxed));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
}
