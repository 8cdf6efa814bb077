//! Spectra (docs/method.md §3): |A(ω)| of a design's unit-move acceleration command, or of any
//! sampled acceleration profile (exact transform of its piecewise-linear interpolant), with the
//! penalised windows and the depth of the trough in each.

use serde::{Deserialize, Serialize};

use super::command::Shape;
use super::design::window_frequencies;
use super::designer::{Designer, Solver};
use super::output::{SpectrumOutput, SpectrumSeries, check_series, selects};
use super::report::db;
use super::{DesignRequest, ShapingError, defaults, limits};
use crate::limits::{FieldError, Number, Valid};
use crate::progress::Progress;

type C64 = nalgebra::Complex<f64>;

/// A sampled acceleration profile: times (s, strictly increasing) and accelerations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SampledProfile {
    pub t: Vec<f64>,
    pub a: Vec<f64>,
}

/// A spectrum request: a design (`design`) or a sampled profile (`profile`), not both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SpectrumRequest {
    #[serde(default)]
    pub design: Option<DesignRequest>,
    #[serde(default)]
    pub profile: Option<SampledProfile>,
    /// Highest frequency (rad/s), (0, 10000].
    #[serde(default = "default_omega_max")]
    pub omega_max: f64,
    /// Frequencies from 0 to `omega_max`, 16..=20001.
    #[serde(
        default = "default_points",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub points: usize,
    /// Windows for a sampled profile (rad/s; a design uses its own): default the benchmark's.
    #[serde(default)]
    pub modes: Option<Vec<f64>>,
    /// Window half-width for a sampled profile, (0, 0.5].
    #[serde(default)]
    pub window: Option<f64>,
    /// What the answer carries: which series (default all of them).
    #[serde(default, skip_serializing_if = "SpectrumOutput::is_whole")]
    pub output: SpectrumOutput,
}

pub(super) fn default_omega_max() -> f64 {
    60.0
}
pub(super) fn default_points() -> usize {
    1201
}

/// One window of a spectrum and its trough.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SpectrumWindow {
    pub mode: f64,
    pub low: f64,
    pub high: f64,
    /// Mean |A| over the window's penalised frequencies.
    pub mean_magnitude: f64,
    /// Smallest |A| in the window (on a 201-point scan) and where it is.
    pub trough_magnitude: f64,
    pub trough_omega: f64,
    /// 20 log10 (mean |A| / mean |A_bang-bang|) over the window: the attenuation bought.
    pub depth_db: f64,
}

/// |A(ω)| of the unit-move command (or of the posted profile) on 0..omega_max. Each series
/// is there unless the request's `output.series` leaves it out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Spectrum {
    /// rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega: Option<Vec<f64>>,
    /// |A(ω)| ((rad/s²)·s per rad moved, or the posted profile's units × s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnitude: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnitude_db: Option<Vec<f64>>,
    /// The bang-bang of the same move time and displacement, for reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bang_bang_magnitude: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bang_bang_db: Option<Vec<f64>>,
    pub windows: Vec<SpectrumWindow>,
    pub move_time: f64,
}

/// ∫ of the piecewise-linear interpolant of (t, a) times e^{−iωt}, exact.
pub fn sampled_transform(t: &[f64], a: &[f64], omega: f64) -> C64 {
    let i = C64::i();
    let mut sum = C64::from(0.0);
    for k in 0..t.len().saturating_sub(1) {
        let h = t[k + 1] - t[k];
        let m = (a[k + 1] - a[k]) / h;
        let x = omega * h;
        // I0 = ∫₀^h e^{−iωs} ds, I1 = ∫₀^h s e^{−iωs} ds.
        let (i0, i1) = if x.abs() < 1e-2 {
            let mut i0 = C64::from(0.0);
            let mut i1 = C64::from(0.0);
            let mut term = C64::from(1.0); // (−ix)^n / n!
            for n in 0..8 {
                i0 += term / (n as f64 + 1.0);
                i1 += term / (n as f64 + 2.0);
                term *= -i * x / (n as f64 + 1.0);
            }
            (i0 * h, i1 * h * h)
        } else {
            let e = (-i * x).exp();
            let iw = -i * omega;
            ((e - 1.0) / iw, e * h / iw - (e - 1.0) / (iw * iw))
        };
        sum += (-i * omega * t[k]).exp() * (i0 * a[k] + i1 * m);
    }
    sum
}

/// Bounds of a posted profile's times (s) and accelerations: far beyond any machine, and
/// small enough that its double integral stays finite.
pub const PROFILE_TIME_MAX: f64 = 1e6;
pub const PROFILE_ACCELERATION_MAX: f64 = 1e9;
/// Shortest time step of a posted profile (s): a gigahertz sampling, far past any
/// controller; shorter steps make the slopes Δa/Δt, and so the spectrum, overflow.
pub const PROFILE_STEP_MIN: f64 = 1e-9;

/// A posted profile must have matching, finite columns and strictly increasing times.
fn check_profile(p: &SampledProfile) -> Result<(), ShapingError> {
    if p.t.len() != p.a.len() {
        return Err(ShapingError::invalid(
            "profile.a",
            format!("{} samples", p.a.len()),
            format!("as many samples as profile.t ({})", p.t.len()),
        ));
    }
    let samples = limits::PROFILE_SAMPLES;
    if !(samples.min as usize..=samples.max as usize).contains(&p.t.len()) {
        return Err(ShapingError::invalid(
            "profile.t",
            format!("{} samples", p.t.len()),
            format!("{} samples", samples.range()),
        ));
    }
    for (k, (&t, &a)) in p.t.iter().zip(&p.a).enumerate() {
        if !(t.is_finite() && t.abs() <= PROFILE_TIME_MAX)
            || (k > 0 && t - p.t[k - 1] < PROFILE_STEP_MIN)
        {
            return Err(ShapingError::invalid(
                format!("profile.t[{k}]"),
                Number(t),
                format!(
                    "increasing times within ±{} s, at least {} s apart",
                    Number(PROFILE_TIME_MAX),
                    Number(PROFILE_STEP_MIN)
                ),
            ));
        }
        if !(a.is_finite() && a.abs() <= PROFILE_ACCELERATION_MAX) {
            return Err(ShapingError::invalid(
                format!("profile.a[{k}]"),
                Number(a),
                format!("a number within ±{}", Number(PROFILE_ACCELERATION_MAX)),
            ));
        }
    }
    Ok(())
}

/// The spectrum of a design or of a sampled profile (docs/method.md §3), its design solved
/// afresh ([`Designer::spectrum`] with any designer).
pub fn spectrum(req: &SpectrumRequest) -> Result<Spectrum, ShapingError> {
    Solver.spectrum(req, &Progress::new())
}

/// The spectrum of `req`, its design's shape from `shape_of` (called once, with the checked
/// design, only for a design's spectrum), stopping with [`ShapingError::Cancelled`] soon
/// after `progress` is cancelled: it is checked before each frequency, so a long posted
/// profile stops within one transform of it. `shape_of` is a `dyn` closure: this is compiled
/// once, not once per [`super::Designer`] in each crate that calls one.
pub(crate) fn spectrum_of(
    req: &SpectrumRequest,
    shape_of: &mut dyn FnMut(Valid<&DesignRequest>) -> Result<Shape, ShapingError>,
    progress: &Progress,
) -> Result<Spectrum, ShapingError> {
    let go_on = || {
        if progress.is_cancelled() {
            Err(ShapingError::Cancelled)
        } else {
            Ok(())
        }
    };
    limits::OMEGA_MAX.check("omega_max", req.omega_max)?;
    limits::SPECTRUM_POINTS.check("points", req.points as f64)?;
    let series = &req.output.series;
    check_series("output.series", series)?;
    let omega: Vec<f64> = (0..req.points)
        .map(|k| req.omega_max * k as f64 / (req.points - 1) as f64)
        .collect();
    type Magnitude = Box<dyn Fn(f64) -> f64>;
    let (magnitude_of, bang_bang_of, modes, window, k, move_time): (
        Magnitude,
        Magnitude,
        Vec<f64>,
        f64,
        usize,
        f64,
    ) = match (&req.design, &req.profile) {
        (Some(d), None) => {
            if req.modes.is_some() || req.window.is_some() {
                let field = if req.modes.is_some() {
                    "modes"
                } else {
                    "window"
                };
                return Err(ShapingError::invalid(
                    field,
                    "set",
                    "no value with a design (it uses design.modes and design.window)",
                ));
            }
            let shape = shape_of(Valid::new(d)?)?;
            let t = d.move_time;
            let bb = Shape::bang_bang();
            (
                Box::new(move |w| 4.0 / t * shape.magnitude(w * t)),
                Box::new(move |w| 4.0 / t * bb.magnitude(w * t)),
                d.all_modes(),
                d.window,
                d.window_points,
                t,
            )
        }
        (None, Some(p)) => {
            check_profile(p)?;
            let modes = req.modes.clone().unwrap_or_else(defaults::mode_list);
            limits::MODES.check_count("modes", modes.len())?;
            for (n, &m) in modes.iter().enumerate() {
                limits::MODE.check(&format!("modes[{n}]"), m)?;
            }
            let window = req.window.unwrap_or(defaults::window());
            limits::WINDOW.check("window", window)?;
            // The reference bang-bang moves as far, in the same time.
            let t0 = p.t[0];
            let duration = p.t[p.t.len() - 1] - t0;
            let (mut v, mut x) = (0.0, 0.0);
            for k in 0..p.t.len() - 1 {
                let h = p.t[k + 1] - p.t[k];
                x += v * h + h * h * (2.0 * p.a[k] + p.a[k + 1]) / 6.0;
                v += h * (p.a[k] + p.a[k + 1]) / 2.0;
            }
            let accel = 4.0 * x / (duration * duration);
            let bb = Shape::bang_bang();
            let (tt, aa) = (p.t.clone(), p.a.clone());
            (
                Box::new(move |w| sampled_transform(&tt, &aa, w).norm()),
                Box::new(move |w| accel.abs() * duration * bb.magnitude(w * duration)),
                modes,
                window,
                defaults::window_points(),
                duration,
            )
        }
        _ => {
            let given: Vec<&str> = [
                ("design", req.design.is_some()),
                ("profile", req.profile.is_some()),
            ]
            .into_iter()
            .filter_map(|(n, g)| g.then_some(n))
            .collect();
            return Err(ShapingError::Field(FieldError::Rule {
                field: "design".into(),
                message: crate::limits::one_of(
                    &[
                        ("design", "a design request"),
                        ("profile", "a sampled profile"),
                    ],
                    &given,
                ),
            }));
        }
    };
    // Only the series asked for are computed (a dB series needs its magnitude).
    use SpectrumSeries::*;
    let wants = |s| selects(series, &s);
    let magnitude = if wants(Magnitude) || wants(MagnitudeDb) {
        omega
            .iter()
            .map(|&w| go_on().map(|()| magnitude_of(w)))
            .collect::<Result<Vec<f64>, _>>()?
    } else {
        Vec::new()
    };
    let bang_bang_magnitude: Vec<f64> = if wants(BangBangMagnitude) || wants(BangBangDb) {
        omega.iter().map(|&w| bang_bang_of(w)).collect()
    } else {
        Vec::new()
    };
    let windows = modes
        .iter()
        .zip(window_frequencies(&modes, window, k))
        .map(|(&mode, omegas)| {
            go_on()?;
            let mean = |f: &dyn Fn(f64) -> f64| {
                omegas.iter().map(|&w| f(w)).sum::<f64>() / omegas.len() as f64
            };
            let mean_magnitude = mean(&*magnitude_of);
            let bb_mean = mean(&*bang_bang_of);
            let (lo, hi) = (mode * (1.0 - window), mode * (1.0 + window));
            let (trough_omega, trough_magnitude) = (0..=200)
                .map(|i| {
                    let w = lo + (hi - lo) * i as f64 / 200.0;
                    (w, magnitude_of(w))
                })
                .fold(
                    (lo, f64::INFINITY),
                    |best, p| if p.1 < best.1 { p } else { best },
                );
            Ok(SpectrumWindow {
                mode,
                low: lo,
                high: hi,
                mean_magnitude,
                trough_magnitude,
                trough_omega,
                depth_db: db(mean_magnitude) - db(bb_mean),
            })
        })
        .collect::<Result<Vec<_>, ShapingError>>()?;
    let in_db = |m: &[f64]| m.iter().map(|&m| db(m)).collect::<Vec<f64>>();
    Ok(Spectrum {
        magnitude_db: wants(MagnitudeDb).then(|| in_db(&magnitude)),
        bang_bang_db: wants(BangBangDb).then(|| in_db(&bang_bang_magnitude)),
        omega: wants(Omega).then_some(omega),
        magnitude: wants(Magnitude).then_some(magnitude),
        bang_bang_magnitude: wants(BangBangMagnitude).then_some(bang_bang_magnitude),
        windows,
        move_time,
    })
}
