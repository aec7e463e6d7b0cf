//! Work that may take longer than a frame (the coverage heatmap, a frozen window's analysis), off the UI
//! thread, as rerun's `background_tasks.rs` does it: each job is a named thread that sends its one result
//! over a bounded channel and wakes the window; dropping or replacing the job sets its cancel flag, which
//! the work checks between its steps.
//!
//! A result carries the key it was made for (the survey's generation and what was asked, the freeze it
//! analyses); [`Latest::take`] hands it over only while that key is still the current one, so a result
//! made for a survey that has changed since is dropped, never drawn.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, sync_channel};

use crate::capture::Waker;

/// A job's cancel flag, as its work sees it: checked between steps, the work gives up once it is set.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Where jobs run: each on a thread of its own, waking the window when done; or at once on the caller's
/// thread, so that a view tested alone has its results on the next frame without waiting on a clock.
#[derive(Clone, Default)]
pub struct Spawner {
    waker: Option<Waker>,
    inline: bool,
}

impl std::fmt::Debug for Spawner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Spawner").field("inline", &self.inline).finish_non_exhaustive()
    }
}

impl Spawner {
    /// Jobs on threads, calling `waker` (the window's repaint) when a result is ready.
    pub fn threads(waker: Option<Waker>) -> Self {
        Self { waker, inline: false }
    }

    /// Jobs run to the end as they start, on the caller's thread (for tests).
    pub fn inline() -> Self {
        Self { waker: None, inline: true }
    }

    /// Starts `work` for `key` on a thread named `name`. The work returns `None` when it gave up.
    pub fn spawn<K, T: Send + 'static>(
        &self,
        name: &'static str,
        key: K,
        work: impl FnOnce(&Cancel) -> Option<T> + Send + 'static,
    ) -> Job<K, T> {
        // One result, sent once: the channel never blocks the worker.
        let (tx, result) = sync_channel(1);
        let cancel = Cancel::default();
        let job = Job { name, key, cancel: cancel.clone(), result };
        if self.inline {
            if let Some(out) = work(&cancel) {
                let _ = tx.try_send(out);
            }
            return job;
        }
        let waker = self.waker.clone();
        let spawned = std::thread::Builder::new().name(name.to_owned()).spawn(move || {
            let Some(out) = work(&cancel) else { return };
            if !cancel.is_cancelled() && tx.try_send(out).is_ok() {
                if let Some(wake) = waker {
                    wake();
                }
            }
        });
        if let Err(e) = spawned {
            // The job then ends without a result, as a cancelled one does; the view draws without it.
            log::warn!("cannot start the {name} job: {e}");
        }
        job
    }
}

/// What polling a job found.
#[derive(Debug, PartialEq, Eq)]
pub enum Poll<T> {
    Ready(T),
    Running,
    /// Ended without a result: it gave up, was cancelled, panicked or never started.
    Gone,
}

/// One job in flight. Dropping it cancels the work.
#[derive(Debug)]
pub struct Job<K, T> {
    name: &'static str,
    key: K,
    cancel: Cancel,
    result: Receiver<T>,
}

impl<K, T> Job<K, T> {
    pub fn key(&self) -> &K {
        &self.key
    }

    pub fn poll(&self) -> Poll<T> {
        match self.result.try_recv() {
            Ok(out) => Poll::Ready(out),
            Err(TryRecvError::Empty) => Poll::Running,
            Err(TryRecvError::Disconnected) => Poll::Gone,
        }
    }
}

impl<K, T> Drop for Job<K, T> {
    fn drop(&mut self) {
        self.cancel.cancel();
    }
}

/// The latest job of one kind: starting one cancels the one before, and a result is handed over only for
/// the key that is current when it is taken.
#[derive(Debug)]
pub struct Latest<K, T> {
    job: Option<Job<K, T>>,
    /// The key of the last job started, finished or not: the same key is not asked for twice (a job
    /// that failed is not restarted every frame).
    asked: Option<K>,
}

impl<K, T> Default for Latest<K, T> {
    fn default() -> Self {
        Self { job: None, asked: None }
    }
}

impl<K: PartialEq + Clone, T: Send + 'static> Latest<K, T> {
    /// Whether a job for `key` has yet to be started.
    pub fn wants(&self, key: &K) -> bool {
        self.asked.as_ref() != Some(key)
    }

    /// Starts `work` for `key`, cancelling the job before.
    pub fn start(
        &mut self,
        spawner: &Spawner,
        name: &'static str,
        key: K,
        work: impl FnOnce(&Cancel) -> Option<T> + Send + 'static,
    ) {
        self.asked = Some(key.clone());
        self.job = Some(spawner.spawn(name, key, work));
    }

    /// Cancels the job in flight, and forgets what was asked.
    pub fn cancel(&mut self) {
        self.job = None;
        self.asked = None;
    }

    pub fn is_running(&self) -> bool {
        self.job.is_some()
    }

    /// The key of the last job started.
    pub fn asked(&self) -> Option<&K> {
        self.asked.as_ref()
    }

    /// The result, if the job is done and was made for `current`. A job for another key is stale: it is
    /// cancelled, or its result dropped.
    pub fn take(&mut self, current: &K) -> Option<T> {
        let job = self.job.as_ref()?;
        if job.key() != current {
            log::debug!("the {} job's result is stale: dropped", job.name);
            self.cancel();
            return None;
        }
        match job.poll() {
            Poll::Ready(out) => {
                self.job = None;
                Some(out)
            }
            Poll::Running => None,
            Poll::Gone => {
                log::debug!("the {} job ended without a result", job.name);
                self.job = None;
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::mpsc::{Sender, channel};
    use std::time::Duration;

    use super::*;

    /// Long enough for a thread on a loaded machine; the tests wait on channels, never sleep.
    const LIMIT: Duration = Duration::from_secs(20);

    /// A spawner whose waker reports on a channel.
    fn spawner() -> (Spawner, Receiver<()>) {
        let (tx, woken) = channel();
        let tx = std::sync::Mutex::new(tx);
        let waker: Waker = Arc::new(move || {
            if let Ok(tx) = tx.lock() {
                let _ = tx.send(());
            }
        });
        (Spawner::threads(Some(waker)), woken)
    }

    #[test]
    fn a_result_arrives_named_and_wakes_the_window() {
        let (spawner, woken) = spawner();
        let mut latest: Latest<u64, String> = Latest::default();
        assert!(latest.wants(&1));
        latest.start(&spawner, "answer", 1, |_| Some(std::thread::current().name().unwrap_or_default().to_owned()));
        assert!(!latest.wants(&1) && latest.wants(&2));
        woken.recv_timeout(LIMIT).expect("the waker is called");
        assert_eq!(latest.take(&1).as_deref(), Some("answer"), "the thread is named");
        assert_eq!(latest.take(&1), None, "a result is handed over once");
        assert!(!latest.is_running());
    }

    #[test]
    fn a_result_for_a_stale_generation_is_dropped() {
        let (spawner, woken) = spawner();
        let mut latest: Latest<u64, u64> = Latest::default();
        latest.start(&spawner, "stale", 1, |_| Some(10));
        woken.recv_timeout(LIMIT).expect("done");
        // The survey changed to generation 2 while the job for 1 was out: its result is not shown.
        assert_eq!(latest.take(&2), None);
        assert!(!latest.is_running() && latest.wants(&1), "the stale job is forgotten");
        // A job replaced before it is done never delivers.
        let (gate, wait) = channel::<()>();
        latest.start(&spawner, "old", 3, move |_| wait.recv().ok().map(|()| 30));
        latest.start(&spawner, "new", 4, |_| Some(40));
        drop(gate);
        woken.recv_timeout(LIMIT).expect("the new one is done");
        assert_eq!(latest.take(&4), Some(40));
    }

    /// Spins until cancelled, then says so on `stopped`.
    fn spin(stopped: Sender<()>) -> impl FnOnce(&Cancel) -> Option<u64> + Send + 'static {
        move |cancel| {
            while !cancel.is_cancelled() {
                std::thread::yield_now();
            }
            let _ = stopped.send(());
            None
        }
    }

    #[test]
    fn cancelling_stops_the_work() {
        let (spawner, _woken) = spawner();
        let (stopped, heard) = channel();
        let mut latest: Latest<u64, u64> = Latest::default();
        latest.start(&spawner, "spin", 1, spin(stopped.clone()));
        assert_eq!(latest.take(&1), None, "still running");
        latest.cancel();
        heard.recv_timeout(LIMIT).expect("the work saw its cancel flag");
        // Asking for another key cancels the job in flight too.
        latest.start(&spawner, "spin", 2, spin(stopped));
        assert_eq!(latest.take(&3), None);
        heard.recv_timeout(LIMIT).expect("the stale job stopped");
    }

    #[test]
    fn inline_jobs_are_done_as_they_start() {
        let mut latest: Latest<u64, u64> = Latest::default();
        latest.start(&Spawner::inline(), "inline", 1, |cancel| (!cancel.is_cancelled()).then_some(7));
        assert_eq!(latest.take(&1), Some(7));
        let job = Spawner::inline().spawn("gives up", (), |_| None::<u64>);
        assert_eq!(job.poll(), Poll::Gone);
    }
}
