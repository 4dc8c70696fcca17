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

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// A log-density up to a constant; −∞ outside its support.
pub trait LogDensity: Sync {
    fn dim(&self) -> usize;
    fn log_density(&self, x: &[f64]) -> f64;
}

/// Why a run cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PosteriorError {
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
}

impl Default for EnsembleSettings {
    fn default() -> Self {
        EnsembleSettings {
            walkers: 32,
            steps: 2000,
            stretch: 2.0,
            seed: 1,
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
        if self.walkers % 2 != 0 || self.walkers < 2 * dim.max(1) {
            return err(
                "walkers",
                self.walkers.to_string(),
                format!("must be even and at least 2 × {dim} parameters"),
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

/// The chains: `samples[(step · walkers + walker) · dim + k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Chains {
    pub walkers: usize,
    pub steps: usize,
    pub dim: usize,
    pub samples: Vec<f64>,
    pub log_density: Vec<f64>,
    /// Accepted proposals over all steps and walkers
    pub accepted: u64,
}

impl Chains {
    pub fn at(&self, step: usize, walker: usize) -> &[f64] {
        let o = (step * self.walkers + walker) * self.dim;
        &self.samples[o..o + self.dim]
    }
    /// Parameter k of one walker over steps `from..`.
    pub fn trace(&self, walker: usize, k: usize, from: usize) -> Vec<f64> {
        (from..self.steps).map(|t| self.at(t, walker)[k]).collect()
    }
    pub fn acceptance_fraction(&self) -> f64 {
        self.accepted as f64 / (self.walkers * self.steps) as f64
    }
}

/// The stretch move's z ~ g(z) ∝ 1/√z on [1/a, a]: z = ((a − 1) u + 1)² / a.
fn stretch(a: f64, u: f64) -> f64 {
    ((a - 1.0) * u + 1.0).powi(2) / a
}

/// Runs the ensemble from `start` (one point per walker).
pub fn sample<T: LogDensity>(
    target: &T,
    start: &[Vec<f64>],
    settings: &EnsembleSettings,
) -> Result<Chains, PosteriorError> {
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
    let mut pos: Vec<Vec<f64>> = start.to_vec();
    let mut lp: Vec<f64> = pos.iter().map(|x| target.log_density(x)).collect();
    if let Some(walker) = lp.iter().position(|v| !v.is_finite()) {
        return Err(PosteriorError::BadStart {
            walker,
            value: lp[walker],
        });
    }
    let mut samples = Vec::with_capacity(settings.steps * w * dim);
    let mut log_density = Vec::with_capacity(settings.steps * w);
    let mut accepted = 0u64;
    let half = w / 2;
    for step in 0..settings.steps {
        for h in 0..2 {
            let (movers, partners) = if h == 0 {
                (0..half, half..w)
            } else {
                (half..w, 0..half)
            };
            let others: Vec<Vec<f64>> = pos[partners].to_vec();
            let moved: Vec<(Vec<f64>, f64, bool)> = movers
                .into_par_iter()
                .map(|k| {
                    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
                    rng.set_stream((step * w + k) as u64);
                    let j = rng.random_range(0..others.len());
                    let z = stretch(settings.stretch, rng.random::<f64>());
                    let y: Vec<f64> = pos[k]
                        .iter()
                        .zip(&others[j])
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
            let first = if h == 0 { 0 } else { half };
            for (i, (x, l, acc)) in moved.into_iter().enumerate() {
                pos[first + i] = x;
                lp[first + i] = l;
                accepted += acc as u64;
            }
        }
        for k in 0..w {
            samples.extend_from_slice(&pos[k]);
            log_density.push(lp[k]);
        }
    }
    Ok(Chains {
        walkers: w,
        steps: settings.steps,
        dim,
        samples,
        log_density,
        accepted,
    })
}

#[cfg(test)]
mod tests;
