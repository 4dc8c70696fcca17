//! The numerical film solution against Eq. 10 itself and against the closed form
//! (docs/model.md §5).

use atiim::model::film::{ClosedForm, FilmProfile};
use atiim::model::film_ode::{OdeSettings, OdeSolution};

fn log_grid(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
}

/// Residual of Eq. 10, I_m χ'/(2ξ) − (1/χ − 1/ξ − χ³), relative to the size of its
/// largest term: the dense output's χ and χ' at points between the solver's knots.
fn relative_residual(sol: &OdeSolution, xi: f64) -> f64 {
    let chi = sol.chi(xi);
    let lhs = sol.i_m * sol.dchi(xi) / (2.0 * xi);
    let rhs = 1.0 / chi - 1.0 / xi - chi.powi(3);
    let scale = (1.0 / chi).max(1.0 / xi).max(chi.powi(3));
    (lhs - rhs).abs() / scale
}

fn worst_residual(settings: &OdeSettings) -> f64 {
    let mut worst: f64 = 0.0;
    for &i_m in &[1e-3, 0.01, 0.1, 1.0, 10.0] {
        for &chi0 in &[0.01, 0.1, 0.5, 0.9] {
            let sol = OdeSolution::solve(i_m, chi0, 50.0, settings).unwrap();
            let xi_q = sol.xi_floor_end.unwrap();
            for xi in log_grid(xi_q * 1.001, 50.0, 400) {
                worst = worst.max(relative_residual(&sol, xi));
            }
        }
    }
    worst
}

#[test]
fn ode_solution_satisfies_eq10() {
    // Checked at 400 log-spaced points per case (I_m from 1e-3 to 10, χ0 from 0.01
    // to 0.9), between the solver's knots, where χ and χ' come from the dense output.
    // The residual is below the solver's tolerance in the units the solver controls:
    // its per-step error test bounds the local error by rtol, and the dense output's
    // derivative error is of the same order divided by the step, so the residual,
    // relative to Eq. 10's largest term, must fall with the tolerance. Measured:
    // 2.1e-6 at rtol 1e-8; bound 1e-5. And tightening rtol by 100 must cut it by at
    // least 10 (the solver converges to Eq. 10, not to something else).
    let coarse = worst_residual(&OdeSettings::default());
    assert!(
        coarse < 1e-5,
        "worst relative residual of Eq. 10 at rtol 1e-8: {coarse:e}"
    );
    let fine = worst_residual(&OdeSettings {
        rtol: 1e-10,
        atol: 1e-14,
        ..OdeSettings::default()
    });
    assert!(
        fine < coarse / 10.0,
        "rtol 1e-10 gives {fine:e}, rtol 1e-8 gives {coarse:e}"
    );
}

#[test]
fn floor_holds_exactly_until_xi_q_and_chi_stays_above_it() {
    // On the floor the right-hand side is ≤ 0 while ξ ≤ ξ_q = χ0/(1 − χ0⁴).
    let sol = OdeSolution::solve(0.05, 0.3, 20.0, &OdeSettings::default()).unwrap();
    let xi_q = 0.3 / (1.0 - 0.3f64.powi(4));
    assert!((sol.xi_floor_end.unwrap() - xi_q).abs() < 1e-15);
    for xi in log_grid(1e-3, 20.0, 300) {
        assert!(
            sol.chi(xi) >= 0.3 - 1e-12,
            "χ({xi}) = {} below the floor",
            sol.chi(xi)
        );
    }
    // χ0 ≥ 1: the floor everywhere, J = ξ²/(2χ0).
    let flat = OdeSolution::solve(0.05, 1.2, 20.0, &OdeSettings::default()).unwrap();
    assert_eq!(flat.chi(7.0), 1.2);
    assert!((flat.j(7.0) - 49.0 / 2.4).abs() < 1e-12);
}

fn worst_j_gap(i_m: f64) -> (f64, f64, f64) {
    let settings = OdeSettings::default();
    let mut worst = (0.0, 0.0, 0.0);
    for chi0 in log_grid(0.01, 1.2, 12) {
        let sol = OdeSolution::solve(i_m, chi0, 50.0, &settings).unwrap();
        let cf = ClosedForm::new(i_m, chi0);
        for xi in log_grid(0.05, 50.0, 60) {
            let gap = (cf.j(xi) - sol.j(xi)).abs() / sol.j(xi);
            if gap > worst.0 {
                worst = (gap, chi0, xi);
            }
        }
    }
    worst
}

#[test]
fn closed_form_within_2_percent_for_small_melting_index() {
    // docs/model.md §5: within 2 % for I_m ≤ 0.1 over χ0 ∈ [0.01, 1.2], ξ ∈ [0.05, 50]
    // (worst seen there 1.3 %).
    for &i_m in &[1e-3, 1e-2, 0.05, 0.1] {
        let (gap, chi0, xi) = worst_j_gap(i_m);
        assert!(
            gap < 0.02,
            "I_m = {i_m}: J differs by {:.2} % at χ0 = {chi0:.3}, ξ = {xi:.3}",
            100.0 * gap
        );
    }
}

#[test]
fn closed_form_departs_at_large_melting_index() {
    // docs/model.md §5: about 2.3 % at I_m = 0.3 and up to 13 % at I_m = 10. The gap at
    // I_m = 10 must be far above the 2 % band (so the ODE is not the closed form
    // again) and near the spec's 13 %: accepted 8–18 %.
    let (gap, chi0, xi) = worst_j_gap(10.0);
    assert!(
        (0.08..0.18).contains(&gap),
        "I_m = 10: worst J gap {:.2} % at χ0 = {chi0:.3}, ξ = {xi:.3}",
        100.0 * gap
    );
    let (gap03, ..) = worst_j_gap(0.3);
    assert!(
        gap03 > 0.015 && gap03 < 0.04,
        "I_m = 0.3: worst J gap {:.2} %",
        100.0 * gap03
    );
}
