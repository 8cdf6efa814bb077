//! Command-line interface:
//! `cmdshape [serve|design|simulate|modes|identify|calibrate|robustness|batch|optimize]`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use cmdshape::json::ToJson;

mod batch;
mod calibrate;
mod design;
mod identify;
mod modes;
mod optimize;
mod robustness;
mod serve;
mod simulate;

#[derive(Parser)]
#[command(name = "cmdshape", version, about = "Command shaping workbench")]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Serve the REST API and the browser page (the default with no subcommand).
    Serve(serve::Args),
    /// Design a shaped command and print it as JSON or CSV.
    Design(design::Args),
    /// Simulate a move on the robot under its controller; print metrics and time series.
    Simulate(simulate::Args),
    /// Print the robot's link modes (natural frequencies) over the link-2 angle.
    Modes(modes::Args),
    /// Modes and damping of a measured acceleration record (CSV or JSON).
    Identify(identify::Args),
    /// Optimise a command's coefficients against the simulated robot; print the result.
    Optimize(optimize::Args),
    /// A printer's input shaper from its resonance test (Klipper's CSVs), and a custom one.
    Calibrate(calibrate::Args),
    /// A Monte-Carlo robustness study of commands over model uncertainty.
    Robustness(robustness::Args),
    /// JSON lines of requests on stdin (design, simulate, optimize, a robustness study or its
    /// shard), one JSON answer line per request on stdout.
    Batch(batch::Args),
}

/// A result as the API's CSV download (the same table and writer, so the columns cannot
/// drift).
pub fn csv_text(result: &impl cmdshape::table::Tabular) -> Result<String, String> {
    let bytes = result
        .table()
        .and_then(|t| t.to_csv())
        .map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// A result as JSON, refused (naming where) if it holds a NaN or an infinity, which
/// serde_json would write as `null` (the API's check). The library writes it
/// ([`cmdshape::json`]): no serde code of a result is compiled into the binary.
pub fn json_text(result: &dyn ToJson) -> Result<String, String> {
    let bytes = result.to_json().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// Write to standard output; a closed pipe (`| head`) ends quietly, not with a panic.
pub fn print(text: &str) -> ExitCode {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cmdshape: writing the output: {e}");
            ExitCode::FAILURE
        }
    }
}

impl Cli {
    pub fn run(self) -> ExitCode {
        match self.command {
            Some(Command::Design(args)) => design::run(args),
            Some(Command::Simulate(args)) => simulate::run(args),
            Some(Command::Modes(args)) => modes::run(args),
            Some(Command::Identify(args)) => identify::run(args),
            Some(Command::Optimize(args)) => optimize::run(args),
            Some(Command::Calibrate(args)) => calibrate::run(args),
            Some(Command::Robustness(args)) => robustness::run(args),
            Some(Command::Batch(args)) => batch::run(args),
            Some(Command::Serve(args)) => serve::run(args),
            None => serve::run(serve::Args::default()),
        }
    }
}
