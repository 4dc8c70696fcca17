//! `atiim fit EXPERIMENT.toml [--out DIR]`: calibrates per tire and writes the report
//! folder. Exit 0 when every tire has a result that is not `failed`, 1 otherwise (the
//! report is still written for the tires that worked).

use super::CliError;
use crate::calibrate::experiment;
use crate::calibrate::fit::fit_experiment;
use crate::calibrate::result::Identifiability;
use crate::calibrate::CalibrationError;
use crate::report::fit::write_fit_report_of;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct FitArgs {
    /// The experiment file (see experiments/)
    pub experiment: PathBuf,
    /// Report folder (default: the experiment's `out`)
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl From<CalibrationError> for CliError {
    fn from(e: CalibrationError) -> Self {
        match e {
            CalibrationError::Io(e) => CliError::Io(e),
            CalibrationError::Model { context, source } => CliError::Model { context, source },
            other => CliError::Input(other.to_string()),
        }
    }
}

pub fn run(a: &FitArgs) -> Result<bool, CliError> {
    let exp = super::read_experiment(&a.experiment)?;
    let out = a.out.clone().unwrap_or_else(|| exp.out.clone());
    let _lock = claim_fit_out(&exp, &out)?;
    let started = std::time::Instant::now();
    let n_tires = exp.tires.as_ref().map_or(0, Vec::len) as u64;
    let bar = super::progress::Progress::new(format!("fit {}", exp.name), n_tires);
    let progress = |tire: &str, stage: &str| {
        if stage == "done" {
            bar.inc();
        }
        bar.stage(&format!("tire {tire}: {stage}"));
    };
    let fit = fit_experiment(&exp, &progress);
    bar.finish();
    let fit = fit?;
    for w in &fit.campaign_warnings {
        eprintln!("{w}");
    }
    // the report's files as one set: a kill mid-write leaves the last report whole
    let written =
        crate::io::atomic::write_folder(&out, |dir| write_fit_report_of(&exp, &fit, dir))?;
    eprintln!(
        "fit {}: {} tire{} in {:.2} s on {} thread(s); wrote {} files to {}",
        exp.name,
        fit.tires.len(),
        if fit.tires.len() == 1 { "" } else { "s" },
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        written.len(),
        out.display()
    );
    let mut ok = true;
    for t in &fit.tires {
        let u = t.uncertainty.as_ref();
        println!(
            "tire {}: {}{}  χ²_red = {}",
            t.tire,
            t.status.name(),
            t.status
                .reason()
                .map(|r| format!(" ({r})"))
                .unwrap_or_default(),
            u.map_or("—".into(), |u| crate::format::stat(u.reduced_chi2))
        );
        // (a fit that did not converge says so first, among the quality warnings)
        for w in crate::calibrate::quality::warnings(t)
            .iter()
            .chain(&t.warnings)
        {
            println!("  warning: {w}");
        }
        if u.is_some() {
            for r in t.rows.iter().filter(|r| r.vary) {
                // the SI unit after the error (none for a ratio), as fit.json has it
                let unit = match r.param.unit() {
                    "-" => "",
                    u => u,
                };
                let line = format!(
                    "  {:<6} = {:<12.5e} ± {:<10} {unit:<4} {}",
                    r.name(),
                    r.value,
                    r.stderr.map_or("—".into(), |s| format!("{s:.2e}")),
                    match &r.identifiability {
                        Identifiability::Identifiable => "",
                        Identifiability::PriorDetermined(_) => "prior-determined",
                        _ => "not identifiable",
                    }
                );
                println!("{}", line.trim_end());
            }
        }
        ok &= t.status.name() != "failed";
    }
    Ok(ok)
}

/// Takes the fit report folder `out` for `exp` (the CLI and the Python module alike):
/// its lock ([`crate::io::lock`]), then the checks that it holds none of the fit's
/// inputs and that no other report of the project owns it. Hold the lock until the
/// report is written.
pub fn claim_fit_out(
    exp: &experiment::Experiment,
    out: &std::path::Path,
) -> Result<crate::io::lock::FolderLock, CliError> {
    let lock = super::owners::claim_out(&exp.file, "fit", out, None)?;
    refuse_out_holding_inputs(exp, out)?;
    Ok(lock)
}

/// A report folder is the fit's to overwrite: it may not hold one of the fit's own
/// inputs (the experiment, its `fixed` parameters, its campaign), which a rewrite of
/// `params.toml` or another report file could replace.
pub fn refuse_out_holding_inputs(
    exp: &experiment::Experiment,
    out: &std::path::Path,
) -> Result<(), CliError> {
    let held: Vec<String> = [exp.fixed.as_ref(), Some(&exp.campaign), Some(&exp.file)]
        .into_iter()
        .flatten()
        .filter(|input| crate::io::is_inside(input, out))
        .map(|input| input.display().to_string())
        .collect();
    if held.is_empty() {
        return Ok(());
    }
    Err(CliError::Input(format!(
        "{}: out = {} holds this fit's input(s) {}: the report would overwrite or mix with them; choose an `out` folder of its own",
        exp.file.display(),
        out.display(),
        held.join(", ")
    )))
}
