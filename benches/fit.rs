//! The calibration's speed (criterion): the three-tire fit of the `outdoor`
//! campaign as `experiments/outdoor.toml` ships it (8 starts per tire, all four
//! inputs free), without the profile likelihoods, which are report-only.

use atiim::calibrate::experiment;
use atiim::calibrate::fit::fit_experiment;
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn fit(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/outdoor.toml");
    let mut e = experiment::read(&path).unwrap();
    e.fit.profiles = false;
    let f = fit_experiment(&e, &|_, _| {}).unwrap();
    let evals: u64 = f
        .tires
        .iter()
        .flat_map(|t| t.runs.iter())
        .map(|r| r.evaluations)
        .sum();
    let jacs: u64 = f
        .tires
        .iter()
        .flat_map(|t| t.runs.iter())
        .map(|r| r.jacobians)
        .sum();
    let tests: usize = f
        .tires
        .iter()
        .map(|t| {
            t.residuals
                .iter()
                .filter(|r| r.quantity == atiim::calibrate::fit::Observed::Force)
                .count()
        })
        .sum();
    eprintln!(
        "outdoor fit: {} tires, {tests} force tests, {evals} residual evaluations and {jacs} Jacobians over all starts, {} threads",
        f.tires.len(),
        rayon::current_num_threads()
    );
    let mut g = c.benchmark_group("fit");
    g.sample_size(10);
    g.bench_function("outdoor_three_tires", |b| {
        b.iter(|| fit_experiment(&e, &|_, _| {}).unwrap().tires.len())
    });
    g.finish();
}

criterion_group!(benches, fit);
criterion_main!(benches);
