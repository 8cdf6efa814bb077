//! The budget's costs of the benchmark and of issue 10's design.

use cmdshape::budget::{Budget, design_samples, design_values, fit_work};
use cmdshape::shaping::{Basis, DesignRequest, Method};

#[test]
fn the_benchmark_fits_and_the_issues_design_does_not() {
    let b = Budget::default();
    let d = DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1);
    assert_eq!(design_samples(&d), 4001.0);
    assert_eq!(design_values(&d), 4001.0 * 9.0);
    assert_eq!(fit_work(&d), 2000.0 * 20.0);
    b.check_design(&d, "").unwrap();
    // Issue 10, item 2: 1.2e6 samples × (3 + 24) columns.
    let big = DesignRequest {
        move_time: 12.0,
        sample_rate: 100_000.0,
        displacement: vec![1.2; 8],
        ..d
    };
    let e = b.check_design(&big, "design").unwrap_err();
    assert_eq!(e.field, "design.sample_rate");
    assert_eq!(e.cost, 1_200_001.0 * 27.0);
    assert!(e.to_string().contains("design.move_time"), "{e}");
}
