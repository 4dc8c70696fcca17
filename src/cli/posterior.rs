//! `atiim posterior EXPERIMENT.toml [--out DIR] [--until-ess N] [--seed S]`: fits
//! the experiment, samples each tire's posterior from the fit's optimum and writes
//! the report folder (the `[posterior]` table's `out` by default). Exit 0 with the
//! report written, whether or not the targets were met (the report and the
//! warnings say which); 1 when it cannot run.

use super::CliError;
use crate::posterior::experiment::posterior_experiment;
use crate::posterior::settings::posterior_settings;
use crate::posterior::PosteriorError;
use crate::report::posterior::write_posterior_report;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct PosteriorArgs {
    /// The experiment file (its [posterior] table, or the defaults)
    pub experiment: PathBuf,
    /// Report folder (default: the [posterior] table's `out`, or the fit's `out` + `-posterior`)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Extend the run in blocks until every input has this ESS and R̂ ≤ 1.01 (up to max_steps)
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub until_ess: Option<u64>,
    /// Seed of the start ball and the moves (default: the table's `seed`, or 1)
    #[arg(long)]
    pub seed: Option<u64>,
}

impl From<PosteriorError> for CliError {
    fn from(e: PosteriorError) -> Self {
        match e {
            PosteriorError::Calibration(e) => e.into(),
            PosteriorError::Io(e) => CliError::Io(e),
            other => CliError::Input(other.to_string()),
        }
    }
}

pub fn run(a: &PosteriorArgs) -> Result<bool, CliError> {
    let exp = super::read_experiment(&a.experiment)?;
    let mut settings = posterior_settings(&exp)?;
    if let Some(n) = a.until_ess {
        settings.until_ess = Some(n as usize);
    }
    if let Some(s) = a.seed {
        settings.seed = s;
    }
    let out = a.out.clone().unwrap_or_else(|| settings.out.clone());
    let _lock = super::owners::claim_out(&exp.file, "posterior", &out, None)?;
    let held: Vec<String> = [exp.fixed.as_ref(), Some(&exp.campaign), Some(&exp.file)]
        .into_iter()
        .flatten()
        .filter(|input| crate::io::is_inside(input, &out))
        .map(|input| input.display().to_string())
        .collect();
    if !held.is_empty() {
        return Err(CliError::Input(format!(
            "{}: the posterior's folder {} holds its input(s) {}: choose a folder of its own",
            exp.file.display(),
            out.display(),
            held.join(", ")
        )));
    }
    // what the draws are keyed by, hashed before sampling (an input edited during the
    // run leaves a key that no longer matches it)
    let camps = crate::calibrate::fit::load_campaigns(&exp)?;
    let inputs = crate::report::provenance::input_hashes(&exp, &camps, "posterior")?;
    drop(camps);
    let started = std::time::Instant::now();
    let sets = if exp
        .parameters
        .iter()
        .any(|p| p.vary && p.scope == crate::parameters::Scope::Shared)
    {
        1
    } else {
        exp.tires.as_ref().map_or(0, Vec::len) as u64
    };
    let bar = super::progress::Progress::new(
        format!("posterior {}", exp.name),
        sets * settings.steps as u64,
    );
    let finished = std::sync::Mutex::new(Vec::<(String, usize)>::new());
    let progress = |set: &str, stage: &str| bar.stage(&format!("{set}: {stage}"));
    let steps = |set: &str, n: usize| {
        let mut f = finished.lock().expect("not poisoned");
        match f.iter_mut().find(|(s, _)| s == set) {
            Some(e) => e.1 = n,
            None => f.push((set.to_string(), n)),
        }
        bar.set(f.iter().map(|e| e.1 as u64).sum());
    };
    let post = posterior_experiment(&exp, &settings, &progress, &steps);
    bar.finish();
    let post = post?;
    let written = write_posterior_report(&post, &inputs, &out)?;
    // The fit's verdict first: a posterior of a fit that does not describe its data
    // is never printed without it.
    for t in &post.fit.tires {
        for w in crate::calibrate::quality::warnings(t) {
            println!("warning: the fit of tire {}: {w}", t.tire);
        }
    }
    eprintln!(
        "posterior {}: {} in {:.2} s on {} thread(s); wrote {} files to {}",
        exp.name,
        {
            // each sampled set: a tire, or the joint vector of a fit with shared inputs
            let tires = post.groups.iter().filter(|g| g.name != "shared").count();
            let joint = post.groups.len() > tires;
            match (tires, joint) {
                (0, _) => "the joint vector".to_string(),
                (1, false) => "1 tire".to_string(),
                (n, false) => format!("{n} tires"),
                (n, true) => format!("{n} tire(s) and the joint vector"),
            }
        },
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        written.len(),
        out.display()
    );
    for g in &post.groups {
        let s = &g.sampled;
        println!(
            "{} {}: {} ({} walkers × {} steps, acceptance {:.3})",
            if g.name == "shared" { "joint" } else { "tire" },
            g.name,
            s.convergence.name(),
            s.chains.walkers,
            s.chains.steps_run,
            s.chains.acceptance_fraction()
        );
        for (name, q) in g.names.iter().zip(&s.params) {
            println!(
                "  {name:<8} median {:<12.5e} 95 % [{:.5e}, {:.5e}]  ESS {:>6.0}  R̂ {:.4}",
                q.median, q.q025, q.q975, q.ess, q.rhat
            );
        }
        if let Some(n) = &s.noise_scale {
            println!(
                "  noise scale s = {} (95 % [{}, {}]): the data's σ × s",
                crate::format::sig(n.median),
                crate::format::sig(n.q025),
                crate::format::sig(n.q975)
            );
        }
        for w in &s.warnings {
            println!("  warning: {w}");
        }
    }
    Ok(true)
}
