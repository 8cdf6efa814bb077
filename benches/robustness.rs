//! The cost of a robustness study (run: `cargo bench --bench robustness -- [samples]`).
//!
//! A 4-design study (l1 ρ = 0.5, closed form, ZV, bang-bang) with both stiffnesses and a
//! friction uncertain, default 40 samples: simulations per second on one core (a one-thread
//! pool) and on every core (the baseline and the parallel run measured in the same run, their
//! ratio the speed-up), then how the cost grows with the samples (×2) and the simulated time
//! (3 s against 6 s). Medians of 3 runs. docs/robustness.md, README "Benchmarks".

use std::time::Instant;

use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::robustness::{RobustnessRequest, run};
use serde_json::json;

fn study(samples: usize, duration: f64) -> RobustnessRequest {
    serde_json::from_value(json!({
        "designs": [
            {"basis": "ramped_sinusoid", "method": "l1", "rho": 0.5},
            {"basis": "ramped_sinusoid", "method": "closed_form"},
            {"basis": "ramped_sinusoid", "method": "zv"},
            {"basis": "ramped_sinusoid", "method": "bang_bang"}
        ],
        "uncertainty": {
            "k5": {"distribution": "normal", "spread": 0.1},
            "k6": {"distribution": "normal", "spread": 0.1},
            "d3": {"distribution": "lognormal", "spread": 0.3}
        },
        "simulation": {"duration": duration},
        "samples": samples,
        "seed": 1
    }))
    .expect("the bench's study")
}

/// Median wall time (s) of 3 runs of `req` on `threads` threads.
fn median_s(req: &RobustnessRequest, threads: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool");
    let mut times: Vec<f64> = (0..3)
        .map(|_| {
            let start = Instant::now();
            pool.install(|| run(Valid::new(req).expect("a valid study"), &Progress::new()))
                .expect("the bench's study runs");
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[1]
}

fn main() {
    let samples: usize = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(40);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let req = study(samples, 6.0);
    let sims = ((samples + 1) * req.designs.len()) as f64;
    let one = median_s(&req, 1);
    let all = median_s(&req, cores);
    println!("robustness study: {samples} samples × 4 designs, 6 s simulated, {sims} simulations");
    println!(
        "  1 thread      : {one:.3} s, {:.1} simulations/s/core",
        sims / one
    );
    println!(
        "  {cores} threads     : {all:.3} s, {:.1} simulations/s ({:.1}/s/core), speed-up {:.2}",
        sims / all,
        sims / all / cores as f64,
        one / all
    );
    let double = median_s(&study(2 * samples, 6.0), cores);
    println!(
        "  {} samples   : {double:.3} s, {:.2} × the {samples}-sample time",
        2 * samples,
        double / all
    );
    let short = median_s(&study(samples, 3.0), cores);
    println!(
        "  3 s simulated : {short:.3} s, {:.2} × the 6 s time",
        short / all
    );
}
