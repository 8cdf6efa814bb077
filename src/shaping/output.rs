//! What an answer carries (the `output` member of a request): for a design report, the
//! profile at as many points as a chart draws, the motor trajectories or not, and the
//! design's spectrum and sensitivity from the same solve; for a spectrum or a sensitivity,
//! which of its series (`series`, the same member on every route). The live page asks for
//! all of a slider step in one request this way; the default is the whole answer.

use serde::{Deserialize, Serialize};

use super::{
    DesignRequest, SensitivityRequest, ShapingError, SpectrumRequest, limits, sensitivity, spectrum,
};

/// What a design report carries. Every member is optional: `{}` is the whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// The profile f* evaluated exactly at this many evenly spaced times over the move,
    /// t_k = k T / (N − 1), both ends included, 2..=20001: a curve to draw, independent of
    /// `sample_rate`. Absent: the profile at `sample_rate`, on the trajectory's times.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::integral::option"
    )]
    pub profile_points: Option<usize>,
    /// Include the motor trajectories at `sample_rate` (default true); false leaves the
    /// member out of the report.
    #[serde(default = "yes")]
    pub trajectory: bool,
    /// Include the design's spectrum (`/api/spectrum` of the same design), of these options.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<SpectrumOptions>,
    /// Include the design's sensitivity (`/api/sensitivity` of the same design), of these
    /// options.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<SensitivityOptions>,
}

fn yes() -> bool {
    true
}

impl Default for Output {
    fn default() -> Self {
        Output {
            profile_points: None,
            trajectory: true,
            spectrum: None,
            sensitivity: None,
        }
    }
}

crate::named::named_enum! {
    /// A series of a spectrum (`Spectrum`), by the name of its member.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum SpectrumSeries {
        Omega = "omega",
        Magnitude = "magnitude",
        MagnitudeDb = "magnitude_db",
        BangBangMagnitude = "bang_bang_magnitude",
        BangBangDb = "bang_bang_db",
    }
}

crate::named::named_enum! {
    /// A series of each curve of a sensitivity (`SensitivityCurve`), by the name of its member.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
    pub enum SensitivitySeries {
        Ratio = "ratio",
        Amplitude = "amplitude",
    }
}

/// What a spectrum's answer carries (`POST /api/spectrum`'s `output`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SpectrumOutput {
    /// The series the answer carries, each at most once (absent: all of them; `[]`: none).
    /// `windows` and `move_time` are always there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Vec<SpectrumSeries>>,
}

/// What a sensitivity's answer carries (`POST /api/sensitivity`'s `output`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SensitivityOutput {
    /// The series each curve carries, each at most once (absent: all of them; `[]`: none).
    /// `tolerance` and each curve's `mode`, `damping` and `band` are always there.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Vec<SensitivitySeries>>,
}

/// True if a selection of series (`output.series`; absent is all of them) has `s`.
pub fn selects<S: PartialEq>(series: &Option<Vec<S>>, s: &S) -> bool {
    series.as_ref().is_none_or(|list| list.contains(s))
}

/// A selection names each series at most once; the error names `{field}[i]`, the repeat.
pub fn check_series<S: PartialEq + std::fmt::Display>(
    field: &str,
    series: &Option<Vec<S>>,
) -> Result<(), ShapingError> {
    let Some(list) = series else {
        return Ok(());
    };
    for (i, s) in list.iter().enumerate() {
        if list[..i].contains(s) {
            return Err(ShapingError::invalid(
                format!("{field}[{i}]"),
                format!("{s} again"),
                "each series at most once",
            ));
        }
    }
    Ok(())
}

/// The indices of at most `points` of `n` samples, evenly spaced and both ends included:
/// round(k (n − 1) / (points − 1)) for k = 0..points (each a sample as computed, none
/// interpolated); every index when `n` ≤ `points` or there is no `points`. A simulation's
/// `output.points` thins its series this way.
pub fn thinned(n: usize, points: Option<usize>) -> Vec<usize> {
    match points {
        Some(p) if p >= 2 && n > p => {
            let last = (n - 1) as f64;
            (0..p)
                .map(|k| (k as f64 * last / (p - 1) as f64).round() as usize)
                .collect()
        }
        _ => (0..n).collect(),
    }
}

/// The elements of `values` at `indices`.
pub fn picked(values: &[f64], indices: &[usize]) -> Vec<f64> {
    indices.iter().map(|&i| values[i]).collect()
}

impl SpectrumOutput {
    /// True for the default: every series.
    pub fn is_whole(&self) -> bool {
        self.series.is_none()
    }
}

impl SensitivityOutput {
    /// True for the default: every series.
    pub fn is_whole(&self) -> bool {
        self.series.is_none()
    }
}

/// The options of a spectrum of a design: those of [`SpectrumRequest`] a design takes, with
/// the same defaults and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SpectrumOptions {
    /// Highest frequency (rad/s), (0, 10000].
    #[serde(default = "spectrum::default_omega_max")]
    pub omega_max: f64,
    /// Frequencies from 0 to `omega_max`, 16..=20001.
    #[serde(
        default = "spectrum::default_points",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub points: usize,
    /// The series the spectrum carries, as [`SpectrumOutput::series`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Vec<SpectrumSeries>>,
}

/// The options of a sensitivity of a design: those of [`SensitivityRequest`] but `design`,
/// with the same defaults and limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SensitivityOptions {
    /// Range of ω / ω_design, 0 < ratio_min < ratio_max ≤ 10.
    #[serde(default = "sensitivity::default_ratio_min")]
    pub ratio_min: f64,
    #[serde(default = "sensitivity::default_ratio_max")]
    pub ratio_max: f64,
    /// Ratios in the range, 2..=2001.
    #[serde(
        default = "sensitivity::default_points",
        deserialize_with = "crate::integral::deserialize"
    )]
    pub points: usize,
    /// Damping ratios of the mode, each in [0, 0.9], 1..=8 of them.
    #[serde(default = "sensitivity::default_damping")]
    pub damping: Vec<f64>,
    /// Residual amplitude tolerated (rad of mode displacement per rad moved), > 0.
    #[serde(default = "sensitivity::default_tolerance")]
    pub tolerance: f64,
    /// The series each curve carries, as [`SensitivityOutput::series`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub series: Option<Vec<SensitivitySeries>>,
}

impl SpectrumOptions {
    /// The spectrum request of `design` with these options.
    pub fn request(&self, design: &DesignRequest) -> SpectrumRequest {
        SpectrumRequest {
            design: Some(design.clone()),
            profile: None,
            omega_max: self.omega_max,
            points: self.points,
            modes: None,
            window: None,
            output: SpectrumOutput {
                series: self.series.clone(),
            },
        }
    }
}

impl SensitivityOptions {
    /// The sensitivity request of `design` with these options.
    pub fn request(&self, design: &DesignRequest) -> SensitivityRequest {
        SensitivityRequest {
            design: design.clone(),
            ratio_min: self.ratio_min,
            ratio_max: self.ratio_max,
            points: self.points,
            damping: self.damping.clone(),
            tolerance: self.tolerance,
            output: SensitivityOutput {
                series: self.series.clone(),
            },
        }
    }
}

impl Output {
    /// True for the default: the whole report, nothing added.
    pub fn is_whole(&self) -> bool {
        *self == Output::default()
    }

    /// Check the members that need no design (the spectrum and sensitivity options but
    /// their series are checked with their design); errors name `output.…`.
    pub fn validate(&self) -> Result<(), ShapingError> {
        if let Some(n) = self.profile_points {
            limits::PROFILE_POINTS.check_count("output.profile_points", n)?;
        }
        if let Some(o) = &self.spectrum {
            check_series("output.spectrum.series", &o.series)?;
        }
        if let Some(o) = &self.sensitivity {
            check_series("output.sensitivity.series", &o.series)?;
        }
        Ok(())
    }
}
