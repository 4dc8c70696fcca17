//! Campaigns: `atiim synth` determinism and truth, and `atiim validate` finding
//! every problem with its line (docs/formats.md, issue: datasets).

use atiim::io::campaign::{self, Severity};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-campaign-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small design: one tire, two speeds, three modes, written into `dir`.
fn small_design(dir: &Path, seed: u64) -> PathBuf {
    let compounds = root().join("datasets/materials/compounds.toml");
    let text = format!(
        r#"name = "small"
description = "SYNTHETIC test design."
out = "camp"
compounds = "{}"
seed = {seed}
[model]
thermal = "plane-source"
[noise]
fx_sigma_rel = 0.002
dT_sigma_C = 0.02
map_noise_rel = 0.03
map_threshold_kPa = 3.0
saturation_kPa = 1241.0
[truth.B]
f = 0.3
d = 1.3e-3
[[conditions]]
label = "a"
tires = ["B"]
load_N = 4000.0
inflation_kPa = 144.8
tire_temp_C = -1.0
ice_temp_C = -1.0
speeds_mps = [0.06, 5.0]
slips = [0.0, 0.1]
modes = ["free_rolling", "braking", "traction"]
thermocouple = true
"#,
        compounds.display()
    );
    let p = dir.join("design.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn atiim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .output()
        .unwrap()
}

fn read_dir_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for sub in ["", "maps"] {
        let mut names: Vec<_> = std::fs::read_dir(dir.join(sub))
            .unwrap()
            .flatten()
            .filter(|e| e.path().is_file())
            .collect();
        names.sort_by_key(|e| e.file_name());
        for e in names {
            out.push((
                format!("{sub}/{}", e.file_name().to_string_lossy()),
                std::fs::read(e.path()).unwrap(),
            ));
        }
    }
    out
}

#[test]
fn synth_is_byte_identical_for_the_same_seed_and_records_truth() {
    let (a, b) = (scratch("synth-a"), scratch("synth-b"));
    for d in [&a, &b] {
        let out = atiim(&["synth", small_design(d, 7).to_str().unwrap()]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (fa, fb) = (
        read_dir_bytes(&a.join("camp")),
        read_dir_bytes(&b.join("camp")),
    );
    assert_eq!(
        fa.len(),
        4 + 6,
        "campaign.toml, tests.csv, tests.parquet, synth-manifest.txt and 6 maps"
    );
    let differ: Vec<&String> = fa
        .iter()
        .zip(&fb)
        .filter(|(x, y)| x != y)
        .map(|(x, _)| &x.0)
        .collect();
    assert!(
        differ.is_empty(),
        "same design and seed, different bytes in {differ:?}"
    );
    // A different seed changes the noise.
    let c = scratch("synth-c");
    atiim(&["synth", small_design(&c, 8).to_str().unwrap()]);
    let tests_csv = |files: &[(String, Vec<u8>)]| {
        files
            .iter()
            .find(|f| f.0 == "/tests.csv")
            .expect("tests.csv")
            .1
            .clone()
    };
    assert!(
        tests_csv(&read_dir_bytes(&c.join("camp"))) != tests_csv(&fa),
        "another seed, other forces"
    );
    // The campaign loads clean, says it is synthetic and holds its truth.
    let (camp, problems) = campaign::load(&a.join("camp"), true);
    assert!(!problems.has_errors(), "{:?}", problems);
    let camp = camp.unwrap();
    assert!(camp.meta.synthetic);
    assert_eq!(camp.meta.truth["B"][&atiim::model::inputs::Param::F], 0.3);
    assert_eq!(camp.tests.len(), 6);
    assert_eq!(camp.table.height(), 6);
    // The description says which tests are wet: under the design's plane source
    // (docs/model.md §3) the 0.06 m/s ones are dry (braking and traction at 5 m/s;
    // free rolling at 5 m/s slides too slowly), and [synthesis] names the reading.
    let toml = std::fs::read_to_string(a.join("camp/campaign.toml")).unwrap();
    assert!(toml.contains("thermal = \"plane-source\""), "{toml}");
    assert!(
        camp.meta
            .description
            .contains("Wet contact at the true parameters in 2 of 6 tests"),
        "{}",
        camp.meta.description
    );
    // Forces: traction positive, braking and free rolling negative.
    for t in &camp.tests {
        match t.mode {
            campaign::Mode::Traction => assert!(t.fx > 0.0),
            _ => assert!(t.fx < 0.0),
        }
    }
}

/// A campaign with one clean row, then one problem per row.
fn broken_campaign(dir: &Path) {
    let design = small_design(dir, 3);
    assert_eq!(
        atiim(&["synth", design.to_str().unwrap()]).status.code(),
        Some(0)
    );
    let camp = dir.join("camp");
    let text = std::fs::read_to_string(camp.join("tests.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let good = lines[1];
    let with = |id: &str, edits: &[(usize, &str)]| {
        let mut f: Vec<String> = good.split(',').map(String::from).collect();
        f[0] = id.to_string();
        for (col, v) in edits {
            f[*col] = v.to_string();
        }
        f.join(",")
    };
    // Columns: 0 test_id, 1 tire, 2 mode, 3 load_N, 4 inflation_kPa, 5 tire_temp_C,
    // 6 ice_temp_C, 7 speed_mps, 8 slip, 9 fx_N, 10 fx_sigma_N, 11 map, 12 dT_meas_C, 13 dT_sigma_C
    let bad_map = camp.join("maps/bad.csv");
    std::fs::write(
        &bad_map,
        "ROWS 2\nCOLS 2\nROW_SPACING 8.4 mm\nCOL_SPACING 8.4 mm\nUNITS kPa\nFrame 1\n1,2\n3,x\n",
    )
    .unwrap();
    let rows = vec![
        lines[0].to_string(),
        good.to_string(),                                // line 2
        with("t-missing-map", &[(11, "maps/nope.csv")]), // 3
        with("t-tire", &[(1, "Z")]),                     // 4
        with("t-mode", &[(2, "drifting")]),              // 5
        with("t-slip-low", &[(8, "-1.0")]),              // 6
        with("t-slip-high", &[(8, "1.5")]),              // 7
        with("t-load", &[(3, "0")]),                     // 8
        with("t-ice", &[(6, "0.0")]),                    // 9
        with("t-nonnum", &[(9, "lots")]),                // 10
        with("t-inf", &[(7, "inf")]),                    // 11
        good.to_string(),                                // 12: duplicate id of line 2
        with("t-badmap", &[(11, "maps/bad.csv")]),       // 13
        with("t-warn-load", &[(3, "8000")]),             // 14: a warning only
    ];
    std::fs::write(camp.join("tests.csv"), rows.join("\n") + "\n").unwrap();
}

#[test]
fn validate_lists_every_problem_with_its_line() {
    let dir = scratch("broken");
    broken_campaign(&dir);
    let camp = dir.join("camp");
    let (loaded, problems) = campaign::load(&camp, true);
    assert!(loaded.is_none());
    let tests_csv = camp.join("tests.csv");
    let at = |line: usize, words: &str| {
        problems.0.iter().any(|p| {
            p.severity == Severity::Error
                && p.file == tests_csv
                && p.line == Some(line)
                && p.message.contains(words)
        })
    };
    for (line, words) in [
        (3, "does not exist"),
        (4, "unknown tire `Z`"),
        (5, "unknown mode `drifting`"),
        (6, "slip = `-1.0`: must be in (−1, 1]"),
        (7, "slip = `1.5`"),
        (8, "load_N = `0`: must be > 0"),
        (9, "ice_temp_C = `0.0`: ice must be below its melting point"),
        (10, "fx_N = `lots`: not a number"),
        (11, "speed_mps = `inf`: not a finite number"),
        (12, "duplicate test_id"),
        (13, "its map is malformed"),
    ] {
        let here: Vec<String> = problems
            .0
            .iter()
            .filter(|p| p.line == Some(line))
            .map(|p| p.to_string())
            .collect();
        assert!(
            at(line, words),
            "no error at line {line} with `{words}`; there: {here:?}"
        );
    }
    // The malformed map itself is named with its own line.
    let on_map: Vec<String> = problems
        .0
        .iter()
        .filter(|p| p.file.ends_with("maps/bad.csv"))
        .map(|p| p.to_string())
        .collect();
    assert!(
        problems
            .0
            .iter()
            .any(|p| p.file.ends_with("maps/bad.csv") && p.line == Some(8)),
        "{on_map:?}"
    );
    // The load mismatch is a warning, not an error.
    assert!(problems.0.iter().any(|p| p.severity == Severity::Warning
        && p.line == Some(14)
        && p.message.contains("off load_N")));
    assert!(!problems
        .0
        .iter()
        .any(|p| p.severity == Severity::Error && p.line == Some(14)));
    // The binary prints them all and exits 1. It checks the campaign as a fit loads
    // it, so there the load mismatch is an error too (validate says what fit says).
    let (_, problems) = campaign::load_for(&camp, campaign::Purpose::Fit);
    assert!(problems
        .0
        .iter()
        .any(|p| p.severity == Severity::Error && p.line == Some(14)));
    let out = atiim(&["validate", camp.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        err.lines().filter(|l| l.starts_with("error: ")).count(),
        problems.errors().count()
    );
    assert!(err.contains(&format!("{}:13:", tests_csv.display())));
}

#[test]
fn a_load_mismatch_alone_is_an_error_for_validate_as_for_fit() {
    let dir = scratch("warn");
    let design = small_design(&dir, 5);
    atiim(&["synth", design.to_str().unwrap()]);
    let camp = dir.join("camp");
    let text = std::fs::read_to_string(camp.join("tests.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[2] = lines[2].replacen(",4000,", ",5000,", 1);
    std::fs::write(camp.join("tests.csv"), lines.join("\n") + "\n").unwrap();
    let out = atiim(&["validate", camp.join("tests.csv").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("error: ")
            && err.contains(":3: test ")
            && err.contains("off load_N = 5000")
            && err.contains("allow_load_mismatch = true"),
        "{err}"
    );
    // allowed in campaign.toml, it is the warning it is for a fit
    let meta = std::fs::read_to_string(camp.join("campaign.toml")).unwrap();
    std::fs::write(
        camp.join("campaign.toml"),
        format!("allow_load_mismatch = true\n{meta}"),
    )
    .unwrap();
    let out = atiim(&["validate", camp.join("tests.csv").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("warning: ") && err.contains("off load_N = 5000"),
        "{err}"
    );
}

#[test]
fn validate_checks_a_compounds_file() {
    let dir = scratch("compounds");
    let p = dir.join("compounds.toml");
    let text = std::fs::read_to_string(root().join("datasets/materials/compounds.toml")).unwrap();
    std::fs::write(
        &p,
        text.replacen("density_kg_m3 = 1103.0", "density_kg_m3 = -1103.0", 1),
    )
    .unwrap();
    let out = atiim(&["validate", p.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(
            "compounds.toml:18: tire.B.props.density_kg_m3 = -1103: must be finite and > 0"
        ),
        "{err}"
    );
    let ok = atiim(&[
        "validate",
        root()
            .join("datasets/materials/compounds.toml")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(ok.status.code(), Some(0));
}

#[test]
fn validate_checks_an_experiment_and_its_campaign() {
    let ok = atiim(&[
        "validate",
        root().join("experiments/outdoor.toml").to_str().unwrap(),
    ]);
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let dir = scratch("experiment");
    let p = dir.join("exp.toml");
    let camp = root().join("datasets/campaigns/outdoor");
    std::fs::write(
        &p,
        format!(
            "name = \"x\"\ncampaign = \"{}\"\ntires = [\"B\", \"Q\"]\n[parameters.f]\ninit = 5.0\n",
            camp.display()
        ),
    )
    .unwrap();
    let out = atiim(&["validate", p.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        err.contains("exp.toml:4: parameters.f.init = 5 is outside its bounds"),
        "{err}"
    );
    std::fs::write(
        &p,
        format!(
            "name = \"x\"\ncampaign = \"{}\"\ntires = [\"B\", \"Q\"]\n",
            camp.display()
        ),
    )
    .unwrap();
    let err =
        String::from_utf8_lossy(&atiim(&["validate", p.to_str().unwrap()]).stderr).to_string();
    assert!(
        err.contains("tires: `Q` has no test in campaign outdoor"),
        "{err}"
    );
}
