//! One designer: what solves a design request, and every operation on a design written once
//! over it. [`Solver`] solves afresh; [`super::DesignCache`] wraps any designer and looks the
//! design up first (a decorator). The operations — the design report, its spectrum, its
//! sensitivity, its motor trajectories and its sweep metrics — are the trait's provided
//! methods, so each is one body whatever answers the solve; the robot's `"modes": "robot"`
//! fixed point takes a designer too (`robot::resolve_segment_modes`), so a cache serves its
//! designs as well.

use super::design::{Solved, solve_with};
use super::sensitivity::sensitivity_of;
use super::spectrum::spectrum_of;
use super::sweep::metrics;
use super::{
    DesignRequest, DesignResult, MotorTrajectory, Output, Sensitivity, SensitivityRequest,
    ShapingError, Spectrum, SpectrumRequest, SweepMetrics, report,
};
use crate::limits::Valid;
use crate::progress::Progress;

/// What solves a checked design request (thesis eq. 3.27–3.29, docs/method.md §2), and the
/// operations on its design. Every operation stops with [`ShapingError::Cancelled`] soon
/// after `progress` is cancelled (the QPs poll it each iteration).
pub trait Designer: Sync {
    /// The solved design of `req`.
    fn solve(
        &self,
        req: Valid<&DesignRequest>,
        progress: &Progress,
    ) -> Result<Solved, ShapingError>;

    /// Design a command and report everything docs/method.md §2.8 lists, and what `output`
    /// asks: the profile at `output.profile_points`, the trajectories or not, and the
    /// design's spectrum and sensitivity, all of one solve.
    fn design(
        &self,
        req: &DesignRequest,
        output: &Output,
        progress: &Progress,
    ) -> Result<DesignResult, ShapingError> {
        Ok(report::design_and_shape(self, req, output, progress)?.0)
    }

    /// The spectrum of a design or of a sampled profile (docs/method.md §3).
    fn spectrum(
        &self,
        req: &SpectrumRequest,
        progress: &Progress,
    ) -> Result<Spectrum, ShapingError> {
        spectrum_of(req, &mut |d| Ok(self.solve(d, progress)?.shape), progress)
    }

    /// The sensitivity curves of a design or comparator, one per (mode, damping)
    /// (docs/method.md §5).
    fn sensitivity(
        &self,
        req: &SensitivityRequest,
        progress: &Progress,
    ) -> Result<Sensitivity, ShapingError> {
        sensitivity_of(req, &mut |d| Ok(self.solve(d, progress)?.shape), progress)
    }

    /// The desired motor trajectories of the move the request designs (docs/method.md §1).
    fn trajectory(
        &self,
        req: &DesignRequest,
        progress: &Progress,
    ) -> Result<MotorTrajectory, ShapingError> {
        let solved = self.solve(Valid::new(req)?, progress)?;
        Ok(report::trajectory(req, &solved.shape).1)
    }

    /// The numbers of one design without its sampled profile and trajectories: what a sweep
    /// reports per point, and the cheapest way to evaluate a design.
    fn summarize(
        &self,
        req: &DesignRequest,
        progress: &Progress,
    ) -> Result<SweepMetrics, ShapingError> {
        Ok(metrics(req, self.solve(Valid::new(req)?, progress)?).0)
    }
}

/// The plain designer: every request solved afresh.
#[derive(Debug, Clone, Copy, Default)]
pub struct Solver;

impl Designer for Solver {
    fn solve(
        &self,
        req: Valid<&DesignRequest>,
        progress: &Progress,
    ) -> Result<Solved, ShapingError> {
        solve_with(req, &[], progress)
    }
}
