//! A comparison's report folder: `compare.json`, `compare.md`, `compare.html` and,
//! per tire, `compare_<tire>.svg` (one panel per condition group: the measured
//! force over F_z ± σ/F_z and every experiment's prediction over slip, all signed
//! when some experiment observes the signed force, all |F_x| otherwise). Every file goes
//! through a temporary file and a rename.

use super::fit::sig;
use super::html::{condition_panel, conditions, conditions_in, measured_entry, padded};
use super::plot::{legend_column, LegendEntry, Mark, PALETTE, SLIP_SCALE};
use crate::calibrate::fit::{Observed, ResidualRow, TireFit};
use crate::compare::record::CompareRecord;
use crate::compare::{Compared, Comparison, Score};
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::model::variant::Observation;
use plotters::prelude::*;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use crate::compare::FORMULAS;

/// compare.json as a value: the typed record serialised.
pub fn compare_json(c: &Comparison) -> Value {
    serde_json::to_value(CompareRecord::new(c)).expect("a CompareRecord serialises")
}

fn tire_fit<'a>(e: &'a Compared, tire: &str) -> Option<&'a TireFit> {
    e.fit.tires.iter().find(|t| t.tire == tire)
}

fn opt(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite()).map_or("—".into(), sig)
}

/// The condition groups (load × speed × ice temperature) of a tire's data rows.
fn tire_groups(tf: &TireFit, cg: &crate::io::conditions::ConditionGroups) -> usize {
    let ids: std::collections::HashSet<&str> =
        tf.residuals.iter().map(|r| r.test_id.as_str()).collect();
    cg.groups
        .iter()
        .filter(|g| g.tire == tf.tire && g.tests.iter().any(|t| ids.contains(t.as_str())))
        .count()
}

/// The condition groups of the compared experiment's campaigns (by set-point, as
/// cv.rs groups them), or of its fit's rows when the experiment does not read.
fn experiment_groups(e: &Compared) -> crate::io::conditions::ConditionGroups {
    match crate::calibrate::experiment::read(&e.file) {
        Ok(x) => super::fit::condition_groups(&x, &e.fit),
        Err(_) => super::html::groups_of_rows(&e.fit),
    }
}

/// The condition groups of residual rows' tests, by set-point within the default
/// tolerances (io::conditions, as cv.rs groups tests whose campaign it cannot read):
/// a rig's runs at one set-point differ a little in load, speed and ice temperature,
/// so exact values would make each run a group of its own.
fn residual_groups<'a>(rows: impl Iterator<Item = &'a ResidualRow>) -> usize {
    use crate::io::conditions::{ConditionGroups, GroupSettings, Item, SetPoint};
    let mut seen = std::collections::HashSet::new();
    let items: Vec<Item> = rows
        .filter(|r| seen.insert(r.test_id.clone()))
        .map(|r| Item {
            id: r.test_id.clone(),
            tire: String::new(),
            label: None,
            measured: SetPoint {
                load: r.load,
                speed: r.speed,
                inflation: 1.0,
                tire_temp_c: 0.0,
                ice_temp_c: r.ice_temp_c,
            },
            nominal: Default::default(),
        })
        .collect();
    ConditionGroups::new(&items, &GroupSettings::DEFAULT)
        .groups
        .len()
}

/// "no condition group", "one condition group", "3 condition groups".
fn groups_text(n: usize) -> String {
    match n {
        0 => "no condition group".into(),
        1 => "one condition group".into(),
        n => format!("{n} condition groups"),
    }
}

/// The CV RMS cell: the value, or why there is none. The cross-validation's note
/// counts the groups it held out ("0 condition group(s)" when there was one group,
/// so nothing to hold out); the report counts the data's own groups instead: those
/// of tire `tire`, or for the joint row of all tires pooled (an experiment sharing
/// inputs) or of the first tire with fewer than two (tires fitted apart).
fn cv_cell(s: &Score, e: &Compared, tire: Option<&str>) -> String {
    let note = match (s.cv.rms, &s.cv.note) {
        (Some(v), _) => return sig(v),
        (None, None) => return "—".into(),
        (None, Some(n)) => n,
    };
    let Some((_, why)) = note.split_once(" condition group(s): ") else {
        return format!("— ({note})");
    };
    let text = match tire {
        Some(t) => tire_fit(e, t).map(|tf| groups_text(tire_groups(tf, &experiment_groups(e)))),
        None if e.fit.shared.is_some() => Some(groups_text(residual_groups(
            e.fit.tires.iter().flat_map(|t| &t.residuals),
        ))),
        None => e
            .fit
            .tires
            .iter()
            .map(|tf| (tf, tire_groups(tf, &experiment_groups(e))))
            .find(|(_, n)| *n < 2)
            .map(|(tf, n)| format!("tire {} has {}", tf.tire, groups_text(n))),
    };
    match text {
        Some(t) => format!("— ({t}: {why})"),
        None => format!("— ({note})"),
    }
}

/// The criteria table (one row per experiment) with the differences to the lowest;
/// `tire` names the tire of a per-tire table (None: the joint one).
fn criteria_table(
    md: &mut String,
    c: &Comparison,
    score: &dyn Fn(&Compared) -> Option<&Score>,
    tire: Option<&str>,
) {
    let _ = writeln!(
        md,
        "| experiment | status | n_data | n_free | χ² | reduced χ² | AIC | ΔAIC | AICc | ΔAICc | BIC | ΔBIC | CV RMS |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let min = |name: &str| {
        c.experiments
            .iter()
            .filter_map(|e| score(e)?.get(name))
            .filter(|v| v.is_finite())
            .fold(f64::INFINITY, f64::min)
    };
    let (a0, ac0, b0) = (min("aic"), min("aicc"), min("bic"));
    for e in &c.experiments {
        let Some(s) = score(e) else { continue };
        let cr = s.criteria.as_ref();
        let d = |v: Option<f64>, m: f64| opt(v.map(|v| v - m));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            e.name,
            s.status,
            cr.map_or("—".into(), |c| c.n_data.to_string()),
            cr.map_or("—".into(), |c| c.n_free.to_string()),
            opt(cr.map(|c| c.chi2)),
            opt(cr.and_then(|c| c.reduced_chi2)),
            opt(cr.map(|c| c.aic)),
            d(cr.map(|c| c.aic), a0),
            opt(cr.and_then(|c| c.aicc)),
            d(cr.and_then(|c| c.aicc), ac0),
            opt(cr.map(|c| c.bic)),
            d(cr.map(|c| c.bic), b0),
            cv_cell(s, e, tire)
        );
    }
    let _ = writeln!(md);
}

fn ranked_line(c: &Comparison, best: &[(&str, Option<usize>)]) -> String {
    let label = |k: &str| match k {
        "reduced_chi2" => "reduced χ²",
        "aic" => "AIC",
        "aicc" => "AICc",
        "bic" => "BIC",
        _ => "CV RMS",
    };
    let parts: Vec<String> = best
        .iter()
        .map(|(k, i)| {
            format!(
                "{} → **{}**",
                label(k),
                i.map_or("none".to_string(), |i| c.experiments[i].name.clone())
            )
        })
        .collect();
    format!("Ranked first (lowest): {}.\n", parts.join(", "))
}

/// Estimates side by side: every input free in some experiment, with value ± stderr
/// where it is free and the held value where it is fixed.
fn estimates_table(md: &mut String, c: &Comparison, tire: &str) {
    let fits: Vec<Option<&TireFit>> = c.experiments.iter().map(|e| tire_fit(e, tire)).collect();
    let mut names: Vec<String> = Vec::new();
    for tf in fits.iter().flatten() {
        for r in tf.rows.iter().filter(|r| r.vary) {
            if !names.contains(&r.name().to_string()) {
                names.push(r.name().to_string());
            }
        }
    }
    let truth = fits
        .iter()
        .flatten()
        .any(|tf| tf.rows.iter().any(|r| r.truth.is_some()));
    let _ = write!(md, "| input |");
    for e in &c.experiments {
        let _ = write!(md, " {} |", e.name);
    }
    if truth {
        let _ = write!(md, " truth |");
    }
    let _ = writeln!(md);
    let _ = writeln!(
        md,
        "|---|{}",
        "---|".repeat(c.experiments.len() + usize::from(truth))
    );
    for n in &names {
        let mut unit = "";
        let mut t = None;
        let mut cells = Vec::new();
        for tf in &fits {
            let row = tf.and_then(|tf| tf.rows.iter().find(|r| r.name() == n));
            cells.push(match row {
                None => "—".into(),
                Some(r) => {
                    unit = r.unit();
                    t = t.or(r.truth);
                    if !r.vary {
                        format!("{} (fixed)", sig(r.value))
                    } else {
                        let se = r.stderr.map_or(String::new(), |s| format!(" ± {}", sig(s)));
                        let id = if r.identifiability.is_identifiable() {
                            ""
                        } else {
                            " (not identifiable)"
                        };
                        format!("{}{se}{id}", sig(r.value))
                    }
                }
            });
        }
        let _ = write!(md, "| {n} ({unit}) | {} |", cells.join(" | "));
        if truth {
            let _ = write!(md, " {} |", opt(t));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md);
}

fn compare_md(c: &Comparison, pictures: &[String]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Comparison on campaign `{}`\n", c.campaign);
    let _ = writeln!(
        md,
        "Each experiment is fitted as `atiim fit` fits it, then scored per tire. {FORMULAS}\n"
    );
    let _ = writeln!(
        md,
        "| experiment | file | variant | loss |\n|---|---|---|---|"
    );
    for e in &c.experiments {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            e.name,
            e.file.display(),
            e.variant,
            e.fit.loss.name()
        );
    }
    let _ = writeln!(md);
    if c.experiments.iter().any(|e| e.fit.loss.name() != "linear") {
        let _ = writeln!(md, "> **Note**: an experiment with a robust loss minimised another objective than χ²; its criteria are χ²'s at its optimum.\n");
    }
    for w in &c.warnings {
        let w = w.strip_prefix("warning: ").unwrap_or(w);
        let _ = writeln!(md, "> **Warning**: {w}\n");
    }
    if c.experiments.iter().any(|e| e.joint.is_some()) {
        let _ = writeln!(md, "## All tires together\n\nSome experiment shares inputs across tires: its joint fit counts a shared input once. For experiments fitted per tire, n, k and χ² add over the tires and the held-out rows pool.\n");
        criteria_table(&mut md, c, &|e| e.joint.as_ref(), None);
        md.push_str(&ranked_line(c, &c.best_joint()));
        let _ = writeln!(md);
    }
    for (k, t) in c.tires.iter().enumerate() {
        let _ = writeln!(md, "## Tire {t}\n");
        criteria_table(&mut md, c, &|e| Some(&e.scores[k]), Some(t));
        if let Some(Some(i)) = c.sigma_from.get(k) {
            let _ = writeln!(
                md,
                "Every experiment is scored with the σ of **{}**, the tightest of the compared fits' σ: each fit widened its own by the between-run scatter its residuals show at replicates, and scored by its own σ a misfitting model would earn wide σ and small weighted errors.\n",
                c.experiments[*i].name
            );
        }
        md.push_str(&ranked_line(c, &c.best_on_tire(k)));
        let _ = writeln!(md, "\n### Estimates side by side\n");
        estimates_table(&mut md, c, t);
        let pic = format!("compare_{t}.svg");
        if pictures.contains(&pic) {
            let _ = writeln!(
                md,
                "![Tire {t}: measured and every experiment's prediction]({pic})\n"
            );
        }
    }
    md
}

/// compare.html: the markdown as HTML (the pictures inline).
fn compare_html(c: &Comparison, md: &str) -> String {
    super::page::markdown_page(&format!("Comparison on {}", c.campaign), md, "")
}

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// One panel per condition group of tire `tire`: the measured |F_x|/F_z ± σ/F_z
/// (blue) and each experiment's prediction at every test (one colour each).
fn grid_svg(c: &Comparison, tire: &str) -> DrawResult<Option<String>> {
    let fits: Vec<(&Compared, &TireFit)> = c
        .experiments
        .iter()
        .filter_map(|e| Some((e, tire_fit(e, tire).filter(|t| !t.residuals.is_empty())?)))
        .collect();
    let Some(&(first, data)) = fits.first() else {
        return Ok(None);
    };
    // The campaign's condition groups, as the cross-validation holds them out (the
    // fit's rows alone where the experiment no longer reads).
    let conds = match crate::calibrate::experiment::read(&first.file) {
        Ok(exp) => conditions_in(data, &super::fit::condition_groups(&exp, &first.fit)),
        Err(_) => conditions(data),
    };
    let n = conds.len().max(1);
    let cols = (n as f64).sqrt().ceil().clamp(1.0, 4.0) as usize;
    let rows = n.div_ceil(cols);
    // One axis for every curve: the signed F_x/F_z when some experiment observes the
    // signed force (brush), |F_x|/F_z otherwise. A prediction of |F_x| takes the
    // measured force's sign there, which keeps its residual.
    let signed = c
        .experiments
        .iter()
        .any(|e| e.fit.variant.observation == Observation::Brush);
    let sign_of = |r: &ResidualRow| {
        if r.fx_signed.is_some_and(|f| f < 0.0) {
            -1.0
        } else {
            1.0
        }
    };
    let measured = |r: &ResidualRow| {
        if signed {
            r.fx_signed.unwrap_or(r.measured)
        } else {
            r.measured
        }
    };
    let predicted = |e: &Compared, tf: &TireFit, id: &str| {
        let r = tf
            .residuals
            .iter()
            .find(|r| r.quantity == Observed::Force && r.test_id == id)?;
        let own_signed = e.fit.variant.observation == Observation::Brush;
        let p = if signed && !own_signed {
            sign_of(r) * r.predicted
        } else {
            r.predicted
        };
        Some(p / r.load)
    };
    let y_label = if signed { "F_x / F_z" } else { "|F_x| / F_z" };
    let mut svg = String::new();
    {
        let legend_h = 20 * (fits.len() as u32 + 1) + 16;
        let root =
            SVGBackend::with_string(&mut svg, (cols as u32 * 330, rows as u32 * 270 + legend_h))
                .into_drawing_area();
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically(legend_h);
        let (mut hidden, mut total) = (0, 0);
        for (panel, (key, rs)) in bottom.split_evenly((rows, cols)).iter().zip(&conds) {
            let mut ys: Vec<f64> = rs
                .iter()
                .flat_map(|r| {
                    [
                        (measured(r) - r.sigma) / r.load,
                        (measured(r) + r.sigma) / r.load,
                    ]
                })
                .collect();
            for (e, tf) in &fits {
                ys.extend(rs.iter().filter_map(|r| predicted(e, tf, &r.test_id)));
            }
            let (ylo, yhi) = ys
                .iter()
                .filter(|y| y.is_finite())
                .fold((0.0f64, f64::NEG_INFINITY), |(a, b), &y| {
                    (a.min(y), b.max(y))
                });
            let (xlo, xhi) = rs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
                    (a.min(SLIP_SCALE * r.slip), b.max(SLIP_SCALE * r.slip))
                });
            let (xlo, xhi) = padded(xlo, xhi);
            let (ylo, yhi) = padded(ylo, if yhi.is_finite() { yhi } else { 1.0 });
            let points: Vec<(f64, f64, f64)> = rs
                .iter()
                .map(|r| (SLIP_SCALE * r.slip, measured(r) / r.load, r.sigma / r.load))
                .collect();
            let (mut chart, h) =
                condition_panel(panel, key, (xlo, xhi), (ylo, yhi), y_label, &points)?;
            hidden += h;
            total += points.len();
            for (i, (e, tf)) in fits.iter().enumerate() {
                let col = PALETTE[(1 + i) % PALETTE.len()];
                let pts: Vec<(f64, f64)> = rs
                    .iter()
                    .filter_map(|r| Some((SLIP_SCALE * r.slip, predicted(e, tf, &r.test_id)?)))
                    .filter(|p| p.1.is_finite())
                    .collect();
                chart.draw_series(LineSeries::new(pts, col.stroke_width(2)))?;
            }
        }
        // The legend, once, above the panels.
        let mut entries = vec![measured_entry(
            &format!("tire {tire}: measured {y_label}"),
            hidden,
            total,
        )];
        entries.extend(fits.iter().enumerate().map(|(i, (e, _))| LegendEntry {
            mark: Mark::Line,
            colour: PALETTE[(1 + i) % PALETTE.len()],
            text: format!("{} ({})", e.name, e.fit.variant.observation.name()),
        }));
        legend_column(&top, &entries, (8, 8), 13)?;
        root.present()?;
    }
    Ok(Some(svg))
}

/// Writes compare.json, compare.md, compare.html and the panel grids; returns the
/// paths written.
pub fn write_compare_report(c: &Comparison, dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let mut out = Vec::new();
    let mut pictures = Vec::new();
    for t in &c.tires {
        let name = format!("compare_{t}.svg");
        let p = dir.join(&name);
        let svg = grid_svg(c, t).map_err(|e| IoError::in_file(&p, format!("cannot draw: {e}")))?;
        if let Some(svg) = svg {
            write_atomic(&p, svg.as_bytes())?;
            out.push(p);
            pictures.push(name);
        }
    }
    let p = dir.join("compare.json");
    let json = super::record_json(&CompareRecord::new(c), &p)?;
    write_atomic(&p, json.as_bytes())?;
    out.push(p);
    let md = compare_md(c, &pictures);
    let p = dir.join("compare.md");
    write_atomic(&p, md.as_bytes())?;
    out.push(p);
    let p = dir.join("compare.html");
    write_atomic(&p, compare_html(c, &md).as_bytes())?;
    out.push(p);
    Ok(out)
}
