//! One writer per output folder (issue 31, class 1): every command that writes a
//! folder takes its lock (`atiim::io::lock`) before its first look at the folder, and
//! a second writer is refused at once, naming the first, with exit 1 and nothing
//! written.
//!
//! The first writer here is this test process holding the folder's lock (an
//! advisory flock, which a child process's own open of the lock file conflicts
//! with): deterministic, where two racing commands would need luck to overlap. The
//! release binary is the second writer, run as a user runs it.

mod common;
use atiim::io::lock::FolderLock;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("writers", name)
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// `args` (with `{out}` standing for the folder) refused while the test holds the
/// lock of `out`: exit 1, the holder named, `out` not created; and the same command
/// is not refused for the lock once the holder lets go (it may fail later for its
/// own reasons: only the lock's refusal is checked for).
fn refused_while_held(out: &Path, args: &[String], findings: &mut Vec<String>) {
    let holder = format!("the test writer {}", out.display());
    let lock = FolderLock::acquire(out, &holder).unwrap();
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, _, err) = common::atiim_cli(&argv);
    let what = args.join(" ");
    if code != 1 {
        findings.push(format!(
            "{what}: exit {code} while another writer held {}",
            out.display()
        ));
    }
    if !err.contains("another writer is writing this folder now") || !err.contains(&holder) {
        findings.push(format!(
            "{what}: the refusal does not name the holder:\n{err}"
        ));
    }
    if err.contains("panicked") {
        findings.push(format!("{what}: panicked:\n{err}"));
    }
    if out.exists() {
        findings.push(format!("{what}: wrote {} while it was held", out.display()));
    }
    drop(lock);
}

#[test]
fn every_command_that_writes_a_folder_refuses_a_second_writer() {
    let dir = scratch("second");
    let r = |p: &str| s(&root().join(p));
    let out = |name: &str| dir.join(name);
    let small = r("python/tests/data/outdoor-b-small.toml");
    // a synthesis design writing into the scratch folder
    let design = std::fs::read_to_string(root().join("datasets/designs/outdoor.toml"))
        .unwrap()
        .replace("out = \"../campaigns/outdoor\"", "out = \"synth\"")
        .replace(
            "compounds = \"../materials/compounds.toml\"",
            &format!("compounds = {:?}", r("datasets/materials/compounds.toml")),
        );
    assert!(design.contains("out = \"synth\""), "the design's out moved");
    std::fs::write(dir.join("design.toml"), design).unwrap();
    let project = dir.join("project");
    std::fs::create_dir_all(project.join("experiments")).unwrap();
    let cases: Vec<(PathBuf, Vec<String>)> = vec![
        (
            out("fit"),
            vec!["fit".into(), small.clone(), "--out".into(), s(&out("fit"))],
        ),
        (
            out("posterior"),
            vec![
                "posterior".into(),
                small.clone(),
                "--out".into(),
                s(&out("posterior")),
            ],
        ),
        (
            out("sensitivity"),
            vec![
                "sensitivity".into(),
                small.clone(),
                "--out".into(),
                s(&out("sensitivity")),
            ],
        ),
        (
            out("plan"),
            vec![
                "plan".into(),
                r("experiments/rig-table3.toml"),
                "--out".into(),
                s(&out("plan")),
            ],
        ),
        (
            out("predict"),
            vec![
                "predict".into(),
                small.clone(),
                "--out".into(),
                s(&out("predict")),
            ],
        ),
        (
            out("compare"),
            vec![
                "compare".into(),
                small.clone(),
                r("experiments/outdoor.toml"),
                "--out".into(),
                s(&out("compare")),
            ],
        ),
        (
            out("campaign"),
            vec![
                "import".into(),
                r("datasets/raw/rig-table3/recipe.toml"),
                "--out".into(),
                s(&out("campaign")),
            ],
        ),
        (
            dir.join("synth"),
            vec!["synth".into(), s(&dir.join("design.toml"))],
        ),
        (
            out("table2"),
            vec![
                "paper-table2".into(),
                "--table".into(),
                r("datasets/paper/table2_braking.csv"),
                "--compounds".into(),
                r("datasets/materials/compounds.toml"),
                "--out".into(),
                s(&out("table2")),
            ],
        ),
        (
            out("fields"),
            vec![
                "simulate".into(),
                "--map".into(),
                r("datasets/campaigns/outdoor/maps/B-road-cold-v10-br050.csv"),
                "--compounds".into(),
                r("datasets/materials/compounds.toml"),
                "--tire".into(),
                "B".into(),
                "--speed".into(),
                "1".into(),
                "--slip".into(),
                "-0.05".into(),
                "--ice-temp".into(),
                "-5".into(),
                "--out".into(),
                s(&out("fields")),
            ],
        ),
        (
            project.join("reports"),
            vec!["report".into(), "--root".into(), s(&project)],
        ),
    ];
    let mut findings = Vec::new();
    for (folder, args) in &cases {
        refused_while_held(folder, args, &mut findings);
    }
    assert!(findings.is_empty(), "{}", findings.join("\n\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_imports_into_one_folder_at_once_leave_one_whole_campaign() {
    // The race the hostile pass found (7 of 8 tries ended with both writing one
    // staging folder): two imports into one folder, started together. Now one is
    // refused (or runs after the other has finished), and the campaign is one
    // recipe's whole: its tests.csv lists exactly the maps its folder holds.
    let dir = scratch("race");
    // the shipped recipe, read in place (its maps and records are relative to it)
    let recipe = root().join("datasets/raw/rig-table3/recipe.toml");
    let out = dir.join("campaign");
    let spawn = |recipe: &Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
            .args(["import", &s(recipe), "--out", &s(&out)])
            .env("ATIIM_PROGRESS", "plain")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut findings = Vec::new();
    for round in 0..2 {
        let _ = std::fs::remove_dir_all(&out);
        let a = spawn(&recipe);
        let b = spawn(&recipe);
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        let codes = (a.status.code(), b.status.code());
        let errs = [
            String::from_utf8_lossy(&a.stderr).into_owned(),
            String::from_utf8_lossy(&b.stderr).into_owned(),
        ];
        // each either imported or was refused for the other writer
        for (code, err) in [(codes.0, &errs[0]), (codes.1, &errs[1])] {
            let refused = err.contains("another writer is writing this folder now");
            if !(code == Some(0) || (code == Some(1) && refused)) {
                findings.push(format!("round {round}: exit {code:?}:\n{err}"));
            }
        }
        if codes.0 != Some(0) && codes.1 != Some(0) {
            findings.push(format!("round {round}: neither import finished: {errs:?}"));
        }
        // the campaign is whole: every map tests.csv names is there, and no other
        let tests = std::fs::read_to_string(out.join("tests.csv")).unwrap_or_default();
        let named = tests.lines().skip(1).count();
        let maps = std::fs::read_dir(out.join("maps")).map_or(0, |d| d.count());
        if named == 0 || named != maps {
            findings.push(format!(
                "round {round}: tests.csv names {named} runs, maps/ holds {maps} files"
            ));
        }
        // no staging folder left behind
        let left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains("import-new"))
            .collect();
        if !left.is_empty() {
            findings.push(format!("round {round}: left {left:?}"));
        }
    }
    assert!(findings.is_empty(), "{}", findings.join("\n\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn paper_table2_refuses_a_second_row_of_one_tire_and_flags_a_slip_at_the_grid_end() {
    // two contradicting rows for B were fitted as data (n_data 20) and ordered
    // "B < C < G > B" (issue 31): one row per tire, the second named by its line
    let dir = scratch("table2");
    let table = std::fs::read_to_string(root().join("datasets/paper/table2_braking.csv")).unwrap();
    let b_row = table
        .lines()
        .find(|l| l.starts_with("B,"))
        .unwrap()
        .to_string();
    let twice = format!(
        "{}\n{}\n",
        table.trim_end(),
        b_row.replacen(",0.21,", ",0.31,", 1)
    );
    let bad = dir.join("table2.csv");
    std::fs::write(&bad, &twice).unwrap();
    let n_lines = twice.lines().count();
    let compounds = s(&root().join("datasets/materials/compounds.toml"));
    let (code, _, err) = common::atiim_cli(&[
        "paper-table2",
        "--table",
        &s(&bad),
        "--compounds",
        &compounds,
        "--out",
        &s(&dir.join("out")),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!(
            "table2.csv:{n_lines}: tire B has a row already (line 2)"
        )),
        "{err}"
    );
    // a search range whose end is the best slip: said, in the report and on stdout
    // (the fit's slip lies near −5 % or beyond; the range here ends at −3 %)
    let out = dir.join("edge");
    let (code, stdout, err) = common::atiim_cli(&[
        "paper-table2",
        "--table",
        &s(&root().join("datasets/paper/table2_braking.csv")),
        "--compounds",
        &compounds,
        "--slip-min",
        "0.02",
        "--slip-max",
        "0.03",
        "--slip-step",
        "0.005",
        "--out",
        &s(&out),
    ]);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table2_fit.json")).unwrap())
            .unwrap();
    let fits = json
        .as_array()
        .cloned()
        .expect("table2_fit.json: one fit per reading");
    for f in &fits {
        let slip = f["slip"].as_f64().unwrap();
        let at_end = (slip + 0.03).abs() < 1e-9 || (slip + 0.02).abs() < 1e-9;
        assert_eq!(f["slip_at_bound"].as_bool(), Some(at_end), "slip {slip}");
    }
    assert!(
        fits.iter().any(|f| f["slip_at_bound"] == true),
        "no reading's slip at the end of a 2–3 % range"
    );
    assert!(
        stdout.contains("at the end of the range searched"),
        "{stdout}"
    );
    let md = std::fs::read_to_string(out.join("table2.md")).unwrap();
    assert!(md.contains("at the end of the range searched"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_import_replaces_only_a_campaign_its_own_recipe_wrote() {
    // issue 31, class 2: `import --out MEASURED_CAMPAIGN` deleted its maps and
    // notes.txt with exit 0. Now an import replaces a campaign only when its marker
    // (import-manifest.txt) names this recipe; anything else needs --force.
    let dir = scratch("own");
    let recipe = s(&root().join("datasets/raw/rig-table3/recipe.toml"));
    let import = |out: &Path, force: bool| {
        let mut args = vec!["import", recipe.as_str(), "--out"];
        let out = s(out);
        args.push(&out);
        if force {
            args.push("--force");
        }
        common::atiim_cli(&args)
    };
    // a campaign `atiim synth` wrote
    let synth = dir.join("synth");
    common::copy_dir(&root().join("datasets/campaigns/brush"), &synth);
    let before = common::snapshot(&synth);
    let (code, _, err) = import(&synth, false);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("holds a campaign `atiim synth` wrote (no import-manifest.txt)")
            && err.contains("pass --force to replace it"),
        "{err}"
    );
    assert!(
        common::snapshot(&synth) == before,
        "the synthesized campaign changed"
    );
    // a measured one (no manifest of either writer), with the lab's notes
    let measured = dir.join("measured");
    common::copy_dir(&root().join("datasets/campaigns/brush"), &measured);
    std::fs::remove_file(measured.join("synth-manifest.txt")).unwrap();
    std::fs::write(measured.join("notes.txt"), "ice prepared 06:30, 2 passes\n").unwrap();
    let before = common::snapshot(&measured);
    let (code, _, err) = import(&measured, false);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("a campaign `atiim import` did not write (measured, or written by hand)"),
        "{err}"
    );
    assert!(
        common::snapshot(&measured) == before,
        "the measured campaign changed"
    );
    // --force replaces it, marked as this recipe's import
    let (code, _, err) = import(&synth, true);
    assert_eq!(code, 0, "{err}");
    let marker = std::fs::read_to_string(synth.join("import-manifest.txt")).unwrap();
    assert!(marker.contains("recipe = \""), "{marker}");
    assert!(!synth.join("synth-manifest.txt").exists());
    // its own import again: no --force needed
    let (code, _, err) = import(&synth, false);
    assert_eq!(code, 0, "{err}");
    // another recipe's import is not this one's
    let other = marker
        .lines()
        .map(|l| {
            if l.starts_with("recipe = ") {
                "recipe = \"../elsewhere/recipe.toml\"".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(synth.join("import-manifest.txt"), other).unwrap();
    let before = common::snapshot(&synth);
    let (code, _, err) = import(&synth, false);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("holds the campaign imported from another recipe"),
        "{err}"
    );
    assert!(common::snapshot(&synth) == before);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn import_and_paper_table2_write_no_report_folder_and_no_campaign() {
    // The registry knows every report folder and every campaign of the project
    // (issue 31: paper-table2 wrote into a fit's folder or a campaign; an import's
    // out could lie in a report's folder). Each case is refused before any write.
    let recipe = s(&root().join("datasets/raw/rig-table3/recipe.toml"));
    let into_report = root().join("reports/rig-table3/import-here");
    let (code, _, err) = common::atiim_cli(&["import", &recipe, "--out", &s(&into_report)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("lies inside") && err.contains("rig-table3 (fit,"),
        "{err}"
    );
    assert!(!into_report.exists());
    // an import's out inside a campaign
    let into_campaign = root().join("datasets/campaigns/rig-table3/sub");
    let (code, _, err) = common::atiim_cli(&["import", &recipe, "--out", &s(&into_campaign)]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("lies inside the campaign"), "{err}");
    assert!(!into_campaign.exists());
    // paper-table2 into a campaign, into a fit's folder
    let table = s(&root().join("datasets/paper/table2_braking.csv"));
    let compounds = s(&root().join("datasets/materials/compounds.toml"));
    for (out, want) in [
        (
            root().join("datasets/campaigns/rig-table3"),
            "is the campaign",
        ),
        (
            root().join("reports/rig-table3"),
            "is also the folder of rig-table3 (fit,",
        ),
    ] {
        let before = common::snapshot(&out);
        let (code, _, err) = common::atiim_cli(&[
            "paper-table2",
            "--table",
            &table,
            "--compounds",
            &compounds,
            "--out",
            &s(&out),
        ]);
        assert_eq!(code, 1, "{}: {err}", out.display());
        assert!(err.contains(want), "{}: {err}", out.display());
        assert!(
            common::snapshot(&out) == before,
            "{} changed",
            out.display()
        );
    }
}

/// The first two runs of the shipped raw recipe, with absolute paths, written to
/// `dir/recipe.toml` after `edit` (the recipe's text); the recipe file.
fn small_recipe(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let raw = root().join("datasets/raw/rig-table3");
    let text = std::fs::read_to_string(raw.join("recipe.toml")).unwrap();
    let (head, runs) = text.split_once("[[run]]").unwrap();
    let runs: Vec<&str> = runs.split("[[run]]").take(2).collect();
    let mut recipe = head
        .replace("out = \"../../campaigns/rig-table3-imported\"\n", "")
        .replace(
            "compounds = \"../../materials/compounds.toml\"",
            &format!(
                "compounds = {:?}",
                s(&root().join("datasets/materials/compounds.toml"))
            ),
        );
    for r in runs {
        recipe.push_str("[[run]]");
        recipe.push_str(
            &r.replace(
                "record = \"records/",
                &format!("record = \"{}/records/", s(&raw)),
            )
            .replace(
                "map = \"../../campaigns/",
                &format!("map = \"{}/", s(&root().join("datasets/campaigns"))),
            ),
        );
    }
    let p = dir.join("recipe.toml");
    std::fs::write(&p, edit(recipe)).unwrap();
    p
}

/// The recipe's line holding `needle` (1-based).
fn line_of(file: &Path, needle: &str) -> usize {
    std::fs::read_to_string(file)
        .unwrap()
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{needle} not in {}", file.display()))
        + 1
}

#[test]
fn a_recipe_refuses_ice_above_zero_long_ids_a_default_test_id_and_shared_channels() {
    // issue 31, class 6: `ice_temp_C = 3` passed the recipe (refused only at the
    // campaign's row), an over-long test_id failed as a file name deep in the
    // import, and `[defaults] test_id` was taken silently. Each is now refused at
    // its recipe line, all in one run; so are two quantities read from one
    // channel and a thermocouple listed twice, in the file's channel names.
    let dir = scratch("recipe-keys");
    let long = "B".repeat(240);
    let recipe = small_recipe(&dir, |t| {
        t.replacen("ice_temp_C = -10.047342574294905", "ice_temp_C = 3.0", 1)
            .replacen(
                "test_id = \"B-c1-v0.06-br020\"",
                &format!("test_id = \"{long}\""),
                1,
            )
            .replacen("[defaults]\n", "[defaults]\ntest_id = \"x\"\n", 1)
            // one column read as F_x and F_z, one thermocouple twice
            .replacen("fx = \"FX\", fz = \"FZW\"", "fx = \"FZW\", fz = \"FZW\"", 1)
            .replacen("[\"T1\", \"T2\"]", "[\"T1\", \"T1\"]", 1)
    });
    let (code, _, err) = common::atiim_cli(&["import", &s(&recipe), "--out", &s(&dir.join("c"))]);
    assert_eq!(code, 1, "{err}");
    let at = |needle: &str| format!("recipe.toml:{}:", line_of(&recipe, needle));
    for (line, want) in [
        (
            at("ice_temp_C = 3.0"),
            "ice_temp_C = 3: must be below 0 °C and above −41 °C",
        ),
        (at(&long), "is 240 bytes long: at most 200"),
        (
            at("test_id = \"x\""),
            "`test_id` in [defaults]: each [[run]] names its own test_id",
        ),
        (
            at("fx = \"FZW\""),
            "channels.fz = \"FZW\" is channels.fx too: each quantity needs a channel of its own",
        ),
        (
            at("fx = \"FZW\""),
            "channels.thermocouples lists \"T1\" twice",
        ),
    ] {
        assert!(
            err.lines().any(|l| l.contains(&line) && l.contains(want)),
            "{line} {want}:\n{err}"
        );
    }
    assert!(!dir.join("c").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped rig-table3 campaign's folder `camp` to edit: its maps linked, its
/// campaign.toml (the compounds file named by its absolute path) and tests.csv
/// returned as text for the test to change and write.
fn rig_table3_beside(camp: &Path) -> (String, String) {
    let src = root().join("datasets/campaigns/rig-table3");
    std::fs::create_dir_all(camp).unwrap();
    std::os::unix::fs::symlink(src.join("maps"), camp.join("maps")).unwrap();
    let compounds = root().join("datasets/materials/compounds.toml");
    let toml = std::fs::read_to_string(src.join("campaign.toml"))
        .unwrap()
        .replace(
            "compounds = \"../../materials/compounds.toml\"",
            &format!("compounds = \"{}\"", s(&compounds)),
        );
    assert!(
        toml.contains(&s(&compounds)),
        "campaign.toml's compounds key"
    );
    (
        toml,
        std::fs::read_to_string(src.join("tests.csv")).unwrap(),
    )
}

/// An edit of one row's fields, given the column lookup.
type RowEdit<'a> = dyn FnMut(&dyn Fn(&str) -> usize, &mut [String]) + 'a;

/// Tire B's rows of rig-table3 in `camp` ([`rig_table3_beside`]), each passed to
/// `edit` with the column lookup first.
fn tire_b_beside(camp: &Path, edit: &mut RowEdit) {
    let (toml, csv) = rig_table3_beside(camp);
    std::fs::write(camp.join("campaign.toml"), toml).unwrap();
    let mut lines = csv.lines();
    let head = lines.next().unwrap();
    let cols: Vec<&str> = head.split(',').collect();
    let col = |name: &str| cols.iter().position(|c| *c == name).unwrap();
    let mut out = vec![head.to_string()];
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        if f[col("tire")] == "B" {
            edit(&col, &mut f);
            out.push(f.join(","));
        }
    }
    std::fs::write(camp.join("tests.csv"), out.join("\n") + "\n").unwrap();
}

/// The shipped experiment `stem` (on rig-table3) written as `dir/exp.toml`, on the
/// campaign `dir/camp` ([`rig_table3_beside`]), out to `dir/out`, without profiles.
fn rig_experiment_beside(dir: &Path, stem: &str) -> PathBuf {
    let exp = std::fs::read_to_string(root().join(format!("experiments/{stem}.toml")))
        .unwrap()
        .replace(
            "campaign = \"../datasets/campaigns/rig-table3\"",
            "campaign = \"camp\"",
        )
        .replace(&format!("out = \"../reports/{stem}\""), "out = \"out\"")
        .replace("[fit]\n", "[fit]\nprofiles = false\n");
    assert!(exp.contains("campaign = \"camp\"") && exp.contains("out = \"out\""));
    assert!(exp.contains("profiles = false"));
    let file = dir.join("exp.toml");
    std::fs::write(&file, exp).unwrap();
    file
}

/// Issue 31 (minor list): a campaign that records braking F_x positive fits under the
/// direct observation (it compares |F_x|, and the friction picture draws |F_x|/F_z),
/// so nothing showed the sign slip. The fit now says it — in its summary and in the
/// report beside the pictures — counting the tests against their mode.
#[test]
fn braking_forces_recorded_positive_are_said_where_the_direct_fit_plots_them() {
    let dir = scratch("sign");
    let camp = dir.join("camp");
    // every braking row of tire B with the sign flipped (and C, G dropped)
    let mut flipped = 0;
    tire_b_beside(&camp, &mut |col, f| {
        if f[col("mode")] == "braking" {
            let v: f64 = f[col("fx_N")].parse().unwrap();
            assert!(v < 0.0, "the shipped campaign signs braking negative");
            f[col("fx_N")] = (-v).to_string();
            flipped += 1;
        }
    });
    assert_eq!(flipped, 28, "rig-table3 has 28 braking tests of tire B");
    let exp_file = rig_experiment_beside(&dir, "rig-table3-direct");
    let (code, stdout, err) = common::atiim_cli(&["fit", &s(&exp_file)]);
    assert_eq!(code, 0, "{err}");
    let want = "28 of 28 braking tests record F_x with the sign opposite their mode";
    assert!(stdout.contains(want), "{stdout}");
    let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    assert!(
        md.contains(want) && md.contains("flip the sign of fx_N"),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31's hostile pass: an experiment outside a project, its `out` pointing at a
/// report of the project, overwrote it (exit 0) — ownership was checked against the
/// project holding the experiment only. The project holding `out` is asked too.
#[test]
fn an_experiment_outside_a_project_cannot_write_into_its_reports() {
    let dir = scratch("outside");
    let camp = root().join("datasets/campaigns/rig-table3");
    let project = dir.join("project");
    std::fs::create_dir_all(project.join("experiments")).unwrap();
    let exp = |name: &str, out: &str| {
        format!(
            "name = \"{name}\"\ncampaign = \"{}\"\nout = \"{out}\"\ntires = [\"B\"]\n[fit]\nmultistart = 1\nmultistart_max = 1\nprofiles = false\n",
            s(&camp)
        )
    };
    std::fs::write(project.join("experiments/a.toml"), exp("a", "../reports/a")).unwrap();
    let owned = project.join("reports/a");
    std::fs::create_dir_all(&owned).unwrap();
    std::fs::write(owned.join("fit.json"), "{}").unwrap();
    let outside = dir.join("elsewhere");
    std::fs::create_dir_all(&outside).unwrap();
    let f = outside.join("b.toml");
    std::fs::write(&f, exp("b", &s(&owned))).unwrap();
    let (code, _, err) = common::atiim_cli(&["fit", &s(&f)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("in the project {}", s(&project)))
            && err.contains("is also the folder of a (fit"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(owned.join("fit.json")).unwrap(),
        "{}"
    );
    // the project's reports folder itself, likewise
    std::fs::write(&f, exp("b", &s(&project.join("reports")))).unwrap();
    let (code, _, err) = common::atiim_cli(&["fit", &s(&f)]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("is the project's reports folder"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31's hostile pass: one F_x in kN under the N header (|F_x|/F_z = 2.7e-4 at
/// 8 % slip) passed `validate`, and under `repeatability = "auto"` it widened every σ
/// of the tire (a 14 % "scatter") and hid behind them. tests.csv is now held to the
/// import's force-ratio bounds: an error at its line in a measured campaign, a
/// warning naming it in a synthetic one.
#[test]
fn a_force_in_kn_in_tests_csv_is_named_at_its_line() {
    let dir = scratch("kn");
    let camp = dir.join("c");
    let (toml, csv) = rig_table3_beside(&camp);
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let fx = lines[0].split(',').position(|c| c == "fx_N").unwrap();
    // line 5 of the file: B-c1-v0.06-br080, braking at 8 % slip
    let mut f: Vec<String> = lines[4].split(',').map(String::from).collect();
    assert!(f[0].ends_with("br080"), "{}", f[0]);
    f[fx] = (f[fx].parse::<f64>().unwrap() / 1000.0).to_string();
    lines[4] = f.join(",");
    std::fs::write(camp.join("tests.csv"), lines.join("\n") + "\n").unwrap();
    let want = "tests.csv:5: test B-c1-v0.06-br080: fx_N = ";
    let why = "F_x in kN under an N header";
    std::fs::write(camp.join("campaign.toml"), &toml).unwrap();
    let (code, _, err) = common::atiim_cli(&["validate", &s(&camp)]);
    assert_eq!(code, 0, "synthetic: a warning only\n{err}");
    assert!(
        err.contains(&format!("warning: {}/{want}", s(&camp))) && err.contains(why),
        "{err}"
    );
    // measured: an error at its line, exit 1
    assert!(toml.contains("synthetic = true"));
    // ([truth] kept: in a measured campaign a warning of its own)
    let measured = toml.replace("synthetic = true", "synthetic = false");
    std::fs::write(camp.join("campaign.toml"), measured).unwrap();
    let (code, _, err) = common::atiim_cli(&["validate", &s(&camp)]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&format!("error: {}/{want}", s(&camp))) && err.contains(why),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31's hostile pass: a fit killed while writing its report left the new
/// fit.json beside the old report.md, params.toml and pictures (files renamed one
/// by one). The set is now written into a staging folder and swapped in whole: a
/// fit killed once its staging folder exists leaves the last report byte for byte,
/// and the next fit removes the leftover and writes the new report whole.
#[test]
fn a_fit_killed_while_writing_its_report_leaves_the_last_report_whole() {
    let dir = scratch("killed-fit");
    let camp = dir.join("c");
    let src = root().join("datasets/campaigns/rig-table3");
    common::copy_dir(&src, &camp);
    let compounds = root().join("datasets/materials/compounds.toml");
    let toml = std::fs::read_to_string(camp.join("campaign.toml"))
        .unwrap()
        .replace(
            "compounds = \"../../materials/compounds.toml\"",
            &format!("compounds = \"{}\"", s(&compounds)),
        );
    std::fs::write(camp.join("campaign.toml"), toml).unwrap();
    let exp = dir.join("exp.toml");
    std::fs::write(
        &exp,
        "name = \"k\"\ncampaign = \"c\"\nout = \"out\"\ntires = [\"B\"]\n[fit]\nmultistart = 2\n",
    )
    .unwrap();
    let (code, _, err) = common::atiim_cli(&["fit", &s(&exp)]);
    assert_eq!(code, 0, "{err}");
    let out = dir.join("out");
    let before = common::snapshot(&out);
    assert!(before.len() > 5, "a whole report: {:?}", before.keys());
    // another σ: every number of the report changes
    let csv = std::fs::read_to_string(camp.join("tests.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let k = lines[0].split(',').position(|c| c == "fx_sigma_N").unwrap();
    for l in lines.iter_mut().skip(1) {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        f[k] = (1.5 * f[k].parse::<f64>().unwrap()).to_string();
        *l = f.join(",");
    }
    std::fs::write(camp.join("tests.csv"), lines.join("\n") + "\n").unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["fit", &s(&exp)])
        .env("ATIIM_PROGRESS", "plain")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let staging = dir.join(format!(".out.new-{}", child.id()));
    let started = std::time::Instant::now();
    while !staging.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the fit ended before it staged its report"
        );
        assert!(started.elapsed().as_secs() < 120, "no staging folder");
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(
        common::snapshot(&out),
        before,
        "the last report, byte for byte"
    );
    let (code, _, err) = common::atiim_cli(&["fit", &s(&exp)]);
    assert_eq!(code, 0, "{err}");
    assert!(!staging.exists(), "the leftover staging folder is removed");
    let after = common::snapshot(&out);
    let changed = |f: &str| after[Path::new(f)] != before[Path::new(f)];
    assert!(changed("fit.json") && changed("report.md") && changed("params.toml"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31's hostile pass: `simulate --out` wrote its cell fields into any folder —
/// the reports folder, another report's, a campaign's maps. It asks the project's
/// registry as every other writer does.
#[test]
fn simulate_writes_no_folder_another_report_or_a_campaign_owns() {
    let map = root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv");
    let compounds = root().join("datasets/materials/compounds.toml");
    for (out, want) in [
        ("reports", "is the project's reports folder"),
        (
            "reports/rig-table3",
            "is also the folder of rig-table3 (fit",
        ),
        (
            "datasets/campaigns/rig-table3/maps",
            "lies inside the campaign",
        ),
    ] {
        let before = common::snapshot(&root().join(out));
        let (m, c, o) = (s(&map), s(&compounds), s(&root().join(out)));
        let mut args = vec!["simulate", "--map", &m, "--compounds", &c, "--out", &o];
        args.extend(
            "--tire B --speed 0.06 --slip -0.1 --ice-temp -1 --f 2.6e-3 --d 7.5e-3".split(' '),
        );
        let (code, _, err) = common::atiim_cli(&args);
        assert_eq!(code, 1, "{out}: {err}");
        assert!(err.contains(want), "{out}: {err}");
        assert_eq!(
            common::snapshot(&root().join(out)),
            before,
            "{out}: nothing written"
        );
    }
}

/// Issue 31 (still open after session 12): the run-to-run scatter was pooled over every
/// replicate pair, so one bad run set the σ of every test of its tire. One of tire B's
/// runs of the rig-table3 campaign (2 % scatter, replicate pairs) is made 40 % too
/// strong: the screen (docs/model.md §7) leaves its pair out, names both runs, and the
/// estimate stays that of the clean campaign — the bad pair alone would add
/// (0.4/√2)²/26 to s², raising the spread from ≈ 4 % to ≈ 7 % and widening every σ.
#[test]
fn one_bad_run_does_not_set_the_scatter_of_its_tire() {
    let fit_b = |name: &str, bad: Option<&str>| -> serde_json::Value {
        let dir = scratch(name);
        let camp = dir.join("camp");
        tire_b_beside(&camp, &mut |col, f| {
            if Some(f[col("test_id")].as_str()) == bad {
                let v: f64 = f[col("fx_N")].parse().unwrap();
                f[col("fx_N")] = (1.4 * v).to_string();
            }
        });
        let exp = rig_experiment_beside(&dir, "rig-table3");
        let (code, _, err) = common::atiim_cli(&["fit", &s(&exp)]);
        assert_eq!(code, 0, "{err}");
        let fit: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("out/fit.json")).unwrap())
                .unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        fit["tires"]["B"].clone()
    };
    let clean = fit_b("scatter-clean", None);
    let rep = &clean["repeatability"];
    assert!(
        rep["outliers"].is_null(),
        "no run of the clean campaign is an outlier: {rep}"
    );
    let bad = "B-c1-v0.06-br080";
    let hit = fit_b("scatter-bad", Some(bad));
    let r = &hit["repeatability"];
    let outliers: Vec<&str> = r["outliers"]
        .as_array()
        .unwrap_or_else(|| panic!("the bad run is screened: {r}"))
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    // replicates come in pairs here: the bad run and its twin, nothing else
    assert_eq!(outliers.len(), 2, "{outliers:?}");
    assert!(outliers.contains(&bad), "{outliers:?}");
    assert_eq!(r["dof"].as_u64().unwrap() + 1, rep["dof"].as_u64().unwrap());
    // the spread is that of the 25 clean pairs: within 10 % of the clean estimate (one
    // pair of 26 out of the pool), and the σ are kept as the clean fit keeps them
    let (a, b) = (
        r["spread_rel"].as_f64().unwrap(),
        rep["spread_rel"].as_f64().unwrap(),
    );
    assert!(
        (a / b - 1.0).abs() < 0.1,
        "spread {a} against the clean {b}"
    );
    assert_eq!(r["applied"], rep["applied"], "{r} against {rep}");
    let warned = hit["warnings"].as_array().unwrap().iter().any(|w| {
        w.as_str().unwrap().contains(bad)
            && w.as_str()
                .unwrap()
                .contains("left out of the run-to-run scatter estimate")
    });
    assert!(warned, "{}", hit["warnings"]);
}

/// Issue 31 (minor list, still open after session 12): errors in an experiment's
/// `[model]`, `[fit]` and `tires` keys named the file but not the line; a predict
/// load, a sensel pressure and a map's decimal commas were taken or refused without
/// saying why. Each case exits 1 with the file, the line and the reason.
#[test]
fn bad_keys_loads_and_sensels_are_refused_at_their_line() {
    let dir = scratch("located");
    let exp = std::fs::read_to_string(root().join("experiments/rig-table3.toml"))
        .unwrap()
        .replace(
            "campaign = \"../datasets",
            &format!("campaign = \"{}/datasets", s(root())),
        )
        .replace("out = \"../reports/rig-table3\"", "out = \"out\"");
    let line_of =
        |text: &str, needle: &str| 1 + text.lines().position(|l| l.starts_with(needle)).unwrap();
    let cases = [
        (
            "beta = 1.0",
            "beta = 7",
            "model.beta = 7 is outside its physical domain",
        ),
        (
            "mu_s = 0.1",
            "mu_s = -1",
            "model.mu_s = -1 is outside its physical domain",
        ),
        (
            "multistart = 4",
            "multistart = 0",
            "fit.multistart = 0: must be between 1 and 10000",
        ),
        (
            "name = ",
            "tires = [\"Q\"]\nname = ",
            "`Q` has no test in campaign rig-table3",
        ),
    ];
    for (from, to, want) in cases {
        let text = exp.replacen(from, to, 1);
        assert_ne!(text, exp, "{from}");
        let file = dir.join("e.toml");
        std::fs::write(&file, &text).unwrap();
        let line = line_of(&text, to.lines().next().unwrap());
        let (code, out, err) = common::atiim_cli(&["validate", &s(&file)]);
        let said = format!("{}:{line}: ", s(&file));
        assert_eq!(code, 1, "{to}: {out}{err}");
        assert!(
            err.contains(&format!("{said}{}", want.split(':').next().unwrap()))
                || err.contains(&format!("{said}tires: {want}")),
            "{to}: {err}"
        );
    }
    // fit says the same of a tire the campaign lacks, at the `tires` line
    let text = exp.replacen("name = ", "tires = [\"Q\"]\nname = ", 1);
    std::fs::write(dir.join("e.toml"), &text).unwrap();
    let (code, _, err) = common::atiim_cli(&["fit", &s(&dir.join("e.toml"))]);
    assert_eq!(code, 1);
    let line = line_of(&text, "tires = ");
    let want = format!("{}:{line}: tire Q: not in campaign", s(&dir.join("e.toml")));
    assert!(err.contains(&want), "{err}");

    // a load beyond any tire (1e12 N) is refused before any work, as tests.csv refuses it
    std::fs::write(dir.join("e.toml"), &exp).unwrap();
    let (code, _, err) = common::atiim_cli(&[
        "predict",
        &s(&dir.join("e.toml")),
        "--load",
        "1e12",
        "--out",
        &s(&dir.join("p")),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("at most 1e6 N"), "{err}");
    assert!(!dir.join("p").exists(), "nothing written");

    // sensels: 1e300 kPa, kPa values under `UNITS MPa`, decimal commas
    let map = std::fs::read_to_string(root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv"))
        .unwrap();
    let (row, first) = map
        .lines()
        .enumerate()
        .find_map(|(i, l)| {
            l.split(',')
                .position(|f| f.parse::<f64>().is_ok())
                .filter(|_| l.contains(','))
                .map(|c| (i, c))
        })
        .unwrap();
    let with_row = |edit: &dyn Fn(&str) -> String| -> String {
        map.lines()
            .enumerate()
            .map(|(i, l)| if i == row { edit(l) } else { l.to_string() })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    };
    let huge = with_row(&|l| {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        f[first] = "1e300".into();
        f.join(",")
    });
    let cases = [
        (
            huge,
            format!("column {}: 1e300 kPa (= ", first + 1),
            "a unit slip or a broken export?",
        ),
        (
            map.replace("UNITS kPa", "UNITS MPa"),
            "MPa is beyond any tire's contact pressure".into(),
            "are the values in kPa under `UNITS MPa`?",
        ),
        (
            with_row(&|l| l.replace('.', ",")),
            "values, COLS says 52".into(),
            "decimal commas (109,12 for 109.12)",
        ),
    ];
    for (text, head, hint) in cases {
        let file = dir.join("m.csv");
        std::fs::write(&file, text).unwrap();
        let compounds = s(&root().join("datasets/materials/compounds.toml"));
        let map = s(&file);
        let mut args = vec!["simulate", "--map", &map, "--compounds", &compounds];
        args.extend("--tire B --speed 0.06 --slip -0.1 --ice-temp -1".split(' '));
        let (code, _, err) = common::atiim_cli(&args);
        assert_eq!(code, 1, "{err}");
        assert!(
            err.contains(&format!("{}:{}: ", s(&file), row + 1)),
            "{err}"
        );
        assert!(err.contains(&head) && err.contains(hint), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31 (minor list): a compounds.toml written in the units a datasheet gives (E in
/// MPa under `youngs_modulus_Pa`, ρ in g/cm³, c_p in kJ/(kg·K), a temperature in K, l in
/// µm) ran as a compound of 3.4 Pa or 1.1 kg/m³; a compounds file that is not there was
/// named without the campaign key that points to it. Each is refused at its line, the
/// unit slip named.
#[test]
fn compound_unit_slips_and_a_missing_compounds_file_are_named() {
    let dir = scratch("compound-units");
    let text = std::fs::read_to_string(root().join("datasets/materials/compounds.toml")).unwrap();
    let line_of =
        |t: &str, needle: &str| 1 + t.lines().position(|l| l.starts_with(needle)).unwrap();
    for (from, to, hint) in [
        (
            "youngs_modulus_Pa = 3.3783e6",
            "youngs_modulus_Pa = 3.3783",
            "in MPa? (3.3783e6 in SI)",
        ),
        (
            "temp_C = -1.0",
            "temp_C = 272.15",
            "in K? 272.15 K is -1.0000 °C",
        ),
        (
            "density_kg_m3 = 1103.0",
            "density_kg_m3 = 1.103",
            "in g/cm³? (1103.0 in SI)",
        ),
        (
            "specific_heat_J_kgK = 1871.0",
            "specific_heat_J_kgK = 1.871",
            "in kJ/(kg·K)? (1871.0 in SI)",
        ),
        ("l_m = 6.5e-6", "l_m = 6.5", "in µm? (6.5000e-6 in SI)"),
    ] {
        let t = text.replacen(from, to, 1);
        assert_ne!(t, text, "{from}");
        let file = dir.join("c.toml");
        std::fs::write(&file, &t).unwrap();
        let compounds = s(&file);
        let map = s(&root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv"));
        let mut args = vec!["simulate", "--map", &map, "--compounds", &compounds];
        args.extend("--tire B --speed 0.06 --slip -0.1 --ice-temp -1".split(' '));
        let (code, _, err) = common::atiim_cli(&args);
        assert_eq!(code, 1, "{to}: {err}");
        let at = format!("{compounds}:{}: tire.B.", line_of(&t, to));
        assert!(
            err.contains(&at) && err.contains("outside any tread compound's"),
            "{err}"
        );
        assert!(err.contains(hint), "{to}: {err}");
    }
    // the shipped file passes as it is (the spans hold Table 1)
    let (code, _, err) =
        common::atiim_cli(&["validate", &s(&root().join("experiments/rig-table3.toml"))]);
    assert_eq!(code, 0, "{err}");

    // a compounds key pointing nowhere: named at campaign.toml's line
    let camp = dir.join("camp");
    let (toml, csv) = rig_table3_beside(&camp);
    let toml = toml
        .lines()
        .map(|l| {
            if l.starts_with("compounds = ") {
                "compounds = \"nope.toml\"".into()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(camp.join("campaign.toml"), &toml).unwrap();
    std::fs::write(camp.join("tests.csv"), csv).unwrap();
    let exp = rig_experiment_beside(&dir, "rig-table3");
    let (code, out, err) = common::atiim_cli(&["validate", &s(&exp)]);
    assert_eq!(code, 1, "{out}{err}");
    let want = format!(
        "{}:{}: compounds: {} does not exist",
        s(&camp.join("campaign.toml")),
        line_of(&toml, "compounds = "),
        s(&camp.join("nope.toml"))
    );
    assert!(out.contains(&want) || err.contains(&want), "{out}{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31 (minor list): a Table 2 typed in percent, with a wet area larger than
/// the contact, a contact in cm² or an extra column was fitted as it stood. Each is
/// refused at its line, saying what the number would be.
#[test]
fn paper_table2_refuses_rows_no_tire_could_have() {
    let dir = scratch("table2-plausible");
    let table = std::fs::read_to_string(root().join("datasets/paper/table2_braking.csv")).unwrap();
    let b = "B,0.21,0.28,0.28,1.1,0.00388,0.0257";
    assert!(table.contains(b), "the shipped Table 2 row of B");
    let compounds = s(&root().join("datasets/materials/compounds.toml"));
    // the table written as `text`, refused with `want` at `line`, nothing written
    let refused = |text: String, line: usize, want: &str| {
        let file = dir.join("t.csv");
        std::fs::write(&file, text).unwrap();
        let (code, _, err) = common::atiim_cli(&[
            "paper-table2",
            "--table",
            &s(&file),
            "--compounds",
            &compounds,
            "--out",
            &s(&dir.join("o")),
        ]);
        assert_eq!(code, 1, "{want}: {err}");
        assert!(err.contains(&format!("t.csv:{line}: {want}")), "{err}");
        assert!(!dir.join("o").exists(), "nothing written");
    };
    for (edit, line, want) in [
        (
            "B,21,28,28,1.1,0.00388,0.0257",
            2,
            "`mu_visc` = 21: a friction coefficient above 2 — in percent? (0.21 as a ratio)",
        ),
        (
            "B,0.21,0.28,0.28,1.1,0.0388,0.0257",
            2,
            "`wet_area_m2` = 0.0388 exceeds `contact_area_m2` = 0.0257",
        ),
        (
            "B,0.21,0.28,0.28,1.1,0.00388,257",
            2,
            "`contact_area_m2` = 257: above 1 m², no tire's contact — in cm²? (0.0257 m²)",
        ),
        (
            "B,0.21,0.28,0.28,1.1,0.00388,0.0257,9",
            2,
            "the row has 8 fields, the header 7",
        ),
    ] {
        refused(table.replacen(b, edit, 1), line, want);
    }
    refused(
        table.replacen("contact_area_m2", "contact_area_m2,notes", 1),
        1,
        "unknown column `notes`",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31 (still open after session 12): a folder no experiment names (a scratch
/// folder under reports/) took any command's files: a predict into a simulate's
/// folder overwrote nothing by name but left a folder of two reports, and a fit into
/// a predict's replaced its curves. Each kind's folder now refuses another kind,
/// naming the file that tells; the same kind runs again into its own folder.
#[test]
fn a_folder_no_experiment_names_is_still_its_commands() {
    let dir = scratch("signatures");
    let out = dir.join("scratch");
    let map = s(&root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv"));
    let compounds = s(&root().join("datasets/materials/compounds.toml"));
    let o = s(&out);
    let mut sim = vec![
        "simulate",
        "--map",
        &map,
        "--compounds",
        &compounds,
        "--out",
        &o,
    ];
    sim.extend("--tire B --speed 0.06 --slip -0.1 --ice-temp -1 --f 2.6e-3 --d 7.5e-3".split(' '));
    let (code, _, err) = common::atiim_cli(&sim);
    assert_eq!(code, 0, "{err}");
    let before = common::snapshot(&out);
    let exp = s(&root().join("experiments/rig-table3.toml"));
    for args in [
        vec!["predict", exp.as_str(), "--out", &o],
        vec!["fit", exp.as_str(), "--out", &o],
    ] {
        let (code, _, err) = common::atiim_cli(&args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(
            err.contains("holds the report of `atiim simulate` (summary.json is its)"),
            "{err}"
        );
    }
    assert_eq!(
        common::snapshot(&out),
        before,
        "the simulate folder untouched"
    );
    // the same command again: its own folder
    let (code, _, err) = common::atiim_cli(&sim);
    assert_eq!(code, 0, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 31 (minor list): a rig that reports rolling resistance as a positive
/// magnitude passed `validate` under the brush observation, and the fit read the
/// free-rolling rows as misfit without a word. validate and the fit now say it,
/// counting the rows (tire B of rig-table3: 4 free-rolling tests).
#[test]
fn rolling_resistance_recorded_positive_is_said_by_validate_and_fit() {
    let dir = scratch("rolling-sign");
    let camp = dir.join("camp");
    tire_b_beside(&camp, &mut |col, f| {
        if f[col("mode")] == "free_rolling" {
            let v: f64 = f[col("fx_N")].parse().unwrap();
            assert!(
                v < 0.0,
                "the shipped campaign signs rolling resistance negative"
            );
            f[col("fx_N")] = (-v).to_string();
        }
    });
    let exp = rig_experiment_beside(&dir, "rig-table3");
    let want = "4 of 4 free-rolling tests record F_x > 0 beyond 3σ";
    let (code, out, err) = common::atiim_cli(&["validate", &s(&exp)]);
    assert_eq!(code, 0, "a warning, not an error: {out}{err}");
    assert!(format!("{out}{err}").contains(want), "{out}{err}");
    let (code, _, err) = common::atiim_cli(&["fit", &s(&exp)]);
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(dir.join("out/report.md")).unwrap();
    assert!(
        md.contains(want) && md.contains("needs fx_N negated"),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
