//! Responses in JSON or CSV, chosen by `?format=json|csv` or `Accept: text/csv`, with a
//! filename for downloads.
//!
//! The tables and their writers are the library's ([`crate::table`]); this module adds the
//! content negotiation, the headers and the streamed body. A non-finite number anywhere is a
//! 500 `non_finite_result`, never a silent `null`.
//!
//! Results are checked whole first (every number finite, every CSV column as long as the
//! others), then written on the computation's thread ([`respond`]): a text up to
//! [`WHOLE_BODY_BYTES`] is sent whole, with a Content-Length, in one write; a longer one is
//! streamed in 64 KiB chunks by a blocking task that waits while the client does not read,
//! so a large response never exists twice in memory (as the result and as its text) and a
//! client that leaves stops the writing. Every response says where its time went in a
//! `Server-Timing` header ([`server_timing`], [`respond`]).

use std::io;
use std::time::{Duration, Instant};

use axum::body::{Body, Bytes};
use axum::extract::Request;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};

use super::error::AppError;
use crate::table::{TableError, Tabular, check_json, to_json};

/// The representation a client asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Json,
    Csv,
}

/// The `format` query parameter that every downloadable endpoint accepts.
#[derive(Debug, Clone, Default, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct FormatQuery {
    /// json (default) or csv; also `Accept: text/csv`. Either makes the response a download
    /// (Content-Disposition).
    pub format: Option<Format>,
}

/// What to send: the format, and whether it was asked for explicitly (then the response is
/// an attachment with a filename).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Negotiated {
    pub format: Format,
    pub download: bool,
}

/// `?format=` wins; otherwise `Accept: text/csv` (preferred over JSON) selects CSV.
pub fn negotiate(query: &FormatQuery, headers: &HeaderMap) -> Negotiated {
    if let Some(format) = query.format {
        return Negotiated {
            format,
            download: true,
        };
    }
    let accept = headers
        .get_all(header::ACCEPT)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .collect::<Vec<_>>()
        .join(",");
    let wants_csv = accept.split(',').any(|m| {
        m.split(';')
            .next()
            .unwrap_or("")
            .trim()
            .eq_ignore_ascii_case("text/csv")
    });
    if wants_csv {
        Negotiated {
            format: Format::Csv,
            download: true,
        }
    } else {
        Negotiated {
            format: Format::Json,
            download: false,
        }
    }
}

/// A JSON body for `value`, refusing any non-finite number.
pub fn json_bytes<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>, AppError> {
    Ok(to_json(value)?)
}

impl From<TableError> for AppError {
    fn from(e: TableError) -> Self {
        match e {
            TableError::NonFinite { path } => {
                let mut e = AppError::new(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "non_finite_result",
                    format!(
                        "the computation produced a non-finite number at `{path}`; nothing was sent"
                    ),
                );
                e.internal = Some(format!("non-finite number at {path}"));
                e
            }
            e => AppError::internal(e.to_string()),
        }
    }
}

/// A 200 (or `status`) JSON response.
pub fn json_response<T: Serialize + ?Sized>(
    status: StatusCode,
    value: &T,
) -> Result<Response, AppError> {
    let body = json_bytes(value)?;
    Ok(raw_response(status, "application/json", body, None))
}

/// A response of `body` with a content type and, for downloads, a filename.
pub fn raw_response(
    status: StatusCode,
    content_type: &'static str,
    body: impl Into<Body>,
    filename: Option<&str>,
) -> Response {
    let mut res = (status, body.into()).into_response();
    res.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    if let Some(name) = filename {
        if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}\"")) {
            res.headers_mut().insert(header::CONTENT_DISPOSITION, v);
        }
    }
    res
}

/// Send `value` as negotiated (see the module docs): whole when its text fits in
/// [`WHOLE_BODY_BYTES`], else streamed. The `Server-Timing` header says how long the checks
/// took and, for a whole body, the writing (`check`, `write`; milliseconds).
pub fn respond<T>(value: T, how: Negotiated) -> Result<Response, AppError>
where
    T: Tabular + Serialize + Send + 'static,
{
    let filename = |ext: &str| format!("cmdshape-{}.{ext}", value.name());
    let started = Instant::now();
    let (content_type, name, body) = match how.format {
        Format::Json => {
            check_json(&value)?;
            let name = how.download.then(|| filename("json"));
            let body = body(started, move |w| {
                serde_json::to_writer(w, &value).map_err(io::Error::other)
            })?;
            ("application/json", name, body)
        }
        Format::Csv => {
            let table = value.table()?;
            table.check()?;
            let name = Some(filename("csv"));
            let body = body(started, move |mut w| table.write_csv(&mut w))?;
            ("text/csv; charset=utf-8", name, body)
        }
    };
    let mut timing = format!("check;dur={:.3}", ms(body.checked));
    if let Some(written) = body.written {
        timing.push_str(&format!(", write;dur={:.3}", ms(written)));
    }
    let mut res = (StatusCode::OK, body.body).into_response();
    let headers = res.headers_mut();
    headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    if let Ok(v) = HeaderValue::from_str(&timing) {
        headers.append(SERVER_TIMING, v);
    }
    if let Some(name) = name {
        if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}\"")) {
            headers.insert(header::CONTENT_DISPOSITION, v);
        }
    }
    Ok(res)
}

/// The `Server-Timing` header (W3C Server Timing): where a response's time went, for the
/// browser's Resource Timing and the browser test.
pub const SERVER_TIMING: header::HeaderName = header::HeaderName::from_static("server-timing");

/// Appends `app;dur=…` to every response's `Server-Timing`: milliseconds from the request's
/// head to the response's (the body read, the checks, the computation, and a whole body's
/// writing; not a streamed body's).
pub async fn server_timing(req: Request, next: Next) -> Response {
    let started = Instant::now();
    let mut res = next.run(req).await;
    if let Ok(v) = HeaderValue::from_str(&format!("app;dur={:.3}", ms(started.elapsed()))) {
        res.headers_mut().append(SERVER_TIMING, v);
    }
    res
}

/// Milliseconds of `d`, for `Server-Timing`.
pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The largest body sent whole: written into memory on the computation's thread, with a
/// Content-Length, and handed to the socket in one piece (the live page's answers, about
/// 160 kB, among them). A larger text is streamed in [`CHUNK_BYTES`] chunks, so it never
/// exists whole beside its result.
pub const WHOLE_BODY_BYTES: usize = 1 << 20;

/// Chunks of a streamed body.
const CHUNK_BYTES: usize = 64 * 1024;

/// A body, and how long its checks (since `started`) and, when whole, its writing took.
struct Written {
    body: Body,
    checked: Duration,
    written: Option<Duration>,
}

/// The body `produce` writes: whole, if it writes no more than [`WHOLE_BODY_BYTES`]; else
/// streamed from a blocking task, `produce` starting again from the beginning there (the
/// text so far is dropped when it outgrows the limit, so at most that much is written twice).
fn body<F>(started: Instant, produce: F) -> Result<Written, AppError>
where
    F: Fn(&mut dyn io::Write) -> io::Result<()> + Send + 'static,
{
    let checked = started.elapsed();
    let mut whole = Capped::default();
    match produce(&mut whole) {
        Ok(()) => {
            return Ok(Written {
                body: Body::from(whole.text),
                checked,
                written: Some(started.elapsed() - checked),
            });
        }
        Err(_) if whole.over => {}
        Err(e) => {
            return Err(AppError::internal(format!(
                "writing the response failed: {e}"
            )));
        }
    }
    drop(whole);
    Ok(Written {
        body: stream(produce),
        checked,
        written: None,
    })
}

/// Collects a body up to [`WHOLE_BODY_BYTES`]; a write past it fails and sets `over`.
#[derive(Default)]
struct Capped {
    text: Vec<u8>,
    over: bool,
}

impl io::Write for Capped {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        if self.text.len() + data.len() > WHOLE_BODY_BYTES {
            self.over = true;
            return Err(io::Error::other("longer than a whole body"));
        }
        self.text.extend_from_slice(data);
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// A body written by `produce` on the blocking pool, a few chunks ahead of the client.
pub(super) fn stream<F>(produce: F) -> Body
where
    F: Fn(&mut dyn io::Write) -> io::Result<()> + Send + 'static,
{
    let (tx, rx) = tokio::sync::mpsc::channel::<io::Result<Bytes>>(4);
    tokio::task::spawn_blocking(move || {
        let mut w = ChunkWriter {
            tx,
            buf: Vec::with_capacity(CHUNK_BYTES),
        };
        if let Err(e) = produce(&mut w).and_then(|()| w.send()) {
            // The client left (nothing to tell), or the writing failed: end the body with
            // an error, so the client sees a broken transfer, never a short file.
            if e.kind() != io::ErrorKind::BrokenPipe {
                tracing::error!("streaming a response failed: {e}");
                let _ = w.tx.blocking_send(Err(e));
            }
        }
    });
    Body::from_stream(futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|chunk| (chunk, rx))
    }))
}

/// Collects bytes and hands them to the body a chunk at a time.
struct ChunkWriter {
    tx: tokio::sync::mpsc::Sender<io::Result<Bytes>>,
    buf: Vec<u8>,
}

impl ChunkWriter {
    fn send(&mut self) -> io::Result<()> {
        if self.buf.is_empty() {
            return Ok(());
        }
        let chunk = Bytes::from(std::mem::replace(
            &mut self.buf,
            Vec::with_capacity(CHUNK_BYTES),
        ));
        self.tx
            .blocking_send(Ok(chunk))
            .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "the client went away"))
    }
}

impl io::Write for ChunkWriter {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        self.buf.extend_from_slice(data);
        if self.buf.len() >= CHUNK_BYTES {
            self.send()?;
        }
        Ok(data.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}
