//! Helpers shared by the server tests: requests through the router with `oneshot`, and
//! polling of jobs.

use std::time::{Duration, Instant};

use axum::Router;
use axum::body::{Body, Bytes};
use axum::http::{HeaderMap, Method, Request, StatusCode, header};
use cmdshape::server::{AppState, Config, JobLimits, router};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

pub struct Resp {
    pub status: StatusCode,
    pub headers: HeaderMap,
    pub body: Bytes,
}

impl Resp {
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "not JSON ({e}), status {}: {}",
                self.status,
                String::from_utf8_lossy(&self.body)
            )
        })
    }

    pub fn text(&self) -> String {
        String::from_utf8(self.body.to_vec()).expect("UTF-8 body")
    }

    pub fn header(&self, name: header::HeaderName) -> Option<&str> {
        self.headers.get(name).and_then(|v| v.to_str().ok())
    }

    /// The error envelope's (code, field).
    pub fn error(&self) -> (String, Option<String>) {
        let v = self.json();
        let e = &v["error"];
        assert!(e["message"].is_string(), "no message in {v}");
        (
            e["code"].as_str().unwrap_or("").to_string(),
            e["field"].as_str().map(str::to_string),
        )
    }
}

/// A router on a fresh state with the default limits.
pub fn app() -> (Router, AppState) {
    app_with(Config::default())
}

pub fn app_with(config: Config) -> (Router, AppState) {
    let state = AppState::new(config);
    (router(state.clone()), state)
}

pub fn app_with_jobs(jobs: JobLimits) -> (Router, AppState) {
    app_with(Config {
        jobs,
        ..Config::default()
    })
}

/// Send `req` through the router, as a client would: with `Host: localhost` unless the
/// request names a Host of its own (the server refuses a request without one).
pub async fn send(app: &Router, mut req: Request<Body>) -> Resp {
    with_host(&mut req);
    let res = app.clone().oneshot(req).await.expect("infallible");
    let status = res.status();
    let headers = res.headers().clone();
    let body = res.into_body().collect().await.expect("body").to_bytes();
    Resp {
        status,
        headers,
        body,
    }
}

/// Give `req` the `Host: localhost` every client sends, unless it has a Host already.
pub fn with_host(req: &mut Request<Body>) {
    if !req.headers().contains_key(header::HOST) {
        req.headers_mut()
            .insert(header::HOST, header::HeaderValue::from_static("localhost"));
    }
}

pub async fn get(app: &Router, uri: &str) -> Resp {
    send(app, Request::get(uri).body(Body::empty()).unwrap()).await
}

pub async fn delete(app: &Router, uri: &str) -> Resp {
    send(
        app,
        Request::builder()
            .method(Method::DELETE)
            .uri(uri)
            .body(Body::empty())
            .unwrap(),
    )
    .await
}

pub async fn post_raw(app: &Router, uri: &str, body: impl Into<Body>) -> Resp {
    send(
        app,
        Request::post(uri)
            .header(header::CONTENT_TYPE, "application/json")
            .body(body.into())
            .unwrap(),
    )
    .await
}

pub async fn post(app: &Router, uri: &str, body: &Value) -> Resp {
    post_raw(app, uri, body.to_string()).await
}

/// The benchmark design request (RS, L = 20, N = 2000) with a method.
pub fn design(method: &str) -> Value {
    json!({ "basis": "ramped_sinusoid", "method": method })
}

/// Poll a job until it is finished (or panic after `limit`); returns every view seen.
pub async fn wait_job(app: &Router, id: &str, limit: Duration) -> Vec<Value> {
    let start = Instant::now();
    let mut seen = Vec::new();
    loop {
        let r = get(app, &format!("/api/jobs/{id}")).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        let v = r.json();
        let status = v["status"].as_str().unwrap().to_string();
        seen.push(v);
        if matches!(status.as_str(), "done" | "failed" | "cancelled") {
            return seen;
        }
        assert!(
            start.elapsed() < limit,
            "job {id} not finished after {limit:?}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// Start a job at `uri`, expecting 202, and return its id.
pub async fn start_job(app: &Router, uri: &str, body: &Value) -> String {
    let r = post(app, uri, body).await;
    assert_eq!(r.status, StatusCode::ACCEPTED, "{}", r.text());
    let v = r.json();
    let id = v["id"].as_str().unwrap().to_string();
    assert_eq!(v["url"], format!("/api/jobs/{id}"));
    assert_eq!(
        r.header(header::LOCATION),
        Some(format!("/api/jobs/{id}").as_str())
    );
    id
}

/// Run a job at `uri` to its end (at most `limit`), expecting `done`: its last view.
pub async fn finished_job(app: &Router, uri: &str, body: &Value, limit: Duration) -> Value {
    let id = start_job(app, uri, body).await;
    let last = wait_job(app, &id, limit).await.pop().unwrap();
    assert_eq!(last["status"], "done", "{last}");
    last
}

/// A small CSV reader (the server's CSV has no quoted numbers): header and rows of cells.
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = split_csv_line(lines.next().expect("header row"));
    let rows = lines.map(split_csv_line).collect();
    (header, rows)
}

fn split_csv_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Remove the wall-clock fields of a design result (they differ run to run).
pub fn without_timing(mut v: Value) -> Value {
    if let Some(s) = v.get_mut("solver").and_then(Value::as_object_mut) {
        s.remove("time_ms");
        // The second of two identical requests may be answered by the server's cache.
        s.remove("cached");
    }
    v
}

/// GET `uri` as a CSV download: 200, served as `cmdshape-{name}.csv`; its header and rows.
pub async fn get_csv(app: &Router, uri: &str, name: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let r = get(app, uri).await;
    assert_eq!(r.status, StatusCode::OK, "{uri}: {}", r.text());
    assert_eq!(
        r.header(header::CONTENT_DISPOSITION),
        Some(format!("attachment; filename=\"cmdshape-{name}.csv\"").as_str()),
        "{uri}"
    );
    parse_csv(&r.text())
}
