//! The solver settings of an experiment: the `[fit]` keys as written over the
//! solver's defaults ([`LmSettings::default`]), checked by [`LmSettings::validate`]
//! with the error naming the file, the line and the key.

use super::lm::{LmSettings, XScale};
use super::CalibrationError;
use crate::io::experiment::{Experiment, XScaleKey};
use crate::io::IoError;
use crate::parameters::Parameter;

/// The experiment's LM settings for a fit of `free` (x_scale tables name inputs).
pub fn lm_settings(exp: &Experiment, free: &[Parameter]) -> Result<LmSettings, CalibrationError> {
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
