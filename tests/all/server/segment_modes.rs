//! `"modes": "robot"` (docs/method.md §4.4): a design's modes filled from the robot at each
//! segment's configuration. Each route that takes a design gives exactly what the same design
//! with the resolved modes listed gives; each segment's modes are `GET /api/modes`'s at its
//! reported θ2 (an independent path); the routes that cannot take them say so by field.

use std::sync::Mutex;
use std::time::Duration;

use axum::http::StatusCode;
use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::robot::{self, ControllerParams, RobotParams};
use cmdshape::shaping::{DesignCache, DesignRequest, Designer, ShapingError, Solved};
use serde_json::{Value, json};

use super::common::*;

fn versine(modes: Value) -> Value {
    json!({"basis": "versine", "method": "l1", "rho": 0.5, "segments": 2, "modes": modes})
}

/// The answer's `segment_modes` and the per-segment lists they resolved to.
async fn resolved(app: &axum::Router) -> (Value, Value) {
    let r = post(app, "/api/design", &versine(json!("robot"))).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    let segments = v["segment_modes"]["segments"].as_array().unwrap().clone();
    let lists: Vec<Value> = segments.iter().map(|s| s["modes"].clone()).collect();
    (v, json!(lists))
}

async fn simulated_metrics(app: &axum::Router, design: Value) -> Value {
    let body = json!({"design": design, "output": {"series": []}});
    result_metrics(app, &body).await
}

/// The metrics of a finished simulation job's result download.
async fn result_metrics(app: &axum::Router, body: &Value) -> Value {
    let last = finished_job(app, "/api/simulate", body, Duration::from_secs(60)).await;
    let id = last["id"].as_str().unwrap();
    get(app, &format!("/api/jobs/{id}/result")).await.json()["metrics"].clone()
}

#[tokio::test]
async fn robot_modes_are_the_robots_at_each_segments_configuration() {
    let (app, _) = app();
    let (v, lists) = resolved(&app).await;
    let sm = &v["segment_modes"];
    assert_eq!(sm["converged"], true, "{sm}");
    assert!(sm["iterations"].as_u64().unwrap() >= 2, "{sm}");
    assert!(sm["theta2_change"].as_f64().unwrap() <= 1e-6, "{sm}");
    let segments = sm["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 2);
    for (s, seg) in segments.iter().enumerate() {
        assert_eq!(seg["segment"], s);
        assert_eq!(seg["time"], json!(0.5 + s as f64));
        let theta2 = seg["theta2"].as_f64().unwrap();
        let modes = get(&app, &format!("/api/modes?theta2={theta2:?}"))
            .await
            .json();
        assert_eq!(seg["modes"], modes["damped"], "segment {s}");
        assert_eq!(seg["damping_ratio"], modes["damping_ratio"], "segment {s}");
        // The design's windows are those modes', segment by segment.
        let windows: Vec<&Value> = v["windows"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|w| w["segment"] == s)
            .map(|w| &w["mode"])
            .collect();
        assert_eq!(json!(windows), seg["modes"], "segment {s}");
    }
    // Link 2 moves 0 → 1.2 rad: the two halves are at different configurations.
    assert!(segments[0]["theta2"].as_f64().unwrap() < 0.6);
    assert!(segments[1]["theta2"].as_f64().unwrap() > 0.6);
    assert_ne!(segments[0]["modes"], segments[1]["modes"]);
    // "robot" is exactly the listed modes it resolved to.
    let listed = post(&app, "/api/design", &versine(lists)).await;
    assert_eq!(listed.status, StatusCode::OK, "{}", listed.text());
    let mut robot = v.clone();
    robot.as_object_mut().unwrap().remove("segment_modes");
    assert_eq!(without_timing(robot), without_timing(listed.json()));
}

/// A designer over the server's cache that records, solve by solve, whether it was a hit.
struct Recording<'a>(&'a DesignCache, Mutex<Vec<bool>>);

impl Designer for Recording<'_> {
    fn solve(
        &self,
        req: Valid<&DesignRequest>,
        progress: &Progress,
    ) -> Result<Solved, ShapingError> {
        let solved = self.0.solve(req, progress)?;
        self.1.lock().unwrap().push(solved.report().cached);
        Ok(solved)
    }
}

/// The fixed point's designs go through the server's cache: after one request, every design
/// the fixed point solves for it is a hit, and a second identical request is answered from
/// the cache with the same answer.
#[tokio::test]
async fn a_repeated_robot_modes_request_is_all_cache_hits() {
    let (app, state) = app();
    let (first, _) = resolved(&app).await;
    assert_eq!(first["solver"]["cached"], false, "{first}");
    let mut req: DesignRequest = serde_json::from_value(versine(json!("robot"))).unwrap();
    let recording = Recording(&state.designs, Mutex::new(Vec::new()));
    let again = robot::resolve_segment_modes(
        &mut req,
        &RobotParams::default(),
        &ControllerParams::default(),
        &recording,
        &Progress::new(),
    )
    .unwrap()
    .unwrap();
    let hits = recording.1.into_inner().unwrap();
    assert_eq!(hits.len(), again.iterations);
    assert!(hits.iter().all(|&h| h), "{hits:?}");
    assert_eq!(json!(again), first["segment_modes"]);
    let (second, _) = resolved(&app).await;
    assert_eq!(second["solver"]["cached"], true, "{second}");
    assert_eq!(without_timing(second), without_timing(first));
}

#[tokio::test]
async fn every_route_that_takes_a_design_fills_them_alike() {
    let (app, _) = app();
    let (_, lists) = resolved(&app).await;
    for route in ["/api/spectrum", "/api/sensitivity"] {
        let robot = post(&app, route, &json!({"design": versine(json!("robot"))})).await;
        let listed = post(&app, route, &json!({"design": versine(lists.clone())})).await;
        assert_eq!(robot.status, StatusCode::OK, "{route}: {}", robot.text());
        assert_eq!(robot.json(), listed.json(), "{route}");
    }
    // The simulation job, and the design's own simulation, on the same (default) robot.
    let job = simulated_metrics(&app, versine(json!("robot"))).await;
    assert_eq!(job, simulated_metrics(&app, versine(lists.clone())).await);
    let mut with_sim = versine(json!("robot"));
    with_sim["output"] = json!({"simulation": {}});
    let answer = post(&app, "/api/design", &with_sim).await.json();
    assert_eq!(answer["simulation"]["metrics"], job);
    assert_eq!(
        answer["segment_modes"]["segments"][1]["modes"], lists[1],
        "the design's simulation resolves on its own (default) robot"
    );
    // Another robot has other modes: the simulation's robot is the one they come from.
    let stiffer = json!({"design": versine(json!("robot")), "robot": {"k5": 3.4},
                         "output": {"series": []}});
    assert_ne!(result_metrics(&app, &stiffer).await, job);
}

#[tokio::test]
async fn a_route_that_cannot_take_robot_modes_names_the_field() {
    let (app, _) = app();
    let cases = [
        // A sweep: each ρ's command has its own configurations.
        (
            "/api/sweep",
            json!({"design": versine(json!("robot"))}),
            "design.modes",
        ),
        // A modal plant has no robot to read.
        (
            "/api/simulate",
            json!({"plant": {"kind": "modal", "modes": [3.0], "damping": [0.01]},
                   "design": versine(json!("robot"))}),
            "design.modes",
        ),
        // The robot reads link 2 through its own belt ratio.
        (
            "/api/spectrum",
            json!({"design": {"basis": "versine", "method": "l1", "modes": "robot",
                              "gear_ratio": 4.0}}),
            "design.gear_ratio",
        ),
        (
            "/api/design",
            json!({"basis": "versine", "method": "l1", "modes": "robot",
                   "displacement": [1.2]}),
            "displacement",
        ),
        // Neither a list nor "robot".
        ("/api/design", versine(json!("robots")), "modes"),
    ];
    for (route, body, field) in cases {
        let r = post(&app, route, &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{route}: {}",
            r.text()
        );
        let (_, f) = r.error();
        assert_eq!(f.as_deref(), Some(field), "{route}: {}", r.text());
    }
    let r = post(&app, "/api/design", &versine(json!("robots"))).await;
    assert!(r.text().contains(r#"or \"robot\""#), "{}", r.text());
}

/// An optimisation starts from the modes its nominal robot resolves, and its reproducing
/// `request` lists them (a versine's `given` coefficients keep one list per segment).
#[tokio::test]
async fn an_optimisation_starts_from_the_resolved_modes_and_lists_them() {
    let (app, _) = app();
    let (_, lists) = resolved(&app).await;
    let body = json!({"design": versine(json!("robot")), "max_iterations": 1});
    let last = finished_job(&app, "/api/optimize", &body, Duration::from_secs(120)).await;
    let result = &last["result"];
    assert_eq!(result["request"]["modes"], lists);
    assert_eq!(result["request"]["method"], "given");
    let start = simulated_metrics(&app, versine(lists.clone())).await;
    assert_eq!(result["start_metrics"]["a_rv"], start["a_rv"]);
    // The reproducing request is accepted as it is and designs the optimised command.
    let again = post(&app, "/api/design", &result["request"]).await;
    assert_eq!(again.status, StatusCode::OK, "{}", again.text());
    assert_eq!(
        again.json()["coefficients"],
        result["design"]["coefficients"]
    );
}

/// The fit budget counts modes "robot" as the fixed point's designs and the answered one: a
/// design inside the budget once is refused, by its grid, when it must be solved 9 times.
#[tokio::test]
async fn the_budget_counts_every_design_of_the_fixed_point() {
    use cmdshape::budget::Budget;
    use cmdshape::server::Config;
    // The l1 benchmark versine: 2000 × 20 × 2 segments = 8e4 of fit work per design.
    let work = 2000.0 * 20.0 * 2.0;
    let (app, _) = app_with(Config {
        budget: Budget {
            fit_work: 2.0 * work,
            ..Budget::default()
        },
        ..Config::default()
    });
    let listed = post(&app, "/api/design", &versine(json!([3.79, 15.3]))).await;
    assert_eq!(listed.status, StatusCode::OK, "{}", listed.text());
    let robot = post(&app, "/api/design", &versine(json!("robot"))).await;
    assert_eq!(
        robot.status,
        StatusCode::UNPROCESSABLE_ENTITY,
        "{}",
        robot.text()
    );
    let (code, field) = robot.error();
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("over_budget", Some("grid_points"))
    );
    assert!(robot.text().contains("9 designs"), "{}", robot.text());
}
