//! `atiim import RECIPE.toml [--out DIR] [--force]`: raw rig records (TYDEX or delimited time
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
    /// Replace a campaign this recipe's import did not write (a synthesized or
    /// measured campaign, another recipe's import): its files are lost
    #[arg(long)]
    pub force: bool,
}

/// Runs the import; [`CliError::Failed`] with every error when it failed (nothing
/// written).
pub fn run(a: &ImportArgs) -> Result<bool, CliError> {
    let recipe = match recipe::read(&a.recipe) {
        Ok(r) => r,
        Err(errors) => {
            return Err(CliError::Failed {
                summary: format!(
                    "{}: {} error{} in the recipe; nothing imported",
                    a.recipe.display(),
                    errors.len(),
                    if errors.len() == 1 { "" } else { "s" }
                ),
                errors: errors.iter().map(ToString::to_string).collect(),
            });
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
    // the folder's lock, and no report's folder nor another campaign's
    let _lock = super::owners::claim_out(&recipe.file, "import", &out, None)?;
    let progress = Progress::new("import", recipe.runs.len() as u64);
    let result = import(&recipe, &out, a.force, &|k, _| progress.set(k as u64));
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
            let summary = if out.exists() {
                format!("nothing imported; {} is as it was", out.display())
            } else {
                format!("nothing imported; {} not written", out.display())
            };
            Err(CliError::Failed {
                errors: failed
                    .errors
                    .iter()
                    .map(|e| e.strip_prefix("error: ").unwrap_or(e).to_string())
                    .collect(),
                summary,
            })
        }
    }
}
