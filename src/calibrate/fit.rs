//! One experiment: per tire, the multistart fit, its uncertainty, residuals and
//! profiles — the whole outcome as a value ([`ExperimentFit`]), which the report
//! layer writes out.

use super::lm::{LmSettings, LmStatus, XScale};
use super::multistart::{run_lm, RunResult, StartPlan};
use super::problem::{Held, JointEntry, JointProblem, ParameterSet, Residuals, TireProblem};
use super::result::{reason_text, BoundSide, Identifiability, ParamRow};
use super::settings::Repeatability;
use super::uncertainty::{analyse_with_priors, Uncertainty};
use super::CalibrationError;
use super::Experiment;
use crate::io::campaign::{self, Campaign, Mode};
use crate::model::film::Regime;
use crate::model::friction::FilmSolver;
use crate::model::inputs::Param;
use crate::model::ModelError;
use crate::parameters::{Loss, Parameter, Scope};
use crate::resolve::{prepare_tire, Layers, PrepareError, PreparedTest, Source};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// One row of `residuals.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualRow {
    pub test_id: String,
    pub mode: Mode,
    pub speed: f64,
    pub slip: f64,
    pub ice_temp_c: f64,
    /// F_z, N
    pub load: f64,
    /// What the row compares: a force or a thermocouple reading
    pub quantity: Observed,
    /// |F_x| (N; the signed F_x under the brush observation) or ΔT̄ (K): what the
    /// residual compares
    pub measured: f64,
    /// The measured F_x with its sign (None for a thermocouple row)
    pub fx_signed: Option<f64>,
    pub predicted: f64,
    pub sigma: f64,
    /// (predicted − measured)/σ
    pub residual: f64,
    pub wet_fraction: f64,
    /// "dry", or the most common regime of the wet cells ("1", "2", "3")
    pub film_regime: String,
    /// The test's wet cells by the closed form's regime at their centre: [1, 2, 3]
    pub regime_counts: [usize; 3],
}

/// What a residual row compares: a test's longitudinal force or its thermocouple
/// temperature rise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Observed {
    /// F_x, N (docs/model.md §7)
    Force,
    /// ΔT̄, K
    Temperature,
}

impl Observed {
    pub const ALL: [Observed; 2] = [Observed::Force, Observed::Temperature];
    /// The name of the measured column in tests.csv, which residuals.csv repeats
    pub fn column(self) -> &'static str {
        match self {
            Observed::Force => "fx_N",
            Observed::Temperature => "dT_C",
        }
    }
}

impl std::fmt::Display for Observed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.column())
    }
}

/// A profile: χ² with one input held at each grid value and the others refitted.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    pub param: Param,
    /// (value in SI, χ²)
    pub points: Vec<(f64, f64)>,
    /// Where χ² − χ²_min crosses 3.84 s² on either side (None: not within the grid)
    pub ci95: (Option<f64>, Option<f64>),
}

/// One tire's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct TireFit {
    pub tire: String,
    pub status: LmStatus,
    /// The solver settings the fit ran with
    pub settings: LmSettings,
    /// The free inputs (`init` is the resolved start, SI)
    pub free: ParameterSet,
    /// Inputs held fixed, with their values and where each value came from
    pub fixed: Vec<(Param, f64, Source)>,
    pub runs: Vec<RunResult>,
    pub best: usize,
    pub uncertainty: Option<Uncertainty>,
    pub residuals: Vec<ResidualRow>,
    pub profiles: Vec<Profile>,
    /// One row per input, free then fixed: what every report renders
    pub rows: Vec<ParamRow>,
    pub warnings: Vec<String>,
    /// The run-to-run scatter its replicates showed (`[fit] repeatability = "auto"`),
    /// None without replicates
    pub repeatability: Option<super::repeatability::Repeatability>,
    /// The problem this tire was fitted on, with its priors (in a joint fit, its
    /// part of the experiment's `joint` problem, which holds the priors once)
    pub problem: Option<Held<TireProblem>>,
}

impl TireFit {
    /// The fit after its starts: the best run's status, no result yet.
    pub fn new(
        tire: &str,
        free: ParameterSet,
        fixed: Vec<(Param, f64, Source)>,
        runs: Vec<RunResult>,
        best: usize,
        settings: LmSettings,
    ) -> TireFit {
        TireFit {
            tire: tire.to_string(),
            status: super::multistart::agreed_stall(&runs, best),
            settings,
            free,
            fixed,
            runs,
            best,
            uncertainty: None,
            residuals: Vec::new(),
            profiles: Vec::new(),
            rows: Vec::new(),
            warnings: Vec::new(),
            repeatability: None,
            problem: None,
        }
    }

    pub fn best_run(&self) -> &RunResult {
        &self.runs[self.best]
    }

    /// How many starts ended at the best cost (within 1e-6 relative).
    pub fn starts_at_best(&self) -> usize {
        let best = self.best_run().cost;
        self.runs
            .iter()
            .filter(|r| (r.cost - best).abs() <= 1e-6 * best.max(1e-12))
            .count()
    }
}

/// The whole experiment's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentFit {
    pub name: String,
    pub campaign: String,
    pub synthetic: bool,
    /// The campaign's truth, for synthetic campaigns
    pub truth: BTreeMap<String, BTreeMap<Param, f64>>,
    pub loss: Loss,
    pub film: FilmSolver,
    /// The model variant (docs/model.md §10) and β's number (used when the variant
    /// takes β as a number)
    pub variant: crate::model::variant::Variant,
    pub beta: f64,
    pub tires: Vec<TireFit>,
    /// The joint fit, when some inputs are shared across tires
    pub shared: Option<SharedFit>,
    /// Speed range of the fitted tests, m/s
    pub speed_range: (f64, f64),
    /// The campaign's warnings (file, line, message), as `validate` prints them
    pub campaign_warnings: Vec<String>,
    /// The joint problem of a fit with shared inputs (the tires' problems inside)
    pub joint: Option<Held<JointProblem>>,
}

fn err_model(file: &str, context: String) -> impl Fn(ModelError) -> CalibrationError + '_ {
    move |source| CalibrationError::Model {
        context: format!("{file}: {context}"),
        source,
    }
}

/// Loads every campaign of the experiment for a fit (every map checked against its
/// load, the plausibility checks applied), or reports all the problems of the first
/// that has any; a test id in two campaigns is an error naming both.
pub fn load_campaigns(exp: &Experiment) -> Result<Vec<Campaign>, CalibrationError> {
    let mut camps = Vec::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (k, path) in exp.campaigns.iter().enumerate() {
        let (camp, problems) = campaign::load_for(path, campaign::Purpose::Fit);
        let camp = camp.ok_or_else(|| CalibrationError::Campaign {
            file: path.display().to_string(),
            problems: problems.errors().map(ToString::to_string).collect(),
        })?;
        for t in &camp.tests {
            if let Some(&first) = seen.get(&t.id) {
                return Err(CalibrationError::Campaign {
                    file: path.display().to_string(),
                    problems: vec![format!(
                        "test id `{}` is also in {}: ids must be unique across an experiment's campaigns",
                        t.id,
                        exp.campaigns[first].display()
                    )],
                });
            }
            seen.insert(t.id.clone(), k);
        }
        camps.push(camp);
    }
    Ok(camps)
}

/// The tires of the campaigns, sorted, each once.
pub fn campaign_tires(camps: &[Campaign]) -> Vec<String> {
    let mut tires: Vec<String> = camps
        .iter()
        .flat_map(|c| c.tests.iter().map(|t| t.tire.clone()))
        .collect();
    tires.sort();
    tires.dedup();
    tires
}

/// Fits every tire of the experiment. `progress` hears (tire, stage).
pub fn fit_experiment(
    exp: &Experiment,
    progress: &(dyn Fn(&str, &str) + Sync),
) -> Result<ExperimentFit, CalibrationError> {
    let file = exp.file.display().to_string();
    exp.check_something_to_fit()?;
    let camps = load_campaigns(exp)?;
    let names: Vec<&str> = camps.iter().map(|c| c.meta.name.as_str()).collect();
    let mut tires = campaign_tires(&camps);
    if let Some(want) = &exp.tires {
        for t in want {
            if !tires.contains(t) {
                return Err(CalibrationError::Design {
                    file: match exp.tires_line {
                        Some(line) => format!("{file}:{line}"),
                        None => file.clone(),
                    },
                    tire: t.clone(),
                    message: format!(
                        "not in campaign {} (tires: {})",
                        names.join(" + "),
                        tires.join(", ")
                    ),
                });
            }
        }
        tires = want.clone();
    }
    let fixed_sets = exp.fixed_sets_for(&tires)?;
    let held_warnings = exp.free_after_fixed(&fixed_sets, &tires)?;
    let mut problems = Vec::new();
    for tire in &tires {
        problems.push(build_problem(
            exp,
            &camps,
            tire,
            fixed_sets.get(tire),
            &exp.film,
        )?);
    }
    // The campaigns' truth (synthetic ones), the first campaign's for a tire in two.
    let mut truth: BTreeMap<String, BTreeMap<Param, f64>> = BTreeMap::new();
    for c in &camps {
        for (t, set) in &c.meta.truth {
            truth.entry(t.clone()).or_insert_with(|| set.clone());
        }
    }
    let joint = problems
        .iter()
        .any(|b| b.problem.free.iter().any(|f| f.scope == Scope::Shared));
    let (fits, shared, joint) = if joint {
        let (fits, shared, joint) = fit_joint(exp, &tires, problems, &truth, progress)?;
        (fits, Some(shared), Some(joint))
    } else {
        let mut settings = Vec::with_capacity(problems.len());
        for b in &problems {
            settings.push(super::settings::lm_settings(exp, &b.problem.free.0)?);
        }
        let fits: Vec<TireFit> = problems
            .into_par_iter()
            .zip(settings)
            .zip(tires.par_iter())
            .map(|((built, settings), tire)| {
                let fit = fit_tire(exp, tire, built, truth.get(tire), settings, progress);
                progress(tire, "done");
                fit
            })
            .collect();
        (fits, None, None)
    };
    if super::interrupt::requested() {
        return Err(CalibrationError::Interrupted);
    }
    let mut fits = fits;
    for (tire, line, w) in held_warnings {
        if let Some(f) = fits.iter_mut().find(|f| f.tire == tire) {
            f.warnings.push(exp.located(line, &w));
        }
    }
    let speeds: Vec<f64> = camps
        .iter()
        .flat_map(|c| c.tests.iter())
        .filter(|t| tires.contains(&t.tire))
        .map(|t| t.speed)
        .collect();
    Ok(ExperimentFit {
        name: exp.name.clone(),
        campaign: names.join(" + "),
        synthetic: camps.iter().any(|c| c.meta.synthetic),
        truth,
        loss: exp.fit.loss,
        film: exp.film,
        variant: exp.variant,
        beta: exp.beta,
        tires: fits,
        shared,
        speed_range: (
            speeds.iter().copied().fold(f64::INFINITY, f64::min),
            speeds.iter().copied().fold(0.0, f64::max),
        ),
        campaign_warnings: camps
            .iter()
            .flat_map(|c| c.warnings.iter().cloned())
            .collect(),
        joint,
    })
}

/// A tire's problem and the inputs it holds fixed (with their values, for reports).
pub struct Built {
    pub problem: TireProblem,
    pub fixed: Vec<(Param, f64, Source)>,
}

/// A tire's tests with their inputs resolved, and its inputs split into free and
/// fixed: everything a problem is made of, before any model stage is computed.
pub struct Prepared {
    pub tests: Vec<PreparedTest>,
    pub free: ParameterSet,
    pub fixed: Vec<(Param, f64, Source)>,
}

/// The tire's problem ([`prepare`] and its temperature stages).
pub fn build_problem(
    exp: &Experiment,
    camps: &[Campaign],
    tire: &str,
    fixed_file: Option<&BTreeMap<Param, f64>>,
    solver: &FilmSolver,
) -> Result<Built, CalibrationError> {
    let file = exp.file.display().to_string();
    let Prepared { tests, free, fixed } = prepare(exp, camps, tire, fixed_file)?;
    let problem = TireProblem::new(tests, free, *solver)
        .map_err(|(id, e)| err_model(&file, format!("tire {tire}, test {id}"))(e))?;
    Ok(Built { problem, fixed })
}

/// The layers a fit resolves a tire's inputs through: the fixed file, the
/// experiment's `init` and `[model]`, then the compound and the defaults (with the
/// fit's start defaults of f and d).
pub fn fit_layers<'a>(
    exp: &Experiment,
    fixed_file: Option<&'a BTreeMap<Param, f64>>,
) -> Layers<'a> {
    let mut experiment: BTreeMap<Param, f64> = exp
        .parameters
        .iter()
        .filter_map(|s| Some((s.param, s.init?)))
        .collect();
    experiment.insert(Param::MuS, exp.mu_s);
    experiment.insert(Param::Beta, exp.beta);
    Layers {
        fixed: fixed_file,
        experiment,
        fit_starts: true,
        variant: exp.variant,
        ..Layers::default()
    }
}

/// The tire's tests prepared with their inputs resolved (see [`crate::resolve`]: the
/// fixed file, the experiment's `init` and `[model]`, the compound, the defaults),
/// inputs split into fixed and free.
pub fn prepare(
    exp: &Experiment,
    camps: &[Campaign],
    tire: &str,
    fixed_file: Option<&BTreeMap<Param, f64>>,
) -> Result<Prepared, CalibrationError> {
    let file = exp.file.display().to_string();
    let design = |message: String| CalibrationError::Design {
        file: file.clone(),
        tire: tire.into(),
        message,
    };
    let layers = fit_layers(exp, fixed_file);
    let tests = prepare_tire(camps, tire, &layers).map_err(|e| match e {
        PrepareError::Io(e) => CalibrationError::Io(e),
        PrepareError::Model { test, source } => err_model(&file, format!("test {test}"))(source),
        PrepareError::Missing { source, .. } => design(source.to_string()),
    })?;
    let Some(first) = tests.first().map(|t| t.inputs) else {
        return Err(design("no test".into()));
    };
    // The brush observation compares signed forces: a traction test pulling back or
    // a braking one pushing forward by more than 3σ is a sign convention, not data.
    if exp.variant.observation == crate::model::variant::Observation::Brush {
        let against = tests.iter().find(|t| against_mode(t));
        if let Some(t) = against {
            return Err(design(format!(
                "model.observation = \"brush\" compares signed forces, but test {} ({}) has fx_N = {} N, \
                 the opposite sign: the brush observation needs F_x signed as Eq. 30 (traction > 0 > braking); \
                 a campaign that records |F_x| needs observation = \"direct\"",
                t.id,
                t.mode.name(),
                t.fx
            )));
        }
    }
    let sources = crate::resolve::sources_for_tire(camps, tire, &layers).map_err(|e| match e {
        PrepareError::Io(e) => CalibrationError::Io(e),
        PrepareError::Model { test, source } => err_model(&file, format!("test {test}"))(source),
        PrepareError::Missing { source, .. } => design(source.to_string()),
    })?;
    let source_of = |p: Param| sources.get(&p).copied().unwrap_or(Source::Default);
    let mut free = Vec::new();
    let mut fixed = Vec::new();
    for spec in &exp.parameters {
        let p = spec.param;
        let value = p.get(&first);
        let held = exp.held_by_fixed(fixed_file, p);
        if spec.vary && !held {
            if value < spec.min || value > spec.max {
                return Err(design(format!(
                    "the start of {} ({value}) is outside its bounds [{}, {}]",
                    p.name(),
                    spec.min,
                    spec.max
                )));
            }
            free.push(Parameter {
                init: Some(value),
                ..*spec
            });
        } else {
            fixed.push((p, value, source_of(p)));
        }
    }
    for (p, v) in fixed_file.into_iter().flatten() {
        if !exp.parameters.iter().any(|s| s.param == *p) {
            fixed.push((*p, *v, Source::Fixed));
        }
    }
    // The brush observation's inputs enter every prediction: reported with their
    // value and layer (a default stated as such) when not named above.
    if exp.variant.observation == crate::model::variant::Observation::Brush {
        for p in [Param::KT, Param::FRr] {
            if !free.iter().any(|f: &Parameter| f.param == p) && !fixed.iter().any(|f| f.0 == p) {
                fixed.push((p, p.get(&first), source_of(p)));
            }
        }
    }
    // A prior is a residual row of the fit: with its rows a tire of few tests is
    // well posed (docs/model.md §8, priors).
    let n_data = tests.len() + tests.iter().filter(|t| t.dt_meas.is_some()).count();
    let n_prior = free.iter().filter(|p| p.prior.is_some()).count();
    if n_data + n_prior < free.len() {
        return Err(design(format!(
            "{n_data} data{} for {} free inputs: a fit needs at least as many rows (data, and a prior per input that has one)",
            if n_prior > 0 {
                format!(" and {n_prior} prior rows")
            } else {
                String::new()
            },
            free.len()
        )));
    }
    Ok(Prepared {
        tests,
        free: ParameterSet(free),
        fixed,
    })
}

fn fit_tire(
    exp: &Experiment,
    tire: &str,
    built: Built,
    truth: Option<&BTreeMap<Param, f64>>,
    settings: LmSettings,
    progress: &(dyn Fn(&str, &str) + Sync),
) -> TireFit {
    let mut fit = fit_tire_values(exp, tire, built, settings, progress);
    fit.rows = param_rows(&fit, truth);
    fit
}

fn fit_tire_values(
    exp: &Experiment,
    tire: &str,
    built: Built,
    settings: LmSettings,
    progress: &(dyn Fn(&str, &str) + Sync),
) -> TireFit {
    let Built { problem, fixed } = built;
    let free = problem.free.clone();
    let (lower, upper) = free.bounds();
    progress(tire, &format!("{} starts", exp.fit.multistart));
    let (mut runs, mut best) = starts(exp, &problem, &free, &settings);
    // Replicates: their scatter around the model, beyond the tests' σ, is combined into
    // every σ and the tire fitted again (calibrate::repeatability).
    let (problem, repeatability) = match exp.fit.repeatability {
        Repeatability::Off => (problem, None),
        Repeatability::Auto => match scatter(&problem, &runs[best].z) {
            Some((rep, predicted)) if rep.applied => {
                let mut again = problem.clone();
                super::repeatability::combine(&mut again.tests, &predicted, rep.between_rel);
                progress(tire, "again with the replicates' scatter");
                (runs, best) = starts(exp, &again, &free, &settings);
                (again, Some(rep))
            }
            other => (problem, other.map(|(rep, _)| rep)),
        },
    };
    let problem = Held::new(problem);
    let mut fit = TireFit::new(tire, free, fixed, runs, best, settings.clone());
    if let Some(w) = repeatability.as_ref().and_then(|r| r.outlier_warning()) {
        fit.warnings.push(w);
    }
    fit.repeatability = repeatability;
    fit.problem = Some(problem.clone());
    if !fit.best_run().cost.is_finite() {
        fit.status = LmStatus::Failed(
            fit.best_run()
                .status
                .reason()
                .unwrap_or("no start gave finite residuals")
                .to_string(),
        );
        return fit;
    }
    let z = fit.best_run().z.clone();
    let mut r = vec![0.0; problem.n_residuals()];
    let mut j = DMatrix::zeros(problem.n_residuals(), problem.n_params());
    let evaluated = problem
        .residuals_and_jacobian(&z, &mut r, &mut j)
        .and_then(|()| problem.outcomes(&z).map_err(|(_, e)| e));
    let outcomes = match evaluated {
        Ok(o) => o,
        Err(e) => {
            fit.status = LmStatus::Failed(format!("at the optimum: {e}"));
            return fit;
        }
    };
    let unc = analyse_with_priors(
        &fit.free.0,
        &z,
        &r,
        &j,
        exp.fit.scale_covar,
        problem.n_data(),
    );
    tire_outcome(exp, &problem, &mut fit, &outcomes, &r);
    if exp.fit.profiles {
        progress(tire, "profiles");
        fit.profiles = profiles(
            &*problem,
            &problem.free,
            &z,
            &unc,
            &lower,
            &upper,
            &settings,
        );
    }
    starts_warning(&mut fit, exp.fit.multistart, exp.fit.multistart_max);
    fit.uncertainty = Some(unc);
    fit
}

/// The replicates' scatter at z and each test's predicted force (N), where the
/// tire has replicates and the model evaluates.
fn scatter(
    problem: &TireProblem,
    z: &[f64],
) -> Option<(super::repeatability::Repeatability, Vec<f64>)> {
    let outcomes = problem.outcomes(z).ok()?;
    let (predicted, measured): (Vec<f64>, Vec<f64>) = problem
        .tests
        .iter()
        .zip(&outcomes)
        .map(|(t, o)| problem.force_pair(t, o, z))
        .unzip();
    let rep = super::repeatability::estimate(&problem.tests, &predicted, &measured)?;
    Some((rep, predicted))
}

/// The experiment's multistart on `problem` from the start and within the bounds of
/// `free`.
pub(crate) fn starts<R: Residuals>(
    exp: &Experiment,
    problem: &R,
    free: &ParameterSet,
    settings: &LmSettings,
) -> (Vec<RunResult>, usize) {
    starts_with(exp, problem, free, &[], settings)
}

/// [`starts`] with `warm` starts besides the experiment's
/// ([`crate::calibrate::multistart::multistart`]).
pub(crate) fn starts_with<R: Residuals>(
    exp: &Experiment,
    problem: &R,
    free: &ParameterSet,
    warm: &[Vec<f64>],
    settings: &LmSettings,
) -> (Vec<RunResult>, usize) {
    let (lower, upper) = free.bounds();
    super::multistart::multistart(
        problem,
        &free.start(),
        warm,
        &lower,
        &upper,
        StartPlan {
            n: exp.fit.multistart,
            seed: exp.fit.seed,
            max_n: exp.fit.multistart_max,
        },
        exp.fit.loss,
        settings,
    )
}

/// A tire's residual rows and its warning on the closed-form film's range, at the
/// optimum's outcomes and residuals.
fn tire_outcome(
    exp: &Experiment,
    problem: &TireProblem,
    fit: &mut TireFit,
    outcomes: &[crate::model::pipeline::Outcome],
    r: &[f64],
) {
    let z = fit.best_run().z.clone();
    fit.residuals = residual_rows(problem, &z, outcomes, r);
    if let Some(w) = sign_warning(exp, &problem.tests) {
        fit.warnings.push(w);
    }
    if let Some(w) = rolling_sign_warning(exp, &problem.tests) {
        fit.warnings.push(w);
    }
    // docs/model.md §5: the closed form is trusted up to I_m = 0.1; say where tests go past.
    if exp.film == FilmSolver::Approx {
        let limit = crate::model::film::APPROX_I_M_LIMIT;
        let over: Vec<&str> = problem
            .tests
            .iter()
            .zip(outcomes)
            .filter(|(_, o)| o.max_i_m.is_some_and(|m| m > limit))
            .map(|(t, _)| t.id.as_str())
            .collect();
        if !over.is_empty() {
            let worst = outcomes
                .iter()
                .filter_map(|o| o.max_i_m)
                .fold(0.0, f64::max);
            fit.warnings.push(format!(
                "{} of {} tests have wet cells beyond I_m = {limit} (largest {worst:.3}), where the closed-form film departs from Eq. 10: film = \"ode\" is the reference",
                over.len(),
                problem.tests.len()
            ));
        }
    }
}

/// Whether a test's F_x has the sign opposite its mode by more than 3σ (a traction
/// test pulling back, a braking one pushing forward: Eq. 30 signs traction > 0 >
/// braking).
fn against_mode(t: &PreparedTest) -> bool {
    match t.mode {
        Mode::Traction => t.fx < -3.0 * t.fx_sigma,
        Mode::Braking => t.fx > 3.0 * t.fx_sigma,
        Mode::FreeRolling => false,
    }
}

/// Under the direct observation a campaign's F_x sign does not enter the fit (it
/// compares |F_x|) and the pictures draw |F_x|/F_z, so a campaign that records
/// braking forces positive fits as well as one signed by Eq. 30 — and would be
/// refused by the brush observation. Say so where the forces are fitted and plotted.
fn sign_warning(exp: &Experiment, tests: &[PreparedTest]) -> Option<String> {
    if exp.variant.observation != crate::model::variant::Observation::Direct {
        return None;
    }
    let against: Vec<&PreparedTest> = tests.iter().filter(|t| against_mode(t)).collect();
    let first = against.first()?;
    let of_mode = tests.iter().filter(|t| t.mode == first.mode).count();
    Some(format!(
        "{} of {} {} tests record F_x with the sign opposite their mode (first: test {}, fx_N = {} N): the campaign does not sign F_x as traction > 0 > braking. The direct \
         observation compares |F_x|, so this fit and its pictures (|F_x|/F_z) do not see the sign; \
         the brush observation would refuse these tests: flip the sign of fx_N (at import: the F_x channel's sign)",
        against.len(),
        of_mode,
        first.mode.name(),
        first.id,
        crate::format::sig(first.fx)
    ))
}

/// Under the brush observation a free-rolling test's F_x is the rolling resistance,
/// which opposes the rolling: −f_rr F_z, negative by Eq. 30. A rig that reports it
/// as a positive magnitude (many do) passes every other check and reads to the fit
/// as misfit; free-rolling tests above +3σ are said, counted, where the fit and
/// `validate` report.
pub fn rolling_sign_warning(exp: &Experiment, tests: &[PreparedTest]) -> Option<String> {
    if exp.variant.observation != crate::model::variant::Observation::Brush {
        return None;
    }
    let rolling: Vec<&PreparedTest> = tests
        .iter()
        .filter(|t| t.mode == Mode::FreeRolling)
        .collect();
    let positive: Vec<&&PreparedTest> =
        rolling.iter().filter(|t| t.fx > 3.0 * t.fx_sigma).collect();
    let first = positive.first()?;
    Some(format!(
        "{} of {} free-rolling tests record F_x > 0 beyond 3σ (first: test {}, fx_N = {} N): \
         rolling resistance opposes the rolling, so the brush observation predicts −f_rr F_z < 0 \
         (Eq. 30: traction > 0 > braking) and reads these as misfit; a rig that reports rolling \
         resistance as a positive magnitude needs fx_N negated for its free-rolling rows",
        positive.len(),
        rolling.len(),
        first.id,
        crate::format::sig(first.fx)
    ))
}

fn starts_warning(fit: &mut TireFit, first: usize, most: usize) {
    let converged = fit.starts_at_best();
    let n = fit.runs.len();
    if n > first {
        fit.warnings.push(format!(
            "{first} starts did not settle the optimum (the best {}), so {} more were run \
             (fit.multistart_max = {most})",
            if fit.runs.iter().take(first).any(|r| r.status.is_success()) {
                "was the only start at its cost"
            } else {
                "did not converge"
            },
            n - first
        ));
    }
    if converged < n {
        fit.warnings.push(format!(
            "{converged} of {n} starts reached the best cost (within 1e-6); the others stopped elsewhere{}",
            if !fit.status.is_success() {
                format!(
                    ": the best stopped {}; raise fit.multistart_max, hold inputs the data do not \
                     determine (`vary = false` or a `fixed` file) or give them priors",
                    fit.status.name()
                )
            } else {
                String::new()
            }
        ));
    }
}

/// The joint fit of the shared inputs, over every tire's tests.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedFit {
    pub status: LmStatus,
    /// The joint vector's inputs: the shared ones first, then each tire's own
    pub free: ParameterSet,
    /// The joint vector's entries: a shared input, or one tire's own
    pub entries: Vec<JointEntry>,
    /// Their names: `f` for a shared input, `B.d` for tire B's own
    pub names: Vec<String>,
    pub runs: Vec<RunResult>,
    pub best: usize,
    /// Over the joint vector and all tires' rows
    pub uncertainty: Option<Uncertainty>,
    /// One row per shared input
    pub rows: Vec<ParamRow>,
}

/// Fits the tires together: one LM over the joint vector, then each tire's view of
/// it (its inputs, rows, residuals; a shared input's value and stderr are the
/// joint fit's, the same in every tire).
fn fit_joint(
    exp: &Experiment,
    tires: &[String],
    builts: Vec<Built>,
    truth: &BTreeMap<String, BTreeMap<Param, f64>>,
    progress: &(dyn Fn(&str, &str) + Sync),
) -> Result<(Vec<TireFit>, SharedFit, Held<JointProblem>), CalibrationError> {
    let fixed: Vec<Vec<(Param, f64, Source)>> = builts.iter().map(|b| b.fixed.clone()).collect();
    // Each tire's own problem (with its priors) for what builds on the fit, and the
    // joint problem the fit runs on.
    let own: Vec<Held<TireProblem>> = builts
        .iter()
        .map(|b| Held::new(b.problem.clone()))
        .collect();
    let joint = Held::new(JointProblem::new(
        builts.into_iter().map(|b| b.problem).collect(),
    ));
    let settings = super::settings::lm_settings(exp, &joint.free.0)?;
    let entries = joint.entries(tires);
    // JointProblem::new puts the shared inputs first
    let n_shared = entries.iter().take_while(|e| e.tire.is_none()).count();
    let names: Vec<String> = entries.iter().map(ToString::to_string).collect();
    progress(
        &tires.join("+"),
        &format!("{} starts (joint: shared inputs)", exp.fit.multistart),
    );
    let (runs, best) = starts(exp, &*joint, &joint.free, &settings);
    let mut status = super::multistart::agreed_stall(&runs, best);
    let z = runs[best].z.clone();
    let mut r = vec![0.0; joint.n_residuals()];
    let mut j = DMatrix::zeros(joint.n_residuals(), joint.n_params());
    let evaluated = if runs[best].cost.is_finite() {
        joint
            .residuals_and_jacobian(&z, &mut r, &mut j)
            .map_err(|e| format!("at the optimum: {e}"))
    } else {
        Err(status
            .reason()
            .unwrap_or("no start gave finite residuals")
            .to_string())
    };
    if let Err(e) = &evaluated {
        status = LmStatus::Failed(e.clone());
    }
    let unc = evaluated.is_ok().then(|| {
        analyse_with_priors(
            &joint.free.0,
            &z,
            &r,
            &j,
            exp.fit.scale_covar,
            joint.n_data(),
        )
    });
    // Profiles over the joint vector: each entry pinned, the whole joint problem
    // refitted (a shared input's profile moves every tire).
    let joint_profiles = match &unc {
        Some(u) if exp.fit.profiles => {
            progress(&tires.join("+"), "profiles (joint)");
            let (lower, upper) = joint.free.bounds();
            profiles(&*joint, &joint.free, &z, u, &lower, &upper, &settings)
        }
        _ => Vec::new(),
    };
    let mut fits = Vec::new();
    for (k, problem) in joint.tires.iter().enumerate() {
        let cols = &joint.columns[k];
        let local_runs: Vec<RunResult> = runs
            .iter()
            .map(|run| RunResult {
                start: joint.local(k, &run.start),
                z: joint.local(k, &run.z),
                ..run.clone()
            })
            .collect();
        let mut fit = TireFit::new(
            &tires[k],
            joint.tire_free(k),
            fixed[k].clone(),
            local_runs,
            best,
            settings.clone(),
        );
        fit.problem = Some(own[k].clone());
        fit.status = status.clone();
        if let Some(u) = &unc {
            let zl = joint.local(k, &z);
            let rows = joint.rows_of(k);
            match problem.outcomes(&zl) {
                Ok(o) => tire_outcome(exp, problem, &mut fit, &o, &r[rows.clone()]),
                Err((id, e)) => fit.status = LmStatus::Failed(format!("test {id}: {e}")),
            }
            let prior: Vec<f64> = cols
                .iter()
                .filter_map(|&g| joint.prior_row(g).map(|i| r[i]))
                .collect();
            fit.uncertainty = Some(u.restricted(cols, &r[rows], &prior));
            fit.profiles = cols
                .iter()
                .filter_map(|&g| joint_profiles.get(g).cloned())
                .collect();
        }
        starts_warning(&mut fit, exp.fit.multistart, exp.fit.multistart_max);
        fit.rows = param_rows(&fit, truth.get(&tires[k]));
        fits.push(fit);
    }
    // A shared input's row: as in every tire; its truth where all tires agree.
    let rows = (0..n_shared)
        .filter_map(|g| {
            let (k, lc) = joint
                .columns
                .iter()
                .enumerate()
                .find_map(|(k, c)| c.iter().position(|&x| x == g).map(|lc| (k, lc)))?;
            let mut row = fits[k].rows[lc].clone();
            let p = row.param;
            let truths: Vec<Option<f64>> = tires
                .iter()
                .map(|t| truth.get(t).and_then(|s| s.get(&p).copied()))
                .collect();
            row.truth = truths[0].filter(|t0| truths.iter().all(|t| *t == Some(*t0)));
            Some(row)
        })
        .collect();
    let shared = SharedFit {
        status,
        free: joint.free.clone(),
        entries,
        names,
        runs,
        best,
        uncertainty: unc,
        rows,
    };
    Ok((fits, shared, joint))
}

fn residual_rows(
    problem: &TireProblem,
    z: &[f64],
    outcomes: &[crate::model::pipeline::Outcome],
    r: &[f64],
) -> Vec<ResidualRow> {
    let mut rows = Vec::new();
    let mut k = problem.tests.len();
    for (i, (t, o)) in problem.tests.iter().zip(outcomes).enumerate() {
        let regime = if o.n_wet == 0 {
            "dry".to_string()
        } else {
            let (idx, _) = o
                .regime_counts
                .iter()
                .enumerate()
                .max_by_key(|(_, c)| **c)
                .expect("three regimes");
            ([Regime::Floor, Regime::Linear, Regime::QuasiStatic][idx] as u8).to_string()
        };
        let (predicted, measured) = problem.force_pair(t, o, z);
        let base = ResidualRow {
            test_id: t.id.clone(),
            mode: t.mode,
            speed: t.op.speed,
            slip: t.op.slip,
            ice_temp_c: t.ice_temp_c,
            load: t.load,
            quantity: Observed::Force,
            measured,
            fx_signed: Some(t.fx),
            predicted,
            sigma: t.fx_sigma,
            residual: r[i],
            wet_fraction: o.wet_fraction,
            film_regime: regime,
            regime_counts: o.regime_counts,
        };
        rows.push(base.clone());
        if let Some((dt, s)) = t.dt_meas {
            rows.push(ResidualRow {
                quantity: Observed::Temperature,
                measured: dt,
                fx_signed: None,
                predicted: o.dt_mean,
                sigma: s,
                residual: r[k],
                ..base
            });
            k += 1;
        }
    }
    rows
}

/// The problem with input `k` held at `value` (internal), the rest free.
struct Pinned<'a, R: Residuals> {
    inner: &'a R,
    k: usize,
    value: f64,
}

impl<R: Residuals> Pinned<'_, R> {
    fn full(&self, z: &[f64]) -> Vec<f64> {
        let mut v = z.to_vec();
        v.insert(self.k, self.value);
        v
    }
}

impl<R: Residuals> Residuals for Pinned<'_, R> {
    fn n_params(&self) -> usize {
        self.inner.n_params() - 1
    }
    fn n_residuals(&self) -> usize {
        self.inner.n_residuals()
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        self.inner.residuals(&self.full(z), out)
    }
    /// The inner problem's Jacobian (exact columns where it has them) without the
    /// pinned column.
    fn residuals_and_jacobian(
        &self,
        z: &[f64],
        r: &mut [f64],
        jac: &mut DMatrix<f64>,
    ) -> Result<(), ModelError> {
        self.reduced(z, jac, |x, m| self.inner.residuals_and_jacobian(x, r, m))
    }
    fn jacobian(&self, z: &[f64], r: &[f64], jac: &mut DMatrix<f64>) -> Result<(), ModelError> {
        self.reduced(z, jac, |x, m| self.inner.jacobian(x, r, m))
    }
}

impl<R: Residuals> Pinned<'_, R> {
    /// `eval` of the inner problem's Jacobian at the full vector, into `jac` without
    /// the pinned column.
    fn reduced(
        &self,
        z: &[f64],
        jac: &mut DMatrix<f64>,
        eval: impl FnOnce(&[f64], &mut DMatrix<f64>) -> Result<(), ModelError>,
    ) -> Result<(), ModelError> {
        let mut full = DMatrix::zeros(self.inner.n_residuals(), self.inner.n_params());
        eval(&self.full(z), &mut full)?;
        *jac = full.remove_column(self.k);
        Ok(())
    }
}

/// The profile of every entry of `free` (the problem's free inputs, in its order).
fn profiles<R: Residuals>(
    problem: &R,
    free: &ParameterSet,
    z: &[f64],
    unc: &Uncertainty,
    lower: &[f64],
    upper: &[f64],
    settings: &LmSettings,
) -> Vec<Profile> {
    let chi2_min = unc.objective_chi2();
    let threshold = 3.841458820694124 * unc.covariance_scale();
    (0..free.len())
        .map(|k| {
            let f = free[k];
            let sz = unc.params[k].stderr.map(|s| match f.transform {
                crate::model::inputs::Transform::Log => s / unc.params[k].value,
                crate::model::inputs::Transform::Linear => s,
            });
            let (lo, hi) = match sz {
                Some(s) if s > 0.0 => (
                    (z[k] - 4.0 * s).max(lower[k]),
                    (z[k] + 4.0 * s).min(upper[k]),
                ),
                _ => (
                    if lower[k].is_finite() {
                        lower[k]
                    } else {
                        z[k] - std::f64::consts::LN_10
                    },
                    if upper[k].is_finite() {
                        upper[k]
                    } else {
                        z[k] + std::f64::consts::LN_10
                    },
                ),
            };
            let n = 13;
            let grid: Vec<f64> = (0..n)
                .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
                .collect();
            let rest_lo: Vec<f64> = (0..lower.len())
                .filter(|&m| m != k)
                .map(|m| lower[m])
                .collect();
            let rest_hi: Vec<f64> = (0..upper.len())
                .filter(|&m| m != k)
                .map(|m| upper[m])
                .collect();
            let rest_z: Vec<f64> = (0..z.len()).filter(|&m| m != k).map(|m| z[m]).collect();
            let rest_settings = LmSettings {
                x_scale: match &settings.x_scale {
                    XScale::Fixed(s) => {
                        XScale::Fixed((0..s.len()).filter(|&m| m != k).map(|m| s[m]).collect())
                    }
                    XScale::Jacobian => XScale::Jacobian,
                },
                ..settings.clone()
            };
            let points: Vec<(f64, f64)> = grid
                .par_iter()
                .map(|&v| {
                    let pinned = Pinned {
                        inner: problem,
                        k,
                        value: v,
                    };
                    let chi2 = if rest_z.is_empty() {
                        let mut r = vec![0.0; problem.n_residuals()];
                        match pinned.residuals(&[], &mut r) {
                            Ok(()) => r.iter().map(|x| x * x).sum(),
                            Err(_) => f64::NAN,
                        }
                    } else {
                        2.0 * run_lm(
                            &pinned,
                            &rest_z,
                            &rest_lo,
                            &rest_hi,
                            Loss::Linear,
                            &rest_settings,
                        )
                        .cost
                    };
                    (f.transform.to_param(v), chi2)
                })
                .collect();
            let cross = |range: &mut dyn Iterator<Item = usize>| -> Option<f64> {
                let mut prev: Option<(f64, f64)> = None;
                for i in range {
                    let (v, c) = points[i];
                    let d = c - chi2_min;
                    if let Some((pv, pd)) = prev {
                        if pd <= threshold && d > threshold {
                            return Some(pv + (v - pv) * (threshold - pd) / (d - pd));
                        }
                    }
                    prev = Some((v, d));
                }
                None
            };
            let centre = points
                .iter()
                .enumerate()
                .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
                .map_or(0, |(i, _)| i);
            let upper_ci = cross(&mut (centre..n));
            let lower_ci = cross(&mut (0..=centre).rev());
            Profile {
                param: f.param,
                points,
                ci95: (lower_ci, upper_ci),
            }
        })
        .collect()
}

/// The rows of a tire's fit: free inputs in the fit's order, then the fixed ones.
pub fn param_rows(tf: &TireFit, truth: Option<&BTreeMap<Param, f64>>) -> Vec<ParamRow> {
    let names: Vec<&str> = tf.free.iter().map(|f| f.param.name()).collect();
    let best = tf.best_run();
    let mut rows = Vec::new();
    for (k, fp) in tf.free.iter().enumerate() {
        let u = tf.uncertainty.as_ref().map(|u| &u.params[k]);
        let z = best.z.get(k).copied().unwrap_or(f64::NAN);
        let at_bound = u.filter(|u| u.at_bound).map(|_| {
            if (z - fp.lower()).abs() <= (fp.upper() - z).abs() {
                BoundSide::Lower
            } else {
                BoundSide::Upper
            }
        });
        rows.push(ParamRow {
            param: fp.param,
            vary: true,
            value: u.map_or(fp.value_at(z), |u| u.value),
            stderr: u.and_then(|u| u.stderr),
            ci95: u.and_then(|u| u.ci95),
            profile_ci95: tf
                .profiles
                .iter()
                .find(|p| p.param == fp.param)
                .map(|p| p.ci95),
            identifiability: match u {
                None => Identifiability::Unknown,
                Some(u) => match &u.not_identifiable {
                    None => Identifiability::Identifiable,
                    Some(n) if u.prior_determined => {
                        Identifiability::PriorDetermined(reason_text(n, &names))
                    }
                    Some(n) => Identifiability::NotIdentifiable(reason_text(n, &names)),
                },
            },
            at_bound,
            start: fp.init,
            min: Some(fp.min),
            max: Some(fp.max),
            transform: fp.transform,
            truth: truth.and_then(|t| t.get(&fp.param).copied()),
            prior: fp.prior,
            shared: fp.scope == Scope::Shared,
            source: None,
        });
    }
    for &(p, v, source) in &tf.fixed {
        rows.push(ParamRow {
            param: p,
            vary: false,
            value: v,
            stderr: None,
            ci95: None,
            profile_ci95: None,
            identifiability: Identifiability::Fixed,
            at_bound: None,
            start: None,
            min: None,
            max: None,
            transform: p.transform(),
            truth: truth.and_then(|t| t.get(&p).copied()),
            prior: None,
            shared: false,
            source: Some(source),
        });
    }
    rows
}
