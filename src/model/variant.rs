//! The model variants (docs/model.md §3b, §10): which reading of Eq. 1 gives the
//! temperature rise, how the rig's force is observed, how the frictional heat is
//! partitioned, how Eq. 27 weights friction. The paper's reading (`point-source`,
//! `direct`, a number for β, `area`) is the default.
//!
//! References: Mousavi & Sandu (2020) Eqs. 1, 27, 31; Pacejka, *Tire and Vehicle
//! Dynamics* §3.2 (the brush model); Carslaw & Jaeger for the partition of heat
//! between two semi-infinite bodies in contact by their effusivities.

use super::materials::{IceWater, Rubber};

/// Which reading of Jaeger's Eq. 1 gives the tread's temperature rise
/// ([`super::thermal`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ThermalReading {
    /// One instantaneous point source per cell, read at the source point after the
    /// element's time in the patch (docs/model.md §3b: the paper's own reading, which
    /// reproduces its Table 2)
    #[default]
    PointSource,
    /// Eq. 1 integrated over each cell and over the dwell time in every upstream cell
    /// (docs/model.md §3a: the physically integrated reading)
    PlaneSource,
}

impl ThermalReading {
    pub const NAMES: [&'static str; 2] = ["point-source", "plane-source"];
    pub fn name(self) -> &'static str {
        match self {
            ThermalReading::PointSource => "point-source",
            ThermalReading::PlaneSource => "plane-source",
        }
    }
    pub fn parse(s: &str) -> Option<ThermalReading> {
        match s {
            "point-source" => Some(ThermalReading::PointSource),
            "plane-source" => Some(ThermalReading::PlaneSource),
            _ => None,
        }
    }
    /// The section of docs/model.md that states it.
    pub fn section(self) -> &'static str {
        match self {
            ThermalReading::PointSource => "§3b",
            ThermalReading::PlaneSource => "§3a",
        }
    }
}

/// How a rig test's longitudinal force is predicted (docs/model.md §7, §10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Observation {
    /// |F_x| = μ_total F_z, compared with the measured |F_x|: the paper's literal
    /// reading of Eq. 31, μ at every slip (highest at free rolling)
    Direct,
    /// The brush model on the measured map ([`super::brush`]), signed F_x compared
    /// with the measured signed F_x: what a rig measures (−f_rr F_z at free rolling,
    /// rising with slip), the default of experiments and synthetic designs
    #[default]
    Brush,
}

/// Where β, the share of the frictional heat that enters the tread, comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeatPartition {
    /// The input `beta` (a number, default 1: all heat into the tread)
    #[default]
    Number,
    /// β = e_r / (e_r + e_ice), e = √(k ρ c) of the tread and the ice
    Effusivity,
}

/// How Eq. 27 averages the friction of the contact cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Weighting {
    /// μ_total = A_r μ_visc + (1 − A_r) μ_dry (the paper)
    #[default]
    Area,
    /// μ_total = Σ μ_cell p / Σ p over contact cells
    Load,
}

/// The model variant of one evaluation: the four choices together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Variant {
    pub thermal: ThermalReading,
    pub observation: Observation,
    pub beta: HeatPartition,
    pub weighting: Weighting,
}

impl Observation {
    pub const NAMES: [&'static str; 2] = ["direct", "brush"];
    pub fn name(self) -> &'static str {
        match self {
            Observation::Direct => "direct",
            Observation::Brush => "brush",
        }
    }
    pub fn parse(s: &str) -> Option<Observation> {
        match s {
            "direct" => Some(Observation::Direct),
            "brush" => Some(Observation::Brush),
            _ => None,
        }
    }
}

impl Weighting {
    pub const NAMES: [&'static str; 2] = ["area", "load"];
    pub fn name(self) -> &'static str {
        match self {
            Weighting::Area => "area",
            Weighting::Load => "load",
        }
    }
    pub fn parse(s: &str) -> Option<Weighting> {
        match s {
            "area" => Some(Weighting::Area),
            "load" => Some(Weighting::Load),
            _ => None,
        }
    }
}

impl Variant {
    /// Whether the friction stage needs the friction of every cell (the brush
    /// observation or the load-weighted Eq. 27).
    pub fn needs_cells(&self) -> bool {
        self.observation == Observation::Brush || self.weighting == Weighting::Load
    }

    /// The paper's reading on every choice: the point source, the direct
    /// observation, β a number, Eq. 27 by area. Not the default since the brush
    /// observation became the default observation (a rig's force, docs/model.md §10).
    pub const PAPER: Variant = Variant {
        thermal: ThermalReading::PointSource,
        observation: Observation::Direct,
        beta: HeatPartition::Number,
        weighting: Weighting::Area,
    };

    /// Whether this is the paper's reading on every choice.
    pub fn is_paper(&self) -> bool {
        *self == Variant::PAPER
    }
}

impl Variant {
    /// The variant in a sentence for a report: "Model: thermal `point-source`
    /// (docs/model.md §3b), observation `direct`, β = 1, Eq. 27 weighting `area` (the
    /// paper's reading; docs/model.md §10)."
    pub fn sentence(&self, beta: f64) -> String {
        format!(
            "Model: thermal `{}` (docs/model.md {}), observation `{}`, β {}, Eq. 27 weighting `{}` ({}; docs/model.md §10).",
            self.thermal.name(),
            self.thermal.section(),
            self.observation.name(),
            match self.beta {
                HeatPartition::Number => format!("= {}", crate::format::written(beta)),
                HeatPartition::Effusivity => "by effusivity (e_r/(e_r + e_ice))".to_string(),
            },
            self.weighting.name(),
            if self.is_paper() {
                "the paper's reading"
            } else if *self == Variant::default() {
                "the default: the paper's friction, observed as a rig's force"
            } else {
                "a variant beyond the paper's reading"
            }
        )
    }

    /// How a force test's quantity is written in plots and tables: |F_x| under the
    /// direct observation, the signed F_x under the brush one.
    pub fn force_symbol(&self) -> &'static str {
        match self.observation {
            Observation::Direct => "|F_x|",
            Observation::Brush => "F_x",
        }
    }
}

/// β = e_r / (e_r + e_ice) with e = √(k ρ c) (docs/model.md §10): the share of heat
/// generated at the interface of two semi-infinite bodies that enters the first.
pub fn effusivity_partition(rubber: &Rubber, ice: &IceWater) -> f64 {
    let e_r = rubber.effusivity();
    let e_ice = ice.effusivity();
    e_r / (e_r + e_ice)
}

/// The model variant as `fit.json`, `simulate --json` and the sensitivity outputs
/// write it: `{"thermal": …, "observation": …, "beta": number or "effusivity",
/// "weighting": …}` (docs/model.md §3b, §10).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelRecord {
    pub thermal: String,
    pub observation: String,
    pub beta: Beta,
    pub weighting: String,
}

/// The heat partition β: a number, or `"effusivity"` when it follows the materials.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Beta {
    Number(f64),
    Rule(String),
}

impl ModelRecord {
    /// The record of `v`, with `beta` the number it uses when it takes one.
    pub fn new(v: &Variant, beta: f64) -> Self {
        ModelRecord {
            thermal: v.thermal.name().to_string(),
            observation: v.observation.name().to_string(),
            beta: match v.beta {
                HeatPartition::Number => Beta::Number(beta),
                HeatPartition::Effusivity => Beta::Rule("effusivity".to_string()),
            },
            weighting: v.weighting.name().to_string(),
        }
    }
}
