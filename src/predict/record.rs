//! `predict.json`: a prediction as a typed record (serde derive), in the units of
//! the campaign's tables (slip ratio, m/s, N, kPa, °C) with each key's unit in its
//! name; it reads back into the same type.

use super::{BandMethod, CurvePoint, MapSource, Prediction, TireCurve, Variable};
use crate::units::{to_celsius, to_kpa};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The whole of predict.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictRecord {
    pub kind: String,
    pub experiment: String,
    pub experiment_file: String,
    pub campaign: String,
    pub synthetic_campaign: bool,
    /// The model variant, in a sentence
    pub model: String,
    /// `direct` (μ_total F_z with the slip's sign) or `brush` (the signed brush force)
    pub observation: String,
    /// The curve: `mu` = F_x / F_z, signed as Eq. 30 (braking < 0 < traction)
    pub quantity: String,
    pub sweep: SweepRecord,
    pub band: BandRecord,
    pub tires: BTreeMap<String, TireRecord>,
    pub warnings: Vec<String>,
    /// Why the ice temperature is held where it is, where it was chosen among the
    /// tested ones (the temperature where the compounds differ most)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_choice: Option<String>,
}

/// The swept variable and its grid, in its column's unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    pub variable: Variable,
    /// The column of curves.csv that holds it
    pub column: String,
    pub from: f64,
    pub to: f64,
    pub points: usize,
}

/// How the band was made.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BandRecord {
    pub method: BandMethod,
    pub level: f64,
    pub description: String,
}

/// Conditions in the tables' units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct ConditionsRecord {
    pub slip: f64,
    pub speed_mps: f64,
    pub load_N: f64,
    pub ice_temp_C: f64,
    pub inflation_kPa: f64,
    pub tire_temp_C: f64,
}

impl From<&super::Conditions> for ConditionsRecord {
    fn from(c: &super::Conditions) -> Self {
        ConditionsRecord {
            slip: c.slip,
            speed_mps: c.speed,
            load_N: c.load,
            ice_temp_C: to_celsius(c.ice_temp_k),
            inflation_kPa: to_kpa(c.inflation),
            tire_temp_C: to_celsius(c.tire_temp_k),
        }
    }
}

/// One grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointRecord {
    #[serde(flatten)]
    pub conditions: ConditionsRecord,
    pub mode: String,
    pub map: MapSource,
    pub mu: f64,
    pub mu_sd: f64,
    pub mu_lo95: f64,
    pub mu_hi95: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu_truth: Option<f64>,
}

/// A measured test at the held conditions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredRecord {
    pub test_id: String,
    /// The swept variable, in its column's unit
    pub x: f64,
    pub mu: f64,
    pub mu_sigma: f64,
}

/// One tire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TireRecord {
    /// The held conditions (the swept one: the grid's start)
    pub held: ConditionsRecord,
    /// The test whose conditions are held (the tire's typical one)
    pub typical_test: String,
    /// Held conditions given on the command line instead of the typical test's
    pub given: Vec<Variable>,
    /// Free inputs with no standard error: held at the estimate, not in the band
    pub left_out_of_band: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub posterior_draws: Option<usize>,
    /// Where the draws come from: a posterior folder's chains, or sampled now
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub posterior_draws_from: Option<String>,
    pub points: Vec<PointRecord>,
    pub measured: Vec<MeasuredRecord>,
}

/// The column of curves.csv that holds a variable.
pub fn column(v: Variable) -> &'static str {
    match v {
        Variable::Slip => "slip",
        Variable::Speed => "speed_mps",
        Variable::Load => "load_N",
        Variable::IceTemp => "ice_temp_C",
    }
}

fn point(p: &CurvePoint) -> PointRecord {
    PointRecord {
        conditions: (&p.conditions).into(),
        mode: p.mode.name().to_string(),
        map: p.map.clone(),
        mu: p.mu,
        mu_sd: p.sd,
        mu_lo95: p.lo,
        mu_hi95: p.hi,
        mu_truth: p.truth,
    }
}

fn tire(c: &TireCurve, v: Variable) -> TireRecord {
    TireRecord {
        held: (&c.held).into(),
        typical_test: c.typical_test.clone(),
        given: c.given.clone(),
        left_out_of_band: c.left_out.clone(),
        posterior_draws: c.draws,
        posterior_draws_from: c.draws_source.clone(),
        points: c.points.iter().map(point).collect(),
        measured: c
            .measured
            .iter()
            .map(|m| MeasuredRecord {
                test_id: m.test_id.clone(),
                x: v.from_si(m.x),
                mu: m.mu,
                mu_sigma: m.sigma,
            })
            .collect(),
    }
}

impl PredictRecord {
    pub fn new(p: &Prediction) -> PredictRecord {
        let v = p.sweep.variable;
        PredictRecord {
            kind: "predict".into(),
            experiment: p.experiment.clone(),
            experiment_file: p.experiment_file.display().to_string(),
            campaign: p.campaign.clone(),
            synthetic_campaign: p.synthetic,
            model: p.variant.clone(),
            observation: match p.observation {
                crate::model::variant::Observation::Direct => "direct".into(),
                crate::model::variant::Observation::Brush => "brush".into(),
            },
            quantity: "mu = F_x / F_z, signed (braking < 0 < traction)".into(),
            sweep: SweepRecord {
                variable: v,
                column: column(v).into(),
                from: v.from_si(p.sweep.lo),
                to: v.from_si(p.sweep.hi),
                points: p.sweep.n,
            },
            band: BandRecord {
                method: p.band,
                level: 0.95,
                description: p.band.sentence().into(),
            },
            tires: p
                .curves
                .iter()
                .map(|c| (c.tire.clone(), tire(c, v)))
                .collect(),
            warnings: p.warnings.clone(),
            held_choice: p.held_choice.clone(),
        }
    }
}
