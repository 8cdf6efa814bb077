//! Gauss–Legendre quadrature on panels, for the exact L2 fit (docs/method.md §2.2) and the
//! numerical transforms that check the closed forms (docs/method.md §3).

use std::f64::consts::PI;
use std::sync::OnceLock;

use nalgebra::Complex;

type C64 = Complex<f64>;

/// Points of the rule used on every panel.
pub const ORDER: usize = 16;

/// Nodes on [−1, 1] and weights of the `ORDER`-point Gauss–Legendre rule (Newton on P_n).
pub fn gauss_legendre() -> &'static [(f64, f64)] {
    static RULE: OnceLock<Vec<(f64, f64)>> = OnceLock::new();
    RULE.get_or_init(|| {
        let n = ORDER;
        (0..n)
            .map(|i| {
                let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
                let mut dp = 0.0;
                for _ in 0..100 {
                    let (mut p0, mut p1) = (1.0, x);
                    for k in 2..=n {
                        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                        p0 = p1;
                        p1 = p2;
                    }
                    dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                    let dx = p1 / dp;
                    x -= dx;
                    if dx.abs() < 1e-16 {
                        break;
                    }
                }
                (x, 2.0 / ((1.0 - x * x) * dp * dp))
            })
            .collect()
    })
}

/// Quadrature nodes and weights on [a, b] split into `panels` equal panels.
pub fn panel_nodes(a: f64, b: f64, panels: usize) -> Vec<(f64, f64)> {
    let rule = gauss_legendre();
    let h = (b - a) / panels as f64;
    let mut out = Vec::with_capacity(panels * ORDER);
    for p in 0..panels {
        let lo = a + p as f64 * h;
        for &(x, w) in rule {
            out.push((lo + 0.5 * h * (x + 1.0), 0.5 * h * w));
        }
    }
    out
}

/// Nodes over [0, 1] with panels split at every breakpoint (where the integrand may jump),
/// `panels` panels per piece.
pub fn nodes_with_breaks(breaks: &[f64], panels: usize) -> Vec<(f64, f64)> {
    let mut cuts = vec![0.0];
    cuts.extend(breaks.iter().copied().filter(|&b| b > 0.0 && b < 1.0));
    cuts.push(1.0);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-15);
    cuts.windows(2)
        .flat_map(|w| panel_nodes(w[0], w[1], panels))
        .collect()
}

/// ∫₀¹ g(τ) e^{−iWτ} dτ by Gauss–Legendre panels split at `breaks` — the numerical
/// transform used to check every closed form. Enough panels for |W| up to ~40 per panel.
pub fn transform(g: impl Fn(f64) -> f64, breaks: &[f64], w: C64) -> C64 {
    let pieces = breaks.len() + 1;
    let panels = ((w.norm() / 4.0).ceil() as usize).max(8) * 2 / pieces.max(1) + 8;
    nodes_with_breaks(breaks, panels)
        .into_iter()
        .map(|(t, wt)| (-C64::i() * w * t).exp() * (g(t) * wt))
        .sum()
}
