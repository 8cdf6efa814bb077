//! The job system through the sweep endpoint: progress, results, cancel, the queue limit,
//! eviction, server-sent events, and a panicking job.

use std::time::{Duration, Instant};

use axum::http::{StatusCode, header};
use cmdshape::server::{JobKind, JobLimits, Lane};
use cmdshape::study::SweepResult;
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

use crate::server::common::*;

/// A sweep that takes a while on two cores (three methods × 500 points).
fn long_sweep() -> Value {
    json!({
        "design": design("l1"),
        "rho_min": 1e-5, "rho_max": 1e2, "points": 500,
        "methods": ["l1", "constrained_l2", "closed_form"]
    })
}

/// Wait until the job runs and has made some progress (or panic after 30 s).
async fn wait_running(app: &axum::Router, id: &str) {
    let t0 = Instant::now();
    loop {
        let v = get(app, &format!("/api/jobs/{id}")).await.json();
        if v["status"] == "running" && v["progress"].as_f64().unwrap() > 0.0 {
            return;
        }
        assert!(t0.elapsed() < Duration::from_secs(30), "{v}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

fn quick_sweep() -> Value {
    json!({ "design": design("closed_form"), "points": 3 })
}

/// A sweep of a tenth of a second whose fit work (60 `l1` fits) puts it in the jobs'
/// expensive lane.
fn short_heavy_sweep() -> Value {
    json!({ "design": design("l1"), "points": 60 })
}

/// The lane of a job's view.
async fn lane_of(app: &axum::Router, id: &str) -> String {
    let v = get(app, &format!("/api/jobs/{id}")).await.json();
    v["lane"].as_str().unwrap().to_string()
}

#[tokio::test]
async fn a_sweep_job_reports_rising_progress_then_its_result() {
    let (app, _) = app();
    let body = json!({
        "design": design("l1"),
        "rho_min": 1e-4, "rho_max": 1e2, "points": 120,
        "methods": ["l1", "closed_form", "zv"],
        "target": { "kind": "max_peak_acceleration", "value": 150.0 }
    });
    let id = start_job(&app, "/api/sweep", &body).await;
    let seen = wait_job(&app, &id, Duration::from_secs(120)).await;
    let last = seen.last().unwrap();
    assert_eq!(last["status"], "done", "{last}");
    assert_eq!(last["kind"], "sweep");
    let progress: Vec<f64> = seen
        .iter()
        .map(|v| v["progress"].as_f64().unwrap())
        .collect();
    assert!(progress.windows(2).all(|w| w[0] <= w[1]), "{progress:?}");
    assert_eq!(*progress.last().unwrap(), 1.0);
    let result = &last["result"];
    assert_eq!(result["rho"].as_array().unwrap().len(), 120);
    let methods = result["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 3);
    for m in methods {
        assert_eq!(m["gamma"].as_array().unwrap().len(), 120);
    }
    assert_eq!(methods[2]["rho_independent"], true);
    // The best point is under the cap and no other point under it attenuates more.
    let best = &result["best"];
    assert!(best.is_object(), "{result}");
    let mi = methods
        .iter()
        .position(|m| m["method"] == best["method"])
        .unwrap();
    let k = best["index"].as_u64().unwrap() as usize;
    assert!(methods[mi]["peak_acceleration"][k].as_f64().unwrap() <= 150.0);
    for m in methods {
        for j in 0..120 {
            if m["peak_acceleration"][j]
                .as_f64()
                .is_some_and(|p| p <= 150.0)
            {
                assert!(
                    m["residual_magnitude_db"][j].as_f64().unwrap()
                        >= best["value"].as_f64().unwrap()
                );
            }
        }
    }

    // The result alone, as JSON and CSV, round-trips to the same numbers.
    let r = get(&app, &format!("/api/jobs/{id}/result")).await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(
        r.header(header::CONTENT_DISPOSITION),
        Some("attachment; filename=\"cmdshape-sweep.json\"")
    );
    assert_eq!(&r.json(), result);
    let (head, rows) = get_csv(&app, &format!("/api/jobs/{id}/result?format=csv"), "sweep").await;
    assert_eq!(&head[..3], ["method", "rho", "gamma"]);
    assert_eq!(rows.len(), 3 * 120);
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    for (i, row) in rows.iter().enumerate() {
        let m = &methods[i / 120];
        let k = i % 120;
        assert_eq!(row[col("method")], m["method"].as_str().unwrap());
        assert_eq!(
            row[col("rho")].parse::<f64>().unwrap(),
            result["rho"][k].as_f64().unwrap()
        );
        for (csv_name, json_name) in [
            ("gamma", "gamma"),
            ("peak_acceleration_rad_s2", "peak_acceleration"),
            ("scaled_magnitude_db", "scaled_magnitude_db"),
            ("residual_magnitude_db", "residual_magnitude_db"),
            ("fit_error_l2", "fit_error_l2"),
            ("fit_error_l1", "fit_error_l1"),
        ] {
            let cell = &row[col(csv_name)];
            match m[json_name][k].as_f64() {
                Some(x) => assert_eq!(cell.parse::<f64>().unwrap(), x, "{csv_name} row {i}"),
                None => assert_eq!(cell, "", "{csv_name} row {i}"),
            }
        }
    }
    let r = get(&app, &format!("/api/jobs/{id}/result")).await;
    let typed: SweepResult = serde_json::from_slice(&r.body).expect("the typed result parses");
    assert_eq!(typed.rho.len(), 120);
}

#[tokio::test]
async fn cancel_stops_a_running_job_and_frees_its_slot() {
    let (app, _) = app_with_jobs(JobLimits {
        max_running: 1,
        ..JobLimits::default()
    });
    let id = start_job(&app, "/api/sweep", &long_sweep()).await;
    wait_running(&app, &id).await;
    let r = delete(&app, &format!("/api/jobs/{id}")).await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(r.json()["status"], "cancelled");
    let progress_at_cancel = r.json()["progress"].as_f64().unwrap();
    assert!(progress_at_cancel < 1.0);
    // Cancelling again is harmless; the result is a 409.
    assert_eq!(
        delete(&app, &format!("/api/jobs/{id}")).await.json()["status"],
        "cancelled"
    );
    let r = get(&app, &format!("/api/jobs/{id}/result")).await;
    assert_eq!(r.status, StatusCode::CONFLICT);
    assert_eq!(r.error().0, "job_cancelled");
    // With one run slot, the next job can only run once the cancelled one has really stopped
    // (how fast is a benchmark's business on a shared machine, not this test's).
    let next = start_job(&app, "/api/sweep", &short_heavy_sweep()).await;
    assert_eq!(lane_of(&app, &next).await, "heavy");
    let seen = wait_job(&app, &next, Duration::from_secs(30)).await;
    assert_eq!(seen.last().unwrap()["status"], "done");
    // The cancelled sweep stopped short of its end and stays where it stopped.
    let v = get(&app, &format!("/api/jobs/{id}")).await.json();
    assert_eq!(v["status"], "cancelled");
    let stopped = v["progress"].as_f64().unwrap();
    assert!(
        (progress_at_cancel..1.0).contains(&stopped),
        "{progress_at_cancel} at the cancel, {stopped} after"
    );
    let again = start_job(&app, "/api/sweep", &quick_sweep()).await;
    wait_job(&app, &again, Duration::from_secs(30)).await;
    assert_eq!(
        get(&app, &format!("/api/jobs/{id}")).await.json()["progress"],
        v["progress"]
    );
}

#[tokio::test]
async fn a_full_queue_gives_429_with_retry_after() {
    let (app, _) = app_with_jobs(JobLimits {
        max_pending: 2,
        max_running: 1,
        retry_after_s: 3,
        ..JobLimits::default()
    });
    let a = start_job(&app, "/api/sweep", &long_sweep()).await;
    let b = start_job(&app, "/api/sweep", &long_sweep()).await;
    assert_eq!(
        get(&app, &format!("/api/jobs/{b}")).await.json()["status"],
        "queued"
    );
    let r = post(&app, "/api/sweep", &long_sweep()).await;
    assert_eq!(r.status, StatusCode::TOO_MANY_REQUESTS);
    assert_eq!(r.error(), ("queue_full".into(), None));
    assert_eq!(r.header(header::RETRY_AFTER), Some("3"));
    assert_eq!(
        r.json()["error"]["message"],
        "the job queue is full (2 heavy jobs queued or running); retry later"
    );
    // Cheap jobs have a queue and run slots of their own: a short sweep and a short
    // simulation run to their end while the expensive lane is full and its one slot busy.
    for (uri, body) in [
        ("/api/sweep", quick_sweep()),
        ("/api/simulate", json!({ "design": design("l1") })),
    ] {
        let id = start_job(&app, uri, &body).await;
        assert_eq!(lane_of(&app, &id).await, "light", "{uri}");
        // Taken while the expensive lane was still full.
        let r = post(&app, "/api/sweep", &long_sweep()).await;
        assert_eq!(r.status, StatusCode::TOO_MANY_REQUESTS, "{uri}");
        let seen = wait_job(&app, &id, Duration::from_secs(30)).await;
        assert_eq!(seen.last().unwrap()["status"], "done", "{uri}");
    }
    assert_eq!(lane_of(&app, &a).await, "heavy");
    // A queued job cancelled frees its place at once.
    assert_eq!(
        delete(&app, &format!("/api/jobs/{b}")).await.json()["status"],
        "cancelled"
    );
    let c = start_job(&app, "/api/sweep", &short_heavy_sweep()).await;
    assert_eq!(lane_of(&app, &c).await, "heavy");
    delete(&app, &format!("/api/jobs/{a}")).await;
    let seen = wait_job(&app, &c, Duration::from_secs(30)).await;
    assert_eq!(seen.last().unwrap()["status"], "done");
}

/// On the paused clock: the finished job's age passes only when the test advances it.
#[tokio::test(start_paused = true)]
async fn finished_jobs_are_evicted_by_count_and_by_age() {
    let (app, _) = app_with_jobs(JobLimits {
        max_finished: 1,
        finished_ttl: Duration::from_secs(60),
        ..JobLimits::default()
    });
    let first = start_job(&app, "/api/sweep", &quick_sweep()).await;
    wait_job(&app, &first, Duration::from_secs(30)).await;
    let second = start_job(&app, "/api/sweep", &quick_sweep()).await;
    wait_job(&app, &second, Duration::from_secs(30)).await;
    // Only one finished job is kept: the older one is gone.
    for uri in [
        format!("/api/jobs/{first}"),
        format!("/api/jobs/{first}/result"),
        format!("/api/jobs/{first}/events"),
    ] {
        let r = get(&app, &uri).await;
        assert_eq!(r.status, StatusCode::NOT_FOUND, "{uri}");
        assert_eq!(r.error().0, "job_evicted", "{uri}");
    }
    let r = delete(&app, &format!("/api/jobs/{first}")).await;
    assert_eq!(r.error().0, "job_evicted");
    assert_eq!(
        get(&app, &format!("/api/jobs/{second}")).await.status,
        StatusCode::OK
    );
    // And none is kept past its time.
    tokio::time::advance(Duration::from_secs(59)).await;
    assert_eq!(
        get(&app, &format!("/api/jobs/{second}")).await.status,
        StatusCode::OK
    );
    tokio::time::advance(Duration::from_secs(1)).await;
    let r = get(&app, &format!("/api/jobs/{second}")).await;
    assert_eq!(r.status, StatusCode::NOT_FOUND);
    assert_eq!(r.error().0, "job_evicted");
}

#[tokio::test]
async fn finished_jobs_are_evicted_by_size() {
    let (app, _) = app_with_jobs(JobLimits {
        max_finished_bytes: 1,
        ..JobLimits::default()
    });
    let first = start_job(&app, "/api/sweep", &quick_sweep()).await;
    wait_job(&app, &first, Duration::from_secs(30)).await;
    // The newest result is kept even if it alone is over the budget …
    assert_eq!(
        get(&app, &format!("/api/jobs/{first}/result")).await.status,
        StatusCode::OK
    );
    let second = start_job(&app, "/api/sweep", &quick_sweep()).await;
    wait_job(&app, &second, Duration::from_secs(30)).await;
    // … until another one finishes.
    assert_eq!(
        get(&app, &format!("/api/jobs/{first}")).await.error().0,
        "job_evicted"
    );
    assert_eq!(
        get(&app, &format!("/api/jobs/{second}")).await.status,
        StatusCode::OK
    );
}

#[tokio::test]
async fn events_stream_progress_until_the_job_ends() {
    let (app, _) = app();
    let body = json!({ "design": design("l1"), "points": 200 });
    let id = start_job(&app, "/api/sweep", &body).await;
    let res = app
        .clone()
        .oneshot(
            axum::http::Request::get(format!("/api/jobs/{id}/events"))
                .header(header::HOST, "localhost")
                .body(axum::body::Body::empty())
                .unwrap(),
        )
        .await
        .unwrap();
    assert_eq!(res.status(), StatusCode::OK);
    assert_eq!(
        res.headers().get(header::CONTENT_TYPE).unwrap(),
        "text/event-stream"
    );
    // The stream ends by itself after the final event.
    let body = tokio::time::timeout(Duration::from_secs(120), res.into_body().collect())
        .await
        .expect("the stream ends")
        .unwrap()
        .to_bytes();
    let text = String::from_utf8(body.to_vec()).unwrap();
    let events: Vec<Value> = text
        .lines()
        .filter_map(|l| l.strip_prefix("data: "))
        .map(|d| serde_json::from_str(d).unwrap())
        .collect();
    assert!(!events.is_empty(), "{text}");
    let progress: Vec<f64> = events
        .iter()
        .map(|e| e["progress"].as_f64().unwrap())
        .collect();
    assert!(progress.windows(2).all(|w| w[0] <= w[1]), "{progress:?}");
    let last = events.last().unwrap();
    assert_eq!(last["status"], "done");
    assert_eq!(last["progress"], 1.0);
    assert!(last.get("result").is_none(), "events carry no result");
}

#[tokio::test]
async fn a_panicking_job_fails_and_the_server_keeps_going() {
    let (app, state) = app();
    let id = state
        .jobs
        .submit::<SweepResult, cmdshape::server::AppError, _>(JobKind::Sweep, Lane::Heavy, |_| {
            panic!("deliberate job panic")
        })
        .unwrap();
    let seen = wait_job(&app, &id, Duration::from_secs(10)).await;
    let last = seen.last().unwrap();
    assert_eq!(last["status"], "failed");
    assert_eq!(last["error"]["code"], "job_panicked");
    assert!(!last.to_string().contains("deliberate"));
    let r = get(&app, &format!("/api/jobs/{id}/result")).await;
    assert_eq!(r.status, StatusCode::CONFLICT);
    assert_eq!(r.error().0, "job_failed");
    // The next job runs as usual.
    let next = start_job(&app, "/api/sweep", &quick_sweep()).await;
    assert_eq!(
        wait_job(&app, &next, Duration::from_secs(30))
            .await
            .last()
            .unwrap()["status"],
        "done"
    );
}

/// A shutdown (what Ctrl-C and SIGTERM begin) stops accepting, cancels the running job
/// through its progress, lets its work return, and ends `serve`.
#[tokio::test]
async fn shutdown_cancels_the_running_jobs_and_ends_serve() {
    let (app, state) = app();
    let server = tokio::spawn(cmdshape::server::serve(
        "127.0.0.1:0".parse().unwrap(),
        state.clone(),
    ));
    // Simulating every point: a job of many seconds, cancelled inside its simulations too.
    let mut sweep = long_sweep();
    sweep["simulate"] = json!(true);
    let id = start_job(&app, "/api/sweep", &sweep).await;
    wait_running(&app, &id).await;
    let addr = loop {
        match state.bound() {
            Some(addr) => break addr,
            None => tokio::time::sleep(Duration::from_millis(10)).await,
        }
    };
    assert_eq!(state.jobs.working_count(), 1);

    state.begin_shutdown();
    // A job submitted during the grace period (a request already in flight) is refused, not
    // queued behind the shutdown where it would never run.
    let late = post(&app, "/api/sweep", &long_sweep()).await;
    assert_eq!(late.status, StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(late.error(), ("shutting_down".into(), None));
    // A guard against a hang only: `serve` gives up waiting after its grace period anyway,
    // and what is asserted is that the work had stopped by then.
    let served = tokio::time::timeout(cmdshape::server::SHUTDOWN_GRACE * 6, server)
        .await
        .expect("serve did not end")
        .expect("serve panicked");
    assert!(
        matches!(served, Ok(cmdshape::server::Shutdown::Drained)),
        "{served:?}"
    );
    assert_eq!(state.jobs.working_count(), 0, "the job's work still runs");
    let v = get(&app, &format!("/api/jobs/{id}")).await.json();
    assert_eq!(v["status"], "cancelled");
    assert!(v["progress"].as_f64().unwrap() < 1.0, "{v}");
    assert!(
        tokio::net::TcpStream::connect(addr).await.is_err(),
        "{addr} still accepts connections"
    );
}
