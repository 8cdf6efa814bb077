//! [`Progress`]: how far a piece of work has come, and the flag that stops it — the one
//! mechanism of every long computation (a design's spectrum, a ρ sweep, a study, a
//! simulation) and of the server's jobs, requests and shutdown.
//!
//! A clone shares the same state (two `Arc`s, cheap to clone and to send to another
//! thread): the work keeps one, whoever watches or cancels it another. Work counts *units*:
//! the one who knows the size of the work adds it to `total` ([`Progress::add_total`]), and
//! the work [`advance`](Progress::advance)s `done` as it goes, so [`Progress::fraction`]
//! only rises. Work checks [`Progress::is_cancelled`] between steps and stops with its own
//! `Cancelled` error, never a partial result. The flag is plain atomics: nothing here knows
//! of threads, tokio or HTTP.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Progress and cancellation of one piece of work, shared by its clones.
#[derive(Debug, Clone, Default)]
pub struct Progress {
    cancelled: Arc<AtomicBool>,
    counts: Arc<Counts>,
}

#[derive(Debug, Default)]
struct Counts {
    done: AtomicU64,
    total: AtomicU64,
}

impl Progress {
    pub fn new() -> Self {
        Progress::default()
    }

    /// Ask the work to stop: it returns `Cancelled` at its next check.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// The work grew by `units` (said once, by whoever knows its size, before it starts).
    pub fn add_total(&self, units: u64) {
        self.counts.total.fetch_add(units, Ordering::Relaxed);
    }

    /// `units` more of the work are done.
    pub fn advance(&self, units: u64) {
        self.counts.done.fetch_add(units, Ordering::Relaxed);
    }

    /// Units done so far.
    pub fn done(&self) -> u64 {
        self.counts.done.load(Ordering::Relaxed)
    }

    /// Units of the whole work, as far as it is known.
    pub fn total(&self) -> u64 {
        self.counts.total.load(Ordering::Relaxed)
    }

    /// Done / total in 0..=1; 0 while the total is unknown.
    pub fn fraction(&self) -> f64 {
        match self.total() {
            0 => 0.0,
            total => (self.done() as f64 / total as f64).min(1.0),
        }
    }

    /// A part of this work that counts its own units: cancelled with this one (the same
    /// flag), its `done` and `total` apart, for a step whose inner units the caller counts
    /// as one of its own (a study's simulation of one point).
    pub fn part(&self) -> Progress {
        Progress {
            cancelled: Arc::clone(&self.cancelled),
            counts: Arc::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Progress;

    #[test]
    fn clones_share_the_counts_and_the_flag_parts_only_the_flag() {
        let p = Progress::new();
        assert_eq!(p.fraction(), 0.0);
        let watcher = p.clone();
        p.add_total(4);
        p.advance(1);
        assert_eq!((watcher.done(), watcher.total()), (1, 4));
        assert_eq!(watcher.fraction(), 0.25);
        let part = p.part();
        part.add_total(100);
        part.advance(100);
        assert_eq!(part.fraction(), 1.0);
        assert_eq!((p.done(), p.total()), (1, 4));
        assert!(!part.is_cancelled());
        watcher.cancel();
        assert!(p.is_cancelled() && part.is_cancelled());
        // Past the total (a caller that counted short) still reads as whole, never more.
        p.advance(10);
        assert_eq!(p.fraction(), 1.0);
    }
}
