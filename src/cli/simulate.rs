//! `cmdshape simulate`: run a simulation request (or a bare trajectory) and print the result.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use cmdshape::robot::{SimulationRequest, simulate};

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
    /// A simulation request, JSON ("-" reads stdin): {"design": {...}} or
    /// {"trajectory": {...}}, with optional "robot", "controller", "simulation" sections.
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
        (Some(path), _) => serde_json::from_str::<SimulationRequest>(&read_input(path)?)
            .map_err(|e| format!("{}: {e}", path.display()))?,
        (None, Some(path)) => SimulationRequest::from_trajectory(parse_trajectory(path)?),
        (None, None) => SimulationRequest::from_design(args.design.request()),
    };
    let result = simulate(&request).map_err(|e| e.to_string())?;
    let mut out = std::io::stdout().lock();
    match args.format {
        Format::Json => serde_json::to_writer(&mut out, &result).map_err(|e| e.to_string())?,
        Format::Csv => {
            eprintln!(
                "{}",
                serde_json::to_string(&result.metrics).map_err(|e| e.to_string())?
            );
            out.write_all(super::csv_text(&result)?.as_bytes())
                .map_err(|e| e.to_string())?;
        }
    }
    writeln!(out).map_err(|e| e.to_string())
}

const TRAJECTORY_COLUMNS: [&str; 7] = [
    "t",
    "acceleration_1",
    "acceleration_2",
    "velocity_1",
    "velocity_2",
    "position_1",
    "position_2",
];

/// A trajectory from JSON (text starting with `{`) or from CSV with named columns.
fn parse_trajectory(path: &Path) -> Result<MotorTrajectory, String> {
    let text = read_input(path)?;
    let at = |line: usize, e: String| format!("{}:{line}: {e}", path.display());
    if text.trim_start().starts_with('{') {
        return serde_json::from_str(&text).map_err(|e| at(e.line(), e.to_string()));
    }
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| at(1, "empty file".into()))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let index: Vec<usize> = TRAJECTORY_COLUMNS
        .iter()
        .map(|c| {
            names.iter().position(|n| n == c).ok_or_else(|| {
                at(
                    1,
                    format!(
                        "no column {c}: the header needs {}",
                        TRAJECTORY_COLUMNS.join(",")
                    ),
                )
            })
        })
        .collect::<Result<_, _>>()?;
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); TRAJECTORY_COLUMNS.len()];
    for (n, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(at(
                n + 1,
                format!("{} cells, the header has {}", cells.len(), names.len()),
            ));
        }
        for (column, &i) in columns.iter_mut().zip(&index) {
            column.push(
                cells[i]
                    .parse()
                    .map_err(|_| at(n + 1, format!("{:?} is not a number", cells[i])))?,
            );
        }
    }
    let mut columns = columns.into_iter();
    let mut next = || columns.next().unwrap_or_default();
    let t = next();
    let (a1, a2, v1, v2, p1, p2) = (next(), next(), next(), next(), next(), next());
    Ok(MotorTrajectory {
        t,
        acceleration: vec![a1, a2],
        velocity: vec![v1, v2],
        position: vec![p1, p2],
    })
}
