//! `atiim paper-table2`: the paper's Table 2 (ATIIM2.0's results for tires B, C, G
//! braking) reproduced by a fit of f, d and the braking slip ([`crate::table2`]),
//! under the chosen reading of Eq. 1 and, beside it, under the other one.

use super::CliError;
use crate::io::compounds;
use crate::model::variant::ThermalReading;
use crate::report::table2::{misses, write_table2_report};
use crate::table2::{fit, read_table, Quantity, Table2Error, Table2Settings};
use clap::Args;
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
    /// Reading of Eq. 1 the fit is made under (the other is fitted beside it)
    #[arg(long, value_parser = ["point-source", "plane-source"], default_value = "point-source")]
    pub thermal: String,
    /// ∇z, held (Table 1)
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.35)]
    pub gradz: f64,
    /// l, m, held (Table 1)
    #[arg(long, allow_hyphen_values = true, default_value_t = 6.5e-6)]
    pub l: f64,
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.1)]
    pub mu_s: f64,
    #[arg(long, allow_hyphen_values = true, default_value_t = 1.0)]
    pub beta: f64,
    /// Braking slips searched: smallest magnitude (Table 3: 2 %)
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.02)]
    pub slip_min: f64,
    /// Largest magnitude (Table 3's braking range ends at 15 % in the paper's text)
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.15)]
    pub slip_max: f64,
    /// Grid step of the slip profile
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.001)]
    pub slip_step: f64,
}

fn cli(e: Table2Error) -> CliError {
    match e {
        Table2Error::Io(e) => CliError::Io(e),
        Table2Error::Model { context, source } => CliError::Model { context, source },
        Table2Error::Input(m) => CliError::Input(m),
    }
}

pub fn run(a: &PaperTable2Args) -> Result<(), CliError> {
    let settings = Table2Settings {
        gradz: a.gradz,
        l_m: a.l,
        mu_s: a.mu_s,
        beta: a.beta,
        slip_min: a.slip_min,
        slip_max: a.slip_max,
        slip_step: a.slip_step,
        ..Table2Settings::default()
    };
    crate::table2::check(&settings).map_err(cli)?;
    // one writer of the report folder, from here to its last file (crate::io::lock),
    // and a folder no report or campaign of the table's project owns
    let _lock = super::owners::claim_out(&a.table, "paper-table2", &a.out, None)?;
    let paper = read_table(&a.table)?;
    let comp = compounds::read(&a.compounds)?;
    let main = ThermalReading::parse(&a.thermal).unwrap_or_default();
    let other = match main {
        ThermalReading::PointSource => ThermalReading::PlaneSource,
        ThermalReading::PlaneSource => ThermalReading::PointSource,
    };
    let fits = [
        fit(&paper, &comp, &a.compounds, &settings, main).map_err(cli)?,
        fit(&paper, &comp, &a.compounds, &settings, other).map_err(cli)?,
    ];
    write_table2_report(&fits, &a.out)?;
    for f in &fits {
        let shown = |e: &crate::table2::Estimate, unit: &str| match &e.not_identifiable {
            None => format!("{:.4e}{unit}", e.value),
            Some(why) => format!("not identifiable ({why})"),
        };
        println!(
            "{}: slip {:.1} %{}, f = {}, d = {}, χ²_red = {:.3} ({})",
            f.reading,
            100.0 * f.slip,
            if f.slip_at_bound {
                " (at the end of the range searched: widen --slip-min/--slip-max)"
            } else {
                ""
            },
            shown(&f.f, ""),
            shown(&f.d_m, " m"),
            f.reduced_chi2,
            f.status
        );
        for q in [Quantity::WetArea, Quantity::MuDry, Quantity::MuVisc] {
            let o = f.ordering(q);
            println!(
                "  {}: paper {}, model {}{}",
                q.label(),
                o.paper,
                o.model,
                if o.reproduced {
                    ""
                } else {
                    " (not reproduced)"
                }
            );
        }
        let m = misses(f);
        println!("  numbers outside their bands: {}", m.len());
        for line in m {
            println!("    {line}");
        }
    }
    println!("wrote {}", a.out.join("table2.md").display());
    Ok(())
}
