//! The matrix pencil on noiseless damped modes.

use std::f64::consts::PI;

use cmdshape::identify::matrix_pencil;

#[test]
fn two_noiseless_modes_are_recovered_exactly() {
    let dt = 1e-3;
    let modes = [(2.0 * PI * 12.0, 0.02, 1.0), (2.0 * PI * 31.0, 0.005, 0.4)];
    let y: Vec<f64> = (0..600)
        .map(|k| {
            let t = k as f64 * dt;
            modes
                .iter()
                .map(|&(w, z, a)| {
                    a * (-z * w * t).exp() * ((w * (1.0 - z * z).sqrt()) * t + 0.3).cos()
                })
                .sum()
        })
        .collect();
    let fit = matrix_pencil(&y, dt, 4).unwrap();
    assert_eq!(fit.poles.len(), 2);
    for (p, &(w, z, _)) in fit.poles.iter().zip(&modes) {
        assert!((p.omega - w).abs() / w < 1e-8, "{p:?}");
        assert!((p.zeta - z).abs() / z < 1e-6, "{p:?}");
    }
    assert!(fit.r_squared > 1.0 - 1e-12);
    assert!((fit.poles[0].amplitude - 1.0).abs() < 1e-6);
    assert!((fit.poles[1].amplitude - 0.4).abs() < 1e-6);
}
