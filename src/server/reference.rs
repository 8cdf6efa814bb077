//! `GET /api/modes` (the robot's link modes over θ2, thesis Fig. 2.4) and `GET /api/defaults`
//! (the benchmark problem, the default robot with the reason for each value the thesis does
//! not give, and every documented limit).

use std::collections::BTreeMap;

use axum::extract::State;
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::download::{Format, FormatQuery, json_response, negotiate, respond};
use super::error::{AppError, QueryErrors};
use super::extract::ApiQuery;
use super::guard::{Access, HttpLimits};
use super::jobs::JobLimits;
use super::{AppState, Lane};
use crate::budget::Budget;
use crate::limits::FieldLimit;
use crate::robot::{
    self, ChosenDefault, ControllerParams, ModeTable, RobotParams, SimulationParams,
};
use crate::shaping::limits;
use crate::shaping::{Basis, DesignRequest, Method};

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(modes))
        .routes(routes!(defaults))
}

/// Most rows of a mode table.
pub const MODE_TABLE_MAX: usize = 1000;

/// The limits of the `GET /api/modes` query, read by the handler and the OpenAPI document
/// (`kp` and `kv` are the controller's, `robot::limits::KP` and `KV`).
pub mod query_limits {
    use super::{FieldLimit, MODE_TABLE_MAX};
    use crate::limits::{count, number};

    /// An angle of link 2 (`theta2`, each of a list, `from`, `to`).
    pub const THETA2: FieldLimit = number(
        "theta2",
        "rad",
        (-1e3, false),
        1e3,
        None,
        "one angle, or a comma-separated list of at most 1000; far past a turn either way",
    );
    /// Rows of a table over a range.
    pub const POINTS: FieldLimit = count(
        "points",
        "",
        2,
        MODE_TABLE_MAX,
        Some(33.0),
        "rows of the table from `from` (default 0) to `to` (default π)",
    );
}

/// `?theta2=1.2` (one configuration), `?theta2=0,0.5,1` (a table at those angles), or
/// `?from=0&to=3.14159&points=33` (a table over a range; the default with no parameter),
/// with optional gains `kp`, `kv` (both motors) and `format`.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
struct ModesQuery {
    /// One angle (rad), or a comma-separated list.
    theta2: Option<String>,
    /// Table start (rad), default 0.
    from: Option<f64>,
    /// Table end (rad), default π.
    to: Option<f64>,
    points: Option<usize>,
    /// Kp of both motors.
    kp: Option<f64>,
    /// Kv of both motors.
    kv: Option<f64>,
    format: Option<Format>,
}

/// What `GET /api/modes` answers: one θ2's modes, or a table.
#[derive(Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum ModesAnswer {
    One(crate::robot::LinkModes),
    Table(ModeTable),
}

/// The robot's link modes at θ2, or a table over θ2 (thesis Fig. 2.4).
#[utoipa::path(get, path = "/api/modes", tag = "reference", params(ModesQuery),
    responses((status = OK, description = "one θ2: its LinkModes; a list or a range: a ModeTable (columnar); text/csv: theta2_rad,damped_1_rad_s,damped_2_rad_s,undamped_1_rad_s,undamped_2_rad_s,damping_ratio_1,damping_ratio_2", content(
        (ModesAnswer = "application/json"),
        (String = "text/csv"))),
        QueryErrors))]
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
                query_limits::THETA2.check(&field, v)?;
                values.push(v);
            }
            if values.len() == 1 {
                Ask::One(values[0])
            } else {
                Ask::Table(values)
            }
        }
        (None, _) => {
            let from = q.from.unwrap_or(0.0);
            let to = q.to.unwrap_or(std::f64::consts::PI);
            query_limits::THETA2.check("from", from)?;
            query_limits::THETA2.check("to", to)?;
            let points = q
                .points
                .unwrap_or(const { query_limits::POINTS.required_default() as usize });
            query_limits::POINTS.check_count_field(points)?;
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

/// What `GET /api/defaults` answers: the benchmark design request, the default robot with
/// the reasons for the values the thesis does not give, and every limit.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct Defaults {
    pub design: DesignRequest,
    pub design_limits: DesignLimits,
    /// Every design method, in the order of the API's list, with its family and, for an
    /// input shaper, its duration (what a page needs to know before it asks).
    pub methods: Vec<MethodEntry>,
    pub output_limits: OutputLimits,
    pub robot: RobotParams,
    pub controller: ControllerParams,
    pub simulation: SimulationParams,
    pub robot_limits: RobotLimits,
    pub chosen_defaults: Vec<ChosenDefault>,
    /// Simulation, sweep, mode table and identification limits (also in docs/api.md).
    pub simulation_limits: Value,
    pub sweep: Value,
    pub modes: Value,
    /// The identification, scoring and modal-plant limits as numbers (kept for scripts that
    /// read them; the descriptors are `identify_limits`, `score_limits`, `modal_limits`).
    pub identify: Value,
    /// `POST /api/identify`'s limits table (also a score request's `identify`).
    pub identify_limits: LimitsTable,
    /// `POST /api/score`'s own fields (its `design` takes `design_limits`).
    pub score_limits: LimitsTable,
    /// `POST /api/calibrate`'s own fields (a `psd` takes `score_limits`' bins, a `record`
    /// `identify_limits`).
    pub calibrate_limits: LimitsTable,
    /// A modal simulation's fields (`POST /api/simulate` with `plant.kind` modal; its
    /// `design` takes `design_limits`).
    pub modal_limits: LimitsTable,
    /// A sweep request's own fields, and `target.value` per target kind.
    pub sweep_limits: SweepLimits,
    /// A robustness study's own fields (its designs take `design_limits`, its sections
    /// `robot_limits`).
    pub robustness_limits: LimitsTable,
    /// An optimisation request's own fields (its `design` takes `design_limits`, its
    /// `robust.robots` sections `robot_limits`; docs/optimize.md).
    pub optimize_limits: LimitsTable,
    pub server: ServerLimits,
}

/// One design method of `GET /api/defaults`' `methods`.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct MethodEntry {
    pub name: Method,
    pub family: MethodFamily,
    /// Whether it takes the hard caps `max_scale` and `max_window_magnitude` (a cap on any
    /// other method is a 422 on the cap's field).
    pub takes_caps: bool,
    /// For an input shaper: how long it lasts and which fields it reads; `null` otherwise.
    #[schema(required = true)]
    pub shaper: Option<ShaperEntry>,
}

crate::named::named_enum! {
    /// What a method is (docs/method.md §2, §5): fitted to the bang-bang, a comparator, or
    /// explicit coefficients.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, utoipa::ToSchema)]
    pub enum MethodFamily {
        Fitted = "fitted",
        Comparator = "comparator",
        Given = "given",
    }
}

/// An input shaper's rules, for a client that checks a request before it sends it.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct ShaperEntry {
    /// Its duration for one mode in damped periods 2π/(ω√(1−ζ²)); convolved over the
    /// distinct modes the durations add up, and a sum ≥ `move_time` is refused (422 on
    /// `move_time`).
    pub periods: f64,
    /// Whether it reads `ei_tolerance` (every shaper reads `damping`).
    pub uses_ei_tolerance: bool,
    /// Its impulses for one mode; convolved over the distinct modes they multiply, and a
    /// product over `design_limits.shaper_impulses_max` is refused (422 on `modes`).
    pub impulses: usize,
}

impl MethodEntry {
    /// `m`'s entry: its family, caps and shaper rules.
    pub fn of(m: Method) -> Self {
        use crate::shaping::MethodKind;
        MethodEntry {
            name: m,
            family: match m.kind() {
                MethodKind::Fitted(_) => MethodFamily::Fitted,
                MethodKind::Comparator(_) => MethodFamily::Comparator,
                MethodKind::Given => MethodFamily::Given,
            },
            takes_caps: m.takes_caps(),
            shaper: m.shaper().map(|s| ShaperEntry {
                periods: s.periods(),
                uses_ei_tolerance: s.uses_ei_tolerance(),
                impulses: s.impulses(),
            }),
        }
    }
}

/// One limits table: a descriptor per field, paths relative to the request.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct LimitsTable {
    pub fields: &'static [FieldLimit],
}

/// A sweep request's limits table, and the limit of `target.value` for each target `kind`.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct SweepLimits {
    pub fields: &'static [FieldLimit],
    pub target: BTreeMap<&'static str, FieldLimit>,
}

/// The design request's limits table and its relations.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct DesignLimits {
    pub fields: &'static [FieldLimit],
    /// grid_points ≥ this × harmonics.
    pub grid_points_per_harmonic_min: usize,
    /// sample_rate × move_time ≤ this.
    pub samples_max: f64,
    /// An input shaper's impulses over its distinct modes, `shaper.impulses`^modes, at most
    /// this (past it a 422 on `modes`).
    pub shaper_impulses_max: usize,
    /// The least fraction of `move_time` an input shaper leaves to its bang-bang: a move
    /// shorter than its duration / (1 − this) is a 422 on `move_time`.
    pub shaper_min_base: f64,
}

/// The limits of a request's `output`: a design's (`fields`, paths within `output`) and a
/// simulation's, the robot's or a modal plant's (`simulation`).
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct OutputLimits {
    pub fields: &'static [FieldLimit],
    pub simulation: &'static [FieldLimit],
}

/// The robot, controller and simulation limits table.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct RobotLimits {
    pub fields: &'static [FieldLimit],
}

/// The server's own limits, as it runs.
#[derive(Debug, Serialize, utoipa::ToSchema)]
pub struct ServerLimits {
    pub body_limit_bytes: usize,
    pub max_concurrent_compute: usize,
    pub jobs: JobLimits,
    pub http: HttpLimits,
    pub budget: Budget,
    pub access: Access,
    pub live: super::live::LiveLimits,
}

/// The benchmark request, the defaults with their reasons, and every limit.
#[utoipa::path(get, path = "/api/defaults", tag = "reference",
    responses((status = OK, description = "defaults", body = Defaults)))]
async fn defaults(State(state): State<AppState>) -> Result<Response, AppError> {
    let c = &state.config;
    let body = Defaults {
        design: DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1),
        design_limits: DesignLimits {
            fields: &limits::DESIGN,
            grid_points_per_harmonic_min: limits::GRID_POINTS_PER_HARMONIC,
            samples_max: limits::SAMPLES_MAX,
            shaper_impulses_max: crate::shaping::MAX_IMPULSES,
            shaper_min_base: crate::shaping::SHAPER_MIN_BASE,
        },
        methods: Method::ALL.iter().map(|&m| MethodEntry::of(m)).collect(),
        output_limits: OutputLimits {
            fields: &limits::OUTPUT,
            simulation: &robot::limits::OUTPUT,
        },
        robot: RobotParams::default(),
        controller: ControllerParams::default(),
        simulation: SimulationParams::default(),
        robot_limits: RobotLimits {
            fields: &robot::limits::FIELDS,
        },
        chosen_defaults: robot::chosen_defaults(),
        simulation_limits: json!({
            "duration_max_s": robot::defaults::DURATION_MAX,
            "settle_time_s": robot::defaults::SETTLE_TIME,
            "steps_max": robot::defaults::STEPS_MAX,
            "output_points_max": robot::defaults::OUTPUT_POINTS_MAX,
            "trajectory_samples_max": robot::defaults::TRAJECTORY_SAMPLES_MAX,
        }),
        sweep: json!({
            "rho_min": crate::study::defaults::rho_min(),
            "rho_max": crate::study::defaults::rho_max(),
            "points": crate::study::defaults::points(),
            "points_max": crate::study::MAX_POINTS,
            "methods_max": crate::study::MAX_METHODS,
        }),
        modes: json!({ "table_rows_max": MODE_TABLE_MAX }),
        identify: json!({
            "body_limit_bytes": super::identify::IDENTIFY_BODY_LIMIT_BYTES,
            "samples_max": crate::identify::limits::SAMPLES_MAX,
            "channels_max": crate::identify::limits::CHANNELS_MAX,
            "value_max": crate::identify::limits::VALUE_MAX,
            "segment": [crate::identify::limits::SEGMENT_MIN, crate::identify::limits::SEGMENT_MAX],
            "overlap_max": crate::identify::limits::OVERLAP_MAX,
            "modes_max": crate::identify::limits::MAX_MODES,
            "free_decay_samples_max": crate::identify::limits::FREE_DECAY_SAMPLES_MAX,
            "free_decay_order": [
                crate::identify::limits::FREE_DECAY_ORDER.min as usize,
                crate::identify::limits::FREE_DECAY_ORDER.max as usize,
            ],
            "score_bins_max": crate::identify::BINS_MAX,
            "klipper_damping_ratios": crate::identify::KLIPPER_DAMPING_RATIOS,
            "modal_modes_max": crate::modal::MODES_MAX,
            "modal_duration_max_s": crate::modal::DURATION_MAX,
            "modal_damping_max": crate::modal::DAMPING_MAX,
        }),
        identify_limits: LimitsTable {
            fields: &crate::identify::limits::IDENTIFY,
        },
        score_limits: LimitsTable {
            fields: &crate::identify::limits::SCORE,
        },
        calibrate_limits: LimitsTable {
            fields: &crate::calibrate::limits::CALIBRATE,
        },
        modal_limits: LimitsTable {
            fields: &crate::modal::limits::MODAL,
        },
        sweep_limits: SweepLimits {
            fields: &crate::study::limits::SWEEP,
            target: crate::study::limits::TARGET.into_iter().collect(),
        },
        robustness_limits: LimitsTable {
            fields: &crate::robustness::limits::ROBUSTNESS,
        },
        optimize_limits: LimitsTable {
            fields: &crate::optimize::limits::OPTIMIZE,
        },
        server: ServerLimits {
            body_limit_bytes: super::BODY_LIMIT_BYTES,
            max_concurrent_compute: c.max_concurrent_compute,
            jobs: c.jobs,
            http: c.http,
            budget: c.budget,
            live: super::live::LiveLimits::default(),
            access: c.access.clone(),
        },
    };
    json_response(StatusCode::OK, &body)
}
