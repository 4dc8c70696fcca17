//! `[sensitivity]`: the study `atiim sensitivity` runs, parsed from the experiment
//! file here and nowhere else, with its defaults and checks, each error naming the
//! file, the line and the key (docs/formats.md "[sensitivity]").
//!
//! ```toml
//! [sensitivity]
//! tires = ["B"]                      # optional: default every tire of the campaign
//! tests = ["B01"]                    # optional: default every test
//! outputs = ["mu_total", "mu_visc"]  # default mu_total, mu_visc, mu_dry, wet_fraction
//! samples = 256                      # base samples N of each Saltelli design
//! interval = "replicates"            # or "bootstrap"
//! replicates = 8                     # independent scrambled designs
//! bootstrap = 200                    # resamples for interval = "bootstrap"
//! seed = 1
//! morris_trajectories = 20
//! morris_levels = 4
//! curve_points = 21                  # points per one-at-a-time curve
//! out = "../reports/STEM-sensitivity"
//! [sensitivity.inputs.E]
//! rel = [0.5, 2.0]                   # or min = …, max = …; log = true samples ln θ
//! ```

use crate::io::checks::{self, Count};
use crate::io::experiment::Setup;
use crate::io::experiment::Source;
use crate::io::IoError;
use crate::model::inputs::Param;
use crate::model::variant::HeatPartition;
use std::collections::BTreeMap;
use std::path::PathBuf;
use toml::Spanned;

// The allowed span of each count of a study, checked before anything is sized by
// it. The upper ends are far above any useful study (they bound memory and time,
// not the science).
/// At most 2¹⁶: the length of the scrambled Sobol sequence (crate `sobol_burley`)
pub const SAMPLES: Count = Count::new("sensitivity.samples", 2, 1 << 16);
/// At least 2 designs: one gives no spread across replicates
pub const REPLICATES: Count = Count::new("sensitivity.replicates", 2, 10_000);
/// At least 2 resamples: one gives no spread, and so NaN intervals
pub const BOOTSTRAP: Count = Count::new("sensitivity.bootstrap", 2, 100_000);
pub const MORRIS_TRAJECTORIES: Count = Count::new("sensitivity.morris_trajectories", 2, 100_000);
pub const MORRIS_LEVELS: Count = Count::new("sensitivity.morris_levels", 2, 1000);
pub const CURVE_POINTS: Count = Count::new("sensitivity.curve_points", 2, 100_000);

/// The file's one key this module reads.
#[derive(serde::Deserialize)]
struct WithSensitivity {
    sensitivity: Option<SensitivityToml>,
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
    morris_trajectories: Option<Spanned<usize>>,
    morris_levels: Option<Spanned<usize>>,
    curve_points: Option<Spanned<usize>>,
    out: Option<String>,
    inputs: BTreeMap<String, Spanned<RangeToml>>,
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
pub struct SensitivitySettings {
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

impl SensitivitySettings {
    /// The `[sensitivity]` table of an experiment (None without one), over its
    /// defaults; `beta` is refused as an input where `[model]` derives it.
    pub fn read(setup: &Setup) -> Result<Option<SensitivitySettings>, IoError> {
        let src = &setup.source;
        match src.parse::<WithSensitivity>()?.sensitivity {
            None => Ok(None),
            Some(t) => read_table(t, setup.variant.beta, src).map(Some),
        }
    }
}

/// The `[sensitivity]` table, with its defaults (`partition`: how `[model]` splits
/// the heat).
fn read_table(
    t: SensitivityToml,
    partition: HeatPartition,
    src: &Source,
) -> Result<SensitivitySettings, IoError> {
    if t.tires.as_ref().is_some_and(Vec::is_empty) {
        return Err(src.whole(
            "sensitivity.tires = []: name at least one tire, or leave the key out for all",
        ));
    }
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
        inputs.push(read_input(name, r, partition, src)?);
    }
    if inputs.is_empty() {
        return Err(src.whole("sensitivity.inputs: name at least one input"));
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
        (SobolInterval::Replicates, r) => src.count_at(REPLICATES, r, 8)?,
    };
    Ok(SensitivitySettings {
        tires: t.tires,
        tests: t.tests,
        outputs,
        inputs,
        samples: src.count_at(SAMPLES, &t.samples, 256)?,
        replicates,
        interval,
        seed: t.seed.unwrap_or(1),
        bootstrap: src.count_at(BOOTSTRAP, &t.bootstrap, 200)?,
        morris_trajectories: src.count_at(MORRIS_TRAJECTORIES, &t.morris_trajectories, 20)?,
        morris_levels: src.count_at(MORRIS_LEVELS, &t.morris_levels, 4)?,
        curve_points: src.count_at(CURVE_POINTS, &t.curve_points, 21)?,
        out: src.resolve(
            t.out
                .unwrap_or_else(|| format!("../reports/{}-sensitivity", src.stem())),
        ),
    })
}

/// One `sensitivity.inputs.NAME` range: absolute or relative, finite and increasing,
/// positive under `log = true`, and not β where `[model]` derives it.
fn read_input(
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
