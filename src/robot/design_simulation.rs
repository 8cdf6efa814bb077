//! A design's answer with its simulation (`POST /api/design`'s `output.simulation`,
//! docs/api.md *A design with its simulation*): the move of the same solve, sampled at the
//! controller's rate, simulated on the robot, and what an engineer tuning by the robot
//! should be told beside the numbers ([`Warning`]). The live page asks for it on every
//! design change, so the figures it tunes by are the robot's (thesis eq. 4.9–4.11), not only
//! the spectrum's.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::limits::{FieldError, OutOfRange};
use crate::progress::Progress;
use crate::shaping::{
    self, DesignRequest, DesignResult, Designer, Output, Recent, ShapingError, Solver,
};
use crate::table::{Table, TableError, Tabular};

use super::error::RobotError;
use super::metrics::Metrics;
use super::params::{ControllerParams, RobotParams, SimulationParams};
use super::segment_modes::{ResolvedModes, resolve_segment_modes};
use super::simulate::{SimulationOutput, SimulationRequest, SimulationResult, SimulationSeries};

/// A peak acceleration above this multiple of the bang-bang's (G, thesis eq. 3.13–3.14) is
/// flagged: the frequency penalty keeps deepening the spectrum's troughs while the robot's
/// residual, set then by its configuration-dependent inertia, grows (docs/api.md).
pub const PEAK_OVER_BANG_BANG_WARNING: f64 = 10.0;

/// Relative slack of a cap before a design counts as over it (the QP's own tolerance).
const CAP_SLACK: f64 = 1e-6;

/// What `output.simulation` asks: the robot, controller and simulation sections of
/// `POST /api/simulate` (each defaulted), and which series the answer carries.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DesignSimulation {
    #[serde(default)]
    pub robot: RobotParams,
    #[serde(default)]
    pub controller: ControllerParams,
    #[serde(default)]
    pub simulation: SimulationParams,
    /// The series the answer's `simulation.series` carries, each at most once (default
    /// none: the metrics alone).
    #[serde(default)]
    pub series: Vec<SimulationSeries>,
    /// At most this many samples of each series, 2..=20001, as a simulation's
    /// `output.points`; absent: every kept sample.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::integral::option"
    )]
    pub points: Option<usize>,
}

/// Something about the simulated design the numbers alone do not say.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum WarningKind {
    /// G above [`PEAK_OVER_BANG_BANG_WARNING`].
    PeakOverBangBang,
    /// A motor's computed torque exceeded its limit for some time (`metrics.saturated_time`).
    TorqueSaturated,
    /// |a| still above the settling tolerance at the end of the simulation.
    Unsettled,
    /// G above the request's `max_scale`, or a window magnitude above its
    /// `max_window_magnitude`, by more than the solver's tolerance.
    OverCap,
}

/// One warning: its kind and a sentence with the figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Warning {
    pub kind: WarningKind,
    pub message: String,
}

/// The simulation of a design's answer: `POST /api/simulate`'s result of the same move (its
/// series as `series` and `points` ask), and the warnings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulatedDesign {
    #[serde(flatten)]
    pub result: SimulationResult,
    /// Empty when nothing applies.
    pub warnings: Vec<Warning>,
    /// `true` when the simulation is the one a recent request of the same design and
    /// sections ran ([`SimulationCache`]; its `integrator.time_ms` is that run's): the page
    /// asks for a step's figures, then for the same simulation's series.
    #[serde(default)]
    pub cached: bool,
}

/// What the simulation of a design depends on: the design (its own sampling rate aside: the
/// move is sampled at the controller's) and the three sections.
#[derive(Debug, PartialEq, Serialize)]
struct SimulationKey {
    design: DesignRequest,
    robot: RobotParams,
    controller: ControllerParams,
    simulation: SimulationParams,
}

/// Simulations of designs kept whole, at most this many samples each (the largest
/// `output.points`: a chart's series, not a long record's).
pub const SIMULATION_CACHE_MAX_SAMPLES: usize = super::limits::OUTPUT_POINTS.max as usize;

/// The `capacity` most recently used whole simulations of designs (each at most
/// [`SIMULATION_CACHE_MAX_SAMPLES`] samples, ≈ 2 MB), which [`design_simulated`] looks up
/// before it simulates: a request that asks again for the same design on the same robot,
/// controller and simulation settings — other series, other points — simulates nothing.
#[derive(Debug)]
pub struct SimulationCache(Recent<SimulationKey, Arc<SimulationResult>>);

impl SimulationCache {
    /// Room for `capacity` simulations (at least one).
    pub fn new(capacity: usize) -> Self {
        SimulationCache(Recent::with_hasher(capacity, Default::default()))
    }

    /// Whether the simulation of `design` under `sim` is kept: [`design_simulated`] would
    /// then only design (or look up) the command and thin the kept series.
    pub fn holds(&self, design: &DesignRequest, sim: &DesignSimulation) -> bool {
        self.0.contains(&SimulationKey::new(design, sim))
    }
}

impl SimulationKey {
    /// The key of `design`'s simulation under `sim`, without the design's sampling rate (the
    /// move is sampled at the controller's).
    fn new(design: &DesignRequest, sim: &DesignSimulation) -> Self {
        SimulationKey {
            design: DesignRequest {
                sample_rate: 0.0,
                ..design.clone()
            },
            robot: sim.robot.clone(),
            controller: sim.controller.clone(),
            simulation: sim.simulation.clone(),
        }
    }
}

impl DesignSimulation {
    /// The simulation request of `design`'s move under these sections.
    fn request(&self, design: &DesignRequest) -> SimulationRequest {
        SimulationRequest {
            robot: self.robot.clone(),
            controller: self.controller.clone(),
            simulation: self.simulation.clone(),
            output: self.output(),
            ..SimulationRequest::from_design(design.clone())
        }
    }

    /// The series and points the answer carries, as a simulation's `output`.
    fn output(&self) -> SimulationOutput {
        SimulationOutput {
            series: Some(self.series.clone()),
            points: self.points,
        }
    }

    /// Every check the simulation of `design` makes before it runs (those of
    /// [`SimulationRequest::check`]), errors naming the field as the design route's body has
    /// it: the design's own fields at the top (`gear_ratio`), the rest under
    /// `output.simulation` (`output.simulation.robot.p1`, `output.simulation.series[1]`).
    pub fn check(&self, design: &DesignRequest) -> Result<(), RobotError> {
        self.request(design).check().map_err(at_route)
    }
}

/// A simulation request's field, renamed as the design route's body has it.
fn route_field(field: &str) -> String {
    if let Some(f) = field.strip_prefix("design.") {
        f.to_string()
    } else if let Some(f) = field.strip_prefix("output.") {
        format!("output.simulation.{f}")
    } else {
        format!("output.simulation.{field}")
    }
}

fn at_route(e: RobotError) -> RobotError {
    match e {
        RobotError::Field(f) => RobotError::Field(renamed(f)),
        RobotError::Shaping(ShapingError::Field(f)) => {
            RobotError::Shaping(ShapingError::Field(renamed(f)))
        }
        other => other,
    }
}

fn renamed(e: FieldError) -> FieldError {
    match e {
        FieldError::OutOfRange(o) => FieldError::OutOfRange(OutOfRange {
            field: route_field(&o.field),
            ..o
        }),
        FieldError::Rule { field, message } => FieldError::Rule {
            field: route_field(&field),
            message,
        },
    }
}

/// Design `design` (by `designer`), as `output` asks, and simulate the move of the same
/// solve, sampled at the controller's rate, under `sim` (or take that simulation from
/// `simulations`, where a recent request ran it): the answer of `POST /api/design` with
/// `output.simulation`. Its metrics are those `POST /api/simulate` gives the same design
/// request at the controller's sample rate.
pub fn design_simulated(
    designer: &dyn Designer,
    simulations: &SimulationCache,
    design: &DesignRequest,
    output: &Output,
    sim: &DesignSimulation,
    progress: &Progress,
) -> Result<(DesignResult, SimulatedDesign), RobotError> {
    sim.check(design)?;
    let key = SimulationKey::new(design, sim);
    let (result, whole, cached) = match simulations.0.get(&key) {
        Some(whole) => (designer.design(design, output, progress)?, whole, true),
        None => {
            let (result, trajectory) = shaping::design_and_trajectory(
                designer,
                design,
                output,
                sim.controller.sample_rate,
                progress,
            )?;
            let whole = Arc::new(
                super::simulate::simulate_trajectory_with(
                    &trajectory,
                    &sim.robot,
                    &sim.controller,
                    &sim.simulation,
                    progress,
                )
                .map_err(at_route)?,
            );
            if whole.series.t.len() <= SIMULATION_CACHE_MAX_SAMPLES {
                simulations.0.put(key, Arc::clone(&whole));
            }
            (result, whole, false)
        }
    };
    let t_sim = whole.series.t.last().copied().unwrap_or(whole.command_end);
    let shaped = whole.shaped(&sim.output());
    let warnings = warnings(design, &result, &shaped.metrics, t_sim, &sim.robot);
    Ok((
        result,
        SimulatedDesign {
            result: shaped,
            warnings,
            cached,
        },
    ))
}

/// The warnings of a simulated design (each in [`WarningKind`]'s order); `t_sim` is the
/// simulation's last sample (s).
pub fn warnings(
    design: &DesignRequest,
    result: &DesignResult,
    m: &Metrics,
    t_sim: f64,
    robot: &RobotParams,
) -> Vec<Warning> {
    let mut out = Vec::new();
    if result.scale > PEAK_OVER_BANG_BANG_WARNING {
        out.push(Warning {
            kind: WarningKind::PeakOverBangBang,
            message: format!(
                "peak acceleration {:.3}× the bang-bang's (over {PEAK_OVER_BANG_BANG_WARNING}×): \
                 the robot's residual is set by its configuration-dependent inertia here, not \
                 by the spectrum",
                result.scale
            ),
        });
    }
    for (i, &t) in m.saturated_time.iter().enumerate() {
        if t > 0.0 {
            out.push(Warning {
                kind: WarningKind::TorqueSaturated,
                message: format!(
                    "motor {}'s torque at its limit ±{} N m for {:.4} s",
                    i + 1,
                    robot.torque_limit[i],
                    t
                ),
            });
        }
    }
    if !m.settled {
        out.push(Warning {
            kind: WarningKind::Unsettled,
            message: format!(
                "not settled by T_sim = {t_sim} s: |a| still above {} m/s² at its end",
                m.settling_tolerance
            ),
        });
    }
    if let Some(cap) = design.max_scale {
        if result.scale > cap * (1.0 + CAP_SLACK) {
            out.push(Warning {
                kind: WarningKind::OverCap,
                message: format!(
                    "G = {:.6} over the cap max_scale = {cap} (solver status {})",
                    result.scale, result.solver.status
                ),
            });
        }
    }
    if let Some(cap) = design.max_window_magnitude {
        let worst = result.window_magnitude.iter().copied().fold(0.0, f64::max);
        if worst > cap * (1.0 + CAP_SLACK) {
            out.push(Warning {
                kind: WarningKind::OverCap,
                message: format!(
                    "a window magnitude {worst:.6e} over the cap max_window_magnitude = {cap} \
                     (solver status {})",
                    result.solver.status
                ),
            });
        }
    }
    out
}

/// `POST /api/design`'s JSON answer (and `cmdshape design`'s, a batch's design line's): the
/// design report, with modes `"robot"` what they resolved to, and with `output.simulation`
/// its simulation on the robot.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DesignAnswer {
    #[serde(flatten)]
    pub design: DesignResult,
    /// With modes `"robot"`: each segment's configuration and modes, and the fixed point
    /// that found them (docs/method.md §4.4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segment_modes: Option<ResolvedModes>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulatedDesign>,
}

impl Tabular for DesignAnswer {
    fn name(&self) -> &'static str {
        self.design.name()
    }

    /// The design's table (a CSV never carries a simulation: `output` is JSON only).
    fn table(&self) -> Result<Table, TableError> {
        self.design.table()
    }
}

/// The design answer of `req` on the default robot, without a simulation: its modes
/// `"robot"` filled (errors name the design's fields), then designed.
pub fn design_answer(req: &DesignRequest) -> Result<DesignAnswer, RobotError> {
    let mut req = req.clone();
    let segment_modes = resolve_segment_modes(
        &mut req,
        &RobotParams::default(),
        &ControllerParams::default(),
        &Solver,
        &Progress::new(),
    )?;
    Ok(DesignAnswer {
        design: shaping::design(&req)?,
        segment_modes,
        simulation: None,
    })
}
