//! `cmdshape simulate`: run a simulation request (or a bare trajectory) and print the result.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cmdshape::json::{FromJson, ToJson};
use cmdshape::limits::Valid;
use cmdshape::modal::simulate_modal;
use cmdshape::plant::Simulation;
use cmdshape::robot::{SimulationRequest, simulate};
use cmdshape::table::Tabular;

use super::design::read_input;
use cmdshape::shaping::MotorTrajectory;

/// What to print.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// The whole result as JSON.
    Json,
    /// The table as CSV (for `simulate`, the metrics go to stderr as JSON).
    Csv,
}

/// Without `--request` or `--trajectory`, simulates the design the design flags describe
/// (default: the benchmark `l1` ramped sinusoid).
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("input").args(["request", "trajectory"])))]
pub struct Args {
    /// A simulation request, JSON ("-" reads stdin), as `POST /api/simulate` takes it:
    /// {"design": {...}} or {"trajectory": {...}}, with optional "robot", "controller",
    /// "simulation" sections and "output" (the series and points of the JSON; a CSV is the
    /// whole table), or a modal plant with "plant": {"kind": "modal", "modes", "damping"}.
    #[arg(long, value_name = "FILE")]
    request: Option<PathBuf>,
    /// A sampled motor trajectory to simulate with every section at its default: JSON
    /// {"t", "acceleration", "velocity", "position"} or CSV with the header
    /// t,acceleration_1,acceleration_2,velocity_1,velocity_2,position_1,position_2.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
    /// Output format: json (metrics and time series) or csv (time series).
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
    #[command(flatten)]
    design: super::design::DesignFlags,
}

pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("cmdshape simulate: {message}");
            ExitCode::FAILURE
        }
    }
}

fn execute(args: &Args) -> Result<(), String> {
    let request = match (&args.request, &args.trajectory) {
        (Some(path), _) => {
            let body = serde_json::Value::from_json(&read_input(path)?)
                .map_err(|e| format!("{}: {}", path.display(), e.inner()))?;
            Simulation::from_json(body).map_err(|e| format!("{}: {e}", path.display()))?
        }
        (None, Some(path)) => Simulation::Robot(Box::new(SimulationRequest::from_trajectory(
            parse_trajectory(path)?,
        ))),
        (None, None) => Simulation::Robot(Box::new(SimulationRequest::from_design(
            args.design.request(),
        ))),
    };
    match &request {
        Simulation::Robot(req) => {
            let result = simulate(req).map_err(|e| e.to_string())?;
            print_result(args.format, &result, &result.metrics, || {
                result.shaped(&req.output)
            })
        }
        Simulation::Modal(req) => {
            let checked = Valid::new(&**req).map_err(|e| e.to_string())?;
            let result = simulate_modal(checked).map_err(|e| e.to_string())?;
            print_result(args.format, &result, &result.metrics, || {
                result.shaped(&req.output)
            })
        }
    }
}

/// JSON: the answer `view` makes; CSV: the whole table, the metrics to stderr as JSON.
fn print_result<V: ToJson>(
    format: Format,
    result: &impl Tabular,
    metrics: &dyn ToJson,
    view: impl FnOnce() -> V,
) -> Result<(), String> {
    let mut out = std::io::stdout().lock();
    match format {
        Format::Json => out
            .write_all(super::json_text(&view())?.as_bytes())
            .map_err(|e| e.to_string())?,
        Format::Csv => {
            eprintln!("{}", super::json_text(metrics)?);
            out.write_all(super::csv_text(result)?.as_bytes())
                .map_err(|e| e.to_string())?;
        }
    }
    writeln!(out).map_err(|e| e.to_string())
}

/// A trajectory from JSON (text starting with `{`) or from CSV with named columns.
fn parse_trajectory(path: &Path) -> Result<MotorTrajectory, String> {
    let text = read_input(path)?;
    if text.trim_start().starts_with('{') {
        return MotorTrajectory::from_json(&text)
            .map_err(|e| format!("{}:{}: {}", path.display(), e.inner().line(), e.inner()));
    }
    MotorTrajectory::from_csv(&text).map_err(|e| format!("{}:{e}", path.display()))
}
