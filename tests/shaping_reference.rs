//! Agreement with the independent implementation in `shared/reference/values.json`
//! (SPEC §1.1 α roots, §3 bang-bang attenuations, RS L = 10 designs, thesis Table 4.2).

use cmdshape::shaping::{Basis, DesignRequest, Method, basis, design};
use serde_json::Value;

fn reference() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/reference_values.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).expect("reference values")).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn alpha_roots_match_reference() {
    let r = reference();
    let want: Vec<f64> = serde_json::from_value(r["alpha"].clone()).unwrap();
    let got = basis::ramped_sinusoid_alphas(want.len());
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
    assert!((d.scaled_magnitude_db - r["F12_dB"].as_f64().unwrap()).abs() < 1e-6);
    assert!((d.residual_magnitude_db - r["F12_A_dB"].as_f64().unwrap()).abs() < 1e-6);
    for (i, w) in d.windows.iter().enumerate() {
        assert!(rel(w.magnitude, r["F_avg"][i].as_f64().unwrap()) < 1e-9);
        assert!(rel(w.residual_magnitude, r["A_avg"][i].as_f64().unwrap()) < 1e-9);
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
                rel(d.gamma, f("gamma")) < 1e-5,
                "{ctx}: gamma {} vs {}",
                d.gamma,
                f("gamma")
            );
            assert!(rel(d.scale, f("accel_ratio")) < 2e-5, "{ctx}: G");
            assert!(
                (d.scaled_magnitude_db - f("F12_dB")).abs() < 1e-3,
                "{ctx}: scaled dB"
            );
            assert!(
                (d.residual_magnitude_db - f("F12_A_dB")).abs() < 1e-3,
                "{ctx}: residual dB"
            );
            assert!((d.fit_error_l2 - f("fit_l2")).abs() < 1e-6, "{ctx}: fit l2");
            assert!(
                (d.fit_error_l1 - f("fit_l1_grid")).abs() < 1e-6,
                "{ctx}: fit l1"
            );
            assert!(
                (d.max_abs_profile - f("max_abs_f")).abs() < 1e-6,
                "{ctx}: max |f*|"
            );
            for (n, w) in d.window_magnitude.iter().enumerate() {
                assert!(
                    rel(*w, row["F_avg"][n].as_f64().unwrap()) < 1e-4,
                    "{ctx}: window {n}"
                );
            }
            let b: Vec<f64> = serde_json::from_value(row["B"].clone()).unwrap();
            let scale = b.iter().map(|x| x.abs()).fold(0.0, f64::max);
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
