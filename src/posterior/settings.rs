//! `[posterior]`: the sampler's settings, parsed from the experiment file here and
//! nowhere else, over their defaults, each error naming the file, the line and the
//! key (as `calibrate::settings` does for `[fit]`).
//!
//! ```toml
//! [posterior]
//! walkers = 40        # in all, over 4 ensembles
//! steps = 1000        # the first block per walker, counting the burn-in
//! burn_in = 333       # default steps / 3
//! thin = 1
//! seed = 1
//! until_ess = 400     # extend in blocks until every input has this ESS, R̂ ≤ 1.01
//!                     # and ≥ 10 τ of kept steps (the default)
//! max_steps = 50000   # the cap: a run that reaches it says so
//! noise = "scaled"    # or "stated": as the fit's scale_covar (docs/formats.md, `[posterior]`)
//! out = "../reports/outdoor-posterior"   # default: the experiment's `out` + "-posterior"
//! ```
//!
//! By default a run is sized by its diagnostics: `steps` is the first block, and
//! the run goes on in blocks until every input reaches the targets or `max_steps`.

use crate::calibrate::Experiment;
use crate::io::IoError;
use std::path::PathBuf;
use toml::Spanned;

/// The file's one key this module reads.
#[derive(serde::Deserialize)]
struct WithPosterior {
    posterior: Option<PosteriorToml>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PosteriorToml {
    walkers: Option<Spanned<i64>>,
    steps: Option<Spanned<i64>>,
    burn_in: Option<Spanned<i64>>,
    thin: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
    until_ess: Option<Spanned<i64>>,
    max_steps: Option<Spanned<i64>>,
    noise: Option<Spanned<String>>,
    out: Option<String>,
}

/// The `[posterior]` keys as written, each with its line (None: the default).
struct PosteriorKeys {
    walkers: Option<(i64, usize)>,
    steps: Option<(i64, usize)>,
    burn_in: Option<(i64, usize)>,
    thin: Option<(i64, usize)>,
    seed: Option<(i64, usize)>,
    until_ess: Option<(i64, usize)>,
    max_steps: Option<(i64, usize)>,
}

/// The posterior run's settings, with their defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct PosteriorSettings {
    /// Walkers in all, forming [`ENSEMBLES`] independent ensembles [4 × max(8,
    /// 2 × parameters + 2), rounded up to even per ensemble]; a multiple of 8 with
    /// at least 2 × the parameters per ensemble
    pub walkers: Option<usize>,
    /// Steps per walker of the first block, counting the burn-in [1000]
    pub steps: usize,
    /// Steps dropped from the start of every chain [steps / 3]
    pub burn_in: usize,
    /// One draw kept every `thin` steps [1]
    pub thin: usize,
    /// Seed of the start ball and of the moves [1]
    pub seed: u64,
    /// Extend the run in blocks until every parameter has this ESS (and R̂ ≤ 1.01,
    /// and ≥ 10 τ of kept steps) [400, the ESS target]
    pub until_ess: Option<usize>,
    /// The most steps an extended run may reach [50 000]
    pub max_steps: usize,
    /// The data rows' noise: the stated σ, or σ·s with one scale s sampled
    /// [scaled when the fit scales its covariance by χ²_red and its loss is linear]
    pub noise: Noise,
    /// Report folder [the experiment's `out` + `-posterior`]
    pub out: PathBuf,
    /// Lines of the keys as written (0: not written), for errors found later
    pub walkers_line: usize,
}

impl PosteriorSettings {
    /// Whether the run may go on past its first block: it has an ESS target and
    /// room above `steps` (`max_steps = steps` asks for one run of `steps`).
    pub fn extends(&self) -> bool {
        self.until_ess.is_some() && self.max_steps > self.steps
    }
}

/// The noise the posterior's likelihood assumes for the data rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Noise {
    /// Each row's σ as the campaign states it
    Stated,
    /// σ_i · s with one scale s for every data row, Jeffreys prior p(s) ∝ 1/s,
    /// marginalised: the posterior of the fit that scales its covariance by χ²_red
    Scaled,
}

impl Noise {
    pub fn name(self) -> &'static str {
        match self {
            Noise::Stated => "stated",
            Noise::Scaled => "scaled",
        }
    }
    /// The default: as the fit (scaled when it scales its covariance by χ²_red and
    /// its loss is linear, where the scale has a closed-form marginal).
    pub fn of_fit(exp: &Experiment) -> Noise {
        if exp.fit.scale_covar && exp.fit.loss == crate::parameters::Loss::Linear {
            Noise::Scaled
        } else {
            Noise::Stated
        }
    }
}

/// Independent ensembles of a run: R̂ compares them (Vehtari et al.'s thresholds
/// are made for about four chains).
pub const ENSEMBLES: usize = 4;

/// Bulk ESS every parameter should reach (Vehtari et al. 2021's threshold).
pub const ESS_TARGET: f64 = 400.0;
/// R̂ every parameter should stay under (Vehtari et al. 2021).
pub const RHAT_TARGET: f64 = 1.01;

/// The largest walkers and steps a file may ask for (memory stays bounded).
const MAX_WALKERS: i64 = 4096;
const MAX_STEPS: i64 = 10_000_000;
/// The fewest steps a run may take, and the fewest it may keep after burn-in: τ
/// (Sokal's window), ESS and split-R̂ (each ensemble's kept draws halved) are not
/// estimates on fewer — a run of 1 step printed NaN for them and guessed the steps
/// still needed from those NaNs.
pub const MIN_STEPS: i64 = 20;
pub const MIN_KEPT_STEPS: i64 = 10;

/// The inputs a posterior of `exp` samples jointly, when the file alone says: per
/// tire its free inputs; with shared inputs, the shared ones once and each tire's
/// own per tire (needs the experiment's `tires`; None otherwise).
pub fn sampled_dim(exp: &Experiment) -> Option<usize> {
    use crate::parameters::Scope;
    let free = exp.parameters.iter().filter(|p| p.vary);
    let shared = free.clone().filter(|p| p.scope == Scope::Shared).count();
    let own = free.count() - shared;
    if shared == 0 {
        return Some(own);
    }
    exp.tires.as_ref().map(|t| shared + own * t.len())
}

impl PosteriorSettings {
    /// The defaults, writing to `out`, with the data's noise `noise`.
    pub fn defaults(out: PathBuf, noise: Noise) -> PosteriorSettings {
        PosteriorSettings {
            walkers: None,
            steps: 1000,
            burn_in: 333,
            thin: 1,
            seed: 1,
            until_ess: Some(ESS_TARGET as usize),
            max_steps: 50_000,
            noise,
            out,
            walkers_line: 0,
        }
    }

    /// Walkers for `dim` parameters: the key, or the default.
    pub fn walkers_for(&self, dim: usize) -> usize {
        self.walkers.unwrap_or_else(|| {
            let m = 8.max(2 * dim + 2);
            ENSEMBLES * (m + m % 2)
        })
    }
}

/// The experiment's posterior settings: its `[posterior]` keys over the defaults
/// (the defaults alone without the table; `out` then the fit's `out` + `-posterior`).
pub fn posterior_settings(exp: &Experiment) -> Result<PosteriorSettings, IoError> {
    let src = &exp.source;
    let Some(t) = src.parse::<WithPosterior>()?.posterior else {
        return Ok(PosteriorSettings::defaults(
            exp.beside_out(None, "posterior"),
            Noise::of_fit(exp),
        ));
    };
    let noise = read_noise(t.noise.as_ref(), exp)?;
    let line = |v: Option<Spanned<i64>>| v.map(|s| (*s.get_ref(), src.line(s.span().start)));
    let d = PosteriorSettings::defaults(exp.beside_out(t.out.as_ref(), "posterior"), noise);
    let keys = &PosteriorKeys {
        walkers: line(t.walkers),
        steps: line(t.steps),
        burn_in: line(t.burn_in),
        thin: line(t.thin),
        seed: line(t.seed),
        until_ess: line(t.until_ess),
        max_steps: line(t.max_steps),
    };
    let at = |line: usize, msg: String| IoError::at_line(&exp.file, line, msg);
    // A key's value within [lo, hi], or the error naming it and its line.
    let within = |key: &str, v: Option<(i64, usize)>, lo: i64, hi: i64, why: &str| match v {
        None => Ok(None),
        Some((x, line)) if (lo..=hi).contains(&x) => Ok(Some((x, line))),
        Some((x, line)) => Err(at(line, format!("posterior.{key} = {x}: {why}"))),
    };
    let walkers = within(
        "walkers",
        keys.walkers,
        2 * ENSEMBLES as i64,
        MAX_WALKERS,
        &format!("must be between {} and {MAX_WALKERS}", 2 * ENSEMBLES),
    )?;
    if let Some((w, line)) = walkers {
        if w % (2 * ENSEMBLES as i64) != 0 {
            return Err(at(
                line,
                format!(
                    "posterior.walkers = {w}: must be a multiple of {} ({ENSEMBLES} independent ensembles, each moving in two halves)",
                    2 * ENSEMBLES
                ),
            ));
        }
    }
    if let (Some((w, line)), Some(dim)) = (walkers, sampled_dim(exp)) {
        let need = 2 * dim.max(1) * ENSEMBLES;
        if (w as usize) < need {
            return Err(at(
                line,
                format!(
                    "posterior.walkers = {w}: {dim} sampled input(s) need at least 2 × {dim} walkers in each of the {ENSEMBLES} ensembles: {need} or more (a multiple of {})",
                    2 * ENSEMBLES
                ),
            ));
        }
    }
    let steps = within(
        "steps",
        keys.steps,
        MIN_STEPS,
        MAX_STEPS,
        &format!("must be between {MIN_STEPS} and {MAX_STEPS} (τ, ESS and R̂ need at least {MIN_STEPS} steps)"),
    )?;
    let n_steps = steps.map_or(d.steps as i64, |s| s.0);
    let burn_in = within(
        "burn_in",
        keys.burn_in,
        0,
        n_steps - MIN_KEPT_STEPS,
        &format!(
            "must be at least 0 and keep {MIN_KEPT_STEPS} of steps = {n_steps} after it (at most {})",
            n_steps - MIN_KEPT_STEPS
        ),
    )?;
    let n_burn = burn_in.map_or(n_steps / 3, |b| b.0);
    let thin = within(
        "thin",
        keys.thin,
        1,
        (n_steps - n_burn).max(1),
        &format!(
            "must be at least 1 and at most the steps after burn-in ({})",
            n_steps - n_burn
        ),
    )?;
    let seed = within("seed", keys.seed, 0, i64::MAX, "must be a whole number ≥ 0")?;
    let until_ess = within(
        "until_ess",
        keys.until_ess,
        1,
        100_000_000,
        "must be a whole number ≥ 1",
    )?;
    let max_steps = within(
        "max_steps",
        keys.max_steps,
        n_steps,
        MAX_STEPS,
        &format!("must be at least steps = {n_steps} and at most {MAX_STEPS}"),
    )?;
    Ok(PosteriorSettings {
        walkers: walkers.map(|w| w.0 as usize),
        steps: n_steps as usize,
        burn_in: n_burn as usize,
        thin: thin.map_or(d.thin, |t| t.0 as usize),
        seed: seed.map_or(d.seed, |s| s.0 as u64),
        until_ess: until_ess.map_or(d.until_ess, |u| Some(u.0 as usize)),
        max_steps: max_steps.map_or(d.max_steps.max(n_steps as usize), |m| m.0 as usize),
        noise: d.noise,
        out: d.out,
        walkers_line: walkers.map_or(0, |w| w.1),
    })
}

/// `noise = "stated" | "scaled"` (default: as the fit, [`Noise::of_fit`]).
fn read_noise(n: Option<&Spanned<String>>, exp: &Experiment) -> Result<Noise, IoError> {
    let src = &exp.source;
    let Some(n) = n else {
        return Ok(Noise::of_fit(exp));
    };
    match n.get_ref().as_str() {
        "stated" => Ok(Noise::Stated),
        "scaled" if exp.fit.loss == crate::parameters::Loss::Linear => Ok(Noise::Scaled),
        "scaled" => Err(src.at_key(
            n,
            format!(
                "posterior.noise = \"scaled\": the noise scale has a closed form only under \
                 fit.loss = \"linear\" (this fit's is \"{}\"); use \"stated\"",
                exp.fit.loss.name()
            ),
        )),
        other => Err(src.at_key(
            n,
            format!("posterior.noise = \"{other}\": expected \"stated\" or \"scaled\""),
        )),
    }
}
