//! The browser page (`/`, rendered with askama), its static files (`/static/`), the
//! project's docs (`/docs/`, which the page links), and `/healthz`.
//!
//! The static files are compiled into the binary ([`STATIC`], the crate's `static/` at build
//! time), so an installed `cmdshape serve` works anywhere and never serves a file from the
//! directory it was started in.

use std::sync::OnceLock;

use askama::Template;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{Html, IntoResponse, Response};
use base64::Engine;
use include_dir::{Dir, include_dir};
use serde::Serialize;
use sha2::{Digest, Sha256};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::download::json_response;
use super::error::AppError;
use super::error::FileErrors;
use super::extract::ApiPath;
use super::reference::{MethodEntry, MethodFamily};
use crate::shaping::Method;

/// The crate version, shown on the page and by `/healthz`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The page's static files (JS modules, CSS, the vendored uPlot), as built into the binary.
pub static STATIC: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/static");

/// The project's docs (`docs/*.md`), built in like [`STATIC`]: the page's header and glossary
/// link them, and they must describe the binary that serves them.
pub static DOCS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/docs");

/// `templates/index.html`: the version, and the method menu the server's methods make.
#[derive(Template)]
#[template(path = "index.html")]
pub struct IndexPage {
    pub version: &'static str,
    /// Every method of the API (`GET /api/defaults`' `methods`), grouped by family: the page
    /// reads its method lists from these options' data attributes.
    pub method_menu: Vec<MenuGroup>,
    /// Every ES module of the page ([`page_modules`]), preloaded from the page's head.
    pub modules: Vec<&'static str>,
}

/// The page's ES modules, paths under `/static/`: every `.js` of `static/js/` and the
/// vendored uPlot's module. The page's `<link rel="modulepreload">` of each lets the browser
/// fetch and compile the whole graph at once instead of one import level after another
/// (docs/page.md, *Loading*).
pub fn page_modules() -> Vec<&'static str> {
    fn walk(dir: &'static Dir<'static>, out: &mut Vec<&'static str>) {
        for f in dir.files() {
            if let Some(p) = f.path().to_str().filter(|p| p.ends_with(".js")) {
                out.push(p);
            }
        }
        for d in dir.dirs() {
            walk(d, out);
        }
    }
    let mut out = Vec::new();
    if let Some(js) = STATIC.get_dir("js") {
        walk(js, &mut out);
    }
    if STATIC.get_file(UPLOT_MODULE).is_some() {
        out.push(UPLOT_MODULE);
    }
    out.sort_unstable();
    out
}

/// The vendored uPlot's ES module (the page's import map names it `uplot`).
const UPLOT_MODULE: &str = "vendor/uplot/uPlot.esm.js";

/// A group of the page's method menu: the methods of one family.
pub struct MenuGroup {
    pub label: &'static str,
    pub methods: Vec<MenuMethod>,
}

/// One option of the method menu: the method's entry of `GET /api/defaults`, and its label.
pub struct MenuMethod {
    pub entry: MethodEntry,
    pub label: &'static str,
}

impl IndexPage {
    pub fn new() -> Self {
        let method_menu = [
            (MethodFamily::Fitted, "Designs"),
            (MethodFamily::Comparator, "Comparators"),
            (MethodFamily::Given, "Explicit"),
        ]
        .into_iter()
        .map(|(family, label)| MenuGroup {
            label,
            methods: Method::ALL
                .iter()
                .map(|&m| MethodEntry::of(m))
                .filter(|e| e.family == family)
                .map(|entry| MenuMethod {
                    label: menu_label(entry.name),
                    entry,
                })
                .collect(),
        })
        .collect();
        IndexPage {
            version: VERSION,
            method_menu,
            modules: page_modules(),
        }
    }
}

impl Default for IndexPage {
    fn default() -> Self {
        Self::new()
    }
}

/// The method menu's label of `m`.
fn menu_label(m: Method) -> &'static str {
    match m {
        Method::ClosedForm => "closed-form L2",
        Method::ConstrainedL2 => "constrained L2 (QP)",
        Method::L1 => "L1 (QP)",
        Method::BangBang => "bang-bang (unshaped)",
        Method::Polynomial => "polynomial (quintic)",
        Method::Zv => "ZV input shaper",
        Method::Zvd => "ZVD input shaper",
        Method::Ei => "EI input shaper",
        Method::Mzv => "MZV input shaper",
        Method::TwoHumpEi => "2-hump EI input shaper",
        Method::ThreeHumpEi => "3-hump EI input shaper",
        Method::Given => "given coefficients (from Optimise on the robot)",
    }
}

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(index))
        .routes(routes!(healthz))
        .routes(routes!(static_file))
        .routes(routes!(doc))
}

/// The browser workbench.
#[utoipa::path(get, path = "/", tag = "pages",
    responses((status = OK, description = "the page", content_type = "text/html", body = String)))]
async fn index() -> Result<Html<&'static str>, AppError> {
    page()
        .as_deref()
        .map(Html)
        .map_err(|e| AppError::internal(format!("the page did not render: {e}")))
}

/// The page, rendered once: it is the same for every request of a binary (its version and
/// the server's methods), and [`inline_script_hashes`] hashes exactly what `/` serves.
fn page() -> &'static Result<String, String> {
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    PAGE.get_or_init(|| IndexPage::new().render().map_err(|e| e.to_string()))
}

/// A file of [`STATIC`], with its media type; anything else is a 404 in the envelope.
#[utoipa::path(get, path = "/static/{*path}", tag = "pages", params(("path" = String, Path)),
    responses((status = OK, description = "the file, with its media type"), FileErrors))]
async fn static_file(ApiPath(path): ApiPath<String>) -> Result<Response, AppError> {
    let file = STATIC
        .get_file(&path)
        .filter(|_| !path.split('/').any(|seg| seg == ".." || seg.is_empty()))
        .ok_or_else(|| {
            AppError::not_found("not_found", format!("no static file /static/{path}"))
        })?;
    let mime = mime_guess::from_path(&path).first_or_octet_stream();
    let mut res = (StatusCode::OK, file.contents()).into_response();
    if let Ok(v) = HeaderValue::from_str(mime.essence_str()) {
        res.headers_mut().insert(header::CONTENT_TYPE, v);
    }
    Ok(res)
}

/// A page of [`DOCS`] as plain UTF-8 text (a browser shows Markdown source as it is); only
/// top-level `.md` files, anything else is a 404 in the envelope.
#[utoipa::path(get, path = "/docs/{name}", tag = "pages",
    params(("name" = String, Path, pattern = r"^[^/\\]+\.md$")),
    responses((status = OK, description = "the Markdown source", content_type = "text/plain", body = String), FileErrors))]
async fn doc(ApiPath(name): ApiPath<String>) -> Result<Response, AppError> {
    let file = DOCS
        .get_file(&name)
        .filter(|_| name.ends_with(".md") && !name.contains(['/', '\\']))
        .ok_or_else(|| AppError::not_found("not_found", format!("no document /docs/{name}")))?;
    let mut res = (StatusCode::OK, file.contents()).into_response();
    res.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/plain; charset=utf-8"),
    );
    Ok(res)
}

/// The base64 SHA-256 of each inline `<script>` of the page `/` serves (its import map), for
/// the Content-Security-Policy: the page runs no other inline script. None when the page did
/// not render (then `/` is a 500 and there is no page to run).
pub fn inline_script_hashes() -> &'static [String] {
    static HASHES: OnceLock<Vec<String>> = OnceLock::new();
    HASHES.get_or_init(|| {
        let Ok(html) = page() else {
            return Vec::new();
        };
        let mut out = Vec::new();
        let mut rest = html.as_str();
        while let Some(start) = rest.find("<script") {
            rest = &rest[start..];
            let Some(open_end) = rest.find('>') else {
                break;
            };
            let tag = &rest[..open_end];
            let body = &rest[open_end + 1..];
            let Some(close) = body.find("</script>") else {
                break;
            };
            if !tag.contains(" src=") {
                let digest = Sha256::digest(&body.as_bytes()[..close]);
                out.push(base64::engine::general_purpose::STANDARD.encode(digest));
            }
            rest = &body[close..];
        }
        out
    })
}

/// What `/healthz` answers.
#[derive(Serialize, utoipa::ToSchema)]
pub struct Health {
    /// Always `ok`.
    #[schema(value_type = String, pattern = "^ok$")]
    pub status: &'static str,
    pub version: &'static str,
}

/// Liveness.
#[utoipa::path(get, path = "/healthz", tag = "pages",
    responses((status = OK, description = "ok", body = Health)))]
async fn healthz() -> Result<axum::response::Response, AppError> {
    json_response(
        axum::http::StatusCode::OK,
        &Health {
            status: "ok",
            version: VERSION,
        },
    )
}
