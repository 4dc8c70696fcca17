//! `atiim report`'s first pass: campaigns that `atiim import` makes from raw rig
//! records, imported again when what they were made from changed (docs/formats.md
//! "An import recipe", "atiim report").
//!
//! Every `datasets/raw/*/recipe.toml` of the project whose recipe names its `out`
//! campaign folder is checked against the record `inputs-import.json` in that
//! folder: SHA-256 of the recipe, the compounds file and each run's raw record and
//! map (the same records the reports keep, [`crate::report::provenance`]). When one
//! differs, a file the import wrote is gone, or `--force` is given, the campaign is
//! imported again (swapped in whole, as `atiim import` does) and the record written
//! after it. The fits and analyses on that campaign then see changed campaign files
//! in their own records and are rebuilt by the passes after this one: one command
//! after new rig tests. A recipe without `out` is imported by hand (`atiim import
//! RECIPE --out DIR`) and skipped here.

use crate::io::import::campaign::import;
use crate::io::import::recipe::{self, Recipe};
use crate::report::provenance::{
    hash_inputs, invalidate, program, record, recorded, stale_because, Provenance,
};
use std::path::{Path, PathBuf};

/// The record's kind: `inputs-import.json`.
pub const KIND: &str = "import";

/// One recipe's outcome, for the index and the summary.
#[derive(Debug, Clone)]
pub struct ImportEntry {
    pub name: String,
    /// The campaign folder (empty when the recipe could not be read)
    pub dir: PathBuf,
    pub status: String,
    pub done: String,
    pub ok: bool,
}

/// Every file the import of `r` reads.
fn inputs(r: &Recipe) -> Vec<PathBuf> {
    let mut files = vec![r.file.clone(), r.compounds.clone()];
    for run in &r.runs {
        files.push(run.record.clone());
        files.push(run.map.clone());
    }
    files
}

/// Imports again each recipe whose campaign is not current; one entry per recipe
/// that names its `out` (and one per recipe that cannot be read).
pub fn import_pass(root: &Path, force: bool) -> Vec<ImportEntry> {
    let mut entries = Vec::new();
    for file in super::owners::recipes(root) {
        let stem = file
            .parent()
            .and_then(Path::file_name)
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let failed = |name: String, dir: PathBuf, why: String| ImportEntry {
            name,
            dir,
            status: format!("failed: {why}"),
            done: "failed".into(),
            ok: false,
        };
        let r = match recipe::read(&file) {
            Ok(r) => r,
            Err(errors) => {
                for e in &errors {
                    eprintln!("report {stem}: import: {e}");
                }
                let first = errors.first().map(ToString::to_string).unwrap_or_default();
                entries.push(failed(stem, PathBuf::new(), first));
                continue;
            }
        };
        let Some(out) = r.out.clone() else {
            continue;
        };
        // one writer of the campaign from this check to its record; and the campaign
        // must be this recipe's (no report's folder, no other campaign: `import --force`
        // by hand replaces one)
        let claim = super::owners::claim_out(&file, "import", &out, None).and_then(|lock| {
            crate::io::import::campaign::check_out(&r, &out, false)?;
            Ok(lock)
        });
        let _lock = match claim {
            Ok(lock) => lock,
            Err(e) => {
                eprintln!("report {}: import: {e}", r.name);
                entries.push(failed(r.name.clone(), out, e.to_string()));
                continue;
            }
        };
        let inputs = match hash_inputs(&inputs(&r), root) {
            Ok(i) => i,
            Err(e) => {
                eprintln!("report {}: import: {e}", r.name);
                entries.push(failed(r.name.clone(), out, e.to_string()));
                continue;
            }
        };
        let now = Provenance {
            kind: KIND.to_string(),
            program: program(KIND),
            inputs,
            ok: None,
            outputs: Vec::new(),
            output_sha256: Default::default(),
        };
        let before = recorded(&out, KIND);
        let why = if force {
            Some("--force".to_string())
        } else {
            stale_because(&out, before.as_ref(), &now)
        };
        let Some(why) = why else {
            eprintln!("report {}: import: up to date", r.name);
            entries.push(ImportEntry {
                name: r.name.clone(),
                dir: out,
                status: "up to date".into(),
                done: "up to date".into(),
                ok: true,
            });
            continue;
        };
        eprintln!("report {}: import: importing again ({why})", r.name);
        if let Err(e) = invalidate(&out, KIND) {
            entries.push(failed(r.name.clone(), out, e.to_string()));
            continue;
        }
        // (its ownership checked above, before the record went)
        match import(&r, &out, true, &|_, _| {}) {
            Ok(done) => {
                for w in &done.warnings {
                    eprintln!("{w}");
                }
                match record(&out, &now, true, &[]) {
                    Ok(()) => entries.push(ImportEntry {
                        name: r.name.clone(),
                        dir: out,
                        status: format!("up to date ({} runs)", done.rows.len()),
                        done: format!("imported ({} runs)", done.rows.len()),
                        ok: true,
                    }),
                    Err(e) => entries.push(failed(r.name.clone(), out, e.to_string())),
                }
            }
            Err(f) => {
                for e in &f.errors {
                    eprintln!("report {}: import: {e}", r.name);
                }
                let first = f.errors.first().cloned().unwrap_or_default();
                let more = f.errors.len().saturating_sub(1);
                let why = if more > 0 {
                    format!("{first} (and {more} more)")
                } else {
                    first
                };
                entries.push(failed(r.name.clone(), out, why));
            }
        }
    }
    entries
}
