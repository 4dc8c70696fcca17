//! The typed outputs: every shipped fit.json, posterior.json and compare.json reads
//! back into its record type, and the record written out again holds the same
//! fields and values (the types lose nothing a reader of the file could see).

use atiim::calibrate::record::FitRecord;
use atiim::compare::record::CompareRecord;
use atiim::posterior::record::PosteriorRecord;
use serde_json::Value;
use std::path::Path;

/// The value with nulls dropped (a record skips an absent optional field that the
/// file may hold as null; both mean "no value").
fn without_nulls(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(_, x)| !x.is_null())
                .map(|(k, x)| (k.clone(), without_nulls(x)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_nulls).collect()),
        x => x.clone(),
    }
}

fn shipped(name: &str) -> Vec<std::path::PathBuf> {
    let mut out: Vec<_> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("reports"))
        .unwrap()
        .flatten()
        .map(|e| e.path().join(name))
        .filter(|p| p.exists())
        .collect();
    out.sort();
    out
}

fn round_trip<T: serde::de::DeserializeOwned + serde::Serialize>(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let record: T = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{}: does not read into its record: {e}", path.display()));
    let again = serde_json::to_value(&record).unwrap();
    let file: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        without_nulls(&again),
        without_nulls(&file),
        "{}: the record written again differs from the file",
        path.display()
    );
}

#[test]
fn every_shipped_fit_json_reads_back_into_a_fit_record_losing_nothing() {
    let files = shipped("fit.json");
    // the shipped fits: outdoor, its variants, rig-table3 and its variants, brush, shared
    assert!(files.len() >= 10, "{} fit.json files", files.len());
    for f in &files {
        round_trip::<FitRecord>(f);
    }
}

#[test]
fn the_shipped_posterior_and_comparisons_read_back_losing_nothing() {
    let posts = shipped("posterior.json");
    let comps = shipped("compare.json");
    assert!(!posts.is_empty() && comps.len() >= 3);
    for f in &posts {
        round_trip::<PosteriorRecord>(f);
    }
    for f in &comps {
        round_trip::<CompareRecord>(f);
    }
    // The shipped plan: 30 tests, 10 per tire (per-tire allocation), each input's
    // stderr after them no larger than before (information only adds).
    let plans = shipped("plan.json");
    assert_eq!(plans.len(), 1);
    round_trip::<atiim::plan::record::PlanRecord>(&plans[0]);
    let plan =
        atiim::plan::record::PlanRecord::from_json(&std::fs::read_to_string(&plans[0]).unwrap())
            .unwrap();
    assert_eq!(plan.settings.allocation, "per-tire");
    for tire in ["B", "C", "G"] {
        assert_eq!(plan.chosen.iter().filter(|c| c.tire == tire).count(), 10);
    }
    for (name, i) in &plan.inputs {
        let (b, a) = (i.stderr_before.unwrap(), i.stderr_after.unwrap());
        assert!(a <= b * (1.0 + 1e-12), "{name}: {a} > {b}");
    }
}

#[test]
fn a_fit_record_keeps_the_shared_fit_and_the_quality_verdict() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("reports");
    let text = std::fs::read_to_string(root.join("shared-f/fit.json")).unwrap();
    let r = FitRecord::from_json(&text).unwrap();
    let sh = r.shared.expect("shared-f is a joint fit");
    // f shared once, then each tire's own inputs written TIRE.name
    assert_eq!(sh.joint_vector.first().map(String::as_str), Some("f"));
    assert!(sh.joint_vector[1..].iter().all(|n| n.contains('.')));
    let text = std::fs::read_to_string(root.join("brush-direct/fit.json")).unwrap();
    let r = FitRecord::from_json(&text).unwrap();
    // brush-direct's direct observation misfits forces that rise with slip (χ²_red ≫ 2)
    let b = &r.tires["B"];
    assert!(b.statistics.reduced_chi2.unwrap() > 2.0);
    assert!(b.quality_warnings[0].starts_with("the fit does not describe the data"));
}
