//! `cmdshape modes`: the robot's link modes over θ2 (thesis Fig. 2.4; docs/method.md §4.2).

use std::io::Write;
use std::process::ExitCode;

use cmdshape::robot::{ControllerParams, LinkModes, ModeTable, RobotParams, defaults, mode_table};

use super::simulate::Format;

#[derive(clap::Args)]
pub struct Args {
    /// Link-2 angles θ2 (rad), comma-separated; default 0, 0.1, …, 3.1 and π.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    theta2: Option<Vec<f64>>,
    /// Proportional gain Kp of both motors (1/s²).
    #[arg(long, default_value_t = defaults::KP)]
    kp: f64,
    /// Derivative gain Kv of both motors (1/s).
    #[arg(long, default_value_t = defaults::KV)]
    kv: f64,
    /// Output format: json or csv.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
}

pub fn run(args: Args) -> ExitCode {
    let theta2 = args.theta2.clone().unwrap_or_else(|| {
        let mut grid: Vec<f64> = (0..32).map(|i| 0.1 * f64::from(i)).collect();
        grid.push(std::f64::consts::PI);
        grid
    });
    let controller = ControllerParams {
        kp: [args.kp; 2],
        kv: [args.kv; 2],
        ..ControllerParams::default()
    };
    let table = match mode_table(&RobotParams::default(), &controller, &theta2) {
        Ok(table) => table,
        Err(e) => {
            eprintln!("cmdshape modes: {e}");
            return ExitCode::FAILURE;
        }
    };
    match print(&table, args.format) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cmdshape modes: {e}");
            ExitCode::FAILURE
        }
    }
}

fn print(table: &[LinkModes], format: Format) -> Result<(), Box<dyn std::error::Error>> {
    let mut out = std::io::stdout().lock();
    match format {
        Format::Json => {
            out.write_all(super::json_text(&table)?.as_bytes())?;
            writeln!(out)?;
        }
        Format::Csv => {
            let table = ModeTable::from_rows(table);
            out.write_all(super::csv_text(&table)?.as_bytes())?
        }
    }
    Ok(())
}
