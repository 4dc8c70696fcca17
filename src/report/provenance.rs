//! What a report was made from: SHA-256 hashes of its experiment, campaigns (each
//! campaign.toml, tests.csv and every map they name), compounds and fixed-parameter
//! files, one per file, and the program version, kept in the report folder as
//! `inputs-fit.json` or `inputs-sensitivity.json` (a fit and a study may share a
//! folder), together with the names of the files the report wrote. Files are named
//! relative to the project (the folder holding `experiments/`), so that the record
//! does not depend on the working directory `atiim report` runs from.
//!
//! The record also says when the report was built (`built`, UTC), which the index
//! shows; a report that is not rebuilt keeps its record and so its time.
//!
//! `atiim report` rebuilds a report exactly when these differ, or when a file the
//! report wrote is gone. The record is removed before a rebuild starts and written
//! only after the rebuild succeeded, so a rebuild that was killed or failed is
//! rebuilt next time instead of being taken for current.

use crate::calibrate::Experiment;
use crate::io::campaign::{self, Campaign};
use crate::io::{atomic::write_atomic, IoError};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub fn hash_file(path: &Path) -> Result<String, IoError> {
    let bytes = crate::io::read_bytes(path)?;
    let mut h = Sha256::new();
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// A report's provenance record (`inputs-KIND.json`), typed: what it was made from
/// and, once the report is built, whether every tire had a result and which files
/// the rebuild wrote.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `fit`, `sensitivity`, `plan`, `posterior`, `predict` or `compare`
    pub kind: String,
    /// `atiim VERSION`
    pub program: String,
    /// Each input file, by its path relative to the project (the folder holding
    /// `experiments/`), to its SHA-256: the same project reported from another
    /// working directory has the same record.
    pub inputs: BTreeMap<String, String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ok: Option<bool>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outputs: Vec<String>,
    /// Each of `outputs` to its SHA-256 as the rebuild wrote it: a file changed after
    /// (edited by hand, or rewritten by a command run by hand into the folder) makes
    /// the report stale, so `atiim report` never calls changed files up to date.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub output_sha256: BTreeMap<String, String>,
}

/// The project an experiment (or comparison) file belongs to: the folder holding
/// its `experiments/` (or `comparisons/`) folder, or the file's own folder when it
/// is elsewhere.
pub fn project_root(file: &Path) -> PathBuf {
    let abs = crate::io::comparable_path(file);
    let dir = abs.parent().map(Path::to_path_buf).unwrap_or_default();
    match (dir.file_name(), dir.parent()) {
        (Some(n), Some(up)) if n == "experiments" || n == "comparisons" => up.to_path_buf(),
        _ => dir,
    }
}

/// `file` as the record names it: relative to `root` with `/` separators.
pub fn project_key(file: &Path, root: &Path) -> String {
    crate::io::relative_path(&crate::io::comparable_path(file), root)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Every file a `kind` report of `exp` reads: the experiment, each campaign with
/// its compounds, tests and maps, the fixed-parameter files, and for a plan its
/// candidates and the fit it takes its truth from.
pub fn input_files(exp: &Experiment, camps: &[Campaign], kind: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = vec![exp.file.clone()];
    for camp in camps {
        files.push(camp.meta.compounds.clone());
        files.push(camp.dir.join("campaign.toml"));
        files.push(camp.dir.join("tests.csv"));
        files.extend(camp.tests.iter().map(|t| t.map.clone()));
    }
    files.extend(side_inputs(exp, kind));
    files
}

/// The inputs of a `kind` report besides its experiment and campaigns — the files
/// another report may have written: the fixed-parameter file and, for a plan, its
/// candidates and the fit it takes its truth from.
pub fn side_inputs(exp: &Experiment, kind: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = exp.fixed.iter().cloned().collect();
    if kind == "plan" {
        // A table with errors stops the plan before any provenance is written.
        if let Ok(Some(p)) = crate::plan::settings::PlanTable::read(exp) {
            files.push(p.candidates);
            files.extend(p.settings.truth_from);
        }
    }
    files
}

/// Hashes `files` under their project keys.
pub fn hash_inputs(files: &[PathBuf], root: &Path) -> Result<BTreeMap<String, String>, IoError> {
    let mut inputs = BTreeMap::new();
    for f in files {
        if let std::collections::btree_map::Entry::Vacant(slot) = inputs.entry(project_key(f, root))
        {
            slot.insert(hash_file(f)?);
        }
    }
    Ok(inputs)
}

/// The SHA-256 of every file a `kind` report of `exp` on `camps` reads
/// ([`input_files`]), by project path: what a result made from them is keyed by.
pub fn input_hashes(
    exp: &Experiment,
    camps: &[Campaign],
    kind: &str,
) -> Result<BTreeMap<String, String>, IoError> {
    hash_inputs(&input_files(exp, camps, kind), &project_root(&exp.file))
}

/// The provenance record of a `kind` report of `exp` (before it is built).
pub fn provenance(exp: &Experiment, camps: &[Campaign], kind: &str) -> Result<Provenance, IoError> {
    let root = project_root(&exp.file);
    Ok(Provenance {
        kind: kind.to_string(),
        program: program(kind),
        inputs: hash_inputs(&input_files(exp, camps, kind), &root)?,
        ok: None,
        outputs: Vec::new(),
        output_sha256: Default::default(),
    })
}

/// The revision of each kind's method, where a change of the program changed what
/// that kind of report says for the same inputs. A report records it beside the
/// version (`atiim 0.1.0, compare method 2`), so that `atiim report` rebuilds
/// the reports the change concerns, and only those, instead of calling a report
/// made by the earlier method up to date. Bump a kind's entry with such a change.
const METHOD_REVISIONS: &[(&str, u32)] = &[
    // 2: every compared experiment scored with one σ per row (compare::Yardstick)
    ("compare", 2),
    // 2: the film-regime note gives a regime's share as the reason only where it is small
    // 3: replicates screened for outliers before pooling; the report states the estimate
    ("fit", 3),
    // 2: the ice held where the compounds differ most; bands drawn with their edges
    ("predict", 2),
    // 2: every tire's curves overlaid in the input's own unit (curves_INPUT.svg)
    ("sensitivity", 2),
    // 2: the default criterion serves the weakest input (Σ relative variance⁴)
    ("plan", 2),
];

/// The kinds whose reports run the fit (the estimate they start from, predict from
/// or compare): a change of the fit's method changes them too, so their program
/// names the fit's revision beside their own.
const RUN_THE_FIT: &[&str] = &["fit", "predict", "plan", "posterior", "compare"];

/// The program a `kind` report is made by: `atiim VERSION`, its method's revision
/// where it has one and the fit's where it runs the fit ([`METHOD_REVISIONS`],
/// [`RUN_THE_FIT`]).
pub fn program(kind: &str) -> String {
    let mut text = format!("atiim {}", env!("CARGO_PKG_VERSION"));
    let uses_fit = RUN_THE_FIT.contains(&kind);
    for (k, r) in METHOD_REVISIONS {
        if *k == kind || (*k == "fit" && uses_fit) {
            text.push_str(&format!(", {k} method {r}"));
        }
    }
    text
}

/// The record of the `kind` report in `dir`, if any (an unreadable record is none:
/// the report is rebuilt).
pub fn recorded(dir: &Path, kind: &str) -> Option<Provenance> {
    let text = crate::io::read_text(&record_path(dir, kind)).ok()?;
    serde_json::from_str(&text).ok()
}

fn record_path(dir: &Path, kind: &str) -> PathBuf {
    dir.join(format!("inputs-{kind}.json"))
}

/// Why the report recorded as `before` is not current for the inputs `now`, naming
/// the files that changed; None when it is current.
pub fn stale_because(dir: &Path, before: Option<&Provenance>, now: &Provenance) -> Option<String> {
    let Some(before) = before else {
        return Some("no record of its inputs".into());
    };
    if before.program != now.program {
        return Some(format!("made by {}, now {}", before.program, now.program));
    }
    let (old, new) = (&before.inputs, &now.inputs);
    let mut changed: Vec<String> = new
        .iter()
        .filter(|(k, v)| old.get(*k) != Some(v))
        .map(|(k, _)| k.clone())
        .collect();
    changed.extend(
        old.keys()
            .filter(|k| !new.contains_key(*k))
            .map(|k| format!("{k} (no longer used)")),
    );
    if !changed.is_empty() {
        let shown: Vec<&str> = changed.iter().take(5).map(String::as_str).collect();
        let more = changed.len().saturating_sub(5);
        return Some(format!(
            "changed: {}{}",
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        ));
    }
    let missing: Vec<&str> = before
        .outputs
        .iter()
        .map(String::as_str)
        .filter(|f| !dir.join(f).is_file())
        .collect();
    if !missing.is_empty() {
        return Some(format!("its file {} is gone", missing.join(", ")));
    }
    if !before.outputs.is_empty() && before.output_sha256.is_empty() {
        return Some("its record holds no checksums of the files it wrote".into());
    }
    let edited: Vec<&str> = before
        .output_sha256
        .iter()
        .filter(|(f, h)| hash_file(&dir.join(f)).ok().as_ref() != Some(*h))
        .map(|(f, _)| f.as_str())
        .collect();
    if !edited.is_empty() {
        let shown: Vec<&str> = edited.iter().take(5).copied().collect();
        let more = edited.len().saturating_sub(5);
        return Some(format!(
            "its file{} {}{} changed after it was built (edited, or written by a command run by hand)",
            if edited.len() == 1 { "" } else { "s" },
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        ));
    }
    None
}

/// Removes the record before a rebuild: until the rebuild has succeeded, the folder
/// holds no claim that its contents match any inputs.
pub fn invalidate(dir: &Path, kind: &str) -> Result<(), IoError> {
    let p = record_path(dir, kind);
    match std::fs::remove_file(&p) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(IoError::Os {
            file: p,
            action: "cannot remove the stale record",
            source,
        }),
    }
}

/// The files of `dir` (top level and below) with their size and modification time,
/// to tell which files a rebuild wrote.
pub fn snapshot(dir: &Path) -> Vec<(String, u64, Option<std::time::SystemTime>)> {
    let mut out = Vec::new();
    let mut stack = vec![std::path::PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(dir.join(&rel)) else {
            continue;
        };
        for e in entries.flatten() {
            let r = rel.join(e.file_name());
            let Ok(m) = e.metadata() else { continue };
            if m.is_dir() {
                stack.push(r);
            } else {
                out.push((
                    r.to_string_lossy().replace('\\', "/"),
                    m.len(),
                    m.modified().ok(),
                ));
            }
        }
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// Writes the record (last, after the report itself), with `ok` (every tire had a
/// result) and the files the rebuild wrote: those new or changed since `before`.
pub fn record(
    dir: &Path,
    now: &Provenance,
    ok: bool,
    before: &[(String, u64, Option<std::time::SystemTime>)],
) -> Result<(), IoError> {
    let own = record_path(dir, &now.kind);
    let outputs: Vec<String> = snapshot(dir)
        .into_iter()
        .filter(|f| !before.contains(f))
        .map(|f| f.0)
        .filter(|f| !f.starts_with("inputs-") && !f.starts_with('.'))
        .collect();
    let mut output_sha256 = BTreeMap::new();
    for f in &outputs {
        output_sha256.insert(f.clone(), hash_file(&dir.join(f))?);
    }
    let v = Built {
        provenance: Provenance {
            ok: Some(ok),
            outputs,
            output_sha256,
            ..now.clone()
        },
        built: Some(utc_now()),
    };
    write_atomic(
        &own,
        serde_json::to_string_pretty(&v)
            .expect("a Provenance serialises")
            .as_bytes(),
    )
}

/// A record as written: the provenance and when the report was built (`built`, UTC,
/// `2026-12-22T06:30:12Z`; the time `record` runs, or `SOURCE_DATE_EPOCH` where set,
/// for reproducible builds). A report not rebuilt keeps its record, so its time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Built {
    #[serde(flatten)]
    pub provenance: Provenance,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub built: Option<String>,
}

/// When the `kind` report in `dir` was built, as its record says (None: no record,
/// or one written before records had a time).
pub fn built(dir: &Path, kind: &str) -> Option<String> {
    let text = crate::io::read_text(&record_path(dir, kind)).ok()?;
    serde_json::from_str::<Built>(&text).ok()?.built
}

pub use crate::format::{utc_now, utc_text};

/// Loads every campaign of the experiment quietly (None when one has errors: the
/// caller reports them through the run itself).
pub fn campaigns_of(exp: &Experiment) -> Option<Vec<Campaign>> {
    exp.campaigns
        .iter()
        .map(|c| campaign::load(c, false).0)
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn utc_text_of_known_instants() {
        // 0, the leap day 2000-02-29 12:00:00 and 2026-12-22 06:30:12 (from `date -d … +%s`)
        assert_eq!(super::utc_text(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::utc_text(951_825_600), "2000-02-29T12:00:00Z");
        assert_eq!(super::utc_text(1_797_921_012), "2026-12-22T06:30:12Z");
    }

    /// A report made before its kind's method changed is stale, naming both programs;
    /// a kind without a revision keeps the bare version (its reports stay current).
    #[test]
    fn a_method_revision_makes_that_kinds_reports_stale() {
        let v = env!("CARGO_PKG_VERSION");
        assert_eq!(super::program("import"), format!("atiim {v}"));
        assert_eq!(super::program("fit"), format!("atiim {v}, fit method 3"));
        // a kind that runs the fit names its revision too
        assert_eq!(
            super::program("posterior"),
            format!("atiim {v}, fit method 3")
        );
        assert_eq!(
            super::program("compare"),
            format!("atiim {v}, compare method 2, fit method 3")
        );
        let now = super::Provenance {
            kind: "compare".into(),
            program: super::program("compare"),
            inputs: Default::default(),
            ok: None,
            outputs: Vec::new(),
            output_sha256: Default::default(),
        };
        let before = super::Provenance {
            program: format!("atiim {v}"),
            ..now.clone()
        };
        let why = super::stale_because(std::path::Path::new("."), Some(&before), &now);
        assert_eq!(
            why.as_deref(),
            Some(
                format!("made by atiim {v}, now atiim {v}, compare method 2, fit method 3")
                    .as_str()
            )
        );
    }
}
