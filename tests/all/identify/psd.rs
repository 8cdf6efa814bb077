//! Welch's PSD: Parseval for every window, white noise, detrending, the default segment.

use std::f64::consts::PI;

use cmdshape::identify::{Detrend, WelchOptions, WelchWindow, welch};

#[test]
fn sine_power_integrates_to_its_mean_square() {
    // A sinusoid of amplitude A has mean square A²/2; the PSD's integral over the
    // peak gives it, for every window, the bin falling on the sinusoid or not.
    let fs = 1000.0;
    let x: Vec<f64> = (0..20000)
        .map(|k| 3.0 * (2.0 * PI * 123.4 * k as f64 / fs).sin())
        .collect();
    for kind in [
        WelchWindow::Hann,
        WelchWindow::Hamming,
        WelchWindow::Blackman,
        WelchWindow::Kaiser,
        WelchWindow::Rectangular,
    ] {
        let psd = welch(&x, fs, 1000, 0.5, kind, Detrend::Mean);
        let df = psd.frequency_hz[1];
        let total: f64 = psd.power.iter().sum::<f64>() * df;
        // The rectangular window leaks far; the others keep the power in the band.
        let tol = if kind == WelchWindow::Rectangular {
            0.02
        } else {
            1e-3
        };
        assert!((total - 4.5).abs() < 4.5 * tol, "{kind:?}: {total}");
        let peak = psd
            .power
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert!((psd.frequency_hz[peak] - 123.4).abs() <= df);
    }
}

#[test]
fn white_noise_density_is_its_variance_over_nyquist() {
    // A unit-variance white sequence has a flat one-sided density 2σ²/f_s.
    let mut state = 0x2545F4914F6CDD1Du64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    // Uniform on [−√3, √3]: variance 1.
    let x: Vec<f64> = (0..200_000)
        .map(|_| (2.0 * uniform() - 1.0) * 3f64.sqrt())
        .collect();
    let fs = 500.0;
    let psd = welch(&x, fs, 256, 0.5, WelchWindow::Hann, Detrend::Linear);
    let inner = &psd.power[5..120];
    let mean = inner.iter().sum::<f64>() / inner.len() as f64;
    assert!((mean - 2.0 / fs).abs() < 0.03 * 2.0 / fs, "{mean}");
}

#[test]
fn detrending_removes_offset_and_ramp() {
    let fs = 100.0;
    let x: Vec<f64> = (0..4096).map(|k| 5.0 + 0.1 * k as f64).collect();
    let lin = welch(&x, fs, 512, 0.5, WelchWindow::Hann, Detrend::Linear);
    assert!(
        lin.power.iter().all(|p| *p < 1e-18),
        "{:?}",
        &lin.power[..4]
    );
    let mean = welch(&x, fs, 512, 0.5, WelchWindow::Hann, Detrend::Mean);
    assert!(mean.power[1] > 1.0);
}

#[test]
fn default_segment_is_near_a_second_and_fits_four_times() {
    let o = WelchOptions::default();
    assert_eq!(o.segment_for(100_000, 3200.0).unwrap(), 4096);
    assert_eq!(o.segment_for(100_000, 1000.0).unwrap(), 1024);
    assert_eq!(o.segment_for(2000, 1000.0).unwrap(), 256);
    let bad = WelchOptions {
        segment: Some(8),
        ..o
    };
    assert!(bad.segment_for(1000, 100.0).is_err());
}
