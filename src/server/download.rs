//! Responses in JSON or CSV, chosen by `?format=json|csv` or `Accept: text/csv`, with a
//! filename for downloads.
//!
//! CSV files have one header row whose column names carry their unit
//! (`t_s`, `motor1_acceleration_rad_s2`), numbers in the shortest form that reads back to
//! the same `f64`, and no NaN: a non-finite number anywhere is a 500, never a silent `null`.

use axum::body::Body;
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

/// Send `value` as negotiated.
pub fn respond<T: Downloadable>(value: &T, how: Negotiated) -> Result<Response, AppError> {
    let filename = |ext: &str| format!("cmdshape-{}.{ext}", value.name());
    match how.format {
        Format::Json => {
            let body = json_bytes(value)?;
            let name = how.download.then(|| filename("json"));
            Ok(raw_response(
                StatusCode::OK,
                "application/json",
                body,
                name.as_deref(),
            ))
        }
        Format::Csv => {
            let body = value.csv()?.into_bytes()?;
            Ok(raw_response(
                StatusCode::OK,
                "text/csv; charset=utf-8",
                body,
                Some(&filename("csv")),
            ))
        }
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

    /// The text of the table; every column must have the same length and every number must
    /// be finite.
    pub fn into_bytes(self) -> Result<Vec<u8>, AppError> {
        let rows = self.columns.first().map(Column::len).unwrap_or(0);
        for (name, c) in self.header.iter().zip(&self.columns) {
            if c.len() != rows {
                return Err(AppError::internal(format!(
                    "CSV column {name} has {} rows, expected {rows}",
                    c.len()
                )));
            }
        }
        let mut out = String::with_capacity(rows * self.columns.len() * 12 + 64);
        out.push_str(
            &self
                .header
                .iter()
                .map(|h| quote(h))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
        let mut buf = ryu::Buffer::new();
        for r in 0..rows {
            for (i, c) in self.columns.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                let num = match c {
                    Column::Num(v) => Some(v[r]),
                    Column::OptNum(v) => v[r],
                    Column::Text(v) => {
                        out.push_str(&quote(&v[r]));
                        None
                    }
                };
                if let Some(x) = num {
                    if !x.is_finite() {
                        return Err(non_finite(&format!("{}[{r}]", self.header[i])));
                    }
                    out.push_str(buf.format_finite(x));
                }
            }
            out.push('\n');
        }
        Ok(out.into_bytes())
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
