//! Design speed of the constrained fits (docs/method.md §2): the active-set QP against the plain
//! all-rows clarabel QP of the same problem, in the same run.
//!
//! 1. `l1` and `constrained_l2`, RS and versine, L = 20, N = 2000, 25 log-spaced ρ in
//!    1e-5..1e3: per ρ the median of repeated cold solves; over ρ the median and the max,
//!    and the per-ρ ratio to clarabel (median over ρ, and the smallest: the slowest ρ).
//! 2. The largest problem a request allows (L = 60, N = 20000).
//! 3. A 100-ρ `l1` sweep in 1e-5..1e3: warm starts along ρ against the clarabel cutting
//!    planes of before, same run.
//!
//! `cargo bench --bench shaping -- count rs` (or `versine`) runs only the cold active-set
//! `l1` designs of part 1, three rounds over its 25 ρ, for an instruction count under
//! `valgrind --tool=callgrind`, which does not move with the machine's load as times do;
//! `count page` runs what the page's slider asks per step instead (`POST /api/design` with
//! the page's `output`: the profile at 801 points, the spectrum in dB, the sensitivity,
//! written as JSON), two rounds over 20 ρ in 1e-4..1e3.
//!
//! `cargo bench --bench shaping -- sensitivity` times the sensitivity's kernel alone,
//! e^{−ζωT} Ĝ((ω_d + iζω)T), as the page asks it per slider step (the benchmark's two modes ×
//! ζ 0, 0.05, 0.1 × 201 ratios in 0.5..1.5), for `l1` designs at 20 ρ in 1e-4..1e3:
//! `Shape::decayed_transform` against the product e^{−ζωT} · `Shape::transform` it replaced
//! (finite only below ζωT ≈ 709), in the same run.
//!
//! Every design is `summarize` (the design's numbers without its sampled trajectory), so both
//! solvers carry the same reporting work. `constrained_l2` gets a cap that cannot bind
//! (`max_scale` 1e6), so it solves its QP at every ρ rather than returning the closed form
//! where the box is inactive. Run: `cargo bench --bench shaping`.

use std::time::Instant;

use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::shaping::{
    Basis, DesignCache, DesignRequest, Designer, Method, Modes, Output, QpSolver, Solver,
    log_space, summarize, sweep,
};

type C64 = nalgebra::Complex<f64>;

fn ms(f: impl FnOnce()) -> f64 {
    let s = Instant::now();
    f();
    s.elapsed().as_secs_f64() * 1e3
}

/// Median of `runs` timed calls, after one warm-up call (grid cache, allocator).
fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..runs).map(|_| ms(&mut f)).collect();
    median(&mut t)
}

fn median(t: &mut [f64]) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn max(t: &[f64]) -> f64 {
    t.iter().cloned().fold(0.0, f64::max)
}

fn request(basis: Basis, method: Method, solver: QpSolver) -> DesignRequest {
    let mut r = DesignRequest::benchmark(basis, method);
    r.solver = solver;
    r.cutting_planes = false; // clarabel: every box row in one QP
    if method == Method::ConstrainedL2 {
        r.max_scale = Some(1e6);
    }
    r
}

fn over_rho() {
    let rhos = log_space(1e-5, 1e3, 25);
    println!(
        "1. L = 20, N = 2000, 25 rho in 1e-5..1e3 (per rho: median of 7 active-set, 3 clarabel solves)"
    );
    println!(
        "   {:<20} {:>22} {:>22} {:>26}",
        "", "active set ms", "clarabel all rows ms", "speed-up per rho"
    );
    println!(
        "   {:<20} {:>10} {:>11} {:>10} {:>11} {:>12} {:>13}",
        "problem", "median", "max", "median", "max", "median", "min (slowest)"
    );
    for (name, basis, method) in [
        ("RS l1", Basis::RampedSinusoid, Method::L1),
        (
            "RS constrained_l2",
            Basis::RampedSinusoid,
            Method::ConstrainedL2,
        ),
        ("versine l1", Basis::Versine, Method::L1),
        ("versine constr._l2", Basis::Versine, Method::ConstrainedL2),
    ] {
        let (mut fast, mut slow, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
        for &rho in &rhos {
            let mut a = request(basis, method, QpSolver::ActiveSet);
            a.rho = rho;
            let mut c = request(basis, method, QpSolver::Clarabel);
            c.rho = rho;
            let ta = median_ms(7, || {
                summarize(&a).unwrap();
            });
            let tc = median_ms(3, || {
                summarize(&c).unwrap();
            });
            fast.push(ta);
            slow.push(tc);
            ratio.push(tc / ta);
        }
        let min_ratio = ratio.iter().cloned().fold(f64::INFINITY, f64::min);
        println!(
            "   {name:<20} {:>10.3} {:>11.3} {:>10.1} {:>11.1} {:>11.0}x {:>12.0}x",
            median(&mut fast.clone()),
            max(&fast),
            median(&mut slow.clone()),
            max(&slow),
            median(&mut ratio.clone()),
            min_ratio
        );
    }
}

fn largest() {
    println!("2. the largest request: L = 60, N = 20000 (active set: median of 3 per rho)");
    for (name, basis, method) in [
        ("RS l1", Basis::RampedSinusoid, Method::L1),
        ("versine l1", Basis::Versine, Method::L1),
        (
            "RS constrained_l2",
            Basis::RampedSinusoid,
            Method::ConstrainedL2,
        ),
    ] {
        let mut t = Vec::new();
        for rho in log_space(1e-5, 1e3, 5) {
            let mut a = request(basis, method, QpSolver::ActiveSet);
            a.harmonics = 60;
            a.grid_points = 20000;
            a.rho = rho;
            t.push(median_ms(3, || {
                summarize(&a).unwrap();
            }));
        }
        let mut c = request(basis, method, QpSolver::Clarabel);
        c.harmonics = 60;
        c.grid_points = 20000;
        let tc = ms(|| {
            summarize(&c).unwrap();
        });
        let mut a = request(basis, method, QpSolver::ActiveSet);
        a.harmonics = 60;
        a.grid_points = 20000;
        let ta = median_ms(3, || {
            summarize(&a).unwrap();
        });
        println!(
            "   {name:<18} 5 rho in 1e-5..1e3: median {:.2} ms, max {:.2} ms; at rho 0.01 {ta:.2} ms vs clarabel all rows {tc:.0} ms ({:.0}x)",
            median(&mut t.clone()),
            max(&t),
            tc / ta
        );
    }
    let mut r = request(Basis::Versine, Method::L1, QpSolver::ActiveSet);
    r.segments = 16;
    r.harmonics = 60;
    r.grid_points = 20000;
    r.modes = Modes::Shared(vec![1.0, 2.0, 3.0, 5.0, 8.0, 13.0, 21.0, 34.0]);
    let t = median_ms(3, || {
        summarize(&r).unwrap();
    });
    println!("   versine l1, 16 segments, 8 modes (issue 10, item 5): {t:.2} ms");
}

fn sweeps() {
    let rhos = log_space(1e-5, 1e3, 100);
    println!(
        "3. RS l1 sweep, 100 rho in 1e-5..1e3, on {} threads (median of 3)",
        rayon::current_num_threads()
    );
    let time = |solver: QpSolver, cutting_planes: bool| {
        let mut base = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
        base.solver = solver;
        base.cutting_planes = cutting_planes;
        median_ms(3, || {
            let pts = sweep(&base, &rhos, &Progress::new()).unwrap();
            assert!(pts.iter().all(|p| p.metrics.is_some()));
        })
    };
    let warm = time(QpSolver::ActiveSet, true);
    let before = time(QpSolver::Clarabel, true);
    println!(
        "   active set, warm along rho: {warm:.1} ms ({:.2} ms per rho); clarabel cutting planes (before): {before:.0} ms; {:.0}x",
        warm / 100.0,
        before / warm
    );
    let cache = DesignCache::new(8);
    let r = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    let hit = median_ms(50, || {
        cache.summarize(&r, &Progress::new()).unwrap();
    });
    println!("   a repeated request answered by a DesignCache: {hit:.3} ms");
}

/// The page's slider steps (module docs).
fn count_page() {
    let output: Output = serde_json::from_value(serde_json::json!({
        "profile_points": 801,
        "trajectory": false,
        "spectrum": {"series": ["omega", "magnitude_db"]},
        "sensitivity": {}
    }))
    .unwrap();
    for _ in 0..2 {
        for rho in log_space(1e-4, 1e3, 20) {
            let mut r = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
            r.rho = rho;
            let body =
                serde_json::to_vec(&Solver.design(&r, &output, &Progress::new()).unwrap()).unwrap();
            std::hint::black_box(body);
        }
    }
}

/// The sensitivity's kernel, decayed against the product it replaced (module docs).
fn sensitivity_kernel() {
    println!("sensitivity kernel: decayed_transform vs e^(-zeta w T) * transform, same run");
    println!("  basis            decayed median ms  product median ms  ratio median  ratio max");
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        let mut decayed = Vec::new();
        let mut product = Vec::new();
        let mut ratios = Vec::new();
        for rho in log_space(1e-4, 1e3, 20) {
            let mut r = DesignRequest::benchmark(basis, Method::L1);
            r.rho = rho;
            let solved = Solver
                .solve(Valid::new(&r).unwrap(), &Progress::new())
                .unwrap();
            let shape = solved.shape();
            let mut w = Vec::new();
            for mode in r.all_modes() {
                for zeta in [0.0, 0.05, 0.1] {
                    for k in 0..201 {
                        let omega = mode * (0.5 + k as f64 / 200.0);
                        let wd = omega * (1.0_f64 - zeta * zeta).sqrt();
                        w.push(C64::new(wd, zeta * omega) * r.move_time);
                    }
                }
            }
            let a = median_ms(20, || {
                let s: f64 = w.iter().map(|&w| shape.decayed_transform(w).norm()).sum();
                std::hint::black_box(s);
            });
            let b = median_ms(20, || {
                let s: f64 = w
                    .iter()
                    .map(|&w| ((-w.im).exp() * shape.transform(w)).norm())
                    .sum();
                std::hint::black_box(s);
            });
            decayed.push(a);
            product.push(b);
            ratios.push(a / b);
        }
        println!(
            "  {:15}  {:17.4}  {:17.4}  {:12.3}  {:9.3}",
            format!("{basis:?}"),
            median(&mut decayed),
            median(&mut product),
            median(&mut ratios.clone()),
            max(&ratios)
        );
    }
}

/// The cold `l1` designs of part 1 alone (module docs).
fn count(basis: Basis) {
    for _ in 0..3 {
        for rho in log_space(1e-5, 1e3, 25) {
            let mut a = request(basis, Method::L1, QpSolver::ActiveSet);
            a.rho = rho;
            summarize(&a).unwrap();
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "sensitivity") {
        sensitivity_kernel();
        return;
    }
    if let Some(k) = args.iter().position(|a| a == "count") {
        match args.get(k + 1).map(String::as_str) {
            Some("versine") => count(Basis::Versine),
            Some("rs") | None => count(Basis::RampedSinusoid),
            Some("page") => count_page(),
            Some(other) => panic!("count takes rs, versine or page, not {other}"),
        }
        return;
    }
    println!("cmdshape shaping benchmark: active-set QP vs clarabel, same run");
    over_rho();
    largest();
    sweeps();
}
