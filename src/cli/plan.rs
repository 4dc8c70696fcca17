//! `atiim plan EXPERIMENT.toml --candidates C.toml [--n N] [--target P] [--out DIR]
//! [--truth-from PARAMS.toml]`: which rig tests to run next (src/plan), written as
//! plan.csv/.parquet, plan.md/.html, a picture and plan-design.toml.

use super::CliError;
use crate::model::inputs::Param;
use crate::plan::settings::PlanTable;
use crate::plan::{plan, PlanError, PlanSettings};
use crate::report::plan::write_plan_report;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The experiment file (see experiments/)
    pub experiment: PathBuf,
    /// The candidate tests: [[conditions]] blocks as in a synth design, and [limits]
    /// (default: the experiment's [plan] candidates)
    #[arg(long)]
    pub candidates: Option<PathBuf>,
    /// Tests to choose: for each tire (allocation per-tire, the default), or over all
    /// tires (joint) (default: [plan] n, else 10)
    #[arg(long)]
    pub n: Option<usize>,
    /// Minimise this input's variance (e.g. gradz) instead of the criterion
    #[arg(long)]
    pub target: Option<String>,
    /// Without a target: `weakest` (the least-determined input first, the default)
    /// or `d-optimal` (default: [plan] criterion)
    #[arg(long)]
    pub criterion: Option<String>,
    /// Report folder (default: [plan] out, else reports/NAME-plan)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A params.toml whose sets go into plan-design.toml's [truth] (default: the estimate)
    #[arg(long)]
    pub truth_from: Option<PathBuf>,
}

impl From<PlanError> for CliError {
    fn from(e: PlanError) -> Self {
        match e {
            PlanError::Io(e) => CliError::Io(e),
            PlanError::Calibration(e) => e.into(),
            PlanError::Model { context, source } => CliError::Model { context, source },
            PlanError::Input(m) => CliError::Input(m),
        }
    }
}

pub fn run(a: &PlanArgs) -> Result<(), CliError> {
    let exp = super::read_experiment(&a.experiment)?;
    let spec = PlanTable::read(&exp)?;
    let candidates = a
        .candidates
        .clone()
        .or_else(|| spec.as_ref().map(|s| s.candidates.clone()))
        .ok_or_else(|| {
            CliError::Input(format!(
                "{}: no candidates: pass --candidates FILE or give [plan] candidates = \"FILE\"",
                exp.file.display()
            ))
        })?;
    let target = match a.target.as_deref() {
        None => spec.as_ref().and_then(|s| s.settings.target),
        Some(name) => Some(Param::from_name(name).ok_or_else(|| {
            let known: Vec<_> = Param::ALL.iter().map(|p| p.name()).collect();
            CliError::Input(format!(
                "--target {name}: unknown model input (known: {})",
                known.join(", ")
            ))
        })?),
    };
    let n = match a.n {
        Some(n) => crate::plan::settings::plan_n(n as i64)
            .map_err(|why| CliError::Input(format!("--n {n}: {why}")))?,
        None => spec
            .as_ref()
            .map_or(PlanSettings::default().n, |s| s.settings.n),
    };
    let table = spec
        .as_ref()
        .map(|s| s.settings.clone())
        .unwrap_or_default();
    let criterion = match a.criterion.as_deref() {
        None => table.criterion,
        Some(c) => crate::plan::settings::PlanCriterion::parse(c).ok_or_else(|| {
            CliError::Input(format!("--criterion {c}: expected weakest or d-optimal"))
        })?,
    };
    let settings = PlanSettings {
        n,
        target,
        criterion,
        truth_from: a.truth_from.clone().or(table.truth_from.clone()),
        ..table
    };
    let out = a
        .out
        .clone()
        .or_else(|| spec.as_ref().map(|s| s.out.clone()))
        .unwrap_or_else(|| exp.beside_out(None, "plan"));
    let _lock = super::owners::claim_out(&exp.file, "plan", &out, None)?;
    let started = std::time::Instant::now();
    let bar = super::progress::Progress::new(format!("plan {}", exp.name), 0);
    let progress = |tire: &str, stage: &str| bar.stage(&format!("fit, tire {tire}: {stage}"));
    let p = plan(&exp, &candidates, &settings, &progress);
    bar.finish();
    let p = p?;
    let written = crate::io::atomic::write_folder(&out, |d| write_plan_report(&p, d))?;
    eprintln!(
        "plan {}: {} of {} candidates chosen in {:.2} s; wrote {} files to {}",
        exp.name,
        p.chosen.len(),
        p.n_candidates,
        started.elapsed().as_secs_f64(),
        written.len(),
        out.display()
    );
    for (k, ch) in p.chosen.iter().enumerate() {
        let rel: Vec<String> = p
            .of_tire(&ch.candidate.tire)
            .into_iter()
            .map(|i| {
                let c = &p.coordinates[i];
                format!(
                    "{} {} %",
                    c.name,
                    crate::format::percent(100.0 * p.relative(i, ch.stderr[i]))
                )
            })
            .collect();
        println!("{:>3}  {:<28} {}", k + 1, ch.candidate.id, rel.join(", "));
    }
    if let Some(t) = p.still_open_text() {
        println!("note: {t}");
    }
    Ok(())
}
