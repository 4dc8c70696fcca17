//! Writes a design file that [`super::campaign::synthesize`] reads: `atiim plan`
//! turns its chosen tests into one (`plan-design.toml`).

use super::campaign::{ConditionToml, NoiseToml};
use crate::io::campaign::LeadingEdge;
use crate::io::params::ParamSets;
use crate::io::toml_key;
use crate::model::variant::{HeatPartition, Variant};
use std::fmt::Write as _;

/// Everything a design file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Comment lines written at the top (without `#`)
    pub header: Vec<String>,
    pub name: String,
    pub description: String,
    /// The campaign folder, relative to the design file
    pub out: String,
    /// compounds.toml, relative to the design file
    pub compounds: String,
    pub seed: u64,
    pub leading_edge: LeadingEdge,
    pub free_rolling_slip: f64,
    pub mu_s: f64,
    /// β where the variant takes a number
    pub beta: f64,
    /// The model variant the campaign is generated with (`[model]` observation,
    /// beta = "effusivity", weighting)
    pub variant: Variant,
    pub noise: NoiseToml,
    /// `[truth.TIRE]`, SI by bare input names
    pub truth: ParamSets,
    pub conditions: Vec<ConditionToml>,
}

fn num(v: f64) -> String {
    toml::Value::Float(v).to_string()
}

fn string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn list<T>(xs: &[T], f: impl Fn(&T) -> String) -> String {
    let items: Vec<String> = xs.iter().map(f).collect();
    format!("[{}]", items.join(", "))
}

impl Design {
    /// The design as TOML (numbers round-trip exactly).
    pub fn to_toml(&self) -> String {
        let mut s = String::new();
        for l in &self.header {
            let _ = writeln!(s, "# {l}");
        }
        let _ = writeln!(s, "name = {}", string(&self.name));
        let _ = writeln!(s, "description = {}", string(&self.description));
        let _ = writeln!(s, "out = {}", string(&self.out));
        let _ = writeln!(s, "compounds = {}", string(&self.compounds));
        let _ = writeln!(s, "seed = {}", self.seed);
        let _ = writeln!(s, "leading_edge = \"{}\"", self.leading_edge.name());
        let _ = writeln!(s, "free_rolling_slip = {}", num(self.free_rolling_slip));
        let beta = match self.variant.beta {
            HeatPartition::Number => num(self.beta),
            HeatPartition::Effusivity => string("effusivity"),
        };
        let _ = writeln!(
            s,
            "\n[model]\nthermal = \"{}\"\nmu_s = {}\nbeta = {beta}\nobservation = \"{}\"\nweighting = \"{}\"",
            self.variant.thermal.name(),
            num(self.mu_s),
            self.variant.observation.name(),
            self.variant.weighting.name()
        );
        let n = &self.noise;
        let _ = writeln!(
            s,
            "\n[noise]\nfx_sigma_rel = {}\ndT_sigma_C = {}\nmap_noise_rel = {}\nmap_threshold_kPa = {}\nsaturation_kPa = {}",
            num(n.fx_sigma_rel),
            num(n.dT_sigma_C),
            num(n.map_noise_rel),
            num(n.map_threshold_kPa),
            num(n.saturation_kPa)
        );
        for (tire, set) in &self.truth {
            let _ = writeln!(s, "\n[truth.{}]", toml_key(tire));
            for (p, v) in set {
                let _ = writeln!(s, "{} = {}", p.name(), num(*v));
            }
        }
        for c in &self.conditions {
            let _ = writeln!(s, "\n[[conditions]]");
            let _ = writeln!(s, "label = {}", string(&c.label));
            let _ = writeln!(s, "tires = {}", list(&c.tires, |t| string(t)));
            let _ = writeln!(s, "load_N = {}", num(c.load_N));
            let _ = writeln!(s, "inflation_kPa = {}", num(c.inflation_kPa));
            let _ = writeln!(s, "tire_temp_C = {}", num(c.tire_temp_C));
            let _ = writeln!(s, "ice_temp_C = {}", num(c.ice_temp_C));
            let _ = writeln!(s, "speeds_mps = {}", list(&c.speeds_mps, |v| num(*v)));
            let _ = writeln!(s, "slips = {}", list(&c.slips, |v| num(*v)));
            let _ = writeln!(s, "modes = {}", list(&c.modes, |m| string(m)));
            let _ = writeln!(s, "thermocouple = {}", c.thermocouple);
        }
        s
    }
}
