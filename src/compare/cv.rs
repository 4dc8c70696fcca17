//! Leave-one-condition-out cross-validation.
//!
//! A condition group is the tests at one set-point ([`crate::io::conditions`]: load,
//! speed, inflation and temperatures within the default tolerances, or one
//! `condition` label; the fit report's panels group the same way). For each
//! group the fit is made again without it — the experiment's own starts, bounds,
//! loss and solver settings, so no value learnt from the held-out group enters its
//! refit — and predicts the held-out tests: their weighted errors
//! e = (predicted − measured)/σ over every data row (forces and thermocouples). The
//! error of the model is
//!
//! ```text
//! cv_rms = sqrt( Σ_groups Σ_held-out rows e² / N )     N: all held-out rows
//! ```
//!
//! so that each data row is predicted exactly once, by a fit that did not see it.
//! The refits run in parallel (rayon); each is the deterministic multistart of the
//! fit, so the numbers do not depend on the thread count.
//!
//! Each refit also starts from the full fit's optimum (a warm start, after the
//! experiment's own starts). The refit's optimum is the training data's alone — the
//! start only helps the solver reach it: a misfitting model (the direct observation
//! on a rig's brush-shaped forces) crawls from the experiment's starts and stops at
//! `max_iterations`, and a refit that does not converge predicts nothing. Where the
//! training cost has several minima the warm start may pick the one nearest the full
//! fit's; the experiment's starts still compete, and the lowest cost wins.
//!
//! Each refit trains with the fit's σ: under `[fit] repeatability = "auto"` they hold
//! the between-run scatter estimated from the replicates of every group, the held-out
//! one included (one group of many; re-estimating it per refit would double the
//! refits' cost). The held-out errors e are weighted by the comparison's yardstick σ
//! (one σ per row for every compared experiment: [`super::Yardstick`]), so that no
//! experiment earns smaller errors by widening its own σ.

use crate::calibrate::lm::LmSettings;
use crate::calibrate::problem::{JointProblem, Residuals, TireProblem};
use crate::calibrate::Experiment;
use crate::io::conditions::{ConditionGroups, GroupSettings, Item, SetPoint};
use crate::resolve::PreparedTest;
use rayon::prelude::*;

/// One condition group ([`crate::io::conditions`]: the tests at one set-point,
/// within the default tolerances, or sharing a `condition` label), by its nominal
/// values.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// F_z, N (nominal)
    pub load: f64,
    /// m/s (nominal)
    pub speed: f64,
    /// °C (nominal)
    pub ice_temp_c: f64,
    /// As the reports caption it: "4 kN, 0.06 m/s, −0.2 °C ice"
    pub title: String,
    /// Its tests' ids
    pub tests: Vec<String>,
}

impl Group {
    /// Whether `t` is one of its tests.
    pub fn holds(&self, t: &PreparedTest) -> bool {
        self.tests.contains(&t.id)
    }

    /// As the reports caption it: "4 kN, 0.06 m/s, −0.2 °C ice".
    pub fn label(&self) -> String {
        self.title.clone()
    }

    /// Sort key: speed, then load, then ice temperature.
    fn order(&self, other: &Group) -> std::cmp::Ordering {
        (self.speed, self.load, self.ice_temp_c)
            .partial_cmp(&(other.speed, other.load, other.ice_temp_c))
            .unwrap_or(std::cmp::Ordering::Equal)
    }
}

/// The condition groups of these tests (of `exp`'s campaigns), sorted by nominal
/// speed, load, ice temperature. `across_tires`: one group holds the tests of every
/// tire at one set-point (a joint fit's hold-out), else groups are per tire. Where
/// the campaigns do not load (or lack a test), the tests are grouped by their own
/// load, speed and ice temperature within the default tolerances.
pub fn groups<'a>(
    exp: &Experiment,
    tests: impl IntoIterator<Item = &'a PreparedTest>,
    across_tires: bool,
) -> Vec<Group> {
    let tests: Vec<&PreparedTest> = tests.into_iter().collect();
    let camps: Option<Vec<crate::io::campaign::Campaign>> = exp
        .campaigns
        .iter()
        .map(|c| crate::io::campaign::load(c, false).0)
        .collect();
    let from_campaigns: Option<Vec<Item>> = camps.and_then(|camps| {
        let by_id: std::collections::HashMap<&str, &crate::io::campaign::TestPoint> = camps
            .iter()
            .flat_map(|c| c.tests.iter())
            .map(|t| (t.id.as_str(), t))
            .collect();
        tests
            .iter()
            .map(|t| by_id.get(t.id.as_str()).map(|tp| Item::of(tp)))
            .collect()
    });
    let mut items = from_campaigns.unwrap_or_else(|| {
        tests
            .iter()
            .map(|t| Item {
                id: t.id.clone(),
                tire: String::new(),
                label: None,
                measured: SetPoint {
                    load: t.load,
                    speed: t.op.speed,
                    // not known here: the same for every test
                    inflation: 1.0,
                    tire_temp_c: 0.0,
                    ice_temp_c: t.ice_temp_c,
                },
                nominal: Default::default(),
            })
            .collect()
    });
    if across_tires {
        for it in &mut items {
            it.tire.clear();
        }
    }
    // (a prepared test may come twice, as in a joint problem's tires: once each)
    let mut seen = std::collections::HashSet::new();
    items.retain(|it| seen.insert(it.id.clone()));
    let cg = ConditionGroups::new(&items, &GroupSettings::DEFAULT);
    let mut out: Vec<Group> = cg
        .groups
        .into_iter()
        .map(|g| Group {
            load: g.nominal.load,
            speed: g.nominal.speed,
            ice_temp_c: g.nominal.ice_temp_c,
            title: g.title,
            tests: g.tests,
        })
        .collect();
    out.sort_by(|a, b| a.order(b));
    out
}

/// One held-out group's prediction.
#[derive(Debug, Clone, PartialEq)]
pub struct Held {
    pub group: Group,
    /// Held-out data rows
    pub n_rows: usize,
    /// Σ e² over them (None when the refit failed)
    pub sum_sq: Option<f64>,
    /// Why there is no prediction
    pub failure: Option<String>,
    /// The refit's free inputs (SI): `d`, or `B.d` and `f` for a joint fit's own and
    /// shared inputs
    pub refit: Vec<(String, f64)>,
}

/// A cross-validation's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossValidation {
    pub held: Vec<Held>,
    /// sqrt(Σ e² / N); None when fewer than two groups or a refit failed
    pub rms: Option<f64>,
    /// Why there is no `rms`
    pub note: Option<String>,
}

impl CrossValidation {
    /// The RMS over every held-out row of `held`.
    pub fn from_held(held: Vec<Held>) -> CrossValidation {
        let mut note = None;
        if held.len() < 2 {
            note = Some(format!(
                "{} condition group(s): nothing to hold out that leaves data of the same kind",
                held.len()
            ));
        } else if let Some(h) = held.iter().find(|h| h.sum_sq.is_none()) {
            note = Some(format!(
                "the refit without {} has no prediction: {}",
                h.group.label(),
                h.failure.as_deref().unwrap_or("failed")
            ));
        }
        let n: usize = held.iter().map(|h| h.n_rows).sum();
        let rms = if note.is_none() && n > 0 {
            let s: f64 = held.iter().filter_map(|h| h.sum_sq).sum();
            Some((s / n as f64).sqrt())
        } else {
            None
        };
        CrossValidation { held, rms, note }
    }

    /// Rows predicted.
    pub fn n_rows(&self) -> usize {
        self.held.iter().map(|h| h.n_rows).sum()
    }
}

/// A tire's problem restricted to some of its tests (the free inputs as they are).
fn subset(p: &TireProblem, keep: impl Fn(&PreparedTest) -> bool) -> Result<TireProblem, String> {
    let tests: Vec<PreparedTest> = p.tests.iter().filter(|t| keep(t)).cloned().collect();
    TireProblem::new(tests, p.free.clone(), p.solver).map_err(|(id, e)| format!("test {id}: {e}"))
}

/// (rows, Σ e²) of a held-out group.
type HeldError = (usize, f64);

/// Σ e² over the data rows of `p` at z, and their count.
fn held_error(p: &TireProblem, z: &[f64]) -> Result<HeldError, String> {
    let mut r = vec![0.0; p.n_residuals()];
    p.residuals(z, &mut r).map_err(|e| e.to_string())?;
    let rows = &r[..p.n_data()];
    let s: f64 = rows.iter().map(|e| e * e).sum();
    if !s.is_finite() {
        return Err("non-finite prediction".into());
    }
    Ok((rows.len(), s))
}

/// The experiment's multistart on `p` from the starts and within the bounds of its
/// free inputs; the best internal vector, or why there is none.
fn refit<R: Residuals>(
    exp: &Experiment,
    p: &R,
    free: &crate::calibrate::problem::ParameterSet,
    warm: &[Vec<f64>],
    settings: &LmSettings,
) -> Result<Vec<f64>, String> {
    // The training rows (data and prior rows) must be able to determine the refit,
    // as a fit's must: with fewer, the solver stays at its start and the "prediction"
    // is the start's.
    if p.n_residuals() < p.n_params() {
        return Err(format!(
            "{} training rows (data and prior rows) for {} free inputs: a refit needs at least as many",
            p.n_residuals(),
            p.n_params()
        ));
    }
    // as many rounds of starts as the fit takes: a refit judged on one round alone
    // may stop short where the fit went on, and then score nothing
    let (runs, best) = crate::calibrate::fit::starts_with(exp, p, free, warm, settings);
    let run = &runs[best];
    if !run.cost.is_finite() {
        return Err(run
            .status
            .reason()
            .unwrap_or("no start gave finite residuals")
            .to_string());
    }
    // A refit that stopped short of convergence predicts from no optimum.
    let status = crate::calibrate::multistart::agreed_stall(&runs, best);
    if !status.is_success() {
        return Err(format!(
            "the refit did not converge ({})",
            status.described()
        ));
    }
    Ok(run.z.clone())
}

/// The refit's free inputs in SI, named.
fn named(
    free: &crate::calibrate::problem::ParameterSet,
    names: &[String],
    z: &[f64],
) -> Vec<(String, f64)> {
    free.iter()
        .zip(names)
        .zip(z)
        .map(|((f, n), &zk)| (n.clone(), f.transform.to_param(zk)))
        .collect()
}

/// One tire fitted on its own: every group held out in turn, each refit also
/// started from `warm` (the full fit's internal vector, module docs), its held-out
/// tests scored on `scored` (the problem with the yardstick σ). `tick` is called
/// after each refit.
pub fn tire(
    exp: &Experiment,
    problem: &TireProblem,
    scored: &TireProblem,
    warm: &[Vec<f64>],
    settings: &LmSettings,
    tick: &(dyn Fn() + Sync),
) -> CrossValidation {
    let gs = groups(exp, &problem.tests, false);
    if gs.len() < 2 {
        return CrossValidation::from_held(Vec::new());
    }
    let held = gs
        .par_iter()
        .map(|g| {
            let names: Vec<String> = problem
                .free
                .iter()
                .map(|f| f.param.name().to_string())
                .collect();
            let one = || -> Result<(HeldError, Vec<(String, f64)>), String> {
                let train = subset(problem, |t| !g.holds(t))?;
                if train.n_data() < train.free.len() {
                    return Err(format!(
                        "{} data left for {} free inputs",
                        train.n_data(),
                        train.free.len()
                    ));
                }
                let z = refit(exp, &train, &train.free, warm, settings)?;
                let e = held_error(&subset(scored, |t| g.holds(t))?, &z)?;
                Ok((e, named(&problem.free, &names, &z)))
            };
            let out = one();
            tick();
            match out {
                Ok((e, values)) => Held {
                    refit: values,
                    ..held_from(g.clone(), problem, Ok(e))
                },
                Err(e) => held_from(g.clone(), problem, Err(e)),
            }
        })
        .collect();
    CrossValidation::from_held(held)
}

fn held_from(group: Group, problem: &TireProblem, out: Result<(usize, f64), String>) -> Held {
    match out {
        Ok((n_rows, s)) => Held {
            group,
            n_rows,
            sum_sq: Some(s),
            failure: None,
            refit: Vec::new(),
        },
        Err(e) => Held {
            n_rows: problem
                .tests
                .iter()
                .filter(|t| group.holds(t))
                .map(|t| 1 + usize::from(t.dt_meas.is_some()))
                .sum(),
            group,
            sum_sq: None,
            failure: Some(e),
            refit: Vec::new(),
        },
    }
}

/// Tires fitted together (shared inputs): each group, over all tires at once, held
/// out of the joint fit in turn, each refit also started from `warm` (the joint
/// fit's internal vector), the held-out tests scored on `scored` (each tire's problem
/// with the yardstick σ). Returns the joint cross-validation and each tire's share
/// of it (its own held-out rows).
pub fn joint(
    exp: &Experiment,
    problems: &[TireProblem],
    scored: &[TireProblem],
    names: &[String],
    warm: &[Vec<f64>],
    settings: &LmSettings,
    tick: &(dyn Fn() + Sync),
) -> (CrossValidation, Vec<CrossValidation>) {
    let gs = groups(exp, problems.iter().flat_map(|p| p.tests.iter()), true);
    if gs.len() < 2 {
        let none = || CrossValidation::from_held(Vec::new());
        return (none(), problems.iter().map(|_| none()).collect());
    }
    // Per group, per tire: its held-out rows (None: the tire has no test there).
    let per_group: Vec<Vec<Option<Held>>> = gs
        .par_iter()
        .map(|g| {
            let mut values = Vec::new();
            let mut one = || -> Result<Vec<Option<(usize, f64)>>, String> {
                let train: Vec<TireProblem> = problems
                    .iter()
                    .map(|p| subset(p, |t| !g.holds(t)))
                    .collect::<Result<_, _>>()?;
                let joint = JointProblem::new(train);
                let z = refit(exp, &joint, &joint.free, warm, settings)?;
                values = named(&joint.free, names, &z);
                scored
                    .iter()
                    .enumerate()
                    .map(|(k, p)| {
                        let held = subset(p, |t| g.holds(t))?;
                        if held.tests.is_empty() {
                            return Ok(None);
                        }
                        held_error(&held, &joint.local(k, &z)).map(Some)
                    })
                    .collect()
            };
            let out = one();
            tick();
            let values = &values;
            problems
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    if !p.tests.iter().any(|t| g.holds(t)) {
                        return None;
                    }
                    Some(match &out {
                        Ok(v) => Held {
                            refit: values.clone(),
                            ..held_from(g.clone(), p, v[k].ok_or_else(|| "no test".to_string()))
                        },
                        Err(e) => held_from(g.clone(), p, Err(e.clone())),
                    })
                })
                .collect()
        })
        .collect();
    let tires = (0..problems.len())
        .map(|k| {
            CrossValidation::from_held(per_group.iter().filter_map(|hs| hs[k].clone()).collect())
        })
        .collect();
    // The joint: one entry per group, its rows and Σ e² summed over the tires.
    let held = gs
        .iter()
        .zip(&per_group)
        .map(|(g, hs)| {
            let hs: Vec<&Held> = hs.iter().flatten().collect();
            Held {
                group: g.clone(),
                n_rows: hs.iter().map(|h| h.n_rows).sum(),
                sum_sq: hs.iter().map(|h| h.sum_sq).sum(),
                failure: hs.iter().find_map(|h| h.failure.clone()),
                refit: hs.first().map_or(Vec::new(), |h| h.refit.clone()),
            }
        })
        .collect();
    (CrossValidation::from_held(held), tires)
}
