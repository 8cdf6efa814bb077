//! Issue 20: one parser and one rule for every route (duplicate JSON keys, duplicate or
//! missing headers, absolute-form targets), every body under the body timeout, synchronous
//! work that stops with its client and its timeout.

use std::time::Duration;

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use cmdshape::server::{Config, HttpLimits, Lane};
use futures_util::StreamExt;
use serde_json::json;
use tower::ServiceExt;

use crate::server::common::{app, app_with, post_raw, send};

#[tokio::test]
async fn a_duplicate_key_is_refused_on_every_json_route_with_its_path() {
    let (app, state) = app();
    let cases = [
        (
            "/api/design",
            r#"{"basis": "ramped_sinusoid", "method": "l1", "method": "closed_form"}"#,
            "method",
        ),
        (
            "/api/design",
            r#"{"basis": "ramped_sinusoid", "output": {"spectrum": {}, "spectrum": {}}}"#,
            "output.spectrum",
        ),
        (
            "/api/spectrum",
            r#"{"design": {"basis": "ramped_sinusoid", "basis": "versine"}}"#,
            "design.basis",
        ),
        (
            "/api/sensitivity",
            r#"{"design": {"modes": [{"omega": 1}, {"omega": 2, "omega": 3}]}}"#,
            "design.modes[1].omega",
        ),
        (
            "/api/simulate",
            r#"{"plant": {"kind": "robot"}, "plant": {"kind": "modal"}}"#,
            "plant",
        ),
        (
            "/api/sweep",
            r#"{"design": {"method": "l1"}, "points": 2, "points": 3}"#,
            "points",
        ),
        (
            "/api/identify",
            r#"{"csv": "t,a\n0,1\n", "csv": "t,a\n0,2\n"}"#,
            "csv",
        ),
    ];
    for (uri, body, field) in cases {
        let r = post_raw(&app, uri, body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{uri} {body}: {}",
            r.text()
        );
        assert_eq!(
            r.error(),
            ("duplicate_key".to_string(), Some(field.to_string())),
            "{uri} {body}"
        );
    }
    assert_eq!(
        state.jobs.pending_count(),
        0,
        "a refused request started a job"
    );
    // The same key in two different objects is no duplicate.
    let r = post_raw(
        &app,
        "/api/spectrum",
        r#"{"design": {"basis": "ramped_sinusoid", "method": "closed_form"}, "output": {}}"#,
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
}

fn healthz(headers: &[(&str, &str)]) -> Request<Body> {
    let mut b = Request::get("/healthz");
    for (k, v) in headers {
        b = b.header(*k, *v);
    }
    b.body(Body::empty()).unwrap()
}

#[tokio::test]
async fn duplicate_host_origin_or_content_type_headers_are_refused() {
    let (app, _) = app();
    let cases: [(&[(&str, &str)], &str); 3] = [
        (&[("host", "localhost"), ("host", "evil.example")], "host"),
        (
            &[
                ("host", "localhost"),
                ("origin", "http://localhost"),
                ("origin", "https://evil.example"),
            ],
            "origin",
        ),
        (
            &[
                ("host", "localhost"),
                ("content-type", "application/json"),
                ("content-type", "text/plain"),
            ],
            "content-type",
        ),
    ];
    for (headers, field) in cases {
        let r = send(&app, healthz(headers)).await;
        assert_eq!(r.status, StatusCode::BAD_REQUEST, "{headers:?}");
        assert_eq!(
            r.error(),
            ("duplicate_header".to_string(), Some(field.to_string()))
        );
    }
    // Once each is fine.
    let r = send(
        &app,
        healthz(&[("host", "localhost"), ("origin", "http://localhost")]),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
}

#[tokio::test]
async fn a_request_without_host_is_refused() {
    let (app, _) = app();
    // Straight through the router: the test helper would add a Host.
    let res = app
        .clone()
        .oneshot(Request::get("/healthz").body(Body::empty()).unwrap())
        .await
        .unwrap();
    assert_eq!(res.status(), StatusCode::BAD_REQUEST);
    let body = http_body_util::BodyExt::collect(res.into_body())
        .await
        .unwrap()
        .to_bytes();
    let v: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(v["error"]["code"], "missing_host");
    assert_eq!(v["error"]["field"], "host");
}

#[tokio::test]
async fn an_absolute_form_target_must_name_an_allowed_host() {
    let (app, _) = app();
    let evil = Request::get("http://evil.example/healthz")
        .header(header::HOST, "localhost")
        .body(Body::empty())
        .unwrap();
    let r = send(&app, evil).await;
    assert_eq!(r.status, StatusCode::FORBIDDEN, "{}", r.text());
    assert_eq!(r.error().0, "host_not_allowed");
    let own = Request::get("http://127.0.0.1:8080/healthz")
        .header(header::HOST, "127.0.0.1:8080")
        .body(Body::empty())
        .unwrap();
    assert_eq!(send(&app, own).await.status, StatusCode::OK);
}

/// A body that sends `first` and then nothing more, for ever.
fn stalled_body(first: Vec<u8>) -> Body {
    let chunk = futures_util::stream::once(async move { Ok::<_, std::io::Error>(first) });
    Body::from_stream(chunk.chain(futures_util::stream::pending()))
}

fn with_body_limits(timeout: Duration, memory: usize) -> Config {
    Config {
        http: HttpLimits {
            body_read_timeout: timeout,
            max_body_memory_bytes: memory,
            ..HttpLimits::default()
        },
        ..Config::default()
    }
}

fn post_body(uri: &str, mime: &str, body: Body) -> Request<Body> {
    Request::post(uri)
        .header(header::CONTENT_TYPE, mime)
        .body(body)
        .unwrap()
}

/// Issue 20.1: identify's text/csv and multipart uploads skipped the body timeout; now
/// every content type stops at it, counted from arrival.
#[tokio::test(start_paused = true)]
async fn every_body_of_every_content_type_stops_at_the_body_timeout() {
    let (app, state) = app_with(with_body_limits(Duration::from_secs(30), 128 << 20));
    let multipart = "multipart/form-data; boundary=XyZ";
    let cases = [
        ("/api/design", "application/json", &b"{\"basis\""[..]),
        ("/api/identify", "application/json", b"{\"csv\": \"t,a"),
        ("/api/identify", "text/csv", b"t,a\n0,1\n"),
        (
            "/api/identify",
            multipart,
            b"--XyZ\r\nContent-Disposition: form-data; name=\"file\"\r\n\r\nt,a\n0,1\n",
        ),
    ];
    for (uri, mime, first) in cases {
        let start = tokio::time::Instant::now();
        let r = send(&app, post_body(uri, mime, stalled_body(first.to_vec()))).await;
        assert_eq!(
            r.status,
            StatusCode::REQUEST_TIMEOUT,
            "{uri} {mime}: {}",
            r.text()
        );
        assert_eq!(r.error().0, "body_timeout", "{uri} {mime}");
        assert_eq!(start.elapsed(), Duration::from_secs(30), "{uri} {mime}");
        assert_eq!(
            state.body_bytes_held(),
            0,
            "{uri} {mime}: bytes not given back"
        );
    }
}

/// A body that trickles a byte a second passes any per-chunk timeout; the deadline is for
/// the whole body.
#[tokio::test(start_paused = true)]
async fn a_trickled_body_is_cut_off_at_the_deadline_not_per_chunk() {
    let (app, _) = app_with(with_body_limits(Duration::from_secs(5), 128 << 20));
    let trickle = futures_util::stream::unfold(0u32, |i| async move {
        tokio::time::sleep(Duration::from_secs(1)).await;
        Some((Ok::<_, std::io::Error>(vec![b' ']), i + 1))
    });
    let start = tokio::time::Instant::now();
    let r = send(
        &app,
        post_body("/api/identify", "text/csv", Body::from_stream(trickle)),
    )
    .await;
    assert_eq!(r.status, StatusCode::REQUEST_TIMEOUT, "{}", r.text());
    assert_eq!(r.error().0, "body_timeout");
    assert_eq!(start.elapsed(), Duration::from_secs(5));
}

/// Issue 20.1: 40 uploads held at 16 MiB pinned 652 MB. Bodies held open count against
/// one cap over all connections: past it a body is a 503 with Retry-After, and every byte
/// is given back when its request is answered.
#[tokio::test(start_paused = true)]
async fn bodies_held_open_count_against_one_memory_cap() {
    let cap = 1 << 20;
    let (app, state) = app_with(with_body_limits(Duration::from_secs(30), cap));
    let held = tokio::spawn({
        let app = app.clone();
        async move {
            let body = stalled_body(vec![b'0'; 900_000]);
            send(&app, post_body("/api/identify", "text/csv", body)).await
        }
    });
    while state.body_bytes_held() < 900_000 {
        tokio::task::yield_now().await;
    }
    assert_eq!(state.body_bytes_held(), 900_000);
    let r = send(
        &app,
        post_body("/api/identify", "text/csv", Body::from(vec![b'0'; 200_000])),
    )
    .await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.error().0, "body_memory_full");
    assert_eq!(r.header(header::RETRY_AFTER), Some("1"));
    // A small JSON body still fits beside the held upload.
    let ok = post_raw(
        &app,
        "/api/design",
        crate::server::common::design("closed_form").to_string(),
    )
    .await;
    assert_eq!(ok.status, StatusCode::OK, "{}", ok.text());
    let first = held.await.unwrap();
    assert_eq!(first.error().0, "body_timeout");
    assert_eq!(state.body_bytes_held(), 0);
}

/// A design that takes seconds: clarabel on the whole grid, without cutting planes (the
/// issue's 10.2 s fit).
fn slow_design() -> serde_json::Value {
    json!({
        "basis": "ramped_sinusoid",
        "method": "l1",
        "solver": "clarabel",
        "cutting_planes": false,
        "grid_points": 20000,
        "harmonics": 60,
    })
}

/// One expensive slot, no budget in the way, and `request_timeout`.
fn one_slot(request_timeout: Duration) -> Config {
    Config {
        max_concurrent_compute: 1,
        budget: cmdshape::budget::Budget {
            fit_work: 1e15,
            design_fit_work: 1e15,
            spectrum_work: 1e15,
            ..cmdshape::budget::Budget::default()
        },
        http: HttpLimits {
            request_timeout,
            ..HttpLimits::default()
        },
        ..Config::default()
    }
}

/// Poll `f` until it holds (bounded: the test fails instead of hanging).
async fn until(what: &str, f: impl Fn() -> bool) {
    until_within(what, Duration::from_secs(120), f).await;
}

/// How soon a cancelled [`slow_design`] gives its slot back. Uncancelled, it solves for about
/// 10 s on this 2-core machine (16 s on its slower hours); clarabel polls the cancel between
/// its iterations, and the solve stopped 0.4 s after it. So a computation still running after
/// this long ran on: its cancel did not reach the solver.
const STOPS_WITHIN: Duration = Duration::from_secs(4);

/// Poll `f` until it holds, failing after `limit`.
async fn until_within(what: &str, limit: Duration, f: impl Fn() -> bool) {
    let start = std::time::Instant::now();
    while !f() {
        assert!(start.elapsed() < limit, "not within {limit:?}: {what}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// Issue 20.4: designs and sensitivities ran on after their client left (9 s, 17.8
/// CPU-s); the cancel now reaches the solver, in a design and in a sensitivity's design.
#[tokio::test]
async fn a_design_and_a_sensitivity_stop_when_their_client_leaves() {
    let (app, state) = app_with(one_slot(Duration::from_secs(600)));
    for (uri, body) in [
        ("/api/design", slow_design()),
        ("/api/sensitivity", json!({ "design": slow_design() })),
    ] {
        let client = {
            let app = app.clone();
            tokio::spawn(async move { crate::server::common::post(&app, uri, &body).await })
        };
        until("the solve runs", || state.computations_running() == 1).await;
        client.abort();
        until_within("the solve stops", STOPS_WITHIN, || {
            state.computations_running() == 0
        })
        .await;
        assert!(client.await.is_err_and(|e| e.is_cancelled()), "{uri}");
    }
}

/// Issue 20.4: a 3 s request timeout answered at 24.3 s, because it ran from a free slot.
/// It runs from the request now: one waiting behind a slot taken is a 503 without running.
#[tokio::test]
async fn the_request_timeout_counts_the_wait_for_a_slot() {
    let (app, state) = app_with(one_slot(Duration::from_secs(1)));
    // The only expensive slot, held until the test lets it go.
    let (release, held) = std::sync::mpsc::channel::<()>();
    let holder = {
        let state = state.clone();
        tokio::spawn(async move {
            state
                .compute(Lane::Heavy, move |_| {
                    let _ = held.recv();
                    Ok(())
                })
                .await
        })
    };
    until("the slot is taken", || state.computations_running() == 1).await;
    let r = crate::server::common::post(&app, "/api/design", &slow_design()).await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.error().0, "request_timeout");
    assert!(
        r.json()["error"]["message"]
            .as_str()
            .unwrap()
            .contains("no computing slot came free"),
        "{}",
        r.text()
    );
    assert_eq!(state.computations_running(), 1, "the design ran");
    release.send(()).unwrap();
    let _ = holder.await.unwrap();
    until("the slot is free", || state.computations_running() == 0).await;
}

/// Issue 20.8: the exit status said nothing of a shutdown that gave up. `serve` now says
/// when the grace period ran out with work still running (the CLI exits 3 on it).
#[tokio::test]
async fn serve_says_when_the_shutdown_grace_ran_out_with_work_running() {
    use tokio::io::AsyncWriteExt;
    let mut config = one_slot(Duration::from_secs(600));
    config.http.shutdown_grace = Duration::from_millis(200);
    let state = cmdshape::server::AppState::new(config);
    let server = tokio::spawn(cmdshape::server::serve(
        "127.0.0.1:0".parse().unwrap(),
        state.clone(),
    ));
    until("the server is bound", || state.bound().is_some()).await;
    let addr = state.bound().unwrap();
    let body = slow_design().to_string();
    let mut stream = tokio::net::TcpStream::connect(addr).await.unwrap();
    let head = format!(
        "POST /api/design HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    stream.write_all(body.as_bytes()).await.unwrap();
    until("the design runs", || state.computations_running() == 1).await;
    state.begin_shutdown();
    let served = server.await.unwrap().unwrap();
    assert_eq!(
        served,
        cmdshape::server::Shutdown::GraceExpired {
            computing: 1,
            jobs: 0
        }
    );
    // The client leaves; its design stops.
    drop(stream);
    until_within("the design stops", STOPS_WITHIN, || {
        state.computations_running() == 0
    })
    .await;
}

/// Issue 20.2: each `GET /api/jobs/{id}/result` copied the whole result (100 readers of a
/// 20 MB result held 1.76 GB more). JSON readers now share the stored bytes (the bodies
/// two readers get are the same memory), and CSV readers, each writing its own table, are
/// capped: one past the cap waits, and past the request timeout is a 503 `results_busy`.
#[tokio::test]
async fn results_are_served_from_the_stored_job_and_csv_readers_are_capped() {
    let mut config = one_slot(Duration::from_secs(1));
    config.jobs.max_csv_readers = 1;
    let (app, _) = app_with(config);
    let body = json!({ "design": crate::server::common::design("closed_form"), "points": 2 });
    let id = crate::server::common::start_job(&app, "/api/sweep", &body).await;
    crate::server::common::wait_job(&app, &id, Duration::from_secs(60)).await;
    let uri = format!("/api/jobs/{id}/result");
    let a = crate::server::common::get(&app, &uri).await;
    let b = crate::server::common::get(&app, &uri).await;
    assert_eq!(a.status, StatusCode::OK, "{}", a.text());
    assert_eq!(a.body, b.body);
    assert_eq!(a.body.as_ptr(), b.body.as_ptr(), "a reader got a copy");
    // One CSV reader that does not read holds the only slot …
    let csv = format!("{uri}?format=csv");
    let mut held = Request::get(&csv).body(Body::empty()).unwrap();
    crate::server::common::with_host(&mut held);
    let held = app.clone().oneshot(held).await.unwrap();
    assert_eq!(held.status(), StatusCode::OK);
    // … so the next waits out the request timeout and is told so …
    let r = crate::server::common::get(&app, &csv).await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.error().0, "results_busy");
    // … and once the first is read to its end, the slot is free again.
    let first = http_body_util::BodyExt::collect(held.into_body())
        .await
        .unwrap()
        .to_bytes();
    let r = crate::server::common::get(&app, &csv).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_eq!(r.body, first);
    assert!(r.text().starts_with("method,rho,"), "{}", r.text());
}

/// Issue 20.2's last part: CSV readers were capped by count alone, so a few readers of
/// large results held their tables whatever their size. The bytes the CSV downloads being
/// written hold, over all connections, are capped too (`max_csv_bytes`): each reader counts
/// its result's numbers at 8 bytes; readers that fit are written side by side, one past the
/// cap waits and past the request timeout is a 503 `results_busy` with `Retry-After`, and
/// the bytes are given back when a reader ends.
#[tokio::test]
async fn csv_bytes_in_flight_are_capped_over_all_readers() {
    fn numbers(v: &serde_json::Value) -> usize {
        match v {
            serde_json::Value::Number(_) => 1,
            serde_json::Value::Array(xs) => xs.iter().map(numbers).sum(),
            serde_json::Value::Object(m) => m.values().map(numbers).sum(),
            _ => 0,
        }
    }
    let body = json!({ "design": crate::server::common::design("closed_form"), "points": 2 });
    // The table bytes of this result, counted from its JSON.
    let bytes = {
        let (app, _) = app();
        let id = crate::server::common::start_job(&app, "/api/sweep", &body).await;
        crate::server::common::wait_job(&app, &id, Duration::from_secs(60)).await;
        let r = crate::server::common::get(&app, &format!("/api/jobs/{id}/result")).await;
        8 * numbers(&r.json())
    };
    assert!(bytes > 100, "{bytes}");
    let mut config = one_slot(Duration::from_secs(1));
    config.jobs.max_csv_readers = 8;
    // Room for two readers of the result, not three.
    config.jobs.max_csv_bytes = 2 * bytes + bytes / 2;
    let (app, state) = app_with(config);
    let id = crate::server::common::start_job(&app, "/api/sweep", &body).await;
    crate::server::common::wait_job(&app, &id, Duration::from_secs(60)).await;
    let csv = format!("/api/jobs/{id}/result?format=csv");
    let hold = || {
        let mut r = Request::get(&csv).body(Body::empty()).unwrap();
        crate::server::common::with_host(&mut r);
        app.clone().oneshot(r)
    };
    // Two readers that do not read are written side by side, holding their bytes …
    let first = hold().await.unwrap();
    let second = hold().await.unwrap();
    assert_eq!(first.status(), StatusCode::OK);
    assert_eq!(second.status(), StatusCode::OK);
    assert_eq!(state.jobs.csv_bytes_in_flight(), 2 * bytes);
    // … so a third, within the reader count, has no room for its bytes and is told when to
    // come back …
    let r = crate::server::common::get(&app, &csv).await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.headers[header::RETRY_AFTER], "2");
    assert_eq!(r.error(), ("results_busy".to_string(), None));
    assert!(
        r.text().contains(&format!("({bytes} bytes)")),
        "{}",
        r.text()
    );
    // … and once one is read to its end its bytes are free again.
    let text = http_body_util::BodyExt::collect(first.into_body())
        .await
        .unwrap()
        .to_bytes();
    assert_eq!(state.jobs.csv_bytes_in_flight(), bytes);
    let r = crate::server::common::get(&app, &csv).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_eq!(r.body, text);
    drop(second);
    assert_eq!(state.jobs.csv_bytes_in_flight(), 0);
}

/// Issue 20.1 over a real socket: 256 partial identify uploads kept `/healthz` from
/// answering for a minute. Uploads that stall (`text/csv` and multipart) are held only
/// until the body timeout, and `/healthz` answers while they are held.
#[tokio::test]
async fn stalled_uploads_are_cut_at_the_body_timeout_and_healthz_answers_meanwhile() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let mut config = with_body_limits(Duration::from_secs(3), 128 << 20);
    config.http.max_connections = 8;
    let state = cmdshape::server::AppState::new(config);
    let server = tokio::spawn(cmdshape::server::serve(
        "127.0.0.1:0".parse().unwrap(),
        state.clone(),
    ));
    until("the server is bound", || state.bound().is_some()).await;
    let addr = state.bound().unwrap();
    let sent = b"t,a\n0,1\n0.001,2\n";
    let mut uploads = Vec::new();
    for k in 0..6 {
        let (mime, first): (&str, Vec<u8>) = if k % 2 == 0 {
            ("text/csv", sent.to_vec())
        } else {
            (
                "multipart/form-data; boundary=XyZ",
                [
                    &b"--XyZ\r\nContent-Disposition: form-data; name=\"file\"\r\n\r\n"[..],
                    sent,
                ]
                .concat(),
            )
        };
        let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
        let head = format!(
            "POST /api/identify HTTP/1.1\r\nHost: {addr}\r\nContent-Type: {mime}\r\nContent-Length: 1000000\r\n\r\n"
        );
        s.write_all(head.as_bytes()).await.unwrap();
        s.write_all(&first).await.unwrap();
        uploads.push((s, first.len()));
    }
    let held: usize = uploads.iter().map(|(_, n)| n).sum();
    until("every upload is being read", || {
        state.body_bytes_held() == held
    })
    .await;
    // Six uploads held open: a health check is answered, and they are still held after it.
    let mut h = tokio::net::TcpStream::connect(addr).await.unwrap();
    h.write_all(
        format!("GET /healthz HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .await
    .unwrap();
    let mut answer = String::new();
    h.read_to_string(&mut answer).await.unwrap();
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    assert_eq!(
        state.body_bytes_held(),
        held,
        "an upload ended before /healthz answered"
    );
    // Each is then cut at the body timeout, in the envelope, and its bytes are given back.
    for (mut s, _) in uploads {
        let mut text = String::new();
        let mut buf = [0u8; 4096];
        while !text.contains("}}") {
            let n = s.read(&mut buf).await.unwrap();
            assert!(n > 0, "closed without an answer: {text}");
            text.push_str(&String::from_utf8_lossy(&buf[..n]));
        }
        assert!(text.starts_with("HTTP/1.1 408"), "{text}");
        assert!(text.contains("\"code\":\"body_timeout\""), "{text}");
    }
    until("the bytes are given back", || state.body_bytes_held() == 0).await;
    server.abort();
}

/// Every number of an answer, wherever it sits, is finite (the server refuses to send a
/// non-finite one, so this holds of any 200; it says which value would not).
fn all_finite(v: &serde_json::Value, at: &str) {
    match v {
        serde_json::Value::Number(n) => {
            assert!(n.as_f64().is_some_and(f64::is_finite), "{at} = {n}")
        }
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| all_finite(x, &format!("{at}[{i}]"))),
        serde_json::Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| all_finite(x, &format!("{at}.{k}"))),
        _ => {}
    }
}

/// Issue 20.5: `move_time` 1e-246 on a versine bang-bang, and modes of 5e-324 and
/// 2.2e-313 rad/s on a sensitivity, were schema-valid and answered 500
/// `non_finite_result`. Each numeric field's floor is where the numbers stay finite: at the
/// floor every route answers with finite numbers, below it a 422 names the field and the
/// range the limits table gives.
#[tokio::test]
async fn every_route_answers_finite_at_the_floors_and_refuses_below_them() {
    use cmdshape::shaping::limits;
    let (app, _) = app();
    let versine_bb = |extra: serde_json::Value| {
        let mut d = json!({"basis": "versine", "method": "bang_bang"});
        d.as_object_mut()
            .unwrap()
            .extend(extra.as_object().unwrap().clone());
        d
    };
    let slow_mode = json!({"basis": "ramped_sinusoid", "method": "closed_form", "modes": [limits::MODE.min], "move_time": limits::MOVE_TIME.min});
    let l1_short =
        json!({"basis": "ramped_sinusoid", "method": "l1", "move_time": limits::MOVE_TIME.min});
    let floors = [
        (
            "/api/design",
            versine_bb(json!({"move_time": limits::MOVE_TIME.min})),
        ),
        ("/api/design", slow_mode.clone()),
        ("/api/design", l1_short.clone()),
        (
            "/api/sensitivity",
            json!({"design": slow_mode, "ratio_min": limits::RATIO_MIN.min, "damping": [0.0, limits::DAMPING_RATIO.max]}),
        ),
        (
            "/api/sensitivity",
            json!({"design": l1_short, "ratio_min": limits::RATIO_MIN.min}),
        ),
        (
            "/api/sensitivity",
            json!({"design": versine_bb(json!({"move_time": limits::MOVE_TIME.min}))}),
        ),
        (
            "/api/spectrum",
            json!({"design": versine_bb(json!({"move_time": limits::MOVE_TIME.min}))}),
        ),
        (
            "/api/spectrum",
            json!({"profile": {"t": [0, 1e-3], "a": [1, -1]}, "modes": [limits::MODE.min]}),
        ),
        // The robot's modes and simulation at the belt ratio's floor (its motor inertias ×
        // 1e6; the design's own simulation takes the design's belt ratio).
        (
            "/api/design",
            json!({"basis": "versine", "method": "mzv", "modes": "robot", "gear_ratio": limits::GEAR_RATIO.min,
                   "output": {"simulation": {"points": 2}}}),
        ),
    ];
    for (uri, body) in &floors {
        let r = crate::server::common::post(&app, uri, body).await;
        assert_eq!(r.status, StatusCode::OK, "{uri} {body}: {}", r.text());
        all_finite(&r.json(), uri);
    }
    // A sweep of a design at the floor ends done, not failed.
    let sweep = json!({"design": versine_bb(json!({"move_time": limits::MOVE_TIME.min})), "methods": ["bang_bang", "closed_form", "l1"], "points": 2});
    let done =
        crate::server::common::finished_job(&app, "/api/sweep", &sweep, Duration::from_secs(60))
            .await;
    all_finite(&done["result"], "sweep");

    let below = [
        (
            "/api/design",
            versine_bb(json!({"move_time": 1e-246})),
            "move_time",
            limits::MOVE_TIME.range(),
        ),
        (
            "/api/sensitivity",
            json!({"design": {"basis": "ramped_sinusoid", "method": "l1", "modes": [5e-324]}}),
            "design.modes[0]",
            limits::MODE.range(),
        ),
        (
            "/api/sensitivity",
            json!({"design": {"basis": "ramped_sinusoid", "method": "closed_form", "modes": [2.2e-313]}}),
            "design.modes[0]",
            limits::MODE.range(),
        ),
        (
            "/api/sensitivity",
            json!({"design": crate::server::common::design("closed_form"), "ratio_min": 5e-324}),
            "ratio_min",
            format!("{} ≤ ratio_min", limits::RATIO_MIN.min),
        ),
        (
            "/api/spectrum",
            json!({"profile": {"t": [0, 1e-3], "a": [1, -1]}, "modes": [1e-300]}),
            "modes[0]",
            limits::MODE.range(),
        ),
        (
            "/api/sweep",
            json!({"design": versine_bb(json!({"move_time": 1e-246})), "points": 2}),
            "design.move_time",
            limits::MOVE_TIME.range(),
        ),
        // 5e-324 made J5/r² infinite: "the Schur iteration did not converge".
        (
            "/api/design",
            json!({"basis": "versine", "method": "mzv", "modes": "robot", "gear_ratio": 5e-324,
                   "output": {"simulation": {"points": 2}}}),
            "gear_ratio",
            limits::GEAR_RATIO.range(),
        ),
    ];
    for (uri, body, field, range) in below {
        let r = crate::server::common::post(&app, uri, &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{uri} {body}: {}",
            r.text()
        );
        assert_eq!(
            r.error().1.as_deref(),
            Some(field),
            "{uri} {body}: {}",
            r.text()
        );
        let message = r.json()["error"]["message"].as_str().unwrap().to_string();
        assert!(message.contains(&range), "{uri}: {message} lacks {range}");
    }
    // The floors are what the schema and the defaults say.
    let defaults = crate::server::common::get(&app, "/api/defaults")
        .await
        .json();
    let design_limits = defaults["design_limits"]["fields"].as_array().unwrap();
    let of = |name: &str| {
        design_limits
            .iter()
            .find(|f| f["field"] == name)
            .unwrap_or_else(|| panic!("{name} not in design_limits"))
            .clone()
    };
    assert_eq!(of("move_time")["min"], limits::MOVE_TIME.min);
    assert_eq!(of("modes[]")["min"], limits::MODE.min);
    assert_eq!(of("modes[]")["min_exclusive"], false);
}

/// Issue 20.4: the request timeout runs from the request's arrival, not from when its
/// computation asked for a slot: a body that took longer than the timeout to arrive leaves
/// nothing of it, and even a closed-form design (milliseconds) is a 503 without running.
#[tokio::test(start_paused = true)]
async fn the_request_timeout_counts_from_arrival_the_body_included() {
    let (app, state) = app_with(Config {
        http: HttpLimits {
            request_timeout: Duration::from_secs(2),
            ..HttpLimits::default()
        },
        ..Config::default()
    });
    let body = crate::server::common::design("closed_form").to_string();
    let slow_body = |gap: Duration| {
        let (head, tail) = body.split_at(5);
        let (head, tail) = (head.as_bytes().to_vec(), tail.as_bytes().to_vec());
        let parts = futures_util::stream::iter([(head, Duration::ZERO), (tail, gap)]).then(
            |(bytes, gap)| async move {
                tokio::time::sleep(gap).await;
                Ok::<_, std::io::Error>(bytes)
            },
        );
        Body::from_stream(parts)
    };
    // The body arrives within the timeout: the design is answered.
    let r = send(
        &app,
        post_body(
            "/api/design",
            "application/json",
            slow_body(Duration::from_secs(1)),
        ),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    // It takes 3 s to arrive, past the 2 s timeout: a 503 the moment it is read, and the
    // design never ran.
    let start = tokio::time::Instant::now();
    let r = send(
        &app,
        post_body(
            "/api/design",
            "application/json",
            slow_body(Duration::from_secs(3)),
        ),
    )
    .await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.error().0, "request_timeout");
    assert!(
        r.json()["error"]["message"]
            .as_str()
            .unwrap()
            .contains("counted from the request's arrival"),
        "{}",
        r.text()
    );
    assert_eq!(start.elapsed(), Duration::from_secs(3));
    assert_eq!(state.computations_running(), 0);
}

/// Issue 20.4: a 3 s request timeout answered at 24.3 s with CPU until 33 s. A design that
/// runs past its timeout is answered 503 and its solver, seeing the cancel, stops.
#[tokio::test]
async fn a_design_past_its_request_timeout_is_a_503_and_its_solver_stops() {
    let (app, state) = app_with(one_slot(Duration::from_millis(300)));
    let r = crate::server::common::post(&app, "/api/design", &slow_design()).await;
    assert_eq!(r.status, StatusCode::SERVICE_UNAVAILABLE, "{}", r.text());
    assert_eq!(r.error().0, "request_timeout");
    until_within("the solve stops", STOPS_WITHIN, || {
        state.computations_running() == 0
    })
    .await;
}

/// Issue 20.3: lanes by cost. With the only expensive slot held, the page's own requests (a
/// benchmark `l1` design and its sensitivity, cheap by their counts, and the series of a
/// simulation the server kept) are answered, while a clarabel fit on the whole grid, a
/// sensitivity of many curve points — expensive by theirs, whatever their method — and a
/// simulation not kept wait for it (and pass the request timeout).
#[tokio::test]
async fn requests_take_the_lane_their_cost_says() {
    let (app, state) = app_with(one_slot(Duration::from_millis(500)));
    let simulated = |rho: f64, series: serde_json::Value| {
        json!({"basis": "ramped_sinusoid", "method": "l1", "rho": rho,
               "output": {"simulation": {"series": series, "points": 50}}})
    };
    // the page's figures' request: simulated (heavy), and kept
    let r = crate::server::common::post(&app, "/api/design", &simulated(0.5, json!(["t"]))).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_eq!(r.json()["simulation"]["cached"], false);
    let (release, held) = std::sync::mpsc::channel::<()>();
    let holder = {
        let state = state.clone();
        tokio::spawn(async move {
            state
                .compute(Lane::Heavy, move |_| {
                    let _ = held.recv();
                    Ok(())
                })
                .await
        })
    };
    until("the slot is taken", || state.computations_running() == 1).await;
    let benchmark_l1 = crate::server::common::design("l1");
    let cheap = [
        ("/api/design", benchmark_l1.clone()),
        ("/api/sensitivity", json!({ "design": benchmark_l1 })),
    ];
    for (uri, body) in &cheap {
        let r = crate::server::common::post(&app, uri, body).await;
        assert_eq!(r.status, StatusCode::OK, "{uri}: {}", r.text());
    }
    // its series: the kept run, in the light lane
    let series = simulated(0.5, json!(["t", "end_effector_acceleration"]));
    let r = crate::server::common::post(&app, "/api/design", &series).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_eq!(r.json()["simulation"]["cached"], true);
    assert_eq!(
        r.json()["simulation"]["series"]["end_effector_acceleration"]
            .as_array()
            .map(Vec::len),
        Some(50)
    );
    let many_points = json!({
        "design": {"basis": "versine", "method": "closed_form", "segments": 16, "harmonics": 60},
        "points": 2001,
        "damping": [0.0, 0.05, 0.1],
    });
    let expensive = [
        ("/api/design", slow_design()),
        ("/api/sensitivity", many_points),
        ("/api/design", simulated(0.6, json!(["t"]))),
    ];
    for (uri, body) in &expensive {
        let r = crate::server::common::post(&app, uri, body).await;
        assert_eq!(
            r.status,
            StatusCode::SERVICE_UNAVAILABLE,
            "{uri}: {}",
            r.text()
        );
        assert!(
            r.json()["error"]["message"]
                .as_str()
                .unwrap()
                .contains("no computing slot came free"),
            "{uri}: {}",
            r.text()
        );
    }
    release.send(()).unwrap();
    let _ = holder.await.unwrap();
}

/// Issue 20.3: the fit budget counts the solver (the same fit took 43 ms with the active
/// set and 10.2 s with clarabel on the whole grid), a sweep counts its points times that,
/// and a sensitivity has a compute budget (8.5 s, about 12× the spectrum budget, had none).
#[tokio::test]
async fn budgets_follow_the_solver_the_points_and_the_curves() {
    use cmdshape::budget::{Budget, fit_work, solver_factor};
    use cmdshape::shaping::DesignRequest;
    let (app, _) = app();
    let budget = Budget::default();
    let big = |solver: &str, cutting_planes: bool| {
        json!({"basis": "ramped_sinusoid", "method": "l1", "solver": solver,
               "cutting_planes": cutting_planes, "grid_points": 20000, "harmonics": 60})
    };
    // The same grid: the active set's fit is in the design budget, clarabel's whole-grid
    // one is 240 times the work and is not.
    let active: DesignRequest = serde_json::from_value(big("active_set", true)).unwrap();
    let whole: DesignRequest = serde_json::from_value(big("clarabel", false)).unwrap();
    assert_eq!(solver_factor(&active), 1.0);
    assert_eq!(solver_factor(&whole), 240.0);
    assert_eq!(fit_work(&whole), 240.0 * fit_work(&active));
    assert!(fit_work(&active) <= budget.design_fit_work);
    assert!(fit_work(&whole) > budget.design_fit_work);
    let r = crate::server::common::post(&app, "/api/design", &big("clarabel", false)).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(
        r.error(),
        ("over_budget".to_string(), Some("grid_points".to_string()))
    );
    // A sweep: 208 points of the same clarabel fit (the issue's 18 min) is over the sweep
    // budget; the active set's is within it.
    for (solver, cutting_planes, ok) in [("active_set", true, true), ("clarabel", false, false)] {
        let sweep = json!({"design": big(solver, cutting_planes), "points": 208});
        let r = crate::server::common::post(&app, "/api/sweep", &sweep).await;
        if ok {
            assert_eq!(r.status, StatusCode::ACCEPTED, "{}", r.text());
            let id = r.json()["id"].as_str().unwrap().to_string();
            let d = crate::server::common::delete(&app, &format!("/api/jobs/{id}")).await;
            assert!(d.status.is_success(), "{}", d.text());
        } else {
            assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
            assert_eq!(
                r.error(),
                ("over_budget".to_string(), Some("points".to_string()))
            );
        }
    }
    // A sensitivity of 16 segments × 60 harmonics × 2 modes × 8 dampings × 2001 points.
    let sensitivity = json!({
        "design": {"basis": "versine", "method": "closed_form", "segments": 16, "harmonics": 60},
        "points": 2001,
        "damping": [0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5],
    });
    let r = crate::server::common::post(&app, "/api/sensitivity", &sensitivity).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(
        r.error(),
        ("over_budget".to_string(), Some("points".to_string()))
    );
    assert!(r.text().contains("sensitivity work"), "{}", r.text());
}

/// Issue 20.8: the results cap counted a job's JSON only, so a 256 MiB cap held 800 MB
/// (the typed value a CSV is made from was kept beside it). Two results whose JSON alone
/// fits the cap but whose JSON and numbers do not: the older is evicted.
#[tokio::test]
async fn the_results_cap_counts_the_typed_value_beside_the_json() {
    use crate::server::common::{finished_job, get};
    let body = json!({ "design": crate::server::common::design("closed_form"), "points": 3 });
    // The size of one result, from a server without a tight cap.
    let (app, _) = app();
    let done = finished_job(&app, "/api/sweep", &body, Duration::from_secs(60)).await;
    let id = done["id"].as_str().unwrap();
    let text = get(&app, &format!("/api/jobs/{id}/result")).await.text();
    let numbers = text
        .split(|c: char| !(c.is_ascii_digit() || "-+.eE".contains(c)))
        .filter(|t| t.starts_with(|c: char| c.is_ascii_digit() || c == '-'))
        .count();
    assert!(numbers > 10, "{text}");
    // Twice the JSON fits this cap; twice JSON plus 8 bytes a number does not.
    let cap = 2 * text.len() + 8 * numbers;
    let mut config = Config::default();
    config.jobs.max_finished_bytes = cap;
    let (app, _) = app_with(config);
    let first = finished_job(&app, "/api/sweep", &body, Duration::from_secs(60)).await;
    let _second = finished_job(&app, "/api/sweep", &body, Duration::from_secs(60)).await;
    let r = get(&app, first["url"].as_str().unwrap()).await;
    assert_eq!(r.status, StatusCode::NOT_FOUND, "{}", r.text());
    assert_eq!(r.error().0, "job_evicted");
}
