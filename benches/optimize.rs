//! The optimiser's figures (docs/optimize.md, docs/validation.md §8):
//! `cargo bench --bench optimize` (`OPTIMIZE_ITERATIONS` sets max_iterations, default 25;
//! `OPTIMIZE_RUNS` the timed runs of the nominal optimisation, default 3).
//! Prints the nominal optimisation's time (median of the runs) and history, the result
//! re-simulated from its `request`, then a table: a_rv of the `l1` start, the closed form,
//! ZV, the nominal optimum and the robust optimum (mean over the nominal and the four
//! perturbed robots) on the nominal robot and on each perturbed one.

use std::time::Instant;

use cmdshape::limits::Valid;
use cmdshape::optimize::{OptimizeRequest, OptimizeResult, Robust, optimize};
use cmdshape::progress::Progress;
use cmdshape::robot::{RobotParams, SimulationRequest, simulate};
use cmdshape::shaping::{Basis, DesignRequest, Method};
use serde_json::{Map, Value, json};

/// The perturbed robots: name, partial robot section.
fn perturbed() -> Vec<(&'static str, Map<String, Value>)> {
    let n = RobotParams::default();
    let section = |v: Value| v.as_object().cloned().expect("an object");
    vec![
        (
            "k x0.9",
            section(json!({"k5": n.k5 * 0.9, "k6": n.k6 * 0.9})),
        ),
        (
            "k x1.1",
            section(json!({"k5": n.k5 * 1.1, "k6": n.k6 * 1.1})),
        ),
        ("p1 x1.1", section(json!({"p1": n.p1 * 1.1}))),
        (
            "friction x1.3",
            section(
                json!({"d1": n.d1 * 1.3, "d2": n.d2 * 1.3, "d3": n.d3 * 1.3, "d4": n.d4 * 1.3}),
            ),
        ),
    ]
}

/// a_rv of `design` on the robot `section` merges over the default.
fn a_rv(design: &DesignRequest, section: &Map<String, Value>) -> f64 {
    let mut robot = serde_json::to_value(RobotParams::default()).expect("serialises");
    for (k, v) in section {
        robot[k] = v.clone();
    }
    simulate(&SimulationRequest {
        robot: serde_json::from_value(robot).expect("a robot"),
        ..SimulationRequest::from_design(design.clone())
    })
    .expect("simulates")
    .metrics
    .a_rv
}

fn run(req: &OptimizeRequest) -> (f64, OptimizeResult) {
    let t = Instant::now();
    let req = Valid::new(req).expect("a valid request");
    let r = optimize(req, &Progress::new()).expect("the request optimises");
    (t.elapsed().as_secs_f64(), r)
}

fn main() {
    let env = |name: &str, default: usize| {
        std::env::var(name)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(default)
    };
    let (iterations, runs) = (
        env("OPTIMIZE_ITERATIONS", 25),
        env("OPTIMIZE_RUNS", 3).max(1),
    );
    let req = OptimizeRequest {
        max_iterations: iterations,
        ..OptimizeRequest::default()
    };
    let mut times = Vec::new();
    let mut nominal = None;
    for _ in 0..runs {
        let (t, r) = run(&req);
        times.push(t);
        nominal = Some(r);
    }
    let r = nominal.expect("at least one run");
    times.sort_by(f64::total_cmp);
    println!(
        "nominal optimisation: median {:.1} s wall over {runs} runs (min {:.1}, max {:.1}), {} simulations, {} iterations, {} steps taken, stop {:?}",
        times[times.len() / 2],
        times[0],
        times[times.len() - 1],
        r.simulations,
        r.iterations,
        r.accepted_steps,
        r.stop
    );
    println!("history {:?}", r.history);
    println!(
        "peak factor {:.6} (cap {:.6}); delta_xy start {:.3e} m, result {:.3e} m",
        r.peak_scale, r.peak_scale_cap, r.start_metrics.delta_xy, r.metrics.delta_xy
    );
    let again = simulate(&SimulationRequest::from_design(r.request.clone())).expect("simulates");
    println!(
        "re-simulated from request: a_rv {:.6} (result {:.6})",
        again.metrics.a_rv, r.metrics.a_rv
    );

    let perturbed = perturbed();
    let mut robots = vec![Map::new()];
    robots.extend(perturbed.iter().map(|(_, s)| s.clone()));
    let robust_req = OptimizeRequest {
        robust: Some(Robust { robots }),
        ..req.clone()
    };
    let (robust_time, robust) = run(&robust_req);
    println!(
        "robust optimisation (nominal + 4 perturbed): {robust_time:.1} s wall, {} simulations, {} iterations, stop {:?}",
        robust.simulations, robust.iterations, robust.stop
    );

    let rows = [
        ("l1 rho 0.5 (start)", req.design.clone()),
        (
            "closed form",
            DesignRequest::benchmark(Basis::RampedSinusoid, Method::ClosedForm),
        ),
        (
            "ZV",
            DesignRequest::benchmark(Basis::RampedSinusoid, Method::Zv),
        ),
        ("optimised, nominal", r.request.clone()),
        ("optimised, robust", robust.request.clone()),
    ];
    print!("| command | nominal |");
    for (name, _) in &perturbed {
        print!(" {name} |");
    }
    println!(" mean of the 4 perturbed |");
    for (name, design) in &rows {
        let nominal = a_rv(design, &Map::new());
        let values: Vec<f64> = perturbed.iter().map(|(_, s)| a_rv(design, s)).collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        print!("| {name} | {nominal:.4} |");
        for v in &values {
            print!(" {v:.4} |");
        }
        println!(" {mean:.4} |");
    }
}
