//! Pictures of cell fields (the paper's Figs. 8–17): SVG heat maps with a colour
//! scale and units, cropped to the contact patch with one cell of margin; the
//! leading edge is at the top, rolling runs downward; contact cells where a field
//! is undefined (the film on a dry cell) are grey.

use crate::model::inputs::Param;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

/// A field on the map grid (row-major, None off the patch).
#[derive(Debug, Clone, Copy)]
pub struct Grid<'a, T> {
    pub rows: usize,
    pub cols: usize,
    /// Δx along rolling (rows), m
    pub dx: f64,
    /// Δy across (columns), m
    pub dy: f64,
    pub values: &'a [Option<T>],
    /// The contact patch (true where in contact): sets the crop, and contact cells
    /// without a value are drawn grey (e.g. dry cells on a film map).
    pub contact: &'a [bool],
}

/// The row and column ranges holding any value, widened by one cell.
fn extent<T>(g: &Grid<T>) -> (usize, usize, usize, usize) {
    let mut r = (usize::MAX, 0);
    let mut c = (usize::MAX, 0);
    for i in 0..g.rows {
        for j in 0..g.cols {
            if g.contact[i * g.cols + j] {
                r = (r.0.min(i), r.1.max(i));
                c = (c.0.min(j), c.1.max(j));
            }
        }
    }
    if r.0 == usize::MAX {
        return (0, g.rows, 0, g.cols);
    }
    (
        r.0.saturating_sub(1),
        (r.1 + 2).min(g.rows),
        c.0.saturating_sub(1),
        (c.1 + 2).min(g.cols),
    )
}

type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

fn draw_cells<T: Copy, DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    g: &Grid<T>,
    colour: impl Fn(T) -> RGBColor,
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    let (r0, r1, c0, c1) = extent(g);
    let mm = |n: usize, h: f64| crate::units::to_mm(n as f64 * h);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(mm(c0, g.dy)..mm(c1, g.dy), mm(r1, g.dx)..mm(r0, g.dx))?;
    let xf = tick_formatter(mm(c0, g.dy), mm(c1, g.dy), LABELS);
    let yf = tick_formatter(mm(r0, g.dx), mm(r1, g.dx), LABELS);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("across the patch, y (mm)")
        .y_desc("along rolling, x (mm): leading edge at the top")
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .draw()?;
    let mut rects = Vec::new();
    for i in r0..r1 {
        for j in c0..c1 {
            let fill = match g.values[i * g.cols + j] {
                Some(v) => colour(v),
                None if g.contact[i * g.cols + j] => RGBColor(215, 215, 215),
                None => continue,
            };
            rects.push(Rectangle::new(
                [
                    (mm(j, g.dy), mm(i, g.dx)),
                    (mm(j + 1, g.dy), mm(i + 1, g.dx)),
                ],
                fill.filled(),
            ));
        }
    }
    chart.draw_series(rects)?;
    Ok(())
}

/// Labelled ticks per axis (plotters' default, used by every chart here).
pub(crate) const LABELS: usize = 11;

/// Slip as every picture shows it: percent (SI, a ratio, stays in the files).
pub const SLIP_SCALE: f64 = 100.0;
/// The slip axis title of every picture.
pub const SLIP_LABEL: &str = "slip s (%)";

/// The unit a picture or a table shows an input in, as (factor from SI, unit): the
/// penetration depth d in mm and the roughness length l in µm; every other input in
/// SI. The files (fit.json, params.toml, …) stay in SI.
pub fn display_unit(p: Param) -> (f64, &'static str) {
    match p {
        Param::D => (crate::units::MM_PER_M, "mm"),
        Param::L => (crate::units::UM_PER_M, "µm"),
        // a tread's E is a few MPa: 3.4 MPa reads, 3378300 Pa does not
        Param::YoungsModulus => (1e-6, "MPa"),
        other => (1.0, other.unit()),
    }
}

/// An axis title for an input in its display unit: "d (mm)", "f" when
/// dimensionless.
pub fn display_label(p: Param) -> String {
    match display_unit(p).1 {
        "-" => p.name().to_string(),
        unit => format!("{} ({unit})", p.name()),
    }
}

/// The labelled ticks plotters puts on `lo..hi` when asked for at most `n`.
pub(crate) fn linear_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if n == 0 || !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let coord: RangedCoordf64 = (lo.min(hi)..lo.max(hi)).into();
    coord.key_points(n)
}

/// `s` without the sign of a negative zero ("-0.00" → "0.00", "-0.0e0" → "0.0e0").
fn no_negative_zero(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest)
            if rest
                .split('e')
                .next()
                .is_some_and(|m| m.chars().all(|c| c == '0' || c == '.')) =>
        {
            rest.to_string()
        }
        _ => s,
    }
}

/// The one tick label of every axis: as many decimals as the `step` between ticks
/// needs (0.1 → one, 0.02 → two, 5 → none), scientific notation where the axis
/// reaches `magnitude` ≥ 1e6 or the step is below 1e-5; never a negative zero.
pub fn tick_label(v: f64, step: f64, magnitude: f64) -> String {
    let step = if step.is_finite() && step > 0.0 {
        step
    } else {
        v.abs().max(1.0)
    };
    // A tick at zero may come as rounding residue (-1e-20 on a 1e-7 step): zero.
    let v = if v.abs() < 1e-6 * step { 0.0 } else { v };
    // The decimal place of the step's leading digit (a little above so that
    // 0.0999999 counts as 0.1).
    let e_step = (step.log10() + 1e-6).floor() as i32;
    let s = if magnitude >= 1e6 || e_step < -5 {
        let e_mag = if magnitude > 0.0 && magnitude.is_finite() {
            magnitude.log10().floor() as i32
        } else {
            e_step
        };
        let decimals = (e_mag - e_step).clamp(0, 12) as usize;
        format!("{v:.decimals$e}")
    } else {
        let decimals = (-e_step).clamp(0, 12) as usize;
        format!("{v:.decimals$}")
    };
    no_negative_zero(s)
}

/// The label formatter of an axis over `lo..hi` with at most `n` labelled ticks (as
/// plotters places them): [`tick_label`] at their step.
pub fn tick_formatter(lo: f64, hi: f64, n: usize) -> impl Fn(&f64) -> String + Clone {
    let ticks = linear_ticks(lo, hi, n);
    let step = match ticks.as_slice() {
        [a, b, ..] => (b - a).abs(),
        _ => (hi - lo).abs(),
    };
    let magnitude = lo.abs().max(hi.abs());
    move |v: &f64| tick_label(*v, step, magnitude)
}

/// How an axis of [`xy_svg_with`] places and labels its ticks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Ticks {
    /// Round values, labelled by [`tick_label`]
    #[default]
    Linear,
    /// Whole numbers only (counts)
    Integer,
    /// The axis holds log₁₀ of a fraction: ticks at 1, 2, 5 × 10ᵏ %, labelled in %
    Log10Percent,
}

/// A percentage as a tick shows it: "0.5 %", "1 %", "20 %".
fn percent_label(p: f64) -> String {
    let decimals = (-(p.log10() + 1e-6).floor()).clamp(0.0, 12.0) as usize;
    format!("{} %", no_negative_zero(format!("{p:.decimals$}")))
}

/// The labelled and the light tick positions of an axis over `lo..hi`, and the label
/// of a labelled one.
type AxisTicks = (Vec<f64>, Vec<f64>, Box<dyn Fn(&f64) -> String>);

fn axis_ticks(kind: Ticks, lo: f64, hi: f64) -> AxisTicks {
    match kind {
        Ticks::Linear => (
            linear_ticks(lo, hi, LABELS),
            linear_ticks(lo, hi, LABELS * 10),
            Box::new(tick_formatter(lo, hi, LABELS)),
        ),
        Ticks::Integer => {
            let ticks = linear_ticks(lo, hi, LABELS);
            let step = match ticks.as_slice() {
                [a, b, ..] => (b - a).abs().max(1.0).round(),
                _ => 1.0,
            };
            let first = (lo / step).ceil() as i64;
            let last = (hi / step).floor() as i64;
            let bold = (first..=last).map(|k| k as f64 * step).collect();
            (
                bold,
                Vec::new(),
                Box::new(|v: &f64| no_negative_zero(format!("{v:.0}"))),
            )
        }
        Ticks::Log10Percent => {
            // In percent: log₁₀(p) = v + 2.
            let (a, b) = (lo + 2.0, hi + 2.0);
            let decade = |mants: &[f64]| -> Vec<f64> {
                let mut out = Vec::new();
                for k in (a.floor() as i32 - 1)..=(b.ceil() as i32 + 1) {
                    for m in mants {
                        let v = m.log10() + k as f64;
                        if v >= a - 1e-9 && v <= b + 1e-9 {
                            out.push(v - 2.0);
                        }
                    }
                }
                out
            };
            let mut bold = decade(&[1.0, 2.0, 5.0]);
            if bold.len() > LABELS {
                bold = decade(&[1.0]);
            }
            let light = decade(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
            (
                bold,
                light,
                Box::new(|v: &f64| percent_label(10f64.powf(*v + 2.0))),
            )
        }
    }
}

/// A heat map of a numeric field with a colour bar labelled `unit`. Cells whose
/// value is not finite are drawn grey and counted in the title, and the colour
/// scale spans the finite values (scaled first where their span would overflow),
/// so that no number reaches the drawing code it cannot place.
pub fn heatmap_svg(title: &str, unit: &str, g: &Grid<f64>) -> DrawResult<String> {
    let finite = g.values.iter().flatten().filter(|v| v.is_finite());
    let (mut lo, mut hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
        (a.min(v), b.max(v))
    });
    let n_bad = g.values.iter().flatten().filter(|v| !v.is_finite()).count();
    let title = if n_bad > 0 {
        format!("{title} ({n_bad} cells not finite, grey)")
    } else {
        title.to_string()
    };
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1e-300) {
        let pad = if hi == 0.0 { 1.0 } else { 0.01 * hi.abs() };
        (lo, hi) = (lo - pad, hi + pad);
    }
    // A span beyond f64's range: the scale is drawn in units of `unit_scale`.
    let unit_scale = if (hi - lo).is_finite() { 1.0 } else { 1e-10 };
    let (lo, hi) = (lo * unit_scale, hi * unit_scale);
    let unit = if unit_scale == 1.0 {
        unit.to_string()
    } else {
        format!("{unit} × 1e10")
    };
    let colour = |v: f64| {
        let t = (v * unit_scale - lo) / (hi - lo);
        if t.is_finite() {
            ViridisRGB::get_color_normalized(t.clamp(0.0, 1.0), 0.0, 1.0)
        } else {
            RGBColor(215, 215, 215)
        }
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 620)).into_drawing_area();
        root.fill(&WHITE)?;
        let (main, bar) = root.split_horizontally(640);
        draw_cells(&main, &title, g, colour)?;
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(42)
            .margin_bottom(52)
            .margin_right(4)
            .y_label_area_size(84)
            .build_cartesian_2d(0.0..1.0, lo..hi)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(&unit)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 15))
            .y_label_formatter(&tick_formatter(lo, hi, LABELS))
            .draw()?;
        let steps = 128;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                ViridisRGB::get_color_normalized(a, lo, hi).filled(),
            )
        }))?;
        root.present()?;
    }
    Ok(svg)
}

/// Wet (blue) and dry (sand) cells, with a legend and the counts.
pub fn wet_dry_svg(title: &str, g: &Grid<bool>) -> DrawResult<String> {
    let wet = RGBColor(33, 102, 172);
    let dry = RGBColor(224, 196, 140);
    let n_wet = g.values.iter().flatten().filter(|w| **w).count();
    let n_dry = g.values.iter().flatten().filter(|w| !**w).count();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 620)).into_drawing_area();
        root.fill(&WHITE)?;
        let (main, legend) = root.split_horizontally(640);
        draw_cells(&main, title, g, |w| if w { wet } else { dry })?;
        let style = ("sans-serif", 15).into_font();
        for (k, (colour, label)) in [
            (wet, format!("wet: {n_wet}")),
            (dry, format!("dry: {n_dry}")),
        ]
        .into_iter()
        .enumerate()
        {
            let y = 80 + 30 * k as i32;
            legend.draw(&Rectangle::new([(8, y), (26, y + 18)], colour.filled()))?;
            legend.draw(&Text::new(label, (32, y + 2), style.clone()))?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// One series of an x–y chart.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Draw markers (measurements) or a line (predictions)
    pub markers: bool,
    /// A line drawn dashed (a reference: the truth of a synthetic campaign)
    pub dashed: bool,
    /// Colour index into a fixed palette (the same index, the same colour)
    pub colour: usize,
}

pub(crate) const PALETTE: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(227, 119, 194),
    RGBColor(0, 0, 0),
    RGBColor(100, 180, 255),
];

/// The layout of an x–y chart: tick kinds and the chart's size (the legend adds to
/// its width).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XyStyle {
    pub x: Ticks,
    pub y: Ticks,
    /// Width and height of the chart without its legend, px
    pub size: (u32, u32),
}

impl Default for XyStyle {
    fn default() -> Self {
        XyStyle {
            x: Ticks::Linear,
            y: Ticks::Linear,
            size: (760, 540),
        }
    }
}

/// An x–y chart of several series, with a legend to its right; `hline` draws a
/// dashed level.
pub fn xy_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    hline: Option<f64>,
) -> DrawResult<String> {
    xy_svg_with(title, x_label, y_label, series, hline, &XyStyle::default())
}

/// An f64 axis whose ticks are given (plotters' `WithKeyPoints` over an f64 range
/// has no label formatter): `bold` labelled, `light` the light grid lines.
pub(crate) struct TickedAxis {
    inner: RangedCoordf64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl TickedAxis {
    pub(crate) fn new(lo: f64, hi: f64, bold: Vec<f64>, light: Vec<f64>) -> TickedAxis {
        TickedAxis {
            inner: (lo..hi).into(),
            bold,
            light,
        }
    }
}

impl Ranged for TickedAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.max_num_points() == 0 {
            // `x_labels(0)` / `y_labels(0)`: no ticks on this axis
            Vec::new()
        } else if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

/// The smallest and largest finite x and y of `series` (and `hline`), padded by 5 %.
fn xy_ranges(series: &[Series], hline: Option<f64>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .fold(
            (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ),
            |(a, b, c, d), (x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
        );
    if let Some(h) = hline {
        y0 = y0.min(h);
        y1 = y1.max(h);
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            0.05 * a.abs().max(1e-12)
        };
        (a - d, b + d)
    };
    (pad(x0, x1), pad(y0, y1))
}

/// [`xy_svg`] with its axes' ticks and its size set by `style`.
pub fn xy_svg_with(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    hline: Option<f64>,
    style: &XyStyle,
) -> DrawResult<String> {
    xy_band_svg(title, x_label, y_label, &[], series, hline, style)
}

/// A shaded band between two curves over the same x (a confidence band).
#[derive(Debug, Clone)]
pub struct Band {
    pub name: String,
    /// (x, lower, upper), x increasing
    pub points: Vec<(f64, f64, f64)>,
    /// Colour index into the palette of [`Series`]
    pub colour: usize,
}

/// [`xy_svg_with`] with shaded `bands` under the series (each a translucent area
/// of its colour, with a legend entry).
pub fn xy_band_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    bands: &[Band],
    series: &[Series],
    hline: Option<f64>,
    style: &XyStyle,
) -> DrawResult<String> {
    // The ranges hold the bands' edges too.
    let edges: Vec<Series> = bands
        .iter()
        .map(|b| Series {
            name: String::new(),
            points: b
                .points
                .iter()
                .flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)])
                .collect(),
            markers: false,
            dashed: false,
            colour: b.colour,
        })
        .collect();
    let ranged: Vec<Series> = series.iter().chain(&edges).cloned().collect();
    let ((x0, x1), (y0, y1)) = xy_ranges(&ranged, hline);
    // Wide enough for the longest entry (12 px sans-serif: under 6 px a character,
    // after the 28 px mark), from 300 to 560 px.
    let longest = series
        .iter()
        .map(|s| s.name.chars().count())
        .chain(bands.iter().map(|b| b.name.chars().count()))
        .max()
        .unwrap_or(0);
    let legend_w = if series.len() + bands.len() > 1 {
        (40 + 6 * longest as u32).clamp(300, 560)
    } else {
        0
    };
    let (w, h) = style.size;
    let small = w < 700;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w + legend_w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let (main, legend) = root.split_horizontally(w);
        let (xb, xl, xf) = axis_ticks(style.x, x0, x1);
        let (yb, yl, yf) = axis_ticks(style.y, y0, y1);
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", if small { 15 } else { 18 }))
            .margin(14)
            // room for the last x tick's label, centred on the axis' end
            .margin_right(40)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(
                TickedAxis::new(x0, x1, xb, xl),
                TickedAxis::new(y0, y1, yb, yl),
            )?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .draw()?;
        if let Some(h) = hline {
            chart.draw_series(DashedLineSeries::new(
                vec![(x0, h), (x1, h)],
                6,
                4,
                BLACK.stroke_width(1),
            ))?;
        }
        // A non-finite point is a gap: the band and the line stop there and start
        // again after it (a curve that jumps, as the direct observation's F_x/F_z at
        // s = 0, is not drawn through the jump).
        for b in bands {
            let c = PALETTE[b.colour % PALETTE.len()];
            for pts in b
                .points
                .split(|p| !(p.0.is_finite() && p.1.is_finite() && p.2.is_finite()))
            {
                let outline: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|&(x, _, hi)| (x, hi))
                    .chain(pts.iter().rev().map(|&(x, lo, _)| (x, lo)))
                    .collect();
                if outline.len() >= 3 {
                    chart
                        .draw_series(std::iter::once(Polygon::new(outline, c.mix(0.3).filled())))?;
                    // the edges drawn too: a band a few pixels wide stays visible
                    // beside its curve's 2-pixel line
                    for edge in [
                        pts.iter().map(|&(x, lo, _)| (x, lo)).collect::<Vec<_>>(),
                        pts.iter().map(|&(x, _, hi)| (x, hi)).collect(),
                    ] {
                        chart.draw_series(LineSeries::new(edge, c.mix(0.7).stroke_width(1)))?;
                    }
                }
            }
        }
        for s in series {
            let c = PALETTE[s.colour % PALETTE.len()];
            for pts in s.points.split(|p| !(p.0.is_finite() && p.1.is_finite())) {
                if s.markers {
                    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
                } else if s.dashed {
                    chart.draw_series(DashedLineSeries::new(
                        pts.to_vec(),
                        8,
                        5,
                        c.stroke_width(2),
                    ))?;
                } else {
                    chart.draw_series(LineSeries::new(pts.to_vec(), c.stroke_width(2)))?;
                }
            }
        }
        if legend_w > 0 {
            let entries: Vec<LegendEntry> = series
                .iter()
                .map(|s| LegendEntry {
                    mark: if s.markers {
                        Mark::Dot
                    } else if s.dashed {
                        Mark::Dashed
                    } else {
                        Mark::Line
                    },
                    colour: PALETTE[s.colour % PALETTE.len()],
                    text: s.name.clone(),
                })
                .chain(bands.iter().map(|b| LegendEntry {
                    mark: Mark::Square,
                    colour: PALETTE[b.colour % PALETTE.len()],
                    text: b.name.clone(),
                }))
                .collect();
            legend_column(&legend, &entries, (8, 50), 12)?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// How a legend entry is marked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mark {
    /// A filled dot (measurements)
    Dot,
    /// A solid line
    Line,
    /// A dashed line
    Dashed,
    /// A filled square (bars)
    Square,
}

/// One entry of a legend.
#[derive(Debug, Clone)]
pub(crate) struct LegendEntry {
    pub mark: Mark,
    pub colour: RGBColor,
    pub text: String,
}

/// Draws `mark` in a 20 px wide slot whose left end is at `(x, y)` (y the centre).
fn draw_mark<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    mark: Mark,
    colour: RGBColor,
    (x, y): (i32, i32),
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    match mark {
        Mark::Dot => area.draw(&Circle::new((x + 10, y), 4, colour.filled()))?,
        Mark::Line => area.draw(&PathElement::new(
            vec![(x, y), (x + 20, y)],
            colour.stroke_width(2),
        ))?,
        Mark::Dashed => {
            for k in 0..3 {
                area.draw(&PathElement::new(
                    vec![(x + 8 * k, y), (x + 8 * k + 5, y)],
                    colour.stroke_width(1),
                ))?;
            }
        }
        Mark::Square => area.draw(&Rectangle::new(
            [(x + 3, y - 6), (x + 17, y + 6)],
            colour.mix(0.75).filled(),
        ))?,
    }
    Ok(())
}

/// A legend as one column of entries from `origin` (top left), one per 20 px.
pub(crate) fn legend_column<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[LegendEntry],
    origin: (i32, i32),
    font_size: u32,
) -> DrawResult<()>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", font_size).into_font();
    for (k, e) in entries.iter().enumerate() {
        let y = origin.1 + 20 * k as i32;
        draw_mark(area, e.mark, e.colour, (origin.0, y + 6))?;
        area.draw(&Text::new(e.text.clone(), (origin.0 + 28, y), font.clone()))?;
    }
    Ok(())
}

/// A legend as rows of entries side by side, wrapped at the area's width; returns
/// the number of rows. Rows are 20 px apart from `origin` (top left).
pub(crate) fn legend_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[LegendEntry],
    origin: (i32, i32),
    font_size: u32,
) -> DrawResult<usize>
where
    DB::ErrorType: 'static,
{
    let font: TextStyle = ("sans-serif", font_size).into_font().into();
    let width = area.dim_in_pixel().0 as i32;
    let (mut x, mut row) = (origin.0, 0usize);
    for e in entries {
        let text_w = area
            .estimate_text_size(&e.text, &font)
            .map_or(7 * e.text.chars().count() as i32, |(w, _)| w as i32);
        let w = 28 + text_w + 22;
        if x > origin.0 && x + w > width {
            x = origin.0;
            row += 1;
        }
        let y = origin.1 + 20 * row as i32;
        draw_mark(area, e.mark, e.colour, (x, y + 8))?;
        area.draw(&Text::new(e.text.clone(), (x + 28, y), font.clone()))?;
        x += w;
    }
    Ok(row + 1)
}

/// One group of bars (e.g. S1 or ST) over the same categories, with intervals.
#[derive(Debug, Clone)]
pub struct BarGroup {
    pub name: String,
    pub values: Vec<f64>,
    /// (lo, hi) whiskers per category
    pub intervals: Vec<(f64, f64)>,
}

/// A grouped bar chart with interval whiskers, categories along x.
pub fn bars_svg(
    title: &str,
    categories: &[String],
    y_label: &str,
    groups: &[BarGroup],
) -> DrawResult<String> {
    let n = categories.len().max(1);
    let g = groups.len().max(1);
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let mut y0: f64 = 0.0;
    let mut y1: f64 = 0.0;
    for gr in groups {
        for (v, (lo, hi)) in gr.values.iter().zip(&gr.intervals) {
            y0 = y0.min(finite(*v)).min(finite(*lo));
            y1 = y1.max(finite(*v)).max(finite(*hi));
        }
    }
    if y1 <= y0 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let cats: Vec<String> = categories.to_vec();
        let xf = move |v: &f64| {
            let k = v.round();
            if (v - k).abs() < 1e-9 && k >= 0.0 && (k as usize) < cats.len() {
                cats[k as usize].clone()
            } else {
                String::new()
            }
        };
        // The title, then the legend in a strip of its own, then the bars.
        let below = root.titled(title, ("sans-serif", 17))?;
        let (strip, plot) = below.split_vertically(28);
        let entries: Vec<LegendEntry> = groups
            .iter()
            .enumerate()
            .map(|(gi, gr)| LegendEntry {
                mark: Mark::Square,
                colour: PALETTE[gi % PALETTE.len()],
                text: gr.name.clone(),
            })
            .collect();
        legend_rows(&strip, &entries, (80, 4), 13)?;
        let mut chart = ChartBuilder::on(&plot)
            .margin(14)
            .margin_top(4)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.6..(n as f64 - 0.4), (y0 - pad)..(y1 + pad))?;
        let yf = tick_formatter(y0 - pad, y1 + pad, LABELS);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n + 1)
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .y_desc(y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let width = 0.8 / g as f64;
        for (gi, gr) in groups.iter().enumerate() {
            let c = PALETTE[gi % PALETTE.len()];
            for (k, v) in gr.values.iter().enumerate() {
                let left = k as f64 - 0.4 + gi as f64 * width;
                let mid = left + width / 2.0;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(left + 0.02, 0.0), (left + width - 0.02, finite(*v))],
                    c.mix(0.75).filled(),
                )))?;
                let (lo, hi) = gr.intervals[k];
                if lo.is_finite() && hi.is_finite() {
                    let w = BLACK.stroke_width(1);
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(mid, lo), (mid, hi)],
                        w,
                    )))?;
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(mid - width / 5.0, lo), (mid + width / 5.0, lo)],
                        w,
                    )))?;
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![(mid - width / 5.0, hi), (mid + width / 5.0, hi)],
                        w,
                    )))?;
                }
            }
        }
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_have_no_negative_zero_and_the_step_s_decimals() {
        assert_eq!(tick_label(-1e-17, 0.1, 0.3), "0.0");
        assert_eq!(tick_label(-0.0, 0.02, 0.3), "0.00");
        assert_eq!(tick_label(-0.2, 0.1, 0.3), "-0.2");
        assert_eq!(tick_label(0.34, 0.02, 0.34), "0.34");
        assert_eq!(tick_label(300.0, 50.0, 900.0), "300");
        assert_eq!(tick_label(-1e-20, 2e-7, 1e-6), "0.0e0");
        assert_eq!(tick_label(2.5e7, 5e6, 3e7), "2.5e7");
        let f = tick_formatter(-0.33, 0.33, LABELS);
        let labels: Vec<String> = linear_ticks(-0.33, 0.33, LABELS).iter().map(&f).collect();
        assert!(
            labels.iter().all(|l| !l.starts_with("-0.0") || l.len() > 4),
            "{labels:?}"
        );
        assert!(labels.contains(&"0.0".to_string()), "{labels:?}");
    }

    #[test]
    fn percent_and_integer_ticks() {
        let (bold, _, f) = axis_ticks(Ticks::Log10Percent, -2.8, 0.7);
        let labels: Vec<String> = bold.iter().map(&f).collect();
        assert!(labels.contains(&"1 %".to_string()), "{labels:?}");
        assert!(labels.contains(&"10 %".to_string()), "{labels:?}");
        assert!(labels.contains(&"100 %".to_string()), "{labels:?}");
        let (bold, _, f) = axis_ticks(Ticks::Integer, -0.5, 10.5);
        let labels: Vec<String> = bold.iter().map(&f).collect();
        assert_eq!(labels.first().map(String::as_str), Some("0"));
        assert!(labels.iter().all(|l| !l.contains('.')), "{labels:?}");
        assert_eq!(display_unit(Param::D), (1e3, "mm"));
        assert_eq!(display_label(Param::L), "l (µm)");
        assert_eq!(display_label(Param::F), "f");
    }

    #[test]
    fn heat_maps_of_extreme_and_non_finite_values_draw() {
        // The panics came from values near f64::MAX and from NaN/∞ fields.
        let contact = [true; 4];
        for vals in [
            [1e305, 1.7e308, 2.0, 3.0],
            [-1.7e308, 1.7e308, 0.0, 1.0],
            [f64::NAN, f64::INFINITY, 1.0, 2.0],
            [f64::NAN; 4],
        ] {
            let values: Vec<Option<f64>> = vals.iter().copied().map(Some).collect();
            let g = Grid {
                rows: 2,
                cols: 2,
                dx: 0.01,
                dy: 0.01,
                values: &values,
                contact: &contact,
            };
            let svg = heatmap_svg("t", "kPa", &g).expect("draws");
            assert!(svg.contains("<svg"), "{vals:?}");
            let grey = vals.iter().filter(|v| !v.is_finite()).count();
            assert_eq!(svg.contains("cells not finite"), grey > 0, "{vals:?}");
        }
    }
}
