//! The active-set solver's kernels: the cancel, Givens rotations, the four-sum dot.

use cmdshape::progress::Progress;
use cmdshape::shaping::qp::active_set::{Outcome, RowBlock, Solver, dot, givens};
use nalgebra::{DMatrix, DVector};

#[test]
fn the_solver_polls_the_cancel_at_every_iteration() {
    // minimise ½‖x‖² − (3, 4)·x subject to x₁ + x₂ ≤ 1: x = (0, 1) (the unconstrained
    // (3, 4) projected onto the line), multiplier 3.
    let rows = [1.0, 1.0];
    let blocks = [RowBlock::new(&rows, 2, None, Some(1.0))];
    let factor = DMatrix::identity(2, 2);
    let a = DVector::from_vec(vec![-3.0, -4.0]);
    let mut solver = Solver::new(&factor, &blocks).unwrap();
    match solver.solve(&a, 100, &Progress::new()) {
        Outcome::Optimal { x, active, .. } => {
            assert!(
                (x[0] - 0.0).abs() < 1e-14 && (x[1] - 1.0).abs() < 1e-14,
                "{x:?}"
            );
            assert_eq!(active.len(), 1);
            assert!((active[0].1 - 3.0).abs() < 1e-14);
        }
        _ => panic!("the QP has an optimum"),
    }
    // The same problem with the cancel set: the first iteration (adding the violated
    // row) is not taken.
    let cancelled = Progress::new();
    cancelled.cancel();
    let mut solver = Solver::new(&factor, &blocks).unwrap();
    assert!(matches!(
        solver.solve(&a, 100, &cancelled),
        Outcome::Cancelled
    ));
}

#[test]
fn givens_zeroes_the_second_entry_without_overflow_or_underflow() {
    for (a, b) in [
        (3.0, 4.0),
        (-3.0, 4.0),
        (0.0, -2.0),
        (1e200, 1e200),
        (1e-200, -3e-200),
        (5.0, 0.0),
    ] {
        let (c, s, r) = givens(a, b);
        assert!((c * c + s * s - 1.0).abs() < 1e-15, "{a} {b}");
        assert!((c * a + s * b - r).abs() <= 1e-15 * r, "{a} {b}");
        assert!((-s * a + c * b).abs() <= 1e-15 * r, "{a} {b}");
        assert!(r.is_finite() && r >= 0.0, "{a} {b}: r = {r}");
    }
    assert_eq!(givens(0.0, 0.0), (1.0, 0.0, 0.0));
}

#[test]
fn the_four_sum_dot_is_the_plain_one_at_every_length() {
    for n in 0..11 {
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let y: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let plain: f64 = x.iter().zip(&y).map(|(a, b)| a * b).sum();
        assert!(
            (dot(&x, &y) - plain).abs() <= 1e-14 * (1.0 + plain.abs()),
            "n = {n}"
        );
    }
}
