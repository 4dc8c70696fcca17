//! `atiim paper-table2`: the paper's Table 2 (ATIIM2.0 results for tires B, C, G
//! braking) beside this implementation's values on synthetic maps of the same patch
//! areas, at stated parameters. A comparison, not a fit: the differences are stated.
//!
//! The paper does not give the maps, the braking slip, f or d. Each tire gets a
//! noise-free synthetic patch ([`crate::synth::patch`]) at 4 kN whose inflation is
//! chosen so that its outline area is Table 2's contact area, A = F_z /(1.06 p), at the
//! braking slip `--slip` (default −0.10), 0.06 m/s, tire and ice at −1 °C (§4.1);
//! f, d, ∇z, l, μ_s, β default to the values printed in the report.

use super::CliError;
use crate::io::csv::split_line;
use crate::io::{atomic::write_atomic, compounds, read_text, IoError};
use crate::model::contact::ContactPatch;
use crate::model::friction::FilmSolver;
use crate::model::inputs::Operation;
use crate::model::materials::ZERO_CELSIUS_K;
use crate::model::pipeline::evaluate;
use crate::report::table::write_table;
use crate::resolve::{Layers, Values, FLAG_INPUTS};
use crate::synth::patch::{synthetic_map, PatchSpec, CONTACT_PRESSURE_RATIO};
use clap::Args;
use polars::prelude::{Column, DataFrame};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct PaperTable2Args {
    /// Table 2 as shipped
    #[arg(long, default_value = "datasets/paper/table2_braking.csv")]
    pub table: PathBuf,
    #[arg(long, default_value = "datasets/materials/compounds.toml")]
    pub compounds: PathBuf,
    #[arg(long, default_value = "reports/paper-table2")]
    pub out: PathBuf,
    /// Braking slip (negative)
    #[arg(long, allow_hyphen_values = true, default_value_t = -0.10)]
    pub slip: f64,
    /// Quasi-liquid-layer factor (the experiment example's start value)
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.1)]
    pub f: f64,
    /// Penetration depth, m (the docs/formats.md example)
    #[arg(long, allow_hyphen_values = true, default_value_t = 1.3e-3)]
    pub d: f64,
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.35)]
    pub gradz: f64,
    #[arg(long, allow_hyphen_values = true, default_value_t = 6.5e-6)]
    pub l: f64,
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.1)]
    pub mu_s: f64,
    #[arg(long, allow_hyphen_values = true, default_value_t = 1.0)]
    pub beta: f64,
}

/// Table 2's columns, in order: (column, label).
const QUANTITIES: [(&str, &str); 6] = [
    ("mu_visc", "avg viscous friction"),
    ("mu_dry", "avg dry friction"),
    ("mu_total", "avg total friction"),
    ("dT_wet_C", "avg ΔT in wet region (°C)"),
    ("wet_area_m2", "area of wet region (m²)"),
    ("contact_area_m2", "area of contact patch (m²)"),
];

pub fn run(a: &PaperTable2Args) -> Result<(), CliError> {
    let text = read_text(&a.table)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| IoError::at_line(&a.table, 1, "empty table"))?;
    let names = split_line(header).map_err(|e| IoError::at_line(&a.table, 1, e))?;
    let compounds = compounds::read(&a.compounds)?;
    let (load, speed, temp_c) = (4000.0, 0.06, -1.0);
    let mut rows: Vec<(String, &str, f64, Option<f64>)> = Vec::new();
    // (mean heat flux β μ_s p̄ v_s in W/m², largest ΔT in K) per tire, for the notes
    let mut heat: Vec<(f64, f64)> = Vec::new();
    for (i, line) in lines {
        let fields = split_line(line).map_err(|e| IoError::at_line(&a.table, i + 1, e))?;
        let get = |col: &str| -> Result<f64, IoError> {
            let k = names
                .iter()
                .position(|n| n == col)
                .ok_or_else(|| IoError::at_line(&a.table, 1, format!("no column `{col}`")))?;
            fields
                .get(k)
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or_else(|| {
                    IoError::at_line(&a.table, i + 1, format!("`{col}` is not a number"))
                })
        };
        let tire = fields.first().cloned().unwrap_or_default();
        let tc = compounds.tire(&tire, &a.compounds)?;
        let area = get("contact_area_m2")?;
        let inflation = load / (CONTACT_PRESSURE_RATIO * area);
        let map = synthetic_map(&PatchSpec::clean(load, inflation, a.slip));
        let patch = ContactPatch::new(&map, 0.0).map_err(|source| CliError::Model {
            context: format!("synthetic map for tire {tire}"),
            source,
        })?;
        let (rubber, _) = tc.compound.at(temp_c + ZERO_CELSIUS_K);
        let flags: Values = FLAG_INPUTS
            .into_iter()
            .zip([a.f, a.d, a.gradz, a.l, a.mu_s, a.beta])
            .collect();
        let layers = Layers {
            flags,
            ..Layers::default()
        };
        let params = layers
            .resolve(tc, rubber)
            .map_err(|e| CliError::Input(format!("tire {tire}: {e}")))?
            .params;
        let o = evaluate(
            &patch,
            &Operation::from_celsius(speed, a.slip, temp_c),
            &params,
            &FilmSolver::Approx,
        )
        .map_err(|source| CliError::Model {
            context: format!("tire {tire}"),
            source,
        })?;
        let p_mean = patch.cells.iter().map(|c| c.pressure).sum::<f64>() / patch.cells.len() as f64;
        let dt_max = o.dt_wet.unwrap_or(0.0).max(o.dt_dry.unwrap_or(0.0));
        heat.push((a.beta * a.mu_s * p_mean * o.kinematics.v_s, dt_max));
        let model = [
            o.mu_visc,
            o.mu_dry,
            Some(o.mu_total),
            o.dt_wet,
            Some(o.wet_area_m2),
            Some(o.contact_area_m2),
        ];
        for ((col, _), m) in QUANTITIES.iter().zip(model) {
            rows.push((tire.clone(), col, get(col)?, m));
        }
    }
    let mut df = DataFrame::new(
        rows.len(),
        vec![
            Column::new(
                "tire".into(),
                rows.iter().map(|r| r.0.clone()).collect::<Vec<_>>(),
            ),
            Column::new(
                "quantity".into(),
                rows.iter().map(|r| r.1.to_string()).collect::<Vec<_>>(),
            ),
            Column::new("paper".into(), rows.iter().map(|r| r.2).collect::<Vec<_>>()),
            Column::new("model".into(), rows.iter().map(|r| r.3).collect::<Vec<_>>()),
            Column::new(
                "difference".into(),
                rows.iter()
                    .map(|r| r.3.map(|m| m - r.2))
                    .collect::<Vec<_>>(),
            ),
        ],
    )
    .map_err(|e| IoError::in_file(&a.out, format!("cannot build the table: {e}")))?;
    write_table(&mut df, &a.out, "table2_comparison")?;
    let mut md = String::new();
    let _ = writeln!(md, "# The paper's Table 2 beside this implementation\n");
    let _ = writeln!(
        md,
        "Paper: Mousavi & Sandu (2020) Table 2 (ATIIM2.0, braking). Model: `atiim paper-table2`, \
         on **synthetic** noise-free maps of the same contact areas (4 kN, inflation F_z/(1.06 A)), \
         slip {}, V = {speed} m/s, tire and ice at {temp_c} °C, Table 1 rubber, \
         f = {}, d = {:e} m, ∇z = {}, l = {:e} m, μ_s = {}, β = {}. \
         The paper gives neither its maps nor f, d or the slip: this is a comparison, not a fit.\n",
        a.slip, a.f, a.d, a.gradz, a.l, a.mu_s, a.beta
    );
    let _ = writeln!(
        md,
        "| quantity | tire | paper | model | difference |\n|---|---|---|---|---|"
    );
    for (col, label) in QUANTITIES {
        for r in rows.iter().filter(|r| r.1 == col) {
            let m = r.3.map_or("— (none)".to_string(), |v| format!("{v:.4}"));
            let d = r.3.map_or("—".to_string(), |v| format!("{:+.4}", v - r.2));
            let _ = writeln!(md, "| {label} | {} | {} | {m} | {d} |", r.0, r.2);
        }
    }
    let wet: Vec<&str> = rows
        .iter()
        .filter(|r| r.1 == "wet_area_m2" && r.3 == Some(0.0))
        .map(|r| r.0.as_str())
        .collect();
    let _ = writeln!(md, "\n## What the differences say\n");
    if !wet.is_empty() {
        let paper_wet: Vec<f64> = rows
            .iter()
            .filter(|r| r.1 == "wet_area_m2")
            .zip(rows.iter().filter(|r| r.1 == "contact_area_m2"))
            .map(|(w, c)| 100.0 * w.2 / c.2)
            .collect();
        let lo = paper_wet.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = paper_wet.iter().copied().fold(0.0, f64::max);
        let q_max = heat.iter().map(|h| h.0).fold(0.0, f64::max);
        let dt_max = heat.iter().map(|h| h.1).fold(0.0, f64::max);
        let _ = writeln!(
            md,
            "- Tires {} show **no wet cell**: at {speed} m/s the mean frictional heat flux β μ_s p̄ v_s is \
             at most {q_max:.0} W/m² and the mean rise at most {dt_max:.2} K, below the {:.1} K that \
             {temp_c} °C ice needs (docs/model.md §8), while the paper reports wet areas of {lo:.0}–{hi:.0} % \
             of the patch. Its temperature field cannot be the one docs/model.md §3 fixes.",
            wet.join(", "),
            -temp_c
        );
    }
    let _ = writeln!(
        md,
        "- μ_dry scales as 1/d and as 1/e_r (docs/model.md §8): the order B > C > G follows Table 1's \
         effusivities; the level follows the chosen d.\n\
         - Contact areas differ from the paper's by the synthetic outline's discretisation on 8.4 mm sensels."
    );
    write_atomic(&a.out.join("table2.md"), md.as_bytes())?;
    print!("{md}");
    Ok(())
}
