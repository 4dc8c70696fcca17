//! `atiim simulate`: the forward model on one map (docs/formats.md).
//!
//! Each input comes from its flag, else `--params`, else the compound (its
//! `[roughness]`, its rubber spline), else the default, else it is an error that
//! names it (one resolution for every command: [`crate::resolve`]).

use super::CliError;
use crate::io::tekscan::{self, FrameChoice};
use crate::io::{compounds, params, IoError};
use crate::model::brush::signed_force;
use crate::model::contact::{ContactPatch, PressureMap};
use crate::model::film::APPROX_I_M_LIMIT;
use crate::model::friction::FilmSolver;
use crate::model::inputs::{ModelParams, Operation, Param};
use crate::model::materials::ZERO_CELSIUS_K;
use crate::model::pipeline::{evaluate, evaluate_fields, Outcome};
use crate::model::variant::{HeatPartition, Observation, ThermalReading, Variant, Weighting};
use crate::report::fields::write_fields;
use crate::resolve::{Layers, Missing, Values, FLAG_INPUTS};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, ValueEnum};
use serde_json::json;
use std::path::PathBuf;

/// `--film NAME`: one of [`FilmSolver::NAMES`].
fn film_arg() -> impl TypedValueParser<Value = FilmSolver> {
    PossibleValuesParser::new(FilmSolver::NAMES).try_map(|s: String| {
        FilmSolver::parse(&s).ok_or_else(|| format!("unknown film solver `{s}`"))
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum LeadingEdge {
    FirstRow,
    LastRow,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Tekscan ASCII export of the contact pressure
    #[arg(long)]
    pub map: PathBuf,
    /// compounds.toml
    #[arg(long)]
    pub compounds: PathBuf,
    /// Tire name in the compounds file
    #[arg(long)]
    pub tire: String,
    /// Carriage speed V (m/s)
    #[arg(long, allow_hyphen_values = true)]
    pub speed: f64,
    /// Signed slip ratio (Eq. 30: traction > 0, braking < 0)
    #[arg(long, allow_hyphen_values = true)]
    pub slip: f64,
    /// Ice temperature (°C)
    #[arg(long, allow_hyphen_values = true)]
    pub ice_temp: f64,
    /// Tread temperature (°C); defaults to the ice temperature
    #[arg(long, allow_hyphen_values = true)]
    pub tire_temp: Option<f64>,
    /// Normal load F_z (N): checked against Σ p·A
    #[arg(long, allow_hyphen_values = true)]
    pub load: Option<f64>,
    /// Rescale the map so that Σ p·A equals --load
    #[arg(long, requires = "load")]
    pub scale_to_load: bool,
    /// Use the frame labelled `Frame K` instead of the mean of all frames
    #[arg(long, allow_hyphen_values = true)]
    pub frame: Option<i64>,
    /// Extra contact threshold (kPa): cells at or below it are not in contact
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    pub threshold_kpa: f64,
    /// params.toml with identified inputs per tire
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Quasi-liquid-layer factor f (–)
    #[arg(long, allow_hyphen_values = true)]
    pub f: Option<f64>,
    /// Penetration depth d (m)
    #[arg(long, allow_hyphen_values = true)]
    pub d: Option<f64>,
    /// rms gradient ∇z (–)
    #[arg(long, allow_hyphen_values = true)]
    pub gradz: Option<f64>,
    /// Roughness length l (m)
    #[arg(long, allow_hyphen_values = true)]
    pub l: Option<f64>,
    /// Static friction used as heat-source coefficient μ_s (–)
    #[arg(long, allow_hyphen_values = true)]
    pub mu_s: Option<f64>,
    /// Fraction β of frictional heat entering the tread (–)
    #[arg(long, allow_hyphen_values = true)]
    pub beta: Option<f64>,
    /// β by effusivity, e_r/(e_r + e_ice), instead of a number (docs/model.md §10)
    #[arg(long, conflicts_with = "beta")]
    pub beta_effusivity: bool,
    /// Reading of Eq. 1: point-source (the paper's, docs/model.md §3b) or plane-source (§3)
    #[arg(long, value_parser = ["point-source", "plane-source"], default_value = "point-source")]
    pub thermal: String,
    /// Observation of the rig force: direct (|F_x| = μ_total F_z) or brush (docs/model.md §10)
    #[arg(long, value_parser = ["direct", "brush"], default_value = "direct")]
    pub observation: String,
    /// Eq. 27 weighting: area (the paper) or load (Σ μ_cell p / Σ p)
    #[arg(long, value_parser = ["area", "load"], default_value = "area")]
    pub weighting: String,
    /// Tread shear stiffness k_t of the brush observation (N/m³; default 3e7, a stated default)
    #[arg(long, allow_hyphen_values = true)]
    pub k_t: Option<f64>,
    /// Rolling-resistance coefficient f_rr of the brush observation (–; default 0.01)
    #[arg(long, allow_hyphen_values = true)]
    pub f_rr: Option<f64>,
    /// Film solver
    #[arg(long, value_parser = film_arg(), default_value = "approx")]
    pub film: FilmSolver,
    /// Row order of the map along rolling
    #[arg(long, value_enum, default_value_t = LeadingEdge::FirstRow)]
    pub leading_edge: LeadingEdge,
    /// Print the averages as one JSON object
    #[arg(long)]
    pub json: bool,
    /// Write every cell field (CSV) and a picture of each (SVG) into this folder
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `atiim simulate`: the forward model on one map, its averages printed (and its
/// cell fields written with `--out`).
pub fn run(a: &SimulateArgs) -> Result<(), CliError> {
    let mut warnings: Vec<String> = Vec::new();
    let map = read_map(a, &mut warnings)?;
    let compounds = compounds::read(&a.compounds)?;
    let tire = compounds.tire(&a.tire, &a.compounds)?;
    let tire_temp_c = a.tire_temp.unwrap_or(a.ice_temp);
    let (rubber, w) = tire.compound.at(tire_temp_c + ZERO_CELSIUS_K);
    warnings.extend(w);
    let from_params =
        match &a.params {
            None => None,
            Some(p) => {
                let sets = params::read(p)?;
                Some(sets.get(&a.tire).cloned().ok_or_else(|| {
                    IoError::in_file(p, format!("has no [tire.{}] table", a.tire))
                })?)
            }
        };
    let flags: Values = FLAG_INPUTS
        .into_iter()
        .chain([Param::KT, Param::FRr])
        .zip([a.f, a.d, a.gradz, a.l, a.mu_s, a.beta, a.k_t, a.f_rr])
        .filter_map(|(p, v)| Some((p, v?)))
        .collect();
    let layers = Layers {
        flags,
        params: from_params.as_ref(),
        variant: variant(a),
        ..Layers::default()
    };
    let resolved = layers.resolve(tire, rubber).map_err(|Missing(p)| {
        CliError::Input(format!(
            "input `{name}` is not given: pass --{flag} or put it in --params or the compound's [roughness]",
            name = p.name(),
            flag = p.name().replace('_', "-")
        ))
    })?;
    let params = resolved.params;
    check_flags(a)?;
    let op = Operation::from_celsius(a.speed, a.slip, a.ice_temp);
    let solver = a.film;
    let model_err = |source| CliError::Model {
        context: format!("simulate {} (tire {})", a.map.display(), a.tire),
        source,
    };
    let patch =
        ContactPatch::new(&map, crate::units::from_kpa(a.threshold_kpa)).map_err(model_err)?;
    let (out, fields) = if a.out.is_some() {
        let (o, f) = evaluate_fields(&patch, &op, &params, &solver).map_err(model_err)?;
        (o, Some(f))
    } else {
        (
            evaluate(&patch, &op, &params, &solver).map_err(model_err)?,
            None,
        )
    };
    if a.film == FilmSolver::Approx {
        if let Some(m) = out.max_i_m.filter(|m| *m > APPROX_I_M_LIMIT) {
            warnings.push(format!(
                "wet cells reach I_m = {m:.3} > {APPROX_I_M_LIMIT}, beyond the range where the \
                 closed-form film follows Eq. 10 closely (docs/model.md §5): --film ode is the reference"
            ));
        }
    }
    check_finite(a, &out, &params)?;
    let sources: serde_json::Map<String, serde_json::Value> = resolved
        .sources
        .iter()
        .map(|(p, s)| (p.name().to_string(), json!(s.name())))
        .collect();
    let sources = serde_json::Value::Object(sources);
    let summary = summary_json(a, &out, &params, sources, &warnings);
    let text = serde_json::to_string_pretty(&summary).expect("a JSON value always serialises");
    if let (Some(dir), Some(fields)) = (&a.out, &fields) {
        let title = format!(
            "tire {}, V = {} m/s, s = {}, ice {} °C",
            a.tire, a.speed, a.slip, a.ice_temp
        );
        let written = write_fields(dir, fields, patch.dx, patch.dy, &title, &text)?;
        eprintln!("wrote {} files to {}", written.len(), dir.display());
    }
    for w in &warnings {
        eprintln!("atiim: warning: {w}");
    }
    if a.json {
        println!("{text}");
    } else {
        print_human(a, &out, &params);
    }
    Ok(())
}

/// The map as `--map`, `--frame`, `--leading-edge` make it, its load checked against
/// `--load` (a mismatch is a warning) and rescaled with `--scale-to-load`; the
/// export's warnings go into `warnings`.
fn read_map(a: &SimulateArgs, warnings: &mut Vec<String>) -> Result<PressureMap, CliError> {
    let export = tekscan::read(&a.map)?;
    warnings.extend(export.warnings.iter().cloned());
    let choice = a.frame.map_or(FrameChoice::Mean, FrameChoice::Number);
    let mut map = export.pressure_map(choice, &a.map)?;
    if a.leading_edge == LeadingEdge::LastRow {
        map = map.flipped_rows();
    }
    let load_raw = map.load();
    if let Some(fz) = a.load {
        if !(fz.is_finite() && fz > 0.0) {
            return Err(CliError::Input(format!(
                "--load {fz}: must be finite and > 0"
            )));
        }
        let mismatch = (load_raw - fz).abs() / fz;
        if mismatch > crate::io::checks::plausibility::DEFAULT_LOAD_TOLERANCE {
            let guesses =
                crate::io::checks::plausibility::likely_unit_slips(load_raw / fz, export.unit.name)
                    .into_iter()
                    .map(|g| g.replace("load_N", "--load"))
                    .collect::<Vec<_>>();
            warnings.push(format!(
                "{}: the map carries Σp·A = {load_raw:.1} N, {:.1} % off --load {fz} N{}{}",
                a.map.display(),
                100.0 * mismatch,
                if guesses.is_empty() {
                    String::new()
                } else {
                    format!("; likely a unit slip: {}", guesses.join(" or "))
                },
                if a.scale_to_load {
                    "; rescaled to the load"
                } else {
                    ""
                }
            ));
        }
        if a.scale_to_load {
            map = map.scaled_to_load(fz);
        }
    }
    Ok(map)
}

/// A number that is not finite never reaches the JSON (where it would be null) or
/// the pictures: it is an error that names the output and the inputs.
fn check_finite(a: &SimulateArgs, out: &Outcome, params: &ModelParams) -> Result<(), CliError> {
    let outputs = [
        ("mu_total", Some(out.mu_total)),
        ("mu_visc", out.mu_visc),
        ("mu_dry", out.mu_dry),
        ("wet_fraction", Some(out.wet_fraction)),
        ("dT_mean_C", Some(out.dt_mean)),
        ("dT_wet_C", out.dt_wet),
        ("dT_dry_C", out.dt_dry),
    ];
    if let Some((name, v)) = outputs
        .iter()
        .find_map(|&(n, v)| v.filter(|v| !v.is_finite()).map(|v| (n, v)))
    {
        return Err(CliError::Input(format!(
            "simulate {} (tire {}): the model gives {name} = {v} at f = {:e}, d = {:e}, gradz = {:e}, l = {:e}, --speed {}, --slip {}: these inputs are outside the range where its numbers are finite",
            a.map.display(),
            a.tire,
            params.f,
            params.d,
            params.gradz,
            params.l,
            a.speed,
            a.slip
        )));
    }
    Ok(())
}

/// Every numeric flag checked against its domain, the message naming the flag.
fn check_flags(a: &SimulateArgs) -> Result<(), CliError> {
    let bad =
        |flag: &str, v: f64, why: String| Err(CliError::Input(format!("--{flag} {v}: {why}")));
    if !(a.speed.is_finite() && a.speed > 0.0) {
        return bad(
            "speed",
            a.speed,
            "the speed must be finite and > 0 (m/s)".into(),
        );
    }
    if !(a.slip.is_finite() && a.slip > -1.0 && a.slip <= 1.0) {
        return bad("slip", a.slip, "the slip ratio must be in (−1, 1]".into());
    }
    for (flag, v) in [("ice-temp", Some(a.ice_temp)), ("tire-temp", a.tire_temp)] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > -ZERO_CELSIUS_K)) {
            return bad(
                flag,
                v,
                "must be a finite temperature above absolute zero (°C)".into(),
            );
        }
    }
    if !(a.threshold_kpa.is_finite() && a.threshold_kpa >= 0.0) {
        return bad(
            "threshold-kpa",
            a.threshold_kpa,
            "must be finite and ≥ 0".into(),
        );
    }
    for (flag, p, v) in [
        ("f", Param::F, a.f),
        ("d", Param::D, a.d),
        ("gradz", Param::Gradz, a.gradz),
        ("l", Param::L, a.l),
        ("mu-s", Param::MuS, a.mu_s),
        ("beta", Param::Beta, a.beta),
        ("k-t", Param::KT, a.k_t),
        ("f-rr", Param::FRr, a.f_rr),
    ] {
        if let Some(v) = v {
            if let Err(why) = crate::io::checks::value(p, v) {
                return bad(flag, v, why);
            }
        }
    }
    Ok(())
}

/// The model variant of the flags (docs/model.md §10).
fn variant(a: &SimulateArgs) -> Variant {
    Variant {
        thermal: ThermalReading::parse(&a.thermal).unwrap_or_default(),
        observation: Observation::parse(&a.observation).unwrap_or_default(),
        beta: if a.beta_effusivity {
            HeatPartition::Effusivity
        } else {
            HeatPartition::Number
        },
        weighting: Weighting::parse(&a.weighting).unwrap_or_default(),
    }
}

fn summary_json(
    a: &SimulateArgs,
    o: &Outcome,
    p: &ModelParams,
    sources: serde_json::Value,
    warnings: &[String],
) -> serde_json::Value {
    json!({
        "mu_visc": o.mu_visc,
        "mu_dry": o.mu_dry,
        "mu_total": o.mu_total,
        "wet_fraction": o.wet_fraction,
        "contact_area_m2": o.contact_area_m2,
        "wet_area_m2": o.wet_area_m2,
        "dT_wet_C": o.dt_wet,
        "dT_dry_C": o.dt_dry,
        "dT_mean_C": o.dt_mean,
        "load_from_map_N": o.load_from_map_n,
        "n_contact_cells": o.n_contact,
        "n_wet_cells": o.n_wet,
        "film_regime_counts": {"1": o.regime_counts[0], "2": o.regime_counts[1], "3": o.regime_counts[2]},
        "max_melting_index": o.max_i_m,
        "sliding_speed_mps": o.kinematics.v_s,
        "tread_speed_mps": o.kinematics.v_t,
        "film_solver": a.film.name(),
        "model": p.variant.json(p.beta),
        "beta_used": p.heat_partition(),
        "brush_force_N": o.brush_force,
        "fx_brush_N": o.brush_force.map(|f| signed_force(a.slip, f, false, p.f_rr, 0.0)),
        "tire": a.tire,
        "inputs": {
            "f": p.f, "d": p.d, "gradz": p.gradz, "l": p.l, "mu_s": p.mu_s, "beta": p.beta,
            "nu": p.rubber.poisson, "E": p.rubber.youngs_modulus, "c_p": p.rubber.specific_heat,
            "rho_r": p.rubber.density, "k_r": p.rubber.conductivity,
            "k_t": p.k_t, "f_rr": p.f_rr,
            "speed_mps": a.speed, "slip": a.slip, "ice_temp_C": a.ice_temp,
            "tire_temp_C": a.tire_temp.unwrap_or(a.ice_temp),
        },
        "input_sources": sources,
        "warnings": warnings,
    })
}

fn print_human(a: &SimulateArgs, o: &Outcome, p: &ModelParams) {
    let opt = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.4}"));
    println!(
        "ATIIM2.0 forward model: tire {}, {}",
        a.tire,
        a.map.display()
    );
    println!(
        "  V = {} m/s, s = {}, ice {} °C: v_s = {:.4} m/s, V_t = {:.4} m/s",
        a.speed, a.slip, a.ice_temp, o.kinematics.v_s, o.kinematics.v_t
    );
    println!(
        "  contact      {} cells, {:.5} m², Σp·A = {:.1} N",
        o.n_contact, o.contact_area_m2, o.load_from_map_n
    );
    println!(
        "  wet          {} cells, {:.5} m² ({:.1} % of contact)",
        o.n_wet,
        o.wet_area_m2,
        100.0 * o.wet_fraction
    );
    println!(
        "  ΔT (K)       mean {:.4}, wet {}, dry {}",
        o.dt_mean,
        opt(o.dt_wet),
        opt(o.dt_dry)
    );
    println!("  μ_visc       {}", opt(o.mu_visc));
    println!("  μ_dry        {}", opt(o.mu_dry));
    println!("  μ_total      {:.4}", o.mu_total);
    if let Some(f) = o.brush_force {
        println!(
            "  F_x (brush)  {:.2} N (sign(s)·F_brush; a free-rolling test adds −f_rr·F_z)",
            signed_force(a.slip, f, false, 0.0, 0.0)
        );
    }
    println!("  {}", p.variant.sentence(p.beta));
}
