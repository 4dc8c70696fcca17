//! A user's own rig data: the usual mistakes of real rig files, each made in a copy
//! of the shipped `rig-table3` campaign (tire B's 45 tests) and run through the
//! release binary as a user runs it (`atiim validate`, `atiim fit`). Each test
//! asserts the exit code (docs/formats.md: 0 done, 1 a failure it explains) and that
//! the message names the file and the line or key at fault.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Columns of tests.csv (0-based), as in the shipped file's header.
const LOAD: usize = 3;
const TIRE_TEMP: usize = 5;
const ICE_TEMP: usize = 6;
const SPEED: usize = 7;
const SLIP: usize = 8;
const MAP: usize = 11;

/// A copy of rig-table3 restricted to tire B, in its own folder.
struct Camp {
    dir: PathBuf,
}

impl Camp {
    fn new(name: &str) -> Camp {
        let src = root().join("datasets/campaigns/rig-table3");
        let dir =
            std::env::temp_dir().join(format!("atiim-userdata-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("maps")).unwrap();
        let meta = std::fs::read_to_string(src.join("campaign.toml")).unwrap();
        let compounds = root().join("datasets/materials/compounds.toml");
        let meta = meta
            .lines()
            .map(|l| {
                if l.starts_with("compounds = ") {
                    format!("compounds = {:?}", compounds.display().to_string())
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        std::fs::write(dir.join("campaign.toml"), meta + "\n").unwrap();
        let tests = std::fs::read_to_string(src.join("tests.csv")).unwrap();
        let mut rows = Vec::new();
        for (i, l) in tests.lines().enumerate() {
            let f: Vec<&str> = l.split(',').collect();
            if i == 0 || f[1] == "B" {
                if i > 0 {
                    std::fs::copy(src.join(f[MAP]), dir.join(f[MAP])).unwrap();
                }
                rows.push(l.to_string());
            }
        }
        std::fs::write(dir.join("tests.csv"), rows.join("\n") + "\n").unwrap();
        Camp { dir }
    }

    fn tests_csv(&self) -> PathBuf {
        self.dir.join("tests.csv")
    }

    fn rows(&self) -> Vec<Vec<String>> {
        std::fs::read_to_string(self.tests_csv())
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(String::from).collect())
            .collect()
    }

    fn write_rows(&self, rows: &[Vec<String>]) {
        let text: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
        std::fs::write(self.tests_csv(), text.join("\n") + "\n").unwrap();
    }

    /// Sets column `col` of file line `line` (1 = header).
    fn set(&self, line: usize, col: usize, value: &str) {
        let mut rows = self.rows();
        rows[line - 1][col] = value.to_string();
        self.write_rows(&rows);
    }

    fn cell(&self, line: usize, col: usize) -> String {
        self.rows()[line - 1][col].clone()
    }

    fn add_meta(&self, text: &str) {
        let p = self.dir.join("campaign.toml");
        let meta = std::fs::read_to_string(&p).unwrap();
        // Top-level keys go before the first table.
        let at = meta.find("\n[").map_or(meta.len(), |i| i + 1);
        let mut out = meta[..at].to_string();
        out.push_str(text);
        out.push('\n');
        out.push_str(&meta[at..]);
        std::fs::write(p, out).unwrap();
    }

    /// A one-start fit of d (f, gradz, l held) over this campaign.
    fn experiment(&self) -> PathBuf {
        let p = self.dir.join("experiment.toml");
        std::fs::write(
            &p,
            format!(
                "name = \"userdata\"\ncampaign = {:?}\nout = \"out\"\n\
                 [parameters.f]\nvary = false\ninit = 0.1\n\
                 [parameters.gradz]\nvary = false\ninit = 0.35\n\
                 [parameters.l]\nvary = false\ninit = 6.5e-6\n\
                 [parameters.d]\ninit = 3e-3\n\
                 [fit]\nmultistart = 1\nprofiles = false\n",
                self.dir.display().to_string()
            ),
        )
        .unwrap();
        p
    }

    fn out(&self) -> PathBuf {
        self.dir.join("out")
    }
}

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn atiim(args: &[&str]) -> Run {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .output()
        .unwrap();
    Run {
        code: o.status.code(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// `atiim simulate` on the map of tests.csv line `line`, tire B at 0.06 m/s, 10 %
/// braking slip, −10 °C ice, with `extra` flags.
fn simulate(c: &Camp, line: usize, extra: &[&str]) -> Run {
    let map = c.dir.join(c.cell(line, MAP));
    let compounds = root().join("datasets/materials/compounds.toml");
    let mut args = vec![
        "simulate",
        "--map",
        map.to_str().unwrap(),
        "--compounds",
        compounds.to_str().unwrap(),
        "--tire",
        "B",
        "--speed",
        "0.06",
        "--slip",
        "-0.1",
        "--ice-temp",
        "-10",
    ];
    args.extend_from_slice(extra);
    atiim(&args)
}

fn validate(c: &Camp) -> Run {
    atiim(&["validate", c.dir.to_str().unwrap()])
}

fn fit(c: &Camp) -> Run {
    atiim(&["fit", c.experiment().to_str().unwrap()])
}

/// `file:line:` as messages print it.
fn at(c: &Camp, line: usize) -> String {
    format!("{}:{line}:", c.tests_csv().display())
}

fn reduced_chi2(c: &Camp) -> f64 {
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.out().join("fit.json")).unwrap()).unwrap();
    j["tires"]["B"]["reduced_chi2"].as_f64().unwrap()
}

#[test]
fn braking_rows_with_positive_slip_are_refused_with_the_convention_to_declare() {
    let c = Camp::new("slip-sign");
    let mut rows = c.rows();
    // Line 3 is B-c1-v0.06-br020 at slip ≈ −0.02 (the run's actual slip: a rig's
    // set-points are inexact): record every braking slip as brake slip (V − ωR)/V,
    // positive, as many rigs do.
    assert_eq!(rows[2][2], "braking");
    let said = format!(
        "slip = {} in a braking test has the traction sign",
        rows[2][SLIP].trim_start_matches('-')
    );
    assert!(said.starts_with("slip = 0.02"), "{said}");
    for r in rows.iter_mut().skip(1).filter(|r| r[2] == "braking") {
        r[SLIP] = r[SLIP].trim_start_matches('-').to_string();
    }
    c.write_rows(&rows);
    for run in [validate(&c), fit(&c)] {
        assert_eq!(run.code, Some(1), "{}", run.stderr);
        assert!(
            run.stderr.contains(&at(&c, 3))
                && run.stderr.contains(&said)
                && run
                    .stderr
                    .contains("slip_convention = \"braking_positive\""),
            "{}",
            run.stderr
        );
    }
}

#[test]
fn a_campaign_declared_braking_positive_fits_as_its_eq30_twin() {
    // The same data written in the other convention (every slip negated) and declared
    // so must give the same fit: the loader negates the file's values.
    let twin = Camp::new("eq30");
    assert_eq!(fit(&twin).code, Some(0));
    let c = Camp::new("braking-positive");
    let mut rows = c.rows();
    for r in rows.iter_mut().skip(1) {
        let s: f64 = r[SLIP].parse().unwrap();
        r[SLIP] = format!("{}", -s);
    }
    c.write_rows(&rows);
    assert_eq!(validate(&c).code, Some(1), "undeclared: refused");
    c.add_meta("slip_convention = \"braking_positive\"");
    let v = validate(&c);
    assert_eq!(v.code, Some(0), "{}", v.stderr);
    let f = fit(&c);
    assert_eq!(f.code, Some(0), "{}", f.stderr);
    // Same residuals to the last digits: the loader's negation is exact.
    let (a, b) = (reduced_chi2(&twin), reduced_chi2(&c));
    assert!((a - b).abs() <= 1e-12 * a, "{a} vs {b}");
    // An unknown convention is named with its key and line.
    c.add_meta("");
    let p = c.dir.join("campaign.toml");
    let meta = std::fs::read_to_string(&p)
        .unwrap()
        .replace("\"braking_positive\"", "\"brake\"");
    std::fs::write(&p, meta).unwrap();
    let v = validate(&c);
    assert_eq!(v.code, Some(1));
    assert!(
        v.stderr.contains("campaign.toml:") && v.stderr.contains("slip_convention = \"brake\""),
        "{}",
        v.stderr
    );
}

#[test]
fn free_rolling_with_a_large_slip_is_refused() {
    let c = Camp::new("free-rolling");
    assert_eq!(c.cell(2, 2), "free_rolling");
    c.set(2, SLIP, "-0.5");
    let v = validate(&c);
    assert_eq!(v.code, Some(1));
    assert!(
        v.stderr.contains(&at(&c, 2)) && v.stderr.contains("slips by at most 0.05"),
        "{}",
        v.stderr
    );
    // A braking test at zero slip is free rolling mislabelled.
    let c = Camp::new("zero-slip");
    c.set(3, SLIP, "0");
    let v = validate(&c);
    assert_eq!(v.code, Some(1));
    assert!(
        v.stderr.contains(&at(&c, 3)) && v.stderr.contains("zero slip is free_rolling"),
        "{}",
        v.stderr
    );
}

#[test]
fn a_load_in_kn_stops_validate_and_a_fit_unless_allowed() {
    let c = Camp::new("kn");
    let kn = format!("{}", c.cell(3, LOAD).parse::<f64>().unwrap() / 1e3);
    c.set(3, LOAD, &kn);
    // validate says what fit will say: not `valid` for a campaign fit refuses
    let v = validate(&c);
    assert_eq!(v.code, Some(1), "an error for validate too: {}", v.stderr);
    let warn = format!("error: {}", at(&c, 3));
    assert!(
        v.stderr.contains(&warn) && v.stderr.contains("load_N recorded in kN?"),
        "{}",
        v.stderr
    );
    let f = fit(&c);
    assert_eq!(f.code, Some(1), "{}", f.stderr);
    assert!(
        f.stderr.contains(&format!("error: {}", at(&c, 3)))
            && f.stderr.contains("load_N recorded in kN?")
            && f.stderr.contains("allow_load_mismatch = true"),
        "{}",
        f.stderr
    );
    assert!(
        !c.out().join("fit.json").exists(),
        "no report from a refused fit"
    );
    // Allowed: the fit runs, and the warning is in both reports.
    c.add_meta("allow_load_mismatch = true");
    let f = fit(&c);
    assert_eq!(f.code, Some(0), "{}", f.stderr);
    let md = std::fs::read_to_string(c.out().join("report.md")).unwrap();
    assert!(
        md.contains("Campaign warnings") && md.contains("load_N recorded in kN?"),
        "{md}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.out().join("fit.json")).unwrap()).unwrap();
    assert!(j["campaign_warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains(&at(&c, 3))));
}

#[test]
fn load_tolerance_sets_how_far_the_map_may_be_from_the_load() {
    // 30 % more load than the map carries: beyond the default 10 %, inside 50 %.
    let c = Camp::new("tolerance");
    let more = format!("{}", c.cell(3, LOAD).parse::<f64>().unwrap() * 1.3);
    c.set(3, LOAD, &more);
    let f = fit(&c);
    assert_eq!(f.code, Some(1), "{}", f.stderr);
    assert!(
        f.stderr.contains(&at(&c, 3)) && f.stderr.contains("load_tolerance 0.1"),
        "{}",
        f.stderr
    );
    assert!(
        !f.stderr.contains("likely a unit slip"),
        "30 % is no unit: {}",
        f.stderr
    );
    c.add_meta("load_tolerance = 0.5");
    let v = validate(&c);
    assert_eq!(v.code, Some(0));
    assert!(!v.stderr.contains("off load_N"), "{}", v.stderr);
    assert_eq!(fit(&c).code, Some(0));
    c.add_meta("load_tolerance = -1");
    let p = c.dir.join("campaign.toml");
    let meta = std::fs::read_to_string(&p)
        .unwrap()
        .replace("load_tolerance = 0.5\n", "");
    std::fs::write(&p, meta).unwrap();
    let v = validate(&c);
    assert_eq!(v.code, Some(1));
    assert!(
        v.stderr.contains("campaign.toml:") && v.stderr.contains("load_tolerance = -1"),
        "{}",
        v.stderr
    );
}

/// Rewrites the map of tests.csv line `line`: every value through `value`, and the
/// UNITS line through `units`.
fn rewrite_map(c: &Camp, line: usize, value: impl Fn(f64) -> f64, units: &str) -> PathBuf {
    let map = c.dir.join(c.cell(line, MAP));
    let text = std::fs::read_to_string(&map).unwrap();
    let mut in_frames = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with("UNITS ") {
                return format!("UNITS {units}");
            }
            if l.starts_with("Frame") {
                in_frames = true;
                return l.to_string();
            }
            if !in_frames || l.trim().is_empty() {
                return l.to_string();
            }
            l.split(',')
                .map(|v| match v.trim().parse::<f64>() {
                    Ok(x) => format!("{}", value(x)),
                    Err(_) => v.to_string(),
                })
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect();
    std::fs::write(&map, out.join("\n") + "\n").unwrap();
    map
}

#[test]
fn a_map_in_psi_labelled_kpa_and_one_labelled_kgf_are_named() {
    let c = Camp::new("units");
    // Line 3: values in psi under UNITS kPa (Σp·A 1/6.9 of the load).
    rewrite_map(&c, 3, |x| x / 6.894757293168, "kPa");
    // Line 4: values in kPa under UNITS kgf/cm2 (Σp·A 98 times the load).
    rewrite_map(&c, 4, |x| x, "kgf/cm2");
    // validate refuses what fit refuses, with the same lines
    let v = validate(&c);
    assert_eq!(v.code, Some(1), "{}", v.stderr);
    for (line, words) in [
        (3, "the map's values in psi under UNITS kPa?"),
        (4, "the map's values in kPa under UNITS kgf/cm2?"),
    ] {
        assert!(
            v.stderr
                .lines()
                .any(|l| l.contains(&at(&c, line)) && l.contains(words)),
            "line {line}, `{words}`: {}",
            v.stderr
        );
    }
    let f = fit(&c);
    assert_eq!(f.code, Some(1), "{}", f.stderr);
    assert!(
        f.stderr.contains(&at(&c, 3)) && f.stderr.contains(&at(&c, 4)),
        "{}",
        f.stderr
    );
}

#[test]
fn kelvin_temperatures_and_a_speed_in_kmh_are_refused() {
    let c = Camp::new("kelvin");
    c.set(2, TIRE_TEMP, "263.15");
    c.set(3, ICE_TEMP, "263.15");
    c.set(4, SPEED, "500");
    for run in [validate(&c), fit(&c)] {
        assert_eq!(run.code, Some(1), "{}", run.stderr);
        for (line, words) in [
            (2, "tire_temp_C = `263.15`"),
            (2, "looks like Kelvin (263.15 K = -10.00 °C)"),
            (3, "ice_temp_C = `263.15`"),
            (3, "looks like Kelvin"),
            (4, "speed_mps = `500`: must be > 0 and at most 100 m/s"),
        ] {
            assert!(
                run.stderr
                    .lines()
                    .any(|l| l.contains(&at(&c, line)) && l.contains(words)),
                "line {line}, `{words}`: {}",
                run.stderr
            );
        }
    }
}

#[test]
fn a_one_row_compound_table_under_other_tire_temperatures_is_a_warning_in_the_fit_report() {
    // rig-table3's tests are at −10, −5 and −1 °C; the shipped compound B has one row.
    let c = Camp::new("one-row");
    let v = validate(&c);
    assert_eq!(v.code, Some(0));
    let words = "has one property row (at -1 °C): its properties are constant";
    assert!(
        v.stderr.contains("warning: ") && v.stderr.contains(words),
        "{}",
        v.stderr
    );
    let f = fit(&c);
    assert_eq!(f.code, Some(0), "{}", f.stderr);
    assert!(f.stderr.contains(words), "fit prints it: {}", f.stderr);
    let md = std::fs::read_to_string(c.out().join("report.md")).unwrap();
    assert!(md.contains(words), "{md}");
    // With a second row the temperature matters and the warning goes.
    let compounds = c.dir.join("compounds.toml");
    let text = std::fs::read_to_string(root().join("datasets/materials/compounds.toml")).unwrap();
    let row = "[[tire.B.props]]\ntemp_C = -12.0\ndensity_kg_m3 = 1103\nconductivity_W_mK = 0.3\nspecific_heat_J_kgK = 1871\nyoungs_modulus_Pa = 4.0e6\n";
    std::fs::write(&compounds, format!("{text}\n{row}")).unwrap();
    let p = c.dir.join("campaign.toml");
    let meta: String = std::fs::read_to_string(&p)
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("compounds = ") {
                "compounds = \"compounds.toml\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&p, meta).unwrap();
    let v = validate(&c);
    assert_eq!(v.code, Some(0), "{}", v.stderr);
    assert!(!v.stderr.contains("one property row"), "{}", v.stderr);
    assert!(!v.stdout.is_empty());
}

/// An experiment over `c` with f, d, gradz and l all free (their defaults), and
/// `extra` top-level lines.
/// An experiment fitting f, d, ∇z and l on the user's campaign under the direct observation
/// (these tests are about user data, written for it: the brush would free k_t, f_rr too), read with the plane
/// source (docs/model.md §3): at 0.06 m/s no cell is then wet, so only d can be
/// identified, which these tests of the reports rely on.
fn experiment_all_free(c: &Camp, name: &str, extra: &str) -> PathBuf {
    let p = c.dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "name = \"{name}\"\ncampaign = {:?}\nout = \"{name}\"\n{extra}\n\
             [model]\nthermal = \"plane-source\"\nobservation = \"direct\"\n\
             [fit]\nmultistart = 1\nprofiles = false\n",
            c.dir.display().to_string()
        ),
    )
    .unwrap();
    p
}

fn fit_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("fit.json")).unwrap()).unwrap()
}

/// No input is called identifiable with a relative stderr above 100 % or an interval
/// that reaches a bound or infinity (the rule of docs/formats.md "fit.json").
fn assert_identifiable_means_bounded(j: &serde_json::Value) {
    for (tire, t) in j["tires"].as_object().unwrap() {
        for (name, p) in t["params"].as_object().unwrap() {
            if p["identifiable"] != serde_json::Value::Bool(true) {
                continue;
            }
            let v = p["value"].as_f64().unwrap();
            let s = p["stderr"].as_f64().unwrap();
            let ci = p["ci95"].as_array().unwrap();
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            let (min, max) = (p["min"].as_f64().unwrap(), p["max"].as_f64().unwrap());
            assert!(
                s <= v.abs() && lo > min && hi < max,
                "tire {tire}: {name} = {v} ± {s}, interval [{lo}, {hi}] in [{min}, {max}] called identifiable"
            );
        }
    }
}

#[test]
fn params_toml_holds_only_identified_values_and_fixed_refuses_the_rest() {
    // At 0.06 m/s under the plane source no cell is wet: f, gradz and l enter no
    // prediction.
    let c = Camp::new("params");
    let e = experiment_all_free(&c, "all", "");
    let f = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(f.code, Some(0), "{}", f.stderr);
    let j = fit_json(&c.dir.join("all"));
    assert_identifiable_means_bounded(&j);
    for (name, id) in [("d", true), ("f", false), ("gradz", false), ("l", false)] {
        assert_eq!(
            j["tires"]["B"]["params"][name]["identifiable"],
            serde_json::Value::Bool(id),
            "{name}"
        );
    }
    // The covariance (SI) of the inputs with a stderr: here d alone, var = stderr².
    let d = &j["tires"]["B"]["params"]["d"];
    let var = j["tires"]["B"]["covariance"]["d"]["d"].as_f64().unwrap();
    let se = d["stderr"].as_f64().unwrap();
    assert!((var - se * se).abs() <= 1e-12 * se * se, "{var} vs {se}²");
    assert!(j["tires"]["B"]["covariance"].get("f").is_none());
    let text = std::fs::read_to_string(c.dir.join("all/params.toml")).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let b = table["tire"]["B"].as_table().unwrap();
    assert!(
        b.contains_key("d")
            && !b.contains_key("f")
            && !b.contains_key("gradz")
            && !b.contains_key("l"),
        "{text}"
    );
    assert!(
        text.lines()
            .any(|l| l.starts_with("# f = ") && l.contains("not identified: ")),
        "{text}"
    );
    assert_eq!(b["not_identified"].as_array().unwrap().len(), 3, "{text}");
    // `fixed =` that file: refused with the file, its line and the key to accept it.
    let held = experiment_all_free(&c, "held", "fixed = \"all/params.toml\"");
    let f = atiim(&["fit", held.to_str().unwrap()]);
    assert_eq!(f.code, Some(1), "{}", f.stderr);
    let line = text
        .lines()
        .position(|l| l.starts_with("not_identified"))
        .unwrap()
        + 1;
    assert!(
        f.stderr.contains(&format!("params.toml:{line}:"))
            && f.stderr.contains("did not identify f, gradz, l")
            && f.stderr.contains("fixed_allow_unidentified = true"),
        "{}",
        f.stderr
    );
    // Accepted when told: d is held, the others are free again (and unidentified).
    let ok = experiment_all_free(
        &c,
        "accepted",
        "fixed = \"all/params.toml\"\nfixed_allow_unidentified = true",
    );
    let f = atiim(&["fit", ok.to_str().unwrap()]);
    assert_eq!(f.code, Some(0), "{}", f.stderr);
    let j = fit_json(&c.dir.join("accepted"));
    assert_eq!(
        j["tires"]["B"]["params"]["d"]["vary"],
        serde_json::Value::Bool(false)
    );
    // simulate --params with that file names f as given nowhere rather than using a start.
    let s = simulate(
        &c,
        2,
        &["--params", c.dir.join("all/params.toml").to_str().unwrap()],
    );
    assert_eq!(s.code, Some(1), "{}", s.stderr);
    assert!(s.stderr.contains("input `f` is not given"), "{}", s.stderr);
}

#[test]
fn a_fit_of_loads_in_kn_says_it_does_not_describe_its_data() {
    // Every load in kN (allowed, so that the fit runs): predicted |F_x| = μ F_z is
    // 1000 times too small, and no input can make up for it within its bounds.
    let c = Camp::new("all-kn");
    let mut rows = c.rows();
    for r in rows.iter_mut().skip(1) {
        r[LOAD] = format!("{}", r[LOAD].parse::<f64>().unwrap() / 1e3);
    }
    c.write_rows(&rows);
    c.add_meta("allow_load_mismatch = true");
    let e = experiment_all_free(&c, "kn", "");
    let f = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(f.code, Some(0), "{}", f.stderr);
    assert!(
        f.stdout
            .contains("warning: the fit does not describe the data"),
        "{}",
        f.stdout
    );
    let md = std::fs::read_to_string(c.dir.join("kn/report.md")).unwrap();
    assert!(
        md.contains("**Warning: the fit does not describe the data"),
        "{md}"
    );
    let j = fit_json(&c.dir.join("kn"));
    assert!(!j["tires"]["B"]["quality_warnings"]
        .as_array()
        .unwrap()
        .is_empty());
    assert_identifiable_means_bounded(&j);
    // d goes to its lower bound to raise μ_dry ∝ 1/d as far as it can: the active side.
    let d = &j["tires"]["B"]["params"]["d"];
    assert_eq!(d["at_bound"], serde_json::Value::Bool(true));
    assert_eq!(d["bound_side"], "lower");
}

#[test]
fn a_posterior_of_a_fit_that_does_not_describe_its_data_says_so_everywhere() {
    // The loads-in-kN misfit, sampled: the sampler's status may say converged (it
    // speaks of the chains only), but posterior.json says describes_data = false with
    // the fit's warnings, and posterior.md/html and the command's output lead with
    // them (issue 19). Short fixed-length run: the verdict does not depend on it.
    let c = Camp::new("post-kn");
    let mut rows = c.rows();
    for r in rows.iter_mut().skip(1) {
        r[LOAD] = format!("{}", r[LOAD].parse::<f64>().unwrap() / 1e3);
    }
    c.write_rows(&rows);
    c.add_meta("allow_load_mismatch = true");
    let e = experiment_all_free(
        &c,
        "kn",
        "[posterior]\nwalkers = 32\nsteps = 60\nburn_in = 20\nmax_steps = 60\nout = \"kn-post\"",
    );
    let r = atiim(&["posterior", e.to_str().unwrap()]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout
            .contains("warning: the fit of tire B: the fit does not describe the data"),
        "{}",
        r.stdout
    );
    let dir = c.dir.join("kn-post");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("posterior.json")).unwrap())
            .unwrap();
    let b = &j["tires"]["B"];
    assert_eq!(b["describes_data"], serde_json::Value::Bool(false), "{b}");
    assert!(b["fit_warnings"][0]
        .as_str()
        .unwrap()
        .starts_with("the fit does not describe the data"));
    // The fit scales its covariance (the default), so the posterior's noise does too,
    // and its scale s says how far the stated σ are off (loads 1000× too small).
    assert_eq!(b["noise"], "scaled");
    assert!(b["noise_scale"]["median"].as_f64().unwrap() > 10.0, "{b}");
    for page in ["posterior.md", "posterior.html"] {
        let text = std::fs::read_to_string(dir.join(page)).unwrap();
        let warn = text.find("The fit's warnings").unwrap_or(usize::MAX);
        let how = text.find("How it was sampled").unwrap();
        assert!(warn < how, "{page}: the fit's warnings come first");
        assert!(
            text.contains("tire B: the fit does not describe the data"),
            "{page}"
        );
    }
}

#[test]
fn report_html_has_the_statistics_the_tables_and_one_panel_per_condition() {
    let c = Camp::new("html");
    let e = experiment_all_free(&c, "page", "");
    assert_eq!(atiim(&["fit", e.to_str().unwrap()]).code, Some(0));
    let dir = c.dir.join("page");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for words in [
        "Fit statistics",
        "data points (n_data)",
        "tolerances and settings",
        "ftol = ",
        "degrees of freedom",
        "best start: iterations, nfev, njev",
        "value ± stderr (rel.) (init)",
        "(init = 0.0010000)", // d's default start, 1e-3 m, with 5 significant digits
        "<b>not identifiable</b>: no data depends on it",
        "Campaign warnings",
        "<h3>Starts</h3>",
        "compare_B.svg",
        "residual_grid_B.svg",
    ] {
        assert!(html.contains(words), "`{words}` missing from report.html");
    }
    // 60 forces and 60 thermocouple readings (tire B: 15 tests at each of c1 and c2,
    // 30 at c3, run twice): 120 data, 4 free inputs (the direct observation), 116
    // degrees of freedom.
    assert!(
        html.contains("<td>degrees of freedom</td><td>116</td>"),
        "{html}"
    );
    // One panel per condition group of tire B's forces: by set-point (the campaign's
    // `condition` column, c1, c2, c3), not by each run's actual load, speed and ice
    // temperature, which all differ a little on a rig.
    let rows = c.rows();
    let cond = rows[0].iter().position(|h| h == "condition").unwrap();
    let mut conds: Vec<String> = rows.iter().skip(1).map(|r| r[cond].clone()).collect();
    conds.sort();
    conds.dedup();
    assert_eq!(conds, ["c1", "c2", "c3"]);
    let svg = std::fs::read_to_string(dir.join("compare_B.svg")).unwrap();
    assert_eq!(svg.matches(" °C ice").count(), conds.len(), "{conds:?}");
    // The raw residual beside the weighted one: raw = predicted − measured, in N or K.
    let csv = std::fs::read_to_string(dir.join("residuals.csv")).unwrap();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    for l in csv.lines().skip(1) {
        let f: Vec<f64> = l
            .split(',')
            .map(|v| v.parse().unwrap_or(f64::NAN))
            .collect();
        let (m, p, s, r, raw) = (
            f[col("measured")],
            f[col("predicted")],
            f[col("sigma")],
            f[col("residual")],
            f[col("raw_residual")],
        );
        assert!((raw - (p - m)).abs() <= 1e-9 * m.abs().max(1.0), "{l}");
        assert!((raw / s - r).abs() <= 1e-9 * r.abs().max(1.0), "{l}");
        // The signed measured force beside |F_x|: braking pulls back (Eq. 30), and
        // a thermocouple row has none.
        let cells: Vec<&str> = l.split(',').collect();
        let signed = cells[col("fx_measured_signed_N")];
        match cells[col("quantity")] {
            "fx_N" => {
                let v: f64 = signed.parse().unwrap();
                assert_eq!(v.abs(), m, "{l}");
                if cells[col("mode")] == "braking" {
                    assert!(v < 0.0, "{l}");
                }
            }
            _ => assert_eq!(signed, "", "{l}"),
        }
    }
}

#[test]
fn small_cli_items_shard_usage_closed_pipe_and_one_tire() {
    // `--shard 3/2` is bad usage: the argument parser refuses it (exit 2), naming it.
    let s = atiim(&[
        "sensitivity",
        root()
            .join("experiments/compound-sensitivity.toml")
            .to_str()
            .unwrap(),
        "--shard",
        "3/2",
    ]);
    assert_eq!(s.code, Some(2), "{}", s.stderr);
    assert!(
        s.stderr.contains("--shard") && s.stderr.contains("3/2"),
        "{}",
        s.stderr
    );
    // A closed pipe ends the program as it ends other tools (SIGPIPE), not by a
    // panic (exit 101).
    use std::os::unix::process::ExitStatusExt;
    let c = Camp::new("pipe");
    // Both outputs go to a pipe whose reading end is already closed, so the first
    // write fails.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let status = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["validate", c.dir.to_str().unwrap()])
        .stdout(writer.try_clone().unwrap())
        .stderr(writer)
        .status()
        .unwrap();
    assert_eq!(status.signal(), Some(13), "ended by SIGPIPE: {status:?}");
    // simulate --load in kN: a warning (exit 0) naming the likely unit.
    let sim = simulate(&c, 3, &["--f", "0.1", "--d", "1.3e-3", "--load", "5.6"]);
    assert_eq!(sim.code, Some(0), "{}", sim.stderr);
    assert!(
        sim.stderr
            .contains("likely a unit slip: --load recorded in kN?"),
        "{}",
        sim.stderr
    );
    // One tire is "1 tire".
    let f = fit(&c);
    assert!(f.stderr.contains(": 1 tire in "), "{}", f.stderr);
}

#[test]
fn one_bad_map_shared_by_many_tests_is_one_message_naming_them() {
    // Twenty tests point at one map whose data rows are cut short: validate says so
    // once for the map and once for the tests that use it (issue 19), not once per
    // test, and names them.
    let c = Camp::new("shared-map");
    let mut rows = c.rows();
    let shared = rows[1][MAP].clone();
    for r in rows.iter_mut().skip(1).take(20) {
        r[MAP] = shared.clone();
    }
    c.write_rows(&rows);
    let map = c.dir.join(&shared);
    let text = std::fs::read_to_string(&map).unwrap();
    let cut: Vec<&str> = text.lines().collect();
    std::fs::write(&map, cut[..cut.len() - 5].join("\n") + "\n").unwrap();
    let r = validate(&c);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    let map_name = map.file_name().unwrap().to_str().unwrap();
    let about_map = r.stderr.lines().filter(|l| l.contains(map_name)).count();
    let about_tests = r
        .stderr
        .lines()
        .filter(|l| l.contains("use this malformed map"))
        .collect::<Vec<_>>();
    assert_eq!(about_tests.len(), 1, "{}", r.stderr);
    assert!(about_tests[0].contains("20 tests"), "{}", about_tests[0]);
    assert!(about_tests[0].contains(&rows[1][0]), "{}", about_tests[0]);
    // The map's own error and the tests' line: two lines, not forty.
    assert!(
        about_map <= 2,
        "{about_map} lines name the map:\n{}",
        r.stderr
    );
}

#[test]
fn slips_in_percent_and_a_semicolon_file_get_their_hints() {
    // slip = 8 (meant 8 %): refused with the hint that it looks like a percentage.
    let c = Camp::new("percent");
    let mut rows = c.rows();
    for r in rows.iter_mut().skip(1) {
        let s: f64 = r[SLIP].parse().unwrap();
        r[SLIP] = format!("{}", s * 100.0);
    }
    c.write_rows(&rows);
    let r = validate(&c);
    assert_eq!(r.code, Some(1));
    assert!(
        r.stderr.contains("a percentage? slip is a fraction here"),
        "{}",
        r.stderr
    );
    // A spreadsheet's ';' export: the header is one column; the hint says why.
    let c = Camp::new("semicolons");
    let text = std::fs::read_to_string(c.tests_csv()).unwrap();
    std::fs::write(c.tests_csv(), text.replace(',', ";")).unwrap();
    let r = validate(&c);
    assert_eq!(r.code, Some(1));
    assert!(
        r.stderr.contains("the header has semicolons and no commas"),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains(":1: missing column(s)"), "{}", r.stderr);
}
