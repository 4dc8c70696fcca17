//! `atiim export tir`: the calibrated model handed on as Magic Formula 6.1 —
//! per tire and per ice condition of its campaign, the pure-longitudinal
//! coefficients ([`mf61`]) fitted to the model's own F_x(κ, F_z), as a value
//! ([`TirExport`]) that the report layer writes as `.tir` files and a page.
//!
//! The curve: for each tested load at an ice condition, the force the fit's
//! observation predicts ([`crate::predict`], signed as Eq. 30) over a slip grid
//! (−`slip_max` … `slip_max`, `points` values), at the condition's median
//! speed and the tire's other held conditions. FNOMIN is the middle of the tested
//! loads (the median), NOMPRES the median inflation of the tire's tests. MF 6.1 has
//! no ice temperature (nor a speed dependence of μ here): one file per ice
//! condition, each saying the speed it holds for.
//!
//! The direct observation is refused: its F_x jumps from −μ F_z to +μ F_z at s = 0
//! (|F_x| highest at free rolling), a curve no Magic Formula follows. Inflation
//! varies in no shipped campaign: PPX1–PPX4 are written as 0 and the file says so
//! (an inflation sweep is not fitted yet).

pub mod mf61;

use crate::calibrate::fit::ExperimentFit;
use crate::calibrate::Experiment;
use crate::io::campaign::Campaign;
use crate::io::conditions::{ConditionGroups, GroupSettings};
use crate::model::variant::Observation;
use crate::predict::{
    median, predict, BandMethod, HeldOverrides, PredictError, PredictSettings, Sweep,
};
use mf61::{Mf61, Point};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The RMS (relative to the peak |F_x|) above which a file warns that the formula
/// does not follow the model closely: 3 %, a tire model's usual fitting target.
pub const RMS_WARN: f64 = 0.03;

/// The grid the curves are evaluated on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExportSettings {
    /// Largest |slip ratio| of the grid (default 0.3)
    pub slip_max: f64,
    /// Grid points (default 61: every 1 % over ±0.3)
    pub points: usize,
}

impl Default for ExportSettings {
    fn default() -> Self {
        ExportSettings {
            slip_max: 0.3,
            points: 61,
        }
    }
}

/// The smallest `--slip-max`: 2 % slip, below the peak of any tire's F_x(κ) on ice
/// (the rig campaigns peak at 5–30 %), where a grid holds only the slope B·C·D.
pub const MIN_SLIP_MAX: f64 = 0.02;

impl ExportSettings {
    /// Why the settings are refused (None: they are fine).
    pub fn check(&self) -> Option<String> {
        if !(self.slip_max >= MIN_SLIP_MAX && self.slip_max < 1.0) {
            return Some(format!(
                "--slip-max {}: give a slip ratio in [{MIN_SLIP_MAX}, 1): the formula's peak D, shape C and curvature E are set by the force's peak and what follows it, which a grid inside ±{MIN_SLIP_MAX} does not reach",
                crate::format::written(self.slip_max)
            ));
        }
        if !(11..=2001).contains(&self.points) {
            return Some(format!(
                "--points {}: give 11 to 2001 grid points",
                self.points
            ));
        }
        None
    }
}

/// One load's curve: the model's F_x and the formula's at each grid slip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadCurve {
    /// N
    pub load_n: f64,
    pub slip: Vec<f64>,
    /// The model's F_x, N
    pub model_fx_n: Vec<f64>,
    /// The formula's F_x, N
    pub mf_fx_n: Vec<f64>,
    /// RMS of (MF − model) over the grid, relative to the model's peak |F_x|
    pub rms_rel: f64,
    pub peak_fx_n: f64,
}

/// One `.tir` file: a tire at one ice condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TirFile {
    pub tire: String,
    /// The file's name in the export folder
    pub file: String,
    pub ice_temp_c: f64,
    /// The speed the curves hold (m/s)
    pub speed_mps: f64,
    pub fnomin_n: f64,
    pub nompres_pa: f64,
    /// Each coefficient of [`mf61::NAMES`] with its value
    pub coefficients: BTreeMap<String, f64>,
    /// The coefficients fitted (the others are 0)
    pub fitted: Vec<String>,
    /// The solver's status for the best start
    pub status: String,
    pub curves: Vec<LoadCurve>,
    /// The largest of the loads' `rms_rel`
    pub rms_rel_max: f64,
    pub warnings: Vec<String>,
}

/// An export: the experiment it comes from and one file per tire and ice condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TirExport {
    pub kind: String,
    pub experiment: String,
    pub campaign: String,
    pub synthetic: bool,
    /// The model variant in words
    pub variant: String,
    pub slip_max: f64,
    pub points: usize,
    pub files: Vec<TirFile>,
}

impl TirFile {
    /// The formula the file holds.
    pub fn mf(&self) -> Mf61 {
        let mut p = [0.0; 18];
        for (k, n) in mf61::NAMES.iter().enumerate() {
            p[k] = self.coefficients.get(*n).copied().unwrap_or(0.0);
        }
        Mf61 {
            fnomin: self.fnomin_n,
            nompres: self.nompres_pa,
            p,
        }
    }
}

/// Values within `rel` (relative) of each other, as one: the sorted distinct values.
fn distinct(mut v: Vec<f64>, close: impl Fn(f64, f64) -> bool) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    let mut out: Vec<Vec<f64>> = Vec::new();
    for x in v {
        match out.last_mut() {
            Some(g) if close(g[0], x) => g.push(x),
            _ => out.push(vec![x]),
        }
    }
    out.iter()
        .map(|g| g.iter().sum::<f64>() / g.len() as f64)
        .collect()
}

/// A file name's temperature: `m10C` for −10 °C, `2.5C` for 2.5 °C.
fn temp_tag(c: f64) -> String {
    let r = (c * 10.0).round() / 10.0;
    let s = if r.fract() == 0.0 {
        format!("{}", r.abs() as i64)
    } else {
        format!("{:.1}", r.abs())
    };
    format!("{}{s}C", if r < 0.0 { "m" } else { "" })
}

/// The direct observation's curve, refused with the reason (module docs).
pub fn refuse_direct(exp: &Experiment) -> Result<(), PredictError> {
    if exp.variant.observation == Observation::Direct {
        return Err(PredictError::Input(format!(
            "{}: the experiment reads the rig's force with the direct observation, whose F_x jumps from −μ_total F_z to +μ_total F_z at s = 0 (|F_x| highest at free rolling): no Magic Formula follows that curve. Fit it with `[model] observation = \"brush\"` (the force a rig measures: −f_rr F_z at free rolling, rising with slip) and export that fit",
            exp.file.display()
        )));
    }
    Ok(())
}

/// The model's curve of `tire` at `(load N, speed m/s, ice °C)` over the settings'
/// slip grid, as [`predict`] gives it (signed F_x = μ F_z), and its points to fit.
fn model_curve(
    exp: &Experiment,
    camps: &[Campaign],
    fit: &ExperimentFit,
    settings: &ExportSettings,
    tire: &str,
    (load, speed, ice): (f64, f64, f64),
) -> Result<(LoadCurve, Vec<Point>), PredictError> {
    let ps = PredictSettings {
        sweep: Sweep {
            variable: crate::predict::Variable::Slip,
            lo: -settings.slip_max,
            hi: settings.slip_max,
            n: settings.points,
        },
        held: HeldOverrides {
            slip: None,
            speed: Some(speed),
            load: Some(load),
            ice_temp_k: Some(crate::units::from_celsius(ice)),
        },
        tires: vec![tire.to_string()],
        band: BandMethod::Delta,
    };
    let p = predict(exp, camps, fit, &ps, &BTreeMap::new())?;
    let c = p
        .curves
        .into_iter()
        .next()
        .ok_or_else(|| PredictError::Input(format!("tire {tire}: no curve")))?;
    let slip: Vec<f64> = c.points.iter().map(|q| q.conditions.slip).collect();
    let fx: Vec<f64> = c.points.iter().map(|q| q.mu * q.conditions.load).collect();
    let inflation = c
        .points
        .first()
        .map_or(f64::NAN, |q| q.conditions.inflation);
    let peak = fx.iter().map(|f| f.abs()).fold(0.0, f64::max);
    let points = slip
        .iter()
        .zip(&fx)
        .map(|(&s, &f)| Point {
            kappa: s,
            fz: load,
            pressure: inflation,
            fx: f,
            scale: peak.max(f64::MIN_POSITIVE),
        })
        .collect();
    Ok((
        LoadCurve {
            load_n: load,
            slip,
            model_fx_n: fx,
            mf_fx_n: Vec::new(),
            rms_rel: f64::NAN,
            peak_fx_n: peak,
        },
        points,
    ))
}

/// The export of every fitted tire of `fit` (on `camps`): per ice condition, the
/// model's curves at each tested load and the formula fitted to them.
/// `progress(tire, stage)` as it goes.
pub fn export_tir(
    exp: &Experiment,
    camps: &[Campaign],
    fit: &ExperimentFit,
    settings: &ExportSettings,
    progress: &(dyn Fn(&str, &str) + Sync),
) -> Result<TirExport, PredictError> {
    if let Some(why) = settings.check() {
        return Err(PredictError::Input(why));
    }
    refuse_direct(exp)?;
    let groups = ConditionGroups::of_campaigns(camps, &GroupSettings::default());
    let mut files = Vec::new();
    for tf in &fit.tires {
        let tire = tf.tire.as_str();
        let mine: Vec<_> = groups.of_tire(tire).collect();
        let ices = distinct(
            mine.iter().map(|g| g.nominal.ice_temp_c).collect(),
            |a, b| (a - b).abs() <= 0.5,
        );
        for &ice in &ices {
            let at: Vec<_> = mine
                .iter()
                .filter(|g| (g.nominal.ice_temp_c - ice).abs() <= 0.5)
                .collect();
            // NOMPRES: the condition's inflation (its median, where it varies)
            let nompres = median(at.iter().map(|g| g.nominal.inflation).collect());
            let inflations = distinct(at.iter().map(|g| g.nominal.inflation).collect(), |a, b| {
                (a - b).abs() <= 0.05 * a.abs()
            });
            let loads = distinct(at.iter().map(|g| g.nominal.load).collect(), |a, b| {
                (a - b).abs() <= 0.05 * a.abs()
            });
            let speed = median(at.iter().map(|g| g.nominal.speed).collect());
            progress(
                tire,
                &format!("ice {ice} °C: the model at {} loads", loads.len()),
            );
            let mut curves = Vec::new();
            let mut points = Vec::new();
            for &load in &loads {
                let (curve, pts) =
                    model_curve(exp, camps, fit, settings, tire, (load, speed, ice))?;
                curves.push(curve);
                points.extend(pts.into_iter().map(|mut q| {
                    q.pressure = if q.pressure.is_finite() {
                        q.pressure
                    } else {
                        nompres
                    };
                    q
                }));
            }
            let fnomin = median(loads.clone());
            progress(tire, &format!("ice {ice} °C: fitting the Magic Formula"));
            let base = Mf61 {
                fnomin,
                nompres,
                p: [0.0; 18],
            };
            let fitted =
                mf61::fit(&points, &base, &mf61::free_for(loads.len())).map_err(|why| {
                    PredictError::Input(format!(
                        "tire {tire} at ice {ice} °C: the Magic Formula fit failed: {why}"
                    ))
                })?;
            let mut warnings = Vec::new();
            for c in &mut curves {
                let inflation = points
                    .iter()
                    .find(|q| q.fz == c.load_n)
                    .map_or(nompres, |q| q.pressure);
                c.mf_fx_n = c
                    .slip
                    .iter()
                    .map(|&s| fitted.mf.fx(s, c.load_n, inflation))
                    .collect();
                let n = c.slip.len() as f64;
                let ss: f64 = c
                    .mf_fx_n
                    .iter()
                    .zip(&c.model_fx_n)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum();
                c.rms_rel = (ss / n).sqrt() / c.peak_fx_n.max(f64::MIN_POSITIVE);
                let f = fitted.mf.factors(c.load_n, inflation);
                if f.e.iter().any(|&e| e > 1.0) {
                    warnings.push(format!(
                        "at {:.0} N the curvature factor E_x exceeds 1 (E_x = {:.3} driving, κ > 0; {:.3} braking, κ < 0): beyond E = 1 the formula's F_x(κ) turns back past its peak, outside the Magic Formula's valid range (Pacejka: E ≤ 1), and a vehicle model may refuse the file or extrapolate it wrongly; the load terms PEX2, PEX3 carry E_x past 1 at this load",
                        c.load_n, f.e[0], f.e[1]
                    ));
                }
            }
            if inflations.len() > 1 {
                warnings.push(format!(
                    "the condition's tests hold {} inflations; PPX1–PPX4 are not fitted (0): the file holds at NOMPRES only",
                    inflations.len()
                ));
            }
            let worst = curves.iter().map(|c| c.rms_rel).fold(0.0, f64::max);
            if worst > RMS_WARN {
                warnings.push(format!(
                    "the formula follows the model's curve to {:.1} % of its peak |F_x| (RMS), more than {:.0} %: the model's F_x(κ) has a shape a Magic Formula cannot take (on ice near 0 °C, the drop of friction as the sliding melts the contact); see the picture before using the file",
                    100.0 * worst,
                    100.0 * RMS_WARN
                ));
            }
            if loads.len() == 1 {
                warnings.push(
                    "one load tested: the load dependence (PDX2, PEX2, PKX2, PHX2, PVX2, …) is not determined and written as 0"
                        .to_string(),
                );
            }
            let rms_rel_max = curves.iter().map(|c| c.rms_rel).fold(0.0, f64::max);
            files.push(TirFile {
                tire: tire.to_string(),
                file: format!("{tire}-ice{}.tir", temp_tag(ice)),
                ice_temp_c: ice,
                speed_mps: speed,
                fnomin_n: fnomin,
                nompres_pa: nompres,
                coefficients: mf61::NAMES
                    .iter()
                    .enumerate()
                    .map(|(k, n)| (n.to_string(), fitted.mf.p[k]))
                    .collect(),
                fitted: fitted.free.iter().map(|s| s.to_string()).collect(),
                status: fitted.status.described(),
                curves,
                rms_rel_max,
                warnings,
            });
        }
    }
    Ok(TirExport {
        kind: "tir-export".to_string(),
        experiment: exp.name.clone(),
        campaign: fit.campaign.clone(),
        synthetic: fit.synthetic,
        variant: exp.variant.sentence(exp.beta),
        slip_max: settings.slip_max,
        points: settings.points,
        files,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_tags_name_the_ice_temperature() {
        assert_eq!(temp_tag(-10.0), "m10C");
        assert_eq!(temp_tag(-2.5), "m2.5C");
        assert_eq!(temp_tag(-0.04), "0C");
        assert_eq!(
            distinct(vec![5600.0, 4000.0, 5610.0], |a, b| (a - b).abs()
                <= 0.05 * a),
            vec![4000.0, 5605.0]
        );
    }
}
