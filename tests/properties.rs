//! Properties that hold for every map and input (proptest), docs/model.md §3–7.

use atiim::model::contact::{ContactPatch, PressureMap};
use atiim::model::film::kappa;
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::{ModelParams, Operation};
use atiim::model::materials::{IceWater, Rubber};
use atiim::model::pipeline::{evaluate, evaluate_fields};
use atiim::model::thermal::{thermal_field, HeatSource};
use atiim::model::variant::ThermalReading;
use proptest::prelude::*;

/// Maps of 1–12 rows × 1–8 columns at 8.4 mm, pressures 0 (gap) or 20–600 kPa, at
/// least one contact cell.
fn maps() -> impl Strategy<Value = PressureMap> {
    (1usize..12, 1usize..8).prop_flat_map(|(rows, cols)| {
        prop::collection::vec(prop_oneof![1 => Just(0.0), 3 => 2e4f64..6e5], rows * cols)
            .prop_filter("needs a contact cell", |v| v.iter().any(|p| *p > 0.0))
            .prop_map(move |pressure| PressureMap {
                rows,
                cols,
                dx: 8.4e-3,
                dy: 8.4e-3,
                pressure,
            })
    })
}

fn params() -> impl Strategy<Value = ModelParams> {
    (
        1e-3f64..1.0,
        1e-4f64..1e-2,
        0.1f64..1.0,
        1e-6f64..3e-5,
        0.02f64..0.3,
        0.1f64..1.0,
        2e6f64..1e7,
    )
        .prop_map(|(f, d, gradz, l, mu_s, beta, e)| ModelParams {
            rubber: Rubber {
                density: 1100.0,
                conductivity: 0.3,
                specific_heat: 2000.0,
                youngs_modulus: e,
                poisson: 0.5,
            },
            ice: IceWater::default(),
            f,
            d,
            gradz,
            l,
            mu_s,
            beta,
            k_t: atiim::model::inputs::defaults::K_T,
            f_rr: atiim::model::inputs::defaults::F_RR,
            variant: Default::default(),
        })
}

fn operations() -> impl Strategy<Value = Operation> {
    (0.05f64..10.0, -0.5f64..0.5, -10.0f64..-0.05)
        .prop_map(|(v, s, t)| Operation::from_celsius(v, s, t))
}

/// Swaps the columns of a map by a permutation given as a rotation.
fn rotate_columns(m: &PressureMap, by: usize) -> PressureMap {
    let mut pressure = vec![0.0; m.pressure.len()];
    for i in 0..m.rows {
        for j in 0..m.cols {
            pressure[i * m.cols + (j + by) % m.cols] = m.at(i, j);
        }
    }
    PressureMap { pressure, ..*m }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn kappa_is_a_fraction(p in 1.0f64..1.3e6, e in 1.5e6f64..1e8, g in 0.1f64..2.0) {
        // Eq. 12 for P ≥ 0: 0 ≤ κ < 1. Ranges: up to the 3150 sensor's 1.24 MPa
        // saturation, E* of tread rubbers, ∇z ≥ 0.1; there 3.325 P/(E* ∇z) < 29, so
        // 1 − e^(−x) stays below 1 in double precision (it rounds to 1 past x ≈ 36.7).
        let k = kappa(p, e, g);
        prop_assert!((0.0..1.0).contains(&k), "κ = {k}");
    }

    #[test]
    fn friction_is_nonnegative_and_wet_fraction_a_fraction(m in maps(), p in params(), op in operations()) {
        let patch = ContactPatch::new(&m, 0.0).unwrap();
        let (o, fields) = evaluate_fields(&patch, &op, &p, &FilmSolver::Approx).unwrap();
        prop_assert!((0.0..=1.0).contains(&o.wet_fraction));
        prop_assert!(o.mu_total >= 0.0 && o.mu_total.is_finite());
        for mu in [o.mu_visc, o.mu_dry].into_iter().flatten() {
            prop_assert!(mu >= 0.0 && mu.is_finite());
        }
        for mu in fields.mu_visc.iter().flatten() {
            prop_assert!(*mu >= 0.0 && mu.is_finite(), "cell μ = {mu}");
        }
    }

    #[test]
    fn averages_do_not_depend_on_column_order(m in maps(), p in params(), op in operations(), by in 0usize..8) {
        // Columns are independent (no lateral conduction) and averages are plain
        // means: a column permutation changes only the summation order (1e-12 rel).
        let a = evaluate(&ContactPatch::new(&m, 0.0).unwrap(), &op, &p, &FilmSolver::Approx).unwrap();
        let r = rotate_columns(&m, by % m.cols);
        let b = evaluate(&ContactPatch::new(&r, 0.0).unwrap(), &op, &p, &FilmSolver::Approx).unwrap();
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1e-300);
        prop_assert_eq!(a.n_wet, b.n_wet);
        prop_assert!(close(a.mu_total, b.mu_total), "{} vs {}", a.mu_total, b.mu_total);
        prop_assert!(close(a.dt_mean, b.dt_mean));
        if let (Some(x), Some(y)) = (a.mu_visc, b.mu_visc) { prop_assert!(close(x, y)); }
        if let (Some(x), Some(y)) = (a.mu_dry, b.mu_dry) { prop_assert!(close(x, y)); }
    }

    #[test]
    fn temperature_rise_is_linear_in_mu_s_beta_and_v_s(m in maps(), k in 0.1f64..10.0, point in any::<bool>()) {
        // docs/model.md §3, §3b: under either reading ΔT ∝ β μ_s v_s, each separately
        // (V_t held fixed): scaling one by k scales every cell's ΔT by k (1e-12 relative).
        let patch = ContactPatch::new(&m, 0.0).unwrap();
        let base = HeatSource { reading: reading(point), ..heat() };
        let f0 = thermal_field(&patch, &base, 1.0);
        for scaled in [
            HeatSource { mu_s: base.mu_s * k, ..base },
            HeatSource { beta: base.beta * k, ..base },
            HeatSource { v_s: base.v_s * k, ..base },
        ] {
            let f1 = thermal_field(&patch, &scaled, 1.0);
            for (a, b) in f0.dt.iter().zip(&f1.dt) {
                prop_assert!((b - k * a).abs() <= 1e-12 * (k * a).abs().max(1e-300));
            }
        }
    }

    #[test]
    fn point_source_rise_scales_as_sqrt_rho_c_over_k_three_halves(
        m in maps(), a in 0.3f64..3.0, b in 0.3f64..3.0, c in 0.3f64..3.0,
    ) {
        // docs/model.md §3b: ΔT = β μ_s p v_s ΔA /(ρ_r c_r (4π α_r)^{3/2} √t_j) with
        // α_r = k_r/(ρ_r c_r), so ΔT ∝ √(ρ_r c_r)/k_r^{3/2}: ρ_r c_r × a·b and k_r × c
        // scale every cell's rise by √(ab)/c^{3/2} (1e-12 relative).
        let patch = ContactPatch::new(&m, 0.0).unwrap();
        let base = HeatSource { reading: ThermalReading::PointSource, ..heat() };
        let scaled = HeatSource {
            heat_capacity: base.heat_capacity * a * b,
            conductivity: base.conductivity * c,
            ..base
        };
        let k = (a * b).sqrt() / c.powf(1.5);
        let (f0, f1) = (thermal_field(&patch, &base, 1.0), thermal_field(&patch, &scaled, 1.0));
        for (x, y) in f0.dt.iter().zip(&f1.dt) {
            prop_assert!((y - k * x).abs() <= 1e-12 * (k * x).abs());
        }
        // The plane source goes the other way in ρ_r c_r: ΔT ∝ 1/√(k_r ρ_r c_r) (§3).
        let plane = HeatSource { reading: ThermalReading::PlaneSource, ..base };
        let plane_scaled = HeatSource { reading: ThermalReading::PlaneSource, ..scaled };
        let k_plane = 1.0 / (a * b * c).sqrt();
        let (g0, g1) = (thermal_field(&patch, &plane, 1.0), thermal_field(&patch, &plane_scaled, 1.0));
        for (x, y) in g0.dt.iter().zip(&g1.dt) {
            prop_assert!((y - k_plane * x).abs() <= 1e-12 * (k_plane * x).abs());
        }
    }

    #[test]
    fn point_source_rise_scales_as_one_over_sqrt_t_j(m in maps(), k in 0.1f64..10.0, extra in 1usize..6) {
        // docs/model.md §3b: t_j = n_j Δx / V_t and ΔT ∝ 1/√t_j. V_t × k (v_s held)
        // shortens t_j by k: ΔT × √k (1e-12 relative). And a column of uniform pressure
        // lengthened from n to n + extra contact cells has t_j × (n + extra)/n: each
        // cell's rise × √(n/(n + extra)).
        let patch = ContactPatch::new(&m, 0.0).unwrap();
        let base = HeatSource { reading: ThermalReading::PointSource, ..heat() };
        let faster = HeatSource { v_t: base.v_t * k, ..base };
        let (f0, f1) = (thermal_field(&patch, &base, 1.0), thermal_field(&patch, &faster, 1.0));
        for (x, y) in f0.dt.iter().zip(&f1.dt) {
            prop_assert!((y - k.sqrt() * x).abs() <= 1e-12 * (k.sqrt() * x).abs());
        }
        let n = m.rows;
        let column = |rows: usize| {
            let map = PressureMap { rows, cols: 1, dx: 8.4e-3, dy: 8.4e-3, pressure: vec![2e5; rows] };
            thermal_field(&ContactPatch::new(&map, 0.0).unwrap(), &base, 1.0).dt
        };
        let (short, long) = (column(n), column(n + extra));
        let ratio = (n as f64 / (n + extra) as f64).sqrt();
        for (x, y) in short.iter().zip(&long) {
            prop_assert!((y - ratio * x).abs() <= 1e-12 * ratio * x);
        }
    }
}

/// A heat source of tread-like properties (ρ_r c_r = 2.2e6 J/(m³ K), k_r = 0.3 W/(m K)).
fn heat() -> HeatSource {
    HeatSource {
        mu_s: 0.1,
        beta: 0.5,
        v_s: 0.3,
        v_t: 3.0,
        conductivity: 0.3,
        heat_capacity: 2.2e6,
        reading: ThermalReading::PointSource,
    }
}

fn reading(point: bool) -> ThermalReading {
    if point {
        ThermalReading::PointSource
    } else {
        ThermalReading::PlaneSource
    }
}
