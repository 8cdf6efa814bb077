//! The simulation of a move (thesis §4.3; docs/method.md §4.3): the plant integrated by RK4 between
//! 2 kHz control instants, the computed-torque controller on sampled, quantized, filtered
//! measurements, its torque held for one period; the metrics and a decimated time series.

use std::borrow::Cow;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::limits::Valid;
use crate::plant::{Move, RobotPlant};
use crate::progress::Progress;
use crate::shaping::{self, DesignRequest, Modes, MotorTrajectory, ShapingError, Solver};

use super::controller::{Controller, Desired};
use super::error::RobotError;
use super::limits::FieldLimit;
use super::metrics::{self, Accumulator, Metrics, Sample};
use super::model::{Plant, State, StickSlip};
use super::params::{ControllerParams, RobotParams, SimulationParams, defaults};
use super::segment_modes::resolve_segment_modes;
use super::sensors::Sensors;
use super::trajectory;

/// A simulation request, shared by the CLI and the API: the move to simulate (exactly one
/// of `design` and `trajectory`) and three optional, defaulted sections.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SimulationRequest {
    /// `{"kind": "robot"}`, or absent: the thesis robot ([`crate::plant::Simulation`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plant: Option<RobotPlant>,
    /// A design request: the shaping core's desired motor trajectories of that move.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<DesignRequest>,
    /// A sampled desired motor trajectory (motor side; two motors).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<MotorTrajectory>,
    #[serde(default)]
    pub robot: RobotParams,
    #[serde(default)]
    pub controller: ControllerParams,
    #[serde(default)]
    pub simulation: SimulationParams,
    /// What the JSON answer carries (default: every series at every kept sample); the
    /// simulation keeps everything (`SimulationResult::shaped` makes the answer), and its
    /// CSV download is the whole table.
    #[serde(default, skip_serializing_if = "SimulationOutput::is_whole")]
    pub output: SimulationOutput,
}

crate::named::named_enum! {
    /// A series of a simulation's `series` (`TimeSeries`), by the name of its member.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum SimulationSeries {
        T = "t",
        MotorDesired = "motor_desired",
        MotorActual = "motor_actual",
        MotorTorque = "motor_torque",
        LinkAngle = "link_angle",
        LinkAcceleration = "link_acceleration",
        EndEffectorAcceleration = "end_effector_acceleration",
        EndEffectorAccelerationExact = "end_effector_acceleration_exact",
    }
}

/// What a simulation's JSON answer carries (`POST /api/simulate`'s `output`): which series
/// of `series`, at how many samples. `simulation.decimation` fixes the samples the
/// result keeps (its CSV download: the whole table); `points` thins those for a chart.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SimulationOutput {
    /// The series the answer carries, each at most once (absent: all of them; `[]`: none).
    /// `metrics`, `command_end`, `target_link_angle` and `integrator` are always there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Vec<SimulationSeries>>,
    /// At most this many samples of each series, 2..=20001, evenly spaced over the kept ones
    /// with both ends (`shaping::thinned`); absent: every kept sample.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::integral::option"
    )]
    pub points: Option<usize>,
}

impl SimulationOutput {
    /// True for the default: every series at every kept sample.
    pub fn is_whole(&self) -> bool {
        *self == SimulationOutput::default()
    }

    /// The members in range; errors name `output.…`.
    pub fn validate(&self) -> Result<(), ShapingError> {
        shaping::check_series("output.series", &self.series)?;
        if let Some(n) = self.points {
            super::limits::OUTPUT_POINTS.check_count("output.points", n)?;
        }
        Ok(())
    }
}

/// The time series of a simulation, columnar, at every `decimation`-th control sample.
/// Motor and link columns are `[motor or link][sample]`. A series the request's
/// `output.series` leaves out is empty here and absent from the JSON; every series of a
/// simulation has at least its first sample.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TimeSeries {
    /// Time (s).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub t: Vec<f64>,
    /// Desired motor angles θ3,d, θ4,d (rad).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub motor_desired: Vec<Vec<f64>>,
    /// Actual motor angles θ3, θ4 (rad).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub motor_actual: Vec<Vec<f64>>,
    /// Torques applied to the motors T1, T2 (N m), held from each sample.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub motor_torque: Vec<Vec<f64>>,
    /// Link angles θ1, θ2 (rad).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub link_angle: Vec<Vec<f64>>,
    /// Link accelerations θ̈1, θ̈2 (rad/s²).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub link_acceleration: Vec<Vec<f64>>,
    /// |p̈| of the end point (m/s²) as the metrics read it (`metrics.acceleration_signal`):
    /// the exact p̈ low-passed zero-phase at `simulation.accelerometer_bandwidth_hz`, or the
    /// exact p̈ when that is `null`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub end_effector_acceleration: Vec<f64>,
    /// |p̈| of the end point from the exact kinematics (m/s²), unfiltered.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub end_effector_acceleration_exact: Vec<f64>,
}

/// How the integration ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct IntegratorReport {
    /// RK4 step actually used (s): the control period split into `substeps` equal steps.
    pub step: f64,
    /// RK4 steps per control period.
    pub substeps: u32,
    /// Control periods simulated.
    pub periods: u64,
    /// Simulated time (s), periods × the control period: `simulation.duration`, or its
    /// default past the move's end, to the nearest period.
    pub duration: f64,
    /// Wall time of the simulation (ms).
    pub time_ms: f64,
}

/// What a simulation returns. Every number is finite: a diverging integration is an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulationResult {
    pub metrics: Metrics,
    /// End of the command: the trajectory's last sample time (s).
    pub command_end: f64,
    /// Target link angles (rad): the final desired motor angles / r.
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub target_link_angle: [f64; 2],
    pub integrator: IntegratorReport,
    pub series: TimeSeries,
}

/// Largest |angle| (rad) and |velocity| (rad/s) before the integration counts as diverged.
const ANGLE_MAX: f64 = 1e4;
const VELOCITY_MAX: f64 = 1e5;
/// RK4's real-axis stability limit is 2.785; keep a margin.
const RK4_STABLE_H_LAMBDA: f64 = 2.5;

/// RK4 steps between two looks at the progress (≈ 0.4 ms of CPU): often enough that a
/// cancel is prompt, rarely enough to cost nothing (12 in the 6 s benchmark).
const CHECK_STEPS: u32 = 2048;

impl SimulationRequest {
    /// A request for `trajectory` with every section at its default.
    pub fn from_trajectory(trajectory: MotorTrajectory) -> Self {
        SimulationRequest {
            trajectory: Some(trajectory),
            ..SimulationRequest::default()
        }
    }

    /// A request for the move `design` designs, with every section at its default.
    pub fn from_design(design: DesignRequest) -> Self {
        SimulationRequest {
            design: Some(design),
            ..SimulationRequest::default()
        }
    }

    /// Every check [`simulate`] makes before it simulates, and nothing more: the three
    /// sections, the move (a posted trajectory's samples, or the design request's fields, two
    /// joints and the robot's belt ratio), and what needs the move and the controller
    /// together (`simulation.duration` past the move's end, the RK4 step against the control
    /// period, the step count, the decimation, RK4 stability, the accelerometer bandwidth).
    /// It does not design: a design is checked field by field, and its move's end is known
    /// from `move_time` and `sample_rate`; only a failure of the design itself (e.g.
    /// constraints that cannot all hold) is left to [`simulate`]. Cheap (microseconds, or a
    /// scan of a posted trajectory).
    pub fn check(&self) -> Result<(), RobotError> {
        self.plan().map(drop)
    }

    /// The checks of [`SimulationRequest::check`], and the timing they fix, with the robot
    /// they passed.
    fn plan(&self) -> Result<(Plan, Valid<&RobotParams>), RobotError> {
        let robot = check_sections(&self.robot, &self.controller, &self.simulation)?;
        self.output.validate()?;
        let command_end = match self.chosen_move()? {
            Move::Trajectory(t) => check_trajectory(t)?,
            Move::Design(d) => {
                self.check_design(d)?;
                shaping::trajectory_end(d)
            }
        };
        let plan = Plan::new(command_end, robot, &self.controller, &self.simulation)?;
        Ok((plan, robot))
    }

    /// The move's end (s): a posted trajectory's last sample time, or that of the trajectory
    /// the design makes. For a checked request, which has exactly one of them.
    pub fn command_end(&self) -> f64 {
        match (&self.trajectory, &self.design) {
            (Some(t), _) => t.t.last().copied().unwrap_or(0.0),
            (None, Some(d)) => shaping::trajectory_end(d),
            (None, None) => 0.0,
        }
    }

    /// Exactly one of `design` and `trajectory`.
    fn chosen_move(&self) -> Result<Move<'_>, RobotError> {
        Move::chosen(
            self.design.as_ref(),
            self.trajectory.as_ref(),
            "sampled motor trajectories",
        )
        .map_err(RobotError::Field)
    }

    /// A design must be valid and drive both joints through the robot's own belt ratio.
    fn check_design(&self, design: &DesignRequest) -> Result<(), RobotError> {
        design
            .validate()
            .map_err(|e| RobotError::Shaping(e.within("design")))?;
        if design.displacement.len() != 2 {
            return Err(RobotError::invalid(
                "design.displacement",
                format!("{} joints", design.displacement.len()),
                "2 link displacements, one per joint of the robot",
            ));
        }
        if design.gear_ratio != self.robot.gear_ratio {
            return Err(RobotError::invalid(
                "design.gear_ratio",
                design.gear_ratio,
                format!(
                    "the robot's belt ratio robot.gear_ratio = {}",
                    self.robot.gear_ratio
                ),
            ));
        }
        Ok(())
    }

    /// The move to simulate: the trajectory given, or the one the design produces
    /// ([`shaping::motor_trajectory`]). A design must drive both joints through the robot's
    /// own belt ratio.
    pub fn motor_trajectory(&self) -> Result<Cow<'_, MotorTrajectory>, RobotError> {
        match self.chosen_move()? {
            Move::Trajectory(t) => Ok(Cow::Borrowed(t)),
            Move::Design(design) => {
                self.check_design(design)?;
                if let Modes::FromRobot(_) = design.modes {
                    // Filled from this request's robot (docs/method.md §4.4).
                    let mut design = design.clone();
                    resolve_segment_modes(
                        &mut design,
                        &self.robot,
                        &self.controller,
                        &Solver,
                        &Progress::new(),
                    )
                    .map_err(|e| e.within("design"))?;
                    return Ok(Cow::Owned(shaping::motor_trajectory(&design)?));
                }
                Ok(Cow::Owned(shaping::motor_trajectory(design)?))
            }
        }
    }
}

/// Simulate a request (validates every field first, as [`SimulationRequest::check`]).
pub fn simulate(request: &SimulationRequest) -> Result<SimulationResult, RobotError> {
    simulate_with(request, &Progress::new())
}

/// [`simulate`], reporting into `progress`: the simulation adds its control periods to the
/// total when it starts and advances through them every few thousand RK4 steps, done = total
/// at the end. A cancel stops it at the next look with [`RobotError::Cancelled`] at the
/// simulated time reached (as many periods as are done), never a partial result.
pub fn simulate_with(
    request: &SimulationRequest,
    progress: &Progress,
) -> Result<SimulationResult, RobotError> {
    let start = Instant::now();
    let (plan, robot) = request.plan()?;
    let trajectory = request.motor_trajectory()?;
    run(
        &trajectory,
        robot,
        &request.controller,
        &request.simulation,
        &plan,
        progress,
        start,
    )
}

/// Simulate `trajectory` on `robot` under `controller` (validates every argument).
pub fn simulate_trajectory(
    trajectory: &MotorTrajectory,
    robot: &RobotParams,
    controller: &ControllerParams,
    simulation: &SimulationParams,
) -> Result<SimulationResult, RobotError> {
    simulate_trajectory_with(trajectory, robot, controller, simulation, &Progress::new())
}

/// [`simulate_trajectory`] reporting into `progress`, as [`simulate_with`].
pub fn simulate_trajectory_with(
    trajectory: &MotorTrajectory,
    robot: &RobotParams,
    controller: &ControllerParams,
    simulation: &SimulationParams,
    progress: &Progress,
) -> Result<SimulationResult, RobotError> {
    let start = Instant::now();
    let robot = check_sections(robot, controller, simulation)?;
    let command_end = check_trajectory(trajectory)?;
    let plan = Plan::new(command_end, robot, controller, simulation)?;
    run(
        trajectory, robot, controller, simulation, &plan, progress, start,
    )
}

/// The three sections' own checks; the robot they passed.
fn check_sections<'a>(
    robot: &'a RobotParams,
    controller: &ControllerParams,
    simulation: &SimulationParams,
) -> Result<Valid<&'a RobotParams>, RobotError> {
    let robot = Valid::new(robot)?;
    controller.validate()?;
    simulation.validate()?;
    Ok(robot)
}

/// A posted trajectory's checks; its end time.
fn check_trajectory(trajectory: &MotorTrajectory) -> Result<f64, RobotError> {
    trajectory::validate(trajectory, "trajectory")?;
    Ok(*trajectory.t.last().unwrap_or(&0.0))
}

/// The timing of a simulation, fixed by the checks that need the move's end and the
/// controller together.
struct Plan {
    period: f64,
    command_end: f64,
    /// Control periods simulated.
    periods: u64,
    /// RK4 steps per control period, and their step (s).
    substeps: u32,
    h: f64,
    /// Output points.
    points: usize,
}

impl Plan {
    /// The checks that need the move's end (`command_end`) and the controller together; the
    /// sections are already valid.
    fn new(
        command_end: f64,
        robot: Valid<&RobotParams>,
        controller: &ControllerParams,
        simulation: &SimulationParams,
    ) -> Result<Plan, RobotError> {
        let period = 1.0 / controller.sample_rate;
        let duration = simulation.duration_for(command_end);
        if duration <= command_end {
            return Err(RobotError::invalid(
                "simulation.duration",
                duration,
                format!(
                    "more than the trajectory's end ({command_end} s) and at most {} s{}",
                    defaults::DURATION_MAX,
                    if simulation.duration.is_none() {
                        " (absent, it is the move's end + 4 s up to that: this move is too long \
                         to simulate)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        if let Some(f) = simulation.accelerometer_bandwidth_hz {
            // The table's range, its top lowered to 0.45 × the controller's rate.
            FieldLimit {
                max: 0.45 * controller.sample_rate,
                ..super::limits::ACCELEROMETER_BANDWIDTH_HZ
            }
            .check_field(f)?;
        }
        let periods = (duration * controller.sample_rate).round() as u64;
        // A step past the control period is one step a period: `step` is the largest.
        let substeps = (period / simulation.step - 1e-9).ceil().max(1.0) as u32;
        let h = period / f64::from(substeps);
        let steps = periods as f64 * f64::from(substeps);
        if steps > defaults::STEPS_MAX {
            return Err(RobotError::invalid(
                "simulation.step",
                simulation.step,
                format!(
                    "at least duration / {:e} = {} s (at most {:e} RK4 steps)",
                    defaults::STEPS_MAX,
                    duration / defaults::STEPS_MAX,
                    defaults::STEPS_MAX
                ),
            ));
        }
        let points = periods as f64 / f64::from(simulation.decimation) + 1.0;
        if points > defaults::OUTPUT_POINTS_MAX {
            return Err(RobotError::invalid(
                "simulation.decimation",
                simulation.decimation,
                format!(
                    "at least {} (at most {:e} output points)",
                    (periods as f64 / (defaults::OUTPUT_POINTS_MAX - 1.0)).ceil(),
                    defaults::OUTPUT_POINTS_MAX
                ),
            ));
        }
        let stiffness = Plant::new(robot).coulomb_stiffness();
        if h * stiffness > RK4_STABLE_H_LAMBDA {
            return Err(RobotError::invalid(
                "simulation.step",
                simulation.step,
                format!(
                    "at most {:.3e} s: the smoothed Coulomb friction (robot.friction = \
                     smoothed, robot.coulomb_velocity_scale = {}) has a rate of \
                     {stiffness:.0} 1/s that RK4 must resolve",
                    RK4_STABLE_H_LAMBDA / stiffness,
                    robot.coulomb_velocity_scale
                ),
            ));
        }
        Ok(Plan {
            period,
            command_end,
            periods,
            substeps,
            h,
            points: points as usize,
        })
    }
}

/// The simulation loop, on checked arguments and their plan.
fn run(
    trajectory: &MotorTrajectory,
    robot: Valid<&RobotParams>,
    controller: &ControllerParams,
    simulation: &SimulationParams,
    plan: &Plan,
    progress: &Progress,
    start: Instant,
) -> Result<SimulationResult, RobotError> {
    let &Plan {
        period,
        command_end,
        periods,
        substeps,
        h,
        points,
    } = plan;
    let plant = Plant::new(robot);
    let check_every = u64::from((CHECK_STEPS / substeps).max(1));
    progress.add_total(periods);
    let mut reported = 0;
    let r = robot.gear_ratio;
    let initial_motor = simulation
        .initial_motor_position
        .unwrap_or([trajectory.position[0][0], trajectory.position[1][0]]);
    let mut x: State = [
        initial_motor[0] / r,
        initial_motor[1] / r,
        initial_motor[0],
        initial_motor[1],
        0.0,
        0.0,
        0.0,
        0.0,
    ];
    let last = trajectory.t.len() - 1;
    let target_link = [
        trajectory.position[0][last] / r,
        trajectory.position[1][last] / r,
    ];
    let mut stick_slip = StickSlip::new(&x);
    let mut sensors = Sensors::new(controller, &x);
    let control = Controller::new(robot, controller);
    let mut accumulator = Accumulator::new(
        command_end,
        period,
        simulation.settling_tolerance,
        target_link,
        robot.link_length,
        periods as usize + 1,
    );
    let mut series = TimeSeries::with_capacity(points);
    let decimation = u64::from(simulation.decimation);

    for k in 0..=periods {
        let t = k as f64 * period;
        let desired = trajectory::desired_at(trajectory, t);
        let (q, w) = sensors.measure(&x);
        let command = control.command(&q, &w, &desired);
        plant.break_away(&x, &mut stick_slip, command.applied);
        let a = plant.acceleration(&x, &stick_slip, command.applied);
        let link_angle = [x[0], x[1]];
        let p_ddot = metrics::end_effector_acceleration(
            robot.link_length,
            link_angle,
            [x[4], x[5]],
            [a[0], a[1]],
        );
        let sample = Sample {
            t,
            link_angle,
            end_effector: metrics::end_effector_position(robot.link_length, link_angle),
            acceleration: p_ddot,
            tracking_error: [desired.position[0] - x[2], desired.position[1] - x[3]],
            torque: command.applied,
            over_limit: command.over_limit,
            coupled_stuck: {
                let stuck = stick_slip.stuck();
                [stuck[0], stuck[1], stuck[3]]
            },
        };
        accumulator.push(&sample);
        if k % decimation == 0 {
            series.push(&sample, &desired, &x, &a);
        }
        if k == periods {
            break;
        }
        // The first step starts from this sample's state: its breakaway and θ̈ are done.
        plant.rk4_step_from(&mut x, &mut stick_slip, command.applied, h, a);
        for _ in 1..substeps {
            plant.rk4_step(&mut x, &mut stick_slip, command.applied, h);
        }
        check_state(&x, t + period)?;
        let done = k + 1;
        if done % check_every == 0 && done < periods {
            progress.advance(done - reported);
            reported = done;
            if progress.is_cancelled() {
                return Err(RobotError::Cancelled {
                    time_s: done as f64 * period,
                });
            }
        }
    }
    progress.advance(periods - reported);
    let (metrics, measured) = accumulator.finish(
        simulation.accelerometer_bandwidth_hz,
        controller.sample_rate,
    );
    series.end_effector_acceleration = measured
        .iter()
        .step_by(simulation.decimation as usize)
        .copied()
        .collect();

    Ok(SimulationResult {
        metrics,
        command_end,
        target_link_angle: target_link,
        integrator: IntegratorReport {
            step: h,
            substeps,
            periods,
            duration: periods as f64 * period,
            time_ms: start.elapsed().as_secs_f64() * 1e3,
        },
        series,
    })
}

/// Stop with an error, never a NaN, when the state leaves the physical range.
fn check_state(x: &State, t: f64) -> Result<(), RobotError> {
    let angles_ok = x[..4].iter().all(|v| v.abs() <= ANGLE_MAX);
    let velocities_ok = x[4..].iter().all(|v| v.abs() <= VELOCITY_MAX);
    if angles_ok && velocities_ok {
        Ok(())
    } else {
        Err(RobotError::Diverged {
            time_s: t,
            reason: format!(
                "the state left |angle| <= {ANGLE_MAX:e} rad, |velocity| <= {VELOCITY_MAX:e} \
                 rad/s (unstable gains for the sample rate, or a step too large?)"
            ),
        })
    }
}

impl SimulationResult {
    /// The result as `output` asks for it: its series, at its points; the rest as it is.
    pub fn shaped(&self, output: &SimulationOutput) -> SimulationResult {
        SimulationResult {
            metrics: self.metrics.clone(),
            command_end: self.command_end,
            target_link_angle: self.target_link_angle,
            integrator: self.integrator.clone(),
            series: self.series.shaped(output),
        }
    }
}

impl TimeSeries {
    /// The series `output` names, each at the samples [`shaping::thinned`] picks.
    pub fn shaped(&self, output: &SimulationOutput) -> TimeSeries {
        use SimulationSeries::*;
        let at = shaping::thinned(self.t.len(), output.points);
        let keep = |s| shaping::selects(&output.series, &s);
        let one = |v: &[f64], s| {
            if keep(s) {
                shaping::picked(v, &at)
            } else {
                Vec::new()
            }
        };
        let each = |v: &[Vec<f64>], s| {
            if keep(s) {
                v.iter().map(|c| shaping::picked(c, &at)).collect()
            } else {
                Vec::new()
            }
        };
        TimeSeries {
            t: one(&self.t, T),
            motor_desired: each(&self.motor_desired, MotorDesired),
            motor_actual: each(&self.motor_actual, MotorActual),
            motor_torque: each(&self.motor_torque, MotorTorque),
            link_angle: each(&self.link_angle, LinkAngle),
            link_acceleration: each(&self.link_acceleration, LinkAcceleration),
            end_effector_acceleration: one(
                &self.end_effector_acceleration,
                EndEffectorAcceleration,
            ),
            end_effector_acceleration_exact: one(
                &self.end_effector_acceleration_exact,
                EndEffectorAccelerationExact,
            ),
        }
    }

    fn with_capacity(n: usize) -> Self {
        let two = || vec![Vec::with_capacity(n), Vec::with_capacity(n)];
        TimeSeries {
            t: Vec::with_capacity(n),
            motor_desired: two(),
            motor_actual: two(),
            motor_torque: two(),
            link_angle: two(),
            link_acceleration: two(),
            end_effector_acceleration: Vec::with_capacity(n),
            end_effector_acceleration_exact: Vec::with_capacity(n),
        }
    }

    fn push(&mut self, s: &Sample, desired: &Desired, x: &State, a: &[f64; 4]) {
        self.t.push(s.t);
        for i in 0..2 {
            self.motor_desired[i].push(desired.position[i]);
            self.motor_actual[i].push(x[2 + i]);
            self.motor_torque[i].push(s.torque[i]);
            self.link_angle[i].push(x[i]);
            self.link_acceleration[i].push(a[i]);
        }
        self.end_effector_acceleration_exact
            .push(s.acceleration[0].hypot(s.acceleration[1]));
    }
}
