//! Pictures of cell fields (the paper's Figs. 8–17): SVG heat maps with a colour
//! scale and units, cropped to the contact patch with one cell of margin; the
//! leading edge is at the top, rolling runs downward; contact cells where a field
//! is undefined (the film on a dry cell) are grey.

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
    let mm = |n: usize, h: f64| n as f64 * h * 1e3;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(mm(c0, g.dy)..mm(c1, g.dy), mm(r1, g.dx)..mm(r0, g.dx))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("across the patch, y (mm)")
        .y_desc("along rolling, x (mm): leading edge at the top")
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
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

/// A tick label that resolves a hundredth of the axis range: fixed decimals for
/// ordinary magnitudes, scientific notation where those would need many digits.
fn axis_tick(v: f64, range: f64) -> String {
    let digits = tick_digits(range);
    if digits > 5 || v.abs() >= 1e6 {
        let sig = ((v.abs().max(range).log10() - range.log10()).ceil() as usize + 2).min(12);
        format!("{v:.sig$e}")
    } else {
        format!("{v:.digits$}")
    }
}

/// Decimals that resolve about a hundredth of the colour range.
fn tick_digits(range: f64) -> usize {
    (2.0 - range.log10().floor()).clamp(0.0, 12.0) as usize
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
            .y_label_formatter(&|v| axis_tick(*v, hi - lo))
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

/// An x–y chart of several series, with a legend to its right; `hline` draws a
/// dashed level.
pub fn xy_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    hline: Option<f64>,
) -> DrawResult<String> {
    let all: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = all.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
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
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let legend_w = if series.len() > 1 { 300 } else { 0 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760 + legend_w, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let (main, legend) = root.split_horizontally(760);
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 18))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let (xr, yr) = (x1 - x0, y1 - y0);
        let xf = move |v: &f64| axis_tick(*v, xr);
        let yf = move |v: &f64| axis_tick(*v, yr);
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
        for s in series {
            let c = PALETTE[s.colour % PALETTE.len()];
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect();
            if s.markers {
                chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
            } else {
                chart.draw_series(LineSeries::new(pts, c.stroke_width(2)))?;
            }
        }
        if legend_w > 0 {
            let font = ("sans-serif", 12).into_font();
            for (k, s) in series.iter().enumerate() {
                let c = PALETTE[s.colour % PALETTE.len()];
                let y = 50 + 20 * k as i32;
                if s.markers {
                    legend.draw(&Circle::new((18, y + 6), 4, c.filled()))?;
                } else {
                    legend.draw(&PathElement::new(
                        vec![(8, y + 6), (28, y + 6)],
                        c.stroke_width(2),
                    ))?;
                }
                legend.draw(&Text::new(s.name.clone(), (36, y), font.clone()))?;
            }
        }
        root.present()?;
    }
    Ok(svg)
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
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.6..(n as f64 - 0.4), (y0 - pad)..(y1 + pad))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n + 1)
            .x_label_formatter(&xf)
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
            let y = 30 + 18 * gi as i32;
            root.draw(&Rectangle::new(
                [(640, y), (656, y + 12)],
                c.mix(0.75).filled(),
            ))?;
            root.draw(&Text::new(
                gr.name.clone(),
                (662, y),
                ("sans-serif", 12).into_font(),
            ))?;
        }
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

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
