//! The robot (docs/method.md §4): energy, modes against the independent reference, the closed
//! loop's free oscillation, tracking (eq. 2.34), the benchmark move, and bad parameters.

mod belt_ratio;
mod limits;
mod model;
mod segment_modes;
mod sensors;

use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::robot::{
    AccelerationSignal, ControllerModel, ControllerParams, Friction, Plant, PlantModel, RobotError,
    RobotParams, SimulationParams, SimulationRequest, SimulationResult, State, StickSlip,
    VelocityEstimate, end_effector_position, link_modes, mode_table, move_modes, segment_mid_times,
    simulate, simulate_trajectory_with, simulate_with,
};
use cmdshape::shaping::{Basis, DesignRequest, Method, MotorTrajectory};

/// The benchmark bang-bang by hand (docs/method.md §4.3): both motors 0 → `d` rad in `t_move` s,
/// sampled at `rate` Hz, exact at the samples.
fn bang_bang(d: f64, t_move: f64, rate: f64) -> MotorTrajectory {
    let n = (t_move * rate).round() as usize;
    let a = 4.0 * d / (t_move * t_move);
    let mut traj = MotorTrajectory {
        t: Vec::new(),
        acceleration: vec![Vec::new(), Vec::new()],
        velocity: vec![Vec::new(), Vec::new()],
        position: vec![Vec::new(), Vec::new()],
    };
    for k in 0..=n {
        let t = k as f64 / rate;
        let (acc, vel, pos) = if t < t_move / 2.0 {
            (a, a * t, 0.5 * a * t * t)
        } else {
            let s = t_move - t;
            (-a, a * s, d - 0.5 * a * s * s)
        };
        traj.t.push(t);
        for m in 0..2 {
            traj.acceleration[m].push(acc);
            traj.velocity[m].push(vel);
            traj.position[m].push(pos);
        }
    }
    traj
}

/// A trajectory that rests at `position` (motor rad) from t = 0 to `end`.
fn hold(position: [f64; 2], end: f64) -> MotorTrajectory {
    MotorTrajectory {
        t: vec![0.0, end],
        acceleration: vec![vec![0.0; 2]; 2],
        velocity: vec![vec![0.0; 2]; 2],
        position: position.iter().map(|&p| vec![p; 2]).collect(),
    }
}

fn frictionless(damped: bool) -> RobotParams {
    let mut robot = RobotParams::default();
    if !damped {
        robot.c1 = 0.0;
        robot.c2 = 0.0;
        robot.c3 = 0.0;
        robot.c4 = 0.0;
        robot.c5 = 0.0;
        robot.c6 = 0.0;
        robot.d1 = 0.0;
        robot.d2 = 0.0;
        robot.d3 = 0.0;
        robot.d4 = 0.0;
    }
    robot
}

/// A large, fast, coupled motion: Coriolis terms and both springs at work.
const MOVING: State = [0.2, 0.5, 1.0, 2.5, 1.5, -2.0, 8.0, -10.0];

/// Largest |E(t) − E(0)| / E(0) over 5 s of free motion at step `h`.
fn energy_drift(plant: &Plant, h: f64) -> f64 {
    let mut x = MOVING;
    let mut stick_slip = StickSlip::new(&x);
    let e0 = plant.energy(&x);
    let steps = (5.0 / h).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        plant.rk4_step(&mut x, &mut stick_slip, [0.0, 0.0], h);
        worst = worst.max((plant.energy(&x) - e0).abs() / e0);
    }
    worst
}

/// RK4 has global error O(h⁴); on an oscillation its energy error per step is (hω)⁶/72, so
/// the drift over a fixed time scales as h⁵: halving the step must cut it 16× to 64× (checked
/// at 10 and 5 ms, where the drift, ~1e-9..1e-8, is far above roundoff; measured 32×). At the
/// default step (2.5e-4 s, 20× finer: ≥ 20⁴ = 1.6e5× less) only roundoff is left: below
/// 1e-10 of the energy over 5 s (measured ~1e-13).
#[test]
fn energy_is_conserved_without_friction_damping_and_torque() {
    for model in [PlantModel::Full, PlantModel::Reduced] {
        let robot = RobotParams {
            model,
            ..frictionless(false)
        };
        let plant = Plant::new(Valid::new(&robot).unwrap());
        let coarse = energy_drift(&plant, 1e-2);
        let fine = energy_drift(&plant, 5e-3);
        let ratio = coarse / fine;
        assert!(
            (16.0..64.0).contains(&ratio),
            "{model:?}: drift {coarse:e} at 10 ms, {fine:e} at 5 ms: ratio {ratio}, not 2^4..2^6"
        );
        assert!(
            fine > 1e-11,
            "{model:?}: drift {fine:e} at 5 ms is roundoff, no test"
        );
        let default = energy_drift(&plant, SimulationParams::default().step);
        assert!(
            default < 1e-10,
            "{model:?}: drift {default:e} at the default step"
        );
    }
}

/// Viscous damping and Coulomb friction (Karnopp: a stop only removes kinetic energy) only take energy out: at every step,
/// E never rises by more than roundoff, and 5 s remove a good part of it.
#[test]
fn energy_never_increases_with_damping_and_friction() {
    let plant = Plant::new(Valid::new(&frictionless(true)).unwrap());
    let h = SimulationParams::default().step;
    let mut x = MOVING;
    let mut stick_slip = StickSlip::new(&x);
    let e0 = plant.energy(&x);
    let mut previous = e0;
    for k in 0..(5.0 / h) as usize {
        plant.rk4_step(&mut x, &mut stick_slip, [0.0, 0.0], h);
        let e = plant.energy(&x);
        assert!(
            e <= previous + 1e-12 * e0,
            "energy rose from {previous} to {e} at step {k}"
        );
        previous = e;
    }
    assert!(previous < 0.5 * e0, "only {previous} of {e0} J dissipated");
}

fn reference() -> serde_json::Value {
    let path = format!("{}/tests/data/reference_values.json", cmdshape_tests::ROOT);
    serde_json::from_str(&std::fs::read_to_string(path).expect("reference values")).unwrap()
}

/// The link modes against the independent implementation (Kp = 2500, Kv = 100).
#[test]
fn mode_table_matches_reference_values() {
    let reference = reference();
    let table = reference["natural_frequencies"]["table"]
        .as_array()
        .unwrap();
    let controller = ControllerParams::default();
    assert_eq!(reference["natural_frequencies"]["Kp"], controller.kp[0]);
    assert_eq!(reference["natural_frequencies"]["Kv"], controller.kv[0]);
    for row in table {
        let theta2 = row["theta2"].as_f64().unwrap();
        let modes = link_modes(&RobotParams::default(), &controller, theta2).unwrap();
        let want = |key: &str| row[key].as_f64().unwrap();
        for (got, key) in [
            (modes.damped[0], "w1"),
            (modes.damped[1], "w2"),
            (modes.undamped[0], "w1_abs"),
            (modes.undamped[1], "w2_abs"),
            (modes.damping_ratio[0], "zeta1"),
            (modes.damping_ratio[1], "zeta2"),
        ] {
            let rel = (got - want(key)).abs() / want(key);
            assert!(
                rel < 1e-6,
                "{key} at theta2 = {theta2}: {got} vs {}",
                want(key)
            );
        }
    }
}

/// Thesis Fig. 2.4 and docs/method.md §4.2: ω1 rises from 3.63 to 5.01 rad/s over [0, π]; ω2 falls
/// from 16.73 to its minimum near θ2 ≈ 2.6, then rises a little to 12.08 at π.
#[test]
fn mode_table_has_the_shape_of_fig_2_4() {
    let theta2: Vec<f64> = (0..=180)
        .map(|i| std::f64::consts::PI * i as f64 / 180.0)
        .collect();
    let table = mode_table(
        &RobotParams::default(),
        &ControllerParams::default(),
        &theta2,
    )
    .unwrap();
    let w1: Vec<f64> = table.iter().map(|m| m.damped[0]).collect();
    let w2: Vec<f64> = table.iter().map(|m| m.damped[1]).collect();
    assert!(w1.windows(2).all(|w| w[1] >= w[0]), "omega1 not rising");
    assert!((w1[0] - 3.629).abs() < 1e-3 && (w1[180] - 5.014).abs() < 1e-3);
    assert!((w2[0] - 16.726).abs() < 1e-3 && (w2[180] - 12.081).abs() < 1e-3);
    let (i_min, w2_min) =
        w2.iter().enumerate().fold(
            (0, f64::INFINITY),
            |b, (i, &w)| if w < b.1 { (i, w) } else { b },
        );
    assert!(
        (2.4..2.8).contains(&theta2[i_min]),
        "omega2 is lowest at {}",
        theta2[i_min]
    );
    assert!(w2_min < w2[180] && w2[180] - w2_min < 0.1);
    // The spot values of docs/method.md §4.2.
    for (q, a, b) in [(0.6, 3.712, 15.750), (1.2, 3.958, 13.918)] {
        let m = link_modes(&RobotParams::default(), &ControllerParams::default(), q).unwrap();
        assert!((m.damped[0] - a).abs() < 2e-3 && (m.damped[1] - b).abs() < 2e-3);
    }
}

/// The modes of a planned move follow its configuration: on the benchmark move θ2 goes
/// 0 → 1.2, so ω1 rises and ω2 falls from one segment mid-time to the next.
#[test]
fn move_modes_follow_the_configuration() {
    let traj = bang_bang(6.0, 2.0, 2000.0);
    let times = segment_mid_times(2.0, 4);
    assert_eq!(times, vec![0.25, 0.75, 1.25, 1.75]);
    let modes = move_modes(
        &RobotParams::default(),
        &ControllerParams::default(),
        &traj,
        &times,
    )
    .unwrap();
    for (m, &t) in modes.iter().zip(&times) {
        let direct = link_modes(
            &RobotParams::default(),
            &ControllerParams::default(),
            m.modes.theta2,
        )
        .unwrap();
        assert_eq!(m.time, t);
        assert_eq!(m.modes, direct);
    }
    // θ2 at 0.25 s: (½ · 6 · 0.25²) / 5.
    assert!((modes[0].modes.theta2 - 0.0375).abs() < 1e-12);
    assert!(modes.windows(2).all(|w| {
        w[1].modes.damped[0] > w[0].modes.damped[0] && w[1].modes.damped[1] < w[0].modes.damped[1]
    }));
}

/// The DTFT magnitude of `x` (sampled every `dt`) at angular frequency `w`.
fn dtft(x: &[f64], dt: f64, w: f64) -> f64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let (s, c) = (w * k as f64 * dt).sin_cos();
        re += v * c;
        im -= v * s;
    }
    re.hypot(im)
}

/// The frequency of the largest spectral peak of `x` in [lo, hi] rad/s: a scan on a grid,
/// then golden-section refinement of the peak.
fn spectral_peak(x: &[f64], dt: f64, lo: f64, hi: f64) -> f64 {
    let n = 400;
    let grid: Vec<f64> = (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect();
    let best = (0..=n)
        .max_by(|&a, &b| dtft(x, dt, grid[a]).total_cmp(&dtft(x, dt, grid[b])))
        .unwrap();
    let (mut a, mut b) = (grid[best.saturating_sub(1)], grid[(best + 1).min(n)]);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    while b - a > 1e-7 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if dtft(x, dt, c) > dtft(x, dt, d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// The closed loop's free oscillation: the robot (Coulomb friction off, as the
/// linearisation drops it) holds θ2 = 1.2 under the sampled controller with ideal sensors;
/// starting with the motors 0.05 rad off their set points kicks both link modes. The
/// spectral peaks of the link angles after the motor transient lie within 1 % of the
/// eigenvalues' damped frequencies (the peak of a damped mode sits at √(ω_d² − σ²), 0.15 %
/// below ω_d for mode 2).
#[test]
fn free_oscillation_matches_eigenvalue_frequencies() {
    let robot = RobotParams {
        d1: 0.0,
        d2: 0.0,
        d3: 0.0,
        d4: 0.0,
        ..RobotParams::default()
    };
    let controller = ControllerParams::ideal();
    let request = SimulationRequest {
        trajectory: Some(hold([6.0, 6.0], 0.5)),
        robot: robot.clone(),
        controller: controller.clone(),
        simulation: SimulationParams {
            duration: Some(40.0),
            initial_motor_position: Some([6.05, 5.95]),
            ..SimulationParams::default()
        },
        ..SimulationRequest::default()
    };
    let result = simulate(&request).unwrap();
    let s = &result.series;
    let dt = s.t[1] - s.t[0];
    let start = s.t.iter().position(|&t| t >= 1.0).unwrap();
    let detrend = |x: &[f64]| -> Vec<f64> {
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        x.iter().map(|v| v - mean).collect()
    };
    let link1 = detrend(&s.link_angle[0][start..]);
    let link2 = detrend(&s.link_angle[1][start..]);
    let modes = link_modes(&robot, &controller, 1.2).unwrap();
    let found = [
        spectral_peak(&link1, dt, 1.0, 8.0),
        spectral_peak(&link2, dt, 8.0, 30.0),
    ];
    for (i, (found, expected)) in found.iter().zip(modes.damped).enumerate() {
        let rel = (found - expected).abs() / expected;
        assert!(
            rel < 0.01,
            "mode {}: spectrum {found} rad/s, eigenvalue {expected} rad/s ({:.3} %)",
            i + 1,
            rel * 100.0
        );
    }
}

fn ideal_reduced(trajectory: MotorTrajectory, simulation: SimulationParams) -> SimulationResult {
    simulate(&SimulationRequest {
        trajectory: Some(trajectory),
        robot: RobotParams {
            model: PlantModel::Reduced,
            ..RobotParams::default()
        },
        controller: ControllerParams::ideal(),
        simulation,
        ..SimulationRequest::default()
    })
    .unwrap()
}

/// Eq. 2.34 from an initial error: with ideal sensors and the model exact (the reduced plant,
/// whose M3 the controller cancels exactly), e = θ_d − θ_M obeys ë + Kv ė + Kp e = 0:
/// with Kv² = 4 Kp, e(t) = e0 (1 + 50 t) e^(−50 t). The 2 kHz zero-order hold is the only
/// departure: within 1 % of e0 over the transient.
#[test]
fn tracking_error_obeys_eq_2_34() {
    let e0 = [-0.02, 0.03];
    let result = ideal_reduced(
        hold([0.0, 0.0], 0.5),
        SimulationParams {
            duration: Some(0.6),
            decimation: 1,
            initial_motor_position: Some([-e0[0], -e0[1]]),
            ..SimulationParams::default()
        },
    );
    let s = &result.series;
    let mut worst: f64 = 0.0;
    for (k, &t) in s.t.iter().enumerate() {
        for (m, e0) in e0.iter().enumerate() {
            let e = s.motor_desired[m][k] - s.motor_actual[m][k];
            let expected = e0 * (1.0 + 50.0 * t) * (-50.0 * t).exp();
            worst = worst.max((e - expected).abs() / e0.abs());
        }
    }
    assert!(worst < 0.01, "eq. 2.34 off by {:.3} % of e0", worst * 100.0);
}

/// Starting on the trajectory, the error stays ≈ 0 all along the benchmark bang-bang
/// (ideal sensors, exact model, smoothed friction that the controller cancels exactly):
/// below 1e-4 rad on a 6 rad move, the hold's lag. With Karnopp friction the controller's
/// sgn(θ̇) = 0 cannot cancel static friction at rest: a motor sticks until its servo torque
/// m Kp e exceeds d, so the error stays within that dead zone d / (m Kp) (2.0e-3 rad on
/// motor 1, 6.2e-3 on motor 2).
#[test]
fn tracking_error_stays_near_zero_on_the_benchmark() {
    let mut request = SimulationRequest {
        trajectory: Some(bang_bang(6.0, 2.0, 2000.0)),
        robot: RobotParams {
            model: PlantModel::Reduced,
            friction: Friction::Smoothed,
            ..RobotParams::default()
        },
        controller: ControllerParams::ideal(),
        ..SimulationRequest::default()
    };
    let result = simulate(&request).unwrap();
    let m = &result.metrics;
    for motor in 0..2 {
        assert!(
            m.tracking_error_max[motor] < 1e-4,
            "motor {motor}: {}",
            m.tracking_error_max[motor]
        );
    }
    request.robot.friction = Friction::Karnopp;
    let karnopp = simulate(&request).unwrap().metrics;
    let (robot, kp) = (&request.robot, request.controller.kp);
    let zone = [
        robot.d3 / (robot.m33() * kp[0]),
        robot.d4 / (robot.m44() * kp[1]),
    ];
    for (motor, (e, zone)) in karnopp.tracking_error_max.iter().zip(zone).enumerate() {
        assert!(*e < 1.05 * zone, "motor {motor}: {e} vs dead zone {zone}");
    }
    // With every realism effect on (and the full plant) tracking is within 0.02 rad.
    let realistic = simulate(&SimulationRequest::from_trajectory(bang_bang(
        6.0, 2.0, 2000.0,
    )))
    .unwrap();
    for motor in 0..2 {
        let e = realistic.metrics.tracking_error_max[motor];
        assert!(
            e < 0.02 && e > m.tracking_error_max[motor],
            "motor {motor}: {e}"
        );
    }
}

fn design(method: Method, rho: f64) -> SimulationResult {
    let mut request = DesignRequest::benchmark(Basis::RampedSinusoid, method);
    request.rho = rho;
    let result = simulate(&SimulationRequest::from_design(request)).unwrap();
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let s = &result.series;
    assert!(finite(&s.t) && finite(&s.end_effector_acceleration));
    for m in 0..2 {
        assert!(finite(&s.motor_actual[m]) && finite(&s.motor_torque[m]));
        assert!(finite(&s.link_angle[m]) && finite(&s.link_acceleration[m]));
    }
    assert_eq!(s.t.len(), 1201);
    result
}

/// The thesis' qualitative result on the benchmark move (θ1, θ2: 0 → 1.2 rad in 2 s,
/// simulated to 6 s, every realism effect on): the unshaped bang-bang leaves several times
/// the residual a_rv and Δ of the l1 ramped sinusoid at ρ = 0.3, and settles later. Measured
/// (Karnopp friction, zero-phase accelerometer bandwidth): a_rv 2.54 vs 0.243 m/s² (10×),
/// Δxy 0.180 vs 0.0092 m (20×); t_s ≥ 4 s (not settled in the run) vs 0.60 s.
#[test]
fn shaped_l1_beats_the_bang_bang_on_the_benchmark() {
    let bb = design(Method::BangBang, 0.0).metrics;
    let l1 = design(Method::L1, 0.3).metrics;
    let a_rv = bb.a_rv / l1.a_rv;
    let delta = bb.delta_xy / l1.delta_xy;
    let link = bb.link_deviation[0] / l1.link_deviation[0];
    assert!(a_rv > 8.0, "a_rv {} vs {}: {a_rv}x", bb.a_rv, l1.a_rv);
    assert!(
        delta > 10.0,
        "delta {} vs {}: {delta}x",
        bb.delta_xy,
        l1.delta_xy
    );
    assert!(link > 10.0, "link deviation {link}x");
    assert!(
        !bb.settled || bb.settling_time > 3.9,
        "bang-bang settled at {}",
        bb.settling_time
    );
    assert!(
        l1.settled && l1.settling_time < 1.0,
        "l1 settled at {}",
        l1.settling_time
    );
    assert_eq!(l1.saturated_time, [0.0, 0.0]);
}

/// Every realism effect and controller variant can be switched, and each one shows in the
/// direction its physics says, by a margin (measured on the l1 ρ = 0.3 benchmark, all else
/// on): exact encoder counts end the chatter at rest (floor 4.6e-3 m/s² → ~0); an
/// unfiltered velocity difference multiplies the torque peaks (3–4.5×); exact velocities cut
/// motor 1's rms tracking error (0.22×); the DAC puts the torques on its code grid; a
/// controller without (or with a wrong) friction model tracks motor 2 worse (1.3×, 1.2×);
/// saturation clips a robot with weak motors; and with ideal sensors the residual |a| at rest
/// falls far below its floor with quantized encoders.
#[test]
fn each_realism_effect_is_switchable() {
    let mut l1 = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    l1.rho = 0.3;
    let run = |change: fn(&mut SimulationRequest)| {
        let mut request = SimulationRequest::from_design(l1.clone());
        change(&mut request);
        simulate(&request).unwrap()
    };
    let all_on = run(|_| {});
    let floor = |r: &SimulationResult| {
        let a = &r.series.end_effector_acceleration;
        a[a.len() - 200..].iter().copied().fold(0.0, f64::max)
    };
    let rms = |r: &SimulationResult| r.metrics.tracking_error_rms;
    // Exact encoders and velocities: nothing keeps the motors chattering once the robot is
    // at rest. (Exact counts alone are not enough: the filtered velocity's lag in the
    // controller's Coulomb compensation d sgn(θ̇) can make motor 2 hunt about its target,
    // breaking away every ~0.15 s, docs/validation.md §2.)
    let exact_counts = run(|r| {
        r.controller.quantization = false;
        r.controller.velocity = VelocityEstimate::Exact;
    });
    assert!(
        floor(&exact_counts) < 0.01 * floor(&all_on),
        "floor {} vs {}",
        floor(&exact_counts),
        floor(&all_on)
    );
    // An unfiltered backward difference of quantized counts is noise: the torque peaks grow.
    let difference = run(|r| r.controller.velocity = VelocityEstimate::Difference);
    for m in 0..2 {
        assert!(
            difference.metrics.peak_torque[m] > 2.0 * all_on.metrics.peak_torque[m],
            "motor {m}: {:?} vs {:?}",
            difference.metrics.peak_torque,
            all_on.metrics.peak_torque
        );
    }
    // Exact velocities: the filter's lag no longer costs motor 1 its tracking.
    let exact_velocity = run(|r| r.controller.velocity = VelocityEstimate::Exact);
    assert!(
        rms(&exact_velocity)[0] < 0.5 * rms(&all_on)[0],
        "{:?} vs {:?}",
        rms(&exact_velocity),
        rms(&all_on)
    );
    // The DAC puts every applied torque on its grid of ±limit / 2^(bits−1) steps.
    let off_grid = |r: &SimulationResult| {
        let limit = RobotParams::default().torque_limit;
        let levels = 2f64.powi(ControllerParams::default().dac_bits as i32 - 1);
        (0..2)
            .map(|m| {
                let codes = r.metrics.peak_torque[m] / (limit[m] / levels);
                (codes - codes.round()).abs()
            })
            .fold(0.0, f64::max)
    };
    let no_dac = run(|r| r.controller.dac = false);
    assert!(off_grid(&all_on) < 1e-6, "{}", off_grid(&all_on));
    assert!(off_grid(&no_dac) > 1e-3, "{}", off_grid(&no_dac));
    // A controller that does not model (or mis-models) the friction tracks motor 2 worse.
    let no_coulomb = run(|r| r.controller.model = ControllerModel::NoCoulomb);
    let mismatch = run(|r| r.controller.model = ControllerModel::Mismatch);
    for (model, r) in [("no_coulomb", no_coulomb), ("mismatch", mismatch)] {
        assert!(
            rms(&r)[1] > 1.1 * rms(&all_on)[1],
            "{model}: {:?} vs {:?}",
            rms(&r),
            rms(&all_on)
        );
    }
    let weak = run(|r| r.robot.torque_limit = [0.1, 0.1]);
    let unclipped = run(|r| {
        r.robot.torque_limit = [0.1, 0.1];
        r.controller.saturation = false;
    });
    assert!(weak.metrics.peak_torque.iter().all(|&t| t <= 0.1));
    assert!(weak.metrics.saturated_time.iter().all(|&t| t > 0.0));
    assert!(unclipped.metrics.peak_torque.iter().all(|&t| t > 0.1));
    let ideal = run(|r| r.controller = ControllerParams::ideal());
    assert!(
        floor(&ideal) < 0.1 * floor(&all_on),
        "{} vs {}",
        floor(&ideal),
        floor(&all_on)
    );
}

/// A request mutated by `change` must fail on `field`, and `check` must refuse it with the
/// very error `simulate` gives.
fn rejects(base: &SimulationRequest, change: impl Fn(&mut SimulationRequest), field: &str) {
    let mut request = base.clone();
    change(&mut request);
    match simulate(&request) {
        Err(e) => {
            assert_eq!(e.field(), Some(field), "{e}");
            assert_eq!(request.check(), Err(e), "check() and simulate() disagree");
        }
        Ok(_) => panic!("accepted a bad {field}"),
    }
}

#[test]
fn bad_parameters_are_clear_errors() {
    type Change = fn(&mut SimulationRequest);
    let cases: Vec<(Change, &str)> = vec![
        (|r| r.robot.p1 = -0.1, "robot.p1"),
        (|r| r.robot.j3 = f64::NAN, "robot.j3"),
        (|r| r.robot.j6 = 0.0, "robot.j6"),
        (|r| r.robot.c2 = f64::INFINITY, "robot.c2"),
        (|r| r.robot.d4 = -0.01, "robot.d4"),
        (|r| r.robot.p3 = 0.06, "robot.p3"),
        (|r| r.robot.torque_limit[1] = 0.0, "robot.torque_limit[1]"),
        (
            |r| {
                r.robot.friction = Friction::Smoothed;
                r.robot.coulomb_velocity_scale = 1e-5;
            },
            "simulation.step",
        ),
        (|r| r.controller.sample_rate = 0.0, "controller.sample_rate"),
        (|r| r.controller.sample_rate = 1e9, "controller.sample_rate"),
        (|r| r.controller.kp[0] = -1.0, "controller.kp[0]"),
        (
            |r| r.controller.filter_cutoff_hz = 1500.0,
            "controller.filter_cutoff_hz",
        ),
        (
            |r| r.controller.encoder_counts = 0,
            "controller.encoder_counts",
        ),
        (
            |r| r.simulation.duration = Some(1000.0),
            "simulation.duration",
        ),
        (|r| r.simulation.duration = Some(1.5), "simulation.duration"),
        (
            |r| r.simulation.duration = Some(f64::NAN),
            "simulation.duration",
        ),
        // Past the table's 1 s (a step past the control period is one step a period).
        (|r| r.simulation.step = 2.0, "simulation.step"),
        (|r| r.simulation.decimation = 0, "simulation.decimation"),
        (
            |r| r.simulation.settling_tolerance = 0.0,
            "simulation.settling_tolerance",
        ),
        (
            |r| r.simulation.accelerometer_bandwidth_hz = Some(5000.0),
            "simulation.accelerometer_bandwidth_hz",
        ),
        (
            |r| {
                r.trajectory.as_mut().unwrap().velocity[1]
                    .pop()
                    .map(drop)
                    .unwrap()
            },
            "trajectory.velocity[1]",
        ),
        (
            |r| r.trajectory.as_mut().unwrap().position.truncate(1),
            "trajectory.position",
        ),
        (
            |r| r.trajectory.as_mut().unwrap().t[7] = 0.0,
            "trajectory.t[7]",
        ),
        (
            |r| r.trajectory.as_mut().unwrap().acceleration[0][9] = f64::NAN,
            "trajectory.acceleration[0][9]",
        ),
        (|r| r.trajectory = None, "design"),
        (
            |r| r.design = Some(DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1)),
            "design",
        ),
        (
            |r| {
                r.trajectory = None;
                let mut d = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
                d.rho = -1.0;
                r.design = Some(d);
            },
            "design.rho",
        ),
        (
            |r| {
                r.trajectory = None;
                let mut d = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
                d.gear_ratio = 4.0;
                r.design = Some(d);
            },
            "design.gear_ratio",
        ),
    ];
    let base = SimulationRequest::from_trajectory(bang_bang(6.0, 2.0, 2000.0));
    for (change, field) in cases {
        rejects(&base, change, field);
    }
    let e = link_modes(
        &RobotParams::default(),
        &ControllerParams::default(),
        f64::NAN,
    )
    .unwrap_err();
    assert_eq!(e.field(), Some("theta2"));
}

/// Without `simulation.duration` a move is simulated to its end + 4 s: the benchmark's 6 s
/// (the very run a given 6 s makes), and 11 s for a 7 s move.
#[test]
fn an_absent_duration_is_the_moves_end_and_four_seconds() {
    let base = SimulationRequest::from_design(DesignRequest::benchmark(
        Basis::RampedSinusoid,
        Method::ClosedForm,
    ));
    assert_eq!(base.simulation.duration, None);
    let absent = simulate(&base).unwrap();
    let mut six = base.clone();
    six.simulation.duration = Some(6.0);
    let six = simulate(&six).unwrap();
    assert_eq!(absent.integrator.duration, 6.0);
    assert_eq!(absent.metrics, six.metrics);
    assert_eq!(absent.series, six.series);
    let mut long = base.clone();
    long.design.as_mut().unwrap().move_time = 7.0;
    let r = simulate(&long).unwrap();
    assert_eq!(r.command_end, 7.0);
    assert_eq!(r.integrator.periods, 22_000);
    assert!(
        (r.integrator.duration - 11.0).abs() < 1e-12,
        "{}",
        r.integrator.duration
    );
    assert!((r.series.t.last().unwrap() - 11.0).abs() < 1e-9);
}

/// `check` refuses exactly what `simulate` refuses, before designing: on a design request,
/// the checks that need the move and the controller together (the move ends at
/// `move_time`), and it accepts what `simulate` accepts.
#[test]
fn check_rejects_what_simulate_rejects_for_a_design() {
    type Change = fn(&mut SimulationRequest);
    let cases: Vec<(Change, &str)> = vec![
        // The benchmark move lasts 2 s.
        (|r| r.simulation.duration = Some(2.0), "simulation.duration"),
        (|r| r.simulation.duration = Some(1.0), "simulation.duration"),
        (
            |r| {
                r.design.as_mut().unwrap().move_time = 7.0;
                r.simulation.duration = Some(6.0);
            },
            "simulation.duration",
        ),
        (|r| r.simulation.step = 2.0, "simulation.step"),
        (
            |r| {
                r.simulation.duration = Some(120.0);
                r.simulation.step = 1e-6;
            },
            "simulation.step",
        ),
        (
            |r| {
                r.robot.friction = Friction::Smoothed;
                r.robot.coulomb_velocity_scale = 1e-5;
            },
            "simulation.step",
        ),
        (
            |r| {
                r.simulation.duration = Some(120.0);
                r.simulation.decimation = 1;
            },
            "simulation.decimation",
        ),
        (
            |r| r.simulation.accelerometer_bandwidth_hz = Some(1000.0),
            "simulation.accelerometer_bandwidth_hz",
        ),
        (|r| r.robot.p1 = -0.1, "robot.p1"),
        (|r| r.controller.kp[1] = f64::NAN, "controller.kp[1]"),
        (
            |r| r.design.as_mut().unwrap().displacement = vec![1.2],
            "design.displacement",
        ),
        (
            |r| r.design.as_mut().unwrap().gear_ratio = 4.0,
            "design.gear_ratio",
        ),
        (
            |r| r.design.as_mut().unwrap().harmonics = 0,
            "design.harmonics",
        ),
    ];
    let base =
        SimulationRequest::from_design(DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1));
    for (change, field) in cases {
        rejects(&base, change, field);
    }
    // What it accepts, simulate runs; a move that ends just before the simulated time too.
    assert_eq!(base.check(), Ok(()));
    assert!(simulate(&base).is_ok());
    let mut just = base.clone();
    just.simulation.duration = Some(2.0 + 1e-3);
    assert_eq!(just.check(), Ok(()));
    assert!(simulate(&just).is_ok());
    let posted = SimulationRequest::from_trajectory(bang_bang(6.0, 2.0, 2000.0));
    assert_eq!(posted.check(), Ok(()));
}

/// A simulation counts its control periods into its progress, all of them done at the end,
/// and the result is the one `simulate` gives.
#[test]
fn progress_counts_every_period() {
    let request = SimulationRequest::from_trajectory(bang_bang(6.0, 2.0, 2000.0));
    let progress = Progress::new();
    let result = simulate_with(&request, &progress).unwrap();
    assert_eq!(progress.total(), result.integrator.periods);
    assert_eq!(progress.done(), progress.total());
    assert_eq!(progress.fraction(), 1.0);
    let plain = simulate(&request).unwrap();
    assert_eq!(result.metrics, plain.metrics);
    assert_eq!(result.series, plain.series);
}

/// A cancelled progress stops a long simulation short of its end: a `Cancelled` error at the
/// simulated time of the periods done, no result, and the progress where it stopped.
#[test]
fn a_cancel_stops_a_long_simulation_early() {
    let simulation = SimulationParams {
        duration: Some(120.0),
        ..SimulationParams::default()
    };
    let progress = Progress::new();
    progress.cancel();
    let r = simulate_trajectory_with(
        &hold([0.5, -0.5], 1.0),
        &RobotParams::default(),
        &ControllerParams::default(),
        &simulation,
        &progress,
    );
    let period = 1.0 / ControllerParams::default().sample_rate;
    match r {
        Err(RobotError::Cancelled { time_s }) => {
            assert!(time_s > 0.0 && time_s < 120.0, "{time_s}");
            assert!(progress.done() < progress.total(), "{progress:?}");
            assert!(
                (time_s - progress.done() as f64 * period).abs() < 1e-9,
                "{time_s} vs {progress:?}"
            );
        }
        other => panic!("expected a cancellation, got {other:?}"),
    }
}

/// Unknown fields and wrong types are serde errors that name them.
#[test]
fn request_json_is_strict_and_defaulted() {
    let parsed: SimulationRequest = serde_json::from_str(
        r#"{"trajectory": {"t": [0, 1], "acceleration": [[0, 0], [0, 0]],
            "velocity": [[0, 0], [0, 0]], "position": [[0, 0], [0, 0]]},
            "controller": {"model": "mismatch"}, "simulation": {"duration": 2}}"#,
    )
    .unwrap();
    assert_eq!(parsed.robot, RobotParams::default());
    assert_eq!(parsed.simulation.step, SimulationParams::default().step);
    let e = serde_json::from_str::<SimulationRequest>(r#"{"robot": {"p7": 1}}"#).unwrap_err();
    assert!(e.to_string().contains("p7"), "{e}");
    let e = serde_json::from_str::<SimulationRequest>(r#"{"controller": {"model": "perfect"}}"#)
        .unwrap_err();
    assert!(e.to_string().contains("perfect"), "{e}");
}

/// Gains the 2 kHz loop cannot hold make the integration leave the physical range: an
/// error that says so, never a NaN in a result.
#[test]
fn divergence_is_an_error() {
    let mut request = SimulationRequest::from_trajectory(bang_bang(6.0, 2.0, 2000.0));
    request.controller = ControllerParams {
        kp: [1e8, 1e8],
        kv: [1e4, 1e4],
        ..ControllerParams::ideal()
    };
    match simulate(&request) {
        Err(RobotError::Diverged { time_s, .. }) => assert!(time_s > 0.0 && time_s < 6.0),
        other => panic!("expected a divergence error, got {other:?}"),
    }
}

/// The benchmark designs of issue 11: bang-bang, `l1` ρ = 0.3 and 1, `closed_form` ρ = 1.5
/// (ramped sinusoid), and the versine `closed_form` ρ = 1.
fn benchmark_designs() -> Vec<(&'static str, DesignRequest)> {
    let at = |basis, method, rho| {
        let mut d = DesignRequest::benchmark(basis, method);
        d.rho = rho;
        d
    };
    vec![
        (
            "bang_bang",
            at(Basis::RampedSinusoid, Method::BangBang, 0.0),
        ),
        ("l1 rho 0.3", at(Basis::RampedSinusoid, Method::L1, 0.3)),
        ("l1 rho 1", at(Basis::RampedSinusoid, Method::L1, 1.0)),
        (
            "closed_form rho 1.5",
            at(Basis::RampedSinusoid, Method::ClosedForm, 1.5),
        ),
        (
            "versine closed_form rho 1",
            at(Basis::Versine, Method::ClosedForm, 1.0),
        ),
    ]
}

/// Issues 11 and 23: the accelerometer model must not carry in-move motion into the residual
/// window, nor ring where p̈ steps. With ideal sensors otherwise, switching only the
/// accelerometer model on or off changes a_rv of every benchmark design, and of `l1` at the
/// default ρ = 0.5 and at ρ = 10, by ≤ 5 % (a causal 20 Hz filter read 0.497 against
/// 0.194 m/s² for `l1` ρ = 1; one filter across the links' final stop read `l1` ρ = 0.5
/// 6.7 % high), and moves the settling time by no more than the smoothing's resolution.
/// Measured: docs/validation.md §1.
#[test]
fn accelerometer_model_does_not_change_the_residual() {
    let mut designs = benchmark_designs();
    for rho in [0.5, 10.0] {
        let mut d = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
        d.rho = rho;
        designs.push((
            if rho == 0.5 {
                "l1 rho 0.5"
            } else {
                "l1 rho 10"
            },
            d,
        ));
    }
    for (name, design) in designs {
        let run = |bandwidth: Option<f64>| {
            let mut request = SimulationRequest::from_design(design.clone());
            request.controller = ControllerParams::ideal();
            request.simulation.accelerometer_bandwidth_hz = bandwidth;
            simulate(&request).unwrap().metrics
        };
        let on = run(Some(20.0));
        let off = run(None);
        assert_eq!(on.acceleration_signal, AccelerationSignal::ZeroPhaseLowPass);
        assert_eq!(on.acceleration_bandwidth_hz, Some(20.0));
        assert_eq!(off.acceleration_signal, AccelerationSignal::Exact);
        assert_eq!(off.acceleration_bandwidth_hz, None);
        let change = (on.a_rv - off.a_rv).abs() / off.a_rv;
        println!(
            "{name}: a_rv {:.4} (20 Hz, zero phase) vs {:.4} (exact): {:.2} %; t_s {:.4} vs {:.4}",
            on.a_rv,
            off.a_rv,
            change * 100.0,
            on.settling_time,
            off.settling_time
        );
        assert!(change <= 0.05, "{name}: a_rv {} vs {}", on.a_rv, off.a_rv);
        // No lag: t_s may move only by the smoothing's resolution, half a period of the
        // cut-off (a causal filter delays every crossing by its ≈ 21 ms group delay).
        assert!(
            (on.settling_time - off.settling_time).abs() <= 0.5 / 20.0,
            "{name}: t_s {} with the accelerometer model, {} without",
            on.settling_time,
            off.settling_time
        );
    }
}

/// A residual window of two samples (the simulation one control period past the command)
/// is measured, not a panic: a stretch too short for the zero-phase filter's end fit is read
/// as it is, so the accelerometer model changes nothing there.
#[test]
fn a_two_sample_residual_window_is_measured() {
    let design = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    let run = |bandwidth: Option<f64>| {
        let mut request = SimulationRequest::from_design(design.clone());
        request.simulation.duration = Some(design.move_time + 1.0 / request.controller.sample_rate);
        request.simulation.decimation = 1;
        request.simulation.accelerometer_bandwidth_hz = bandwidth;
        simulate(&request).unwrap()
    };
    let (on, off) = (run(Some(20.0)), run(None));
    let window = on.series.t.iter().filter(|&&t| t >= on.command_end - 1e-9);
    assert_eq!(window.count(), 2);
    assert!(on.metrics.a_rv.is_finite() && on.metrics.a_rv > 0.0);
    assert_eq!(on.metrics.a_rv, off.metrics.a_rv);
    assert_eq!(on.metrics.settling_time, off.metrics.settling_time);
}

/// Each metric against an estimate made independently from the returned time series (every
/// control sample kept, ideal sensors): a_rv from p̈ by the second difference of the end
/// point's position (not the kinematics the simulation uses); Δxy, the link deviations and
/// t_s recomputed from the series; and the measured |a| the series returns is what a_rv,
/// t_s and `settled` read.
#[test]
fn metrics_agree_with_independent_estimates() {
    let mut design = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    design.rho = 0.3;
    let mut request = SimulationRequest::from_design(design);
    request.controller = ControllerParams::ideal();
    request.simulation.decimation = 1;
    let r = simulate(&request).unwrap();
    let s = &r.series;
    let m = &r.metrics;
    let h = s.t[1] - s.t[0];
    let start = s.t.iter().position(|&t| t >= r.command_end - 1e-9).unwrap();
    let link = request.robot.link_length;
    let point = |k: usize| end_effector_position(link, [s.link_angle[0][k], s.link_angle[1][k]]);
    let target = end_effector_position(link, r.target_link_angle);
    let span = |v: &[f64]| {
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        hi - lo
    };

    // p̈ by central second differences of p(t): O(h²), independent of the kinematics.
    let numeric: Vec<f64> = (start.max(1)..s.t.len() - 1)
        .map(|k| {
            let (a, b, c) = (point(k - 1), point(k), point(k + 1));
            let ax = (a[0] - 2.0 * b[0] + c[0]) / (h * h);
            let ay = (a[1] - 2.0 * b[1] + c[1]) / (h * h);
            ax.hypot(ay)
        })
        .collect();
    let exact_rv = span(&s.end_effector_acceleration_exact[start..]);
    assert!(
        (span(&numeric) - exact_rv).abs() < 0.01 * exact_rv,
        "a_rv from differences {} vs {exact_rv}",
        span(&numeric)
    );
    // The metric reads the measured series, which is within 5 % of the exact one here.
    let measured = &s.end_effector_acceleration[start..];
    assert!((span(measured) - m.a_rv).abs() < 1e-12);
    assert!((m.a_rv - exact_rv).abs() < 0.05 * exact_rv);

    let delta = (start..s.t.len())
        .map(|k| {
            let p = point(k);
            (p[0] - target[0]).hypot(p[1] - target[1])
        })
        .fold(0.0, f64::max);
    assert!(
        (delta - m.delta_xy).abs() < 1e-12,
        "{delta} vs {}",
        m.delta_xy
    );
    for i in 0..2 {
        let dev = s.link_angle[i][start..]
            .iter()
            .map(|a| (a - r.target_link_angle[i]).abs())
            .fold(0.0, f64::max);
        assert!((dev - m.link_deviation[i]).abs() < 1e-12);
    }
    let last_above = measured
        .iter()
        .rposition(|&a| a > m.settling_tolerance)
        .unwrap();
    assert!((s.t[start + last_above] - r.command_end - m.settling_time).abs() < 1e-9);
    assert!(m.settled && last_above + 1 < measured.len());
    let peak = s
        .end_effector_acceleration
        .iter()
        .copied()
        .fold(0.0, f64::max);
    assert!((peak - m.peak_end_effector_acceleration).abs() < 1e-12);
}

/// One benchmark simulation with every realism effect on, or with ideal sensors (and the
/// exact p̈), at RK4 step `step` and the friction model of `robot`.
fn run_benchmark(
    design: &DesignRequest,
    robot: &RobotParams,
    ideal: bool,
    step: f64,
) -> SimulationResult {
    let mut request = SimulationRequest::from_design(design.clone());
    request.robot = robot.clone();
    request.simulation.step = step;
    if ideal {
        request.controller = ControllerParams::ideal();
        request.simulation.accelerometer_bandwidth_hz = None;
    }
    simulate(&request).unwrap()
}

/// The largest end-point distance from its position at the end of the run, over the residual
/// window (m): the reference's `excursion_from_end` (values.json).
fn excursion_from_end(r: &SimulationResult, link_length: [f64; 2]) -> f64 {
    let s = &r.series;
    let n = s.t.len() - 1;
    let at =
        |k: usize| end_effector_position(link_length, [s.link_angle[0][k], s.link_angle[1][k]]);
    let end = at(n);
    (0..=n)
        .filter(|&k| s.t[k] >= r.command_end - 1e-9)
        .map(|k| {
            let p = at(k);
            (p[0] - end[0]).hypot(p[1] - end[1])
        })
        .fold(0.0, f64::max)
}

/// Issue 11 §2, issue 23: Karnopp's stick–slip model has no smoothing constant, and its
/// answer has converged in the RK4 step: halving the step (2 → 4 per control period) moves
/// a_rv and Δxy of every benchmark design by ≤ 1 % with ideal sensors, and Δxy by ≤ 1 % with
/// every effect on. With every effect on a_rv is only held to ≤ 6 %: the quantized loop is
/// chaotic at the level of one encoder count (a different step flips a count somewhere and
/// the chatter after it differs), measured up to 5.0 % (`l1` ρ = 1). Prints the table of
/// docs/validation.md: Karnopp at three steps beside the smoothed sign at
/// v_s = 0.01 … 0.000625 rad/s (RK4 steps as the reference's) and the independent robot's
/// values (values.json, ideal sensors, exact p̈).
#[test]
fn friction_model_converges() {
    let karnopp = RobotParams::default();
    let reference = reference();
    let cases = reference["simulation_friction_convergence"]["cases"].clone();
    for (name, design) in benchmark_designs() {
        let mut row = Vec::new();
        for ideal in [false, true] {
            let coarse = run_benchmark(&design, &karnopp, ideal, 2.5e-4);
            let fine = run_benchmark(&design, &karnopp, ideal, 1.25e-4);
            let finer = run_benchmark(&design, &karnopp, ideal, 6.25e-5);
            let (a, d) = (&coarse.metrics, &fine.metrics);
            let da = (a.a_rv - d.a_rv).abs() / d.a_rv;
            let dd = (a.delta_xy - d.delta_xy).abs() / d.delta_xy;
            let sensors = if ideal {
                "ideal, exact p''"
            } else {
                "every effect on"
            };
            println!(
                "{name} ({sensors}), Karnopp: a_rv {:.4} / {:.4} / {:.4} m/s^2, delta_xy {:.5} / {:.5} / {:.5} m at 2 / 4 / 8 RK4 steps a period: {:.2} % and {:.2} %",
                a.a_rv,
                d.a_rv,
                finer.metrics.a_rv,
                a.delta_xy,
                d.delta_xy,
                finer.metrics.delta_xy,
                da * 100.0,
                dd * 100.0
            );
            assert!(
                da <= if ideal { 0.01 } else { 0.06 },
                "{name} ({sensors}): a_rv {} vs {}",
                a.a_rv,
                d.a_rv
            );
            assert!(
                dd <= 0.01,
                "{name} ({sensors}): delta_xy {} vs {}",
                a.delta_xy,
                d.delta_xy
            );
            if ideal {
                row.push((
                    fine.metrics.a_rv,
                    excursion_from_end(&fine, karnopp.link_length),
                ));
            }
        }
        let key = match name {
            "bang_bang" => "bangbang",
            "l1 rho 0.3" => "rs_L20_l1_rho0.3",
            "closed_form rho 1.5" => "rs_L20_closed_form_rho1.5",
            _ => continue,
        };
        for (v_s, step) in [(0.01, 1e-4), (0.0025, 1e-4), (0.000625, 2.5e-5)] {
            let smoothed = RobotParams {
                friction: Friction::Smoothed,
                coulomb_velocity_scale: v_s,
                ..RobotParams::default()
            };
            let r = run_benchmark(&design, &smoothed, true, step);
            let e = excursion_from_end(&r, karnopp.link_length);
            let theirs = cases[key]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| (c["eps"].as_f64().unwrap() - v_s).abs() < 1e-12)
                .unwrap();
            println!(
                "{name} (ideal), smoothed v_s {v_s}: a_rv {:.4} excursion {:.5}; reference (tanh) a_rv {:.4} excursion {:.5}",
                r.metrics.a_rv,
                e,
                theirs["a_rv"].as_f64().unwrap(),
                theirs["excursion_from_end"].as_f64().unwrap()
            );
        }
        println!(
            "{name} (ideal), Karnopp: a_rv {:.4} excursion {:.5}",
            row[0].0, row[0].1
        );
    }
}

/// A simulated sweep (issue 11 §6) designs each point once and simulates that design: its
/// metrics are those of a simulation of the same design requested alone (to the solver's
/// tolerance), for a fitted method
/// at every ρ and for a comparator (designed and simulated once, repeated at every ρ); every
/// unit of work (a design and a simulation per point) is counted.
#[test]
fn a_simulated_sweep_simulates_each_design_it_made() {
    use cmdshape::study::{SweepRequest, Target, run};
    let request: SweepRequest = serde_json::from_value(serde_json::json!({
        "design": { "basis": "ramped_sinusoid", "method": "l1" },
        "rho_min": 0.1, "rho_max": 1.0, "points": 3,
        "methods": ["l1", "bang_bang"],
        "simulate": true,
        "target": { "kind": "least_residual_vibration" },
    }))
    .unwrap();
    let progress = Progress::new();
    let result = run(Valid::new(&request).unwrap(), &progress).unwrap();
    assert_eq!(progress.fraction(), 1.0);
    for m in &result.methods {
        let sim = m.simulated.as_ref().unwrap();
        for (k, &rho) in result.rho.iter().enumerate() {
            let mut design = request.design.clone();
            design.method = m.method;
            design.rho = rho;
            let alone = simulate(&SimulationRequest::from_design(design))
                .unwrap()
                .metrics;
            // The sweep warm-starts each ρ from its neighbour: the same optimum to the
            // solver's tolerance.
            let close = |a: Option<f64>, b: f64| (a.unwrap() - b).abs() <= 1e-6 * b.abs();
            assert!(
                close(sim.a_rv[k], alone.a_rv),
                "{:?} at rho {rho}",
                m.method
            );
            assert!(close(sim.delta_xy[k], alone.delta_xy));
            assert!(close(sim.settling_time[k], alone.settling_time));
        }
    }
    let best = result.best.unwrap();
    assert_eq!(best.method, Method::L1);
    assert!(matches!(
        result.target,
        Some(Target::LeastResidualVibration)
    ));
}

/// The L1 design of the benchmark whose Γ is `gamma` (thesis Table 4.2 lists its L1 designs
/// by a ρ whose scale cannot be reproduced, docs/method.md §3.1): bisection on log ρ, Γ rising with
/// ρ.
fn l1_at_gamma(gamma: f64, modes: &[f64]) -> DesignRequest {
    let mut d = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    d.modes = cmdshape::shaping::Modes::Shared(modes.to_vec());
    let at = |rho: f64| {
        let mut r = d.clone();
        r.rho = rho;
        cmdshape::shaping::summarize(&r).unwrap().gamma
    };
    let (mut lo, mut hi) = (1e-4_f64.ln(), 1e3_f64.ln());
    assert!(at(lo.exp()) < gamma && at(hi.exp()) > gamma);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if at(mid.exp()) < gamma {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    d.rho = (0.5 * (lo + hi)).exp();
    d
}

/// |A(ω)| / ω of a design's unit-move command (rad per rad moved): the residual amplitude of
/// an undamped mode at ω (docs/method.md §5), by a trapezoid transform of the sampled motor-1
/// acceleration (per radian of motor displacement).
fn linear_residual(design: &DesignRequest, omega: f64) -> f64 {
    let traj = cmdshape::shaping::motor_trajectory(design).unwrap();
    let a = &traj.acceleration[0];
    let d = traj.position[0][traj.t.len() - 1] - traj.position[0][0];
    let (mut re, mut im) = (0.0, 0.0);
    for k in 0..traj.t.len() - 1 {
        let h = traj.t[k + 1] - traj.t[k];
        for (t, v) in [(traj.t[k], a[k]), (traj.t[k + 1], a[k + 1])] {
            re += 0.5 * h * v * (omega * t).cos();
            im -= 0.5 * h * v * (omega * t).sin();
        }
    }
    re.hypot(im) / d / omega
}

/// Where `got` is not the figure docs/validation.md prints as `printed` (`0.211`, `1.21e-2`):
/// farther than half a unit of its last printed digit, so the docs' tables cannot drift from
/// the code.
fn not_as_printed(what: &str, got: f64, printed: &str) -> Option<String> {
    let (mantissa, exponent) = printed.split_once('e').unwrap_or((printed, "0"));
    let decimals = mantissa.split_once('.').map_or(0, |(_, f)| f.len()) as i32;
    let exponent: i32 = exponent.parse().unwrap();
    let half = 0.5 * 10f64.powi(exponent - decimals);
    let want: f64 = printed.parse().unwrap();
    ((got - want).abs() > half * (1.0 + 1e-9))
        .then(|| format!("{what}: simulated {got}, docs/validation.md prints {printed}"))
}

/// docs/validation.md: the thesis' experiments (Table 4.2, §4.4; Fig. 4.3) simulated with the
/// defaults, printed as the docs' tables (`cargo test --test all robot::thesis_experiments --
/// --nocapture`), each figure asserted as the docs print it, and the orderings the docs claim.
#[test]
fn thesis_experiments() {
    let robot = RobotParams::default();
    let controller = ControllerParams::default();
    let design_modes = [3.79, 15.3];
    let end = link_modes(&robot, &controller, 1.2).unwrap().damped;
    let cf = |rho: f64| {
        let mut d = DesignRequest::benchmark(Basis::RampedSinusoid, Method::ClosedForm);
        d.rho = rho;
        d
    };
    // (label, design, thesis Δxy, a_rv, t_s, peak acceleration).
    let rows: Vec<(String, DesignRequest, [f64; 4])> = vec![
        (
            "RS cf rho 1.5".into(),
            cf(1.5),
            [0.0424, 0.8515, 0.9260, 75.59],
        ),
        (
            "RS L1 Gamma 3.48".into(),
            l1_at_gamma(3.48, &design_modes),
            [0.0116, 0.8016, 0.7715, 72.65],
        ),
        (
            "RS cf rho 16".into(),
            cf(16.0),
            [0.0110, 0.4915, 0.7575, 149.7],
        ),
        (
            "RS L1 Gamma 5.05".into(),
            l1_at_gamma(5.05, &design_modes),
            [0.0045, 0.3902, 0.4040, 152.8],
        ),
        (
            "RS cf rho 56".into(),
            cf(56.0),
            [0.0108, 0.4825, 0.8575, 194.6],
        ),
        (
            "RS L1 Gamma 3.40".into(),
            l1_at_gamma(3.40, &design_modes),
            [0.0085, 0.7311, 0.6175, 69.37],
        ),
        (
            "RS cf rho 900".into(),
            cf(900.0),
            [0.0164, 0.7436, 0.8305, 796.1],
        ),
        (
            "RS L1 Gamma 4.34".into(),
            l1_at_gamma(4.34, &design_modes),
            [0.0041, 0.1786, 0.1645, 113.1],
        ),
        (
            "bang-bang".into(),
            DesignRequest::benchmark(Basis::RampedSinusoid, Method::BangBang),
            [0.2337, 2.1068, 3.8420, 6.0],
        ),
        (
            "quintic (inverse kinematics)".into(),
            DesignRequest::benchmark(Basis::RampedSinusoid, Method::Polynomial),
            [0.0616, 0.6198, 1.9355, 16.45],
        ),
    ];
    println!(
        "\nTable 4.2 simulated (every effect on, defaults) | thesis measured\n\
         | design | rho | Gamma | peak accel (rad/s^2) | a_rv (m/s^2) | delta_xy (m) | t_s (s) | peak torque (N m) | saturated (s) | |A|/w at {:.2} / {:.2} rad/s (end config) | at 3.79 / 15.3 (design) | thesis a_rv | thesis delta | thesis t_s | thesis peak |",
        end[0], end[1]
    );
    // docs/validation.md §3, row by row: ρ, Γ, peak accel, a_rv, Δxy, t_s ("-": not settled
    // in the window), peak torque, |A|/ω at the end configuration's and at the design modes.
    let printed: [[&str; 11]; 10] = [
        [
            "1.5", "3.549", "75.59", "0.211", "0.0078", "0.564", "0.163", "1.21e-2", "2.3e-5",
            "8.2e-3", "6.7e-4",
        ],
        [
            "4.02", "3.480", "72.67", "0.417", "0.0202", "1.670", "0.214", "6.67e-3", "8.8e-5",
            "7.1e-3", "1.0e-3",
        ],
        [
            "16", "4.996", "149.76", "0.390", "0.0186", "1.675", "0.269", "7.23e-3", "1.5e-4",
            "6.2e-3", "1.0e-3",
        ],
        [
            "61.5", "5.050", "153.05", "0.509", "0.0232", "1.677", "0.344", "5.85e-3", "1.6e-4",
            "9.2e-3", "5.3e-4",
        ],
        [
            "56", "5.696", "194.63", "0.428", "0.0221", "1.667", "0.331", "6.34e-3", "1.8e-4",
            "8.4e-3", "1.0e-3",
        ],
        [
            "2.54", "3.400", "69.37", "0.379", "0.0177", "1.673", "0.201", "7.27e-3", "6.6e-5",
            "5.7e-3", "9.6e-4",
        ],
        [
            "900", "11.519", "796.14", "0.522", "0.0220", "1.658", "1.159", "5.88e-3", "1.7e-4",
            "9.2e-3", "7.5e-4",
        ],
        [
            "29.9", "4.340", "113.04", "0.491", "0.0229", "1.670", "0.264", "5.89e-3", "1.6e-4",
            "9.1e-3", "7.6e-4",
        ],
        [
            "-", "1", "6.00", "2.531", "0.1793", "-", "0.243", "2.15e-1", "8.1e-3", "2.5e-1",
            "1.6e-2",
        ],
        [
            "-", "1.443", "8.66", "2.851", "0.2169", "-", "0.280", "2.68e-1", "5.6e-3", "3.1e-1",
            "8.9e-4",
        ],
    ];
    let mut off = Vec::new();
    let mut as_printed = |what: &str, got: f64, printed: &str| {
        off.extend(not_as_printed(what, got, printed));
    };
    as_printed("end configuration, first mode", end[0], "3.96");
    as_printed("end configuration, second mode", end[1], "13.92");
    let mut sim = Vec::new();
    for ((label, design, thesis), printed) in rows.iter().zip(&printed) {
        let summary = cmdshape::shaping::summarize(design).unwrap();
        let r = simulate(&SimulationRequest::from_design(design.clone())).unwrap();
        let m = r.metrics;
        let peak_accel = summary
            .peak_acceleration
            .iter()
            .copied()
            .fold(0.0, f64::max);
        let lin_end = [
            linear_residual(design, end[0]),
            linear_residual(design, end[1]),
        ];
        let lin_design = [
            linear_residual(design, design_modes[0]),
            linear_residual(design, design_modes[1]),
        ];
        println!(
            "| {label} | {:.4} | {:.3} | {:.2} | {:.3} | {:.4} | {:.3}{} | {:.3} | {:.3} | {:.2e} / {:.2e} | {:.2e} / {:.2e} | {} | {} | {} | {} |",
            design.rho,
            summary.gamma,
            peak_accel,
            m.a_rv,
            m.delta_xy,
            m.settling_time,
            if m.settled { "" } else { "+" },
            m.peak_torque[0].max(m.peak_torque[1]),
            m.saturated_time[0].max(m.saturated_time[1]),
            lin_end[0],
            lin_end[1],
            lin_design[0],
            lin_design[1],
            thesis[1],
            thesis[0],
            thesis[2],
            thesis[3],
        );
        let figures = [
            design.rho,
            summary.gamma,
            peak_accel,
            m.a_rv,
            m.delta_xy,
            m.settling_time,
            m.peak_torque[0].max(m.peak_torque[1]),
            lin_end[0],
            lin_end[1],
            lin_design[0],
            lin_design[1],
        ];
        for (k, (&got, want)) in figures.iter().zip(printed).enumerate() {
            match (k, *want) {
                (0, "-") => {}
                (5, "-") => assert!(!m.settled, "{label} settled at {}", m.settling_time),
                _ => as_printed(&format!("Table 4.2 {label}, column {k}"), got, want),
            }
        }
        assert_eq!(m.saturated_time, [0.0, 0.0], "{label}");
        // The closed forms' peak accelerations are the thesis' to its last digit.
        if design.method == Method::ClosedForm {
            let unit = if thesis[3] < 100.0 { 0.01 } else { 0.1 };
            assert!(
                (peak_accel - thesis[3]).abs() <= unit,
                "{label}: {peak_accel}"
            );
        }
        sim.push((label.clone(), summary.gamma, m, lin_end));
    }

    // The L1 designs again, designed at the end configuration's modes.
    println!(
        "\nL1 designed at the end configuration's modes ({:.3} / {:.3} rad/s)",
        end[0], end[1]
    );
    for gamma in [3.40, 3.48, 4.34, 5.05] {
        let d = l1_at_gamma(gamma, &end);
        let m = simulate(&SimulationRequest::from_design(d.clone()))
            .unwrap()
            .metrics;
        println!(
            "| RS L1 Gamma {gamma} at end modes | {:.4} | a_rv {:.3} | delta {:.4} | t_s {:.3} | |A|/w {:.2e} / {:.2e} |",
            d.rho,
            m.a_rv,
            m.delta_xy,
            m.settling_time,
            linear_residual(&d, end[0]),
            linear_residual(&d, end[1])
        );
    }

    // Fig. 4.3: closed-form RS against rho, no_coulomb and mismatch controllers.
    println!("\nFig. 4.3 simulated: closed-form RS, a_rv (m/s^2) and t_s (s) against rho");
    println!(
        "| rho | Gamma | no_coulomb a_rv | t_s | saturated (s) | mismatch a_rv | t_s | saturated (s) |"
    );
    let mut fig = Vec::new();
    for rho in [0.1, 1.0, 10.0, 100.0, 1000.0, 1e4] {
        let mut out = Vec::new();
        for model in [ControllerModel::NoCoulomb, ControllerModel::Mismatch] {
            let mut request = SimulationRequest::from_design(cf(rho));
            request.controller.model = model;
            out.push(simulate(&request).unwrap().metrics);
        }
        let gamma = cmdshape::shaping::summarize(&cf(rho)).unwrap().gamma;
        println!(
            "| {rho} | {gamma:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            out[0].a_rv,
            out[0].settling_time,
            out[0].saturated_time[0].max(out[0].saturated_time[1]),
            out[1].a_rv,
            out[1].settling_time,
            out[1].saturated_time[0].max(out[1].saturated_time[1]),
        );
        fig.push((rho, gamma, out));
    }
    // docs/validation.md §5: Γ, then a_rv, t_s and saturated time for no_coulomb and mismatch.
    let printed_fig: [[&str; 7]; 6] = [
        ["1.78", "0.538", "3.009", "0", "0.538", "3.009", "0"],
        ["3.21", "0.286", "1.393", "0", "0.289", "1.395", "0"],
        ["4.78", "0.351", "0.920", "0", "0.345", "0.920", "0"],
        ["6.25", "0.506", "1.669", "0", "0.505", "1.667", "0"],
        ["11.95", "0.520", "1.662", "0", "0.515", "1.660", "0"],
        [
            "29.38", "24.94", "2.724", "0.416", "25.05", "2.739", "0.422",
        ],
    ];
    for ((rho, gamma, out), printed) in fig.iter().zip(&printed_fig) {
        as_printed(&format!("Fig. 4.3 ρ {rho}, Γ"), *gamma, printed[0]);
        for (model, m) in out.iter().enumerate() {
            let what = format!("Fig. 4.3 ρ {rho} model {model}");
            let saturated = m.saturated_time[0].max(m.saturated_time[1]);
            as_printed(&what, m.a_rv, printed[1 + 3 * model]);
            as_printed(&what, m.settling_time, printed[2 + 3 * model]);
            match printed[3 + 3 * model] {
                "0" => assert_eq!(saturated, 0.0, "{what}"),
                p => as_printed(&what, saturated, p),
            }
        }
    }

    // The ranking in the linear regime: the same designs on a 1 % move (0.012 rad, where
    // Coriolis and centripetal coupling and the configuration's drift vanish), frictionless
    // with ideal sensors and the exact p̈, against the full move on that robot.
    println!(
        "\nLinear regime: frictionless, ideal sensors, exact p'': a_rv (m/s^2) of a 1 % move and of the full move"
    );
    println!("| design | a_rv, 0.012 rad move | a_rv, 1.2 rad move | ratio |");
    let mut linear = Vec::new();
    for (label, design, _) in &rows[..4] {
        let run = |scale: f64| {
            let mut d = design.clone();
            d.displacement = d.displacement.iter().map(|x| x * scale).collect();
            let mut request = SimulationRequest::from_design(d);
            let r = &mut request.robot;
            (r.d1, r.d2, r.d3, r.d4) = (0.0, 0.0, 0.0, 0.0);
            request.controller = ControllerParams::ideal();
            request.simulation.accelerometer_bandwidth_hz = None;
            simulate(&request).unwrap().metrics.a_rv
        };
        let (small, full) = (run(0.01), run(1.0));
        println!("| {label} | {small:.5} | {full:.4} | {:.0} |", full / small);
        linear.push((small, full));
    }
    // docs/validation.md §4: a_rv of the 1 % move and of the full move.
    let printed_linear = [
        ["0.00451", "0.3141"],
        ["0.00121", "1.0424"],
        ["0.00143", "0.9294"],
        ["0.00104", "0.8731"],
    ];
    for ((small, full), printed) in linear.iter().zip(&printed_linear) {
        as_printed("linear regime, 1 % move", *small, printed[0]);
        as_printed("linear regime, full move", *full, printed[1]);
    }

    assert!(off.is_empty(), "{off:#?}");

    let a_rv = |label: &str| sim.iter().find(|r| r.0 == label).unwrap().2.a_rv;
    let delta = |label: &str| sim.iter().find(|r| r.0 == label).unwrap().2.delta_xy;
    // As in the thesis: every shaped design leaves several times less than the bang-bang.
    for (label, ..) in &sim[..8] {
        assert!(a_rv(label) * 4.0 < a_rv("bang-bang"), "{label}");
        assert!(delta(label) * 4.0 < delta("bang-bang"), "{label}");
    }
    // Unlike the thesis: at Γ ≈ 3.5 the simulated robot ranks the closed form first...
    assert!(a_rv("RS cf rho 1.5") < a_rv("RS L1 Gamma 3.48"));
    // ...though the linear prediction at the end configuration's first mode ranks L1 first...
    let lin = |label: &str| sim.iter().find(|r| r.0 == label).unwrap().3[0];
    assert!(lin("RS L1 Gamma 3.48") < 0.6 * lin("RS cf rho 1.5"));
    // ...and so does the same robot on a 1 % move (linear regime), while on the full move,
    // without friction and with ideal sensors, the ranking flips: the large motion's
    // nonlinear coupling, not the metric, the sensors or the friction model, decides it.
    assert!(linear[1].0 < 0.5 * linear[0].0, "{linear:?}");
    assert!(linear[1].1 > 2.0 * linear[0].1, "{linear:?}");
    // Fig. 4.3: t_s improves with ρ at first; saturation at ρ = 1e4 ruins both metrics; but
    // between, a_rv rises with ρ (the thesis found it falling until saturation).
    for (_, _, out) in &fig {
        assert!(out.iter().all(|m| m.a_rv.is_finite()));
    }
    let no_coulomb = |i: usize| &fig[i].2[0];
    assert!(no_coulomb(2).settling_time < no_coulomb(1).settling_time);
    assert!(no_coulomb(1).settling_time < no_coulomb(0).settling_time);
    assert!(no_coulomb(1).a_rv < no_coulomb(4).a_rv);
    assert_eq!(no_coulomb(4).saturated_time, [0.0, 0.0]);
    for model in 0..2 {
        let (below, saturated) = (&fig[4].2[model], &fig[5].2[model]);
        assert!(saturated.saturated_time.iter().any(|&t| t > 0.0));
        assert!(saturated.a_rv > 10.0 * below.a_rv);
    }
}

/// `simulation.step` is the largest RK4 step: one longer than the control period is one step
/// a period (⌈period / step⌉ = 1), the same simulation, bit for bit, as a step of exactly the
/// period, and the integrator reports the period as the step it used (issue 20.6: refused
/// before, though the split it names allows it).
#[test]
fn a_step_longer_than_the_control_period_is_one_step_a_period() {
    let run = |step: f64| {
        ideal_reduced(
            bang_bang(1.0, 0.5, 2000.0),
            SimulationParams {
                duration: Some(1.0),
                step,
                ..SimulationParams::default()
            },
        )
    };
    let period = 1.0 / ControllerParams::ideal().sample_rate;
    let exact = run(period);
    for step in [2.0 * period, 1e-2, 1.0] {
        let longer = run(step);
        assert_eq!(longer.integrator.substeps, 1, "step {step}");
        assert_eq!(longer.integrator.step, period, "step {step}");
        assert_eq!(
            serde_json::to_value(&longer.metrics).unwrap(),
            serde_json::to_value(&exact.metrics).unwrap(),
            "step {step}"
        );
    }
    // A step of half the period is two a period: a different integration.
    assert_eq!(run(period / 2.0).integrator.substeps, 2);
}
