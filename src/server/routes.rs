//! The route registry: every route of the server, each with its operation, in one
//! `OpenApiRouter` ([`api`]), so a route is served only if it is documented. [`super::router`]
//! serves these routes, and [`document`] is the OpenAPI 3.1 document of exactly these,
//! finished by [`super::openapi`] (the limits tables applied to the derived schemas) and
//! served at `GET /api/openapi.json`.
//!
//! A new route is its `#[utoipa::path]` and one `routes!` line in its module; a new module's
//! routes are one `merge` here. Nothing in `server/` imports this module but `mod.rs`.

use std::sync::LazyLock;

use axum::response::Response;
use serde_json::{Value, json};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::download::{Format, json_response};
use super::error::{AppError, Error, ErrorBody};
use crate::robot::DesignSimulation;
use crate::shaping::Output;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "cmdshape",
        description = "Command shaping workbench: design shaped acceleration commands, their spectra and sensitivity, simulate the flexible-joint robot, sweep ρ, identify modes from a measured record. Errors are {\"error\": {\"code\", \"message\", \"field\"}}; simulations and sweeps are background jobs."
    ),
    components(schemas(Error, ErrorBody, Format, Output, DesignSimulation))
)]
struct ApiDoc;

/// Every route of the server, each with its operation: [`super::router`] serves exactly
/// these, and [`document`] documents exactly these.
pub fn api() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .merge(super::design::routes())
        .merge(super::jobs::routes())
        .merge(super::simulate::routes())
        .merge(super::identify::routes())
        .merge(super::calibrate::routes())
        .merge(super::sweep::routes())
        .merge(super::optimize::routes())
        .merge(super::robustness::routes())
        .merge(super::reference::routes())
        .merge(super::live::routes())
        .merge(super::pages::routes())
        .routes(routes!(openapi))
}

/// This document.
#[utoipa::path(get, path = "/api/openapi.json", tag = "reference",
    responses((status = OK, description = "OpenAPI 3.1, JSON Schema 2020-12", body = Object)))]
async fn openapi() -> Result<Response, AppError> {
    json_response(axum::http::StatusCode::OK, document())
}

/// The whole document, built once.
pub fn document() -> &'static Value {
    static DOCUMENT: LazyLock<Value> = LazyLock::new(|| {
        let (_, api) = api().split_for_parts();
        let mut doc = serde_json::to_value(api).unwrap_or_else(|e| {
            json!({ "openapi": "3.1.0", "info": { "title": "cmdshape", "description": e.to_string() } })
        });
        let misses = super::openapi::finish(&mut doc);
        // A limit that names no field would be missing from the schema silently.
        assert!(misses.is_empty(), "OpenAPI limits: {misses:?}");
        doc
    });
    &DOCUMENT
}
