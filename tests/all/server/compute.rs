//! The synchronous endpoints: design (all methods), spectrum, sensitivity, and their CSV.

use axum::http::{StatusCode, header};
use serde_json::{Value, json};

use crate::server::common::*;

const METHODS: [&str; 8] = [
    "closed_form",
    "constrained_l2",
    "l1",
    "bang_bang",
    "polynomial",
    "zv",
    "zvd",
    "ei",
];

/// The benchmark with a 3 s move: ZVD and EI last one period of the 3.79 rad/s mode
/// (1.66 s) plus the 15.3 rad/s one's, 2.07 s, longer than the benchmark's 2 s move (the
/// core refuses that with a 422 on move_time).
fn shaper_design(method: &str) -> Value {
    let mut d = design(method);
    d["move_time"] = json!(3.0);
    d
}

#[tokio::test]
async fn design_at_two_seconds_is_too_short_for_zvd() {
    let (app, _) = app();
    let r = post(&app, "/api/design", &design("zvd")).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(
        r.error(),
        ("invalid_parameter".into(), Some("move_time".into()))
    );
}

#[tokio::test]
async fn design_returns_the_core_result_for_every_method() {
    let (app, _) = app();
    for method in METHODS {
        let r = post(&app, "/api/design", &shaper_design(method)).await;
        assert_eq!(r.status, StatusCode::OK, "{method}: {}", r.text());
        assert_eq!(r.header(header::CONTENT_TYPE), Some("application/json"));
        assert!(r.header(header::CONTENT_DISPOSITION).is_none());
        let v = r.json();
        assert_eq!(v["method"], method);
        for key in [
            "coefficients",
            "alphas",
            "gamma",
            "scale",
            "peak_acceleration",
            "fit_error_l2",
            "fit_error_l1",
            "objective",
            "max_abs_profile",
            "window_magnitude",
            "scaled_magnitude_db",
            "residual_magnitude_db",
            "solver",
            "profile",
            "trajectory",
        ] {
            assert!(v.get(key).is_some(), "{method}: no {key}");
        }
        // 3 s at 2 kHz, both ends included.
        assert_eq!(v["trajectory"]["t"].as_array().unwrap().len(), 6001);
        assert_eq!(v["profile"]["f"].as_array().unwrap().len(), 6001);
    }
}

#[tokio::test]
async fn design_agrees_with_the_library() {
    let (app, _) = app();
    let r = post(&app, "/api/design", &design("l1")).await;
    assert_eq!(r.status, StatusCode::OK);
    let req: cmdshape::shaping::DesignRequest =
        serde_json::from_value(design("l1")).expect("request");
    let lib = serde_json::to_value(cmdshape::shaping::design(&req).unwrap()).unwrap();
    assert_eq!(without_timing(r.json()), without_timing(lib));
}

#[tokio::test]
async fn design_csv_round_trips_to_the_json_numbers() {
    let (app, _) = app();
    let body = design("l1");
    let json = post(&app, "/api/design", &body).await.json();
    for r in [
        post(&app, "/api/design?format=csv", &body).await,
        send(
            &app,
            axum::http::Request::post("/api/design")
                .header(header::CONTENT_TYPE, "application/json")
                .header(header::ACCEPT, "text/csv")
                .body(axum::body::Body::from(body.to_string()))
                .unwrap(),
        )
        .await,
    ] {
        assert_eq!(r.status, StatusCode::OK);
        assert_eq!(
            r.header(header::CONTENT_TYPE),
            Some("text/csv; charset=utf-8")
        );
        assert_eq!(
            r.header(header::CONTENT_DISPOSITION),
            Some("attachment; filename=\"cmdshape-design.csv\"")
        );
        let (head, rows) = parse_csv(&r.text());
        assert_eq!(
            head,
            [
                "time_s",
                "f",
                "motor1_acceleration_rad_s2",
                "motor1_velocity_rad_s",
                "motor1_position_rad",
                "motor2_acceleration_rad_s2",
                "motor2_velocity_rad_s",
                "motor2_position_rad",
            ]
        );
        assert_eq!(rows.len(), 4001);
        let tr = &json["trajectory"];
        let cols: Vec<&Value> = vec![
            &tr["t"],
            &json["profile"]["f"],
            &tr["acceleration"][0],
            &tr["velocity"][0],
            &tr["position"][0],
            &tr["acceleration"][1],
            &tr["velocity"][1],
            &tr["position"][1],
        ];
        for (k, row) in rows.iter().enumerate() {
            for (c, cell) in row.iter().enumerate() {
                let x: f64 = cell.parse().unwrap();
                // Exactly the same f64: the CSV writes the shortest round-trip form.
                assert_eq!(
                    x,
                    cols[c][k].as_f64().unwrap(),
                    "row {k} column {}",
                    head[c]
                );
            }
        }
    }
    // `?format=json` is a download too.
    let r = post(&app, "/api/design?format=json", &body).await;
    assert_eq!(
        r.header(header::CONTENT_DISPOSITION),
        Some("attachment; filename=\"cmdshape-design.json\"")
    );
    assert_eq!(without_timing(r.json()), without_timing(json));
}

#[tokio::test]
async fn fifty_concurrent_designs_all_succeed_identically() {
    // 25 distinct requests, each sent twice at once, with a ρ no other test uses: the server's
    // design cache has not seen them, so the pairs are solved concurrently, and must agree.
    let (app, _) = app();
    let mut tasks = Vec::new();
    for i in 0..50 {
        let app = app.clone();
        let k = i / 2;
        let method = if k % 2 == 0 { "l1" } else { "closed_form" };
        let mut body = design(method);
        body["rho"] = json!(0.0123 * (1.0 + 1e-3 * k as f64));
        tasks.push(tokio::spawn(async move {
            let r = post(&app, "/api/design", &body).await;
            (k, r.status, without_timing(r.json()))
        }));
    }
    let mut first: std::collections::HashMap<usize, Value> = Default::default();
    for t in tasks {
        let (k, status, v) = t.await.unwrap();
        assert_eq!(status, StatusCode::OK);
        let f = first.entry(k).or_insert_with(|| v.clone());
        assert!(
            *f == v,
            "request {k}: results differ between identical requests"
        );
    }
    assert_eq!(first.len(), 25);
    // Whether solved or answered by the server's cache, each is what a fresh solve gives.
    for (k, v) in &first {
        let method = if k % 2 == 0 { "l1" } else { "closed_form" };
        let mut body = design(method);
        body["rho"] = json!(0.0123 * (1.0 + 1e-3 * *k as f64));
        let req: cmdshape::shaping::DesignRequest = serde_json::from_value(body).unwrap();
        let fresh = cmdshape::shaping::design(&req).unwrap();
        assert_eq!(v["gamma"].as_f64(), Some(fresh.gamma), "request {k}");
        assert_eq!(v["objective"].as_f64(), fresh.objective, "request {k}");
        let coefficients: Vec<Vec<f64>> =
            serde_json::from_value(v["coefficients"].clone()).unwrap();
        assert_eq!(coefficients, fresh.coefficients, "request {k}");
    }
}

#[tokio::test]
async fn spectrum_of_a_design_and_of_a_profile() {
    let (app, _) = app();
    let r = post(&app, "/api/spectrum", &json!({ "design": design("l1") })).await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    let v = r.json();
    let n = v["omega"].as_array().unwrap().len();
    assert_eq!(v["magnitude_db"].as_array().unwrap().len(), n);
    assert_eq!(v["windows"].as_array().unwrap().len(), 2);

    let t: Vec<f64> = (0..=200).map(|k| k as f64 / 100.0).collect();
    let a: Vec<f64> = t
        .iter()
        .map(|&x| if x < 1.0 { 1.0 } else { -1.0 })
        .collect();
    let r = post(
        &app,
        "/api/spectrum?format=csv",
        &json!({ "profile": { "t": t, "a": a }, "points": 101 }),
    )
    .await;
    assert_eq!(r.status, StatusCode::OK, "{}", r.text());
    assert_eq!(
        r.header(header::CONTENT_DISPOSITION),
        Some("attachment; filename=\"cmdshape-spectrum.csv\"")
    );
    let (head, rows) = parse_csv(&r.text());
    assert_eq!(
        head,
        [
            "omega_rad_s",
            "magnitude",
            "magnitude_db",
            "bang_bang_magnitude",
            "bang_bang_db"
        ]
    );
    assert_eq!(rows.len(), 101);
}

#[tokio::test]
async fn sensitivity_curves_with_their_band() {
    let (app, _) = app();
    for method in ["l1", "zv", "zvd", "ei"] {
        let body = json!({ "design": shaper_design(method) });
        let r = post(&app, "/api/sensitivity", &body).await;
        assert_eq!(r.status, StatusCode::OK, "{method}: {}", r.text());
        let v = r.json();
        // Two modes × three default dampings.
        assert_eq!(v["curves"].as_array().unwrap().len(), 6, "{method}");
    }
    let r = post(
        &app,
        "/api/sensitivity?format=csv",
        &json!({ "design": design("zv"), "points": 11, "damping": [0.0] }),
    )
    .await;
    let json = post(
        &app,
        "/api/sensitivity",
        &json!({ "design": design("zv"), "points": 11, "damping": [0.0] }),
    )
    .await
    .json();
    let (head, rows) = parse_csv(&r.text());
    assert_eq!(
        head,
        [
            "mode_rad_s",
            "damping_ratio",
            "frequency_ratio",
            "amplitude_rad_per_rad"
        ]
    );
    assert_eq!(rows.len(), 22);
    let amps: Vec<f64> = json["curves"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|c| c["amplitude"].as_array().unwrap().clone())
        .map(|x| x.as_f64().unwrap())
        .collect();
    let csv_amps: Vec<f64> = rows.iter().map(|r| r[3].parse().unwrap()).collect();
    assert_eq!(amps, csv_amps);
}

#[tokio::test]
async fn a_repeated_design_is_answered_by_the_cache_and_says_so() {
    let (app, _) = crate::server::common::app();
    let mut body = design("l1");
    body["rho"] = json!(0.0456);
    let a = post(&app, "/api/design", &body).await.json();
    let b = post(&app, "/api/design", &body).await.json();
    assert_eq!(a["solver"]["cached"], json!(false));
    assert_eq!(b["solver"]["cached"], json!(true));
    assert_eq!(a["solver"]["algorithm"], json!("active_set"));
    assert!(a["solver"]["kkt"]["stationarity"].as_f64().unwrap() < 1e-9);
    assert_eq!(without_timing(a.clone()), without_timing(b));
    // Another server (another cache) solves afresh and gets the same design.
    let (other, _) = crate::server::common::app();
    let c = post(&other, "/api/design", &body).await.json();
    assert_eq!(c["solver"]["cached"], json!(false));
    assert_eq!(without_timing(a), without_timing(c));
}

/// The live page's request: the profile at 801 points, no trajectory, the spectrum and the
/// sensitivity of the same design, in one answer.
fn lean(method: &str) -> Value {
    let mut body = design(method);
    body["output"] = json!({
        "profile_points": 801,
        "trajectory": false,
        "spectrum": {},
        "sensitivity": {},
    });
    body
}

#[tokio::test]
async fn a_design_carries_what_its_output_asks_and_nothing_else() {
    let (app, _) = app();
    let lean_r = post(&app, "/api/design", &lean("l1")).await;
    assert_eq!(lean_r.status, StatusCode::OK, "{}", lean_r.text());
    let whole_r = post(&app, "/api/design", &design("l1")).await;
    assert!(
        lean_r.body.len() * 3 < whole_r.body.len(),
        "the lean answer is a fraction of the whole ({} vs {} bytes)",
        lean_r.body.len(),
        whole_r.body.len()
    );
    let mut v = lean_r.json();
    let mut whole = whole_r.json();
    assert!(
        v.get("trajectory").is_none(),
        "trajectory: false leaves it out"
    );
    assert!(whole.get("spectrum").is_none() && whole.get("sensitivity").is_none());

    // The profile: f* at t_k = k T / 800, the same values as the 2 kHz samples at those times
    // (every fifth of T = 2 s at 2 kHz).
    let col = |v: &Value, k: &str| -> Vec<f64> {
        v["profile"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (t, f) = (col(&v, "t"), col(&v, "f"));
    let whole_f = col(&whole, "f");
    assert_eq!((t.len(), f.len()), (801, 801));
    for k in 0..801 {
        assert!(
            (t[k] - 2.0 * k as f64 / 800.0).abs() < 1e-12,
            "t[{k}] = {}",
            t[k]
        );
        assert!(
            (f[k] - whole_f[5 * k]).abs() < 1e-9,
            "f[{k}] = {} vs the 2 kHz sample {}",
            f[k],
            whole_f[5 * k]
        );
    }
    assert_eq!(t[800], 2.0, "the last point is the end of the move");

    // The spectrum and the sensitivity are those of their own routes for the same design.
    let spectrum = post(&app, "/api/spectrum", &json!({ "design": design("l1") })).await;
    assert_eq!(v["spectrum"], spectrum.json());
    let sens = post(&app, "/api/sensitivity", &json!({ "design": design("l1") })).await;
    assert_eq!(v["sensitivity"], sens.json());

    // Everything else is the whole report's.
    let o = v.as_object_mut().unwrap();
    for k in ["profile", "spectrum", "sensitivity"] {
        o.remove(k);
    }
    let w = whole.as_object_mut().unwrap();
    for k in ["profile", "trajectory"] {
        w.remove(k);
    }
    assert_eq!(without_timing(v), without_timing(whole));
}

#[tokio::test]
async fn an_empty_output_is_the_whole_report_and_options_reach_the_parts() {
    let (app, _) = app();
    let mut body = design("closed_form");
    let whole = post(&app, "/api/design", &body).await.json();
    body["output"] = json!({});
    let same = post(&app, "/api/design", &body).await;
    assert_eq!(same.status, StatusCode::OK, "{}", same.text());
    assert_eq!(without_timing(same.json()), without_timing(whole.clone()));
    // An empty output is no output: the CSV download takes it.
    let csv = post(&app, "/api/design?format=csv", &body).await;
    assert_eq!(csv.status, StatusCode::OK, "{}", csv.text());

    // The profile at its points beside the trajectory at sample_rate; the parts' options.
    body["output"] = json!({
        "profile_points": 2,
        "spectrum": { "points": 16, "omega_max": 30.0 },
        "sensitivity": { "points": 5, "damping": [0.02], "ratio_min": 0.9, "ratio_max": 1.1, "tolerance": 0.5 },
    });
    let v = post(&app, "/api/design", &body).await.json();
    assert_eq!(v["profile"]["t"], json!([0.0, 2.0]));
    assert_eq!(v["trajectory"], whole["trajectory"]);
    assert_eq!(v["trajectory"]["t"].as_array().unwrap().len(), 4001);
    let om = v["spectrum"]["omega"].as_array().unwrap();
    assert_eq!((om.len(), om[15].as_f64()), (16, Some(30.0)));
    let curves = v["sensitivity"]["curves"].as_array().unwrap();
    assert_eq!(curves.len(), 2, "two modes × one damping");
    assert_eq!(curves[0]["damping"], json!(0.02));
    let ratio: Vec<f64> = curves[0]["ratio"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(ratio.len(), 5);
    for (k, r) in ratio.iter().enumerate() {
        assert!(
            (r - (0.9 + 0.05 * k as f64)).abs() < 1e-12,
            "ratio[{k}] = {r}"
        );
    }
    assert_eq!(v["sensitivity"]["tolerance"], json!(0.5));
}

#[tokio::test]
async fn a_bad_output_is_a_422_naming_its_field() {
    let (app, _) = app();
    let cases = [
        (
            json!({ "profile_points": 1 }),
            "invalid_parameter",
            "output.profile_points",
        ),
        (
            json!({ "profile_points": 20002 }),
            "invalid_parameter",
            "output.profile_points",
        ),
        (
            json!({ "profile_points": -3 }),
            "invalid_value",
            "output.profile_points",
        ),
        (
            json!({ "profile_points": "801" }),
            "invalid_type",
            "output.profile_points",
        ),
        (
            json!({ "trajectory": "no" }),
            "invalid_type",
            "output.trajectory",
        ),
        (json!({ "points": 801 }), "unknown_field", "output.points"),
        (
            json!({ "spectrum": { "points": 5 } }),
            "invalid_parameter",
            "output.spectrum.points",
        ),
        (
            json!({ "spectrum": { "design": {} } }),
            "unknown_field",
            "output.spectrum.design",
        ),
        (
            json!({ "sensitivity": { "damping": [0.0, 2.0] } }),
            "invalid_parameter",
            "output.sensitivity.damping[1]",
        ),
        (
            json!({ "sensitivity": { "ratio_min": 2.0 } }),
            "invalid_parameter",
            "output.sensitivity.ratio_max",
        ),
        (json!(7), "invalid_type", "output"),
    ];
    for (output, code, field) in cases {
        let mut body = design("l1");
        body["output"] = output.clone();
        let r = post(&app, "/api/design", &body).await;
        assert_eq!(
            r.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{output}: {}",
            r.text()
        );
        assert_eq!(r.error(), (code.into(), Some(field.into())), "{output}");
    }
    // The range is in the message, from the limits table.
    let mut body = design("l1");
    body["output"] = json!({ "profile_points": 1 });
    let r = post(&app, "/api/design", &body).await;
    assert!(r.text().contains("2..=20001"), "{}", r.text());
    // A CSV is the whole table: an output with it is refused, not ignored.
    body["output"] = json!({ "trajectory": false });
    let r = post(&app, "/api/design?format=csv", &body).await;
    assert_eq!(r.status, StatusCode::UNPROCESSABLE_ENTITY, "{}", r.text());
    assert_eq!(
        r.error(),
        ("invalid_parameter".into(), Some("output".into()))
    );
}

#[tokio::test]
async fn the_output_limits_are_in_the_defaults() {
    let (app, _) = app();
    let v = get(&app, "/api/defaults").await.json();
    let fields = v["output_limits"]["fields"].as_array().unwrap();
    assert_eq!(fields.len(), 1);
    assert_eq!(fields[0]["field"], json!("profile_points"));
    assert_eq!(
        (fields[0]["min"].as_f64(), fields[0]["max"].as_f64()),
        (Some(2.0), Some(20001.0))
    );
    assert_eq!(fields[0]["integer"], json!(true));
}

/// `GET /api/defaults`' `methods` are the methods the API takes, each in its family, and a
/// shaper's published duration is the one the server refuses a move by: modes 3.79 and
/// 15.3 rad/s, ζ = 0.05, a move just shorter than the summed durations is a 422 on
/// `move_time`, one just longer is designed.
#[tokio::test]
async fn the_methods_and_shaper_durations_are_in_the_defaults() {
    let (app, _) = app();
    let v = get(&app, "/api/defaults").await.json();
    let methods = v["methods"].as_array().unwrap();
    let names: Vec<&str> = methods
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    let api: Vec<&str> = cmdshape::shaping::Method::ALL
        .iter()
        .map(|m| m.name())
        .collect();
    assert_eq!(names, api);
    for n in ["mzv", "2hump_ei", "3hump_ei"] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }
    let family = |n: &str| methods.iter().find(|m| m["name"] == n).unwrap()["family"].clone();
    assert_eq!(family("l1"), json!("fitted"));
    assert_eq!(family("bang_bang"), json!("comparator"));
    assert_eq!(family("given"), json!("given"));
    let (modes, zeta) = ([3.79, 15.3], 0.05);
    let mut shapers = 0;
    for m in methods {
        let name = m["name"].as_str().unwrap();
        let Some(periods) = m["shaper"]["periods"].as_f64() else {
            assert!(m["shaper"].is_null(), "{m}");
            continue;
        };
        shapers += 1;
        assert_eq!(
            m["shaper"]["uses_ei_tolerance"],
            json!(name.ends_with("ei")),
            "{m}"
        );
        let duration: f64 = modes
            .iter()
            .map(|w| periods * std::f64::consts::TAU / (w * (1.0f64 - zeta * zeta).sqrt()))
            .sum();
        let at = |move_time: f64| {
            let mut body = design(name);
            body["modes"] = json!(modes);
            body["damping"] = json!(zeta);
            body["move_time"] = json!(move_time);
            body
        };
        let short = post(&app, "/api/design", &at(duration * 0.999)).await;
        assert_eq!(short.status, StatusCode::UNPROCESSABLE_ENTITY, "{name}");
        assert_eq!(short.json()["error"]["field"], json!("move_time"), "{name}");
        // A hair past it (the fit error of a move a few ulps past overflowed once: a 500) is
        // refused too, by the least fraction the shaper leaves to its bang-bang; ten times
        // that fraction past it is a design.
        let base = v["design_limits"]["shaper_min_base"].as_f64().unwrap();
        assert_eq!(base, 1e-9);
        let hair = post(&app, "/api/design", &at(duration * (1.0 + base / 1000.0))).await;
        assert_eq!(
            hair.status,
            StatusCode::UNPROCESSABLE_ENTITY,
            "{name}: {}",
            hair.text()
        );
        assert_eq!(hair.json()["error"]["field"], json!("move_time"), "{name}");
        let past = post(&app, "/api/design", &at(duration * (1.0 + 10.0 * base))).await;
        assert_eq!(past.status, StatusCode::OK, "{name}: {}", past.text());
        let long = post(&app, "/api/design", &at(duration * 1.01)).await;
        assert_eq!(long.status, StatusCode::OK, "{name}: {}", long.text());
    }
    assert_eq!(shapers, 6);
    // `takes_caps` says which methods the server lets take a cap: each is asked with one.
    let mut capped = Vec::new();
    for m in methods {
        let name = m["name"].as_str().unwrap();
        let mut body = design(name);
        if name == "given" {
            body["coefficients"] = json!(vec![0.05; 20]);
        }
        body["max_scale"] = json!(3.0);
        let r = post(&app, "/api/design", &body).await;
        if m["takes_caps"] == json!(true) {
            assert_eq!(r.status, StatusCode::OK, "{name} takes a cap: {}", r.text());
            capped.push(name);
        } else {
            assert_eq!(m["takes_caps"], json!(false), "{m}");
            assert_eq!(
                r.status,
                StatusCode::UNPROCESSABLE_ENTITY,
                "{name}: {}",
                r.text()
            );
            assert_eq!(r.json()["error"]["field"], json!("max_scale"), "{name}");
        }
    }
    assert_eq!(capped, ["constrained_l2", "l1"]);
    // `shaper.impulses` and `design_limits.shaper_impulses_max`: the most distinct modes a
    // shaper takes is the largest n with impulses^n within the cap; one more is a 422 on modes.
    let cap = v["design_limits"]["shaper_impulses_max"].as_u64().unwrap();
    assert_eq!(cap as usize, cmdshape::shaping::MAX_IMPULSES);
    for m in methods.iter().filter(|m| m["shaper"].is_object()) {
        let name = m["name"].as_str().unwrap();
        let per = m["shaper"]["impulses"].as_u64().unwrap();
        assert!((2..=5).contains(&per), "{m}");
        let most = (1..=8u32)
            .take_while(|&n| per.pow(n) <= cap)
            .last()
            .unwrap();
        let with = |n: u32| {
            let mut body = design(name);
            body["modes"] = json!((1..=n).map(|k| 10.0 * k as f64).collect::<Vec<_>>());
            body["move_time"] = json!(10.0);
            body
        };
        let r = post(&app, "/api/design", &with(most)).await;
        assert_eq!(
            r.status,
            StatusCode::OK,
            "{name} over {most} modes: {}",
            r.text()
        );
        if most < 8 {
            let r = post(&app, "/api/design", &with(most + 1)).await;
            assert_eq!(
                r.status,
                StatusCode::UNPROCESSABLE_ENTITY,
                "{name}: {}",
                r.text()
            );
            assert_eq!(r.json()["error"]["field"], json!("modes"), "{name}");
        }
    }
}

/// Any damping of any move has a sensitivity: at ζ·ω·T = 0.9 · 15.3 · 1.5 · 60 ≈ 1240, far
/// past e^{709}, every curve of the longest move answers, finite and non-negative (the
/// closed form takes e^{−ζωT} with the transform, `Shape::decayed_transform`), and the
/// defaults carry no bound on it.
#[tokio::test]
async fn a_heavily_damped_long_move_has_a_sensitivity() {
    let (app, _) = app();
    let v = get(&app, "/api/defaults").await.json();
    assert_eq!(
        v["output_limits"].get("sensitivity_max_decay_exponent"),
        None
    );
    for method in ["l1", "bang_bang", "zv", "polynomial"] {
        let mut d = design(method);
        d["move_time"] = json!(60.0);
        let body = json!({"design": d, "ratio_max": 1.5, "damping": [0.0, 0.3, 0.9]});
        let r = post(&app, "/api/sensitivity", &body).await;
        assert_eq!(r.status, StatusCode::OK, "{method}: {}", r.text());
        let curves = r.json()["curves"].as_array().unwrap().clone();
        assert_eq!(curves.len(), 2 * 3, "{method}");
        for c in &curves {
            let amplitude = c["amplitude"].as_array().unwrap();
            assert!(!amplitude.is_empty());
            assert!(
                amplitude
                    .iter()
                    .all(|a| a.as_f64().is_some_and(|a| a >= 0.0)),
                "{method}: {c}"
            );
        }
    }
}
