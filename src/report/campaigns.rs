//! One experiment on two campaigns, written out: campaigns.json (the record, read
//! back by the index), campaigns.md and campaigns.html (per tire the fits' quality
//! and, per free input, both estimates, the shift, its standard error, z and the
//! verdict), and shift_TIRE.svg (each input's z with the ±2 and ±3 bands).

use super::plot::{display_unit, xy_svg, Series};
use crate::compare::campaigns::{CampaignComparison, METHOD, Z_POSSIBLE, Z_SHIFTED};
use crate::compare::record::CampaignsRecord;
use crate::format::{short, sig};
use crate::io::{atomic::write_atomic, IoError};
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn value(v: f64, se: Option<f64>, scale: f64) -> String {
    match se {
        Some(s) => format!("{} ± {}", sig(v * scale), sig(s * scale)),
        None => sig(v * scale),
    }
}

fn md(c: &CampaignComparison, record: &CampaignsRecord, pictures: &[String]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# `{}` on two campaigns: `{}` and `{}`\n",
        c.experiment, c.names[0], c.names[1]
    );
    let _ = writeln!(
        md,
        "Experiment {}; first campaign {}, second {}.\n",
        c.file.display(),
        c.campaigns[0].display(),
        c.campaigns[1].display()
    );
    let _ = writeln!(md, "**Bottom line**:\n");
    for l in record.bottom_lines() {
        let _ = writeln!(md, "- {l}");
    }
    let _ = writeln!(md, "\n{METHOD}\n");
    for w in &c.warnings {
        let w = w.strip_prefix("warning: ").unwrap_or(w);
        let _ = writeln!(md, "> **Warning**: {w}\n");
    }
    for t in &c.tires {
        let _ = writeln!(md, "## Tire {}\n", t.tire);
        let _ = writeln!(
            md,
            "| campaign | status | force tests | reduced χ² |\n|---|---|---|---|"
        );
        for k in 0..2 {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} |",
                c.names[k],
                t.status[k],
                t.n_tests[k],
                t.reduced_chi2[k].map_or("—".into(), sig)
            );
        }
        let _ = writeln!(
            md,
            "\n| input | {} | {} | shift | s_Δ | z | verdict | truth |\n|---|---|---|---|---|---|---|---|",
            c.names[0], c.names[1]
        );
        for s in &t.inputs {
            let (scale, unit) = display_unit(s.param);
            let unit = if unit == "-" {
                String::new()
            } else {
                format!(" ({unit})")
            };
            let _ = writeln!(
                md,
                "| {}{unit} | {} | {} | {} | {} | {} | {} | {} |",
                s.param.name(),
                value(s.a.0, s.a.1, scale),
                value(s.b.0, s.b.1, scale),
                sig(s.shift * scale),
                s.stderr.map_or("—".into(), |v| sig(v * scale)),
                s.z.map_or("—".into(), short),
                match s.verdict.reason() {
                    Some(r) => format!("not compared: {r}"),
                    None => format!("**{}**", s.verdict.name()),
                },
                s.truth.map_or("—".into(), |v| sig(v * scale)),
            );
        }
        let pic = format!("shift_{}.svg", t.tire);
        if pictures.contains(&pic) {
            let _ = writeln!(
                md,
                "\n![Tire {}: z of each input's shift, the ±2 and ±3 bands]({pic})",
                t.tire
            );
        }
        let _ = writeln!(md);
    }
    md
}

/// Each compared input's z against its position, with the ±2 (dashed) and ±3 bands
/// drawn as flat lines, so that a shift reads at a glance; None without a z.
fn shift_svg(
    c: &CampaignComparison,
    t: &crate::compare::campaigns::TireShifts,
) -> Result<Option<String>, Box<dyn std::error::Error>> {
    let zs: Vec<(f64, f64)> = t
        .inputs
        .iter()
        .enumerate()
        .filter_map(|(i, s)| Some((i as f64 + 1.0, s.z?)))
        .collect();
    if zs.is_empty() {
        return Ok(None);
    }
    let n = t.inputs.len() as f64 + 1.0;
    // ±z as one series: a non-finite point is a gap between the two lines
    let band = |z: f64, name: &str, dashed: bool, colour: usize| Series {
        name: name.into(),
        points: vec![(0.0, z), (n, z), (f64::NAN, f64::NAN), (0.0, -z), (n, -z)],
        markers: false,
        dashed,
        colour,
    };
    let names: Vec<String> = t
        .inputs
        .iter()
        .enumerate()
        .map(|(i, s)| format!("{} {}", i + 1, s.param.name()))
        .collect();
    let series = vec![
        Series {
            name: format!("z ({})", names.join(", ")),
            points: zs,
            markers: true,
            dashed: false,
            colour: 0,
        },
        band(Z_POSSIBLE, "±2: possible shift", true, 1),
        band(Z_SHIFTED, "±3: shifted", false, 3),
    ];
    Ok(Some(xy_svg(
        &format!(
            "Tire {}: {} against {}, shift of each input in standard errors",
            t.tire, c.names[1], c.names[0]
        ),
        "input",
        "z",
        &series,
        Some(0.0),
    )?))
}

/// Writes the comparison into `dir`; the files written.
pub fn write_campaigns_report(c: &CampaignComparison, dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| IoError::in_file(dir, format!("cannot create: {e}")))?;
    let mut out = Vec::new();
    let mut pictures = Vec::new();
    for t in &c.tires {
        let name = format!("shift_{}.svg", t.tire);
        let p = dir.join(&name);
        let svg = shift_svg(c, t).map_err(|e| IoError::in_file(&p, format!("cannot draw: {e}")))?;
        if let Some(svg) = svg {
            write_atomic(&p, svg.as_bytes())?;
            out.push(p);
            pictures.push(name);
        }
    }
    let record = CampaignsRecord::new(c);
    let p = dir.join("campaigns.json");
    let json = super::record_json(&record, &p)?;
    write_atomic(&p, json.as_bytes())?;
    out.push(p);
    let text = md(c, &record, &pictures);
    let p = dir.join("campaigns.md");
    write_atomic(&p, text.as_bytes())?;
    out.push(p);
    let p = dir.join("campaigns.html");
    let title = format!("{} on {} and {}", c.experiment, c.names[0], c.names[1]);
    write_atomic(&p, super::page::markdown_page(&title, &text, "").as_bytes())?;
    out.push(p);
    Ok(out)
}
