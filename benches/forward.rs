//! The forward model's speed (criterion). The calibration calls it thousands of
//! times, so the figure that matters is one whole evaluation, map to μ_total, on a
//! realistic wet map: 44 × 52 sensels, about 370 contact cells, ~70 % of them wet.
//! The historical figures are the plane-source reading (docs/model.md §3) at 5 m/s;
//! the `*_point_source*` ones are the paper's reading (§3b, the default) at the rig's
//! 0.06 m/s, 10 % braking on −1 °C ice, where it melts part of the patch (Table 2).

use atiim::model::contact::{ContactPatch, PressureMap};
use atiim::model::film_ode::OdeSettings;
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::{ModelParams, Operation};
use atiim::model::materials::{IceWater, Rubber};
use atiim::model::pipeline::{evaluate, friction_stage, friction_stage_gradient, ThermalStage};
use atiim::model::variant::{ThermalReading, Variant};
use atiim::synth::patch::{synthetic_map, PatchSpec};
use criterion::measurement::WallTime;
use criterion::{black_box, criterion_group, criterion_main, BenchmarkGroup, Criterion};

/// Tire B's inputs (Table 1), under the plane-source reading.
fn params() -> ModelParams {
    ModelParams {
        // Table 1, tire B
        rubber: Rubber {
            density: 1103.0,
            conductivity: 0.3,
            specific_heat: 1871.0,
            youngs_modulus: 3.3783e6,
            poisson: 0.5,
        },
        ice: IceWater::default(),
        f: 0.1,
        d: 2e-3,
        gradz: 0.35,
        l: 6.5e-6,
        mu_s: 0.1,
        beta: 1.0,
        k_t: atiim::model::inputs::defaults::K_T,
        f_rr: atiim::model::inputs::defaults::F_RR,
        variant: Variant {
            thermal: ThermalReading::PlaneSource,
            ..Variant::default()
        },
    }
}

/// The forward model's benchmarks, in one group `forward`: the whole evaluation,
/// its stages, the paper's point-source reading at the rig, and the film ODE.
fn forward(c: &mut Criterion) {
    let map = synthetic_map(&PatchSpec {
        noise_rel: 0.03,
        threshold: 3e3,
        seed: 7,
        ..PatchSpec::clean(4000.0, 144.8e3, 0.08)
    });
    let p = params();
    // 5 m/s at 9 % slip on −1 °C ice: the spec's wet example.
    let wet_op = Operation::from_celsius(5.0, 0.09, -1.0);
    let rig_op = Operation::from_celsius(0.06, 0.09, -1.0);
    let patch = ContactPatch::new(&map, 0.0).unwrap();
    let o = evaluate(&patch, &wet_op, &p, &FilmSolver::Approx).unwrap();
    eprintln!(
        "bench map: {} × {}, {} contact cells, {} wet ({:.1} %), regimes {:?}, μ_total {:.4}",
        map.rows,
        map.cols,
        o.n_contact,
        o.n_wet,
        100.0 * o.wet_fraction,
        o.regime_counts,
        o.mu_total
    );
    let mut g = c.benchmark_group("forward");
    bench_evaluate(&mut g, &map, &patch, &wet_op, &rig_op, &p);
    bench_stages(&mut g, &patch, &wet_op, &p);
    bench_point_source(&mut g, &map, &patch, &p);
    bench_ode(&mut g, &patch, &wet_op, &p);
    g.finish();
}

/// Whole evaluations, map or patch to μ_total (wet at 5 m/s, dry at the rig), and
/// the contact patch alone.
fn bench_evaluate(
    g: &mut BenchmarkGroup<'_, WallTime>,
    map: &PressureMap,
    patch: &ContactPatch,
    wet_op: &Operation,
    rig_op: &Operation,
    p: &ModelParams,
) {
    g.bench_function("map_to_mu_total_wet", |b| {
        b.iter(|| {
            let patch = ContactPatch::new(black_box(map), 0.0).unwrap();
            evaluate(&patch, black_box(wet_op), black_box(p), &FilmSolver::Approx)
                .unwrap()
                .mu_total
        })
    });
    g.bench_function("patch_to_mu_total_wet", |b| {
        b.iter(|| {
            evaluate(
                black_box(patch),
                black_box(wet_op),
                black_box(p),
                &FilmSolver::Approx,
            )
            .unwrap()
            .mu_total
        })
    });
    g.bench_function("patch_to_mu_total_dry_rig", |b| {
        b.iter(|| {
            evaluate(
                black_box(patch),
                black_box(rig_op),
                black_box(p),
                &FilmSolver::Approx,
            )
            .unwrap()
            .mu_total
        })
    });
    g.bench_function("contact_patch_only", |b| {
        b.iter(|| ContactPatch::new(black_box(map), 0.0).unwrap().cells.len())
    });
}

/// The stages of one wet evaluation: the thermal stage, then film and friction on
/// the cached thermal stage, without and with the exact derivatives.
fn bench_stages(
    g: &mut BenchmarkGroup<'_, WallTime>,
    patch: &ContactPatch,
    wet_op: &Operation,
    p: &ModelParams,
) {
    let thermal = ThermalStage::new(patch, wet_op, p).unwrap();
    g.bench_function("thermal_stage_only", |b| {
        b.iter(|| {
            ThermalStage::new(black_box(patch), black_box(wet_op), black_box(p))
                .unwrap()
                .field
                .wet
                .len()
        })
    });
    g.bench_function("film_and_friction_cached_thermal", |b| {
        b.iter(|| {
            friction_stage(
                black_box(patch),
                black_box(&thermal),
                black_box(p),
                &FilmSolver::Approx,
                None,
            )
            .unwrap()
            .mu_total
        })
    });
    // The calibration's Jacobian pass: the same stage with the exact derivatives
    // along ln f, ln ∇z, ln l, ln E* (and ln d).
    g.bench_function("film_and_friction_with_gradient_cached_thermal", |b| {
        b.iter(|| {
            friction_stage_gradient(
                black_box(patch),
                black_box(&thermal),
                black_box(p),
                &FilmSolver::Approx,
            )
            .unwrap()
            .0
            .mu_total
        })
    });
}

/// The paper's reading at the rig (0.06 m/s, 10 % braking): no column sums, one
/// scaling per cell; beside it the plane-source thermal stage at the same point.
fn bench_point_source(
    g: &mut BenchmarkGroup<'_, WallTime>,
    map: &PressureMap,
    patch: &ContactPatch,
    p: &ModelParams,
) {
    let point = ModelParams {
        variant: Variant::default(),
        ..*p
    };
    let brake_op = Operation::from_celsius(0.06, -0.1, -1.0);
    let o = evaluate(patch, &brake_op, &point, &FilmSolver::Approx).unwrap();
    eprintln!(
        "point source at the rig: {} wet of {} ({:.1} %), regimes {:?}, μ_total {:.4}",
        o.n_wet,
        o.n_contact,
        100.0 * o.wet_fraction,
        o.regime_counts,
        o.mu_total
    );
    g.bench_function("thermal_stage_only_point_source", |b| {
        b.iter(|| {
            ThermalStage::new(black_box(patch), black_box(&brake_op), black_box(&point))
                .unwrap()
                .field
                .wet
                .len()
        })
    });
    g.bench_function("thermal_stage_only_plane_source_rig", |b| {
        b.iter(|| {
            ThermalStage::new(black_box(patch), black_box(&brake_op), black_box(p))
                .unwrap()
                .field
                .wet
                .len()
        })
    });
    g.bench_function("map_to_mu_total_point_source_rig", |b| {
        b.iter(|| {
            let patch = ContactPatch::new(black_box(map), 0.0).unwrap();
            evaluate(
                &patch,
                black_box(&brake_op),
                black_box(&point),
                &FilmSolver::Approx,
            )
            .unwrap()
            .mu_total
        })
    });
}

/// The wet evaluation with the film ODE (10 samples: it is slow).
fn bench_ode(
    g: &mut BenchmarkGroup<'_, WallTime>,
    patch: &ContactPatch,
    wet_op: &Operation,
    p: &ModelParams,
) {
    g.sample_size(10);
    g.bench_function("patch_to_mu_total_wet_ode", |b| {
        b.iter(|| {
            evaluate(
                black_box(patch),
                wet_op,
                p,
                &FilmSolver::Ode(OdeSettings::default()),
            )
            .unwrap()
            .mu_total
        })
    });
}

/// `atiim simulate`'s whole library path ([`atiim::simulate::run`]: inputs resolved
/// through the layers, the compound's spline at the tread temperature, the model,
/// the typed record) on the shipped map at the rig: the per-call figure the Python
/// module's `atiim.simulate` loop is measured against (python/benches/).
fn simulate_run(c: &mut Criterion) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let map_path = root.join("datasets/maps/synthetic-4kN-144kPa-s010.csv");
    let export = atiim::io::tekscan::read(&map_path).unwrap();
    let map = export
        .pressure_map(atiim::io::tekscan::FrameChoice::Mean, &map_path)
        .unwrap();
    let compounds_path = root.join("datasets/materials/compounds.toml");
    let compounds = atiim::io::compounds::read(&compounds_path).unwrap();
    let tc = compounds.tire("B", &compounds_path).unwrap();
    let req = atiim::simulate::Request {
        tire: "B",
        speed_mps: 0.06,
        slip: -0.1,
        ice_temp_c: -1.0,
        tire_temp_c: None,
        threshold_pa: 0.0,
        given: [
            (atiim::model::inputs::Param::F, 2.6e-3),
            (atiim::model::inputs::Param::D, 7.5e-3),
        ]
        .into_iter()
        .collect(),
        params: None,
        variant: Variant::default(),
        film: FilmSolver::Approx,
        fields: false,
        context: "bench".into(),
    };
    c.bench_function("simulate_run_shipped_map_rig", |b| {
        b.iter(|| {
            atiim::simulate::run(black_box(&map), tc, black_box(&req), Vec::new())
                .unwrap()
                .record
                .mu_total
        })
    });
}

criterion_group!(benches, forward, simulate_run);
criterion_main!(benches);
