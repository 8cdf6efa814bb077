//! A modal plant (docs/method.md §7): N damped modes x_i'' + 2ζ_i ω_i x_i' + ω_i² x_i = −g_i a(t),
//! driven by a command's acceleration a(t) held over each sample, integrated exactly by the
//! per-sample discretisation [x; x']_{k+1} = Φ_i [x; x']_k + Γ_i a_k, with Φ_i = e^{A_i h} and
//! Γ_i = ∫₀ʰ e^{A_i s} ds B_i from one 3×3 matrix exponential per mode and step (Van Loan).
//! Its result scores the move by the residual of the absolute acceleration
//! y = Σ g_i(−2ζ_i ω_i x_i' − ω_i² x_i) after the command ends, and by that residual over the
//! one the unshaped bang-bang of the same displacement and time leaves.
//!
//! Start at [`simulate_modal`]: a [`ModalSimulationRequest`] in, a [`ModalSimulationResult`]
//! out. Pure and synchronous.

use std::f64::consts::PI;
use std::time::Instant;

use nalgebra::{Matrix2, Matrix3, Vector2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::limits::{FieldError, Number, Valid, Validate};
use crate::plant::Move;
use crate::shaping::{self, DesignRequest, MotorTrajectory, ShapingError};

/// Most modes of a modal plant (as many as a design suppresses).
pub const MODES_MAX: usize = 8;
/// Largest ω (rad/s), |gain| and simulated duration (s) accepted.
pub const OMEGA_MAX: f64 = 1e6;
pub const GAIN_MAX: f64 = 1e6;
pub const DURATION_MAX: f64 = crate::robot::defaults::DURATION_MAX;
/// Damping ratios accepted: [0, 1) (an overdamped "mode" does not ring).
pub const DAMPING_MAX: f64 = 0.999;

/// The limits of a modal simulation request: one descriptor per field ([`FieldLimit`], the
/// design request's type; the `design` takes the design table), read by
/// [`simulate_modal`]'s checks, the OpenAPI document and `GET /api/defaults`
/// (`modal_limits`). Paths are relative to the request.
pub mod limits {
    pub use crate::limits::FieldLimit;
    use crate::limits::{count, items, number};

    pub const MODES: FieldLimit = items(
        "plant.modes",
        1,
        super::MODES_MAX,
        None,
        "modes of the plant, as many as a design suppresses; plant.damping (and plant.gains) \
         has as many",
    );
    pub const MODE: FieldLimit = number(
        "plant.modes[]",
        "rad/s",
        (0.0, true),
        super::OMEGA_MAX,
        None,
        "ω_i, below the command's Nyquist frequency π × sample_rate",
    );
    pub const DAMPING: FieldLimit = number(
        "plant.damping[]",
        "",
        (0.0, false),
        super::DAMPING_MAX,
        None,
        "ζ_i, below 1: an overdamped mode does not ring",
    );
    pub const GAIN: FieldLimit = number(
        "plant.gains[]",
        "",
        (-super::GAIN_MAX, false),
        super::GAIN_MAX,
        Some(1.0),
        "g_i, how strongly the command drives mode i",
    );
    pub const DURATION: FieldLimit = number(
        "simulation.duration",
        "s",
        (0.0, true),
        super::DURATION_MAX,
        None,
        "simulated time, past the command's end; absent: the command's end + 4 s, at most 120 s",
    );
    pub const DECIMATION: FieldLimit = count(
        "simulation.decimation",
        "",
        1,
        1000,
        Some(10.0),
        "keep every decimation-th sample in the series",
    );
    pub const SETTLING_TOLERANCE: FieldLimit = number(
        "simulation.settling_tolerance",
        "",
        (0.0, true),
        f64::MAX,
        None,
        "|y| the response must stay within to count as settled, in the command's \
         acceleration units; default 1 % of the command's peak |a|",
    );
    pub const AXIS: FieldLimit = count(
        "simulation.axis",
        "",
        0,
        crate::shaping::limits::JOINTS.max as usize - 1,
        Some(0.0),
        "the joint of the design (below design.displacement's count, at most 8 joints) or \
         the column of the trajectory (below its columns) that drives the plant",
    );
    pub const TRAJECTORY_SAMPLES: FieldLimit = items(
        "trajectory.t",
        2,
        1_200_001,
        None,
        "samples of a posted trajectory, from t = 0 and strictly increasing (600 s at 2 kHz)",
    );
    pub const TRAJECTORY_ACCELERATION: FieldLimit = number(
        "trajectory.acceleration[][]",
        "",
        (-1e6, false),
        1e6,
        None,
        "the command's acceleration, column simulation.axis",
    );
    pub const TRAJECTORY_POSITION: FieldLimit = number(
        "trajectory.position[][]",
        "",
        (-1e6, false),
        1e6,
        None,
        "the command's position, column simulation.axis (its first and last give the move)",
    );

    /// Every limit of a modal simulation request's own fields.
    pub const MODAL: [FieldLimit; 11] = [
        MODES,
        MODE,
        DAMPING,
        GAIN,
        DURATION,
        DECIMATION,
        AXIS,
        SETTLING_TOLERANCE,
        TRAJECTORY_SAMPLES,
        TRAJECTORY_ACCELERATION,
        TRAJECTORY_POSITION,
    ];
}

/// Everything that can go wrong in a modal simulation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModalError {
    /// A request field out of its range (`plant.modes[1]`, `simulation.axis`), or neither
    /// or both of the moves (`design`, `trajectory`).
    #[error(transparent)]
    Field(#[from] FieldError),
    /// The shaping core could not design the move.
    #[error(transparent)]
    Shaping(#[from] ShapingError),
}

crate::limits::field_error_of!(ModalError);

impl ModalError {
    /// The request field at fault, if the error is about one.
    pub fn field(&self) -> Option<String> {
        match self {
            ModalError::Field(e) => Some(e.field().to_string()),
            ModalError::Shaping(e) => e.field().map(|f| format!("design.{f}")),
        }
    }
}

/// Which plant a simulation runs: always `"modal"` here (the thesis robot is the default of
/// `POST /api/simulate` when `plant` is absent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    Modal,
}

/// N damped modes: `modes` ω_i (rad/s), `damping` ζ_i, `gains` g_i (default 1 each).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ModalPlant {
    pub kind: PlantKind,
    pub modes: Vec<f64>,
    pub damping: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gains: Option<Vec<f64>>,
}

/// How long, and what to keep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ModalSimulationParams {
    /// Simulated time (s), past the command's end ([`limits::DURATION`]); absent (or null):
    /// the command's end + 4 s, at most 120 s, as a robot simulation's
    /// ([`crate::robot::SimulationParams::duration_for`]).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Which joint of the design (or motor of the trajectory) drives the plant; default 0
    /// ([`limits::AXIS`]).
    #[serde(default, deserialize_with = "crate::integral::deserialize")]
    pub axis: usize,
    /// |y| the response must stay within to count as settled, in the command's
    /// acceleration units; default 1 % of the command's peak |a|.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settling_tolerance: Option<f64>,
    /// Keep every `decimation`-th sample in the series ([`limits::DECIMATION`]).
    #[serde(
        default = "default_decimation",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub decimation: usize,
}

fn default_decimation() -> usize {
    const { limits::DECIMATION.required_default() as usize }
}

impl ModalSimulationParams {
    /// The simulated time of a command that ends at `command_end` (s): `duration`, or a
    /// robot simulation's default ([`crate::robot::defaults::duration_after`]).
    pub fn duration_for(&self, command_end: f64) -> f64 {
        self.duration
            .unwrap_or_else(|| crate::robot::defaults::duration_after(command_end))
    }
}

impl Default for ModalSimulationParams {
    fn default() -> Self {
        ModalSimulationParams {
            duration: None,
            axis: 0,
            settling_tolerance: None,
            decimation: default_decimation(),
        }
    }
}

/// A simulation of a move on a modal plant: exactly one of `design` and `trajectory`.
/// The command's acceleration a(t) is a design's link-side acceleration (the motor's ÷
/// `gear_ratio`, in displacement units per s²) or a posted trajectory's column `axis`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ModalSimulationRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<DesignRequest>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<MotorTrajectory>,
    pub plant: ModalPlant,
    #[serde(default)]
    pub simulation: ModalSimulationParams,
    /// What the JSON answer carries (default: every series at every kept sample); the
    /// simulation keeps everything (`ModalSimulationResult::shaped` makes the answer), and
    /// its CSV download is the whole table.
    #[serde(default, skip_serializing_if = "ModalSimulationOutput::is_whole")]
    pub output: ModalSimulationOutput,
}

crate::named::named_enum! {
    /// A series of a modal simulation's `series` (`ModalSeries`), by the name of its member.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum ModalSeriesName {
        T = "t",
        CommandAcceleration = "command_acceleration",
        Acceleration = "acceleration",
    }
}

/// What a modal simulation's JSON answer carries: as the robot's `SimulationOutput`, over
/// the modal series.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ModalSimulationOutput {
    /// The series the answer carries, each at most once (absent: all of them; `[]`: none).
    /// `metrics`, `command_end` and `time_ms` are always there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Vec<ModalSeriesName>>,
    /// At most this many samples of each series, 2..=20001, evenly spaced over the kept ones
    /// with both ends (`shaping::thinned`); absent: every kept sample.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::integral::option"
    )]
    pub points: Option<usize>,
}

impl ModalSimulationOutput {
    /// True for the default: every series at every kept sample.
    pub fn is_whole(&self) -> bool {
        *self == ModalSimulationOutput::default()
    }

    /// The members in range; errors name `output.…` (not the design's fields).
    pub fn validate(&self) -> Result<(), ModalError> {
        let checked = shaping::check_series("output.series", &self.series).and_then(|()| {
            self.points.map_or(Ok(()), |n| {
                Ok(crate::robot::limits::OUTPUT_POINTS.check_count("output.points", n)?)
            })
        });
        checked.map_err(|e| match e {
            ShapingError::Field(f) => ModalError::Field(f),
            other => ModalError::Shaping(other),
        })
    }
}

/// The residual metrics of a modal simulation (docs/method.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ModalMetrics {
    /// Peak-to-peak of y after the command ends (command acceleration units).
    pub residual_vibration: f64,
    /// `residual_vibration` over the bang-bang's, in %; `null` when the bang-bang leaves
    /// no residual at all (an undamped mode exactly on one of its nulls, ωT = 4πk).
    pub residual_percent: Option<f64>,
    /// The unshaped bang-bang's peak-to-peak residual on the same plant.
    pub bang_bang_residual_vibration: f64,
    /// Time after the command's end from which |y| stays within the tolerance (s).
    pub settling_time: f64,
    pub settling_tolerance: f64,
    /// Whether |y| is within the tolerance at the end of the simulation.
    pub settled: bool,
    /// Peak |a(t)| of the command.
    pub peak_acceleration: f64,
}

/// The sampled series, every `decimation`-th step. A series the request's `output.series`
/// leaves out is empty here and absent from the JSON; every series of a simulation has at
/// least its first sample.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ModalSeries {
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub t: Vec<f64>,
    /// a(t), the command's acceleration.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub command_acceleration: Vec<f64>,
    /// y(t), the plant's absolute acceleration.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub acceleration: Vec<f64>,
}

impl ModalSimulationResult {
    /// The result as `output` asks for it: its series, each at the samples
    /// [`shaping::thinned`] picks; the rest as it is.
    pub fn shaped(&self, output: &ModalSimulationOutput) -> ModalSimulationResult {
        let at = shaping::thinned(self.series.t.len(), output.points);
        let one = |v: &[f64], s| {
            if shaping::selects(&output.series, &s) {
                shaping::picked(v, &at)
            } else {
                Vec::new()
            }
        };
        let s = &self.series;
        ModalSimulationResult {
            metrics: self.metrics.clone(),
            command_end: self.command_end,
            duration: self.duration,
            series: ModalSeries {
                t: one(&s.t, ModalSeriesName::T),
                command_acceleration: one(
                    &s.command_acceleration,
                    ModalSeriesName::CommandAcceleration,
                ),
                acceleration: one(&s.acceleration, ModalSeriesName::Acceleration),
            },
            time_ms: self.time_ms,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ModalSimulationResult {
    pub metrics: ModalMetrics,
    /// End of the command (s).
    pub command_end: f64,
    /// Simulated time (s): `simulation.duration`, or its default past the command's end, to
    /// the nearest step of the command.
    pub duration: f64,
    pub series: ModalSeries,
    /// Wall time of the simulation (ms).
    pub time_ms: f64,
}

/// One mode's exact update over a step h: Φ = e^{Ah}, Γ = ∫₀ʰ e^{As} ds B (Van Loan: the
/// exponential of [[A, B], [0, 0]] h), A = [[0, 1], [−ω², −2ζω]], B = [0, −g].
pub fn discretise(omega: f64, zeta: f64, gain: f64, h: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let m = Matrix3::new(
        0.0,
        1.0,
        0.0,
        -omega * omega,
        -2.0 * zeta * omega,
        -gain,
        0.0,
        0.0,
        0.0,
    ) * h;
    let e = m.exp();
    (
        Matrix2::new(e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]),
        Vector2::new(e[(0, 2)], e[(1, 2)]),
    )
}

/// The checked plant: (ω, ζ, g) per mode. Every ω must lie below the Nyquist frequency
/// π × `sample_rate` of the command.
fn checked_plant(p: &ModalPlant, sample_rate: f64) -> Result<Vec<(f64, f64, f64)>, ModalError> {
    let n = p.modes.len();
    limits::MODES.check_count_field(n)?;
    let gains = p
        .gains
        .clone()
        .unwrap_or_else(|| vec![const { limits::GAIN.required_default() }; n]);
    for (name, len) in [
        ("plant.damping", p.damping.len()),
        ("plant.gains", gains.len()),
    ] {
        if len != n {
            return Err(ModalError::invalid(
                name,
                format!("{len} items"),
                format!("{n} items, one per mode of plant.modes"),
            ));
        }
    }
    let nyquist = PI * sample_rate;
    let mut out = Vec::with_capacity(n);
    for (i, ((&w, &z), &g)) in p.modes.iter().zip(&p.damping).zip(&gains).enumerate() {
        limits::MODE.check(&format!("plant.modes[{i}]"), w)?;
        if w >= nyquist {
            return Err(ModalError::invalid(
                format!("plant.modes[{i}]"),
                Number(w),
                format!(
                    "below the command's Nyquist frequency π × sample_rate = {nyquist} rad/s \
                     (raise the design's sample_rate)"
                ),
            ));
        }
        limits::DAMPING.check(&format!("plant.damping[{i}]"), z)?;
        limits::GAIN.check(&format!("plant.gains[{i}]"), g)?;
        out.push((w, z, g));
    }
    Ok(out)
}

/// The response y_k at every sample of a zero-order-held command `a` on `t`, continued at
/// rest (a = 0) with step `tail_step` up to `duration`. Returns (times, a, y).
pub fn respond(
    plant: &[(f64, f64, f64)],
    t: &[f64],
    a: &[f64],
    tail_step: f64,
    duration: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut times = t.to_vec();
    let mut accel = a.to_vec();
    let end = *t.last().unwrap_or(&0.0);
    let tail = ((duration - end) / tail_step).round().max(0.0) as usize;
    times.extend((1..=tail).map(|k| end + k as f64 * tail_step));
    accel.resize(times.len(), 0.0);
    if let Some(last) = t.len().checked_sub(1) {
        // The command's last sample ends the move: the plant is at rest input from there.
        accel[last] = 0.0;
    }
    let mut y = vec![0.0; times.len()];
    for &(w, z, g) in plant {
        let mut state = Vector2::zeros();
        let mut cached: Option<(f64, Matrix2<f64>, Vector2<f64>)> = None;
        y[0] += g * (-2.0 * z * w * state[1] - w * w * state[0]);
        for k in 0..times.len() - 1 {
            // After the command every step is `tail_step` exactly (the times are only for
            // the output); within it, steps that differ by rounding share one update.
            let h = if k + 1 >= t.len() {
                tail_step
            } else {
                times[k + 1] - times[k]
            };
            let (phi, gamma) = match cached {
                Some((hc, phi, gamma)) if (hc - h).abs() <= 1e-9 * h => (phi, gamma),
                _ => {
                    let (phi, gamma) = discretise(w, z, g, h);
                    cached = Some((h, phi, gamma));
                    (phi, gamma)
                }
            };
            state = phi * state + gamma * accel[k];
            y[k + 1] += g * (-2.0 * z * w * state[1] - w * w * state[0]);
        }
    }
    (times, accel, y)
}

impl ModalSimulationRequest {
    fn chosen_move(&self) -> Result<Move<'_>, ModalError> {
        Move::chosen(
            self.design.as_ref(),
            self.trajectory.as_ref(),
            "a sampled trajectory",
        )
        .map_err(ModalError::Field)
    }

    /// The command's sample times: the design's (`shaping::sample_times`, as its
    /// trajectory is sampled) or the posted ones.
    fn command_times(&self) -> Result<Vec<f64>, ModalError> {
        Ok(match self.chosen_move()? {
            Move::Design(d) => shaping::sample_times(d.move_time, d.sample_rate),
            Move::Trajectory(t) => t.t.clone(),
        })
    }
}

/// The shortest step of the command's samples `t`: the plant's modes must stay below the
/// Nyquist frequency it sets.
fn shortest_step(t: &[f64]) -> f64 {
    t.windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min)
}

/// A modal simulation ready to run ([`simulate_modal`] takes only a `Valid` one): every
/// check that needs no design solved (a failure of the design itself, or a default
/// settling tolerance of a command at rest, is left to the run).
impl Validate for ModalSimulationRequest {
    type Error = ModalError;

    fn validate(&self) -> Result<(), ModalError> {
        let sim = &self.simulation;
        if let Some(d) = sim.duration {
            limits::DURATION.check_field(d)?;
        }
        limits::DECIMATION.check_count_field(sim.decimation)?;
        limits::AXIS.check_count_field(sim.axis)?;
        self.output.validate()?;
        match self.chosen_move()? {
            Move::Design(d) => {
                d.validate()?;
                if sim.axis >= d.displacement.len() {
                    return Err(ModalError::invalid(
                        "simulation.axis",
                        sim.axis,
                        format!(
                            "a joint index below design.displacement's {}",
                            d.displacement.len()
                        ),
                    ));
                }
            }
            Move::Trajectory(t) => check_trajectory(t, sim.axis)?,
        }
        let t = self.command_times()?;
        let command_end = t[t.len() - 1];
        let duration = sim.duration_for(command_end);
        if duration <= command_end {
            return Err(ModalError::invalid(
                "simulation.duration",
                duration,
                format!(
                    "more than the command's end, {command_end} s{}",
                    if sim.duration.is_none() {
                        " (absent, it is the command's end + 4 s up to 120 s: this command is \
                         too long to simulate)"
                    } else {
                        ""
                    }
                ),
            ));
        }
        checked_plant(&self.plant, 1.0 / shortest_step(&t))?;
        if let Some(tolerance) = sim.settling_tolerance {
            limits::SETTLING_TOLERANCE.check_field(tolerance)?;
        }
        Ok(())
    }
}

/// Simulate a move on a modal plant (docs/method.md §7).
pub fn simulate_modal(
    req: Valid<&ModalSimulationRequest>,
) -> Result<ModalSimulationResult, ModalError> {
    let start = Instant::now();
    let sim = &req.simulation;
    let (t, a, displacement) = match req.chosen_move()? {
        Move::Design(d) => {
            let traj = shaping::motor_trajectory(d)?;
            let a: Vec<f64> = traj.acceleration[sim.axis]
                .iter()
                .map(|v| v / d.gear_ratio)
                .collect();
            (traj.t, a, d.displacement[sim.axis])
        }
        Move::Trajectory(traj) => {
            let p = &traj.position[sim.axis];
            (
                traj.t.clone(),
                traj.acceleration[sim.axis].clone(),
                p[p.len() - 1] - p[0],
            )
        }
    };
    let n = t.len();
    let command_end = t[n - 1];
    let step = command_end / (n - 1) as f64;
    let plant = checked_plant(&req.plant, 1.0 / shortest_step(&t))?;
    let peak_acceleration = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let tolerance = sim.settling_tolerance.unwrap_or(0.01 * peak_acceleration);
    if sim.settling_tolerance.is_none() && tolerance <= 0.0 {
        return Err(ModalError::invalid(
            limits::SETTLING_TOLERANCE.field,
            Number(tolerance),
            "a positive acceleration (a command at rest has no default tolerance)",
        ));
    }
    let duration = sim.duration_for(command_end);
    let (times, accel, y) = respond(&plant, &t, &a, step, duration);
    // The unshaped bang-bang of the same displacement and time, on the same samples.
    let level = 4.0 * displacement / (command_end * command_end);
    let bang: Vec<f64> = t
        .iter()
        .map(|&s| if s < command_end / 2.0 { level } else { -level })
        .collect();
    let (_, _, y_bang) = respond(&plant, &t, &bang, step, duration);
    let after = n - 1;
    let p2p = |y: &[f64]| {
        let (lo, hi) = y[after..]
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        hi - lo
    };
    let residual = p2p(&y);
    let reference = p2p(&y_bang);
    let last_out = y[after..].iter().rposition(|v| v.abs() > tolerance);
    let settled = last_out.is_none_or(|k| after + k + 1 < y.len());
    let settling_time = match last_out {
        Some(k) => times[(after + k + 1).min(times.len() - 1)] - command_end,
        None => 0.0,
    };
    let keep = |v: &[f64]| {
        v.iter()
            .step_by(sim.decimation)
            .copied()
            .collect::<Vec<_>>()
    };
    Ok(ModalSimulationResult {
        metrics: ModalMetrics {
            residual_vibration: residual,
            residual_percent: (reference > 1e-12 * (residual + peak_acceleration))
                .then(|| 100.0 * residual / reference),
            bang_bang_residual_vibration: reference,
            settling_time,
            settling_tolerance: tolerance,
            settled,
            peak_acceleration,
        },
        command_end,
        duration: times.last().copied().unwrap_or(command_end),
        series: ModalSeries {
            t: keep(&times),
            command_acceleration: keep(&accel),
            acceleration: keep(&y),
        },
        time_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

/// A posted trajectory: `t` from 0, strictly increasing, columns as long, `axis` present.
fn check_trajectory(traj: &MotorTrajectory, axis: usize) -> Result<(), ModalError> {
    let n = traj.t.len();
    limits::TRAJECTORY_SAMPLES.check_count_field(n)?;
    if axis >= traj.acceleration.len() || axis >= traj.position.len() {
        return Err(ModalError::invalid(
            "simulation.axis",
            axis,
            format!(
                "a column index below trajectory.acceleration's {}",
                traj.acceleration.len()
            ),
        ));
    }
    for (name, col, limit) in [
        (
            "acceleration",
            &traj.acceleration[axis],
            limits::TRAJECTORY_ACCELERATION,
        ),
        (
            "position",
            &traj.position[axis],
            limits::TRAJECTORY_POSITION,
        ),
    ] {
        if col.len() != n {
            return Err(ModalError::invalid(
                format!("trajectory.{name}[{axis}]"),
                format!("{} samples", col.len()),
                format!("{n} samples, as many as t"),
            ));
        }
        for (k, &v) in col.iter().enumerate() {
            limit.check(&format!("trajectory.{name}[{axis}][{k}]"), v)?;
        }
    }
    if traj.t[0].abs() > 1e-12 {
        return Err(ModalError::invalid("trajectory.t[0]", traj.t[0], "0"));
    }
    for k in 1..n {
        if !(traj.t[k].is_finite() && traj.t[k] > traj.t[k - 1]) {
            return Err(ModalError::invalid(
                format!("trajectory.t[{k}]"),
                traj.t[k],
                format!("a finite time greater than t[{}]", k - 1),
            ));
        }
    }
    Ok(())
}
