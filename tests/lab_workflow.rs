//! The documented workflow (README: `atiim import` with a recipe, an experiment on
//! the imported campaign, `atiim fit`, `atiim compare`) on lab-style raw records that
//! this project's own writer did not make: `tools/labgen.py` (Python 3 and numpy)
//! writes TYDEX files with the standard channel names in kN, km/h and rpm (a
//! `**CONSTANTS` block, FACTOR MEASOFFSET PHYSOFFSET channel lines), semicolon files
//! with German column names and tab files with a units row, at inexact set-points,
//! with 2.5 % run-to-run scatter, replicates, start-up transients and brush-shaped
//! forces from `atiim simulate` at each run's actual set-point (issue 30). One run
//! settles slowly (τ = 6 s) and one extra record has F_x in kN under an "N" header.
//!
//! The criteria, each with its tolerance and reason:
//! - `atiim validate` finds the recipes valid;
//! - the unit-slip record is refused, naming its file; the slow run is refused or
//!   flagged, naming its file;
//! - every tire fits to `converged` with χ²_red ≤ 2 under the default settings (the
//!   σ the import and the replicates give describe the data: at the truth χ²_red
//!   is about 1, and 2 is far outside what 80 degrees of freedom allow by chance);
//! - f, d and ∇z within 3 stderr of the truth (a 99.7 % interval of a correctly
//!   stated stderr) at a relative stderr ≤ 30 % (identified, as the plan calls it);
//! - the fit report's pictures have one panel per nominal condition (c1, c3, c4:
//!   the replicates of c3 are one condition) with titles of at most 4 significant
//!   digits;
//! - free rolling is predicted at |F_x|/F_z ≤ 0.05 (a rolling wheel's force is its
//!   rolling resistance, 1–2 % of the load; validate's bound);
//! - `atiim compare` ranks the brush observation first against its direct twin by
//!   AICc and by cross-validation (the records' forces are brush-shaped).
//!
//! Skipped, with a message, only where no python3 with numpy is found
//! (`LABGEN_PYTHON` names one). `LABGEN_ARGS` adds arguments to labgen (e.g.
//! `--tydex-factor-only` to look past an importer that reads no channel offsets).
//! Every criterion is checked and every miss listed before the test fails.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the release binary: (exit code, stdout, stderr).
fn atiim(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .env("ATIIM_PROGRESS", "plain")
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A python with numpy: `LABGEN_PYTHON`, the project's own venv, or python3.
fn python_with_numpy() -> Option<String> {
    let mut candidates = Vec::new();
    if let Ok(p) = std::env::var("LABGEN_PYTHON") {
        candidates.push(p);
    }
    candidates.push(root().join("target/pyenv/bin/python").display().to_string());
    candidates.push("python3".to_string());
    candidates.into_iter().find(|p| {
        Command::new(p)
            .args(["-c", "import numpy"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The recipe without the `[[run]]` whose test_id is `id`.
fn without_run(recipe: &str, id: &str) -> String {
    let mut parts = recipe.split("\n[[run]]\n");
    let head = parts.next().unwrap().to_string();
    let key = format!("test_id = \"{id}\"\n");
    parts
        .filter(|b| !b.starts_with(&key))
        .fold(head, |acc, b| acc + "\n[[run]]\n" + b)
}

/// Significant digits of a number as written (`5.6` 2, `0.06` 1, `-10` 2, `193` 3).
fn significant_digits(token: &str) -> usize {
    let digits: String = token.chars().filter(char::is_ascii_digit).collect();
    let trimmed = digits.trim_start_matches('0');
    if token.contains('.') {
        trimmed.len()
    } else {
        trimmed.trim_end_matches('0').len().max(1)
    }
}

/// The text of every `<text>` element of an SVG file.
fn svg_texts(path: &Path) -> Vec<String> {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    s.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = t.split_once('>')?.1;
            Some(body.split("</text>").next()?.trim().to_string())
        })
        .collect()
}

/// The numbers in a title (runs of digits with a point and a sign).
fn numbers(title: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for c in title.chars() {
        if c.is_ascii_digit() || c == '.' || (c == '-' || c == '−') && cur.is_empty() {
            cur.push(c);
        } else {
            if cur.chars().any(|c| c.is_ascii_digit()) {
                out.push(cur.clone());
            }
            cur.clear();
        }
    }
    if cur.chars().any(|c| c.is_ascii_digit()) {
        out.push(cur);
    }
    out
}

fn experiment(dir: &Path, name: &str, observation: Option<&str>) -> PathBuf {
    let mut text = format!(
        "# Lab-style records of tools/labgen.py (SYNTHETIC), imported by atiim import.\n\
         name = \"{name}\"\ncampaign = \"../campaign\"\n"
    );
    if let Some(o) = observation {
        text += &format!("[model]\nobservation = \"{o}\"\n");
    }
    let p = dir.join("experiments").join(format!("{name}.toml"));
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(&p, text).unwrap();
    p
}

/// The scratch folder, labgen's records in it and their truth.
struct Lab {
    dir: PathBuf,
    lab: PathBuf,
    truth: Value,
}

impl Lab {
    fn campaign(&self) -> PathBuf {
        self.dir.join("campaign")
    }
    fn tires(&self) -> Vec<String> {
        self.truth["tires"]
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect()
    }
}

/// labgen's records in a fresh scratch folder, or None without python and numpy.
fn generate() -> Option<Lab> {
    let Some(python) = python_with_numpy() else {
        eprintln!(
            "lab_workflow: SKIPPED: no python3 with numpy (set LABGEN_PYTHON to one); \
             tools/labgen.py needs it"
        );
        return None;
    };
    // (under target/: a folder of /tmp may be cleaned by another test run meanwhile)
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("lab-workflow-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let lab = dir.join("lab");
    let bin = env!("CARGO_BIN_EXE_atiim");
    let gen = Command::new(&python)
        .arg(root().join("tools/labgen.py"))
        .args(["--out", lab.to_str().unwrap(), "--atiim", bin])
        .args(["--hz", "25", "--duration", "32"])
        .args(
            std::env::var("LABGEN_ARGS")
                .unwrap_or_default()
                .split_whitespace(),
        )
        .output()
        .unwrap();
    assert!(
        gen.status.success(),
        "labgen: {}",
        String::from_utf8_lossy(&gen.stderr)
    );
    let truth = json(&lab.join("truth.json"));
    Some(Lab { dir, lab, truth })
}

#[test]
fn lab_records_import_fit_and_compare() {
    let Some(lab) = generate() else {
        return;
    };
    let mut findings: Vec<String> = Vec::new();
    recipe_valid(&lab, &mut findings);
    unit_slip_refused(&lab, &mut findings);
    let imported = import_campaign(&lab, &mut findings);
    assert!(imported, "no campaign imported:\n{}", findings.join("\n\n"));
    let brush = experiment(&lab.dir, "lab-brush", None);
    let direct = experiment(&lab.dir, "lab-direct", Some("direct"));
    let report = lab.dir.join("reports/lab-brush");
    fit_recovers_truth(&lab, &brush, &report, &mut findings);
    free_rolling_predicted(&report, &mut findings);
    one_panel_per_condition(&lab, &report, &mut findings);
    brush_ranked_first(&lab, &brush, &direct, &mut findings);
    assert!(
        findings.is_empty(),
        "{} criteria of issue 30 not met on these lab records ({}):\n\n{}",
        findings.len(),
        lab.lab.display(),
        findings.join("\n\n")
    );
    let _ = std::fs::remove_dir_all(&lab.dir);
}

/// `atiim validate RECIPE`: valid, as the README's workflow checks it first (the
/// records are not read: the unit slip is found by the import).
fn recipe_valid(l: &Lab, findings: &mut Vec<String>) {
    for name in ["recipe.toml", "recipe-unitslip.toml"] {
        let (code, out, err) = atiim(&["validate", l.lab.join(name).to_str().unwrap()]);
        if code != 0 {
            findings.push(format!(
                "validate {name}: exit {code}:\n{}",
                head(&format!("{out}{err}"), 12)
            ));
        }
    }
}

/// The unit-slip record: refused, naming its file.
fn unit_slip_refused(l: &Lab, findings: &mut Vec<String>) {
    let (lab, truth, campaign) = (&l.lab, &l.truth, l.campaign());
    let camp = campaign.to_str().unwrap();
    let unit_slip = truth["unit_slip_run"]["record"].as_str().unwrap();
    let with_slip = lab.join("recipe-unitslip.toml");
    let (code, _, err) = atiim(&["import", with_slip.to_str().unwrap(), "--out", camp]);
    let file = Path::new(unit_slip).file_name().unwrap().to_str().unwrap();
    if code != 1 || !err.lines().any(|l| l.contains("error") && l.contains(file)) {
        findings.push(format!(
            "import of recipe-unitslip.toml: the unit-slip record {unit_slip} (F_x in kN under \
             an N header) is not refused by name (exit {code}); stderr:\n{}",
            head(&err, 12)
        ));
    }
    assert!(
        !campaign.join("campaign.toml").exists() || code == 0,
        "a failed import wrote the campaign"
    );
}

/// The slowly settling run: refused or flagged, naming its file; the campaign
/// imported (without the slow run where it is refused). Whether it was.
fn import_campaign(l: &Lab, findings: &mut Vec<String>) -> bool {
    let (lab, truth, campaign) = (&l.lab, &l.truth, l.campaign());
    let camp = campaign.to_str().unwrap();
    let slow_id = truth["slow_run"]["test_id"].as_str().unwrap();
    let slow = truth["slow_run"]["record"].as_str().unwrap();
    let slow_file = Path::new(slow).file_name().unwrap().to_str().unwrap();
    let recipe = lab.join("recipe.toml");
    let (code, out, err) = atiim(&["import", recipe.to_str().unwrap(), "--out", camp]);
    let mut imported = code == 0;
    if code == 0 {
        if !format!("{out}{err}").contains(slow_file) {
            findings.push(format!(
                "import of recipe.toml: the run {slow_id} ({slow}), whose F_x settles with τ = 6 s, \
                 is imported without a flag naming its file; stdout+stderr:\n{}",
                head(&format!("{out}{err}"), 12)
            ));
        }
    } else {
        let errors: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
        let others: Vec<&&str> = errors.iter().filter(|l| !l.contains(slow_file)).collect();
        if errors.is_empty() || !others.is_empty() {
            findings.push(format!(
                "import of recipe.toml (exit {code}): refused for other reasons than the slow run \
                 {slow}:\n{}",
                head(&err, 12)
            ));
        }
        // the slow run left out, as a lab would until it reruns it
        let text = without_run(&std::fs::read_to_string(&recipe).unwrap(), slow_id);
        let clean = lab.join("recipe-without-slow.toml");
        std::fs::write(&clean, text).unwrap();
        let (code, _, err) = atiim(&["import", clean.to_str().unwrap(), "--out", camp]);
        imported = code == 0;
        if !imported {
            findings.push(format!(
                "import without the slow run (exit {code}):\n{}",
                head(&err, 20)
            ));
        }
    }
    imported
}

/// The default fit: converged, χ²_red ≤ 2, f, d, ∇z near the truth.
fn fit_recovers_truth(l: &Lab, brush: &Path, report: &Path, findings: &mut Vec<String>) {
    let truth = &l.truth;
    let (code, out, err) = atiim(&["fit", brush.to_str().unwrap()]);
    assert_eq!(code, 0, "fit:\n{out}\n{err}");
    let fit = json(&report.join("fit.json"));
    for (tire, t) in truth["tires"].as_object().unwrap() {
        let r = &fit["tires"][tire];
        let status = r["status"].as_str().unwrap_or("?");
        let chi2 = r["reduced_chi2"].as_f64().unwrap_or(f64::NAN);
        if status != "converged" || chi2.is_nan() || chi2 > 2.0 {
            findings.push(format!(
                "fit, tire {tire}: status {status}, χ²_red = {chi2} (want converged, ≤ 2); \
                 replicates: {}",
                r["repeatability"]
            ));
        }
        for name in ["f", "d", "gradz"] {
            let p = &r["params"][name];
            let v = p["value"].as_f64().unwrap_or(f64::NAN);
            let se = p["stderr"].as_f64().unwrap_or(f64::NAN);
            let want = t[name].as_f64().unwrap();
            let z = (v - want) / se;
            let rel = se / v.abs();
            if z.is_nan() || z.abs() > 3.0 || rel > 0.30 {
                findings.push(format!(
                    "fit, tire {tire}: {name} = {v:.5e} ± {se:.3e} (truth {want:e}): \
                     {z:.2} stderr off, relative stderr {:.1} % (want ≤ 3 stderr, ≤ 30 %); \
                     replicates: {}",
                    100.0 * rel,
                    r["repeatability"]
                ));
            }
        }
    }
}

/// Free rolling, as the fit predicts it.
fn free_rolling_predicted(report: &Path, findings: &mut Vec<String>) {
    let resid = std::fs::read_to_string(report.join("residuals.csv")).unwrap();
    let mut lines = resid.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (mode, qty, pred, load, id) = (
        col("mode"),
        col("quantity"),
        col("predicted"),
        col("load_N"),
        col("test_id"),
    );
    let mut n_free = 0;
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        if c[mode] == "free_rolling" && c[qty] == "fx_N" {
            n_free += 1;
            let ratio = c[pred].parse::<f64>().unwrap().abs() / c[load].parse::<f64>().unwrap();
            if ratio.is_nan() || ratio > 0.05 {
                findings.push(format!(
                    "fit: free-rolling test {} predicted at |F_x|/F_z = {ratio:.4} (want ≤ 0.05)",
                    c[id]
                ));
            }
        }
    }
    assert!(n_free >= 4, "{n_free} free-rolling rows in residuals.csv");
}

/// The pictures: one panel per nominal condition, short titles.
fn one_panel_per_condition(l: &Lab, report: &Path, findings: &mut Vec<String>) {
    let truth = &l.truth;
    for tire in l.tires() {
        let nominal: std::collections::BTreeSet<&str> = truth["runs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["tire"] == tire.as_str() && r["unit_slip"] == false)
            .map(|r| r["condition"].as_str().unwrap())
            .collect();
        let svg = report.join(format!("compare_{tire}.svg"));
        let titles: Vec<String> = svg_texts(&svg)
            .into_iter()
            .filter(|t| t.contains("kN"))
            .collect();
        if titles.len() != nominal.len() {
            findings.push(format!(
                "{}: {} panels for {} nominal conditions ({}); the first titles: {:?}",
                svg.file_name().unwrap().to_string_lossy(),
                titles.len(),
                nominal.len(),
                nominal.iter().copied().collect::<Vec<_>>().join(", "),
                &titles[..titles.len().min(3)]
            ));
        }
        let long: Vec<&String> = titles
            .iter()
            .filter(|t| numbers(t).iter().any(|n| significant_digits(n) > 4))
            .collect();
        if !long.is_empty() {
            findings.push(format!(
                "compare_{tire}.svg: {} titles with more than 4 significant digits, e.g. {:?}",
                long.len(),
                long[0]
            ));
        }
    }
}

/// The brush observation against its direct twin.
fn brush_ranked_first(l: &Lab, brush: &Path, direct: &Path, findings: &mut Vec<String>) {
    let cmp = l.dir.join("reports/lab-compare");
    let (code, out, err) = atiim(&[
        "compare",
        brush.to_str().unwrap(),
        direct.to_str().unwrap(),
        "--out",
        cmp.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "compare:\n{out}\n{err}");
    let c = json(&cmp.join("compare.json"));
    let mut misses = Vec::new();
    for tire in l.tires() {
        let first = &c["ranked_first"]["tires"][&tire]["aicc"];
        if first != "lab-brush" {
            misses.push(format!("tire {tire}: aicc ranks first {first}"));
        }
        // Cross-validation holding out whole conditions: both observations predict
        // every held-out condition (a finite score: the refits start from the full
        // fit's optimum too, so the misfitting twin's refits converge), and the brush
        // predicts them better (the records' forces are brush-shaped).
        let score = |name: &str| c["tires"][&tire][name]["cv_rms"].as_f64();
        match (score("lab-brush"), score("lab-direct")) {
            (Some(b), Some(d)) if b.is_finite() && b < d => {
                eprintln!("tire {tire}: cv_rms brush {b:.4}, direct {d:.4}")
            }
            (b, d) => misses.push(format!("tire {tire}: cv_rms brush {b:?}, direct {d:?}")),
        }
    }
    if !misses.is_empty() {
        findings.push(format!(
            "compare lab-brush lab-direct: {} (want lab-brush); stdout:\n{}",
            misses.join(", "),
            head(&out, 8)
        ));
    }
}

/// The first `n` lines of `s` that are not progress lines (`import: 7/66`, …).
fn head(s: &str, n: usize) -> String {
    s.lines()
        .filter(|l| {
            !(l.starts_with("import:") || l.starts_with("compare:") || l.starts_with("fit "))
        })
        .take(n)
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn significant_digits_count_as_written() {
    // (the helper the title check relies on; its cases by hand)
    for (t, n) in [
        ("5.6", 2),
        ("0.06", 1),
        ("-10", 1),
        ("193", 3),
        ("144.8", 4),
        ("3.9885069939393976", 17),
        ("-0.8", 1),
        ("5600", 2),
    ] {
        assert_eq!(significant_digits(t), n, "{t}");
    }
    assert_eq!(
        numbers("5.6 kN, 0.06 m/s, ice −10 °C"),
        vec!["5.6", "0.06", "−10"]
    );
}
