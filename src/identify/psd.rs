//! The power spectral density by Welch's method (docs/method.md §7): overlapping segments, each
//! detrended and windowed, |FFT|² averaged and scaled to a one-sided density.

use std::f64::consts::PI;

use realfft::RealFftPlanner;
use serde::{Deserialize, Serialize};

use super::error::IdentifyError;
use super::limits;

/// Shortest and longest Welch segment (samples).
pub const SEGMENT_MIN: usize = 16;
pub const SEGMENT_MAX: usize = 1 << 20;
/// Largest segment overlap (a fraction of the segment).
pub const OVERLAP_MAX: f64 = 0.95;

/// The taper applied to each segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum WelchWindow {
    /// 0.5 − 0.5 cos(2πk/n) (periodic), docs/method.md §7's default.
    #[default]
    Hann,
    /// 0.54 − 0.46 cos(2πk/n).
    Hamming,
    /// 0.42 − 0.5 cos(2πk/n) + 0.08 cos(4πk/n).
    Blackman,
    /// Kaiser with β = 6, the window Klipper's `shaper_calibrate.py` uses.
    Kaiser,
    /// No taper.
    Rectangular,
}

/// What is removed from each segment before the window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Detrend {
    #[default]
    Mean,
    Linear,
    None,
}

/// Welch's settings; every field has a default.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct WelchOptions {
    /// Segment length n (samples), at most the record. Default: the power of two nearest
    /// one second of samples, halved until the record holds at least 4 segments (range:
    /// [`limits::SEGMENT`]).
    #[serde(default, deserialize_with = "crate::integral::option")]
    pub segment: Option<usize>,
    /// Overlap of consecutive segments, a fraction of the segment ([`limits::OVERLAP`]).
    #[serde(default)]
    pub overlap: Option<f64>,
    #[serde(default)]
    pub window: WelchWindow,
    #[serde(default)]
    pub detrend: Detrend,
}

impl WelchOptions {
    /// The segment length for `samples` at `sample_rate`, checked.
    pub fn segment_for(&self, samples: usize, sample_rate: f64) -> Result<usize, IdentifyError> {
        match self.segment {
            Some(n) => {
                limits::SEGMENT.check_count_field(n)?;
                Ok(n)
            }
            None => {
                let second = sample_rate.round().clamp(1.0, SEGMENT_MAX as f64) as usize;
                let mut n = second.next_power_of_two();
                if n - second > second - n / 2 {
                    n /= 2;
                }
                while n > SEGMENT_MIN && n * 4 > samples {
                    n /= 2;
                }
                Ok(n.max(SEGMENT_MIN))
            }
        }
    }

    pub fn overlap(&self) -> Result<f64, IdentifyError> {
        let v = self
            .overlap
            .unwrap_or(const { limits::OVERLAP.required_default() });
        limits::OVERLAP.check_field(v)?;
        Ok(v)
    }
}

/// A one-sided PSD: `power[k]` ((m/s²)²/Hz) at `frequency_hz[k] = k f_s / n`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct Psd {
    pub frequency_hz: Vec<f64>,
    pub power: Vec<f64>,
}

/// The window's samples.
pub fn window(kind: WelchWindow, n: usize) -> Vec<f64> {
    let x = |k: usize| 2.0 * PI * k as f64 / n as f64;
    (0..n)
        .map(|k| match kind {
            WelchWindow::Hann => 0.5 - 0.5 * x(k).cos(),
            WelchWindow::Hamming => 0.54 - 0.46 * x(k).cos(),
            WelchWindow::Blackman => 0.42 - 0.5 * x(k).cos() + 0.08 * (2.0 * x(k)).cos(),
            WelchWindow::Kaiser => {
                let beta = 6.0;
                let r = 2.0 * k as f64 / (n - 1).max(1) as f64 - 1.0;
                bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / bessel_i0(beta)
            }
            WelchWindow::Rectangular => 1.0,
        })
        .collect()
}

/// The modified Bessel function I₀ by its power series (converges fast for |x| ≤ 20).
fn bessel_i0(x: f64) -> f64 {
    let (mut sum, mut term) = (1.0, 1.0);
    let q = x * x / 4.0;
    for k in 1..60 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

/// Welch's PSD of `x` sampled at `sample_rate` with segments of `segment` samples
/// (docs/method.md §7): P(f_k) = 2 ⟨|FFT(w·(x − trend))_k|²⟩ / (f_s Σw²), not doubled at DC and
/// at the Nyquist bin. Parseval: Σ_k P_k f_s/n equals the mean square of the windowed,
/// detrended segments over the mean square of the window.
pub fn welch(
    x: &[f64],
    sample_rate: f64,
    segment: usize,
    overlap: f64,
    kind: WelchWindow,
    detrend: Detrend,
) -> Psd {
    let n = segment;
    let w = window(kind, n);
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let hop = ((n as f64 * (1.0 - overlap)).round() as usize).max(1);
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut input = fft.make_input_vec();
    let mut spectrum = fft.make_output_vec();
    let bins = n / 2 + 1;
    let mut power = vec![0.0; bins];
    let mut count = 0usize;
    let mut start = 0;
    // Linear trend: least squares over k = 0..n (centred, so the two terms decouple).
    let kc = (n as f64 - 1.0) / 2.0;
    let skk: f64 = (0..n).map(|k| (k as f64 - kc).powi(2)).sum();
    while start + n <= x.len() {
        let seg = &x[start..start + n];
        let mean = seg.iter().sum::<f64>() / n as f64;
        let slope = match detrend {
            Detrend::Linear => {
                seg.iter()
                    .enumerate()
                    .map(|(k, v)| (k as f64 - kc) * v)
                    .sum::<f64>()
                    / skk
            }
            _ => 0.0,
        };
        for (k, v) in input.iter_mut().enumerate() {
            let trend = match detrend {
                Detrend::None => 0.0,
                Detrend::Mean => mean,
                Detrend::Linear => mean + slope * (k as f64 - kc),
            };
            *v = (seg[k] - trend) * w[k];
        }
        // The lengths come from the plan, so the transform cannot fail.
        fft.process(&mut input, &mut spectrum)
            .expect("realfft buffers sized by their own plan");
        for (p, c) in power.iter_mut().zip(&spectrum) {
            *p += c.norm_sqr();
        }
        count += 1;
        start += hop;
    }
    let scale = 1.0 / (sample_rate * w2 * count.max(1) as f64);
    for (k, p) in power.iter_mut().enumerate() {
        let one_sided = if k == 0 || (n % 2 == 0 && k == bins - 1) {
            1.0
        } else {
            2.0
        };
        *p *= scale * one_sided;
    }
    Psd {
        frequency_hz: (0..bins)
            .map(|k| k as f64 * sample_rate / n as f64)
            .collect(),
        power,
    }
}
