//! The modal plant's exact discretisation.

use cmdshape::modal::discretise;
use nalgebra::Vector2;

#[test]
fn discretisation_matches_the_closed_form_free_response() {
    // Free response of an underdamped mode from x = 1, x' = 0.
    let (w, z, h) = (30.0, 0.05, 1e-3);
    let (phi, _) = discretise(w, z, 1.0, h);
    let wd = w * (1.0 - z * z).sqrt();
    let x = |t: f64| (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
    let mut s = Vector2::new(1.0, 0.0);
    for _ in 0..1000 {
        s = phi * s;
    }
    assert!((s[0] - x(1.0)).abs() < 1e-10, "{} vs {}", s[0], x(1.0));
}

#[test]
fn constant_input_settles_at_its_static_deflection() {
    let (w, z, g, a) = (10.0, 0.3, 2.0, 5.0);
    let (phi, gamma) = discretise(w, z, g, 0.01);
    let mut s = Vector2::zeros();
    for _ in 0..5000 {
        s = phi * s + gamma * a;
    }
    assert!((s[0] + g * a / (w * w)).abs() < 1e-10);
}
