//! Sobol indices for 6 inputs with 4096 base samples — 4096 × (6 + 2) = 32 768 model
//! runs — on one map (test B-road-v5-br100 of `outdoor`, wet contact), including the
//! index estimation with 100 bootstrap resamples (criterion).

use atiim::calibrate::experiment;
use atiim::model::inputs::Param;
use atiim::sensitivity::settings::{Range, SensitivityInput, SensitivitySettings, SobolInterval};
use atiim::sensitivity::{sobol, sobol_rows, studies_with};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let mut e = experiment::read(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/compound-sensitivity.toml"),
    )
    .unwrap();
    e.tires = Some(vec!["B".into()]);
    let mut spec = SensitivitySettings::read(&e).unwrap().unwrap();
    spec.tires = Some(vec!["B".into()]);
    spec.tests = Some(vec!["B-road-v5-br100".into()]);
    spec.samples = 4096;
    // One design with the bootstrap, as this bench has always measured.
    spec.interval = SobolInterval::Bootstrap;
    spec.replicates = 1;
    spec.bootstrap = 100;
    spec.inputs = [
        Param::YoungsModulus,
        Param::SpecificHeat,
        Param::D,
        Param::F,
        Param::Gradz,
        Param::L,
    ]
    .into_iter()
    .map(|param| SensitivityInput {
        param,
        range: Range::Relative(0.7, 1.3),
        log: false,
    })
    .collect();
    let (st, spec) = studies_with(&e, spec).unwrap();
    let s = &st[0];
    let rows = sobol::n_rows(spec.samples, s.inputs.len());
    eprintln!(
        "sobol bench: {} inputs, N = {}, {rows} model runs, {} threads",
        s.inputs.len(),
        spec.samples,
        rayon::current_num_threads()
    );
    let mut g = c.benchmark_group("sensitivity");
    g.sample_size(10);
    g.bench_function("sobol_6_inputs_4096_samples_one_map", |b| {
        b.iter(|| {
            let y = sobol_rows(s, &spec, 0..rows, &Default::default());
            let col: Vec<f64> = y.iter().map(|r| r[0]).collect();
            sobol::indices(&col, spec.samples, s.inputs.len(), spec.bootstrap, 1).first[0]
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
