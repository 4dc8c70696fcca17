//! What a report was made from: SHA-256 hashes of its experiment, campaign (its
//! campaign.toml, tests.csv and every map they name), compounds and fixed-parameter
//! files, and the program version, kept in the report folder as `inputs-fit.json`
//! or `inputs-sensitivity.json` (a fit and a study may share a folder).
//! `atiim report` rebuilds a report exactly when these differ.

use crate::io::campaign::{self, Campaign};
use crate::io::experiment::Experiment;
use crate::io::{atomic::write_atomic, IoError};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::path::Path;

fn hash_file(h: &mut Sha256, path: &Path) -> Result<(), IoError> {
    let bytes = std::fs::read(path).map_err(|source| IoError::Os {
        file: path.to_path_buf(),
        action: "cannot read",
        source,
    })?;
    h.update((bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    Ok(())
}

fn hex(h: Sha256) -> String {
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The provenance record of a `kind` ("fit" or "sensitivity") report.
pub fn provenance(exp: &Experiment, camp: &Campaign, kind: &str) -> Result<Value, IoError> {
    let mut he = Sha256::new();
    hash_file(&mut he, &exp.file)?;
    let mut hc = Sha256::new();
    hash_file(&mut hc, &camp.dir.join("campaign.toml"))?;
    hash_file(&mut hc, &camp.dir.join("tests.csv"))?;
    let mut maps: Vec<&Path> = camp.tests.iter().map(|t| t.map.as_path()).collect();
    maps.sort();
    maps.dedup();
    for m in maps {
        hash_file(&mut hc, m)?;
    }
    let mut hm = Sha256::new();
    hash_file(&mut hm, &camp.meta.compounds)?;
    let fixed = match &exp.fixed {
        Some(f) => {
            let mut h = Sha256::new();
            hash_file(&mut h, f)?;
            Value::String(hex(h))
        }
        None => Value::Null,
    };
    Ok(json!({
        "kind": kind,
        "experiment": hex(he),
        "campaign": hex(hc),
        "compounds": hex(hm),
        "fixed": fixed,
        "program": format!("atiim {}", env!("CARGO_PKG_VERSION")),
    }))
}

/// The record of the `kind` report in `dir`, if any.
pub fn recorded(dir: &Path, kind: &str) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(dir.join(format!("inputs-{kind}.json"))).ok()?)
        .ok()
}

/// Writes the record (last, after the report itself).
pub fn record(dir: &Path, kind: &str, v: &Value) -> Result<(), IoError> {
    write_atomic(
        &dir.join(format!("inputs-{kind}.json")),
        serde_json::to_string_pretty(v).expect("JSON").as_bytes(),
    )
}

/// Loads the experiment's campaign quietly (None when it has errors: the caller
/// reports them through the run itself).
pub fn campaign_of(exp: &Experiment) -> Option<Campaign> {
    campaign::load(&exp.campaign, false).0
}
