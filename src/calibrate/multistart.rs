//! Runs the bounded LM from several starts spread over the bounds, in parallel.
//!
//! The first start is the experiment's `init`; the others are a Latin hypercube in
//! internal coordinates (one stratum per start and parameter, seeded ChaCha), over
//! the finite bounds, or ±ln 10 around the start for an infinite bound. The best
//! final cost wins; near-ties (1e-6 relative, the same optimum to the solver's
//! tolerance) go to the lower start index, so
//! results do not depend on the thread count.
//!
//! More starts when the first ones do not settle it: while the best run did not
//! converge, or it is the only one of several at its cost (the starts disagree),
//! another round runs, up to `max_n` starts in all: a restart from the best point
//! (fresh damping, which moves a run that stalled at a kink of the cost) and a new
//! Latin hypercube as large as all the starts so far (seeded by the round), so the
//! count doubles each round. A round that cannot add a start ends it.

use super::lm::{BoundedLm, LmSettings, LmState, LmStatus};
use super::problem::Residuals;
use crate::parameters::Loss;
use argmin::core::{CostFunction, Error, Executor, Jacobian, Operator, State};
use nalgebra::{DMatrix, DVector};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// argmin's view of a [`Residuals`]: `Operator` gives r(z), `Jacobian` ∂r/∂z.
pub struct ArgminResiduals<'a, R: Residuals>(pub &'a R);

impl<R: Residuals> Operator for ArgminResiduals<'_, R> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, z: &DVector<f64>) -> Result<DVector<f64>, Error> {
        let mut out = DVector::zeros(self.0.n_residuals());
        self.0.residuals(z.as_slice(), out.as_mut_slice())?;
        if out.iter().any(|v| !v.is_finite()) {
            return Err(Error::msg("non-finite residual"));
        }
        Ok(out)
    }
}

impl<R: Residuals> Jacobian for ArgminResiduals<'_, R> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, z: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        let mut r = DVector::zeros(self.0.n_residuals());
        let mut j = DMatrix::zeros(self.0.n_residuals(), self.0.n_params());
        self.0
            .residuals_and_jacobian(z.as_slice(), r.as_mut_slice(), &mut j)?;
        Ok(j)
    }
}

impl<R: Residuals> CostFunction for ArgminResiduals<'_, R> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, z: &DVector<f64>) -> Result<f64, Error> {
        Ok(0.5 * self.apply(z)?.norm_squared())
    }
}

/// One run's result.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    pub start: Vec<f64>,
    pub z: Vec<f64>,
    pub cost: f64,
    pub status: LmStatus,
    pub iterations: u64,
    /// Residual evaluations (operator calls) and Jacobians
    pub evaluations: u64,
    pub jacobians: u64,
}

/// Runs the LM from `z0` within the bounds.
pub fn run_lm<R: Residuals>(
    problem: &R,
    z0: &[f64],
    lower: &[f64],
    upper: &[f64],
    loss: Loss,
    settings: &LmSettings,
) -> RunResult {
    let failed = |reason: String| RunResult {
        start: z0.to_vec(),
        z: z0.to_vec(),
        cost: f64::INFINITY,
        status: LmStatus::Failed(reason),
        iterations: 0,
        evaluations: 0,
        jacobians: 0,
    };
    let solver = match BoundedLm::new(
        DVector::from_column_slice(lower),
        DVector::from_column_slice(upper),
        loss,
        settings.clone(),
    ) {
        Ok(s) => s,
        Err(e) => return failed(e.to_string()),
    };
    let start = DVector::from_column_slice(z0);
    let res = Executor::new(ArgminResiduals(problem), solver)
        .configure(|s: LmState| s.param(start.clone()).counting(true))
        .run();
    match res {
        Err(e) => failed(format!("{e}")),
        Ok(r) => {
            let st = r.state();
            let counts = st.get_func_counts();
            let status = match &r.solver.status {
                LmStatus::Running => LmStatus::MaxIterations,
                s => s.clone(),
            };
            let z = st
                .get_best_param()
                .or(st.get_param())
                .map(|p| p.as_slice().to_vec())
                .unwrap_or_default();
            RunResult {
                start: z0.to_vec(),
                z,
                cost: st.get_best_cost(),
                status,
                iterations: st.get_iter(),
                evaluations: counts.get("operator_count").copied().unwrap_or(0),
                jacobians: counts.get("jacobian_count").copied().unwrap_or(0),
            }
        }
    }
}

/// The starts: `z0` first, then a Latin hypercube of `n − 1` points.
pub fn starts(z0: &[f64], lower: &[f64], upper: &[f64], n: usize, seed: u64) -> Vec<Vec<f64>> {
    let p = z0.len();
    let mut out = vec![z0.to_vec()];
    let m = n.saturating_sub(1);
    if m == 0 {
        return out;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(p);
    for k in 0..p {
        let (lo, hi) = match (lower[k].is_finite(), upper[k].is_finite()) {
            (true, true) => (lower[k], upper[k]),
            (true, false) => (lower[k], lower[k].max(z0[k]) + std::f64::consts::LN_10),
            (false, true) => (upper[k].min(z0[k]) - std::f64::consts::LN_10, upper[k]),
            (false, false) => (
                z0[k] - std::f64::consts::LN_10,
                z0[k] + std::f64::consts::LN_10,
            ),
        };
        let mut strata: Vec<usize> = (0..m).collect();
        strata.shuffle(&mut rng);
        columns.push(
            strata
                .into_iter()
                .map(|s| lo + (hi - lo) * (s as f64 + rng.random::<f64>()) / m as f64)
                .collect(),
        );
    }
    out.extend((0..m).map(|i| columns.iter().map(|c| c[i]).collect()));
    out
}

/// How many starts, from which seed, and how many at most when the first `n` do not
/// settle the optimum (module docs; `max_n = n`: never more).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StartPlan {
    pub n: usize,
    pub seed: u64,
    pub max_n: usize,
}

/// The first run within 1e-6 (relative) of the lowest cost: equal optima go to the
/// earliest start, so inputs the data do not move keep the experiment's init.
fn best_of(runs: &[RunResult]) -> usize {
    let lowest = runs
        .iter()
        .map(|r| r.cost)
        .filter(|c| c.is_finite())
        .fold(f64::INFINITY, f64::min);
    runs.iter()
        .position(|r| r.cost.is_finite() && r.cost <= lowest + 1e-6 * lowest.abs())
        .unwrap_or(0)
}

/// How many runs reached the best run's cost (within 1e-6 relative), the best included.
pub fn at_best(runs: &[RunResult], best: usize) -> usize {
    let c = runs[best].cost;
    runs.iter()
        .filter(|r| r.cost.is_finite() && r.cost <= c + 1e-6 * c.abs())
        .count()
}

/// How many runs reached the best run's cost from a start of their own: not a
/// restart from where another run ended (a restart that cannot go lower ties with
/// the run it restarts, whatever the solver's reason for stopping there).
fn independent_at_best(runs: &[RunResult], best: usize) -> usize {
    let c = runs[best].cost;
    runs.iter()
        .filter(|r| r.cost.is_finite() && r.cost <= c + 1e-6 * c.abs())
        .filter(|r| !runs.iter().any(|o| o.z == r.start))
        .count()
}

/// Whether the runs leave the optimum open: the best did not converge, or it alone
/// of several reached its cost. An interrupted or failed best ends the search.
pub fn unsettled(runs: &[RunResult], best: usize) -> bool {
    let b = &runs[best];
    let at_best = at_best(runs, best);
    match b.status {
        LmStatus::Interrupted | LmStatus::Failed(_) => false,
        LmStatus::Converged(_) => runs.len() > 1 && at_best < 2,
        // a stall or an iteration limit that other starts share settles the cost (see
        // `agreed_stall`)
        LmStatus::Stalled(_) => at_best < 2,
        LmStatus::MaxIterations => independent_at_best(runs, best) < 2,
        _ => true,
    }
}

/// The status a multistart reports for its best run: a stall in which two starts or
/// more, from different points, reached the same lowest cost (within 1e-6) is the
/// optimum of the cost, on a plateau or at the floor of a valley along inputs the data
/// do not determine (a non-identified l at the rig): the identified inputs are at
/// their optimum, and the uncertainty analysis flags the others. A lone stall stays
/// a stall: one run cannot tell a plateau of the optimum from one on the way to it.
///
/// The same holds where the best start ran out of iterations: on such a plateau the
/// solver's steps go along the flat inputs (or against a bound one of them sits at)
/// without lowering the cost, and the iteration limit stops it where a stall test
/// would have. Here the runs must come from starts of their own: a restart from the
/// best point that runs out of iterations too ties with it without showing anything
/// (with `max_iterations = 1`, every run does).
pub fn agreed_stall(runs: &[RunResult], best: usize) -> LmStatus {
    let b = &runs[best];
    let at_best = at_best(runs, best);
    let agreed = |why: &str| {
        LmStatus::Converged(format!(
            "{at_best} of {} starts (a restart from the best point counts) reached this lowest \
             cost (within 1e-6), none going lower: the optimum, flat along inputs the data do \
             not determine (the best start: {why})",
            runs.len()
        ))
    };
    match &b.status {
        LmStatus::Stalled(why) if at_best >= 2 => agreed(why),
        LmStatus::MaxIterations if independent_at_best(runs, best) >= 2 => {
            agreed("it ran out of iterations there")
        }
        s => s.clone(),
    }
}

/// All runs, and the index of the best (more rounds while [`unsettled`], module
/// docs). `warm`: starts besides the plan's (clamped into the bounds), run in the
/// first round after them — a cross-validation refit starts from the full fit's
/// optimum too, which lies near the refit's. They come last, so that at equal cost
/// the plan's own starts stay the best (ties go to the earliest run).
#[allow(clippy::too_many_arguments)]
pub fn multistart<R: Residuals>(
    problem: &R,
    z0: &[f64],
    warm: &[Vec<f64>],
    lower: &[f64],
    upper: &[f64],
    plan: StartPlan,
    loss: Loss,
    settings: &LmSettings,
) -> (Vec<RunResult>, usize) {
    let mut first = starts(z0, lower, upper, plan.n, plan.seed);
    for w in warm.iter().filter(|w| w.len() == z0.len()) {
        let clamped = w
            .iter()
            .zip(lower.iter().zip(upper))
            .map(|(&x, (&lo, &hi))| x.clamp(lo, hi))
            .collect();
        first.push(clamped);
    }
    let mut runs: Vec<RunResult> = first
        .par_iter()
        .map(|s| run_lm(problem, s, lower, upper, loss, settings))
        .collect();
    let mut best = best_of(&runs);
    let mut round = 0u64;
    while unsettled(&runs, best) && runs.len() < plan.max_n {
        round += 1;
        let room = plan.max_n - runs.len();
        let mut next = vec![runs[best].z.clone()];
        if room > 1 {
            let fresh = starts(
                z0,
                lower,
                upper,
                runs.len().min(room - 1) + 1,
                plan.seed.wrapping_add(round.wrapping_mul(0x9E37_79B9)),
            );
            next.extend(fresh.into_iter().skip(1));
        }
        let more: Vec<RunResult> = next
            .par_iter()
            .map(|s| run_lm(problem, s, lower, upper, loss, settings))
            .collect();
        if more.is_empty() {
            break;
        }
        runs.extend(more);
        best = best_of(&runs);
    }
    (runs, best)
}
