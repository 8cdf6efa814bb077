//! The controller's view of the robot (thesis §4.1, §4.3; SPEC §4.1): four incremental
//! encoders, velocities by backward difference through a 4th-order Butterworth low-pass,
//! each effect switchable.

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
pub(crate) struct Butterworth4 {
    sections: [Biquad; 2],
}

impl Butterworth4 {
    pub(crate) fn new(cutoff_hz: f64, sample_rate: f64) -> Self {
        let q = |k: f64| 1.0 / (2.0 * (PI * (2.0 * k + 1.0) / 8.0).cos());
        Butterworth4 {
            sections: [
                Biquad::low_pass(cutoff_hz, sample_rate, q(0.0)),
                Biquad::low_pass(cutoff_hz, sample_rate, q(1.0)),
            ],
        }
    }

    #[inline]
    pub(crate) fn process(&mut self, x: f64) -> f64 {
        let y = self.sections[0].process(x);
        self.sections[1].process(y)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Magnitude of the filter's response at `f` Hz, from its impulse response.
    fn gain(cutoff: f64, fs: f64, f: f64) -> f64 {
        let mut filter = Butterworth4::new(cutoff, fs);
        let (mut re, mut im) = (0.0, 0.0);
        for n in 0..20000 {
            let h = filter.process(if n == 0 { 1.0 } else { 0.0 });
            let phase = 2.0 * PI * f * n as f64 / fs;
            re += h * phase.cos();
            im -= h * phase.sin();
        }
        re.hypot(im)
    }

    #[test]
    fn butterworth_has_unit_dc_gain_and_minus_3_db_at_cutoff() {
        assert!((gain(60.0, 2000.0, 0.0) - 1.0).abs() < 1e-9);
        assert!((gain(60.0, 2000.0, 60.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
        // 4th order: −80 dB/decade; the bilinear map makes it steeper still near Nyquist.
        assert!(gain(60.0, 2000.0, 600.0) < 1.1e-4);
        // Maximally flat: at half the cut-off the gain is 1/√(1 + (f/fc)^8) (prewarped).
        let w = (PI * 30.0 / 2000.0).tan() / (PI * 60.0 / 2000.0).tan();
        let expected = 1.0 / (1.0 + w.powi(8)).sqrt();
        assert!((gain(60.0, 2000.0, 30.0) - expected).abs() < 1e-9);
    }
}
