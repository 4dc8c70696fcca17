//! A posterior's report folder: `posterior.json`, the chains (`chains_SET.parquet`),
//! `posterior.md`, `posterior.html`, and per tire a corner plot (`corner_TIRE.svg`:
//! marginal histograms and pairwise 2-D histograms) and trace plots
//! (`trace_TIRE.svg`), in the fitted coordinates (log axes for log-space inputs)
//! with ticks at round values in display units (d in mm, l in µm). Every file goes through a temporary file and a rename.

use super::fit::sig;
use super::plot::{
    display_unit, legend_rows, linear_ticks, tick_formatter, tick_label, LegendEntry, Mark,
    TickedAxis, LABELS, PALETTE,
};
use super::text::{profile_interval, with_display};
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

/// The ticks of an axis in the fitted coordinate over `z0..z1`: round values of the
/// input in its display unit (at most `n`; 1, 2, 5 × 10ᵏ over a log axis spanning
/// more than a decade) placed at their fitted coordinate (ln θ on a log axis), and
/// their labels in the display unit.
fn coord_ticks(
    f: &Parameter,
    (z0, z1): (f64, f64),
    n: usize,
) -> (Vec<f64>, impl Fn(&f64) -> String) {
    let (scale, _) = display_unit(f.param);
    let t = f.transform;
    let shown = move |z: f64| t.to_param(z) * scale;
    let (a, b) = (shown(z0), shown(z1));
    let mut values = linear_ticks(a, b, n);
    let mut step = match values.as_slice() {
        [x, y, ..] => Some((y - x).abs()),
        _ => None,
    };
    if t == Transform::Log && a > 0.0 && b / a > 10.0 {
        let decades = |mants: &[f64]| -> Vec<f64> {
            let mut out = Vec::new();
            for k in (a.log10().floor() as i32)..=(b.log10().ceil() as i32) {
                for m in mants {
                    let v = m * 10f64.powi(k);
                    if v >= a && v <= b {
                        out.push(v);
                    }
                }
            }
            out
        };
        values = decades(&[1.0, 2.0, 5.0]);
        if values.len() > n {
            values = decades(&[1.0]);
        }
        step = None;
    }
    let magnitude = a.abs().max(b.abs());
    let at: Vec<f64> = values.iter().map(|v| t.to_internal(v / scale)).collect();
    let label = move |z: &f64| {
        let v = shown(*z);
        match step {
            Some(st) => tick_label(v, st, magnitude),
            None => tick_label(v, v.abs(), v.abs()),
        }
    };
    (at, label)
}

/// An axis title: the input in its display unit and whether the axis is
/// logarithmic: "d (mm), log axis".
fn axis_title(name: &str, f: &Parameter) -> String {
    let label = match display_unit(f.param).1 {
        "-" => name.to_string(),
        unit => format!("{name} ({unit})"),
    };
    match f.transform {
        Transform::Log => format!("{label}, log axis"),
        Transform::Linear => label,
    }
}

/// (min, max) of the kept draws of entry k, padded; a point widened.
fn range_of(v: &[f64]) -> (f64, f64) {
    range_with(v, None)
}

/// [`range_of`] widened to hold `also` (the truth) when it lies within one span of
/// the draws (a truth farther off is not drawn).
fn range_with(v: &[f64], also: Option<f64>) -> (f64, f64) {
    let (mut lo, mut hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if let Some(t) = also.filter(|t| t.is_finite() && lo.is_finite()) {
        let span = (hi - lo).max(lo.abs().max(1e-12) * 1e-3);
        if t >= lo - span && t <= hi + span {
            (lo, hi) = (lo.min(t), hi.max(t));
        }
    }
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

/// The fit's optimum's colour in the corner and trace plots.
const RED_OPT: RGBColor = RGBColor(214, 39, 40);

/// What every panel of a corner plot draws from.
struct Corner<'a> {
    g: &'a GroupPosterior,
    cols: &'a [(usize, String)],
    /// The kept draws per column, fitted coordinate
    draws: Vec<Vec<f64>>,
    /// The axis range per column
    ranges: Vec<(f64, f64)>,
    /// The truth per column, fitted coordinate
    truth_z: Vec<Option<f64>>,
}

impl Corner<'_> {
    /// The truth of column `c` where it lies on its axis.
    fn shown(&self, c: usize) -> Option<f64> {
        self.truth_z[c].filter(|z| *z >= self.ranges[c].0 && *z <= self.ranges[c].1)
    }

    /// Label area sizes of panel (i, j): x labels on the bottom row, y labels on the
    /// first column.
    fn label_areas(&self, i: usize, j: usize) -> (u32, u32) {
        let d = self.cols.len();
        (if i == d - 1 { 44 } else { 8 }, if j == 0 { 64 } else { 8 })
    }
}

type Area<'b> = DrawingArea<SVGBackend<'b>, plotters::coord::Shift>;

/// A diagonal panel: the histogram of column `i`, its 2.5/50/97.5 % quantiles, the
/// truth and the fit's optimum.
fn diagonal_panel(area: &Area<'_>, cp: &Corner<'_>, i: usize) -> DrawResult<()> {
    let d = cp.cols.len();
    let bins = 36usize;
    let k = cp.cols[i].0;
    let f = &cp.g.free[k];
    let (xl, yl) = cp.label_areas(i, i);
    let (x0, x1) = cp.ranges[i];
    let (xt, xf) = coord_ticks(f, (x0, x1), 4);
    let mut counts = vec![0usize; bins];
    for &x in &cp.draws[i] {
        let b = (((x - x0) / (x1 - x0)) * bins as f64).floor();
        if b >= 0.0 && (b as usize) < bins {
            counts[b as usize] += 1;
        }
    }
    let top = *counts.iter().max().unwrap_or(&1) as f64 * 1.08;
    let mut chart = ChartBuilder::on(area)
        .margin(4)
        .margin_right(14)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(TickedAxis::new(x0, x1, xt, Vec::new()), 0.0..top.max(1.0))?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh()
        .y_labels(0)
        .x_label_formatter(&xf)
        .label_style(("sans-serif", 11));
    if i == d - 1 {
        mesh.x_desc(axis_title(&cp.cols[i].1, f));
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
    let q = &cp.g.sampled.params[k];
    for (v, dashed) in [(q.q025, true), (q.median, false), (q.q975, true)] {
        let z = f.transform.to_internal(v);
        let style = BLACK.stroke_width(1);
        if dashed {
            chart.draw_series(DashedLineSeries::new(vec![(z, 0.0), (z, top)], 4, 3, style))?;
        } else {
            chart.draw_series(LineSeries::new(vec![(z, 0.0), (z, top)], style))?;
        }
    }
    if let Some(zt) = cp.shown(i) {
        chart.draw_series(LineSeries::new(
            vec![(zt, 0.0), (zt, top)],
            PALETTE[2].stroke_width(2),
        ))?;
    }
    let zf = cp.g.sampled.optimum[k];
    chart.draw_series(LineSeries::new(
        vec![(zf, 0.0), (zf, top)],
        RED_OPT.stroke_width(2),
    ))?;
    Ok(())
}

/// A panel below the diagonal: the 2-D histogram of columns `j` (x) and `i` (y),
/// the truth (○) and the fit's optimum (×).
fn pair_panel(area: &Area<'_>, cp: &Corner<'_>, i: usize, j: usize) -> DrawResult<()> {
    let d = cp.cols.len();
    let (ki, kj) = (cp.cols[i].0, cp.cols[j].0);
    let (fi, fj) = (&cp.g.free[ki], &cp.g.free[kj]);
    let (xl, yl) = cp.label_areas(i, j);
    let ((x0, x1), (y0, y1)) = (cp.ranges[j], cp.ranges[i]);
    // Ticks on the bottom row's x axes and the first column's y axes only.
    let (xt, xf) = coord_ticks(fj, (x0, x1), 4);
    let (yt, yf) = coord_ticks(fi, (y0, y1), 4);
    let xt = if i == d - 1 { xt } else { Vec::new() };
    let yt = if j == 0 { yt } else { Vec::new() };
    let mut chart = ChartBuilder::on(area)
        .margin(4)
        .margin_right(14)
        .x_label_area_size(xl)
        .y_label_area_size(yl)
        .build_cartesian_2d(
            TickedAxis::new(x0, x1, xt, Vec::new()),
            TickedAxis::new(y0, y1, yt, Vec::new()),
        )?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh()
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .label_style(("sans-serif", 11));
    if i == d - 1 {
        mesh.x_desc(axis_title(&cp.cols[j].1, fj));
    }
    if j == 0 {
        mesh.y_desc(axis_title(&cp.cols[i].1, fi));
    }
    mesh.draw()?;
    let nb = 30usize;
    let mut grid = vec![0usize; nb * nb];
    for (&x, &y) in cp.draws[j].iter().zip(&cp.draws[i]) {
        let bx = ((x - x0) / (x1 - x0) * nb as f64).floor();
        let by = ((y - y0) / (y1 - y0) * nb as f64).floor();
        if bx >= 0.0 && by >= 0.0 && (bx as usize) < nb && (by as usize) < nb {
            grid[by as usize * nb + bx as usize] += 1;
        }
    }
    let top = *grid.iter().max().unwrap_or(&1) as f64;
    let (bx, by) = ((x1 - x0) / nb as f64, (y1 - y0) / nb as f64);
    chart.draw_series(
        grid.iter()
            .enumerate()
            .filter(|(_, &c)| c > 0)
            .map(|(idx, &c)| {
                let (r, col) = (idx / nb, idx % nb);
                let t = (c as f64 / top).sqrt();
                let shade = |lo: f64, hi: f64| (hi + (lo - hi) * t) as u8;
                Rectangle::new(
                    [
                        (x0 + col as f64 * bx, y0 + r as f64 * by),
                        (x0 + (col + 1) as f64 * bx, y0 + (r + 1) as f64 * by),
                    ],
                    RGBColor(shade(8.0, 235.0), shade(48.0, 242.0), shade(107.0, 250.0)).filled(),
                )
            }),
    )?;
    if let (Some(tx), Some(ty)) = (cp.shown(j), cp.shown(i)) {
        chart.draw_series(std::iter::once(Circle::new(
            (tx, ty),
            5,
            PALETTE[2].stroke_width(2),
        )))?;
    }
    let (zx, zy) = (cp.g.sampled.optimum[kj], cp.g.sampled.optimum[ki]);
    chart.draw_series(std::iter::once(Cross::new(
        (zx, zy),
        5,
        RED_OPT.stroke_width(2),
    )))?;
    Ok(())
}

/// Corner plot of `cols` of a sampled set: histograms on the diagonal, 2-D
/// histograms below, the fit's optimum in red and the truth (`truth`, SI, per
/// column, on a synthetic campaign) in green, a legend under the title.
fn corner_svg(
    g: &GroupPosterior,
    cols: &[(usize, String)],
    truth: &[Option<f64>],
    title: &str,
) -> DrawResult<String> {
    let d = cols.len();
    let draws: Vec<Vec<f64>> = cols.iter().map(|(k, _)| g.sampled.pooled(*k)).collect();
    // The truth in the fitted coordinate, per column.
    let truth_z: Vec<Option<f64>> = cols
        .iter()
        .enumerate()
        .map(|(c, (k, _))| {
            truth
                .get(c)
                .copied()
                .flatten()
                .map(|t| g.free[*k].transform.to_internal(t))
                .filter(|z| z.is_finite())
        })
        .collect();
    let ranges: Vec<(f64, f64)> = draws
        .iter()
        .zip(&truth_z)
        .map(|(v, t)| range_with(v, *t))
        .collect();
    let cp = Corner {
        g,
        cols,
        draws,
        ranges,
        truth_z,
    };
    let panel = 210u32;
    let legend_h = 28u32;
    let (w, h) = (panel * d as u32 + 40, panel * d as u32 + 60 + legend_h);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 18))?;
        let (strip, root) = root.split_vertically(legend_h);
        let mut entries = vec![
            LegendEntry {
                mark: Mark::Line,
                colour: RED_OPT,
                text: "fit's optimum (× in the 2-D panels)".into(),
            },
            LegendEntry {
                mark: Mark::Line,
                colour: BLACK,
                text: "posterior median".into(),
            },
            LegendEntry {
                mark: Mark::Dashed,
                colour: BLACK,
                text: "2.5 % and 97.5 % quantiles".into(),
            },
        ];
        if (0..d).any(|c| cp.shown(c).is_some()) {
            entries.insert(
                1,
                LegendEntry {
                    mark: Mark::Line,
                    colour: PALETTE[2],
                    text: "truth (○ in the 2-D panels)".into(),
                },
            );
        }
        legend_rows(&strip, &entries, (12, 4), 12)?;
        let areas = root.split_evenly((d, d));
        for i in 0..d {
            for j in 0..=i {
                if i == j {
                    diagonal_panel(&areas[i * d + j], &cp, i)?;
                } else {
                    pair_panel(&areas[i * d + j], &cp, i, j)?;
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
            let (yt, ty) = coord_ticks(f, (y0, y1), 4);
            let mut chart = ChartBuilder::on(&areas[row])
                .margin(6)
                .margin_right(16)
                .x_label_area_size(if row == d - 1 { 36 } else { 18 })
                .y_label_area_size(76)
                .build_cartesian_2d(0.0..x1, TickedAxis::new(y0, y1, yt, Vec::new()))?;
            let mut mesh = chart.configure_mesh();
            let tx = tick_formatter(0.0, x1, LABELS);
            mesh.light_line_style(RGBColor(238, 238, 238))
                .x_label_formatter(&tx)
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
                RED_OPT.stroke_width(2),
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
            let prof = profile_interval(row.and_then(|r| r.profile_ci95));
            vec![
                name,
                f.param.unit().to_string(),
                row.map_or("—".into(), |r| with_display(f.param, r.value)),
                fit_ci,
                prof,
                with_display(f.param, q.median),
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
    let scale = s.noise_scale.map_or(String::new(), |n| {
        format!(
            "; noise scale s = {} (95 % {}–{}, the σ's of tests.csv × s; from {} draws)",
            sig(n.median),
            sig(n.q025),
            sig(n.q975),
            n.draws
        )
    });
    format!(
        "{}: {} walkers × {} steps (burn-in {}, thin {}), seed {}, acceptance fraction {:.3}, {} kept draws{scale}",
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

/// The fit's quality warnings, per tire, as the fit report words them: a posterior
/// of a fit that does not describe its data is never shown without them.
fn fit_verdict(p: &ExperimentPosterior) -> Vec<String> {
    p.fit
        .tires
        .iter()
        .flat_map(|t| {
            crate::calibrate::quality::warnings(t)
                .into_iter()
                .map(move |w| format!("tire {}: {w}", t.tire))
        })
        .collect()
}

/// Writes the report folder; returns the paths written. `inputs`: the SHA-256 of
/// each file the posterior was sampled from, hashed before sampling
/// ([`crate::report::provenance::input_hashes`]), recorded in posterior.json.
pub fn write_posterior_report(
    p: &ExperimentPosterior,
    inputs: &std::collections::BTreeMap<String, String>,
    dir: &Path,
) -> Result<Vec<PathBuf>, IoError> {
    let mut written = Vec::new();
    let draw = |r: DrawResult<String>, path: &Path| {
        r.map_err(|e| IoError::in_file(path, format!("cannot draw: {e}")))
    };
    let json_path = dir.join("posterior.json");
    let record = PosteriorRecord {
        inputs_sha256: inputs.clone(),
        ..PosteriorRecord::new(p)
    };
    let text = super::record_json(&record, &json_path)?;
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
                        &cols
                            .iter()
                            .map(|(_, name)| fit_row(p, tire, name).and_then(|r| r.truth))
                            .collect::<Vec<_>>(),
                        &format!("tire {tire}: posterior"),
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
    let mut html = super::page::head(&format!("Posterior: {}", f.name));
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
        super::page::inline(&intro),
        super::page::inline(&variant),
        p.groups
            .iter()
            .map(|g| format!("<a href=\"chains_{0}.parquet\">chains_{0}.parquet</a>", esc(&g.name)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let verdict = fit_verdict(p);
    if !verdict.is_empty() {
        md.push_str(
            "## ⚠ The fit's warnings

",
        );
        html.push_str(
            "<h2>⚠ The fit's warnings</h2>
",
        );
        warnings(&mut md, &mut html, &verdict);
    }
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
        let _ = writeln!(html, "<li>{}</li>", super::page::inline(h));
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
                super::page::inline(&line)
            );
            warnings(&mut md, &mut html, &g.sampled.warnings);
        }
        for tire in &g.tires {
            let _ = writeln!(md, "## Tire {tire}\n");
            let _ = writeln!(html, "<section><h2>Tire {}</h2>", esc(tire));
            if g.name != "shared" {
                let line = run_line(g);
                let _ = writeln!(md, "{line}\n");
                let _ = writeln!(html, "<p>{}</p>", super::page::inline(&line));
            }
            let tf = f.tires.iter().find(|t| &t.tire == tire);
            if let Some(u) = tf.and_then(|t| t.uncertainty.as_ref()) {
                let posterior = match p.settings.noise {
                    crate::posterior::settings::Noise::Scaled => {
                        "the posterior's by its sampled noise scale s (noise = \"scaled\")"
                    }
                    crate::posterior::settings::Noise::Stated => {
                        "the posterior's are not (noise = \"stated\": σ as given)"
                    }
                };
                let note = format!(
                    "The fit's χ²_red = {}{}",
                    crate::format::stat(u.reduced_chi2),
                    if u.scale_covar {
                        format!(": its intervals are scaled by √χ²_red, {posterior}.")
                    } else {
                        format!(" (its intervals not scaled); {posterior}.")
                    }
                );
                let _ = writeln!(md, "{note}\n");
                let _ = writeln!(html, "<p>{}</p>", super::page::inline(&note));
            }
            let rows = table_rows(p, g, tire);
            let _ = writeln!(md, "| {} |", HEADER.join(" | "));
            let _ = writeln!(md, "|{}", "---|".repeat(HEADER.len()));
            html.push_str("<table><tr>");
            for h in HEADER {
                let _ = write!(html, "<th>{}</th>", super::page::inline(h));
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
    html.push_str(&super::page::foot());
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
