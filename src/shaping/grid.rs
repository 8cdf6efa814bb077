//! The fit data of one basis on one grid, cached because a slider redesigns the same
//! (basis, L, N) many times a second: the basis on the midpoint grid τ_j = (j + ½)/N
//! (first half only — both bases are symmetric about ½, docs/method.md §1), the Gram matrix
//! ∫ Φ_l Φ_m and the vector ∫ u Φ_l of the exact L2 fit, and the linear term of the L1 fit.

use std::collections::HashMap;
use std::f64::consts::TAU;
use std::sync::{Arc, Mutex, OnceLock};

use super::qp::active_set::ScanMatrices;

use nalgebra::{DMatrix, DVector};

use super::Basis;
use super::basis;
use super::quadrature;

/// The data of the fit of `harmonics` harmonics to the reference u on an N-point grid.
/// On the half grid the reference is u = +1 for both bases (RS: τ < ½; versine: everywhere).
#[derive(Debug)]
pub struct Grid {
    pub basis: Basis,
    pub harmonics: usize,
    pub points: usize,
    pub alphas: Vec<f64>,
    /// τ_j, j < ⌈N/2⌉.
    pub tau: Vec<f64>,
    /// Multiplicity of τ_j in the full grid: 2, or 1 for τ = ½ when N is odd.
    pub weight: Vec<f64>,
    /// Φ_l(τ_j), row-major: `phi[j * L + l]`.
    pub phi: Vec<f64>,
    /// ∫₀¹ Φ_l Φ_m dτ.
    pub gram: DMatrix<f64>,
    /// ∫₀¹ u Φ_l dτ.
    pub rhs: DVector<f64>,
    /// (1/N) Σ_j u_j Φ_l(τ_j) over the full grid: the L1 fit is 1 − this · B inside the box.
    pub l1_gain: DVector<f64>,
    /// `phi` column-major (every row, and the coarse scan's rows): the products Φ B of
    /// [`Grid::values`] and of the active-set scan (the cached grid keeps it: a solve copies
    /// no rows).
    pub scan: ScanMatrices,
}

impl Grid {
    /// Basis function `l` (0-based) at τ.
    pub fn phi_at(&self, l: usize, tau: f64) -> f64 {
        match self.basis {
            Basis::RampedSinusoid => basis::rs_phi(self.alphas[l], tau),
            Basis::Versine => basis::versine_phi(l + 1, tau),
        }
    }

    /// (f, f', f'') of Σ B_l Φ_l at τ (docs/method.md §1.1, §1.2): one sin/cos per harmonic for the
    /// ramped sinusoid ([`basis::rs_phi_with_derivatives`]), one in
    /// all for the versine, whose angles 2πlτ step by angle addition.
    pub fn eval_with_derivatives(&self, b: &[f64], tau: f64) -> (f64, f64, f64) {
        let (mut f, mut d1, mut d2) = (0.0, 0.0, 0.0);
        match self.basis {
            Basis::RampedSinusoid => {
                for (&bl, &a) in b.iter().zip(&self.alphas) {
                    let (p, q1, q2) = basis::rs_phi_with_derivatives(a, tau);
                    f += bl * p;
                    d1 += bl * q1;
                    d2 += bl * q2;
                }
            }
            Basis::Versine => {
                let (s1, c1) = (TAU * tau).sin_cos();
                let (mut s, mut c) = (s1, c1);
                for (l, &bl) in b.iter().enumerate() {
                    let a = TAU * (l + 1) as f64;
                    f += bl * (1.0 - c);
                    d1 += bl * a * s;
                    d2 += bl * a * a * c;
                    (s, c) = (s * c1 + c * s1, c * c1 - s * s1);
                }
            }
        }
        (f, d1, d2)
    }

    /// A bound on |f'''| over τ: Σ |B_l| max|Φ_l'''|, with Φ_l''' = −α_l cos α_lτ −
    /// ½ α_l² sin α_lτ (RS) or −(2πl)³ sin 2πlτ (versine).
    fn third_derivative_bound(&self, b: &[f64]) -> f64 {
        match self.basis {
            Basis::RampedSinusoid => b
                .iter()
                .zip(&self.alphas)
                .map(|(bl, a)| bl.abs() * (a + 0.5 * a * a))
                .sum(),
            Basis::Versine => b
                .iter()
                .enumerate()
                .map(|(l, bl)| bl.abs() * (TAU * (l + 1) as f64).powi(3))
                .sum(),
        }
    }

    /// f(τ_j) = Σ_l B_l Φ_l(τ_j) on the half grid, column by column
    /// ([`active_set::mat_vec`](super::qp::active_set::mat_vec)).
    pub fn values(&self, b: &[f64]) -> Vec<f64> {
        self.scan.product(b)
    }

    /// max over τ ∈ [0, 1] of |Σ B_l Φ_l(τ)|, given `f` = [`Grid::values`] of B: the grid's
    /// local maxima of |f|, each refined by bracketed Newton on f' (docs/method.md §2.3, "the
    /// continuous peak"). Symmetry makes the half enough. Newton starts at the vertex of the
    /// parabola through the grid point and its two neighbours (two steps settle it), and stops once
    /// its step s is so short that the quadratic model's maximum f + ½ f's is f's to rounding
    /// (|f'''| s³/6 below an ulp of f). The bracket's ends are only evaluated where they are
    /// not grid points (τ = 0 and ½).
    pub fn continuous_peak(&self, b: &[f64], f: &[f64]) -> f64 {
        let n = f.len();
        let top = f.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let mut best = top;
        // Between grid points |f| exceeds its grid value by at most h²/8 · max|f''|, tiny
        // next to the spread of the local maxima: refine every one within 1 % of the top.
        let candidates = (0..n).filter(|&j| {
            let v = f[j].abs();
            v >= 0.99 * top
                && (j == 0 || v >= f[j - 1].abs())
                && (j + 1 == n || v >= f[j + 1].abs())
        });
        let h = 1.0 / self.points as f64;
        let third = self.third_derivative_bound(b);
        for j in candidates {
            let lo0 = (self.tau[j] - h).max(0.0);
            let hi0 = (self.tau[j] + h).min(0.5);
            let sign = f[j].signum();
            // Maximise sign·f on [lo0, hi0]: find the zero of sign·f' by safeguarded Newton.
            let (mut lo, mut hi) = (lo0, hi0);
            let mut t = self.tau[j];
            if j > 0 && j + 1 < n {
                let (l, m, r) = (sign * f[j - 1], sign * f[j], sign * f[j + 1]);
                let curvature = l - 2.0 * m + r;
                if curvature < 0.0 {
                    t += 0.5 * h * (l - r) / curvature;
                }
            }
            for _ in 0..40 {
                let (v, d1, d2) = self.eval_with_derivatives(b, t);
                best = best.max(v.abs());
                let (g, dg) = (sign * d1, sign * d2);
                if g > 0.0 {
                    lo = t;
                } else {
                    hi = t;
                }
                let mut next = if dg < 0.0 { t - g / dg } else { f64::NAN };
                if !(next > lo && next < hi) {
                    next = 0.5 * (lo + hi);
                } else if third * (next - t).abs().powi(3) / 6.0 <= f64::EPSILON * v.abs() {
                    best = best.max(sign * v + 0.5 * g * (next - t));
                    break;
                }
                if (next - t).abs() < 1e-14 {
                    break;
                }
                t = next;
            }
            // The bracket's ends: grid points (whose values count already) but at 0 and ½.
            for (end, is_grid) in [(lo0, j > 0), (hi0, j + 1 < n)] {
                if !is_grid {
                    best = best.max(self.eval_with_derivatives(b, end).0.abs());
                }
            }
        }
        best
    }

    fn build(basis_kind: Basis, harmonics: usize, points: usize) -> Grid {
        let alphas = match basis_kind {
            Basis::RampedSinusoid => basis::ramped_sinusoid_alphas(harmonics),
            Basis::Versine => Vec::new(),
        };
        let half = points.div_ceil(2);
        let tau: Vec<f64> = (0..half)
            .map(|j| (j as f64 + 0.5) / points as f64)
            .collect();
        let weight: Vec<f64> = (0..half)
            .map(|j| if 2 * j + 1 == points { 1.0 } else { 2.0 })
            .collect();
        let mut grid = Grid {
            basis: basis_kind,
            harmonics,
            points,
            alphas,
            tau,
            weight,
            phi: Vec::new(),
            gram: DMatrix::zeros(harmonics, harmonics),
            rhs: DVector::zeros(harmonics),
            l1_gain: DVector::zeros(harmonics),
            scan: ScanMatrices::new(&[], harmonics),
        };
        let mut phi = Vec::with_capacity(half * harmonics);
        for &t in &grid.tau {
            for l in 0..harmonics {
                phi.push(grid.phi_at(l, t));
            }
        }
        grid.scan = ScanMatrices::new(&phi, harmonics);
        grid.phi = phi;
        for (j, row) in grid.phi.chunks_exact(harmonics).enumerate() {
            for (gain, p) in grid.l1_gain.iter_mut().zip(row) {
                *gain += grid.weight[j] * p;
            }
        }
        grid.l1_gain /= points as f64;
        match basis_kind {
            Basis::Versine => {
                // ∫(1 − cos 2πlτ)(1 − cos 2πmτ) = 1 + δ_lm / 2, ∫ (1 − cos 2πlτ) = 1.
                grid.gram =
                    DMatrix::from_fn(harmonics, harmonics, |l, m| if l == m { 1.5 } else { 1.0 });
                grid.rhs = DVector::from_element(harmonics, 1.0);
            }
            Basis::RampedSinusoid => {
                // Φ antisymmetric, u = ±1: both integrals are twice those over [0, ½],
                // where everything is smooth: Gauss–Legendre panels (exact to rounding).
                let nodes = quadrature::panel_nodes(0.0, 0.5, harmonics.max(8));
                let mut vals = vec![0.0; harmonics];
                for (t, w) in nodes {
                    for (l, v) in vals.iter_mut().enumerate() {
                        *v = grid.phi_at(l, t);
                    }
                    for l in 0..harmonics {
                        grid.rhs[l] += 2.0 * w * vals[l];
                        for m in 0..=l {
                            grid.gram[(l, m)] += 2.0 * w * vals[l] * vals[m];
                        }
                    }
                }
                for l in 0..harmonics {
                    for m in 0..l {
                        grid.gram[(m, l)] = grid.gram[(l, m)];
                    }
                }
            }
        }
        grid
    }
}

/// The cached grid for (basis, L, N); the cache is bounded by the memory its grids hold.
pub fn grid(basis: Basis, harmonics: usize, points: usize) -> Arc<Grid> {
    const MAX_CACHED_VALUES: usize = 16_000_000; // 128 MB of f64
    type Cache = Mutex<(HashMap<(Basis, usize, usize), Arc<Grid>>, usize)>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new((HashMap::new(), 0)));
    let key = (basis, harmonics, points);
    if let Some(g) = cache.lock().unwrap_or_else(|e| e.into_inner()).0.get(&key) {
        return Arc::clone(g);
    }
    let g = Arc::new(Grid::build(basis, harmonics, points));
    let mut guard = cache.lock().unwrap_or_else(|e| e.into_inner());
    let size = g.phi.len() + g.scan.len();
    if guard.1 + size > MAX_CACHED_VALUES {
        guard.0.clear();
        guard.1 = 0;
    }
    guard.1 += size;
    guard.0.insert(key, Arc::clone(&g));
    g
}
