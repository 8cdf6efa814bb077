//! The constrained fits of docs/method.md §2.4–§2.6 (thesis eq. 3.27–3.29 for `l1`, the
//! box-constrained eq. 3.5–3.7 for `constrained_l2`) as convex QPs in the L coefficients B:
//!
//! ```text
//!     l1:              minimise 1 − gᵀB + ρ ‖Hw B‖²
//!     constrained_l2:  minimise BᵀQB − 2bᵀB + 1 + ρ ‖Hw B‖²
//!     subject to       −1 ≤ Φ(τ_j) B ≤ 1 on the half grid (both bases are symmetric)
//!                      cᵀB ≥ 3/G_max (RS) or 1/G_max (versine)         (max_scale)
//!                      −ε ≤ h(W_i) B ≤ ε at every penalised W_i       (max_window_magnitude)
//! ```
//!
//! with E_ω(B) = ‖Hw B‖² (docs/method.md §2.2), Q and b the exact Gram matrix and ∫uΦ, g the L1
//! fit's linear term. Two solvers:
//!
//! - [`active_set`] (the default): Goldfarb & Idnani's dual active-set method on the dense
//!   L-dimensional problem with every row of the grid, warm-started from the active set of a
//!   neighbouring ρ. Its Hessian G = 2Q + 2ρHwᵀHw (`constrained_l2`) is factored by a QR of
//!   [√2 L_Qᵀ; √(2ρ) Hw] rather than by forming the normal matrix. The `l1` Hessian
//!   2ρHwᵀHw is only semidefinite (numerically: Hw's rows, gains at nearby frequencies, are
//!   close to collinear), so `l1` is solved by proximal-point iterations (Rockafellar 1976):
//!   each minimises the objective plus δₖ (B − Bₖ)ᵀQ(B − Bₖ), a strictly convex QP, from the
//!   previous iterate's active set, with decreasing weights δₖ relative to the curvature
//!   scale ρ tr(HwᵀHw)/tr(Q) ([`Qp::solve_active_set`]), until the profile moves by less than
//!   1e-11 in L2 norm or the active set found is optimal for the unregularised problem
//!   (its exact optimum is then taken); the limit is an optimum of the unregularised
//!   problem. A warm start ([`WarmStart`]) takes the neighbouring ρ's optimum as its first
//!   centre B₀. ρ = 0 `l1` is an LP: clarabel solves it.
//! - [`clarabel`]: the interior-point solver, by cutting planes or with every box row: the
//!   verifier (`"solver": "clarabel"`).
//!
//! Both report the same KKT residuals of the unregularised problem ([`Qp::kkt`]).
#![allow(non_snake_case)]

pub mod active_set;
mod clarabel;

use nalgebra::{DMatrix, DVector};

use self::active_set::{Bound, Outcome, RowBlock, Solver, dot};
use super::grid::Grid;
use super::result::{Algorithm, KktResiduals, SolverStatus};
use super::{ShapingError, SolverStop};
use crate::progress::Progress;

/// The fit term of the objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Fit {
    /// ∫ (u − f)² dτ = BᵀQB − 2bᵀB + 1.
    L2,
    /// (1/N) Σ |u_j − f_j| = 1 − gᵀB inside the box.
    L1,
}

/// One QP: fit + ρ ‖Hw B‖², the box on the grid, and the optional caps.
pub(crate) struct Qp<'a> {
    pub grid: &'a Grid,
    pub fit: Fit,
    pub rho: f64,
    /// W_i h_l(W_i): E_ω(B) = ‖Hw B‖² (docs/method.md §2.2).
    pub hw: &'a DMatrix<f64>,
    /// h_l(W_i): |F*(W_i)| = |h_i · B|, for the window cap.
    pub h: &'a DMatrix<f64>,
    /// Linear cap c · B ≥ lower (peak-acceleration cap: Σ B/α ≥ 3/G_max, or Σ B ≥ 1/G_max).
    pub scale_cap: Option<(Vec<f64>, f64)>,
    pub window_cap: Option<f64>,
    /// Polled at every active-set iteration and proximal round, and by clarabel at every
    /// interior-point iteration: a cancel ends the solve with [`ShapingError::Cancelled`].
    pub progress: &'a Progress,
}

/// What one solve hands the solve of a neighbouring ρ: its active set and its optimum (the
/// first proximal centre of `l1`); empty for a cold start.
#[derive(Debug, Clone, Default)]
pub(crate) struct WarmStart {
    pub rows: Vec<Bound>,
    pub b: Vec<f64>,
}

/// Active bounds with their multipliers.
type Multipliers = Vec<(Bound, f64)>;

/// Rows of L coefficients, row-major, with their lower and upper bounds.
type RowSet<'a> = (&'a [f64], Option<f64>, Option<f64>);

/// Row `i` of `sets`, rows numbered across the sets in order, with its bounds.
fn row_of<'a>(sets: &[RowSet<'a>], L: usize, i: usize) -> RowSet<'a> {
    let mut start = 0;
    for &(rows, lower, upper) in sets {
        let count = rows.len() / L;
        if i < start + count {
            let k = i - start;
            return (&rows[k * L..(k + 1) * L], lower, upper);
        }
        start += count;
    }
    unreachable!("active rows are rows of the problem")
}

/// A solved QP.
pub(crate) struct QpSolution {
    pub b: Vec<f64>,
    /// The objective with its constant: the fit plus ρ E_ω.
    pub objective: f64,
    /// solved, or (clarabel) almost_solved.
    pub status: SolverStatus,
    /// active_set or clarabel.
    pub algorithm: Algorithm,
    /// Active-set iterations (constraints added or dropped), or interior-point iterations
    /// summed over the cutting-plane rounds.
    pub iterations: u32,
    /// Proximal-point rounds (active set, `l1`), or cutting-plane rounds (clarabel).
    pub rounds: u32,
    /// The active set at the optimum (active set), or the box rows of the last QP (clarabel).
    pub rows: Vec<Bound>,
    pub kkt: KktResiduals,
}

/// Proximal weights relative to the curvature scale: the first, the decay per round, the
/// floor (module docs).
const PROX_START: f64 = 1e-6;
const PROX_WARM_START: f64 = 1e-7;
const PROX_DECAY: f64 = 1e-4;
const PROX_FLOOR: f64 = 1e-12;
/// Proximal rounds end when the profile moves by less than this (L2 norm, relative).
const PROX_TOL: f64 = 1e-11;
const MAX_PROX_ROUNDS: u32 = 200;
/// The null-space optimum of an active set is taken when its KKT residuals are below this.
const SUBSPACE_TOL: f64 = 1e-10;
/// Active-set iterations per solve: many times what any problem here needs (≈ 2–4 L).
const MAX_ITERATIONS: u32 = 20_000;

impl Qp<'_> {
    fn harmonics(&self) -> usize {
        self.grid.harmonics
    }

    /// Rows of h, row-major (the window cap's rows).
    fn h_rows(&self) -> Vec<f64> {
        self.h.transpose().as_slice().to_vec()
    }

    /// The rows in the order the active set numbers them: the half grid (j < ⌈N/2⌉), the
    /// scale cap, then the window cap's frequencies; row-major with their bounds.
    fn row_sets<'b>(&'b self, h_rows: &'b [f64]) -> Vec<RowSet<'b>> {
        let mut sets: Vec<RowSet> = vec![(&self.grid.phi, Some(-1.0), Some(1.0))];
        if let Some((c, lower)) = &self.scale_cap {
            sets.push((c, Some(*lower), None));
        }
        if let Some(eps) = self.window_cap {
            sets.push((h_rows, Some(-eps), Some(eps)));
        }
        sets
    }

    /// The linear term a of ½BᵀGB + aᵀB.
    fn linear(&self) -> DVector<f64> {
        match self.fit {
            Fit::L2 => &self.grid.rhs * -2.0,
            Fit::L1 => -&self.grid.l1_gain,
        }
    }

    /// G B for the unregularised Hessian, without forming HwᵀHw; `hw_t` = Hwᵀ (formed once
    /// by a caller with several products).
    fn hessian_times(&self, hw_t: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
        let mut g = hw_t * (self.hw * b) * (2.0 * self.rho);
        if self.fit == Fit::L2 {
            g += &self.grid.gram * b * 2.0;
        }
        g
    }

    /// The objective with its constant (the fit inside the box, plus ρ E_ω).
    pub fn objective(&self, b: &[f64]) -> f64 {
        let v = DVector::from_column_slice(b);
        let penalty = self.rho * (self.hw * &v).norm_squared();
        let fit = match self.fit {
            Fit::L2 => {
                (v.transpose() * &self.grid.gram * &v)[0] - 2.0 * self.grid.rhs.dot(&v) + 1.0
            }
            Fit::L1 => 1.0 - self.grid.l1_gain.dot(&v),
        };
        fit + penalty
    }

    /// KKT residuals of the unregularised problem at B with multipliers on the bounds:
    /// stationarity ‖GB + a − Σ uᵢnᵢ‖∞ relative to max(‖a‖∞, ‖GB‖∞); the largest bound
    /// violation (box: in units of f*); the largest negative multiplier relative to the
    /// largest; the largest uᵢ·slackᵢ.
    pub fn kkt(&self, b: &[f64], multipliers: &[(Bound, f64)]) -> KktResiduals {
        let L = self.harmonics();
        let h_rows = self.h_rows();
        let sets = self.row_sets(&h_rows);
        let x = DVector::from_column_slice(b);
        let a = self.linear();
        let gx = self.hessian_times(&self.hw.transpose(), &x);
        let mut r = &gx + &a;
        let mut complementarity = 0.0_f64;
        let mut umax = 0.0_f64;
        let mut uneg = 0.0_f64;
        for &(c, u) in multipliers {
            let (row, lo, hi) = row_of(&sets, L, c.row);
            let v = dot(row, b);
            let (sign, slack) = if c.upper {
                (-1.0, hi.map_or(0.0, |h| h - v))
            } else {
                (1.0, lo.map_or(0.0, |l| v - l))
            };
            for (ri, p) in r.iter_mut().zip(row) {
                *ri -= u * sign * p;
            }
            complementarity = complementarity.max((u * slack).abs());
            umax = umax.max(u.abs());
            uneg = uneg.max(-u);
        }
        // Row · B over every block, no row list: the grid's (the first) by one product.
        let primal = sets
            .iter()
            .enumerate()
            .fold(0.0_f64, |m, (k, &(rows, lo, hi))| {
                let values: Vec<f64> = if k == 0 {
                    self.grid.values(b)
                } else {
                    rows.chunks_exact(L).map(|row| dot(row, b)).collect()
                };
                values.iter().fold(m, |m, &v| {
                    let below = lo.map_or(0.0, |l| l - v);
                    let above = hi.map_or(0.0, |h| v - h);
                    m.max(below).max(above)
                })
            });
        let scale = a.amax().max(gx.amax()).max(f64::MIN_POSITIVE);
        KktResiduals {
            stationarity: r.amax() / scale,
            primal_infeasibility: primal,
            dual_infeasibility: if umax > 0.0 { uneg / umax } else { 0.0 },
            complementarity,
        }
    }

    /// Upper-triangular R_G with R_GᵀR_G = G + 2δQ, by a QR of stacked square roots (no
    /// normal matrix formed), and the Cholesky factor of Q.
    fn factor(&self, delta: f64) -> Result<(DMatrix<f64>, DMatrix<f64>), ShapingError> {
        let L = self.harmonics();
        let not_pd = || ShapingError::SolverFailed {
            status: SolverStop::Factor,
            reason: "the Hessian of the QP is not positive definite".into(),
        };
        let lq = self.grid.gram.clone().cholesky().ok_or_else(not_pd)?.l();
        let q_weight = match self.fit {
            Fit::L2 => 2.0 + 2.0 * delta,
            Fit::L1 => 2.0 * delta,
        };
        let m = self.hw.nrows();
        let mut S = DMatrix::zeros(m + L, L);
        S.view_mut((0, 0), (m, L))
            .copy_from(&(self.hw * (2.0 * self.rho).sqrt()));
        S.view_mut((m, 0), (L, L))
            .copy_from(&(lq.transpose() * q_weight.sqrt()));
        // nalgebra's R has a nonnegative diagonal.
        let R = S.qr().r();
        let dmin = (0..L).map(|i| R[(i, i)]).fold(f64::INFINITY, f64::min);
        let dmax = (0..L).map(|i| R[(i, i)]).fold(0.0, f64::max);
        if dmin.is_nan() || dmin <= 1e-15 * dmax {
            return Err(not_pd());
        }
        Ok((R, lq))
    }

    /// The normal n and bound b of a one-sided constraint nᵀB ≥ b; `sets` are
    /// [`Qp::row_sets`].
    fn constraint(&self, sets: &[RowSet], c: Bound) -> (DVector<f64>, f64) {
        let (row, lower, upper) = row_of(sets, self.harmonics(), c.row);
        let v = DVector::from_column_slice(row);
        if c.upper {
            (-v, -upper.expect("an upper bound is active"))
        } else {
            (v, lower.expect("a lower bound is active"))
        }
    }

    /// The exact optimum of the unregularised QP with `active` held as equalities, by the
    /// null-space method: B = B_p + Z y with N_Aᵀ Z = 0, (ZᵀGZ) y = −Zᵀ(a + G B_p), the
    /// directions where ZᵀGZ is flat to rounding left at zero; then u = R⁻¹Q₁ᵀ(GB + a) with
    /// N_A = Q₁R. This ends the proximal-point iterations once they have found the active
    /// set. None when the active normals are (numerically) dependent.
    fn subspace_optimum(
        &self,
        active: &[Bound],
        h_rows: &[f64],
    ) -> Option<(Vec<f64>, Multipliers)> {
        let L = self.harmonics();
        let q = active.len();
        let a = self.linear();
        let mut N = DMatrix::zeros(L, q);
        let mut bA = DVector::zeros(q);
        let sets = self.row_sets(h_rows);
        for (k, &c) in active.iter().enumerate() {
            let (nv, b) = self.constraint(&sets, c);
            N.set_column(k, &nv);
            bA[k] = b;
        }
        let (bp, Z, qr) = if q == 0 {
            (DVector::zeros(L), DMatrix::identity(L, L), None)
        } else {
            let qr = N.qr();
            let R = qr.r();
            let d: Vec<f64> = (0..q).map(|i| R[(i, i)]).collect();
            let dmax = d.iter().fold(0.0_f64, |m, v| m.max(*v));
            if d.iter().any(|v| v.is_nan() || *v <= 1e-12 * dmax) {
                return None;
            }
            let Q1 = qr.q();
            let bp = &Q1 * R.tr_solve_upper_triangular(&bA)?;
            let mut qt = DMatrix::identity(L, L);
            qr.q_tr_mul(&mut qt);
            let Z = qt.rows(q, L - q).transpose();
            (bp, Z, Some((Q1, R)))
        };
        let hw_t = self.hw.transpose();
        let mut x = bp.clone();
        if L > q {
            let gz = DMatrix::from_columns(
                &(0..L - q)
                    .map(|k| self.hessian_times(&hw_t, &Z.column(k).into_owned()))
                    .collect::<Vec<_>>(),
            );
            let hz = Z.transpose() * &gz;
            let rhs = Z.transpose() * (&a + self.hessian_times(&hw_t, &bp));
            let eig = hz.symmetric_eigen();
            let top = eig.eigenvalues.amax();
            let mut y = DVector::zeros(L - q);
            for (k, &lam) in eig.eigenvalues.iter().enumerate() {
                if lam > 1e-13 * top {
                    let v = eig.eigenvectors.column(k);
                    y -= v * (v.dot(&rhs) / lam);
                }
            }
            x += &Z * y;
        }
        let u = match &qr {
            None => DVector::zeros(0),
            Some((Q1, R)) => {
                let grad = self.hessian_times(&hw_t, &x) + &a;
                R.solve_upper_triangular(&(Q1.transpose() * grad))?
            }
        };
        let multipliers = active.iter().copied().zip(u.iter().copied()).collect();
        Some((x.as_slice().to_vec(), multipliers))
    }

    /// What the caller gets for a certificate of infeasibility: which caps conflict.
    fn infeasible(&self, certificate: &[(Bound, f64)]) -> ShapingError {
        let nh = self.grid.tau.len();
        let cap_row = self.scale_cap.as_ref().map(|_| nh);
        let mut box_rows = 0;
        let mut names = Vec::new();
        for (c, _) in certificate {
            if c.row < nh {
                box_rows += 1;
            } else if Some(c.row) == cap_row {
                names.push("max_scale".to_string());
            } else if !names.iter().any(|n| n == "max_window_magnitude") {
                names.push("max_window_magnitude".to_string());
            }
        }
        // With no cap among them, only the box is left, which f* = 0 meets: the penalty's
        // scale broke the solve, and no cap is there to loosen.
        let advice = if names.is_empty() {
            "no cap takes part, so it is the frequency penalty itself: check the modes and \
             the window against what the harmonics can shape over the move time"
        } else {
            "loosen a cap"
        };
        if box_rows > 0 {
            names.insert(0, format!("the box |f*| ≤ 1 at {box_rows} grid points"));
        }
        ShapingError::Infeasible {
            reason: format!(
                "{} cannot all hold (a nonnegative combination of these constraints reads 0 > 0); {advice}",
                names.join(", ")
            ),
        }
    }

    /// Solve by the dual active-set method (module docs), from `seed` (the active set and
    /// optimum of a neighbouring problem, or empty for a cold start).
    pub fn solve_active_set(&self, seed: &WarmStart) -> Result<QpSolution, ShapingError> {
        if self.fit == Fit::L1 && self.rho == 0.0 {
            // An LP: no strictly convex model to iterate on.
            return self.solve_clarabel(&seed.rows, true);
        }
        // l1: proximal weights δ_k = s · max(10⁻⁶ · 10⁻⁴⁽ᵏ⁻¹⁾, 10⁻¹²), k = 1, 2, …, relative
        // to the curvature scale s = ρ tr(HwᵀHw)/tr(Q): a start that finds the active set
        // nearly, then weights small enough that the iterates settle in a round or two (the
        // active-set iterations hardly depend on the first weight, 10⁻⁷..10⁻¹; the rounds do,
        // and each costs a factorisation and two full scans: 1.4 rounds per ρ here against
        // 2.6 with 10⁻³ · 10⁻²⁽ᵏ⁻¹⁾ over the 25 ρ of `cargo bench --bench shaping`). A warm
        // start already has its active set and its centre (the neighbour's optimum) about
        // right: it starts at 10⁻⁷, which keeps the free directions of the nearly singular
        // Hessian near that centre while the set shifts (about 25 % fewer iterations along
        // a 100-ρ sweep than 10⁻⁹ around 0; larger weights take more rounds).
        let curvature = self.rho * self.hw.norm_squared() / self.grid.gram.trace();
        let warm = !seed.rows.is_empty() && seed.b.len() == self.harmonics();
        let first = if warm { PROX_WARM_START } else { PROX_START };
        let delta_at = |round: u32| match self.fit {
            Fit::L2 => 0.0,
            Fit::L1 => curvature * (first * PROX_DECAY.powi(round as i32 - 1)).max(PROX_FLOOR),
        };
        let h_rows = self.h_rows();
        let L = self.harmonics();
        let scan = &self.grid.scan;
        let blocks: Vec<RowBlock> = self
            .row_sets(&h_rows)
            .into_iter()
            .enumerate()
            .map(|(k, (rows, lo, hi))| match k {
                0 => RowBlock::borrowed(rows, scan, lo, hi),
                _ => RowBlock::new(rows, L, lo, hi),
            })
            .collect();
        let a = self.linear();
        let mut center = if warm {
            DVector::from_column_slice(&seed.b)
        } else {
            DVector::zeros(self.harmonics())
        };
        let mut active_seed = seed.rows.clone();
        let mut iterations = 0;
        for round in 1..=MAX_PROX_ROUNDS {
            let delta = delta_at(round);
            let (factor, lq) = self.factor(delta)?;
            let mut solver =
                Solver::new(&factor, &blocks).ok_or_else(|| ShapingError::SolverFailed {
                    status: SolverStop::Factor,
                    reason: "the Hessian factor is singular".into(),
                })?;
            solver.warm_start(&active_seed);
            // Proximal term δ (B − c)ᵀQ(B − c): linear part −2δQc.
            let shifted = if delta > 0.0 {
                &a - &self.grid.gram * &center * (2.0 * delta)
            } else {
                a.clone()
            };
            if self.progress.is_cancelled() {
                return Err(ShapingError::Cancelled);
            }
            let (x, active) = match solver.solve(&shifted, MAX_ITERATIONS, self.progress) {
                Outcome::Optimal {
                    x,
                    active,
                    iterations: it,
                } => {
                    iterations += it;
                    (DVector::from_vec(x), active)
                }
                Outcome::Infeasible { certificate } => return Err(self.infeasible(&certificate)),
                Outcome::Cancelled => return Err(ShapingError::Cancelled),
                Outcome::IterationLimit { iterations } => {
                    return Err(ShapingError::SolverFailed {
                        status: SolverStop::IterationLimit,
                        reason: format!(
                            "the active-set method did not finish in {iterations} iterations"
                        ),
                    });
                }
            };
            let done = |b: Vec<f64>, multipliers: Vec<(Bound, f64)>, kkt| {
                let mut rows: Vec<Bound> = multipliers.iter().map(|(c, _)| *c).collect();
                rows.sort();
                QpSolution {
                    objective: self.objective(&b),
                    kkt,
                    b,
                    status: SolverStatus::Solved,
                    algorithm: Algorithm::ActiveSet,
                    iterations,
                    rounds: round,
                    rows,
                }
            };
            let moved = (lq.transpose() * (&x - &center)).norm();
            let size = (lq.transpose() * &x).norm().max(1.0);
            if delta == 0.0 || moved <= PROX_TOL * size {
                let kkt = self.kkt(x.as_slice(), &active);
                return Ok(done(x.as_slice().to_vec(), active, kkt));
            }
            // The active set found: its exact optimum, if it is one.
            active_seed = active.iter().map(|(c, _)| *c).collect();
            if let Some((b, multipliers)) = self.subspace_optimum(&active_seed, &h_rows) {
                let kkt = self.kkt(&b, &multipliers);
                if kkt.stationarity <= SUBSPACE_TOL
                    && kkt.primal_infeasibility <= SUBSPACE_TOL
                    && kkt.dual_infeasibility <= SUBSPACE_TOL
                {
                    return Ok(done(b, multipliers, kkt));
                }
            }
            center = x;
        }
        Err(ShapingError::SolverFailed {
            status: SolverStop::ProximalRounds,
            reason: format!(
                "the proximal-point iterations did not settle in {MAX_PROX_ROUNDS} rounds"
            ),
        })
    }
}
