//! A cache of recent designs that its caller owns (the server keeps one in its state), as a
//! decorator of any [`Designer`]: the page asks for a design, its spectrum and its
//! sensitivity on every slider step, and they share one solve; with `"modes": "robot"` the
//! fixed point's designs are looked up too. A hit is marked `solver.cached = true`, and its
//! `solver.time_ms` is the time of the look-up, not of the solve that filled the entry.
//!
//! The entries are the least recently used (`lru`), keyed by a 64-bit hash of the request's
//! JSON (std's `DefaultHasher` unless told); a hit is taken only if the stored request equals
//! the asked one, so a collision of two hashes costs a solve, never a wrong design.

use std::hash::{BuildHasher, BuildHasherDefault, DefaultHasher};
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
/// unless told), keyed by `S`'s hash of their request without the sampling rate (which changes
/// no solve).
#[derive(Debug)]
pub struct DesignCache<D = Solver, S = BuildHasherDefault<DefaultHasher>> {
    inner: D,
    hasher: S,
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
        DesignCache::with_hasher(inner, capacity, BuildHasherDefault::default())
    }
}

impl<D: Designer, S: BuildHasher> DesignCache<D, S> {
    /// A cache of `capacity` designs (at least one) of `inner`, each keyed by `hasher`'s
    /// 64-bit hash of its request's JSON.
    pub fn with_hasher(inner: D, capacity: usize, hasher: S) -> Self {
        let capacity = NonZeroUsize::new(capacity).unwrap_or(NonZeroUsize::MIN);
        DesignCache {
            inner,
            hasher,
            entries: Mutex::new(LruCache::new(capacity)),
        }
    }

    /// The designer it wraps.
    pub fn inner(&self) -> &D {
        &self.inner
    }
}

impl<D: Designer, S: BuildHasher + Sync> Designer for DesignCache<D, S> {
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
        let key = key_of(&self.hasher, &key_req);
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

/// `hasher`'s 64-bit hash of a request's JSON text (its fields in declaration order).
fn key_of(hasher: &impl BuildHasher, req: &DesignRequest) -> u64 {
    let text = serde_json::to_string(req).expect("a design request serialises");
    hasher.hash_one(&text)
}
