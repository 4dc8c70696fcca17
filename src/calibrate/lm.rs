//! A bounded Levenberg–Marquardt solver whose steps are box-constrained quadratic
//! programs, written as an argmin [`Solver`].
//!
//! Each iteration minimises the damped Gauss–Newton model of the (loss-weighted)
//! cost inside the bounds,
//!
//! ```text
//! min_δ ½ δᵀ (JᵀJ + λ D) δ + (Jᵀr)ᵀ δ    s.t.  z_lo − z ≤ δ ≤ z_hi − z
//! ```
//!
//! with D the running maximum of diag(JᵀJ) (Moré's scaling), solved by clarabel's
//! interior-point method. The step is taken when the actual cost reduction is at
//! least 1e-4 of the predicted one (ftol and xtol count only when it is at least
//! 0.25, as in SciPy's `least_squares`), and λ follows Nielsen's update (Madsen, Nielsen
//! & Tingleff 2004, "Methods for non-linear least squares problems", §3.2).
//! Robust losses rescale r and J as in Triggs et al. (2000), the way SciPy's
//! `least_squares` does.
//!
//! The outcome is a value: [`LmStatus`] (converged, max_iterations, stalled,
//! failed with a reason), mapped to argmin's [`TerminationReason`].

use crate::io::experiment::Loss;
use argmin::core::{
    Error, IterState, Jacobian, Operator, Problem, Solver, State, TerminationReason,
    TerminationStatus, KV,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector};

/// The solver's state type: parameters and residuals as nalgebra vectors.
pub type LmState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

/// Tolerances (defaults in brackets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmSettings {
    /// Converged when an accepted step lowers the cost by less than ftol·cost [1e-8,
    /// SciPy's `least_squares` default]
    pub ftol: f64,
    /// … or moves z by less than xtol (‖z‖ + xtol) [1e-8]
    pub xtol: f64,
    /// … or the projected gradient's largest entry is below gtol [1e-8]
    pub gtol: f64,
    /// Initial damping relative to max diag(JᵀJ) [1e-3]
    pub lambda0: f64,
}

impl Default for LmSettings {
    fn default() -> Self {
        LmSettings {
            ftol: 1e-8,
            xtol: 1e-8,
            gtol: 1e-8,
            lambda0: 1e-3,
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum LmStatus {
    Running,
    Converged(String),
    MaxIterations,
    /// No step lowers the cost any more, though the tolerances are not met
    Stalled(String),
    Failed(String),
}

impl LmStatus {
    pub fn name(&self) -> &'static str {
        match self {
            LmStatus::Running => "running",
            LmStatus::Converged(_) => "converged",
            LmStatus::MaxIterations => "max_iterations",
            LmStatus::Stalled(_) => "stalled",
            LmStatus::Failed(_) => "failed",
        }
    }
    pub fn reason(&self) -> Option<&str> {
        match self {
            LmStatus::Converged(s) | LmStatus::Stalled(s) | LmStatus::Failed(s) => Some(s),
            _ => None,
        }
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

/// The bounded LM solver.
#[derive(Debug, Clone)]
pub struct BoundedLm {
    pub lower: DVector<f64>,
    pub upper: DVector<f64>,
    pub loss: Loss,
    pub settings: LmSettings,
    lambda: f64,
    nu: f64,
    scale: Option<DVector<f64>>,
    jac: Option<DMatrix<f64>>,
    pub status: LmStatus,
    pub rejected: u64,
}

impl BoundedLm {
    pub fn new(lower: DVector<f64>, upper: DVector<f64>, loss: Loss, settings: LmSettings) -> Self {
        BoundedLm {
            lower,
            upper,
            loss,
            settings,
            lambda: -1.0,
            nu: 2.0,
            scale: None,
            jac: None,
            status: LmStatus::Running,
            rejected: 0,
        }
    }

    /// Solves the box QP for the step, min ½δᵀHδ + gᵀδ with lower − z ≤ δ ≤ upper − z;
    /// Err names clarabel's status.
    pub fn qp_step(
        &self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        z: &DVector<f64>,
    ) -> Result<DVector<f64>, String> {
        let n = z.len();
        // P: upper triangle, column by column.
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        for j in 0..n {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(h[(i, j)]);
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        // δ ≤ hi − z and −δ ≤ z − lo, rows for finite bounds only.
        let mut rows: Vec<(usize, f64, f64)> = Vec::new();
        for k in 0..n {
            if self.upper[k].is_finite() {
                rows.push((k, 1.0, self.upper[k] - z[k]));
            }
            if self.lower[k].is_finite() {
                rows.push((k, -1.0, z[k] - self.lower[k]));
            }
        }
        let m = rows.len();
        let mut a_colptr = vec![0usize];
        let (mut a_row, mut a_val) = (Vec::new(), Vec::new());
        for k in 0..n {
            for (r, &(col, sign, _)) in rows.iter().enumerate() {
                if col == k {
                    a_row.push(r);
                    a_val.push(sign);
                }
            }
            a_colptr.push(a_row.len());
        }
        let a = CscMatrix::new(m, n, a_colptr, a_row, a_val);
        let b: Vec<f64> = rows.iter().map(|r| r.2).collect();
        let q: Vec<f64> = g.iter().copied().collect();
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .map_err(|e| format!("QP settings: {e:?}"))?;
        let cones = [NonnegativeConeT(m)];
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| format!("QP setup: {e:?}"))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let mut d = DVector::from_vec(solver.solution.x.clone());
                // Interior-point steps end a hair inside or outside the box: clamp.
                for k in 0..n {
                    d[k] = d[k].clamp(self.lower[k] - z[k], self.upper[k] - z[k]);
                }
                Ok(d)
            }
            s => Err(format!("the step QP ended with clarabel status {s:?}")),
        }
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
}

impl<O> Solver<O, LmState> for BoundedLm
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>>
        + Jacobian<Param = DVector<f64>, Jacobian = DMatrix<f64>>,
{
    fn name(&self) -> &str {
        "bounded Levenberg-Marquardt (clarabel QP steps)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let mut z = state.get_param().cloned().ok_or_else(|| {
            Error::msg("BoundedLm needs a start: configure the executor with .param(z0)")
        })?;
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
        let jac = match self.jac.take() {
            Some(j) => j,
            None => problem.jacobian(&z)?,
        };
        if jac.iter().any(|v| !v.is_finite()) {
            self.status = LmStatus::Failed("the Jacobian has non-finite entries".into());
            return Ok((state.param(z).residuals(r).cost(c), None));
        }
        let (rs, js) = self.weighted(&r, &jac);
        let g = js.transpose() * &rs;
        let h = js.transpose() * &js;
        let diag = DVector::from_iterator(z.len(), (0..z.len()).map(|k| h[(k, k)]));
        let scale = match self.scale.take() {
            Some(s) => s.zip_map(&diag, f64::max),
            None => diag.clone(),
        };
        let floor = 1e-12 * scale.max().max(1e-300);
        let scale = scale.map(|v| v.max(floor));
        if self.lambda < 0.0 {
            self.lambda = self.settings.lambda0 * scale.max();
        }
        // Projected gradient: how far a unit gradient step moves inside the box.
        let pg = (0..z.len())
            .map(|k| ((z[k] - g[k]).clamp(self.lower[k], self.upper[k]) - z[k]).abs())
            .fold(0.0, f64::max);
        if pg < self.settings.gtol {
            self.status = LmStatus::Converged(format!("projected gradient {pg:.3e} < gtol"));
            self.scale = Some(scale);
            return Ok((state.param(z).residuals(r).cost(c), None));
        }
        let mut damped = h.clone();
        for k in 0..z.len() {
            damped[(k, k)] += self.lambda * scale[k];
        }
        // Inputs no residual depends on (diag(JᵀJ) ~ 0) are held: a QP with no
        // curvature and no gradient in them would return the box's analytic centre.
        let dmax = diag.max();
        let active: Vec<usize> = (0..z.len()).filter(|&k| diag[k] > 1e-14 * dmax).collect();
        let sub = |m: &DMatrix<f64>| {
            DMatrix::from_fn(active.len(), active.len(), |a, b| m[(active[a], active[b])])
        };
        let subv =
            |v: &DVector<f64>| DVector::from_iterator(active.len(), active.iter().map(|&k| v[k]));
        let reduced = BoundedLm {
            lower: subv(&self.lower),
            upper: subv(&self.upper),
            ..self.clone()
        };
        let step = match reduced.qp_step(&sub(&damped), &subv(&g), &subv(&z)) {
            Ok(s) => {
                let mut full = DVector::zeros(z.len());
                for (a, &k) in active.iter().enumerate() {
                    full[k] = s[a];
                }
                full
            }
            Err(reason) => {
                self.status = LmStatus::Failed(reason);
                self.scale = Some(scale);
                return Ok((state.param(z).residuals(r).cost(c), None));
            }
        };
        let trial = (&z + &step).zip_zip_map(&self.lower, &self.upper, |v, lo, hi| v.clamp(lo, hi));
        let predicted = -(g.dot(&step) + 0.5 * step.dot(&(&h * &step)));
        // A model failure at the trial point (e.g. the film ODE) rejects the step.
        let (trial_r, trial_c) = match problem.apply(&trial) {
            Ok(tr) => {
                let tc = cost(self.loss, &tr);
                (Some(tr), tc)
            }
            Err(_) => (None, f64::INFINITY),
        };
        let actual = c - trial_c;
        let rho = if predicted > 0.0 {
            actual / predicted
        } else {
            -1.0
        };
        self.scale = Some(scale);
        if rho > 1e-4 && trial_c.is_finite() {
            let moved = step.norm();
            self.lambda *= (1.0_f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
            self.nu = 2.0;
            if rho > 0.25 && actual <= self.settings.ftol * c {
                self.status = LmStatus::Converged(format!(
                    "relative cost reduction {:.3e} < ftol",
                    actual / c
                ));
            } else if rho > 0.25 && moved <= self.settings.xtol * (z.norm() + self.settings.xtol) {
                self.status = LmStatus::Converged(format!("step {moved:.3e} below xtol"));
            }
            let tr = trial_r.expect("a finite cost has residuals");
            Ok((state.param(trial).residuals(tr).cost(trial_c), None))
        } else {
            self.rejected += 1;
            self.lambda *= self.nu;
            self.nu *= 2.0;
            self.jac = Some(jac);
            if self.lambda > 1e16 * self.scale.as_ref().map_or(1.0, |s| s.max()) {
                self.status =
                    LmStatus::Stalled("no step lowers the cost (damping exhausted)".into());
            }
            Ok((state.param(z).residuals(r).cost(c), None))
        }
    }

    fn terminate(&mut self, _state: &LmState) -> TerminationStatus {
        match &self.status {
            LmStatus::Running => TerminationStatus::NotTerminated,
            LmStatus::Converged(_) => {
                TerminationStatus::Terminated(TerminationReason::SolverConverged)
            }
            s => TerminationStatus::Terminated(TerminationReason::SolverExit(s.name().to_string())),
        }
    }
}
