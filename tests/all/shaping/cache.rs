//! The design cache: a hash collision costs a solve, never a wrong design.

use std::hash::{BuildHasher, Hasher};

use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::shaping::{Basis, DesignCache, DesignRequest, Designer, Method, Solver};

/// A hasher under which every request collides: each key is 0.
struct Collide;

struct Zero;

impl Hasher for Zero {
    fn finish(&self) -> u64 {
        0
    }
    fn write(&mut self, _: &[u8]) {}
}

impl BuildHasher for Collide {
    type Hasher = Zero;
    fn build_hasher(&self) -> Zero {
        Zero
    }
}

#[test]
fn a_hash_hit_for_another_request_is_solved_afresh() {
    let cache = DesignCache::with_hasher(Solver, 4, Collide);
    let a = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    let mut b = a.clone();
    b.rho = 0.05;
    let progress = Progress::new();
    let solved_a = cache.solve(Valid::new(&a).unwrap(), &progress).unwrap();
    assert!(!solved_a.report().cached);
    // `b`'s key is `a`'s: the hit holds `a`'s design, which is not taken.
    let got = cache.solve(Valid::new(&b).unwrap(), &progress).unwrap();
    assert!(!got.report().cached);
    let fresh = Solver.solve(Valid::new(&b).unwrap(), &progress).unwrap();
    assert_eq!(got.objective(), fresh.objective());
    assert_ne!(got.objective(), solved_a.objective());
    // The fresh solve took the slot: `b` now hits, and `a` is solved afresh.
    assert!(
        cache
            .solve(Valid::new(&b).unwrap(), &progress)
            .unwrap()
            .report()
            .cached
    );
    let again = cache.solve(Valid::new(&a).unwrap(), &progress).unwrap();
    assert!(!again.report().cached);
    assert_eq!(again.objective(), solved_a.objective());
}
