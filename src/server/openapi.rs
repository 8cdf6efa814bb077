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
    misses.extend(
        place(doc, &["paths", "/api/identify", "post", "parameters"])
            .and_then(identify_query_limits)
            .err(),
    );

    let schemas = match place(doc, &["components", "schemas"]) {
        Ok(schemas) => schemas,
        Err(m) => return vec![m],
    };
    // A posted PSD and a modal plant's trajectory have bounds of their own, but their types
    // are shared (an identification's PSD, the robot's trajectory): each gets its own copy,
    // the PSD one for the score and the calibration, which read it alike.
    for root in ["ScoreRequest", "CalibrateRequest"] {
        misses.extend(own_copy(schemas, root, "psd", "PostedPsd").err());
    }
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
        (
            "CalibrateRequest",
            &crate::calibrate::limits::POSTED_PSD[..],
        ),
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
    misses.extend(as_long_as(schemas).err());
    misses.extend(strictly_increasing(schemas).err());
    misses.extend(partial_robots(schemas).err());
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
    misses.extend(robot_rules(schemas).err());
    misses.extend(inertia_rules(schemas).err());
    misses.extend(sweep_copies(schemas).err());
    misses.extend(shaper_mode_floors(schemas).err());
    misses.extend(inertia_bounds(schemas).err());
    misses.extend(modal_rules(schemas).err());
    misses.extend(sensitivity_rules(schemas).err());
    misses.extend(distinct_series(schemas).err());
    misses.extend(record_examples(schemas).err());
    // Last: the routes' bodies copy requests with their limits applied.
    misses.extend(design_route_request(doc).err());
    misses.extend(
        place(doc, &["components", "schemas"])
            .and_then(default_robot_ratio)
            .err(),
    );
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
    // A design simulated on the robot moves its two joints.
    route["allOf"]
        .as_array_mut()
        .ok_or("DesignRequest's allOf is not a list")?
        .push(json!({
            "if": { "required": ["output"], "properties": { "output": {
                "required": ["simulation"], "properties": { "simulation": given() },
            } } },
            "then": { "properties": { "displacement": { "minItems": 2, "maxItems": 2 } } },
        }));
    route_robot_shapers(&mut route)?;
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

/// A design's modes `"robot"` on `POST /api/design` read the default robot, unless
/// `output.simulation` names the robot (`server::design`): in each shaper's branch, the
/// floors of listed modes ([`shaper_mode_floors`]) take lists only, and two forms join
/// them: modes `"robot"` without `output.simulation`, the move longer than the shaper on the
/// default robot's modes ([`robot_shaper_durations`]); and modes `"robot"` with it, free.
fn route_robot_shapers(route: &mut Value) -> Result<(), String> {
    let durations = robot_shaper_durations()?;
    let branches = route["allOf"][0]["oneOf"]
        .as_array_mut()
        .ok_or("DesignRequest's allOf[0] is not the oneOf of methods")?;
    let mut found = 0;
    for longer in durations["anyOf"].as_array().into_iter().flatten().skip(1) {
        let method = &longer["properties"]["method"]["const"];
        let branch = branches
            .iter_mut()
            .find(|b| b["properties"]["method"]["const"] == *method)
            .ok_or(format!("no design branch for {method}"))?;
        let forms = branch["anyOf"]
            .as_array_mut()
            .ok_or(format!("the {method} branch has no anyOf"))?;
        for form in forms.iter_mut() {
            // The floors' forms (the default modes' form has `modes` absent).
            if let Some(modes) = form["properties"]
                .get_mut("modes")
                .filter(|m| m.get("items").is_some())
            {
                modes["type"] = json!("array");
            }
        }
        let mut required = vec![json!("modes")];
        required.extend(longer["required"].as_array().cloned().unwrap_or_default());
        forms.push(json!({
            "required": required,
            "properties": {
                "modes": robot_modes(),
                "move_time": longer["properties"]["move_time"],
                "output": { "properties": { "simulation": absent() } },
            },
        }));
        forms.push(json!({
            "required": ["modes", "output"],
            "properties": {
                "modes": robot_modes(),
                "output": { "required": ["simulation"], "properties": { "simulation": given() } },
            },
        }));
        found += 1;
    }
    if found > 0 {
        Ok(())
    } else {
        Err("no shaper's duration on the default robot".into())
    }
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
        bound_parameter(p, &limit);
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

/// `POST /api/identify`'s query settings take the limits of the request fields they stand
/// for (`segment` is `welch.segment`).
fn identify_query_limits(parameters: &mut Value) -> Result<(), String> {
    let parameters = parameters
        .as_array_mut()
        .ok_or("the /api/identify parameters are not a list")?;
    let bounded = super::identify::SETTING_PATHS
        .iter()
        .filter_map(|(name, path)| {
            let limit = crate::identify::limits::IDENTIFY
                .iter()
                .find(|l| l.field == *path)?;
            Some((*name, limit))
        });
    for (name, limit) in bounded {
        let p = parameters
            .iter_mut()
            .find(|p| p["name"] == name)
            .ok_or_else(|| format!("no /api/identify parameter {name}"))?;
        bound_parameter(p, limit);
    }
    Ok(())
}

/// A query parameter's schema bounded by `limit`, and its description saying so.
fn bound_parameter(p: &mut Value, limit: &FieldLimit) {
    let what = p["description"].as_str().unwrap_or_default().to_string();
    apply_limit(&mut p["schema"], limit);
    if let Some(s) = p["schema"].as_object_mut() {
        s.remove("description");
    }
    p["description"] = json!(format!("{what} {}", describe(limit)).trim().to_string());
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

/// An optimisation's `robust.robots`: each a partial robot section merged over `robot`, so
/// the robot's fields with their bounds and no other, without their defaults (an absent
/// field is `robot`'s) or the rules between them (p3's bound holds for the merged robot).
fn partial_robots(schemas: &mut Value) -> Result<(), String> {
    let mut props = place(schemas, &["RobotParams", "properties"])?.clone();
    for field in props
        .as_object_mut()
        .into_iter()
        .flat_map(|p| p.values_mut())
    {
        if let Some(f) = field.as_object_mut() {
            f.remove("default");
        }
    }
    *place(schemas, &["Robust", "properties", "robots", "items"])? =
        json!({ "type": "object", "additionalProperties": false, "properties": props });
    Ok(())
}

/// Lists as long as another: a JSON record's channels as `t`, a posted PSD's `power` as
/// its `frequency_hz`; each within the other's count. A posted trajectory's times within
/// their count (`robot::trajectory`), and a PSD's power not every bin zero (a spectrum
/// with some power).
fn as_long_as(schemas: &mut Value) -> Result<(), String> {
    use crate::identify::limits::{BINS, SAMPLES};
    for (path, min, max) in [
        (
            &["IdentifyRequest", "properties", "a", "items"][..],
            SAMPLES.min as usize,
            SAMPLES.max as usize,
        ),
        (
            &["PostedPsd", "properties", "power"][..],
            BINS.min as usize,
            BINS.max as usize,
        ),
        (
            &["MotorTrajectory", "properties", "t"][..],
            2,
            crate::robot::defaults::TRAJECTORY_SAMPLES_MAX,
        ),
    ] {
        let list = place(schemas, path)?;
        list["minItems"] = json!(min);
        list["maxItems"] = json!(max);
    }
    place(schemas, &["PostedPsd", "properties", "power"])?["not"] =
        json!({ "items": { "const": 0 } });
    Ok(())
}

/// Lists that strictly increase (a record's and a trajectory's times, a posted profile's, a
/// posted PSD's bins): their items distinct, the share of the rule JSON Schema can state.
fn strictly_increasing(schemas: &mut Value) -> Result<(), String> {
    for (root, field) in [
        ("IdentifyRequest", "t"),
        ("PostedPsd", "frequency_hz"),
        ("SampledProfile", "t"),
        ("MotorTrajectory", "t"),
        ("ModalTrajectory", "t"),
    ] {
        place(schemas, &[root, "properties", field])?["uniqueItems"] = json!(true);
    }
    Ok(())
}

/// Relations between the design request's fields, stated where JSON Schema can (segments
/// even, per-segment lists as many as segments at most) and described where it cannot
/// compare fields (grid_points ≥ 8 × harmonics).
fn design_relations(schemas: &mut Value) -> Result<(), String> {
    use limits::*;
    let props = place(schemas, &["DesignRequest", "properties"])?;
    place(props, &["grid_points"])?["description"] = json!(format!(
        "{} (and at least {GRID_POINTS_PER_HARMONIC} × harmonics, but for a comparator: bang_bang, polynomial, an impulse shaper)",
        describe(&GRID_POINTS)
    ));
    place(props, &["segments"])?["multipleOf"] = json!(2);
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

/// Modes `"robot"`, as a condition: the value itself, not a `$ref` to `ModesSource`
/// (schemathesis cannot negate a reference in its canonical form).
fn robot_modes() -> Value {
    json!({ "const": crate::shaping::ModesSource::Robot.name() })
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

/// The design request's rules between fields, in its `allOf` (`DesignRequest::validate` and
/// the shaper's design in `shaping::design`), kept to a few cases so that a generator
/// working from the schema's disjunctive form (schemathesis, via jsonschema_rs's canonical
/// form, which gives up past about a hundred cases per object) can follow them:
/// - one `oneOf` branch per `method`: `max_scale` and `max_window_magnitude` only with
///   `constrained_l2` or `l1`; `coefficients` with `given` and only with it; per-segment mode lists only for versine fits (and `given`); a shaper's
///   impulses, (impulses per mode)^modes, at most `MAX_IMPULSES`, and its move longer than
///   it with the default modes (so `move_time` given where the default is too short);
/// - `given`'s coefficients at least `harmonics` (the default's, when it is absent), and
///   not all zero;
/// - grid_points ≥ 8 × harmonics as a few steps the rule implies (harmonics at least h:
///   grid_points at least 8h), so the schema never refuses what the server takes (but a
///   comparator's grid, which the server does not hold to harmonics); the exact rule is in
///   the field's description;
/// - modes `"robot"` read link 2's configuration: two joints.
fn design_rules(schemas: &mut Value) -> Result<(), String> {
    use crate::shaping::{MAX_IMPULSES, MethodKind, defaults, limits::*};
    let per_segment = json!({ "type": "array", "items": { "type": "array" } });
    let mut branches = Vec::new();
    for &m in Method::ALL {
        let mut props = json!({ "method": { "const": m.name() } });
        let mut required = vec!["method"];
        if !matches!(m, Method::ConstrainedL2 | Method::L1) {
            props["max_scale"] = absent();
            props["max_window_magnitude"] = absent();
        }
        if m == Method::Given {
            // Not all zero (the schema's share of a sum that is not 0).
            props["coefficients"] = json!({ "not": { "items": { "const": 0 } } });
            required.push("coefficients");
        } else {
            props["coefficients"] = absent();
        }
        let mut branch = json!({ "required": required });
        if m.is_fit() || m == Method::Given {
            let versine = json!({ "required": ["basis"], "properties": { "basis": { "const": Basis::Versine.name() } } });
            branch["anyOf"] =
                json!([versine, { "properties": { "modes": { "not": per_segment } } }]);
        } else {
            props["modes"] = json!({ "not": per_segment });
        }
        if let MethodKind::Comparator(crate::shaping::Comparator::Shaper(s)) = m.kind() {
            let per_mode = s.impulses() as f64;
            let max_modes = ((MAX_IMPULSES as f64).ln() / per_mode.ln() + 1e-9).floor() as u64;
            // The server counts distinct modes: the count holds for a list without repeats.
            props["modes"]["if"] = json!({ "type": "array", "uniqueItems": true });
            props["modes"]["then"] = json!({ "maxItems": max_modes });
            // The durations add up over the default modes; ζ = 0 gives the shortest.
            let shortest: f64 = defaults::mode_list()
                .into_iter()
                .map(|w| s.periods() * std::f64::consts::TAU / w)
                .sum();
            // ω_d = ω √(1 − ζ²) lengthens it: steps of ζ, each interval [z, next) stating the
            // duration at z, which every ζ in it exceeds.
            let mut longer =
                json!({ "properties": { "move_time": { "exclusiveMinimum": shortest } } });
            if shortest >= defaults::move_time() {
                longer["required"] = json!(["move_time"]);
            }
            branch["anyOf"] = json!([{ "required": ["modes"] }, longer]);
        }
        if m == Method::Given {
            // At least `harmonics` of them (exactly, or segments × harmonics for the versine).
            branch["if"] = json!({ "not": { "required": ["harmonics"] } });
            branch["then"] = json!({ "properties": { "coefficients": {
                "minItems": defaults::harmonics(),
            } } });
        }
        branch["properties"] = props;
        branches.push(branch);
    }
    let mut rules = vec![json!({ "oneOf": branches })];
    let per_harmonic = GRID_POINTS_PER_HARMONIC as u64;
    let default_harmonics = defaults::harmonics() as u64;
    // At least the default (or absent): at least 8 × the default; then steps. Stricter than
    // the server for the comparators, which need no floor by harmonics: with their methods
    // left out of the `if`, schemathesis's canonical form gave up on the design, simulate
    // and sweep routes (docs/api.md).
    rules.push(json!({
        "if": { "properties": { "harmonics": { "minimum": default_harmonics } } },
        "then": { "properties": { "grid_points": { "minimum": per_harmonic * default_harmonics } } },
    }));
    let most = HARMONICS.max as u64;
    rules.push(json!({
        "if": { "required": ["harmonics"], "properties": { "harmonics": { "minimum": most } } },
        "then": { "properties": { "grid_points": { "minimum": per_harmonic * most } } },
    }));
    // Modes "robot" read link 2's configuration: two joints.
    rules.push(json!({
        "if": { "required": ["modes"], "properties": { "modes": robot_modes() } },
        "then": { "properties": { "displacement": { "minItems": 2, "maxItems": 2 } } },
    }));
    let request = place(schemas, &["DesignRequest"])?;
    request["allOf"] = json!(rules);
    let props = place(request, &["properties"])?;
    place(props, &["move_time"])?["description"] = json!(format!(
        "{} (an impulse shaper's move longer than the shaper: its periods × 2π/ω_d summed over the modes, ω_d = ω √(1 − ζ²))",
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
    let listed = json!({ "modes": { "not": robot_modes() } });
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

/// The ρ at which a sweep's rho_min ≤ rho_max is stated in intervals (`sweep_rules`).
const RHO_STEPS: [f64; 5] = [1e-2, 1.0, 1e2, 1e4, 1e6];

/// A sweep's rules: listed modes, distinct methods, coefficients when it sweeps `given` (and
/// only then), `simulate` for the least residual vibration, per-segment mode lists and caps
/// only with methods that take them (the design is checked once per swept method), and
/// rho_min ≤ rho_max (exact where one is absent and the other is compared with its
/// default; in intervals of [`RHO_STEPS`] otherwise: rho_min in [x, next) means rho_max at
/// least x).
fn sweep_rules(schemas: &mut Value) -> Result<(), String> {
    use crate::study::defaults;
    let sweep = place(schemas, &["SweepRequest"])?;
    sweep["properties"]["design"]["properties"] = json!({ "modes": { "not": robot_modes() } });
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
    // Both given: intervals of rho_min, each stating rho_max at least the interval's start
    // (one form each, no negation: the generator's case budget, see `design_rules`).
    let mut intervals =
        vec![json!({ "properties": { "rho_min": { "exclusiveMaximum": RHO_STEPS[0] } } })];
    for (i, &x) in RHO_STEPS.iter().enumerate() {
        let mut rho_min = json!({ "minimum": x });
        if let Some(&next) = RHO_STEPS.get(i + 1) {
            rho_min["exclusiveMaximum"] = json!(next);
        }
        intervals.push(json!({
            "required": ["rho_min"],
            "properties": { "rho_min": rho_min, "rho_max": { "minimum": x } },
        }));
    }
    rules.push(json!({ "anyOf": intervals }));
    // The design is checked once per swept method: per-segment mode lists need fits (or
    // given coefficients), caps need constrained_l2 or l1.
    let per_segment = json!({ "type": "array", "items": { "type": "array" } });
    let fits = [
        Method::ClosedForm,
        Method::ConstrainedL2,
        Method::L1,
        Method::Given,
    ];
    rules.push(json!({
        "if": { "required": ["design"], "properties": { "design": {
            "required": ["modes"], "properties": { "modes": per_segment },
        } } },
        "then": { "properties": { "methods": { "items": method_in(&fits)["properties"]["method"] } } },
    }));
    let capped = Method::ALL
        .iter()
        .copied()
        .filter(|m| m.takes_caps())
        .collect::<Vec<_>>();
    rules.push(json!({
        "if": { "required": ["design"], "properties": { "design": {
            "anyOf": [{ "required": ["max_scale"] }, { "required": ["max_window_magnitude"] }],
        } } },
        "then": { "properties": { "methods": { "items": method_in(&capped)["properties"]["method"] } } },
    }));
    // A sweep over `given` sweeps the design's coefficients; one over other methods has none.
    rules.push(json!({
        "if": { "required": ["methods"], "properties": { "methods": { "type": "array" } } },
        "then": {
            "if": { "properties": { "methods": { "contains": { "const": Method::Given.name() } } } },
            "then": { "properties": { "design": {
                "required": ["coefficients"], "properties": { "coefficients": given() },
            } } },
            "else": { "properties": { "design": { "properties": { "coefficients": absent() } } } },
        },
    }));
    // The residual vibration is simulated.
    rules.push(json!({
        "if": { "required": ["target"], "properties": { "target": {
            "required": ["kind"], "properties": { "kind": { "const": "least_residual_vibration" } },
        } } },
        "then": { "required": ["simulate"], "properties": { "simulate": { "const": true } } },
    }));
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
    for psd in ["Psd", "PostedPsd"] {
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
    // A motor trajectory: rest for 0.1 s at 1 kHz, both motors; a modal plant's, a bang-bang
    // of ±1 rad/s² over those 0.1 s (a command at rest has no default settling tolerance).
    let traj_t: Vec<f64> = (0..=100).map(|k| k as f64 / 1000.0).collect();
    let zeros = json!([[vec![0.0; 101], vec![0.0; 101]]]);
    let props = place(schemas, &["MotorTrajectory", "properties"])?;
    place(props, &["t"])?["examples"] = json!([traj_t]);
    for column in ["acceleration", "velocity", "position"] {
        place(props, &[column])?["examples"] = zeros.clone();
    }
    let half = 0.05;
    let bang: Vec<[f64; 3]> = traj_t
        .iter()
        .map(|&t| {
            let (a, v, p) = if t < half {
                (1.0, t, t * t / 2.0)
            } else {
                let s = t - half;
                (-1.0, half - s, half * half / 2.0 + half * s - s * s / 2.0)
            };
            // Rounded to 1e-9, so the example reads back as written.
            let r = |x: f64| (x * 1e9).round() / 1e9;
            [r(a), r(v), r(p)]
        })
        .collect();
    let props = place(schemas, &["ModalTrajectory", "properties"])?;
    place(props, &["t"])?["examples"] = json!([traj_t]);
    for (i, column) in ["acceleration", "velocity", "position"]
        .into_iter()
        .enumerate()
    {
        let c: Vec<f64> = bang.iter().map(|x| x[i]).collect();
        place(props, &[column])?["examples"] = json!([[c.clone(), c]]);
    }
    Ok(())
}

/// `then` of a rule on the request's design (the field `design`, or every item of `designs`).
fn on_designs(designs: &str, design: Value) -> Value {
    if designs == "designs" {
        json!({ "properties": { "designs": { "items": design } } })
    } else {
        json!({ "properties": { designs: design } })
    }
}

/// The rules between the sections of the requests that simulate a design on the robot
/// (`robot::simulate` and the parameters' `validate`), stated where JSON Schema can and as
/// implied steps where they compare numbers:
/// - the design moves the robot's two joints: `displacement` of 2; it is for the robot's
///   belt ratio (one: a side without `gear_ratio` takes the other's, `robot::share_belt_ratio`,
///   so nothing to state);
/// - `controller.filter_cutoff_hz` and `simulation.accelerometer_bandwidth_hz` at most
///   0.45 × `controller.sample_rate`: exact against the default rate when it is absent; the
///   cut-off given below the rate whose 0.45 is the default cut-off (60 / 0.45 Hz), and in
///   steps otherwise (sample_rate at most r: the cut-off at most 0.45 r), the
///   bandwidth described (the
///   generator's case budget, see `design_rules`);
/// - `simulation.duration` past the move's end (`move_time`): exact against the default
///   move time when that is absent (an absent duration is past any move: its default is
///   the move's end + 4 s).
fn robot_rules(schemas: &mut Value) -> Result<(), String> {
    use robot_limits::{FILTER_CUTOFF_HZ, SAMPLE_RATE};
    let two_joints = json!({ "properties": { "displacement": { "minItems": 2, "maxItems": 2 } } });
    let default_rate = SAMPLE_RATE.required_default();
    let move_time = crate::shaping::defaults::move_time();
    // The controller's own rule. Below the rate whose 0.45 is the default cut-off, the
    // default is refused: the cut-off is given, at most that default; then steps.
    let default_cutoff = FILTER_CUTOFF_HZ.required_default();
    let mut controller = vec![
        json!({
            "if": { "not": { "required": ["sample_rate"] } },
            "then": { "properties": { "filter_cutoff_hz": { "maximum": 0.45 * default_rate } } },
        }),
        json!({
            "if": { "required": ["sample_rate"], "properties": { "sample_rate": { "exclusiveMaximum": default_cutoff / 0.45 } } },
            "then": { "required": ["filter_cutoff_hz"], "properties": { "filter_cutoff_hz": { "maximum": default_cutoff } } },
        }),
    ];
    for rate in [default_rate, 1e4] {
        controller.push(json!({
            "if": { "required": ["sample_rate"], "properties": { "sample_rate": { "maximum": rate } } },
            "then": { "properties": { "filter_cutoff_hz": { "maximum": 0.45 * rate } } },
        }));
    }
    place(schemas, &["ControllerParams"])?["allOf"] = json!(controller);
    let with_rate = |rate: Value| json!({ "properties": { "controller": rate } });
    let rate_at_most = |rate: Value| {
        let mut given = with_rate(
            json!({ "required": ["sample_rate"], "properties": { "sample_rate": rate } }),
        );
        given["required"] = json!(["controller"]);
        given
    };
    let bandwidth = |rule: Value| {
        json!({ "properties": { "simulation": { "properties": {
        "accelerometer_bandwidth_hz": rule,
    } } } })
    };
    // The accelerometer's bandwidth against the controller's rate, as the cut-off's: exact
    // when the rate is absent; below the rate whose 0.45 is the default bandwidth, the
    // default is refused: the bandwidth given (or null), at most that default; then steps.
    let default_bandwidth = robot_limits::ACCELEROMETER_BANDWIDTH_HZ.required_default();
    let mut sections = vec![
        json!({
            "if": with_rate(json!({ "not": { "required": ["sample_rate"] } })),
            "then": bandwidth(json!({ "maximum": 0.45 * default_rate })),
        }),
        json!({
            "if": rate_at_most(json!({ "exclusiveMaximum": default_bandwidth / 0.45 })),
            "then": {
                "required": ["simulation"],
                "properties": { "simulation": {
                    "required": ["accelerometer_bandwidth_hz"],
                    "properties": { "accelerometer_bandwidth_hz": { "maximum": default_bandwidth } },
                } },
            },
        }),
    ];
    let slowest = SAMPLE_RATE.min;
    for rate in [2.0 * slowest, slowest] {
        sections.push(json!({
            "if": rate_at_most(json!({ "maximum": rate })),
            "then": bandwidth(json!({ "maximum": 0.45 * rate })),
        }));
    }
    for (root, designs) in [
        ("SimulationRequest", "design"),
        ("OptimizeRequest", "design"),
        ("RobustnessRequest", "designs"),
    ] {
        let mut rules = sections.clone();
        // A robustness study's nominal robot is every design's machine: without its own
        // `gear_ratio`, the default's is each design's (`RobustnessRequest`'s `OneMachine`).
        if root == "RobustnessRequest" {
            let ratio = robot_limits::GEAR_RATIO.required_default();
            rules.push(json!({
                "if": { "properties": { "robot": { "not": { "required": ["gear_ratio"] } } } },
                "then": on_designs(designs, json!({ "properties": {
                    "gear_ratio": { "const": ratio },
                } })),
            }));
        }
        // An optimisation's design, when absent, is the benchmark's (the default move time).
        let required = if root == "OptimizeRequest" {
            json!(["simulation"])
        } else {
            json!(["simulation", designs])
        };
        rules.push(json!({
            "if": {
                "required": required,
                "properties": {
                    "simulation": { "required": ["duration"] },
                    designs: if designs == "designs" {
                        json!({ "contains": { "not": { "required": ["move_time"] } } })
                    } else {
                        json!({ "type": "object", "not": { "required": ["move_time"] } })
                    },
                },
            },
            "then": { "properties": { "simulation": { "properties": {
                "duration": { "exclusiveMinimum": move_time },
            } } } },
        }));
        let request = place(schemas, &[root])?;
        request["allOf"] = json!(rules);
        let field = place(request, &["properties", designs])?;
        let design = if designs == "designs" {
            place(field, &["items"])?
        } else if let Some(forms) = field.get_mut("oneOf").and_then(Value::as_array_mut) {
            forms
                .iter_mut()
                .find(|f| f.get("$ref").is_some())
                .ok_or(format!("{root}.{designs} refers to no design"))?
        } else {
            field
        };
        let props = design
            .as_object_mut()
            .ok_or(format!("{root}.{designs} is not a schema"))?
            .entry("properties")
            .or_insert_with(|| json!({}));
        props["displacement"] = two_joints["properties"]["displacement"].clone();
    }
    place(
        schemas,
        &["ControllerParams", "properties", "filter_cutoff_hz"],
    )?["description"] = json!(format!(
        "{} (and at most 0.45 × sample_rate)",
        describe(&FILTER_CUTOFF_HZ)
    ));
    // A sweep that simulates: two joints, and each side's belt ratio the default when the
    // other's is absent. The server shares a ratio stated on one side
    // (`robot::share_belt_ratio`), so these rules are stricter than it; without them
    // schemathesis (4.32.5) cannot generate for the sweep at all (docs/api.md).
    let ratio = robot_limits::GEAR_RATIO.required_default();
    place(schemas, &["SweepRequest", "allOf"])?
        .as_array_mut()
        .ok_or("SweepRequest's allOf is not a list")?
        .push(json!({
            "if": { "required": ["simulate"], "properties": { "simulate": { "const": true } } },
            "then": {
                "properties": { "design": two_joints.clone() },
                "allOf": [
                    {
                        "if": { "properties": { "robot": { "not": { "required": ["gear_ratio"] } } } },
                        "then": { "properties": { "design": { "properties": { "gear_ratio": { "const": ratio } } } } },
                    },
                    {
                        "if": { "properties": { "design": { "not": { "required": ["gear_ratio"] } } } },
                        "then": { "properties": { "robot": { "properties": { "gear_ratio": { "const": ratio } } } } },
                    },
                ],
            },
        }));
    Ok(())
}

/// Modes `"robot"` of a design with no robot section read the default robot, whose belt
/// ratio the design must have (`robot::resolve_segment_modes`), and whose modes an impulse
/// shaper's move must outlast ([`robot_shaper_durations`]): the spectrum's, the
/// sensitivity's and the score's design.
fn default_robot_ratio(schemas: &mut Value) -> Result<(), String> {
    let rule = json!({
        "if": { "required": ["design"], "properties": { "design": {
            "required": ["modes"], "properties": { "modes": robot_modes() },
        } } },
        "then": { "properties": { "design": { "properties": {
            "gear_ratio": { "const": robot_limits::GEAR_RATIO.required_default() },
        } } } },
    });
    let shapers = robot_shaper_durations()?;
    for root in ["SpectrumRequest", "SensitivityRequest", "ScoreRequest"] {
        let request = place(schemas, &[root])?;
        place(request, &["properties", "design"])?;
        let longer = json!({
            "if": { "required": ["design"], "properties": { "design": {
                "required": ["modes"], "properties": { "modes": robot_modes() },
            } } },
            "then": { "properties": { "design": shapers.clone() } },
        });
        match request.get_mut("allOf").and_then(Value::as_array_mut) {
            Some(rules) => rules.extend([rule.clone(), longer]),
            None => request["allOf"] = json!([rule, longer]),
        }
    }
    Ok(())
}

/// An impulse shaper's move longer than the shaper on the default robot's modes `"robot"`
/// (one list at the move's mid-time, `robot::resolve_segment_modes`): one form per shaper,
/// `move_time` above its periods × 2π Σ 1/ω over the two modes, at the configuration θ2
/// that makes the sum least (on a grid of θ2 over a period, less 1 % for the points between;
/// ζ = 0, the shortest). The other methods: one form.
fn robot_shaper_durations() -> Result<Value, String> {
    use crate::robot::{ControllerParams, RobotParams, mode_table};
    use crate::shaping::{Comparator, MethodKind};
    let theta2: Vec<f64> = (0..=180)
        .map(|k| k as f64 * std::f64::consts::PI / 90.0)
        .collect();
    let table = mode_table(
        &RobotParams::default(),
        &ControllerParams::default(),
        &theta2,
    )
    .map_err(|e| format!("the default robot's modes: {e}"))?;
    let least = table
        .iter()
        .map(|m| m.damped.iter().map(|w| 1.0 / w).sum::<f64>())
        .fold(f64::INFINITY, f64::min)
        * 0.99;
    let mut others = Vec::new();
    let mut forms = Vec::new();
    for &m in Method::ALL {
        let MethodKind::Comparator(Comparator::Shaper(s)) = m.kind() else {
            others.push(m);
            continue;
        };
        let at_least = s.periods() * std::f64::consts::TAU * least;
        let mut form = json!({ "properties": {
            "method": { "const": m.name() },
            "move_time": { "exclusiveMinimum": at_least },
        } });
        if at_least >= crate::shaping::defaults::move_time() {
            form["required"] = json!(["move_time"]);
        }
        forms.push(form);
    }
    forms.insert(0, method_in(&others));
    Ok(json!({ "anyOf": forms }))
}

/// The robot's inertia matrix positive definite at every θ2 (`RobotParams::validate`: p1 p2
/// − p3² > p2 m14²/m44, thesis eq. 2.8), a relation of six fields, stated as the bound on p3
/// it implies (m14²/m44 ≥ 0, so p3² < p1 p2): with p1 and p2 absent, p3 below √ of their
/// defaults' product; with p2 absent, below √(the table's largest p1 × p2's default). The
/// sweep's robot keeps these two (`sweep_copies`); the others' gain a third
/// ([`inertia_bounds`]); the relation to a given p1 and p2, and to j4, j6 and the belt
/// ratio, is in p3's description.
fn inertia_rules(schemas: &mut Value) -> Result<(), String> {
    let d = crate::robot::RobotParams::default();
    let absent = |fields: &[&str]| {
        let any: Vec<Value> = fields.iter().map(|f| json!({ "required": [f] })).collect();
        json!({ "not": { "anyOf": any } })
    };
    let below = |x: f64| json!({ "properties": { "p3": { "exclusiveMaximum": x } } });
    place(schemas, &["RobotParams"])?["allOf"] = json!([
        { "if": absent(&["p1", "p2"]), "then": below((d.p1 * d.p2).sqrt()) },
        { "if": absent(&["p2"]), "then": below((robot_limits::P1.max * d.p2).sqrt()) },
    ]);
    Ok(())
}

/// The sweep's design and robot as they are before [`shaper_mode_floors`] and
/// [`inertia_bounds`]: a sweep's schema outgrows the generator with either (its one
/// `oneOf` of methods, its `if`/`then` on `methods`, `simulate` and ρ already multiply the
/// cases; see `design_rules`), so it keeps the rules it had, which state less.
fn sweep_copies(schemas: &mut Value) -> Result<(), String> {
    own_copy(schemas, "SweepRequest", "design", "SweepDesignRequest")?;
    own_copy(schemas, "SweepRequest", "robot", "SweepRobotParams")
}

/// An impulse shaper's listed modes against its move (`shaping::design`: the move longer
/// than periods × 2π Σ 1/ω_d, ω_d ≤ ω): each mode's own term is shorter than the move, so
/// every mode is above periods × 2π / T, with T the default move time when `move_time` is
/// absent and at most `MOVE_TIME.max` (60 s) when it is given. Floors the check implies,
/// one `anyOf` form each beside the default modes' form (now for `modes` absent only; an
/// interval of `move_time` a form
/// outgrew the generator on the design route); the sum over several modes is in
/// `move_time`'s description.
fn shaper_mode_floors(schemas: &mut Value) -> Result<(), String> {
    use crate::shaping::{Comparator, MethodKind, defaults, limits::MOVE_TIME};
    let branches = place(schemas, &["DesignRequest", "allOf"])?
        .get_mut(0)
        .and_then(|r| r.get_mut("oneOf"))
        .and_then(Value::as_array_mut)
        .ok_or("DesignRequest's allOf[0] is not the oneOf of methods")?;
    let mut found = 0;
    for branch in branches {
        let name = branch["properties"]["method"]["const"].clone();
        let Some(m) = Method::ALL.iter().find(|m| name == m.name()) else {
            return Err(format!("a design branch of no method: {name}"));
        };
        let MethodKind::Comparator(Comparator::Shaper(s)) = m.kind() else {
            continue;
        };
        let floor = |t: f64| json!({ "items": { "exclusiveMinimum": s.periods() * std::f64::consts::TAU / t } });
        let listed = [
            json!({ "required": ["modes"], "properties": {
                "move_time": absent(), "modes": floor(defaults::move_time()),
            } }),
            json!({ "required": ["modes", "move_time"], "properties": {
                "modes": floor(MOVE_TIME.max),
            } }),
        ];
        let forms = branch["anyOf"]
            .as_array_mut()
            .ok_or(format!("the {name} branch has no anyOf"))?;
        let at = forms
            .iter()
            .position(|f| *f == json!({ "required": ["modes"] }))
            .ok_or(format!("the {name} branch has no form of listed modes"))?;
        forms.splice(at..=at, listed);
        // The default modes' form is for the default modes: `modes` absent.
        for form in forms.iter_mut() {
            if form["properties"].get("modes").is_none() {
                form["properties"]["modes"] = absent();
            }
        }
        found += 1;
    }
    let shapers = Method::ALL
        .iter()
        .filter(|m| matches!(m.kind(), MethodKind::Comparator(Comparator::Shaper(_))))
        .count();
    if found == shapers {
        Ok(())
    } else {
        Err(format!("{found} of the {shapers} shaper branches found"))
    }
}

/// [`inertia_rules`] with the third bound the relation implies: with p1 absent, p3 below
/// √(p1's default × the table's largest p2). As `anyOf` forms (by which of p1 and p2 are
/// given), no negation.
fn inertia_bounds(schemas: &mut Value) -> Result<(), String> {
    let d = crate::robot::RobotParams::default();
    let below = |given: &[&str], x: f64| json!({ "required": given, "properties": { "p3": { "exclusiveMaximum": x } } });
    place(schemas, &["RobotParams"])?["allOf"] = json!([{ "anyOf": [
        below(&[], (d.p1 * d.p2).sqrt()),
        below(&["p1"], (robot_limits::P1.max * d.p2).sqrt()),
        below(&["p2"], (d.p1 * robot_limits::P2.max).sqrt()),
        { "required": ["p1", "p2"] },
    ] }]);
    Ok(())
}

/// A modal plant's modes below the command's Nyquist frequency π × sample_rate (a design's;
/// exact against the default rate when it is absent, steps otherwise: sample_rate at most r,
/// every mode below π r), and the simulated time past the move (exact against the default
/// move time when it is absent). A posted trajectory's rate and end are its own: described.
fn modal_rules(schemas: &mut Value) -> Result<(), String> {
    use crate::shaping::{defaults, limits::SAMPLE_RATE};
    let pi = std::f64::consts::PI;
    let below = |w: f64| json!({ "properties": { "plant": { "properties": { "modes": { "items": { "exclusiveMaximum": w } } } } } });
    let design_without = |field: &str| json!({ "required": ["design"], "properties": { "design": { "type": "object", "not": { "required": [field] } } } });
    let mut rules = vec![
        json!({ "if": design_without("sample_rate"), "then": below(pi * defaults::sample_rate()) }),
    ];
    for rate in [1e4, SAMPLE_RATE.max] {
        rules.push(json!({
            "if": { "required": ["design"], "properties": { "design": {
                "type": "object", "required": ["sample_rate"],
                "properties": { "sample_rate": { "maximum": rate } },
            } } },
            "then": below(pi * rate),
        }));
    }
    let mut short = design_without("move_time");
    short["required"] = json!(["design", "simulation"]);
    short["properties"]["simulation"] = json!({ "required": ["duration"] });
    rules.push(json!({
        "if": short,
        "then": { "properties": { "simulation": { "properties": {
            "duration": { "exclusiveMinimum": defaults::move_time() },
        } } } },
    }));
    let request = place(schemas, &["ModalSimulationRequest"])?;
    request["allOf"] = json!(rules);
    // A plant below the Nyquist frequency of the trajectory examples (1 kHz) and of a design
    // at the default rate: the relation to a posted trajectory's rate no schema states.
    place(request, &["properties", "plant"])?["examples"] = json!([{
        "kind": "modal", "modes": [25.0, 60.0], "damping": [0.02, 0.05],
    }]);
    Ok(())
}

/// A sensitivity's ratio_min < ratio_max, exact against the other's default when one is
/// absent, a step at 1 otherwise.
fn sensitivity_rules(schemas: &mut Value) -> Result<(), String> {
    use crate::shaping::SensitivityRequest;
    let d: SensitivityRequest = serde_json::from_value(json!({
        "design": { "basis": Basis::Versine.name(), "method": Method::L1.name() },
    }))
    .map_err(|e| format!("a sensitivity request of defaults: {e}"))?;
    let request = place(schemas, &["SensitivityRequest"])?;
    request["allOf"] = json!([
        // ratio_min < ratio_max: exact against the other's default, a step at 1 otherwise.
        {
            "if": { "not": { "required": ["ratio_min"] } },
            "then": { "properties": { "ratio_max": { "exclusiveMinimum": d.ratio_min } } },
        },
        {
            "if": { "not": { "required": ["ratio_max"] } },
            "then": { "properties": { "ratio_min": { "exclusiveMaximum": d.ratio_max } } },
        },
        {
            "if": { "required": ["ratio_min"], "properties": { "ratio_min": { "minimum": 1.0 } } },
            "then": { "properties": { "ratio_max": { "exclusiveMinimum": 1.0 } } },
        },
    ]);
    Ok(())
}

/// Each `series` selection names a series at most once.
fn distinct_series(schemas: &mut Value) -> Result<(), String> {
    let mut found = 0;
    for name in [
        "SpectrumOptions",
        "SpectrumOutput",
        "SensitivityOptions",
        "SensitivityOutput",
        "SimulationOutput",
        "ModalSimulationOutput",
        "DesignSimulation",
    ] {
        if let Ok(series) = place(schemas, &[name, "properties", "series"]) {
            series["uniqueItems"] = json!(true);
            found += 1;
        }
    }
    if found >= 7 {
        Ok(())
    } else {
        Err(format!("{found} of the 7 series selections found"))
    }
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
