//! The one error type of the shaping core.

use thiserror::Error;

/// Everything that can go wrong in a design, a spectrum or a trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ShapingError {
    /// A request field outside its documented range.
    #[error("{field} = {value} is out of range: expected {expected}")]
    InvalidParameter {
        field: String,
        value: String,
        expected: String,
    },
    /// A rule between fields broken (exactly one of design and profile; a cap the method
    /// cannot take): no value out of a range, so the message says it all.
    #[error("{message}")]
    Invalid { field: String, message: String },
    /// The hard constraints of a design cannot all hold at once.
    #[error("the design is infeasible: {reason}")]
    Infeasible { reason: String },
    /// Clarabel stopped without an optimum.
    #[error("the solver stopped with status {status}: {reason}")]
    SolverFailed { status: String, reason: String },
    /// The caller cancelled the work.
    #[error("cancelled")]
    Cancelled,
    /// The solution exists but is not a usable command (for instance it moves backwards).
    #[error("the design is unusable: {reason}")]
    Unusable { reason: String },
}

impl ShapingError {
    /// The request field at fault, if the error is about one.
    pub fn field(&self) -> Option<&str> {
        match self {
            ShapingError::InvalidParameter { field, .. } | ShapingError::Invalid { field, .. } => {
                Some(field)
            }
            _ => None,
        }
    }

    /// The same error with its field named under `parent` (`points` → `output.spectrum.points`).
    pub fn within(self, parent: &str) -> Self {
        match self {
            ShapingError::InvalidParameter {
                field,
                value,
                expected,
            } => ShapingError::InvalidParameter {
                field: format!("{parent}.{field}"),
                value,
                expected,
            },
            ShapingError::Invalid { field, message } => ShapingError::Invalid {
                field: format!("{parent}.{field}"),
                message,
            },
            e => e,
        }
    }

    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        ShapingError::InvalidParameter {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

crate::shaping::limits::out_of_range_into!(ShapingError);
