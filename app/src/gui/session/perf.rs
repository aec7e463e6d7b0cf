//! Frame times and detection delays, for the status bar and the log.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// How many frames (and detections) the figures are over.
const PERF_HISTORY: usize = 600;
/// How often the figures go to the log.
const LOG_EVERY: Duration = Duration::from_secs(10);

#[derive(Debug, Default)]
pub struct Perf {
    /// CPU time of the last frames' `logic` and `ui`, milliseconds.
    frame_ms: VecDeque<f64>,
    /// Delay from a frame's last sample to its row in the table, milliseconds (sources with a clock).
    delay_ms: VecDeque<f64>,
    last_log: Option<Instant>,
}

fn push(queue: &mut VecDeque<f64>, value: f64) {
    if queue.len() == PERF_HISTORY {
        queue.pop_front();
    }
    queue.push_back(value);
}

/// `(median, max)` of the last values.
fn stats(queue: &VecDeque<f64>) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = queue.iter().copied().collect();
    v.sort_by(f64::total_cmp);
    Some((*v.get(v.len() / 2)?, *v.last()?))
}

impl Perf {
    /// A new frame's first part (`new_frame`), or more of the last one.
    pub fn add_frame_time(&mut self, spent: Duration, new_frame: bool) {
        let ms = spent.as_secs_f64() * 1e3;
        match self.frame_ms.back_mut() {
            Some(last) if !new_frame => *last += ms,
            _ => push(&mut self.frame_ms, ms),
        }
    }

    pub fn push_delay(&mut self, delay: Duration) {
        push(&mut self.delay_ms, delay.as_secs_f64() * 1e3);
    }

    pub fn frame_stats(&self) -> Option<(f64, f64)> {
        stats(&self.frame_ms)
    }

    pub fn delay_stats(&self) -> Option<(f64, f64)> {
        stats(&self.delay_ms)
    }

    /// Every ten seconds: the frame times, the detection delay, the memory and the dropped samples.
    pub fn log(&mut self, dropped_samples: u64) {
        let now = Instant::now();
        if self.last_log.is_some_and(|t| now - t < LOG_EVERY) {
            return;
        }
        self.last_log = Some(now);
        if let (Some((frame_median, frame_max)), rss) = (self.frame_stats(), resident_memory_bytes()) {
            let delay = self
                .delay_stats()
                .map_or_else(String::new, |(m, x)| format!(", detection to table: median {m:.1} ms, max {x:.1} ms"));
            log::info!(
                "ui: frame CPU median {frame_median:.2} ms, max {frame_max:.2} ms{delay}, resident memory {:.1} MiB, dropped samples {dropped_samples}",
                rss.unwrap_or(0) as f64 / (1024.0 * 1024.0),
            );
        }
    }
}

/// The process's resident memory, from `/proc/self/statm` (Linux).
pub fn resident_memory_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}
