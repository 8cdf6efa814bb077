//! Integer fields take any integral JSON number (docs/api.md, "The API at a glance"): on every
//! route, each integer field written `132.0` gives exactly the answer of `132`, and `132.5`,
//! `-1` and `1e30` are 422 naming the field and the range. (`POST /api/calibrate` has no
//! integer field of its own: its `record` refuses `welch`, `peaks` and `free_decay`.)

use std::time::Duration;

use axum::Router;
use axum::http::StatusCode;
use serde_json::{Value, json};

use super::common::*;

/// One route, a body with every integer field set to an integer, and those fields' paths
/// (the path the error names; the body's own path too). `job`: the route answers 202.
struct Case {
    route: &'static str,
    body: Value,
    fields: &'static [&'static str],
    job: bool,
}

fn lean_design() -> Value {
    json!({
        "basis": "ramped_sinusoid", "method": "closed_form",
        "harmonics": 12, "window_points": 7, "grid_points": 500, "segments": 4
    })
}

/// A 5 Hz free decay at 200 Hz, with every integer option of identification.
fn record() -> Value {
    let t: Vec<f64> = (0..2000).map(|k| f64::from(k) / 200.0).collect();
    let a: Vec<f64> = t
        .iter()
        .map(|&x| (-0.3 * x).exp() * (31.4 * x).cos())
        .collect();
    json!({
        "t": t, "a": [a],
        "welch": { "segment": 512 },
        "peaks": { "max_modes": 3 },
        "free_decay": { "start": 0, "order": 2 }
    })
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            route: "/api/design",
            body: {
                let mut b = lean_design();
                b["output"] = json!({
                    "profile_points": 801,
                    "spectrum": { "points": 301 },
                    "sensitivity": { "points": 41 },
                    "simulation": {
                        "simulation": { "duration": 2.5, "decimation": 4 },
                        "points": 51
                    }
                });
                b
            },
            fields: &[
                "harmonics",
                "window_points",
                "grid_points",
                "segments",
                "output.profile_points",
                "output.spectrum.points",
                "output.sensitivity.points",
                "output.simulation.simulation.decimation",
                "output.simulation.points",
            ],
            job: false,
        },
        Case {
            route: "/api/spectrum",
            body: json!({ "design": lean_design(), "points": 301 }),
            fields: &[
                "design.harmonics",
                "design.window_points",
                "design.grid_points",
                "design.segments",
                "points",
            ],
            job: false,
        },
        Case {
            route: "/api/sensitivity",
            body: json!({ "design": lean_design(), "points": 41 }),
            fields: &[
                "design.harmonics",
                "design.window_points",
                "design.grid_points",
                "design.segments",
                "points",
            ],
            job: false,
        },
        Case {
            route: "/api/identify",
            body: record(),
            fields: &["welch.segment", "peaks.max_modes", "free_decay.order"],
            job: false,
        },
        Case {
            route: "/api/score",
            body: json!({ "identify": record(), "design": lean_design(), "methods": ["zv"] }),
            fields: &[
                "identify.welch.segment",
                "identify.peaks.max_modes",
                "identify.free_decay.order",
                "design.harmonics",
                "design.grid_points",
            ],
            job: false,
        },
        Case {
            route: "/api/simulate",
            body: json!({
                "design": lean_design(),
                "controller": { "encoder_counts": 4096, "dac_bits": 12 },
                "simulation": { "duration": 2.5, "decimation": 4 },
                "output": { "series": ["t", "link_angle"], "points": 51 }
            }),
            fields: &[
                "design.harmonics",
                "controller.encoder_counts",
                "controller.dac_bits",
                "simulation.decimation",
                "output.points",
            ],
            job: true,
        },
        Case {
            route: "/api/simulate",
            body: json!({
                "design": lean_design(),
                "plant": { "kind": "modal", "modes": [15.3], "damping": [0.02] },
                "simulation": { "duration": 2.5, "axis": 0, "decimation": 4 },
                "output": { "points": 51 }
            }),
            fields: &[
                "design.segments",
                "simulation.axis",
                "simulation.decimation",
                "output.points",
            ],
            job: true,
        },
        Case {
            route: "/api/sweep",
            body: json!({ "design": lean_design(), "points": 3 }),
            fields: &["design.harmonics", "design.grid_points", "points"],
            job: true,
        },
        Case {
            route: "/api/robustness",
            body: json!({
                "designs": [lean_design()],
                "uncertainty": { "k5": { "distribution": "normal", "spread": 0.1 } },
                "simulation": { "duration": 2.5, "decimation": 4 },
                "samples": 2,
                "seed": 7
            }),
            fields: &[
                "designs[0].harmonics",
                "simulation.decimation",
                "samples",
                "seed",
            ],
            job: true,
        },
        Case {
            route: "/api/optimize",
            body: json!({ "max_iterations": 1, "simulation": { "duration": 2.5, "decimation": 4 } }),
            fields: &["max_iterations", "simulation.decimation"],
            job: true,
        },
    ]
}

/// The value at a dotted path (`designs[0].harmonics`), made if absent.
fn at<'a>(body: &'a mut Value, path: &str) -> &'a mut Value {
    path.split('.')
        .fold(body, |v, key| match key.split_once('[') {
            Some((name, index)) => {
                let i: usize = index.trim_end_matches(']').parse().unwrap();
                &mut v[name][i]
            }
            None => &mut v[key],
        })
}

/// `body` with every listed field's integer `n` written as the raw JSON text `written(n)`
/// (serde_json would write both `132.0` and `1.32e2` as `132.0`).
fn rewritten(body: &Value, fields: &[&str], written: impl Fn(u64) -> String) -> String {
    let mut b = body.clone();
    let mut raw = Vec::new();
    for (k, f) in fields.iter().enumerate() {
        let slot = at(&mut b, f);
        let n = slot
            .as_u64()
            .unwrap_or_else(|| panic!("{f} is not an integer in {body}"));
        *slot = json!(format!("@{k}@"));
        raw.push((format!("\"@{k}@\""), written(n)));
    }
    raw.into_iter()
        .fold(b.to_string(), |text, (marker, n)| text.replace(&marker, &n))
}

/// A request's answer with what differs run to run removed: a job's result, or the body.
async fn answer(app: &Router, case: &Case, text: String) -> Result<Value, (StatusCode, String)> {
    let r = post_raw(app, case.route, text).await;
    let expected = if case.job {
        StatusCode::ACCEPTED
    } else {
        StatusCode::OK
    };
    if r.status != expected {
        return Err((r.status, r.text()));
    }
    let v = if case.job {
        let id = r.json()["id"].as_str().unwrap().to_string();
        let seen = wait_job(app, &id, Duration::from_secs(60)).await;
        assert_eq!(seen.last().unwrap()["status"], "done", "{}", case.route);
        get(app, &format!("/api/jobs/{id}/result")).await.json()
    } else {
        r.json()
    };
    Ok(timeless(v))
}

/// Drop wall-clock and cache fields at any depth.
fn timeless(v: Value) -> Value {
    match v {
        Value::Object(o) => Value::Object(
            o.into_iter()
                .filter(|(k, _)| !(k.starts_with("time_") || k.ends_with("_ms") || k == "cached"))
                .map(|(k, v)| (k, timeless(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.into_iter().map(timeless).collect()),
        other => other,
    }
}

#[tokio::test]
async fn integral_numbers_give_the_answer_of_the_integer_on_every_route() {
    let (app, _) = app();
    for case in cases() {
        let plain = answer(&app, &case, case.body.to_string())
            .await
            .unwrap_or_else(|e| panic!("{}: {e:?}", case.route));
        for (style, written) in [
            ("n.0", (|n| format!("{n}.0")) as fn(u64) -> String),
            ("exponent", |n| format!("{}e{}", n as f64 / 10.0, 1)),
        ] {
            let text = rewritten(&case.body, case.fields, written);
            let got = answer(&app, &case, text.clone())
                .await
                .unwrap_or_else(|e| panic!("{} {style}: {e:?}\n{text}", case.route));
            assert_eq!(got, plain, "{} {style}: {text}", case.route);
        }
    }
}

#[tokio::test]
async fn non_integral_negative_and_huge_numbers_are_refused_naming_the_field() {
    let (app, _) = app();
    for case in cases() {
        for field in case.fields {
            for (written, code) in [
                ("132.5", "invalid_type"),
                ("-1", "invalid_value"),
                ("1e30", "invalid_value"),
            ] {
                let mut b = case.body.clone();
                *at(&mut b, field) = json!("@bad@");
                let text = b.to_string().replace("\"@bad@\"", written);
                let r = post_raw(&app, case.route, text).await;
                assert_eq!(
                    r.status,
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "{} {field} = {written}: {}",
                    case.route,
                    r.text()
                );
                let (got_code, got_field) = r.error();
                assert_eq!(
                    (got_code.as_str(), got_field.as_deref()),
                    (code, Some(*field)),
                    "{} {field} = {written}: {}",
                    case.route,
                    r.text()
                );
                assert!(
                    r.text().contains("an integer in 0..="),
                    "{} {field} = {written}: {}",
                    case.route,
                    r.text()
                );
            }
        }
    }
}

/// A seed's limit is 0..=2^53 - 1, so every seed a client may send is exact as a float; an
/// integral float above 2^53 is refused by the reading itself, which says why.
#[tokio::test]
async fn a_seed_written_as_a_float_is_exact_up_to_its_limit() {
    let (app, _) = app();
    let case = cases()
        .into_iter()
        .find(|c| c.route == "/api/robustness")
        .unwrap();
    let with_seed = |seed: &str| {
        let text = case
            .body
            .to_string()
            .replace("\"seed\":7", &format!("\"seed\":{seed}"));
        assert!(text.contains(seed));
        text
    };
    let top = answer(&app, &case, with_seed("9007199254740991"))
        .await
        .unwrap();
    let float = answer(&app, &case, with_seed("9007199254740991.0"))
        .await
        .unwrap();
    assert_eq!(top, float);
    // 2^53 + 2 is a float exactly, but a float there stands for a range of integers.
    let r = post_raw(&app, case.route, with_seed("9007199254740994.0")).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(
        r.error(),
        ("invalid_value".to_string(), Some("seed".to_string()))
    );
    assert!(r.text().contains("2^53 = 9007199254740992"), "{}", r.text());
    // Written as an integer it is read exactly, and the seed's limit names its range.
    let r = post_raw(&app, case.route, with_seed("9007199254740994")).await;
    assert_eq!(
        r.error(),
        ("invalid_parameter".to_string(), Some("seed".to_string()))
    );
    assert!(r.text().contains("0..=9007199254740991"), "{}", r.text());
}

/// A query string is text, not JSON: an integer parameter is written in digits.
#[tokio::test]
async fn an_integer_query_parameter_is_written_in_digits() {
    let (app, _) = app();
    let r = get(&app, "/api/modes?from=0&to=1&points=5").await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let r = get(&app, "/api/modes?from=0&to=1&points=5.0").await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(
        r.error(),
        ("invalid_parameter".to_string(), Some("points".to_string()))
    );
}

/// `cmdshape design --request -` reads the same request type, so `12.0` is 12 there too.
#[cfg(feature = "cli")]
#[test]
fn the_cli_reads_an_integral_number_as_the_integer() {
    let run = |body: &str| crate::cli_with_stdin(&["design", "--request", "-"], body);
    let body = |h: &str| {
        format!(
            "{{\"basis\": \"ramped_sinusoid\", \"method\": \"closed_form\", \"harmonics\": {h}}}"
        )
    };
    let answer = |h: &str| {
        let out = run(&body(h));
        assert!(
            out.status.success(),
            "{h}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        timeless(v)
    };
    // 12, not the default 20: one α per harmonic.
    let plain = answer("12");
    assert_eq!(
        plain["alphas"].as_array().map(Vec::len),
        Some(12),
        "{plain}"
    );
    assert_eq!(answer("12.0"), plain);
    assert_eq!(answer("1.2e1"), plain);
    let out = run(&body("12.5"));
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("design request: harmonics: invalid type")
            && err.contains("an integer in 0..="),
        "{err}"
    );
}

/// Every `--request` of the CLI names the field at fault as the server does (it printed
/// serde's message alone for optimize, robustness, calibrate and identify).
#[cfg(feature = "cli")]
#[test]
fn every_cli_request_error_names_the_field() {
    use std::process::Command;
    let dir = std::env::temp_dir().join(format!("cmdshape-cli-fields-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (args, body, want) in [
        (
            vec!["optimize", "--request", "-"],
            r#"{"design": {"basis": "ramped_sinusoid", "method": "l1", "harmonics": 12.5}}"#,
            "design.harmonics: ",
        ),
        (
            vec!["robustness", "--request", "-"],
            r#"{"designs": [{"basis": "ramped_sinusoid", "method": "l1"}], "samples": 2.5}"#,
            "samples: ",
        ),
        (
            vec!["design", "--request", "-"],
            r#"{"basis": "ramped_sinusoid", "method": "l1", "harmonics": 12.5}"#,
            "design request: harmonics: ",
        ),
    ] {
        let out = crate::cli_with_stdin(&args, body);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} accepted {body}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    for (cmd, body, want) in [
        ("calibrate", r#"{"psd": {"freq": [1, 2]}}"#, "psd.freq: "),
        ("identify", r#"{"t": [0, 1], "a": "x"}"#, "a: "),
    ] {
        let file = dir.join(format!("{cmd}.json"));
        std::fs::write(&file, body).unwrap();
        let out = Command::new(cmdshape_tests::binary())
            .args([cmd, file.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{cmd} accepted {body}");
        assert!(err.contains(want), "{cmd}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
