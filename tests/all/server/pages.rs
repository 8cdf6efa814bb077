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

/// Issue 19.9: the page's method menu is the server's method list (it missed MZV and the
/// hump EIs when it was written by hand): every method of `GET /api/defaults`, in its order,
/// each with its family, caps and shaper flag, which the page's method lists read.
#[tokio::test]
async fn the_method_menu_is_the_servers_method_list() {
    let (app, _) = app();
    let html = get(&app, "/").await.text();
    let select = &html[html.find(r#"<select id="method""#).unwrap()..];
    let select = &select[..select.find("</select>").unwrap()];
    let options: Vec<(String, String, bool, bool)> = select
        .split("<option ")
        .skip(1)
        .map(|o| {
            let tag = &o[..o.find('>').unwrap()];
            let attr = |name: &str| {
                let at = tag.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                tag[at..at + tag[at..].find('"').unwrap()].to_string()
            };
            (
                attr("value"),
                attr("data-family"),
                tag.contains(" data-caps"),
                tag.contains(" data-shaper"),
            )
        })
        .collect();
    let defaults = get(&app, "/api/defaults").await.json();
    let methods: Vec<(String, String, bool, bool)> = defaults["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["name"].as_str().unwrap().to_string(),
                m["family"].as_str().unwrap().to_string(),
                m["takes_caps"].as_bool().unwrap(),
                !m["shaper"].is_null(),
            )
        })
        .collect();
    assert_eq!(options, methods);
    for m in ["mzv", "2hump_ei", "3hump_ei", "given"] {
        assert!(options.iter().any(|o| o.0 == m), "{m} in the menu");
    }
}

#[tokio::test]
async fn static_files_are_the_ones_built_into_the_binary() {
    let (app, _) = app();
    for path in ["js/main.js", "css/app.css", "vendor/uplot/uPlot.esm.js"] {
        let r = get(&app, &format!("/static/{path}")).await;
        assert_eq!(r.status, StatusCode::OK, "{path}");
        let on_disk = std::fs::read(format!("{}/static/{path}", cmdshape_tests::ROOT)).unwrap();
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
        let on_disk = std::fs::read(format!("{}/docs/{name}", cmdshape_tests::ROOT)).unwrap();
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

/// The page preloads its whole module graph at once (docs/page.md, *Loading*): one
/// `<link rel="modulepreload">` per module that `main.js` imports, directly or not (found
/// here by following the `from "…"` of the repository's files), the import map's uPlot
/// included, and nothing else; each is served as JavaScript.
#[tokio::test]
async fn the_page_preloads_every_module_it_imports() {
    use std::collections::BTreeSet;
    use std::path::Path;
    let (app, _) = app();
    let html = get(&app, "/").await.text();
    let preloaded: BTreeSet<String> = html
        .split(r#"<link rel="modulepreload" href=""#)
        .skip(1)
        .map(|s| s[..s.find('"').unwrap()].to_string())
        .collect();
    let root = Path::new(cmdshape_tests::ROOT).join("static");
    let mut graph = BTreeSet::new();
    let mut todo = vec!["/static/js/main.js".to_string()];
    while let Some(url) = todo.pop() {
        if !graph.insert(url.clone()) {
            continue;
        }
        let text = std::fs::read_to_string(root.join(&url["/static/".len()..])).unwrap();
        for spec in text.split(" from \"").skip(1) {
            let spec = &spec[..spec.find('"').unwrap()];
            let next = if spec == "uplot" {
                "/static/vendor/uplot/uPlot.esm.js".to_string()
            } else {
                let dir = &url[..url.rfind('/').unwrap()];
                let mut parts: Vec<&str> = dir.split('/').collect();
                for seg in spec.split('/') {
                    match seg {
                        "." => {}
                        ".." => {
                            parts.pop();
                        }
                        s => parts.push(s),
                    }
                }
                parts.join("/")
            };
            todo.push(next);
        }
    }
    assert!(graph.len() > 30, "the module graph: {graph:?}");
    assert_eq!(preloaded, graph, "the preloads are the module graph");
    for url in &preloaded {
        let r = get(&app, url).await;
        assert_eq!(r.status, StatusCode::OK, "{url}");
        assert!(
            r.header(header::CONTENT_TYPE)
                .is_some_and(|t| t.contains("javascript")),
            "{url}"
        );
    }
}
