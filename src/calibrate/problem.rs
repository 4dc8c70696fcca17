//! Tests and free inputs → weighted residuals and their Jacobian.
//!
//! [`Residuals`] is the small capability the solvers need; [`TireProblem`] is the
//! model's: one tire's tests with their contact patches, operations and rubber, the
//! fixed inputs, and the free ones with their transforms. The temperature stage is
//! computed once per test at construction when no free input enters it (μ_s, β and
//! the rubber's thermal properties fixed), so an evaluation is the film and friction
//! stage alone.
//!
//! A force residual compares what the model variant's observation predicts with
//! what the rig measured (docs/model.md §7, §10): μ_total F_z with |F_x| (direct), or
//! the brush model's signed F_x with the signed measured F_x (brush).

use crate::io::campaign::Mode;
use crate::model::brush::signed_force;
use crate::model::friction::FilmSolver;
use crate::model::inputs::{ModelParams, Param, Stage};
use crate::model::pipeline::{friction_stage, friction_stage_gradient, Outcome, ThermalStage};
use crate::model::variant::Observation;
use crate::model::ModelError;
use crate::parameters::Parameter;
use nalgebra::DMatrix;
use std::borrow::Cow;

/// A least-squares residual function of p internal parameters.
pub trait Residuals: Sync {
    fn n_params(&self) -> usize;
    fn n_residuals(&self) -> usize;
    /// The leading rows of r that are data (the rest: prior rows). Default: all.
    fn n_data(&self) -> usize {
        self.n_residuals()
    }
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

pub use crate::model::inputs::Transform;
pub use crate::parameters::ParameterSet;
pub use crate::resolve::PreparedTest;

/// A prepared problem a fit ran on, kept with its result (tests, thermal stages
/// computed once, free inputs, the joint layout) so that what builds on the fit —
/// posterior, comparison, plan — uses the very problem instead of building it
/// again. Two handles are equal when they hold the same problem (identity: a
/// problem is determined by the experiment it was built from, and fits compare
/// by their results).
#[derive(Debug)]
pub struct Held<T>(pub std::sync::Arc<T>);

impl<T> Clone for Held<T> {
    fn clone(&self) -> Self {
        Held(std::sync::Arc::clone(&self.0))
    }
}

impl<T> PartialEq for Held<T> {
    fn eq(&self, other: &Self) -> bool {
        std::sync::Arc::ptr_eq(&self.0, &other.0)
    }
}

impl<T> std::ops::Deref for Held<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T> Held<T> {
    pub fn new(t: T) -> Self {
        Held(std::sync::Arc::new(t))
    }
}

/// One tire's fit problem.
#[derive(Debug, Clone)]
pub struct TireProblem {
    /// The tests, each with every input resolved (free ones at their start)
    pub tests: Vec<PreparedTest>,
    pub free: ParameterSet,
    pub solver: FilmSolver,
    /// Force and thermocouple rows (the first rows of r)
    n_data: usize,
    /// Data rows, then one prior row per free input with a prior
    n_residuals: usize,
}

impl TireProblem {
    /// Builds the problem and caches each test's temperature stage if it is fixed.
    pub fn new(
        mut tests: Vec<PreparedTest>,
        free: ParameterSet,
        solver: FilmSolver,
    ) -> Result<TireProblem, (String, ModelError)> {
        let thermal_fixed = free.iter().all(|f| f.param.stage() != Stage::Thermal);
        let n_data = tests.len() + tests.iter().filter(|t| t.dt_meas.is_some()).count();
        let n_residuals = n_data + free.iter().filter(|f| f.prior.is_some()).count();
        for t in &mut tests {
            t.thermal = if thermal_fixed {
                Some(ThermalStage::new(&t.patch, &t.op, &t.inputs).map_err(|e| (t.id.clone(), e))?)
            } else {
                None
            };
        }
        Ok(TireProblem {
            tests,
            free,
            solver,
            n_data,
            n_residuals,
        })
    }

    /// A test's inputs at internal point z: its resolved inputs with the free ones
    /// set from z.
    pub fn inputs_at(&self, t: &PreparedTest, z: &[f64]) -> ModelParams {
        let mut q = t.inputs;
        for (f, &zk) in self.free.iter().zip(z) {
            f.param.set(&mut q, f.transform.to_param(zk));
        }
        q
    }

    /// Every test's outcome at z.
    pub fn outcomes(&self, z: &[f64]) -> Result<Vec<Outcome>, (String, ModelError)> {
        self.tests
            .iter()
            .map(|t| self.outcome(t, z).map_err(|e| (t.id.clone(), e)))
            .collect()
    }

    fn outcome(&self, t: &PreparedTest, z: &[f64]) -> Result<Outcome, ModelError> {
        let q = self.inputs_at(t, z);
        let thermal = match &t.thermal {
            Some(th) => Cow::Borrowed(th),
            None => Cow::Owned(ThermalStage::new(&t.patch, &t.op, &q)?),
        };
        friction_stage(&t.patch, &thermal, &q, &self.solver, None)
    }

    /// Rows of r that are data (forces, thermocouples); the rest are prior rows.
    pub fn n_data(&self) -> usize {
        self.n_data
    }

    /// The prior rows at z, after the data rows of `out`.
    fn prior_rows(&self, z: &[f64], out: &mut [f64]) {
        prior_rows(&self.free, z, &mut out[self.n_data..]);
    }

    /// The prior rows of ∂r/∂z.
    fn prior_jacobian(&self, z: &[f64], jac: &mut DMatrix<f64>) {
        prior_jacobian(&self.free, z, jac, self.n_data);
    }

    /// The force a test's residual compares at z, (predicted, measured), N:
    /// (μ_total F_z, |F_x|) under the direct observation; under the brush one
    /// (sign(s) F_brush, less f_rr F_z when free rolling; the signed F_x).
    pub fn force_pair(&self, t: &PreparedTest, o: &Outcome, z: &[f64]) -> (f64, f64) {
        match t.inputs.variant.observation {
            Observation::Direct => (o.mu_total * t.load, t.fx_abs),
            Observation::Brush => {
                let f_rr = self.inputs_at(t, z).f_rr;
                let free = t.mode == Mode::FreeRolling;
                // (a brush variant always has its force; NaN would fail the fit visibly)
                let f_brush = o.brush_force.unwrap_or(f64::NAN);
                (signed_force(t.op.slip, f_brush, free, f_rr, t.load), t.fx)
            }
        }
    }

    /// Residuals from the outcomes at z (force residuals first, then thermocouples).
    pub fn residuals_from(&self, z: &[f64], outcomes: &[Outcome], out: &mut [f64]) {
        let mut k = self.tests.len();
        for (i, (t, o)) in self.tests.iter().zip(outcomes).enumerate() {
            let (predicted, measured) = self.force_pair(t, o, z);
            out[i] = (predicted - measured) / t.fx_sigma;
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
    fn n_data(&self) -> usize {
        self.n_data
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        let outcomes = self.outcomes(z).map_err(|(_, e)| e)?;
        self.residuals_from(z, &outcomes, out);
        self.prior_rows(z, out);
        Ok(())
    }

    /// From the given r: exact columns need one gradient evaluation at z (which
    /// gives r again); forward-difference columns start from the r handed in.
    fn jacobian(&self, z: &[f64], r: &[f64], jac: &mut DMatrix<f64>) -> Result<(), ModelError> {
        if self.free.iter().all(|f| Coordinate::of(f.param).is_none()) {
            fd_jacobian(self, z, r, jac, 0..self.free.len())?;
            self.prior_jacobian(z, jac);
            return Ok(());
        }
        let mut r2 = vec![0.0; r.len()];
        self.residuals_and_jacobian(z, &mut r2, jac)
    }

    /// One evaluation at z gives r and the exact columns (d always; f, ∇z, l, E and
    /// ν with the closed-form film); the other columns by forward differences from
    /// that r.
    fn residuals_and_jacobian(
        &self,
        z: &[f64],
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        let mut outcomes = Vec::with_capacity(self.tests.len());
        let mut grads = Vec::with_capacity(self.tests.len());
        for t in &self.tests {
            let q = self.inputs_at(t, z);
            let thermal = match &t.thermal {
                Some(th) => Cow::Borrowed(th),
                None => Cow::Owned(ThermalStage::new(&t.patch, &t.op, &q)?),
            };
            let (o, g) = friction_stage_gradient(&t.patch, &thermal, &q, &self.solver)?;
            outcomes.push(o);
            grads.push(g);
        }
        self.residuals_from(z, &outcomes, r);
        self.prior_rows(z, r);
        let have_film = grads.iter().all(Option::is_some);
        let variant = self
            .tests
            .first()
            .map(|t| t.inputs.variant)
            .unwrap_or_default();
        let brush = variant.observation == Observation::Brush;
        // Without the film gradient (ODE film) a column is still exact where it needs
        // no cell's derivative: d under the paper's reading, f_rr always, k_t under
        // the direct observation (where it enters nothing).
        let exact_alone = |c: Coordinate| match c {
            Coordinate::LnD => variant.is_paper(),
            Coordinate::FRr => true,
            Coordinate::LnKT => !brush,
            Coordinate::Film(_) => false,
        };
        let exact: Vec<Option<(Coordinate, f64)>> = self
            .free
            .iter()
            .zip(z)
            .map(|(f, &zk)| {
                Coordinate::of(f.param)
                    .filter(|c| have_film || exact_alone(*c))
                    .map(|c| (c, Coordinate::factor(f, zk)))
            })
            .collect();
        fd_jacobian(
            self,
            z,
            r,
            jac,
            (0..self.free.len()).filter(|&k| exact[k].is_none()),
        )?;
        for (k, e) in exact.iter().enumerate() {
            let Some((coord, factor)) = *e else { continue };
            for i in 0..self.n_residuals {
                jac[(i, k)] = 0.0;
            }
            for (i, ((t, o), g)) in self.tests.iter().zip(&outcomes).zip(&grads).enumerate() {
                // (a column that needs the gradient is exact only when every test has it)
                let dforce = if brush {
                    // ∂(sign(s) F_brush − [free] f_rr F_z)
                    let sign = if t.op.slip == 0.0 {
                        0.0
                    } else {
                        t.op.slip.signum()
                    };
                    let bg = g.as_ref().and_then(|g| g.brush);
                    let part = |f: fn(&crate::model::pipeline::BrushGradient) -> f64| {
                        bg.as_ref().map_or(f64::NAN, f)
                    };
                    match coord {
                        Coordinate::FRr if t.mode == Mode::FreeRolling => -t.load,
                        Coordinate::FRr => 0.0,
                        Coordinate::LnKT => sign * part(|b| b.ln_k_t),
                        Coordinate::LnD => sign * part(|b| b.ln_d),
                        Coordinate::Film(c) => sign * bg.map_or(f64::NAN, |b| b.film[c]),
                    }
                } else {
                    // ∂(μ_total F_z); k_t and f_rr do not enter
                    let dmu = match coord {
                        Coordinate::LnD => g
                            .as_ref()
                            .map_or(-(1.0 - o.wet_fraction) * o.mu_dry.unwrap_or(0.0), |g| {
                                g.ln_d
                            }),
                        Coordinate::Film(b) => g.as_ref().map_or(f64::NAN, |g| g.film[b]),
                        Coordinate::LnKT | Coordinate::FRr => 0.0,
                    };
                    dmu * t.load
                };
                jac[(i, k)] = dforce * factor / t.fx_sigma;
            }
        }
        self.prior_jacobian(z, jac);
        Ok(())
    }
}

/// The prior rows at z: (θ_k − mean)/sd (or in ln θ) for each input of `free` with a
/// prior, in their order, into `out`.
fn prior_rows(free: &ParameterSet, z: &[f64], out: &mut [f64]) {
    let priors = free.iter().zip(z).filter_map(|(f, &zk)| {
        let pr = f.prior?;
        Some(pr.residual(f.transform.to_param(zk)))
    });
    for (o, v) in out.iter_mut().zip(priors) {
        *o = v;
    }
}

/// The prior rows of ∂r/∂z from row `first` on: ∂row/∂θ · dθ/dz in the input's own
/// column, zero elsewhere.
fn prior_jacobian(free: &ParameterSet, z: &[f64], jac: &mut DMatrix<f64>, first: usize) {
    let mut row = first;
    for (k, (f, &zk)) in free.iter().zip(z).enumerate() {
        let Some(pr) = f.prior else { continue };
        for c in 0..jac.ncols() {
            jac[(row, c)] = 0.0;
        }
        jac[(row, k)] = pr.derivative(f.transform.to_param(zk)) * f.transform.dparam_dz(zk);
        row += 1;
    }
}

/// Which exact derivative of μ_total a free input's column uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Coordinate {
    /// Index into [`FrictionGradient::film`](crate::model::pipeline::FrictionGradient)
    Film(usize),
    LnD,
    /// ln k_t (brush observation)
    LnKT,
    /// f_rr itself (it enters linearly)
    FRr,
}

impl Coordinate {
    /// The exact derivative an input's column uses; None for inputs of the
    /// temperature stage (forward differences).
    fn of(p: Param) -> Option<Coordinate> {
        match p {
            Param::F => Some(Coordinate::Film(0)),
            Param::Gradz => Some(Coordinate::Film(1)),
            Param::L => Some(Coordinate::Film(2)),
            Param::YoungsModulus | Param::Nu => Some(Coordinate::Film(3)),
            Param::D => Some(Coordinate::LnD),
            Param::KT => Some(Coordinate::LnKT),
            Param::FRr => Some(Coordinate::FRr),
            _ => None,
        }
    }

    /// ∂(this coordinate)/∂z for input `f` at z: ∂ln θ/∂z (1 for z = ln θ, 1/θ for
    /// z = θ), and for ν, ∂ln E*/∂ν = 2ν/(1 − ν²) (E* = E/(1 − ν²)) times dν/dz.
    /// For f_rr, whose derivative is taken along θ itself, dθ/dz.
    fn factor(f: &Parameter, z: f64) -> f64 {
        let t = f.transform;
        if f.param == Param::FRr {
            return t.dparam_dz(z);
        }
        if f.param == Param::Nu {
            let nu = t.to_param(z);
            return 2.0 * nu / (1.0 - nu * nu) * t.dparam_dz(z);
        }
        match t {
            Transform::Log => 1.0,
            Transform::Linear => 1.0 / z,
        }
    }
}

/// One entry of a joint vector: a shared input (`tire` None, written `f`) or one
/// tire's own input (written `B.d`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JointEntry {
    pub tire: Option<String>,
    pub param: crate::model::inputs::Param,
}

impl JointEntry {
    /// Whether this entry concerns `tire` (its own input, or a shared one).
    pub fn concerns(&self, tire: &str) -> bool {
        self.tire.as_deref().is_none_or(|t| t == tire)
    }
}

impl std::fmt::Display for JointEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.tire {
            Some(t) => write!(f, "{t}.{}", self.param.name()),
            None => f.write_str(self.param.name()),
        }
    }
}

/// Several tires fitted together: shared inputs take one value for all of them.
///
/// The joint vector is the shared inputs first (in the experiment's order), then each
/// tire's own inputs in turn; r is each tire's data rows in turn, then one prior row
/// per entry of the joint vector with a prior (a shared input's once, a per-tire
/// input's once per tire), so ∂r/∂z is block-structured: a tire's rows depend on the
/// shared columns and its own block, a prior row on its own column.
#[derive(Debug, Clone)]
pub struct JointProblem {
    /// The tires' problems, data rows only (their priors are the joint problem's)
    pub tires: Vec<TireProblem>,
    /// The joint vector's inputs (a shared one once), with their priors
    pub free: ParameterSet,
    /// Per tire, the joint index of each of its free inputs (in its own order)
    pub columns: Vec<Vec<usize>>,
    /// Per tire, its first row in r
    pub rows: Vec<usize>,
    /// Data rows of all tires (the prior rows follow)
    n_data: usize,
    n_residuals: usize,
}

impl JointProblem {
    /// Joins tire problems; an input marked shared takes one column (with the start,
    /// bounds and prior of the first tire that frees it).
    pub fn new(mut tires: Vec<TireProblem>) -> JointProblem {
        use crate::parameters::Scope;
        let mut free: Vec<Parameter> = Vec::new();
        for t in &tires {
            for f in t.free.iter().filter(|f| f.scope == Scope::Shared) {
                if !free.iter().any(|s| s.param == f.param) {
                    free.push(*f);
                }
            }
        }
        let n_shared = free.len();
        let mut columns = Vec::new();
        let mut rows = Vec::new();
        let mut n_data = 0;
        for t in &mut tires {
            let mut cols = Vec::new();
            for f in t.free.iter() {
                let shared = free[..n_shared]
                    .iter()
                    .position(|s| s.param == f.param && f.scope == Scope::Shared);
                cols.push(shared.unwrap_or_else(|| {
                    free.push(*f);
                    free.len() - 1
                }));
            }
            // The tire's prior rows move to the joint problem (a shared input's once).
            for f in &mut t.free.0 {
                f.prior = None;
            }
            t.n_residuals = t.n_data;
            columns.push(cols);
            rows.push(n_data);
            n_data += t.n_data;
        }
        let n_residuals = n_data + free.iter().filter(|f| f.prior.is_some()).count();
        JointProblem {
            tires,
            free: ParameterSet(free),
            columns,
            rows,
            n_data,
            n_residuals,
        }
    }

    /// The joint vector's entries in column order, `tires[k]` naming problem k: a
    /// shared input once (no tire), then each tire's own inputs.
    pub fn entries(&self, tires: &[String]) -> Vec<JointEntry> {
        (0..self.free.len())
            .map(|g| {
                let param = self.free[g].param;
                let owner = self
                    .columns
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.contains(&g))
                    .map(|(k, _)| k)
                    .collect::<Vec<_>>();
                JointEntry {
                    tire: match owner.as_slice() {
                        [k] if self.free[g].scope != crate::parameters::Scope::Shared => {
                            tires.get(*k).cloned()
                        }
                        _ => None,
                    },
                    param,
                }
            })
            .collect()
    }

    /// Tire `k`'s own vector from the joint one.
    pub fn local(&self, k: usize, z: &[f64]) -> Vec<f64> {
        self.columns[k].iter().map(|&c| z[c]).collect()
    }

    /// Rows of r that are data (every tire's forces and thermocouples).
    pub fn n_data(&self) -> usize {
        self.n_data
    }

    /// Tire `k`'s data rows in r.
    pub fn rows_of(&self, k: usize) -> std::ops::Range<usize> {
        self.rows[k]..self.rows[k] + self.tires[k].n_residuals()
    }

    /// The prior row of joint entry `g`, if it has a prior.
    pub fn prior_row(&self, g: usize) -> Option<usize> {
        self.free.0.get(g)?.prior?;
        Some(
            self.n_data
                + self.free.0[..g]
                    .iter()
                    .filter(|f| f.prior.is_some())
                    .count(),
        )
    }

    /// Tire `k`'s inputs as its own fit reports them: its starts and bounds, with
    /// the joint vector's priors.
    pub fn tire_free(&self, k: usize) -> ParameterSet {
        ParameterSet(
            self.tires[k]
                .free
                .iter()
                .zip(&self.columns[k])
                .map(|(f, &g)| Parameter {
                    prior: self.free[g].prior,
                    ..*f
                })
                .collect(),
        )
    }

    /// Each tire's Jacobian block from `block` (tire index, problem, its own vector,
    /// its block), scattered into the joint `jac`, then the prior rows.
    fn blocks(
        &self,
        z: &[f64],
        jac: &mut DMatrix<f64>,
        mut block: impl FnMut(usize, &TireProblem, &[f64], &mut DMatrix<f64>) -> Result<(), ModelError>,
    ) -> Result<(), ModelError> {
        for (k, t) in self.tires.iter().enumerate() {
            let mut local = DMatrix::zeros(t.n_residuals(), t.n_params());
            block(k, t, &self.local(k, z), &mut local)?;
            self.scatter(k, &local, jac);
        }
        prior_jacobian(&self.free, z, jac, self.n_data);
        Ok(())
    }

    fn scatter(&self, k: usize, local: &DMatrix<f64>, jac: &mut DMatrix<f64>) {
        for (i, row) in self.rows_of(k).enumerate() {
            for c in 0..jac.ncols() {
                jac[(row, c)] = 0.0;
            }
            for (lc, &c) in self.columns[k].iter().enumerate() {
                jac[(row, c)] = local[(i, lc)];
            }
        }
    }
}

impl Residuals for JointProblem {
    fn n_params(&self) -> usize {
        self.free.len()
    }
    fn n_residuals(&self) -> usize {
        self.n_residuals
    }
    fn n_data(&self) -> usize {
        self.n_data
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        for (k, t) in self.tires.iter().enumerate() {
            t.residuals(&self.local(k, z), &mut out[self.rows_of(k)])?;
        }
        prior_rows(&self.free, z, &mut out[self.n_data..]);
        Ok(())
    }
    fn jacobian(&self, z: &[f64], r: &[f64], jac: &mut DMatrix<f64>) -> Result<(), ModelError> {
        self.blocks(z, jac, |k, t, zl, local| {
            t.jacobian(zl, &r[self.rows_of(k)], local)
        })
    }
    fn residuals_and_jacobian(
        &self,
        z: &[f64],
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        self.blocks(z, jac, |k, t, zl, local| {
            t.residuals_and_jacobian(zl, &mut r[self.rows_of(k)], local)
        })?;
        prior_rows(&self.free, z, &mut r[self.n_data..]);
        Ok(())
    }
}
