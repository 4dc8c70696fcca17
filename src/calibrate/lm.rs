//! A bounded Levenberg–Marquardt solver, written as an argmin [`Solver`] over any
//! problem with argmin's [`Operator`] (residuals r(x)) and [`Jacobian`] (∂r/∂x)
//! capabilities, and bounds lo ≤ x ≤ hi (each may be infinite).
//!
//! # The problem
//!
//! ```text
//! minimise  C(x) = ½ Σ ρ(r_i(x)²)    subject to   lo ≤ x ≤ hi
//! ```
//!
//! with ρ the loss: identity (least squares), soft-L1 or Huber. Robust losses
//! rescale r and J as in Triggs et al. (2000, "Bundle adjustment — a modern
//! synthesis", §4.3), the way SciPy's `least_squares` does; below, r and J are the
//! rescaled ones.
//!
//! # The algorithm
//!
//! A Levenberg–Marquardt method with an explicit trust region, as MINPACK's
//! `lmder` (Moré 1978, "The Levenberg–Marquardt algorithm: implementation and
//! theory"), in **scaled** variables u = D δ. D is diagonal: with
//! `x_scale = Jacobian` (default) the running maximum of the column norms ‖J_k‖
//! (MINPACK's `mode = 1`); with `x_scale = Fixed(s)`, D_k = 1/s_k (SciPy's
//! `x_scale`). In these variables the damping is a pure number and the trust radius
//! Δ a length in units of the parameters' own sizes: multiplying a parameter by a
//! constant changes neither the steps nor the tests below.
//!
//! Each iteration takes the step of the damped Gauss–Newton model
//!
//! ```text
//! u(λ) = argmin ½ ‖J D⁻¹ u + r‖² + ½ λ ‖u‖²
//! ```
//!
//! from an SVD of the scaled Jacobian J D⁻¹ (singular values below max(n, p)·ε of
//! the largest dropped): λ = 0, the Gauss–Newton step, when it is no longer than Δ,
//! else the λ whose step has length Δ (to 1 %). Where that step leaves the box
//! lo ≤ x ≤ hi, the step is instead the box-constrained QP
//!
//! ```text
//! min_u ½ uᵀ (D⁻¹JᵀJD⁻¹ + λ I) u + (D⁻¹Jᵀr)ᵀ u    s.t.  D(lo − x) ≤ u ≤ D(hi − x)
//! ```
//!
//! solved by a [`BoxQp`] (clarabel by default) on the scaled problem, inside the
//! cube of half-width max(Δ, ‖u(λ)‖) and divided by that width, with λ at
//! least 1e-8 of the largest scaled curvature; a QP that fails is retried with
//! λ × 100, [`QP_RETRIES`] times, before the run fails. The step is taken when the
//! actual cost reduction is at least 1e-4 of the predicted one; Δ starts at
//! `step_bound`·‖D x₀‖ (MINPACK's `factor`, 100) and follows MINPACK's rule: halved
//! (a tenth after a blow-up) when the ratio is ≤ ¼, doubled past the step when it
//! is ≥ ¾ or the step was Gauss–Newton. Only parameters whose Jacobian column is
//! exactly zero (no residual depends on them) are held where they are.
//!
//! # Convergence tests (defaults as SciPy's `least_squares`)
//!
//! - **gtol** (1e-8): the cosine of the angle between r and the range of the
//!   Jacobian's free columns, ‖P r‖ / ‖r‖, P the orthogonal projection (free: not
//!   held and not at a bound the gradient pushes against). It bounds MINPACK's
//!   column cosines |J_kᵀr| / (‖J_k‖ ‖r‖) from above and, unlike them, does not
//!   vanish on a plateau where columns nearly cancel. Also met when r = 0.
//! - **ftol** (1e-8): at a trial step, the cost changed by less than ftol·C *and*
//!   the undamped Gauss–Newton model promises less than ftol·C (MINPACK's test with
//!   the undamped model): a step kept short by the trust region while the model
//!   still promises progress cannot trigger it.
//! - **xtol** (1e-8): the undamped Gauss–Newton step (clipped to the box) is shorter
//!   than xtol (‖Dx‖ + xtol) in the scaled norm.
//!
//! Where a test fires while some parameter's column has fallen below [`VANISHED`]
//! of its largest (the model saturated: a plateau, not a minimum), the run is
//! `stalled`, not `converged`; so it is where a test fires away from first-order
//! optimality ([`OPTIMALITY_COSINE`]: neither a small cosine nor a vanishing
//! Gauss–Newton step). A non-finite quantity never passes a test, and each setting
//! has a domain in which its test can fail ([`LmSettings::validate`]: tolerances at
//! most [`MAX_TOLERANCE`], fixed scales in [`X_SCALE_RANGE`], the step bound in
//! [`STEP_BOUND_RANGE`]).
//!
//! # Outcomes
//!
//! A run's outcome is a value, [`LmStatus`]: `converged` with the test that fired,
//! `max_iterations`, `stalled` (no step lowers the cost though the trust region
//! collapsed, or a plateau: the tolerances were not met at a minimum, so this is
//! not success), or `failed` with the reason. argmin's [`TerminationReason`] is
//! `SolverExit("<status>: <reason>")` for every outcome, so the reason reaches
//! whoever reads argmin's state; [`BoundedLm::status`] is the typed value.
//!
//! # Example: a small curve fit
//!
//! ```
//! use argmin::core::{Error, Executor, Jacobian, Operator, State};
//! use atiim::calibrate::lm::{BoundedLm, LmSettings, LmState, LmStatus};
//! use atiim::parameters::Loss;
//! use nalgebra::{DMatrix, DVector};
//!
//! // y = a · exp(−b t), data made with a = 2, b = 0.5 (no noise).
//! struct Decay { t: Vec<f64>, y: Vec<f64> }
//! impl Operator for Decay {
//!     type Param = DVector<f64>;
//!     type Output = DVector<f64>;
//!     fn apply(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
//!         Ok(DVector::from_iterator(self.t.len(),
//!             self.t.iter().zip(&self.y).map(|(t, y)| x[0] * (-x[1] * t).exp() - y)))
//!     }
//! }
//! impl Jacobian for Decay {
//!     type Param = DVector<f64>;
//!     type Jacobian = DMatrix<f64>;
//!     fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
//!         Ok(DMatrix::from_fn(self.t.len(), 2, |i, k| {
//!             let e = (-x[1] * self.t[i]).exp();
//!             if k == 0 { e } else { -x[0] * self.t[i] * e }
//!         }))
//!     }
//! }
//! let t: Vec<f64> = (0..10).map(|i| i as f64).collect();
//! let y = t.iter().map(|t| 2.0 * (-0.5 * t).exp()).collect();
//! let solver = BoundedLm::new(
//!     DVector::from_vec(vec![0.0, 0.0]),              // lower bounds
//!     DVector::from_vec(vec![10.0, f64::INFINITY]),   // upper bounds
//!     Loss::Linear,
//!     LmSettings::default(),
//! ).unwrap();
//! let res = Executor::new(Decay { t, y }, solver)
//!     .configure(|s: LmState| s.param(DVector::from_vec(vec![1.0, 1.0])).max_iters(200))
//!     .run()
//!     .unwrap();
//! assert!(matches!(res.solver.status, LmStatus::Converged(_)));
//! let x = res.state().get_best_param().unwrap();
//! assert!((x[0] - 2.0).abs() < 1e-8 && (x[1] - 0.5).abs() < 1e-8);
//! ```

use super::qp::{BoxQp, ClarabelQp};
use crate::parameters::Loss;
use argmin::core::{
    Error, IterState, Jacobian, Operator, Problem, Solver, State, TerminationReason,
    TerminationStatus, KV,
};
use nalgebra::{DMatrix, DVector};

/// The solver's state type: parameters and residuals as nalgebra vectors.
pub type LmState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

/// Retries of a failed step QP, each with a hundred times the damping.
pub const QP_RETRIES: u32 = 6;
/// Least ratio of actual to predicted reduction for a step to be taken.
pub const ACCEPT_RATIO: f64 = 1e-4;
/// Least ratio for the ftol and xtol tests to count the step (SciPy's 0.25).
pub const TRUST_RATIO: f64 = 0.25;

/// How the parameters are scaled (D above).
#[derive(Debug, Clone, PartialEq)]
pub enum XScale {
    /// D_k = the running maximum of ‖J_k‖ (MINPACK's `mode = 1`, SciPy's `"jac"`)
    Jacobian,
    /// D_k = 1/s_k: s_k the parameter's characteristic size, in the solver's coordinates
    Fixed(Vec<f64>),
}

/// The solver's settings, with their defaults (SciPy's `least_squares` for the
/// tolerances). Checked by [`LmSettings::validate`], which [`BoundedLm::new`] calls.
#[derive(Debug, Clone, PartialEq)]
pub struct LmSettings {
    /// Relative cost-reduction tolerance [1e-8]
    pub ftol: f64,
    /// Relative step tolerance, scaled norm [1e-8]
    pub xtol: f64,
    /// Gradient-cosine tolerance [1e-8]
    pub gtol: f64,
    /// Iteration limit; each trial step counts [200]
    pub max_iterations: u64,
    /// The initial damping, as MINPACK's `factor`: the first trust radius is
    /// step_bound·‖Dx₀‖ in the scaled norm (step_bound itself when Dx₀ = 0) [100]
    pub step_bound: f64,
    /// Parameter scaling [`XScale::Jacobian`]
    pub x_scale: XScale,
}

impl Default for LmSettings {
    fn default() -> Self {
        LmSettings {
            ftol: 1e-8,
            xtol: 1e-8,
            gtol: 1e-8,
            max_iterations: 200,
            step_bound: 100.0,
            x_scale: XScale::Jacobian,
        }
    }
}

/// A setting out of its domain, named by its key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {value}: {message}")]
pub struct LmSettingsError {
    pub key: &'static str,
    pub value: String,
    pub message: &'static str,
}

/// Largest tolerance a convergence test accepts: with ftol = 1 a test "converges"
/// after one step wherever it is, so every tolerance stays at or below this.
pub const MAX_TOLERANCE: f64 = 1e-4;
/// The step bound's domain: the first trust radius from a thousandth to ten thousand
/// times ‖Dx₀‖ (MINPACK suggests 0.1 to 100).
pub const STEP_BOUND_RANGE: (f64, f64) = (1e-3, 1e4);
/// A fixed scale's domain, in the fitted coordinates (ln θ for scale-type inputs):
/// outside it the scaled step test passes trivially (1e20: D tiny) or overflows
/// (1e-200: D infinite).
pub const X_SCALE_RANGE: (f64, f64) = (1e-6, 1e6);
/// The first-order optimality a `converged` needs besides the test that fired: the
/// cosine of r with the range of the free columns of J at most this, *or* an undamped
/// Gauss–Newton step shorter than [`OPTIMALITY_STEP`] (1 + ‖z‖) in the fitted
/// coordinates. At an optimum the cosine is 0 (a test met with the default
/// tolerances leaves it near √ftol = 1e-4); a problem that fits its data exactly
/// keeps a cosine near 1 as r → 0, but its Gauss–Newton step vanishes. A test that
/// passed far from the optimum (a scale making the scaled step test trivial, a
/// tolerance near 1) has neither.
pub const OPTIMALITY_COSINE: f64 = 1e-2;
/// See [`OPTIMALITY_COSINE`].
pub const OPTIMALITY_STEP: f64 = 1e-3;

impl LmSettings {
    /// Each tolerance finite and in [0, [`MAX_TOLERANCE`]] (at least one > 0),
    /// max_iterations ≥ 1, the step bound in [`STEP_BOUND_RANGE`], fixed scales in
    /// [`X_SCALE_RANGE`]: domains in which each convergence test can fail.
    pub fn validate(&self) -> Result<(), LmSettingsError> {
        let err = |key, value: f64, message| {
            Err(LmSettingsError {
                key,
                value: format!("{value:?}"),
                message,
            })
        };
        for (key, v) in [
            ("ftol", self.ftol),
            ("xtol", self.xtol),
            ("gtol", self.gtol),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, v, "must be a finite number ≥ 0");
            }
            if v > MAX_TOLERANCE {
                return err(
                    key,
                    v,
                    "must be at most 1e-4: a larger tolerance lets the test pass far from the optimum",
                );
            }
        }
        if self.ftol == 0.0 && self.xtol == 0.0 && self.gtol == 0.0 {
            return err("ftol", 0.0, "ftol, xtol and gtol cannot all be 0");
        }
        if self.max_iterations == 0 {
            return err("max_iterations", 0.0, "must be at least 1");
        }
        if !(self.step_bound.is_finite() && self.step_bound > 0.0) {
            return err("step_bound", self.step_bound, "must be a finite number > 0");
        }
        if !(STEP_BOUND_RANGE.0..=STEP_BOUND_RANGE.1).contains(&self.step_bound) {
            return err(
                "step_bound",
                self.step_bound,
                "must be in [1e-3, 1e4] (the first trust radius over ‖Dx₀‖)",
            );
        }
        if let XScale::Fixed(s) = &self.x_scale {
            if let Some(&v) = s.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return err("x_scale", v, "each scale must be a finite number > 0");
            }
            if let Some(&v) = s
                .iter()
                .find(|v| !(X_SCALE_RANGE.0..=X_SCALE_RANGE.1).contains(*v))
            {
                return err(
                    "x_scale",
                    v,
                    "each scale must be in [1e-6, 1e6] (a size in the fitted coordinates, ln θ for scale-type inputs): beyond, the step test passes trivially or overflows",
                );
            }
        }
        Ok(())
    }

    /// The settings as (key, value) text, for reports.
    pub fn describe(&self) -> Vec<(&'static str, String)> {
        vec![
            ("ftol", format!("{:e}", self.ftol)),
            ("xtol", format!("{:e}", self.xtol)),
            ("gtol", format!("{:e}", self.gtol)),
            ("max_iterations", self.max_iterations.to_string()),
            ("step_bound", format!("{:e}", self.step_bound)),
            (
                "x_scale",
                match &self.x_scale {
                    XScale::Jacobian => "jac".to_string(),
                    XScale::Fixed(s) => format!("{s:?}"),
                },
            ),
        ]
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum LmStatus {
    Running,
    /// A convergence test fired (named, with its value)
    Converged(String),
    MaxIterations,
    /// No step lowers the cost any more, though the tolerances are not met
    Stalled(String),
    Failed(String),
    /// Stopped between iterations at the user's request ([`super::interrupt`])
    Interrupted,
}

impl LmStatus {
    pub fn name(&self) -> &'static str {
        match self {
            LmStatus::Running => "running",
            LmStatus::Converged(_) => "converged",
            LmStatus::MaxIterations => "max_iterations",
            LmStatus::Stalled(_) => "stalled",
            LmStatus::Failed(_) => "failed",
            LmStatus::Interrupted => "interrupted",
        }
    }
    pub fn reason(&self) -> Option<&str> {
        match self {
            LmStatus::Converged(s) | LmStatus::Stalled(s) | LmStatus::Failed(s) => Some(s),
            LmStatus::MaxIterations => Some("the iteration limit was reached"),
            LmStatus::Interrupted => Some("interrupted by the user between iterations"),
            LmStatus::Running => None,
        }
    }
    /// The name with its reason, as a message quotes it: "max_iterations: the
    /// iteration limit was reached".
    pub fn described(&self) -> String {
        match self.reason() {
            Some(r) => format!("{}: {r}", self.name()),
            None => self.name().to_string(),
        }
    }
    /// Only `converged` is success.
    pub fn is_success(&self) -> bool {
        matches!(self, LmStatus::Converged(_))
    }
}

/// ρ(s), ρ'(s), ρ''(s) of a loss at s = r².
fn loss_terms(loss: Loss, s: f64) -> (f64, f64, f64) {
    match loss {
        Loss::Linear => (s, 1.0, 0.0),
        Loss::SoftL1 => {
            let t = 1.0 + s;
            (2.0 * (t.sqrt() - 1.0), 1.0 / t.sqrt(), -0.5 * t.powf(-1.5))
        }
        Loss::Huber => {
            if s <= 1.0 {
                (s, 1.0, 0.0)
            } else {
                let q = s.sqrt();
                (2.0 * q - 1.0, 1.0 / q, -0.5 / (s * q))
            }
        }
    }
}

/// ½ Σ ρ(r_i²).
pub fn cost(loss: Loss, r: &DVector<f64>) -> f64 {
    0.5 * r.iter().map(|&x| loss_terms(loss, x * x).0).sum::<f64>()
}

/// The bounded LM solver; `Q` solves its step QPs.
#[derive(Debug, Clone)]
pub struct BoundedLm<Q: BoxQp = ClarabelQp> {
    pub lower: DVector<f64>,
    pub upper: DVector<f64>,
    pub loss: Loss,
    pub settings: LmSettings,
    qp: Q,
    /// Trust radius Δ in the scaled norm (None before the first iteration)
    radius: Option<f64>,
    /// The largest ‖J_k‖ seen (D under `x_scale = Jacobian`)
    col_max: Option<DVector<f64>>,
    /// J at the current point, kept when a step is rejected
    jac: Option<DMatrix<f64>>,
    pub status: LmStatus,
    /// Trial steps not taken
    pub rejected: u64,
    /// Step QPs that failed and were retried with more damping
    pub qp_retries: u64,
}

/// Bounds that do not fit the problem, or settings out of their domain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LmSetupError {
    #[error(transparent)]
    Settings(#[from] LmSettingsError),
    #[error("bounds: {0}")]
    Bounds(String),
}

impl BoundedLm<ClarabelQp> {
    /// The solver with clarabel for its step QPs.
    pub fn new(
        lower: DVector<f64>,
        upper: DVector<f64>,
        loss: Loss,
        settings: LmSettings,
    ) -> Result<Self, LmSetupError> {
        Self::with_qp(lower, upper, loss, settings, ClarabelQp)
    }
}

impl<Q: BoxQp> BoundedLm<Q> {
    /// The solver with another QP solver.
    pub fn with_qp(
        lower: DVector<f64>,
        upper: DVector<f64>,
        loss: Loss,
        settings: LmSettings,
        qp: Q,
    ) -> Result<Self, LmSetupError> {
        settings.validate()?;
        if lower.len() != upper.len() {
            return Err(LmSetupError::Bounds(format!(
                "{} lower and {} upper bounds",
                lower.len(),
                upper.len()
            )));
        }
        for k in 0..lower.len() {
            if lower[k].is_nan() || upper[k].is_nan() || lower[k] > upper[k] {
                return Err(LmSetupError::Bounds(format!(
                    "parameter {k}: lower {} above upper {} (or NaN)",
                    lower[k], upper[k]
                )));
            }
        }
        if let XScale::Fixed(s) = &settings.x_scale {
            if s.len() != lower.len() {
                return Err(LmSetupError::Bounds(format!(
                    "x_scale has {} entries for {} parameters",
                    s.len(),
                    lower.len()
                )));
            }
        }
        Ok(BoundedLm {
            lower,
            upper,
            loss,
            settings,
            qp,
            radius: None,
            col_max: None,
            jac: None,
            status: LmStatus::Running,
            rejected: 0,
            qp_retries: 0,
        })
    }

    /// r and J rescaled by the loss (identity for linear).
    fn weighted(&self, r: &DVector<f64>, j: &DMatrix<f64>) -> (DVector<f64>, DMatrix<f64>) {
        if self.loss == Loss::Linear {
            return (r.clone(), j.clone());
        }
        let mut rs = r.clone();
        let mut js = j.clone();
        for i in 0..r.len() {
            let s = r[i] * r[i];
            let (_, r1, r2) = loss_terms(self.loss, s);
            let jscale = (r1 + 2.0 * r2 * s).max(f64::EPSILON).sqrt();
            rs[i] = r[i] * r1 / jscale;
            js.row_mut(i).scale_mut(jscale);
        }
        (rs, js)
    }

    /// The box QP with damping λ (H + λI, g), retried with λ × 10 when it fails.
    fn box_step(
        &mut self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        lo: &DVector<f64>,
        hi: &DVector<f64>,
        lambda: f64,
    ) -> Result<DVector<f64>, String> {
        let mut lambda = lambda;
        let mut last = String::new();
        for attempt in 0..=QP_RETRIES {
            let mut m = h.clone();
            for k in 0..m.nrows() {
                m[(k, k)] += lambda;
            }
            match self.qp.solve(&m, g, lo, hi) {
                Ok(u) => return Ok(u),
                Err(e) => {
                    last = e.to_string();
                    if attempt < QP_RETRIES {
                        self.qp_retries += 1;
                        lambda *= 100.0;
                    }
                }
            }
        }
        Err(format!(
            "{last} (retried {QP_RETRIES} times, damping up to {lambda:.1e})"
        ))
    }
}

/// The scaled Jacobian's SVD, J_u = U S Vᵀ, with c = Uᵀr: the LM step for any
/// damping λ is u(λ) = −V diag(s/(s² + λ)) c, and the undamped Gauss–Newton model
/// predicts the reduction ½ Σ c_i² (singular values below max(n, p)·ε·s_max
/// dropped: the numerical rank).
struct ScaledModel {
    s: Vec<f64>,
    c: Vec<f64>,
    v: DMatrix<f64>,
}

impl ScaledModel {
    fn new(ju: &DMatrix<f64>, r: &DVector<f64>) -> ScaledModel {
        let (n, p) = ju.shape();
        if p == 0 || n == 0 {
            return ScaledModel {
                s: vec![],
                c: vec![],
                v: DMatrix::zeros(p, 0),
            };
        }
        let svd = ju.clone().svd(true, true);
        let (u, v_t) = (svd.u.expect("asked for U"), svd.v_t.expect("asked for V"));
        let smax = svd.singular_values.max();
        let tol = n.max(p) as f64 * f64::EPSILON * smax;
        let keep: Vec<usize> = (0..svd.singular_values.len())
            .filter(|&i| svd.singular_values[i] > tol && svd.singular_values[i] > 0.0)
            .collect();
        ScaledModel {
            s: keep.iter().map(|&i| svd.singular_values[i]).collect(),
            c: keep.iter().map(|&i| u.column(i).dot(r)).collect(),
            v: DMatrix::from_fn(p, keep.len(), |k, a| v_t[(keep[a], k)]),
        }
    }
    /// ½‖P r‖²: the most the undamped model can lower the cost
    fn gn_reduction(&self) -> f64 {
        0.5 * self.c.iter().map(|c| c * c).sum::<f64>()
    }
    fn step(&self, lambda: f64) -> DVector<f64> {
        let w = DVector::from_iterator(
            self.s.len(),
            self.s
                .iter()
                .zip(&self.c)
                .map(|(s, c)| -s * c / (s * s + lambda)),
        );
        &self.v * w
    }
    fn step_norm(&self, lambda: f64) -> f64 {
        self.s
            .iter()
            .zip(&self.c)
            .map(|(s, c)| (s * c / (s * s + lambda)).powi(2))
            .sum::<f64>()
            .sqrt()
    }
    /// The damping whose step has length Δ (within 1 %), 0 when the Gauss–Newton step
    /// is shorter: ‖u(λ)‖ falls monotonically in λ, so bisection in ln λ finds it.
    fn damping_for(&self, radius: f64) -> f64 {
        if self.step_norm(0.0) <= radius {
            return 0.0;
        }
        let sc: f64 = self
            .s
            .iter()
            .zip(&self.c)
            .map(|(s, c)| (s * c).powi(2))
            .sum::<f64>()
            .sqrt();
        // ‖u(λ)‖ ≤ ‖Sc‖/λ, so λ_hi = ‖Sc‖/Δ is long enough damping.
        let (mut lo, mut hi) = ((sc / radius).ln() - 80.0, (sc / radius).ln());
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let n = self.step_norm(mid.exp());
            if (n - radius).abs() <= 0.01 * radius {
                return mid.exp();
            }
            if n > radius {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi.exp()
    }
}

impl<O, Q> Solver<O, LmState> for BoundedLm<Q>
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>>
        + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
    Q: BoxQp,
{
    fn name(&self) -> &str {
        "bounded Levenberg-Marquardt (scaled trust region, box-QP steps)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let mut z = state.get_param().cloned().ok_or_else(|| {
            Error::msg("BoundedLm needs a start: configure the executor with .param(x0)")
        })?;
        if z.len() != self.lower.len() {
            return Err(Error::msg(format!(
                "BoundedLm: a start of {} parameters for {} bounds",
                z.len(),
                self.lower.len()
            )));
        }
        for k in 0..z.len() {
            z[k] = z[k].clamp(self.lower[k], self.upper[k]);
        }
        let r = problem.apply(&z)?;
        let c = cost(self.loss, &r);
        if !c.is_finite() {
            return Err(Error::msg("the residuals at the start are not finite"));
        }
        Ok((state.param(z).residuals(r).cost(c), None))
    }

    // One LM iteration is one sequence: Jacobian, scaling, the trust-region QP, the
    // gain ratio, the radius update and every convergence test on the same step;
    // split, its state would travel through a dozen arguments.
    #[allow(clippy::too_many_lines)]
    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let z = state
            .take_param()
            .ok_or_else(|| Error::msg("BoundedLm: no parameter"))?;
        let r = state
            .take_residuals()
            .ok_or_else(|| Error::msg("BoundedLm: no residuals"))?;
        let c = state.get_cost();
        let p = z.len();
        let fresh = self.jac.is_none();
        let jac = match self.jac.take() {
            Some(j) => j,
            None => problem.jacobian(&z)?,
        };
        if jac.shape() != (r.len(), p) {
            self.status = LmStatus::Failed(format!(
                "the Jacobian is {}×{} for {} residuals and {p} parameters",
                jac.nrows(),
                jac.ncols(),
                r.len()
            ));
            return Ok((state.param(z).residuals(r).cost(c), None));
        }
        if jac.iter().any(|v| !v.is_finite()) {
            self.status = LmStatus::Failed("the Jacobian has non-finite entries".into());
            return Ok((state.param(z).residuals(r).cost(c), None));
        }
        let (rs, js) = self.weighted(&r, &jac);
        let g = js.transpose() * &rs;
        let norms: Vec<f64> = (0..p).map(|k| js.column(k).norm()).collect();
        // Held: parameters no residual depends on (an exactly zero column).
        let moving: Vec<usize> = (0..p).filter(|&k| norms[k] > 0.0).collect();
        let col_max = DVector::from_iterator(
            p,
            (0..p).map(|k| self.col_max.as_ref().map_or(0.0, |m| m[k]).max(norms[k])),
        );
        self.col_max = Some(col_max.clone());
        let d = match &self.settings.x_scale {
            XScale::Jacobian => DVector::from_iterator(
                p,
                (0..p).map(|k| if col_max[k] > 0.0 { col_max[k] } else { 1.0 }),
            ),
            XScale::Fixed(s) => DVector::from_iterator(p, s.iter().map(|v| 1.0 / v)),
        };
        let zd = z.component_mul(&d).norm();
        let radius = *self.radius.get_or_insert(if zd > 0.0 {
            self.settings.step_bound * zd
        } else {
            self.settings.step_bound
        });

        // Free to move: not held, and not pressed against a bound by the gradient.
        let free: Vec<usize> = moving
            .iter()
            .copied()
            .filter(|&k| {
                !((z[k] <= self.lower[k] && g[k] > 0.0) || (z[k] >= self.upper[k] && g[k] < 0.0))
            })
            .collect();
        // Parameters whose influence has vanished (a column fallen to 1e-12 of its
        // largest): where the tests below fire with such a one, the run is on a
        // plateau, not at a minimum.
        let vanished: Vec<usize> = moving
            .iter()
            .copied()
            .filter(|&k| norms[k] <= VANISHED * col_max[k])
            .collect();
        let rnorm = rs.norm();
        if rnorm == 0.0 {
            self.status = LmStatus::Converged("the residuals are zero".into());
            return Ok((state.param(z).residuals(r).cost(c), None));
        }
        // The scaled model over the moving parameters (the step's) and over the free
        // ones (the convergence tests'): one SVD when no bound holds any (the usual case).
        let m = moving.len();
        let ju = DMatrix::from_fn(rs.len(), m, |i, a| js[(i, moving[a])] / d[moving[a]]);
        let model = ScaledModel::new(&ju, &rs);
        let free_model;
        let gn_free = if free == moving {
            &model
        } else {
            let ju_free =
                DMatrix::from_fn(rs.len(), free.len(), |i, a| js[(i, free[a])] / d[free[a]]);
            free_model = ScaledModel::new(&ju_free, &rs);
            &free_model
        };
        let gn_reduction = gn_free.gn_reduction();
        // gtol: the cosine of the angle between r and the range of J's free columns,
        // ‖P r‖ / ‖r‖. It bounds MINPACK's column cosines |J_kᵀr| / (‖J_k‖ ‖r‖) from
        // above and, unlike them, does not vanish where two columns nearly cancel.
        // (+ 0.0 turns the −0 of sqrt(−0), printed "-0.000e0", into 0; NaN stays NaN
        // and fails the test)
        let cosine = (2.0 * gn_reduction).sqrt() / rnorm + 0.0;
        if fresh && cosine <= self.settings.gtol {
            self.status = self.converged_or_plateau(
                format!(
                    "cosine of r with the range of J {cosine:.3e} ≤ gtol {:e}",
                    self.settings.gtol
                ),
                &vanished,
                cosine,
                0.0,
                0.0,
            );
            return Ok((state.param(z).residuals(r).cost(c), None));
        }

        // The step: the trust-region LM step in scaled variables over the moving
        // parameters (MINPACK's rule: λ = 0 when the Gauss–Newton step fits in Δ, else
        // the λ whose step has length Δ), projected onto the box by the QP when it
        // leaves it.
        let lambda = model.damping_for(radius);
        let mut u = model.step(lambda);
        let lo = DVector::from_iterator(m, moving.iter().map(|&k| (self.lower[k] - z[k]) * d[k]));
        let hi = DVector::from_iterator(m, moving.iter().map(|&k| (self.upper[k] - z[k]) * d[k]));
        if (0..m).any(|a| u[a] < lo[a] || u[a] > hi[a]) {
            let hu = ju.transpose() * &ju;
            let gu = ju.transpose() * &rs;
            // A hair of damping keeps the QP strictly convex where J is rank-deficient.
            let floor = 1e-8 * model.s.first().map_or(1.0, |s| s * s);
            // The QP inside the trust region's cube: bounds farther than the step
            // may go are clipped to ±R (R the longer of Δ and the step), and the
            // variables divided by R, so that clarabel sees bounds of order one
            // whatever the box (a box 1e10 wide in scaled units stalls it).
            let rr = radius.max(model.step_norm(lambda));
            let lo_v = lo.map(|v| v.max(-rr) / rr);
            let hi_v = hi.map(|v| v.min(rr) / rr);
            match self.box_step(&hu, &(&gu / rr), &lo_v, &hi_v, lambda.max(floor)) {
                Ok(v) => u = v * rr,
                Err(reason) => {
                    self.status = LmStatus::Failed(reason);
                    return Ok((state.param(z).residuals(r).cost(c), None));
                }
            }
        }
        // The trial point. A coordinate whose scaled step ends within a millionth of
        // the step's length from its bound lands on the bound exactly: the QP's
        // interior-point answer stops a hair inside, and a point a hair off its bound
        // would count as free and be pushed against the bound step after step.
        let mut trial = z.clone();
        let snap = 1e-6 * u.amax();
        for (a, &k) in moving.iter().enumerate() {
            trial[k] = if u[a] >= hi[a] - snap {
                self.upper[k]
            } else if u[a] <= lo[a] + snap {
                self.lower[k]
            } else {
                (z[k] + u[a] / d[k]).clamp(self.lower[k], self.upper[k])
            };
        }
        let step = &trial - &z;
        let unorm = step.component_mul(&d).norm();
        let predicted = -(g.dot(&step) + 0.5 * (&js * &step).norm_squared());
        // A model failure at the trial point (e.g. the film ODE) rejects the step.
        let (trial_r, trial_c) = match problem.apply(&trial) {
            Ok(tr) => {
                let tc = cost(self.loss, &tr);
                (Some(tr), tc)
            }
            Err(_) => (None, f64::INFINITY),
        };
        let actual = c - trial_c;
        let rho = if predicted > 0.0 && trial_c.is_finite() {
            actual / predicted
        } else {
            -1.0
        };
        // Δ follows MINPACK's lmder: shrink on a poor model, grow on a good one.
        if rho <= TRUST_RATIO {
            let mu = if !trial_c.is_finite() || trial_c > 100.0 * c {
                0.1
            } else {
                0.5
            };
            self.radius = Some(
                mu * if unorm > 0.0 {
                    radius.min(10.0 * unorm)
                } else {
                    radius
                },
            );
        } else if lambda == 0.0 || rho >= 0.75 {
            self.radius = Some(radius.max(2.0 * unorm));
        }
        // Convergence, on any trial (MINPACK's placement): ftol when the cost barely
        // changed *and* the undamped model promises no more than ftol either; xtol
        // when the undamped Gauss–Newton step itself is negligible. Neither can fire
        // on a step kept short by the trust region while the model still promises
        // progress.
        let mut gn = z.clone();
        let gn_u = gn_free.step(0.0);
        for (a, &k) in free.iter().enumerate() {
            gn[k] = (z[k] + gn_u[a] / d[k]).clamp(self.lower[k], self.upper[k]);
        }
        let gn_len = (&gn - &z).component_mul(&d).norm();
        // the same step in the fitted coordinates themselves (for the optimality check)
        let (gn_plain, z_plain) = ((&gn - &z).norm(), z.norm());
        let ftol = self.settings.ftol * c;
        if ftol.is_finite() && actual.abs() <= ftol && gn_reduction <= ftol && rho <= 2.0 {
            self.status = self.converged_or_plateau(
                format!(
                    "cost change {:.3e} (Gauss–Newton model: {:.3e}) relative ≤ ftol {:e}",
                    actual.abs() / c,
                    gn_reduction / c,
                    self.settings.ftol
                ),
                &vanished,
                cosine,
                gn_plain,
                z_plain,
            );
        } else if gn_len.is_finite()
            && zd.is_finite()
            && gn_len <= self.settings.xtol * (zd + self.settings.xtol)
        {
            // (a non-finite step or scale never passes: inf ≤ inf would)
            self.status = self.converged_or_plateau(
                format!(
                    "Gauss–Newton step {gn_len:.3e} ≤ xtol {:e} × (‖Dx‖ + xtol), scaled",
                    self.settings.xtol
                ),
                &vanished,
                cosine,
                gn_plain,
                z_plain,
            );
        }
        match trial_r {
            Some(tr) if rho > ACCEPT_RATIO => {
                Ok((state.param(trial).residuals(tr).cost(trial_c), None))
            }
            _ => {
                self.rejected += 1;
                self.jac = Some(jac);
                let r_now = self.radius.unwrap_or(radius);
                if self.status == LmStatus::Running && r_now <= f64::EPSILON * zd.max(1.0) {
                    self.status = LmStatus::Stalled(format!(
                        "no step lowers the cost (trust radius {r_now:.1e} in the scaled norm; cosine of r with the range of J {cosine:.3e} > gtol; Gauss–Newton model {:.3e} relative > ftol)",
                        gn_reduction / c
                    ));
                }
                Ok((state.param(z).residuals(r).cost(c), None))
            }
        }
    }

    fn terminate(&mut self, state: &LmState) -> TerminationStatus {
        if self.status == LmStatus::Running && state.get_iter() >= self.settings.max_iterations {
            self.status = LmStatus::MaxIterations;
        }
        if self.status == LmStatus::Running && super::interrupt::requested() {
            self.status = LmStatus::Interrupted;
        }
        match &self.status {
            LmStatus::Running => TerminationStatus::NotTerminated,
            s => TerminationStatus::Terminated(TerminationReason::SolverExit(format!(
                "{}: {}",
                s.name(),
                s.reason().unwrap_or("")
            ))),
        }
    }
}

/// Relative column norm below which a parameter's influence has vanished.
pub const VANISHED: f64 = 1e-12;

impl<Q: BoxQp> BoundedLm<Q> {
    /// `converged` with its reason, or `stalled` on a plateau where some parameters
    /// no longer move the residuals.
    fn converged_or_plateau(
        &self,
        reason: String,
        vanished: &[usize],
        cosine: f64,
        gn_step: f64,
        z_norm: f64,
    ) -> LmStatus {
        let small_cosine = cosine.is_finite() && cosine <= OPTIMALITY_COSINE;
        let small_step = gn_step.is_finite() && gn_step <= OPTIMALITY_STEP * (1.0 + z_norm);
        if !(small_cosine || small_step) {
            LmStatus::Stalled(format!(
                "{reason}, but not at an optimum: the cosine of r with the range of J is {cosine:.3e} (> {OPTIMALITY_COSINE:e}) and the Gauss–Newton step {gn_step:.3e} (> {OPTIMALITY_STEP:e} × (1 + ‖z‖)); the tolerances or x_scale let the test pass early"
            ))
        } else if vanished.is_empty() {
            LmStatus::Converged(reason)
        } else {
            LmStatus::Stalled(format!(
                "on a plateau, not at a minimum: the residuals no longer depend on parameter(s) {vanished:?} (their Jacobian columns fell below {VANISHED:e} of their largest); {reason}"
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_test_that_fired_is_converged_only_at_first_order_optimality() {
        // The rule of OPTIMALITY_COSINE: a small cosine (an optimum with residuals)
        // or a vanishing Gauss–Newton step (a problem fitting its data exactly, whose
        // cosine stays near 1) is converged; neither (a test passed far from the
        // optimum), or non-finite values, is stalled with the reason.
        let lm = BoundedLm::new(
            DVector::from_element(1, -1.0),
            DVector::from_element(1, 1.0),
            Loss::Linear,
            LmSettings::default(),
        )
        .unwrap();
        let status =
            |cos: f64, step: f64| lm.converged_or_plateau("test".into(), &[], cos, step, 1.0);
        assert!(status(1e-5, 10.0).is_success());
        assert!(status(0.9, 1e-9).is_success());
        let far = status(0.5, 0.3);
        assert!(
            matches!(&far, LmStatus::Stalled(r) if r.contains("not at an optimum")),
            "{far:?}"
        );
        assert!(!status(f64::NAN, f64::INFINITY).is_success());
    }
}
