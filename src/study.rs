//! ρ studies: sweeps over several methods, optionally simulating the robot at every point,
//! and the ρ that best meets a target (thesis Fig. 3.9–3.10 and its future work). A study
//! stands on the core's one-method sweep ([`shaping::sweep_then`]) and on the robot; the
//! server runs it for `POST /api/sweep`.
//!
//! A [`SweepRequest`] names a base design, a log-spaced ρ range and the methods to compare;
//! [`run`] designs every (method, ρ) — the fitted methods through [`shaping::sweep_then`]
//! (parallel over the cores, warm-started from each neighbour), the comparators once since ρ
//! does not enter them — simulating each design right after it when asked (each point is
//! designed once), and returns a [`SweepResult`], columnar per method so a chart takes its
//! series as they are. With a [`Target`] it also reports the best point. No HTTP here: the
//! server runs this as a job, the CLI or a script can call it directly.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::limits::{FieldError, FieldLimit, Valid, Validate};
use crate::progress::Progress;
use crate::robot::{self, ControllerParams, RobotError, RobotParams, SimulationParams};
use crate::shaping::{
    self, DesignRequest, Method, Modes, MotorTrajectory, ShapingError, SweepPoint,
};

/// The largest number of ρ values in one sweep.
pub const MAX_POINTS: usize = 500;
/// The largest number of methods in one sweep.
pub const MAX_METHODS: usize = 8;

/// The limits of a sweep request's own fields, read by [`SweepRequest::validate`] and the
/// OpenAPI document (the design's are `shaping::limits::DESIGN`).
pub mod limits {
    use crate::limits::{FieldLimit, count, items, number};
    use crate::shaping::limits::RHO_MAX;

    pub const RHO_MIN: FieldLimit = number(
        "rho_min",
        "",
        (0.0, true),
        RHO_MAX,
        Some(1e-5),
        "smallest ρ; ρ is log-spaced, so above 0",
    );
    pub const RHO_MAX_FIELD: FieldLimit = number(
        "rho_max",
        "",
        (0.0, true),
        RHO_MAX,
        Some(1e2),
        "largest ρ, at least rho_min",
    );
    pub const POINTS: FieldLimit = count(
        "points",
        "",
        1,
        super::MAX_POINTS,
        Some(50.0),
        "log-spaced ρ values from rho_min to rho_max (1: rho_min alone)",
    );
    pub const METHODS: FieldLimit = items(
        "methods",
        1,
        super::MAX_METHODS,
        None,
        "distinct methods to sweep; default the design's own",
    );
    /// Every limit of a sweep request's own fields.
    pub const SWEEP: [FieldLimit; 4] = [RHO_MIN, RHO_MAX_FIELD, POINTS, METHODS];

    /// `target.value` of each kind of [`super::Target`] that has one.
    pub const MAX_PEAK_ACCELERATION: FieldLimit = number(
        "target.value",
        "rad/s²",
        (0.0, true),
        f64::MAX,
        None,
        "max_peak_acceleration: the largest motor's peak acceleration allowed",
    );
    pub const MAX_GAMMA: FieldLimit = number(
        "target.value",
        "",
        (0.0, true),
        f64::MAX,
        None,
        "max_gamma: the largest Γ allowed",
    );
    pub const MAX_MAGNITUDE_DB: FieldLimit = number(
        "target.value",
        "dB",
        (f64::MIN, false),
        f64::MAX,
        None,
        "max_scaled_magnitude_db, max_residual_magnitude_db: the level to attenuate to",
    );
    /// The targets' limits by their `kind`.
    pub const TARGET: [(&str, FieldLimit); 4] = [
        ("max_peak_acceleration", MAX_PEAK_ACCELERATION),
        ("max_gamma", MAX_GAMMA),
        ("max_scaled_magnitude_db", MAX_MAGNITUDE_DB),
        ("max_residual_magnitude_db", MAX_MAGNITUDE_DB),
    ];
}

/// What the best ρ must achieve. Peak acceleration is the largest motor's (rad/s²).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Target {
    /// Peak acceleration at most `value` (rad/s²): the point with the lowest
    /// `residual_magnitude_db` under that cap.
    MaxPeakAcceleration { value: f64 },
    /// Γ at most `value`: the point with the lowest `residual_magnitude_db` under that cap.
    MaxGamma { value: f64 },
    /// `scaled_magnitude_db` at most `value` (dB): the point with the lowest peak
    /// acceleration that attenuates that much.
    MaxScaledMagnitudeDb { value: f64 },
    /// `residual_magnitude_db` at most `value` (dB): the point with the lowest peak
    /// acceleration that attenuates that much.
    MaxResidualMagnitudeDb { value: f64 },
    /// The least simulated residual vibration `a_rv` (needs `simulate: true`).
    LeastResidualVibration,
}

/// A sweep request. Every field but `design` has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SweepRequest {
    /// The base design; its `rho` is replaced by each swept value.
    pub design: DesignRequest,
    /// Smallest ρ, (0, 1e6].
    #[serde(default = "defaults::rho_min")]
    pub rho_min: f64,
    /// Largest ρ, [rho_min, 1e6].
    #[serde(default = "defaults::rho_max")]
    pub rho_max: f64,
    /// Log-spaced ρ values from rho_min to rho_max, 1..=500 (1: rho_min alone).
    #[serde(
        default = "defaults::points",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub points: usize,
    /// Methods to sweep, 1..=8 distinct (default: the design's own).
    #[serde(default)]
    pub methods: Option<Vec<Method>>,
    /// Simulate the robot at every point too (slower: one simulation per point).
    #[serde(default)]
    pub simulate: bool,
    /// The robot, controller and simulation settings of those simulations (defaults: the
    /// robot module's, as in a simulation request).
    #[serde(default)]
    pub robot: RobotParams,
    #[serde(default)]
    pub controller: ControllerParams,
    #[serde(default)]
    pub simulation: SimulationParams,
    /// What the best ρ must achieve (none: no best is chosen).
    #[serde(default)]
    pub target: Option<Target>,
}

/// The defaults of a sweep, each its field's in [`limits`]: the lead's benchmark range
/// (thesis Fig. 3.9).
pub mod defaults {
    use super::limits;

    pub fn rho_min() -> f64 {
        const { limits::RHO_MIN.required_default() }
    }
    pub fn rho_max() -> f64 {
        const { limits::RHO_MAX_FIELD.required_default() }
    }
    pub fn points() -> usize {
        const { limits::POINTS.required_default() as usize }
    }
}

/// What stops a study's run (a sweep, an optimisation; a robustness study's, with the design
/// it is about): a field out of range, a cancel, the shaping core or the robot failing.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StudyError {
    /// A request field out of range (`field` is a path such as `design.rho`, `points`,
    /// `max_iterations` or `robust.robots[1].k5`).
    #[error(transparent)]
    Field(#[from] FieldError),
    /// The caller cancelled the run.
    #[error("cancelled")]
    Cancelled,
    /// The shaping core failed for the whole run (not one point of a sweep): the start
    /// design or a candidate of an optimisation.
    #[error(transparent)]
    Shaping(ShapingError),
    /// The robot, controller or simulation settings cannot be simulated with this design
    /// ([`robot::SimulationRequest::check`]; `field` is a path such as `robot.p1`,
    /// `simulation.duration` or `design.gear_ratio`), or a simulation failed.
    #[error(transparent)]
    Robot(RobotError),
}

crate::limits::field_error_of!(StudyError);

impl StudyError {
    /// The request field at fault, if the error is about one.
    pub fn field(&self) -> Option<&str> {
        match self {
            StudyError::Field(e) => Some(e.field()),
            StudyError::Shaping(e) => e.field(),
            StudyError::Robot(e) => e.field(),
            StudyError::Cancelled => None,
        }
    }
}

/// A robot error, its cancel a cancel and its field error a field error of the run.
impl From<RobotError> for StudyError {
    fn from(e: RobotError) -> Self {
        match e {
            RobotError::Cancelled { .. } | RobotError::Shaping(ShapingError::Cancelled) => {
                StudyError::Cancelled
            }
            RobotError::Field(f) => StudyError::Field(f),
            e => StudyError::Robot(e),
        }
    }
}

/// A shaping error, its cancel a cancel and its field error a field error of the run.
impl From<ShapingError> for StudyError {
    fn from(e: ShapingError) -> Self {
        match e {
            ShapingError::Cancelled => StudyError::Cancelled,
            ShapingError::Field(f) => StudyError::Field(f),
            e => StudyError::Shaping(e),
        }
    }
}

/// Everything that stops a sweep.
pub type SweepError = StudyError;

/// The swept numbers of one method, columnar: element k of each column is at `rho[k]` of the
/// result. A point whose design failed has `null` in its number columns and its reason in
/// `error`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct MethodSweep {
    pub method: Method,
    /// True for the comparators: ρ does not enter them, so every point is the same design.
    pub rho_independent: bool,
    pub gamma: Vec<Option<f64>>,
    pub scale: Vec<Option<f64>>,
    /// The largest motor's peak acceleration (rad/s²).
    pub peak_acceleration: Vec<Option<f64>>,
    pub scaled_magnitude_db: Vec<Option<f64>>,
    pub residual_magnitude_db: Vec<Option<f64>>,
    pub fit_error_l2: Vec<Option<f64>>,
    pub fit_error_l1: Vec<Option<f64>>,
    pub max_abs_profile: Vec<Option<f64>>,
    /// The solver's status per point (`solved`, `closed_form`, …; `error` if it failed).
    pub solver_status: Vec<String>,
    /// Design time per point (ms).
    pub solver_time_ms: Vec<Option<f64>>,
    pub error: Vec<Option<String>>,
    /// Simulated metrics per point, when the request asked for them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulated: Option<SimulatedColumns>,
    /// The index of this method's best point for the target, if any point meets it.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub best: Option<usize>,
}

/// Simulated metrics per point (see `robot::Metrics` for their definitions).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulatedColumns {
    /// Residual vibration a_rv (m/s², peak-to-peak end-point acceleration after the move).
    pub a_rv: Vec<Option<f64>>,
    /// Residual end-point excursion Δxy (m).
    pub delta_xy: Vec<Option<f64>>,
    /// Residual link-angle excursion, the larger link's (rad).
    pub link_deviation: Vec<Option<f64>>,
    /// Settling time t_s after the move (s); a lower bound where `settled` is false.
    pub settling_time: Vec<Option<f64>>,
    pub settled: Vec<Option<bool>>,
    /// Largest motor torque, the larger motor's (N m).
    pub peak_torque: Vec<Option<f64>>,
    /// Why the simulation of a point failed.
    pub error: Vec<Option<String>>,
}

/// The best point for the target over every method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Best {
    pub method: Method,
    pub index: usize,
    pub rho: f64,
    /// What was minimised at that point (dB, rad/s² or m/s², per the target).
    pub value: f64,
    /// What was minimised, in words.
    pub criterion: String,
}

/// A sweep's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SweepResult {
    /// The swept ρ values, shared by every method.
    pub rho: Vec<f64>,
    pub methods: Vec<MethodSweep>,
    pub simulated: bool,
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub target: Option<Target>,
    /// The best point over every method; null without a target or if no point meets it.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub best: Option<Best>,
    /// Why there is no best, when a target was given but none is.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub best_reason: Option<String>,
}

impl SweepRequest {
    /// The methods swept: the request's, or the design's own.
    pub fn methods(&self) -> Vec<Method> {
        self.methods
            .clone()
            .unwrap_or_else(|| vec![self.design.method])
    }

    /// The simulation request of one point: `design` on the sweep's robot, controller and
    /// simulation settings.
    fn simulation_request(&self, design: DesignRequest) -> robot::SimulationRequest {
        robot::SimulationRequest {
            robot: self.robot.clone(),
            controller: self.controller.clone(),
            simulation: self.simulation.clone(),
            ..robot::SimulationRequest::from_design(design)
        }
    }

    /// The swept ρ values.
    pub fn rhos(&self) -> Vec<f64> {
        if self.points == 1 {
            vec![self.rho_min]
        } else {
            shaping::log_space(self.rho_min, self.rho_max, self.points)
        }
    }
}

/// A sweep ready to run ([`run`] takes only a `Valid` one).
impl Validate for SweepRequest {
    type Error = SweepError;

    /// Check every field (the design once per method, since the caps depend on the method).
    fn validate(&self) -> Result<(), SweepError> {
        limits::RHO_MIN.check_field(self.rho_min)?;
        // The table's range, from rho_min up.
        FieldLimit {
            min: self.rho_min,
            min_exclusive: false,
            ..limits::RHO_MAX_FIELD
        }
        .check_field(self.rho_max)?;
        limits::POINTS.check_count_field(self.points)?;
        if let Modes::FromRobot(_) = self.design.modes {
            // Each ρ's command moves through its own configurations, so one list of modes
            // would not be "the robot's" for every point; per point it costs the sweep its
            // warm start. Refused, with the way to do it.
            return Err(SweepError::Field(FieldError::Rule {
                field: "design.modes".into(),
                message: "expected listed modes for a sweep: modes \"robot\" depend on each \
                          ρ's command (docs/method.md §4.4); design at one ρ with modes \
                          \"robot\" (POST /api/design) and sweep the modes of its \
                          segment_modes; got \"robot\""
                    .into(),
            }));
        }
        let methods = self.methods();
        limits::METHODS.check_count_field(methods.len())?;
        for (i, m) in methods.iter().enumerate() {
            if methods[..i].contains(m) {
                return Err(SweepError::invalid(
                    format!("methods[{i}]"),
                    m.name(),
                    "distinct methods",
                ));
            }
            let mut d = self.design.clone();
            d.method = *m;
            d.validate().map_err(|e| match e {
                ShapingError::Field(FieldError::OutOfRange(e)) => SweepError::invalid(
                    format!("design.{}", e.field),
                    e.value,
                    if *m == self.design.method {
                        e.expected
                    } else {
                        format!("{} (for method {})", e.expected, m.name())
                    },
                ),
                other => SweepError::Shaping(other),
            })?;
        }
        if self.simulate {
            // Every check the simulations will make (the robot, controller and simulation
            // sections, two joints, the belt ratio, duration past the move, a stable RK4
            // step, …), once per method, before anything is designed. ρ enters none of them.
            for m in &methods {
                let mut d = self.design.clone();
                d.method = *m;
                self.simulation_request(d)
                    .check()
                    .map_err(SweepError::Robot)?;
            }
        } else {
            // Unused without simulation, but a bad value is still a bad request.
            self.robot.validate().map_err(SweepError::Robot)?;
            self.controller.validate().map_err(SweepError::Robot)?;
            self.simulation.validate().map_err(SweepError::Robot)?;
        }
        match self.target {
            Some(Target::MaxPeakAcceleration { value }) => {
                limits::MAX_PEAK_ACCELERATION.check_field(value)?
            }
            Some(Target::MaxGamma { value }) => limits::MAX_GAMMA.check_field(value)?,
            Some(Target::MaxScaledMagnitudeDb { value })
            | Some(Target::MaxResidualMagnitudeDb { value }) => {
                limits::MAX_MAGNITUDE_DB.check_field(value)?
            }
            Some(Target::LeastResidualVibration) if !self.simulate => {
                return Err(SweepError::invalid(
                    "target",
                    "least_residual_vibration",
                    "a design target, or simulate: true (a_rv is simulated)",
                ));
            }
            _ => {}
        }
        Ok(())
    }
}

/// Run a sweep, reporting into `progress` and stopping soon after `progress.cancel()`. Its
/// units are the designs, and the simulations when simulating: it adds them all to the
/// total before the first.
pub fn run(req: Valid<&SweepRequest>, progress: &Progress) -> Result<SweepResult, SweepError> {
    let rhos = req.rhos();
    let methods = req.methods();
    let designs: usize = methods
        .iter()
        .map(|m| if m.is_fit() { rhos.len() } else { 1 })
        .sum();
    // A unit is a design, and a simulation when simulating.
    let units = if req.simulate { 2 * designs } else { designs };
    progress.add_total(units as u64);
    let mut out = Vec::with_capacity(methods.len());
    for &m in &methods {
        if progress.is_cancelled() {
            return Err(SweepError::Cancelled);
        }
        let mut base = req.design.clone();
        base.method = m;
        // ρ does not enter a comparator: design (and simulate) it once, repeat it at every ρ.
        let designed = if m.is_fit() { &rhos[..] } else { &rhos[..1] };
        // Each point's simulation runs on its own design's trajectory, right after it.
        let simulate = |trajectory: MotorTrajectory| simulate_point(*req, &trajectory, progress);
        let then: Option<&(dyn Fn(MotorTrajectory) -> Simulated + Sync)> =
            req.simulate.then_some(&simulate);
        let mut points =
            shaping::sweep_then(&base, designed, progress, then).map_err(|e| match e {
                ShapingError::Cancelled => SweepError::Cancelled,
                e => SweepError::Shaping(e),
            })?;
        if progress.is_cancelled() {
            return Err(SweepError::Cancelled);
        }
        if req.simulate {
            // A failed design has no simulation, but its unit of work is done.
            let failed = points.iter().filter(|(p, _)| p.metrics.is_none()).count();
            progress.advance(failed as u64);
        }
        if !m.is_fit() {
            let (one, sim) = points.remove(0);
            points = rhos
                .iter()
                .map(|&rho| (SweepPoint { rho, ..one.clone() }, sim.clone()))
                .collect();
        }
        let (points, sims): (Vec<SweepPoint>, Vec<Option<Simulated>>) = points.into_iter().unzip();
        let mut col = columns(m, &points);
        if req.simulate {
            col.simulated = Some(simulated_columns(sims));
        }
        out.push(col);
    }
    if progress.is_cancelled() {
        return Err(SweepError::Cancelled);
    }
    let mut result = SweepResult {
        rho: rhos,
        methods: out,
        simulated: req.simulate,
        target: req.target,
        best: None,
        best_reason: None,
    };
    choose_best(&mut result);
    Ok(result)
}

/// One point's simulated metrics, or why its simulation failed; `None` if cancelled.
type Simulated = Option<Result<robot::Metrics, String>>;

/// Simulate one point's designed trajectory on the sweep's robot, controller and settings
/// (checked once per method by [`SweepRequest::validate`]). A cancel stops the simulations
/// in flight too, within a fraction of a millisecond.
fn simulate_point(
    req: &SweepRequest,
    trajectory: &MotorTrajectory,
    progress: &Progress,
) -> Simulated {
    if progress.is_cancelled() {
        return None;
    }
    let r = match robot::simulate_trajectory_with(
        trajectory,
        &req.robot,
        &req.controller,
        &req.simulation,
        // Cancelled with the study; its periods are its own, the study counts it as one.
        &progress.part(),
    ) {
        Err(RobotError::Cancelled { .. }) => return None,
        r => r.map(|r| r.metrics).map_err(|e| e.to_string()),
    };
    progress.advance(1);
    Some(r)
}

/// The simulated columns of one method: a point whose design failed has no simulation; one
/// whose simulation failed has its reason in `error`.
fn simulated_columns(sims: Vec<Option<Simulated>>) -> SimulatedColumns {
    let mut c = SimulatedColumns::default();
    for s in sims {
        let s = s.flatten();
        let m = s.as_ref().and_then(|r| r.as_ref().ok());
        c.a_rv.push(m.map(|m| m.a_rv));
        c.delta_xy.push(m.map(|m| m.delta_xy));
        c.link_deviation
            .push(m.map(|m| m.link_deviation[0].max(m.link_deviation[1])));
        c.settling_time.push(m.map(|m| m.settling_time));
        c.settled.push(m.map(|m| m.settled));
        c.peak_torque
            .push(m.map(|m| m.peak_torque[0].max(m.peak_torque[1])));
        c.error.push(match s {
            Some(Err(e)) => Some(e),
            Some(Ok(_)) => None,
            None => Some("no design at this point".to_string()),
        });
    }
    c
}

fn columns(method: Method, points: &[SweepPoint]) -> MethodSweep {
    let col = |f: &dyn Fn(&shaping::SweepMetrics) -> f64| -> Vec<Option<f64>> {
        points.iter().map(|p| p.metrics.as_ref().map(f)).collect()
    };
    MethodSweep {
        method,
        rho_independent: !method.is_fit(),
        gamma: col(&|m| m.gamma),
        scale: col(&|m| m.scale),
        peak_acceleration: col(&|m| m.peak_acceleration.iter().copied().fold(0.0, f64::max)),
        scaled_magnitude_db: col(&|m| m.scaled_magnitude_db),
        residual_magnitude_db: col(&|m| m.residual_magnitude_db),
        fit_error_l2: col(&|m| m.fit_error_l2),
        fit_error_l1: col(&|m| m.fit_error_l1),
        max_abs_profile: col(&|m| m.max_abs_profile),
        solver_status: points
            .iter()
            .map(|p| {
                p.metrics.as_ref().map_or_else(
                    || "error".to_string(),
                    |m| m.solver.status.name().to_string(),
                )
            })
            .collect(),
        solver_time_ms: col(&|m| m.solver.time_ms),
        error: points.iter().map(|p| p.error.clone()).collect(),
        simulated: None,
        best: None,
    }
}

/// For each method, and over all of them, the point that best meets the target.
fn choose_best(r: &mut SweepResult) {
    let Some(target) = r.target else {
        return;
    };
    // (feasible?, value to minimise) per point.
    let score = |m: &MethodSweep, k: usize| -> Option<f64> {
        let peak = m.peak_acceleration[k]?;
        match target {
            Target::MaxPeakAcceleration { value } => {
                (peak <= value).then_some(m.residual_magnitude_db[k]?)
            }
            Target::MaxGamma { value } => {
                (m.gamma[k]? <= value).then_some(m.residual_magnitude_db[k]?)
            }
            Target::MaxScaledMagnitudeDb { value } => {
                (m.scaled_magnitude_db[k]? <= value).then_some(peak)
            }
            Target::MaxResidualMagnitudeDb { value } => {
                (m.residual_magnitude_db[k]? <= value).then_some(peak)
            }
            Target::LeastResidualVibration => m.simulated.as_ref()?.a_rv[k],
        }
    };
    let criterion = match target {
        Target::MaxPeakAcceleration { .. } | Target::MaxGamma { .. } => {
            "lowest residual_magnitude_db (dB) under the cap"
        }
        Target::MaxScaledMagnitudeDb { .. } | Target::MaxResidualMagnitudeDb { .. } => {
            "lowest peak acceleration (rad/s²) that meets the attenuation"
        }
        Target::LeastResidualVibration => "lowest simulated a_rv (m/s²)",
    };
    let mut overall: Option<(usize, usize, f64)> = None;
    for (mi, m) in r.methods.iter_mut().enumerate() {
        let mut best: Option<(usize, f64)> = None;
        for k in 0..r.rho.len() {
            if let Some(v) = score(m, k) {
                if best.is_none_or(|(_, b)| v < b) {
                    best = Some((k, v));
                }
            }
        }
        m.best = best.map(|(k, _)| k);
        if let Some((k, v)) = best {
            if overall.is_none_or(|(_, _, b)| v < b) {
                overall = Some((mi, k, v));
            }
        }
    }
    match overall {
        Some((mi, k, v)) => {
            r.best = Some(Best {
                method: r.methods[mi].method,
                index: k,
                rho: r.rho[k],
                value: v,
                criterion: criterion.to_string(),
            })
        }
        None => r.best_reason = Some("no swept point meets the target".to_string()),
    }
}
