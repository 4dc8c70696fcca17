//! What a reader sees in the report pictures and pages: no negative-zero tick
//! labels, slip in %, d in mm and l in µm, legends outside the data, a flat profile
//! drawn small and titled so, the render check hidden, one wording of an open
//! profile interval, one fitted speed as written, and the cross-validation note
//! counting the data's own condition groups.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-pictures-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn atiim(args: &[&str]) {
    let r = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .env("ATIIM_PROGRESS", "plain")
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The text of every `<text …>…</text>` element of an SVG.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = t.split_once('>')?.1;
            Some(body.split_once("</text>")?.0.trim().to_string())
        })
        .collect()
}

/// A negative zero as a tick label would print it: "-0", "-0.00", "-0.0e0".
fn negative_zero(t: &str) -> bool {
    t.strip_prefix('-').is_some_and(|rest| {
        let mantissa = rest.split('e').next().unwrap_or("");
        !mantissa.is_empty() && mantissa.chars().all(|c| c == '0' || c == '.')
    })
}

#[test]
fn fit_pictures_and_pages_read_in_display_units() {
    let out = scratch("fit");
    let exp = root().join("experiments/rig-table3.toml");
    atiim(&["fit", exp.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let mut svgs = 0;
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let p = e.path();
        if p.extension().is_some_and(|x| x == "svg") {
            svgs += 1;
            let bad: Vec<String> = texts(&read(&p))
                .into_iter()
                .filter(|t| negative_zero(t))
                .collect();
            assert!(bad.is_empty(), "{}: {bad:?}", p.display());
        }
    }
    assert!(svgs >= 6, "{svgs} pictures");
    let friction = read(&out.join("friction_B.svg"));
    assert!(friction.contains("slip s (%)"), "friction_B.svg");
    // Slip is in %: the ±30 % slips of the campaign reach the axis as ±30.
    assert!(texts(&friction).iter().any(|t| t == "30"), "friction_B.svg");
    let grid = read(&out.join("residual_grid_B.svg"));
    assert!(grid.contains("slip s (%)") && grid.contains("thermocouple rows (dT_C)"));
    assert!(grid.contains("force rows (fx_N)"));
    let compare = read(&out.join("compare_B.svg"));
    // At the campaign's σ the bars hide under the markers, and the legend says so.
    assert!(
        compare.contains("measured (±σ smaller than the marker)"),
        "compare_B.svg"
    );
    assert!(read(&out.join("profile_B_d.svg")).contains("d (mm)"));
    // l is not identified on rig-table3: its profile is flat, drawn small.
    let l = read(&out.join("profile_B_l.svg"));
    assert!(l.contains("l (µm)") && l.contains("flat: the data do not determine l"));
    assert!(l.starts_with("<svg width=\"560\""), "{}", &l[..60]);
    let md = read(&out.join("report.md"));
    // The campaign holds each run's actual speed (a rig's set-point scatter, ±0.5 %
    // at 1σ), so the fitted speeds are a range about the nominal 0.06 m/s.
    let range = md
        .split_once("Fitted speeds ")
        .and_then(|(_, r)| r.split_once(" m/s:"))
        .map(|(r, _)| r.to_string())
        .expect("report.md names the fitted speeds");
    let (lo, hi) = range.split_once('–').expect("a range");
    let (lo, hi): (f64, f64) = (lo.parse().unwrap(), hi.parse().unwrap());
    assert!(
        0.057 < lo && lo < 0.06 && 0.06 < hi && hi < 0.063,
        "{range}"
    );
    assert!(md.contains("[open below, open above]") && !md.contains("[…, …]"));
    // tire B's d (the re-synthesized campaign's fit; truth 7.5 mm) in mm, 5 digits
    assert!(md.contains("0.0075199 (7.5199 mm)"), "report.md");
    let html = read(&out.join("report.html"));
    assert!(
        html.contains("<p id=\"render-check\" hidden>"),
        "report.html"
    );
    // the same short range as report.md (not six digits of a padded value)
    assert!(
        html.contains(&format!("Fitted speeds {range} m/s")) && !html.contains("0.060000"),
        "report.html: fitted speeds {range}"
    );
    assert!(html.contains("force tests have wet contact at the fitted inputs"));
    assert!(html.contains("Not identified: l"), "report.html");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn plan_picture_reads_in_percent_with_whole_test_counts() {
    let out = scratch("plan");
    let exp = root().join("experiments/rig-table3.toml");
    atiim(&[
        "plan",
        exp.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let t = texts(&read(&out.join("plan_stderr.svg")));
    assert!(t.iter().any(|s| s == "10 %"), "{t:?}");
    // Whole test counts on the x axis (30 tests: 10 per tire), never "5.0".
    assert!(
        t.iter().any(|s| s == "5") && !t.iter().any(|s| s == "5.0"),
        "{t:?}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// A copy of rig-table3 with only the tests of one condition group (tire B, 4 kN,
/// ice −1 °C), the maps linked.
fn one_group_campaign(dst: &Path) -> PathBuf {
    let src = root().join("datasets/campaigns/rig-table3");
    std::fs::create_dir_all(dst).unwrap();
    let compounds = root().join("datasets/materials/compounds.toml");
    let toml: String = read(&src.join("campaign.toml"))
        .lines()
        .map(|l| {
            if l.starts_with("compounds") {
                format!("compounds = \"{}\"", compounds.display())
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(dst.join("campaign.toml"), toml + "\n").unwrap();
    let csv = read(&src.join("tests.csv"));
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert_eq!(header.split(',').nth(14), Some("condition"), "{header}");
    let mut out = vec![header.to_string()];
    out.extend(
        lines
            .filter(|l| {
                let c: Vec<&str> = l.split(',').collect();
                // by condition group, not by load and ice temperature: the campaign
                // holds each run's actual set-points (4003.6 N, −1.07 °C, …)
                c[1] == "B" && c[14] == "c3"
            })
            .map(str::to_string),
    );
    assert!(out.len() > 5, "{} rows", out.len());
    std::fs::write(dst.join("tests.csv"), out.join("\n") + "\n").unwrap();
    let _ = std::fs::remove_file(dst.join("maps"));
    std::os::unix::fs::symlink(src.join("maps"), dst.join("maps")).unwrap();
    dst.to_path_buf()
}

#[test]
fn the_cross_validation_note_counts_the_one_condition_group() {
    let dir = scratch("cv");
    let camp = one_group_campaign(&dir.join("campaign"));
    let mut files = Vec::new();
    for (name, free) in [("d-only", vec!["d"]), ("f-and-d", vec!["f", "d"])] {
        let mut t = format!(
            "name = \"{name}\"\ncampaign = \"{}\"\ntires = [\"B\"]\nout = \"out-{name}\"\n\n[model]\nthermal = \"plane-source\"\nmu_s = 0.1\nbeta = 1.0\n",
            camp.display()
        );
        for (p, init, min, max) in [
            ("f", 0.1, 1e-3, 1.0),
            ("d", 3e-3, 1e-5, 5e-2),
            ("gradz", 0.6, 0.05, 1.5),
            ("l", 2e-5, 5e-7, 5e-5),
        ] {
            if free.contains(&p) {
                t += &format!("[parameters.{p}]\ninit = {init}\nmin = {min}\nmax = {max}\n");
            } else {
                t += &format!("[parameters.{p}]\ninit = {init}\nvary = false\n");
            }
        }
        t += "\n[fit]\nmultistart = 1\nseed = 1\nprofiles = false\n";
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, t).unwrap();
        files.push(p);
    }
    let out = dir.join("cmp");
    atiim(&[
        "compare",
        files[0].to_str().unwrap(),
        files[1].to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let md = read(&out.join("compare.md"));
    assert!(
        md.contains("— (one condition group: nothing to hold out"),
        "{md}"
    );
    assert!(!md.contains("condition group(s)"), "{md}");
    let svg = read(&out.join("compare_B.svg"));
    assert!(svg.contains("slip s (%)"), "compare_B.svg");
    let _ = std::fs::remove_dir_all(&dir);
}
