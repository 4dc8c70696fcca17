//! One forward evaluation on one map, as `atiim simulate` and the Python module's
//! `atiim.simulate` run it: the inputs resolved ([`crate::resolve`]), checked against
//! their domains, the model evaluated ([`crate::model::pipeline`]) and the averages
//! gathered into one typed record, [`SimulateRecord`], that `simulate --json` prints
//! and reads back (docs/formats.md "simulate --json").
//!
//! The caller brings the pressure map (read and rescaled as it likes) and the
//! compound; everything after that is here, so the shell and the notebook give the
//! same numbers and the same refusals.

use crate::io::compounds::TireCompound;
use crate::io::params::{self, ParamSets};
use crate::io::IoError;
use crate::model::brush::signed_force;
use crate::model::contact::{ContactPatch, PressureMap};
use crate::model::film::APPROX_I_M_LIMIT;
use crate::model::friction::FilmSolver;
use crate::model::inputs::{ModelParams, Operation, Param};
use crate::model::materials::ZERO_CELSIUS_K;
use crate::model::pipeline::{evaluate, evaluate_fields, CellFields, Outcome};
use crate::model::variant::{ModelRecord, Variant};
use crate::model::ModelError;
use crate::resolve::{Layers, Missing, Values, FLAG_INPUTS};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A params file as an evaluation takes inputs from it: its sets, and the warnings
/// of the fit that wrote it (inputs from a fit that does not describe its data
/// carry its verdict), each naming the file. Read once; a loop of evaluations
/// (the Python module's) keeps it.
#[derive(Debug, Clone)]
pub struct ParamsFile {
    pub path: PathBuf,
    pub sets: ParamSets,
    pub warnings: Vec<String>,
}

impl ParamsFile {
    pub fn read(path: &Path) -> Result<Self, IoError> {
        let sets = params::read(path)?;
        let warnings = params::fit_warnings(path)?
            .into_iter()
            .map(|w| format!("{}: {w}", path.display()))
            .collect();
        Ok(ParamsFile {
            path: path.to_path_buf(),
            sets,
            warnings,
        })
    }

    /// The tire's set, or the error naming the file.
    pub fn tire(&self, tire: &str) -> Result<&Values, IoError> {
        self.sets
            .get(tire)
            .ok_or_else(|| IoError::in_file(&self.path, format!("has no [tire.{tire}] table")))
    }
}

/// The inputs a caller gives by name, in the order [`given`] takes them: f, d,
/// gradz, l, mu_s, beta, then the brush observation's k_t and f_rr.
pub const GIVEN: [Param; 8] = [
    FLAG_INPUTS[0],
    FLAG_INPUTS[1],
    FLAG_INPUTS[2],
    FLAG_INPUTS[3],
    FLAG_INPUTS[4],
    FLAG_INPUTS[5],
    Param::KT,
    Param::FRr,
];

/// The given inputs (flags, keyword arguments) in [`GIVEN`]'s order, the absent
/// ones left out.
pub fn given(values: [Option<f64>; 8]) -> Values {
    GIVEN
        .into_iter()
        .zip(values)
        .filter_map(|(p, v)| Some((p, v?)))
        .collect()
}

/// What one evaluation needs besides the map and the compound.
#[derive(Debug, Clone)]
pub struct Request<'a> {
    /// The tire's name (in messages and the record).
    pub tire: &'a str,
    /// Carriage speed V, m/s.
    pub speed_mps: f64,
    /// Signed slip ratio (Eq. 30: traction > 0, braking < 0).
    pub slip: f64,
    /// Ice temperature, °C.
    pub ice_temp_c: f64,
    /// Tread temperature, °C (the ice temperature when absent).
    pub tire_temp_c: Option<f64>,
    /// Extra contact threshold, Pa: cells at or below it are not in contact.
    pub threshold_pa: f64,
    /// Inputs given by the caller (flags, keyword arguments): the top layer.
    pub given: Values,
    /// The tire's identified inputs from a params file: the next layer.
    pub params: Option<&'a Values>,
    pub variant: Variant,
    pub film: FilmSolver,
    /// Also compute every cell field (for `--out` and the Python arrays).
    pub fields: bool,
    /// What the map is, for messages ("simulate map.txt").
    pub context: String,
}

/// Why an evaluation was refused; each message names the input as the command
/// line spells it (`--speed`, `--f`).
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error("input `{name}` is not given: pass --{flag} or put it in --params or the compound's [roughness]", name = .0.name(), flag = .0.name().replace('_', "-"))]
    Missing(Param),
    /// `value` as the user would write it ([`crate::format::written`]: one line)
    #[error("--{flag} {value}: {why}")]
    Domain {
        flag: String,
        value: String,
        why: String,
    },
    #[error("{context}: {source}")]
    Model { context: String, source: ModelError },
    #[error("{context}: the model gives {output} = {value} at f = {f:e}, d = {d:e}, gradz = {gradz:e}, l = {l:e}, --speed {speed}, --slip {slip}: these inputs are outside the range where its numbers are finite")]
    NotFinite {
        context: String,
        output: &'static str,
        value: f64,
        f: f64,
        d: f64,
        gradz: f64,
        l: f64,
        speed: f64,
        slip: f64,
    },
}

/// One evaluation: the record, and the cell fields when asked for.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub record: SimulateRecord,
    pub fields: Option<CellFields>,
    /// Cell spacing across and along the map, m.
    pub dx: f64,
    pub dy: f64,
}

/// The averages of one evaluation as `simulate --json` writes them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulateRecord {
    /// Mean viscous friction over wet cells (null without wet cells).
    pub mu_visc: Option<f64>,
    /// Dry friction (null without dry cells).
    pub mu_dry: Option<f64>,
    pub mu_total: f64,
    /// A_r = A_wet / A (Eq. 28).
    pub wet_fraction: f64,
    pub contact_area_m2: f64,
    pub wet_area_m2: f64,
    #[serde(rename = "dT_wet_C")]
    pub dt_wet_c: Option<f64>,
    #[serde(rename = "dT_dry_C")]
    pub dt_dry_c: Option<f64>,
    #[serde(rename = "dT_mean_C")]
    pub dt_mean_c: f64,
    #[serde(rename = "load_from_map_N")]
    pub load_from_map_n: f64,
    pub n_contact_cells: usize,
    pub n_wet_cells: usize,
    /// Wet cells by the closed form's regime at their centre.
    pub film_regime_counts: RegimeCounts,
    pub max_melting_index: Option<f64>,
    pub sliding_speed_mps: f64,
    pub tread_speed_mps: f64,
    pub film_solver: String,
    pub model: ModelRecord,
    /// The β the evaluation used (the number, or the effusivity ratio).
    pub beta_used: f64,
    /// F_brush under the brush observation, N (null under the direct one).
    #[serde(rename = "brush_force_N")]
    pub brush_force_n: Option<f64>,
    /// sign(s)·F_brush, N.
    #[serde(rename = "fx_brush_N")]
    pub fx_brush_n: Option<f64>,
    pub tire: String,
    pub inputs: SimulateInputs,
    /// Where each input came from: `flag`, `params`, `compound`, `default`, …
    pub input_sources: BTreeMap<String, String>,
    pub warnings: Vec<String>,
}

/// Wet cells per film regime (docs/model.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegimeCounts {
    #[serde(rename = "1")]
    pub one: usize,
    #[serde(rename = "2")]
    pub two: usize,
    #[serde(rename = "3")]
    pub three: usize,
}

/// Every input of the evaluation, SI but for the temperatures (°C).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulateInputs {
    pub f: f64,
    pub d: f64,
    pub gradz: f64,
    pub l: f64,
    pub mu_s: f64,
    pub beta: f64,
    pub nu: f64,
    #[serde(rename = "E")]
    pub e: f64,
    pub c_p: f64,
    pub rho_r: f64,
    pub k_r: f64,
    pub k_t: f64,
    pub f_rr: f64,
    pub speed_mps: f64,
    pub slip: f64,
    #[serde(rename = "ice_temp_C")]
    pub ice_temp_c: f64,
    #[serde(rename = "tire_temp_C")]
    pub tire_temp_c: f64,
}

/// The evaluation of `map` for the compound `tc` under `req`; `warnings` (the map
/// reader's, say) go into the record after the compound's and the solver's.
pub fn run(
    map: &PressureMap,
    tc: &TireCompound,
    req: &Request,
    mut warnings: Vec<String>,
) -> Result<Simulation, SimulateError> {
    let tire_temp_c = req.tire_temp_c.unwrap_or(req.ice_temp_c);
    check_domains(req)?;
    let (rubber, w) = tc.compound.at(tire_temp_c + ZERO_CELSIUS_K);
    warnings.extend(w);
    let layers = Layers {
        flags: req.given.clone(),
        params: req.params,
        variant: req.variant,
        ..Layers::default()
    };
    let resolved = layers
        .resolve(tc, rubber)
        .map_err(|Missing(p)| SimulateError::Missing(p))?;
    let params = resolved.params;
    let op = Operation::from_celsius(req.speed_mps, req.slip, req.ice_temp_c);
    let model_err = |source| SimulateError::Model {
        context: format!("{} (tire {})", req.context, req.tire),
        source,
    };
    let patch = ContactPatch::new(map, req.threshold_pa).map_err(model_err)?;
    let (out, fields) = if req.fields {
        let (o, f) = evaluate_fields(&patch, &op, &params, &req.film).map_err(model_err)?;
        (o, Some(f))
    } else {
        let o = evaluate(&patch, &op, &params, &req.film).map_err(model_err)?;
        (o, None)
    };
    if req.film == FilmSolver::Approx {
        if let Some(m) = out.max_i_m.filter(|m| *m > APPROX_I_M_LIMIT) {
            warnings.push(format!(
                "wet cells reach I_m = {m:.3} > {APPROX_I_M_LIMIT}, beyond the range where the \
                 closed-form film follows Eq. 10 closely (docs/model.md §5): --film ode is the reference"
            ));
        }
    }
    check_finite(req, &out, &params)?;
    let input_sources = resolved
        .sources
        .iter()
        .map(|(p, s)| (p.name().to_string(), s.name().to_string()))
        .collect();
    let record = SimulateRecord::new(req, tire_temp_c, &out, &params, input_sources, warnings);
    Ok(Simulation {
        record,
        fields,
        dx: patch.dx,
        dy: patch.dy,
    })
}

impl SimulateRecord {
    fn new(
        req: &Request,
        tire_temp_c: f64,
        o: &Outcome,
        p: &ModelParams,
        input_sources: BTreeMap<String, String>,
        warnings: Vec<String>,
    ) -> Self {
        SimulateRecord {
            mu_visc: o.mu_visc,
            mu_dry: o.mu_dry,
            mu_total: o.mu_total,
            wet_fraction: o.wet_fraction,
            contact_area_m2: o.contact_area_m2,
            wet_area_m2: o.wet_area_m2,
            dt_wet_c: o.dt_wet,
            dt_dry_c: o.dt_dry,
            dt_mean_c: o.dt_mean,
            load_from_map_n: o.load_from_map_n,
            n_contact_cells: o.n_contact,
            n_wet_cells: o.n_wet,
            film_regime_counts: RegimeCounts {
                one: o.regime_counts[0],
                two: o.regime_counts[1],
                three: o.regime_counts[2],
            },
            max_melting_index: o.max_i_m,
            sliding_speed_mps: o.kinematics.v_s,
            tread_speed_mps: o.kinematics.v_t,
            film_solver: req.film.name().to_string(),
            model: ModelRecord::new(&p.variant, p.beta),
            beta_used: p.heat_partition(),
            brush_force_n: o.brush_force,
            fx_brush_n: o
                .brush_force
                .map(|f| signed_force(req.slip, f, false, p.f_rr, 0.0)),
            tire: req.tire.to_string(),
            inputs: SimulateInputs {
                f: p.f,
                d: p.d,
                gradz: p.gradz,
                l: p.l,
                mu_s: p.mu_s,
                beta: p.beta,
                nu: p.rubber.poisson,
                e: p.rubber.youngs_modulus,
                c_p: p.rubber.specific_heat,
                rho_r: p.rubber.density,
                k_r: p.rubber.conductivity,
                k_t: p.k_t,
                f_rr: p.f_rr,
                speed_mps: req.speed_mps,
                slip: req.slip,
                ice_temp_c: req.ice_temp_c,
                tire_temp_c,
            },
            input_sources,
            warnings,
        }
    }
}

/// A number that is not finite never reaches the JSON (where it would be null) or
/// the pictures: it is an error that names the output and the inputs.
fn check_finite(req: &Request, out: &Outcome, p: &ModelParams) -> Result<(), SimulateError> {
    let outputs = [
        ("mu_total", Some(out.mu_total)),
        ("mu_visc", out.mu_visc),
        ("mu_dry", out.mu_dry),
        ("wet_fraction", Some(out.wet_fraction)),
        ("dT_mean_C", Some(out.dt_mean)),
        ("dT_wet_C", out.dt_wet),
        ("dT_dry_C", out.dt_dry),
    ];
    match outputs
        .iter()
        .find_map(|&(n, v)| v.filter(|v| !v.is_finite()).map(|v| (n, v)))
    {
        None => Ok(()),
        Some((output, value)) => Err(SimulateError::NotFinite {
            context: format!("{} (tire {})", req.context, req.tire),
            output,
            value,
            f: p.f,
            d: p.d,
            gradz: p.gradz,
            l: p.l,
            speed: req.speed_mps,
            slip: req.slip,
        }),
    }
}

/// Every number of the request checked against its domain, the message naming the
/// flag.
fn check_domains(req: &Request) -> Result<(), SimulateError> {
    let bad = |flag: &str, value: f64, why: &str| {
        Err(SimulateError::Domain {
            flag: flag.to_string(),
            value: crate::format::written(value),
            why: why.to_string(),
        })
    };
    // the domain tests.csv and predict take (io::checks::plausibility)
    if !(req.speed_mps > 0.0 && req.speed_mps <= crate::io::checks::plausibility::MAX_SPEED_MPS) {
        return bad(
            "speed",
            req.speed_mps,
            "the speed must be > 0 and at most 100 m/s (360 km/h), as tests.csv and predict take it (m/s: km/h ÷ 3.6)",
        );
    }
    if !(req.slip.is_finite() && req.slip > -1.0 && req.slip <= 1.0) {
        return bad("slip", req.slip, "the slip ratio must be in (−1, 1]");
    }
    // The temperatures campaigns and candidates take (io::checks::plausibility).
    let (lo, hi) = crate::io::checks::plausibility::ICE_TEMP_DOMAIN_C;
    if !(req.ice_temp_c > lo && req.ice_temp_c < hi) {
        return bad(
            "ice-temp",
            req.ice_temp_c,
            "the model needs ice below 0 °C and above −41 °C (Eq. 18)",
        );
    }
    let (lo, hi) = crate::io::checks::plausibility::TIRE_TEMP_LIMITS_C;
    if let Some(v) = req.tire_temp_c.filter(|v| !(*v >= lo && *v <= hi)) {
        return bad(
            "tire-temp",
            v,
            &format!("a tread temperature must lie in [{lo}, {hi}] °C"),
        );
    }
    if !(req.threshold_pa.is_finite() && req.threshold_pa >= 0.0) {
        return bad(
            "threshold-kpa",
            crate::units::to_kpa(req.threshold_pa),
            "must be finite and ≥ 0",
        );
    }
    for (&p, &v) in &req.given {
        if let Err(why) = crate::io::checks::value(p, v) {
            return bad(&p.name().replace('_', "-"), v, &why);
        }
    }
    Ok(())
}
