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
