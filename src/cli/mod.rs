//! Command-line interface: `cmdshape [serve|design|simulate|modes]`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod design;

#[derive(Parser)]
#[command(name = "cmdshape", version, about = "Command shaping workbench")]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Design a shaped command and print it as JSON or CSV.
    Design(design::Args),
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
            None => {
                eprintln!("the server is not built yet: use `cmdshape design`");
                ExitCode::FAILURE
            }
        }
    }
}
