//! The sensors' filters: zero phase, the end value, the Butterworth's gain.

use std::f64::consts::PI;

use cmdshape::robot::sensors::{Butterworth4, end_value, zero_phase_low_pass};

/// Forward–backward filtering has zero phase and the squared magnitude: a sinusoid
/// comes out unshifted, scaled by |H(f)|², and a constant passes exactly.
#[test]
fn zero_phase_filter_neither_delays_nor_distorts() {
    let (fs, fc) = (2000.0, 20.0);
    for f in [2.0, 10.0, 20.0] {
        let n = 8000;
        let mut x: Vec<f64> = (0..n)
            .map(|k| (2.0 * PI * f * k as f64 / fs).sin())
            .collect();
        zero_phase_low_pass(&mut x, fc, fs);
        let g = gain(fc, fs, f).powi(2);
        // Away from the ends (the padding is an approximation), sample by sample.
        for (k, y) in x.iter().enumerate().take(n - 1000).skip(1000) {
            let expected = g * (2.0 * PI * f * k as f64 / fs).sin();
            assert!(
                (y - expected).abs() < 1e-6,
                "f {f}: {y} vs {expected} at {k}"
            );
        }
    }
    let mut c = vec![0.37; 500];
    zero_phase_low_pass(&mut c, fc, fs);
    assert!(c.iter().all(|v| (v - 0.37).abs() < 1e-12));
    // A step at the middle is smoothed symmetrically: the half-way point stays there.
    let mut step: Vec<f64> = (0..2001)
        .map(|k| if k < 1000 { 0.0 } else { 1.0 })
        .collect();
    zero_phase_low_pass(&mut step, fc, fs);
    assert!(
        (step[1000] + step[999] - 1.0).abs() < 0.05,
        "{} {}",
        step[999],
        step[1000]
    );
    assert!(
        step[700].abs() < 1e-3 && (step[1300] - 1.0).abs() < 1e-3,
        "{} {}",
        step[700],
        step[1300]
    );
    // The ends: a smooth stretch keeps its end values, whatever lies beyond them.
    let ring = |k: usize| 0.3 * (16.7 * k as f64 / fs + 0.4).cos();
    let mut x: Vec<f64> = (0..3000).map(ring).collect();
    zero_phase_low_pass(&mut x, fc, fs);
    assert!((x[0] - ring(0)).abs() < 1e-3, "{} vs {}", x[0], ring(0));
    assert!((x[2999] - ring(2999)).abs() < 1e-3);
}

#[test]
fn end_value_is_exact_for_a_quadratic() {
    let q = |k: usize| 0.7 - 0.02 * k as f64 + 3e-4 * (k * k) as f64;
    assert!((end_value((0..50).map(q)) - 0.7).abs() < 1e-12);
    assert!((end_value([1.0, 1.0, 1.0].into_iter()) - 1.0).abs() < 1e-12);
}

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
