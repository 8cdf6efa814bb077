//! The kinds of the API as types: each enum's names are its serde names, a method is a fit
//! or a comparator, a simulation's plant picks its request type, and a checked request is
//! only made from one whose fields hold.

use cmdshape::limits::{FieldKind, Valid};
use cmdshape::plant::{Plant, Simulation};
use cmdshape::shaping::{
    Algorithm, Basis, Comparator, DesignRequest, FitMethod, Method, MethodKind, QpSolver,
    ShapingError, SolverStatus, limits, shaper,
};
use serde_json::{Value, json};

/// `name()` is what serde writes and reads, for every variant.
fn names_round_trip<T>(all: &[T], name: fn(&T) -> &'static str)
where
    T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug,
{
    for v in all {
        assert_eq!(serde_json::to_value(v).unwrap(), json!(name(v)), "{v:?}");
        let back: T = serde_json::from_value(json!(name(v))).unwrap();
        assert_eq!(&back, v);
    }
}

#[test]
fn enum_names_are_their_serde_names() {
    names_round_trip(Method::ALL, |m| m.name());
    names_round_trip(Basis::ALL, |m| m.name());
    names_round_trip(QpSolver::ALL, |m| m.name());
    names_round_trip(SolverStatus::ALL, |m| m.name());
    names_round_trip(Algorithm::ALL, |m| m.name());
    names_round_trip(Plant::ALL, |m| m.name());
    // The wire names of the contract, exactly.
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    assert_eq!(
        names,
        [
            "closed_form",
            "constrained_l2",
            "l1",
            "bang_bang",
            "polynomial",
            "zv",
            "zvd",
            "ei",
            "mzv",
            "2hump_ei",
            "3hump_ei",
            "given"
        ]
    );
    let statuses: Vec<&str> = SolverStatus::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(
        statuses,
        [
            "solved",
            "almost_solved",
            "closed_form",
            "unconstrained_optimum",
            "given"
        ]
    );
    assert_eq!(Algorithm::None.to_string(), "none");
    assert!(serde_json::from_value::<Method>(json!("ZV")).is_err());
}

#[test]
fn every_method_is_a_fit_a_comparator_or_given() {
    let mut fits = Vec::new();
    for &m in Method::ALL {
        match m.kind() {
            MethodKind::Fitted(f) => fits.push(f),
            MethodKind::Comparator(Comparator::Shaper(s)) => {
                assert!(m.is_shaper() && !m.is_fit());
                assert_eq!(m.shaper(), Some(s));
                // The impulses per mode are the train the shaper builds.
                assert_eq!(shaper(s, 10.0, 0.05, 0.05).len(), s.impulses(), "{m:?}");
            }
            MethodKind::Comparator(_) => assert!(!m.is_shaper() && !m.is_fit()),
            MethodKind::Given => {
                assert_eq!(m, Method::Given);
                assert!(!m.is_shaper() && !m.is_fit());
            }
        }
    }
    assert_eq!(
        fits,
        [
            FitMethod::ClosedForm,
            FitMethod::ConstrainedL2,
            FitMethod::L1
        ]
    );
}

/// The design a report carries names its solver by the enums, as the JSON always did.
#[test]
fn solver_reports_are_enums_with_the_old_strings() {
    let mut r = DesignRequest::benchmark(Basis::RampedSinusoid, Method::Zv);
    r.sample_rate = 100.0;
    let d = cmdshape::shaping::design(&r).unwrap();
    assert_eq!(d.solver.status, SolverStatus::ClosedForm);
    assert_eq!(d.solver.algorithm, Algorithm::None);
    let v = serde_json::to_value(&d.solver).unwrap();
    assert_eq!(v["status"], "closed_form");
    assert_eq!(v["algorithm"], "none");
}

#[test]
fn a_checked_request_is_made_only_from_a_valid_one() {
    let mut r = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    assert_eq!(Valid::new(&r).unwrap().harmonics, r.harmonics);
    r.harmonics = 61;
    match Valid::new(&r) {
        Err(ShapingError::Field(f)) => assert_eq!(f.field(), "harmonics"),
        other => panic!("{other:?}"),
    }
    r.harmonics = 20;
    r.rho = 2e6; // in the ρ range, past l1's
    assert!(Valid::new(&r).is_err());
}

#[test]
fn field_kinds_come_from_the_table() {
    assert_eq!(limits::MODES.kind, FieldKind::Count);
    assert_eq!(limits::HARMONICS.kind, FieldKind::Integer);
    assert_eq!(limits::RHO.kind, FieldKind::Number);
    // A count's error says items; an integer field's says an integer.
    let e = limits::MODES.check_count("modes", 9).unwrap_err();
    assert_eq!(
        (e.value.as_str(), e.expected.as_str()),
        ("9 items", "1..=8 items")
    );
    let e = limits::HARMONICS.check_count("harmonics", 61).unwrap_err();
    assert_eq!(e.expected, "an integer in 1..=60");
    // The JSON of a descriptor says its kind, and keeps its `integer` member.
    for (l, kind, integer) in [
        (limits::MODES, "count", true),
        (limits::HARMONICS, "integer", true),
        (limits::RHO, "number", false),
    ] {
        let v = serde_json::to_value(l).unwrap();
        assert_eq!(
            (&v["kind"], &v["integer"]),
            (&json!(kind), &json!(integer)),
            "{}",
            l.field
        );
    }
}

fn parse(body: Value) -> Result<Simulation, (String, String)> {
    Simulation::from_json(body).map_err(|e| (e.path().to_string(), e.inner().to_string()))
}

#[test]
fn the_plant_picks_the_simulation() {
    let design = json!({ "basis": "ramped_sinusoid", "method": "zv" });
    let robot = parse(json!({ "design": design })).unwrap();
    assert_eq!(robot.plant(), Plant::Robot);
    let named = parse(json!({ "design": design, "plant": { "kind": "robot" } })).unwrap();
    match (&robot, &named) {
        (Simulation::Robot(a), Simulation::Robot(b)) => {
            assert_eq!(a.design, b.design);
            assert!(a.plant.is_none() && b.plant.is_some());
        }
        other => panic!("{other:?}"),
    }
    let modal = parse(json!({
        "design": design,
        "plant": { "kind": "modal", "modes": [15.3], "damping": [0.02] },
        "simulation": { "duration": 3.0 }
    }))
    .unwrap();
    match modal {
        Simulation::Modal(m) => {
            assert_eq!(m.plant.modes, [15.3]);
            assert_eq!(m.simulation.duration, Some(3.0));
        }
        other => panic!("{other:?}"),
    }
    // Each error at its field: an unknown kind, a key the robot plant does not take, a
    // section of the other plant.
    let (path, message) = parse(json!({ "plant": { "kind": "crane" } })).unwrap_err();
    assert_eq!(path, "plant.kind");
    assert!(message.contains("unknown variant `crane`"), "{message}");
    let (path, _) =
        parse(json!({ "design": design, "plant": { "kind": "robot", "p1": 1 } })).unwrap_err();
    assert!(path.starts_with("plant"), "{path}");
    let (path, _) = parse(json!({
        "design": design,
        "plant": { "kind": "modal", "modes": [15.3], "damping": [0.02] },
        "robot": {}
    }))
    .unwrap_err();
    assert_eq!(path, "robot");
    let (path, _) = parse(json!({ "design": design, "simulation": { "axis": 0 } })).unwrap_err();
    assert_eq!(path, "simulation.axis");
}

/// `cmdshape simulate --request -` takes `plant` as `POST /api/simulate` does.
#[cfg(feature = "cli")]
#[test]
fn the_cli_simulates_the_plant_a_request_names() {
    let run =
        |body: Value| crate::cli_with_stdin(&["simulate", "--request", "-"], &body.to_string());
    let design = json!({ "basis": "ramped_sinusoid", "method": "zv", "sample_rate": 200.0 });
    let out = run(json!({
        "design": design,
        "plant": { "kind": "modal", "modes": [15.3], "damping": [0.02] },
        "output": { "series": [] }
    }));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let residual = v["metrics"]["residual_percent"].as_f64().unwrap();
    assert!((0.0..100.0).contains(&residual), "{v}");
    let out = run(json!({ "design": design, "plant": { "kind": "crane" } }));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plant.kind") && err.contains("crane"), "{err}");
}
