//! A bounded fuzz of the request types (issue 10: no 5xx, no NaN, every 4xx in the
//! envelope), generated from the limits table itself (`shaping::limits::DESIGN`): values in
//! range, on and just past each bound, non-numbers and wrong types, for every field of a
//! design request, sent alone and nested in spectrum, sensitivity, simulation and sweep
//! requests. The OpenAPI schema and the server must agree: a request the document refuses
//! the server refuses, and one the server accepts the document accepts.
//!
//! The robot limits table (`robot::limits::FIELDS`) is walked bound by bound instead, in
//! simulation requests.
//!
//! Deterministic (a fixed-seed xorshift), 400 cases, a tight budget so that every case is
//! cheap: under ten seconds of the suite.

use axum::http::StatusCode;
use cmdshape::budget::Budget;
use cmdshape::limits::FieldLimit;
use cmdshape::server::Config;
use cmdshape::shaping::limits;
use serde_json::{Value, json};

use crate::server::common::*;

/// xorshift64*: enough randomness for a fuzz, the same cases every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// A value for a field with limits `l`: mostly in range, else on or past a bound, or not a
/// number at all.
fn value(rng: &mut Rng, l: &FieldLimit) -> Value {
    let span = l.max - l.min;
    let x = match rng.below(10) {
        0..=4 => l.min + span * rng.unit().powi(3),
        5 => l.min,
        6 => l.max,
        7 => l.max + span.max(1.0) * 0.01,
        8 => l.min - span.max(1.0) * 0.01,
        _ => {
            return rng
                .pick(&[
                    json!("1"),
                    json!(null),
                    json!(true),
                    json!([1]),
                    json!(1e308),
                ])
                .clone();
        }
    };
    if l.kind.is_integer() {
        json!(x.round().max(-1.0) as i64)
    } else {
        json!(x)
    }
}

fn list(rng: &mut Rng, length: &FieldLimit, item: &FieldLimit) -> Value {
    let n = match rng.below(8) {
        0 => 0,
        1 => length.max as usize + 1,
        _ => 1 + rng.below(length.max as usize),
    };
    Value::Array((0..n).map(|_| value(rng, item)).collect())
}

/// A design request with a few fields set from the table.
fn design(rng: &mut Rng) -> Value {
    let methods = [
        "closed_form",
        "constrained_l2",
        "l1",
        "bang_bang",
        "polynomial",
        "zv",
        "zvd",
        "ei",
    ];
    let mut d = json!({
        "basis": rng.pick(&["ramped_sinusoid", "versine"]),
        "method": rng.pick(&methods),
    });
    for _ in 0..1 + rng.below(4) {
        let l = rng.pick(&limits::DESIGN);
        let (field, v) = match l.field {
            "modes" | "modes[]" => ("modes", list(rng, &limits::MODES, &limits::MODE)),
            "displacement" | "displacement[]" => (
                "displacement",
                list(rng, &limits::JOINTS, &limits::DISPLACEMENT),
            ),
            f => (f, value(rng, l)),
        };
        d[field] = v;
    }
    if rng.below(20) == 0 {
        d["no_such_field"] = json!(1);
    }
    d
}

fn check_response(what: &str, r: &Resp) {
    assert!(
        !r.status.is_server_error(),
        "{what}: {} {}",
        r.status,
        r.text()
    );
    let v = r.json();
    if r.status.is_client_error() {
        let e = &v["error"];
        assert!(
            e["code"].is_string() && e["message"].is_string(),
            "{what}: {v}"
        );
        assert!(
            e["field"].is_string() || e["field"].is_null(),
            "{what}: {v}"
        );
    } else {
        // JSON has no NaN; the server refuses to write one, so a success holds none.
        assert!(!r.text().contains("NaN"), "{what}");
    }
}

#[tokio::test]
async fn fuzzed_requests_never_5xx_and_the_schema_agrees_with_the_server() {
    let (app, _) = app_with(Config {
        budget: Budget {
            response_values: 2e5,
            fit_work: 2e5,
            spectrum_work: 2e6,
            simulation_steps: 1e5,
            design_simulation_steps: 1e5,
            ..Budget::default()
        },
        ..Config::default()
    });
    let doc = get(&app, "/api/openapi.json").await.json();
    let schema = json!({
        "$ref": "#/components/schemas/DesignRequest",
        "components": doc["components"],
    });
    let validator = jsonschema::validator_for(&schema).unwrap();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut accepted, mut refused) = (0, 0);
    for case in 0..400 {
        let d = design(&mut rng);
        let (uri, body) = match case % 5 {
            0 | 1 => ("/api/design", d.clone()),
            2 => ("/api/spectrum", json!({ "design": d })),
            3 => ("/api/sensitivity", json!({ "design": d, "points": 20 })),
            _ => ("/api/sweep", json!({ "design": d, "points": 2 })),
        };
        let r = post(&app, uri, &body).await;
        let what = format!("case {case} {uri} {body}");
        check_response(&what, &r);
        let schema_ok = validator.is_valid(&d);
        if r.status.is_success() {
            accepted += 1;
            // A sweep records a design that fails as a point with solver_status "error",
            // where the other routes refuse it: its schema states the design's rules all the
            // same (docs/api.md, *The schema and what the server accepts*).
            assert!(
                schema_ok || uri == "/api/sweep",
                "the server accepted what the document refuses: {what}"
            );
        } else {
            refused += 1;
            let (code, field) = r.error();
            // A refusal that quotes a field's range from the table (not a relation between
            // fields, such as grid_points ≥ 8 × harmonics, nor the budget) is one the
            // document states too.
            if code == "invalid_parameter" {
                let f = field.unwrap_or_default();
                let f = f.strip_prefix("design.").unwrap_or(&f);
                let name = match f.find('[') {
                    Some(i) if !f.ends_with(']') || f[i..].len() > 2 => format!("{}[]", &f[..i]),
                    _ => f.to_string(),
                };
                let message = r.json()["error"]["message"].as_str().unwrap().to_string();
                let quoted = limits::DESIGN
                    .iter()
                    .find(|l| l.field == name)
                    .is_some_and(|l| message.contains(&format!(" in {}", l.range())));
                if quoted {
                    assert!(
                        !schema_ok,
                        "the document accepts what the server refuses: {what}: {message}"
                    );
                }
            }
        }
        if !schema_ok && uri != "/api/sweep" {
            assert!(!r.status.is_success(), "{what}");
        }
    }
    // The fuzz reaches the work as well as the checks.
    assert!(
        accepted > 40 && refused > 40,
        "accepted {accepted}, refused {refused}"
    );
}

/// The fields whose table range is not the whole story: a value inside it may still be
/// refused by a relation to another field (p3 and the positive-definite inertia matrix,
/// which p1, p2, j4, j6 and gear_ratio enter and p3 is named for; the RK4 step against the
/// smoothed friction and the step count; duration past the move's end). Such a refusal names one of these and
/// does not quote the table's range.
const RELATIONAL: [&str; 3] = ["robot.p3", "simulation.step", "simulation.duration"];

/// The value on, inside and just past each bound of `l`.
fn bound_cases(l: &FieldLimit) -> [f64; 5] {
    let (below, above) = if l.kind.is_integer() {
        (l.min - 1.0, l.max + 1.0)
    } else {
        let below = if l.min == 0.0 {
            -1e-6 * l.max
        } else {
            l.min - l.min.abs() * 1e-6
        };
        (below, l.max + l.max.abs() * 1e-6)
    };
    let inside = l.min + (l.max - l.min) * 1e-3;
    let inside = if l.kind.is_integer() {
        inside.ceil()
    } else {
        inside
    };
    [l.min, inside, l.max, below, above]
}

/// A cheap simulation (a closed-form move of 0.05 s, 0.1 s simulated) with `path` set to
/// `v`, and the other fields set so that no relation binds where it need not: the
/// frequency caps (0.45 × sample_rate) reach the table's 45 kHz at 100 kHz, and a low
/// sample rate gets low cut-offs; the design's gear ratio follows the robot's.
fn simulation_case(l: &FieldLimit, element: usize, v: Value) -> Value {
    let mut body = json!({
        "design": { "basis": "ramped_sinusoid", "method": "closed_form", "move_time": 0.05 },
        "robot": {}, "controller": {}, "simulation": { "duration": 0.1 },
    });
    let (section, name) = l.field.split_once('.').unwrap();
    match l.field {
        "controller.filter_cutoff_hz" | "simulation.accelerometer_bandwidth_hz" => {
            body["controller"]["sample_rate"] = json!(1e5);
            body["simulation"]["step"] = json!(1e-5);
        }
        "controller.sample_rate" => {
            body["simulation"]["step"] = json!(1e-5);
            body["controller"]["filter_cutoff_hz"] = json!(1.0);
            body["simulation"]["accelerometer_bandwidth_hz"] = json!(1.0);
        }
        "simulation.step" => {
            body["controller"]["sample_rate"] = json!(10.0);
            body["controller"]["filter_cutoff_hz"] = json!(1.0);
            body["simulation"]["accelerometer_bandwidth_hz"] = json!(1.0);
        }
        // The move is designed for the robot's ratio; a ratio the design refuses is left
        // at its default there, to be refused in the robot section.
        "robot.gear_ratio"
            if v.as_f64()
                .is_some_and(|r| limits::GEAR_RATIO.check("", r).is_ok()) =>
        {
            body["design"]["gear_ratio"] = v.clone();
        }
        _ => {}
    }
    body[section][name.trim_end_matches("[]")] = match name.strip_suffix("[]") {
        Some(_) => {
            let mut pair = [json!(l.min.max(1.0)), json!(l.min.max(1.0))];
            if let Some(d) = l.default {
                pair = [json!(d), json!(d)];
            }
            pair[element] = v;
            json!(pair)
        }
        None => v,
    };
    body
}

/// Every bound of the robot limits table (`robot::limits::FIELDS`), as `GET /api/defaults`
/// publishes it, on, inside and just past, in a `POST /api/simulate`: the server refuses a
/// value exactly where the OpenAPI schema of its section refuses it, with a 422 that names
/// the field's path and quotes the table's range, and starts the job (202) for one the
/// schema accepts unless a relation to another field refuses it.
#[tokio::test]
async fn robot_limits_are_refused_by_the_server_exactly_where_the_schema_refuses_them() {
    use cmdshape::robot::limits::FIELDS;
    let (app, _) = app();
    let published = get(&app, "/api/defaults").await.json()["robot_limits"]["fields"].clone();
    assert_eq!(published, serde_json::to_value(&FIELDS[..]).unwrap());
    let doc = get(&app, "/api/openapi.json").await.json();
    let validator = |name: &str| {
        jsonschema::validator_for(&json!({
            "$ref": format!("#/components/schemas/{name}"),
            "components": doc["components"],
        }))
        .unwrap()
    };
    let sections = [
        ("robot", validator("RobotParams")),
        ("controller", validator("ControllerParams")),
        ("simulation", validator("SimulationParams")),
    ];
    let (mut accepted, mut related, mut refused) = (0, 0, 0);
    for (i, l) in FIELDS.iter().enumerate() {
        for (k, x) in bound_cases(l).into_iter().enumerate() {
            let element = (i + k) % 2;
            let v = if l.kind.is_integer() {
                json!(x as i64)
            } else {
                json!(x)
            };
            let body = simulation_case(l, element, v);
            let (section, name) = l.field.split_once('.').unwrap();
            let schema = &sections.iter().find(|(s, _)| *s == section).unwrap().1;
            let schema_ok = schema.is_valid(&body[section]);
            let path = match name.strip_suffix("[]") {
                Some(pair) => format!("{section}.{pair}[{element}]"),
                None => l.field.to_string(),
            };
            let r = post(&app, "/api/simulate", &body).await;
            let what = format!("{path} = {x}: {} {}", r.status, r.text());
            if r.status == StatusCode::ACCEPTED {
                assert!(
                    schema_ok,
                    "the server accepted what the document refuses: {what}"
                );
                accepted += 1;
                let id = r.json()["id"].as_str().unwrap().to_string();
                delete(&app, &format!("/api/jobs/{id}")).await;
                continue;
            }
            assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{what}");
            let (code, field) = r.error();
            let field = field.unwrap_or_default();
            let message = r.json()["error"]["message"].as_str().unwrap().to_string();
            let quoted = message.contains(&format!(" in {}", l.range()));
            assert_eq!(code, "invalid_parameter", "{what}");
            if schema_ok {
                assert!(
                    RELATIONAL.contains(&field.as_str()) && !quoted,
                    "the document accepts what the server refuses: {what}"
                );
                related += 1;
            } else if RELATIONAL.contains(&field.as_str()) && !quoted {
                // Refused by a relation the document states as bounds it implies (the
                // inertia matrix's on p1, p2, p3, j4 and j6, the others at their defaults).
                related += 1;
            } else {
                assert_eq!(field, path, "{what}");
                assert!(
                    quoted,
                    "the refusal does not quote the table's range: {what}"
                );
                refused += 1;
            }
        }
    }
    // Each field's in-range values start a job, each one past a bound is refused.
    assert!(
        accepted >= 2 * FIELDS.len() && refused >= 2 * FIELDS.len(),
        "accepted {accepted}, refused {refused}, refused by a relation {related}"
    );
}

/// Requests drawn from the OpenAPI document alone (issue 20.6): each field of a request
/// schema, followed through `$ref`, `oneOf` and the object's own `oneOf` (the member
/// groups of which exactly one is given), set when required and otherwise one time in
/// four; a number its default half the time, else a bound or a value in range (log-spaced
/// over a wide range); a field with `examples` (the records no schema describes whole)
/// one of them. A draw is redrawn (up to 30 times) until it is valid against the schema
/// it was drawn from, and only requests valid against the route's body schema are sent.
struct Draw<'a> {
    components: &'a Value,
    rng: Rng,
    validators: std::collections::HashMap<String, jsonschema::Validator>,
}

impl Draw<'_> {
    fn resolve(&self, mut s: Value) -> Value {
        while let Some(r) = s.get("$ref").and_then(Value::as_str).map(str::to_string) {
            let name = r.trim_start_matches("#/components/schemas/");
            let mut target = self.components["schemas"][name].clone();
            for (k, v) in s.as_object().unwrap() {
                if k == "properties" {
                    // A property's rules beside the reference: added to the field's own.
                    for (name, rule) in v.as_object().into_iter().flatten() {
                        for (rk, rv) in rule.as_object().into_iter().flatten() {
                            target["properties"][name][rk] = rv.clone();
                        }
                    }
                } else if k != "$ref" && k != "description" {
                    target[k] = v.clone();
                }
            }
            s = target;
        }
        s
    }

    fn valid(&mut self, s: &Value, v: &Value) -> bool {
        let key = s.to_string();
        let components = self.components;
        self.validators
            .entry(key)
            .or_insert_with(|| {
                jsonschema::validator_for(&json!({ "allOf": [s], "components": components }))
                    .unwrap()
            })
            .is_valid(v)
    }

    fn value(&mut self, s: &Value, depth: usize, given: bool) -> Value {
        let s = self.resolve(s.clone());
        let composite = [
            "allOf",
            "if",
            "not",
            "uniqueItems",
            "oneOf",
            "propertyNames",
        ]
        .iter()
        .any(|k| s.get(*k).is_some());
        let mut v = self.once(&s, depth, given);
        if composite {
            for _ in 0..30 {
                if self.valid(&s, &v) {
                    break;
                }
                v = self.once(&s, depth, given);
            }
        }
        v
    }

    fn number(&mut self, s: &Value, integer: bool) -> Value {
        let f = |k: &str| s.get(k).and_then(Value::as_f64);
        let lo = f("minimum").or(f("exclusiveMinimum")).unwrap_or(-1e3);
        let hi = f("maximum")
            .or(f("exclusiveMaximum").map(|m| m * (1.0 - 1e-9)))
            .unwrap_or(lo + 1e3);
        // Above an exclusive 0, log-spaced over six decades below the ceiling.
        let lo = if lo == 0.0 && f("minimum").is_none() && hi > 0.0 {
            hi * 1e-6
        } else {
            lo
        };
        if let Some(d) = s.get("default").filter(|_| self.rng.below(2) == 0) {
            return d.clone();
        }
        let mut x = match self.rng.below(20) {
            0..=2 => lo,
            3..=5 => hi,
            _ if lo > 0.0 && hi / lo > 100.0 => {
                (lo.ln() + (hi.ln() - lo.ln()) * self.rng.unit()).exp()
            }
            _ => lo + (hi - lo) * self.rng.unit(),
        };
        if let Some(e) = f("exclusiveMinimum").filter(|&e| x <= e) {
            x = e + (hi - e) * 1e-3;
        }
        if integer {
            let mut n = x.round() as i64;
            if let Some(m) = f("multipleOf").map(|m| m as i64) {
                n = (n - n % m).max(m);
            }
            json!(n)
        } else {
            json!(x)
        }
    }

    fn once(&mut self, s: &Value, depth: usize, given: bool) -> Value {
        if let Some(e) = s.get("examples").and_then(Value::as_array) {
            return self.rng.pick(e).clone();
        }
        if let Some(c) = s.get("const") {
            return c.clone();
        }
        if let Some(e) = s.get("enum").and_then(Value::as_array) {
            return self.rng.pick(e).clone();
        }
        let forms = s.get("oneOf").and_then(Value::as_array).cloned();
        if let (Some(forms), None) = (&forms, s.get("properties")) {
            let forms: Vec<&Value> = forms
                .iter()
                .filter(|f| !(given && f["type"] == "null"))
                .collect();
            let form = (*self.rng.pick(&forms)).clone();
            return self.value(&form, depth, given);
        }
        let ty = match &s["type"] {
            Value::Array(types) => {
                let some: Vec<&Value> = types.iter().filter(|t| *t != "null").collect();
                if some.is_empty() || (!given && self.rng.below(10) == 0) {
                    "null".to_string()
                } else {
                    some[0].as_str().unwrap().to_string()
                }
            }
            Value::String(t) => t.clone(),
            _ if s.get("properties").is_some() => "object".into(),
            _ => "null".into(),
        };
        match ty.as_str() {
            "boolean" => json!(self.rng.below(2) == 0),
            "string" => json!("x".repeat(self.rng.below(4))),
            "integer" => self.number(s, true),
            "number" => self.number(s, false),
            "array" => {
                let lo = s["minItems"].as_u64().unwrap_or(0) as usize;
                let hi = s["maxItems"]
                    .as_u64()
                    .map_or(lo + 4, |m| m as usize)
                    .min(lo + 4);
                let n = lo + self.rng.below(hi - lo + 1);
                Value::Array(
                    (0..n)
                        .map(|_| self.value(&s["items"], depth + 1, false))
                        .collect(),
                )
            }
            "object" => {
                let mut required: Vec<Value> =
                    s["required"].as_array().cloned().unwrap_or_default();
                let mut branch = json!({});
                // The object's own `oneOf`, or the first one of its `allOf` (a design's
                // branch per method).
                let forms = forms.clone().or_else(|| {
                    s["allOf"].as_array().and_then(|rules| {
                        rules
                            .iter()
                            .find_map(|r| r.get("oneOf").and_then(Value::as_array).cloned())
                    })
                });
                if let Some(forms) = &forms {
                    let picked = self.rng.pick(forms).clone();
                    let form = self.resolve(picked);
                    required.extend(form["required"].as_array().cloned().unwrap_or_default());
                    branch = form["properties"].clone();
                }
                let mut out = serde_json::Map::new();
                if let (Some(names), Some(each)) = (
                    s["propertyNames"]["enum"].as_array(),
                    s.get("additionalProperties").filter(|a| a.is_object()),
                ) {
                    let n = 1 + self.rng.below(3);
                    for _ in 0..n {
                        let name = self.rng.pick(names).as_str().unwrap().to_string();
                        let v = self.value(each, depth + 1, false);
                        out.insert(name, v);
                    }
                }
                let props = s["properties"].as_object().cloned().unwrap_or_default();
                for (name, field) in &props {
                    let b = &branch[name];
                    if b["type"] == "null" {
                        continue;
                    }
                    let given = b["not"] == json!({ "type": "null" });
                    let force = given || required.iter().any(|r| r == name);
                    // The branch's own rules of the field (a distribution's spread).
                    let mut field = field.clone();
                    if !given {
                        for (k, v) in b.as_object().into_iter().flatten() {
                            field[k] = v.clone();
                        }
                    }
                    if force || (depth < 3 && self.rng.below(4) == 0) {
                        let v = self.value(&field, depth + 1, force);
                        out.insert(name.clone(), v);
                    }
                }
                Value::Object(out)
            }
            _ => Value::Null,
        }
    }
}

/// Issue 20.6: a client that follows the OpenAPI document gets its requests accepted. For
/// every POST route, requests drawn from its body schema ([`Draw`]) and valid against it
/// are sent ([`DRAWS`] per route): none is a 5xx, every refusal is in the envelope, and at
/// least 80 % are accepted (2xx). `--nocapture` prints each route's refusals by code and
/// field, with the first message and request of each.
#[tokio::test]
async fn requests_drawn_from_the_schema_are_mostly_accepted_on_every_post_route() {
    let (app, _) = app();
    let doc = get(&app, "/api/openapi.json").await.json();
    let mut draw = Draw {
        components: &doc["components"],
        rng: Rng(0x2545_F491_4F6C_DD1D),
        validators: Default::default(),
    };
    let mut routes: Vec<(String, Value)> = doc["paths"]
        .as_object()
        .unwrap()
        .iter()
        .filter_map(|(path, item)| {
            let body = &item["post"]["requestBody"]["content"]["application/json"]["schema"];
            (!body.is_null()).then(|| (path.clone(), body.clone()))
        })
        .collect();
    routes.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(routes.len(), 10, "{routes:?}");
    let mut report = Vec::new();
    for (path, schema) in &routes {
        let body_validator = jsonschema::validator_for(
            &json!({ "allOf": [schema], "components": doc["components"] }),
        )
        .unwrap();
        let (mut sent, mut accepted, mut drawn) = (0, 0, 0);
        let mut refusals = std::collections::BTreeMap::<String, (usize, String)>::new();
        while sent < DRAWS {
            drawn += 1;
            assert!(
                drawn < 15 * DRAWS,
                "{path}: {sent} valid requests in {drawn} draws"
            );
            let body = draw.value(schema, 0, true);
            if !body_validator.is_valid(&body) {
                continue;
            }
            sent += 1;
            let r = post(&app, path, &body).await;
            check_response(&format!("{path} {body}"), &r);
            if r.status.is_success() {
                accepted += 1;
                if r.status == StatusCode::ACCEPTED {
                    let id = r.json()["id"].as_str().unwrap().to_string();
                    delete(&app, &format!("/api/jobs/{id}")).await;
                }
            } else {
                let (code, field) = r.error();
                let message = r.json()["error"]["message"]
                    .as_str()
                    .unwrap_or_default()
                    .to_string();
                let e = refusals
                    .entry(format!("{code} {}", field.unwrap_or_default()))
                    .or_insert_with(|| {
                        let body: String = body.to_string().chars().take(300).collect();
                        (0, format!("{message} <- {body}"))
                    });
                e.0 += 1;
            }
        }
        report.push(format!(
            "{path}: {accepted}/{sent} accepted; refused: {refusals:?}"
        ));
    }
    let report = report.join("\n");
    eprintln!("{report}");
    for line in report.lines() {
        let (path, rest) = line.split_once(": ").unwrap();
        let accepted: usize = rest.split('/').next().unwrap().parse().unwrap();
        let floor = DRAWS * 4 / 5;
        assert!(
            accepted >= floor,
            "{path}: under {floor} of {DRAWS} accepted\n{report}"
        );
    }
}

/// Schema-valid requests sent per route: at 20 the accepted share moved by ±2 between seeds.
const DRAWS: usize = 40;
