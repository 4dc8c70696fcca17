//! What a report was made from: SHA-256 hashes of its experiment, campaigns (each
//! campaign.toml, tests.csv and every map they name), compounds and fixed-parameter
//! files, one per file, and the program version, kept in the report folder as
//! `inputs-fit.json` or `inputs-sensitivity.json` (a fit and a study may share a
//! folder), together with the names of the files the report wrote.
//!
//! `atiim report` rebuilds a report exactly when these differ, or when a file the
//! report wrote is gone. The record is removed before a rebuild starts and written
//! only after the rebuild succeeded, so a rebuild that was killed or failed is
//! rebuilt next time instead of being taken for current.

use crate::io::campaign::{self, Campaign};
use crate::io::experiment::Experiment;
use crate::io::{atomic::write_atomic, IoError};
use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};
use std::path::Path;

pub fn hash_file(path: &Path) -> Result<String, IoError> {
    let bytes = crate::io::read_bytes(path)?;
    let mut h = Sha256::new();
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The provenance record of a `kind` ("fit" or "sensitivity") report: `inputs` maps
/// each input file (as the experiment names it) to its hash.
pub fn provenance(exp: &Experiment, camps: &[Campaign], kind: &str) -> Result<Value, IoError> {
    let mut files: Vec<std::path::PathBuf> = vec![exp.file.clone()];
    // every campaign of the experiment, each with its compounds and maps
    for camp in camps {
        files.push(camp.meta.compounds.clone());
        files.push(camp.dir.join("campaign.toml"));
        files.push(camp.dir.join("tests.csv"));
        files.extend(camp.tests.iter().map(|t| t.map.clone()));
    }
    files.extend(exp.fixed.clone());
    // a plan also depends on its candidates (and the truth it is given)
    if let (Some(p), "plan") = (&exp.plan, kind) {
        files.push(p.candidates.clone());
        files.extend(p.truth_from.clone());
    }
    let mut inputs = Map::new();
    for f in &files {
        let key = f.display().to_string();
        if !inputs.contains_key(&key) {
            inputs.insert(key, Value::String(hash_file(f)?));
        }
    }
    Ok(json!({
        "kind": kind,
        "program": format!("atiim {}", env!("CARGO_PKG_VERSION")),
        "inputs": inputs,
    }))
}

/// The record of the `kind` report in `dir`, if any.
pub fn recorded(dir: &Path, kind: &str) -> Option<Value> {
    let text = crate::io::read_text(&record_path(dir, kind)).ok()?;
    serde_json::from_str(&text).ok()
}

fn record_path(dir: &Path, kind: &str) -> std::path::PathBuf {
    dir.join(format!("inputs-{kind}.json"))
}

/// Why the report recorded as `before` is not current for the inputs `now`, naming
/// the files that changed; None when it is current.
pub fn stale_because(dir: &Path, before: Option<&Value>, now: &Value) -> Option<String> {
    let Some(before) = before else {
        return Some("no record of its inputs".into());
    };
    if before["program"] != now["program"] {
        return Some(format!(
            "made by {}, now {}",
            before["program"].as_str().unwrap_or("another version"),
            now["program"].as_str().unwrap_or("?")
        ));
    }
    let empty = Map::new();
    let (old, new) = (
        before["inputs"].as_object().unwrap_or(&empty),
        now["inputs"].as_object().unwrap_or(&empty),
    );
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
    let missing: Vec<&str> = before["outputs"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(Value::as_str)
        .filter(|f| !dir.join(f).is_file())
        .collect();
    if !missing.is_empty() {
        return Some(format!("its file {} is gone", missing.join(", ")));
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
    kind: &str,
    now: &Value,
    ok: bool,
    before: &[(String, u64, Option<std::time::SystemTime>)],
) -> Result<(), IoError> {
    let own = record_path(dir, kind);
    let outputs: Vec<Value> = snapshot(dir)
        .into_iter()
        .filter(|f| !before.contains(f))
        .map(|f| f.0)
        .filter(|f| !f.starts_with("inputs-") && !f.starts_with('.'))
        .map(Value::String)
        .collect();
    let mut v = now.clone();
    v["ok"] = Value::Bool(ok);
    v["outputs"] = Value::Array(outputs);
    write_atomic(
        &own,
        serde_json::to_string_pretty(&v).expect("JSON").as_bytes(),
    )
}

/// Loads every campaign of the experiment quietly (None when one has errors: the
/// caller reports them through the run itself).
pub fn campaigns_of(exp: &Experiment) -> Option<Vec<Campaign>> {
    exp.campaigns
        .iter()
        .map(|c| campaign::load(c, false).0)
        .collect()
}
