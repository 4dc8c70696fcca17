//! `atiim validate` runs the checks the commands run (issue 19): for every refusal of
//! `fit` or `sensitivity` in tests/userdata.rs and tests/hostile.rs (those files hold
//! no refusal of `posterior`, `plan` or `compare`), `validate` on the same input
//! exits 1 with the same message. Left out: `sensitivity --merge` refusing its own
//! shards (a result of earlier runs, not an input validate is given) and usage errors
//! (exit 2). One table: each case builds its mutated input in a fresh folder, runs
//! the command and `validate` on it through the release binary, and every case that
//! differs is listed in one failure.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn compounds() -> String {
    root()
        .join("datasets/materials/compounds.toml")
        .display()
        .to_string()
}

/// What a run gave: exit code (None when killed), stderr.
struct Run {
    code: Option<i32>,
    err: String,
}

/// Runs the binary with `args`, killing it after `limit` (a FIFO read that blocks
/// fails the case instead of stalling the test).
fn atiim(args: &[String]) -> Run {
    let limit = Duration::from_secs(60);
    let mut child = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return Run {
                code: None,
                err: format!("still running after {limit:?}: a hang"),
            };
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let o = child.wait_with_output().unwrap();
    Run {
        code: o.status.code(),
        err: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

// ---- The user's campaign of tests/userdata.rs: rig-table3, tire B ----

/// Columns of tests.csv (0-based), as in the shipped file's header.
const LOAD: usize = 3;
const TIRE_TEMP: usize = 5;
const ICE_TEMP: usize = 6;
const SPEED: usize = 7;
const SLIP: usize = 8;
const MAP: usize = 11;

/// A copy of rig-table3 restricted to tire B in `dir`, with `experiment.toml` (a
/// one-start fit of d, f, gradz and l held) beside its tests.csv.
fn camp(dir: &Path) {
    let src = root().join("datasets/campaigns/rig-table3");
    std::fs::create_dir_all(dir.join("maps")).unwrap();
    let meta: Vec<String> = std::fs::read_to_string(src.join("campaign.toml"))
        .unwrap()
        .lines()
        .map(|l| {
            if l.starts_with("compounds = ") {
                format!("compounds = {:?}", compounds())
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(dir.join("campaign.toml"), meta.join("\n") + "\n").unwrap();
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
    std::fs::write(
        dir.join("experiment.toml"),
        format!(
            "name = \"userdata\"\ncampaign = {:?}\nout = \"out\"\n\
             [parameters.f]\nvary = false\ninit = 0.1\n\
             [parameters.gradz]\nvary = false\ninit = 0.35\n\
             [parameters.l]\nvary = false\ninit = 6.5e-6\n\
             [parameters.d]\ninit = 3e-3\n\
             [fit]\nmultistart = 1\nprofiles = false\n",
            dir.display().to_string()
        ),
    )
    .unwrap();
}

fn rows(dir: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(dir.join("tests.csv"))
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

fn write_rows(dir: &Path, rows: &[Vec<String>]) {
    let text: Vec<String> = rows.iter().map(|r| r.join(",")).collect();
    std::fs::write(dir.join("tests.csv"), text.join("\n") + "\n").unwrap();
}

/// Sets column `col` of tests.csv line `line` (1 = header) through `f`.
fn set(dir: &Path, line: usize, col: usize, f: impl Fn(&str) -> String) {
    let mut r = rows(dir);
    r[line - 1][col] = f(&r[line - 1][col]);
    write_rows(dir, &r);
}

fn scaled(by: f64) -> impl Fn(&str) -> String {
    move |v| format!("{}", v.parse::<f64>().unwrap() * by)
}

/// Rewrites the map of tests.csv line `line`: every value through `value`, and the
/// UNITS line to `units`.
fn rewrite_map(dir: &Path, line: usize, value: impl Fn(f64) -> f64, units: &str) {
    let map = dir.join(&rows(dir)[line - 1][MAP]);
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
}

fn braking_slips_positive(dir: &Path) {
    camp(dir);
    let mut r = rows(dir);
    for row in r.iter_mut().skip(1).filter(|r| r[2] == "braking") {
        row[SLIP] = row[SLIP].trim_start_matches('-').to_string();
    }
    write_rows(dir, &r);
}

/// The brush observation on a campaign that records |F_x| (braking forces
/// positive): fit refuses it while preparing the tire's problem (tests/variants.rs).
fn brush_unsigned_fx(dir: &Path) {
    camp(dir);
    let mut r = rows(dir);
    for row in r.iter_mut().skip(1).filter(|r| r[2] == "braking") {
        row[9] = row[9].trim_start_matches('-').to_string();
    }
    write_rows(dir, &r);
    let p = dir.join("experiment.toml");
    let t = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, t + "[model]\nobservation = \"brush\"\n").unwrap();
}

/// A fixed file holding the one input the experiment frees, d, free by default (an
/// input written free under [parameters] would be fitted from the file's value;
/// tests/status.rs).
fn fixed_holds_every_free_input(dir: &Path) {
    camp(dir);
    // the default brush observation frees k_t and f_rr besides d: the file holds all three
    std::fs::write(
        dir.join("held.toml"),
        "[tire.B]\nd = 3e-3\nk_t = 2.5e7\nf_rr = 1.2e-2\n",
    )
    .unwrap();
    let p = dir.join("experiment.toml");
    let t = std::fs::read_to_string(&p)
        .unwrap()
        .replacen(
            "out = \"out\"\n",
            "out = \"out\"\nfixed = \"held.toml\"\n",
            1,
        )
        .replacen("[parameters.d]\ninit = 3e-3\n", "", 1);
    std::fs::write(&p, t).unwrap();
}

/// One test (2 data) for three free inputs, no prior (tests/late_checks.rs).
fn one_test_three_inputs(dir: &Path) {
    camp(dir);
    let r = rows(dir);
    write_rows(dir, &r[..2]);
    let p = dir.join("experiment.toml");
    let t = std::fs::read_to_string(&p)
        .unwrap()
        .replacen("[parameters.f]\nvary = false\n", "[parameters.f]\n", 1)
        .replacen(
            "[parameters.gradz]\nvary = false\n",
            "[parameters.gradz]\n",
            1,
        );
    std::fs::write(&p, t).unwrap();
}

fn load_in_kn(dir: &Path) {
    camp(dir);
    set(dir, 3, LOAD, scaled(1e-3));
}

fn load_off_tolerance(dir: &Path) {
    camp(dir);
    set(dir, 3, LOAD, scaled(1.3));
}

fn maps_in_other_units(dir: &Path) {
    camp(dir);
    rewrite_map(dir, 3, |x| x / 6.894757293168, "kPa");
    rewrite_map(dir, 4, |x| x, "kgf/cm2");
}

fn kelvin_and_kmh(dir: &Path) {
    camp(dir);
    set(dir, 2, TIRE_TEMP, |_| "263.15".into());
    set(dir, 3, ICE_TEMP, |_| "263.15".into());
    set(dir, 4, SPEED, |_| "500".into());
}

/// `fixed =` a params.toml as a fit writes it when only d was identified.
fn fixed_unidentified(dir: &Path) {
    camp(dir);
    std::fs::create_dir_all(dir.join("all")).unwrap();
    std::fs::write(
        dir.join("all/params.toml"),
        "# written by atiim fit\n\n[tire.B]\nd = 2.8e-3  # m\n\
         # f = 1e-1  # 1; not identified: no data depends on it\n\
         # gradz = 3.5e-1  # K/m; not identified: no data depends on it\n\
         # l = 6.5e-6  # m; not identified: no data depends on it\n\
         not_identified = [\"f\", \"gradz\", \"l\"]\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("held.toml"),
        format!(
            "name = \"held\"\ncampaign = {:?}\nout = \"held\"\nfixed = \"all/params.toml\"\n\
             [model]\nthermal = \"plane-source\"\n\
             [fit]\nmultistart = 1\nprofiles = false\n",
            dir.display().to_string()
        ),
    )
    .unwrap();
}

// ---- The small project of tests/hostile.rs: the outdoor campaign, tire B ----

/// `exp.toml` in `dir`: a fit and a sensitivity study, with `extra` lines at the end.
fn experiment(dir: &Path, extra: &str) {
    let text = format!(
        "name = \"h\"\ncampaign = \"{}\"\ntires = [\"B\"]\nout = \"out\"\n\
         [parameters.f]\ninit = 0.3\n[parameters.d]\ninit = 1.3e-3\n\
         [fit]\nmultistart = 1\nprofiles = false\n\
         [sensitivity]\ntests = [\"B-road-v5-br100\"]\nsamples = 8\nbootstrap = 10\n\
         morris_trajectories = 2\ncurve_points = 3\nout = \"sens\"\n{extra}",
        root().join("datasets/campaigns/outdoor").display()
    );
    let text = if extra.contains("[sensitivity.inputs") {
        text
    } else {
        text + "[sensitivity.inputs.d]\nrel = [0.8, 1.2]\n"
    };
    std::fs::write(dir.join("exp.toml"), text).unwrap();
}

/// `exp.toml` with `from` replaced by `to`.
fn experiment_with(dir: &Path, from: &str, to: &str) {
    experiment(dir, "");
    let p = dir.join("exp.toml");
    let t = std::fs::read_to_string(&p).unwrap();
    assert!(t.contains(from), "{from}");
    std::fs::write(&p, t.replacen(from, to, 1)).unwrap();
}

fn huge_samples(dir: &Path) {
    experiment_with(dir, "samples = 8", "samples = 4611686018427387904");
}
fn huge_multistart(dir: &Path) {
    experiment_with(dir, "multistart = 1", "multistart = 1000000000000");
}
fn zero_bootstrap(dir: &Path) {
    experiment_with(dir, "bootstrap = 10", "bootstrap = 0");
}
fn huge_curve_points(dir: &Path) {
    experiment_with(dir, "curve_points = 3", "curve_points = 100000000000");
}
fn huge_morris(dir: &Path) {
    experiment_with(
        dir,
        "morris_trajectories = 2",
        "morris_trajectories = 100000000000",
    );
}

fn fixed_at(dir: &Path, file: &str) {
    experiment_with(
        dir,
        "out = \"out\"\n",
        &format!("out = \"out\"\nfixed = \"{file}\"\n"),
    );
}
fn fixed_dev_zero(dir: &Path) {
    fixed_at(dir, "/dev/zero");
}
fn fixed_dev_urandom(dir: &Path) {
    fixed_at(dir, "/dev/urandom");
}
fn fixed_fifo(dir: &Path) {
    let f = dir.join("fifo");
    let ok = Command::new("mkfifo").arg(&f).status().unwrap().success();
    assert!(ok, "mkfifo {}", f.display());
    fixed_at(dir, &f.display().to_string());
}

fn out_holds_fixed(dir: &Path) {
    std::fs::write(dir.join("params.toml"), "[tire.B]\nl = 6.5e-6\n").unwrap();
    experiment_with(
        dir,
        "out = \"out\"\n",
        "out = \".\"\nfixed = \"params.toml\"\n",
    );
}

fn sens_d_negative(dir: &Path) {
    experiment(dir, "[sensitivity.inputs.d]\nmin = -1e-3\nmax = 1e-3\n");
}
fn sens_nu_above_half(dir: &Path) {
    experiment(dir, "[sensitivity.inputs.nu]\nmin = 0.0\nmax = 2.0\n");
}
fn sens_mu_s_negative(dir: &Path) {
    experiment(dir, "[sensitivity.inputs.mu_s]\nmin = -1.0\nmax = 1.0\n");
}
fn sens_nu_rel(dir: &Path) {
    experiment(dir, "[sensitivity.inputs.nu]\nrel = [0.5, 1.5]\n");
}
fn fit_nu_bounds(dir: &Path) {
    experiment(dir, "[parameters.nu]\nmin = 0.1\nmax = 0.9\n");
}
fn empty_tires(dir: &Path) {
    experiment_with(dir, "tires = [\"B\"]", "tires = []");
}

/// One refusal: the input `build` makes in a fresh folder, the command (its file
/// arguments relative to that folder), and what `validate` is given (relative too;
/// "" is the folder itself, the campaign of the userdata cases).
struct Case {
    name: &'static str,
    build: fn(&Path),
    argv: &'static [&'static str],
    validate: &'static [&'static str],
}

const FIT_CAMP: &[&str] = &["fit", "experiment.toml"];
const CAMP: &[&str] = &["experiment.toml", ""];
const FIT: &[&str] = &["fit", "exp.toml"];
const SENS: &[&str] = &["sensitivity", "exp.toml"];
const EXP: &[&str] = &["exp.toml"];

#[rustfmt::skip]
const CASES: &[Case] = &[
    // tests/userdata.rs
    Case { name: "braking-slips-positive", build: braking_slips_positive, argv: FIT_CAMP, validate: CAMP },
    Case { name: "load-in-kn", build: load_in_kn, argv: FIT_CAMP, validate: CAMP },
    Case { name: "load-off-tolerance", build: load_off_tolerance, argv: FIT_CAMP, validate: CAMP },
    Case { name: "maps-in-psi-and-kgf", build: maps_in_other_units, argv: FIT_CAMP, validate: CAMP },
    Case { name: "kelvin-and-kmh", build: kelvin_and_kmh, argv: FIT_CAMP, validate: CAMP },
    Case { name: "fixed-unidentified", build: fixed_unidentified, argv: &["fit", "held.toml"], validate: &["held.toml"] },
    // this refusals made while the fit prepares a tire (tests/status.rs,
    // tests/late_checks.rs, tests/variants.rs)
    Case { name: "brush-unsigned-fx", build: brush_unsigned_fx, argv: FIT_CAMP, validate: &["experiment.toml"] },
    Case { name: "fixed-holds-every-free-input", build: fixed_holds_every_free_input, argv: FIT_CAMP, validate: &["experiment.toml"] },
    Case { name: "one-test-three-inputs", build: one_test_three_inputs, argv: FIT_CAMP, validate: &["experiment.toml"] },
    // tests/hostile.rs
    Case { name: "fit-huge-samples", build: huge_samples, argv: FIT, validate: EXP },
    Case { name: "sens-huge-samples", build: huge_samples, argv: SENS, validate: EXP },
    Case { name: "fit-huge-multistart", build: huge_multistart, argv: FIT, validate: EXP },
    Case { name: "sens-huge-multistart", build: huge_multistart, argv: SENS, validate: EXP },
    Case { name: "fit-zero-bootstrap", build: zero_bootstrap, argv: FIT, validate: EXP },
    Case { name: "sens-zero-bootstrap", build: zero_bootstrap, argv: SENS, validate: EXP },
    Case { name: "fit-huge-curve-points", build: huge_curve_points, argv: FIT, validate: EXP },
    Case { name: "sens-huge-curve-points", build: huge_curve_points, argv: SENS, validate: EXP },
    Case { name: "fit-huge-morris", build: huge_morris, argv: FIT, validate: EXP },
    Case { name: "sens-huge-morris", build: huge_morris, argv: SENS, validate: EXP },
    Case { name: "fixed-dev-zero", build: fixed_dev_zero, argv: FIT, validate: EXP },
    Case { name: "fixed-dev-urandom", build: fixed_dev_urandom, argv: FIT, validate: EXP },
    Case { name: "fixed-fifo", build: fixed_fifo, argv: FIT, validate: EXP },
    Case { name: "out-holds-fixed", build: out_holds_fixed, argv: FIT, validate: EXP },
    Case { name: "sens-d-negative", build: sens_d_negative, argv: SENS, validate: EXP },
    Case { name: "sens-nu-above-half", build: sens_nu_above_half, argv: SENS, validate: EXP },
    Case { name: "sens-mu_s-negative", build: sens_mu_s_negative, argv: SENS, validate: EXP },
    Case { name: "sens-nu-rel", build: sens_nu_rel, argv: SENS, validate: EXP },
    Case { name: "fit-nu-bounds", build: fit_nu_bounds, argv: FIT, validate: EXP },
    Case { name: "fit-empty-tires", build: empty_tires, argv: FIT, validate: EXP },
];

/// The lines of the command's message that `validate` must print: the text after
/// `atiim: error: `, line by line. validate prints each problem on its own line
/// (`error: FILE:LINE: …`) among possibly others and then a count, so the message is
/// compared as text, not as the whole output; the header of a listed refusal (`…:
/// the campaign has N error(s):`) is the command's summary of the list that follows
/// and has no counterpart in validate's list.
fn message_lines(stderr: &str) -> Option<Vec<String>> {
    let at = stderr.find("atiim: error: ")?;
    let lines = stderr[at + "atiim: error: ".len()..]
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.ends_with("error(s):"))
        .map(|l| l.strip_prefix("error: ").unwrap_or(l).to_string())
        .collect();
    Some(lines)
}

#[test]
fn validate_refuses_what_each_command_refuses_with_the_same_message() {
    let mut mismatches = Vec::new();
    for case in CASES {
        let dir =
            std::env::temp_dir().join(format!("atiim-parity-{}-{}", std::process::id(), case.name));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        (case.build)(&dir);
        let path = |a: &str| dir.join(a).display().to_string();
        let mut argv = vec![case.argv[0].to_string()];
        argv.extend(case.argv[1..].iter().map(|a| path(a)));
        let cmd = atiim(&argv);
        let Some(message) = message_lines(&cmd.err).filter(|_| cmd.code == Some(1)) else {
            mismatches.push(format!(
                "{}: `atiim {}` did not refuse (exit {:?}): {}",
                case.name,
                case.argv.join(" "),
                cmd.code,
                cmd.err
            ));
            continue;
        };
        for target in case.validate {
            let v = atiim(&["validate".to_string(), path(target)]);
            let missing: Vec<&String> = message.iter().filter(|l| !v.err.contains(*l)).collect();
            if v.code != Some(1) || !missing.is_empty() {
                mismatches.push(format!(
                    "{}: `atiim {}` refuses with\n    {}\n  but `atiim validate {target}` exits {:?}{}:\n    {}",
                    case.name,
                    case.argv.join(" "),
                    message.join("\n    "),
                    v.code,
                    if missing.is_empty() { String::new() } else { format!(", missing {missing:?}") },
                    v.err.trim_end().replace('\n', "\n    ")
                ));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(
        mismatches.is_empty(),
        "{} of {} cases differ:\n\n{}",
        mismatches.len(),
        CASES.len(),
        mismatches.join("\n\n")
    );
}
