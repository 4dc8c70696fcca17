//! `atiim plan`: which rig tests to run next, and how many, so that the inputs the
//! data leave open become identifiable.
//!
//! The experiment is fitted as `atiim fit` fits it; at the estimate ẑ (fitted
//! coordinates: ln θ for scale-type inputs) the information of the data taken is
//! F = JᵀJ of the fit problem's weighted residuals (forces and thermocouples, each
//! over its σ, plus the prior rows), through [`crate::calibrate::problem`], so model
//! variants and shared inputs enter as in the fit. Each candidate test of the
//! candidates file ([`candidates`]) is made a test of the same problem — on the
//! campaign's measured map of the tire nearest in load and slip (within the
//! campaign's `load_tolerance` in load and inflation), or on the synthetic patch
//! model ([`crate::synth::patch`]) where none is that near — with the campaign's
//! noise (σ_F/F_z and σ_T of the tire's tests), and its Jacobian row(s) at ẑ are its
//! information. [`optimal::greedy`] then chooses N tests for the weakest input (the
//! default: Σ relative variance⁴ over the inputs the candidates inform), by
//! D-optimality (`criterion = "d-optimal"`), or by the variance of one input
//! (`--target`): N for each tire among its own candidates
//! (`allocation = "per-tire"`, the default when no input is shared), or N over all
//! tires on the joint information (`"joint"`, the default with shared inputs). Where F is singular
//! (an input no data depends on), a ridge is added: a prior of standard deviation
//! equal to each input's bound range in the fitted coordinate (10 where a bound is
//! infinite), far weaker than any data.
//!
//! Predicted standard errors are √diag((F + R)⁻¹) with the noise as the campaign
//! states it (not scaled by the fit's reduced χ²), SI: θ σ_z for inputs fitted in
//! log space. The loss is taken as linear (a robust loss's weights at the optimum
//! are not applied).

pub mod candidates;
pub mod optimal;
pub mod record;
pub mod settings;

pub use settings::{Allocation, PlanSettings};

use crate::calibrate::fit::{fit_experiment, fit_layers, load_campaigns, ExperimentFit};
use crate::calibrate::problem::{JointProblem, Residuals, TireProblem};
use crate::calibrate::result::Identifiability;
use crate::calibrate::CalibrationError;
use crate::calibrate::Experiment;
use crate::io::campaign::Campaign;
use crate::io::params::ParamSets;
use crate::io::IoError;
use crate::model::inputs::{Operation, Param, Transform};
use crate::model::ModelError;
use crate::parameters::Scope;
use crate::resolve::Source;
use crate::synth::campaign::{ConditionToml, NoiseToml};
use crate::synth::design::Design;
pub use crate::synth::maps::MapSource;
use crate::synth::maps::{TireMaps, Wanted};
use candidates::Candidate;
use nalgebra::DMatrix;
use optimal::Criterion;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What stops a plan.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error("{context}: {source}")]
    Model { context: String, source: ModelError },
    #[error("{0}")]
    Input(String),
}

/// One entry of the fitted vector: a tire's input, or a shared one.
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinate {
    /// `f` (shared, or the only tire) or `B.f`
    pub name: String,
    /// None for a shared input
    pub tire: Option<String>,
    pub param: Param,
    /// At the estimate, SI
    pub value: f64,
    pub transform: Transform,
    /// The fit's own standard error (scaled as the fit scales it), if it gave one
    pub fit_stderr: Option<f64>,
}

/// One chosen test.
#[derive(Debug, Clone, PartialEq)]
pub struct Chosen {
    pub candidate: Candidate,
    pub map: MapSource,
    /// The criterion's gain (log det, or variance in the fitted coordinate)
    pub gain: f64,
    /// Predicted stderr of every coordinate after this test and all before it, SI
    pub stderr: Vec<f64>,
}

/// The noise a tire's candidates get.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// σ_F / F_z (median over the tire's tests)
    pub fx_sigma_rel: f64,
    /// σ_T, K (median over the tire's thermocouple readings; None: no readings)
    pub dt_sigma: Option<f64>,
}

/// The whole plan, as a value the report layer writes out.
#[derive(Debug, Clone)]
pub struct Plan {
    pub experiment: String,
    pub experiment_file: PathBuf,
    pub campaign: String,
    pub candidates_file: PathBuf,
    pub settings: PlanSettings,
    pub coordinates: Vec<Coordinate>,
    /// Ridge standard deviations per coordinate (fitted coordinate), when applied
    pub ridge_sd: Option<Vec<f64>>,
    /// Predicted stderr before any added test, SI
    pub base_stderr: Vec<f64>,
    pub chosen: Vec<Chosen>,
    /// Candidates within the limits, and those outside (with the limit)
    pub n_candidates: usize,
    pub excluded: Vec<(String, String)>,
    /// How many candidates had a measured map
    pub n_measured_maps: usize,
    /// Fewer than N chosen: no remaining candidate adds information
    pub exhausted: bool,
    pub noise: BTreeMap<String, Noise>,
    /// Which data the fit had (rows), per tire
    pub n_data: BTreeMap<String, usize>,
    /// plan-design.toml, with `compounds` still absolute (the writer makes it
    /// relative to where it writes)
    pub design: Design,
    /// The compounds file of the design (absolute or as the campaign names it)
    pub compounds: PathBuf,
    /// What `[truth]` holds, in words
    pub truth_source: String,
    /// The model variant the plan evaluates, in a sentence
    pub variant: String,
    /// The fit the plan starts from
    pub fit: ExperimentFit,
}

impl Plan {
    /// Relative standard error: stderr / |value|.
    pub fn relative(&self, k: usize, stderr: f64) -> f64 {
        stderr / self.coordinates[k].value.abs()
    }
    /// The coordinates the chosen tests inform: those of the tires with a chosen
    /// test, and the shared ones (the others keep the fit's information).
    pub fn shown(&self) -> Vec<usize> {
        (0..self.coordinates.len())
            .filter(|&k| {
                self.coordinates[k]
                    .tire
                    .as_deref()
                    .is_none_or(|t| self.chosen.iter().any(|c| c.candidate.tire == t))
            })
            .collect()
    }
    /// The coordinates of `tire` (its own and the shared ones), by index.
    pub fn of_tire(&self, tire: &str) -> Vec<usize> {
        (0..self.coordinates.len())
            .filter(|&k| {
                self.coordinates[k]
                    .tire
                    .as_deref()
                    .is_none_or(|t| t == tire)
            })
            .collect()
    }
}

fn model_err(context: String) -> impl Fn(ModelError) -> PlanError {
    move |source| PlanError::Model {
        context: context.clone(),
        source,
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// SI stderr of coordinate `c` from its fitted-coordinate variance.
fn stderr_si(c: &Coordinate, var_z: f64) -> f64 {
    let s = var_z.max(0.0).sqrt();
    match c.transform {
        Transform::Log => c.value * s,
        Transform::Linear => s,
    }
}

/// Plans the next tests of experiment `exp` from the candidates file `candidates`.
/// `progress` hears the fit's stages.
pub fn plan(
    exp: &Experiment,
    candidates_path: &Path,
    settings: &PlanSettings,
    progress: &(dyn Fn(&str, &str) + Sync),
) -> Result<Plan, PlanError> {
    let mut cands = candidates::read(candidates_path)?;
    // The truth a dry run would be made at: read (each value checked against its
    // physical domain, at its line) before any work.
    if let Some(path) = &settings.truth_from {
        crate::io::params::read(path)?;
    }
    let file = exp.file.display().to_string();
    // A target that is no free input is refused before the fit, not after it.
    target_is_free(exp, settings.target, &file)?;
    let camps = load_campaigns(exp)?;
    let fit = converged_fit(exp, &file, progress)?;
    let tires: Vec<String> = fit.tires.iter().map(|t| t.tire.clone()).collect();
    let fixed_sets = exp.fixed_sets()?;
    // The problems the fit ran on (each tire's with its priors), not built again.
    let mut problems = Vec::new();
    for tf in &fit.tires {
        let pr = tf.problem.as_deref().ok_or_else(|| {
            PlanError::Input(format!("{file}: tire {}: the fit kept no problem", tf.tire))
        })?;
        problems.push(pr.clone());
    }
    let joint = JointProblem::new(problems);
    let z = estimate_of(&fit);
    let p = joint.n_params();
    let coordinates = coordinates_of(&fit, &joint, &z, &tires);
    // Information of the data taken (and the prior rows) at the estimate.
    let mut r = vec![0.0; joint.n_residuals()];
    let mut j = DMatrix::zeros(joint.n_residuals(), p);
    joint
        .residuals_and_jacobian(&z, &mut r, &mut j)
        .map_err(model_err(format!("{file}: at the estimate")))?;
    let base = j.transpose() * &j;
    let est = Estimate {
        exp,
        camps: &camps,
        tires: &tires,
        fixed_sets: &fixed_sets,
        joint: &joint,
        z: &z,
    };
    keep_fitted_tires(&mut cands, &tires, &camps, candidates_path, &file)?;
    let CandidateInfo {
        noise,
        rows,
        maps,
        order,
    } = candidate_info(&est, &cands.tests, candidates_path)?;
    if order.is_empty() {
        return Err(PlanError::Input(format!(
            "{}: every candidate is outside [limits]: nothing to plan",
            candidates_path.display()
        )));
    }
    let sd = ridge_sd(&joint);
    let ridge: Vec<f64> = sd.iter().map(|s| 1.0 / (s * s)).collect();
    let criterion = criterion_of(
        settings.target,
        settings.criterion,
        &coordinates,
        &rows,
        &joint,
        &file,
    )?;
    // A target no candidate informs (its columns zero in every candidate's rows):
    // any n tests would leave its variance as it is, so there is nothing to plan.
    if let (Criterion::Target(ks), Some(t)) = (&criterion, settings.target) {
        let informs = |m: &DMatrix<f64>| {
            ks.iter()
                .any(|&(k, _)| (0..m.nrows()).any(|i| m[(i, k)] != 0.0 && m[(i, k)].is_finite()))
        };
        if !rows.iter().any(informs) {
            return Err(PlanError::Input(format!(
                "--target {}: no candidate of {} informs it (its sensitivity is zero in every candidate test); choose another target or other candidates",
                t.name(),
                candidates_path.display()
            )));
        }
    }
    let allocation = settings
        .allocation
        .unwrap_or_else(|| default_allocation(exp));
    let sel = select(
        allocation, &base, &ridge, &rows, &order, &tires, settings.n, &criterion,
    )
    .ok_or_else(|| {
        PlanError::Input(format!(
            "{file}: the information at the estimate cannot be inverted even with the ridge"
        ))
    })?;
    refuse_no_tests(&sel, &file, candidates_path, settings.target)?;
    let settings = &PlanSettings {
        allocation: Some(allocation),
        ..settings.clone()
    };
    let se = |cov: &DMatrix<f64>| -> Vec<f64> {
        (0..p)
            .map(|k| stderr_si(&coordinates[k], cov[(k, k)]))
            .collect()
    };
    let chosen: Vec<Chosen> = sel
        .order
        .iter()
        .zip(&sel.gains)
        .zip(&sel.covariances)
        .map(|((&i, &gain), cov)| Chosen {
            candidate: order[i].clone(),
            map: maps[i].clone(),
            gain,
            stderr: se(cov),
        })
        .collect();
    let (design, compounds, truth_source) =
        design_of(exp, &camps, &fit, &chosen, &noise, &cands, settings)?;
    let n_data = tires
        .iter()
        .zip(&joint.tires)
        .map(|(t, pr)| (t.clone(), pr.n_data()))
        .collect();
    Ok(Plan {
        experiment: exp.name.clone(),
        experiment_file: exp.file.clone(),
        campaign: fit.campaign.clone(),
        candidates_file: candidates_path.to_path_buf(),
        settings: settings.clone(),
        base_stderr: se(&sel.base_covariance),
        coordinates,
        ridge_sd: sel.ridged.then_some(sd),
        chosen,
        n_candidates: order.len(),
        excluded: cands
            .excluded
            .iter()
            .map(|(c, why)| (c.id.clone(), why.clone()))
            .collect(),
        n_measured_maps: maps
            .iter()
            .filter(|m| matches!(m, MapSource::Measured { .. }))
            .count(),
        exhausted: sel.exhausted,
        noise,
        n_data,
        design,
        compounds,
        truth_source,
        variant: exp.variant.sentence(exp.beta),
        fit,
    })
}

/// The candidates of the fitted tires: one of a tire the campaign does not have is
/// a mistake in the file (an error naming its line); one of a campaign's tire that
/// the experiment leaves out (`tires`) is not for this plan, and is dropped.
fn keep_fitted_tires(
    cands: &mut candidates::Candidates,
    tires: &[String],
    camps: &[Campaign],
    candidates_path: &Path,
    file: &str,
) -> Result<(), PlanError> {
    let in_campaign = crate::calibrate::fit::campaign_tires(camps);
    if let Some(c) = cands
        .tests
        .iter()
        .find(|c| !tires.contains(&c.tire) && !in_campaign.contains(&c.tire))
    {
        return Err(PlanError::Input(format!(
            "{}:{}: conditions {:?}: tire {} is not fitted by {file} (tires: {})",
            candidates_path.display(),
            c.line,
            c.label,
            c.tire,
            tires.join(", ")
        )));
    }
    cands.tests.retain(|c| tires.contains(&c.tire));
    cands.excluded.retain(|(c, _)| tires.contains(&c.tire));
    Ok(())
}

/// The greedy selection under `allocation`: n over all tires (joint), or n for
/// each tire among its own candidates (per-tire; `order[i]` is candidate i).
#[allow(clippy::too_many_arguments)]
fn select(
    allocation: Allocation,
    base: &DMatrix<f64>,
    ridge: &[f64],
    rows: &[DMatrix<f64>],
    order: &[candidates::Candidate],
    tires: &[String],
    n: usize,
    criterion: &optimal::Criterion,
) -> Option<optimal::Selection> {
    match allocation {
        Allocation::Joint => optimal::greedy(base, ridge, rows, n, criterion),
        Allocation::PerTire => {
            let group: Vec<usize> = order
                .iter()
                .map(|c| {
                    tires
                        .iter()
                        .position(|t| *t == c.tire)
                        .unwrap_or(usize::MAX)
                })
                .collect();
            optimal::greedy_groups(base, ridge, rows, &group, &vec![n; tires.len()], criterion)
        }
    }
}

/// The predicted relative standard error a plan aims to bring every input to.
pub const REL_STDERR_GOAL: f64 = 0.30;

impl Plan {
    /// The inputs whose predicted relative standard error after the plan is still
    /// above [`REL_STDERR_GOAL`]: (coordinate, relative stderr after, before, the
    /// fraction by which the last test that informs it lowered it).
    pub fn still_open(&self) -> Vec<(usize, f64, f64, Option<f64>)> {
        let after = self.chosen.last().map_or(&self.base_stderr, |c| &c.stderr);
        (0..self.coordinates.len())
            .filter_map(|k| {
                let rel = self.relative(k, after[k]);
                if rel <= REL_STDERR_GOAL {
                    return None;
                }
                // Its stderr along the chosen tests that can inform it (its tire's;
                // every test for a shared input), and how much the last four of
                // them lowered it (or the last step that did, with fewer).
                let mut seq = vec![self.base_stderr[k]];
                seq.extend(
                    self.chosen
                        .iter()
                        .filter(|c| {
                            self.coordinates[k]
                                .tire
                                .as_deref()
                                .is_none_or(|t| c.candidate.tire == t)
                        })
                        .map(|c| c.stderr[k]),
                );
                let last = seq
                    .windows(2)
                    .rev()
                    .find(|w| w[1] < w[0])
                    .map(|w| 1.0 - w[1] / w[0]);
                let recent = (seq.len() > 4).then(|| 1.0 - seq[seq.len() - 1] / seq[seq.len() - 5]);
                Some((
                    k,
                    rel,
                    self.relative(k, self.base_stderr[k]),
                    recent.or(last),
                ))
            })
            .collect()
    }

    /// [`Plan::still_open`] in words, for the report and the command line (None when
    /// every input reaches the goal).
    pub fn still_open_text(&self) -> Option<String> {
        let open = self.still_open();
        if open.is_empty() {
            return None;
        }
        let pc = |v: f64| format!("{} %", crate::format::percent(100.0 * v));
        let list: Vec<String> = open
            .iter()
            .map(|&(k, a, b, recent)| {
                let name = &self.coordinates[k].name;
                let why = match recent {
                    Some(f) if f < 0.01 => "the last tests chosen no longer lower it: these candidates hold little more about it, and more of the same kind will not get it there; candidates at other conditions (speed, load, ice temperature) are needed".to_string(),
                    Some(f) => format!("the last tests still lowered it by {}: more tests (`--n`) may reach the goal", pc(f)),
                    None => "no chosen test lowers it: no candidate informs it".to_string(),
                };
                format!("{name} {} (from {}): {why}", pc(a), pc(b))
            })
            .collect();
        Some(format!(
            "after these tests, {} above {} predicted relative standard error — {}.",
            if open.len() == 1 {
                "one input is still"
            } else {
                "inputs are still"
            },
            pc(REL_STDERR_GOAL),
            list.join("; ")
        ))
    }
}

/// The allocation a plan takes when its settings name none: per-tire unless an input
/// is shared across the tires (then their problems are one).
pub fn default_allocation(exp: &Experiment) -> Allocation {
    if exp
        .parameters
        .iter()
        .any(|p| p.vary && p.scope == crate::parameters::Scope::Shared)
    {
        Allocation::Joint
    } else {
        Allocation::PerTire
    }
}

/// The fit as `atiim fit` makes it, without profiles (they do not enter a plan);
/// every tire must have converged (`file`: the experiment's, for messages).
fn converged_fit(
    exp: &Experiment,
    file: &str,
    progress: &(dyn Fn(&str, &str) + Sync),
) -> Result<ExperimentFit, PlanError> {
    let mut quick = exp.clone();
    quick.fit.profiles = false;
    let fit = fit_experiment(&quick, progress)?;
    if let Some(t) = fit.tires.iter().find(|t| !t.status.is_success()) {
        return Err(PlanError::Input(format!(
            "{file}: tire {}: the fit did not converge ({}): a plan needs an estimate",
            t.tire,
            t.status.name()
        )));
    }
    Ok(fit)
}

/// The estimate ẑ in the joint columns: the shared fit's best run, or each tire's.
fn estimate_of(fit: &ExperimentFit) -> Vec<f64> {
    match &fit.shared {
        Some(s) => s.runs[s.best].z.clone(),
        None => fit
            .tires
            .iter()
            .flat_map(|t| t.best_run().z.clone())
            .collect(),
    }
}

/// What a plan builds on: the experiment, its campaigns, its fitted tires with their
/// fixed sets, and the joint fit problem at the estimate ẑ.
struct Estimate<'a> {
    exp: &'a Experiment,
    camps: &'a [Campaign],
    tires: &'a [String],
    fixed_sets: &'a ParamSets,
    joint: &'a JointProblem,
    z: &'a [f64],
}

/// Every candidate's information rows in the joint columns, in order, with its
/// map's source, and each fitted tire's noise.
struct CandidateInfo {
    noise: BTreeMap<String, Noise>,
    rows: Vec<DMatrix<f64>>,
    maps: Vec<MapSource>,
    order: Vec<Candidate>,
}

/// Every candidate's rows, in the joint columns, tire by tire (`cands_file`: the
/// candidates file, for messages).
fn candidate_info(
    est: &Estimate,
    cands: &[Candidate],
    cands_file: &Path,
) -> Result<CandidateInfo, PlanError> {
    let (joint, p) = (est.joint, est.joint.n_params());
    let mut noise = BTreeMap::new();
    let mut rows: Vec<DMatrix<f64>> = Vec::with_capacity(cands.len());
    let mut maps = Vec::with_capacity(cands.len());
    let mut order = Vec::new();
    for (k, tire) in est.tires.iter().enumerate() {
        let mine: Vec<&Candidate> = cands.iter().filter(|c| &c.tire == tire).collect();
        let n = tire_noise(est.camps, &joint.tires[k], tire);
        noise.insert(tire.clone(), n);
        if mine.is_empty() {
            continue;
        }
        let (local, srcs) = candidate_rows(
            est.exp,
            est.camps,
            &joint.tires[k],
            tire,
            &mine,
            n,
            est.fixed_sets,
            &joint.local(k, est.z),
            cands_file,
        )?;
        for (c, (lj, src)) in mine.into_iter().zip(local.into_iter().zip(srcs)) {
            let mut g = DMatrix::zeros(lj.nrows(), p);
            for (lc, &gc) in joint.columns[k].iter().enumerate() {
                for i in 0..lj.nrows() {
                    g[(i, gc)] = lj[(i, lc)];
                }
            }
            rows.push(g);
            maps.push(src);
            order.push(c.clone());
        }
    }
    Ok(CandidateInfo {
        noise,
        rows,
        maps,
        order,
    })
}

/// The ridge's standard deviations: a prior as wide as the bounds, in the fitted
/// coordinate (10 where a bound is infinite).
fn ridge_sd(joint: &JointProblem) -> Vec<f64> {
    joint
        .free
        .iter()
        .map(|f| {
            let w = f.upper() - f.lower();
            if w.is_finite() && w > 0.0 {
                w
            } else {
                10.0
            }
        })
        .collect()
}

/// No test adds information (a target at a bound, where its column barely moves):
/// a plan of no tests is no plan, and its design no campaign synth can write.
fn refuse_no_tests(
    sel: &optimal::Selection,
    file: &str,
    candidates_path: &Path,
    target: Option<Param>,
) -> Result<(), PlanError> {
    if !sel.order.is_empty() {
        return Ok(());
    }
    Err(PlanError::Input(format!(
        "{file}: no candidate of {} adds information{}: nothing to plan; choose other candidates{}",
        candidates_path.display(),
        target
            .map(|t| format!(" on --target {}", t.name()))
            .unwrap_or_default(),
        if target.is_some() {
            " or another target"
        } else {
            ""
        }
    )))
}

/// `target` among the experiment's free inputs, or the error naming them.
fn target_is_free(exp: &Experiment, target: Option<Param>, file: &str) -> Result<(), PlanError> {
    let Some(t) = target else {
        return Ok(());
    };
    let free = exp.free_names();
    if free.contains(&t.name()) {
        return Ok(());
    }
    Err(PlanError::Input(format!(
        "--target {}: not a free input of {file} (free: {})",
        t.name(),
        free.join(", ")
    )))
}

/// The weight that turns coordinate `c`'s variance into a relative variance: 1 for
/// ln θ, 1/θ² for a linear coordinate.
fn relative_weight(c: &Coordinate) -> f64 {
    match c.transform {
        Transform::Log => 1.0,
        Transform::Linear => 1.0 / (c.value * c.value).max(f64::MIN_POSITIVE),
    }
}

/// The variance of the `target` input's coordinates (weighted to relative variance
/// where fitted linearly), which must be free; without a target, the settings'
/// criterion: D-optimality, or the weakest input's relative variance among the
/// coordinates some candidate's `rows` inform (one no candidate moves cannot be
/// served, and would make every step's gain nil).
fn criterion_of(
    target: Option<Param>,
    criterion: settings::PlanCriterion,
    coordinates: &[Coordinate],
    rows: &[DMatrix<f64>],
    joint: &JointProblem,
    file: &str,
) -> Result<Criterion, PlanError> {
    Ok(match target {
        None => match criterion {
            settings::PlanCriterion::DOptimal => Criterion::DOptimal,
            settings::PlanCriterion::Weakest => {
                let informed = |k: usize| {
                    rows.iter()
                        .any(|m| (0..m.nrows()).any(|i| m[(i, k)] != 0.0 && m[(i, k)].is_finite()))
                };
                Criterion::Weakest(
                    coordinates
                        .iter()
                        .enumerate()
                        .filter(|(k, _)| informed(*k))
                        .map(|(k, c)| (k, relative_weight(c)))
                        .collect(),
                )
            }
        },
        Some(t) => {
            let ks: Vec<(usize, f64)> = coordinates
                .iter()
                .enumerate()
                .filter(|(_, c)| c.param == t)
                .map(|(k, c)| (k, relative_weight(c)))
                .collect();
            if ks.is_empty() {
                // each input once, though every tire frees it
                let mut free: Vec<&str> = Vec::new();
                for f in joint.free.iter() {
                    if !free.contains(&f.param.name()) {
                        free.push(f.param.name());
                    }
                }
                return Err(PlanError::Input(format!(
                    "--target {}: not a free input of {file} (free: {})",
                    t.name(),
                    free.join(", ")
                )));
            }
            Criterion::Target(ks)
        }
    })
}

/// The fitted vector's entries with their values at the estimate.
fn coordinates_of(
    fit: &ExperimentFit,
    joint: &JointProblem,
    z: &[f64],
    tires: &[String],
) -> Vec<Coordinate> {
    let one_tire = tires.len() == 1;
    (0..joint.n_params())
        .map(|g| {
            let f = joint.free[g];
            let shared = f.scope == Scope::Shared;
            let k = joint
                .columns
                .iter()
                .position(|c| c.contains(&g))
                .unwrap_or(0);
            let lc = joint.columns[k].iter().position(|&c| c == g).unwrap_or(0);
            let fit_stderr = match (&fit.shared, shared) {
                (Some(s), true) => s
                    .uncertainty
                    .as_ref()
                    .and_then(|u| u.params.get(g))
                    .and_then(|u| u.stderr),
                _ => fit.tires[k]
                    .uncertainty
                    .as_ref()
                    .and_then(|u| u.params.get(lc))
                    .and_then(|u| u.stderr),
            };
            Coordinate {
                name: if shared || one_tire {
                    f.param.name().to_string()
                } else {
                    format!("{}.{}", tires[k], f.param.name())
                },
                tire: (!shared).then(|| tires[k].clone()),
                param: f.param,
                value: f.transform.to_param(z[g]),
                transform: f.transform,
                fit_stderr,
            }
        })
        .collect()
}

/// The campaign's noise for a tire: σ_F/F_z and σ_T as its tests state them
/// (medians; a blank fx_sigma_N is 0.01 F_z, as the campaign format says).
fn tire_noise(camps: &[Campaign], problem: &TireProblem, tire: &str) -> Noise {
    let rel: Vec<f64> = problem.tests.iter().map(|t| t.fx_sigma / t.load).collect();
    let mut dt: Vec<f64> = problem
        .tests
        .iter()
        .filter_map(|t| t.dt_meas.map(|d| d.1))
        .collect();
    if dt.is_empty() {
        // the other tires' readings, when this tire has none
        dt = camps
            .iter()
            .flat_map(|c| c.tests.iter())
            .filter(|t| t.tire != tire)
            .filter_map(|t| t.dt_meas.map(|d| d.1))
            .collect();
    }
    Noise {
        fx_sigma_rel: median(rel).unwrap_or(0.01),
        dt_sigma: median(dt),
    }
}

/// Each candidate of one tire as a test of the fit problem at the estimate: its
/// weighted-residual rows of ∂r/∂z (force, then thermocouple), and its map's source.
#[allow(clippy::too_many_arguments)]
fn candidate_rows(
    exp: &Experiment,
    camps: &[Campaign],
    problem: &TireProblem,
    tire: &str,
    cands: &[&Candidate],
    noise: Noise,
    fixed_sets: &ParamSets,
    z: &[f64],
    cands_file: &Path,
) -> Result<(Vec<DMatrix<f64>>, Vec<MapSource>), PlanError> {
    let file = exp.file.display().to_string();
    // The tire's measured tests beside their prepared patches (same order as the fit's).
    let mut maps = TireMaps::new(camps, &problem.tests, tire);
    let template = problem
        .tests
        .first()
        .ok_or_else(|| PlanError::Input(format!("{file}: tire {tire} has no test")))?;
    let camp = camps
        .iter()
        .find(|c| c.tests.iter().any(|t| t.tire == tire))
        .ok_or_else(|| PlanError::Input(format!("{file}: tire {tire} is in no campaign")))?;
    let tc = camp.compounds.tire(tire, &camp.meta.compounds)?;
    let layers = fit_layers(exp, fixed_sets.get(tire));
    let mut tests = Vec::with_capacity(cands.len());
    let mut sources = Vec::with_capacity(cands.len());
    for c in cands {
        let ctx = format!("{file}: candidate {}", c.id);
        let (patch, source) = maps
            .patch(&Wanted {
                load: c.load_n,
                inflation: crate::units::from_kpa(c.inflation_kpa),
                slip: c.slip,
                temperatures_c: None,
            })
            .map_err(model_err(ctx.clone()))?;
        let (rubber, _) = tc.compound.at(crate::units::from_celsius(c.tire_temp_c));
        let inputs = layers
            .resolve(tc, rubber)
            .map_err(|e| PlanError::Input(format!("{ctx}: {e}")))?
            .params;
        let dt_meas = if c.thermocouple {
            let s = noise.dt_sigma.ok_or_else(|| {
                PlanError::Input(format!(
                    "{}:{}: conditions {:?} asks for thermocouples, but no test of the campaign states a dT_sigma_C to plan with",
                    cands_file.display(),
                    c.line,
                    c.label
                ))
            })?;
            Some((0.0, s))
        } else {
            None
        };
        // A prepared test like the tire's own (every field kept), with this
        // candidate's conditions; the measurements are zero (only ∂r/∂z is used).
        let mut t = template.clone();
        t.id = c.id.clone();
        t.mode = c.mode;
        t.patch = patch;
        t.op = Operation::from_celsius(c.speed_mps, c.slip, c.ice_temp_c);
        t.ice_temp_c = c.ice_temp_c;
        t.inputs = inputs;
        t.load = c.load_n;
        t.fx_abs = 0.0;
        t.fx = 0.0;
        t.fx_sigma = noise.fx_sigma_rel * c.load_n;
        t.dt_meas = dt_meas;
        t.thermal = None;
        tests.push(t);
        sources.push(source);
    }
    let n = tests.len();
    let with_dt: Vec<bool> = tests.iter().map(|t| t.dt_meas.is_some()).collect();
    let cp = TireProblem::new(tests, problem.free.clone(), problem.solver)
        .map_err(|(id, e)| model_err(format!("{file}: candidate {id}"))(e))?;
    let mut r = vec![0.0; cp.n_residuals()];
    let mut j = DMatrix::zeros(cp.n_residuals(), cp.n_params());
    cp.residuals_and_jacobian(z, &mut r, &mut j)
        .map_err(model_err(format!("{file}: the candidates of tire {tire}")))?;
    let mut out = Vec::with_capacity(n);
    let mut dt_row = n;
    for (i, has_dt) in with_dt.iter().enumerate() {
        let mut idx = vec![i];
        if *has_dt {
            idx.push(dt_row);
            dt_row += 1;
        }
        out.push(DMatrix::from_fn(idx.len(), cp.n_params(), |a, b| {
            j[(idx[a], b)]
        }));
    }
    if let Some((i, _)) = out
        .iter()
        .enumerate()
        .find(|(_, m)| !m.iter().all(|v| v.is_finite()))
    {
        return Err(PlanError::Input(format!(
            "{file}: candidate {}: its derivatives at the estimate are not finite",
            cands[i].id
        )));
    }
    Ok((out, sources))
}

/// The truth of a plan's dry run for `tires`, the words saying where it came from,
/// and the notes the design leads with (the fit's quality warnings, the inputs
/// left out).
fn dry_run_truth(
    exp: &Experiment,
    fit: &ExperimentFit,
    tires: &[String],
    settings: &PlanSettings,
) -> Result<(ParamSets, String, Vec<String>), PlanError> {
    // The truth of the dry run, per tire: the fit's estimate of each input the data
    // (or its prior) determine, the prior mean of one they do not, what the
    // experiment holds; an input with neither is left out and named, never the
    // start value or a bound the fit stopped at passed off as truth.
    let mut truth: ParamSets = BTreeMap::new();
    let mut notes: Vec<String> = Vec::new();
    for tf in fit.tires.iter().filter(|t| tires.contains(&t.tire)) {
        let mut set = BTreeMap::new();
        for (k, (f, &zk)) in tf.free.iter().zip(&tf.best_run().z).enumerate() {
            let determined = tf.rows.get(k).is_some_and(|r| {
                r.param == f.param
                    && matches!(
                        r.identifiability,
                        Identifiability::Identifiable | Identifiability::PriorDetermined(_)
                    )
            });
            if determined {
                set.insert(f.param, f.transform.to_param(zk));
            } else if let Some(prior) = f.prior {
                let mean = prior.mean();
                set.insert(f.param, mean);
                notes.push(format!(
                    "tire {}: {} is not identified by the fit; [truth] holds its prior mean {}",
                    tf.tire,
                    f.param.name(),
                    crate::format::sig(mean)
                ));
            } else {
                notes.push(format!(
                    "tire {}: {} is not identified by the fit and has no prior: it is not in [truth] \
                     (synth then takes the model's default, docs/model.md §1); give it with --truth-from",
                    tf.tire,
                    f.param.name()
                ));
            }
        }
        for (p, v, src) in &tf.fixed {
            if matches!(src, Source::Fixed | Source::Experiment) {
                set.insert(*p, *v);
            }
        }
        truth.insert(tf.tire.clone(), set);
    }
    let truth_source = match &settings.truth_from {
        None => format!("the estimate of the fit of {}", exp.name),
        Some(path) => {
            let sets = crate::io::params::read(path)?;
            for tire in tires {
                let given = sets.get(tire).ok_or_else(|| {
                    IoError::in_file(
                        path,
                        format!("no [tire.{tire}]: the plan has tests of tire {tire}"),
                    )
                })?;
                // what the file gives replaces the notes on those inputs
                notes.retain(|n| {
                    !given
                        .keys()
                        .any(|p| n.starts_with(&format!("tire {tire}: {} ", p.name())))
                });
                truth
                    .entry(tire.clone())
                    .or_default()
                    .extend(given.iter().map(|(p, v)| (*p, *v)));
            }
            format!(
                "{} (--truth-from; inputs it does not give: the estimate)",
                path.display()
            )
        }
    };
    // A fit that does not describe its data says so first.
    let mut warnings: Vec<String> = fit
        .tires
        .iter()
        .filter(|t| tires.contains(&t.tire))
        .flat_map(|t| {
            crate::calibrate::quality::warnings(t)
                .into_iter()
                .map(move |w| format!("WARNING, tire {}: {w}", t.tire))
        })
        .collect();
    warnings.extend(notes);
    Ok((truth, truth_source, warnings))
}

/// plan-design.toml: one `[[conditions]]` block per chosen test, in rank order.
fn design_of(
    exp: &Experiment,
    camps: &[Campaign],
    fit: &ExperimentFit,
    chosen: &[Chosen],
    noise: &BTreeMap<String, Noise>,
    cands: &candidates::Candidates,
    settings: &PlanSettings,
) -> Result<(Design, PathBuf, String), PlanError> {
    let mut tires: Vec<String> = chosen.iter().map(|c| c.candidate.tire.clone()).collect();
    tires.sort();
    tires.dedup();
    let (truth, truth_source, warnings) = dry_run_truth(exp, fit, &tires, settings)?;
    let conditions: Vec<ConditionToml> = chosen
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let c = &c.candidate;
            ConditionToml {
                label: format!("p{:02}", k + 1),
                tires: vec![c.tire.clone()],
                load_N: c.load_n,
                inflation_kPa: c.inflation_kpa,
                tire_temp_C: c.tire_temp_c,
                ice_temp_C: c.ice_temp_c,
                speeds_mps: vec![c.speed_mps],
                slips: vec![c.slip_written],
                modes: vec![c.mode.name().to_string()],
                thermocouple: c.thermocouple,
                replicates: None,
            }
        })
        .collect();
    let first = &camps[0];
    // How the campaign's maps were made, where it records it; else the defaults of
    // the shipped designs (3 % sensel noise, 3 kPa threshold, 1241 kPa saturation).
    let synthesis = crate::io::read_text(&first.dir.join("campaign.toml"))
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .and_then(|t| t.get("synthesis").and_then(|s| s.as_table()).cloned())
        .unwrap_or_default();
    let get = |k: &str, d: f64| {
        synthesis
            .get(k)
            .and_then(toml::Value::as_float)
            .unwrap_or(d)
    };
    let pick = |f: &dyn Fn(&Noise) -> Option<f64>| {
        median(
            tires
                .iter()
                .filter_map(|t| noise.get(t).and_then(f))
                .collect(),
        )
    };
    let noise_toml = NoiseToml {
        fx_sigma_rel: pick(&|n| Some(n.fx_sigma_rel)).unwrap_or(0.01),
        dT_sigma_C: pick(&|n| n.dt_sigma).unwrap_or(0.0),
        map_noise_rel: get("map_noise_rel", 0.03),
        map_threshold_kPa: get("map_threshold_kPa", 3.0),
        saturation_kPa: get("saturation_kPa", 1241.0),
    };
    let criterion = match settings.target {
        None => match settings.criterion {
            settings::PlanCriterion::Weakest => "the weakest input".to_string(),
            settings::PlanCriterion::DOptimal => "D-optimal".to_string(),
        },
        Some(t) => format!("least variance of {}", t.name()),
    };
    let design = Design {
        header: warnings
            .into_iter()
            .chain([
                "SYNTHETIC dry run of the tests `atiim plan` chose; regenerate with `atiim plan`.".into(),
                "Run: atiim synth plan-design.toml  (writes plan-campaign/ beside this file)".to_string(),
            ])
            .collect(),
        name: format!("{}-plan", exp.name),
        description: format!(
            "SYNTHETIC. The {} tests `atiim plan` chose ({criterion}) for experiment {} from {}, made at {}.",
            chosen.len(),
            exp.name,
            cands.file.display(),
            truth_source
        ),
        out: "plan-campaign".into(),
        compounds: String::new(),
        seed: settings.seed,
        leading_edge: first.meta.leading_edge,
        free_rolling_slip: cands.free_rolling_slip,
        mu_s: exp.mu_s,
        beta: exp.beta,
        variant: exp.variant,
        noise: noise_toml,
        truth,
        conditions,
    };
    Ok((design, first.meta.compounds.clone(), truth_source))
}
