//! A simulation's cell fields written to a folder: one CSV per field on the map grid
//! (blank off the contact patch), a long-format `cells.csv`, `summary.json`, and a
//! picture of each field (docs/formats.md `simulate --out`).

use super::plot::{heatmap_svg, wet_dry_svg, Grid};
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::model::pipeline::CellFields;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn grid_csv<T: Copy>(
    rows: usize,
    cols: usize,
    v: &[Option<T>],
    fmt: impl Fn(T) -> String,
) -> String {
    let mut s = String::new();
    for i in 0..rows {
        let line: Vec<String> = (0..cols)
            .map(|j| v[i * cols + j].map(&fmt).unwrap_or_default())
            .collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    s
}

/// Writes every field of `fields` and `summary_json` into `dir`; returns the paths.
pub fn write_fields(
    dir: &Path,
    fields: &CellFields,
    dx: f64,
    dy: f64,
    title: &str,
    summary_json: &str,
) -> Result<Vec<PathBuf>, IoError> {
    let (rows, cols) = (fields.rows, fields.cols);
    let mut written = Vec::new();
    let mut put = |name: &str, text: String| -> Result<(), IoError> {
        let p = dir.join(name);
        write_atomic(&p, text.as_bytes())?;
        written.push(p);
        Ok(())
    };
    let num = |x: f64| format!("{x:e}");
    let contact: Vec<bool> = fields.pressure.iter().map(Option::is_some).collect();
    let picture = |r: Result<String, Box<dyn std::error::Error>>, name: &str| {
        r.map_err(|e| IoError::in_file(&dir.join(name), format!("cannot draw: {e}")))
    };
    // (file stem, title, colour-bar label, values in SI, factor to the shown unit)
    type Field<'a> = (&'a str, &'a str, &'a str, &'a [Option<f64>], f64);
    let numeric: [Field; 4] = [
        (
            "pressure_kPa",
            "Contact pressure",
            "p (kPa)",
            &fields.pressure,
            1e-3,
        ),
        (
            "temperature_rise_K",
            "Temperature rise of the tread",
            "ΔT (K)",
            &fields.dt,
            1.0,
        ),
        (
            "film_height_nm",
            "Water-film height at cell centres",
            "h (nm)",
            &fields.film_height,
            1e9,
        ),
        (
            "mu_visc",
            "Viscous friction coefficient (wet cells)",
            "μ_visc (–)",
            &fields.mu_visc,
            1.0,
        ),
    ];
    for (name, what, unit, values, scale) in numeric {
        let scaled: Vec<Option<f64>> = values.iter().map(|v| v.map(|x| x * scale)).collect();
        put(&format!("{name}.csv"), grid_csv(rows, cols, &scaled, num))?;
        let svg = picture(
            heatmap_svg(
                &format!("{what} — {title}"),
                unit,
                &Grid {
                    rows,
                    cols,
                    dx,
                    dy,
                    values: &scaled,
                    contact: &contact,
                },
            ),
            name,
        )?;
        put(&format!("{name}.svg"), svg)?;
    }
    put(
        "wet.csv",
        grid_csv(rows, cols, &fields.wet, |w| (w as u8).to_string()),
    )?;
    let svg = picture(
        wet_dry_svg(
            &format!("Wet and dry regions — {title}"),
            &Grid {
                rows,
                cols,
                dx,
                dy,
                values: &fields.wet,
                contact: &contact,
            },
        ),
        "wet",
    )?;
    put("wet.svg", svg)?;
    let mut cells =
        String::from("row,col,x_m,y_m,pressure_Pa,dT_K,wet,film_height_m,mu_visc,film_regime\n");
    for at in 0..rows * cols {
        let Some(p) = fields.pressure[at] else {
            continue;
        };
        let (i, j) = (at / cols, at % cols);
        let opt = |v: Option<f64>| v.map(num).unwrap_or_default();
        let _ = writeln!(
            cells,
            "{i},{j},{},{},{},{},{},{},{},{}",
            num((i as f64 + 0.5) * dx),
            num((j as f64 + 0.5) * dy),
            num(p),
            opt(fields.dt[at]),
            fields.wet[at].map(|w| w as u8).unwrap_or(0),
            opt(fields.film_height[at]),
            opt(fields.mu_visc[at]),
            fields.regime[at]
                .map(|r| (r as u8).to_string())
                .unwrap_or_default(),
        );
    }
    put("cells.csv", cells)?;
    put("summary.json", summary_json.to_string())?;
    Ok(written)
}
