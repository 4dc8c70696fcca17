//! `posterior.json` as types: what `atiim posterior` writes and what the report
//! index (and any later reader) reads back into the same types. docs/formats.md
//! "posterior.json" documents each field. A diagnostic that has no finite value
//! (ESS or R̂ of a run too short to estimate them) is `null`, never NaN.

use super::experiment::{ExperimentPosterior, GroupPosterior};
use super::settings::{Noise, ENSEMBLES, RHAT_TARGET};
use crate::calibrate::record::{finite, Header, NamedMatrix};
use crate::calibrate::result::ParamRow;
use crate::format::sig;
use crate::model::inputs::Transform;
use crate::parameters::{Parameter, Prior};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the log-posterior is, in words (the same in every report).
pub fn likelihood_text(p: &ExperimentPosterior) -> String {
    let rows = "r the fit's weighted residuals (each force test's (predicted − measured)/σ under the experiment's model variant, each thermocouple's (ΔT̄ − ΔT)/σ_T, and the fit's prior rows)";
    match p.settings.noise {
        Noise::Stated => format!(
            "ln p(z | data) = −½ Σ ρ(r_i(z)²) + Σ ln π(z_k): {rows}, ρ the fit's loss ({}), σ as the campaign gives them (noise = \"stated\": not rescaled by the fit's χ²_red); z the fitted coordinates (ln θ for log-space inputs)",
            p.fit.loss.name()
        ),
        Noise::Scaled => format!(
            "ln p(z | data) = −(n/2) ln χ²_d(z) − ½ χ²_prior(z) + Σ ln π(z_k): {rows}; noise = \"scaled\": every data row's σ times one scale s with Jeffreys' prior p(s) ∝ 1/s, integrated out (χ²_d = Σ r_i² over the n data rows, the posterior of the fit that scales its covariance by χ²_red; s reported per set); z the fitted coordinates (ln θ for log-space inputs)"
        ),
    }
}

/// An input's prior in words.
pub fn prior_text(f: &Parameter) -> String {
    let bounds = format!("[{}, {}]", sig(f.min), sig(f.max));
    match f.prior {
        None => match f.transform {
            Transform::Log => format!("log-uniform on {bounds} (flat in ln θ)"),
            Transform::Linear => format!("uniform on {bounds}"),
        },
        Some(Prior::Normal { mean, sd }) => {
            format!(
                "normal(mean {}, sd {}) in θ, within {bounds}",
                sig(mean),
                sig(sd)
            )
        }
        Some(Prior::LogNormal { mean, log_sd }) => format!(
            "lognormal(median {}, sd of ln θ {}), within {bounds}",
            sig(mean),
            sig(log_sd)
        ),
    }
}

/// The columns of a sampled set that concern `tire`, with plain input names.
pub fn tire_columns(g: &GroupPosterior, tire: &str) -> Vec<(usize, String)> {
    g.entries
        .iter()
        .enumerate()
        .filter(|(_, e)| g.name == tire || e.concerns(tire))
        .map(|(k, e)| (k, e.param.name().to_string()))
        .collect()
}

/// The fit's row of `tire`'s input `name`.
pub fn fit_row<'a>(p: &'a ExperimentPosterior, tire: &str, name: &str) -> Option<&'a ParamRow> {
    p.fit
        .tires
        .iter()
        .find(|t| t.tire == tire)?
        .rows
        .iter()
        .find(|r| r.vary && r.name() == name)
}

/// The whole of `posterior.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PosteriorRecord {
    #[serde(flatten)]
    pub header: Header,
    /// The log-posterior in words.
    pub likelihood: String,
    pub prior: String,
    pub sampler: SamplerRecord,
    pub tires: BTreeMap<String, PosteriorTireRecord>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shared: Option<PosteriorSharedRecord>,
    /// The SHA-256 of every file the posterior was sampled from (the experiment —
    /// its priors, noise mode and settings —, each campaign's tests with their σ,
    /// maps and compounds, the fixed-parameter file), by project path, hashed before
    /// sampling: `atiim predict --band posterior` reuses the draws only when every
    /// one still matches. Empty in a record made without them (the module's value).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub inputs_sha256: BTreeMap<String, String>,
}

/// The sampler's settings as the run used them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SamplerRecord {
    pub method: String,
    pub walkers: Option<usize>,
    pub steps: usize,
    pub burn_in: usize,
    pub thin: usize,
    pub seed: u64,
    pub until_ess: Option<usize>,
    pub max_steps: usize,
    /// `stated` or `scaled` (the likelihood says what each means)
    pub noise: String,
    /// How ESS is estimated, in words.
    pub ess: String,
    /// How R̂ is estimated, in words.
    pub rhat: String,
}

/// One input's marginal posterior, in SI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PosteriorParamRecord {
    pub median: Option<f64>,
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub q025: Option<f64>,
    pub q16: Option<f64>,
    pub q84: Option<f64>,
    pub q975: Option<f64>,
    pub ess: Option<f64>,
    pub rhat: Option<f64>,
    /// Integrated autocorrelation time, in sampler steps.
    pub tau_steps: Option<f64>,
    pub unit: String,
    pub log_space: bool,
    /// The prior in words.
    pub prior: String,
    /// The fit's estimate of the same input, when the fit has a row for it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitEstimate>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<f64>,
}

/// The fit's value, standard error and intervals of one input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitEstimate {
    pub value: f64,
    pub stderr: Option<f64>,
    pub ci95: Option<[f64; 2]>,
    pub profile_ci95: Option<[Option<f64>; 2]>,
}

/// The run's figures of one sampled set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// `converged` when every input reached the ESS and R̂ targets; this says
    /// nothing of whether the model describes the data (the fit's χ² test does).
    pub status: String,
    pub more_steps_needed: Option<usize>,
    pub steps: usize,
    pub walkers: usize,
    pub burn_in: usize,
    pub thin: usize,
    pub kept_draws: usize,
    pub seed: u64,
    pub acceptance_fraction: f64,
    pub tau_steps: BTreeMap<String, Option<f64>>,
    pub ess_target: f64,
    pub rhat_target: f64,
    pub model_failures: u64,
    /// The data's noise: `stated` or `scaled`
    pub noise: String,
    /// The noise scale s's posterior under `scaled` (σ_i · s)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_scale: Option<NoiseScaleRecord>,
    pub warnings: Vec<String>,
}

/// The noise scale s's posterior: median and 95 % interval, and the draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseScaleRecord {
    pub median: f64,
    pub q025: f64,
    pub q975: f64,
    pub draws: usize,
}

impl RunRecord {
    fn new(g: &GroupPosterior) -> Self {
        let s = &g.sampled;
        RunRecord {
            status: s.convergence.name().to_string(),
            more_steps_needed: s.convergence.more_steps(),
            steps: s.chains.steps_run,
            walkers: s.chains.walkers,
            burn_in: s.burn_in_steps,
            thin: s.chains.thin,
            kept_draws: (s.chains.steps - s.burn_draws) * s.chains.walkers,
            seed: s.seed,
            acceptance_fraction: s.chains.acceptance_fraction(),
            tau_steps: g
                .names
                .iter()
                .zip(&s.params)
                .map(|(n, q)| (n.clone(), finite(q.tau)))
                .collect(),
            ess_target: s.ess_target,
            rhat_target: RHAT_TARGET,
            model_failures: s.model_failures,
            noise: s.noise.name().to_string(),
            noise_scale: s.noise_scale.map(|n| NoiseScaleRecord {
                median: n.median,
                q025: n.q025,
                q975: n.q975,
                draws: n.draws,
            }),
            warnings: s.warnings.clone(),
        }
    }
}

/// One tire's marginals (sampled alone, or its view of the joint vector).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PosteriorTireRecord {
    pub params: BTreeMap<String, PosteriorParamRecord>,
    pub covariance: NamedMatrix,
    pub fit_reduced_chi2: Option<f64>,
    /// Whether the fit describes this tire's data (its χ² test, calibrate::quality);
    /// the sampler's `status` says only whether the chains converged
    pub describes_data: bool,
    /// The fit's quality warnings for this tire, in the fit report's words
    pub fit_warnings: Vec<String>,
    /// `shared` when the tire was sampled in the joint vector (its run figures are
    /// under `shared`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampled_with: Option<String>,
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub run: Option<RunRecord>,
}

/// The joint vector's shared inputs and run figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PosteriorSharedRecord {
    pub params: BTreeMap<String, PosteriorParamRecord>,
    pub joint_vector: Vec<String>,
    pub covariance: NamedMatrix,
    #[serde(flatten)]
    pub run: RunRecord,
}

fn param_record(g: &GroupPosterior, k: usize, row: Option<&ParamRow>) -> PosteriorParamRecord {
    let q = &g.sampled.params[k];
    let f = &g.free[k];
    PosteriorParamRecord {
        median: finite(q.median),
        mean: finite(q.mean),
        sd: finite(q.sd),
        q025: finite(q.q025),
        q16: finite(q.q16),
        q84: finite(q.q84),
        q975: finite(q.q975),
        ess: finite(q.ess),
        rhat: finite(q.rhat),
        tau_steps: finite(q.tau),
        unit: f.param.unit().to_string(),
        log_space: f.transform == Transform::Log,
        prior: prior_text(f),
        fit: row.map(|r| FitEstimate {
            value: r.value,
            stderr: r.stderr,
            ci95: r.ci95.map(|c| [c.0, c.1]),
            profile_ci95: r.profile_ci95.map(|c| [c.0, c.1]),
        }),
        truth: row.and_then(|r| r.truth),
    }
}

/// Covariance (SI) between the entries `cols`.
fn covariance(g: &GroupPosterior, cols: &[(usize, String)]) -> NamedMatrix {
    cols.iter()
        .map(|(a, na)| {
            let row = cols
                .iter()
                .map(|(b, nb)| (nb.clone(), g.sampled.covariance[*a][*b]))
                .collect();
            (na.clone(), row)
        })
        .collect()
}

impl PosteriorRecord {
    pub fn new(p: &ExperimentPosterior) -> Self {
        let s = &p.settings;
        let mut tires = BTreeMap::new();
        let mut shared = None;
        for g in &p.groups {
            let joint = g.name == "shared";
            for tire in &g.tires {
                let cols: Vec<(usize, String)> = tire_columns(g, tire)
                    .into_iter()
                    .filter(|(k, _)| !joint || g.entries[*k].tire.is_some())
                    .collect();
                let fit = p.fit.tires.iter().find(|t| &t.tire == tire);
                tires.insert(
                    tire.clone(),
                    PosteriorTireRecord {
                        params: cols
                            .iter()
                            .map(|(k, n)| (n.clone(), param_record(g, *k, fit_row(p, tire, n))))
                            .collect(),
                        covariance: covariance(g, &cols),
                        fit_reduced_chi2: fit
                            .and_then(|f| f.uncertainty.as_ref())
                            .and_then(|u| finite(u.reduced_chi2)),
                        describes_data: fit.is_some_and(crate::calibrate::quality::describes_data),
                        fit_warnings: fit
                            .map(crate::calibrate::quality::warnings)
                            .unwrap_or_default(),
                        sampled_with: joint.then(|| "shared".to_string()),
                        run: (!joint).then(|| RunRecord::new(g)),
                    },
                );
            }
            if joint {
                let cols: Vec<(usize, String)> = g
                    .names
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| g.entries[*k].tire.is_none())
                    .map(|(k, n)| (k, n.clone()))
                    .collect();
                let sh_rows = p.fit.shared.as_ref().map(|sh| &sh.rows);
                let all: Vec<(usize, String)> = g.names.iter().cloned().enumerate().collect();
                shared = Some(PosteriorSharedRecord {
                    params: cols
                        .iter()
                        .map(|(k, n)| {
                            let row = sh_rows.and_then(|rows| rows.iter().find(|r| r.name() == n));
                            (n.clone(), param_record(g, *k, row))
                        })
                        .collect(),
                    joint_vector: g.names.clone(),
                    covariance: covariance(g, &all),
                    run: RunRecord::new(g),
                });
            }
        }
        PosteriorRecord {
            header: Header::new(&p.fit),
            likelihood: likelihood_text(p),
            prior: "per input under params.*.prior: flat in the fitted coordinate over the bounds (log-uniform for log-space inputs) unless the experiment gives a prior".to_string(),
            sampler: SamplerRecord {
                method: format!("affine-invariant ensemble sampler, stretch move a = 2 (docs/formats.md, `[posterior]`), the walkers in {ENSEMBLES} independent ensembles, started in a ball around the fit's optimum (0.1 × its standard errors, reflected into the bounds)"),
                walkers: s.walkers,
                steps: s.steps,
                burn_in: s.burn_in,
                thin: s.thin,
                seed: s.seed,
                until_ess: s.until_ess,
                max_steps: s.max_steps,
                noise: s.noise.name().to_string(),
                ess: "walkers × kept draws / τ, τ the integrated autocorrelation time of the walker-averaged autocorrelation (Sokal's window, c = 5)".to_string(),
                rhat: format!("rank-normalised split-R̂ between the {ENSEMBLES} ensembles, each ensemble's walkers pooled per half (docs/formats.md, `[posterior]`)"),
            },
            tires,
            shared,
            inputs_sha256: BTreeMap::new(),
        }
    }

    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }
}
