//! `POST /api/calibrate`: the contract's field names, the printer.cfg lines, the CSV
//! download, the limits in `GET /api/defaults`, and bad input with its field.

use axum::http::StatusCode;
use serde_json::json;

use crate::server::common::{app, get, post};

fn resonance_csv() -> String {
    std::fs::read_to_string(format!(
        "{}/tests/data/klipper_synthetic/resonances_x_single_45hz.csv",
        cmdshape_tests::ROOT
    ))
    .unwrap()
}

#[tokio::test]
async fn calibrate_answers_the_contract() {
    let (app, _) = app();
    let r = post(
        &app,
        "/api/calibrate",
        &json!({ "psd_csv": resonance_csv(), "axis": "y" }),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    let rows = v["shapers"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["zv", "mzv", "ei", "2hump_ei", "3hump_ei", "custom"]);
    for row in rows {
        for key in [
            "name",
            "frequency_hz",
            "vibrations_percent",
            "smoothing",
            "max_accel",
            "damping_ratio",
            "impulses",
            "response",
            "reprapfirmware",
        ] {
            assert!(row.get(key).is_some(), "row lacks {key}: {row}");
        }
        let n = row["impulses"]["amplitudes"].as_array().unwrap().len();
        assert_eq!(row["impulses"]["times"].as_array().unwrap().len(), n);
        assert_eq!(
            row["response"]["value"].as_array().unwrap().len(),
            v["psd"]["frequency_hz"].as_array().unwrap().len()
        );
    }
    assert_eq!(v["recommended"]["name"], "mzv");
    assert_eq!(
        v["config"],
        "[input_shaper]\nshaper_type_y = mzv\nshaper_freq_y = 47.4\n"
    );
    for key in ["frequency_hz", "psd_x", "psd_y", "psd_z", "psd_xyz"] {
        assert!(v["psd"][key].is_array(), "psd lacks {key}");
    }
    assert_eq!(v["psd"]["source"], "resonance_csv");

    let r = post(
        &app,
        "/api/calibrate?format=csv",
        &json!({ "psd_csv": resonance_csv(), "custom": false }),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK);
    let text = r.text();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("shaper,frequency_hz,vibrations_percent,smoothing,max_accel,recommended")
    );
    assert_eq!(lines.count(), 5);
}

#[tokio::test]
async fn calibrate_refuses_bad_input_with_its_field() {
    let (app, _) = app();
    for (body, field) in [
        (json!({}), "psd_csv"),
        (
            json!({ "psd_csv": resonance_csv(), "damping_ratio": 0.3 }),
            "damping_ratio",
        ),
        (json!({ "psd_csv": resonance_csv(), "scv": 1000 }), "scv"),
        (
            json!({ "psd_csv": resonance_csv(), "test_damping_ratios": [0.1, -0.1] }),
            "test_damping_ratios[1]",
        ),
        (
            json!({ "psd_csv": resonance_csv(), "shapers": ["zv", "nope"] }),
            "shapers[1]",
        ),
        (json!({ "psd_csv": resonance_csv(), "axis": "z" }), "axis"),
        (
            json!({ "psd_csv": "freq,psd_xyz\n1,2\n2,oops\n" }),
            "psd_csv",
        ),
        (
            json!({ "record": { "csv": "#time,accel_x,accel_y,accel_z\n0,1,2,3\n0.001,1,2,3\n" } }),
            "record",
        ),
        (
            json!({ "record": { "csv": "x", "welch": { "segment": 64 } } }),
            "record.welch",
        ),
        (
            json!({ "psd": { "frequency_hz": [1, 2], "power": [1, -1] } }),
            "psd.power[1]",
        ),
        (
            json!({ "psd_csv": resonance_csv(), "move": { "distance": 50 } }),
            "move.max_accel",
        ),
        (
            json!({ "psd_csv": resonance_csv(), "move": { "distance": 50, "max_accel": 3000, "speed": 1 } }),
            "move.speed",
        ),
        (
            json!({ "psd_csv": resonance_csv(), "move": { "distance": 50, "max_accel": 3000, "methods": ["ei"] } }),
            "move.methods[0]",
        ),
    ] {
        let r = post(&app, "/api/calibrate", &body).await;
        assert!(r.status.is_client_error(), "{body}: {}", r.status);
        assert_eq!(r.error().1.as_deref(), Some(field), "{body}: {}", r.text());
    }
    // A spectrum too fine for the budget is refused before the work.
    let n = 20_000;
    let f: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
    let p = vec![1.0; n];
    let r = post(
        &app,
        "/api/calibrate",
        &json!({ "psd": { "frequency_hz": f, "power": p } }),
    )
    .await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(r.error().1.as_deref(), Some("max_frequency_hz"));
    // ... saying how many bins it counted, so a user knows a coarser PSD is the way.
    let message = r.json()["error"]["message"].as_str().unwrap().to_string();
    assert!(
        message.contains(" × 20000 PSD bins up to max_frequency_hz (a coarser PSD has fewer)"),
        "{message}"
    );
    // A move whose fitted designs would be sampled past the budget names `move`.
    let r = post(
        &app,
        "/api/calibrate",
        &json!({ "psd_csv": resonance_csv(), "custom": false, "move": { "distance": 10000, "max_accel": 1 } }),
    )
    .await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(r.error().1.as_deref(), Some("move"), "{}", r.text());
}

/// A move scores every command: the bang-bang first, the table's shapers, the fitted
/// designs, each with the contract's fields, the fitted ones at the printer's peak.
#[tokio::test]
async fn calibrate_scores_the_printer_move() {
    let (app, _) = app();
    let r = post(
        &app,
        "/api/calibrate",
        &json!({ "psd_csv": resonance_csv(), "move": { "distance": 20, "max_accel": 4000, "methods": ["l1"] } }),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    let m = &v["moves"];
    let rows = m["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1 + v["shapers"].as_array().unwrap().len() + 1);
    assert_eq!(rows[0]["command"], json!({ "kind": "bang_bang" }));
    assert_eq!(
        rows[1]["command"],
        json!({ "kind": "shaper", "name": "zv" })
    );
    let last = rows.last().unwrap();
    assert_eq!(last["command"], json!({ "kind": "fitted", "name": "l1" }));
    assert_eq!(last["rho"], 0.5);
    for row in rows {
        let keys: Vec<&str> = row
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        assert_eq!(
            keys,
            [
                "command",
                "duration",
                "frequency_hz",
                "peak_accel",
                "rho",
                "vibrations_percent"
            ],
            "{row}"
        );
        assert!(
            (row["peak_accel"].as_f64().unwrap() / 4000.0 - 1.0).abs() < 1e-5,
            "{row}"
        );
    }
    assert_eq!(
        m["bang_bang_duration"].as_f64().unwrap(),
        2.0 * (20.0_f64 / 4000.0).sqrt()
    );
}

#[tokio::test]
async fn calibrate_limits_are_in_the_defaults() {
    let (app, _) = app();
    let v = get(&app, "/api/defaults").await.json();
    let fields: Vec<&str> = v["calibrate_limits"]["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["field"].as_str().unwrap())
        .collect();
    for want in [
        "shapers",
        "damping_ratio",
        "scv",
        "max_smoothing",
        "max_frequency_hz",
        "test_damping_ratios",
        "test_damping_ratios[]",
    ] {
        assert!(fields.contains(&want), "{want} missing from {fields:?}");
    }
}
