//! The report of `atiim paper-table2`: the Table 2 fit under the chosen reading of
//! Eq. 1, the other reading beside it, the orderings across tires and the slip
//! profile ([`crate::table2`]).

use super::plot::{xy_svg, Series};
use super::table::write_table;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::table2::{Quantity, Table2Fit};
use polars::prelude::{Column, DataFrame};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What counts as reproducing a number of Table 2 (stated in the report): μ_dry and
/// μ_total within ±0.04, μ_visc within ±0.07 (its level is set by the roughness the
/// paper fixes), ΔT_wet within ±0.15 K, the wet area within ±30 %.
pub fn band(q: Quantity, paper: f64) -> f64 {
    match q {
        Quantity::MuDry | Quantity::MuTotal => 0.04,
        Quantity::MuVisc => 0.07,
        Quantity::DtWet => 0.15,
        Quantity::WetArea => 0.3 * paper,
    }
}

/// The band in words, for the report.
fn band_text(q: Quantity) -> &'static str {
    match q {
        Quantity::MuDry | Quantity::MuTotal => "±0.04",
        Quantity::MuVisc => "±0.07",
        Quantity::DtWet => "±0.15 K",
        Quantity::WetArea => "±30 %",
    }
}

/// Whether the fit reproduces each number within its band; the misses in words.
pub fn misses(fit: &Table2Fit) -> Vec<String> {
    fit.compared
        .iter()
        .filter_map(|c| match c.model {
            None => Some(format!(
                "{} {}: undefined (paper {})",
                c.tire,
                c.quantity.label(),
                c.paper
            )),
            Some(m) if (m - c.paper).abs() > band(c.quantity, c.paper) => Some(format!(
                "{} {}: {} against the paper's {} (outside {})",
                c.tire,
                c.quantity.label(),
                num(c.quantity, m),
                c.paper,
                band_text(c.quantity)
            )),
            Some(_) => None,
        })
        .collect()
}

fn num(q: Quantity, v: f64) -> String {
    match q {
        Quantity::WetArea => format!("{v:.5}"),
        Quantity::DtWet => format!("{v:.3}"),
        _ => format!("{v:.4}"),
    }
}

fn estimate_row(md: &mut String, name: &str, unit: &str, e: &crate::table2::Estimate) {
    let stderr = e.stderr.map_or("—".into(), |s| format!("{s:.3e}"));
    let ci = e
        .ci95
        .map_or("—".into(), |(a, b)| format!("[{a:.4e}, {b:.4e}]"));
    let why = e
        .not_identifiable
        .clone()
        .unwrap_or_else(|| "identified".into());
    let _ = writeln!(
        md,
        "| {name} | {:.5e} {unit} | {stderr} | {ci} | {why} |",
        e.value
    );
}

fn fit_section(md: &mut String, fit: &Table2Fit, heading: &str) {
    let _ = writeln!(md, "## {heading}\n");
    let _ = writeln!(
        md,
        "Solver: {} (f and d at the profiled slip); χ² = {:.4} over {} numbers, {} fitted \
         (f, d, slip): reduced χ² = {:.4}.\n",
        fit.status, fit.chi2, fit.n_data, fit.n_free, fit.reduced_chi2
    );
    let _ = writeln!(
        md,
        "| input | value | stderr | 95 % interval | identifiability |\n|---|---|---|---|---|"
    );
    estimate_row(md, "f", "", &fit.f);
    estimate_row(md, "d", "m", &fit.d_m);
    let _ = writeln!(
        md,
        "| braking slip | {:.1} % | profile | [{:.1} %, {:.1} %] | profiled on a {} % grid{} |",
        100.0 * fit.slip,
        100.0 * fit.slip_interval.0,
        100.0 * fit.slip_interval.1,
        100.0 * fit.settings.slip_step,
        if fit.slip_at_bound {
            "; **at the end of the range searched**: the optimum may lie beyond it (widen --slip-min/--slip-max)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        md,
        "\n| quantity | tire | paper | σ | model | model − paper | (model − paper)/σ | within |\n|---|---|---|---|---|---|---|---|"
    );
    for q in Quantity::ALL {
        for c in fit.compared.iter().filter(|c| c.quantity == q) {
            let (m, d, z, ok) = match c.model {
                None => ("undefined".to_string(), "—".into(), "—".into(), "no"),
                Some(m) => (
                    num(q, m),
                    format!("{:+.4}", m - c.paper),
                    format!("{:+.2}", (m - c.paper) / c.sigma),
                    if (m - c.paper).abs() <= band(q, c.paper) {
                        "yes"
                    } else {
                        "no"
                    },
                ),
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.2e} | {m} | {d} | {z} | {ok} ({}) |",
                q.label(),
                c.tire,
                c.paper,
                c.sigma,
                band_text(q)
            );
        }
    }
    let _ = writeln!(
        md,
        "\n| tire | inflation (kPa) | contact area (m²) | contact cells | wet cells | largest ΔT (K) | mean ΔT dry (K) |\n|---|---|---|---|---|---|---|"
    );
    for t in &fit.tires {
        let _ = writeln!(
            md,
            "| {} | {:.1} | {:.5} | {} | {} | {:.3} | {} |",
            t.tire,
            t.inflation_kpa,
            t.contact_area_m2,
            t.n_contact,
            t.n_wet,
            t.dt_max_k,
            t.dt_dry_k.map_or("—".into(), |v| format!("{v:.3}"))
        );
    }
    let _ = writeln!(md);
}

/// table2.md in words and tables; `fits[0]` is the chosen reading, `fits[1]` the
/// other one.
pub fn table2_md(fits: &[Table2Fit; 2]) -> String {
    let (main, other) = (&fits[0], &fits[1]);
    let s = &main.settings;
    let mut md = String::new();
    let _ = writeln!(md, "# The paper's Table 2 reproduced by a fit\n");
    let _ = writeln!(
        md,
        "The paper's Table 2 (ATIIM2.0's own results for tires B, C, G braking at the rig) \
         fitted by this implementation, under the `{}` reading of Eq. 1 (docs/model.md {}) and, \
         beside it, under `{}` ({}). Each tire's map is a **synthetic** noise-free patch \
         whose outline area is Table 2's contact area (inflation F_z/(1.06 A)), at {} N, \
         V = {} m/s, tire and ice at {} °C, Table 1 rubber, ∇z = {} and l = {:e} m held as the \
         paper fixes them, μ_s = {}, β = {}. Fitted: f and d (one value each for all three \
         tires: one ice, one rig) and the braking slip (one for all three, within {}–{} %). \n",
        main.reading,
        section(&main.reading),
        other.reading,
        section(&other.reading),
        s.load_n,
        s.speed_mps,
        s.temp_c,
        s.gradz,
        s.l_m,
        s.mu_s,
        s.beta,
        100.0 * s.slip_min,
        100.0 * s.slip_max
    );
    let _ = writeln!(
        md,
        "Weights: σ of each number is the rounding of its printed digits (u/√12, u the unit of \
         its last digit); a wet area adds the synthetic map's quantisation (one sensel, \
         ΔA/√12) in quadrature. A number the model leaves undefined (no wet cell) counts as 0. \
         The slip is profiled on a {} % grid, because the wet area and ΔT_wet are step \
         functions of it (a cell melts or not) that no derivative can follow: at each grid slip \
         f and d are fitted by the project's bounded Levenberg–Marquardt solver, and the slip of \
         least χ² is the estimate (interval: χ² − χ²_min ≤ χ²_red, widened by one grid step). \
         Standard errors are scaled by the reduced χ² and conditional on the slip.\n",
        100.0 * s.slip_step
    );
    let _ = writeln!(
        md,
        "Agreement bands (what counts as reproduced): μ_dry and μ_total ±0.04, μ_visc ±0.07 (its \
         level is set by the roughness the paper fixes), ΔT_wet ±0.15 K, wet area ±30 %.\n"
    );
    fit_section(&mut md, main, &format!("Fit under `{}`", main.reading));
    let _ = writeln!(md, "## Orderings across tires\n");
    let _ = writeln!(
        md,
        "| quantity | paper | `{}` | `{}` |\n|---|---|---|---|",
        main.reading, other.reading
    );
    for q in [Quantity::WetArea, Quantity::MuDry, Quantity::MuVisc] {
        let (a, b) = (main.ordering(q), other.ordering(q));
        let mark = |o: &crate::table2::Ordering| {
            format!(
                "{} ({})",
                o.model,
                if o.reproduced {
                    "reproduced"
                } else {
                    "not reproduced"
                }
            )
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            q.label(),
            a.paper,
            mark(&a),
            mark(&b)
        );
    }
    let largest = |f: &Table2Fit| {
        f.compared
            .iter()
            .filter(|c| c.quantity == Quantity::WetArea)
            .filter_map(|c| c.model.map(|m| (c.tire.clone(), m)))
            .filter(|(_, m)| *m > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(t, _)| t)
    };
    let _ = writeln!(
        md,
        "\nLargest wet area: paper G; `{}` {}; `{}` {}.\n",
        main.reading,
        largest(main).unwrap_or_else(|| "none (no wet cell)".into()),
        other.reading,
        largest(other).unwrap_or_else(|| "none (no wet cell)".into())
    );
    fit_section(
        &mut md,
        other,
        &format!("Beside it: the fit under `{}`", other.reading),
    );
    for f in [main, other] {
        let m = misses(f);
        let _ = writeln!(md, "### What `{}` cannot reach\n", f.reading);
        if m.is_empty() {
            let _ = writeln!(md, "Every number lies within its band.\n");
        } else {
            for line in m {
                let _ = writeln!(md, "- {line}");
            }
            let _ = writeln!(md);
        }
    }
    let _ = writeln!(
        md,
        "Files: `table2_comparison.csv`/`.parquet` (every number under both readings), \
         `table2_fit.json` (both fits), `slip_profile.csv`/`.parquet` and `slip_profile.svg` \
         (χ² after fitting f and d, against the braking slip)."
    );
    md
}

fn section(reading: &str) -> &'static str {
    crate::model::variant::ThermalReading::parse(reading).map_or("§3a", |r| r.section())
}

/// Writes the report folder: table2.md, table2_comparison.csv/.parquet,
/// table2_fit.json, slip_profile.csv/.parquet/.svg. Returns the paths written.
pub fn write_table2_report(fits: &[Table2Fit; 2], dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| IoError::in_file(dir, format!("cannot create the folder: {e}")))?;
    let mut written = Vec::new();
    let rows: Vec<(&str, &crate::table2::Compared)> = fits
        .iter()
        .flat_map(|f| f.compared.iter().map(move |c| (f.reading.as_str(), c)))
        .collect();
    let build = |cols: Vec<Column>| {
        DataFrame::new(cols.first().map_or(0, |c| c.len()), cols)
            .map_err(|e| IoError::in_file(dir, format!("cannot build the table: {e}")))
    };
    let mut df = build(vec![
        Column::new(
            "thermal".into(),
            rows.iter().map(|r| r.0.to_string()).collect::<Vec<_>>(),
        ),
        Column::new(
            "tire".into(),
            rows.iter().map(|r| r.1.tire.clone()).collect::<Vec<_>>(),
        ),
        Column::new(
            "quantity".into(),
            rows.iter()
                .map(|r| r.1.quantity.column().to_string())
                .collect::<Vec<_>>(),
        ),
        Column::new(
            "paper".into(),
            rows.iter().map(|r| r.1.paper).collect::<Vec<_>>(),
        ),
        Column::new(
            "sigma".into(),
            rows.iter().map(|r| r.1.sigma).collect::<Vec<_>>(),
        ),
        Column::new(
            "model".into(),
            rows.iter().map(|r| r.1.model).collect::<Vec<_>>(),
        ),
        Column::new(
            "difference".into(),
            rows.iter().map(|r| r.1.residual()).collect::<Vec<_>>(),
        ),
    ])?;
    written.extend(write_table(&mut df, dir, "table2_comparison")?);
    let prof: Vec<(&str, f64, Option<f64>)> = fits
        .iter()
        .flat_map(|f| {
            f.profile
                .iter()
                .map(move |p| (f.reading.as_str(), p.0, p.1))
        })
        .collect();
    let mut df = build(vec![
        Column::new(
            "thermal".into(),
            prof.iter().map(|r| r.0.to_string()).collect::<Vec<_>>(),
        ),
        Column::new("slip".into(), prof.iter().map(|r| r.1).collect::<Vec<_>>()),
        Column::new("chi2".into(), prof.iter().map(|r| r.2).collect::<Vec<_>>()),
    ])?;
    written.extend(write_table(&mut df, dir, "slip_profile")?);
    let series: Vec<Series> = fits
        .iter()
        .enumerate()
        .map(|(k, f)| Series {
            name: format!("{} (min at {:.1} %)", f.reading, 100.0 * f.slip),
            points: f
                .profile
                .iter()
                .filter_map(|(s, c)| c.map(|c| (100.0 * s, (c / f.n_data as f64).log10())))
                .collect(),
            markers: false,
            dashed: false,
            colour: k,
        })
        .collect();
    let svg = xy_svg(
        "Table 2 fit: χ² against the braking slip",
        "braking slip (%)",
        "log₁₀(χ² / number of values)",
        &series,
        None,
    )
    .map_err(|e| IoError::in_file(dir, format!("cannot draw the slip profile: {e}")))?;
    let path = dir.join("slip_profile.svg");
    write_atomic(&path, svg.as_bytes())?;
    written.push(path);
    let json = serde_json::to_string_pretty(&fits)
        .map_err(|e| IoError::in_file(dir, format!("cannot write the fits: {e}")))?;
    let path = dir.join("table2_fit.json");
    write_atomic(&path, format!("{json}\n").as_bytes())?;
    written.push(path);
    let path = dir.join("table2.md");
    write_atomic(&path, table2_md(fits).as_bytes())?;
    written.push(path);
    Ok(written)
}
