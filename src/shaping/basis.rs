//! The two bases of docs/method.md §1: the ramped sinusoid Φ_l (thesis eq. 3.9–3.11) and the
//! versine harmonic 1 − cos 2πlτ (thesis eq. 3.12), their exact integrals (for trajectories) and
//! their closed-form transforms (thesis eq. 3.31–3.32, with the misprints docs/method.md §1
//! corrects).

use std::f64::consts::{PI, TAU};

use nalgebra::{Complex, ComplexField};

type C64 = Complex<f64>;

/// α_l, l = 1..=count: the positive roots of α sin α + 2 cos α − 2 = 0 that are not
/// multiples of 2π (thesis eq. 3.11; docs/method.md §1.1). Since α sin α + 2 cos α − 2 =
/// 2 sin(α/2)(α cos(α/2) − 2 sin(α/2)), they are α = 2x with tan x = x, x_l in
/// (lπ, lπ + π/2): bracketed, then Newton to machine precision.
pub fn ramped_sinusoid_alphas(count: usize) -> Vec<f64> {
    (1..=count)
        .map(|l| {
            // g(x) = sin x − x cos x has one root in (lπ, lπ + π/2); g'(x) = x sin x.
            let (mut lo, mut hi) = (l as f64 * PI, l as f64 * PI + PI / 2.0 - 1e-12);
            let g = |x: f64| x.sin() - x * x.cos();
            let sign_lo = g(lo).signum();
            let mut x = hi - 1.0 / hi; // asymptotic start: x ≈ (l + ½)π − 1/((l + ½)π)
            for _ in 0..100 {
                let gx = g(x);
                if gx.signum() == sign_lo {
                    lo = x;
                } else {
                    hi = x;
                }
                let mut next = x - gx / (x * x.sin());
                if !(next > lo && next < hi) {
                    next = 0.5 * (lo + hi);
                }
                if (next - x).abs() <= 1e-15 * x {
                    x = next;
                    break;
                }
                x = next;
            }
            2.0 * x
        })
        .collect()
}

/// Φ_l(τ) = (½ − τ)/α_l + sin(α_l τ)/α_l² − cos(α_l τ)/(2α_l), τ = t/T: the ramped sinusoid
/// (thesis eq. 3.9–3.10; docs/method.md §1.1).
pub fn rs_phi(alpha: f64, tau: f64) -> f64 {
    let (s, c) = (alpha * tau).sin_cos();
    rs_phi_of(alpha, tau, s, c)
}

/// dΦ_l/dτ = (cos α_lτ − 1)/α_l + ½ sin α_lτ and d²Φ_l/dτ² = −sin α_lτ + ½ α_l cos α_lτ.
pub fn rs_phi_derivatives(alpha: f64, tau: f64) -> (f64, f64) {
    let (s, c) = (alpha * tau).sin_cos();
    rs_phi_derivatives_of(alpha, s, c)
}

/// (Φ_l, dΦ_l/dτ, d²Φ_l/dτ²) at τ from one sine and cosine of α_lτ.
pub fn rs_phi_with_derivatives(alpha: f64, tau: f64) -> (f64, f64, f64) {
    let (s, c) = (alpha * tau).sin_cos();
    let (d1, d2) = rs_phi_derivatives_of(alpha, s, c);
    (rs_phi_of(alpha, tau, s, c), d1, d2)
}

/// [`rs_phi`] given s, c = sin, cos α_lτ.
fn rs_phi_of(alpha: f64, tau: f64, s: f64, c: f64) -> f64 {
    (0.5 - tau) / alpha + s / (alpha * alpha) - c / (2.0 * alpha)
}

/// [`rs_phi_derivatives`] given s, c = sin, cos α_lτ.
fn rs_phi_derivatives_of(alpha: f64, s: f64, c: f64) -> (f64, f64) {
    ((c - 1.0) / alpha + 0.5 * s, -s + 0.5 * alpha * c)
}

/// ∫₀^τ Φ_l and ∫₀^τ ∫₀^σ Φ_l (exact; both vanish resp. equal 1/(12 α_l) at τ = 1).
pub fn rs_phi_integrals(alpha: f64, tau: f64) -> (f64, f64) {
    let (s, c) = (alpha * tau).sin_cos();
    let a2 = alpha * alpha;
    let a3 = a2 * alpha;
    let once = (0.5 * tau - 0.5 * tau * tau) / alpha + (1.0 - c) / a3 - s / (2.0 * a2);
    let twice = (tau * tau / 4.0 - tau * tau * tau / 6.0) / alpha + (tau - s / alpha) / a3
        - (1.0 - c) / (2.0 * a3);
    (once, twice)
}

/// The real gain h_l(W) with ∫₀¹ Φ_l e^{−iWτ} dτ = i e^{−iW/2} h_l(W) (docs/method.md §1.1):
/// h_l(W) = (2 sin(W/2) − W cos(W/2))/W² · α_l/(α_l² − W²), valid for complex W too
/// (thesis eq. 3.31 prints 4× this magnitude: docs/method.md §1.1).
/// The removable singularities at W = 0 and W = ±α_l are evaluated by their Taylor series.
pub fn rs_gain(alpha: f64, w: C64) -> C64 {
    if w.im == 0.0 {
        C64::from(rs_gain_of(alpha, w.re))
    } else {
        rs_gain_of(alpha, w)
    }
}

/// `rs_gain` in the arithmetic of W: real W (the spectra, the QPs' gains) stays real.
fn rs_gain_of<T: ComplexField<RealField = f64> + Copy>(alpha: f64, w: T) -> T {
    if w.real() < 0.0 {
        return -rs_gain_of(alpha, -w); // h_l is odd
    }
    let r = T::from_real;
    // N(W) = 2 sin(W/2) − W cos(W/2) vanishes at 0 (like W³/12) and at α_l.
    let d = w - r(alpha);
    if d.modulus_squared() < 1e-4 {
        let n = near_alpha(alpha);
        let ratio = (((d * r(n[4]) + r(n[3])) * d + r(n[2])) * d + r(n[1])) * d + r(n[0]);
        return -ratio / (w * w) * (r(alpha) / (r(alpha) + w));
    }
    n_over_w2(w) * r(alpha) / (r(alpha * alpha) - w * w)
}

/// N(W)/W² = (2 sin(W/2) − W cos(W/2))/W², the factor of h_l(W) no harmonic changes
/// (its Taylor series near W = 0).
fn n_over_w2<T: ComplexField<RealField = f64> + Copy>(w: T) -> T {
    let r = T::from_real;
    if w.modulus_squared() < 0.0025 {
        // N(W)/W² = W/12 − W³/480 + W⁵/53760 − …
        let w2 = w * w;
        w * (r(1.0 / 12.0) - w2 * (r(1.0 / 480.0) - w2 / r(53760.0)))
    } else {
        let half = w / r(2.0);
        (half.sin() * r(2.0) - w * half.cos()) / (w * w)
    }
}

/// Σ_l b_l h_l(W) over the harmonics (`alphas[l]`, `coefficients[l]`), equal term by term to
/// [`rs_gain`]: N(W)/W² is shared by every harmonic, so its sine and cosine are taken once per
/// W rather than once per harmonic (a spectrum or a sensitivity curve evaluates thousands).
pub fn rs_gain_sum(alphas: &[f64], coefficients: &[f64], w: C64) -> C64 {
    if w.im == 0.0 {
        C64::from(rs_gain_sum_of(
            alphas,
            coefficients,
            w.re,
            n_over_w2,
            rs_gain_of,
        ))
    } else {
        rs_gain_sum_of(alphas, coefficients, w, n_over_w2, rs_gain_of)
    }
}

/// [`rs_gain_sum`] × e^{−|Im W|/2}: N(W)'s sine and cosine without their growth off the real
/// axis, so that it is finite however far from it W is (a sensitivity's heavily damped
/// modes, `Shape::decayed_transform`).
pub fn rs_gain_sum_decayed(alphas: &[f64], coefficients: &[f64], w: C64) -> C64 {
    rs_gain_sum_of(alphas, coefficients, w, n_over_w2_decayed, |a, w| {
        rs_gain_of(a, w) * (-0.5 * w.im.abs()).exp()
    })
}

/// Σ_l b_l h_l(W), with N(W)/W² from `n` (shared by every harmonic) and h_l near its α_l
/// from `near`.
fn rs_gain_sum_of<T: ComplexField<RealField = f64> + Copy>(
    alphas: &[f64],
    coefficients: &[f64],
    w: T,
    n: fn(T) -> T,
    near: fn(f64, T) -> T,
) -> T {
    if w.real() < 0.0 {
        return -rs_gain_sum_of(alphas, coefficients, -w, n, near); // h_l is odd
    }
    let r = T::from_real;
    let mut shared = None;
    let mut sum = r(0.0);
    for (&a, &b) in alphas.iter().zip(coefficients) {
        let h = if (w - r(a)).modulus_squared() < 1e-4 {
            near(a, w)
        } else {
            let n = *shared.get_or_insert_with(|| n(w));
            n * r(a) / (r(a * a) - w * w)
        };
        sum += h * r(b);
    }
    sum
}

/// [`n_over_w2`] × e^{−|Im W|/2}.
fn n_over_w2_decayed(w: C64) -> C64 {
    if w.norm_sqr() < 0.0025 {
        n_over_w2(w) * (-0.5 * w.im.abs()).exp()
    } else {
        let (s, c) = sin_cos_decayed(w / 2.0);
        (s * 2.0 - w * c) / (w * w)
    }
}

/// Taylor coefficients N⁽ᵏ⁾(α)/k!, k = 1..=5, of N(W) = 2 sin(W/2) − W cos(W/2) about a
/// root α (N(α) = 0): N(W)/(W − α) = Σ_k c_k (W − α)^(k−1), to ~1e-11 for |W − α| < 1e-2.
fn near_alpha(alpha: f64) -> [f64; 5] {
    let (s, c) = (alpha / 2.0).sin_cos();
    [
        0.5 * alpha * s,
        (0.5 * s + 0.25 * alpha * c) / 2.0,
        (0.5 * c - alpha / 8.0 * s) / 6.0,
        (-0.375 * s - alpha / 16.0 * c) / 24.0,
        (-0.25 * c + alpha / 32.0 * s) / 120.0,
    ]
}

/// The versine harmonic Φ_l(σ) = 1 − cos(2πlσ) over one segment's local time σ (thesis eq. 3.12;
/// docs/method.md §1.2).
pub fn versine_phi(l: usize, tau: f64) -> f64 {
    1.0 - (TAU * l as f64 * tau).cos()
}

/// First and second τ-derivatives of the versine harmonic.
pub fn versine_phi_derivatives(l: usize, tau: f64) -> (f64, f64) {
    let a = TAU * l as f64;
    let (s, c) = (a * tau).sin_cos();
    (a * s, a * a * c)
}

/// ∫₀^τ (1 − cos 2πlσ) dσ and its integral.
pub fn versine_phi_integrals(l: usize, tau: f64) -> (f64, f64) {
    let a = TAU * l as f64;
    let (s, c) = (a * tau).sin_cos();
    (tau - s / a, tau * tau / 2.0 - (1.0 - c) / (a * a))
}

/// sin(z)/z, with its series near 0.
fn sinc<T: ComplexField<RealField = f64> + Copy>(z: T) -> T {
    if z.modulus_squared() < 1e-6 {
        let z2 = z * z;
        T::from_real(1.0) - z2 / T::from_real(6.0) + z2 * z2 / T::from_real(120.0)
    } else {
        z.sin() / z
    }
}

/// sin z and cos z × e^{−|Im z|}: without their growth off the real axis, each a sum of
/// exponentials whose real parts are at most 0, so neither overflows.
fn sin_cos_decayed(z: C64) -> (C64, C64) {
    let i = C64::i();
    let y = z.im.abs();
    let up = (i * z - y).exp();
    let down = (-i * z - y).exp();
    ((up - down) / (2.0 * i), (up + down) / 2.0)
}

/// [`sinc`] × e^{−|Im z|}.
pub(crate) fn sinc_decayed(z: C64) -> C64 {
    if z.norm_sqr() < 1e-6 {
        sinc(z) * (-z.im.abs()).exp()
    } else {
        sin_cos_decayed(z).0 / z
    }
}

/// The real gain r_l(W) with ∫₀¹ (1 − cos 2πlτ) e^{−iWτ} dτ = e^{−iW/2} r_l(W) (docs/method.md
/// §1.2): r_l(W) = 2 sin(W/2)/W · a²/(a² − W²), a = 2πl. Near W = a, sin(W/2) = (−1)^l sin((W−a)/2)
/// turns the removable singularity into a sinc. Thesis eq. 3.32 multiplies this by
/// |sin(W/2)|, the transform of an accelerate + decelerate pair (docs/method.md §1.2).
pub fn versine_gain(l: usize, w: C64) -> C64 {
    if w.im == 0.0 {
        C64::from(versine_gain_of(l, w.re, sinc))
    } else {
        versine_gain_of(l, w, sinc)
    }
}

/// [`versine_gain`] × e^{−|Im W|/2}, finite however far from the real axis W is.
pub fn versine_gain_decayed(l: usize, w: C64) -> C64 {
    versine_gain_of(l, w, sinc_decayed)
}

/// r_l(W) with the sinc of a half-frequency (Im W / 2 off the real axis) from `sinc`.
fn versine_gain_of<T: ComplexField<RealField = f64> + Copy>(l: usize, w: T, sinc: fn(T) -> T) -> T {
    if w.real() < 0.0 {
        return versine_gain_of(l, -w, sinc); // r_l is even
    }
    let r = T::from_real;
    let a = TAU * l as f64;
    if (w - r(a)).modulus_squared() < 0.25 * a * a {
        let sign = if l % 2 == 0 { -1.0 } else { 1.0 };
        sinc((w - r(a)) / r(2.0)) * r(sign * a * a) / (w * (w + r(a)))
    } else {
        sinc(w / r(2.0)) * r(a * a) / ((r(a) - w) * (r(a) + w))
    }
}
