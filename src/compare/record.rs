//! `compare.json` as types: what `atiim compare` writes and what the report index
//! reads back into the same types. docs/formats.md "compare.json" documents each
//! field; a criterion without a finite value is `null`.

use super::{Compared, Comparison, Score, FORMULAS};
use crate::calibrate::fit::TireFit;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|x| x.is_finite())
}

/// The whole of `compare.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRecord {
    pub campaign: String,
    /// How each criterion is computed.
    pub formulas: String,
    pub experiments: Vec<ExperimentEntry>,
    /// Per tire, per experiment: its scores and fitted inputs.
    pub tires: BTreeMap<String, BTreeMap<String, ScoreRecord>>,
    pub ranked_first: Ranked,
    /// Per tire, the experiment whose σ scored every experiment, where the fits' σ
    /// differ (`[fit] repeatability = "auto"` estimates each fit's own)
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sigma_from: BTreeMap<String, String>,
    /// Per experiment, the joint fit's scores (experiments that share inputs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<BTreeMap<String, ScoreRecord>>,
    pub warnings: Vec<String>,
}

/// One compared experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentEntry {
    pub name: String,
    pub file: String,
    pub variant: String,
    pub loss: String,
}

/// The experiment ranked first by each criterion (`null`: no finite value).
pub type Firsts = BTreeMap<String, Option<String>>;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ranked {
    pub tires: BTreeMap<String, Firsts>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<Firsts>,
}

/// One held-out condition group of the cross-validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldRecord {
    pub group: String,
    #[serde(rename = "load_N")]
    pub load_n: f64,
    pub speed_mps: f64,
    #[serde(rename = "ice_temp_C")]
    pub ice_temp_c: f64,
    pub n_rows: usize,
    pub sum_sq: Option<f64>,
    pub failure: Option<String>,
    pub refit: BTreeMap<String, f64>,
    /// The held-out tests (of every tire, when a joint fit holds a group out of all)
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub test_ids: Vec<String>,
}

/// One fitted input as the comparison shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparedParam {
    pub value: f64,
    pub stderr: Option<f64>,
    pub vary: bool,
    pub unit: String,
    pub identifiability: String,
    pub truth: Option<f64>,
}

/// An experiment's scores on one tire (or jointly).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreRecord {
    pub status: String,
    pub n_data: Option<usize>,
    pub n_free: Option<usize>,
    pub chi2: Option<f64>,
    pub reduced_chi2: Option<f64>,
    pub aic: Option<f64>,
    pub aicc: Option<f64>,
    pub bic: Option<f64>,
    pub cv_rms: Option<f64>,
    pub cv_rows: usize,
    pub cv_note: Option<String>,
    pub cv_held_out: Vec<HeldRecord>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<BTreeMap<String, ComparedParam>>,
}

impl ScoreRecord {
    fn new(s: &Score, tf: Option<&TireFit>) -> Self {
        let c = s.criteria.as_ref();
        ScoreRecord {
            status: s.status.clone(),
            n_data: c.map(|c| c.n_data),
            n_free: c.map(|c| c.n_free),
            chi2: finite(c.map(|c| c.chi2)),
            reduced_chi2: finite(c.and_then(|c| c.reduced_chi2)),
            aic: finite(c.map(|c| c.aic)),
            aicc: finite(c.and_then(|c| c.aicc)),
            bic: finite(c.map(|c| c.bic)),
            cv_rms: finite(s.cv.rms),
            cv_rows: s.cv.n_rows(),
            cv_note: s.cv.note.clone(),
            cv_held_out: s
                .cv
                .held
                .iter()
                .map(|h| HeldRecord {
                    group: h.group.label(),
                    load_n: h.group.load,
                    speed_mps: h.group.speed,
                    ice_temp_c: h.group.ice_temp_c,
                    n_rows: h.n_rows,
                    sum_sq: finite(h.sum_sq),
                    failure: h.failure.clone(),
                    refit: h.refit.iter().cloned().collect(),
                    test_ids: h.group.tests.clone(),
                })
                .collect(),
            params: tf.map(|tf| {
                tf.rows
                    .iter()
                    .map(|r| {
                        (
                            r.name().to_string(),
                            ComparedParam {
                                value: r.value,
                                stderr: r.stderr,
                                vary: r.vary,
                                unit: r.unit().to_string(),
                                identifiability: r.identifiability.name().to_string(),
                                truth: r.truth,
                            },
                        )
                    })
                    .collect()
            }),
        }
    }
}

fn firsts(c: &Comparison, best: &[(&str, Option<usize>)]) -> Firsts {
    best.iter()
        .map(|(k, i)| (k.to_string(), i.map(|i| c.experiments[i].name.clone())))
        .collect()
}

fn tire_fit<'a>(e: &'a Compared, tire: &str) -> Option<&'a TireFit> {
    e.fit.tires.iter().find(|t| t.tire == tire)
}

impl CompareRecord {
    pub fn new(c: &Comparison) -> Self {
        let mut tires = BTreeMap::new();
        let mut ranked = BTreeMap::new();
        for (k, t) in c.tires.iter().enumerate() {
            let per = c
                .experiments
                .iter()
                .map(|e| {
                    (
                        e.name.clone(),
                        ScoreRecord::new(&e.scores[k], tire_fit(e, t)),
                    )
                })
                .collect();
            tires.insert(t.clone(), per);
            ranked.insert(t.clone(), firsts(c, &c.best_on_tire(k)));
        }
        let any_joint = c.experiments.iter().any(|e| e.joint.is_some());
        CompareRecord {
            campaign: c.campaign.clone(),
            formulas: FORMULAS.to_string(),
            experiments: c
                .experiments
                .iter()
                .map(|e| ExperimentEntry {
                    name: e.name.clone(),
                    file: e.file.display().to_string(),
                    variant: e.variant.clone(),
                    loss: e.fit.loss.name().to_string(),
                })
                .collect(),
            tires,
            sigma_from: c
                .tires
                .iter()
                .zip(&c.sigma_from)
                .filter_map(|(t, i)| Some((t.clone(), c.experiments[(*i)?].name.clone())))
                .collect(),
            ranked_first: Ranked {
                tires: ranked,
                joint: any_joint.then(|| firsts(c, &c.best_joint())),
            },
            joint: any_joint.then(|| {
                c.experiments
                    .iter()
                    .filter_map(|e| {
                        Some((e.name.clone(), ScoreRecord::new(e.joint.as_ref()?, None)))
                    })
                    .collect()
            }),
            warnings: c.warnings.clone(),
        }
    }

    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }
}

/// The whole of `campaigns.json`: one experiment on two campaigns
/// ([`super::campaigns`]); docs/formats.md "campaigns.json".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignsRecord {
    pub experiment: String,
    pub file: String,
    /// The campaign folders as given, first and second
    pub campaigns: [String; 2],
    /// Their names (campaign.toml `name`)
    pub names: [String; 2],
    /// How shift, stderr, z and the verdict are computed
    pub method: String,
    pub tires: BTreeMap<String, TireShiftRecord>,
    pub warnings: Vec<String>,
}

/// One tire on both campaigns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TireShiftRecord {
    pub status: [String; 2],
    pub n_tests: [usize; 2],
    pub reduced_chi2: [Option<f64>; 2],
    /// Per free input
    pub inputs: BTreeMap<String, ShiftRecord>,
}

/// One free input on both campaigns, in SI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShiftRecord {
    pub unit: String,
    pub value: [f64; 2],
    pub stderr: [Option<f64>; 2],
    /// second − first
    pub shift: f64,
    /// √(stderr₁² + stderr₂²)
    pub shift_stderr: Option<f64>,
    pub z: Option<f64>,
    /// "consistent", "possible shift", "shifted" or "not compared"
    pub verdict: String,
    /// Why not compared
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<f64>,
}

impl CampaignsRecord {
    pub fn new(c: &super::campaigns::CampaignComparison) -> Self {
        let shown = |p: &std::path::Path| p.display().to_string();
        CampaignsRecord {
            experiment: c.experiment.clone(),
            file: shown(&c.file),
            campaigns: [shown(&c.campaigns[0]), shown(&c.campaigns[1])],
            names: c.names.clone(),
            method: super::campaigns::METHOD.to_string(),
            tires: c
                .tires
                .iter()
                .map(|t| {
                    let inputs = t
                        .inputs
                        .iter()
                        .map(|s| {
                            (
                                s.param.name().to_string(),
                                ShiftRecord {
                                    unit: s.param.unit().to_string(),
                                    value: [s.a.0, s.b.0],
                                    stderr: [finite(s.a.1), finite(s.b.1)],
                                    shift: s.shift,
                                    shift_stderr: finite(s.stderr),
                                    z: finite(s.z),
                                    verdict: s.verdict.name().to_string(),
                                    reason: s.verdict.reason().map(String::from),
                                    truth: s.truth,
                                },
                            )
                        })
                        .collect();
                    (
                        t.tire.clone(),
                        TireShiftRecord {
                            status: t.status.clone(),
                            n_tests: t.n_tests,
                            reduced_chi2: [finite(t.reduced_chi2[0]), finite(t.reduced_chi2[1])],
                            inputs,
                        },
                    )
                })
                .collect(),
            warnings: c.warnings.clone(),
        }
    }

    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }

    /// Per tire, one line: the inputs that shifted (or possibly did), else that
    /// every compared input agrees, with the largest |z|.
    pub fn bottom_lines(&self) -> Vec<String> {
        self.tires
            .iter()
            .map(|(t, tr)| {
                let moved: Vec<String> = tr
                    .inputs
                    .iter()
                    .filter(|(_, s)| s.verdict == "shifted" || s.verdict == "possible shift")
                    .map(|(n, s)| {
                        format!(
                            "{n} {} (z = {})",
                            s.verdict,
                            crate::format::short(s.z.unwrap_or(f64::NAN))
                        )
                    })
                    .collect();
                let compared: Vec<(&String, f64)> = tr
                    .inputs
                    .iter()
                    .filter_map(|(n, s)| Some((n, s.z?.abs())))
                    .collect();
                if !moved.is_empty() {
                    format!("tire {t}: {}", moved.join(", "))
                } else if let Some((n, z)) =
                    compared.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1))
                {
                    format!(
                        "tire {t}: the {} compared inputs agree (each within ±{} standard errors; the largest shift {n})",
                        compared.len(),
                        crate::format::short(z)
                    )
                } else {
                    format!("tire {t}: no input compared")
                }
            })
            .collect()
    }
}
