//! Hostile and unlucky conditions (issue 11), each built as a user would meet it and
//! run through the release binary: the exit code, a message naming the file, line,
//! key or flag, no panic, no file lost, no stale result reported as current. Every
//! run is bounded by a timeout, so a hang fails the test instead of stalling CI.

mod common;
use common::copy_dir;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// What a run gave: exit code (None when killed), stdout, stderr.
struct Run {
    code: Option<i32>,
    out: String,
    err: String,
}

/// Runs the binary with `args`, killing it after `limit` (a hang fails the test).
fn atiim_within(limit: Duration, args: &[&str], env: &[(&str, &str)]) -> Run {
    let mut child = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("atiim {args:?} still running after {limit:?}: a hang");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = child.wait_with_output().unwrap();
    let run = Run {
        code: o.status.code(),
        out: String::from_utf8_lossy(&o.stdout).into_owned(),
        err: String::from_utf8_lossy(&o.stderr).into_owned(),
    };
    assert!(
        !run.err.contains("panicked") && run.code != Some(101) && run.code != Some(134),
        "atiim {args:?} crashed: {}",
        run.err
    );
    run
}

/// Starts the binary with `args` and kills it (SIGKILL) after `delay_ms`.
fn kill_after(args: &[&str], delay_ms: u64) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(delay_ms));
    let _ = child.kill();
    let _ = child.wait();
}

fn atiim(args: &[&str]) -> Run {
    atiim_within(Duration::from_secs(120), args, &[])
}

/// Asserts exit 1 and that stderr holds every one of `words`.
fn fails_naming(r: &Run, words: &[&str]) {
    assert_eq!(r.code, Some(1), "{}", r.err);
    for w in words {
        assert!(r.err.contains(w), "expected `{w}` in: {}", r.err);
    }
}

fn map() -> String {
    root()
        .join("datasets/maps/synthetic-4kN-144kPa-s010.csv")
        .display()
        .to_string()
}

fn compounds() -> String {
    root()
        .join("datasets/materials/compounds.toml")
        .display()
        .to_string()
}

/// A successful `simulate --json`: every number finite, and a null only where
/// docs/formats.md says a value is undefined (μ_visc and ΔT_wet without a wet cell,
/// μ_dry and ΔT_dry without a dry one, the brush force under the direct observation).
fn no_undocumented_null(out: &str, extra: &[&str]) {
    let v: serde_json::Value = serde_json::from_str(out).unwrap_or_else(|e| panic!("{e}: {out}"));
    let n_wet = v["n_wet_cells"].as_u64().unwrap();
    let n_dry = v["n_contact_cells"].as_u64().unwrap() - n_wet;
    for (k, x) in v.as_object().unwrap() {
        match x {
            serde_json::Value::Number(n) => {
                assert!(n.as_f64().unwrap().is_finite(), "{extra:?}: {k} = {n}")
            }
            serde_json::Value::Null => {
                let undefined = match k.as_str() {
                    "mu_visc" | "dT_wet_C" | "max_melting_index" => n_wet == 0,
                    "mu_dry" | "dT_dry_C" => n_dry == 0,
                    "brush_force_N" | "fx_brush_N" => true,
                    _ => false,
                };
                assert!(undefined, "{extra:?}: {k} is null: {out}");
            }
            _ => {}
        }
    }
}

fn simulate_args<'a>(map: &'a str, compounds: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "simulate",
        "--map",
        map,
        "--compounds",
        compounds,
        "--tire",
        "B",
        "--speed",
        "5",
        "--slip",
        "-0.1",
        "--ice-temp",
        "-1",
        "--f",
        "0.1",
        "--d",
        "1e-3",
    ];
    v.extend_from_slice(extra);
    v
}

/// A copy of the rig campaign with the compounds file where its campaign.toml
/// looks for it (`../../materials/`).
fn rig_copy(dir: &Path) -> PathBuf {
    let camp = dir.join("campaigns/camp");
    copy_dir(&root().join("datasets/campaigns/rig-table3"), &camp);
    copy_dir(&root().join("datasets/materials"), &dir.join("materials"));
    camp
}

/// A FIFO at `path` (mkfifo), which a plain read would block on forever.
fn fifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo {}", path.display());
}

// ---- 1. Panics: extreme numbers and counts ----

#[test]
fn extreme_inputs_with_out_fail_with_a_message_and_no_half_folder() {
    let dir = scratch("extreme");
    let (m, c) = (map(), compounds());
    // The map at 1e305 kPa: every value ×1e303.
    let text = std::fs::read_to_string(&m).unwrap();
    let mut huge = String::new();
    let mut data = false;
    for line in text.lines() {
        if data && !line.starts_with("Frame") && !line.trim().is_empty() {
            let cells: Vec<String> = line
                .split(',')
                .map(|x| match x.trim().parse::<f64>() {
                    Ok(v) if v > 0.0 => "1e305".to_string(),
                    _ => x.to_string(),
                })
                .collect();
            huge.push_str(&cells.join(","));
        } else {
            huge.push_str(line);
        }
        huge.push('\n');
        data |= line.starts_with("ASCII_DATA");
    }
    let huge_map = dir.join("huge.csv");
    std::fs::write(&huge_map, huge).unwrap();
    let hm = huge_map.display().to_string();
    for (k, (map, extra)) in [
        (m.as_str(), vec!["--l", "1e300"]),
        (m.as_str(), vec!["--speed", "1e50"]),
        (m.as_str(), vec!["--gradz", "1e-200"]),
        (hm.as_str(), vec![]),
    ]
    .into_iter()
    .enumerate()
    {
        let out = dir.join(format!("out{k}"));
        let o = out.display().to_string();
        let mut args = simulate_args(map, &c, &extra);
        if extra.first() == Some(&"--speed") {
            args[8] = extra[1];
            args.truncate(args.len() - 2);
        }
        args.extend(["--out", &o, "--json"]);
        let r = atiim(&args);
        // Either a clean run, or an error naming what is not finite; never a panic,
        // never a JSON null, never a folder of fields from a failed run.
        match r.code {
            Some(0) => no_undocumented_null(&r.out, &extra),
            _ => {
                // a speed beyond the domain tests.csv and predict take is refused as
                // such (issue 31: --speed 1e6 --film ode gave μ 20.7 with exit 0)
                // and a sensel beyond any tire's contact pressure at its line
                let want = if extra.first() == Some(&"--speed") {
                    "at most 100 m/s"
                } else if extra.is_empty() {
                    "beyond any tire's contact pressure"
                } else {
                    "finite"
                };
                fails_naming(&r, &[want]);
                assert!(
                    !out.exists(),
                    "{extra:?}: a failed run wrote {}",
                    out.display()
                );
            }
        }
    }
}

#[test]
fn gradz_1e_200_json_is_an_error_not_a_null() {
    let (m, c) = (map(), compounds());
    let r = atiim(&simulate_args(&m, &c, &["--gradz", "1e-200", "--json"]));
    fails_naming(&r, &["mu_total = NaN", "gradz = 1e-200"]);
    assert!(!r.out.contains("null"));
}

/// A small project: the outdoor campaign, tire B, a fit and a sensitivity study.
fn experiment(dir: &Path, extra: &str) -> PathBuf {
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
    let p = dir.join("exp.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn huge_counts_are_refused_by_key_before_allocating() {
    let dir = scratch("counts");
    for (from, to, key) in [
        (
            "samples = 8",
            "samples = 4611686018427387904",
            "sensitivity.samples",
        ),
        (
            "multistart = 1",
            "multistart = 1000000000000",
            "fit.multistart",
        ),
        ("bootstrap = 10", "bootstrap = 0", "sensitivity.bootstrap"),
        (
            "curve_points = 3",
            "curve_points = 100000000000",
            "sensitivity.curve_points",
        ),
        (
            "morris_trajectories = 2",
            "morris_trajectories = 100000000000",
            "sensitivity.morris_trajectories",
        ),
    ] {
        let e = experiment(&dir, "");
        let t = std::fs::read_to_string(&e).unwrap().replace(from, to);
        std::fs::write(&e, t).unwrap();
        let es = e.display().to_string();
        for cmd in ["fit", "sensitivity"] {
            let r = atiim(&[cmd, &es]);
            fails_naming(&r, &["exp.toml", key, "must be between"]);
        }
    }
}

// ---- 2. Non-regular files and unbounded reads ----

#[test]
fn devices_and_fifos_as_inputs_are_refused_by_path_without_blocking() {
    let dir = scratch("devices");
    let f = dir.join("fifo");
    fifo(&f);
    let fs = f.display().to_string();
    let (m, c) = (map(), compounds());
    for bad in ["/dev/zero", "/dev/urandom", fs.as_str()] {
        for (flag, args) in [
            ("--map", simulate_args(bad, &c, &[])),
            ("--compounds", simulate_args(&m, bad, &[])),
            ("--params", {
                let mut a = simulate_args(&m, &c, &[]);
                a.extend(["--params", bad]);
                a
            }),
        ] {
            let r = atiim_within(Duration::from_secs(30), &args, &[]);
            fails_naming(&r, &[bad, "regular file"]);
            let _ = flag;
        }
        // As the experiment, its `fixed` file, and a campaign's files.
        let r = atiim_within(Duration::from_secs(30), &["validate", bad], &[]);
        assert_ne!(r.code, Some(0), "{}", r.err);
        let e = experiment(&dir, "");
        let t = std::fs::read_to_string(&e).unwrap().replace(
            "out = \"out\"\n",
            &format!("out = \"out\"\nfixed = \"{bad}\"\n"),
        );
        std::fs::write(&e, t).unwrap();
        let r = atiim_within(
            Duration::from_secs(30),
            &["fit", &e.display().to_string()],
            &[],
        );
        fails_naming(&r, &[bad, "regular file"]);
    }
    let camp = rig_copy(&dir);
    for name in ["tests.csv", "campaign.toml"] {
        let p = camp.join(name);
        let keep = std::fs::read(&p).unwrap();
        std::fs::remove_file(&p).unwrap();
        fifo(&p);
        let r = atiim_within(
            Duration::from_secs(30),
            &["validate", &camp.display().to_string()],
            &[],
        );
        fails_naming(&r, &[name, "regular file"]);
        std::fs::remove_file(&p).unwrap();
        std::fs::write(&p, keep).unwrap();
    }
}

#[test]
fn the_input_size_cap_names_the_file_and_the_variable() {
    let (m, c) = (map(), compounds());
    let r = atiim_within(
        Duration::from_secs(30),
        &simulate_args(&m, &c, &[]),
        &[("ATIIM_MAX_INPUT_BYTES", "1000")],
    );
    fails_naming(
        &r,
        &[
            "larger than the input size limit of 1000 bytes",
            "ATIIM_MAX_INPUT_BYTES",
        ],
    );
    let r = atiim_within(
        Duration::from_secs(30),
        &simulate_args(&m, &c, &[]),
        &[("ATIIM_MAX_INPUT_BYTES", "lots")],
    );
    fails_naming(&r, &["ATIIM_MAX_INPUT_BYTES"]);
}

// ---- 3. Data loss ----

fn design(dir: &Path, seed: u64, out: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join("datasets/designs/rig-table3.toml"))
        .unwrap()
        .replace(
            "compounds = \"../materials/compounds.toml\"",
            &format!("compounds = \"{}\"", compounds()),
        );
    let text = text
        .lines()
        .map(|l| {
            if l.starts_with("out =") {
                format!("out = \"{out}\"")
            } else if l.starts_with("seed =") {
                format!("seed = {seed}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let p = dir.join(format!("design-{seed}.toml"));
    std::fs::write(&p, text + "\n").unwrap();
    p
}

#[test]
fn synth_never_empties_a_folder_it_did_not_write() {
    let dir = scratch("synth-owner");
    // A measured campaign: maps and tables synth did not write.
    let camp = dir.join("camp");
    copy_dir(&root().join("datasets/campaigns/rig-table3"), &camp);
    std::fs::remove_file(camp.join("synth-manifest.txt")).unwrap();
    std::fs::write(camp.join("maps/measured-1.csv"), "my measurement").unwrap();
    let before = std::fs::read(camp.join("tests.csv")).unwrap();
    let d = design(&dir, 3, "camp");
    let r = atiim(&["synth", &d.display().to_string()]);
    fails_naming(&r, &["camp", "did not write", "--force"]);
    assert_eq!(std::fs::read(camp.join("tests.csv")).unwrap(), before);
    assert!(camp.join("maps/measured-1.csv").exists());
    // --force still never replaces a file synth did not write.
    let r = atiim(&["synth", "--force", &d.display().to_string()]);
    fails_naming(&r, &["was not written by `atiim synth`"]);
    assert_eq!(std::fs::read(camp.join("tests.csv")).unwrap(), before);
    // A folder synth wrote, with one measured map added: refused, then with
    // --force rewritten while the measured map stays.
    let own = dir.join("own");
    let d = design(&dir, 4, "own");
    assert_eq!(atiim(&["synth", &d.display().to_string()]).code, Some(0));
    std::fs::write(own.join("maps/measured-1.csv"), "my measurement").unwrap();
    fails_naming(
        &atiim(&["synth", &d.display().to_string()]),
        &["maps/measured-1.csv"],
    );
    let r = atiim(&["synth", "--force", &d.display().to_string()]);
    assert_eq!(r.code, Some(0), "{}", r.err);
    assert_eq!(
        std::fs::read_to_string(own.join("maps/measured-1.csv")).unwrap(),
        "my measurement"
    );
    // And a folder holding only what synth wrote is its own to rewrite.
    std::fs::remove_file(own.join("maps/measured-1.csv")).unwrap();
    assert_eq!(atiim(&["synth", &d.display().to_string()]).code, Some(0));
}

#[test]
fn synth_killed_midway_leaves_the_old_campaign_or_the_new_never_a_mix() {
    let dir = scratch("synth-kill");
    let camp = dir.join("camp");
    let old = design(&dir, 5, "camp");
    assert_eq!(atiim(&["synth", &old.display().to_string()]).code, Some(0));
    let old_tests = std::fs::read(camp.join("tests.csv")).unwrap();
    // The design edited (another seed), then synth killed at several moments.
    let new = design(&dir, 6, "camp");
    for delay_ms in [50u64, 150, 400, 800] {
        kill_after(&["synth", &new.display().to_string()], delay_ms);
        // Whatever the moment, the folder is one whole campaign that validates, and
        // its maps are exactly the ones its manifest lists.
        let r = atiim(&["validate", &camp.display().to_string()]);
        assert_eq!(r.code, Some(0), "killed after {delay_ms} ms: {}", r.err);
        let manifest = std::fs::read_to_string(camp.join("synth-manifest.txt")).unwrap();
        let listed: Vec<&str> = manifest
            .lines()
            .filter(|l| l.starts_with("maps/"))
            .collect();
        let on_disk = std::fs::read_dir(camp.join("maps")).unwrap().count();
        assert_eq!(listed.len(), on_disk, "killed after {delay_ms} ms");
        let tests = std::fs::read(camp.join("tests.csv")).unwrap();
        if tests != old_tests {
            // The new campaign, whole: a rerun writes the same bytes.
            assert_eq!(atiim(&["synth", &new.display().to_string()]).code, Some(0));
            assert_eq!(std::fs::read(camp.join("tests.csv")).unwrap(), tests);
            assert_eq!(atiim(&["synth", &old.display().to_string()]).code, Some(0));
        }
    }
}

#[test]
fn a_fit_refuses_an_out_that_holds_its_own_fixed_file() {
    let dir = scratch("fit-out");
    let fixed = dir.join("params.toml");
    std::fs::write(&fixed, "[tire.B]\nl = 6.5e-6\n").unwrap();
    let e = experiment(&dir, "");
    let t = std::fs::read_to_string(&e)
        .unwrap()
        .replace("out = \"out\"\n", "out = \".\"\nfixed = \"params.toml\"\n");
    std::fs::write(&e, t).unwrap();
    let r = atiim(&["fit", &e.display().to_string()]);
    fails_naming(&r, &["exp.toml", "holds this fit's input", "params.toml"]);
    assert_eq!(
        std::fs::read_to_string(&fixed).unwrap(),
        "[tire.B]\nl = 6.5e-6\n",
        "the fixed file is untouched"
    );
}

// ---- 4 and 8. report: stale results, shared out, broken experiments ----

fn project(name: &str) -> PathBuf {
    let t = scratch(name);
    std::fs::create_dir_all(t.join("experiments")).unwrap();
    let fit = |name: &str, out: &str| {
        format!(
            "name = \"{name}\"\ncampaign = \"{}\"\ntires = [\"B\"]\nout = \"../reports/{out}\"\n[fit]\nmultistart = 1\nprofiles = false\nmax_iterations = 5\n",
            root().join("datasets/campaigns/rig-table3").display()
        )
    };
    std::fs::write(t.join("experiments/a.toml"), fit("a", "a")).unwrap();
    std::fs::write(t.join("experiments/b.toml"), fit("b", "b")).unwrap();
    t
}

fn status(out: &str, experiment: &str) -> String {
    out.lines()
        .find(|l| l.split_whitespace().next() == Some(experiment))
        .map(|l| l.split_whitespace().skip(2).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| panic!("no line for {experiment} in:\n{out}"))
}

#[test]
fn a_failed_rebuild_is_rebuilt_next_time_and_a_deleted_file_is_noticed() {
    let t = project("stale");
    let root_s = t.display().to_string();
    let r = atiim(&["report", "--root", &root_s]);
    assert_eq!(r.code, Some(0), "{}", r.err);
    let a = t.join("reports/a");
    // The inputs change and the rebuild fails after fit.json was replaced (its
    // report.md cannot be written: a folder stands in its place).
    let exp = t.join("experiments/a.toml");
    let original = std::fs::read_to_string(&exp).unwrap();
    std::fs::write(
        &exp,
        original.replace("max_iterations = 5", "max_iterations = 6"),
    )
    .unwrap();
    std::fs::remove_file(a.join("report.md")).unwrap();
    std::fs::create_dir_all(a.join("report.md/blocker")).unwrap();
    let r = atiim(&["report", "--root", &root_s]);
    assert_eq!(r.code, Some(1), "{}", r.err);
    assert!(
        r.err.contains("changed: ") && r.err.contains("a.toml"),
        "{}",
        r.err
    );
    assert_eq!(
        status(&r.out, "b"),
        "up to date",
        "the other experiment went on"
    );
    // The inputs reverted: the folder's contents came from the other inputs, so the
    // report is rebuilt, not called up to date.
    std::fs::write(&exp, original).unwrap();
    std::fs::remove_dir_all(a.join("report.md")).unwrap();
    let r = atiim(&["report", "--root", &root_s]);
    assert_eq!(r.code, Some(0), "{}", r.err);
    assert_eq!(status(&r.out, "a"), "rebuilt", "{}", r.out);
    assert!(a.join("report.md").is_file());
    // A no-op run leaves the index alone.
    let index = t.join("reports/index.html");
    let stamp = std::fs::metadata(&index).unwrap().modified().unwrap();
    let r = atiim(&["report", "--root", &root_s]);
    assert_eq!(status(&r.out, "a"), "up to date");
    assert_eq!(
        std::fs::metadata(&index).unwrap().modified().unwrap(),
        stamp
    );
    // A deleted report file is noticed and named.
    std::fs::remove_file(a.join("report.md")).unwrap();
    let r = atiim(&["report", "--root", &root_s]);
    assert_eq!(status(&r.out, "a"), "rebuilt", "{}", r.err);
    assert!(r.err.contains("report.md is gone"), "{}", r.err);
}

#[test]
fn two_experiments_sharing_an_out_are_refused_and_a_broken_one_stops_no_other() {
    let t = project("shared");
    let text = std::fs::read_to_string(t.join("experiments/b.toml")).unwrap();
    std::fs::write(
        t.join("experiments/c.toml"),
        text.replace("name = \"b\"", "name = \"c\""),
    )
    .unwrap();
    // A FIFO and a broken file among the experiments.
    fifo(&t.join("experiments/zz-fifo.toml"));
    std::fs::write(t.join("experiments/broken.toml"), "name = \n").unwrap();
    let r = atiim_within(
        Duration::from_secs(120),
        &["report", "--root", &t.display().to_string()],
        &[],
    );
    assert_eq!(r.code, Some(1), "{}", r.err);
    assert_eq!(status(&r.out, "a"), "rebuilt", "{}", r.out);
    for e in ["b", "c"] {
        assert_eq!(status(&r.out, e), "failed", "{}", r.out);
    }
    assert!(
        r.err.contains("is also the folder of c (fit")
            && r.err.contains("is also the folder of b (fit"),
        "{}",
        r.err
    );
    assert!(r.err.contains("broken.toml:1"), "{}", r.err);
    assert!(
        r.err.contains("zz-fifo.toml") && r.err.contains("regular file"),
        "{}",
        r.err
    );
    assert!(!t.join("reports/b/fit.json").exists(), "neither was built");
    // validate says so too, naming the other experiment, before any report is built.
    let v = atiim(&[
        "validate",
        &t.join("experiments/b.toml").display().to_string(),
    ]);
    assert_eq!(v.code, Some(1), "{}", v.err);
    assert!(
        v.err.contains("is also the folder of c (fit") && v.err.contains("c.toml"),
        "{}",
        v.err
    );
    let v = atiim(&[
        "validate",
        &t.join("experiments/a.toml").display().to_string(),
    ]);
    assert_eq!(v.code, Some(0), "a has its own out: {}", v.err);
}

// ---- 5. Shard merge ----

#[test]
fn a_merge_refuses_bad_shards_and_shards_of_another_design() {
    let dir = scratch("shards");
    let e = experiment(&dir, "");
    let es = e.display().to_string();
    for i in 1..=2 {
        let r = atiim(&["sensitivity", &es, "--shard", &format!("{i}/2")]);
        assert_eq!(r.code, Some(0), "{}", r.err);
    }
    assert_eq!(atiim(&["sensitivity", &es, "--merge"]).code, Some(0));
    let shard = dir.join("sens/shards/B-2-of-2.csv");
    let good = std::fs::read_to_string(&shard).unwrap();
    let lines: Vec<String> = good.lines().map(String::from).collect();
    let edit = |f: &dyn Fn(&mut Vec<String>)| {
        let mut l = lines.clone();
        f(&mut l);
        l.join("\n") + "\n"
    };
    let third = |l: &mut Vec<String>, v: &str| {
        let mut cells: Vec<String> = l[2].split(',').map(String::from).collect();
        cells[1] = v.to_string();
        l[2] = cells.join(",");
    };
    let cases: Vec<(String, &str)> = vec![
        (edit(&|l| third(l, "abc")), "B-2-of-2.csv:3"),
        (edit(&|l| third(l, "")), "B-2-of-2.csv:3"),
        (good[..good.len() - 40].to_string(), "truncated"),
        (
            edit(&|l| {
                let cols: Vec<&str> = l[1].split(',').collect();
                let mut r = cols.clone();
                r.swap(1, 2);
                l[1] = r.join(",");
            }),
            "B-2-of-2.csv:2",
        ),
    ];
    for (text, words) in cases {
        std::fs::write(&shard, text).unwrap();
        let r = atiim(&["sensitivity", &es, "--merge"]);
        fails_naming(&r, &[words]);
    }
    std::fs::write(&shard, &good).unwrap();
    // The design changes (seed, then a range): the old shards are refused.
    for (from, to) in [
        ("samples = 8", "samples = 8\nseed = 2"),
        ("rel = [0.8, 1.2]", "rel = [0.7, 1.2]"),
    ] {
        let t = std::fs::read_to_string(&e).unwrap();
        std::fs::write(&e, t.replacen(from, to, 1)).unwrap();
        let r = atiim(&["sensitivity", &es, "--merge"]);
        fails_naming(&r, &["B-1-of-2.csv:1", "another design"]);
    }
}

// ---- 7. Physical domains ----

#[test]
fn ranges_outside_a_physical_domain_are_refused_with_their_key_and_line() {
    let dir = scratch("domains");
    for (input, range, words) in [
        ("d", "min = -1e-3\nmax = 1e-3", "d > 0"),
        ("nu", "min = 0.0\nmax = 2.0", "nu in [0, 0.5]"),
        ("mu_s", "min = -1.0\nmax = 1.0", "mu_s ≥ 0"),
    ] {
        let e = experiment(&dir, &format!("[sensitivity.inputs.{input}]\n{range}\n"));
        let r = atiim(&["sensitivity", &e.display().to_string()]);
        fails_naming(
            &r,
            &["exp.toml:", &format!("sensitivity.inputs.{input}"), words],
        );
        assert!(!dir.join("sens/sobol.csv").exists());
    }
    // Relative ranges leaving the domain, and fit bounds too.
    let e = experiment(&dir, "[sensitivity.inputs.nu]\nrel = [0.5, 1.5]\n");
    fails_naming(
        &atiim(&["sensitivity", &e.display().to_string()]),
        &["sensitivity.inputs.nu", "physical domain"],
    );
    // A compound's ν is held to the same domain.
    let c = dir.join("compounds.toml");
    let text = std::fs::read_to_string(compounds()).unwrap();
    std::fs::write(&c, text.replacen("nu = 0.5", "nu = 0.7", 1)).unwrap();
    fails_naming(
        &atiim(&["validate", &c.display().to_string()]),
        &["compounds.toml:", "tire.B.nu = 0.7: must be in [0, 0.5]"],
    );
    let e = experiment(&dir, "[parameters.nu]\nmin = 0.1\nmax = 0.9\n");
    fails_naming(
        &atiim(&["fit", &e.display().to_string()]),
        &["exp.toml:", "parameters.nu", "nu in [0, 0.5]"],
    );
}

// ---- Other ----

#[test]
fn a_million_row_map_runs_in_bounded_time() {
    let dir = scratch("tall");
    let text =
        std::fs::read_to_string(root().join("tests/fixtures/tekscan-export-sample.csv")).unwrap();
    let head = text.split("Frame 1").next().unwrap();
    let n = 1_000_000;
    let mut s = head
        .replace("ROWS 10", &format!("ROWS {n}"))
        .replace("COLS 12", "COLS 1")
        .replace("END_FRAME 2", "END_FRAME 1")
        .replace("ROW_SPACING 0.840000 cm", "ROW_SPACING 0.000100 cm");
    s.push_str("Frame 1\n");
    for i in 0..n {
        s.push_str(&format!(
            "{:.3}\n",
            100.0 + 50.0 * ((i as f64) * 1e-3).sin().abs()
        ));
    }
    let p = dir.join("tall.csv");
    std::fs::write(&p, s).unwrap();
    let (ps, c) = (p.display().to_string(), compounds());
    // Measured 0.9 s on a 2-core machine (was 564 s); the limit only guards a hang.
    let r = atiim_within(
        Duration::from_secs(90),
        &simulate_args(&ps, &c, &["--json"]),
        &[],
    );
    assert_eq!(r.code, Some(0), "{}", r.err);
    let v: serde_json::Value = serde_json::from_str(&r.out).unwrap();
    assert_eq!(v["n_contact_cells"], n);
}

#[test]
fn a_compounds_file_with_many_tires_validates_in_linear_time() {
    let dir = scratch("many-tires");
    let one = "[tire.T{i}]\nnu = 0.5\n[[tire.T{i}.props]]\ntemp_C = -10.0\ndensity_kg_m3 = 1100.0\nconductivity_W_mK = 0.25\nspecific_heat_J_kgK = 1900.0\nyoungs_modulus_Pa = 8e6\n";
    let n = 100_000;
    let text: String = (0..n).map(|i| one.replace("{i}", &i.to_string())).collect();
    let p = dir.join("compounds.toml");
    std::fs::write(&p, text).unwrap();
    // Was 488 s for 10⁵ tires (a line lookup scanning from the start per table).
    let r = atiim_within(
        Duration::from_secs(120),
        &["validate", &p.display().to_string()],
        &[],
    );
    assert_eq!(r.code, Some(0), "{}", r.err);
}

#[test]
fn a_header_of_a_million_commas_is_one_message() {
    let dir = scratch("commas");
    let camp = rig_copy(&dir);
    let tests = camp.join("tests.csv");
    let text = std::fs::read_to_string(&tests).unwrap();
    let (head, rest) = text.split_once('\n').unwrap();
    std::fs::write(&tests, format!("{head}{}\n{rest}", ",".repeat(1_000_000))).unwrap();
    let r = atiim(&["validate", &camp.display().to_string()]);
    assert_eq!(r.code, Some(1), "{}", r.err.len());
    assert!(
        r.err.lines().count() < 50,
        "{} lines",
        r.err.lines().count()
    );
    assert!(
        r.err
            .contains("tests.csv:1: column(s) appearing more than once"),
        "{}",
        &r.err[..r.err.len().min(2000)]
    );
}

#[test]
fn negative_numbers_follow_every_numeric_flag_and_ranges_name_the_flag() {
    let (m, c) = (map(), compounds());
    let mut args = simulate_args(&m, &c, &[]);
    args[10] = "-1e-3";
    args[12] = "-1e-9";
    let r = atiim(&args);
    assert_eq!(r.code, Some(0), "{}", r.err);
    let mut args = simulate_args(&m, &c, &[]);
    args[8] = "-5";
    fails_naming(&atiim(&args), &["--speed -5"]);
    fails_naming(
        &atiim(&simulate_args(&m, &c, &["--l", "-1e-6"])),
        &["--l -0.000001", "l > 0"],
    );
}

#[test]
fn names_become_quoted_keys_or_are_refused() {
    let dir = scratch("names");
    let text = std::fs::read_to_string(compounds()).unwrap();
    let spaced = dir.join("spaced.toml");
    std::fs::write(
        &spaced,
        text.replace("[tire.B", "[tire.\"x/../../../../escaped\""),
    )
    .unwrap();
    let r = atiim(&["validate", &spaced.display().to_string()]);
    fails_naming(&r, &["spaced.toml", "escaped", "file name"]);
    // A design label that would move a synthetic map out of its folder.
    let d = design(&dir, 9, "camp");
    let t = std::fs::read_to_string(&d).unwrap();
    let label = t
        .lines()
        .find(|l| l.starts_with("label"))
        .expect("a condition label")
        .to_string();
    std::fs::write(&d, t.replacen(&label, "label = \"../../x\"", 1)).unwrap();
    fails_naming(
        &atiim(&["synth", &d.display().to_string()]),
        &["design-9.toml", "condition ../../x", "file name"],
    );
    assert!(!dir.join("camp").exists(), "nothing written");
    // A tire with a space writes a params.toml that reads back.
    let sets = std::collections::BTreeMap::from([(
        "Nokian R3".to_string(),
        std::collections::BTreeMap::from([(atiim::model::inputs::Param::D, 1.3e-3)]),
    )]);
    let p = dir.join("params.toml");
    std::fs::write(&p, atiim::io::params::to_text(&sets, "test")).unwrap();
    assert_eq!(atiim::io::params::read(&p).unwrap(), sets);
}

#[test]
fn a_bom_crlf_and_a_non_utf8_byte() {
    let dir = scratch("bom");
    let camp = rig_copy(&dir);
    let tests = camp.join("tests.csv");
    let text = std::fs::read_to_string(&tests).unwrap();
    std::fs::write(&tests, format!("\u{feff}{}", text.replace('\n', "\r\n"))).unwrap();
    let r = atiim(&["validate", &camp.display().to_string()]);
    assert_eq!(r.code, Some(0), "{}", r.err);
    // A map with a BOM runs; one with a non-UTF-8 byte on line 3 says so.
    let m = std::fs::read(map()).unwrap();
    let bom = dir.join("bom.csv");
    std::fs::write(&bom, [b"\xef\xbb\xbf".as_slice(), &m].concat()).unwrap();
    let (bs, c) = (bom.display().to_string(), compounds());
    assert_eq!(atiim(&simulate_args(&bs, &c, &[])).code, Some(0));
    let mut bad = m.clone();
    let third = bad
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == b'\n')
        .nth(1)
        .unwrap()
        .0
        + 2;
    bad[third] = 0xff;
    let badp = dir.join("bad.csv");
    std::fs::write(&badp, bad).unwrap();
    let bs = badp.display().to_string();
    fails_naming(
        &atiim(&simulate_args(&bs, &c, &[])),
        &["bad.csv:3:", "not UTF-8"],
    );
}

#[test]
fn empty_tire_lists_and_duplicate_frames_are_refused() {
    let dir = scratch("empty");
    let e = experiment(&dir, "");
    let t = std::fs::read_to_string(&e)
        .unwrap()
        .replace("tires = [\"B\"]", "tires = []");
    std::fs::write(&e, t).unwrap();
    fails_naming(
        &atiim(&["fit", &e.display().to_string()]),
        &["exp.toml", "tires = []"],
    );
    let text =
        std::fs::read_to_string(root().join("tests/fixtures/tekscan-export-sample.csv")).unwrap();
    let dup = dir.join("dup.csv");
    std::fs::write(&dup, text.replace("Frame 2", "Frame 1")).unwrap();
    let (ds, c) = (dup.display().to_string(), compounds());
    fails_naming(
        &atiim(&simulate_args(&ds, &c, &["--frame", "1"])),
        &["dup.csv", "`Frame 1` appears more than once"],
    );
}

#[test]
fn tests_on_one_map_share_one_contact_patch() {
    // 10⁶ tests on one map ran out of memory at ≈22 KB per test, one patch each.
    let dir = scratch("shared-map");
    let camp = rig_copy(&dir);
    let text = std::fs::read_to_string(camp.join("tests.csv")).unwrap();
    let header = text.lines().next().unwrap();
    let row = text.lines().find(|l| l.starts_with("B-")).unwrap();
    let rows: String = (0..50)
        .map(|i| format!("{}\n", row.replacen("B-", &format!("B{i}-"), 1)))
        .collect();
    std::fs::write(camp.join("tests.csv"), format!("{header}\n{rows}")).unwrap();
    let e = dir.join("exp.toml");
    std::fs::write(
        &e,
        "name = \"m\"\ncampaign = \"campaigns/camp\"\ntires = [\"B\"]\nout = \"out\"\n",
    )
    .unwrap();
    let exp = atiim::calibrate::experiment::read(&e).unwrap();
    let c = atiim::calibrate::fit::load_campaigns(&exp).unwrap();
    let p = atiim::calibrate::fit::build_problem(&exp, &c, "B", None, &exp.film)
        .unwrap()
        .problem;
    assert_eq!(p.tests.len(), 50);
    assert!(p
        .tests
        .iter()
        .all(|t| std::sync::Arc::ptr_eq(&t.patch, &p.tests[0].patch)));
}

#[test]
fn report_killed_at_any_moment_is_never_taken_for_current() {
    let t = project("kill-report");
    let root_s = t.display().to_string();
    assert_eq!(atiim(&["report", "--root", &root_s]).code, Some(0));
    let fit_json = t.join("reports/a/fit.json");
    let exp = t.join("experiments/a.toml");
    let original = std::fs::read_to_string(&exp).unwrap();
    for delay_ms in [30u64, 120, 300, 700, 1500] {
        let built = std::fs::read(&fit_json).unwrap();
        // Other inputs, a rebuild killed after `delay_ms`, the inputs reverted.
        std::fs::write(
            &exp,
            original.replace("max_iterations = 5", "max_iterations = 7"),
        )
        .unwrap();
        kill_after(&["report", "--root", &root_s], delay_ms);
        std::fs::write(&exp, &original).unwrap();
        let r = atiim(&["report", "--root", &root_s]);
        assert_eq!(r.code, Some(0), "{}", r.err);
        // "up to date" only where the folder still holds what those inputs made.
        if status(&r.out, "a") == "up to date" {
            assert_eq!(
                std::fs::read(&fit_json).unwrap(),
                built,
                "killed after {delay_ms} ms: called up to date over another run's fit.json"
            );
        } else {
            assert_eq!(status(&r.out, "a"), "rebuilt", "{}", r.out);
        }
        assert!(t.join("reports/a/report.md").is_file());
    }
}
