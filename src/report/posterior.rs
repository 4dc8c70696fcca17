//! A posterior's report folder: `posterior.json`, the chains (`chains_SET.parquet`),
//! `posterior.md`, `posterior.html`, and per tire a corner plot (`corner_TIRE.svg`:
//! marginal histograms and pairwise 2-D histograms) and trace plots
//! (`trace_TIRE.svg`), in the fitted coordinates (log axes for log-space inputs)
//! labelled in SI. Every file goes through a temporary file and a rename.

use super::fit::sig;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::model::inputs::Transform;
use crate::parameters::Parameter;
use crate::posterior::experiment::{ExperimentPosterior, GroupPosterior};
use crate::posterior::record::{
    fit_row, likelihood_text, prior_text, tire_columns, PosteriorRecord,
};
use crate::posterior::settings::{ENSEMBLES, RHAT_TARGET};
use plotters::prelude::*;
use polars::prelude::{Column, DataFrame, ParquetWriter};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// posterior.json as a value: the typed record serialised.
pub fn posterior_json(p: &ExperimentPosterior) -> Value {
    serde_json::to_value(PosteriorRecord::new(p)).expect("a PosteriorRecord serialises")
}

/// The chains of a sampled set as a table: walker, step, burn_in, log_posterior and
/// one column per entry in SI.
fn chains_table(g: &GroupPosterior) -> polars::prelude::PolarsResult<DataFrame> {
    let c = &g.sampled.chains;
    let n = c.steps * c.walkers;
    let mut walker = Vec::with_capacity(n);
    let mut step = Vec::with_capacity(n);
    let mut burn = Vec::with_capacity(n);
    for s in 0..c.steps {
        for w in 0..c.walkers {
            walker.push(w as u32);
            step.push(((s + 1) * c.thin) as u64);
            burn.push(s < g.sampled.burn_draws);
        }
    }
    let mut cols = vec![
        Column::new("walker".into(), walker),
        Column::new("step".into(), step),
        Column::new("burn_in".into(), burn),
        Column::new("log_posterior".into(), c.log_density.clone()),
    ];
    for (k, (name, f)) in g.names.iter().zip(g.free.iter()).enumerate() {
        let v: Vec<f64> = (0..n)
            .map(|i| f.transform.to_param(c.samples[i * c.dim + k]))
            .collect();
        cols.push(Column::new(name.as_str().into(), v));
    }
    DataFrame::new(n, cols)
}

/// Tick labels in SI for an axis in the fitted coordinate.
fn si_tick(t: Transform) -> impl Fn(&f64) -> String {
    move |z: &f64| sig(t.to_param(*z))
}

/// An axis title: the input, its unit and whether the axis is logarithmic.
fn axis_title(name: &str, f: &Parameter) -> String {
    let unit = f.param.unit();
    let unit = if unit == "-" {
        String::new()
    } else {
        format!(", {unit}")
    };
    match f.transform {
        Transform::Log => format!("{name}{unit} (log axis)"),
        Transform::Linear => format!("{name}{unit}"),
    }
}

/// (min, max) of the kept draws of entry k, padded; a point widened.
fn range_of(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = if hi > lo {
        hi - lo
    } else {
        lo.abs().max(1e-12) * 1e-3
    };
    (lo - 0.04 * span, hi + 0.04 * span)
}

/// Corner plot of `cols` of a sampled set: histograms on the diagonal, 2-D
/// histograms below, the fit's optimum in red.
fn corner_svg(g: &GroupPosterior, cols: &[(usize, String)], title: &str) -> DrawResult<String> {
    let d = cols.len();
    let draws: Vec<Vec<f64>> = cols.iter().map(|(k, _)| g.sampled.pooled(*k)).collect();
    let ranges: Vec<(f64, f64)> = draws.iter().map(|v| range_of(v)).collect();
    let panel = 210u32;
    let (w, h) = (panel * d as u32 + 40, panel * d as u32 + 60);
    let bins = 36usize;
    let red = RGBColor(214, 39, 40);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 18))?;
        let areas = root.split_evenly((d, d));
        for i in 0..d {
            for j in 0..d {
                if j > i {
                    continue;
                }
                let area = &areas[i * d + j];
                let (ki, _) = &cols[i];
                let (kj, _) = &cols[j];
                let (fi, fj) = (&g.free[*ki], &g.free[*kj]);
                let xl = if i == d - 1 { 44 } else { 8 };
                let yl = if j == 0 { 64 } else { 8 };
                let (x0, x1) = ranges[j];
                if i == j {
                    let v = &draws[i];
                    let mut counts = vec![0usize; bins];
                    for &x in v {
                        let b = (((x - x0) / (x1 - x0)) * bins as f64).floor();
                        if b >= 0.0 && (b as usize) < bins {
                            counts[b as usize] += 1;
                        }
                    }
                    let top = *counts.iter().max().unwrap_or(&1) as f64 * 1.08;
                    let mut chart = ChartBuilder::on(area)
                        .margin(4)
                        .x_label_area_size(xl)
                        .y_label_area_size(yl)
                        .build_cartesian_2d(x0..x1, 0.0..top.max(1.0))?;
                    let tick = si_tick(fj.transform);
                    let mut mesh = chart.configure_mesh();
                    mesh.disable_mesh()
                        .x_labels(4)
                        .y_labels(0)
                        .x_label_formatter(&tick)
                        .label_style(("sans-serif", 11));
                    if i == d - 1 {
                        mesh.x_desc(axis_title(&cols[j].1, fj));
                    }
                    mesh.draw()?;
                    let bw = (x1 - x0) / bins as f64;
                    chart.draw_series(counts.iter().enumerate().map(|(b, &c)| {
                        let a = x0 + b as f64 * bw;
                        Rectangle::new(
                            [(a, 0.0), (a + bw, c as f64)],
                            RGBColor(31, 119, 180).mix(0.7).filled(),
                        )
                    }))?;
                    let q = &g.sampled.params[*ki];
                    for (v, dashed) in [(q.q025, true), (q.median, false), (q.q975, true)] {
                        let z = fi.transform.to_internal(v);
                        let style = BLACK.stroke_width(1);
                        if dashed {
                            chart.draw_series(DashedLineSeries::new(
                                vec![(z, 0.0), (z, top)],
                                4,
                                3,
                                style,
                            ))?;
                        } else {
                            chart.draw_series(LineSeries::new(vec![(z, 0.0), (z, top)], style))?;
                        }
                    }
                    let zf = g.sampled.optimum[*ki];
                    chart.draw_series(LineSeries::new(
                        vec![(zf, 0.0), (zf, top)],
                        red.stroke_width(2),
                    ))?;
                } else {
                    let (y0, y1) = ranges[i];
                    let mut chart = ChartBuilder::on(area)
                        .margin(4)
                        .x_label_area_size(xl)
                        .y_label_area_size(yl)
                        .build_cartesian_2d(x0..x1, y0..y1)?;
                    let tx = si_tick(fj.transform);
                    let ty = si_tick(fi.transform);
                    let mut mesh = chart.configure_mesh();
                    mesh.disable_mesh()
                        .x_labels(if i == d - 1 { 4 } else { 0 })
                        .y_labels(if j == 0 { 4 } else { 0 })
                        .x_label_formatter(&tx)
                        .y_label_formatter(&ty)
                        .label_style(("sans-serif", 11));
                    if i == d - 1 {
                        mesh.x_desc(axis_title(&cols[j].1, fj));
                    }
                    if j == 0 {
                        mesh.y_desc(axis_title(&cols[i].1, fi));
                    }
                    mesh.draw()?;
                    let nb = 30usize;
                    let mut grid = vec![0usize; nb * nb];
                    for (&x, &y) in draws[j].iter().zip(&draws[i]) {
                        let bx = ((x - x0) / (x1 - x0) * nb as f64).floor();
                        let by = ((y - y0) / (y1 - y0) * nb as f64).floor();
                        if bx >= 0.0 && by >= 0.0 && (bx as usize) < nb && (by as usize) < nb {
                            grid[by as usize * nb + bx as usize] += 1;
                        }
                    }
                    let top = *grid.iter().max().unwrap_or(&1) as f64;
                    let (bx, by) = ((x1 - x0) / nb as f64, (y1 - y0) / nb as f64);
                    chart.draw_series(grid.iter().enumerate().filter(|(_, &c)| c > 0).map(
                        |(idx, &c)| {
                            let (r, col) = (idx / nb, idx % nb);
                            let t = (c as f64 / top).sqrt();
                            let shade = |lo: f64, hi: f64| (hi + (lo - hi) * t) as u8;
                            Rectangle::new(
                                [
                                    (x0 + col as f64 * bx, y0 + r as f64 * by),
                                    (x0 + (col + 1) as f64 * bx, y0 + (r + 1) as f64 * by),
                                ],
                                RGBColor(
                                    shade(8.0, 235.0),
                                    shade(48.0, 242.0),
                                    shade(107.0, 250.0),
                                )
                                .filled(),
                            )
                        },
                    ))?;
                    let (zx, zy) = (g.sampled.optimum[*kj], g.sampled.optimum[*ki]);
                    chart.draw_series(std::iter::once(Cross::new(
                        (zx, zy),
                        5,
                        red.stroke_width(2),
                    )))?;
                }
            }
        }
        root.present()?;
    }
    Ok(svg)
}

/// Trace plots of `cols`: up to 8 walkers (each drawn at up to 600 points), the
/// burn-in shaded, the fit's optimum in red.
fn trace_svg(g: &GroupPosterior, cols: &[(usize, String)], title: &str) -> DrawResult<String> {
    let c = &g.sampled.chains;
    let d = cols.len();
    let mut svg = String::new();
    let stride = (c.steps / 600).max(1);
    let shown: Vec<usize> = (0..c.walkers)
        .step_by((c.walkers / 8).max(1))
        .take(8)
        .collect();
    {
        let root =
            SVGBackend::with_string(&mut svg, (900, 170 * d as u32 + 50)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 18))?;
        let areas = root.split_evenly((d, 1));
        let x1 = c.steps_run as f64;
        for (row, (k, name)) in cols.iter().enumerate() {
            let f = &g.free[*k];
            let all: Vec<f64> = (0..c.walkers).flat_map(|w| c.trace(w, *k, 0)).collect();
            let (y0, y1) = range_of(&all);
            let mut chart = ChartBuilder::on(&areas[row])
                .margin(6)
                .x_label_area_size(if row == d - 1 { 36 } else { 18 })
                .y_label_area_size(76)
                .build_cartesian_2d(0.0..x1, y0..y1)?;
            let ty = si_tick(f.transform);
            let mut mesh = chart.configure_mesh();
            let tx = |v: &f64| format!("{v:.0}");
            mesh.light_line_style(RGBColor(238, 238, 238))
                .x_label_formatter(&tx)
                .y_labels(4)
                .y_label_formatter(&ty)
                .y_desc(axis_title(name, f))
                .label_style(("sans-serif", 11));
            if row == d - 1 {
                mesh.x_desc("step");
            }
            mesh.draw()?;
            let burn = g.sampled.burn_in_steps as f64;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(0.0, y0), (burn, y1)],
                RGBColor(225, 225, 225).mix(0.6).filled(),
            )))?;
            for (i, &w) in shown.iter().enumerate() {
                let pts: Vec<(f64, f64)> = (0..c.steps)
                    .step_by(stride)
                    .map(|s| (((s + 1) * c.thin) as f64, c.at(s, w)[*k]))
                    .collect();
                let colour = Palette99::pick(i).mix(0.8);
                chart.draw_series(LineSeries::new(pts, colour.stroke_width(1)))?;
            }
            let zf = g.sampled.optimum[*k];
            chart.draw_series(DashedLineSeries::new(
                vec![(0.0, zf), (x1, zf)],
                6,
                4,
                RGBColor(214, 39, 40).stroke_width(2),
            ))?;
        }
        root.present()?;
    }
    Ok(svg)
}

use crate::format::esc;

fn interval(a: f64, b: f64) -> String {
    format!("[{}, {}]", sig(a), sig(b))
}

/// One tire's table rows: (cells) per input.
fn table_rows(p: &ExperimentPosterior, g: &GroupPosterior, tire: &str) -> Vec<Vec<String>> {
    tire_columns(g, tire)
        .into_iter()
        .map(|(k, name)| {
            let q = &g.sampled.params[k];
            let f = &g.free[k];
            let row = fit_row(p, tire, &name);
            let fit_ci = row
                .and_then(|r| r.ci95)
                .map_or("—".into(), |c| interval(c.0, c.1));
            let prof = row.and_then(|r| r.profile_ci95).map_or("—".into(), |c| {
                format!(
                    "[{}, {}]",
                    c.0.map_or("beyond grid".into(), sig),
                    c.1.map_or("beyond grid".into(), sig)
                )
            });
            vec![
                name,
                f.param.unit().to_string(),
                row.map_or("—".into(), |r| sig(r.value)),
                fit_ci,
                prof,
                sig(q.median),
                interval(q.q16, q.q84),
                interval(q.q025, q.q975),
                format!("{} ± {}", sig(q.mean), sig(q.sd)),
                format!("{:.0}", q.ess),
                format!("{:.4}", q.rhat),
                format!("{:.1}", q.tau),
                row.and_then(|r| r.truth).map_or("—".into(), sig),
                prior_text(f),
            ]
        })
        .collect()
}

const HEADER: [&str; 14] = [
    "input",
    "unit",
    "fit value",
    "fit 95 % (linearised)",
    "fit 95 % (profile)",
    "posterior median",
    "68 % credible",
    "95 % credible",
    "mean ± sd",
    "ESS",
    "R̂",
    "τ (steps)",
    "truth",
    "prior",
];

fn run_line(g: &GroupPosterior) -> String {
    let s = &g.sampled;
    format!(
        "{}: {} walkers × {} steps (burn-in {}, thin {}), seed {}, acceptance fraction {:.3}, {} kept draws",
        s.convergence.name(),
        s.chains.walkers,
        s.chains.steps_run,
        s.burn_in_steps,
        s.chains.thin,
        s.seed,
        s.chains.acceptance_fraction(),
        (s.chains.steps - s.burn_draws) * s.chains.walkers
    )
}

/// Writes the report folder; returns the paths written.
pub fn write_posterior_report(
    p: &ExperimentPosterior,
    dir: &Path,
) -> Result<Vec<PathBuf>, IoError> {
    let mut written = Vec::new();
    let draw = |r: DrawResult<String>, path: &Path| {
        r.map_err(|e| IoError::in_file(path, format!("cannot draw: {e}")))
    };
    let json_path = dir.join("posterior.json");
    let text = serde_json::to_string_pretty(&PosteriorRecord::new(p))
        .expect("a PosteriorRecord serialises");
    write_atomic(&json_path, format!("{text}\n").as_bytes())?;
    written.push(json_path);
    for g in &p.groups {
        let path = dir.join(format!("chains_{}.parquet", g.name));
        let mut df = chains_table(g)
            .map_err(|e| IoError::in_file(&path, format!("cannot make the table: {e}")))?;
        let mut bytes = Vec::new();
        ParquetWriter::new(&mut bytes)
            .finish(&mut df)
            .map_err(|e| IoError::in_file(&path, format!("cannot write the table: {e}")))?;
        write_atomic(&path, &bytes)?;
        written.push(path);
    }
    let mut pictures: Vec<(String, Vec<String>)> = Vec::new();
    for g in &p.groups {
        for tire in &g.tires {
            let cols = tire_columns(g, tire);
            let mut pics = Vec::new();
            for (stem, svg) in [
                (
                    "corner",
                    corner_svg(
                        g,
                        &cols,
                        &format!("tire {tire}: posterior (fit's optimum in red)"),
                    ),
                ),
                (
                    "trace",
                    trace_svg(
                        g,
                        &cols,
                        &format!(
                            "tire {tire}: traces of 8 walkers (burn-in grey, fit's optimum red)"
                        ),
                    ),
                ),
            ] {
                let name = format!("{stem}_{tire}.svg");
                let path = dir.join(&name);
                write_atomic(&path, draw(svg, &path)?.as_bytes())?;
                written.push(path);
                pics.push(name);
            }
            pictures.push((tire.clone(), pics));
        }
    }
    let (md, html) = pages(p, &pictures);
    for (name, text) in [("posterior.md", md), ("posterior.html", html)] {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}

/// posterior.md and posterior.html.
fn pages(p: &ExperimentPosterior, pictures: &[(String, Vec<String>)]) -> (String, String) {
    let f = &p.fit;
    let mut md = String::new();
    let mut html =
        String::from("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
    let _ = write!(
        html,
        "<title>Posterior: {}</title>\n<style>body{{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em}}table{{border-collapse:collapse;margin:0.5em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;vertical-align:top;text-align:left}}.warn{{background:#fff3cd;border:1px solid #e0b400;padding:0.5em 1em;margin:1em 0}}img{{max-width:100%;border:1px solid #eee}}</style></head><body>\n",
        esc(&f.name)
    );
    let intro = format!(
        "Campaign `{}`{}; loss `{}`; film `{}`. The fit ran first (as `atiim fit` does); the walkers started around its optimum.",
        f.campaign,
        if f.synthetic { " (synthetic: truth beside the estimates)" } else { "" },
        f.loss.name(),
        f.film.name()
    );
    let variant = f.variant.sentence(f.beta);
    let _ = writeln!(md, "# Posterior: {}\n\n{intro}\n\n{variant}\n", f.name);
    let _ = writeln!(
        html,
        "<h1>Posterior: {}</h1>\n<p>{}</p>\n<p>{}</p>\n<p>The same as tables: <a href=\"posterior.md\">posterior.md</a>, <a href=\"posterior.json\">posterior.json</a>; the chains: {}.</p>",
        esc(&f.name),
        esc(&intro),
        esc(&variant),
        p.groups
            .iter()
            .map(|g| format!("<a href=\"chains_{0}.parquet\">chains_{0}.parquet</a>", esc(&g.name)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let s = &p.settings;
    let how = [
        format!("Likelihood and prior: {}.", likelihood_text(p)),
        "Prior per input in the table: flat in the fitted coordinate over the bounds (log-uniform for log-space inputs) unless the experiment gives one.".to_string(),
        format!(
            "Sampler: affine-invariant ensemble, stretch move a = 2, in {ENSEMBLES} independent ensembles (R̂ compares them); walkers {}, steps {}, burn-in {}, thin {}, seed {}{}; targets ESS ≥ {} and R̂ ≤ {RHAT_TARGET} for every input (method: docs/formats.md, `[posterior]`).",
            s.walkers.map_or(format!("{ENSEMBLES} × max(8, 2 × inputs + 2)"), |w| w.to_string()),
            s.steps,
            s.burn_in,
            s.thin,
            s.seed,
            s.until_ess.map_or(String::new(), |n| format!(", extended until ESS ≥ {n} up to {} steps", s.max_steps)),
            s.until_ess.unwrap_or(400),
        ),
        "Credible intervals are the 16–84 % and 2.5–97.5 % quantiles of the kept draws; the fit's 95 % intervals (linearised: value ± 1.96 stderr; profile likelihood) are beside them.".to_string(),
    ];
    md.push_str("## How it was sampled\n\n");
    html.push_str("<h2>How it was sampled</h2>\n<ul>\n");
    for h in &how {
        let _ = writeln!(md, "- {h}");
        let _ = writeln!(html, "<li>{}</li>", esc(h));
    }
    md.push('\n');
    html.push_str("</ul>\n");
    for g in &p.groups {
        if g.name == "shared" {
            let line = run_line(g);
            let _ = writeln!(md, "## Joint sampling (shared inputs)\n\n{line}\n");
            let _ = writeln!(
                html,
                "<h2>Joint sampling (shared inputs)</h2>\n<p>{}</p>",
                esc(&line)
            );
            warnings(&mut md, &mut html, &g.sampled.warnings);
        }
        for tire in &g.tires {
            let _ = writeln!(md, "## Tire {tire}\n");
            let _ = writeln!(html, "<section><h2>Tire {}</h2>", esc(tire));
            if g.name != "shared" {
                let line = run_line(g);
                let _ = writeln!(md, "{line}\n");
                let _ = writeln!(html, "<p>{}</p>", esc(&line));
            }
            let tf = f.tires.iter().find(|t| &t.tire == tire);
            if let Some(u) = tf.and_then(|t| t.uncertainty.as_ref()) {
                let note = format!(
                    "The fit's χ²_red = {}{}",
                    sig(u.reduced_chi2),
                    if u.scale_covar {
                        ": its intervals are scaled by √χ²_red, the posterior's are not (σ as given)."
                    } else {
                        "."
                    }
                );
                let _ = writeln!(md, "{note}\n");
                let _ = writeln!(html, "<p>{}</p>", esc(&note));
            }
            let rows = table_rows(p, g, tire);
            let _ = writeln!(md, "| {} |", HEADER.join(" | "));
            let _ = writeln!(md, "|{}", "---|".repeat(HEADER.len()));
            html.push_str("<table><tr>");
            for h in HEADER {
                let _ = write!(html, "<th>{}</th>", esc(h));
            }
            html.push_str("</tr>\n");
            for r in &rows {
                let _ = writeln!(md, "| {} |", r.join(" | "));
                html.push_str("<tr>");
                for c in r {
                    let _ = write!(html, "<td>{}</td>", esc(c));
                }
                html.push_str("</tr>\n");
            }
            html.push_str("</table>\n");
            md.push('\n');
            if g.name != "shared" {
                warnings(&mut md, &mut html, &g.sampled.warnings);
            }
            if let Some((_, pics)) = pictures.iter().find(|(t, _)| t == tire) {
                for pic in pics {
                    let _ = writeln!(md, "![{pic}]({pic})\n");
                    let _ = writeln!(
                        html,
                        "<figure><a href=\"{0}\"><img src=\"{0}\" alt=\"{0}\"></a></figure>",
                        esc(pic)
                    );
                }
            }
            html.push_str("</section>\n");
        }
    }
    html.push_str(super::html::RENDER_CHECK);
    html.push_str("</body></html>\n");
    (md, html)
}

fn warnings(md: &mut String, html: &mut String, ws: &[String]) {
    if ws.is_empty() {
        return;
    }
    md.push_str("Warnings:\n\n");
    html.push_str("<div class=\"warn\"><b>Warnings</b><ul>\n");
    for w in ws {
        let _ = writeln!(md, "- {w}");
        let _ = writeln!(html, "<li>{}</li>", esc(w));
    }
    md.push('\n');
    html.push_str("</ul></div>\n");
}
