//! `atiim export tir EXP.toml|FIT_DIR [--out DIR] [--slip-max S] [--points N]
//! [--radius R]`: the calibrated model as Magic Formula 6.1 `.tir` files, one per
//! tire and ice condition ([`crate::export`]), with export.json and a page
//! (export.md/.html) of the model's curves beside the formula's.
//!
//! The experiment is fitted as `atiim predict` fits it (a FIT_DIR names its
//! experiment, found beside it); every flag is checked before any work.

use super::CliError;
use crate::calibrate::fit::{fit_experiment, load_campaigns};
use crate::export::{export_tir, ExportSettings};
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(subcommand)]
    pub what: ExportWhat,
}

#[derive(Debug, Subcommand)]
pub enum ExportWhat {
    /// Magic Formula 6.1 `.tir` files (pure longitudinal slip), one per tire and ice condition.
    Tir(TirArgs),
}

#[derive(Debug, Args)]
pub struct TirArgs {
    /// The experiment file, or a fit report folder (its experiment found beside it)
    pub input: PathBuf,
    /// Folder to write (default: the experiment's `out` + `-tir`)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Largest |slip ratio| the formula is fitted over
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    pub slip_max: f64,
    /// Grid points over −slip_max … slip_max per tested load
    #[arg(long, default_value_t = 61)]
    pub points: usize,
    /// UNLOADED_RADIUS written to [DIMENSION], m (atiim knows no tire geometry; the
    /// longitudinal force does not use it)
    #[arg(long, default_value_t = 0.3, allow_hyphen_values = true)]
    pub radius: f64,
}

pub fn run(a: &ExportArgs) -> Result<bool, CliError> {
    match &a.what {
        ExportWhat::Tir(t) => tir(t),
    }
}

fn tir(a: &TirArgs) -> Result<bool, CliError> {
    let settings = ExportSettings {
        slip_max: a.slip_max,
        points: a.points,
    };
    if let Some(why) = settings.check() {
        return Err(CliError::Input(why));
    }
    // a bicycle wheel's 0.3 m to a mining tire's 2 m, with room either side
    if !(a.radius.is_finite() && a.radius >= 0.05 && a.radius <= 5.0) {
        return Err(CliError::Input(format!(
            "--radius {}: give the unloaded radius in m (0.05 ≤ R ≤ 5; a diameter in mm is a slip)",
            crate::format::written(a.radius)
        )));
    }
    let file = if a.input.is_dir() {
        super::predict::experiment_of_fit_dir(&a.input)?
    } else {
        a.input.clone()
    };
    let mut exp = super::read_experiment(&file)?;
    // profiles do not enter the curves
    exp.fit.profiles = false;
    let out = a.out.clone().unwrap_or_else(|| exp.beside_out(None, "tir"));
    let _lock = super::owners::claim_out(&exp.file, "export", &out, None)?;
    // refused before the fit, which would take minutes for nothing
    crate::export::refuse_direct(&exp)?;
    let started = std::time::Instant::now();
    let camps = load_campaigns(&exp)?;
    let bar = super::progress::Progress::new(format!("export {}", exp.name), 0);
    let progress = |tire: &str, stage: &str| bar.stage(&format!("{tire}: {stage}"));
    let fit = fit_experiment(&exp, &progress);
    let fit = match fit {
        Ok(f) => f,
        Err(e) => {
            bar.finish();
            return Err(e.into());
        }
    };
    let e = export_tir(&exp, &camps, &fit, &settings, &progress);
    bar.finish();
    let e = e?;
    let source = format!("the fit of {}", exp.file.display());
    let written = crate::io::atomic::write_folder(&out, |d| {
        crate::report::tir::write_tir_export(&e, &source, a.radius, d)
    })?;
    for f in &e.files {
        println!(
            "{}: tire {} at {} °C, FNOMIN {:.0} N: RMS of MF − model {:.2} % of the peak |F_x| (worst of {} loads)",
            out.join(&f.file).display(),
            f.tire,
            f.ice_temp_c,
            f.fnomin_n,
            100.0 * f.rms_rel_max,
            f.curves.len()
        );
        for w in &f.warnings {
            println!("  warning: {w}");
        }
    }
    eprintln!(
        "export {}: {} file(s) in {:.2} s; wrote {} files to {}",
        exp.name,
        e.files.len(),
        started.elapsed().as_secs_f64(),
        written.len(),
        out.display()
    );
    Ok(true)
}
