//! Modes from a PSD (docs/method.md §7): local maxima above a fraction of the largest and clear of
//! the noise floor, frequency by parabolic interpolation of log power over three bins, damping by
//! the half-power bandwidth, and peaks at an integer multiple of a stronger one flagged as
//! harmonics.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::error::IdentifyError;
use super::limits;
use super::psd::Psd;
use crate::limits::Number;

/// Most modes reported per channel (the design takes at most 8).
pub const MAX_MODES: usize = 8;
/// The half-power band must span this many bins for its damping to count as resolved.
pub const RESOLVED_BINS: f64 = 3.0;
/// A peak must reach this many times the band's median power (10 dB above the noise
/// floor). Welch's estimate of white noise averaged over K segments scatters by about
/// 1/√K, so its highest bin sits within a few dB of the median; without this rule a
/// channel that records only noise (an axis the move does not excite) reports its tallest
/// ripples as modes.
pub const NOISE_FLOOR_RATIO: f64 = 10.0;
/// A mode whose `quality` is below this is flagged `low_quality` and kept out of the merged
/// `modes`: a PSD peak narrower than 0.75 of a bin, or barely above the noise, is a spike
/// of the estimate rather than a mode's shape.
pub const LOW_QUALITY: f64 = 0.25;

/// How peaks are picked; every field has a default.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PeakOptions {
    /// A peak must reach this fraction of the band's largest peak (0.05: 13 dB below the
    /// largest; range and default: [`limits::THRESHOLD`]). It must also stand
    /// [`NOISE_FLOOR_RATIO`] (10 dB) above the band's median power.
    #[serde(default)]
    pub threshold: Option<f64>,
    /// Most modes per channel ([`limits::MAX_MODES_PER_CHANNEL`]).
    #[serde(default, deserialize_with = "crate::integral::option")]
    pub max_modes: Option<usize>,
    /// Lowest frequency searched (Hz); default two bins above DC.
    #[serde(default)]
    pub min_frequency_hz: Option<f64>,
    /// Highest frequency searched (Hz), at most the Nyquist frequency; default Nyquist.
    #[serde(default)]
    pub max_frequency_hz: Option<f64>,
    /// Relative distance from k·f (k = 2..=4) within which a peak counts as a possible
    /// harmonic of a lower one at f ([`limits::HARMONIC_TOLERANCE`]).
    #[serde(default)]
    pub harmonic_tolerance: Option<f64>,
}

/// The checked peak settings for a record at `sample_rate`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeakSettings {
    pub threshold: f64,
    pub max_modes: usize,
    pub min_hz: f64,
    pub max_hz: f64,
    pub harmonic_tolerance: f64,
}

impl PeakOptions {
    pub fn settings(&self, sample_rate: f64) -> Result<PeakSettings, IdentifyError> {
        use limits::*;
        let nyquist = sample_rate / 2.0;
        let threshold = self
            .threshold
            .unwrap_or(const { THRESHOLD.required_default() });
        THRESHOLD.check_field(threshold)?;
        let max_modes = self
            .max_modes
            .unwrap_or(const { MAX_MODES_PER_CHANNEL.required_default() as usize });
        MAX_MODES_PER_CHANNEL.check_count_field(max_modes)?;
        let max_hz = self.max_frequency_hz.unwrap_or(nyquist);
        if MAX_FREQUENCY_HZ.check_field(max_hz).is_err() || max_hz > nyquist {
            return Err(IdentifyError::invalid(
                MAX_FREQUENCY_HZ.field,
                Number(max_hz),
                format!(
                    "a frequency in (0, {}] Hz: the record's Nyquist frequency at its \
                     sample rate of {} Hz (a higher band needs a faster record)",
                    Number(nyquist.min(MAX_FREQUENCY_HZ.max)),
                    Number(sample_rate)
                ),
            ));
        }
        let min_hz = self
            .min_frequency_hz
            .unwrap_or(const { MIN_FREQUENCY_HZ.required_default() });
        FieldLimit {
            max: max_hz,
            ..MIN_FREQUENCY_HZ
        }
        .check_field(min_hz)?;
        if min_hz >= max_hz {
            return Err(IdentifyError::invalid(
                MIN_FREQUENCY_HZ.field,
                Number(min_hz),
                format!("less than peaks.max_frequency_hz = {}", Number(max_hz)),
            ));
        }
        let harmonic_tolerance = self
            .harmonic_tolerance
            .unwrap_or(const { HARMONIC_TOLERANCE.required_default() });
        HARMONIC_TOLERANCE.check_field(harmonic_tolerance)?;
        Ok(PeakSettings {
            threshold,
            max_modes,
            min_hz,
            max_hz,
            harmonic_tolerance,
        })
    }
}

/// How a mode's damping ratio was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum DampingMethod {
    /// Half-power bandwidth spanning at least 3 bins.
    HalfPower,
    /// Half-power bandwidth narrower than 3 bins: the window's own width dominates and
    /// the value is an upper bound. Use a longer segment or a free-decay fit.
    HalfPowerUnresolved,
    /// The matrix-pencil fit of a free decay.
    FreeDecay,
}

/// One identified mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Mode {
    /// Natural frequency ω (rad/s).
    pub omega: f64,
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    /// Relative amplitude, 1 for the channel's strongest mode: √(peak power / largest
    /// peak power) from a PSD, the amplitude at the start of the decay relative to the
    /// largest from a free decay (poles damped past ζ = 0.5 are taken for noise).
    pub amplitude: f64,
    /// Confidence in [0, 1]. PSD: 1 − (median power of the band / peak power), times
    /// min(1, half-power width / 3 bins). Free decay: the fraction of the fitted window's
    /// energy that the fitted modes explain (R²), for the whole fit.
    pub quality: f64,
    pub damping_method: DampingMethod,
    /// Hz of a lower mode of which this one sits at 2, 3 or 4 times the frequency (within
    /// `peaks.harmonic_tolerance`): possibly a harmonic of it (kinematics that square the
    /// motion put one at twice its frequency), not a mode of its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub harmonic_of: Option<f64>,
    /// `quality` below [`LOW_QUALITY`] (0.25): shown, but kept out of the merged `modes`.
    pub low_quality: bool,
}

/// Peaks of `psd` in the band, strongest first, with half-power damping (docs/method.md §7). The
/// frequency is the parabolic refinement of the top three bins, or, where the half-power
/// band spans at least [`RESOLVED_BINS`] bins, a least-squares fit of a mode's |H|² to the
/// whole band (`band_fit`; [`half_power_mode`] of its edges should that fail), since the top
/// of a broad, noisy peak wanders by bins. The half-power relations hold
/// for a mode seen in displacement; in an acceleration PSD of a force-driven mode the f⁴
/// weighting moves a broad peak up by about ζ², so there the damping is approximate and the
/// free-decay fit is the better estimate.
pub fn psd_modes(psd: &Psd, settings: &PeakSettings) -> Vec<Mode> {
    let p = &psd.power;
    let f = &psd.frequency_hz;
    if p.len() < 5 {
        return Vec::new();
    }
    let df = f[1] - f[0];
    let lo = ((settings.min_hz / df).ceil() as usize).max(2);
    let hi = ((settings.max_hz / df).floor() as usize).min(p.len() - 2);
    if lo >= hi {
        return Vec::new();
    }
    let band = &p[lo..=hi];
    let mut sorted = band.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    // The threshold is a fraction of the largest local maximum, not of the band's largest
    // bin: the skirt of a strong mode below the band (or DC leaking past the detrend) makes
    // the band's first bin its largest without being a peak, and would hide every mode in it.
    let mut peaks: Vec<(usize, f64)> = (lo..=hi)
        .filter(|&k| p[k] > p[k - 1] && p[k] >= p[k + 1] && p[k] >= NOISE_FLOOR_RATIO * median)
        .map(|k| (k, p[k]))
        .collect();
    let largest = peaks.iter().map(|&(_, v)| v).fold(0.0, f64::max);
    if largest <= 0.0 {
        return Vec::new();
    }
    peaks.retain(|&(_, v)| v >= settings.threshold * largest);
    peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut modes: Vec<Mode> = Vec::new();
    let mut taken: Vec<(f64, f64)> = Vec::new(); // (lower, upper) half-power edges taken
    for (k, _) in peaks {
        if modes.len() >= settings.max_modes {
            break;
        }
        let (a, b, c) = (
            p[k - 1].max(1e-300).ln(),
            p[k].ln(),
            p[k + 1].max(1e-300).ln(),
        );
        let denom = a - 2.0 * b + c;
        let shift = if denom < 0.0 {
            (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        let fn_hz = (k as f64 + shift) * df;
        let peak_power = (b - 0.25 * (a - c) * shift).exp();
        let half = peak_power / 2.0;
        // A peak inside the half-power band of a stronger one is its side lobe or its
        // noise, not a mode.
        if taken.iter().any(|&(l, u)| fn_hz > l && fn_hz < u) {
            continue;
        }
        let mut left = k;
        while left > 0 && p[left] > half {
            left -= 1;
        }
        let mut right = k;
        while right + 1 < p.len() && p[right] > half {
            right += 1;
        }
        let cross = |i: usize, j: usize| {
            // Linear interpolation of power between bins i (below half) and j (above).
            let u = ((half - p[i]) / (p[j] - p[i])).clamp(0.0, 1.0);
            f[i] + u * (f[j] - f[i])
        };
        let f1 = if p[left] <= half {
            cross(left, left + 1)
        } else {
            f[left]
        };
        let f2 = if p[right] <= half {
            cross(right, right - 1)
        } else {
            f[right]
        };
        // A shoulder of a stronger peak (a noise ripple on its slope) is not a peak.
        if p[left..=right].iter().any(|&v| v > p[k]) {
            continue;
        }
        let width = (f2 - f1).max(df * 0.5);
        let resolved = width >= RESOLVED_BINS * df;
        let (fn_hz, zeta) = if resolved {
            band_fit(f, p, left, right).unwrap_or_else(|| half_power_mode(f1, f2))
        } else {
            (fn_hz, (width / (2.0 * fn_hz)).min(1.0))
        };
        taken.push((f1, f2));
        modes.push(Mode {
            omega: 2.0 * PI * fn_hz,
            frequency_hz: fn_hz,
            damping_ratio: zeta,
            amplitude: (peak_power / largest).sqrt().min(1.0),
            quality: ((1.0 - median / peak_power).max(0.0)
                * (width / (RESOLVED_BINS * df)).min(1.0))
            .clamp(0.0, 1.0),
            damping_method: if resolved {
                DampingMethod::HalfPower
            } else {
                DampingMethod::HalfPowerUnresolved
            },
            harmonic_of: None,
            low_quality: false,
        });
    }
    let strongest = modes.iter().map(|m| m.amplitude).fold(0.0, f64::max);
    for m in &mut modes {
        m.amplitude /= strongest;
        m.low_quality = m.quality < LOW_QUALITY;
    }
    flag_harmonics(&mut modes, settings.harmonic_tolerance);
    modes
}

/// Natural frequency and damping from the half-power frequencies f₁ < f₂ of a mode's
/// |H|² = 1/((f_n² − f²)² + (2ζ f_n f)²): f₁² + f₂² = 2 f_n² (1 − 2ζ²) and
/// f₂² − f₁² = 4ζ√(1 − ζ²) f_n², so with q = (f₂² − f₁²)/(f₂² + f₁²),
/// ζ² = (1 − 1/√(1 + q²))/2 and f_n = √((f₁² + f₂²)/2 / (1 − 2ζ²)). For small ζ this is
/// docs/method.md §7's ζ ≈ (f₂ − f₁)/(2 f_n) about the band's centre; for ζ = 0.1 the centre is
/// 1.5 % below f_n and this is exact.
pub fn half_power_mode(f1: f64, f2: f64) -> (f64, f64) {
    let (a, b) = (f1 * f1, f2 * f2);
    let q = (b - a) / (b + a);
    let zeta2 = (0.5 * (1.0 - 1.0 / (1.0 + q * q).sqrt())).min(0.24);
    (((a + b) / 2.0 / (1.0 - 2.0 * zeta2)).sqrt(), zeta2.sqrt())
}

/// The mode whose |H|² best fits the bins `lo..=hi` (its half-power band): 1/|H|² =
/// (f_n² − f²)² + (2ζ f_n f)² is α f⁴ + β f² + γ up to scale, linear in (α, β, γ), fitted by
/// least squares with each bin weighted by P² (Welch's bins scatter by a fraction of
/// themselves); then f_n⁴ = γ/α and ζ² = (β/α + 2 f_n²)/(4 f_n²). Every bin of the band
/// counts, not only the two where it crosses half power, which is what brings the
/// frequency of a broad, noisy peak within a fraction of a bin. `None` when the fit is not
/// a mode (too few bins, or a non-positive f_n⁴ or ζ²).
fn band_fit(f: &[f64], p: &[f64], lo: usize, hi: usize) -> Option<(f64, f64)> {
    if hi < lo + 3 {
        return None;
    }
    let scale = f[hi];
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for k in lo..=hi {
        if p[k] <= 0.0 {
            continue;
        }
        let x = f[k] / scale;
        let row = nalgebra::Vector3::new(x.powi(4), x * x, 1.0);
        // Residual in 1/P weighted by P: (row·θ − 1/P) P = row·θ P − 1.
        let r = row * p[k];
        ata += r * r.transpose();
        atb += r;
    }
    let theta = ata.lu().solve(&atb)?;
    let (a, b, c) = (theta[0], theta[1], theta[2]);
    if !(a > 0.0 && c > 0.0) {
        return None;
    }
    let fn2 = (c / a).sqrt();
    let zeta2 = (b / a + 2.0 * fn2) / (4.0 * fn2);
    if !(zeta2 > 0.0 && zeta2 < 0.25) {
        return None;
    }
    Some((fn2.sqrt() * scale, zeta2.sqrt()))
}

/// Mark each mode lying within `tolerance` (relative) of k·f, k = 2..=4, of a lower mode
/// at f that is not itself marked: possibly a harmonic of it, whichever is stronger (the
/// squaring kinematics of an arm's end point can put more power at 2f than at f).
pub fn flag_harmonics(modes: &mut [Mode], tolerance: f64) {
    let mut order: Vec<usize> = (0..modes.len()).collect();
    order.sort_by(|&a, &b| modes[a].frequency_hz.total_cmp(&modes[b].frequency_hz));
    for (n, &i) in order.iter().enumerate() {
        let fi = modes[i].frequency_hz;
        let base = order[..n].iter().map(|&j| &modes[j]).find(|m| {
            m.harmonic_of.is_none()
                && (2..=4).any(|k| {
                    let target = k as f64 * m.frequency_hz;
                    (fi - target).abs() <= tolerance * target
                })
        });
        modes[i].harmonic_of = base.map(|m| m.frequency_hz);
    }
}
