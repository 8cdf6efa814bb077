//! The robot simulation's cost (run: `cargo bench --bench simulate`).
//!
//! The 6 s benchmark move (docs/method.md §4.3) with every realism effect on, median of 30 runs,
//! against a baseline measured in the same run (ideal sensors and the reduced plant); then how the
//! cost grows with the simulated time and with the RK4 step, and what the step does to a_rv.
//! Target: ≤ 20 ms median, 300× real time.

use std::hint::black_box;
use std::time::Instant;

use cmdshape::robot::{
    ControllerParams, Friction, PlantModel, RobotParams, SimulationParams, SimulationResult,
    simulate_trajectory,
};
use cmdshape::shaping::{Basis, DesignRequest, Method, MotorTrajectory, motor_trajectory};

/// Median wall time (ms) of `runs` simulations, and the last result.
fn median_ms(
    runs: usize,
    traj: &MotorTrajectory,
    robot: &RobotParams,
    controller: &ControllerParams,
    simulation: &SimulationParams,
) -> (f64, SimulationResult) {
    let mut times = Vec::with_capacity(runs);
    let mut last = None;
    for _ in 0..runs {
        let start = Instant::now();
        let result = simulate_trajectory(black_box(traj), robot, controller, simulation)
            .expect("benchmark simulation");
        times.push(start.elapsed().as_secs_f64() * 1e3);
        last = Some(result);
    }
    times.sort_by(f64::total_cmp);
    (times[runs / 2], last.expect("at least one run"))
}

fn main() {
    let mut request = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    request.rho = 0.3;
    let traj = motor_trajectory(&request).expect("benchmark design");
    let robot = RobotParams::default();
    let realistic = ControllerParams::default();
    let simulation = SimulationParams::default();

    let (full, result) = median_ms(30, &traj, &robot, &realistic, &simulation);
    let reduced = RobotParams {
        model: PlantModel::Reduced,
        ..RobotParams::default()
    };
    let (baseline, _) = median_ms(30, &traj, &reduced, &ControllerParams::ideal(), &simulation);
    println!("benchmark move (l1, rho = 0.3, T = 2 s), simulated to 6 s, 30 runs:");
    println!(
        "  every effect on, full model: median {full:.2} ms ({:.0}x real time; target <= 20 ms)",
        6e3 / full
    );
    println!(
        "  ideal sensors, reduced model: median {baseline:.2} ms; ratio {:.2}",
        full / baseline
    );
    let smoothed = RobotParams {
        friction: Friction::Smoothed,
        ..RobotParams::default()
    };
    let (smooth_ms, _) = median_ms(30, &traj, &smoothed, &realistic, &simulation);
    println!(
        "  every effect on, smoothed Coulomb sign instead of Karnopp: median {smooth_ms:.2} ms; \
         Karnopp / smoothed {:.2}",
        full / smooth_ms
    );
    println!(
        "  RK4 step {:.3e} s, {} per control period; a_rv {:.4} m/s^2",
        result.integrator.step, result.integrator.substeps, result.metrics.a_rv
    );

    println!("\ncost against simulated time (every effect on, 10 runs each):");
    println!("  duration_s  median_ms  ms_per_simulated_s");
    for duration in [3.0, 6.0, 12.0, 24.0, 48.0, 96.0] {
        let sim = SimulationParams {
            duration: Some(duration),
            ..SimulationParams::default()
        };
        let (ms, _) = median_ms(10, &traj, &robot, &realistic, &sim);
        println!("  {duration:10.0}  {ms:9.2}  {:18.3}", ms / duration);
    }

    println!(
        "\ncost against the RK4 step (6 s, every effect on, 10 runs each), and the step's \
         error: a_rv and final link-1 angle with ideal sensors, relative to the finest step \
         (with quantized encoders one flipped count changes a_rv by ~1 %, whatever the step):"
    );
    println!("  substeps  step_s     median_ms  a_rv_ideal  a_rv_error  link1_error");
    let period = 1.0 / realistic.sample_rate;
    let rows: Vec<(u32, f64, f64, f64)> = [1u32, 2, 4, 8, 16, 32]
        .iter()
        .map(|&n| {
            let sim = SimulationParams {
                step: period / f64::from(n),
                ..SimulationParams::default()
            };
            let (ms, _) = median_ms(10, &traj, &robot, &realistic, &sim);
            let (_, ideal) = median_ms(1, &traj, &robot, &ControllerParams::ideal(), &sim);
            let link1 = ideal.series.link_angle[0]
                .last()
                .copied()
                .unwrap_or(f64::NAN);
            (n, ms, ideal.metrics.a_rv, link1)
        })
        .collect();
    let (a_fine, link_fine) = rows.last().map_or((f64::NAN, f64::NAN), |r| (r.2, r.3));
    for (n, ms, a_rv, link1) in rows {
        println!(
            "  {n:8}  {:.3e}  {ms:9.2}  {a_rv:10.5}  {:10.2e}  {:11.2e}",
            period / f64::from(n),
            (a_rv - a_fine).abs() / a_fine,
            (link1 - link_fine).abs() / link_fine
        );
    }
}
