//! An experiment's posterior: the fit as `atiim fit` runs it, then per tire (or,
//! with shared inputs, once over the joint vector as the fit has it) the ensemble
//! from a ball around the fit's optimum — the outcome as a value
//! ([`ExperimentPosterior`]), which the report layer writes out.

use super::run::{sample_named, sample_problem, Sampled};
use super::settings::PosteriorSettings;
use super::PosteriorError;
use crate::calibrate::fit::{fit_experiment, ExperimentFit};
use crate::calibrate::problem::{JointEntry, JointProblem, ParameterSet, TireProblem};
use crate::calibrate::uncertainty::Uncertainty;
use crate::calibrate::Experiment;
use crate::model::inputs::Transform;

/// One sampled set: a tire's own inputs, or the joint vector of a shared fit.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupPosterior {
    /// The tire, or `shared` for the joint vector
    pub name: String,
    /// The tires whose data it samples
    pub tires: Vec<String>,
    /// The entries: one tire's inputs, or the joint vector's (shared and own)
    pub entries: Vec<JointEntry>,
    /// Entry names: `f`, or in the joint vector `f` (shared) and `B.d` (tire B's own)
    pub names: Vec<String>,
    pub free: ParameterSet,
    pub sampled: Sampled,
}

/// The whole experiment's posterior, with the fit it started from.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentPosterior {
    pub fit: ExperimentFit,
    pub settings: PosteriorSettings,
    pub groups: Vec<GroupPosterior>,
}

/// The fit's standard errors in the fitted coordinates.
fn stderr_z(free: &ParameterSet, u: Option<&Uncertainty>) -> Vec<Option<f64>> {
    free.iter()
        .enumerate()
        .map(|(k, f)| {
            let p = u?.params.get(k)?;
            let s = p.stderr?;
            Some(match f.transform {
                Transform::Log => s / p.value,
                Transform::Linear => s,
            })
        })
        .collect()
}

/// A seed per sampled set (the run's seed for the first).
fn group_seed(seed: u64, g: usize) -> u64 {
    seed.wrapping_add((g as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

/// Fits the experiment, then samples each tire's posterior (or the joint one).
/// `progress` hears (set, stage) messages (the fit's, then `sampling` and
/// `sampled` per set); `steps` hears each step run.
pub fn posterior_experiment(
    exp: &Experiment,
    settings: &PosteriorSettings,
    progress: &(dyn Fn(&str, &str) + Sync),
    steps: &(dyn Fn(&str, usize) + Sync),
) -> Result<ExperimentPosterior, PosteriorError> {
    let fit = fit_experiment(exp, progress)?;
    posterior_of_fit(exp, fit, settings, progress, steps)
}

/// As [`posterior_experiment`], from a fit of `exp` already made (its problems
/// kept): what builds on a fit of its own (`atiim predict`) samples that fit.
pub fn posterior_of_fit(
    exp: &Experiment,
    fit: ExperimentFit,
    settings: &PosteriorSettings,
    progress: &(dyn Fn(&str, &str) + Sync),
    steps: &(dyn Fn(&str, usize) + Sync),
) -> Result<ExperimentPosterior, PosteriorError> {
    let file = exp.file.display().to_string();
    // The problems the fit ran on (campaigns read and thermal stages computed once).
    let no_problem = |tire: &str| PosteriorError::Fit {
        file: file.clone(),
        tire: tire.to_string(),
        reason: "the fit kept no problem to sample".to_string(),
    };
    for tf in &fit.tires {
        if !tf.best_run().cost.is_finite() || tf.status.name() == "failed" {
            return Err(PosteriorError::Fit {
                file: file.clone(),
                tire: tf.tire.clone(),
                reason: tf.status.reason().unwrap_or("failed").to_string(),
            });
        }
    }
    let tires: Vec<String> = fit.tires.iter().map(|t| t.tire.clone()).collect();
    let mut groups = Vec::new();
    match &fit.shared {
        Some(sh) => {
            let joint: &JointProblem = fit.joint.as_deref().ok_or_else(|| no_problem("shared"))?;
            let name = "shared".to_string();
            progress(&name, "sampling the joint vector");
            let z = &sh.runs[sh.best].z;
            let sampled = sample_named(
                joint,
                &joint.free,
                &sh.names,
                exp.fit.loss,
                z,
                &stderr_z(&joint.free, sh.uncertainty.as_ref()),
                settings,
                group_seed(settings.seed, 0),
                &|s, msg| {
                    if msg.is_empty() {
                        steps(&name, s)
                    } else {
                        progress(&name, msg)
                    }
                },
            )?;
            progress(&name, "sampled");
            groups.push(GroupPosterior {
                name: name.clone(),
                tires: tires.clone(),
                entries: sh.entries.clone(),
                names: sh.names.clone(),
                free: joint.free.clone(),
                sampled,
            });
        }
        None => {
            for (g, tf) in fit.tires.iter().enumerate() {
                let problem: &TireProblem =
                    tf.problem.as_deref().ok_or_else(|| no_problem(&tf.tire))?;
                progress(&tf.tire, "sampling");
                let sampled = sample_problem(
                    problem,
                    &problem.free,
                    exp.fit.loss,
                    &tf.best_run().z,
                    &stderr_z(&problem.free, tf.uncertainty.as_ref()),
                    settings,
                    group_seed(settings.seed, g),
                    &|s, msg| {
                        if msg.is_empty() {
                            steps(&tf.tire, s)
                        } else {
                            progress(&tf.tire, msg)
                        }
                    },
                )?;
                groups.push(GroupPosterior {
                    name: tf.tire.clone(),
                    tires: vec![tf.tire.clone()],
                    entries: problem
                        .free
                        .iter()
                        .map(|f| JointEntry {
                            tire: Some(tf.tire.clone()),
                            param: f.param,
                        })
                        .collect(),
                    names: problem
                        .free
                        .iter()
                        .map(|f| f.param.name().to_string())
                        .collect(),
                    free: problem.free.clone(),
                    sampled,
                });
                progress(&tf.tire, "sampled");
            }
        }
    }
    Ok(ExperimentPosterior {
        fit,
        settings: settings.clone(),
        groups,
    })
}
