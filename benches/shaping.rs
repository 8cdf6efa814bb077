//! Design speed on the benchmark problem (RS, L = 20, N = 2000): each method at ρ = 0.01,
//! the plain all-rows QP as the baseline, and a 100-point ρ sweep of `l1`.
//! Run: `cargo bench --bench shaping`. Reports medians over repeated runs.

use std::time::Instant;

use cmdshape::shaping::{
    Basis, DesignRequest, Method, SweepProgress, design, log_space, summarize, sweep,
};

/// Median of `runs` timed calls of `f(k)`, after one warm-up call (grid cache, allocator).
fn median_ms(runs: usize, mut f: impl FnMut(usize)) -> f64 {
    f(runs);
    let mut t: Vec<f64> = (0..runs)
        .map(|k| {
            let s = Instant::now();
            f(k);
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn base(basis: Basis, method: Method) -> DesignRequest {
    let mut r = DesignRequest::benchmark(basis, method);
    r.rho = 0.01;
    r
}

/// The request of run k: ρ moved in its 12th digit, so the design cache cannot answer and
/// every run solves.
fn fresh(req: &DesignRequest, k: usize) -> DesignRequest {
    let mut r = req.clone();
    r.rho *= 1.0 + 1e-12 * (k + 1) as f64;
    r
}

fn main() {
    println!("cmdshape shaping benchmark: L = 20, N = 2000, rho = 0.01 (medians of repeated runs)");
    let mut full = base(Basis::RampedSinusoid, Method::L1);
    full.cutting_planes = false;
    let baseline = median_ms(5, |k| {
        summarize(&fresh(&full, k)).unwrap();
    });
    println!("  method            design only   with 2 kHz trajectory");
    for (name, basis, method, runs) in [
        (
            "RS closed_form",
            Basis::RampedSinusoid,
            Method::ClosedForm,
            200,
        ),
        (
            "RS constrained_l2",
            Basis::RampedSinusoid,
            Method::ConstrainedL2,
            50,
        ),
        ("RS l1", Basis::RampedSinusoid, Method::L1, 50),
        ("versine l1", Basis::Versine, Method::L1, 50),
    ] {
        let req = base(basis, method);
        let ms = median_ms(runs, |k| {
            summarize(&fresh(&req, k)).unwrap();
        });
        let with_trajectory = median_ms(runs, |k| {
            design(&fresh(&req, k + runs + 1)).unwrap();
        });
        println!(
            "  {name:<17} {ms:>8.3} ms   {with_trajectory:>8.3} ms   ({:.1}x faster than the all-rows l1 QP)",
            baseline / ms
        );
    }
    println!(
        "  {:<17} {baseline:>8.3} ms   (baseline: every box row in one clarabel QP)",
        "RS l1 all rows"
    );
    let req = base(Basis::RampedSinusoid, Method::L1);
    let cached = median_ms(50, |_| {
        design(&req).unwrap();
    });
    println!("  RS l1, a repeated request (the design cache answers): {cached:.3} ms");
    let rhos = log_space(1e-5, 1e2, 100);
    let req = base(Basis::RampedSinusoid, Method::L1);
    let run_sweep = |_| {
        let p = SweepProgress::default();
        let pts = sweep(&req, &rhos, &p).unwrap();
        assert!(pts.iter().all(|p| p.metrics.is_some()));
    };
    let total = median_ms(5, run_sweep);
    println!(
        "  RS l1 sweep, 100 rho in 1e-5..1e2: {total:.1} ms, {:.2} ms per rho, on {} threads",
        total / 100.0,
        rayon::current_num_threads()
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let serial = one.install(|| median_ms(3, run_sweep));
    println!(
        "  the same sweep on 1 thread: {serial:.1} ms ({:.2} ms per rho)",
        serial / 100.0
    );
}
