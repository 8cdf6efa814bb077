//! The two-link flexible-joint robot (docs/method.md §4; thesis ch. 2 and 4): its equations of
//! motion, the computed-torque controller at 2 kHz with its sensors, the configuration-dependent
//! natural frequencies, and a simulation that scores a command by its residual vibration.
//!
//! Start at [`simulate`] (one [`SimulationRequest`], one [`SimulationResult`]; its checks
//! alone are [`SimulationRequest::check`], and [`simulate_with`] reports into a
//! [`crate::progress::Progress`] that can cancel it) and [`link_modes`] / [`mode_table`]. The parameters are [`RobotParams`],
//! [`ControllerParams`] and [`SimulationParams`]; [`chosen_defaults`] lists the values the
//! thesis does not give, with their reasons.
//!
//! - `params`: the three parameter sections and their checks; `limits`: their ranges;
//!   `belt_ratio`: one belt ratio for a request's design and robot.
//! - `model`: M(θ) θ̈ + V + C θ̇ + K θ + D = T, full or reduced, and one RK4 step.
//! - `sensors`, `controller`: encoders, velocity filter, computed torque, saturation, DAC.
//! - `modes`: the linearised closed loop and its link modes; `segment_modes`: a design's
//!   modes filled from them along the move (`"modes": "robot"`).
//! - `metrics`: kinematics, a_rv, Δxy, t_s and the rest.
//! - `simulate`: the loop that ties them together.

mod belt_ratio;
mod controller;
mod design_simulation;
mod error;
pub mod limits;
mod metrics;
mod model;
mod modes;
mod params;
mod segment_modes;
pub mod sensors;
mod simulate;
mod trajectory;

pub use belt_ratio::{OneMachine, StatedRatios, share_belt_ratio};
pub use design_simulation::{
    DesignAnswer, DesignSimulation, PEAK_OVER_BANG_BANG_WARNING, SIMULATION_CACHE_MAX_SAMPLES,
    SimulatedDesign, SimulationCache, Warning, WarningKind, design_answer, design_simulated,
    warnings,
};
pub use error::RobotError;
pub use metrics::{AccelerationSignal, Metrics, end_effector_acceleration, end_effector_position};
pub use model::{Plant, State, StickSlip, smooth_sign};
pub use modes::{
    LinkModes, ModeTable, MoveModes, link_modes, mode_table, move_modes, segment_mid_times,
    state_matrix,
};
pub use params::{
    ChosenDefault, ControllerModel, ControllerParams, Friction, PlantModel, RobotParams,
    SimulationParams, VelocityEstimate, chosen_defaults, defaults,
};
pub use segment_modes::{
    MAX_DESIGNS as SEGMENT_MODES_MAX_DESIGNS, ResolvedModes, SegmentModes, THETA2_TOLERANCE,
    resolve_segment_modes,
};
pub use simulate::{
    IntegratorReport, SimulationOutput, SimulationRequest, SimulationResult, SimulationSeries,
    TimeSeries, simulate, simulate_trajectory, simulate_trajectory_with, simulate_with,
};
