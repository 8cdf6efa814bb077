//! Properties of the shaping core through its public API (docs/method.md §1–§3, §5): Gibbs ringing,
//! feasibility and optimality of the QPs, the thesis' central claim, comparators,
//! trajectories, spectra, sensitivity, sweeps, and every kind of bad input.

mod cache;
mod closed_forms;
mod grid;
mod trajectory_csv;

use cmdshape::limits::FieldError;
use cmdshape::progress::Progress;
use cmdshape::shaping::limits::DESIGN as DESIGN_LIMITS;
use cmdshape::shaping::{
    Basis, DesignRequest, DesignResult, Method, Modes, QpSolver, SampledProfile,
    SensitivityRequest, ShapingError, SolverStatus, SpectrumRequest, basis, design, log_space,
    sensitivity, spectrum, sweep,
};
use nalgebra::Complex;
use proptest::prelude::*;
use std::sync::OnceLock;

fn req(basis: Basis, method: Method, rho: f64) -> DesignRequest {
    let mut r = DesignRequest::benchmark(basis, method);
    r.rho = rho;
    r.sample_rate = 100.0; // the trajectories are tested on their own
    r
}

fn rs(method: Method, rho: f64) -> DesignRequest {
    req(Basis::RampedSinusoid, method, rho)
}

/// f*(τ) and f''(τ) of an RS design, evaluated independently from its coefficients.
fn rs_eval(d: &DesignResult, tau: f64) -> (f64, f64) {
    assert_eq!(d.basis, Basis::RampedSinusoid, "rs_eval takes RS designs");
    assert_eq!(d.coefficients.len(), 1);
    assert_eq!(
        d.coefficients[0].len(),
        d.alphas.len(),
        "one α per harmonic"
    );
    d.coefficients[0]
        .iter()
        .zip(&d.alphas)
        .map(|(b, &a)| {
            (
                b * basis::rs_phi(a, tau),
                b * basis::rs_phi_derivatives(a, tau).1,
            )
        })
        .fold((0.0, 0.0), |s, v| (s.0 + v.0, s.1 + v.1))
}

/// (|f_s|, |f_s''|) of segment `s` at its local time σ (docs/method.md §1.2: the box and the grid
/// of a versine design hold per segment, f_s = Σ_l B_{s,l}(1 − cos 2πlσ)); RS has one segment.
fn segment_eval(d: &DesignResult, s: usize, sigma: f64) -> (f64, f64) {
    match d.basis {
        Basis::RampedSinusoid => rs_eval(d, sigma),
        Basis::Versine => d.coefficients[s]
            .iter()
            .enumerate()
            .map(|(l, b)| {
                (
                    b * basis::versine_phi(l + 1, sigma),
                    b * basis::versine_phi_derivatives(l + 1, sigma).1,
                )
            })
            .fold((0.0, 0.0), |acc, v| (acc.0 + v.0, acc.1 + v.1)),
    }
}

/// The largest of `f(s, σ_j)` over every segment and the midpoint grid σ_j = (j + ½)/n.
fn over_grid(d: &DesignResult, n: usize, f: impl Fn(f64, f64) -> f64) -> f64 {
    assert!(!d.coefficients.is_empty(), "a fit has coefficients");
    (0..d.coefficients.len())
        .flat_map(|s| (0..n).map(move |j| (s, (j as f64 + 0.5) / n as f64)))
        .map(|(s, sigma)| {
            let (v, c) = segment_eval(d, s, sigma);
            f(v, c)
        })
        .fold(0.0, f64::max)
}

/// The L1 objective of docs/method.md §2.5 for RS coefficients, computed from scratch.
fn l1_objective(r: &DesignRequest, b: &[f64], alphas: &[f64]) -> f64 {
    let n = r.grid_points;
    let fit = (0..n)
        .map(|j| {
            let t = (j as f64 + 0.5) / n as f64;
            let u = if t < 0.5 { 1.0 } else { -1.0 };
            let f: f64 = b
                .iter()
                .zip(alphas)
                .map(|(c, &a)| c * basis::rs_phi(a, t))
                .sum();
            (u - f).abs()
        })
        .sum::<f64>()
        / n as f64;
    let Modes::Shared(modes) = &r.modes else {
        panic!()
    };
    let mut penalty = 0.0;
    for &m in modes {
        for i in 0..r.window_points {
            let w = m
                * (1.0 - r.window + 2.0 * r.window * i as f64 / (r.window_points - 1) as f64)
                * r.move_time;
            let f: f64 = b
                .iter()
                .zip(alphas)
                .map(|(c, &a)| c * basis::rs_gain(a, Complex::from(w)).re)
                .sum();
            penalty += w * w * f * f;
        }
    }
    fit + r.rho * penalty
}

fn grid_peak(d: &DesignResult, n: usize) -> f64 {
    over_grid(d, n, |f, _| f.abs())
}

/// `grid_points` ≥ 8 × harmonics holds for the commands made of harmonics; a comparator
/// has none, and its grid only counts the points its fit is reported on.
#[test]
fn a_comparators_grid_needs_only_its_own_range() {
    for method in [Method::Zv, Method::BangBang, Method::Polynomial] {
        let r = DesignRequest {
            grid_points: 8,
            ..req(Basis::RampedSinusoid, method, 0.0)
        };
        assert!(r.harmonics * 8 > r.grid_points);
        let d = design(&r).unwrap();
        // Its fit to the bang-bang, reported on the 8 midpoints, against the default grid's.
        let fine = design(&req(Basis::RampedSinusoid, method, 0.0)).unwrap();
        assert!(d.fit_error_l1.is_finite() && fine.fit_error_l1.is_finite());
        assert_eq!(
            d.profile.f, fine.profile.f,
            "{method:?}: the grid shapes nothing"
        );
        assert_eq!(d.gamma, fine.gamma, "{method:?}");
    }
    for method in [Method::ClosedForm, Method::ConstrainedL2, Method::L1] {
        let r = DesignRequest {
            grid_points: 159,
            ..req(Basis::RampedSinusoid, method, 1e-3)
        };
        let e = design(&r).unwrap_err();
        assert_eq!(e.field(), Some("grid_points"));
        assert!(
            e.to_string().contains(&format!(
                "an integer in 160..=20000 (at least 8 × harmonics for method {})",
                method.name()
            )),
            "{e}"
        );
    }
}

#[test]
fn closed_form_shows_the_gibbs_overshoot_at_rho_zero() {
    for l in [10, 20] {
        let mut r = rs(Method::ClosedForm, 0.0);
        r.harmonics = l;
        let d = design(&r).unwrap();
        // SF − 1 is the overshoot above the unit level; the jump is 2 (from +1 to −1).
        let overshoot = (d.normalisation - 1.0) / 2.0;
        assert!(
            (0.09..=0.115).contains(&overshoot),
            "L={l}: overshoot {overshoot}"
        );
        assert!(
            (d.max_abs_profile - 1.0).abs() < 1e-12,
            "closed_form peaks at exactly 1"
        );
    }
}

/// Largest rise of the error 1 − f* walking from the jump (τ = ½) back to τ = 0.1.
fn error_rise(d: &DesignResult) -> f64 {
    let mut best = f64::INFINITY;
    let mut rise = 0.0_f64;
    for k in (0..=4000).rev() {
        let t = k as f64 / 8000.0;
        if t < 0.1 {
            break;
        }
        let e = 1.0 - rs_eval(d, t).0;
        best = best.min(e);
        rise = rise.max(e - best);
    }
    rise
}

#[test]
fn l1_fit_does_not_ring_at_rho_zero() {
    let l1 = design(&rs(Method::L1, 0.0)).unwrap();
    let cf = design(&rs(Method::ClosedForm, 0.0)).unwrap();
    // Bounded by 1: on the grid to solver tolerance, between grid points by the grid's
    // curvature bound (see `constrained_fits_are_feasible_on_fine_grids`).
    assert!(l1.max_abs_profile < 1.0 + 1e-4, "{}", l1.max_abs_profile);
    // Walking away from the jump the L1 error only falls, but for the ripple between the
    // points where f* touches 1: an L-harmonic profile cannot be flat, so it dips between
    // contacts. That ripple (3.7e-2 here) stays far below the closed-form fit's Gibbs
    // ringing (0.23), which is what "does not ring" means.
    let (r1, r2) = (error_rise(&l1), error_rise(&cf));
    assert!(r1 < 0.05, "l1 ripple {r1}");
    assert!(r2 > 0.15, "closed-form ringing {r2}");
}

#[test]
fn constrained_l2_equals_closed_form_once_its_box_is_inactive() {
    for (basis, rho) in [
        (Basis::RampedSinusoid, 0.1),
        (Basis::RampedSinusoid, 10.0),
        (Basis::Versine, 1.0),
    ] {
        let cf = design(&req(basis, Method::ClosedForm, rho)).unwrap();
        let cl2 = design(&req(basis, Method::ConstrainedL2, rho)).unwrap();
        assert_eq!(cl2.solver.status, SolverStatus::UnconstrainedOptimum);
        // The same direction exactly; the scale differs only by the grid vs continuous peak.
        let ratio = cl2.coefficients[0][0] / cf.coefficients[0][0];
        for (a, b) in cl2.coefficients[0].iter().zip(&cf.coefficients[0]) {
            assert!((a - ratio * b).abs() < 1e-9 * b.abs().max(1.0));
        }
        // cl2 is divided by its grid peak, cf by its continuous peak: their ratio is what
        // cl2's continuous peak shows.
        assert!(
            (ratio - cl2.max_abs_profile).abs() < 1e-9,
            "{ratio} vs {}",
            cl2.max_abs_profile
        );
        // Independently: the QP with every box row reaches the same optimum.
        let mut full = req(basis, Method::ConstrainedL2, rho);
        full.max_scale = Some(1e6); // forces the QP path; the cap cannot bind
        full.solver = QpSolver::Clarabel;
        full.cutting_planes = false;
        let q = design(&full).unwrap();
        assert!(
            (q.gamma - cl2.gamma).abs() < 1e-6 * cl2.gamma,
            "{} vs {}",
            q.gamma,
            cl2.gamma
        );
    }
}

#[test]
fn constrained_fits_are_feasible_on_fine_grids() {
    for (basis, method) in [
        (Basis::RampedSinusoid, Method::L1),
        (Basis::RampedSinusoid, Method::ConstrainedL2),
        (Basis::Versine, Method::L1),
        (Basis::Versine, Method::ConstrainedL2),
    ] {
        for rho in [0.0, 1e-3, 0.01, 1.0] {
            let r = req(basis, method, rho);
            let d = design(&r).unwrap();
            let n = r.grid_points;
            let on_grid = grid_peak(&d, n);
            // The box binds, or the fit is divided by its grid peak: either way the grid
            // peak is 1 (result.rs, `normalisation`).
            assert!(
                (on_grid - 1.0).abs() <= 1e-6,
                "{basis:?} {method:?} ρ={rho}: grid peak {on_grid}"
            );
            // Between grid points f* can exceed 1 by at most h²/8 · max|f''| (h = 1/N).
            let fine = grid_peak(&d, 4 * n);
            let curvature = over_grid(&d, 4 * n, |_, c| c.abs());
            let bound = 1.0 + curvature / (8.0 * (n * n) as f64) + 1e-6;
            assert!(
                fine <= bound,
                "{method:?} ρ={rho}: fine peak {fine} > {bound}"
            );
            assert!(
                d.max_abs_profile >= fine - 1e-12,
                "reported peak below the fine grid's"
            );
        }
    }
}

/// The benchmark's L1 optimum at ρ = 0, 0.01 and 1 with its objective recomputed
/// independently, solved once for the properties below.
fn l1_optima() -> &'static [(DesignRequest, DesignResult, f64)] {
    static OPTIMA: OnceLock<Vec<(DesignRequest, DesignResult, f64)>> = OnceLock::new();
    OPTIMA.get_or_init(|| {
        [0.0, 0.01, 1.0]
            .into_iter()
            .map(|rho| {
                let r = rs(Method::L1, rho);
                let d = design(&r).unwrap();
                let j0 = l1_objective(&r, &d.coefficients[0], &d.alphas);
                (r, d, j0)
            })
            .collect()
    })
}

#[test]
fn qp_optima_report_the_objective_of_their_coefficients() {
    for (r, d, j0) in l1_optima() {
        let reported = d.objective.unwrap();
        assert!(
            (j0 - reported).abs() < 1e-9,
            "ρ={}: {j0} against {reported}",
            r.rho
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// No feasible point near an L1 optimum is better: the coefficients moved by up to 1e-3
    /// of the largest along a random direction, then scaled back onto the box |f| ≤ 1.
    #[test]
    fn qp_optima_cannot_be_improved_by_feasible_perturbations(
        k in 0..3usize,
        direction in proptest::collection::vec(-0.5..0.5f64, 60),
    ) {
        let (r, d, j0) = &l1_optima()[k];
        let b = &d.coefficients[0];
        prop_assert!(direction.len() >= b.len());
        let eps = 1e-3 * b.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let mut p: Vec<f64> = b.iter().zip(&direction).map(|(x, u)| x + eps * u).collect();
        let tmp = DesignResult {
            coefficients: vec![p.clone()],
            ..d.clone()
        };
        let peak = grid_peak(&tmp, r.grid_points);
        if peak > 1.0 {
            p.iter_mut().for_each(|x| *x /= peak);
        }
        let j = l1_objective(r, &p, &d.alphas);
        prop_assert!(j >= j0 - 1e-9, "ρ={}: perturbation lowered the objective {j} < {j0}", r.rho);
    }

    /// Every scalar field of a design request, set outside the range its limits table
    /// publishes (`GET /api/defaults`), is refused naming the field and that range.
    #[test]
    fn a_design_field_outside_its_published_range_is_refused_naming_it(
        which in 0..DESIGN_LIMITS.len(),
        above in any::<bool>(),
        by in 1e-9..1.0f64,
        steps in 1..1000u32,
    ) {
        let limit = &DESIGN_LIMITS[which];
        let mut body = serde_json::to_value(rs(Method::ClosedForm, 0.01)).unwrap();
        let Some(slot) = body.get_mut(limit.field).filter(|v| v.is_number()) else {
            return Ok(());
        };
        let value = if limit.kind.is_integer() {
            let steps = f64::from(steps);
            let v = if above { limit.max + steps } else { limit.min - steps };
            if v < 0.0 {
                return Ok(()); // not a count at all: serde refuses it before the range check
            }
            serde_json::json!(v as u64)
        } else if above {
            serde_json::json!(limit.max + by * limit.max.abs().max(1.0))
        } else if limit.min_exclusive && steps % 2 == 0 {
            serde_json::json!(limit.min)
        } else {
            serde_json::json!(limit.min - by * limit.min.abs().max(1.0))
        };
        *slot = value.clone();
        let req: DesignRequest = serde_json::from_value(body).unwrap();
        match design(&req) {
            Err(ShapingError::Field(FieldError::OutOfRange(e))) => {
                prop_assert_eq!(&e.field, limit.field);
                prop_assert_eq!(e.expected, limit.expected());
            }
            other => prop_assert!(false, "{} = {value}: {other:?}", limit.field),
        }
    }
}

#[test]
fn window_magnitude_falls_as_rho_grows() {
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        for method in [Method::ClosedForm, Method::L1, Method::ConstrainedL2] {
            let mut last = f64::INFINITY;
            for rho in [1e-3, 1e-2, 1e-1, 1.0, 10.0] {
                let d = design(&req(basis, method, rho)).unwrap();
                assert!(
                    d.scaled_magnitude_db < last,
                    "{basis:?} {method:?} ρ={rho}: {} ≥ {last}",
                    d.scaled_magnitude_db
                );
                last = d.scaled_magnitude_db;
            }
        }
    }
}

/// (Γ, scaled dB) over 25 log-spaced ρ in 1e-3..10.
fn curve(basis: Basis, method: Method) -> Vec<(f64, f64)> {
    let p = Progress::new();
    let mut c: Vec<(f64, f64)> = sweep(&req(basis, method, 0.0), &log_space(1e-3, 10.0, 25), &p)
        .unwrap()
        .into_iter()
        .map(|pt| {
            let m = pt.metrics.unwrap();
            (m.gamma, m.scaled_magnitude_db)
        })
        .collect();
    c.sort_by(|a, b| a.0.total_cmp(&b.0));
    c
}

fn interpolate(c: &[(f64, f64)], g: f64) -> Option<f64> {
    c.windows(2)
        .find(|w| w[0].0 <= g && g <= w[1].0)
        .map(|w| w[0].1 + (w[1].1 - w[0].1) * (g - w[0].0) / (w[1].0 - w[0].0))
}

#[test]
fn l1_attenuates_more_than_closed_form_for_equal_gamma() {
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        let cf = curve(basis, Method::ClosedForm);
        let l1 = curve(basis, Method::L1);
        let mut gains = Vec::new();
        for &(g, db) in &cf {
            if let Some(l1_db) = interpolate(&l1, g) {
                gains.push((g, db - l1_db));
            }
        }
        let worst = gains.iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
        let mean = gains.iter().map(|x| x.1).sum::<f64>() / gains.len() as f64;
        eprintln!(
            "{basis:?}: at equal Γ over {} closed-form points, l1 is lower by {mean:.2} dB on average, {worst:.2} dB at worst",
            gains.len()
        );
        assert!(
            gains.len() >= 10,
            "the curves overlap over the useful range"
        );
        assert!(worst > 0.0, "{basis:?}: l1 must attenuate more at every Γ");
    }
}

#[test]
fn trajectories_start_and_end_at_rest_on_target() {
    let mut cases = Vec::new();
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        for method in [Method::ClosedForm, Method::ConstrainedL2, Method::L1] {
            cases.push(req(basis, method, 0.01));
        }
    }
    for method in [Method::BangBang, Method::Polynomial] {
        cases.push(rs(method, 0.0));
    }
    let mut one_mode = rs(Method::Zv, 0.0);
    one_mode.modes = Modes::Shared(vec![15.3]);
    for m in [Method::Zv, Method::Zvd, Method::Ei] {
        let mut r = one_mode.clone();
        r.method = m;
        cases.push(r);
    }
    let mut seg = req(Basis::Versine, Method::L1, 0.01);
    seg.segments = 4;
    seg.modes = Modes::PerSegment(vec![
        vec![3.7, 16.0],
        vec![3.9, 14.0],
        vec![3.9, 14.0],
        vec![4.0, 13.0],
    ]);
    seg.displacement = vec![1.2, -0.7];
    cases.push(seg);
    for mut r in cases {
        r.sample_rate = 2000.0;
        let d = design(&r).unwrap();
        let tr = d
            .trajectory
            .as_ref()
            .expect("the whole report has the trajectory");
        assert_eq!(tr.t.len(), 4001);
        assert_eq!(*tr.t.last().unwrap(), r.move_time);
        for (m, &dl) in r.displacement.iter().enumerate() {
            let target = r.gear_ratio * dl;
            let vmax = tr.velocity[m].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let (v_end, x_end) = (
                *tr.velocity[m].last().unwrap(),
                *tr.position[m].last().unwrap(),
            );
            let ctx = format!("{:?} {:?} motor {m}", r.basis, r.method);
            assert!(v_end.abs() < 1e-9 * vmax, "{ctx}: v(T) = {v_end}");
            assert!(
                (x_end - target).abs() < 1e-9 * target.abs(),
                "{ctx}: x(T) = {x_end}"
            );
            assert!(tr.position[m][0].abs() < 1e-12 && tr.velocity[m][0].abs() < 1e-12);
            // Exact at the samples: the trapezoid rule of a and v agrees to O(h²).
            let h = 1.0 / r.sample_rate;
            let mut v = 0.0;
            for k in 1..tr.t.len() {
                v += 0.5 * h * (tr.acceleration[m][k] + tr.acceleration[m][k - 1]);
                if r.method.is_fit() || r.method == Method::Polynomial {
                    assert!((v - tr.velocity[m][k]).abs() < 1e-4 * vmax, "{ctx} at {k}");
                }
            }
            let peak = tr.acceleration[m]
                .iter()
                .fold(0.0_f64, |a, v| a.max(v.abs()));
            assert!(
                peak <= d.peak_acceleration[m] * (1.0 + 1e-9),
                "{ctx}: sampled peak above the reported one"
            );
        }
    }
}

#[test]
fn comparators_behave_as_their_theory_says() {
    let bb = design(&rs(Method::BangBang, 0.0)).unwrap();
    assert_eq!(bb.peak_acceleration, vec![6.0, 6.0]);
    assert_eq!(bb.scale, 1.0);
    assert!(bb.fit_error_l1 < 1e-15 && bb.fit_error_l2 < 1e-15);
    let poly = design(&rs(Method::Polynomial, 0.0)).unwrap();
    assert!((poly.scale - 10.0 / (4.0 * 3f64.sqrt())).abs() < 1e-12);
    // ZVD and EI last longer than 2 s for both benchmark modes: a clear error.
    for m in [Method::Zvd, Method::Ei] {
        let e = design(&rs(m, 0.0)).unwrap_err();
        assert_eq!(e.field(), Some("move_time"), "{e}");
    }
    // Residual vibration at the design frequency: ZV and ZVD cancel it; EI leaves V of the
    // residual of the shortened bang-bang it shapes (exactly V at ζ = 0, about V with the
    // damped fit) — with and without design damping.
    let omega = 15.3;
    for zeta in [0.0, 0.05] {
        let td = 2.0 * std::f64::consts::PI / (omega * (1.0_f64 - zeta * zeta).sqrt());
        for (m, duration, want) in [
            (Method::Zv, td / 2.0, 0.0),
            (Method::Zvd, td, 0.0),
            (Method::Ei, td, 0.05),
        ] {
            let shortened = sens(Method::BangBang, zeta, omega, 2.0 - duration);
            let ratio = sens(m, zeta, omega, 2.0) / shortened;
            let tol = if zeta == 0.0 { 1e-9 } else { 5e-3 };
            assert!(
                (ratio - want).abs() < tol,
                "{m:?} ζ={zeta}: residual ratio {ratio}"
            );
        }
    }
}

/// Residual amplitude at ratio 1 for mode ω with the shaper designed for damping ζ.
fn sens(method: Method, zeta: f64, omega: f64, move_time: f64) -> f64 {
    let mut d = rs(method, 0.0);
    d.move_time = move_time;
    d.modes = Modes::Shared(vec![omega]);
    d.damping = zeta;
    let s = sensitivity(&SensitivityRequest {
        design: d,
        ratio_min: 0.9,
        ratio_max: 1.1,
        points: 3,
        damping: vec![zeta],
        tolerance: 0.01,
        output: Default::default(),
    })
    .unwrap();
    s.curves[0].amplitude.as_ref().unwrap()[1]
}

#[test]
fn undamped_sensitivity_is_the_spectrum_over_omega() {
    let d = rs(Method::L1, 1.0);
    let sp = spectrum(&SpectrumRequest {
        design: Some(d.clone()),
        profile: None,
        omega_max: 30.0,
        points: 301,
        modes: None,
        window: None,
        output: Default::default(),
    })
    .unwrap();
    let s = sensitivity(&SensitivityRequest {
        design: d,
        ratio_min: 0.5,
        ratio_max: 1.5,
        points: 11,
        damping: vec![0.0, 0.1],
        tolerance: 0.01,
        output: Default::default(),
    })
    .unwrap();
    let c = &s.curves[0];
    assert_eq!((c.mode, c.damping), (3.79, 0.0));
    for (r, a) in c.ratio.iter().flatten().zip(c.amplitude.iter().flatten()) {
        let w = r * 3.79;
        // Interpolating the spectrum at ω would blur it: recompute it exactly there instead.
        let sp1 = spectrum(&SpectrumRequest {
            design: Some(rs(Method::L1, 1.0)),
            profile: None,
            omega_max: w,
            points: 16,
            modes: None,
            window: None,
            output: Default::default(),
        })
        .unwrap();
        let want = sp1.magnitude.unwrap().last().unwrap() / w;
        assert!(
            (a - want).abs() < 1e-12 * want.max(1e-9),
            "ratio {r}: {a} vs {want}"
        );
    }
    assert_eq!(sp.omega.unwrap().len(), 301);
    // Damping spreads the residual: the damped curve exists and is finite everywhere.
    assert!(
        s.curves[1]
            .amplitude
            .iter()
            .flatten()
            .all(|a| a.is_finite() && *a >= 0.0)
    );
    let band = c
        .band
        .as_ref()
        .expect("the design's own mode is under tolerance");
    assert!(band.low < 1.0 && band.high > 1.0 && band.width > 0.1);
}

#[test]
fn sensitivity_is_finite_at_singular_modes_and_long_moves() {
    let alpha1 = basis::ramped_sinusoid_alphas(1)[0];
    let mut cases = Vec::new();
    // A mode whose W = ωT sits on a removable singularity of the transform, at ratio 1.
    let mut r = rs(Method::L1, 0.01);
    r.modes = Modes::Shared(vec![alpha1 / 2.0]);
    cases.push(r);
    let mut v = req(Basis::Versine, Method::L1, 0.01);
    v.move_time = 1.0;
    v.modes = Modes::Shared(vec![4.0 * std::f64::consts::PI]);
    cases.push(v);
    // Long moves with damping: e^{ζωT} alone would overflow past ζωT ≈ 709.
    for method in [Method::L1, Method::Polynomial] {
        let mut long = rs(method, 0.01);
        long.move_time = 60.0;
        cases.push(long);
    }
    for d in cases {
        let s = sensitivity(&SensitivityRequest {
            design: d.clone(),
            ratio_min: 0.5,
            ratio_max: 1.5,
            points: 21,
            // ζ ω T up to 0.385 · 1.5 · 15.3 · 60 = 530, near the 600 the closed form allows.
            damping: vec![0.0, 0.385],
            tolerance: 0.01,
            output: Default::default(),
        })
        .unwrap();
        for c in &s.curves {
            assert!(
                c.amplitude
                    .iter()
                    .flatten()
                    .all(|a| a.is_finite() && *a >= 0.0),
                "{:?} T={} mode {} ζ={}: {:?}",
                d.method,
                d.move_time,
                c.mode,
                c.damping,
                c.amplitude
            );
        }
    }
    // Past e^{709} (ζ ω T up to 0.9 · 1.5 · 15.3 · 60 = 1240) the residual is the direct
    // integral (1/ω_d)|∫₀ᵀ a(t) e^{−ζω(T−t)} e^{iω_d t} dt| of the sampled move, to the
    // sampling's order.
    let mut long = rs(Method::L1, 0.01);
    long.move_time = 60.0;
    long.sample_rate = 20_000.0;
    let s = sensitivity(&SensitivityRequest {
        design: long.clone(),
        ratio_min: 1.0,
        ratio_max: 1.5,
        points: 2,
        damping: vec![0.9],
        tolerance: 0.01,
        output: Default::default(),
    })
    .unwrap();
    let traj = cmdshape::shaping::motor_trajectory(&long).unwrap();
    let d = long.displacement[0] * long.gear_ratio;
    for c in &s.curves {
        let (omega, zeta) = (c.mode * 1.5, c.damping);
        let wd = omega * (1.0 - zeta * zeta).sqrt();
        // The trapezoid rule on the samples.
        let f: Vec<nalgebra::Complex<f64>> = traj
            .t
            .iter()
            .zip(&traj.acceleration[0])
            .map(|(&t, &a)| {
                let kernel = (-zeta * omega * (long.move_time - t)).exp();
                nalgebra::Complex::from_polar(a / d * kernel, wd * t)
            })
            .collect();
        let integral: nalgebra::Complex<f64> = f
            .windows(2)
            .zip(traj.t.windows(2))
            .map(|(f, t)| (f[0] + f[1]) * (0.5 * (t[1] - t[0])))
            .sum();
        let direct = integral.norm() / wd;
        let closed = c.amplitude.as_ref().unwrap()[1];
        assert!(
            (closed - direct).abs() <= 2e-3 * direct + 1e-12,
            "mode {}: {closed} against {direct}",
            c.mode
        );
    }
}

#[test]
fn sampled_spectrum_agrees_with_the_closed_form() {
    let mut d = rs(Method::L1, 0.01);
    d.sample_rate = 2000.0;
    let res = design(&d).unwrap();
    // The unit-move command is the motor acceleration over the motor displacement.
    let dm = d.gear_ratio * d.displacement[0];
    let tr = res
        .trajectory
        .as_ref()
        .expect("the whole report has the trajectory");
    let a: Vec<f64> = tr.acceleration[0].iter().map(|x| x / dm).collect();
    let sampled = spectrum(&SpectrumRequest {
        design: None,
        profile: Some(SampledProfile { t: tr.t.clone(), a }),
        omega_max: 60.0,
        points: 121,
        modes: None,
        window: None,
        output: Default::default(),
    })
    .unwrap();
    let closed = spectrum(&SpectrumRequest {
        design: Some(d),
        profile: None,
        omega_max: 60.0,
        points: 121,
        modes: None,
        window: None,
        output: Default::default(),
    })
    .unwrap();
    let top = closed
        .magnitude
        .iter()
        .flatten()
        .fold(0.0_f64, |a, b| a.max(*b));
    for (k, (s, c)) in (sampled.magnitude.iter().flatten())
        .zip(closed.magnitude.iter().flatten())
        .enumerate()
    {
        // Linear interpolation at 2 kHz errs by h²/8 · |a''| locally (~1e-4 of a for the
        // top harmonic), far less once integrated: 1.5e-6 of the peak is seen.
        assert!(
            (s - c).abs() < 1e-5 * top,
            "ω={}: {s} vs {c}",
            closed.omega.as_ref().unwrap()[k]
        );
    }
    for (s, c) in sampled
        .bang_bang_magnitude
        .iter()
        .flatten()
        .zip(closed.bang_bang_magnitude.iter().flatten())
    {
        assert!((s - c).abs() < 1e-9 * top);
    }
    for w in &closed.windows {
        assert!(
            w.depth_db < -5.0,
            "l1 at ρ=0.01 buys > 5 dB in each window: {w:?}"
        );
        assert!(w.trough_magnitude <= w.mean_magnitude);
    }
}

#[test]
fn hard_caps_hold_and_infeasible_caps_are_errors() {
    // Peak-acceleration cap: at ρ = 1 the free l1 design has G = 9.7; cap it at 5.
    let mut r = rs(Method::L1, 1.0);
    r.max_scale = Some(5.0);
    let d = design(&r).unwrap();
    assert!(
        d.scale <= 5.0 * (1.0 + 1e-7) && d.scale > 4.99,
        "G = {}",
        d.scale
    );
    // Window cap: |F*(W_i)| ≤ ε at every penalised frequency.
    let mut r = rs(Method::ConstrainedL2, 1e-3);
    r.max_window_magnitude = Some(0.01);
    let d = design(&r).unwrap();
    let mut probe = rs(Method::ConstrainedL2, 1e-3);
    probe.max_window_magnitude = None;
    let free = design(&probe).unwrap();
    assert!(
        free.window_magnitude.iter().any(|m| *m > 0.01),
        "the cap must bind"
    );
    for (n, &mode) in [3.79, 15.3].iter().enumerate() {
        for i in 0..11 {
            let w = mode * (0.9 + 0.02 * i as f64) * 2.0;
            let f: f64 = d.coefficients[0]
                .iter()
                .zip(&d.alphas)
                .map(|(b, &a)| b * basis::rs_gain(a, Complex::from(w)).re)
                .sum();
            assert!(
                f.abs() <= 0.01 + 1e-8,
                "mode {n} point {i}: |F*| = {}",
                f.abs()
            );
        }
    }
    // Both at once, impossibly tight: infeasible, said so.
    let mut r = rs(Method::L1, 0.0);
    r.max_scale = Some(1.001);
    r.max_window_magnitude = Some(1e-4);
    match design(&r) {
        Err(ShapingError::Infeasible { .. }) => {}
        other => panic!("expected infeasible, got {other:?}"),
    }
}

#[test]
fn cutting_planes_reach_the_full_qp_optimum() {
    for basis in [Basis::RampedSinusoid, Basis::Versine] {
        for rho in [0.0, 0.01, 1.0] {
            let mut c = req(basis, Method::L1, rho);
            c.solver = QpSolver::Clarabel;
            let cut = design(&c).unwrap();
            let mut f = c.clone();
            f.cutting_planes = false;
            let full = design(&f).unwrap();
            let (a, b) = (cut.objective.unwrap(), full.objective.unwrap());
            assert!((a - b).abs() < 1e-8, "{basis:?} ρ={rho}: {a} vs {b}");
            assert!((cut.gamma - full.gamma).abs() < 1e-5 * full.gamma);
            assert!(cut.solver.active_rows < full.solver.active_rows / 4);
        }
    }
}

#[test]
fn sweeps_match_single_designs_and_can_be_cancelled() {
    let base = rs(Method::L1, 0.0);
    let rhos = log_space(1e-4, 10.0, 12);
    let p = Progress::new();
    let pts = sweep(&base, &rhos, &p).unwrap();
    assert_eq!(p.done(), 12);
    for pt in &pts {
        let mut r = base.clone();
        r.rho = pt.rho;
        let d = design(&r).unwrap();
        let m = pt.metrics.as_ref().unwrap();
        assert!((m.gamma - d.gamma).abs() < 1e-6 * d.gamma, "ρ={}", pt.rho);
        assert!((m.scaled_magnitude_db - d.scaled_magnitude_db).abs() < 1e-5);
    }
    let cancelled = Progress::new();
    cancelled.cancel();
    assert_eq!(
        sweep(&base, &rhos, &cancelled),
        Err(ShapingError::Cancelled)
    );
    assert_eq!(
        sweep(&base, &[0.1, f64::NAN], &p).unwrap_err().field(),
        Some("rho[1]")
    );
}

#[test]
fn versine_segments_get_their_own_designs() {
    let mut r = req(Basis::Versine, Method::L1, 0.01);
    r.segments = 4;
    r.modes = Modes::PerSegment(vec![
        vec![3.7, 16.0],
        vec![3.9, 14.0],
        vec![3.9, 14.0],
        vec![4.0, 13.0],
    ]);
    let d = design(&r).unwrap();
    assert_eq!(d.coefficients.len(), 4);
    assert_eq!(
        d.coefficients[1], d.coefficients[2],
        "same modes, same design"
    );
    assert_ne!(d.coefficients[0], d.coefficients[1]);
    assert_eq!(
        d.windows.len(),
        6,
        "two modes for each of three distinct segments"
    );
    let gmax = d.segment_gamma.iter().copied().fold(0.0, f64::max);
    assert_eq!(d.gamma, gmax);
    for (s, c) in d.coefficients.iter().enumerate() {
        assert!((1.0 / c.iter().sum::<f64>() - d.segment_gamma[s]).abs() < 1e-12);
    }
}

#[test]
fn bad_inputs_name_the_field() {
    let base = rs(Method::L1, 0.01);
    type Mutation = Box<dyn Fn(&mut DesignRequest)>;
    let cases: Vec<(&str, Mutation)> = vec![
        ("harmonics", Box::new(|r| r.harmonics = 0)),
        ("harmonics", Box::new(|r| r.harmonics = 61)),
        ("rho", Box::new(|r| r.rho = -1.0)),
        ("rho", Box::new(|r| r.rho = f64::NAN)),
        ("rho", Box::new(|r| r.rho = 2e9)),
        ("move_time", Box::new(|r| r.move_time = 0.0)),
        ("move_time", Box::new(|r| r.move_time = 601.0)),
        ("move_time", Box::new(|r| r.move_time = f64::INFINITY)),
        ("modes", Box::new(|r| r.modes = Modes::Shared(vec![]))),
        ("modes", Box::new(|r| r.modes = Modes::Shared(vec![1.0; 9]))),
        (
            "modes[1]",
            Box::new(|r| r.modes = Modes::Shared(vec![3.0, -1.0])),
        ),
        (
            "modes[0]",
            Box::new(|r| r.modes = Modes::Shared(vec![f64::NAN])),
        ),
        (
            "modes",
            Box::new(|r| r.modes = Modes::PerSegment(vec![vec![3.0], vec![4.0]])),
        ),
        ("window", Box::new(|r| r.window = 0.0)),
        ("window", Box::new(|r| r.window = 0.51)),
        ("window_points", Box::new(|r| r.window_points = 0)),
        ("window_points", Box::new(|r| r.window_points = 102)),
        ("grid_points", Box::new(|r| r.grid_points = 159)),
        ("grid_points", Box::new(|r| r.grid_points = 20001)),
        ("segments", Box::new(|r| r.segments = 3)),
        ("segments", Box::new(|r| r.segments = 18)),
        ("displacement", Box::new(|r| r.displacement = vec![])),
        (
            "displacement[1]",
            Box::new(|r| r.displacement = vec![1.0, f64::NAN]),
        ),
        ("gear_ratio", Box::new(|r| r.gear_ratio = 0.0)),
        ("max_scale", Box::new(|r| r.max_scale = Some(0.5))),
        (
            "max_window_magnitude",
            Box::new(|r| r.max_window_magnitude = Some(0.0)),
        ),
        ("sample_rate", Box::new(|r| r.sample_rate = 0.0)),
        ("sample_rate", Box::new(|r| r.sample_rate = 2e4 + 1.0)),
        ("move_time", Box::new(|r| r.move_time = 60.0 + 1e-9)),
        ("damping", Box::new(|r| r.damping = 1.0)),
        ("ei_tolerance", Box::new(|r| r.ei_tolerance = 0.0)),
        (
            "max_scale",
            Box::new(|r| {
                r.method = Method::ClosedForm;
                r.max_scale = Some(2.0);
            }),
        ),
    ];
    for (field, mutate) in cases {
        let mut r = base.clone();
        mutate(&mut r);
        let e = design(&r).unwrap_err();
        assert_eq!(e.field(), Some(field), "{e}");
        assert!(
            e.to_string().contains(field) && e.to_string().contains("expected"),
            "{e}"
        );
    }
    // Unknown fields and wrong types are serde errors that name the field.
    let e = serde_json::from_str::<DesignRequest>(r#"{"basis":"versine","method":"l1","rhoo":1}"#)
        .unwrap_err();
    assert!(e.to_string().contains("rhoo"), "{e}");
    let e =
        serde_json::from_str::<DesignRequest>(r#"{"basis":"versine","method":"l2"}"#).unwrap_err();
    assert!(e.to_string().contains("l2"), "{e}");
    let e = serde_json::from_str::<DesignRequest>(r#"{"method":"l1"}"#).unwrap_err();
    assert!(e.to_string().contains("basis"), "{e}");
    // Bad spectrum and sensitivity requests.
    let sp = |f: &dyn Fn(&mut SpectrumRequest)| {
        let mut s = SpectrumRequest {
            design: Some(base.clone()),
            profile: None,
            omega_max: 60.0,
            points: 100,
            modes: None,
            window: None,
            output: Default::default(),
        };
        f(&mut s);
        spectrum(&s).unwrap_err().field().map(str::to_owned)
    };
    assert_eq!(sp(&|s| s.omega_max = -1.0).as_deref(), Some("omega_max"));
    assert_eq!(sp(&|s| s.points = 3).as_deref(), Some("points"));
    assert_eq!(sp(&|s| s.design = None).as_deref(), Some("design"));
    assert_eq!(
        sp(&|s| {
            s.design = None;
            s.profile = Some(SampledProfile {
                t: vec![0.0, 1.0, 0.5],
                a: vec![0.0; 3],
            });
        })
        .as_deref(),
        Some("profile.t[2]")
    );
    assert_eq!(
        sp(&|s| {
            s.design = None;
            s.profile = Some(SampledProfile {
                t: vec![0.0, 1.0],
                a: vec![0.0; 3],
            });
        })
        .as_deref(),
        Some("profile.a")
    );
    assert_eq!(
        sp(&|s| {
            s.design = None;
            s.profile = Some(SampledProfile {
                t: vec![0.0, 1e160],
                a: vec![1.0; 2],
            });
        })
        .as_deref(),
        Some("profile.t[1]")
    );
    assert_eq!(
        sp(&|s| {
            s.design = None;
            s.profile = Some(SampledProfile {
                t: vec![0.0, 1.0],
                a: vec![1.0; 2],
            });
            s.modes = Some(vec![]);
        })
        .as_deref(),
        Some("modes")
    );
    // Comparator trains grow as 2ⁿ or 3ⁿ impulses with n modes: capped, and named.
    let mut zvd = rs(Method::Zvd, 0.0);
    zvd.modes = Modes::Shared((0..7).map(|k| 100.0 + k as f64).collect());
    assert_eq!(design(&zvd).unwrap_err().field(), Some("modes"));
    zvd.modes = Modes::Shared((0..6).map(|k| 100.0 + k as f64).collect());
    let d = design(&zvd).unwrap();
    assert!(
        d.peak_acceleration
            .iter()
            .all(|p| p.is_finite() && *p > 6.0)
    );
    let mut s = SensitivityRequest {
        design: base.clone(),
        ratio_min: 1.2,
        ratio_max: 1.1,
        points: 10,
        damping: vec![0.0],
        tolerance: 0.01,
        output: Default::default(),
    };
    assert_eq!(sensitivity(&s).unwrap_err().field(), Some("ratio_max"));
    s.ratio_max = 1.5;
    s.damping = vec![0.95];
    assert_eq!(sensitivity(&s).unwrap_err().field(), Some("damping[0]"));
}

/// Issue 11 §4 (docs/method.md §1.2, §3): with `basis: versine` a comparator is scored in the
/// versine convention, each segment of the move (T_V = T / n_seg) against its unit pulse. The
/// bang-bang's segments are unit pulses: Σ_n ω_n mean_i |2 sin(W_i/2)/W_i|, W = ω T_V,
/// 11.19 dB on the benchmark (10.43 in the ramped-sinusoid convention). For a shaper the
/// scaled magnitude is checked against a numerical transform of each segment of the sampled
/// normalised profile (midpoint rule at 20 kHz). The residual magnitude is the whole move's
/// |A(ω)| per radian, the same definition for both bases, so it does not change.
#[test]
fn comparators_follow_the_basis_convention() {
    let at = |basis, method| {
        let mut r = DesignRequest::benchmark(basis, method);
        r.sample_rate = 20_000.0;
        design(&r).unwrap()
    };
    let windows = |modes: &[f64]| -> Vec<Vec<f64>> {
        modes
            .iter()
            .map(|&m| (0..11).map(|i| m * (0.9 + 0.02 * i as f64)).collect())
            .collect()
    };
    let modes = DesignRequest::benchmark(Basis::Versine, Method::BangBang).all_modes();
    let tv = 1.0; // T = 2 s in two segments
    let pulse: f64 = modes
        .iter()
        .zip(windows(&modes))
        .map(|(&m, ws)| {
            m * ws
                .iter()
                .map(|&w| (2.0 * (w * tv / 2.0).sin() / (w * tv)).abs())
                .sum::<f64>()
                / 11.0
        })
        .sum();
    let bb_v = at(Basis::Versine, Method::BangBang);
    let bb_rs = at(Basis::RampedSinusoid, Method::BangBang);
    assert!((bb_v.scaled_magnitude_db - 20.0 * pulse.log10()).abs() < 1e-9);
    assert!(
        (bb_v.scaled_magnitude_db - 11.19).abs() < 0.005,
        "{}",
        bb_v.scaled_magnitude_db
    );
    assert!((bb_rs.scaled_magnitude_db - 10.43).abs() < 0.005);
    assert!((bb_v.residual_magnitude_db - bb_rs.residual_magnitude_db).abs() < 1e-12);

    for method in [Method::Zv, Method::Polynomial] {
        let d = at(Basis::Versine, method);
        let p = &d.profile;
        let h = p.t[1] - p.t[0];
        let segment_magnitude = |s: usize, w: f64| -> f64 {
            let (mut re, mut im) = (0.0, 0.0);
            for k in 0..p.t.len() - 1 {
                let t = p.t[k] + h / 2.0;
                if t < s as f64 * tv || t >= (s + 1) as f64 * tv {
                    continue;
                }
                let f = 0.5 * (p.f[k] + p.f[k + 1]);
                let sigma = t / tv - s as f64;
                re += f * (w * tv * sigma).cos() * h / tv;
                im -= f * (w * tv * sigma).sin() * h / tv;
            }
            re.hypot(im)
        };
        let scaled = (0..2)
            .map(|s| {
                modes
                    .iter()
                    .zip(windows(&modes))
                    .map(|(&m, ws)| {
                        m * ws.iter().map(|&w| segment_magnitude(s, w)).sum::<f64>() / 11.0
                    })
                    .sum::<f64>()
            })
            .fold(0.0, f64::max);
        let numeric_db = 20.0 * scaled.log10();
        assert!(
            (d.scaled_magnitude_db - numeric_db).abs() < 0.01,
            "{method:?}: {} vs numerical {numeric_db}",
            d.scaled_magnitude_db
        );
        let rs = at(Basis::RampedSinusoid, method);
        assert!((d.residual_magnitude_db - rs.residual_magnitude_db).abs() < 1e-9);
    }
}
