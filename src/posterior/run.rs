//! One posterior run: the log-posterior of a fit problem, walkers started around
//! the fit's optimum, the ensemble run (and extended in blocks until the ESS
//! target, up to `max_steps`), and each parameter's summary and diagnostics — the
//! outcome as a value ([`Sampled`]).
//!
//! The log-posterior in the fitted coordinates z (ln θ for log-space inputs, θ
//! otherwise), within the bounds:
//!
//! ```text
//! ln p(z | data) = −½ Σ_i ρ(r_i(z)²) + Σ_k ln π_k(z_k) + const
//! ```
//!
//! with r the fit problem's weighted residuals (the data rows, and one row per
//! input with a prior, as the fit has them), ρ the fit's loss: the fit's own
//! objective, so the posterior mode is the fit's optimum. An input without a
//! prior has a flat prior in z over its bounds (uniform, or log-uniform for a
//! log-space input); a prior row (θ − m)/s or (ln θ − ln m)/s is a density in θ
//! or in ln θ, so its change of variable to z adds ln |dθ/dz| (normal prior) or
//! ln |d ln θ/dz| (lognormal prior) — the sampled θ then follows the stated
//! prior where the data say nothing.
//!
//! With `noise = "scaled"` the data rows' σ_i are σ_i·s with one unknown scale s
//! under Jeffreys' prior p(s) ∝ 1/s, and s is integrated out (linear loss):
//!
//! ```text
//! ∫ s^(−n) exp(−χ²_d(z) / 2s²) s^(−1) ds ∝ χ²_d(z)^(−n/2)
//! ln p(z | data) = −(n/2) ln χ²_d(z) − ½ χ²_prior(z) + Σ_k ln π_k(z_k) + const
//! ```
//!
//! with n the data rows and χ²_d their Σ r_i²: the posterior of the fit that scales
//! its covariance by χ²_red. Given z, s² = χ²_d(z)/X with X ~ χ²_n, which is how
//! the run reports s ([`NoiseScale`]).

use super::diagnostics::{autocorrelation_time, split_rhat_ensembles};
use super::settings::{Noise, PosteriorSettings, ENSEMBLES, ESS_TARGET, RHAT_TARGET};
use super::{Chains, Ensemble, EnsembleSettings, LogDensity, PosteriorError};
use crate::calibrate::lm::cost;
use crate::calibrate::problem::{ParameterSet, Residuals};
use crate::model::inputs::Transform;
use crate::parameters::{Loss, Prior};
use nalgebra::DVector;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::sync::atomic::{AtomicU64, Ordering};

/// The log-posterior of a least-squares problem over its free inputs.
pub struct Target<'a, R: Residuals> {
    pub problem: &'a R,
    pub free: &'a ParameterSet,
    pub loss: Loss,
    /// The data rows' noise (stated σ, or σ·s with s integrated out)
    pub noise: Noise,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Points inside the bounds where the model gave no finite residuals
    failures: AtomicU64,
}

impl<'a, R: Residuals> Target<'a, R> {
    pub fn new(problem: &'a R, free: &'a ParameterSet, loss: Loss) -> Self {
        Self::with_noise(problem, free, loss, Noise::Stated)
    }
    /// The log-posterior with the data rows' noise `noise` (`Scaled` needs the linear
    /// loss: the settings refuse it otherwise).
    pub fn with_noise(problem: &'a R, free: &'a ParameterSet, loss: Loss, noise: Noise) -> Self {
        let (lower, upper) = free.bounds();
        Target {
            problem,
            free,
            loss,
            noise,
            lower,
            upper,
            failures: AtomicU64::new(0),
        }
    }
    /// Evaluations inside the bounds where the model failed (taken as density 0).
    pub fn failures(&self) -> u64 {
        self.failures.load(Ordering::Relaxed)
    }
}

/// ln |dθ/dz| (normal prior) or ln |d ln θ/dz| (lognormal prior) at z.
fn prior_jacobian(prior: &Prior, t: Transform, z: f64) -> f64 {
    let dtheta = t.dparam_dz(z).abs().ln();
    match prior {
        Prior::Normal { .. } => dtheta,
        Prior::LogNormal { .. } => dtheta - t.to_param(z).abs().ln(),
    }
}

impl<R: Residuals> LogDensity for Target<'_, R> {
    fn dim(&self) -> usize {
        self.problem.n_params()
    }
    fn log_density(&self, z: &[f64]) -> f64 {
        let inside = z
            .iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(v, (lo, hi))| v >= lo && v <= hi);
        if !inside {
            return f64::NEG_INFINITY;
        }
        let mut r = vec![0.0; self.problem.n_residuals()];
        let fail = || {
            self.failures.fetch_add(1, Ordering::Relaxed);
            f64::NEG_INFINITY
        };
        if self.problem.residuals(z, &mut r).is_err() {
            return fail();
        }
        let mut lp = match self.noise {
            Noise::Stated => -cost(self.loss, &DVector::from_vec(r)),
            Noise::Scaled => {
                let n = self.problem.n_data();
                let chi2_d: f64 = r[..n].iter().map(|v| v * v).sum();
                let chi2_p: f64 = r[n..].iter().map(|v| v * v).sum();
                -0.5 * n as f64 * chi2_d.ln() - 0.5 * chi2_p
            }
        };
        for (f, &zk) in self.free.iter().zip(z) {
            if let Some(p) = &f.prior {
                lp += prior_jacobian(p, f.transform, zk);
            }
        }
        if lp.is_finite() {
            lp
        } else {
            fail()
        }
    }
}

/// One parameter's posterior: summaries in SI, diagnostics in the fitted
/// coordinate (τ in steps).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamPosterior {
    pub median: f64,
    pub mean: f64,
    pub sd: f64,
    pub q025: f64,
    pub q16: f64,
    pub q84: f64,
    pub q975: f64,
    /// Integrated autocorrelation time, steps
    pub tau: f64,
    /// Effective sample size (walkers × kept draws / τ in draws)
    pub ess: f64,
    /// Rank-normalised split-R̂
    pub rhat: f64,
}

/// Whether the run met the targets.
#[derive(Debug, Clone, PartialEq)]
pub enum Convergence {
    /// Every parameter has ESS ≥ the target and R̂ ≤ 1.01
    Converged,
    /// Short of the targets after the steps asked for; about `more_steps` more
    /// would reach them
    NotConverged { more_steps: usize },
    /// A run that extends (`until_ess`, `max_steps` above `steps`) reached
    /// `max_steps` short of the targets
    StoppedAtMaxSteps { more_steps: usize },
}

impl Convergence {
    pub fn name(&self) -> &'static str {
        match self {
            Convergence::Converged => "converged",
            Convergence::NotConverged { .. } => "not converged",
            Convergence::StoppedAtMaxSteps { .. } => "stopped at max_steps",
        }
    }
    pub fn more_steps(&self) -> Option<usize> {
        match self {
            Convergence::Converged => None,
            Convergence::NotConverged { more_steps }
            | Convergence::StoppedAtMaxSteps { more_steps } => Some(*more_steps),
        }
    }
}

/// A sampled problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    pub chains: Chains,
    /// Draws per walker dropped as burn-in
    pub burn_draws: usize,
    pub burn_in_steps: usize,
    pub seed: u64,
    pub params: Vec<ParamPosterior>,
    /// Posterior covariance of the inputs in SI, in the free inputs' order
    pub covariance: Vec<Vec<f64>>,
    /// The fit's optimum (fitted coordinates), where the walkers started
    pub optimum: Vec<f64>,
    pub ess_target: f64,
    pub convergence: Convergence,
    /// Evaluations where the model failed inside the bounds
    pub model_failures: u64,
    /// The data's noise as sampled, and with `Scaled` the scale s's posterior
    pub noise: Noise,
    pub noise_scale: Option<NoiseScale>,
    pub warnings: Vec<String>,
}

/// The posterior of the noise scale s (σ_i·s) under `noise = "scaled"`: from up to
/// [`NOISE_SCALE_DRAWS`] kept draws evenly spread over the chains, s² = χ²_d(z)/X
/// with X ~ χ²_n each (seeded).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseScale {
    pub median: f64,
    pub q025: f64,
    pub q975: f64,
    /// Draws it was estimated from
    pub draws: usize,
}

/// Kept draws the noise scale's posterior is estimated from (one model evaluation
/// each).
pub const NOISE_SCALE_DRAWS: usize = 400;

/// The noise scale's posterior from the kept draws of `chains` (None when no draw's
/// residuals could be evaluated).
fn noise_scale<R: Residuals>(
    problem: &R,
    chains: &Chains,
    burn_draws: usize,
    seed: u64,
) -> Option<NoiseScale> {
    use rand_distr::ChiSquared;
    let kept = (chains.steps - burn_draws) * chains.walkers;
    if kept == 0 {
        return None;
    }
    let n = problem.n_data();
    let take = kept.min(NOISE_SCALE_DRAWS);
    let chi2 = ChiSquared::new(n as f64).ok()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5CA1_E000);
    let mut r = vec![0.0; problem.n_residuals()];
    let mut s: Vec<f64> = (0..take)
        .filter_map(|i| {
            let d = i * kept / take;
            let z = chains.at(burn_draws + d / chains.walkers, d % chains.walkers);
            problem.residuals(z, &mut r).ok()?;
            let chi2_d: f64 = r[..n].iter().map(|v| v * v).sum();
            let x: f64 = chi2.sample(&mut rng);
            let v = (chi2_d / x).sqrt();
            v.is_finite().then_some(v)
        })
        .collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    Some(NoiseScale {
        median: quantile(&s, 0.5),
        q025: quantile(&s, 0.025),
        q975: quantile(&s, 0.975),
        draws: s.len(),
    })
}

impl Sampled {
    /// Walker `w`'s draws of parameter `k` after the burn-in (fitted coordinate).
    pub fn kept(&self, w: usize, k: usize) -> Vec<f64> {
        self.chains.trace(w, k, self.burn_draws)
    }
    /// Every kept draw of parameter k, walker by walker (fitted coordinate).
    pub fn pooled(&self, k: usize) -> Vec<f64> {
        (0..self.chains.walkers)
            .flat_map(|w| self.kept(w, k))
            .collect()
    }
}

/// The start ball: each walker at the optimum plus 0.1 × the fit's standard
/// error in z (or a thousandth of the bounds' span where it has none) times a
/// normal draw, reflected into the bounds; a start where the density is not
/// finite is redrawn (up to 100 times).
fn start_ball<T: LogDensity>(
    target: &T,
    optimum: &[f64],
    scales: &[f64],
    bounds: &(Vec<f64>, Vec<f64>),
    walkers: usize,
    seed: u64,
) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(u64::MAX);
    let (lo, hi) = bounds;
    (0..walkers)
        .map(|_| {
            let mut x = Vec::new();
            for _ in 0..100 {
                x = optimum
                    .iter()
                    .enumerate()
                    .map(|(k, &z0)| {
                        let n: f64 = StandardNormal.sample(&mut rng);
                        let mut v = z0 + 0.1 * scales[k] * n;
                        if v < lo[k] {
                            v = 2.0 * lo[k] - v;
                        }
                        if v > hi[k] {
                            v = 2.0 * hi[k] - v;
                        }
                        v.clamp(lo[k], hi[k])
                    })
                    .collect();
                if target.log_density(&x).is_finite() {
                    break;
                }
            }
            x
        })
        .collect()
}

/// Type-7 quantile of sorted data.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let (i, f) = (h.floor() as usize, h - h.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + f * (sorted[j] - sorted[i])
}

/// Diagnostics of every parameter on the kept draws: (τ in steps, ESS, R̂).
fn diagnose(chains: &Chains, burn_draws: usize) -> Vec<(f64, f64, f64)> {
    (0..chains.dim)
        .map(|k| {
            let per: Vec<Vec<f64>> = (0..chains.walkers)
                .map(|w| chains.trace(w, k, burn_draws))
                .collect();
            let n = per.first().map_or(0, Vec::len);
            let (tau, _) = autocorrelation_time(&per);
            let ess = (chains.walkers * n) as f64 / tau;
            (
                tau * chains.thin as f64,
                ess,
                split_rhat_ensembles(&per, ENSEMBLES),
            )
        })
        .collect()
}

/// Kept steps per walker must span this many autocorrelation times before a run
/// counts as converged: shorter chains underestimate τ (Sokal's window needs
/// M ≥ 5 τ within half the chain), and with it overstate the ESS.
pub const MIN_TAUS: f64 = 10.0;

/// Steps still needed for every parameter to reach ESS ≥ `target`, R̂ ≤ 1.01 and
/// chains of at least [`MIN_TAUS`] τ, from ESS ∝ the kept steps and R̂ − 1 ∝
/// 1/(kept steps); 0 when all hold.
fn more_steps(diag: &[(f64, f64, f64)], target: f64, kept_steps: usize) -> usize {
    let kept = kept_steps.max(1) as f64;
    let worst = diag.iter().fold(1.0f64, |f, &(tau, ess, rhat)| {
        let by_ess = if ess.is_finite() && ess > 0.0 {
            target / ess
        } else {
            10.0
        };
        let by_rhat = if rhat.is_finite() {
            (rhat - 1.0) / (RHAT_TARGET - 1.0)
        } else {
            10.0
        };
        let by_length = if tau.is_finite() {
            MIN_TAUS * tau / kept
        } else {
            10.0
        };
        f.max(by_ess).max(by_rhat).max(by_length)
    });
    let ok = diag
        .iter()
        .all(|&(tau, ess, rhat)| ess >= target && rhat <= RHAT_TARGET && kept >= MIN_TAUS * tau);
    if ok {
        0
    } else {
        (((worst - 1.0) * kept).ceil() as usize).max(1)
    }
}

/// Samples the posterior of `problem` from a ball around its optimum `optimum`
/// (fitted coordinates) of size set by `stderr_z` (the fit's standard errors in
/// z, None where it has none). `progress` hears stage messages and steps run.
#[allow(clippy::too_many_arguments)]
pub fn sample_problem<R: Residuals>(
    problem: &R,
    free: &ParameterSet,
    loss: Loss,
    optimum: &[f64],
    stderr_z: &[Option<f64>],
    settings: &PosteriorSettings,
    seed: u64,
    progress: &(dyn Fn(usize, &str) + Sync),
) -> Result<Sampled, PosteriorError> {
    let names: Vec<String> = free.iter().map(|f| f.param.name().to_string()).collect();
    sample_named(
        problem, free, &names, loss, optimum, stderr_z, settings, seed, progress,
    )
}

/// [`sample_problem`] with the entries' names for its warnings (a joint vector's
/// `B.d`, where the parameter alone would say `d`).
#[allow(clippy::too_many_arguments)]
pub fn sample_named<R: Residuals>(
    problem: &R,
    free: &ParameterSet,
    names: &[String],
    loss: Loss,
    optimum: &[f64],
    stderr_z: &[Option<f64>],
    settings: &PosteriorSettings,
    seed: u64,
    progress: &(dyn Fn(usize, &str) + Sync),
) -> Result<Sampled, PosteriorError> {
    let dim = problem.n_params();
    let target = Target::with_noise(problem, free, loss, settings.noise);
    let es = ensemble_settings(dim, settings, seed)?;
    let bounds = free.bounds();
    let scales = start_scales(dim, &bounds, stderr_z, optimum);
    let start = start_ball(&target, optimum, &scales, &bounds, es.walkers, seed);
    let mut ens = Ensemble::new(&target, &start, &es, settings.thin)?;
    let burn_draws = settings.burn_in / settings.thin;
    let ess_target = settings.until_ess.map_or(ESS_TARGET, |n| n as f64);
    let (diag, convergence) = run_to_targets(
        &mut ens, &target, settings, burn_draws, ess_target, progress,
    );
    let chains = ens.chains;
    let (params, si) = summarise(dim, free, &chains, burn_draws, &diag);
    let covariance = covariance_of(dim, &params, &si);
    let mut sampled = Sampled {
        chains,
        burn_draws,
        burn_in_steps: settings.burn_in,
        seed,
        params,
        covariance,
        optimum: optimum.to_vec(),
        ess_target,
        convergence,
        model_failures: target.failures(),
        noise: settings.noise,
        noise_scale: None,
        warnings: Vec::new(),
    };
    if settings.noise == Noise::Scaled {
        sampled.noise_scale = noise_scale(problem, &sampled.chains, burn_draws, seed);
    }
    sampled.warnings = warnings_of(&sampled, names, settings);
    Ok(sampled)
}

/// The ensemble's settings for `dim` parameters, checked (a bad walker count names
/// its line), and the kept draws' size bounded (at most 2·10⁸ numbers).
fn ensemble_settings(
    dim: usize,
    settings: &PosteriorSettings,
    seed: u64,
) -> Result<EnsembleSettings, PosteriorError> {
    let walkers = settings.walkers_for(dim);
    let es = EnsembleSettings {
        walkers,
        steps: settings.steps,
        seed,
        ensembles: ENSEMBLES,
        ..EnsembleSettings::default()
    };
    es.validate(dim).map_err(|e| match e {
        PosteriorError::Setting {
            key,
            value,
            message,
        } if settings.walkers_line > 0 => PosteriorError::Setting {
            key,
            value: format!("{value} (line {})", settings.walkers_line),
            message,
        },
        e => e,
    })?;
    // The most steps this run can take: max_steps only when it extends.
    let (key, cap) = if settings.extends() {
        ("max_steps", settings.max_steps)
    } else {
        ("steps", settings.steps)
    };
    let memory = walkers as f64 * (cap / settings.thin) as f64 * dim as f64;
    if memory > 2e8 {
        return Err(PosteriorError::Setting {
            key,
            value: cap.to_string(),
            message: format!(
                "{walkers} walkers × {} kept draws × {dim} parameters would hold more than 2·10⁸ numbers: raise thin or lower {key}",
                cap / settings.thin
            ),
        });
    }
    Ok(es)
}

/// The start ball's size per coordinate: the fit's stderr in z where it has a
/// positive one, else 10⁻³ of the bounds' span (or of max(|z|, 1) where unbounded).
fn start_scales(
    dim: usize,
    bounds: &(Vec<f64>, Vec<f64>),
    stderr_z: &[Option<f64>],
    optimum: &[f64],
) -> Vec<f64> {
    (0..dim)
        .map(|k| {
            let span = bounds.1[k] - bounds.0[k];
            match stderr_z.get(k).copied().flatten() {
                Some(s) if s.is_finite() && s > 0.0 => s,
                _ if span.is_finite() => 1e-3 * span,
                _ => 1e-3 * optimum[k].abs().max(1.0),
            }
        })
        .collect()
}

/// Runs the ensemble its `steps`, then (with `until_ess`) in blocks until the targets
/// or `max_steps`: the diagnostics of the kept draws, and whether they met the targets.
fn run_to_targets<T: LogDensity>(
    ens: &mut Ensemble,
    target: &T,
    settings: &PosteriorSettings,
    burn_draws: usize,
    ess_target: f64,
    progress: &(dyn Fn(usize, &str) + Sync),
) -> (Vec<(f64, f64, f64)>, Convergence) {
    let report = |steps: usize| progress(steps, "");
    ens.advance(target, settings.steps, &report);
    let mut diag = diagnose(&ens.chains, burn_draws);
    let kept_steps = |c: &Chains| (c.steps - burn_draws) * c.thin;
    let convergence;
    loop {
        let more = more_steps(&diag, ess_target, kept_steps(&ens.chains));
        let done = ens.chains.steps_run;
        convergence = if more == 0 {
            Convergence::Converged
        } else if !settings.extends() {
            Convergence::NotConverged { more_steps: more }
        } else if done >= settings.max_steps {
            Convergence::StoppedAtMaxSteps { more_steps: more }
        } else {
            // A block: the estimate and a tenth more, at least a tenth of the
            // steps so far, within max_steps.
            let block = (more + more / 10)
                .max(done / 10)
                .min(settings.max_steps - done);
            progress(
                done,
                &format!("{done} steps short of the targets: {block} more"),
            );
            ens.advance(target, block, &report);
            diag = diagnose(&ens.chains, burn_draws);
            continue;
        };
        break;
    }
    (diag, convergence)
}

/// The summary (SI) and diagnostics (`diag`) of each of the `dim` parameters from
/// the kept draws, with those draws in SI, per parameter.
fn summarise(
    dim: usize,
    free: &ParameterSet,
    chains: &Chains,
    burn_draws: usize,
    diag: &[(f64, f64, f64)],
) -> (Vec<ParamPosterior>, Vec<Vec<f64>>) {
    let mut params = Vec::with_capacity(dim);
    let mut si: Vec<Vec<f64>> = Vec::with_capacity(dim);
    for (k, f) in free.iter().enumerate() {
        let draws: Vec<f64> = (0..chains.walkers)
            .flat_map(|w| chains.trace(w, k, burn_draws))
            .map(|z| f.transform.to_param(z))
            .collect();
        let n = draws.len() as f64;
        let mean = draws.iter().sum::<f64>() / n;
        let sd = (draws.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let mut sorted = draws.clone();
        sorted.sort_by(f64::total_cmp);
        let (tau, ess, rhat) = diag[k];
        params.push(ParamPosterior {
            median: quantile(&sorted, 0.5),
            mean,
            sd,
            q025: quantile(&sorted, 0.025),
            q16: quantile(&sorted, 0.15865525393145707),
            q84: quantile(&sorted, 0.8413447460685429),
            q975: quantile(&sorted, 0.975),
            tau,
            ess,
            rhat,
        });
        si.push(draws);
    }
    (params, si)
}

/// The sample covariance (SI) of the `dim` parameters' draws `si` about their means.
fn covariance_of(dim: usize, params: &[ParamPosterior], si: &[Vec<f64>]) -> Vec<Vec<f64>> {
    (0..dim)
        .map(|a| {
            (0..dim)
                .map(|b| {
                    let (ma, mb) = (params[a].mean, params[b].mean);
                    si[a]
                        .iter()
                        .zip(&si[b])
                        .map(|(x, y)| (x - ma) * (y - mb))
                        .sum::<f64>()
                        / (si[a].len() as f64 - 1.0)
                })
                .collect()
        })
        .collect()
}

/// A run's warnings: short of the targets (and why, by the entries' `names`), a
/// burn-in under 2 τ, a poor acceptance fraction, model failures.
fn warnings_of(s: &Sampled, names: &[String], settings: &PosteriorSettings) -> Vec<String> {
    let (params, chains, burn_draws, ess_target) =
        (&s.params, &s.chains, s.burn_draws, s.ess_target);
    let mut warnings = Vec::new();
    let low: Vec<String> = params
        .iter()
        .zip(names)
        .filter(|(p, _)| p.ess.is_nan() || p.ess < ess_target)
        .map(|(p, n)| format!("{n} {:.0}", p.ess))
        .collect();
    let high: Vec<String> = params
        .iter()
        .zip(names)
        .filter(|(p, _)| p.rhat.is_nan() || p.rhat > RHAT_TARGET)
        .map(|(p, n)| format!("{n} {:.4}", p.rhat))
        .collect();
    if let Some(more) = s.convergence.more_steps() {
        let mut why = Vec::new();
        if !low.is_empty() {
            why.push(format!("ESS below {ess_target:.0} ({})", low.join(", ")));
        }
        if !high.is_empty() {
            why.push(format!("R̂ above {RHAT_TARGET} ({})", high.join(", ")));
        }
        let kept = (chains.steps - burn_draws) * chains.thin;
        let tau_max = params.iter().map(|p| p.tau).fold(0.0, f64::max);
        if tau_max.is_nan() || (kept as f64) < MIN_TAUS * tau_max {
            why.push(format!(
                "the {kept} kept steps span fewer than {MIN_TAUS} τ = {:.0} steps (τ and ESS are then underestimated)",
                MIN_TAUS * tau_max
            ));
        }
        let stopped = match s.convergence {
            Convergence::StoppedAtMaxSteps { .. } => {
                format!(", stopped at max_steps = {}", settings.max_steps)
            }
            _ => String::new(),
        };
        warnings.push(format!(
            "not converged after {} steps{stopped}: {}; about {more} more steps are needed (estimated from ESS ∝ steps and R̂ − 1 ∝ 1/steps{})",
            chains.steps_run,
            why.join("; "),
            if settings.until_ess.is_none() {
                "; --until-ess N extends the run"
            } else if !settings.extends() {
                "; max_steps = steps asked for one run: a larger max_steps lets it extend"
            } else {
                ""
            }
        ));
    }
    let tau_max = params.iter().map(|p| p.tau).fold(0.0, f64::max);
    if (settings.burn_in as f64) < 2.0 * tau_max {
        warnings.push(format!(
            "the burn-in ({} steps) is shorter than 2 τ = {:.0} steps: the draws may still remember the start",
            settings.burn_in,
            2.0 * tau_max
        ));
    }
    let acc = chains.acceptance_fraction();
    if !(0.1..=0.9).contains(&acc) {
        warnings.push(format!(
            "acceptance fraction {acc:.3} outside 0.1–0.9: the ensemble moves poorly"
        ));
    }
    let model_failures = s.model_failures;
    if model_failures > 0 {
        warnings.push(format!(
            "{model_failures} proposals inside the bounds where the model gave no finite residuals were rejected (density taken as 0)"
        ));
    }
    warnings
}
