//! The film kernel of the hot path (`FilmKernel`: powers of κ and P written out,
//! tabulated regime-3 starts, passes over chunks of cells) against the reference
//! closed form it replaces (`FilmContext::at`, `ClosedForm`, `mean_friction`,
//! `mean_friction_gradient`, each cell on its own with the series-started
//! inversion): the same μ per cell, regimes, film heights, μ_total and exact
//! derivatives, to 1e-9 relative, on the forward bench's map and on operations and
//! inputs that put wet cells in each of the three film regimes.

use atiim::model::contact::ContactPatch;
use atiim::model::film::{chi_quasi_static, chi_quasi_static_fast, FilmContext, FilmKernel};
use atiim::model::friction::{wet_cell, wet_cell_gradient, FilmSolver};
use atiim::model::inputs::{ModelParams, Operation};
use atiim::model::materials::{IceWater, Rubber};
use atiim::model::pipeline::{
    evaluate_fields, friction_stage, friction_stage_gradient, ThermalStage,
};
use atiim::model::variant::{ThermalReading, Variant};
use atiim::synth::patch::{synthetic_map, PatchSpec};

/// The agreement asked of the kernel: the two differ only by rounding (the algebra
/// rearranged, the regime-3 root from another start), far below this.
const RTOL: f64 = 1e-9;

/// The forward bench's inputs (Table 1, tire B) with f, ∇z and l as given.
fn params(f: f64, gradz: f64, l: f64) -> ModelParams {
    let (density, conductivity, specific_heat) = (1103.0, 0.3, 1871.0);
    let (youngs_modulus, poisson) = (3.3783e6, 0.5);
    let rubber = Rubber {
        density,
        conductivity,
        specific_heat,
        youngs_modulus,
        poisson,
    };
    let (d, mu_s, beta) = (2e-3, 0.1, 1.0);
    let ice = IceWater::default();
    ModelParams {
        rubber,
        ice,
        f,
        d,
        gradz,
        l,
        mu_s,
        beta,
        k_t: atiim::model::inputs::defaults::K_T,
        f_rr: atiim::model::inputs::defaults::F_RR,
        // The film kernel sits on the thermal stage's wet set whichever reading made
        // it; the cases here were chosen on the plane source's (docs/model.md §3).
        variant: Variant {
            thermal: ThermalReading::PlaneSource,
            ..Variant::default()
        },
    }
}

fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= RTOL * scale
}

/// Checks one case cell by cell and as a whole; returns its regime counts.
fn check(map_seed: u64, slip: f64, op: &Operation, p: &ModelParams) -> [usize; 3] {
    let map = synthetic_map(&PatchSpec {
        noise_rel: 0.03,
        threshold: 3e3,
        seed: map_seed,
        ..PatchSpec::clean(4000.0, 144.8e3, slip)
    });
    let patch = ContactPatch::new(&map, 0.0).unwrap();
    let th = ThermalStage::new(&patch, op, p).unwrap();
    let kin = th.kinematics;
    let ctx = FilmContext::new(
        kin.v_s,
        kin.dt_melt,
        p.rubber.reduced_modulus(),
        p.gradz,
        p.l,
        p.f,
        &p.ice,
    );
    let kernel = FilmKernel::new(&ctx);
    let (o, fields) = evaluate_fields(&patch, op, p, &FilmSolver::Approx).unwrap();
    let mut counts = [0usize; 3];
    let (mut sum_ref, mut grad_ref) = (0.0, [0.0; 4]);
    for (&idx, site) in th.field.wet.iter().zip(&th.sites) {
        let cell = &patch.cells[idx];
        let x_a = cell.steps as f64 * patch.dx;
        let want = wet_cell(
            &ctx,
            cell.pressure,
            x_a,
            x_a + patch.dx,
            &FilmSolver::Approx,
            true,
        )
        .unwrap();
        let got = kernel.cell(site);
        assert!(
            close(got.mu, want.mu, want.mu),
            "μ {} vs {}",
            got.mu,
            want.mu
        );
        assert_eq!(got.regime, want.regime, "cell {idx}");
        assert!(close(got.i_m, want.i_m, want.i_m));
        let h = kernel.height(site);
        assert!(close(h, want.h, want.h), "h {h} vs {}", want.h);
        let at = cell.row * patch.cols + cell.col;
        assert_eq!(
            fields.mu_visc[at],
            Some(got.mu),
            "fields carry the kernel's μ"
        );
        let (_, g) = kernel.cell_gradient(site);
        let (_, g_ref) = wet_cell_gradient(&ctx, cell.pressure, x_a, x_a + patch.dx);
        let norm = g_ref.iter().map(|v| v * v).sum::<f64>().sqrt();
        for k in 0..4 {
            assert!(
                close(g[k], g_ref[k], norm),
                "∂μ/∂θ_{k}: {} vs {}",
                g[k],
                g_ref[k]
            );
            grad_ref[k] += g_ref[k];
        }
        sum_ref += want.mu;
        counts[want.regime as usize - 1] += 1;
    }
    // The whole stage: μ_total as the reference cells average it (Eq. 27), and the
    // summed gradient.
    let n = patch.cells.len() as f64;
    let n_wet = th.field.wet.len() as f64;
    let mu_dry = o.mu_dry.unwrap_or(0.0);
    let want_total = sum_ref / n + (1.0 - n_wet / n) * mu_dry;
    let fast = friction_stage(&patch, &th, p, &FilmSolver::Approx, None).unwrap();
    assert!(
        close(fast.mu_total, want_total, want_total),
        "{} vs {want_total}",
        fast.mu_total
    );
    assert!(close(o.mu_total, fast.mu_total, fast.mu_total));
    assert_eq!(fast.regime_counts, counts);
    let (with_grad, g) = friction_stage_gradient(&patch, &th, p, &FilmSolver::Approx).unwrap();
    let g = g.unwrap();
    assert_eq!(
        with_grad.mu_total, fast.mu_total,
        "one kernel, with or without gradient"
    );
    let norm = grad_ref.iter().map(|v| v * v).sum::<f64>().sqrt() / n;
    for (k, (a, b)) in g.film.iter().zip(&grad_ref).enumerate() {
        assert!(close(*a, b / n, norm), "stage ∂μ/∂θ_{k}");
    }
    counts
}

#[test]
fn kernel_equals_the_reference_closed_form_on_the_bench_map() {
    // The forward bench: 5 m/s at 9 % slip on −1 °C ice, 259 wet cells, all regime 3.
    let counts = check(
        7,
        0.08,
        &Operation::from_celsius(5.0, 0.09, -1.0),
        &params(0.1, 0.35, 6.5e-6),
    );
    assert_eq!(counts, [0, 0, 259]);
}

#[test]
fn kernel_equals_the_reference_in_every_film_regime() {
    // A large f puts cells on the floor, long contacts (large l/∇z) in the linear
    // regime; each column's first wet cell spans two regimes (its leading end on the
    // floor), the others are quasi-static.
    let mut seen = [0usize; 3];
    for (v, s, t, f, gradz, l) in [
        (5.0, 0.09, -1.0, 0.1, 0.35, 6.5e-6),
        (2.0, 0.2, -0.5, 1.0, 0.2, 2e-6),
        (1.0, 0.3, -0.3, 3.0, 0.5, 20e-6),
        (3.0, 0.15, -0.2, 20.0, 0.35, 6.5e-6),
        (0.5, 0.5, -0.1, 0.3, 1.0, 1e-6),
        (0.5, 0.5, -0.05, 0.01, 0.35, 6.5e-6),
        (5.0, 0.09, -1.0, 0.1, 0.1, 100e-6),
        (5.0, 0.09, -1.0, 0.05, 0.2, 50e-6),
    ] {
        for seed in [7, 11] {
            let c = check(
                seed,
                s,
                &Operation::from_celsius(v, s, t),
                &params(f, gradz, l),
            );
            for k in 0..3 {
                seen[k] += c[k];
            }
        }
    }
    assert!(seen.iter().all(|&c| c > 0), "every regime met: {seen:?}");
}

#[test]
fn tabulated_inversion_equals_the_series_started_one() {
    // Over the table's range and beyond, on a log grid: both are Halley's root to
    // rounding, so within a few ulps.
    let mut xi = 1e-5;
    while xi < 1e8 {
        let (a, b) = (chi_quasi_static_fast(xi), chi_quasi_static(xi));
        assert!(
            (a - b).abs() <= 4.0 * f64::EPSILON * b,
            "ξ = {xi}: {a} vs {b}"
        );
        xi *= 1.0137;
    }
    assert_eq!(chi_quasi_static_fast(0.0), 0.0);
}
