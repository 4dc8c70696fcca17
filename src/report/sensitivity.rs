//! A sensitivity study's folder: `sobol`, `morris`, `elasticities` and `curves`
//! tables (CSV + Parquet), bar charts of the indices with their intervals, the
//! curves, and `summary.md`.

use super::plot::{bars_svg, tick_formatter, BarGroup, LABELS};
use super::table::write_table;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::sensitivity::settings::{SensitivitySettings, SobolInterval};
use crate::sensitivity::{Study, StudyResult};
use polars::prelude::{Column, DataFrame};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One panel per output, each with its own y-axis (μ values and the wet fraction
/// differ by orders of magnitude), stacked over the same x-axis. Non-finite points
/// are left out.
fn curves_svg(
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<String, Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let n = panels.len().max(1);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (640, 60 + 200 * n as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 16))?;
        for (k, (area, (name, lines))) in root.split_evenly((n, 1)).iter().zip(panels).enumerate() {
            let lines: Vec<(&str, Vec<(f64, f64)>)> = lines
                .iter()
                .map(|(label, pts)| {
                    let pts = pts
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect();
                    (label.as_str(), pts)
                })
                .collect();
            let fold = |f: fn(&(f64, f64)) -> f64| {
                lines
                    .iter()
                    .flat_map(|(_, pts)| pts.iter().map(f))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    })
            };
            let (x0, x1) = fold(|p| p.0);
            let (y0, y1) = fold(|p| p.1);
            let pad = |a: f64, b: f64| {
                if !(a.is_finite() && b.is_finite()) {
                    (0.0, 1.0)
                } else if b > a {
                    (a - 0.05 * (b - a), b + 0.05 * (b - a))
                } else {
                    let h = a.abs().max(1e-12) * 0.05;
                    (a - h, a + h)
                }
            };
            let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
            let mut chart = ChartBuilder::on(area)
                .margin(6)
                .x_label_area_size(30)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            let xf = tick_formatter(x0, x1, LABELS);
            let yf = tick_formatter(y0, y1, LABELS);
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(*name)
                .label_style(("sans-serif", 11))
                .x_label_formatter(&xf)
                .y_label_formatter(&yf)
                .draw()?;
            let one = lines.len() == 1;
            for (i, (label, pts)) in lines.iter().enumerate() {
                // one line: the panel's colour (as before); several: the tires' colours
                // of the other pages
                let c: plotters::style::RGBColor = if one {
                    let (r, g, b) = Palette99::pick(k).to_rgba().rgb();
                    RGBColor(r, g, b)
                } else {
                    super::plot::PALETTE[i % super::plot::PALETTE.len()]
                };
                let drawn =
                    chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?;
                if !one {
                    drawn.label(*label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                    });
                }
            }
            if !one {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK.mix(0.3))
                    .label_font(("sans-serif", 11))
                    .draw()?;
            }
        }
        root.present()?;
    }
    Ok(svg)
}

/// One panel of [`curves_svg`]: the output's name and its lines (label, points).
type Panel<'a> = (&'a str, Vec<(String, Vec<(f64, f64)>)>);

fn df(dir: &Path, name: &str, cols: Vec<Column>) -> Result<DataFrame, IoError> {
    let h = cols.first().map_or(0, |c| c.len());
    DataFrame::new(h, cols)
        .map_err(|e| IoError::in_file(&dir.join(name), format!("cannot build the table: {e}")))
}

/// The label of a study's Sobol intervals, as every table, picture and summary
/// states it.
pub fn interval_label(spec: &SensitivitySettings) -> String {
    match spec.interval {
        SobolInterval::Replicates => {
            format!("Student-t over {} independent scrambles", spec.replicates)
        }
        SobolInterval::Bootstrap => format!(
            "percentile bootstrap ({} resamples) over one design",
            spec.bootstrap
        ),
    }
}

/// An input's range as a report states it: the factor and the tests' own values for
/// a relative range, the values for an absolute one.
fn range_text(s: &Study, j: usize) -> String {
    let inp = &s.inputs[j];
    if inp.relative {
        let (a, b) = s.own_range(j);
        let own = if a == b {
            format!("{a:.4e}")
        } else {
            format!("{a:.4e} … {b:.4e}")
        };
        format!("×[{}, {}] of each test's {own}", inp.lo, inp.hi)
    } else {
        format!("[{:.4e}, {:.4e}]", inp.lo, inp.hi)
    }
}

/// The paper's conclusions about E and c_p checked on each tire's study
/// ([`crate::sensitivity::conclusions`]); nothing where the study has none of their
/// inputs and outputs.
fn conclusions_md(md: &mut String, studies: &[Study], results: &[StudyResult]) {
    let rows: Vec<(String, crate::sensitivity::conclusions::Checked)> = studies
        .iter()
        .zip(results)
        .flat_map(|(s, r)| {
            crate::sensitivity::conclusions::check(s, r)
                .into_iter()
                .map(move |c| (s.tire.clone(), c))
        })
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "## The paper's conclusions at these conditions\n\n\
         Each claim of the paper about the tread compound, against the end-to-end change of the \
         output over the input's range here (the other inputs at base) and its elasticity at the \
         base.\n\n| tire | input | output | the paper | Δy over range | elasticity | here |\n|---|---|---|---|---|---|---|"
    );
    for (tire, c) in rows {
        let _ = writeln!(
            md,
            "| {tire} | {} | {} | {} ({}) | {:+.3e} | {} | {} |",
            c.claim.input.name(),
            c.claim.output.name(),
            if c.claim.direction > 0 {
                "rises"
            } else {
                "falls"
            },
            c.claim.source,
            c.range_change,
            c.elasticity.map_or("—".to_string(), |e| format!("{e:+.3}")),
            c.verdict.text()
        );
    }
    let _ = writeln!(md);
}

/// The Sobol, Morris and elasticity tables (one row per tire, output and input).
fn index_tables(
    dir: &Path,
    label: &str,
    studies: &[Study],
    results: &[StudyResult],
) -> Result<Vec<PathBuf>, IoError> {
    let mut out = Vec::new();
    let (mut t, mut o, mut i) = (Vec::new(), Vec::new(), Vec::new());
    let (mut s1, mut s1l, mut s1h, mut s1e, mut st, mut stl, mut sth, mut ste) = (
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
        vec![],
    );
    let (mut ms, mut msd, mut mmu) = (vec![], vec![], vec![]);
    let (mut el, mut el2, mut sm, mut dy, mut rel) = (vec![], vec![], vec![], vec![], vec![]);
    // the bottom line's ±10 % changes (percent), per row
    let mut pcs: [Vec<Option<f64>>; 5] = Default::default();
    let mut pc_smooth: Vec<Option<bool>> = vec![];
    for (s, r) in studies.iter().zip(results) {
        for (oi, out_kind) in s.outputs.iter().enumerate() {
            for (j, inp) in s.inputs.iter().enumerate() {
                t.push(s.tire.clone());
                o.push(out_kind.name().to_string());
                i.push(inp.param.name().to_string());
                let so = &r.sobol[oi];
                s1.push(so.first[j]);
                s1l.push(so.first_ci[j].0);
                s1h.push(so.first_ci[j].1);
                s1e.push(so.first_se[j]);
                st.push(so.total[j]);
                stl.push(so.total_ci[j].0);
                sth.push(so.total_ci[j].1);
                ste.push(so.total_se[j]);
                ms.push(r.morris[oi][j].0);
                msd.push(r.morris[oi][j].1);
                mmu.push(r.morris[oi][j].2);
                let l = &r.local[oi][j];
                el.push(l.elasticity);
                el2.push(l.elasticity_large);
                sm.push(l.smooth);
                dy.push(l.range_change);
                rel.push(l.range_elasticity);
                let c = r.plus10.get(oi).and_then(|v| v.get(j)).copied().flatten();
                pcs[0].push(c.map(|c| c.plus));
                pcs[1].push(c.map(|c| c.minus));
                pcs[2].push(c.map(|c| c.twice_half));
                pcs[3].push(c.and_then(|c| c.tests).map(|t| t.0));
                pcs[4].push(c.and_then(|c| c.tests).map(|t| t.1));
                pc_smooth.push(c.map(|c| c.smooth()));
            }
        }
    }
    let key = || {
        vec![
            Column::new("tire".into(), t.clone()),
            Column::new("output".into(), o.clone()),
            Column::new("input".into(), i.clone()),
        ]
    };
    let mut c = key();
    c.extend([
        Column::new("S1".into(), s1.clone()),
        Column::new("S1_lo95".into(), s1l),
        Column::new("S1_hi95".into(), s1h),
        Column::new("S1_se".into(), s1e),
        Column::new("ST".into(), st.clone()),
        Column::new("ST_lo95".into(), stl),
        Column::new("ST_hi95".into(), sth),
        Column::new("ST_se".into(), ste),
        Column::new("interval".into(), vec![label.to_string(); t.len()]),
    ]);
    out.extend(write_table(&mut df(dir, "sobol.csv", c)?, dir, "sobol")?);
    let mut c = key();
    c.extend([
        Column::new("mu_star".into(), ms),
        Column::new("sigma".into(), msd),
        Column::new("mu".into(), mmu),
    ]);
    out.extend(write_table(&mut df(dir, "morris.csv", c)?, dir, "morris")?);
    let mut c = key();
    c.extend([
        Column::new("elasticity".into(), el),
        Column::new("elasticity_large_step".into(), el2),
        Column::new("smooth".into(), sm),
        Column::new("range_change".into(), dy),
        Column::new("range_elasticity".into(), rel),
    ]);
    out.extend(write_table(
        &mut df(dir, "elasticities.csv", c)?,
        dir,
        "elasticities",
    )?);
    let mut c = key();
    let [p, m, h, lo, hi] = pcs;
    c.extend([
        Column::new("plus10_pct".into(), p),
        Column::new("minus10_pct".into(), m),
        Column::new("twice_plus5_pct".into(), h),
        Column::new("tests_lo_pct".into(), lo),
        Column::new("tests_hi_pct".into(), hi),
        Column::new("smooth".into(), pc_smooth),
    ]);
    out.extend(write_table(
        &mut df(dir, "percent_changes.csv", c)?,
        dir,
        "percent_changes",
    )?);
    Ok(out)
}

/// The one-at-a-time curves' table.
fn curves_table(
    dir: &Path,
    studies: &[Study],
    results: &[StudyResult],
) -> Result<Vec<PathBuf>, IoError> {
    let mut out = Vec::new();
    // Curves: one row per (tire, input, coordinate) with every output.
    let (mut ct, mut ci, mut cv, mut cf) = (vec![], vec![], vec![], vec![]);
    let n_out = studies.first().map_or(0, |s| s.outputs.len());
    let mut cy: Vec<Vec<f64>> = vec![Vec::new(); n_out];
    for (s, r) in studies.iter().zip(results) {
        for (j, (xs, ys)) in r.curves.iter().enumerate() {
            let inp = &s.inputs[j];
            for (x, y) in xs.iter().zip(ys) {
                ct.push(s.tire.clone());
                ci.push(inp.param.name().to_string());
                cv.push(absolute(s, j, *x));
                cf.push(inp.relative.then_some(*x));
                for (k, v) in y.iter().enumerate() {
                    cy[k].push(*v);
                }
            }
        }
    }
    let mut c = vec![
        Column::new("tire".into(), ct),
        Column::new("input".into(), ci),
        Column::new("value".into(), cv),
        Column::new("factor".into(), cf),
    ];
    if let Some(s) = studies.first() {
        for (k, o) in s.outputs.iter().enumerate() {
            c.push(Column::new(o.name().into(), cy[k].clone()));
        }
    }
    out.extend(write_table(&mut df(dir, "curves.csv", c)?, dir, "curves")?);
    Ok(out)
}

/// The input's value at curve coordinate `x` of study `s`'s input `j`: `x` itself, or
/// for a relative input the first test's own value × the factor `x`.
fn absolute(s: &Study, j: usize, x: f64) -> f64 {
    if s.inputs[j].relative {
        x * s.own.first().map_or(f64::NAN, |o| o[j])
    } else {
        x
    }
}

/// The Sobol bar charts and the curves' pictures; returns their file names.
fn pictures(
    dir: &Path,
    label: &str,
    studies: &[Study],
    results: &[StudyResult],
) -> Result<Vec<String>, IoError> {
    // Pictures.
    let draw = |r: Result<String, Box<dyn std::error::Error>>, p: &Path| {
        r.map_err(|e| IoError::in_file(p, format!("cannot draw: {e}")))
    };
    let mut pictures = Vec::new();
    for (s, r) in studies.iter().zip(results) {
        for (oi, kind) in s.outputs.iter().enumerate() {
            let so = &r.sobol[oi];
            let names: Vec<String> = s
                .inputs
                .iter()
                .map(|i| i.param.name().to_string())
                .collect();
            let groups = vec![
                BarGroup {
                    name: "S1 (first order)".into(),
                    values: so.first.clone(),
                    intervals: so.first_ci.clone(),
                },
                BarGroup {
                    name: "ST (total)".into(),
                    values: so.total.clone(),
                    intervals: so.total_ci.clone(),
                },
            ];
            let name = format!("sobol_{}_{}.svg", s.tire, kind.name());
            let p = dir.join(&name);
            let svg = draw(
                bars_svg(
                    &format!(
                        "Tire {}: Sobol indices of {} (whiskers: 95 %, {label})",
                        s.tire,
                        kind.name()
                    ),
                    &names,
                    "index",
                    &groups,
                ),
                &p,
            )?;
            write_atomic(&p, svg.as_bytes())?;
            pictures.push(name);
        }
        for (j, (xs, ys)) in r.curves.iter().enumerate() {
            let panels: Vec<Panel> = s
                .outputs
                .iter()
                .enumerate()
                .map(|(k, o)| {
                    let pts = xs.iter().zip(ys).map(|(x, y)| (*x, y[k])).collect();
                    (o.name(), vec![(s.tire.clone(), pts)])
                })
                .collect();
            let inp = &s.inputs[j];
            let param = inp.param;
            let name = format!("curve_{}_{}.svg", s.tire, param.name());
            let p = dir.join(&name);
            let x_label = if inp.relative {
                format!("{} (× each test's own value)", param.name())
            } else {
                format!("{} ({})", param.name(), param.unit())
            };
            let svg = draw(
                curves_svg(
                    &format!(
                        "Tire {}: outputs against {} (others at base)",
                        s.tire,
                        param.name()
                    ),
                    &x_label,
                    &panels,
                ),
                &p,
            )?;
            write_atomic(&p, svg.as_bytes())?;
            pictures.push(name);
        }
    }
    pictures.extend(overlays(dir, studies, results)?);
    Ok(pictures)
}

/// Per input that every tire's study varies, its curves of all tires on one axis in
/// the input's own unit (E in MPa, c_p in J/(kg·K)): which compound sits where, and
/// which one moves most, read off one picture. A relative input's curve is at each
/// tire's own value × the factor (the first test's, as curves.csv's `value`).
fn overlays(
    dir: &Path,
    studies: &[Study],
    results: &[StudyResult],
) -> Result<Vec<String>, IoError> {
    let mut out = Vec::new();
    let Some(first) = studies.first() else {
        return Ok(out);
    };
    if studies.len() < 2 {
        return Ok(out);
    }
    for inp in &first.inputs {
        let param = inp.param;
        let found: Vec<(&Study, usize, &StudyResult)> = studies
            .iter()
            .zip(results)
            .filter_map(|(s, r)| {
                let jj = s.inputs.iter().position(|i| i.param == param)?;
                Some((s, jj, r))
            })
            .collect();
        if found.len() != studies.len() {
            continue;
        }
        let (scale, _) = super::plot::display_unit(param);
        let panels: Vec<Panel> = first
            .outputs
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let lines = found
                    .iter()
                    .map(|(s, jj, r)| {
                        let (xs, ys) = &r.curves[*jj];
                        let pts = xs
                            .iter()
                            .zip(ys)
                            .map(|(x, y)| (absolute(s, *jj, *x) * scale, y[k]))
                            .collect();
                        (format!("tire {}", s.tire), pts)
                    })
                    .collect();
                (o.name(), lines)
            })
            .collect();
        let name = format!("curves_{}.svg", param.name());
        let p = dir.join(&name);
        let svg = curves_svg(
            &format!(
                "Every tire: outputs against {} (others at each tire's base)",
                param.name()
            ),
            &super::plot::display_label(param),
            &panels,
        )
        .map_err(|e| IoError::in_file(&p, format!("cannot draw: {e}")))?;
        write_atomic(&p, svg.as_bytes())?;
        out.push(name);
    }
    Ok(out)
}

/// The outputs the bottom line shows, in its column order.
const BOTTOM_OUTPUTS: [crate::sensitivity::settings::Output; 3] = [
    crate::sensitivity::settings::Output::MuTotal,
    crate::sensitivity::settings::Output::MuVisc,
    crate::sensitivity::settings::Output::WetFraction,
];

/// One change as the bottom line writes it: "−2.7 % (tests −3.1 … −2.4)", and
/// where +10 % is not twice +5 % (a step inside the step), those too.
fn change_cell(c: &crate::sensitivity::PercentChange) -> String {
    let mut t = format!("{:+.1} %", c.plus).replace('-', "−");
    if let Some((lo, hi)) = c.tests {
        let (lo, hi) = (format!("{lo:+.1}"), format!("{hi:+.1}"));
        if lo != hi {
            t.push_str(&format!(" (tests {lo} … {hi})").replace('-', "−"));
        }
    }
    if !c.smooth() {
        t.push_str(
            &format!(
                "; not smooth: 2 × (+5 %) gives {:+.1} %, −10 % {:+.1} %",
                c.twice_half, c.minus
            )
            .replace('-', "−"),
        );
    }
    t
}

/// The bottom line, in Markdown: per compound, the change in percent of μ_total,
/// μ_visc and the wet fraction for +10 % of each input with a relative range (each
/// test's own value × 1.1, the others at base; the spread over the study's tests in
/// brackets), then a sentence per input naming the compound whose μ_total moves
/// most. The terminal prints the same lines.
pub fn bottom_line(studies: &[Study], results: &[StudyResult]) -> Vec<String> {
    use crate::sensitivity::PercentChange;
    let Some(first) = studies.first() else {
        return Vec::new();
    };
    let cols: Vec<(usize, crate::sensitivity::settings::Output)> = BOTTOM_OUTPUTS
        .iter()
        .filter_map(|o| first.outputs.iter().position(|x| x == o).map(|k| (k, *o)))
        .collect();
    let inputs: Vec<(usize, &str)> = first
        .inputs
        .iter()
        .enumerate()
        .filter(|(_, i)| i.relative)
        .map(|(j, i)| (j, i.param.name()))
        .collect();
    if cols.is_empty() || inputs.is_empty() {
        return Vec::new();
    }
    let mut out = vec![
        format!(
            "| tire | +{:.0} % of | {} |",
            100.0 * crate::sensitivity::BOTTOM_LINE_STEP,
            cols.iter()
                .map(|(_, o)| o.name())
                .collect::<Vec<_>>()
                .join(" | ")
        ),
        format!("|---|---|{}", "---|".repeat(cols.len())),
    ];
    let cell = |r: &StudyResult, o: usize, j: usize| -> Option<PercentChange> {
        r.plus10.get(o).and_then(|v| v.get(j)).copied().flatten()
    };
    for (s, r) in studies.iter().zip(results) {
        for &(j, name) in &inputs {
            let cells: Vec<String> = cols
                .iter()
                .map(|&(o, _)| cell(r, o, j).map_or("—".to_string(), |c| change_cell(&c)))
                .collect();
            out.push(format!("| {} | {name} | {} |", s.tire, cells.join(" | ")));
        }
    }
    out.push(String::new());
    if let Some(&(o, ref_out)) = cols.first() {
        for &(j, name) in &inputs {
            let mut by: Vec<(&str, f64)> = studies
                .iter()
                .zip(results)
                .filter_map(|(s, r)| cell(r, o, j).map(|c| (s.tire.as_str(), c.plus)))
                .collect();
            if by.is_empty() {
                continue;
            }
            by.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            let pc = |v: f64| format!("{v:+.1} %").replace('-', "−");
            let line = if by.len() == 1 {
                format!(
                    "+10 % {name} moves {} of {} by {}.",
                    ref_out.name(),
                    by[0].0,
                    pc(by[0].1)
                )
            } else {
                let last = by[by.len() - 1];
                format!(
                    "+10 % {name} moves {} most in {} ({}) and least in {} ({}): {} is the compound most sensitive to {name}.",
                    ref_out.name(),
                    by[0].0,
                    pc(by[0].1),
                    last.0,
                    pc(last.1),
                    by[0].0
                )
            };
            out.push(line);
            out.push(String::new());
        }
    }
    out
}

/// summary.md's heading, design and method paragraphs, and the paper's conclusions.
fn summary_head(
    md: &mut String,
    spec: &SensitivitySettings,
    studies: &[Study],
    results: &[StudyResult],
    held: &HeldFrom,
) {
    let _ = writeln!(md, "# Sensitivity analysis\n");
    if let Some((file, warnings)) = held.as_ref().filter(|(_, w)| !w.is_empty()) {
        let _ = writeln!(
            md,
            "**The inputs held from `{file}` come from a fit that does not describe its data**; the study's base point inherits it:\n"
        );
        for w in warnings {
            let _ = writeln!(md, "- {w}");
        }
        let _ = writeln!(md);
    }
    // the bottom line after the verdict on the inputs it is computed at
    let bottom = bottom_line(studies, results);
    if !bottom.is_empty() {
        let _ = writeln!(
            md,
            "## The bottom line\n\nThe change of each output, in percent, for +10 % of each input: every chosen test's own value × 1.1, the other inputs at base — a finite change, not a derivative, so no step size enters it; in brackets the spread of the tests' own changes; where the output is not smooth over the step (+10 % is not twice +5 %: cells turning wet inside it), twice +5 % and −10 % are given too.\n"
        );
        for l in &bottom {
            let _ = writeln!(md, "{l}");
        }
    }
    let design = match spec.interval {
        SobolInterval::Replicates => format!(
            "R = {} independent Owen-scrambled Sobol' designs (randomised quasi-Monte Carlo), each a Saltelli design of N = {} base samples, seed {}. Indices are the means over the replicates; 95 % intervals mean ± t(R−1, 0.975) · sd/√R across the replicate estimates (t = {:.3})",
            spec.replicates,
            spec.samples,
            spec.seed,
            crate::sensitivity::sobol::t_quantile_975(spec.replicates.saturating_sub(1).max(1))
        ),
        SobolInterval::Bootstrap => format!(
            "One Saltelli design on an Owen-scrambled Sobol sequence, N = {} base samples, seed {}. 95 % intervals: percentile bootstrap over the design's rows ({} resamples), which treats the points as independent and so overstates the quasi-Monte-Carlo error",
            spec.samples, spec.seed, spec.bootstrap
        ),
    };
    let _ = writeln!(
        md,
        "{design}. Morris with {} trajectories on {} levels (μ* the mean |elementary effect|, μ the signed mean, σ their sd, per unit of the input's normalised range). Elasticities ∂ln y/∂ln θ at the base by central differences with two steps, h₁ = {} and h₂ = {}, each test's own value scaled by 1 ± h; *not smooth* where they differ by more than {} + {}·max(|e₁|, |e₂|) (a wet/dry step or kink within ±h₂). Beside them, the end-to-end change Δy = y(top) − y(bottom) over the range with the others at base, and the range elasticity (Δy/y₀)/(Δθ/θ₀). A relative range (`rel`) scales each test's own value. Outputs are means over the chosen tests (μ_visc over the tests with wet contact, 0 where none has any).\n",
        spec.morris_trajectories,
        spec.morris_levels,
        crate::sensitivity::STEP_SMALL,
        crate::sensitivity::STEP_LARGE,
        crate::sensitivity::SMOOTH_ABS,
        crate::sensitivity::SMOOTH_REL,
    );
    if let Some(q) = studies.first().and_then(|s| s.first_test()) {
        let _ = writeln!(md, "{}\n", q.inputs.variant.sentence(q.inputs.beta));
    }
    conclusions_md(md, studies, results);
}

/// Each tire's tables and pictures in summary.md.
fn summary_tires(
    md: &mut String,
    spec: &SensitivitySettings,
    studies: &[Study],
    results: &[StudyResult],
    pictures: &[String],
) {
    let ci_head = match spec.interval {
        SobolInterval::Replicates => "95 % t",
        SobolInterval::Bootstrap => "95 % bootstrap",
    };
    let num = |v: Option<f64>| v.map_or("—".to_string(), |e| format!("{e:+.3}"));
    for (s, r) in studies.iter().zip(results) {
        let _ = writeln!(md, "## Tire {} ({} model runs)\n", s.tire, r.runs);
        let _ = writeln!(md, "Tests: {}.\n", s.test_ids.join(", "));
        let _ = writeln!(md, "| output | input | range | S1 [{ci_head}] | ST [{ci_head}] | μ* | μ | σ |\n|---|---|---|---|---|---|---|---|");
        for (oi, kind) in s.outputs.iter().enumerate() {
            for (j, inp) in s.inputs.iter().enumerate() {
                let so = &r.sobol[oi];
                let (ms, sd, mu) = r.morris[oi][j];
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {:.4} [{:.4}, {:.4}] | {:.4} [{:.4}, {:.4}] | {:.3e} | {:+.3e} | {:.3e} |",
                    kind.name(),
                    inp.param.name(),
                    range_text(s, j),
                    so.first[j],
                    so.first_ci[j].0,
                    so.first_ci[j].1,
                    so.total[j],
                    so.total_ci[j].0,
                    so.total_ci[j].1,
                    ms,
                    mu,
                    sd,
                );
            }
        }
        let _ = writeln!(md);
        let _ = writeln!(md, "| output | input | y₀ | elasticity (h₁) | elasticity (h₂) | Δy over range | range elasticity | note |\n|---|---|---|---|---|---|---|---|");
        for (oi, kind) in s.outputs.iter().enumerate() {
            for (j, inp) in s.inputs.iter().enumerate() {
                let l = &r.local[oi][j];
                let mut notes = Vec::new();
                if l.smooth == Some(false) {
                    notes.push("**not smooth**");
                }
                let tol = crate::sensitivity::SMOOTH_ABS;
                if let (Some(e), Some(e2), Some(re)) =
                    (l.elasticity, l.elasticity_large, l.range_elasticity)
                {
                    if e * re < 0.0 && e.abs().max(re.abs()) > tol {
                        notes.push("local and range effects of opposite sign");
                    } else if e.abs().max(e2.abs()) <= 0.1 * tol && re.abs() > tol {
                        notes.push("flat at the base, a change over the range");
                    }
                }
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.4e} | {} | {} | {:+.3e} | {} | {} |",
                    kind.name(),
                    inp.param.name(),
                    r.base_outputs[oi],
                    num(l.elasticity),
                    num(l.elasticity_large),
                    l.range_change,
                    num(l.range_elasticity),
                    notes.join("; ")
                );
            }
        }
        let _ = writeln!(md);
        for p in pictures
            .iter()
            .filter(|p| p.contains(&format!("_{}_", s.tire)))
        {
            let _ = writeln!(md, "![{p}]({p})");
        }
        let _ = writeln!(md);
    }
}

/// The study's name for a page title: its tires.
fn spec_title(studies: &[Study]) -> String {
    let tires: Vec<&str> = studies.iter().map(|s| s.tire.as_str()).collect();
    format!("tire {}", tires.join(", "))
}

/// The params file the study's held inputs come from (as the experiment names it)
/// and the warnings of the fit that wrote it ([`crate::io::params::fit_warnings`]).
pub type HeldFrom = Option<(String, Vec<String>)>;

/// Writes the folder; returns the paths written.
pub fn write_sensitivity(
    dir: &Path,
    spec: &SensitivitySettings,
    studies: &[Study],
    results: &[StudyResult],
    held: &HeldFrom,
) -> Result<Vec<PathBuf>, IoError> {
    let label = interval_label(spec);
    let mut out = index_tables(dir, &label, studies, results)?;
    out.extend(curves_table(dir, studies, results)?);
    let pictures = pictures(dir, &label, studies, results)?;
    let mut md = String::new();
    summary_head(&mut md, spec, studies, results, held);
    let overlaid: Vec<&String> = pictures
        .iter()
        .filter(|p| p.starts_with("curves_"))
        .collect();
    if !overlaid.is_empty() {
        let _ = writeln!(
            md,
            "## Every tire on one axis

Each input's one-at-a-time curves of all tires, in the input's own unit (E in MPa, c_p in J/(kg·K)): where each compound sits and how steeply it moves.
"
        );
        for p in overlaid {
            let _ = writeln!(md, "![{p}]({p})");
        }
        let _ = writeln!(md);
    }
    summary_tires(&mut md, spec, studies, results, &pictures);
    let p = dir.join("summary.md");
    write_atomic(&p, md.as_bytes())?;
    out.push(p);
    // The same as a page (pictures inline), through the one page writer.
    let p = dir.join("summary.html");
    let html = super::page::markdown_page(
        &format!("Sensitivity study: {}", spec_title(studies)),
        &md,
        "<p>The same as tables: <a href=\"summary.md\">summary.md</a>, <a href=\"sobol.csv\">sobol.csv</a>, <a href=\"morris.csv\">morris.csv</a>, <a href=\"elasticities.csv\">elasticities.csv</a>, <a href=\"curves.csv\">curves.csv</a>.</p>\n",
    );
    write_atomic(&p, html.as_bytes())?;
    out.push(p);
    out.extend(pictures.iter().map(|n| dir.join(n)));
    Ok(out)
}
