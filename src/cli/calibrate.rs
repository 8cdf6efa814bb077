//! `cmdshape calibrate FILE`: a printer's input shaper from its resonance test
//! (docs/calibrate.md), the same request and result as `POST /api/calibrate`. FILE is a
//! resonance CSV (`freq,psd_x,…`, or Klipper's `calibration_data_*`), a raw accelerometer
//! CSV (`#time,accel_x,accel_y,accel_z`), or a JSON calibration request (`.json`).

use std::process::ExitCode;

use cmdshape::calibrate::{Axis, CalibrateRequest, ClassicShaper, PrinterMove, calibrate};
use cmdshape::identify::IdentifyRequest;

/// Output format: the lines Klipper prints, the full JSON result, or the table as CSV.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Text,
    Json,
    Csv,
}

#[derive(clap::Args)]
pub struct Args {
    /// A resonance CSV, Klipper's calibration_data CSV, a raw accelerometer CSV, or a JSON
    /// calibration request (`.json`).
    file: std::path::PathBuf,
    /// Classic shapers fitted, comma-separated (zv, mzv, zvd, ei, 2hump_ei, 3hump_ei).
    #[arg(long, value_delimiter = ',', value_parser = parse_shaper)]
    shapers: Option<Vec<ClassicShaper>>,
    /// Leave the custom shaper out.
    #[arg(long)]
    no_custom: bool,
    /// ζ_s the shapers are built for, [0, 0.2] (default 0.1).
    #[arg(long)]
    damping_ratio: Option<f64>,
    /// Square corner velocity (mm/s), [0, 100] (default 5).
    #[arg(long)]
    scv: Option<f64>,
    /// Largest smoothing of a candidate frequency (mm).
    #[arg(long)]
    max_smoothing: Option<f64>,
    /// Bins at or below this count (Hz, default 200).
    #[arg(long)]
    max_frequency_hz: Option<f64>,
    /// Test damping ratios, comma-separated (default 0.075,0.1,0.15).
    #[arg(long, value_delimiter = ',')]
    test_damping_ratios: Option<Vec<f64>>,
    /// The axis of the printer.cfg lines: x or y (default: from a `_x_`/`_y_` in the file
    /// name, else x).
    #[arg(long, value_parser = parse_axis)]
    axis: Option<Axis>,
    /// Also score every command on a move of this distance (mm) at --move-accel
    /// (docs/calibrate.md, Moves).
    #[arg(long, value_name = "MM", requires = "move_accel")]
    move_distance: Option<f64>,
    /// The move's acceleration (mm/s²): every command's peak.
    #[arg(long, value_name = "MM_S2", requires = "move_distance")]
    move_accel: Option<f64>,
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

fn parse_enum<T: serde::de::DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_string())).map_err(|e| e.to_string())
}

fn parse_shaper(s: &str) -> Result<ClassicShaper, String> {
    parse_enum(s)
}

fn parse_axis(s: &str) -> Result<Axis, String> {
    parse_enum(s)
}

/// The request for a CSV file: a raw record when its header is Klipper's raw one.
fn csv_request(text: String) -> CalibrateRequest {
    let raw = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with("##"))
        .is_some_and(|h| h.trim_start_matches('#').trim().starts_with("time"));
    if raw {
        CalibrateRequest {
            record: Some(Box::new(IdentifyRequest {
                csv: Some(text),
                ..IdentifyRequest::default()
            })),
            ..CalibrateRequest::default()
        }
    } else {
        CalibrateRequest {
            psd_csv: Some(text),
            ..CalibrateRequest::default()
        }
    }
}

pub fn run(args: Args) -> ExitCode {
    let fail = |e: &dyn std::fmt::Display| {
        eprintln!("cmdshape calibrate: {e}");
        ExitCode::FAILURE
    };
    let text = match std::fs::read_to_string(&args.file) {
        Ok(t) => t,
        Err(e) => return fail(&format!("reading {}: {e}", args.file.display())),
    };
    let is_json = args
        .file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let mut request = if is_json {
        match super::design::parse_json::<CalibrateRequest>(&args.file.display().to_string(), &text)
        {
            Ok(r) => r,
            Err(e) => return fail(&e),
        }
    } else {
        csv_request(text)
    };
    let name = args
        .file
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let from_name = if name.contains("_y_") || name.contains("_y.") {
        Some(Axis::Y)
    } else if name.contains("_x_") || name.contains("_x.") {
        Some(Axis::X)
    } else {
        None
    };
    request.axis = args.axis.or(request.axis).or(from_name);
    request.shapers = args.shapers.or(request.shapers);
    if args.no_custom {
        request.custom = Some(false);
    }
    request.damping_ratio = args.damping_ratio.or(request.damping_ratio);
    request.scv = args.scv.or(request.scv);
    request.max_smoothing = args.max_smoothing.or(request.max_smoothing);
    request.max_frequency_hz = args.max_frequency_hz.or(request.max_frequency_hz);
    request.test_damping_ratios = args.test_damping_ratios.or(request.test_damping_ratios);
    if let (Some(distance), Some(max_accel)) = (args.move_distance, args.move_accel) {
        request.printer_move = Some(PrinterMove {
            distance,
            max_accel,
            ..request.printer_move.unwrap_or_default()
        });
    }
    let result = match calibrate(&request) {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    let text = match args.format {
        Format::Text => result.text(),
        Format::Json => match super::json_text(&result) {
            Ok(s) => s + "\n",
            Err(e) => return fail(&e),
        },
        Format::Csv => match super::csv_text(&result) {
            Ok(s) => s,
            Err(e) => return fail(&e),
        },
    };
    super::print(&text)
}
