//! The paper's conclusions about the tread compound, checked against a study.
//!
//! Mousavi & Sandu (2020) §6 conclude, from tires B, C, G (B with the smallest E and
//! the smallest c_p), that a larger E lowers the viscous friction, that a larger c_p
//! lowers it too, and that B "has the highest friction coefficient"; their Table 2
//! has the wet area grow B < C < G, with c_p. Each claim is a direction of one output
//! in one input; a study with that input and output says whether its end-to-end
//! change over the input's range (the others at base) has that direction.

use super::settings::Output;
use super::{Study, StudyResult};
use crate::model::inputs::Param;

/// One claim of the paper: `output` moves in `direction` (+1 up, −1 down) as
/// `input` grows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Claim {
    pub input: Param,
    pub output: Output,
    pub direction: i8,
    /// Where the paper says it
    pub source: &'static str,
}

/// The claims, in the paper's words' order.
pub const CLAIMS: [Claim; 5] = [
    Claim {
        input: Param::YoungsModulus,
        output: Output::MuVisc,
        direction: -1,
        source: "§6: a larger E lowers the average viscous friction",
    },
    Claim {
        input: Param::YoungsModulus,
        output: Output::MuTotal,
        direction: -1,
        source: "§6: B, with the smallest E, has the highest friction",
    },
    Claim {
        input: Param::SpecificHeat,
        output: Output::MuVisc,
        direction: -1,
        source: "§6: a larger specific heat lowers the average viscous friction",
    },
    Claim {
        input: Param::SpecificHeat,
        output: Output::MuTotal,
        direction: -1,
        source: "§6: B, with the smallest specific heat, has the highest friction",
    },
    Claim {
        input: Param::SpecificHeat,
        output: Output::WetFraction,
        direction: 1,
        source: "Table 2: the wet area grows B < C < G, as c_p does",
    },
];

/// What a study says of a claim.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// The end-to-end change has the claimed direction
    Agrees,
    /// It has the opposite one
    Disagrees,
    /// The output does not move over the range, with the reason where it is known
    NoEffect(String),
}

impl Verdict {
    pub fn text(&self) -> String {
        match self {
            Verdict::Agrees => "agrees".into(),
            Verdict::Disagrees => "**disagrees**".into(),
            Verdict::NoEffect(why) => format!("no effect: {why}"),
        }
    }
}

/// One claim on one tire's study.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    pub claim: Claim,
    /// Δy over the input's range, the others at base
    pub range_change: f64,
    /// ∂ln y/∂ln θ at the base (None where undefined)
    pub elasticity: Option<f64>,
    pub verdict: Verdict,
}

/// Why `output` cannot move with `input` in this study, where the model says so;
/// `dry` when no chosen test has a wet cell at the base.
fn no_effect_reason(input: Param, output: Output, dry: bool) -> String {
    match (input, output) {
        (_, Output::MuVisc) if dry => {
            "no chosen test has wet contact, so there is no viscous friction to move".into()
        }
        (Param::YoungsModulus, _) if dry => {
            "no chosen test has wet contact, and E enters only through the film (κ, Eq. 12)".into()
        }
        (_, Output::WetFraction) if dry => {
            "no cell of the chosen tests melts anywhere over the range".into()
        }
        (Param::YoungsModulus, Output::WetFraction | Output::MuDry) => {
            "E enters the film only (κ, Eq. 12), not the temperature rise or μ_dry".into()
        }
        _ => "the output is flat over the range (a step of the wet set may lie outside it)".into(),
    }
}

/// The claims whose input and output the study has, checked on its result.
pub fn check(study: &Study, result: &StudyResult) -> Vec<Checked> {
    // Dry at the base: μ_visc (0 without wet contact) or the wet fraction says so.
    let dry = [Output::MuVisc, Output::WetFraction].iter().any(|w| {
        study
            .outputs
            .iter()
            .position(|o| o == w)
            .is_some_and(|o| result.base_outputs[o] == 0.0)
    });
    CLAIMS
        .iter()
        .filter_map(|c| {
            let j = study.inputs.iter().position(|i| i.param == c.input)?;
            let o = study.outputs.iter().position(|&o| o == c.output)?;
            let l = &result.local[o][j];
            let base = result.base_outputs[o];
            let rel = if base != 0.0 {
                (l.range_change / base).abs()
            } else {
                l.range_change.abs()
            };
            let verdict = if rel.is_nan() || rel <= 1e-12 {
                Verdict::NoEffect(no_effect_reason(c.input, c.output, dry))
            } else if (l.range_change > 0.0) == (c.direction > 0) {
                Verdict::Agrees
            } else {
                Verdict::Disagrees
            };
            Some(Checked {
                claim: *c,
                range_change: l.range_change,
                elasticity: l.elasticity,
                verdict,
            })
        })
        .collect()
}
