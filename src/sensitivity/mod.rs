//! Sensitivity analysis of the model's outputs to its inputs, per tire.
//!
//! Global: Sobol first-order and total indices ([`sobol`]; R independent
//! Owen-scrambled designs with Student-t intervals, or one design with a percentile
//! bootstrap) and Morris elementary effects ([`morris`]); local: elasticities
//! ∂ln y/∂ln θ at the base inputs (central differences with two steps, to flag
//! outputs that are not smooth in an input), the end-to-end change over each range
//! and one-at-a-time curves over it. The model of a study is the forward model on
//! the chosen tests of a tire's campaign (the temperature stage cached per test
//! unless a thermal input is varied); each output is the mean over those tests.
//! Each test keeps its own inputs (a compound's properties at its own tread
//! temperature): a relative range (`rel`) scales each test's own value, an absolute
//! one sets every test to the same value. The Sobol evaluations can be split into
//! shards (`--shard i/n`) and merged (`--merge`), with the same result as one run.

pub mod conclusions;
pub mod morris;
pub mod settings;
pub mod shard;
pub mod sobol;

use crate::calibrate::fit::{campaign_tires, load_campaigns, prepare};
use crate::calibrate::problem::{ParameterSet, TireProblem};
use crate::calibrate::CalibrationError;
use crate::calibrate::Experiment;
use crate::model::inputs::{Param, Transform};
use crate::parameters::{Parameter, Scope};
use rayon::prelude::*;
use settings::{Output, Range, SensitivitySettings, SobolInterval};
use std::sync::atomic::{AtomicUsize, Ordering};

/// One input of a study: the range of its sampled coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyInput {
    pub param: Param,
    /// The coordinate's range: a factor on each test's own value (`relative`, from
    /// `rel = [lo, hi]`), or the value itself in SI (`min`, `max`)
    pub lo: f64,
    pub hi: f64,
    /// Sampled uniformly in ln x
    pub log: bool,
    pub relative: bool,
}

/// Where one evaluation puts an input in every test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setting {
    /// This factor times each test's own value (1: the base)
    Scale(f64),
    /// This value in every test, SI
    Value(f64),
}

/// One tire's study: the model on its chosen tests, the inputs' ranges and each
/// test's own values.
pub struct Study {
    pub tire: String,
    pub inputs: Vec<StudyInput>,
    pub outputs: Vec<Output>,
    pub test_ids: Vec<String>,
    /// own[t][j]: test t's own value of input j (SI), from the fit's fixed values,
    /// starts and the compound at the test's tread temperature
    pub own: Vec<Vec<f64>>,
    /// One single-test problem per test, so that a relative input scales each
    /// test's own value
    problems: Vec<TireProblem>,
}

impl Study {
    /// The coordinates of a unit-cube point.
    pub fn coordinates(&self, u: &[f64]) -> Vec<f64> {
        self.inputs
            .iter()
            .zip(u)
            .map(|(inp, &x)| {
                if inp.log {
                    (inp.lo.ln() + x * (inp.hi.ln() - inp.lo.ln())).exp()
                } else {
                    inp.lo + x * (inp.hi - inp.lo)
                }
            })
            .collect()
    }

    /// The setting of input j at coordinate x.
    pub fn setting(&self, j: usize, x: f64) -> Setting {
        if self.inputs[j].relative {
            Setting::Scale(x)
        } else {
            Setting::Value(x)
        }
    }

    /// The settings at a unit-cube point.
    pub fn at_unit(&self, u: &[f64]) -> Vec<Setting> {
        self.coordinates(u)
            .into_iter()
            .enumerate()
            .map(|(j, x)| self.setting(j, x))
            .collect()
    }

    /// Every input at each test's own value.
    pub fn base(&self) -> Vec<Setting> {
        vec![Setting::Scale(1.0); self.inputs.len()]
    }

    /// The first chosen test, as prepared (its inputs name the model variant).
    pub fn first_test(&self) -> Option<&crate::resolve::PreparedTest> {
        self.problems.first().and_then(|p| p.tests.first())
    }

    /// The tests' own values of input j: (min, max) over the tests.
    pub fn own_range(&self, j: usize) -> (f64, f64) {
        self.own
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), o| {
                (a.min(o[j]), b.max(o[j]))
            })
    }

    /// Each test's own outputs at the given settings (None where an output is
    /// undefined for the test: μ_visc or μ_dry without such cells); None for a model
    /// error.
    pub fn eval_tests(&self, at: &[Setting]) -> Option<Vec<Vec<Option<f64>>>> {
        let mut out = Vec::with_capacity(self.problems.len());
        for (problem, own) in self.problems.iter().zip(&self.own) {
            let z = self.z_of(problem, own, at);
            let mut o = problem.outcomes(&z).ok().filter(|o| o.len() == 1)?;
            let (o, t) = (o.remove(0), &problem.tests[0]);
            let fx = problem.force_pair(t, &o, &z).0.abs() / t.load;
            out.push(
                self.outputs
                    .iter()
                    .map(|k| match k {
                        Output::MuTotal => Some(o.mu_total),
                        Output::MuVisc => o.mu_visc,
                        Output::MuDry => o.mu_dry,
                        Output::WetFraction => Some(o.wet_fraction),
                        Output::Force => Some(fx),
                    })
                    .collect(),
            );
        }
        Some(out)
    }

    /// The fitted coordinates of one test's problem at the settings.
    fn z_of(&self, problem: &TireProblem, own: &[f64], at: &[Setting]) -> Vec<f64> {
        problem
            .free
            .iter()
            .zip(at.iter().zip(own))
            .map(|(f, (s, &o))| {
                f.transform.to_internal(match *s {
                    Setting::Scale(m) => m * o,
                    Setting::Value(v) => v,
                })
            })
            .collect()
    }

    /// The outputs at the given settings (NaN for a model error): the means over
    /// the tests of [`Study::eval_tests`] (μ_visc and μ_dry over the tests that have
    /// them, 0 where none has).
    pub fn eval(&self, at: &[Setting]) -> Vec<f64> {
        match self.eval_tests(at) {
            Some(tests) => self.means(&tests),
            None => vec![f64::NAN; self.outputs.len()],
        }
    }

    /// The means over the tests of each test's outputs ([`Study::eval`]).
    fn means(&self, tests: &[Vec<Option<f64>>]) -> Vec<f64> {
        let n = tests.len() as f64;
        self.outputs
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let v: Vec<f64> = tests.iter().filter_map(|t| t[k]).collect();
                match o {
                    Output::MuVisc | Output::MuDry if v.is_empty() => 0.0,
                    Output::MuVisc | Output::MuDry => v.iter().sum::<f64>() / v.len() as f64,
                    _ => v.iter().sum::<f64>() / n,
                }
            })
            .collect()
    }
}

/// Builds the studies of an experiment's [sensitivity] table, one per tire.
pub fn studies(exp: &Experiment) -> Result<(Vec<Study>, SensitivitySettings), CalibrationError> {
    let spec = SensitivitySettings::read(exp)?.ok_or_else(|| CalibrationError::Design {
        file: exp.file.display().to_string(),
        tire: "-".into(),
        message: "has no [sensitivity] table".into(),
    })?;
    studies_with(exp, spec)
}

/// The studies of `spec` (an experiment's table, or one changed by the caller) on
/// the experiment's campaigns, one per tire.
pub fn studies_with(
    exp: &Experiment,
    spec: SensitivitySettings,
) -> Result<(Vec<Study>, SensitivitySettings), CalibrationError> {
    let file = exp.file.display().to_string();
    let camps = load_campaigns(exp)?;
    let mut tires = campaign_tires(&camps);
    if let Some(t) = spec.tires.clone().or(exp.tires.clone()) {
        tires = t;
    }
    let fixed = exp.fixed_sets_for(&tires)?;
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
        // Each test keeps its own values (the fit's fixed values and starts, the
        // compound at its tread temperature); a relative range scales them.
        let own: Vec<Vec<f64>> = tests
            .iter()
            .map(|t| spec.inputs.iter().map(|i| i.param.get(&t.inputs)).collect())
            .collect();
        let inputs: Vec<StudyInput> = spec
            .inputs
            .iter()
            .map(|inp| {
                let (lo, hi, relative) = match inp.range {
                    Range::Absolute(a, b) => (a, b, false),
                    Range::Relative(a, b) => (a, b, true),
                };
                StudyInput {
                    param: inp.param,
                    lo,
                    hi,
                    log: inp.log,
                    relative,
                }
            })
            .collect();
        let test_ids: Vec<String> = tests.iter().map(|t| t.id.clone()).collect();
        let mut problems = Vec::with_capacity(tests.len());
        for (t, own_t) in tests.into_iter().zip(&own) {
            let mut free = Vec::new();
            for (inp, &base) in inputs.iter().zip(own_t) {
                let (lo, hi) = if inp.relative {
                    (inp.lo * base, inp.hi * base)
                } else {
                    (inp.lo, inp.hi)
                };
                crate::io::checks::range(inp.param, lo, hi).map_err(|why| {
                    CalibrationError::Design {
                        file: file.clone(),
                        tire: tire.clone(),
                        message: format!("sensitivity.inputs.{why} (test {})", t.id),
                    }
                })?;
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
            let id = t.id.clone();
            problems.push(
                TireProblem::new(vec![t], ParameterSet(free), exp.film).map_err(|(_, e)| {
                    CalibrationError::Model {
                        context: format!("{file}: tire {tire}, test {id}"),
                        source: e,
                    }
                })?,
            );
        }
        out.push(Study {
            tire,
            inputs,
            outputs: spec.outputs.clone(),
            test_ids,
            own,
            problems,
        });
    }
    Ok((out, spec))
}

/// Evaluates rows `rows` of a study's Sobol designs (replicate after replicate); `done` counts evaluations.
pub fn sobol_rows(
    study: &Study,
    spec: &SensitivitySettings,
    rows: std::ops::Range<usize>,
    done: &AtomicUsize,
) -> Vec<Vec<f64>> {
    let k = study.inputs.len();
    let bootstrap = spec.interval == SobolInterval::Bootstrap;
    rows.into_par_iter()
        .map(|r| {
            let u = sobol::design_point(r, spec.samples, k, spec.seed, bootstrap);
            let y = study.eval(&study.at_unit(&u));
            done.fetch_add(1, Ordering::Relaxed);
            y
        })
        .collect()
}

/// The relative steps of the two elasticities and the tolerance within which they
/// must agree for the output to count as smooth in the input: |e₁ − e₂| ≤
/// SMOOTH_ABS + SMOOTH_REL · max(|e₁|, |e₂|). For a smooth output the two central
/// differences differ by O(h₂²) — below 1e-3 relative for a power law of exponent
/// up to 3 — so a larger difference means a step or kink (a cell changing between
/// wet and dry) within ±h₂ of the base.
pub const STEP_SMALL: f64 = 1e-3;
pub const STEP_LARGE: f64 = 2e-2;
pub const SMOOTH_ABS: f64 = 0.01;
pub const SMOOTH_REL: f64 = 0.05;

/// Whether elasticities e₁ (step h₁) and e₂ (step h₂) agree within the tolerance.
pub fn is_smooth(e1: f64, e2: f64) -> bool {
    (e1 - e2).abs() <= SMOOTH_ABS + SMOOTH_REL * e1.abs().max(e2.abs())
}

/// Local and end-to-end effect of one input on one output, others at base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalEffect {
    /// ∂ln y/∂ln θ by central differences with h = STEP_SMALL and STEP_LARGE
    /// (None where the output is 0 at the base or the input 0 in every test)
    pub elasticity: Option<f64>,
    pub elasticity_large: Option<f64>,
    /// The two elasticities agree within the tolerance (None without them)
    pub smooth: Option<bool>,
    /// y at the top of the range − y at the bottom
    pub range_change: f64,
    /// The average elasticity over the range: (Δy/y₀)/(Δθ/θ₀), θ₀ the base value
    /// (for an absolute range, only where every test has the same value)
    pub range_elasticity: Option<f64>,
}

/// The step of the bottom line: +10 % of an input, the question a tire engineer
/// asks ("+10 % E → −3 % μ_total").
pub const BOTTOM_LINE_STEP: f64 = 0.10;

/// The change of one output for +10 % of one input (every test's own value × 1.1,
/// the others at base), in percent of the output at base — a finite change, so no
/// derivative's step size enters it — with its spread over the study's tests and
/// the check of its linearity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PercentChange {
    /// 100 (y(+10 %)/y₀ − 1), y the mean over the tests
    pub plus: f64,
    /// The same for −10 %
    pub minus: f64,
    /// The smallest and largest of the tests' own changes for +10 % (where the
    /// output is defined and non-zero in the test)
    pub tests: Option<(f64, f64)>,
    /// Twice the change for +5 %: near `plus` where the output is linear in the
    /// input over the step
    pub twice_half: f64,
}

impl PercentChange {
    /// Whether the output is smooth over the step: +10 % gives twice +5 % within
    /// 0.2 point and 15 % (a smooth output's curvature leaves them a few percent
    /// apart, 1/θ's 9.1 against 9.5; a wet/dry step inside the step does not).
    pub fn smooth(&self) -> bool {
        (self.plus - self.twice_half).abs()
            <= 0.2 + 0.15 * self.plus.abs().max(self.twice_half.abs())
    }
}

/// Everything computed for one tire.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyResult {
    pub tire: String,
    /// Per output: Sobol indices
    pub sobol: Vec<sobol::SobolIndices>,
    /// Per output: (μ*, σ, μ) per input
    pub morris: Vec<Vec<(f64, f64, f64)>>,
    /// Per output: local and end-to-end effect per input
    pub local: Vec<Vec<LocalEffect>>,
    /// Per input: (coordinates, outputs at each)
    pub curves: Vec<(Vec<f64>, Vec<Vec<f64>>)>,
    pub base_outputs: Vec<f64>,
    /// Per output, per input: the change for +10 % ([`PercentChange`]); None where
    /// the output is 0 at base or the input's range is absolute
    pub plus10: Vec<Vec<Option<PercentChange>>>,
    pub runs: usize,
}

/// One input's evaluations for the bottom line: the mean outputs at +10 %, −10 %
/// and +5 %, and each test's outputs at +10 %.
type Stepped = (Vec<f64>, Vec<f64>, Vec<f64>, Option<Vec<Vec<Option<f64>>>>);

/// The bottom line's changes of every output for ±10 % of each relative input.
fn percent_changes(study: &Study, y0: &[f64]) -> (Vec<Vec<Option<PercentChange>>>, usize) {
    let k = study.inputs.len();
    let n_out = study.outputs.len();
    let base = study.base();
    let t0 = study.eval_tests(&base);
    let per_input: Vec<Option<Stepped>> = (0..k)
        .into_par_iter()
        .map(|j| {
            if !study.inputs[j].relative {
                return None;
            }
            let at = |m: f64| {
                let mut a = base.clone();
                a[j] = Setting::Scale(m);
                a
            };
            // the +10 % point once: its means from its tests' outputs
            let tests_up = study.eval_tests(&at(1.0 + BOTTOM_LINE_STEP));
            let up = tests_up
                .as_ref()
                .map_or_else(|| vec![f64::NAN; n_out], |t| study.means(t));
            Some((
                up,
                study.eval(&at(1.0 - BOTTOM_LINE_STEP)),
                study.eval(&at(1.0 + 0.5 * BOTTOM_LINE_STEP)),
                tests_up,
            ))
        })
        .collect();
    let runs = per_input.iter().flatten().count() * 3 + 1;
    let pc = |y: f64, y0: f64| 100.0 * (y / y0 - 1.0);
    let table = (0..n_out)
        .map(|o| {
            (0..k)
                .map(|j| {
                    let (up, dn, half, tests_up) = per_input[j].as_ref()?;
                    if y0[o] == 0.0 || !y0[o].is_finite() {
                        return None;
                    }
                    let spread = match (t0.as_ref(), tests_up.as_ref()) {
                        (Some(a), Some(b)) => {
                            let v: Vec<f64> = a
                                .iter()
                                .zip(b)
                                .filter_map(|(x, y)| match (x[o], y[o]) {
                                    (Some(x), Some(y)) if x != 0.0 => Some(pc(y, x)),
                                    _ => None,
                                })
                                .collect();
                            (!v.is_empty()).then(|| {
                                v.iter()
                                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                                        (a.min(x), b.max(x))
                                    })
                            })
                        }
                        _ => None,
                    };
                    Some(PercentChange {
                        plus: pc(up[o], y0[o]),
                        minus: pc(dn[o], y0[o]),
                        tests: spread,
                        twice_half: 2.0 * pc(half[o], y0[o]),
                    })
                })
                .collect()
        })
        .collect();
    (table, runs)
}

/// The analysis from the Sobol outputs `y_rows` (all rows, in order) plus Morris,
/// elasticities and curves computed here.
pub fn analyse(study: &Study, spec: &SensitivitySettings, y_rows: &[Vec<f64>]) -> StudyResult {
    let k = study.inputs.len();
    let n_out = study.outputs.len();
    let sob: Vec<sobol::SobolIndices> = (0..n_out)
        .map(|o| {
            let y: Vec<f64> = y_rows.iter().map(|r| r[o]).collect();
            match spec.interval {
                SobolInterval::Replicates => {
                    sobol::indices_replicates(&y, spec.samples, k, spec.replicates)
                }
                SobolInterval::Bootstrap => {
                    sobol::indices(&y, spec.samples, k, spec.bootstrap, spec.seed ^ 0xB007)
                }
            }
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
    let base = study.base();
    let y0 = study.eval(&base);
    // Elasticities: every test's own value scaled by 1 ± h.
    let elasticities = |h: f64| -> Vec<Vec<f64>> {
        (0..k)
            .into_par_iter()
            .map(|j| {
                let (mut up, mut dn) = (base.clone(), base.clone());
                up[j] = Setting::Scale(1.0 + h);
                dn[j] = Setting::Scale(1.0 - h);
                let (yu, yd) = (study.eval(&up), study.eval(&dn));
                (0..n_out)
                    .map(|o| (yu[o] - yd[o]) / (2.0 * h * y0[o]))
                    .collect()
            })
            .collect()
    };
    let (e_small, e_large) = (elasticities(STEP_SMALL), elasticities(STEP_LARGE));
    let curves: Vec<(Vec<f64>, Vec<Vec<f64>>)> = (0..k)
        .map(|j| {
            let inp = study.inputs[j];
            let m = spec.curve_points;
            let xs: Vec<f64> = (0..m)
                .map(|i| {
                    let t = i as f64 / (m - 1) as f64;
                    if inp.log {
                        (inp.lo.ln() + t * (inp.hi.ln() - inp.lo.ln())).exp()
                    } else {
                        inp.lo + t * (inp.hi - inp.lo)
                    }
                })
                .collect();
            let ys = xs
                .par_iter()
                .map(|&x| {
                    let mut th = base.clone();
                    th[j] = study.setting(j, x);
                    study.eval(&th)
                })
                .collect();
            (xs, ys)
        })
        .collect();
    let local = (0..n_out)
        .map(|o| {
            (0..k)
                .map(|j| {
                    let inp = study.inputs[j];
                    let (own_lo, own_hi) = study.own_range(j);
                    let defined = y0[o] != 0.0 && (own_lo != 0.0 || own_hi != 0.0);
                    let (e1, e2) = if defined {
                        (Some(e_small[j][o]), Some(e_large[j][o]))
                    } else {
                        (None, None)
                    };
                    let ys = &curves[j].1;
                    let range_change = ys[ys.len() - 1][o] - ys[0][o];
                    // Δθ/θ₀: the factor's span, or the span over the tests' common value.
                    let rel_span = if inp.relative {
                        Some(inp.hi - inp.lo)
                    } else if own_lo == own_hi && own_lo != 0.0 {
                        Some((inp.hi - inp.lo) / own_lo)
                    } else {
                        None
                    };
                    LocalEffect {
                        elasticity: e1,
                        elasticity_large: e2,
                        smooth: e1.zip(e2).map(|(a, b)| is_smooth(a, b)),
                        range_change,
                        range_elasticity: rel_span
                            .filter(|_| y0[o] != 0.0)
                            .map(|d| range_change / y0[o] / d),
                    }
                })
                .collect()
        })
        .collect();
    let curve_runs: usize = curves.iter().map(|c| c.0.len()).sum();
    let (plus10, pc_runs) = percent_changes(study, &y0);
    StudyResult {
        tire: study.tire.clone(),
        sobol: sob,
        morris,
        local,
        curves,
        base_outputs: y0,
        plus10,
        runs: y_rows.len() + ym.len() + 4 * k + 1 + curve_runs + pc_runs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn elasticity(f: impl Fn(f64) -> f64, h: f64) -> f64 {
        (f(1.0 + h) - f(1.0 - h)) / (2.0 * h * f(1.0))
    }

    #[test]
    fn smooth_outputs_pass_and_steps_are_flagged() {
        // y = θ^a: e(h) = a + O(h²) at both steps (a = 3: e(h) = 3 + h² exactly).
        for a in [-3.0, -1.0, -0.2, 0.5, 2.0, 3.0] {
            let f = |t: f64| t.powf(a);
            let (e1, e2) = (elasticity(f, STEP_SMALL), elasticity(f, STEP_LARGE));
            assert!(is_smooth(e1, e2), "a = {a}: {e1} {e2}");
        }
        // A smooth decline with a 1 % step up at θ = 1.01 θ₀ (cells turning wet, as
        // μ_total against c_p): h₁ sees only the decline (−0.2), h₂ the step
        // ((−0.2·0.04 + 0.01)/0.04 ≈ +0.05).
        let f = |t: f64| t.powf(-0.2) + if t > 1.01 { 0.01 } else { 0.0 };
        let (e1, e2) = (elasticity(f, STEP_SMALL), elasticity(f, STEP_LARGE));
        assert!(
            (e1 + 0.2).abs() < 1e-3 && (e2 - 0.05).abs() < 2e-3,
            "{e1} {e2}"
        );
        assert!(!is_smooth(e1, e2));
    }
}
