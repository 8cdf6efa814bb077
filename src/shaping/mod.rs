//! The shaping core: bases, spectra, the design methods and the comparators (SPEC §1–3, §5).
//! Pure and synchronous; it knows nothing of HTTP.

mod error;
mod request;
mod result;
mod trajectory;

pub use error::ShapingError;
pub use request::{Basis, DesignRequest, Method, Modes, defaults, limits};
pub use result::{DesignResult, Profile, SolverReport, Window};
pub use trajectory::MotorTrajectory;
