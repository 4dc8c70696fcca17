//! An experiment file's common part: which campaign, which tires, the model and which
//! inputs are free (docs/formats.md "An experiment"). Each analysis table is a type
//! of the module that uses it and parses itself from the file's [`Source`]:
//! `[fit]` ([`crate::calibrate::settings::FitSettings`]), `[sensitivity]`
//! (`sensitivity::settings`), `[posterior]` (`posterior::settings`) and `[plan]`
//! (`plan::settings`); `calibrate::experiment::read` composes the fit's.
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
//! [fit]                              # optional: the fit (calibrate::settings)
//! multistart = 8                    # per_tire, seed, loss, solver keys, scale_covar, profiles
//! [plan]                             # optional: the next tests (plan::settings)
//! candidates = "../datasets/candidates/rig-table3.toml"
//! [posterior]                        # optional: `atiim posterior` (posterior::settings)
//! walkers = 40                       # steps, burn_in, thin, seed, until_ess, max_steps, out
//! [sensitivity]                      # optional: `atiim sensitivity` (sensitivity::settings)
//! ```
//!
//! Unknown keys are errors naming the key and line. Paths are relative to the file.

use super::{checks, line_of, parse_toml, read_text, IoError};
use crate::model::friction::FilmSolver;
use crate::model::inputs::Param;
use crate::model::variant::{HeatPartition, Observation, ThermalReading, Variant, Weighting};
pub use crate::parameters::{Parameter, Prior, Scope};
use serde::de::IgnoredAny;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentToml {
    name: String,
    campaign: CampaignToml,
    tires: Option<Spanned<Vec<String>>>,
    out: Option<String>,
    fixed: Option<String>,
    fixed_allow_unidentified: Option<bool>,
    model: Option<ModelToml>,
    #[serde(default)]
    parameters: BTreeMap<String, Spanned<ParamToml>>,
    // The analysis tables, each parsed by the module that owns it (module docs)
    fit: Option<IgnoredAny>,
    sensitivity: Option<IgnoredAny>,
    plan: Option<IgnoredAny>,
    posterior: Option<IgnoredAny>,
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
struct ModelToml {
    film: Option<Spanned<String>>,
    /// The reading of Eq. 1: "point-source" (§3b, default) or "plane-source" (§3)
    thermal: Option<Spanned<String>>,
    mu_s: Option<Spanned<f64>>,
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
    prior: Option<Spanned<PriorToml>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PriorToml {
    mean: f64,
    sd: Option<f64>,
    log_sd: Option<f64>,
}

/// An experiment file's common part, paths resolved: what every analysis of it shares.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    pub file: PathBuf,
    pub name: String,
    /// The first campaign (see `campaigns`)
    pub campaign: PathBuf,
    /// Every campaign, in the file's order: tests are pooled per tire, and test ids
    /// must be unique across them
    pub campaigns: Vec<PathBuf>,
    pub tires: Option<Vec<String>>,
    /// The line of the `tires` key, for messages about a tire it names
    pub tires_line: Option<usize>,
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
    /// The inputs with a `[parameters.NAME]` table of their own: one written free is
    /// fitted even where the `fixed` file holds it (from the file's value), where a
    /// default-free input the file holds is held
    pub written: Vec<Param>,
    /// Whether `atiim report` makes a fit report: the file has [fit] or
    /// [parameters], or no [sensitivity] table
    pub wants_fit: bool,
    /// The analysis tables the file has (`fit`, `sensitivity`, `plan`,
    /// `posterior`), each read by its own module from `source`
    pub tables: Vec<&'static str>,
    /// The file as read, for the analysis tables' own parsers
    pub source: Source,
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

/// An experiment file as read: its path, text and folder, for the tables' parsers,
/// their messages (file and line) and their paths (relative to the file).
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    pub path: PathBuf,
    pub text: String,
    pub base: PathBuf,
}

impl Source {
    /// Reads `path`.
    pub fn read(path: &Path) -> Result<Source, IoError> {
        Ok(Source {
            path: path.to_path_buf(),
            text: read_text(path)?,
            base: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        })
    }

    /// The file parsed as `T`: a table's parser declares the one key it owns (the
    /// file's other keys are the experiment reader's), with spans over the whole text.
    pub fn parse<T: serde::de::DeserializeOwned>(&self) -> Result<T, IoError> {
        parse_toml(&self.path, &self.text)
    }

    /// An error at the line of byte `offset` of the file.
    pub fn at(&self, offset: usize, msg: String) -> IoError {
        IoError::at_line(&self.path, line_of(&self.text, offset), msg)
    }

    /// An error at a key's value (its line).
    pub fn at_key<T>(&self, v: &Spanned<T>, msg: String) -> IoError {
        self.at(v.span().start, msg)
    }

    /// An error about the file as a whole.
    pub fn whole(&self, msg: impl Into<String>) -> IoError {
        IoError::in_file(&self.path, msg)
    }

    /// The line of byte `offset` of the file.
    pub fn line(&self, offset: usize) -> usize {
        line_of(&self.text, offset)
    }

    /// A count from the file (or its default), checked before anything is sized by it.
    pub fn count(
        &self,
        c: checks::Count,
        v: Option<usize>,
        default: usize,
    ) -> Result<usize, IoError> {
        c.check(v.unwrap_or(default) as u64)
            .map_err(|why| self.whole(why))
    }

    /// A count at its key's line (or its default, which is in range).
    pub fn count_at(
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
    pub fn resolve(&self, p: impl AsRef<Path>) -> PathBuf {
        tidy(&self.base.join(p))
    }

    /// The file's stem, for default report folders.
    pub fn stem(&self) -> String {
        self.path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

/// Reads an experiment file's common part (the analysis tables are their modules').
pub fn read(path: &Path) -> Result<Setup, IoError> {
    let source = Source::read(path)?;
    let e: ExperimentToml = source.parse()?;
    let src = &source;
    let film = read_film(e.model.as_ref(), src)?;
    let (mu_s, beta, variant) = read_model_table(e.model.as_ref(), &e.parameters, src)?;
    let specs = read_parameters(&e.parameters, variant, src)?;
    let campaigns = read_campaigns(&e.campaign, src)?;
    if let Some(t) = e.tires.as_ref().filter(|t| t.get_ref().is_empty()) {
        return Err(src.at_key(
            t,
            "tires = []: name at least one tire, or leave the key out for all".into(),
        ));
    }
    let tires_line = e
        .tires
        .as_ref()
        .map(|t| super::line_of(&src.text, t.span().start));
    let wants_fit = e.fit.is_some() || !e.parameters.is_empty() || e.sensitivity.is_none();
    let tables = [
        ("fit", e.fit.is_some()),
        ("sensitivity", e.sensitivity.is_some()),
        ("plan", e.plan.is_some()),
        ("posterior", e.posterior.is_some()),
    ]
    .into_iter()
    .filter_map(|(k, has)| has.then_some(k))
    .collect();
    Ok(Setup {
        file: path.to_path_buf(),
        name: e.name,
        campaign: campaigns[0].clone(),
        campaigns,
        tires: e.tires.map(Spanned::into_inner),
        tires_line,
        out: src.resolve(
            e.out
                .unwrap_or_else(|| format!("../reports/{}", src.stem())),
        ),
        fixed: e.fixed.map(|f| src.resolve(f)),
        fixed_allow_unidentified: e.fixed_allow_unidentified.unwrap_or(false),
        film,
        mu_s,
        beta,
        variant,
        parameters: specs.into_values().collect(),
        written: e
            .parameters
            .keys()
            .filter_map(|n| Param::from_name(n))
            .collect(),
        wants_fit,
        tables,
        source,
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

/// The `[parameters]` tables over the defaults (f, d, gradz, l free; under the brush
/// observation k_t and f_rr too, since they enter every force it predicts), each
/// checked.
fn read_parameters(
    parameters: &BTreeMap<String, Spanned<ParamToml>>,
    variant: Variant,
    src: &Source,
) -> Result<BTreeMap<Param, Parameter>, IoError> {
    let mut specs: BTreeMap<Param, Parameter> = BTreeMap::new();
    for p in [Param::F, Param::D, Param::Gradz, Param::L] {
        specs.insert(p, default_parameter(p));
    }
    if variant.observation == Observation::Brush {
        for p in [Param::KT, Param::FRr] {
            specs.insert(
                p,
                Parameter {
                    vary: true,
                    ..default_parameter(p)
                },
            );
        }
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
        // (its errors at the `prior` key's line)
        Some(pr) => Some(read_prior(name, pr.get_ref(), &spec, pr.span().start, src)?),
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
            &src.path,
            "campaign = []: name at least one campaign",
        ));
    }
    Ok(campaigns)
}

/// The rest of `[model]`: μ_s, β's number and the variant, with β not also fitted
/// under `beta = "effusivity"` and both values in their domains.
fn read_model_table(
    model: Option<&ModelToml>,
    parameters: &BTreeMap<String, Spanned<ParamToml>>,
    src: &Source,
) -> Result<(f64, f64, Variant), IoError> {
    let mu_s = model
        .and_then(|m| m.mu_s.as_ref())
        .map_or(crate::model::inputs::defaults::MU_S, |v| *v.get_ref());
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
    let spans = [
        model.and_then(|m| m.mu_s.as_ref()).map(|v| v.span().start),
        model.and_then(|m| m.beta.as_ref()).map(|v| v.span().start),
    ];
    for ((p, v), at) in [(Param::MuS, mu_s), (Param::Beta, beta)]
        .into_iter()
        .zip(spans)
    {
        checks::value(p, v).map_err(|why| match at {
            Some(offset) => src.at(offset, format!("model.{why}")),
            None => src.whole(format!("model.{why}")),
        })?;
    }
    Ok((mu_s, beta, variant))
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

impl Setup {
    /// The names of the inputs `vary = true` (free unless a `fixed` file holds them).
    pub fn free_names(&self) -> Vec<&'static str> {
        self.parameters
            .iter()
            .filter(|p| p.vary)
            .map(|p| p.param.name())
            .collect()
    }

    /// A report folder of one of the experiment's analyses: `out = "…"` as written in
    /// its table (relative to the file), or beside the fit's: `OUT-SUFFIX` (so a
    /// posterior or plan of an experiment whose `out` is elsewhere lands beside it,
    /// not in the working folder's reports/).
    pub fn beside_out(&self, out: Option<&String>, suffix: &str) -> PathBuf {
        match out {
            Some(o) => self.source.resolve(o),
            None => {
                let mut name = self.out.as_os_str().to_os_string();
                name.push(format!("-{suffix}"));
                PathBuf::from(name)
            }
        }
    }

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

    /// Whether the `fixed` file's `set` holds input `p` in this experiment: it holds
    /// what it gives, except an input written free under `[parameters]` (fitted,
    /// from the file's value as its start: hold d from one fit, free k_t of the same
    /// file in the next).
    pub fn held_by_fixed(&self, set: Option<&BTreeMap<Param, f64>>, p: Param) -> bool {
        set.is_some_and(|s| s.contains_key(&p))
            && !(self.written.contains(&p)
                && self.parameters.iter().any(|q| q.param == p && q.vary))
    }

    /// What a `fixed` file leaves of the experiment's free inputs, per tire of
    /// `tires`: a tire with none left is refused (a "converged" over nothing), naming
    /// the file; and each warning the fit that wrote the fixed file put in its
    /// header (a fit that did not converge or describe its data) is a warning for
    /// that tire. Returns (tire, line of this file, warning); [`Experiment::located`]
    /// writes one as fit prints it.
    pub fn free_after_fixed(
        &self,
        sets: &super::params::ParamSets,
        tires: &[String],
    ) -> Result<Vec<(String, Option<usize>, String)>, IoError> {
        let Some(f) = &self.fixed else {
            return Ok(Vec::new());
        };
        let header = super::params::fit_warnings(f)?;
        let free: Vec<&Parameter> = self.parameters.iter().filter(|p| p.vary).collect();
        let mut warnings = Vec::new();
        for tire in tires {
            let set = sets.get(tire);
            if !free.is_empty() && free.iter().all(|p| self.held_by_fixed(set, p.param)) {
                let names: Vec<&str> = free.iter().map(|p| p.param.name()).collect();
                return Err(IoError::in_file(
                    &self.file,
                    format!(
                        "nothing to fit for tire {tire}: the fixed file {} holds every input this \
                         experiment frees ({}); free one under [parameters] (an input written free \
                         there is fitted, from the file's value), or drop it from the fixed file",
                        f.display(),
                        names.join(", ")
                    ),
                ));
            }
            let prefix = format!("WARNING, tire {tire}: ");
            for w in header.iter().filter_map(|w| w.strip_prefix(&prefix)) {
                warnings.push((
                    tire.clone(),
                    None,
                    format!(
                        "the fixed file {} comes from a fit that warned: {w}",
                        f.display()
                    ),
                ));
            }
        }
        Ok(warnings)
    }

    /// A warning of this file at `line` ("FILE:LINE: message"), or as it is.
    pub fn located(&self, line: Option<usize>, message: &str) -> String {
        match line {
            Some(l) => format!("{}:{l}: {message}", self.file.display()),
            None => message.to_string(),
        }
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
