//! The one error type of the robot layer.

use thiserror::Error;

use crate::limits::FieldError;
use crate::shaping::ShapingError;

/// Everything that can go wrong in a simulation or a mode computation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotError {
    /// A request field out of its range (`field` is its path in the request: `robot.p1`,
    /// `simulation.duration`, `trajectory.position[1]`, `design.rho`), or a rule between
    /// fields broken (neither or both of `design` and `trajectory`).
    #[error(transparent)]
    Field(#[from] FieldError),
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
            RobotError::Field(e) => Some(e.field()),
            RobotError::Shaping(e) => e.field(),
            _ => None,
        }
    }

    /// The same error with its field named under `parent` (`modes` → `design.modes`).
    pub fn within(self, parent: &str) -> Self {
        match self {
            RobotError::Field(e) => RobotError::Field(e.within(parent)),
            RobotError::Shaping(e) => RobotError::Shaping(e.within(parent)),
            e => e,
        }
    }
}

crate::limits::field_error_of!(RobotError);
