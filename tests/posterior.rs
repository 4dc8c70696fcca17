//! `atiim posterior`: on a problem whose likelihood is exactly Gaussian the
//! posterior.json moments are the analytic ones within their Monte-Carlo error;
//! `--until-ess` reaches its target or says it stopped at max_steps; `[posterior]`
//! keys are checked by line; the same seed gives the same bytes at 1 and 2 threads.

mod common;

use atiim::calibrate::experiment;
use atiim::calibrate::fit::ExperimentFit;
use atiim::calibrate::problem::{ParameterSet, Residuals};
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::{Param, Transform};
use atiim::model::ModelError;
use atiim::parameters::{Loss, Parameter};
use atiim::posterior::experiment::{ExperimentPosterior, GroupPosterior};
use atiim::posterior::run::{sample_problem, Convergence};
use atiim::posterior::settings::{posterior_settings, Noise, PosteriorSettings};
use atiim::report::posterior::write_posterior_report;
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-posterior-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// r = (A z − b)/σ: the likelihood exp(−½ Σ r²) is exactly Gaussian in z, with
/// covariance (JᵀJ)⁻¹ and mean (JᵀJ)⁻¹ Jᵀ b/σ, J = A/σ.
struct Linear {
    a: DMatrix<f64>,
    b: DVector<f64>,
    sigma: f64,
}

impl Residuals for Linear {
    fn n_params(&self) -> usize {
        self.a.ncols()
    }
    fn n_residuals(&self) -> usize {
        self.a.nrows()
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        let r = (&self.a * DVector::from_column_slice(z) - &self.b) / self.sigma;
        out.copy_from_slice(r.as_slice());
        Ok(())
    }
}

/// Three inputs: μ_s and β sampled linearly, d in ln d (so its SI draws are
/// lognormal); correlated through A; bounds far (> 30 sd) from the mass.
fn linear_problem() -> (Linear, ParameterSet, DVector<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(
        6,
        3,
        &[
            1.0, 0.5, 0.0, //
            0.8, 1.0, 0.2, //
            0.0, 0.3, 1.0, //
            1.0, -0.4, 0.5, //
            0.2, 0.9, -0.3, //
            0.5, 0.1, 0.7,
        ],
    );
    let b = DVector::from_column_slice(&[0.3, 0.1, -6.5, -3.2, 0.4, -4.0]);
    let sigma = 0.05;
    let j = &a / sigma;
    let cov = (j.transpose() * &j).try_inverse().unwrap();
    let mean = &cov * j.transpose() * (&b / sigma);
    let free = ParameterSet(vec![
        Parameter {
            transform: Transform::Linear,
            ..Parameter::free(Param::MuS, mean[0] - 5.0, mean[0] + 5.0)
        },
        Parameter {
            transform: Transform::Linear,
            ..Parameter::free(Param::Beta, mean[1] - 5.0, mean[1] + 5.0)
        },
        Parameter {
            transform: Transform::Log,
            ..Parameter::free(Param::D, (mean[2] - 5.0).exp(), (mean[2] + 5.0).exp())
        },
    ]);
    (Linear { a, b, sigma }, free, mean, cov)
}

/// A fixed-length run (no extension) with the stated σ: the problems here are
/// checked against their exact posteriors under the stated noise.
fn settings(steps: usize, burn_in: usize) -> PosteriorSettings {
    PosteriorSettings {
        steps,
        burn_in,
        until_ess: None,
        ..PosteriorSettings::defaults(PathBuf::from("unused"), Noise::Stated)
    }
}

fn group(
    name: &str,
    free: ParameterSet,
    sampled: atiim::posterior::run::Sampled,
) -> GroupPosterior {
    GroupPosterior {
        name: name.into(),
        tires: vec![name.into()],
        entries: free
            .iter()
            .map(|f| atiim::calibrate::problem::JointEntry {
                tire: Some(name.into()),
                param: f.param,
            })
            .collect(),
        names: free.iter().map(|f| f.param.name().to_string()).collect(),
        free,
        sampled,
    }
}

fn no_fit() -> ExperimentFit {
    ExperimentFit {
        name: "linear-gaussian".into(),
        campaign: "none".into(),
        synthetic: true,
        truth: Default::default(),
        loss: Loss::Linear,
        film: FilmSolver::Approx,
        variant: Default::default(),
        beta: 1.0,
        tires: Vec::new(),
        shared: None,
        speed_range: (0.0, 0.0),
        campaign_warnings: Vec::new(),
        joint: None,
    }
}

#[test]
fn posterior_json_of_a_linear_gaussian_problem_has_the_analytic_moments() {
    let (problem, free, mean, cov) = linear_problem();
    let s = settings(4000, 1000);
    // Start away from the mean (1 sd off in each coordinate), with no stderr
    // given: the burn-in has to find the mass.
    let start: Vec<f64> = (0..3).map(|k| mean[k] + cov[(k, k)].sqrt()).collect();
    let sampled = sample_problem(
        &problem,
        &free,
        Loss::Linear,
        &start,
        &[None, None, None],
        &s,
        s.seed,
        &|_, _| {},
    )
    .unwrap();
    let post = ExperimentPosterior {
        fit: no_fit(),
        settings: s,
        groups: vec![group("T", free, sampled)],
    };
    let dir = scratch("gauss");
    write_posterior_report(&post, &Default::default(), &dir).unwrap();
    // the page renders the Markdown's `code` as <code> (issue 32: 16 raw backticks)
    let html = std::fs::read_to_string(dir.join("posterior.html")).unwrap();
    assert!(!html.contains('`'), "a raw backtick in posterior.html");
    assert!(html.contains("<code>"), "no <code> in posterior.html");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("posterior.json")).unwrap())
            .unwrap();
    let t = &j["tires"]["T"];
    assert_eq!(t["status"], "converged", "{t}");
    let acc = t["acceptance_fraction"].as_f64().unwrap();
    assert!((0.2..0.8).contains(&acc), "acceptance {acc}");
    let p = |n: &str, k: &str| t["params"][n][k].as_f64().unwrap();
    // Linear inputs: mean within 4 Monte-Carlo standard errors sd/√ESS, variance
    // within 4·√(2/ESS) relative (standard error of a variance estimate), the
    // covariance between them within 4·√((1 + ρ²)/ESS)·sd_a·sd_b.
    for (k, n) in ["mu_s", "beta"].into_iter().enumerate() {
        let sd = cov[(k, k)].sqrt();
        let ess = p(n, "ess");
        assert!(ess > 400.0, "{n}: ESS {ess}");
        assert!(p(n, "rhat") < 1.01, "{n}: R̂ {}", p(n, "rhat"));
        let err = (p(n, "mean") - mean[k]).abs();
        assert!(
            err < 4.0 * sd / ess.sqrt(),
            "{n}: mean off by {err} (sd {sd}, ESS {ess})"
        );
        let rel = p(n, "sd").powi(2) / cov[(k, k)] - 1.0;
        assert!(
            rel.abs() < 4.0 * (2.0 / ess).sqrt(),
            "{n}: variance {rel:+.3} relative"
        );
        // The 95 % interval of a normal: mean ± 1.96 sd, each end within 4 MC errors
        // of a quantile (≈ 2.1 sd/√ESS at 2.5 %).
        for (q, z) in [("q025", -1.959964), ("q975", 1.959964)] {
            let want = mean[k] + z * sd;
            assert!(
                (p(n, q) - want).abs() < 4.0 * 2.2 * sd / ess.sqrt(),
                "{n} {q}: {} vs {want}",
                p(n, q)
            );
        }
    }
    let c01 = t["covariance"]["mu_s"]["beta"].as_f64().unwrap();
    let (s0, s1) = (cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt());
    let rho = cov[(0, 1)] / (s0 * s1);
    let ess = p("mu_s", "ess").min(p("beta", "ess"));
    assert!(
        (c01 - cov[(0, 1)]).abs() < 4.0 * ((1.0 + rho * rho) / ess).sqrt() * s0 * s1,
        "cov(μ_s, β) {c01} vs {}",
        cov[(0, 1)]
    );
    // d sampled in ln d, reported in SI: its median is exp(mean of ln d) (within
    // 4 × 1.25 sd/√ESS in ln d), its mean exp(μ + σ²/2) (lognormal).
    let (mz, sz) = (mean[2], cov[(2, 2)].sqrt());
    let ess = p("d", "ess");
    let med = p("d", "median").ln();
    assert!(
        (med - mz).abs() < 4.0 * 1.2533 * sz / ess.sqrt(),
        "ln median {med} vs {mz}"
    );
    let want_mean = (mz + 0.5 * sz * sz).exp();
    assert!(
        (p("d", "mean") / want_mean - 1.0).abs() < 4.0 * sz / ess.sqrt(),
        "d mean {} vs {want_mean}",
        p("d", "mean")
    );
    assert_eq!(t["params"]["d"]["log_space"], true);
    assert!(t["params"]["d"]["prior"]
        .as_str()
        .unwrap()
        .starts_with("log-uniform"));
    // The chains are there, one row per walker and step.
    let chains = std::fs::metadata(dir.join("chains_T.parquet")).unwrap();
    assert!(chains.len() > 1000);
    for f in [
        "corner_T.svg",
        "trace_T.svg",
        "posterior.md",
        "posterior.html",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
}

#[test]
fn until_ess_reaches_its_target_or_says_it_stopped_at_max_steps() {
    let (problem, free, mean, _) = linear_problem();
    let start: Vec<f64> = mean.iter().copied().collect();
    let run = |s: &PosteriorSettings| {
        sample_problem(
            &problem,
            &free,
            Loss::Linear,
            &start,
            &[None; 3],
            s,
            3,
            &|_, _| {},
        )
        .unwrap()
    };
    // 600 steps give well under 3000 (τ ≈ 10–20 steps, 32 walkers): extended.
    let reach = PosteriorSettings {
        until_ess: Some(3000),
        max_steps: 40_000,
        ..settings(600, 200)
    };
    let got = run(&reach);
    assert_eq!(got.convergence, Convergence::Converged);
    assert!(
        got.chains.steps_run > 600,
        "extended: {} steps",
        got.chains.steps_run
    );
    for q in &got.params {
        assert!(
            q.ess >= 3000.0 && q.rhat <= 1.01,
            "ESS {} R̂ {}",
            q.ess,
            q.rhat
        );
    }
    assert!(
        got.warnings.iter().all(|w| !w.contains("not converged")),
        "{:?}",
        got.warnings
    );
    // The same target with max_steps = 800: stopped there, and it says so.
    let capped = PosteriorSettings {
        max_steps: 800,
        ..reach
    };
    let got = run(&capped);
    assert_eq!(got.chains.steps_run, 800);
    assert!(
        matches!(got.convergence, Convergence::StoppedAtMaxSteps { more_steps } if more_steps > 0),
        "{:?}",
        got.convergence
    );
    assert!(
        got.warnings
            .iter()
            .any(|w| w.contains("stopped at max_steps = 800") && w.contains("more steps")),
        "{:?}",
        got.warnings
    );
    // Extending is continuing: the first 600 steps are those of a run of 600.
    let short = run(&settings(600, 200));
    assert_eq!(
        short.chains.samples[..],
        got.chains.samples[..short.chains.samples.len()]
    );
}

/// `outdoor` is a direct campaign: its experiments say so (under the default brush
/// k_t and f_rr would be sampled too, 3 inputs instead of d alone). Appended after
/// the `[posterior]` keys, so their line numbers stay as the tests state them.
const DIRECT: &str = "[model]\nobservation = \"direct\"\n";

fn write_experiment(dir: &Path, posterior: &str) -> PathBuf {
    let camp = root().join("datasets/campaigns/outdoor");
    let p = dir.join("exp.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"small\"\ncampaign = \"{}\"\ntires = [\"B\"]\n[parameters.f]\nvary = false\ninit = 0.3\n[parameters.gradz]\nvary = false\ninit = 0.35\n[parameters.l]\nvary = false\ninit = 6.5e-6\n[fit]\nmultistart = 1\nprofiles = false\n[posterior]\n{posterior}{DIRECT}",
            camp.display()
        ),
    )
    .unwrap();
    p
}

#[test]
fn posterior_keys_are_checked_and_named_by_line() {
    let dir = scratch("keys");
    // The [posterior] table is line 16 of write_experiment's file, its keys follow.
    for (body, line, words) in [
        (
            "walkers = 12\n",
            17,
            "posterior.walkers = 12: must be a multiple of 8",
        ),
        (
            "walkers = 7\n",
            17,
            "posterior.walkers = 7: must be between 8",
        ),
        (
            "steps = 100\nburn_in = 100\n",
            18,
            "posterior.burn_in = 100",
        ),
        (
            "steps = 100\nmax_steps = 50\n",
            18,
            "posterior.max_steps = 50",
        ),
        ("thin = 0\n", 17, "posterior.thin = 0"),
        ("until_ess = 0\n", 17, "posterior.until_ess = 0"),
        ("seed = -1\n", 17, "posterior.seed = -1"),
        ("walker = 8\n", 17, "unknown field `walker`"),
    ] {
        let p = write_experiment(&dir, body);
        let err = experiment::read(&p).and_then(|e| posterior_settings(&e).map(|_| ()));
        let err = err.expect_err(body);
        assert_eq!(err.line(), Some(line), "{body}: {err}");
        assert!(err.to_string().contains(words), "{body}: {err}");
    }
    // Defaults: written keys over them, the rest documented values.
    let p = write_experiment(&dir, "steps = 500\n");
    let s = posterior_settings(&experiment::read(&p).unwrap()).unwrap();
    assert_eq!((s.steps, s.burn_in, s.thin, s.seed), (500, 166, 1, 1));
    // 4 ensembles of max(8, 2 × parameters + 2) walkers.
    assert_eq!(s.walkers_for(1), 32);
    assert_eq!(s.walkers_for(4), 40);
    assert_eq!(s.walkers_for(10), 88);
    // Through the command line: exit 1 and the file:line: message.
    let p = write_experiment(&dir, "walkers = 7\n");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["posterior", p.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&format!("{}:17: posterior.walkers", p.display())),
        "{err}"
    );
}

/// `atiim posterior EXP --out OUT [extra]` at `threads` threads: its posterior.json
/// (the run must exit 0 and say how many threads it used).
fn run_cli(exp: &Path, out: &Path, threads: &str, extra: &[&str]) -> Vec<u8> {
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args([
            "posterior",
            exp.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(0), "{err}");
    assert!(err.contains(&format!("{threads} thread")), "{err}");
    std::fs::read(out.join("posterior.json")).unwrap()
}

#[test]
fn posterior_json_is_byte_identical_with_one_and_two_threads() {
    // One tire, d free: a short run.
    let dir = scratch("threads");
    let p = write_experiment(
        &dir,
        "walkers = 8\nsteps = 60\nburn_in = 20\nmax_steps = 60\nseed = 5\n",
    );
    let outputs: Vec<Vec<u8>> = ["1", "2"]
        .iter()
        .map(|t| run_cli(&p, &dir.join(format!("t{t}")), t, &[]))
        .collect();
    assert!(
        outputs[0] == outputs[1],
        "posterior.json differs between 1 and 2 threads"
    );
    let j: serde_json::Value = serde_json::from_slice(&outputs[0]).unwrap();
    assert_eq!(j["tires"]["B"]["walkers"], 8);
    assert_eq!(j["tires"]["B"]["steps"], 60);
    assert_eq!(j["sampler"]["seed"], 5);
    // Another seed, other draws.
    let other = run_cli(&p, &dir.join("seed6"), "2", &["--seed", "6"]);
    assert!(other != outputs[0]);
}

/// No data, one prior row (θ − m)/s on a log-space input: the posterior is the
/// prior, a density in θ (not in z = ln θ).
struct PriorOnly {
    free: ParameterSet,
}

impl Residuals for PriorOnly {
    fn n_params(&self) -> usize {
        1
    }
    fn n_residuals(&self) -> usize {
        1
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        let f = &self.free[0];
        out[0] = f.prior.unwrap().residual(f.transform.to_param(z[0]));
        Ok(())
    }
}

#[test]
fn a_normal_prior_on_a_log_space_input_is_sampled_as_a_density_in_theta() {
    // ∇z with prior N(0.35, 0.1) within [0.05, 1.5], sampled in ln ∇z: the draws of
    // ∇z must have the truncated normal's mean and sd (α = −3, β = 11.5:
    // mean = m + s φ(α)/Z = 0.350444, sd = 0.099331), within 4 Monte-Carlo errors.
    // Without the change of variable (ln |dθ/dz| = z) the density in θ would be
    // N(θ)/θ, whose mean is lower by ≈ 0.03 — 10 such errors away.
    let free = ParameterSet(vec![Parameter {
        prior: Some(atiim::parameters::Prior::Normal {
            mean: 0.35,
            sd: 0.1,
        }),
        ..Parameter::free(Param::Gradz, 0.05, 1.5)
    }]);
    assert_eq!(free[0].transform, Transform::Log);
    let problem = PriorOnly { free: free.clone() };
    let s = settings(4000, 500);
    let got = sample_problem(
        &problem,
        &free,
        Loss::Linear,
        &[0.35f64.ln()],
        &[Some(0.3)],
        &s,
        2,
        &|_, _| {},
    )
    .unwrap();
    let q = &got.params[0];
    let mcse = 0.0993 / q.ess.sqrt();
    assert!(q.ess > 1000.0, "ESS {}", q.ess);
    assert!(
        (q.mean - 0.350444).abs() < 4.0 * mcse,
        "mean {} (MC error {mcse})",
        q.mean
    );
    assert!(
        (q.sd / 0.099331 - 1.0).abs() < 4.0 * (2.0 / q.ess).sqrt() / 2.0,
        "sd {}",
        q.sd
    );
}

#[test]
fn a_run_too_short_to_estimate_tau_is_not_called_converged() {
    // 120 walkers × 24 steps of the linear problem: 1920 kept draws whose τ over 16
    // steps comes out a few steps (the true τ is ≈ 40), so the ESS formula alone
    // would pass 400; the run must still say it is not converged, and why.
    let (problem, free, mean, _) = linear_problem();
    let start: Vec<f64> = mean.iter().copied().collect();
    let s = PosteriorSettings {
        walkers: Some(120),
        ..settings(24, 8)
    };
    let got = sample_problem(
        &problem,
        &free,
        Loss::Linear,
        &start,
        &[None; 3],
        &s,
        1,
        &|_, _| {},
    )
    .unwrap();
    assert!(
        matches!(got.convergence, Convergence::NotConverged { more_steps } if more_steps > 0),
        "{:?} with ESS {:?}",
        got.convergence,
        got.params.iter().map(|q| q.ess).collect::<Vec<_>>()
    );
    assert!(
        got.warnings
            .iter()
            .any(|w| w.contains("span fewer than 10 τ")),
        "{:?}",
        got.warnings
    );
}

#[test]
fn atiim_report_makes_the_posterior_after_the_fit_and_links_it() {
    // A project with one experiment that has a [posterior] table: `atiim report`
    // makes its fit and its posterior, records inputs-posterior.json, links
    // posterior.html from the index; a second run finds both up to date.
    let t = scratch("report");
    common::copy_dir(
        &root().join("datasets/materials"),
        &t.join("datasets/materials"),
    );
    common::copy_dir(
        &root().join("datasets/campaigns/outdoor"),
        &t.join("datasets/campaigns/outdoor"),
    );
    std::fs::create_dir_all(t.join("experiments")).unwrap();
    std::fs::write(
        t.join("experiments/small.toml"),
        "name = \"small\"\ncampaign = \"../datasets/campaigns/outdoor\"\ntires = [\"B\"]\n\
         [parameters.f]\nvary = false\ninit = 0.3\n[parameters.gradz]\nvary = false\ninit = 0.35\n\
         [parameters.l]\nvary = false\ninit = 6.5e-6\n[model]\nobservation = \"direct\"\n\
         [fit]\nmultistart = 1\nprofiles = false\n\
         [posterior]\nwalkers = 8\nsteps = 40\nburn_in = 10\n",
    )
    .unwrap();
    let run = || {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
            .args(["report", "--root", t.to_str().unwrap()])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let first = run();
    let line = |out: &str, kind: &str| {
        out.lines()
            .find(|l| l.split_whitespace().nth(1) == Some(kind))
            .unwrap_or_else(|| panic!("no {kind} line in:\n{out}"))
            .to_string()
    };
    assert!(line(&first, "fit").contains("rebuilt"), "{first}");
    assert!(line(&first, "posterior").contains("rebuilt"), "{first}");
    let dir = t.join("reports/small-posterior");
    for f in [
        "posterior.json",
        "posterior.html",
        "inputs-posterior.json",
        "corner_B.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let index = std::fs::read_to_string(t.join("reports/index.html")).unwrap();
    assert!(index.contains("small-posterior/posterior.html"), "{index}");
    let md = std::fs::read_to_string(t.join("reports/index.md")).unwrap();
    assert!(md.contains("| small | posterior |"), "{md}");
    let second = run();
    assert!(
        line(&second, "posterior").contains("up to date"),
        "{second}"
    );
}

/// A shared input is sampled with the joint vector, as the fit fits it: on the
/// SYNTHETIC shared-f campaign (one f = 0.25 for all tires; here tires B and C),
/// posterior.json gives f once under `shared` (beside the joint fit's value), each
/// tire's own inputs under `tires` marked `sampled_with = "shared"`, and a short run
/// that falls short says so naming the joint vector's entries (`B.d`, not `d`).
#[test]
fn a_shared_input_is_sampled_once_with_the_joint_vector() {
    let dir = scratch("shared");
    let exp = root().join("experiments/shared-f.toml");
    let text = std::fs::read_to_string(&exp)
        .unwrap()
        .replace(
            "\"../datasets/",
            &format!("\"{}/datasets/", root().display()),
        )
        .replace("tires = [\"B\", \"C\", \"G\"]", "tires = [\"B\", \"C\"]")
        .replace("out = \"../reports/shared-f\"", "out = \"fit\"")
        .replace("multistart = 8", "multistart = 2")
        .replace("profiles = true", "profiles = false");
    let p = dir.join("exp.toml");
    std::fs::write(
        &p,
        format!("{text}\n[posterior]\nsteps = 240\nburn_in = 60\nmax_steps = 240\n"),
    )
    .unwrap();
    let out = dir.join("post");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args([
            "posterior",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(0), "{err}");
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("posterior.json")).unwrap()).unwrap();
    let sh = &j["shared"];
    // The joint vector: f once, then each tire's own three inputs.
    let names: Vec<&str> = sh["joint_vector"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["f", "B.d", "B.gradz", "B.l", "C.d", "C.gradz", "C.l"]
    );
    let f = &sh["params"]["f"];
    for t in ["B", "C"] {
        let tire = &j["tires"][t];
        assert_eq!(tire["sampled_with"], "shared", "{t}");
        assert!(
            tire["params"].get("f").is_none(),
            "{t}: f belongs to shared"
        );
        assert!(tire["params"].get("d").is_some(), "{t}");
    }
    // The posterior of f sits on the joint fit (its mode is the fit's optimum):
    // median within 1.5 fit stderrs of the fit's value, and its sd within a factor
    // 2 of the fit's stderr (σ as stated, χ²_red near 1 on this synthetic campaign).
    let fit_value = f["fit"]["value"].as_f64().unwrap();
    let fit_sd = f["fit"]["stderr"].as_f64().unwrap();
    let median = f["median"].as_f64().unwrap();
    let sd = f["sd"].as_f64().unwrap();
    assert!(
        (median - fit_value).abs() < 1.5 * fit_sd,
        "median {median} vs fit {fit_value} ± {fit_sd}"
    );
    assert!(
        sd > 0.5 * fit_sd && sd < 2.0 * fit_sd,
        "sd {sd} vs {fit_sd}"
    );
    // The truth (0.25) inside the 95 % credible interval.
    let (lo, hi) = (f["q025"].as_f64().unwrap(), f["q975"].as_f64().unwrap());
    assert!(lo < 0.25 && 0.25 < hi, "[{lo}, {hi}]");
    // A run this short is not called converged, and its warning names the joint
    // vector's entries.
    let status = sh["status"].as_str().expect("the shared set has a status");
    assert_ne!(status, "converged", "{stdout}");
    let warn = sh["warnings"][0].as_str().unwrap();
    assert!(warn.contains("not converged"), "{warn}");
    assert!(warn.contains("B.") || warn.contains("C."), "{warn}");
}
