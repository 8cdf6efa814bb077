//! What keeps a local server from being driven by a web page the user did not open, and
//! the headers every response carries.
//!
//! [`guard`] runs before every route:
//!
//! - **Host** must name this server: `localhost` (and `*.localhost`), a loopback address,
//!   the address it is bound to, or a name given with `--allow-host` (`*` allows any). A page
//!   that rebinds its own DNS name to 127.0.0.1 still sends its own name, and is refused
//!   (403 `host_not_allowed`). A request without Host is a 400 `missing_host`; an
//!   absolute-form target (`GET http://name/…`) must name an allowed host too.
//! - **Host, Origin and Content-Type** each at most once (400 `duplicate_header`, `field`
//!   the header's name): two values would let one layer read one and another the other.
//! - **Origin**, when a browser sends one (every cross-origin `fetch`, form and
//!   `sendBeacon`, and every same-origin POST), must be this server's own origin (the scheme
//!   and the Host it was asked under) or one given with `--allow-origin` (`*` allows any);
//!   else 403 `origin_not_allowed`. `Origin: null` (sandboxed frames, `file:` pages) is refused.
//! - The request line and headers stay under [`HttpLimits`]: 414 `uri_too_long`, 431
//!   `headers_too_large`, in the envelope (past the HTTP parser's own hard limits hyper
//!   answers a bare 431 before any route runs).
//!
//! POST bodies must also be `application/json` ([`super::extract::ApiJson`], 415 otherwise):
//! no page can send that type to another origin without a CORS preflight, which this server
//! never grants.
//!
//! [`security_headers`] adds `X-Content-Type-Options: nosniff`, `X-Frame-Options: DENY`,
//! `Referrer-Policy: no-referrer`, `Cross-Origin-Resource-Policy: same-origin` and a
//! Content-Security-Policy (`default-src 'self'`, scripts only from this server plus the
//! hash of each inline script of the page — its import map —, `frame-ancestors 'none'`) to
//! every response, errors included.

use std::net::IpAddr;
use std::sync::OnceLock;
use std::time::Duration;

use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderName, HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::AppState;
use super::error::AppError;

/// Who may talk to the server besides its own page: extra Host names and extra Origins.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, utoipa::ToSchema)]
pub struct Access {
    /// Host names (without port) accepted besides localhost, loopback addresses and the
    /// bound address; `*` accepts any Host.
    pub allow_hosts: Vec<String>,
    /// Origins (`scheme://host[:port]`) accepted besides the server's own; `*` accepts any.
    pub allow_origins: Vec<String>,
}

/// The limits of the HTTP layer, each settable by a `cmdshape serve` flag.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct HttpLimits {
    /// Time to receive a request's head (request line and headers), and the longest a
    /// kept-alive connection waits idle for the next one (s): a client sending a byte a
    /// second is cut off after this.
    #[serde(rename = "header_read_timeout_s", serialize_with = "secs")]
    #[schema(value_type = f64)]
    pub header_read_timeout: Duration,
    /// Time to receive a request's whole body, of any content type, counted from the
    /// request's arrival (s); past it the request is a 408 `body_timeout`.
    #[serde(rename = "body_read_timeout_s", serialize_with = "secs")]
    #[schema(value_type = f64)]
    pub body_read_timeout: Duration,
    /// Longest a synchronous computation (design, spectrum, sensitivity, modes) may take
    /// (s), counted from the request's arrival (its body and the wait for a slot
    /// included); past it the work is stopped and the request is a 503 `request_timeout`.
    #[serde(rename = "request_timeout_s", serialize_with = "secs")]
    #[schema(value_type = f64)]
    pub request_timeout: Duration,
    /// Longest a response may wait on a client that does not read it (s): a write that
    /// makes no progress for this long closes the connection, so a client that asks for a
    /// large result and never reads it holds neither a connection nor the result for ever.
    #[serde(rename = "send_timeout_s", serialize_with = "secs")]
    #[schema(value_type = f64)]
    pub send_timeout: Duration,
    /// Time requests in flight and cancelled jobs have to end after a shutdown signal (s);
    /// past it the server stops anyway and `cmdshape serve` exits with status 3.
    #[serde(rename = "shutdown_grace_s", serialize_with = "secs")]
    #[schema(value_type = f64)]
    pub shutdown_grace: Duration,
    /// Connections open at once; further ones wait in the listen backlog until one closes.
    pub max_connections: usize,
    /// Bytes of request bodies received and not yet answered, over all connections; a body
    /// that would pass it is a 503 `body_memory_full` (with `Retry-After`).
    pub max_body_memory_bytes: usize,
    /// Longest request target (path and query), bytes.
    pub max_uri_bytes: usize,
    /// Most bytes of request headers (names and values).
    pub max_header_bytes: usize,
    /// Most request headers.
    pub max_headers: usize,
}

pub(crate) fn secs<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

impl Default for HttpLimits {
    fn default() -> Self {
        HttpLimits {
            header_read_timeout: Duration::from_secs(10),
            body_read_timeout: Duration::from_secs(30),
            request_timeout: Duration::from_secs(120),
            send_timeout: Duration::from_secs(30),
            shutdown_grace: super::SHUTDOWN_GRACE,
            max_connections: 256,
            max_body_memory_bytes: 128 << 20,
            max_uri_bytes: 8 * 1024,
            max_header_bytes: 32 * 1024,
            max_headers: 100,
        }
    }
}

impl HttpLimits {
    /// The HTTP parser's own buffer (bytes of the request head it will hold): above the
    /// checked limits, so a head between the two is answered in the envelope.
    pub(crate) fn parser_buffer_bytes(&self) -> usize {
        (self.max_uri_bytes + self.max_header_bytes) * 2 + 8192
    }
}

/// Middleware: the Host, Origin and size checks of the module docs.
pub async fn guard(State(state): State<AppState>, req: Request, next: Next) -> Response {
    match check(&state, &req) {
        Ok(()) => next.run(req).await,
        Err(e) => e.into_response(),
    }
}

fn check(state: &AppState, req: &Request) -> Result<(), AppError> {
    let limits = &state.config.http;
    let target = req.uri().path_and_query().map_or(0, |p| p.as_str().len());
    if target > limits.max_uri_bytes {
        return Err(AppError::new(
            StatusCode::URI_TOO_LONG,
            "uri_too_long",
            format!(
                "the request target is {target} bytes, over the limit of {} (--max-uri-bytes)",
                limits.max_uri_bytes
            ),
        ));
    }
    let headers = req.headers();
    let header_bytes: usize = headers
        .iter()
        .map(|(n, v)| n.as_str().len() + v.len() + 4)
        .sum();
    if headers.len() > limits.max_headers || header_bytes > limits.max_header_bytes {
        return Err(AppError::new(
            StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
            "headers_too_large",
            format!(
                "{} headers of {header_bytes} bytes: the limits are {} headers and {} bytes (--max-header-bytes)",
                headers.len(),
                limits.max_headers,
                limits.max_header_bytes
            ),
        ));
    }
    for name in [header::HOST, header::ORIGIN, header::CONTENT_TYPE] {
        if headers.get_all(&name).iter().nth(1).is_some() {
            return Err(AppError::new(
                StatusCode::BAD_REQUEST,
                "duplicate_header",
                format!("the request has more than one {name} header; send it once"),
            )
            .with_field(name.as_str()));
        }
    }
    let Some(host) = host_header(req) else {
        return Err(AppError::new(
            StatusCode::BAD_REQUEST,
            "missing_host",
            "the request has no Host header (HTTP/1.1 requires one): name the server you are asking",
        )
        .with_field("host"));
    };
    // An absolute-form target (`GET http://name/…`) names a host of its own: it must be
    // allowed too, whatever the Host header says.
    let target_host = req.uri().authority().map(|a| a.as_str());
    for host in std::iter::once(host.as_str()).chain(target_host) {
        if !host_allowed(state, host) {
            return Err(AppError::new(
                StatusCode::FORBIDDEN,
                "host_not_allowed",
                format!(
                    "this server answers to localhost, loopback addresses and the address it is bound to, not to Host `{host}`; to serve it under that name, start it with --allow-host {}",
                    hostname(host)
                ),
            ));
        }
    }
    let host = Some(host);
    if let Some(origin) = headers.get(header::ORIGIN) {
        let origin = origin.to_str().unwrap_or("");
        if !origin_allowed(&state.config.access, origin, host.as_deref()) {
            return Err(AppError::new(
                StatusCode::FORBIDDEN,
                "origin_not_allowed",
                format!(
                    "requests from pages of origin `{origin}` are refused: only this server's own page may call it; to allow that origin, start the server with --allow-origin {origin}"
                ),
            ));
        }
    }
    Ok(())
}

/// The Host the request was made to: the `Host` header, or the URI's authority (HTTP/2).
fn host_header(req: &Request) -> Option<String> {
    req.headers()
        .get(header::HOST)
        .map(|h| String::from_utf8_lossy(h.as_bytes()).into_owned())
        .or_else(|| req.uri().authority().map(|a| a.as_str().to_string()))
}

/// `host` without its port, lower case: `[::1]:8080` → `[::1]`, `Example:80` → `example`.
pub fn hostname(host: &str) -> String {
    let host = host.trim().to_ascii_lowercase();
    if host.starts_with('[') {
        match host.find(']') {
            Some(end) => host[..=end].to_string(),
            None => host,
        }
    } else {
        match host.rsplit_once(':') {
            Some((name, port)) if port.bytes().all(|b| b.is_ascii_digit()) => name.to_string(),
            _ => host,
        }
    }
}

fn host_allowed(state: &AppState, host: &str) -> bool {
    let name = hostname(host);
    let extra = &state.config.access.allow_hosts;
    if extra
        .iter()
        .any(|h| h == "*" || h.eq_ignore_ascii_case(&name))
    {
        return true;
    }
    if name == "localhost" || name.ends_with(".localhost") {
        return true;
    }
    let ip: Option<IpAddr> = name
        .strip_prefix('[')
        .and_then(|n| n.strip_suffix(']'))
        .unwrap_or(&name)
        .parse()
        .ok();
    match ip {
        Some(ip) => {
            ip.is_loopback()
                || state
                    .bound()
                    .is_some_and(|b| !b.ip().is_unspecified() && b.ip() == ip)
        }
        None => false,
    }
}

/// The server's own origin is `http(s)://` followed by the Host the request was sent to.
pub fn origin_allowed(access: &Access, origin: &str, host: Option<&str>) -> bool {
    if access
        .allow_origins
        .iter()
        .any(|o| o == "*" || o.eq_ignore_ascii_case(origin))
    {
        return true;
    }
    let Some(host) = host else {
        return false;
    };
    let authority = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"));
    authority.is_some_and(|a| a.eq_ignore_ascii_case(host.trim()))
}

/// The Content-Security-Policy of every response: everything from this server only, inline
/// scripts only by the hash of the page's own (its import map), no framing, no plugins.
fn content_security_policy() -> &'static HeaderValue {
    static CSP: OnceLock<HeaderValue> = OnceLock::new();
    CSP.get_or_init(|| {
        let hashes: String = super::pages::inline_script_hashes()
            .iter()
            .map(|h| format!(" 'sha256-{h}'"))
            .collect();
        let policy = format!(
            "default-src 'self'; script-src 'self'{hashes}; style-src 'self'; img-src 'self' data:; \
             connect-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; \
             frame-ancestors 'none'"
        );
        HeaderValue::from_str(&policy).unwrap_or(HeaderValue::from_static(
            "default-src 'self'; frame-ancestors 'none'",
        ))
    })
}

/// Middleware: the security headers of the module docs on every response.
pub async fn security_headers(req: Request, next: Next) -> Response {
    let mut res = next.run(req).await;
    set_security_headers(res.headers_mut());
    res
}

fn set_security_headers(h: &mut HeaderMap) {
    let fixed: [(HeaderName, &'static str); 4] = [
        (header::X_CONTENT_TYPE_OPTIONS, "nosniff"),
        (header::X_FRAME_OPTIONS, "DENY"),
        (header::REFERRER_POLICY, "no-referrer"),
        (
            HeaderName::from_static("cross-origin-resource-policy"),
            "same-origin",
        ),
    ];
    for (name, value) in fixed {
        h.insert(name, HeaderValue::from_static(value));
    }
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        content_security_policy().clone(),
    );
}
