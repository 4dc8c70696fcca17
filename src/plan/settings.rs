//! `[plan]`: the next tests `atiim plan` and `atiim report` choose, parsed from the
//! experiment file here and nowhere else, with its defaults; the command line's
//! `--n` goes through the same check ([`plan_n`]).
//!
//! ```toml
//! [plan]
//! candidates = "../datasets/candidates/rig-table3.toml"
//! n = 10                             # tests per tire (per-tire) or over all (joint)
//! allocation = "per-tire"            # or "joint"; default per-tire unless an input is shared
//! criterion = "weakest"             # or "d-optimal"; default: serve the weakest input
//! target = "d"                       # optional: minimise this input's variance
//! truth_from = "params.toml"         # optional: the design's truth
//! seed = 1                           # seed of the plan's synthetic design
//! out = "../reports/rig-table3-plan"   # default: the experiment's `out` + "-plan"
//! ```

use crate::io::experiment::Setup;
use crate::io::IoError;
use crate::model::inputs::Param;
use std::path::PathBuf;
use toml::Spanned;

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

/// The file's one key this module reads.
#[derive(serde::Deserialize)]
struct WithPlan {
    plan: Option<PlanToml>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanToml {
    candidates: String,
    n: Option<Spanned<i64>>,
    target: Option<Spanned<String>>,
    criterion: Option<Spanned<String>>,
    allocation: Option<Spanned<String>>,
    truth_from: Option<String>,
    seed: Option<u64>,
    out: Option<String>,
}

/// What a plan without a `target` chooses its tests for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlanCriterion {
    /// The least-determined input first: the tests that most lower
    /// Σ_k (relative variance of input k)⁴ over the free inputs some candidate
    /// informs — the fourth power lets the largest relative stderr dominate (a smooth
    /// minimax), while a step that helps only the others still counts (the default:
    /// a plan is for the input the data leave most open)
    #[default]
    Weakest,
    /// log det of the information (D-optimality): the volume of the joint
    /// confidence region, which a well-determined input can dominate
    DOptimal,
}

impl PlanCriterion {
    pub fn parse(s: &str) -> Option<PlanCriterion> {
        match s {
            "weakest" => Some(PlanCriterion::Weakest),
            "d-optimal" => Some(PlanCriterion::DOptimal),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            PlanCriterion::Weakest => "weakest",
            PlanCriterion::DOptimal => "d-optimal",
        }
    }
}

/// How a plan's tests are shared among an experiment's tires.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Allocation {
    /// n tests for each tire, each chosen for the information it adds (the
    /// default when no input is shared: the tires' problems are then independent,
    /// and one criterion over all would spend every test on the tire it helps most)
    PerTire,
    /// n tests over all tires by one criterion on the joint information (the
    /// default when an input is shared across tires)
    Joint,
}

impl Allocation {
    pub const NAMES: [&'static str; 2] = ["per-tire", "joint"];
    pub fn name(self) -> &'static str {
        match self {
            Allocation::PerTire => "per-tire",
            Allocation::Joint => "joint",
        }
    }
    pub fn parse(s: &str) -> Option<Allocation> {
        match s {
            "per-tire" => Some(Allocation::PerTire),
            "joint" => Some(Allocation::Joint),
            _ => None,
        }
    }
}

/// Settings of one plan: the `[plan]` table's, with the command line's over them.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSettings {
    /// Tests to choose: for each tire (per-tire) or over all (joint) [`PLAN_N_DEFAULT`]
    pub n: usize,
    /// How the tests are shared among the tires [None: per-tire unless an input is
    /// shared, then joint]
    pub allocation: Option<Allocation>,
    /// Minimise this input's variance instead of `criterion`
    pub target: Option<Param>,
    /// What the tests serve without a target [weakest]
    pub criterion: PlanCriterion,
    /// A params.toml whose sets go into plan-design.toml's `[truth]` (default: the
    /// estimate)
    pub truth_from: Option<PathBuf>,
    /// Seed of plan-design.toml [1]
    pub seed: u64,
}

impl Default for PlanSettings {
    fn default() -> Self {
        PlanSettings {
            n: PLAN_N_DEFAULT,
            allocation: None,
            target: None,
            criterion: PlanCriterion::Weakest,
            truth_from: None,
            seed: 1,
        }
    }
}

/// The `[plan]` table, paths resolved, with defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanTable {
    /// The candidate tests
    pub candidates: PathBuf,
    pub settings: PlanSettings,
    /// Report folder [the experiment's `out` + `-plan`]
    pub out: PathBuf,
}

impl PlanTable {
    /// The `[plan]` table of an experiment (None without one), over its defaults.
    pub fn read(setup: &Setup) -> Result<Option<PlanTable>, IoError> {
        let src = &setup.source;
        let Some(t) = src.parse::<WithPlan>()?.plan else {
            return Ok(None);
        };
        let d = PlanSettings::default();
        let n = match &t.n {
            None => d.n,
            Some(v) => plan_n(*v.get_ref())
                .map_err(|why| src.at_key(v, format!("plan.n = {}: {why}", v.get_ref())))?,
        };
        let target = match &t.target {
            None => None,
            Some(s) => {
                let p = Param::from_name(s.get_ref()).ok_or_else(|| {
                    src.at_key(
                        s,
                        format!("plan.target = \"{}\": unknown model input", s.get_ref()),
                    )
                })?;
                // The target's variance is a free input's: said at the key, before any fit.
                let free = setup.free_names();
                if !free.contains(&p.name()) {
                    return Err(src.at_key(
                        s,
                        format!(
                            "plan.target = \"{}\": not a free input of this experiment (free: {})",
                            s.get_ref(),
                            free.join(", ")
                        ),
                    ));
                }
                Some(p)
            }
        };
        let criterion = match &t.criterion {
            None => d.criterion,
            Some(c) => PlanCriterion::parse(c.get_ref()).ok_or_else(|| {
                src.at_key(
                    c,
                    format!(
                        "plan.criterion = \"{}\": expected \"weakest\" or \"d-optimal\"",
                        c.get_ref()
                    ),
                )
            })?,
        };
        let allocation = match &t.allocation {
            None => None,
            Some(a) => Some(Allocation::parse(a.get_ref()).ok_or_else(|| {
                src.at_key(
                    a,
                    format!(
                        "plan.allocation = \"{}\": expected \"per-tire\" or \"joint\"",
                        a.get_ref()
                    ),
                )
            })?),
        };
        // The truth file is read as plan reads it, so validate finds its errors.
        let truth_from = t.truth_from.map(|f| src.resolve(f));
        if let Some(f) = &truth_from {
            crate::io::params::read(f)?;
        }
        Ok(Some(PlanTable {
            candidates: src.resolve(&t.candidates),
            settings: PlanSettings {
                n,
                allocation,
                target,
                criterion,
                truth_from,
                seed: t.seed.unwrap_or(d.seed),
            },
            out: setup.beside_out(t.out.as_ref(), "plan"),
        }))
    }
}
