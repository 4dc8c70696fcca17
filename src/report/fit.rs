//! A fit's report folder: `fit.json`, `params.toml`, `residuals.csv`/`.parquet`,
//! `report.md` and pictures (measured vs predicted against slip, residuals,
//! profiles). Every file goes through a temporary file and a rename.

use super::plot::{xy_svg, Series};
use super::table::write_table;
use crate::calibrate::fit::{ExperimentFit, TireFit};
use crate::calibrate::uncertainty::NotIdentifiable;
use crate::io::atomic::write_atomic;
use crate::io::params::{self, ParamSets};
use crate::io::IoError;
use polars::prelude::{Column, DataFrame};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub(crate) fn reason_text(n: &NotIdentifiable, tf: &TireFit) -> String {
    match n {
        NotIdentifiable::AtBound => "pinned at a bound".into(),
        NotIdentifiable::FlatColumn { norm } => format!("no data depends on it (‖J‖ = {norm:.1e})"),
        NotIdentifiable::Imprecise { rel_stderr } => format!(
            "relative stderr {} % exceeds {} %: the data do not bound it",
            sig(100.0 * rel_stderr),
            100.0 * crate::calibrate::uncertainty::MAX_REL_STDERR
        ),
        NotIdentifiable::IntervalAtBound { upper } => format!(
            "its 95 % interval reaches the {} bound{}",
            if *upper { "upper" } else { "lower" },
            if *upper { " or infinity" } else { "" }
        ),
        NotIdentifiable::FlatCombination {
            singular_ratio,
            with,
        } => {
            let names: Vec<&str> = with.iter().map(|&k| tf.free[k].param.name()).collect();
            format!(
                "in a nearly flat combination{} (singular value {singular_ratio:.1e} of the largest)",
                if names.is_empty() { String::new() } else { format!(" with {}", names.join(", ")) }
            )
        }
    }
}

/// fit.json as a value.
pub fn fit_json(f: &ExperimentFit) -> Value {
    let mut tires = Map::new();
    for tf in &f.tires {
        let best = tf.best_run();
        let mut params = Map::new();
        let unc = tf.uncertainty.as_ref();
        for (k, fp) in tf.free.iter().enumerate() {
            let spec = &tf.specs[k];
            let u = unc.map(|u| &u.params[k]);
            let value = u.map_or(
                fp.transform
                    .to_param(best.z.get(k).copied().unwrap_or(f64::NAN)),
                |u| u.value,
            );
            let mut o = json!({
                "value": value,
                "stderr": u.and_then(|u| u.stderr),
                "vary": true,
                "at_bound": u.is_some_and(|u| u.at_bound),
                "identifiable": u.is_some_and(|u| u.not_identifiable.is_none()),
                "start": tf.starts_si[k],
                "min": spec.min,
                "max": spec.max,
                "unit": fp.param.unit(),
                "log_space": fp.transform == crate::calibrate::problem::Transform::Log,
            });
            if let Some((lo, hi)) = u.and_then(|u| u.ci95) {
                o["ci95"] = json!([lo, hi]);
            }
            if let Some(u) = u.filter(|u| u.at_bound) {
                // The active side: the bound the value sits on.
                let lower = (u.value - spec.min).abs() <= (spec.max - u.value).abs();
                o["bound_side"] = json!(if lower { "lower" } else { "upper" });
            }
            if let Some(n) = u.and_then(|u| u.not_identifiable.as_ref()) {
                o["not_identifiable_reason"] = json!(reason_text(n, tf));
            }
            if let Some(p) = tf.profiles.iter().find(|p| p.param == fp.param) {
                o["profile_ci95"] = json!([p.ci95.0, p.ci95.1]);
            }
            if let Some(t) = f.truth.get(&tf.tire).and_then(|t| t.get(&fp.param)) {
                o["truth"] = json!(t);
            }
            params.insert(fp.param.name().to_string(), o);
        }
        for (p, v) in &tf.fixed {
            params.insert(
                p.name().to_string(),
                json!({"value": v, "stderr": null, "vary": false, "unit": p.unit()}),
            );
        }
        let mut corr = Map::new();
        if let Some(u) = unc {
            for (a, fa) in tf.free.iter().enumerate() {
                let mut row = Map::new();
                for (b, fb) in tf.free.iter().enumerate() {
                    if a != b {
                        if let Some(c) = u.correlation[a][b] {
                            row.insert(fb.param.name().to_string(), json!(c));
                        }
                    }
                }
                corr.insert(fa.param.name().to_string(), Value::Object(row));
            }
        }
        // Covariance of the inputs that have a standard error, in their SI units:
        // cov_ab = ρ_ab σ_a σ_b (first order in the log-space inputs' values).
        let mut cov = Map::new();
        if let Some(u) = unc {
            for (a, fa) in tf.free.iter().enumerate() {
                let mut row = Map::new();
                for (b, fb) in tf.free.iter().enumerate() {
                    let c = if a == b {
                        u.params[a].stderr.map(|s| s * s)
                    } else {
                        u.correlation[a][b]
                            .zip(u.params[a].stderr.zip(u.params[b].stderr))
                            .map(|(r, (sa, sb))| r * sa * sb)
                    };
                    if let Some(c) = c {
                        row.insert(fb.param.name().to_string(), json!(c));
                    }
                }
                if !row.is_empty() {
                    cov.insert(fa.param.name().to_string(), Value::Object(row));
                }
            }
        }
        let at_best = tf.starts_at_best();
        let mut t = json!({
            "status": tf.status.name(),
            "n_data": unc.map(|u| u.n_data),
            "n_free": tf.free.len(),
            "chi2": unc.map(|u| u.chi2),
            "reduced_chi2": unc.map(|u| u.reduced_chi2),
            "aic": unc.map(|u| u.aic),
            "bic": unc.map(|u| u.bic),
            "condition_number": unc.map(|u| u.condition_number),
            "covariance_scaled_by_reduced_chi2": unc.map(|u| u.scale_covar),
            "iterations": best.iterations,
            "evaluations": tf.runs.iter().map(|r| r.evaluations).sum::<u64>(),
            "jacobians": tf.runs.iter().map(|r| r.jacobians).sum::<u64>(),
            "starts": tf.runs.len(),
            "starts_at_best": at_best,
            "params": params,
            "correlation": corr,
            "covariance": cov,
            "cost": best.cost,
            "warnings": tf.warnings,
            "quality_warnings": crate::calibrate::quality::warnings(tf),
        });
        if let Some(r) = tf.status.reason() {
            t["reason"] = json!(r);
        }
        t["solver"] = json!(tf
            .settings
            .describe()
            .into_iter()
            .map(|(k, v)| (k.to_string(), Value::String(v)))
            .collect::<Map<String, Value>>());
        tires.insert(tf.tire.clone(), t);
    }
    json!({
        "experiment": f.name,
        "campaign": f.campaign,
        "synthetic_campaign": f.synthetic,
        "loss": f.loss.name(),
        "film": match f.film { crate::io::experiment::FilmChoice::Approx => "approx", _ => "ode" },
        "fitted_speed_range_mps": [f.speed_range.0, f.speed_range.1],
        "campaign_warnings": f.campaign_warnings,
        "tires": tires,
    })
}

fn residual_table(f: &ExperimentFit) -> polars::prelude::PolarsResult<DataFrame> {
    let rows: Vec<(&str, &crate::calibrate::fit::ResidualRow)> = f
        .tires
        .iter()
        .flat_map(|t| t.residuals.iter().map(move |r| (t.tire.as_str(), r)))
        .collect();
    let s = |g: fn(&(&str, &crate::calibrate::fit::ResidualRow)) -> String| {
        rows.iter().map(g).collect::<Vec<_>>()
    };
    let n = |g: fn(&(&str, &crate::calibrate::fit::ResidualRow)) -> f64| {
        rows.iter().map(g).collect::<Vec<_>>()
    };
    DataFrame::new(
        rows.len(),
        vec![
            Column::new("tire".into(), s(|r| r.0.to_string())),
            Column::new("test_id".into(), s(|r| r.1.test_id.clone())),
            Column::new("mode".into(), s(|r| r.1.mode.name().to_string())),
            Column::new("speed_mps".into(), n(|r| r.1.speed)),
            Column::new("slip".into(), n(|r| r.1.slip)),
            Column::new("ice_temp_C".into(), n(|r| r.1.ice_temp_c)),
            Column::new("load_N".into(), n(|r| r.1.load)),
            Column::new("quantity".into(), s(|r| r.1.quantity.to_string())),
            Column::new("measured".into(), n(|r| r.1.measured)),
            Column::new("predicted".into(), n(|r| r.1.predicted)),
            Column::new("sigma".into(), n(|r| r.1.sigma)),
            Column::new("residual".into(), n(|r| r.1.residual)),
            // Raw residual in the quantity's unit (N for forces, K for thermocouples)
            Column::new("raw_residual".into(), n(|r| r.1.predicted - r.1.measured)),
            Column::new("wet_fraction".into(), n(|r| r.1.wet_fraction)),
            Column::new("film_regime".into(), s(|r| r.1.film_regime.clone())),
        ],
    )
}

/// The sets as `params.toml` holds them: per tire the identified inputs and the
/// fixed ones (set by the experiment), and apart the free inputs the data did not
/// identify, with the value the fit ended at and the reason.
pub fn param_sets(f: &ExperimentFit) -> (ParamSets, params::LeftOut) {
    let mut sets = ParamSets::new();
    let mut left_out = params::LeftOut::new();
    for tf in f.tires.iter() {
        let Some(u) = tf.uncertainty.as_ref() else {
            continue;
        };
        let mut s = BTreeMap::new();
        let mut out = Vec::new();
        for (k, fp) in tf.free.iter().enumerate() {
            let p = &u.params[k];
            match &p.not_identifiable {
                None => {
                    s.insert(fp.param, p.value);
                }
                Some(n) => out.push((fp.param, p.value, reason_text(n, tf))),
            }
        }
        for (p, v) in &tf.fixed {
            s.insert(*p, *v);
        }
        sets.insert(tf.tire.clone(), s);
        left_out.insert(tf.tire.clone(), out);
    }
    (sets, left_out)
}

fn plots(f: &ExperimentFit, dir: &Path) -> Result<Vec<String>, IoError> {
    let mut names = Vec::new();
    let draw = |r: Result<String, Box<dyn std::error::Error>>, p: &Path| {
        r.map_err(|e| IoError::in_file(p, format!("cannot draw: {e}")))
    };
    for tf in &f.tires {
        // Friction coefficient |F_x|/F_z against slip, per condition (load, speed, ice).
        let key_of = |r: &crate::calibrate::fit::ResidualRow| {
            (r.load.to_bits(), r.speed.to_bits(), r.ice_temp_c.to_bits())
        };
        let mut conds: Vec<&crate::calibrate::fit::ResidualRow> = Vec::new();
        for r in tf.residuals.iter().filter(|r| r.quantity == "fx_N") {
            if !conds.iter().any(|c| key_of(c) == key_of(r)) {
                conds.push(r);
            }
        }
        let mut series = Vec::new();
        for (ci, c) in conds.iter().enumerate() {
            let key = format!(
                "{} kN, {} m/s, ice {} °C",
                c.load / 1e3,
                c.speed,
                c.ice_temp_c
            );
            let mut rows: Vec<_> = tf
                .residuals
                .iter()
                .filter(|r| r.quantity == "fx_N" && key_of(r) == key_of(c))
                .collect();
            rows.sort_by(|a, b| a.slip.total_cmp(&b.slip));
            series.push(Series {
                name: format!("measured, {key}"),
                points: rows.iter().map(|r| (r.slip, r.measured / r.load)).collect(),
                markers: true,
                colour: ci,
            });
            series.push(Series {
                name: format!("model, {key}"),
                points: rows
                    .iter()
                    .map(|r| (r.slip, r.predicted / r.load))
                    .collect(),
                markers: false,
                colour: ci,
            });
        }
        let name = format!("friction_{}.svg", tf.tire);
        let p = dir.join(&name);
        let svg = draw(
            xy_svg(
                &format!(
                    "Tire {}: measured and predicted |F_x|/F_z against slip",
                    tf.tire
                ),
                "slip ratio s (braking < 0 < traction)",
                "|F_x| / F_z (–)",
                &series,
                None,
            ),
            &p,
        )?;
        write_atomic(&p, svg.as_bytes())?;
        names.push(name);
        // Residuals against slip, forces and thermocouples.
        let series: Vec<Series> = ["fx_N", "dT_C"]
            .iter()
            .enumerate()
            .map(|(i, q)| Series {
                name: if *q == "fx_N" {
                    "force residuals".into()
                } else {
                    "thermocouple residuals".into()
                },
                points: tf
                    .residuals
                    .iter()
                    .filter(|r| r.quantity == *q)
                    .map(|r| (r.slip, r.residual))
                    .collect(),
                markers: true,
                colour: i,
            })
            .collect();
        let name = format!("residuals_{}.svg", tf.tire);
        let p = dir.join(&name);
        let svg = draw(
            xy_svg(
                &format!("Tire {}: weighted residuals", tf.tire),
                "slip ratio s",
                "(predicted − measured)/σ",
                &series,
                Some(0.0),
            ),
            &p,
        )?;
        write_atomic(&p, svg.as_bytes())?;
        names.push(name);
        for pr in &tf.profiles {
            let chi_min = tf.uncertainty.as_ref().map_or(0.0, |u| u.chi2);
            let s2 = tf.uncertainty.as_ref().map_or(1.0, |u| {
                if u.scale_covar {
                    u.reduced_chi2
                } else {
                    1.0
                }
            });
            let series = vec![Series {
                name: "χ² − χ²_min (others refitted)".into(),
                points: pr.points.iter().map(|&(v, c)| (v, c - chi_min)).collect(),
                markers: false,
                colour: 0,
            }];
            let name = format!("profile_{}_{}.svg", tf.tire, pr.param.name());
            let p = dir.join(&name);
            let svg = draw(
                xy_svg(
                    &format!(
                        "Tire {}: profile of {} (dashed: 95 % level)",
                        tf.tire,
                        pr.param.name()
                    ),
                    &format!("{} ({})", pr.param.name(), pr.param.unit()),
                    "Δχ²",
                    &series,
                    Some(3.841458820694124 * s2),
                ),
                &p,
            )?;
            write_atomic(&p, svg.as_bytes())?;
            names.push(name);
        }
    }
    Ok(names)
}

fn fmt(v: f64) -> String {
    sig(v)
}

/// Significant digits shown for every number of a report (never fixed decimals).
pub const SIGNIFICANT: i32 = 5;

/// `v` with [`SIGNIFICANT`] significant digits: positional for 1e-3 ≤ |v| < 1e5,
/// scientific otherwise (0.0012993, 75.063, 1.2993e-6).
pub fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        format!("{v:.*}", (SIGNIFICANT - 1 - e).max(0) as usize)
    } else {
        format!("{v:.*e}", (SIGNIFICANT - 1) as usize)
    }
}

fn report_md(f: &ExperimentFit, pictures: &[String]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Fit report: {}\n", f.name);
    let _ = writeln!(
        md,
        "Campaign `{}`{}; loss `{}`; film `{}`. Fitted speeds {}–{} m/s: predictions outside that \
         range extrapolate (docs/model.md §9: μ_dry scales as 1/√V_t and under-predicts road-speed friction \
         when fitted at a slow rig).\n",
        f.campaign,
        if f.synthetic { " (**synthetic**: truth shown beside the fit)" } else { "" },
        f.loss.name(),
        match f.film { crate::io::experiment::FilmChoice::Approx => "approx", _ => "ode" },
        f.speed_range.0,
        f.speed_range.1
    );
    if !f.campaign_warnings.is_empty() {
        let _ = writeln!(
            md,
            "**Campaign warnings** ({}; `atiim validate` lists the same):\n",
            f.campaign_warnings.len()
        );
        for w in &f.campaign_warnings {
            let _ = writeln!(md, "- {w}");
        }
        let _ = writeln!(md);
    }
    for tf in &f.tires {
        let _ = writeln!(md, "## Tire {}\n", tf.tire);
        let best = tf.best_run();
        let _ = writeln!(
            md,
            "Status: **{}**{}.\n",
            tf.status.name(),
            tf.status
                .reason()
                .map(|r| format!(" ({r})"))
                .unwrap_or_default()
        );
        if !tf.status.is_success() {
            let _ = writeln!(
                md,
                "> **Warning**: the best start did not converge; its values are where the solver stopped, not an optimum.\n"
            );
        }
        let _ = writeln!(
            md,
            "Solver: bounded Levenberg–Marquardt, {}.\n",
            tf.settings
                .describe()
                .into_iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        for w in crate::calibrate::quality::warnings(tf) {
            let _ = writeln!(md, "> **Warning: {w}.**\n");
        }
        if let Some(u) = &tf.uncertainty {
            let _ = writeln!(md, "| statistic | value |\n|---|---|");
            let _ = writeln!(md, "| data / free inputs | {} / {} |", u.n_data, u.n_free);
            let _ = writeln!(
                md,
                "| χ² | {} |\n| reduced χ² | {} |\n| AIC | {} |\n| BIC | {} |",
                fmt(u.chi2),
                fmt(u.reduced_chi2),
                fmt(u.aic),
                fmt(u.bic)
            );
            let _ = writeln!(
                md,
                "| condition number (column-normalised J) | {} |",
                fmt(u.condition_number)
            );
            let _ = writeln!(
                md,
                "| evaluations (all starts) | {} residual, {} Jacobian |\n| starts at the best cost | {} of {} |\n| iterations of the best start | {} |",
                tf.runs.iter().map(|r| r.evaluations).sum::<u64>(),
                tf.runs.iter().map(|r| r.jacobians).sum::<u64>(),
                tf.starts_at_best(),
                tf.runs.len(),
                best.iterations
            );
            let _ = writeln!(
                md,
                "\nCovariance {} (lmfit's default is scaled).\n",
                if u.scale_covar {
                    "scaled by the reduced χ²"
                } else {
                    "not scaled"
                }
            );
            let truth = f.truth.get(&tf.tire);
            let _ = writeln!(
                md,
                "| input | value | ± stderr | rel. | 95 % interval | profile 95 % | start | bounds | flags |{}\n|---|---|---|---|---|---|---|---|---|{}",
                if truth.is_some() { " truth | (fit − truth)/σ |" } else { "" },
                if truth.is_some() { "---|---|" } else { "" }
            );
            for (k, fp) in tf.free.iter().enumerate() {
                let p = &u.params[k];
                let flags = match &p.not_identifiable {
                    None => "identifiable".to_string(),
                    Some(n) => format!("**not identifiable**: {}", reason_text(n, tf)),
                };
                let prof = tf.profiles.iter().find(|q| q.param == fp.param).map_or(
                    "—".to_string(),
                    |q| {
                        format!(
                            "[{}, {}]",
                            q.ci95.0.map_or("…".into(), fmt),
                            q.ci95.1.map_or("…".into(), fmt)
                        )
                    },
                );
                let mut line = format!(
                    "| {} ({}) | {} | {} | {} | {} | {} | {} | [{}, {}] | {} |",
                    fp.param.name(),
                    fp.param.unit(),
                    fmt(p.value),
                    p.stderr.map_or("—".into(), fmt),
                    p.stderr.map_or("—".into(), |s| format!(
                        "{:.1} %",
                        100.0 * s / p.value.abs()
                    )),
                    p.ci95
                        .map_or("—".into(), |(a, b)| format!("[{}, {}]", fmt(a), fmt(b))),
                    prof,
                    fmt(tf.starts_si[k]),
                    fmt(tf.specs[k].min),
                    fmt(tf.specs[k].max),
                    flags
                );
                if let Some(t) = truth {
                    let tv = t.get(&fp.param).copied();
                    line.push_str(&format!(
                        " {} | {} |",
                        tv.map_or("—".into(), fmt),
                        match (tv, p.stderr) {
                            (Some(tv), Some(s)) if s > 0.0 => format!("{:+.2}", (p.value - tv) / s),
                            _ => "—".into(),
                        }
                    ));
                }
                let _ = writeln!(md, "{line}");
            }
            for (p, v) in &tf.fixed {
                let _ = writeln!(
                    md,
                    "| {} ({}) | {} | fixed | | | | | | |",
                    p.name(),
                    p.unit(),
                    fmt(*v)
                );
            }
            let id: Vec<usize> = (0..tf.free.len())
                .filter(|&k| u.params[k].not_identifiable.is_none())
                .collect();
            if id.len() > 1 {
                let _ = writeln!(md, "\nCorrelations (identifiable inputs):\n");
                let head: Vec<&str> = id.iter().map(|&k| tf.free[k].param.name()).collect();
                let _ = writeln!(
                    md,
                    "| | {} |\n|---|{}",
                    head.join(" | "),
                    "---|".repeat(id.len())
                );
                for &a in &id {
                    let cells: Vec<String> = id
                        .iter()
                        .map(|&b| u.correlation[a][b].map_or("—".into(), |c| format!("{c:+.3}")))
                        .collect();
                    let _ = writeln!(
                        md,
                        "| {} | {} |",
                        tf.free[a].param.name(),
                        cells.join(" | ")
                    );
                }
            }
        }
        if !tf.warnings.is_empty() {
            let _ = writeln!(md, "\nWarnings:\n");
            for w in &tf.warnings {
                let _ = writeln!(md, "- {w}");
            }
        }
        let _ = writeln!(md);
        for p in pictures
            .iter()
            .filter(|p| p.contains(&format!("_{}", tf.tire)))
        {
            let _ = writeln!(md, "![{p}]({p})");
        }
        let _ = writeln!(md);
        let wet = tf
            .residuals
            .iter()
            .filter(|r| r.quantity == "fx_N" && r.wet_fraction > 0.0)
            .count();
        let n = tf.residuals.iter().filter(|r| r.quantity == "fx_N").count();
        let _ = writeln!(
            md,
            "{wet} of {n} force tests have wet contact at the fitted inputs.\n"
        );
    }
    md
}

/// Writes the whole folder; returns the paths written.
pub fn write_fit_report(f: &ExperimentFit, dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let mut out = Vec::new();
    let json = serde_json::to_string_pretty(&fit_json(f)).expect("JSON values serialise");
    let p = dir.join("fit.json");
    write_atomic(&p, json.as_bytes())?;
    out.push(p);
    let (sets, left_out) = param_sets(f);
    let p = dir.join("params.toml");
    let header = format!(
        "Inputs of experiment `{}` (atiim fit), SI units: the identified ones and those the\nexperiment fixed; ready for `simulate --params` and an experiment's `fixed`. Inputs\nthe data did not identify are commented out with the reason and listed in\n`not_identified`; `fixed =` refuses such a file unless the experiment sets\n`fixed_allow_unidentified = true` (then those inputs are taken as the experiment says).",
        f.name
    );
    write_atomic(
        &p,
        params::to_text_marked(&sets, &left_out, &header).as_bytes(),
    )?;
    out.push(p);
    let mut df = residual_table(f).map_err(|e| {
        IoError::in_file(
            &dir.join("residuals.csv"),
            format!("cannot build the table: {e}"),
        )
    })?;
    out.extend(write_table(&mut df, dir, "residuals")?);
    let pictures = plots(f, dir)?;
    let md = report_md(f, &pictures);
    let p = dir.join("report.md");
    write_atomic(&p, md.as_bytes())?;
    out.push(p);
    out.extend(pictures.iter().map(|n| dir.join(n)));
    out.extend(super::html::write_html(f, dir, &pictures)?);
    Ok(out)
}
