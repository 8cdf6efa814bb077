//! `cmdshape identify FILE`: modes and damping of a measured record (docs/method.md §7), the same
//! request and result as `POST /api/identify`.

use std::process::ExitCode;

use cmdshape::identify::{
    Detrend, FreeDecayMode, FreeDecayOptions, IdentifyRequest, PeakOptions, Units, WelchOptions,
    WelchWindow, identify,
};

use super::simulate::Format;

#[derive(clap::Args)]
pub struct Args {
    /// The record: Klipper's raw accelerometer CSV, cmdshape's simulation CSV, any CSV with
    /// a time column, or a JSON identification request (`.json`).
    file: std::path::PathBuf,
    /// The CSV's acceleration columns, comma-separated (default: by the format's header).
    #[arg(long, value_delimiter = ',')]
    columns: Option<Vec<String>>,
    /// The CSV's time column (default: time, t, t_s or time_s).
    #[arg(long)]
    time_column: Option<String>,
    /// Units of the accelerations: m_s2, mm_s2 or g (default: mm_s2 for Klipper's CSV).
    #[arg(long, value_parser = parse_units)]
    units: Option<Units>,
    /// Welch segment length (samples).
    #[arg(long)]
    segment: Option<usize>,
    /// Welch overlap, a fraction in [0, 0.95].
    #[arg(long)]
    overlap: Option<f64>,
    /// Welch window: hann, hamming, blackman, kaiser or rectangular.
    #[arg(long, value_parser = parse_window)]
    window: Option<WelchWindow>,
    /// Detrending: mean, linear or none.
    #[arg(long, value_parser = parse_detrend)]
    detrend: Option<Detrend>,
    /// Peaks must reach this fraction of the largest power, (0, 1].
    #[arg(long)]
    threshold: Option<f64>,
    /// Most modes per channel, 1..=8.
    #[arg(long)]
    max_modes: Option<usize>,
    /// Band searched (Hz).
    #[arg(long)]
    min_frequency_hz: Option<f64>,
    #[arg(long)]
    max_frequency_hz: Option<f64>,
    /// Free-decay fit: auto (default: fitted where a decay or ringing is found), fit or off.
    #[arg(long, value_parser = parse_free_decay)]
    free_decay: Option<FreeDecayMode>,
    /// Fit the record as a free decay (matrix pencil) from here: seconds from the record's
    /// first sample, or a time on its clock.
    #[arg(long)]
    free_decay_start: Option<f64>,
    /// Output format: json (the full result) or csv (the PSDs).
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
}

fn parse_enum<T: serde::de::DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_string())).map_err(|e| e.to_string())
}

fn parse_units(s: &str) -> Result<Units, String> {
    parse_enum(s)
}

fn parse_window(s: &str) -> Result<WelchWindow, String> {
    parse_enum(s)
}

fn parse_detrend(s: &str) -> Result<Detrend, String> {
    parse_enum(s)
}

fn parse_free_decay(s: &str) -> Result<FreeDecayMode, String> {
    parse_enum(s)
}

pub fn run(args: Args) -> ExitCode {
    let text = match std::fs::read_to_string(&args.file) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("cmdshape identify: reading {}: {e}", args.file.display());
            return ExitCode::FAILURE;
        }
    };
    let is_json = args
        .file
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("json"));
    let request = if is_json {
        match super::design::parse_json::<IdentifyRequest>(&args.file.display().to_string(), &text)
        {
            Ok(r) => r,
            Err(e) => {
                eprintln!("cmdshape identify: {e}");
                return ExitCode::FAILURE;
            }
        }
    } else {
        IdentifyRequest {
            csv: Some(text),
            time_column: args.time_column,
            columns: args.columns,
            units: args.units,
            welch: WelchOptions {
                segment: args.segment,
                overlap: args.overlap,
                window: args.window.unwrap_or_default(),
                detrend: args.detrend.unwrap_or_default(),
            },
            peaks: PeakOptions {
                threshold: args.threshold,
                max_modes: args.max_modes,
                min_frequency_hz: args.min_frequency_hz,
                max_frequency_hz: args.max_frequency_hz,
                harmonic_tolerance: None,
            },
            free_decay: (args.free_decay.is_some() || args.free_decay_start.is_some()).then_some(
                FreeDecayOptions {
                    mode: args.free_decay,
                    start: args.free_decay_start,
                    order: None,
                },
            ),
            ..IdentifyRequest::default()
        }
    };
    let result = match identify(&request) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cmdshape identify: {e}");
            return ExitCode::FAILURE;
        }
    };
    let text = match args.format {
        Format::Json => match super::json_text(&result) {
            Ok(s) => s + "\n",
            Err(e) => {
                eprintln!("cmdshape identify: {e}");
                return ExitCode::FAILURE;
            }
        },
        Format::Csv => match super::csv_text(&result) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("cmdshape identify: {e}");
                return ExitCode::FAILURE;
            }
        },
    };
    super::print(&text)
}
