//! The water film by numerical integration of Eq. 10 with the quasi-liquid-layer
//! floor (docs/model.md §5): the reference the closed form is checked against, and the
//! `ode` film solver.
//!
//! ```text
//! I_m dχ/(2ξ dξ) = 1/χ − 1/ξ − χ³,   χ(0) = χ_0,   χ ≥ χ_0          (Eq. 10)
//! J(ξ) = ∫₀^ξ s/χ(s) ds
//! ```
//!
//! On the floor χ = χ_0 the right-hand side is ≤ 0 exactly while ξ ≤ ξ_q =
//! χ_0/(1 − χ_0⁴) (and everywhere when χ_0 ≥ 1), and it is > 0 at χ = χ_0 beyond
//! ξ_q, so the floor holds on [0, ξ_q] and never again: the integration starts at
//! (ξ_q, χ_0) with J = ξ_q²/(2χ_0), away from the 1/ξ singularity.
//!
//! The equation is stiff for small I_m (∂f/∂χ ~ −2ξ/(I_m χ²)). It is integrated by
//! TR-BDF2 (Bank et al. 1985; Hosea & Shampine 1996, Appl. Numer. Math. 20, 21–37)
//! written as an L-stable, stiffly accurate ESDIRK with an embedded third-order
//! error estimate (filtered by (1 − γ/2 h ∂f/∂χ)⁻¹ for stiffness), adaptive steps and
//! a cubic Hermite dense output. A hand-written scalar solver, because the problem
//! is one stiff scalar equation plus a quadrature, with an exactly known switch
//! point: a general ODE crate would bring event handling and linear algebra this
//! does not need.

use super::film::FilmProfile;
use super::ModelError;

/// Settings of the film ODE solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdeSettings {
    /// Relative tolerance on χ and J per step (default 1e-8).
    pub rtol: f64,
    /// Absolute tolerance (default 1e-12).
    pub atol: f64,
    /// Step budget (default 200 000); exceeding it is a [`ModelError::FilmSolver`].
    pub max_steps: usize,
}

impl Default for OdeSettings {
    fn default() -> Self {
        OdeSettings {
            rtol: 1e-8,
            atol: 1e-12,
            max_steps: 200_000,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Knot {
    xi: f64,
    chi: f64,
    dchi: f64,
    j: f64,
}

/// A numerical solution of Eq. 10 on [0, ξ_max], with dense output.
#[derive(Debug, Clone, PartialEq)]
pub struct OdeSolution {
    pub i_m: f64,
    pub chi0: f64,
    /// End of the floor, ξ_q (None: floor everywhere, χ_0 ≥ 1)
    pub xi_floor_end: Option<f64>,
    /// Accepted and rejected steps
    pub steps: (usize, usize),
    knots: Vec<Knot>,
}

/// γ = 2 − √2 of TR-BDF2; the ESDIRK diagonal is d = γ/2.
const GAMMA: f64 = 2.0 - std::f64::consts::SQRT_2;
const DIAG: f64 = GAMMA / 2.0;
/// w = √2/4: the weight of the first two stages in the BDF2 stage.
const W: f64 = std::f64::consts::SQRT_2 / 4.0;

/// dχ/dξ from Eq. 10: (2/I_m)(ξ/χ − 1 − ξχ³), and its χ-derivative.
fn rhs(i_m: f64, xi: f64, chi: f64) -> (f64, f64) {
    let k = 2.0 / i_m;
    let c2 = chi * chi;
    (
        k * (xi / chi - 1.0 - xi * c2 * chi),
        k * (-xi / c2 - 3.0 * xi * c2),
    )
}

/// Solves y = c + h d f(ξ, y) for χ by Newton; None if it does not converge or
/// leaves χ > 0.
fn implicit_stage(i_m: f64, xi: f64, c: f64, hd: f64, guess: f64) -> Option<f64> {
    let mut y = guess;
    for _ in 0..30 {
        let (f, fy) = rhs(i_m, xi, y);
        let delta = (y - c - hd * f) / (1.0 - hd * fy);
        let mut next = y - delta;
        if next <= 0.0 {
            next = y / 2.0;
        }
        if (next - y).abs() <= 1e-14 * next.abs() {
            return Some(next);
        }
        y = next;
    }
    None
}

impl OdeSolution {
    /// Integrates Eq. 10 from ξ = 0 to `xi_max`.
    pub fn solve(i_m: f64, chi0: f64, xi_max: f64, s: &OdeSettings) -> Result<Self, ModelError> {
        if !(i_m > 0.0 && i_m.is_finite() && chi0 > 0.0 && chi0.is_finite()) {
            return Err(ModelError::FilmSolver(format!(
                "needs I_m > 0 and χ_0 > 0, got I_m = {i_m}, χ_0 = {chi0}"
            )));
        }
        let mut sol = OdeSolution {
            i_m,
            chi0,
            xi_floor_end: None,
            steps: (0, 0),
            knots: Vec::new(),
        };
        if chi0 >= 1.0 {
            return Ok(sol);
        }
        let xi_q = chi0 / (1.0 - chi0.powi(4));
        sol.xi_floor_end = Some(xi_q);
        let mut xi = xi_q;
        let mut chi = chi0;
        let mut j = xi_q * xi_q / (2.0 * chi0);
        let (mut f1, _) = rhs(i_m, xi, chi);
        sol.knots.push(Knot {
            xi,
            chi,
            dchi: f1,
            j,
        });
        if xi_max <= xi_q {
            return Ok(sol);
        }
        let mut h = 1e-6 * xi_q.max(1.0);
        while xi < xi_max {
            if sol.steps.0 + sol.steps.1 >= s.max_steps {
                return Err(ModelError::FilmSolver(format!(
                    "step budget {} exhausted at ξ = {xi:.6e} of {xi_max:.6e} \
                     (I_m = {i_m:.3e}, χ_0 = {chi0:.3e})",
                    s.max_steps
                )));
            }
            let last = xi + h >= xi_max;
            if last {
                h = xi_max - xi;
            }
            if h <= 1e-14 * xi {
                return Err(ModelError::FilmSolver(format!(
                    "step size underflow at ξ = {xi:.6e} (I_m = {i_m:.3e}, χ_0 = {chi0:.3e})"
                )));
            }
            let hd = h * DIAG;
            // Stage 2 (trapezoid to ξ + γh), stage 3 (BDF2 to ξ + h).
            let xi2 = xi + GAMMA * h;
            let xi3 = xi + h;
            let stages = implicit_stage(i_m, xi2, chi + hd * f1, hd, chi).and_then(|y2| {
                let (f2, _) = rhs(i_m, xi2, y2);
                let c3 = chi + h * W * (f1 + f2);
                implicit_stage(i_m, xi3, c3, hd, y2).map(|y3| (y2, f2, y3))
            });
            let Some((y2, f2, y3)) = stages else {
                sol.steps.1 += 1;
                h /= 4.0;
                continue;
            };
            let (f3, fy3) = rhs(i_m, xi3, y3);
            // J by the same quadrature: J' = ξ/χ at the three stages.
            let (g1, g2, g3) = (xi / chi, xi2 / y2, xi3 / y3);
            let j3 = j + h * (W * (g1 + g2) + DIAG * g3);
            // Embedded 3rd-order weights b̂ = ((1−w)/3, (3w+1)/3, d/3).
            let (e1, e2, e3) = (
                W - (1.0 - W) / 3.0,
                W - (3.0 * W + 1.0) / 3.0,
                DIAG - DIAG / 3.0,
            );
            let err_chi = h * (e1 * f1 + e2 * f2 + e3 * f3) / (1.0 - hd * fy3);
            let err_j = h * (e1 * g1 + e2 * g2 + e3 * g3);
            let norm = (err_chi.abs() / (s.atol + s.rtol * y3.abs()))
                .max(err_j.abs() / (s.atol + s.rtol * j3.abs()));
            let factor = if norm == 0.0 {
                5.0
            } else {
                (0.9 * norm.powf(-1.0 / 3.0)).clamp(0.2, 5.0)
            };
            if norm <= 1.0 {
                sol.steps.0 += 1;
                xi = if last { xi_max } else { xi3 };
                chi = y3;
                j = j3;
                f1 = f3;
                sol.knots.push(Knot {
                    xi,
                    chi,
                    dchi: f3,
                    j,
                });
                h *= factor;
            } else {
                sol.steps.1 += 1;
                h *= factor.min(0.9);
            }
        }
        Ok(sol)
    }

    /// The step [k, k+1] that holds ξ (ξ beyond the last knot uses the last step).
    fn segment(&self, xi: f64) -> (Knot, Knot) {
        let n = self.knots.len();
        let k = self.knots.partition_point(|k| k.xi < xi).clamp(1, n - 1);
        (self.knots[k - 1], self.knots[k])
    }

    /// dχ/dξ from the dense output (cubic Hermite derivative): for residual checks.
    pub fn dchi(&self, xi: f64) -> f64 {
        if self.on_floor(xi) {
            return 0.0;
        }
        let (a, b) = self.segment(xi);
        let h = b.xi - a.xi;
        let t = (xi - a.xi) / h;
        let (dh00, dh10, dh01, dh11) = (
            6.0 * t * t - 6.0 * t,
            3.0 * t * t - 4.0 * t + 1.0,
            -6.0 * t * t + 6.0 * t,
            3.0 * t * t - 2.0 * t,
        );
        (dh00 * a.chi + dh01 * b.chi) / h + dh10 * a.dchi + dh11 * b.dchi
    }

    fn on_floor(&self, xi: f64) -> bool {
        self.knots.len() < 2 || self.xi_floor_end.is_none_or(|q| xi <= q)
    }
}

/// Cubic Hermite interpolation on [a, b].
fn hermite(xa: f64, ya: f64, da: f64, xb: f64, yb: f64, db: f64, x: f64) -> f64 {
    let h = xb - xa;
    let t = (x - xa) / h;
    let t2 = t * t;
    let t3 = t2 * t;
    (2.0 * t3 - 3.0 * t2 + 1.0) * ya
        + (t3 - 2.0 * t2 + t) * h * da
        + (-2.0 * t3 + 3.0 * t2) * yb
        + (t3 - t2) * h * db
}

impl FilmProfile for OdeSolution {
    fn chi(&self, xi: f64) -> f64 {
        if self.on_floor(xi) {
            return self.chi0;
        }
        let (a, b) = self.segment(xi);
        hermite(a.xi, a.chi, a.dchi, b.xi, b.chi, b.dchi, xi)
    }

    fn j(&self, xi: f64) -> f64 {
        if self.on_floor(xi) {
            return xi * xi / (2.0 * self.chi0);
        }
        let (a, b) = self.segment(xi);
        hermite(a.xi, a.j, a.xi / a.chi, b.xi, b.j, b.xi / b.chi, xi)
    }
}
