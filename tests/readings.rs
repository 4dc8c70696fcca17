//! The two readings of Eq. 1 (docs/model.md §3, §3b) on the evidence: the paper's
//! Table 2 reproduced by a fit under the point source and missed under the plane
//! source, and `atiim compare` telling the readings apart on a campaign with
//! thermocouple rows synthesized under either.

mod common;
use atiim::table2::{Quantity, Table2Fit};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-readings-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn atiim(args: &[&str]) -> std::process::Output {
    let r = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .current_dir(root())
        .env("ATIIM_PROGRESS", "plain")
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "atiim {args:?}: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    r
}

#[test]
fn paper_table2_is_reproduced_by_the_point_source_fit_and_missed_by_the_plane_source() {
    // The bands (the report states them): μ_dry and μ_total within ±0.04,
    // μ_visc ±0.07 (its level is set by the roughness the paper fixes), ΔT_wet
    // ±0.15 K, the wet area within ±30 % of the paper's; the orderings μ_dry B < C < G,
    // μ_visc B > C > G and the largest wet area G's. Read back from table2_fit.json
    // into the types that wrote it.
    let out = scratch("table2");
    let o = out.display().to_string();
    let r = atiim(&["paper-table2", "--out", &o]);
    let stdout = String::from_utf8_lossy(&r.stdout);
    let fits: Vec<Table2Fit> =
        serde_json::from_str(&std::fs::read_to_string(out.join("table2_fit.json")).unwrap())
            .unwrap();
    assert_eq!(fits.len(), 2);
    let (point, plane) = (&fits[0], &fits[1]);
    assert_eq!(point.reading, "point-source");
    assert_eq!(plane.reading, "plane-source");
    assert!(point.success, "{}", point.status);
    // The fitted values: f and d identified, the slip inside Table 3's braking 2–15 %.
    assert!(point.f.not_identifiable.is_none() && point.d_m.not_identifiable.is_none());
    assert!(point.f.stderr.is_some() && point.d_m.stderr.is_some());
    assert!((-0.15..=-0.02).contains(&point.slip), "slip {}", point.slip);
    assert!(point.slip_interval.0 <= point.slip && point.slip <= point.slip_interval.1);
    for c in &point.compared {
        let m = c
            .model
            .unwrap_or_else(|| panic!("{} {:?} undefined", c.tire, c.quantity));
        let band = match c.quantity {
            Quantity::MuDry | Quantity::MuTotal => 0.04,
            Quantity::MuVisc => 0.07,
            Quantity::DtWet => 0.15,
            Quantity::WetArea => 0.3 * c.paper,
        };
        assert!(
            (m - c.paper).abs() <= band,
            "{} {:?}: {m} vs the paper's {} (band {band})",
            c.tire,
            c.quantity,
            c.paper
        );
    }
    let val = |f: &Table2Fit, t: &str, q| f.model(t, q).unwrap();
    for (q, up) in [(Quantity::MuDry, true), (Quantity::MuVisc, false)] {
        let (b, c, g) = (val(point, "B", q), val(point, "C", q), val(point, "G", q));
        assert!(
            if up { b < c && c < g } else { b > c && c > g },
            "{q:?}: B {b}, C {c}, G {g}"
        );
        assert!(point.ordering(q).reproduced);
    }
    let wet = |t| val(point, t, Quantity::WetArea);
    assert!(
        wet("G") > wet("B") && wet("G") > wet("C"),
        "largest wet area G's"
    );
    // The plane source beside it: no wet cell at the rig, so μ_visc and ΔT_wet are
    // undefined, f enters nothing, and its μ_dry runs B > C > G: the misses named.
    assert!(plane
        .compared
        .iter()
        .filter(|c| c.quantity == Quantity::WetArea)
        .all(|c| c.model == Some(0.0)));
    assert!(plane.f.not_identifiable.is_some());
    let dry = |t| val(plane, t, Quantity::MuDry);
    assert!(dry("B") > dry("C") && dry("C") > dry("G"));
    assert!(!plane.ordering(Quantity::MuDry).reproduced);
    let md = std::fs::read_to_string(out.join("table2.md")).unwrap();
    assert!(md.contains("### What `plane-source` cannot reach"), "{md}");
    assert!(md.contains("B area of wet region (m²): 0.00000 against the paper's 0.00388"));
    assert!(
        md.contains("### What `point-source` cannot reach\n\nEvery number lies within its band.")
    );
    assert!(stdout.contains("point-source: slip"), "{stdout}");
    for f in [
        "table2_comparison.csv",
        "table2_comparison.parquet",
        "slip_profile.csv",
        "slip_profile.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// An experiment on `campaign` for tire B fitting f, d, ∇z and l under `reading`.
fn experiment(dir: &Path, campaign: &Path, reading: &str) -> PathBuf {
    let text = format!(
        "name = \"{reading}\"\ncampaign = {:?}\ntires = [\"B\"]\nout = \"out-{reading}\"\n\n\
         [model]\nthermal = \"{reading}\"\n\n\
         [parameters.f]\ninit = 0.01\nmin = 1e-4\nmax = 1.0\n\
         [parameters.d]\ninit = 3e-3\nmin = 1e-5\nmax = 5e-2\n\
         [parameters.gradz]\ninit = 0.6\nmin = 0.05\nmax = 1.5\n\
         [parameters.l]\ninit = 2e-5\nmin = 5e-7\nmax = 5e-5\n\n\
         [fit]\nmultistart = 2\nseed = 1\nprofiles = false\n",
        campaign.display().to_string()
    );
    let p = dir.join(format!("{reading}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// `atiim compare` of the two readings on a campaign synthesized under `truth`:
/// compare.json.
fn compare_on(truth: &str) -> Value {
    let dir = scratch(&format!("cmp-{truth}"));
    let camp = common::synth_rig(&dir, truth, &[]);
    let a = experiment(&dir, &camp, "point-source");
    let b = experiment(&dir, &camp, "plane-source");
    let out = dir.join("cmp");
    atiim(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    v
}

#[test]
fn compare_ranks_the_point_source_first_on_data_made_with_it() {
    // Thermocouple rows and forces of rig-table3 synthesized under the point source:
    // the plane source predicts rises three to five times smaller and no wet cell, so
    // its χ² is far larger, and AICc and the leave-one-condition-out CV both rank the
    // reading the data were made with first.
    let c = compare_on("point-source");
    for crit in ["aicc", "cv_rms"] {
        assert_eq!(
            c["ranked_first"]["tires"]["B"][crit], "point-source",
            "{crit}: {}",
            c["ranked_first"]
        );
    }
    let t = &c["tires"]["B"];
    assert!(t["plane-source"]["chi2"].as_f64() > t["point-source"]["chi2"].as_f64());
}

#[test]
fn compare_ranks_the_plane_source_first_on_data_made_with_it() {
    // The other way round: the same design synthesized under the plane source.
    let c = compare_on("plane-source");
    for crit in ["aicc", "cv_rms"] {
        assert_eq!(
            c["ranked_first"]["tires"]["B"][crit], "plane-source",
            "{crit}: {}",
            c["ranked_first"]
        );
    }
}
