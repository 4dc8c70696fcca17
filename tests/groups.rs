//! Issue 30: conditions grouped by set-point. The shipped brush campaign (8
//! conditions × 19 tests) with every run's load jittered by up to ±1 %, its speed by
//! ±0.5 % and its temperatures by ±0.2 K groups back into the design's 8
//! conditions, titled with at most four significant digits — in the library and
//! in the fit report's panels; `condition` labels and `nominal_*` columns decide
//! where given; and the fit report's largest-residuals table has residuals.csv's
//! numbers.

mod common;

use atiim::io::conditions::{ConditionGroups, GroupSettings};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-groups-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The brush campaign copied to `dir/campaign` (compounds by absolute path), its
/// tests.csv rows passed through `edit` (header, row cells) → new row cells, with
/// `extra` columns appended to the header.
fn campaign(dir: &Path, extra: &[&str], edit: impl Fn(usize, &mut Vec<String>)) -> PathBuf {
    let c = dir.join("campaign");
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
    let _ = std::fs::remove_file(c.join("tests.parquet"));
    let text = std::fs::read_to_string(c.join("tests.csv")).unwrap();
    let mut lines = text.lines();
    let mut out = String::from(lines.next().unwrap());
    for e in extra {
        out.push(',');
        out.push_str(e);
    }
    out.push('\n');
    for (k, l) in lines.enumerate() {
        let mut cells: Vec<String> = l.split(',').map(str::to_string).collect();
        edit(k, &mut cells);
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    std::fs::write(c.join("tests.csv"), out).unwrap();
    c
}

// tests.csv's columns in the brush campaign
const LOAD: usize = 3;
const TIRE_T: usize = 5;
const ICE_T: usize = 6;
const SPEED: usize = 7;

/// A deterministic jitter in [−1, 1] for row k (not symmetric: the groups' means
/// are not the design's values to the digit).
fn u(k: usize, salt: f64) -> f64 {
    (1.7 * k as f64 + salt).sin()
}

/// Load ±1 %, speed ±0.5 %, tread and ice temperature ±0.2 K.
fn jitter(k: usize, c: &mut [String]) {
    let f = |s: &str| s.parse::<f64>().unwrap();
    c[LOAD] = format!("{}", f(&c[LOAD]) * (1.0 + 0.01 * u(k, 0.0)));
    c[SPEED] = format!("{}", f(&c[SPEED]) * (1.0 + 0.005 * u(k, 1.0)));
    c[TIRE_T] = format!("{}", f(&c[TIRE_T]) + 0.2 * u(k, 2.0));
    c[ICE_T] = format!("{}", f(&c[ICE_T]) + 0.2 * u(k, 3.0));
}

/// The design's condition of each test id: (load, speed, ice) as the shipped file
/// has them.
fn design() -> BTreeMap<String, (String, String, String)> {
    let text = std::fs::read_to_string(root().join("datasets/campaigns/brush/tests.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (
                c[0].to_string(),
                (c[LOAD].into(), c[SPEED].into(), c[ICE_T].into()),
            )
        })
        .collect()
}

/// Significant digits of each number in a title ("5.6 kN, 0.06 m/s, −10 °C ice" →
/// [2, 1, 2]).
fn digits(title: &str) -> Vec<usize> {
    title
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter(|s| s.chars().any(|c| c.is_ascii_digit()))
        .map(|s| {
            let d: String = s.chars().filter(char::is_ascii_digit).collect();
            let d = d.trim_start_matches('0');
            if s.contains('.') {
                d.len()
            } else {
                d.trim_end_matches('0').len().max(1)
            }
        })
        .collect()
}

fn load(dir: &Path) -> atiim::io::campaign::Campaign {
    let (c, p) = atiim::io::campaign::load(dir, false);
    c.unwrap_or_else(|| panic!("{:?}", p.0))
}

#[test]
fn jittered_set_points_group_into_the_design_s_conditions() {
    let dir = scratch("jitter");
    let c = load(&campaign(&dir, &[], |k, c| jitter(k, c)));
    let g = ConditionGroups::of_campaigns(std::slice::from_ref(&c), &GroupSettings::DEFAULT);
    // The design: 2 loads × 2 speeds × 2 ice temperatures, one inflation per load.
    assert_eq!(g.groups.len(), 8, "{:#?}", g.groups);
    let design = design();
    for grp in &g.groups {
        // every member of a group is of one design condition, and all 19 of it are there
        let conds: std::collections::BTreeSet<_> = grp.tests.iter().map(|t| &design[t]).collect();
        assert_eq!(conds.len(), 1, "{}: {conds:?}", grp.title);
        assert_eq!(grp.tests.len(), 19, "{}", grp.title);
        let (l, v, ice) = conds.into_iter().next().unwrap();
        // the nominal (the members' mean) within the jitter of the design value
        let close = |x: f64, want: &str, tol: f64| (x - want.parse::<f64>().unwrap()).abs() <= tol;
        assert!(
            close(grp.nominal.load, l, 0.01 * 5600.0),
            "{}: {}",
            grp.title,
            grp.nominal.load
        );
        assert!(close(grp.nominal.speed, v, 0.005 * 0.3), "{}", grp.title);
        assert!(close(grp.nominal.ice_temp_c, ice, 0.2), "{}", grp.title);
        // ≤ 4 significant digits in every number of the title (kN, m/s, °C, kPa)
        assert!(
            digits(&grp.title).iter().all(|&d| d <= 4),
            "{}: {:?}",
            grp.title,
            digits(&grp.title)
        );
        assert!(grp.title.contains(" kN, ") && grp.title.contains(" °C ice"));
    }
    // The lead's hook: one index per test, 8 distinct, in order of first appearance.
    let tests: Vec<&atiim::io::campaign::TestPoint> = c.tests.iter().collect();
    let idx = atiim::io::conditions::group_indices(&tests, &GroupSettings::DEFAULT);
    assert_eq!(idx.len(), 152);
    assert_eq!(idx[0], 0);
    let mut firsts = Vec::new();
    for &i in &idx {
        if !firsts.contains(&i) {
            firsts.push(i);
        }
    }
    assert_eq!(firsts, (0..8).collect::<Vec<_>>());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn condition_labels_and_nominal_columns_decide() {
    let dir = scratch("labels");
    let design = design();
    // Label every test by its design condition, except that 4 kN at 0.06 m/s on both
    // ices share the label `slow-light` (2 design conditions → 1 group, whatever
    // their values); the 5.6 kN, 0.3 m/s, −3 °C tests record their set-point.
    let ids: Vec<String> = design.keys().cloned().collect();
    let text = std::fs::read_to_string(root().join("datasets/campaigns/brush/tests.csv")).unwrap();
    let order: Vec<String> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    assert_eq!(ids.len(), order.len());
    let c = load(&campaign(
        &dir,
        &[
            "condition",
            "nominal_load_N",
            "nominal_speed_mps",
            "nominal_inflation_kPa",
            "nominal_tire_temp_C",
            "nominal_ice_temp_C",
        ],
        |k, cells| {
            let (l, v, ice) = design[&order[k]].clone();
            jitter(k, cells);
            let label = if l == "4000" && v == "0.06" {
                "slow-light".to_string()
            } else {
                format!("L{l}-V{v}-I{ice}")
            };
            cells.push(label);
            if l == "5600" && v == "0.3" && ice == "-3" {
                cells.extend(["5600", "0.3", "193", "-1", "-3"].map(String::from));
            } else {
                cells.extend(std::iter::repeat_n(String::new(), 5));
            }
        },
    ));
    let g = ConditionGroups::of_campaigns(std::slice::from_ref(&c), &GroupSettings::DEFAULT);
    assert_eq!(g.groups.len(), 7, "{:#?}", g.groups);
    let slow = g
        .groups
        .iter()
        .find(|x| x.label.as_deref() == Some("slow-light"))
        .unwrap();
    assert_eq!(slow.tests.len(), 38);
    assert!(slow.title.starts_with("slow-light: "), "{}", slow.title);
    // its ice nominal is the mean of −10 and −3 °C runs (19 each, jittered ±0.2 K)
    assert!(
        (slow.nominal.ice_temp_c + 6.5).abs() <= 0.2,
        "{}",
        slow.nominal.ice_temp_c
    );
    // the recorded set-point is the title, to the digit, though the runs jitter
    let rec = g.group_of("B-heavy-mild-v0.3-br010").unwrap();
    // (the inflation, 193 kPa at 5.6 kN and 144.8 kPa at 4 kN, differs between
    // groups and is named; the tread temperature, −1 °C ± 0.2 K everywhere, is not)
    assert_eq!(
        rec.title,
        "L5600-V0.3-I-3: 5.6 kN, 0.3 m/s, −3 °C ice, 193 kPa"
    );
    assert_eq!(rec.nominal.load, 5600.0);
    // a bad nominal cell is an error naming the column and the line
    let bad = scratch("labels-bad");
    let cdir = campaign(&bad, &["nominal_speed_mps"], |k, cells| {
        cells.push(if k == 4 { "-1".into() } else { String::new() })
    });
    let (none, p) = atiim::io::campaign::load(&cdir, false);
    assert!(none.is_none());
    let msg: Vec<String> = p.errors().map(ToString::to_string).collect();
    assert!(
        msg.iter()
            .any(|m| m.contains("tests.csv:6:") && m.contains("nominal_speed_mps = `-1`")),
        "{msg:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&bad);
}

/// `atiim fit` of d and k_t (the rest at the campaign's truth) on `camp`.
fn fit(dir: &Path, camp: &Path) -> PathBuf {
    let exp = dir.join("exp.toml");
    std::fs::write(
        &exp,
        format!(
            "name = \"groups\"\ncampaign = {:?}\nout = {:?}\n[model]\nfilm = \"approx\"\nthermal = \"plane-source\"\nmu_s = 0.1\nobservation = \"brush\"\n\
             [parameters.f]\ninit = 0.3\nvary = false\n[parameters.gradz]\ninit = 0.35\nvary = false\n[parameters.l]\ninit = 6.5e-6\nvary = false\n\
             [parameters.f_rr]\ninit = 1.5e-2\nvary = false\n[parameters.d]\ninit = 1.5e-3\nmin = 1e-5\nmax = 5e-2\n[parameters.k_t]\ninit = 3e7\nmin = 1e6\nmax = 1e9\n\
             [fit]\nmultistart = 1\nseed = 1\nprofiles = false\n",
            camp.display().to_string(),
            dir.join("report").display().to_string()
        ),
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["fit", exp.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    dir.join("report")
}

/// The text of every `<text>` element of an SVG.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|s| {
            let body = s.split_once('>')?.1;
            Some(body.split("</text>").next()?.trim().to_string())
        })
        .collect()
}

#[test]
fn the_fit_report_draws_one_panel_per_group_and_lists_the_largest_residuals() {
    let dir = scratch("report");
    let camp = campaign(&dir, &[], |k, c| jitter(k, c));
    let report = fit(&dir, &camp);
    let c = load(&camp);
    let g = ConditionGroups::of_campaigns(std::slice::from_ref(&c), &GroupSettings::DEFAULT);
    let titles: Vec<&str> = g.groups.iter().map(|x| x.title.as_str()).collect();
    // compare_B.svg: one panel per group, captioned by its title (8, not 152)
    let svg = std::fs::read_to_string(report.join("compare_B.svg")).unwrap();
    let captions: Vec<String> = svg_texts(&svg)
        .into_iter()
        .filter(|t| t.contains(" kN, "))
        .collect();
    assert_eq!(captions.len(), 8, "{captions:?}");
    for t in &titles {
        assert_eq!(captions.iter().filter(|c| c == t).count(), 1, "{t}");
    }
    // friction_B.svg: a measured and a model series per group in the legend
    let svg = std::fs::read_to_string(report.join("friction_B.svg")).unwrap();
    let legend: Vec<String> = svg_texts(&svg)
        .into_iter()
        .filter(|t| t.contains(" kN, "))
        .collect();
    assert_eq!(legend.len(), 16, "{legend:?}");
    assert!(titles
        .iter()
        .all(|t| legend.contains(&format!("measured, {t}"))));

    // The largest-residuals table of report.md against residuals.csv.
    let csv = std::fs::read_to_string(report.join("residuals.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let num = |r: &Vec<String>, n: &str| r[col(n)].parse::<f64>().unwrap();
    let mut by_z: Vec<&Vec<String>> = rows.iter().collect();
    by_z.sort_by(|a, b| {
        num(b, "residual")
            .abs()
            .total_cmp(&num(a, "residual").abs())
    });
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    let section = md
        .split("## Largest residuals")
        .nth(1)
        .expect("a Largest residuals section")
        .split("\n## ")
        .next()
        .unwrap();
    let table: Vec<Vec<String>> = section
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| test_id"))
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    assert_eq!(table.len(), 10, "{section}");
    for (t, want) in table.iter().zip(&by_z) {
        // the same row, in the order of |z| (ties aside: the |z| must match)
        let r = rows
            .iter()
            .find(|r| r[col("test_id")] == t[0] && r[col("quantity")] == t[3])
            .unwrap_or_else(|| panic!("{t:?} not in residuals.csv"));
        assert_eq!(t[1], r[col("tire")]);
        assert_eq!(t[2], r[col("mode")]);
        // five significant digits: 1e-4 relative; z at three decimals: 5e-4
        for (k, name) in [(4, "slip"), (5, "measured"), (6, "predicted"), (7, "sigma")] {
            let shown: f64 = t[k].parse().unwrap();
            let v = num(r, name);
            assert!(
                (shown - v).abs() <= 1e-4 * v.abs(),
                "{name}: {shown} vs {v}"
            );
        }
        let z: f64 = t[8].parse().unwrap();
        assert!((z - num(r, "residual")).abs() <= 5e-4, "{z} vs {:?}", r);
        assert!(
            (z.abs() - num(want, "residual").abs()).abs() <= 5e-4,
            "not the largest |z|: {z} vs {}",
            num(want, "residual")
        );
    }
    // and report.html carries the same table
    let html = std::fs::read_to_string(report.join("report.html")).unwrap();
    assert!(html.contains("<h2>Largest residuals</h2>"));
    assert!(html.contains(&format!("<td>{}</td>", table[0][0])));
    let _ = std::fs::remove_dir_all(&dir);
}
