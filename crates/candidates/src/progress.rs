//! A work counter of a long phase, updated by the workers and read by a
//! display thread (the CLI's progress bar): a stage label, the number of
//! work items in the stage and how many are done. Lock-free for the
//! workers (relaxed atomics); only [`WorkCounter::start`] takes a lock.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Progress of the current stage of a run (see the module docs).
#[derive(Debug, Default)]
pub struct WorkCounter {
    label: Mutex<&'static str>,
    /// Incremented by every [`WorkCounter::start`] (a display resets its
    /// rate and ETA when it changes).
    epoch: AtomicU64,
    total: AtomicU64,
    done: AtomicU64,
}

/// A snapshot of a [`WorkCounter`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WorkSnapshot {
    /// Stage label (e.g. "generation: palm poses x fingers").
    pub label: &'static str,
    /// Stage number since the run began (changes with every stage).
    pub epoch: u64,
    /// Work items in the stage.
    pub total: u64,
    /// Work items done (<= total).
    pub done: u64,
}

impl WorkCounter {
    /// Begin a stage of `total` items (done = 0).
    pub fn start(&self, label: &'static str, total: u64) {
        let mut l = self.label.lock().unwrap_or_else(|e| e.into_inner());
        *l = label;
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
        self.epoch.fetch_add(1, Ordering::Release);
    }

    /// `n` more items done.
    pub fn add(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }

    /// Set the number of items done.
    pub fn set_done(&self, n: u64) {
        self.done.store(n, Ordering::Relaxed);
    }

    /// The current stage (label, epoch, total, done).
    pub fn snapshot(&self) -> WorkSnapshot {
        let label = *self.label.lock().unwrap_or_else(|e| e.into_inner());
        let epoch = self.epoch.load(Ordering::Acquire);
        let total = self.total.load(Ordering::Relaxed);
        let done = self.done.load(Ordering::Relaxed).min(total);
        WorkSnapshot {
            label,
            epoch,
            total,
            done,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_count_and_clamp() {
        let c = WorkCounter::default();
        assert_eq!(c.snapshot().epoch, 0);
        c.start("a", 10);
        c.add(3);
        c.add(4);
        let s = c.snapshot();
        assert_eq!((s.label, s.epoch, s.total, s.done), ("a", 1, 10, 7));
        c.add(9);
        assert_eq!(c.snapshot().done, 10, "done never exceeds total");
        c.start("b", 2);
        let s = c.snapshot();
        assert_eq!((s.label, s.epoch, s.total, s.done), ("b", 2, 2, 0));
        c.set_done(1);
        assert_eq!(c.snapshot().done, 1);
    }
}
