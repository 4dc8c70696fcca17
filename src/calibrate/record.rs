//! `fit.json` as types: what `atiim fit` writes, and what every later reader (the
//! report index, `--truth-from`, the Python module) reads back into the same types.
//! docs/formats.md "fit.json" documents each field; this module is its schema.
//!
//! Numbers are in SI (the `unit` beside each input says which); a quantity that has
//! no finite value (a condition number of a singular Jacobian) is `null`, never NaN.

use super::fit::{ExperimentFit, SharedFit, TireFit};
use super::result::ParamRow;
use super::uncertainty::Uncertainty;
use crate::model::inputs::Transform;
pub use crate::model::variant::{Beta, ModelRecord};
use crate::parameters::Prior;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A symmetric table by input name (correlations, covariances): `m[a][b]`.
pub type NamedMatrix = BTreeMap<String, BTreeMap<String, f64>>;

/// The whole of `fit.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitRecord {
    #[serde(flatten)]
    pub header: Header,
    /// The lowest and highest speed among the fitted tests, m/s.
    pub fitted_speed_range_mps: [f64; 2],
    pub campaign_warnings: Vec<String>,
    pub tires: BTreeMap<String, TireRecord>,
    /// The joint fit of inputs shared by several tires, when there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shared: Option<SharedRecord>,
}

/// What was fitted, and how: the first keys of fit.json and posterior.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub experiment: String,
    pub campaign: String,
    pub synthetic_campaign: bool,
    /// The loss's name (`linear`, `soft_l1`, `huber`).
    pub loss: String,
    /// The film solver's name.
    pub film: String,
    pub model: ModelRecord,
}

impl Header {
    pub fn new(f: &ExperimentFit) -> Self {
        Header {
            experiment: f.name.clone(),
            campaign: f.campaign.clone(),
            synthetic_campaign: f.synthetic,
            loss: f.loss.name().to_string(),
            film: f.film.name().to_string(),
            model: ModelRecord::new(&f.variant, f.beta),
        }
    }
}

/// χ², criteria and the covariance scaling of one fit (all `null` without a result).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Statistics {
    pub n_data: Option<usize>,
    pub chi2: Option<f64>,
    pub reduced_chi2: Option<f64>,
    pub aic: Option<f64>,
    pub bic: Option<f64>,
    pub condition_number: Option<f64>,
    pub covariance_scaled_by_reduced_chi2: Option<bool>,
    /// s² on (JᵀJ)⁺.
    pub covariance_scale: Option<f64>,
    /// Which rows s² counts: `unscaled`, `data rows`, `data and prior rows`.
    pub covariance_scale_rows: Option<String>,
}

/// A number that may not be finite, as JSON can hold it.
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl Statistics {
    pub fn new(u: Option<&Uncertainty>) -> Self {
        let Some(u) = u else {
            return Statistics::default();
        };
        Statistics {
            n_data: Some(u.n_data),
            chi2: finite(u.chi2),
            reduced_chi2: finite(u.reduced_chi2),
            aic: finite(u.aic),
            bic: finite(u.bic),
            condition_number: finite(u.condition_number),
            covariance_scaled_by_reduced_chi2: Some(u.scale_covar),
            covariance_scale: finite(u.covariance_scale()),
            covariance_scale_rows: Some(
                match (u.scale_covar, &u.with_prior) {
                    _ if u.unscaled_no_dof => "unscaled (no degrees of freedom)",
                    (false, _) => "unscaled",
                    (true, Some(_)) => "data and prior rows",
                    (true, None) => "data rows",
                }
                .to_string(),
            ),
        }
    }
}

/// The statistics counted with the prior rows (docs/model.md §8, priors).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorRowsRecord {
    pub n_prior_rows: usize,
    pub chi2: f64,
    /// `null` where the rows leave no degrees of freedom
    pub reduced_chi2: Option<f64>,
    pub aic: Option<f64>,
    pub bic: Option<f64>,
}

/// One input's entry under a tire's `params`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamRecord {
    /// SI, in `unit`.
    pub value: f64,
    pub stderr: Option<f64>,
    pub vary: bool,
    pub unit: String,
    /// `identified`, `prior-determined`, `not identifiable`, `fixed`, … (result.rs).
    pub identifiability: String,
    /// Where a held input's value came from (`flag`, `params`, `fixed`, `experiment`, …).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_bound: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bound_side: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identifiable: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_identifiable_reason: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_space: Option<bool>,
    /// Wald interval from the covariance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ci95: Option<[f64; 2]>,
    /// Profile-likelihood interval; an end is `null` where χ² did not rise far
    /// enough inside the profiled range (the interval is open on that side).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile_ci95: Option<[Option<f64>; 2]>,
    /// The synthetic campaign's true value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<f64>,
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shared: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<PriorRecord>,
}

/// A prior as written in the experiment (`{mean, sd}` or `{mean, log_sd}`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PriorRecord {
    Normal { mean: f64, sd: f64 },
    LogNormal { mean: f64, log_sd: f64 },
}

impl From<Prior> for PriorRecord {
    fn from(p: Prior) -> Self {
        match p {
            Prior::Normal { mean, sd } => PriorRecord::Normal { mean, sd },
            Prior::LogNormal { mean, log_sd } => PriorRecord::LogNormal { mean, log_sd },
        }
    }
}

impl ParamRecord {
    pub fn new(r: &ParamRow) -> Self {
        let held = ParamRecord {
            value: r.value,
            stderr: None,
            vary: false,
            unit: r.unit().to_string(),
            identifiability: r.identifiability.name().to_string(),
            source: r.source.map(|s| s.name().to_string()),
            at_bound: None,
            bound_side: None,
            identifiable: None,
            not_identifiable_reason: None,
            start: None,
            min: None,
            max: None,
            log_space: None,
            ci95: None,
            profile_ci95: None,
            truth: None,
            shared: false,
            prior: None,
        };
        if !r.vary {
            return held;
        }
        ParamRecord {
            stderr: r.stderr,
            vary: true,
            source: None,
            at_bound: Some(r.at_bound.is_some()),
            bound_side: r.at_bound.map(|s| s.name().to_string()),
            identifiable: Some(r.identifiability.is_identifiable()),
            not_identifiable_reason: r.identifiability.reason().map(str::to_string),
            start: r.start,
            min: r.min,
            max: r.max,
            log_space: Some(r.transform == Transform::Log),
            ci95: r.ci95.map(|(a, b)| [a, b]),
            profile_ci95: r.profile_ci95.map(|(a, b)| [a, b]),
            truth: r.truth,
            shared: r.shared,
            prior: r.prior.map(PriorRecord::from),
            ..held
        }
    }
}

fn params(rows: &[ParamRow]) -> BTreeMap<String, ParamRecord> {
    rows.iter()
        .map(|r| (r.name().to_string(), ParamRecord::new(r)))
        .collect()
}

/// Correlations between the named entries of a fit's vector (those that have one).
fn correlation(u: &Uncertainty, names: &[String]) -> NamedMatrix {
    names
        .iter()
        .enumerate()
        .map(|(a, na)| {
            let row = names
                .iter()
                .enumerate()
                .filter(|&(b, _)| b != a)
                .filter_map(|(b, nb)| Some((nb.clone(), u.correlation[a][b]?)))
                .collect();
            (na.clone(), row)
        })
        .collect()
}

/// Covariance of the inputs that have a standard error, in their SI units:
/// cov_ab = ρ_ab σ_a σ_b (first order in the log-space inputs' values).
fn covariance(u: &Uncertainty, names: &[String]) -> NamedMatrix {
    let mut cov = NamedMatrix::new();
    for (a, na) in names.iter().enumerate() {
        let row: BTreeMap<String, f64> = names
            .iter()
            .enumerate()
            .filter_map(|(b, nb)| {
                let c = if a == b {
                    u.params[a].stderr.map(|s| s * s)
                } else {
                    u.correlation[a][b]
                        .zip(u.params[a].stderr.zip(u.params[b].stderr))
                        .map(|(r, (sa, sb))| r * sa * sb)
                };
                Some((nb.clone(), c?))
            })
            .collect();
        if !row.is_empty() {
            cov.insert(na.clone(), row);
        }
    }
    cov
}

/// One tire's fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TireRecord {
    /// The solver's outcome (`converged`, `max iterations`, …).
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    pub n_free: usize,
    pub with_prior_rows: Option<PriorRowsRecord>,
    /// Iterations of the best start.
    pub iterations: u64,
    /// Model evaluations and Jacobians over all starts.
    pub evaluations: u64,
    pub jacobians: u64,
    pub starts: usize,
    pub starts_at_best: usize,
    pub params: BTreeMap<String, ParamRecord>,
    pub correlation: NamedMatrix,
    pub covariance: NamedMatrix,
    /// ½ Σ ρ(r²) at the best start (`null` for a failed tire with no finite cost,
    /// read back as NaN).
    #[serde(deserialize_with = "nan_if_null")]
    pub cost: f64,
    /// First-order optimality at the solution (the projected gradient's norm).
    pub optimality: Option<f64>,
    pub warnings: Vec<String>,
    /// The run-to-run scatter estimated from replicates (`[fit] repeatability`), where
    /// the tire has replicate runs
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repeatability: Option<super::repeatability::Repeatability>,
    /// Whether the model describes the data (calibrate::quality), in the words every
    /// report repeats.
    pub quality_warnings: Vec<String>,
    #[serde(flatten)]
    pub statistics: Statistics,
    /// The solver settings as the user can write them.
    pub solver: BTreeMap<String, String>,
}

impl TireRecord {
    pub fn new(tf: &TireFit) -> Self {
        let best = tf.best_run();
        let unc = tf.uncertainty.as_ref();
        let names: Vec<String> = tf.free.iter().map(|f| f.param.name().to_string()).collect();
        TireRecord {
            status: tf.status.name().to_string(),
            reason: tf.status.reason().map(str::to_string),
            n_free: tf.free.len(),
            with_prior_rows: unc
                .and_then(|u| u.with_prior.as_ref())
                .map(|w| PriorRowsRecord {
                    n_prior_rows: w.n_rows,
                    chi2: w.chi2,
                    // (NaN without degrees of freedom: JSON's null, read back as none)
                    reduced_chi2: Some(w.reduced_chi2).filter(|v| v.is_finite()),
                    aic: Some(w.aic).filter(|v| v.is_finite()),
                    bic: Some(w.bic).filter(|v| v.is_finite()),
                }),
            iterations: best.iterations,
            evaluations: tf.runs.iter().map(|r| r.evaluations).sum(),
            jacobians: tf.runs.iter().map(|r| r.jacobians).sum(),
            starts: tf.runs.len(),
            starts_at_best: tf.starts_at_best(),
            params: params(&tf.rows),
            correlation: unc.map_or_else(NamedMatrix::new, |u| correlation(u, &names)),
            covariance: unc.map_or_else(NamedMatrix::new, |u| covariance(u, &names)),
            cost: best.cost,
            optimality: unc.and_then(|u| finite(u.optimality)),
            warnings: tf.warnings.clone(),
            repeatability: tf.repeatability.clone(),
            quality_warnings: super::quality::warnings(tf),
            statistics: Statistics::new(unc),
            solver: tf
                .settings
                .describe()
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
        }
    }
}

/// The joint fit: the shared inputs once, and the joint vector's statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SharedRecord {
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The joint vector's entries in column order: `name` for a shared input,
    /// `TIRE.name` for one tire's own.
    pub joint_vector: Vec<String>,
    pub n_free: usize,
    pub params: BTreeMap<String, ParamRecord>,
    pub correlation: NamedMatrix,
    pub iterations: u64,
    pub evaluations: u64,
    pub jacobians: u64,
    pub starts: usize,
    #[serde(flatten)]
    pub statistics: Statistics,
}

impl SharedRecord {
    pub fn new(sh: &SharedFit) -> Self {
        let u = sh.uncertainty.as_ref();
        let best = &sh.runs[sh.best];
        SharedRecord {
            status: sh.status.name().to_string(),
            reason: sh.status.reason().map(str::to_string),
            joint_vector: sh.names.clone(),
            n_free: sh.free.len(),
            params: params(&sh.rows),
            correlation: u.map_or_else(NamedMatrix::new, |u| correlation(u, &sh.names)),
            iterations: best.iterations,
            evaluations: sh.runs.iter().map(|r| r.evaluations).sum(),
            jacobians: sh.runs.iter().map(|r| r.jacobians).sum(),
            starts: sh.runs.len(),
            statistics: Statistics::new(u),
        }
    }
}

impl FitRecord {
    pub fn new(f: &ExperimentFit) -> Self {
        FitRecord {
            header: Header::new(f),
            fitted_speed_range_mps: [f.speed_range.0, f.speed_range.1],
            campaign_warnings: f.campaign_warnings.clone(),
            tires: f
                .tires
                .iter()
                .map(|t| (t.tire.clone(), TireRecord::new(t)))
                .collect(),
            shared: f.shared.as_ref().map(SharedRecord::new),
        }
    }

    /// Reads a `fit.json` back; `None` names nothing, so callers say which file.
    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }
}

/// A number that JSON holds as `null` where it was not finite (serde_json writes
/// NaN and ±∞ so), read back as NaN: a failed tire's cost.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
