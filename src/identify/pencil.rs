//! Damped sinusoids from a free decay by the matrix-pencil method (docs/method.md §7; Hua & Sarkar
//! 1990): y_k = Σ c_j z_j^k with z_j = e^{s_j Δt}, s_j = −ζ_j ω_j ± i ω_d,j. The poles are the
//! eigenvalues of V₁⁺V₂, V₁ and V₂ the signal subspace (the `order` leading right singular
//! vectors) of the Hankel matrix of the samples without its last and first row; the SVD's
//! truncation to that subspace is what rejects the noise.

use nalgebra::{Complex, DMatrix, DVector, Schur};

type C64 = Complex<f64>;

/// Largest number of samples fitted (the Hankel matrix is (N − L) × (L + 1), L = N/3).
pub const SAMPLES_MAX: usize = 900;
const SCHUR_EPS: f64 = 1e-13;
/// A singular value of the Hankel matrix counts as signal when it is this many times the
/// median one: white noise spreads its singular values within about 2× of their median
/// (Marchenko–Pastur for this aspect ratio), a mode rises above it.
const SIGNAL_GAP: f64 = 5.0;
const SCHUR_MAX_ITERATIONS: usize = 10_000;

/// One oscillatory pole pair of a fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pole {
    /// ω = |s| (rad/s).
    pub omega: f64,
    /// ζ = −Re s / |s|.
    pub zeta: f64,
    /// Amplitude of this pair's fitted signal at the window's first sample, 2|c| (the
    /// record's units).
    pub amplitude: f64,
    /// RMS of this pair's fitted signal over the fit window.
    pub rms: f64,
}

/// A matrix-pencil fit: the oscillatory, decaying poles, largest initial amplitude first,
/// and the fraction
/// of the window's energy the whole fit explains.
#[derive(Debug, Clone, PartialEq)]
pub struct PencilFit {
    pub poles: Vec<Pole>,
    pub r_squared: f64,
}

/// Fit at most `order` complex poles (conjugate pairs count twice) to `y` sampled every
/// `dt` s: as many as the Hankel matrix's singular values stand [`SIGNAL_GAP`] above their
/// median.
/// `None` when the record is too short for the order, silent, or the eigenvalue iteration
/// does not converge.
pub fn matrix_pencil(y: &[f64], dt: f64, order: usize) -> Option<PencilFit> {
    let n = y.len();
    let l = n / 3;
    if order == 0 || l < order + 1 || n - l < order {
        return None;
    }
    let energy: f64 = y.iter().map(|v| v * v).sum();
    if energy <= 0.0 {
        return None;
    }
    let rows = n - l;
    let hankel = DMatrix::from_fn(rows, l + 1, |i, j| y[i + j]);
    let svd = hankel.svd(false, true);
    let v_t = svd.v_t?;
    // Singular values come sorted by nalgebra only after `sort_by`; pick the largest.
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    // The signal subspace: the singular values standing SIGNAL_GAP above the median (the
    // noise's), at most `order`, at least one pair. A fixed order larger than the record's
    // rank fills the subspace with noise directions whose poles split the slowest modes.
    let mut sorted: Vec<f64> = svd.singular_values.iter().copied().collect();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let standing = idx
        .iter()
        .filter(|&&i| svd.singular_values[i] > SIGNAL_GAP * median)
        .count();
    let m = order.min(idx.len()).min(standing.max(2));
    // V' = the leading right singular vectors, (L + 1) × m.
    let v = DMatrix::from_fn(l + 1, m, |r, c| v_t[(idx[c], r)]);
    let v1 = v.rows(0, l).into_owned();
    let v2 = v.rows(1, l).into_owned();
    let a = v1.pseudo_inverse(1e-12).ok()? * v2;
    let schur = Schur::try_new(a, SCHUR_EPS, SCHUR_MAX_ITERATIONS)?;
    let z: Vec<C64> = schur.complex_eigenvalues().iter().copied().collect();
    // Amplitudes of every pole by least squares on the Vandermonde matrix.
    let vander = DMatrix::from_fn(n, z.len(), |k, j| z[j].powu(k as u32));
    let b = DVector::from_iterator(n, y.iter().map(|&v| C64::new(v, 0.0)));
    let c = vander.clone().svd(true, true).solve(&b, 1e-12).ok()?;
    let fit = &vander * &c;
    let residual: f64 = fit.iter().zip(y).map(|(f, v)| (f.re - v).powi(2)).sum();
    let mut poles: Vec<Pole> = z
        .iter()
        .zip(c.iter())
        .filter(|(zj, _)| zj.im > 1e-9 && zj.norm() < 1.0)
        .map(|(zj, cj)| {
            let s = zj.ln() / dt;
            // The pair c z^k + conj: its energy over the window is 2|c|² Σ|z|^{2k} plus an
            // oscillating cross term that averages out.
            let r2 = zj.norm_sqr();
            let sum = (1.0 - r2.powi(n as i32)) / (1.0 - r2);
            Pole {
                omega: s.norm(),
                zeta: -s.re / s.norm(),
                amplitude: 2.0 * cj.norm(),
                rms: (2.0 * cj.norm_sqr() * sum / n as f64).sqrt(),
            }
        })
        .filter(|p| p.omega.is_finite() && p.zeta.is_finite() && p.amplitude.is_finite())
        .collect();
    poles.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    Some(PencilFit {
        poles,
        r_squared: (1.0 - residual / energy).clamp(0.0, 1.0),
    })
}
