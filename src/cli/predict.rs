//! `atiim predict EXP.toml|FIT_DIR [--sweep VAR=LO:HI:N] [--slip S] [--speed V]
//! [--load N] [--ice-temp T] [--tire T …] [--band delta|posterior] [--out DIR]`: the
//! fitted model on a grid of one condition with a 95 % band (src/predict), written
//! as curves.csv/.parquet, predict.json, predict.svg and predict.md/.html.
//!
//! The experiment is fitted as `atiim fit` fits it (without profiles, which do not
//! enter a prediction). A FIT_DIR (a fit report folder) names its experiment in
//! inputs-fit.json: that experiment is read and fitted again, so the fit is the
//! report's when its inputs are unchanged. With `--band posterior` the posterior
//! is sampled from the fit's optimum with the experiment's `[posterior]` settings
//! (or their defaults), and its kept draws (at most [`MAX_DRAWS`], evenly spread)
//! make the band.
//!
//! Every flag's value is checked before any work; a bad one is an error naming the
//! flag (exit 1).

use super::CliError;
use crate::calibrate::fit::{fit_experiment, load_campaigns, ExperimentFit};
use crate::calibrate::Experiment;
use crate::posterior::experiment::{posterior_experiment, GroupPosterior};
use crate::posterior::settings::posterior_settings;
use crate::predict::{predict, BandMethod, HeldOverrides, PredictError, PredictSettings, Sweep};
use crate::report::predict::write_predict_report;
use clap::Args;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Most posterior draws a band is made of (evenly spread over the kept ones).
pub const MAX_DRAWS: usize = 1000;

#[derive(Debug, Args)]
pub struct PredictArgs {
    /// The experiment file, or a fit report folder (fit.json, inputs-fit.json)
    pub input: PathBuf,
    /// The swept condition and its grid: VAR=LO:HI:N, VAR one of slip (ratio),
    /// speed (m/s), load (N), ice-temp (°C)
    #[arg(long, default_value = "slip=-0.3:0.3:121", allow_hyphen_values = true)]
    pub sweep: String,
    /// Hold the slip (ratio) instead of the median of the tire's braking tests
    #[arg(long, allow_hyphen_values = true)]
    pub slip: Option<String>,
    /// Hold the speed (m/s) instead of the tire's typical test's
    #[arg(long, allow_hyphen_values = true)]
    pub speed: Option<String>,
    /// Hold the load (N) instead of the tire's typical test's
    #[arg(long, allow_hyphen_values = true)]
    pub load: Option<String>,
    /// Hold the ice temperature (°C) instead of the tire's typical test's
    #[arg(long, allow_hyphen_values = true)]
    pub ice_temp: Option<String>,
    /// Only these tires (default: every fitted tire)
    #[arg(long, num_args = 1..)]
    pub tire: Vec<String>,
    /// Where the band comes from: delta (the fit's covariance) or posterior (draws)
    #[arg(long, default_value = "delta")]
    pub band: String,
    /// Seed of the posterior run (default: the [posterior] table's, or 1)
    #[arg(long)]
    pub seed: Option<u64>,
    /// Report folder (default: the experiment's `out` + `-predict`)
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl From<PredictError> for CliError {
    fn from(e: PredictError) -> Self {
        match e {
            PredictError::Io(e) => CliError::Io(e),
            PredictError::Calibration(e) => e.into(),
            PredictError::Model { context, source } => CliError::Model { context, source },
            PredictError::Input(m) => CliError::Input(m),
        }
    }
}

/// A held condition's value (the flag's unit) in SI, checked.
fn held_value(
    flag: &str,
    text: Option<&str>,
    v: crate::predict::Variable,
) -> Result<Option<f64>, CliError> {
    let Some(t) = text else { return Ok(None) };
    let x: f64 = t
        .trim()
        .parse()
        .ok()
        .filter(|x: &f64| x.is_finite())
        .ok_or_else(|| {
            CliError::Input(format!(
                "{flag} {t}: not a finite number ({})",
                v.flag_unit()
            ))
        })?;
    let si = v.to_si(x);
    if let Some(why) = v.out_of_domain(si) {
        return Err(CliError::Input(format!("{flag} {t}: {why}")));
    }
    Ok(Some(si))
}

/// The settings the flags ask for, every value checked.
fn settings_of(a: &PredictArgs) -> Result<PredictSettings, CliError> {
    use crate::predict::Variable as V;
    let sweep: Sweep = a.sweep.parse().map_err(CliError::Input)?;
    let band: BandMethod = a.band.parse().map_err(CliError::Input)?;
    let held = HeldOverrides {
        slip: held_value("--slip", a.slip.as_deref(), V::Slip)?,
        speed: held_value("--speed", a.speed.as_deref(), V::Speed)?,
        load: held_value("--load", a.load.as_deref(), V::Load)?,
        ice_temp_k: held_value("--ice-temp", a.ice_temp.as_deref(), V::IceTemp)?,
    };
    Ok(PredictSettings {
        sweep,
        held,
        tires: a.tire.clone(),
        band,
    })
}

/// The experiment a fit report folder was made from: the `.toml` input of its
/// inputs-fit.json that reads as an experiment of the name fit.json gives.
fn experiment_of_fit_dir(dir: &Path) -> Result<PathBuf, CliError> {
    let fit_json = dir.join("fit.json");
    let text = crate::io::read_text(&fit_json)?;
    let record: crate::calibrate::record::FitRecord = serde_json::from_str(&text)
        .map_err(|e| crate::io::IoError::in_file(&fit_json, format!("not a fit record: {e}")))?;
    let inputs_json = dir.join("inputs-fit.json");
    let prov: crate::report::provenance::Provenance =
        serde_json::from_str(&crate::io::read_text(&inputs_json)?).map_err(|e| {
            crate::io::IoError::in_file(&inputs_json, format!("not a provenance record: {e}"))
        })?;
    // The keys are relative to the project root: the folder above `experiments/`.
    let roots: Vec<PathBuf> = dir
        .ancestors()
        .map(Path::to_path_buf)
        .chain(std::iter::once(PathBuf::from(".")))
        .collect();
    for key in prov.inputs.keys().filter(|k| k.ends_with(".toml")) {
        for root in &roots {
            let p = root.join(key);
            if !p.is_file() {
                continue;
            }
            if let Ok(e) = crate::calibrate::experiment::read(&p) {
                if e.name == record.header.experiment {
                    return Ok(p);
                }
            }
        }
    }
    Err(CliError::Input(format!(
        "{}: no input of the fit is the experiment {} (pass the experiment file instead)",
        inputs_json.display(),
        record.header.experiment
    )))
}

/// The kept draws of a posterior, per tire in its own fitted coordinates (a joint
/// vector's draws made each tire's view).
fn draws_of(
    fit: &ExperimentFit,
    groups: &[GroupPosterior],
) -> Result<BTreeMap<String, Vec<Vec<f64>>>, CliError> {
    let mut out = BTreeMap::new();
    for g in groups {
        let ch = &g.sampled.chains;
        let first = g.sampled.burn_draws.min(ch.steps);
        let kept = (ch.steps - first) * ch.walkers;
        let n = kept.min(MAX_DRAWS);
        let draws: Vec<&[f64]> = (0..n)
            .map(|i| {
                let d = i * kept / n.max(1);
                ch.at(first + d / ch.walkers, d % ch.walkers)
            })
            .collect();
        if g.name == "shared" {
            let joint = fit.joint.as_deref().ok_or_else(|| {
                CliError::Input("the shared fit kept no joint problem".to_string())
            })?;
            for (k, tf) in fit.tires.iter().enumerate() {
                out.insert(
                    tf.tire.clone(),
                    draws.iter().map(|z| joint.local(k, z)).collect(),
                );
            }
        } else {
            out.insert(g.name.clone(), draws.iter().map(|z| z.to_vec()).collect());
        }
    }
    Ok(out)
}

pub fn run(a: &PredictArgs) -> Result<(), CliError> {
    let settings = settings_of(a)?;
    let file = if a.input.is_dir() {
        experiment_of_fit_dir(&a.input)?
    } else {
        a.input.clone()
    };
    let mut exp: Experiment = super::read_experiment(&file)?;
    exp.fit.profiles = false;
    let camps = load_campaigns(&exp)?;
    // Unknown tires are refused before any work.
    let tires = exp
        .tires
        .clone()
        .unwrap_or_else(|| crate::calibrate::fit::campaign_tires(&camps));
    if let Some(t) = settings.tires.iter().find(|t| !tires.contains(t)) {
        return Err(CliError::Input(format!(
            "--tire {t}: not a tire fitted by {} (tires: {})",
            exp.file.display(),
            tires.join(", ")
        )));
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| exp.beside_out(None, "predict"));
    let started = std::time::Instant::now();
    let bar = super::progress::Progress::new(format!("predict {}", exp.name), 0);
    let progress = |tire: &str, stage: &str| bar.stage(&format!("{tire}: {stage}"));
    let (fit, draws) = match settings.band {
        BandMethod::Delta => {
            let fit = fit_experiment(&exp, &progress);
            (fit, BTreeMap::new())
        }
        BandMethod::Posterior => {
            let mut ps = posterior_settings(&exp)?;
            if let Some(s) = a.seed {
                ps.seed = s;
            }
            let post = posterior_experiment(&exp, &ps, &progress, &|_, _| {});
            match post {
                Ok(post) => {
                    let d = draws_of(&post.fit, &post.groups)?;
                    (Ok(post.fit), d)
                }
                Err(e) => {
                    bar.finish();
                    return Err(e.into());
                }
            }
        }
    };
    bar.finish();
    let fit = fit?;
    let p = predict(&exp, &camps, &fit, &settings, &draws)?;
    let written = write_predict_report(&p, &out)?;
    eprintln!(
        "predict {}: {} tire{} × {} points ({}) in {:.2} s; band: {}; wrote {} files to {}",
        exp.name,
        p.curves.len(),
        if p.curves.len() == 1 { "" } else { "s" },
        p.sweep.n,
        p.sweep,
        started.elapsed().as_secs_f64(),
        p.band.name(),
        written.len(),
        out.display()
    );
    for w in &p.warnings {
        println!("warning: {w}");
    }
    for c in &p.curves {
        let w: Vec<f64> = c.points.iter().map(|q| q.hi - q.lo).collect();
        let mean_w = w.iter().sum::<f64>() / w.len().max(1) as f64;
        println!(
            "tire {}: held {} (test {}); {} measured points; mean 95 % band width of F_x/F_z {}",
            c.tire,
            crate::report::predict::held_text(&c.held, p.sweep.variable),
            c.typical_test,
            c.measured.len(),
            crate::format::sig(mean_w)
        );
    }
    Ok(())
}
