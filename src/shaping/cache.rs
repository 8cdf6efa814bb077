//! A cache of recent designs that its caller owns (the server keeps one in its state): the
//! page asks for a design, its spectrum and its sensitivity on every slider step, and they
//! share one solve. The core's free functions ([`super::design`], [`super::spectrum`], …)
//! always solve afresh; the methods here look the design up first. A hit is marked
//! `solver.cached = true`, and its `solver.time_ms` is the time of the look-up, not of the
//! solve that filled the entry.
//!
//! The entries are the least recently used (`lru`), keyed by a 64-bit hash of the request's
//! JSON; a hit is taken only if the stored request equals the asked one, so a collision of
//! two hashes costs a solve, never a wrong design.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::num::NonZeroUsize;
use std::sync::Mutex;
use std::time::Instant;

use lru::LruCache;

use super::command::Shape;
use super::design::{Solved, solve_with};
use super::{
    DesignRequest, DesignResult, MotorTrajectory, Output, Sensitivity, SensitivityRequest,
    ShapingError, Spectrum, SpectrumRequest, SweepMetrics,
};
use crate::limits::Valid;
use crate::progress::Progress;

/// The `capacity` most recently used designs, keyed by their request without the sampling
/// rate (which changes no solve).
#[derive(Debug)]
pub struct DesignCache {
    entries: Mutex<LruCache<u64, (DesignRequest, Solved)>>,
}

impl DesignCache {
    /// A cache of `capacity` designs (at least one).
    pub fn new(capacity: usize) -> Self {
        let capacity = NonZeroUsize::new(capacity).unwrap_or(NonZeroUsize::MIN);
        DesignCache {
            entries: Mutex::new(LruCache::new(capacity)),
        }
    }

    /// The solved design of a request: from the cache, or solved and stored; a solve stops
    /// with [`ShapingError::Cancelled`] soon after `progress` is cancelled.
    pub(crate) fn solve(
        &self,
        req: Valid<&DesignRequest>,
        progress: &Progress,
    ) -> Result<Solved, ShapingError> {
        let start = Instant::now();
        let mut key_req = (*req).clone();
        key_req.sample_rate = 0.0;
        let key = key_of(&key_req);
        let hit = self
            .entries
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
            .filter(|(stored, _)| *stored == key_req)
            .map(|(_, s)| s.clone());
        if let Some(mut hit) = hit {
            hit.report.cached = true;
            hit.report.time_ms = start.elapsed().as_secs_f64() * 1e3;
            return Ok(hit);
        }
        let solved = solve_with(req, &[], progress)?;
        self.entries
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .put(key, (key_req, solved.clone()));
        Ok(solved)
    }

    /// [`super::design`], through the cache.
    pub fn design(&self, req: &DesignRequest) -> Result<DesignResult, ShapingError> {
        super::report::design_in(req, &Output::default(), Some(self), &Progress::new())
    }

    /// [`super::design_with`], through the cache.
    pub fn design_with(
        &self,
        req: &DesignRequest,
        output: &Output,
    ) -> Result<DesignResult, ShapingError> {
        super::report::design_in(req, output, Some(self), &Progress::new())
    }

    /// [`DesignCache::design_with`], stopping with [`ShapingError::Cancelled`] soon after
    /// `progress` is cancelled (its QP polls it each iteration): the server's designs stop
    /// with their client and their timeout.
    pub fn design_watched(
        &self,
        req: &DesignRequest,
        output: &Output,
        progress: &Progress,
    ) -> Result<DesignResult, ShapingError> {
        super::report::design_in(req, output, Some(self), progress)
    }

    /// [`DesignCache::design_with`], and the motor trajectories of the same solve at `rate`
    /// (samples/s), for a simulation of the answer.
    pub fn design_and_trajectory(
        &self,
        req: &DesignRequest,
        output: &Output,
        rate: f64,
    ) -> Result<(DesignResult, MotorTrajectory), ShapingError> {
        super::report::design_and_trajectory_in(req, output, Some(self), rate)
    }

    /// [`super::spectrum`], through the cache.
    pub fn spectrum(&self, req: &SpectrumRequest) -> Result<Spectrum, ShapingError> {
        self.spectrum_with(req, &Progress::new())
    }

    /// [`super::spectrum_with`] (stopping when `progress` is cancelled), through the cache.
    pub fn spectrum_with(
        &self,
        req: &SpectrumRequest,
        progress: &Progress,
    ) -> Result<Spectrum, ShapingError> {
        super::spectrum::spectrum_in(req, Source::Cache(self), progress)
    }

    /// [`super::sensitivity`], through the cache.
    pub fn sensitivity(&self, req: &SensitivityRequest) -> Result<Sensitivity, ShapingError> {
        self.sensitivity_watched(req, &Progress::new())
    }

    /// [`DesignCache::sensitivity`], stopping with [`ShapingError::Cancelled`] soon after
    /// `progress` is cancelled (in the design's solve or between curves).
    pub fn sensitivity_watched(
        &self,
        req: &SensitivityRequest,
        progress: &Progress,
    ) -> Result<Sensitivity, ShapingError> {
        super::sensitivity::sensitivity_in(req, Source::Cache(self), progress)
    }

    /// [`super::summarize`], through the cache.
    pub fn summarize(&self, req: &DesignRequest) -> Result<SweepMetrics, ShapingError> {
        super::sweep::summarize_in(req, Some(self))
    }
}

/// The 64-bit hash of a request's JSON text (its fields in declaration order).
fn key_of(req: &DesignRequest) -> u64 {
    let text = serde_json::to_string(req).expect("a design request serialises");
    let mut h = DefaultHasher::new();
    text.hash(&mut h);
    h.finish()
}

/// Solve a request, through `cache` when there is one.
pub(crate) fn solve_in(
    req: Valid<&DesignRequest>,
    cache: Option<&DesignCache>,
    progress: &Progress,
) -> Result<Solved, ShapingError> {
    match cache {
        Some(c) => c.solve(req, progress),
        None => solve_with(req, &[], progress),
    }
}

/// Where a spectrum or a sensitivity gets its design's shape.
pub(crate) enum Source<'a> {
    /// Solved afresh.
    Fresh,
    /// Looked up in a cache first.
    Cache(&'a DesignCache),
    /// Already solved for the same request (a design report's `output`).
    Solved(&'a Shape),
}

impl Source<'_> {
    /// The shape of the design `req`.
    pub(crate) fn shape(
        &self,
        req: Valid<&DesignRequest>,
        progress: &Progress,
    ) -> Result<Shape, ShapingError> {
        match self {
            Source::Fresh => Ok(solve_with(req, &[], progress)?.shape),
            Source::Cache(c) => Ok(c.solve(req, progress)?.shape),
            Source::Solved(shape) => Ok((*shape).clone()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaping::{Basis, Method};

    #[test]
    fn a_hash_hit_for_another_request_is_solved_afresh() {
        let cache = DesignCache::new(4);
        let a = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
        let mut b = a.clone();
        b.rho = 0.05;
        let progress = Progress::new();
        let solved_a = cache.solve(Valid::new(&a).unwrap(), &progress).unwrap();
        // Plant `a`'s design under `b`'s key, as a collision of the two hashes would (the
        // keys are of the requests without their sampling rate).
        let [mut key_a, mut key_b] = [a.clone(), b.clone()];
        key_a.sample_rate = 0.0;
        key_b.sample_rate = 0.0;
        cache
            .entries
            .lock()
            .unwrap()
            .put(key_of(&key_b), (key_a, solved_a.clone()));
        let got = cache.solve(Valid::new(&b).unwrap(), &progress).unwrap();
        assert!(!got.report.cached);
        let fresh = solve_with(Valid::new(&b).unwrap(), &[], &progress).unwrap();
        assert_eq!(got.objective, fresh.objective);
        assert_ne!(got.objective, solved_a.objective);
        // The fresh solve took the slot: `b` now hits.
        assert!(
            cache
                .solve(Valid::new(&b).unwrap(), &progress)
                .unwrap()
                .report
                .cached
        );
    }
}
