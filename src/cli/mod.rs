//! The command line: parse, call the library, map errors to exit codes
//! (0 done, 1 a failure it explains, 2 bad usage — docs/formats.md).

pub mod compare;
pub mod export;
pub mod fit;
pub mod import;
pub mod owners;
pub mod paper_table2;
pub mod plan;
pub mod posterior;
pub mod predict;
pub mod progress;
pub mod report;
pub mod report_import;
pub mod sensitivity;
pub mod simulate;
pub mod synth;
pub mod synth_map;
pub mod validate;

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
    /// A command that found several errors, every one listed, and wrote nothing
    /// (`atiim import`): each error, then the summary (the binary prints each error
    /// as `atiim: error: …` and the summary after them).
    #[error("{}", failed_text(errors, summary))]
    Failed {
        errors: Vec<String>,
        summary: String,
    },
}

fn failed_text(errors: &[String], summary: &str) -> String {
    let mut lines: Vec<&str> = errors.iter().map(String::as_str).collect();
    lines.push(summary);
    lines.join("\n")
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
    /// Fit experiments on one campaign and score them per tire (AIC, AICc, BIC, cross-validation).
    Compare(compare::CompareArgs),
    /// Hand the calibrated model on: Magic Formula 6.1 `.tir` files (`atiim export tir`).
    Export(export::ExportArgs),
    /// Calibrate f, d, ∇z, l (or any inputs) per tire and write the report folder.
    Fit(fit::FitArgs),
    /// Turn raw rig records (TYDEX, CSV time series) into a campaign, by a recipe.
    Import(import::ImportArgs),
    /// The paper's Table 2 beside the model's values (reports/paper-table2).
    PaperTable2(paper_table2::PaperTable2Args),
    /// Which rig tests to run next: greedy D-optimal design on the fit's information.
    Plan(plan::PlanArgs),
    /// Sample each tire's posterior from the fit's optimum (an experiment's [posterior]).
    Posterior(posterior::PosteriorArgs),
    /// The fitted model on a grid of slip, speed, load or ice temperature, with a 95 % band.
    Predict(predict::PredictArgs),
    /// Rebuild every report whose inputs changed, and the index (reports/index.html).
    Report(report::ReportArgs),
    /// Sobol, Morris and local sensitivity of outputs to inputs (an experiment's [sensitivity]).
    Sensitivity(sensitivity::SensitivityArgs),
    /// Run the forward model on one pressure map.
    Simulate(Box<simulate::SimulateArgs>),
    /// Write a synthetic campaign (maps, tests, truth) from a TOML design.
    Synth(synth::SynthArgs),
    /// Write one synthetic contact-pressure map as a Tekscan export.
    SynthMap(synth_map::SynthMapArgs),
    /// Check a campaign, compounds file or experiment and list every problem.
    Validate(validate::ValidateArgs),
}

/// Reads an experiment for a command: its common part and `[fit]`, then each
/// analysis table by the module that owns it, so that every command (and `atiim
/// report`) refuses a file with an error in any of its tables, as `validate` does,
/// before any work.
pub fn read_experiment(path: &std::path::Path) -> Result<crate::calibrate::Experiment, IoError> {
    let e = crate::calibrate::experiment::read(path)?;
    match validate::analysis_table_errors(&e).into_iter().next() {
        Some(err) => Err(err),
        None => Ok(e),
    }
}

/// Most threads a run takes (`RAYON_NUM_THREADS`, the Python module's `threads`):
/// far above any machine's cores, and far below a count whose start-up alone takes
/// seconds (a million threads start one by one and hang the call).
pub const MAX_THREADS: usize = 1024;

/// Why a thread count is refused (None: 1 ≤ n ≤ [`MAX_THREADS`]); `what` names where
/// it was given.
pub fn threads_refused(what: &str, n: usize) -> Option<String> {
    (n == 0 || n > MAX_THREADS).then(|| {
        format!(
            "{what} = {n}: give 1 to {MAX_THREADS} threads (or leave it unset for one per core)"
        )
    })
}

/// `RAYON_NUM_THREADS` checked before rayon reads it: a number of 1 to
/// [`MAX_THREADS`], or unset (rayon's 0, one per core, is taken as unset).
fn check_thread_env() -> Result<(), CliError> {
    let Ok(v) = std::env::var("RAYON_NUM_THREADS") else {
        return Ok(());
    };
    match v.trim().parse::<usize>() {
        Ok(0) => Ok(()),
        Ok(n) => {
            threads_refused("RAYON_NUM_THREADS", n).map_or(Ok(()), |m| Err(CliError::Input(m)))
        }
        Err(_) => Err(CliError::Input(format!(
            "RAYON_NUM_THREADS = {v:?}: not a whole number of threads (1 to {MAX_THREADS})"
        ))),
    }
}

/// Runs the command line and returns the process exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    if let Err(e) = check_thread_env() {
        eprintln!("atiim: error: {e}");
        return 1;
    }
    match dispatch(cli.command) {
        Ok(true) => 0,
        Ok(false) => 1,
        Err(CliError::Failed { errors, summary }) => {
            for e in &errors {
                eprintln!("atiim: error: {e}");
            }
            eprintln!("atiim: {summary}");
            1
        }
        Err(e) => {
            eprintln!("atiim: error: {e}");
            1
        }
    }
}

/// A command line (without the program's name) run in-process, as `atiim` runs it:
/// `Ok(false)` where the command exits 1 with its report written (a tire whose fit
/// failed), the error where it prints one. A usage error is an error here (the
/// binary prints clap's usage and exits 2). The Python module runs its commands so.
pub fn run_args<I, T>(args: I) -> Result<bool, CliError>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let argv =
        std::iter::once(std::ffi::OsString::from("atiim")).chain(args.into_iter().map(Into::into));
    let cli = Cli::try_parse_from(argv).map_err(|e| CliError::Input(e.to_string()))?;
    dispatch(cli.command)
}

fn dispatch(command: Command) -> Result<bool, CliError> {
    match command {
        Command::Compare(args) => compare::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Fit(args) => fit::run(&args),
        Command::Import(args) => import::run(&args),
        Command::PaperTable2(args) => paper_table2::run(&args).map(|()| true),
        Command::Plan(args) => plan::run(&args).map(|()| true),
        Command::Posterior(args) => posterior::run(&args),
        Command::Predict(args) => predict::run(&args).map(|()| true),
        Command::Report(args) => report::run(&args),
        Command::Sensitivity(args) => sensitivity::run(&args).map(|()| true),
        Command::Simulate(args) => simulate::run(&args).map(|()| true),
        Command::Synth(args) => synth::run(&args).map(|()| true),
        Command::SynthMap(args) => synth_map::run(&args).map(|()| true),
        Command::Validate(args) => validate::run(&args),
    }
}
