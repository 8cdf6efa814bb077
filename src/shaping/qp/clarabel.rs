//! The constrained fits of docs/method.md §2.4–§2.6 solved with clarabel, the verifier of the
//! active-set method (and the solver of the ρ = 0 `l1` LP), by cutting planes: only box rows that
//! bind are kept. Start from a coarse one-sided set (or the rows active at
//! a neighbouring ρ), solve, drop the rows that do not bind, add the grid points that violate
//! the box (the local maxima of each violated run, on the violated side), repeat until the
//! whole grid is feasible. An optimum of the relaxed problem that is feasible for the full
//! one is optimal for it (the relaxation's feasible set contains the full one's).
use std::collections::HashSet;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

use super::{Bound, Fit, Qp, QpSolution};
use crate::shaping::result::{Algorithm, SolverStatus as Status};
use crate::shaping::{ShapingError, SolverStop};

const VIOLATION_TOL: f64 = 1e-9;
/// A row whose multiplier is below this fraction of the largest one does not bind.
const DROP_TOL: f64 = 1e-6;
const MAX_ROUNDS: u32 = 40;

/// Every clarabel status, explicitly: solved (or almost, accepted and flagged), infeasible
/// caps, or a failure that names the status.
fn outcome(status: SolverStatus) -> Result<Status, ShapingError> {
    match status {
        SolverStatus::Solved => Ok(Status::Solved),
        SolverStatus::AlmostSolved => Ok(Status::AlmostSolved),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Err(ShapingError::Infeasible {
                reason: "the box |f*| ≤ 1 and the caps (max_scale, max_window_magnitude) cannot all hold; loosen a cap".into(),
            })
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            Err(ShapingError::SolverFailed {
                status: SolverStop::Unbounded,
                reason: "the problem is unbounded".into(),
            })
        }
        other => Err(ShapingError::SolverFailed {
            status: SolverStop::Clarabel(other),
            reason: "clarabel stopped before reaching its tolerance".into(),
        }),
    }
}

/// Dense column-major builder of a CSC matrix.
struct Csc {
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    m: usize,
}

impl Csc {
    fn new(m: usize) -> Self {
        Csc {
            colptr: vec![0],
            rowval: Vec::new(),
            nzval: Vec::new(),
            m,
        }
    }
    fn push(&mut self, row: usize, v: f64) {
        if v != 0.0 {
            self.rowval.push(row);
            self.nzval.push(v);
        }
    }
    fn end_column(&mut self) {
        self.colptr.push(self.rowval.len());
    }
    fn finish(self) -> CscMatrix<f64> {
        let n = self.colptr.len() - 1;
        CscMatrix::new(self.m, n, self.colptr, self.rowval, self.nzval)
    }
}

impl Qp<'_> {
    /// Solve with clarabel from `seed` (its grid rows), by cutting planes or with every box
    /// row at once.
    pub fn solve_clarabel(
        &self,
        seed: &[Bound],
        cutting_planes: bool,
    ) -> Result<QpSolution, ShapingError> {
        if cutting_planes {
            let nh = self.grid.tau.len();
            let grid_rows: Vec<Bound> = seed.iter().copied().filter(|c| c.row < nh).collect();
            self.solve_cutting_planes(&grid_rows)
        } else {
            self.solve_full()
        }
    }

    /// The multipliers of clarabel's nonnegative rows (box rows in `rows` order, the scale
    /// cap, the window cap's ± pairs), numbered as the active set numbers its bounds.
    fn multipliers(&self, rows: &[Bound], z: &[f64]) -> Vec<(Bound, f64)> {
        let nh = self.grid.tau.len();
        let mut out: Vec<(Bound, f64)> = rows.iter().copied().zip(z.iter().copied()).collect();
        let mut k = rows.len();
        let mut next = nh;
        if self.scale_cap.is_some() {
            out.push((
                Bound {
                    row: next,
                    upper: false,
                },
                z[k],
            ));
            k += 1;
            next += 1;
        }
        if self.window_cap.is_some() {
            for i in 0..self.h.nrows() {
                out.push((
                    Bound {
                        row: next + i,
                        upper: true,
                    },
                    z[k + 2 * i],
                ));
                out.push((
                    Bound {
                        row: next + i,
                        upper: false,
                    },
                    z[k + 2 * i + 1],
                ));
            }
        }
        out
    }

    /// Penalty variables v = Hw B (only when ρ > 0): lets clarabel converge to 1e-10 where
    /// the dense Bᵀ P B form stalls (docs/method.md §2.7).
    fn penalty_vars(&self) -> usize {
        if self.rho > 0.0 { self.hw.nrows() } else { 0 }
    }

    #[allow(clippy::type_complexity)]
    fn solve_once(
        &self,
        rows: &[Bound],
    ) -> Result<(Vec<f64>, f64, SolverStatus, u32, Vec<f64>), ShapingError> {
        let L = self.harmonics();
        let M = self.penalty_vars();
        let n = L + M;
        // P (upper triangle), q.
        let mut P = Csc::new(n);
        for c in 0..L {
            if self.fit == Fit::L2 {
                for r in 0..=c {
                    P.push(r, 2.0 * self.grid.gram[(r, c)]);
                }
            }
            P.end_column();
        }
        for c in 0..M {
            P.push(L + c, 2.0 * self.rho);
            P.end_column();
        }
        let mut q = vec![0.0; n];
        for (l, ql) in q.iter_mut().take(L).enumerate() {
            *ql = match self.fit {
                Fit::L2 => -2.0 * self.grid.rhs[l],
                Fit::L1 => -self.grid.l1_gain[l],
            };
        }
        // Rows: [zero: Hw B − v = 0] [nonneg: box rows, scale cap, window cap].
        let window_rows = if self.window_cap.is_some() {
            2 * self.h.nrows()
        } else {
            0
        };
        let cap_rows = usize::from(self.scale_cap.is_some());
        let m = M + rows.len() + cap_rows + window_rows;
        let mut A = Csc::new(m);
        let mut b = vec![0.0; m];
        let box0 = M;
        let cap0 = box0 + rows.len();
        let win0 = cap0 + cap_rows;
        b[box0..cap0].fill(1.0);
        if let Some((_, lower)) = &self.scale_cap {
            b[cap0] = -lower;
        }
        if let Some(eps) = self.window_cap {
            b[win0..].fill(eps);
        }
        for l in 0..L {
            for i in 0..M {
                A.push(i, self.hw[(i, l)]);
            }
            for (k, r) in rows.iter().enumerate() {
                let p = self.grid.phi[r.row * L + l];
                A.push(box0 + k, if r.upper { p } else { -p });
            }
            if let Some((c, _)) = &self.scale_cap {
                A.push(cap0, -c[l]);
            }
            if self.window_cap.is_some() {
                for i in 0..self.h.nrows() {
                    A.push(win0 + 2 * i, self.h[(i, l)]);
                    A.push(win0 + 2 * i + 1, -self.h[(i, l)]);
                }
            }
            A.end_column();
        }
        for i in 0..M {
            A.push(i, -1.0);
            A.end_column();
        }
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if M > 0 {
            cones.push(ZeroConeT(M));
        }
        if m > M {
            cones.push(NonnegativeConeT(m - M));
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .max_iter(200)
            .build()
            .expect("valid clarabel settings");
        let (P, A) = (P.finish(), A.finish());
        let mut solver = DefaultSolver::new(&P, &q, &A, &b, &cones, settings).map_err(|e| {
            ShapingError::SolverFailed {
                status: SolverStop::Setup,
                reason: e.to_string(),
            }
        })?;
        let progress = self.progress.clone();
        solver.set_termination_callback(move |_| progress.is_cancelled());
        solver.solve();
        let s = &solver.solution;
        if s.status == SolverStatus::CallbackTerminated {
            return Err(ShapingError::Cancelled);
        }
        Ok((
            s.x[..L].to_vec(),
            s.obj_val + 1.0,
            s.status,
            s.iterations,
            s.z[M..].to_vec(),
        ))
    }

    /// Coarse one-sided start: about 2L half-grid points, upper side (the fit pushes f to +1).
    fn coarse_rows(&self) -> Vec<Bound> {
        let n = self.grid.tau.len();
        let target = 2 * self.harmonics();
        let stride = (n / target).max(1);
        (0..n)
            .step_by(stride)
            .map(|j| Bound {
                row: j,
                upper: true,
            })
            .collect()
    }

    /// Both bounds of every `step`-th half-grid row.
    fn both_sides(&self, step: usize) -> Vec<Bound> {
        (0..self.grid.tau.len())
            .step_by(step)
            .flat_map(|row| [true, false].map(|upper| Bound { row, upper }))
            .collect()
    }

    /// Grid points that violate the box, one row per local maximum of each violated run.
    fn violations(&self, b: &[f64], rows: &[Bound]) -> Vec<Bound> {
        let f = self.grid.values(b);
        let mut out = Vec::new();
        for upper in [true, false] {
            let excess = |j: usize| if upper { f[j] - 1.0 } else { -f[j] - 1.0 };
            for j in 0..f.len() {
                let e = excess(j);
                if e > VIOLATION_TOL
                    && (j == 0 || e >= excess(j - 1))
                    && (j + 1 == f.len() || e >= excess(j + 1))
                {
                    let row = Bound { row: j, upper };
                    if !rows.contains(&row) {
                        out.push(row);
                    }
                }
            }
        }
        out
    }

    /// Solve by cutting planes from `seed` rows (empty: the coarse start).
    fn solve_cutting_planes(&self, seed: &[Bound]) -> Result<QpSolution, ShapingError> {
        let mut rows: Vec<Bound> = if seed.is_empty() {
            self.coarse_rows()
        } else {
            seed.to_vec()
        };
        let mut iterations = 0;
        let mut dropped = HashSet::new();
        let mut sticky = HashSet::new();
        for round in 1..=MAX_ROUNDS {
            let (b, objective, status, it, duals) = self.solve_once(&rows)?;
            iterations += it;
            let status = match status {
                SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                    // The coarse relaxation is unbounded: enforce both sides everywhere coarse.
                    let dense = self.both_sides(2);
                    if rows.len() >= dense.len() {
                        return Err(ShapingError::SolverFailed {
                            status: SolverStop::Unbounded,
                            reason: "the problem is unbounded".into(),
                        });
                    }
                    rows = dense;
                    continue;
                }
                other => outcome(other)?,
            };
            let cuts = self.violations(&b, &rows);
            if cuts.is_empty() {
                let kkt = self.kkt(&b, &self.multipliers(&rows, &duals));
                rows.sort();
                return Ok(QpSolution {
                    b,
                    objective,
                    status,
                    algorithm: Algorithm::Clarabel,
                    iterations,
                    rounds: round,
                    rows,
                    kkt,
                });
            }
            // Drop the rows that do not bind (zero multiplier): the QP stays about L rows
            // small. A row dropped once and violated again is kept for good, so no cycle.
            let zmax = duals[..rows.len()].iter().fold(0.0_f64, |m, z| m.max(*z));
            let mut kept = Vec::with_capacity(rows.len() + cuts.len());
            for (r, z) in rows.iter().zip(&duals[..rows.len()]) {
                if *z > DROP_TOL * zmax || sticky.contains(r) {
                    kept.push(*r);
                } else {
                    dropped.insert(*r);
                }
            }
            for c in cuts {
                if dropped.contains(&c) {
                    sticky.insert(c);
                }
                kept.push(c);
            }
            rows = kept;
        }
        Err(ShapingError::SolverFailed {
            status: SolverStop::CuttingPlanes,
            reason: format!("the box was still violated after {MAX_ROUNDS} rounds of cuts"),
        })
    }

    /// The same QP with every box row on the whole half grid, both sides, in one solve: the
    /// plain formulation the cutting planes are checked and benchmarked against.
    fn solve_full(&self) -> Result<QpSolution, ShapingError> {
        let rows = self.both_sides(1);
        let (b, objective, status, iterations, duals) = self.solve_once(&rows)?;
        let status = outcome(status)?;
        let kkt = self.kkt(&b, &self.multipliers(&rows, &duals));
        Ok(QpSolution {
            b,
            objective,
            status,
            algorithm: Algorithm::Clarabel,
            iterations,
            rounds: 1,
            rows,
            kkt,
        })
    }
}
