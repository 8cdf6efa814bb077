//! Identities of docs/method.md §1 and the closed forms of docs/method.md §1, §3, §5 against
//! numerical quadrature (Gauss–Legendre panels split where the integrand jumps).

use std::f64::consts::TAU;

use cmdshape::shaping::basis::*;
use cmdshape::shaping::quadrature::{nodes_with_breaks, transform};
use cmdshape::shaping::{Shape, VersineSegment, sampled_transform};

type C64 = nalgebra::Complex<f64>;

fn integral(f: impl Fn(f64) -> f64, breaks: &[f64]) -> f64 {
    nodes_with_breaks(breaks, 64)
        .into_iter()
        .map(|(t, w)| w * f(t))
        .sum()
}

fn close(a: C64, b: C64, rel: f64) -> bool {
    (a - b).norm() <= rel * b.norm() + 1e-14
}

/// W values spanning 0, tiny, both sides of every removable singularity, and beyond.
fn test_frequencies(singular: &[f64]) -> Vec<f64> {
    let mut w = vec![
        0.0, 1e-9, 1e-4, 0.049, 0.051, 0.3, 1.0, 3.0, 7.58, 30.6, 100.0, 250.0,
    ];
    for &s in singular {
        for d in [0.0, 1e-12, -1e-9, 1e-6, -1e-3, 9.9e-3, -1.01e-2, 0.3] {
            w.push(s + d);
        }
    }
    w
}

#[test]
fn alphas_solve_the_root_equation() {
    let a = ramped_sinusoid_alphas(60);
    for (l, &x) in a.iter().enumerate() {
        assert!(
            (x * x.sin() + 2.0 * x.cos() - 2.0).abs() < 1e-9 * x,
            "α_{}",
            l + 1
        );
        assert!(
            (x / TAU - (x / TAU).round()).abs() > 1e-3,
            "α_{} is a multiple of 2π",
            l + 1
        );
        if l > 0 {
            assert!(x > a[l - 1] + 6.0, "roots in order, none skipped");
        }
    }
    let table = [
        8.98682, 15.45050, 21.80824, 28.13239, 34.44151, 40.74261, 47.03890, 53.33211, 59.62320,
        65.91278,
    ];
    for (x, t) in a.iter().zip(table) {
        assert!((x - t).abs() < 6e-6, "{x} vs docs/method.md §1.1 {t}");
    }
}

#[test]
fn ramped_sinusoid_identities() {
    for &alpha in &ramped_sinusoid_alphas(60) {
        assert!(rs_phi(alpha, 0.0).abs() < 1e-15);
        assert!(rs_phi(alpha, 1.0).abs() < 1e-12);
        for t in [0.01, 0.1, 0.27, 0.4999] {
            assert!(
                (rs_phi(alpha, t) + rs_phi(alpha, 1.0 - t)).abs() < 1e-12,
                "antisymmetry"
            );
        }
        let area = integral(|t| rs_phi(alpha, t), &[]);
        let moment = integral(|t| (1.0 - t) * rs_phi(alpha, t), &[]);
        assert!(area.abs() < 1e-14, "∫Φ = {area}");
        assert!((moment - 1.0 / (12.0 * alpha)).abs() < 1e-14, "∫(1−τ)Φ");
        let (once, twice) = rs_phi_integrals(alpha, 1.0);
        assert!(once.abs() < 1e-13 && (twice - 1.0 / (12.0 * alpha)).abs() < 1e-13);
        for t in [0.13, 0.5, 0.77] {
            let (i1, i2) = rs_phi_integrals(alpha, t);
            let n1 = integral(|s| if s < t { rs_phi(alpha, s) } else { 0.0 }, &[t]);
            let n2 = integral(
                |s| {
                    if s < t {
                        (t - s) * rs_phi(alpha, s)
                    } else {
                        0.0
                    }
                },
                &[t],
            );
            assert!((i1 - n1).abs() < 1e-14 && (i2 - n2).abs() < 1e-14);
        }
    }
}

#[test]
fn versine_pulse_area_and_symmetry() {
    for l in 1..=60 {
        assert!((integral(|t| versine_phi(l, t), &[]) - 1.0).abs() < 1e-13);
        for t in [0.0, 0.1, 0.33] {
            assert!((versine_phi(l, t) - versine_phi(l, 1.0 - t)).abs() < 1e-12);
        }
        let (i1, i2) = versine_phi_integrals(l, 1.0);
        assert!((i1 - 1.0).abs() < 1e-14 && (i2 - 0.5).abs() < 1e-14);
    }
}

#[test]
fn ramped_sinusoid_transform_matches_quadrature_at_singular_points() {
    let alphas = ramped_sinusoid_alphas(20);
    for &l in &[0usize, 4, 19] {
        let a = alphas[l];
        for w in test_frequencies(&[a, 2.0 * a]) {
            let closed = C64::i() * (-C64::i() * w / 2.0).exp() * rs_gain(a, C64::from(w));
            let num = transform(|t| rs_phi(a, t), &[], C64::from(w));
            assert!(
                close(closed, num, 1e-6),
                "l={} W={w}: {closed} vs {num}",
                l + 1
            );
            assert!(rs_gain(a, C64::from(w)).im.abs() < 1e-300 + 1e-15 * closed.norm());
        }
    }
}

#[test]
fn the_ramped_sinusoid_gain_sum_is_the_sum_of_its_terms() {
    // Real W (spectra), complex W (sensitivity), negative W, W at 0 and at or near an α_l.
    let alphas = ramped_sinusoid_alphas(20);
    let b: Vec<f64> = (0..20)
        .map(|l| (l as f64 * 0.7).sin() / (l + 1) as f64)
        .collect();
    let mut ws: Vec<C64> = test_frequencies(&[alphas[0], alphas[7], alphas[19]])
        .into_iter()
        .map(C64::from)
        .collect();
    ws.extend([0.0, 0.01, -3.0, -alphas[3], alphas[3] + 5e-3].map(C64::from));
    ws.extend([
        C64::new(7.0, 0.3),
        C64::new(alphas[2], 1e-3),
        C64::new(-40.0, 2.0),
    ]);
    for w in ws {
        let terms: C64 = alphas
            .iter()
            .zip(&b)
            .map(|(&a, &bl)| rs_gain(a, w) * bl)
            .sum();
        let sum = rs_gain_sum(&alphas, &b, w);
        assert!(
            (sum - terms).norm() <= 1e-15 * terms.norm().max(1e-300),
            "W = {w}: {sum} vs {terms}"
        );
    }
}

#[test]
fn versine_transform_matches_quadrature_at_singular_points() {
    for l in [1usize, 2, 7, 20] {
        let a = TAU * l as f64;
        for w in test_frequencies(&[a, TAU]) {
            let closed = (-C64::i() * w / 2.0).exp() * versine_gain(l, C64::from(w));
            let num = transform(|t| versine_phi(l, t), &[], C64::from(w));
            assert!(close(closed, num, 1e-6), "l={l} W={w}: {closed} vs {num}");
        }
    }
}

fn shapes() -> Vec<(&'static str, Shape)> {
    let alphas = ramped_sinusoid_alphas(5);
    vec![
        (
            "rs",
            Shape::RampedSinusoid {
                coefficients: vec![9.5, -3.4, 10.4, -1.9, 12.0],
                alphas,
                scale: 1.7,
            },
        ),
        (
            "versine",
            Shape::Versine {
                segments: (0..4)
                    .map(|s| VersineSegment {
                        coefficients: vec![0.6 + 0.1 * s as f64, 0.2, -0.05],
                        gamma: 1.0 / (0.75 + 0.1 * s as f64),
                        sign: if s < 2 { 1.0 } else { -1.0 },
                    })
                    .collect(),
            },
        ),
        ("bang_bang", Shape::bang_bang()),
        (
            "zvd",
            Shape::impulses(vec![(0.0, 0.25), (0.2, 0.5), (0.4, 0.25)], 0.6),
        ),
        ("polynomial", Shape::Polynomial),
    ]
}

#[test]
fn command_transforms_match_quadrature_including_complex_frequencies() {
    for (name, shape) in shapes() {
        let breaks = shape.breaks();
        for w in [
            0.0,
            1e-7,
            0.5,
            0.99,
            1.01,
            7.58,
            30.6,
            12.566370614359172,
            95.0,
        ] {
            for im in [0.0, 0.7, -2.0] {
                let w = C64::new(w, im);
                let closed = shape.transform(w);
                let num = transform(|t| shape.unit_motion(t).0, &breaks, w);
                assert!(close(closed, num, 1e-9), "{name} W={w}: {closed} vs {num}");
            }
        }
    }
}

/// e^{−Im W} Ĝ(W) (`decayed_transform`, the sensitivity's damped residual) against
/// quadrature of g(τ) e^{−y(1−τ)} e^{−i Re W τ}, the kernel's growth divided out before
/// integrating, on pieces that double in width away from τ = 1 where e^{−y(1−τ)} lives; and
/// against the plain transform × e^{−y} where that is finite. Far past e^{709} it is finite.
#[test]
fn decayed_transforms_match_quadrature_far_above_the_real_axis() {
    for (name, shape) in shapes() {
        for x in [0.0, 0.5, 7.58, 30.6, 95.0] {
            for y in [0.0, 0.7, 40.0, 800.0, 5000.0] {
                let w = C64::new(x, y);
                let decayed = shape.decayed_transform(w);
                let mut breaks = shape.breaks();
                let mut s = 0.25 / y.max(1.0);
                while s < 1.0 {
                    breaks.push(1.0 - s);
                    s *= 2.0;
                }
                let kernel = |t: f64| (-y * (1.0 - t)).exp();
                let num = transform(
                    |t| shape.unit_motion(t).0 * kernel(t),
                    &breaks,
                    C64::from(x),
                );
                // Roundoff is relative to ∫|g| e^{−y(1−τ)}, which can be far above |Ĝ|.
                let size = integral(|t| shape.unit_motion(t).0.abs() * kernel(t), &breaks);
                assert!(
                    (decayed - num).norm() <= 1e-9 * size + 1e-300,
                    "{name} W={w}: {decayed} vs {num} (size {size})"
                );
                if y < 700.0 {
                    let plain = shape.transform(w) * (-y).exp();
                    assert!(
                        (decayed - plain).norm() <= 1e-9 * size + 1e-300,
                        "{name} W={w}: {decayed} vs {plain}"
                    );
                }
            }
        }
    }
}

#[test]
fn command_integrals_are_exact_and_rest_to_rest() {
    for (name, shape) in shapes() {
        let breaks = shape.breaks();
        let (_, v1, x1) = shape.unit_motion(1.0);
        if name != "rs" {
            // (The RS example's coefficients are arbitrary: it still ends at rest, but its
            // distance depends on Σ B/α.)
            assert!((x1 - 0.25).abs() < 1e-12, "{name}: x(1) = {x1}");
        }
        assert!(v1.abs() < 1e-12, "{name}: v(1) = {v1}");
        for t in [0.1, 0.37, 0.5, 0.81] {
            let mut b = breaks.clone();
            b.push(t);
            let (_, v, x) = shape.unit_motion(t);
            let nv = integral(|s| if s < t { shape.unit_motion(s).0 } else { 0.0 }, &b);
            let nx = integral(
                |s| {
                    if s < t {
                        (t - s) * shape.unit_motion(s).0
                    } else {
                        0.0
                    }
                },
                &b,
            );
            assert!(
                (v - nv).abs() < 1e-12 && (x - nx).abs() < 1e-12,
                "{name} at {t}"
            );
        }
    }
}

#[test]
fn sampled_transform_is_exact_for_piecewise_linear_profiles() {
    let t = [0.0, 0.3, 0.35, 1.0, 2.0];
    let a = [0.0, 2.0, -1.0, 0.5, 0.0];
    let lin = |s: f64| {
        let k = (0..t.len() - 1).find(|&k| s <= t[k + 1]).unwrap();
        a[k] + (a[k + 1] - a[k]) * (s - t[k]) / (t[k + 1] - t[k])
    };
    for omega in [0.0, 1e-6, 0.02, 3.79, 15.3, 200.0] {
        let exact = sampled_transform(&t, &a, omega);
        // Same integral over [0, 2], by panels split at the knots (τ = t / 2).
        let num = transform(
            |tau| lin(2.0 * tau),
            &[0.15, 0.175, 0.5],
            C64::from(2.0 * omega),
        ) * 2.0;
        assert!(close(exact, num, 1e-10), "ω={omega}: {exact} vs {num}");
    }
}

#[test]
fn impulse_peak_is_the_largest_level_of_the_train() {
    let shape = Shape::impulses(vec![(0.2, 0.5), (0.0, 0.25), (0.4, 0.25), (0.4, 0.0)], 0.6);
    let Shape::Impulses { impulses, peak, .. } = &shape else {
        unreachable!()
    };
    assert_eq!(impulses.len(), 3, "equal times merged");
    let dense = (0..100_000)
        .map(|k| shape.unit_motion((k as f64 + 0.5) / 100_000.0).0.abs())
        .fold(0.0, f64::max);
    assert!((peak - dense).abs() < 1e-12, "{peak} vs {dense}");
}

#[test]
fn fast_sampling_matches_direct_evaluation() {
    for (name, shape) in shapes() {
        let mut taus: Vec<f64> = (0..=4000).map(|k| k as f64 / 4000.0).collect();
        taus.push(1.0); // a repeated final sample, as when T·rate is not an integer
        let (f, motion) = shape.sample(&taus);
        for (k, &t) in taus.iter().enumerate() {
            let (a, v, x) = shape.unit_motion(t);
            assert!((f[k] - shape.profile(t)).abs() < 1e-12, "{name} f at {t}");
            let m = motion[k];
            assert!(
                (m.0 - a).abs() < 1e-11 && (m.1 - v).abs() < 1e-12 && (m.2 - x).abs() < 1e-12,
                "{name} at {t}"
            );
        }
    }
}

/// Every default in the limits table is the one a request gets when it leaves the field out
/// (the field's value in a request that gives only basis and method), and every field the table names is a
/// request field.
#[test]
fn limits_table_defaults_are_the_request_defaults() {
    let parsed: cmdshape::shaping::DesignRequest =
        serde_json::from_str(r#"{"basis": "ramped_sinusoid", "method": "l1"}"#).unwrap();
    let request = serde_json::to_value(&parsed).unwrap();
    for l in cmdshape::shaping::limits::DESIGN {
        let name = l.field.trim_end_matches("[]");
        let value = request
            .get(name)
            .unwrap_or_else(|| panic!("{} is not a request field", l.field));
        match (l.default, value) {
            (Some(d), serde_json::Value::Array(items)) => {
                assert!(!items.is_empty(), "{}", l.field);
                for x in items {
                    assert_eq!(x.as_f64(), Some(d), "{}", l.field);
                }
            }
            (Some(d), v) => assert_eq!(v.as_f64(), Some(d), "{}", l.field),
            (None, v) => assert!(v.is_null() || v.is_array(), "{}: {v}", l.field),
        }
    }
}

/// Numbers in messages: short, exact, and in exponent form only far from 1.
#[test]
fn numbers_in_messages_are_short_and_exact() {
    use cmdshape::limits::Number;
    for (x, text) in [
        (0.0, "0"),
        (0.5, "0.5"),
        (600.0, "600"),
        (1e-4, "0.0001"),
        (1e9, "1e9"),
        (5e-324, "5e-324"),
        (1e300, "1e300"),
        (-2.5e-7, "-2.5e-7"),
        (f64::INFINITY, "inf"),
    ] {
        assert_eq!(Number(x).to_string(), text);
        if x.is_finite() {
            assert_eq!(Number(x).to_string().parse::<f64>().unwrap(), x);
        }
    }
    let e = cmdshape::shaping::limits::RHO
        .check("rho", 1e300)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "rho = 1e300 is out of range: expected a number in [0, 1000000]"
    );
}

/// Each shaper's duration in damped periods is its impulse train's last time over T_d, and
/// only the EI family's trains change with the tolerance V.
#[test]
fn a_shapers_periods_are_its_last_impulse_over_the_damped_period() {
    use cmdshape::shaping::{Shaper, shaper};
    for kind in [
        Shaper::Zv,
        Shaper::Zvd,
        Shaper::Ei,
        Shaper::Mzv,
        Shaper::TwoHumpEi,
        Shaper::ThreeHumpEi,
    ] {
        for (omega, zeta) in [(3.79, 0.0), (15.3, 0.05), (250.0, 0.2)] {
            let td = TAU / (omega * (1.0f64 - zeta * zeta).sqrt());
            let train = shaper(kind, omega, zeta, 0.05);
            let last = train.iter().map(|x| x.0).fold(0.0, f64::max);
            assert!(
                (last - kind.periods() * td).abs() <= 1e-12 * td,
                "{kind:?} at ω {omega}, ζ {zeta}: {last} vs {}",
                kind.periods() * td
            );
            assert_eq!(train.len(), kind.impulses(), "{kind:?}");
            let other_v = shaper(kind, omega, zeta, 0.1);
            assert_eq!(
                train != other_v,
                kind.uses_ei_tolerance(),
                "{kind:?} at ζ {zeta}"
            );
        }
    }
}
