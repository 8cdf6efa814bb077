//! The browser page (`/`, rendered with askama), its static files (`/static/`), and
//! `/healthz`.

use std::path::PathBuf;

use askama::Template;
use askama_web::WebTemplate;
use axum::Router;
use axum::routing::get;
use serde_json::json;
use tower_http::services::ServeDir;

use super::AppState;
use super::download::json_response;
use super::error::AppError;

/// The crate version, shown on the page and by `/healthz`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// `templates/index.html`: the page may use only `{{ version }}`.
#[derive(Template, WebTemplate)]
#[template(path = "index.html")]
pub struct IndexPage {
    pub version: &'static str,
}

/// Where the static files are: `CMDSHAPE_STATIC_DIR`, else `./static` if it exists, else
/// the crate's own `static/` (so `cargo run` works from anywhere).
pub fn static_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("CMDSHAPE_STATIC_DIR") {
        return PathBuf::from(dir);
    }
    let local = PathBuf::from("static");
    if local.is_dir() {
        return local;
    }
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/static"))
}

pub fn routes(static_dir: PathBuf) -> Router<AppState> {
    Router::new()
        .route("/", get(index))
        .route("/healthz", get(healthz))
        .nest_service("/static", ServeDir::new(static_dir))
}

async fn index() -> IndexPage {
    IndexPage { version: VERSION }
}

async fn healthz() -> Result<axum::response::Response, AppError> {
    json_response(
        axum::http::StatusCode::OK,
        &json!({ "status": "ok", "version": VERSION }),
    )
}
