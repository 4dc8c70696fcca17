//! Issue 20, class 4 (checks that came too late or not at all), the cases done so
//! far, each through the release binary: a `fixed` file that holds only some of the
//! fitted tires (the others were silently unfixed), and a params file that lists an
//! input as not identified yet gives it a value (it was silently held), a candidate on
//! ice at 0 °C, what validate says of a fixed file, `[posterior]` keys that cannot
//! sample, `plan --truth-from` and `--target`, a one-test tire made well posed by
//! priors, and a posterior run that does not extend.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-late-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn atiim(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// An experiment on rig-table3 for `tires`, holding d from `fixed`, f free.
fn experiment(dir: &Path, tires: &str, fixed: &Path) -> PathBuf {
    let p = dir.join("e.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"e\"\ncampaign = {:?}\ntires = {tires}\nout = \"out\"\nfixed = {:?}\n\
             [parameters.f]\ninit = 0.01\nmin = 1e-4\nmax = 1.0\n\
             [parameters.gradz]\ninit = 0.35\nvary = false\n[parameters.l]\ninit = 6.5e-6\nvary = false\n\
             [fit]\nmultistart = 1\nprofiles = false\n",
            root().join("datasets/campaigns/rig-table3").display().to_string(),
            fixed.display().to_string()
        ),
    )
    .unwrap();
    p
}

#[test]
fn a_fixed_file_without_a_fitted_tire_is_refused_naming_it() {
    let dir = scratch("tires");
    let fixed = dir.join("params.toml");
    std::fs::write(&fixed, "[tire.B]\nd = 7.5e-3\n").unwrap();
    let e = experiment(&dir, "[\"B\", \"C\"]", &fixed);
    let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("params.toml")
            && err.contains("no [tire.C] here")
            && err.contains("it holds: B"),
        "{err}"
    );
    // With tire B alone it is accepted and d is held.
    let e = experiment(&dir, "[\"B\"]", &fixed);
    let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_input_both_not_identified_and_given_is_refused_at_its_line() {
    let dir = scratch("marked");
    let fixed = dir.join("params.toml");
    std::fs::write(
        &fixed,
        "[tire.B]\nd = 7.5e-3\nl = 5e-5\nnot_identified = [\"l\"]\n",
    )
    .unwrap();
    let e = experiment(&dir, "[\"B\"]", &fixed);
    for args in [
        vec!["fit", e.to_str().unwrap()],
        vec![
            "simulate",
            "--map",
            root()
                .join("datasets/maps/synthetic-4kN-144kPa-s010.csv")
                .to_str()
                .unwrap(),
            "--compounds",
            root()
                .join("datasets/materials/compounds.toml")
                .to_str()
                .unwrap(),
            "--tire",
            "B",
            "--speed",
            "0.06",
            "--slip",
            "-0.1",
            "--ice-temp",
            "-1",
            "--f",
            "0.005",
            "--params",
            fixed.to_str().unwrap(),
        ],
    ] {
        let (code, err) = atiim(&args);
        assert_eq!(code, Some(1), "{}: {err}", args[0]);
        assert!(
            err.contains("params.toml:4:")
                && err.contains(
                    "tire.B.not_identified lists `l`, which the table also gives a value"
                ),
            "{}: {err}",
            args[0]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_n_from_the_command_line_passes_the_files_check() {
    // `atiim plan --n` accepted what `[plan] n` refuses; now one check (1 to 10 000),
    // before any fit, with the flag named.
    let e = root().join("experiments/rig-table3.toml");
    for n in ["0", "20000"] {
        let out = scratch(&format!("plan-{n}"));
        let (code, err) = atiim(&[
            "plan",
            e.to_str().unwrap(),
            "--n",
            n,
            "--out",
            out.join("p").to_str().unwrap(),
        ]);
        assert_eq!(code, Some(1), "{err}");
        assert!(
            err.contains(&format!("--n {n}: between 1 and 10000 tests")),
            "{err}"
        );
        assert!(!out.join("p").exists());
        assert!(!err.contains("fit, tire"), "refused before the fit: {err}");
    }
}

/// A candidate at ice_temp_C = 0 (the model needs ice below its melting point) or
/// −41 °C (Eq. 18 gives no quasi-liquid layer there) is refused at its line by
/// `validate` and by `plan` before any fit, not later in the model naming the
/// experiment.
#[test]
fn a_candidate_on_ice_at_zero_is_refused_at_its_line() {
    for ice in ["0.0", "-41.0"] {
        candidate_on_ice_refused(ice);
    }
}

fn candidate_on_ice_refused(ice: &str) {
    let dir = scratch(&format!("ice{ice}"));
    let text = std::fs::read_to_string(root().join("datasets/candidates/rig-table3.toml"))
        .unwrap()
        .replacen("ice_temp_C = -10.0", &format!("ice_temp_C = {ice}"), 1);
    // the line of the block that holds it
    let line = text.lines().position(|l| l == "[[conditions]]").unwrap() + 1;
    let cand = dir.join("cand.toml");
    std::fs::write(&cand, &text).unwrap();
    let at = format!("{}:{line}: conditions[0]", cand.display());
    let (code, err) = atiim(&["validate", cand.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&at) && err.contains("below 0 °C"), "{err}");
    let e = root().join("experiments/rig-table3.toml");
    let (code, err) = atiim(&[
        "plan",
        e.to_str().unwrap(),
        "--candidates",
        cand.to_str().unwrap(),
        "--out",
        dir.join("plan").to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains(&at) && err.contains("below 0 °C"), "{err}");
    assert!(
        !err.contains("fit rig-table3"),
        "refused before any fit:\n{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `validate` says what `fit` says of a fixed file: an experiment whose fixed file
/// lacks a fitted tire is not `valid`, and a params file's not-identified inputs
/// are named at their line.
#[test]
fn validate_checks_a_fixed_file_as_fit_does() {
    let dir = scratch("validate-fixed");
    let fixed = dir.join("params.toml");
    std::fs::write(&fixed, "[tire.B]\nd = 7.5e-3\n").unwrap();
    let e = experiment(&dir, "[\"B\", \"C\"]", &fixed);
    let (code, err) = atiim(&["validate", e.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("no [tire.C] here"), "{err}");
    // marked inputs: the experiment is refused as fit refuses it, the file warned of
    std::fs::write(&fixed, "[tire.B]\nd = 7.5e-3\nnot_identified = [\"l\"]\n").unwrap();
    let e = experiment(&dir, "[\"B\"]", &fixed);
    let (code, err) = atiim(&["validate", e.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("fixed_allow_unidentified = true"), "{err}");
    let (code, err) = atiim(&["validate", fixed.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains(&format!("{}:3:", fixed.display())) && err.contains("l not identified"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[posterior]` keys that cannot give a posterior are refused at their line before
/// any fit: walkers too few for the sampled inputs (the stretch move needs 2 × dim
/// per ensemble; this used to fail after the fit, without the file), and a run too
/// short to estimate τ, ESS and R̂ (steps = 1 printed NaN and "9 more steps").
#[test]
fn posterior_keys_that_cannot_sample_are_refused_at_their_line() {
    let dir = scratch("posterior-keys");
    let base = format!(
        "name = \"p\"\ncampaign = {:?}\ntires = [\"B\"]\nout = \"out\"\n\
         [parameters.f]\ninit = 0.3\nmin = 1e-3\nmax = 1.0\n[parameters.gradz]\ninit = 0.35\nvary = false\n\
         [parameters.l]\ninit = 6.5e-6\nvary = false\n[model]\nobservation = \"direct\"\n\
         [fit]\nmultistart = 1\nprofiles = false\n[posterior]\n",
        root().join("datasets/campaigns/outdoor").display().to_string()
    );
    let line = base.lines().count() + 1;
    for (keys, words) in [
        // f and d free (the direct observation of the direct campaign `outdoor`: k_t
        // and f_rr, free under the default brush, enter nothing): 2 inputs need
        // 2 × 2 × 4 = 16 walkers
        ("walkers = 8\n", "posterior.walkers = 8: 2 sampled input(s) need at least 2 × 2 walkers in each of the 4 ensembles: 16 or more"),
        ("steps = 1\n", "posterior.steps = 1: must be between 20"),
        ("steps = 30\nburn_in = 25\n", "posterior.burn_in = 25: must be at least 0 and keep 10 of steps = 30"),
    ] {
        let p = dir.join("p.toml");
        std::fs::write(&p, format!("{base}{keys}")).unwrap();
        let key_line = if keys.starts_with("steps = 30") { line + 1 } else { line };
        let (code, err) = atiim(&["posterior", p.to_str().unwrap(), "--out", dir.join("o").to_str().unwrap()]);
        assert_eq!(code, Some(1), "{err}");
        assert!(
            err.contains(&format!("{}:{key_line}:", p.display())) && err.contains(words),
            "{keys}: {err}"
        );
        assert!(!err.contains("starts"), "refused before the fit:\n{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `plan --truth-from` values outside the physical domains are refused before any
/// work (synth used to refuse the design afterwards), and `--target` of an input
/// that is not free lists the free inputs once, not once per tire.
#[test]
fn plan_truth_from_and_target_are_checked_before_any_work() {
    let dir = scratch("plan-flags");
    let truth = dir.join("truth.toml");
    std::fs::write(&truth, "[tire.B]\nd = -1e-3\nf = 0.01\n").unwrap();
    let e = root().join("experiments/rig-table3.toml");
    let out = dir.join("o");
    let (code, err) = atiim(&[
        "plan",
        e.to_str().unwrap(),
        "--truth-from",
        truth.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "{}:2: tire.B.d = -0.001 is outside its physical domain",
            truth.display()
        )),
        "{err}"
    );
    assert!(!err.contains("starts"), "refused before the fit:\n{err}");
    // the same file as [plan] truth_from: validate reads it as plan does
    let e2 = dir.join("e2.toml");
    let text = std::fs::read_to_string(&e)
        .unwrap()
        .replace(
            "../datasets",
            &root().join("datasets").display().to_string(),
        )
        .replace(
            "../reports/rig-table3",
            &dir.join("out2").display().to_string(),
        );
    std::fs::write(
        &e2,
        format!("{text}truth_from = {:?}\n", truth.display().to_string()),
    )
    .unwrap();
    let (code, err) = atiim(&["validate", e2.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!("{}:2: tire.B.d = -0.001", truth.display())),
        "{err}"
    );
    let (code, err) = atiim(&[
        "plan",
        e.to_str().unwrap(),
        "--target",
        "mu_s",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{err}");
    // the shipped rig experiment is under the default brush observation: k_t and
    // f_rr are free too
    assert!(
        err.contains("(free: f, d, gradz, l, k_t, f_rr)"),
        "each input once:\n{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tire of one test (2 data: F_x and ΔT) with four free inputs, two of them with
/// a prior: the prior rows are residual rows of the fit, so it is well posed (it was
/// refused as "2 data for 4 free inputs"). With rows = free inputs there are no
/// degrees of freedom: the reduced χ² is none (null, "—", never NaN), the covariance
/// is not scaled by it (fit.json says why), the verdict says χ² cannot test the
/// model, and f, which a dry −10 °C test does not move, returns its prior sd (the
/// unscaled posterior of a flat direction). With one prior (3 rows for 4 inputs) the
/// fit is refused, the message counting the prior rows. The direct observation keeps
/// the four inputs of the friction the only free ones (the default brush frees k_t
/// and f_rr too).
#[test]
fn a_one_test_tire_with_priors_is_fitted_without_degrees_of_freedom() {
    let dir = scratch("one-test");
    let src = root().join("datasets/campaigns/rig-table3");
    let camp = dir.join("c");
    std::fs::create_dir_all(camp.join("maps")).unwrap();
    let toml = std::fs::read_to_string(src.join("campaign.toml"))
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
    std::fs::write(camp.join("campaign.toml"), toml).unwrap();
    let csv = std::fs::read_to_string(src.join("tests.csv")).unwrap();
    let id = "B-c1-v0.06-br080";
    let row = csv.lines().find(|l| l.starts_with(id)).unwrap();
    std::fs::write(
        camp.join("tests.csv"),
        format!("{}\n{row}\n", csv.lines().next().unwrap()),
    )
    .unwrap();
    let map = format!("maps/{id}.csv");
    std::fs::copy(src.join(&map), camp.join(&map)).unwrap();
    let exp = |priors: &str| {
        let p = dir.join("e.toml");
        std::fs::write(
            &p,
            format!(
                "name = \"e\"\ncampaign = \"c\"\ntires = [\"B\"]\nout = \"out\"\n\
                 [parameters.f]\ninit = 0.01\nmin = 1e-4\nmax = 1.0\n{}\
                 [parameters.d]\ninit = 3e-3\nmin = 1e-5\nmax = 5e-2\n\
                 [parameters.gradz]\ninit = 0.6\nmin = 0.05\nmax = 1.5\n\
                 [parameters.l]\ninit = 2e-5\nmin = 5e-7\nmax = 5e-5\n{}\
                 [model]\nobservation = \"direct\"\n\
                 [fit]\nmultistart = 1\nprofiles = false\n",
                if priors.contains('f') {
                    "prior = { mean = 0.01, sd = 0.005 }\n"
                } else {
                    ""
                },
                if priors.contains('l') {
                    "prior = { mean = 1e-5, sd = 5e-6 }\n"
                } else {
                    ""
                },
            ),
        )
        .unwrap();
        p
    };
    let p = exp("f");
    let (code, err) = atiim(&["fit", p.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("tire B: 2 data and 1 prior rows for 4 free inputs"),
        "{err}"
    );
    let p = exp("fl");
    let (code, err) = atiim(&["fit", p.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let out = dir.join("out");
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    let t = &fit["tires"]["B"];
    assert!(t["reduced_chi2"].is_null(), "{t}");
    assert_eq!(
        t["covariance_scale_rows"],
        "unscaled (no degrees of freedom)"
    );
    assert_eq!(t["covariance_scale"], 1.0);
    let sd = t["params"]["f"]["stderr"].as_f64().unwrap();
    assert!(
        (sd / 0.005 - 1.0).abs() < 0.01,
        "f's stderr {sd} is its prior sd"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(!md.contains("NaN"), "{md}");
    assert!(md.contains("| reduced χ² | — |"), "{md}");
    assert!(md.contains("leave χ² no degrees of freedom"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A posterior with `max_steps = steps` is one run that does not extend: short of
/// the targets it is "not converged", not "stopped at max_steps", and the warning
/// says how to let it extend instead of citing a cap it never reached for.
#[test]
fn a_run_that_does_not_extend_does_not_cite_max_steps() {
    let dir = scratch("one-run");
    let p = dir.join("p.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"p\"\ncampaign = {:?}\ntires = [\"B\"]\nout = \"out\"\n\
             [parameters.f]\ninit = 0.01\nmin = 1e-4\nmax = 1.0\n[parameters.gradz]\ninit = 0.6\nmin = 0.05\nmax = 1.5\n\
             [parameters.l]\ninit = 6.5e-6\nvary = false\n[fit]\nmultistart = 1\nprofiles = false\n\
             [posterior]\nsteps = 60\nmax_steps = 60\n",
            root().join("datasets/campaigns/rig-table3").display().to_string()
        ),
    )
    .unwrap();
    let (code, err) = atiim(&["posterior", p.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let md = std::fs::read_to_string(dir.join("out-posterior/posterior.md")).unwrap();
    assert!(md.contains("\nnot converged: "), "{md}");
    assert!(!md.contains("stopped at max_steps"), "{md}");
    assert!(md.contains("a larger max_steps lets it extend"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `[plan] target` of an input that is not free is refused at its key by `validate`
/// and `plan` (it named a `--target` flag the user never gave); and a plan in which
/// no candidate adds information on the target (l at its bound, candidates at −5 °C
/// ice where the film barely enters) is an error, not exit 0 with 0 tests and a
/// design synth cannot read. Under the default brush observation (the one rig-table3's
/// forces come from; under the direct reading the fit of the re-synthesized data no
/// longer puts l at its bound) k_t and f_rr are free inputs too.
#[test]
fn a_plan_target_is_checked_at_its_key_and_a_plan_of_no_tests_is_refused() {
    let dir = scratch("plan-target");
    let base = format!(
        "name = \"b\"\ncampaign = {:?}\ntires = [\"B\"]\nout = \"out\"\n\
         [model]\nthermal = \"point-source\"\n[fit]\nmultistart = 1\nprofiles = false\n\
         [plan]\ncandidates = \"cand.toml\"\n",
        root()
            .join("datasets/campaigns/rig-table3")
            .display()
            .to_string()
    );
    std::fs::write(
        dir.join("cand.toml"),
        "[[conditions]]\nlabel = \"c1\"\ntires = [\"B\"]\nload_N = 4000.0\ninflation_kPa = 144.8\n\
         tire_temp_C = -1.0\nice_temp_C = -5\nspeeds_mps = [0.06, 1.0]\nslips = [0.0, 0.05, 0.1]\n\
         modes = [\"free_rolling\", \"braking\"]\nthermocouple = true\n",
    )
    .unwrap();
    let e = dir.join("b.toml");
    std::fs::write(&e, format!("{base}target = \"mu_s\"\n")).unwrap();
    let line = base.lines().count() + 1;
    for cmd in ["validate", "plan"] {
        let (code, err) = atiim(&[cmd, e.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{cmd}: {err}");
        assert!(
            err.contains(&format!(
                "b.toml:{line}: plan.target = \"mu_s\": not a free input of this experiment (free: f, d, gradz, l, k_t, f_rr)"
            )),
            "{cmd}: {err}"
        );
        assert!(!err.contains("starts"), "refused before the fit:\n{err}");
    }
    std::fs::write(&e, format!("{base}target = \"l\"\n")).unwrap();
    let (code, err) = atiim(&["plan", e.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("adds information on --target l: nothing to plan"),
        "{err}"
    );
    assert!(!dir.join("out-plan/plan-design.toml").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
