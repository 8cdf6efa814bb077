//! `POST /api/design` with `output.simulation`: the design's answer carries the simulation of
//! the same solve on the robot. Its metrics are `POST /api/simulate`'s of the same design
//! (an independent path: a job that designs the move itself), its series are the ones asked,
//! its warnings say what applies, and bad input is a 422 naming the field as the design
//! route's body has it.

use std::time::Duration;

use axum::http::StatusCode;
use serde_json::{Value, json};

use crate::server::common::*;

/// A design request with the live page's `output` and a simulation of `sim`'s members.
fn with_simulation(design: Value, sim: Value) -> Value {
    let mut body = design;
    body["output"] = json!({ "profile_points": 101, "trajectory": false, "simulation": sim });
    body
}

async fn simulate_job(app: &axum::Router, design: &Value) -> Value {
    let id = start_job(
        app,
        "/api/simulate",
        &json!({ "design": design, "output": { "series": [] } }),
    )
    .await;
    let views = wait_job(app, &id, Duration::from_secs(60)).await;
    let last = views.last().unwrap();
    assert_eq!(last["status"], "done", "{last}");
    get(app, &format!("/api/jobs/{id}/result")).await.json()
}

#[tokio::test]
async fn a_design_with_its_simulation_has_the_metrics_of_the_simulate_job() {
    let (app, _) = app();
    for rho in [0.5, 1000.0] {
        let mut d = design("l1");
        d["rho"] = json!(rho);
        let r = post(&app, "/api/design", &with_simulation(d.clone(), json!({}))).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        let v = r.json();
        let job = simulate_job(&app, &d).await;
        assert_eq!(
            v["simulation"]["metrics"], job["metrics"],
            "ρ = {rho}: the design's simulation and the job's"
        );
        assert_eq!(v["simulation"]["command_end"], job["command_end"]);
        // No series unless asked; the design answer is the one without a simulation.
        assert_eq!(v["simulation"]["series"], json!({}));
        let mut plain = with_simulation(d.clone(), json!({}));
        plain["output"]
            .as_object_mut()
            .unwrap()
            .remove("simulation");
        let alone = post(&app, "/api/design", &plain).await.json();
        let mut design_part = v.clone();
        design_part.as_object_mut().unwrap().remove("simulation");
        assert_eq!(without_timing(design_part), without_timing(alone));
    }
}

#[tokio::test]
async fn the_warnings_say_what_applies() {
    let (app, _) = app();
    let kinds = |v: &Value| -> Vec<String> {
        v["simulation"]["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| {
                assert!(w["message"].as_str().is_some_and(|m| !m.is_empty()));
                w["kind"].as_str().unwrap().to_string()
            })
            .collect()
    };
    // The benchmark: G = 7.7, no torque at its limit, settled: nothing to say.
    let bench = post(
        &app,
        "/api/design",
        &with_simulation(design("l1"), json!({})),
    )
    .await
    .json();
    assert!(bench["scale"].as_f64().unwrap() < 10.0);
    assert_eq!(kinds(&bench), Vec::<String>::new());
    // ρ = 1000: G ≈ 189 and motor 2 at its torque limit.
    let mut d = design("l1");
    d["rho"] = json!(1000);
    let v = post(&app, "/api/design", &with_simulation(d, json!({})))
        .await
        .json();
    assert!(v["scale"].as_f64().unwrap() > 10.0);
    let saturated = v["simulation"]["metrics"]["saturated_time"]
        .as_array()
        .unwrap();
    assert!(saturated.iter().any(|t| t.as_f64().unwrap() > 0.0));
    let k = kinds(&v);
    assert!(k.contains(&"peak_over_bang_bang".to_string()), "{k:?}");
    assert!(k.contains(&"torque_saturated".to_string()), "{k:?}");
    // The bang-bang on a 2.1 s simulation cannot settle by its end.
    let v = post(
        &app,
        "/api/design",
        &with_simulation(
            design("bang_bang"),
            json!({ "simulation": { "duration": 2.1 } }),
        ),
    )
    .await
    .json();
    assert_eq!(v["simulation"]["metrics"]["settled"], false);
    assert!(kinds(&v).contains(&"unsettled".to_string()));
}

#[tokio::test]
async fn the_series_asked_are_the_jobs_series_thinned() {
    let (app, _) = app();
    let d = design("closed_form");
    let series = json!(["t", "end_effector_acceleration"]);
    let r = post(
        &app,
        "/api/design",
        &with_simulation(d.clone(), json!({ "series": series, "points": 500 })),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    let s = &v["simulation"]["series"];
    let keys: Vec<&String> = s.as_object().unwrap().keys().collect();
    assert_eq!(keys, ["end_effector_acceleration", "t"]);
    let id = start_job(
        &app,
        "/api/simulate",
        &json!({ "design": d, "output": { "series": series, "points": 500 } }),
    )
    .await;
    wait_job(&app, &id, Duration::from_secs(60)).await;
    let job = get(&app, &format!("/api/jobs/{id}/result")).await.json();
    assert_eq!(s, &job["series"]);
    assert_eq!(s["t"].as_array().unwrap().len(), 500);
}

/// The page asks for a step's robot figures, then for the same simulation's series: the
/// second answer is the server's kept run (`cached`), metrics and `integrator` the first's,
/// its series what a server that never ran it gives. Another robot, other simulation
/// settings or another design simulate afresh, and a run longer than the kept size is never
/// kept.
#[tokio::test]
async fn a_repeated_design_simulation_is_the_servers_kept_run() {
    let (fresh_app, _) = app();
    let (app, _) = app();
    let mut d = design("l1");
    d["rho"] = json!(0.7);
    let figures = json!({ "series": ["t"], "points": 2 });
    let charts =
        json!({ "series": ["t", "motor_torque", "end_effector_acceleration"], "points": 300 });
    let first = post(
        &app,
        "/api/design",
        &with_simulation(d.clone(), figures.clone()),
    )
    .await;
    assert_eq!(first.status, StatusCode::OK, "{}", first.text());
    let first = first.json();
    assert_eq!(first["simulation"]["cached"], false);
    let again = post(
        &app,
        "/api/design",
        &with_simulation(d.clone(), charts.clone()),
    )
    .await
    .json();
    assert_eq!(again["simulation"]["cached"], true);
    for k in ["metrics", "integrator", "command_end", "warnings"] {
        assert_eq!(again["simulation"][k], first["simulation"][k], "{k}");
    }
    let fresh = post(
        &fresh_app,
        "/api/design",
        &with_simulation(d.clone(), charts.clone()),
    )
    .await
    .json();
    assert_eq!(fresh["simulation"]["cached"], false);
    assert_eq!(again["simulation"]["series"], fresh["simulation"]["series"]);
    assert_eq!(
        again["simulation"]["metrics"],
        fresh["simulation"]["metrics"]
    );
    assert_eq!(
        again["simulation"]["series"]["t"].as_array().unwrap().len(),
        300
    );
    // What the simulation depends on, each changed alone: simulated again.
    let mut other_design = d.clone();
    other_design["rho"] = json!(0.71);
    let changed = [
        (other_design, figures.clone()),
        (
            d.clone(),
            json!({ "series": ["t"], "points": 2, "robot": { "k5": 3.1 } }),
        ),
        (
            d.clone(),
            json!({ "series": ["t"], "points": 2, "controller": { "kp": [2000.0, 2000.0] } }),
        ),
        (
            d.clone(),
            json!({ "series": ["t"], "points": 2, "simulation": { "duration": 5.0 } }),
        ),
    ];
    for (i, (design, sim)) in changed.into_iter().enumerate() {
        let r = post(&app, "/api/design", &with_simulation(design, sim)).await;
        assert_eq!(r.status, StatusCode::OK, "change {i}: {}", r.text());
        assert_eq!(r.json()["simulation"]["cached"], false, "change {i}");
    }
    // 8 s at every control sample: 16001 samples are kept, 24001 (12 s) are not.
    for (duration, kept) in [(8.0, true), (12.0, false)] {
        let sim = json!({ "series": ["t"], "points": 2, "simulation": { "duration": duration, "decimation": 1 } });
        post(
            &app,
            "/api/design",
            &with_simulation(d.clone(), sim.clone()),
        )
        .await;
        let r = post(&app, "/api/design", &with_simulation(d.clone(), sim))
            .await
            .json();
        assert_eq!(r["simulation"]["cached"], kept, "{duration} s");
    }
}

#[tokio::test]
async fn bad_simulation_input_names_its_field() {
    let (app, _) = app();
    let cases = [
        (
            json!({ "robot": { "p1": -1 } }),
            "output.simulation.robot.p1",
        ),
        (
            json!({ "series": ["t", "t"] }),
            "output.simulation.series[1]",
        ),
        (json!({ "points": 1 }), "output.simulation.points"),
        (json!({ "bogus": 1 }), "output.simulation.bogus"),
        (
            json!({ "simulation": { "duration": 1.5 } }),
            "output.simulation.simulation.duration",
        ),
        (
            json!({ "controller": { "sample_rate": 0 } }),
            "output.simulation.controller.sample_rate",
        ),
        // 60 s at 3 RK4 steps a period: 3.6e5 steps, over the design simulation's budget.
        (
            json!({ "simulation": { "duration": 60, "step": 1e-4 } }),
            "output.simulation.simulation.duration",
        ),
    ];
    for (sim, field) in cases {
        let r = post(
            &app,
            "/api/design",
            &with_simulation(design("l1"), sim.clone()),
        )
        .await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{sim}: {}",
            r.text()
        );
        assert_eq!(r.error().1.as_deref(), Some(field), "{sim}: {}", r.text());
    }
    // The design's own field, at the top of the body, against a robot that states another
    // belt ratio.
    let mut d = design("l1");
    d["gear_ratio"] = json!(4);
    let sim = json!({ "robot": { "gear_ratio": 5 } });
    let r = post(&app, "/api/design", &with_simulation(d, sim)).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(r.error().1.as_deref(), Some("gear_ratio"));
    // A CSV is the whole table: no simulation in it.
    let r = post(
        &app,
        "/api/design?format=csv",
        &json!({ "basis": "ramped_sinusoid", "method": "l1", "output": { "simulation": {} } }),
    )
    .await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(r.error().1.as_deref(), Some("output"));
}

#[tokio::test]
async fn the_schema_and_the_defaults_carry_the_design_simulation() {
    let (app, _) = app();
    let doc = get(&app, "/api/openapi.json").await.json();
    let s = &doc["components"]["schemas"];
    assert_eq!(
        s["Output"]["properties"]["simulation"]["$ref"],
        "#/components/schemas/DesignSimulation"
    );
    let points = &s["DesignSimulation"]["properties"]["points"];
    assert_eq!(points["minimum"], 2, "{points}");
    assert_eq!(points["maximum"], 20001, "{points}");
    assert!(s["DesignAnswer"].is_object());
    let d = get(&app, "/api/defaults").await.json();
    assert_eq!(d["server"]["budget"]["design_simulation_steps"], 2.4e5);
}

/// One belt ratio (docs/api.md *One belt ratio*): a design answer's simulation robot that
/// leaves `gear_ratio` out takes the design's, and a design that leaves it out takes the
/// robot's. Either answer is the one with the ratio stated on both sides, and differs from
/// the default ratio's.
#[tokio::test]
async fn the_belt_ratio_stated_on_one_side_is_the_other_sides() {
    let (app, _) = app();
    let answer = |design_ratio: Option<f64>, robot_ratio: Option<f64>| {
        let mut d = design("l1");
        let mut robot = json!({});
        if let Some(r) = design_ratio {
            d["gear_ratio"] = json!(r);
        }
        if let Some(r) = robot_ratio {
            robot["gear_ratio"] = json!(r);
        }
        with_simulation(d, json!({ "robot": robot }))
    };
    let both = post(&app, "/api/design", &answer(Some(4.0), Some(4.0))).await;
    assert_eq!(both.status, StatusCode::OK, "{}", both.text());
    let both = both.json();
    for (design_ratio, robot_ratio) in [(Some(4.0), None), (None, Some(4.0))] {
        let r = post(&app, "/api/design", &answer(design_ratio, robot_ratio)).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        let r = r.json();
        assert_eq!(
            r["simulation"]["metrics"], both["simulation"]["metrics"],
            "{design_ratio:?} {robot_ratio:?}"
        );
    }
    let default = post(&app, "/api/design", &answer(None, None)).await.json();
    assert_ne!(
        default["simulation"]["metrics"], both["simulation"]["metrics"],
        "a ratio of 4 moves the motors otherwise than the default 5"
    );
    // The same on POST /api/simulate, whose design and robot are sections side by side.
    let mut metrics = Vec::new();
    for (design_ratio, robot_ratio) in
        [(Some(4.0), Some(4.0)), (Some(4.0), None), (None, Some(4.0))]
    {
        let mut body = json!({ "design": design("l1"), "robot": {}, "output": { "series": [] } });
        if let Some(r) = design_ratio {
            body["design"]["gear_ratio"] = json!(r);
        }
        if let Some(r) = robot_ratio {
            body["robot"]["gear_ratio"] = json!(r);
        }
        let id = start_job(&app, "/api/simulate", &body).await;
        let views = wait_job(&app, &id, Duration::from_secs(60)).await;
        assert_eq!(views.last().unwrap()["status"], "done", "{body}");
        metrics.push(get(&app, &format!("/api/jobs/{id}/result")).await.json()["metrics"].clone());
    }
    assert_eq!(metrics[0], both["simulation"]["metrics"]);
    assert!(metrics.iter().all(|m| *m == metrics[0]), "{metrics:?}");
}
