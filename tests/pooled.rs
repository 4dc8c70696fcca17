//! Several campaigns in one experiment: tests pooled per tire, ids unique.

use atiim::calibrate::fit::{fit_experiment, load_campaigns};
use atiim::calibrate::CalibrationError;
use atiim::io::experiment;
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
        .filter(|r| r.quantity == "fx_N")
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
