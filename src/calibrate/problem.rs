//! Tests and free inputs → weighted residuals and their Jacobian.
//!
//! [`Residuals`] is the small capability the solvers need; [`TireProblem`] is the
//! model's: one tire's tests with their contact patches, operations and rubber, the
//! fixed inputs, and the free ones with their transforms. The temperature stage is
//! computed once per test at construction when no free input enters it (μ_s, β and
//! the rubber's thermal properties fixed), so an evaluation is the film and friction
//! stage alone.

use crate::model::contact::ContactPatch;
use crate::model::friction::FilmSolver;
use crate::model::inputs::{ModelParams, Operation, Param, Stage};
use crate::model::materials::Rubber;
use crate::model::pipeline::{friction_stage, Outcome, ThermalStage};
use crate::model::ModelError;
use nalgebra::DMatrix;
use std::borrow::Cow;

/// A least-squares residual function of p internal parameters.
pub trait Residuals: Sync {
    fn n_params(&self) -> usize;
    fn n_residuals(&self) -> usize;
    /// r(z) into `out` (length n_residuals).
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError>;
    /// ∂r/∂z at z, given r = r(z). Default: forward differences.
    fn jacobian(&self, z: &[f64], r: &[f64], jac: &mut DMatrix<f64>) -> Result<(), ModelError> {
        fd_jacobian(self, z, r, jac, 0..self.n_params())
    }
    /// r(z) into `r` and ∂r/∂z into `jac` together (a problem may share work).
    fn residuals_and_jacobian(
        &self,
        z: &[f64],
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        self.residuals(z, r)?;
        self.jacobian(z, r, jac)
    }
}

/// Forward-difference columns `cols` of ∂r/∂z: step h = 1e-7 (1 + |z_k|), which
/// balances truncation (∝ h) against rounding (∝ ε/h) for smooth residuals.
pub fn fd_jacobian<R: Residuals + ?Sized>(
    p: &R,
    z: &[f64],
    r: &[f64],
    jac: &mut DMatrix<f64>,
    cols: impl Iterator<Item = usize>,
) -> Result<(), ModelError> {
    let mut zz = z.to_vec();
    let mut rr = vec![0.0; r.len()];
    for k in cols {
        let h = 1e-7 * (1.0 + z[k].abs());
        zz[k] = z[k] + h;
        p.residuals(&zz, &mut rr)?;
        zz[k] = z[k];
        for i in 0..r.len() {
            jac[(i, k)] = (rr[i] - r[i]) / h;
        }
    }
    Ok(())
}

/// How an input maps to the solver's coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transform {
    /// z = ln θ (scale-type inputs)
    Log,
    /// z = θ
    Linear,
}

impl Transform {
    pub fn of(p: Param) -> Transform {
        if p.is_scale() {
            Transform::Log
        } else {
            Transform::Linear
        }
    }
    pub fn to_internal(self, theta: f64) -> f64 {
        match self {
            Transform::Log => theta.ln(),
            Transform::Linear => theta,
        }
    }
    pub fn to_param(self, z: f64) -> f64 {
        match self {
            Transform::Log => z.exp(),
            Transform::Linear => z,
        }
    }
}

/// A free input of a fit: which, its transform and internal bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeParam {
    pub param: Param,
    pub transform: Transform,
    /// Bounds in internal coordinates (may be infinite)
    pub lower: f64,
    pub upper: f64,
}

impl FreeParam {
    pub fn new(param: Param, min: f64, max: f64) -> FreeParam {
        let t = Transform::of(param);
        FreeParam {
            param,
            transform: t,
            lower: t.to_internal(min),
            upper: t.to_internal(max),
        }
    }
}

/// One prepared test.
#[derive(Debug, Clone)]
pub struct PreparedTest {
    pub id: String,
    pub mode: crate::io::campaign::Mode,
    /// Shared by every test on the same map
    pub patch: std::sync::Arc<ContactPatch>,
    pub op: Operation,
    /// Ice temperature as the campaign gives it, °C
    pub ice_temp_c: f64,
    /// Rubber at this test's tread temperature
    pub rubber: Rubber,
    /// F_z, N
    pub load: f64,
    /// |F_x| measured, N
    pub fx_abs: f64,
    pub fx_sigma: f64,
    /// Thermocouple (ΔT̄, σ_T), K
    pub dt_meas: Option<(f64, f64)>,
    /// The temperature stage, when no free input enters it
    pub thermal: Option<ThermalStage>,
}

/// One tire's fit problem.
#[derive(Debug, Clone)]
pub struct TireProblem {
    pub tests: Vec<PreparedTest>,
    /// Fixed inputs (the rubber field is replaced per test)
    pub base: ModelParams,
    /// Rubber inputs fixed by the experiment (override the spline)
    pub rubber_overrides: Vec<(Param, f64)>,
    pub free: Vec<FreeParam>,
    pub solver: FilmSolver,
    n_residuals: usize,
}

impl TireProblem {
    /// Builds the problem and caches each test's temperature stage if it is fixed.
    pub fn new(
        mut tests: Vec<PreparedTest>,
        base: ModelParams,
        rubber_overrides: Vec<(Param, f64)>,
        free: Vec<FreeParam>,
        solver: FilmSolver,
    ) -> Result<TireProblem, (String, ModelError)> {
        let thermal_fixed = free.iter().all(|f| f.param.stage() != Stage::Thermal);
        let n_residuals = tests.len() + tests.iter().filter(|t| t.dt_meas.is_some()).count();
        let mut tp = TireProblem {
            tests: Vec::new(),
            base,
            rubber_overrides,
            free,
            solver,
            n_residuals,
        };
        for t in &mut tests {
            t.thermal = None;
        }
        if thermal_fixed {
            for t in &mut tests {
                let p = tp.params_for(t, &tp.base);
                t.thermal =
                    Some(ThermalStage::new(&t.patch, &t.op, &p).map_err(|e| (t.id.clone(), e))?);
            }
        }
        tp.tests = tests;
        Ok(tp)
    }

    /// The inputs at internal point z (the rubber field is a placeholder).
    pub fn params_at(&self, z: &[f64]) -> ModelParams {
        let mut p = self.base;
        for (f, &zk) in self.free.iter().zip(z) {
            f.param.set(&mut p, f.transform.to_param(zk));
        }
        p
    }

    /// A test's full inputs: `p` with its rubber, the fixed overrides, then the free
    /// rubber inputs of `p` (which `params_at` set on the placeholder).
    fn params_for(&self, t: &PreparedTest, p: &ModelParams) -> ModelParams {
        let mut q = *p;
        q.rubber = t.rubber;
        for &(param, v) in &self.rubber_overrides {
            param.set(&mut q, v);
        }
        for f in &self.free {
            if matches!(
                f.param,
                Param::Nu
                    | Param::YoungsModulus
                    | Param::SpecificHeat
                    | Param::Density
                    | Param::Conductivity
            ) {
                f.param.set(&mut q, f.param.get(p));
            }
        }
        q
    }

    /// Every test's outcome at z.
    pub fn outcomes(&self, z: &[f64]) -> Result<Vec<Outcome>, (String, ModelError)> {
        let p = self.params_at(z);
        self.tests
            .iter()
            .map(|t| self.outcome(t, &p).map_err(|e| (t.id.clone(), e)))
            .collect()
    }

    fn outcome(&self, t: &PreparedTest, p: &ModelParams) -> Result<Outcome, ModelError> {
        let q = self.params_for(t, p);
        let thermal = match &t.thermal {
            Some(th) => Cow::Borrowed(th),
            None => Cow::Owned(ThermalStage::new(&t.patch, &t.op, &q)?),
        };
        friction_stage(&t.patch, &thermal, &q, &self.solver, None)
    }

    /// Residuals from outcomes (force residuals first, then thermocouples).
    pub fn residuals_from(&self, outcomes: &[Outcome], out: &mut [f64]) {
        let mut k = self.tests.len();
        for (i, (t, o)) in self.tests.iter().zip(outcomes).enumerate() {
            out[i] = (o.mu_total * t.load - t.fx_abs) / t.fx_sigma;
            if let Some((dt, s)) = t.dt_meas {
                out[k] = (o.dt_mean - dt) / s;
                k += 1;
            }
        }
    }
}

impl Residuals for TireProblem {
    fn n_params(&self) -> usize {
        self.free.len()
    }
    fn n_residuals(&self) -> usize {
        self.n_residuals
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        let outcomes = self.outcomes(z).map_err(|(_, e)| e)?;
        self.residuals_from(&outcomes, out);
        Ok(())
    }

    /// Analytic for d (z = ln d): μ_dry ∝ 1/d, so ∂μ_total/∂ln d = −(1 − A_r) μ_dry
    /// (Eqs. 26–27) and thermocouples do not depend on d; forward differences for the
    /// others.
    fn jacobian(&self, z: &[f64], r: &[f64], jac: &mut DMatrix<f64>) -> Result<(), ModelError> {
        let mut r2 = vec![0.0; r.len()];
        self.residuals_and_jacobian(z, &mut r2, jac)
    }

    /// One evaluation at z gives r and the analytic d column; the others by forward
    /// differences from that r.
    fn residuals_and_jacobian(
        &self,
        z: &[f64],
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        let outcomes = self.outcomes(z).map_err(|(_, e)| e)?;
        self.residuals_from(&outcomes, r);
        let d_col = self
            .free
            .iter()
            .position(|f| f.param == Param::D && f.transform == Transform::Log);
        fd_jacobian(
            self,
            z,
            r,
            jac,
            (0..self.free.len()).filter(|&k| Some(k) != d_col),
        )?;
        if let Some(k) = d_col {
            for i in 0..self.n_residuals {
                jac[(i, k)] = 0.0;
            }
            for (i, (t, o)) in self.tests.iter().zip(&outcomes).enumerate() {
                let dry = (1.0 - o.wet_fraction) * o.mu_dry.unwrap_or(0.0);
                jac[(i, k)] = -dry * t.load / t.fx_sigma;
            }
        }
        Ok(())
    }
}
