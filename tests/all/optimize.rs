//! The optimiser against the simulated robot (docs/optimize.md) and `"method": "given"`:
//! explicit coefficients reproduce a design, every accepted step lowers the full model's
//! objective, the cap holds, the move is rest to rest, the result's request reproduces its
//! design and metrics, the robust objective is the mean it says, bad input names its field,
//! and a cancel stops it.

use cmdshape::limits::{Valid, Validate};
use cmdshape::optimize::{Objective, OptimizeError, OptimizeRequest, Robust, optimize};
use cmdshape::progress::Progress;
use cmdshape::robot::{SimulationRequest, simulate};
use cmdshape::shaping::{self, Basis, DesignRequest, Method};

fn field(e: OptimizeError) -> String {
    e.field()
        .map(str::to_string)
        .unwrap_or_else(|| format!("no field: {e}"))
}

fn short(max_iterations: usize) -> OptimizeRequest {
    OptimizeRequest {
        max_iterations,
        ..OptimizeRequest::default()
    }
}

/// The coefficients of an `l1` design, given back, make the same command: Γ, peak and
/// profile to rounding.
#[test]
fn given_coefficients_reproduce_a_design() {
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        let start = DesignRequest::benchmark(basis, Method::L1);
        let d = shaping::design(&start).unwrap();
        let given = DesignRequest {
            method: Method::Given,
            coefficients: Some(d.coefficients.concat()),
            ..start.clone()
        };
        let g = shaping::design(&given).unwrap();
        assert!((g.gamma - d.gamma).abs() <= 1e-12 * d.gamma, "{basis:?}");
        for (a, b) in g.peak_acceleration.iter().zip(&d.peak_acceleration) {
            assert!((a - b).abs() <= 1e-9 * b, "{basis:?}: {a} vs {b}");
        }
        for (a, b) in g.profile.f.iter().zip(&d.profile.f) {
            assert!((a - b).abs() <= 1e-12, "{basis:?}");
        }
        assert_eq!(g.method, Method::Given);
    }
}

#[test]
fn given_checks_its_coefficients() {
    let base = DesignRequest::benchmark(Basis::RampedSinusoid, Method::Given);
    let err = |d: DesignRequest| {
        shaping::design(&d)
            .unwrap_err()
            .field()
            .unwrap()
            .to_string()
    };
    assert_eq!(err(base.clone()), "coefficients");
    let wrong = DesignRequest {
        coefficients: Some(vec![1.0; 19]),
        ..base.clone()
    };
    assert_eq!(err(wrong), "coefficients");
    let zero = DesignRequest {
        coefficients: Some(vec![0.0; 20]),
        ..base.clone()
    };
    assert_eq!(err(zero), "coefficients");
    // (B, G) and (−B, −G) are one command: a list that sums negative is its negation, on
    // both bases, one list or one per versine segment (each taken by its own sign).
    let mixed: Vec<f64> = (0..20).map(|l| (l as f64 * 0.7).sin() + 0.3).collect();
    for (basis, segments) in [
        (Basis::RampedSinusoid, 1),
        (Basis::Versine, 1),
        (Basis::Versine, 2),
    ] {
        let with = |b: Vec<f64>| DesignRequest {
            coefficients: Some(b),
            ..DesignRequest::benchmark(basis, Method::Given)
        };
        let forwards: Vec<f64> = mixed.iter().cycle().take(20 * segments).copied().collect();
        // The first list negated, the second (if any) as it is.
        let flipped: Vec<f64> = forwards
            .iter()
            .enumerate()
            .map(|(i, x)| if i < 20 { -x } else { *x })
            .collect();
        let (a, b) = (
            shaping::design(&with(forwards)).unwrap(),
            shaping::design(&with(flipped)).unwrap(),
        );
        assert!(a.scale > 0.0 && b.scale > 0.0, "{basis:?} {segments}");
        assert_eq!(a.coefficients, b.coefficients, "{basis:?} {segments}");
        let (pa, pb) = (&a.profile.f, &b.profile.f);
        assert_eq!(pa.len(), pb.len());
        for (x, y) in pa.iter().zip(pb) {
            assert!(
                (x - y).abs() <= 1e-12 * (1.0 + x.abs()),
                "{basis:?} {segments}: {x} against {y}"
            );
        }
    }
    // Σ so small that G = 3 / Σ B*/α (or Γ_V = 1 / Σ B*) overflows: refused, not a
    // non-finite command; 1e-300 still gives a finite one.
    let tiny = |basis, b: f64| DesignRequest {
        harmonics: 1,
        coefficients: Some(vec![b]),
        ..DesignRequest::benchmark(basis, Method::Given)
    };
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        assert_eq!(err(tiny(basis, 5e-324)), "coefficients", "{basis:?}");
        assert_eq!(err(tiny(basis, 1e-309)), "coefficients", "{basis:?}");
        let d = shaping::design(&tiny(basis, 1e-300)).unwrap();
        assert!(d.scale.is_finite() && d.gamma.is_finite(), "{basis:?}");
    }
    let huge = DesignRequest {
        coefficients: Some(vec![2e6; 20]),
        ..base.clone()
    };
    assert_eq!(err(huge), "coefficients[0]");
    let l1 = DesignRequest {
        method: Method::L1,
        coefficients: Some(vec![1.0; 20]),
        ..base
    };
    assert_eq!(err(l1), "coefficients");
}

/// Two iterations: a monotone history that starts at the start's a_rv, a peak within the
/// cap, a rest-to-rest move, and a request that reproduces the design and the metrics.
#[test]
fn an_optimisation_descends_keeps_its_cap_and_reproduces() {
    let req = short(2);
    let r = optimize(Valid::new(&req).unwrap(), &Progress::new()).unwrap();
    assert_eq!(r.history.len(), r.iterations + 1);
    assert_eq!(r.history[0], r.start_metrics.a_rv);
    for w in r.history.windows(2) {
        assert!(w[1] <= w[0], "history rises: {:?}", r.history);
    }
    assert_eq!(*r.history.last().unwrap(), r.metrics.a_rv);
    // The window residual of the smoothed-friction gradient model finds a real descent at
    // once (docs/optimize.md: 0.115 → 0.056 in the first iteration).
    assert!(
        r.metrics.a_rv < 0.75 * r.start_metrics.a_rv,
        "{} from {}",
        r.metrics.a_rv,
        r.start_metrics.a_rv
    );
    assert!(r.peak_scale <= r.peak_scale_cap * (1.0 + 1e-12));
    let start = shaping::design(&req.design).unwrap();
    for (a, b) in r
        .design
        .peak_acceleration
        .iter()
        .zip(&start.peak_acceleration)
    {
        assert!(*a <= b * (1.0 + 1e-9), "peak {a} over the start's {b}");
    }
    // Rest to rest: zero final velocity, the target position.
    let traj = shaping::motor_trajectory(&r.request).unwrap();
    for m in 0..2 {
        let last = traj.t.len() - 1;
        assert!(
            traj.velocity[m][last].abs() < 1e-9,
            "{}",
            traj.velocity[m][last]
        );
        assert!((traj.position[m][last] - 6.0).abs() < 1e-9);
    }
    // The request reproduces the design and the metrics exactly.
    assert_eq!(r.request.method, Method::Given);
    let again = shaping::design(&r.request).unwrap();
    assert_eq!(again.profile.f, r.design.profile.f);
    assert_eq!(again.gamma, r.design.gamma);
    let sim = simulate(&SimulationRequest::from_design(r.request.clone())).unwrap();
    assert_eq!(sim.metrics.a_rv, r.metrics.a_rv);
    assert_eq!(sim.metrics.delta_xy, r.metrics.delta_xy);
    // The result serialises with the names the page reads.
    let v = serde_json::to_value(&r).unwrap();
    for name in ["design", "metrics", "start_metrics", "history", "request"] {
        assert!(v.get(name).is_some(), "{name}");
    }
    assert_eq!(v["request"]["method"], "given");
}

/// The robust objective is the mean of the robots' a_rv, each robot merged over `robot`.
#[test]
fn the_robust_objective_is_the_mean_over_its_robots() {
    let robots: Vec<serde_json::Map<String, serde_json::Value>> = [
        serde_json::json!({}),
        serde_json::json!({"k5": 2.848 * 1.1, "k6": 2.848 * 1.1}),
    ]
    .into_iter()
    .map(|v| v.as_object().unwrap().clone())
    .collect();
    let req = OptimizeRequest {
        robust: Some(Robust { robots }),
        ..short(1)
    };
    let r = optimize(Valid::new(&req).unwrap(), &Progress::new()).unwrap();
    let robust = r.robust.as_ref().unwrap();
    let mean =
        |m: &[cmdshape::robot::Metrics]| m.iter().map(|m| m.a_rv).sum::<f64>() / m.len() as f64;
    assert!((r.history[0] - mean(&robust.start_metrics)).abs() <= 1e-15);
    assert!((r.history[1] - mean(&robust.metrics)).abs() <= 1e-15);
    // The first robot is the nominal one.
    assert_eq!(robust.start_metrics[0], r.start_metrics);
    assert_ne!(robust.start_metrics[1].a_rv, r.start_metrics.a_rv);
}

#[test]
fn bad_input_names_its_field() {
    let check = |req: OptimizeRequest, want: &str| {
        assert_eq!(field(req.validate().unwrap_err()), want);
    };
    check(short(0), "max_iterations");
    check(short(101), "max_iterations");
    let robots = |v: serde_json::Value| {
        Some(Robust {
            robots: v
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_object().unwrap().clone())
                .collect(),
        })
    };
    check(
        OptimizeRequest {
            robust: robots(serde_json::json!([])),
            ..short(1)
        },
        "robust.robots",
    );
    check(
        OptimizeRequest {
            robust: robots(serde_json::json!([{"k5": -1.0}])),
            ..short(1)
        },
        "robust.robots[0].k5",
    );
    check(
        OptimizeRequest {
            robust: robots(serde_json::json!([{}, {"stiffness": 1.0}])),
            ..short(1)
        },
        "robust.robots[1]",
    );
    check(
        OptimizeRequest {
            design: DesignRequest::benchmark(Basis::RampedSinusoid, Method::Zv),
            ..short(1)
        },
        "design.method",
    );
    let mut bad = short(1);
    bad.design.rho = -1.0;
    check(bad, "design.rho");
    let mut bad = short(1);
    bad.simulation.duration = Some(1.0);
    check(bad, "simulation.duration");
    // Unknown fields and objectives by their serde names.
    let parsed: OptimizeRequest =
        serde_json::from_str(r#"{"objective": "a_rv_and_delta_xy"}"#).unwrap();
    assert_eq!(parsed.objective, Objective::ARvAndDeltaXy);
    assert!(serde_json::from_str::<OptimizeRequest>(r#"{"iterations": 3}"#).is_err());
}

#[test]
fn a_cancel_stops_it() {
    let progress = Progress::new();
    progress.cancel();
    assert_eq!(
        optimize(Valid::new(&short(3)).unwrap(), &progress).unwrap_err(),
        OptimizeError::Cancelled
    );
}
