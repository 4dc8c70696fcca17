//! `atiim report` imports again a campaign whose recipe or raw records changed, then
//! rebuilds the fit on it (issue 21: one command after new rig tests), and leaves
//! both alone when nothing changed. A small project in a temporary folder: the
//! first 8 tire-B runs of the shipped synthetic raw set, their records copied in.

mod common;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A project with datasets/raw/small/recipe.toml (naming its `out`) and an
/// experiment fitting f and d of tire B on the campaign it makes.
fn project(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("atiim-reimport-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let raw = root().join("datasets/raw/rig-table3");
    let text = std::fs::read_to_string(raw.join("recipe.toml")).unwrap();
    let (head, runs) = text.split_once("[[run]]").unwrap();
    let runs: Vec<&str> = runs.split("[[run]]").take(8).collect();
    let small = dir.join("datasets/raw/small");
    std::fs::create_dir_all(small.join("records")).unwrap();
    let maps = root().join("datasets/campaigns/rig-table3/maps");
    let compounds = root().join("datasets/materials/compounds.toml");
    let mut recipe = head
        .replace(
            "compounds = \"../../materials/compounds.toml\"",
            &format!(
                "compounds = {:?}\nout = \"../../campaigns/small\"",
                compounds
            ),
        )
        .replace("name = \"rig-table3-raw\"", "name = \"small-raw\"")
        // the shipped recipe's own campaign: this one writes `small` instead
        .replace("out = \"../../campaigns/rig-table3-imported\"\n", "");
    for r in &runs {
        let rec = r
            .lines()
            .find_map(|l| l.strip_prefix("record = \""))
            .unwrap()
            .trim_end_matches('"');
        std::fs::copy(raw.join(rec), small.join(rec)).unwrap();
        recipe.push_str("[[run]]");
        recipe.push_str(&r.replace(
            "map = \"../../campaigns/rig-table3/maps/",
            &format!("map = \"{}/", maps.display()),
        ));
    }
    std::fs::write(small.join("recipe.toml"), recipe).unwrap();
    std::fs::create_dir_all(dir.join("experiments")).unwrap();
    std::fs::write(
        dir.join("experiments/small.toml"),
        "name = \"small\"\ncampaign = \"../datasets/campaigns/small\"\ntires = [\"B\"]\nout = \"../reports/small\"\n\n\
         [parameters.f]\ninit = 0.1\nmin = 1e-3\nmax = 1.0\n[parameters.d]\ninit = 3e-3\nmin = 1e-5\nmax = 5e-2\n\n\
         [fit]\nmultistart = 1\nprofiles = false\n",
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
    (out.status.code().unwrap_or(-1), lines)
}

fn has(lines: &[String], want: &str) -> bool {
    lines.iter().any(|l| l.starts_with(want))
}

#[test]
fn a_changed_recipe_or_a_lost_campaign_file_is_imported_again_and_its_fit_rebuilt() {
    let dir = project("cycle");
    let (code, lines) = report(&dir);
    assert_eq!(code, 0, "{lines:?}");
    assert!(
        has(&lines, "small-raw import imported (8 runs)"),
        "{lines:?}"
    );
    assert!(has(&lines, "small fit rebuilt"), "{lines:?}");
    let tests = std::fs::read_to_string(dir.join("datasets/campaigns/small/tests.csv")).unwrap();
    assert_eq!(tests.lines().count(), 1 + 8, "a header and one row per run");
    assert!(dir
        .join("datasets/campaigns/small/inputs-import.json")
        .is_file());

    // Nothing changed: nothing is imported or fitted again.
    let (code, lines) = report(&dir);
    assert_eq!(code, 0);
    assert!(has(&lines, "small-raw import up to date"), "{lines:?}");
    assert!(has(&lines, "small fit up to date"), "{lines:?}");

    // A hand edit to the imported tests.csv (issue 31: `report` called it up to date):
    // the campaign is imported again and the edit undone; the fit, made from the
    // campaign as imported, is then up to date again.
    let tests_csv = dir.join("datasets/campaigns/small/tests.csv");
    let imported = std::fs::read_to_string(&tests_csv).unwrap();
    let row = imported.lines().nth(1).unwrap().to_string();
    let fields: Vec<&str> = row.split(',').collect();
    let fx: f64 = fields[9].parse().unwrap();
    let edited_row = row.replacen(fields[9], &format!("{}", fx * 1.1), 1);
    assert_ne!(row, edited_row);
    std::fs::write(&tests_csv, imported.replacen(&row, &edited_row, 1)).unwrap();
    let (code, lines) = report(&dir);
    assert_eq!(code, 0, "{lines:?}");
    assert!(
        has(&lines, "small-raw import imported (8 runs)"),
        "{lines:?}"
    );
    assert!(has(&lines, "small fit up to date"), "{lines:?}");
    assert_eq!(std::fs::read_to_string(&tests_csv).unwrap(), imported);

    // A raw record changes (a new run of the same test replaces it): the campaign is
    // imported again and the fit on it rebuilt.
    let small = dir.join("datasets/raw/small");
    let recipe = std::fs::read_to_string(small.join("recipe.toml")).unwrap();
    let first = recipe
        .lines()
        .find_map(|l| l.strip_prefix("record = \""))
        .unwrap()
        .trim_end_matches('"')
        .to_string();
    let second = recipe
        .lines()
        .filter_map(|l| l.strip_prefix("record = \""))
        .nth(2)
        .unwrap()
        .trim_end_matches('"')
        .to_string();
    assert_eq!(
        Path::new(&first).extension(),
        Path::new(&second).extension(),
        "two records of one format"
    );
    let before = std::fs::read_to_string(dir.join("datasets/campaigns/small/tests.csv")).unwrap();
    std::fs::copy(small.join(&second), small.join(&first)).unwrap();
    let (code, lines) = report(&dir);
    assert_eq!(code, 0, "{lines:?}");
    assert!(
        has(&lines, "small-raw import imported (8 runs)"),
        "{lines:?}"
    );
    assert!(has(&lines, "small fit rebuilt"), "{lines:?}");
    let after = std::fs::read_to_string(dir.join("datasets/campaigns/small/tests.csv")).unwrap();
    assert_ne!(before, after, "the campaign holds the new record's means");

    // A file the import wrote is gone: imported again.
    std::fs::remove_file(dir.join("datasets/campaigns/small/tests.csv")).unwrap();
    let (_, lines) = report(&dir);
    assert!(
        has(&lines, "small-raw import imported (8 runs)"),
        "{lines:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_broken_recipe_fails_its_import_and_the_fit_on_its_campaign() {
    let dir = project("broken");
    let small = dir.join("datasets/raw/small/recipe.toml");
    let text = std::fs::read_to_string(&small).unwrap();
    std::fs::write(&small, text.replacen("tire = \"B\"", "tire = 7", 1)).unwrap();
    let (code, lines) = report(&dir);
    assert_eq!(code, 1, "a failed import fails the run: {lines:?}");
    assert!(has(&lines, "small import failed"), "{lines:?}");
    // no campaign was written, so the fit on it has nothing to read
    assert!(has(&lines, "small fit failed"), "{lines:?}");
    assert!(!dir.join("datasets/campaigns/small").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_recipe_whose_out_is_another_campaign_is_refused_and_the_campaign_kept() {
    // A recipe's `out` naming a campaign `atiim synth` wrote (issue 31: the
    // synthesized outdoor campaign was replaced by rig maps, exit 0, and every report
    // on it rebuilt on rig data): the import fails, naming the campaign's writer, and
    // the campaign stays as it was.
    let dir = project("foreign");
    let campaign = dir.join("datasets/campaigns/small");
    common::copy_dir(&root().join("datasets/campaigns/brush"), &campaign);
    let before = common::snapshot(&campaign);
    let (code, lines) = report(&dir);
    assert_eq!(code, 1, "{lines:?}");
    assert!(has(&lines, "small-raw import failed"), "{lines:?}");
    assert!(
        common::snapshot(&campaign) == before,
        "the synthesized campaign was changed"
    );
    // the reason, in the report's log: whose campaign it is and the way out
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["report", "--root"])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("a campaign `atiim synth` wrote") && err.contains("--force"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
