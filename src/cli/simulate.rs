//! `atiim simulate`: the forward model on one map (docs/formats.md).
//!
//! Each input comes from its flag, else `--params`, else the compound (its
//! `[roughness]`, its rubber spline), else the default, else it is an error that
//! names it (one resolution for every command: [`crate::resolve`]).

use super::CliError;
use crate::io::compounds;
use crate::io::tekscan::{self, FrameChoice};
use crate::model::contact::PressureMap;
use crate::model::friction::FilmSolver;
use crate::model::variant::{HeatPartition, Observation, ThermalReading, Variant, Weighting};
use crate::report::fields::write_fields;
use crate::simulate::{self, ParamsFile, Request, SimulateError, SimulateRecord};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, ValueEnum};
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
    // one writer of the fields folder, from here to its last file (crate::io::lock),
    // and not a folder another report, a campaign or the reports folder owns
    let _lock = match &a.out {
        Some(dir) => Some(super::owners::claim_out(&a.map, "simulate", dir, None)?),
        None => None,
    };
    let mut warnings: Vec<String> = Vec::new();
    let map = read_map(a, &mut warnings)?;
    let compounds = compounds::read(&a.compounds)?;
    let tire = compounds.tire(&a.tire, &a.compounds)?;
    let from_params = match &a.params {
        None => None,
        Some(p) => Some(ParamsFile::read(p)?),
    };
    if let Some(pf) = &from_params {
        warnings.extend(pf.warnings.iter().cloned());
    }
    let given = simulate::given([a.f, a.d, a.gradz, a.l, a.mu_s, a.beta, a.k_t, a.f_rr]);
    let req = Request {
        tire: &a.tire,
        speed_mps: a.speed,
        slip: a.slip,
        ice_temp_c: a.ice_temp,
        tire_temp_c: a.tire_temp,
        threshold_pa: crate::units::from_kpa(a.threshold_kpa),
        given,
        params: match &from_params {
            Some(pf) => Some(pf.tire(&a.tire)?),
            None => None,
        },
        variant: variant(a),
        film: a.film,
        fields: a.out.is_some(),
        context: format!("simulate {}", a.map.display()),
    };
    let sim = simulate::run(&map, tire, &req, warnings).map_err(|e| match e {
        SimulateError::Model { context, source } => CliError::Model { context, source },
        other => CliError::Input(other.to_string()),
    })?;
    let text = serde_json::to_string_pretty(&sim.record).expect("a record always serialises");
    if let (Some(dir), Some(fields)) = (&a.out, &sim.fields) {
        let title = format!(
            "tire {}, V = {} m/s, s = {}, ice {} °C",
            a.tire, a.speed, a.slip, a.ice_temp
        );
        let written = write_fields(dir, fields, sim.dx, sim.dy, &title, &text)?;
        eprintln!("wrote {} files to {}", written.len(), dir.display());
    }
    for w in &sim.record.warnings {
        eprintln!("atiim: warning: {w}");
    }
    if a.json {
        println!("{text}");
    } else {
        print_human(a, &sim.record);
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
        if !crate::io::checks::plausibility::load_in_domain(fz) {
            return Err(CliError::Input(format!(
                "--load {}: {}",
                crate::format::written(fz),
                crate::io::checks::plausibility::LOAD_DOMAIN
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
                "{}: the map carries Σp·A = {} N, {} % off --load {} N{}{}",
                a.map.display(),
                crate::format::sig(load_raw),
                crate::format::percent(100.0 * mismatch),
                crate::format::written(fz),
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

fn print_human(a: &SimulateArgs, r: &SimulateRecord) {
    // Five significant digits, positional or scientific (format::sig), so that no
    // input at the edge of its domain prints a line of hundreds of digits.
    use crate::format::{percent, sig, written};
    let opt = |v: Option<f64>| v.map_or("—".to_string(), sig);
    println!(
        "ATIIM2.0 forward model: tire {}, {}",
        a.tire,
        a.map.display()
    );
    println!(
        "  V = {} m/s, s = {}, ice {} °C: v_s = {} m/s, V_t = {} m/s",
        written(a.speed),
        written(a.slip),
        written(a.ice_temp),
        sig(r.sliding_speed_mps),
        sig(r.tread_speed_mps)
    );
    println!(
        "  contact      {} cells, {} m², Σp·A = {} N",
        r.n_contact_cells,
        sig(r.contact_area_m2),
        sig(r.load_from_map_n)
    );
    println!(
        "  wet          {} cells, {} m² ({} % of contact)",
        r.n_wet_cells,
        sig(r.wet_area_m2),
        percent(100.0 * r.wet_fraction)
    );
    println!(
        "  ΔT (K)       mean {}, wet {}, dry {}",
        sig(r.dt_mean_c),
        opt(r.dt_wet_c),
        opt(r.dt_dry_c)
    );
    println!("  μ_visc       {}", opt(r.mu_visc));
    println!("  μ_dry        {}", opt(r.mu_dry));
    println!("  μ_total      {}", sig(r.mu_total));
    if let Some(f) = r.fx_brush_n {
        println!(
            "  F_x (brush)  {} N (sign(s)·F_brush; a free-rolling test adds −f_rr·F_z)",
            sig(f)
        );
    }
    println!("  {}", variant(a).sentence(r.inputs.beta));
}
