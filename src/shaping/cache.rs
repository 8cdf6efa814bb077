//! A cache of recent designs that its caller owns (the server keeps one in its state), as a
//! decorator of any [`Designer`]: the page asks for a design, its spectrum and its
//! sensitivity on every slider step, and they share one solve; with `"modes": "robot"` the
//! fixed point's designs are looked up too. A hit is marked `solver.cached = true`, and its
//! `solver.time_ms` is the time of the look-up, not of the solve that filled the entry.
//!
//! The entries are the least recently used ([`Recent`], on `lru`), keyed by a 64-bit hash of
//! the request's JSON (std's `DefaultHasher` unless told); a hit is taken only if the stored
//! request equals the asked one, so a collision of two hashes costs a solve, never a wrong
//! design. The robot's simulations of designs are kept the same way
//! (`robot::SimulationCache`).

use std::hash::{BuildHasher, BuildHasherDefault, DefaultHasher};
use std::num::NonZeroUsize;
use std::sync::Mutex;
use std::time::Instant;

use lru::LruCache;
use serde::Serialize;

use super::design::Solved;
use super::designer::{Designer, Solver};
use super::{DesignRequest, ShapingError};
use crate::limits::Valid;
use crate::progress::Progress;

/// The `capacity` most recently used values, each under its key, looked up by `S`'s 64-bit
/// hash of the key's JSON: a hit only where the stored key equals the asked one.
#[derive(Debug)]
pub struct Recent<K, V, S = BuildHasherDefault<DefaultHasher>> {
    hasher: S,
    entries: Mutex<LruCache<u64, (K, V)>>,
}

impl<K: Serialize + PartialEq, V: Clone, S: BuildHasher> Recent<K, V, S> {
    /// Room for `capacity` values (at least one), keys hashed by `hasher`.
    pub fn with_hasher(capacity: usize, hasher: S) -> Self {
        let capacity = NonZeroUsize::new(capacity).unwrap_or(NonZeroUsize::MIN);
        Recent {
            hasher,
            entries: Mutex::new(LruCache::new(capacity)),
        }
    }

    /// The value stored under `key`, now the most recently used.
    pub fn get(&self, key: &K) -> Option<V> {
        let hash = self.hash(key);
        self.lock()
            .get(&hash)
            .filter(|(stored, _)| stored == key)
            .map(|(_, v)| v.clone())
    }

    /// Whether a value is stored under `key` (its place in the order unchanged).
    pub fn contains(&self, key: &K) -> bool {
        let hash = self.hash(key);
        self.lock()
            .peek(&hash)
            .is_some_and(|(stored, _)| stored == key)
    }

    /// Stores `value` under `key`, dropping the least recently used value if full.
    pub fn put(&self, key: K, value: V) {
        let hash = self.hash(&key);
        self.lock().put(hash, (key, value));
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, LruCache<u64, (K, V)>> {
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// `hasher`'s 64-bit hash of the key's JSON text (its fields in declaration order).
    fn hash(&self, key: &K) -> u64 {
        let text = serde_json::to_string(key).expect("a cache key serialises");
        self.hasher.hash_one(&text)
    }
}

/// The `capacity` most recently used designs of the designer it wraps (the plain [`Solver`]
/// unless told), keyed by `S`'s hash of their request without the sampling rate (which changes
/// no solve).
#[derive(Debug)]
pub struct DesignCache<D = Solver, S = BuildHasherDefault<DefaultHasher>> {
    inner: D,
    entries: Recent<DesignRequest, Solved, S>,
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
        DesignCache {
            inner,
            entries: Recent::with_hasher(capacity, hasher),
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
        if let Some(mut hit) = self.entries.get(&key_req) {
            hit.report.cached = true;
            hit.report.time_ms = start.elapsed().as_secs_f64() * 1e3;
            return Ok(hit);
        }
        let solved = self.inner.solve(req, progress)?;
        self.entries.put(key_req, solved.clone());
        Ok(solved)
    }
}
