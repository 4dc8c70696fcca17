//! The bounded LM solver's own properties: invariance to the parameters' units, the
//! QP retry, statuses with reasons through argmin, and the `[fit]` solver keys.

use argmin::core::{Error, Executor, Jacobian, Operator, State, TerminationReason};
use atiim::calibrate::lm::{BoundedLm, LmSettings, LmState, LmStatus, XScale, QP_RETRIES};
use atiim::calibrate::qp::{BoxQp, ClarabelQp, QpError};
use atiim::parameters::Loss;
use nalgebra::{DMatrix, DVector};
use std::sync::atomic::{AtomicU32, Ordering};

/// y = b1 (1 − exp(−b2 x / α)): with α = 1e6 the second parameter is b2·1e6, the
/// same problem in other units. Data: Misra1a's x, y from b = (240, 5.5e-4) with a
/// fixed ±0.1 pattern (no randomness).
struct Exp {
    x: Vec<f64>,
    y: Vec<f64>,
    alpha: f64,
}

impl Exp {
    fn new(alpha: f64) -> Exp {
        let x: Vec<f64> = (1..=14).map(|i| 40.0 * i as f64).collect();
        let y = x
            .iter()
            .enumerate()
            .map(|(i, x)| 240.0 * (1.0 - (-5.5e-4 * x).exp()) + if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        Exp { x, y, alpha }
    }
}

impl Operator for Exp {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, b: &DVector<f64>) -> Result<DVector<f64>, Error> {
        Ok(DVector::from_iterator(
            self.x.len(),
            self.x
                .iter()
                .zip(&self.y)
                .map(|(x, y)| b[0] * (1.0 - (-b[1] * x / self.alpha).exp()) - y),
        ))
    }
}

impl Jacobian for Exp {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, b: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        Ok(DMatrix::from_fn(self.x.len(), 2, |i, k| {
            let e = (-b[1] * self.x[i] / self.alpha).exp();
            if k == 0 {
                1.0 - e
            } else {
                b[0] * self.x[i] / self.alpha * e
            }
        }))
    }
}

fn run<Q: BoxQp + Clone>(
    p: Exp,
    x0: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
    qp: Q,
) -> (Vec<f64>, LmStatus, u64, Option<TerminationReason>, u64) {
    let solver = BoundedLm::with_qp(
        DVector::from_column_slice(&lo),
        DVector::from_column_slice(&hi),
        Loss::Linear,
        LmSettings::default(),
        qp,
    )
    .unwrap();
    let res = Executor::new(p, solver)
        .configure(|s: LmState| s.param(DVector::from_column_slice(&x0)))
        .run()
        .unwrap();
    let st = res.state();
    (
        st.get_best_param().unwrap().iter().copied().collect(),
        res.solver.status.clone(),
        st.get_iter(),
        st.get_termination_reason().cloned(),
        res.solver.qp_retries,
    )
}

#[test]
fn the_parameters_units_do_not_change_the_path() {
    // Same problem, b2 in units a million times smaller: the scaled steps are the
    // same, so the same number of iterations and the same optimum (to rounding,
    // 1e-9 relative). The old solver's damping had units and failed this.
    let inf = f64::INFINITY;
    let (a, sa, ia, _, _) = run(
        Exp::new(1.0),
        [500.0, 1e-4],
        [-inf; 2],
        [inf; 2],
        ClarabelQp,
    );
    let (b, sb, ib, _, _) = run(
        Exp::new(1e6),
        [500.0, 100.0],
        [-inf; 2],
        [inf; 2],
        ClarabelQp,
    );
    assert!(sa.is_success() && sb.is_success(), "{sa:?} {sb:?}");
    assert_eq!(ia, ib, "iterations");
    assert!((a[0] - b[0]).abs() <= 1e-9 * a[0].abs(), "{a:?} {b:?}");
    assert!(
        (a[1] * 1e6 - b[1]).abs() <= 1e-9 * b[1].abs(),
        "{a:?} {b:?}"
    );
    // and the optimum is the least-squares one: b1 ≈ 240, b2 ≈ 5.5e-4 (the ±0.1
    // pattern moves them by well under 1 %).
    assert!((a[0] / 240.0 - 1.0).abs() < 0.01 && (a[1] / 5.5e-4 - 1.0).abs() < 0.01);
}

/// A QP solver that fails its first `fail` calls, then asks clarabel.
#[derive(Clone)]
struct Flaky<'a> {
    fail: u32,
    calls: &'a AtomicU32,
}

impl BoxQp for Flaky<'_> {
    fn solve(
        &self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
    ) -> Result<DVector<f64>, QpError> {
        if self.calls.fetch_add(1, Ordering::SeqCst) < self.fail {
            return Err(QpError::Solver {
                solver: "flaky",
                status: "InsufficientProgress".into(),
            });
        }
        ClarabelQp.solve(h, g, lo, hi)
    }
}

#[test]
fn a_failed_step_qp_is_retried_with_more_damping() {
    // b2 ≤ 3e-4 cuts off the optimum (5.5e-4): the steps hit the bound, so the QP
    // path runs. Two failures are absorbed by retries and the run ends at the bound.
    let calls = AtomicU32::new(0);
    let (b, status, _, _, retries) = run(
        Exp::new(1.0),
        [500.0, 1e-4],
        [0.0, 0.0],
        [1000.0, 3e-4],
        Flaky {
            fail: 2,
            calls: &calls,
        },
    );
    assert!(status.is_success(), "{status:?}");
    assert_eq!(retries, 2);
    assert!(
        (b[1] - 3e-4).abs() < 1e-12,
        "pinned at the upper bound: {b:?}"
    );
    // A QP that never succeeds fails the run, with the retries in the reason.
    let calls = AtomicU32::new(0);
    let (_, status, _, _, _) = run(
        Exp::new(1.0),
        [500.0, 1e-4],
        [0.0, 0.0],
        [1000.0, 3e-4],
        Flaky {
            fail: u32::MAX,
            calls: &calls,
        },
    );
    match status {
        LmStatus::Failed(r) => {
            assert!(r.contains(&format!("retried {QP_RETRIES} times")), "{r}")
        }
        s => panic!("expected failed, got {s:?}"),
    }
}

#[test]
fn the_reason_reaches_argmins_termination_reason() {
    let inf = f64::INFINITY;
    let (_, status, _, reason, _) = run(
        Exp::new(1.0),
        [500.0, 1e-4],
        [-inf; 2],
        [inf; 2],
        ClarabelQp,
    );
    let text = status.reason().unwrap().to_string();
    assert_eq!(
        reason,
        Some(TerminationReason::SolverExit(format!("converged: {text}")))
    );
    // A budget of one iteration is `max_iterations`, never success.
    let solver = BoundedLm::new(
        DVector::from_vec(vec![-inf; 2]),
        DVector::from_vec(vec![inf; 2]),
        Loss::Linear,
        LmSettings {
            max_iterations: 1,
            ..LmSettings::default()
        },
    )
    .unwrap();
    let res = Executor::new(Exp::new(1.0), solver)
        .configure(|s: LmState| s.param(DVector::from_vec(vec![500.0, 1e-4])))
        .run()
        .unwrap();
    assert_eq!(res.solver.status, LmStatus::MaxIterations);
    assert!(!res.solver.status.is_success());
}

#[test]
fn settings_out_of_their_domain_name_the_key() {
    let bad = [
        (
            LmSettings {
                ftol: -1.0,
                ..Default::default()
            },
            "ftol",
        ),
        (
            LmSettings {
                gtol: f64::NAN,
                ..Default::default()
            },
            "gtol",
        ),
        (
            LmSettings {
                max_iterations: 0,
                ..Default::default()
            },
            "max_iterations",
        ),
        (
            LmSettings {
                step_bound: 0.0,
                ..Default::default()
            },
            "step_bound",
        ),
        (
            LmSettings {
                x_scale: XScale::Fixed(vec![1.0, -2.0]),
                ..Default::default()
            },
            "x_scale",
        ),
    ];
    for (s, key) in bad {
        let e = s.validate().unwrap_err();
        assert_eq!(e.key, key);
    }
    assert!(LmSettings::default().validate().is_ok());
}

fn experiment_with(fit: &str) -> (tempdir::Dir, std::path::PathBuf) {
    let dir = tempdir::Dir::new();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let exp = dir.path().join("e.toml");
    std::fs::write(
        &exp,
        format!(
            "name = \"e\"\ncampaign = \"{}\"\ntires = [\"B\"]\nout = \"out\"\n[fit]\nmultistart = 1\nprofiles = false\n{fit}\n",
            root.join("datasets/campaigns/rig-table3").display()
        ),
    )
    .unwrap();
    (dir, exp)
}

mod tempdir {
    /// A folder under target/ removed on drop.
    pub struct Dir(std::path::PathBuf);
    impl Dir {
        pub fn new() -> Dir {
            static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
            let p = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
                "solver-{}-{}",
                std::process::id(),
                N.fetch_add(1, std::sync::atomic::Ordering::SeqCst)
            ));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            Dir(p)
        }
        pub fn path(&self) -> &std::path::Path {
            &self.0
        }
    }
    impl Drop for Dir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

#[test]
fn bad_solver_keys_are_named_with_their_line_by_validate_and_fit() {
    for (fit, key, line) in [
        ("ftol = -1.0", "fit.ftol", 8),
        ("gtol = 1e-8\nxtol = -3.0", "fit.xtol", 9),
        ("max_iterations = 0", "fit.max_iterations", 8),
        ("x_scale = \"sometimes\"", "fit.x_scale", 8),
        ("x_scale = { f = 1.0, speed = 2.0 }", "fit.x_scale.speed", 8),
    ] {
        let (_dir, exp) = experiment_with(fit);
        for cmd in ["validate", "fit"] {
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
                .arg(cmd)
                .arg(&exp)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{cmd} {fit}: {err}");
            assert!(
                err.contains(&format!("e.toml:{line}:")) && err.contains(key),
                "{cmd} {fit}: {err}"
            );
        }
    }
}

#[test]
fn the_solver_settings_are_echoed_in_fit_json() {
    let (dir, exp) = experiment_with("ftol = 1e-10\nx_scale = 1.0");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .arg("fit")
        .arg(&exp)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/fit.json")).unwrap())
            .unwrap();
    let s = &json["tires"]["B"]["solver"];
    assert_eq!(s["ftol"], "1e-10");
    assert_eq!(s["xtol"], "1e-8");
    // one entry per free input: f, d, gradz, l and, under the default brush
    // observation, k_t and f_rr
    assert_eq!(s["x_scale"], "[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]");
    let md = std::fs::read_to_string(dir.path().join("out/report.md")).unwrap();
    assert!(
        md.contains("ftol = 1e-10"),
        "report.md names the tolerances"
    );
}

#[test]
fn fixed_inputs_are_reported_with_where_their_value_came_from() {
    // ∇z held with no init (the compound's roughness, 0.35), l held at an init
    // (the experiment's), f from a fixed file: each named with its layer in fit.json,
    // report.md and report.html.
    let (dir, exp) = experiment_with("");
    let text = std::fs::read_to_string(&exp)
        .unwrap()
        .replacen(
            "out = \"out\"\n",
            "out = \"out\"\nfixed = \"hold.toml\"\n",
            1,
        )
        .replace(
            "[fit]",
            "[parameters.gradz]\nvary = false\n[parameters.l]\ninit = 7e-6\nvary = false\n[fit]",
        );
    std::fs::write(&exp, text).unwrap();
    std::fs::write(dir.path().join("hold.toml"), "[tire.B]\nf = 0.2\n").unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .arg("fit")
        .arg(&exp)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/fit.json")).unwrap())
            .unwrap();
    let p = &json["tires"]["B"]["params"];
    assert_eq!(p["gradz"]["source"], "compound");
    assert_eq!(p["gradz"]["value"], 0.35);
    assert_eq!(p["l"]["source"], "experiment");
    assert_eq!(p["l"]["value"], 7e-6);
    assert_eq!(p["f"]["source"], "fixed");
    assert_eq!(p["f"]["value"], 0.2);
    let md = std::fs::read_to_string(dir.path().join("out/report.md")).unwrap();
    assert!(md.contains("fixed (the compound table)"), "{md}");
    assert!(md.contains("fixed (the experiment's fixed file)"), "{md}");
    let html = std::fs::read_to_string(dir.path().join("out/report.html")).unwrap();
    assert!(
        html.contains("<th>source</th>") && html.contains("the experiment"),
        "{html}"
    );
}

#[test]
fn the_optimality_of_a_converged_fit_is_small_against_the_gradient_at_its_start() {
    // SciPy's first-order optimality, max |∂C/∂z| over inputs no bound holds. At the
    // start (d = 1e-3 m against 1.3e-3 m) ∂χ²/∂ln d is of the order of χ² itself (the
    // dry residuals scale as 1/d); a converged fit brings it below 1e-4 χ².
    let (dir, exp) = experiment_with("");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .arg("fit")
        .arg(&exp)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/fit.json")).unwrap())
            .unwrap();
    let t = &json["tires"]["B"];
    assert_eq!(t["status"], "converged");
    let opt = t["optimality"].as_f64().unwrap();
    let chi2 = t["chi2"].as_f64().unwrap();
    assert!(
        (0.0..1e-4 * chi2).contains(&opt),
        "optimality {opt}, χ² {chi2}"
    );
    let md = std::fs::read_to_string(dir.path().join("out/report.md")).unwrap();
    assert!(md.contains("optimality"), "report.md names it");
}
