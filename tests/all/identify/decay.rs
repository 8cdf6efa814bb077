//! The onset and decay windows of a free-decay record.

use cmdshape::identify::decay::{is_constant, windows};

#[test]
fn constants_are_told_from_small_signals() {
    assert!(is_constant(&[9.81; 100]));
    assert!(is_constant(&[0.0; 10]));
    let mut a = vec![9.81; 100];
    a[50] += 1e-6;
    assert!(!is_constant(&a));
}

/// A short record of a slow ringing (4 s of 0.63 Hz at 200 Hz, 801 samples): one window
/// from its start, no false onset after the zero crossings.
#[test]
fn a_short_slow_ringing_is_one_decaying_window() {
    let fs = 200.0;
    let y: Vec<f64> = (0..801)
        .map(|k| {
            let t = k as f64 / fs;
            (-0.18 * t).exp() * (2.0 * std::f64::consts::PI * 0.634 * t).cos()
        })
        .collect();
    let w = windows(&y);
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!((w[0].start, w[0].end), (0, 801));
}

#[test]
fn a_steady_sine_has_no_onset_and_does_not_decay() {
    let y: Vec<f64> = (0..8000).map(|k| (k as f64 * 0.05).sin()).collect();
    let w = windows(&y);
    assert_eq!(w.len(), 1);
    assert!(!w[0].after_onset && !w[0].decays, "{w:?}");
}
