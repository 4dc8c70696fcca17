//! `report.html` of a fit: what a calibrator expects of lmfit's `fit_report` and
//! SciPy's result, in a page that opens from disk — warnings first, the statistics
//! (method, n_data / n_free / dof, χ², cost, nfev / njev), the parameter table
//! (`value ± stderr (pct) (init = …)`, bounds and the active side, identifiability),
//! fixed inputs, correlations, the per-start table, and pictures: a fit-and-compare
//! grid with one panel per condition (load × speed × ice temperature: measured
//! |F_x|/F_z with ±σ error bars and the model over slip), residuals against slip,
//! speed, ice temperature and load, and the profiles.

use super::plot::{legend_rows, tick_formatter, LegendEntry, Mark, LABELS, SLIP_LABEL, SLIP_SCALE};
use super::text::{profile_interval, speeds_text, with_display};
use crate::calibrate::fit::{ExperimentFit, Observed, ResidualRow, TireFit};
use crate::calibrate::quality;
use crate::calibrate::result::Identifiability;
use crate::format::sig;
use crate::io::atomic::write_atomic;
use crate::io::campaign::Nominal;
use crate::io::conditions::{ConditionGroups, GroupSettings, Item, SetPoint};
use crate::io::IoError;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

pub(crate) use crate::format::esc;

/// One condition group (its title) and its force rows, sorted by slip.
pub(crate) type Condition<'a> = (String, Vec<&'a ResidualRow>);

/// The condition groups of a fit's tests from its residual rows alone (no
/// campaign at hand: the rows' load, speed and ice temperature, grouped within the
/// default tolerances of [`crate::io::conditions`]; no labels, no recorded
/// nominal values).
pub fn groups_of_rows(f: &ExperimentFit) -> ConditionGroups {
    let mut items: Vec<Item> = Vec::new();
    for tf in &f.tires {
        row_items(tf, &mut items);
    }
    ConditionGroups::new(&items, &GroupSettings::DEFAULT)
}

/// One item per test of a tire's residual rows, added to `items`.
fn row_items(tf: &TireFit, items: &mut Vec<Item>) {
    for r in &tf.residuals {
        if items.iter().any(|i| i.id == r.test_id) {
            continue;
        }
        items.push(Item {
            id: r.test_id.clone(),
            tire: tf.tire.clone(),
            label: None,
            measured: SetPoint {
                load: r.load,
                speed: r.speed,
                // not in the rows: the same for every test
                inflation: 1.0,
                tire_temp_c: 0.0,
                ice_temp_c: r.ice_temp_c,
            },
            nominal: Nominal::default(),
        });
    }
}

/// The condition groups of a tire's force tests (`groups`: of its campaign's tests;
/// a row whose test it does not know is grouped by [`groups_of_rows`]), sorted by
/// the groups' nominal speed, load, ice and tread temperature.
pub(crate) fn conditions_in<'a>(tf: &'a TireFit, groups: &ConditionGroups) -> Vec<Condition<'a>> {
    let rows: Vec<&ResidualRow> = tf
        .residuals
        .iter()
        .filter(|r| r.quantity == Observed::Force)
        .collect();
    let own;
    let groups = if rows.iter().all(|r| groups.index_of(&r.test_id).is_some()) {
        groups
    } else {
        own = groups_of_tire_rows(tf);
        &own
    };
    let mut out: Vec<(usize, Vec<&ResidualRow>)> = Vec::new();
    for r in rows {
        let k = groups
            .index_of(&r.test_id)
            .expect("every row's test is grouped");
        match out.iter_mut().find(|(g, _)| *g == k) {
            Some((_, rows)) => rows.push(r),
            None => out.push((k, vec![r])),
        }
    }
    for (_, rows) in &mut out {
        rows.sort_by(|a, b| a.slip.total_cmp(&b.slip));
    }
    let key = |k: usize| {
        let n = &groups.groups[k].nominal;
        (n.speed, n.load, n.ice_temp_c, n.tire_temp_c)
    };
    out.sort_by(|a, b| {
        key(a.0)
            .partial_cmp(&key(b.0))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    out.into_iter()
        .map(|(k, rows)| (groups.groups[k].title.clone(), rows))
        .collect()
}

/// The condition groups of a tire's force tests from its rows alone
/// ([`groups_of_rows`]).
pub(crate) fn conditions(tf: &TireFit) -> Vec<Condition<'_>> {
    conditions_in(tf, &ConditionGroups::default())
}

/// [`groups_of_rows`] of one tire.
fn groups_of_tire_rows(tf: &TireFit) -> ConditionGroups {
    let mut items = Vec::new();
    row_items(tf, &mut items);
    ConditionGroups::new(&items, &GroupSettings::DEFAULT)
}

/// How many rows the "largest residuals" table of a fit report lists.
pub const LARGEST: usize = 10;

/// The `n` data rows of every tire with the largest |z| = |(predicted −
/// measured)/σ|, largest first (ties in the order of residuals.csv), with their
/// tire.
pub fn largest_residuals(
    f: &ExperimentFit,
    n: usize,
) -> Vec<(&str, &crate::calibrate::fit::ResidualRow)> {
    let mut rows: Vec<(&str, &crate::calibrate::fit::ResidualRow)> = f
        .tires
        .iter()
        .flat_map(|t| t.residuals.iter().map(move |r| (t.tire.as_str(), r)))
        .filter(|(_, r)| r.residual.is_finite())
        .collect();
    rows.sort_by(|a, b| b.1.residual.abs().total_cmp(&a.1.residual.abs()));
    rows.truncate(n);
    rows
}

/// The cells of the largest-residuals table (header, rows): test, tire, mode,
/// quantity, slip, measured, predicted, σ, z — the numbers of residuals.csv.
pub fn largest_residual_cells(f: &ExperimentFit) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let head = vec![
        "test_id",
        "tire",
        "mode",
        "quantity",
        "slip",
        "measured",
        "predicted",
        "sigma",
        "z",
    ];
    let rows = largest_residuals(f, LARGEST)
        .into_iter()
        .map(|(tire, r)| {
            vec![
                r.test_id.clone(),
                tire.to_string(),
                r.mode.name().to_string(),
                r.quantity.to_string(),
                crate::format::sig(r.slip),
                crate::format::sig(r.measured),
                crate::format::sig(r.predicted),
                crate::format::sig(r.sigma),
                format!("{:+.3}", r.residual),
            ]
        })
        .collect();
    (head, rows)
}

/// A range with 6 % of its span added on each side (a unit span when it is empty).
pub(crate) fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
    (lo - 0.06 * span, hi + 0.06 * span)
}

/// A panel's chart in data coordinates.
pub(crate) type Panel<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The radius of a measured point's marker in the condition panels, px.
const MARKER: i32 = 3;

/// One condition group's panel of a fit-and-compare grid: its caption (the group's
/// title, [`crate::io::conditions`]), axes over `x` (slip in %) and `y`, and
/// the measured points `(slip %, F_x/F_z, σ/F_z)` with their ±σ bars; the caller
/// draws the model curves on the chart it returns, with the number of points whose
/// ±σ bar is shorter than the marker (hidden under it). No legend inside: the
/// grid draws one beside the panels ([`measured_entry`]).
pub(crate) fn condition_panel<'a, 'b>(
    panel: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    title: &str,
    x: (f64, f64),
    y: (f64, f64),
    y_label: &str,
    points: &[(f64, f64, f64)],
) -> DrawResult<(Panel<'a, 'b>, usize)> {
    let mut chart = ChartBuilder::on(panel)
        // The condition group's nominal values (at most four significant digits).
        .caption(title, ("sans-serif", 14))
        .margin(8)
        .margin_right(16)
        .x_label_area_size(32)
        .y_label_area_size(48)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    let xf = tick_formatter(x.0, x.1, LABELS);
    let yf = tick_formatter(y.0, y.1, LABELS);
    chart
        .configure_mesh()
        .x_desc(SLIP_LABEL)
        .y_desc(y_label)
        .label_style(("sans-serif", 11))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .draw()?;
    // ±σ bars, then the measured points on them.
    chart.draw_series(points.iter().map(|&(s, m, sd)| {
        PathElement::new(vec![(s, m - sd), (s, m + sd)], BLUE.stroke_width(2))
    }))?;
    chart.draw_series(
        points
            .iter()
            .map(|&(s, m, _)| Circle::new((s, m), MARKER as u32, BLUE.filled())),
    )?;
    let hidden = points
        .iter()
        .filter(|&&(s, m, sd)| {
            let (_, top) = chart.backend_coord(&(s, m + sd));
            let (_, mid) = chart.backend_coord(&(s, m));
            (mid - top).abs() <= MARKER
        })
        .count();
    Ok((chart, hidden))
}

/// The legend entry of the measured points: "measured ± σ", or, where the ±σ bars
/// are shorter than the marker, saying so rather than showing bars nobody sees.
pub(crate) fn measured_entry(text: &str, hidden: usize, total: usize) -> LegendEntry {
    let text = if total > 0 && hidden == total {
        format!("{text} (±σ smaller than the marker)")
    } else if hidden > 0 {
        format!("{text} ± σ (where no bar shows, ±σ is smaller than the marker)")
    } else {
        format!("{text} ± σ")
    };
    LegendEntry {
        mark: Mark::Dot,
        colour: BLUE,
        text,
    }
}

/// Height of a legend strip over a grid of panels, px.
const LEGEND_STRIP: u32 = 30;

/// One panel per condition: measured |F_x|/F_z ± σ/F_z and the model at each test,
/// the legend in a strip above the panels.
fn compare_grid_svg(tf: &TireFit, groups: &ConditionGroups, force: &str) -> DrawResult<String> {
    let conds = conditions_in(tf, groups);
    let n = conds.len().max(1);
    let cols = (n as f64).sqrt().ceil().clamp(1.0, 4.0) as usize;
    let rows = n.div_ceil(cols);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(
            &mut svg,
            (cols as u32 * 330, rows as u32 * 270 + LEGEND_STRIP),
        )
        .into_drawing_area();
        root.fill(&WHITE)?;
        let (strip, grid) = root.split_vertically(LEGEND_STRIP);
        let (mut hidden, mut total) = (0, 0);
        for (panel, (key, rs)) in grid.split_evenly((rows, cols)).iter().zip(&conds) {
            let ys = rs.iter().flat_map(|r| {
                [
                    (r.measured - r.sigma) / r.load,
                    (r.measured + r.sigma) / r.load,
                    r.predicted / r.load,
                ]
            });
            let (ylo, yhi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y), b.max(y))
            });
            let (xlo, xhi) = rs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
                    (a.min(SLIP_SCALE * r.slip), b.max(SLIP_SCALE * r.slip))
                });
            let (xlo, xhi) = padded(xlo, xhi);
            let (ylo, yhi) = padded(ylo.min(0.0), yhi);
            let points: Vec<(f64, f64, f64)> = rs
                .iter()
                .map(|r| (SLIP_SCALE * r.slip, r.measured / r.load, r.sigma / r.load))
                .collect();
            let (mut chart, h) = condition_panel(
                panel,
                key,
                (xlo, xhi),
                (ylo, yhi),
                &format!("{force} / F_z"),
                &points,
            )?;
            hidden += h;
            total += points.len();
            chart.draw_series(LineSeries::new(
                rs.iter()
                    .map(|r| (SLIP_SCALE * r.slip, r.predicted / r.load)),
                RED.stroke_width(2),
            ))?;
        }
        let entries = [
            measured_entry("measured", hidden, total),
            LegendEntry {
                mark: Mark::Line,
                colour: RED,
                text: "model".into(),
            },
        ];
        legend_rows(&strip, &entries, (12, 8), 13)?;
        root.present()?;
    }
    Ok(svg)
}

/// Weighted residuals against slip, speed, ice temperature and load, the legend
/// (force and thermocouple rows) in a strip above the panels.
fn residual_grid_svg(tf: &TireFit) -> DrawResult<String> {
    type Axis = (&'static str, fn(&ResidualRow) -> f64);
    let axes: [Axis; 4] = [
        (SLIP_LABEL, |r| SLIP_SCALE * r.slip),
        ("speed V (m/s)", |r| r.speed),
        ("ice temperature (°C)", |r| r.ice_temp_c),
        ("load F_z (kN)", |r| crate::units::to_kn(r.load)),
    ];
    let kinds = [
        (Observed::Force, BLUE, "force rows (fx_N)"),
        (Observed::Temperature, RED, "thermocouple rows (dT_C)"),
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (2 * 380, 2 * 270 + LEGEND_STRIP))
            .into_drawing_area();
        root.fill(&WHITE)?;
        let (strip, grid) = root.split_vertically(LEGEND_STRIP);
        let (rlo, rhi) = tf.residuals.iter().fold((-1.0f64, 1.0f64), |(a, b), r| {
            (a.min(r.residual), b.max(r.residual))
        });
        let (rlo, rhi) = padded(rlo, rhi);
        for (panel, (name, x)) in grid.split_evenly((2, 2)).iter().zip(axes) {
            let (xlo, xhi) = tf
                .residuals
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
                    (a.min(x(r)), b.max(x(r)))
                });
            let (xlo, xhi) = padded(xlo, xhi);
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("residuals against {name}"), ("sans-serif", 14))
                .margin(8)
                .margin_right(16)
                .x_label_area_size(32)
                .y_label_area_size(44)
                .build_cartesian_2d(xlo..xhi, rlo..rhi)?;
            let xf = tick_formatter(xlo, xhi, LABELS);
            let yf = tick_formatter(rlo, rhi, LABELS);
            chart
                .configure_mesh()
                .x_desc(name)
                .y_desc("(pred − meas)/σ")
                .label_style(("sans-serif", 11))
                .x_label_formatter(&xf)
                .y_label_formatter(&yf)
                .draw()?;
            chart.draw_series(LineSeries::new([(xlo, 0.0), (xhi, 0.0)], BLACK.mix(0.4)))?;
            for (q, colour, _) in kinds {
                chart.draw_series(
                    tf.residuals
                        .iter()
                        .filter(|r| r.quantity == q)
                        .map(|r| Circle::new((x(r), r.residual), 3, colour.filled())),
                )?;
            }
        }
        let entries: Vec<LegendEntry> = kinds
            .iter()
            .filter(|(q, _, _)| tf.residuals.iter().any(|r| r.quantity == *q))
            .map(|&(_, colour, text)| LegendEntry {
                mark: Mark::Dot,
                colour,
                text: text.into(),
            })
            .collect();
        legend_rows(&strip, &entries, (12, 8), 13)?;
        root.present()?;
    }
    Ok(svg)
}

fn table(html: &mut String, head: &[&str], rows: &[Vec<String>]) {
    html.push_str("<table><tr>");
    for h in head {
        let _ = write!(html, "<th>{}</th>", esc(h));
    }
    html.push_str("</tr>\n");
    for r in rows {
        html.push_str("<tr>");
        for c in r {
            let _ = write!(html, "<td>{c}</td>");
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</table>\n");
}

fn warnings(html: &mut String, title: &str, ws: &[String]) {
    if ws.is_empty() {
        return;
    }
    let _ = write!(html, "<div class=\"warn\"><b>{}</b><ul>", esc(title));
    for w in ws {
        let _ = write!(html, "<li>{}</li>", esc(w));
    }
    html.push_str("</ul></div>\n");
}

/// The fit statistics table of a tire.
fn statistics_table(
    html: &mut String,
    f: &ExperimentFit,
    tf: &TireFit,
    u: &crate::calibrate::uncertainty::Uncertainty,
) {
    let best = tf.best_run();
    let dof = u.n_data.saturating_sub(u.n_free);
    let stats: Vec<Vec<String>> = [
        (
            "method",
            format!(
                "bounded Levenberg–Marquardt (steps as box-constrained QPs), {} start(s): the first at init, the others over the bounds; loss {}",
                tf.runs.len(),
                f.loss.name()
            ),
        ),
        (
            "tolerances and settings",
            tf.settings
                .describe()
                .into_iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", "),
        ),
        ("data points (n_data)", u.n_data.to_string()),
        ("free inputs (n_free)", u.n_free.to_string()),
        ("degrees of freedom", dof.to_string()),
        ("χ²", sig(u.chi2)),
        ("reduced χ²", crate::format::stat(u.reduced_chi2)),
        ("cost of the best start (½ Σ ρ(r²))", sig(best.cost)),
        (
            "optimality (largest |∂C/∂z| not held by a bound)",
            sig(u.optimality),
        ),
        ("AIC / BIC", format!("{} / {}", sig(u.aic), sig(u.bic))),
        (
            "condition number (column-normalised J)",
            crate::format::stat(u.condition_number),
        ),
        (
            "best start: iterations, nfev, njev",
            format!(
                "{}, {}, {}",
                best.iterations, best.evaluations, best.jacobians
            ),
        ),
        (
            "starts at the best cost",
            format!("{} of {}", tf.starts_at_best(), tf.runs.len()),
        ),
        (
            "covariance",
            if u.scale_covar {
                "scaled by the reduced χ² (lmfit's default)".into()
            } else {
                "not scaled".into()
            },
        ),
    ]
    .into_iter()
    .map(|(k, v)| vec![esc(k), esc(&v)])
    .collect();
    html.push_str("<h3>Fit statistics</h3>\n");
    table(html, &["statistic", "value"], &stats);
}

/// One row of the free inputs' table.
fn free_row(r: &crate::calibrate::result::ParamRow, truth: bool) -> Vec<String> {
    let init = r.start.map_or("—".to_string(), sig);
    let value = match r.stderr {
        Some(s) => format!(
            "{} ± {} ({} %) (init = {init})",
            with_display(r.param, r.value),
            sig(s),
            sig(100.0 * s / r.value.abs()),
        ),
        None => format!("{} (init = {init})", with_display(r.param, r.value)),
    };
    let mut row = vec![
        format!("{} ({})", esc(r.name()), esc(r.unit())),
        esc(&value),
        format!(
            "[{}, {}]",
            r.min.map_or("—".into(), sig),
            r.max.map_or("—".into(), sig)
        ),
        r.at_bound.map_or("—", |b| b.name()).to_string(),
        r.ci95
            .map_or("—".into(), |(a, b)| format!("[{}, {}]", sig(a), sig(b))),
        esc(&profile_interval(r.profile_ci95)),
        match &r.identifiability {
            Identifiability::Identifiable => "identifiable".into(),
            other => format!(
                "<b>{}</b>{}",
                other.name().replace('-', " "),
                other
                    .reason()
                    .map(|w| format!(": {}", esc(w)))
                    .unwrap_or_default()
            ),
        },
    ];
    if truth {
        row.push(r.truth.map_or("—".into(), sig));
    }
    row
}

/// The free and fixed inputs' tables of a tire.
fn inputs_tables(html: &mut String, f: &ExperimentFit, tf: &TireFit) {
    let truth = f.truth.contains_key(&tf.tire);
    // One row per fitted input, from the fit's result rows (as report.md and fit.json).
    let rows: Vec<Vec<String>> = tf
        .rows
        .iter()
        .filter(|r| r.vary)
        .map(|r| free_row(r, truth))
        .collect();
    let mut head = vec![
        "input",
        "value ± stderr (rel.) (init)",
        "bounds",
        "at bound",
        "95 % interval",
        "profile 95 %",
        "identifiability",
    ];
    if truth {
        head.push("truth");
    }
    html.push_str("<h3>Free inputs</h3>\n");
    table(html, &head, &rows);
    if !tf.fixed.is_empty() {
        html.push_str("<h3>Fixed inputs</h3>\n");
        let rows: Vec<Vec<String>> = tf
            .fixed
            .iter()
            .map(|(p, v, source)| {
                vec![
                    format!("{} ({})", esc(p.name()), esc(p.unit())),
                    esc(&with_display(*p, *v)),
                    source.describe().to_string(),
                ]
            })
            .collect();
        table(html, &["input", "value", "source"], &rows);
    }
}

/// The correlations of a tire's identifiable inputs (two or more).
fn correlations_table(
    html: &mut String,
    tf: &TireFit,
    u: &crate::calibrate::uncertainty::Uncertainty,
) {
    let id = super::text::identified_columns(u);
    if id.len() <= 1 {
        return;
    }
    html.push_str("<h3>Correlations (identifiable inputs)</h3>\n");
    let mut head = vec![""];
    head.extend(id.iter().map(|&k| tf.free[k].param.name()));
    let rows: Vec<Vec<String>> = id
        .iter()
        .map(|&a| {
            let mut r = vec![esc(tf.free[a].param.name())];
            r.extend(
                id.iter()
                    .map(|&b| u.correlation[a][b].map_or("—".into(), |c| format!("{c:+.3}"))),
            );
            r
        })
        .collect();
    table(html, &head, &rows);
}

/// One row per start of a tire's fit.
fn starts_table(html: &mut String, tf: &TireFit) {
    html.push_str("<h3>Starts</h3>\n");
    let names: Vec<&str> = tf.free.iter().map(|f| f.param.name()).collect();
    let rows: Vec<Vec<String>> = tf
        .runs
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let start: Vec<String> = tf
                .free
                .iter()
                .zip(&r.start)
                .map(|(f, z)| sig(f.transform.to_param(*z)))
                .collect();
            vec![
                format!("{}{}", i + 1, if i == tf.best { " (best)" } else { "" }),
                esc(&start.join(", ")),
                sig(r.cost),
                esc(r.status.name()),
                r.iterations.to_string(),
                r.evaluations.to_string(),
                r.jacobians.to_string(),
            ]
        })
        .collect();
    let start_head = format!("start ({})", names.join(", "));
    table(
        html,
        &[
            "#",
            &start_head,
            "final cost",
            "status",
            "iterations",
            "nfev",
            "njev",
        ],
        &rows,
    );
}

fn tire_section(f: &ExperimentFit, tf: &TireFit, pictures: &[String], html: &mut String) {
    let _ = writeln!(
        html,
        "<section><h2>Tire {}</h2><p>Status: <b>{}</b>{}</p>",
        esc(&tf.tire),
        tf.status.name(),
        tf.status
            .reason()
            .map(|r| format!(" ({})", esc(r)))
            .unwrap_or_default()
    );
    warnings(
        html,
        "The fit does not describe its data",
        &quality::warnings(tf),
    );
    if let Some(u) = &tf.uncertainty {
        statistics_table(html, f, tf, u);
        inputs_tables(html, f, tf);
        correlations_table(html, tf, u);
    }
    starts_table(html, tf);
    warnings(html, "Fit warnings", &tf.warnings);
    // Why an input is not identified (wet contact, film regimes), as report.md says.
    for note in super::text::contact_notes(tf) {
        let _ = writeln!(html, "<p>{}</p>", esc(&note));
    }
    for p in pictures {
        let _ = writeln!(
            html,
            "<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{0}\"></a></figure>",
            esc(p)
        );
    }
    html.push_str("</section>\n");
}

/// Writes `report.html` and its two grids per tire into `dir`; `profiles` are the
/// profile pictures already there, `groups` the condition groups of the fit's tests.
/// Returns the paths written.
pub fn write_html(
    f: &ExperimentFit,
    groups: &ConditionGroups,
    dir: &Path,
    profiles: &[String],
) -> Result<Vec<PathBuf>, IoError> {
    let mut written = Vec::new();
    let mut html = super::page::head(&format!("Fit report: {}", f.name));
    let _ = writeln!(
        html,
        "<h1>Fit report: {}</h1>\n<p>Campaign <code>{}</code>{}; loss <code>{}</code>; film <code>{}</code>. {} (docs/model.md §9). The same results as tables: <a href=\"report.md\">report.md</a>, <a href=\"fit.json\">fit.json</a>, <a href=\"residuals.csv\">residuals.csv</a>, <a href=\"params.toml\">params.toml</a>.</p>",
        esc(&f.name),
        esc(&f.campaign),
        if f.synthetic { " (<b>synthetic</b>: truth beside the fit)" } else { "" },
        f.loss.name(),
        f.film.name(),
        speeds_text(f.speed_range.0, f.speed_range.1)
    );
    // The sentence's `names` as <code> (escaped; backticks come in pairs there).
    let sentence: String = esc(&f.variant.sentence(f.beta))
        .split('`')
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                format!("<code>{part}</code>")
            } else {
                part.to_string()
            }
        })
        .collect();
    let _ = writeln!(html, "<p>{sentence}</p>");
    warnings(&mut html, "Campaign warnings", &f.campaign_warnings);
    let (head, rows) = largest_residual_cells(f);
    if !rows.is_empty() {
        let _ = writeln!(
            html,
            "<section><h2>Largest residuals</h2><p>The {} data rows with the largest |z| = |(predicted − measured)/σ| over every tire (rows of <a href=\"residuals.csv\">residuals.csv</a>; N for <code>fx_N</code>, K for <code>dT_C</code>).</p>",
            rows.len()
        );
        let rows: Vec<Vec<String>> = rows
            .iter()
            .map(|r| r.iter().map(|c| esc(c)).collect())
            .collect();
        table(&mut html, &head, &rows);
        html.push_str("</section>\n");
    }
    let draw = |r: DrawResult<String>, p: &Path| {
        r.map_err(|e| IoError::in_file(p, format!("cannot draw: {e}")))
    };
    for tf in &f.tires {
        let mut pics = Vec::new();
        if !tf.residuals.is_empty() {
            for (name, svg) in [
                (
                    format!("compare_{}.svg", tf.tire),
                    compare_grid_svg(tf, groups, f.variant.force_symbol()),
                ),
                (
                    format!("residual_grid_{}.svg", tf.tire),
                    residual_grid_svg(tf),
                ),
            ] {
                let p = dir.join(&name);
                write_atomic(&p, draw(svg, &p)?.as_bytes())?;
                written.push(p);
                pics.push(name);
            }
        }
        pics.extend(
            profiles
                .iter()
                .filter(|p| p.starts_with(&format!("profile_{}_", tf.tire)))
                .cloned(),
        );
        tire_section(f, tf, &pics, &mut html);
    }
    html.push_str(&super::page::foot());
    let p = dir.join("report.html");
    write_atomic(&p, html.as_bytes())?;
    written.push(p);
    Ok(written)
}
