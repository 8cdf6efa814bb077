//! End-effector kinematics and the residual-vibration metrics (thesis §4.2, eq. 4.8–4.11;
//! SPEC §4.3), accumulated sample by sample so a long simulation keeps no buffers.

use serde::{Deserialize, Serialize};

/// End-point position p = R1 [cos θ1, sin θ1] + R2 [cos(θ1+θ2), sin(θ1+θ2)] (m).
pub fn end_effector_position(link_length: [f64; 2], theta: [f64; 2]) -> [f64; 2] {
    let [r1, r2] = link_length;
    let phi = theta[0] + theta[1];
    [
        r1 * theta[0].cos() + r2 * phi.cos(),
        r1 * theta[0].sin() + r2 * phi.sin(),
    ]
}

/// End-point acceleration p̈ (m/s²), exact planar kinematics: for each link angle φ
/// (φ1 = θ1, φ2 = θ1 + θ2), R (φ̈ [−sin φ, cos φ] − φ̇² [cos φ, sin φ]) (SPEC §4.3; the
/// frame of thesis eq. 4.8 has a sign typo, and |p̈| does not depend on the frame).
pub fn end_effector_acceleration(
    link_length: [f64; 2],
    theta: [f64; 2],
    velocity: [f64; 2],
    acceleration: [f64; 2],
) -> [f64; 2] {
    let phi = [theta[0], theta[0] + theta[1]];
    let dphi = [velocity[0], velocity[0] + velocity[1]];
    let ddphi = [acceleration[0], acceleration[0] + acceleration[1]];
    let mut a = [0.0; 2];
    for i in 0..2 {
        let (s, c) = phi[i].sin_cos();
        a[0] += link_length[i] * (-ddphi[i] * s - dphi[i] * dphi[i] * c);
        a[1] += link_length[i] * (ddphi[i] * c - dphi[i] * dphi[i] * s);
    }
    a
}

/// The metrics of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Peak-to-peak |p̈| over the residual window, command end to simulation end (m/s²),
    /// thesis eq. 4.9–4.10; |p̈| as measured, through the accelerometer bandwidth.
    pub a_rv: f64,
    /// Largest end-point distance from the target end point over the residual window (m),
    /// thesis eq. 4.11.
    pub delta_xy: f64,
    /// Largest |θ_link − target| over the residual window, per link (rad).
    pub link_deviation: [f64; 2],
    /// Time after command end at which |p̈| last exceeds `settling_tolerance` (s); 0 if it
    /// never does.
    pub settling_time: f64,
    /// The tolerance of `settling_time` (m/s²).
    pub settling_tolerance: f64,
    /// False if |p̈| still exceeds the tolerance at the last sample (then `settling_time`
    /// is only a lower bound).
    pub settled: bool,
    /// Largest |T| applied to each motor (N m).
    pub peak_torque: [f64; 2],
    /// Time during which each motor's computed torque exceeded its limit (s).
    pub saturated_time: [f64; 2],
    /// Largest |θ_M,d − θ_M| per motor over the whole simulation (rad).
    pub tracking_error_max: [f64; 2],
    /// RMS of θ_M,d − θ_M per motor over the whole simulation (rad).
    pub tracking_error_rms: [f64; 2],
    /// θ_M,d − θ_M per motor at the end (rad).
    pub final_tracking_error: [f64; 2],
    /// Largest |p̈| over the whole simulation (m/s²).
    pub peak_end_effector_acceleration: f64,
}

/// One control sample, as the metrics see it.
pub(crate) struct Sample {
    pub t: f64,
    pub link_angle: [f64; 2],
    pub end_effector: [f64; 2],
    pub acceleration: f64,
    pub tracking_error: [f64; 2],
    pub torque: [f64; 2],
    pub over_limit: [bool; 2],
}

/// Running maxima and sums over the samples.
pub(crate) struct Accumulator {
    command_end: f64,
    period: f64,
    tolerance: f64,
    target_link: [f64; 2],
    target_point: [f64; 2],
    residual_max: f64,
    residual_min: f64,
    residual_samples: usize,
    metrics: Metrics,
    squared_error: [f64; 2],
    samples: usize,
}

impl Accumulator {
    pub(crate) fn new(
        command_end: f64,
        period: f64,
        tolerance: f64,
        target_link: [f64; 2],
        link_length: [f64; 2],
    ) -> Self {
        Accumulator {
            command_end,
            period,
            tolerance,
            target_link,
            target_point: end_effector_position(link_length, target_link),
            residual_max: f64::NEG_INFINITY,
            residual_min: f64::INFINITY,
            residual_samples: 0,
            metrics: Metrics {
                a_rv: 0.0,
                delta_xy: 0.0,
                link_deviation: [0.0; 2],
                settling_time: 0.0,
                settling_tolerance: tolerance,
                settled: true,
                peak_torque: [0.0; 2],
                saturated_time: [0.0; 2],
                tracking_error_max: [0.0; 2],
                tracking_error_rms: [0.0; 2],
                final_tracking_error: [0.0; 2],
                peak_end_effector_acceleration: 0.0,
            },
            squared_error: [0.0; 2],
            samples: 0,
        }
    }

    #[inline]
    pub(crate) fn push(&mut self, s: &Sample) {
        let m = &mut self.metrics;
        self.samples += 1;
        m.peak_end_effector_acceleration = m.peak_end_effector_acceleration.max(s.acceleration);
        for i in 0..2 {
            m.peak_torque[i] = m.peak_torque[i].max(s.torque[i].abs());
            if s.over_limit[i] {
                m.saturated_time[i] += self.period;
            }
            m.tracking_error_max[i] = m.tracking_error_max[i].max(s.tracking_error[i].abs());
            self.squared_error[i] += s.tracking_error[i] * s.tracking_error[i];
        }
        m.final_tracking_error = s.tracking_error;
        // The command-end sample belongs to the residual window (clock tolerance 1 ns).
        if s.t < self.command_end - 1e-9 {
            return;
        }
        self.residual_samples += 1;
        self.residual_max = self.residual_max.max(s.acceleration);
        self.residual_min = self.residual_min.min(s.acceleration);
        let dx = s.end_effector[0] - self.target_point[0];
        let dy = s.end_effector[1] - self.target_point[1];
        m.delta_xy = m.delta_xy.max(dx.hypot(dy));
        for i in 0..2 {
            m.link_deviation[i] =
                m.link_deviation[i].max((s.link_angle[i] - self.target_link[i]).abs());
        }
        m.settled = s.acceleration <= self.tolerance;
        if !m.settled {
            m.settling_time = (s.t - self.command_end).max(0.0);
        }
    }

    pub(crate) fn finish(mut self) -> Metrics {
        if self.residual_samples > 0 {
            self.metrics.a_rv = self.residual_max - self.residual_min;
        }
        let n = self.samples.max(1) as f64;
        self.metrics.tracking_error_rms = self.squared_error.map(|s| (s / n).sqrt());
        self.metrics
    }
}
