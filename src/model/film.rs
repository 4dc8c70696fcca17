//! The Wiese water film and its viscous friction, closed form (docs/model.md §5).
//!
//! References: Wiese, Kessel, Mundl & Wies (2012), Tire Sci. Technol. 40, 124–150;
//! Mousavi & Sandu (2020) Eqs. 5–22.
//!
//! Assumptions (docs/model.md §5): Wiese's sliding-block equation is applied with v = v_s
//! and x the distance from the column's leading edge; each wet cell is treated with
//! its own pressure P = p_ij as if that state held from the leading edge (local
//! similarity); the quasi-liquid layer is a floor the film never drops below.
//!
//! Known differences from the paper: Eq. 21 as printed has the wrong sign on its
//! first term; [`g`] is the corrected antiderivative (see [`g_printed`] and the
//! test that shows the difference). Eq. 8's "κ_v" is read as κ_x.

use super::materials::IceWater;

/// The per-cell constants of Eqs. 6–9, 11–13, 17–19, 22.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmConstants {
    /// κ, relative real contact area (Eq. 12)
    pub kappa: f64,
    /// κ_x = √κ (isotropic, Eq. 13)
    pub kappa_x: f64,
    /// h_∞, m (Eq. 7)
    pub h_inf: f64,
    /// I_m, melting index (Eq. 9)
    pub i_m: f64,
    /// x_ref, m (Eq. 8)
    pub x_ref: f64,
    /// μ_∞ (Eq. 11)
    pub mu_inf: f64,
    /// χ_0 = f h_QLL / h_∞ (Eq. 17)
    pub chi0: f64,
}

/// Largest melting index at which the closed-form film is trusted: docs/model.md §5 finds
/// it within 2 % of Eq. 10 up to here (the `ode` solver is the reference beyond).
pub const APPROX_I_M_LIMIT: f64 = 0.1;

/// h_QLL = (34 − 21 log10 ΔT_m) nm (Eq. 18, ΔT_m in K), in m.
pub fn h_qll(dt_melt: f64) -> f64 {
    (34.0 - 21.0 * dt_melt.log10()) * 1e-9
}

/// κ = 1 − exp(−3.325 P/(E* ∇z)) (Eq. 12).
pub fn kappa(pressure: f64, e_star: f64, gradz: f64) -> f64 {
    -(-3.325 * pressure / (e_star * gradz)).exp_m1()
}

/// ⟨D⟩ = 2 l /(∇z √π) (Eq. 6, second form), m.
pub fn mean_contact_diameter(l: f64, gradz: f64) -> f64 {
    2.0 * l / (gradz * std::f64::consts::PI.sqrt())
}

/// What the film stage shares across the wet cells of one evaluation: everything in
/// Eqs. 6–9, 11, 17–18 but the cell's pressure P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmContext {
    /// E* = E/(1 − ν²), Pa (Eq. 12)
    e_star: f64,
    /// ∇z (Eq. 12)
    gradz: f64,
    /// 3 η² ⟨D⟩² v² / (8 ρ_i L), so that h_∞⁴ = this · κ_x / P (Eq. 7)
    h4_coef: f64,
    /// π η L v² / (λ C ΔT_m²), so that I_m = this · κ_x (Eq. 9)
    i_m_coef: f64,
    /// (3 ρ_i L ⟨D⟩² / 8)^(1/2), so that x_ref = this /(κ_x P)^(1/2) / I_m (Eq. 8)
    x_ref_coef: f64,
    /// η v, for μ_∞ = η v κ /(h_∞ P) (Eq. 11)
    eta_v: f64,
    /// f h_QLL, m (Eqs. 17–18)
    f_h_qll: f64,
}

impl FilmContext {
    /// `v` = v_s (m/s), `dt_melt` = T_m − T_ice (K), `e_star` = E/(1 − ν²) (Pa),
    /// `gradz` = ∇z, `l` (m), `f` the QLL factor.
    pub fn new(
        v: f64,
        dt_melt: f64,
        e_star: f64,
        gradz: f64,
        l: f64,
        f: f64,
        ice: &IceWater,
    ) -> Self {
        let IceWater {
            density: rho,
            conductivity: lambda,
            specific_heat: c,
            latent_heat: lat,
            viscosity: eta,
            ..
        } = *ice;
        let d = mean_contact_diameter(l, gradz);
        FilmContext {
            e_star,
            gradz,
            h4_coef: 3.0 * eta * eta * d * d * v * v / (8.0 * rho * lat),
            i_m_coef: std::f64::consts::PI * eta * lat * v * v / (lambda * c * dt_melt * dt_melt),
            x_ref_coef: (3.0 * rho * lat * d * d / 8.0).sqrt(),
            eta_v: eta * v,
            f_h_qll: f * h_qll(dt_melt),
        }
    }

    /// The constants of a cell at pressure `p` (Pa).
    pub fn at(&self, p: f64) -> FilmConstants {
        // Eq. 12: κ = 1 − exp(−3.325 P/(E* ∇z)); Eq. 13 (isotropic): κ_x = √κ
        let kappa = kappa(p, self.e_star, self.gradz);
        let kappa_x = kappa.sqrt();
        // (1/P and 1/h_∞ are formed once: divisions are the slow part of this stage.)
        let inv_p = 1.0 / p;
        // Eq. 7: h_∞ = (3 η² κ_x ⟨D⟩² v² / (8 ρ_i L P))^(1/4)
        let h_inf = (self.h4_coef * kappa_x * inv_p).sqrt().sqrt();
        let inv_h = 1.0 / h_inf;
        // Eq. 9: I_m = π η L κ_x v² / (λ C ΔT_m²)
        let i_m = self.i_m_coef * kappa_x;
        // Eq. 8: x_ref = (1/I_m) (3 ρ_i L ⟨D⟩² / (8 κ_x P))^(1/2)
        let x_ref = self.x_ref_coef / ((kappa_x * p).sqrt() * i_m);
        // Eq. 11: μ_∞ = η v κ / (h_∞ P)
        let mu_inf = self.eta_v * kappa * inv_h * inv_p;
        // Eq. 17: χ_0 = f h_QLL / h_∞
        let chi0 = self.f_h_qll * inv_h;
        FilmConstants {
            kappa,
            kappa_x,
            h_inf,
            i_m,
            x_ref,
            mu_inf,
            chi0,
        }
    }
}

/// u₊ = (√(1 + 2 I_m) − 1)/I_m (Eq. 19), in the cancellation-free form 2/(√(1+2I_m)+1).
pub fn u_plus(i_m: f64) -> f64 {
    2.0 / ((1.0 + 2.0 * i_m).sqrt() + 1.0)
}

/// χ₂ = (1 − u₊)^(1/4) (Eq. 22), with 1 − u₊ = 2 I_m /(√(1+2I_m)+1)² (no cancellation).
pub fn chi2(i_m: f64) -> f64 {
    let r = (1.0 + 2.0 * i_m).sqrt() + 1.0;
    (2.0 * i_m / (r * r)).sqrt().sqrt()
}

/// Corrected Eq. 21 antiderivative of the regime-3 integrand (1 + 3χ⁴)/(1 − χ⁴)³:
/// G(χ) = χ(5 − χ⁴)/(8(1 − χ⁴)²) + (3/32) ln((1+χ)/(1−χ)) + (3/16) arctan χ, 0 ≤ χ < 1.
pub fn g(chi: f64) -> f64 {
    let c4 = chi.powi(4);
    let one_m = 1.0 - c4;
    chi * (5.0 - c4) / (8.0 * one_m * one_m)
        + 3.0 / 32.0 * (2.0 * chi.atanh())
        + 3.0 / 16.0 * chi.atan()
}

/// Eq. 21 exactly as printed in the paper,
/// χ(χ⁴ − 5)/(8(χ⁴ − 1)²) + (3/32) ln|(χ+1)/(χ−1)| + (3/16) arctan χ. Kept only to show, in a test, that it does not differentiate back
/// to the integrand; the model never uses it.
pub fn g_printed(chi: f64) -> f64 {
    let c4 = chi.powi(4);
    chi * (c4 - 5.0) / (8.0 * (c4 - 1.0).powi(2))
        + 3.0 / 32.0 * ((chi + 1.0) / (chi - 1.0)).abs().ln()
        + 3.0 / 16.0 * chi.atan()
}

/// The regime-3 integrand s/χ ds expressed in χ: (1 + 3χ⁴)/(1 − χ⁴)³.
pub fn regime3_integrand(chi: f64) -> f64 {
    let c4 = chi.powi(4);
    (1.0 + 3.0 * c4) / (1.0 - c4).powi(3)
}

/// G(χ_b) − G(χ_a) for 0 ≤ χ_a ≤ χ_b < 1, with one logarithm and one arctangent:
/// atanh b − atanh a = ½ ln(1 + 2(b − a)/((1 − b)(1 + a))) and
/// arctan b − arctan a = arctan((b − a)/(1 + ab)) — exact identities for these
/// arguments, and free of the cancellation of subtracting two large G values.
pub fn g_difference(a: f64, b: f64) -> f64 {
    let rational = |c: f64| {
        let c4 = c * c * c * c;
        let one_m = 1.0 - c4;
        c * (5.0 - c4) / (8.0 * one_m * one_m)
    };
    let d = b - a;
    rational(b) - rational(a)
        + 3.0 / 32.0 * (2.0 * d / ((1.0 - b) * (1.0 + a))).ln_1p()
        + 3.0 / 16.0 * (d / (1.0 + a * b)).atan()
}

/// Regime 3, quasi-static: the χ in (0, 1) with ξ = χ/(1 − χ⁴).
///
/// Solves φ(χ) = χ + ξχ⁴ − ξ = 0 (φ increasing on (0, 1), one root) by Halley's
/// method from a starting value within a few per cent of the root: the series χ = ξ − ξ⁵ + 4ξ⁹
/// for small ξ, χ = 1 − u/4 − u²/32 (u = 1/ξ) for large ξ, and a line between the
/// two in between. Two or three steps then reach rounding.
pub fn chi_quasi_static(xi: f64) -> f64 {
    if xi <= 0.0 {
        return 0.0;
    }
    halley_quasi_static(xi, series_start(xi))
}

/// [`chi_quasi_static`]'s start: the small-ξ series, the large-ξ series, or the line
/// between them (0 for ξ ≤ 0).
fn series_start(xi: f64) -> f64 {
    if xi <= 0.0 {
        return 0.0;
    }
    let small = |x: f64| {
        let x4 = x * x * x * x;
        x * (1.0 - x4 + 4.0 * x4 * x4)
    };
    let large = |x: f64| {
        let u = 1.0 / x;
        1.0 - u / 4.0 - u * u / 32.0
    };
    if xi <= 0.5 {
        small(xi)
    } else if xi >= 2.0 {
        large(xi)
    } else {
        let (lo, hi) = (small(0.5), large(2.0));
        lo + (hi - lo) * (xi - 0.5) / 1.5
    }
}

/// Halley's step δ = 2φφ'/(2φ'² − φφ'') on φ(χ) = χ + ξχ⁴ − ξ (φ' = 1 + 4ξχ³,
/// φ'' = 12ξχ²): cubic convergence, one division per step like Newton's.
#[inline]
fn halley_step(xi: f64, chi: f64) -> f64 {
    let c2 = chi * chi;
    let c3 = c2 * chi;
    let phi = chi + xi * (c3 * chi - 1.0);
    let d1 = 1.0 + 4.0 * xi * c3;
    let d2 = 12.0 * xi * c2;
    2.0 * phi * d1 / (2.0 * d1 * d1 - phi * d2)
}

/// Halley's iteration from `chi` until a step is below 1e-6 χ.
#[inline]
fn halley_quasi_static(xi: f64, mut chi: f64) -> f64 {
    for _ in 0..100 {
        let step = halley_step(xi, chi);
        chi -= step;
        // Once a step is below 1e-6 χ the remaining error is of order its cube,
        // below 1e-17 χ: the iterate is exact to rounding.
        if step.abs() <= 1e-6 * chi {
            break;
        }
    }
    chi
}

/// The film regimes of docs/model.md §5.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Regime {
    /// Regime 1: on the quasi-liquid-layer floor, χ = χ_0
    Floor = 1,
    /// Regime 2: χ = u₊ ξ
    Linear = 2,
    /// Regime 3: quasi-static, ξ = χ/(1 − χ⁴)
    QuasiStatic = 3,
}

/// A film profile χ(ξ) and its friction integral J(ξ) = ∫₀^ξ s/χ(s) ds.
pub trait FilmProfile {
    fn chi(&self, xi: f64) -> f64;
    fn j(&self, xi: f64) -> f64;
    /// J(ξ_b) − J(ξ_a); a profile may compute it without either end's constant.
    fn j_between(&self, xi_a: f64, xi_b: f64) -> f64 {
        self.j(xi_b) - self.j(xi_a)
    }
}

/// Which of the three cases of docs/model.md §5 a (χ_0, I_m) pair falls in, with its
/// break points.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Case {
    /// χ_0 < χ₂: floor up to ξ₁ = χ_0/u₊, linear up to ξ₂ = χ₂/u₊, then quasi-static.
    ThreeRegimes { xi1: f64, xi2: f64 },
    /// χ₂ ≤ χ_0 < 1: floor up to ξ_q = χ_0/(1 − χ_0⁴), then quasi-static.
    FloorThenQuasiStatic { xi_q: f64 },
    /// χ_0 ≥ 1: floor everywhere.
    FloorOnly,
}

/// The approximate (closed-form) solution of Eq. 10 with the QLL floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedForm {
    pub chi0: f64,
    pub u_plus: f64,
    /// χ₂ in the three-regime case (NaN where the case does not use it)
    pub chi2: f64,
    case: Case,
    /// J at the start of regime 3 (I₁ + I₂, or the floor's part in the middle case)
    j3_start: f64,
    /// χ where regime 3 starts: χ₂, or χ_0 in the middle case
    chi3_start: f64,
}

impl ClosedForm {
    pub fn new(i_m: f64, chi0: f64) -> ClosedForm {
        // u₊ = 2/r and χ₂⁴ = 1 − u₊ = 2 I_m/r² with r = √(1 + 2 I_m) + 1 (Eqs. 19, 22):
        // the case test χ_0 < χ₂ is made on fourth powers, and χ₂ taken only when used.
        let r = (1.0 + 2.0 * i_m).sqrt() + 1.0;
        let u = 2.0 / r;
        let chi2_4 = 2.0 * i_m / (r * r);
        let chi0_4 = chi0 * chi0 * chi0 * chi0;
        let (case, j3_start, chi3_start, c2) = if chi0 >= 1.0 {
            (Case::FloorOnly, 0.0, 0.0, f64::NAN)
        } else if chi0_4 < chi2_4 {
            let c2 = chi2_4.sqrt().sqrt();
            // 1/u₊ = r/2: no division
            let inv_u = 0.5 * r;
            let xi1 = chi0 * inv_u;
            let xi2 = c2 * inv_u;
            // I₁ = χ_0/(2u₊²) (Eq. 16), I₂ = (χ₂ − χ_0)/u₊² (Eq. 20)
            let i1 = 0.5 * chi0 * inv_u * inv_u;
            let i2 = (c2 - chi0) * inv_u * inv_u;
            (Case::ThreeRegimes { xi1, xi2 }, i1 + i2, c2, c2)
        } else {
            let xi_q = chi0 / (1.0 - chi0_4);
            (
                Case::FloorThenQuasiStatic { xi_q },
                xi_q * xi_q / (2.0 * chi0),
                chi0,
                f64::NAN,
            )
        };
        ClosedForm {
            chi0,
            u_plus: u,
            chi2: c2,
            case,
            j3_start,
            chi3_start,
        }
    }

    pub fn regime(&self, xi: f64) -> Regime {
        match self.case {
            Case::FloorOnly => Regime::Floor,
            Case::ThreeRegimes { xi1, xi2 } => {
                if xi <= xi1 {
                    Regime::Floor
                } else if xi <= xi2 {
                    Regime::Linear
                } else {
                    Regime::QuasiStatic
                }
            }
            Case::FloorThenQuasiStatic { xi_q } => {
                if xi <= xi_q {
                    Regime::Floor
                } else {
                    Regime::QuasiStatic
                }
            }
        }
    }

    /// The break points (ξ₁, ξ₂) or (ξ_q, ξ_q); None on the floor everywhere.
    pub fn breaks(&self) -> Option<(f64, f64)> {
        match self.case {
            Case::FloorOnly => None,
            Case::ThreeRegimes { xi1, xi2 } => Some((xi1, xi2)),
            Case::FloorThenQuasiStatic { xi_q } => Some((xi_q, xi_q)),
        }
    }
}

impl FilmProfile for ClosedForm {
    fn chi(&self, xi: f64) -> f64 {
        match self.regime(xi) {
            Regime::Floor => self.chi0,
            Regime::Linear => self.u_plus * xi,
            Regime::QuasiStatic => chi_quasi_static(xi),
        }
    }

    fn j(&self, xi: f64) -> f64 {
        match self.regime(xi) {
            // regime 1: ξ²/(2χ_0)
            Regime::Floor => xi * xi / (2.0 * self.chi0),
            // regime 2: I₁ + (ξ − ξ₁)/u₊
            Regime::Linear => {
                let Case::ThreeRegimes { xi1, .. } = self.case else {
                    unreachable!("the linear regime exists only in the three-regime case")
                };
                self.chi0 / (2.0 * self.u_plus * self.u_plus) + (xi - xi1) / self.u_plus
            }
            // regime 3: J_start + G(χ(ξ)) − G(χ_start)
            Regime::QuasiStatic => self.j3_start + g(chi_quasi_static(xi)) - g(self.chi3_start),
        }
    }

    /// Both ends in regime 3: G(χ(ξ_b)) − G(χ(ξ_a)), the regime's start cancels.
    fn j_between(&self, xi_a: f64, xi_b: f64) -> f64 {
        if self.regime(xi_a) == Regime::QuasiStatic {
            g_difference(chi_quasi_static(xi_a), chi_quasi_static(xi_b))
        } else {
            self.j(xi_b) - self.j(xi_a)
        }
    }
}

impl ClosedForm {
    /// J(ξ_b) − J(ξ_a) as [`FilmProfile::j_between`], with χ(ξ_a) and χ(ξ_b) (the
    /// regime-3 inversions done once for both).
    pub fn j_between_and_chi(&self, xi_a: f64, xi_b: f64) -> (f64, f64, f64) {
        if self.regime(xi_a) == Regime::QuasiStatic {
            let (ca, cb) = (chi_quasi_static(xi_a), chi_quasi_static(xi_b));
            (g_difference(ca, cb), ca, cb)
        } else {
            (self.j(xi_b) - self.j(xi_a), self.chi(xi_a), self.chi(xi_b))
        }
    }
}

impl ClosedForm {
    /// (∂J/∂ln χ_0, ∂J/∂ln I_m) at ξ, by differentiating J(ξ) = ∫₀^ξ s/χ(s) ds under
    /// the integral: χ is continuous at the break points, so their moving adds
    /// nothing, and regime 3 (ξ = χ/(1 − χ⁴)) depends on neither. Regime 1 (χ = χ_0)
    /// gives −min(ξ, ξ_floor)²/(2χ_0); regime 2 (χ = u₊ ξ, with
    /// ∂u₊/∂I_m /u₊² = −1/(2√(1 + 2I_m)) from Eq. 19) gives
    /// I_m (min(ξ, ξ₂) − ξ₁)⁺/(2√(1 + 2I_m)).
    pub fn dj_dln(&self, xi: f64, i_m: f64) -> (f64, f64) {
        let floor = |end: f64| -end * end / (2.0 * self.chi0);
        match self.case {
            Case::FloorOnly => (floor(xi), 0.0),
            Case::FloorThenQuasiStatic { xi_q } => (floor(xi.min(xi_q)), 0.0),
            Case::ThreeRegimes { xi1, xi2 } => (
                floor(xi.min(xi1)),
                i_m * (xi.min(xi2) - xi1).max(0.0) / (2.0 * (1.0 + 2.0 * i_m).sqrt()),
            ),
        }
    }
}

/// The mean viscous friction of a cell (as [`mean_friction`] on the closed form) and
/// its derivatives with respect to the logarithms of the cell's constants:
/// `[∂μ/∂ln I_m, ∂μ/∂ln χ_0, ∂μ/∂ln x_ref, ∂μ/∂ln μ_∞]`.
///
/// With s = x/x_ref, ξ = √s, D = s_b − s_a and M = 2 (J(ξ_b) − J(ξ_a))/D (so μ = μ_∞ M):
/// ∂J/∂ln x_ref = −(ξ/2) ξ/χ(ξ) and ∂D/∂ln x_ref = −D, hence
/// ∂μ/∂ln x_ref = μ_∞ (M − (s_b/χ_b − s_a/χ_a)/D); the I_m and χ_0 terms are
/// 2 μ_∞ ΔJ'/D with [`ClosedForm::dj_dln`].
pub fn mean_friction_gradient(
    c: &FilmConstants,
    cf: &ClosedForm,
    x_a: f64,
    x_b: f64,
) -> (f64, [f64; 4]) {
    let sa = x_a / c.x_ref;
    let sb = x_b / c.x_ref;
    let (xa, xb) = (sa.sqrt(), sb.sqrt());
    let (dj, chi_a, chi_b) = cf.j_between_and_chi(xa, xb);
    // (the expression of `mean_friction`, so μ is the same to the last bit)
    let mu = c.mu_inf * 2.0 * dj / (sb - sa);
    let d = sb - sa;
    let m = mu / c.mu_inf;
    let (ca_chi0, ca_im) = cf.dj_dln(xa, c.i_m);
    let (cb_chi0, cb_im) = cf.dj_dln(xb, c.i_m);
    let s_over_chi = |s: f64, chi: f64| if s == 0.0 { 0.0 } else { s / chi };
    let k = 2.0 * c.mu_inf / d;
    (
        mu,
        [
            k * (cb_im - ca_im),
            k * (cb_chi0 - ca_chi0),
            c.mu_inf * (m - (s_over_chi(sb, chi_b) - s_over_chi(sa, chi_a)) / d),
            mu,
        ],
    )
}

impl FilmContext {
    /// ∂(ln I_m, ln χ_0, ln x_ref, ln μ_∞)/∂(ln f, ln ∇z, ln l, ln E*) of a cell at
    /// pressure `p` with constants `c` = [`at`](Self::at)(p) (Eqs. 6–9, 11–13, 17), as
    /// rows of the four constants.
    ///
    /// With a = 3.325 P/(E* ∇z), κ = 1 − e^(−a) and ε = ∂ln κ/∂ln a = a e^(−a)/κ, and
    /// ⟨D⟩ ∝ l/∇z: ln I_m = ½ ln κ, ln x_ref = ln⟨D⟩ − ¾ ln κ,
    /// ln μ_∞ = ⅞ ln κ − ½ ln⟨D⟩, ln χ_0 = ln f − ½ ln⟨D⟩ − ⅛ ln κ (+ constants).
    pub fn log_jacobian(&self, c: &FilmConstants, p: f64) -> [[f64; 4]; 4] {
        let a = 3.325 * p / (self.e_star * self.gradz);
        let kappa = c.kappa;
        log_jacobian_of(a * (1.0 - kappa) / kappa)
    }
}

/// [`FilmContext::log_jacobian`] from ε = ∂ln κ/∂ln a.
fn log_jacobian_of(eps: f64) -> [[f64; 4]; 4] {
    // d ln κ and d ln⟨D⟩ along (ln f, ln ∇z, ln l, ln E*)
    let dk = [0.0, -eps, 0.0, -eps];
    let dd = [0.0, -1.0, 1.0, 0.0];
    let df = [1.0, 0.0, 0.0, 0.0];
    let mut out = [[0.0; 4]; 4];
    for j in 0..4 {
        out[0][j] = 0.5 * dk[j];
        out[1][j] = df[j] - 0.5 * dd[j] - 0.125 * dk[j];
        out[2][j] = dd[j] - 0.75 * dk[j];
        out[3][j] = 0.875 * dk[j] - 0.5 * dd[j];
    }
    out
}

/// The mean of μ(x) = μ_∞/χ(ξ(x)) over a cell's extent [x_a, x_b] along rolling:
/// μ_∞ · 2 x_ref (J(ξ_b) − J(ξ_a)) /(x_b − x_a) = μ_∞ · 2 (J(ξ_b) − J(ξ_a))/(ξ_b² − ξ_a²)
/// (docs/model.md §5; Eq. 14 is the case x_a = 0).
pub fn mean_friction<P: FilmProfile>(c: &FilmConstants, profile: &P, x_a: f64, x_b: f64) -> f64 {
    let xa = x_a / c.x_ref;
    let xb = x_b / c.x_ref;
    c.mu_inf * 2.0 * profile.j_between(xa.sqrt(), xb.sqrt()) / (xb - xa)
}

// The hot path: the same closed form, arranged so that one wet cell costs one
// exponential, one logarithm, one arctangent, six square roots and a few divisions.

/// Sub-intervals per octave of ξ in the regime-3 start table (2^QS_BITS).
const QS_BITS: u32 = 4;
const QS_PER_OCTAVE: usize = 1 << QS_BITS;
/// The table covers ξ ∈ [2^QS_E_MIN, 2^QS_E_MAX); outside it [`chi_quasi_static`]'s
/// series start is as close.
const QS_E_MIN: i32 = -10;
const QS_E_MAX: i32 = 20;

/// Per sub-interval [ξ₀, ξ₀ + h) of the table, the cubic in w = (ξ − ξ₀)/h ∈ [0, 1)
/// through χ(ξ) at the four Chebyshev nodes of the interval: within 1e-7 of χ, so
/// one Halley step reaches rounding. Built once, from [`chi_quasi_static`].
fn qs_table() -> &'static [[f64; 4]] {
    static TABLE: std::sync::OnceLock<Vec<[f64; 4]>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let nodes: [f64; 4] = std::array::from_fn(|i| {
            0.5 * (1.0 - ((2 * i + 1) as f64 * std::f64::consts::PI / 8.0).cos())
        });
        let mut table = Vec::with_capacity((QS_E_MAX - QS_E_MIN) as usize * QS_PER_OCTAVE);
        for e in QS_E_MIN..QS_E_MAX {
            let octave = 2f64.powi(e);
            let h = octave / QS_PER_OCTAVE as f64;
            for j in 0..QS_PER_OCTAVE {
                let x0 = octave + j as f64 * h;
                let values = nodes.map(|w| chi_quasi_static(x0 + h * w));
                table.push(cubic_through(&nodes, &values));
            }
        }
        table
    })
}

/// Monomial coefficients (constant first) of the cubic through (x_i, y_i), by
/// Newton's divided differences.
fn cubic_through(x: &[f64; 4], y: &[f64; 4]) -> [f64; 4] {
    let mut d = *y;
    for k in 1..4 {
        for i in (k..4).rev() {
            d[i] = (d[i] - d[i - 1]) / (x[i] - x[i - k]);
        }
    }
    // p = d₃; p ← p (w − x_k) + d_k for k = 2, 1, 0
    let mut c = [d[3], 0.0, 0.0, 0.0];
    for k in (0..3).rev() {
        let mut next = [0.0; 4];
        for i in 0..3 {
            next[i + 1] += c[i];
            next[i] -= x[k] * c[i];
        }
        next[0] += d[k];
        c = next;
    }
    c
}

/// [`chi_quasi_static`] from a tabulated start: the octave and the top four
/// mantissa bits of ξ pick a cubic (no division), one Halley step then reaches
/// rounding (the same iteration and stopping rule, so the same root to an ulp or two).
#[inline]
pub fn chi_quasi_static_fast(xi: f64) -> f64 {
    if xi <= 0.0 {
        return 0.0;
    }
    halley_quasi_static(xi, quasi_static_start(xi))
}

impl ClosedForm {
    /// χ(ξ) with the tabulated regime-3 inversion.
    fn chi_fast(&self, xi: f64) -> f64 {
        match self.regime(xi) {
            Regime::Floor => self.chi0,
            Regime::Linear => self.u_plus * xi,
            Regime::QuasiStatic => chi_quasi_static_fast(xi),
        }
    }

    /// J(ξ) given χ(ξ): regime 3 as J_start + (G(χ) − G(χ_start)) by [`g_difference`].
    fn j_with_chi(&self, xi: f64, chi: f64) -> f64 {
        if self.regime(xi) == Regime::QuasiStatic {
            self.j3_start + g_difference(self.chi3_start, chi)
        } else {
            self.j(xi)
        }
    }

    /// [`ClosedForm::j_between_and_chi`] with the tabulated inversion (the same
    /// integral to rounding).
    pub fn j_between_and_chi_fast(&self, xi_a: f64, xi_b: f64) -> (f64, f64, f64) {
        let (ca, cb) = (self.chi_fast(xi_a), self.chi_fast(xi_b));
        if self.regime(xi_a) == Regime::QuasiStatic {
            (g_difference(ca, cb), ca, cb)
        } else {
            (
                self.j_with_chi(xi_b, cb) - self.j_with_chi(xi_a, ca),
                ca,
                cb,
            )
        }
    }
}

/// What the film kernel needs of a wet cell that no fitted input moves: its
/// pressure's powers and its extent along rolling (cached with the temperature stage).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WetSite {
    /// P, Pa
    pub p: f64,
    /// √P
    pub p_sqrt: f64,
    /// P^(1/4)
    pub p_quarter: f64,
    /// P^(−5/4)/(x_b − x_a), Pa^(−5/4)/m
    pub p_m5_4_per_width: f64,
    /// The cell's extent [x_a, x_b] from its column's leading edge, m
    pub x_a: f64,
    pub x_b: f64,
}

impl WetSite {
    pub fn new(p: f64, x_a: f64, x_b: f64) -> WetSite {
        let p_sqrt = p.sqrt();
        let p_quarter = p_sqrt.sqrt();
        WetSite {
            p,
            p_sqrt,
            p_quarter,
            p_m5_4_per_width: 1.0 / (p * p_quarter * (x_b - x_a)),
            x_a,
            x_b,
        }
    }

    /// The sites of cells given as (P, steps from the column's leading edge) on rows
    /// `dx` apart: x_a = steps Δx, x_b = x_a + Δx. (Two passes: the gather, then the
    /// roots and divisions over a contiguous array, where they vectorise.)
    pub fn of_cells(cells: impl Iterator<Item = (f64, usize)>, dx: f64) -> Vec<WetSite> {
        let mut sites: Vec<WetSite> = cells
            .map(|(p, steps)| {
                let x_a = steps as f64 * dx;
                WetSite {
                    p,
                    p_sqrt: 0.0,
                    p_quarter: 0.0,
                    p_m5_4_per_width: 0.0,
                    x_a,
                    x_b: x_a + dx,
                }
            })
            .collect();
        for s in &mut sites {
            *s = WetSite::new(s.p, s.x_a, s.x_b);
        }
        sites
    }
}

/// The closed-form film and viscous friction of wet cells, for one evaluation's
/// inputs: [`FilmContext::at`], [`ClosedForm`] and [`mean_friction`] (and
/// [`mean_friction_gradient`]) with the powers of κ and P written out.
///
/// With κ_x = κ^(1/2), Eqs. 7–9, 11 and 17 are monomials in κ and P:
/// I_m = c_I κ^(1/2), 1/x_ref = (c_I/c_x) κ^(3/4) P^(1/2),
/// 1/h_∞ = h⁻¹ P^(1/4) κ^(−1/8), χ_0 = f h_QLL/h_∞, and the cell's mean
/// μ_∞ · 2ΔJ/(s_b − s_a) = 2ΔJ · (η v c_x /(c_I h)) κ^(1/8) P^(−5/4)/(x_b − x_a)
/// (h⁴ = 3η²⟨D⟩²v²/(8ρ_i L), c_I = πηLv²/(λCΔT_m²), c_x = (3ρ_i L⟨D⟩²/8)^(1/2)).
/// When both ends of a cell are in regime 3 (the usual wet cell) ΔJ = G(χ_b) − G(χ_a)
/// needs neither χ_0 nor the break points, only the test that ξ_a is past them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmKernel {
    /// 3.325/(E* ∇z): a = this · P (Eq. 12)
    a_coef: f64,
    /// c_I: I_m = c_I κ_x (Eq. 9)
    i_m_coef: f64,
    /// √(2 c_I): ξ₂² = √(2 I_m) r/4 = this · κ^(1/4) r/4
    sqrt_2_i_m_coef: f64,
    /// c_I/c_x: 1/x_ref = this · κ^(3/4) √P (Eq. 8)
    inv_x_ref_coef: f64,
    /// f h_QLL/h: χ_0 = this · P^(1/4)/κ^(1/8) (Eq. 17)
    chi0_coef: f64,
    /// its fourth power: χ_0⁴ = this · P/κ^(1/2)
    chi0_4_coef: f64,
    /// η v c_x /(c_I h): μ_∞/(s_b − s_a) = this · κ^(1/8) P^(−5/4)/(x_b − x_a)
    mu_coef: f64,
    /// h: h_∞ = this · κ^(1/8)/P^(1/4) (Eq. 7)
    h_coef: f64,
}

/// One wet cell through [`FilmKernel`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KernelCell {
    /// Mean viscous friction over the cell, –
    pub mu: f64,
    /// The closed form's regime at the cell centre
    pub regime: Regime,
    /// I_m (Eq. 9)
    pub i_m: f64,
}

/// What [`FilmKernel::cells`] reports besides each cell's μ.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KernelSummary {
    /// Cells by the closed form's regime at their centre: [1, 2, 3]
    pub regime_counts: [usize; 3],
    /// Largest I_m over the cells (None without cells)
    pub max_i_m: Option<f64>,
}

/// Cells per pass of the kernel (its scratch lives on the stack).
pub const KERNEL_CHUNK: usize = 64;
const CHUNK: usize = KERNEL_CHUNK;

/// Largest x = (χ_b − χ_a)/(1 − χ_a χ_b) for which atanh x + atan y (y ≤ x) is summed
/// as its series: nine terms, the first omitted below x¹⁸/19 < 1e-17 relative.
const SERIES_MAX: f64 = 0.125;

/// atanh x + atan y for 0 ≤ y ≤ x ≤ [`SERIES_MAX`]: Σ_k x^(2k+1)/(2k+1) + Σ_k (−1)^k y^(2k+1)/(2k+1).
#[inline]
fn atanh_plus_atan(x: f64, y: f64) -> f64 {
    const C: [f64; 9] = [
        1.0,
        1.0 / 3.0,
        1.0 / 5.0,
        1.0 / 7.0,
        1.0 / 9.0,
        1.0 / 11.0,
        1.0 / 13.0,
        1.0 / 15.0,
        1.0 / 17.0,
    ];
    let (t, u) = (x * x, -(y * y));
    let (mut p, mut q) = (C[8], C[8]);
    for c in C[..8].iter().rev() {
        p = p * t + c;
        q = q * u + c;
    }
    x * p + y * q
}

/// The powers of κ and P one cell needs (Eqs. 7–9, 11–13, 17, 19, 22).
#[derive(Debug, Clone, Copy)]
struct Powers {
    /// κ^(1/8)
    q8: f64,
    i_m: f64,
    /// 1/x_ref, s = x/x_ref at both ends
    inv_x_ref: f64,
    s_a: f64,
    s_b: f64,
    /// μ_∞/(s_b − s_a)
    w: f64,
    /// Both ends past ξ₂ in the three-regime case: ΔJ = G(χ_b) − G(χ_a)
    quasi_static: bool,
}

impl FilmKernel {
    pub fn new(ctx: &FilmContext) -> FilmKernel {
        let h = ctx.h4_coef.sqrt().sqrt();
        let chi0_coef = ctx.f_h_qll / h;
        FilmKernel {
            a_coef: 3.325 / (ctx.e_star * ctx.gradz),
            i_m_coef: ctx.i_m_coef,
            sqrt_2_i_m_coef: (2.0 * ctx.i_m_coef).sqrt(),
            inv_x_ref_coef: ctx.i_m_coef / ctx.x_ref_coef,
            chi0_coef,
            chi0_4_coef: chi0_coef * chi0_coef * chi0_coef * chi0_coef,
            mu_coef: ctx.eta_v * ctx.x_ref_coef / (ctx.i_m_coef * h),
            h_coef: h,
        }
    }

    /// κ = 1 − exp(−3.325 P/(E* ∇z)) (Eq. 12).
    #[inline]
    fn kappa(&self, site: &WetSite) -> f64 {
        -(-self.a_coef * site.p).exp_m1()
    }

    #[inline]
    fn powers(&self, site: &WetSite, kappa: f64) -> Powers {
        // κ_x = √κ (Eq. 13)
        let q2 = kappa.sqrt();
        let q4 = q2.sqrt();
        let q8 = q4.sqrt();
        // Eq. 9
        let i_m = self.i_m_coef * q2;
        // Eq. 8
        let inv_x_ref = self.inv_x_ref_coef * q2 * q4 * site.p_sqrt;
        let s_a = site.x_a * inv_x_ref;
        // Eqs. 19, 22: r = √(1 + 2I_m) + 1, χ₂⁴ = 2I_m/r²; three regimes when
        // χ_0⁴ < χ₂⁴, i.e. χ_0⁴ r² κ_x < 2 I_m κ_x = 2 c_I κ; ξ_a > ξ₂ as s_a > ξ₂².
        let r = (1.0 + 2.0 * i_m).sqrt() + 1.0;
        let three = self.chi0_4_coef * site.p * r * r < 2.0 * self.i_m_coef * kappa;
        Powers {
            q8,
            i_m,
            inv_x_ref,
            s_a,
            s_b: site.x_b * inv_x_ref,
            // Eqs. 7, 11, 14
            w: self.mu_coef * q8 * site.p_m5_4_per_width,
            quasi_static: three & (s_a > 0.25 * self.sqrt_2_i_m_coef * q4 * r),
        }
    }

    /// The case and break points of a cell not wholly in regime 3 (Eq. 17: χ_0).
    fn closed_form(&self, site: &WetSite, pw: &Powers) -> ClosedForm {
        ClosedForm::new(pw.i_m, self.chi0_coef * site.p_quarter / pw.q8)
    }

    /// Each site's mean viscous friction into `mu` (as [`mean_friction`] on
    /// [`ClosedForm`] at [`FilmContext::at`]), with the regime counts and largest I_m.
    pub fn cells(&self, sites: &[WetSite], mu: &mut [f64]) -> KernelSummary {
        self.run::<false>(sites, mu, &mut [0.0; 4])
    }

    /// [`cells`](Self::cells), adding Σ ∂μ/∂(ln f, ln ∇z, ln l, ln E*) over the sites
    /// to `grad` ([`mean_friction_gradient`] through [`FilmContext::log_jacobian`]).
    pub fn cells_gradient(
        &self,
        sites: &[WetSite],
        mu: &mut [f64],
        grad: &mut [f64; 4],
    ) -> KernelSummary {
        self.run::<true>(sites, mu, grad)
    }

    /// One cell.
    pub fn cell(&self, site: &WetSite) -> KernelCell {
        let mut mu = [0.0];
        let s = self.cells(std::slice::from_ref(site), &mut mu);
        Self::one(mu[0], &s)
    }

    /// One cell with its ∂μ/∂(ln f, ln ∇z, ln l, ln E*).
    pub fn cell_gradient(&self, site: &WetSite) -> (KernelCell, [f64; 4]) {
        let (mut mu, mut grad) = ([0.0], [0.0; 4]);
        let s = self.cells_gradient(std::slice::from_ref(site), &mut mu, &mut grad);
        (Self::one(mu[0], &s), grad)
    }

    fn one(mu: f64, s: &KernelSummary) -> KernelCell {
        let regime = [Regime::Floor, Regime::Linear, Regime::QuasiStatic]
            [s.regime_counts.iter().position(|&c| c > 0).unwrap_or(2)];
        KernelCell {
            mu,
            regime,
            i_m: s.max_i_m.unwrap_or(f64::NAN),
        }
    }

    /// The film height at the cell centre, h_∞ χ(ξ_c), m (Eq. 7).
    pub fn height(&self, site: &WetSite) -> f64 {
        let pw = self.powers(site, self.kappa(site));
        let xi_c = (0.5 * (site.x_a + site.x_b) * pw.inv_x_ref).sqrt();
        let chi_c = if pw.quasi_static {
            chi_quasi_static_fast(xi_c)
        } else {
            self.closed_form(site, &pw).chi_fast(xi_c)
        };
        self.h_coef * pw.q8 / site.p_quarter * chi_c
    }

    fn run<const GRAD: bool>(
        &self,
        sites: &[WetSite],
        mu: &mut [f64],
        grad: &mut [f64; 4],
    ) -> KernelSummary {
        let mut summary = KernelSummary::default();
        // Σ ∂μ/∂ln(I_m, χ_0, x_ref, μ_∞) and the same weighted by ε = ∂ln κ/∂ln a:
        // the log Jacobian is J₀ + ε J₁, so the sums are chained once at the end.
        let mut sums = [[0.0; 4]; 2];
        for (s, m) in sites.chunks(CHUNK).zip(mu.chunks_mut(CHUNK)) {
            self.chunk::<GRAD>(s, m, &mut summary, &mut sums);
        }
        if GRAD {
            let j0 = log_jacobian_of(0.0);
            let j1 = log_jacobian_of(1.0);
            for (g, out) in grad.iter_mut().enumerate() {
                for i in 0..4 {
                    *out += sums[0][i] * j0[i][g] + sums[1][i] * (j1[i][g] - j0[i][g]);
                }
            }
        }
        summary
    }

    /// Up to [`CHUNK`] cells in passes over arrays: the exponentials; the powers and
    /// square roots; the tabulated starts of the regime-3 inversions; one Halley step
    /// for every end at once; G(χ_b) − G(χ_a) with one division; then the cells not
    /// wholly in regime 3 (and any end the step did not settle) one by one.
    fn chunk<const GRAD: bool>(
        &self,
        sites: &[WetSite],
        mu: &mut [f64],
        summary: &mut KernelSummary,
        sums: &mut [[f64; 4]; 2],
    ) {
        let n = sites.len().min(mu.len()).min(CHUNK);
        let (sites, mu) = (&sites[..n], &mut mu[..n]);
        let mut kappa = [0.0; CHUNK];
        for (k, site) in kappa.iter_mut().zip(sites) {
            *k = self.kappa(site);
        }
        let mut pw = [Powers {
            q8: 0.0,
            i_m: 0.0,
            inv_x_ref: 0.0,
            s_a: 0.0,
            s_b: 0.0,
            w: 0.0,
            quasi_static: false,
        }; CHUNK];
        // ξ at both ends, [ξ_a, ξ_b] per cell
        let mut xi = [[0.0; 2]; CHUNK];
        for ((p, x), (site, &k)) in pw
            .iter_mut()
            .zip(xi.iter_mut())
            .zip(sites.iter().zip(&kappa))
        {
            *p = self.powers(site, k);
            *x = [p.s_a.sqrt(), p.s_b.sqrt()];
        }
        // χ at both ends: the table's start, then one Halley step for all
        let mut chi = [[0.0; 2]; CHUNK];
        for (c, x) in chi.iter_mut().zip(&xi[..n]) {
            *c = [quasi_static_start(x[0]), quasi_static_start(x[1])];
        }
        let mut settled = true;
        for (c, x) in chi.iter_mut().zip(&xi[..n]) {
            for e in 0..2 {
                let step = halley_step(x[e], c[e]);
                c[e] -= step;
                settled &= step.abs() <= 1e-6 * c[e];
            }
        }
        if !settled {
            for (c, x) in chi.iter_mut().zip(&xi[..n]) {
                for e in 0..2 {
                    c[e] = halley_quasi_static(x[e], c[e]);
                }
            }
        }
        // G(χ_b) − G(χ_a) (Eq. 21 corrected, as [`g_difference`]) with one division:
        // the rational parts over a common denominator, atanh and atan differences
        // as atanh((b − a)/(1 − ab)) and atan((b − a)/(1 + ab)).
        let mut series = [true; CHUNK];
        for (((m, ok), c), p) in mu.iter_mut().zip(series.iter_mut()).zip(&chi).zip(&pw) {
            let [a, b] = *c;
            let (a4, b4) = (a * a * a * a, b * b * b * b);
            let (da, db) = (8.0 * (1.0 - a4) * (1.0 - a4), 8.0 * (1.0 - b4) * (1.0 - b4));
            let (na, nb) = (a * (5.0 - a4), b * (5.0 - b4));
            let d = b - a;
            let (minus, plus) = (1.0 - a * b, 1.0 + a * b);
            let inv = 1.0 / (da * db * minus * plus);
            let rational = (nb * da - na * db) * minus * plus * inv;
            let dd = d * da * db * inv;
            let (x, y) = (dd * plus, dd * minus);
            *ok = x <= SERIES_MAX;
            let dj = rational + 3.0 / 16.0 * atanh_plus_atan(x, y);
            *m = 2.0 * dj * p.w;
        }
        for i in 0..n {
            let p = &pw[i];
            let i_m = p.i_m;
            summary.max_i_m = Some(summary.max_i_m.map_or(i_m, |m: f64| m.max(i_m)));
            let (cf, mut dj) = if p.quasi_static {
                summary.regime_counts[2] += 1;
                if !series[i] {
                    let dj = g_difference(chi[i][0], chi[i][1]);
                    mu[i] = 2.0 * dj * p.w;
                }
                if !GRAD {
                    continue;
                }
                (None, (0.0, 0.0))
            } else {
                let cf = self.closed_form(&sites[i], p);
                let (dj, ca, cb) = cf.j_between_and_chi_fast(xi[i][0], xi[i][1]);
                chi[i] = [ca, cb];
                mu[i] = 2.0 * dj * p.w;
                let centre = (0.5 * (sites[i].x_a + sites[i].x_b) * p.inv_x_ref).sqrt();
                summary.regime_counts[cf.regime(centre) as usize - 1] += 1;
                (Some(cf), (0.0, 0.0))
            };
            if !GRAD {
                continue;
            }
            // mean_friction_gradient: [∂μ/∂ln I_m, ∂μ/∂ln χ_0] vanish with both
            // ends in regime 3, ∂μ/∂ln x_ref = μ − μ_∞(s_b/χ_b − s_a/χ_a)/(s_b − s_a)
            if let Some(cf) = &cf {
                let (a0, a1) = cf.dj_dln(xi[i][0], i_m);
                let (b0, b1) = cf.dj_dln(xi[i][1], i_m);
                dj = (2.0 * p.w * (b1 - a1), 2.0 * p.w * (b0 - a0));
            }
            let s_over_chi = |s: f64, chi: f64| if s == 0.0 { 0.0 } else { s / chi };
            let by_constant = [
                dj.0,
                dj.1,
                mu[i] - p.w * (s_over_chi(p.s_b, chi[i][1]) - s_over_chi(p.s_a, chi[i][0])),
                mu[i],
            ];
            let a = self.a_coef * sites[i].p;
            let eps = a * (1.0 - kappa[i]) / kappa[i];
            for (k, b) in by_constant.iter().enumerate() {
                sums[0][k] += b;
                sums[1][k] += eps * b;
            }
        }
    }
}

/// The start of regime 3's inversion at ξ: the table's cubic, or outside the table
/// the series of [`chi_quasi_static`] (0 for ξ ≤ 0).
#[inline]
fn quasi_static_start(xi: f64) -> f64 {
    let bits = xi.to_bits();
    let e = (bits >> 52) as i32 - 1023;
    if !(QS_E_MIN..QS_E_MAX).contains(&e) {
        return series_start(xi);
    }
    let j = (bits >> (52 - QS_BITS)) as usize & (QS_PER_OCTAVE - 1);
    let c = qs_table()[(e - QS_E_MIN) as usize * QS_PER_OCTAVE + j];
    // w = (ξ − ξ₀)/h exactly: the mantissa bits below the top four, as a fraction
    let low = bits & ((1u64 << (52 - QS_BITS)) - 1);
    let w = (f64::from_bits(low | 1f64.to_bits()) - 1.0) * QS_PER_OCTAVE as f64;
    c[0] + w * (c[1] + w * (c[2] + w * c[3]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn central_diff(fun: fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-5 * x.max(1e-3);
        (fun(x + h) - fun(x - h)) / (2.0 * h)
    }

    #[test]
    fn corrected_g_differentiates_to_the_integrand_and_printed_eq21_does_not() {
        // docs/model.md §5: only the corrected G has G' = (1 + 3χ⁴)/(1 − χ⁴)³.
        // Central differences with h = 1e-5 χ are accurate to ~1e-9 relative here.
        for k in 1..19 {
            let chi = k as f64 * 0.05;
            let want = regime3_integrand(chi);
            let got = central_diff(g, chi);
            assert!(
                (got - want).abs() <= 1e-7 * want,
                "χ = {chi}: G' = {got}, want {want}"
            );
            let printed = central_diff(g_printed, chi);
            // The printed sign error shifts G' by 2 d/dχ[χ(5−χ⁴)/(8(1−χ⁴)²)] ≥ 1.25.
            assert!(
                (printed - want).abs() > 1.0,
                "χ = {chi}: printed Eq. 21 gives {printed}, the integrand {want}"
            );
        }
    }

    #[test]
    fn g_difference_equals_the_difference_of_g() {
        // Same function, fewer transcendentals: agree to 1e-13 of the larger G.
        for &(a, b) in &[
            (0.0, 0.3),
            (0.2, 0.21),
            (0.5, 0.9),
            (0.9, 0.999),
            (0.7, 0.7),
        ] {
            let want = g(b) - g(a);
            let got = g_difference(a, b);
            assert!(
                (got - want).abs() <= 1e-13 * g(b).abs().max(1.0),
                "({a}, {b}): {got} vs {want}"
            );
        }
    }

    #[test]
    fn quasi_static_inverse() {
        for &xi in &[
            1e-6, 0.01, 0.3, 0.5, 0.51, 0.8, 1.0, 1.99, 2.0, 3.0, 50.0, 1e4,
        ] {
            let chi = chi_quasi_static(xi);
            // The root to rounding: φ(χ) = χ + ξχ⁴ − ξ changes sign within 8 ulps of χ
            // (φ' δ = (1 + 4ξχ³) 8εχ exceeds φ's own rounding, a few ξε). Mapping χ
            // back to ξ is ill-conditioned as χ → 1 (d ln ξ/d ln χ = 1 + 4χ⁴/(1 − χ⁴)).
            let phi = |c: f64| c + xi * (c * c * c * c - 1.0);
            let delta = 8.0 * f64::EPSILON * chi;
            assert!(
                phi(chi - delta) < 0.0 && phi(chi + delta) > 0.0,
                "ξ = {xi}: χ = {chi} is not the root"
            );
            let back = chi / (1.0 - chi.powi(4));
            let cond = 1.0 + 4.0 * chi.powi(4) / (1.0 - chi.powi(4));
            assert!(
                (back - xi).abs() <= 1e-15 * cond * xi,
                "ξ = {xi}: χ = {chi} gives {back}"
            );
            assert!(chi > 0.0 && chi < 1.0);
            assert!((chi_quasi_static_fast(xi) - chi).abs() <= 4.0 * f64::EPSILON * chi);
        }
    }

    #[test]
    fn closed_form_is_continuous_at_its_break_points() {
        // χ and J are continuous at ξ₁, ξ₂ and ξ_q (docs/model.md §5): compare the values
        // a hair either side, 1e-9 relative apart in ξ.
        for &(i_m, chi0) in &[
            (0.01, 0.01),
            (0.1, 0.2),
            (1.0, 0.3),
            (0.01, 0.5),
            (10.0, 0.9),
        ] {
            let cf = ClosedForm::new(i_m, chi0);
            let (b1, b2) = cf.breaks().unwrap();
            for b in [b1, b2] {
                let (lo, hi) = (b * (1.0 - 1e-9), b * (1.0 + 1e-9));
                assert!(
                    (cf.chi(lo) - cf.chi(hi)).abs() < 1e-7 * cf.chi(b),
                    "χ jumps at {b}"
                );
                assert!(
                    (cf.j(lo) - cf.j(hi)).abs() < 1e-7 * cf.j(b),
                    "J jumps at {b}"
                );
            }
        }
    }

    #[test]
    fn u_plus_and_chi2_stable_forms_match_eq19_and_eq22() {
        for &i_m in &[1e-3f64, 0.1, 1.0, 10.0] {
            let u19 = ((1.0 + 2.0 * i_m).sqrt() - 1.0) / i_m;
            assert!((u_plus(i_m) - u19).abs() < 1e-12);
            assert!((chi2(i_m) - (1.0 - u19).powf(0.25)).abs() < 1e-9);
        }
        // I_m → 0: u₊ → 1 − I_m/2 (series of Eq. 19), χ₂ → (I_m/2)^(1/4).
        let i_m = 1e-12;
        assert!((u_plus(i_m) - (1.0 - i_m / 2.0)).abs() < 1e-15);
        assert!((chi2(i_m) / (i_m / 2.0).powf(0.25) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn kappa_is_a_fraction_and_hqll_matches_eq18() {
        assert!((h_qll(1.0) - 34e-9).abs() < 1e-20);
        assert!((h_qll(10.0) - 13e-9).abs() < 1e-20);
        let k = kappa(2e5, 4.5e6, 0.35);
        assert!((k - (1.0 - (-3.325f64 * 2e5 / (4.5e6 * 0.35)).exp())).abs() < 1e-15);
    }
}
