//! The Magic Formula export's folder (`atiim export tir`): one `.tir` file per tire
//! and ice condition in the MF 6.1 layout (docs/formats.md "A Magic Formula 6.1
//! export"), `export.json` (the [`TirExport`], read back into its type),
//! `export.md`/`.html` with a picture per file: the model's F_x and the formula's
//! at each tested load.

use crate::export::{mf61, TirExport, TirFile};
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `s` in ASCII, as a `.tir` file is (FILE_FORMAT = 'ASCII'): the symbols the
/// messages use spelt out, any other character as `?`.
fn ascii(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            c if c.is_ascii() => out.push(c),
            'β' => out.push_str("beta"),
            'μ' => out.push_str("mu"),
            'κ' => out.push_str("kappa"),
            '§' => out.push_str("section "),
            '−' | '–' | '—' => out.push('-'),
            '…' => out.push_str("..."),
            '°' => out.push_str("deg"),
            '≤' => out.push_str("<="),
            '≥' => out.push_str(">="),
            '×' => out.push('x'),
            _ => out.push('?'),
        }
    }
    out
}

/// A number as a `.tir` file holds it: the shortest text that reads back to the
/// same f64.
fn num(v: f64) -> String {
    format!("{v:e}")
}

/// The `.tir` text of one file: every section MF 6.1 readers expect, the
/// longitudinal coefficients fitted, the other force blocks neutral (no lateral
/// force, no aligning moment: atiim calibrates the longitudinal friction only).
/// `radius`: the unloaded radius written to [DIMENSION] (atiim knows no tire
/// geometry; the header says so).
pub fn tir_text(e: &TirExport, f: &TirFile, source: &str, radius_m: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "[MDI_HEADER]");
    let _ = writeln!(s, "FILE_TYPE                = 'tir'");
    let _ = writeln!(s, "FILE_VERSION             = 3.0");
    let _ = writeln!(s, "FILE_FORMAT              = 'ASCII'");
    let _ = writeln!(
        s,
        "$ Magic Formula 6.1, pure longitudinal slip, written by atiim {} (`atiim export tir`)",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        s,
        "$ tire {} of experiment {} on campaign {}{}; from {}",
        ascii(&f.tire),
        ascii(&e.experiment),
        ascii(&e.campaign),
        if e.synthetic { " (SYNTHETIC)" } else { "" },
        ascii(source)
    );
    let _ = writeln!(
        s,
        "$ ice at {} degC, speed {} m/s (MF 6.1 has no ice temperature: one file per ice condition)",
        crate::io::conditions::rounded(f.ice_temp_c),
        crate::io::conditions::rounded(f.speed_mps)
    );
    let _ = writeln!(s, "$ {}", ascii(&e.variant));
    let loads: Vec<String> = f
        .curves
        .iter()
        .map(|c| format!("{:.0} N: {:.2} %", c.load_n, 100.0 * c.rms_rel))
        .collect();
    let _ = writeln!(
        s,
        "$ fitted to the model's F_x over slip -{0}..{0} ({1} points per load); RMS of MF - model, relative to the peak |F_x| of each load: {2}",
        e.slip_max,
        e.points,
        loads.join(", ")
    );
    let _ = writeln!(
        s,
        "$ fitted: {} (every other coefficient 0)",
        f.fitted.join(", ")
    );
    for w in &f.warnings {
        let _ = writeln!(s, "$ warning: {}", ascii(w));
    }
    let _ = writeln!(
        s,
        "$ UNLOADED_RADIUS is not known to atiim (no tire geometry in a campaign): {} m as given (--radius); the longitudinal force does not use it",
        radius_m
    );
    let _ = writeln!(s, "[UNITS]");
    for (k, v) in [
        ("LENGTH", "meter"),
        ("FORCE", "newton"),
        ("ANGLE", "radian"),
        ("MASS", "kg"),
        ("TIME", "second"),
    ] {
        let _ = writeln!(s, "{k:<25}= '{v}'");
    }
    let _ = writeln!(s, "[MODEL]");
    let _ = writeln!(s, "FITTYP                   = 61");
    let _ = writeln!(s, "TYRESIDE                 = 'LEFT'");
    let _ = writeln!(s, "LONGVL                   = {}", num(f.speed_mps));
    let _ = writeln!(s, "[DIMENSION]");
    let _ = writeln!(s, "UNLOADED_RADIUS          = {}", num(radius_m));
    let _ = writeln!(s, "[OPERATING_CONDITIONS]");
    let _ = writeln!(s, "INFLPRES                 = {}", num(f.nompres_pa));
    let _ = writeln!(s, "NOMPRES                  = {}", num(f.nompres_pa));
    let _ = writeln!(s, "[VERTICAL]");
    let _ = writeln!(s, "FNOMIN                   = {}", num(f.fnomin_n));
    let _ = writeln!(s, "[SCALING_COEFFICIENTS]");
    for k in [
        "LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX", "LCY", "LMUY",
    ] {
        let _ = writeln!(s, "{k:<25}= 1");
    }
    let _ = writeln!(s, "[LONGITUDINAL_COEFFICIENTS]");
    for n in mf61::NAMES {
        let v = f.coefficients.get(n).copied().unwrap_or(0.0);
        let _ = writeln!(s, "{n:<25}= {}", num(v));
    }
    let _ = writeln!(s, "$ neutral: no lateral force (not calibrated by atiim)");
    let _ = writeln!(s, "[LATERAL_COEFFICIENTS]");
    for (k, v) in [
        ("PCY1", 1.0),
        ("PDY1", 0.0),
        ("PEY1", 0.0),
        ("PKY1", 0.0),
        ("PKY2", 1.0),
    ] {
        let _ = writeln!(s, "{k:<25}= {}", num(v));
    }
    s
}

/// The picture of one file: the model's F_x (markers) and the formula's (line) per
/// load, over the slip in percent.
fn picture(f: &TirFile) -> Result<String, Box<dyn std::error::Error>> {
    use super::plot::{xy_svg, Series, SLIP_LABEL, SLIP_SCALE};
    let mut series = Vec::new();
    for (k, c) in f.curves.iter().enumerate() {
        let pts = |v: &[f64]| -> Vec<(f64, f64)> {
            c.slip
                .iter()
                .zip(v)
                .map(|(s, y)| (SLIP_SCALE * s, *y))
                .collect()
        };
        series.push(Series {
            name: format!("model, {:.0} N", c.load_n),
            points: pts(&c.model_fx_n),
            markers: true,
            dashed: false,
            colour: k,
        });
        series.push(Series {
            name: format!("MF 6.1, {:.0} N ({:.2} %)", c.load_n, 100.0 * c.rms_rel),
            points: pts(&c.mf_fx_n),
            markers: false,
            dashed: false,
            colour: k,
        });
    }
    xy_svg(
        &format!("{}: F_x on ice at {} °C", f.tire, f.ice_temp_c),
        SLIP_LABEL,
        "F_x (N)",
        &series,
        Some(0.0),
    )
}

fn markdown(e: &TirExport, source: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Magic Formula 6.1 export: {}\n", e.experiment);
    let synthetic = if e.synthetic { ", SYNTHETIC" } else { "" };
    let _ = writeln!(
        md,
        "From {source} ({campaign}{synthetic}). {variant} Each `.tir` file holds the pure-longitudinal Magic Formula 6.1 fitted to the model's F_x over slip −{s}…{s} ({n} points per tested load) at one ice condition; MF 6.1 has no ice temperature, so one file per condition.\n",
        campaign = e.campaign,
        variant = e.variant,
        s = e.slip_max,
        n = e.points
    );
    let _ = writeln!(
        md,
        "| file | tire | ice (°C) | speed (m/s) | FNOMIN (N) | loads | RMS of MF − model (% of peak \\|F_x\\|, worst load) |\n|---|---|---|---|---|---|---|"
    );
    for f in &e.files {
        let _ = writeln!(
            md,
            "| [{0}]({0}) | {1} | {2} | {3} | {4:.0} | {5} | {6:.2} |",
            f.file,
            f.tire,
            f.ice_temp_c,
            f.speed_mps,
            f.fnomin_n,
            f.curves.len(),
            100.0 * f.rms_rel_max
        );
    }
    for f in &e.files {
        let _ = writeln!(md, "\n## {}\n", f.file);
        let _ = writeln!(md, "![{0}]({0}.svg)\n", f.file.trim_end_matches(".tir"));
        let _ = writeln!(
            md,
            "Fitted: {}; the solver: {}.\n",
            f.fitted.join(", "),
            f.status
        );
        for w in &f.warnings {
            let _ = writeln!(md, "- warning: {w}");
        }
    }
    md
}

/// Writes the export folder; returns the files written.
pub fn write_tir_export(
    e: &TirExport,
    source: &str,
    radius_m: f64,
    dir: &Path,
) -> Result<Vec<PathBuf>, IoError> {
    let mut written = Vec::new();
    for f in &e.files {
        let path = dir.join(&f.file);
        write_atomic(&path, tir_text(e, f, source, radius_m).as_bytes())?;
        written.push(path);
        let path = dir.join(format!("{}.svg", f.file.trim_end_matches(".tir")));
        let svg =
            picture(f).map_err(|err| IoError::in_file(&path, format!("cannot draw: {err}")))?;
        write_atomic(&path, svg.as_bytes())?;
        written.push(path);
    }
    let path = dir.join("export.json");
    let json = super::record_json(e, &path)?;
    write_atomic(&path, format!("{json}\n").as_bytes())?;
    written.push(path);
    let md = markdown(e, source);
    let path = dir.join("export.md");
    write_atomic(&path, md.as_bytes())?;
    written.push(path);
    let path = dir.join("export.html");
    let html = super::page::markdown_page(
        &format!("Magic Formula 6.1 export: {}", e.experiment),
        &md,
        "<p>The same as data: <a href=\"export.json\">export.json</a>, and the <code>.tir</code> files above.</p>\n",
    );
    write_atomic(&path, html.as_bytes())?;
    written.push(path);
    Ok(written)
}
