//! Command-line interface: `cmdshape [serve|design|simulate|modes]`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod design;
mod serve;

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
}

impl Cli {
    pub fn run(self) -> ExitCode {
        match self.command {
            Some(Command::Design(args)) => design::run(args),
            Some(Command::Serve(args)) => serve::run(args),
            None => serve::run(serve::Args::default()),
        }
    }
}
