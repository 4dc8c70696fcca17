//! Viscous, dry and total friction (docs/model.md §5–7).
//!
//! References: Mousavi & Sandu (2020) Eqs. 4, 11, 14 (viscous), 23–26 (dry), 27–28
//! (total); Peng, Xie & Guo (2000) for the heat balance.
//!
//! Assumptions: the viscous friction of a wet cell is the mean of μ(x) = μ_∞/χ(ξ(x))
//! over the cell's extent along rolling (docs/model.md §5); μ_visc and μ_dry are plain
//! means over wet and dry cells; Eq. 27 weights them by area. Known difference from
//! the paper: the dry heat balance is evaluated with the temperature field per unit
//! sliding speed so that μ_dry has its finite limit as v_s → 0 (docs/model.md §6).

use super::film::{
    mean_friction, mean_friction_gradient, ClosedForm, FilmConstants, FilmContext, FilmProfile,
    Regime,
};
use super::film_ode::{OdeSettings, OdeSolution};
use super::ModelError;

/// How Eq. 10 is solved.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum FilmSolver {
    /// The closed form of docs/model.md §5 (the default; within 2 % of the ODE for
    /// I_m ≤ 0.1, up to 13 % off near I_m = 10).
    #[default]
    Approx,
    /// Numerical integration of Eq. 10 with the QLL floor (the reference).
    Ode(OdeSettings),
}

impl FilmSolver {
    /// The names users write (`model.film`, `--film`), in the order of [`parse`](Self::parse).
    pub const NAMES: [&'static str; 2] = ["approx", "ode"];

    /// The name users write in experiment files, flags and reports.
    pub fn name(&self) -> &'static str {
        match self {
            FilmSolver::Approx => "approx",
            FilmSolver::Ode(_) => "ode",
        }
    }

    /// The solver of that name, the ODE with its default settings.
    pub fn parse(name: &str) -> Option<FilmSolver> {
        match name {
            "approx" => Some(FilmSolver::Approx),
            "ode" => Some(FilmSolver::Ode(OdeSettings::default())),
            _ => None,
        }
    }
}

/// The film and viscous friction of one wet cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WetCell {
    /// Mean viscous friction over the cell's extent, –
    pub mu: f64,
    /// Film height at the cell centre h = h_∞ χ(ξ(x_c)), m (NaN unless asked for)
    pub h: f64,
    /// The closed form's regime at the cell centre
    pub regime: Regime,
    /// Melting index I_m (Eq. 9)
    pub i_m: f64,
}

/// The film and mean viscous friction of a wet cell spanning [x_a, x_b] from its
/// column's leading edge, at pressure `p`. The film height costs one more inversion
/// of regime 3; without `with_height` it is left NaN (the hot path of a fit).
pub fn wet_cell(
    ctx: &FilmContext,
    p: f64,
    x_a: f64,
    x_b: f64,
    solver: &FilmSolver,
    with_height: bool,
) -> Result<WetCell, ModelError> {
    let c: FilmConstants = ctx.at(p);
    let x_c = 0.5 * (x_a + x_b);
    let xi_c = (x_c / c.x_ref).sqrt();
    let cf = ClosedForm::new(c.i_m, c.chi0);
    let regime = cf.regime(xi_c);
    let height = |chi: f64| if with_height { c.h_inf * chi } else { f64::NAN };
    let (mu, h) = match solver {
        FilmSolver::Approx => (
            mean_friction(&c, &cf, x_a, x_b),
            height(if with_height { cf.chi(xi_c) } else { 0.0 }),
        ),
        FilmSolver::Ode(settings) => {
            let xi_b = (x_b / c.x_ref).sqrt();
            let sol = OdeSolution::solve(c.i_m, c.chi0, xi_b, settings)?;
            (mean_friction(&c, &sol, x_a, x_b), height(sol.chi(xi_c)))
        }
    };
    Ok(WetCell {
        mu,
        h,
        regime,
        i_m: c.i_m,
    })
}

/// Coordinates of the closed-form film stage's exact derivatives: ln f, ln ∇z, ln l,
/// ln E* (E* = E/(1 − ν²), Eq. 12).
pub const FILM_COORDINATES: usize = 4;

/// The mean viscous friction of a wet cell by the closed form, with its exact
/// derivatives with respect to (ln f, ln ∇z, ln l, ln E*): the chain rule through the
/// cell's constants ([`FilmContext::log_jacobian`]) and the closed form
/// ([`mean_friction_gradient`]).
pub fn wet_cell_gradient(
    ctx: &FilmContext,
    p: f64,
    x_a: f64,
    x_b: f64,
) -> (WetCell, [f64; FILM_COORDINATES]) {
    let c = ctx.at(p);
    let cf = ClosedForm::new(c.i_m, c.chi0);
    let (mu, by_constant) = mean_friction_gradient(&c, &cf, x_a, x_b);
    let jac = ctx.log_jacobian(&c, p);
    let mut grad = [0.0; FILM_COORDINATES];
    for (g, j) in grad.iter_mut().enumerate() {
        *j = (0..4).map(|i| by_constant[i] * jac[i][g]).sum();
    }
    let cell = WetCell {
        mu,
        h: f64::NAN,
        regime: cf.regime((0.5 * (x_a + x_b) / c.x_ref).sqrt()),
        i_m: c.i_m,
    };
    (cell, grad)
}

/// Dry friction from the heat balance q_generated = q_tread + q_ice (Eqs. 23–26):
/// μ_dry = (λ + k_r) ΔT̄_dry /(d p̄_dry v_s), with ΔT̄_dry/v_s given directly
/// (`mean_dt_per_vs`, K·s/m) so that v_s → 0 has its finite limit.
pub fn dry_friction(lambda: f64, k_r: f64, mean_dt_per_vs: f64, d: f64, mean_p: f64) -> f64 {
    (lambda + k_r) * mean_dt_per_vs / (d * mean_p)
}

/// μ_total = A_r μ_visc + (1 − A_r) μ_dry (Eq. 27); a term with zero area drops out.
pub fn total_friction(a_r: f64, mu_visc: Option<f64>, mu_dry: Option<f64>) -> f64 {
    a_r * mu_visc.unwrap_or(0.0) + (1.0 - a_r) * mu_dry.unwrap_or(0.0)
}
