//! The fit's view of a model input, in the spirit of lmfit's `Parameter` and
//! `Parameters`: a start, bounds, whether it varies, the coordinate it is fitted in, a
//! prior and its scope across tires; and the ordered set of free inputs a problem
//! hands its solver. No I/O: the experiment reader ([`crate::io::experiment`]) fills
//! these, the calibration ([`crate::calibrate`]) reads them, and the generic solver
//! needs nothing of either.

use crate::model::inputs::{Param, Transform};

/// Whether a fitted input has one value per tire or one for all tires.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    PerTire,
    /// One value for every tire of the experiment: a joint fit over all their tests
    Shared,
}

/// Prior information on a fitted input (PEST++'s prior-information equations): one
/// extra weighted residual row, so the fit is the maximum a posteriori estimate
/// under a Gaussian prior.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Prior {
    /// Normal in SI: the row (θ − mean)/sd
    Normal { mean: f64, sd: f64 },
    /// Lognormal with median `mean`: the row (ln θ − ln mean)/log_sd
    LogNormal { mean: f64, log_sd: f64 },
}

impl Prior {
    /// The weighted residual row at θ.
    pub fn residual(&self, theta: f64) -> f64 {
        match *self {
            Prior::Normal { mean, sd } => (theta - mean) / sd,
            Prior::LogNormal { mean, log_sd } => (theta.ln() - mean.ln()) / log_sd,
        }
    }
    /// ∂(row)/∂θ at θ.
    pub fn derivative(&self, theta: f64) -> f64 {
        match *self {
            Prior::Normal { sd, .. } => 1.0 / sd,
            Prior::LogNormal { log_sd, .. } => 1.0 / (theta * log_sd),
        }
    }
    pub fn mean(&self) -> f64 {
        match *self {
            Prior::Normal { mean, .. } | Prior::LogNormal { mean, .. } => mean,
        }
    }
}

/// The robust loss applied to the weighted residuals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Loss {
    /// Plain least squares
    Linear,
    /// ρ(z) = 2(√(1 + z) − 1)
    SoftL1,
    /// ρ(z) = z for z ≤ 1, 2√z − 1 beyond
    Huber,
}

impl Loss {
    pub fn name(self) -> &'static str {
        match self {
            Loss::Linear => "linear",
            Loss::SoftL1 => "soft_l1",
            Loss::Huber => "huber",
        }
    }
}

/// One model input as the fit sees it, in the spirit of lmfit's `Parameter`: its
/// start, bounds, whether it varies, and the coordinate it is fitted in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameter {
    pub param: Param,
    /// Start, SI (None: resolved from the fixed file, compound or default)
    pub init: Option<f64>,
    /// Bounds, SI
    pub min: f64,
    pub max: f64,
    pub vary: bool,
    /// ln θ for scale-type inputs, θ for fractions ([`Param::transform`])
    pub transform: Transform,
    /// Prior information (`prior = { mean, sd }` or `{ mean, log_sd }`)
    pub prior: Option<Prior>,
    /// `shared = true` (or `[fit] per_tire = false`): one value for all tires
    pub scope: Scope,
}

impl Parameter {
    /// A free input within [min, max] (SI), in its natural coordinate, start unset.
    pub fn free(param: Param, min: f64, max: f64) -> Parameter {
        Parameter {
            param,
            init: None,
            min,
            max,
            vary: true,
            transform: param.transform(),
            prior: None,
            scope: Scope::PerTire,
        }
    }
    /// θ at the fitted coordinate z. The round trip through ln and exp moves a bound
    /// or start a few ulps (5e-5 comes back as 5.000000000000004e-5): a value within
    /// 1e-14 (relative) of the bounds or of the start is that number as written, so
    /// that reports and params.toml print what the user wrote.
    pub fn value_at(&self, z: f64) -> f64 {
        let theta = self.transform.to_param(z);
        [Some(self.min), Some(self.max), self.init]
            .into_iter()
            .flatten()
            .find(|v| v.is_finite() && (theta - v).abs() <= 1e-14 * v.abs())
            .unwrap_or(theta)
    }
    /// Lower bound in the fitted coordinate (may be −∞).
    pub fn lower(&self) -> f64 {
        self.transform.to_internal(self.min)
    }
    /// Upper bound in the fitted coordinate (may be +∞).
    pub fn upper(&self) -> f64 {
        self.transform.to_internal(self.max)
    }
}

/// The free inputs of a problem, in the solver's order: the problem owns them and
/// the solver asks it for the start and the bounds in the fitted coordinates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParameterSet(pub Vec<Parameter>);

impl ParameterSet {
    pub fn len(&self) -> usize {
        self.0.len()
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    pub fn iter(&self) -> std::slice::Iter<'_, Parameter> {
        self.0.iter()
    }
    /// Lower and upper bounds in the fitted coordinates (may be infinite).
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.0.iter().map(Parameter::lower).collect(),
            self.0.iter().map(Parameter::upper).collect(),
        )
    }
    /// The start in the fitted coordinates (each `init`, which the fit resolves).
    pub fn start(&self) -> Vec<f64> {
        self.0
            .iter()
            .map(|p| p.transform.to_internal(p.init.unwrap_or(f64::NAN)))
            .collect()
    }
    /// Index of `param` among the free inputs.
    pub fn position(&self, param: Param) -> Option<usize> {
        self.0.iter().position(|p| p.param == param)
    }
}

impl std::ops::Index<usize> for ParameterSet {
    type Output = Parameter;
    fn index(&self, k: usize) -> &Parameter {
        &self.0[k]
    }
}
