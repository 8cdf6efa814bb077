//! Monte-Carlo robustness (docs/robustness.md): draws that are pure functions of (seed, k)
//! with the stated distributions, shards whose rows and summaries equal the whole study's,
//! each row equal to a plain simulation of its drawn robot, failed draws reported as rows,
//! every bad field named; `cmdshape batch` answering every line; the Dask driver on a
//! 2-worker LocalCluster equal to the single process bit for bit.

mod draws;

use std::path::{Path, PathBuf};
use std::process::Command;

use cmdshape::limits::{Valid, Validate};
use cmdshape::progress::Progress;
use cmdshape::robot::{SimulationParams, SimulationRequest, simulate};
use cmdshape::robustness::{
    self, Distribution, RobustnessRequest, UncertainField, Uncertainty, draw, percentiles,
    run_range, summarize,
};
use cmdshape::shaping::{Basis, DesignRequest, Method};
use serde_json::{Value, json};

/// A short study: two commands, both stiffnesses ±10 % (normal), link-1 friction lognormal;
/// 4 s simulated so it stays quick.
fn study(samples: usize) -> RobustnessRequest {
    serde_json::from_value(json!({
        "designs": [
            {"basis": "ramped_sinusoid", "method": "l1", "rho": 0.5},
            {"basis": "ramped_sinusoid", "method": "zv"}
        ],
        "uncertainty": {
            "k5": {"distribution": "normal", "spread": 0.1},
            "k6": {"distribution": "normal", "spread": 0.1},
            "d1": {"distribution": "lognormal", "spread": 0.3}
        },
        "simulation": {"duration": 4.0},
        "samples": samples,
        "seed": 11,
        "per_sample": true
    }))
    .unwrap()
}

#[test]
fn draws_follow_their_distributions() {
    let n = 20_000u64;
    for (distribution, spread) in [
        (Distribution::Normal, 0.1),
        (Distribution::Uniform, 0.2),
        (Distribution::Lognormal, 0.25),
    ] {
        let u = Uncertainty {
            distribution,
            spread,
        };
        let x: Vec<f64> = (0..n).map(|k| draw(3, k, UncertainField::K5, &u)).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // Standard errors at n = 2e4: mean ≈ σ/141, variance ≈ σ²/100.
        match distribution {
            Distribution::Normal => {
                assert!((mean - 1.0).abs() < 4.0 * 0.1 / 141.0, "{mean}");
                assert!((var.sqrt() / 0.1 - 1.0).abs() < 0.03, "{var}");
            }
            Distribution::Uniform => {
                assert!(x.iter().all(|v| (0.8..1.2).contains(v)));
                assert!(
                    (mean - 1.0).abs() < 4.0 * 0.2 / 3f64.sqrt() / 141.0,
                    "{mean}"
                );
                // Var of ±s uniform: s²/3.
                assert!((var / (0.04 / 3.0) - 1.0).abs() < 0.04, "{var}");
            }
            Distribution::Lognormal => {
                assert!(x.iter().all(|v| *v > 0.0));
                let logs: Vec<f64> = x.iter().map(|v| v.ln()).collect();
                let m = logs.iter().sum::<f64>() / n as f64;
                let s = (logs.iter().map(|l| (l - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
                assert!(m.abs() < 4.0 * 0.25 / 141.0, "{m}");
                assert!((s / 0.25 - 1.0).abs() < 0.03, "{s}");
            }
        }
    }
    // Fields and samples draw independently: the correlation of k5 and k6 is ~0.
    let u = Uncertainty {
        distribution: Distribution::Normal,
        spread: 1.0 / 3.0,
    };
    let a: Vec<f64> = (0..n)
        .map(|k| draw(3, k, UncertainField::K5, &u) - 1.0)
        .collect();
    let b: Vec<f64> = (0..n)
        .map(|k| draw(3, k, UncertainField::K6, &u) - 1.0)
        .collect();
    let cov = a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / n as f64;
    assert!(cov.abs() / (1.0 / 9.0) < 0.03, "{cov}");
}

#[test]
fn shards_give_the_whole_studys_rows_and_summary_and_each_row_is_a_plain_simulation() {
    let req = study(6);
    let whole = run_range(Valid::new(&req).unwrap(), 0..6, &Progress::new()).unwrap();
    let a = run_range(Valid::new(&req).unwrap(), 0..2, &Progress::new()).unwrap();
    let b = run_range(Valid::new(&req).unwrap(), 2..6, &Progress::new()).unwrap();
    let rows = whole.rows.as_ref().unwrap();
    let (ra, rb) = (a.rows.unwrap(), b.rows.unwrap());
    let joined: Vec<Option<f64>> = ra.a_rv.iter().chain(&rb.a_rv).copied().collect();
    assert_eq!(joined, rows.a_rv);
    assert_eq!(
        ra.drawn["k5"]
            .iter()
            .chain(&rb.drawn["k5"])
            .copied()
            .collect::<Vec<_>>(),
        rows.drawn["k5"]
    );
    // The summary of the merged rows is the whole study's, bit for bit.
    let mut merged = ra.clone();
    for (col, more) in [
        (&mut merged.a_rv, &rb.a_rv),
        (&mut merged.delta_xy, &rb.delta_xy),
        (&mut merged.settling_time, &rb.settling_time),
    ] {
        col.extend(more);
    }
    merged.sample.extend(&rb.sample);
    merged.design.extend(&rb.design);
    merged.settled.extend(&rb.settled);
    merged.error.extend(rb.error.iter().cloned());
    let nominal: Vec<_> = whole.designs.iter().map(|d| d.nominal).collect();
    assert_eq!(summarize(&req, &nominal, &merged), whole.designs);
    assert_eq!(rows.sample, vec![0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]);
    assert_eq!(rows.design, vec![0, 1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1]);

    // Row (k, d) is the simulation of design d on sample k's robot, run the plain way.
    for (row, (&k, &d)) in rows.sample.iter().zip(&rows.design).enumerate().step_by(5) {
        let robot = req.sample_robot(k);
        assert_eq!(robot.k5, rows.drawn["k5"][row]);
        assert_eq!(robot.d1, rows.drawn["d1"][row]);
        assert_eq!(robot.p1, req.robot.p1, "an uncertain field only");
        let plain = simulate(&SimulationRequest {
            design: Some(req.designs[d].clone()),
            robot,
            simulation: req.simulation.clone(),
            ..SimulationRequest::default()
        })
        .unwrap();
        assert_eq!(Some(plain.metrics.a_rv), rows.a_rv[row]);
        assert_eq!(Some(plain.metrics.delta_xy), rows.delta_xy[row]);
        assert_eq!(Some(plain.metrics.settled), rows.settled[row]);
    }
    // The nominal is the default robot's simulation.
    let nominal = simulate(&SimulationRequest {
        design: Some(req.designs[0].clone()),
        simulation: req.simulation.clone(),
        ..SimulationRequest::default()
    })
    .unwrap();
    assert_eq!(whole.designs[0].nominal.a_rv, nominal.metrics.a_rv);
    // Summary statistics are those of the rows: percentiles are sample values, in order.
    for d in &whole.designs {
        let p = d.a_rv.unwrap();
        assert!(p.p5 <= p.p50 && p.p50 <= p.p95 && p.p95 <= p.worst);
        let mine: Vec<f64> = rows
            .design
            .iter()
            .zip(&rows.a_rv)
            .filter(|(x, _)| **x == d.index)
            .filter_map(|(_, v)| *v)
            .collect();
        assert_eq!(percentiles(&mine), d.a_rv);
        assert!(mine.contains(&p.p50));
        assert_eq!(d.simulated + d.failed, 6);
    }
}

#[test]
fn percentiles_are_nearest_rank() {
    // n = 200: ranks 10, 100, 190.
    let v: Vec<f64> = (0..200).map(|i| ((i * 37) % 200) as f64).collect();
    let p = percentiles(&v).unwrap();
    assert_eq!((p.p5, p.p50, p.p95, p.worst), (9.0, 99.0, 189.0, 199.0));
    assert_eq!(p.mean, 99.5);
    // n = 7: ⌈0.35⌉ = 1, ⌈3.5⌉ = 4, ⌈6.65⌉ = 7.
    let p = percentiles(&[7.0, 1.0, 6.0, 2.0, 5.0, 3.0, 4.0]).unwrap();
    assert_eq!((p.p5, p.p50, p.p95), (1.0, 4.0, 7.0));
}

#[test]
fn a_drawn_robot_out_of_range_is_a_failed_row_not_a_failed_study() {
    let mut req = study(1);
    req.designs.truncate(1);
    let u = Uncertainty {
        distribution: Distribution::Normal,
        spread: 0.3,
    };
    req.uncertainty.0.clear();
    req.uncertainty.0.insert(UncertainField::D1, u);
    // A sample whose d1 draws below zero (one in ~2600 at 0.3).
    let k = (0..200_000u64)
        .find(|&k| draw(req.seed, k, UncertainField::D1, &u) < 0.0)
        .expect("a negative draw");
    req.samples = k as usize + 2;
    let r = run_range(Valid::new(&req).unwrap(), k..k + 2, &Progress::new()).unwrap();
    let rows = r.rows.unwrap();
    assert_eq!(rows.a_rv[0], None);
    let e = rows.error[0].as_deref().unwrap();
    assert!(e.contains("robot.d1") && e.contains("out of range"), "{e}");
    assert!(rows.a_rv[1].is_some());
    assert_eq!((r.designs[0].simulated, r.designs[0].failed), (1, 1));
}

#[test]
fn every_bad_field_is_named() {
    let base = serde_json::to_value(study(10)).unwrap();
    let cases: Vec<(Value, &str)> = vec![
        (json!({"samples": 0}), "samples"),
        (json!({"samples": 1_000_001}), "samples"),
        (json!({"seed": 9_007_199_254_740_992u64}), "seed"),
        (json!({"designs": []}), "designs"),
        (json!({"uncertainty": {}}), "uncertainty"),
        (
            json!({"uncertainty": {"k5": {"distribution": "normal", "spread": 0.31}}}),
            "uncertainty.k5.spread",
        ),
        (
            json!({"uncertainty": {"k5": {"distribution": "uniform", "spread": 0.0}}}),
            "uncertainty.k5.spread",
        ),
        (
            json!({"uncertainty": {"k5": {"distribution": "lognormal", "spread": 1.5}}}),
            "uncertainty.k5.spread",
        ),
        (
            json!({"designs": [{"basis": "ramped_sinusoid", "method": "l1", "rho": -1.0}]}),
            "designs[0].rho",
        ),
        (
            json!({"designs": [{"basis": "ramped_sinusoid", "method": "zv", "gear_ratio": 4.0}]}),
            "designs[0].gear_ratio",
        ),
        (
            json!({"simulation": {"duration": 1.0}}),
            "simulation.duration",
        ),
        (json!({"robot": {"k5": -1.0}}), "robot.k5"),
    ];
    for (patch, field) in cases {
        let mut v = base.clone();
        for (k, x) in patch.as_object().unwrap() {
            v[k] = x.clone();
        }
        let req: RobustnessRequest = serde_json::from_value(v).unwrap();
        let e = req.validate().unwrap_err();
        assert_eq!(e.field().as_deref(), Some(field), "{patch}: {e}");
    }
    // An unknown field name is refused at parsing, naming it and the accepted ones.
    let mut v = base.clone();
    v["uncertainty"] = json!({"q9": {"distribution": "normal", "spread": 0.1}});
    let e = serde_json::from_value::<RobustnessRequest>(v)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`q9`") && e.contains("k5"), "{e}");
    // A shard's range must lie within the study.
    let e = run_range(Valid::new(&study(4)).unwrap(), 2..5, &Progress::new()).unwrap_err();
    assert_eq!(e.field().as_deref(), Some("samples"));
}

#[test]
fn a_cancelled_study_returns_cancelled() {
    let p = Progress::new();
    p.cancel();
    let e = robustness::run(Valid::new(&study(4)).unwrap(), &p).unwrap_err();
    assert_eq!(
        e,
        robustness::RobustnessError::Study(cmdshape::study::StudyError::Cancelled)
    );
}

fn batch(input: &str) -> Vec<Value> {
    let out = crate::cli_with_stdin(&["batch"], input);
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn batch_answers_every_line_by_id_and_goes_on_past_bad_ones() {
    let mut s = serde_json::to_value(study(4)).unwrap();
    s["per_sample"] = json!(false);
    let lines = [
        json!({"id": "a", "study": s, "samples": [0, 3]}).to_string(),
        json!({"id": "b", "study": s, "samples": [3, 4]}).to_string(),
        "{not json".to_string(),
        json!({"id": 7, "design": {"basis": "ramped_sinusoid", "method": "zv", "rho": -1}}).to_string(),
        json!({"id": 8, "design": {"basis": "ramped_sinusoid", "method": "zv"}}).to_string(),
        json!({"id": 9, "simulate": {"design": {"basis": "ramped_sinusoid", "method": "zv"}, "simulation": {"duration": 4.0}, "output": {"points": 2}}}).to_string(),
        json!({"id": 10, "study": s, "samples": [3, 5]}).to_string(),
        json!({"id": 11}).to_string(),
        json!({"id": 12, "design": {}, "simulate": {}}).to_string(),
        json!({"id": 13, "design": {"basis": "ramped_sinusoid", "method": "zv"}, "samples": [0, 1]}).to_string(),
        json!({"id": 14, "study": {"designs": [], "uncertainty": {"k5": {"distribution": "cauchy", "spread": 0.1}}}}).to_string(),
        "".to_string(),
        json!([1, 2]).to_string(),
        json!({"id": 15, "optimize": {"max_iterations": 1}}).to_string(),
        json!({"id": 16, "optimize": {"max_iterations": 0}}).to_string(),
        json!({"id": 17, "optimize": {"design": {"basis": "ramped_sinusoid", "method": "l1", "rho": -1}}}).to_string(),
    ];
    let answers = batch(&(lines.join("\n") + "\n"));
    assert_eq!(
        answers.len(),
        15,
        "the blank line is skipped, every other answered"
    );
    let by = |id: Value| -> &Value {
        answers
            .iter()
            .find(|a| a["id"] == id)
            .unwrap_or_else(|| panic!("no answer for {id}"))
    };
    let err = |id: Value| -> (String, Value) {
        let e = &by(id.clone())["error"];
        assert!(
            e["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{id}: {e}"
        );
        (e["code"].as_str().unwrap().to_string(), e["field"].clone())
    };
    // The two shards' rows are the whole study's.
    let whole = run_range(Valid::new(&study(4)).unwrap(), 0..4, &Progress::new()).unwrap();
    let mut a_rv: Vec<Value> = by(json!("a"))["study"]["rows"]["a_rv"]
        .as_array()
        .unwrap()
        .clone();
    a_rv.extend(
        by(json!("b"))["study"]["rows"]["a_rv"]
            .as_array()
            .unwrap()
            .clone(),
    );
    assert_eq!(
        a_rv,
        serde_json::to_value(&whole.rows.as_ref().unwrap().a_rv)
            .unwrap()
            .as_array()
            .unwrap()
            .clone()
    );
    assert_eq!(by(json!("b"))["study"]["range"], json!([3, 4]));
    assert_eq!(
        err(json!(7)),
        ("invalid_parameter".into(), json!("design.rho"))
    );
    assert!(by(json!(8))["design"]["profile"].is_object());
    assert!(
        by(json!(9))["simulate"]["metrics"]["a_rv"]
            .as_f64()
            .is_some()
    );
    assert_eq!(
        err(json!(10)),
        ("invalid_parameter".into(), json!("samples"))
    );
    assert_eq!(err(json!(11)).0, "invalid_parameter");
    assert_eq!(
        err(json!(12)),
        ("invalid_parameter".into(), json!("simulate"))
    );
    assert_eq!(err(json!(13)), ("unknown_field".into(), json!("samples")));
    assert_eq!(
        err(json!(14)),
        (
            "unknown_variant".into(),
            json!("study.uncertainty.k5.distribution")
        )
    );
    // An optimisation line: one monotone step whose request reproduces it as given coefficients.
    let optimized = &by(json!(15))["optimize"];
    let history = optimized["history"].as_array().unwrap();
    assert_eq!(history.len(), 2, "{optimized}");
    assert!(history[1].as_f64().unwrap() <= history[0].as_f64().unwrap());
    assert_eq!(optimized["metrics"]["a_rv"], history[1]);
    assert_eq!(optimized["request"]["method"], "given");
    assert_eq!(
        err(json!(16)),
        ("invalid_parameter".into(), json!("optimize.max_iterations"))
    );
    assert_eq!(
        err(json!(17)),
        ("invalid_parameter".into(), json!("optimize.design.rho"))
    );
    let nulls: Vec<&Value> = answers.iter().filter(|a| a["id"].is_null()).collect();
    assert_eq!(nulls.len(), 2);
    assert!(nulls.iter().all(|a| a["error"]["code"] == "malformed_json"));
}

/// Dask installed (pinned) under the target directory, once: the directory to put on
/// PYTHONPATH.
fn dask_site() -> PathBuf {
    let bin = cmdshape_tests::binary();
    let target = bin.parent().unwrap().parent().unwrap();
    let site = target.join("python").join("site");
    if !site.join("distributed").is_dir() {
        let status = Command::new("python3")
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "--target",
            ])
            .arg(&site)
            .args(["dask[distributed]==2026.8.0", "distributed==2026.8.0"])
            .status()
            .expect("python3 -m pip runs");
        assert!(status.success(), "pip install dask");
    }
    site
}

#[test]
fn dask_on_a_two_worker_local_cluster_equals_the_single_process_answer() {
    let site = dask_site();
    let mut req = study(200);
    // One command and 3 s simulated keep 200 samples to a few seconds.
    req.designs.truncate(1);
    req.simulation = SimulationParams {
        duration: Some(3.0),
        ..req.simulation
    };
    let dir = std::env::temp_dir().join(format!("cmdshape-dask-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("study.json");
    std::fs::write(&path, serde_json::to_string(&req).unwrap()).unwrap();
    let single = robustness::run(Valid::new(&req).unwrap(), &Progress::new()).unwrap();
    let script = Path::new(cmdshape_tests::ROOT).join("scripts/robustness_dask.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg("--request")
        .arg(&path)
        .args(["--workers", "2", "--shards", "5", "--cmdshape"])
        .arg(cmdshape_tests::binary())
        .env("PYTHONPATH", &site)
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let merged: Value = serde_json::from_slice(&out.stdout).unwrap();
    let single = serde_json::to_value(&single).unwrap();
    assert_eq!(merged["rows"], single["rows"]);
    assert_eq!(merged["designs"], single["designs"]);
    assert_eq!(merged["range"], json!([0, 200]));
    assert_eq!(merged, single);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_request_round_trips_and_names_its_defaults() {
    let r: RobustnessRequest = serde_json::from_value(json!({
        "designs": [{"basis": "versine", "method": "closed_form"}],
        "uncertainty": {"p2": {"distribution": "uniform", "spread": 0.2}}
    }))
    .unwrap();
    assert_eq!((r.samples, r.seed, r.per_sample), (200, 0, false));
    assert_eq!(
        r.designs[0],
        DesignRequest::benchmark(Basis::Versine, Method::ClosedForm)
    );
    let back: RobustnessRequest =
        serde_json::from_value(serde_json::to_value(&r).unwrap()).unwrap();
    assert_eq!(back, r);
}
