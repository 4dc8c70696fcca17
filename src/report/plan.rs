//! The plan report: plan.csv/.parquet (one row per chosen test in rank order),
//! plan.md, plan.html, the picture of predicted relative stderr against the number
//! of added tests, and plan-design.toml for `atiim synth`. Every file is written
//! to a temporary name and renamed.

use super::fit::sig;
use super::plot::{xy_svg_with, Series, Ticks, XyStyle};
use super::table::write_table;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use crate::model::inputs::Param;
use crate::plan::Plan;
use polars::prelude::{Column, DataFrame};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The picture's file name.
pub const PICTURE: &str = "plan_stderr.svg";
/// The design's file name (its `out` is `plan-campaign/` beside it).
pub const DESIGN: &str = "plan-design.toml";
/// The relative standard error the plan's picture marks (dashed).
pub const MARK_REL: f64 = 0.3;

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{} %", sig(100.0 * v))
    } else {
        "—".into()
    }
}

/// The inputs with a column `stderr_<param>`, in the fitted vector's order.
fn params_of(plan: &Plan) -> Vec<Param> {
    let mut v: Vec<Param> = Vec::new();
    for c in &plan.coordinates {
        if !v.contains(&c.param) {
            v.push(c.param);
        }
    }
    v
}

/// The coordinate of `param` for `tire` (its own, or the shared one).
fn coordinate(plan: &Plan, tire: &str, param: Param) -> Option<usize> {
    plan.of_tire(tire)
        .into_iter()
        .find(|&k| plan.coordinates[k].param == param)
}

fn table(plan: &Plan) -> polars::prelude::PolarsResult<DataFrame> {
    let rows = &plan.chosen;
    let s = |g: &dyn Fn(&crate::plan::Chosen) -> String| rows.iter().map(g).collect::<Vec<_>>();
    let n = |g: &dyn Fn(&crate::plan::Chosen) -> f64| rows.iter().map(g).collect::<Vec<_>>();
    let mut cols = vec![
        Column::new("rank".into(), (1..=rows.len() as u32).collect::<Vec<u32>>()),
        Column::new("tire".into(), s(&|r| r.candidate.tire.clone())),
        Column::new("test_id".into(), s(&|r| r.candidate.id.clone())),
        Column::new("label".into(), s(&|r| r.candidate.label.clone())),
        Column::new("mode".into(), s(&|r| r.candidate.mode.name().to_string())),
        Column::new("load_N".into(), n(&|r| r.candidate.load_n)),
        Column::new("inflation_kPa".into(), n(&|r| r.candidate.inflation_kpa)),
        Column::new("tire_temp_C".into(), n(&|r| r.candidate.tire_temp_c)),
        Column::new("ice_temp_C".into(), n(&|r| r.candidate.ice_temp_c)),
        Column::new("speed_mps".into(), n(&|r| r.candidate.speed_mps)),
        Column::new("slip".into(), n(&|r| r.candidate.slip)),
        Column::new(
            "thermocouple".into(),
            rows.iter()
                .map(|r| r.candidate.thermocouple)
                .collect::<Vec<bool>>(),
        ),
        Column::new("map".into(), s(&|r| r.map.describe())),
        Column::new("gain".into(), n(&|r| r.gain)),
    ];
    for p in params_of(plan) {
        let v: Vec<Option<f64>> = rows
            .iter()
            .map(|r| coordinate(plan, &r.candidate.tire, p).map(|k| r.stderr[k]))
            .collect();
        cols.push(Column::new(format!("stderr_{}", p.name()).into(), v));
    }
    DataFrame::new(rows.len(), cols)
}

/// Relative stderr of every coordinate after 0, 1, …, N added tests.
fn curves(plan: &Plan) -> Vec<Vec<f64>> {
    (0..plan.coordinates.len())
        .map(|k| {
            std::iter::once(plan.base_stderr[k])
                .chain(plan.chosen.iter().map(|c| c.stderr[k]))
                .map(|s| plan.relative(k, s))
                .collect()
        })
        .collect()
}

fn picture(plan: &Plan) -> Result<String, String> {
    let shown = plan.shown();
    let series: Vec<Series> = curves(plan)
        .into_iter()
        .enumerate()
        .filter(|(k, _)| shown.contains(k))
        .map(|(k, c)| Series {
            name: plan.coordinates[k].name.clone(),
            points: c
                .iter()
                .enumerate()
                .map(|(n, r)| (n as f64, r.log10()))
                .collect(),
            markers: false,
            dashed: false,
            colour: k,
        })
        .collect();
    // The curves are log₁₀ of the relative stderr; the axis is labelled in % at
    // 1, 2, 5 × 10ᵏ %, and the dashed target sits at its own percentage.
    xy_svg_with(
        &format!(
            "{}: predicted relative stderr (dashed: {} %)",
            plan.experiment,
            100.0 * MARK_REL
        ),
        "tests added (in rank order)",
        "relative stderr, stderr / |value| (log axis)",
        &series,
        Some(MARK_REL.log10()),
        &XyStyle {
            x: Ticks::Integer,
            y: Ticks::Log10Percent,
            ..XyStyle::default()
        },
    )
    .map_err(|e| e.to_string())
}

fn criterion(plan: &Plan) -> String {
    let by = match plan.settings.target {
        None => match plan.settings.criterion {
            crate::plan::settings::PlanCriterion::DOptimal => {
                "D-optimal (greatest log det of the information at each step)".into()
            }
            crate::plan::settings::PlanCriterion::Weakest => "the weakest input (the default; `criterion = \"d-optimal\"` for the volume of the joint region): at each step the test that most lowers Σ (relative variance)⁴ over the free inputs some candidate informs, so the input with the largest relative stderr is served first".into(),
        },
        Some(t) => format!(
            "target `{}` (least relative variance of {} at each step)",
            t.name(),
            t.name()
        ),
    };
    let n = plan.settings.n;
    let rule = match plan.settings.allocation {
        Some(crate::plan::Allocation::Joint) | None => {
            format!("allocation `joint`: {n} tests over all tires by one criterion")
        }
        Some(crate::plan::Allocation::PerTire) => {
            format!("allocation `per-tire`: {n} tests for each tire, chosen among its candidates")
        }
    };
    format!("{by}; {rule}")
}

fn ridge_note(plan: &Plan) -> String {
    match &plan.ridge_sd {
        None => "The information of the data taken is not singular: no ridge.".into(),
        Some(sd) => {
            let parts: Vec<String> = plan
                .coordinates
                .iter()
                .zip(sd)
                .map(|(c, s)| format!("{} {}", c.name, sig(*s)))
                .collect();
            format!(
                "The information of the data taken is singular (inputs no test depends on): a ridge is added throughout, a prior of standard deviation equal to each input's bound range in the fitted coordinate ({}). Where no test informs an input, its predicted stderr is this ridge's.",
                parts.join(", ")
            )
        }
    }
}

fn markdown(plan: &Plan, design_rel: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Test plan: {}\n", plan.experiment);
    let _ = writeln!(
        md,
        "Made by `atiim plan` from experiment `{}` (campaign `{}`) and candidates `{}`: {} of {} candidate tests chosen, {}.\n",
        plan.experiment_file.display(),
        plan.campaign,
        plan.candidates_file.display(),
        plan.chosen.len(),
        plan.n_candidates,
        criterion(plan)
    );
    let _ = writeln!(
        md,
        "{} Each candidate is a test of the fit problem at the fit's estimate; its rows of the weighted-residual Jacobian (force, and thermocouple where the block has one) are its information. Predicted standard errors are √diag((JᵀJ + R)⁻¹) over the data taken, the prior rows and the tests added, with the noise the campaign states (not scaled by the fit's reduced χ²). {}\n",
        plan.variant,
        ridge_note(plan)
    );
    let noise: Vec<String> = plan
        .noise
        .iter()
        .map(|(t, n)| {
            format!(
                "tire {t}: σ_F = {} F_z{}",
                sig(n.fx_sigma_rel),
                n.dt_sigma
                    .map(|s| format!(", σ_T = {} K", sig(s)))
                    .unwrap_or_default()
            )
        })
        .collect();
    let _ = writeln!(
        md,
        "Noise (medians of the campaign's tests): {}.\n",
        noise.join("; ")
    );
    let _ = writeln!(
        md,
        "Maps: {} of {} candidates on a measured map of the campaign (nearest in load and slip, within its load_tolerance in load and inflation), the others on the synthetic patch model.\n",
        plan.n_measured_maps, plan.n_candidates
    );
    if !plan.excluded.is_empty() {
        let shown: Vec<String> = plan
            .excluded
            .iter()
            .take(5)
            .map(|(id, why)| format!("{id} ({why})"))
            .collect();
        let _ = writeln!(
            md,
            "{} candidates are outside `[limits]` and were not considered: {}{}.\n",
            plan.excluded.len(),
            shown.join("; "),
            if plan.excluded.len() > 5 { "; …" } else { "" }
        );
    }
    if plan.exhausted {
        let _ = writeln!(
            md,
            "**Only {} tests chosen**: no remaining candidate adds information (or none remains).\n",
            plan.chosen.len()
        );
    }
    if let Some(t) = plan.still_open_text() {
        let _ = writeln!(md, "**Not every input reaches the goal**: {t}\n");
    }
    let _ = writeln!(md, "## The estimate and its predicted standard errors\n");
    let _ = writeln!(
        md,
        "| input | estimate | fit's stderr | predicted now | predicted after {} tests | relative now | relative after |\n|---|---|---|---|---|---|---|",
        plan.chosen.len()
    );
    for (k, c) in plan.coordinates.iter().enumerate() {
        let after = plan
            .chosen
            .last()
            .map_or(plan.base_stderr[k], |ch| ch.stderr[k]);
        let _ = writeln!(
            md,
            "| {} ({}) | {} | {} | {} | {} | {} | {} |",
            c.name,
            c.param.unit(),
            sig(c.value),
            c.fit_stderr.map_or("— (not identifiable)".into(), sig),
            sig(plan.base_stderr[k]),
            sig(after),
            pct(plan.relative(k, plan.base_stderr[k])),
            pct(plan.relative(k, after))
        );
    }
    let _ = writeln!(md, "\n## Chosen tests, in rank order\n");
    let shown = plan.shown();
    let names: Vec<String> = shown
        .iter()
        .map(|&k| format!("rel. {}", plan.coordinates[k].name))
        .collect();
    let _ = writeln!(
        md,
        "Each row's relative stderrs are predicted after adding it and every test above it.\n\n| rank | test | tire | mode | load_N | inflation_kPa | tire_temp_C | ice_temp_C | speed_mps | slip | TC | map | gain | {} |\n|{}",
        names.join(" | "),
        "---|".repeat(13 + names.len())
    );
    for (i, ch) in plan.chosen.iter().enumerate() {
        let c = &ch.candidate;
        let rels: Vec<String> = shown
            .iter()
            .map(|&k| pct(plan.relative(k, ch.stderr[k])))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            i + 1,
            c.id,
            c.tire,
            c.mode.name(),
            sig(c.load_n),
            sig(c.inflation_kpa),
            sig(c.tire_temp_c),
            sig(c.ice_temp_c),
            sig(c.speed_mps),
            sig(c.slip),
            if c.thermocouple { "yes" } else { "no" },
            ch.map.describe(),
            sig(ch.gain),
            rels.join(" | ")
        );
    }
    let _ = writeln!(md, "\n![{PICTURE}]({PICTURE})\n");
    let _ = writeln!(
        md,
        "## A dry run before rig time\n\n`{design_rel}` is a synth design of these tests at {}: `atiim synth {design_rel}` writes them as the synthetic campaign `plan-campaign/` beside it, and an experiment naming both campaigns (`campaign = [\"…/{}\", \"…/plan-campaign\"]`) fits them together.",
        plan.truth_source,
        plan.campaign
    );
    md
}

/// plan.html: the markdown as HTML, with links to the files.
fn html(plan: &Plan, md: &str) -> String {
    super::page::markdown_page(
        &format!("Test plan: {}", plan.experiment),
        md,
        "<p>The same as tables: <a href=\"plan.md\">plan.md</a>, <a href=\"plan.csv\">plan.csv</a>, <a href=\"plan.parquet\">plan.parquet</a>; the design: <a href=\"plan-design.toml\">plan-design.toml</a>.</p>\n",
    )
}

/// Writes the plan report into `dir`; returns the paths written.
pub fn write_plan_report(plan: &Plan, dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    std::fs::create_dir_all(dir).map_err(|source| IoError::Os {
        file: dir.to_path_buf(),
        action: "cannot create",
        source,
    })?;
    let mut written = Vec::new();
    let mut df = table(plan).map_err(|e| {
        IoError::in_file(
            &dir.join("plan.csv"),
            format!("cannot build the table: {e}"),
        )
    })?;
    written.extend(write_table(&mut df, dir, "plan")?);
    let p = dir.join("plan.json");
    let text = super::record_json(&crate::plan::record::PlanRecord::new(plan), &p)?;
    write_atomic(&p, format!("{text}\n").as_bytes())?;
    written.push(p);
    let mut design = plan.design.clone();
    design.compounds = crate::io::relative_path(&plan.compounds, dir)
        .to_string_lossy()
        .replace('\\', "/");
    let p = dir.join(DESIGN);
    write_atomic(&p, design.to_toml().as_bytes())?;
    written.push(p);
    let p = dir.join(PICTURE);
    let svg = picture(plan).map_err(|e| IoError::in_file(&p, format!("cannot draw: {e}")))?;
    write_atomic(&p, svg.as_bytes())?;
    written.push(p);
    let md = markdown(plan, DESIGN);
    let p = dir.join("plan.md");
    write_atomic(&p, md.as_bytes())?;
    written.push(p);
    let p = dir.join("plan.html");
    write_atomic(&p, html(plan, &md).as_bytes())?;
    written.push(p);
    Ok(written)
}
