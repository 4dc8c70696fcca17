//! `atiim import RECIPE.toml [--out DIR]`: raw rig records (TYDEX or delimited time
//! series) to a campaign folder, one `tests.csv` row per run (docs/formats.md "An
//! import recipe").
//!
//! The recipe is checked whole first (every error with its line and key); then each
//! record is read, its steady window found and averaged, and the campaign written
//! beside `--out` (else the recipe's `out`), checked as `atiim validate` checks it,
//! and swapped in whole. Any error exits 1 and leaves the previous campaign as it
//! was; the campaign's warnings are printed and do not fail the import.

use super::progress::Progress;
use super::CliError;
use crate::io::import::campaign::import;
use crate::io::import::recipe;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The import recipe (docs/formats.md "An import recipe")
    pub recipe: PathBuf,
    /// The campaign folder to write (replaced whole; default: the recipe's `out`)
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the import; Ok(false) when it failed with errors it printed.
pub fn run(a: &ImportArgs) -> Result<bool, CliError> {
    let recipe = match recipe::read(&a.recipe) {
        Ok(r) => r,
        Err(errors) => {
            for e in &errors {
                eprintln!("atiim: error: {e}");
            }
            eprintln!(
                "atiim: {}: {} error{} in the recipe; nothing imported",
                a.recipe.display(),
                errors.len(),
                if errors.len() == 1 { "" } else { "s" }
            );
            return Ok(false);
        }
    };
    let out = a
        .out
        .clone()
        .or_else(|| recipe.out.clone())
        .ok_or_else(|| {
            CliError::Input(format!(
                "{}: no campaign folder to write: give --out DIR (or `out` in the recipe)",
                a.recipe.display()
            ))
        })?;
    let progress = Progress::new("import", recipe.runs.len() as u64);
    let result = import(&recipe, &out, &|k, _| progress.set(k as u64));
    progress.finish();
    match result {
        Ok(done) => {
            for n in &done.notes {
                eprintln!("note: {n}");
            }
            for w in &done.warnings {
                eprintln!("{w}");
            }
            for line in &done.summary {
                println!("{line}");
            }
            println!(
                "imported {} run{} into {} ({} warning{})",
                done.rows.len(),
                if done.rows.len() == 1 { "" } else { "s" },
                out.display(),
                done.warnings.len(),
                if done.warnings.len() == 1 { "" } else { "s" }
            );
            Ok(true)
        }
        Err(failed) => {
            for w in &failed.warnings {
                eprintln!("{w}");
            }
            for e in &failed.errors {
                eprintln!("atiim: error: {}", e.strip_prefix("error: ").unwrap_or(e));
            }
            if out.exists() {
                eprintln!("atiim: nothing imported; {} is as it was", out.display());
            } else {
                eprintln!("atiim: nothing imported; {} not written", out.display());
            }
            Ok(false)
        }
    }
}
