//! A cache of recent designs that its caller owns (the server keeps one in its state), as a
//! decorator of any [`Designer`]: the page asks for a design, its spectrum and its
//! sensitivity on every slider step, and they share one solve; with `"modes": "robot"` the
//! fixed point's designs are looked up too. A hit is marked `solver.cached = true`, and its
//! `solver.time_ms` is the time of the look-up, not of the solve that filled the entry.
//!
//! The entries are the least recently used (`lru`), keyed by a 64-bit hash of the request's
//! JSON; a hit is taken only if the stored request equals the asked one, so a collision of
//! two hashes costs a solve, never a wrong design.

use std::hash::{DefaultHasher, Hash, Hasher};
use std::num::NonZeroUsize;
use std::sync::Mutex;
use std::time::Instant;

use lru::LruCache;

use super::design::Solved;
use super::designer::{Designer, Solver};
use super::{DesignRequest, ShapingError};
use crate::limits::Valid;
use crate::progress::Progress;

/// The `capacity` most recently used designs of the designer it wraps (the plain [`Solver`]
/// unless told), keyed by their request without the sampling rate (which changes no solve).
#[derive(Debug)]
pub struct DesignCache<D = Solver> {
    inner: D,
    entries: Mutex<LruCache<u64, (DesignRequest, Solved)>>,
}

impl DesignCache {
    /// A cache of `capacity` designs (at least one) of the plain [`Solver`].
    pub fn new(capacity: usize) -> Self {
        DesignCache::wrapping(Solver, capacity)
    }
}

impl<D: Designer> DesignCache<D> {
    /// A cache of `capacity` designs (at least one) of `inner`.
    pub fn wrapping(inner: D, capacity: usize) -> Self {
        let capacity = NonZeroUsize::new(capacity).unwrap_or(NonZeroUsize::MIN);
        DesignCache {
            inner,
            entries: Mutex::new(LruCache::new(capacity)),
        }
    }

    /// The designer it wraps.
    pub fn inner(&self) -> &D {
        &self.inner
    }
}

impl<D: Designer> Designer for DesignCache<D> {
    /// The solved design of a request: from the cache, or solved by the wrapped designer and
    /// stored.
    fn solve(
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
        let solved = self.inner.solve(req, progress)?;
        self.entries
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .put(key, (key_req, solved.clone()));
        Ok(solved)
    }
}

/// The 64-bit hash of a request's JSON text (its fields in declaration order).
fn key_of(req: &DesignRequest) -> u64 {
    let text = serde_json::to_string(req).expect("a design request serialises");
    let mut h = DefaultHasher::new();
    text.hash(&mut h);
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shaping::design::solve_with;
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
