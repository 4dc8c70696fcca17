//! `atiim compare`: the criteria against their closed forms from fit.json's numbers,
//! the cross-validation's refits against independent fits, the same numbers at 1 and
//! 2 threads, the comparison a report picks up, and bad input refused naming the
//! file.

use atiim::calibrate::experiment;
use atiim::compare::{compare, Comparison, Progress};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-compare-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn atiim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .env("ATIIM_PROGRESS", "plain")
        .output()
        .unwrap()
}

/// Runs `atiim ARGS… FILES… --out OUT`, which must succeed, and reads OUT/NAME.json.
fn run_ok(args: &[&str], files: &[&Path], out: &Path, name: &str) -> Value {
    let mut all: Vec<&str> = args.to_vec();
    all.extend(files.iter().map(|f| f.to_str().unwrap()));
    all.extend(["--out", out.to_str().unwrap()]);
    let r = atiim(&all);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    json(&out.join(format!("{name}.json")))
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A copy of campaign `name` in `dst` with only the tests.csv rows `keep` accepts
/// (the maps linked, the compounds file named by its absolute path).
fn campaign_subset(name: &str, dst: &Path, keep: impl Fn(&[&str]) -> bool) -> PathBuf {
    let src = root().join("datasets/campaigns").join(name);
    std::fs::create_dir_all(dst).unwrap();
    let toml = std::fs::read_to_string(src.join("campaign.toml")).unwrap();
    let compounds = root().join("datasets/materials/compounds.toml");
    let toml: String = toml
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
    let csv = std::fs::read_to_string(src.join("tests.csv")).unwrap();
    let mut lines = csv.lines();
    let mut out = vec![lines.next().unwrap().to_string()];
    out.extend(
        lines
            .filter(|l| keep(&l.split(',').collect::<Vec<_>>()))
            .map(str::to_string),
    );
    std::fs::write(dst.join("tests.csv"), out.join("\n") + "\n").unwrap();
    let _ = std::fs::remove_file(dst.join("maps"));
    std::os::unix::fs::symlink(src.join("maps"), dst.join("maps")).unwrap();
    dst.to_path_buf()
}

/// An experiment file on `campaign` fitting tire `tire` with the inputs of `free`
/// free (the others of f, d, ∇z, l fixed at their start), under the plane source
/// (docs/model.md §3): at the rig's 0.06 m/s it melts no cell, so on rig-table3 f, ∇z
/// and l enter no prediction and the criteria differ by their penalties alone. The
/// observation is the default brush (rig-table3 was made with it) with its k_t and
/// f_rr held at tire B's rig-table3 truth, so that the free inputs are those of
/// `free` alone, as the tests below count them.
fn experiment_file(
    dir: &Path,
    name: &str,
    campaign: &Path,
    tire: &str,
    free: &[&str],
    multistart: usize,
) -> PathBuf {
    let mut t = format!(
        "name = \"{name}\"\ncampaign = \"{}\"\ntires = [\"{tire}\"]\nout = \"out-{name}\"\n\n[model]\nthermal = \"plane-source\"\nmu_s = 0.1\nbeta = 1.0\n",
        campaign.display()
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
    t += "[parameters.k_t]\ninit = 2.5e7\nvary = false\n[parameters.f_rr]\ninit = 0.012\nvary = false\n";
    t += &format!("\n[fit]\nmultistart = {multistart}\nseed = 1\nprofiles = false\n");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, t).unwrap();
    p
}

fn rel_close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn criteria_are_the_closed_forms_of_the_fit_json_numbers() {
    let dir = scratch("criteria");
    let camp = root().join("datasets/campaigns/rig-table3");
    let four = experiment_file(&dir, "four", &camp, "B", &["f", "d", "gradz", "l"], 4);
    let d_only = experiment_file(&dir, "d-only", &camp, "B", &["d"], 4);
    let out = dir.join("cmp");
    let c = run_ok(&["compare"], &[&four, &d_only], &out, "compare");
    for f in ["compare.md", "compare.html", "compare_B.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for (name, exp) in [("four", &four), ("d-only", &d_only)] {
        let fit_dir = dir.join(format!("fit-{name}"));
        let fj = run_ok(&["fit"], &[exp], &fit_dir, "fit");
        let t = &fj["tires"]["B"];
        let s = &c["tires"]["B"][name];
        let chi2 = t["chi2"].as_f64().unwrap();
        let n = t["n_data"].as_u64().unwrap() as f64;
        let k = t["params"]
            .as_object()
            .unwrap()
            .values()
            .filter(|p| p["vary"] == true)
            .count() as f64;
        assert_eq!(t["n_free"].as_u64().unwrap() as f64, k);
        // The same fit (deterministic multistart): the same χ².
        assert!(
            rel_close(s["chi2"].as_f64().unwrap(), chi2, 1e-12),
            "{name}"
        );
        assert_eq!(s["n_data"].as_f64().unwrap(), n);
        assert_eq!(s["n_free"].as_f64().unwrap(), k);
        // Closed forms (Gaussian, σ known): AIC = χ² + 2k, AICc = AIC + 2k(k+1)/(n−k−1),
        // BIC = χ² + k ln n, reduced χ² = χ²/(n − k); rounding only.
        let aic = chi2 + 2.0 * k;
        assert!(rel_close(s["aic"].as_f64().unwrap(), aic, 1e-12), "{name}");
        let aicc = aic + 2.0 * k * (k + 1.0) / (n - k - 1.0);
        assert!(
            rel_close(s["aicc"].as_f64().unwrap(), aicc, 1e-12),
            "{name}"
        );
        let bic = chi2 + k * n.ln();
        assert!(rel_close(s["bic"].as_f64().unwrap(), bic, 1e-12), "{name}");
        let red = chi2 / (n - k);
        assert!(
            rel_close(s["reduced_chi2"].as_f64().unwrap(), red, 1e-12),
            "{name}"
        );
        // Cross-validation: every data row held out once; RMS² = Σ sum_sq / rows.
        assert_eq!(s["cv_rows"].as_f64().unwrap(), n, "{name}");
        let held = s["cv_held_out"].as_array().unwrap();
        // 4 kN at −1 °C, and 5.6 kN at −10 °C ice with the tread at −10 °C and at
        // −5 °C (5 K apart: beyond the 0.5 K grouping tolerance)
        assert_eq!(
            held.len(),
            3,
            "rig-table3 has three condition groups per tire"
        );
        let ss: f64 = held.iter().map(|h| h["sum_sq"].as_f64().unwrap()).sum();
        let rms = s["cv_rms"].as_f64().unwrap();
        assert!(rel_close(rms * rms, ss / n, 1e-12), "{name}");
        // A prediction of unseen data is no better than the fit to all of it here.
        assert!(
            rms * rms >= chi2 / n * (1.0 - 1e-9),
            "{name}: {rms} vs {chi2}/{n}"
        );
    }
    // No test of rig-table3 has wet contact under the plane source: f, ∇z and l do not enter, both fits
    // reach the same χ², and the criteria differ by their penalties alone:
    // ΔAIC = 2·3, ΔBIC = 3 ln n (n: tire B's data rows, forces and thermocouples).
    let (a, b) = (&c["tires"]["B"]["four"], &c["tires"]["B"]["d-only"]);
    let n = b["n_data"].as_f64().unwrap();
    assert_eq!(n, 120.0, "60 tests of tire B, each a force and a ΔT");
    let d = |k: &str| a[k].as_f64().unwrap() - b[k].as_f64().unwrap();
    assert!(
        d("chi2").abs() < 1e-6 * b["chi2"].as_f64().unwrap(),
        "{}",
        d("chi2")
    );
    assert!((d("aic") - 6.0).abs() < 1e-5, "{}", d("aic"));
    assert!((d("bic") - 3.0 * n.ln()).abs() < 1e-5, "{}", d("bic"));
    for crit in ["aic", "aicc", "bic", "reduced_chi2"] {
        assert_eq!(c["ranked_first"]["tires"]["B"][crit], "d-only", "{crit}");
    }
    // The refits predict alike (within the 1e-9 tie): the tie goes to fewer inputs.
    assert!(rel_close(
        a["cv_rms"].as_f64().unwrap(),
        b["cv_rms"].as_f64().unwrap(),
        1e-9
    ));
    assert_eq!(c["ranked_first"]["tires"]["B"]["cv_rms"], "d-only");
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(md.contains("AICc → **d-only**"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cross_validation_refit_is_the_fit_of_the_campaign_without_that_group() {
    let dir = scratch("refit");
    let full = root().join("datasets/campaigns/rig-table3");
    // `repeatability = "off"` in all three: under "auto" a CV refit's σ holds the run-to-
    // run scatter estimated from the whole campaign, while `atiim fit` on the subset
    // estimates it from the subset's own data, and the two d's differ by ~0.5 %
    // (reported to the lead). This test is about the refit's problem and starts, so
    // the σ is the file's in both.
    let off = |p: PathBuf| {
        let t = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, t + "repeatability = \"off\"\n").unwrap();
        p
    };
    let d_only = off(experiment_file(&dir, "d-only", &full, "B", &["d"], 4));
    let four = off(experiment_file(
        &dir,
        "four",
        &full,
        "B",
        &["f", "d", "gradz", "l"],
        2,
    ));
    let out = dir.join("cmp");
    let c = run_ok(&["compare"], &[&d_only, &four], &out, "compare");
    let held = c["tires"]["B"]["d-only"]["cv_held_out"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(held.len(), 3, "c1, c2, c3");
    for h in &held {
        let ids: Vec<String> = h["test_ids"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        assert!(!ids.is_empty(), "{}", h["group"]);
        let k = ids[0].clone();
        // The campaign without that group's tests, fitted by `atiim fit`.
        let camp = campaign_subset("rig-table3", &dir.join(format!("camp-{k}")), |cells| {
            !ids.iter().any(|i| i == cells[0])
        });
        let exp = off(experiment_file(
            &dir,
            &format!("train-{k}"),
            &camp,
            "B",
            &["d"],
            4,
        ));
        let fit_dir = dir.join(format!("fit-{k}"));
        let d = run_ok(&["fit"], &[&exp], &fit_dir, "fit")["tires"]["B"]["params"]["d"]["value"]
            .as_f64()
            .unwrap();
        let refit = h["refit"]["d"].as_f64().unwrap();
        // The same problem from the same starts: the same optimum (rounding only).
        assert!(rel_close(refit, d, 1e-9), "{}: {refit} vs {d}", h["group"]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn compare_in_pool(threads: usize, files: &[PathBuf]) -> Comparison {
    let exps: Vec<_> = files.iter().map(|f| experiment::read(f).unwrap()).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        compare(
            &exps,
            &Progress {
                stage: &|_| {},
                tick: &|| {},
            },
        )
        .unwrap()
    })
}

#[test]
fn cross_validation_and_ranking_are_the_same_at_one_and_two_threads() {
    let dir = scratch("threads");
    // Tire B of the outdoor campaign at 0.06–2 m/s: four condition groups, wet
    // contact in some, so the refits iterate.
    let camp = campaign_subset("outdoor", &dir.join("camp"), |cells| {
        cells[1] == "B" && cells[7].parse::<f64>().unwrap() <= 2.0
    });
    let files = [
        experiment_file(&dir, "four", &camp, "B", &["f", "d", "gradz", "l"], 2),
        experiment_file(&dir, "three", &camp, "B", &["f", "d", "gradz"], 2),
    ];
    let one = compare_in_pool(1, &files);
    let two = compare_in_pool(2, &files);
    assert_eq!(one.tires, vec!["B".to_string()]);
    for (a, b) in one.experiments.iter().zip(&two.experiments) {
        let (sa, sb) = (&a.scores[0], &b.scores[0]);
        assert_eq!(sa.cv.held.len(), 4, "{}", a.name);
        let rms = sa.cv.rms.expect("every refit predicts");
        assert!(rms.is_finite() && rms > 0.0);
        // Bitwise: the multistart and the order of the sums do not depend on threads.
        assert_eq!(sa.cv.rms, sb.cv.rms, "{}", a.name);
        assert_eq!(sa.cv.held, sb.cv.held, "{}", a.name);
        assert_eq!(sa.criteria, sb.criteria, "{}", a.name);
    }
    assert_eq!(one.best_on_tire(0), two.best_on_tire(0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn experiments_on_other_campaigns_or_one_experiment_alone_are_refused_naming_the_file() {
    let dir = scratch("bad");
    let rig = experiment_file(
        &dir,
        "rig",
        &root().join("datasets/campaigns/rig-table3"),
        "B",
        &["d"],
        1,
    );
    let outdoor = experiment_file(
        &dir,
        "outdoor",
        &root().join("datasets/campaigns/outdoor"),
        "B",
        &["d"],
        1,
    );
    let out = dir.join("cmp");
    let r = atiim(&[
        "compare",
        rig.to_str().unwrap(),
        outdoor.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains(rig.to_str().unwrap()) && err.contains(outdoor.to_str().unwrap()),
        "{err}"
    );
    assert!(err.contains("one campaign"), "{err}");
    assert!(!out.join("compare.json").exists());
    // One experiment only.
    let r = atiim(&[
        "compare",
        rig.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains(rig.to_str().unwrap()) && err.contains("two or more"),
        "{err}"
    );
    // Two experiments with one name: the second file named, and the first.
    let again = dir.join("again.toml");
    std::fs::copy(&rig, &again).unwrap();
    let r = atiim(&["compare", rig.to_str().unwrap(), again.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains(again.to_str().unwrap()) && err.contains(rig.to_str().unwrap()),
        "{err}"
    );
    // No experiment at all is a usage error (clap).
    assert_eq!(atiim(&["compare"]).status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_rebuilds_a_comparison_when_a_compared_experiment_changes_and_links_it() {
    let dir = scratch("report");
    let exps = dir.join("experiments");
    std::fs::create_dir_all(&exps).unwrap();
    let camp = root().join("datasets/campaigns/rig-table3");
    let four = experiment_file(&exps, "four", &camp, "B", &["f", "d", "gradz", "l"], 2);
    experiment_file(&exps, "d-only", &camp, "B", &["d"], 2);
    std::fs::create_dir_all(dir.join("comparisons")).unwrap();
    std::fs::write(
        dir.join("comparisons/pair.toml"),
        "experiments = [\"../experiments/four.toml\", \"../experiments/d-only.toml\"]\n",
    )
    .unwrap();
    let report = || atiim(&["report", "--root", dir.to_str().unwrap()]);
    let line = |out: &std::process::Output| {
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .find(|l| l.starts_with("pair "))
            .map(str::to_string)
            .unwrap_or_default()
    };
    let r = report();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(
        line(&r).contains("compare") && line(&r).contains("rebuilt"),
        "{}",
        line(&r)
    );
    let folder = dir.join("reports/pair");
    assert!(folder.join("compare.json").is_file());
    assert!(folder.join("inputs-compare.json").is_file());
    let md = std::fs::read_to_string(dir.join("reports/index.md")).unwrap();
    assert!(md.contains("(pair/compare.md)"), "{md}");
    assert!(md.contains("tire B: AICc → d-only"), "{md}");
    let html = std::fs::read_to_string(dir.join("reports/index.html")).unwrap();
    assert!(html.contains("href=\"pair/compare.html\""), "{html}");
    // Nothing changed: up to date.
    let r = report();
    assert!(line(&r).contains("up to date"), "{}", line(&r));
    // A compared experiment changes: rebuilt, naming the file.
    let mut text = std::fs::read_to_string(&four).unwrap();
    text.push_str("# edited\n");
    std::fs::write(&four, text).unwrap();
    let r = report();
    assert!(line(&r).contains("rebuilt"), "{}", line(&r));
    assert!(String::from_utf8_lossy(&r.stderr).contains("four.toml"));
    // A comparison file with one experiment is an error naming it; the others go on.
    std::fs::write(
        dir.join("comparisons/bad.toml"),
        "experiments = [\"../experiments/four.toml\"]\n",
    )
    .unwrap();
    let r = report();
    assert_eq!(r.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&r.stderr).contains("bad.toml:1"),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(line(&r).contains("up to date"), "{}", line(&r));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped brush experiments, on campaign `campaign` (their own, `brush`, or
/// the twin generated with the direct observation, `brush-direct`).
fn brush_pair(dir: &Path, campaign: &str) -> [PathBuf; 2] {
    ["brush-direct", "brush-brush"].map(|name| {
        let text =
            std::fs::read_to_string(root().join(format!("experiments/{name}.toml"))).unwrap();
        let camp = root().join("datasets/campaigns").join(campaign);
        let text = text.replace(
            "campaign = \"../datasets/campaigns/brush\"",
            &format!("campaign = \"{}\"", camp.display()),
        );
        assert!(
            text.contains(&camp.display().to_string()),
            "{name}: campaign key"
        );
        // Under the brush, the direct campaign's forces sit at a large k_t (the brush
        // tends to the direct reading as k_t grows), where a cross-validation refit
        // from the default 200 steps can stop at the iteration limit and leave the
        // comparison with no CV score to rank: more steps for every fit here.
        assert!(text.contains("seed = 1\n"), "{name}: [fit] seed");
        let text = text.replace("seed = 1\n", "seed = 1\nmax_iterations = 1000\n");
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        p
    })
}

fn first_by(c: &Comparison, crit: &str) -> String {
    let (_, i) = c
        .best_on_tire(0)
        .into_iter()
        .find(|(k, _)| *k == crit)
        .unwrap();
    let i = i.unwrap_or_else(|| {
        let scores: Vec<_> = c
            .experiments
            .iter()
            .map(|e| {
                let s = &e.scores[0];
                let failures: Vec<_> =
                    s.cv.held
                        .iter()
                        .filter_map(|h| h.failure.as_ref())
                        .collect();
                (&e.name, s.criteria, s.cv.rms, failures)
            })
            .collect();
        panic!("{crit}: no experiment ranked: {scores:?}")
    });
    c.experiments[i].name.clone()
}

#[test]
fn the_observation_that_generated_the_campaign_ranks_first_by_aicc_and_cross_validation() {
    let dir = scratch("brush");
    for (campaign, winner) in [("brush", "brush-brush"), ("brush-direct", "brush-direct")] {
        let sub = dir.join(campaign);
        std::fs::create_dir_all(&sub).unwrap();
        let files = brush_pair(&sub, campaign);
        let c = compare_in_pool(2, &files);
        assert_eq!(c.tires, vec!["B".to_string()]);
        // The same numbers and ranking on one thread.
        let one = compare_in_pool(1, &files);
        for (a, b) in c.experiments.iter().zip(&one.experiments) {
            assert_eq!(a.scores, b.scores, "{campaign}: {}", a.name);
        }
        assert_eq!(c.best_on_tire(0), one.best_on_tire(0));
        for crit in ["aicc", "cv_rms", "bic"] {
            assert_eq!(first_by(&c, crit), winner, "{campaign}: {crit}");
        }
        // The generating observation's fit is at the noise level (χ²/dof within
        // 3 standard deviations of 1 for ~150 dof: ±0.35) and predicts held-out
        // conditions as well; the other is not.
        let w = c.experiments.iter().find(|e| e.name == winner).unwrap();
        let red = w.scores[0].criteria.unwrap().reduced_chi2.unwrap();
        assert!((red - 1.0).abs() < 0.35, "{campaign}: χ²_red {red}");
        let cv = w.scores[0].cv.rms.unwrap();
        assert!(cv < 1.5, "{campaign}: cv {cv}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shared_inputs_are_scored_as_one_joint_fit_beside_the_per_tire_fits() {
    let dir = scratch("joint");
    // Tires B and C of the shared-f campaign at 0.06–1 m/s: three groups each.
    let camp = campaign_subset("shared-f", &dir.join("camp"), |cells| {
        (cells[1] == "B" || cells[1] == "C") && cells[7].parse::<f64>().unwrap() <= 1.0
    });
    let base = std::fs::read_to_string(root().join("experiments/shared-f.toml"))
        .unwrap()
        .replace(
            "campaign = \"../datasets/campaigns/shared-f\"",
            &format!("campaign = \"{}\"", camp.display()),
        )
        .replace("tires = [\"B\", \"C\", \"G\"]", "tires = [\"B\", \"C\"]")
        .replace("multistart = 8", "multistart = 2")
        .replace("profiles = true", "profiles = false");
    let joint = dir.join("joint.toml");
    std::fs::write(
        &joint,
        base.replace("name = \"shared-f\"", "name = \"joint\""),
    )
    .unwrap();
    let sep = dir.join("sep.toml");
    std::fs::write(
        &sep,
        base.replace("name = \"shared-f\"", "name = \"sep\"")
            .replace("shared = true\n", ""),
    )
    .unwrap();
    let files = [joint, sep];
    let c = compare_in_pool(2, &files);
    let one = compare_in_pool(1, &files);
    for (a, b) in c.experiments.iter().zip(&one.experiments) {
        assert_eq!(a.joint, b.joint, "{}: 1 vs 2 threads", a.name);
        assert_eq!(a.scores, b.scores, "{}: 1 vs 2 threads", a.name);
    }
    let j = atiim::report::compare::compare_json(&c);
    let (jj, js) = (&j["joint"]["joint"], &j["joint"]["sep"]);
    // One f for both tires: 1 + 2·3 free inputs, against 2·4 fitted per tire.
    assert_eq!(jj["n_free"], 7);
    assert_eq!(js["n_free"], 8);
    assert_eq!(jj["n_data"], 108);
    assert_eq!(js["n_data"], 108);
    for (name, e) in [("joint", jj), ("sep", js)] {
        // The joint χ² is the sum of the tires' rows; the held-out rows pool.
        let f = |v: &Value| v.as_f64().unwrap();
        let tires = ["B", "C"].map(|t| &j["tires"][t][name]);
        let chi2: f64 = tires.iter().map(|t| f(&t["chi2"])).sum();
        assert!(rel_close(f(&e["chi2"]), chi2, 1e-9), "{name}");
        assert_eq!(e["cv_rows"], 108, "{name}");
        let pooled: f64 = tires
            .iter()
            .map(|t| f(&t["cv_rms"]).powi(2) * f(&t["cv_rows"]))
            .sum::<f64>()
            / 108.0;
        assert!(rel_close(f(&e["cv_rms"]).powi(2), pooled, 1e-12), "{name}");
        let k = f(&e["n_free"]);
        assert!(rel_close(f(&e["aic"]), f(&e["chi2"]) + 2.0 * k, 1e-12));
        assert!(rel_close(
            f(&e["bic"]),
            f(&e["chi2"]) + k * 108f64.ln(),
            1e-12
        ));
    }
    // A joint refit's vector names the shared input once and each tire's own.
    let refit = jj["cv_held_out"][0]["refit"].as_object().unwrap();
    assert!(refit.contains_key("f") && refit.contains_key("B.d") && refit.contains_key("C.l"));
    assert!(j["ranked_first"]["joint"]["aicc"].is_string());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A cross-validation refit whose training rows cannot determine its free inputs (a
/// joint fit of f shared, d and ∇z per tire: 5 inputs, and 2 tests — 4 rows — left
/// when the 4 kN group is held out) has no prediction, as the same problem fitted
/// alone is refused: it scored the solver's start before. The other experiment's CV
/// stands, and with one CV score the comparison names no CV winner.
#[test]
fn a_refit_with_fewer_training_rows_than_free_inputs_scores_nothing() {
    let dir = scratch("cv-rows");
    let keep = [
        "B-c1-v0.06-br150",
        "C-c1-v0.06-br150",
        "B-c3-v0.06-br150-r1",
        "B-c3-v0.06-br200-r1",
        "C-c3-v0.06-br150-r1",
        "C-c3-v0.06-br200-r1",
    ];
    let camp = campaign_subset("rig-table3", &dir.join("c"), |row| keep.contains(&row[0]));
    let write = |name: &str, body: &str| {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(
            &p,
            format!(
                "name = \"{name}\"\ncampaign = \"{}\"\nout = \"out-{name}\"\n{body}\
                 [parameters.l]\ninit = 6.5e-6\nvary = false\n[fit]\nmultistart = 1\nprofiles = false\n\
                 [model]\nobservation = \"direct\"\n",
                camp.display()
            ),
        )
        .unwrap();
        p
    };
    let a = write(
        "cvA",
        "[parameters.f]\ninit = 0.005\nmin = 1e-4\nmax = 1.0\nshared = true\n",
    );
    let b = write(
        "cvB",
        "[parameters.f]\ninit = 0.005\nvary = false\n[parameters.gradz]\ninit = 0.35\nvary = false\n",
    );
    let c = run_ok(&["compare"], &[&a, &b], &dir.join("cmp"), "compare");
    for tire in ["B", "C"] {
        let t = &c["tires"][tire];
        assert!(t["cvA"]["cv_rms"].is_null(), "{tire}: {}", t["cvA"]);
        let held = t["cvA"]["cv_held_out"].as_array().unwrap();
        let g = held
            .iter()
            .find(|h| h["load_N"] == 4000.0)
            .expect("the 4 kN group");
        assert_eq!(
            g["failure"],
            "4 training rows (data and prior rows) for 5 free inputs: a refit needs at least as many"
        );
        assert!(g["sum_sq"].is_null());
        assert!(
            t["cvB"]["cv_rms"].as_f64().is_some_and(f64::is_finite),
            "{}",
            t["cvB"]
        );
    }
    let firsts = &c["ranked_first"];
    for t in ["B", "C"] {
        assert!(firsts["tires"][t]["cv_rms"].is_null(), "{firsts}");
    }
    assert!(firsts["joint"]["cv_rms"].is_null(), "{firsts}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 30: under `repeatability = "auto"` each fit widens its own σ by the scatter its
/// residuals show, so the direct observation (|F_x| ≈ 0.3 F_z predicted at free rolling,
/// ≈ 0.01 F_z measured) earned σ 30 times the brush fit's there and won tire G's
/// cross-validation on the shipped brush-generated campaign (3.789 vs 4.017). Scored
/// with one σ per row (the tightest fit's), the generating observation ranks first
/// by every criterion on every tire, its own χ² unchanged and the other's rescored up.
#[test]
fn the_shipped_observation_comparison_scores_both_with_one_sigma_and_ranks_brush_first() {
    let dir = scratch("yardstick");
    let brush = root().join("experiments/rig-table3.toml");
    let direct = root().join("experiments/rig-table3-direct.toml");
    let c = run_ok(
        &["compare"],
        &[&brush, &direct],
        &dir.join("cmp"),
        "compare",
    );
    let fit = |exp: &Path, name: &str| run_ok(&["fit"], &[exp], &dir.join(name), "fit");
    let (fb, fd) = (fit(&brush, "fit-brush"), fit(&direct, "fit-direct"));
    for t in ["B", "C", "G"] {
        // where either fit widened its σ by the replicates' scatter they differ and the
        // brush fit's are the yardstick; where neither did (C: the direct fit's screen
        // leaves out the replicate pair its misfit scatters, docs/model.md §7) they are
        // one σ already and no yardstick is named
        let widened = |f: &Value| f["tires"][t]["repeatability"]["applied"] == true;
        let differs = widened(&fb) || widened(&fd);
        if !differs {
            assert!(c["sigma_from"][t].is_null(), "{t}: {}", c["sigma_from"]);
        } else {
            assert_eq!(
                c["sigma_from"][t], "rig-table3",
                "{t}: the brush fit's σ are tightest"
            );
        }
        for crit in ["reduced_chi2", "aic", "aicc", "bic", "cv_rms"] {
            assert_eq!(
                c["ranked_first"]["tires"][t][crit], "rig-table3",
                "{t}: {crit}"
            );
        }
        let chi2 = |v: &Value| v["chi2"].as_f64().unwrap();
        // the yardstick's own fit: the same χ² (the same deterministic fit)
        assert!(
            rel_close(
                chi2(&c["tires"][t]["rig-table3"]),
                chi2(&fb["tires"][t]),
                1e-12
            ),
            "{t}"
        );
        // the direct fit's σ are wider than the brush fit's at free rolling: rescored up
        // (with one σ already, its own χ²)
        let (scored, own) = (
            chi2(&c["tires"][t]["rig-table3-direct"]),
            chi2(&fd["tires"][t]),
        );
        if differs {
            assert!(scored > 2.0 * own, "{t}: {scored} vs its own {own}");
        } else {
            assert!(
                rel_close(scored, own, 1e-12),
                "{t}: {scored} vs its own {own}"
            );
        }
    }
    let md = std::fs::read_to_string(dir.join("cmp/compare.md")).unwrap();
    assert!(md.contains("scored with the σ of **rig-table3**"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A copy of rig-table3 with tire B's tests only, F_x scaled by `fx_scale` (maps
/// linked, the compounds file by its absolute path).
fn rig_b_copy(dir: &Path, name: &str, fx_scale: f64) -> PathBuf {
    let src = root().join("datasets/campaigns/rig-table3");
    let dst = dir.join(name);
    std::fs::create_dir_all(&dst).unwrap();
    let toml = std::fs::read_to_string(src.join("campaign.toml")).unwrap();
    let compounds = root().join("datasets/materials/compounds.toml");
    let toml = toml.replace(
        "compounds = \"../../materials/compounds.toml\"",
        &format!("compounds = \"{}\"", compounds.display()),
    );
    assert!(toml.contains(&compounds.display().to_string()));
    std::fs::write(dst.join("campaign.toml"), toml).unwrap();
    std::os::unix::fs::symlink(src.join("maps"), dst.join("maps")).unwrap();
    let csv = std::fs::read_to_string(src.join("tests.csv")).unwrap();
    let mut lines = csv.lines();
    let head = lines.next().unwrap();
    let cols: Vec<&str> = head.split(',').collect();
    let at = |c: &str| cols.iter().position(|x| *x == c).unwrap();
    let (tire, fx) = (at("tire"), at("fx_N"));
    let mut out = vec![head.to_string()];
    for l in lines {
        let mut f: Vec<String> = l.split(',').map(String::from).collect();
        if f[tire] == "B" {
            if fx_scale != 1.0 {
                f[fx] = (fx_scale * f[fx].parse::<f64>().unwrap()).to_string();
            }
            out.push(f.join(","));
        }
    }
    std::fs::write(dst.join("tests.csv"), out.join("\n") + "\n").unwrap();
    dst
}

/// Issue 32: "did the new campaign change anything?" One experiment on two
/// campaigns: identical data give a shift of exactly 0 (the fit is deterministic),
/// so z = 0 and "consistent"; forces 20 % higher move the brush stiffness and the
/// friction inputs far beyond their standard errors ("shifted", |z| ≥ 3); the
/// record holds Δ = second − first and s_Δ = √(s₁² + s₂²) (the stated closed form).
#[test]
fn one_experiment_on_two_campaigns_reports_each_inputs_shift_and_verdict() {
    let dir = scratch("campaigns");
    let exp = root().join("experiments/rig-table3.toml");
    let a = rig_b_copy(&dir, "a", 1.0);
    let same = rig_b_copy(&dir, "same", 1.0);
    let more = rig_b_copy(&dir, "more", 1.2);
    let run = |b: &Path, out: &str| {
        let out = dir.join(out);
        let r = atiim(&[
            "compare",
            exp.to_str().unwrap(),
            "--campaign",
            a.to_str().unwrap(),
            "--campaign",
            b.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        for f in ["campaigns.md", "campaigns.html", "shift_B.svg"] {
            assert!(out.join(f).is_file(), "{f}");
        }
        let text = std::fs::read_to_string(out.join("campaigns.json")).unwrap();
        atiim::compare::record::CampaignsRecord::from_json(&text).unwrap()
    };
    let r = run(&same, "cmp-same");
    let b = &r.tires["B"];
    assert_eq!(b.n_tests, [60, 60]);
    for name in ["f", "d", "gradz", "k_t", "f_rr"] {
        let s = &b.inputs[name];
        assert_eq!(s.shift, 0.0, "{name}: identical data, a deterministic fit");
        assert_eq!(s.z, Some(0.0), "{name}");
        assert_eq!(s.verdict, "consistent", "{name}");
    }
    assert_eq!(
        b.inputs["l"].verdict, "not compared",
        "l is not identified on rig-table3"
    );
    let r = run(&more, "cmp-more");
    let b = &r.tires["B"];
    for (name, s) in &b.inputs {
        let (Some(sa), Some(sb), Some(sd)) = (s.stderr[0], s.stderr[1], s.shift_stderr) else {
            continue;
        };
        assert!(rel_close(s.shift, s.value[1] - s.value[0], 1e-12), "{name}");
        assert!(rel_close(sd, (sa * sa + sb * sb).sqrt(), 1e-12), "{name}");
        assert!(rel_close(s.z.unwrap(), s.shift / sd, 1e-12), "{name}");
    }
    let shifted: Vec<&String> = b
        .inputs
        .iter()
        .filter(|(_, s)| s.verdict == "shifted")
        .map(|(n, _)| n)
        .collect();
    assert!(!shifted.is_empty(), "20 % more force: {:?}", b.inputs);
    for n in &shifted {
        assert!(b.inputs[*n].z.unwrap().abs() >= 3.0, "{n}");
    }
    let md = std::fs::read_to_string(dir.join("cmp-more/campaigns.md")).unwrap();
    assert!(
        md.contains("**Bottom line**") && md.contains("shifted (z = "),
        "{md}"
    );
    // refusals: one campaign, the same one twice, two experiments
    let refused = |args: &[&str], want: &str| {
        let r = atiim(args);
        assert_eq!(r.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
    };
    let (e, ca) = (exp.to_str().unwrap(), a.to_str().unwrap());
    refused(
        &["compare", e, "--campaign", ca],
        "--campaign given 1 time(s)",
    );
    refused(
        &["compare", e, "--campaign", ca, "--campaign", ca],
        "is given twice",
    );
    refused(
        &["compare", e, e, "--campaign", ca, "--campaign", ca],
        "compares one experiment on two campaigns; 2 experiments were given",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
