//! Issue 20, class 1: no success status that is not one. Each case builds the
//! situation and runs the release binary:
//! - nothing to fit (every input `vary = false`): `fit`, `posterior` and `validate`
//!   refuse it with one message, instead of "converged" over empty tables;
//! - solver settings outside the domains where each convergence test can fail
//!   (`x_scale = 1e-200` overflowed the step test into "inf ≤ xtol", `1e20` and
//!   `ftol = 1` passed after one step) are refused by key and line;
//! - at the extremes still allowed, a `converged` fit is at the optimum: its values
//!   agree with the default settings' fit;
//! - a prior whose mean lies outside its input's bounds is refused by key and line,
//!   and fit.json says which rows the χ²_red scaling of the covariance counts.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-status-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// (exit code, stderr) of `atiim ARGS`.
fn atiim(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .env("ATIIM_PROGRESS", "plain")
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// An experiment on rig-table3 for tire B: `params` under [parameters], `fit` under
/// [fit] (after multistart = 2, profiles = false).
fn experiment(dir: &Path, name: &str, params: &str, fit: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(
        &p,
        format!(
            "name = \"{name}\"\ncampaign = {:?}\ntires = [\"B\"]\nout = \"out-{name}\"\n\n\
             {params}\n[fit]\nmultistart = 2\nprofiles = false\n{fit}\n",
            root()
                .join("datasets/campaigns/rig-table3")
                .display()
                .to_string()
        ),
    )
    .unwrap();
    p
}

const FREE: &str = "[parameters.f]\ninit = 0.01\nmin = 1e-4\nmax = 1.0\n\
                    [parameters.gradz]\ninit = 0.6\nmin = 0.05\nmax = 1.5\n\
                    [parameters.l]\ninit = 2e-5\nmin = 5e-7\nmax = 5e-5\n";

fn fit_json(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("fit.json")).unwrap()).unwrap()
}

#[test]
fn nothing_to_fit_is_an_error_for_fit_posterior_and_validate() {
    let dir = scratch("fixed");
    let held = "[parameters.f]\ninit = 0.005\nvary = false\n\
                [parameters.d]\ninit = 7.5e-3\nvary = false\n\
                [parameters.gradz]\ninit = 0.35\nvary = false\n\
                [parameters.l]\ninit = 6.5e-6\nvary = false\n\
                [parameters.k_t]\ninit = 2.5e7\nvary = false\n\
                [parameters.f_rr]\ninit = 1.2e-2\nvary = false\n";
    // k_t and f_rr held too: under the default brush observation they are free
    let e = experiment(&dir, "held", held, "");
    let e = e.to_str().unwrap();
    let out = dir.join("out");
    for cmd in ["fit", "posterior"] {
        let (code, err) = atiim(&[cmd, e, "--out", out.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{cmd}: {err}");
        assert!(
            err.contains("held.toml")
                && err.contains("nothing to fit: every input is `vary = false`"),
            "{cmd}: {err}"
        );
        assert!(!out.join("fit.json").exists(), "{cmd} wrote a report");
    }
    let (code, err) = atiim(&["validate", e]);
    assert_eq!(code, Some(1), "validate: {err}");
    assert!(err.contains("nothing to fit"), "validate: {err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn solver_settings_outside_their_domains_are_refused_by_key_and_line() {
    let dir = scratch("domains");
    // [fit] starts at line 18 of the file (4 header lines, a blank one, 12 of FREE,
    // a blank one); its keys follow multistart and profiles.
    for (body, want) in [
        (
            "x_scale = 1e-200",
            "fit.x_scale = 1e-200: each scale must be in [1e-6, 1e6]",
        ),
        (
            "x_scale = 1e20",
            "fit.x_scale = 1e20: each scale must be in [1e-6, 1e6]",
        ),
        ("ftol = 1.0", "fit.ftol = 1.0: must be at most 1e-4"),
        ("xtol = 0.5", "fit.xtol = 0.5: must be at most 1e-4"),
        (
            "step_bound = 1e9",
            "fit.step_bound = 1000000000.0: must be in [1e-3, 1e4]",
        ),
    ] {
        let e = experiment(&dir, "e", FREE, body);
        let text = std::fs::read_to_string(&e).unwrap();
        let line = text.lines().position(|l| l == body).unwrap() + 1;
        let (code, err) = atiim(&[
            "fit",
            e.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ]);
        assert_eq!(code, Some(1), "{body}: {err}");
        assert!(
            err.contains(&format!("e.toml:{line}:")) && err.contains(want),
            "{body}: {err}"
        );
        let (code, verr) = atiim(&["validate", e.to_str().unwrap()]);
        assert_eq!(code, Some(1), "validate {body}: {verr}");
        assert!(verr.contains(want), "validate {body}: {verr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_converged_fit_at_the_allowed_extremes_is_at_the_optimum() {
    // The loosest tolerances and the smallest and largest fixed scales still allowed:
    // each fit either says it did not converge, or its identified values agree with
    // the default settings' fit within a tenth of their stderr (the optimum, not a
    // point where a test passed early).
    let dir = scratch("extremes");
    let base = experiment(&dir, "base", FREE, "");
    let (code, err) = atiim(&["fit", base.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let reference = fit_json(&dir.join("out-base"));
    let mut converged = 0;
    for (k, body) in [
        "ftol = 1e-4\nxtol = 1e-4\ngtol = 1e-4",
        "x_scale = 1e-6",
        "x_scale = 1e6\nxtol = 1e-4",
    ]
    .iter()
    .enumerate()
    {
        let name = format!("x{k}");
        let e = experiment(&dir, &name, FREE, body);
        let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
        assert_eq!(code, Some(0), "{body}: {err}");
        let j = fit_json(&dir.join(format!("out-{name}")));
        let t = &j["tires"]["B"];
        if t["status"] != "converged" {
            continue;
        }
        converged += 1;
        for p in ["f", "d", "gradz"] {
            let (a, b) = (&t["params"][p], &reference["tires"]["B"]["params"][p]);
            let se = b["stderr"].as_f64().unwrap();
            let diff = (a["value"].as_f64().unwrap() - b["value"].as_f64().unwrap()).abs();
            assert!(
                diff <= 0.1 * se,
                "{body}: {p} {} vs {} (stderr {se}) though `converged`",
                a["value"],
                b["value"]
            );
        }
    }
    assert!(converged >= 1, "at least one extreme setting converges");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_prior_mean_outside_the_bounds_is_refused_and_fit_json_names_the_scaled_rows() {
    let dir = scratch("prior");
    let bad = format!(
        "{FREE}[parameters.d]\nmin = 1e-3\nmax = 5e-2\nprior = {{ mean = 1e-4, sd = 1e-5 }}\n"
    );
    let e = experiment(&dir, "bad", &bad, "");
    let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    let text = std::fs::read_to_string(&e).unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("prior = "))
        .unwrap()
        + 1;
    assert!(
        err.contains(&format!("bad.toml:{line}:"))
            && err.contains(
                "parameters.d.prior: mean = 0.0001 lies outside the bounds [0.001, 0.05]"
            ),
        "{err}"
    );
    // A prior inside the bounds: the covariance is scaled over data and prior rows.
    let good = format!(
        "{FREE}[parameters.d]\nmin = 1e-3\nmax = 5e-2\nprior = {{ mean = 7.5e-3, sd = 1e-3 }}\n"
    );
    let e = experiment(&dir, "good", &good, "");
    let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let t = &fit_json(&dir.join("out-good"))["tires"]["B"];
    assert_eq!(t["covariance_scale_rows"], "data and prior rows");
    let plain = experiment(&dir, "plain", FREE, "");
    assert_eq!(atiim(&["fit", plain.to_str().unwrap()]).0, Some(0));
    let t = &fit_json(&dir.join("out-plain"))["tires"]["B"];
    assert_eq!(t["covariance_scale_rows"], "data rows");
    let s = t["covariance_scale"].as_f64().unwrap();
    assert!((s - t["reduced_chi2"].as_f64().unwrap()).abs() <= 1e-12 * s);
    let _ = std::fs::remove_dir_all(&dir);
}

/// What a `fixed` file leaves free counts too: a fixed file that holds every input
/// the experiment frees is "nothing to fit" for `fit` and `validate` (it said
/// `converged` over zero inputs). An input written free under [parameters] is
/// fitted although the fixed file holds it (from the file's value); the default-free
/// inputs the file holds stay held.
#[test]
fn a_fixed_file_that_holds_every_free_input_is_nothing_to_fit() {
    let dir = scratch("fixed-all");
    std::fs::write(
        dir.join("held-all.toml"),
        "[tire.B]\nf = 4.4e-3\nd = 7.5e-3\ngradz = 0.377\nl = 6.5e-6\nk_t = 2.5e7\nf_rr = 1.2e-2\n",
    )
    .unwrap();
    // the default brush observation frees k_t and f_rr as well: the file holds them
    let e = experiment(&dir, "all", "fixed = \"held-all.toml\"\n", "");
    for cmd in ["fit", "validate"] {
        let (code, err) = atiim(&[cmd, e.to_str().unwrap()]);
        assert_eq!(code, Some(1), "{cmd}: {err}");
        assert!(
            err.contains("nothing to fit for tire B: the fixed file")
                && err.contains(
                    "holds every input this experiment frees (f, d, gradz, l, k_t, f_rr)"
                ),
            "{cmd}: {err}"
        );
    }
    let e = experiment(
        &dir,
        "free-f",
        "fixed = \"held-all.toml\"\n[parameters.f]\nmin = 1e-4\nmax = 1.0\n",
        "",
    );
    let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let t = &fit_json(&dir.join("out-free-f"))["tires"]["B"];
    assert_eq!(t["params"]["f"]["vary"], true, "{t}");
    assert_eq!(
        t["params"]["f"]["start"], 4.4e-3,
        "from the fixed file: {t}"
    );
    for held in ["d", "gradz", "l", "k_t", "f_rr"] {
        assert_eq!(t["params"][held]["vary"], false, "{held}: {t}");
        assert_eq!(t["params"][held]["source"], "fixed", "{held}: {t}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fit stopped by its iteration limit is no optimum: it says so first among its
/// quality warnings, on stdout, in report.md and in params.toml's header; a fit that
/// takes inputs from that params.toml as `fixed` repeats the warning.
#[test]
fn a_fit_that_did_not_converge_says_so_wherever_its_values_go() {
    let dir = scratch("max-iter");
    let e = experiment(&dir, "short", FREE, "max_iterations = 2\n");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["fit", e.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("tire B: max_iterations"), "{stdout}");
    let said = "the fit did not converge (max_iterations: the iteration limit was reached)";
    assert!(stdout.contains(&format!("  warning: {said}")), "{stdout}");
    let out = dir.join("out-short");
    let params = std::fs::read_to_string(out.join("params.toml")).unwrap();
    assert!(
        params.starts_with(&format!("# WARNING, tire B: {said}")),
        "{params}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert_eq!(md.matches(said).count(), 1, "said once: {md}");
    let user = experiment(
        &dir,
        "user",
        &format!(
            "fixed = {:?}\nfixed_allow_unidentified = true\n[parameters.f]\nvary = false\ninit = 0.005\n[parameters.gradz]\nvary = false\ninit = 0.35\n[parameters.l]\nvary = false\ninit = 6.5e-6\n[parameters.mu_s]\ninit = 0.1\nmin = 0.01\nmax = 0.5\n",
            out.join("params.toml").display().to_string()
        ),
        "",
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["fit", user.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("comes from a fit that warned: the fit did not converge (max_iterations"),
        "{stdout}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
