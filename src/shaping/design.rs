//! The design methods of docs/method.md §2 and the comparators of docs/method.md §5, and what every
//! design reports (docs/method.md §2, §3): `design` is the entry point.

use std::f64::consts::PI;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::command::{Shape, VersineSegment};
use super::grid::{Grid, grid};
use super::qp::{Fit, Qp, WarmStart};
use super::request::{Comparator, FitMethod, MethodKind, Shaper};
use super::{Basis, DesignRequest, QpSolver, ShapingError, SolverReport, SolverStatus, SolverStop};
use crate::limits::Valid;
use crate::progress::Progress;

type C64 = nalgebra::Complex<f64>;

/// Penalised frequencies of one mode list: `k` points in [(1 − w) ω_n, (1 + w) ω_n] (docs/method.md
/// §2.1).
pub(crate) fn window_frequencies(modes: &[f64], window: f64, k: usize) -> Vec<Vec<f64>> {
    modes
        .iter()
        .map(|&w| {
            if k == 1 {
                vec![w]
            } else {
                (0..k)
                    .map(|i| w * (1.0 - window + 2.0 * window * i as f64 / (k - 1) as f64))
                    .collect()
            }
        })
        .collect()
}

/// h_l(W_i) (real, common phase removed) and W_i h_l(W_i) for the penalised W_i = ω_i T_seg.
fn gains(g: &Grid, omegas: &[f64], seg_time: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let h = DMatrix::from_fn(omegas.len(), g.harmonics, |i, l| {
        let w = C64::from(omegas[i] * seg_time);
        match g.basis {
            Basis::RampedSinusoid => super::basis::rs_gain(g.alphas[l], w).re,
            Basis::Versine => super::basis::versine_gain(l + 1, w).re,
        }
    });
    let hw = DMatrix::from_fn(omegas.len(), g.harmonics, |i, l| {
        omegas[i] * seg_time * h[(i, l)]
    });
    (h, hw)
}

/// Coefficients B with their values f on the half grid ([`Grid::values`]): one product
/// serves the grid peak, the continuous peak and the L1 fit error of a design.
struct OnGrid {
    b: Vec<f64>,
    f: Vec<f64>,
}

impl OnGrid {
    fn new(g: &Grid, b: Vec<f64>) -> Self {
        let f = g.values(&b);
        OnGrid { b, f }
    }

    /// max_j |f(τ_j)|.
    fn peak(&self) -> f64 {
        self.f.iter().fold(0.0_f64, |m, v| m.max(v.abs()))
    }

    /// B / sf (f alike: the values of B / sf to rounding), and sf.
    fn scaled(self, sf: f64) -> (OnGrid, f64) {
        let divide = |v: Vec<f64>| v.into_iter().map(|x| x / sf).collect();
        (
            OnGrid {
                b: divide(self.b),
                f: divide(self.f),
            },
            sf,
        )
    }
}

/// One fitted segment (RS: the whole move).
pub(crate) struct FittedSegment {
    pub coefficients: Vec<f64>,
    /// What the solution was divided by: SF of thesis eq. 3.8 (closed_form), the grid peak
    /// of a constrained fit whose box was slack, else 1.
    pub normalisation: f64,
    pub objective: f64,
    pub peak: f64,
    pub fit_l2: f64,
    pub fit_l1: f64,
    pub report: SolverReport,
    pub warm: WarmStart,
}

/// ∫(u − f)² = BᵀQB − 2bᵀB + 1 (exact).
fn fit_l2(g: &Grid, b: &[f64]) -> f64 {
    let v = DVector::from_column_slice(b);
    ((v.transpose() * &g.gram * &v)[0] - 2.0 * g.rhs.dot(&v) + 1.0).max(0.0)
}

/// (1/N) Σ_j |u_j − f_j| over the full grid (u = +1 on the half grid), from f on the half
/// grid.
fn fit_l1(g: &Grid, f: &[f64]) -> f64 {
    f.iter()
        .zip(&g.weight)
        .map(|(v, w)| w * (1.0 - v).abs())
        .sum::<f64>()
        / g.points as f64
}

/// Fit one segment by `method` (docs/method.md §2.3–§2.6), warm-started from `seed` (a neighbouring
/// ρ's); its QP stops with [`ShapingError::Cancelled`] soon after `progress` is cancelled.
pub(crate) fn fit_segment(
    req: Valid<&DesignRequest>,
    method: FitMethod,
    g: &Grid,
    modes: &[f64],
    seg_time: f64,
    seed: &WarmStart,
    progress: &Progress,
) -> Result<FittedSegment, ShapingError> {
    let start = Instant::now();
    let omegas: Vec<f64> = window_frequencies(modes, req.window, req.window_points).concat();
    let (h, hw) = gains(g, &omegas, seg_time);
    let penalty = |b: &[f64]| {
        let v = &hw * DVector::from_column_slice(b);
        req.rho * v.norm_squared()
    };
    let closed_form = || -> Result<Vec<f64>, ShapingError> {
        let a = &g.gram + (hw.transpose() * &hw) * req.rho;
        let chol = a.cholesky().ok_or_else(|| ShapingError::SolverFailed {
            status: SolverStop::Factor,
            reason: "the normal equations are not positive definite".into(),
        })?;
        Ok(chol.solve(&g.rhs).as_slice().to_vec())
    };
    let closed_report = |status| SolverReport::without_qp(status, start);
    // closed_form divides by the continuous peak (docs/method.md §2.3, thesis eq. 3.8); the
    // constrained methods, whose box lives on the grid, by the grid peak, so the box just binds
    // there.
    let normalise = |b: Vec<f64>| {
        let p = OnGrid::new(g, b);
        let sf = g.continuous_peak(&p.b, &p.f);
        p.scaled(sf)
    };
    let normalise_on_grid = |p: OnGrid| {
        let sf = p.peak();
        p.scaled(sf)
    };
    let scale_cap = req.max_scale.map(|gmax| match g.basis {
        Basis::RampedSinusoid => (g.alphas.iter().map(|a| 1.0 / a).collect(), 3.0 / gmax),
        Basis::Versine => (vec![1.0; g.harmonics], 1.0 / gmax),
    });

    let (coefficients, objective, report, warm) = match method {
        FitMethod::ClosedForm => {
            let b = closed_form()?;
            let objective = fit_l2(g, &b) + penalty(&b);
            (
                normalise(b),
                objective,
                closed_report(SolverStatus::ClosedForm),
                WarmStart::default(),
            )
        }
        FitMethod::ConstrainedL2 | FitMethod::L1 => {
            let fit = if method == FitMethod::L1 {
                Fit::L1
            } else {
                Fit::L2
            };
            // constrained_l2 whose unconstrained optimum is feasible: that optimum is the
            // QP's (convexity), so it returns exactly the closed-form design (docs/method.md §2.4).
            if fit == Fit::L2 && req.max_scale.is_none() && req.max_window_magnitude.is_none() {
                let p = OnGrid::new(g, closed_form()?);
                if p.peak() <= 1.0 {
                    let objective = fit_l2(g, &p.b) + penalty(&p.b);
                    let report = closed_report(SolverStatus::UnconstrainedOptimum);
                    return Ok(finish(
                        g,
                        normalise_on_grid(p),
                        objective,
                        report,
                        WarmStart::default(),
                    ));
                }
            }
            let qp = Qp {
                grid: g,
                fit,
                rho: req.rho,
                hw: &hw,
                h: &h,
                scale_cap,
                window_cap: req.max_window_magnitude,
                progress,
            };
            let sol = match req.solver {
                QpSolver::ActiveSet => qp.solve_active_set(seed)?,
                QpSolver::Clarabel => qp.solve_clarabel(&seed.rows, req.cutting_planes)?,
            };
            let report = SolverReport {
                status: sol.status,
                algorithm: sol.algorithm,
                iterations: sol.iterations,
                rounds: sol.rounds,
                active_rows: sol.rows.len(),
                kkt: Some(sol.kkt),
                cached: false,
                time_ms: start.elapsed().as_secs_f64() * 1e3,
            };
            // A box that does not bind leaves headroom: use it, as every Γ assumes
            // max |f*| = 1 — unless a window cap forbids growing the profile.
            let warm = WarmStart {
                rows: sol.rows,
                b: sol.b.clone(),
            };
            let p = OnGrid::new(g, sol.b);
            let b = if p.peak() < 1.0 - 1e-6 && req.max_window_magnitude.is_none() {
                normalise_on_grid(p)
            } else {
                (p, 1.0)
            };
            (b, sol.objective, report, warm)
        }
    };
    Ok(finish(g, coefficients, objective, report, warm))
}

fn finish(
    g: &Grid,
    (profile, normalisation): (OnGrid, f64),
    objective: f64,
    report: SolverReport,
    warm: WarmStart,
) -> FittedSegment {
    FittedSegment {
        normalisation,
        peak: g.continuous_peak(&profile.b, &profile.f),
        fit_l2: fit_l2(g, &profile.b),
        fit_l1: fit_l1(g, &profile.f),
        coefficients: profile.b,
        objective,
        report,
        warm,
    }
}

/// A solved design: the command and the numbers only a fit knows. Opaque: what a
/// [`super::Designer`] gives and the operations on a design read.
#[derive(Debug, Clone)]
pub struct Solved {
    pub(crate) shape: Shape,
    pub(crate) normalisation: f64,
    /// max |g| (units of θ̈_BB): the true peak acceleration factor.
    pub(crate) peak: f64,
    pub(crate) max_abs_profile: f64,
    pub(crate) fit_l2: f64,
    pub(crate) fit_l1: f64,
    pub(crate) objective: Option<f64>,
    pub(crate) report: SolverReport,
    /// The active set and optimum of each distinct segment problem (to seed a
    /// neighbouring ρ).
    pub(crate) warm: Vec<WarmStart>,
}

impl Solved {
    /// The solver's report of this design (`solver` in its answer).
    pub fn report(&self) -> &SolverReport {
        &self.report
    }

    /// The command (its basis' coefficients, or a comparator's impulses).
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// The fit's optimal objective (thesis eq. 3.27–3.29); `None` where nothing was fitted.
    pub fn objective(&self) -> Option<f64> {
        self.objective
    }
}

/// Solve a validated request, warm-started from `seed` (a neighbouring ρ's), its QPs
/// polling `progress`: a cancel ends it with [`ShapingError::Cancelled`] within an
/// iteration of the solver, not after the whole design.
pub(crate) fn solve_with(
    req: Valid<&DesignRequest>,
    seed: &[WarmStart],
    progress: &Progress,
) -> Result<Solved, ShapingError> {
    let start = Instant::now();
    let method = match req.method.kind() {
        MethodKind::Fitted(m) => m,
        MethodKind::Comparator(c) => return comparator(req, c, start),
        MethodKind::Given => {
            let c = req.coefficients.as_deref().unwrap_or_default();
            return given(&req, c, start);
        }
    };
    let g = grid(req.basis, req.harmonics, req.grid_points);
    match req.basis {
        Basis::RampedSinusoid => {
            let modes = req.segment_modes(0);
            let fit = fit_segment(
                req,
                method,
                &g,
                modes,
                req.move_time,
                seed.first().unwrap_or(&WarmStart::default()),
                progress,
            )?;
            let sum: f64 = fit
                .coefficients
                .iter()
                .zip(&g.alphas)
                .map(|(b, a)| b / a)
                .sum();
            if sum <= 0.0 || !sum.is_finite() {
                return Err(ShapingError::Unusable {
                    reason: format!(
                        "Σ B*/α = {sum:.3e} ≤ 0: the profile moves backwards (docs/method.md §1.1); lower rho"
                    ),
                });
            }
            let scale = 3.0 / sum; // G = Γ²
            Ok(Solved {
                normalisation: fit.normalisation,
                peak: scale * fit.peak,
                max_abs_profile: fit.peak,
                fit_l2: fit.fit_l2,
                fit_l1: fit.fit_l1,
                objective: Some(fit.objective),
                report: fit.report,
                warm: vec![fit.warm],
                shape: Shape::RampedSinusoid {
                    coefficients: fit.coefficients,
                    alphas: g.alphas.clone(),
                    scale,
                },
            })
        }
        Basis::Versine => {
            let n = req.segments;
            let seg_time = req.move_time / n as f64;
            // Segments with the same mode list share one design.
            let mut distinct: Vec<(&[f64], FittedSegment)> = Vec::new();
            let mut index = Vec::with_capacity(n);
            for s in 0..n {
                let modes = req.segment_modes(s);
                if let Some(k) = distinct.iter().position(|(m, _)| *m == modes) {
                    index.push(k);
                } else {
                    let k = distinct.len();
                    let fit = fit_segment(
                        req,
                        method,
                        &g,
                        modes,
                        seg_time,
                        seed.get(k).unwrap_or(&WarmStart::default()),
                        progress,
                    )?;
                    distinct.push((modes, fit));
                    index.push(k);
                }
            }
            let mut segments = Vec::with_capacity(n);
            for (s, &k) in index.iter().enumerate() {
                let fit = &distinct[k].1;
                let sum: f64 = fit.coefficients.iter().sum();
                if sum <= 0.0 || !sum.is_finite() {
                    return Err(ShapingError::Unusable {
                        reason: format!(
                            "segment {s}: Σ B* = {sum:.3e} ≤ 0, the pulse delivers no velocity (docs/method.md §1.2); lower rho"
                        ),
                    });
                }
                segments.push(VersineSegment {
                    coefficients: fit.coefficients.clone(),
                    gamma: 1.0 / sum,
                    sign: if s < n / 2 { 1.0 } else { -1.0 },
                });
            }
            let per_segment = |f: &dyn Fn(&FittedSegment) -> f64| {
                index.iter().map(|&k| f(&distinct[k].1)).sum::<f64>() / n as f64
            };
            let peak = segments
                .iter()
                .zip(&index)
                .map(|(s, &k)| s.gamma * distinct[k].1.peak)
                .fold(0.0, f64::max);
            let max_abs_profile = distinct.iter().map(|(_, f)| f.peak).fold(0.0, f64::max);
            let report = SolverReport {
                // The weakest status of the segments: almost_solved, then a real QP solve.
                status: [SolverStatus::AlmostSolved, SolverStatus::Solved]
                    .into_iter()
                    .find(|want| distinct.iter().any(|(_, f)| f.report.status == *want))
                    .unwrap_or(distinct[0].1.report.status),
                algorithm: distinct[0].1.report.algorithm,
                iterations: distinct.iter().map(|(_, f)| f.report.iterations).sum(),
                rounds: distinct.iter().map(|(_, f)| f.report.rounds).sum(),
                active_rows: distinct.iter().map(|(_, f)| f.report.active_rows).sum(),
                kkt: distinct
                    .iter()
                    .filter_map(|(_, f)| f.report.kkt)
                    .reduce(super::KktResiduals::max),
                cached: false,
                time_ms: start.elapsed().as_secs_f64() * 1e3,
            };
            Ok(Solved {
                normalisation: distinct
                    .iter()
                    .map(|(_, f)| f.normalisation)
                    .fold(0.0, f64::max),
                peak,
                max_abs_profile,
                fit_l2: per_segment(&|f| f.fit_l2),
                fit_l1: per_segment(&|f| f.fit_l1),
                objective: Some(per_segment(&|f| f.objective)),
                report,
                warm: distinct.into_iter().map(|(_, f)| f.warm).collect(),
                shape: Shape::Versine { segments },
            })
        }
    }
}

/// A command of explicit coefficients (`"method": "given"`): B*_l of the ramped sinusoid
/// (`harmonics` of them), or of the versine, one list for every segment (`harmonics`) or
/// segment after segment (`segments × harmonics`). Taken as they are, without
/// normalisation: G = 3 / Σ B*/α (thesis eq. 3.14, docs/optimize.md) for the ramped
/// sinusoid, Γ_V,s = 1 / Σ_l B*_{s,l} (thesis eq. 3.16) per versine segment, so the move is
/// rest to rest and travels the bang-bang distance for any coefficients whose sum is not 0.
/// A list whose sum is negative is the same command as its negation (G or Γ_V takes the
/// sign): it is taken negated, so that G and Γ_V are positive and the fit reported is the
/// command's.
pub(crate) fn given(
    req: &DesignRequest,
    coefficients: &[f64],
    start: Instant,
) -> Result<Solved, ShapingError> {
    let l = req.harmonics;
    let n = req.segments;
    let given: Vec<&[f64]> = match req.basis {
        Basis::RampedSinusoid if coefficients.len() == l => vec![coefficients],
        Basis::Versine if coefficients.len() == l => vec![coefficients; n],
        Basis::Versine if coefficients.len() == n * l => coefficients.chunks(l).collect(),
        _ => {
            let expected = match req.basis {
                Basis::RampedSinusoid => format!("{l} coefficients (harmonics)"),
                Basis::Versine => format!(
                    "{l} coefficients (harmonics, one list for every segment) or {} \
                     (segments × harmonics, segment after segment)",
                    n * l
                ),
            };
            return Err(ShapingError::invalid(
                "coefficients",
                format!("{} items", coefficients.len()),
                expected,
            ));
        }
    };
    for (i, &b) in coefficients.iter().enumerate() {
        super::limits::COEFFICIENT.check(&format!("coefficients[{i}]"), b)?;
    }
    let g = grid(req.basis, l, req.grid_points);
    // Σ B*/α (the ramped sinusoid's G = 3 / Σ) or Σ B* (the versine's Γ_V = 1 / Σ).
    let sum_of = |b: &[f64]| -> f64 {
        match req.basis {
            Basis::RampedSinusoid => b.iter().zip(&g.alphas).map(|(b, a)| b / a).sum(),
            Basis::Versine => b.iter().sum(),
        }
    };
    let lists: Vec<Vec<f64>> = given
        .iter()
        .map(|b| {
            let sign = if sum_of(b) < 0.0 { -1.0 } else { 1.0 };
            b.iter().map(|x| sign * x).collect()
        })
        .collect();
    let on_grid: Vec<OnGrid> = lists.iter().map(|b| OnGrid::new(&g, b.clone())).collect();
    let peaks: Vec<f64> = on_grid
        .iter()
        .map(|p| g.continuous_peak(&p.b, &p.f))
        .collect();
    let count = on_grid.len() as f64;
    let fit_l2_mean = on_grid.iter().map(|p| fit_l2(&g, &p.b)).sum::<f64>() / count;
    let fit_l1_mean = on_grid.iter().map(|p| fit_l1(&g, &p.f)).sum::<f64>() / count;
    let max_abs_profile = peaks.iter().copied().fold(0.0, f64::max);
    let report = SolverReport::without_qp(SolverStatus::Given, start);
    let (shape, peak) = match req.basis {
        Basis::RampedSinusoid => {
            let sum = sum_of(&lists[0]);
            // A sum so small that G = 3 / Σ overflows has no finite command either.
            if !(sum > 0.0 && (3.0 / sum).is_finite()) {
                return Err(ShapingError::invalid(
                    "coefficients",
                    format!("Σ B*/α = {:.3e}", sum_of(given[0])),
                    "coefficients with Σ B*/α ≠ 0 (a profile that moves, thesis eq. 3.14), \
                     |Σ| at least 3 / f64::MAX ≈ 1.7e-308 so that G = 3 / Σ B*/α is finite",
                ));
            }
            let scale = 3.0 / sum;
            let shape = Shape::RampedSinusoid {
                coefficients: lists[0].clone(),
                alphas: g.alphas.clone(),
                scale,
            };
            (shape, scale * peaks[0])
        }
        Basis::Versine => {
            let mut segments = Vec::with_capacity(n);
            let mut peak = 0.0_f64;
            for (s, (b, p)) in lists.iter().zip(&peaks).enumerate() {
                let sum = sum_of(b);
                // A sum so small that Γ_V = 1 / Σ overflows has no finite command either.
                if !(sum > 0.0 && (1.0 / sum).is_finite()) {
                    return Err(ShapingError::invalid(
                        "coefficients",
                        format!("segment {s}: Σ B* = {:.3e}", sum_of(given[s])),
                        "coefficients with Σ B* ≠ 0 in every segment (a pulse that delivers \
                         velocity, thesis eq. 3.16), |Σ| at least 1 / f64::MAX ≈ 5.6e-309 so \
                         that Γ_V = 1 / Σ B* is finite",
                    ));
                }
                peak = peak.max(p / sum);
                segments.push(VersineSegment {
                    coefficients: b.clone(),
                    gamma: 1.0 / sum,
                    sign: if s < n / 2 { 1.0 } else { -1.0 },
                });
            }
            (Shape::Versine { segments }, peak)
        }
    };
    Ok(Solved {
        shape,
        normalisation: 1.0,
        peak,
        max_abs_profile,
        fit_l2: fit_l2_mean,
        fit_l1: fit_l1_mean,
        objective: None,
        report,
        warm: Vec::new(),
    })
}

/// Explicit coefficients (as [`given`] takes them) divided list by list by their continuous
/// peak max_τ |Σ_l B_l Φ_l(τ)|: the same command (G and Γ_V absorb the factor), with
/// max |f*| = 1 as every fitted design has.
pub(crate) fn normalised_given(req: &DesignRequest, coefficients: &[f64]) -> Vec<f64> {
    let g = grid(req.basis, req.harmonics, req.grid_points);
    coefficients
        .chunks(req.harmonics)
        .flat_map(|b| {
            let p = OnGrid::new(&g, b.to_vec());
            let peak = g.continuous_peak(&p.b, &p.f);
            let sf = if peak > 0.0 { peak } else { 1.0 };
            p.b.into_iter().map(move |x| x / sf)
        })
        .collect()
}

/// The impulse sequence of one shaper for mode ω (docs/method.md §5): (time s, amplitude), summing
/// to 1. MZV (Singhose's modified ZV, as in Klipper): [a, (√2 − 1)K', a K'²]/Σ at
/// [0, 0.375, 0.75] T_d, a = 1 − 1/√2, K' = exp(−0.75 ζπ/√(1−ζ²)). Two- and three-hump
/// EI (Singhose, Seering & Singer 1997, undamped closed forms for tolerance V, each later
/// impulse scaled by a further K as Klipper's `shaper_calibrate.py` does for damping):
/// 2-hump [a₁, (½ − a₁)K, (½ − a₁)K², a₁K³] at [0, ½, 1, 1½] T_d with X = (V²(√(1−V²)+1))^⅓,
/// a₁ = (3X² + 2X + 3V²)/(16X); 3-hump [a₁, ¼(1−V)K, (½(1+V) − 2a₁)K², ¼(1−V)K³, a₁K⁴] at
/// [0, ½, 1, 1½, 2] T_d with a₁ = (1 + 3V + 2√(2V(V+1)))/16; both normalised to unit sum.
pub fn shaper(kind: Shaper, omega: f64, zeta: f64, v: f64) -> Vec<(f64, f64)> {
    let root = (1.0 - zeta * zeta).sqrt();
    let k = (-zeta * PI / root).exp();
    let td = 2.0 * PI / (omega * root);
    match kind {
        Shaper::Zv => vec![(0.0, 1.0 / (1.0 + k)), (td / 2.0, k / (1.0 + k))],
        Shaper::Zvd => {
            let d = (1.0 + k) * (1.0 + k);
            vec![(0.0, 1.0 / d), (td / 2.0, 2.0 * k / d), (td, k * k / d)]
        }
        Shaper::Ei => {
            let (z, z2, z3) = (zeta, zeta * zeta, zeta * zeta * zeta);
            let a1 =
                0.24968 + 0.24961 * v + (0.80008 + 1.23328 * v) * z + (0.49599 + 3.17316 * v) * z2;
            let a3 =
                0.25149 + 0.21474 * v + (-0.83249 + 1.41498 * v) * z + (0.85181 - 4.90094 * v) * z2;
            let t2 = td
                * (0.4999
                    + (0.46159 * v + 8.57843 * v * v) * z
                    + (4.26169 * v - 108.644 * v * v) * z2
                    + (1.75601 * v + 336.989 * v * v) * z3);
            if zeta == 0.0 {
                vec![
                    (0.0, (1.0 + v) / 4.0),
                    (td / 2.0, (1.0 - v) / 2.0),
                    (td, (1.0 + v) / 4.0),
                ]
            } else {
                vec![(0.0, a1), (t2, 1.0 - a1 - a3), (td, a3)]
            }
        }
        Shaper::Mzv => {
            let k = (-0.75 * zeta * PI / root).exp();
            let a = 1.0 - 1.0 / 2f64.sqrt();
            unit_sum(vec![
                (0.0, a),
                (0.375 * td, (2f64.sqrt() - 1.0) * k),
                (0.75 * td, a * k * k),
            ])
        }
        Shaper::TwoHumpEi => {
            let v2 = v * v;
            let x = (v2 * ((1.0 - v2).sqrt() + 1.0)).cbrt();
            let a1 = (3.0 * x * x + 2.0 * x + 3.0 * v2) / (16.0 * x);
            let a2 = (0.5 - a1) * k;
            unit_sum(vec![
                (0.0, a1),
                (0.5 * td, a2),
                (td, a2 * k),
                (1.5 * td, a1 * k * k * k),
            ])
        }
        Shaper::ThreeHumpEi => {
            let k2 = k * k;
            let a1 = 0.0625 * (1.0 + 3.0 * v + 2.0 * (2.0 * (v + 1.0) * v).sqrt());
            let a2 = 0.25 * (1.0 - v) * k;
            unit_sum(vec![
                (0.0, a1),
                (0.5 * td, a2),
                (td, (0.5 * (1.0 + v) - 2.0 * a1) * k2),
                (1.5 * td, a2 * k2),
                (2.0 * td, a1 * k2 * k2),
            ])
        }
    }
}

fn unit_sum(mut impulses: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let sum: f64 = impulses.iter().map(|x| x.1).sum();
    for x in &mut impulses {
        x.1 /= sum;
    }
    impulses
}

/// The least fraction of the move an input shaper leaves to its bang-bang (docs/method.md
/// §5): a shorter one would command an acceleration past any robot's (it grows as the inverse
/// square of what is left).
pub const SHAPER_MIN_BASE: f64 = 1e-9;

/// Largest impulse train of a convolved shaper (ZV: 2ⁿ, ZVD, MZV and EI: 3ⁿ, 2-hump EI:
/// 4ⁿ, 3-hump EI: 5ⁿ impulses for n modes): every sample of the command sums over it.
pub const MAX_IMPULSES: usize = 729;

fn comparator(
    req: Valid<&DesignRequest>,
    kind: Comparator,
    start: Instant,
) -> Result<Solved, ShapingError> {
    let shape = match kind {
        Comparator::BangBang => Shape::bang_bang(),
        Comparator::Polynomial => Shape::Polynomial,
        Comparator::Shaper(s) => {
            // Convolve one shaper per mode: times add, amplitudes multiply.
            let modes = req.all_modes();
            let per_mode = s.impulses();
            let count = per_mode.saturating_pow(modes.len() as u32);
            if count > MAX_IMPULSES {
                return Err(ShapingError::invalid(
                    "modes",
                    format!("{} modes", modes.len()),
                    format!(
                        "at most {MAX_IMPULSES} impulses in the convolved {:?} shaper ({per_mode}^modes = {count})",
                        req.method
                    ),
                ));
            }
            let mut train = vec![(0.0, 1.0)];
            for w in modes {
                let one = shaper(s, w, req.damping, req.ei_tolerance);
                train = train
                    .iter()
                    .flat_map(|&(t1, a1)| one.iter().map(move |&(t2, a2)| (t1 + t2, a1 * a2)))
                    .collect();
            }
            let duration = train.iter().map(|x| x.0).fold(0.0, f64::max);
            // The bang-bang left after the shaper takes at least SHAPER_MIN_BASE of the move:
            // its acceleration grows as the inverse square of what is left, and a move a few
            // ulps past the shaper overflowed the fit error.
            if duration >= req.move_time * (1.0 - SHAPER_MIN_BASE) {
                return Err(ShapingError::invalid(
                    "move_time",
                    req.move_time,
                    format!(
                        "more than the {:?} shaper's duration {duration:.4} s for modes {:?}, by a \
                         fraction {SHAPER_MIN_BASE:e} of the move at least (its bang-bang would have \
                         no time left)",
                        req.method,
                        req.all_modes()
                    ),
                ));
            }
            Shape::impulses(
                train
                    .into_iter()
                    .map(|(t, a)| (t / req.move_time, a))
                    .collect(),
                1.0 - duration / req.move_time,
            )
        }
    };
    // Fit errors against the bang-bang reference u, like the fitted designs.
    let n = req.grid_points;
    let fit_l1 = (0..n)
        .map(|j| {
            let t = (j as f64 + 0.5) / n as f64;
            let u = if t < 0.5 { 1.0 } else { -1.0 };
            (u - shape.profile(t)).abs()
        })
        .sum::<f64>()
        / n as f64;
    let mut breaks = shape.breaks();
    breaks.push(0.5);
    // An impulse-train command is constant between its breaks: one node per piece is exact.
    let panels = if matches!(shape, Shape::Polynomial) {
        8
    } else {
        1
    };
    let fit_l2 = super::quadrature::nodes_with_breaks(&breaks, panels)
        .into_iter()
        .map(|(t, w)| {
            let u = if t < 0.5 { 1.0 } else { -1.0 };
            w * (u - shape.profile(t)).powi(2)
        })
        .sum();
    let peak = shape.peak();
    Ok(Solved {
        normalisation: 1.0,
        peak,
        max_abs_profile: 1.0,
        fit_l2,
        fit_l1,
        objective: None,
        report: SolverReport::without_qp(SolverStatus::ClosedForm, start),
        warm: Vec::new(),
        shape,
    })
}
