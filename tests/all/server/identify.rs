//! `POST /api/identify`, `POST /api/score` and the modal plant of `POST /api/simulate`:
//! the contract's field names, the three body kinds of identify, the larger body limit of
//! that route, and bad input with its field or CSV line.

use std::f64::consts::PI;
use std::time::Duration;

use axum::body::Body;
use axum::http::{Method, Request, StatusCode, header};
use serde_json::{Value, json};

use crate::server::common::{app, design, post, send, start_job, wait_job};

/// A Klipper raw CSV of a 42 Hz, ζ = 0.02 free decay at 3.2 kHz on accel_x (mm/s²).
fn klipper_csv() -> String {
    let (f, z) = (42.0, 0.02);
    let w = 2.0 * PI * f;
    let mut s = String::from("##rate=3200\n#time,accel_x,accel_y,accel_z\n");
    for k in 0..6400 {
        let t = k as f64 / 3200.0;
        let a = 1000.0 * (-z * w * t).exp() * (w * (1.0 - z * z).sqrt() * t).cos();
        s.push_str(&format!("{t:.6},{a:.3},0,9810\n"));
    }
    s
}

async fn post_typed(
    app: &axum::Router,
    uri: &str,
    mime: &str,
    body: impl Into<Body>,
) -> crate::server::common::Resp {
    let req = Request::builder()
        .method(Method::POST)
        .uri(uri)
        .header(header::CONTENT_TYPE, mime)
        .body(body.into())
        .unwrap();
    send(app, req).await
}

fn assert_contract(v: &Value) {
    for c in v["channels"].as_array().unwrap() {
        for key in ["name", "sample_rate", "psd", "modes", "free_decay"] {
            assert!(!c[key].is_null(), "channel lacks {key}: {c}");
        }
        assert!(c["free_decay"]["fitted"].is_boolean() && c["free_decay"]["windows"].is_array());
        assert!(c["psd"]["frequency_hz"].is_array() && c["psd"]["power"].is_array());
        for m in c["modes"].as_array().unwrap() {
            for key in [
                "omega",
                "frequency_hz",
                "damping_ratio",
                "amplitude",
                "quality",
            ] {
                assert!(m[key].is_number(), "mode lacks {key}: {m}");
            }
            assert!(m["low_quality"].is_boolean(), "{m}");
        }
    }
    assert!(v["modes"].is_array() && v["damping"].is_array());
    assert!(v["notes"].is_array() && v["lowest_resolved_hz"].is_number());
    for key in ["mode", "start_s", "start_time", "start_read_as", "fitted"] {
        assert!(
            !v["free_decay"][key].is_null(),
            "free_decay lacks {key}: {v}"
        );
    }
}

#[tokio::test]
async fn identify_takes_json_csv_and_multipart_alike() {
    let (app, _) = app();
    let csv = klipper_csv();
    let q = "/api/identify?columns=accel_x&free_decay_start=0";
    let from_csv = post_typed(&app, q, "text/csv", csv.clone()).await;
    assert_eq!(from_csv.status, StatusCode::OK, "{}", from_csv.text());
    let v = from_csv.json();
    assert_contract(&v);
    assert_eq!(v["format"], "klipper");
    let omega = v["modes"][0].as_f64().unwrap();
    assert!((omega - 2.0 * PI * 42.0).abs() < 1e-3 * omega, "{v}");
    let zeta = v["damping"][0].as_f64().unwrap();
    assert!((zeta - 0.02).abs() < 1e-3, "{zeta}");

    let from_json = post(
        &app,
        "/api/identify",
        &json!({ "csv": csv, "columns": ["accel_x"], "free_decay": { "start": 0 } }),
    )
    .await;
    assert_eq!(from_json.status, StatusCode::OK);
    assert_eq!(from_json.json()["modes"], v["modes"]);

    // The query's settings with a JSON body: added to the body's, each at its place.
    let settings_in_query = post(&app, q, &json!({ "csv": csv })).await;
    assert_eq!(
        settings_in_query.status,
        StatusCode::OK,
        "{}",
        settings_in_query.text()
    );
    assert_eq!(settings_in_query.json(), from_json.json());
    let split = post(
        &app,
        "/api/identify?free_decay_start=0&segment=1024",
        &json!({ "csv": csv, "columns": ["accel_x"], "welch": { "window": "hann" } }),
    )
    .await;
    let whole = post(
        &app,
        "/api/identify",
        &json!({
            "csv": csv,
            "columns": ["accel_x"],
            "welch": { "window": "hann", "segment": 1024 },
            "free_decay": { "start": 0 },
        }),
    )
    .await;
    assert_eq!(split.status, StatusCode::OK, "{}", split.text());
    assert_eq!(split.json(), whole.json());
    // Given in both places with one value: taken.
    let twice = post(
        &app,
        "/api/identify?columns=accel_x&free_decay_start=0",
        &json!({ "csv": csv, "columns": ["accel_x"] }),
    )
    .await;
    assert_eq!(twice.json(), from_json.json());
    // Given in both places with two values, or not finite: refused on the setting.
    for (uri, body, code, field) in [
        (
            "/api/identify?columns=accel_y",
            json!({ "csv": csv, "columns": ["accel_x"] }),
            "duplicate_key",
            "columns",
        ),
        (
            "/api/identify?segment=512",
            json!({ "csv": csv, "welch": { "segment": 1024 } }),
            "duplicate_key",
            "welch.segment",
        ),
        (
            "/api/identify?overlap=NaN",
            json!({ "csv": csv }),
            "invalid_parameter",
            "overlap",
        ),
        (
            "/api/identify?segment=0",
            json!({ "csv": csv }),
            "invalid_parameter",
            "welch.segment",
        ),
        (
            "/api/identify?segment=512",
            json!({ "csv": csv, "welch": 3 }),
            "invalid_type",
            "welch",
        ),
    ] {
        let r = post(&app, uri, &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{uri}: {}",
            r.text()
        );
        assert_eq!(
            r.error(),
            (code.into(), Some(field.into())),
            "{uri}: {}",
            r.text()
        );
    }

    let boundary = "cmdshapeboundary";
    let body = format!(
        "--{boundary}\r\nContent-Disposition: form-data; name=\"file\"; filename=\"x.csv\"\r\n\
         Content-Type: text/csv\r\n\r\n{csv}\r\n--{boundary}--\r\n"
    );
    let from_form = post_typed(
        &app,
        q,
        &format!("multipart/form-data; boundary={boundary}"),
        body,
    )
    .await;
    assert_eq!(from_form.status, StatusCode::OK, "{}", from_form.text());
    assert_eq!(from_form.json()["modes"], v["modes"]);

    // Without free_decay settings the decay is found by itself; `free_decay=off` keeps
    // to the PSD peaks, and a bad mode names its parameter.
    let auto = post_typed(
        &app,
        "/api/identify?columns=accel_x",
        "text/csv",
        csv.clone(),
    )
    .await;
    let a = auto.json();
    assert_eq!(a["free_decay"]["mode"], "auto");
    assert_eq!(a["free_decay"]["fitted"], json!(["accel_x"]));
    assert_eq!(a["channels"][0]["free_decay"]["verdict"], "decay_detected");
    assert_eq!(a["modes"], v["modes"]);
    let off = post_typed(
        &app,
        "/api/identify?columns=accel_x&free_decay=off",
        "text/csv",
        csv.clone(),
    )
    .await;
    let o = off.json();
    assert_eq!(o["channels"][0]["free_decay"]["verdict"], "off", "{o}");
    // The PSD's half-power width, not the free-decay fit (flagged when the peak spans too
    // few bins).
    let method = &o["channels"][0]["modes"][0]["damping_method"];
    assert!(
        method == "half_power" || method == "half_power_unresolved",
        "{o}"
    );

    // CSV download of the PSDs.
    let r = post_typed(&app, &format!("{q}&format=csv"), "text/csv", csv).await;
    assert_eq!(r.status, StatusCode::OK);
    assert!(
        r.text().starts_with("freq_hz,psd_accel_x,psd_sum\n"),
        "{}",
        &r.text()[..40]
    );
}

#[tokio::test]
async fn identify_refuses_bad_records_with_their_line_or_field() {
    let (app, _) = app();
    let r = post_typed(
        &app,
        "/api/identify",
        "text/csv",
        "t,a\n0,1\n0.1,2\n0.1,3\n",
    )
    .await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    let (code, field) = r.error();
    assert_eq!(
        (code.as_str(), field.as_deref()),
        ("invalid_csv", Some("csv"))
    );
    assert!(
        r.json()["error"]["message"]
            .as_str()
            .unwrap()
            .contains("line 4"),
        "{}",
        r.text()
    );
    let r = post(&app, "/api/identify", &json!({ "t": [0, 1], "a": [[0]] })).await;
    assert_eq!(r.error().1.as_deref(), Some("a[0]"));
    let t: Vec<f64> = (0..64).map(f64::from).collect();
    let a: Vec<f64> = (0..64).map(|k| f64::from(k % 3)).collect();
    let r = post(
        &app,
        "/api/identify",
        &json!({ "t": t, "a": [a], "peaks": { "max_frequency_hz": 5 } }),
    )
    .await;
    assert_eq!(r.error().1.as_deref(), Some("peaks.max_frequency_hz"));
    // Settings in the query go with a CSV body only.
    let r = post(
        &app,
        "/api/identify?segment=64",
        &json!({ "t": [0, 1], "a": [[0, 1]] }),
    )
    .await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    // This route takes more than 1 MiB, up to its own 16 MiB.
    let big = klipper_csv().replace("##rate=3200\n", &format!("##{}\n", "x".repeat(1 << 20)));
    let r = post_typed(&app, "/api/identify?columns=accel_x", "text/csv", big).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let huge = "#".repeat(17 << 20);
    let r = post_typed(&app, "/api/identify", "text/csv", huge).await;
    assert_eq!(r.status, StatusCode::PAYLOAD_TOO_LARGE);
}

#[tokio::test]
async fn score_answers_rows_and_a_recommendation() {
    let (app, _) = app();
    let f: Vec<f64> = (0..=500).map(|k| k as f64 * 0.2).collect();
    let p: Vec<f64> = f
        .iter()
        .map(|&x| {
            let r = x / 6.0;
            1e-3 + 1.0 / ((1.0 - r * r).powi(2) + (0.1 * r).powi(2))
        })
        .collect();
    let mut d = design("l1");
    d["modes"] = json!([2.0 * PI * 6.0]);
    let r = post(
        &app,
        "/api/score",
        &json!({ "psd": { "frequency_hz": f, "power": p }, "design": d, "methods": ["l1", "zv", "mzv", "2hump_ei", "bang_bang"], "max_peak_acceleration": 100 }),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 5);
    for row in rows {
        for key in [
            "method",
            "rho",
            "remaining_vibration_percent",
            "duration",
            "peak_acceleration",
        ] {
            assert!(row.get(key).is_some(), "row lacks {key}: {row}");
        }
    }
    assert!(v["recommended"]["method"].is_string());
    let r = post(
        &app,
        "/api/score",
        &json!({ "psd": { "frequency_hz": [0, 1], "power": [1, -1] }, "design": d }),
    )
    .await;
    assert_eq!(r.error().1.as_deref(), Some("psd.power[1]"));
}

#[tokio::test]
async fn simulate_runs_a_modal_plant_and_keeps_the_robot_default() {
    let (app, _) = app();
    let body = json!({
        "design": design("zv"),
        "plant": { "kind": "modal", "modes": [3.79, 15.3], "damping": [0.02, 0.02], "gains": [1, 0.5] }
    });
    let id = start_job(&app, "/api/simulate", &body).await;
    let done = wait_job(&app, &id, Duration::from_secs(30))
        .await
        .pop()
        .unwrap();
    assert_eq!(done["status"], "done", "{done}");
    let m = &done["result"]["metrics"];
    for key in [
        "residual_vibration",
        "residual_percent",
        "settling_time",
        "settled",
    ] {
        assert!(!m[key].is_null(), "metrics lack {key}: {m}");
    }
    assert!(m["residual_percent"].as_f64().unwrap() < 100.0);
    // A mode above the command's Nyquist frequency is a 422 at submit.
    let bad = json!({ "design": design("zv"), "plant": { "kind": "modal", "modes": [1e5], "damping": [0.01] } });
    let r = post(&app, "/api/simulate", &bad).await;
    assert_eq!(r.error().1.as_deref(), Some("plant.modes[0]"));
    let r = post(
        &app,
        "/api/simulate",
        &json!({ "design": design("zv"), "plant": { "kind": "crane" } }),
    )
    .await;
    assert_eq!(r.error().1.as_deref(), Some("plant.kind"));
    // plant.kind = robot is the unchanged request.
    let id = start_job(
        &app,
        "/api/simulate",
        &json!({ "design": design("l1"), "plant": { "kind": "robot" } }),
    )
    .await;
    assert!(!id.is_empty());
}

/// A request that must give exactly one of two (or three) members and does not is told
/// so in words, not as a range error with a made-up value; the field is the first member.
#[tokio::test]
async fn one_of_errors_say_what_is_expected_and_what_was_given() {
    let (app, _) = app();
    let profile = json!({ "t": [0, 1], "a": [0, 0] });
    let psd = json!({ "frequency_hz": [0, 1], "power": [1, 1] });
    for (uri, body, field, message) in [
        (
            "/api/spectrum",
            json!({}),
            "design",
            "expected exactly one of design (a design request) or profile (a sampled \
             profile); got neither",
        ),
        (
            "/api/spectrum",
            json!({ "design": design("zv"), "profile": profile }),
            "design",
            "expected exactly one of design (a design request) or profile (a sampled \
             profile); got both, design and profile",
        ),
        (
            "/api/simulate",
            json!({}),
            "design",
            "expected exactly one of design (a design request) or trajectory (sampled motor \
             trajectories); got neither",
        ),
        (
            "/api/simulate",
            json!({ "plant": { "kind": "modal", "modes": [15.3], "damping": [0.02] } }),
            "design",
            "expected exactly one of design (a design request) or trajectory (a sampled \
             trajectory); got neither",
        ),
        (
            "/api/identify",
            json!({}),
            "t",
            "expected exactly one of t and a (JSON channels) or csv (a CSV record); got neither",
        ),
        (
            "/api/identify",
            json!({ "t": [0, 1] }),
            "a",
            "expected a (a list of channels) beside t; got t alone",
        ),
        (
            "/api/score",
            json!({ "design": design("zv"), "psd": psd, "psd_csv": "freq,psd_xyz\n" }),
            "psd",
            "expected exactly one of psd (a PSD), identify (an identification request) or \
             psd_csv (Klipper's PSD CSV); got psd and psd_csv",
        ),
    ] {
        let r = post(&app, uri, &body).await;
        assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{uri} {body}");
        let e = &r.json()["error"];
        assert_eq!(e["code"], "invalid_parameter", "{uri} {body}");
        assert_eq!(e["field"], field, "{uri} {body}");
        assert_eq!(e["message"], message, "{uri} {body}");
    }
}
