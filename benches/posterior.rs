//! The posterior's speed (criterion): the whole `outdoor` posterior as
//! `experiments/outdoor.toml` ships its [posterior] table (the fit without the
//! report-only profiles, then every tire sampled until ESS ≥ 400 and R̂ ≤ 1.01),
//! run once with each tire's time, steps, ESS and R̂ printed; criterion then times
//! a 20-step block of tire B's ensemble (the unit the run is made of).

use atiim::calibrate::experiment;
use atiim::calibrate::fit::{build_problem, load_campaigns};
use atiim::posterior::experiment::posterior_experiment;
use atiim::posterior::run::Target;
use atiim::posterior::settings::{posterior_settings, ENSEMBLES};
use atiim::posterior::{Ensemble, EnsembleSettings};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/outdoor.toml");
    let mut e = experiment::read(&path).unwrap();
    e.fit.profiles = false;
    let settings = posterior_settings(&e).unwrap();
    let marks: Mutex<Vec<(String, String, Instant)>> = Mutex::new(Vec::new());
    let started = Instant::now();
    let cpu = || {
        // user + system time of this process, from /proc (Linux), s
        std::fs::read_to_string("/proc/self/stat")
            .ok()
            .and_then(|s| {
                let f: Vec<&str> = s.rsplit(')').next()?.split_whitespace().collect();
                Some((f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / 100.0)
            })
            .unwrap_or(f64::NAN)
    };
    let cpu0 = cpu();
    let post = posterior_experiment(
        &e,
        &settings,
        &|set, stage| {
            marks
                .lock()
                .unwrap()
                .push((set.to_string(), stage.to_string(), Instant::now()))
        },
        &|_, _| {},
    )
    .unwrap();
    let total = started.elapsed().as_secs_f64();
    let cpu_total = cpu() - cpu0;
    let marks = marks.into_inner().unwrap();
    let at = |set: &str, stage: &str| {
        marks
            .iter()
            .find(|m| m.0 == set && m.1 == stage)
            .map(|m| m.2)
    };
    eprintln!(
        "outdoor posterior: {total:.1} s wall, {cpu_total:.1} s CPU, {} threads (fit and sampling)",
        rayon::current_num_threads()
    );
    for g in &post.groups {
        let s = &g.sampled;
        let secs = match (at(&g.name, "sampling"), at(&g.name, "sampled")) {
            (Some(a), Some(b)) => (b - a).as_secs_f64(),
            _ => f64::NAN,
        };
        eprintln!(
            "tire {}: {} in {secs:.1} s: {} walkers × {} steps, acceptance {:.3}",
            g.name,
            s.convergence.name(),
            s.chains.walkers,
            s.chains.steps_run,
            s.chains.acceptance_fraction()
        );
        for (n, q) in g.names.iter().zip(&s.params) {
            eprintln!(
                "  {n:<6} ESS {:>6.0}  R̂ {:.4}  τ {:>5.1} steps",
                q.ess, q.rhat, q.tau
            );
        }
    }
    // One 20-step block of tire B's ensemble, from the walkers' end state.
    let camps = load_campaigns(&e).unwrap();
    let built = build_problem(&e, &camps, "B", None, &e.film).unwrap();
    let b = post.groups.iter().find(|g| g.name == "B").unwrap();
    let target = Target::new(&built.problem, &built.problem.free, e.fit.loss);
    let w = b.sampled.chains.walkers;
    let last = b.sampled.chains.steps - 1;
    let start: Vec<Vec<f64>> = (0..w)
        .map(|k| b.sampled.chains.at(last, k).to_vec())
        .collect();
    let es = EnsembleSettings {
        walkers: w,
        steps: 20,
        seed: 1,
        ensembles: ENSEMBLES,
        ..EnsembleSettings::default()
    };
    let mut g = c.benchmark_group("posterior");
    g.sample_size(10);
    g.bench_function("outdoor_B_20_steps", |bch| {
        bch.iter(|| {
            let mut ens = Ensemble::new(&target, &start, &es, 1).unwrap();
            ens.advance(&target, 20, &|_| {});
            ens.chains.accepted
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
