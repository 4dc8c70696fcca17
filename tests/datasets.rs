//! The shipped data: the paper's numbers as transcribed, and the two synthetic
//! campaigns as their designs describe them.

use atiim::io::{campaign, compounds};
use atiim::model::inputs::Param;
use atiim::model::materials::ZERO_CELSIUS_K;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn compounds_hold_table1() {
    // Mousavi & Sandu (2020) Table 1, at −1 °C: (c_p, E, ρ), k = 0.3 for all.
    let c = compounds::read(&root().join("datasets/materials/compounds.toml")).unwrap();
    for (tire, cp, e, rho) in [
        ("B", 1871.0, 3.3783e6, 1103.0),
        ("C", 2126.0, 4.1909e6, 1094.0),
        ("G", 2242.0, 6.1419e6, 1137.0),
    ] {
        let t = &c.tires[tire];
        let (r, _) = t.compound.at(ZERO_CELSIUS_K - 1.0);
        assert_eq!(
            (r.specific_heat, r.youngs_modulus, r.density, r.conductivity),
            (cp, e, rho, 0.3),
            "tire {tire}"
        );
        assert_eq!(
            (t.roughness.gradz, t.roughness.l),
            (Some(0.35), Some(6.5e-6))
        );
    }
}

#[test]
fn table2_is_as_printed() {
    let text = std::fs::read_to_string(root().join("datasets/paper/table2_braking.csv")).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(
        rows[0],
        "tire,mu_visc,mu_dry,mu_total,dT_wet_C,wet_area_m2,contact_area_m2"
    );
    assert_eq!(rows[1], "B,0.21,0.28,0.28,1.1,0.00388,0.0257");
    assert_eq!(rows.len(), 4);
}

#[test]
fn shipped_campaigns_load_clean_and_match_their_designs() {
    // rig-table3: Table 3 — 3 tires × 3 conditions × (1 free rolling + 7 slips × 2
    // modes), the −1 °C condition run twice (replicates r1, r2) = 180 tests, all set
    // to 0.06 m/s, synthesized as a rig's data under the point source (docs/model.md
    // §3b) and the brush observation: each run at its actual set-point (load ±1 %,
    // speed ±0.5 %, temperatures ±0.2 K, slip ±0.1 %) with the set-point in the
    // `nominal_*` columns. Wet only on the −1 °C ice and from 8 % slip on (the rise is
    // linear in |s|: 2 of 3 tires' worth of 1 K needs several percent), never on the
    // −10 °C ice, which would need a 10 K rise.
    let (rig, p) = campaign::load(&root().join("datasets/campaigns/rig-table3"), true);
    // Its tests are at −10, −5 and about −1 °C while each shipped compound has one
    // property row (at −1 °C): one warning for the three tires that the tread
    // temperature has no effect, nothing else. How many tests per tire are off −1 °C
    // depends on the drawn set-point scatter (a −1 °C run is off by up to 0.2 K), so
    // the counts are checked as "at least the 40 tests of the two cold conditions, of
    // 60".
    assert!(!p.has_errors(), "{:?}", p.0);
    assert_eq!(p.warnings().count(), 1, "{:?}", p.0);
    let w = &p.warnings().next().unwrap().message;
    assert!(
        w.starts_with("tires B, C, G: ")
            && w.contains("tests are at tire_temp_C -10.")
            && w.contains("(first at lines 2, 17, 32), but compounds B, C, G")
            && w.contains("each have one property row (at -1 °C)"),
        "{w}"
    );
    let counts: Vec<usize> = w["tires B, C, G: ".len()..]
        .split(" tests are")
        .next()
        .unwrap()
        .split(", ")
        .map(|c| {
            let (n, of) = c.split_once(" of ").unwrap();
            assert_eq!(of, "60", "{w}");
            n.parse().unwrap()
        })
        .collect();
    assert_eq!(counts.len(), 3, "{w}");
    assert!(counts.iter().all(|&n| (40..=60).contains(&n)), "{w}");
    let rig = rig.unwrap();
    assert!(rig.meta.synthetic);
    assert_eq!(rig.tests.len(), 180);
    assert!(rig.tests.iter().all(|t| t.nominal.speed == Some(0.06)
        // the speed's scatter is Gaussian with σ 0.5 %: within 4 σ
        && (t.speed / 0.06 - 1.0).abs() <= 4.0 * 0.005
        && t.dt_meas.is_some()));
    let replicates = rig.tests.iter().filter(|t| t.id.ends_with("-r2")).count();
    assert_eq!(replicates, 45, "the c3 condition of each tire twice");
    let d = &rig.meta.description;
    let wet = d
        .split("Wet contact at the true parameters in ")
        .nth(1)
        .unwrap_or_else(|| panic!("{d}"));
    let (count, wet) = wet
        .split_once(" of 180 tests: ")
        .unwrap_or_else(|| panic!("{d}"));
    let ids: Vec<&str> = wet.trim_end_matches('.').split(", ").collect();
    assert_eq!(ids.len(), count.parse::<usize>().unwrap(), "{d}");
    assert!(!ids.is_empty(), "{d}");
    for id in &ids {
        let t = rig.tests.iter().find(|t| t.id == *id).unwrap();
        // the set-points (the nominal ice temperature and the id's slip in ‰), not
        // the drawn actual values (slip σ 0.1 % about 8 %)
        let set_slip: u32 = id.split('-').nth(3).unwrap()[2..5].parse().unwrap();
        assert!(t.nominal.ice_temp_c == Some(-1.0) && set_slip >= 80, "{id}");
    }
    let toml = std::fs::read_to_string(root().join("datasets/campaigns/rig-table3/campaign.toml"))
        .unwrap();
    assert!(toml.contains("thermal = \"point-source\""));
    // The truth's f and d are the Table 2 fit's order (datasets/designs/rig-table3.toml).
    assert_eq!(rig.meta.truth["B"][&Param::D], 7.5e-3);
    // outdoor: 3 tires × (3 road speeds × 11 + 2 × 2 speeds × 6 + 3 slow speeds × 9)
    // = 252 tests, with
    // wet contact in some (the description lists them).
    let (out, p) = campaign::load(&root().join("datasets/campaigns/outdoor"), true);
    assert!(!p.has_errors(), "{:?}", p.0);
    let out = out.unwrap();
    assert_eq!(out.tests.len(), 252);
    assert!(out
        .meta
        .description
        .contains("Wet contact at the true parameters in"));
    assert_eq!(out.meta.truth["B"][&Param::D], 1.3e-3);
    let toml =
        std::fs::read_to_string(root().join("datasets/campaigns/outdoor/campaign.toml")).unwrap();
    assert!(
        toml.contains("thermal = \"plane-source\""),
        "road speeds: §3"
    );
    // The Parquet copy holds the same table polars builds from tests.csv.
    let pq = std::fs::File::open(root().join("datasets/campaigns/outdoor/tests.parquet")).unwrap();
    use polars::prelude::SerReader;
    let df = polars::prelude::ParquetReader::new(pq).finish().unwrap();
    assert!(
        df.equals_missing(&out.table),
        "tests.parquet differs from tests.csv"
    );
}
