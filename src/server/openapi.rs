//! The OpenAPI 3.1 document of the API, `GET /api/openapi.json`, derived rather than
//! written: the paths from the router itself ([`api`] registers every route through its
//! `#[utoipa::path]`, so a route is served only if it is documented), the schemas from the
//! request and response types (`utoipa::ToSchema`, derived in the core behind the `openapi`
//! feature), and the bounds from the limits tables (`shaping::limits` for the design,
//! spectrum and sensitivity requests, `study::limits`, `robot::limits`, and the modes query's):
//! `finish` writes each descriptor's range, integer type, default, unit and reason onto its
//! field, keyed by the field's path, so the document states exactly what validation enforces
//! and no bound is written twice. Request schemas are closed (`additionalProperties: false`,
//! as the types deny unknown fields).
//!
//! A new field of a request type is documented by its derive; a new numeric field gets its
//! bounds by joining the limits table; a new route by its `#[utoipa::path]` and one
//! `routes!` line in its module. `tests/all/server/openapi.rs` sends a request to every path of
//! the document and validates each answer against the schema documented for its status.

use std::collections::BTreeMap;
use std::sync::LazyLock;

use axum::response::Response;
use serde::Serialize;
use serde_json::{Value, json};
use utoipa::openapi::RefOr;
use utoipa::openapi::response::{Response as ApiResponse, ResponseBuilder};
use utoipa::{IntoResponses, OpenApi, ToSchema};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::AppState;
use super::download::{Format, json_response};
use super::error::{AppError, ErrorBody};
use super::reference::query_limits;
use crate::limits::{FieldKind, FieldLimit};
use crate::modal::ModalSimulationResult;
use crate::robot::limits as robot_limits;
use crate::robot::{DesignSimulation, LinkModes, ModeTable, SimulationResult};
use crate::robustness::RobustnessResult;
use crate::shaping::Output;
use crate::shaping::limits;
use crate::study::SweepResult;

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
        let misses = finish(&mut doc);
        // A limit that names no field would be missing from the schema silently.
        assert!(misses.is_empty(), "OpenAPI limits: {misses:?}");
        doc
    });
    &DOCUMENT
}

/// A finished job's result: a simulation's (the robot's or a modal plant's) or a sweep's.
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum JobResult {
    Simulation(Box<SimulationResult>),
    ModalSimulation(Box<ModalSimulationResult>),
    Sweep(Box<SweepResult>),
    Optimize(Box<crate::optimize::OptimizeResult>),
    Robustness(Box<RobustnessResult>),
}

/// What `GET /api/modes` answers: one θ2's modes, or a table.
#[derive(Serialize, ToSchema)]
#[serde(untagged)]
pub enum ModesAnswer {
    One(LinkModes),
    Table(ModeTable),
}

/// The error envelope every 4xx and 5xx response carries.
#[derive(Serialize, ToSchema)]
pub struct Error {
    pub error: ErrorBody,
}

/// The error responses of an operation, as the `*Errors` types below give them to
/// `#[utoipa::path(responses(...))]`: each status with what it means, all with the
/// [`Error`] envelope.
fn errors(codes: &[u16]) -> BTreeMap<String, RefOr<ApiResponse>> {
    codes
        .iter()
        .map(|&c| {
            let description = match c {
                400 => "malformed JSON, or not the expected shape",
                403 => {
                    "a Host or Origin the server does not answer (host_not_allowed, origin_not_allowed)"
                }
                404 => "no such job (job_not_found), or evicted (job_evicted); not_found elsewhere",
                408 => "the body did not arrive within the body read timeout (body_timeout)",
                409 => "the job has no result (job_not_finished, job_failed, job_cancelled)",
                413 => "body over the limit (1 MiB; 16 MiB for /api/identify)",
                415 => "not application/json (a missing Content-Type included)",
                422 => {
                    "a field out of range, unknown, missing or of the wrong type (field names it), or the request over the budget (over_budget)"
                }
                429 => "the job queue is full; see Retry-After",
                500 => "internal error or panic (logged on the server)",
                503 => "the computation passed the request timeout and was stopped (request_timeout), or the server is shutting down and takes no job (shutting_down)",
                _ => "error",
            };
            let response = ResponseBuilder::new()
                .description(description)
                .content(
                    "application/json",
                    utoipa::openapi::ContentBuilder::new()
                        .schema(Some(utoipa::openapi::Ref::from_schema_name("Error")))
                        .build(),
                )
                .build();
            (c.to_string(), RefOr::T(response))
        })
        .collect()
}

/// The errors of a synchronous computation (`POST /api/design` and its kind).
pub struct ComputeErrors;
impl IntoResponses for ComputeErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[400, 403, 408, 413, 415, 422, 500, 503])
    }
}

/// The errors of a job's submission.
pub struct SubmitErrors;
impl IntoResponses for SubmitErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[400, 403, 408, 413, 415, 422, 429, 500, 503])
    }
}

/// The errors of a job's URLs: no such job.
pub struct JobErrors;
impl IntoResponses for JobErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[403, 404])
    }
}

/// The errors of a job's result: no such job, or no result.
pub struct ResultErrors;
impl IntoResponses for ResultErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[403, 404, 409, 422])
    }
}

/// The errors of a GET with query parameters.
pub struct QueryErrors;
impl IntoResponses for QueryErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[403, 422, 500, 503])
    }
}

/// The errors of a GET of a file: no such file.
pub struct FileErrors;
impl IntoResponses for FileErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[400, 403, 404])
    }
}

/// What the derive cannot know, applied to the derived document: the limits tables, the
/// relations between fields, axum's catch-all path syntax, and the JSON Schema dialect.
///
/// Returns the limits that named no field (none, or the document is wrong: a test reads it).
fn finish(doc: &mut Value) -> Vec<String> {
    let mut misses = Vec::new();
    doc["jsonSchemaDialect"] = json!("https://json-schema.org/draft/2020-12/schema");
    doc["info"]["version"] = json!(super::VERSION);
    // axum's catch-all `{*path}` is the template `{path}` in OpenAPI.
    if let Some(paths) = doc["paths"].as_object_mut() {
        let renamed: Vec<(String, Value)> = std::mem::take(paths)
            .into_iter()
            .map(|(k, v)| (k.replace("{*", "{"), v))
            .collect();
        paths.extend(renamed);
    }
    // The SSE data is a Job.
    let events = &mut doc["paths"]["/api/jobs/{id}/events"]["get"]["responses"]["200"]["content"]["text/event-stream"];
    events["x-event-data"] = json!({ "$ref": "#/components/schemas/Job" });
    events["schema"]["description"] = json!("lines `data: {Job}` separated by blank lines");
    modes_query_limits(&mut doc["paths"]["/api/modes"]["get"]["parameters"]);

    let schemas = &mut doc["components"]["schemas"];
    // A posted PSD and a modal plant's trajectory have bounds of their own, but their types
    // are shared (an identification's PSD, the robot's trajectory): each gets its own copy.
    own_copy(schemas, "ScoreRequest", "psd", "ScorePsd");
    own_copy(
        schemas,
        "ModalSimulationRequest",
        "trajectory",
        "ModalTrajectory",
    );
    for (root, table) in [
        ("Output", &limits::OUTPUT[..]),
        ("SpectrumOptions", &limits::SPECTRUM[..]),
        ("SensitivityOptions", &limits::SENSITIVITY[..]),
        ("DesignRequest", &limits::DESIGN[..]),
        ("SpectrumRequest", &limits::SPECTRUM[..]),
        ("SensitivityRequest", &limits::SENSITIVITY[..]),
        ("SweepRequest", &crate::study::limits::SWEEP[..]),
        ("OptimizeRequest", &crate::optimize::limits::OPTIMIZE[..]),
        (
            "RobustnessRequest",
            &crate::robustness::limits::ROBUSTNESS[..],
        ),
        ("SimulationRequest", &robot_limits::FIELDS[..]),
        ("SimulationOutput", &robot_limits::OUTPUT[..]),
        ("DesignSimulation", &robot_limits::OUTPUT[..]),
        ("ModalSimulationOutput", &robot_limits::OUTPUT[..]),
        ("IdentifyRequest", &crate::identify::limits::IDENTIFY[..]),
        ("ScoreRequest", &crate::identify::limits::SCORE[..]),
        ("CalibrateRequest", &crate::calibrate::limits::CALIBRATE[..]),
        ("ModalSimulationRequest", &crate::modal::limits::MODAL[..]),
    ] {
        for l in table.iter().filter(|l| !elsewhere(root, l)) {
            if let Err(m) = apply_at(schemas, root, l) {
                misses.push(m);
            }
        }
    }
    closed_targets(schemas);
    // The robot table's lists are pairs, one element per motor.
    for section in ["RobotParams", "ControllerParams", "SimulationParams"] {
        if let Some(props) = schemas[section]["properties"].as_object_mut() {
            for (name, field) in props.iter_mut() {
                let pair = robot_limits::FIELDS
                    .iter()
                    .any(|l| l.field.ends_with(&format!(".{name}[]")));
                if pair {
                    field["minItems"] = json!(2);
                    field["maxItems"] = json!(2);
                }
            }
        }
    }
    design_relations(schemas);
    // As many accelerations as times.
    let accelerations = FieldLimit {
        field: "profile.a",
        ..limits::PROFILE_SAMPLES
    };
    misses.extend(apply_at(schemas, "SpectrumRequest", &accelerations).err());
    // A sampled profile's mode list and window take the design's bounds.
    misses.extend(apply_at(schemas, "SpectrumRequest", &limits::MODES).err());
    misses.extend(apply_at(schemas, "SpectrumRequest", &limits::MODE).err());
    misses.extend(apply_at(schemas, "SpectrumRequest", &limits::WINDOW).err());
    // Exactly one of design and profile.
    schemas["SpectrumRequest"]["oneOf"] =
        json!([{ "required": ["design"] }, { "required": ["profile"] }]);
    robustness_relations(schemas);
    // Last: the routes' bodies copy requests with their limits applied.
    design_route_request(doc);
    misses
}

/// The limits of a table that a root's schema holds elsewhere: the spectrum options' table
/// also bounds a posted profile (a field of `SpectrumRequest`, applied there), and a
/// study's spreads depend on the distribution ([`robustness_relations`]).
fn elsewhere(root: &str, l: &FieldLimit) -> bool {
    (root == "SpectrumOptions" && l.field.starts_with("profile."))
        || (root == "RobustnessRequest" && l.field.starts_with("uncertainty.*."))
}

/// A study's `uncertainty` is a map from robot field to its distribution: its size and
/// names bound as an object's, and the spread's range by distribution (one form each).
fn robustness_relations(schemas: &mut Value) {
    use crate::robustness::{UncertainField, limits::*};
    let map = &mut schemas["RobustnessRequest"]["properties"]["uncertainty"];
    if let Some(m) = map.as_object_mut() {
        m.remove("minItems");
        m.remove("maxItems");
    }
    map["minProperties"] = json!(UNCERTAINTY.min as u64);
    map["maxProperties"] = json!(UNCERTAINTY.max as u64);
    map["propertyNames"] = json!({
        "enum": UncertainField::ALL.iter().map(|f| f.name()).collect::<Vec<_>>()
    });
    let forms: Vec<Value> = [
        ("normal", SPREAD_NORMAL),
        ("uniform", SPREAD_UNIFORM),
        ("lognormal", SPREAD_LOGNORMAL),
    ]
    .into_iter()
    .map(|(distribution, limit)| {
        let mut spread = json!({ "type": "number" });
        apply_limit(&mut spread, &limit);
        json!({ "properties": { "distribution": { "const": distribution }, "spread": spread } })
    })
    .collect();
    schemas["Uncertainty"]["oneOf"] = json!(forms);
}

/// Point the field `field` of the component `root` at a copy, named `copy`, of the
/// component it refers to, so limits applied through it stay its own.
fn own_copy(schemas: &mut Value, root: &str, field: &str, copy: &str) {
    let Some(shared) = schemas[root]["properties"].get(field).and_then(referenced) else {
        return;
    };
    schemas[copy] = schemas[&shared].clone();
    let old = json!(format!("#/components/schemas/{shared}"));
    let new = json!(format!("#/components/schemas/{copy}"));
    let f = &mut schemas[root]["properties"][field];
    if f["$ref"] == old {
        f["$ref"] = new;
    } else if let Some(forms) = f["oneOf"].as_array_mut() {
        for form in forms.iter_mut().filter(|form| form["$ref"] == old) {
            form["$ref"] = new.clone();
        }
    }
}

/// A sweep's `target`: each kind closed (the enum denies unknown fields) with the bounds of
/// its `value` from `study::limits::TARGET`.
fn closed_targets(schemas: &mut Value) {
    let Some(kinds) = schemas["Target"]["oneOf"].as_array_mut() else {
        return;
    };
    for kind in kinds {
        kind["additionalProperties"] = json!(false);
        let name = kind["properties"]["kind"]["enum"][0]
            .as_str()
            .unwrap_or_default();
        if let Some((_, l)) = crate::study::limits::TARGET
            .iter()
            .find(|(k, _)| *k == name)
        {
            apply_limit(&mut kind["properties"]["value"], l);
        }
    }
}

/// `POST /api/design` takes a design request and, beside its fields, an `output` (what the
/// JSON answer carries): `DesignRequest` is closed, so the route's body is its own schema,
/// the request's properties and `output`.
fn design_route_request(doc: &mut Value) {
    let schemas = &mut doc["components"]["schemas"];
    // `output.simulation` is the robot's (the shaping core's `Output` knows no robot).
    schemas["Output"]["properties"]["simulation"] = json!({
        "$ref": "#/components/schemas/DesignSimulation",
        "description": "simulate the move of the same solve on the robot (as POST /api/simulate, synchronously, within the budget's design_simulation_steps): the answer gains `simulation` (metrics, warnings, and the series asked for); JSON only",
    });
    let mut route = schemas["DesignRequest"].clone();
    route["properties"]["output"] = json!({ "$ref": "#/components/schemas/Output" });
    route["description"] = json!(
        "A design request, and optionally `output`: what the JSON answer carries (a CSV is always the whole table)"
    );
    schemas["DesignRouteRequest"] = route;
    let body = &mut doc["paths"]["/api/design"]["post"]["requestBody"]["content"]["application/json"]
        ["schema"];
    *body = json!({ "$ref": "#/components/schemas/DesignRouteRequest" });
}

/// The `GET /api/modes` query: angles and rows from `query_limits`, the gains from the
/// controller's limits.
fn modes_query_limits(parameters: &mut Value) {
    let Some(parameters) = parameters.as_array_mut() else {
        return;
    };
    for p in parameters {
        let limit = match p["name"].as_str() {
            Some("from" | "to") => query_limits::THETA2,
            Some("points") => query_limits::POINTS,
            Some("kp") => robot_limits::KP,
            Some("kv") => robot_limits::KV,
            _ => continue,
        };
        let what = p["description"].as_str().unwrap_or_default().to_string();
        apply_limit(&mut p["schema"], &limit);
        if let Some(s) = p["schema"].as_object_mut() {
            s.remove("description");
        }
        p["description"] = json!(format!("{what} {}", describe(&limit)).trim().to_string());
    }
}

/// The component a field's schema refers to: `$ref`, or the `$ref` of a nullable `oneOf`.
fn referenced(field: &Value) -> Option<String> {
    let name = |v: &Value| {
        v["$ref"]
            .as_str()
            .and_then(|r| r.strip_prefix("#/components/schemas/"))
            .map(str::to_string)
    };
    name(field).or_else(|| field["oneOf"].as_array()?.iter().find_map(name))
}

/// Apply `l` to the field its path names (`design.modes[]`: the elements of the field
/// `modes` of the schema that `design` refers to), starting at the component `root`. A
/// field of `Modes` (one list, or one list per segment) takes the limit in each form.
fn apply_at(schemas: &mut Value, root: &str, l: &FieldLimit) -> Result<(), String> {
    // `a[]`: the elements of `a`; `a[][]`: the elements of its elements.
    let mut path = l.field;
    let mut depth = 0;
    while let Some(p) = path.strip_suffix("[]") {
        path = p;
        depth += 1;
    }
    let mut component = root.to_string();
    let mut parts: Vec<&str> = path.split('.').collect();
    let miss = || {
        Err(format!(
            "the limit of `{}` names no field of {root}",
            l.field
        ))
    };
    let Some(name) = parts.pop() else {
        return miss();
    };
    for part in parts {
        match schemas[&component]["properties"]
            .get(part)
            .and_then(referenced)
        {
            Some(next) => component = next,
            None => return miss(),
        }
    }
    let Some(field) = schemas[&component]["properties"].get(name) else {
        return miss();
    };
    if let Some(list) = referenced(field).filter(|r| r == "Modes") {
        let Some(forms) = schemas[&list]["oneOf"].as_array_mut() else {
            return miss();
        };
        // `"robot"` (a $ref to ModesSource) lists nothing to bound.
        for form in forms.iter_mut().filter(|f| f["type"] == "array") {
            // One list per segment: the lists inside.
            let list = if form["items"]["type"] == "array" {
                &mut form["items"]
            } else {
                form
            };
            apply_to(list, l, depth);
        }
        return Ok(());
    }
    apply_to(&mut schemas[&component]["properties"][name], l, depth);
    Ok(())
}

/// A list's elements (`depth` levels down), a list's length (unit `items`), a pair's
/// elements, or a scalar.
fn apply_to(field: &mut Value, l: &FieldLimit, depth: usize) {
    if depth > 0 {
        apply_to(&mut field["items"], l, depth - 1);
    } else if l.kind == FieldKind::Count {
        field["minItems"] = json!(l.min as u64);
        field["maxItems"] = json!(l.max as u64);
        field["description"] = json!(describe(l));
    } else {
        apply_limit(field, l);
    }
}

/// Relations between the design request's fields, stated where JSON Schema can (segments
/// even, per-segment lists as many as segments at most) and described where it cannot
/// compare fields (grid_points ≥ 8 × harmonics, sample_rate × move_time ≤ 1.2e6).
fn design_relations(schemas: &mut Value) {
    use limits::*;
    let props = &mut schemas["DesignRequest"]["properties"];
    props["grid_points"]["description"] = json!(format!(
        "{} (and at least {GRID_POINTS_PER_HARMONIC} × harmonics)",
        describe(&GRID_POINTS)
    ));
    props["segments"]["multipleOf"] = json!(2);
    props["sample_rate"]["description"] = json!(format!(
        "{} (and sample_rate × move_time ≤ {SAMPLES_MAX})",
        describe(&SAMPLE_RATE)
    ));
    if let Some(forms) = schemas["Modes"]["oneOf"].as_array_mut() {
        for form in forms.iter_mut().filter(|f| f["items"]["type"] == "array") {
            form["minItems"] = json!(SEGMENTS.min as u64);
            form["maxItems"] = json!(SEGMENTS.max as u64);
            form["description"] = json!("one list per segment (versine fits)");
        }
    }
}

/// The JSON Schema keywords of one field's limits: type, bounds, default, and a
/// description with the range, unit, default and reason.
fn apply_limit(schema: &mut Value, l: &FieldLimit) {
    let Some(s) = schema.as_object_mut() else {
        return;
    };
    // An optional field keeps its null.
    let nullable = s
        .get("type")
        .and_then(Value::as_array)
        .is_some_and(|t| t.iter().any(|x| x == "null"));
    let ty = if l.kind.is_integer() {
        "integer"
    } else {
        "number"
    };
    s.insert(
        "type".into(),
        if nullable {
            json!([ty, "null"])
        } else {
            json!(ty)
        },
    );
    let number = |x: f64| {
        if l.kind.is_integer() {
            json!(x as i64)
        } else {
            json!(x)
        }
    };
    s.remove("format");
    s.remove("minimum");
    s.remove("exclusiveMinimum");
    let min = if l.min_exclusive {
        "exclusiveMinimum"
    } else {
        "minimum"
    };
    s.insert(min.into(), number(l.min));
    s.insert("maximum".into(), number(l.max));
    if let Some(d) = l.default {
        s.insert("default".into(), number(d));
    }
    s.insert("description".into(), json!(describe(l)));
}

/// `(0, 600] (s), default 2: the reason`.
fn describe(l: &FieldLimit) -> String {
    let unit = if l.unit.is_empty() || l.kind == FieldKind::Count {
        String::new()
    } else {
        format!(" ({})", l.unit)
    };
    let default = l
        .default
        .map(|d| format!(", default {d}"))
        .unwrap_or_default();
    format!("{}{unit}{default}: {}", l.range(), l.reason)
}
