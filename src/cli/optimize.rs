//! `cmdshape optimize`: a command optimised against the simulated robot (docs/optimize.md),
//! the request of `POST /api/optimize` from a file, stdin or flags.

use std::path::PathBuf;
use std::process::ExitCode;

use cmdshape::limits::Valid;
use cmdshape::optimize::{Objective, OptimizeRequest, limits, optimize};
use cmdshape::progress::Progress;

use super::design::{parse_json, read_input};

/// What to print.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// The whole result as JSON.
    Json,
    /// The history as CSV (iteration, objective); the metrics go to stderr as JSON.
    Csv,
}

/// Without `--request`, optimises the design the design flags describe (default: the
/// benchmark `l1` ramped sinusoid at ρ = 0.5) on the default robot.
#[derive(clap::Args)]
pub struct Args {
    /// An optimisation request, JSON ("-" reads stdin), as `POST /api/optimize` takes it:
    /// {"design", "robot", "controller", "simulation", "objective", "robust",
    /// "max_iterations"}; replaces the other flags.
    #[arg(long, value_name = "FILE")]
    request: Option<PathBuf>,
    /// What to minimise: a_rv, delta_xy or a_rv_and_delta_xy.
    #[arg(long, value_parser = api_name, default_value = "a_rv")]
    objective: Objective,
    #[arg(long, help = limits::MAX_ITERATIONS.help("Levenberg–Marquardt iterations"), default_value_t = cmdshape::optimize::defaults::max_iterations())]
    max_iterations: usize,
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
    #[command(flatten)]
    design: super::design::DesignFlags,
}

fn api_name(s: &str) -> Result<Objective, String> {
    serde_json::from_value(serde_json::Value::String(s.to_owned())).map_err(|e| e.to_string())
}

pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(text) => super::print(&text),
        Err(message) => {
            eprintln!("cmdshape optimize: {message}");
            ExitCode::FAILURE
        }
    }
}

fn execute(args: &Args) -> Result<String, String> {
    let request = match &args.request {
        Some(path) => {
            parse_json::<OptimizeRequest>(&path.display().to_string(), &read_input(path)?)?
        }
        None => OptimizeRequest {
            design: args.design.request(),
            objective: args.objective,
            max_iterations: args.max_iterations,
            ..OptimizeRequest::default()
        },
    };
    let request = Valid::new(&request).map_err(|e| e.to_string())?;
    let result = optimize(request, &Progress::new()).map_err(|e| e.to_string())?;
    match args.format {
        Format::Json => Ok(super::json_text(&result)? + "\n"),
        Format::Csv => {
            eprintln!("{}", super::json_text(&result.metrics)?);
            super::csv_text(&result)
        }
    }
}
