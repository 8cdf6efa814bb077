//! A result's body: whole with its length below the limit, streamed above it, and never a non-finite number.

use axum::http::{StatusCode, header};
use axum::response::Response;
use cmdshape::server::download::{Format, Negotiated, SERVER_TIMING, WHOLE_BODY_BYTES, respond};
use cmdshape::table::{Table, TableError, Tabular};
use serde::Serialize;

/// A result of `n` numbers: one column, or the same as JSON.
#[derive(Serialize)]
struct Column {
    x: Vec<f64>,
}

impl Tabular for Column {
    fn name(&self) -> &'static str {
        "column"
    }
    fn table(&self) -> Result<Table, TableError> {
        Ok(Table::new().num("x", self.x.clone()))
    }
}

fn column(n: usize) -> Column {
    Column {
        x: (0..n).map(|i| 1.0 / (i as f64 + 3.0)).collect(),
    }
}

fn json() -> Negotiated {
    Negotiated {
        format: Format::Json,
        download: false,
    }
}

fn csv() -> Negotiated {
    Negotiated {
        format: Format::Csv,
        download: true,
    }
}

/// The body's bytes, its Content-Length (None: streamed) and its `Server-Timing` metrics.
async fn sent(res: Response) -> (Vec<u8>, Option<usize>, Vec<String>) {
    let length = res
        .headers()
        .get(header::CONTENT_LENGTH)
        .map(|v| v.to_str().unwrap().parse().unwrap())
        .or_else(|| {
            let hint = axum::body::HttpBody::size_hint(res.body());
            hint.exact().map(|n| n as usize)
        });
    let metrics = res
        .headers()
        .get_all(SERVER_TIMING)
        .iter()
        .flat_map(|v| v.to_str().unwrap().split(", ").map(str::to_string))
        .map(|m| m.split(';').next().unwrap().to_string())
        .collect();
    let bytes = axum::body::to_bytes(res.into_body(), usize::MAX)
        .await
        .unwrap();
    (bytes.to_vec(), length, metrics)
}

#[tokio::test]
async fn a_small_body_is_sent_whole_with_its_length_and_timing() {
    let value = column(1000);
    let expect = serde_json::to_vec(&value).unwrap();
    assert!(expect.len() < WHOLE_BODY_BYTES);
    let (body, length, metrics) = sent(respond(value, json()).unwrap()).await;
    assert_eq!(body, expect);
    assert_eq!(length, Some(expect.len()));
    assert_eq!(metrics, ["check", "write"]);

    let value = column(1000);
    let expect = value.table().unwrap().to_csv().unwrap();
    let (body, length, metrics) = sent(respond(value, csv()).unwrap()).await;
    assert_eq!(body, expect);
    assert_eq!(length, Some(expect.len()));
    assert_eq!(metrics, ["check", "write"]);
}

#[tokio::test]
async fn a_body_longer_than_the_limit_is_streamed_and_the_same() {
    // ≈ 20 bytes a number: well past the limit, as JSON and as CSV.
    let n = WHOLE_BODY_BYTES / 10;
    let value = column(n);
    let expect = serde_json::to_vec(&value).unwrap();
    assert!(expect.len() > WHOLE_BODY_BYTES);
    let (body, length, metrics) = sent(respond(value, json()).unwrap()).await;
    assert_eq!(length, None, "streamed, chunked");
    assert!(body == expect, "the streamed JSON is the whole text");
    assert_eq!(metrics, ["check"], "no writing time: it follows the head");

    let value = column(n);
    let expect = value.table().unwrap().to_csv().unwrap();
    assert!(expect.len() > WHOLE_BODY_BYTES);
    let (body, length, _) = sent(respond(value, csv()).unwrap()).await;
    assert_eq!(length, None);
    assert!(body == expect, "the streamed CSV is the whole table");
}

#[tokio::test]
async fn a_body_exactly_at_the_limit_is_whole_and_one_byte_more_streams() {
    // {"x":[1.0,…]} with `n` ones is 4n + 7 bytes.
    let ones = |n: usize| Column { x: vec![1.0; n] };
    let n = (WHOLE_BODY_BYTES - 7) / 4;
    let len = |n: usize| 4 * n + 7;
    assert_eq!(serde_json::to_vec(&ones(n)).unwrap().len(), len(n));
    assert!(len(n) <= WHOLE_BODY_BYTES && len(n + 1) > WHOLE_BODY_BYTES);
    let (_, whole, _) = sent(respond(ones(n), json()).unwrap()).await;
    assert_eq!(whole, Some(len(n)));
    let (body, streamed, _) = sent(respond(ones(n + 1), json()).unwrap()).await;
    assert_eq!(streamed, None);
    assert_eq!(body.len(), len(n + 1));
}

#[tokio::test]
async fn a_non_finite_number_is_a_500_before_any_byte_whole_or_streamed() {
    for n in [10, WHOLE_BODY_BYTES / 10] {
        let mut value = column(n);
        value.x[n - 1] = f64::NAN;
        let e = respond(value, json()).unwrap_err();
        assert_eq!(e.status, StatusCode::INTERNAL_SERVER_ERROR);
        assert_eq!(e.body.code, "non_finite_result");
    }
}
