//! An experiment file: which campaign, which tires, which inputs are free, and how
//! to fit them (docs/formats.md "An experiment").
//!
//! ```toml
//! name = "outdoor"
//! campaign = "../datasets/campaigns/outdoor"   # or a list: tests pooled per tire
//! tires = ["B", "C", "G"]            # optional: default all in the campaign(s)
//! out = "../reports/outdoor"         # optional; this is the default
//! fixed = "params.toml"              # optional: inputs to hold, per tire
//! [model]
//! film = "approx"
//! thermal = "point-source"          # Eq. 1 as the paper computed it (§3b), or "plane-source" (§3)
//! mu_s = 0.1
//! beta = 1.0                         # or "effusivity": β = e_r/(e_r + e_ice)
//! observation = "direct"             # or "brush" (docs/model.md §10)
//! weighting = "area"                 # Eq. 27, or "load"
//! ode_max_steps = 200000            # film ODE step budget per wet cell (film = "ode")
//! [parameters.d]                     # any model input; f, d, gradz, l are free by default
//! init = 1e-3
//! min = 1e-5
//! max = 5e-2
//! vary = true
//! prior = { mean = 0.35, sd = 0.02 }   # optional; or { mean = …, log_sd = … } (lognormal)
//! shared = false                     # true: one value for all tires (a joint fit)
//! [fit]
//! per_tire = true                   # false: every fitted input shared
//! multistart = 8
//! seed = 1
//! loss = "linear"                    # or "soft_l1", "huber"
//! max_iterations = 200              # trial steps per start
//! ftol = 1e-8                        # solver tolerances (calibrate::lm, SciPy's defaults)
//! xtol = 1e-8
//! gtol = 1e-8
//! step_bound = 100.0                 # initial damping: first trust radius = step_bound·‖Dx₀‖
//! x_scale = "jac"                    # or a number, or { f = 1.0, d = 0.5 } in fitted coordinates
//! scale_covar = true                 # covariance scaled by the reduced χ² (lmfit's default)
//! profiles = true                    # profile-likelihood intervals in the report
//! [plan]                             # optional: the next tests (`atiim plan`)
//! candidates = "../datasets/candidates/rig-table3.toml"
//! n = 10                             # tests over all tires
//! [posterior]                        # optional: `atiim posterior` (posterior::settings)
//! walkers = 40                       # steps, burn_in, thin, seed, until_ess, max_steps, out
//! ```
//!
//! Unknown keys are errors naming the key and line. Paths are relative to the file.

use super::{checks, line_of, parse_toml, read_text, IoError};
use crate::model::friction::FilmSolver;
use crate::model::inputs::Param;
use crate::model::variant::{HeatPartition, Observation, ThermalReading, Variant, Weighting};
pub use crate::parameters::{Loss, Parameter, Prior, Scope};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentToml {
    name: String,
    campaign: CampaignToml,
    tires: Option<Vec<String>>,
    out: Option<String>,
    fixed: Option<String>,
    fixed_allow_unidentified: Option<bool>,
    model: Option<ModelToml>,
    #[serde(default)]
    parameters: BTreeMap<String, Spanned<ParamToml>>,
    fit: Option<FitToml>,
    sensitivity: Option<SensitivityToml>,
    plan: Option<PlanToml>,
    posterior: Option<PosteriorToml>,
}

/// `[plan]`: the test plan `atiim plan` and `atiim report` make (docs/formats.md).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanToml {
    candidates: String,
    n: Option<Spanned<i64>>,
    target: Option<Spanned<String>>,
    truth_from: Option<String>,
    seed: Option<u64>,
    out: Option<String>,
}

/// The `[plan]` table, paths resolved, with defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSpec {
    pub candidates: PathBuf,
    /// Tests to choose over all tires [10]
    pub n: usize,
    /// Minimise this input's variance instead of D-optimality
    pub target: Option<Param>,
    pub truth_from: Option<PathBuf>,
    /// Seed of the plan's synth design [1]
    pub seed: u64,
    /// Report folder [../reports/STEM-plan]
    pub out: PathBuf,
}

/// The default report folder `../reports/STEM-SUFFIX` of an experiment file.
pub fn default_out(file: &Path, suffix: &str) -> PathBuf {
    let base = file.parent().unwrap_or(Path::new("."));
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    tidy(&base.join(format!("../reports/{stem}-{suffix}")))
}

/// `beta = 0.5` or `beta = "effusivity"`.
#[derive(Debug, serde::Deserialize)]
#[serde(untagged)]
pub(crate) enum BetaToml {
    Number(f64),
    Name(String),
}

/// `campaign = "path"` or `campaign = ["path", …]`.
#[derive(serde::Deserialize)]
#[serde(untagged)]
enum CampaignToml {
    One(String),
    Many(Vec<String>),
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SensitivityToml {
    tires: Option<Vec<String>>,
    tests: Option<Vec<String>>,
    outputs: Option<Vec<Spanned<String>>>,
    samples: Option<Spanned<usize>>,
    replicates: Option<Spanned<usize>>,
    interval: Option<Spanned<String>>,
    seed: Option<u64>,
    bootstrap: Option<Spanned<usize>>,
    morris_trajectories: Option<usize>,
    morris_levels: Option<usize>,
    curve_points: Option<usize>,
    out: Option<String>,
    inputs: BTreeMap<String, Spanned<RangeToml>>,
}

/// `[posterior]`: the sampler's keys (checked, with their defaults, by
/// `posterior::settings`).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PosteriorToml {
    walkers: Option<Spanned<i64>>,
    steps: Option<Spanned<i64>>,
    burn_in: Option<Spanned<i64>>,
    thin: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
    until_ess: Option<Spanned<i64>>,
    max_steps: Option<Spanned<i64>>,
    out: Option<String>,
}

/// The `[posterior]` keys as written, each with its line (None: the default), and
/// the report folder (`out`, default `../reports/STEM-posterior`).
#[derive(Debug, Clone, PartialEq)]
pub struct PosteriorKeys {
    pub walkers: Option<(i64, usize)>,
    pub steps: Option<(i64, usize)>,
    pub burn_in: Option<(i64, usize)>,
    pub thin: Option<(i64, usize)>,
    pub seed: Option<(i64, usize)>,
    pub until_ess: Option<(i64, usize)>,
    pub max_steps: Option<(i64, usize)>,
    pub out: PathBuf,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeToml {
    min: Option<f64>,
    max: Option<f64>,
    rel: Option<[f64; 2]>,
    log: Option<bool>,
}

/// A model output the sensitivity analysis studies (means over the chosen tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Output {
    MuTotal,
    /// Mean over the tests with wet contact; 0 where no test has any
    MuVisc,
    /// Mean over the tests with dry cells
    MuDry,
    WetFraction,
    /// Mean over the tests of |F_x|/F_z as the observation predicts it (μ_total
    /// under the direct observation; the brush model's force, where k_t and f_rr
    /// enter, under the brush one)
    Force,
}

impl Output {
    pub const ALL: [Output; 5] = [
        Output::MuTotal,
        Output::MuVisc,
        Output::MuDry,
        Output::WetFraction,
        Output::Force,
    ];
    /// The outputs of a study that names none.
    pub const DEFAULT: [Output; 4] = [
        Output::MuTotal,
        Output::MuVisc,
        Output::MuDry,
        Output::WetFraction,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Output::MuTotal => "mu_total",
            Output::MuVisc => "mu_visc",
            Output::MuDry => "mu_dry",
            Output::WetFraction => "wet_fraction",
            Output::Force => "fx_over_fz",
        }
    }
}

/// The range an input is sampled over: absolute, or relative to each tire's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    Absolute(f64, f64),
    Relative(f64, f64),
}

/// One input of a sensitivity study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensitivityInput {
    pub param: Param,
    pub range: Range,
    /// Sample uniformly in ln θ
    pub log: bool,
}

/// How the Sobol indices' 95 % intervals are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SobolInterval {
    /// R independent Owen scrambles; Student-t interval across their estimates
    Replicates,
    /// Percentile bootstrap over the rows of one scrambled design
    Bootstrap,
}

impl SobolInterval {
    pub fn name(self) -> &'static str {
        match self {
            SobolInterval::Replicates => "replicates",
            SobolInterval::Bootstrap => "bootstrap",
        }
    }
}

/// The `[sensitivity]` table, with defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivitySpec {
    pub tires: Option<Vec<String>>,
    pub tests: Option<Vec<String>>,
    pub outputs: Vec<Output>,
    pub inputs: Vec<SensitivityInput>,
    /// Base samples N of each Saltelli design (N (k + 2) runs) [256]
    pub samples: usize,
    /// Independent scrambled designs R: 8 with `interval = "replicates"` (the
    /// default), 1 with `"bootstrap"`
    pub replicates: usize,
    /// How the 95 % intervals are computed [replicates]
    pub interval: SobolInterval,
    pub seed: u64,
    /// Bootstrap resamples for `interval = "bootstrap"` [200]
    pub bootstrap: usize,
    /// Morris trajectories [20] on `morris_levels` levels [4]
    pub morris_trajectories: usize,
    pub morris_levels: usize,
    /// Points per one-at-a-time curve [21]
    pub curve_points: usize,
    pub out: PathBuf,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelToml {
    film: Option<Spanned<String>>,
    /// The reading of Eq. 1: "point-source" (§3b, default) or "plane-source" (§3)
    thermal: Option<Spanned<String>>,
    mu_s: Option<f64>,
    beta: Option<Spanned<BetaToml>>,
    observation: Option<Spanned<String>>,
    weighting: Option<Spanned<String>>,
    /// Step budget of the film ODE per wet cell (film = "ode")
    ode_max_steps: Option<usize>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamToml {
    init: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
    vary: Option<bool>,
    shared: Option<bool>,
    prior: Option<PriorToml>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PriorToml {
    mean: f64,
    sd: Option<f64>,
    log_sd: Option<f64>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FitToml {
    per_tire: Option<bool>,
    multistart: Option<usize>,
    seed: Option<u64>,
    loss: Option<Spanned<String>>,
    max_iterations: Option<Spanned<i64>>,
    ftol: Option<Spanned<f64>>,
    xtol: Option<Spanned<f64>>,
    gtol: Option<Spanned<f64>>,
    step_bound: Option<Spanned<f64>>,
    x_scale: Option<Spanned<XScaleToml>>,
    scale_covar: Option<bool>,
    profiles: Option<bool>,
}

#[derive(serde::Deserialize)]
#[serde(untagged)]
enum XScaleToml {
    Name(String),
    All(f64),
    Per(BTreeMap<String, f64>),
}

/// `x_scale` as written: the Jacobian's column norms, one size for every fitted
/// coordinate, or one per named input (the others: the Jacobian's).
#[derive(Debug, Clone, PartialEq)]
pub enum XScaleKey {
    Jac,
    All(f64),
    Per(BTreeMap<String, f64>),
}

/// The solver keys of `[fit]` as written, each with its line (None: the solver's
/// default, `calibrate::lm::LmSettings::default()`). The calibration checks their
/// domains, so that defaults and checks live beside the solver.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SolverKeys {
    pub max_iterations: Option<(i64, usize)>,
    pub ftol: Option<(f64, usize)>,
    pub xtol: Option<(f64, usize)>,
    pub gtol: Option<(f64, usize)>,
    pub step_bound: Option<(f64, usize)>,
    pub x_scale: Option<(XScaleKey, usize)>,
}

/// Fit settings with their defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    pub per_tire: bool,
    /// Starts over the bounds, the first at `init` (default 8)
    pub multistart: usize,
    pub seed: u64,
    pub loss: Loss,
    /// The solver's keys (tolerances, iteration budget, damping, scaling)
    pub solver: SolverKeys,
    /// Covariance scaled by the reduced χ² (default true, as lmfit)
    pub scale_covar: bool,
    /// Profile-likelihood intervals (default true)
    pub profiles: bool,
}

/// A loaded experiment, paths resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub file: PathBuf,
    pub name: String,
    /// The first campaign (see `campaigns`)
    pub campaign: PathBuf,
    /// Every campaign, in the file's order: tests are pooled per tire, and test ids
    /// must be unique across them
    pub campaigns: Vec<PathBuf>,
    pub tires: Option<Vec<String>>,
    pub out: PathBuf,
    pub fixed: Option<PathBuf>,
    /// Accept a `fixed` file that marks inputs as not identified (default false:
    /// refused, so that no one holds a start value believing it fitted)
    pub fixed_allow_unidentified: bool,
    /// The film solver, with the ODE's step budget per wet cell (`ode_max_steps`,
    /// default 200 000)
    pub film: FilmSolver,
    pub mu_s: f64,
    /// β when `[model] beta` is a number (or the default 1)
    pub beta: f64,
    /// `[model] observation`, `beta = "effusivity"`, `weighting` (docs/model.md §10)
    pub variant: Variant,
    /// Every input named under [parameters], plus f, d, gradz, l free by default
    pub parameters: Vec<Parameter>,
    pub fit: FitSettings,
    /// The [sensitivity] table, for `atiim sensitivity`
    pub sensitivity: Option<SensitivitySpec>,
    /// The [plan] table, for `atiim plan` and `atiim report`
    pub plan: Option<PlanSpec>,
    /// Whether `atiim report` makes a fit report: the file has [fit] or
    /// [parameters], or no [sensitivity] table
    pub wants_fit: bool,
    /// The [posterior] table, for `atiim posterior` (and `atiim report`)
    pub posterior: Option<PosteriorKeys>,
}

/// Default bounds of the inputs free by default (SI), wide enough for tread rubbers.
/// No start: that is resolved (fixed file, compound, then the defaults of
/// [`crate::model::inputs::defaults`]).
pub fn default_parameter(p: Param) -> Parameter {
    let (min, max, vary) = match p {
        Param::F => (1e-4, 1.0, true),
        Param::D => (1e-5, 5e-2, true),
        Param::Gradz => (0.05, 1.5, true),
        Param::L => (5e-7, 5e-5, true),
        Param::MuS => (0.0, 1.0, false),
        Param::Beta => (0.0, 1.0, false),
        Param::Nu => (0.0, 0.5, false),
        Param::KT => (1e5, 1e10, false),
        Param::FRr => (0.0, 0.1, false),
        _ => (0.0, f64::INFINITY, false),
    };
    Parameter {
        param: p,
        init: None,
        min,
        max,
        vary,
        transform: p.transform(),
        prior: None,
        scope: Scope::PerTire,
    }
}

/// The experiment file being read: its path, text and folder, for messages and paths.
struct Source<'a> {
    path: &'a Path,
    text: &'a str,
    base: &'a Path,
}

impl Source<'_> {
    /// An error at the line of byte `offset` of the file.
    fn at(&self, offset: usize, msg: String) -> IoError {
        IoError::at_line(self.path, line_of(self.text, offset), msg)
    }

    /// The line of byte `offset` of the file.
    fn line(&self, offset: usize) -> usize {
        line_of(self.text, offset)
    }

    /// A count from the file (or its default), checked before anything is sized by it.
    fn count(&self, c: checks::Count, v: Option<usize>, default: usize) -> Result<usize, IoError> {
        c.check(v.unwrap_or(default) as u64)
            .map_err(|why| IoError::in_file(self.path, why))
    }

    /// A count at its key's line (or its default, which is in range).
    fn count_at(
        &self,
        c: checks::Count,
        v: &Option<Spanned<usize>>,
        default: usize,
    ) -> Result<usize, IoError> {
        match v {
            Some(v) => c
                .check(*v.get_ref() as u64)
                .map_err(|why| self.at(v.span().start, why)),
            None => self.count(c, None, default),
        }
    }

    /// A path written in the file, relative to the file's folder, tidied.
    fn resolve(&self, p: impl AsRef<Path>) -> PathBuf {
        tidy(&self.base.join(p))
    }
}

/// Reads an experiment file.
pub fn read(path: &Path) -> Result<Experiment, IoError> {
    let text = read_text(path)?;
    let e: ExperimentToml = parse_toml(path, &text)?;
    let src = Source {
        path,
        text: &text,
        base: path.parent().unwrap_or(Path::new(".")),
    };
    let film = read_film(e.model.as_ref(), &src)?;
    let mut specs = read_parameters(&e.parameters, &src)?;
    let campaigns = read_campaigns(&e.campaign, &src)?;
    check_tire_lists(&e, path)?;
    let wants_fit = e.fit.is_some() || !e.parameters.is_empty() || e.sensitivity.is_none();
    let settings = read_fit_table(e.fit.as_ref(), &src)?;
    if !settings.per_tire {
        // One set for all tires: every fitted input shared.
        for spec in specs.values_mut().filter(|s| s.vary) {
            spec.scope = Scope::Shared;
        }
    }
    let (mu_s, beta, variant) = read_model_table(e.model.as_ref(), &e.parameters, &src)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let sensitivity = match e.sensitivity {
        None => None,
        Some(t) => Some(read_sensitivity_table(t, variant.beta, &stem, &src)?),
    };
    let plan = match e.plan {
        None => None,
        Some(t) => Some(read_plan_table(t, &src)?),
    };
    let posterior = e.posterior.map(|t| read_posterior_table(t, &src));
    Ok(Experiment {
        file: path.to_path_buf(),
        name: e.name,
        campaign: campaigns[0].clone(),
        campaigns,
        tires: e.tires,
        out: src.resolve(e.out.unwrap_or_else(|| format!("../reports/{stem}"))),
        fixed: e.fixed.map(|f| src.resolve(f)),
        fixed_allow_unidentified: e.fixed_allow_unidentified.unwrap_or(false),
        film,
        mu_s,
        beta,
        variant,
        parameters: specs.into_values().collect(),
        fit: settings,
        sensitivity,
        plan,
        wants_fit,
        posterior,
    })
}

/// `[model] film` and `ode_max_steps`: the film solver (default "approx").
fn read_film(model: Option<&ModelToml>, src: &Source) -> Result<FilmSolver, IoError> {
    let mut film = match model.and_then(|m| m.film.as_ref()) {
        None => FilmSolver::Approx,
        Some(s) => FilmSolver::parse(s.get_ref()).ok_or_else(|| {
            src.at(
                s.span().start,
                format!(
                    "model.film = \"{}\": expected \"approx\" or \"ode\"",
                    s.get_ref()
                ),
            )
        })?,
    };
    if let FilmSolver::Ode(settings) = &mut film {
        if let Some(n) = model.and_then(|m| m.ode_max_steps) {
            settings.max_steps = n;
        }
    }
    Ok(film)
}

/// The `[parameters]` tables over the defaults (f, d, gradz, l free), each checked.
fn read_parameters(
    parameters: &BTreeMap<String, Spanned<ParamToml>>,
    src: &Source,
) -> Result<BTreeMap<Param, Parameter>, IoError> {
    let mut specs: BTreeMap<Param, Parameter> = BTreeMap::new();
    for p in [Param::F, Param::D, Param::Gradz, Param::L] {
        specs.insert(p, default_parameter(p));
    }
    for (name, sp) in parameters {
        let (p, spec) = read_parameter(name, sp, &specs, src)?;
        specs.insert(p, spec);
    }
    Ok(specs)
}

/// One `[parameters.NAME]` table over its default (`specs`, or free default bounds):
/// bounds, start, prior and scope checked.
fn read_parameter(
    name: &str,
    sp: &Spanned<ParamToml>,
    specs: &BTreeMap<Param, Parameter>,
    src: &Source,
) -> Result<(Param, Parameter), IoError> {
    let off = sp.span().start;
    let p = Param::from_name(name).ok_or_else(|| {
        let known: Vec<_> = Param::ALL.iter().map(|p| p.name()).collect();
        src.at(
            off,
            format!(
                "parameters.{name}: unknown model input (known: {})",
                known.join(", ")
            ),
        )
    })?;
    let t = sp.get_ref();
    let d = specs.get(&p).copied().unwrap_or_else(|| Parameter {
        vary: true,
        ..default_parameter(p)
    });
    let spec = Parameter {
        init: t.init,
        min: t.min.unwrap_or(d.min),
        max: t.max.unwrap_or(d.max),
        vary: t.vary.unwrap_or(true),
        ..d
    };
    check_parameter_bounds(name, p, &spec, off, src)?;
    let prior = match &t.prior {
        None => None,
        Some(pr) => Some(read_prior(name, pr, &spec, off, src)?),
    };
    let scope = if t.shared.unwrap_or(false) {
        if !spec.vary {
            return Err(src.at(
                off,
                format!("parameters.{name}.shared = true needs vary = true"),
            ));
        }
        Scope::Shared
    } else {
        Scope::PerTire
    };
    Ok((
        p,
        Parameter {
            prior,
            scope,
            ..spec
        },
    ))
}

/// An input's bounds and start: finite, ordered, positive where fitted in log space,
/// in the physical domain, and the start within the bounds.
fn check_parameter_bounds(
    name: &str,
    p: Param,
    spec: &Parameter,
    off: usize,
    src: &Source,
) -> Result<(), IoError> {
    for (k, v) in [
        ("min", Some(spec.min)),
        ("max", Some(spec.max)),
        ("init", spec.init),
    ] {
        if let Some(v) = v {
            if v.is_nan() || (k != "max" && !v.is_finite()) {
                return Err(src.at(
                    off,
                    format!("parameters.{name}.{k} = {v}: not a finite number"),
                ));
            }
        }
    }
    if spec.min >= spec.max {
        return Err(src.at(
            off,
            format!(
                "parameters.{name}: min = {} is not below max = {}",
                spec.min, spec.max
            ),
        ));
    }
    if p.is_scale() && spec.vary && spec.min <= 0.0 {
        return Err(src.at(
            off,
            format!(
                "parameters.{name}.min = {}: {name} is fitted in log space and needs min > 0",
                spec.min
            ),
        ));
    }
    // The physical domain: of the bounds where the input is free, of the value
    // where it is held.
    let domain = if spec.vary {
        checks::range(p, spec.min, spec.max).map(|_| ())
    } else {
        spec.init
            .map_or(Ok(()), |v| checks::value(p, v).map(|_| ()))
    };
    if let Err(why) = domain {
        return Err(src.at(off, format!("parameters.{why}")));
    }
    if let Some(i) = spec.init {
        if i < spec.min || i > spec.max {
            return Err(src.at(
                off,
                format!(
                    "parameters.{name}.init = {i} is outside its bounds [{}, {}]",
                    spec.min, spec.max
                ),
            ));
        }
    }
    Ok(())
}

/// `parameters.NAME.prior`: a normal (sd) or lognormal (log_sd) prior on a fitted
/// input, its mean within the bounds and its residual row finite.
fn read_prior(
    name: &str,
    pr: &PriorToml,
    spec: &Parameter,
    off: usize,
    src: &Source,
) -> Result<Prior, IoError> {
    let bad = |m: String| src.at(off, format!("parameters.{name}.prior: {m}"));
    if !pr.mean.is_finite() {
        return Err(bad(format!("mean = {} is not a finite number", pr.mean)));
    }
    let prior = match (pr.sd, pr.log_sd) {
        (Some(sd), None) => Prior::Normal { mean: pr.mean, sd },
        (None, Some(log_sd)) if pr.mean > 0.0 => Prior::LogNormal {
            mean: pr.mean,
            log_sd,
        },
        (None, Some(_)) => {
            return Err(bad(format!(
                "a lognormal prior (log_sd) needs mean > 0, not {}",
                pr.mean
            )))
        }
        _ => return Err(bad("give either sd (normal) or log_sd (lognormal)".into())),
    };
    let w = pr.sd.or(pr.log_sd).unwrap_or(f64::NAN);
    if !(w.is_finite() && w > 0.0) {
        return Err(bad(format!("the spread {w} must be finite and > 0")));
    }
    if !spec.vary {
        return Err(bad(
            "a prior needs vary = true (it informs a fitted input)".into()
        ));
    }
    // A mean the fit cannot reach pins the input at a bound, and the prior
    // row's χ² then inflates every stderr through the χ²_red scaling.
    if !(spec.min..=spec.max).contains(&pr.mean) {
        return Err(bad(format!(
            "mean = {} lies outside the bounds [{}, {}]: the fit could not reach it",
            pr.mean, spec.min, spec.max
        )));
    }
    // A spread so small that its row overflows names the prior, not the fit.
    let scale = match prior {
        Prior::Normal { mean, sd } => (spec.max - spec.min).max(mean.abs()) / sd,
        Prior::LogNormal { mean, log_sd } => {
            (spec.max / spec.min).ln().max(mean.ln().abs()) / log_sd
        }
    };
    if !(scale.is_finite() && scale < 1e150) {
        return Err(bad(format!(
            "the spread {w:e} is too small for the bounds [{}, {}]: its residual row would overflow",
            spec.min, spec.max
        )));
    }
    Ok(prior)
}

/// `campaign`: the campaign folders, resolved, at least one.
fn read_campaigns(campaign: &CampaignToml, src: &Source) -> Result<Vec<PathBuf>, IoError> {
    let campaigns: Vec<PathBuf> = match campaign {
        CampaignToml::One(c) => vec![src.resolve(c)],
        CampaignToml::Many(cs) => cs.iter().map(|c| src.resolve(c)).collect(),
    };
    if campaigns.is_empty() {
        return Err(IoError::in_file(
            src.path,
            "campaign = []: name at least one campaign",
        ));
    }
    Ok(campaigns)
}

/// `tires` and `sensitivity.tires`: an empty list is refused (leave the key out).
fn check_tire_lists(e: &ExperimentToml, path: &Path) -> Result<(), IoError> {
    for (key, list) in [
        ("tires", e.tires.as_ref()),
        (
            "sensitivity.tires",
            e.sensitivity.as_ref().and_then(|t| t.tires.as_ref()),
        ),
    ] {
        if list.is_some_and(Vec::is_empty) {
            return Err(IoError::in_file(
                path,
                format!("{key} = []: name at least one tire, or leave the key out for all"),
            ));
        }
    }
    Ok(())
}

/// The `[fit]` table, with its defaults (no table: every default).
fn read_fit_table(fit: Option<&FitToml>, src: &Source) -> Result<FitSettings, IoError> {
    let loss = match fit.and_then(|f| f.loss.as_ref()) {
        None => Loss::Linear,
        Some(s) => match s.get_ref().as_str() {
            "linear" => Loss::Linear,
            "soft_l1" => Loss::SoftL1,
            "huber" => Loss::Huber,
            other => {
                return Err(src.at(
                    s.span().start,
                    format!("fit.loss = \"{other}\": linear, soft_l1 or huber"),
                ))
            }
        },
    };
    Ok(FitSettings {
        per_tire: fit.and_then(|f| f.per_tire).unwrap_or(true),
        multistart: src.count(
            checks::counts::MULTISTART,
            fit.and_then(|f| f.multistart),
            8,
        )?,
        seed: fit.and_then(|f| f.seed).unwrap_or(1),
        loss,
        solver: match fit {
            None => SolverKeys::default(),
            Some(f) => read_solver_keys(f, src)?,
        },
        scale_covar: fit.and_then(|f| f.scale_covar).unwrap_or(true),
        profiles: fit.and_then(|f| f.profiles).unwrap_or(true),
    })
}

/// The solver keys of `[fit]` as written, each with its line; `x_scale`'s name checked.
fn read_solver_keys(f: &FitToml, src: &Source) -> Result<SolverKeys, IoError> {
    let num =
        |v: &Option<Spanned<f64>>| v.as_ref().map(|s| (*s.get_ref(), src.line(s.span().start)));
    Ok(SolverKeys {
        max_iterations: f
            .max_iterations
            .as_ref()
            .map(|s| (*s.get_ref(), src.line(s.span().start))),
        ftol: num(&f.ftol),
        xtol: num(&f.xtol),
        gtol: num(&f.gtol),
        step_bound: num(&f.step_bound),
        x_scale: match &f.x_scale {
            None => None,
            Some(s) => Some((
                match s.get_ref() {
                    XScaleToml::Name(n) if n == "jac" => XScaleKey::Jac,
                    XScaleToml::Name(n) => {
                        return Err(src.at(
                            s.span().start,
                            format!("fit.x_scale = \"{n}\": expected \"jac\", a number or a table of numbers per input"),
                        ))
                    }
                    XScaleToml::All(v) => XScaleKey::All(*v),
                    XScaleToml::Per(m) => XScaleKey::Per(m.clone()),
                },
                src.line(s.span().start),
            )),
        },
    })
}

/// The rest of `[model]`: μ_s, β's number and the variant, with β not also fitted
/// under `beta = "effusivity"` and both values in their domains.
fn read_model_table(
    model: Option<&ModelToml>,
    parameters: &BTreeMap<String, Spanned<ParamToml>>,
    src: &Source,
) -> Result<(f64, f64, Variant), IoError> {
    let mu_s = model
        .and_then(|m| m.mu_s)
        .unwrap_or(crate::model::inputs::defaults::MU_S);
    let (beta, variant) = model_variant(
        model.and_then(|m| m.thermal.as_ref()),
        model.and_then(|m| m.beta.as_ref()),
        model.and_then(|m| m.observation.as_ref()),
        model.and_then(|m| m.weighting.as_ref()),
        &|offset, msg| src.at(offset, msg),
    )?;
    let partition = variant.beta;
    if partition == HeatPartition::Effusivity {
        // β is then derived from the tread and the ice: it cannot also be fitted.
        if let Some(sp) = parameters.get("beta") {
            return Err(src.at(
                sp.span().start,
                "parameters.beta: model.beta = \"effusivity\" derives β from the tread and the ice; \
                 remove [parameters.beta] or give model.beta a number"
                    .into(),
            ));
        }
    }
    for (p, v) in [(Param::MuS, mu_s), (Param::Beta, beta)] {
        checks::value(p, v).map_err(|why| IoError::in_file(src.path, format!("model.{why}")))?;
    }
    Ok((mu_s, beta, variant))
}

/// The `[sensitivity]` table, with its defaults (`stem`: the file's, for the
/// default report folder; `partition`: how `[model]` splits the heat).
fn read_sensitivity_table(
    t: SensitivityToml,
    partition: HeatPartition,
    stem: &str,
    src: &Source,
) -> Result<SensitivitySpec, IoError> {
    let mut outputs = Vec::new();
    for o in t.outputs.unwrap_or_default() {
        let out = Output::ALL.into_iter().find(|x| x.name() == o.get_ref()).ok_or_else(|| {
            src.at(o.span().start, format!("sensitivity.outputs: unknown output `{}` (mu_total, mu_visc, mu_dry, wet_fraction, fx_over_fz)", o.get_ref()))
        })?;
        outputs.push(out);
    }
    if outputs.is_empty() {
        outputs = Output::DEFAULT.to_vec();
    }
    let mut inputs = Vec::new();
    for (name, r) in &t.inputs {
        inputs.push(read_sensitivity_input(name, r, partition, src)?);
    }
    if inputs.is_empty() {
        return Err(IoError::in_file(
            src.path,
            "sensitivity.inputs: name at least one input",
        ));
    }
    let interval = match &t.interval {
        None => SobolInterval::Replicates,
        Some(s) => [SobolInterval::Replicates, SobolInterval::Bootstrap]
            .into_iter()
            .find(|i| i.name() == s.get_ref())
            .ok_or_else(|| {
                src.at(
                    s.span().start,
                    format!(
                        "sensitivity.interval = \"{}\": expected \"replicates\" or \"bootstrap\"",
                        s.get_ref()
                    ),
                )
            })?,
    };
    let replicates = match (interval, &t.replicates) {
        (SobolInterval::Bootstrap, Some(r)) if *r.get_ref() != 1 => {
            return Err(src.at(
                r.span().start,
                format!(
                    "sensitivity.replicates = {}: the bootstrap interval uses one design; remove the key or use interval = \"replicates\"",
                    r.get_ref()
                ),
            ))
        }
        (SobolInterval::Bootstrap, _) => 1,
        (SobolInterval::Replicates, r) => src.count_at(checks::counts::REPLICATES, r, 8)?,
    };
    Ok(SensitivitySpec {
        tires: t.tires,
        tests: t.tests,
        outputs,
        inputs,
        samples: src.count_at(checks::counts::SAMPLES, &t.samples, 256)?,
        replicates,
        interval,
        seed: t.seed.unwrap_or(1),
        bootstrap: src.count_at(checks::counts::BOOTSTRAP, &t.bootstrap, 200)?,
        morris_trajectories: src.count(
            checks::counts::MORRIS_TRAJECTORIES,
            t.morris_trajectories,
            20,
        )?,
        morris_levels: src.count(checks::counts::MORRIS_LEVELS, t.morris_levels, 4)?,
        curve_points: src.count(checks::counts::CURVE_POINTS, t.curve_points, 21)?,
        out: src.resolve(
            t.out
                .unwrap_or_else(|| format!("../reports/{stem}-sensitivity")),
        ),
    })
}

/// One `sensitivity.inputs.NAME` range: absolute or relative, finite and increasing,
/// positive under `log = true`, and not β where `[model]` derives it.
fn read_sensitivity_input(
    name: &str,
    r: &Spanned<RangeToml>,
    partition: HeatPartition,
    src: &Source,
) -> Result<SensitivityInput, IoError> {
    let off = r.span().start;
    let param = Param::from_name(name).ok_or_else(|| {
        src.at(
            off,
            format!("sensitivity.inputs.{name}: unknown model input"),
        )
    })?;
    let v = r.get_ref();
    let range = match (v.min, v.max, v.rel) {
        (Some(a), Some(b), None) => Range::Absolute(a, b),
        (None, None, Some([a, b])) => Range::Relative(a, b),
        _ => {
            return Err(src.at(
                off,
                format!("sensitivity.inputs.{name}: give either min and max, or rel = [lo, hi]"),
            ))
        }
    };
    let (a, b) = match range {
        Range::Absolute(a, b) | Range::Relative(a, b) => (a, b),
    };
    if !(a.is_finite() && b.is_finite() && a < b) {
        return Err(src.at(
            off,
            format!(
                "sensitivity.inputs.{name}: the range [{a}, {b}] must be finite and increasing"
            ),
        ));
    }
    // An absolute range is checked here; a relative one, which depends on
    // each tire's value, where the study is built.
    if let Range::Absolute(..) = range {
        checks::range(param, a, b)
            .map_err(|why| src.at(off, format!("sensitivity.inputs.{why}")))?;
    }
    let log = v.log.unwrap_or(false);
    if log && a <= 0.0 {
        return Err(src.at(
            off,
            format!("sensitivity.inputs.{name}: log = true needs a positive range"),
        ));
    }
    if param == Param::Beta && partition == HeatPartition::Effusivity {
        return Err(src.at(
            off,
            "sensitivity.inputs.beta: model.beta = \"effusivity\" derives β from the tread and the ice".into(),
        ));
    }
    Ok(SensitivityInput { param, range, log })
}

/// The `[plan]` table, paths resolved, with its defaults.
fn read_plan_table(t: PlanToml, src: &Source) -> Result<PlanSpec, IoError> {
    let n = match &t.n {
        None => PLAN_N_DEFAULT,
        Some(v) => plan_n(*v.get_ref())
            .map_err(|why| src.at(v.span().start, format!("plan.n = {}: {why}", v.get_ref())))?,
    };
    let target = match &t.target {
        None => None,
        Some(s) => Some(Param::from_name(s.get_ref()).ok_or_else(|| {
            src.at(
                s.span().start,
                format!("plan.target = \"{}\": unknown model input", s.get_ref()),
            )
        })?),
    };
    Ok(PlanSpec {
        candidates: src.resolve(&t.candidates),
        n,
        target,
        truth_from: t.truth_from.map(|f| src.resolve(f)),
        seed: t.seed.unwrap_or(1),
        out: t
            .out
            .map_or_else(|| default_out(src.path, "plan"), |o| src.resolve(o)),
    })
}

/// The `[posterior]` keys as written, each with its line, and the report folder.
fn read_posterior_table(t: PosteriorToml, src: &Source) -> PosteriorKeys {
    let line = |v: Option<Spanned<i64>>| v.map(|s| (*s.get_ref(), src.line(s.span().start)));
    PosteriorKeys {
        walkers: line(t.walkers),
        steps: line(t.steps),
        burn_in: line(t.burn_in),
        thin: line(t.thin),
        seed: line(t.seed),
        until_ess: line(t.until_ess),
        max_steps: line(t.max_steps),
        out: t
            .out
            .map_or_else(|| default_out(src.path, "posterior"), |o| src.resolve(o)),
    }
}

/// `[model] thermal`, `beta`, `observation` and `weighting` as written (an
/// experiment's or a synthetic design's): β's number (1 unless given) and the variant;
/// a name outside the choices is an error at its line (`at` turns an offset and a
/// message into it).
pub(crate) fn model_variant(
    thermal: Option<&Spanned<String>>,
    beta: Option<&Spanned<BetaToml>>,
    observation: Option<&Spanned<String>>,
    weighting: Option<&Spanned<String>>,
    at: &dyn Fn(usize, String) -> IoError,
) -> Result<(f64, Variant), IoError> {
    let (number, partition) = match beta {
        None => (crate::model::inputs::defaults::BETA, HeatPartition::Number),
        Some(b) => match b.get_ref() {
            BetaToml::Number(v) => (*v, HeatPartition::Number),
            BetaToml::Name(n) if n == "effusivity" => (
                crate::model::inputs::defaults::BETA,
                HeatPartition::Effusivity,
            ),
            BetaToml::Name(n) => {
                return Err(at(
                    b.span().start,
                    format!("model.beta = \"{n}\": expected a number in [0, 1] or \"effusivity\""),
                ))
            }
        },
    };
    let named = |key: &str, v: Option<&Spanned<String>>, names: &[&str]| match v {
        None => Ok(None),
        Some(s) if names.contains(&s.get_ref().as_str()) => Ok(Some(s.get_ref().clone())),
        Some(s) => Err(at(
            s.span().start,
            format!(
                "model.{key} = \"{}\": expected {}",
                s.get_ref(),
                names
                    .iter()
                    .map(|n| format!("\"{n}\""))
                    .collect::<Vec<_>>()
                    .join(" or ")
            ),
        )),
    };
    let variant = Variant {
        thermal: named("thermal", thermal, &ThermalReading::NAMES)?
            .and_then(|n| ThermalReading::parse(&n))
            .unwrap_or_default(),
        observation: named("observation", observation, &Observation::NAMES)?
            .and_then(|n| Observation::parse(&n))
            .unwrap_or_default(),
        beta: partition,
        weighting: named("weighting", weighting, &Weighting::NAMES)?
            .and_then(|n| Weighting::parse(&n))
            .unwrap_or_default(),
    };
    Ok((number, variant))
}

/// Tests a plan chooses when neither `[plan] n` nor `--n` says (written once).
pub const PLAN_N_DEFAULT: usize = 10;

/// A plan's test count checked, for `[plan] n` and `atiim plan --n` alike: 1 to
/// 10 000 (the greedy design's cost grows with it).
pub fn plan_n(n: i64) -> Result<usize, String> {
    if (1..=10_000).contains(&n) {
        Ok(n as usize)
    } else {
        Err("between 1 and 10000 tests".into())
    }
}

/// `dir/../x` as `x` and `./x` as `x`, lexically (so messages print
/// `reports/outdoor`, not `./experiments/../reports/outdoor`); a `..` that follows
/// another `..`, a root or nothing is kept, and an empty result is `.`.
pub fn tidy(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            // `./x` is `x`: the same report reads the same whether it was made by
            // `atiim report` (root ".") or by `atiim fit experiments/x.toml`
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    if out.is_empty() {
        return PathBuf::from(".");
    }
    out.iter().collect()
}

impl Experiment {
    /// A fit (and a posterior, a plan, a comparison built on one) needs a free input:
    /// with every input `vary = false` there is nothing to fit or sample, and a
    /// "converged" over an empty table would be no result at all.
    pub fn check_something_to_fit(&self) -> Result<(), IoError> {
        if self.parameters.iter().any(|p| p.vary) {
            return Ok(());
        }
        let names: Vec<&str> = self.parameters.iter().map(|p| p.param.name()).collect();
        Err(IoError::in_file(
            &self.file,
            format!(
                "nothing to fit: every input is `vary = false` ({}); free one under \
                 [parameters], or evaluate the held inputs with `atiim simulate --params`",
                names.join(", ")
            ),
        ))
    }

    /// [`Experiment::fixed_sets`] for the tires a command runs on: a `fixed` file with
    /// no `[tire.T]` for one of them would leave that tire silently unfixed, so it is
    /// refused, naming the file, the tire and the tires it holds.
    pub fn fixed_sets_for(&self, tires: &[String]) -> Result<super::params::ParamSets, IoError> {
        let sets = self.fixed_sets()?;
        if let Some(f) = &self.fixed {
            if let Some(missing) = tires.iter().find(|t| !sets.contains_key(*t)) {
                let held: Vec<&str> = sets.keys().map(String::as_str).collect();
                return Err(IoError::in_file(
                    f,
                    format!(
                        "no [tire.{missing}] here, but experiment {} fits tire {missing} with this \
                         file as `fixed` (it holds: {}); add the tire, or leave it out of `tires`",
                        self.file.display(),
                        if held.is_empty() { "none".to_string() } else { held.join(", ") }
                    ),
                ));
            }
        }
        Ok(sets)
    }

    /// The inputs held per tire by the `fixed` file (empty without one). A file that
    /// marks inputs as not identified is refused, naming the tire, the inputs and the
    /// line, unless `fixed_allow_unidentified = true`.
    pub fn fixed_sets(&self) -> Result<super::params::ParamSets, IoError> {
        let Some(f) = &self.fixed else {
            return Ok(BTreeMap::new());
        };
        let (sets, marks) = super::params::read_marked(f)?;
        let wanted = |tire: &String| self.tires.as_ref().is_none_or(|t| t.contains(tire));
        if let Some((tire, (line, ps))) = marks
            .iter()
            .find(|(t, (_, ps))| wanted(t) && !ps.is_empty())
        {
            if !self.fixed_allow_unidentified {
                let names: Vec<&str> = ps.iter().map(|p| p.name()).collect();
                return Err(IoError::at_line(
                    f,
                    *line,
                    format!(
                        "tire.{tire}.not_identified: the fit that wrote this file did not identify {}; \
                         the file holds no fitted value for them. {} uses it as `fixed`: set \
                         fixed_allow_unidentified = true there to accept it (those inputs are then \
                         taken as the experiment says), or refit",
                        names.join(", "),
                        self.file.display()
                    ),
                ));
            }
        }
        Ok(sets)
    }
}
