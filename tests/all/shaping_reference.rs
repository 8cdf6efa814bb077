//! Agreement with the independent implementation in `tests/data/reference_values.json`
//! (docs/method.md §1.1 α roots, §3 bang-bang attenuations, RS L = 10 designs, thesis Table 4.2).

use cmdshape::shaping::{Basis, DesignRequest, Method, basis, design};
use serde_json::Value;

fn reference() -> Value {
    let path = format!("{}/tests/data/reference_values.json", cmdshape_tests::ROOT);
    serde_json::from_str(&std::fs::read_to_string(path).expect("reference values")).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn alpha_roots_match_reference() {
    let r = reference();
    let want: Vec<f64> = serde_json::from_value(r["alpha"].clone()).unwrap();
    assert!(want.len() >= 20, "the reference lists {} roots", want.len());
    let got = basis::ramped_sinusoid_alphas(want.len());
    assert_eq!(got.len(), want.len());
    for (l, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!(
            (g - w).abs() < 1e-10,
            "alpha_{} = {g}, reference {w}",
            l + 1
        );
    }
}

#[test]
fn bang_bang_attenuations_match_reference() {
    let r = &reference()["unshaped_bang_bang_rs_T2"];
    let d = design(&DesignRequest::benchmark(
        Basis::RampedSinusoid,
        Method::BangBang,
    ))
    .unwrap();
    assert!((d.scaled_magnitude_db - r["F12_dB"].as_f64().unwrap()).abs() < 1e-10);
    assert!((d.residual_magnitude_db - r["F12_A_dB"].as_f64().unwrap()).abs() < 1e-10);
    assert_eq!(d.windows.len(), r["F_avg"].as_array().unwrap().len());
    assert_eq!(d.windows.len(), r["A_avg"].as_array().unwrap().len());
    for (i, w) in d.windows.iter().enumerate() {
        assert!(rel(w.magnitude, r["F_avg"][i].as_f64().unwrap()) < 1e-9);
        assert!(rel(w.residual_magnitude, r["A_avg"][i].as_f64().unwrap()) < 1e-9);
    }
}

/// How closely each case must agree: (relative Γ and G, absolute dB, absolute fit errors and
/// peak, relative window magnitudes). The closed form is linear algebra on both sides, and
/// the constrained fits are solved exactly on their final active set (measured ≤ 6e-14 in Γ,
/// ≤ 1e-12 dB); `l1` at ρ = 0 is an LP that clarabel's interior point solves to its
/// tolerance (measured 2e-13 in Γ, 2e-11 dB). README "Agreement with the independent
/// reference" quotes these figures.
fn tolerance(method: Method, rho: f64) -> (f64, f64, f64, f64) {
    match method {
        Method::L1 if rho == 0.0 => (1e-11, 1e-9, 1e-11, 1e-9),
        _ => (1e-12, 1e-11, 1e-12, 1e-11),
    }
}

#[test]
fn rs_l10_designs_match_reference() {
    let r = &reference()["designs_rs_L10"];
    for (name, method) in [
        ("closed_form", Method::ClosedForm),
        ("constrained_l2", Method::ConstrainedL2),
        ("l1", Method::L1),
    ] {
        for row in r[name].as_array().unwrap() {
            let rho = row["rho"].as_f64().unwrap();
            let mut req = DesignRequest::benchmark(Basis::RampedSinusoid, method);
            req.harmonics = 10;
            req.rho = rho;
            let d = design(&req).unwrap();
            let ctx = format!("{name} rho={rho}");
            let (tol_rel, tol_db, tol_abs, tol_window) = tolerance(method, rho);
            let f = |k: &str| row[k].as_f64().unwrap();
            eprintln!(
                "{ctx}: gamma {} vs {}, dB {} vs {}, {} vs {}, l2 {} vs {}, l1 {} vs {}, max {} vs {}, status {:?}",
                d.gamma,
                f("gamma"),
                d.scaled_magnitude_db,
                f("F12_dB"),
                d.residual_magnitude_db,
                f("F12_A_dB"),
                d.fit_error_l2,
                f("fit_l2"),
                d.fit_error_l1,
                f("fit_l1_grid"),
                d.max_abs_profile,
                f("max_abs_f"),
                d.solver
            );
            assert!(
                rel(d.gamma, f("gamma")) < tol_rel,
                "{ctx}: gamma {} vs {}",
                d.gamma,
                f("gamma")
            );
            assert!(rel(d.scale, f("accel_ratio")) < 2.0 * tol_rel, "{ctx}: G");
            assert!(
                (d.scaled_magnitude_db - f("F12_dB")).abs() < tol_db,
                "{ctx}: scaled dB"
            );
            assert!(
                (d.residual_magnitude_db - f("F12_A_dB")).abs() < tol_db,
                "{ctx}: residual dB"
            );
            assert!(
                (d.fit_error_l2 - f("fit_l2")).abs() < tol_abs,
                "{ctx}: fit l2"
            );
            assert!(
                (d.fit_error_l1 - f("fit_l1_grid")).abs() < tol_abs,
                "{ctx}: fit l1"
            );
            assert!(
                (d.max_abs_profile - f("max_abs_f")).abs() < tol_abs,
                "{ctx}: max |f*|"
            );
            let windows = row["F_avg"].as_array().unwrap();
            assert_eq!(d.window_magnitude.len(), windows.len(), "{ctx}: windows");
            for (n, w) in d.window_magnitude.iter().enumerate() {
                assert!(
                    rel(*w, windows[n].as_f64().unwrap()) < tol_window,
                    "{ctx}: window {n}"
                );
            }
            let b: Vec<f64> = serde_json::from_value(row["B"].clone()).unwrap();
            let scale = b.iter().map(|x| x.abs()).fold(0.0, f64::max);
            assert_eq!(d.coefficients.len(), 1, "{ctx}: one RS coefficient list");
            assert_eq!(d.coefficients[0].len(), b.len(), "{ctx}: L");
            for (l, (g, w)) in d.coefficients[0].iter().zip(&b).enumerate() {
                assert!(
                    (g - w).abs() < 1e-3 * scale,
                    "{ctx}: B_{} = {g} vs {w}",
                    l + 1
                );
            }
        }
    }
}

#[test]
fn thesis_table_4_2_peak_accelerations() {
    let r = &reference()["thesis_table_4_2_closed_form_rs_L20"];
    for row in r["rows"].as_array().unwrap() {
        let mut req = DesignRequest::benchmark(Basis::RampedSinusoid, Method::ClosedForm);
        req.rho = row["rho"].as_f64().unwrap();
        let d = design(&req).unwrap();
        let peak = d.peak_acceleration[0];
        let want = row["theta_dd_max"].as_f64().unwrap();
        assert!(rel(peak, want) < 1e-6, "rho {}: {peak} vs {want}", req.rho);
        assert!(rel(d.gamma, row["gamma"].as_f64().unwrap()) < 1e-6);
        // The thesis' own figures, to 4 significant figures.
        let thesis = row["thesis_theta_dd_max"].as_f64().unwrap();
        assert!(
            rel(peak, thesis) < 5e-4,
            "rho {}: {peak} vs thesis {thesis}",
            req.rho
        );
    }
}
