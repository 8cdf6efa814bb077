//! Configuration-dependent natural frequencies (thesis §2.5, eq. 2.35–2.41; docs/method.md §4.2):
//! the closed loop linearised at rest at θ2, its 8×8 state matrix, and its two link modes.

use nalgebra::{Matrix4, SMatrix, Schur};
use serde::{Deserialize, Serialize};

use crate::limits::Valid;
use crate::shaping::MotorTrajectory;

use super::error::RobotError;
use super::model::Plant;
use super::params::{ControllerParams, RobotParams};
use super::trajectory;

/// The two link modes at one configuration, lower frequency first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LinkModes {
    /// Link 2 angle relative to link 1 (rad).
    pub theta2: f64,
    /// Damped frequencies Im λ (rad/s).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub damped: [f64; 2],
    /// Undamped frequencies |λ| (rad/s).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub undamped: [f64; 2],
    /// Damping ratios −Re λ / |λ|.
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub damping_ratio: [f64; 2],
}

/// The link modes at each θ2, columnar (what `GET /api/modes` and `cmdshape modes` send):
/// `damped[i][k]` is mode i + 1 at `theta2[k]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ModeTable {
    /// Link 2 angle (rad).
    pub theta2: Vec<f64>,
    /// Damped frequencies (rad/s), mode 1 then mode 2.
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub damped: [Vec<f64>; 2],
    /// Undamped frequencies (rad/s).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub undamped: [Vec<f64>; 2],
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub damping_ratio: [Vec<f64>; 2],
}

impl ModeTable {
    /// The columns of rows of [`mode_table`].
    pub fn from_rows(rows: &[LinkModes]) -> Self {
        let col = |f: &dyn Fn(&LinkModes) -> [f64; 2]| -> [Vec<f64>; 2] {
            [
                rows.iter().map(|m| f(m)[0]).collect(),
                rows.iter().map(|m| f(m)[1]).collect(),
            ]
        };
        ModeTable {
            theta2: rows.iter().map(|m| m.theta2).collect(),
            damped: col(&|m| m.damped),
            undamped: col(&|m| m.undamped),
            damping_ratio: col(&|m| m.damping_ratio),
        }
    }
}

/// The link modes of a planned move at one instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MoveModes {
    /// Time in the move (s).
    pub time: f64,
    #[serde(flatten)]
    pub modes: LinkModes,
}

/// Convergence tolerance and iteration cap of the Schur iteration (bounded, for a server).
const SCHUR_EPS: f64 = 1e-13;
const SCHUR_MAX_ITERATIONS: usize = 10_000;

/// A = [[0, I], [−M_lin⁻¹ K_lin, −M_lin⁻¹ C_lin]] at `theta2` (thesis eq. 2.41; docs/method.md
/// §4.2): C_lin and K_lin are C and K with rows 3–4 replaced by the closed-loop motor rows
/// m_ii Kv and m_ii Kp (eq. 2.39–2.40); M_lin = M(θ2), symmetric, with m14 at (1,4) and
/// (4,1). The controller cancels only M3 = diag(m33, m44), so the plant's m14 θ̈1 stays in
/// the motor-2 row of the closed loop. Eq. 2.36 prints m14 at (1,4) alone; that shifts ω2
/// by 0.2 % at θ2 = 0, away from both the simulated robot and the independent values of
/// `tests/data/reference_values.json`, which this matrix reproduces to 1e-12 (docs/method.md
/// §4.2).
pub fn state_matrix(
    robot: Valid<&RobotParams>,
    controller: &ControllerParams,
    theta2: f64,
) -> SMatrix<f64, 8, 8> {
    let plant = Plant::new(robot);
    let m = plant.mass_matrix(theta2);
    let mut c = plant.damping_matrix();
    let mut k = plant.stiffness_matrix();
    let closed_loop = [
        (robot.m33(), controller.kv[0], controller.kp[0]),
        (robot.m44(), controller.kv[1], controller.kp[1]),
    ];
    for (motor, (inertia, kv, kp)) in closed_loop.into_iter().enumerate() {
        let row = 2 + motor;
        for col in 0..4 {
            c[(row, col)] = 0.0;
            k[(row, col)] = 0.0;
        }
        c[(row, row)] = inertia * kv;
        k[(row, row)] = inertia * kp;
    }
    // M is positive definite whenever RobotParams::validate passes.
    let m_inv = m.try_inverse().unwrap_or_else(Matrix4::zeros);
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    a.fixed_view_mut::<4, 4>(0, 4)
        .copy_from(&Matrix4::identity());
    a.fixed_view_mut::<4, 4>(4, 0).copy_from(&(-m_inv * k));
    a.fixed_view_mut::<4, 4>(4, 4).copy_from(&(-m_inv * c));
    a
}

/// The two link modes at `theta2`: of the eigenvalues of [`state_matrix`], the two
/// oscillatory pairs with the lowest damping ratio (the motor loop's poles are near
/// critically damped), reported lower frequency first.
pub fn link_modes(
    robot: &RobotParams,
    controller: &ControllerParams,
    theta2: f64,
) -> Result<LinkModes, RobotError> {
    let robot = Valid::new(robot)?;
    controller.validate()?;
    modes_at(robot, controller, theta2, "theta2")
}

fn modes_at(
    robot: Valid<&RobotParams>,
    controller: &ControllerParams,
    theta2: f64,
    field: &str,
) -> Result<LinkModes, RobotError> {
    if !(theta2.is_finite() && theta2.abs() <= 1e3) {
        return Err(RobotError::invalid(
            field,
            theta2,
            "a finite angle in [-1000, 1000] rad",
        ));
    }
    let failed = |reason: &str| RobotError::ModesFailed {
        theta2,
        reason: reason.into(),
    };
    let a = state_matrix(robot, controller, theta2);
    let schur = Schur::try_new(a, SCHUR_EPS, SCHUR_MAX_ITERATIONS)
        .ok_or_else(|| failed("the Schur iteration did not converge"))?;
    let mut pairs: Vec<(f64, f64, f64)> = schur
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.im > 1e-9 * l.norm())
        .map(|l| (-l.re / l.norm(), l.im, l.norm()))
        .collect();
    if pairs.len() < 2 {
        return Err(failed("fewer than two oscillatory eigenvalue pairs"));
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    pairs.truncate(2);
    pairs.sort_by(|x, y| x.1.total_cmp(&y.1));
    Ok(LinkModes {
        theta2,
        damped: [pairs[0].1, pairs[1].1],
        undamped: [pairs[0].2, pairs[1].2],
        damping_ratio: [pairs[0].0, pairs[1].0],
    })
}

/// The link modes at each θ2 of `theta2` (thesis Fig. 2.4).
pub fn mode_table(
    robot: &RobotParams,
    controller: &ControllerParams,
    theta2: &[f64],
) -> Result<Vec<LinkModes>, RobotError> {
    let robot = Valid::new(robot)?;
    controller.validate()?;
    theta2
        .iter()
        .enumerate()
        .map(|(i, &q)| modes_at(robot, controller, q, &format!("theta2[{i}]")))
        .collect()
}

/// The mid-times of the `segments` equal segments of a move of `move_time` s: where
/// Beazel's segmented versine evaluates each segment's modes (docs/method.md §1.2).
pub fn segment_mid_times(move_time: f64, segments: usize) -> Vec<f64> {
    (0..segments)
        .map(|s| (s as f64 + 0.5) * move_time / segments as f64)
        .collect()
}

/// The link modes along a planned move: at each of `times`, the configuration θ2 of the
/// links at rest on the desired motors (θ2 = θ4,d / r), and its modes.
pub fn move_modes(
    robot: &RobotParams,
    controller: &ControllerParams,
    trajectory: &MotorTrajectory,
    times: &[f64],
) -> Result<Vec<MoveModes>, RobotError> {
    let robot = Valid::new(robot)?;
    controller.validate()?;
    trajectory::validate(trajectory, "trajectory")?;
    times
        .iter()
        .enumerate()
        .map(|(i, &time)| {
            if !(time.is_finite() && time >= 0.0) {
                return Err(RobotError::invalid(
                    format!("times[{i}]"),
                    time,
                    "a finite time >= 0 s",
                ));
            }
            let theta2 = trajectory::desired_at(trajectory, time).position[1] / robot.gear_ratio;
            let modes = modes_at(robot, controller, theta2, &format!("times[{i}]"))?;
            Ok(MoveModes { time, modes })
        })
        .collect()
}
