//! Motor trajectories of a move: desired acceleration, velocity and position of each motor,
//! sampled at the controller rate (docs/method.md §1). The robot simulation consumes this type.

use serde::{Deserialize, Serialize};

/// A sampled desired trajectory, columnar: `t[k]` with `acceleration[m][k]` etc. for motor m.
/// Units: s, rad/s², rad/s, rad (motor side).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct MotorTrajectory {
    /// Sample times (s), strictly increasing, starting at 0.
    pub t: Vec<f64>,
    /// Desired motor accelerations (rad/s²), one column per motor.
    pub acceleration: Vec<Vec<f64>>,
    /// Desired motor velocities (rad/s), one column per motor.
    pub velocity: Vec<Vec<f64>>,
    /// Desired motor positions (rad), one column per motor.
    pub position: Vec<Vec<f64>>,
}
