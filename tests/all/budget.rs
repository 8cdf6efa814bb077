//! The budget's costs of the benchmark and of issue 10's design.

use cmdshape::budget::{Budget, design_samples, design_values, fit_work};
use cmdshape::shaping::{Basis, DesignRequest, Method};

#[test]
fn the_benchmark_fits_and_the_issues_design_does_not() {
    let b = Budget::default();
    let d = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    assert_eq!(design_samples(&d), 4001.0);
    assert_eq!(design_values(&d), 4001.0 * 9.0);
    assert_eq!(fit_work(&d), 2000.0 * 20.0);
    b.check_design(&d, "").unwrap();
    // Issue 10, item 2: 1.2e6 samples × (3 + 24) columns.
    let big = DesignRequest {
        move_time: 60.0,
        sample_rate: 20_000.0,
        displacement: vec![1.2; 8],
        ..d
    };
    let e = b.check_design(&big, "design").unwrap_err();
    assert_eq!(e.field, "design.sample_rate");
    assert_eq!(e.cost, 1_200_001.0 * 27.0);
    assert!(e.to_string().contains("design.move_time"), "{e}");
}

/// The jobs' lanes (docs/api.md, *Jobs*): a job is cheap when its fit work is at most
/// `light_work` and its RK4 steps at most `light_job_steps`.
#[test]
fn jobs_take_the_lane_their_cost_says() {
    use cmdshape::budget::simulation_steps;
    use cmdshape::optimize::OptimizeRequest;
    use cmdshape::robot::{ControllerParams, SimulationParams, SimulationRequest};
    use cmdshape::robustness::RobustnessRequest;
    use cmdshape::study::SweepRequest;
    use serde_json::json;

    let b = Budget::default();
    let l1 = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    // One benchmark simulation: 6 s (its 2 s move + 4 s) at the controller's 2 kHz, 2 RK4
    // steps a period.
    let one = simulation_steps(
        &ControllerParams::default(),
        &SimulationParams::default(),
        2.0,
    );
    assert_eq!(one, 24_000.0);
    let simulation = SimulationRequest::from_design(l1.clone());
    assert_eq!(Budget::simulation_works(&simulation), [0.0, one]);
    // Without a duration a 10 s move is simulated for 14 s; a given one is as given.
    let ten = SimulationRequest::from_design(DesignRequest {
        move_time: 10.0,
        ..l1.clone()
    });
    assert_eq!(Budget::simulation_works(&ten), [0.0, 14.0 * 2000.0 * 2.0]);
    let given = SimulationRequest {
        simulation: SimulationParams {
            duration: Some(12.0),
            ..SimulationParams::default()
        },
        ..ten
    };
    assert_eq!(Budget::simulation_works(&given), [0.0, 12.0 * 2000.0 * 2.0]);
    assert!(b.is_light_job(Budget::simulation_works(&simulation)));
    // Ten of them are the cheap lane's most; a longer simulation is not cheap.
    let long = SimulationRequest {
        simulation: SimulationParams {
            duration: Some(60.0 + 1e-3),
            ..SimulationParams::default()
        },
        ..simulation
    };
    assert!(!b.is_light_job(Budget::simulation_works(&long)));
    assert!(b.is_light_job([b.light_work, b.light_job_steps]));
    assert!(!b.is_light_job([b.light_work * 1.01, 0.0]));

    let sweep = |body: serde_json::Value| -> SweepRequest { serde_json::from_value(body).unwrap() };
    let closed_form = serde_json::to_value(DesignRequest::benchmark(
        Basis::RampedSinusoid,
        Method::ClosedForm,
    ))
    .unwrap();
    let l1_json = serde_json::to_value(&l1).unwrap();
    // 500 closed forms: no fit at all.
    let s = sweep(json!({ "design": closed_form, "points": 500 }));
    assert_eq!(Budget::sweep_works(&s), [0.0, 0.0]);
    assert!(b.is_light_job(Budget::sweep_works(&s)));
    // 60 l1 fits of 2000 × 20: 2.4e6 of fit work.
    let s = sweep(json!({ "design": l1_json, "points": 60 }));
    assert_eq!(Budget::sweep_works(&s), [60.0 * fit_work(&l1), 0.0]);
    assert!(!b.is_light_job(Budget::sweep_works(&s)));
    // Simulated: points × methods simulations.
    let s = sweep(
        json!({ "design": closed_form, "points": 5, "methods": ["closed_form", "zv"], "simulate": true }),
    );
    assert_eq!(Budget::sweep_works(&s), [0.0, 10.0 * one]);
    assert!(b.is_light_job(Budget::sweep_works(&s)));
    let s = sweep(
        json!({ "design": closed_form, "points": 6, "methods": ["closed_form", "zv"], "simulate": true }),
    );
    assert!(!b.is_light_job(Budget::sweep_works(&s)));

    // An optimisation simulates many times each iteration: heavy as it comes.
    let o: OptimizeRequest = serde_json::from_value(json!({ "design": l1_json })).unwrap();
    let [fit, steps] = Budget::optimize_works(&o);
    assert_eq!((fit, steps), (fit_work(&l1), o.simulation_steps()));
    assert!(steps > b.light_job_steps);
    // A robustness study: (samples + 1) × designs simulations.
    let r: RobustnessRequest = serde_json::from_value(json!({
        "designs": [closed_form, l1_json],
        "uncertainty": { "k5": { "distribution": "normal", "spread": 0.1 } },
        "samples": 4
    }))
    .unwrap();
    assert_eq!(
        Budget::robustness_works(&r),
        [fit_work(&l1), 5.0 * 2.0 * one]
    );
    assert!(b.is_light_job(Budget::robustness_works(&r)));
    // Each design is simulated past its own move: 2 s + 4 s, and 8 s + 4 s.
    let r: RobustnessRequest = serde_json::from_value(json!({
        "designs": [closed_form, { "basis": "ramped_sinusoid", "method": "closed_form", "move_time": 8 }],
        "uncertainty": { "k5": { "distribution": "normal", "spread": 0.1 } },
        "samples": 4
    }))
    .unwrap();
    assert_eq!(
        Budget::robustness_works(&r),
        [0.0, 5.0 * (one + 12.0 * 2000.0 * 2.0)]
    );
}
