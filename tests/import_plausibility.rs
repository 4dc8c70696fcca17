//! `atiim import`'s plausibility checks and messages (docs/formats.md "Checks of an
//! import"): each unit or sign slip a lab makes is refused before anything is
//! written, naming the record file, the file's own channel name and the recipe's
//! line; the stated repeatability combines with the within-run σ in quadrature;
//! nominal set-points become tests.csv columns; `atiim validate RECIPE` checks a
//! recipe as the import does before it reads a record.
//!
//! Each test writes a small delimited record (20 s at 50 Hz, deterministic noise)
//! into its own scratch folder, with the shipped rig-table3 maps and compounds.

mod common;

use common::atiim_cli as atiim;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh folder for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-plaus-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Deterministic noise in [−1, 1] for sample `k` of channel `c`.
fn noise(k: usize, c: usize) -> f64 {
    let x = (k as u64 + 1).wrapping_mul(6364136223846793005)
        ^ (c as u64 + 1).wrapping_mul(1442695040888963407);
    let x = x ^ (x >> 29);
    (x.wrapping_mul(0xbf58476d1ce4e5b9) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// How a record is written: F_x and F_z as functions of t (N, as the header says),
/// the slip (Eq. 30) and the thermocouples' reading (°C as written).
struct Rec {
    fx: Box<dyn Fn(f64) -> f64>,
    fz: Box<dyn Fn(f64) -> f64>,
    slip: f64,
    tc: f64,
}

impl Rec {
    /// Braking at −5 % slip under 5600 N, F_x = −0.3·F_z, thermocouples 0.2 K above
    /// the −10 °C base.
    fn braking() -> Rec {
        Rec {
            fx: Box::new(|_| -1680.0),
            fz: Box::new(|_| 5600.0),
            slip: -0.05,
            tc: -9.8,
        }
    }
}

/// Writes `rec` as `dir/NAME.csv` (units row `s,N,N,m/s,rad/s,°C,°C`), 20 s at
/// 50 Hz, R_e = 0.3 m.
fn write_record(dir: &Path, name: &str, rec: &Rec) -> PathBuf {
    let mut s = String::from("TIME,FXW,FZW,VX,WHROTSPD,TC1,TC2\ns,N,N,m/s,rad/s,°C,°C\n");
    for k in 0..1000 {
        let t = k as f64 * 0.02;
        let fz = (rec.fz)(t) * (1.0 + 0.001 * noise(k, 1));
        let fx = (rec.fx)(t) * (1.0 + 0.009 * noise(k, 0));
        let v = 0.06 * (1.0 + 0.0004 * noise(k, 2));
        let omega = 0.06 * (1.0 + rec.slip) / 0.3 * (1.0 + 0.0004 * noise(k, 3));
        let _ = writeln!(
            s,
            "{t:.2},{fx:.3},{fz:.3},{v:.7},{omega:.7},{:.3},{:.3}",
            rec.tc + 0.05 * noise(k, 4),
            rec.tc + 0.05 * noise(k, 5)
        );
    }
    let p = dir.join(format!("{name}.csv"));
    std::fs::write(&p, s).unwrap();
    p
}

/// A recipe of one run `r1` on `dir/r1.csv` (mode `mode`, map `map` of the shipped
/// rig-table3 maps), with `top`, `defaults` and `run` lines added; written to
/// `dir/recipe.toml`.
fn recipe(dir: &Path, mode: &str, map: &str, top: &str, defaults: &str, run: &str) -> PathBuf {
    let text = format!(
        r#"name = "plausibility"
description = "test"
compounds = "{compounds}"
synthetic = false
{top}
[defaults]
format = "csv"
r_e_m = 0.3
fx_resolution_N = 0.1
thermocouple_base_C = -10
thermocouple_resolution_C = 0.01
window = {{ settling_s = 2.0, fz_rel = 0.02, v_rel = 0.02, slip_abs = 0.005, min_duration_s = 5.0 }}
channels = {{ time = "TIME", fx = "FXW", fz = "FZW", v = "VX", omega = "WHROTSPD", thermocouples = ["TC1", "TC2"] }}
{defaults}
[[run]]
test_id = "r1"
tire = "B"
mode = "{mode}"
record = "r1.csv"
map = "{map}"
inflation_kPa = 193
tire_temp_C = -10
ice_temp_C = -10
{run}
"#,
        compounds = root().join("datasets/materials/compounds.toml").display(),
        map = root()
            .join("datasets/campaigns/rig-table3/maps")
            .join(map)
            .display(),
    );
    let p = dir.join("recipe.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const BRAKING_MAP: &str = "B-c1-v0.06-br040.csv";

/// The line (from 1) of the first line of `file` holding `needle`.
fn line_of(file: &Path, needle: &str) -> usize {
    std::fs::read_to_string(file)
        .unwrap()
        .lines()
        .position(|l| l.contains(needle))
        .map(|i| i + 1)
        .unwrap_or_else(|| panic!("no `{needle}` in {}", file.display()))
}

/// Imports `recipe` into `dir/campaign`: (code, stdout, stderr).
fn import(dir: &Path, recipe: &Path) -> (i32, String, String) {
    let out = dir.join("campaign");
    atiim(&[
        "import",
        recipe.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// Asserts a refused import: exit 1, nothing written, and an error line at the
/// recipe's `line` naming the record and the file's `channel` and holding each of
/// `words`; returns that line.
fn refused(dir: &Path, recipe: &Path, line: usize, channel: &str, words: &[&str]) -> String {
    let (code, stdout, stderr) = import(dir, recipe);
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(!dir.join("campaign").exists(), "nothing written");
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(left.is_empty(), "no hidden folder left");
    let at = format!("{}:{line}:", recipe.display());
    let msg = stderr
        .lines()
        .find(|l| l.contains(&at) && l.contains(&format!("channel `{channel}`")))
        .unwrap_or_else(|| panic!("no error at `{at}` naming `{channel}` in\n{stderr}"))
        .to_string();
    assert!(
        msg.contains(&dir.join("r1.csv").display().to_string()),
        "{msg}"
    );
    for w in words {
        assert!(msg.contains(w), "expected `{w}` in\n{msg}");
    }
    assert!(!stderr.contains(".import-new"), "{stderr}");
    eprintln!("{msg}");
    msg
}

#[test]
fn a_good_braking_run_imports() {
    // the reference for the cases below: the same record unchanged imports
    let dir = tmp("good");
    write_record(&dir, "r1", &Rec::braking());
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let (code, stdout, stderr) = import(&dir, &r);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("imported 1 run"), "{stdout}");
    // without stated repeatability: one warning saying what σ holds
    assert_eq!(
        stderr.matches("within-run noise only").count(),
        1,
        "{stderr}"
    );
}

#[test]
fn fx_in_kn_under_an_n_header_is_refused() {
    let dir = tmp("kn");
    // F_x written in kN (−1.68) under the header's N, F_z right: |F_x|/F_z = 3e-4
    let rec = Rec {
        fx: Box::new(|_| -1.68),
        ..Rec::braking()
    };
    write_record(&dir, "r1", &rec);
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let line = line_of(&r, "fx = \"FXW\"");
    // the record's line of the units row (line 2) declares the channel
    let msg = refused(
        &dir,
        &r,
        line,
        "FXW",
        &["kN under an N header", "r1.csv:2:"],
    );
    assert!(msg.contains("FZW"), "{msg}");
}

#[test]
fn thermocouples_in_kelvin_under_a_celsius_header_are_refused() {
    let dir = tmp("kelvin");
    let rec = Rec {
        tc: 273.15 - 9.8,
        ..Rec::braking()
    };
    write_record(&dir, "r1", &rec);
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let line = line_of(&r, "thermocouples = [");
    refused(
        &dir,
        &r,
        line,
        "TC2",
        &["K written as °C", "ΔT 273.", "r1.csv:2:"],
    );
}

#[test]
fn fx_still_settling_in_a_detected_window_is_refused() {
    let dir = tmp("settling");
    // F_x relaxes with a 6 s time constant while F_z, V and slip are steady: the
    // detected window (from 2 s) would average a transient
    let rec = Rec {
        fx: Box::new(|t| -1680.0 * (1.0 - 0.5 * (-t / 6.0).exp())),
        ..Rec::braking()
    };
    write_record(&dir, "r1", &rec);
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let line = line_of(&r, "fx = \"FXW\"");
    refused(
        &dir,
        &r,
        line,
        "FXW",
        &["still settling", "window.settling_s"],
    );
}

#[test]
fn a_given_window_over_the_start_up_is_refused() {
    let dir = tmp("given");
    // F_z (and so F_x) ramp up over the first 3 s; the window is given from 0 s
    let ramp = |t: f64| (t / 3.0).min(1.0);
    let rec = Rec {
        fz: Box::new(move |t| 5600.0 * (0.5 + 0.5 * ramp(t))),
        fx: Box::new(move |t| -1680.0 * (0.5 + 0.5 * ramp(t))),
        ..Rec::braking()
    };
    write_record(&dir, "r1", &rec);
    let r = recipe(
        &dir,
        "braking",
        BRAKING_MAP,
        "",
        "",
        "t_start_s = 0.0\nt_end_s = 19.0",
    );
    let line = line_of(&r, "t_start_s");
    refused(&dir, &r, line, "FZW", &["still settling", "not searched"]);
}

#[test]
fn braking_fx_logged_positive_is_refused() {
    let dir = tmp("sign");
    let rec = Rec {
        fx: Box::new(|_| 1680.0),
        ..Rec::braking()
    };
    write_record(&dir, "r1", &rec);
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let line = line_of(&r, "mode = \"braking\"");
    refused(&dir, &r, line, "FXW", &["braking test", "must be < 0"]);
}

#[test]
fn free_rolling_fx_above_the_bound_is_refused_by_import_and_validate() {
    let dir = tmp("free");
    // free rolling at −0.5 % slip pulling 0.3·F_z: a braked wheel, or the wrong mode
    let rec = Rec {
        slip: -0.005,
        ..Rec::braking()
    };
    write_record(&dir, "r1", &rec);
    let r = recipe(&dir, "free_rolling", "B-c1-v0.06-fr002.csv", "", "", "");
    let line = line_of(&r, "mode = \"free_rolling\"");
    refused(&dir, &r, line, "FXW", &["free_rolling test", "above 0.05"]);
    // a bound set in the recipe lets it through; `atiim validate` of the campaign
    // then applies the constant and refuses it, naming tests.csv's row
    let r = recipe(
        &dir,
        "free_rolling",
        "B-c1-v0.06-fr002.csv",
        "[plausibility]\nfree_rolling_fx_fz_max = 0.5",
        "",
        "",
    );
    let (code, stdout, stderr) = import(&dir, &r);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let camp = dir.join("campaign");
    let (code, stdout, stderr) = atiim(&["validate", camp.to_str().unwrap()]);
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    let at = format!("{}:2:", camp.join("tests.csv").display());
    assert!(
        stderr.contains(&at) && stderr.contains("free_rolling test, above 0.05"),
        "{stderr}"
    );
}

#[test]
fn plausibility_bounds_are_checked_with_their_lines() {
    let dir = tmp("bounds");
    write_record(&dir, "r1", &Rec::braking());
    let r = recipe(
        &dir,
        "braking",
        BRAKING_MAP,
        "[plausibility]\nfx_fz_max = -1.0\ntrend_sigma = 3.0",
        "",
        "",
    );
    let (code, _, stderr) = import(&dir, &r);
    assert_eq!(code, 1, "{stderr}");
    for (needle, words) in [
        (
            "fx_fz_max = -1.0",
            "plausibility.fx_fz_max = -1: must be > 0",
        ),
        ("trend_sigma = 3.0", "did you mean `trend_sigmas`?"),
    ] {
        let at = format!("{}:{}:", r.display(), line_of(&r, needle));
        assert!(
            stderr.lines().any(|l| l.contains(&at) && l.contains(words)),
            "expected `{words}` at `{at}` in\n{stderr}"
        );
    }
}

#[test]
fn messages_name_the_recipe_and_the_files_own_channels() {
    let dir = tmp("messages");
    write_record(&dir, "r1", &Rec::braking());
    // (a) a channel the file lacks is named as the recipe names it
    let r = recipe(
        &dir,
        "braking",
        BRAKING_MAP,
        "",
        "",
        "channels = { omega = \"WHEELSPD\" }",
    );
    let (code, _, stderr) = import(&dir, &r);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("no channel `WHEELSPD`") && !stderr.contains("`omega`"),
        "{stderr}"
    );
    // (b) an error of the written campaign (braking with traction-signed slip) is at
    // the run's recipe line, names the record, and points at the recipe, never at
    // the hidden folder's tests.csv or campaign.toml
    let rec = Rec {
        slip: 0.05,
        ..Rec::braking()
    };
    write_record(&dir, "r1", &rec);
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let (code, _, stderr) = import(&dir, &r);
    assert_eq!(code, 1, "{stderr}");
    let at = format!("{}:{}:", r.display(), line_of(&r, "[[run]]"));
    let msg = stderr
        .lines()
        .find(|l| l.contains("traction sign"))
        .unwrap_or_else(|| panic!("{stderr}"));
    assert!(msg.contains(&at) && msg.contains("r1.csv"), "{msg}");
    assert!(msg.contains("in the recipe (recipe.toml)"), "{msg}");
    assert!(
        !stderr.contains(".import-new")
            && !stderr.contains("tests.csv")
            && !stderr.contains("campaign.toml"),
        "{stderr}"
    );
    // (c) [defaults]' r_e_m is overridden by a run's own channels.r_e: no error
    // (the record has no R_e channel, so the run's choice is what fails, alone)
    write_record(&dir, "r1", &Rec::braking());
    let r = recipe(
        &dir,
        "braking",
        BRAKING_MAP,
        "",
        "",
        "channels = { r_e = \"RE\" }",
    );
    let (code, _, stderr) = import(&dir, &r);
    assert_eq!(code, 1, "{stderr}");
    assert!(!stderr.contains("not both"), "{stderr}");
    assert!(stderr.contains("no channel `RE`"), "{stderr}");
    assert_eq!(stderr.matches("error:").count(), 1, "{stderr}");
}

#[test]
fn unknown_keys_are_all_reported_with_their_lines() {
    let dir = tmp("keys");
    write_record(&dir, "r1", &Rec::braking());
    let r = recipe(
        &dir,
        "braking",
        BRAKING_MAP,
        "descripton = \"typo\"",
        "windw = { settling_s = 1.0 }",
        "tyre = \"B\"\nchannels = { fxx = \"FXW\" }",
    );
    let (code, _, stderr) = import(&dir, &r);
    assert_eq!(code, 1, "{stderr}");
    for (needle, key) in [
        ("descripton", "descripton"),
        ("windw", "windw"),
        ("tyre", "tyre"),
        ("fxx", "fxx"),
    ] {
        let at = format!("{}:{}:", r.display(), line_of(&r, needle));
        assert!(
            stderr
                .lines()
                .any(|l| l.contains(&at) && l.contains(&format!("unknown key `{key}`"))),
            "`{key}` at `{at}` in\n{stderr}"
        );
    }
}

/// A CSV file's rows by column name.
fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?}", row[key]))
}

#[test]
fn stated_repeatability_combines_in_quadrature() {
    let dir = tmp("repeat");
    write_record(&dir, "r1", &Rec::braking());
    // without: σ is the within-run σ of the mean
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let (code, _, stderr) = import(&dir, &r);
    assert_eq!(code, 0, "{stderr}");
    let within = num(&rows(&dir.join("campaign/tests.csv"))[0], "fx_sigma_N");
    // with: σ² = σ_mean² + (rel·max(|F_x|, 0.01·F_z))² + abs² (GUM; the scatter
    // between runs relative to the force, floored at 1 % of the load near free
    // rolling), on the same record
    let r = recipe(
        &dir,
        "braking",
        BRAKING_MAP,
        "",
        "repeatability = { rel = 0.02, abs_N = 5.0 }",
        "",
    );
    let (code, stdout, stderr) = import(&dir, &r);
    assert_eq!(code, 0, "{stderr}");
    assert!(!stderr.contains("within-run noise only"), "{stderr}");
    let row = &rows(&dir.join("campaign/tests.csv"))[0];
    let (fz, fx, sigma) = (num(row, "load_N"), num(row, "fx_N"), num(row, "fx_sigma_N"));
    let expected = (within * within + (0.02 * fx.abs().max(0.01 * fz)).powi(2) + 25.0).sqrt();
    // the shortest round-trip numbers carry 1e-15; 1e-9 is the brief's tolerance
    assert!(
        ((sigma - expected) / expected).abs() < 1e-9,
        "{sigma} vs {expected}"
    );
    // the repeatability term dominates here (34 N against a within-run σ of ≈ 1 N)
    assert!(
        within < 5.0 && sigma > 6.0 * within.max(5.0),
        "{within} {sigma}"
    );
    // the summary states the method and the numbers, on stdout and in campaign.toml
    assert!(stdout.contains("in quadrature (GUM)"), "{stdout}");
    let toml = std::fs::read_to_string(dir.join("campaign/campaign.toml")).unwrap();
    assert!(
        toml.contains("# fx_sigma_N: combined with the stated repeatability"),
        "{toml}"
    );
    assert!(
        toml.contains(&format!(
            "median {:.4} N",
            (0.02 * fx.abs().max(0.01 * fz)).hypot(5.0)
        )),
        "{toml}"
    );
}

#[test]
fn nominal_set_points_become_columns() {
    let dir = tmp("nominal");
    write_record(&dir, "r1", &Rec::braking());
    let r = recipe(
        &dir,
        "braking",
        BRAKING_MAP,
        "",
        "nominal = { load_N = 5600, speed_mps = 0.06, ice_temp_C = -10 }",
        "condition = \"c1\"\nnominal = { inflation_kPa = 193, tire_temp_C = -10 }",
    );
    let (code, _, stderr) = import(&dir, &r);
    assert_eq!(code, 0, "{stderr}");
    let row = &rows(&dir.join("campaign/tests.csv"))[0];
    assert_eq!(row["condition"], "c1");
    for (col, v) in [
        ("nominal_load_N", 5600.0),
        ("nominal_speed_mps", 0.06),
        ("nominal_inflation_kPa", 193.0),
        ("nominal_tire_temp_C", -10.0),
        ("nominal_ice_temp_C", -10.0),
    ] {
        assert_eq!(num(row, col), v, "{col}");
    }
    // and the measured means stay what they were (within the noise of 0.1 %)
    assert!((num(row, "load_N") / 5600.0 - 1.0).abs() < 1e-3);
}

#[test]
fn validate_checks_a_recipe_as_the_import_does_before_reading() {
    let dir = tmp("validate");
    write_record(&dir, "r1", &Rec::braking());
    let r = recipe(&dir, "braking", BRAKING_MAP, "", "", "");
    let (code, stdout, stderr) = atiim(&["validate", r.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("valid (1 warning)"), "{stdout}");
    assert!(stderr.contains("within-run noise only"), "{stderr}");
    // a missing record and an unknown key: both listed, exit 1
    let bad = recipe(&dir, "braking", BRAKING_MAP, "", "", "tyre = \"B\"");
    let text = std::fs::read_to_string(&bad)
        .unwrap()
        .replace("\"r1.csv\"", "\"nope.csv\"");
    std::fs::write(&bad, text).unwrap();
    let (code, stdout, stderr) = atiim(&["validate", bad.to_str().unwrap()]);
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    for (needle, words) in [("nope.csv", "no such file"), ("tyre", "unknown key `tyre`")] {
        let at = format!("{}:{}:", bad.display(), line_of(&bad, needle));
        assert!(
            stderr.lines().any(|l| l.contains(&at) && l.contains(words)),
            "`{words}` at `{at}` in\n{stderr}"
        );
    }
    assert!(stdout.contains("2 errors"), "{stdout}");
}
