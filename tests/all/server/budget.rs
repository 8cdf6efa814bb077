//! Issue 10, items 2–4: a request's cost is checked against the budget before any work;
//! synchronous work stops when its client leaves or its time is up; cheap requests never
//! wait behind expensive ones; a valid spectrum never answers 500.

use std::time::{Duration, Instant};

use axum::http::StatusCode;
use cmdshape::budget::Budget;
use cmdshape::server::{Config, HttpLimits};
use serde_json::{Value, json};

use crate::server::common::*;

/// The 110-byte request whose response was 604 MB.
fn huge_design() -> Value {
    json!({"basis": "ramped_sinusoid", "method": "l1", "move_time": 60, "sample_rate": 20000,
           "displacement": [1.2, 1.2, 1.2, 1.2, 1.2, 1.2, 1.2, 1.2]})
}

/// A posted profile of `n` samples at 1 kHz, with short numbers so that 50 000 samples (the
/// issue's profile) fit the body limit.
fn profile(n: usize) -> Value {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
    let a: Vec<f64> = (0..n)
        .map(|k| ((k * 7) % 100) as f64 / 10.0 - 5.0)
        .collect();
    json!({"profile": {"t": t, "a": a}})
}

#[tokio::test]
async fn a_design_whose_response_is_over_the_memory_budget_is_a_422() {
    let (app, state) = app();
    let r = post(&app, "/api/design", &huge_design()).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(
        r.error(),
        ("over_budget".into(), Some("sample_rate".into()))
    );
    let message = r.json()["error"]["message"].as_str().unwrap().to_string();
    // The fields, the cost (1 200 001 samples × 27 columns) and the budget.
    for part in [
        "sample_rate",
        "move_time",
        "8 joints",
        "3.2400e7",
        "4.0000e6",
    ] {
        assert!(message.contains(part), "{part}: {message}");
    }
    // Nested, the field path names the nesting.
    for (uri, body) in [
        ("/api/spectrum", json!({"design": huge_design()})),
        ("/api/sensitivity", json!({"design": huge_design()})),
        // The robot has two joints: 40 s at 20 kHz is 7.2e6 values.
        (
            "/api/simulate",
            json!({"design": {"basis": "ramped_sinusoid", "method": "l1", "move_time": 40,
                              "sample_rate": 20000},
                   "simulation": {"duration": 50}}),
        ),
    ] {
        let r = post(&app, uri, &body).await;
        assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{uri}");
        assert_eq!(
            r.error(),
            ("over_budget".into(), Some("design.sample_rate".into())),
            "{uri}"
        );
    }
    assert_eq!(state.computations_running(), 0);
    assert_eq!(state.jobs.pending_count(), 0);
    // The budget is published.
    let d = get(&app, "/api/defaults").await.json();
    assert_eq!(d["server"]["budget"]["response_values"], 4.0e6);
}

#[tokio::test]
async fn a_long_profiles_spectrum_and_a_huge_sweep_are_over_the_cpu_budget() {
    let (app, _) = app();
    let body = profile(50_000);
    assert!(body.to_string().len() < 1 << 20);
    let r = post(&app, "/api/spectrum", &body).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(r.error(), ("over_budget".into(), Some("profile.t".into())));
    // Fewer frequencies bring it under the budget: 2000 samples × (16 + 2 × 212).
    let mut small = profile(2000);
    small["points"] = json!(16);
    let r = post(&app, "/api/spectrum", &small).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    // 500 ρ × 2 fits × 20000 × 60 × 16 segments of versine.
    let sweep = json!({
        "design": {"basis": "versine", "method": "l1", "harmonics": 60, "grid_points": 20000,
                   "segments": 16},
        "points": 500, "methods": ["l1", "constrained_l2"]
    });
    let r = post(&app, "/api/sweep", &sweep).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(r.error(), ("over_budget".into(), Some("points".into())));
}

/// Issue 10, item 4: steps of 5e-324 s made the slopes infinite and the answer a 500.
#[tokio::test]
async fn a_profile_with_subnormal_steps_is_a_422_not_a_500() {
    let (app, _) = app();
    let r = post(
        &app,
        "/api/spectrum",
        &json!({"profile": {"t": [0, 5e-324], "a": [1e9, -1e9]}}),
    )
    .await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(
        r.error(),
        ("invalid_parameter".into(), Some("profile.t[1]".into()))
    );
    // The shortest step accepted gives finite numbers.
    let r = post(
        &app,
        "/api/spectrum",
        &json!({"profile": {"t": [0, 1e-9], "a": [1e9, -1e9]}}),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
}

/// Poll `f` until it holds (bounded: the test fails instead of hanging).
async fn until(what: &str, f: impl Fn() -> bool) {
    let start = Instant::now();
    while !f() {
        assert!(start.elapsed() < Duration::from_secs(120), "never: {what}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// A server whose budget lets a spectrum run for minutes, with one expensive slot.
fn unbudgeted(request_timeout: Duration) -> Config {
    Config {
        max_concurrent_compute: 1,
        budget: Budget {
            spectrum_work: 1e15,
            ..Budget::default()
        },
        http: HttpLimits {
            request_timeout,
            ..HttpLimits::default()
        },
        ..Config::default()
    }
}

/// Issue 10, item 3: the spectrum of four posted profiles whose clients left kept the
/// server busy, and a `zv` design waited for a slot. Now the work stops with its client,
/// and the cheap design never waits.
#[tokio::test]
async fn synchronous_work_stops_when_its_client_leaves_and_cheap_work_never_waits() {
    let (app, state) = app_with(unbudgeted(Duration::from_secs(600)));
    let mut body = profile(50_000);
    body["points"] = json!(20001);
    let heavy = {
        let app = app.clone();
        tokio::spawn(async move { post(&app, "/api/spectrum", &body).await })
    };
    until("the spectrum runs", || state.computations_running() == 1).await;
    // The only expensive slot is taken: a cheap design is answered all the same, while the
    // spectrum still runs.
    let r = post(&app, "/api/design", &design("zv")).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_eq!(state.computations_running(), 1, "the spectrum ended early");
    // The client leaves: the spectrum stops (it would run for minutes).
    heavy.abort();
    until("the spectrum stops", || state.computations_running() == 0).await;
    assert!(heavy.await.is_err_and(|e| e.is_cancelled()));
}

#[tokio::test]
async fn synchronous_work_past_the_request_timeout_is_stopped_and_a_503() {
    let (app, state) = app_with(unbudgeted(Duration::from_millis(300)));
    let mut body = profile(50_000);
    body["points"] = json!(20001);
    let r = post(&app, "/api/spectrum", &body).await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.error().0, "request_timeout");
    until("the spectrum stops", || state.computations_running() == 0).await;
}

/// The same over a real socket: hyper notices the closed connection while the spectrum
/// runs, drops the handler, and the computation stops.
#[tokio::test]
async fn a_spectrum_stops_when_its_tcp_client_closes_the_connection() {
    use tokio::io::AsyncWriteExt;
    let state = cmdshape::server::AppState::new(unbudgeted(Duration::from_secs(600)));
    let server = tokio::spawn(cmdshape::server::serve(
        "127.0.0.1:0".parse().unwrap(),
        state.clone(),
    ));
    until("the server is bound", || state.bound().is_some()).await;
    let addr = state.bound().unwrap();
    let mut body = profile(50_000);
    body["points"] = json!(20001);
    let body = body.to_string();
    let mut stream = tokio::net::TcpStream::connect(addr).await.unwrap();
    let head = format!(
        "POST /api/spectrum HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    stream.write_all(body.as_bytes()).await.unwrap();
    until("the spectrum runs", || state.computations_running() == 1).await;
    drop(stream);
    until("the spectrum stops", || state.computations_running() == 0).await;
    server.abort();
}
