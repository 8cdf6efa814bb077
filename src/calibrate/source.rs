//! The spectrum a calibration fits, from its three sources (docs/calibrate.md, "Input"):
//! a resonance CSV (`freq,psd_x,psd_y,psd_z,psd_xyz`), Klipper's own `calibration_data_*`
//! CSV (recognised by its shaper columns such as `zv(44.0)` or a `shapers:` marker, and
//! already normalised), a raw accelerometer record (its PSD as a printer's calibration
//! computes it), or a posted PSD; then the normalisation and the band.

use serde::{Deserialize, Serialize};

use crate::identify::limits::{BIN_FREQUENCY_HZ, BIN_POWER, BINS};
use crate::identify::{
    CsvColumns, Detrend, IdentifyRequest, Psd, RawRecord, Units, WelchWindow, parse_klipper_psd,
    welch,
};
use crate::limits::Number;

use super::error::CalibrateError;

/// Below 2·F_MIN (Hz) the spectrum is tapered (docs/calibrate.md, "Normalisation").
pub const F_MIN_HZ: f64 = 5.0;
/// The length of a raw record's Welch segment (s), rounded up to a power of two samples.
pub const SEGMENT_S: f64 = 0.5;

/// Where the fitted spectrum came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum PsdSource {
    /// A resonance CSV, normalised here.
    ResonanceCsv,
    /// Klipper's `calibration_data_*` CSV, already normalised.
    CalibrationData,
    /// A raw accelerometer record, its PSD computed and normalised here.
    Record,
    /// A posted PSD, normalised here.
    Psd,
}

/// The spectrum fitted, as Klipper's CSV holds it: per axis where known, and their sum
/// (the channel fitted), normalised and cut to `max_frequency_hz`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CalibratePsd {
    pub frequency_hz: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub psd_x: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub psd_y: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub psd_z: Option<Vec<f64>>,
    pub psd_xyz: Vec<f64>,
    pub source: PsdSource,
    /// A raw record's sample rate N/(t_last − t_first) and Welch segment (samples).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_rate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub segment: Option<usize>,
}

impl CalibratePsd {
    /// The fitted channel, the sum, as a PSD.
    pub fn sum(&self) -> Psd {
        Psd {
            frequency_hz: self.frequency_hz.clone(),
            power: self.psd_xyz.clone(),
        }
    }
}

/// The unnormalised (or, for calibration data, normalised) spectrum as read.
struct Read {
    frequency_hz: Vec<f64>,
    axes: [Option<Vec<f64>>; 3],
    sum: Vec<f64>,
    source: PsdSource,
    sample_rate: Option<f64>,
    segment: Option<usize>,
}

/// Read a resonance or calibration-data CSV.
fn from_csv(text: &str) -> Result<Read, CalibrateError> {
    // A `shapers:` marker line before the header marks Klipper's own output; it is not
    // part of the table.
    let mut marker = false;
    let mut kept = String::with_capacity(text.len());
    let mut header_seen = false;
    for line in text.lines() {
        let trimmed = line.trim();
        if !header_seen
            && trimmed
                .trim_start_matches('#')
                .trim_start()
                .starts_with("shapers:")
        {
            marker = true;
            kept.push('\n');
            continue;
        }
        if !header_seen && !trimmed.is_empty() && !trimmed.starts_with('#') {
            header_seen = true;
        }
        kept.push_str(line);
        kept.push('\n');
    }
    let psd = parse_klipper_psd(&kept).map_err(|e| CalibrateError::input("psd_csv", e))?;
    let column = |name: &str| {
        psd.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
    };
    let axes = [column("psd_x"), column("psd_y"), column("psd_z")];
    let sum = match (column("psd_xyz"), &axes) {
        (Some(s), _) => s,
        (None, [Some(x), Some(y), Some(z)]) => x
            .iter()
            .zip(y)
            .zip(z)
            .map(|((a, b), c)| a + b + c)
            .collect(),
        _ => {
            return Err(CalibrateError::rule(
                "psd_csv",
                format!(
                    "expected a psd_xyz column (or psd_x, psd_y and psd_z); the header has {:?}",
                    psd.columns.iter().map(|c| &c.0).collect::<Vec<_>>()
                ),
            ));
        }
    };
    check_bins("psd_csv", &psd.frequency_hz, &sum)?;
    Ok(Read {
        frequency_hz: psd.frequency_hz,
        axes,
        sum,
        source: if marker || !psd.shapers.is_empty() {
            PsdSource::CalibrationData
        } else {
            PsdSource::ResonanceCsv
        },
        sample_rate: None,
        segment: None,
    })
}

/// A raw record's PSD per channel (mm/s², as the printer records): f_s = N/(t_last −
/// t_first) over the samples as written (no resampling), segments of M = the smallest
/// power of two ≥ ⌊f_s · 0.5 s⌋, Kaiser β = 6, overlap M/2, each segment's mean removed,
/// scaled 1/(f_s Σw²) and one-sided; the sum is psd_x + psd_y + psd_z (every channel).
fn from_record(req: &IdentifyRequest) -> Result<Read, CalibrateError> {
    let within = |e| CalibrateError::input("record", e);
    if req.welch != Default::default() {
        return Err(CalibrateError::rule(
            "record.welch",
            "a calibration computes the PSD as the printer does (Kaiser β 6, 0.5 s segments, \
             overlap 1/2): leave welch out",
        ));
    }
    if req.peaks != Default::default() || req.free_decay.is_some() {
        return Err(CalibrateError::rule(
            if req.free_decay.is_some() {
                "record.free_decay"
            } else {
                "record.peaks"
            },
            "a calibration fits shapers to the PSD, not modes: leave peaks and free_decay out",
        ));
    }
    let raw = match (&req.t, &req.a, &req.csv) {
        (Some(t), Some(a), None) => RawRecord::from_json(
            t.clone(),
            a.clone(),
            req.names.clone(),
            req.units.unwrap_or(Units::MetresPerSecond2),
        )
        .map_err(within)?,
        (None, None, Some(csv)) => RawRecord::from_csv(
            csv,
            &CsvColumns {
                time: req.time_column.clone(),
                channels: req.columns.clone(),
                units: req.units,
            },
        )
        .map_err(within)?,
        _ => {
            return Err(CalibrateError::rule(
                "record",
                "expected a record as csv, or as t and a (an identification request)",
            ));
        }
    };
    let n = raw.t.len();
    let span = if n < 2 { 0.0 } else { raw.t[n - 1] - raw.t[0] };
    if span.is_nan() || span <= 0.0 {
        return Err(CalibrateError::rule(
            "record.t",
            "expected at least two samples over a positive time span",
        ));
    }
    let fs = n as f64 / span;
    let segment = ((fs * SEGMENT_S).floor() as usize)
        .max(1)
        .next_power_of_two();
    if segment > n || segment < 2 {
        return Err(CalibrateError::rule(
            "record",
            format!(
                "the record has {n} samples at {} Hz; a calibration needs at least one \
                 segment of {segment} samples (0.5 s, to a power of two)",
                Number(fs)
            ),
        ));
    }
    // Back to the printer's mm/s² (the record is read in m/s²).
    let to_mm = 1.0e3;
    let mut axes: [Option<Vec<f64>>; 3] = [None, None, None];
    let mut sum: Option<Vec<f64>> = None;
    let mut frequency_hz = Vec::new();
    for c in &raw.channels {
        let x: Vec<f64> = c.a.iter().map(|v| v * to_mm).collect();
        let p = welch(&x, fs, segment, 0.5, WelchWindow::Kaiser, Detrend::Mean);
        let name = c.name.to_ascii_lowercase();
        let axis = ["x", "y", "z"]
            .iter()
            .position(|a| name == *a || name == format!("accel_{a}") || name == format!("a_{a}"));
        match &mut sum {
            Some(s) => s.iter_mut().zip(&p.power).for_each(|(s, v)| *s += v),
            None => sum = Some(p.power.clone()),
        }
        if let Some(k) = axis {
            axes[k] = Some(p.power);
        }
        frequency_hz = p.frequency_hz;
    }
    let sum = sum.ok_or_else(|| CalibrateError::rule("record.a", "expected a channel"))?;
    Ok(Read {
        frequency_hz,
        axes,
        sum,
        source: PsdSource::Record,
        sample_rate: Some(fs),
        segment: Some(segment),
    })
}

/// The bins of a spectrum: as many powers as frequencies, frequencies increasing and in
/// range, powers non-negative and finite (the identification layer's limits).
fn check_bins(parent: &str, frequency_hz: &[f64], power: &[f64]) -> Result<(), CalibrateError> {
    let at = |f: &str| format!("{parent}.{}", f.trim_start_matches("psd."));
    BINS.check_count(&at("psd.frequency_hz"), frequency_hz.len())?;
    if power.len() != frequency_hz.len() {
        return Err(CalibrateError::invalid(
            at("psd.power"),
            format!("{} items", power.len()),
            format!("{} items, one per frequency", frequency_hz.len()),
        ));
    }
    for k in 0..frequency_hz.len() {
        let f = frequency_hz[k];
        BIN_FREQUENCY_HZ.check(&at(&format!("psd.frequency_hz[{k}]")), f)?;
        if k > 0 && f <= frequency_hz[k - 1] {
            return Err(CalibrateError::invalid(
                at(&format!("psd.frequency_hz[{k}]")),
                Number(f),
                format!(
                    "a frequency greater than the one before, {}",
                    Number(frequency_hz[k - 1])
                ),
            ));
        }
        BIN_POWER.check(&at(&format!("psd.power[{k}]")), power[k])?;
    }
    Ok(())
}

/// P(f) ← P(f)/(f + 0.1), and below 2 f_min also P(f) ← P(f)·e^{1 − (2 f_min/(f + 0.1))²}
/// (docs/calibrate.md, "Normalisation").
pub fn normalise(f: f64, p: f64) -> f64 {
    let mut p = p / (f + 0.1);
    if f < 2.0 * F_MIN_HZ {
        p *= (1.0 - (2.0 * F_MIN_HZ / (f + 0.1)).powi(2)).exp();
    }
    p
}

/// Exactly one of the three sources, read, normalised (unless calibration data) and cut to
/// bins at or below `max_frequency_hz`.
pub fn spectrum(
    psd_csv: Option<&str>,
    record: Option<&IdentifyRequest>,
    psd: Option<&Psd>,
    max_frequency_hz: f64,
) -> Result<CalibratePsd, CalibrateError> {
    let read = match (psd_csv, record, psd) {
        (Some(text), None, None) => from_csv(text)?,
        (None, Some(r), None) => from_record(r)?,
        (None, None, Some(p)) => {
            check_bins("psd", &p.frequency_hz, &p.power)?;
            Read {
                frequency_hz: p.frequency_hz.clone(),
                axes: [None, None, None],
                sum: p.power.clone(),
                source: PsdSource::Psd,
                sample_rate: None,
                segment: None,
            }
        }
        _ => {
            let given: Vec<&str> = [
                ("psd_csv", psd_csv.is_some()),
                ("record", record.is_some()),
                ("psd", psd.is_some()),
            ]
            .into_iter()
            .filter_map(|(n, g)| g.then_some(n))
            .collect();
            return Err(CalibrateError::rule(
                "psd_csv",
                crate::limits::one_of(
                    &[
                        ("psd_csv", "a resonance CSV"),
                        ("record", "a raw accelerometer record"),
                        ("psd", "a PSD"),
                    ],
                    &given,
                ),
            ));
        }
    };
    let keep: Vec<usize> = (0..read.frequency_hz.len())
        .filter(|&k| read.frequency_hz[k] <= max_frequency_hz)
        .collect();
    let normalised = read.source == PsdSource::CalibrationData;
    let cut = |v: &[f64]| -> Vec<f64> {
        keep.iter()
            .map(|&k| {
                if normalised {
                    v[k]
                } else {
                    normalise(read.frequency_hz[k], v[k])
                }
            })
            .collect()
    };
    let psd_xyz = cut(&read.sum);
    if read.sum.iter().all(|&p| p == 0.0) {
        let field = match read.source {
            PsdSource::Psd => "psd.power",
            PsdSource::Record => "record",
            _ => "psd_csv",
        };
        return Err(CalibrateError::rule(
            field,
            "expected a spectrum with some power; got every bin zero",
        ));
    }
    if psd_xyz.len() < 2 || psd_xyz.iter().all(|&p| p == 0.0) {
        return Err(CalibrateError::rule(
            "max_frequency_hz",
            format!(
                "expected a spectrum with power in at least two bins at or below \
                 max_frequency_hz = {} Hz; got {} bins there, {}",
                Number(max_frequency_hz),
                psd_xyz.len(),
                if psd_xyz.is_empty() {
                    "none"
                } else {
                    "all zero or too few"
                }
            ),
        ));
    }
    let [x, y, z] = &read.axes;
    Ok(CalibratePsd {
        frequency_hz: keep.iter().map(|&k| read.frequency_hz[k]).collect(),
        psd_x: x.as_deref().map(cut),
        psd_y: y.as_deref().map(cut),
        psd_z: z.as_deref().map(cut),
        psd_xyz,
        source: read.source,
        sample_rate: read.sample_rate,
        segment: read.segment,
    })
}
