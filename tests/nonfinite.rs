//! Non-finite values are rejected where they enter, with the file and field named.

use atiim::calibrate::experiment;
use atiim::io::{compounds, params};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-nonfinite-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn nan_and_inf_in_toml_files_are_named() {
    let c = std::fs::read_to_string(root().join("datasets/materials/compounds.toml")).unwrap();
    let err = compounds::parse(
        &c.replacen(
            "specific_heat_J_kgK = 1871.0",
            "specific_heat_J_kgK = nan",
            1,
        ),
        Path::new("c.toml"),
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains("c.toml:20: tire.B.props.specific_heat_J_kgK = NaN"),
        "{err}"
    );
    let err = compounds::parse(
        &c.replacen("gradz = 0.35", "gradz = inf", 1),
        Path::new("c.toml"),
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("tire.B.roughness.gradz = inf"),
        "{err}"
    );
    let dir = scratch("toml");
    let p = dir.join("params.toml");
    std::fs::write(&p, "[tire.B]\nf = 0.2\nd = nan\n").unwrap();
    let err = params::read(&p).unwrap_err().to_string();
    assert!(
        err.contains("params.toml:3: tire.B.d: not a finite number"),
        "{err}"
    );
    let e = dir.join("exp.toml");
    std::fs::write(
        &e,
        "name = \"x\"\ncampaign = \"c\"\n[parameters.d]\nmin = nan\n",
    )
    .unwrap();
    let err = experiment::read(&e).unwrap_err().to_string();
    assert!(
        err.contains("exp.toml:3: parameters.d.min = NaN: not a finite number"),
        "{err}"
    );
    std::fs::write(&e, "name = \"x\"\ncampaign = \"c\"\n[model]\nmu_s = inf\n").unwrap();
    let err = experiment::read(&e).unwrap_err().to_string();
    assert!(
        err.contains("model.mu_s = inf: not a finite number"),
        "{err}"
    );
}

fn simulate(extra: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .arg("simulate")
        .arg("--map")
        .arg(root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv"))
        .arg("--compounds")
        .arg(root().join("datasets/materials/compounds.toml"))
        .args([
            "--tire",
            "B",
            "--slip",
            "0.1",
            "--ice-temp",
            "-1",
            "--d",
            "2e-3",
        ])
        .args(extra)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn nan_and_inf_flags_are_named() {
    for (args, words) in [
        (
            vec!["--speed", "NaN", "--f", "0.1"],
            "--speed NaN: the speed must be > 0 and at most 100 m/s",
        ),
        (
            vec!["--speed", "5", "--f", "inf"],
            "--f inf: f = inf: not a finite number",
        ),
        (
            vec!["--speed", "5", "--f", "0.1", "--load", "inf"],
            "--load inf: must be > 0 and at most 1e6 N",
        ),
        (
            vec!["--speed", "5", "--f", "0.1", "--beta", "NaN"],
            "--beta NaN: beta = NaN: not a finite number",
        ),
    ] {
        let (code, err) = simulate(&args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.contains(words), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn an_infinite_load_in_tests_csv_is_named() {
    let dir = scratch("csv");
    let src = root().join("datasets/campaigns/outdoor");
    let compounds = root().join("datasets/materials/compounds.toml");
    let meta = std::fs::read_to_string(src.join("campaign.toml"))
        .unwrap()
        .replace(
            "compounds = \"../../materials/compounds.toml\"",
            &format!("compounds = \"{}\"", compounds.display()),
        );
    std::fs::write(dir.join("campaign.toml"), meta).unwrap();
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    let tests = std::fs::read_to_string(src.join("tests.csv")).unwrap();
    let lines: Vec<&str> = tests.lines().collect();
    let map = lines[1].split(',').nth(11).unwrap();
    std::fs::copy(src.join(map), dir.join(map)).unwrap();
    std::fs::write(
        dir.join("tests.csv"),
        format!(
            "{}\n{}\n",
            lines[0],
            lines[1].replacen(",4000,", ",inf,", 1)
        ),
    )
    .unwrap();
    let (c, problems) = atiim::io::campaign::load(&dir, true);
    assert!(c.is_none());
    let msgs: Vec<String> = problems.errors().map(ToString::to_string).collect();
    assert!(
        msgs.iter()
            .any(|m| m.contains("tests.csv:2: load_N = `inf`: not a finite number")),
        "{msgs:?}"
    );
}
