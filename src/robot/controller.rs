//! The computed-torque controller (thesis eq. 2.31–2.33; docs/method.md §4.1) and the torque path
//! to the motors: saturation at the limits and the DAC.

use super::model::Plant;
use super::params::{ControllerParams, RobotParams};
use crate::limits::Valid;

/// The desired motor motion at one control sample (rad, rad/s, rad/s²).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Desired {
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    pub acceleration: [f64; 2],
}

/// The torque of one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Command {
    /// What reaches the motors (N m), after saturation and the DAC.
    pub applied: [f64; 2],
    /// Whether the computed torque exceeded the motor's limit.
    pub over_limit: [bool; 2],
}

#[derive(Debug, Clone)]
pub(crate) struct Controller {
    /// The controller's own copy of the model: the plant's, with the variant's factors.
    model: Plant,
    viscous_factor: f64,
    coulomb_factor: f64,
    kp: [f64; 2],
    kv: [f64; 2],
    limit: [f64; 2],
    saturation: bool,
    /// DAC step per motor (N m), `None` without the DAC.
    dac_step: Option<[f64; 2]>,
}

impl Controller {
    pub(crate) fn new(robot: Valid<&RobotParams>, params: &ControllerParams) -> Self {
        let (viscous_factor, coulomb_factor) = params.model.factors();
        // A bipolar DAC of `bits` bits spans ±full scale = ±torque limit in 2^bits codes.
        let levels = 2f64.powi(params.dac_bits as i32 - 1);
        Controller {
            model: Plant::new(robot),
            viscous_factor,
            coulomb_factor,
            kp: params.kp,
            kv: params.kv,
            limit: robot.torque_limit,
            saturation: params.saturation,
            dac_step: params.dac.then(|| robot.torque_limit.map(|l| l / levels)),
        }
    }

    /// T = sat(T_mb + T_sb) from the measured angles `q` and velocities `w`:
    /// T_mb = C_H θ̇ + D_M + K_S (θ_M/r² − θ_L/r) (eq. 2.31),
    /// T_sb = M3 (θ̈_M,d + Kv (θ̇_M,d − θ̇_M) + Kp (θ_M,d − θ_M)) (eq. 2.32).
    #[inline]
    pub(crate) fn command(&self, q: &[f64; 4], w: &[f64; 4], desired: &Desired) -> Command {
        let viscous = self.model.motor_viscous_torque(w);
        let coulomb = self.model.motor_coulomb_torque(w);
        let spring = self.model.motor_spring_torque(q);
        let inertia = self.model.motor_inertia();
        let mut applied = [0.0; 2];
        let mut over_limit = [false; 2];
        for m in 0..2 {
            let model_based =
                self.viscous_factor * viscous[m] + self.coulomb_factor * coulomb[m] + spring[m];
            let servo = inertia[m]
                * (desired.acceleration[m]
                    + self.kv[m] * (desired.velocity[m] - w[2 + m])
                    + self.kp[m] * (desired.position[m] - q[2 + m]));
            let mut torque = model_based + servo;
            over_limit[m] = torque.abs() > self.limit[m];
            if self.saturation {
                torque = torque.clamp(-self.limit[m], self.limit[m]);
            }
            if let Some(step) = self.dac_step {
                torque = (torque / step[m]).round() * step[m];
                if self.saturation {
                    // The top code is one step below full scale.
                    torque = torque.min(self.limit[m] - step[m]);
                }
            }
            applied[m] = torque;
        }
        Command {
            applied,
            over_limit,
        }
    }
}
