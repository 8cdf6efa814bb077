//! Sampled acceleration records: the JSON channels, the CSV formats (Klipper's raw
//! accelerometer CSV, cmdshape's simulation CSV, any CSV with chosen columns), and the
//! resampling of jittered timestamps onto a uniform grid (docs/method.md §7).

use serde::{Deserialize, Serialize};

use super::error::IdentifyError;
use super::limits;

/// Most samples in one record (10 min at 3.2 kHz, Klipper's ADXL345 rate).
pub const SAMPLES_MAX: usize = 2_000_000;
/// Most channels in one record.
pub const CHANNELS_MAX: usize = 8;
/// Largest |acceleration| accepted, in the record's own units.
pub const VALUE_MAX: f64 = 1e9;
/// Relative spread of the sample steps below which a record counts as uniform and is not
/// resampled (float rounding of written timestamps stays far below it).
pub const JITTER_TOLERANCE: f64 = 1e-6;

/// The unit of a record's accelerations; every output is in m/s² (PSD in (m/s²)²/Hz).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum Units {
    #[serde(rename = "m_s2")]
    MetresPerSecond2,
    /// Klipper's raw accelerometer CSV.
    #[serde(rename = "mm_s2")]
    MillimetresPerSecond2,
    /// Standard gravity, 9.80665 m/s².
    #[serde(rename = "g")]
    StandardGravity,
}

impl Units {
    /// Metres per second squared per unit.
    pub fn to_m_s2(self) -> f64 {
        match self {
            Units::MetresPerSecond2 => 1.0,
            Units::MillimetresPerSecond2 => 1e-3,
            Units::StandardGravity => 9.80665,
        }
    }
}

/// Where a record came from, as recognised from its header.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum RecordFormat {
    /// `{"t": [...], "a": [[...], ...]}`.
    Json,
    /// Klipper's raw accelerometer CSV, `#time,accel_x,accel_y,accel_z` (mm/s²).
    Klipper,
    /// cmdshape's simulation CSV (`time_s`, formerly `t_s`, …, `end_effector_acceleration_m_s2`).
    Cmdshape,
    /// Any other CSV: a time column and acceleration columns.
    Csv,
}

/// One acceleration channel (m/s²).
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: String,
    pub a: Vec<f64>,
}

/// A record as read: times as written (possibly jittered), channels in m/s². `lines` holds
/// the CSV line of each sample, so a bad time can be named by its line.
#[derive(Debug, Clone, PartialEq)]
pub struct RawRecord {
    pub t: Vec<f64>,
    pub channels: Vec<Channel>,
    pub format: RecordFormat,
    /// The column of the times (CSV) or `t` (JSON).
    pub time_name: String,
    pub lines: Option<Vec<u64>>,
}

/// A uniformly sampled record: sample k at `start + k / sample_rate`.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub start: f64,
    pub sample_rate: f64,
    pub channels: Vec<Channel>,
}

impl Record {
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, |c| c.a.len())
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// How the record was sampled, and what was done about it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Sampling {
    /// Samples as read.
    pub samples: usize,
    /// 1 / the grid step (Hz): the mean step, or the median step where the two differ by
    /// more than 1 % (a record with gaps).
    pub sample_rate: f64,
    /// Largest |step − grid step| / grid step of the record as read.
    pub jitter: f64,
    /// True when the steps spread by more than 1e-6 and the record was linearly
    /// interpolated onto the uniform grid (docs/method.md §7).
    pub resampled: bool,
    /// Record length (s).
    pub duration: f64,
}

/// Which CSV columns to read; `None` picks by the format's header.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CsvColumns {
    pub time: Option<String>,
    pub channels: Option<Vec<String>>,
    pub units: Option<Units>,
}

/// A CSV reader's error, at its line.
pub(crate) fn not_csv(e: csv::Error) -> IdentifyError {
    let line = e.position().map_or(0, |p| p.line());
    IdentifyError::csv(line, "-", format!("not valid CSV: {e}"))
}

impl RawRecord {
    /// A JSON record: `t` and one list per channel in `a`, in `units`.
    pub fn from_json(
        t: Vec<f64>,
        a: Vec<Vec<f64>>,
        names: Option<Vec<String>>,
        units: Units,
    ) -> Result<Self, IdentifyError> {
        limits::CHANNELS.check_count_field(a.len())?;
        let names = match names {
            Some(n) if n.len() != a.len() => {
                return Err(IdentifyError::invalid(
                    "names",
                    format!("{} names", n.len()),
                    format!("{} names, one per channel of a", a.len()),
                ));
            }
            Some(n) => n,
            None => (0..a.len()).map(|i| format!("a{i}")).collect(),
        };
        let scale = units.to_m_s2();
        let mut channels = Vec::with_capacity(a.len());
        for (i, (name, column)) in names.into_iter().zip(a).enumerate() {
            if column.len() != t.len() {
                return Err(IdentifyError::invalid(
                    format!("a[{i}]"),
                    format!("{} samples", column.len()),
                    format!("{} samples, as many as t", t.len()),
                ));
            }
            for (k, &v) in column.iter().enumerate() {
                limits::VALUE.check(&format!("a[{i}][{k}]"), v)?;
            }
            channels.push(Channel {
                name,
                a: column.into_iter().map(|v| v * scale).collect(),
            });
        }
        Ok(RawRecord {
            t,
            channels,
            format: RecordFormat::Json,
            time_name: "t".into(),
            lines: None,
        })
    }

    /// Read a CSV record. The header is the first line that is not a `##` statistics line;
    /// a leading `#` on it is dropped (Klipper writes `#time,accel_x,…`); later lines that
    /// start with `#` are comments. Recognised headers: Klipper's (`time`, `accel_x`,
    /// `accel_y`, `accel_z`, mm/s²) and cmdshape's simulation CSV (`time_s` or `t_s`, the end-effector
    /// acceleration in m/s²); otherwise the time column is the one named `time`, `t`, `t_s`
    /// or `time_s`, and every other column is a channel, in m/s² unless `units` says.
    pub fn from_csv(text: &str, columns: &CsvColumns) -> Result<Self, IdentifyError> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut header: Option<(Vec<String>, u64)> = None;
        let mut rows: Vec<(u64, csv::StringRecord)> = Vec::new();
        for result in reader.records() {
            let record = result.map_err(not_csv)?;
            let line = record.position().map_or(0, |p| p.line());
            let first = record.get(0).unwrap_or("");
            if record.iter().all(str::is_empty) || first.starts_with("##") {
                continue;
            }
            if header.is_none() {
                let names = record
                    .iter()
                    .enumerate()
                    .map(|(i, s)| {
                        let s = if i == 0 {
                            s.trim_start_matches('#').trim()
                        } else {
                            s
                        };
                        s.to_string()
                    })
                    .collect();
                header = Some((names, line));
                continue;
            }
            if first.starts_with('#') {
                continue;
            }
            rows.push((line, record));
        }
        let Some((names, header_line)) = header else {
            return Err(IdentifyError::csv(
                1,
                "-",
                "the CSV is empty: no header line",
            ));
        };
        let find = |want: &str| names.iter().position(|n| n.eq_ignore_ascii_case(want));
        let klipper = ["time", "accel_x", "accel_y", "accel_z"]
            .iter()
            .all(|n| find(n).is_some());
        // `time_s` since the time column was renamed from `t_s` (the page's settling time).
        let cmdshape = (find("time_s").is_some() || find("t_s").is_some())
            && find("end_effector_acceleration_m_s2").is_some();
        let format = if klipper {
            RecordFormat::Klipper
        } else if cmdshape {
            RecordFormat::Cmdshape
        } else {
            RecordFormat::Csv
        };
        let time_index = match &columns.time {
            Some(name) => find(name).ok_or_else(|| {
                IdentifyError::csv(
                    header_line,
                    name.clone(),
                    format!("no time column named {name:?}; the header has {names:?}"),
                )
            })?,
            None => ["time", "t", "t_s", "time_s"]
                .iter()
                .find_map(|n| find(n))
                .ok_or_else(|| {
                    IdentifyError::csv(
                        header_line,
                        "time",
                        format!(
                            "no time column (time, t, t_s or time_s) in the header {names:?}; \
                             name one with time_column"
                        ),
                    )
                })?,
        };
        let channel_indices: Vec<usize> = match &columns.channels {
            Some(chosen) => chosen
                .iter()
                .map(|name| {
                    find(name).ok_or_else(|| {
                        IdentifyError::csv(
                            header_line,
                            name.clone(),
                            format!("no column named {name:?}; the header has {names:?}"),
                        )
                    })
                })
                .collect::<Result<_, _>>()?,
            None => match format {
                RecordFormat::Klipper => ["accel_x", "accel_y", "accel_z"]
                    .iter()
                    .filter_map(|n| find(n))
                    .collect(),
                RecordFormat::Cmdshape => {
                    vec![find("end_effector_acceleration_m_s2").unwrap_or(0)]
                }
                _ => (0..names.len()).filter(|&i| i != time_index).collect(),
            },
        };
        if channel_indices.is_empty() || channel_indices.len() > CHANNELS_MAX {
            return Err(IdentifyError::csv(
                header_line,
                "-",
                format!(
                    "{} acceleration columns: expected 1..={CHANNELS_MAX}",
                    channel_indices.len()
                ),
            ));
        }
        if let Some(&i) = channel_indices.iter().find(|&&i| i == time_index) {
            return Err(IdentifyError::csv(
                header_line,
                names[i].clone(),
                "the time column cannot also be an acceleration column",
            ));
        }
        let units = columns.units.unwrap_or(match format {
            RecordFormat::Klipper => Units::MillimetresPerSecond2,
            _ => Units::MetresPerSecond2,
        });
        if rows.len() > SAMPLES_MAX {
            return Err(IdentifyError::invalid(
                "csv",
                format!("{} rows", rows.len()),
                format!("at most {SAMPLES_MAX} samples"),
            ));
        }
        let scale = units.to_m_s2();
        let mut t = Vec::with_capacity(rows.len());
        let mut lines = Vec::with_capacity(rows.len());
        let mut data: Vec<Vec<f64>> = vec![Vec::with_capacity(rows.len()); channel_indices.len()];
        for (line, row) in &rows {
            let cell = |i: usize| -> Result<f64, IdentifyError> {
                let text = row.get(i).ok_or_else(|| {
                    IdentifyError::csv(
                        *line,
                        names[i].clone(),
                        format!("missing: the row has {} cells", row.len()),
                    )
                })?;
                let v: f64 = text.parse().map_err(|_| {
                    IdentifyError::csv(*line, names[i].clone(), format!("{text:?} is not a number"))
                })?;
                limits::VALUE.check(&names[i], v).map_err(|e| {
                    IdentifyError::csv(
                        *line,
                        names[i].clone(),
                        format!("{text} is out of range: expected {}", e.expected),
                    )
                })?;
                Ok(v)
            };
            t.push(cell(time_index)?);
            lines.push(*line);
            for (c, &i) in channel_indices.iter().enumerate() {
                data[c].push(cell(i)? * scale);
            }
        }
        Ok(RawRecord {
            t,
            channels: channel_indices
                .iter()
                .zip(data)
                .map(|(&i, a)| Channel {
                    name: names[i].clone(),
                    a,
                })
                .collect(),
            format,
            time_name: names[time_index].clone(),
            lines: Some(lines),
        })
    }

    /// The error for a bad time at sample `k`: its CSV line and column, or `t[k]`.
    fn time_error(&self, k: usize, message: String) -> IdentifyError {
        match &self.lines {
            Some(lines) => IdentifyError::csv(lines[k], self.time_name.clone(), message),
            None => IdentifyError::invalid(format!("t[{k}]"), self.t[k], message),
        }
    }

    /// Check the times (at least `min_samples`, finite, strictly increasing) and put the
    /// record on a uniform grid: kept as it is when the steps spread by less than
    /// [`JITTER_TOLERANCE`], else linearly interpolated onto a uniform grid (docs/method.md §7; the
    /// grid step is the mean step unless gaps pull it more than 1 % from the median).
    pub fn uniform(self, min_samples: usize) -> Result<(Record, Sampling), IdentifyError> {
        let n = self.t.len();
        if n < min_samples.max(2) {
            return Err(IdentifyError::invalid(
                if self.lines.is_some() { "csv" } else { "t" },
                format!("{n} samples"),
                format!(
                    "at least {} samples (one Welch segment)",
                    min_samples.max(2)
                ),
            ));
        }
        limits::SAMPLES.check_count_field(n)?;
        for k in 0..n {
            if !self.t[k].is_finite() {
                return Err(self.time_error(k, format!("time {} is not finite", self.t[k])));
            }
            if k > 0 && self.t[k] <= self.t[k - 1] {
                let what = if self.t[k] == self.t[k - 1] {
                    "a duplicate time"
                } else {
                    "a time before the previous one"
                };
                return Err(self.time_error(
                    k,
                    format!(
                        "{what}: {} after {}; times must strictly increase",
                        self.t[k],
                        self.t[k - 1]
                    ),
                ));
            }
        }
        let mut steps: Vec<f64> = self.t.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        let median = steps[steps.len() / 2];
        let duration = self.t[n - 1] - self.t[0];
        // The grid step: the mean step, exact for a steady clock whose timestamps jitter
        // (the median of jittered steps is off by ~σ/√N, which shifts every frequency by
        // as much); the median where they disagree by more than 1 % (a record with gaps).
        let mean = duration / (n - 1) as f64;
        let step = if (mean - median).abs() <= 0.01 * median {
            mean
        } else {
            median
        };
        let jitter = steps
            .iter()
            .map(|s| (s - step).abs() / step)
            .fold(0.0, f64::max);
        let sampling = Sampling {
            samples: n,
            sample_rate: 1.0 / step,
            jitter,
            resampled: jitter > JITTER_TOLERANCE,
            duration,
        };
        let start = self.t[0];
        let channels = if sampling.resampled {
            let m = ((duration / step) * (1.0 + 1e-12)).floor() as usize + 1;
            let grid: Vec<f64> = (0..m).map(|k| start + k as f64 * step).collect();
            self.channels
                .into_iter()
                .map(|c| Channel {
                    a: interpolate(&self.t, &c.a, &grid),
                    name: c.name,
                })
                .collect()
        } else {
            self.channels
        };
        Ok((
            Record {
                start,
                sample_rate: sampling.sample_rate,
                channels,
            },
            sampling,
        ))
    }
}

/// Linear interpolation of (t, y) at increasing `grid` points inside [t₀, t_end].
fn interpolate(t: &[f64], y: &[f64], grid: &[f64]) -> Vec<f64> {
    let mut k = 0;
    grid.iter()
        .map(|&g| {
            while k + 2 < t.len() && t[k + 1] < g {
                k += 1;
            }
            let u = ((g - t[k]) / (t[k + 1] - t[k])).clamp(0.0, 1.0);
            y[k] + u * (y[k + 1] - y[k])
        })
        .collect()
}
