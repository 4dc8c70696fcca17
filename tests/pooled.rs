//! Several campaigns in one experiment: tests pooled per tire, ids unique.

use atiim::calibrate::experiment;
use atiim::calibrate::fit::{fit_experiment, load_campaigns};
use atiim::calibrate::CalibrationError;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn experiment_with(name: &str, campaigns: &[&str]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("atiim-pooled-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let list: Vec<String> = campaigns
        .iter()
        .map(|c| {
            format!(
                "\"{}\"",
                root().join("datasets/campaigns").join(c).display()
            )
        })
        .collect();
    let p = dir.join("exp.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"pooled\"\ncampaign = [{}]\ntires = [\"B\"]\nout = \"out\"\n[fit]\nmultistart = 1\nprofiles = false\n",
            list.join(", ")
        ),
    )
    .unwrap();
    p
}

#[test]
fn two_campaigns_pool_their_tests_per_tire() {
    let e = experiment::read(&experiment_with("two", &["rig-table3", "outdoor"])).unwrap();
    assert_eq!(e.campaigns.len(), 2);
    let camps = load_campaigns(&e).unwrap();
    // Every test of tire B in either campaign, once each, in the campaigns' order.
    let want: Vec<String> = camps
        .iter()
        .flat_map(|c| c.tests.iter())
        .filter(|t| t.tire == "B")
        .map(|t| t.id.clone())
        .collect();
    let per_campaign: Vec<usize> = camps
        .iter()
        .map(|c| c.tests.iter().filter(|t| t.tire == "B").count())
        .collect();
    assert!(per_campaign.iter().all(|&n| n > 0), "{per_campaign:?}");
    let fit = fit_experiment(&e, &|_, _| {}).unwrap();
    let tf = &fit.tires[0];
    let got: Vec<String> = tf
        .residuals
        .iter()
        .filter(|r| r.quantity == atiim::calibrate::fit::Observed::Force)
        .map(|r| r.test_id.clone())
        .collect();
    assert_eq!(got, want);
    assert_eq!(got.len(), per_campaign.iter().sum::<usize>());
    // The report names both campaigns and spans both speed ranges (0.06 m/s rig,
    // road speeds outdoors).
    assert!(fit.campaign.contains(" + "), "{}", fit.campaign);
    assert!(fit.speed_range.0 <= 0.06 && fit.speed_range.1 > 1.0);
}

#[test]
fn a_test_id_in_two_campaigns_is_refused() {
    let e = experiment::read(&experiment_with("dup", &["outdoor", "outdoor"])).unwrap();
    match load_campaigns(&e) {
        Err(CalibrationError::Campaign { problems, .. }) => {
            assert!(problems[0].contains("is also in"), "{problems:?}")
        }
        other => panic!(
            "expected a campaign error, got {:?}",
            other.map(|c| c.len())
        ),
    }
}

mod common;

#[test]
fn report_and_validate_watch_every_campaign_of_an_experiment() {
    // A project whose experiment pools two campaigns: a change to the *second*
    // campaign's tests.csv makes `report` rebuild (never "up to date" over stale
    // data), and an error there is named by `validate`.
    let t = std::env::temp_dir().join(format!("atiim-pooled-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&t);
    for c in ["rig-table3", "outdoor"] {
        common::copy_dir(
            &root().join("datasets/campaigns").join(c),
            &t.join("datasets/campaigns").join(c),
        );
    }
    common::copy_dir(
        &root().join("datasets/materials"),
        &t.join("datasets/materials"),
    );
    std::fs::create_dir_all(t.join("experiments")).unwrap();
    std::fs::write(
        t.join("experiments/pooled.toml"),
        "name = \"pooled\"\ncampaign = [\"../datasets/campaigns/rig-table3\", \"../datasets/campaigns/outdoor\"]\ntires = [\"B\"]\nout = \"../reports/pooled\"\n[fit]\nmultistart = 1\nprofiles = false\n\
         [model]\nobservation = \"direct\"  # outdoor records |F_x| = μ_total F_z\n",
    )
    .unwrap();
    let atiim = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
            .args(args)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr),
        )
    };
    let root_arg = t.display().to_string();
    let (code, out) = atiim(&["report", "--root", &root_arg]);
    assert_eq!(code, Some(0), "{out}");
    let (code, out) = atiim(&["report", "--root", &root_arg]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("up to date"), "{out}");
    // Edit the second campaign: one force changes by a newton.
    let csv = t.join("datasets/campaigns/outdoor/tests.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let head: Vec<&str> = lines[0].split(',').collect();
    let fx = head.iter().position(|h| *h == "fx_N").unwrap();
    let mut cells: Vec<String> = lines[1].split(',').map(String::from).collect();
    cells[fx] = format!("{}", cells[fx].parse::<f64>().unwrap() + 1.0);
    lines[1] = cells.join(",");
    std::fs::write(&csv, lines.join("\n") + "\n").unwrap();
    let (code, out) = atiim(&["report", "--root", &root_arg]);
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains("rebuilt") && out.contains("outdoor/tests.csv"),
        "the rebuild names the changed file: {out}"
    );
    // An error in the second campaign is validate's to name.
    std::fs::write(&csv, lines[..1].join("\n") + "\nnot,a,row\n").unwrap();
    let (code, out) = atiim(&[
        "validate",
        &t.join("experiments/pooled.toml").display().to_string(),
    ]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("outdoor/tests.csv"), "{out}");
    let _ = std::fs::remove_dir_all(&t);
}
