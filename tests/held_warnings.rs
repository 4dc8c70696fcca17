//! Inputs taken from a params.toml whose fit does not describe its data carry that
//! fit's verdict (issue 19: "sensitivity runs that read params"): a sensitivity
//! study holding them says so at the top of summary.md and on stderr, and
//! `simulate --params` lists it among its warnings (and in `--json`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

const VERDICT: &str = "WARNING, tire B: the model does not describe these data: χ²_red = 376.4 on 18 degrees of freedom";

/// The shipped rig-table3 params with the header line a fit that fails the χ² test
/// writes first (src/report/fit.rs), in a folder of its own.
fn warned_params(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("reports/rig-table3/params.toml")).unwrap();
    let p = dir.join("params.toml");
    std::fs::write(&p, format!("# {VERDICT}\n{text}")).unwrap();
    p
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-held-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_study_at_a_failed_fits_inputs_says_so_first() {
    let dir = scratch("study");
    let params = warned_params(&dir);
    let exp = std::fs::read_to_string(root().join("experiments/compound-sensitivity.toml"))
        .unwrap()
        .replace(
            "campaign = \"../datasets",
            &format!("campaign = \"{}/datasets", root().display()),
        )
        .replace(
            "fixed = \"../reports/rig-table3/params.toml\"",
            &format!("fixed = {:?}", params.display().to_string()),
        )
        // rig-table3's −1 °C tests are run twice since its re-synthesis (ids `…-r1`,
        // `…-r2`): the study's tests by their first run, whichever ids the shipped
        // experiment names (an id already ending in -r1 is left alone).
        .replace("-c3-v0.06-br120\"", "-c3-v0.06-br120-r1\"")
        .replace("-c3-v0.06-tr120\"", "-c3-v0.06-tr120-r1\"")
        .replace("samples = 1024", "samples = 64")
        .replace("replicates = 10", "replicates = 2")
        .replace(
            "out = \"../reports/compound-sensitivity\"",
            &format!("out = {:?}", dir.join("out").display().to_string()),
        );
    let e = dir.join("study.toml");
    std::fs::write(&e, exp).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .arg("sensitivity")
        .arg(&e)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains(VERDICT), "{stderr}");
    let md = std::fs::read_to_string(dir.join("out/summary.md")).unwrap();
    let first_para = md.split("\n\n").nth(1).unwrap();
    assert!(
        first_para.contains("does not describe its data"),
        "the verdict is the first paragraph: {first_para}"
    );
    assert!(md.contains(VERDICT));
    let html = std::fs::read_to_string(dir.join("out/summary.html")).unwrap();
    assert!(html.contains("does not describe its data"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_with_a_failed_fits_params_warns() {
    let dir = scratch("simulate");
    let params = warned_params(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .arg("simulate")
        .arg("--map")
        .arg(root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv"))
        .arg("--compounds")
        .arg(root().join("datasets/materials/compounds.toml"))
        .args([
            "--tire",
            "B",
            "--speed",
            "0.06",
            "--slip",
            "-0.1",
            "--ice-temp",
            "-1",
        ])
        .arg("--params")
        .arg(&params)
        .arg("--json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains(VERDICT), "{stderr}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let warned = j["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains(VERDICT));
    assert!(warned, "{}", j["warnings"]);
    let _ = std::fs::remove_dir_all(&dir);
}
