//! Bad input, endpoint by endpoint, with the exact status, code and field; the body limit;
//! unknown routes and methods; a panicking handler.

use axum::Router;
use axum::http::{StatusCode, header};
use axum::routing::get as route_get;
use cmdshape::server::{AppState, with_layers};
use serde_json::{Value, json};

use crate::server::common::*;

/// A design request with some fields changed (`null` removes a field).
fn design_with(method: &str, changes: Value) -> Value {
    let mut d = design(method);
    for (k, v) in changes.as_object().unwrap() {
        if v.is_null() {
            d.as_object_mut().unwrap().remove(k);
        } else {
            d[k] = v.clone();
        }
    }
    d
}

struct Case {
    uri: &'static str,
    body: String,
    status: u16,
    code: &'static str,
    field: Option<&'static str>,
}

fn case(
    uri: &'static str,
    body: impl ToString,
    status: u16,
    code: &'static str,
    field: Option<&'static str>,
) -> Case {
    Case {
        uri,
        body: body.to_string(),
        status,
        code,
        field,
    }
}

fn bad_inputs() -> Vec<Case> {
    let d = |c: Value| design_with("l1", c);
    let cases = vec![
        // POST /api/design: the body.
        case("/api/design", "{", 400, "malformed_json", None),
        case("/api/design", "", 400, "malformed_json", None),
        case("/api/design", "[1, 2]", 400, "malformed_json", None),
        case(
            "/api/design",
            "{\"basis\": \"versine\", \"method\": \"l1\"} x",
            400,
            "malformed_json",
            None,
        ),
        case(
            "/api/design",
            d(json!({"basis": null})),
            422,
            "missing_field",
            Some("basis"),
        ),
        case(
            "/api/design",
            d(json!({"colour": "red"})),
            422,
            "unknown_field",
            Some("colour"),
        ),
        case(
            "/api/design",
            d(json!({"rho": "small"})),
            422,
            "invalid_type",
            Some("rho"),
        ),
        case(
            "/api/design",
            d(json!({"harmonics": 2.5})),
            422,
            "invalid_type",
            Some("harmonics"),
        ),
        case(
            "/api/design",
            d(json!({"method": "l3"})),
            422,
            "unknown_variant",
            Some("method"),
        ),
        case(
            "/api/design",
            d(json!({"modes": [3.79, "x"]})),
            422,
            "invalid_value",
            Some("modes"),
        ),
        // POST /api/design: the ranges of the shaping core.
        case(
            "/api/design",
            d(json!({"rho": -1.0})),
            422,
            "invalid_parameter",
            Some("rho"),
        ),
        case(
            "/api/design",
            d(json!({"rho": 2e9})),
            422,
            "invalid_parameter",
            Some("rho"),
        ),
        case(
            "/api/design",
            d(json!({"harmonics": 0})),
            422,
            "invalid_parameter",
            Some("harmonics"),
        ),
        case(
            "/api/design",
            d(json!({"harmonics": 61})),
            422,
            "invalid_parameter",
            Some("harmonics"),
        ),
        case(
            "/api/design",
            d(json!({"grid_points": 100})),
            422,
            "invalid_parameter",
            Some("grid_points"),
        ),
        case(
            "/api/design",
            d(json!({"move_time": 0.0})),
            422,
            "invalid_parameter",
            Some("move_time"),
        ),
        // Below the 1 ms floor the mathematics overflowed (a 500 non_finite_result before).
        case(
            "/api/design",
            json!({"basis": "versine", "method": "bang_bang", "move_time": 1e-246}),
            422,
            "invalid_parameter",
            Some("move_time"),
        ),
        case(
            "/api/design",
            d(json!({"move_time": 5e-324})),
            422,
            "invalid_parameter",
            Some("move_time"),
        ),
        case(
            "/api/design",
            d(json!({"move_time": 60.5})),
            422,
            "invalid_parameter",
            Some("move_time"),
        ),
        case(
            "/api/design",
            d(json!({"modes": []})),
            422,
            "invalid_parameter",
            Some("modes"),
        ),
        case(
            "/api/design",
            d(json!({"modes": [3.79, -15.3]})),
            422,
            "invalid_parameter",
            Some("modes[1]"),
        ),
        case(
            "/api/design",
            d(json!({"window": 0.6})),
            422,
            "invalid_parameter",
            Some("window"),
        ),
        case(
            "/api/design",
            d(json!({"window_points": 0})),
            422,
            "invalid_parameter",
            Some("window_points"),
        ),
        case(
            "/api/design",
            d(json!({"basis": "versine", "segments": 3})),
            422,
            "invalid_parameter",
            Some("segments"),
        ),
        case(
            "/api/design",
            d(json!({"displacement": []})),
            422,
            "invalid_parameter",
            Some("displacement"),
        ),
        case(
            "/api/design",
            d(json!({"sample_rate": 5.0})),
            422,
            "invalid_parameter",
            Some("sample_rate"),
        ),
        case(
            "/api/design",
            design_with("closed_form", json!({"max_scale": 2.0})),
            422,
            "invalid_parameter",
            Some("max_scale"),
        ),
        // POST /api/spectrum.
        case(
            "/api/spectrum",
            "{\"design\": 5}",
            422,
            "invalid_type",
            Some("design"),
        ),
        case(
            "/api/spectrum",
            json!({"design": d(json!({"rho": -1.0}))}),
            422,
            "invalid_parameter",
            Some("design.rho"),
        ),
        case(
            "/api/spectrum",
            json!({"design": d(json!({"wat": 1}))}),
            422,
            "unknown_field",
            Some("design.wat"),
        ),
        case(
            "/api/spectrum",
            json!({"design": design("l1"), "points": 3}),
            422,
            "invalid_parameter",
            Some("points"),
        ),
        case(
            "/api/spectrum",
            json!({"design": design("l1"), "omega_max": -1.0}),
            422,
            "invalid_parameter",
            Some("omega_max"),
        ),
        case(
            "/api/spectrum",
            json!({"profile": {"t": [0.0, 1.0], "a": [1.0]}}),
            422,
            "invalid_parameter",
            Some("profile.a"),
        ),
        case(
            "/api/spectrum",
            json!({"profile": {"t": [0.0, 0.0, 1.0], "a": [1.0, 1.0, 1.0]}}),
            422,
            "invalid_parameter",
            Some("profile.t[1]"),
        ),
        // POST /api/sensitivity.
        case(
            "/api/sensitivity",
            "{}",
            422,
            "missing_field",
            Some("design"),
        ),
        case(
            "/api/sensitivity",
            json!({"design": d(json!({"harmonics": 100}))}),
            422,
            "invalid_parameter",
            Some("design.harmonics"),
        ),
        case(
            "/api/sensitivity",
            json!({"design": design("zv"), "tolerance": -1.0}),
            422,
            "invalid_parameter",
            Some("tolerance"),
        ),
        case(
            "/api/sensitivity",
            json!({"design": design("zv"), "points": 1}),
            422,
            "invalid_parameter",
            Some("points"),
        ),
        case(
            "/api/sensitivity",
            json!({"design": design("zv"), "damping": [0.0, 2.0]}),
            422,
            "invalid_parameter",
            Some("damping[1]"),
        ),
        case(
            "/api/sensitivity",
            json!({"design": design("zv"), "ratio_min": 2.0}),
            422,
            "invalid_parameter",
            Some("ratio_max"),
        ),
        // POST /api/sweep.
        case("/api/sweep", "{}", 422, "missing_field", Some("design")),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "points": 501}),
            422,
            "invalid_parameter",
            Some("points"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "points": 0}),
            422,
            "invalid_parameter",
            Some("points"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "rho_min": 0.0}),
            422,
            "invalid_parameter",
            Some("rho_min"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "rho_min": 1.0, "rho_max": 0.5}),
            422,
            "invalid_parameter",
            Some("rho_max"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "methods": []}),
            422,
            "invalid_parameter",
            Some("methods"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "methods": ["l1", "l1"]}),
            422,
            "invalid_parameter",
            Some("methods[1]"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "methods": ["l1", "fast"]}),
            422,
            "unknown_variant",
            Some("methods[1]"),
        ),
        case(
            "/api/sweep",
            json!({"design": d(json!({"max_scale": 2.0})), "methods": ["l1", "closed_form"]}),
            422,
            "invalid_parameter",
            Some("design.max_scale"),
        ),
        case(
            "/api/sweep",
            json!({"design": d(json!({"harmonics": 0}))}),
            422,
            "invalid_parameter",
            Some("design.harmonics"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "target": {"kind": "max_gamma"}}),
            422,
            "missing_field",
            Some("target.value"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "target": {"kind": "fastest"}}),
            422,
            "unknown_variant",
            Some("target.kind"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "target": {"kind": "max_gamma", "value": -1.0}}),
            422,
            "invalid_parameter",
            Some("target.value"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "target": {"kind": "least_residual_vibration"}}),
            422,
            "invalid_parameter",
            Some("target"),
        ),
        // Sections a sweep without simulation does not use are still checked.
        case(
            "/api/sweep",
            json!({"design": design("l1"), "controller": {"sample_rate": 0.0}}),
            422,
            "invalid_parameter",
            Some("controller.sample_rate"),
        ),
        // A simulated sweep: what its simulations would refuse, before anything is designed.
        case(
            "/api/sweep",
            json!({"design": design("l1"), "simulate": true, "robot": {"p1": -1.0}}),
            422,
            "invalid_parameter",
            Some("robot.p1"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "simulate": true, "simulation": {"duration": 1.0}}),
            422,
            "invalid_parameter",
            Some("simulation.duration"),
        ),
        case(
            "/api/sweep",
            json!({"design": d(json!({"gear_ratio": 4.0})), "robot": {"gear_ratio": 5.0}, "simulate": true}),
            422,
            "invalid_parameter",
            Some("design.gear_ratio"),
        ),
        case(
            "/api/sweep",
            json!({"design": d(json!({"displacement": [1.2]})), "simulate": true}),
            422,
            "invalid_parameter",
            Some("design.displacement"),
        ),
        case(
            "/api/sweep",
            json!({"design": design("l1"), "extra": true}),
            422,
            "unknown_field",
            Some("extra"),
        ),
    ];
    cases
}

#[tokio::test]
async fn bad_inputs_get_the_documented_status_code_and_field() {
    let (app, _) = app();
    let mut failures = Vec::new();
    for c in bad_inputs() {
        let r = post_raw(&app, c.uri, c.body.clone()).await;
        let (code, field) = r.error();
        if r.status.as_u16() != c.status || code != c.code || field.as_deref() != c.field {
            failures.push(format!(
                "{} {}\n  expected {} {} {:?}\n  got      {} {} {:?}: {}",
                c.uri,
                c.body,
                c.status,
                c.code,
                c.field,
                r.status.as_u16(),
                code,
                field,
                r.json()["error"]["message"]
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[tokio::test]
async fn query_parameters_are_checked_too() {
    let (app, _) = app();
    let r = post(&app, "/api/design?format=xml", &design("l1")).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(
        r.error(),
        ("invalid_parameter".into(), Some("format".into()))
    );
    let r = post(&app, "/api/design?colour=red", &design("l1")).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(
        r.error(),
        ("unknown_parameter".into(), Some("colour".into()))
    );
}

#[tokio::test]
async fn a_body_over_one_mebibyte_is_413() {
    let (app, _) = app();
    // Valid JSON, just too long: a profile of 120 000 samples.
    let t: Vec<f64> = (0..120_000).map(|k| k as f64 * 1e-4).collect();
    let body = json!({ "profile": { "t": t, "a": t } }).to_string();
    assert!(body.len() > 1 << 20);
    for uri in [
        "/api/design",
        "/api/spectrum",
        "/api/sweep",
        "/api/sensitivity",
    ] {
        let r = post_raw(&app, uri, body.clone()).await;
        assert_eq!(r.status, StatusCode::PAYLOAD_TOO_LARGE, "{uri}");
        assert_eq!(r.error().0, "payload_too_large");
    }
}

#[tokio::test]
async fn a_non_json_content_type_is_415() {
    let (app, _) = app();
    let r = send(
        &app,
        axum::http::Request::post("/api/design")
            .header(header::CONTENT_TYPE, "application/x-www-form-urlencoded")
            .body(axum::body::Body::from(design("l1").to_string()))
            .unwrap(),
    )
    .await;
    assert_eq!(r.status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert_eq!(r.error().0, "unsupported_media_type");
    // No content type at all is refused too: it is what a cross-site beacon or no-cors
    // fetch of a Blob sends (issue 10, item 1).
    let r = send(
        &app,
        axum::http::Request::post("/api/design")
            .body(axum::body::Body::from(design("closed_form").to_string()))
            .unwrap(),
    )
    .await;
    assert_eq!(r.status, StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert_eq!(r.error().0, "unsupported_media_type");
}

#[tokio::test]
async fn unknown_routes_and_methods_use_the_envelope() {
    let (app, _) = app();
    let r = get(&app, "/api/nothing").await;
    assert_eq!(r.status, StatusCode::NOT_FOUND);
    assert_eq!(r.error().0, "not_found");
    let r = get(&app, "/api/design").await;
    assert_eq!(r.status, StatusCode::METHOD_NOT_ALLOWED);
    assert_eq!(r.error().0, "method_not_allowed");
    for id in ["nope", "12", "00000000-1", "zz-zz"] {
        let r = get(&app, &format!("/api/jobs/{id}")).await;
        assert_eq!(r.status, StatusCode::NOT_FOUND, "{id}");
        assert_eq!(r.error().0, "job_not_found", "{id}");
    }
}

#[tokio::test]
async fn a_panicking_handler_is_a_500_and_the_server_keeps_serving() {
    async fn boom() -> &'static str {
        panic!("deliberate test panic")
    }
    let state = AppState::default();
    let app: Router = with_layers(
        Router::new()
            .route("/boom", route_get(boom))
            .route("/fine", route_get(|| async { "fine" })),
        &state,
    )
    .with_state(state);
    for _ in 0..3 {
        let r = get(&app, "/boom").await;
        assert_eq!(r.status, StatusCode::INTERNAL_SERVER_ERROR);
        let (code, field) = r.error();
        assert_eq!(code, "panic");
        assert_eq!(field, None);
        // The panic message stays in the log.
        assert!(!r.text().contains("deliberate"));
        let r = get(&app, "/fine").await;
        assert_eq!(r.status, StatusCode::OK);
        assert_eq!(r.text(), "fine");
    }
}
