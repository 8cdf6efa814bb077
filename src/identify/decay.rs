//! Free decays found in a record (docs/identify.md §2): the impulses in it (a tap, the end
//! of a move), the window of ringing after each, whether that ringing decays, and the modes
//! of several taps combined into one list.
//!
//! A channel is cut into [`BLOCKS`] blocks and each block's mean square taken. An onset is
//! a block [`ONSET_RATIO`] times louder than every one of the [`ONSET_LOOKBACK`] blocks
//! before it and than the channel's quiet floor (its 10th-percentile block): the start of a
//! tap. The window after an onset runs from its loudest sample to the next onset (or the
//! record's end). It is a free decay when the first quarter of the window holds at least
//! [`DECAY_ENERGY_FRACTION`] of the window's energy above the floor (a steady signal holds
//! a quarter; an exponential decay of more than about one time constant over the window,
//! far more); the backward-integrated energy of a room's reverberation is the same idea.

use serde::{Deserialize, Serialize};

use super::peaks::Mode;

/// Blocks a channel is cut into for its envelope.
pub const BLOCKS: usize = 512;
/// Fewest samples in a block. With blocks of one sample the "energy" is the signal squared,
/// which rises tenfold after every zero crossing of a ringing: a short record of a slow
/// ringing (801 samples of 0.6 Hz at 200 Hz) would be cut at false onsets. Sixteen samples
/// and the lookback of eight blocks span a third of a period down to 0.5 Hz at 200 Hz,
/// within which the block energy of a sinusoid varies by less than 4/3.
pub const MIN_BLOCK: usize = 16;
/// An onset is this many times the mean square of the blocks before it (10 dB).
pub const ONSET_RATIO: f64 = 10.0;
/// Blocks before a candidate onset that it must all exceed (1/64 of the record).
pub const ONSET_LOOKBACK: usize = 8;
/// A window is a free decay when its first quarter holds this fraction of its energy above
/// the floor.
pub const DECAY_ENERGY_FRACTION: f64 = 0.5;
/// A window without an onset (the record starts in the ringing, e.g. after a move) is still
/// taken for a free decay when damped sinusoids explain this fraction of its energy (R²).
pub const RINGING_MIN_R2: f64 = 0.9;
/// Two taps' modes within this relative distance are the same mode.
pub const SAME_MODE: f64 = 0.03;
/// A channel is constant when its standard deviation is below this fraction of its
/// largest |a| (floating-point rounding of a constant is ~1e-16 of it).
pub const CONSTANT_RELATIVE: f64 = 1e-9;

/// Why a channel's modes came from a free-decay fit, or did not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum DecayVerdict {
    /// An impulse (tap) was found and the ringing after it decays: fitted.
    DecayDetected,
    /// No impulse, but damped sinusoids explain at least 90 % of the record (the ringing
    /// after a move, recorded from its end): fitted.
    RingingDetected,
    /// `free_decay.mode` is `fit`: fitted from `free_decay.start` as asked.
    Requested,
    /// Neither an impulse with a decay nor a ringing: the modes are the PSD peaks.
    NotDetected,
    /// A decay was found or asked for, but the fit explains less than half of its energy:
    /// the modes are the PSD peaks.
    PoorFit,
    /// The channel is constant (a dead axis, or gravity alone): no mode.
    Constant,
    /// `free_decay.mode` is `off`: the modes are the PSD peaks.
    Off,
}

/// One fitted window of a channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DecayWindow {
    /// Start and end (s from the record's first sample).
    pub start_s: f64,
    pub end_s: f64,
    /// The fraction of the window's energy its fitted modes explain; absent when the fit
    /// failed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub r_squared: Option<f64>,
    /// Modes this window's fit found.
    pub modes: usize,
}

/// How a channel's free decay was handled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ChannelDecay {
    /// True when the channel's modes come from the free-decay fit.
    pub fitted: bool,
    pub verdict: DecayVerdict,
    /// The windows found (one per tap), each fitted on its own.
    pub windows: Vec<DecayWindow>,
}

/// True when `a` is constant up to floating-point rounding.
pub fn is_constant(a: &[f64]) -> bool {
    let n = a.len().max(1) as f64;
    let mean = a.iter().sum::<f64>() / n;
    let var = a.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    var.sqrt() <= CONSTANT_RELATIVE * scale || scale == 0.0
}

/// A window `[start, end)` of samples after an impulse, and whether its energy decays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub start: usize,
    pub end: usize,
    /// Found after an onset (a tap), rather than the whole record.
    pub after_onset: bool,
    pub decays: bool,
}

/// The windows of `y` (offset removed here): one per onset, from its loudest sample to the
/// next onset, and the stretch before the first onset when it decays; or, without an
/// onset, the whole of `y`.
pub fn windows(y: &[f64]) -> Vec<Window> {
    let n = y.len();
    let mean = y.iter().sum::<f64>() / n.max(1) as f64;
    let b = (n / BLOCKS).max(MIN_BLOCK);
    let energy: Vec<f64> = y
        .chunks(b)
        .map(|c| c.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / c.len() as f64)
        .collect();
    let mut sorted = energy.clone();
    sorted.sort_by(f64::total_cmp);
    let floor = sorted[sorted.len() / 10];
    let mut onsets = Vec::new();
    for (j, &e) in energy.iter().enumerate().skip(1) {
        let before = &energy[j.saturating_sub(ONSET_LOOKBACK)..j];
        let loudest_before = before.iter().fold(0.0_f64, |m, &v| m.max(v));
        let last = onsets.last().copied();
        if e > ONSET_RATIO * loudest_before.max(floor)
            && e > 0.0
            && last.is_none_or(|o: usize| j >= o + ONSET_LOOKBACK)
        {
            onsets.push(j);
        }
    }
    let decays = |s: usize, e: usize| {
        let len = e - s;
        if len < 8 {
            return false;
        }
        let above = |r: &[f64]| {
            r.iter()
                .map(|v| ((v - mean).powi(2) - floor).max(0.0))
                .sum::<f64>()
        };
        let total = above(&y[s..e]);
        total > 0.0 && above(&y[s..s + len / 4]) >= DECAY_ENERGY_FRACTION * total
    };
    if onsets.is_empty() {
        return vec![Window {
            start: 0,
            end: n,
            after_onset: false,
            decays: decays(0, n),
        }];
    }
    let mut out = Vec::with_capacity(onsets.len() + 1);
    // A record that starts in the ringing (after a move) has its loudest decay before the
    // first onset (a stick or a knock later on): that head is a window of its own.
    let head = onsets[0] * b;
    if onsets[0] >= ONSET_LOOKBACK && decays(0, head) {
        out.push(Window {
            start: 0,
            end: head,
            after_onset: false,
            decays: true,
        });
    }
    for (i, &o) in onsets.iter().enumerate() {
        let end = onsets.get(i + 1).map_or(n, |&next| next * b);
        // The loudest sample within the lookback after the onset: the impulse itself.
        let search_end = ((o + ONSET_LOOKBACK) * b).min(end);
        let start = (o * b..search_end)
            .max_by(|&p, &q| (y[p] - mean).abs().total_cmp(&(y[q] - mean).abs()))
            .unwrap_or(o * b);
        out.push(Window {
            start,
            end,
            after_onset: true,
            decays: decays(start, end),
        });
    }
    out
}

/// The modes of several taps' fits in one list: modes within [`SAME_MODE`] of each other
/// are one mode, kept when at least half the taps found it, with the mean frequency,
/// damping, amplitude and quality of its taps; strongest first.
pub fn combine_taps(taps: &[Vec<Mode>]) -> Vec<Mode> {
    if taps.len() == 1 {
        return taps[0].clone();
    }
    let mut clusters: Vec<Vec<&Mode>> = Vec::new();
    let mut all: Vec<&Mode> = taps.iter().flatten().collect();
    all.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    for m in all {
        match clusters
            .iter_mut()
            .find(|c| (c[0].omega - m.omega).abs() <= SAME_MODE * c[0].omega)
        {
            Some(c) => c.push(m),
            None => clusters.push(vec![m]),
        }
    }
    let needed = taps.len().div_ceil(2);
    let mut modes: Vec<Mode> = clusters
        .into_iter()
        .filter(|c| c.len() >= needed)
        .map(|c| {
            let k = c.len() as f64;
            let mean = |f: fn(&Mode) -> f64| c.iter().copied().map(f).sum::<f64>() / k;
            let omega = mean(|m| m.omega);
            Mode {
                omega,
                frequency_hz: omega / (2.0 * std::f64::consts::PI),
                damping_ratio: mean(|m| m.damping_ratio),
                amplitude: mean(|m| m.amplitude),
                quality: mean(|m| m.quality),
                damping_method: c[0].damping_method,
                harmonic_of: None,
                low_quality: c.iter().any(|m| m.low_quality),
            }
        })
        .collect();
    modes.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    let strongest = modes.first().map_or(1.0, |m| m.amplitude);
    for m in &mut modes {
        m.amplitude /= strongest;
    }
    modes
}
