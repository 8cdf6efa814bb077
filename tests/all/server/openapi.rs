//! The OpenAPI document: its routes are the router's, every operation is exercised, and every
//! real answer (status, media type, body) is one the document states for that operation.

use std::cell::RefCell;
use std::collections::{BTreeSet, HashMap};
use std::rc::Rc;
use std::time::Duration;

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use serde_json::{Value, json};

use crate::server::common::*;

struct Doc {
    doc: Value,
    /// Each schema's validator by the schema's text: compiling one resolves the whole
    /// document's components, the same work for every answer checked against that schema.
    validators: RefCell<HashMap<String, Rc<jsonschema::Validator>>>,
}

impl Doc {
    async fn load(app: &axum::Router) -> Self {
        let r = get(app, "/api/openapi.json").await;
        assert_eq!(r.status, StatusCode::OK);
        Doc {
            doc: r.json(),
            validators: RefCell::default(),
        }
    }

    /// Every operation of the document, as (method, path template).
    fn operations(&self) -> BTreeSet<(String, String)> {
        let mut out = BTreeSet::new();
        for (path, item) in self.doc["paths"].as_object().unwrap() {
            for method in item.as_object().unwrap().keys() {
                if ["get", "post", "put", "delete", "patch"].contains(&method.as_str()) {
                    out.insert((method.clone(), path.clone()));
                }
            }
        }
        out
    }

    fn validator(&self, schema: &Value) -> Rc<jsonschema::Validator> {
        let key = schema.to_string();
        if let Some(v) = self.validators.borrow().get(&key) {
            return Rc::clone(v);
        }
        let root = json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "allOf": [schema],
            "components": self.doc["components"],
        });
        let v = Rc::new(
            jsonschema::validator_for(&root).unwrap_or_else(|e| panic!("schema {schema}: {e}")),
        );
        self.validators.borrow_mut().insert(key, Rc::clone(&v));
        v
    }

    fn errors(&self, schema: &Value, instance: &Value) -> Vec<String> {
        self.validator(schema)
            .iter_errors(instance)
            .take(5)
            .map(|e| format!("{e} at {}", e.instance_path()))
            .collect()
    }

    /// Validate `instance` against components.schemas.`name`.
    fn check(&self, name: &str, instance: &Value) {
        assert!(
            self.doc["components"]["schemas"].get(name).is_some(),
            "no schema {name}"
        );
        let errors = self.errors(
            &json!({ "$ref": format!("#/components/schemas/{name}") }),
            instance,
        );
        assert!(errors.is_empty(), "{name}: {}", errors.join("; "));
    }

    fn rejects(&self, name: &str, instance: &Value) {
        let v = self.validator(&json!({ "$ref": format!("#/components/schemas/{name}") }));
        assert!(!v.is_valid(instance), "{name} accepted {instance}");
    }

    /// The answer `r` to `method path` is one the document states: its status is listed,
    /// its media type is one of that response's, and a JSON body is valid against that
    /// media type's schema. Returns the operation, for the caller's own checks.
    fn answer(&self, method: &str, path: &str, r: &Resp) -> Value {
        let op = &self.doc["paths"][path][method];
        assert!(op.is_object(), "{method} {path} is not documented");
        let status = r.status.as_str();
        let response = &op["responses"][status];
        assert!(
            response.is_object(),
            "{method} {path}: status {status} not documented ({})",
            String::from_utf8_lossy(&r.body[..r.body.len().min(300)])
        );
        if let Some(content) = response["content"].as_object() {
            let media = r
                .header(header::CONTENT_TYPE)
                .and_then(|c| c.split(';').next())
                .unwrap_or("")
                .trim()
                .to_string();
            let entry = content.get(&media).unwrap_or_else(|| {
                panic!("{method} {path} {status}: media type {media:?} not documented")
            });
            if media == "application/json" {
                let errors = self.errors(&entry["schema"], &r.json());
                assert!(
                    errors.is_empty(),
                    "{method} {path} {status}: {}",
                    errors.join("; ")
                );
            } else {
                assert!(
                    std::str::from_utf8(&r.body).is_ok(),
                    "{method} {path}: not text"
                );
            }
        }
        op.clone()
    }
}

/// A request of `method` to `uri` with a JSON body (for a POST).
async fn call(app: &axum::Router, method: &str, uri: &str, body: Option<&Value>) -> Resp {
    let req = Request::builder()
        .method(method.to_uppercase().as_str())
        .uri(uri)
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.map_or_else(Body::empty, |b| Body::from(b.to_string())))
        .unwrap();
    send(app, req).await
}

#[tokio::test]
async fn the_router_serves_exactly_the_documented_routes() {
    let (app, _) = app();
    let d = Doc::load(&app).await;
    assert_eq!(d.doc["openapi"], "3.1.0");
    let ops = d.operations();
    assert!(ops.len() >= 18, "{ops:?}");
    for (method, path) in &ops {
        // The router serves it: neither "no route" nor "method not allowed".
        let uri = path
            .replace("{id}", "00000000-1")
            .replace("{path}", "js/main.js")
            .replace("{name}", "api.md");
        let body = (method == "post").then(|| json!({}));
        let r = call(&app, method, &uri, body.as_ref()).await;
        let code = serde_json::from_slice::<Value>(&r.body)
            .ok()
            .and_then(|v| v["error"]["code"].as_str().map(str::to_string));
        assert!(
            !matches!(code.as_deref(), Some("not_found" | "method_not_allowed")),
            "{method} {uri}: {}",
            r.status
        );
        // Every operation states its responses, a summary and an id.
        let op = &d.doc["paths"][path][method];
        assert!(op["responses"].as_object().is_some_and(|r| !r.is_empty()));
        assert!(op["summary"].is_string(), "{method} {path}: no summary");
        assert!(op["operationId"].is_string(), "{method} {path}");
    }
    // And a method the document does not list is not served.
    let r = call(&app, "put", "/api/design", Some(&json!({}))).await;
    assert_eq!(r.status, StatusCode::METHOD_NOT_ALLOWED);
    // Every $ref resolves.
    let text = d.doc.to_string();
    for part in text.split("\"#/components/schemas/").skip(1) {
        let name = &part[..part.find('"').unwrap()];
        assert!(
            d.doc["components"]["schemas"].get(name).is_some(),
            "dangling $ref {name}"
        );
    }
}

/// Every operation of the document, called for real (with a good request, and with a bad
/// one where it takes input): each answer must be one the document states. An operation
/// the document gains without a case here fails the test.
#[tokio::test]
async fn every_operation_answers_as_documented() {
    let (app, _) = app();
    let d = Doc::load(&app).await;
    let mut covered: BTreeSet<(String, String)> = BTreeSet::new();
    let mut hit = |method: &str, path: &str, r: &Resp| {
        d.answer(method, path, r);
        covered.insert((method.to_string(), path.to_string()));
    };

    // Synchronous computations, JSON and CSV, and their errors.
    for body in [
        design("l1"),
        design("closed_form"),
        json!({ "basis": "versine", "method": "l1", "segments": 4 }),
        json!({ "basis": "ramped_sinusoid", "method": "zv", "move_time": 3.0 }),
        design("bang_bang"),
        json!({ "basis": "versine" }),
        json!({ "basis": "versine", "method": "l1", "rho": -1 }),
    ] {
        let r = post(&app, "/api/design", &body).await;
        hit("post", "/api/design", &r);
    }
    hit(
        "post",
        "/api/design",
        &post(&app, "/api/design?format=csv", &design("zv")).await,
    );
    hit(
        "post",
        "/api/design",
        &post_raw(&app, "/api/design", "{").await,
    );
    // Each route's `output`: a selection the schema takes, and one it refuses.
    let series =
        json!({ "design": design("l1"), "output": { "series": ["omega", "magnitude_db"] } });
    d.check("SpectrumRequest", &series);
    d.rejects(
        "SpectrumRequest",
        &json!({ "design": design("l1"), "output": { "series": ["phase"] } }),
    );
    d.check(
        "SensitivityRequest",
        &json!({ "design": design("l1"), "output": { "series": ["amplitude"] } }),
    );
    d.rejects(
        "SensitivityRequest",
        &json!({ "design": design("l1"), "output": { "series": ["omega"] } }),
    );
    for body in [
        json!({ "design": design("l1") }),
        json!({ "profile": { "t": [0, 1, 2], "a": [1, -1, 0] } }),
        json!({}),
        series,
        json!({ "design": design("l1"), "output": { "series": ["omega", "omega"] } }),
    ] {
        hit(
            "post",
            "/api/spectrum",
            &post(&app, "/api/spectrum", &body).await,
        );
    }
    for body in [
        json!({ "design": design("l1") }),
        json!({ "design": design("l1"), "points": 1 }),
        json!({ "design": design("l1"), "output": { "series": ["amplitude"] } }),
        json!({ "design": design("l1"), "output": { "series": ["omega"] } }),
    ] {
        hit(
            "post",
            "/api/sensitivity",
            &post(&app, "/api/sensitivity", &body).await,
        );
    }
    for uri in [
        "/api/modes?theta2=1",
        "/api/modes",
        "/api/modes?points=1",
        "/api/modes?format=csv",
    ] {
        hit("get", "/api/modes", &get(&app, uri).await);
    }
    // The page's one request per slider step, and its lean answer (no trajectory, the
    // spectrum and the sensitivity inside).
    let mut lean = design("l1");
    lean["output"] = json!({ "profile_points": 801, "trajectory": false, "spectrum": { "points": 601 }, "sensitivity": {} });
    d.check("DesignRouteRequest", &lean);
    let r = post(&app, "/api/design", &lean).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    assert!(
        v.get("trajectory").is_none() && v["spectrum"].is_object() && v["sensitivity"].is_object()
    );
    hit("post", "/api/design", &r);
    for bad in [
        json!({ "profile_points": 1 }),
        json!({ "profile_points": 20002 }),
        json!({ "colour": 1 }),
        json!({ "spectrum": { "points": 8 } }),
        json!({ "sensitivity": { "design": design("l1") } }),
    ] {
        let mut body = design("l1");
        body["output"] = bad;
        d.rejects("DesignRouteRequest", &body);
        let r = post(&app, "/api/design", &body).await;
        assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        hit("post", "/api/design", &r);
    }
    d.rejects("DesignRequest", &lean);
    // Identification and scoring (docs/method.md §7) on a 5 Hz free decay.
    let t: Vec<f64> = (0..2000).map(|k| f64::from(k) / 200.0).collect();
    let a: Vec<f64> = t
        .iter()
        .map(|&x| (-0.3 * x).exp() * (31.4 * x).cos())
        .collect();
    let id = json!({ "t": t, "a": [a], "free_decay": { "start": 0 } });
    d.check("IdentifyRequest", &id);
    let r = post(&app, "/api/identify", &id).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    hit("post", "/api/identify", &r);
    hit(
        "post",
        "/api/identify",
        &post(&app, "/api/identify", &json!({ "t": [0, 1] })).await,
    );
    let score = json!({ "identify": id, "design": design("l1"), "methods": ["l1", "mzv"] });
    d.check("ScoreRequest", &score);
    let r = post(&app, "/api/score", &score).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    hit("post", "/api/score", &r);
    // Shaper calibration on a resonance CSV (docs/calibrate.md); the custom row's null
    // frequency too.
    let calibrate = json!({ "psd_csv": std::fs::read_to_string(format!(
        "{}/tests/data/klipper_synthetic/resonances_x_single_45hz.csv",
        cmdshape_tests::ROOT
    ))
    .unwrap() });
    d.check("CalibrateRequest", &calibrate);
    let r = post(&app, "/api/calibrate", &calibrate).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    hit("post", "/api/calibrate", &r);
    hit(
        "post",
        "/api/calibrate",
        &post(&app, "/api/calibrate", &json!({ "scv": -1 })).await,
    );

    // Reference and pages.
    for (path, uri) in [
        ("/api/defaults", "/api/defaults"),
        ("/api/openapi.json", "/api/openapi.json"),
        ("/healthz", "/healthz"),
        ("/", "/"),
        ("/static/{path}", "/static/js/main.js"),
        ("/static/{path}", "/static/nothing.js"),
        ("/docs/{name}", "/docs/api.md"),
        ("/docs/{name}", "/docs/nothing.md"),
    ] {
        hit("get", path, &get(&app, uri).await);
    }

    // Jobs: a sweep, a robot simulation, a modal one and a failing one, each through every
    // job URL; an unknown job too.
    let sweep = json!({
        "design": { "basis": "ramped_sinusoid", "method": "l1", "move_time": 3.0 },
        "points": 4, "methods": ["l1", "zv"], "simulate": true,
        "target": { "kind": "least_residual_vibration" }
    });
    let modal = json!({
        "design": design("zv"),
        "plant": { "kind": "modal", "modes": [15.3], "damping": [0.02] }
    });
    // Lean simulations: some series at some points (the others absent from the answer).
    let mut lean_robot = json!({ "design": design("zv"),
        "output": { "series": ["t", "link_angle"], "points": 101 } });
    d.check("SimulationRequest", &lean_robot);
    let mut lean_modal = modal.clone();
    lean_modal["output"] = json!({ "series": ["acceleration"], "points": 2 });
    d.check("ModalSimulationRequest", &lean_modal);
    for bad in [json!({ "points": 1 }), json!({ "series": ["x"] })] {
        lean_robot["output"] = bad.clone();
        d.rejects("SimulationRequest", &lean_robot);
        let r = post(&app, "/api/simulate", &lean_robot).await;
        assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
        hit("post", "/api/simulate", &r);
    }
    lean_robot["output"] = json!({ "series": ["t", "link_angle"], "points": 101 });
    let failing = json!({ "design": design("l1"), "controller": {
        "kp": [1e8, 1e8], "kv": [1e4, 1e4],
        "quantization": false, "velocity": "exact", "dac": false, "saturation": false
    } });
    // The robot plant named: the body's schema lists `plant` as the server accepts it.
    let robot = json!({ "design": design("l1"), "plant": { "kind": "robot" } });
    let simulate_body = d.doc["paths"]["/api/simulate"]["post"]["requestBody"]["content"]
        ["application/json"]["schema"]
        .clone();
    for ok in [&robot, &modal, &json!({ "design": design("l1") })] {
        let errors = d.errors(&simulate_body, ok);
        assert!(errors.is_empty(), "{ok}: {}", errors.join("; "));
    }
    for bad in [
        json!({ "design": design("l1"), "plant": { "kind": "robot", "p1": 1 } }),
        json!({ "design": design("l1"), "plant": { "kind": "pendulum" } }),
    ] {
        assert!(!d.errors(&simulate_body, &bad).is_empty(), "accepted {bad}");
    }
    let robustness = json!({
        "designs": [design("zv")],
        "uncertainty": { "k5": { "distribution": "normal", "spread": 0.1 } },
        "simulation": { "duration": 3.0 },
        "samples": 2,
        "per_sample": true
    });
    hit(
        "post",
        "/api/robustness",
        &post(
            &app,
            "/api/robustness",
            &json!({ "designs": [], "uncertainty": {} }),
        )
        .await,
    );
    let optimize = json!({ "max_iterations": 1, "simulation": { "duration": 3.0 } });
    hit(
        "post",
        "/api/optimize",
        &post(&app, "/api/optimize", &json!({ "max_iterations": 0 })).await,
    );
    let mut ids = Vec::new();
    for (path, body) in [
        ("/api/sweep", &sweep),
        ("/api/simulate", &robot),
        ("/api/simulate", &modal),
        ("/api/simulate", &lean_robot),
        ("/api/simulate", &lean_modal),
        ("/api/simulate", &failing),
        ("/api/robustness", &robustness),
        ("/api/optimize", &optimize),
    ] {
        let r = post(&app, path, body).await;
        assert_eq!(r.status, StatusCode::ACCEPTED, "{path}: {}", r.text());
        hit("post", path, &r);
        ids.push(r.json()["id"].as_str().unwrap().to_string());
    }
    hit(
        "post",
        "/api/sweep",
        &post(
            &app,
            "/api/sweep",
            &json!({ "design": design("l1"), "points": 501 }),
        )
        .await,
    );
    hit(
        "post",
        "/api/simulate",
        &post(
            &app,
            "/api/simulate",
            &json!({ "plant": { "kind": "pendulum" } }),
        )
        .await,
    );
    let mut statuses = Vec::new();
    for id in &ids {
        let done = wait_job(&app, id, Duration::from_secs(120)).await;
        statuses.push(done.last().unwrap()["status"].clone());
        for uri in [format!("/api/jobs/{id}"), format!("/api/jobs/{id}/result")] {
            let path = uri.replace(id.as_str(), "{id}");
            hit("get", &path, &get(&app, &uri).await);
        }
        hit(
            "get",
            "/api/jobs/{id}/result",
            &get(&app, &format!("/api/jobs/{id}/result?format=csv")).await,
        );
        // The stream of a finished job: its one event's data is a Job.
        let r = get(&app, &format!("/api/jobs/{id}/events")).await;
        hit("get", "/api/jobs/{id}/events", &r);
        let data: Vec<Value> = r
            .text()
            .lines()
            .filter_map(|l| l.strip_prefix("data:"))
            .map(|l| serde_json::from_str(l.trim()).unwrap())
            .collect();
        assert!(!data.is_empty(), "{}", r.text());
        for job in &data {
            d.check("Job", job);
        }
        hit(
            "delete",
            "/api/jobs/{id}",
            &delete(&app, &format!("/api/jobs/{id}")).await,
        );
    }
    assert_eq!(
        statuses,
        [
            "done", "done", "done", "done", "done", "failed", "done", "done"
        ]
    );
    // The lean answers were validated above without the series they leave out.
    let lean = get(&app, &format!("/api/jobs/{}/result", ids[3]))
        .await
        .json();
    let kept: Vec<&String> = lean["series"].as_object().unwrap().keys().collect();
    assert_eq!(kept, ["link_angle", "t"]);
    assert_eq!(lean["series"]["t"].as_array().unwrap().len(), 101);
    for uri in [
        "/api/jobs/nope",
        "/api/jobs/nope/result",
        "/api/jobs/nope/events",
    ] {
        hit("get", &uri.replace("nope", "{id}"), &get(&app, uri).await);
    }
    hit(
        "delete",
        "/api/jobs/{id}",
        &delete(&app, "/api/jobs/nope").await,
    );

    // the live channel's upgrade: its 101 and messages are tests/all/server/live.rs's
    hit("get", "/api/live", &get(&app, "/api/live").await);

    assert_eq!(covered, d.operations(), "operations without a case here");
}

#[tokio::test]
async fn the_request_schemas_hold_the_defaults_and_refuse_what_the_server_refuses() {
    let (app, _) = app();
    let d = Doc::load(&app).await;
    let defaults = get(&app, "/api/defaults").await.json();
    d.check("Defaults", &defaults);
    d.check("DesignRequest", &defaults["design"]);
    d.check("RobotParams", &defaults["robot"]);
    d.check("ControllerParams", &defaults["controller"]);
    d.check("SimulationParams", &defaults["simulation"]);
    d.rejects(
        "DesignRequest",
        &json!({ "basis": "versine", "method": "l1", "colour": 1 }),
    );
    d.rejects("DesignRequest", &json!({ "method": "l1" }));
    // grid_points ≥ 8 × harmonics, but for a comparator (no harmonics to resolve).
    for (method, harmonics, grid_points, ok) in [
        ("l1", 20, 159, false),
        ("l1", 20, 160, true),
        ("closed_form", 60, 479, false),
        ("given", 20, 100, false),
        ("zv", 20, 8, true),
        ("zv", 19, 8, true),
        ("bang_bang", 60, 8, true),
        ("polynomial", 60, 100, true),
    ] {
        let mut r = json!({ "basis": "ramped_sinusoid", "method": method,
            "harmonics": harmonics, "grid_points": grid_points });
        if method == "given" {
            r["coefficients"] = json!(vec![1.0; harmonics]);
        }
        let answer = post(&app, "/api/design", &r).await;
        assert_eq!(
            answer.status == StatusCode::OK,
            ok,
            "{r}: {}",
            answer.text()
        );
        if !ok {
            assert_eq!(answer.error().1.as_deref(), Some("grid_points"), "{r}");
            d.rejects("DesignRequest", &r);
        } else if method == "l1" || harmonics < 20 {
            d.check("DesignRequest", &r);
        } else {
            // Stricter than the server for a comparator (docs/api.md): schemathesis could
            // not generate for the design routes with comparators outside the steps.
            d.rejects("DesignRequest", &r);
        }
    }
    d.check(
        "SweepRequest",
        &json!({ "design": design("l1"), "points": 10, "target": { "kind": "max_gamma", "value": 2.0 } }),
    );
    d.rejects(
        "SweepRequest",
        &json!({ "design": design("l1"), "points": 501 }),
    );
    // Each default the document states is the one the server applies: the benchmark
    // request as /api/defaults returns it has every design default.
    let props = &d.doc["components"]["schemas"]["DesignRequest"]["properties"];
    for (name, schema) in props.as_object().unwrap() {
        if let Some(default) = schema.get("default") {
            assert_eq!(
                default.as_f64(),
                defaults["design"][name].as_f64(),
                "design.{name}"
            );
        }
    }
}

/// Rules between fields the schema states exactly where the server holds them: a slow
/// controller's accelerometer bandwidth (the default 20 Hz needs 44.4 Hz), given
/// coefficients that move (not all zero; a negative sum is the same command negated), and a
/// sweep over `given` with its coefficients (null is none); times and bins that repeat, a
/// PSD of no power and a trajectory of no samples.
#[tokio::test]
async fn the_schema_and_the_server_agree_on_rules_between_fields() {
    let (app, _) = app();
    let d = Doc::load(&app).await;
    let slow = |simulation: Value| {
        let mut r = json!({ "design": design("closed_form"),
            "controller": { "sample_rate": 10.0, "filter_cutoff_hz": 4.0 } });
        if !simulation.is_null() {
            r["simulation"] = simulation;
        }
        r
    };
    let given = |c: f64| json!({ "basis": "ramped_sinusoid", "method": "given", "coefficients": vec![c; 20] });
    // The design's own method is l1 where its coefficients are null (as its branch allows).
    let sweep = |coefficients: Value| {
        let method = if coefficients.is_null() {
            "l1"
        } else {
            "given"
        };
        json!({ "design": { "basis": "ramped_sinusoid", "method": method,
        "coefficients": coefficients }, "methods": ["given"], "points": 3 })
    };
    for (uri, schema, body, ok) in [
        (
            "/api/simulate",
            "SimulationRequest",
            slow(Value::Null),
            false,
        ),
        ("/api/simulate", "SimulationRequest", slow(json!({})), false),
        (
            "/api/simulate",
            "SimulationRequest",
            slow(json!({ "accelerometer_bandwidth_hz": 4.6 })),
            false,
        ),
        (
            "/api/simulate",
            "SimulationRequest",
            slow(json!({ "accelerometer_bandwidth_hz": 4.5 })),
            true,
        ),
        (
            "/api/simulate",
            "SimulationRequest",
            slow(json!({ "accelerometer_bandwidth_hz": null })),
            true,
        ),
        ("/api/design", "DesignRequest", given(0.0), false),
        ("/api/design", "DesignRequest", given(-1.0), true),
        ("/api/sweep", "SweepRequest", sweep(Value::Null), false),
        (
            "/api/sweep",
            "SweepRequest",
            sweep(json!(vec![1.0; 20])),
            true,
        ),
        // Times and bins that repeat do not increase (`uniqueItems`, the share of the rule a
        // schema states).
        (
            "/api/identify",
            "IdentifyRequest",
            json!({ "t": [0.0, 0.0], "a": [[0.0, 1.0]] }),
            false,
        ),
        (
            "/api/calibrate",
            "CalibrateRequest",
            json!({ "psd": { "frequency_hz": [5.0, 5.0], "power": [1.0, 2.0] } }),
            false,
        ),
        // A spectrum with no power (and the same bins with some), and a trajectory of no
        // samples.
        (
            "/api/calibrate",
            "CalibrateRequest",
            json!({ "psd": { "frequency_hz": [5.0, 10.0], "power": [1.0, 2.0] } }),
            true,
        ),
        (
            "/api/calibrate",
            "CalibrateRequest",
            json!({ "psd": { "frequency_hz": [5.0, 10.0], "power": [0.0, 0.0] } }),
            false,
        ),
        (
            "/api/simulate",
            "SimulationRequest",
            json!({ "trajectory": { "t": [], "position": [[], []], "velocity": [[], []], "acceleration": [[], []] } }),
            false,
        ),
    ] {
        let r = post(&app, uri, &body).await;
        assert_eq!(r.status.is_success(), ok, "{uri} {body}: {}", r.text());
        if ok {
            d.check(schema, &body);
        } else {
            d.rejects(schema, &body);
        }
    }
}

/// Issue 10, item 9: the document states the limits a fuzzer's generated requests need.
#[tokio::test]
async fn the_document_states_the_limits_of_spectrum_sweep_and_modes() {
    let (app, _) = app();
    let d = Doc::load(&app).await;
    // Spectrum: exactly one of design and profile.
    d.rejects("SpectrumRequest", &json!({}));
    d.rejects(
        "SpectrumRequest",
        &json!({"design": design("zv"), "profile": {"t": [0, 1], "a": [0, 0]}}),
    );
    d.check(
        "SpectrumRequest",
        &json!({"profile": {"t": [0, 1], "a": [0, 0]}}),
    );
    d.rejects("SpectrumRequest", &json!({"profile": {"t": [0], "a": [0]}}));
    d.rejects(
        "SpectrumRequest",
        &json!({"design": design("zv"), "omega_max": 0}),
    );
    d.rejects(
        "SpectrumRequest",
        &json!({"design": design("zv"), "points": 15}),
    );
    // Modes > 0, ρ_min > 0, segments even, the window's bounds, pairs of two.
    d.rejects(
        "DesignRequest",
        &json!({"basis": "versine", "method": "l1", "modes": [0]}),
    );
    d.rejects(
        "DesignRequest",
        &json!({"basis": "versine", "method": "l1", "modes": [[3.0], [0]]}),
    );
    d.rejects(
        "DesignRequest",
        &json!({"basis": "versine", "method": "l1", "segments": 3}),
    );
    d.rejects(
        "DesignRequest",
        &json!({"basis": "versine", "method": "l1", "window": 0.6}),
    );
    d.rejects(
        "SweepRequest",
        &json!({"design": design("l1"), "rho_min": 0}),
    );
    d.check(
        "SweepRequest",
        &json!({"design": design("l1"), "rho_min": 1e-3}),
    );
    d.rejects("ControllerParams", &json!({"kp": [1.0]}));
    d.rejects(
        "SensitivityRequest",
        &json!({"design": design("l1"), "damping": [0.95]}),
    );
    d.rejects(
        "SensitivityRequest",
        &json!({"design": design("l1"), "points": 2002}),
    );
    let params = d.doc["paths"]["/api/modes"]["get"]["parameters"]
        .as_array()
        .unwrap();
    let points = params.iter().find(|p| p["name"] == "points").unwrap();
    assert_eq!(points["schema"]["maximum"], 1000);
    // identify's query settings have the bounds of the request fields they stand for.
    let params = d.doc["paths"]["/api/identify"]["post"]["parameters"]
        .as_array()
        .unwrap();
    for (name, path) in [
        ("segment", "welch.segment"),
        ("overlap", "welch.overlap"),
        ("threshold", "peaks.threshold"),
        ("max_modes", "peaks.max_modes"),
        ("min_frequency_hz", "peaks.min_frequency_hz"),
        ("free_decay_start", "free_decay.start"),
        ("free_decay_order", "free_decay.order"),
    ] {
        let query = &params.iter().find(|p| p["name"] == name).unwrap()["schema"];
        let body = field_schema(&d.doc["components"]["schemas"], "IdentifyRequest", path).unwrap();
        let bounds = ["minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"];
        assert!(
            bounds.iter().any(|b| !body[*b].is_null()),
            "{path} has no bound: {body}"
        );
        for bound in bounds {
            assert_eq!(query[bound], body[bound], "{name} against {path}: {bound}");
        }
    }
    // The SSE data is a Job.
    let events = &d.doc["paths"]["/api/jobs/{id}/events"]["get"]["responses"]["200"]["content"]["text/event-stream"];
    assert_eq!(events["x-event-data"]["$ref"], "#/components/schemas/Job");
    // An unknown job is a 404 before its query is read.
    let r = get(&app, "/api/jobs/0/result?format=null").await;
    assert_eq!(r.status, StatusCode::NOT_FOUND, "{}", r.text());
}

/// The schema of the field a descriptor's path names, from the component `root`: `a.b`
/// through `$ref`s (and nullable `oneOf`s), `[]` for a list's elements, the first form of a
/// `oneOf` list (the design's `Modes`).
fn field_schema<'a>(schemas: &'a Value, root: &str, path: &str) -> Option<&'a Value> {
    fn deref<'a>(schemas: &'a Value, mut v: &'a Value) -> &'a Value {
        loop {
            if let Some(r) = v["$ref"].as_str() {
                v = &schemas[r.trim_start_matches("#/components/schemas/")];
            } else if let Some(forms) = v["oneOf"]
                .as_array()
                .filter(|_| v.get("properties").is_none())
            {
                // An object's own `oneOf` (which members are given) is not a form of it.
                match forms.iter().find(|f| f["type"] != "null") {
                    Some(f) => v = f,
                    None => return v,
                }
            } else {
                return v;
            }
        }
    }
    let mut v = &schemas[root];
    for part in path.split('.') {
        let name = part.trim_end_matches("[]");
        v = deref(schemas, deref(schemas, v)["properties"].get(name)?);
        for _ in 0..(part.len() - name.len()) / 2 {
            v = deref(schemas, v.get("items")?);
        }
    }
    Some(v)
}

/// Every limits table `GET /api/defaults` publishes is the one the document applies: for
/// each descriptor, its field's schema has the same bounds, integer type and default.
#[tokio::test]
async fn the_document_states_every_published_limit() {
    let (app, _) = app();
    let d = Doc::load(&app).await;
    let defaults = get(&app, "/api/defaults").await.json();
    let schemas = &d.doc["components"]["schemas"];
    let mut checked = 0;
    for (table, root) in [
        ("design_limits", "DesignRequest"),
        ("output_limits", "Output"),
        ("robot_limits", "SimulationRequest"),
        ("sweep_limits", "SweepRequest"),
        ("identify_limits", "IdentifyRequest"),
        ("score_limits", "ScoreRequest"),
        ("modal_limits", "ModalSimulationRequest"),
        ("calibrate_limits", "CalibrateRequest"),
    ] {
        let fields = defaults[table]["fields"].as_array().unwrap();
        assert!(!fields.is_empty(), "{table}");
        for l in fields {
            let path = l["field"].as_str().unwrap();
            let f = field_schema(schemas, root, path)
                .unwrap_or_else(|| panic!("{table}: {path} is not in the schema {root}"));
            let at = format!("{table} {path}");
            if l["kind"] == "count" {
                assert_eq!(l["unit"], "items", "{at}");
                assert_eq!(f["minItems"].as_f64(), l["min"].as_f64(), "{at}");
                assert_eq!(f["maxItems"].as_f64(), l["max"].as_f64(), "{at}");
            } else {
                let min = if l["min_exclusive"] == true {
                    "exclusiveMinimum"
                } else {
                    "minimum"
                };
                assert_eq!(f[min].as_f64(), l["min"].as_f64(), "{at}");
                assert_eq!(f["maximum"].as_f64(), l["max"].as_f64(), "{at}");
                assert_eq!(f["default"].as_f64(), l["default"].as_f64(), "{at}");
                let integer = f["type"] == "integer" || f["type"][0] == "integer";
                assert_eq!(integer, l["integer"] == true, "{at}: {}", f["type"]);
            }
            checked += 1;
        }
    }
    assert!(checked > 80, "{checked} descriptors");
    // Each target kind's value.
    let mut targets = 0;
    for form in schemas["Target"]["oneOf"].as_array().unwrap() {
        assert_eq!(form["additionalProperties"], false, "{form}");
        let kind = form["properties"]["kind"]["enum"][0].as_str().unwrap();
        if let Some(l) = defaults["sweep_limits"]["target"].get(kind) {
            let v = &form["properties"]["value"];
            assert_eq!(v["maximum"].as_f64(), l["max"].as_f64(), "{kind}");
            targets += 1;
        }
    }
    assert_eq!(
        targets,
        defaults["sweep_limits"]["target"]
            .as_object()
            .unwrap()
            .len()
    );
    // The bounds refuse what the server refuses.
    d.rejects(
        "IdentifyRequest",
        &json!({ "t": [0, 1], "a": [[0, 1]], "peaks": { "threshold": 0 } }),
    );
    d.rejects("IdentifyRequest", &json!({ "t": [0, 1], "a": [[0, 2e9]] }));
    d.rejects(
        "IdentifyRequest",
        &json!({ "csv": "t,a", "free_decay": { "order": 41 } }),
    );
    d.rejects(
        "ScoreRequest",
        &json!({ "psd": { "frequency_hz": [0, 1], "power": [1, 1] }, "design": design("l1"), "damping_ratios": [0.95] }),
    );
    d.rejects(
        "ModalSimulationRequest",
        &json!({ "design": design("zv"), "plant": { "kind": "modal", "modes": [15.3], "damping": [1.0] } }),
    );
    d.rejects(
        "ModalSimulationRequest",
        &json!({ "design": design("zv"), "plant": { "kind": "modal", "modes": [15.3], "damping": [0.1] }, "simulation": { "decimation": 0 } }),
    );
    d.rejects(
        "SweepRequest",
        &json!({ "design": design("l1"), "target": { "kind": "max_gamma", "value": 0 } }),
    );
    // A study's spread is bounded by its distribution; its map by the robot's field names.
    let study =
        |uncertainty: Value| json!({ "designs": [design("l1")], "uncertainty": uncertainty });
    for (distribution, top) in [("normal", 0.3), ("uniform", 0.9), ("lognormal", 1.0)] {
        let u = |spread: f64| {
            study(json!({ "k5": { "distribution": distribution, "spread": spread } }))
        };
        d.check("RobustnessRequest", &u(top));
        d.rejects("RobustnessRequest", &u(top * 1.01));
        d.rejects("RobustnessRequest", &u(0.0));
    }
    d.rejects(
        "RobustnessRequest",
        &study(json!({ "k7": { "distribution": "normal", "spread": 0.1 } })),
    );
    d.rejects("RobustnessRequest", &study(json!({})));
    d.rejects(
        "SweepRequest",
        &json!({ "design": design("l1"), "target": { "kind": "max_gamma", "value": 2, "x": 1 } }),
    );
    // The answers' pairs (one per link or motor) are pairs in the document too.
    for (schema, field) in [
        ("Metrics", "peak_torque"),
        ("Metrics", "final_tracking_error"),
        ("LinkModes", "damped"),
        ("ModeTable", "damping_ratio"),
        ("SimulationResult", "target_link_angle"),
    ] {
        let f = &schemas[schema]["properties"][field];
        assert_eq!(
            (&f["minItems"], &f["maxItems"]),
            (&json!(2), &json!(2)),
            "{schema}.{field}"
        );
    }
    d.rejects(
        "LinkModes",
        &json!({ "theta2": 0, "damped": [1, 2, 3], "undamped": [1, 2], "damping_ratio": [0, 0] }),
    );
    // A posted PSD's bounds are its own: an identification's PSD (a response) is a `Psd`.
    assert!(schemas["Psd"]["properties"]["frequency_hz"]["maxItems"].is_null());
    assert_eq!(
        schemas["PostedPsd"]["properties"]["frequency_hz"]["maxItems"],
        100_000
    );
    // The score and the calibration read a posted PSD alike, and refuse an empty one.
    for root in ["ScoreRequest", "CalibrateRequest"] {
        let psd = schemas[root]["properties"]["psd"].to_string();
        assert!(
            psd.contains("#/components/schemas/PostedPsd"),
            "{root}: {psd}"
        );
    }
    let empty = json!({ "psd": { "frequency_hz": [], "power": [] } });
    d.rejects("CalibrateRequest", &empty);
    let r = post(&app, "/api/calibrate", &empty).await;
    assert_eq!(
        (r.status, r.error().1.as_deref()),
        (StatusCode::UNPROCESSABLE_ENTITY, Some("psd.frequency_hz"))
    );
    // An optimisation's robust robots are partial robot sections: the robot's fields only.
    let robust = |robot: Value| json!({ "design": design("l1"), "robust": { "robots": [robot] } });
    d.check("OptimizeRequest", &robust(json!({ "k5": 2.56 })));
    for robot in [json!({ "colour": 1 }), json!({ "k5": -1.0 })] {
        d.rejects("OptimizeRequest", &robust(robot.clone()));
        let r = post(&app, "/api/optimize", &robust(robot.clone())).await;
        assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{robot}");
    }
    // A JSON record's channel has t's count of samples at least: an empty one is refused.
    d.rejects("IdentifyRequest", &json!({ "t": [0.0, 1.0], "a": [[]] }));
    d.rejects(
        "CalibrateRequest",
        &json!({ "psd": { "frequency_hz": [0.0, 1.0], "power": [] } }),
    );
    d.check(
        "IdentifyRequest",
        &json!({ "t": [0.0, 1.0], "a": [[0.0, 1.0]] }),
    );
}

/// The page checks Optimise's iterations against `optimize_limits` (docs/page.md): the
/// published table is the one the request is checked against, at both ends.
#[tokio::test]
async fn optimize_limits_are_in_the_defaults_and_bound_the_request() {
    let (app, _) = app();
    let d = get(&app, "/api/defaults").await.json();
    let fields = d["optimize_limits"]["fields"].as_array().unwrap();
    let it = fields
        .iter()
        .find(|f| f["field"] == "max_iterations")
        .expect("max_iterations in optimize_limits");
    assert_eq!(it["integer"], true);
    assert_eq!(it["min"].as_f64(), Some(1.0));
    assert_eq!(it["max"].as_f64(), Some(100.0));
    assert_eq!(it["default"].as_f64(), Some(25.0));
    assert!(fields.iter().any(|f| f["field"] == "robust.robots"));
    for n in [0, 101] {
        let r = post(&app, "/api/optimize", &json!({ "max_iterations": n })).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{n}: {}",
            r.text()
        );
        let (code, field) = r.error();
        assert_eq!(
            (code.as_str(), field.as_deref()),
            ("invalid_parameter", Some("max_iterations"))
        );
        assert!(r.text().contains("1..=100"), "{}", r.text());
    }
}
