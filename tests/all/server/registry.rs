//! The job registry alone, on tokio's paused clock: the queue's refusals and what they map
//! to over HTTP, cancelling a running or a queued job, a result expiring after its time, the
//! watch channel seeing each state in order, and the event stream pushed from it.
//!
//! The work of these jobs waits at a gate the test opens one step at a time, so each state is
//! held until the test has seen it: no real sleep, no timing, and time moves only when a
//! test advances it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use axum::body::Body;
use axum::http::{StatusCode, header};
use cmdshape::progress::Progress;
use cmdshape::server::jobs::{JobError, JobState};
use cmdshape::server::{AppError, JobKind, JobLimits, JobStatus, Jobs, Lane};
use cmdshape::table::{Table, TableError, Tabular};
use http_body_util::BodyExt;
use serde::Serialize;
use serde_json::{Value, json};
use tokio::sync::watch;
use tower::ServiceExt;

use crate::server::common::app;

/// A job's result: the units it did.
#[derive(Serialize)]
struct Steps {
    steps: Vec<f64>,
}

impl Tabular for Steps {
    fn name(&self) -> &'static str {
        "steps"
    }

    fn table(&self) -> Result<Table, TableError> {
        Ok(Table::new().num("step", self.steps.clone()))
    }
}

/// A job of `units` units whose work waits at the gate before each unit and once more
/// before it returns; dropping the gate's sender lets it run to its end.
fn gated(jobs: &Jobs, units: u64) -> (String, mpsc::Sender<()>) {
    gated_in(jobs, Lane::Heavy, units)
}

/// The same in `lane`.
fn gated_in(jobs: &Jobs, lane: Lane, units: u64) -> (String, mpsc::Sender<()>) {
    let (go, gate) = mpsc::channel::<()>();
    let id = jobs
        .submit(JobKind::Sweep, lane, move |p: &Progress| {
            p.add_total(units);
            for _ in 0..units {
                let _ = gate.recv();
                p.advance(1);
            }
            let _ = gate.recv();
            Ok::<_, AppError>(Steps {
                steps: (0..units).map(|i| i as f64).collect(),
            })
        })
        .expect("submitted");
    (id, go)
}

fn state(status: JobStatus, progress: f64) -> JobState {
    JobState { status, progress }
}

/// Wait for the job's state to satisfy `f`.
async fn until(rx: &mut watch::Receiver<JobState>, f: impl FnMut(&JobState) -> bool) -> JobState {
    *rx.wait_for(f).await.expect("the job is still kept")
}

/// Each state the watch shows, the test opening the gate after each until the job ends.
async fn follow(rx: &mut watch::Receiver<JobState>, go: &mpsc::Sender<()>) -> Vec<JobState> {
    let mut seen = vec![*rx.borrow_and_update()];
    while !seen.last().unwrap().status.is_finished() {
        if seen.last().unwrap().status == JobStatus::Running {
            let _ = go.send(());
        }
        rx.changed().await.expect("the job is still kept");
        seen.push(*rx.borrow_and_update());
    }
    seen
}

#[tokio::test(start_paused = true)]
async fn the_watch_sees_every_state_in_order_through_done() {
    let jobs = Jobs::new(JobLimits::default());
    let (id, go) = gated(&jobs, 3);
    let mut rx = jobs.watch(&id).unwrap();
    let seen = follow(&mut rx, &go).await;
    use JobStatus::*;
    assert_eq!(
        seen,
        [
            state(Queued, 0.0),
            state(Running, 0.0),
            state(Running, 1.0 / 3.0),
            state(Running, 2.0 / 3.0),
            state(Running, 1.0),
            state(Done, 1.0),
        ]
    );
    // Nothing changes after the end.
    assert!(!rx.has_changed().unwrap());
    let info = jobs.info(&id, true).unwrap();
    assert_eq!((info.status, info.progress), (Done, 1.0));
    assert!(info.run_time.is_some() && info.error.is_none());
    let out = jobs.output(&id).unwrap();
    assert_eq!(
        serde_json::from_str::<Value>(out.json().get()).unwrap(),
        json!({ "steps": [0.0, 1.0, 2.0] })
    );
    assert_eq!(out.name(), "steps");
    assert_eq!(out.table().unwrap().header(), ["step"]);
    // A view without its result, and one with it.
    assert!(jobs.info(&id, false).unwrap().result.is_none());
    assert!(info.result.is_some());
    assert_eq!(jobs.pending_count(), 0);
}

#[tokio::test(start_paused = true)]
async fn the_watch_sees_a_failure_where_the_work_stopped() {
    let jobs = Jobs::new(JobLimits::default());
    let (go, gate) = mpsc::channel::<()>();
    let id = jobs
        .submit(JobKind::Simulate, Lane::Heavy, move |p: &Progress| {
            p.add_total(2);
            let _ = gate.recv();
            p.advance(1);
            let _ = gate.recv();
            Err::<Steps, _>(AppError::invalid(
                "diverged",
                "controller.kp",
                "the simulation diverged",
            ))
        })
        .unwrap();
    let mut rx = jobs.watch(&id).unwrap();
    let seen = follow(&mut rx, &go).await;
    use JobStatus::*;
    assert_eq!(
        seen,
        [
            state(Queued, 0.0),
            state(Running, 0.0),
            state(Running, 0.5),
            state(Failed, 0.5),
        ]
    );
    let error = jobs.info(&id, false).unwrap().error.unwrap();
    assert_eq!(
        (error.code, error.message.as_str(), error.field.as_deref()),
        ("diverged", "the simulation diverged", Some("controller.kp"))
    );
    let e = jobs.output(&id).err().unwrap();
    assert_eq!(
        e,
        JobError::Failed {
            id: id.clone(),
            message: "the simulation diverged".into()
        }
    );
    let e = AppError::from(e);
    assert_eq!(
        (e.status, e.body.code),
        (StatusCode::CONFLICT, "job_failed")
    );
    assert_eq!(
        e.body.message,
        format!("job `{id}` failed: the simulation diverged")
    );
}

#[tokio::test(start_paused = true)]
async fn a_panic_or_a_non_finite_result_fails_the_job_not_the_registry() {
    let jobs = Jobs::new(JobLimits::default());
    let panics = jobs
        .submit::<Steps, AppError, _>(JobKind::Sweep, Lane::Heavy, |_| {
            panic!("deliberate job panic")
        })
        .unwrap();
    let nan = jobs
        .submit(JobKind::Sweep, Lane::Heavy, |_| {
            Ok::<_, AppError>(Steps {
                steps: vec![1.0, f64::NAN],
            })
        })
        .unwrap();
    for id in [&panics, &nan] {
        let mut rx = jobs.watch(id).unwrap();
        let end = until(&mut rx, |s| s.status.is_finished()).await;
        assert_eq!(end.status, JobStatus::Failed, "{id}");
    }
    let e = jobs.info(&panics, false).unwrap().error.unwrap();
    assert_eq!(e.code, "job_panicked");
    assert!(!e.message.contains("deliberate"), "{}", e.message);
    let e = jobs.info(&nan, false).unwrap().error.unwrap();
    assert_eq!(e.code, "non_finite_result");
    assert!(e.message.contains("`steps[1]`"), "{}", e.message);
    // The registry runs on.
    let (id, go) = gated(&jobs, 1);
    drop(go);
    let mut rx = jobs.watch(&id).unwrap();
    assert_eq!(
        until(&mut rx, |s| s.status.is_finished()).await.status,
        JobStatus::Done
    );
}

#[tokio::test(start_paused = true)]
async fn a_full_queue_refuses_with_the_429_of_queue_full() {
    let jobs = Jobs::new(JobLimits {
        max_pending: 2,
        max_running: 1,
        retry_after_s: 3,
        ..JobLimits::default()
    });
    let (a, go_a) = gated(&jobs, 1);
    let (b, _go_b) = gated(&jobs, 1);
    let mut rx_a = jobs.watch(&a).unwrap();
    until(&mut rx_a, |s| s.status == JobStatus::Running).await;
    assert_eq!(jobs.info(&b, false).unwrap().status, JobStatus::Queued);
    assert_eq!(jobs.pending_count(), 2);
    let e = jobs
        .submit(JobKind::Sweep, Lane::Heavy, |_| {
            Ok::<_, AppError>(Steps { steps: vec![] })
        })
        .err()
        .unwrap();
    assert_eq!(
        e,
        JobError::QueueFull {
            lane: Lane::Heavy,
            max_pending: 2,
            retry_after_s: 3
        }
    );
    let e = AppError::from(e);
    assert_eq!(e.status, StatusCode::TOO_MANY_REQUESTS);
    assert_eq!((e.body.code, e.body.field), ("queue_full", None));
    assert_eq!(e.retry_after, Some(3));
    assert_eq!(
        e.body.message,
        "the job queue is full (2 heavy jobs queued or running); retry later"
    );
    // The cheap lane has its own queue and run slots: a light job is taken, and runs to its
    // end while the expensive lane's one slot is still held by `a`.
    let light = jobs
        .submit(JobKind::Simulate, Lane::Light, |_| {
            Ok::<_, AppError>(Steps { steps: vec![2.0] })
        })
        .unwrap();
    let mut rx_light = jobs.watch(&light).unwrap();
    assert_eq!(
        until(&mut rx_light, |s| s.status.is_finished())
            .await
            .status,
        JobStatus::Done
    );
    assert_eq!(jobs.info(&light, false).unwrap().lane, Lane::Light);
    assert_eq!(jobs.info(&a, false).unwrap().status, JobStatus::Running);
    assert_eq!(jobs.info(&a, false).unwrap().lane, Lane::Heavy);
    // A queued job cancelled frees its place at once.
    assert_eq!(jobs.cancel(&b).unwrap().status, JobStatus::Cancelled);
    let (c, go_c) = gated(&jobs, 1);
    drop((go_a, go_c));
    let mut rx_c = jobs.watch(&c).unwrap();
    assert_eq!(
        until(&mut rx_c, |s| s.status.is_finished()).await.status,
        JobStatus::Done
    );
    // Closed at shutdown: no job is taken.
    jobs.cancel_all();
    let e = jobs
        .submit(JobKind::Sweep, Lane::Heavy, |_| {
            Ok::<_, AppError>(Steps { steps: vec![] })
        })
        .err()
        .unwrap();
    assert_eq!(e, JobError::ShuttingDown);
    let e = AppError::from(e);
    assert_eq!(
        (e.status, e.body.code),
        (StatusCode::SERVICE_UNAVAILABLE, "shutting_down")
    );
}

#[tokio::test(start_paused = true)]
async fn the_cheap_lane_has_a_queue_and_run_slots_of_its_own() {
    let jobs = Jobs::new(JobLimits {
        max_pending: 1,
        max_running: 1,
        max_pending_light: 2,
        max_running_light: 1,
        ..JobLimits::default()
    });
    let (heavy, go_heavy) = gated(&jobs, 1);
    let (a, go_a) = gated_in(&jobs, Lane::Light, 1);
    let (b, go_b) = gated_in(&jobs, Lane::Light, 1);
    let mut rx_heavy = jobs.watch(&heavy).unwrap();
    let mut rx_a = jobs.watch(&a).unwrap();
    until(&mut rx_heavy, |s| s.status == JobStatus::Running).await;
    until(&mut rx_a, |s| s.status == JobStatus::Running).await;
    // One run slot in the cheap lane: the second light job waits for the first.
    assert_eq!(jobs.info(&b, false).unwrap().status, JobStatus::Queued);
    assert_eq!(jobs.pending_count(), 3);
    let refused = |lane| {
        jobs.submit(JobKind::Simulate, lane, |_| {
            Ok::<_, AppError>(Steps { steps: vec![] })
        })
        .err()
        .unwrap()
    };
    let e = refused(Lane::Light);
    assert_eq!(
        e,
        JobError::QueueFull {
            lane: Lane::Light,
            max_pending: 2,
            retry_after_s: 2
        }
    );
    assert_eq!(
        AppError::from(e).body.message,
        "the job queue is full (2 light jobs queued or running); retry later"
    );
    assert!(matches!(
        refused(Lane::Heavy),
        JobError::QueueFull {
            lane: Lane::Heavy,
            max_pending: 1,
            ..
        }
    ));
    // The light jobs finish while the heavy one still holds its lane's slot.
    drop((go_a, go_b));
    let mut rx_b = jobs.watch(&b).unwrap();
    assert_eq!(
        until(&mut rx_b, |s| s.status.is_finished()).await.status,
        JobStatus::Done
    );
    assert_eq!(jobs.info(&heavy, false).unwrap().status, JobStatus::Running);
    drop(go_heavy);
    assert_eq!(
        until(&mut rx_heavy, |s| s.status.is_finished())
            .await
            .status,
        JobStatus::Done
    );
    // Shutdown waits for both lanes' work.
    jobs.idle().await;
    assert_eq!(jobs.working_count(), 0);
}

#[tokio::test(start_paused = true)]
async fn cancel_stops_a_running_job_and_frees_its_slot() {
    let jobs = Jobs::new(JobLimits {
        max_running: 1,
        ..JobLimits::default()
    });
    let saw_cancel = Arc::new(AtomicBool::new(false));
    let saw = Arc::clone(&saw_cancel);
    let id = jobs
        .submit(JobKind::Robustness, Lane::Heavy, move |p: &Progress| {
            p.add_total(10);
            p.advance(1);
            // Work that runs until it is told to stop, then returns a result anyway: it
            // must not replace the cancel.
            while !p.is_cancelled() {
                std::thread::yield_now();
            }
            saw.store(true, Ordering::SeqCst);
            Ok::<_, AppError>(Steps { steps: vec![1.0] })
        })
        .unwrap();
    let mut rx = jobs.watch(&id).unwrap();
    until(&mut rx, |s| {
        s.status == JobStatus::Running && s.progress > 0.0
    })
    .await;
    assert_eq!(jobs.working_count(), 1);
    let after = jobs.cancel(&id).unwrap();
    assert_eq!((after.status, after.progress), (JobStatus::Cancelled, 0.1));
    assert_eq!(*rx.borrow_and_update(), state(JobStatus::Cancelled, 0.1));
    // Every run slot comes back only once the work has returned.
    jobs.idle().await;
    assert!(saw_cancel.load(Ordering::SeqCst));
    assert_eq!(jobs.working_count(), 0);
    // Its late result was dropped; cancelling again changes nothing.
    let e = jobs.output(&id).err().unwrap();
    assert_eq!(e, JobError::Cancelled { id: id.clone() });
    let e = AppError::from(e);
    assert_eq!(
        (e.status, e.body.code),
        (StatusCode::CONFLICT, "job_cancelled")
    );
    assert_eq!(jobs.cancel(&id).unwrap().status, JobStatus::Cancelled);
    assert!(!rx.has_changed().unwrap());
    assert_eq!(jobs.info(&id, true).unwrap().progress, 0.1);
    // The one slot is free: the next job runs through.
    let (next, go) = gated(&jobs, 2);
    drop(go);
    let mut rx = jobs.watch(&next).unwrap();
    assert_eq!(
        until(&mut rx, |s| s.status.is_finished()).await.status,
        JobStatus::Done
    );
}

#[tokio::test(start_paused = true)]
async fn a_job_cancelled_while_queued_never_runs() {
    let jobs = Jobs::new(JobLimits {
        max_running: 1,
        ..JobLimits::default()
    });
    let (a, go) = gated(&jobs, 1);
    let ran = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&ran);
    let b = jobs
        .submit(JobKind::Sweep, Lane::Heavy, move |_| {
            flag.store(true, Ordering::SeqCst);
            Ok::<_, AppError>(Steps { steps: vec![] })
        })
        .unwrap();
    let mut rx_a = jobs.watch(&a).unwrap();
    until(&mut rx_a, |s| s.status == JobStatus::Running).await;
    let mut rx_b = jobs.watch(&b).unwrap();
    assert_eq!(*rx_b.borrow_and_update(), state(JobStatus::Queued, 0.0));
    jobs.cancel(&b).unwrap();
    assert_eq!(*rx_b.borrow_and_update(), state(JobStatus::Cancelled, 0.0));
    drop(go);
    until(&mut rx_a, |s| s.status.is_finished()).await;
    // The queued job's turn came (the slot is handed on in order) and it did not run.
    jobs.idle().await;
    assert!(!ran.load(Ordering::SeqCst));
    assert_eq!(jobs.info(&b, false).unwrap().run_time, None);
    assert_eq!(jobs.pending_count(), 0);
}

#[tokio::test(start_paused = true)]
async fn a_result_is_gone_after_its_time_and_past_the_count() {
    let jobs = Jobs::new(JobLimits {
        finished_ttl: Duration::from_secs(60),
        max_finished: 2,
        ..JobLimits::default()
    });
    let (id, go) = gated(&jobs, 1);
    drop(go);
    let mut rx = jobs.watch(&id).unwrap();
    until(&mut rx, |s| s.status == JobStatus::Done).await;
    tokio::time::advance(Duration::from_secs(59)).await;
    assert!(jobs.output(&id).is_ok());
    assert_eq!(
        jobs.info(&id, false).unwrap().age,
        Duration::from_secs(59),
        "the age is on the paused clock"
    );
    tokio::time::advance(Duration::from_secs(1)).await;
    let e = jobs.info(&id, false).err().unwrap();
    assert_eq!(
        e,
        JobError::Evicted {
            id: id.clone(),
            ttl_s: 60.0,
            max_finished: 2,
            max_mib: 256
        }
    );
    let e = AppError::from(e);
    assert_eq!(
        (e.status, e.body.code),
        (StatusCode::NOT_FOUND, "job_evicted")
    );
    assert_eq!(
        e.body.message,
        format!(
            "job `{id}` has finished and was evicted: results are kept for 60 s, at most 2 of them and 256 MiB"
        )
    );
    assert!(matches!(jobs.output(&id), Err(JobError::Evicted { .. })));
    assert!(matches!(jobs.watch(&id), Err(JobError::Evicted { .. })));
    // The watch of an evicted job is closed.
    assert!(rx.changed().await.is_err());

    // Past the count, the oldest goes first.
    let mut ids = Vec::new();
    for _ in 0..3 {
        let (id, go) = gated(&jobs, 1);
        drop(go);
        let mut rx = jobs.watch(&id).unwrap();
        until(&mut rx, |s| s.status == JobStatus::Done).await;
        ids.push(id);
    }
    assert!(matches!(
        jobs.info(&ids[0], false),
        Err(JobError::Evicted { .. })
    ));
    assert!(jobs.info(&ids[1], false).is_ok() && jobs.info(&ids[2], false).is_ok());

    // An id this registry never gave is not found (not evicted).
    let other = Jobs::new(JobLimits::default());
    let (foreign, _go) = gated(&other, 1);
    let unissued = format!("{}-999", id.split_once('-').unwrap().0);
    for bad in [foreign.as_str(), unissued.as_str(), "nope", "x-1"] {
        let e = jobs.info(bad, false).err().unwrap();
        assert_eq!(e, JobError::NotFound { id: bad.into() });
        let e = AppError::from(e);
        assert_eq!(
            (e.status, e.body.code, e.body.message),
            (
                StatusCode::NOT_FOUND,
                "job_not_found",
                format!("no job with id `{bad}`")
            )
        );
    }
}

/// The next event of an SSE body, its fields by name; `None` once the stream has ended.
async fn next_event(body: &mut Body, buf: &mut String) -> Option<Vec<(String, String)>> {
    loop {
        if let Some(end) = buf.find("\n\n") {
            let event: String = buf.drain(..end + 2).collect();
            let fields: Vec<(String, String)> = event
                .lines()
                .filter(|l| !l.is_empty() && !l.starts_with(':'))
                .map(|l| {
                    let (k, v) = l.split_once(':').unwrap_or((l, ""));
                    (k.to_string(), v.trim_start().to_string())
                })
                .collect();
            if fields.is_empty() {
                continue; // a keep-alive comment
            }
            return Some(fields);
        }
        let frame = body.frame().await?.expect("the stream reads");
        if let Ok(data) = frame.into_data() {
            buf.push_str(std::str::from_utf8(&data).unwrap());
        }
    }
}

fn field<'a>(event: &'a [(String, String)], name: &str) -> Option<&'a str> {
    event
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

async fn open_events(app: &axum::Router, id: &str) -> Body {
    let res = app
        .clone()
        .oneshot(
            axum::http::Request::get(format!("/api/jobs/{id}/events"))
                .header(header::HOST, "localhost")
                .body(Body::empty())
                .unwrap(),
        )
        .await
        .unwrap();
    assert_eq!(res.status(), StatusCode::OK);
    assert_eq!(
        res.headers().get(header::CONTENT_TYPE).unwrap(),
        "text/event-stream"
    );
    res.into_body()
}

#[tokio::test(start_paused = true)]
async fn the_event_stream_is_pushed_each_change_and_ends_after_the_last() {
    let (app, state) = app();
    let (id, go) = gated(&state.jobs, 2);
    let mut body = open_events(&app, &id).await;
    let mut buf = String::new();
    let mut seen = Vec::new();
    while let Some(event) = next_event(&mut body, &mut buf).await {
        // Unnamed events (`message`), numbered, the job's view without its result.
        assert_eq!(field(&event, "event"), None, "{event:?}");
        assert_eq!(
            field(&event, "id"),
            Some((seen.len() + 1).to_string().as_str())
        );
        let view: Value = serde_json::from_str(field(&event, "data").unwrap()).unwrap();
        assert_eq!(view["id"], id.as_str());
        assert_eq!(view["events_url"], format!("/api/jobs/{id}/events"));
        assert!(view.get("result").is_none(), "{view}");
        let status = view["status"].as_str().unwrap().to_string();
        if status == "running" {
            // The work waits for this before its next step.
            let _ = go.send(());
        }
        seen.push((status, view["progress"].as_f64().unwrap()));
    }
    // The first event is the job as it was when the stream opened (queued, unless its
    // runner had already started it), then one per change, and the stream ended by itself.
    if seen[0].0 == "queued" {
        seen.remove(0);
    }
    let expected = [
        ("running", 0.0),
        ("running", 0.5),
        ("running", 1.0),
        ("done", 1.0),
    ];
    let expected: Vec<(String, f64)> = expected.iter().map(|&(s, p)| (s.into(), p)).collect();
    assert_eq!(seen, expected);

    // The stream of a finished job is its last event alone.
    let mut body = open_events(&app, &id).await;
    let mut buf = String::new();
    let only = next_event(&mut body, &mut buf).await.unwrap();
    let view: Value = serde_json::from_str(field(&only, "data").unwrap()).unwrap();
    assert_eq!(
        (view["status"].as_str(), view["progress"].as_f64()),
        (Some("done"), Some(1.0))
    );
    assert!(next_event(&mut body, &mut buf).await.is_none());
}
