//! Issue 20, class 2 (stale results called up to date), through the release binary:
//! `atiim report` builds a report after the reports whose outputs it reads (a
//! `fixed` file that is another experiment's params.toml), rebuilds it when its
//! source's output changed in the same run, refuses a cycle naming it, records
//! inputs relative to the project so another working directory finds everything up
//! to date, and a sensitivity shard edited after it was written is refused.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-stale-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("experiments")).unwrap();
    d
}

/// `atiim ARGS` run in `cwd`: exit code, stdout, stderr.
fn atiim_in(cwd: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .current_dir(cwd)
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A brush-campaign experiment: `body` its parameters, `extra` top-level keys.
fn experiment(dir: &Path, name: &str, mu_s: f64, extra: &str, body: &str) {
    std::fs::write(
        dir.join(format!("experiments/{name}.toml")),
        format!(
            "name = \"{name}\"\ncampaign = {:?}\nout = \"../reports/{name}\"\n{extra}\n\
             [model]\nfilm = \"approx\"\nthermal = \"plane-source\"\nmu_s = {mu_s}\nobservation = \"brush\"\n\
             {body}\n[fit]\nmultistart = 1\nseed = 1\nprofiles = false\n",
            root().join("datasets/campaigns/brush").display().to_string(),
        ),
    )
    .unwrap();
}

/// The source: d fitted with f, ∇z, l held.
const SOURCE: &str =
    "[parameters.f]\ninit = 0.3\nvary = false\n[parameters.gradz]\ninit = 0.35\nvary = false\n\
[parameters.l]\ninit = 6.5e-6\nvary = false\n[parameters.d]\ninit = 3e-3\nmin = 1e-5\nmax = 5e-2\n\
[parameters.k_t]\ninit = 3e7\nvary = false\n[parameters.f_rr]\ninit = 0.01\nvary = false\n";
/// The user: f, ∇z, l and d from the source's params.toml, k_t and f_rr fitted.
const USER: &str = "[parameters.k_t]\ninit = 3e7\nmin = 1e6\nmax = 1e9\n[parameters.f_rr]\ninit = 0.01\nmin = 0.0\nmax = 0.1\n";

/// The line of `atiim report`'s stdout for `name`, e.g. "rebuilt".
fn done<'a>(out: &'a str, name: &str) -> Vec<&'a str> {
    out.lines()
        .filter(|l| l.split_whitespace().next() == Some(name))
        .map(|l| l.split_whitespace().skip(2).collect::<Vec<_>>().join(" "))
        .map(|s| {
            if s.starts_with("rebuilt") {
                "rebuilt"
            } else if s.starts_with("up to date") {
                "up to date"
            } else {
                "failed"
            }
        })
        .collect()
}

#[test]
fn a_report_is_built_after_the_report_whose_output_it_reads() {
    let dir = scratch("order");
    // Alphabetically the user comes first: it used to be built before its source
    // (and fail on a first run), then be called up to date while its source changed.
    experiment(&dir, "z-source", 0.1, "", SOURCE);
    experiment(
        &dir,
        "a-user",
        0.1,
        "fixed = \"../reports/z-source/params.toml\"",
        USER,
    );
    let r = dir.to_str().unwrap();
    let (code, out, err) = atiim_in(&dir, &["report", "--root", r]);
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert_eq!(done(&out, "z-source"), ["rebuilt"], "{out}");
    assert_eq!(done(&out, "a-user"), ["rebuilt"], "{out}");
    let z_at = out.find("z-source").unwrap();
    let a_at = out.find("a-user").unwrap();
    assert!(z_at < a_at, "the source is built first:\n{out}");
    // The source's inputs change (μ_s): its d changes, so the user's fixed file
    // changes in the same run and the user is rebuilt, not called up to date.
    experiment(&dir, "z-source", 0.12, "", SOURCE);
    let (code, out, err) = atiim_in(&dir, &["report", "--root", r]);
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert_eq!(done(&out, "z-source"), ["rebuilt"], "{out}");
    assert_eq!(done(&out, "a-user"), ["rebuilt"], "{out}\n{err}");
    assert!(
        err.contains("z-source/params.toml"),
        "names the changed input:\n{err}"
    );
    // Nothing changed: both current, from the project folder and from elsewhere
    // (the records name files relative to the project, not the working directory).
    for (cwd, root_arg) in [
        (dir.clone(), r.to_string()),
        (dir.join("experiments"), "..".to_string()),
        (std::env::temp_dir(), r.to_string()),
    ] {
        let (code, out, err) = atiim_in(&cwd, &["report", "--root", &root_arg]);
        assert_eq!(code, Some(0), "{out}\n{err}");
        assert_eq!(
            done(&out, "z-source"),
            ["up to date"],
            "from {}:\n{out}\n{err}",
            cwd.display()
        );
        assert_eq!(
            done(&out, "a-user"),
            ["up to date"],
            "from {}:\n{out}\n{err}",
            cwd.display()
        );
    }
    let rec = std::fs::read_to_string(dir.join("reports/a-user/inputs-fit.json")).unwrap();
    assert!(
        rec.contains("\"experiments/a-user.toml\"")
            && rec.contains("\"reports/z-source/params.toml\""),
        "inputs named relative to the project:\n{rec}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reports_that_read_each_others_outputs_are_refused_as_a_cycle() {
    let dir = scratch("cycle");
    experiment(&dir, "x", 0.1, "fixed = \"../reports/y/params.toml\"", USER);
    experiment(&dir, "y", 0.1, "fixed = \"../reports/x/params.toml\"", USER);
    experiment(&dir, "free", 0.1, "", SOURCE);
    let (code, out, err) = atiim_in(&dir, &["report", "--root", dir.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}\n{err}");
    assert!(
        err.contains("cycle") && err.contains("x (fit) → y (fit) → x (fit)")
            || err.contains("y (fit) → x (fit) → y (fit)"),
        "{err}"
    );
    assert_eq!(done(&out, "x"), ["failed"], "{out}");
    assert_eq!(done(&out, "y"), ["failed"], "{out}");
    // the rest of the project is still built
    assert_eq!(done(&out, "free"), ["rebuilt"], "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 20, class 3: an output folder belongs to one report. A comparison whose
/// `out` is a fit's folder would overwrite the fit's compare_B.svg; `report`
/// refuses both and builds the rest, and `validate` names the other owner.
#[test]
fn an_out_another_report_owns_is_refused_by_report_and_validate() {
    let dir = scratch("owners");
    experiment(&dir, "z-source", 0.1, "", SOURCE);
    experiment(&dir, "other", 0.12, "", SOURCE);
    std::fs::create_dir_all(dir.join("comparisons")).unwrap();
    std::fs::write(
        dir.join("comparisons/onto-a-fit.toml"),
        "name = \"onto-a-fit\"\nexperiments = [\"../experiments/z-source.toml\", \"../experiments/other.toml\"]\nout = \"../reports/z-source\"\n",
    )
    .unwrap();
    let (code, out, err) = atiim_in(&dir, &["report", "--root", dir.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}\n{err}");
    assert_eq!(done(&out, "z-source"), ["failed"], "{out}");
    assert_eq!(done(&out, "onto-a-fit"), ["failed"], "{out}");
    assert_eq!(done(&out, "other"), ["rebuilt"], "{out}");
    assert!(
        err.contains("is also the folder of onto-a-fit (compare")
            && err.contains("is also the folder of z-source (fit"),
        "{err}"
    );
    assert!(!dir.join("reports/z-source/compare_B.svg").exists());
    // The index links neither failed report (issue 20: failed comparisons and
    // posteriors were linked as if they had a result), and links the built one.
    let index = std::fs::read_to_string(dir.join("reports/index.md")).unwrap();
    let row = |name: &str| {
        index
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no row for {name}:\n{index}"))
            .to_string()
    };
    assert!(!row("onto-a-fit").contains("]("), "{}", row("onto-a-fit"));
    assert!(!row("z-source").contains("]("), "{}", row("z-source"));
    assert!(
        row("other").contains("](other/report.md)"),
        "{}",
        row("other")
    );
    let e = dir.join("experiments/z-source.toml");
    let (code, out, err) = atiim_in(&dir, &["validate", e.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}\n{err}");
    assert!(
        err.contains("z-source.toml") && err.contains("onto-a-fit (compare"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 20 (F3): an input edited while `atiim report` builds a report. The report
/// was made from what the file held before; the run used to list it as rebuilt and
/// the index as up to date. Now the run hashes each report's recorded inputs again
/// after building and calls it stale (exit 1), and the next run rebuilds it.
#[test]
fn an_input_changed_during_the_run_is_not_called_up_to_date() {
    use std::io::BufRead;
    let dir = scratch("mid-run");
    // The outdoor campaign copied into the project (its compounds named absolutely),
    // so that the test can edit its tests.csv.
    common::copy_dir(
        &root().join("datasets/campaigns/outdoor"),
        &dir.join("camp"),
    );
    let meta = std::fs::read_to_string(dir.join("camp/campaign.toml")).unwrap();
    let compounds = format!(
        "compounds = {:?}",
        root()
            .join("datasets/materials/compounds.toml")
            .display()
            .to_string()
    );
    std::fs::write(
        dir.join("camp/campaign.toml"),
        meta.replace("compounds = \"../../materials/compounds.toml\"", &compounds),
    )
    .unwrap();
    let tests_csv = dir.join("camp/tests.csv");
    let original = std::fs::read_to_string(&tests_csv).unwrap();
    let (old_fx, new_fx) = ("-206.4383955542946", "-206.4383955542947");
    assert!(original.contains(old_fx), "the campaign's first force");
    let r = dir.to_str().unwrap().to_string();
    // A fit slow enough to edit its data while it runs: many starts on one tire,
    // more on each try when the fit finished before the edit.
    for (attempt, starts) in [200, 800, 3200].into_iter().enumerate() {
        std::fs::write(&tests_csv, &original).unwrap();
        let _ = std::fs::remove_dir_all(dir.join("reports"));
        let exp = std::fs::read_to_string(root().join("experiments/outdoor.toml"))
            .unwrap()
            .replace("name = \"outdoor\"", "name = \"slow\"")
            .replace(
                "campaign = \"../datasets/campaigns/outdoor\"",
                "campaign = \"../camp\"",
            )
            .replace("tires = [\"B\", \"C\", \"G\"]", "tires = [\"B\"]")
            .replace("out = \"../reports/outdoor\"", "out = \"../reports/slow\"")
            .replace("multistart = 8", &format!("multistart = {starts}"))
            .replace("profiles = true", "profiles = false");
        let exp = exp.split("[posterior]").next().unwrap().to_string();
        assert!(exp.contains("campaign = \"../camp\"") && exp.contains("tires = [\"B\"]"));
        std::fs::write(dir.join("experiments/slow.toml"), exp).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_atiim"))
            .args(["report", "--root", &r])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let out_reader = std::thread::spawn(move || std::io::read_to_string(stdout).unwrap());
        // A second thread reads the progress on stderr and, once the fit has started
        // (its inputs hashed), edits one force of tests.csv.
        let stderr = child.stderr.take().unwrap();
        let (csv, text) = (tests_csv.clone(), original.clone());
        let editor = std::thread::spawn(move || {
            let mut err = String::new();
            let mut edited = None;
            for line in std::io::BufReader::new(stderr).lines() {
                let line = line.unwrap();
                if edited.is_none()
                    && line.starts_with("report slow: fit:")
                    && line.contains("rebuilding")
                {
                    // (whole, by a rename: the fit may be reading it)
                    let tmp = csv.with_extension("csv.new");
                    std::fs::write(&tmp, text.replacen(old_fx, new_fx, 1)).unwrap();
                    std::fs::rename(&tmp, &csv).unwrap();
                    edited = Some(std::fs::metadata(&csv).unwrap().modified().unwrap());
                }
                err.push_str(&line);
                err.push('\n');
            }
            (err, edited)
        });
        let code = child.wait().unwrap().code();
        let out = out_reader.join().unwrap();
        let (err, edited) = editor.join().unwrap();
        let edited = edited.unwrap_or_else(|| panic!("the fit never started:\n{out}\n{err}"));
        // The record is written when the fit is done: an edit after it would test
        // nothing about a fit built from old data.
        let recorded = std::fs::metadata(dir.join("reports/slow/inputs-fit.json"))
            .and_then(|m| m.modified())
            .unwrap_or_else(|e| panic!("no record ({e}):\n{out}\n{err}"));
        if edited >= recorded {
            eprintln!("attempt {attempt}: {starts} starts finished before the edit; slower");
            continue;
        }
        assert_eq!(
            code,
            Some(1),
            "a stale report is not a finished run:\n{out}\n{err}"
        );
        let line = out
            .lines()
            .find(|l| l.split_whitespace().next() == Some("slow"))
            .unwrap_or_else(|| panic!("no line for slow:\n{out}"));
        assert!(
            line.contains("stale: inputs changed during this run: camp/tests.csv")
                && !line.contains("rebuilt")
                && !line.contains("up to date"),
            "the listing names the changed input, not rebuilt or up to date: {line}"
        );
        assert!(
            err.contains("report slow: fit: stale: inputs changed during this run: camp/tests.csv; run atiim report again"),
            "{err}"
        );
        let index = std::fs::read_to_string(dir.join("reports/index.md")).unwrap();
        let row = index
            .lines()
            .find(|l| l.starts_with("| slow | fit |"))
            .unwrap_or_else(|| panic!("no row for slow:\n{index}"));
        assert!(
            row.contains("| stale: inputs changed during this run") && !row.contains("up to date"),
            "the index does not call it current: {row}"
        );
        // The record keeps the hashes the fit started from: the next run rebuilds.
        let (code, out, err) = atiim_in(&dir, &["report", "--root", &r]);
        assert_eq!(code, Some(0), "{out}\n{err}");
        assert_eq!(done(&out, "slow"), ["rebuilt"], "{out}");
        assert!(err.contains("changed: camp/tests.csv"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
        return;
    }
    panic!("even 3200 starts finished before tests.csv was edited: the test cannot make an edit during the fit on this machine");
}

/// Issue 20 (F9): an `out` that is the reports folder itself (the run wrote fit.json
/// and report.md beside index.md), or a folder inside another report's folder, was
/// accepted. `report` and `validate` refuse both, naming both owners; the rest of
/// the project is built.
#[test]
fn an_out_that_is_the_reports_folder_or_nested_in_another_is_refused() {
    let dir = scratch("nested");
    experiment(&dir, "zz-src", 0.1, "", SOURCE);
    experiment(&dir, "other", 0.12, "", SOURCE);
    experiment(&dir, "root-out", 0.1, "", SOURCE);
    experiment(&dir, "inner", 0.1, "", SOURCE);
    let set_out = |name: &str, out: &str| {
        let p = dir.join(format!("experiments/{name}.toml"));
        let t = std::fs::read_to_string(&p).unwrap();
        let t = t.replace(
            &format!("out = \"../reports/{name}\""),
            &format!("out = \"{out}\""),
        );
        assert!(t.contains(out));
        std::fs::write(p, t).unwrap();
    };
    set_out("root-out", "../reports");
    set_out("inner", "../reports/zz-src/sub");
    let r = dir.to_str().unwrap();
    let (code, out, err) = atiim_in(&dir, &["report", "--root", r]);
    assert_eq!(code, Some(1), "{out}\n{err}");
    for name in ["root-out", "inner", "zz-src"] {
        assert_eq!(done(&out, name), ["failed"], "{name}:\n{out}");
    }
    assert_eq!(
        done(&out, "other"),
        ["rebuilt"],
        "the rest is built:\n{out}"
    );
    assert!(
        err.contains("report root-out: fit: out")
            && err.contains("is the project's reports folder"),
        "{err}"
    );
    assert!(
        err.contains("lies inside") && err.contains("the folder of zz-src (fit"),
        "the inner report names its container's owner:\n{err}"
    );
    assert!(
        err.contains("holds") && err.contains("the folder of inner (fit"),
        "the outer report names the inner one's owner:\n{err}"
    );
    assert!(
        !dir.join("reports/fit.json").exists() && !dir.join("reports/report.md").exists(),
        "nothing of a report is written beside the index"
    );
    assert!(!dir.join("reports/zz-src/sub").exists());
    for (name, owner) in [
        ("root-out", "reports folder"),
        ("inner", "zz-src (fit"),
        ("zz-src", "inner (fit"),
    ] {
        let e = dir.join(format!("experiments/{name}.toml"));
        let (code, out, err) = atiim_in(&dir, &["validate", e.to_str().unwrap()]);
        assert_eq!(code, Some(1), "validate {name}:\n{out}\n{err}");
        assert!(
            err.contains(&format!("{name}.toml")) && err.contains(owner),
            "validate {name} names {owner}:\n{err}"
        );
    }
    let e = dir.join("experiments/other.toml");
    let (code, out, err) = atiim_in(&dir, &["validate", e.to_str().unwrap()]);
    assert_eq!(code, Some(0), "a folder of its own is valid:\n{out}\n{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 20 (F10): `validate` of a comparison file said "not a campaign folder, …
/// or experiment". It checks what `report` checks for it: the experiments it names
/// exist and read, and its out is no other report's.
#[test]
fn validate_checks_a_comparison_file() {
    let dir = scratch("cmp-validate");
    experiment(&dir, "a", 0.1, "", SOURCE);
    experiment(&dir, "b", 0.12, "", SOURCE);
    std::fs::create_dir_all(dir.join("comparisons")).unwrap();
    let cmp = |name: &str, body: &str| {
        let p = dir.join(format!("comparisons/{name}.toml"));
        std::fs::write(&p, body).unwrap();
        p
    };
    let good = cmp(
        "cmp",
        "name = \"cmp\"\nexperiments = [\"../experiments/a.toml\", \"../experiments/b.toml\"]\nout = \"../reports/cmp\"\n",
    );
    let (code, out, err) = atiim_in(&dir, &["validate", good.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert!(out.contains("cmp.toml: valid"), "{out}\n{err}");
    // An experiment that is not there: named, with the comparison's line.
    let missing = cmp(
        "missing",
        "name = \"missing\"\nexperiments = [\n  \"../experiments/a.toml\",\n  \"../experiments/gone.toml\",\n]\n",
    );
    let (code, out, err) = atiim_in(&dir, &["validate", missing.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}\n{err}");
    assert!(
        err.contains("missing.toml:4") && err.contains("gone.toml"),
        "names the file, its line and the missing experiment:\n{err}"
    );
    // An out that a fit owns, and one inside a fit's folder.
    for (name, out_dir, owner) in [
        ("onto-a", "../reports/a", "a (fit"),
        ("inside-b", "../reports/b/cmp", "b (fit"),
    ] {
        let f = cmp(
            name,
            &format!("experiments = [\"../experiments/a.toml\", \"../experiments/b.toml\"]\nout = \"{out_dir}\"\n"),
        );
        let (code, out, err) = atiim_in(&dir, &["validate", f.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{name}:\n{out}\n{err}");
        assert!(
            err.contains(&format!("{name}.toml")) && err.contains(owner),
            "{name}: names the other owner {owner}:\n{err}"
        );
    }
    // A key the comparison does not know: the file, line and key.
    let bad = cmp(
        "bad-key",
        "experiments = [\"../experiments/a.toml\", \"../experiments/b.toml\"]\nouts = \"x\"\n",
    );
    let (code, out, err) = atiim_in(&dir, &["validate", bad.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}\n{err}");
    assert!(
        err.contains("bad-key.toml") && err.contains("outs"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The registry holds for commands run by hand too: `compare --out` onto a fit's
/// folder (it would overwrite the fit's compare_B.svg) and `posterior --out` onto a
/// fit's folder are refused before any work, naming the owner; nothing is written.
/// (The shipped project: refused runs write nothing into it.)
#[test]
fn a_command_run_by_hand_may_not_write_another_reports_folder() {
    let r = root();
    let before = std::fs::read(r.join("reports/rig-table3/compare_B.svg")).unwrap();
    for (args, owner) in [
        (
            vec![
                "compare",
                "experiments/rig-table3.toml",
                "experiments/rig-table3-plane.toml",
                "--out",
                "reports/rig-table3",
            ],
            "is also the folder of rig-table3 (fit,",
        ),
        (
            vec![
                "posterior",
                "experiments/outdoor.toml",
                "--out",
                "reports/outdoor",
            ],
            "is also the folder of outdoor (fit,",
        ),
        (
            vec![
                "fit",
                "experiments/outdoor.toml",
                "--out",
                "reports/rig-table3/sub",
            ],
            "lies inside",
        ),
    ] {
        let (code, _, err) = atiim_in(&r, &args);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.contains(owner), "{args:?}: {err}");
        assert!(!err.contains("starts"), "refused before any work: {err}");
    }
    assert!(!r.join("reports/rig-table3/sub").exists());
    let after = std::fs::read(r.join("reports/rig-table3/compare_B.svg")).unwrap();
    assert_eq!(before, after);
}
