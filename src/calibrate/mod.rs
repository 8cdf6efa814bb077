//! Input-shaper calibration of a 3D printer's axis from its resonance test, as Klipper's
//! `calibrate_shaper` answers it (docs/calibrate.md), and past it: the spectrum (a
//! resonance CSV, Klipper's own calibration data, a raw accelerometer record or a PSD),
//! normalised; each classic shaper (ZV, MZV, ZVD, EI, 2-hump and 3-hump EI) at its best
//! frequency with its remaining vibrations, smoothing and max_accel; the recommended
//! shaper and the `[input_shaper]` lines of `printer.cfg`; and a custom impulse shaper
//! fitted to the measured spectrum, with RepRapFirmware's `M593 P"custom"` line.
//! Pure and synchronous, like [`crate::identify`].
//!
//! Start at [`calibrate`]: a [`CalibrateRequest`] in, a [`CalibrateResult`] out; or
//! [`Calibration::new`] then [`Calibration::run`] to learn its cost between the two.
//!
//! - `shapers`: the classic shapers and the figures of any impulse train.
//! - `fit`: remaining vibrations on a PSD, the frequency scan, the choice of a shaper.
//! - `custom`: the PSD-optimal custom shaper.
//! - `source`: reading and normalising the spectrum.

mod custom;
mod error;
mod fit;
pub mod limits;
mod moves;
mod shapers;
mod source;

use serde::{Deserialize, Serialize};

use crate::identify::{IdentifyRequest, KLIPPER_DAMPING_RATIOS, Psd};
use crate::progress::Progress;

pub use custom::reprap_line;
pub use error::CalibrateError;
pub use fit::{Candidate, Scorer, ShaperFit, choose, fit_shaper, scan_frequencies};
pub use moves::{
    FITTED_DURATION_ESTIMATE, MoveCommand, MoveRow, Moves, PrinterMove, Scoring, SkippedCommand,
    bang_bang_envelope, peak_of_steps, step_residual,
};
pub use shapers::{
    ClassicShaper, DEFAULT_SHAPERS, Impulses, MAX_ACCEL_CEILING, MAX_ACCEL_SMOOTHING, SCAN_MAX_HZ,
    SCAN_STEP_HZ, SMOOTHING_ACCEL, mzv_undamped,
};
pub use source::{CalibratePsd, F_MIN_HZ, PsdSource, SEGMENT_S, normalise};

/// The printer axis the `[input_shaper]` lines are written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    #[default]
    X,
    Y,
}

/// A calibration request: exactly one of `psd_csv`, `record` and `psd`, and the options,
/// each with a default (ranges: [`limits::CALIBRATE`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CalibrateRequest {
    /// A resonance CSV (`freq,psd_x,psd_y,psd_z,psd_xyz`) or Klipper's `calibration_data_*`
    /// CSV (shaper columns such as `zv(44.0)`, or a `shapers:` line: already normalised).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd_csv: Option<String>,
    /// A raw accelerometer record as an identification request (`csv` of
    /// `#time,accel_x,accel_y,accel_z`, or `t` and `a`); its PSD is computed as the
    /// printer's calibration does, so `welch`, `peaks` and `free_decay` stay out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub record: Option<Box<IdentifyRequest>>,
    /// A PSD (`frequency_hz` increasing, `power` ≥ 0, any units), normalised here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psd: Option<Psd>,
    /// Classic shapers fitted, compared in this order; default zv, mzv, ei, 2hump_ei,
    /// 3hump_ei.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shapers: Option<Vec<ClassicShaper>>,
    /// Fit the custom shaper too; default true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub custom: Option<bool>,
    /// ζ_s the shapers are built for; default 0.1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    /// Square corner velocity (mm/s); default 5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scv: Option<f64>,
    /// Largest smoothing (mm) of a candidate frequency; no cap by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_smoothing: Option<f64>,
    /// Bins at or below this count (Hz); default 200.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_frequency_hz: Option<f64>,
    /// The machine's damping ratios vibrations are the worst over; default 0.075, 0.1,
    /// 0.15.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub test_damping_ratios: Option<Vec<f64>>,
    /// The axis of the `config` lines; default x.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<Axis>,
    /// A move (distance, the printer's max_accel) every command is also scored on: the
    /// bang-bang, each shaper on it, and cmdshape's fitted designs (docs/calibrate.md,
    /// "Moves"); none by default.
    #[serde(rename = "move", default, skip_serializing_if = "Option::is_none")]
    pub printer_move: Option<PrinterMove>,
}

/// A shaper's name: a classic one (its firmware name, [`ClassicShaper`]), or the custom
/// shaper fitted to the spectrum (`custom`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ShaperName {
    #[serde(rename = "custom")]
    Custom,
    #[serde(untagged)]
    Classic(ClassicShaper),
}

impl From<ClassicShaper> for ShaperName {
    fn from(s: ClassicShaper) -> Self {
        ShaperName::Classic(s)
    }
}

impl ShaperName {
    /// The name on the wire and in the firmware's config.
    pub fn as_str(self) -> &'static str {
        match self {
            ShaperName::Classic(s) => s.name(),
            ShaperName::Custom => "custom",
        }
    }
}

/// The schema of a shaper's name: a string, one of the classic names or `custom`.
#[cfg(feature = "openapi")]
impl utoipa::PartialSchema for ShaperName {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        use utoipa::openapi::schema::{ObjectBuilder, Type};
        let names = ClassicShaper::ALL
            .iter()
            .map(|s| s.name())
            .chain([ShaperName::Custom.as_str()]);
        ObjectBuilder::new()
            .schema_type(Type::String)
            .enum_values(Some(names))
            .description(Some(
                "a classic shaper's name, or `custom` for the shaper fitted to the spectrum",
            ))
            .into()
    }
}

#[cfg(feature = "openapi")]
impl utoipa::ToSchema for ShaperName {}

/// A shaper's response over the PSD's bins: V(f), the largest vibration ratio over the
/// test damping ratios.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Response {
    pub frequency_hz: Vec<f64>,
    pub value: Vec<f64>,
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ShaperRow {
    pub name: ShaperName,
    /// The shaper's frequency (Hz); `null` for the custom shaper, which has none.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub frequency_hz: Option<f64>,
    /// Remaining vibrations (%), the largest over the test damping ratios.
    pub vibrations_percent: f64,
    /// Smoothing (mm) at 5000 mm/s² and the request's scv.
    pub smoothing: f64,
    /// The largest acceleration (mm/s²) at smoothing ≤ 0.12 mm; `null` when none (or
    /// every one up to 1e7 mm/s²) is.
    #[cfg_attr(feature = "openapi", schema(required = true))]
    pub max_accel: Option<f64>,
    /// ζ_s the shaper is built for (the custom shaper: that of its starts).
    pub damping_ratio: f64,
    pub impulses: Impulses,
    pub response: Response,
    /// The impulses as RepRapFirmware's `M593 P"custom"` line (RRF 3.4 and later).
    pub reprapfirmware: String,
}

/// What a calibration returns; every number is finite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CalibrateResult {
    /// The classic shapers in the order fitted, then the custom shaper.
    pub shapers: Vec<ShaperRow>,
    /// The classic shaper the choice rules recommend (a copy of its row).
    pub recommended: ShaperRow,
    /// `[input_shaper]` with `shaper_type_<axis>` and `shaper_freq_<axis>`, for printer.cfg.
    pub config: String,
    pub psd: CalibratePsd,
    pub axis: Axis,
    pub test_damping_ratios: Vec<f64>,
    pub scv: f64,
    /// The commands' moves, when the request has a `move`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moves: Option<Moves>,
}

/// A checked request with its spectrum read: what [`Calibration::run`] takes.
#[derive(Debug, Clone)]
pub struct Calibration {
    psd: CalibratePsd,
    shapers: Vec<ClassicShaper>,
    custom: bool,
    damping_ratio: f64,
    scv: f64,
    max_smoothing: Option<f64>,
    test_damping_ratios: Vec<f64>,
    axis: Axis,
    moves: Option<Scoring>,
}

impl Calibration {
    /// Check every option and read the spectrum.
    pub fn new(req: &CalibrateRequest) -> Result<Self, CalibrateError> {
        use limits::*;
        let get = |l: &FieldLimitRef, v: Option<f64>| -> Result<f64, CalibrateError> {
            let v = v.unwrap_or(l.required_default());
            l.check_field(v)?;
            Ok(v)
        };
        let damping_ratio = get(&DAMPING_RATIO, req.damping_ratio)?;
        let scv = get(&SCV, req.scv)?;
        let max_frequency_hz = get(&MAX_FREQUENCY_HZ, req.max_frequency_hz)?;
        if let Some(m) = req.max_smoothing {
            MAX_SMOOTHING.check_field(m)?;
        }
        let shapers = match &req.shapers {
            Some(s) => {
                SHAPERS.check_count_field(s.len())?;
                for (i, a) in s.iter().enumerate() {
                    if s[..i].contains(a) {
                        return Err(CalibrateError::rule(
                            format!("shapers[{i}]"),
                            format!("{} is listed twice; list each shaper once", a.name()),
                        ));
                    }
                }
                s.clone()
            }
            None => DEFAULT_SHAPERS.to_vec(),
        };
        let test_damping_ratios = match &req.test_damping_ratios {
            Some(r) => {
                TEST_DAMPING_RATIOS.check_count_field(r.len())?;
                for (i, &z) in r.iter().enumerate() {
                    TEST_DAMPING_RATIO.check(&format!("test_damping_ratios[{i}]"), z)?;
                }
                r.clone()
            }
            None => KLIPPER_DAMPING_RATIOS.to_vec(),
        };
        let psd = source::spectrum(
            req.psd_csv.as_deref(),
            req.record.as_deref(),
            req.psd.as_ref(),
            max_frequency_hz,
        )?;
        let moves = req
            .printer_move
            .as_ref()
            .map(|m| Scoring::new(m, &psd.sum()))
            .transpose()?;
        Ok(Calibration {
            moves,
            psd,
            shapers,
            custom: req.custom.unwrap_or(true),
            damping_ratio,
            scv,
            max_smoothing: req.max_smoothing,
            test_damping_ratios,
            axis: req.axis.unwrap_or_default(),
        })
    }

    /// The work of [`Calibration::run`]: shaper trains scored (the scanned frequencies, and
    /// the custom search's evaluations).
    pub fn evaluations(&self) -> usize {
        let scans: usize = self
            .shapers
            .iter()
            .map(|&s| scan_frequencies(s).len())
            .sum();
        scans
            + if self.custom {
                custom::evaluations()
            } else {
                0
            }
    }

    /// Terms summed: evaluations × bins × test damping ratios (each term one complex
    /// exponential per impulse), for a budget.
    pub fn work(&self) -> f64 {
        self.work_counts().iter().map(|&n| n as f64).product()
    }

    /// The counts whose product is [`Calibration::work`]: shaper evaluations, PSD bins up to
    /// `max_frequency_hz`, test damping ratios.
    pub fn work_counts(&self) -> [usize; 3] {
        [
            self.evaluations(),
            self.psd.frequency_hz.len(),
            self.test_damping_ratios.len(),
        ]
    }

    /// Terms summed scoring the `move` (its fitted designs' residuals), for a budget.
    pub fn move_work(&self) -> f64 {
        self.moves.as_ref().map_or(0.0, |m| {
            m.work(
                self.psd.frequency_hz.last().copied().unwrap_or(0.0),
                self.psd.frequency_hz.len(),
                self.test_damping_ratios.len(),
            )
        })
    }

    /// Fit, choose, and fit the custom shaper.
    pub fn run(&self, progress: &Progress) -> Result<CalibrateResult, CalibrateError> {
        progress.add_total(self.evaluations() as u64);
        let scorer = Scorer {
            frequency_hz: &self.psd.frequency_hz,
            power: &self.psd.psd_xyz,
            test_damping_ratios: &self.test_damping_ratios,
            scv: self.scv,
        };
        let mut fits = Vec::with_capacity(self.shapers.len());
        for &s in &self.shapers {
            fits.push(fit_shaper(
                &scorer,
                s,
                self.damping_ratio,
                self.max_smoothing,
                progress,
            )?);
        }
        let best = choose(&mut fits).expect("at least one shaper is fitted");
        let row = |name: ShaperName, frequency_hz: Option<f64>, c: &Impulses| {
            let vibrations = scorer.vibrations(c);
            ShaperRow {
                name,
                frequency_hz,
                vibrations_percent: 100.0 * vibrations,
                smoothing: c.smoothing(SMOOTHING_ACCEL, self.scv),
                max_accel: scorer.max_accel(c),
                damping_ratio: self.damping_ratio,
                impulses: c.clone(),
                response: Response {
                    frequency_hz: self.psd.frequency_hz.clone(),
                    value: scorer.envelope(c),
                },
                reprapfirmware: reprap_line(c),
            }
        };
        let mut rows: Vec<ShaperRow> = fits
            .iter()
            .map(|f| {
                row(
                    f.shaper.into(),
                    Some(f.chosen.frequency_hz),
                    &f.chosen.impulses,
                )
            })
            .collect();
        let recommended = rows[best].clone();
        if self.custom {
            let target = fits[best].chosen.vibrations;
            if let Some(c) =
                custom::fit_custom(&scorer, &fits, self.damping_ratio, target, progress)?
            {
                rows.push(row(ShaperName::Custom, None, &c.impulses));
            }
        }
        let axis = match self.axis {
            Axis::X => "x",
            Axis::Y => "y",
        };
        let config = format!(
            "[input_shaper]\nshaper_type_{axis} = {}\nshaper_freq_{axis} = {:.1}\n",
            recommended.name.as_str(),
            recommended.frequency_hz.unwrap_or_default()
        );
        let moves = self
            .moves
            .as_ref()
            .map(|m| m.score(&self.psd.sum(), &rows, &self.test_damping_ratios));
        Ok(CalibrateResult {
            moves,
            shapers: rows,
            recommended,
            config,
            psd: self.psd.clone(),
            axis: self.axis,
            test_damping_ratios: self.test_damping_ratios.clone(),
            scv: self.scv,
        })
    }
}

type FieldLimitRef = crate::limits::FieldLimit;

/// Calibrate shapers on a resonance test (docs/calibrate.md).
pub fn calibrate(req: &CalibrateRequest) -> Result<CalibrateResult, CalibrateError> {
    Calibration::new(req)?.run(&Progress::new())
}

impl CalibrateResult {
    /// The lines Klipper's `calibrate_shaper` prints, then the custom shaper's, then the
    /// moves' table when there is one.
    pub fn text(&self) -> String {
        let mut out = String::new();
        for r in &self.shapers {
            let accel = match r.max_accel {
                Some(a) => format!("{:.0}", (a / 100.0).round() * 100.0),
                None => "(none)".to_string(),
            };
            match r.frequency_hz {
                Some(f) => out.push_str(&format!(
                    "Fitted shaper '{}' frequency = {f:.1} Hz (vibrations = {:.1}%, smoothing ~= {:.3})\n",
                    r.name.as_str(),
                    r.vibrations_percent,
                    r.smoothing
                )),
                None => out.push_str(&format!(
                    "Fitted custom shaper ({} impulses, {:.1} ms) (vibrations = {:.1}%, smoothing ~= {:.3})\n",
                    r.impulses.times.len(),
                    1e3 * r.impulses.duration(),
                    r.vibrations_percent,
                    r.smoothing
                )),
            }
            out.push_str(&format!(
                "To avoid too much smoothing with '{}', suggested max_accel <= {accel} mm/sec^2\n",
                r.name.as_str()
            ));
            if r.name == ShaperName::Custom {
                out.push_str(&format!("RepRapFirmware: {}\n", r.reprapfirmware));
            }
        }
        out.push_str(&format!(
            "Recommended shaper is {} @ {:.1} Hz\n",
            self.recommended.name.as_str(),
            self.recommended.frequency_hz.unwrap_or_default()
        ));
        out.push_str(&self.config);
        if let Some(m) = &self.moves {
            out.push_str(&m.text());
        }
        out
    }
}
