//! Extractors that turn every rejection into the error envelope.
//!
//! [`ApiJson`] replaces axum's `Json`: it requires `Content-Type: application/json` (415
//! otherwise, a missing type included: a page on another origin cannot send that type without
//! a CORS preflight, so no cross-site form, beacon or `no-cors` fetch reaches a route), reads
//! the body under the body limit (413 past it), the body read timeout and the body memory
//! cap of [`super::body`] (408 and 503 past them), and
//! deserialises with `serde_path_to_error` so the field at fault
//! is known exactly (`design.modes[1]`), not guessed from a message. [`ApiQuery`] does the
//! same for query strings, [`ApiPath`] for path parameters.

use axum::body::Bytes;
use axum::extract::{FromRef, FromRequest, FromRequestParts, Request};
use axum::http::request::Parts;
use axum::http::{StatusCode, header};
use serde::de::DeserializeOwned;

use super::AppState;
use super::error::{AppError, join_field};
use crate::robot::{DesignSimulation, OneMachine, StatedRatios, share_belt_ratio};
use crate::shaping::{DesignRequest, Output};

/// A JSON request body; rejections are [`AppError`]s.
#[derive(Debug, Clone)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    S: Send + Sync,
    AppState: FromRef<S>,
    T: DeserializeOwned,
{
    type Rejection = AppError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        parse_json(&json_bytes(req, state).await?).map(ApiJson)
    }
}

/// A JSON request body whose design(s) and robot share one belt ratio
/// ([`OneMachine`]: a side without `gear_ratio` takes the other's), read as [`ApiJson`].
#[derive(Debug, Clone)]
pub struct MachineJson<T>(pub T);

impl<S, T> FromRequest<S> for MachineJson<T>
where
    S: Send + Sync,
    AppState: FromRef<S>,
    T: DeserializeOwned + OneMachine,
{
    type Rejection = AppError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        parse_machine(&json_bytes(req, state).await?).map(MachineJson)
    }
}

/// [`parse_json`], then the belt ratio shared as the bytes state it.
fn parse_machine<T: DeserializeOwned + OneMachine>(bytes: &[u8]) -> Result<T, AppError> {
    let mut req: T = parse_json(bytes)?;
    req.share_belt_ratio(&StatedRatios::read(bytes));
    Ok(req)
}

/// A JSON body's bytes: its Content-Type checked, read under the body limit, the body read
/// timeout and the body memory cap.
async fn json_bytes<S>(req: Request, state: &S) -> Result<Bytes, AppError>
where
    S: Send + Sync,
    AppState: FromRef<S>,
{
    check_json_content_type(req.headers())?;
    let app = AppState::from_ref(state);
    let watch = super::body::watch(req.extensions());
    let bytes = Bytes::from_request(req, state).await.map_err(|rej| {
        super::body::rejection(watch.as_deref(), &app, || {
            if rej.status() == StatusCode::PAYLOAD_TOO_LARGE {
                AppError::new(
                    StatusCode::PAYLOAD_TOO_LARGE,
                    "payload_too_large",
                    format!(
                        "the request body is larger than the limit of {} bytes",
                        super::BODY_LIMIT_BYTES
                    ),
                )
            } else {
                AppError::new(
                    StatusCode::BAD_REQUEST,
                    "body_read_failed",
                    format!("the request body could not be read: {rej}"),
                )
            }
        })
    })?;
    Ok(bytes)
}

fn check_json_content_type(headers: &axum::http::HeaderMap) -> Result<(), AppError> {
    let Some(ct) = headers.get(header::CONTENT_TYPE) else {
        return Err(AppError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            "the request has no Content-Type: send the body as Content-Type: application/json",
        ));
    };
    let ok = ct
        .to_str()
        .ok()
        .and_then(|s| s.split(';').next())
        .map(|m| {
            let m = m.trim().to_ascii_lowercase();
            m == "application/json" || (m.starts_with("application/") && m.ends_with("+json"))
        })
        .unwrap_or(false);
    if ok {
        Ok(())
    } else {
        Err(AppError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            format!(
                "expected Content-Type: application/json, got {}",
                ct.to_str().unwrap_or("a non-text header")
            ),
        ))
    }
}

/// `POST /api/design`'s body with its `output` member taken apart: the design, what the
/// response should carry ([`Output`]; its default when the body has none; errors in it name
/// `output.…`), and its `simulation` member, the robot's ([`DesignSimulation`]), whose
/// robot shares the design's belt ratio ([`share_belt_ratio`]).
#[derive(Debug, Clone)]
pub struct WithOutput(pub DesignRequest, pub Output, pub Option<DesignSimulation>);

impl<S> FromRequest<S> for WithOutput
where
    S: Send + Sync,
    AppState: FromRef<S>,
{
    type Rejection = AppError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let ApiJson(mut body) = ApiJson::<serde_json::Value>::from_request(req, state).await?;
        let Some(object) = body.as_object_mut() else {
            // Not an object: the request's own parse says what is wrong, as for ApiJson.
            return Err(parse_json::<DesignRequest>(body.to_string().as_bytes())
                .err()
                .unwrap_or_else(|| AppError::malformed("the body must be a JSON object")));
        };
        let mut output = object.remove("output");
        // `output.simulation` is the robot's (the shaping core's `Output` knows no robot).
        let simulation = match output.as_mut().and_then(|o| o.as_object_mut()) {
            Some(o) => o.remove("simulation"),
            None => None,
        };
        let output = match output {
            Some(v) => from_value(v, "output")?,
            None => Output::default(),
        };
        // The design and the simulation's robot share one belt ratio (the body is the design).
        let design_states = object.contains_key("gear_ratio");
        let robot_states = simulation
            .as_ref()
            .and_then(|s| s.get("robot"))
            .is_some_and(|r| r.get("gear_ratio").is_some());
        let mut simulation: Option<DesignSimulation> = match simulation {
            Some(v) => Some(from_value(v, "output.simulation")?),
            None => None,
        };
        let mut design: DesignRequest = from_value(body, "")?;
        if let Some(s) = &mut simulation {
            share_belt_ratio([(&mut design, design_states)], &mut s.robot, robot_states);
        }
        Ok(WithOutput(design, output, simulation))
    }
}

/// Deserialise a parsed JSON value found at `parent`, errors naming `parent.field`.
fn from_value<T: DeserializeOwned>(value: serde_json::Value, parent: &str) -> Result<T, AppError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = join_field(parent, &e.path().to_string());
        json_error(&path, e.into_inner())
    })
}

/// A deserialisation error with its field path, as the envelope says it: a core type that
/// reads a parsed body itself ([`crate::plant::Simulation::from_json`]) hands one over.
pub fn path_error(e: serde_path_to_error::Error<serde_json::Error>) -> AppError {
    let path = e.path().to_string();
    json_error(&path, e.into_inner())
}

/// Deserialise a JSON document, mapping serde's errors onto the envelope: 400 for bytes that
/// are not JSON (or not an object at the top), 422 with the field for everything else. An
/// object with a key twice is a 422 `duplicate_key` naming it, whatever `T` is: a struct
/// would refuse it, a `serde_json::Value` would keep the last, so every route gets one rule
/// here, before `T` is read.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, AppError> {
    refuse_duplicate_keys(bytes)?;
    crate::json::read(bytes).map_err(|e| {
        let path = e.path().to_string();
        json_error(&path, e.into_inner())
    })
}

/// [`parse_json`] for a body already read as a JSON value (its keys already checked), e.g.
/// one a route has added to: the same codes and field paths.
pub fn parse_value<T: DeserializeOwned>(value: serde_json::Value) -> Result<T, AppError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        json_error(&path, e.into_inner())
    })
}

/// A request read from a body by [`parse_json`] (or [`parse_machine`], for requests whose
/// design(s) and robot share one belt ratio), for the types `cmdshape batch` reads: each
/// implemented here, so its serde code is compiled once, in the library (a call of the
/// generic [`parse_json`] from the binary would compile it again there).
pub trait JsonBody: Sized {
    /// The request of `bytes`.
    fn parse(bytes: &[u8]) -> Result<Self, AppError>;
}

macro_rules! json_body {
    ($parse:ident: $($t:ty),+ $(,)?) => {$(
        impl JsonBody for $t {
            fn parse(bytes: &[u8]) -> Result<Self, AppError> {
                $parse(bytes)
            }
        }
    )+};
}

json_body!(parse_json: crate::shaping::DesignRequest);
json_body!(
    parse_machine: crate::robot::SimulationRequest,
    crate::optimize::OptimizeRequest,
    crate::robustness::RobustnessRequest,
);

/// Walk the document once and refuse the first object that holds a key twice (422
/// `duplicate_key`, `field` the key's path). Syntax errors are left to the parse proper.
fn refuse_duplicate_keys(bytes: &[u8]) -> Result<(), AppError> {
    use serde::de::DeserializeSeed;
    let found = std::cell::RefCell::new(None);
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let scan = Unique {
        at: &Loc::Root,
        found: &found,
    };
    if scan.deserialize(&mut de).is_err() {
        if let Some(path) = found.into_inner() {
            return Err(AppError::invalid(
                "duplicate_key",
                path,
                "this key appears twice in its object; give each key once",
            ));
        }
    }
    Ok(())
}

/// Where a value of the duplicate scan sits, written out only when a duplicate is found.
enum Loc<'a> {
    Root,
    Key(&'a Loc<'a>, &'a str),
    Index(&'a Loc<'a>, usize),
}

impl Loc<'_> {
    fn path(&self) -> String {
        match self {
            Loc::Root => String::new(),
            Loc::Key(parent, key) => join_field(&parent.path(), key),
            Loc::Index(parent, i) => format!("{}[{i}]", parent.path()),
        }
    }
}

/// One value of the duplicate scan; the first duplicate's path goes to `found`.
struct Unique<'a> {
    at: &'a Loc<'a>,
    found: &'a std::cell::RefCell<Option<String>>,
}

impl<'de> serde::de::DeserializeSeed<'de> for Unique<'_> {
    type Value = ();

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for Unique<'_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        Ok(())
    }

    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        Ok(())
    }

    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        Ok(())
    }

    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        Ok(())
    }

    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        Ok(())
    }

    fn visit_unit<E>(self) -> Result<(), E> {
        Ok(())
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let mut i = 0usize;
        loop {
            let at = Loc::Index(self.at, i);
            let seed = Unique {
                at: &at,
                found: self.found,
            };
            if seq.next_element_seed(seed)?.is_none() {
                return Ok(());
            }
            i += 1;
        }
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let mut keys = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if keys.contains(&key) {
                *self.found.borrow_mut() = Some(Loc::Key(self.at, &key).path());
                return Err(serde::de::Error::custom("duplicate key"));
            }
            {
                let at = Loc::Key(self.at, &key);
                map.next_value_seed(Unique {
                    at: &at,
                    found: self.found,
                })?;
            }
            keys.insert(key);
        }
        Ok(())
    }
}

fn json_error(path: &str, e: serde_json::Error) -> AppError {
    use serde_json::error::Category;
    match e.classify() {
        Category::Syntax | Category::Eof | Category::Io => {
            AppError::malformed(format!("the body is not valid JSON: {e}"))
        }
        Category::Data => data_error(path, &e.to_string()),
    }
}

/// Map a serde data error (message and path) onto a code and a field.
fn data_error(path: &str, message: &str) -> AppError {
    let message = strip_position(message);
    let root = path.is_empty() || path == ".";
    if let Some(name) = backticked(message, "unknown field `") {
        // serde_path_to_error's path already ends at the unknown key.
        let field = if path.ends_with(name) {
            path.to_string()
        } else {
            join_field(path, name)
        };
        return AppError::invalid("unknown_field", field, message);
    }
    if let Some(name) = backticked(message, "missing field `") {
        return AppError::invalid("missing_field", join_field(path, name), message);
    }
    if root {
        return AppError::malformed(format!(
            "the body does not have the expected shape: {message}"
        ));
    }
    let code = if message.starts_with("invalid type") {
        "invalid_type"
    } else if message.starts_with("unknown variant") {
        "unknown_variant"
    } else {
        "invalid_value"
    };
    AppError::invalid(code, path, message)
}

/// serde_json appends " at line L column C"; useful for syntax errors, noise for data errors.
fn strip_position(message: &str) -> &str {
    match message.rfind(" at line ") {
        Some(i) => &message[..i],
        None => message,
    }
}

fn backticked<'a>(message: &'a str, prefix: &str) -> Option<&'a str> {
    let rest = message.strip_prefix(prefix)?;
    rest.find('`').map(|end| &rest[..end])
}

/// A query string; rejections are [`AppError`]s with the parameter at fault.
#[derive(Debug, Clone)]
pub struct ApiQuery<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiQuery<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        let query = parts.uri.query().unwrap_or("");
        let de = serde_urlencoded::Deserializer::new(form_urlencoded::parse(query.as_bytes()));
        serde_path_to_error::deserialize(de)
            .map(ApiQuery)
            .map_err(|e| {
                let path = e.path().to_string();
                let message = e.into_inner().to_string();
                if let Some(name) = backticked(&message, "unknown field `") {
                    let name = name.to_string();
                    return AppError::invalid("unknown_parameter", name, message);
                }
                if let Some(name) = backticked(&message, "missing field `") {
                    let name = name.to_string();
                    return AppError::invalid("missing_parameter", name, message);
                }
                AppError::invalid("invalid_parameter", path, message)
            })
    }
}

/// A path parameter; rejections (a segment that is not UTF-8, such as `%FF`) are 400
/// `invalid_path` [`AppError`]s naming the parameter, not axum's plain-text "Invalid URL".
#[derive(Debug, Clone)]
pub struct ApiPath<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiPath<T>
where
    S: Send + Sync,
    T: DeserializeOwned + Send,
{
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        use axum::extract::Path;
        use axum::extract::path::ErrorKind;
        use axum::extract::rejection::PathRejection;
        match Path::<T>::from_request_parts(parts, state).await {
            Ok(Path(v)) => Ok(ApiPath(v)),
            Err(PathRejection::FailedToDeserializePathParams(e)) => {
                let key = match e.kind() {
                    ErrorKind::InvalidUtf8InPathParam { key }
                    | ErrorKind::ParseErrorAtKey { key, .. }
                    | ErrorKind::DeserializeError { key, .. } => Some(key.clone()),
                    _ => None,
                };
                let err = AppError::new(StatusCode::BAD_REQUEST, "invalid_path", e.body_text());
                Err(match key {
                    Some(k) => err.with_field(k),
                    None => err,
                })
            }
            Err(e) => Err(AppError::internal(format!(
                "path parameters: {}",
                e.body_text()
            ))),
        }
    }
}
