//! A command optimised against the simulated robot (docs/optimize.md): the coefficients of
//! a design's basis — same basis, L, T and segments — that minimise the residual vibration
//! the full nonlinear simulation leaves (`a_rv`, `delta_xy`, or both), on the nominal robot or
//! on the mean over a set of perturbed robots, at no higher peak acceleration than the
//! start's.
//!
//! [`optimize`] takes an [`OptimizeRequest`] and returns an [`OptimizeResult`]. The search
//! is Levenberg–Marquardt on a smooth residual — the residual window's end-point
//! accelerations simulated on a gradient model whose Coulomb friction is smoothed — with
//! finite-difference Jacobians simulated in parallel; every candidate step is judged on the
//! full model's objective and taken only if it lowers it, so `history` only falls. No HTTP
//! here: the server runs this as a job, the CLI calls it directly.

mod search;

use serde::{Deserialize, Serialize};

use crate::limits::{FieldError, Validate};
use crate::robot::{self, ControllerParams, Metrics, RobotParams, SimulationParams};
use crate::shaping::{DesignRequest, DesignResult, Method};
use crate::study::StudyError;

pub use search::optimize;

/// What the optimiser minimises, from the full model's metrics (mean over the robots).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Peak-to-peak |p̈| over the residual window (m/s², thesis eq. 4.9–4.10).
    #[default]
    ARv,
    /// Largest end-point excursion over the residual window (m, thesis eq. 4.11).
    DeltaXy,
    /// a_rv / a_rv,start + Δxy / Δxy,start: both, each relative to the start's (2 at the start).
    ARvAndDeltaXy,
}

/// Robots to minimise the mean over: each a partial robot section (`{"k5": 2.56}`), merged
/// over the request's `robot`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Robust {
    /// 1..=8 partial robot sections; `{}` is the nominal robot itself.
    #[cfg_attr(feature = "openapi", schema(value_type = Vec<Object>))]
    pub robots: Vec<serde_json::Map<String, serde_json::Value>>,
}

/// An optimisation request, shared by the CLI and `POST /api/optimize`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct OptimizeRequest {
    /// The start: a fitted design (`closed_form`, `constrained_l2`, `l1`) or explicit
    /// coefficients (`given`); default the `l1` benchmark at ρ = 0.5. Its `max_scale`, when
    /// set, caps the peak acceleration factor; otherwise the start's peak is the cap.
    #[serde(default = "defaults::design")]
    pub design: DesignRequest,
    #[serde(default)]
    pub robot: RobotParams,
    #[serde(default)]
    pub controller: ControllerParams,
    #[serde(default)]
    pub simulation: SimulationParams,
    #[serde(default)]
    pub objective: Objective,
    /// Minimise the mean over these robots instead of the nominal robot alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<Robust>,
    /// Levenberg–Marquardt iterations, 1..=100.
    #[serde(
        default = "defaults::max_iterations",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub max_iterations: usize,
}

/// The defaults of a request, each its field's in [`limits`].
pub mod defaults {
    use super::limits;
    use crate::shaping::{Basis, DesignRequest, Method};

    /// The `l1` benchmark at ρ = 0.5, the least a_rv of an `l1` sweep (docs/validation.md).
    pub fn design() -> DesignRequest {
        DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1)
    }
    pub fn max_iterations() -> usize {
        const { limits::MAX_ITERATIONS.required_default() as usize }
    }
}

/// The limits of an optimisation request's own fields (the design's are
/// `shaping::limits::DESIGN`, the robot's `robot::limits::FIELDS`).
pub mod limits {
    use crate::limits::{FieldLimit, count, items};

    pub const MAX_ITERATIONS: FieldLimit = count(
        "max_iterations",
        "",
        1,
        100,
        Some(25.0),
        "Levenberg–Marquardt iterations; each simulates L + 1 short moves and 4 whole ones \
         per robot",
    );
    pub const ROBOTS: FieldLimit = items(
        "robust.robots",
        1,
        8,
        None,
        "robots of the robust mean, each a partial robot section over `robot`",
    );
    /// Every limit of an optimisation request's own fields.
    pub const OPTIMIZE: [FieldLimit; 2] = [MAX_ITERATIONS, ROBOTS];
}

/// What the optimisation returns.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct OptimizeResult {
    /// The optimised command's design report, as `POST /api/design` gives it for `request`.
    pub design: DesignResult,
    /// The optimised command's simulation metrics on the nominal robot.
    pub metrics: Metrics,
    /// The start's simulation metrics on the nominal robot.
    pub start_metrics: Metrics,
    /// The objective at the start, then after each iteration (the full model's, so it
    /// never rises).
    pub history: Vec<f64>,
    /// A design request that reproduces the result exactly (`"method": "given"`).
    pub request: DesignRequest,
    pub objective: Objective,
    /// Per robot of `robust.robots`, the metrics of the start and of the result (absent
    /// without `robust`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustMetrics>,
    /// Largest peak acceleration factor max|g| / θ̈_BB allowed, and the result's.
    pub peak_scale_cap: f64,
    pub peak_scale: f64,
    /// Why the search stopped.
    pub stop: Stop,
    /// Iterations run, steps taken, simulations run, wall time (ms).
    pub iterations: usize,
    pub accepted_steps: usize,
    pub simulations: u64,
    pub time_ms: f64,
}

/// The metrics of each robot of a robust optimisation.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct RobustMetrics {
    pub start_metrics: Vec<Metrics>,
    pub metrics: Vec<Metrics>,
}

/// Why a search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// `max_iterations` reached.
    MaxIterations,
    /// Three iterations in a row found no step that lowers the objective.
    NoDescent,
}

/// Everything that stops an optimisation.
pub type OptimizeError = StudyError;

impl Default for OptimizeRequest {
    fn default() -> Self {
        OptimizeRequest {
            design: defaults::design(),
            robot: RobotParams::default(),
            controller: ControllerParams::default(),
            simulation: SimulationParams::default(),
            objective: Objective::default(),
            robust: None,
            max_iterations: defaults::max_iterations(),
        }
    }
}

impl OptimizeRequest {
    /// The RK4 steps of every simulation the optimisation may run: per iteration and robot,
    /// L + 1 (versine: segments × L + 1) simulations of the gradient model and one of the
    /// full model per damping factor tried; the start's and the two nominal ones at the end.
    pub fn simulation_steps(&self) -> f64 {
        let robots = self.robust.as_ref().map_or(1, |r| r.robots.len()) as f64;
        let coefficients = match self.design.basis {
            crate::shaping::Basis::RampedSinusoid => self.design.harmonics,
            crate::shaping::Basis::Versine => self.design.harmonics * self.design.segments,
        } as f64;
        let end = crate::shaping::trajectory_end(&self.design);
        let whole = crate::budget::simulation_steps(&self.controller, &self.simulation, end);
        let short = crate::budget::simulation_steps(
            &self.controller,
            &search::gradient_simulation(&self.simulation),
            end,
        );
        let per_iteration = robots * ((coefficients + 1.0) * short + search::candidates() * whole);
        self.max_iterations as f64 * per_iteration + (robots + 2.0) * whole
    }

    /// The start's simulation request on the nominal robot.
    fn simulation_request(&self) -> robot::SimulationRequest {
        robot::SimulationRequest {
            robot: self.robot.clone(),
            controller: self.controller.clone(),
            simulation: self.simulation.clone(),
            ..robot::SimulationRequest::from_design(self.design.clone())
        }
    }

    /// The robots of the objective: `robust.robots` each merged over `robot` (errors name
    /// `robust.robots[i].field`), or the nominal robot alone.
    pub fn robots(&self) -> Result<Vec<RobotParams>, OptimizeError> {
        let Some(robust) = &self.robust else {
            return Ok(vec![self.robot.clone()]);
        };
        limits::ROBOTS.check_count_field(robust.robots.len())?;
        let nominal = serde_json::to_value(&self.robot).map_err(|e| {
            OptimizeError::invalid("robot", "the nominal robot", format!("serialisable: {e}"))
        })?;
        robust
            .robots
            .iter()
            .enumerate()
            .map(|(i, over)| {
                let field = format!("robust.robots[{i}]");
                let mut merged = nominal.clone();
                if let Some(m) = merged.as_object_mut() {
                    for (k, v) in over {
                        m.insert(k.clone(), v.clone());
                    }
                }
                let robot: RobotParams = serde_json::from_value(merged).map_err(|e| {
                    OptimizeError::Field(FieldError::Rule {
                        field: field.clone(),
                        message: format!(
                            "expected a partial robot section (the fields of `robot`): {e}"
                        ),
                    })
                })?;
                robot.validate().map_err(|e| match OptimizeError::from(e) {
                    OptimizeError::Field(f) => OptimizeError::Field(rerooted(f, &field)),
                    other => other,
                })?;
                Ok(robot)
            })
            .collect()
    }
}

/// An optimisation ready to run ([`optimize`] takes only a `Valid` one).
impl Validate for OptimizeRequest {
    type Error = OptimizeError;

    /// Every check before any work: the iteration count, the start design (a fitted method
    /// or `given`), the robots of `robust` merged over `robot`, and every check the
    /// simulations of the start will make ([`robot::SimulationRequest::check`]).
    fn validate(&self) -> Result<(), OptimizeError> {
        limits::MAX_ITERATIONS.check_count_field(self.max_iterations)?;
        if !self.design.method.is_fit() && self.design.method != Method::Given {
            return Err(OptimizeError::invalid(
                "design.method",
                self.design.method.name(),
                "a fitted design (closed_form, constrained_l2, l1) or given coefficients: \
                 the optimiser varies the basis coefficients",
            ));
        }
        for robot in self.robots()? {
            robot::SimulationRequest {
                robot,
                ..self.simulation_request()
            }
            .check()?;
        }
        Ok(())
    }
}

/// A robot section's error (`robot.k5`) named under the robust robot it came from
/// (`robust.robots[1].k5`).
fn rerooted(e: FieldError, robot: &str) -> FieldError {
    let path = |f: &str| format!("{robot}.{}", f.strip_prefix("robot.").unwrap_or(f));
    match e {
        FieldError::OutOfRange(mut o) => {
            o.field = path(&o.field);
            FieldError::OutOfRange(o)
        }
        FieldError::Rule { field, message } => FieldError::Rule {
            field: path(&field),
            message,
        },
    }
}

/// The design request of explicit coefficients on `start`'s basis, L, T and segments: the
/// request that reproduces an optimised command (`"method": "given"`).
fn given_request(start: &DesignRequest, coefficients: &[f64]) -> DesignRequest {
    DesignRequest {
        method: Method::Given,
        coefficients: Some(coefficients.to_vec()),
        max_scale: None,
        max_window_magnitude: None,
        ..start.clone()
    }
}

impl robot::OneMachine for OptimizeRequest {
    fn share_belt_ratio(&mut self, stated: &robot::StatedRatios) {
        robot::share_belt_ratio(
            [(&mut self.design, stated.design())],
            &mut self.robot,
            stated.robot(),
        );
    }
}
