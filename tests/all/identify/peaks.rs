//! Peaks of a PSD: frequency, half-power damping, harmonics, the band's limits.

use std::f64::consts::PI;

use cmdshape::identify::{
    DampingMethod, Mode, PeakOptions, Psd, flag_harmonics, half_power_mode, psd_modes,
};

fn mode(f: f64, amp: f64) -> Mode {
    Mode {
        omega: 2.0 * PI * f,
        frequency_hz: f,
        damping_ratio: 0.01,
        amplitude: amp,
        quality: 1.0,
        damping_method: DampingMethod::FreeDecay,
        harmonic_of: None,
        low_quality: false,
    }
}

#[test]
fn harmonics_of_stronger_modes_are_flagged_only() {
    let mut m = vec![
        mode(10.0, 1.0),
        mode(20.1, 0.3),
        mode(27.0, 0.2),
        mode(30.0, 0.1),
    ];
    flag_harmonics(&mut m, 0.02);
    assert_eq!(m[1].harmonic_of, Some(10.0));
    assert_eq!(m[2].harmonic_of, None);
    assert_eq!(m[3].harmonic_of, Some(10.0));
    // A stronger peak at twice a weaker one's frequency is not its harmonic.
    let mut m = vec![mode(20.0, 1.0), mode(10.0, 0.5)];
    flag_harmonics(&mut m, 0.02);
    assert_eq!(m[1].harmonic_of, None);
}

#[test]
fn lorentzian_peak_gives_its_frequency_and_half_power_damping() {
    // |H|² of a mode sampled finely: the half-power width is 2ζf_n for small ζ.
    let (fn_hz, zeta) = (40.0, 0.03);
    let f: Vec<f64> = (0..2000).map(|k| k as f64 * 0.05).collect();
    let power: Vec<f64> = f
        .iter()
        .map(|&x| {
            let r = x / fn_hz;
            1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2))
        })
        .collect();
    let psd = Psd {
        frequency_hz: f,
        power,
    };
    let s = PeakOptions::default().settings(200.0).unwrap();
    let m = psd_modes(&psd, &s);
    assert_eq!(m.len(), 1);
    assert!((m[0].frequency_hz - fn_hz).abs() / fn_hz < 1e-3);
    assert!(
        (m[0].damping_ratio - zeta).abs() / zeta < 0.02,
        "{:?}",
        m[0]
    );
    assert_eq!(m[0].damping_method, DampingMethod::HalfPower);
}

#[test]
fn half_power_relations_are_exact_for_a_damped_mode() {
    for zeta in [0.01_f64, 0.1, 0.3] {
        let fn_hz = 50.0;
        // |H|² halves where (f_n² − f²)² = (2ζ f_n f)² ... solve on r² directly.
        let root = 2.0 * zeta * (1.0 - zeta * zeta).sqrt();
        let r1 = (1.0 - 2.0 * zeta * zeta - root).sqrt();
        let r2 = (1.0 - 2.0 * zeta * zeta + root).sqrt();
        let (f, z) = half_power_mode(r1 * fn_hz, r2 * fn_hz);
        assert!(
            (f - fn_hz).abs() < 1e-9 && (z - zeta).abs() < 1e-12,
            "{f} {z}"
        );
    }
}

#[test]
fn band_above_nyquist_is_refused() {
    let o = PeakOptions {
        max_frequency_hz: Some(600.0),
        ..PeakOptions::default()
    };
    let e = o.settings(1000.0).unwrap_err();
    assert_eq!(e.field().as_deref(), Some("peaks.max_frequency_hz"));
}
