//! `atiim import` end to end (docs/formats.md "An import recipe"): the shipped
//! synthetic raw set (datasets/raw/rig-table3, written by `synth::records` from the
//! synthetic `rig-table3` campaign) imports to a campaign whose means agree with
//! the records' true steady values within their σ, whose σ agrees with the spread
//! over noise redraws, that validates, and whose fit recovers the truth; a bad
//! recipe is refused naming its line and key; a failed import leaves the previous
//! campaign byte for byte; and the shipped files are what the generator writes.
//!
//! The shipped set is rewritten by
//! `cargo test --release --test import -- --ignored write_shipped_raw_set`.

mod common;
use atiim::io::csv::split_line;
use atiim::io::import::{campaign as import, recipe};
use atiim::synth::records::{write_raw_set, RecordSettings, Source};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Instant;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped() -> PathBuf {
    root().join("datasets/raw/rig-table3")
}

/// A fresh folder for one test.
fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-import-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the release binary: (exit code, stdout, stderr).
fn atiim(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .env("ATIIM_PROGRESS", "plain")
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A CSV file's rows by column name (`#` lines skipped).
fn rows(path: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let header = split_line(lines.next().unwrap()).unwrap();
    lines
        .map(|l| header.iter().cloned().zip(split_line(l).unwrap()).collect())
        .collect()
}

fn num(row: &HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {:?}", row[key]))
}

/// The synthetic source campaign with its true values, read once.
fn source() -> &'static Source {
    static S: OnceLock<Source> = OnceLock::new();
    S.get_or_init(|| Source::read(&root().join("datasets/campaigns/rig-table3")).unwrap())
}

/// The shipped recipe imported once by the release binary: its folder.
fn imported() -> &'static Path {
    static D: OnceLock<PathBuf> = OnceLock::new();
    D.get_or_init(|| {
        let dir = tmp("shipped");
        let out = dir.join("campaign");
        let t0 = Instant::now();
        let (code, stdout, stderr) = atiim(&[
            "import",
            shipped().join("recipe.toml").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        eprintln!(
            "import of the shipped set: {:.1} s",
            t0.elapsed().as_secs_f64()
        );
        assert_eq!(code, 0, "{stdout}\n{stderr}");
        let runs = std::fs::read_to_string(shipped().join("recipe.toml"))
            .unwrap()
            .matches("[[run]]")
            .count();
        assert!(
            stdout.contains(&format!("imported {runs} runs")),
            "{stdout}"
        );
        out
    })
}

#[test]
fn imported_means_agree_with_the_true_steady_values() {
    let t0 = Instant::now();
    let got = rows(&imported().join("tests.csv"));
    let truth: BTreeMap<String, HashMap<String, String>> = rows(&shipped().join("truth.csv"))
        .into_iter()
        .map(|r| (r["test_id"].clone(), r))
        .collect();
    let recipe_runs = std::fs::read_to_string(shipped().join("recipe.toml"))
        .unwrap()
        .matches("[[run]]")
        .count();
    assert_eq!(got.len(), recipe_runs, "one row per run");
    assert_eq!(got.len(), truth.len());
    let (mut within, mut worst) = (0usize, 0.0f64);
    for r in &got {
        let t = &truth[&r["test_id"]];
        // the run's own steady force (the model's, off by its between-run draw): what
        // the record's window mean estimates, within its σ of the mean
        let z = (num(r, "fx_N") - num(t, "fx_run_N")) / num(r, "fx_sigma_N");
        worst = worst.max(z.abs());
        if z.abs() <= 3.0 {
            within += 1;
        }
        // F_z and V: white noise of 0.1 % and 0.04 % over ≈ 1900 samples gives a
        // mean within ≈ 2e-5 relative, and the linear drift is centred on the
        // window; 0.1 % is far outside either.
        for (col, tcol) in [("load_N", "load_N"), ("speed_mps", "speed_mps")] {
            let rel = (num(r, col) / num(t, tcol) - 1.0).abs();
            assert!(rel < 1e-3, "{}: {col} off by {rel}", r["test_id"]);
        }
        // slip: the per-sample slip has σ ≈ 6e-4 (the noise of ω and V), so its
        // mean is within ≈ 1.5e-5; 2e-4 is more than ten of those.
        let ds = (num(r, "slip") - num(t, "slip")).abs();
        assert!(ds < 2e-4, "{}: slip off by {ds}", r["test_id"]);
        // ΔT: its σ is the resolution floor 0.01/√12 K, above the noise's own
        // σ of the mean (≈ 8e-4 K), so 3σ holds for every test.
        let dz = (num(r, "dT_meas_C") - num(t, "dT_C")) / num(r, "dT_sigma_C");
        assert!(dz.abs() <= 3.0, "{}: ΔT off by {dz} σ", r["test_id"]);
        assert!(!r["source_file"].is_empty() && r["frames"] == "1");
        assert!(num(r, "window_start_s") >= 2.0 && num(r, "window_end_s") <= 40.0);
    }
    let share = within as f64 / got.len() as f64;
    eprintln!(
        "F_x within 3 SE of the truth: {within} of {} ({:.1} %), worst |z| = {worst:.2}; {:.1} s",
        got.len(),
        100.0 * share,
        t0.elapsed().as_secs_f64()
    );
    // a correct σ puts 99.7 % of Gaussian means within 3σ; ≥ 99 % allows one of 180
    assert!(share >= 0.99, "{within} of {} within 3 SE", got.len());
}

#[test]
fn the_sigma_of_fx_matches_the_spread_over_noise_redraws() {
    let t0 = Instant::now();
    let src = source();
    // every 9th test: 20 runs over the three tires and modes, all three layouts
    let runs: Vec<_> = src.runs.iter().step_by(9).cloned().collect();
    let dir = tmp("redraws");
    let mut means: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut sigmas: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for seed in 1..=20u64 {
        let set = dir.join(format!("seed-{seed}"));
        // No run-to-run scatter: each seed would redraw every run's steady force by
        // its 2 %, which a run's own σ (its within-run noise) does not and cannot
        // see; only replicates measure it (`repeatability`, tested elsewhere). This
        // test is of the within-run σ.
        let s = RecordSettings {
            seed,
            between_run_rel: 0.0,
            ..RecordSettings::default()
        };
        write_raw_set(src, &runs, &set, &s).unwrap();
        let r = recipe::read(&set.join("recipe.toml")).unwrap();
        let done = import::import(&r, &set.join("campaign"), false, &|_, _| {}).unwrap();
        for row in done.rows {
            means
                .entry(row.test_id.clone())
                .or_default()
                .push(row.fx.mean);
            sigmas.entry(row.test_id).or_default().push(row.fx.sigma);
        }
    }
    let truth: HashMap<&str, f64> = runs.iter().map(|r| (r.test_id.as_str(), r.fx)).collect();
    let (mut outside, mut draws) = (0usize, 0usize);
    for (id, m) in &means {
        for (x, s) in m.iter().zip(&sigmas[id]) {
            draws += 1;
            if ((x - truth[id.as_str()]) / s).abs() > 3.0 {
                outside += 1;
            }
        }
    }
    let (mut var_spread, mut var_sigma) = (0.0, 0.0);
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for (id, m) in &means {
        let n = m.len() as f64;
        let avg = m.iter().sum::<f64>() / n;
        let spread2 = m.iter().map(|x| (x - avg) * (x - avg)).sum::<f64>() / (n - 1.0);
        let sigma2 = sigmas[id].iter().map(|s| s * s).sum::<f64>() / n;
        var_spread += spread2;
        var_sigma += sigma2;
        let ratio = (sigma2 / spread2).sqrt();
        lo = lo.min(ratio);
        hi = hi.max(ratio);
    }
    let pooled = (var_sigma / var_spread).sqrt();
    eprintln!(
        "σ(F_x) / spread over 20 redraws: pooled {pooled:.3} over {} tests (per test {lo:.2} … {hi:.2}); {:.1} s",
        means.len(),
        t0.elapsed().as_secs_f64()
    );
    // Pooled over 20 tests × 19 degrees of freedom the spread's relative standard
    // error is ≈ 1/√760 = 4 %, and τ's estimate adds a few percent: ×1.5 is many
    // times both. (One test's spread from 20 draws has ≈ 16 %: per test ×2.)
    assert!((1.0 / 1.5..=1.5).contains(&pooled), "pooled ratio {pooled}");
    assert!(lo > 0.5 && hi < 2.0, "per-test ratios {lo} … {hi}");
    // Each draw's σ carries the noise of its τ estimate (≈ 20 % at n/τ ≈ 200), so
    // |z| > 3 is more frequent than a Gaussian's 0.27 %: ≈ 0.7 % over 10 redraws of
    // all 135 tests. 3 % (9 of 300) is far above that and far below a σ off by ×1.5.
    eprintln!(
        "|z| > 3 in {outside} of {draws} redraws ({:.2} %)",
        100.0 * outside as f64 / draws as f64
    );
    assert!(outside * 100 <= 3 * draws, "{outside} of {draws} beyond 3σ");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_imported_campaign_validates() {
    let t0 = Instant::now();
    let (code, stdout, stderr) = atiim(&["validate", imported().to_str().unwrap()]);
    eprintln!("validate: {:.1} s", t0.elapsed().as_secs_f64());
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    // the provenance columns are known: no warning about columns not read
    assert!(!stderr.contains("does not read"), "{stderr}");
    // and no warning the source campaign does not have (its compounds' one
    // property row under tests at −10 and −5 °C, one per tire)
    let (_, source_out, source_err) = atiim(&[
        "validate",
        root()
            .join("datasets/campaigns/rig-table3")
            .to_str()
            .unwrap(),
    ]);
    let warnings = |s: &str| s.lines().filter(|l| l.starts_with("warning:")).count();
    assert_eq!(
        warnings(&stderr),
        warnings(&source_err),
        "{stderr}\n{source_err}"
    );
    let tail = |s: &str| s.split(": ").last().unwrap_or_default().to_string();
    assert_eq!(tail(&stdout), tail(&source_out), "{stdout} / {source_out}");
}

#[test]
fn a_fit_of_the_imported_campaign_recovers_the_truth() {
    let t0 = Instant::now();
    let dir = tmp("fit");
    let exp = std::fs::read_to_string(root().join("experiments/rig-table3.toml"))
        .unwrap()
        .replace(
            "campaign = \"../datasets/campaigns/rig-table3\"",
            &format!("campaign = \"{}\"", imported().display()),
        )
        .replace("out = \"../reports/rig-table3\"", "out = \"report\"")
        .replace("name = \"rig-table3\"", "name = \"rig-table3-imported\"")
        .replace("[fit]\n", "[fit]\nprofiles = false\n");
    let exp = exp.split("\n[plan]").next().unwrap().to_string();
    let path = dir.join("imported.toml");
    std::fs::write(&path, exp).unwrap();
    let (code, stdout, stderr) = atiim(&["fit", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report/fit.json")).unwrap())
            .unwrap();
    let truth: toml::Table =
        toml::from_str(&std::fs::read_to_string(imported().join("campaign.toml")).unwrap())
            .unwrap();
    let mut checked = 0;
    for (tire, t) in fit["tires"].as_object().unwrap() {
        for (p, v) in t["params"].as_object().unwrap() {
            if v["identifiability"] != "identifiable" {
                continue;
            }
            let value = v["value"].as_f64().unwrap();
            let se = v["stderr"].as_f64().unwrap();
            let true_v = truth["truth"][tire.as_str()][p.as_str()]
                .as_float()
                .unwrap();
            let z = (value - true_v) / se;
            eprintln!("{tire}.{p}: {value:.4e} ± {se:.2e}, truth {true_v:.4e}, z = {z:+.2}");
            // 3σ: a correct fit misses by more in 0.3 % of inputs
            assert!(z.abs() <= 3.0, "{tire}.{p}: {value} ± {se}, truth {true_v}");
            checked += 1;
        }
    }
    eprintln!(
        "fit of the imported campaign: {checked} identified inputs checked; {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!(checked >= 6, "f, d and ∇z of three tires at least");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A recipe of the shipped set's first runs (paths made absolute), with `edit`
/// applied; written to `dir/recipe.toml`.
fn small_recipe(dir: &Path, n_runs: usize, edit: &dyn Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(shipped().join("recipe.toml")).unwrap();
    let base = shipped();
    let mut parts = text.split("\n[[run]]\n");
    let head = parts.next().unwrap();
    let runs: Vec<&str> = parts.take(n_runs).collect();
    let last = runs[n_runs - 1].split("\n[synthesis]").next().unwrap();
    let tail = text.split("\n[synthesis]").nth(1).unwrap();
    let mut out = head.to_string();
    for r in runs[..n_runs - 1].iter().chain(std::iter::once(&last)) {
        out.push_str("\n[[run]]\n");
        out.push_str(r.trim_end());
        out.push('\n');
    }
    out.push_str("\n[synthesis]");
    out.push_str(tail);
    let abs = |s: String, key: &str| {
        s.replace(
            &format!("{key} = \""),
            &format!("{key} = \"{}/", base.display()),
        )
    };
    let out = abs(abs(abs(out, "record"), "map"), "compounds");
    let p = dir.join("recipe.toml");
    std::fs::write(&p, edit(out)).unwrap();
    p
}

/// The line (from 1) of the first line of `text` holding `needle`, after `from`.
fn line_of(text: &str, needle: &str, from: usize) -> usize {
    text.lines()
        .enumerate()
        .skip(from)
        .find(|(_, l)| l.contains(needle))
        .map(|(i, _)| i + 1)
        .unwrap_or_else(|| panic!("no `{needle}`"))
}

#[test]
fn bad_recipes_are_refused_with_their_line_and_key() {
    let t0 = Instant::now();
    let dir = tmp("bad");
    let first_run = |t: &str| line_of(t, "[[run]]", 0);
    // (case, edit of the recipe, the key the message names, the line it names)
    type Case = (
        &'static str,
        Box<dyn Fn(String) -> String>,
        &'static str,
        Box<dyn Fn(&str) -> usize>,
    );
    let cases: Vec<Case> = vec![
        (
            "unknown key",
            Box::new(|t| t.replacen("tire = \"B\"", "tire = \"B\"\ntyre = \"B\"", 1)),
            "tyre",
            Box::new(|t| line_of(t, "tyre", 0)),
        ),
        (
            "missing record file",
            Box::new(|t| t.replacen("records/B-c1-v0.06-fr002.tdx", "records/nope.tdx", 1)),
            "record",
            Box::new(|t| line_of(t, "records/nope.tdx", 0)),
        ),
        (
            "run without tire",
            Box::new(|t| t.replacen("tire = \"B\"\n", "", 1)),
            "`tire` is missing",
            Box::new(move |t| first_run(t)),
        ),
        (
            "window with no steady stretch",
            Box::new(|t| t.replacen("min_duration_s = 5.0", "min_duration_s = 60.0", 1)),
            "window",
            Box::new(move |t| first_run(t)),
        ),
        (
            "unknown mode",
            Box::new(|t| t.replacen("mode = \"free_rolling\"", "mode = \"coasting\"", 1)),
            "mode",
            Box::new(|t| line_of(t, "coasting", 0)),
        ),
    ];
    for (name, edit, key, line) in cases {
        let case_dir = dir.join(name.replace(' ', "-"));
        std::fs::create_dir_all(&case_dir).unwrap();
        let recipe = small_recipe(&case_dir, 2, &*edit);
        let text = std::fs::read_to_string(&recipe).unwrap();
        let out = case_dir.join("campaign");
        let (code, stdout, stderr) = atiim(&[
            "import",
            recipe.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 1, "{name}: {stdout}\n{stderr}");
        let at = format!("{}:{}:", recipe.display(), line(&text));
        assert!(stderr.contains(&at), "{name}: expected `{at}` in\n{stderr}");
        let msg = stderr.lines().find(|l| l.contains(&at)).unwrap();
        assert!(msg.contains(key), "{name}: expected `{key}` in\n{msg}");
        assert!(!out.exists(), "{name}: nothing written");
        eprintln!("{name}: {msg}");
    }
    // the steady-window error also names the record's own file and line
    eprintln!("bad recipes: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
}

use common::snapshot;

#[test]
fn a_failed_import_leaves_the_previous_campaign_byte_for_byte() {
    let t0 = Instant::now();
    let dir = tmp("crash");
    let out = dir.join("campaign");
    let good = small_recipe(&dir, 3, &|t| t);
    let (code, stdout, stderr) = atiim(&[
        "import",
        good.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let before = snapshot(&out);
    assert_eq!(
        before.len(),
        6,
        "campaign.toml, tests.csv, import-manifest.txt and 3 maps"
    );
    // (a) the third run's record has no steady stretch: found after two runs were
    // read and their maps written to the hidden folder
    let broken = |t: String| {
        let k = t.rfind("[[run]]").unwrap();
        let (a, b) = t.split_at(k);
        format!(
            "{a}{}",
            b.replacen(
                "ice_temp_C",
                "window = { min_duration_s = 60.0 }\nice_temp_C",
                1
            )
        )
    };
    // (b) every record is good but one map carries 4 kN under a 5.6 kN run (c3's
    // first run, `-r1`: the campaign runs c3 twice): the campaign written in the
    // hidden folder fails its checks
    let mismatched = |t: String| {
        t.replacen(
            "maps/B-c1-v0.06-br020.csv",
            "maps/B-c3-v0.06-br020-r1.csv",
            1,
        )
    };
    for (name, edit) in [
        (
            "a run that fails mid-way",
            &broken as &dyn Fn(String) -> String,
        ),
        ("a campaign that fails its checks", &mismatched),
    ] {
        let case = dir.join(name.replace(' ', "-"));
        std::fs::create_dir_all(&case).unwrap();
        let bad = small_recipe(&case, 3, edit);
        // (another recipe's file: --force, so that the import gets as far as the
        // failure, past the check that the campaign is its recipe's)
        let (code, stdout, stderr) = atiim(&[
            "import",
            bad.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
        ]);
        assert_eq!(code, 1, "{name}: {stdout}\n{stderr}");
        assert!(stderr.contains("is as it was"), "{name}: {stderr}");
        assert!(
            !stderr.contains("imported from another recipe"),
            "{name}: {stderr}"
        );
        assert!(snapshot(&out) == before, "{name}: the old campaign changed");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(left.is_empty(), "{name}: left behind {left:?}");
    }
    // a folder that is not a campaign is never replaced
    let foreign = dir.join("notes");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("a.txt"), "mine").unwrap();
    let (code, _, stderr) = atiim(&[
        "import",
        good.to_str().unwrap(),
        "--out",
        foreign.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(stderr.contains("is not a campaign"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(foreign.join("a.txt")).unwrap(),
        "mine"
    );
    eprintln!("crash safety: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_shipped_raw_set_is_what_the_generator_writes() {
    let t0 = Instant::now();
    // The generator writes paths relative to its folder: regenerate in a folder at
    // the same place relative to the campaign and the compounds (datasets/ linked).
    let top = tmp("regen");
    let data = top.join("datasets");
    std::fs::create_dir_all(data.join("raw")).unwrap();
    for sub in ["campaigns", "materials"] {
        std::os::unix::fs::symlink(root().join("datasets").join(sub), data.join(sub)).unwrap();
    }
    let dir = data.join("raw/rig-table3");
    let src = Source::read(&data.join("campaigns/rig-table3")).unwrap();
    write_raw_set(&src, &src.runs, &dir, &shipped_settings()).unwrap();
    let (new, old) = (snapshot(&dir), snapshot(&shipped()));
    assert_eq!(
        new.keys().collect::<Vec<_>>(),
        old.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (k, v) in &new {
        assert!(
            old[k] == *v,
            "{} differs: regenerate with `cargo test --release --test import -- --ignored write_shipped_raw_set`",
            k.display()
        );
    }
    let bytes: usize = old.values().map(Vec::len).sum();
    eprintln!(
        "shipped raw set: {} files, {:.1} MB, regenerated identically in {:.1} s",
        old.len(),
        bytes as f64 / 1e6,
        t0.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&top);
}

/// The shipped set's settings: the defaults, and the campaign `atiim report` imports
/// it into.
fn shipped_settings() -> RecordSettings {
    RecordSettings {
        recipe_out: Some("../../campaigns/rig-table3-imported".into()),
        ..RecordSettings::default()
    }
}

/// Rewrites datasets/raw/rig-table3 (run by hand: `-- --ignored`).
#[test]
#[ignore]
fn write_shipped_raw_set() {
    let src = source();
    let _ = std::fs::remove_dir_all(shipped().join("records"));
    write_raw_set(src, &src.runs, &shipped(), &shipped_settings()).unwrap();
}

#[test]
fn slip_channels_given_units_windows_and_movies() {
    use atiim::io::tekscan;
    let t0 = Instant::now();
    let dir = tmp("options");
    // a movie of 40 frames, 1 s apart: frames 11…31 carry the campaign's map, the
    // others 1.3 times it
    let source_map = root().join("datasets/campaigns/rig-table3/maps/B-c1-v0.06-br080.csv");
    let e = tekscan::read(&source_map).unwrap();
    let base = e
        .pressure_map(tekscan::FrameChoice::Mean, &source_map)
        .unwrap();
    let frames: Vec<_> = (1..=40)
        .map(|k| {
            let mut m = base.clone();
            if !(11..=31).contains(&k) {
                m.pressure.iter_mut().for_each(|p| *p *= 1.3);
            }
            m
        })
        .collect();
    let movie = tekscan::to_export_text(&frames, e.unit, "movie.csv", "test", 0.0)
        .replace("MIRROR_COL 0\n", "MIRROR_COL 0\nSECONDS_PER_FRAME 1\n");
    std::fs::write(dir.join("movie.csv"), movie).unwrap();
    // a record without a units row: kN, km/h and a brake-slip channel in %
    let mut rec = String::from("t,Fx,Fz,V,s\n");
    for k in 0..2000 {
        let d = ((k * 7919) % 13) as f64 - 6.0;
        let _ = std::fmt::Write::write_fmt(
            &mut rec,
            format_args!(
                "{:.2},{:.4},{:.4},0.216,10\n",
                k as f64 / 50.0,
                -1.5 + 0.001 * d,
                5.6 + 0.0001 * d
            ),
        );
    }
    std::fs::write(dir.join("run.csv"), rec).unwrap();
    let recipe = format!(
        r#"name = "options"
description = "test"
compounds = "{}"
synthetic = false
slip_convention = "braking_positive"
[defaults]
tire = "B"
mode = "braking"
record = "run.csv"
map = "movie.csv"
inflation_kPa = 193
tire_temp_C = -1
ice_temp_C = -10
fx_resolution_N = 0.1
channels = {{ time = "t", fx = "Fx", fz = "Fz", v = "V", slip = "s" }}
units = {{ t = "s", Fx = "kN", Fz = "kN", V = "km/h", s = "%" }}
t_start_s = 10.0
t_end_s = 30.0
[[run]]
test_id = "movie"
frames = "window"
[[run]]
test_id = "one-frame"
frame = 15
"#,
        root().join("datasets/materials/compounds.toml").display()
    );
    std::fs::write(dir.join("recipe.toml"), recipe).unwrap();
    let r = recipe::read(&dir.join("recipe.toml")).unwrap();
    let out = dir.join("campaign");
    let done = import::import(&r, &out, false, &|_, _| {}).unwrap();
    let got = rows(&out.join("tests.csv"));
    assert_eq!(got.len(), 2);
    for (row, frames) in got.iter().zip(["11-31", "15"]) {
        assert_eq!(row["frames"], frames);
        assert_eq!(
            (num(row, "window_start_s"), num(row, "window_end_s")),
            (10.0, 30.0)
        );
        // the slip channel's mean, as recorded (brake slip 10 %), and the campaign
        // says so; the other means in SI (the dither averages to within 1e-3 N)
        assert!((num(row, "slip") - 0.1).abs() < 1e-12, "{}", row["slip"]);
        assert!((num(row, "fx_N") + 1500.0).abs() < 0.1, "{}", row["fx_N"]);
        assert!(
            (num(row, "load_N") - 5600.0).abs() < 0.1,
            "{}",
            row["load_N"]
        );
        assert!((num(row, "speed_mps") - 0.06).abs() < 1e-12);
        assert!(row["dT_meas_C"].is_empty());
        // the frames inside the window carry the source map: its load, exactly
        // (all 40 frames would carry 1.14 times it)
        let m = tekscan::read(&out.join(&row["map"])).unwrap();
        let map = m.pressure_map(tekscan::FrameChoice::Mean, &out).unwrap();
        assert!((map.load() / base.load() - 1.0).abs() < 1e-9);
    }
    let toml = std::fs::read_to_string(out.join("campaign.toml")).unwrap();
    assert!(
        toml.contains("slip_convention = \"braking_positive\""),
        "{toml}"
    );
    // the one warning: no repeatability stated, so σ is the within-run noise only
    assert!(
        done.warnings.len() == 1 && done.warnings[0].contains("within-run noise only"),
        "{:?}",
        done.warnings
    );
    let (camp, problems) = atiim::io::campaign::load_for(&out, atiim::io::campaign::Purpose::Fit);
    assert!(!problems.has_errors(), "{problems:?}");
    // the loader reads brake slip back as Eq. 30's s
    assert!((camp.unwrap().tests[0].slip + 0.1).abs() < 1e-12);
    eprintln!("options: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
}
