//! `atiim import` of a TYDEX file as a lab writes it (docs/formats.md "TYDEX",
//! "Encoding", "Dropouts"): standard channel names and no channel map, kN / km/h /
//! rpm, a FACTOR with offsets, a blank unit field, NOTAVAIL samples, `°C` in
//! Latin-1 and `**CONSTANTS` with the inflation pressure and R_e. The import's
//! tests.csv holds the exact means of the samples the file encodes; a recipe that
//! contradicts the record's constants is refused naming both; dropouts above 1 %
//! of a channel are refused naming the file, the line and the channel.
//!
//! The files are written into a scratch folder by the test (no shipped fixture).

mod common;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh folder for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-lab-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The CLI, through the shared harness.
fn atiim(args: &[&str]) -> (i32, String, String) {
    common::atiim_cli(args)
}

/// 40 s at 50 Hz.
const N: usize = 2000;
/// R_e = 12 in, exactly 0.3048 m.
const R_E: f64 = 0.3048;
const V: f64 = 0.06;
const SLIP: f64 = -0.04;

/// The physical value of sample k, SI (°C): t, F_x, F_z, V, ω, TC1, TC2.
fn truth(k: usize) -> [f64; 7] {
    let d = |p: usize, m: usize| ((k * p) % m) as f64 - ((m - 1) / 2) as f64;
    [
        k as f64 / 50.0,
        -1650.0 + 4.0 * d(7, 11),
        5600.0 + 2.0 * d(3, 7),
        V,
        (1.0 + SLIP) * V / R_E,
        -9.5 + 0.01 * d(1, 3),
        -9.3 + 0.02 * d(2, 5),
    ]
}

/// The samples (k) the lab file writes NOTAVAIL in, per column (from 0).
const NOTAVAIL: [(usize, usize); 4] = [(300, 1), (900, 2), (1500, 6), (100, 3)];

/// The lab file, Latin-1 bytes: `extra` more NOTAVAIL samples of F_x.
fn lab_file(extra_fx: &[usize]) -> Vec<u8> {
    let mut s = String::from(
        "**HEADER\n\
         RELEASE   TYDEX format 1.3\n\
         MEASID    lab run 12\n\
         SUPPLIER  Eislabor Köln\n\
         **COMMENTS\n\
         braking at 4 % slip on ice, written as the rig's export writes it\n\
         **CONSTANTS\n\
         ! name    description                 unit     value\n\
         INFLPRES  Inflation pressure          kPa      193\n\
         RE        Effective rolling radius    in       12\n\
         **MEASURCHANNELS\n\
         ! name    description                 unit     factor  [measoffset physoffset]\n",
    );
    let channels = [
        ("RUNTIME", "Running time", "s", "1"),
        ("FX", "Longitudinal force", "kN", "0.001"),
        ("FZW", "Vertical force", "kN", "0.002  1000  -0.1"),
        ("VX", "Carriage speed", "km/h", "1"),
        ("WHROTSPD", "Wheel rotational speed", "rpm", "1"),
        ("TC1", "Thermocouple 1", "°C", "1"),
        ("TC2", "Thermocouple 2", "°C", "1"),
        ("SLIPANGL", "Slip angle", "", "1"),
    ];
    for (name, description, unit, numbers) in channels {
        let _ = writeln!(s, "{name:<10}{description:<28}{unit:<9}{numbers}");
    }
    s.push_str("**MEASURDATA\n");
    for k in 0..N {
        let x = truth(k);
        // as written: F_x in units of 0.001 kN (N), F_z raw = (kN + 0.1)/0.002 + 1000
        let mut cells = [
            format!("{}", x[0]),
            format!("{}", x[1]),
            format!("{}", x[2] / 2.0 + 1050.0),
            format!("{}", x[3] * 3.6),
            format!("{}", x[4] * 30.0 / std::f64::consts::PI),
            format!("{}", x[5]),
            format!("{}", x[6]),
            "0.0".to_string(),
        ];
        for &(at, c) in &NOTAVAIL {
            if at == k {
                cells[c] = "NOTAVAIL".into();
            }
        }
        if extra_fx.contains(&k) {
            cells[1] = "NOTAVAIL".into();
        }
        let _ = writeln!(s, "{}", cells.join("  "));
    }
    s.push_str("**END\n");
    s.chars()
        .map(|c| u8::try_from(u32::from(c)).expect("Latin-1"))
        .collect()
}

/// The first line (from 1) of the lab file holding `needle`.
fn line_of(bytes: &[u8], needle: &str) -> usize {
    let text: String = bytes.iter().map(|&b| char::from(b)).collect();
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

/// A recipe with no channel map for the lab file; `extra` keys go in the run.
fn recipe(dir: &Path, extra: &str) -> PathBuf {
    let text = format!(
        r#"name = "lab"
description = "a lab's TYDEX export"
compounds = "{}"
synthetic = false
[[run]]
test_id = "lab-1"
tire = "B"
mode = "braking"
record = "lab.tdx"
map = "{}"
tire_temp_C = -10
ice_temp_C = -10
thermocouple_base_C = -10
fx_resolution_N = 1
t_start_s = 5.0
t_end_s = 35.0
units = {{ SLIPANGL = "deg" }}
{extra}"#,
        root().join("datasets/materials/compounds.toml").display(),
        root()
            .join("datasets/campaigns/rig-table3/maps/B-c1-v0.06-br040.csv")
            .display()
    );
    let p = dir.join("recipe.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// tests.csv's one row by column name.
fn row(campaign: &Path) -> HashMap<String, String> {
    let text = std::fs::read_to_string(campaign.join("tests.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let values: Vec<&str> = lines.next().unwrap().split(',').collect();
    header
        .into_iter()
        .zip(values)
        .map(|(k, v)| (k.to_string(), v.trim_matches('"').to_string()))
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {}", row[key]))
}

#[test]
fn a_lab_tydex_file_imports_to_its_exact_means() {
    let dir = tmp("good");
    let bytes = lab_file(&[]);
    std::fs::write(dir.join("lab.tdx"), &bytes).unwrap();
    let out = dir.join("campaign");
    let (code, stdout, stderr) = atiim(&[
        "import",
        recipe(&dir, "").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let r = row(&out);
    // The closed form: the plain mean, over the window t = 5 … 35 s (samples 250 …
    // 1750), of the physical values the file encodes, without the samples dropped
    // for a NOTAVAIL in a used channel (F_x at 300, F_z at 900, TC2 at 1500; V's at
    // 100 lies outside the window). Tolerance 1e-9 relative: every value is written
    // in its shortest round-trip form and scaled back (kN, km/h, rpm, the offsets)
    // with a few rounding steps of 1.1e-16 each, summed over 1498 samples.
    let kept: Vec<usize> = (250..=1750)
        .filter(|k| ![300, 900, 1500].contains(k))
        .collect();
    let mean = |f: &dyn Fn(&[f64; 7]) -> f64| {
        kept.iter().map(|&k| f(&truth(k))).sum::<f64>() / kept.len() as f64
    };
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1.0),
            "{what}: {got} vs {want}"
        );
    };
    close(num(&r, "fx_N"), mean(&|x| x[1]), "fx_N");
    close(num(&r, "load_N"), mean(&|x| x[2]), "load_N");
    close(num(&r, "speed_mps"), V, "speed_mps");
    // slip by Eq. 30 from ω, V and R_e = 12 in from **CONSTANTS
    close(num(&r, "slip"), SLIP, "slip");
    // ΔT from TC1 and TC2 (standard names, °C written as byte 0xB0)
    close(
        num(&r, "dT_meas_C"),
        mean(&|x| (x[5] + x[6]) / 2.0 + 10.0),
        "dT_meas_C",
    );
    // inflation from **CONSTANTS (the recipe gives none)
    assert_eq!(num(&r, "inflation_kPa"), 193.0);
    assert_eq!(
        (num(&r, "window_start_s"), num(&r, "window_end_s")),
        (5.0, 35.0)
    );
    // what the user is told: the Latin-1 reading and the dropouts, as warnings
    // naming the file; the blank-unit slip angle takes the recipe's unit and is
    // not used
    let file = dir.join("lab.tdx").display().to_string();
    let first_latin1 = line_of(&bytes, "Köln");
    assert!(
        stderr.contains(&format!(
            "warning: {file}:{first_latin1}: not UTF-8 (byte 0xf6): read as Latin-1"
        )),
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!(
            "warning: {file}: 4 of 2000 samples dropped for dropouts"
        )) && stderr.contains("`FX` 1 (line ")
            && stderr.contains("`TC2` 1 (line "),
        "{stderr}"
    );
    assert!(stdout.contains("imported 1 run into"), "{stdout}");
    assert!(!stdout.contains("(0 warnings)"), "{stdout}");
}

#[test]
fn a_recipe_that_contradicts_the_records_constants_is_refused_naming_both() {
    let dir = tmp("constants");
    let bytes = lab_file(&[]);
    std::fs::write(dir.join("lab.tdx"), &bytes).unwrap();
    let file = dir.join("lab.tdx").display().to_string();
    let out = dir.join("campaign");
    // 200 kPa against 193 kPa: 3.6 % apart, beyond the 1 % allowed
    let p = recipe(&dir, "inflation_kPa = 200\n");
    let (code, _, stderr) = atiim(&[
        "import",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    let line = std::fs::read_to_string(&p)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("inflation_kPa"))
        .unwrap()
        + 1;
    assert!(
        stderr.contains(&format!(
            "{}:{line}: run 1 (`lab-1`): inflation_kPa = 200 disagrees with the record's constant `INFLPRES` = 193 kPa ({file}:{}): 3.63 % apart",
            p.display(),
            line_of(&bytes, "INFLPRES")
        )),
        "{stderr}"
    );
    assert!(!out.exists());
    // within 1 % (193.5 kPa, 0.26 %) the recipe's value is taken
    let p = recipe(&dir, "inflation_kPa = 193.5\nr_e_m = 0.305\n");
    let (code, stdout, stderr) = atiim(&[
        "import",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert_eq!(num(&row(&out), "inflation_kPa"), 193.5);
    // R_e of 0.31 m against 12 in = 0.3048 m: 1.7 % apart
    let p = recipe(&dir, "r_e_m = 0.31\n");
    let (code, _, stderr) = atiim(&[
        "import",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("r_e_m = 0.31 disagrees with the record's constant `RE` = 12 in (")
            && stderr.contains(&format!("{file}:{}", line_of(&bytes, "RE        "))),
        "{stderr}"
    );
}

#[test]
fn dropouts_above_one_percent_are_refused_naming_the_file_and_channel() {
    let dir = tmp("dropouts");
    // F_x misses 21 samples of 2000 (1.05 % > 1 %), none consecutive
    let extra: Vec<usize> = (0..20).map(|j| 400 + 50 * j).collect();
    let bytes = lab_file(&extra);
    std::fs::write(dir.join("lab.tdx"), &bytes).unwrap();
    let file = dir.join("lab.tdx").display().to_string();
    let out = dir.join("campaign");
    let p = recipe(&dir, "");
    let (code, _, stderr) = atiim(&[
        "import",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{stderr}");
    // the first F_x dropout: sample 300, at the data's first line + 300
    let first = line_of(&bytes, "**MEASURDATA") + 1 + 300;
    assert!(
        stderr.contains(&format!(
            "{file}:{first}: column 2 (`FX`): `NOTAVAIL` is not a number; 21 of the channel's 2000 samples are missing"
        )),
        "{stderr}"
    );
    assert!(!out.exists());
}
