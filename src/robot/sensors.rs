//! The controller's view of the robot (thesis §4.1, §4.3; docs/method.md §4.1): four incremental
//! encoders, velocities by backward difference through a 4th-order Butterworth low-pass,
//! each effect switchable; and the accelerometers' bandwidth, applied zero-phase over the
//! record (docs/method.md §6) so the residual metrics carry no lag.

use std::f64::consts::PI;

use super::model::State;
use super::params::{ControllerParams, VelocityEstimate};

/// Below this a filter state is zero (see [`Biquad::process`]).
const TINY: f64 = 1e-100;

/// One biquad section, transposed direct form II.
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    z1: f64,
    z2: f64,
}

impl Biquad {
    /// A 2nd-order low-pass of quality `q` at `cutoff_hz`, bilinear transform with the
    /// cut-off prewarped so the digital filter is −3 dB exactly there.
    fn low_pass(cutoff_hz: f64, sample_rate: f64, q: f64) -> Self {
        let k = (PI * cutoff_hz / sample_rate).tan();
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b0 = k * k * norm;
        Biquad {
            b0,
            b1: 2.0 * b0,
            b2: b0,
            a1: 2.0 * (k * k - 1.0) * norm,
            a2: (1.0 - k / q + k * k) * norm,
            z1: 0.0,
            z2: 0.0,
        }
    }

    /// The section at rest under a constant input `x` (output `x`: unit DC gain,
    /// b0 + b1 + b2 = 1 + a1 + a2).
    fn settle(&mut self, x: f64) {
        self.z1 = x * (1.0 - self.b0);
        self.z2 = x * (self.b2 - self.a2);
    }

    /// One sample through the section. A state that has decayed below 1e-100 is flushed to
    /// zero: a filter at rest (a still encoder gives exact zeros) would otherwise decay into
    /// subnormal numbers, whose arithmetic is ~100× slower.
    #[inline]
    fn process(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.z1;
        self.z1 = self.b1 * x - self.a1 * y + self.z2;
        self.z2 = self.b2 * x - self.a2 * y;
        for z in [&mut self.z1, &mut self.z2] {
            if z.abs() < TINY {
                *z = 0.0;
            }
        }
        y
    }
}

/// A 4th-order Butterworth low-pass as two cascaded biquads (pole pairs at π/8 and 3π/8
/// from the real axis: Q = 1/(2 cos(π/8)) and 1/(2 cos(3π/8))), designed for the sample
/// rate by the bilinear transform. Starts at rest (zero input history).
#[derive(Debug, Clone, Copy)]
pub struct Butterworth4 {
    sections: [Biquad; 2],
}

impl Butterworth4 {
    /// The filter of `cutoff_hz` at `sample_rate` (Hz), at rest.
    pub fn new(cutoff_hz: f64, sample_rate: f64) -> Self {
        let q = |k: f64| 1.0 / (2.0 * (PI * (2.0 * k + 1.0) / 8.0).cos());
        Butterworth4 {
            sections: [
                Biquad::low_pass(cutoff_hz, sample_rate, q(0.0)),
                Biquad::low_pass(cutoff_hz, sample_rate, q(1.0)),
            ],
        }
    }

    #[inline]
    /// The filtered sample of `x`, the next input.
    pub fn process(&mut self, x: f64) -> f64 {
        let y = self.sections[0].process(x);
        self.sections[1].process(y)
    }

    /// The filter at rest under a constant input `x`, as if it had always seen `x`.
    fn settle(&mut self, x: f64) {
        for s in &mut self.sections {
            s.settle(x);
        }
    }
}

/// Samples of padding per end in [`zero_phase_low_pass`], in periods of the cut-off: the
/// 4th-order Butterworth's impulse response has decayed below 1e-4 of its peak after 4.
const PAD_CUTOFF_PERIODS: f64 = 4.0;

/// Zero-phase low-pass of one stretch of a record (docs/method.md §6): the 4th-order Butterworth of
/// [`Butterworth4::new`] run forward, then backward over the result (Gustafsson's
/// forward–backward filtering, MATLAB/SciPy `filtfilt`). The phases cancel, so nothing is
/// delayed; the magnitude is |H(f)|², −6 dB at `cutoff_hz` and 1 − (f/f_c)⁸ below it.
///
/// Only `x` is seen: each end is padded with its point reflection 2 x̂₀ − x_k
/// (PAD_CUTOFF_PERIODS periods of the cut-off, at most the stretch's length), and each pass
/// starts at rest on its first padded value, so the ends carry no start-up transient and
/// nothing from beyond them. The centre x̂₀ is the end value of a least-squares quadratic
/// over the half-period 1/(2 f_c) next to the end, not the end sample itself: a noisy end
/// sample (torque chatter) would otherwise pin the filtered end to its noise. For a smooth
/// stretch x̂₀ is the end value to the quadratic's error (~1e-3 of a 2.7 Hz mode at 20 Hz).
///
/// A stretch of fewer than 3 samples (too short for the quadratic) is left as it is.
pub fn zero_phase_low_pass(x: &mut [f64], cutoff_hz: f64, sample_rate: f64) {
    let n = x.len();
    if n < 3 {
        return;
    }
    let pad = ((PAD_CUTOFF_PERIODS * sample_rate / cutoff_hz).ceil() as usize).min(n - 1);
    let fit = ((0.5 * sample_rate / cutoff_hz).ceil() as usize).clamp(3, n);
    let first = end_value(x[..fit].iter().copied());
    let last = end_value(x[n - fit..].iter().rev().copied());
    let mut padded = Vec::with_capacity(n + 2 * pad);
    padded.extend((1..=pad).rev().map(|k| 2.0 * first - x[k]));
    padded.extend_from_slice(x);
    padded.extend((1..=pad).map(|k| 2.0 * last - x[n - 1 - k]));
    let mut filter = Butterworth4::new(cutoff_hz, sample_rate);
    filter.settle(padded[0]);
    for v in padded.iter_mut() {
        *v = filter.process(*v);
    }
    let mut filter = Butterworth4::new(cutoff_hz, sample_rate);
    filter.settle(padded[padded.len() - 1]);
    for v in padded.iter_mut().rev() {
        *v = filter.process(*v);
    }
    x.copy_from_slice(&padded[pad..pad + n]);
}

/// The value at k = 0 of the least-squares quadratic through the samples y_k, k = 0, 1, …
/// (at least 3): the normal equations in u = k / n, solved by Cramer's rule.
pub fn end_value(y: impl ExactSizeIterator<Item = f64>) -> f64 {
    let n = y.len() as f64;
    let (mut s, mut t) = ([0.0; 5], [0.0; 3]);
    for (k, v) in y.enumerate() {
        let u = k as f64 / n;
        let mut p = 1.0;
        for (i, si) in s.iter_mut().enumerate() {
            *si += p;
            if i < 3 {
                t[i] += p * v;
            }
            p *= u;
        }
    }
    let det3 = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let a = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    let mut a0 = a;
    for (row, ti) in a0.iter_mut().zip(t) {
        row[0] = ti;
    }
    det3(a0) / det3(a)
}

/// The four encoders and the velocity estimate.
#[derive(Debug, Clone)]
pub(crate) struct Sensors {
    /// Angle per count (rad), or `None` for exact angles.
    quantum: Option<f64>,
    /// The angles at power-on: incremental encoders count from there.
    origin: [f64; 4],
    velocity: VelocityEstimate,
    filters: [Butterworth4; 4],
    previous: [f64; 4],
    sample_rate: f64,
}

impl Sensors {
    /// Sensors powered on with the robot at rest at `x0`.
    pub(crate) fn new(params: &ControllerParams, x0: &State) -> Self {
        let origin = [x0[0], x0[1], x0[2], x0[3]];
        Sensors {
            quantum: params
                .quantization
                .then(|| 2.0 * PI / f64::from(params.encoder_counts)),
            origin,
            velocity: params.velocity,
            filters: [Butterworth4::new(params.filter_cutoff_hz, params.sample_rate); 4],
            previous: origin,
            sample_rate: params.sample_rate,
        }
    }

    /// Sample the angles and estimate the velocities (one call per control period).
    #[inline]
    pub(crate) fn measure(&mut self, x: &State) -> ([f64; 4], [f64; 4]) {
        let mut angle = [x[0], x[1], x[2], x[3]];
        if let Some(q) = self.quantum {
            for (a, o) in angle.iter_mut().zip(self.origin) {
                *a = o + ((*a - o) / q).floor() * q;
            }
        }
        let mut velocity = [x[4], x[5], x[6], x[7]];
        if self.velocity != VelocityEstimate::Exact {
            for i in 0..4 {
                let difference = (angle[i] - self.previous[i]) * self.sample_rate;
                velocity[i] = match self.velocity {
                    VelocityEstimate::Filtered => self.filters[i].process(difference),
                    _ => difference,
                };
            }
        }
        self.previous = angle;
        (angle, velocity)
    }
}
