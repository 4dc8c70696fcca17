//! Issue 30: reports that say what changed. `atiim report` over a tiny project (the
//! brush campaign, tire B, d and k_t fitted): after tests.csv is edited — the
//! small-slip forces 10 % up, one test's force 30 % up — the rebuilt fit's
//! changes.json names k_t as shifted (the brush's small-slip force is k_t-linear)
//! and that test as the outlier beyond 4σ; the index shows when each report was
//! built, and a run over unchanged inputs leaves it byte-identical.

mod common;

use atiim::report::changes::ChangesRecord;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn atiim(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A project in a scratch folder: the brush campaign and one experiment.
fn project(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-changes-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("experiments")).unwrap();
    let c = d.join("campaign");
    common::copy_dir(&root().join("datasets/campaigns/brush"), &c);
    let toml = std::fs::read_to_string(c.join("campaign.toml"))
        .unwrap()
        .replace(
            "compounds = \"../../materials/compounds.toml\"",
            &format!(
                "compounds = {:?}",
                root()
                    .join("datasets/materials/compounds.toml")
                    .display()
                    .to_string()
            ),
        );
    std::fs::write(c.join("campaign.toml"), toml).unwrap();
    std::fs::write(
        d.join("experiments/x.toml"),
        "name = \"x\"\ncampaign = \"../campaign\"\nout = \"../reports/x\"\n[model]\nfilm = \"approx\"\nthermal = \"plane-source\"\nmu_s = 0.1\nobservation = \"brush\"\n\
         [parameters.f]\ninit = 0.3\nvary = false\n[parameters.gradz]\ninit = 0.35\nvary = false\n[parameters.l]\ninit = 6.5e-6\nvary = false\n\
         [parameters.f_rr]\ninit = 1.5e-2\nvary = false\n[parameters.d]\ninit = 1.5e-3\nmin = 1e-5\nmax = 5e-2\n[parameters.k_t]\ninit = 3e7\nmin = 1e6\nmax = 1e9\n\
         [fit]\nmultistart = 1\nseed = 1\nprofiles = false\n",
    )
    .unwrap();
    d
}

const OUTLIER: &str = "B-heavy-cold-v0.3-br080";

/// tests.csv with the braking and traction forces at |s| ≤ 2 % times 1.10 and the
/// outlier's force times 1.3.
fn edit(campaign: &Path) {
    let p = campaign.join("tests.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let mut out = head.join(",") + "\n";
    let mut hit = false;
    for l in lines {
        let mut c: Vec<String> = l.split(',').map(str::to_string).collect();
        let fx: f64 = c[col("fx_N")].parse().unwrap();
        let slip: f64 = c[col("slip")].parse().unwrap();
        if c[col("test_id")] == OUTLIER {
            c[col("fx_N")] = format!("{}", fx * 1.3);
            hit = true;
        } else if slip.abs() <= 0.02 && c[col("mode")] != "free_rolling" {
            c[col("fx_N")] = format!("{}", fx * 1.10);
        }
        out.push_str(&c.join(","));
        out.push('\n');
    }
    assert!(hit, "{OUTLIER} is in the brush campaign");
    std::fs::write(&p, out).unwrap();
}

fn changes(dir: &Path) -> ChangesRecord {
    ChangesRecord::from_json(&std::fs::read_to_string(dir.join("changes.json")).unwrap()).unwrap()
}

/// The `built (UTC)` cell of experiment `x` in index.md.
fn built(reports: &Path) -> String {
    let md = std::fs::read_to_string(reports.join("index.md")).unwrap();
    let head = md.lines().find(|l| l.starts_with("| experiment")).unwrap();
    let k = head
        .split('|')
        .position(|c| c.trim() == "built (UTC)")
        .expect("a built column");
    let row = md.lines().find(|l| l.starts_with("| x | fit |")).unwrap();
    row.split('|').nth(k).unwrap().trim().to_string()
}

#[test]
fn a_rebuilt_fit_records_its_shifts_and_outliers_and_the_index_its_time() {
    let d = project("edit");
    let root_arg = d.to_str().unwrap();
    let reports = d.join("reports");
    let out = reports.join("x");
    let (code, stdout, stderr) = atiim(&["report", "--root", root_arg]);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    // First build: nothing to compare with.
    let first = changes(&out);
    assert!(!first.previous);
    assert!(stdout.contains("changes in x (fit):"), "{stdout}");
    assert!(stdout.contains("tire B: no previous build"), "{stdout}");
    let t1 = built(&reports);
    // "YYYY-MM-DD HH:MM:SS"
    assert_eq!(t1.len(), 19, "{t1}");
    assert_eq!(&t1[4..5], "-");

    // Nothing changed: nothing rebuilt, the index and the record byte-identical.
    let index = std::fs::read(reports.join("index.md")).unwrap();
    let html = std::fs::read(reports.join("index.html")).unwrap();
    let rec = std::fs::read(out.join("changes.json")).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1100));
    let (code, stdout, _) = atiim(&["report", "--root", root_arg]);
    assert_eq!(code, Some(0));
    assert!(!stdout.contains("changes in x"), "{stdout}");
    assert_eq!(std::fs::read(reports.join("index.md")).unwrap(), index);
    assert_eq!(std::fs::read(reports.join("index.html")).unwrap(), html);
    assert_eq!(std::fs::read(out.join("changes.json")).unwrap(), rec);

    // New rig data: the rebuild compares with the fit it replaces.
    edit(&d.join("campaign"));
    let (code, stdout, stderr) = atiim(&["report", "--root", root_arg]);
    assert_eq!(code, Some(0), "{stdout}\n{stderr}");
    let c = changes(&out);
    assert!(c.previous);
    assert_eq!(c.experiment, "x");
    assert_eq!(c.outlier_z, 4.0);
    let b = &c.tires["B"];
    assert!(!b.new_tire);
    // Shifts, the largest first: k_t, by (new − old)/√(σ_old² + σ_new²) > 3 (the
    // small-slip forces, 10 % up, are about k_t-proportional; its stderr ≈ 1 %).
    let top = &b.shifts[0];
    assert_eq!(top.param, "k_t", "{:#?}", b.shifts);
    let (old, new) = (top.old.unwrap(), top.new);
    let (so, sn) = (top.old_stderr.unwrap(), top.new_stderr.unwrap());
    let want = (new - old) / (so * so + sn * sn).sqrt();
    assert!(
        (top.shift_sigma.unwrap() - want).abs() <= 1e-9 * want.abs(),
        "{top:?}"
    );
    assert!(want > 3.0, "{top:?}");
    assert!(new > old);
    // The shift is against the first build's fit.json: its k_t is `old`.
    // The outlier first, beyond 4σ.
    assert_eq!(b.outliers[0].test_id, OUTLIER, "{:#?}", b.outliers);
    assert!(b.outliers[0].z.abs() > 4.0);
    assert!(b.outliers.iter().all(|o| o.z.abs() > 4.0));
    // The same on stdout and in changes.md.
    assert!(
        stdout.contains("changes in x (fit), against the previous build:"),
        "{stdout}"
    );
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("tire B: shifts"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(line.contains("k_t +"), "{line}");
    assert!(line.contains(OUTLIER), "{line}");
    let md = std::fs::read_to_string(out.join("changes.md")).unwrap();
    assert!(md.contains(&format!("| {OUTLIER} | fx_N |")), "{md}");
    // The index shows the rebuild's time: later than the first (seconds apart).
    let t3 = built(&reports);
    assert!(t3 > t1, "{t1} then {t3}");
    let _ = std::fs::remove_dir_all(&d);
}
