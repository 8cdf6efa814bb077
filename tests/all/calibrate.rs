//! Shaper calibration (docs/calibrate.md): Klipper's figures on its synthetic resonance
//! CSVs, the shapers' identities, the vibration ratio against a time-domain simulation,
//! MZV against its least-squares definition, smoothing by its formula, the custom shaper's
//! guarantee, the three sources and every kind of bad input.

mod moves;

use std::f64::consts::PI;

use cmdshape::calibrate::{
    CalibrateError, CalibrateRequest, CalibrateResult, ClassicShaper, Impulses, MoveCommand,
    PrinterMove, ShaperName, calibrate, mzv_undamped, normalise,
};
use cmdshape::identify::{
    IdentifyRequest, Psd, WelchOptions, WelchWindow, move_residual, remaining_vibration,
};
use cmdshape::shaping::{Basis, DesignRequest, Method, Modes, motor_trajectory};
use serde_json::Value;

fn file(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/tests/data/klipper_synthetic/{name}",
        cmdshape_tests::ROOT
    ))
    .unwrap()
}

fn csv_request(name: &str) -> CalibrateRequest {
    CalibrateRequest {
        psd_csv: Some(file(name)),
        ..CalibrateRequest::default()
    }
}

const ALL: [ClassicShaper; 6] = [
    ClassicShaper::Zv,
    ClassicShaper::Mzv,
    ClassicShaper::Zvd,
    ClassicShaper::Ei,
    ClassicShaper::TwoHumpEi,
    ClassicShaper::ThreeHumpEi,
];

/// Klipper's own figures (as it prints them) on its three synthetic resonance CSVs: every
/// shaper's frequency within 0.5 Hz, vibrations within 0.5 points, smoothing and
/// max_accel within 3 %, and the same recommended shaper; the custom shaper at no more
/// vibrations than the recommended one and at least its max_accel.
#[test]
fn klipper_figures_on_the_synthetic_resonance_csvs() {
    let reference: Value = serde_json::from_str(&file("klipper_calibrate_synthetic.json")).unwrap();
    for (name, want) in reference["files"].as_object().unwrap() {
        let r = calibrate(&csv_request(name)).unwrap();
        for (shaper, w) in want["shapers"].as_object().unwrap() {
            let row = r
                .shapers
                .iter()
                .find(|row| row.name.as_str() == shaper)
                .unwrap_or_else(|| panic!("{name}: no {shaper}"));
            let f = row.frequency_hz.unwrap();
            let wf = w["frequency_hz"].as_f64().unwrap();
            assert!((f - wf).abs() <= 0.5, "{name} {shaper}: {f} Hz vs {wf}");
            let wv = w["vibrations_percent"].as_f64().unwrap();
            assert!(
                (row.vibrations_percent - wv).abs() <= 0.5,
                "{name} {shaper}: {} % vs {wv}",
                row.vibrations_percent
            );
            let ws = w["smoothing"].as_f64().unwrap();
            assert!(
                (row.smoothing - ws).abs() <= 0.03 * ws,
                "{name} {shaper}: smoothing {} vs {ws}",
                row.smoothing
            );
            let wa = w["max_accel"].as_f64().unwrap();
            let a = row.max_accel.unwrap();
            assert!((a - wa).abs() <= 0.03 * wa, "{name} {shaper}: {a} vs {wa}");
        }
        assert_eq!(
            r.recommended.name.as_str(),
            want["recommended"]["name"].as_str().unwrap(),
            "{name}"
        );
        let f = want["recommended"]["frequency_hz"].as_f64().unwrap();
        assert!((r.recommended.frequency_hz.unwrap() - f).abs() <= 0.5);
        assert_eq!(
            r.config,
            format!(
                "[input_shaper]\nshaper_type_x = {}\nshaper_freq_x = {f:.1}\n",
                r.recommended.name.as_str()
            )
        );
        let custom = r
            .shapers
            .iter()
            .find(|row| row.name == ShaperName::Custom)
            .expect("a custom row");
        assert!(custom.frequency_hz.is_none());
        assert!(custom.vibrations_percent <= r.recommended.vibrations_percent + 1e-9);
        let gain = custom.max_accel.unwrap() / r.recommended.max_accel.unwrap();
        assert!(gain >= 1.0, "{name}: custom gain {gain}");
        let sum: f64 = custom.impulses.amplitudes.iter().sum();
        assert!((sum - 1.0).abs() < 1e-9);
        assert!(custom.impulses.amplitudes.iter().all(|&a| a > 0.0));
        assert!(custom.impulses.times.windows(2).all(|w| w[1] > w[0]));
        assert!(custom.reprapfirmware.starts_with("M593 P\"custom\" H"));
        println!(
            "{name}: recommended {} {:.1} Hz {:.2} % {:.0} mm/s²; custom {} impulses {:.2} % \
             {:.0} mm/s² ({gain:.3}×)",
            r.recommended.name.as_str(),
            r.recommended.frequency_hz.unwrap(),
            r.recommended.vibrations_percent,
            r.recommended.max_accel.unwrap(),
            custom.impulses.times.len(),
            custom.vibrations_percent,
            custom.max_accel.unwrap()
        );
        // The text prints Klipper's lines.
        let text = r.text();
        let zv = &r.shapers[0];
        assert!(text.contains(&format!(
            "Fitted shaper 'zv' frequency = {:.1} Hz (vibrations = {:.1}%, smoothing ~= {:.3})",
            zv.frequency_hz.unwrap(),
            zv.vibrations_percent,
            zv.smoothing
        )));
        assert!(text.contains("To avoid too much smoothing with 'zv', suggested max_accel <= "));
        assert!(text.contains(&format!(
            "Recommended shaper is {} @ {f:.1} Hz",
            r.recommended.name.as_str()
        )));
    }
}

/// A calibration_data CSV (Klipper's output: shaper columns) is already normalised: the
/// same bins as the normalised resonance CSV give the same answer.
#[test]
fn calibration_data_is_not_normalised_twice() {
    let name = "resonances_x_two_peaks_35_70hz.csv";
    let base = calibrate(&CalibrateRequest {
        custom: Some(false),
        ..csv_request(name)
    })
    .unwrap();
    let p = &base.psd;
    let mut text = String::from("freq,psd_x,psd_y,psd_z,psd_xyz,zv(67.6)\n");
    for k in 0..p.frequency_hz.len() {
        text.push_str(&format!(
            "{},{},{},{},{},0.5\n",
            p.frequency_hz[k],
            p.psd_x.as_ref().unwrap()[k],
            p.psd_y.as_ref().unwrap()[k],
            p.psd_z.as_ref().unwrap()[k],
            p.psd_xyz[k]
        ));
    }
    let again = calibrate(&CalibrateRequest {
        psd_csv: Some(text.clone()),
        custom: Some(false),
        ..CalibrateRequest::default()
    })
    .unwrap();
    assert_eq!(
        again.psd.source,
        cmdshape::calibrate::PsdSource::CalibrationData
    );
    for (a, b) in base.shapers.iter().zip(&again.shapers) {
        assert_eq!(a.frequency_hz, b.frequency_hz);
        assert!((a.vibrations_percent - b.vibrations_percent).abs() < 1e-9);
    }
    // A `shapers:` marker line marks it too.
    let marked = format!(
        "shapers: zv(67.6)\n{}",
        text.replace(",zv(67.6)", "").replace(",0.5\n", "\n")
    );
    let m = calibrate(&CalibrateRequest {
        psd_csv: Some(marked),
        custom: Some(false),
        ..CalibrateRequest::default()
    })
    .unwrap();
    assert_eq!(
        m.psd.source,
        cmdshape::calibrate::PsdSource::CalibrationData
    );
    assert_eq!(m.recommended.frequency_hz, base.recommended.frequency_hz);
}

/// The force-driven acceleration response |H|² of one mode at f0, ζ, plus a floor.
fn one_mode(f0: f64, zeta: f64) -> Psd {
    let frequency_hz: Vec<f64> = (0..256).map(|k| k as f64 * 3200.0 / 4096.0).collect();
    let power = frequency_hz
        .iter()
        .map(|&f| {
            let r = f / f0;
            10.0 + 1e4 * r.powi(4) / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2))
        })
        .collect();
    Psd {
        frequency_hz,
        power,
    }
}

/// On a single mode, ZV's frequency lands on it.
#[test]
fn a_single_mode_draws_zv_onto_it() {
    for f0 in [35.0, 52.0, 80.0] {
        let r = calibrate(&CalibrateRequest {
            psd: Some(one_mode(f0, 0.05)),
            shapers: Some(vec![ClassicShaper::Zv]),
            custom: Some(false),
            ..CalibrateRequest::default()
        })
        .unwrap();
        let f = r.shapers[0].frequency_hz.unwrap();
        assert!((f - f0).abs() <= 1.5, "mode {f0} Hz: zv at {f}");
    }
}

#[test]
fn vibration_ratio_identities() {
    for s in ALL {
        let imp = s.impulses(50.0, 0.1);
        // At zero frequency every shaper passes the step whole.
        assert!((imp.vibration_ratio(1e-9, 0.1) - 1.0).abs() < 1e-6, "{s:?}");
        assert!(imp.times.windows(2).all(|w| w[1] > w[0]));
    }
    // ZV and ZVD null their design frequency at ζ = ζ_s (ZVD with a zero slope there).
    for z in [0.0, 0.05, 0.1, 0.2] {
        for f in [30.0, 47.4, 90.0] {
            let zv = ClassicShaper::Zv.impulses(f, z);
            assert!(zv.vibration_ratio(f, z) < 1e-12, "zv {f} {z}");
            let zvd = ClassicShaper::Zvd.impulses(f, z);
            assert!(zvd.vibration_ratio(f, z) < 1e-12);
            let side = zvd.vibration_ratio(f * 1.001, z);
            assert!(side < 1e-4, "{side}");
        }
    }
    // Undamped MZV nulls f_s and f_s (1 + 1/τ), τ = 1.5: its two placed zeros.
    let mzv = ClassicShaper::Mzv.impulses(40.0, 0.0);
    assert!(mzv.vibration_ratio(40.0, 0.0) < 1e-12);
    assert!(mzv.vibration_ratio(40.0 * (1.0 + 1.0 / 1.5), 0.0) < 1e-12);
    assert!(mzv.vibration_ratio(52.0, 0.0) > 0.01);
}

/// MZV's undamped amplitudes against their least-squares definition: the closed form
/// (1 − 1/√2, √2 − 1, 1 − 1/√2), and no perturbation lowers the squared residual.
#[test]
fn mzv_is_the_least_squares_solution() {
    let a = mzv_undamped();
    let s2 = 2f64.sqrt();
    let want = [1.0 - 1.0 / s2, s2 - 1.0, 1.0 - 1.0 / s2];
    for j in 0..3 {
        assert!((a[j] - want[j]).abs() < 1e-12, "{a:?}");
    }
    let residual = |x: [f64; 3]| {
        let mut r = (x.iter().sum::<f64>() - 1.0).powi(2);
        for i in 0..2 {
            let w = 2.0 * PI * (1.0 + i as f64 / 1.5) * 0.375;
            let c: f64 = (0..3).map(|j| x[j] * (w * j as f64).cos()).sum();
            let s: f64 = (0..3).map(|j| x[j] * (w * j as f64).sin()).sum();
            r += c * c + s * s;
        }
        r
    };
    let r0 = residual(a);
    for j in 0..3 {
        for h in [1e-4, -1e-4] {
            let mut x = a;
            x[j] += h;
            assert!(residual(x) > r0);
        }
    }
}

/// The vibration ratio against a time-domain simulation (RK4) of a damped oscillator
/// x'' + 2ζωx' + ω²x = ω²u driven by the shaped step u: after the last impulse the free
/// decay's amplitude e^{σt}·√(y² + ((y' + σy)/ω_d)²) (y = x − 1, σ = ζω) over the
/// unshaped step's, times e^{−σ T_n}.
#[test]
fn vibration_ratio_matches_a_simulated_oscillator() {
    fn amplitude(imp: &Impulses, f: f64, zeta: f64) -> f64 {
        let w = 2.0 * PI * f;
        let sigma = zeta * w;
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let total: f64 = imp.amplitudes.iter().sum();
        let u = |t: f64| {
            imp.amplitudes
                .iter()
                .zip(&imp.times)
                .filter(|(_, ti)| t >= **ti - 1e-15)
                .map(|(a, _)| a)
                .sum::<f64>()
                / total
        };
        let end = imp.duration() + 0.05;
        let h = 2e-6;
        let (mut x, mut v, mut t) = (0.0, 0.0, 0.0);
        let acc = |x: f64, v: f64, u: f64| w * w * (u - x) - 2.0 * zeta * w * v;
        while t < end - 1e-12 {
            // The input is held over each step (steps land on the impulse times closely).
            let uu = u(t + 0.5 * h);
            let (k1x, k1v) = (v, acc(x, v, uu));
            let (k2x, k2v) = (
                v + 0.5 * h * k1v,
                acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v, uu),
            );
            let (k3x, k3v) = (
                v + 0.5 * h * k2v,
                acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v, uu),
            );
            let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v, uu));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            t += h;
        }
        let y = x - 1.0;
        (sigma * t).exp() * (y * y + ((v + sigma * y) / wd).powi(2)).sqrt()
    }
    let step = Impulses {
        amplitudes: vec![1.0],
        times: vec![0.0],
    };
    for (s, f, z) in [
        (ClassicShaper::Zv, 52.0, 0.075),
        (ClassicShaper::Mzv, 40.0, 0.15),
        (ClassicShaper::Ei, 45.0, 0.1),
        (ClassicShaper::TwoHumpEi, 60.0, 0.05),
    ] {
        let imp = s.impulses(50.0, 0.1);
        let sim = amplitude(&imp, f, z) * (-z * 2.0 * PI * f * imp.duration()).exp()
            / amplitude(&step, f, z);
        let formula = imp.vibration_ratio(f, z);
        assert!(
            (sim - formula).abs() < 2e-3,
            "{s:?} at {f} Hz, ζ {z}: simulated {sim}, formula {formula}"
        );
    }
}

/// Smoothing and max_accel by the direct formula on ZV: t̄ = K t_d/2/(1 + K); s90 from
/// the one impulse after t̄; s180 from both.
#[test]
fn smoothing_by_its_formula() {
    let (f, z) = (40.0, 0.1);
    let imp = ClassicShaper::Zv.impulses(f, z);
    let d = (1.0f64 - z * z).sqrt();
    let k = (-z * PI / d).exp();
    let td = 1.0 / (f * d);
    let mean = k * td / 2.0 / (1.0 + k);
    let (a, scv) = (5000.0, 5.0);
    let later = td / 2.0 - mean;
    let s90 = 2f64.sqrt() * k * (scv + a / 2.0 * later) * later / (1.0 + k);
    let s180 = (a / 2.0 * mean * mean + k * a / 2.0 * later * later) / (1.0 + k);
    assert!((imp.smoothing(a, scv) - s90.max(s180)).abs() < 1e-12);
    let m = imp.max_accel(scv, 0.12).unwrap();
    assert!((imp.smoothing(m, scv) - 0.12).abs() < 1e-6);
    assert!(imp.smoothing(m * 1.001, scv) > 0.12);
    // A huge scv leaves no acceleration within the target.
    assert!(imp.max_accel(100.0, 0.12).is_none());
}

/// A raw record gives the PSD of the printer's calibration (Kaiser β 6, 0.5 s power-of-two
/// segments): a 50 Hz ringing on x draws ZV to it, and the segment is 2048 at 3.2 kHz.
#[test]
fn a_raw_record_is_calibrated() {
    let mut csv = String::from("#time,accel_x,accel_y,accel_z\n");
    let mut state = 0x2545F4914F6CDD1Du64;
    let mut noise = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 0..9600 {
        let t = k as f64 / 3200.0;
        let ring = (2.0 * PI * 50.0 * t).sin() * 800.0 + 400.0 * noise();
        csv.push_str(&format!(
            "{t:.6},{ring:.3},{:.3},{:.3}\n",
            300.0 * noise(),
            9810.0 + 300.0 * noise()
        ));
    }
    let r = calibrate(&CalibrateRequest {
        record: Some(Box::new(IdentifyRequest {
            csv: Some(csv.clone()),
            ..IdentifyRequest::default()
        })),
        shapers: Some(vec![ClassicShaper::Zv, ClassicShaper::Mzv]),
        custom: Some(false),
        ..CalibrateRequest::default()
    })
    .unwrap();
    assert_eq!(r.psd.segment, Some(2048));
    assert!((r.psd.sample_rate.unwrap() - 3200.0).abs() < 1.0);
    assert!(r.psd.psd_x.is_some() && r.psd.psd_z.is_some());
    let zv = r.shapers[0].frequency_hz.unwrap();
    assert!((zv - 50.0).abs() <= 2.0, "{zv}");
    // The record's own Welch settings are refused: the printer's PSD is fixed.
    let e = calibrate(&CalibrateRequest {
        record: Some(Box::new(IdentifyRequest {
            csv: Some(csv),
            welch: WelchOptions {
                window: WelchWindow::Hann,
                segment: Some(512),
                ..WelchOptions::default()
            },
            ..IdentifyRequest::default()
        })),
        ..CalibrateRequest::default()
    })
    .unwrap_err();
    assert_eq!(e.field().as_deref(), Some("record.welch"));
}

#[test]
fn normalisation_is_the_stated_formula() {
    assert!((normalise(45.0, 451.0) - 10.0).abs() < 1e-12);
    let low = normalise(4.9, 5.0);
    assert!((low - (1.0f64 - (10.0f64 / 5.0).powi(2)).exp()).abs() < 1e-12);
}

#[test]
fn bad_input_names_its_field() {
    let ok = || csv_request("resonances_x_single_45hz.csv");
    let field = |r: CalibrateRequest| -> Option<String> {
        let e: CalibrateError = calibrate(&r).unwrap_err();
        let msg = e.to_string();
        assert!(!msg.is_empty());
        e.field()
    };
    assert_eq!(
        field(CalibrateRequest::default()).as_deref(),
        Some("psd_csv")
    );
    assert_eq!(
        field(CalibrateRequest {
            psd: Some(one_mode(40.0, 0.1)),
            ..ok()
        })
        .as_deref(),
        Some("psd_csv")
    );
    for (r, want) in [
        (
            CalibrateRequest {
                damping_ratio: Some(0.5),
                ..ok()
            },
            "damping_ratio",
        ),
        (
            CalibrateRequest {
                damping_ratio: Some(f64::NAN),
                ..ok()
            },
            "damping_ratio",
        ),
        (
            CalibrateRequest {
                scv: Some(-1.0),
                ..ok()
            },
            "scv",
        ),
        (
            CalibrateRequest {
                max_smoothing: Some(0.0),
                ..ok()
            },
            "max_smoothing",
        ),
        (
            CalibrateRequest {
                psd: Some(Psd {
                    frequency_hz: vec![300.0, 400.0],
                    power: vec![1.0, 1.0],
                }),
                ..CalibrateRequest::default()
            },
            "max_frequency_hz",
        ),
        (
            CalibrateRequest {
                max_frequency_hz: Some(5.0),
                ..ok()
            },
            "max_frequency_hz",
        ),
        (
            CalibrateRequest {
                test_damping_ratios: Some(vec![]),
                ..ok()
            },
            "test_damping_ratios",
        ),
        (
            CalibrateRequest {
                test_damping_ratios: Some(vec![0.1, 1.0]),
                ..ok()
            },
            "test_damping_ratios[1]",
        ),
        (
            CalibrateRequest {
                shapers: Some(vec![]),
                ..ok()
            },
            "shapers",
        ),
        (
            CalibrateRequest {
                shapers: Some(vec![ClassicShaper::Zv, ClassicShaper::Zv]),
                ..ok()
            },
            "shapers[1]",
        ),
        (
            CalibrateRequest {
                psd_csv: Some("freq,psd_x\n1,2\n".into()),
                ..CalibrateRequest::default()
            },
            "psd_csv",
        ),
        (
            CalibrateRequest {
                psd_csv: Some("freq,psd_xyz\n1,2\n2,x\n".into()),
                ..CalibrateRequest::default()
            },
            "psd_csv",
        ),
        (
            CalibrateRequest {
                psd: Some(Psd {
                    frequency_hz: vec![1.0, 2.0, 2.0],
                    power: vec![1.0, 1.0, 1.0],
                }),
                ..CalibrateRequest::default()
            },
            "psd.frequency_hz[2]",
        ),
        (
            CalibrateRequest {
                psd: Some(Psd {
                    frequency_hz: vec![1.0, 2.0, 3.0],
                    power: vec![1.0, -1.0, 1.0],
                }),
                ..CalibrateRequest::default()
            },
            "psd.power[1]",
        ),
        (
            CalibrateRequest {
                psd: Some(Psd {
                    frequency_hz: vec![1.0, 2.0, 3.0],
                    power: vec![0.0; 3],
                }),
                ..CalibrateRequest::default()
            },
            "psd.power",
        ),
        (
            CalibrateRequest {
                record: Some(Box::new(IdentifyRequest {
                    csv: Some("#time,accel_x,accel_y,accel_z\n0,1,2,3\n0.001,1,2,3\n".into()),
                    ..IdentifyRequest::default()
                })),
                ..CalibrateRequest::default()
            },
            "record",
        ),
    ] {
        assert_eq!(field(r).as_deref(), Some(want));
    }
}

fn with_move(name: &str, m: PrinterMove) -> CalibrateRequest {
    CalibrateRequest {
        printer_move: Some(m),
        custom: Some(false),
        ..csv_request(name)
    }
}

fn printer_move(distance: f64, max_accel: f64) -> PrinterMove {
    PrinterMove {
        distance,
        max_accel,
        ..PrinterMove::default()
    }
}

/// Remaining vibrations (%) of a sampled acceleration on the fitted spectrum, on the unshaped
/// bang-bang's scale, computed here from docs/calibrate.md's definition: the zero-order-hold
/// residual of the samples over (a/(ω ω_d))(1 + e^{−ζωT_bb/2})², worst whole sum over ζ.
fn sampled_percent(r: &CalibrateResult, t: &[f64], accel: &[f64]) -> f64 {
    let m = r.moves.as_ref().unwrap();
    let (a, t_bb) = (m.max_accel, m.bang_bang_duration);
    let bins: Vec<(f64, f64)> = r
        .psd
        .frequency_hz
        .iter()
        .zip(&r.psd.psd_xyz)
        .filter(|(f, _)| **f > 0.0)
        .map(|(f, p)| (2.0 * PI * f, *p))
        .collect();
    let power: Vec<f64> = bins.iter().map(|b| b.1).collect();
    r.test_damping_ratios
        .iter()
        .map(|&z| {
            let v: Vec<f64> = bins
                .iter()
                .map(|&(w, _)| {
                    let wd = w * (1.0 - z * z).sqrt();
                    let envelope = a / (w * wd) * (1.0 + (-z * w * t_bb / 2.0).exp()).powi(2);
                    move_residual(t, accel, w, z) / envelope
                })
                .collect();
            remaining_vibration(&v, &power)
        })
        .fold(0.0, f64::max)
}

/// Every command's move on the printer's terms: the bang-bang at max_accel over 2√(D/a);
/// each shaper on it lasting its impulses longer, at the same peak, and leaving no more than
/// the shaper's own vibrations (|bang-bang residual| ≤ its envelope, bin by bin); the fitted
/// designs at peak a; each row's figure equal to one computed from its sampled acceleration
/// on a fine grid.
#[test]
fn every_command_is_scored_on_the_same_printer_move() {
    let (d, a) = (50.0, 5000.0);
    let r = calibrate(&with_move(
        "resonances_x_two_peaks_35_70hz.csv",
        printer_move(d, a),
    ))
    .unwrap();
    let m = r.moves.as_ref().unwrap();
    let t_bb = 2.0 * (d / a).sqrt();
    assert_eq!(m.bang_bang_duration, t_bb);
    assert!(m.skipped.is_empty(), "{:?}", m.skipped);
    // The default modes are the spectrum's two peaks.
    assert_eq!(m.modes_hz.len(), 2, "{:?}", m.modes_hz);
    assert!(
        m.modes_hz.iter().any(|f| (f - 35.0).abs() < 1.5),
        "{:?}",
        m.modes_hz
    );
    assert!(
        m.modes_hz.iter().any(|f| (f - 70.0).abs() < 1.5),
        "{:?}",
        m.modes_hz
    );
    assert_eq!(m.rows[0].command, MoveCommand::BangBang);
    assert_eq!(m.rows.len(), 1 + r.shapers.len() + 3);
    let fine = |duration: f64, accel: &dyn Fn(f64) -> f64| -> (Vec<f64>, Vec<f64>) {
        let n = (duration * 200_000.0) as usize;
        let t: Vec<f64> = (0..=n).map(|k| duration * k as f64 / n as f64).collect();
        let x = t.iter().map(|&t| accel(t)).collect();
        (t, x)
    };
    let bang_bang = |t: f64| {
        if (0.0..t_bb / 2.0).contains(&t) {
            a
        } else if (t_bb / 2.0..t_bb).contains(&t) {
            -a
        } else {
            0.0
        }
    };
    for row in &m.rows {
        let at = format!("{:?}", row.command);
        match row.command {
            MoveCommand::BangBang => {
                assert_eq!((row.duration, row.peak_accel), (t_bb, a));
                assert!(row.vibrations_percent <= 100.0 && row.vibrations_percent > 50.0);
                let (t, x) = fine(t_bb, &bang_bang);
                let p = sampled_percent(&r, &t, &x);
                assert!((p - row.vibrations_percent).abs() < 0.3, "{at}: {p}");
            }
            MoveCommand::Shaper(name) => {
                let s = r.shapers.iter().find(|s| s.name == name).unwrap();
                let imp = &s.impulses;
                assert!(
                    (row.duration - (t_bb + imp.duration())).abs() < 1e-12,
                    "{at}"
                );
                assert!(
                    (row.peak_accel - a).abs() < 1e-9 * a,
                    "{at}: {}",
                    row.peak_accel
                );
                assert!(
                    row.vibrations_percent <= s.vibrations_percent + 1e-9,
                    "{at}: {} over the shaper's {}",
                    row.vibrations_percent,
                    s.vibrations_percent
                );
                let sum: f64 = imp.amplitudes.iter().sum();
                let shaped = |t: f64| {
                    imp.times
                        .iter()
                        .zip(&imp.amplitudes)
                        .map(|(ti, ai)| ai / sum * bang_bang(t - ti))
                        .sum()
                };
                let (t, x) = fine(row.duration, &shaped);
                let p = sampled_percent(&r, &t, &x);
                assert!((p - row.vibrations_percent).abs() < 0.3, "{at}: {p}");
            }
            MoveCommand::Fitted(method) => {
                assert!((row.peak_accel / a - 1.0).abs() < 1e-5, "{at}");
                assert!(row.duration > t_bb, "{at}: {}", row.duration);
                // The same design, sampled five times finer.
                let req = DesignRequest {
                    method,
                    rho: row.rho.unwrap(),
                    move_time: row.duration,
                    modes: Modes::Shared(m.modes_hz.iter().map(|f| 2.0 * PI * f).collect()),
                    displacement: vec![d],
                    gear_ratio: 1.0,
                    sample_rate: 20_000.0,
                    ..DesignRequest::benchmark(Basis::RampedSinusoid, method)
                };
                let traj = motor_trajectory(&req).unwrap();
                let peak = traj.acceleration[0]
                    .iter()
                    .fold(0.0_f64, |p, x| p.max(x.abs()));
                assert!((peak / a - 1.0).abs() < 1e-3, "{at}: {peak}");
                let p = sampled_percent(&r, &traj.t, &traj.acceleration[0]);
                assert!(
                    (p - row.vibrations_percent).abs() < 0.05 * row.vibrations_percent + 0.1,
                    "{at}: {p} against {}",
                    row.vibrations_percent
                );
            }
        }
    }
    // With the modes given, the fitted designs remove both: less than the bang-bang leaves.
    let l1 = |r: &CalibrateResult| {
        r.moves
            .as_ref()
            .unwrap()
            .rows
            .iter()
            .find(|x| x.command == MoveCommand::Fitted(Method::L1))
            .unwrap()
            .vibrations_percent
    };
    assert!(l1(&r) < 0.1 * m.rows[0].vibrations_percent, "{}", l1(&r));
}

#[test]
fn a_bad_move_names_its_field() {
    let name = "resonances_x_single_45hz.csv";
    let field = |m: PrinterMove| calibrate(&with_move(name, m)).unwrap_err().field();
    for (m, want) in [
        (printer_move(0.0, 5000.0), "move.distance"),
        (printer_move(f64::NAN, 5000.0), "move.distance"),
        (printer_move(50.0, 0.5), "move.max_accel"),
        (printer_move(50.0, 1e6), "move.max_accel"),
        (
            PrinterMove {
                rho: Some(-1.0),
                ..printer_move(50.0, 5000.0)
            },
            "move.rho",
        ),
        (
            PrinterMove {
                methods: Some(vec![Method::L1, Method::Zv]),
                ..printer_move(50.0, 5000.0)
            },
            "move.methods[1]",
        ),
        (
            PrinterMove {
                methods: Some(vec![Method::L1, Method::L1]),
                ..printer_move(50.0, 5000.0)
            },
            "move.methods[1]",
        ),
        (
            PrinterMove {
                methods: Some(vec![]),
                ..printer_move(50.0, 5000.0)
            },
            "move.methods",
        ),
        (
            PrinterMove {
                modes_hz: Some(vec![40.0, 250.0]),
                ..printer_move(50.0, 5000.0)
            },
            "move.modes_hz[1]",
        ),
        (
            PrinterMove {
                modes_hz: Some(vec![0.0]),
                ..printer_move(50.0, 5000.0)
            },
            "move.modes_hz[0]",
        ),
    ] {
        assert_eq!(field(m.clone()).as_deref(), Some(want), "{m:?}");
    }
    // A move the fitted designs cannot make in range is skipped with its reason, never an
    // error of the whole calibration: at ρ = 1e6 against a 1 Hz mode, a 50 mm move's fits
    // move backwards (Σ B* < 0).
    let r = calibrate(&with_move(
        name,
        PrinterMove {
            rho: Some(1e6),
            modes_hz: Some(vec![1.0]),
            ..printer_move(50.0, 5000.0)
        },
    ))
    .unwrap();
    let m = r.moves.unwrap();
    assert!(
        m.skipped
            .iter()
            .any(|s| s.method == Method::L1 && !s.reason.is_empty()),
        "{:?}",
        m.skipped
    );
}
