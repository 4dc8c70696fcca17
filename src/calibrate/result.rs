//! One result row per input of a tire's fit: what `fit.json`, `report.md`, the HTML
//! report and the command line all render, built once from the fit.

use super::uncertainty::NotIdentifiable;
use crate::model::inputs::{Param, Transform};
use crate::parameters::Prior;

/// Which bound an input ended on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundSide {
    Lower,
    Upper,
}

impl BoundSide {
    pub fn name(self) -> &'static str {
        match self {
            BoundSide::Lower => "lower",
            BoundSide::Upper => "upper",
        }
    }
}

/// How well the data determine an input.
#[derive(Debug, Clone, PartialEq)]
pub enum Identifiability {
    /// Held fixed: not fitted
    Fixed,
    Identifiable,
    /// With the reason, in words (names the other inputs involved)
    NotIdentifiable(String),
    /// The data do not determine it (the reason, in words) but its prior does
    PriorDetermined(String),
    /// No result: the fit failed before its uncertainty
    Unknown,
}

impl Identifiability {
    /// The word `fit.json` writes under `identifiability`.
    pub fn name(&self) -> &'static str {
        match self {
            Identifiability::Fixed => "fixed",
            Identifiability::Identifiable => "identifiable",
            Identifiability::NotIdentifiable(_) => "not-identifiable",
            Identifiability::PriorDetermined(_) => "prior-determined",
            Identifiability::Unknown => "unknown",
        }
    }
    pub fn is_identifiable(&self) -> bool {
        *self == Identifiability::Identifiable
    }
    pub fn reason(&self) -> Option<&str> {
        match self {
            Identifiability::NotIdentifiable(r) | Identifiability::PriorDetermined(r) => Some(r),
            _ => None,
        }
    }
}

/// One input of one tire's fit, all in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRow {
    pub param: Param,
    /// Fitted (true) or held (false)
    pub vary: bool,
    pub value: f64,
    pub stderr: Option<f64>,
    /// Linearised 95 % interval
    pub ci95: Option<(f64, f64)>,
    /// Profile-likelihood 95 % interval (None: no profile; an end None: not
    /// reached within the profile's grid)
    pub profile_ci95: Option<(Option<f64>, Option<f64>)>,
    pub identifiability: Identifiability,
    /// The bound the input ended on, if any
    pub at_bound: Option<BoundSide>,
    /// Start and bounds of a fitted input
    pub start: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub transform: Transform,
    /// The synthetic campaign's true value
    pub truth: Option<f64>,
    pub prior: Option<Prior>,
    /// One value for all tires (a joint fit)
    pub shared: bool,
    /// Where a held input's value came from (the fixed file, the experiment, the
    /// compound, a default); None for a fitted one
    pub source: Option<crate::resolve::Source>,
}

impl ParamRow {
    pub fn name(&self) -> &'static str {
        self.param.name()
    }
    pub fn unit(&self) -> &'static str {
        self.param.unit()
    }
    /// stderr / |value|
    pub fn rel_stderr(&self) -> Option<f64> {
        self.stderr.map(|s| s / self.value.abs())
    }
    /// (value − truth)/stderr
    pub fn z_vs_truth(&self) -> Option<f64> {
        match (self.truth, self.stderr) {
            (Some(t), Some(s)) if s > 0.0 => Some((self.value - t) / s),
            _ => None,
        }
    }
}

/// The reason an input is not identifiable, in words.
pub fn reason_text(n: &NotIdentifiable, names: &[&str]) -> String {
    match n {
        NotIdentifiable::AtBound => "pinned at a bound".into(),
        NotIdentifiable::FlatColumn { norm } => format!("no data depends on it (‖J‖ = {norm:.1e})"),
        NotIdentifiable::Imprecise { rel_stderr } => format!(
            "relative stderr {:.3e} % exceeds {} %: the data do not bound it",
            100.0 * rel_stderr,
            100.0 * super::uncertainty::MAX_REL_STDERR
        ),
        NotIdentifiable::IntervalAtBound { upper } => format!(
            "its 95 % interval reaches the {} bound{}",
            if *upper { "upper" } else { "lower" },
            if *upper { " or infinity" } else { "" }
        ),
        NotIdentifiable::FlatCombination {
            singular_ratio,
            with,
        } => {
            let with: Vec<&str> = with.iter().map(|&k| names[k]).collect();
            format!(
                "in a nearly flat combination{} (singular value {singular_ratio:.1e} of the largest)",
                if with.is_empty() {
                    String::new()
                } else {
                    format!(" with {}", with.join(", "))
                }
            )
        }
    }
}
