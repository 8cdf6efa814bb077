//! The active-set QP solver against clarabel (docs/method.md §2.7): the same optimum on the
//! reference and benchmark cases, feasibility and KKT optimality, infeasible caps answered as such,
//! warm starts along ρ giving the cold answers, and the design cache against fresh solves.

mod active_set;
mod cancel;

use cmdshape::progress::Progress;
use cmdshape::shaping::{
    Algorithm, Basis, DesignCache, DesignRequest, DesignResult, Designer, Method, Modes, Output,
    QpSolver, ShapingError, Solved, Solver, SolverStatus, design, log_space, summarize, sweep,
};

fn req(basis: Basis, method: Method, rho: f64) -> DesignRequest {
    let mut r = DesignRequest::benchmark(basis, method);
    r.rho = rho;
    r.sample_rate = 100.0;
    r
}

/// The verifier: clarabel with every box row in one QP.
fn clarabel(r: &DesignRequest) -> DesignResult {
    let mut c = r.clone();
    c.solver = QpSolver::Clarabel;
    c.cutting_planes = false;
    design(&c).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// The active-set design of `r` matches clarabel's and satisfies the KKT conditions.
fn assert_agrees(r: &DesignRequest, ctx: &str) -> DesignResult {
    assert_agrees_within(r, ctx, 1e-7)
}

fn assert_agrees_within(r: &DesignRequest, ctx: &str, gamma_tol: f64) -> DesignResult {
    let a = design(r).unwrap_or_else(|e| panic!("{ctx}: {e}"));
    let c = clarabel(r);
    assert_eq!(a.solver.algorithm, Algorithm::ActiveSet, "{ctx}");
    assert_eq!(c.solver.algorithm, Algorithm::Clarabel, "{ctx}");
    let (oa, oc) = (a.objective.unwrap(), c.objective.unwrap());
    assert!(rel(oa, oc) < 1e-8, "{ctx}: objective {oa} vs clarabel {oc}");
    assert!(
        rel(a.gamma, c.gamma) < gamma_tol,
        "{ctx}: Γ {} vs clarabel {}",
        a.gamma,
        c.gamma
    );
    // Optimal to clarabel's tolerance: never worse than the interior-point optimum.
    assert!(oa <= oc + 1e-9 * oc.abs(), "{ctx}: {oa} > {oc}");
    // Feasible on the grid (the box lives there), and the optimality conditions hold.
    let k = a.solver.kkt.expect("a QP reports its KKT residuals");
    assert!(k.stationarity < 1e-9, "{ctx}: {k:?}");
    assert!(k.primal_infeasibility < 1e-9, "{ctx}: {k:?}");
    assert!(k.dual_infeasibility < 1e-9, "{ctx}: {k:?}");
    assert!(k.complementarity < 1e-9, "{ctx}: {k:?}");
    a
}

fn reference_gamma(method: &str, rho: f64) -> f64 {
    let path = format!("{}/tests/data/reference_values.json", cmdshape_tests::ROOT);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).expect("reference values")).unwrap();
    v["designs_rs_L10"][method]
        .as_array()
        .unwrap()
        .iter()
        .find(|row| row["rho"].as_f64() == Some(rho))
        .expect("a reference row")["gamma"]
        .as_f64()
        .unwrap()
}

#[test]
fn agrees_with_clarabel_on_the_reference_cases() {
    // tests/data/reference_values.json: RS, L = 10, ρ = 0, 0.01 and 1 (ρ = 0 l1 is an LP, below).
    for (name, method) in [
        ("constrained_l2", Method::ConstrainedL2),
        ("l1", Method::L1),
    ] {
        for rho in [0.0, 0.01, 1.0] {
            if method == Method::L1 && rho == 0.0 {
                continue;
            }
            let mut r = req(Basis::RampedSinusoid, method, rho);
            r.harmonics = 10;
            r.max_scale = Some(1e6); // the QP even where the closed form would do
            let ctx = format!("RS L10 {name} ρ={rho}");
            // At ρ = 0 B is at its worst conditioned and clarabel's Γ is off by 2e-7; the
            // active set's agrees with the independent implementation to rounding.
            let tol = if rho == 0.0 { 1e-6 } else { 1e-7 };
            let d = assert_agrees_within(&r, &ctx, tol);
            let want = reference_gamma(name, rho);
            assert!(
                rel(d.gamma, want) < 1e-7,
                "{ctx}: Γ {} vs reference {want}",
                d.gamma
            );
        }
    }
}

#[test]
fn agrees_with_clarabel_across_rho_bases_and_methods() {
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        for method in [Method::L1, Method::ConstrainedL2] {
            for rho in [1e-5, 1e-2, 1.0, 1e3] {
                let mut r = req(basis, method, rho);
                r.max_scale = Some(1e6);
                assert_agrees(&r, &format!("{basis:?} {method:?} ρ={rho}"));
            }
        }
    }
}

#[test]
fn agrees_with_clarabel_where_the_caps_bind() {
    // A peak-acceleration cap and a window cap, each tight enough to bind.
    let free = design(&req(Basis::RampedSinusoid, Method::L1, 0.01)).unwrap();
    let mut r = req(Basis::RampedSinusoid, Method::L1, 0.01);
    r.max_scale = Some(0.9 * free.scale);
    let capped = design(&r).unwrap();
    assert!(rel(capped.scale, 0.9 * free.scale) < 1e-9, "the cap binds");
    assert_agrees(&r, "max_scale");
    let mut r = req(Basis::Versine, Method::ConstrainedL2, 1e-3);
    let free = design(&r).unwrap();
    let eps = 0.5 * free.window_magnitude.iter().cloned().fold(0.0, f64::max);
    r.max_window_magnitude = Some(eps);
    assert_agrees(&r, "max_window_magnitude");
}

#[test]
fn the_rho_zero_l1_lp_goes_to_clarabel() {
    let d = design(&req(Basis::RampedSinusoid, Method::L1, 0.0)).unwrap();
    assert_eq!(d.solver.algorithm, Algorithm::Clarabel);
    assert!(d.solver.kkt.unwrap().stationarity < 1e-8);
}

#[test]
fn infeasible_caps_are_answered_exactly() {
    // G ≥ 1 for every profile with |f*| ≤ 1, with equality for the bang-bang alone, which no
    // finite sum of harmonics is: G ≤ 1 cannot hold (so max_scale's range starts above 1),
    // nor G ≤ 1.001 with 20 harmonics.
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        for method in [Method::L1, Method::ConstrainedL2] {
            let mut r = req(basis, method, 0.01);
            r.max_scale = Some(1.0);
            match design(&r) {
                Err(ShapingError::Field(e)) => assert_eq!(e.field(), "max_scale"),
                other => panic!("{basis:?} {method:?}: max_scale 1 is out of range, got {other:?}"),
            }
            r.max_scale = Some(1.001);
            match design(&r) {
                Err(ShapingError::Infeasible { reason }) => {
                    assert!(reason.contains("max_scale"), "{reason}");
                    assert!(reason.contains("box"), "{reason}");
                }
                other => panic!("{basis:?} {method:?}: expected infeasible, got {other:?}"),
            }
        }
    }
    // A tiny window cap together with the scale cap.
    let mut r = req(Basis::RampedSinusoid, Method::L1, 0.01);
    r.max_scale = Some(1.001);
    r.max_window_magnitude = Some(1e-4);
    assert!(matches!(design(&r), Err(ShapingError::Infeasible { .. })));
}

#[test]
fn warm_starts_along_rho_give_the_cold_answers() {
    for (basis, method) in [
        (Basis::RampedSinusoid, Method::L1),
        (Basis::Versine, Method::L1),
        (Basis::RampedSinusoid, Method::ConstrainedL2),
    ] {
        let base = req(basis, method, 0.01);
        let rhos = log_space(1e-5, 1e3, 12);
        // One thread: one block, so every point after the first starts warm.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let pts = pool.install(|| sweep(&base, &rhos, &Progress::new()).unwrap());
        let (mut warm, mut cold) = (0, 0);
        for pt in &pts {
            let mut r = base.clone();
            r.rho = pt.rho;
            let fresh = summarize(&r).unwrap();
            let m = pt.metrics.as_ref().unwrap();
            let ctx = format!("{basis:?} {method:?} ρ={}", pt.rho);
            let (ow, oc) = (m.objective.unwrap(), fresh.objective.unwrap());
            assert!(rel(ow, oc) < 1e-10, "{ctx}: warm {ow} vs cold {oc}");
            assert!(rel(m.gamma, fresh.gamma) < 1e-8, "{ctx}");
            warm += m.solver.iterations;
            cold += fresh.solver.iterations;
        }
        assert!(
            warm < cold,
            "{basis:?} {method:?}: warm {warm} vs cold {cold} iterations"
        );
    }
}

#[test]
fn the_largest_versine_l1_request_solves() {
    // Issue 10, item 5: failed with "box still violated after 40 rounds" under cutting planes.
    let mut r = req(Basis::Versine, Method::L1, 0.01);
    r.segments = 16;
    r.harmonics = 60;
    r.grid_points = 20000;
    r.modes = Modes::Shared(vec![1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 21.0, 34.0]);
    let d = design(&r).unwrap();
    assert_eq!(d.solver.status, SolverStatus::Solved);
    let k = d.solver.kkt.unwrap();
    assert!(
        k.stationarity < 1e-9 && k.primal_infeasibility < 1e-9,
        "{k:?}"
    );
    // Γ 1.720 with every box row in one clarabel QP (issue 10).
    assert!((d.gamma - 1.720).abs() < 5e-4, "Γ {}", d.gamma);
}

/// Whether the cache answers `r`'s design from an entry.
fn cached(cache: &DesignCache<impl Designer>, r: &DesignRequest) -> bool {
    let d = cache.design(r, &Output::default(), &Progress::new());
    d.unwrap().solver.cached
}

#[test]
fn a_cached_design_is_marked_and_equals_a_fresh_solve() {
    let cache = DesignCache::new(4);
    let r = req(Basis::RampedSinusoid, Method::L1, 0.0321);
    let first = cache
        .design(&r, &Output::default(), &Progress::new())
        .unwrap();
    assert!(!first.solver.cached);
    let hit = cache
        .design(&r, &Output::default(), &Progress::new())
        .unwrap();
    assert!(hit.solver.cached);
    let fresh = design(&r).unwrap();
    assert!(!fresh.solver.cached);
    assert_eq!(hit.coefficients, fresh.coefficients);
    assert_eq!(hit.objective, fresh.objective);
    assert_eq!(hit.gamma, fresh.gamma);
    assert_eq!(hit.solver.iterations, fresh.solver.iterations);
    // The spectrum and the sensitivity through the cache are those of a fresh design.
    let s = cmdshape::shaping::SpectrumRequest {
        design: Some(r.clone()),
        ..serde_json::from_str::<cmdshape::shaping::SpectrumRequest>("{}").unwrap()
    };
    assert_eq!(
        cache.spectrum(&s, &Progress::new()).unwrap(),
        cmdshape::shaping::spectrum(&s).unwrap()
    );
    // A request that differs only in its sampling rate shares the solve.
    let mut r2 = r.clone();
    r2.sample_rate = 500.0;
    assert!(cached(&cache, &r2));
}

/// A designer that counts the solves it is asked for, over the plain solver.
#[derive(Default)]
struct Counting(std::sync::atomic::AtomicUsize);

impl Designer for Counting {
    fn solve(
        &self,
        req: cmdshape::limits::Valid<&DesignRequest>,
        progress: &Progress,
    ) -> Result<Solved, ShapingError> {
        self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Solver.solve(req, progress)
    }
}

/// The cache is a decorator of any designer: every operation of one design (its report,
/// spectrum, sensitivity, trajectories and sweep metrics) asks the wrapped designer once, and
/// each answers as the plain solver's.
#[test]
fn the_cache_asks_the_designer_it_wraps_once_per_design() {
    let cache = DesignCache::wrapping(Counting::default(), 4);
    let solves = || cache_inner_count(&cache);
    let r = req(Basis::Versine, Method::L1, 0.05);
    let p = Progress::new();
    let d = cache.design(&r, &Output::default(), &p).unwrap();
    assert_eq!(solves(), 1);
    let s: cmdshape::shaping::SpectrumRequest =
        serde_json::from_value(serde_json::json!({"design": r})).unwrap();
    assert_eq!(
        cache.spectrum(&s, &p).unwrap(),
        cmdshape::shaping::spectrum(&s).unwrap()
    );
    let k: cmdshape::shaping::SensitivityRequest =
        serde_json::from_value(serde_json::json!({"design": r})).unwrap();
    assert_eq!(
        cache.sensitivity(&k, &p).unwrap(),
        cmdshape::shaping::sensitivity(&k).unwrap()
    );
    assert_eq!(
        cache.trajectory(&r, &p).unwrap(),
        cmdshape::shaping::motor_trajectory(&r).unwrap()
    );
    let m = cache.summarize(&r, &p).unwrap();
    assert!(m.solver.cached);
    assert_eq!(m.gamma, summarize(&r).unwrap().gamma);
    assert_eq!(m.objective, d.objective);
    assert_eq!(solves(), 1, "every operation after the first is a hit");
    let mut other = r.clone();
    other.rho = 0.5;
    assert!(!cache.summarize(&other, &p).unwrap().solver.cached);
    assert_eq!(solves(), 2);
}

fn cache_inner_count(cache: &DesignCache<Counting>) -> usize {
    cache.inner().0.load(std::sync::atomic::Ordering::Relaxed)
}

#[test]
fn the_cache_keeps_its_capacity_and_evicts_the_least_recently_used() {
    let cache = DesignCache::new(2);
    let [a, b, c] = [0.01, 0.02, 0.03].map(|rho| req(Basis::RampedSinusoid, Method::L1, rho));
    assert!(!cached(&cache, &a));
    assert!(!cached(&cache, &b));
    // Using `a` makes `b` the least recently used: `c` takes its place.
    assert!(cached(&cache, &a));
    assert!(!cached(&cache, &c));
    assert!(cached(&cache, &a));
    assert!(cached(&cache, &c));
    // `b` was evicted: solved afresh (evicting `a`, now the least recently used).
    assert!(!cached(&cache, &b));
    assert!(cached(&cache, &c));
    assert!(!cached(&cache, &a));
    // A capacity of zero holds one design.
    let one = DesignCache::new(0);
    assert!(!cached(&one, &a));
    assert!(cached(&one, &a));
    assert!(!cached(&one, &b));
    assert!(!cached(&one, &a));
}

#[test]
fn rho_past_its_ceiling_is_refused_up_front_and_at_it_solves() {
    use cmdshape::limits::{FieldError, OutOfRange};
    use cmdshape::shaping::limits::RHO_MAX;
    // Past 1e6 no fit is usable (docs/method.md §2.2): refused, naming the field and the
    // range, for every fit, both bases and both solvers, in a design and in a sweep.
    assert_eq!(RHO_MAX, 1e6);
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        for method in [Method::ClosedForm, Method::ConstrainedL2, Method::L1] {
            for solver in [QpSolver::ActiveSet, QpSolver::Clarabel] {
                for rho in [RHO_MAX * (1.0 + 1e-12), 1e7, 1e9] {
                    let mut r = req(basis, method, rho);
                    r.solver = solver;
                    match design(&r) {
                        Err(ShapingError::Field(FieldError::OutOfRange(OutOfRange {
                            field,
                            expected,
                            ..
                        }))) => {
                            assert_eq!(field, "rho");
                            assert!(
                                expected.starts_with("a number in [0, 1000000]"),
                                "{expected}"
                            );
                        }
                        other => panic!(
                            "{basis:?} {method:?} {solver:?} ρ={rho}: {:?}",
                            other.map(|d| d.gamma)
                        ),
                    }
                }
            }
        }
    }
    // At the ceiling the fits solve, and the active set agrees with clarabel.
    let r = req(Basis::Versine, Method::L1, RHO_MAX);
    let a = design(&r).unwrap();
    let c = clarabel(&r);
    assert!(rel(a.objective.unwrap(), c.objective.unwrap()) < 1e-8);
    for method in [Method::ClosedForm, Method::ConstrainedL2] {
        for basis in [Basis::RampedSinusoid, Basis::Versine] {
            let d = design(&req(basis, method, RHO_MAX)).unwrap();
            assert!(d.gamma.is_finite() && d.gamma > 0.0, "{basis:?} {method:?}");
        }
    }
    // A sweep refuses a ρ past the ceiling up front, naming its index; under it, it solves.
    let base = req(Basis::Versine, Method::L1, 1.0);
    match sweep(&base, &[1.0, 1e9], &Progress::new()) {
        Err(ShapingError::Field(FieldError::OutOfRange(OutOfRange { field, .. }))) => {
            assert_eq!(field, "rho[1]")
        }
        other => panic!("{:?}", other.map(|p| p.len())),
    }
    let points = sweep(&base, &[1.0, RHO_MAX], &Progress::new()).unwrap();
    assert!(points.iter().all(|p| p.metrics.is_some()));
}
