//! The exact Jacobian of the closed-form film and friction stage against central
//! differences, on the shipped `outdoor` campaign (wet and dry tests).

use atiim::calibrate::experiment;
use atiim::calibrate::fit::{build_problem, load_campaigns};
use atiim::calibrate::problem::{ParameterSet, Residuals, TireProblem};
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::Param;
use atiim::model::variant::{Observation, Variant, Weighting};
use atiim::parameters::Parameter;
use nalgebra::DMatrix;
use std::path::Path;

fn problem(extra: &[Parameter]) -> TireProblem {
    problem_of("experiments/outdoor.toml", extra)
}

/// Tire B of an experiment's problem, with `extra` inputs freed.
fn problem_of(experiment: &str, extra: &[Parameter]) -> TireProblem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(experiment);
    let e = experiment::read(&path).unwrap();
    let camps = load_campaigns(&e).unwrap();
    let p = build_problem(&e, &camps, "B", None, &FilmSolver::Approx)
        .unwrap()
        .problem;
    let mut free = p.free.0.clone();
    let first = p.tests[0].inputs;
    for x in extra {
        free.push(Parameter {
            init: Some(x.param.get(&first)),
            ..*x
        });
    }
    TireProblem::new(p.tests, ParameterSet(free), FilmSolver::Approx).unwrap()
}

/// Central differences of r along z_k, h = 1e-6 (1 + |z_k|): truncation ~h² and
/// rounding ~1e-16/h, both below 1e-9 of the column here.
fn central(p: &TireProblem, z: &[f64], k: usize) -> Vec<f64> {
    let n = p.n_residuals();
    let h = 1e-6 * (1.0 + z[k].abs());
    let (mut zp, mut zm) = (z.to_vec(), z.to_vec());
    zp[k] += h;
    zm[k] -= h;
    let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
    p.residuals(&zp, &mut rp).unwrap();
    p.residuals(&zm, &mut rm).unwrap();
    (0..n).map(|i| (rp[i] - rm[i]) / (2.0 * h)).collect()
}

fn check(p: &TireProblem, z: &[f64]) {
    check_with(p, z, false)
}

/// As [`check`]; with `vs_largest`, a column agrees to 1e-6 of the largest column
/// instead of its own (a column that nearly vanishes, as l's where regime 3 is rare,
/// is then compared by its size, not by central differences' rounding in it).
fn check_with(p: &TireProblem, z: &[f64], vs_largest: bool) {
    let (n, m) = (p.n_residuals(), p.n_params());
    let largest = (0..m)
        .map(|k| central(p, z, k).iter().map(|v| v * v).sum::<f64>().sqrt())
        .fold(0.0f64, f64::max);
    let mut r = vec![0.0; n];
    let mut j = DMatrix::zeros(n, m);
    p.residuals_and_jacobian(z, &mut r, &mut j).unwrap();
    let mut r_alone = vec![0.0; n];
    p.residuals(z, &mut r_alone).unwrap();
    assert_eq!(
        r, r_alone,
        "residuals from the Jacobian pass equal a plain evaluation"
    );
    for k in 0..m {
        let c = central(p, z, k);
        let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        let diff = (0..n)
            .map(|i| (j[(i, k)] - c[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let name = p.free[k].param.name();
        assert!(norm > 0.0, "{name}: the column is not empty");
        // Agreement to 1e-6 of the column: a wrong term in the chain rule (a
        // missing ⅛ or ¾ power) is off by more than 1e-2.
        let scale = if vs_largest { largest } else { norm };
        assert!(
            diff <= 1e-6 * scale,
            "{name}: exact vs central differ by {diff:e} (column norm {norm:e})"
        );
    }
}

#[test]
fn exact_jacobian_matches_central_differences() {
    // f, d, ∇z, l at the centre of their bounds (in ln θ), and at the starts of the
    // experiment: both have wet cells in all three film regimes on the warm tests.
    let p = problem(&[]);
    let (lo, hi) = p.free.bounds();
    let mid: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
    check(&p, &mid);
    check(&p, &p.free.start());
    let o = p.outcomes(&p.free.start()).unwrap();
    let regimes = o.iter().fold([0; 3], |mut acc, x| {
        for (a, b) in acc.iter_mut().zip(x.regime_counts) {
            *a += b;
        }
        acc
    });
    assert!(
        regimes.iter().filter(|&&c| c > 0).count() >= 2,
        "the check sees more than one film regime: {regimes:?}"
    );
}

#[test]
fn exact_columns_of_freed_rubber_inputs_match_central_differences() {
    // E (log) and ν (linear) enter through E* = E/(1 − ν²).
    let p = problem(&[
        Parameter::free(Param::YoungsModulus, 1e5, 1e9),
        Parameter::free(Param::Nu, 0.0, 0.499),
    ]);
    let mut z = p.free.start();
    let k = p.free.position(Param::Nu).unwrap();
    z[k] = 0.45;
    check(&p, &z);
}

/// `p` with every test's model variant set to `variant` (the same free inputs), the
/// reading of Eq. 1 kept as the experiment has it.
fn with_variant(p: TireProblem, variant: Variant) -> TireProblem {
    let mut tests = p.tests;
    for t in &mut tests {
        t.inputs.variant = Variant {
            thermal: t.inputs.variant.thermal,
            ..variant
        };
    }
    TireProblem::new(tests, p.free, FilmSolver::Approx).unwrap()
}

#[test]
fn exact_columns_under_the_load_weighted_eq27_match_central_differences() {
    // μ_total = Σ μ_cell p / Σ p: the film columns weight each wet cell's derivative
    // by its pressure, the d column −μ_dry Σ_dry p / Σ p (docs/model.md §10).
    let load = Variant {
        weighting: Weighting::Load,
        ..Variant::default()
    };
    let p = with_variant(problem(&[]), load);
    let (lo, hi) = p.free.bounds();
    let mid: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
    check(&p, &mid);
    check(&p, &p.free.start());
}

#[test]
fn exact_columns_under_the_brush_observation_match_central_differences() {
    // Brush: only sliding cells move with f, ∇z, l, E and d, only elastic ones with
    // k_t, and f_rr enters free-rolling tests as −F_z. On the outdoor campaign (wet
    // and dry tests, slips 2–30 % straddling the sliding onset) with all six free.
    let brush = Variant {
        observation: Observation::Brush,
        ..Variant::default()
    };
    let p = with_variant(
        problem(&[
            Parameter::free(Param::KT, 1e6, 1e9),
            Parameter::free(Param::FRr, 0.0, 0.1),
        ]),
        brush,
    );
    check(&p, &p.free.start());
    let mut z = p.free.start();
    z[p.free.position(Param::KT).unwrap()] = (1e7f64).ln();
    check(&p, &z);
}

#[test]
fn exact_columns_under_the_point_source_match_central_differences() {
    // rig-table3 is synthesized and fitted under the paper's point source (docs/model.md
    // §3b): its −1 °C tests melt part of the patch, so f, ∇z and l have columns. The
    // film and friction stage is the same under either reading; this checks that the
    // thermal stage it sits on is the one the residuals use, with the brush observation
    // (the experiment's, k_t and f_rr free) and the direct one (k_t and f_rr, which
    // it does not use, held). l's column nearly vanishes here (regime 3 is rare at the
    // rig): columns are compared to 1e-6 of the largest.
    let p = problem_of("experiments/rig-table3.toml", &[]);
    let names: Vec<&str> = p.free.iter().map(|x| x.param.name()).collect();
    assert!(
        names.contains(&"k_t") && names.contains(&"f_rr"),
        "{names:?}"
    );
    assert!(p
        .outcomes(&p.free.start())
        .unwrap()
        .iter()
        .any(|o| o.n_wet > 0));
    check_with(&p, &p.free.start(), true);
    let (lo, hi) = p.free.bounds();
    let mid: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
    check_with(&p, &mid, true);
    let held = ParameterSet(
        p.free
            .0
            .iter()
            .filter(|x| !matches!(x.param, Param::KT | Param::FRr))
            .cloned()
            .collect(),
    );
    let direct = with_variant(
        TireProblem::new(p.tests, held, FilmSolver::Approx).unwrap(),
        Variant::PAPER,
    );
    check_with(&direct, &direct.free.start(), true);
}
