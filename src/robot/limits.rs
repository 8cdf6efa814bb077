//! The limits of the robot, controller and simulation sections: one descriptor per numeric
//! field ([`FieldLimit`], the design request's type), read by the `validate` methods of
//! [`RobotParams`](super::RobotParams), [`ControllerParams`](super::ControllerParams) and
//! [`SimulationParams`](super::SimulationParams), the OpenAPI document and
//! `GET /api/defaults` (`robot_limits.fields`), so they cannot disagree.
//!
//! `field` is the path in a simulation request (`robot.p1`); a pair (`robot.torque_limit`)
//! has one descriptor, `robot.torque_limit[]`, applied to each element. A bound that depends
//! on another field (filter_cutoff_hz ≤ 0.45 × sample_rate, the RK4 step against the
//! smoothed friction's rate and the step count, the positive-definite inertia matrix on p3, duration past the move's end) stays a relational
//! check beside the table, stated in the reason; the table holds its absolute bound.

pub use crate::limits::FieldLimit;
use crate::limits::{count, number};

const OPEN: bool = true;
const CLOSED: bool = false;

const INERTIA: &str =
    "an inertia of thesis Table 2.1; positive, 100 kg m² is far past a desk robot";
const VISCOUS: &str = "a viscous friction or spring damping of thesis Table 2.1; 0 turns it off";
const COULOMB: &str = "a Coulomb friction level of thesis Table 2.1; 0 turns it off";
const SPRING: &str =
    "a joint spring stiffness of thesis Table 2.1; positive, the joints are flexible";

pub const P1: FieldLimit = number(
    "robot.p1",
    "kg m²",
    (0.0, OPEN),
    100.0,
    Some(0.140),
    INERTIA,
);
pub const P2: FieldLimit = number(
    "robot.p2",
    "kg m²",
    (0.0, OPEN),
    100.0,
    Some(0.0196),
    INERTIA,
);
pub const P3: FieldLimit = number(
    "robot.p3",
    "kg m²",
    (0.0, CLOSED),
    100.0,
    Some(0.0234),
    "l1 m2 a2, thesis eq. 2.30; and p1 p2 - p3² > p2 m14² / m44, so the inertia matrix is \
     positive definite at every θ2",
);
pub const J3: FieldLimit = number(
    "robot.j3",
    "kg m²",
    (0.0, OPEN),
    100.0,
    Some(4.157e-5),
    INERTIA,
);
pub const J4: FieldLimit = number(
    "robot.j4",
    "kg m²",
    (0.0, OPEN),
    100.0,
    Some(7.543e-4),
    INERTIA,
);
pub const J5: FieldLimit = number(
    "robot.j5",
    "kg m²",
    (0.0, OPEN),
    100.0,
    Some(0.025),
    INERTIA,
);
pub const J6: FieldLimit = number(
    "robot.j6",
    "kg m²",
    (0.0, OPEN),
    100.0,
    Some(0.025),
    INERTIA,
);
pub const C1: FieldLimit = number(
    "robot.c1",
    "N m s/rad",
    (0.0, CLOSED),
    100.0,
    Some(0.04),
    VISCOUS,
);
pub const C2: FieldLimit = number(
    "robot.c2",
    "N m s/rad",
    (0.0, CLOSED),
    100.0,
    Some(0.0214),
    VISCOUS,
);
pub const C3: FieldLimit = number(
    "robot.c3",
    "N m s/rad",
    (0.0, CLOSED),
    100.0,
    Some(1.894e-4),
    VISCOUS,
);
pub const C4: FieldLimit = number(
    "robot.c4",
    "N m s/rad",
    (0.0, CLOSED),
    100.0,
    Some(1.497e-3),
    VISCOUS,
);
pub const C5: FieldLimit = number(
    "robot.c5",
    "N m s/rad",
    (0.0, CLOSED),
    100.0,
    Some(0.005),
    VISCOUS,
);
pub const C6: FieldLimit = number(
    "robot.c6",
    "N m s/rad",
    (0.0, CLOSED),
    100.0,
    Some(8.128e-5),
    VISCOUS,
);
pub const K5: FieldLimit = number("robot.k5", "N m/rad", (0.0, OPEN), 1e6, Some(2.848), SPRING);
pub const K6: FieldLimit = number("robot.k6", "N m/rad", (0.0, OPEN), 1e6, Some(2.848), SPRING);
pub const D1: FieldLimit = number(
    "robot.d1",
    "N m",
    (0.0, CLOSED),
    100.0,
    Some(0.0199),
    COULOMB,
);
pub const D2: FieldLimit = number(
    "robot.d2",
    "N m",
    (0.0, CLOSED),
    100.0,
    Some(0.0323),
    COULOMB,
);
pub const D3: FieldLimit = number(
    "robot.d3",
    "N m",
    (0.0, CLOSED),
    100.0,
    Some(0.0053),
    COULOMB,
);
pub const D4: FieldLimit = number(
    "robot.d4",
    "N m",
    (0.0, CLOSED),
    100.0,
    Some(0.0271),
    COULOMB,
);
pub const GEAR_RATIO: FieldLimit = number(
    "robot.gear_ratio",
    "",
    (1e-3, CLOSED),
    1000.0,
    Some(5.0),
    "belt ratio r; at rest θ_link = θ_motor / r; from 1/1000 to 1000 (far below, J5/r² and \
     J6/r² overflow and the robot has no modes)",
);
pub const TORQUE_LIMIT: FieldLimit = number(
    "robot.torque_limit[]",
    "N m",
    (0.0, OPEN),
    1e4,
    None,
    "peak torque of each motor, thesis §4.1 (saturation and DAC full scale); default [2.47, 1.35]",
);
pub const LINK_LENGTH: FieldLimit = number(
    "robot.link_length[]",
    "m",
    (0.0, OPEN),
    10.0,
    Some(super::defaults::LINK_LENGTH),
    "R1, R2: joint to accelerometer, docs/method.md §4.3; default 0.3 for each link",
);
pub const COULOMB_VELOCITY_SCALE: FieldLimit = number(
    "robot.coulomb_velocity_scale",
    "rad/s",
    (1e-6, CLOSED),
    10.0,
    Some(super::defaults::COULOMB_VELOCITY_SCALE),
    "v_s of the smoothed Coulomb sign (friction: smoothed only); below 1e-6 no RK4 step resolves it",
);

pub const SAMPLE_RATE: FieldLimit = number(
    "controller.sample_rate",
    "Hz",
    (10.0, CLOSED),
    100_000.0,
    Some(2000.0),
    "control rate, thesis §4.1; a simulation.step longer than 1 / sample_rate is one RK4 step a period",
);
pub const KP: FieldLimit = number(
    "controller.kp[]",
    "1/s²",
    (0.0, OPEN),
    1e8,
    Some(super::defaults::KP),
    "proportional gain of each motor, thesis eq. 2.34; default 2500 for each",
);
pub const KV: FieldLimit = number(
    "controller.kv[]",
    "1/s",
    (0.0, CLOSED),
    1e5,
    Some(super::defaults::KV),
    "derivative gain of each motor, thesis eq. 2.34; default 100 for each",
);
pub const ENCODER_COUNTS: FieldLimit = count(
    "controller.encoder_counts",
    "counts per revolution",
    4,
    1 << 24,
    Some(4000.0),
    "encoder resolution, thesis §4.1; 2^24 is past any encoder",
);
pub const FILTER_CUTOFF_HZ: FieldLimit = number(
    "controller.filter_cutoff_hz",
    "Hz",
    (0.0, OPEN),
    0.45 * SAMPLE_RATE.max,
    Some(60.0),
    "Butterworth velocity filter cut-off; at most 0.45 × sample_rate, below Nyquist",
);
pub const DAC_BITS: FieldLimit = count(
    "controller.dac_bits",
    "bits",
    2,
    32,
    Some(16.0),
    "DAC resolution, thesis §4.1",
);

pub const DURATION: FieldLimit = number(
    "simulation.duration",
    "s",
    (0.0, OPEN),
    super::defaults::DURATION_MAX,
    None,
    "simulated time; more than the trajectory's end, at most 20× the benchmark; absent: the \
     move's end + 4 s (the benchmark's 6 s), at most 120 s",
);
pub const DECIMATION: FieldLimit = count(
    "simulation.decimation",
    "samples",
    1,
    1_000_000,
    Some(super::defaults::DECIMATION as f64),
    "keep every n-th control sample; large enough for at most 1e5 output points",
);
pub const STEP: FieldLimit = number(
    "simulation.step",
    "s",
    (1e-7, CLOSED),
    1.0,
    Some(super::defaults::STEP),
    "largest RK4 step (one step a control period when longer than 1 / sample_rate); \
     duration / 5e6 at least",
);
pub const SETTLING_TOLERANCE: FieldLimit = number(
    "simulation.settling_tolerance",
    "m/s²",
    (0.0, OPEN),
    1e4,
    Some(super::defaults::SETTLING_TOLERANCE),
    "|a| below which the end effector counts as settled, docs/method.md §4.3",
);
pub const ACCELEROMETER_BANDWIDTH_HZ: FieldLimit = number(
    "simulation.accelerometer_bandwidth_hz",
    "Hz",
    (0.0, OPEN),
    0.45 * SAMPLE_RATE.max,
    Some(super::defaults::ACCELEROMETER_BANDWIDTH_HZ),
    "accelerometer low-pass read by the metrics, null for the exact acceleration; at most \
     0.45 × controller.sample_rate",
);
pub const INITIAL_MOTOR_POSITION: FieldLimit = number(
    "simulation.initial_motor_position[]",
    "rad",
    (-1e4, CLOSED),
    1e4,
    None,
    "motor angles at the start, at rest; null (default) starts on the trajectory's first sample",
);

/// Every limit of the three sections, in the order of their fields.
pub const FIELDS: [FieldLimit; 35] = [
    P1,
    P2,
    P3,
    J3,
    J4,
    J5,
    J6,
    C1,
    C2,
    C3,
    C4,
    C5,
    C6,
    K5,
    K6,
    D1,
    D2,
    D3,
    D4,
    GEAR_RATIO,
    TORQUE_LIMIT,
    LINK_LENGTH,
    COULOMB_VELOCITY_SCALE,
    SAMPLE_RATE,
    KP,
    KV,
    ENCODER_COUNTS,
    FILTER_CUTOFF_HZ,
    DAC_BITS,
    DURATION,
    DECIMATION,
    STEP,
    SETTLING_TOLERANCE,
    ACCELEROMETER_BANDWIDTH_HZ,
    INITIAL_MOTOR_POSITION,
];

/// The samples a simulation's JSON answer keeps of each series (`output.points`, of
/// [`SimulationOutput`](super::SimulationOutput) and of a modal plant's output).
pub const OUTPUT_POINTS: FieldLimit = count(
    "points",
    "",
    2,
    20_001,
    None,
    "output: at most this many of the kept samples (every decimation-th), evenly spaced, \
     both ends included; all of them when fewer are kept; a chart needs no more than its \
     width in pixels",
);

/// Every limit of a simulation's `output`.
pub const OUTPUT: [FieldLimit; 1] = [OUTPUT_POINTS];
