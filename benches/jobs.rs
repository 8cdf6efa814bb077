//! The jobs' lanes (docs/api.md, *Jobs*): how long a short job, the benchmark `l1` move's
//! simulation (`POST /api/simulate`), takes from its POST to `done`, through the router in
//! this process:
//!
//! - **idle**: nothing else queued;
//! - **lanes**: while long sweeps fill the expensive lane (16 queued or running, 2 of them on
//!   both cores);
//! - **one lane**: every job in the expensive lane (`budget.light_job_steps` and
//!   `budget.light_work` 0, as the registry was before the lanes), two long sweeps queued
//!   just before it: it waits for a run slot behind them.
//!
//! A long sweep here is 60 simulated closed-form points, tenths of a second; the one-lane
//! wait is however long the jobs ahead take (a sweep the budget allows runs for minutes).
//!
//! `JOBS_RUNS` short jobs per phase (default 20, at most 200; the one-lane phase takes a
//! fifth of them, each behind sweeps of its own). Prints the median, p90 and max of each
//! phase and the ratio of the medians to the idle one.

use std::time::{Duration, Instant};

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use cmdshape::budget::Budget;
use cmdshape::server::{AppState, Config, router};
use cmdshape::shaping::{Basis, DesignRequest, Method};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

async fn call(app: &Router, method: &str, uri: &str, body: Option<&Value>) -> (StatusCode, Value) {
    let req = Request::builder()
        .method(method)
        .uri(uri)
        .header(header::HOST, "localhost")
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.map_or_else(Body::empty, |b| Body::from(b.to_string())))
        .unwrap();
    let res = app.clone().oneshot(req).await.unwrap();
    let status = res.status();
    let bytes = res.into_body().collect().await.unwrap().to_bytes();
    (
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    )
}

/// POST a job: its id, or the refusal's status and error message.
async fn submit(app: &Router, uri: &str, body: &Value) -> Result<String, String> {
    let (status, v) = call(app, "POST", uri, Some(body)).await;
    if status == StatusCode::ACCEPTED {
        Ok(v["id"].as_str().unwrap().to_string())
    } else {
        Err(format!("{status}: {}", v["error"]["message"]))
    }
}

/// From the POST of `body` to the job's `done` (polled every millisecond).
async fn time_to_done(app: &Router, body: &Value) -> Duration {
    let t0 = Instant::now();
    let id = submit(app, "/api/simulate", body)
        .await
        .unwrap_or_else(|e| panic!("the short job was refused: {e}"));
    loop {
        let (_, v) = call(app, "GET", &format!("/api/jobs/{id}"), None).await;
        match v["status"].as_str() {
            Some("done") => return t0.elapsed(),
            Some("queued" | "running") => tokio::time::sleep(Duration::from_millis(1)).await,
            other => panic!("the short job ended {other:?}: {v}"),
        }
    }
}

fn summary(name: &str, mut times: Vec<Duration>, idle_median: Option<f64>) -> f64 {
    times.sort();
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let at = |p: f64| ms(times[((times.len() - 1) as f64 * p).round() as usize]);
    let median = at(0.5);
    let ratio = idle_median.map_or(String::new(), |i| format!(", {:.1}× idle", median / i));
    println!(
        "{name:>9}: {} jobs, median {median:.1} ms, p90 {:.1} ms, max {:.1} ms{ratio}",
        times.len(),
        at(0.9),
        ms(*times.last().unwrap())
    );
    median
}

fn main() {
    let runs = std::env::var("JOBS_RUNS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or(20)
        .clamp(5, 200);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    let design =
        serde_json::to_value(DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1)).unwrap();
    let short = json!({ "design": design });
    // 60 points, each designed and simulated: tenths of a second.
    let long = json!({
        "design": design, "points": 60, "methods": ["closed_form"], "simulate": true
    });
    rt.block_on(async {
        let app = router(AppState::new(Config::default()));
        // A first job warms the caches (the design, the grid).
        time_to_done(&app, &short).await;
        let mut idle = Vec::new();
        for _ in 0..runs {
            idle.push(time_to_done(&app, &short).await);
        }
        let idle_median = summary("idle", idle, None);

        let mut sweeps = Vec::new();
        let refused = loop {
            match submit(&app, "/api/sweep", &long).await {
                Ok(id) => sweeps.push(id),
                Err(e) => break e,
            }
        };
        println!(
            "    lanes: {} long sweeps queued or running, the next refused ({refused})",
            sweeps.len()
        );
        let mut lanes = Vec::new();
        for _ in 0..runs {
            lanes.push(time_to_done(&app, &short).await);
        }
        summary("lanes", lanes, Some(idle_median));
        for id in sweeps.drain(..) {
            call(&app, "DELETE", &format!("/api/jobs/{id}"), None).await;
        }

        let one_lane = router(AppState::new(Config {
            budget: Budget {
                light_work: 0.0,
                light_job_steps: 0.0,
                ..Budget::default()
            },
            ..Config::default()
        }));
        time_to_done(&one_lane, &short).await;
        let mut behind = Vec::new();
        for _ in 0..(runs / 5).max(1) {
            let ahead = [
                submit(&one_lane, "/api/sweep", &long).await,
                submit(&one_lane, "/api/sweep", &long).await,
            ];
            behind.push(time_to_done(&one_lane, &short).await);
            for id in ahead.into_iter().flatten() {
                call(&one_lane, "DELETE", &format!("/api/jobs/{id}"), None).await;
            }
        }
        summary("one lane", behind, Some(idle_median));
    });
}
