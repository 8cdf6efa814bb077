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

/// The indices a simulation's `output.points` keeps of `n` samples, computed here apart
/// from the server: round(k (n − 1) / (points − 1)), both ends, all of them when n ≤ points.
fn thinned(n: usize, points: usize) -> Vec<usize> {
    if n <= points {
        return (0..n).collect();
    }
    (0..points)
        .map(|k| ((k * (n - 1)) as f64 / (points - 1) as f64).round() as usize)
        .collect()
}

/// `series` (an object of series, each a list of samples or a list of such lists) with
/// only the members `keep`, each at the samples `at`.
fn picked(series: &Value, keep: &[&str], at: &[usize]) -> Value {
    let pick = |v: &Value| -> Value {
        let items = v.as_array().unwrap();
        if items.first().is_some_and(Value::is_array) {
            Value::Array(
                items
                    .iter()
                    .map(|c| Value::Array(at.iter().map(|&i| c[i].clone()).collect()))
                    .collect(),
            )
        } else {
            Value::Array(at.iter().map(|&i| items[i].clone()).collect())
        }
    };
    let o = series.as_object().unwrap();
    Value::Object(
        o.iter()
            .filter(|(k, _)| keep.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), pick(v)))
            .collect(),
    )
}

/// A finished job's result from its view and from `/result`: they are the same JSON.
async fn job_result(app: &axum::Router, id: &str) -> Value {
    let views = wait_job(app, id, std::time::Duration::from_secs(60)).await;
    let last = views.last().unwrap();
    assert_eq!(last["status"], json!("done"), "{last}");
    let download = get(app, &format!("/api/jobs/{id}/result")).await;
    assert_eq!(download.status, StatusCode::OK, "{}", download.text());
    assert_eq!(download.json(), last["result"]);
    last["result"].clone()
}

/// A simulation's result without its wall-clock times.
fn untimed(mut v: Value) -> Value {
    if let Some(o) = v.as_object_mut() {
        o.remove("time_ms");
    }
    if let Some(i) = v.get_mut("integrator").and_then(Value::as_object_mut) {
        i.remove("time_ms");
    }
    v
}

const ROBOT_SERIES: [&str; 8] = [
    "t",
    "motor_desired",
    "motor_actual",
    "motor_torque",
    "link_angle",
    "link_acceleration",
    "end_effector_acceleration",
    "end_effector_acceleration_exact",
];
const MODAL_SERIES: [&str; 3] = ["t", "command_acceleration", "acceleration"];

fn modal(output: Option<Value>) -> Value {
    let mut body = json!({ "design": design("zv"),
        "plant": { "kind": "modal", "modes": [3.79, 15.3], "damping": [0.02, 0.02] } });
    if let Some(o) = output {
        body["output"] = o;
    }
    body
}

#[tokio::test]
async fn a_simulation_carries_the_series_and_points_its_output_names() {
    let (app, _) = app();
    let robot = json!({ "design": design("zv") });
    let cases: [(Value, &[&str]); 2] = [(robot, &ROBOT_SERIES), (modal(None), &MODAL_SERIES)];
    for (body, all) in cases {
        let whole_id = start_job(&app, "/api/simulate", &body).await;
        let whole = untimed(job_result(&app, &whole_id).await);
        let n = whole["series"]["t"].as_array().unwrap().len();
        assert_eq!(n, 1201, "6 s at 200 Hz");
        let (_, whole_rows) = get_csv(
            &app,
            &format!("/api/jobs/{whole_id}/result?format=csv"),
            "simulation",
        )
        .await;
        for (keep, points) in [
            (vec!["t", all[1]], Some(301)),
            (vec![all[2]], None),
            (all.to_vec(), Some(2)),
            (vec![], Some(800)),
            (vec!["t"], Some(5000)),
        ] {
            let mut output = json!({ "series": keep });
            if let Some(p) = points {
                output["points"] = json!(p);
            }
            let mut lean = body.clone();
            lean["output"] = output.clone();
            let id = start_job(&app, "/api/simulate", &lean).await;
            let got = untimed(job_result(&app, &id).await);
            let at = thinned(n, points.unwrap_or(n));
            let mut want = whole.clone();
            want["series"] = picked(&whole["series"], &keep, &at);
            assert_eq!(got, want, "{output}");
            // The download is the whole table, as the whole job's.
            let (_, rows) = get_csv(
                &app,
                &format!("/api/jobs/{id}/result?format=csv"),
                "simulation",
            )
            .await;
            assert_eq!(rows, whole_rows, "{output}");
        }
        // Two points are the two ends; more points than kept samples are all of them.
        assert_eq!(thinned(n, 2), [0, n - 1]);
        assert_eq!(thinned(n, 5000).len(), n);
    }
}

#[tokio::test]
async fn a_bad_simulation_output_is_a_422_at_submit() {
    let (app, _) = app();
    let robot = |output: Value| json!({ "design": design("zv"), "output": output });
    let cases = [
        (
            robot(json!({ "series": ["t", "acceleration"] })),
            "unknown_variant",
            "output.series[1]",
        ),
        (
            robot(json!({ "series": ["link_angle", "link_angle"] })),
            "invalid_parameter",
            "output.series[1]",
        ),
        (
            robot(json!({ "points": 1 })),
            "invalid_parameter",
            "output.points",
        ),
        (
            robot(json!({ "points": 20002 })),
            "invalid_parameter",
            "output.points",
        ),
        (
            robot(json!({ "points": 2.5 })),
            "invalid_type",
            "output.points",
        ),
        (
            robot(json!({ "decimation": 2 })),
            "unknown_field",
            "output.decimation",
        ),
        (
            modal(Some(json!({ "series": ["link_angle"] }))),
            "unknown_variant",
            "output.series[0]",
        ),
        (
            modal(Some(json!({ "series": ["t", "t"] }))),
            "invalid_parameter",
            "output.series[1]",
        ),
        (
            modal(Some(json!({ "points": 0 }))),
            "invalid_parameter",
            "output.points",
        ),
    ];
    for (body, code, field) in cases {
        let r = post(&app, "/api/simulate", &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{body}: {}",
            r.text()
        );
        assert_eq!(r.error(), (code.into(), Some(field.into())), "{body}");
    }
    let r = post(&app, "/api/simulate", &robot(json!({ "points": 1 }))).await;
    assert!(r.text().contains("2..=20001"), "{}", r.text());
    // A sweep and a score take no output.
    let r = post(
        &app,
        "/api/sweep",
        &json!({ "design": design("l1"), "output": {} }),
    )
    .await;
    assert_eq!(
        r.error(),
        ("unknown_field".into(), Some("output".into())),
        "{}",
        r.text()
    );
}

#[tokio::test]
async fn the_simulation_output_limits_are_in_the_defaults() {
    let (app, _) = app();
    let v = get(&app, "/api/defaults").await.json();
    let fields = v["output_limits"]["simulation"].as_array().unwrap();
    assert_eq!(fields.len(), 1);
    assert_eq!(fields[0]["field"], json!("points"));
    assert_eq!(
        (fields[0]["min"].as_f64(), fields[0]["max"].as_f64()),
        (Some(2.0), Some(20001.0))
    );
    assert_eq!(fields[0]["integer"], json!(true));
}
