//! `"modes": "robot"`: a design's modes filled from the robot at each segment's configuration
//! along the move (the thesis' future work, §5.3, and why the segmented versine exists;
//! docs/method.md §4.4). The routes that take a design call [`resolve_segment_modes`] before
//! they solve it, with their robot and controller (the defaults where a route has none) and
//! their designer (the server's cache, so a repeated request solves none of them again).
//!
//! Each segment's configuration is θ2 = θ4,d(t_s) / r at its mid-time t_s, the links at rest
//! on the desired motor 2, and its modes are the robot's two link modes there (eq. 2.41).
//! The desired trajectory depends on the modes, so the configurations are found by a fixed
//! point: from the bang-bang move's, design with their modes, read the configurations from
//! that design's trajectory, and again, until no θ2 moves by more than [`THETA2_TOLERANCE`]
//! or after [`MAX_ITERATIONS`] designs.

use serde::{Deserialize, Serialize};

use crate::progress::Progress;
use crate::shaping::{Basis, DesignRequest, Designer, Method, Modes};

use super::error::RobotError;
use super::modes::{move_modes, segment_mid_times};
use super::params::{ControllerParams, RobotParams};

/// The fixed point stops once no segment's θ2 moves by more than this between two designs
/// (rad): the link modes change by about 0.1 % per 0.01 rad of θ2 (thesis Fig. 2.4).
pub const THETA2_TOLERANCE: f64 = 1e-6;
/// The most designs the fixed point solves.
pub const MAX_ITERATIONS: usize = 8;
/// The most designs a request with `"modes": "robot"` costs: the fixed point's and the one
/// the route then solves with the modes it found (what the budgets count it as).
pub const MAX_DESIGNS: usize = MAX_ITERATIONS + 1;

/// One segment's configuration and the modes the design took there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SegmentModes {
    /// 0-based segment (one segment, the whole move, for the ramped sinusoid and the
    /// comparators).
    pub segment: usize,
    /// The segment's mid-time (s).
    pub time: f64,
    /// θ2 = θ4,d / r there (rad).
    pub theta2: f64,
    /// The two damped link frequencies there (rad/s), lower first: the segment's `modes`.
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub modes: [f64; 2],
    /// Their damping ratios (for information: the design's `damping` is its own field).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub damping_ratio: [f64; 2],
}

/// What `"modes": "robot"` resolved to (a design answer's `segment_modes`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ResolvedModes {
    /// Per segment, in order.
    pub segments: Vec<SegmentModes>,
    /// Designs solved by the fixed point, 1..=[`MAX_ITERATIONS`].
    pub iterations: usize,
    /// The largest change of a θ2 in the last iteration (rad).
    pub theta2_change: f64,
    /// `theta2_change` ≤ [`THETA2_TOLERANCE`].
    pub converged: bool,
}

/// Fill `req.modes` from the robot if they are `"robot"` (and say how), else leave the
/// request as it is and return `None`. The versine fits (and given versine coefficients) get
/// one list per segment; the ramped sinusoid and the comparators, one list at the move's
/// mid-time. Errors name the design's fields (`modes`, `displacement`) or the robot's. The
/// fixed point's designs are `designer`'s, and stop with a cancel of `progress`.
pub fn resolve_segment_modes(
    req: &mut DesignRequest,
    robot: &RobotParams,
    controller: &ControllerParams,
    designer: &dyn Designer,
    progress: &Progress,
) -> Result<Option<ResolvedModes>, RobotError> {
    if !matches!(req.modes, Modes::FromRobot(_)) {
        return Ok(None);
    }
    robot.validate()?;
    controller.validate()?;
    if req.displacement.len() != 2 {
        return Err(RobotError::invalid(
            "displacement",
            format!("{} joints", req.displacement.len()),
            "2 joints: modes \"robot\" reads link 2's configuration",
        ));
    }
    if req.gear_ratio != robot.gear_ratio {
        return Err(RobotError::invalid(
            "gear_ratio",
            req.gear_ratio,
            format!(
                "the robot's belt ratio robot.gear_ratio = {}, whose modes \"robot\" reads",
                robot.gear_ratio
            ),
        ));
    }
    let per_segment =
        req.basis == Basis::Versine && (req.method.is_fit() || req.method == Method::Given);
    let segments = if per_segment { req.segments } else { 1 };
    let times = segment_mid_times(req.move_time, segments);
    // The bang-bang move's configurations start the fixed point (thesis eq. 3.13).
    let d2 = req.displacement[1];
    let mut theta2: Vec<f64> = times
        .iter()
        .map(|&t| {
            let tau = t / req.move_time;
            let shape = if tau <= 0.5 {
                2.0 * tau * tau
            } else {
                1.0 - 2.0 * (1.0 - tau) * (1.0 - tau)
            };
            d2 * shape
        })
        .collect();
    let mut modes = super::modes::mode_table(robot, controller, &theta2)?;
    let mut iterations = 0;
    let mut change = f64::INFINITY;
    while iterations < MAX_ITERATIONS && change > THETA2_TOLERANCE {
        set_modes(
            req,
            modes.iter().map(|m| m.damped.to_vec()).collect(),
            per_segment,
        );
        let trajectory = designer.trajectory(req, progress)?;
        let along = move_modes(robot, controller, &trajectory, &times)?;
        change = along
            .iter()
            .zip(&theta2)
            .map(|(m, q)| (m.modes.theta2 - q).abs())
            .fold(0.0, f64::max);
        theta2 = along.iter().map(|m| m.modes.theta2).collect();
        modes = along.into_iter().map(|m| m.modes).collect();
        iterations += 1;
    }
    set_modes(
        req,
        modes.iter().map(|m| m.damped.to_vec()).collect(),
        per_segment,
    );
    Ok(Some(ResolvedModes {
        segments: modes
            .into_iter()
            .zip(times)
            .enumerate()
            .map(|(segment, (m, time))| SegmentModes {
                segment,
                time,
                theta2: m.theta2,
                modes: m.damped,
                damping_ratio: m.damping_ratio,
            })
            .collect(),
        iterations,
        theta2_change: change,
        converged: change <= THETA2_TOLERANCE,
    }))
}

fn set_modes(req: &mut DesignRequest, lists: Vec<Vec<f64>>, per_segment: bool) {
    req.modes = if per_segment {
        Modes::PerSegment(lists)
    } else {
        Modes::Shared(lists.into_iter().next().unwrap_or_default())
    };
}
