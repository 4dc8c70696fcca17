//! Which of several experiments on one campaign the data support: each experiment
//! (a model variant, or another choice of free inputs) is fitted as `atiim fit`
//! fits it, then scored per tire by χ², reduced χ², AIC, AICc, BIC ([`criteria`])
//! and leave-one-condition-out cross-validation ([`cv`]); with shared inputs the
//! joint fit is scored as a whole too. The outcome is a value ([`Comparison`]) the
//! report layer writes out.

pub mod campaigns;
pub mod criteria;
pub mod cv;
pub mod record;
pub mod spec;

use crate::calibrate::fit::{
    campaign_tires, fit_experiment, load_campaigns, ExperimentFit, Observed, ResidualRow,
};
use crate::calibrate::problem::{JointProblem, TireProblem};
use crate::calibrate::settings::lm_settings;
use crate::calibrate::CalibrationError;
use crate::calibrate::Experiment;
use crate::parameters::Scope;
use criteria::{lowest, Criteria, RANKED};
use cv::CrossValidation;
use std::collections::HashMap;
use std::path::PathBuf;

/// What stops a comparison.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
    /// The experiments cannot be compared (the message names the files).
    #[error("{0}")]
    Refused(String),
}

/// How each criterion is computed, as compare.json and compare.md state it.
pub const FORMULAS: &str = "Gaussian likelihood with the measurement σ known, constants dropped: -2 ln L = χ² = Σ ((predicted − measured)/σ)² over the n data rows (forces and thermocouples; prior rows excluded); k free inputs; AIC = χ² + 2k; AICc = AIC + 2k(k+1)/(n−k−1) (n > k+1); BIC = χ² + k ln n; reduced χ² = χ²/(n−k); cv_rms = sqrt(Σ e²/N) over every row of every held-out condition group (one set-point: load, speed, inflation and temperatures within the grouping tolerances, or one `condition` label), e the weighted prediction error of the refit without that group. Every experiment is scored with one σ per row: where the fits' σ differ (`[fit] repeatability = \"auto\"` widens each by the between-run scatter its own residuals show), those of the fit whose σ are tightest (lowest Σ ln σ_i). Lower is better for every criterion; values within 1e-9 (relative) of the lowest tie, and a tie goes to fewer free inputs.";

/// One experiment's score on one tire (or on the joint fit).
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// None when the fit has no result
    pub criteria: Option<Criteria>,
    pub cv: CrossValidation,
    /// The fit's status name ("converged", …)
    pub status: String,
}

impl Score {
    /// The ranked quantity of that name.
    pub fn get(&self, name: &str) -> Option<f64> {
        match name {
            "cv_rms" => self.cv.rms,
            _ => self.criteria.as_ref().and_then(|c| c.get(name)),
        }
    }
}

/// One experiment in a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Compared {
    pub file: PathBuf,
    pub name: String,
    /// The model variant and free inputs, in words
    pub variant: String,
    pub fit: ExperimentFit,
    /// Per compared tire, in [`Comparison::tires`] order
    pub scores: Vec<Score>,
    /// The experiment as a whole (every tire's data): present when some compared
    /// experiment shares inputs across tires
    pub joint: Option<Score>,
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub campaign: String,
    pub tires: Vec<String>,
    pub experiments: Vec<Compared>,
    /// Per tire, the experiment whose σ scored every experiment ([`Yardstick`]);
    /// None where every fit kept the same σ
    pub sigma_from: Vec<Option<usize>>,
    pub warnings: Vec<String>,
}

impl Comparison {
    /// Per criterion of [`RANKED`], the index of the experiment it ranks first on
    /// tire `k` (None: no experiment has that value).
    pub fn best_on_tire(&self, k: usize) -> Vec<(&'static str, Option<usize>)> {
        self.best_by(|c| Some(&c.scores[k]))
    }

    /// The same for the joint scores.
    pub fn best_joint(&self) -> Vec<(&'static str, Option<usize>)> {
        self.best_by(|c| c.joint.as_ref())
    }

    fn best_by(
        &self,
        score: impl Fn(&Compared) -> Option<&Score>,
    ) -> Vec<(&'static str, Option<usize>)> {
        RANKED
            .iter()
            .map(|&name| {
                let vals: Vec<Option<f64>> = self
                    .experiments
                    .iter()
                    .map(|c| score(c).and_then(|s| s.get(name)))
                    .collect();
                let n_free: Vec<usize> = self
                    .experiments
                    .iter()
                    .map(|c| {
                        score(c)
                            .and_then(|s| s.criteria.map(|c| c.n_free))
                            .unwrap_or(usize::MAX)
                    })
                    .collect();
                (name, rank(name, &vals, &n_free))
            })
            .collect()
    }
}

/// The experiment ranked first by criterion `name`, from each experiment's value
/// (None where it has none) and its free-input count. A cross-validation score
/// that only one experiment has ranks nothing: the others could not be
/// cross-validated, so there is no second score to compare it with.
pub fn rank(name: &str, values: &[Option<f64>], n_free: &[usize]) -> Option<usize> {
    let scored = values
        .iter()
        .filter(|v| v.is_some_and(f64::is_finite))
        .count();
    if name == "cv_rms" && scored < 2 {
        return None;
    }
    lowest(values, n_free)
}

/// The model variant of an experiment and its free inputs, in words.
pub fn variant(exp: &Experiment) -> String {
    let free: Vec<String> = exp
        .parameters
        .iter()
        .filter(|p| p.vary)
        .map(|p| {
            if p.scope == Scope::Shared {
                format!("{} (shared)", p.param.name())
            } else {
                p.param.name().to_string()
            }
        })
        .collect();
    let v = exp.variant;
    format!(
        "thermal = {}, observation = {}, beta = {}, weighting = {}, film = {}, mu_s = {}; free: {}",
        v.thermal.name(),
        v.observation.name(),
        match v.beta {
            crate::model::variant::HeatPartition::Number => exp.beta.to_string(),
            crate::model::variant::HeatPartition::Effusivity => "effusivity".into(),
        },
        v.weighting.name(),
        exp.film.name(),
        exp.mu_s,
        free.join(", ")
    )
}

/// Checks that the experiments can be compared: two or more, distinct names, the
/// same campaigns, a tire they all fit — before any fit (`compare` runs it first,
/// `atiim validate` on a comparison file). Returns those tires and the warnings.
pub fn check(exps: &[Experiment]) -> Result<(Vec<String>, Vec<String>), CompareError> {
    let Some(first) = exps.first() else {
        return Err(CompareError::Refused(
            "compare needs two or more experiments".into(),
        ));
    };
    if exps.len() < 2 {
        return Err(CompareError::Refused(format!(
            "{}: compare needs two or more experiments on one campaign; only this one was given",
            first.file.display()
        )));
    }
    let campaigns = |e: &Experiment| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = e
            .campaigns
            .iter()
            .map(|c| crate::io::comparable_path(c))
            .collect();
        v.sort();
        v
    };
    let shown = |e: &Experiment| {
        e.campaigns
            .iter()
            .map(|c| c.display().to_string())
            .collect::<Vec<_>>()
            .join(" + ")
    };
    for (i, e) in exps.iter().enumerate().skip(1) {
        if campaigns(e) != campaigns(first) {
            return Err(CompareError::Refused(format!(
                "{} fits campaign {}, but {} fits campaign {}: compare scores experiments on one campaign (the same data)",
                e.file.display(),
                shown(e),
                first.file.display(),
                shown(first)
            )));
        }
        if let Some(other) = exps[..i].iter().find(|o| o.name == e.name) {
            return Err(CompareError::Refused(format!(
                "{}: name = \"{}\" is also the name of {}: a comparison keys its results by experiment name",
                e.file.display(),
                e.name,
                other.file.display()
            )));
        }
    }
    let camps = load_campaigns(first)?;
    let all = campaign_tires(&camps);
    let tires_of = |e: &Experiment| e.tires.clone().unwrap_or_else(|| all.clone());
    let mut warnings = Vec::new();
    let mut common = tires_of(first);
    for e in &exps[1..] {
        let t = tires_of(e);
        common.retain(|x| t.contains(x));
    }
    for e in exps {
        let left: Vec<String> = tires_of(e)
            .into_iter()
            .filter(|t| !common.contains(t))
            .collect();
        if !left.is_empty() {
            warnings.push(format!(
                "{}: tire(s) {} not in every compared experiment: left out of the comparison",
                e.file.display(),
                left.join(", ")
            ));
        }
    }
    if common.is_empty() {
        return Err(CompareError::Refused(format!(
            "{}: no tire is fitted by every compared experiment",
            exps.iter()
                .map(|e| e.file.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    Ok((common, warnings))
}

/// Hears progress: (stage message) and one tick per finished refit.
pub struct Progress<'a> {
    pub stage: &'a (dyn Fn(&str) + Sync),
    pub tick: &'a (dyn Fn() + Sync),
}

/// How many refits the cross-validation of these experiments makes (for a
/// progress total): one per condition group per tire, or per group of a joint fit.
pub fn n_refits(exps: &[Experiment]) -> u64 {
    let Ok(camps) = exps.first().map_or(Ok(Vec::new()), load_campaigns) else {
        return 0;
    };
    let tests = camps.iter().flat_map(|c| c.tests.iter());
    // the condition groups cv.rs holds out (across the tires of a joint fit)
    let groups = |tires: &[String]| {
        let items: Vec<crate::io::conditions::Item> = tests
            .clone()
            .filter(|t| tires.contains(&t.tire))
            .map(|t| crate::io::conditions::Item {
                tire: String::new(),
                ..crate::io::conditions::Item::of(t)
            })
            .collect();
        crate::io::conditions::ConditionGroups::new(
            &items,
            &crate::io::conditions::GroupSettings::DEFAULT,
        )
        .groups
        .len() as u64
    };
    let all = campaign_tires(&camps);
    exps.iter()
        .map(|e| {
            let tires = e.tires.clone().unwrap_or_else(|| all.clone());
            if shares(e) {
                groups(&tires)
            } else {
                tires.iter().map(|t| groups(std::slice::from_ref(t))).sum()
            }
        })
        .sum()
}

fn shares(e: &Experiment) -> bool {
    e.parameters
        .iter()
        .any(|p| p.vary && p.scope == Scope::Shared)
}

/// Fits and scores every experiment on the tires they all fit.
pub fn compare(exps: &[Experiment], progress: &Progress) -> Result<Comparison, CompareError> {
    let (tires, mut warnings) = check(exps)?;
    let any_joint = exps.iter().any(shares);
    let mut fits = Vec::new();
    for e in exps {
        (progress.stage)(&format!("fit {}", e.name));
        let fit = fit_experiment(e, &|tire, stage| {
            (progress.stage)(&format!("fit {}: tire {tire}: {stage}", e.name))
        })?;
        warnings.extend(fit.campaign_warnings.iter().cloned());
        fits.push(fit);
    }
    // One σ per data row for every experiment (module `Yardstick`).
    let yard = yardsticks(&fits, &tires);
    let mut out = Vec::new();
    for (e, fit) in exps.iter().zip(fits) {
        (progress.stage)(&format!("cross-validation of {}", e.name));
        out.push(score(e, fit, &tires, &yard, any_joint, progress)?);
    }
    // Criteria compare fits of the same data only.
    for (k, t) in tires.iter().enumerate() {
        let n: Vec<(usize, &str)> = out
            .iter()
            .filter_map(|c| Some((c.scores[k].criteria?.n_data, c.name.as_str())))
            .collect();
        if let Some(&(n0, e0)) = n.first() {
            if let Some(&(n1, e1)) = n.iter().find(|(m, _)| *m != n0) {
                return Err(CompareError::Refused(format!(
                    "tire {t}: experiment {e0} fits {n0} data rows, {e1} fits {n1}: the criteria compare fits of the same data"
                )));
            }
        }
    }
    warnings.sort();
    warnings.dedup();
    // A ranking of models none of which describes the data says so first.
    let mut misfits = Vec::new();
    for (k, tire) in tires.iter().enumerate() {
        let chi2: Vec<(f64, bool)> = out
            .iter()
            .filter_map(|e| e.scores[k].criteria.as_ref())
            .map(|c| {
                (
                    c.chi2 / c.n_data.saturating_sub(c.n_free).max(1) as f64,
                    crate::calibrate::quality::fails_chi2(c.chi2, c.n_data, c.n_free),
                )
            })
            .collect();
        if !chi2.is_empty() && chi2.iter().all(|&(_, fails)| fails) {
            let lo = chi2.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
            let hi = chi2.iter().map(|c| c.0).fold(f64::NEG_INFINITY, f64::max);
            misfits.push(format!(
                "tire {tire}: every compared experiment fails the χ² test (reduced χ² {}–{}): the ranking orders models none of which describes the data",
                crate::format::sig(lo),
                crate::format::sig(hi)
            ));
        }
    }
    misfits.extend(warnings);
    let warnings = misfits;
    Ok(Comparison {
        campaign: out[0].fit.campaign.clone(),
        tires,
        experiments: out,
        sigma_from: yard.iter().map(|y| y.differs.then_some(y.from)).collect(),
        warnings,
    })
}

/// The σ every compared experiment is scored with on one tire.
///
/// Under `[fit] repeatability = "auto"` each fit widens its force σ by the
/// between-run scatter its own residuals show at replicates (calibrate::repeatability),
/// relative to its own predicted force. A model that misfits the data earns wider σ
/// that way (the direct observation predicts |F_x| ≈ 0.3 F_z at free rolling where a
/// rig measures ≈ 0.01 F_z, and its σ there are 30 times the brush fit's), and its
/// weighted errors shrink: scored each by its own σ, the worse model can win the
/// cross-validation. So every experiment is scored with one σ per data row: those of
/// the compared fit whose force σ are tightest (lowest Σ ln σ_i over the tire's tests:
/// the fit whose model leaves the least scatter to explain, which is also the one of
/// highest Gaussian likelihood normalisation). Where every fit kept the same σ
/// (repeatability stated, off, or not significant) nothing changes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Yardstick {
    /// The experiment (index) whose σ these are
    pub from: usize,
    /// Whether some compared fit's σ differ from them
    pub differs: bool,
    /// Test id → force σ, N
    pub fx_sigma: HashMap<String, f64>,
}

impl Yardstick {
    /// `p` with each test's force σ the yardstick's (a test it does not hold keeps its own).
    pub fn apply(&self, p: &TireProblem) -> TireProblem {
        let mut out = p.clone();
        for t in &mut out.tests {
            if let Some(&s) = self.fx_sigma.get(&t.id) {
                t.fx_sigma = s;
            }
        }
        out
    }

    /// χ² of a fit's residual rows rescored with these σ: the force rows' weighted
    /// residuals (predicted − measured)/σ_own become (predicted − measured)/σ_yard;
    /// `chi2` (the fit's own, over the same rows) changes by the difference, so it is
    /// returned bit for bit where the σ agree.
    pub fn chi2(&self, chi2: f64, rows: &[ResidualRow]) -> f64 {
        chi2 + self.chi2_delta(rows)
    }

    /// What rescoring adds to the χ² of these rows ([`Yardstick::chi2`]; 0 where the
    /// σ agree).
    pub fn chi2_delta(&self, rows: &[ResidualRow]) -> f64 {
        rows.iter()
            .filter(|r| r.quantity == Observed::Force)
            .filter_map(|r| {
                let s = *self.fx_sigma.get(&r.test_id)?;
                (s != r.sigma).then(|| (r.residual * r.sigma / s).powi(2) - r.residual.powi(2))
            })
            .sum()
    }
}

/// Per compared tire, the yardstick of these fits ([`Yardstick`]).
pub fn yardsticks(fits: &[ExperimentFit], tires: &[String]) -> Vec<Yardstick> {
    tires
        .iter()
        .map(|tire| {
            let sigmas: Vec<Option<HashMap<String, f64>>> = fits
                .iter()
                .map(|f| {
                    let tf = f.tires.iter().find(|t| &t.tire == tire)?;
                    let p = tf.problem.as_deref()?;
                    Some(p.tests.iter().map(|t| (t.id.clone(), t.fx_sigma)).collect())
                })
                .collect();
            let log_sum = |m: &HashMap<String, f64>| m.values().map(|s| s.ln()).sum::<f64>();
            let Some(from) = (0..fits.len())
                .filter(|&i| sigmas[i].as_ref().is_some_and(|m| log_sum(m).is_finite()))
                .min_by(|&a, &b| {
                    let (la, lb) = (
                        log_sum(sigmas[a].as_ref().expect("filtered")),
                        log_sum(sigmas[b].as_ref().expect("filtered")),
                    );
                    la.total_cmp(&lb).then(a.cmp(&b))
                })
            else {
                return Yardstick::default();
            };
            let fx_sigma = sigmas[from].clone().expect("filtered");
            let differs = sigmas.iter().flatten().any(|m| {
                m.iter().any(|(id, s)| {
                    fx_sigma
                        .get(id)
                        .is_some_and(|y| (y - s).abs() > 1e-12 * y.abs())
                })
            });
            Yardstick {
                from,
                differs,
                fx_sigma,
            }
        })
        .collect()
}

/// The tire problems the fit of an experiment ran on (each with its priors).
fn problems(fit: &ExperimentFit) -> Result<Vec<TireProblem>, CompareError> {
    fit.tires
        .iter()
        .map(|t| {
            t.problem.as_deref().cloned().ok_or_else(|| {
                CompareError::Refused(format!(
                    "{}: tire {}: the fit kept no problem to cross-validate",
                    fit.name, t.tire
                ))
            })
        })
        .collect()
}

fn score(
    exp: &Experiment,
    fit: ExperimentFit,
    tires: &[String],
    yard: &[Yardstick],
    any_joint: bool,
    progress: &Progress,
) -> Result<Compared, CompareError> {
    // Every tire the experiment fits (a joint fit needs them all), then the compared ones.
    let own: Vec<String> = fit.tires.iter().map(|t| t.tire.clone()).collect();
    let problems = problems(&fit)?;
    // each own tire's yardstick (a tire not compared keeps its own σ)
    let own_yard: Vec<Yardstick> = own
        .iter()
        .map(|t| {
            tires
                .iter()
                .position(|c| c == t)
                .map_or_else(Yardstick::default, |k| yard[k].clone())
        })
        .collect();
    let scored: Vec<TireProblem> = problems
        .iter()
        .zip(&own_yard)
        .map(|(p, y)| y.apply(p))
        .collect();
    let chi2_delta = |k: usize| own_yard[k].chi2_delta(&fit.tires[k].residuals);
    let criteria_of = |k: usize| {
        fit.tires[k]
            .uncertainty
            .as_ref()
            .map(|u| Criteria::new(u.n_data, u.n_free, u.chi2 + chi2_delta(k)))
    };
    let status_of = |k: usize| fit.tires[k].status.name().to_string();
    let (own_cv, joint) = if shares(exp) {
        let free = JointProblem::new(problems.clone()).free;
        let settings = lm_settings(exp, &free.0)?;
        let sh = fit.shared.as_ref();
        let names = sh.map_or(Vec::new(), |s| s.names.clone());
        // the joint fit's optimum as a warm start of every refit (cv module docs)
        let warm: Vec<Vec<f64>> = sh.map(|s| s.runs[s.best].z.clone()).into_iter().collect();
        let (joint_cv, per_tire) = cv::joint(
            exp,
            &problems,
            &scored,
            &names,
            &warm,
            &settings,
            progress.tick,
        );
        let delta: f64 = (0..fit.tires.len()).map(chi2_delta).sum();
        let joint = Score {
            criteria: sh
                .and_then(|s| s.uncertainty.as_ref())
                .map(|u| Criteria::new(u.n_data, u.n_free, u.chi2 + delta)),
            cv: joint_cv,
            status: sh.map_or("failed".into(), |s| s.status.name().to_string()),
        };
        (per_tire, Some(joint))
    } else {
        let mut settings = Vec::new();
        for p in &problems {
            settings.push(lm_settings(exp, &p.free.0)?);
        }
        use rayon::prelude::*;
        // each tire's optimum as a warm start of its refits (cv module docs)
        let warm: Vec<Vec<Vec<f64>>> = fit
            .tires
            .iter()
            .map(|t| vec![t.best_run().z.clone()])
            .collect();
        let cvs: Vec<CrossValidation> = problems
            .par_iter()
            .zip(&scored)
            .zip(&settings)
            .zip(&warm)
            .map(|(((p, y), s), w)| cv::tire(exp, p, y, w, s, progress.tick))
            .collect();
        (cvs, None)
    };
    let joint = joint.or_else(|| any_joint.then(|| independent_joint(&fit, &own_cv, &criteria_of)));
    let scores = tires
        .iter()
        .map(|t| {
            let k = own
                .iter()
                .position(|o| o == t)
                .expect("a compared tire is fitted");
            Score {
                criteria: criteria_of(k),
                cv: own_cv[k].clone(),
                status: status_of(k),
            }
        })
        .collect();
    Ok(Compared {
        file: exp.file.clone(),
        name: exp.name.clone(),
        variant: variant(exp),
        fit,
        scores,
        joint,
    })
}

/// Tires fitted separately, taken together: n, k and χ² add, and the held-out
/// rows of all tires pool into one RMS (holding a group out of every tire at once
/// refits each tire as its own cross-validation did).
fn independent_joint(
    fit: &ExperimentFit,
    cvs: &[CrossValidation],
    criteria_of: &dyn Fn(usize) -> Option<Criteria>,
) -> Score {
    let criteria = (0..fit.tires.len())
        .map(criteria_of)
        .try_fold(None::<Criteria>, |acc, c| {
            let c = c?;
            Some(Some(acc.map_or(c, |a| a.add(&c))))
        })
        .flatten();
    let held: Vec<cv::Held> = cvs.iter().flat_map(|c| c.held.iter().cloned()).collect();
    let mut cv = CrossValidation::from_held(held);
    if let Some(n) = cvs.iter().find_map(|c| c.note.clone()) {
        cv.rms = None;
        cv.note = Some(n);
    }
    let mut statuses: Vec<&str> = fit.tires.iter().map(|t| t.status.name()).collect();
    statuses.dedup();
    let status = if statuses.len() == 1 {
        format!("{} (each tire)", statuses[0])
    } else {
        fit.tires
            .iter()
            .map(|t| format!("{}: {}", t.tire, t.status.name()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    Score {
        criteria,
        cv,
        status,
    }
}

#[cfg(test)]
mod rank_tests {
    use super::rank;

    /// Issue 20: a joint comparison named a "CV" winner where only one experiment
    /// had a CV score; the information criteria still rank what they have.
    #[test]
    fn a_cv_score_only_one_experiment_has_ranks_nothing() {
        assert_eq!(rank("cv_rms", &[Some(1.2), None], &[2, 2]), None);
        assert_eq!(rank("cv_rms", &[Some(1.2), Some(0.9)], &[2, 2]), Some(1));
        assert_eq!(rank("cv_rms", &[Some(1.2), Some(f64::NAN)], &[2, 2]), None);
        assert_eq!(rank("aic", &[Some(10.0), None], &[2, 2]), Some(0));
    }
}

#[cfg(test)]
mod yardstick_tests {
    use super::*;
    use crate::calibrate::fit::{Observed, ResidualRow};

    fn row(id: &str, quantity: Observed, residual: f64, sigma: f64) -> ResidualRow {
        ResidualRow {
            test_id: id.into(),
            mode: crate::io::campaign::Mode::Braking,
            speed: 0.06,
            slip: -0.05,
            ice_temp_c: -10.0,
            load: 5600.0,
            quantity,
            measured: 100.0,
            fx_signed: None,
            predicted: 100.0 + residual * sigma,
            sigma,
            residual,
            wet_fraction: 0.0,
            film_regime: "dry".into(),
            regime_counts: [0; 3],
        }
    }

    /// Rescoring is the closed form Σ ((pred − meas)/σ_yard)²: a force row's weighted
    /// residual scales by σ_own/σ_yard, a thermocouple row and a row the yardstick
    /// does not hold keep theirs, and equal σ give the fit's χ² bit for bit.
    #[test]
    fn rescored_chi2_is_the_closed_form() {
        let rows = [
            row("a", Observed::Force, 2.0, 30.0),
            row("b", Observed::Force, -1.0, 10.0),
            row("a", Observed::Temperature, 0.5, 0.2),
            row("c", Observed::Force, 3.0, 5.0),
        ];
        let own: f64 = rows.iter().map(|r| r.residual * r.residual).sum();
        let y = Yardstick {
            from: 0,
            differs: true,
            fx_sigma: [("a".to_string(), 10.0), ("b".to_string(), 10.0)].into(),
        };
        // a: (2·30/10)² = 36; b: 1; ΔT row 0.25; c (not held): 9
        let want = 36.0 + 1.0 + 0.25 + 9.0;
        assert!(
            (y.chi2(own, &rows) - want).abs() < 1e-12,
            "{}",
            y.chi2(own, &rows)
        );
        let same = Yardstick {
            fx_sigma: [("a".to_string(), 30.0), ("b".to_string(), 10.0)].into(),
            ..y
        };
        assert_eq!(same.chi2(own, &rows), own);
    }
}
