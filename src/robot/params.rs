//! The three parameter sections of a simulation: the robot (thesis Table 2.1; docs/method.md §4),
//! its controller and sensors (docs/method.md §4.1), and the numerical settings. Every value has a
//! serde default, so a request names only what it changes; [`chosen_defaults`] lists the
//! values the thesis does not give, with the reason for each.

use serde::{Deserialize, Serialize};

use super::error::RobotError;
use super::limits::FieldLimit;
use crate::limits::Validate;

/// Which equations of motion the plant integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum PlantModel {
    /// The full Lagrangian model, thesis eq. 2.1–2.16 as corrected in docs/method.md §4.
    Full,
    /// Spong's reduced model (thesis eq. 2.22–2.25): m14, c5 and c6 dropped.
    Reduced,
}

/// How Coulomb friction D is modelled (docs/method.md §4, §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Friction {
    /// Karnopp's stick–slip model: a coordinate whose velocity reaches 0 sticks while static
    /// friction (at the Coulomb level d_i) can hold it, and slips with d_i sgn(θ̇_i)
    /// otherwise. No smoothing constant; the answer converges with the RK4 step
    /// (docs/validation.md). The controller's D_M uses the true sign (thesis eq. 2.31).
    Karnopp,
    /// The smoothed sign d_i θ̇_i / √(θ̇_i² + v_s²), v_s = `coulomb_velocity_scale`, in the
    /// plant and in the controller's D_M; the answer depends on v_s (docs/validation.md).
    Smoothed,
}

/// The model the computed-torque controller believes in (thesis Fig. 4.3; docs/method.md §4.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ControllerModel {
    /// The plant's own damping and Coulomb friction.
    Exact,
    /// Coulomb friction left out of the model-based part (D_M = 0), thesis Fig. 4.3(a).
    NoCoulomb,
    /// Viscous terms × 1.5 and Coulomb friction × 0.2, plant unchanged, thesis Fig. 4.3(b).
    Mismatch,
}

impl ControllerModel {
    /// Factors on the viscous terms (rows 3–4 of C) and on the Coulomb terms (thesis §4.3).
    pub(crate) fn factors(self) -> (f64, f64) {
        match self {
            ControllerModel::Exact => (1.0, 1.0),
            ControllerModel::NoCoulomb => (1.0, 0.0),
            ControllerModel::Mismatch => (1.5, 0.2),
        }
    }
}

/// How the controller obtains the velocities it feeds back.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum VelocityEstimate {
    /// Backward difference of the measured angles through the Butterworth low-pass
    /// (thesis §4.1, §4.3): the hardware.
    Filtered,
    /// Backward difference alone.
    Difference,
    /// The true velocities, sampled (an ideal tachometer).
    Exact,
}

/// The robot: thesis Table 2.1 (kg m², N m s/rad, N m/rad, N m), r = 5, the motor torque
/// limits of thesis §4.1, and the link lengths to the accelerometers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields, default)]
pub struct RobotParams {
    /// Plant equations: `full` (default) or `reduced`.
    pub model: PlantModel,
    /// p1 = m1 a1² + m2 l1² + m4 b1² + m6 l1² + J1 + J4 + J6, thesis eq. 2.28 (kg m²).
    pub p1: f64,
    /// p2 = m2 a2² + J2, thesis eq. 2.29 (kg m²).
    pub p2: f64,
    /// p3 = l1 m2 a2, thesis eq. 2.30 (kg m²).
    pub p3: f64,
    /// Rotor inertia of motor 1 (kg m²).
    pub j3: f64,
    /// Inertia of motor 2 about joint 1 (kg m²).
    pub j4: f64,
    /// Sprocket inertia of drive 1 (kg m²).
    pub j5: f64,
    /// Sprocket inertia of drive 2 (kg m²).
    pub j6: f64,
    /// Viscous friction of link 1, link 2, motor 1, motor 2; damping of spring 1 and 2
    /// (N m s/rad).
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    pub c5: f64,
    pub c6: f64,
    /// Torsional spring stiffness of joints 1 and 2 (N m/rad).
    pub k5: f64,
    pub k6: f64,
    /// Coulomb friction of link 1, link 2, motor 1, motor 2 (N m).
    pub d1: f64,
    pub d2: f64,
    pub d3: f64,
    pub d4: f64,
    /// Belt ratio r; at rest θ_link = θ_motor / r. Absent in a request with a design: the
    /// design's (docs/api.md *One belt ratio*).
    pub gear_ratio: f64,
    /// Peak torque of motor 1 and motor 2 (N m), thesis §4.1; saturation and DAC full scale.
    pub torque_limit: [f64; 2],
    /// R1, R2: distance from each joint to its link's accelerometer (m), docs/method.md §4.3.
    pub link_length: [f64; 2],
    /// Coulomb friction model: `karnopp` (default, stick–slip) or `smoothed`.
    pub friction: Friction,
    /// Velocity scale v_s of the smoothed Coulomb sign v / √(v² + v_s²) (rad/s), used by
    /// `friction: smoothed` only; see [`defaults::COULOMB_VELOCITY_SCALE`].
    pub coulomb_velocity_scale: f64,
}

/// The computed-torque controller (thesis eq. 2.31–2.33) and its sensors (thesis §4.1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Control rate (Hz); measurements are sampled and torques held at this rate.
    pub sample_rate: f64,
    /// Proportional gain Kp of each motor (s⁻²).
    pub kp: [f64; 2],
    /// Derivative gain Kv of each motor (s⁻¹).
    pub kv: [f64; 2],
    /// What the model-based part believes: `exact`, `no_coulomb` or `mismatch`.
    pub model: ControllerModel,
    /// Quantize the four encoder readings to `encoder_counts` per revolution.
    pub quantization: bool,
    /// Encoder resolution (counts per revolution).
    #[serde(deserialize_with = "crate::integral::deserialize")]
    pub encoder_counts: u32,
    /// Velocity feedback: `filtered` (hardware), `difference` or `exact`.
    pub velocity: VelocityEstimate,
    /// Cut-off of the 4th-order Butterworth velocity filter (Hz).
    pub filter_cutoff_hz: f64,
    /// Quantize the torque command with a `dac_bits` DAC whose full scale is each motor's
    /// torque limit.
    pub dac: bool,
    /// DAC resolution (bits).
    #[serde(deserialize_with = "crate::integral::deserialize")]
    pub dac_bits: u32,
    /// Clip the torque command at the motor limits.
    pub saturation: bool,
}

/// Numerical settings of a simulation and of its metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields, default)]
pub struct SimulationParams {
    /// Simulated time from the start of the command (s); after the trajectory's last sample
    /// the desired motion rests at its final position. Absent (or null): the move's end +
    /// [`defaults::SETTLE_TIME`], at most [`defaults::DURATION_MAX`]
    /// ([`SimulationParams::duration_for`]); the benchmark's 6 s for its 2 s move.
    pub duration: Option<f64>,
    /// Keep every `decimation`-th control sample in the time series (the metrics use all).
    #[serde(deserialize_with = "crate::integral::deserialize")]
    pub decimation: u32,
    /// Largest RK4 step (s); each control period is split into ⌈period / step⌉ equal steps
    /// (one step a period when `step` is longer than the period).
    pub step: f64,
    /// |a| (m/s²) below which the end effector counts as settled (docs/method.md §4.3).
    pub settling_tolerance: f64,
    /// Bandwidth of the end-point accelerometers (Hz): the metrics read p̈ low-passed at
    /// this cut-off, forward and backward (zero phase, the move and the residual window
    /// apart, docs/method.md §6), so the bandwidth removes chatter without a lag; `null` uses the
    /// exact p̈. See [`defaults::ACCELEROMETER_BANDWIDTH_HZ`].
    pub accelerometer_bandwidth_hz: Option<f64>,
    /// Motor angles (rad) at which the robot starts, at rest with its springs relaxed;
    /// `null` (default) starts it on the trajectory's first sample.
    pub initial_motor_position: Option<[f64; 2]>,
}

/// The values cmdshape chooses (the thesis leaves them open: docs/method.md §4) and the caps of a
/// request.
pub mod defaults {
    /// Kp (s⁻²): cmdshape's choice (docs/method.md §4); with Kv it places the motor error poles at
    /// −50 s⁻¹ (critically damped), about 3× above the fastest link mode.
    pub const KP: f64 = 2500.0;
    /// Kv (s⁻¹): cmdshape's choice (docs/method.md §4), Kv² = 4 Kp (critical damping of eq. 2.34).
    pub const KV: f64 = 100.0;
    /// R1 = R2 (m): cmdshape's choice (docs/method.md §4), the accelerometers near the link tips.
    pub const LINK_LENGTH: f64 = 0.3;
    /// v_s (rad/s) of the smoothed Coulomb sign v / √(v² + v_s²), `robot.friction =
    /// smoothed` only. The smoothed sign is C∞ with slope 1/v_s, a local damping of
    /// d (M⁻¹)_ii / v_s ≈ 1.9e3 s⁻¹ on motor 2 at 0.01 rad/s, which the default step
    /// resolves (h λ ≈ 0.46; a step above 2.5 / λ is refused). But the residual is spent
    /// near v = 0, where v_s decides whether a motor sticks: halving it from 0.01 moves a_rv
    /// by 10–15 % (docs/validation.md), which is why Karnopp's stick–slip is the default.
    pub const COULOMB_VELOCITY_SCALE: f64 = 0.01;
    /// Settling tolerance (m/s²): 0.05 m/s² ≈ 5 mg, 10× the simulated floor of |a| at rest
    /// with every realism effect on (≈ 0.006 m/s² through the 20 Hz accelerometers) and 2 %
    /// of the bang-bang's residual a_rv on the benchmark.
    pub const SETTLING_TOLERANCE: f64 = 0.05;
    /// Accelerometer bandwidth (Hz). The thesis scores commands by measured accelerations;
    /// a capacitive accelerometer's output is band-limited. Without it, the torque chatter of
    /// the 2 kHz loop on quantized encoders (reaching link 1 through m14 as motor-2
    /// reaction) puts spikes of ~0.1 m/s² into |a| at rest (`l1` ρ = 0.3: a_rv 0.286 on the
    /// exact p̈, 0.176 at 20 Hz). 20 Hz passes the link modes (0.6–2.7 Hz) with a gain error
    /// below 1e-6. Applied zero-phase over the record, the move and the residual window
    /// apart: a causal filter's ≈ 21 ms delay (2.613 / (2π f_c)) would carry the end of the
    /// in-move acceleration into the residual window (docs/method.md §6: `l1` ρ = 1 read 0.497 m/s²
    /// against 0.194 on the exact p̈ with ideal sensors; now 0.189).
    pub const ACCELEROMETER_BANDWIDTH_HZ: f64 = 20.0;
    /// RK4 step (s): 2 steps per 2 kHz control period. h λ ≈ 0.46 for the stiffest term
    /// (see COULOMB_VELOCITY_SCALE); on the benchmark, a_rv with ideal sensors moves by
    /// 2.5e-7 relative to a 16× finer step (`cargo bench --bench simulate`), and the energy
    /// drift of free motion over 5 s is at roundoff (1e-13).
    pub const STEP: f64 = 2.5e-4;
    /// Decimation: 200 Hz output from the 2 kHz controller, 1201 points over 6 s.
    pub const DECIMATION: u32 = 10;
    /// Simulated time after the move's end when `simulation.duration` is absent: the
    /// benchmark's 6 s for its 2 s move (docs/method.md §4.3), as long after any move.
    pub const SETTLE_TIME: f64 = 4.0;
    /// Longest simulation (s): 20× the benchmark, about 0.1 s of CPU at the defaults.
    pub const DURATION_MAX: f64 = 120.0;

    /// The simulated time of a move that ends at `command_end` (s) when `simulation.duration`
    /// is absent: its end + [`SETTLE_TIME`], at most [`DURATION_MAX`] (a move that ends past
    /// that has no simulation). A robot's and a modal plant's simulation alike.
    pub fn duration_after(command_end: f64) -> f64 {
        (command_end + SETTLE_TIME).min(DURATION_MAX)
    }
    /// Most RK4 steps in one simulation (≈ 1 s of CPU at ~0.2 µs a step).
    pub const STEPS_MAX: f64 = 5.0e6;
    /// Most points in the output time series (≈ 15 MB of JSON).
    pub const OUTPUT_POINTS_MAX: f64 = 100_000.0;
    /// Most samples in a user-supplied trajectory.
    pub const TRAJECTORY_SAMPLES_MAX: usize = 2_000_001;
}

impl Default for RobotParams {
    fn default() -> Self {
        RobotParams {
            model: PlantModel::Full,
            p1: 0.140,
            p2: 0.0196,
            p3: 0.0234,
            j3: 4.157e-5,
            j4: 7.543e-4,
            j5: 0.025,
            j6: 0.025,
            c1: 0.04,
            c2: 0.0214,
            c3: 1.894e-4,
            c4: 1.497e-3,
            c5: 0.005,
            c6: 8.128e-5,
            k5: 2.848,
            k6: 2.848,
            d1: 0.0199,
            d2: 0.0323,
            d3: 0.0053,
            d4: 0.0271,
            gear_ratio: 5.0,
            torque_limit: [2.47, 1.35],
            link_length: [defaults::LINK_LENGTH; 2],
            friction: Friction::Karnopp,
            coulomb_velocity_scale: defaults::COULOMB_VELOCITY_SCALE,
        }
    }
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            sample_rate: 2000.0,
            kp: [defaults::KP; 2],
            kv: [defaults::KV; 2],
            model: ControllerModel::Exact,
            quantization: true,
            encoder_counts: 4000,
            velocity: VelocityEstimate::Filtered,
            filter_cutoff_hz: 60.0,
            dac: true,
            dac_bits: 16,
            saturation: true,
        }
    }
}

impl Default for SimulationParams {
    fn default() -> Self {
        SimulationParams {
            duration: None,
            decimation: defaults::DECIMATION,
            step: defaults::STEP,
            settling_tolerance: defaults::SETTLING_TOLERANCE,
            accelerometer_bandwidth_hz: Some(defaults::ACCELEROMETER_BANDWIDTH_HZ),
            initial_motor_position: None,
        }
    }
}

impl ControllerParams {
    /// Every sensor and actuator effect off: exact sampled angles and velocities, no DAC, no
    /// saturation. The 2 kHz sampling and zero-order hold remain.
    pub fn ideal() -> Self {
        ControllerParams {
            quantization: false,
            velocity: VelocityEstimate::Exact,
            dac: false,
            saturation: false,
            ..ControllerParams::default()
        }
    }
}

/// One value cmdshape chose where the thesis is silent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ChosenDefault {
    /// Field path in a simulation request.
    pub name: String,
    pub value: serde_json::Value,
    pub unit: String,
    pub reason: String,
}

/// The defaults cmdshape chose (the thesis leaves them open: docs/method.md §4), with their
/// reasons, read from the `Default` impls so the list cannot drift from them.
pub fn chosen_defaults() -> Vec<ChosenDefault> {
    let robot = RobotParams::default();
    let controller = ControllerParams::default();
    let simulation = SimulationParams::default();
    let item = |name: &str, value: serde_json::Value, unit: &str, reason: &str| ChosenDefault {
        name: name.into(),
        value,
        unit: unit.into(),
        reason: reason.into(),
    };
    vec![
        item(
            "design.rho",
            serde_json::json!(crate::shaping::defaults::rho()),
            "",
            "the least simulated residual vibration of an l1 sweep of the benchmark move \
             (rho 1e-3..10, 25 log-spaced points, every robot effect on, lag-free metrics, \
             Karnopp friction; POST /api/sweep with target least_residual_vibration): a_rv \
             0.11 m/s^2, settled 0.44 s after the move, Gamma 2.78; at rho = 0.01 the move \
             left 1.26 m/s^2 and had not settled by 6 s",
        ),
        item(
            "controller.kp",
            serde_json::json!(controller.kp),
            "1/s^2",
            "not given by the thesis, cmdshape's choice (docs/method.md section 4); with Kv the \
             motor error poles of thesis eq. 2.34 sit at -50 1/s (critically damped), about 3x \
             the fastest link mode",
        ),
        item(
            "controller.kv",
            serde_json::json!(controller.kv),
            "1/s",
            "not given by the thesis, cmdshape's choice (docs/method.md section 4); Kv^2 = 4 Kp, \
             critical damping of thesis eq. 2.34",
        ),
        item(
            "robot.link_length",
            serde_json::json!(robot.link_length),
            "m",
            "not given by the thesis, cmdshape's choice (docs/method.md section 4) for R1 and R2, \
             the accelerometers near the link tips",
        ),
        item(
            "robot.friction",
            serde_json::json!(robot.friction),
            "",
            "Karnopp stick-slip: a coordinate whose velocity reaches 0 sticks while static \
             friction (the Coulomb level) holds it. No smoothing constant, so the answer \
             converges with the RK4 step (halving it moves a_rv by < 0.5 % on the benchmark); \
             the smoothed sign (friction: smoothed) moved a_rv 10-15 % per halving of its \
             velocity scale",
        ),
        item(
            "simulation.settling_tolerance",
            serde_json::json!(simulation.settling_tolerance),
            "m/s^2",
            "about 5 mg: 10x the simulated floor of |a| at rest with every realism effect \
             on, 2 % of the bang-bang's residual a_rv on the benchmark",
        ),
        item(
            "simulation.accelerometer_bandwidth_hz",
            serde_json::json!(simulation.accelerometer_bandwidth_hz),
            "Hz",
            "the thesis scores measured accelerations; a band-limited accelerometer hides the \
             2 kHz torque chatter (spikes of ~0.1 m/s^2 at rest) and passes the link modes \
             (0.6-2.7 Hz) unchanged; applied zero-phase (forward-backward, the move and the \
             residual window apart), so no in-move motion is carried past the command end",
        ),
        item(
            "simulation.step",
            serde_json::json!(simulation.step),
            "s",
            "2 RK4 steps per 2 kHz control period: h*lambda ~ 0.46 for the stiffest term; \
             a_rv within 2.5e-7 of a 16x finer step; energy drift at roundoff over 5 s",
        ),
        item(
            "simulation.decimation",
            serde_json::json!(simulation.decimation),
            "samples",
            "200 Hz output from the 2 kHz controller (1201 points over 6 s); metrics use \
             every control sample",
        ),
    ]
}

/// Each element of a pair (`robot.torque_limit[0]`, `[1]`) against the pair's one limit.
fn check_pair(limit: &FieldLimit, pair: [f64; 2]) -> Result<(), RobotError> {
    let name = limit.field.trim_end_matches("[]");
    for (m, v) in pair.into_iter().enumerate() {
        limit.check(&format!("{name}[{m}]"), v)?;
    }
    Ok(())
}

impl RobotParams {
    /// m33 = J3 + J5/r², thesis eq. 2.10.
    pub fn m33(&self) -> f64 {
        self.j3 + self.j5 / (self.gear_ratio * self.gear_ratio)
    }

    /// m44 = J4 + J6/r², thesis eq. 2.11.
    pub fn m44(&self) -> f64 {
        self.j4 + self.j6 / (self.gear_ratio * self.gear_ratio)
    }

    /// m14 = J4 + J6/r, thesis eq. 2.8; zero in the reduced model.
    pub fn m14(&self) -> f64 {
        match self.model {
            PlantModel::Full => self.j4 + self.j6 / self.gear_ratio,
            PlantModel::Reduced => 0.0,
        }
    }

    /// Check every field against its range in [`limits`](super::limits), and an inertia
    /// matrix that is positive definite at every θ2.
    pub fn validate(&self) -> Result<(), RobotError> {
        use super::limits::*;
        for (l, v) in [
            (P1, self.p1),
            (P2, self.p2),
            (P3, self.p3),
            (J3, self.j3),
            (J4, self.j4),
            (J5, self.j5),
            (J6, self.j6),
            (C1, self.c1),
            (C2, self.c2),
            (C3, self.c3),
            (C4, self.c4),
            (C5, self.c5),
            (C6, self.c6),
            (D1, self.d1),
            (D2, self.d2),
            (D3, self.d3),
            (D4, self.d4),
            (K5, self.k5),
            (K6, self.k6),
            (GEAR_RATIO, self.gear_ratio),
        ] {
            l.check_field(v)?;
        }
        for (l, pair) in [
            (TORQUE_LIMIT, self.torque_limit),
            (LINK_LENGTH, self.link_length),
        ] {
            check_pair(&l, pair)?;
        }
        COULOMB_VELOCITY_SCALE.check_field(self.coulomb_velocity_scale)?;
        // Schur complement of M on θ1, minimised over θ2 (cos² θ2 = 1): it must stay positive.
        let m14 = self.m14();
        let link1 = (self.p1 * self.p2 - self.p3 * self.p3) / self.p2 - m14 * m14 / self.m44();
        if link1 <= 0.0 {
            return Err(RobotError::invalid(
                P3.field,
                self.p3,
                "p1 p2 - p3^2 > p2 m14^2 / m44, an inertia matrix positive definite at every theta2",
            ));
        }
        Ok(())
    }
}

/// Robot parameters a plant can be built from: every field in range, the inertia matrix
/// positive definite at every θ2 ([`super::Plant::new`] takes only these).
impl Validate for RobotParams {
    type Error = RobotError;
    fn validate(&self) -> Result<(), RobotError> {
        RobotParams::validate(self)
    }
}

impl ControllerParams {
    /// Check every field against its range in [`limits`](super::limits); the filter cut-off
    /// also against the sample rate.
    pub fn validate(&self) -> Result<(), RobotError> {
        use super::limits::*;
        SAMPLE_RATE.check_field(self.sample_rate)?;
        check_pair(&KP, self.kp)?;
        check_pair(&KV, self.kv)?;
        ENCODER_COUNTS.check_count_field(self.encoder_counts as usize)?;
        // The table's bound, then the relation to the sample rate, one message for both.
        let cutoff_max = 0.45 * self.sample_rate;
        let cutoff = self.filter_cutoff_hz;
        if FILTER_CUTOFF_HZ.check_field(cutoff).is_err() || cutoff > cutoff_max {
            return Err(RobotError::invalid(
                FILTER_CUTOFF_HZ.field,
                cutoff,
                format!("a frequency in (0, {cutoff_max}] Hz (0.45 x sample_rate, below Nyquist)"),
            ));
        }
        DAC_BITS.check_count_field(self.dac_bits as usize)?;
        Ok(())
    }
}

impl SimulationParams {
    /// The simulated time of a move that ends at `command_end` (s): `duration`, or
    /// [`defaults::duration_after`] when it is absent.
    pub fn duration_for(&self, command_end: f64) -> f64 {
        self.duration
            .unwrap_or_else(|| defaults::duration_after(command_end))
    }

    /// Check every field that does not depend on the trajectory or the controller rate
    /// against its range in [`limits`](super::limits).
    pub fn validate(&self) -> Result<(), RobotError> {
        use super::limits::*;
        if let Some(d) = self.duration {
            DURATION.check_field(d)?;
        }
        DECIMATION.check_count_field(self.decimation as usize)?;
        STEP.check_field(self.step)?;
        SETTLING_TOLERANCE.check_field(self.settling_tolerance)?;
        if let Some(f) = self.accelerometer_bandwidth_hz {
            // The relation to controller.sample_rate is checked with the controller.
            ACCELEROMETER_BANDWIDTH_HZ.check_field(f)?;
        }
        if let Some(q) = self.initial_motor_position {
            check_pair(&INITIAL_MOTOR_POSITION, q)?;
        }
        Ok(())
    }
}
