//! Identification of a machine from a measured acceleration record (docs/method.md §7): the record
//! (JSON channels or a CSV: Klipper's raw accelerometer format, cmdshape's simulation CSV,
//! or chosen columns), put on a uniform grid when its timestamps jitter; the Welch PSD of
//! each channel; its modes (frequency, damping, relative amplitude, quality), from the PSD
//! peaks or, for a free decay, from a matrix-pencil fit; and peaks at integer multiples of
//! a stronger one flagged as possible harmonics. Pure and synchronous, like [`crate::shaping`].
//!
//! Start at [`identify`]: an [`IdentifyRequest`] in, an [`IdentifyResult`] out; its
//! top-level `modes` (rad/s) and `damping` paste into a design request or a modal plant.
//! [`score`] rates commands on a measured spectrum by Klipper's remaining vibration.
//!
//! - `record`: reading and resampling records.
//! - `psd`: Welch's method.
//! - `peaks`: PSD peaks, half-power damping, harmonics.
//! - `pencil`: the matrix-pencil free-decay fit.
//! - `score`: remaining vibration on a PSD, the classic shapers' vibration ratio.

pub mod decay;
mod error;
pub mod limits;
mod peaks;
mod pencil;
mod psd;
mod record;
mod score;

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

pub use decay::{ChannelDecay, DecayVerdict, DecayWindow};
pub use error::IdentifyError;
pub use peaks::{
    DampingMethod, Mode, PeakOptions, PeakSettings, flag_harmonics, half_power_mode, psd_modes,
};
pub use pencil::{PencilFit, Pole, matrix_pencil};
pub use psd::{Detrend, Psd, WelchOptions, WelchWindow, welch};
pub use record::{Channel, CsvColumns, RawRecord, Record, RecordFormat, Sampling, Units};
pub use score::{
    BINS_MAX, KLIPPER_DAMPING_RATIOS, KlipperPsd, KlipperShaperScore, ScoreRequest, ScoreResult,
    ScoreRow, SkippedMethod, move_residual, parse_klipper_psd, remaining_vibration, score,
    shaper_vibration_ratio,
};

use crate::limits::{FieldError, Number};

/// Whether a channel is fitted as a free decay (docs/identify.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum FreeDecayMode {
    /// Look for one: each impulse (a tap) whose ringing decays, or a record that damped
    /// sinusoids explain (the ringing after a move), is fitted; else the PSD peaks. The
    /// default without `free_decay`.
    #[default]
    Auto,
    /// Fit from `start` whatever the envelope (taps after it still fitted one by one): the
    /// default when `free_decay` is given without `mode`.
    Fit,
    /// The PSD peaks only.
    Off,
}

/// The free-decay part of a record and how to fit it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct FreeDecayOptions {
    /// `auto`, `fit` (the default when `free_decay` is given) or `off`.
    #[serde(default)]
    pub mode: Option<FreeDecayMode>,
    /// Where the free decay starts: seconds from the record's first sample (0 = its start)
    /// when within [0, the record's duration], else a time on the record's own clock within
    /// the record (Klipper's timestamps). Default 0.
    #[serde(default)]
    pub start: Option<f64>,
    /// Most poles fitted (conjugate pairs count twice); default 2·peaks.max_modes + 4
    /// ([`limits::FREE_DECAY_ORDER`]). The fit keeps as many as stand above the noise.
    #[serde(default, deserialize_with = "crate::integral::option")]
    pub order: Option<usize>,
}

/// How `free_decay.start` was read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum StartClock {
    /// Seconds from the record's first sample (a value within [0, duration]).
    FromFirstSample,
    /// A time on the record's clock (a value outside [0, duration] but within the record).
    RecordClock,
}

/// What the free-decay search did, over all channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FreeDecaySummary {
    pub mode: FreeDecayMode,
    /// The start used, in seconds from the record's first sample and on the record's clock.
    pub start_s: f64,
    pub start_time: f64,
    pub start_read_as: StartClock,
    /// Channels whose modes come from a free-decay fit.
    pub fitted: Vec<String>,
}

/// An identification request: a record, exactly one of `t` + `a` and `csv`, and how to
/// analyse it. Every setting has a default.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct IdentifyRequest {
    /// Sample times (s), strictly increasing; jitter is resampled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t: Option<Vec<f64>>,
    /// Accelerations, one list per channel, as long as `t`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a: Option<Vec<Vec<f64>>>,
    /// Channel names for `a` (default `a0`, `a1`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub names: Option<Vec<String>>,
    /// A CSV record (Klipper's raw accelerometer CSV, cmdshape's simulation CSV, or any
    /// CSV with a time column).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv: Option<String>,
    /// The CSV's time column (default: `time`, `t`, `t_s` or `time_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_column: Option<String>,
    /// The CSV's acceleration columns (default: Klipper's three axes, cmdshape's
    /// end-effector acceleration, or every other column).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<String>>,
    /// Units of the accelerations (default: mm_s2 for Klipper's CSV, else m_s2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<Units>,
    #[serde(default)]
    pub welch: WelchOptions,
    #[serde(default)]
    pub peaks: PeakOptions,
    /// Fit the record (from `start`) as a free decay: damping far better than the
    /// half-power width, and frequencies finer than the PSD's bins. Absent: `mode` `auto`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free_decay: Option<FreeDecayOptions>,
}

/// One channel's spectrum and modes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ChannelResult {
    pub name: String,
    /// Uniform sample rate analysed (Hz).
    pub sample_rate: f64,
    pub psd: Psd,
    /// Strongest first.
    pub modes: Vec<Mode>,
    /// Whether the modes come from a free-decay fit, why, and the windows fitted.
    pub free_decay: ChannelDecay,
}

/// What an identification returns; every number is finite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct IdentifyResult {
    pub channels: Vec<ChannelResult>,
    /// Mode frequencies ω (rad/s), ascending: every channel's modes that are not flagged
    /// as harmonics or `low_quality`, those within 2 % of a stronger one merged; at most 8.
    pub modes: Vec<f64>,
    /// Damping ratio of each of `modes`.
    pub damping: Vec<f64>,
    /// The sum of the channels' PSDs ((m/s²)²/Hz), as Klipper's `psd_xyz`.
    pub psd_sum: Psd,
    pub sampling: Sampling,
    pub format: RecordFormat,
    /// Unit of every acceleration in the result.
    pub units: Units,
    /// The segment length (samples) and overlap used.
    pub segment: usize,
    pub overlap: f64,
    /// The lowest frequency (Hz) a PSD peak can have at this segment: two bins,
    /// 2 f_s / segment. Slower modes need a longer `welch.segment` or a free-decay fit.
    pub lowest_resolved_hz: f64,
    pub free_decay: FreeDecaySummary,
    /// Plain statements about the answer: constant channels, power below
    /// `lowest_resolved_hz` and what to set, free decays found.
    pub notes: Vec<String>,
}

/// Identify the modes of a record (docs/method.md §7).
pub fn identify(req: &IdentifyRequest) -> Result<IdentifyResult, IdentifyError> {
    let raw = match (&req.t, &req.a, &req.csv) {
        (Some(t), Some(a), None) => RawRecord::from_json(
            t.clone(),
            a.clone(),
            req.names.clone(),
            req.units.unwrap_or(Units::MetresPerSecond2),
        )?,
        (None, None, Some(csv)) => RawRecord::from_csv(
            csv,
            &CsvColumns {
                time: req.time_column.clone(),
                channels: req.columns.clone(),
                units: req.units,
            },
        )?,
        (Some(_), None, None) => {
            return Err(IdentifyError::Field(FieldError::Rule {
                field: "a".into(),
                message: "expected a (a list of channels) beside t; got t alone".into(),
            }));
        }
        (None, Some(_), None) => {
            return Err(IdentifyError::Field(FieldError::Rule {
                field: "t".into(),
                message: "expected t (sample times) beside a; got a alone".into(),
            }));
        }
        _ => {
            let given: Vec<&str> = [
                ("t and a", req.t.is_some() || req.a.is_some()),
                ("csv", req.csv.is_some()),
            ]
            .into_iter()
            .filter_map(|(n, g)| g.then_some(n))
            .collect();
            return Err(IdentifyError::Field(FieldError::Rule {
                field: "t".into(),
                message: crate::limits::one_of(
                    &[("t and a", "JSON channels"), ("csv", "a CSV record")],
                    &given,
                ),
            }));
        }
    };
    let format = raw.format;
    let (record, sampling) = raw.uniform(2)?;
    let fs = record.sample_rate;
    let samples = record.len();
    let segment = req.welch.segment_for(samples, fs)?;
    if samples < segment {
        return Err(IdentifyError::invalid(
            "welch.segment",
            segment,
            format!("at most the record's {samples} samples: fewer samples than one Welch segment"),
        ));
    }
    let overlap = req.welch.overlap()?;
    let settings = req.peaks.settings(fs)?;
    let options = req.free_decay.clone().unwrap_or_default();
    let mode = options.mode.unwrap_or(if req.free_decay.is_some() {
        FreeDecayMode::Fit
    } else {
        FreeDecayMode::Auto
    });
    if mode != FreeDecayMode::Fit {
        check_band_floor(req.peaks.min_frequency_hz, fs, segment)?;
    }
    let (first, start_read_as) = decay_start(options.start, &record)?;
    let order = options.order.unwrap_or(2 * settings.max_modes + 4);
    limits::FREE_DECAY_ORDER.check_count_field(order)?;
    let needed = 3 * (order + 2);
    if mode == FreeDecayMode::Fit && samples - first < needed {
        return Err(IdentifyError::invalid(
            limits::FREE_DECAY_START.field,
            Number(first as f64 / fs),
            format!(
                "a start leaving at least {needed} samples of free decay for {order} poles \
                 (it leaves {})",
                samples - first
            ),
        ));
    }
    let lowest_resolved_hz = 2.0 * fs / segment as f64;
    let mut notes = Vec::new();
    let mut channels = Vec::with_capacity(record.channels.len());
    for channel in &record.channels {
        let psd = welch(
            &channel.a,
            fs,
            segment,
            overlap,
            req.welch.window,
            req.welch.detrend,
        );
        if decay::is_constant(&channel.a) {
            notes.push(format!(
                "{} is constant ({} m/s²): no mode",
                channel.name,
                Number(channel.a[0])
            ));
            channels.push(ChannelResult {
                name: channel.name.clone(),
                sample_rate: fs,
                psd,
                modes: Vec::new(),
                free_decay: ChannelDecay {
                    fitted: false,
                    verdict: DecayVerdict::Constant,
                    windows: Vec::new(),
                },
            });
            continue;
        }
        let psd_peaks = peaks::psd_modes(&psd, &settings);
        let (modes, free_decay) = match mode {
            FreeDecayMode::Off => (
                psd_peaks,
                ChannelDecay {
                    fitted: false,
                    verdict: DecayVerdict::Off,
                    windows: Vec::new(),
                },
            ),
            _ => channel_decay(
                &channel.a[first..],
                first as f64 / fs,
                fs,
                order,
                mode,
                &settings,
                psd_peaks,
            ),
        };
        if let Some(note) = low_power_note(&channel.name, &psd, lowest_resolved_hz, segment, fs) {
            notes.push(note);
        }
        if free_decay.fitted {
            notes.push(format!(
                "{}: modes from a free-decay fit of {} window{} ({})",
                channel.name,
                free_decay.windows.len(),
                if free_decay.windows.len() == 1 {
                    ""
                } else {
                    "s"
                },
                match free_decay.verdict {
                    DecayVerdict::DecayDetected => "an impulse whose ringing decays",
                    DecayVerdict::RingingDetected => "a ringing that damped sinusoids explain",
                    _ => "as asked",
                }
            ));
        } else if let Some(r2) = free_decay
            .windows
            .iter()
            .filter_map(|w| w.r_squared)
            .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.max(r))))
        {
            // Fitted, and not taken: say what the fit explained and how to take it anyway.
            notes.push(format!(
                "{}: a free-decay fit explains R² = {r2:.2} of the record's energy, below the \
                 {} a ringing without an onset needs (or the fit did not decay): no mode \
                 taken from it; free_decay.mode = fit takes its modes",
                channel.name,
                decay::RINGING_MIN_R2
            ));
        }
        channels.push(ChannelResult {
            name: channel.name.clone(),
            sample_rate: fs,
            psd,
            modes,
            free_decay,
        });
    }
    let (modes, damping) = merged_modes(&channels);
    let mut psd_sum = channels[0].psd.clone();
    for c in &channels[1..] {
        for (s, p) in psd_sum.power.iter_mut().zip(&c.psd.power) {
            *s += p;
        }
    }
    let start_s = first as f64 / fs;
    Ok(IdentifyResult {
        free_decay: FreeDecaySummary {
            mode,
            start_s,
            start_time: record.start + start_s,
            start_read_as,
            fitted: channels
                .iter()
                .filter(|c| c.free_decay.fitted)
                .map(|c| c.name.clone())
                .collect(),
        },
        channels,
        modes,
        damping,
        psd_sum,
        sampling,
        format,
        units: Units::MetresPerSecond2,
        segment,
        overlap,
        lowest_resolved_hz,
        notes,
    })
}

/// A note when most of a channel's power (above DC) lies below `lowest_hz`, where no PSD
/// peak can be found: the segment that would resolve it, and the free-decay fit.
fn low_power_note(
    name: &str,
    psd: &Psd,
    lowest_hz: f64,
    segment: usize,
    fs: f64,
) -> Option<String> {
    let total: f64 = psd.power[1..].iter().sum();
    let low: f64 = psd
        .frequency_hz
        .iter()
        .zip(&psd.power)
        .skip(1)
        .filter(|(f, _)| **f < lowest_hz)
        .map(|(_, p)| p)
        .sum();
    (total > 0.0 && low > 0.5 * total).then(|| {
        format!(
            "{name}: most of its power lies below {} Hz, the lowest frequency a PSD peak can \
             have at welch.segment = {segment} ({:.4} Hz a bin at {:.1} Hz): a mode at f Hz \
             needs welch.segment ≥ 2·{:.1}/f samples (and a record as long), or a free-decay \
             fit (free_decay.mode = fit)",
            (lowest_hz * 1e3).round() / 1e3,
            fs / segment as f64,
            fs,
            fs,
        )
    })
}

/// `free_decay.start` as a first sample: seconds from the record's first sample when within
/// [0, duration], else a time on the record's clock within it.
fn decay_start(start: Option<f64>, record: &Record) -> Result<(usize, StartClock), IdentifyError> {
    let fs = record.sample_rate;
    let n = record.len();
    let duration = (n - 1) as f64 / fs;
    let Some(s) = start else {
        return Ok((0, StartClock::FromFirstSample));
    };
    let (relative, clock) = if (0.0..=duration).contains(&s) {
        (s, StartClock::FromFirstSample)
    } else if (record.start..=record.start + duration).contains(&s) {
        (s - record.start, StartClock::RecordClock)
    } else {
        return Err(IdentifyError::invalid(
            limits::FREE_DECAY_START.field,
            Number(s),
            format!(
                "seconds from the record's first sample in [0, {}], or a time on the \
                 record's clock in [{}, {}]",
                Number(duration),
                Number(record.start),
                Number(record.start + duration)
            ),
        ));
    };
    Ok((((relative * fs).ceil() as usize).min(n - 1), clock))
}

/// A channel's modes from its free decay (from `offset_s` after the record's first sample),
/// or its PSD peaks when none is found or the fit explains too little: each impulse's window
/// fitted on its own and the taps' modes combined ([`decay::combine_taps`]).
fn channel_decay(
    y: &[f64],
    offset_s: f64,
    fs: f64,
    order: usize,
    mode: FreeDecayMode,
    settings: &peaks::PeakSettings,
    psd_peaks: Vec<Mode>,
) -> (Vec<Mode>, ChannelDecay) {
    let needed = 3 * (order + 2);
    let found = decay::windows(y);
    let single = found.len() == 1 && !found[0].after_onset;
    let mut candidates: Vec<decay::Window> = found
        .into_iter()
        .filter(|w| w.end - w.start >= needed && (mode == FreeDecayMode::Fit || w.decays || single))
        .collect();
    if mode == FreeDecayMode::Fit && candidates.is_empty() {
        candidates.push(decay::Window {
            start: 0,
            end: y.len(),
            after_onset: false,
            decays: false,
        });
    }
    let not_found = |verdict| {
        (
            psd_peaks.clone(),
            ChannelDecay {
                fitted: false,
                verdict,
                windows: Vec::new(),
            },
        )
    };
    if candidates.is_empty() {
        return not_found(DecayVerdict::NotDetected);
    }
    let mut windows = Vec::new();
    let mut taps = Vec::new();
    for w in &candidates {
        let fit = decay_modes(&y[w.start..w.end], fs, order, settings, &psd_peaks);
        let r2 = fit.as_ref().map(|(_, r2)| *r2);
        let accepted = fit.filter(|(_, r2)| {
            *r2 >= DECAY_FIT_MIN_R2
                && (mode == FreeDecayMode::Fit || w.decays || *r2 >= decay::RINGING_MIN_R2)
        });
        windows.push(DecayWindow {
            start_s: offset_s + w.start as f64 / fs,
            end_s: offset_s + (w.end - 1) as f64 / fs,
            r_squared: r2,
            modes: accepted.as_ref().map_or(0, |(m, _)| m.len()),
        });
        if let Some((m, _)) = accepted {
            taps.push(m);
        }
    }
    if taps.is_empty() {
        // A decay found (or asked for) that the fit does not explain, or nothing found.
        let verdict = if mode == FreeDecayMode::Fit || candidates.iter().any(|w| w.decays) {
            DecayVerdict::PoorFit
        } else {
            DecayVerdict::NotDetected
        };
        let (modes, mut d) = not_found(verdict);
        d.windows = windows;
        return (modes, d);
    }
    let mut modes = decay::combine_taps(&taps);
    modes.truncate(settings.max_modes);
    flag_harmonics(&mut modes, settings.harmonic_tolerance);
    let verdict = match mode {
        FreeDecayMode::Fit => DecayVerdict::Requested,
        _ if candidates.iter().any(|w| w.decays) => DecayVerdict::DecayDetected,
        _ => DecayVerdict::RingingDetected,
    };
    (
        modes,
        ChannelDecay {
            fitted: true,
            verdict,
            windows,
        },
    )
}

/// A PSD peak needs two bins below it: a band asked to start lower than two bins of
/// fs / segment would be raised in silence, so it is refused with the segment that reaches
/// it (a free-decay fit has no bins, and searches the band as asked).
fn check_band_floor(min_hz: Option<f64>, fs: f64, segment: usize) -> Result<(), IdentifyError> {
    let bin = fs / segment as f64;
    match min_hz {
        Some(f) if f > 0.0 && f < 2.0 * bin => {
            let needed = (2.0 * fs / f).ceil();
            Err(IdentifyError::invalid(
                "peaks.min_frequency_hz",
                Number(f),
                format!(
                    "0 or at least {} Hz, two bins of the PSD at welch.segment = {segment} \
                     ({} Hz a bin): welch.segment ≥ {} samples reaches it, or fit a free decay",
                    Number(2.0 * bin),
                    Number(bin),
                    Number(needed),
                ),
            ))
        }
        _ => Ok(()),
    }
}

/// Poles damped more than this are taken for the noise the extra poles absorb.
const NOISE_DAMPING: f64 = 0.5;
/// A free-decay fit whose modes explain less than this fraction of the window's energy (R²)
/// is not a free decay of modes (an axis that records only noise fits its ripples with
/// lightly damped poles at R² ≈ 0.06): the channel's modes are then its PSD peaks.
pub const DECAY_FIT_MIN_R2: f64 = 0.5;

/// Modes of a free decay `y` at `fs` by the matrix pencil (docs/method.md §7). The decay is
/// averaged over blocks of D samples and kept one sample a block (an FIR filter and a decimation:
/// the poles of a sum of damped exponentials survive both, z → z^D), with D chosen so the fit
/// sees at most [`pencil::SAMPLES_MAX`] samples yet keeps four samples a period of the
/// highest frequency searched (the band's top, or 1.5× the highest PSD peak) — or, when the
/// band's lowest frequency is given, a window of two of its periods. `None` when
/// the fit fails; else the modes and the fit's R².
fn decay_modes(
    y: &[f64],
    fs: f64,
    order: usize,
    settings: &peaks::PeakSettings,
    psd_peaks: &[Mode],
) -> Option<(Vec<Mode>, f64)> {
    let top_hz = if settings.max_hz < fs / 2.0 {
        settings.max_hz
    } else {
        psd_peaks
            .iter()
            .map(|m| 1.5 * m.frequency_hz)
            .fold(0.0, f64::max)
            .max(if psd_peaks.is_empty() { fs / 2.0 } else { 0.0 })
            .min(fs / 2.0)
    };
    let by_length = y.len().div_ceil(pencil::SAMPLES_MAX);
    // With no PSD peak to bound the band (the power lies below what the segment resolves,
    // or nowhere), the fit sees the whole window: four samples a period of a band it
    // does not know would keep a fraction of a slow ringing's period.
    let by_band = if psd_peaks.is_empty() && settings.max_hz >= fs / 2.0 {
        by_length
    } else {
        (fs / (4.0 * top_hz)).floor().max(1.0) as usize
    };
    // A band asked to start at f_min needs a window of two of its periods.
    let by_floor = if settings.min_hz > 0.0 {
        (2.0 * fs / settings.min_hz / pencil::SAMPLES_MAX as f64).ceil() as usize
    } else {
        1
    };
    let d = by_length.min(by_band.max(by_floor)).max(1);
    let mut x: Vec<f64> = y
        .chunks_exact(d)
        .map(|c| c.iter().sum::<f64>() / d as f64)
        .collect();
    x.truncate(pencil::SAMPLES_MAX);
    // A constant offset (gravity on an accelerometer axis) is a pole at z = 1; remove it.
    let mean = x.iter().sum::<f64>() / x.len().max(1) as f64;
    for v in &mut x {
        *v -= mean;
    }
    let fit = matrix_pencil(&x, d as f64 / fs, order)?;
    let in_band: Vec<&Pole> = fit
        .poles
        .iter()
        .filter(|p| {
            let f = p.omega / (2.0 * PI);
            f >= settings.min_hz && f <= settings.max_hz && p.zeta > 0.0 && p.zeta < NOISE_DAMPING
        })
        .collect();
    let strongest = in_band.first().map_or(0.0, |p| p.amplitude);
    let mut modes: Vec<Mode> = in_band
        .iter()
        .filter(|p| p.amplitude >= settings.threshold.sqrt() * strongest)
        .take(settings.max_modes)
        .map(|p| Mode {
            omega: p.omega,
            frequency_hz: p.omega / (2.0 * PI),
            damping_ratio: p.zeta,
            amplitude: p.amplitude / strongest,
            quality: fit.r_squared,
            damping_method: DampingMethod::FreeDecay,
            harmonic_of: None,
            low_quality: fit.r_squared < peaks::LOW_QUALITY,
        })
        .collect();
    flag_harmonics(&mut modes, settings.harmonic_tolerance);
    Some((modes, fit.r_squared))
}

/// Every channel's non-harmonic modes, strongest first, dropping any within 2 % of one
/// already kept; at most 8, then sorted by frequency.
pub fn merged_modes(channels: &[ChannelResult]) -> (Vec<f64>, Vec<f64>) {
    let mut all: Vec<&Mode> = channels
        .iter()
        .flat_map(|c| c.modes.iter())
        .filter(|m| m.harmonic_of.is_none() && !m.low_quality)
        .collect();
    all.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    let mut kept: Vec<&Mode> = Vec::new();
    for m in all {
        if kept.len() < peaks::MAX_MODES
            && kept
                .iter()
                .all(|k| (k.omega - m.omega).abs() > 0.02 * k.omega)
        {
            kept.push(m);
        }
    }
    kept.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    (
        kept.iter().map(|m| m.omega).collect(),
        kept.iter().map(|m| m.damping_ratio).collect(),
    )
}
