//! The draws and the percentiles of a study.

use cmdshape::robustness::{Distribution, UncertainField, Uncertainty, draw, percentiles};

#[test]
fn draws_are_pure_functions_of_seed_sample_and_field() {
    let u = Uncertainty {
        distribution: Distribution::Uniform,
        spread: 0.1,
    };
    let a = draw(7, 3, UncertainField::K5, &u);
    assert_eq!(a, draw(7, 3, UncertainField::K5, &u));
    assert_ne!(a, draw(7, 3, UncertainField::K6, &u));
    assert_ne!(a, draw(7, 4, UncertainField::K5, &u));
    assert_ne!(a, draw(8, 3, UncertainField::K5, &u));
    assert!((0.9..1.1).contains(&a));
}

#[test]
fn nearest_rank_picks_sample_values() {
    let v: Vec<f64> = (1..=20).rev().map(f64::from).collect();
    let p = percentiles(&v).unwrap();
    // ⌈0.05 × 20⌉ = 1, ⌈0.5 × 20⌉ = 10, ⌈0.95 × 20⌉ = 19.
    assert_eq!((p.p5, p.p50, p.p95, p.worst), (1.0, 10.0, 19.0, 20.0));
    assert_eq!(p.mean, 10.5);
    let one = percentiles(&[3.0]).unwrap();
    assert_eq!((one.p5, one.p50, one.p95), (3.0, 3.0, 3.0));
    assert!(percentiles(&[]).is_none());
}
