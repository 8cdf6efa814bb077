//! The OpenAPI document lists every route, and its schemas validate real responses.

use std::collections::BTreeSet;
use std::time::Duration;

use axum::http::StatusCode;
use serde_json::{Value, json};

use crate::server::common::*;

/// Every route of the router, as (method, OpenAPI path).
const ROUTES: [(&str, &str); 18] = [
    ("post", "/api/design"),
    ("post", "/api/spectrum"),
    ("post", "/api/sensitivity"),
    ("post", "/api/simulate"),
    ("post", "/api/identify"),
    ("post", "/api/score"),
    ("post", "/api/sweep"),
    ("get", "/api/jobs/{id}"),
    ("delete", "/api/jobs/{id}"),
    ("get", "/api/jobs/{id}/events"),
    ("get", "/api/jobs/{id}/result"),
    ("get", "/api/modes"),
    ("get", "/api/defaults"),
    ("get", "/api/openapi.json"),
    ("get", "/healthz"),
    ("get", "/"),
    ("get", "/static/{path}"),
    ("get", "/docs/{name}"),
];

struct Schemas {
    doc: Value,
}

impl Schemas {
    async fn load(app: &axum::Router) -> Self {
        let r = get(app, "/api/openapi.json").await;
        assert_eq!(r.status, StatusCode::OK);
        Schemas { doc: r.json() }
    }

    /// Validate `instance` against components.schemas.`name`.
    fn check(&self, name: &str, instance: &Value) {
        assert!(
            self.doc["components"]["schemas"].get(name).is_some(),
            "no schema {name}"
        );
        let schema = json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "$ref": format!("#/components/schemas/{name}"),
            "components": self.doc["components"],
        });
        let v = jsonschema::validator_for(&schema).unwrap_or_else(|e| panic!("schema {name}: {e}"));
        let errors: Vec<String> = v
            .iter_errors(instance)
            .take(5)
            .map(|e| format!("{} at {}", e, e.instance_path()))
            .collect();
        assert!(errors.is_empty(), "{name}: {}", errors.join("; "));
    }

    fn rejects(&self, name: &str, instance: &Value) {
        let schema = json!({
            "$ref": format!("#/components/schemas/{name}"),
            "components": self.doc["components"],
        });
        let v = jsonschema::validator_for(&schema).unwrap();
        assert!(!v.is_valid(instance), "{name} accepted {instance}");
    }
}

#[tokio::test]
async fn the_document_lists_every_route_and_nothing_else() {
    let (app, _) = app();
    let doc = Schemas::load(&app).await.doc;
    assert_eq!(doc["openapi"], "3.1.0");
    let paths = doc["paths"].as_object().unwrap();
    let want: BTreeSet<&str> = ROUTES.iter().map(|r| r.1).collect();
    let have: BTreeSet<&str> = paths.keys().map(String::as_str).collect();
    assert_eq!(want, have);
    for (method, path) in ROUTES {
        assert!(
            paths[path].get(method).is_some(),
            "{method} {path} undocumented"
        );
        // And the router really serves it (neither "no route" nor "method not allowed").
        let uri = path
            .replace("{id}", "00000000-1")
            .replace("{path}", "js/main.js")
            .replace("{name}", "api.md");
        let req = axum::http::Request::builder()
            .method(method.to_uppercase().as_str())
            .uri(&uri)
            .header("content-type", "application/json")
            .body(axum::body::Body::from(if method == "post" {
                "{}"
            } else {
                ""
            }))
            .unwrap();
        let r = send(&app, req).await;
        let code = serde_json::from_slice::<Value>(&r.body)
            .ok()
            .and_then(|v| v["error"]["code"].as_str().map(str::to_string));
        assert!(
            !matches!(code.as_deref(), Some("not_found" | "method_not_allowed")),
            "{method} {uri}: {}",
            r.status
        );
    }
    // Every $ref resolves.
    let text = doc.to_string();
    for part in text.split("\"#/components/schemas/").skip(1) {
        let name = &part[..part.find('"').unwrap()];
        assert!(
            doc["components"]["schemas"].get(name).is_some(),
            "dangling $ref {name}"
        );
    }
    // Every operation documents its responses.
    for (path, item) in paths {
        for (method, op) in item.as_object().unwrap() {
            if method != "parameters" {
                assert!(
                    op["responses"].as_object().is_some_and(|r| !r.is_empty()),
                    "{method} {path}"
                );
            }
        }
    }
}

#[tokio::test]
async fn the_schemas_validate_real_responses() {
    let (app, _) = app();
    let s = Schemas::load(&app).await;

    // Requests: the benchmark and a full request validate; unknown fields do not.
    let defaults = get(&app, "/api/defaults").await.json();
    s.check("Defaults", &defaults);
    s.check("DesignRequest", &defaults["design"]);
    s.check("RobotParams", &defaults["robot"]);
    s.check("ControllerParams", &defaults["controller"]);
    s.check("SimulationParams", &defaults["simulation"]);
    s.rejects(
        "DesignRequest",
        &json!({ "basis": "versine", "method": "l1", "colour": 1 }),
    );
    s.rejects("DesignRequest", &json!({ "method": "l1" }));
    s.check(
        "SweepRequest",
        &json!({ "design": design("l1"), "points": 10, "target": { "kind": "max_gamma", "value": 2.0 } }),
    );
    s.rejects(
        "SweepRequest",
        &json!({ "design": design("l1"), "points": 501 }),
    );

    // Synchronous results.
    for body in [
        design("l1"),
        design("closed_form"),
        json!({ "basis": "versine", "method": "l1", "segments": 4 }),
        json!({ "basis": "ramped_sinusoid", "method": "zv", "move_time": 3.0 }),
        design("bang_bang"),
    ] {
        let r = post(&app, "/api/design", &body).await;
        assert_eq!(r.status, StatusCode::OK, "{}", r.text());
        s.check("DesignResult", &r.json());
    }
    // The page's one request per slider step, and its lean answer (no trajectory, the
    // spectrum and the sensitivity inside).
    let mut lean = design("l1");
    lean["output"] = json!({ "profile_points": 801, "trajectory": false, "spectrum": { "points": 601 }, "sensitivity": {} });
    s.check("DesignRouteRequest", &lean);
    let r = post(&app, "/api/design", &lean).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    assert!(
        v.get("trajectory").is_none() && v["spectrum"].is_object() && v["sensitivity"].is_object()
    );
    s.check("DesignResult", &v);
    for bad in [
        json!({ "profile_points": 1 }),
        json!({ "profile_points": 20002 }),
        json!({ "colour": 1 }),
        json!({ "spectrum": { "points": 8 } }),
        json!({ "sensitivity": { "design": design("l1") } }),
    ] {
        let mut body = design("l1");
        body["output"] = bad;
        s.rejects("DesignRouteRequest", &body);
    }
    s.rejects("DesignRequest", &lean);
    let r = post(&app, "/api/spectrum", &json!({ "design": design("l1") })).await;
    s.check("Spectrum", &r.json());
    let r = post(&app, "/api/sensitivity", &json!({ "design": design("l1") })).await;
    s.check("Sensitivity", &r.json());
    s.check("LinkModes", &get(&app, "/api/modes?theta2=1").await.json());
    s.check("ModeTable", &get(&app, "/api/modes").await.json());
    // Identification and scoring (SPEC §7) on a 5 Hz free decay.
    let t: Vec<f64> = (0..2000).map(|k| f64::from(k) / 200.0).collect();
    let a: Vec<f64> = t
        .iter()
        .map(|&x| (-0.3 * x).exp() * (31.4 * x).cos())
        .collect();
    let id = json!({ "t": t, "a": [a], "free_decay": { "start": 0 } });
    s.check("IdentifyRequest", &id);
    let r = post(&app, "/api/identify", &id).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    s.check("IdentifyResult", &r.json());
    let score = json!({ "identify": id, "design": design("l1"), "methods": ["l1", "mzv"] });
    s.check("ScoreRequest", &score);
    let r = post(&app, "/api/score", &score).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    s.check("ScoreResult", &r.json());
    s.check("Health", &get(&app, "/healthz").await.json());

    // Errors.
    for r in [
        post_raw(&app, "/api/design", "{").await,
        post(&app, "/api/design", &json!({ "basis": "versine" })).await,
        post(
            &app,
            "/api/design",
            &json!({ "basis": "versine", "method": "l1", "rho": -1 }),
        )
        .await,
        get(&app, "/api/jobs/nope").await,
        get(&app, "/api/nothing").await,
    ] {
        s.check("Error", &r.json());
    }

    // Jobs: the 202, a finished sweep and simulation with their results.
    let r = post(
        &app,
        "/api/sweep",
        &json!({
            "design": { "basis": "ramped_sinusoid", "method": "l1", "move_time": 3.0 },
            "points": 4, "methods": ["l1", "zv"], "simulate": true,
            "target": { "kind": "least_residual_vibration" }
        }),
    )
    .await;
    assert_eq!(r.status, StatusCode::ACCEPTED, "{}", r.text());
    s.check("Job", &r.json());
    let id = r.json()["id"].as_str().unwrap().to_string();
    let done = wait_job(&app, &id, Duration::from_secs(120))
        .await
        .pop()
        .unwrap();
    assert_eq!(done["status"], "done", "{done}");
    s.check("Job", &done);
    s.check("SweepResult", &done["result"]);
    s.check(
        "SweepResult",
        &get(&app, &format!("/api/jobs/{id}/result")).await.json(),
    );

    let id = start_job(&app, "/api/simulate", &json!({ "design": design("l1") })).await;
    let done = wait_job(&app, &id, Duration::from_secs(60))
        .await
        .pop()
        .unwrap();
    s.check("Job", &done);
    s.check("SimulationResult", &done["result"]);
    s.rejects("SweepResult", &done["result"]);

    // Bad input is a 422 at submit; what fails a job is the simulation itself, here gains
    // the 2 kHz loop cannot hold.
    let id = start_job(
        &app,
        "/api/simulate",
        &json!({ "design": design("l1"), "controller": {
            "kp": [1e8, 1e8], "kv": [1e4, 1e4],
            "quantization": false, "velocity": "exact", "dac": false, "saturation": false
        } }),
    )
    .await;
    let failed = wait_job(&app, &id, Duration::from_secs(60))
        .await
        .pop()
        .unwrap();
    assert_eq!(failed["status"], "failed", "{failed}");
    assert_eq!(failed["error"]["code"], "diverged", "{failed}");
    s.check("Job", &failed);
}

/// Issue 10, item 9: the document states the limits a fuzzer's generated requests need.
#[tokio::test]
async fn the_document_states_the_limits_of_spectrum_sweep_and_modes() {
    let (app, _) = app();
    let s = Schemas::load(&app).await;
    // Spectrum: exactly one of design and profile.
    s.rejects("SpectrumRequest", &json!({}));
    s.rejects(
        "SpectrumRequest",
        &json!({"design": design("zv"), "profile": {"t": [0, 1], "a": [0, 0]}}),
    );
    s.check(
        "SpectrumRequest",
        &json!({"profile": {"t": [0, 1], "a": [0, 0]}}),
    );
    s.rejects("SpectrumRequest", &json!({"profile": {"t": [0], "a": [0]}}));
    s.rejects(
        "SpectrumRequest",
        &json!({"design": design("zv"), "omega_max": 0}),
    );
    // Modes > 0, ρ_min > 0, segments even, the window's bounds.
    s.rejects(
        "DesignRequest",
        &json!({"basis": "versine", "method": "l1", "modes": [0]}),
    );
    s.rejects(
        "DesignRequest",
        &json!({"basis": "versine", "method": "l1", "segments": 3}),
    );
    s.rejects(
        "DesignRequest",
        &json!({"basis": "versine", "method": "l1", "window": 0.6}),
    );
    s.rejects(
        "SweepRequest",
        &json!({"design": design("l1"), "rho_min": 0}),
    );
    s.check(
        "SweepRequest",
        &json!({"design": design("l1"), "rho_min": 1e-3}),
    );
    let doc = &s.doc;
    let params = doc["paths"]["/api/modes"]["get"]["parameters"]
        .as_array()
        .unwrap();
    let points = params.iter().find(|p| p["name"] == "points").unwrap();
    assert_eq!(points["schema"]["maximum"], 1000);
    // The SSE data is a Job.
    let events = &doc["paths"]["/api/jobs/{id}/events"]["get"]["responses"]["200"]["content"]["text/event-stream"];
    assert_eq!(events["x-event-data"]["$ref"], "#/components/schemas/Job");
    // An unknown job is a 404 before its query is read.
    let r = get(&app, "/api/jobs/0/result?format=null").await;
    assert_eq!(r.status, StatusCode::NOT_FOUND, "{}", r.text());
}
