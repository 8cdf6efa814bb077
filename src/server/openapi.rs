//! The OpenAPI document's finishing: what the derive cannot know, applied to the document
//! the route registry (`routes.rs`) derives and hands it. The schemas come from the
//! request and response types (`utoipa::ToSchema`, derived in the core behind the `openapi`
//! feature), and the bounds from the limits tables (`shaping::limits` for the design,
//! spectrum and sensitivity requests, `study::limits`, `robot::limits`, and the modes
//! query's): [`finish`] writes each descriptor's range, integer type, default, unit and reason
//! onto its field, keyed by the field's path, so the document states exactly what validation
//! enforces and no bound is written twice. Request schemas are closed
//! (`additionalProperties: false`, as the types deny unknown fields).
//!
//! A limit whose path names no field of the document, or a patch whose place the document
//! does not have, is a miss [`finish`] returns (and `document` refuses), never skipped. A new
//! numeric field of a request gets its bounds by joining the limits table.
//! `tests/all/server/openapi.rs` sends a request to every path of the document and validates
//! each answer against the schema documented for its status.
//!
//! This module imports no route module: the routes import their error responses from
//! [`super::error`], and only [`super::routes`] imports this one.

use serde_json::{Value, json};

use super::reference::query_limits;
use crate::limits::{FieldKind, FieldLimit};
use crate::robot::limits as robot_limits;
use crate::shaping::{Basis, Method, limits};

/// What the derive cannot know, applied to the derived document: the limits tables, the
/// relations between fields, axum's catch-all path syntax, and the JSON Schema dialect.
///
/// Returns the misses: each limit that named no field, and each patch whose place the
/// document lacks (none, or the document is wrong: `document` refuses it, and a test reads
/// it).
pub fn finish(doc: &mut Value) -> Vec<String> {
    let mut misses = Vec::new();
    doc["jsonSchemaDialect"] = json!("https://json-schema.org/draft/2020-12/schema");
    doc["info"]["version"] = json!(super::pages::VERSION);
    // axum's catch-all `{*path}` is the template `{path}` in OpenAPI.
    match place(doc, &["paths"]).map(Value::as_object_mut) {
        Ok(Some(paths)) => {
            let renamed: Vec<(String, Value)> = std::mem::take(paths)
                .into_iter()
                .map(|(k, v)| (k.replace("{*", "{"), v))
                .collect();
            paths.extend(renamed);
        }
        Ok(None) => misses.push("the document's paths are not an object".into()),
        Err(m) => misses.push(m),
    }
    // The SSE data is a Job.
    let events = [
        "paths",
        "/api/jobs/{id}/events",
        "get",
        "responses",
        "200",
        "content",
        "text/event-stream",
    ];
    match place(doc, &events) {
        Ok(events) => {
            events["x-event-data"] = json!({ "$ref": "#/components/schemas/Job" });
            events["schema"]["description"] = json!("lines `data: {Job}` separated by blank lines");
        }
        Err(m) => misses.push(m),
    }
    misses.extend(
        place(doc, &["paths", "/api/modes", "get", "parameters"])
            .and_then(modes_query_limits)
            .err(),
    );

    let schemas = match place(doc, &["components", "schemas"]) {
        Ok(schemas) => schemas,
        Err(m) => return vec![m],
    };
    // A posted PSD and a modal plant's trajectory have bounds of their own, but their types
    // are shared (an identification's PSD, the robot's trajectory): each gets its own copy.
    misses.extend(own_copy(schemas, "ScoreRequest", "psd", "ScorePsd").err());
    misses.extend(
        own_copy(
            schemas,
            "ModalSimulationRequest",
            "trajectory",
            "ModalTrajectory",
        )
        .err(),
    );
    for (root, table) in [
        ("Output", &limits::OUTPUT[..]),
        ("SpectrumOptions", &limits::SPECTRUM[..]),
        ("SensitivityOptions", &limits::SENSITIVITY[..]),
        ("DesignRequest", &limits::DESIGN[..]),
        ("SpectrumRequest", &limits::SPECTRUM[..]),
        ("SensitivityRequest", &limits::SENSITIVITY[..]),
        ("SweepRequest", &crate::study::limits::SWEEP[..]),
        ("OptimizeRequest", &crate::optimize::limits::OPTIMIZE[..]),
        (
            "RobustnessRequest",
            &crate::robustness::limits::ROBUSTNESS[..],
        ),
        ("SimulationRequest", &robot_limits::FIELDS[..]),
        ("SimulationOutput", &robot_limits::OUTPUT[..]),
        ("DesignSimulation", &robot_limits::OUTPUT[..]),
        ("ModalSimulationOutput", &robot_limits::OUTPUT[..]),
        ("IdentifyRequest", &crate::identify::limits::IDENTIFY[..]),
        ("ScoreRequest", &crate::identify::limits::SCORE[..]),
        ("CalibrateRequest", &crate::calibrate::limits::CALIBRATE[..]),
        ("ModalSimulationRequest", &crate::modal::limits::MODAL[..]),
    ] {
        for l in table.iter().filter(|l| !elsewhere(root, l)) {
            if let Err(m) = apply_at(schemas, root, l) {
                misses.push(m);
            }
        }
    }
    misses.extend(closed_targets(schemas).err());
    // The robot table's lists are pairs, one element per motor.
    for section in ["RobotParams", "ControllerParams", "SimulationParams"] {
        match place(schemas, &[section, "properties"]).map(Value::as_object_mut) {
            Ok(Some(props)) => {
                for (name, field) in props.iter_mut() {
                    let pair = robot_limits::FIELDS
                        .iter()
                        .any(|l| l.field.ends_with(&format!(".{name}[]")));
                    if pair {
                        field["minItems"] = json!(2);
                        field["maxItems"] = json!(2);
                    }
                }
            }
            Ok(None) => misses.push(format!("{section}'s properties are not an object")),
            Err(m) => misses.push(m),
        }
    }
    misses.extend(design_relations(schemas).err());
    misses.extend(design_rules(schemas).err());
    // As many accelerations as times.
    let accelerations = FieldLimit {
        field: "profile.a",
        ..limits::PROFILE_SAMPLES
    };
    misses.extend(apply_at(schemas, "SpectrumRequest", &accelerations).err());
    // A sampled profile's mode list and window take the design's bounds.
    misses.extend(apply_at(schemas, "SpectrumRequest", &limits::MODES).err());
    misses.extend(apply_at(schemas, "SpectrumRequest", &limits::MODE).err());
    misses.extend(apply_at(schemas, "SpectrumRequest", &limits::WINDOW).err());
    misses.extend(robustness_relations(schemas).err());
    misses.extend(one_of_rules(schemas).err());
    misses.extend(sweep_rules(schemas).err());
    misses.extend(record_examples(schemas).err());
    // Last: the routes' bodies copy requests with their limits applied.
    misses.extend(design_route_request(doc).err());
    misses
}

/// The value at `keys` (object members, each of which must exist), or the miss that says
/// which is not there: a patch never writes where the derived document has nothing.
pub fn place<'a>(mut v: &'a mut Value, keys: &[&str]) -> Result<&'a mut Value, String> {
    for (i, key) in keys.iter().enumerate() {
        v = v
            .get_mut(*key)
            .ok_or_else(|| format!("the document has no `{}`", keys[..=i].join("/")))?;
    }
    Ok(v)
}

/// The limits of a table that a root's schema holds elsewhere: the spectrum options' table
/// also bounds a posted profile (a field of `SpectrumRequest`, applied there), and a
/// study's spreads depend on the distribution ([`robustness_relations`]).
fn elsewhere(root: &str, l: &FieldLimit) -> bool {
    (root == "SpectrumOptions" && l.field.starts_with("profile."))
        || (root == "RobustnessRequest" && l.field.starts_with("uncertainty.*."))
}

/// A study's `uncertainty` is a map from robot field to its distribution: its size and
/// names bound as an object's, and the spread's range by distribution (one form each).
fn robustness_relations(schemas: &mut Value) -> Result<(), String> {
    use crate::robustness::{UncertainField, limits::*};
    let map = place(schemas, &["RobustnessRequest", "properties", "uncertainty"])?;
    if let Some(m) = map.as_object_mut() {
        m.remove("minItems");
        m.remove("maxItems");
    }
    map["minProperties"] = json!(UNCERTAINTY.min as u64);
    map["maxProperties"] = json!(UNCERTAINTY.max as u64);
    map["propertyNames"] = json!({
        "enum": UncertainField::ALL.iter().map(|f| f.name()).collect::<Vec<_>>()
    });
    let forms: Vec<Value> = [
        ("normal", SPREAD_NORMAL),
        ("uniform", SPREAD_UNIFORM),
        ("lognormal", SPREAD_LOGNORMAL),
    ]
    .into_iter()
    .map(|(distribution, limit)| {
        let mut spread = json!({ "type": "number" });
        apply_limit(&mut spread, &limit);
        json!({ "properties": { "distribution": { "const": distribution }, "spread": spread } })
    })
    .collect();
    place(schemas, &["Uncertainty"])?["oneOf"] = json!(forms);
    Ok(())
}

/// Point the field `field` of the component `root` at a copy, named `copy`, of the
/// component it refers to, so limits applied through it stay its own.
fn own_copy(schemas: &mut Value, root: &str, field: &str, copy: &str) -> Result<(), String> {
    let shared = referenced(place(schemas, &[root, "properties", field])?)
        .ok_or_else(|| format!("{root}.{field} refers to no component"))?;
    schemas[copy] = schemas[&shared].clone();
    let old = json!(format!("#/components/schemas/{shared}"));
    let new = json!(format!("#/components/schemas/{copy}"));
    let f = &mut schemas[root]["properties"][field];
    if f["$ref"] == old {
        f["$ref"] = new;
    } else if let Some(forms) = f["oneOf"].as_array_mut() {
        for form in forms.iter_mut().filter(|form| form["$ref"] == old) {
            form["$ref"] = new.clone();
        }
    }
    Ok(())
}

/// A sweep's `target`: each kind closed (the enum denies unknown fields) with the bounds of
/// its `value` from `study::limits::TARGET`.
fn closed_targets(schemas: &mut Value) -> Result<(), String> {
    let kinds = place(schemas, &["Target", "oneOf"])?
        .as_array_mut()
        .ok_or("Target's oneOf is not a list")?;
    for kind in kinds {
        kind["additionalProperties"] = json!(false);
        let name = kind["properties"]["kind"]["enum"][0]
            .as_str()
            .unwrap_or_default()
            .to_string();
        if let Some((_, l)) = crate::study::limits::TARGET
            .iter()
            .find(|(k, _)| *k == name)
        {
            let value = place(kind, &["properties", "value"])
                .map_err(|m| format!("target kind `{name}`: {m}"))?;
            apply_limit(value, l);
        }
    }
    Ok(())
}

/// `POST /api/design` takes a design request and, beside its fields, an `output` (what the
/// JSON answer carries): `DesignRequest` is closed, so the route's body is its own schema,
/// the request's properties and `output`.
fn design_route_request(doc: &mut Value) -> Result<(), String> {
    let schemas = place(doc, &["components", "schemas"])?;
    // `output.simulation` is the robot's (the shaping core's `Output` knows no robot).
    place(schemas, &["Output", "properties"])?["simulation"] = json!({
        "$ref": "#/components/schemas/DesignSimulation",
        "description": "simulate the move of the same solve on the robot (as POST /api/simulate, synchronously, within the budget's design_simulation_steps): the answer gains `simulation` (metrics, warnings, and the series asked for); JSON only",
    });
    let mut route = place(schemas, &["DesignRequest"])?.clone();
    route["properties"]["output"] = json!({ "$ref": "#/components/schemas/Output" });
    route["description"] = json!(
        "A design request, and optionally `output`: what the JSON answer carries (a CSV is always the whole table)"
    );
    schemas["DesignRouteRequest"] = route;
    let body = [
        "paths",
        "/api/design",
        "post",
        "requestBody",
        "content",
        "application/json",
        "schema",
    ];
    *place(doc, &body)? = json!({ "$ref": "#/components/schemas/DesignRouteRequest" });
    Ok(())
}

/// The `GET /api/modes` query: angles and rows from `query_limits`, the gains from the
/// controller's limits.
fn modes_query_limits(parameters: &mut Value) -> Result<(), String> {
    let parameters = parameters
        .as_array_mut()
        .ok_or("the /api/modes parameters are not a list")?;
    let mut found = 0;
    for p in parameters.iter_mut() {
        let limit = match p["name"].as_str() {
            Some("from" | "to") => query_limits::THETA2,
            Some("points") => query_limits::POINTS,
            Some("kp") => robot_limits::KP,
            Some("kv") => robot_limits::KV,
            _ => continue,
        };
        let what = p["description"].as_str().unwrap_or_default().to_string();
        apply_limit(&mut p["schema"], &limit);
        if let Some(s) = p["schema"].as_object_mut() {
            s.remove("description");
        }
        p["description"] = json!(format!("{what} {}", describe(&limit)).trim().to_string());
        found += 1;
    }
    if found == 5 {
        Ok(())
    } else {
        Err(format!(
            "{found} of the 5 bounded /api/modes parameters (from, to, points, kp, kv) found"
        ))
    }
}

/// The component a field's schema refers to: `$ref`, or the `$ref` of a nullable `oneOf`.
fn referenced(field: &Value) -> Option<String> {
    let name = |v: &Value| {
        v["$ref"]
            .as_str()
            .and_then(|r| r.strip_prefix("#/components/schemas/"))
            .map(str::to_string)
    };
    name(field).or_else(|| field["oneOf"].as_array()?.iter().find_map(name))
}

/// Apply `l` to the field its path names (`design.modes[]`: the elements of the field
/// `modes` of the schema that `design` refers to), starting at the component `root`. A
/// field of `Modes` (one list, or one list per segment) takes the limit in each form.
pub fn apply_at(schemas: &mut Value, root: &str, l: &FieldLimit) -> Result<(), String> {
    // `a[]`: the elements of `a`; `a[][]`: the elements of its elements.
    let mut path = l.field;
    let mut depth = 0;
    while let Some(p) = path.strip_suffix("[]") {
        path = p;
        depth += 1;
    }
    let mut component = root.to_string();
    let mut parts: Vec<&str> = path.split('.').collect();
    let miss = || {
        Err(format!(
            "the limit of `{}` names no field of {root}",
            l.field
        ))
    };
    let Some(name) = parts.pop() else {
        return miss();
    };
    for part in parts {
        match schemas[&component]["properties"]
            .get(part)
            .and_then(referenced)
        {
            Some(next) => component = next,
            None => return miss(),
        }
    }
    let Some(field) = schemas[&component]["properties"].get(name) else {
        return miss();
    };
    if let Some(list) = referenced(field).filter(|r| r == "Modes") {
        let Some(forms) = place(schemas, &[&list, "oneOf"])?.as_array_mut() else {
            return miss();
        };
        // `"robot"` (a $ref to ModesSource) lists nothing to bound.
        for form in forms.iter_mut().filter(|f| f["type"] == "array") {
            // One list per segment: the lists inside.
            let list = if form["items"]["type"] == "array" {
                &mut form["items"]
            } else {
                form
            };
            apply_to(list, l, depth)?;
        }
        return Ok(());
    }
    apply_to(place(schemas, &[&component, "properties", name])?, l, depth)
}

/// A list's elements (`depth` levels down), a list's length (unit `items`), a pair's
/// elements, or a scalar.
fn apply_to(field: &mut Value, l: &FieldLimit, depth: usize) -> Result<(), String> {
    if depth > 0 {
        let items = place(field, &["items"])
            .map_err(|_| format!("the limit of `{}` names a list that is not one", l.field))?;
        return apply_to(items, l, depth - 1);
    } else if l.kind == FieldKind::Count {
        field["minItems"] = json!(l.min as u64);
        field["maxItems"] = json!(l.max as u64);
        field["description"] = json!(describe(l));
    } else {
        apply_limit(field, l);
    }
    Ok(())
}

/// Relations between the design request's fields, stated where JSON Schema can (segments
/// even, per-segment lists as many as segments at most) and described where it cannot
/// compare fields (grid_points ≥ 8 × harmonics, sample_rate × move_time ≤ 1.2e6).
fn design_relations(schemas: &mut Value) -> Result<(), String> {
    use limits::*;
    let props = place(schemas, &["DesignRequest", "properties"])?;
    place(props, &["grid_points"])?["description"] = json!(format!(
        "{} (and at least {GRID_POINTS_PER_HARMONIC} × harmonics)",
        describe(&GRID_POINTS)
    ));
    place(props, &["segments"])?["multipleOf"] = json!(2);
    place(props, &["sample_rate"])?["description"] = json!(format!(
        "{} (and sample_rate × move_time ≤ {SAMPLES_MAX})",
        describe(&SAMPLE_RATE)
    ));
    let forms = place(schemas, &["Modes", "oneOf"])?
        .as_array_mut()
        .ok_or("Modes' oneOf is not a list")?;
    for form in forms.iter_mut().filter(|f| f["items"]["type"] == "array") {
        form["minItems"] = json!(SEGMENTS.min as u64);
        form["maxItems"] = json!(SEGMENTS.max as u64);
        form["description"] = json!("one list per segment (versine fits)");
    }
    Ok(())
}

/// `{"type": "null"}`: a member absent or null.
fn absent() -> Value {
    json!({ "type": "null" })
}

/// A member present and not null.
fn given() -> Value {
    json!({ "not": { "type": "null" } })
}

/// Exactly one of `groups` given (each group's members all given, the others' absent or
/// null): the `oneOf` of a request that names one of two or three sources.
fn exactly_one(groups: &[&[&str]]) -> Value {
    let every: Vec<&str> = groups.iter().flat_map(|g| g.iter().copied()).collect();
    let forms: Vec<Value> = groups
        .iter()
        .map(|group| {
            let props: serde_json::Map<String, Value> = every
                .iter()
                .map(|f| {
                    let v = if group.contains(f) { given() } else { absent() };
                    (f.to_string(), v)
                })
                .collect();
            json!({ "required": group, "properties": props })
        })
        .collect();
    json!(forms)
}

/// The names of `methods` as a JSON Schema condition on `method`.
fn method_in(methods: &[Method]) -> Value {
    let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
    json!({ "properties": { "method": { "enum": names } } })
}

/// The design request's rules between fields, as `if`/`then` clauses of its `allOf`
/// (`DesignRequest::validate` and the shaper's design in `shaping::design`):
/// - `max_scale` and `max_window_magnitude` only with `constrained_l2` or `l1`;
/// - `coefficients` with `given` and only with it; `l1` takes ρ ≤ `L1_RHO_MAX`;
/// - per-segment mode lists only for versine fits (and `given`), one per segment;
/// - grid_points ≥ 8 × harmonics, stated for each value of `harmonics` (a comparison of
///   two bounded integers is a list of cases);
/// - sample_rate × move_time ≤ `SAMPLES_MAX` and a shaper's move time longer than its
///   duration: comparisons of real numbers, stated as steps the rule implies (sample_rate
///   at least r: move_time at most `SAMPLES_MAX`/r; every mode at most ω: the move longer
///   than the shaper's periods × 2π/ω), so the schema never refuses what the server takes
///   and refuses most of what it does not; the exact rule is in the field's description;
/// - a shaper's impulses, (impulses per mode)^modes, at most `MAX_IMPULSES`.
fn design_rules(schemas: &mut Value) -> Result<(), String> {
    use crate::shaping::{MAX_IMPULSES, MethodKind, Shaper, defaults, limits::*};
    let fits = [Method::ClosedForm, Method::ConstrainedL2, Method::L1];
    let mut rules = vec![
        json!({
            "if": method_in(&[Method::ConstrainedL2, Method::L1]),
            "else": { "properties": { "max_scale": absent(), "max_window_magnitude": absent() } },
        }),
        json!({
            "if": method_in(&[Method::Given]),
            "then": { "required": ["coefficients"], "properties": { "coefficients": given() } },
            "else": { "properties": { "coefficients": absent() } },
        }),
        json!({
            "if": method_in(&[Method::L1]),
            "then": { "properties": { "rho": { "maximum": L1_RHO_MAX } } },
        }),
    ];
    let per_segment = json!({ "type": "array", "items": { "type": "array" } });
    let mut versine_fits = method_in(&[fits[0], fits[1], fits[2], Method::Given]);
    versine_fits["properties"]["basis"] = json!({ "const": Basis::Versine.name() });
    rules.push(json!({
        "if": versine_fits,
        "else": { "properties": { "modes": { "not": per_segment } } },
    }));
    let default_segments = SEGMENTS.required_default() as u64;
    for s in (SEGMENTS.min as u64..=SEGMENTS.max as u64).step_by(2) {
        let mut given_as =
            json!({ "required": ["segments"], "properties": { "segments": { "const": s } } });
        if s == default_segments {
            given_as = json!({ "anyOf": [given_as, { "not": { "required": ["segments"] } }] });
        }
        rules.push(json!({
            "if": given_as,
            "then": { "properties": { "modes": {
                "if": per_segment, "then": { "minItems": s, "maxItems": s },
            } } },
        }));
    }
    let per_harmonic = GRID_POINTS_PER_HARMONIC as u64;
    for h in HARMONICS.min as u64 + 1..=HARMONICS.max as u64 {
        rules.push(json!({
            "if": { "required": ["harmonics"], "properties": { "harmonics": { "minimum": h } } },
            "then": { "properties": { "grid_points": { "minimum": per_harmonic * h } } },
        }));
    }
    rules.push(json!({
        "if": { "not": { "required": ["harmonics"] } },
        "then": { "properties": { "grid_points": {
            "minimum": per_harmonic * defaults::harmonics() as u64,
        } } },
    }));
    let mut rate = SAMPLE_RATE.min;
    while rate <= SAMPLE_RATE.max {
        rules.push(json!({
            "if": { "required": ["sample_rate"], "properties": { "sample_rate": { "minimum": rate } } },
            "then": { "properties": { "move_time": { "maximum": SAMPLES_MAX / rate } } },
        }));
        rate *= 2.0;
    }
    rules.push(json!({
        "if": { "not": { "required": ["sample_rate"] } },
        "then": { "properties": { "move_time": {
            "maximum": (SAMPLES_MAX / defaults::sample_rate()).min(MOVE_TIME.max),
        } } },
    }));
    for &m in Method::ALL {
        let MethodKind::Comparator(crate::shaping::Comparator::Shaper(s)) = m.kind() else {
            continue;
        };
        let s: Shaper = s;
        let per_mode = s.impulses() as f64;
        let max_modes = (MAX_IMPULSES as f64).ln() / per_mode.ln();
        // the server counts distinct modes: the count holds for a list without repeats
        rules.push(json!({
            "if": { "allOf": [method_in(&[m]), { "properties": { "modes": { "uniqueItems": true } } }] },
            "then": { "properties": { "modes": { "maxItems": (max_modes + 1e-9).floor() as u64 } } },
        }));
        // The durations add up over the modes; ζ = 0 gives the shortest.
        let period = |w: f64| s.periods() * std::f64::consts::TAU / w;
        let default: f64 = defaults::mode_list().into_iter().map(period).sum();
        rules.push(json!({
            "if": { "allOf": [method_in(&[m]), { "not": { "required": ["modes"] } }] },
            "then": { "properties": { "move_time": { "exclusiveMinimum": default } } },
        }));
        let mut w = 1e-3;
        while w <= MODE.max {
            for step in [1.0, 2.0, 5.0] {
                let all_below = json!({
                    "required": ["modes"],
                    "properties": { "modes": {
                        "type": "array", "items": { "type": "number", "maximum": w * step },
                    } },
                });
                rules.push(json!({
                    "if": { "allOf": [method_in(&[m]), all_below] },
                    "then": { "properties": { "move_time": { "exclusiveMinimum": period(w * step) } } },
                }));
            }
            w *= 10.0;
        }
    }
    // Modes "robot" read link 2's configuration: two joints.
    rules.push(json!({
        "if": { "required": ["modes"], "properties": { "modes": { "$ref": "#/components/schemas/ModesSource" } } },
        "then": { "properties": { "displacement": { "minItems": 2, "maxItems": 2 } } },
    }));
    let request = place(schemas, &["DesignRequest"])?;
    request["allOf"] = json!(rules);
    let props = place(request, &["properties"])?;
    place(props, &["move_time"])?["description"] = json!(format!(
        "{} (an impulse shaper's move longer than the shaper: its periods × 2π/ω_d summed over the modes)",
        describe(&MOVE_TIME)
    ));
    Ok(())
}

/// The requests that take one source of several: exactly one given (absent or null
/// otherwise); a spectrum's `modes` and `window` only with a profile; a modal plant's design
/// lists its modes; an optimisation starts from a fit or given coefficients.
fn one_of_rules(schemas: &mut Value) -> Result<(), String> {
    use crate::modal::limits::MODES;
    let mut spectrum = exactly_one(&[&["design"], &["profile"]]);
    spectrum[0]["properties"]["modes"] = absent();
    spectrum[0]["properties"]["window"] = absent();
    place(schemas, &["SpectrumRequest"])?["oneOf"] = spectrum;
    for (root, groups) in [
        ("SimulationRequest", &[&["design"][..], &["trajectory"]][..]),
        ("ModalSimulationRequest", &[&["design"], &["trajectory"]]),
        ("IdentifyRequest", &[&["t", "a"], &["csv"]]),
        ("CalibrateRequest", &[&["psd_csv"], &["record"], &["psd"]]),
        ("ScoreRequest", &[&["psd"], &["identify"], &["psd_csv"]]),
    ] {
        place(schemas, &[root])?["oneOf"] = exactly_one(groups);
    }
    // A modal plant's damping and gains: one per mode.
    let per_mode: Vec<Value> = (MODES.min as u64..=MODES.max as u64)
        .map(|n| {
            let n_items = json!({ "type": "array", "minItems": n, "maxItems": n });
            json!({
                "if": { "properties": { "modes": n_items } },
                "then": { "properties": {
                    "damping": n_items,
                    "gains": { "if": { "type": "array" }, "then": n_items },
                } },
            })
        })
        .collect();
    place(schemas, &["ModalPlant"])?["allOf"] = json!(per_mode);
    let listed = json!({ "modes": { "not": { "$ref": "#/components/schemas/ModesSource" } } });
    let modal = place(
        schemas,
        &["ModalSimulationRequest", "properties", "design", "oneOf"],
    )?
    .as_array_mut()
    .ok_or("ModalSimulationRequest.design's oneOf is not a list")?;
    for form in modal.iter_mut().filter(|f| f.get("$ref").is_some()) {
        form["properties"] = listed.clone();
    }
    let start = [
        Method::ClosedForm,
        Method::ConstrainedL2,
        Method::L1,
        Method::Given,
    ];
    place(schemas, &["OptimizeRequest", "properties", "design"])?["properties"] =
        method_in(&start)["properties"].clone();
    let fitted = method_in(&start[..3])["properties"]["method"].clone();
    let moved = place(schemas, &["PrinterMove", "properties", "methods"])?;
    moved["items"] = fitted;
    moved["uniqueItems"] = json!(true);
    let calibrate = place(schemas, &["CalibrateRequest", "properties"])?;
    place(calibrate, &["shapers"])?["uniqueItems"] = json!(true);
    // A calibration computes its PSD as the printer does.
    let record = place(calibrate, &["record", "oneOf"])?
        .as_array_mut()
        .ok_or("CalibrateRequest.record's oneOf is not a list")?;
    for form in record.iter_mut().filter(|f| f.get("$ref").is_some()) {
        form["properties"] =
            json!({ "peaks": absent(), "welch": absent(), "free_decay": absent() });
    }
    Ok(())
}

/// A sweep's rules: listed modes, distinct methods, and rho_min ≤ rho_max (exact where one
/// is absent and the other is compared with its default; in steps of 1, 2, 5 per decade
/// otherwise: rho_min at least x means rho_max at least x).
fn sweep_rules(schemas: &mut Value) -> Result<(), String> {
    use crate::study::{defaults, limits::*};
    let sweep = place(schemas, &["SweepRequest"])?;
    sweep["properties"]["design"]["properties"] =
        json!({ "modes": { "not": { "$ref": "#/components/schemas/ModesSource" } } });
    place(sweep, &["properties", "methods"])?["uniqueItems"] = json!(true);
    let mut rules = vec![
        json!({
            "if": { "not": { "required": ["rho_max"] } },
            "then": { "properties": { "rho_min": { "maximum": defaults::rho_max() } } },
        }),
        json!({
            "if": { "not": { "required": ["rho_min"] } },
            "then": { "properties": { "rho_max": { "minimum": defaults::rho_min() } } },
        }),
    ];
    let mut x = 1e-9;
    while x <= RHO_MAX_FIELD.max {
        for step in [1.0, 2.0, 5.0] {
            rules.push(json!({
                "if": { "required": ["rho_min"], "properties": { "rho_min": { "minimum": x * step } } },
                "then": { "properties": { "rho_max": { "minimum": x * step } } },
            }));
        }
        x *= 10.0;
    }
    sweep["allOf"] = json!(rules);
    Ok(())
}

/// Examples of the records no schema can describe whole (times strictly increasing, columns
/// as long as the times): a decaying 25 Hz ring sampled at 400 Hz for 0.64 s, as an
/// identification's `t`, `a` and `csv`, a spectrum's profile (a bang-bang), a PSD and its
/// CSV, and a trajectory. A generator that takes a field's example where it has one sends
/// records the server reads.
fn record_examples(schemas: &mut Value) -> Result<(), String> {
    let n = 256;
    let t: Vec<f64> = (0..n).map(|k| k as f64 / 400.0).collect();
    let ring: Vec<f64> = t
        .iter()
        .map(|&x| {
            let a = (-2.0 * x).exp() * (std::f64::consts::TAU * 25.0 * x).sin();
            (a * 1e4).round() / 1e4
        })
        .collect();
    let csv: String = std::iter::once("t,a\n".to_string())
        .chain(t.iter().zip(&ring).map(|(x, a)| format!("{x},{a}\n")))
        .collect();
    let record = place(schemas, &["IdentifyRequest", "properties"])?;
    place(record, &["t"])?["examples"] = json!([t]);
    place(record, &["a"])?["examples"] = json!([[ring]]);
    place(record, &["csv"])?["examples"] = json!([csv]);
    // Column names are the record's: the example's.
    place(record, &["time_column"])?["examples"] = json!(["t"]);
    place(record, &["columns"])?["examples"] = json!([["a"]]);
    place(record, &["names"])?["examples"] = json!([["x"]]);
    // A bang-bang of 0.1 s at 100 Hz.
    let profile_t: Vec<f64> = (0..=10).map(|k| k as f64 / 100.0).collect();
    let profile_a: Vec<f64> = (0..=10)
        .map(|k| match k.cmp(&5) {
            std::cmp::Ordering::Less => 1.0,
            std::cmp::Ordering::Equal => 0.0,
            std::cmp::Ordering::Greater => -1.0,
        })
        .collect();
    let profile = place(schemas, &["SampledProfile", "properties"])?;
    place(profile, &["t"])?["examples"] = json!([profile_t]);
    place(profile, &["a"])?["examples"] = json!([profile_a]);
    // A resonance at 40 Hz, bins of 5 Hz to 200 Hz.
    let f: Vec<f64> = (0..=40).map(|k| 5.0 * k as f64).collect();
    let power: Vec<f64> = f
        .iter()
        .map(|&x| ((1.0 / (1.0 + ((x - 40.0) / 5.0).powi(2))) * 1e4).round() / 1e4)
        .collect();
    let psd_csv: String = std::iter::once("freq,psd_x,psd_y,psd_z,psd_xyz\n".to_string())
        .chain(
            f.iter()
                .zip(&power)
                .map(|(x, p)| format!("{x},{p},{p},{p},{}\n", 3.0 * p)),
        )
        .collect();
    for psd in ["Psd", "ScorePsd"] {
        let props = place(schemas, &[psd, "properties"])?;
        place(props, &["frequency_hz"])?["examples"] = json!([f]);
        place(props, &["power"])?["examples"] = json!([power]);
    }
    for root in ["CalibrateRequest", "ScoreRequest"] {
        place(schemas, &[root, "properties", "psd_csv"])?["examples"] = json!([psd_csv]);
        if root == "ScoreRequest" {
            place(schemas, &[root, "properties", "psd_column"])?["examples"] = json!(["psd_xyz"]);
        }
    }
    // A motor trajectory: rest for 0.1 s at 1 kHz, both motors.
    let traj_t: Vec<f64> = (0..=100).map(|k| k as f64 / 1000.0).collect();
    let zeros = json!([[vec![0.0; 101], vec![0.0; 101]]]);
    for trajectory in ["MotorTrajectory", "ModalTrajectory"] {
        let props = place(schemas, &[trajectory, "properties"])?;
        place(props, &["t"])?["examples"] = json!([traj_t]);
        for column in ["acceleration", "velocity", "position"] {
            place(props, &[column])?["examples"] = zeros.clone();
        }
    }
    Ok(())
}

/// The JSON Schema keywords of one field's limits: type, bounds, default, and a
/// description with the range, unit, default and reason.
fn apply_limit(schema: &mut Value, l: &FieldLimit) {
    let Some(s) = schema.as_object_mut() else {
        return;
    };
    // An optional field keeps its null.
    let nullable = s
        .get("type")
        .and_then(Value::as_array)
        .is_some_and(|t| t.iter().any(|x| x == "null"));
    let ty = if l.kind.is_integer() {
        "integer"
    } else {
        "number"
    };
    s.insert(
        "type".into(),
        if nullable {
            json!([ty, "null"])
        } else {
            json!(ty)
        },
    );
    let number = |x: f64| {
        if l.kind.is_integer() {
            json!(x as i64)
        } else {
            json!(x)
        }
    };
    s.remove("format");
    s.remove("minimum");
    s.remove("exclusiveMinimum");
    let min = if l.min_exclusive {
        "exclusiveMinimum"
    } else {
        "minimum"
    };
    s.insert(min.into(), number(l.min));
    s.insert("maximum".into(), number(l.max));
    if let Some(d) = l.default {
        s.insert("default".into(), number(d));
    }
    s.insert("description".into(), json!(describe(l)));
}

/// `(0, 600] (s), default 2: the reason`.
fn describe(l: &FieldLimit) -> String {
    let unit = if l.unit.is_empty() || l.kind == FieldKind::Count {
        String::new()
    } else {
        format!(" ({})", l.unit)
    };
    let default = l
        .default
        .map(|d| format!(", default {d}"))
        .unwrap_or_default();
    format!("{}{unit}{default}: {}", l.range(), l.reason)
}
