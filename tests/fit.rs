//! Calibration: the solver on problems with known answers, the analytic Jacobian,
//! identifiability, and the fits the shipped campaigns must give.

use atiim::calibrate::fit::{build_problem, fit_experiment, load_campaigns};
use atiim::calibrate::lm::LmStatus;
use atiim::calibrate::multistart::run_lm;
use atiim::model::variant::ThermalReading;

/// The solver's defaults with an iteration budget.
fn its(max_iterations: u64) -> atiim::calibrate::lm::LmSettings {
    atiim::calibrate::lm::LmSettings {
        max_iterations,
        ..Default::default()
    }
}
use atiim::calibrate::experiment;
use atiim::calibrate::problem::{fd_jacobian, Residuals};
use atiim::calibrate::uncertainty::{analyse, NotIdentifiable};
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::Param;
use atiim::model::ModelError;
use atiim::parameters::{Loss, Parameter};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// r_i = a b x_i + c − y_i with y from a = 2, b = 3, c = 0.5: a and b enter only
/// as their product.
struct Product {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Residuals for Product {
    fn n_params(&self) -> usize {
        3
    }
    fn n_residuals(&self) -> usize {
        self.x.len()
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        // z = (ln a, ln b, c)
        let ab = (z[0] + z[1]).exp();
        for ((o, x), y) in out.iter_mut().zip(&self.x).zip(&self.y) {
            *o = ab * x + z[2] - y;
        }
        Ok(())
    }
}

fn product() -> Product {
    let x: Vec<f64> = (0..20).map(|i| i as f64 / 4.0).collect();
    // y = 6 x + 0.5 plus a fixed ±0.01 pattern (so χ² > 0)
    let y = x
        .iter()
        .enumerate()
        .map(|(i, xi)| 6.0 * xi + 0.5 + if i % 2 == 0 { 0.01 } else { -0.01 })
        .collect();
    Product { x, y }
}

#[test]
fn a_product_only_pair_is_flagged_though_neither_column_is_zero() {
    let p = product();
    let free = vec![
        Parameter::free(Param::F, 0.01, 100.0),
        Parameter::free(Param::D, 0.01, 100.0),
        Parameter::free(Param::MuS, -10.0, 10.0),
    ];
    let lo: Vec<f64> = free.iter().map(|f| f.lower()).collect();
    let hi: Vec<f64> = free.iter().map(|f| f.upper()).collect();
    let run = run_lm(&p, &[0.0, 0.0, 0.0], &lo, &hi, Loss::Linear, &its(200));
    // Status first, then the solution: a b = 6 and c = 0.5 to the data's ±0.01.
    assert!(
        matches!(run.status, LmStatus::Converged(_)),
        "{:?}",
        run.status
    );
    assert!(((run.z[0] + run.z[1]).exp() - 6.0).abs() < 1e-3);
    assert!((run.z[2] - 0.5).abs() < 0.02);
    let mut r = vec![0.0; 20];
    p.residuals(&run.z, &mut r).unwrap();
    let mut j = DMatrix::zeros(20, 3);
    fd_jacobian(&p, &run.z, &r, &mut j, 0..3).unwrap();
    assert!(
        j.column(0).norm() > 1.0 && j.column(1).norm() > 1.0,
        "neither column is zero"
    );
    let u = analyse(&free, &run.z, &r, &j, true);
    for k in 0..2 {
        assert!(
            matches!(
                u.params[k].not_identifiable,
                Some(NotIdentifiable::FlatCombination { .. })
            ),
            "{k}: {:?}",
            u.params[k]
        );
        assert_eq!(
            u.params[k].stderr, None,
            "no standard error for a flat direction"
        );
    }
    // c is determined: its standard error matches the closed form of a straight-line
    // fit, s / √(n (1 − x̄²/mean(x²))) with s² = χ²/(n − 2): the flat pair counts as one
    // slope. Here it is tested against 1e-2 of that value computed independently.
    let n = 20.0;
    let xbar = p.x.iter().sum::<f64>() / n;
    let x2 = p.x.iter().map(|x| x * x).sum::<f64>() / n;
    let chi2: f64 = r.iter().map(|v| v * v).sum();
    let s2 = chi2 / (n - 3.0);
    let se_c = (s2 / (n * (1.0 - xbar * xbar / x2))).sqrt();
    let got = u.params[2].stderr.unwrap();
    assert!(
        (got - se_c).abs() < 1e-2 * se_c,
        "stderr of c {got} vs {se_c}"
    );
}

#[test]
fn a_bound_that_binds_is_reported_at_bound() {
    // min (x − 2)² with x ≤ 1: the solution is the bound, flagged, no stderr.
    struct Shifted;
    impl Residuals for Shifted {
        fn n_params(&self) -> usize {
            1
        }
        fn n_residuals(&self) -> usize {
            2
        }
        fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
            out[0] = z[0] - 2.0;
            out[1] = 0.5 * (z[0] - 2.0);
            Ok(())
        }
    }
    let free = vec![Parameter::free(Param::MuS, -5.0, 1.0)];
    let run = run_lm(&Shifted, &[-3.0], &[-5.0], &[1.0], Loss::Linear, &its(100));
    assert!(
        matches!(run.status, LmStatus::Converged(_)),
        "{:?}",
        run.status
    );
    assert!((run.z[0] - 1.0).abs() < 1e-9, "{}", run.z[0]);
    let mut r = vec![0.0; 2];
    Shifted.residuals(&run.z, &mut r).unwrap();
    let j = DMatrix::from_row_slice(2, 1, &[1.0, 0.5]);
    let u = analyse(&free, &run.z, &r, &j, true);
    assert_eq!(u.params[0].not_identifiable, Some(NotIdentifiable::AtBound));
    assert_eq!(u.params[0].stderr, None);
}

fn outdoor_experiment(profiles: bool) -> experiment::Experiment {
    let mut e = experiment::read(&root().join("experiments/outdoor.toml")).unwrap();
    e.fit.profiles = profiles;
    e
}

#[test]
fn analytic_d_column_matches_forward_differences() {
    // ∂r/∂ln d = −(1 − A_r) μ_dry F_z/σ (Eqs. 26–27), checked against forward
    // differences (truncation error ~1e-7 relative) to 1e-5.
    let e = outdoor_experiment(false);
    let camps = load_campaigns(&e).unwrap();
    let p = build_problem(&e, &camps, "B", None, &FilmSolver::Approx)
        .unwrap()
        .problem;
    let z: Vec<f64> = p
        .free
        .iter()
        .map(|f| 0.5 * (f.lower() + f.upper()))
        .collect();
    let n = p.n_residuals();
    let mut r = vec![0.0; n];
    p.residuals(&z, &mut r).unwrap();
    let (mut ja, mut jf) = (DMatrix::zeros(n, 4), DMatrix::zeros(n, 4));
    p.jacobian(&z, &r, &mut ja).unwrap();
    fd_jacobian(&p, &z, &r, &mut jf, 0..4).unwrap();
    let k = p.free.iter().position(|f| f.param == Param::D).unwrap();
    let diff = (ja.column(k) - jf.column(k)).norm();
    assert!(
        diff <= 1e-5 * jf.column(k).norm(),
        "{diff} vs {}",
        jf.column(k).norm()
    );
    assert!(jf.column(k).norm() > 0.0);
}

#[test]
fn outdoor_recovers_every_true_parameter() {
    // Starts away from the truth (experiments/outdoor.toml); every input must be
    // identifiable with a relative standard error under 25 % and within three
    // standard errors of the campaign's truth.
    let e = outdoor_experiment(false);
    let fit = fit_experiment(&e, &|_, _| {}).unwrap();
    assert_eq!(fit.tires.len(), 3);
    for tf in &fit.tires {
        assert!(
            matches!(tf.status, LmStatus::Converged(_)),
            "tire {}: {:?}",
            tf.tire,
            tf.status
        );
        let u = tf.uncertainty.as_ref().unwrap();
        for (k, f) in tf.free.iter().enumerate() {
            let p = &u.params[k];
            let truth = fit.truth[&tf.tire][&f.param];
            assert!(
                p.not_identifiable.is_none(),
                "tire {} {}: {:?}",
                tf.tire,
                f.param.name(),
                p.not_identifiable
            );
            let se = p.stderr.unwrap();
            assert!(
                se / p.value < 0.25,
                "tire {} {}: rel. stderr {:.1} %",
                tf.tire,
                f.param.name(),
                100.0 * se / p.value
            );
            assert!(
                (p.value - truth).abs() <= 3.0 * se,
                "tire {} {}: {} ± {} vs truth {}",
                tf.tire,
                f.param.name(),
                p.value,
                se,
                truth
            );
        }
    }
}

#[test]
fn rig_under_the_point_source_identifies_f_d_and_gradz_and_says_why_not_l() {
    // rig-table3 synthesized under the paper's point source (docs/model.md §3b): the
    // −1 °C tests melt part of the patch from 8 % slip on, so f, d and ∇z enter the
    // forces and are identified (and the brush observation's k_t and f_rr, free under
    // it by default, by the slip build-up and free rolling): within 3σ of the
    // campaign's truth, relative stderr ≤ 30 % (the bar). l enters only regime 3 of the film, which the slow rig
    // hardly reaches: it is not identified, and the report says why by the regimes.
    let mut e = experiment::read(&root().join("experiments/rig-table3.toml")).unwrap();
    assert_eq!(e.variant.thermal, ThermalReading::PointSource);
    e.fit.profiles = false;
    let fit = fit_experiment(&e, &|_, _| {}).unwrap();
    for tf in &fit.tires {
        assert!(
            matches!(tf.status, LmStatus::Converged(_)),
            "tire {}: {:?}",
            tf.tire,
            tf.status
        );
        assert!(tf.residuals.iter().any(|r| r.wet_fraction > 0.0));
        let u = tf.uncertainty.as_ref().unwrap();
        for (k, f) in tf.free.iter().enumerate() {
            let p = &u.params[k];
            let truth = fit.truth[&tf.tire][&f.param];
            if f.param == Param::L {
                assert!(
                    p.not_identifiable.is_some(),
                    "tire {}: l identified",
                    tf.tire
                );
                assert_eq!(p.stderr, None);
                continue;
            }
            assert!(
                p.not_identifiable.is_none(),
                "tire {} {}: {:?}",
                tf.tire,
                f.param.name(),
                p.not_identifiable
            );
            let se = p.stderr.unwrap();
            // The 30 % bar is for the film's inputs and k_t; f_rr is seen at the
            // four free-rolling runs per tire alone, whose drawn slip (σ 0.1 % about
            // −0.2 %) makes a brush force of the size of f_rr·F_z beside it: its
            // relative stderr is 20–45 % here, and it gets 60 %.
            let bar = if f.param == Param::FRr { 0.60 } else { 0.30 };
            assert!(
                se / p.value <= bar,
                "tire {} {}: relative stderr {:.1} %",
                tf.tire,
                f.param.name(),
                100.0 * se / p.value
            );
            assert!(
                (p.value - truth).abs() <= 3.0 * se,
                "tire {} {}: {} ± {se} vs truth {truth}",
                tf.tire,
                f.param.name(),
                p.value
            );
        }
        let note = atiim::calibrate::quality::regime_note(tf).expect("a regime note");
        assert!(
            note.contains("Not identified: l") && note.contains("regime 3"),
            "{note}"
        );
    }
}

#[test]
fn rig_under_the_plane_source_identifies_d_only() {
    // The same campaign read with the plane source (docs/model.md §3): at 0.06 m/s its
    // rise stays below 0.3 K, no cell melts, and of the film's inputs only d enters the
    // forces (§8). The brush observation's k_t and f_rr, free in the experiment, are
    // held here (at their defaults): this is about the film's inputs, and under this
    // misreading of the campaign k_t comes out imprecise (rel. stderr ≈ 5 for tire B).
    let mut e = experiment::read(&root().join("experiments/rig-table3.toml")).unwrap();
    e.variant.thermal = ThermalReading::PlaneSource;
    let mut held = 0;
    for p in &mut e.parameters {
        if matches!(p.param, Param::KT | Param::FRr) {
            p.vary = false;
            held += 1;
        }
    }
    assert_eq!(
        held, 2,
        "k_t and f_rr are free under the experiment's brush"
    );
    e.fit.profiles = false;
    let fit = fit_experiment(&e, &|_, _| {}).unwrap();
    for tf in &fit.tires {
        // The premise: no test has wet contact at the fitted inputs.
        assert!(
            tf.residuals.iter().all(|r| r.wet_fraction == 0.0),
            "tire {} has wet contact",
            tf.tire
        );
        let u = tf.uncertainty.as_ref().unwrap();
        for (k, f) in tf.free.iter().enumerate() {
            let p = &u.params[k];
            if f.param == Param::D {
                assert!(
                    p.not_identifiable.is_none(),
                    "tire {}: {} {:?}",
                    tf.tire,
                    f.param.name(),
                    p.not_identifiable
                );
                assert!(p.stderr.is_some_and(|s| s > 0.0));
            } else {
                assert!(
                    p.not_identifiable.is_some(),
                    "tire {} {}: reported identifiable",
                    tf.tire,
                    f.param.name()
                );
                assert_eq!(p.stderr, None);
            }
        }
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-fit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_experiment(dir: &Path, campaign: &Path, extra: &str) -> PathBuf {
    let p = dir.join("exp.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"t\"\ncampaign = \"{}\"\ntires = [\"B\"]\nout = \"out\"\n{extra}",
            campaign.display()
        ),
    )
    .unwrap();
    p
}

#[test]
fn a_fixed_input_does_not_move_and_bad_starts_are_named() {
    let dir = scratch("fixed");
    let camp = root().join("datasets/campaigns/outdoor");
    let p = write_experiment(
        &dir,
        &camp,
        "[parameters.gradz]\ninit = 0.5\nvary = false\n[fit]\nmultistart = 2\nprofiles = false\n",
    );
    let e = experiment::read(&p).unwrap();
    let fit = fit_experiment(&e, &|_, _| {}).unwrap();
    let tf = &fit.tires[0];
    assert!(tf.free.iter().all(|f| f.param != Param::Gradz));
    // held at the experiment's init, and said so
    assert!(
        tf.fixed
            .contains(&(Param::Gradz, 0.5, atiim::resolve::Source::Experiment)),
        "{:?}",
        tf.fixed
    );
    // A start outside its bounds names the key and its line.
    let p = write_experiment(
        &dir,
        &camp,
        "[parameters.f]\ninit = 2.0\nmin = 1e-3\nmax = 1.0\n",
    );
    let err = experiment::read(&p).unwrap_err().to_string();
    assert!(
        err.contains("exp.toml:5: parameters.f.init = 2 is outside its bounds"),
        "{err}"
    );
    // An unknown key names itself.
    let p = write_experiment(&dir, &camp, "[fit]\nmultistrat = 3\n");
    let err = experiment::read(&p).unwrap_err().to_string();
    assert!(
        err.contains("exp.toml:6:") && err.contains("multistrat"),
        "{err}"
    );
}

#[test]
fn fewer_data_than_free_inputs_is_an_error() {
    // A campaign of one test without thermocouple: one datum, four free inputs.
    let dir = scratch("few");
    let src = root().join("datasets/campaigns/outdoor");
    let camp = dir.join("camp");
    std::fs::create_dir_all(camp.join("maps")).unwrap();
    let meta = std::fs::read_to_string(src.join("campaign.toml")).unwrap();
    let compounds = root().join("datasets/materials/compounds.toml");
    let meta = meta.replace(
        "compounds = \"../../materials/compounds.toml\"",
        &format!("compounds = \"{}\"", compounds.display()),
    );
    std::fs::write(camp.join("campaign.toml"), meta).unwrap();
    let tests = std::fs::read_to_string(src.join("tests.csv")).unwrap();
    let lines: Vec<&str> = tests.lines().collect();
    let mut row: Vec<String> = lines[1].split(',').map(String::from).collect();
    row[12].clear();
    row[13].clear();
    std::fs::copy(src.join(&row[11]), camp.join(&row[11])).unwrap();
    std::fs::write(
        camp.join("tests.csv"),
        format!("{}\n{}\n", lines[0], row.join(",")),
    )
    .unwrap();
    // The direct observation, as the outdoor campaign was made: f, d, ∇z and l free
    // (under the default brush, k_t and f_rr would be two more).
    let p = write_experiment(&dir, &camp, "[model]\nobservation = \"direct\"\n");
    let e = experiment::read(&p).unwrap();
    let err = fit_experiment(&e, &|_, _| {}).unwrap_err().to_string();
    assert!(err.contains("tire B: 1 data for 4 free inputs"), "{err}");
}

#[test]
fn soft_l1_resists_an_outlier_that_pulls_plain_least_squares() {
    // y = 6 x + 0.5 with ±0.01 noise and one point 5 off: the plain fit of the
    // intercept moves by about 5/20 = 0.25, soft-L1 (ρ(z) = 2(√(1+z) − 1)) by far less.
    let mut p = product();
    p.y[7] += 5.0;
    let lo = [-5.0, -5.0, -10.0];
    let hi = [5.0, 5.0, 10.0];
    let plain = run_lm(&p, &[0.0, 0.0, 0.0], &lo, &hi, Loss::Linear, &its(300));
    let robust = run_lm(&p, &[0.0, 0.0, 0.0], &lo, &hi, Loss::SoftL1, &its(300));
    assert!(
        matches!(robust.status, LmStatus::Converged(_)),
        "{:?}",
        robust.status
    );
    let (e_plain, e_robust) = ((plain.z[2] - 0.5).abs(), (robust.z[2] - 0.5).abs());
    assert!(e_plain > 0.1, "plain least squares moved by {e_plain}");
    assert!(
        e_robust < 0.25 * e_plain,
        "soft-L1 moved by {e_robust}, plain by {e_plain}"
    );
}

#[test]
fn fit_json_is_byte_identical_with_one_and_two_threads() {
    // The same experiment and seed with RAYON_NUM_THREADS=1 and =2: the binary says
    // how many threads it used (so the setting took effect) and writes the same bytes.
    let dir = scratch("threads");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(format!("t{threads}"));
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
            .args([
                "fit",
                root().join("experiments/rig-table3.toml").to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(0), "{err}");
        assert!(err.contains(&format!("{threads} thread")), "{err}");
        outputs.push((
            std::fs::read(out.join("fit.json")).unwrap(),
            std::fs::read(out.join("residuals.csv")).unwrap(),
        ));
    }
    assert!(
        outputs[0] == outputs[1],
        "fit.json or residuals.csv differ between 1 and 2 threads"
    );
}

#[test]
fn a_fit_that_runs_out_of_iterations_says_so_and_still_reports() {
    let dir = scratch("maxit");
    let camp = root().join("datasets/campaigns/rig-table3");
    let p = write_experiment(
        &dir,
        &camp,
        "[fit]\nmultistart = 1\nmax_iterations = 1\nprofiles = false\n",
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["fit", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "max_iterations is a result, not a failure"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/fit.json")).unwrap()).unwrap();
    assert_eq!(json["tires"]["B"]["status"], "max_iterations");
    assert!(std::fs::read_to_string(dir.join("out/report.md"))
        .unwrap()
        .contains("Status: **max_iterations**"));
}

#[test]
fn an_ode_that_cannot_finish_fails_one_tire_and_the_others_go_on() {
    // film = "ode" with a 5-step budget: tire B's wet cells cannot be integrated; tire
    // C is held at f = 50 (χ0 ≥ 1: the floor everywhere, no step needed) and fits.
    let dir = scratch("odefail");
    let camp = root().join("datasets/campaigns/outdoor");
    // (an empty [tire.B]: nothing held for B, said in the file; a fixed file without
    // the table would be refused, tests/late_checks.rs)
    std::fs::write(dir.join("hold.toml"), "[tire.B]\n[tire.C]\nf = 50.0\n").unwrap();
    let p = dir.join("exp.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"t\"\ncampaign = \"{}\"\ntires = [\"B\", \"C\"]\nout = \"out\"\nfixed = \"hold.toml\"\n[model]\nfilm = \"ode\"\node_max_steps = 5\n[parameters.f]\ninit = 0.1\nmin = 1e-3\nmax = 100.0\n[fit]\nmultistart = 1\nprofiles = false\nmax_iterations = 30\n",
            camp.display()
        ),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["fit", p.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "a failed tire makes the exit code 1"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/fit.json")).unwrap()).unwrap();
    assert_eq!(json["tires"]["B"]["status"], "failed");
    let reason = json["tires"]["B"]["reason"].as_str().unwrap();
    assert!(
        reason.contains("film ODE") && reason.contains("step budget 5"),
        "{reason}"
    );
    assert_ne!(
        json["tires"]["C"]["status"], "failed",
        "{}",
        json["tires"]["C"]
    );
    assert!(std::fs::read_to_string(dir.join("out/report.md"))
        .unwrap()
        .contains("Status: **failed**"));
}

#[test]
fn an_empty_box_is_refused_with_its_index() {
    // lower > upper has no feasible point: the solver refuses it when built, and the
    // QP names the index, as values, not panics.
    use atiim::calibrate::lm::{BoundedLm, LmSettings};
    use atiim::calibrate::qp::{BoxQp, ClarabelQp, QpError};
    use nalgebra::DVector;
    let err = BoundedLm::new(
        DVector::from_vec(vec![0.0, 1.0]),
        DVector::from_vec(vec![1.0, -1.0]),
        Loss::Linear,
        LmSettings::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("parameter 1"), "{err}");
    let qp = ClarabelQp.solve(
        &DMatrix::from_element(1, 1, 2.0),
        &DVector::from_vec(vec![1.0]),
        &DVector::from_vec(vec![1.0]),
        &DVector::from_vec(vec![-1.0]),
    );
    assert_eq!(qp, Err(QpError::EmptyBox { index: 0 }));
}

#[test]
fn a_non_finite_jacobian_is_a_failed_status_with_its_reason() {
    // A Jacobian with a NaN cannot give a step: the run ends `failed` with the reason,
    // and nothing panics.
    struct BadJacobian;
    impl Residuals for BadJacobian {
        fn n_params(&self) -> usize {
            1
        }
        fn n_residuals(&self) -> usize {
            2
        }
        fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
            out[0] = z[0] - 1.0;
            out[1] = z[0] + 1.0;
            Ok(())
        }
        fn jacobian(
            &self,
            _z: &[f64],
            _r: &[f64],
            jac: &mut DMatrix<f64>,
        ) -> Result<(), ModelError> {
            jac[(0, 0)] = f64::NAN;
            jac[(1, 0)] = 1.0;
            Ok(())
        }
    }
    let run = run_lm(
        &BadJacobian,
        &[3.0],
        &[-10.0],
        &[10.0],
        Loss::Linear,
        &its(50),
    );
    match &run.status {
        LmStatus::Failed(reason) => assert!(reason.contains("non-finite"), "{reason}"),
        s => panic!("expected failed, got {s:?}"),
    }
}
