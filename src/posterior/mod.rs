//! Posterior sampling: an affine-invariant ensemble sampler and its diagnostics.
//!
//! The sampler is the stretch move of Goodman & Weare (2010, "Ensemble samplers
//! with affine invariance", Comm. App. Math. Comp. Sci. 5(1)), with the ensemble split
//! in two halves updated in turn (as emcee does, Foreman-Mackey et al. 2013), so that
//! the walkers of one half move in parallel (rayon). Each walker's random numbers at
//! each step come from a ChaCha stream named by (seed, step, walker): the chains do
//! not depend on the thread count.
//!
//! Written here rather than taken from a crate: the sampler is forty lines, and no
//! maintained Rust crate offers the stretch move with deterministic parallel
//! updates and the diagnostics below.
//!
//! [`diagnostics`]: integrated autocorrelation time (Sokal's automatic window),
//! effective sample size, rank-normalised split-R̂ (Vehtari et al. 2021, "Rank-
//! normalization, folding, and localization: an improved R̂", Bayesian Analysis
//! 16(2)), acceptance fraction.

pub mod diagnostics;
pub mod experiment;
pub mod record;
pub mod run;
pub mod settings;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// A log-density up to a constant; −∞ outside its support.
pub trait LogDensity: Sync {
    fn dim(&self) -> usize;
    fn log_density(&self, x: &[f64]) -> f64;
}

/// Why a run cannot start or finish.
#[derive(Debug, thiserror::Error)]
pub enum PosteriorError {
    /// The fit the walkers start from could not run.
    #[error(transparent)]
    Calibration(#[from] crate::calibrate::CalibrationError),
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    /// The fit ended without an optimum to start from.
    #[error(
        "{file}: tire {tire}: the fit failed ({reason}): no optimum to start the walkers from"
    )]
    Fit {
        file: String,
        tire: String,
        reason: String,
    },
    #[error("{key} = {value}: {message}")]
    Setting {
        key: &'static str,
        value: String,
        message: String,
    },
    #[error("walker {walker} starts where the log-density is {value} (not finite)")]
    BadStart { walker: usize, value: f64 },
}

/// The sampler's settings, with their defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleSettings {
    /// Walkers: even, at least 2·dim [32]
    pub walkers: usize,
    /// Steps per walker, counting the burn-in [2000]
    pub steps: usize,
    /// Stretch scale a > 1 [2.0, Goodman & Weare's value]
    pub stretch: f64,
    pub seed: u64,
    /// Independent ensembles the walkers form [1]: a walker's partners are drawn
    /// from its own ensemble only, so that R̂ can compare independent ensembles
    pub ensembles: usize,
}

impl Default for EnsembleSettings {
    fn default() -> Self {
        EnsembleSettings {
            walkers: 32,
            steps: 2000,
            stretch: 2.0,
            seed: 1,
            ensembles: 1,
        }
    }
}

impl EnsembleSettings {
    pub fn validate(&self, dim: usize) -> Result<(), PosteriorError> {
        let err = |key, value: String, message: String| {
            Err(PosteriorError::Setting {
                key,
                value,
                message,
            })
        };
        let e = self.ensembles.max(1);
        if !self.walkers.is_multiple_of(2 * e) || self.walkers / e < 2 * dim.max(1) {
            return err(
                "walkers",
                self.walkers.to_string(),
                if e == 1 {
                    format!("must be even and at least 2 × {dim} parameters")
                } else {
                    format!(
                        "must be a multiple of {} ({e} ensembles of an even size) with at least 2 × {dim} parameters per ensemble",
                        2 * e
                    )
                },
            );
        }
        if self.steps == 0 {
            return err("steps", "0".into(), "must be at least 1".into());
        }
        if !(self.stretch.is_finite() && self.stretch > 1.0) {
            return err(
                "stretch",
                self.stretch.to_string(),
                "must be a finite number > 1".into(),
            );
        }
        Ok(())
    }
}

/// The chains: `samples[(draw · walkers + walker) · dim + k]`, one draw kept every
/// `thin` steps (draw s is the state after step (s + 1)·thin).
#[derive(Debug, Clone, PartialEq)]
pub struct Chains {
    pub walkers: usize,
    /// Draws kept per walker
    pub steps: usize,
    pub dim: usize,
    /// Steps per kept draw [1]
    pub thin: usize,
    pub samples: Vec<f64>,
    pub log_density: Vec<f64>,
    /// Accepted proposals over all steps and walkers
    pub accepted: u64,
    /// Steps run (kept or not)
    pub steps_run: usize,
}

impl Chains {
    pub fn at(&self, step: usize, walker: usize) -> &[f64] {
        let o = (step * self.walkers + walker) * self.dim;
        &self.samples[o..o + self.dim]
    }
    /// Parameter k of one walker over draws `from..`.
    pub fn trace(&self, walker: usize, k: usize, from: usize) -> Vec<f64> {
        (from..self.steps).map(|t| self.at(t, walker)[k]).collect()
    }
    pub fn acceptance_fraction(&self) -> f64 {
        self.accepted as f64 / (self.walkers * self.steps_run.max(1)) as f64
    }
}

/// The stretch move's z ~ g(z) ∝ 1/√z on [1/a, a]: z = ((a − 1) u + 1)² / a.
fn stretch(a: f64, u: f64) -> f64 {
    ((a - 1.0) * u + 1.0).powi(2) / a
}

/// An ensemble in flight: its walkers' positions and log-densities, the steps run
/// so far and the draws kept. [`Ensemble::advance`] continues it: running n steps
/// and then m more gives the same chains as n + m steps at once.
#[derive(Debug, Clone)]
pub struct Ensemble {
    pub settings: EnsembleSettings,
    pos: Vec<Vec<f64>>,
    lp: Vec<f64>,
    pub chains: Chains,
}

impl Ensemble {
    /// An ensemble at `start` (one point per walker), keeping every `thin`-th step.
    pub fn new<T: LogDensity>(
        target: &T,
        start: &[Vec<f64>],
        settings: &EnsembleSettings,
        thin: usize,
    ) -> Result<Ensemble, PosteriorError> {
        let dim = target.dim();
        settings.validate(dim)?;
        let w = settings.walkers;
        if start.len() != w {
            return Err(PosteriorError::Setting {
                key: "walkers",
                value: w.to_string(),
                message: format!("{} start points given", start.len()),
            });
        }
        if thin == 0 {
            return Err(PosteriorError::Setting {
                key: "thin",
                value: "0".into(),
                message: "must be at least 1".into(),
            });
        }
        let pos: Vec<Vec<f64>> = start.to_vec();
        let lp: Vec<f64> = pos.par_iter().map(|x| target.log_density(x)).collect();
        if let Some(walker) = lp.iter().position(|v| !v.is_finite()) {
            return Err(PosteriorError::BadStart {
                walker,
                value: lp[walker],
            });
        }
        Ok(Ensemble {
            settings: settings.clone(),
            pos,
            lp,
            chains: Chains {
                walkers: w,
                steps: 0,
                dim,
                thin,
                samples: Vec::new(),
                log_density: Vec::new(),
                accepted: 0,
                steps_run: 0,
            },
        })
    }

    /// Runs `n` more steps; `progress` hears the steps run so far after each step.
    pub fn advance<T: LogDensity>(&mut self, target: &T, n: usize, progress: &dyn Fn(usize)) {
        let w = self.settings.walkers;
        let dim = self.chains.dim;
        let m = w / self.settings.ensembles.max(1);
        let half = m / 2;
        let (seed, a) = (self.settings.seed, self.settings.stretch);
        for step in self.chains.steps_run..self.chains.steps_run + n {
            for h in 0..2 {
                // Each ensemble's first half moves against its second, then back.
                let movers: Vec<usize> = (0..w).filter(|k| (k % m < half) == (h == 0)).collect();
                let (pos, lp) = (&self.pos, &self.lp);
                let moved: Vec<(Vec<f64>, f64, bool)> = movers
                    .par_iter()
                    .map(|&k| {
                        let mut rng = ChaCha8Rng::seed_from_u64(seed);
                        rng.set_stream((step * w + k) as u64);
                        let first = k - k % m + if h == 0 { half } else { 0 };
                        let j = first + rng.random_range(0..half);
                        let z = stretch(a, rng.random::<f64>());
                        let y: Vec<f64> = pos[k]
                            .iter()
                            .zip(&pos[j])
                            .map(|(xk, xj)| xj + z * (xk - xj))
                            .collect();
                        let ly = target.log_density(&y);
                        let log_accept = (dim as f64 - 1.0) * z.ln() + ly - lp[k];
                        if ly.is_finite() && rng.random::<f64>().ln() < log_accept {
                            (y, ly, true)
                        } else {
                            (pos[k].clone(), lp[k], false)
                        }
                    })
                    .collect();
                for (&k, (x, l, acc)) in movers.iter().zip(moved) {
                    self.pos[k] = x;
                    self.lp[k] = l;
                    self.chains.accepted += acc as u64;
                }
            }
            self.chains.steps_run = step + 1;
            if (step + 1) % self.chains.thin == 0 {
                for k in 0..w {
                    self.chains.samples.extend_from_slice(&self.pos[k]);
                    self.chains.log_density.push(self.lp[k]);
                }
                self.chains.steps += 1;
            }
            progress(step + 1);
        }
    }
}

/// Runs the ensemble from `start` (one point per walker) for `settings.steps`
/// steps, keeping every step.
pub fn sample<T: LogDensity>(
    target: &T,
    start: &[Vec<f64>],
    settings: &EnsembleSettings,
) -> Result<Chains, PosteriorError> {
    let mut e = Ensemble::new(target, start, settings, 1)?;
    e.advance(target, settings.steps, &|_| {});
    Ok(e.chains)
}

#[cfg(test)]
mod tests;
