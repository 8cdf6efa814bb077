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
//! of threads, tokio or HTTP. Whoever must hear of each change rather than look
//! ([`Progress::observed`]: the server's jobs, which push it to their event streams) gives a
//! callback, called on the working thread.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Progress and cancellation of one piece of work, shared by its clones.
#[derive(Debug, Clone, Default)]
pub struct Progress {
    cancelled: Arc<AtomicBool>,
    counts: Arc<Counts>,
}

#[derive(Default)]
struct Counts {
    done: AtomicU64,
    total: AtomicU64,
    /// Called with the new fraction after each change of `done` or `total`.
    observer: Option<Observer>,
}

type Observer = Box<dyn Fn(f64) + Send + Sync>;

impl std::fmt::Debug for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Counts")
            .field("done", &self.done)
            .field("total", &self.total)
            .field("observed", &self.observer.is_some())
            .finish()
    }
}

impl Progress {
    pub fn new() -> Self {
        Progress::default()
    }

    /// A progress that calls `on_change` with the new [`fraction`](Progress::fraction)
    /// after each [`advance`](Progress::advance) and [`add_total`](Progress::add_total), on
    /// the thread that made it (keep it short: it runs inside the work's loop). Its
    /// [`part`](Progress::part)s count apart and are not observed.
    pub fn observed(on_change: impl Fn(f64) + Send + Sync + 'static) -> Self {
        Progress {
            cancelled: Arc::default(),
            counts: Arc::new(Counts {
                observer: Some(Box::new(on_change)),
                ..Counts::default()
            }),
        }
    }

    fn changed(&self) {
        if let Some(on_change) = &self.counts.observer {
            on_change(self.fraction());
        }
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
        self.changed();
    }

    /// `units` more of the work are done.
    pub fn advance(&self, units: u64) {
        self.counts.done.fetch_add(units, Ordering::Relaxed);
        self.changed();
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
