//! A cancelled design stops; an uncancelled one is the plain solve.

use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::shaping::{Basis, DesignRequest, Designer, Method, QpSolver, ShapingError, Solver};

#[test]
fn a_cancelled_solve_stops_and_an_uncancelled_one_is_unchanged() {
    for (solver, cutting_planes) in [
        (QpSolver::ActiveSet, true),
        (QpSolver::Clarabel, true),
        (QpSolver::Clarabel, false),
    ] {
        for basis in [Basis::RampedSinusoid, Basis::Versine] {
            for method in [Method::L1, Method::ConstrainedL2] {
                let mut r = DesignRequest::benchmark(basis, method);
                r.rho = 0.01;
                r.solver = solver;
                r.cutting_planes = cutting_planes;
                r.max_scale = Some(1e6); // a QP for constrained_l2 too
                let ctx = format!("{solver:?} {cutting_planes} {basis:?} {method:?}");
                let progress = Progress::new();
                let valid = Valid::new(&r).expect(&ctx);
                let polled = Solver.solve(valid, &progress).expect(&ctx);
                let plain = Solver.solve(valid, &Progress::new()).expect(&ctx);
                assert_eq!(polled.shape(), plain.shape(), "{ctx}");
                assert_eq!(
                    polled.report().iterations,
                    plain.report().iterations,
                    "{ctx}"
                );
                progress.cancel();
                let err = Solver.solve(valid, &progress).err();
                assert!(
                    matches!(err, Some(ShapingError::Cancelled)),
                    "{ctx}: {err:?}"
                );
            }
        }
    }
}
