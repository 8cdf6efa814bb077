//! Commands scored on a measured spectrum by Klipper's remaining vibration (docs/method.md §7; the
//! definition of Klipper's `calibrate_shaper.py`): for a command, V(f) is the largest over
//! the test damping ratios of its residual-vibration ratio at f, and with the PSD P(f) and
//! P_t = max P / 20, remaining vibration = Σ max(V P − P_t, 0) / Σ max(P − P_t, 0), in %.
//!
//! A whole move's ratio is its residual (docs/method.md §5:
//! (1/ω_d)|∫₀ᵀ a(t) e^{−ζω(T−t)} e^{iω_d t} dt|) over the envelope of the unshaped
//! bang-bang's residual of the same displacement D and time T: its three acceleration steps
//! (a₀ = 4D/T² up at 0, 2a₀ down at T/2, a₀ up at T) added in phase,
//! (a₀ / (ω ω_d)) (1 + e^{−ζωT/2})². The bang-bang itself has exact nulls
//! (ωT = 4πk) and the envelope has none, so the unshaped bang-bang scores at most 100 % and
//! every command is on the same scale. For an impulse shaper alone the ratio is Klipper's
//! (residual after a shaped step over that of the unshaped step), reported beside the move's
//! as `shaper_vibration_percent`.

use std::f64::consts::PI;

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::error::IdentifyError;
use super::limits;
use super::psd::Psd;
use super::{IdentifyRequest, identify};
use crate::limits::{FieldError, Number};
use crate::shaping::{self, DesignRequest, Method, Modes};

type C64 = Complex<f64>;

/// Klipper's test damping ratios (`TEST_DAMPING_RATIOS`).
pub const KLIPPER_DAMPING_RATIOS: [f64; 3] = [0.075, 0.1, 0.15];
/// Klipper's `SHAPER_VIBRATION_REDUCTION`: vibration below max P / 20 is ignored.
pub const VIBRATION_REDUCTION: f64 = 20.0;
/// Most PSD bins scored.
pub const BINS_MAX: usize = 100_000;

/// The methods scored when `methods` is absent: cmdshape's three fits, the two plain
/// comparators and the complete classic set.
pub const DEFAULT_METHODS: [Method; 11] = [
    Method::ClosedForm,
    Method::ConstrainedL2,
    Method::L1,
    Method::BangBang,
    Method::Polynomial,
    Method::Zv,
    Method::Mzv,
    Method::Zvd,
    Method::Ei,
    Method::TwoHumpEi,
    Method::ThreeHumpEi,
];

/// The spectrum to score on: exactly one of `psd`, `identify` and `psd_csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ScoreRequest {
    /// A PSD: `frequency_hz` increasing, `power` ≥ 0 (any units: only ratios count).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd: Option<Psd>,
    /// An identification request: its `psd_sum` is scored, and its modes and damping
    /// are the defaults of `design.modes` (see `use_identified_modes`) and `damping_ratios`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identify: Option<Box<IdentifyRequest>>,
    /// The CSV Klipper writes after its resonance test (`freq,psd_x,psd_y,psd_z,psd_xyz`,
    /// then optional shaper columns such as `mzv(64.2)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd_csv: Option<String>,
    /// The column of `psd_csv` scored; default `psd_xyz`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd_column: Option<String>,
    /// The move: every field but `method` (replaced per row) as a design request.
    pub design: DesignRequest,
    /// With `identify`, replace `design.modes` by the identified modes; default true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub use_identified_modes: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub methods: Option<Vec<Method>>,
    /// Damping ratios V(f) is maximised over; default the identified damping with
    /// `identify`, else Klipper's 0.075, 0.1, 0.15 (ranges: [`limits::DAMPING_RATIOS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratios: Option<Vec<f64>>,
    /// Recommend only commands whose peak |a| is at most this (design displacement units/s²).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_peak_acceleration: Option<f64>,
    /// Recommend only commands lasting at most this (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_duration: Option<f64>,
}

/// One scored command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScoreRow {
    pub method: Method,
    /// ρ of the fitted designs; `null` for the comparators.
    pub rho: Option<f64>,
    pub remaining_vibration_percent: f64,
    /// The command's end (s).
    pub duration: f64,
    /// Peak |a(t)| (design displacement units per s², link side).
    pub peak_acceleration: f64,
    /// For an impulse shaper: Klipper's remaining vibration of the impulse train alone.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shaper_vibration_percent: Option<f64>,
    /// Whether the row meets `max_peak_acceleration` and `max_duration`.
    pub within_caps: bool,
}

/// A method that could not be designed for this move, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SkippedMethod {
    pub method: Method,
    pub reason: String,
}

/// One of Klipper's own shaper columns of a posted PSD CSV, scored from its response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct KlipperShaperScore {
    pub name: String,
    pub frequency_hz: f64,
    pub remaining_vibration_percent: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScoreResult {
    pub rows: Vec<ScoreRow>,
    /// The row with the least remaining vibration among those within the caps (ties: the
    /// shorter, then the gentler); `null` when none is.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub recommended: Option<ScoreRow>,
    pub skipped: Vec<SkippedMethod>,
    /// The damping ratios used, and the design's modes (rad/s).
    pub damping_ratios: Vec<f64>,
    pub modes: Vec<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub klipper_shapers: Vec<KlipperShaperScore>,
}

/// A parsed Klipper PSD CSV.
#[derive(Debug, Clone, PartialEq)]
pub struct KlipperPsd {
    pub frequency_hz: Vec<f64>,
    /// (column name, values) for every PSD column (`psd_x`, …, `psd_xyz`).
    pub columns: Vec<(String, Vec<f64>)>,
    /// (name, frequency Hz, response) for every `name(freq)` column.
    pub shapers: Vec<(String, f64, Vec<f64>)>,
}

/// Parse Klipper's PSD CSV by header name; `#` lines are comments.
pub fn parse_klipper_psd(text: &str) -> Result<KlipperPsd, IdentifyError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let mut header: Option<(Vec<String>, u64)> = None;
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for result in reader.records() {
        let record = result.map_err(super::record::not_csv)?;
        let line = record.position().map_or(0, |p| p.line());
        if record.iter().all(str::is_empty) {
            continue;
        }
        let Some((names, _)) = &header else {
            let names: Vec<String> = record.iter().map(str::to_string).collect();
            cols = vec![Vec::new(); names.len()];
            header = Some((names, line));
            continue;
        };
        for (i, name) in names.iter().enumerate() {
            let text = record.get(i).ok_or_else(|| {
                IdentifyError::csv(
                    line,
                    name.clone(),
                    format!("missing: the row has {} cells", record.len()),
                )
            })?;
            let v: f64 = text.parse().map_err(|_| {
                IdentifyError::csv(line, name.clone(), format!("{text:?} is not a number"))
            })?;
            if !v.is_finite() || (name != "freq" && !name.contains('(') && v < 0.0) {
                return Err(IdentifyError::csv(
                    line,
                    name.clone(),
                    format!("{text} is not a finite, non-negative number"),
                ));
            }
            cols[i].push(v);
        }
    }
    let Some((names, header_line)) = header else {
        return Err(IdentifyError::csv(
            1,
            "-",
            "the CSV is empty: no header line",
        ));
    };
    let Some(fi) = names.iter().position(|n| n == "freq") else {
        return Err(IdentifyError::csv(
            header_line,
            "freq",
            format!(
                "no freq column in the header {names:?} (Klipper writes freq,psd_x,psd_y,psd_z,psd_xyz)"
            ),
        ));
    };
    let mut out = KlipperPsd {
        frequency_hz: cols[fi].clone(),
        columns: Vec::new(),
        shapers: Vec::new(),
    };
    for (i, name) in names.iter().enumerate() {
        if i == fi {
            continue;
        }
        if let Some((shaper, rest)) = name.split_once('(') {
            let f: f64 = rest.trim_end_matches(')').parse().map_err(|_| {
                IdentifyError::csv(
                    header_line,
                    name.clone(),
                    "a shaper column is named like mzv(64.2)",
                )
            })?;
            out.shapers.push((shaper.to_string(), f, cols[i].clone()));
        } else {
            out.columns.push((name.clone(), cols[i].clone()));
        }
    }
    Ok(out)
}

/// Klipper's residual-vibration ratio of an impulse train at ω for damping ζ: the
/// residual after the shaped step over the unshaped step's,
/// e^{−ζω t_n} |Σ A_i e^{ζω t_i} e^{iω_d t_i}| / Σ A_i.
pub fn shaper_vibration_ratio(impulses: &[(f64, f64)], omega: f64, zeta: f64) -> f64 {
    let tn = impulses.iter().map(|x| x.0).fold(0.0, f64::max);
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let sum: f64 = impulses.iter().map(|x| x.1).sum();
    let z: C64 = impulses
        .iter()
        .map(|&(t, a)| C64::from_polar(a * (-zeta * omega * (tn - t)).exp(), wd * t))
        .sum();
    z.norm() / sum
}

/// A move's residual (docs/method.md §5) for a zero-order-held acceleration `a` on `t`, ending at
/// the last sample: (1/ω_d)|Σ_k a_k ∫_{t_k}^{t_{k+1}} e^{(ζω + iω_d)(t − T)} dt|.
pub fn move_residual(t: &[f64], a: &[f64], omega: f64, zeta: f64) -> f64 {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let p = C64::new(zeta * omega, wd);
    let end = t[t.len() - 1];
    let mut e = (p * (t[0] - end)).exp();
    let mut sum = C64::new(0.0, 0.0);
    let mut step: Option<(f64, C64)> = None;
    for k in 0..t.len() - 1 {
        let h = t[k + 1] - t[k];
        let factor = match step {
            Some((hs, f)) if (hs - h).abs() <= 1e-9 * h => f,
            _ => {
                let f = (p * h).exp();
                step = Some((h, f));
                f
            }
        };
        let next = e * factor;
        sum += (next - e) * a[k];
        e = next;
    }
    (sum / p).norm() / wd
}

/// The unshaped bang-bang's residual envelope for displacement D over time T (see the
/// module docs): (a₀ / (ω ω_d)) (1 + e^{−ζωT/2})², a₀ = 4|D|/T².
fn bang_bang_envelope(displacement: f64, move_time: f64, omega: f64, zeta: f64) -> f64 {
    let a0 = 4.0 * displacement.abs() / (move_time * move_time);
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    a0 / (omega * wd) * (1.0 + (-zeta * omega * move_time / 2.0).exp()).powi(2)
}

/// Remaining vibration (%) of the response `v` (V(f) per bin) on `power` (docs/method.md §7).
/// Only ratios of power count, so the sums run over the power scaled to its largest bin:
/// they stay finite whatever the units (bins up to f64::MAX summed to infinity, and the
/// ratio to NaN).
pub fn remaining_vibration(v: &[f64], power: &[f64]) -> f64 {
    let largest = power.iter().copied().fold(0.0, f64::max);
    if largest <= 0.0 {
        return 0.0;
    }
    let threshold = 1.0 / VIBRATION_REDUCTION;
    let all: f64 = power
        .iter()
        .map(|p| (p / largest - threshold).max(0.0))
        .sum();
    if all <= 0.0 {
        return 0.0;
    }
    let remaining: f64 = v
        .iter()
        .zip(power)
        .map(|(v, p)| (v * (p / largest) - threshold).max(0.0))
        .sum();
    100.0 * remaining / all
}

fn check_psd(psd: &Psd) -> Result<(), IdentifyError> {
    use super::limits::{BIN_FREQUENCY_HZ, BIN_POWER, BINS};
    let n = psd.frequency_hz.len();
    BINS.check_count_field(n)?;
    if psd.power.len() != n {
        return Err(IdentifyError::invalid(
            "psd.power",
            format!("{} items", psd.power.len()),
            format!("{n} items, one per frequency_hz"),
        ));
    }
    for k in 0..n {
        let f = psd.frequency_hz[k];
        BIN_FREQUENCY_HZ.check(&format!("psd.frequency_hz[{k}]"), f)?;
        if k > 0 && f <= psd.frequency_hz[k - 1] {
            return Err(IdentifyError::invalid(
                format!("psd.frequency_hz[{k}]"),
                Number(f),
                format!(
                    "a frequency greater than the one before, {}",
                    Number(psd.frequency_hz[k - 1])
                ),
            ));
        }
        BIN_POWER.check(&format!("psd.power[{k}]"), psd.power[k])?;
    }
    if psd.power.iter().all(|&p| p == 0.0) {
        return Err(IdentifyError::Field(FieldError::Rule {
            field: "psd.power".into(),
            message: "expected a spectrum with some power; got every bin zero".into(),
        }));
    }
    Ok(())
}

/// Score every method's command for the move on the spectrum (docs/method.md §7).
pub fn score(req: &ScoreRequest) -> Result<ScoreResult, IdentifyError> {
    let mut design = req.design.clone();
    let mut identified_damping = None;
    let mut klipper = None;
    let psd = match (&req.psd, &req.identify, &req.psd_csv) {
        (Some(p), None, None) => p.clone(),
        (None, Some(id), None) => {
            let result = identify(id).map_err(|e| within("identify", e))?;
            if req.use_identified_modes.unwrap_or(true) {
                if result.modes.is_empty() {
                    return Err(IdentifyError::Field(FieldError::Rule {
                        field: "identify".into(),
                        message: "expected a record with at least one identified mode (or \
                                  use_identified_modes: false); got no modes"
                            .into(),
                    }));
                }
                design.modes = Modes::Shared(result.modes.clone());
            }
            identified_damping = Some(result.damping.clone());
            result.psd_sum
        }
        (None, None, Some(text)) => {
            let parsed = parse_klipper_psd(text)?;
            let want = req.psd_column.as_deref().unwrap_or("psd_xyz");
            let Some((_, power)) = parsed.columns.iter().find(|(n, _)| n == want) else {
                return Err(IdentifyError::invalid(
                    "psd_column",
                    want,
                    format!(
                        "one of the CSV's PSD columns {:?}",
                        parsed.columns.iter().map(|c| &c.0).collect::<Vec<_>>()
                    ),
                ));
            };
            let psd = Psd {
                frequency_hz: parsed.frequency_hz.clone(),
                power: power.clone(),
            };
            klipper = Some(parsed);
            psd
        }
        _ => {
            let given: Vec<&str> = [
                ("psd", req.psd.is_some()),
                ("identify", req.identify.is_some()),
                ("psd_csv", req.psd_csv.is_some()),
            ]
            .into_iter()
            .filter_map(|(n, g)| g.then_some(n))
            .collect();
            return Err(IdentifyError::Field(FieldError::Rule {
                field: "psd".into(),
                message: crate::limits::one_of(
                    &[
                        ("psd", "a PSD"),
                        ("identify", "an identification request"),
                        ("psd_csv", "Klipper's PSD CSV"),
                    ],
                    &given,
                ),
            }));
        }
    };
    check_psd(&psd)?;
    let damping_ratios = match (&req.damping_ratios, identified_damping) {
        (Some(d), _) => {
            limits::DAMPING_RATIOS.check_count_field(d.len())?;
            for (i, &z) in d.iter().enumerate() {
                limits::DAMPING_RATIO.check(&format!("damping_ratios[{i}]"), z)?;
            }
            d.clone()
        }
        (None, Some(mut d)) if !d.is_empty() => {
            d.sort_by(f64::total_cmp);
            d.dedup_by(|a, b| (*a - *b).abs() < 1e-4);
            d.into_iter()
                .map(|z| z.min(limits::DAMPING_RATIO.max))
                .collect()
        }
        _ => KLIPPER_DAMPING_RATIOS.to_vec(),
    };
    for (limit, cap) in [
        (limits::MAX_PEAK_ACCELERATION, req.max_peak_acceleration),
        (limits::MAX_DURATION, req.max_duration),
    ] {
        if let Some(c) = cap {
            limit.check_field(c)?;
        }
    }
    // Bins above 0 Hz only: a residual ratio at DC is not defined.
    let bins: Vec<(f64, f64)> = psd
        .frequency_hz
        .iter()
        .zip(&psd.power)
        .filter(|(f, _)| **f > 0.0)
        .map(|(f, p)| (2.0 * PI * f, *p))
        .collect();
    let power: Vec<f64> = bins.iter().map(|b| b.1).collect();
    let score_of = |ratio: &dyn Fn(f64, f64) -> f64| -> f64 {
        damping_ratios
            .iter()
            .map(|&z| bins.iter().map(|&(w, _)| ratio(w, z)).collect::<Vec<f64>>())
            .reduce(|a, b| a.iter().zip(&b).map(|(x, y)| x.max(*y)).collect())
            .map_or(0.0, |v| remaining_vibration(&v, &power))
    };
    let methods = req
        .methods
        .clone()
        .unwrap_or_else(|| DEFAULT_METHODS.to_vec());
    let displacement = design.displacement.first().copied().unwrap_or(0.0);
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for method in methods {
        let mut d = design.clone();
        d.method = method;
        let traj = match shaping::motor_trajectory(&d) {
            Ok(t) => t,
            Err(e) => {
                skipped.push(SkippedMethod {
                    method,
                    reason: e.to_string(),
                });
                continue;
            }
        };
        let a: Vec<f64> = traj.acceleration[0]
            .iter()
            .map(|v| v / d.gear_ratio)
            .collect();
        let t = &traj.t;
        let duration = t[t.len() - 1];
        let peak_acceleration = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let remaining = score_of(&|w, z| {
            move_residual(t, &a, w, z) / bang_bang_envelope(displacement, d.move_time, w, z)
        });
        let shaper_vibration_percent = method.shaper().map(|kind| {
            let mut train = vec![(0.0, 1.0)];
            for w in d.all_modes() {
                let s = shaping::shaper(kind, w, d.damping, d.ei_tolerance);
                train = train
                    .iter()
                    .flat_map(|&(t1, a1)| s.iter().map(move |&(t2, a2)| (t1 + t2, a1 * a2)))
                    .collect();
            }
            score_of(&|w, z| shaper_vibration_ratio(&train, w, z))
        });
        let within_caps = req
            .max_peak_acceleration
            .is_none_or(|c| peak_acceleration <= c)
            && req.max_duration.is_none_or(|c| duration <= c);
        rows.push(ScoreRow {
            method,
            rho: method.is_fit().then_some(d.rho),
            remaining_vibration_percent: remaining,
            duration,
            peak_acceleration,
            shaper_vibration_percent,
            within_caps,
        });
    }
    let recommended = rows
        .iter()
        .filter(|r| r.within_caps)
        .min_by(|a, b| {
            a.remaining_vibration_percent
                .total_cmp(&b.remaining_vibration_percent)
                .then(a.duration.total_cmp(&b.duration))
                .then(a.peak_acceleration.total_cmp(&b.peak_acceleration))
        })
        .cloned();
    let klipper_shapers = klipper
        .map(|k| {
            k.shapers
                .iter()
                .map(|(name, f, response)| KlipperShaperScore {
                    name: name.clone(),
                    frequency_hz: *f,
                    remaining_vibration_percent: remaining_vibration(
                        &response
                            .iter()
                            .zip(&psd.frequency_hz)
                            .filter(|(_, f)| **f > 0.0)
                            .map(|(v, _)| *v)
                            .collect::<Vec<_>>(),
                        &power,
                    ),
                })
                .collect()
        })
        .unwrap_or_default();
    Ok(ScoreResult {
        rows,
        recommended,
        skipped,
        damping_ratios,
        modes: design.all_modes(),
        klipper_shapers,
    })
}

/// An identification error, with its field under `identify`.
fn within(parent: &str, e: IdentifyError) -> IdentifyError {
    match e {
        IdentifyError::Field(f @ FieldError::OutOfRange(_)) => {
            IdentifyError::Field(f.within(parent))
        }
        other => other,
    }
}
