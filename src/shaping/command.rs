//! A designed command as a function of dimensionless time τ = t/T: its unit-move acceleration
//! g(τ) (in units of the bang-bang acceleration θ̈_BB = 4D/T², docs/method.md §1), the normalised
//! shape f*(τ), their exact integrals and their transforms. Every design and comparator is one.

use std::f64::consts::TAU;

use nalgebra::Complex;

use super::basis;

type C64 = Complex<f64>;

/// One versine segment: its coefficients B*_{s,·}, its scale Γ_V,s and its sign.
#[derive(Debug, Clone, PartialEq)]
pub struct VersineSegment {
    pub coefficients: Vec<f64>,
    pub gamma: f64,
    pub sign: f64,
}

/// A designed command: the fitted bases' coefficients, an impulse train convolved with a
/// bang-bang, or the quintic.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// f* = Σ B*_l Φ_l, g = G f* with G = Γ².
    RampedSinusoid {
        coefficients: Vec<f64>,
        alphas: Vec<f64>,
        scale: f64,
    },
    /// Segment s covers τ ∈ [s/n, (s+1)/n]: g = sign_s Γ_s Σ B_{s,l}(1 − cos 2πlσ).
    Versine { segments: Vec<VersineSegment> },
    /// Σ_k A_k · (a bang-bang of duration βT starting at τ_k), scaled to the same distance:
    /// the bang-bang itself (one unit impulse, β = 1) and the input shapers (docs/method.md §5).
    /// `peak` is max|g|, kept because a convolved train can hold hundreds of impulses.
    Impulses {
        impulses: Vec<(f64, f64)>,
        beta: f64,
        peak: f64,
    },
    /// The quintic rest-to-rest polynomial x = 10τ³ − 15τ⁴ + 6τ⁵: g = 15τ − 45τ² + 30τ³.
    Polynomial,
}

/// Peak |g| of the quintic, 10/(4√3), at τ = (3 − √3)/6.
pub(crate) const POLYNOMIAL_PEAK: f64 = 2.5 / 1.732_050_807_568_877_2;

/// The bang-bang reference pattern u(s) on [0, 1) of a pulse pair, and its integrals.
fn pulse_pair(s: f64) -> (f64, f64, f64) {
    if s < 0.0 {
        (0.0, 0.0, 0.0)
    } else if s < 0.5 {
        (1.0, s, 0.5 * s * s)
    } else if s < 1.0 {
        (-1.0, 1.0 - s, 0.25 - 0.5 * (1.0 - s) * (1.0 - s))
    } else {
        (0.0, 0.0, 0.25)
    }
}

/// ∫₀¹ u(τ) e^{−iWτ} dτ of the bang-bang: 4i sin²(W/4) e^{−iW/2} / W; `decayed`: × e^{−|Im W|},
/// its sine and exponential without their growth off the real axis.
fn bang_bang_transform(w: C64, decayed: bool) -> C64 {
    let q = w / 4.0;
    let sinc = if decayed {
        basis::sinc_decayed(q)
    } else if q.norm() < 1e-4 {
        C64::from(1.0) - q * q / 6.0
    } else {
        q.sin() / q
    };
    let lost = if decayed { 0.5 * w.im.abs() } else { 0.0 };
    C64::i() * sinc * sinc * q * (-C64::i() * w / 2.0 - lost).exp()
}

impl Shape {
    pub fn bang_bang() -> Self {
        Shape::impulses(vec![(0.0, 1.0)], 1.0)
    }

    /// Σ_k A_k · (a bang-bang of duration βT starting at τ_k) — impulses at equal times merged
    /// — with its peak max|g|, by one sweep over the pulses' switching times: g is piecewise
    /// constant, +A/β² from τ_k, −A/β² from τ_k + β/2, 0 from τ_k + β.
    pub fn impulses(mut impulses: Vec<(f64, f64)>, beta: f64) -> Self {
        impulses.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f64, f64)> = Vec::with_capacity(impulses.len());
        for (t, a) in impulses {
            match merged.last_mut() {
                Some(last) if (t - last.0).abs() < 1e-12 => last.1 += a,
                _ => merged.push((t, a)),
            }
        }
        let mut events: Vec<(f64, f64)> = merged
            .iter()
            .flat_map(|&(t, a)| {
                let h = a / (beta * beta);
                [(t, h), (t + beta / 2.0, -2.0 * h), (t + beta, h)]
            })
            .collect();
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (mut level, mut peak) = (0.0_f64, 0.0_f64);
        for (k, &(t, dh)) in events.iter().enumerate() {
            level += dh;
            if events.get(k + 1).is_none_or(|next| next.0 - t > 1e-12) {
                peak = peak.max(level.abs());
            }
        }
        Shape::Impulses {
            impulses: merged,
            beta,
            peak,
        }
    }

    fn segment_of(n: usize, tau: f64) -> (usize, f64) {
        let x = (tau * n as f64).clamp(0.0, n as f64);
        let s = (x.floor() as usize).min(n - 1);
        (s, x - s as f64)
    }

    /// g(τ), the unit-move acceleration in units of θ̈_BB, and its two exact integrals
    /// ∫₀^τ g and ∫₀^τ∫ g (which reach 0 and 1/4 at τ = 1 for a rest-to-rest move).
    pub fn unit_motion(&self, tau: f64) -> (f64, f64, f64) {
        match self {
            Shape::RampedSinusoid {
                coefficients,
                alphas,
                scale,
            } => {
                let (mut a, mut v, mut x) = (0.0, 0.0, 0.0);
                for (&b, &al) in coefficients.iter().zip(alphas) {
                    let (i1, i2) = basis::rs_phi_integrals(al, tau);
                    a += b * basis::rs_phi(al, tau);
                    v += b * i1;
                    x += b * i2;
                }
                (scale * a, scale * v, scale * x)
            }
            Shape::Versine { segments } => {
                let n = segments.len();
                let h = 1.0 / n as f64;
                let (s, sigma) = Self::segment_of(n, tau);
                let (mut v0, mut x0) = (0.0, 0.0);
                for seg in &segments[..s] {
                    x0 += v0 * h + seg.sign * h * h / 2.0;
                    v0 += seg.sign * h;
                }
                let seg = &segments[s];
                let k = seg.sign * seg.gamma;
                let (mut a, mut v, mut x) = (0.0, 0.0, 0.0);
                for (l, &b) in seg.coefficients.iter().enumerate() {
                    let (i1, i2) = basis::versine_phi_integrals(l + 1, sigma);
                    a += b * basis::versine_phi(l + 1, sigma);
                    v += b * i1;
                    x += b * i2;
                }
                (k * a, v0 + k * h * v, x0 + v0 * h * sigma + k * h * h * x)
            }
            Shape::Impulses { impulses, beta, .. } => {
                let mut out = (0.0, 0.0, 0.0);
                for &(t0, amp) in impulses {
                    let (u, u1, u2) = pulse_pair((tau - t0) / beta);
                    out.0 += amp * u / (beta * beta);
                    out.1 += amp * u1 / beta;
                    out.2 += amp * u2;
                }
                out
            }
            Shape::Polynomial => {
                let t = tau.clamp(0.0, 1.0);
                (
                    15.0 * t - 45.0 * t * t + 30.0 * t * t * t,
                    7.5 * t * t - 15.0 * t.powi(3) + 7.5 * t.powi(4),
                    2.5 * t.powi(3) - 3.75 * t.powi(4) + 1.5 * t.powi(5),
                )
            }
        }
    }

    /// f*(τ_k) and (g, ∫g, ∫∫g)(τ_k) at sorted sample points. For the ramped sinusoid, whose
    /// samples cost one sin/cos per harmonic each, sin/cos(α_l τ_k) advance by rotation over
    /// equal steps (re-evaluated exactly every 64 samples and wherever the step changes).
    pub fn sample(&self, taus: &[f64]) -> (Vec<f64>, Vec<(f64, f64, f64)>) {
        let (coefficients, alphas, scale) = match self {
            Shape::RampedSinusoid {
                coefficients,
                alphas,
                scale,
            } => (coefficients, alphas, scale),
            Shape::Versine { segments } => return Self::sample_versine(segments, taus),
            _ => {
                return (
                    taus.iter().map(|&t| self.profile(t)).collect(),
                    taus.iter().map(|&t| self.unit_motion(t)).collect(),
                );
            }
        };
        // Per harmonic, with s = sin α τ and c = cos α τ (docs/method.md §1.1 and its integrals):
        //   Φ = (½ − τ)/α + s/α² − c/(2α)
        //   ∫Φ = (τ − τ²)/(2α) + 1/α³ − c/α³ − s/(2α²)
        //   ∫∫Φ = (τ²/4 − τ³/6)/α + τ/α³ − s/α⁴ − 1/(2α³) + c/(2α³)
        // so the polynomial parts sum once over l (k1 = Σ B/α, k3 = Σ B/α³) and each
        // harmonic adds only its s and c terms.
        let k1: f64 = coefficients.iter().zip(alphas).map(|(b, a)| b / a).sum();
        let k3: f64 = coefficients
            .iter()
            .zip(alphas)
            .map(|(b, a)| b / a.powi(3))
            .sum();
        let n = taus.len();
        let mut f: Vec<f64> = taus.iter().map(|t| (0.5 - t) * k1).collect();
        let mut once: Vec<f64> = taus.iter().map(|t| 0.5 * (t - t * t) * k1 + k3).collect();
        let mut twice: Vec<f64> = taus
            .iter()
            .map(|t| (t * t / 4.0 - t * t * t / 6.0) * k1 + (t - 0.5) * k3)
            .collect();
        for (&b, &a) in coefficients.iter().zip(alphas) {
            let (fs, fc) = (b / (a * a), -b / (2.0 * a));
            let (os, oc) = (-b / (2.0 * a * a), -b / a.powi(3));
            let (ts, tc) = (-b / a.powi(4), b / (2.0 * a.powi(3)));
            let mut z = C64::from(0.0);
            let mut step = C64::from(1.0);
            let mut h = f64::NAN;
            for k in 0..n {
                let t = taus[k];
                let dt = if k > 0 { t - taus[k - 1] } else { f64::NAN };
                if k % 64 == 0 || (dt - h).abs() > 1e-15 {
                    let (sn, cs) = (a * t).sin_cos();
                    z = C64::new(cs, sn);
                    if k + 1 < n {
                        h = taus[k + 1] - t;
                        let (sh, ch) = (a * h).sin_cos();
                        step = C64::new(ch, sh);
                    }
                } else {
                    z *= step;
                }
                let (sn, cs) = (z.im, z.re);
                f[k] += fs * sn + fc * cs;
                once[k] += os * sn + oc * cs;
                twice[k] += ts * sn + tc * cs;
            }
        }
        let motion = (0..n)
            .map(|k| (scale * f[k], scale * once[k], scale * twice[k]))
            .collect();
        (f, motion)
    }

    /// `sample` for the versine: in segment s at local time σ, with c_l = cos 2πlσ,
    /// s_l = sin 2πlσ, a_l = 2πl, k = sign_s Γ_s and h = 1/n,
    ///   g = k Σ B_l (1 − c_l),  v = v_s + k h (σ Σ B − Σ B s_l / a_l),
    ///   x = x_s + v_s h σ + k h² (σ² Σ B / 2 − Σ B / a_l² + Σ B c_l / a_l²),
    /// with (c_l, s_l) advanced by rotation while the step stays the same.
    fn sample_versine(
        segments: &[VersineSegment],
        taus: &[f64],
    ) -> (Vec<f64>, Vec<(f64, f64, f64)>) {
        let n = segments.len();
        let h = 1.0 / n as f64;
        // Velocity and position at each segment's start.
        let mut starts = Vec::with_capacity(n);
        let (mut v0, mut x0) = (0.0, 0.0);
        for seg in segments {
            starts.push((v0, x0));
            x0 += v0 * h + seg.sign * h * h / 2.0;
            v0 += seg.sign * h;
        }
        let harmonics = segments[0].coefficients.len();
        let mut z = vec![C64::from(1.0); harmonics];
        let mut step = vec![C64::from(1.0); harmonics];
        let mut last: Option<(usize, f64)> = None;
        let mut step_sigma = f64::NAN;
        let mut since_exact = 0;
        let mut f = Vec::with_capacity(taus.len());
        let mut motion = Vec::with_capacity(taus.len());
        for (k, &t) in taus.iter().enumerate() {
            let (s, sigma) = Self::segment_of(n, t);
            let rotate = since_exact < 64
                && matches!(last, Some((ls, lsig)) if ls == s && (sigma - lsig - step_sigma).abs() < 1e-13);
            if rotate {
                since_exact += 1;
                for (zl, st) in z.iter_mut().zip(&step) {
                    *zl *= st;
                }
            } else {
                since_exact = 0;
                step_sigma = taus
                    .get(k + 1)
                    .map_or(f64::NAN, |&tn| Self::segment_of(n, tn).1 - sigma);
                for l in 0..harmonics {
                    let a = TAU * (l + 1) as f64;
                    let (sn, cs) = (a * sigma).sin_cos();
                    z[l] = C64::new(cs, sn);
                    let (sh, ch) = (a * step_sigma).sin_cos();
                    step[l] = C64::new(ch, sh);
                }
            }
            last = Some((s, sigma));
            let seg = &segments[s];
            let (vs, xs) = starts[s];
            let kk = seg.sign * seg.gamma;
            let (mut sum_b, mut sum_c, mut sum_s, mut sum_b2, mut sum_c2) =
                (0.0, 0.0, 0.0, 0.0, 0.0);
            for (l, (&b, zl)) in seg.coefficients.iter().zip(&z).enumerate() {
                let a = TAU * (l + 1) as f64;
                sum_b += b;
                sum_c += b * zl.re;
                sum_s += b * zl.im / a;
                sum_b2 += b / (a * a);
                sum_c2 += b * zl.re / (a * a);
            }
            let shape = sum_b - sum_c;
            f.push(seg.sign * shape);
            motion.push((
                kk * shape,
                vs + kk * h * (sigma * sum_b - sum_s),
                xs + vs * h * sigma + kk * h * h * (sigma * sigma * sum_b / 2.0 - sum_b2 + sum_c2),
            ));
        }
        (f, motion)
    }

    /// The normalised shape f*(τ) the design fitted (for the versine, sign_s f_s; for the
    /// comparators g / max|g|).
    pub fn profile(&self, tau: f64) -> f64 {
        match self {
            Shape::RampedSinusoid {
                coefficients,
                alphas,
                ..
            } => coefficients
                .iter()
                .zip(alphas)
                .map(|(&b, &a)| b * basis::rs_phi(a, tau))
                .sum(),
            Shape::Versine { segments } => {
                let (s, sigma) = Self::segment_of(segments.len(), tau);
                let seg = &segments[s];
                seg.sign
                    * seg
                        .coefficients
                        .iter()
                        .enumerate()
                        .map(|(l, &b)| b * basis::versine_phi(l + 1, sigma))
                        .sum::<f64>()
            }
            Shape::Impulses { .. } | Shape::Polynomial => self.unit_motion(tau).0 / self.peak(),
        }
    }

    /// max |g| for the comparators (exact: piecewise constant or the quintic's peak); for the
    /// fitted bases the nominal G (the design computes the true peak from f*'s peak).
    pub fn peak(&self) -> f64 {
        match self {
            Shape::Impulses { peak, .. } => *peak,
            Shape::Polynomial => POLYNOMIAL_PEAK,
            Shape::RampedSinusoid { scale, .. } => *scale,
            Shape::Versine { segments } => segments.iter().map(|s| s.gamma).fold(0.0, f64::max),
        }
    }

    /// Γ and G (docs/method.md §1): Γ_RS and Γ² for the ramped sinusoid, max_s Γ_V,s (twice) for
    /// the versine, and for the comparators G = max|g| reported as both.
    pub fn gamma_and_scale(&self) -> (f64, f64) {
        match self {
            Shape::RampedSinusoid { scale, .. } => (scale.sqrt(), *scale),
            other => (other.peak(), other.peak()),
        }
    }

    /// Points in [0, 1] where g may jump (panel breaks for quadrature), with 0 and 1.
    pub fn breaks(&self) -> Vec<f64> {
        let mut b = vec![0.0, 1.0];
        match self {
            Shape::Impulses { impulses, beta, .. } => {
                for &(t0, _) in impulses {
                    b.extend([t0, t0 + beta / 2.0, t0 + beta]);
                }
            }
            Shape::Versine { segments } => {
                let n = segments.len();
                b.extend((1..n).map(|s| s as f64 / n as f64));
            }
            _ => {}
        }
        b.retain(|x| (0.0..=1.0).contains(x));
        b.sort_by(f64::total_cmp);
        b.dedup_by(|a, b| (*a - *b).abs() < 1e-14);
        b
    }

    /// |F(W)| at a real W. For the ramped sinusoid |Σ B_l h_l(W)| Γ²: the phase factor
    /// i e^(−iW/2) of [`Shape::transform`] has modulus 1, so no complex exponential is
    /// taken; for the others |F(W)| as √(re² + im²), not `hypot` (the magnitudes here are
    /// far from overflow, and squares underflow only below 1e-154, under `DB_FLOOR`).
    pub fn magnitude(&self, w: f64) -> f64 {
        match self {
            Shape::RampedSinusoid {
                coefficients,
                alphas,
                scale,
            } => {
                basis::rs_gain_sum(alphas, coefficients, C64::from(w))
                    .re
                    .abs()
                    * scale.abs()
            }
            _ => self.transform(C64::from(w)).norm_sqr().sqrt(),
        }
    }

    /// ∫₀¹ g(τ) e^{−iWτ} dτ in closed form (docs/method.md §1.1, §1.2, §5); W may be complex.
    /// The unit-move acceleration's transform is A(ω) = (4/T) · this at W = ωT.
    pub fn transform(&self, w: C64) -> C64 {
        self.transform_decayed_by(w, false)
    }

    /// e^{−Im W} ∫₀¹ g(τ) e^{−iWτ} dτ for W on or above the real axis: the transform with the
    /// growth e^{Im W τ} of its kernel divided out, term by term, so that it stays finite however
    /// far above the axis W is (each exponential it takes has a real part of at most 0). The
    /// sensitivity's residual of a damped mode is this at W = (ω_d + iζω)T (docs/method.md §5).
    pub fn decayed_transform(&self, w: C64) -> C64 {
        debug_assert!(w.im >= 0.0, "{w}");
        self.transform_decayed_by(w, true)
    }

    /// [`Shape::transform`], or with `decayed` [`Shape::decayed_transform`]: the gains' decayed
    /// forms (each × e^{−|Im|/2} of its half-frequency) and the phases' exponents less
    /// the rest of Im W.
    fn transform_decayed_by(&self, w: C64, decayed: bool) -> C64 {
        let i = C64::i();
        // What the result is divided by, e^{y}, and what each decayed gain already took.
        let y = if decayed { w.im } else { 0.0 };
        let taken = |v: C64| if decayed { 0.5 * v.im.abs() } else { 0.0 };
        match self {
            Shape::RampedSinusoid {
                coefficients,
                alphas,
                scale,
            } => {
                let sum = if decayed {
                    basis::rs_gain_sum_decayed(alphas, coefficients, w)
                } else {
                    basis::rs_gain_sum(alphas, coefficients, w)
                };
                i * (-i * w / 2.0 - y + taken(w)).exp() * sum * *scale
            }
            Shape::Versine { segments } => {
                let n = segments.len() as f64;
                let wv = w / n;
                let gain = if decayed {
                    basis::versine_gain_decayed
                } else {
                    basis::versine_gain
                };
                segments
                    .iter()
                    .enumerate()
                    .map(|(s, seg)| {
                        let r: C64 = seg
                            .coefficients
                            .iter()
                            .enumerate()
                            .map(|(l, &b)| gain(l + 1, wv) * b)
                            .sum();
                        // Segment s reaches e^{y (s + 1)/n} ≤ e^{y}.
                        (-i * w * (s as f64 / n) - i * wv / 2.0 - y + taken(wv)).exp()
                            * r
                            * (seg.sign * seg.gamma / n)
                    })
                    .sum()
            }
            Shape::Impulses { impulses, beta, .. } => {
                // Each pulse ends by τ = 1: t0 + β ≤ 1, so e^{y (t0 + β)} ≤ e^{y}.
                let pulse = w * *beta;
                let train: C64 = impulses
                    .iter()
                    .map(|&(t0, amp)| (-i * w * t0 - y + 2.0 * taken(pulse)).exp() * amp)
                    .sum();
                bang_bang_transform(pulse, decayed) * train / *beta
            }
            Shape::Polynomial => {
                if w.norm() < 1.0 {
                    super::quadrature::transform(|t| self.unit_motion(t).0, &[], w) * (-y).exp()
                } else {
                    // Σ_k [p⁽ᵏ⁾(0) − p⁽ᵏ⁾(1) e^{−iW}] / (iW)^{k+1}
                    let e = (-i * w - y).exp();
                    let iw = i * w;
                    let d = [(0.0, 0.0), (15.0, 15.0), (-90.0, 90.0), (180.0, 180.0)];
                    let mut pow = iw;
                    let mut sum = C64::from(0.0);
                    for (p0, p1) in d {
                        sum += (p0 * (-y).exp() - e * p1) / pow;
                        pow *= iw;
                    }
                    sum
                }
            }
        }
    }

    /// The transform of the normalised shape F*(W) used by the thesis' scaled magnitude:
    /// for segment `segment` of a versine, the segment's own ∫₀¹ f_s e^{−iWσ} dσ; otherwise
    /// the transform of f* = g / G.
    pub fn shape_transform(&self, segment: usize, w: C64) -> C64 {
        match self {
            Shape::Versine { segments } => {
                let seg = &segments[segment];
                let r: C64 = seg
                    .coefficients
                    .iter()
                    .enumerate()
                    .map(|(l, &b)| basis::versine_gain(l + 1, w) * b)
                    .sum();
                (-C64::i() * w / 2.0).exp() * r
            }
            _ => self.transform(w) / self.peak(),
        }
    }

    /// The normalised shape's transform over segment `segment` of `segments` equal segments
    /// of the move, in the segment's own time σ ∈ [0, 1] (W = ω T / `segments`):
    /// ∫₀¹ g((s + σ)/n) / max|g| e^{−iWσ} dσ. This is the versine convention of docs/method.md §1.2
    /// and §3 (each segment against its unit pulse) applied to any command, so a comparator
    /// is scored like the versine designs it is compared with: the bang-bang's segments are
    /// unit pulses, |2 sin(W/2)/W|. One segment is [`Shape::shape_transform`]; the impulse
    /// trains are piecewise constant (exact, per piece); the quintic by quadrature.
    pub fn segment_transform(&self, segments: usize, segment: usize, w: C64) -> C64 {
        if segments <= 1 {
            return self.shape_transform(0, w);
        }
        let n = segments as f64;
        let s = segment as f64;
        match self {
            Shape::Versine { .. } => self.shape_transform(segment, w),
            Shape::Impulses {
                impulses,
                beta,
                peak,
            } => {
                // ∫_a^b e^{−iWσ} dσ, the W → 0 limit b − a.
                let piece = |a: f64, b: f64| -> C64 {
                    if w.norm() * (b - a) < 1e-8 {
                        C64::from(b - a) * (-C64::i() * w * (0.5 * (a + b))).exp()
                    } else {
                        ((-C64::i() * w * a).exp() - (-C64::i() * w * b).exp()) / (C64::i() * w)
                    }
                };
                let mut sum = C64::from(0.0);
                for &(t0, amp) in impulses {
                    let level = amp / (beta * beta);
                    for (lo, hi, sign) in [
                        (t0, t0 + beta / 2.0, 1.0),
                        (t0 + beta / 2.0, t0 + beta, -1.0),
                    ] {
                        let a = (n * lo - s).max(0.0);
                        let b = (n * hi - s).min(1.0);
                        if b > a {
                            sum += piece(a, b) * (sign * level);
                        }
                    }
                }
                sum / *peak
            }
            _ => super::quadrature::transform(
                |sigma| self.unit_motion((s + sigma) / n).0 / self.peak(),
                &[],
                w,
            ),
        }
    }
}
