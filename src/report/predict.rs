//! A prediction's folder: `curves.csv`/`.parquet` (one row per tire and grid point:
//! conditions, map, μ and its 95 % band, the truth on a synthetic campaign),
//! `predict.json` (the typed record), `predict.svg` (the curves with their bands and
//! the measured points at the held conditions, one colour per tire) and
//! `predict.md`/`.html`: the compounds page — the fitted inputs of every tire side by
//! side (value ± stderr in display units, 95 % intervals, identifiability, truth),
//! then the curves and the held conditions. Every file goes through the atomic writer.

use super::plot::{
    display_label, display_unit as input_unit, xy_band_svg, Band, Series, XyStyle, SLIP_LABEL,
    SLIP_SCALE,
};
use super::table::write_table;
use super::text::short as sig;
use crate::calibrate::record::{FitRecord, ParamRecord};
use crate::format::sig as full;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::model::inputs::Param;
use crate::model::variant::Observation;
use crate::predict::record::{column, PredictRecord};
use crate::predict::{Conditions, CurvePoint, Prediction, TireCurve, Variable};
use crate::units::{to_celsius, to_kn, to_kpa};
use polars::prelude::{Column, DataFrame};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The picture's file name.
pub const PICTURE: &str = "predict.svg";

fn table(p: &Prediction) -> polars::prelude::PolarsResult<DataFrame> {
    let rows: Vec<(&TireCurve, &crate::predict::CurvePoint)> = p
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(move |pt| (c, pt)))
        .collect();
    let n = |g: &dyn Fn(&crate::predict::CurvePoint) -> f64| -> Vec<f64> {
        rows.iter().map(|r| g(r.1)).collect()
    };
    let s = |g: &dyn Fn(&TireCurve, &crate::predict::CurvePoint) -> String| -> Vec<String> {
        rows.iter().map(|r| g(r.0, r.1)).collect()
    };
    DataFrame::new(
        rows.len(),
        vec![
            Column::new("tire".into(), s(&|c, _| c.tire.clone())),
            Column::new("slip".into(), n(&|q| q.conditions.slip)),
            Column::new("speed_mps".into(), n(&|q| q.conditions.speed)),
            Column::new("load_N".into(), n(&|q| q.conditions.load)),
            Column::new(
                "ice_temp_C".into(),
                n(&|q| to_celsius(q.conditions.ice_temp_k)),
            ),
            Column::new(
                "inflation_kPa".into(),
                n(&|q| to_kpa(q.conditions.inflation)),
            ),
            Column::new(
                "tire_temp_C".into(),
                n(&|q| to_celsius(q.conditions.tire_temp_k)),
            ),
            Column::new("mode".into(), s(&|_, q| q.mode.name().to_string())),
            Column::new("map".into(), s(&|_, q| q.map.describe())),
            Column::new("mu".into(), n(&|q| q.mu)),
            Column::new("mu_sd".into(), n(&|q| q.sd)),
            Column::new("mu_lo95".into(), n(&|q| q.lo)),
            Column::new("mu_hi95".into(), n(&|q| q.hi)),
            Column::new("fx_N".into(), n(&|q| q.mu * q.conditions.load)),
            Column::new("fx_lo95_N".into(), n(&|q| q.lo * q.conditions.load)),
            Column::new("fx_hi95_N".into(), n(&|q| q.hi * q.conditions.load)),
            Column::new(
                "mu_truth".into(),
                rows.iter().map(|r| r.1.truth).collect::<Vec<Option<f64>>>(),
            ),
            Column::new("band".into(), s(&|_, _| p.band.name().to_string())),
        ],
    )
}

/// The swept variable's SI value as the picture shows it (slip in %, load in kN,
/// ice temperature in °C).
fn display_x(v: Variable, si: f64) -> f64 {
    match v {
        Variable::Slip => SLIP_SCALE * si,
        Variable::Speed => si,
        Variable::Load => to_kn(si),
        Variable::IceTemp => to_celsius(si),
    }
}

/// The unit [`display_x`] shows a variable in.
fn display_unit(v: Variable) -> &'static str {
    match v {
        Variable::Slip => "%",
        Variable::Speed => "m/s",
        Variable::Load => "kN",
        Variable::IceTemp => "°C",
    }
}

fn axis_label(v: Variable) -> String {
    match v {
        Variable::Slip => format!("{SLIP_LABEL}: braking < 0 < traction"),
        Variable::Speed => "speed V (m/s)".into(),
        Variable::Load => "load F_z (kN)".into(),
        Variable::IceTemp => "ice temperature (°C)".into(),
    }
}

/// The held conditions in display units, the swept one left out, each at four
/// significant digits as a condition group is titled ([`crate::io::conditions`]).
pub fn held_text(c: &Conditions, swept: Variable) -> String {
    let sig = |v: f64| sig(crate::io::conditions::rounded(v));
    let mut parts = Vec::new();
    if swept != Variable::Slip {
        parts.push(format!("slip {} %", sig(SLIP_SCALE * c.slip)));
    }
    if swept != Variable::Speed {
        parts.push(format!("{} m/s", sig(c.speed)));
    }
    if swept != Variable::Load {
        parts.push(format!("{} kN", sig(to_kn(c.load))));
    }
    if swept != Variable::IceTemp {
        parts.push(format!("ice {} °C", sig(to_celsius(c.ice_temp_k))));
    }
    parts.push(format!("{} kPa", sig(to_kpa(c.inflation))));
    parts.push(format!("tire {} °C", sig(to_celsius(c.tire_temp_k))));
    parts.join(", ")
}

/// `f` of each grid point, with a gap (a NaN point, which the plot leaves open)
/// where the direct observation's curve jumps: between points of different modes
/// (braking, free rolling, traction), whose F_x/F_z flips sign at s = 0.
fn with_gaps<T: Copy>(
    p: &Prediction,
    c: &TireCurve,
    f: impl Fn(&CurvePoint) -> T,
    gap: T,
) -> Vec<T> {
    let jumps = p.observation == Observation::Direct;
    let mut out = Vec::with_capacity(c.points.len());
    for (i, q) in c.points.iter().enumerate() {
        if jumps && i > 0 && c.points[i - 1].mode != q.mode {
            out.push(gap);
        }
        out.push(f(q));
    }
    out
}

fn picture(p: &Prediction) -> Result<String, Box<dyn std::error::Error>> {
    let v = p.sweep.variable;
    let mut bands = Vec::new();
    let mut series = Vec::new();
    for (k, c) in p.curves.iter().enumerate() {
        let x = |q: &CurvePoint| display_x(v, q.conditions.get(v));
        bands.push(Band {
            name: format!("tire {}: 95 % band ({})", c.tire, p.band.name()),
            points: with_gaps(p, c, |q| (x(q), q.lo, q.hi), (f64::NAN, f64::NAN, f64::NAN)),
            colour: k,
        });
        series.push(Series {
            name: format!("tire {}: model", c.tire),
            points: with_gaps(p, c, |q| (x(q), q.mu), (f64::NAN, f64::NAN)),
            markers: false,
            dashed: false,
            colour: k,
        });
        // A synthetic campaign's truth: the model at the true inputs, dashed, so the
        // picture shows how far the fitted curve is from the one the data came from.
        if c.points.iter().all(|q| q.truth.is_some()) && !c.points.is_empty() {
            series.push(Series {
                name: format!("tire {}: truth (synthetic campaign)", c.tire),
                points: with_gaps(
                    p,
                    c,
                    |q| (x(q), q.truth.unwrap_or(f64::NAN)),
                    (f64::NAN, f64::NAN),
                ),
                markers: false,
                dashed: true,
                colour: k,
            });
        }
        if !c.measured.is_empty() {
            series.push(Series {
                name: format!("tire {}: measured ({})", c.tire, c.measured.len()),
                points: c
                    .measured
                    .iter()
                    .map(|m| (display_x(v, m.x), m.mu))
                    .collect(),
                markers: true,
                dashed: false,
                colour: k,
            });
        }
    }
    let held: Vec<String> = p
        .curves
        .iter()
        .map(|c| format!("{}: {}", c.tire, held_text(&c.held, v)))
        .collect();
    let title = if held.len() == 1 {
        format!("{}: F_x/F_z, {}", p.experiment, held[0])
    } else if let (Some(_), Some(c)) = (&p.held_choice, p.curves.first()) {
        format!(
            "{}: predicted F_x/F_z against {}, ice {} °C (where the compounds differ most)",
            p.experiment,
            v.name(),
            crate::predict::ice_celsius_text(c.held.ice_temp_k)
        )
    } else {
        format!("{}: predicted F_x/F_z against {}", p.experiment, v.name())
    };
    xy_band_svg(
        &title,
        &axis_label(v),
        "F_x / F_z (–): braking < 0 < traction",
        &bands,
        &series,
        Some(0.0),
        &XyStyle::default(),
    )
}

/// The page's title.
pub fn title(p: &Prediction) -> String {
    format!("Compounds side by side: {}", p.experiment)
}

/// A value of `param` in SI as the compounds table shows it (d in mm, l in µm, the
/// others as they are), with [`full`]'s significant digits.
pub fn shown(param: Param, si: f64) -> String {
    full(si * input_unit(param).0)
}

/// One cell of the compounds table: value ± stderr, the Wald and profile 95 %
/// intervals, identifiability and (synthetic campaign) the truth, as lines.
fn compound_cell(param: Param, r: &ParamRecord) -> String {
    let v = |x: f64| shown(param, x);
    if !r.vary {
        return format!(
            "{} (held{})",
            v(r.value),
            r.source
                .as_deref()
                .map(|s| format!(", from {s}"))
                .unwrap_or_default()
        );
    }
    if r.identifiable == Some(false) {
        // the data do not determine it: no ± or interval (a stderr of 293 µm on
        // 4.9 µm, or a Wald interval over 100 decades, says nothing), the reason
        // instead
        let mut lines = vec![format!(
            "**{}**{} — not identified: {}",
            v(r.value),
            if r.shared { " (shared)" } else { "" },
            r.not_identifiable_reason
                .as_deref()
                .unwrap_or(r.identifiability.as_str())
        )];
        if let Some(side) = &r.bound_side {
            lines.push(format!("at the {side} bound"));
        }
        if let Some(t) = r.truth {
            lines.push(format!("truth {}", v(t)));
        }
        return lines.join("<br>");
    }
    let mut lines = vec![format!(
        "**{}** ± {}{}",
        v(r.value),
        r.stderr.map_or("—".into(), v),
        if r.shared { " (shared)" } else { "" }
    )];
    lines.push(format!(
        "Wald {}",
        r.ci95
            .map_or("—".into(), |[a, b]| format!("[{}, {}]", v(a), v(b)))
    ));
    if let Some([lo, hi]) = r.profile_ci95 {
        lines.push(format!(
            "profile [{}, {}]",
            lo.map_or("open below".into(), v),
            hi.map_or("open above".into(), v)
        ));
    }
    lines.push(match r.identifiable {
        Some(false) => format!(
            "not identified: {}",
            r.not_identifiable_reason
                .as_deref()
                .unwrap_or(r.identifiability.as_str())
        ),
        _ => r.identifiability.clone(),
    });
    if let Some(side) = &r.bound_side {
        lines.push(format!("at the {side} bound"));
    }
    if let Some(t) = r.truth {
        lines.push(format!("truth {}", v(t)));
    }
    lines.join("<br>")
}

/// "Compounds side by side": a row per input free for some tire, a column per tire
/// of the prediction, from the fit the prediction used.
fn compounds_md(md: &mut String, p: &Prediction, fit: &FitRecord) {
    let tires: Vec<(&str, Option<&crate::calibrate::record::TireRecord>)> = p
        .curves
        .iter()
        .map(|c| (c.tire.as_str(), fit.tires.get(&c.tire)))
        .collect();
    let free: Vec<Param> = Param::ALL
        .into_iter()
        .filter(|q| {
            tires.iter().any(|(_, t)| {
                t.and_then(|t| t.params.get(q.name()))
                    .is_some_and(|r| r.vary)
            })
        })
        .collect();
    let _ = writeln!(md, "## Compounds side by side\n");
    let _ = writeln!(
        md,
        "Each tire's fitted inputs from the fit this prediction used (the same as its fit report's fit.json): the value ± standard error, d in mm and l in µm, the others as fit.json has them; the 95 % interval from the covariance (Wald) and, where the fit profiled it, the profile-likelihood interval (an end the profile did not reach is open); then whether the data identify the input{}.\n",
        if p.synthetic { ", and the synthetic campaign's true value" } else { "" }
    );
    let _ = write!(md, "| input |");
    for (t, _) in &tires {
        let _ = write!(md, " tire {t} |");
    }
    let _ = writeln!(md, "\n|---|{}", "---|".repeat(tires.len()));
    for q in &free {
        let _ = write!(md, "| {} |", display_label(*q));
        for (_, t) in &tires {
            let cell = t
                .and_then(|t| t.params.get(q.name()))
                .map_or("—".into(), |r| compound_cell(*q, r));
            let _ = write!(md, " {cell} |");
        }
        let _ = writeln!(md);
    }
    let _ = write!(md, "| status |");
    for (_, t) in &tires {
        let status = t.map_or("no fit".into(), |t| {
            let chi = t
                .statistics
                .reduced_chi2
                .map(|c| format!("<br>reduced χ² {}", full(c)))
                .unwrap_or_default();
            format!("{}{chi}", t.status)
        });
        let _ = write!(md, " {status} |");
    }
    // (the fits' quality warnings are among the prediction's, above the table)
    let _ = writeln!(md, "\n");
}

fn markdown(p: &Prediction, fit: &FitRecord) -> String {
    let v = p.sweep.variable;
    let mut md = format!("# {}\n\n", title(p));
    let _ = writeln!(
        md,
        "{}Experiment `{}` on campaign {}; the fitted model swept over {} = {} … {} {} ({} points). {}\n",
        if p.synthetic { "**SYNTHETIC campaign.** " } else { "" },
        p.experiment_file.display(),
        p.campaign,
        v.name(),
        sig(display_x(v, p.sweep.lo)),
        sig(display_x(v, p.sweep.hi)),
        display_unit(v),
        p.sweep.n,
        p.variant
    );
    if let Some(why) = &p.held_choice {
        let _ = writeln!(md, "**Held ice temperature** — {why}.\n");
    }
    let _ = writeln!(md, "**Band: {}** — {}.\n", p.band.name(), p.band.sentence());
    let _ = writeln!(
        md,
        "The curve is F_x/F_z signed as Eq. 30 (braking < 0 < traction){}.\n",
        match p.observation {
            crate::model::variant::Observation::Direct =>
                ": the direct observation predicts μ_total F_z, given the slip's sign (traction at s = 0)",
            crate::model::variant::Observation::Brush => ": the brush observation's signed force",
        }
    );
    for w in &p.warnings {
        let _ = writeln!(md, "> {w}\n");
    }
    compounds_md(&mut md, p, fit);
    let _ = writeln!(md, "## Predicted curves\n\n![{PICTURE}]({PICTURE})\n");
    let _ = writeln!(md, "## Held conditions\n");
    let _ = writeln!(
        md,
        "| tire | held | from | maps | measured points | band |\n|---|---|---|---|---|---|"
    );
    for c in &p.curves {
        let measured = c
            .points
            .iter()
            .filter(|q| q.map != crate::predict::MapSource::Synthetic)
            .count();
        let given: Vec<&str> = c.given.iter().map(|g| g.name()).collect();
        let _ = writeln!(
            md,
            "| {} | {} | test {}{} | {} measured, {} synthetic | {} | {}{} |",
            c.tire,
            held_text(&c.held, v),
            c.typical_test,
            if given.is_empty() {
                String::new()
            } else {
                format!("; given: {}", given.join(", "))
            },
            measured,
            c.points.len() - measured,
            c.measured.len(),
            p.band.name(),
            match (c.draws, &c.draws_source) {
                (Some(n), Some(from)) => format!(" ({n} draws, {from})"),
                (Some(n), None) => format!(" ({n} draws)"),
                _ => String::new(),
            }
        );
    }
    let _ = writeln!(
        md,
        "\n## Files\n\n`curves.csv`/`curves.parquet`: one row per tire and grid point (`{}` the swept column; SI, ice and tire temperature in °C, inflation in kPa), the map it ran on, `mu` with `mu_sd`, `mu_lo95`, `mu_hi95`{}; `predict.json`: the same as a record.",
        column(v),
        if p.synthetic { ", and `mu_truth` at the campaign's true parameters" } else { "" }
    );
    md
}

/// Writes the prediction into `dir`, its compounds table from `fit` (the record of
/// the fit the prediction used); returns the paths written.
pub fn write_predict_report(
    p: &Prediction,
    fit: &FitRecord,
    dir: &Path,
) -> Result<Vec<PathBuf>, IoError> {
    std::fs::create_dir_all(dir).map_err(|source| IoError::Os {
        file: dir.to_path_buf(),
        action: "cannot create",
        source,
    })?;
    let mut written = Vec::new();
    let mut df = table(p).map_err(|e| {
        IoError::in_file(
            &dir.join("curves.csv"),
            format!("cannot build the table: {e}"),
        )
    })?;
    written.extend(write_table(&mut df, dir, "curves")?);
    let path = dir.join("predict.json");
    let text = super::record_json(&PredictRecord::new(p), &path)?;
    write_atomic(&path, format!("{text}\n").as_bytes())?;
    written.push(path);
    let path = dir.join(PICTURE);
    let svg = picture(p).map_err(|e| IoError::in_file(&path, format!("cannot draw: {e}")))?;
    write_atomic(&path, svg.as_bytes())?;
    written.push(path);
    let md = markdown(p, fit);
    let path = dir.join("predict.md");
    write_atomic(&path, md.as_bytes())?;
    written.push(path);
    let path = dir.join("predict.html");
    let html = super::page::markdown_page(
        &title(p),
        &md,
        "<p>The same as tables: <a href=\"predict.md\">predict.md</a>, <a href=\"curves.csv\">curves.csv</a>, <a href=\"curves.parquet\">curves.parquet</a>, <a href=\"predict.json\">predict.json</a>.</p>\n",
    );
    write_atomic(&path, html.as_bytes())?;
    written.push(path);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_identified_input_shows_its_reason_not_a_meaningless_interval() {
        // issue 32: l printed "4.9258 ± 293.27 µm, Wald [1.0321e-50, 2.3508e51]"
        let r: ParamRecord = serde_json::from_value(serde_json::json!({
            "value": 4.9258e-6, "stderr": 2.9327e-4, "vary": true, "unit": "m",
            "identifiability": "not identifiable", "identifiable": false,
            "not_identifiable_reason": "l enters the film only in regime 3",
            "ci95": [1.0321e-56, 2.3508e45], "truth": 6.5e-6
        }))
        .unwrap();
        let cell = compound_cell(Param::L, &r);
        assert!(
            cell.starts_with("**4.9258** — not identified: l enters the film only in regime 3"),
            "{cell}"
        );
        assert!(!cell.contains('±') && !cell.contains("Wald"), "{cell}");
        assert!(cell.ends_with("truth 6.5000"), "{cell}");
    }
}
