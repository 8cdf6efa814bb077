//! The OpenAPI 3.1 document of the API, `GET /api/openapi.json`, written by hand so the
//! core types need no derives. Its schemas are JSON Schema 2020-12; the tests validate real
//! responses against them.

use axum::Router;
use axum::response::Response;
use axum::routing::get;
use serde_json::{Value, json};

use super::AppState;
use super::download::json_response;
use super::error::AppError;

pub fn routes() -> Router<AppState> {
    Router::new().route("/api/openapi.json", get(openapi))
}

async fn openapi() -> Result<Response, AppError> {
    json_response(axum::http::StatusCode::OK, &document())
}

/// The whole document.
pub fn document() -> Value {
    json!({
        "openapi": "3.1.0",
        "info": {
            "title": "cmdshape",
            "version": super::VERSION,
        },
        "paths": {},
        "components": { "schemas": {} }
    })
}
