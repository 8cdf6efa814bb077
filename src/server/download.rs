//! Responses in JSON or CSV, chosen by `?format=json|csv` or `Accept: text/csv`, with a
//! filename for downloads.
//!
//! CSV files have one header row whose column names carry their unit
//! (`t_s`, `motor1_acceleration_rad_s2`), numbers in the shortest form that reads back to
//! the same `f64`, and no NaN: a non-finite number anywhere is a 500, never a silent `null`.
//!
//! Results are streamed ([`respond`]): checked whole first (every number finite, every CSV
//! column as long as the others), then written in 64 KiB chunks by a blocking task that waits
//! while the client does not read, so a response never exists twice in memory (as the result
//! and as its text) and a client that leaves stops the writing.

use std::io;

use axum::body::{Body, Bytes};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};

use super::error::AppError;
use super::finite::first_non_finite;

/// The representation a client asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Json,
    Csv,
}

/// The `format` query parameter that every downloadable endpoint accepts.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormatQuery {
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
    if let Some(path) = first_non_finite(value) {
        return Err(non_finite(&path));
    }
    serde_json::to_vec(value).map_err(|e| AppError::internal(format!("serialising JSON: {e}")))
}

fn non_finite(path: &str) -> AppError {
    let mut e = AppError::new(
        StatusCode::INTERNAL_SERVER_ERROR,
        "non_finite_result",
        format!("the computation produced a non-finite number at `{path}`; nothing was sent"),
    );
    e.internal = Some(format!("non-finite number at {path}"));
    e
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
    body: Vec<u8>,
    filename: Option<&str>,
) -> Response {
    let mut res = (status, Body::from(body)).into_response();
    res.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    if let Some(name) = filename {
        if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}\"")) {
            res.headers_mut().insert(header::CONTENT_DISPOSITION, v);
        }
    }
    res
}

/// A result that can be sent as JSON or CSV: `name` makes the filename
/// (`cmdshape-{name}.csv`).
pub trait Downloadable: Serialize {
    fn name(&self) -> &'static str;
    fn csv(&self) -> Result<Csv, AppError>;
}

/// Send `value` as negotiated, streamed (see the module docs).
pub fn respond<T>(value: T, how: Negotiated) -> Result<Response, AppError>
where
    T: Downloadable + Send + 'static,
{
    let filename = |ext: &str| format!("cmdshape-{}.{ext}", value.name());
    let (content_type, name, body) = match how.format {
        Format::Json => {
            if let Some(path) = first_non_finite(&value) {
                return Err(non_finite(&path));
            }
            let name = how.download.then(|| filename("json"));
            let body = stream(move |w| serde_json::to_writer(w, &value).map_err(io::Error::other));
            ("application/json", name, body)
        }
        Format::Csv => {
            let table = value.csv()?;
            table.check()?;
            let name = Some(filename("csv"));
            (
                "text/csv; charset=utf-8",
                name,
                stream(move |w| table.write_to(w)),
            )
        }
    };
    let mut res = (StatusCode::OK, body).into_response();
    res.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    if let Some(name) = name {
        if let Ok(v) = HeaderValue::from_str(&format!("attachment; filename=\"{name}\"")) {
            res.headers_mut().insert(header::CONTENT_DISPOSITION, v);
        }
    }
    Ok(res)
}

/// Chunks of a streamed body.
const CHUNK_BYTES: usize = 64 * 1024;

/// A body written by `produce` on the blocking pool, a few chunks ahead of the client.
fn stream<F>(produce: F) -> Body
where
    F: FnOnce(&mut ChunkWriter) -> io::Result<()> + Send + 'static,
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

/// One CSV column: numbers or text.
#[derive(Debug, Clone)]
pub enum Column {
    Num(Vec<f64>),
    /// Optional numbers: `None` is an empty cell.
    OptNum(Vec<Option<f64>>),
    Text(Vec<String>),
}

impl Column {
    fn len(&self) -> usize {
        match self {
            Column::Num(v) => v.len(),
            Column::OptNum(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }
}

/// A table built column by column, written row by row.
#[derive(Debug, Clone, Default)]
pub struct Csv {
    header: Vec<String>,
    columns: Vec<Column>,
}

impl Csv {
    pub fn new() -> Self {
        Csv::default()
    }

    pub fn num(mut self, name: impl Into<String>, values: Vec<f64>) -> Self {
        self.header.push(name.into());
        self.columns.push(Column::Num(values));
        self
    }

    pub fn text(mut self, name: impl Into<String>, values: Vec<String>) -> Self {
        self.header.push(name.into());
        self.columns.push(Column::Text(values));
        self
    }

    pub fn push(&mut self, name: impl Into<String>, column: Column) {
        self.header.push(name.into());
        self.columns.push(column);
    }

    /// Every column must have the same length and every number must be finite.
    pub fn check(&self) -> Result<(), AppError> {
        let rows = self.rows();
        for (name, c) in self.header.iter().zip(&self.columns) {
            if c.len() != rows {
                return Err(AppError::internal(format!(
                    "CSV column {name} has {} rows, expected {rows}",
                    c.len()
                )));
            }
            let bad = match c {
                Column::Num(v) => v.iter().position(|x| !x.is_finite()),
                Column::OptNum(v) => v.iter().position(|x| x.is_some_and(|x| !x.is_finite())),
                Column::Text(_) => None,
            };
            if let Some(r) = bad {
                return Err(non_finite(&format!("{name}[{r}]")));
            }
        }
        Ok(())
    }

    fn rows(&self) -> usize {
        self.columns.first().map(Column::len).unwrap_or(0)
    }

    /// Write the table, header row first; [`Csv::check`] it first.
    pub fn write_to(&self, out: &mut impl io::Write) -> io::Result<()> {
        let header: Vec<String> = self.header.iter().map(|h| quote(h)).collect();
        writeln!(out, "{}", header.join(","))?;
        let mut buf = ryu::Buffer::new();
        let mut line = String::new();
        for r in 0..self.rows() {
            line.clear();
            for (i, c) in self.columns.iter().enumerate() {
                if i > 0 {
                    line.push(',');
                }
                match c {
                    Column::Num(v) => line.push_str(buf.format_finite(v[r])),
                    Column::OptNum(v) => {
                        if let Some(x) = v[r] {
                            line.push_str(buf.format_finite(x));
                        }
                    }
                    Column::Text(v) => line.push_str(&quote(&v[r])),
                }
            }
            line.push('\n');
            out.write_all(line.as_bytes())?;
        }
        Ok(())
    }

    /// The text of the table, checked.
    pub fn into_bytes(self) -> Result<Vec<u8>, AppError> {
        self.check()?;
        let mut out = Vec::with_capacity(self.rows() * self.columns.len() * 12 + 64);
        self.write_to(&mut out)
            .map_err(|e| AppError::internal(format!("writing CSV: {e}")))?;
        Ok(out)
    }
}

/// RFC 4180 quoting where needed.
fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
