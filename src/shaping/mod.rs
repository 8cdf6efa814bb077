//! The shaping core: bases, spectra, the design methods and the comparators (docs/method.md §1–§3,
//! §5). Pure and synchronous; it knows nothing of HTTP.
//!
//! Start at [`design`]: a [`DesignRequest`] in, a [`DesignResult`] out. Every operation on a
//! design (its report, spectrum, sensitivity, trajectories, sweep metrics) is a method of
//! [`Designer`], written once: [`Solver`] solves afresh, [`DesignCache`] wraps any designer
//! and looks the design up first.

pub mod basis;
mod cache;
mod command;
mod design;
mod designer;
mod error;
pub mod grid;
mod output;
pub mod qp;
pub mod quadrature;
mod report;
mod request;
mod result;
mod sensitivity;
mod spectrum;
mod sweep;
mod trajectory;

pub use cache::{DesignCache, Recent};
pub use command::{Shape, VersineSegment};
pub(crate) use design::normalised_given;
pub use design::{MAX_IMPULSES, SHAPER_MIN_BASE, Solved, shaper};
pub use designer::{Designer, Solver};
pub use error::{ShapingError, SolverStop};
pub use output::{
    Output, SensitivityOptions, SensitivityOutput, SensitivitySeries, SpectrumOptions,
    SpectrumOutput, SpectrumSeries, check_series, picked, selects, thinned,
};
pub(crate) use report::design_and_trajectory;
pub use report::{DB_FLOOR, db, design, motor_trajectory};
pub(crate) use report::{given_move, given_peak, sample_times, trajectory_end};
pub use request::{
    Basis, Comparator, DesignRequest, FitMethod, Method, MethodKind, Modes, ModesSource, QpSolver,
    Shaper, defaults, limits,
};
pub use result::{
    Algorithm, DesignResult, KktResiduals, Profile, SolverReport, SolverStatus, Window,
};
pub use sensitivity::{Band, Sensitivity, SensitivityCurve, SensitivityRequest, sensitivity};
pub use spectrum::{
    PROFILE_ACCELERATION_MAX, PROFILE_STEP_MIN, PROFILE_TIME_MAX, SampledProfile, Spectrum,
    SpectrumRequest, SpectrumWindow, sampled_transform, spectrum,
};
pub use sweep::{SweepMetrics, SweepPoint, log_space, summarize, sweep, sweep_then};
pub use trajectory::{MotorTrajectory, TRAJECTORY_COLUMNS};
