//! `plan.json` as types: what `atiim plan` writes beside plan.csv and plan.md, and
//! what any later reader reads back into the same types (docs/formats.md "Test
//! plans"). Numbers in SI, each input with its unit; relative standard errors as
//! fractions.

use super::{Allocation, Plan, REL_STDERR_GOAL};
use crate::calibrate::record::finite;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole of `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
    pub experiment: String,
    pub campaign: String,
    pub candidates_file: String,
    pub settings: PlanSettingsRecord,
    /// Candidates within the limits, and how many were set aside by them
    pub n_candidates: usize,
    pub n_excluded: usize,
    /// Fewer tests chosen than asked: no remaining candidate adds information
    pub exhausted: bool,
    /// The predicted relative standard error every input is aimed at
    pub rel_stderr_goal: f64,
    /// Per entry of the fitted vector (`B.f`, or `f` when shared or alone)
    pub inputs: BTreeMap<String, PlanInputRecord>,
    /// The chosen tests, in rank order
    pub chosen: Vec<ChosenRecord>,
    /// The fit's quality warnings per tire, as the fit report words them
    pub fit_warnings: BTreeMap<String, Vec<String>>,
}

/// The settings the plan ran with (the table's, with the command line's over them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSettingsRecord {
    pub n: usize,
    /// `per-tire` or `joint`
    pub allocation: String,
    /// The input whose variance the plan minimises (None: `criterion`)
    pub target: Option<String>,
    /// Without a target: `weakest` (the least-determined input first) or `d-optimal`
    #[serde(default = "d_optimal")]
    pub criterion: String,
    pub seed: u64,
}

/// A record written before plans had a criterion was D-optimal.
fn d_optimal() -> String {
    "d-optimal".into()
}

/// One input of the fitted vector: its estimate and predicted standard errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanInputRecord {
    pub tire: Option<String>,
    pub param: String,
    pub unit: String,
    pub value: f64,
    pub fit_stderr: Option<f64>,
    /// Predicted with the data taken (the campaign's stated noise), SI
    pub stderr_before: Option<f64>,
    /// After every chosen test, SI
    pub stderr_after: Option<f64>,
    pub rel_stderr_after: Option<f64>,
}

/// One chosen test, as synth would make it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChosenRecord {
    pub rank: usize,
    pub id: String,
    pub tire: String,
    pub mode: String,
    #[serde(rename = "load_N")]
    pub load_n: f64,
    #[serde(rename = "inflation_kPa")]
    pub inflation_kpa: f64,
    #[serde(rename = "tire_temp_C")]
    pub tire_temp_c: f64,
    #[serde(rename = "ice_temp_C")]
    pub ice_temp_c: f64,
    pub speed_mps: f64,
    pub slip: f64,
    /// Where its contact patch comes from
    pub map: String,
    /// The criterion's gain (log det, or variance in the fitted coordinate)
    pub gain: f64,
    /// Predicted stderr of every input after this test and all before it, SI
    pub stderr: BTreeMap<String, Option<f64>>,
}

impl PlanRecord {
    pub fn new(p: &Plan) -> Self {
        let after = p.chosen.last().map_or(&p.base_stderr, |c| &c.stderr);
        let inputs = p
            .coordinates
            .iter()
            .enumerate()
            .map(|(k, c)| {
                (
                    c.name.clone(),
                    PlanInputRecord {
                        tire: c.tire.clone(),
                        param: c.param.name().to_string(),
                        unit: c.param.unit().to_string(),
                        value: c.value,
                        fit_stderr: c.fit_stderr.and_then(finite),
                        stderr_before: finite(p.base_stderr[k]),
                        stderr_after: finite(after[k]),
                        rel_stderr_after: finite(p.relative(k, after[k])),
                    },
                )
            })
            .collect();
        let chosen = p
            .chosen
            .iter()
            .enumerate()
            .map(|(i, ch)| {
                let c = &ch.candidate;
                ChosenRecord {
                    rank: i + 1,
                    id: c.id.clone(),
                    tire: c.tire.clone(),
                    mode: c.mode.name().to_string(),
                    load_n: c.load_n,
                    inflation_kpa: c.inflation_kpa,
                    tire_temp_c: c.tire_temp_c,
                    ice_temp_c: c.ice_temp_c,
                    speed_mps: c.speed_mps,
                    slip: c.slip,
                    map: ch.map.describe(),
                    gain: ch.gain,
                    stderr: p
                        .coordinates
                        .iter()
                        .zip(&ch.stderr)
                        .map(|(co, s)| (co.name.clone(), finite(*s)))
                        .collect(),
                }
            })
            .collect();
        PlanRecord {
            experiment: p.experiment.clone(),
            campaign: p.campaign.clone(),
            candidates_file: p.candidates_file.display().to_string(),
            settings: PlanSettingsRecord {
                n: p.settings.n,
                allocation: p
                    .settings
                    .allocation
                    .unwrap_or(Allocation::Joint)
                    .name()
                    .to_string(),
                target: p.settings.target.map(|t| t.name().to_string()),
                criterion: p.settings.criterion.name().into(),
                seed: p.settings.seed,
            },
            n_candidates: p.n_candidates,
            n_excluded: p.excluded.len(),
            exhausted: p.exhausted,
            rel_stderr_goal: REL_STDERR_GOAL,
            inputs,
            chosen,
            fit_warnings: p
                .fit
                .tires
                .iter()
                .map(|t| (t.tire.clone(), crate::calibrate::quality::warnings(t)))
                .collect(),
        }
    }

    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }
}
