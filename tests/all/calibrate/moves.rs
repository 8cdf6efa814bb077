//! The exact residual of a move's steps, and their peak.

use std::f64::consts::PI;

use cmdshape::calibrate::{bang_bang_envelope, peak_of_steps, step_residual};
use cmdshape::identify;

/// The exact residual of the bang-bang's steps equals the sampled bang-bang's through the
/// zero-order-hold integral, and reaches the envelope where the three steps align.
#[test]
fn step_residual_is_the_sampled_residual() {
    let (a, t_bb) = (3000.0, 0.1);
    let steps = [(0.0, a), (t_bb / 2.0, -2.0 * a), (t_bb, a)];
    let n = 20_000;
    let t: Vec<f64> = (0..=n).map(|k| t_bb * k as f64 / n as f64).collect();
    let accel: Vec<f64> = t
        .iter()
        .map(|&x| if x < t_bb / 2.0 { a } else { -a })
        .collect();
    for (w, z) in [(2.0 * PI * 37.0, 0.1), (2.0 * PI * 81.3, 0.05)] {
        let exact = step_residual(&steps, w, z);
        let sampled = identify::move_residual(&t, &accel, w, z);
        assert!((exact / sampled - 1.0).abs() < 1e-3, "{exact} {sampled}");
        assert!(exact <= bang_bang_envelope(a, t_bb, w, z) * (1.0 + 1e-12));
    }
    // ωT_bb/2 = π (2k+1): the steps add in phase, up to damping.
    let w = 2.0 * PI / t_bb;
    let ratio = step_residual(&steps, w, 0.0) / bang_bang_envelope(a, t_bb, w, 0.0);
    assert!((ratio - 1.0).abs() < 1e-12, "{ratio}");
}

#[test]
fn peak_of_overlapping_steps() {
    // Two half bang-bangs 10 ms apart: the plateau is a once both are on.
    let a = 100.0;
    let half = |t0: f64| [(t0, a / 2.0), (t0 + 0.05, -a), (t0 + 0.1, a / 2.0)];
    let steps: Vec<(f64, f64)> = half(0.0).into_iter().chain(half(0.01)).collect();
    assert_eq!(peak_of_steps(&steps), a);
    // Past the half-duration, the plateaus no longer overlap: the peak is a / 2.
    let steps: Vec<(f64, f64)> = half(0.0).into_iter().chain(half(0.07)).collect();
    assert_eq!(peak_of_steps(&steps), a / 2.0);
}
