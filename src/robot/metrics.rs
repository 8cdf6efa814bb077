//! End-effector kinematics and the residual-vibration metrics (thesis §4.2, eq. 4.8–4.11;
//! docs/method.md §4.3, §6). Positions, torques and tracking errors are accumulated sample by
//! sample; the end-point acceleration is recorded (two numbers a control sample) so that the
//! accelerometers' bandwidth can be applied zero-phase over the whole record before a_rv,
//! t_s and `settled` read it: a causal filter would carry the end of the in-move motion
//! into the residual window (docs/method.md §6).

use serde::{Deserialize, Serialize};

use super::sensors::zero_phase_low_pass;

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
/// (φ1 = θ1, φ2 = θ1 + θ2), R (φ̈ [−sin φ, cos φ] − φ̇² [cos φ, sin φ]) (docs/method.md §4.3; the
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

/// Which end-point acceleration the acceleration metrics (`a_rv`, `settling_time`,
/// `settled`, `peak_end_effector_acceleration`) read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum AccelerationSignal {
    /// The exact p̈ of the planar kinematics (no accelerometer model).
    Exact,
    /// The exact p̈, each component low-passed forward and backward at the accelerometer
    /// bandwidth (zero phase, docs/method.md §6), then |·|; the move and the residual window are
    /// filtered apart, so no in-move motion reaches the residual window.
    ZeroPhaseLowPass,
}

/// The metrics of one simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Metrics {
    /// Peak-to-peak |p̈| over the residual window, command end to simulation end (m/s²),
    /// thesis eq. 4.9–4.10; |p̈| as `acceleration_signal` says.
    pub a_rv: f64,
    /// Largest end-point distance from the target end point over the residual window (m),
    /// thesis eq. 4.11.
    pub delta_xy: f64,
    /// Largest |θ_link − target| over the residual window, per link (rad).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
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
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub peak_torque: [f64; 2],
    /// Time during which each motor's computed torque exceeded its limit (s).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub saturated_time: [f64; 2],
    /// Largest |θ_M,d − θ_M| per motor over the whole simulation (rad).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub tracking_error_max: [f64; 2],
    /// RMS of θ_M,d − θ_M per motor over the whole simulation (rad).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub tracking_error_rms: [f64; 2],
    /// θ_M,d − θ_M per motor at the end (rad).
    #[cfg_attr(feature = "openapi", schema(min_items = 2, max_items = 2))]
    pub final_tracking_error: [f64; 2],
    /// Largest |p̈| over the whole simulation (m/s²).
    pub peak_end_effector_acceleration: f64,
    /// The signal of the acceleration metrics: `exact` or `zero_phase_low_pass`.
    pub acceleration_signal: AccelerationSignal,
    /// The bandwidth of that signal (Hz): the accelerometers'
    /// (`simulation.accelerometer_bandwidth_hz`), `null` for the exact p̈.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub acceleration_bandwidth_hz: Option<f64>,
}

/// One control sample, as the metrics see it.
pub(crate) struct Sample {
    pub t: f64,
    pub link_angle: [f64; 2],
    pub end_effector: [f64; 2],
    /// The exact p̈ (m/s²).
    pub acceleration: [f64; 2],
    pub tracking_error: [f64; 2],
    pub torque: [f64; 2],
    pub over_limit: [bool; 2],
    /// Which of θ1, θ2, θ4 (the coordinates M couples to the links) stick (Karnopp) over
    /// the step from this sample.
    pub coupled_stuck: [bool; 3],
}

/// Running maxima and sums over the samples, and the record of p̈.
pub(crate) struct Accumulator {
    command_end: f64,
    period: f64,
    tolerance: f64,
    target_link: [f64; 2],
    target_point: [f64; 2],
    /// Index of the first sample of the residual window (the command-end sample).
    residual_start: Option<usize>,
    /// The exact p̈ of every sample, per component (m/s²).
    acceleration: [Vec<f64>; 2],
    /// The samples at which a link or motor 2 sticks or breaks away (its stuck state differs
    /// from the previous sample's): the link accelerations, and p̈, step there.
    link_events: Vec<usize>,
    coupled_stuck: [bool; 3],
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
        samples: usize,
    ) -> Self {
        Accumulator {
            command_end,
            period,
            tolerance,
            target_link,
            target_point: end_effector_position(link_length, target_link),
            residual_start: None,
            acceleration: [Vec::with_capacity(samples), Vec::with_capacity(samples)],
            link_events: Vec::new(),
            coupled_stuck: [false; 3],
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
                acceleration_signal: AccelerationSignal::Exact,
                acceleration_bandwidth_hz: None,
            },
            squared_error: [0.0; 2],
            samples: 0,
        }
    }

    #[inline]
    pub(crate) fn push(&mut self, s: &Sample) {
        let m = &mut self.metrics;
        self.acceleration[0].push(s.acceleration[0]);
        self.acceleration[1].push(s.acceleration[1]);
        if self.samples > 0 && s.coupled_stuck != self.coupled_stuck {
            self.link_events.push(self.samples);
        }
        self.coupled_stuck = s.coupled_stuck;
        self.samples += 1;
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
        self.residual_start.get_or_insert(self.samples - 1);
        let dx = s.end_effector[0] - self.target_point[0];
        let dy = s.end_effector[1] - self.target_point[1];
        m.delta_xy = m.delta_xy.max(dx.hypot(dy));
        for i in 0..2 {
            m.link_deviation[i] =
                m.link_deviation[i].max((s.link_angle[i] - self.target_link[i]).abs());
        }
    }

    /// The metrics, and |p̈| of every sample as they read it: the exact p̈, or with
    /// `bandwidth_hz` its components low-passed zero-phase (docs/validation.md §1) over each
    /// stretch between the command end and the link events (stick or breakaway of θ1, θ2,
    /// θ4).
    pub(crate) fn finish(
        mut self,
        bandwidth_hz: Option<f64>,
        sample_rate: f64,
    ) -> (Metrics, Vec<f64>) {
        let [mut ax, mut ay] = self.acceleration;
        if let Some(f) = bandwidth_hz {
            // The move and the residual window are filtered apart, so that neither the
            // filter's lag nor its (symmetric) smoothing carries the end of the in-move
            // acceleration past the command end; and so is each stretch between two link
            // events (a link or motor 2, coupled to link 1 by m14, sticks or breaks away),
            // where p̈ steps (a stop is instantaneous): across a step the
            // band-limited filter rings (Gibbs), up to +6.7 % on a_rv of `l1` ρ = 0.5,
            // which is the filter's, not the machine's. Only an isolated event splits (one
            // cut-off period clear of its neighbours): a burst of events (torque chatter
            // making the links stick and slip every few samples) is what the bandwidth is
            // there to smooth, and stretches of a few samples could not be filtered at all.
            let gap = (sample_rate / f).ceil() as usize;
            let mut splits = isolated(&self.link_events, gap);
            splits.extend(self.residual_start);
            splits.sort_unstable();
            splits.dedup();
            for c in [&mut ax, &mut ay] {
                let mut from = 0;
                for &to in splits.iter().chain([&c.len()]) {
                    zero_phase_low_pass(&mut c[from..to], f, sample_rate);
                    from = to;
                }
            }
            self.metrics.acceleration_signal = AccelerationSignal::ZeroPhaseLowPass;
            self.metrics.acceleration_bandwidth_hz = Some(f);
        }
        let magnitude: Vec<f64> = ax.iter().zip(&ay).map(|(x, y)| x.hypot(*y)).collect();
        let m = &mut self.metrics;
        m.peak_end_effector_acceleration = magnitude.iter().copied().fold(0.0, f64::max);
        if let Some(start) = self.residual_start {
            let residual = &magnitude[start..];
            let (lo, hi) = residual
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &a| {
                    (lo.min(a), hi.max(a))
                });
            m.a_rv = hi - lo;
            // The last sample above the tolerance, in time after the command end.
            let t0 = start as f64 * self.period;
            let offset = (t0 - self.command_end).max(0.0);
            match residual.iter().rposition(|&a| a > self.tolerance) {
                Some(k) => {
                    m.settling_time = offset + k as f64 * self.period;
                    m.settled = k + 1 < residual.len();
                }
                None => {
                    m.settling_time = 0.0;
                    m.settled = true;
                }
            }
        }
        let n = self.samples.max(1) as f64;
        m.tracking_error_rms = self.squared_error.map(|s| (s / n).sqrt());
        (self.metrics, magnitude)
    }
}

/// The events of `events` (increasing sample indices) at least `gap` samples from both
/// neighbours.
fn isolated(events: &[usize], gap: usize) -> Vec<usize> {
    (0..events.len())
        .filter(|&j| {
            let before = j == 0 || events[j] - events[j - 1] >= gap;
            let after = j + 1 == events.len() || events[j + 1] - events[j] >= gap;
            before && after
        })
        .map(|j| events[j])
        .collect()
}
