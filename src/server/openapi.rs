//! The OpenAPI 3.1 document of the API, `GET /api/openapi.json`, written by hand so the
//! core types need no derives. Its schemas are JSON Schema 2020-12: request schemas are
//! closed (`additionalProperties: false`, as the types deny unknown fields), response
//! schemas list their required fields. The tests validate real responses against them and
//! check that every route is documented.
//!
//! The design request's numeric fields come from the limits table
//! (`shaping::limits::DESIGN`, [`limit_schema`]): a field added to the table (and checked in
//! `DesignRequest::validate`) is documented, fuzzed and published in `/api/defaults` without
//! another edit. A field that is not a number (an enum such as a `solver` choice, an `output`
//! option) gets one line in `design_request_schema`; a new route gets a `paths` entry
//! (`compute_op` or `job_op` and its schemas) and a line in the `ROUTES` list of
//! `tests/server/openapi.rs`, which fails while the two disagree. The robot, controller and
//! simulation sections take their numeric fields from `robot::limits::FIELDS` the same way.

use axum::Router;
use axum::response::Response;
use axum::routing::get;
use serde_json::{Map, Value, json};

use super::AppState;
use super::download::json_response;
use super::error::AppError;
use crate::robot::limits as robot_limits;
use crate::shaping::limits::{self, FieldLimit};
use crate::shaping::{PROFILE_ACCELERATION_MAX, PROFILE_STEP_MIN, PROFILE_TIME_MAX};

pub fn routes() -> Router<AppState> {
    Router::new().route("/api/openapi.json", get(openapi))
}

async fn openapi() -> Result<Response, AppError> {
    json_response(axum::http::StatusCode::OK, &document())
}

fn r(name: &str) -> Value {
    json!({ "$ref": format!("#/components/schemas/{name}") })
}
fn num(description: &str) -> Value {
    json!({ "type": "number", "description": description })
}
fn int(description: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": description })
}
fn string(description: &str) -> Value {
    json!({ "type": "string", "description": description })
}
fn boolean(description: &str) -> Value {
    json!({ "type": "boolean", "description": description })
}
fn arr(items: Value) -> Value {
    json!({ "type": "array", "items": items })
}
fn pair(items: Value) -> Value {
    json!({ "type": "array", "items": items, "minItems": 2, "maxItems": 2 })
}
fn nums() -> Value {
    arr(json!({ "type": "number" }))
}
fn nullable(s: Value) -> Value {
    json!({ "anyOf": [s, { "type": "null" }] })
}
fn one_of(names: &[&str]) -> Value {
    json!({ "type": "string", "enum": names })
}

/// An object whose `required` fields must be present; further fields are allowed.
fn object(required: &[&str], props: Value) -> Value {
    json!({ "type": "object", "required": required, "properties": props })
}

/// A request object: no fields beyond `props`.
fn closed(required: &[&str], props: Value) -> Value {
    let mut o = object(required, props);
    o["additionalProperties"] = json!(false);
    o
}

/// The JSON Schema of one field from its limits (`limits::DESIGN`): type, bounds and a
/// description with the unit, the default and the reason, so the document states exactly
/// what validation enforces.
pub fn limit_schema(l: &FieldLimit) -> Value {
    let mut s = Map::new();
    s.insert(
        "type".into(),
        json!(if l.integer { "integer" } else { "number" }),
    );
    if l.min_exclusive {
        s.insert("exclusiveMinimum".into(), json!(l.min));
    } else {
        s.insert("minimum".into(), json!(l.min));
    }
    s.insert("maximum".into(), json!(l.max));
    let unit = if l.unit.is_empty() {
        String::new()
    } else {
        format!(" ({})", l.unit)
    };
    let default = l
        .default
        .map(|d| format!(", default {d}"))
        .unwrap_or_default();
    s.insert(
        "description".into(),
        json!(format!("{}{unit}{default}: {}", l.range(), l.reason)),
    );
    if let Some(d) = l.default {
        s.insert("default".into(), json!(d));
    }
    Value::Object(s)
}

/// A list field: its length limits, each element's limits.
fn list_schema(length: &FieldLimit, item: Value) -> Value {
    json!({
        "type": "array", "items": item,
        "minItems": length.min as u64, "maxItems": length.max as u64,
        "description": length.reason,
    })
}

/// The design request: every numeric field from `limits::DESIGN`. Relations between fields
/// (grid_points ≥ 8 × harmonics, even segments, sample_rate × move_time ≤ 1.2e6, caps only
/// for the constrained fits) are stated in the descriptions; JSON Schema cannot compare
/// fields.
fn design_request_schema() -> Value {
    use crate::shaping::limits::*;
    let mut props = Map::new();
    // Every scalar field of the table, so a field added there is documented here; the
    // lists (modes, displacement) are built below from their two limits each.
    for l in DESIGN
        .iter()
        .filter(|l| l.unit != "items" && !l.field.ends_with("[]"))
    {
        let mut schema = limit_schema(l);
        if l.field == GRID_POINTS.field {
            schema["description"] = json!(format!(
                "{} (and at least {GRID_POINTS_PER_HARMONIC} × harmonics)",
                schema["description"].as_str().unwrap_or("")
            ));
        }
        if l.field == SEGMENTS.field {
            schema["multipleOf"] = json!(2);
        }
        if l.default.is_none() {
            // The optional caps: absent or null means none.
            schema = nullable(schema);
        }
        props.insert(l.field.into(), schema);
    }
    let modes = list_schema(&MODES, limit_schema(&MODE));
    props.insert(
        "modes".into(),
        json!({
            "description": "mode frequencies (rad/s): one list, or (versine fits) one list per segment; default [3.79, 15.3]",
            "oneOf": [modes.clone(), { "type": "array", "items": modes, "minItems": SEGMENTS.min as u64, "maxItems": SEGMENTS.max as u64 }]
        }),
    );
    props.insert(
        "displacement".into(),
        list_schema(&JOINTS, limit_schema(&DISPLACEMENT)),
    );
    props.insert("basis".into(), one_of(&["ramped_sinusoid", "versine"]));
    props.insert("method".into(), one_of(&METHODS));
    props.insert(
        "solver".into(),
        json!({ "type": "string", "enum": ["active_set", "clarabel"], "description": "QP solver of constrained_l2 and l1: active_set (default) or clarabel (the verifier)" }),
    );
    props.insert(
        "cutting_planes".into(),
        boolean("with solver clarabel: solve by cutting planes (default true); false puts every box row in one QP"),
    );
    closed(&["basis", "method"], Value::Object(props))
}

/// A design request's `output` (`shaping::Output`) and its spectrum and sensitivity options,
/// their limits from `limits::OUTPUT` and the spectrum's and sensitivity's own.
fn output_schemas() -> (Value, Value, Value) {
    let mut points = limit_schema(&crate::shaping::limits::PROFILE_POINTS);
    points["description"] = json!(format!(
        "the profile f* evaluated at this many evenly spaced times t_k = k T / (N − 1), both ends included; absent: at sample_rate. {}",
        points["description"].as_str().unwrap_or("")
    ));
    let output = closed(
        &[],
        json!({
            "profile_points": points,
            "trajectory": boolean("include the motor trajectories at sample_rate (default true)"),
            "spectrum": r("SpectrumOptions"),
            "sensitivity": r("SensitivityOptions"),
        }),
    );
    let spectrum = closed(
        &[],
        json!({
            "omega_max": { "type": "number", "exclusiveMinimum": 0, "maximum": 10000, "description": "highest frequency (rad/s), default 60" },
            "points": { "type": "integer", "minimum": 16, "maximum": 20001, "description": "default 1201" },
        }),
    );
    let sensitivity = closed(
        &[],
        json!({
            "ratio_min": { "type": "number", "exclusiveMinimum": 0, "maximum": 10, "description": "ω/ω_design, below ratio_max, default 0.5" },
            "ratio_max": { "type": "number", "exclusiveMinimum": 0, "maximum": 10, "description": "default 1.5" },
            "points": { "type": "integer", "minimum": 2, "maximum": 2001, "description": "default 201" },
            "damping": { "type": "array", "items": { "type": "number", "minimum": 0, "maximum": 0.9 }, "minItems": 1, "maxItems": 8 },
            "tolerance": { "type": "number", "exclusiveMinimum": 0, "description": "residual amplitude tolerated (rad per rad moved), default 0.01" },
        }),
    );
    (output, spectrum, sensitivity)
}

/// A robot, controller or simulation section: its non-numeric fields `others`, and every
/// numeric field from `robot::limits::FIELDS` (a pair as an array of 2 of its element's
/// schema; the optional fields nullable). Relations to other fields are in the descriptions.
fn section_schema(section: &str, others: Value) -> Value {
    let mut props = match others {
        Value::Object(m) => m,
        _ => Map::new(),
    };
    let prefix = format!("{section}.");
    for l in robot_limits::FIELDS.iter() {
        let Some(name) = l.field.strip_prefix(&prefix) else {
            continue;
        };
        let (name, schema) = match name.strip_suffix("[]") {
            Some(pair_name) => (pair_name, pair(limit_schema(l))),
            None => (name, limit_schema(l)),
        };
        let optional = [
            robot_limits::ACCELEROMETER_BANDWIDTH_HZ.field,
            robot_limits::INITIAL_MOTOR_POSITION.field,
        ]
        .contains(&l.field);
        let schema = if optional { nullable(schema) } else { schema };
        props.insert(name.into(), schema);
    }
    closed(&[], Value::Object(props))
}

const METHODS: [&str; 11] = [
    "closed_form",
    "constrained_l2",
    "l1",
    "bang_bang",
    "polynomial",
    "zv",
    "zvd",
    "ei",
    "mzv",
    "2hump_ei",
    "3hump_ei",
];

fn schemas() -> Value {
    let kkt = object(
        &[
            "stationarity",
            "primal_infeasibility",
            "dual_infeasibility",
            "complementarity",
        ],
        json!({
            "stationarity": num("‖GB + a − Σ uᵢnᵢ‖∞ over max(‖a‖∞, ‖GB‖∞)"),
            "primal_infeasibility": num("largest violation of a bound (box in units of f*)"),
            "dual_infeasibility": num("largest negative multiplier over the largest"),
            "complementarity": num("largest |uᵢ · slackᵢ|"),
        }),
    );
    let solver = object(
        &[
            "status",
            "algorithm",
            "iterations",
            "rounds",
            "active_rows",
            "kkt",
            "cached",
            "time_ms",
        ],
        json!({
            "status": string("solved | almost_solved | closed_form | unconstrained_optimum"),
            "algorithm": one_of(&["active_set", "clarabel", "none"]),
            "iterations": int("active-set iterations, or clarabel's interior-point iterations over every cutting-plane round"),
            "rounds": int("proximal-point rounds (active set, l1), or clarabel's cutting-plane rounds"),
            "active_rows": int("active constraints at the optimum (active set), or box rows in clarabel's last QP"),
            "kkt": nullable(kkt),
            "cached": boolean("answered from the server's design cache: time_ms is the look-up's"),
            "time_ms": num("wall time of the design (ms)"),
        }),
    );
    let error = object(
        &["error"],
        json!({
            "error": object(&["code", "message", "field"], json!({
                "code": string("stable machine-readable code, one of host_not_allowed, origin_not_allowed, body_timeout, uri_too_long, headers_too_large, over_budget, request_timeout, malformed_json, body_read_failed, payload_too_large, unsupported_media_type, unknown_field, missing_field, invalid_type, unknown_variant, invalid_value, invalid_parameter, unknown_parameter, missing_parameter, infeasible, solver_failed, unusable_design, diverged, modes_failed, cancelled, not_found, job_not_found, job_evicted, method_not_allowed, job_not_finished, job_failed, job_cancelled, job_panicked, queue_full, panic, internal, non_finite_result"),
                "message": string("what was wrong and what is accepted"),
                "field": nullable(string("the request field at fault, as a path (design.modes[1])")),
            })),
        }),
    );
    let design_request = design_request_schema();
    let trajectory = object(
        &["t", "acceleration", "velocity", "position"],
        json!({
            "t": nums(),
            "acceleration": arr(nums()),
            "velocity": arr(nums()),
            "position": arr(nums()),
        }),
    );
    // The same columns as a request, where unknown fields are errors.
    let mut trajectory_request = trajectory.clone();
    trajectory_request["additionalProperties"] = json!(false);
    let window = object(
        &[
            "segment",
            "mode",
            "low",
            "high",
            "magnitude",
            "residual_magnitude",
        ],
        json!({
            "segment": int("segment index"),
            "mode": num("ω_n (rad/s)"),
            "low": num("rad/s"),
            "high": num("rad/s"),
            "magnitude": num("mean |F*| over the window"),
            "residual_magnitude": num("mean |A| of the unit-move command over the window"),
        }),
    );
    let design_result = object(
        &[
            "basis",
            "method",
            "coefficients",
            "alphas",
            "gamma",
            "segment_gamma",
            "scale",
            "peak_acceleration",
            "bang_bang_acceleration",
            "fit_error_l2",
            "fit_error_l1",
            "objective",
            "max_abs_profile",
            "window_magnitude",
            "windows",
            "scaled_magnitude_db",
            "residual_magnitude_db",
            "solver",
            "move_time",
            "profile",
        ],
        json!({
            "basis": one_of(&["ramped_sinusoid", "versine"]),
            "method": one_of(&METHODS),
            "coefficients": arr(nums()),
            "alphas": nums(),
            "gamma": num("Γ"),
            "segment_gamma": nums(),
            "scale": num("G = peak / bang-bang acceleration"),
            "peak_acceleration": nums(),
            "bang_bang_acceleration": nums(),
            "fit_error_l2": num("mean square fit error"),
            "fit_error_l1": num("mean absolute fit error"),
            "objective": nullable(json!({ "type": "number" })),
            "max_abs_profile": num("max |f*|"),
            "window_magnitude": nums(),
            "windows": arr(r("Window")),
            "scaled_magnitude_db": num("dB"),
            "residual_magnitude_db": num("dB"),
            "solver": r("SolverReport"),
            "move_time": num("s"),
            "profile": object(&["t", "f"], json!({ "t": nums(), "f": nums() })),
            "trajectory": r("MotorTrajectory"),
            "spectrum": r("Spectrum"),
            "sensitivity": r("Sensitivity"),
        }),
    );
    let (output, spectrum_options, sensitivity_options) = output_schemas();
    let mut design_route_request = design_request.clone();
    design_route_request["properties"]["output"] = r("Output");
    let mut spectrum_request = closed(
        &[],
        json!({
            "design": r("DesignRequest"),
            "profile": closed(&["t", "a"], json!({
                "t": { "type": "array", "items": { "type": "number", "minimum": -PROFILE_TIME_MAX, "maximum": PROFILE_TIME_MAX },
                       "minItems": 2, "maxItems": 2_000_000,
                       "description": format!("times (s), increasing by at least {PROFILE_STEP_MIN} s") },
                "a": { "type": "array", "items": { "type": "number", "minimum": -PROFILE_ACCELERATION_MAX, "maximum": PROFILE_ACCELERATION_MAX },
                       "minItems": 2, "maxItems": 2_000_000, "description": "as many accelerations as times" },
            })),
            "omega_max": { "type": "number", "exclusiveMinimum": 0, "maximum": 10000, "description": "highest frequency (rad/s), default 60" },
            "points": { "type": "integer", "minimum": 16, "maximum": 20001, "description": "default 1201" },
            "modes": nullable(list_schema(&limits::MODES, limit_schema(&limits::MODE))),
            "window": nullable(limit_schema(&limits::WINDOW)),
        }),
    );
    // Exactly one of design and profile.
    spectrum_request["oneOf"] = json!([{ "required": ["design"] }, { "required": ["profile"] }]);
    let spectrum = object(
        &[
            "omega",
            "magnitude",
            "magnitude_db",
            "bang_bang_magnitude",
            "bang_bang_db",
            "windows",
            "move_time",
        ],
        json!({
            "omega": nums(),
            "magnitude": nums(),
            "magnitude_db": nums(),
            "bang_bang_magnitude": nums(),
            "bang_bang_db": nums(),
            "windows": arr(object(
                &["mode", "low", "high", "mean_magnitude", "trough_magnitude", "trough_omega", "depth_db"],
                json!({
                    "mode": num("rad/s"), "low": num("rad/s"), "high": num("rad/s"),
                    "mean_magnitude": num(""), "trough_magnitude": num(""),
                    "trough_omega": num("rad/s"), "depth_db": num("dB below the bang-bang"),
                }),
            )),
            "move_time": num("s"),
        }),
    );
    let sensitivity_request = closed(
        &["design"],
        json!({
            "design": r("DesignRequest"),
            "ratio_min": { "type": "number", "exclusiveMinimum": 0, "maximum": 10, "description": "ω/ω_design, below ratio_max, default 0.5" },
            "ratio_max": { "type": "number", "exclusiveMinimum": 0, "maximum": 10, "description": "default 1.5" },
            "points": { "type": "integer", "minimum": 2, "maximum": 2001, "description": "default 201" },
            "damping": { "type": "array", "items": { "type": "number", "minimum": 0, "maximum": 0.9 }, "minItems": 1, "maxItems": 8 },
            "tolerance": { "type": "number", "exclusiveMinimum": 0, "description": "residual amplitude tolerated (rad per rad moved), default 0.01" },
        }),
    );
    let sensitivity = object(
        &["tolerance", "curves"],
        json!({
            "tolerance": num(""),
            "curves": arr(object(
                &["mode", "damping", "ratio", "amplitude", "band"],
                json!({
                    "mode": num("rad/s"),
                    "damping": num("ζ"),
                    "ratio": nums(),
                    "amplitude": nums(),
                    "band": nullable(object(&["low", "high", "width", "clipped"], json!({
                        "low": num(""), "high": num(""), "width": num(""), "clipped": boolean(""),
                    }))),
                }),
            )),
        }),
    );
    let robot = section_schema(
        "robot",
        json!({
            "model": one_of(&["full", "reduced"]),
            "friction": one_of(&["karnopp", "smoothed"]),
        }),
    );
    let controller = section_schema(
        "controller",
        json!({
            "model": one_of(&["exact", "no_coulomb", "mismatch"]),
            "quantization": boolean(""),
            "velocity": one_of(&["filtered", "difference", "exact"]),
            "dac": boolean(""),
            "saturation": boolean(""),
        }),
    );
    let simulation = section_schema("simulation", json!({}));
    let simulation_request = closed(
        &[],
        json!({
            "design": r("DesignRequest"),
            "trajectory": r("MotorTrajectoryRequest"),
            "robot": r("RobotParams"),
            "controller": r("ControllerParams"),
            "simulation": r("SimulationParams"),
        }),
    );
    let pair_nums = pair(json!({ "type": "number" }));
    let metrics = object(
        &[
            "a_rv",
            "delta_xy",
            "link_deviation",
            "settling_time",
            "settling_tolerance",
            "settled",
            "peak_torque",
            "saturated_time",
            "tracking_error_max",
            "tracking_error_rms",
            "final_tracking_error",
            "peak_end_effector_acceleration",
            "acceleration_signal",
            "acceleration_bandwidth_hz",
        ],
        json!({
            "a_rv": num("residual vibration, peak-to-peak |p̈| after the move (m/s²)"),
            "delta_xy": num("largest end-point distance from target after the move (m)"),
            "link_deviation": pair_nums.clone(),
            "settling_time": num("s after the move"),
            "settling_tolerance": num("m/s²"),
            "settled": boolean(""),
            "peak_torque": pair_nums.clone(),
            "saturated_time": pair_nums.clone(),
            "tracking_error_max": pair_nums.clone(),
            "tracking_error_rms": pair_nums.clone(),
            "final_tracking_error": pair_nums.clone(),
            "peak_end_effector_acceleration": num("m/s²"),
            "acceleration_signal": one_of(&["exact", "zero_phase_low_pass"]),
            "acceleration_bandwidth_hz": nullable(num("Hz: the accelerometers', applied zero-phase; null for the exact p̈")),
        }),
    );
    let simulation_result = object(
        &[
            "metrics",
            "command_end",
            "target_link_angle",
            "integrator",
            "series",
        ],
        json!({
            "metrics": r("Metrics"),
            "command_end": num("s"),
            "target_link_angle": pair_nums.clone(),
            "integrator": object(&["step", "substeps", "periods", "time_ms"], json!({
                "step": num("s"), "substeps": int(""), "periods": int(""), "time_ms": num("ms"),
            })),
            "series": object(
                &["t", "motor_desired", "motor_actual", "motor_torque", "link_angle", "link_acceleration", "end_effector_acceleration", "end_effector_acceleration_exact"],
                json!({
                    "t": nums(),
                    "motor_desired": arr(nums()),
                    "motor_actual": arr(nums()),
                    "motor_torque": arr(nums()),
                    "link_angle": arr(nums()),
                    "link_acceleration": arr(nums()),
                    "end_effector_acceleration": nums(),
                    "end_effector_acceleration_exact": nums(),
                }),
            ),
        }),
    );
    let target = json!({
        "oneOf": [
            closed(&["kind", "value"], json!({ "kind": { "const": "max_peak_acceleration" }, "value": num("rad/s²") })),
            closed(&["kind", "value"], json!({ "kind": { "const": "max_gamma" }, "value": num("Γ") })),
            closed(&["kind", "value"], json!({ "kind": { "const": "max_scaled_magnitude_db" }, "value": num("dB") })),
            closed(&["kind", "value"], json!({ "kind": { "const": "max_residual_magnitude_db" }, "value": num("dB") })),
            closed(&["kind"], json!({ "kind": { "const": "least_residual_vibration" } })),
        ]
    });
    let sweep_request = closed(
        &["design"],
        json!({
            "design": r("DesignRequest"),
            "rho_min": { "type": "number", "exclusiveMinimum": 0, "maximum": limits::RHO_MAX, "description": "default 1e-5" },
            "rho_max": { "type": "number", "exclusiveMinimum": 0, "maximum": limits::RHO_MAX, "description": "at least rho_min, default 100" },
            "points": { "type": "integer", "minimum": 1, "maximum": 500, "description": "log-spaced, default 50" },
            "methods": nullable(json!({ "type": "array", "items": one_of(&METHODS), "minItems": 1, "maxItems": 8 })),
            "simulate": boolean("simulate the robot at every point (default false)"),
            "robot": r("RobotParams"),
            "controller": r("ControllerParams"),
            "simulation": r("SimulationParams"),
            "target": nullable(r("Target")),
        }),
    );
    let opt_nums = arr(json!({ "type": ["number", "null"] }));
    let method_sweep = object(
        &[
            "method",
            "rho_independent",
            "gamma",
            "scale",
            "peak_acceleration",
            "scaled_magnitude_db",
            "residual_magnitude_db",
            "fit_error_l2",
            "fit_error_l1",
            "max_abs_profile",
            "solver_status",
            "solver_time_ms",
            "error",
            "best",
        ],
        json!({
            "method": one_of(&METHODS),
            "rho_independent": boolean("a comparator: the same design at every ρ"),
            "gamma": opt_nums.clone(),
            "scale": opt_nums.clone(),
            "peak_acceleration": opt_nums.clone(),
            "scaled_magnitude_db": opt_nums.clone(),
            "residual_magnitude_db": opt_nums.clone(),
            "fit_error_l2": opt_nums.clone(),
            "fit_error_l1": opt_nums.clone(),
            "max_abs_profile": opt_nums.clone(),
            "solver_status": arr(json!({ "type": "string" })),
            "solver_time_ms": opt_nums.clone(),
            "error": arr(json!({ "type": ["string", "null"] })),
            "simulated": object(
                &["a_rv", "delta_xy", "link_deviation", "settling_time", "settled", "peak_torque", "error"],
                json!({
                    "a_rv": opt_nums.clone(),
                    "delta_xy": opt_nums.clone(),
                    "link_deviation": opt_nums.clone(),
                    "settling_time": opt_nums.clone(),
                    "settled": arr(json!({ "type": ["boolean", "null"] })),
                    "peak_torque": opt_nums.clone(),
                    "error": arr(json!({ "type": ["string", "null"] })),
                }),
            ),
            "best": nullable(int("index of this method's best point")),
        }),
    );
    let sweep_result = object(
        &[
            "rho",
            "methods",
            "simulated",
            "target",
            "best",
            "best_reason",
        ],
        json!({
            "rho": nums(),
            "methods": arr(r("MethodSweep")),
            "simulated": boolean(""),
            "target": nullable(r("Target")),
            "best": nullable(object(&["method", "index", "rho", "value", "criterion"], json!({
                "method": one_of(&METHODS),
                "index": int(""),
                "rho": num(""),
                "value": num("what was minimised"),
                "criterion": string(""),
            }))),
            "best_reason": nullable(string("")),
        }),
    );
    let job = object(
        &[
            "id",
            "kind",
            "status",
            "progress",
            "age_s",
            "run_time_s",
            "url",
            "events_url",
            "result_url",
        ],
        json!({
            "id": string("job id"),
            "kind": one_of(&["simulate", "sweep"]),
            "status": one_of(&["queued", "running", "done", "failed", "cancelled"]),
            "progress": { "type": "number", "minimum": 0, "maximum": 1 },
            "age_s": num("since submitted (s)"),
            "run_time_s": nullable(json!({ "type": "number" })),
            "url": string(""),
            "events_url": string(""),
            "result_url": string(""),
            "result": { "oneOf": [r("SimulationResult"), r("SweepResult")], "description": "when done" },
            "error": r("ErrorBody"),
        }),
    );
    let error_body = object(
        &["code", "message", "field"],
        json!({ "code": string(""), "message": string(""), "field": nullable(string("")) }),
    );
    let link_modes = object(
        &["theta2", "damped", "undamped", "damping_ratio"],
        json!({
            "theta2": num("rad"),
            "damped": pair(json!({ "type": "number" })),
            "undamped": pair(json!({ "type": "number" })),
            "damping_ratio": pair(json!({ "type": "number" })),
        }),
    );
    let mode_table = object(
        &["theta2", "damped", "undamped", "damping_ratio"],
        json!({
            "theta2": nums(),
            "damped": pair(nums()),
            "undamped": pair(nums()),
            "damping_ratio": pair(nums()),
        }),
    );
    let defaults = object(
        &[
            "design",
            "design_limits",
            "robot",
            "controller",
            "simulation",
            "chosen_defaults",
            "simulation_limits",
            "sweep",
            "modes",
            "server",
        ],
        json!({
            "design": r("DesignRequest"),
            "design_limits": { "type": "object" },
            "robot": r("RobotParams"),
            "controller": r("ControllerParams"),
            "simulation": r("SimulationParams"),
            "chosen_defaults": arr(object(&["name", "value", "unit", "reason"], json!({
                "name": string("field path in a simulation request"),
                "value": {},
                "unit": string(""),
                "reason": string(""),
            }))),
            "simulation_limits": { "type": "object" },
            "sweep": { "type": "object" },
            "modes": { "type": "object" },
            "server": object(&["body_limit_bytes", "max_concurrent_compute", "jobs"], json!({
                "body_limit_bytes": int(""),
                "max_concurrent_compute": int(""),
                "jobs": object(&["max_pending", "max_running", "max_finished", "max_finished_bytes", "finished_ttl_s", "retry_after_s"], json!({
                    "max_pending": int(""), "max_running": int(""), "max_finished": int(""),
                    "max_finished_bytes": int(""),
                    "finished_ttl_s": num(""), "retry_after_s": int(""),
                })),
            })),
        }),
    );
    let health = object(
        &["status", "version"],
        json!({ "status": { "const": "ok" }, "version": string("") }),
    );
    let mut all = identify_schemas();
    let base = json!({
        "Error": error,
        "ErrorBody": error_body,
        "DesignRequest": design_request,
        "SolverReport": solver,
        "Window": window,
        "MotorTrajectory": trajectory,
        "MotorTrajectoryRequest": trajectory_request,
        "DesignResult": design_result,
        "DesignRouteRequest": design_route_request,
        "Output": output,
        "SpectrumOptions": spectrum_options,
        "SensitivityOptions": sensitivity_options,
        "SpectrumRequest": spectrum_request,
        "Spectrum": spectrum,
        "SensitivityRequest": sensitivity_request,
        "Sensitivity": sensitivity,
        "RobotParams": robot,
        "ControllerParams": controller,
        "SimulationParams": simulation,
        "SimulationRequest": simulation_request,
        "Metrics": metrics,
        "SimulationResult": simulation_result,
        "Target": target,
        "SweepRequest": sweep_request,
        "MethodSweep": method_sweep,
        "SweepResult": sweep_result,
        "Job": job,
        "LinkModes": link_modes,
        "ModeTable": mode_table,
        "Defaults": defaults,
        "Health": health,
    });
    if let (Some(all), Value::Object(base)) = (all.as_object_mut(), base) {
        all.extend(base);
    }
    all
}

/// The schemas of identification, scoring and the modal plant (SPEC §7).
fn identify_schemas() -> Value {
    let psd = closed(
        &["frequency_hz", "power"],
        json!({ "frequency_hz": nums(), "power": nums() }),
    );
    let mode = object(
        &[
            "omega",
            "frequency_hz",
            "damping_ratio",
            "amplitude",
            "quality",
            "damping_method",
        ],
        json!({
            "omega": num("rad/s"), "frequency_hz": num("Hz"), "damping_ratio": num(""),
            "amplitude": num("relative to the channel's strongest mode, (0, 1]"),
            "quality": num("confidence in [0, 1]"),
            "damping_method": one_of(&["half_power", "half_power_unresolved", "free_decay"]),
            "harmonic_of": num("Hz of a lower mode this one sits at 2-4x of: possibly its harmonic"),
        }),
    );
    let identify_request = closed(
        &[],
        json!({
            "t": nums(), "a": arr(nums()), "names": arr(json!({ "type": "string" })),
            "csv": string("a CSV record: Klipper's raw accelerometer CSV, cmdshape's simulation CSV, or any CSV with a time column"),
            "time_column": string(""), "columns": arr(json!({ "type": "string" })),
            "units": one_of(&["m_s2", "mm_s2", "g"]),
            "welch": closed(&[], json!({
                "segment": int("samples, 16..=1048576"), "overlap": num("[0, 0.95], default 0.5"),
                "window": one_of(&["hann", "hamming", "blackman", "kaiser", "rectangular"]),
                "detrend": one_of(&["mean", "linear", "none"]),
            })),
            "peaks": closed(&[], json!({
                "threshold": num("(0, 1], default 0.05"), "max_modes": int("1..=8, default 4"),
                "min_frequency_hz": num(""), "max_frequency_hz": num("at most Nyquist"),
                "harmonic_tolerance": num("[0, 0.1], default 0.03"),
            })),
            "free_decay": nullable(closed(&[], json!({ "start": num("s"), "order": int("2..=40") }))),
        }),
    );
    let channel = object(
        &["name", "sample_rate", "psd", "modes"],
        json!({ "name": string(""), "sample_rate": num("Hz"), "psd": psd.clone(), "modes": arr(mode) }),
    );
    let identify_result = object(
        &[
            "channels", "modes", "damping", "psd_sum", "sampling", "format", "units", "segment",
            "overlap",
        ],
        json!({
            "channels": arr(channel), "modes": nums(), "damping": nums(), "psd_sum": psd.clone(),
            "sampling": object(&["samples", "sample_rate", "jitter", "resampled", "duration"], json!({
                "samples": int(""), "sample_rate": num("Hz"), "jitter": num(""),
                "resampled": boolean(""), "duration": num("s"),
            })),
            "format": one_of(&["json", "klipper", "cmdshape", "csv"]),
            "units": one_of(&["m_s2"]), "segment": int(""), "overlap": num(""),
        }),
    );
    let row = object(
        &[
            "method",
            "rho",
            "remaining_vibration_percent",
            "duration",
            "peak_acceleration",
            "within_caps",
        ],
        json!({
            "method": one_of(&METHODS), "rho": nullable(num("")),
            "remaining_vibration_percent": num("Klipper's remaining vibration of the whole move, %"),
            "duration": num("s"), "peak_acceleration": num("displacement units/s²"),
            "shaper_vibration_percent": num("impulse shapers: the train alone, as Klipper scores it"),
            "within_caps": boolean(""),
        }),
    );
    let score_request = closed(
        &["design"],
        json!({
            "psd": psd, "identify": r("IdentifyRequest"),
            "psd_csv": string("Klipper's PSD CSV: freq,psd_x,psd_y,psd_z,psd_xyz[,name(freq)…]"),
            "psd_column": string("default psd_xyz"), "design": r("DesignRequest"),
            "use_identified_modes": boolean("with identify: design.modes := the identified modes (default true)"),
            "methods": arr(one_of(&METHODS)), "damping_ratios": nums(),
            "max_peak_acceleration": num(""), "max_duration": num("s"),
        }),
    );
    let score_result = object(
        &["rows", "recommended", "skipped", "damping_ratios", "modes"],
        json!({
            "rows": arr(row.clone()), "recommended": nullable(row),
            "skipped": arr(object(&["method", "reason"], json!({ "method": one_of(&METHODS), "reason": string("") }))),
            "damping_ratios": nums(), "modes": nums(),
            "klipper_shapers": arr(object(&["name", "frequency_hz", "remaining_vibration_percent"], json!({
                "name": string(""), "frequency_hz": num(""), "remaining_vibration_percent": num(""),
            }))),
        }),
    );
    let modal_request = closed(
        &["plant"],
        json!({
            "design": r("DesignRequest"), "trajectory": r("MotorTrajectoryRequest"),
            "plant": closed(&["kind", "modes", "damping"], json!({
                "kind": { "const": "modal" }, "modes": nums(), "damping": nums(), "gains": nums(),
            })),
            "simulation": closed(&[], json!({
                "duration": num("s, (0, 120], default 6"), "axis": int("joint of the design, default 0"),
                "settling_tolerance": num("default 1 % of the peak |a|"),
                "decimation": int("1..=1000, default 10"),
            })),
        }),
    );
    let modal_result = object(
        &["metrics", "command_end", "series", "time_ms"],
        json!({
            "metrics": object(
                &["residual_vibration", "residual_percent", "bang_bang_residual_vibration", "settling_time", "settling_tolerance", "settled", "peak_acceleration"],
                json!({
                    "residual_vibration": num("peak-to-peak after the command"),
                    "residual_percent": nullable(num("% of the unshaped bang-bang's")),
                    "bang_bang_residual_vibration": num(""), "settling_time": num("s"),
                    "settling_tolerance": num(""), "settled": boolean(""), "peak_acceleration": num(""),
                }),
            ),
            "command_end": num("s"),
            "series": object(&["t", "command_acceleration", "acceleration"], json!({
                "t": nums(), "command_acceleration": nums(), "acceleration": nums(),
            })),
            "time_ms": num(""),
        }),
    );
    json!({
        "IdentifyRequest": identify_request,
        "IdentifyResult": identify_result,
        "ScoreRequest": score_request,
        "ScoreResult": score_result,
        "ModalSimulationRequest": modal_request,
        "ModalSimulationResult": modal_result,
    })
}

fn json_content(schema: Value) -> Value {
    json!({ "application/json": { "schema": schema } })
}

fn errors(codes: &[u16]) -> Map<String, Value> {
    let mut m = Map::new();
    for &c in codes {
        let description = match c {
            400 => "malformed JSON, or not the expected shape",
            404 => "no such job (job_not_found), or evicted (job_evicted)",
            409 => "the job has no result (job_not_finished, job_failed, job_cancelled)",
            413 => "body over 1 MiB",
            403 => {
                "a Host or Origin the server does not answer (host_not_allowed, origin_not_allowed)"
            }
            408 => "the body did not arrive within the body read timeout (body_timeout)",
            415 => "not application/json (a missing Content-Type included)",
            422 => {
                "a field out of range, unknown, missing or of the wrong type (field names it), or the request over the budget (over_budget)"
            }
            503 => "the computation passed the request timeout and was stopped (request_timeout)",
            429 => "the job queue is full; see Retry-After",
            500 => "internal error or panic (logged on the server)",
            _ => "error",
        };
        m.insert(
            c.to_string(),
            json!({ "description": description, "content": json_content(r("Error")) }),
        );
    }
    m
}

fn format_param() -> Value {
    json!({
        "name": "format", "in": "query", "required": false,
        "description": "json (default) or csv; also Accept: text/csv. Either makes the response a download (Content-Disposition).",
        "schema": { "type": "string", "enum": ["json", "csv"] }
    })
}

fn id_param() -> Value {
    json!({ "name": "id", "in": "path", "required": true, "schema": { "type": "string" } })
}

/// A synchronous POST: request schema, result schema, JSON or CSV.
fn compute_op(summary: &str, request: &str, result: &str, csv: &str) -> Value {
    let mut responses = errors(&[400, 403, 408, 413, 415, 422, 500, 503]);
    responses.insert(
        "200".into(),
        json!({
            "description": "the result",
            "content": {
                "application/json": { "schema": r(result) },
                "text/csv": { "schema": { "type": "string" }, "description": csv }
            }
        }),
    );
    json!({ "post": {
        "summary": summary,
        "parameters": [format_param()],
        "requestBody": { "required": true, "content": json_content(r(request)) },
        "responses": responses,
    }})
}

fn job_op(summary: &str, request: &str) -> Value {
    let mut responses = errors(&[400, 403, 408, 413, 415, 422, 429, 500]);
    responses.insert(
        "202".into(),
        json!({
            "description": "queued: the job (Location: its URL)",
            "headers": { "Location": { "schema": { "type": "string" } } },
            "content": json_content(r("Job")),
        }),
    );
    json!({ "post": {
        "summary": summary,
        "requestBody": { "required": true, "content": json_content(r(request)) },
        "responses": responses,
    }})
}

/// The paths: every route of [`super::router`].
fn paths() -> Value {
    let mut job = errors(&[404]);
    job.insert(
        "200".into(),
        json!({ "description": "the job, with its result when done", "content": json_content(r("Job")) }),
    );
    let mut cancel = errors(&[404]);
    cancel.insert(
        "200".into(),
        json!({ "description": "the job after cancelling (a finished job is left as it was)", "content": json_content(r("Job")) }),
    );
    let mut events = errors(&[404]);
    events.insert(
        "200".into(),
        json!({
            "description": "server-sent events: one unnamed event per change of status or progress, whose data is a Job (without result), polled every 100 ms; the stream ends after a finished status",
            "content": { "text/event-stream": {
                "schema": { "type": "string", "description": "lines `data: {Job}` separated by blank lines" },
                "x-event-data": r("Job")
            } }
        }),
    );
    let mut result = errors(&[404, 409]);
    result.insert(
        "200".into(),
        json!({
            "description": "the result alone, as a download (cmdshape-sweep.json, cmdshape-simulation.csv, …)",
            "content": {
                "application/json": { "schema": { "oneOf": [r("SimulationResult"), r("ModalSimulationResult"), r("SweepResult")] } },
                "text/csv": { "schema": { "type": "string" }, "description": "sweep: one row per (method, ρ): method,rho,gamma,scale,peak_acceleration_rad_s2,scaled_magnitude_db,residual_magnitude_db,fit_error_l2,fit_error_l1,max_abs_profile,solver_time_ms[,a_rv_m_s2,delta_xy_m,link_deviation_rad,settling_time_s,settled],solver_status,error; simulation: the time series t_s,motor1_desired_rad,…,end_effector_acceleration_m_s2" }
            }
        }),
    );
    let mut modes = errors(&[422]);
    modes.insert(
        "200".into(),
        json!({
            "description": "one θ2: its LinkModes; a list or a range: a ModeTable (columnar)",
            "content": {
                "application/json": { "schema": { "oneOf": [r("LinkModes"), r("ModeTable")] } },
                "text/csv": { "schema": { "type": "string" }, "description": "theta2_rad,damped_1_rad_s,damped_2_rad_s,undamped_1_rad_s,undamped_2_rad_s,damping_ratio_1,damping_ratio_2" }
            }
        }),
    );
    let q = |name: &str, schema: Value, description: &str| json!({ "name": name, "in": "query", "required": false, "description": description, "schema": schema });
    let mut simulate_op = job_op(
        "Start a simulation job: the thesis robot, or a modal plant (plant.kind = modal)",
        "SimulationRequest",
    );
    simulate_op["post"]["requestBody"]["content"]["application/json"]["schema"] =
        json!({ "oneOf": [r("SimulationRequest"), r("ModalSimulationRequest")] });
    let mut identify_op = compute_op(
        "Modes and damping of a measured record: JSON, text/csv (settings in the query) or multipart (part file), within 16 MiB",
        "IdentifyRequest",
        "IdentifyResult",
        "freq_hz,psd_<channel>…,psd_sum ((m/s²)²/Hz)",
    );
    identify_op["post"]["requestBody"]["content"]["text/csv"] =
        json!({ "schema": { "type": "string" } });
    identify_op["post"]["requestBody"]["content"]["multipart/form-data"] = json!({ "schema": { "type": "object", "properties": { "file": { "type": "string", "format": "binary" } } } });
    let mut params = vec![format_param()];
    for (name, ty) in [
        ("time_column", "string"),
        ("columns", "string"),
        ("units", "string"),
        ("segment", "integer"),
        ("overlap", "number"),
        ("window", "string"),
        ("detrend", "string"),
        ("threshold", "number"),
        ("max_modes", "integer"),
        ("min_frequency_hz", "number"),
        ("max_frequency_hz", "number"),
        ("harmonic_tolerance", "number"),
        ("free_decay_start", "number"),
        ("free_decay_order", "integer"),
    ] {
        params.push(q(
            name,
            json!({ "type": ty }),
            "with a text/csv or multipart body: the IdentifyRequest setting of that name",
        ));
    }
    identify_op["post"]["parameters"] = json!(params);
    json!({
        "/api/design": compute_op(
            "Design a command (any method, comparators included); `output` says what the JSON answer carries",
            "DesignRouteRequest", "DesignResult",
            "one row per sample at sample_rate: t_s,f,motor1_acceleration_rad_s2,motor1_velocity_rad_s,motor1_position_rad,motor2_… (no output with CSV)"),
        "/api/spectrum": compute_op(
            "|A(ω)| of a design or a sampled profile, with its windows and troughs",
            "SpectrumRequest", "Spectrum",
            "omega_rad_s,magnitude,magnitude_db,bang_bang_magnitude,bang_bang_db"),
        "/api/sensitivity": compute_op(
            "Residual vibration against ω/ω_design, with the tolerance band",
            "SensitivityRequest", "Sensitivity",
            "one row per (curve, ratio): mode_rad_s,damping_ratio,frequency_ratio,amplitude_rad_per_rad"),
        "/api/simulate": simulate_op,
        "/api/identify": identify_op,
        "/api/score": compute_op(
            "Remaining vibration (Klipper's definition) of every command on a measured PSD, and a recommendation under caps",
            "ScoreRequest", "ScoreResult",
            "method,rho,remaining_vibration_percent,duration_s,peak_acceleration"),
        "/api/sweep": job_op("Start a ρ-sweep job", "SweepRequest"),
        "/api/jobs/{id}": {
            "parameters": [id_param()],
            "get": { "summary": "A job's status, progress, and result when done", "responses": job },
            "delete": { "summary": "Cancel a job", "responses": cancel },
        },
        "/api/jobs/{id}/events": {
            "parameters": [id_param()],
            "get": { "summary": "Progress as server-sent events", "responses": events },
        },
        "/api/jobs/{id}/result": {
            "parameters": [id_param()],
            "get": { "summary": "A finished job's result alone, JSON or CSV", "parameters": [format_param()], "responses": result },
        },
        "/api/modes": {
            "get": {
                "summary": "The robot's link modes at θ2, or a table over θ2 (thesis Fig. 2.4)",
                "parameters": [
                    q("theta2", json!({ "type": "string" }), "one angle (rad), or a comma-separated list of at most 1000, each in [-1000, 1000]"),
                    q("from", json!({ "type": "number", "minimum": -1e3, "maximum": 1e3 }), "table start (rad), default 0"),
                    q("to", json!({ "type": "number", "minimum": -1e3, "maximum": 1e3 }), "table end (rad), default π"),
                    q("points", json!({ "type": "integer", "minimum": 2, "maximum": 1000 }), "table rows, default 33"),
                    q("kp", json!({ "type": "number", "exclusiveMinimum": 0, "maximum": 1e8 }), "Kp of both motors (1/s²)"),
                    q("kv", json!({ "type": "number", "minimum": 0, "maximum": 1e5 }), "Kv of both motors (1/s)"),
                    format_param(),
                ],
                "responses": modes,
            }
        },
        "/api/defaults": {
            "get": {
                "summary": "The benchmark design request, the default robot with the reasons for its chosen values, and every limit",
                "responses": { "200": { "description": "defaults", "content": json_content(r("Defaults")) } }
            }
        },
        "/api/openapi.json": {
            "get": { "summary": "This document", "responses": { "200": { "description": "OpenAPI 3.1", "content": json_content(json!({ "type": "object" })) } } }
        },
        "/healthz": {
            "get": { "summary": "Liveness", "responses": { "200": { "description": "ok", "content": json_content(r("Health")) } } }
        },
        "/": {
            "get": { "summary": "The browser workbench", "responses": { "200": { "description": "HTML", "content": { "text/html": { "schema": { "type": "string" } } } } } }
        },
        "/docs/{name}": {
            "get": {
                "summary": "The project's documentation (docs/*.md, as built into the binary), as plain text",
                "parameters": [{ "name": "name", "in": "path", "required": true, "schema": { "type": "string", "pattern": "^[^/\\\\]+\\.md$" } }],
                "responses": { "200": { "description": "the Markdown source", "content": { "text/plain": { "schema": { "type": "string" } } } }, "404": { "description": "no such document" } }
            }
        },
        "/static/{path}": {
            "get": {
                "summary": "The page's static files (JS modules, CSS, vendored uPlot)",
                "parameters": [{ "name": "path", "in": "path", "required": true, "schema": { "type": "string" } }],
                "responses": { "200": { "description": "the file" }, "404": { "description": "no such file" } }
            }
        },
    })
}

/// The whole document.
pub fn document() -> Value {
    json!({
        "openapi": "3.1.0",
        "jsonSchemaDialect": "https://json-schema.org/draft/2020-12/schema",
        "info": {
            "title": "cmdshape",
            "version": super::VERSION,
            "description": "Command shaping workbench: design shaped acceleration commands, their spectra and sensitivity, simulate the flexible-joint robot, sweep ρ. Errors are {\"error\": {\"code\", \"message\", \"field\"}}; simulations and sweeps are background jobs."
        },
        "paths": paths(),
        "components": { "schemas": schemas() }
    })
}
