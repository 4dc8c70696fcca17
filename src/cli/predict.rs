//! `atiim predict EXP.toml|FIT_DIR [--sweep VAR=LO:HI:N] [--slip S] [--speed V]
//! [--load N] [--ice-temp T] [--tire T …] [--band delta|posterior] [--out DIR]`: the
//! fitted model on a grid of one condition with a 95 % band (src/predict), written
//! as curves.csv/.parquet, predict.json, predict.svg and predict.md/.html.
//!
//! The experiment is fitted as `atiim fit` fits it, profiles included where the
//! experiment asks for them: they do not enter a prediction, but the compounds table
//! shows the fit report's profile intervals, so a page built by hand is the page
//! `atiim report` builds ([`report_run`]). A FIT_DIR (a fit report folder) names its experiment in
//! fit.json; the experiment file of that name is found beside it
//! ([`experiment_of_fit_dir`]), read and fitted again: the fit is the report's
//! when its inputs are unchanged (the fit is deterministic). With `--band posterior` the posterior
//! is sampled from the fit's optimum with the experiment's `[posterior]` settings
//! (or their defaults), and its kept draws (at most [`MAX_DRAWS`], evenly spread)
//! make the band — or, when the experiment's posterior folder holds draws sampled
//! from this very fit (posterior.json records the same estimate) and no `--seed`
//! is given, those draws ([`stored_draws`]).
//!
//! Every flag's value is checked before any work; a bad one is an error naming the
//! flag (exit 1).

use super::CliError;
use crate::calibrate::fit::{fit_experiment, load_campaigns, ExperimentFit};
use crate::calibrate::Experiment;
use crate::posterior::experiment::{posterior_of_fit, GroupPosterior};
use crate::posterior::settings::posterior_settings;
use crate::predict::{
    predict_where_compounds_differ, BandMethod, Draws, HeldOverrides, PredictError,
    PredictSettings, Sweep,
};
use crate::report::predict::write_predict_report;
use clap::Args;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Most posterior draws a band is made of (evenly spread over the kept ones).
pub const MAX_DRAWS: usize = 1000;

/// The sweep `atiim predict` and `atiim report` take when none is given.
pub const DEFAULT_SWEEP: &str = "slip=-0.3:0.3:121";

#[derive(Debug, Args)]
pub struct PredictArgs {
    /// The experiment file, or a fit report folder (its experiment, named in fit.json, found beside it)
    pub input: PathBuf,
    /// The swept condition and its grid: VAR=LO:HI:N, VAR one of slip (ratio),
    /// speed (m/s), load (N), ice-temp (°C)
    #[arg(long, default_value = DEFAULT_SWEEP, allow_hyphen_values = true)]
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
    /// With --band posterior: sample now with this seed (default: the posterior folder's
    /// draws of this fit, else a run with the [posterior] table's seed, or 1)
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

/// The experiment a fit report folder was made from. fit.json names it (not its
/// path); the candidates are the `.toml` inputs of the folder's inputs-fit.json
/// (written by `atiim report`), then the `.toml` files in the folder's parents and
/// their `experiments/` folders. The one that reads as an experiment of that name
/// whose `out` is this folder is taken, else the only one of that name.
pub(crate) fn experiment_of_fit_dir(dir: &Path) -> Result<PathBuf, CliError> {
    let fit_json = dir.join("fit.json");
    let text = crate::io::read_text(&fit_json)?;
    let record: crate::calibrate::record::FitRecord = serde_json::from_str(&text)
        .map_err(|e| crate::io::IoError::in_file(&fit_json, format!("not a fit record: {e}")))?;
    let name = &record.header.experiment;
    let parents: Vec<PathBuf> = crate::io::comparable_path(dir)
        .ancestors()
        .skip(1)
        .take(4)
        .map(Path::to_path_buf)
        .collect();
    let mut candidates: Vec<PathBuf> = Vec::new();
    let inputs_json = dir.join("inputs-fit.json");
    if let Ok(t) = crate::io::read_text(&inputs_json) {
        if let Ok(prov) = serde_json::from_str::<crate::report::provenance::Provenance>(&t) {
            for key in prov.inputs.keys().filter(|k| k.ends_with(".toml")) {
                candidates.extend(parents.iter().map(|r| r.join(key)));
            }
        }
    }
    for p in &parents {
        for folder in [p.clone(), p.join("experiments")] {
            let Ok(entries) = std::fs::read_dir(&folder) else {
                continue;
            };
            let mut found: Vec<PathBuf> = entries
                .flatten()
                .map(|e| e.path())
                .filter(|f| f.extension().is_some_and(|x| x == "toml"))
                .collect();
            found.sort();
            candidates.extend(found);
        }
    }
    let here = crate::io::comparable_path(dir);
    let mut named: Vec<(PathBuf, bool)> = Vec::new();
    for c in candidates.into_iter().filter(|c| c.is_file()) {
        let Ok(e) = crate::calibrate::experiment::read(&c) else {
            continue;
        };
        if &e.name == name && !named.iter().any(|(p, _)| *p == c) {
            named.push((c, crate::io::comparable_path(&e.out) == here));
        }
    }
    if let Some((p, _)) = named.iter().find(|(_, own)| *own) {
        return Ok(p.clone());
    }
    match named.as_slice() {
        [(p, _)] => Ok(p.clone()),
        [] => Err(CliError::Input(format!(
            "{}: fit of experiment {name}, but no experiment file of that name is found beside it: pass the experiment file instead",
            dir.display()
        ))),
        more => Err(CliError::Input(format!(
            "{}: fit of experiment {name}, and {} experiment files have that name ({}): pass the one meant",
            dir.display(),
            more.len(),
            more.iter()
                .map(|(p, _)| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

/// The kept draws of a posterior, per tire in its own fitted coordinates (a joint
/// vector's draws made each tire's view).
pub fn posterior_draws(
    fit: &ExperimentFit,
    groups: &[GroupPosterior],
) -> Result<BTreeMap<String, Vec<Vec<f64>>>, CliError> {
    let mut out = BTreeMap::new();
    for g in groups {
        let ch = &g.sampled.chains;
        let first = g.sampled.burn_draws.min(ch.steps);
        let kept = (ch.steps - first) * ch.walkers;
        let draws: Vec<&[f64]> = spread(kept, MAX_DRAWS)
            .into_iter()
            .map(|d| ch.at(first + d / ch.walkers, d % ch.walkers))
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

/// At most `n_max` indices evenly spread over 0..kept.
fn spread(kept: usize, n_max: usize) -> Vec<usize> {
    let n = kept.min(n_max);
    (0..n).map(|i| i * kept / n.max(1)).collect()
}

/// The draws an experiment's posterior folder `dir` holds for this fit, per tire in
/// its fitted coordinates: posterior.json must be of the same experiment, keyed by
/// the same inputs (`key`: the SHA-256 of every file a posterior of the experiment
/// reads now — its data and σ, priors, noise mode and settings; an estimate alone
/// does not tell a posterior of σ × 10 from this one) and record the same estimate
/// of every free input (relative 1e-6: the posterior was sampled from this fit), and
/// chains_TIRE.parquet (chains_shared.parquet for a joint run) its draws in SI;
/// burn-in rows are dropped. Err: why they cannot be used.
fn stored_draws(
    fit: &ExperimentFit,
    key: &BTreeMap<String, String>,
    dir: &Path,
) -> Result<BTreeMap<String, Draws>, String> {
    use polars::prelude::SerReader as _;
    let json = dir.join("posterior.json");
    let text = std::fs::read_to_string(&json).map_err(|_| format!("no {}", json.display()))?;
    let rec: crate::posterior::record::PosteriorRecord = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a posterior record: {e}", json.display()))?;
    if rec.header.experiment != fit.name {
        return Err(format!(
            "{} is of experiment {}",
            json.display(),
            rec.header.experiment
        ));
    }
    if rec.inputs_sha256.is_empty() {
        return Err(format!(
            "{} records no checksums of the inputs it was sampled from",
            json.display()
        ));
    }
    let changed: Vec<&str> = key
        .iter()
        .filter(|(f, h)| rec.inputs_sha256.get(*f) != Some(*h))
        .map(|(f, _)| f.as_str())
        .chain(
            rec.inputs_sha256
                .keys()
                .filter(|f| !key.contains_key(*f))
                .map(String::as_str),
        )
        .collect();
    if let Some(first) = changed.first() {
        let more = match changed.len() {
            1 => String::new(),
            n => format!(" and {} more", n - 1),
        };
        return Err(format!(
            "{} was sampled from other inputs ({first}{more} changed since)",
            json.display()
        ));
    }
    let mut out = BTreeMap::new();
    for tf in &fit.tires {
        let tr = rec
            .tires
            .get(&tf.tire)
            .ok_or_else(|| format!("{} has no tire {}", json.display(), tf.tire))?;
        let joint = tr.sampled_with.as_deref() == Some("shared");
        for (f, &zk) in tf.free.iter().zip(&tf.best_run().z) {
            let name = f.param.name();
            let recorded = tr
                .params
                .get(name)
                .or_else(|| rec.shared.as_ref().and_then(|s| s.params.get(name)))
                .and_then(|p| p.fit.as_ref())
                .map(|e| e.value);
            let value = f.transform.to_param(zk);
            match recorded {
                Some(v) if (v - value).abs() <= 1e-6 * value.abs() => {}
                Some(v) => {
                    return Err(format!(
                    "{} was sampled from another fit (tire {}: {name} = {v}, this fit's {value})",
                    json.display(),
                    tf.tire
                ))
                }
                None => {
                    return Err(format!(
                        "{} records no fit of tire {}'s {name}",
                        json.display(),
                        tf.tire
                    ))
                }
            }
        }
        let set = if joint { "shared" } else { tf.tire.as_str() };
        let path = dir.join(format!("chains_{set}.parquet"));
        let file = std::fs::File::open(&path).map_err(|_| format!("no {}", path.display()))?;
        let bad = |e: polars::prelude::PolarsError| format!("{}: {e}", path.display());
        let df = polars::prelude::ParquetReader::new(file)
            .finish()
            .map_err(bad)?;
        let burn: Vec<bool> = df
            .column("burn_in")
            .and_then(|c| c.as_materialized_series().bool().cloned())
            .map_err(bad)?
            .iter()
            .map(|b| b.unwrap_or(true))
            .collect();
        let mut cols: Vec<Vec<f64>> = Vec::new();
        for f in tf.free.iter() {
            let own = format!("{}.{}", tf.tire, f.param.name());
            let name = if joint && df.column(&own).is_ok() {
                own
            } else {
                f.param.name().to_string()
            };
            let c = df
                .column(&name)
                .and_then(|c| c.as_materialized_series().f64().cloned())
                .map_err(bad)?;
            cols.push(
                c.iter()
                    .map(|v| f.transform.to_internal(v.unwrap_or(f64::NAN)))
                    .collect(),
            );
        }
        let kept: Vec<usize> = (0..burn.len()).filter(|&i| !burn[i]).collect();
        if kept.is_empty() {
            return Err(format!("{} has no draws after the burn-in", path.display()));
        }
        let z: Vec<Vec<f64>> = spread(kept.len(), MAX_DRAWS)
            .into_iter()
            .map(|i| cols.iter().map(|c| c[kept[i]]).collect())
            .collect();
        out.insert(
            tf.tire.clone(),
            Draws {
                z,
                source: format!("from {} ({} kept draws)", path.display(), kept.len()),
            },
        );
    }
    Ok(out)
}

pub fn run(a: &PredictArgs) -> Result<(), CliError> {
    run_with(a).map(|_| ())
}

/// `atiim report`'s predict report of `experiment` into `out`: the default sweep,
/// held conditions and band of `atiim predict`, the experiment fitted as `atiim fit`
/// fits it, profiles included (the compounds table then holds the fit report's
/// intervals). True when every fitted tire has its curve.
pub(crate) fn report_run(experiment: &Path, out: &Path) -> Result<bool, CliError> {
    run_with(&PredictArgs {
        input: experiment.to_path_buf(),
        sweep: DEFAULT_SWEEP.to_string(),
        slip: None,
        speed: None,
        load: None,
        ice_temp: None,
        tire: Vec::new(),
        band: "delta".to_string(),
        seed: None,
        out: Some(out.to_path_buf()),
    })
}

/// [`run`], the fit with its profiles where the experiment asks for them (the
/// hand-built page holds the report's intervals); true when every fitted tire has
/// its curve.
fn run_with(a: &PredictArgs) -> Result<bool, CliError> {
    let settings = settings_of(a)?;
    let file = if a.input.is_dir() {
        experiment_of_fit_dir(&a.input)?
    } else {
        a.input.clone()
    };
    let mut exp: Experiment = super::read_experiment(&file)?;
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
    // Only the tires asked for are fitted (and sampled), unless an input is shared:
    // a joint fit needs every tire.
    let shared = exp
        .parameters
        .iter()
        .any(|p| p.vary && p.scope == crate::parameters::Scope::Shared);
    if !settings.tires.is_empty() && !shared {
        exp.tires = Some(
            tires
                .iter()
                .filter(|t| settings.tires.contains(t))
                .cloned()
                .collect(),
        );
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| exp.beside_out(None, "predict"));
    let _lock = super::owners::claim_out(&exp.file, "predict", &out, None)?;
    let started = std::time::Instant::now();
    let bar = super::progress::Progress::new(format!("predict {}", exp.name), 0);
    let progress = |tire: &str, stage: &str| bar.stage(&format!("{tire}: {stage}"));
    let fit = fit_experiment(&exp, &progress);
    let fit = match fit {
        Ok(f) => f,
        Err(e) => {
            bar.finish();
            return Err(e.into());
        }
    };
    let (fit, draws) = match settings.band {
        BandMethod::Delta => {
            if let Some(seed) = a.seed {
                // the delta band draws nothing: a seed given with it changes nothing
                eprintln!(
                    "warning: --seed {seed} is ignored: the delta band (the default --band) draws nothing; a seed sets the posterior's draws with --band posterior"
                );
            }
            (fit, BTreeMap::new())
        }
        BandMethod::Posterior => {
            let mut ps = posterior_settings(&exp)?;
            // Draws the experiment's posterior folder holds for this very fit, unless
            // a seed asks for a run of its own.
            let stored = match a.seed {
                Some(_) => Err("--seed given".to_string()),
                None => {
                    let key = crate::report::provenance::input_hashes(&exp, &camps, "posterior")?;
                    stored_draws(&fit, &key, &ps.out)
                }
            };
            match stored {
                Ok(d) => (fit, d),
                Err(why) => {
                    if let Some(s) = a.seed {
                        ps.seed = s;
                    }
                    bar.stage(&format!("sampling the posterior ({why})"));
                    let post = posterior_of_fit(&exp, fit, &ps, &progress, &|_, _| {});
                    let post = match post {
                        Ok(p) => p,
                        Err(e) => {
                            bar.finish();
                            return Err(e.into());
                        }
                    };
                    let source = format!(
                        "sampled now (seed {}, {} steps per walker; not from {}: {why})",
                        ps.seed,
                        post.groups
                            .first()
                            .map_or(0, |g| g.sampled.chains.steps_run),
                        ps.out.display()
                    );
                    let d = posterior_draws(&post.fit, &post.groups)?
                        .into_iter()
                        .map(|(t, z)| {
                            (
                                t,
                                Draws {
                                    z,
                                    source: source.clone(),
                                },
                            )
                        })
                        .collect();
                    (post.fit, d)
                }
            }
        }
    };
    bar.finish();
    let p = predict_where_compounds_differ(&exp, &camps, &fit, &settings, &draws)?;
    // The compounds table from the very fit the curves come from.
    let record = crate::calibrate::record::FitRecord::new(&fit);
    let written = crate::io::atomic::write_folder(&out, |d| write_predict_report(&p, &record, d))?;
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
    if let Some(why) = &p.held_choice {
        println!("held: {why}");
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
    Ok(p.curves.len() == fit.tires.len())
}
