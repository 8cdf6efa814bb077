//! The robot endpoints: simulation jobs, simulating sweeps, modes, defaults.

use std::time::Duration;

use axum::http::StatusCode;
use serde_json::{Value, json};

use cmdshape::server::JobLimits;

use crate::server::common::*;

#[tokio::test]
async fn a_simulation_job_of_a_design() {
    let (app, _) = app();
    let id = start_job(&app, "/api/simulate", &json!({ "design": design("l1") })).await;
    let seen = wait_job(&app, &id, Duration::from_secs(60)).await;
    let last = seen.last().unwrap();
    assert_eq!(last["status"], "done", "{last}");
    assert_eq!(last["kind"], "simulate");
    assert_eq!(last["progress"], 1.0);
    let result = &last["result"];
    for key in [
        "a_rv",
        "delta_xy",
        "link_deviation",
        "settling_time",
        "peak_torque",
        "saturated_time",
    ] {
        assert!(!result["metrics"][key].is_null(), "no metrics.{key}");
    }
    // 6 s at 200 Hz.
    let n = result["series"]["t"].as_array().unwrap().len();
    assert_eq!(n, 1201);

    let (head, rows) = get_csv(
        &app,
        &format!("/api/jobs/{id}/result?format=csv"),
        "simulation",
    )
    .await;
    assert_eq!(
        head,
        [
            "time_s",
            "motor1_desired_rad",
            "motor2_desired_rad",
            "motor1_actual_rad",
            "motor2_actual_rad",
            "motor1_torque_nm",
            "motor2_torque_nm",
            "link1_angle_rad",
            "link2_angle_rad",
            "link1_acceleration_rad_s2",
            "link2_acceleration_rad_s2",
            "end_effector_acceleration_m_s2",
            "end_effector_acceleration_exact_m_s2",
        ]
    );
    assert_eq!(rows.len(), n);
    let s = &result["series"];
    let cols: [&Value; 13] = [
        &s["t"],
        &s["motor_desired"][0],
        &s["motor_desired"][1],
        &s["motor_actual"][0],
        &s["motor_actual"][1],
        &s["motor_torque"][0],
        &s["motor_torque"][1],
        &s["link_angle"][0],
        &s["link_angle"][1],
        &s["link_acceleration"][0],
        &s["link_acceleration"][1],
        &s["end_effector_acceleration"],
        &s["end_effector_acceleration_exact"],
    ];
    for (k, row) in rows.iter().enumerate() {
        for (c, cell) in row.iter().enumerate() {
            assert_eq!(cell.parse::<f64>().unwrap(), cols[c][k].as_f64().unwrap());
        }
    }
}

#[tokio::test]
async fn a_simulation_job_of_a_posted_trajectory() {
    let (app, _) = app();
    // A design's own trajectory at 200 Hz keeps the body small.
    let mut d = design("l1");
    d["sample_rate"] = json!(200.0);
    let traj = post(&app, "/api/design", &d).await.json()["trajectory"].clone();
    let id = start_job(&app, "/api/simulate", &json!({ "trajectory": traj })).await;
    let last = wait_job(&app, &id, Duration::from_secs(60))
        .await
        .pop()
        .unwrap();
    assert_eq!(last["status"], "done", "{last}");
    assert!(last["result"]["metrics"]["a_rv"].as_f64().unwrap() >= 0.0);
}

#[tokio::test]
async fn bad_simulation_requests() {
    let (app, _) = app();
    let d = design("l1");
    let cases: Vec<(Value, u16, &str, Option<&str>)> = vec![
        (json!({}), 422, "invalid_parameter", Some("design")),
        (
            json!({ "design": d, "trajectory": { "t": [0.0], "acceleration": [], "velocity": [], "position": [] } }),
            422,
            "invalid_parameter",
            Some("design"),
        ),
        (
            json!({ "design": d, "robot": { "p1": -1.0 } }),
            422,
            "invalid_parameter",
            Some("robot.p1"),
        ),
        (
            json!({ "design": d, "robot": { "zz": 1.0 } }),
            422,
            "unknown_field",
            Some("robot.zz"),
        ),
        (
            json!({ "design": d, "controller": { "kp": [0.0, 1.0] } }),
            422,
            "invalid_parameter",
            Some("controller.kp[0]"),
        ),
        (
            json!({ "design": d, "controller": { "velocity": "psychic" } }),
            422,
            "unknown_variant",
            Some("controller.velocity"),
        ),
        (
            json!({ "design": d, "simulation": { "duration": 500.0 } }),
            422,
            "invalid_parameter",
            Some("simulation.duration"),
        ),
        (
            json!({ "design": d, "simulation": { "decimation": "often" } }),
            422,
            "invalid_type",
            Some("simulation.decimation"),
        ),
        (
            json!({ "design": { "basis": "ramped_sinusoid", "method": "l1", "rho": -1.0 } }),
            422,
            "invalid_parameter",
            Some("design.rho"),
        ),
        (
            json!({ "design": { "basis": "ramped_sinusoid", "method": "l1", "displacement": [1.0] } }),
            422,
            "invalid_parameter",
            Some("design.displacement"),
        ),
        (
            json!({ "design": { "basis": "ramped_sinusoid", "method": "l1", "gear_ratio": 4.0 },
                    "robot": { "gear_ratio": 5.0 } }),
            422,
            "invalid_parameter",
            Some("design.gear_ratio"),
        ),
        (
            json!({ "trajectory": { "t": [0.0, 1.0], "acceleration": [[0.0, 0.0]] } }),
            422,
            "missing_field",
            Some("trajectory.velocity"),
        ),
        (
            json!({ "trajectory": {
                "t": [0.0, 1.0, 2.0],
                "acceleration": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
                "velocity": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
                "position": [[0.0, 0.0, 0.0], [0.0, 0.0]]
            } }),
            422,
            "invalid_parameter",
            Some("trajectory.position[1]"),
        ),
    ];
    for (body, status, code, field) in cases {
        let r = post(&app, "/api/simulate", &body).await;
        let (c, f) = r.error();
        assert_eq!(
            (r.status.as_u16(), c.as_str(), f.as_deref()),
            (status, code, field),
            "{body}"
        );
    }
}

/// What needs the move and the controller together is a 422 at submit too, with its field,
/// for a design and for a posted trajectory alike: no job is created.
#[tokio::test]
async fn bad_combined_simulation_requests_are_refused_at_submit() {
    let (app, state) = app();
    let d = design("l1");
    let hold = json!({
        "t": [0.0, 3.0],
        "acceleration": [[0.0, 0.0], [0.0, 0.0]],
        "velocity": [[0.0, 0.0], [0.0, 0.0]],
        "position": [[0.0, 0.0], [0.0, 0.0]]
    });
    let cases: Vec<(Value, &str)> = vec![
        // The benchmark move lasts 2 s.
        (
            json!({ "design": d, "simulation": { "duration": 1.0 } }),
            "simulation.duration",
        ),
        (
            json!({ "design": d, "simulation": { "duration": 2.0 } }),
            "simulation.duration",
        ),
        (
            json!({ "trajectory": hold, "simulation": { "duration": 3.0 } }),
            "simulation.duration",
        ),
        (
            json!({ "design": d, "simulation": { "duration": 120.0, "step": 1e-6 } }),
            "simulation.step",
        ),
        (
            json!({ "design": d, "robot": { "friction": "smoothed", "coulomb_velocity_scale": 1e-5 } }),
            "simulation.step",
        ),
        (
            json!({ "trajectory": hold, "simulation": { "duration": 120.0, "decimation": 1 } }),
            "simulation.decimation",
        ),
        (
            json!({ "design": d, "simulation": { "accelerometer_bandwidth_hz": 1000.0 } }),
            "simulation.accelerometer_bandwidth_hz",
        ),
    ];
    for (body, field) in cases {
        let r = post(&app, "/api/simulate", &body).await;
        let (code, f) = r.error();
        assert_eq!(
            (r.status.as_u16(), code.as_str(), f.as_deref()),
            (422, "invalid_parameter", Some(field)),
            "{body}"
        );
    }
    assert_eq!(state.jobs.pending_count(), 0);
}

/// A simulation of about 1 s of CPU: 120 s simulated, 20 RK4 steps per control period
/// (4.8e6 steps, just under the core's limit).
fn long_simulation() -> Value {
    json!({
        "design": design("l1"),
        "simulation": { "duration": 120.0, "step": 2.5e-5, "decimation": 100 }
    })
}

#[tokio::test]
async fn a_simulation_jobs_progress_rises_to_one() {
    let (app, _) = app();
    let id = start_job(&app, "/api/simulate", &long_simulation()).await;
    let seen = wait_job(&app, &id, Duration::from_secs(120)).await;
    let last = seen.last().unwrap();
    assert_eq!(last["status"], "done", "{last}");
    let progress: Vec<f64> = seen
        .iter()
        .map(|v| v["progress"].as_f64().unwrap())
        .collect();
    assert!(progress.windows(2).all(|w| w[0] <= w[1]), "{progress:?}");
    assert_eq!(*progress.last().unwrap(), 1.0);
    assert!(
        progress.iter().any(|&p| p > 0.0 && p < 1.0),
        "no progress between 0 and 1 seen: {progress:?}"
    );
    assert_eq!(
        last["result"]["series"]["t"].as_array().unwrap().len(),
        2401
    );
}

#[tokio::test]
async fn cancel_stops_a_running_simulation() {
    let (app, _) = app_with_jobs(JobLimits {
        max_running: 1,
        ..JobLimits::default()
    });
    let id = start_job(&app, "/api/simulate", &long_simulation()).await;
    let url = format!("/api/jobs/{id}");
    // Wait until it has simulated some of its time.
    loop {
        let v = get(&app, &url).await.json();
        assert_ne!(v["status"], "done", "finished before the cancel: {v}");
        if v["progress"].as_f64().unwrap() > 0.0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let r = delete(&app, &url).await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(r.json()["status"], "cancelled");
    let at_cancel = r.json()["progress"].as_f64().unwrap();
    assert!(at_cancel < 1.0, "{at_cancel}");
    // With one run slot, the next job runs only once the cancelled work has returned.
    let next = start_job(&app, "/api/simulate", &json!({ "design": design("l1") })).await;
    let done = wait_job(&app, &next, Duration::from_secs(60)).await;
    assert_eq!(done.last().unwrap()["status"], "done");
    // It stopped short of the end (how soon after the cancel is the hook's granularity, not
    // asserted), and it stays where it stopped while other work runs.
    let v = get(&app, &url).await.json();
    assert_eq!(v["status"], "cancelled");
    assert!(v["result"].is_null() && v["error"].is_null(), "{v}");
    let stopped = v["progress"].as_f64().unwrap();
    assert!(
        stopped >= at_cancel && stopped < 1.0,
        "progress {at_cancel} at the cancel, {stopped} after"
    );
    let again = start_job(&app, "/api/simulate", &json!({ "design": design("l1") })).await;
    wait_job(&app, &again, Duration::from_secs(60)).await;
    assert_eq!(get(&app, &url).await.json()["progress"], v["progress"]);
    let r = get(&app, &format!("{url}/result")).await;
    assert_eq!(r.error().0, "job_cancelled");
}

#[tokio::test]
async fn a_simulating_sweep_finds_the_least_residual_vibration() {
    let (app, _) = app();
    let body = json!({
        "design": design("l1"),
        "rho_min": 1e-2, "rho_max": 10.0, "points": 3,
        "methods": ["l1", "bang_bang"],
        "simulate": true,
        "target": { "kind": "least_residual_vibration" }
    });
    let id = start_job(&app, "/api/sweep", &body).await;
    let last = wait_job(&app, &id, Duration::from_secs(120))
        .await
        .pop()
        .unwrap();
    assert_eq!(last["status"], "done", "{last}");
    let result = &last["result"];
    assert_eq!(result["simulated"], true);
    let methods = result["methods"].as_array().unwrap();
    for m in methods {
        let sim = &m["simulated"];
        assert_eq!(sim["a_rv"].as_array().unwrap().len(), 3);
        assert!(
            sim["error"].as_array().unwrap().iter().all(Value::is_null),
            "{sim}"
        );
    }
    // The thesis' result: shaping leaves less residual vibration than the bang-bang.
    let best = &result["best"];
    assert_eq!(best["method"], "l1", "{result}");
    let bang = methods[1]["simulated"]["a_rv"][0].as_f64().unwrap();
    assert!(
        best["value"].as_f64().unwrap() < bang / 2.0,
        "{best} vs bang-bang {bang}"
    );
    let r = get(&app, &format!("/api/jobs/{id}/result?format=csv")).await;
    let (head, rows) = parse_csv(&r.text());
    assert!(head.contains(&"a_rv_m_s2".to_string()), "{head:?}");
    assert_eq!(rows.len(), 6);
    // Unsettled is a state: every row's `settled` is the JSON's, beside its settling time.
    let col = |name: &str| head.iter().position(|h| h == name).expect(name);
    let (settled, ts) = (col("settled"), col("settling_time_s"));
    let per_method = rows.len() / methods.len();
    for (i, row) in rows.iter().enumerate() {
        let sim = &methods[i / per_method]["simulated"];
        let k = i % per_method;
        assert_eq!(
            row[settled],
            sim["settled"][k].to_string(),
            "row {i}: {row:?}"
        );
        let t: f64 = row[ts].parse().unwrap();
        assert_eq!(t, sim["settling_time"][k].as_f64().unwrap(), "row {i}");
    }
}

#[tokio::test]
async fn modes_at_one_angle_and_as_a_table() {
    let (app, _) = app();
    let r = get(&app, "/api/modes?theta2=0").await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    let w1 = v["undamped"][0].as_f64().unwrap();
    let w2 = v["undamped"][1].as_f64().unwrap();
    // The reference values (docs/method.md §4.2) at θ2 = 0: 3.63 and 16.73 rad/s.
    assert!((w1 - 3.63).abs() < 0.05 && (w2 - 16.73).abs() < 0.1, "{v}");

    let r = get(&app, "/api/modes?from=0&to=3.141592653589793&points=5").await;
    let v = r.json();
    assert_eq!(v["theta2"].as_array().unwrap().len(), 5);
    assert_eq!(v["damped"][1].as_array().unwrap().len(), 5);
    let r = get(&app, "/api/modes?theta2=0,1,2").await;
    assert_eq!(r.json()["theta2"], json!([0.0, 1.0, 2.0]));
    let r = get(&app, "/api/modes").await;
    assert_eq!(r.json()["theta2"].as_array().unwrap().len(), 33);

    let (head, rows) = get_csv(&app, "/api/modes?theta2=0,1,2&format=csv", "modes").await;
    assert_eq!(head[0], "theta2_rad");
    assert_eq!(head.len(), 7);
    assert_eq!(rows.len(), 3);

    for (q, code, field) in [
        ("theta2=abc", "invalid_parameter", "theta2"),
        ("theta2=0,x", "invalid_parameter", "theta2[1]"),
        ("theta2=1e9", "invalid_parameter", "theta2"),
        ("points=1", "invalid_parameter", "points"),
        ("points=-3", "invalid_parameter", "points"),
        ("from=zero", "invalid_parameter", "from"),
        ("theta2=1&from=0", "invalid_parameter", "theta2"),
        ("kp=-5", "invalid_parameter", "kp"),
        ("omega=1", "unknown_parameter", "omega"),
    ] {
        let r = get(&app, &format!("/api/modes?{q}")).await;
        assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{q}");
        assert_eq!(
            r.error(),
            (code.to_string(), Some(field.to_string())),
            "{q}"
        );
    }
}

#[tokio::test]
async fn defaults_give_the_benchmark_the_robot_and_the_limits() {
    let (app, _) = app();
    let v = get(&app, "/api/defaults").await.json();
    assert_eq!(v["design"]["basis"], "ramped_sinusoid");
    assert_eq!(v["design"]["method"], "l1");
    assert_eq!(v["design"]["harmonics"], 20);
    assert_eq!(v["design"]["grid_points"], 2000);
    assert_eq!(v["robot"]["gear_ratio"], 5.0);
    let chosen = v["chosen_defaults"].as_array().unwrap();
    assert!(!chosen.is_empty());
    assert!(
        chosen
            .iter()
            .all(|c| c["reason"].as_str().is_some_and(|r| r.len() > 10))
    );
    assert_eq!(v["server"]["body_limit_bytes"], 1 << 20);
    assert_eq!(v["server"]["jobs"]["max_pending"], 16);
    assert_eq!(v["server"]["jobs"]["max_pending_light"], 16);
    assert_eq!(v["server"]["jobs"]["max_running_light"], 2);
    assert_eq!(v["server"]["budget"]["light_job_steps"], 2.4e5);
    assert_eq!(v["sweep"]["points_max"], 500);
    // The benchmark design request is accepted as it is.
    let r = post(&app, "/api/design", &v["design"]).await;
    assert_eq!(r.status, StatusCode::OK);
}
