//! Every command scored in the printer's terms (docs/calibrate.md, "Moves"): one move of a
//! distance D at the printer's acceleration a, made by the unshaped bang-bang, by each
//! impulse shaper of the table convolved with that bang-bang, and by cmdshape's fitted
//! designs at the move time that makes their peak acceleration a; each row's remaining
//! vibrations on the measured spectrum, with its duration. A 2 s design scored against a
//! printer's 20 ms shaper says nothing; the same move at the same peak acceleration does.
//!
//! A row's ratio at ω for damping ζ is its residual vibration after the move over the
//! envelope of the unshaped bang-bang's, (a/(ω ω_d))(1 + e^{−ζωT_bb/2})² with
//! T_bb = 2√(D/a): one scale for every row, 100 % at most for the bang-bang itself. A
//! shaped bang-bang is a sum of acceleration steps h_k at τ_k, whose residual at the end E
//! is exact: |Σ h_k e^{p(τ_k − E)}| / (ω ω_d), p = ζω + iω_d. A fitted design is sampled
//! and its residual integrated exactly for the zero-order hold (`move_residual`).

use std::f64::consts::PI;

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::limits;
use super::{ShaperName, ShaperRow};
use crate::identify::{self, Psd, remaining_vibration};
use crate::shaping::{self, Basis, DesignRequest, Method, MethodKind, Modes};

type C64 = Complex<f64>;

/// Samples per period of the highest frequency scored, for a fitted design's trajectory:
/// the zero-order hold's gain there is sinc(π/20) = 0.996.
const SAMPLES_PER_PERIOD: f64 = 20.0;
/// The fitted designs' move time is refined until their peak is a to this relative error.
const PEAK_TOLERANCE: f64 = 1e-6;
/// Refinements of the move time at most.
const MOVE_TIME_ITERATIONS: usize = 30;
/// A fitted design's move time over the bang-bang's, as the budget estimates it: √G for a
/// peak G times the bang-bang's, G ≈ 2–4 at the default ρ.
pub const FITTED_DURATION_ESTIMATE: f64 = 2.0;

/// The move the commands are scored on (ranges: `limits::MOVE_*`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PrinterMove {
    /// The move's distance (mm).
    pub distance: f64,
    /// The printer's acceleration (mm/s²): every command's peak.
    pub max_accel: f64,
    /// cmdshape's fitted methods scored; default closed_form, constrained_l2, l1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub methods: Option<Vec<Method>>,
    /// ρ of the fitted designs; default 0.5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rho: Option<f64>,
    /// The modes (Hz) the fitted designs remove; default the spectrum's peaks of good
    /// quality.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes_hz: Option<Vec<f64>>,
}

/// What makes a move: the unshaped bang-bang, an impulse shaper of the table on it, or a
/// fitted design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "kind", content = "name", rename_all = "snake_case")]
pub enum MoveCommand {
    BangBang,
    Shaper(ShaperName),
    Fitted(Method),
}

/// One command's move.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct MoveRow {
    pub command: MoveCommand,
    /// The shaper's frequency (Hz); `null` for the others.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub frequency_hz: Option<f64>,
    /// ρ of a fitted design; `null` for the others.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub rho: Option<f64>,
    /// The move's duration (s), from its first acceleration to rest.
    pub duration: f64,
    /// Peak |acceleration| (mm/s²): the printer's max_accel, to the fitted designs'
    /// refinement (1e-6 relative).
    pub peak_accel: f64,
    /// Remaining vibrations (%) of the move on the spectrum, the largest whole sum over the
    /// test damping ratios (as the shapers' `vibrations_percent`), on the unshaped
    /// bang-bang's scale.
    pub vibrations_percent: f64,
}

/// A fitted method that could not be designed for this move, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SkippedCommand {
    pub method: Method,
    pub reason: String,
}

/// The commands' moves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Moves {
    pub distance: f64,
    pub max_accel: f64,
    /// The unshaped bang-bang's duration 2√(D/a) (s).
    pub bang_bang_duration: f64,
    /// The modes (Hz) the fitted designs remove.
    pub modes_hz: Vec<f64>,
    /// The bang-bang, the shapers in the table's order, then the fitted designs.
    pub rows: Vec<MoveRow>,
    pub skipped: Vec<SkippedCommand>,
}

impl Moves {
    /// The table as text: one line per command.
    pub fn text(&self) -> String {
        let mut out = format!(
            "Move of {} mm at {} mm/sec^2 (unshaped {:.1} ms):\n",
            self.distance,
            self.max_accel,
            1e3 * self.bang_bang_duration
        );
        for r in &self.rows {
            let name = match r.command {
                MoveCommand::BangBang => "bang_bang".to_string(),
                MoveCommand::Shaper(s) => s.as_str().to_string(),
                MoveCommand::Fitted(m) => format!("{} (rho {})", m.name(), r.rho.unwrap_or(0.0)),
            };
            out.push_str(&format!(
                "  {name:<26} duration {:7.1} ms  peak {:8.0} mm/sec^2  vibrations {:5.1}%\n",
                1e3 * r.duration,
                r.peak_accel,
                r.vibrations_percent
            ));
        }
        for s in &self.skipped {
            out.push_str(&format!("  {} skipped: {}\n", s.method.name(), s.reason));
        }
        out
    }
}

/// A checked move with its modes: what [`Scoring::score`] takes.
#[derive(Debug, Clone)]
pub struct Scoring {
    distance: f64,
    max_accel: f64,
    methods: Vec<Method>,
    rho: f64,
    modes_hz: Vec<f64>,
}

/// The fitted methods scored by default.
const DEFAULT_METHODS: [Method; 3] = [Method::ClosedForm, Method::ConstrainedL2, Method::L1];

impl Scoring {
    /// Check the move against `limits::MOVE_*`; the modes default to the peaks of `psd`
    /// (those of good quality, strongest first, at most 8) and must lie within its band.
    pub fn new(m: &PrinterMove, psd: &Psd) -> Result<Self, super::CalibrateError> {
        use limits::*;
        MOVE_DISTANCE.check_field(m.distance)?;
        MOVE_MAX_ACCEL.check_field(m.max_accel)?;
        let rho = m.rho.unwrap_or(shaping::defaults::rho());
        MOVE_RHO.check_field(rho)?;
        let methods = match &m.methods {
            Some(list) => {
                MOVE_METHODS.check_count_field(list.len())?;
                for (i, &method) in list.iter().enumerate() {
                    let field = format!("move.methods[{i}]");
                    if !matches!(method.kind(), MethodKind::Fitted(_)) {
                        return Err(super::CalibrateError::rule(
                            field,
                            format!(
                                "{} is not a fitted method; one of closed_form, \
                                 constrained_l2, l1 (the shapers are the table's rows)",
                                method.name()
                            ),
                        ));
                    }
                    if list[..i].contains(&method) {
                        return Err(super::CalibrateError::rule(
                            field,
                            format!("{} is listed twice; list each method once", method.name()),
                        ));
                    }
                }
                list.clone()
            }
            None => DEFAULT_METHODS.to_vec(),
        };
        let top = psd.frequency_hz.last().copied().unwrap_or(0.0);
        let modes_hz = match &m.modes_hz {
            Some(list) => {
                MOVE_MODES.check_count_field(list.len())?;
                for (i, &f) in list.iter().enumerate() {
                    MOVE_MODE.check(&format!("move.modes_hz[{i}]"), f)?;
                    if f > top {
                        return Err(super::CalibrateError::rule(
                            format!("move.modes_hz[{i}]"),
                            format!(
                                "expected a mode within the scored spectrum, at most \
                                 {top} Hz; got {f}"
                            ),
                        ));
                    }
                }
                list.clone()
            }
            None => spectrum_modes(psd),
        };
        Ok(Scoring {
            distance: m.distance,
            max_accel: m.max_accel,
            methods,
            rho,
            modes_hz,
        })
    }

    /// Samples per second of a fitted design's trajectory for the spectrum's top frequency
    /// (within the design's range: a minute's move at the highest rate is within the design
    /// layer's samples).
    fn sample_rate(top_hz: f64) -> f64 {
        (SAMPLES_PER_PERIOD * top_hz).clamp(
            shaping::limits::SAMPLE_RATE.min,
            shaping::limits::SAMPLE_RATE.max,
        )
    }

    /// Terms summed by [`Scoring::score`], for a budget: each fitted design's samples × bins
    /// × test damping ratios, its move time estimated at [`FITTED_DURATION_ESTIMATE`] × the
    /// bang-bang's (the shapers' rows are a few steps each).
    pub fn work(&self, top_hz: f64, bins: usize, damping_ratios: usize) -> f64 {
        let move_time = FITTED_DURATION_ESTIMATE * self.bang_bang_duration();
        let samples = move_time * Self::sample_rate(top_hz);
        self.methods.len() as f64 * samples * bins as f64 * damping_ratios as f64
    }

    fn bang_bang_duration(&self) -> f64 {
        2.0 * (self.distance / self.max_accel).sqrt()
    }

    /// The rows: the bang-bang, each shaper of `shapers`, then the fitted designs.
    pub fn score(&self, psd: &Psd, shapers: &[ShaperRow], test_damping_ratios: &[f64]) -> Moves {
        let (d, a) = (self.distance, self.max_accel);
        let t_bb = self.bang_bang_duration();
        let bins: Vec<(f64, f64)> = psd
            .frequency_hz
            .iter()
            .zip(&psd.power)
            .filter(|(f, _)| **f > 0.0)
            .map(|(f, p)| (2.0 * PI * f, *p))
            .collect();
        let power: Vec<f64> = bins.iter().map(|b| b.1).collect();
        let top_hz = psd.frequency_hz.last().copied().unwrap_or(0.0);
        // The largest whole sum over the test damping ratios, as the shapers' vibrations.
        let percent = |residual: &dyn Fn(f64, f64) -> f64| -> f64 {
            test_damping_ratios
                .iter()
                .map(|&z| {
                    let v: Vec<f64> = bins
                        .iter()
                        .map(|&(w, _)| residual(w, z) / bang_bang_envelope(a, t_bb, w, z))
                        .collect();
                    remaining_vibration(&v, &power)
                })
                .fold(0.0, f64::max)
        };
        let bang_bang = [(0.0, a), (t_bb / 2.0, -2.0 * a), (t_bb, a)];
        let mut rows = vec![MoveRow {
            command: MoveCommand::BangBang,
            frequency_hz: None,
            rho: None,
            duration: t_bb,
            peak_accel: a,
            vibrations_percent: percent(&|w, z| step_residual(&bang_bang, w, z)),
        }];
        for s in shapers {
            let sum: f64 = s.impulses.amplitudes.iter().sum();
            let steps: Vec<(f64, f64)> = s
                .impulses
                .times
                .iter()
                .zip(&s.impulses.amplitudes)
                .flat_map(|(&t, &amp)| bang_bang.map(|(tau, h)| (t + tau, h * amp / sum)))
                .collect();
            let peak = peak_of_steps(&steps);
            rows.push(MoveRow {
                command: MoveCommand::Shaper(s.name),
                frequency_hz: s.frequency_hz,
                rho: None,
                duration: t_bb + s.impulses.duration(),
                peak_accel: peak,
                vibrations_percent: percent(&|w, z| step_residual(&steps, w, z)),
            });
        }
        let mut skipped = Vec::new();
        for &method in &self.methods {
            match self.fitted(method, d, a, top_hz) {
                Ok((t, accel, move_time)) => {
                    let peak = accel.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                    rows.push(MoveRow {
                        command: MoveCommand::Fitted(method),
                        frequency_hz: None,
                        rho: Some(self.rho),
                        duration: move_time,
                        peak_accel: peak,
                        vibrations_percent: percent(&|w, z| {
                            identify::move_residual(&t, &accel, w, z)
                        }),
                    });
                }
                Err(reason) => skipped.push(SkippedCommand { method, reason }),
            }
        }
        Moves {
            distance: d,
            max_accel: a,
            bang_bang_duration: t_bb,
            modes_hz: self.modes_hz.clone(),
            rows,
            skipped,
        }
    }

    /// The fitted design of `method` for distance `d` with peak acceleration `a`: its
    /// sample times, accelerations (mm/s²) and move time. The shape of a design depends on
    /// ωT, so T is refined, T ← T √(peak(T)/a), until the peak is a.
    fn fitted(
        &self,
        method: Method,
        d: f64,
        a: f64,
        top_hz: f64,
    ) -> Result<(Vec<f64>, Vec<f64>, f64), String> {
        let mut move_time = self.bang_bang_duration();
        let mut iteration = 1;
        loop {
            let req = DesignRequest {
                method,
                rho: self.rho,
                move_time,
                modes: Modes::Shared(self.modes_hz.iter().map(|f| 2.0 * PI * f).collect()),
                displacement: vec![1.0],
                gear_ratio: 1.0,
                sample_rate: Self::sample_rate(top_hz),
                ..DesignRequest::benchmark(Basis::RampedSinusoid, method)
            };
            let traj = shaping::motor_trajectory(&req).map_err(|e| e.to_string())?;
            let accel: Vec<f64> = traj.acceleration[0].iter().map(|x| x * d).collect();
            let peak = accel.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            // Past the last refinement the row reports the peak it reached.
            if (peak / a - 1.0).abs() <= PEAK_TOLERANCE || iteration == MOVE_TIME_ITERATIONS {
                return Ok((traj.t, accel, move_time));
            }
            iteration += 1;
            move_time *= (peak / a).sqrt();
            shaping::limits::MOVE_TIME
                .check("move_time", move_time)
                .map_err(|e| {
                    format!("the move time this peak acceleration needs is out of range: {e}")
                })?;
        }
    }
}

/// The peaks of the spectrum of good quality, strongest first, at most the design's 8. A
/// peak at a multiple of a stronger one is kept: on a printer it is as often a mode of its
/// own (a second axis, the frame) as a harmonic, and a window on it costs the fit little.
fn spectrum_modes(psd: &Psd) -> Vec<f64> {
    let top = psd.frequency_hz.last().copied().unwrap_or(0.0);
    let Ok(mut settings) = identify::PeakOptions::default().settings(2.0 * top) else {
        return Vec::new();
    };
    settings.min_hz = 2.0 * super::F_MIN_HZ;
    identify::psd_modes(psd, &settings)
        .into_iter()
        .filter(|m| !m.low_quality)
        .map(|m| m.frequency_hz)
        .take(shaping::limits::MODES.max as usize)
        .collect()
}

/// The residual after steps `(τ_k, h_k)` of acceleration summing to zero, at the last
/// step: |Σ h_k e^{p(τ_k − E)}| / (ω ω_d), p = ζω + iω_d.
pub fn step_residual(steps: &[(f64, f64)], omega: f64, zeta: f64) -> f64 {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let p = C64::new(zeta * omega, wd);
    let end = steps.iter().map(|s| s.0).fold(f64::MIN, f64::max);
    let z: C64 = steps.iter().map(|&(t, h)| (p * (t - end)).exp() * h).sum();
    z.norm() / (omega * wd)
}

/// The largest |acceleration| of a sum of steps: the running sum after each time.
pub fn peak_of_steps(steps: &[(f64, f64)]) -> f64 {
    let mut sorted = steps.to_vec();
    sorted.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut level = 0.0_f64;
    let mut peak = 0.0_f64;
    let mut i = 0;
    while i < sorted.len() {
        let t = sorted[i].0;
        while i < sorted.len() && sorted[i].0 <= t {
            level += sorted[i].1;
            i += 1;
        }
        peak = peak.max(level.abs());
    }
    peak
}

/// The unshaped bang-bang's residual envelope at acceleration a over T_bb:
/// (a/(ω ω_d))(1 + e^{−ζωT_bb/2})².
pub fn bang_bang_envelope(a: f64, t_bb: f64, omega: f64, zeta: f64) -> f64 {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    a / (omega * wd) * (1.0 + (-zeta * omega * t_bb / 2.0).exp()).powi(2)
}
