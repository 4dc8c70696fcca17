//! `[fit]`: the fit's settings, parsed from the experiment file here and nowhere
//! else, with their defaults and checks; the solver keys over the solver's defaults
//! ([`LmSettings::default`]), checked by [`LmSettings::validate`], each error naming
//! the file, the line and the key.
//!
//! ```toml
//! [fit]
//! per_tire = true                   # false: every fitted input shared
//! multistart = 8                    # starts over the bounds, the first at init
//! multistart_max = 64               # more starts, up to this many, while the best
//!                                   # did not converge or no other start agrees
//! seed = 1
//! loss = "linear"                   # or "soft_l1", "huber"
//! max_iterations = 200              # trial steps per start
//! ftol = 1e-8                       # solver tolerances (calibrate::lm)
//! xtol = 1e-8
//! gtol = 1e-8
//! step_bound = 100.0                # first trust radius = step_bound·‖Dx₀‖
//! x_scale = "jac"                   # or a number, or { f = 1.0, d = 0.5 }
//! scale_covar = true                # covariance scaled by the reduced χ²
//! profiles = true                   # profile-likelihood intervals
//! repeatability = "auto"            # or "off": run-to-run scatter from replicates
//! ```

use super::lm::{LmSettings, XScale};
use super::CalibrationError;
use crate::io::checks::Count;
use crate::io::experiment::Source;
use crate::io::IoError;
use crate::parameters::{Loss, Parameter};
use std::collections::BTreeMap;
use toml::Spanned;

/// Starts a fit may make per tire.
pub const MULTISTART: Count = Count::new("fit.multistart", 1, 10_000);
/// Starts a fit may make per tire in all, with the rounds added when the first
/// starts do not settle the optimum.
pub const MULTISTART_MAX: Count = Count::new("fit.multistart_max", 1, 10_000);

/// The file's one key this module reads.
#[derive(serde::Deserialize)]
struct WithFit {
    fit: Option<FitToml>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FitToml {
    per_tire: Option<bool>,
    multistart: Option<Spanned<usize>>,
    multistart_max: Option<Spanned<usize>>,
    seed: Option<u64>,
    loss: Option<Spanned<String>>,
    max_iterations: Option<Spanned<i64>>,
    ftol: Option<Spanned<f64>>,
    xtol: Option<Spanned<f64>>,
    gtol: Option<Spanned<f64>>,
    step_bound: Option<Spanned<f64>>,
    x_scale: Option<Spanned<XScaleToml>>,
    scale_covar: Option<bool>,
    profiles: Option<bool>,
    repeatability: Option<Spanned<String>>,
}

/// Whether a fit estimates run-to-run scatter from replicate runs and combines it
/// into the force σ (calibrate::repeatability).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Repeatability {
    /// Where the tire has replicates and their residuals spread beyond the tests' σ
    #[default]
    Auto,
    /// The tests' σ as the campaign gives them
    Off,
}

#[derive(serde::Deserialize)]
#[serde(untagged)]
enum XScaleToml {
    Name(String),
    All(f64),
    Per(BTreeMap<String, f64>),
}

/// `x_scale` as written: the Jacobian's column norms, one size for every fitted
/// coordinate, or one per named input (the others: the Jacobian's).
#[derive(Debug, Clone, PartialEq)]
pub enum XScaleKey {
    Jac,
    All(f64),
    Per(BTreeMap<String, f64>),
}

/// The solver keys of `[fit]` as written, each with its line (None: the solver's
/// default, [`LmSettings::default`]), checked against the fit's free inputs by
/// [`lm_settings`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SolverKeys {
    pub max_iterations: Option<(i64, usize)>,
    pub ftol: Option<(f64, usize)>,
    pub xtol: Option<(f64, usize)>,
    pub gtol: Option<(f64, usize)>,
    pub step_bound: Option<(f64, usize)>,
    pub x_scale: Option<(XScaleKey, usize)>,
}

/// Fit settings with their defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// One set of inputs per tire [true]; false: every fitted input shared
    pub per_tire: bool,
    /// Starts over the bounds, the first at `init` [8]
    pub multistart: usize,
    /// Starts at most when the first do not settle the optimum (the best did not
    /// converge, or no other start reached its cost) [max(64, multistart)]
    pub multistart_max: usize,
    /// Seed of the starts [1]
    pub seed: u64,
    /// The robust loss [linear]
    pub loss: Loss,
    /// The solver's keys (tolerances, iteration budget, damping, scaling)
    pub solver: SolverKeys,
    /// Covariance scaled by the reduced χ² [true, as lmfit]
    pub scale_covar: bool,
    /// Profile-likelihood intervals [true]
    pub profiles: bool,
    /// Run-to-run scatter from replicates ["auto"]
    pub repeatability: Repeatability,
}

impl FitSettings {
    /// The `[fit]` table of an experiment file over the defaults (no table: every
    /// default).
    pub fn read(src: &Source) -> Result<FitSettings, IoError> {
        let fit = src.parse::<WithFit>()?.fit;
        let fit = fit.as_ref();
        let loss = match fit.and_then(|f| f.loss.as_ref()) {
            None => Loss::Linear,
            Some(s) => match s.get_ref().as_str() {
                "linear" => Loss::Linear,
                "soft_l1" => Loss::SoftL1,
                "huber" => Loss::Huber,
                other => {
                    return Err(src.at_key(
                        s,
                        format!("fit.loss = \"{other}\": linear, soft_l1 or huber"),
                    ))
                }
            },
        };
        let none = None;
        let multistart = src.count_at(MULTISTART, fit.map_or(&none, |f| &f.multistart), 8)?;
        let multistart_max = src.count_at(
            MULTISTART_MAX,
            fit.map_or(&none, |f| &f.multistart_max),
            multistart.max(64),
        )?;
        if multistart_max < multistart {
            let at = fit.and_then(|f| f.multistart_max.as_ref().or(f.multistart.as_ref()));
            let why = format!(
                "fit.multistart_max = {multistart_max} is below fit.multistart = {multistart}: \
                 the most starts cannot be fewer than the first round"
            );
            return Err(match at {
                Some(v) => src.at_key(v, why),
                None => src.whole(why),
            });
        }
        Ok(FitSettings {
            per_tire: fit.and_then(|f| f.per_tire).unwrap_or(true),
            multistart,
            multistart_max,
            seed: fit.and_then(|f| f.seed).unwrap_or(1),
            loss,
            solver: match fit {
                None => SolverKeys::default(),
                Some(f) => solver_keys(f, src)?,
            },
            scale_covar: fit.and_then(|f| f.scale_covar).unwrap_or(true),
            profiles: fit.and_then(|f| f.profiles).unwrap_or(true),
            repeatability: match fit.and_then(|f| f.repeatability.as_ref()) {
                None => Repeatability::Auto,
                Some(s) => match s.get_ref().as_str() {
                    "auto" => Repeatability::Auto,
                    "off" => Repeatability::Off,
                    other => {
                        return Err(
                            src.at_key(s, format!("fit.repeatability = \"{other}\": auto or off"))
                        )
                    }
                },
            },
        })
    }
}

/// The solver keys of `[fit]` as written, each with its line; `x_scale`'s name checked.
fn solver_keys(f: &FitToml, src: &Source) -> Result<SolverKeys, IoError> {
    let num =
        |v: &Option<Spanned<f64>>| v.as_ref().map(|s| (*s.get_ref(), src.line(s.span().start)));
    Ok(SolverKeys {
        max_iterations: f
            .max_iterations
            .as_ref()
            .map(|s| (*s.get_ref(), src.line(s.span().start))),
        ftol: num(&f.ftol),
        xtol: num(&f.xtol),
        gtol: num(&f.gtol),
        step_bound: num(&f.step_bound),
        x_scale: match &f.x_scale {
            None => None,
            Some(s) => Some((
                match s.get_ref() {
                    XScaleToml::Name(n) if n == "jac" => XScaleKey::Jac,
                    XScaleToml::Name(n) => {
                        return Err(src.at_key(
                            s,
                            format!("fit.x_scale = \"{n}\": expected \"jac\", a number or a table of numbers per input"),
                        ))
                    }
                    XScaleToml::All(v) => XScaleKey::All(*v),
                    XScaleToml::Per(m) => XScaleKey::Per(m.clone()),
                },
                src.line(s.span().start),
            )),
        },
    })
}

/// The experiment's LM settings for a fit of `free` (x_scale tables name inputs).
pub fn lm_settings(
    exp: &super::Experiment,
    free: &[Parameter],
) -> Result<LmSettings, CalibrationError> {
    let keys = &exp.fit.solver;
    let d = LmSettings::default();
    let at =
        |line: usize, msg: String| CalibrationError::Io(IoError::at_line(&exp.file, line, msg));
    let line_of_key = |key: &str| -> usize {
        match key {
            "ftol" => keys.ftol.map(|v| v.1),
            "xtol" => keys.xtol.map(|v| v.1),
            "gtol" => keys.gtol.map(|v| v.1),
            "max_iterations" => keys.max_iterations.map(|v| v.1),
            "step_bound" => keys.step_bound.map(|v| v.1),
            "x_scale" => keys.x_scale.as_ref().map(|v| v.1),
            _ => None,
        }
        .unwrap_or(0)
    };
    let max_iterations = match keys.max_iterations {
        None => d.max_iterations,
        Some((v, _)) if v >= 1 => v as u64,
        Some((v, line)) => {
            return Err(at(
                line,
                format!("fit.max_iterations = {v}: must be at least 1"),
            ))
        }
    };
    let x_scale = match &keys.x_scale {
        None | Some((XScaleKey::Jac, _)) => XScale::Jacobian,
        Some((XScaleKey::All(v), _)) => XScale::Fixed(vec![*v; free.len()]),
        Some((XScaleKey::Per(m), line)) => {
            if let Some(unknown) = m
                .keys()
                .find(|name| !free.iter().any(|f| f.param.name() == name.as_str()))
            {
                let names: Vec<&str> = free.iter().map(|f| f.param.name()).collect();
                return Err(at(
                    *line,
                    format!(
                        "fit.x_scale.{unknown}: not a free input of this fit (free: {})",
                        names.join(", ")
                    ),
                ));
            }
            if free.iter().all(|f| m.contains_key(f.param.name())) {
                XScale::Fixed(free.iter().map(|f| m[f.param.name()]).collect())
            } else {
                return Err(at(
                    *line,
                    format!(
                        "fit.x_scale: give a size for every free input ({}), or \"jac\"",
                        free.iter()
                            .map(|f| f.param.name())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
    };
    let settings = LmSettings {
        ftol: keys.ftol.map_or(d.ftol, |v| v.0),
        xtol: keys.xtol.map_or(d.xtol, |v| v.0),
        gtol: keys.gtol.map_or(d.gtol, |v| v.0),
        max_iterations,
        step_bound: keys.step_bound.map_or(d.step_bound, |v| v.0),
        x_scale,
    };
    settings
        .validate()
        .map_err(|e| at(line_of_key(e.key), format!("fit.{e}")))?;
    Ok(settings)
}
