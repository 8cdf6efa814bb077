//! `output` on every route that returns series: a selected answer is the whole answer with
//! the other series removed (exactly), and a bad `output` is a 422 naming its field.

use axum::http::StatusCode;
use serde_json::{Value, json};

use crate::server::common::*;

/// `whole` with the members `drop` removed from the object at `at` (a JSON pointer; each
/// element of an array there alike).
fn without(mut whole: Value, at: &str, drop: &[&str]) -> Value {
    let target = whole.pointer_mut(at).expect("the member exists");
    let objects: Vec<&mut Value> = match target {
        Value::Array(items) => items.iter_mut().collect(),
        other => vec![other],
    };
    for o in objects {
        let o = o.as_object_mut().expect("an object");
        for k in drop {
            assert!(o.remove(*k).is_some(), "the whole answer has {k}");
        }
    }
    whole
}

const SPECTRUM_SERIES: [&str; 5] = [
    "omega",
    "magnitude",
    "magnitude_db",
    "bang_bang_magnitude",
    "bang_bang_db",
];
const SENSITIVITY_SERIES: [&str; 2] = ["ratio", "amplitude"];

fn others<'a>(all: &[&'a str], keep: &[&str]) -> Vec<&'a str> {
    all.iter().copied().filter(|s| !keep.contains(s)).collect()
}

#[tokio::test]
async fn a_spectrum_carries_the_series_its_output_names() {
    let (app, _) = app();
    let base = json!({ "design": design("l1"), "points": 301 });
    let whole = post(&app, "/api/spectrum", &base).await.json();
    let profile = json!({ "profile": { "t": [0, 1, 2, 3], "a": [1, -1, 1, -1] }, "points": 64 });
    let whole_profile = post(&app, "/api/spectrum", &profile).await.json();
    for keep in [
        &["omega", "magnitude_db"][..],
        &["bang_bang_db"],
        &["magnitude", "omega", "bang_bang_magnitude"],
        &[],
        &SPECTRUM_SERIES,
    ] {
        for (body, whole) in [(&base, &whole), (&profile, &whole_profile)] {
            let mut body = body.clone();
            body["output"] = json!({ "series": keep });
            let r = post(&app, "/api/spectrum", &body).await;
            assert_eq!(r.status, StatusCode::OK, "{keep:?}: {}", r.text());
            let want = without(whole.clone(), "", &others(&SPECTRUM_SERIES, keep));
            assert_eq!(r.json(), want, "{keep:?}");
        }
    }
    // A design's spectrum takes the same selection, and answers as the route does.
    let mut lean = design("l1");
    lean["output"] = json!({ "trajectory": false,
        "spectrum": { "points": 301, "series": ["omega", "magnitude_db"] } });
    let r = post(&app, "/api/design", &lean).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let want = without(
        whole.clone(),
        "",
        &others(&SPECTRUM_SERIES, &["omega", "magnitude_db"]),
    );
    assert_eq!(r.json()["spectrum"], want);
    // An empty output is the whole answer, and downloads as the whole table.
    let mut body = base.clone();
    body["output"] = json!({});
    assert_eq!(post(&app, "/api/spectrum", &body).await.json(), whole);
    let csv = post(&app, "/api/spectrum?format=csv", &body).await;
    assert_eq!(csv.status, StatusCode::OK, "{}", csv.text());
    assert_eq!(parse_csv(&csv.text()).0.len(), 5);
}

#[tokio::test]
async fn a_sensitivity_carries_the_series_its_output_names() {
    let (app, _) = app();
    let base = json!({ "design": design("zv"), "points": 41, "damping": [0.0, 0.1] });
    let whole = post(&app, "/api/sensitivity", &base).await;
    assert_eq!(whole.status, StatusCode::OK, "{}", whole.text());
    let whole = whole.json();
    assert_eq!(whole["curves"].as_array().unwrap().len(), 4);
    for keep in [&["amplitude"][..], &["ratio"], &[], &SENSITIVITY_SERIES] {
        let mut body = base.clone();
        body["output"] = json!({ "series": keep });
        let r = post(&app, "/api/sensitivity", &body).await;
        assert_eq!(r.status, StatusCode::OK, "{keep:?}: {}", r.text());
        let want = without(whole.clone(), "/curves", &others(&SENSITIVITY_SERIES, keep));
        assert_eq!(r.json(), want, "{keep:?}");
    }
    let mut lean = design("zv");
    lean["output"] = json!({ "trajectory": false, "sensitivity": {
        "points": 41, "damping": [0.0, 0.1], "series": ["amplitude"] } });
    let r = post(&app, "/api/design", &lean).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let want = without(whole, "/curves", &["ratio"]);
    assert_eq!(r.json()["sensitivity"], want);
}

/// (route, body with `output`, code, field).
fn bad_outputs() -> Vec<(&'static str, Value, &'static str, &'static str)> {
    let spectrum = |output: Value| json!({ "design": design("l1"), "output": output });
    let sensitivity = |output: Value| json!({ "design": design("zv"), "output": output });
    let designed = |output: Value| {
        let mut d = design("l1");
        d["output"] = output;
        d
    };
    vec![
        (
            "/api/spectrum",
            spectrum(json!({ "series": ["omega", "phase"] })),
            "unknown_variant",
            "output.series[1]",
        ),
        (
            "/api/spectrum",
            spectrum(json!({ "series": ["omega", "magnitude_db", "omega"] })),
            "invalid_parameter",
            "output.series[2]",
        ),
        (
            "/api/spectrum",
            spectrum(json!({ "series": "omega" })),
            "invalid_type",
            "output.series",
        ),
        (
            "/api/spectrum",
            spectrum(json!({ "points": 10 })),
            "unknown_field",
            "output.points",
        ),
        (
            "/api/spectrum",
            spectrum(json!(true)),
            "invalid_type",
            "output",
        ),
        (
            "/api/sensitivity",
            sensitivity(json!({ "series": ["amplitudes"] })),
            "unknown_variant",
            "output.series[0]",
        ),
        (
            "/api/sensitivity",
            sensitivity(json!({ "series": ["ratio", "ratio"] })),
            "invalid_parameter",
            "output.series[1]",
        ),
        (
            "/api/design",
            designed(json!({ "spectrum": { "series": ["omega", "magnitude", "x"] } })),
            "unknown_variant",
            "output.spectrum.series[2]",
        ),
        (
            "/api/design",
            designed(json!({ "spectrum": { "series": ["omega", "omega"] } })),
            "invalid_parameter",
            "output.spectrum.series[1]",
        ),
        (
            "/api/design",
            designed(json!({ "sensitivity": { "series": ["amplitude", "amplitude"] } })),
            "invalid_parameter",
            "output.sensitivity.series[1]",
        ),
    ]
}

#[tokio::test]
async fn a_bad_output_is_a_422_naming_its_field_on_every_route() {
    let (app, _) = app();
    for (route, body, code, field) in bad_outputs() {
        let r = post(&app, route, &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{route} {body}: {}",
            r.text()
        );
        assert_eq!(
            r.error(),
            (code.into(), Some(field.into())),
            "{route} {body}"
        );
    }
    // An unknown series lists the accepted names.
    let r = post(
        &app,
        "/api/spectrum",
        &json!({ "design": design("l1"), "output": { "series": ["phase"] } }),
    )
    .await;
    for name in SPECTRUM_SERIES {
        assert!(r.text().contains(&format!("`{name}`")), "{}", r.text());
    }
    let r = post(
        &app,
        "/api/sensitivity",
        &json!({ "design": design("zv"), "output": { "series": ["band"] } }),
    )
    .await;
    for name in SENSITIVITY_SERIES {
        assert!(r.text().contains(&format!("`{name}`")), "{}", r.text());
    }
    // A CSV is the whole table: a selection with it is refused, not ignored.
    for (route, body) in [
        (
            "/api/spectrum?format=csv",
            json!({ "design": design("l1"), "output": { "series": ["omega"] } }),
        ),
        (
            "/api/sensitivity?format=csv",
            json!({ "design": design("zv"), "output": { "series": [] } }),
        ),
    ] {
        let r = post(&app, route, &body).await;
        assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
        assert_eq!(
            r.error(),
            ("invalid_parameter".into(), Some("output".into()))
        );
    }
}
