//! A dense dual active-set QP solver: Goldfarb & Idnani, "A numerically stable dual method
//! for solving strictly convex quadratic programs", Math. Programming 27 (1983) 1–33.
//!
//! It solves
//!
//! ```text
//!     minimise ½ xᵀ G x + aᵀ x   subject to   lᵢ ≤ cᵢᵀ x ≤ uᵢ  (either bound may be absent)
//! ```
//!
//! for a positive definite G given by an upper-triangular factor R_G (R_Gᵀ R_G = G), every
//! two-sided row being two one-sided constraints nᵀx ≥ b (n = c, b = l; or n = −c, b = −u).
//!
//! The method starts from the unconstrained minimum (or from a warm start, below), which is
//! dual feasible, and keeps an "S-pair": x minimises the objective with the active set A
//! held as equalities, and every multiplier of A is ≥ 0. Each iteration adds the most
//! violated constraint p, moving x along z = J₂J₂ᵀ n_p (the step that keeps A tight) and the
//! multipliers along −r = −R⁻¹J₁ᵀ n_p, dropping a constraint of A whose multiplier reaches
//! zero first (a partial step) until p holds as an equality (a full step). The dual
//! objective rises at every step, so no active set repeats and the method ends in finitely
//! many steps: at the optimum when nothing is violated, or with an exact certificate of
//! infeasibility when p lies in the span of the active normals (z = 0) and no multiplier can
//! decrease (r ≤ 0): then n_p = Σ r_j n_j with r ≤ 0, and the weights (1, −r) ≥ 0 combine
//! the constraints into 0 ≥ b_p − Σ r_j b_j > 0 (Farkas).
//!
//! Numerics as in the paper: J = R_G⁻¹ Q and the upper-triangular R of the QR factorisation
//! R_G⁻ᵀ N_A = Q [R; 0] are updated by Givens rotations when a constraint enters or leaves,
//! never by forming or inverting the normal matrix; at the end x and the multipliers are
//! recomputed from the factors of the final active set (x = J₁R⁻ᵀb_A − J₂J₂ᵀa,
//! u = R⁻¹(R⁻ᵀb_A + J₁ᵀa)), which removes the rounding accumulated along the path.
//!
//! Warm start: a given active set (e.g. the one optimal at a neighbouring ρ) is factored in,
//! its equality-constrained minimiser computed, and constraints with negative multipliers
//! dropped one at a time until the pair is dual feasible; the method then goes on from
//! there. The same answer as a cold start, usually in a handful of iterations.
#![allow(non_snake_case)]

use std::borrow::Cow;

use nalgebra::{DMatrix, DVector};

use crate::progress::Progress;

/// One block of two-sided rows sharing their bounds: `rows` is row-major, n per row;
/// `matrix` holds the same rows column-major, for the products A x of the scan (borrowed
/// when the caller keeps them, as the grid does for its box rows).
pub struct RowBlock<'a> {
    pub rows: &'a [f64],
    pub matrix: Cow<'a, DMatrix<f64>>,
    /// Every `COARSE`-th row, for a block of more than `COARSE_MIN_ROWS` rows.
    pub coarse: Option<Cow<'a, DMatrix<f64>>>,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    /// The values past which a bound counts as violated (±∞ for an absent bound).
    lower_limit: f64,
    upper_limit: f64,
}

/// The column-major copies of a block's rows the scan reads: all of them, and every
/// `COARSE`-th for a block of more than `COARSE_MIN_ROWS` rows.
#[derive(Debug)]
pub struct ScanMatrices {
    matrix: DMatrix<f64>,
    coarse: Option<DMatrix<f64>>,
}

impl ScanMatrices {
    pub fn new(rows: &[f64], n: usize) -> Self {
        let count = rows.len() / n;
        let matrix = DMatrix::from_row_slice(count, n, rows);
        let coarse = (count > COARSE_MIN_ROWS).then(|| {
            let picked: Vec<usize> = (0..count).step_by(COARSE).collect();
            matrix.select_rows(&picked)
        });
        ScanMatrices { matrix, coarse }
    }

    /// Φ x over every row.
    pub fn product(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.matrix.nrows()];
        mat_vec(self.matrix.as_slice(), x, &mut out);
        out
    }

    /// The numbers held.
    pub(crate) fn len(&self) -> usize {
        self.matrix.len() + self.coarse.as_ref().map_or(0, |c| c.len())
    }
}

impl<'a> RowBlock<'a> {
    /// A block whose scan matrices are built here (a few rows: the caps).
    pub fn new(rows: &'a [f64], n: usize, lower: Option<f64>, upper: Option<f64>) -> Self {
        let ScanMatrices { matrix, coarse } = ScanMatrices::new(rows, n);
        Self::with(
            rows,
            Cow::Owned(matrix),
            coarse.map(Cow::Owned),
            lower,
            upper,
        )
    }

    /// A block on scan matrices the caller keeps (`scan` = `ScanMatrices::new(rows, n)`).
    pub fn borrowed(
        rows: &'a [f64],
        scan: &'a ScanMatrices,
        lower: Option<f64>,
        upper: Option<f64>,
    ) -> Self {
        Self::with(
            rows,
            Cow::Borrowed(&scan.matrix),
            scan.coarse.as_ref().map(Cow::Borrowed),
            lower,
            upper,
        )
    }

    fn with(
        rows: &'a [f64],
        matrix: Cow<'a, DMatrix<f64>>,
        coarse: Option<Cow<'a, DMatrix<f64>>>,
        lower: Option<f64>,
        upper: Option<f64>,
    ) -> Self {
        RowBlock {
            rows,
            matrix,
            coarse,
            lower,
            upper,
            lower_limit: lower.map_or(f64::NEG_INFINITY, |l| {
                l - FEASIBILITY_TOL * l.abs().max(1.0)
            }),
            upper_limit: upper.map_or(f64::INFINITY, |h| h + FEASIBILITY_TOL * h.abs().max(1.0)),
        }
    }
}

/// A one-sided constraint: the lower (cᵀx ≥ l) or upper (cᵀx ≤ u) bound of row `row`, rows
/// numbered across the blocks in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Bound {
    pub row: usize,
    pub upper: bool,
}

/// The end of a solve.
pub enum Outcome {
    /// Optimal: x, the active constraints with their multipliers (≥ 0), iterations.
    Optimal {
        x: Vec<f64>,
        active: Vec<(Bound, f64)>,
        iterations: u32,
    },
    /// No x satisfies every row: nonnegative weights of the listed constraints that sum
    /// their normals to zero while their bounds sum to a positive number.
    Infeasible { certificate: Vec<(Bound, f64)> },
    /// The iteration limit was reached (degenerate cycling in rounding).
    IterationLimit { iterations: u32 },
    /// The caller's progress was cancelled (polled at every iteration).
    Cancelled,
}

/// A violation this far past a bound (relative to max(|bound|, 1)) counts.
pub const FEASIBILITY_TOL: f64 = 1e-10;
/// n_p counts as in the span of the active normals when the part of it outside, in the
/// metric of G⁻¹, is below this fraction of the whole (squared).
const DEPENDENCE_TOL: f64 = 1e-20;
/// The coarse scan's stride, and the size of a block it is used on; how far either side of
/// a coarse hit the scan refines it, and how far either side of an active row it looks when
/// the coarse rows all hold. Any violated bound keeps the method correct, and a full scan
/// ends every solve, so these trade only work. On the grid's 1000 half-grid rows (L = 20,
/// N = 2000) strides 8–32 and widths 1–31 changed the cold iterations by at most 13 %; 16, 6
/// and 4 took about 10 % fewer instructions than 8, 7, 7 over the 25 ρ of `cargo bench
/// --bench shaping` (callgrind), and a near-active width below 4 misses the small shifts of
/// a warm-started set (a warm `constrained_l2` sweep then iterates as much as cold solves).
const COARSE: usize = 16;
const COARSE_MIN_ROWS: usize = 256;
const REFINE: usize = 6;
const NEAR_ACTIVE: usize = 4;
/// A multiplier below −this × the largest one is negative.
const MULTIPLIER_TOL: f64 = 1e-12;
/// Method-then-recompute rounds before giving up (module docs).
const MAX_POLISH_ROUNDS: usize = 4;

/// c = a/r, s = b/r with r = √(a² + b²), scaled by max(|a|, |b|) so that neither squares
/// overflow nor underflow: [c s; −s c][a; b] = [r; 0].
pub fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let m = a.abs().max(b.abs());
    if m == 0.0 {
        return (1.0, 0.0, 0.0);
    }
    let (p, q) = (a / m, b / m);
    let h = (p * p + q * q).sqrt();
    (p / h, q / h, m * h)
}

/// xᵀy, in four independent sums (the products pipeline and vectorise).
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (xc, yc) = (x.chunks_exact(4), y.chunks_exact(4));
    let tail: f64 = xc
        .remainder()
        .iter()
        .zip(yc.remainder())
        .map(|(a, b)| a * b)
        .sum();
    for (a, b) in xc.zip(yc) {
        for k in 0..4 {
            acc[k] += a[k] * b[k];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// y ← y + a x.
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// out ← M x for a column-major M with `out.len()` rows, four columns a pass (each out_j
/// loaded and stored once per four products, the inner loop down contiguous columns: it
/// vectorises).
pub fn mat_vec(m: &[f64], x: &[f64], out: &mut [f64]) {
    let n = out.len();
    out.fill(0.0);
    if n == 0 {
        return; // no rows (and `chunks(0)` would panic)
    }
    for (columns, c) in m.chunks(4 * n).zip(x.chunks(4)) {
        if let [c0, c1, c2, c3] = *c {
            let (p0, rest) = columns.split_at(n);
            let (p1, rest) = rest.split_at(n);
            let (p2, p3) = rest.split_at(n);
            for ((((y, a0), a1), a2), a3) in out.iter_mut().zip(p0).zip(p1).zip(p2).zip(p3) {
                *y += a0 * c0 + a1 * c1 + a2 * c2 + a3 * c3;
            }
        } else {
            for (column, &cl) in columns.chunks_exact(n).zip(c) {
                axpy(out, cl, column);
            }
        }
    }
}

/// v ← R⁻¹ v for the upper-triangular top-left q × q block of the column-major n × n R
/// (back substitution).
fn upper_solve(R: &[f64], n: usize, q: usize, v: &mut [f64]) {
    for i in (0..q).rev() {
        let col = &R[i * n..i * n + i + 1];
        let vi = v[i] / col[i];
        v[i] = vi;
        axpy(&mut v[..i], -vi, &col[..i]);
    }
}

/// v ← R⁻ᵀ v for the same block (forward substitution: column i of R holds row i of Rᵀ).
fn upper_tr_solve(R: &[f64], n: usize, q: usize, v: &mut [f64]) {
    for i in 0..q {
        let col = &R[i * n..i * n + i + 1];
        v[i] = (v[i] - dot(&col[..i], &v[..i])) / col[i];
    }
}

/// Rotate the adjacent columns i and i + 1 of the column-major m (n rows):
/// (mᵢ, mᵢ₊₁) ← (c mᵢ + s mᵢ₊₁, −s mᵢ + c mᵢ₊₁).
fn rotate_columns(m: &mut [f64], n: usize, i: usize, c: f64, s: f64) {
    let (a, b) = m[i * n..(i + 2) * n].split_at_mut(n);
    for (x, y) in a.iter_mut().zip(b.iter_mut()) {
        let (p, q) = (*x, *y);
        *x = c * p + s * q;
        *y = -s * p + c * q;
    }
}

/// The worst violated bound seen by a scan, with its score (violation over tolerance).
#[derive(Clone, Copy)]
struct Worst {
    score: f64,
    bound: Option<Bound>,
}

impl Worst {
    /// Nothing violated yet: a bound must score above 1 to count.
    const NONE: Worst = Worst {
        score: 1.0,
        bound: None,
    };
}

/// The solver: the problem and the factors of the current active set. The factors and
/// work vectors are plain column-major slices: at n ≈ 20 the iterations are a few hundred
/// flops each, and generic matrix iterators would cost more than the arithmetic.
pub struct Solver<'a> {
    n: usize,
    a: Vec<f64>,
    blocks: &'a [RowBlock<'a>],
    /// First row of each block (rows numbered across blocks), then the total.
    starts: Vec<usize>,
    /// J = R_G⁻¹ Q, n × n column-major: column i is `J[i n..(i + 1) n]`.
    J: Vec<f64>,
    /// n × n column-major; columns 0..q hold the upper-triangular R of the active normals.
    R: Vec<f64>,
    active: Vec<Bound>,
    u: Vec<f64>,
    is_active: Vec<bool>,
    x: Vec<f64>,
    iterations: u32,
    /// Work vectors of an iteration (n each): the entering normal n_p, d = Jᵀn_p, the
    /// primal step z, the dual step r (first q entries); the scan's products and the
    /// active rows of a block.
    np: Vec<f64>,
    d: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    values: Vec<f64>,
    centres: Vec<usize>,
}

impl<'a> Solver<'a> {
    /// A solver for G = R_Gᵀ R_G (R_G upper triangular, nonsingular) and the rows of
    /// `blocks`; the linear term is set by [`Solver::solve`].
    pub fn new(factor: &DMatrix<f64>, blocks: &'a [RowBlock<'a>]) -> Option<Self> {
        let n = factor.nrows();
        let J = factor
            .clone()
            .solve_upper_triangular(&DMatrix::identity(n, n))?;
        if J.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut starts = Vec::with_capacity(blocks.len() + 1);
        let mut total = 0;
        for b in blocks {
            starts.push(total);
            total += b.matrix.nrows();
        }
        starts.push(total);
        let largest = blocks.iter().map(|b| b.matrix.nrows()).max().unwrap_or(0);
        Some(Solver {
            n,
            a: vec![0.0; n],
            blocks,
            starts,
            J: J.as_slice().to_vec(),
            R: vec![0.0; n * n],
            active: Vec::new(),
            u: Vec::new(),
            is_active: vec![false; total],
            x: vec![0.0; n],
            iterations: 0,
            np: vec![0.0; n],
            d: vec![0.0; n],
            z: vec![0.0; n],
            r: vec![0.0; n],
            values: Vec::with_capacity(largest),
            centres: Vec::new(),
        })
    }

    /// Number of rows (each with up to two bounds).
    pub fn rows(&self) -> usize {
        *self.starts.last().expect("starts holds the end")
    }

    /// (c, lower, upper) of a row.
    fn row(&self, i: usize) -> (&'a [f64], Option<f64>, Option<f64>) {
        let k = self.starts.partition_point(|&s| s <= i) - 1;
        let blocks: &'a [RowBlock<'a>] = self.blocks;
        let b = &blocks[k];
        let local = i - self.starts[k];
        (
            &b.rows[local * self.n..(local + 1) * self.n],
            b.lower,
            b.upper,
        )
    }

    /// b of a one-sided constraint nᵀx ≥ b, which must exist.
    fn bound(&self, c: Bound) -> f64 {
        let (_, lo, hi) = self.row(c.row);
        let b = if c.upper { hi.map(|h| -h) } else { lo };
        b.expect("an active or violated bound exists")
    }

    /// n_p of a one-sided constraint into `self.np`, and its bound b; None for an absent
    /// bound.
    fn load_normal(&mut self, c: Bound) -> Option<f64> {
        let (row, lo, hi) = self.row(c.row);
        let b = if c.upper { hi.map(|h| -h) } else { lo }?;
        let sign = if c.upper { -1.0 } else { 1.0 };
        for (v, &p) in self.np.iter_mut().zip(row) {
            *v = sign * p;
        }
        Some(b)
    }

    /// d ← Jᵀ n_p.
    fn project_normal(&mut self) {
        let n = self.n;
        for (di, col) in self.d.iter_mut().zip(self.J.chunks_exact(n)) {
            *di = dot(col, &self.np);
        }
    }

    /// Counts bound `i` of block `b`, whose value cᵀx is `v`, into `w` if it is violated
    /// (its score, the violation over its tolerance, exceeds 1) by more than `w`'s and not
    /// active.
    fn consider(&self, w: &mut Worst, b: &RowBlock, i: usize, v: f64) {
        // Most rows hold both bounds with room, which this settles (NaN counts as holding:
        // the caller's KKT check reports it). A row's bounds satisfy l < u, so at most one
        // of them is violated.
        if !(v < b.lower_limit || v > b.upper_limit) {
            return;
        }
        let (score, upper) = match (b.lower, b.upper) {
            (Some(l), _) if v < b.lower_limit => {
                ((l - v) / (FEASIBILITY_TOL * l.abs().max(1.0)), false)
            }
            (_, Some(h)) => ((v - h) / (FEASIBILITY_TOL * h.abs().max(1.0)), true),
            _ => return,
        };
        if score > w.score && !self.is_active[i] {
            *w = Worst {
                score,
                bound: Some(Bound { row: i, upper }),
            };
        }
    }

    /// The local rows `range` of block `k` counted into `w`, each by its row-major copy.
    fn scan_rows(&self, w: &mut Worst, k: usize, range: std::ops::Range<usize>) {
        let b = &self.blocks[k];
        for local in range {
            let v = dot(&b.rows[local * self.n..(local + 1) * self.n], &self.x);
            self.consider(w, b, self.starts[k] + local, v);
        }
    }

    /// The rows of the column-major `m` (every `stride`-th row of block `k`, from its
    /// first) counted into `w`: one product M x, then a pass over its values.
    fn scan_matrix(&mut self, w: &mut Worst, k: usize, m: &DMatrix<f64>, stride: usize) {
        let mut values = std::mem::take(&mut self.values);
        values.resize(m.nrows(), 0.0);
        mat_vec(m.as_slice(), &self.x, &mut values);
        let (b, start) = (&self.blocks[k], self.starts[k]);
        for (c, &v) in values.iter().enumerate() {
            self.consider(w, b, start + c * stride, v);
        }
        self.values = values;
    }

    /// A violated bound of a row not in the active set, or None when every bound holds.
    /// Any violated bound keeps the method correct (Goldfarb & Idnani, §3); the most
    /// violated makes the most progress. A block with many rows (the grid, whose rows vary
    /// smoothly) is scanned on every `COARSE`-th row first and the worst found is refined
    /// among its `REFINE` neighbours; when the coarse rows all hold, the rows within
    /// `NEAR_ACTIVE` of the block's active rows (where the profile peaks, and where a
    /// violation between coarse rows appears as the active set shifts); only when those hold
    /// too is every row scanned.
    fn most_violated(&mut self) -> Option<Bound> {
        let mut best = Worst::NONE;
        let blocks: &'a [RowBlock<'a>] = self.blocks;
        for (k, b) in blocks.iter().enumerate() {
            let rows = b.matrix.nrows();
            let mut found = Worst::NONE;
            if let Some(coarse) = &b.coarse {
                self.scan_matrix(&mut found, k, coarse, COARSE);
                if let Some(hit) = found.bound {
                    let centre = hit.row - self.starts[k];
                    let range = centre.saturating_sub(REFINE)..(centre + REFINE + 1).min(rows);
                    self.scan_rows(&mut found, k, range);
                } else {
                    self.scan_near_active(&mut found, k, NEAR_ACTIVE);
                }
            }
            if found.bound.is_none() {
                self.scan_matrix(&mut found, k, &b.matrix, 1);
            }
            if found.score > best.score {
                best = found;
            }
        }
        best.bound
    }

    /// The rows within `width` of block `k`'s active rows counted into `w` (overlapping
    /// neighbourhoods merged).
    fn scan_near_active(&mut self, w: &mut Worst, k: usize, width: usize) {
        let start = self.starts[k];
        let rows = self.starts[k + 1] - start;
        let mut centres = std::mem::take(&mut self.centres);
        centres.clear();
        centres.extend(
            self.active
                .iter()
                .filter(|c| (start..start + rows).contains(&c.row))
                .map(|c| c.row - start),
        );
        centres.sort_unstable();
        let mut next = 0;
        for &c in &centres {
            let range = c.saturating_sub(width).max(next)..(c + width + 1).min(rows);
            next = range.end.max(next);
            self.scan_rows(w, k, range);
        }
        self.centres = centres;
    }

    /// Add constraint c with d = Jᵀ n (in `self.d`) to the active set: rotate d[q..] into
    /// d[q] (columns of J rotate alike), then d[..=q] is R's new column.
    fn add(&mut self, c: Bound, u: f64) {
        let (n, q) = (self.n, self.active.len());
        for i in (q + 1..n).rev() {
            let (cs, sn, r) = givens(self.d[i - 1], self.d[i]);
            self.d[i - 1] = r;
            self.d[i] = 0.0;
            rotate_columns(&mut self.J, n, i - 1, cs, sn);
        }
        self.R[q * n..q * n + q + 1].copy_from_slice(&self.d[..=q]);
        self.active.push(c);
        self.u.push(u);
        self.is_active[c.row] = true;
    }

    /// Drop the k-th active constraint: shift R's columns left and restore its triangle by
    /// rotating rows (j, j+1), the columns of J alike.
    fn drop(&mut self, k: usize) {
        let (n, q) = (self.n, self.active.len());
        for j in k..q - 1 {
            self.R.copy_within((j + 1) * n..(j + 1) * n + j + 2, j * n);
        }
        self.R[(q - 1) * n..q * n].fill(0.0);
        for j in k..q - 1 {
            let (cs, sn, r) = givens(self.R[j * n + j], self.R[j * n + j + 1]);
            self.R[j * n + j] = r;
            self.R[j * n + j + 1] = 0.0;
            for col in j + 1..q - 1 {
                let (x, y) = (self.R[col * n + j], self.R[col * n + j + 1]);
                self.R[col * n + j] = cs * x + sn * y;
                self.R[col * n + j + 1] = -sn * x + cs * y;
            }
            rotate_columns(&mut self.J, n, j, cs, sn);
        }
        self.is_active[self.active[k].row] = false;
        self.active.remove(k);
        self.u.remove(k);
    }

    /// Recompute x and the multipliers from the factors of the active set (module docs):
    /// with w = Jᵀa and y = R⁻ᵀb_A, x = J₁y − J₂w₂ and u = R⁻¹(y + w₁). A zero on R's
    /// diagonal (a dependent set) leaves non-finite multipliers, which the caller drops.
    fn recompute(&mut self) {
        let (n, q) = (self.n, self.active.len());
        let mut y: Vec<f64> = self.active.iter().map(|&c| self.bound(c)).collect();
        upper_tr_solve(&self.R, n, q, &mut y);
        let w: Vec<f64> = self
            .J
            .chunks_exact(n)
            .map(|col| dot(col, &self.a))
            .collect();
        self.x.fill(0.0);
        for (i, col) in self.J.chunks_exact(n).enumerate() {
            let weight = if i < q { y[i] } else { -w[i] };
            axpy(&mut self.x, weight, col);
        }
        for (yi, wi) in y.iter_mut().zip(&w) {
            *yi += wi;
        }
        upper_solve(&self.R, n, q, &mut y);
        self.u = y;
    }

    /// Factor in a warm-start set: each bound enters if its normal is independent of those
    /// already in; then drop negative multipliers until the pair is dual feasible.
    pub fn warm_start(&mut self, seed: &[Bound]) {
        for &c in seed {
            if c.row >= self.rows() || self.is_active[c.row] || self.active.len() == self.n {
                continue;
            }
            if self.load_normal(c).is_none() {
                continue;
            }
            self.project_normal();
            let q = self.active.len();
            let outside: f64 = self.d[q..].iter().map(|v| v * v).sum();
            let whole: f64 = self.d.iter().map(|v| v * v).sum();
            if outside > DEPENDENCE_TOL.sqrt() * whole {
                self.add(c, 0.0);
            }
        }
    }

    /// Solve for the linear term `a`, from the current active set (empty, a warm start, or
    /// the optimum of a previous `a`: the factors depend on G and the set only).
    pub fn solve(&mut self, a: &DVector<f64>, max_iterations: u32, progress: &Progress) -> Outcome {
        self.a.copy_from_slice(a.as_slice());
        self.iterations = 0;
        // Rounds: the method, then x and u recomputed from the final factors; rounding there
        // can leave a multiplier a hair below zero or a bound a hair past its tolerance, and
        // the method goes on from that set (in practice, once at most).
        for _ in 0..MAX_POLISH_ROUNDS {
            if let Some(end) = self.run(max_iterations, progress) {
                return end;
            }
            self.recompute();
            let umax = self.u.iter().fold(0.0_f64, |m, u| m.max(u.abs()));
            let dual_ok = self.u.iter().all(|&u| u >= -MULTIPLIER_TOL * umax);
            if dual_ok && self.most_violated().is_none() {
                return Outcome::Optimal {
                    x: self.x.clone(),
                    active: self
                        .active
                        .iter()
                        .copied()
                        .zip(self.u.iter().copied())
                        .collect(),
                    iterations: self.iterations,
                };
            }
        }
        Outcome::IterationLimit {
            iterations: self.iterations,
        }
    }

    /// Drop negative multipliers until the pair is dual feasible, then iterate until no
    /// bound is violated. None: x is (to rounding) optimal for the current set.
    fn run(&mut self, max_iterations: u32, progress: &Progress) -> Option<Outcome> {
        loop {
            self.recompute();
            let umax = self.u.iter().fold(0.0_f64, |m, u| m.max(u.abs()));
            let worst = self
                .u
                .iter()
                .enumerate()
                .filter(|(_, u)| **u < -MULTIPLIER_TOL * umax || !u.is_finite())
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map(|(k, _)| k);
            match worst {
                Some(k) => self.drop(k),
                None => break,
            }
        }
        let n = self.n;
        while let Some(p) = self.most_violated() {
            let bp = self.load_normal(p).expect("a violated bound exists");
            let mut up = 0.0;
            loop {
                self.iterations += 1;
                if progress.is_cancelled() {
                    return Some(Outcome::Cancelled);
                }
                if self.iterations > max_iterations {
                    return Some(Outcome::IterationLimit {
                        iterations: self.iterations,
                    });
                }
                let q = self.active.len();
                self.project_normal();
                // z = J₂ d₂, the primal step; r = R⁻¹ d₁, the dual step.
                self.z.fill(0.0);
                for (col, &di) in self.J.chunks_exact(n).zip(&self.d).skip(q) {
                    axpy(&mut self.z, di, col);
                }
                let zn: f64 = self.d[q..].iter().map(|v| v * v).sum();
                let dn: f64 = zn + self.d[..q].iter().map(|v| v * v).sum::<f64>();
                self.r[..q].copy_from_slice(&self.d[..q]);
                upper_solve(&self.R, n, q, &mut self.r[..q]);
                let r = &self.r[..q];
                // Partial step: the first multiplier of A to reach zero.
                let mut t1 = f64::INFINITY;
                let mut k = None;
                for (j, (&rj, &uj)) in r.iter().zip(&self.u).enumerate() {
                    if rj > 0.0 {
                        let t = uj.max(0.0) / rj;
                        if t < t1 {
                            t1 = t;
                            k = Some(j);
                        }
                    }
                }
                // Full step: p tight.
                let slack = dot(&self.np, &self.x) - bp;
                let t2 = if zn <= DEPENDENCE_TOL * dn {
                    f64::INFINITY
                } else {
                    -slack / zn
                };
                if t1.is_infinite() && t2.is_infinite() {
                    let mut certificate = vec![(p, 1.0)];
                    certificate.extend(self.active.iter().zip(r).map(|(&c, &rj)| (c, -rj)));
                    certificate.retain(|(_, w)| *w > 0.0);
                    return Some(Outcome::Infeasible { certificate });
                }
                let t = t1.min(t2);
                if t2.is_finite() {
                    axpy(&mut self.x, t, &self.z);
                }
                for (u, rj) in self.u.iter_mut().zip(r) {
                    *u -= t * rj;
                }
                up += t;
                if t2 <= t1 {
                    self.add(p, up);
                    break;
                }
                self.drop(k.expect("a finite partial step has a blocking constraint"));
            }
        }
        None
    }
}
