//! `atiim report`: rebuilds exactly the reports whose inputs changed, and writes the
//! index (the browser check of the page is tests/browser/check-index.sh).

mod common;
use common::copy_dir;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn project() -> PathBuf {
    let t = std::env::temp_dir().join(format!("atiim-report-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&t);
    copy_dir(
        &root().join("datasets/materials"),
        &t.join("datasets/materials"),
    );
    copy_dir(
        &root().join("datasets/campaigns/rig-table3"),
        &t.join("datasets/campaigns/rig"),
    );
    copy_dir(
        &root().join("datasets/campaigns/outdoor"),
        &t.join("datasets/campaigns/outdoor"),
    );
    std::fs::create_dir_all(t.join("experiments")).unwrap();
    let fit = |name: &str, camp: &str| {
        format!(
            "name = \"{name}\"\ncampaign = \"../datasets/campaigns/{camp}\"\ntires = [\"B\"]\nout = \"../reports/{name}\"\n[fit]\nmultistart = 1\nprofiles = false\n"
        )
    };
    std::fs::write(t.join("experiments/rig.toml"), fit("rig", "rig")).unwrap();
    std::fs::write(t.join("experiments/road.toml"), fit("road", "outdoor")).unwrap();
    std::fs::write(
        t.join("experiments/sens.toml"),
        "name = \"sens\"\ncampaign = \"../datasets/campaigns/outdoor\"\ntires = [\"B\"]\n[parameters.f]\ninit = 0.3\n[parameters.d]\ninit = 1.3e-3\n\
         [sensitivity]\ntests = [\"B-road-v5-br100\"]\nsamples = 16\nbootstrap = 10\nmorris_trajectories = 4\ncurve_points = 5\nout = \"../reports/sens\"\n\
         [sensitivity.inputs.E]\nrel = [0.8, 1.2]\n[sensitivity.inputs.d]\nrel = [0.8, 1.2]\n",
    )
    .unwrap();
    t
}

fn report(t: &Path) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["report", "--root", t.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn status(out: &str, experiment: &str, kind: &str) -> String {
    out.lines()
        .find(|l| {
            l.split_whitespace().next() == Some(experiment)
                && l.split_whitespace().nth(1) == Some(kind)
        })
        .map(|l| l.split_whitespace().skip(2).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| panic!("no line for {experiment} {kind} in:\n{out}"))
}

#[test]
fn a_new_rig_test_rebuilds_the_reports_that_use_it_and_only_those() {
    let t = project();
    let first = report(&t);
    for (e, k) in [("rig", "fit"), ("road", "fit"), ("sens", "sensitivity")] {
        assert_eq!(status(&first, e, k), "rebuilt", "{first}");
    }
    assert_eq!(
        status(&first, "sens", "fit"),
        "rebuilt",
        "sens has [parameters], so it is a fit too"
    );
    let again = report(&t);
    for (e, k) in [("rig", "fit"), ("road", "fit"), ("sens", "sensitivity")] {
        assert_eq!(status(&again, e, k), "up to date", "{again}");
    }
    let fit_json = std::fs::read(t.join("reports/rig/fit.json")).unwrap();
    // A new test lands in the outdoor campaign: a copy of a row under a new id, with
    // its own map file.
    let camp = t.join("datasets/campaigns/outdoor");
    let tests = std::fs::read_to_string(camp.join("tests.csv")).unwrap();
    let row = tests
        .lines()
        .find(|l| l.starts_with("B-road-v10-tr100,"))
        .unwrap();
    std::fs::copy(
        camp.join("maps/B-road-v10-tr100.csv"),
        camp.join("maps/B-new.csv"),
    )
    .unwrap();
    let new_row = row
        .replacen("B-road-v10-tr100,", "B-new,", 1)
        .replace("maps/B-road-v10-tr100.csv", "maps/B-new.csv");
    std::fs::write(camp.join("tests.csv"), format!("{tests}{new_row}\n")).unwrap();
    let third = report(&t);
    assert_eq!(status(&third, "road", "fit"), "rebuilt", "{third}");
    assert_eq!(status(&third, "sens", "sensitivity"), "rebuilt", "{third}");
    assert_eq!(status(&third, "rig", "fit"), "up to date", "{third}");
    assert_eq!(
        std::fs::read(t.join("reports/rig/fit.json")).unwrap(),
        fit_json,
        "the rig report was not touched"
    );
    // The road fit now counts the new test.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(t.join("reports/road/fit.json")).unwrap())
            .unwrap();
    assert_eq!(
        v["tires"]["B"]["n_data"],
        2 * 85,
        "84 tests + 1, each with a thermocouple"
    );
    // The index lists every report and links its pictures.
    let html = std::fs::read_to_string(t.join("reports/index.html")).unwrap();
    assert!(
        html.contains("<img src=\"road/friction_B.svg\"")
            && html.contains("sens/sobol_B_mu_total.svg"),
        "{html}"
    );
    let md = std::fs::read_to_string(t.join("reports/index.md")).unwrap();
    assert!(md.contains("| road | fit |") && md.contains("| sens | sensitivity |"));
    let _ = std::fs::remove_dir_all(&t);
}
