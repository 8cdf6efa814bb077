//! `cmdshape robustness`: run a Monte-Carlo robustness study (docs/robustness.md) in this
//! process, on every core, and print its result.

use std::path::PathBuf;
use std::process::ExitCode;

use cmdshape::limits::Valid;
use cmdshape::progress::Progress;
use cmdshape::robustness::{self, RobustnessError, RobustnessRequest};

use super::design::{parse_json, read_input};
use super::simulate::Format;

#[derive(clap::Args)]
pub struct Args {
    /// The study, JSON ("-" reads stdin): {"designs": [...], "uncertainty": {"k5":
    /// {"distribution": "normal", "spread": 0.1}, ...}, "samples", "seed", "per_sample"}
    /// and optional "robot", "controller", "simulation" sections, as `POST /api/robustness`.
    #[arg(long, value_name = "FILE", default_value = "-")]
    request: PathBuf,
    /// Output: json (the summary per design, the per-sample rows if asked, the provenance)
    /// or csv (the per-sample table if `per_sample`, else one row per design).
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
}

pub fn run(args: Args) -> ExitCode {
    match execute(&args) {
        Ok(text) => super::print(&text),
        Err(message) => {
            eprintln!("cmdshape robustness: {message}");
            ExitCode::FAILURE
        }
    }
}

fn execute(args: &Args) -> Result<String, String> {
    let text = read_input(&args.request)?;
    let request: RobustnessRequest = parse_json(&args.request.display().to_string(), &text)?;
    let named = |e: RobustnessError| match e.field() {
        Some(f) => format!("{f}: {e}"),
        None => e.to_string(),
    };
    let request = Valid::new(&request).map_err(named)?;
    let result = robustness::run(request, &Progress::new()).map_err(named)?;
    Ok(match args.format {
        Format::Json => super::json_text(&result)? + "\n",
        Format::Csv => super::csv_text(&result)?,
    })
}
