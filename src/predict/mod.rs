//! `atiim predict`: the fitted model on a dense grid of one condition (slip, speed,
//! load or ice temperature), the others held, with a 95 % band — as a value
//! ([`Prediction`]) that the report layer writes out.
//!
//! Per tire, from the fit's own problem (`TireFit.problem`: its prepared tests, free
//! inputs and film solver) and its estimate ẑ:
//!
//! - **Held conditions.** The tire's typical test: the one nearest the medians of
//!   its tests' load, inflation, tire and ice temperature and speed (relative
//!   differences in load, inflation and speed, kelvins in the temperatures; the
//!   swept variable left out; a condition given on the command line replaces its
//!   median). The nominal values of that test's condition group
//!   ([`crate::io::conditions`]) are held, each given one replacing its own; its
//!   rubber (at its tire temperature) is the grid's. The slip, when not swept,
//!   is held at the median slip of the tire's braking tests (of all its tests
//!   without braking ones).
//! - **Grid tests.** Each grid value is a test of the same problem on the tire's
//!   measured map nearest in load and slip among those within the campaign's
//!   `load_tolerance` of the held load and inflation, else on the synthetic patch
//!   model at that load, inflation and slip ([`crate::synth::patch`], no noise) —
//!   said per row. Mode: braking for s < 0, traction for s > 0, free rolling at 0.
//! - **Prediction.** The force the fit's observation predicts, signed as Eq. 30
//!   (braking < 0 < traction): under the direct observation μ_total F_z with the
//!   sign of the slip (traction at s = 0); under the brush one the signed brush
//!   force. The curve is μ = F_x/F_z.
//! - **Band** ([`band`]): the delta method on the fit's covariance (inputs without
//!   a standard error held at the estimate, and named), or the quantiles over
//!   posterior draws handed in by the caller (fitted coordinates, one vector per
//!   draw).
//! - **Measured points**: the tire's tests whose condition group's nominal values
//!   match the held ones within the grouping tolerances (5 % load, speed and
//!   inflation, 0.5 K), at the held slip within 5 % unless slip is swept, at their
//!   signed F_x/F_z.
//! - **Truth** (synthetic campaigns): the same grid at the campaign's true
//!   parameters (an input without one at the estimate).
//!
//! The loss is taken as the fit took it only through its covariance; a robust
//! loss's weights do not enter the prediction.

pub mod band;
pub mod record;
pub mod settings;

pub use settings::{BandMethod, HeldOverrides, PredictSettings, Sweep, Variable};

use crate::calibrate::fit::ExperimentFit;
use crate::calibrate::problem::TireProblem;
use crate::calibrate::CalibrationError;
use crate::io::campaign::{Campaign, Mode, TestPoint};
use crate::io::conditions::{ConditionGroups, GroupSettings, SetPoint};
use crate::io::IoError;
use crate::model::inputs::Operation;
use crate::model::variant::Observation;
use crate::model::ModelError;
use crate::resolve::PreparedTest;
pub use crate::synth::maps::MapSource;
use crate::synth::maps::{TireMaps, Wanted};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// What stops a prediction.
#[derive(Debug, thiserror::Error)]
pub enum PredictError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error("{context}: {source}")]
    Model { context: String, source: ModelError },
    #[error("{0}")]
    Input(String),
}

/// The conditions of one test (SI; temperatures in K).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Conditions {
    pub slip: f64,
    /// m/s
    pub speed: f64,
    /// N
    pub load: f64,
    /// K
    pub ice_temp_k: f64,
    /// Pa
    pub inflation: f64,
    /// K
    pub tire_temp_k: f64,
}

impl Conditions {
    fn of(t: &TestPoint) -> Conditions {
        Conditions {
            slip: t.slip,
            speed: t.speed,
            load: t.load,
            ice_temp_k: crate::units::from_celsius(t.ice_temp_c),
            inflation: t.inflation,
            tire_temp_k: crate::units::from_celsius(t.tire_temp_c),
        }
    }
    /// A condition group's nominal values (slip 0).
    fn nominal(n: &SetPoint) -> Conditions {
        Conditions {
            slip: 0.0,
            speed: n.speed,
            load: n.load,
            ice_temp_k: crate::units::from_celsius(n.ice_temp_c),
            inflation: n.inflation,
            tire_temp_k: crate::units::from_celsius(n.tire_temp_c),
        }
    }
    /// The swept variable's value.
    pub fn get(&self, v: Variable) -> f64 {
        match v {
            Variable::Slip => self.slip,
            Variable::Speed => self.speed,
            Variable::Load => self.load,
            Variable::IceTemp => self.ice_temp_k,
        }
    }
    fn set(&mut self, v: Variable, x: f64) {
        match v {
            Variable::Slip => self.slip = x,
            Variable::Speed => self.speed = x,
            Variable::Load => self.load = x,
            Variable::IceTemp => self.ice_temp_k = x,
        }
    }
}

/// One grid point of a curve.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePoint {
    pub conditions: Conditions,
    pub mode: Mode,
    pub map: MapSource,
    /// Signed F_x / F_z at the estimate
    pub mu: f64,
    /// Standard deviation of μ (delta method; the draws' spread with posterior bands)
    pub sd: f64,
    /// The 95 % band of μ
    pub lo: f64,
    pub hi: f64,
    /// μ at the campaign's true parameters (synthetic campaigns)
    pub truth: Option<f64>,
}

/// A measured test at the held conditions.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeasuredPoint {
    pub test_id: String,
    /// The swept variable's value, SI
    pub x: f64,
    /// Signed F_x / F_z as measured
    pub mu: f64,
    /// σ of F_x / F_z
    pub sigma: f64,
}

/// One tire's predicted curve.
#[derive(Debug, Clone, PartialEq)]
pub struct TireCurve {
    pub tire: String,
    /// The held conditions (the swept one at the grid's start)
    pub held: Conditions,
    /// The typical test the held conditions come from
    pub typical_test: String,
    /// The held conditions given on the command line
    pub given: Vec<Variable>,
    pub points: Vec<CurvePoint>,
    pub measured: Vec<MeasuredPoint>,
    /// Free inputs held at the estimate in the band (no standard error)
    pub left_out: Vec<String>,
    /// Draws the posterior band is made of (None: delta method)
    pub draws: Option<usize>,
    /// Where the draws come from (a posterior folder's chains, or sampled now)
    pub draws_source: Option<String>,
    /// Where the curve leaves the conditions the tire was tested at, in words
    pub extrapolates: Vec<String>,
}

/// The whole prediction.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub experiment: String,
    pub experiment_file: PathBuf,
    pub campaign: String,
    pub synthetic: bool,
    /// The model variant, in a sentence
    pub variant: String,
    pub observation: Observation,
    pub sweep: Sweep,
    pub band: BandMethod,
    pub curves: Vec<TireCurve>,
    pub warnings: Vec<String>,
    /// Why the ice temperature is held where it is, when [`predict_where_compounds_differ`]
    /// chose it among the tested ones
    pub held_choice: Option<String>,
}

/// The median (NaN for no values).
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The tire's typical test and the conditions held: see the module docs.
fn held_conditions<'a>(
    tests: &[&'a TestPoint],
    groups: &ConditionGroups,
    sweep: Variable,
    given: &HeldOverrides,
) -> Option<(&'a TestPoint, Conditions)> {
    let all: Vec<Conditions> = tests.iter().map(|t| Conditions::of(t)).collect();
    let med = |g: fn(&Conditions) -> f64| median(all.iter().map(g).collect());
    let target = Conditions {
        slip: 0.0,
        speed: given.speed.unwrap_or_else(|| med(|c| c.speed)),
        load: given.load.unwrap_or_else(|| med(|c| c.load)),
        ice_temp_k: given.ice_temp_k.unwrap_or_else(|| med(|c| c.ice_temp_k)),
        inflation: med(|c| c.inflation),
        tire_temp_k: med(|c| c.tire_temp_k),
    };
    let rel = |a: f64, b: f64| ((a - b) / b.abs().max(f64::MIN_POSITIVE)).abs();
    let distance = |c: &Conditions| {
        let mut d = rel(c.inflation, target.inflation) + (c.tire_temp_k - target.tire_temp_k).abs();
        if sweep != Variable::Load {
            d += rel(c.load, target.load);
        }
        if sweep != Variable::Speed {
            d += rel(c.speed, target.speed);
        }
        if sweep != Variable::IceTemp {
            d += (c.ice_temp_k - target.ice_temp_k).abs();
        }
        d
    };
    let k = (0..tests.len()).min_by(|&a, &b| distance(&all[a]).total_cmp(&distance(&all[b])))?;
    // The typical test's condition group's nominal values, not its run's jitter.
    let mut held = match groups.group_of(&tests[k].id) {
        Some(g) => Conditions::nominal(&g.nominal),
        None => all[k],
    };
    let braking: Vec<f64> = tests
        .iter()
        .filter(|t| t.mode == Mode::Braking)
        .map(|t| t.slip)
        .collect();
    held.slip = given.slip.unwrap_or_else(|| {
        if braking.is_empty() {
            med(|c| c.slip)
        } else {
            median(braking)
        }
    });
    if let Some(v) = given.speed {
        held.speed = v;
    }
    if let Some(v) = given.load {
        held.load = v;
    }
    if let Some(v) = given.ice_temp_k {
        held.ice_temp_k = v;
    }
    Some((tests[k], held))
}

impl Conditions {
    /// What a grid point at these conditions asks [`TireMaps`] for.
    fn wanted(&self) -> Wanted {
        Wanted {
            load: self.load,
            inflation: self.inflation,
            slip: self.slip,
            temperatures_c: Some((
                crate::units::to_celsius(self.tire_temp_k),
                crate::units::to_celsius(self.ice_temp_k),
            )),
        }
    }
}

/// The tests at the held conditions (all but the swept one), signed F_x/F_z: those
/// whose condition group's nominal values are within the grouping tolerances of the
/// held ones ([`GroupSettings::DEFAULT`]), at the held slip (within 5 %) unless slip
/// is swept.
fn measured_at(
    maps: &TireMaps,
    groups: &ConditionGroups,
    held: &Conditions,
    sweep: Variable,
) -> Vec<MeasuredPoint> {
    let s = GroupSettings::DEFAULT;
    let rel = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs();
    let mut out: Vec<MeasuredPoint> = maps
        .measured
        .iter()
        .filter(|(t, _, _, _)| {
            let c = match groups.group_of(&t.id) {
                Some(g) => Conditions {
                    slip: t.slip,
                    ..Conditions::nominal(&g.nominal)
                },
                None => Conditions::of(t),
            };
            let same = |v: Variable| {
                sweep == v
                    || match v {
                        Variable::Slip => {
                            (c.slip - held.slip).abs() <= (0.05 * held.slip.abs()).max(1e-9)
                        }
                        Variable::Speed => rel(c.speed, held.speed, s.speed_rel),
                        Variable::Load => rel(c.load, held.load, s.load_rel),
                        Variable::IceTemp => (c.ice_temp_k - held.ice_temp_k).abs() <= s.temp_k,
                    }
            };
            Variable::ALL.iter().all(|&v| same(v))
                && rel(c.inflation, held.inflation, s.inflation_rel)
                && (c.tire_temp_k - held.tire_temp_k).abs() <= s.temp_k
        })
        .map(|(t, _, _, _)| MeasuredPoint {
            test_id: t.id.clone(),
            x: Conditions::of(t).get(sweep),
            mu: t.fx / t.load,
            sigma: t.fx_sigma / t.load,
        })
        .collect();
    out.sort_by(|a, b| a.x.total_cmp(&b.x));
    out
}

/// The mode a grid point runs in: by the sign of its slip.
fn mode_of(slip: f64) -> Mode {
    if slip < 0.0 {
        Mode::Braking
    } else if slip > 0.0 {
        Mode::Traction
    } else {
        Mode::FreeRolling
    }
}

/// A grid's tests, and each one's conditions and map.
type GridTests = (Vec<PreparedTest>, Vec<(Conditions, MapSource)>);

/// The grid's tests (from the typical test's prepared one) and each one's map.
fn grid_tests(
    maps: &mut TireMaps,
    template: &PreparedTest,
    held: &Conditions,
    sweep: &Sweep,
    ctx: &str,
) -> Result<GridTests, PredictError> {
    let mut tests = Vec::with_capacity(sweep.n);
    let mut where_ = Vec::with_capacity(sweep.n);
    for (i, x) in sweep.values().into_iter().enumerate() {
        let mut c = *held;
        c.set(sweep.variable, x);
        let (patch, source) = maps
            .patch(&c.wanted())
            .map_err(|source| PredictError::Model {
                context: format!("{ctx}: the synthetic patch of grid point {i}"),
                source,
            })?;
        let ice_c = crate::units::to_celsius(c.ice_temp_k);
        let mut t = template.clone();
        t.id = format!("grid-{i}");
        t.mode = mode_of(c.slip);
        t.patch = patch;
        t.op = Operation::from_celsius(c.speed, c.slip, ice_c);
        t.ice_temp_c = ice_c;
        t.load = c.load;
        t.fx_abs = 0.0;
        t.fx = 0.0;
        t.fx_sigma = 1.0;
        t.dt_meas = None;
        t.thermal = None;
        tests.push(t);
        where_.push((c, source));
    }
    Ok((tests, where_))
}

/// The signed μ = F_x/F_z of every test of `grid` at z.
pub fn signed_mu(grid: &TireProblem, z: &[f64]) -> Result<Vec<f64>, (String, ModelError)> {
    let outcomes = grid.outcomes(z)?;
    Ok(grid
        .tests
        .iter()
        .zip(&outcomes)
        .map(|(t, o)| {
            let (predicted, _) = grid.force_pair(t, o, z);
            let signed = match t.inputs.variant.observation {
                Observation::Direct if t.op.slip < 0.0 => -predicted,
                _ => predicted,
            };
            signed / t.load
        })
        .collect())
}

/// Posterior draws of one tire, in its fitted coordinates (one vector per draw), and
/// where they come from in words.
#[derive(Debug, Clone, PartialEq)]
pub struct Draws {
    pub z: Vec<Vec<f64>>,
    pub source: String,
}

/// What a tire's prediction starts from: the fit's problem, estimate and
/// covariance (fitted coordinates), and the posterior draws if any.
pub struct TireInputs<'a> {
    pub tire: &'a str,
    pub problem: &'a TireProblem,
    pub z: &'a [f64],
    pub cov: nalgebra::DMatrix<f64>,
    /// Inputs with a variance
    pub active: Vec<bool>,
    pub truth: Option<Vec<f64>>,
}

/// Each fitted tire's inputs to a prediction, from the fit (shared fits too: each
/// tire's problem, its view of the joint estimate and covariance).
pub fn tire_inputs<'a>(
    fit: &'a ExperimentFit,
    file: &str,
) -> Result<Vec<TireInputs<'a>>, PredictError> {
    fit.tires
        .iter()
        .map(|tf| {
            let problem = tf.problem.as_deref().ok_or_else(|| {
                PredictError::Input(format!("{file}: tire {}: the fit kept no problem", tf.tire))
            })?;
            if !tf.best_run().cost.is_finite() || tf.status.name() == "failed" {
                return Err(PredictError::Input(format!(
                    "{file}: tire {}: the fit failed ({}): no estimate to predict from",
                    tf.tire,
                    tf.status.reason().unwrap_or("failed")
                )));
            }
            let u = tf.uncertainty.as_ref().ok_or_else(|| {
                PredictError::Input(format!(
                    "{file}: tire {}: the fit has no uncertainty: no band",
                    tf.tire
                ))
            })?;
            let (cov, active) = band::covariance_z(&problem.free.0, u);
            let z = &tf.best_run().z;
            let truth = fit.truth.get(&tf.tire).map(|set| {
                problem
                    .free
                    .iter()
                    .zip(z)
                    .map(|(f, &zk)| match set.get(&f.param) {
                        Some(&v) => f.transform.to_internal(v),
                        None => zk,
                    })
                    .collect()
            });
            Ok(TireInputs {
                tire: &tf.tire,
                problem,
                z,
                cov,
                active,
                truth,
            })
        })
        .collect()
}

/// Predicts the curves of `settings` for the fitted tires of `fit` (on the
/// campaigns `camps` it was fitted on). `draws`: per tire, posterior draws in its
/// fitted coordinates (required with a posterior band).
pub fn predict(
    exp: &crate::calibrate::Experiment,
    camps: &[Campaign],
    fit: &ExperimentFit,
    settings: &PredictSettings,
    draws: &BTreeMap<String, Draws>,
) -> Result<Prediction, PredictError> {
    let file = exp.file.display().to_string();
    let fitted: Vec<&str> = fit.tires.iter().map(|t| t.tire.as_str()).collect();
    if let Some(t) = settings
        .tires
        .iter()
        .find(|t| !fitted.contains(&t.as_str()))
    {
        return Err(PredictError::Input(format!(
            "--tire {t}: not a tire fitted by {file} (tires: {})",
            fitted.join(", ")
        )));
    }
    let mut curves = Vec::new();
    for ti in tire_inputs(fit, &file)? {
        if !settings.tires.is_empty() && !settings.tires.iter().any(|t| t == ti.tire) {
            continue;
        }
        let d = match settings.band {
            BandMethod::Delta => None,
            BandMethod::Posterior => Some(
                draws
                    .get(ti.tire)
                    .filter(|d| !d.z.is_empty())
                    .ok_or_else(|| {
                        PredictError::Input(format!(
                            "tire {}: no posterior draws (after the burn-in) to make a band of",
                            ti.tire
                        ))
                    })?,
            ),
        };
        let mut curve = tire_curve(exp, camps, &ti, settings, d.map(|d| d.z.as_slice()))?;
        check_curve(&curve, settings.sweep.variable)?;
        curve.draws_source = d.map(|d| d.source.clone());
        curves.push(curve);
    }
    let mut warnings: Vec<String> = fit
        .tires
        .iter()
        .filter(|t| curves.iter().any(|c| c.tire == t.tire))
        .flat_map(|t| {
            crate::calibrate::quality::warnings(t)
                .into_iter()
                .map(move |w| format!("the fit of tire {}: {w}", t.tire))
        })
        .collect();
    for c in &curves {
        warnings.extend(c.extrapolates.iter().cloned());
        if c.draws.is_none() && c.points.iter().all(|q| q.sd == 0.0) {
            warnings.push(format!(
                "tire {}: no free input with a standard error moves the prediction: the band has zero width",
                c.tire
            ));
        }
        if !c.left_out.is_empty() {
            warnings.push(format!(
                "tire {}: {} no standard error in the fit: held at the estimate, not in the band",
                c.tire,
                if c.left_out.len() == 1 {
                    format!("{} has", c.left_out[0])
                } else {
                    format!("{} have", c.left_out.join(", "))
                }
            ));
        }
    }
    Ok(Prediction {
        experiment: exp.name.clone(),
        experiment_file: exp.file.clone(),
        campaign: fit.campaign.clone(),
        synthetic: fit.synthetic,
        variant: exp.variant.sentence(exp.beta),
        observation: exp.variant.observation,
        sweep: settings.sweep,
        band: settings.band,
        curves,
        warnings,
        held_choice: None,
    })
}

/// The nominal ice temperatures (K, to 0.1 K) every one of `tires` was tested at.
fn shared_ice_temps(camps: &[Campaign], tires: &[&str]) -> Vec<f64> {
    let of = |tire: &str| -> std::collections::BTreeSet<i64> {
        camps
            .iter()
            .flat_map(|c| &c.tests)
            .filter(|t| t.tire == tire)
            .map(|t| (10.0 * t.nominal.ice_temp_c.unwrap_or(t.ice_temp_c)).round() as i64)
            .collect()
    };
    let mut shared = match tires.first() {
        Some(t) => of(t),
        None => return Vec::new(),
    };
    for t in &tires[1..] {
        let theirs = of(t);
        shared.retain(|k| theirs.contains(k));
    }
    shared
        .into_iter()
        .map(|k| k as f64 / 10.0 + crate::units::ZERO_CELSIUS_K)
        .collect()
}

/// The mean over the grid of the spread between the tires' curves (max − min of
/// F_x/F_z at each grid value).
fn compounds_spread(p: &Prediction) -> f64 {
    let n = p.curves.iter().map(|c| c.points.len()).min().unwrap_or(0);
    if n == 0 || p.curves.len() < 2 {
        return 0.0;
    }
    let spread = |i: usize| {
        let mu = p.curves.iter().map(|c| c.points[i].mu);
        mu.clone().fold(f64::NEG_INFINITY, f64::max) - mu.fold(f64::INFINITY, f64::min)
    };
    (0..n).map(spread).sum::<f64>() / n as f64
}

/// An ice temperature (K) as the held-choice sentence and the picture write it: °C to
/// 0.1 K, as a user writes it ("-1", "-10").
pub fn ice_celsius_text(k: f64) -> String {
    crate::format::written((10.0 * (k - crate::units::ZERO_CELSIUS_K)).round() / 10.0)
}

/// [`predict`] for a page that compares compounds: where the ice temperature is
/// neither swept nor given and two tires or more share several tested ice
/// temperatures, it is held at the one where their curves differ most (the largest
/// mean spread of F_x/F_z over the grid), and the prediction says so. On ice, the
/// compounds differ where part of the contact melts: at −10 °C a dry contact gives
/// every compound nearly one curve, at −1 °C their viscous friction parts them. A
/// tire-by-tire typical test ([`held_conditions`]) would hold the campaign's most
/// common temperature instead, which is often the dry one.
pub fn predict_where_compounds_differ(
    exp: &crate::calibrate::Experiment,
    camps: &[Campaign],
    fit: &ExperimentFit,
    settings: &PredictSettings,
    draws: &BTreeMap<String, Draws>,
) -> Result<Prediction, PredictError> {
    let tires: Vec<&str> = fit
        .tires
        .iter()
        .map(|t| t.tire.as_str())
        .filter(|t| settings.tires.is_empty() || settings.tires.iter().any(|s| s == t))
        .collect();
    let temps = shared_ice_temps(camps, &tires);
    if settings.held.ice_temp_k.is_some()
        || settings.sweep.variable == Variable::IceTemp
        || tires.len() < 2
        || temps.len() < 2
    {
        return predict(exp, camps, fit, settings, draws);
    }
    let mut tried: Vec<(f64, f64, Prediction)> = Vec::new();
    for &t in &temps {
        let mut s = settings.clone();
        s.held.ice_temp_k = Some(t);
        // a temperature whose curves cannot be made (a non-finite μ there) is not a
        // candidate; the typical tests' prediction decides when none can
        if let Ok(p) = predict(exp, camps, fit, &s, draws) {
            tried.push((t, compounds_spread(&p), p));
        }
    }
    if tried.len() < 2 {
        return predict(exp, camps, fit, settings, draws);
    }
    // the largest spread; a tie goes to the first (coldest) temperature
    let best = (0..tried.len())
        .reduce(|a, b| if tried[b].1 > tried[a].1 { b } else { a })
        .unwrap_or(0);
    let c = ice_celsius_text;
    let others: Vec<String> = tried
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != best)
        .map(|(_, (t, spread, _))| format!("{} at {} °C", crate::format::short(*spread), c(*t)))
        .collect();
    let tested: Vec<String> = tried.iter().map(|(k, _, _)| c(*k)).collect();
    let (t, spread, mut p) = tried.swap_remove(best);
    for curve in &mut p.curves {
        curve.given.retain(|v| *v != Variable::IceTemp);
    }
    p.held_choice = Some(format!(
        "the ice is held at {} °C, of the temperatures every tire was tested at ({} °C) the one where \
         the compounds' curves differ most: a mean spread of F_x/F_z of {} over the grid, against {} \
         (give --ice-temp to hold another)",
        c(t),
        tested.join(", "),
        crate::format::short(spread),
        others.join(", ")
    ));
    Ok(p)
}

/// Largest |F_x|/F_z a prediction may give: the import's plausibility bound
/// ([`crate::io::checks::plausibility`]); a tire on ice past it is no longer the
/// model's physics but its arithmetic far outside the tested conditions.
pub const MU_LIMIT: f64 = 1.5;

/// Every point of a curve finite, in its band and within ±[`MU_LIMIT`]: a non-finite
/// or out-of-range μ is an error naming the point, never a row of the report.
fn check_curve(c: &TireCurve, swept: Variable) -> Result<(), PredictError> {
    for p in &c.points {
        let x = swept.from_si(p.conditions.get(swept));
        let at = || {
            format!(
                "tire {}: at {} = {} {}",
                c.tire,
                swept.name(),
                crate::format::written(x),
                swept.flag_unit()
            )
        };
        let numbers = [p.mu, p.sd, p.lo, p.hi];
        if numbers.iter().any(|v| !v.is_finite()) || p.truth.is_some_and(|t| !t.is_finite()) {
            return Err(PredictError::Input(format!(
                "{}: the model gives no finite μ (μ = {}, band {}…{}): the conditions are outside what it computes; sweep a narrower range",
                at(),
                p.mu,
                p.lo,
                p.hi
            )));
        }
        if p.mu.abs() > MU_LIMIT {
            return Err(PredictError::Input(format!(
                "{}: μ = {} is outside ±{MU_LIMIT} (no tire on ice): the conditions are far outside those tested (the curve extrapolates: {}); sweep a narrower range",
                at(),
                crate::format::stat(p.mu),
                c.extrapolates.join("; ")
            )));
        }
        if !(p.lo <= p.mu && p.mu <= p.hi) {
            return Err(PredictError::Input(format!(
                "{}: μ = {} lies outside its own band {}…{}",
                at(),
                crate::format::stat(p.mu),
                crate::format::stat(p.lo),
                crate::format::stat(p.hi)
            )));
        }
    }
    Ok(())
}

/// One tire's curve (see the module docs).
fn tire_curve(
    exp: &crate::calibrate::Experiment,
    camps: &[Campaign],
    ti: &TireInputs,
    settings: &PredictSettings,
    draws: Option<&[Vec<f64>]>,
) -> Result<TireCurve, PredictError> {
    let ctx = format!("{}: tire {}", exp.file.display(), ti.tire);
    let mut maps = TireMaps::new(camps, &ti.problem.tests, ti.tire);
    let of_tire: Vec<&TestPoint> = maps.measured.iter().map(|e| e.0).collect();
    let groups = ConditionGroups::of_tests(of_tire.iter().copied(), &GroupSettings::DEFAULT);
    let sweep = settings.sweep;
    let (typical, held) = held_conditions(&of_tire, &groups, sweep.variable, &settings.held)
        .ok_or_else(|| PredictError::Input(format!("{ctx}: no test to hold conditions from")))?;
    let template = maps
        .measured
        .iter()
        .find(|e| e.0.id == typical.id)
        .map(|e| e.1)
        .ok_or_else(|| PredictError::Input(format!("{ctx}: no prepared test {}", typical.id)))?;
    let template = template.clone();
    let (tests, where_) = grid_tests(&mut maps, &template, &held, &sweep, &ctx)?;
    let grid = TireProblem::new(tests, ti.problem.free.clone(), ti.problem.solver).map_err(
        |(id, source)| PredictError::Model {
            context: format!("{ctx}: {id}"),
            source,
        },
    )?;
    let model_err = |what: &str| {
        let ctx = ctx.clone();
        let what = what.to_string();
        move |(id, source): (String, ModelError)| {
            let i: usize = id.trim_start_matches("grid-").parse().unwrap_or(0);
            PredictError::Model {
                context: format!(
                    "{ctx}: {what}, at {} = {}",
                    sweep.variable,
                    crate::format::sig(sweep.variable.from_si(sweep.values()[i]))
                ),
                source,
            }
        }
    };
    let f = |z: &[f64]| signed_mu(&grid, z);
    let delta =
        band::delta_band(&f, ti.z, &ti.cov, &ti.active).map_err(model_err("at the estimate"))?;
    let bands: Vec<(f64, f64, f64)> = match draws {
        None => delta.iter().map(|&(y, sd, h)| (y - h, y + h, sd)).collect(),
        Some(ds) => {
            let ys: Vec<Vec<f64>> = ds
                .par_iter()
                .map(|z| f(z))
                .collect::<Result<_, _>>()
                .map_err(model_err("at a posterior draw"))?;
            band::draws_band(&ys, sweep.n)
        }
    };
    let truth = match &ti.truth {
        Some(zt) => Some(f(zt).map_err(model_err("at the true parameters"))?),
        None => None,
    };
    let points = (0..sweep.n)
        .map(|i| CurvePoint {
            conditions: where_[i].0,
            mode: grid.tests[i].mode,
            map: where_[i].1.clone(),
            mu: delta[i].0,
            sd: bands[i].2,
            lo: bands[i].0,
            hi: bands[i].1,
            truth: truth.as_ref().map(|t| t[i]),
        })
        .collect();
    let mut held_at = held;
    held_at.set(sweep.variable, sweep.lo);
    let given: Vec<Variable> = [
        (Variable::Slip, settings.held.slip.is_some()),
        (Variable::Speed, settings.held.speed.is_some()),
        (Variable::Load, settings.held.load.is_some()),
        (Variable::IceTemp, settings.held.ice_temp_k.is_some()),
    ]
    .into_iter()
    .filter(|&(v, g)| g && v != sweep.variable)
    .map(|(v, _)| v)
    .collect();
    let extrapolates = extrapolation(ti.tire, &of_tire, &held, &sweep, &given);
    Ok(TireCurve {
        extrapolates,
        tire: ti.tire.to_string(),
        held: held_at,
        typical_test: typical.id.clone(),
        given: given.clone(),
        points,
        measured: measured_at(&maps, &groups, &held, sweep.variable),
        // (posterior draws sample every free input)
        left_out: match draws {
            Some(_) => Vec::new(),
            None => ti
                .problem
                .free
                .iter()
                .zip(&ti.active)
                .filter(|(_, a)| !**a)
                .map(|(f, _)| f.param.name().to_string())
                .collect(),
        },
        draws: draws.map(<[Vec<f64>]>::len),
        draws_source: None,
    })
}

/// The swept range and the held values given on the command line that leave the
/// range of the tire's tests, each as a warning.
fn extrapolation(
    tire: &str,
    tests: &[&TestPoint],
    held: &Conditions,
    sweep: &Sweep,
    given: &[Variable],
) -> Vec<String> {
    let range = |v: Variable| {
        tests
            .iter()
            .map(|t| Conditions::of(t).get(v))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(x), b.max(x))
            })
    };
    let r = |v: Variable, x: f64| (v.from_si(x) * 1e6).round() / 1e6;
    // Tested values are a rig's inexact set-points: a sweep to 0.3 over tests at
    // 0.299998 does not extrapolate. Within the grouping tolerances of a set-point
    // (5 % in speed and load, 0.5 K; for slip the replicates', max(0.002, 10 % of
    // |s|)) a value counts as tested.
    let g = GroupSettings::DEFAULT;
    let tolerance = |v: Variable, lo: f64, hi: f64| {
        let m = lo.abs().max(hi.abs());
        match v {
            Variable::Slip => (0.1 * m).max(0.002),
            Variable::Speed => g.speed_rel * m,
            Variable::Load => g.load_rel * m,
            Variable::IceTemp => g.temp_k,
        }
    };
    let mut out = Vec::new();
    let (lo, hi) = range(sweep.variable);
    let tol = tolerance(sweep.variable, lo, hi);
    if sweep.lo < lo - tol || sweep.hi > hi + tol {
        let v = sweep.variable;
        out.push(format!(
            "tire {tire}: the sweep {v} = {}…{} {} reaches beyond the tested {}…{} {}: the curve there extrapolates",
            r(v, sweep.lo),
            r(v, sweep.hi),
            v.flag_unit(),
            r(v, lo),
            r(v, hi),
            v.flag_unit()
        ));
    }
    for &v in given {
        let (lo, hi) = range(v);
        let x = held.get(v);
        let tol = tolerance(v, lo, hi);
        if x < lo - tol || x > hi + tol {
            out.push(format!(
                "tire {tire}: the held {v} = {} {} is outside the tested {}…{} {}: the curve extrapolates",
                r(v, x),
                v.flag_unit(),
                r(v, lo),
                r(v, hi),
                v.flag_unit()
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_at(slip: f64, speed: f64) -> TestPoint {
        TestPoint {
            id: format!("t{slip}"),
            tire: "B".into(),
            mode: Mode::Braking,
            load: 4000.0,
            inflation: 1.448e5,
            tire_temp_c: -1.0,
            ice_temp_c: -1.0,
            speed,
            slip,
            fx: -400.0,
            fx_sigma: 4.0,
            map: PathBuf::from("m.csv"),
            dt_meas: None,
            line: 2,
            condition: None,
            nominal: Default::default(),
        }
    }

    #[test]
    fn a_sweep_to_the_tested_set_points_does_not_extrapolate() {
        // issue 32: tests at −0.299998 and 0.299995 (a rig's inexact set-points) and
        // the default sweep ±0.3 warned of extrapolation; within the set-point
        // tolerance (max(0.002, 10 % of |s|)) they count as tested, beyond it not.
        let tests = [test_at(-0.299998, 0.06), test_at(0.299995, 0.0601)];
        let refs: Vec<&TestPoint> = tests.iter().collect();
        let held = Conditions::of(&tests[0]);
        let sweep = |lo: f64, hi: f64| Sweep {
            variable: Variable::Slip,
            lo,
            hi,
            n: 11,
        };
        assert!(extrapolation("B", &refs, &held, &sweep(-0.3, 0.3), &[]).is_empty());
        let far = extrapolation("B", &refs, &held, &sweep(-0.5, 0.3), &[]);
        assert_eq!(far.len(), 1, "{far:?}");
        assert!(far[0].contains("reaches beyond the tested"), "{far:?}");
        // a held speed 1 % off the tested ones is tested; 10 % off is not
        let mut h = held;
        h.speed = 0.0606;
        assert!(extrapolation("B", &refs, &h, &sweep(-0.3, 0.3), &[Variable::Speed]).is_empty());
        h.speed = 0.066;
        assert_eq!(
            extrapolation("B", &refs, &h, &sweep(-0.3, 0.3), &[Variable::Speed]).len(),
            1
        );
    }

    fn curve(points: &[(f64, f64, f64)]) -> TireCurve {
        let c = Conditions {
            slip: -0.05,
            speed: 1.0,
            load: 4000.0,
            ice_temp_k: 272.15,
            inflation: 2e5,
            tire_temp_k: 272.15,
        };
        TireCurve {
            tire: "B".into(),
            held: c,
            typical_test: "t".into(),
            given: Vec::new(),
            points: points
                .iter()
                .enumerate()
                .map(|(k, &(mu, lo, hi))| CurvePoint {
                    conditions: Conditions {
                        speed: 1.0 + k as f64,
                        ..c
                    },
                    mode: Mode::Braking,
                    map: MapSource::Synthetic,
                    mu,
                    sd: 0.01,
                    lo,
                    hi,
                    truth: None,
                })
                .collect(),
            measured: Vec::new(),
            left_out: Vec::new(),
            draws: None,
            draws_source: None,
            extrapolates: vec!["far".into()],
        }
    }

    #[test]
    fn a_non_finite_or_impossible_mu_is_an_error_naming_its_point_never_a_row() {
        let v = Variable::Speed;
        assert!(check_curve(&curve(&[(-0.3, -0.32, -0.28), (0.2, 0.1, 0.3)]), v).is_ok());
        // NaN at the second point (speed 2 m/s): named
        let e = check_curve(&curve(&[(-0.3, -0.32, -0.28), (f64::NAN, 0.0, 0.1)]), v)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("speed = 2 m/s") && e.contains("no finite μ"),
            "{e}"
        );
        // |μ| past the import's plausibility bound (1.5): no tire on ice
        let e = check_curve(&curve(&[(-1.6, -1.7, -1.5)]), v)
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside ±1.5") && e.contains("far"), "{e}");
        // a band that does not hold its own estimate
        let e = check_curve(&curve(&[(0.2, 0.25, 0.3)]), v)
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside its own band"), "{e}");
    }
}
