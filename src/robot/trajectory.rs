//! Checking a desired motor trajectory and sampling it at the controller's instants.

use crate::shaping::MotorTrajectory;

use super::controller::Desired;
use super::error::RobotError;
use super::params::defaults;

/// Motors of the robot, so columns of a trajectory.
const MOTORS: usize = 2;
/// Largest |value| accepted in a trajectory (rad, rad/s, rad/s²).
const VALUE_MAX: f64 = 1e6;

/// Check a trajectory: two motors, every column as long as `t`, all finite, `t` strictly
/// increasing from 0. `prefix` is the request path (`trajectory`).
pub(crate) fn validate(traj: &MotorTrajectory, prefix: &str) -> Result<(), RobotError> {
    let n = traj.t.len();
    if !(2..=defaults::TRAJECTORY_SAMPLES_MAX).contains(&n) {
        return Err(RobotError::invalid(
            format!("{prefix}.t"),
            format!("{n} samples"),
            format!("2..={} samples", defaults::TRAJECTORY_SAMPLES_MAX),
        ));
    }
    if traj.t[0].abs() > 1e-12 {
        return Err(RobotError::invalid(
            format!("{prefix}.t[0]"),
            traj.t[0],
            "0 (a trajectory starts at t = 0)",
        ));
    }
    for k in 1..n {
        if !(traj.t[k].is_finite() && traj.t[k] > traj.t[k - 1]) {
            return Err(RobotError::invalid(
                format!("{prefix}.t[{k}]"),
                traj.t[k],
                format!(
                    "a finite time greater than t[{}] = {}",
                    k - 1,
                    traj.t[k - 1]
                ),
            ));
        }
    }
    for (name, columns) in [
        ("acceleration", &traj.acceleration),
        ("velocity", &traj.velocity),
        ("position", &traj.position),
    ] {
        if columns.len() != MOTORS {
            return Err(RobotError::invalid(
                format!("{prefix}.{name}"),
                format!("{} columns", columns.len()),
                format!("{MOTORS} columns, one per motor"),
            ));
        }
        for (m, column) in columns.iter().enumerate() {
            if column.len() != n {
                return Err(RobotError::invalid(
                    format!("{prefix}.{name}[{m}]"),
                    format!("{} samples", column.len()),
                    format!("{n} samples, as many as t"),
                ));
            }
            if let Some(k) = column
                .iter()
                .position(|v| !(v.is_finite() && v.abs() <= VALUE_MAX))
            {
                return Err(RobotError::invalid(
                    format!("{prefix}.{name}[{m}][{k}]"),
                    column[k],
                    format!("a finite number in [-{VALUE_MAX:e}, {VALUE_MAX:e}]"),
                ));
            }
        }
    }
    Ok(())
}

/// The desired motion at `t`: linear interpolation between samples (exact at a sample, up
/// to a nanosecond of clock mismatch); after the last sample, at rest at the final position.
pub(crate) fn desired_at(traj: &MotorTrajectory, t: f64) -> Desired {
    let n = traj.t.len();
    let end = traj.t[n - 1];
    const CLOCK: f64 = 1e-9;
    let pick = |column: &[Vec<f64>], k: usize| [column[0][k], column[1][k]];
    if t >= end - CLOCK {
        if t <= end + CLOCK {
            return Desired {
                position: pick(&traj.position, n - 1),
                velocity: pick(&traj.velocity, n - 1),
                acceleration: pick(&traj.acceleration, n - 1),
            };
        }
        return Desired {
            position: pick(&traj.position, n - 1),
            ..Desired::default()
        };
    }
    // First sample after t (within the clock tolerance), so k ≥ 1.
    let k = traj.t.partition_point(|&s| s <= t + CLOCK).max(1);
    if (traj.t[k - 1] - t).abs() <= CLOCK {
        return Desired {
            position: pick(&traj.position, k - 1),
            velocity: pick(&traj.velocity, k - 1),
            acceleration: pick(&traj.acceleration, k - 1),
        };
    }
    let u = (t - traj.t[k - 1]) / (traj.t[k] - traj.t[k - 1]);
    let lerp = |column: &[Vec<f64>]| {
        [0, 1].map(|m| column[m][k - 1] + u * (column[m][k] - column[m][k - 1]))
    };
    Desired {
        position: lerp(&traj.position),
        velocity: lerp(&traj.velocity),
        acceleration: lerp(&traj.acceleration),
    }
}
