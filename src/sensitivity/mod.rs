//! Sensitivity analysis of the model's outputs to its inputs, per tire.
//!
//! Global: Sobol first-order and total indices ([`sobol`]) and Morris elementary
//! effects ([`morris`]); local: elasticities ∂ln y/∂ln θ at the base inputs (central
//! differences, h = 1e-3 relative) and one-at-a-time curves over each range. The
//! model of a study is the forward model on the chosen tests of a tire's campaign
//! (the temperature stage cached per test unless a thermal input is varied); each
//! output is the mean over those tests. The Sobol evaluations can be split into
//! shards (`--shard i/n`) and merged (`--merge`), with the same result as one run.

pub mod morris;
pub mod shard;
pub mod sobol;

use crate::calibrate::fit::{campaign_tires, load_campaigns, prepare};
use crate::calibrate::problem::{ParameterSet, TireProblem};
use crate::calibrate::CalibrationError;
use crate::io::experiment::{Experiment, Output, Parameter, Range, Scope, SensitivitySpec};
use crate::model::inputs::{Param, Transform};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One tire's study: the model, the inputs' ranges and base values.
pub struct Study {
    pub tire: String,
    pub problem: TireProblem,
    /// (param, lo, hi, log, base) per input, SI
    pub ranges: Vec<(Param, f64, f64, bool, f64)>,
    pub outputs: Vec<Output>,
}

impl Study {
    /// The input values at a unit-cube point.
    pub fn at_unit(&self, u: &[f64]) -> Vec<f64> {
        self.ranges
            .iter()
            .zip(u)
            .map(|(&(_, lo, hi, log, _), &x)| {
                if log {
                    (lo.ln() + x * (hi.ln() - lo.ln())).exp()
                } else {
                    lo + x * (hi - lo)
                }
            })
            .collect()
    }

    /// The outputs at input values θ (NaN for a model error).
    pub fn eval(&self, theta: &[f64]) -> Vec<f64> {
        let z: Vec<f64> = self
            .problem
            .free
            .iter()
            .zip(theta)
            .map(|(f, &t)| f.transform.to_internal(t))
            .collect();
        let Ok(os) = self.problem.outcomes(&z) else {
            return vec![f64::NAN; self.outputs.len()];
        };
        let n = os.len() as f64;
        let mean_of = |v: Vec<f64>| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        self.outputs
            .iter()
            .map(|o| match o {
                Output::MuTotal => os.iter().map(|x| x.mu_total).sum::<f64>() / n,
                Output::MuVisc => mean_of(os.iter().filter_map(|x| x.mu_visc).collect()),
                Output::MuDry => mean_of(os.iter().filter_map(|x| x.mu_dry).collect()),
                Output::WetFraction => os.iter().map(|x| x.wet_fraction).sum::<f64>() / n,
                Output::Force => {
                    let tests = self.problem.tests.iter().zip(&os);
                    tests
                        .map(|(t, o)| self.problem.force_pair(t, o, &z).0.abs() / t.load)
                        .sum::<f64>()
                        / n
                }
            })
            .collect()
    }
}

/// Builds the studies of an experiment's [sensitivity] table, one per tire.
pub fn studies(exp: &Experiment) -> Result<(Vec<Study>, SensitivitySpec), CalibrationError> {
    let file = exp.file.display().to_string();
    let spec = exp
        .sensitivity
        .clone()
        .ok_or_else(|| CalibrationError::Design {
            file: file.clone(),
            tire: "-".into(),
            message: "has no [sensitivity] table".into(),
        })?;
    let camps = load_campaigns(exp)?;
    let mut tires = campaign_tires(&camps);
    if let Some(t) = spec.tires.clone().or(exp.tires.clone()) {
        tires = t;
    }
    let fixed = exp.fixed_sets()?;
    let mut out = Vec::new();
    for tire in tires {
        let mut tests = prepare(exp, &camps, &tire, fixed.get(&tire))?.tests;
        if let Some(ids) = &spec.tests {
            let known: Vec<String> = tests.iter().map(|t| t.id.clone()).collect();
            for id in ids {
                let elsewhere = camps
                    .iter()
                    .flat_map(|c| c.tests.iter())
                    .any(|t| &t.id == id && t.tire != tire);
                if !known.contains(id) && !elsewhere {
                    return Err(CalibrationError::Design {
                        file,
                        tire,
                        message: format!("sensitivity.tests: no test `{id}`"),
                    });
                }
            }
            tests.retain(|t| ids.contains(&t.id));
        }
        if tests.is_empty() {
            return Err(CalibrationError::Design {
                file,
                tire,
                message: "sensitivity: no test of this tire selected".into(),
            });
        }
        // Base values: the fit's fixed values and starts, at the first test's rubber.
        let q = tests[0].inputs;
        let mut ranges = Vec::new();
        let mut free = Vec::new();
        for inp in &spec.inputs {
            let base = inp.param.get(&q);
            let (lo, hi) = match inp.range {
                Range::Absolute(a, b) => (a, b),
                Range::Relative(a, b) => (a * base, b * base),
            };
            crate::io::checks::range(inp.param, lo, hi).map_err(|why| {
                CalibrationError::Design {
                    file: file.clone(),
                    tire: tire.clone(),
                    message: format!("sensitivity.inputs.{why}"),
                }
            })?;
            ranges.push((inp.param, lo, hi, inp.log, base));
            free.push(Parameter {
                param: inp.param,
                init: Some(base),
                min: lo.max(f64::MIN_POSITIVE),
                max: hi,
                vary: true,
                transform: if inp.param.is_scale() && lo > 0.0 {
                    Transform::Log
                } else {
                    Transform::Linear
                },
                prior: None,
                scope: Scope::PerTire,
            });
        }
        let problem =
            TireProblem::new(tests, ParameterSet(free), exp.film).map_err(|(id, e)| {
                CalibrationError::Model {
                    context: format!("{file}: tire {tire}, test {id}"),
                    source: e,
                }
            })?;
        out.push(Study {
            tire,
            problem,
            ranges,
            outputs: spec.outputs.clone(),
        });
    }
    Ok((out, spec))
}

/// Evaluates Saltelli rows `rows` of a study; `done` counts evaluations.
pub fn sobol_rows(
    study: &Study,
    spec: &SensitivitySpec,
    rows: std::ops::Range<usize>,
    done: &AtomicUsize,
) -> Vec<Vec<f64>> {
    let k = study.ranges.len();
    let seed = spec.seed as u32;
    rows.into_par_iter()
        .map(|r| {
            let u = sobol::saltelli_point(r, spec.samples, k, seed);
            let y = study.eval(&study.at_unit(&u));
            done.fetch_add(1, Ordering::Relaxed);
            y
        })
        .collect()
}

/// Everything computed for one tire.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyResult {
    pub tire: String,
    /// Per output: Sobol indices
    pub sobol: Vec<sobol::SobolIndices>,
    /// Per output: (μ*, σ, μ) per input
    pub morris: Vec<Vec<(f64, f64, f64)>>,
    /// Per output: elasticity per input (None where the output is 0 at the base)
    pub elasticities: Vec<Vec<Option<f64>>>,
    /// Per input: (values, outputs at each value)
    pub curves: Vec<(Vec<f64>, Vec<Vec<f64>>)>,
    pub base_outputs: Vec<f64>,
    pub runs: usize,
}

/// The analysis from the Sobol outputs `y_rows` (all rows, in order) plus Morris,
/// elasticities and curves computed here.
pub fn analyse(study: &Study, spec: &SensitivitySpec, y_rows: &[Vec<f64>]) -> StudyResult {
    let k = study.ranges.len();
    let n_out = study.outputs.len();
    let sob: Vec<sobol::SobolIndices> = (0..n_out)
        .map(|o| {
            let y: Vec<f64> = y_rows.iter().map(|r| r[o]).collect();
            sobol::indices(&y, spec.samples, k, spec.bootstrap, spec.seed ^ 0xB007)
        })
        .collect();
    let traj = morris::trajectories(
        k,
        spec.morris_trajectories,
        spec.morris_levels,
        spec.seed ^ 0x40225,
    );
    let points: Vec<&Vec<f64>> = traj.iter().flat_map(|t| t.0.iter()).collect();
    let ym: Vec<Vec<f64>> = points
        .par_iter()
        .map(|u| study.eval(&study.at_unit(u)))
        .collect();
    let morris = (0..n_out)
        .map(|o| morris::effects(k, &traj, &ym.iter().map(|r| r[o]).collect::<Vec<_>>()))
        .collect();
    let base: Vec<f64> = study.ranges.iter().map(|r| r.4).collect();
    let y0 = study.eval(&base);
    let h = 1e-3;
    let mut elasticities = vec![vec![None; k]; n_out];
    for j in 0..k {
        let (mut up, mut dn) = (base.clone(), base.clone());
        up[j] *= 1.0 + h;
        dn[j] *= 1.0 - h;
        let (yu, yd) = (study.eval(&up), study.eval(&dn));
        for o in 0..n_out {
            if y0[o] != 0.0 && base[j] != 0.0 {
                elasticities[o][j] = Some((yu[o] - yd[o]) / (2.0 * h * y0[o]));
            }
        }
    }
    let curves = (0..k)
        .map(|j| {
            let (_, lo, hi, log, _) = study.ranges[j];
            let m = spec.curve_points;
            let xs: Vec<f64> = (0..m)
                .map(|i| {
                    let t = i as f64 / (m - 1) as f64;
                    if log {
                        (lo.ln() + t * (hi.ln() - lo.ln())).exp()
                    } else {
                        lo + t * (hi - lo)
                    }
                })
                .collect();
            let ys = xs
                .par_iter()
                .map(|&x| {
                    let mut th = base.clone();
                    th[j] = x;
                    study.eval(&th)
                })
                .collect();
            (xs, ys)
        })
        .collect();
    StudyResult {
        tire: study.tire.clone(),
        sobol: sob,
        morris,
        elasticities,
        curves,
        base_outputs: y0,
        runs: y_rows.len() + ym.len() + 2 * k + 1,
    }
}
