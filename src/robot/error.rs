//! The one error type of the robot layer.

use thiserror::Error;

use crate::shaping::ShapingError;

/// Everything that can go wrong in a simulation or a mode computation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotError {
    /// A request field outside its documented range; `field` is its path in the request
    /// (`robot.p1`, `simulation.duration`, `trajectory.position[1]`, `design.rho`).
    #[error("{field} = {value} is out of range: expected {expected}")]
    InvalidParameter {
        field: String,
        value: String,
        expected: String,
    },
    /// Neither or both of `design` and `trajectory`: no value out of a range, so the
    /// message says what is expected and what was given.
    #[error("{message}")]
    Invalid { field: String, message: String },
    /// The integration left the physical range (a state that is not finite or absurdly
    /// large). Never returned as NaN in a result: the simulation stops and says so.
    #[error("the simulation diverged at t = {time_s} s: {reason}")]
    Diverged { time_s: f64, reason: String },
    /// The caller cancelled the simulation's progress ([`crate::robot::simulate_with`]);
    /// `time_s` is the simulated time reached. No partial result is returned.
    #[error("the simulation was cancelled at t = {time_s} s")]
    Cancelled { time_s: f64 },
    /// The linearised closed loop at `theta2` has no two link modes: the eigenvalue
    /// iteration did not converge, or fewer than two oscillatory pairs exist.
    #[error("no link modes at theta2 = {theta2}: {reason}")]
    ModesFailed { theta2: f64, reason: String },
    /// The shaping core could not produce the move to simulate.
    #[error(transparent)]
    Shaping(#[from] ShapingError),
}

impl RobotError {
    /// The request field at fault, if the error is about one.
    pub fn field(&self) -> Option<&str> {
        match self {
            RobotError::InvalidParameter { field, .. } | RobotError::Invalid { field, .. } => {
                Some(field)
            }
            RobotError::Shaping(e) => e.field(),
            _ => None,
        }
    }

    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        RobotError::InvalidParameter {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

crate::shaping::limits::out_of_range_into!(RobotError);
