//! A fit's report folder: `fit.json`, `params.toml`, `residuals.csv`/`.parquet`,
//! `report.md` and pictures (measured vs predicted against slip, residuals,
//! profiles). Every file goes through a temporary file and a rename.

use super::plot::{
    display_label, display_unit, xy_svg, xy_svg_with, Series, XyStyle, SLIP_LABEL, SLIP_SCALE,
};
use super::table::write_table;
use super::text::{profile_interval, speeds_text, with_display};
use crate::calibrate::fit::{ExperimentFit, Observed};
use crate::calibrate::record::FitRecord;
use crate::calibrate::result::{Identifiability, ParamRow};
use crate::io::atomic::write_atomic;
use crate::io::conditions::ConditionGroups;
use crate::io::params::{self, ParamSets};
use crate::io::IoError;
use crate::parameters::Prior;
use polars::prelude::{Column, DataFrame};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// fit.json as a value: the typed record ([`FitRecord`]) serialised.
pub fn fit_json(f: &ExperimentFit) -> Value {
    serde_json::to_value(FitRecord::new(f)).expect("a FitRecord serialises")
}

/// residuals.csv as a table: one row per datum of every tire (also handed to the
/// Python module's `fit().residuals`).
pub fn residual_table(f: &ExperimentFit) -> polars::prelude::PolarsResult<DataFrame> {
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
            // The force as the rig recorded it, with its sign (empty on ΔT rows)
            Column::new(
                "fx_measured_signed_N".into(),
                rows.iter()
                    .map(|r| r.1.fx_signed)
                    .collect::<Vec<Option<f64>>>(),
            ),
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
    for tf in f.tires.iter().filter(|t| t.uncertainty.is_some()) {
        // Only what the fit determined (by the data or a prior) and what it held
        // fixed; the rest are written as comments with their reason.
        let mut s = BTreeMap::new();
        let mut out = Vec::new();
        for r in &tf.rows {
            match (&r.identifiability, r.vary) {
                (_, false)
                | (Identifiability::Identifiable, _)
                | (Identifiability::PriorDetermined(_), _) => {
                    s.insert(r.param, r.value);
                }
                (other, true) => out.push((
                    r.param,
                    r.value,
                    other.reason().unwrap_or(other.name()).to_string(),
                )),
            }
        }
        sets.insert(tf.tire.clone(), s);
        left_out.insert(tf.tire.clone(), out);
    }
    (sets, left_out)
}

/// Each tire's standard errors, for params.toml's comments.
fn stderrs(f: &ExperimentFit) -> params::Stderrs {
    f.tires
        .iter()
        .map(|tf| {
            let m = tf
                .rows
                .iter()
                .filter_map(|r| r.stderr.map(|e| (r.param, e)))
                .collect();
            (tf.tire.clone(), m)
        })
        .collect()
}

/// report.md's "Largest residuals" section.
fn largest_md(md: &mut String, f: &ExperimentFit) {
    let (head, rows) = super::html::largest_residual_cells(f);
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "## Largest residuals

The {} data rows with the largest |z| = |(predicted − measured)/σ| over every tire (the rows of residuals.csv; measured and predicted in N for `fx_N`, K for `dT_C`):
",
        rows.len()
    );
    let _ = writeln!(
        md,
        "| {} |\n|{}",
        head.join(" | "),
        "---|".repeat(head.len())
    );
    for r in rows {
        let _ = writeln!(md, "| {} |", r.join(" | "));
    }
    let _ = writeln!(md);
}

fn plots(f: &ExperimentFit, groups: &ConditionGroups, dir: &Path) -> Result<Vec<String>, IoError> {
    let mut names = Vec::new();
    let draw = |r: Result<String, Box<dyn std::error::Error>>, p: &Path| {
        r.map_err(|e| IoError::in_file(p, format!("cannot draw: {e}")))
    };
    for tf in &f.tires {
        // Friction coefficient |F_x|/F_z against slip, per condition group.
        let mut series = Vec::new();
        for (ci, (key, rows)) in super::html::conditions_in(tf, groups).iter().enumerate() {
            series.push(Series {
                name: format!("measured, {key}"),
                points: rows
                    .iter()
                    .map(|r| (SLIP_SCALE * r.slip, r.measured / r.load))
                    .collect(),
                markers: true,
                dashed: false,
                colour: ci,
            });
            series.push(Series {
                name: format!("model, {key}"),
                points: rows
                    .iter()
                    .map(|r| (SLIP_SCALE * r.slip, r.predicted / r.load))
                    .collect(),
                markers: false,
                dashed: false,
                colour: ci,
            });
        }
        let name = format!("friction_{}.svg", tf.tire);
        let p = dir.join(&name);
        let svg = draw(
            xy_svg(
                &format!(
                    "Tire {}: measured and predicted {}/F_z against slip",
                    tf.tire,
                    f.variant.force_symbol()
                ),
                &format!("{SLIP_LABEL}: braking < 0 < traction"),
                &format!("{} / F_z (–)", f.variant.force_symbol()),
                &series,
                None,
            ),
            &p,
        )?;
        write_atomic(&p, svg.as_bytes())?;
        names.push(name);
        // Residuals against slip, forces and thermocouples.
        let series: Vec<Series> = Observed::ALL
            .iter()
            .enumerate()
            .map(|(i, q)| Series {
                name: if *q == Observed::Force {
                    "force residuals".into()
                } else {
                    "thermocouple residuals".into()
                },
                points: tf
                    .residuals
                    .iter()
                    .filter(|r| r.quantity == *q)
                    .map(|r| (SLIP_SCALE * r.slip, r.residual))
                    .collect(),
                markers: true,
                dashed: false,
                colour: i,
            })
            .collect();
        let name = format!("residuals_{}.svg", tf.tire);
        let p = dir.join(&name);
        let svg = draw(
            xy_svg(
                &format!("Tire {}: weighted residuals", tf.tire),
                SLIP_LABEL,
                "(predicted − measured)/σ",
                &series,
                Some(0.0),
            ),
            &p,
        )?;
        write_atomic(&p, svg.as_bytes())?;
        names.push(name);
        for pr in &tf.profiles {
            let name = format!("profile_{}_{}.svg", tf.tire, pr.param.name());
            let p = dir.join(&name);
            write_atomic(&p, draw(profile_svg(tf, pr), &p)?.as_bytes())?;
            names.push(name);
        }
    }
    Ok(names)
}

/// A profile's picture: Δχ² against the input in its display unit, the dashed 95 %
/// level; an input the data do not identify drawn smaller, its title saying so.
fn profile_svg(
    tf: &crate::calibrate::fit::TireFit,
    pr: &crate::calibrate::fit::Profile,
) -> Result<String, Box<dyn std::error::Error>> {
    let chi_min = tf.uncertainty.as_ref().map_or(0.0, |u| u.objective_chi2());
    let s2 = tf
        .uncertainty
        .as_ref()
        .map_or(1.0, |u| u.covariance_scale());
    let (scale, _) = display_unit(pr.param);
    let series = vec![Series {
        name: "χ² − χ²_min (others refitted)".into(),
        points: pr
            .points
            .iter()
            .map(|&(v, c)| (scale * v, c - chi_min))
            .collect(),
        markers: false,
        dashed: false,
        colour: 0,
    }];
    let flat = tf
        .rows
        .iter()
        .find(|r| r.param == pr.param)
        .is_some_and(|r| !r.identifiability.is_identifiable());
    let name = pr.param.name();
    let (title, y_label, style) = if flat {
        (
            format!(
                "Tire {}: profile of {name}, flat: the data do not determine {name}",
                tf.tire
            ),
            "Δχ² (dashed: 95 % level)",
            XyStyle {
                size: (560, 340),
                ..XyStyle::default()
            },
        )
    } else {
        (
            format!("Tire {}: profile of {name} (dashed: 95 % level)", tf.tire),
            "Δχ²",
            XyStyle::default(),
        )
    };
    xy_svg_with(
        &title,
        &display_label(pr.param),
        y_label,
        &series,
        Some(3.841458820694124 * s2),
        &style,
    )
}

fn fmt(v: f64) -> String {
    crate::format::stat(v)
}

pub use crate::format::{sig, SIGNIFICANT};

/// A row's value (d and l also in mm / µm), ± stderr, relative error and 95 %
/// interval cells.
fn value_cells(r: &ParamRow) -> String {
    format!(
        "{} | {} | {} | {}",
        with_display(r.param, r.value),
        r.stderr.map_or("—".into(), fmt),
        r.rel_stderr().map_or("—".into(), |s| {
            format!("{} %", crate::format::percent(100.0 * s))
        }),
        r.ci95
            .map_or("—".into(), |(a, b)| format!("[{}, {}]", fmt(a), fmt(b)))
    )
}

/// The page's heading, campaign line, variant and campaign warnings.
fn header_md(md: &mut String, f: &ExperimentFit) {
    let _ = writeln!(md, "# Fit report: {}\n", f.name);
    let _ = writeln!(
        md,
        "Campaign `{}`{}; loss `{}`; film `{}`. {} (docs/model.md §9: μ_dry scales as 1/√V_t and under-predicts road-speed friction \
         when fitted at a slow rig).\n",
        f.campaign,
        if f.synthetic { " (**synthetic**: truth shown beside the fit)" } else { "" },
        f.loss.name(),
        f.film.name(),
        speeds_text(f.speed_range.0, f.speed_range.1)
    );
    let _ = writeln!(md, "{}\n", f.variant.sentence(f.beta));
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
}

/// The joint fit's section when inputs are shared across tires.
fn shared_md(md: &mut String, f: &ExperimentFit) {
    let Some(sh) = &f.shared else { return };
    let names: Vec<&str> = f.tires.iter().map(|t| t.tire.as_str()).collect();
    let _ = writeln!(
        md,
        "## Shared inputs (one joint fit over tires {})\n\nStatus: **{}**{}. The joint vector is {}; each tire's rows depend on the shared inputs and on its own, so the Jacobian is block-structured and the covariance, correlations and identifiability below are over the whole joint vector. Each tire's section repeats a shared input with the same value and error.\n",
        names.join(", "),
        sh.status.name(),
        sh.status.reason().map(|r| format!(" ({r})")).unwrap_or_default(),
        sh.names.join(", ")
    );
    let Some(u) = &sh.uncertainty else { return };
    let _ = writeln!(
        md,
        "| statistic | value |\n|---|---|\n| data / free inputs | {} / {} |\n| χ² | {} |\n| reduced χ² | {} |\n| AIC | {} |\n| BIC | {} |\n| condition number (column-normalised J) | {} |\n",
        u.n_data,
        u.n_free,
        fmt(u.chi2),
        fmt(u.reduced_chi2),
        fmt(u.aic),
        fmt(u.bic),
        fmt(u.condition_number)
    );
    let _ = writeln!(
        md,
        "| input | value | ± stderr | rel. | 95 % interval | identifiability | truth |\n|---|---|---|---|---|---|---|"
    );
    for r in &sh.rows {
        let _ = writeln!(
            md,
            "| {} ({}) | {} | {} | {} |",
            r.name(),
            r.unit(),
            value_cells(r),
            match r.identifiability.reason() {
                Some(why) => format!("{}: {why}", r.identifiability.name()),
                None => r.identifiability.name().to_string(),
            },
            r.truth.map_or("—".into(), fmt)
        );
    }
    let _ = writeln!(md);
}

/// A tire's statistics table and the covariance sentence.
fn statistics_md(
    md: &mut String,
    tf: &crate::calibrate::fit::TireFit,
    u: &crate::calibrate::uncertainty::Uncertainty,
) {
    let best = tf.best_run();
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
    if let Some(w) = &u.with_prior {
        let _ = writeln!(
            md,
            "| prior rows | {} |\n| χ² with prior rows | {} |\n| reduced χ² with prior rows | {} |\n| AIC with prior rows | {} |\n| BIC with prior rows | {} |",
            w.n_rows,
            fmt(w.chi2),
            fmt(w.reduced_chi2),
            fmt(w.aic),
            fmt(w.bic)
        );
    }
    let _ = writeln!(
        md,
        "| condition number (column-normalised J) | {} |\n| optimality (largest \\|∂C/∂z\\| not held by a bound) | {} |",
        fmt(u.condition_number),
        fmt(u.optimality)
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
        "\nCovariance {} (lmfit's default is scaled).{}\n",
        if u.scale_covar {
            "scaled by the reduced χ²"
        } else if u.unscaled_no_dof {
            "not scaled: the rows the fit minimised are no more than its free inputs, so there is no reduced χ² to scale by"
        } else {
            "not scaled"
        },
        match (&u.with_prior, u.scale_covar) {
            (None, _) => "",
            (Some(_), true) => " Prior rows are residual rows of the fit: the covariance is that of the posterior, and its scaling uses the reduced χ² over data and prior rows together (n_data + n_prior − n_free degrees of freedom); identifiability is judged on the data rows alone.",
            (Some(_), false) => " Prior rows are residual rows of the fit: the covariance is that of the posterior, unscaled, so an input the data do not move returns its prior sd; identifiability is judged on the data rows alone.",
        }
    );
}

/// The flags cell of a free input's row: identifiability, prior, shared.
fn flags_cell(r: &ParamRow) -> String {
    let flags = match &r.identifiability {
        Identifiability::NotIdentifiable(why) => {
            format!("**not identifiable**: {why}")
        }
        Identifiability::PriorDetermined(why) => format!(
            "**prior-determined** (the data alone: {why}); prior {}",
            r.prior.map_or("—".into(), |p| match p {
                Prior::Normal { mean, sd } => format!("{} ± {}", fmt(mean), fmt(sd)),
                Prior::LogNormal { mean, log_sd } =>
                    format!("median {}, log sd {}", fmt(mean), fmt(log_sd)),
            })
        ),
        other => other.name().to_string(),
    };
    if r.shared {
        format!("{flags} · shared")
    } else {
        flags
    }
}

/// A tire's table of inputs (free and fixed), with the truth where known.
fn inputs_md(md: &mut String, tf: &crate::calibrate::fit::TireFit) {
    let truth = tf.rows.iter().any(|r| r.truth.is_some());
    let _ = writeln!(
        md,
        "| input | value | ± stderr | rel. | 95 % interval | profile 95 % | start | bounds | flags |{}\n|---|---|---|---|---|---|---|---|---|{}",
        if truth { " truth | (fit − truth)/σ |" } else { "" },
        if truth { "---|---|" } else { "" }
    );
    for r in &tf.rows {
        let mut line = if r.vary {
            format!(
                "| {} ({}) | {} | {} | {} | [{}, {}] | {} |",
                r.name(),
                r.unit(),
                value_cells(r),
                profile_interval(r.profile_ci95),
                r.start.map_or("—".into(), fmt),
                r.min.map_or("—".into(), fmt),
                r.max.map_or("—".into(), fmt),
                flags_cell(r)
            )
        } else {
            format!(
                "| {} ({}) | {} | fixed ({}) | | | | | | |",
                r.name(),
                r.unit(),
                with_display(r.param, r.value),
                r.source.map_or("the experiment", |s| s.describe())
            )
        };
        if truth && r.vary {
            line.push_str(&format!(
                " {} | {} |",
                r.truth.map_or("—".into(), fmt),
                r.z_vs_truth().map_or("—".into(), |z| format!("{z:+.2}"))
            ));
        }
        let _ = writeln!(md, "{line}");
    }
}

/// The correlations of a tire's identifiable inputs (when there are two or more).
fn correlations_md(
    md: &mut String,
    tf: &crate::calibrate::fit::TireFit,
    u: &crate::calibrate::uncertainty::Uncertainty,
) {
    let id = super::text::identified_columns(u);
    if id.len() <= 1 {
        return;
    }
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

/// One tire's section of report.md.
fn tire_md(md: &mut String, tf: &crate::calibrate::fit::TireFit, pictures: &[String]) {
    let _ = writeln!(md, "## Tire {}\n", tf.tire);
    let _ = writeln!(
        md,
        "Status: **{}**{}.\n",
        tf.status.name(),
        tf.status
            .reason()
            .map(|r| format!(" ({r})"))
            .unwrap_or_default()
    );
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
        statistics_md(md, tf, u);
        if let Some(rep) = &tf.repeatability {
            let _ = writeln!(md, "Replicates: {}.\n", rep.sentence());
        }
        inputs_md(md, tf);
        correlations_md(md, tf, u);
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
    for note in super::text::contact_notes(tf) {
        let _ = writeln!(md, "{note}\n");
    }
}

fn report_md(f: &ExperimentFit, pictures: &[String]) -> String {
    let mut md = String::new();
    header_md(&mut md, f);
    largest_md(&mut md, f);
    shared_md(&mut md, f);
    for tf in &f.tires {
        tire_md(&mut md, tf, pictures);
    }
    md
}

/// Writes the whole folder, its tests grouped by their residual rows' conditions
/// alone ([`super::html::groups_of_rows`]: no campaign at hand); returns the paths
/// written.
pub fn write_fit_report(f: &ExperimentFit, dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    write_fit_report_grouped(f, &super::html::groups_of_rows(f), dir)
}

/// The condition groups of the tests of `exp`'s campaigns (default tolerances), or
/// of the fit's rows alone when a campaign does not load.
pub fn condition_groups(exp: &crate::calibrate::Experiment, f: &ExperimentFit) -> ConditionGroups {
    match super::provenance::campaigns_of(exp) {
        Some(camps) => {
            ConditionGroups::of_campaigns(&camps, &crate::io::conditions::GroupSettings::DEFAULT)
        }
        None => super::html::groups_of_rows(f),
    }
}

/// The header of `params.csv`.
pub const PARAMS_CSV_HEADER: &str = "tire,input,unit,value,stderr,wald_lo95,wald_hi95,profile_lo95,profile_hi95,identifiable,identifiability,reason,vary";

/// `params.csv`: one row per tire and input of the fit record (the same numbers
/// as fit.json, shortest round-trip text; empty where fit.json has null), the
/// joint fit's inputs under tire `shared`. A flat table to paste into a paper or a
/// spreadsheet.
pub fn params_csv(rec: &FitRecord) -> String {
    use crate::io::csv::quote;
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
    let mut s = String::from(PARAMS_CSV_HEADER);
    s.push('\n');
    let mut rows = |tire: &str,
                    params: &std::collections::BTreeMap<
        String,
        crate::calibrate::record::ParamRecord,
    >| {
        for (name, p) in params {
            let wald = p.ci95.map_or([None, None], |[a, b]| [Some(a), Some(b)]);
            let prof = p.profile_ci95.unwrap_or([None, None]);
            let cells = [
                quote(tire),
                quote(name),
                quote(&p.unit),
                format!("{}", p.value),
                opt(p.stderr),
                opt(wald[0]),
                opt(wald[1]),
                opt(prof[0]),
                opt(prof[1]),
                p.identifiable.map_or(String::new(), |b| b.to_string()),
                quote(&p.identifiability),
                quote(p.not_identifiable_reason.as_deref().unwrap_or("")),
                p.vary.to_string(),
            ];
            s.push_str(&cells.join(","));
            s.push('\n');
        }
    };
    for (tire, t) in &rec.tires {
        rows(tire, &t.params);
    }
    if let Some(sh) = &rec.shared {
        rows("shared", &sh.params);
    }
    s
}

/// Writes the whole folder of the fit of `exp`, its tests grouped as
/// [`condition_groups`] groups them; returns the paths written.
pub fn write_fit_report_of(
    exp: &crate::calibrate::Experiment,
    f: &ExperimentFit,
    dir: &Path,
) -> Result<Vec<PathBuf>, IoError> {
    write_fit_report_grouped(f, &condition_groups(exp, f), dir)
}

/// Writes the whole folder, the pictures' panels and series one per condition group
/// of `groups` (the campaigns' tests, [`crate::io::conditions`]); returns the paths
/// written.
pub fn write_fit_report_grouped(
    f: &ExperimentFit,
    groups: &ConditionGroups,
    dir: &Path,
) -> Result<Vec<PathBuf>, IoError> {
    let mut out = Vec::new();
    let p = dir.join("fit.json");
    let json = super::record_json(&FitRecord::new(f), &p)?;
    write_atomic(&p, json.as_bytes())?;
    out.push(p);
    let (sets, left_out) = param_sets(f);
    let p = dir.join("params.toml");
    // A fit that does not describe its data says so first, in the fit's words.
    let verdict: String = f
        .tires
        .iter()
        .flat_map(|t| {
            crate::calibrate::quality::warnings(t)
                .into_iter()
                .map(move |w| format!("WARNING, tire {}: {w}\n", t.tire))
        })
        .collect();
    let header = format!(
        "{verdict}Inputs of experiment `{}` (atiim fit), SI units: the identified ones and those the\nexperiment fixed; ready for `simulate --params` and an experiment's `fixed`. Inputs\nthe data did not identify are commented out with the reason and listed in\n`not_identified`; `fixed =` refuses such a file unless the experiment sets\n`fixed_allow_unidentified = true` (then those inputs are taken as the experiment says).",
        f.name
    );
    write_atomic(
        &p,
        params::to_text_marked(&sets, &left_out, &stderrs(f), &header).as_bytes(),
    )?;
    out.push(p);
    let p = dir.join("params.csv");
    write_atomic(&p, params_csv(&FitRecord::new(f)).as_bytes())?;
    out.push(p);
    let mut df = residual_table(f).map_err(|e| {
        IoError::in_file(
            &dir.join("residuals.csv"),
            format!("cannot build the table: {e}"),
        )
    })?;
    out.extend(write_table(&mut df, dir, "residuals")?);
    let pictures = plots(f, groups, dir)?;
    let md = report_md(f, &pictures);
    let p = dir.join("report.md");
    write_atomic(&p, md.as_bytes())?;
    out.push(p);
    out.extend(pictures.iter().map(|n| dir.join(n)));
    out.extend(super::html::write_html(f, groups, dir, &pictures)?);
    Ok(out)
}
