//! Robustness (docs/method.md §5): the residual vibration a command leaves in a single mode of
//! frequency ω and damping ζ, after the command ends, against ω / ω_design — the
//! input-shaping community's sensitivity curve — and the band where it stays under a tolerance.

use serde::{Deserialize, Serialize};

use super::command::Shape;
use super::designer::{Designer, Solver};
use super::output::{SensitivityOutput, SensitivitySeries, check_series, selects};
use super::{DesignRequest, ShapingError, limits};
use crate::limits::Valid;
use crate::progress::Progress;

type C64 = nalgebra::Complex<f64>;

/// A sensitivity request: the command, the frequency-ratio range, the dampings, the tolerance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SensitivityRequest {
    pub design: DesignRequest,
    /// Range of ω / ω_design, 0 < ratio_min < ratio_max ≤ 10.
    #[serde(default = "default_ratio_min")]
    pub ratio_min: f64,
    #[serde(default = "default_ratio_max")]
    pub ratio_max: f64,
    /// Ratios in the range, 2..=2001.
    #[serde(
        default = "default_points",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub points: usize,
    /// Damping ratios of the mode, each in [0, 0.9], 1..=8 of them.
    #[serde(default = "default_damping")]
    pub damping: Vec<f64>,
    /// Residual amplitude tolerated (rad of mode displacement per rad moved), > 0.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// What the answer carries: which series of each curve (default all of them).
    #[serde(default, skip_serializing_if = "SensitivityOutput::is_whole")]
    pub output: SensitivityOutput,
}

pub(super) fn default_ratio_min() -> f64 {
    0.5
}
pub(super) fn default_ratio_max() -> f64 {
    1.5
}
pub(super) fn default_points() -> usize {
    201
}
pub(super) fn default_damping() -> Vec<f64> {
    vec![0.0, 0.05, 0.1]
}
pub(super) fn default_tolerance() -> f64 {
    0.01
}

/// Where a curve stays at or under the tolerance, around ratio 1 (None if it does not at 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Band {
    pub low: f64,
    pub high: f64,
    pub width: f64,
    /// True if the band reaches an end of the ratio range (so it may be wider).
    pub clipped: bool,
}

/// One (mode, damping) curve. Each series is there unless the request's `output.series`
/// leaves it out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SensitivityCurve {
    /// ω_design (rad/s): one of the design's modes.
    pub mode: f64,
    pub damping: f64,
    /// ω / ω_design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio: Option<Vec<f64>>,
    /// Residual amplitude (rad per rad moved).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<Vec<f64>>,
    pub band: Option<Band>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Sensitivity {
    pub tolerance: f64,
    pub curves: Vec<SensitivityCurve>,
}

/// Largest ζωT at which the sensitivity takes e^{−ζωT} and Ĝ((ω_d + iζω)T) as a product:
/// Ĝ grows like e^{ζωT} and is finite to about 709, and the product is cheaper than the
/// decayed forms (1.2× on the ramped sinusoid, 1.5× on the versine for the page's
/// sensitivity: `cargo bench --bench shaping -- sensitivity`).
const PRODUCT_DECAY_MAX: f64 = 600.0;

/// Residual amplitude of x'' + 2ζωx' + ω²x = −a(t) after a unit move of duration T:
/// (1/ω_d)|∫₀ᵀ a(t) e^{−ζω(T−t)} e^{iω_d t} dt| = (4/(T ω_d)) e^{−ζωT} |Ĝ((ω_d + iζω)T)|,
/// the command's transform at a complex frequency (docs/method.md §5; a is real, so the conjugate
/// frequency gives the same modulus, on the side where the closed forms are regularised).
/// Past [`PRODUCT_DECAY_MAX`], e^{−ζωT} Ĝ is taken together
/// ([`Shape::decayed_transform`](super::command::Shape::decayed_transform)), so that any
/// ζωT is finite.
pub(crate) fn residual_amplitude(
    shape: &super::command::Shape,
    move_time: f64,
    omega: f64,
    zeta: f64,
) -> f64 {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let w = C64::new(wd, zeta * omega) * move_time;
    let decayed = if w.im <= PRODUCT_DECAY_MAX {
        (-w.im).exp() * shape.transform(w)
    } else {
        shape.decayed_transform(w)
    };
    4.0 / (move_time * wd) * decayed.norm()
}

fn band(ratio: &[f64], amp: &[f64], tol: f64) -> Option<Band> {
    let centre = ratio
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - 1.0).abs().total_cmp(&(b.1 - 1.0).abs()))?
        .0;
    if amp[centre] > tol {
        return None;
    }
    let cross = |i: usize, j: usize| {
        // Linear interpolation of the crossing between ratio[i] (≤ tol) and ratio[j] (> tol).
        ratio[i] + (ratio[j] - ratio[i]) * (tol - amp[i]) / (amp[j] - amp[i])
    };
    let mut lo = centre;
    while lo > 0 && amp[lo - 1] <= tol {
        lo -= 1;
    }
    let mut hi = centre;
    while hi + 1 < amp.len() && amp[hi + 1] <= tol {
        hi += 1;
    }
    let low = if lo == 0 { ratio[0] } else { cross(lo, lo - 1) };
    let high = if hi + 1 == amp.len() {
        ratio[hi]
    } else {
        cross(hi, hi + 1)
    };
    Some(Band {
        low,
        high,
        width: high - low,
        clipped: lo == 0 || hi + 1 == amp.len(),
    })
}

/// The sensitivity curves of a design or comparator, one per (mode, damping), its design
/// solved afresh ([`Designer::sensitivity`] with any designer).
pub fn sensitivity(req: &SensitivityRequest) -> Result<Sensitivity, ShapingError> {
    Solver.sensitivity(req, &Progress::new())
}

/// The sensitivity of `req`, its design's shape from `shape_of` (called once, with the
/// checked design), stopping with [`ShapingError::Cancelled`] soon after `progress` is
/// cancelled: in the design's solve, or between curves. `shape_of` is a `dyn` closure: this
/// is compiled once, not once per [`Designer`] in each crate that calls one.
pub(crate) fn sensitivity_of(
    req: &SensitivityRequest,
    shape_of: &mut dyn FnMut(Valid<&DesignRequest>) -> Result<Shape, ShapingError>,
    progress: &Progress,
) -> Result<Sensitivity, ShapingError> {
    let d = Valid::new(&req.design)?;
    let min_ok = limits::RATIO_MIN.check("ratio_min", req.ratio_min).is_ok();
    let ok = min_ok
        && limits::RATIO_MAX.check("ratio_max", req.ratio_max).is_ok()
        && req.ratio_min < req.ratio_max;
    if !ok {
        let field = if min_ok { "ratio_max" } else { "ratio_min" };
        return Err(ShapingError::invalid(
            field,
            format!("[{}, {}]", req.ratio_min, req.ratio_max),
            format!(
                "{} ≤ ratio_min < ratio_max ≤ {}",
                limits::RATIO_MIN.min,
                limits::RATIO_MAX.max
            ),
        ));
    }
    limits::SENSITIVITY_POINTS.check("points", req.points as f64)?;
    limits::DAMPINGS.check_count("damping", req.damping.len())?;
    let modes = d.all_modes();
    for (i, &z) in req.damping.iter().enumerate() {
        limits::DAMPING_RATIO.check(&format!("damping[{i}]"), z)?;
    }
    limits::TOLERANCE.check("tolerance", req.tolerance)?;
    let series = &req.output.series;
    check_series("output.series", series)?;
    let shape = shape_of(d)?;
    let ratio: Vec<f64> = (0..req.points)
        .map(|k| {
            req.ratio_min + (req.ratio_max - req.ratio_min) * k as f64 / (req.points - 1) as f64
        })
        .collect();
    let mut curves = Vec::new();
    for &mode in &modes {
        for &zeta in &req.damping {
            if progress.is_cancelled() {
                return Err(ShapingError::Cancelled);
            }
            let amplitude: Vec<f64> = ratio
                .iter()
                .map(|r| residual_amplitude(&shape, d.move_time, r * mode, zeta))
                .collect();
            curves.push(SensitivityCurve {
                mode,
                damping: zeta,
                band: band(&ratio, &amplitude, req.tolerance),
                ratio: selects(series, &SensitivitySeries::Ratio).then(|| ratio.clone()),
                amplitude: selects(series, &SensitivitySeries::Amplitude).then_some(amplitude),
            });
        }
    }
    Ok(Sensitivity {
        tolerance: req.tolerance,
        curves,
    })
}
