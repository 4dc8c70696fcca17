//! Where every model input's value comes from: one resolution, used by `simulate`,
//! `fit`, `sensitivity`, `synth` and `paper-table2`.
//!
//! An input takes the first value found in this order (highest precedence first):
//!
//! | layer | what it is |
//! |---|---|
//! | [`Source::Flag`] | a command-line flag (`simulate --f`, `paper-table2 --d`) |
//! | [`Source::Params`] | a params file given for this run (`simulate --params`), the tire's table |
//! | [`Source::Fixed`] | the experiment's `fixed = "FILE"`, the tire's table (held in a fit) |
//! | [`Source::Experiment`] | the experiment's own values: `[parameters.X] init`, `[model] mu_s`/`beta`, a synthetic design's `[truth]` |
//! | [`Source::Compound`] | the compound table: its `[roughness]` and, for rubber inputs, its spline at the tread temperature |
//! | [`Source::Default`] | the defaults of [`defaults`] (∇z, l, μ_s, β, k_t, f_rr); in a fit also the start defaults of f and d |
//!
//! The model variant (docs/model.md §10) is not a layer: it is the experiment's (or
//! the design's, or a flag's) [`Layers::variant`], set on every resolved input set.
//!
//! An input found nowhere is an error naming it. The module sits between the file
//! readers ([`crate::io`]) and the calibration: [`prepare_tire`] turns a campaign's
//! tests of one tire into [`PreparedTest`]s, each with its resolved inputs.

use crate::io::campaign::{Campaign, Mode};
use crate::io::compounds::TireCompound;
use crate::io::IoError;
use crate::model::contact::ContactPatch;
use crate::model::inputs::{defaults, ModelParams, Operation, Param};
use crate::model::materials::{IceWater, Rubber, ZERO_CELSIUS_K};
use crate::model::pipeline::ThermalStage;
use crate::model::variant::Variant;
use crate::model::ModelError;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Which layer an input's value came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Source {
    Flag,
    Params,
    Fixed,
    Experiment,
    Compound,
    Default,
}

impl Source {
    /// The name written in `simulate --json`'s `input_sources`.
    pub fn name(self) -> &'static str {
        match self {
            Source::Flag => "flag",
            Source::Params => "params",
            Source::Fixed => "fixed",
            Source::Experiment => "experiment",
            Source::Compound => "compound",
            Source::Default => "default",
        }
    }
    /// The layer in words, for reports.
    pub fn describe(self) -> &'static str {
        match self {
            Source::Flag => "a command-line flag",
            Source::Params => "the params file",
            Source::Fixed => "the experiment's fixed file",
            Source::Experiment => "the experiment",
            Source::Compound => "the compound table",
            Source::Default => "the model's default",
        }
    }
}

/// The inputs `simulate` and `paper-table2` take as flags (`--f`, `--d`, `--gradz`,
/// `--l`, `--mu-s`, `--beta`), in that order: the first six of [`Param::ALL`].
pub const FLAG_INPUTS: [Param; 6] = {
    let a = Param::ALL;
    [a[0], a[1], a[2], a[3], a[4], a[5]]
};

/// A set of input values by name (one layer).
pub type Values = BTreeMap<Param, f64>;

/// The layers above the compound table, highest first; an absent layer is empty.
#[derive(Debug, Clone, Default)]
pub struct Layers<'a> {
    pub flags: Values,
    pub params: Option<&'a Values>,
    pub fixed: Option<&'a Values>,
    pub experiment: Values,
    /// Fall back on the fit's start defaults of f and d (a fit needs a start; a
    /// forward evaluation needs a value the user chose)
    pub fit_starts: bool,
    /// The model variant of the evaluations (default: the paper's reading)
    pub variant: Variant,
}

/// Start of f and d in a fit when nothing else gives one.
pub mod fit_start {
    pub const F: f64 = 0.1;
    pub const D_M: f64 = 1e-3;
}

/// Every input of one evaluation, and where each came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    pub params: ModelParams,
    pub sources: BTreeMap<Param, Source>,
}

/// An input that no layer gives.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("input `{}` is not given by any of flag, params file, experiment, compound table or default", .0.name())]
pub struct Missing(pub Param);

impl<'a> Layers<'a> {
    /// The value and source of `p` for a tire with compound `tc`, whose rubber at the
    /// tread temperature is `rubber`.
    pub fn value(
        &self,
        p: Param,
        tc: &TireCompound,
        rubber: &Rubber,
    ) -> Result<(f64, Source), Missing> {
        let r = &tc.roughness;
        let compound = match p {
            Param::F => r.f,
            Param::D => r.d,
            Param::Gradz => r.gradz,
            Param::L => r.l,
            _ if p.is_rubber() => Some(p.get(&placeholder(*rubber))),
            _ => None,
        };
        let default = match p {
            Param::Gradz => Some(defaults::GRADZ),
            Param::L => Some(defaults::L_M),
            Param::MuS => Some(defaults::MU_S),
            Param::Beta => Some(defaults::BETA),
            Param::KT => Some(defaults::K_T),
            Param::FRr => Some(defaults::F_RR),
            Param::F if self.fit_starts => Some(fit_start::F),
            Param::D if self.fit_starts => Some(fit_start::D_M),
            _ => None,
        };
        let layer = |v: Option<&Values>| v.and_then(|m| m.get(&p).copied());
        layer(Some(&self.flags))
            .map(|v| (v, Source::Flag))
            .or_else(|| layer(self.params).map(|v| (v, Source::Params)))
            .or_else(|| layer(self.fixed).map(|v| (v, Source::Fixed)))
            .or_else(|| layer(Some(&self.experiment)).map(|v| (v, Source::Experiment)))
            .or_else(|| compound.map(|v| (v, Source::Compound)))
            .or_else(|| default.map(|v| (v, Source::Default)))
            .ok_or(Missing(p))
    }

    /// Every input, resolved for a tire with compound `tc` at tread rubber `rubber`.
    pub fn resolve(&self, tc: &TireCompound, rubber: Rubber) -> Result<Resolved, Missing> {
        let mut params = placeholder(rubber);
        params.variant = self.variant;
        let mut sources = BTreeMap::new();
        for p in Param::ALL {
            let (v, s) = self.value(p, tc, &rubber)?;
            p.set(&mut params, v);
            sources.insert(p, s);
        }
        Ok(Resolved { params, sources })
    }
}

/// Inputs with the given rubber and zeros elsewhere, to be overwritten.
fn placeholder(rubber: Rubber) -> ModelParams {
    ModelParams {
        rubber,
        ice: IceWater::default(),
        f: 0.0,
        d: 0.0,
        gradz: 0.0,
        l: 0.0,
        mu_s: 0.0,
        beta: 0.0,
        k_t: 0.0,
        f_rr: 0.0,
        variant: Variant::default(),
    }
}

/// One prepared test: its contact patch, operation, measurements and resolved inputs.
#[derive(Debug, Clone)]
pub struct PreparedTest {
    pub id: String,
    pub mode: Mode,
    /// Shared by every test on the same map
    pub patch: Arc<ContactPatch>,
    pub op: Operation,
    /// Ice temperature as the campaign gives it, °C
    pub ice_temp_c: f64,
    /// Every input of this test (rubber at its tread temperature), free ones at
    /// their start
    pub inputs: ModelParams,
    /// F_z, N
    pub load: f64,
    /// |F_x| measured, N
    pub fx_abs: f64,
    /// F_x measured with its sign as the campaign gives it (Eq. 30 convention), N
    pub fx: f64,
    pub fx_sigma: f64,
    /// Thermocouple (ΔT̄, σ_T), K
    pub dt_meas: Option<(f64, f64)>,
    /// The temperature stage, when no free input enters it
    pub thermal: Option<ThermalStage>,
}

/// What can stop the preparation of a tire's tests.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("test {test}: {source}")]
    Model { test: String, source: ModelError },
    #[error("tire {tire}: {source}")]
    Missing { tire: String, source: Missing },
}

/// The campaigns' tests of `tire`, prepared, with inputs resolved through `layers`
/// (each campaign's compound for the tire, its rubber at each test's tread
/// temperature), in the campaigns' order.
pub fn prepare_tire(
    camps: &[Campaign],
    tire: &str,
    layers: &Layers,
) -> Result<Vec<PreparedTest>, PrepareError> {
    let mut tests = Vec::new();
    for camp in camps {
        let mut of_tire = camp.tests.iter().filter(|t| t.tire == tire).peekable();
        if of_tire.peek().is_none() {
            continue;
        }
        let tc = camp.compounds.tire(tire, &camp.meta.compounds)?;
        // Tests that share a map share one read of it and one contact patch.
        let mut patches: BTreeMap<&std::path::Path, Arc<ContactPatch>> = BTreeMap::new();
        for t in of_tire {
            let patch = match patches.get(t.map.as_path()) {
                Some(p) => p.clone(),
                None => {
                    let map = camp.map(t)?;
                    let p = Arc::new(ContactPatch::new(&map, 0.0).map_err(|source| {
                        PrepareError::Model {
                            test: t.id.clone(),
                            source,
                        }
                    })?);
                    patches.insert(&t.map, p.clone());
                    p
                }
            };
            let (rubber, _) = tc.compound.at(crate::units::from_celsius(t.tire_temp_c));
            let inputs = layers
                .resolve(tc, rubber)
                .map_err(|source| PrepareError::Missing {
                    tire: tire.to_string(),
                    source,
                })?
                .params;
            tests.push(PreparedTest {
                id: t.id.clone(),
                mode: t.mode,
                patch,
                op: Operation::from_celsius(t.speed, t.slip, t.ice_temp_c),
                ice_temp_c: t.ice_temp_c,
                inputs,
                load: t.load,
                fx_abs: t.fx.abs(),
                fx: t.fx,
                fx_sigma: t.fx_sigma,
                dt_meas: t.dt_meas,
                thermal: None,
            });
        }
    }
    Ok(tests)
}

/// Which layer each input of `tire` comes from (the first campaign holding the
/// tire decides; the layer does not depend on a test's temperature).
pub fn sources_for_tire(
    camps: &[Campaign],
    tire: &str,
    layers: &Layers,
) -> Result<BTreeMap<Param, Source>, PrepareError> {
    let Some(camp) = camps
        .iter()
        .find(|c| c.tests.iter().any(|t| t.tire == tire))
    else {
        return Ok(BTreeMap::new());
    };
    let tc = camp.compounds.tire(tire, &camp.meta.compounds)?;
    let (rubber, _) = tc.compound.at(ZERO_CELSIUS_K);
    let r = layers
        .resolve(tc, rubber)
        .map_err(|source| PrepareError::Missing {
            tire: tire.to_string(),
            source,
        })?;
    Ok(r.sources)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn each_layer_wins_over_the_ones_below() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/materials/compounds.toml");
        let compounds = crate::io::compounds::read(&path).unwrap();
        let tc = compounds.tire("B", &path).unwrap();
        let (rubber, _) = tc.compound.at(ZERO_CELSIUS_K - 1.0);
        let p = Param::Gradz;
        // The compound gives ∇z = 0.35; each layer gets a distinct value.
        let (flag, params, fixed, exp) = (
            Values::from([(p, 0.1)]),
            Values::from([(p, 0.2)]),
            Values::from([(p, 0.3)]),
            Values::from([(p, 0.4)]),
        );
        let mut l = Layers {
            flags: flag,
            params: Some(&params),
            fixed: Some(&fixed),
            experiment: exp,
            fit_starts: false,
            variant: Variant::default(),
        };
        let got = |l: &Layers| l.value(p, tc, &rubber).unwrap();
        assert_eq!(got(&l), (0.1, Source::Flag));
        l.flags.clear();
        assert_eq!(got(&l), (0.2, Source::Params));
        l.params = None;
        assert_eq!(got(&l), (0.3, Source::Fixed));
        l.fixed = None;
        assert_eq!(got(&l), (0.4, Source::Experiment));
        l.experiment.clear();
        assert_eq!(got(&l), (0.35, Source::Compound));
        assert_eq!(
            l.value(Param::MuS, tc, &rubber),
            Ok((defaults::MU_S, Source::Default))
        );
        // Rubber inputs come from the spline at the tread temperature.
        assert_eq!(
            l.value(Param::YoungsModulus, tc, &rubber),
            Ok((rubber.youngs_modulus, Source::Compound))
        );
        // f has no default outside a fit, and its start default inside one.
        assert_eq!(l.value(Param::F, tc, &rubber), Err(Missing(Param::F)));
        l.fit_starts = true;
        assert_eq!(
            l.value(Param::F, tc, &rubber),
            Ok((fit_start::F, Source::Default))
        );
    }
}
