//! The page, its static files, and the health check.

use axum::http::{StatusCode, header};
use cmdshape::server::VERSION;

use crate::server::common::*;

#[tokio::test]
async fn the_page_renders_with_the_version_and_loads_its_module() {
    let (app, _) = app();
    let r = get(&app, "/").await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(
        r.header(header::CONTENT_TYPE),
        Some("text/html; charset=utf-8")
    );
    let html = r.text();
    assert!(html.contains(VERSION), "{html}");
    assert!(html.contains("/static/js/main.js"), "{html}");
}

#[tokio::test]
async fn static_files_are_the_ones_built_into_the_binary() {
    let (app, _) = app();
    for path in ["js/main.js", "css/app.css", "vendor/uplot/uPlot.esm.js"] {
        let r = get(&app, &format!("/static/{path}")).await;
        assert_eq!(r.status, StatusCode::OK, "{path}");
        let on_disk =
            std::fs::read(format!("{}/static/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
        assert_eq!(r.body.as_ref(), on_disk.as_slice(), "{path}");
    }
    assert!(
        get(&app, "/static/js/main.js")
            .await
            .header(header::CONTENT_TYPE)
            .unwrap()
            .contains("javascript")
    );
    assert_eq!(
        get(&app, "/static/css/app.css")
            .await
            .header(header::CONTENT_TYPE),
        Some("text/css")
    );
    // A missing file, a way out of the directory, a directory: 404 in the envelope.
    for path in [
        "/static/js/none.js",
        "/static/../Cargo.toml",
        "/static/%2e%2e/Cargo.toml",
        "/static/js",
        "/static/js//main.js",
    ] {
        let r = get(&app, path).await;
        assert_eq!(r.status, StatusCode::NOT_FOUND, "{path}");
        assert_eq!(r.error().0, "not_found", "{path}");
    }
}

#[tokio::test]
async fn the_docs_are_served_as_built_into_the_binary() {
    let (app, _) = app();
    for name in ["api.md", "page.md", "method.md"] {
        let r = get(&app, &format!("/docs/{name}")).await;
        assert_eq!(r.status, StatusCode::OK, "{name}");
        assert_eq!(
            r.header(header::CONTENT_TYPE),
            Some("text/plain; charset=utf-8")
        );
        let on_disk = std::fs::read(format!("{}/docs/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap();
        assert_eq!(r.body.as_ref(), on_disk.as_slice(), "{name}");
    }
    // The page links the docs it is served with.
    let html = get(&app, "/").await.text();
    assert!(html.contains("href=\"/docs/page.md\""), "{html}");
    // The § numbers its tooltips cite are docs/method.md's sections.
    assert!(html.contains("href=\"/docs/method.md\""), "{html}");
    for path in [
        "/docs/none.md",
        "/docs/..%2FCargo.toml",
        "/docs/%2e%2e%2fREADME.md",
        "/docs/api",
        "/docs/",
    ] {
        let r = get(&app, path).await;
        assert_eq!(r.status, StatusCode::NOT_FOUND, "{path}");
        assert_eq!(r.error().0, "not_found", "{path}");
    }
}

#[tokio::test]
async fn healthz() {
    let (app, _) = app();
    let r = get(&app, "/healthz").await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(r.json()["status"], "ok");
    assert_eq!(r.json()["version"], VERSION);
}
