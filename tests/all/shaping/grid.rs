//! The design grid: its values and derivatives are the basis functions summed, and its continuous peak.

use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::shaping::basis;
use cmdshape::shaping::grid::grid;
use cmdshape::shaping::{Basis, DesignRequest, Designer, Method, Shape, Solver};

/// The l1 optimum at ρ = 0.01 (its profile has many peaks within 1 % of the top).
fn l1_coefficients(basis: Basis) -> Vec<f64> {
    let mut r = DesignRequest::benchmark(basis, Method::L1);
    r.rho = 0.01;
    match Solver
        .solve(Valid::new(&r).unwrap(), &Progress::new())
        .unwrap()
        .shape()
    {
        Shape::RampedSinusoid { coefficients, .. } => coefficients.clone(),
        Shape::Versine { segments } => segments[0].coefficients.clone(),
        other => unreachable!("{other:?}"),
    }
}

#[test]
fn the_profile_and_its_derivatives_are_the_basis_functions_summed() {
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        let g = grid(basis, 20, 2000);
        let b = l1_coefficients(basis);
        for tau in [0.0, 0.0123, 0.25, 0.3711, 0.5] {
            let (f, d1, d2) = g.eval_with_derivatives(&b, tau);
            let mut plain = [0.0; 3];
            for (l, bl) in b.iter().enumerate() {
                let (p, (q1, q2)) = match basis {
                    Basis::RampedSinusoid => (
                        basis::rs_phi(g.alphas[l], tau),
                        basis::rs_phi_derivatives(g.alphas[l], tau),
                    ),
                    Basis::Versine => (
                        basis::versine_phi(l + 1, tau),
                        basis::versine_phi_derivatives(l + 1, tau),
                    ),
                };
                for (s, v) in plain.iter_mut().zip([p, q1, q2]) {
                    *s += bl * v;
                }
            }
            // Relative to the size of the terms summed: Σ|B_l| max|Φ_l⁽ᵏ⁾| ≤ Σ|B_l| 130ᵏ.
            let size = b.iter().map(|x| x.abs()).sum::<f64>();
            for (k, (got, want)) in [f, d1, d2].into_iter().zip(plain).enumerate() {
                assert!(
                    (got - want).abs() <= 1e-14 * size * 130f64.powi(k as i32),
                    "{basis:?} τ {tau} derivative {k}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn the_grid_values_are_the_rows_of_phi_times_b() {
    // L = 7 and 22 leave a remainder after the passes of four columns; N odd has ½.
    for (basis, harmonics, points) in [(Basis::RampedSinusoid, 7, 301), (Basis::Versine, 22, 2000)]
    {
        let g = grid(basis, harmonics, points);
        let b: Vec<f64> = (0..harmonics).map(|l| 1.0 / (l as f64 - 2.5)).collect();
        let f = g.values(&b);
        assert_eq!(f.len(), g.tau.len());
        for (j, (v, row)) in f.iter().zip(g.phi.chunks_exact(harmonics)).enumerate() {
            let plain: f64 = row.iter().zip(&b).map(|(p, c)| p * c).sum();
            let size: f64 = row.iter().zip(&b).map(|(p, c)| (p * c).abs()).sum();
            assert!(
                (v - plain).abs() <= 1e-14 * size,
                "{basis:?} row {j}: {v} vs {plain}"
            );
        }
    }
}

#[test]
fn the_continuous_peak_is_the_top_of_a_fine_grid_to_its_resolution() {
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        let g = grid(basis, 20, 2000);
        let b = l1_coefficients(basis);
        let peak = g.continuous_peak(&b, &g.values(&b));
        // Symmetric: [0, ½] is enough. Spacing 10⁻⁶: the fine grid's top is within
        // h²/8 · max|f''| of the true peak, and never above it.
        let n = 500_000;
        let (fine, curvature) = (0..=n).fold((0.0_f64, 0.0_f64), |(m, c), i| {
            let (v, _, d2) = g.eval_with_derivatives(&b, 0.5 * i as f64 / n as f64);
            (m.max(v.abs()), c.max(d2.abs()))
        });
        let h = 0.5 / n as f64;
        assert!(
            peak >= fine - 1e-14,
            "{basis:?}: {peak} below the fine grid's {fine}"
        );
        assert!(
            peak <= fine + h * h / 8.0 * curvature + 1e-14,
            "{basis:?}: {peak} above the fine grid's {fine} by more than its resolution"
        );
        assert!(
            peak > 1.0,
            "{basis:?}: the box binds on the grid only ({peak})"
        );
    }
}
