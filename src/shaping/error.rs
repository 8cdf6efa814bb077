//! The one error type of the shaping core.

use thiserror::Error;

use crate::limits::FieldError;

/// Everything that can go wrong in a design, a spectrum or a trajectory.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ShapingError {
    /// A request field out of its range, or a rule between fields broken.
    #[error(transparent)]
    Field(#[from] FieldError),
    /// The hard constraints of a design cannot all hold at once.
    #[error("the design is infeasible: {reason}")]
    Infeasible { reason: String },
    /// A factorisation or clarabel stopped without an optimum.
    #[error("the solver stopped ({status}): {reason}")]
    SolverFailed { status: SolverStop, reason: String },
    /// The caller cancelled the work.
    #[error("cancelled")]
    Cancelled,
    /// The solution exists but is not a usable command (for instance it moves backwards).
    #[error("the design is unusable: {reason}")]
    Unusable { reason: String },
}

/// Where a solve stopped without an optimum ([`ShapingError::SolverFailed`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolverStop {
    /// A Cholesky factor failed: the normal equations or the QP's Hessian are not positive
    /// definite, or the active set's factor is singular.
    Factor,
    /// clarabel refused the problem's setup.
    Setup,
    /// clarabel found the problem unbounded (dual infeasible).
    Unbounded,
    /// clarabel stopped short of its tolerance, with this status.
    Clarabel(clarabel::solver::SolverStatus),
    /// The cutting planes still found the box violated after their last round.
    CuttingPlanes,
    /// The active-set method reached its iteration limit.
    IterationLimit,
    /// The active set's proximal-point rounds did not settle.
    ProximalRounds,
}

impl std::fmt::Display for SolverStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolverStop::Factor => f.write_str("factorisation"),
            SolverStop::Setup => f.write_str("clarabel setup"),
            SolverStop::Unbounded => f.write_str("unbounded"),
            SolverStop::Clarabel(status) => write!(f, "clarabel {status:?}"),
            SolverStop::CuttingPlanes => f.write_str("cutting planes"),
            SolverStop::IterationLimit => f.write_str("active-set iteration limit"),
            SolverStop::ProximalRounds => f.write_str("proximal-point rounds"),
        }
    }
}

impl ShapingError {
    /// The request field at fault, if the error is about one.
    pub fn field(&self) -> Option<&str> {
        match self {
            ShapingError::Field(e) => Some(e.field()),
            _ => None,
        }
    }

    /// The same error with its field named under `parent` (`points` → `output.spectrum.points`).
    pub fn within(self, parent: &str) -> Self {
        match self {
            ShapingError::Field(e) => ShapingError::Field(e.within(parent)),
            e => e,
        }
    }
}

crate::limits::field_error_of!(ShapingError);
