//! `POST /api/identify` and `POST /api/score`: modes and damping from a measured record,
//! and commands scored on a measured spectrum ([`crate::identify`]), each answered in one
//! request on the blocking pool and downloadable as CSV.
//!
//! `/api/identify` takes a JSON [`IdentifyRequest`], a `text/csv` body (the record itself,
//! its settings in the query string, which a JSON body may use too), or
//! `multipart/form-data` with the CSV as the part named `file` (what a browser's file input
//! sends), within [`IDENTIFY_BODY_LIMIT_BYTES`]: a Klipper resonance-test CSV at 3.2 kHz
//! runs to several MiB, past the 1 MiB of the other routes.

use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, FromRequest, Multipart, Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::Response;
use serde::Deserialize;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::download::{Format, FormatQuery, negotiate, respond};
use super::error::AppError;
use super::error::ComputeErrors;
use super::extract::{ApiJson, ApiQuery};
use super::{AppState, Lane};
use crate::identify::{
    self, Detrend, FreeDecayMode, FreeDecayOptions, IdentifyError, IdentifyRequest, IdentifyResult,
    PeakOptions, ScoreRequest, ScoreResult, Units, WelchOptions, WelchWindow,
};
use crate::modal::ModalError;

/// The largest body `POST /api/identify` accepts (16 MiB).
pub const IDENTIFY_BODY_LIMIT_BYTES: usize = 16 << 20;

pub fn routes() -> OpenApiRouter<AppState> {
    let (schemas, paths, identify) = routes!(identify_route);
    OpenApiRouter::new()
        .routes((
            schemas,
            paths,
            identify.layer(DefaultBodyLimit::max(IDENTIFY_BODY_LIMIT_BYTES)),
        ))
        .routes(routes!(score_route))
}

impl From<IdentifyError> for AppError {
    fn from(e: IdentifyError) -> Self {
        match e {
            IdentifyError::Csv { .. } => AppError::invalid("invalid_csv", "csv", e.to_string()),
            IdentifyError::Shaping(s) => AppError::from(s),
            e => AppError::invalid(
                "invalid_parameter",
                e.field().unwrap_or_default(),
                e.to_string(),
            ),
        }
    }
}

impl From<ModalError> for AppError {
    fn from(e: ModalError) -> Self {
        match e {
            ModalError::Shaping(s) => AppError::from(s).within("design"),
            e => AppError::invalid(
                "invalid_parameter",
                e.field().unwrap_or_default(),
                e.to_string(),
            ),
        }
    }
}

/// A record's settings in the query string, for any body: the names are those of
/// [`IdentifyRequest`] with the nested sections flattened. A `text/csv` or multipart body
/// has no other place for them; a JSON body takes them beside its own (each in one place).
#[derive(Debug, Clone, Default, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct IdentifyQuery {
    pub format: Option<Format>,
    pub time_column: Option<String>,
    /// Comma-separated acceleration columns.
    pub columns: Option<String>,
    pub units: Option<Units>,
    pub segment: Option<usize>,
    pub overlap: Option<f64>,
    pub window: Option<WelchWindow>,
    pub detrend: Option<Detrend>,
    pub threshold: Option<f64>,
    pub max_modes: Option<usize>,
    pub min_frequency_hz: Option<f64>,
    pub max_frequency_hz: Option<f64>,
    pub harmonic_tolerance: Option<f64>,
    /// `auto` (the default without the other free_decay settings), `fit` or `off`.
    pub free_decay: Option<FreeDecayMode>,
    /// Fit a free decay from here: seconds from the record's first sample, or a time on
    /// its clock.
    pub free_decay_start: Option<f64>,
    pub free_decay_order: Option<usize>,
}

impl IdentifyQuery {
    /// The request for `csv` with these settings.
    pub fn request(&self, csv: String) -> IdentifyRequest {
        IdentifyRequest {
            csv: Some(csv),
            time_column: self.time_column.clone(),
            columns: self.columns.as_deref().map(split_columns),
            units: self.units,
            welch: WelchOptions {
                segment: self.segment,
                overlap: self.overlap,
                window: self.window.unwrap_or_default(),
                detrend: self.detrend.unwrap_or_default(),
            },
            peaks: PeakOptions {
                threshold: self.threshold,
                max_modes: self.max_modes,
                min_frequency_hz: self.min_frequency_hz,
                max_frequency_hz: self.max_frequency_hz,
                harmonic_tolerance: self.harmonic_tolerance,
            },
            free_decay: (self.free_decay.is_some()
                || self.free_decay_start.is_some()
                || self.free_decay_order.is_some())
            .then_some(FreeDecayOptions {
                mode: self.free_decay,
                start: self.free_decay_start,
                order: self.free_decay_order,
            }),
            ..IdentifyRequest::default()
        }
    }

    /// The settings given (every one but `format`), each at its path in an
    /// [`IdentifyRequest`]'s JSON ([`SETTING_PATHS`]) and as its JSON value; a number that
    /// is not finite has none (JSON has no NaN) and is refused on its name.
    fn settings(&self) -> Result<Vec<(&'static str, serde_json::Value)>, AppError> {
        let IdentifyQuery {
            format: _,
            time_column,
            columns,
            units,
            segment,
            overlap,
            window,
            detrend,
            threshold,
            max_modes,
            min_frequency_hz,
            max_frequency_hz,
            harmonic_tolerance,
            free_decay,
            free_decay_start,
            free_decay_order,
        } = self;
        fn value<T: serde::Serialize>(v: &Option<T>) -> Option<serde_json::Value> {
            v.as_ref()
                .map(|v| serde_json::to_value(v).unwrap_or_default())
        }
        let values = [
            value(time_column),
            value(&columns.as_deref().map(split_columns)),
            value(units),
            value(segment),
            value(overlap),
            value(window),
            value(detrend),
            value(threshold),
            value(max_modes),
            value(min_frequency_hz),
            value(max_frequency_hz),
            value(harmonic_tolerance),
            value(free_decay),
            value(free_decay_start),
            value(free_decay_order),
        ];
        SETTING_PATHS
            .into_iter()
            .zip(values)
            .filter_map(|((name, path), v)| v.map(|v| (name, path, v)))
            .map(|(name, path, v)| {
                if v.is_null() {
                    Err(AppError::invalid(
                        "invalid_parameter",
                        name,
                        format!("{name} must be a finite number"),
                    ))
                } else {
                    Ok((path, v))
                }
            })
            .collect()
    }
}

/// Each setting of [`IdentifyQuery`], in its order, with its path in an
/// [`IdentifyRequest`]: where a JSON body takes it, and whose limit the query parameter has
/// in the OpenAPI document.
pub const SETTING_PATHS: [(&str, &str); 15] = [
    ("time_column", "time_column"),
    ("columns", "columns"),
    ("units", "units"),
    ("segment", "welch.segment"),
    ("overlap", "welch.overlap"),
    ("window", "welch.window"),
    ("detrend", "welch.detrend"),
    ("threshold", "peaks.threshold"),
    ("max_modes", "peaks.max_modes"),
    ("min_frequency_hz", "peaks.min_frequency_hz"),
    ("max_frequency_hz", "peaks.max_frequency_hz"),
    ("harmonic_tolerance", "peaks.harmonic_tolerance"),
    ("free_decay", "free_decay.mode"),
    ("free_decay_start", "free_decay.start"),
    ("free_decay_order", "free_decay.order"),
];

/// `columns=accel_x, accel_y` as the list of names.
fn split_columns(columns: &str) -> Vec<String> {
    columns
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// A JSON body with the query's `settings` added at their paths: a setting the body gives
/// as well with another value is refused (422 `duplicate_key` on the body's path), since
/// which one was meant cannot be told.
fn with_settings(
    mut body: serde_json::Value,
    settings: Vec<(&'static str, serde_json::Value)>,
) -> Result<IdentifyRequest, AppError> {
    for (path, v) in settings {
        let mut at = &mut body;
        let mut keys = path.split('.').peekable();
        while let Some(key) = keys.next() {
            let Some(object) = at.as_object_mut() else {
                // A section that is not an object: the request's own reading refuses it.
                break;
            };
            if keys.peek().is_none() {
                if object.get(key).is_some_and(|b| !b.is_null() && *b != v) {
                    return Err(AppError::invalid(
                        "duplicate_key",
                        path,
                        format!(
                            "{path} is given twice, with two values, in the body and as \
                             `{}` in the query string: give it once",
                            path.rsplit('.').next().unwrap_or(path)
                        ),
                    ));
                }
                object.insert(key.to_string(), v);
                break;
            }
            let section = object
                .entry(key)
                .or_insert_with(|| serde_json::Value::Object(Default::default()));
            if section.is_null() {
                *section = serde_json::Value::Object(Default::default());
            }
            at = section;
        }
    }
    super::extract::parse_value(body)
}

fn too_large() -> AppError {
    AppError::new(
        StatusCode::PAYLOAD_TOO_LARGE,
        "payload_too_large",
        format!(
            "the request body is larger than the limit of {IDENTIFY_BODY_LIMIT_BYTES} bytes of \
             POST /api/identify"
        ),
    )
}

/// A body (or part) that could not be read: 413 past the route's limit, else 400 `code`
/// saying `what` could not be read and why.
fn unreadable(
    status: StatusCode,
    code: &'static str,
    what: &str,
    e: &dyn std::fmt::Display,
) -> AppError {
    if status == StatusCode::PAYLOAD_TOO_LARGE {
        too_large()
    } else {
        AppError::new(
            StatusCode::BAD_REQUEST,
            code,
            format!("{what} could not be read: {e}"),
        )
    }
}

fn utf8(bytes: &[u8]) -> Result<String, AppError> {
    String::from_utf8(bytes.to_vec()).map_err(|e| {
        AppError::invalid(
            "invalid_csv",
            "csv",
            format!("the CSV is not UTF-8 text: {e}"),
        )
    })
}

/// Modes and damping of a measured record: JSON, text/csv or multipart (part `file`),
/// within 16 MiB; settings in the body (JSON) or the query string (any body, each setting
/// in one of the two).
#[utoipa::path(post, path = "/api/identify", tag = "identify", params(IdentifyQuery),
    request_body(description = "a JSON request, the CSV record itself, or a form whose part `file` is the CSV",
        content(
            (IdentifyRequest = "application/json"),
            (String = "text/csv"),
            (String = "multipart/form-data"))),
    responses((status = OK, description = "the modes; text/csv: freq_hz,psd_<channel>…,psd_sum ((m/s²)²/Hz)", content(
        (IdentifyResult = "application/json"),
        (String = "text/csv"))),
        ComputeErrors))]
async fn identify_route(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<IdentifyQuery>,
    req: Request,
) -> Result<Response, AppError> {
    let headers = req.headers().clone();
    // The body layer's verdict (deadline, memory cap) comes first for every body kind.
    let watch = super::body::watch(req.extensions());
    let fail = |status, code, what: &str, e: &dyn std::fmt::Display| {
        super::body::rejection(watch.as_deref(), &state, || {
            unreadable(status, code, what, e)
        })
    };
    let how = negotiate(
        &FormatQuery {
            format: query.format,
        },
        &headers,
    );
    let mime = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|s| s.split(';').next())
        .map(|s| s.trim().to_ascii_lowercase())
        .unwrap_or_default();
    // text/csv needs a CORS preflight, which this server never grants; a multipart form
    // does not, and is left to the guard's Origin check like every POST.
    let request = if mime == "text/csv" {
        let bytes = Bytes::from_request(req, &state)
            .await
            .map_err(|rej| fail(rej.status(), "body_read_failed", "the request body", &rej))?;
        query.request(utf8(&bytes)?)
    } else if mime == "multipart/form-data" {
        let mut form = Multipart::from_request(req, &state).await.map_err(|rej| {
            fail(
                rej.status(),
                "malformed_multipart",
                "the multipart body",
                &rej,
            )
        })?;
        let mut csv = None;
        while let Some(field) = form
            .next_field()
            .await
            .map_err(|e| fail(e.status(), "malformed_multipart", "the multipart body", &e))?
        {
            if field.name() == Some("file") {
                let bytes = field
                    .bytes()
                    .await
                    .map_err(|e| fail(e.status(), "malformed_multipart", "the part file", &e))?;
                csv = Some(utf8(&bytes)?);
            }
        }
        let csv = csv.ok_or_else(|| {
            AppError::invalid(
                "missing_field",
                "file",
                "a multipart body needs the CSV as the part named file",
            )
        })?;
        query.request(csv)
    } else {
        let too_large = |e: AppError| {
            if e.status == StatusCode::PAYLOAD_TOO_LARGE {
                too_large()
            } else {
                e
            }
        };
        let settings = query.settings()?;
        if settings.is_empty() {
            ApiJson::<IdentifyRequest>::from_request(req, &state)
                .await
                .map_err(too_large)?
                .0
        } else {
            let ApiJson(body) = ApiJson::<serde_json::Value>::from_request(req, &state)
                .await
                .map_err(too_large)?;
            with_settings(body, settings)?
        }
    };
    state
        .compute(Lane::Heavy, move |_| {
            let result = identify::identify(&request)?;
            respond(result, how)
        })
        .await
}

/// Remaining vibration (Klipper's definition) of every command on a measured PSD, and a
/// recommendation under caps.
#[utoipa::path(post, path = "/api/score", tag = "identify", params(FormatQuery),
    request_body = ScoreRequest,
    responses((status = OK, description = "the scores; text/csv: method,rho,remaining_vibration_percent,duration_s,peak_acceleration", content(
        (ScoreResult = "application/json"),
        (String = "text/csv"))),
        ComputeErrors))]
async fn score_route(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<ScoreRequest>,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    // Every method is designed for the move: the design's own budget holds for each.
    state.config.budget.check_design(&req.design, "design")?;
    state
        .compute(Lane::Heavy, move |_| {
            let result = identify::score(&req)?;
            respond(result, how)
        })
        .await
}
