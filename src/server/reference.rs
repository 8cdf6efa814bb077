//! `GET /api/modes` (the robot's link modes over θ2, thesis Fig. 2.4) and `GET /api/defaults`
//! (the benchmark problem, the default robot with the reason for each value the thesis does
//! not give, and every documented limit).

use axum::Router;
use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use axum::routing::get;
use serde::Deserialize;
use serde_json::json;

use super::download::{Format, FormatQuery, json_response, negotiate, respond};
use super::error::AppError;
use super::extract::ApiQuery;
use super::{AppState, Lane};
use crate::robot::{self, ControllerParams, ModeTable, RobotParams, SimulationParams};
use crate::shaping::{Basis, DesignRequest, Method, limits};

pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/api/modes", get(modes))
        .route("/api/defaults", get(defaults))
}

/// Most rows of a mode table.
pub const MODE_TABLE_MAX: usize = 1000;

/// `?theta2=1.2` (one configuration), `?theta2=0,0.5,1` (a table at those angles), or
/// `?from=0&to=3.14159&points=33` (a table over a range; the default with no parameter),
/// with optional gains `kp`, `kv` (both motors) and `format`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModesQuery {
    theta2: Option<String>,
    from: Option<f64>,
    to: Option<f64>,
    points: Option<usize>,
    kp: Option<f64>,
    kv: Option<f64>,
    format: Option<Format>,
}

fn finite(field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, AppError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(AppError::invalid(
            "invalid_parameter",
            field,
            format!("{field} = {v} is out of range: expected a number in [{lo}, {hi}]"),
        ))
    }
}

async fn modes(
    State(state): State<AppState>,
    ApiQuery(q): ApiQuery<ModesQuery>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    let how = negotiate(&FormatQuery { format: q.format }, &headers);
    let mut controller = ControllerParams::default();
    if let Some(kp) = q.kp {
        controller.kp = [kp; 2];
    }
    if let Some(kv) = q.kv {
        controller.kv = [kv; 2];
    }
    let range = q.from.is_some() || q.to.is_some() || q.points.is_some();
    enum Ask {
        One(f64),
        Table(Vec<f64>),
    }
    let ask = match (&q.theta2, range) {
        (Some(_), true) => {
            return Err(AppError::invalid(
                "invalid_parameter",
                "theta2",
                "give either theta2 (one angle or a comma-separated list) or from/to/points, not both",
            ));
        }
        (Some(list), false) => {
            let parts: Vec<&str> = list.split(',').map(str::trim).collect();
            if parts.len() > MODE_TABLE_MAX {
                return Err(AppError::invalid(
                    "invalid_parameter",
                    "theta2",
                    format!("at most {MODE_TABLE_MAX} angles"),
                ));
            }
            let mut values = Vec::with_capacity(parts.len());
            for (i, p) in parts.iter().enumerate() {
                let field = if parts.len() == 1 {
                    "theta2".to_string()
                } else {
                    format!("theta2[{i}]")
                };
                let v: f64 = p.parse().map_err(|_| {
                    AppError::invalid(
                        "invalid_parameter",
                        field.clone(),
                        format!("`{p}` is not a number (rad)"),
                    )
                })?;
                values.push(finite(&field, v, -1e3, 1e3)?);
            }
            if values.len() == 1 {
                Ask::One(values[0])
            } else {
                Ask::Table(values)
            }
        }
        (None, _) => {
            let from = finite("from", q.from.unwrap_or(0.0), -1e3, 1e3)?;
            let to = finite("to", q.to.unwrap_or(std::f64::consts::PI), -1e3, 1e3)?;
            let points = q.points.unwrap_or(33);
            if !(2..=MODE_TABLE_MAX).contains(&points) {
                return Err(AppError::invalid(
                    "invalid_parameter",
                    "points",
                    format!("points = {points} is out of range: expected 2..={MODE_TABLE_MAX}"),
                ));
            }
            Ask::Table(
                (0..points)
                    .map(|k| from + (to - from) * k as f64 / (points - 1) as f64)
                    .collect(),
            )
        }
    };
    state
        .compute(Lane::Light, move |_| {
            let robot = RobotParams::default();
            // The gains come from the query: name the parameter, not the controller field.
            let rename = |e: robot::RobotError| {
                let mut e = AppError::from(e);
                let renamed = e.body.field.as_deref().and_then(|f| {
                    ["kp", "kv"]
                        .into_iter()
                        .find(|p| f.starts_with(&format!("controller.{p}")))
                });
                if let Some(p) = renamed {
                    e.body.field = Some(p.to_string());
                }
                e
            };
            match ask {
                Ask::One(theta2) => {
                    let m = robot::link_modes(&robot, &controller, theta2).map_err(rename)?;
                    respond(m, how)
                }
                Ask::Table(theta2) => {
                    let rows = robot::mode_table(&robot, &controller, &theta2).map_err(rename)?;
                    respond(ModeTable::from_rows(&rows), how)
                }
            }
        })
        .await
}

async fn defaults(State(state): State<AppState>) -> Result<Response, AppError> {
    let c = &state.config;
    let body = json!({
        "design": DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1),
        "design_limits": {
            "fields": limits::DESIGN,
            "grid_points_per_harmonic_min": limits::GRID_POINTS_PER_HARMONIC,
            "samples_max": limits::SAMPLES_MAX,
        },
        "output_limits": { "fields": limits::OUTPUT },
        "robot": RobotParams::default(),
        "controller": ControllerParams::default(),
        "simulation": SimulationParams::default(),
        "robot_limits": { "fields": &robot::limits::FIELDS[..] },
        "chosen_defaults": robot::chosen_defaults(),
        "simulation_limits": {
            "duration_max_s": robot::defaults::DURATION_MAX,
            "steps_max": robot::defaults::STEPS_MAX,
            "output_points_max": robot::defaults::OUTPUT_POINTS_MAX,
            "trajectory_samples_max": robot::defaults::TRAJECTORY_SAMPLES_MAX,
        },
        "sweep": {
            "rho_min": crate::study::defaults::rho_min(),
            "rho_max": crate::study::defaults::rho_max(),
            "points": crate::study::defaults::points(),
            "points_max": crate::study::MAX_POINTS,
            "methods_max": crate::study::MAX_METHODS,
        },
        "modes": { "table_rows_max": MODE_TABLE_MAX },
        "identify": {
            "body_limit_bytes": super::identify::IDENTIFY_BODY_LIMIT_BYTES,
            "samples_max": crate::identify::limits::SAMPLES_MAX,
            "channels_max": crate::identify::limits::CHANNELS_MAX,
            "value_max": crate::identify::limits::VALUE_MAX,
            "segment": [crate::identify::limits::SEGMENT_MIN, crate::identify::limits::SEGMENT_MAX],
            "overlap_max": crate::identify::limits::OVERLAP_MAX,
            "modes_max": crate::identify::limits::MAX_MODES,
            "free_decay_samples_max": crate::identify::limits::FREE_DECAY_SAMPLES_MAX,
            "free_decay_order": [2, 40],
            "score_bins_max": crate::identify::BINS_MAX,
            "klipper_damping_ratios": crate::identify::KLIPPER_DAMPING_RATIOS,
            "modal_modes_max": crate::modal::MODES_MAX,
            "modal_duration_max_s": crate::modal::DURATION_MAX,
            "modal_damping_max": crate::modal::DAMPING_MAX,
        },
        "server": {
            "body_limit_bytes": super::BODY_LIMIT_BYTES,
            "max_concurrent_compute": c.max_concurrent_compute,
            "jobs": c.jobs,
            "http": c.http,
            "budget": c.budget,
            "access": c.access,
        },
    });
    json_response(StatusCode::OK, &body)
}
