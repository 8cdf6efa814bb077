//! Issue 10, items 1, 8 and 10: no page on another origin can drive the server (Host,
//! Origin and Content-Type checks), every response carries the security headers, and every
//! refusal, 404, 414 and 431 included, is in the JSON envelope.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use cmdshape::server::{Access, Config};
use serde_json::json;

use crate::server::common::*;

type Header = (&'static str, &'static str);

/// The sweep of the issue's reproduction.
fn sweep_body() -> String {
    json!({"design": {"basis": "ramped_sinusoid", "method": "closed_form"}, "points": 2})
        .to_string()
}

fn post_with(uri: &str, headers: &[(&str, &str)], body: String) -> Request<Body> {
    let mut b = Request::post(uri);
    for (k, v) in headers {
        b = b.header(*k, *v);
    }
    b.body(Body::from(body)).unwrap()
}

#[tokio::test]
async fn the_issues_cross_site_sweep_is_refused_and_starts_no_job() {
    let (app, state) = app();
    // curl -X POST -H 'Content-Type:' -H 'Origin: https://evil.example'
    //      -H 'Host: attacker.example' --data-binary '{…"points":2}' /api/sweep
    let r = send(
        &app,
        post_with(
            "/api/sweep",
            &[
                ("origin", "https://evil.example"),
                ("host", "attacker.example"),
            ],
            sweep_body(),
        ),
    )
    .await;
    assert_eq!(r.status, StatusCode::FORBIDDEN, "{}", r.text());
    assert_eq!(r.error(), ("host_not_allowed".into(), None));
    // Each check alone refuses it too.
    let cases: [(&[Header], StatusCode, &str); 6] = [
        // DNS rebinding: the attacker's name resolves to 127.0.0.1, same-origin to the page.
        (
            &[
                ("host", "attacker.example:8080"),
                ("origin", "http://attacker.example:8080"),
                ("content-type", "application/json"),
            ],
            StatusCode::FORBIDDEN,
            "host_not_allowed",
        ),
        // A page elsewhere posting JSON (its preflight would fail; a no-cors fetch too).
        (
            &[
                ("host", "127.0.0.1:8080"),
                ("origin", "https://evil.example"),
                ("content-type", "application/json"),
            ],
            StatusCode::FORBIDDEN,
            "origin_not_allowed",
        ),
        // Another local server's page is another origin.
        (
            &[
                ("host", "localhost:8080"),
                ("origin", "http://localhost:3000"),
                ("content-type", "application/json"),
            ],
            StatusCode::FORBIDDEN,
            "origin_not_allowed",
        ),
        // A sandboxed frame or a file: page.
        (
            &[
                ("host", "localhost:8080"),
                ("origin", "null"),
                ("content-type", "application/json"),
            ],
            StatusCode::FORBIDDEN,
            "origin_not_allowed",
        ),
        // sendBeacon / no-cors fetch of a Blob: no Content-Type, or a CORS-safe one.
        (
            &[("host", "127.0.0.1:8080")],
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
        ),
        (
            &[("host", "127.0.0.1:8080"), ("content-type", "text/plain")],
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
        ),
    ];
    for (headers, status, code) in cases {
        let r = send(&app, post_with("/api/sweep", headers, sweep_body())).await;
        assert_eq!(r.status, status, "{headers:?}: {}", r.text());
        assert_eq!(r.error().0, code, "{headers:?}");
    }
    assert_eq!(
        state.jobs.pending_count(),
        0,
        "a refused request started a job"
    );
    // The page itself (same origin), and a script without Origin, are served.
    for headers in [
        &[
            ("host", "127.0.0.1:8080"),
            ("origin", "http://127.0.0.1:8080"),
            ("content-type", "application/json"),
        ][..],
        &[
            ("host", "localhost:8080"),
            ("origin", "http://localhost:8080"),
            ("content-type", "application/json"),
        ],
        &[("host", "[::1]:8080"), ("content-type", "application/json")],
        &[
            ("host", "cmdshape.localhost"),
            ("content-type", "application/json; charset=utf-8"),
        ],
    ] {
        let r = send(&app, post_with("/api/sweep", headers, sweep_body())).await;
        assert_eq!(r.status, StatusCode::ACCEPTED, "{headers:?}: {}", r.text());
    }
}

#[tokio::test]
async fn allowed_hosts_and_origins_are_answered() {
    let (app, _) = app_with(Config {
        access: Access {
            allow_hosts: vec!["workbench.lan".into()],
            allow_origins: vec!["https://notebook.example".into()],
        },
        ..Config::default()
    });
    let design = design("zv").to_string();
    let ok = [
        vec![
            ("host", "WorkBench.lan:8080"),
            ("origin", "http://workbench.lan:8080"),
        ],
        vec![
            ("host", "localhost:8080"),
            ("origin", "https://notebook.example"),
        ],
    ];
    for mut headers in ok {
        headers.push(("content-type", "application/json"));
        let r = send(&app, post_with("/api/design", &headers, design.clone())).await;
        assert_eq!(r.status, StatusCode::OK, "{headers:?}: {}", r.text());
    }
    let r = send(
        &app,
        post_with(
            "/api/design",
            &[("host", "other.lan"), ("content-type", "application/json")],
            design.clone(),
        ),
    )
    .await;
    assert_eq!(r.error().0, "host_not_allowed");
    // A GET from another origin is refused as well (a cross-origin read or a DELETE).
    let r = send(
        &app,
        Request::delete("/api/jobs/123")
            .header("origin", "https://evil.example")
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(r.status, StatusCode::FORBIDDEN);
    assert_eq!(r.error().0, "origin_not_allowed");
}

#[tokio::test]
async fn every_response_carries_the_security_headers() {
    let (app, _) = app();
    let responses = [
        get(&app, "/").await,
        get(&app, "/static/js/main.js").await,
        get(&app, "/api/defaults").await,
        get(&app, "/no/such/route").await,
        post(&app, "/api/design", &json!({"basis": "nope"})).await,
        send(
            &app,
            Request::get("/healthz")
                .header("host", "attacker.example")
                .body(Body::empty())
                .unwrap(),
        )
        .await,
    ];
    for r in &responses {
        assert_eq!(r.header(header::X_CONTENT_TYPE_OPTIONS), Some("nosniff"));
        assert_eq!(r.header(header::X_FRAME_OPTIONS), Some("DENY"));
        let csp = r.header(header::CONTENT_SECURITY_POLICY).unwrap();
        assert!(csp.contains("frame-ancestors 'none'"), "{csp}");
        assert!(csp.contains("default-src 'self'"), "{csp}");
        // Scripts: this server's files and the hashes of the page's inline import map, no
        // 'unsafe-inline'.
        let script = csp
            .split(';')
            .find(|d| d.trim().starts_with("script-src"))
            .unwrap();
        assert!(!script.contains("unsafe"), "{script}");
    }
}

/// The CSP's hashes are those of the page's inline scripts, so the browser runs the import
/// map and nothing else inline.
#[tokio::test]
async fn the_csp_allows_exactly_the_inline_scripts_of_the_page() {
    use base64::Engine;
    use sha2::{Digest, Sha256};
    let (app, _) = app();
    let r = get(&app, "/").await;
    let html = r.text();
    let csp = r
        .header(header::CONTENT_SECURITY_POLICY)
        .unwrap()
        .to_string();
    let mut inline = 0;
    for part in html.split("<script").skip(1) {
        let (tag, rest) = part.split_once('>').unwrap();
        let body = rest.split("</script>").next().unwrap();
        if tag.contains(" src=") {
            assert!(body.is_empty());
            continue;
        }
        inline += 1;
        let hash = base64::engine::general_purpose::STANDARD.encode(Sha256::digest(body));
        assert!(csp.contains(&format!("'sha256-{hash}'")), "{csp}");
    }
    assert_eq!(csp.matches("'sha256-").count(), inline, "{csp}");
}

#[tokio::test]
async fn not_found_uri_too_long_and_headers_too_large_are_in_the_envelope() {
    let (app, _) = app();
    let r = get(&app, "/static/js/nothing-here.js").await;
    assert_eq!(r.status, StatusCode::NOT_FOUND);
    assert_eq!(r.error().0, "not_found");
    let long = format!("/api/modes?theta2={}", "1,".repeat(5000));
    let r = get(&app, &long).await;
    assert_eq!(r.status, StatusCode::URI_TOO_LONG);
    assert_eq!(r.error().0, "uri_too_long");
    let r = send(
        &app,
        Request::get("/healthz")
            .header("x-filler", "a".repeat(40_000))
            .body(Body::empty())
            .unwrap(),
    )
    .await;
    assert_eq!(r.status, StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE);
    assert_eq!(r.error().0, "headers_too_large");
    let mut many = Request::get("/healthz");
    for k in 0..150 {
        many = many.header(format!("x-h{k}"), "1");
    }
    let r = send(&app, many.body(Body::empty()).unwrap()).await;
    assert_eq!(r.status, StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE);
    assert_eq!(r.error().0, "headers_too_large");
}

/// A path segment that is not UTF-8 (`%FF`) is a 400 in the envelope naming the parameter,
/// not axum's plain-text "Invalid URL".
#[tokio::test]
async fn a_path_that_is_not_utf8_is_a_400_in_the_envelope() {
    let (app, _) = app();
    for (uri, param) in [
        ("/static/%FF", "path"),
        ("/docs/%FF", "name"),
        ("/api/jobs/%FF", "id"),
        ("/api/jobs/%FF/events", "id"),
        ("/api/jobs/%FF/result", "id"),
    ] {
        let r = get(&app, uri).await;
        assert_eq!(r.status, StatusCode::BAD_REQUEST, "{uri}");
        assert_eq!(
            r.error(),
            ("invalid_path".to_string(), Some(param.to_string())),
            "{uri}"
        );
    }
    let r = delete(&app, "/api/jobs/%FF").await;
    assert_eq!(r.status, StatusCode::BAD_REQUEST);
    assert_eq!(r.error().0, "invalid_path");
}
