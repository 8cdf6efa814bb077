//! The page, its static files, and the health check.

use axum::http::{StatusCode, header};
use cmdshape::server::{Config, VERSION};

use crate::common::*;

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
async fn static_files_are_served_from_the_configured_directory() {
    let dir = std::env::temp_dir().join(format!("cmdshape-static-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("js")).unwrap();
    std::fs::write(dir.join("js/main.js"), "export const x = 1;\n").unwrap();
    let (app, _) = app_with(Config {
        static_dir: dir.clone(),
        ..Config::default()
    });
    let r = get(&app, "/static/js/main.js").await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(r.text(), "export const x = 1;\n");
    assert!(
        r.header(header::CONTENT_TYPE)
            .unwrap()
            .contains("javascript")
    );
    assert_eq!(
        get(&app, "/static/js/none.js").await.status,
        StatusCode::NOT_FOUND
    );
    // No way out of the directory.
    assert_eq!(
        get(&app, "/static/../Cargo.toml").await.status,
        StatusCode::NOT_FOUND
    );
    std::fs::remove_dir_all(dir).ok();
}

#[tokio::test]
async fn healthz() {
    let (app, _) = app();
    let r = get(&app, "/healthz").await;
    assert_eq!(r.status, StatusCode::OK);
    assert_eq!(r.json()["status"], "ok");
    assert_eq!(r.json()["version"], VERSION);
}
