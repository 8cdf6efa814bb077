//! Identification, the modal plant and scoring (docs/method.md §7) on records the tests make:
//! damped modes with white noise at 20 dB SNR and Klipper-like jittered timestamps, a
//! randomly driven plant for the half-power damping, cmdshape's own robot simulation, and
//! the analytic residual of an undamped mode.

mod decay;
mod merge;
mod peaks;
mod pencil;
mod psd;
mod record;

use std::f64::consts::PI;

use cmdshape::identify::{
    DampingMethod, DecayVerdict, FreeDecayMode, FreeDecayOptions, IdentifyError, IdentifyRequest,
    PeakOptions, Psd, ScoreRequest, StartClock, WelchOptions, identify, parse_klipper_psd,
    remaining_vibration, score, shaper_vibration_ratio,
};
use cmdshape::limits::Valid;
use cmdshape::modal::{
    ModalPlant, ModalSimulationParams, ModalSimulationRequest, PlantKind, discretise, respond,
    simulate_modal,
};
use cmdshape::robot::{
    ControllerParams, RobotParams, SimulationParams, SimulationRequest, end_effector_acceleration,
    link_modes, simulate,
};
use cmdshape::shaping::{Basis, DesignRequest, Method, Modes, sampled_transform, shaper};

/// xorshift64* and Box–Muller: reproducible Gaussian noise without a dependency.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn gauss(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// Klipper-like timestamps: nominal rate `fs`, each time off by up to ±20 % of a step.
fn jittered_times(fs: f64, n: usize, noise: &mut Noise) -> Vec<f64> {
    (0..n)
        .map(|k| (k as f64 + 0.4 * (noise.uniform() - 0.5)) / fs)
        .collect()
}

/// Add white noise at `snr_db` below the signal's mean square.
fn add_noise(y: &mut [f64], snr_db: f64, noise: &mut Noise) {
    let power = y.iter().map(|v| v * v).sum::<f64>() / y.len() as f64;
    let sigma = (power / 10f64.powf(snr_db / 10.0)).sqrt();
    for v in y {
        *v += sigma * noise.gauss();
    }
}

/// (Hz, ζ, amplitude, phase) of damped modes: their free decay at times `t`.
fn free_decay(modes: &[(f64, f64, f64, f64)], t: &[f64]) -> Vec<f64> {
    t.iter()
        .map(|&s| {
            modes
                .iter()
                .map(|&(f, z, a, p)| {
                    let w = 2.0 * PI * f;
                    a * (-z * w * s).exp() * (w * (1.0 - z * z).sqrt() * s + p).cos()
                })
                .sum()
        })
        .collect()
}

fn assert_modes(found: &[(f64, f64)], expected: &[(f64, f64)], what: &str) {
    for &(f, z) in expected {
        let best = found
            .iter()
            .min_by(|a, b| (a.0 - f).abs().total_cmp(&(b.0 - f).abs()))
            .unwrap_or_else(|| panic!("{what}: no mode found near {f} Hz in {found:?}"));
        let df = (best.0 - f).abs() / f;
        let dz = (best.1 - z).abs() / z;
        assert!(
            df < 0.005,
            "{what}: {f} Hz found at {} Hz ({:.3} %)",
            best.0,
            df * 100.0
        );
        assert!(
            dz < 0.2,
            "{what}: ζ {z} at {f} Hz found as {} ({:.1} %)",
            best.1,
            dz * 100.0
        );
    }
}

/// A tap test: three modes, ζ from 0.005 to 0.1, 20 dB SNR, jittered timestamps at
/// 3.2 kHz (Klipper's ADXL345 rate). The free-decay fit gives every frequency within
/// 0.5 % and every damping ratio within 20 %, through the CSV path Klipper users take.
#[test]
fn free_decay_of_three_modes_with_noise_and_jitter() {
    let cases: [&[(f64, f64, f64, f64)]; 3] = [
        &[
            (14.0, 0.005, 1.0, 0.3),
            (37.0, 0.02, 0.8, 1.1),
            (71.0, 0.1, 1.5, -0.5),
        ],
        &[(22.0, 0.1, 1.0, 0.0), (48.0, 0.01, 0.5, 2.0)],
        &[
            (9.5, 0.05, 1.0, 0.7),
            (27.0, 0.005, 0.4, 0.2),
            (61.0, 0.03, 0.7, 1.3),
        ],
    ];
    let mut noise = Noise(0x9E3779B97F4A7C15);
    for (c, modes) in cases.iter().enumerate() {
        let fs = 3200.0;
        let t = jittered_times(fs, 8000, &mut noise);
        let mut y = free_decay(modes, &t);
        add_noise(&mut y, 20.0, &mut noise);
        // Klipper's raw CSV: mm/s², a stats line, the `#time` header, three axes.
        let mut csv = String::from("##rate=3200\n#time,accel_x,accel_y,accel_z\n");
        for (ti, yi) in t.iter().zip(&y) {
            csv.push_str(&format!("{ti:.7},{:.4},0.0,9810.0\n", yi * 1000.0));
        }
        let req = IdentifyRequest {
            csv: Some(csv),
            columns: Some(vec!["accel_x".into()]),
            free_decay: Some(FreeDecayOptions {
                start: None,
                ..FreeDecayOptions::default()
            }),
            ..IdentifyRequest::default()
        };
        let r = identify(&req).unwrap();
        assert!(
            r.sampling.resampled,
            "jittered timestamps must be resampled"
        );
        assert!((r.sampling.sample_rate - fs).abs() / fs < 1e-4);
        let ch = &r.channels[0];
        assert!(
            ch.modes
                .iter()
                .all(|m| m.damping_method == DampingMethod::FreeDecay)
        );
        let found: Vec<(f64, f64)> = ch
            .modes
            .iter()
            .map(|m| (m.frequency_hz, m.damping_ratio))
            .collect();
        let expected: Vec<(f64, f64)> = modes.iter().map(|m| (m.0, m.1)).collect();
        assert_modes(&found, &expected, &format!("case {c}"));
        // The top-level lists are the same modes in rad/s, ascending, ready for a design.
        assert_eq!(r.modes.len(), r.damping.len());
        assert!(r.modes.windows(2).all(|w| w[0] < w[1]));
        for &(f, _, _, _) in modes.iter() {
            assert!(
                r.modes
                    .iter()
                    .any(|w| (w / (2.0 * PI) - f).abs() / f < 0.005)
            );
        }
    }
}

/// Two modes driven by white forces that do not correlate (the stationary response a
/// resonance test's sweep stands for), seen in displacement where the half-power relations
/// hold, measured with 20 dB SNR: the PSD peaks give the frequencies within 0.5 % and the
/// half-power bandwidth the damping within 20 %, when the segment resolves the peak.
#[test]
fn psd_peaks_and_half_power_damping_of_a_driven_plant() {
    let fs = 1000.0;
    let modes = [(31.0, 0.05), (83.0, 0.1)];
    let n = 120_000;
    let mut noise = Noise(0xD1B54A32D192ED03);
    let t: Vec<f64> = (0..n).map(|k| k as f64 / fs).collect();
    let mut y = vec![0.0; n];
    for &(f, z) in &modes {
        let w = 2.0 * PI * f;
        // Scaled by ω² so both modes peak alike.
        let (phi, gamma) = discretise(w, z, w * w, 1.0 / fs);
        let mut s = nalgebra::Vector2::zeros();
        for v in y.iter_mut() {
            s = phi * s + gamma * noise.gauss();
            *v += s[0];
        }
    }
    add_noise(&mut y, 20.0, &mut noise);
    let req = IdentifyRequest {
        t: Some(t),
        a: Some(vec![y]),
        welch: WelchOptions {
            segment: Some(2048),
            ..WelchOptions::default()
        },
        peaks: PeakOptions {
            min_frequency_hz: Some(5.0),
            threshold: Some(0.02),
            ..PeakOptions::default()
        },
        ..IdentifyRequest::default()
    };
    let r = identify(&req).unwrap();
    assert!(!r.sampling.resampled);
    let ch = &r.channels[0];
    let resolved: Vec<(f64, f64)> = ch
        .modes
        .iter()
        .filter(|m| m.damping_method == DampingMethod::HalfPower)
        .map(|m| (m.frequency_hz, m.damping_ratio))
        .collect();
    assert_modes(&resolved, &modes, "driven plant");
    // A stationary response is no free decay: the default search leaves it to the PSD.
    assert_eq!(ch.free_decay.verdict, DecayVerdict::NotDetected);
    // Parseval: the PSD integrates to the record's variance.
    let df = ch.psd.frequency_hz[1];
    let total: f64 = ch.psd.power.iter().sum::<f64>() * df;
    let y = &req.a.as_ref().unwrap()[0];
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / y.len() as f64;
    assert!((total - var).abs() / var < 0.05, "{total} vs {var}");
}

/// cmdshape's own robot after a bang-bang move (ideal sensors): the end point's
/// acceleration components ring at the end configuration's first link mode (within 2 % of
/// `link_modes` at θ2 = 1.2) and carry a weaker peak at twice it (the kinematics square the
/// link velocities), flagged as a possible harmonic; friction has damped the second mode.
#[test]
fn robot_ringing_after_a_bang_bang_is_its_first_link_mode() {
    let design = DesignRequest::benchmark(Basis::RampedSinusoid, Method::BangBang);
    let robot = RobotParams::default();
    let controller = ControllerParams::ideal();
    let req = SimulationRequest {
        design: Some(design),
        robot: robot.clone(),
        controller: controller.clone(),
        simulation: SimulationParams {
            duration: Some(8.0),
            decimation: 1,
            ..SimulationParams::default()
        },
        ..SimulationRequest::default()
    };
    let result = simulate(&req).unwrap();
    let s = &result.series;
    let dt = s.t[1] - s.t[0];
    let n = s.t.len();
    let mut ax = Vec::with_capacity(n);
    let mut ay = Vec::with_capacity(n);
    for k in 0..n {
        let (lo, hi) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let v =
            [0, 1].map(|j| (s.link_angle[j][hi] - s.link_angle[j][lo]) / ((hi - lo) as f64 * dt));
        let theta = [s.link_angle[0][k], s.link_angle[1][k]];
        let acc = [s.link_acceleration[0][k], s.link_acceleration[1][k]];
        let p = end_effector_acceleration(robot.link_length, theta, v, acc);
        ax.push(p[0]);
        ay.push(p[1]);
    }
    let id = IdentifyRequest {
        t: Some(s.t.clone()),
        a: Some(vec![ax, ay]),
        names: Some(vec!["x".into(), "y".into()]),
        peaks: PeakOptions {
            max_frequency_hz: Some(10.0),
            ..PeakOptions::default()
        },
        free_decay: Some(FreeDecayOptions {
            start: Some(result.command_end + 0.05),
            ..FreeDecayOptions::default()
        }),
        ..IdentifyRequest::default()
    };
    let r = identify(&id).unwrap();
    let expected = link_modes(&robot, &controller, 1.2).unwrap();
    for ch in &r.channels {
        let strongest = ch.modes.iter().find(|m| m.harmonic_of.is_none()).unwrap();
        let rel = (strongest.omega - expected.undamped[0]).abs() / expected.undamped[0];
        assert!(
            rel < 0.02,
            "channel {}: strongest {} rad/s vs first link mode {} rad/s; modes {:?}",
            ch.name,
            strongest.omega,
            expected.undamped[0],
            ch.modes
        );
        let double = ch
            .modes
            .iter()
            .find(|m| (m.omega - 2.0 * strongest.omega).abs() < 0.02 * 2.0 * strongest.omega);
        if let Some(d) = double {
            assert_eq!(d.harmonic_of, Some(strongest.frequency_hz));
        }
    }
    assert!(
        r.channels
            .iter()
            .any(|ch| ch.modes.iter().any(|m| m.harmonic_of.is_some())),
        "a peak at twice the first mode: {:?}",
        r.channels.iter().map(|c| &c.modes).collect::<Vec<_>>()
    );
    // The harmonic is not offered as a mode to design for.
    assert!(
        r.modes
            .iter()
            .all(|w| (w - 2.0 * expected.undamped[0]).abs() > 0.04 * w)
    );
}

/// The robot's own ringing as a printer owner would record it (issue 22.3): Klipper's raw
/// CSV of 4 s after a bang-bang, every realism effect on, 200 Hz, z a constant 9810 mm/s².
/// With the defaults x finds the first link mode, z none, and no mode of the stick–slip
/// chatter enters the merged modes; a channel that gives none says why in the notes.
#[test]
fn a_klipper_record_of_the_robot_ringing_finds_its_first_mode() {
    let design = DesignRequest::benchmark(Basis::RampedSinusoid, Method::BangBang);
    let robot = RobotParams::default();
    let req = SimulationRequest {
        design: Some(design),
        robot: robot.clone(),
        simulation: SimulationParams {
            duration: Some(6.0),
            decimation: 10,
            ..SimulationParams::default()
        },
        ..SimulationRequest::default()
    };
    let result = simulate(&req).unwrap();
    let s = &result.series;
    let mut csv = String::from("#time,accel_x,accel_y,accel_z\n");
    for (k, &t) in s.t.iter().enumerate() {
        if t + 1e-9 < result.command_end {
            continue;
        }
        let [x, y] = [0, 1].map(|j| s.link_acceleration[j][k] * 1e3 * robot.link_length[j]);
        csv.push_str(&format!(
            "{:.6},{x:.4},{y:.4},9810.0\n",
            t - result.command_end
        ));
    }
    let r = identify(&IdentifyRequest {
        csv: Some(csv),
        ..IdentifyRequest::default()
    })
    .unwrap();
    let first = link_modes(&robot, &ControllerParams::default(), 1.2)
        .unwrap()
        .undamped[0];
    let x = &r.channels[0];
    let found = x.modes.first().expect("a mode on x");
    assert!(
        (found.omega / first - 1.0).abs() < 0.02,
        "{} against {first}",
        found.omega
    );
    assert!(r.channels[2].modes.is_empty(), "{:?}", r.channels[2].modes);
    assert!(
        r.modes.iter().all(|w| *w < 2.0 * PI * 10.0),
        "{:?}",
        r.modes
    );
    for ch in r.channels.iter().filter(|c| c.modes.is_empty()) {
        assert!(
            r.notes.iter().any(|n| n.starts_with(&ch.name)),
            "{}: {:?}",
            ch.name,
            r.notes
        );
    }
}

/// Bad records are refused with the field or CSV line and column at fault.
#[test]
fn bad_records_name_the_field_or_line() {
    let csv = |body: &str| IdentifyRequest {
        csv: Some(body.to_string()),
        ..IdentifyRequest::default()
    };
    let field = |r: IdentifyRequest| identify(&r).unwrap_err();
    // No time column.
    let e = field(csv("a,b\n1,2\n2,3\n"));
    assert!(matches!(e, IdentifyError::Csv { line: 1, .. }), "{e}");
    // A NaN on line 3.
    let e = field(csv("t,a\n0,1\n0.1,NaN\n"));
    assert!(
        matches!(e, IdentifyError::Csv { line: 3, ref column, .. } if column == "a"),
        "{e}"
    );
    // Fewer samples than one Welch segment.
    let short: String = (0..40)
        .map(|k| format!("{},{}\n", k as f64 * 0.01, k % 3))
        .collect();
    let mut r = csv(&format!("t,a\n{short}"));
    r.welch.segment = Some(64);
    let e = field(r);
    assert_eq!(e.field().as_deref(), Some("welch.segment"));
    // A band above Nyquist.
    let long: String = (0..400)
        .map(|k| format!("{},{}\n", k as f64 * 0.01, k % 3))
        .collect();
    let mut r = csv(&format!("t,a\n{long}"));
    r.peaks.max_frequency_hz = Some(80.0);
    let e = field(r);
    assert_eq!(e.field().as_deref(), Some("peaks.max_frequency_hz"));
    assert!(e.to_string().contains("Nyquist"), "{e}");
    // JSON: decreasing time, named by index.
    let r = IdentifyRequest {
        t: Some(vec![0.0, 0.2, 0.1]),
        a: Some(vec![vec![0.0, 1.0, 2.0]]),
        ..IdentifyRequest::default()
    };
    assert_eq!(field(r).field().as_deref(), Some("t[2]"));
}

/// One undamped mode on the modal plant: after the command its relative displacement is
/// a sinusoid of amplitude |A(ω)|/ω (docs/method.md §5), so the absolute acceleration's
/// peak-to-peak is 2ω|A(ω)|, A the transform of the zero-order-held command.
/// A modal simulation without `simulation.duration` runs to the command's end + 4 s.
#[test]
fn a_modal_simulation_without_a_duration_runs_four_seconds_past_the_move() {
    for move_time in [2.0, 7.0] {
        let req = ModalSimulationRequest {
            design: Some(DesignRequest {
                move_time,
                ..DesignRequest::benchmark(Basis::RampedSinusoid, Method::BangBang)
            }),
            trajectory: None,
            plant: ModalPlant {
                kind: PlantKind::Modal,
                modes: vec![20.0],
                damping: vec![0.05],
                gains: None,
            },
            simulation: ModalSimulationParams::default(),
            output: Default::default(),
        };
        let r = simulate_modal(Valid::new(&req).unwrap()).unwrap();
        assert!(
            (r.command_end - move_time).abs() < 1e-12,
            "{}",
            r.command_end
        );
        assert!(
            (r.duration - (move_time + 4.0)).abs() < 1e-9,
            "{}",
            r.duration
        );
    }
}

#[test]
fn undamped_mode_residual_is_the_analytic_transform() {
    for (w, method) in [
        (7.3, Method::BangBang),
        (11.0, Method::L1),
        (15.3, Method::Zv),
    ] {
        let design = DesignRequest {
            modes: Modes::Shared(vec![3.79, 15.3]),
            ..DesignRequest::benchmark(Basis::RampedSinusoid, method)
        };
        let req = ModalSimulationRequest {
            design: Some(design.clone()),
            trajectory: None,
            plant: ModalPlant {
                kind: PlantKind::Modal,
                modes: vec![w],
                damping: vec![0.0],
                gains: None,
            },
            simulation: ModalSimulationParams {
                decimation: 1,
                ..ModalSimulationParams::default()
            },
            output: Default::default(),
        };
        let r = simulate_modal(Valid::new(&req).unwrap()).unwrap();
        let traj = cmdshape::shaping::motor_trajectory(&design).unwrap();
        let h = traj.t[1] - traj.t[0];
        let a: Vec<f64> = traj.acceleration[0]
            .iter()
            .map(|v| v / design.gear_ratio)
            .collect();
        // ZOH transform: Σ a_k ∫_{t_k}^{t_{k+1}} e^{−iωt} dt.
        let mut transform = nalgebra::Complex::new(0.0, 0.0);
        for (k, ak) in a.iter().enumerate().take(a.len() - 1) {
            let hk = traj.t[k + 1] - traj.t[k];
            let i = nalgebra::Complex::i();
            transform += ak * (-i * w * traj.t[k]).exp() * ((-i * w * hk).exp() - 1.0) / (-i * w);
        }
        let expected = 2.0 * w * transform.norm();
        let got = r.metrics.residual_vibration;
        // Sampling the sinusoid at 2 kHz loses at most 1 − cos(ωh/2) of its peak-to-peak.
        let tol = expected * (1.0 - (w * h / 2.0).cos()) + 1e-9 * expected;
        assert!(
            (got - expected).abs() <= tol + 1e-12,
            "{method:?} ω={w}: {got} vs {expected}"
        );
        // The continuous transform of the linear interpolant agrees to the sampling order.
        // Next to the unshaped move's residual, a small residual is where the half-sample
        // delay of the hold shows.
        let smooth = 2.0 * w * sampled_transform(&traj.t, &a, w).norm();
        let scale = r.metrics.bang_bang_residual_vibration;
        assert!(
            (got - smooth).abs() < 2e-3 * scale,
            "{got} vs {smooth} (bang-bang {scale})"
        );
    }
}

/// Modes superpose: the response to a plant of two modes is the sum of the responses to
/// each, sample for sample; and the exact update agrees with the closed-form impulse
/// response of a damped mode.
#[test]
fn modal_responses_superpose_and_match_closed_form() {
    let h = 5e-4;
    let t: Vec<f64> = (0..4001).map(|k| k as f64 * h).collect();
    let a: Vec<f64> = t
        .iter()
        .map(|&s| (3.0 * s).sin() + if s < 1.0 { 1.0 } else { -0.5 })
        .collect();
    let m1 = (20.0, 0.02, 1.5);
    let m2 = (55.0, 0.1, -0.7);
    let (_, _, y12) = respond(&[m1, m2], &t, &a, h, 3.0);
    let (_, _, y1) = respond(&[m1], &t, &a, h, 3.0);
    let (_, _, y2) = respond(&[m2], &t, &a, h, 3.0);
    for k in 0..y12.len() {
        assert!((y12[k] - y1[k] - y2[k]).abs() < 1e-12 * (1.0 + y12[k].abs()));
    }
    // One step of a unit input from rest: x(h) = −g (1 − e^{−ζωh}(cos ω_d h + ζω/ω_d sin ω_d h))/ω².
    let (w, z, g) = m1;
    let (_, gamma) = discretise(w, z, g, h);
    let wd = w * (1.0 - z * z).sqrt();
    let x =
        -g * (1.0 - (-z * w * h).exp() * ((wd * h).cos() + z * w / wd * (wd * h).sin())) / (w * w);
    assert!((gamma[0] - x).abs() < 1e-15 + 1e-10 * x.abs());
}

/// A mode above the command's Nyquist frequency, a count mismatch and a bad damping are
/// refused with their fields, by the checks that make a `Valid` request (before any
/// design is solved).
#[test]
fn modal_plant_checks_name_the_field() {
    let base = ModalSimulationRequest {
        design: Some(DesignRequest::benchmark(
            Basis::RampedSinusoid,
            Method::BangBang,
        )),
        trajectory: None,
        plant: ModalPlant {
            kind: PlantKind::Modal,
            modes: vec![10.0, 8000.0],
            damping: vec![0.01, 0.01],
            gains: None,
        },
        simulation: ModalSimulationParams::default(),
        output: Default::default(),
    };
    let e = Valid::new(&base).unwrap_err();
    assert_eq!(e.field().as_deref(), Some("plant.modes[1]"));
    assert!(e.to_string().contains("Nyquist"));
    let mut r = base.clone();
    r.plant.modes = vec![10.0];
    assert_eq!(
        Valid::new(&r).unwrap_err().field().as_deref(),
        Some("plant.damping")
    );
    r.plant.damping = vec![1.5];
    assert_eq!(
        Valid::new(&r).unwrap_err().field().as_deref(),
        Some("plant.damping[0]")
    );
}

/// Klipper's `_estimate_shaper`, written out as Klipper has it (unnormalised amplitudes,
/// divided by their sum), agrees with cmdshape's impulse trains' ratio for every classic
/// shaper; ZV, ZVD, MZV and EI vanish at their design frequency for their design damping,
/// and the hump shapers stay within their tolerance around it.
#[test]
fn classic_shaper_ratios_match_klippers_formula() {
    let klipper = |a: &[f64], t: &[f64], f: f64, z: f64| {
        let inv_d = 1.0 / a.iter().sum::<f64>();
        let w = 2.0 * PI * f;
        let wd = w * (1.0 - z * z).sqrt();
        let tn = t[t.len() - 1];
        let (mut s, mut c) = (0.0, 0.0);
        for (ai, ti) in a.iter().zip(t) {
            let wgt = ai * (-z * w * (tn - ti)).exp();
            s += wgt * (wd * ti).sin();
            c += wgt * (wd * ti).cos();
        }
        (s * s + c * c).sqrt() * inv_d
    };
    let (f0, z0) = (40.0, 0.1);
    let w0 = 2.0 * PI * f0;
    for method in [
        Method::Zv,
        Method::Mzv,
        Method::Zvd,
        Method::Ei,
        Method::TwoHumpEi,
        Method::ThreeHumpEi,
    ] {
        let train = shaper(method.shaper().unwrap(), w0, z0, 0.05);
        let sum: f64 = train.iter().map(|x| x.1).sum();
        assert!((sum - 1.0).abs() < 1e-12);
        let a: Vec<f64> = train.iter().map(|x| x.1).collect();
        let t: Vec<f64> = train.iter().map(|x| x.0).collect();
        for f in [10.0, 33.0, 40.0, 51.0, 90.0] {
            for z in [0.075, 0.1, 0.15] {
                let ours = shaper_vibration_ratio(&train, 2.0 * PI * f, z);
                assert!((ours - klipper(&a, &t, f, z)).abs() < 1e-12);
            }
        }
        let at_design = shaper_vibration_ratio(&train, w0, z0);
        match method {
            Method::Zv | Method::Zvd | Method::Mzv => {
                assert!(at_design < 1e-9, "{method:?} {at_design}")
            }
            // EI by Singhose's damped fit; the hump shapers by the undamped closed forms
            // with K per impulse, which hold their tolerance only approximately when damped.
            Method::Ei => assert!(at_design < 0.06, "{method:?} {at_design}"),
            _ => assert!(at_design < 0.1, "{method:?} {at_design}"),
        }
    }
    // Undamped, the hump shapers' humps are exactly the tolerance V = 0.05.
    for method in [Method::TwoHumpEi, Method::ThreeHumpEi] {
        let train = shaper(method.shaper().unwrap(), w0, 0.0, 0.05);
        let peak = (700..1300)
            .map(|k| shaper_vibration_ratio(&train, w0 * k as f64 / 1000.0, 0.0))
            .fold(0.0, f64::max);
        assert!((peak - 0.05).abs() < 1e-3, "{method:?}: hump {peak}");
    }
}

/// Remaining vibration by Klipper's rule: a flat response of 1 leaves 100 %, 0 leaves 0,
/// and bins under max P / 20 do not count.
#[test]
fn remaining_vibration_follows_klippers_threshold() {
    let p = [0.0, 1.0, 10.0, 0.4, 2.0];
    assert!((remaining_vibration(&[1.0; 5], &p) - 100.0).abs() < 1e-12);
    assert_eq!(remaining_vibration(&[0.0; 5], &p), 0.0);
    // Threshold 0.5: Σ max(P − 0.5, 0) = 0.5 + 9.5 + 1.5 = 11.5; with V = 0.5 everywhere,
    // Σ max(0.5 P − 0.5, 0) = 0 + 4.5 + 0.5 = 5.
    assert!((remaining_vibration(&[0.5; 5], &p) - 100.0 * 5.0 / 11.5).abs() < 1e-12);
}

/// Only ratios of power count: the remaining vibration of any PSD scaled by any factor is
/// the same, up to the largest power a request may hold (f64::MAX in every bin summed to
/// infinity, and `POST /api/score` answered a 500 `non_finite_result`).
#[test]
fn remaining_vibration_is_the_same_in_any_units() {
    let p = [0.0, 1.0, 10.0, 0.4, 2.0];
    let v = [0.9, 0.5, 0.3, 0.7, 0.05];
    let at_one = remaining_vibration(&v, &p);
    for scale in [1e-300, 1e-3, 7.0, 1e300, f64::MAX / 10.0] {
        let scaled: Vec<f64> = p.iter().map(|x| x * scale).collect();
        let r = remaining_vibration(&v, &scaled);
        assert!(
            (r - at_one).abs() < 1e-12 * at_one,
            "× {scale:e}: {r} against {at_one}"
        );
    }
    let flat = remaining_vibration(&v, &[f64::MAX; 5]);
    assert!(
        (flat - remaining_vibration(&v, &[1.0; 5])).abs() < 1e-12,
        "{flat}"
    );
}

fn peaky_psd(f0: f64, zeta: f64) -> Psd {
    let frequency_hz: Vec<f64> = (0..=1000).map(|k| k as f64 * 0.2).collect();
    let power = frequency_hz
        .iter()
        .map(|&f| {
            let r = f / f0;
            1e-3 + 1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2))
        })
        .collect();
    Psd {
        frequency_hz,
        power,
    }
}

/// Scoring on a PSD with one resonance: the unshaped bang-bang scores at most 100 %,
/// shapers designed for the resonance remove most of it, every row carries its duration
/// and peak acceleration, and the recommendation obeys the caps.
#[test]
fn scoring_ranks_commands_and_obeys_caps() {
    let f0 = 6.0;
    let design = DesignRequest {
        modes: Modes::Shared(vec![2.0 * PI * f0]),
        damping: 0.05,
        displacement: vec![1.0],
        gear_ratio: 1.0,
        ..DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1)
    };
    let req = ScoreRequest {
        psd: Some(peaky_psd(f0, 0.05)),
        identify: None,
        psd_csv: None,
        psd_column: None,
        design,
        use_identified_modes: None,
        methods: None,
        damping_ratios: None,
        max_peak_acceleration: None,
        max_duration: None,
    };
    let r = score(&req).unwrap();
    let row = |m: Method| r.rows.iter().find(|x| x.method == m).unwrap();
    let bb = row(Method::BangBang);
    assert!(bb.remaining_vibration_percent <= 100.0 && bb.remaining_vibration_percent > 10.0);
    assert!(
        (bb.peak_acceleration - 4.0 / 4.0).abs() < 1e-9,
        "a₀ = 4D/T² = 1"
    );
    for m in [Method::Zv, Method::Zvd, Method::Ei, Method::Mzv] {
        let x = row(m);
        assert!(
            x.remaining_vibration_percent < 0.5 * bb.remaining_vibration_percent,
            "{x:?}"
        );
        assert!(x.shaper_vibration_percent.is_some());
        assert!(x.peak_acceleration > bb.peak_acceleration);
    }
    assert!(r.recommended.is_some());
    let best = r
        .rows
        .iter()
        .map(|x| x.remaining_vibration_percent)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(
        r.recommended.as_ref().unwrap().remaining_vibration_percent,
        best
    );
    // A cap at the bang-bang's peak acceleration leaves only it (and gentler commands).
    let capped = score(&ScoreRequest {
        max_peak_acceleration: Some(1.0 + 1e-9),
        ..req.clone()
    })
    .unwrap();
    let rec = capped.recommended.unwrap();
    assert!(rec.peak_acceleration <= 1.0 + 1e-9);
    assert!(
        capped
            .rows
            .iter()
            .filter(|x| !x.within_caps)
            .all(|x| x.peak_acceleration > 1.0)
    );
}

/// Klipper's PSD CSV is read by header name, `#` lines skipped; its own shaper columns are
/// scored from their responses, and a bad cell names its line and column.
#[test]
fn klipper_psd_csv_is_parsed_by_header_name() {
    let mut text = String::from(
        "# from calibrate_shaper.py\nfreq,psd_x,psd_y,psd_z,psd_xyz,mzv(6.0),zv(6.2)\n",
    );
    let psd = peaky_psd(6.0, 0.05);
    for (f, p) in psd.frequency_hz.iter().zip(&psd.power) {
        text.push_str(&format!("{f:.1},{:.3e},0,0,{:.3e},0.100,1.000\n", p, p));
    }
    let k = parse_klipper_psd(&text).unwrap();
    assert_eq!(k.shapers.len(), 2);
    assert_eq!((k.shapers[0].0.as_str(), k.shapers[0].1), ("mzv", 6.0));
    assert_eq!(
        k.columns.iter().map(|c| c.0.as_str()).collect::<Vec<_>>(),
        ["psd_x", "psd_y", "psd_z", "psd_xyz"]
    );
    let req = ScoreRequest {
        psd: None,
        identify: None,
        psd_csv: Some(text.clone()),
        psd_column: None,
        design: DesignRequest {
            modes: Modes::Shared(vec![2.0 * PI * 6.0]),
            displacement: vec![1.0],
            gear_ratio: 1.0,
            ..DesignRequest::benchmark(Basis::RampedSinusoid, Method::L1)
        },
        use_identified_modes: None,
        methods: Some(vec![Method::Zv, Method::BangBang]),
        damping_ratios: None,
        max_peak_acceleration: None,
        max_duration: None,
    };
    let r = score(&req).unwrap();
    assert_eq!(r.klipper_shapers.len(), 2);
    // A constant response of 0.1 leaves Σ max(0.1 P − P_t, 0) / Σ max(P − P_t, 0); of 1, all.
    assert!((r.klipper_shapers[1].remaining_vibration_percent - 100.0).abs() < 1e-9);
    assert!(r.klipper_shapers[0].remaining_vibration_percent < 10.0);
    let bad = text.replacen("0.100", "x", 1);
    let e = parse_klipper_psd(&bad).unwrap_err();
    assert!(
        matches!(e, IdentifyError::Csv { line: 3, ref column, .. } if column == "mzv(6.0)"),
        "{e}"
    );
}

/// A two-axis record: x rings at 0.7 Hz (strong, below the default band of 1 s segments)
/// and 42 Hz (500× weaker in power), z records only gravity and sensor noise, y is a dead
/// axis (zeros). From the PSD, x gives 42 Hz (the 0.7 Hz skirt filling the band's first bins
/// does not set the threshold), z and y no mode (nothing stands 10 dB above the noise floor);
/// from a free decay, x gives both modes and z, which no decay explains, falls back to its
/// PSD peaks: none. The merged list, what a design would take, has only the two real modes.
#[test]
fn noise_only_axes_report_no_modes_and_a_low_skirt_hides_none() {
    let fs = 2000.0;
    let n = 20_000;
    let mut noise = Noise(0xD1B54A32D192ED03);
    let t: Vec<f64> = (0..n).map(|k| k as f64 / fs).collect();
    let mut x = free_decay(&[(0.7, 0.02, 1.0, 0.0), (42.0, 0.03, 0.5, 0.0)], &t);
    for v in &mut x {
        *v += 0.005 * noise.gauss();
    }
    let y = vec![0.0; n];
    let z: Vec<f64> = (0..n).map(|_| 9.81 + 0.005 * noise.gauss()).collect();
    let request = |free_decay: Option<FreeDecayOptions>| IdentifyRequest {
        t: Some(t.clone()),
        a: Some(vec![x.clone(), y.clone(), z.clone()]),
        names: Some(vec!["x".into(), "y".into(), "z".into()]),
        free_decay,
        ..IdentifyRequest::default()
    };
    let hz = |modes: &[cmdshape::identify::Mode]| -> Vec<(f64, f64)> {
        modes
            .iter()
            .map(|m| (m.frequency_hz, m.damping_ratio))
            .collect()
    };

    let assert_dead_and_noise_axes_silent = |r: &cmdshape::identify::IdentifyResult| {
        for ch in &r.channels[1..] {
            assert!(ch.modes.is_empty(), "{}: {:?}", ch.name, ch.modes);
        }
    };

    let off = FreeDecayOptions {
        mode: Some(FreeDecayMode::Off),
        ..FreeDecayOptions::default()
    };
    let r = identify(&request(Some(off))).unwrap();
    assert_eq!(r.segment, 2048);
    let x_modes = hz(&r.channels[0].modes);
    assert_eq!(x_modes.len(), 1, "x: {x_modes:?}");
    assert!((x_modes[0].0 - 42.0).abs() < 0.5, "x: {x_modes:?}");
    assert_dead_and_noise_axes_silent(&r);
    assert_eq!(r.modes.len(), 1, "merged: {:?}", r.modes);

    let r = identify(&request(Some(FreeDecayOptions {
        start: None,
        ..FreeDecayOptions::default()
    })))
    .unwrap();
    let x_modes = hz(&r.channels[0].modes);
    assert_modes(&x_modes, &[(42.0, 0.03)], "x, free decay");
    // The fit sees 900 samples kept one in 7 (four a period of 1.5× the 42 Hz peak): 3.15 s,
    // 2.2 periods of the 0.7 Hz mode, which it places within 3 %.
    assert!(
        x_modes.iter().any(|&(f, _)| (f - 0.7).abs() < 0.03 * 0.7),
        "x, free decay: {x_modes:?}"
    );
    assert_dead_and_noise_axes_silent(&r);
    assert_eq!(r.modes.len(), 2, "merged: {:?}", r.modes);
    // By default the decay is found without being asked for (x rings from the first
    // sample: damped sinusoids explain it), and the answer is the fit's.
    let auto = identify(&request(None)).unwrap();
    assert_eq!(auto.free_decay.mode, FreeDecayMode::Auto);
    assert_eq!(auto.free_decay.fitted, vec!["x".to_string()]);
    assert_eq!(
        auto.channels[0].free_decay.verdict,
        DecayVerdict::RingingDetected
    );
    assert_eq!(auto.channels[1].free_decay.verdict, DecayVerdict::Constant);
    assert_eq!(
        auto.channels[2].free_decay.verdict,
        DecayVerdict::NotDetected
    );
    assert_eq!(auto.modes, r.modes);
    assert_dead_and_noise_axes_silent(&auto);
}

/// A band asked to start below two bins of the PSD is refused with the segment that reaches
/// it, not raised in silence; a free-decay fit, which has no bins, takes it.
#[test]
fn a_band_below_the_psd_resolution_is_refused_unless_fitting_a_decay() {
    let fs = 2000.0;
    let t: Vec<f64> = (0..20_000).map(|k| k as f64 / fs).collect();
    let x = free_decay(&[(0.7, 0.02, 1.0, 0.0)], &t);
    let mut req = IdentifyRequest {
        t: Some(t),
        a: Some(vec![x]),
        peaks: PeakOptions {
            min_frequency_hz: Some(0.3),
            ..PeakOptions::default()
        },
        free_decay: Some(FreeDecayOptions {
            mode: Some(FreeDecayMode::Off),
            ..FreeDecayOptions::default()
        }),
        ..IdentifyRequest::default()
    };
    let e = identify(&req).unwrap_err();
    assert_eq!(e.field().as_deref(), Some("peaks.min_frequency_hz"));
    assert_eq!(
        e.to_string(),
        "peaks.min_frequency_hz = 0.3 is out of range: expected 0 or at least 1.953125 Hz, two \
         bins of the PSD at welch.segment = 2048 (0.9765625 Hz a bin): welch.segment ≥ 13334 \
         samples reaches it, or fit a free decay"
    );
    // 16384 samples resolve 0.7 Hz to a bin of 0.12 Hz, not its 0.028 Hz half-power band:
    // the frequency within a bin, the damping flagged as an upper bound.
    req.welch.segment = Some(16384);
    let r = identify(&req).unwrap();
    let m = &r.channels[0].modes;
    assert_eq!(m.len(), 1, "{m:?}");
    assert!((m[0].frequency_hz - 0.7).abs() < fs / 16384.0, "{m:?}");
    assert_eq!(m[0].damping_method, DampingMethod::HalfPowerUnresolved);
    assert!(m[0].damping_ratio > 0.02, "{m:?}");
    req.welch.segment = None;
    req.free_decay = Some(FreeDecayOptions {
        start: None,
        ..FreeDecayOptions::default()
    });
    let r = identify(&req).unwrap();
    assert_modes(
        &r.channels[0]
            .modes
            .iter()
            .map(|m| (m.frequency_hz, m.damping_ratio))
            .collect::<Vec<_>>(),
        &[(0.7, 0.02)],
        "free decay",
    );
}

/// The ringing of the robot's first link mode at the end configuration (`link_modes` at
/// θ2 = 1.2: 0.63 Hz), ζ 0.01, with the weaker component at twice it that the end point's
/// kinematics add, as Klipper's raw CSV would hold it: 4 s at 3.2 kHz with jittered
/// timestamps on the printer's clock from `clock` s, in mm/s², y half of x, z a constant
/// 9810 mm/s² (gravity on an axis the move does not excite).
fn slow_ringing_klipper_csv(omega: f64, clock: f64) -> String {
    let fs = 3200.0;
    let zeta = 0.01;
    let mut noise = Noise(0x5DEECE66D);
    let times = jittered_times(fs, 12_800, &mut noise);
    let mut csv = String::from("#time,accel_x,accel_y,accel_z\n");
    for t in times {
        let x = 1000.0 * (-zeta * omega * t).exp() * (omega * t + 0.3).cos()
            + 300.0 * (-2.0 * zeta * omega * t).exp() * (2.0 * omega * t).cos();
        csv.push_str(&format!(
            "{:.6},{x:.3},{:.3},9810.000\n",
            clock + t,
            0.5 * x
        ));
    }
    csv
}

/// A ringing as Klipper would record it after a move (4 s, timestamps on the printer's
/// clock, z a constant 9810 mm/s²): with every default, the constant z axis reports no mode
/// and says so, the ringing — 2.5 periods of 0.63 Hz, below the 3.125 Hz that the default
/// segment resolves — is found as a ringing and fitted within 2 %, its double flagged, and
/// the merged modes hold nothing else. With the PSD alone the answer says which
/// frequencies it cannot resolve and what to set. `free_decay.start` reads seconds from the
/// first sample and clock times alike.
#[test]
fn slow_ringing_in_klipper_format_is_found_with_defaults() {
    let expected = link_modes(&RobotParams::default(), &ControllerParams::ideal(), 1.2).unwrap();
    let w1 = expected.undamped[0];
    let csv = slow_ringing_klipper_csv(w1, 1234.5);
    let request = |free_decay: Option<FreeDecayOptions>| IdentifyRequest {
        csv: Some(csv.clone()),
        free_decay,
        ..IdentifyRequest::default()
    };
    let r = identify(&request(None)).unwrap();
    let z = &r.channels[2];
    assert_eq!(z.name, "accel_z");
    assert!(z.modes.is_empty(), "{:?}", z.modes);
    assert_eq!(z.free_decay.verdict, DecayVerdict::Constant);
    assert!(
        r.notes.iter().any(|n| n.starts_with("accel_z is constant")),
        "{:?}",
        r.notes
    );
    assert!(!r.modes.is_empty());
    assert!(r.modes.iter().all(|w| *w < 3.0 * w1), "{:?}", r.modes);
    assert!(
        r.modes.iter().any(|w| (w - w1).abs() < 0.02 * w1),
        "{:?} vs {w1}",
        r.modes
    );
    for ch in &r.channels[..2] {
        assert!(ch.free_decay.fitted, "{}: {:?}", ch.name, ch.free_decay);
        assert_eq!(ch.free_decay.verdict, DecayVerdict::RingingDetected);
    }
    // f_s / segment, with f_s the jittered clock's median rate (about 200 Hz, 64 samples).
    assert!(
        (r.lowest_resolved_hz - 3.125).abs() < 1e-3,
        "{}",
        r.lowest_resolved_hz
    );
    assert!(
        r.notes
            .iter()
            .any(|n| n.contains("most of its power lies below 3.125 Hz")),
        "{:?}",
        r.notes
    );

    let off = identify(&request(Some(FreeDecayOptions {
        mode: Some(FreeDecayMode::Off),
        ..FreeDecayOptions::default()
    })))
    .unwrap();
    assert!(off.modes.iter().all(|w| (w - w1).abs() > 0.1 * w1));
    assert!(off.notes.iter().any(|n| n.contains("welch.segment ≥")));

    // One second after the first sample, as seconds from it and on the printer's clock.
    let at = |start: f64| {
        identify(&request(Some(FreeDecayOptions {
            start: Some(start),
            ..FreeDecayOptions::default()
        })))
    };
    let relative = at(1.0).unwrap();
    let absolute = at(1235.5).unwrap();
    assert_eq!(
        relative.free_decay.start_read_as,
        StartClock::FromFirstSample
    );
    assert_eq!(absolute.free_decay.start_read_as, StartClock::RecordClock);
    assert!((relative.free_decay.start_s - 1.0).abs() < 1e-3);
    assert!((absolute.free_decay.start_time - 1235.5).abs() < 1e-3);
    assert_eq!(relative.modes, absolute.modes);
    assert_eq!(
        relative.channels[0].free_decay.verdict,
        DecayVerdict::Requested
    );
    let e = at(100.0).unwrap_err();
    assert_eq!(e.field().as_deref(), Some("free_decay.start"));
    assert!(
        e.to_string()
            .contains("or a time on the record's clock in [1234."),
        "{e}"
    );
}

/// Klipper's raw CSV of `taps` taps on a frame of two modes, 1.5 s apart, each tap its own
/// size and phase, over sensor noise 40 dB below a tap; z is gravity with the same noise.
fn tap_test_csv(modes: &[(f64, f64)], taps: usize, noise: &mut Noise) -> String {
    let fs = 3200.0;
    let n = ((taps as f64 * 1.5 + 0.5) * fs) as usize;
    let t = jittered_times(fs, n, noise);
    let mut csv = String::from("#time,accel_x,accel_y,accel_z\n");
    let kicks: Vec<(f64, f64, f64)> = (0..taps)
        .map(|k| (0.5 + 1.5 * k as f64, 1.0 + 0.3 * k as f64, 0.7 * k as f64))
        .collect();
    for &tk in &t {
        let mut x = 0.0;
        for &(at, size, phase) in &kicks {
            if tk >= at {
                let s = tk - at;
                for (i, &(f, z)) in modes.iter().enumerate() {
                    let w = 2.0 * PI * f;
                    let amp = size * if i == 0 { 1.0 } else { 0.6 };
                    x += amp * (-z * w * s).exp() * (w * (1.0 - z * z).sqrt() * s + phase).sin();
                }
            }
        }
        x += 0.01 * noise.gauss();
        let zg = 9.81 + 0.01 * noise.gauss();
        csv.push_str(&format!(
            "{tk:.6},{:.3},{:.3},{:.3}\n",
            1000.0 * x,
            10.0 * noise.gauss(),
            1000.0 * zg
        ));
    }
    csv
}

/// Four taps in one record, with defaults: each tap is found, fitted on its own window and
/// the taps' modes averaged — both modes within 0.5 % and their damping within 20 %, never
/// the handful of near-undamped poles one fit across the taps makes. The noise-only y and
/// z axes report no mode. Asking for the fit from the first sample fits tap by tap too.
#[test]
fn taps_are_fitted_one_by_one_and_averaged() {
    let modes = [(35.0, 0.02), (88.0, 0.05)];
    let mut noise = Noise(0xA076_1D64_78BD_642F);
    let csv = tap_test_csv(&modes, 4, &mut noise);
    for free_decay in [
        None,
        Some(FreeDecayOptions {
            start: Some(0.0),
            ..FreeDecayOptions::default()
        }),
    ] {
        let fit = free_decay.is_some();
        let r = identify(&IdentifyRequest {
            csv: Some(csv.clone()),
            free_decay,
            ..IdentifyRequest::default()
        })
        .unwrap();
        let x = &r.channels[0];
        assert!(x.free_decay.fitted, "{:?}", x.free_decay);
        assert_eq!(
            x.free_decay.verdict,
            if fit {
                DecayVerdict::Requested
            } else {
                DecayVerdict::DecayDetected
            }
        );
        assert_eq!(x.free_decay.windows.len(), 4, "{:?}", x.free_decay.windows);
        for (k, w) in x.free_decay.windows.iter().enumerate() {
            let at = 0.5 + 1.5 * k as f64;
            assert!(w.start_s >= at && w.start_s < at + 0.05, "{w:?}");
        }
        let found: Vec<(f64, f64)> = x
            .modes
            .iter()
            .map(|m| (m.frequency_hz, m.damping_ratio))
            .collect();
        assert_modes(&found, &modes, "taps");
        assert!(found.iter().all(|m| m.1 > 0.005), "{found:?}");
        assert_eq!(r.modes.len(), 2, "{:?}", r.modes);
        for ch in &r.channels[1..] {
            assert!(ch.modes.is_empty(), "{}: {:?}", ch.name, ch.modes);
        }
    }
}

/// Channels that carry nothing: a constant, white sensor noise, and noise quantised to an
/// ADXL345's 3.9 mg steps, 4 s at 3.2 kHz with every default — no mode on any, nothing in
/// the merged list, and no free decay claimed.
#[test]
fn constant_and_noise_only_records_report_no_mode() {
    let fs = 3200.0;
    let mut noise = Noise(0x9E37_79B9_7F4A_7C15);
    let t = jittered_times(fs, 12_800, &mut noise);
    let mut csv = String::from("#time,accel_x,accel_y,accel_z\n");
    for tk in &t {
        let white = 30.0 * noise.gauss();
        let quantised = (25.0 * noise.gauss() / 38.26).round() * 38.26;
        csv.push_str(&format!("{tk:.6},{white:.3},{quantised:.3},9810\n"));
    }
    let r = identify(&IdentifyRequest {
        csv: Some(csv),
        ..IdentifyRequest::default()
    })
    .unwrap();
    for ch in &r.channels {
        assert!(ch.modes.is_empty(), "{}: {:?}", ch.name, ch.modes);
        assert!(!ch.free_decay.fitted, "{}: {:?}", ch.name, ch.free_decay);
    }
    assert!(r.modes.is_empty() && r.damping.is_empty());
    assert!(r.free_decay.fitted.is_empty());
}
