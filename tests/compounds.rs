//! The compounds page (issue 21, "compounds side by side"): `atiim report` makes the
//! predict report of every fit of two tires or more, beside the fit's out; its table
//! holds each tire's fitted value, standard error and intervals as fit.json has
//! them (to the digits shown), the index links it, a second run calls it up to date
//! and a changed experiment rebuilds it. A small project in a temporary folder: tires
//! B and C of the shipped synthetic rig-table3 campaign, l held (under the default
//! brush observation, as the campaign was made, k_t and f_rr are fitted too); and a
//! one-tire experiment, which gets no compounds page.

use atiim::calibrate::record::FitRecord;
use atiim::model::inputs::Param;
use atiim::report::predict::shown;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn experiment(name: &str, tires: &str) -> String {
    let camp = root().join("datasets/campaigns/rig-table3");
    format!(
        "name = \"{name}\"\ncampaign = {:?}\ntires = {tires}\nout = \"../reports/{name}\"\n\n\
         [model]\nfilm = \"approx\"\nthermal = \"point-source\"\nmu_s = 0.1\nbeta = 1.0\n\n\
         [parameters.f]\ninit = 0.01\nmin = 1e-4\nmax = 1.0\n\
         [parameters.d]\ninit = 3e-3\nmin = 1e-5\nmax = 5e-2\n\
         [parameters.gradz]\ninit = 0.6\nmin = 0.05\nmax = 1.5\n\
         [parameters.l]\nvary = false\ninit = 6.5e-6\n\n\
         [fit]\nmultistart = 1\nseed = 1\n",
        camp.display().to_string()
    )
}

fn project() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("atiim-compounds-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("experiments")).unwrap();
    std::fs::write(
        dir.join("experiments/two.toml"),
        experiment("two", "[\"B\", \"C\"]"),
    )
    .unwrap();
    std::fs::write(
        dir.join("experiments/one.toml"),
        experiment("one", "[\"B\"]"),
    )
    .unwrap();
    dir
}

/// `atiim report --root DIR`: (exit code, summary lines "name kind done").
fn report(dir: &Path) -> (i32, Vec<String>) {
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["report", "--root"])
        .arg(dir)
        .output()
        .unwrap();
    let lines = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
        .collect();
    if !out.status.success() {
        eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    }
    (out.status.code().unwrap_or(-1), lines)
}

/// The compounds table of predict.md: its header's tires, and per input (the row's
/// first cell) its cells.
fn compounds_table(md: &str) -> (Vec<String>, Vec<(String, Vec<String>)>) {
    let section = md
        .split("## Compounds side by side")
        .nth(1)
        .expect("a compounds section");
    let rows: Vec<Vec<String>> = section
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            l.trim()
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    let tires = rows[0][1..]
        .iter()
        .map(|h| h.trim_start_matches("tire ").to_string())
        .collect();
    let body = rows[2..]
        .iter()
        .map(|r| (r[0].clone(), r[1..].to_vec()))
        .collect();
    (tires, body)
}

#[test]
fn report_makes_the_compounds_page_with_the_fits_numbers_and_keeps_it_up_to_date() {
    let dir = project();
    let (code, lines) = report(&dir);
    assert_eq!(code, 0, "{lines:?}");
    assert!(
        lines.contains(&"two compounds rebuilt".to_string()),
        "{lines:?}"
    );
    // one tire: nothing to set side by side
    assert!(
        !lines.iter().any(|l| l.starts_with("one predict")),
        "{lines:?}"
    );
    assert!(!dir.join("reports/one-predict").exists());

    let page = dir.join("reports/two-predict");
    let md = std::fs::read_to_string(page.join("predict.md")).unwrap();
    assert!(md.starts_with("# Compounds side by side: two\n"), "{md}");
    // the table first, then the curves and the held conditions
    let at = |s: &str| md.find(s).unwrap_or_else(|| panic!("{s} missing"));
    assert!(at("## Compounds side by side") < at("![predict.svg]"));
    assert!(at("![predict.svg]") < at("## Held conditions"));
    let fit: FitRecord =
        serde_json::from_str(&std::fs::read_to_string(dir.join("reports/two/fit.json")).unwrap())
            .unwrap();
    let (tires, rows) = compounds_table(&md);
    assert_eq!(tires, vec!["B", "C"]);
    let labels: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(
        labels,
        vec!["f", "d (mm)", "gradz", "k_t (N/m3)", "f_rr", "status"],
        "{md}"
    );
    let free = [Param::F, Param::D, Param::Gradz, Param::KT, Param::FRr];
    for (param, (label, cells)) in free.into_iter().zip(&rows) {
        for (tire, cell) in tires.iter().zip(cells) {
            let r = &fit.tires[tire].params[param.name()];
            let v = |x: f64| shown(param, x);
            if r.identifiable == Some(false) {
                // no ± or interval for an input the data do not determine: the reason
                let want = format!("**{}** — not identified: ", v(r.value));
                assert!(cell.starts_with(&want), "{tire} {label}: {cell}");
                assert!(!cell.contains("Wald"), "{tire} {label}: {cell}");
                continue;
            }
            let want = format!("**{}** ± {}", v(r.value), v(r.stderr.unwrap()));
            assert!(
                cell.starts_with(&want),
                "{tire} {label}: {cell} (want {want})"
            );
            let [a, b] = r.ci95.unwrap();
            let wald = format!("Wald [{}, {}]", v(a), v(b));
            assert!(cell.contains(&wald), "{tire} {label}: {cell} (want {wald})");
            if let Some([Some(a), Some(b)]) = r.profile_ci95 {
                let profile = format!("profile [{}, {}]", v(a), v(b));
                assert!(cell.contains(&profile), "{tire} {label}: {cell}");
            }
            let truth = format!("truth {}", v(r.truth.unwrap()));
            assert!(cell.contains(&truth), "{tire} {label}: {cell}");
            if r.identifiable == Some(false) {
                assert!(cell.contains("not identified: "), "{tire} {label}: {cell}");
            }
        }
    }
    // d in mm: 7.5 mm, not 0.0075 m
    assert!(rows[1].1[0].starts_with("**7.5"), "{}", rows[1].1[0]);
    let html = std::fs::read_to_string(page.join("predict.html")).unwrap();
    assert!(html.contains("<title>Compounds side by side: two</title>"));
    assert!(
        html.contains("<br>Wald ["),
        "a cell's lines are line breaks"
    );
    assert!(page.join("inputs-predict.json").is_file());

    // the index links the page, the kind called compounds
    let index = std::fs::read_to_string(dir.join("reports/index.md")).unwrap();
    // (the built (UTC) cell between status and identified inputs)
    let row = index
        .lines()
        .find(|l| l.starts_with("| two | compounds | up to date | "))
        .unwrap_or_else(|| panic!("{index}"));
    // its conclusion: each tire's braking and traction peaks (issue 32: the cell was empty)
    assert!(
        row.ends_with(" | [predict.md](two-predict/predict.md) |")
            && row.contains("B at ")
            && row.contains("C at ")
            && row.contains("braking peak μ −")
            && row.contains("traction peak "),
        "{index}"
    );
    let index = std::fs::read_to_string(dir.join("reports/index.html")).unwrap();
    assert!(index.contains("<a href=\"two-predict/predict.html\">predict.html</a>"));

    // nothing changed: up to date
    let (code, lines) = report(&dir);
    assert_eq!(code, 0);
    for want in ["two fit up to date", "two compounds up to date"] {
        assert!(lines.contains(&want.to_string()), "{want}: {lines:?}");
    }
    // a predict run by hand rewrites the page (another speed): `report` no longer
    // calls it up to date (issue 31) and makes it again
    let exp = dir.join("experiments/two.toml");
    let page_md = std::fs::read_to_string(page.join("predict.md")).unwrap();
    let hand = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["predict", &exp.display().to_string(), "--speed", "2"])
        .output()
        .unwrap();
    assert_eq!(hand.status.code(), Some(0), "{hand:?}");
    assert_ne!(
        std::fs::read_to_string(page.join("predict.md")).unwrap(),
        page_md,
        "the hand-run predict wrote the page"
    );
    let (code, lines) = report(&dir);
    assert_eq!(code, 0);
    assert!(
        lines.contains(&"two compounds rebuilt".to_string()),
        "{lines:?}"
    );
    assert_eq!(
        std::fs::read_to_string(page.join("predict.md")).unwrap(),
        page_md,
        "the report's page again"
    );
    // the experiment changed: the page is made again
    let text = std::fs::read_to_string(&exp).unwrap();
    std::fs::write(&exp, text.replace("multistart = 1", "multistart = 2")).unwrap();
    let (code, lines) = report(&dir);
    assert_eq!(code, 0);
    assert!(
        lines.contains(&"two compounds rebuilt".to_string()),
        "{lines:?}"
    );
    assert!(!lines.iter().any(|l| l.starts_with("one predict")));
    let _ = std::fs::remove_dir_all(&dir);
}
