//! The command line: parse, call the library, map errors to exit codes
//! (0 done, 1 a failure it explains, 2 bad usage — interfaces.md).

pub mod simulate;
pub mod synth_map;

use crate::io::IoError;
use crate::model::ModelError;
use clap::{Parser, Subcommand};

/// What a command can fail with; each message names the file, line or key at fault.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{context}: {source}")]
    Model { context: String, source: ModelError },
    /// A required input was given nowhere.
    #[error("{0}")]
    Input(String),
}

#[derive(Debug, Parser)]
#[command(
    name = "atiim",
    version,
    about = "ATIIM2.0 tire–ice friction workbench"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the forward model on one pressure map.
    Simulate(Box<simulate::SimulateArgs>),
    /// Write one synthetic contact-pressure map as a Tekscan export.
    SynthMap(synth_map::SynthMapArgs),
}

/// Runs the command line and returns the process exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::SynthMap(args) => synth_map::run(&args),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("atiim: error: {e}");
            1
        }
    }
}
