//! The forward model's identities and the paper's conclusions (docs/model.md §3–8).

use atiim::io::compounds;
use atiim::model::contact::{ContactPatch, PressureMap};
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::{ModelParams, Operation};
use atiim::model::materials::{IceWater, ZERO_CELSIUS_K};
use atiim::model::pipeline::{evaluate, Outcome};
use atiim::model::thermal::{thermal_field, HeatSource};
use atiim::synth::patch::{synthetic_map, PatchSpec};
use std::path::Path;

fn table1(tire: &str) -> ModelParams {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/materials/compounds.toml");
    let c = compounds::read(&file).unwrap();
    let (rubber, _) = c.tires[tire].compound.at(ZERO_CELSIUS_K - 1.0);
    ModelParams {
        rubber,
        ice: IceWater::default(),
        f: 0.1,
        d: 2e-3,
        gradz: 0.35,
        l: 6.5e-6,
        mu_s: 0.1,
        beta: 1.0,
        k_t: atiim::model::inputs::defaults::K_T,
        f_rr: atiim::model::inputs::defaults::F_RR,
        variant: Default::default(),
    }
}

fn run(map: &PressureMap, tire: &str, v: f64, s: f64, ice_c: f64) -> Outcome {
    let patch = ContactPatch::new(map, 0.0).unwrap();
    evaluate(
        &patch,
        &Operation::from_celsius(v, s, ice_c),
        &table1(tire),
        &FilmSolver::Approx,
    )
    .unwrap()
}

#[test]
fn uniform_column_matches_the_plane_source_closed_form() {
    // docs/model.md §3: a column of uniform flux q gives ΔT(t) = 2 q √t /(e_r √π) at every
    // cell centre, t = (i − i0 + ½) τ, τ = Δx / V_t. The sum telescopes exactly, so
    // the tolerance is rounding: 1e-12 relative. Rows 0–2 are a gap before the
    // leading edge (i0 = 3) to check that the time counts from i0.
    let (rows, dx, p) = (40, 8.4e-3, 2.0e5);
    let pressure = (0..rows).map(|i| if i < 3 { 0.0 } else { p }).collect();
    let map = PressureMap {
        rows,
        cols: 1,
        dx,
        dy: dx,
        pressure,
    };
    let patch = ContactPatch::new(&map, 0.0).unwrap();
    for &(v, s) in &[(5.0f64, 0.1f64), (5.0, -0.1), (0.06, 0.15)] {
        let e_r = table1("B").rubber.effusivity();
        let heat = HeatSource {
            mu_s: 0.1,
            beta: 0.8,
            v_s: s.abs() * v,
            v_t: v * (1.0 + s),
            effusivity: e_r,
        };
        let field = thermal_field(&patch, &heat, 1.0);
        let q = heat.beta * heat.mu_s * p * heat.v_s;
        let tau = dx / heat.v_t;
        for (cell, dt) in patch.cells.iter().zip(&field.dt) {
            let t = (cell.row as f64 - 3.0 + 0.5) * tau;
            let want = 2.0 * q * t.sqrt() / (e_r * std::f64::consts::PI.sqrt());
            assert!(
                (dt - want).abs() <= 1e-12 * want,
                "row {}: {dt} vs {want}",
                cell.row
            );
        }
    }
}

#[test]
fn braking_heats_more_than_traction_at_the_same_slip() {
    // docs/model.md §3: the tread dwells Δx/(V(1+s)) per cell, longer when braking: at
    // |s| = 0.1 the rise scales as √(V_t) ratio √(1.1/0.9) = 1.1055 exactly.
    let map = synthetic_map(&PatchSpec::clean(4000.0, 144.8e3, 0.1));
    let drive = run(&map, "B", 0.06, 0.1, -10.0);
    let brake = run(&map, "B", 0.06, -0.1, -10.0);
    let ratio = brake.dt_mean / drive.dt_mean;
    assert!(
        (ratio - (1.1f64 / 0.9).sqrt()).abs() < 1e-12,
        "ratio {ratio}"
    );
}

#[test]
fn dry_friction_has_a_finite_limit_at_zero_slip() {
    // docs/model.md §6: ΔT is linear in v_s, so μ_dry(v_s → 0) is finite. At s = 0 it is
    // evaluated from the field per unit sliding speed; at s = ±1e-6 it differs only
    // through V_t = V(1 + s): by ½|s| relative, so 1e-6 is a safe tolerance.
    let map = synthetic_map(&PatchSpec::clean(4000.0, 144.8e3, 0.0));
    let at0 = run(&map, "B", 0.06, 0.0, -1.0);
    let mu0 = at0.mu_dry.unwrap();
    assert!(mu0.is_finite() && mu0 > 0.0);
    assert_eq!(at0.n_wet, 0);
    for s in [1e-6, -1e-6] {
        let mu = run(&map, "B", 0.06, s, -1.0).mu_dry.unwrap();
        assert!((mu - mu0).abs() <= 1e-6 * mu0, "s = {s}: {mu} vs {mu0}");
    }
}

#[test]
fn table1_compounds_order_b_over_c_over_g() {
    // Spec §8 and the paper's conclusion: with the same roughness and map, μ_dry
    // orders B > C > G at the rig (0.06 m/s, −1 °C) and μ_visc does where there is
    // wet contact (5 m/s, 10 % slip, −1 °C). μ_dry ∝ 1/e_r exactly when every cell
    // is dry: the ratios must equal the effusivity ratios to 1e-12.
    let map = synthetic_map(&PatchSpec::clean(4000.0, 144.8e3, 0.1));
    let rig: Vec<Outcome> = ["B", "C", "G"]
        .iter()
        .map(|t| run(&map, t, 0.06, 0.1, -1.0))
        .collect();
    let dry: Vec<f64> = rig.iter().map(|o| o.mu_dry.unwrap()).collect();
    assert!(
        rig.iter().all(|o| o.n_wet == 0),
        "the rig's −1 °C ice has no wet cell"
    );
    assert!(
        dry[0] > dry[1] && dry[1] > dry[2],
        "μ_dry B, C, G = {dry:?}"
    );
    let e: Vec<f64> = ["B", "C", "G"]
        .iter()
        .map(|t| table1(t).rubber.effusivity())
        .collect();
    assert!((dry[0] / dry[2] - e[2] / e[0]).abs() < 1e-12);
    let road: Vec<Outcome> = ["B", "C", "G"]
        .iter()
        .map(|t| run(&map, t, 5.0, 0.1, -1.0))
        .collect();
    let visc: Vec<f64> = road.iter().map(|o| o.mu_visc.unwrap()).collect();
    assert!(road.iter().all(|o| o.n_wet > 0));
    assert!(
        visc[0] > visc[1] && visc[1] > visc[2],
        "μ_visc B, C, G = {visc:?}"
    );
}

#[test]
fn wet_contact_reaches_the_film_regimes_and_averages_are_consistent() {
    // Eq. 27 by hand from the outcome's own parts, and the wet fraction as a count.
    let map = synthetic_map(&PatchSpec::clean(4000.0, 144.8e3, 0.1));
    let o = run(&map, "B", 5.0, 0.1, -1.0);
    let a_r = o.n_wet as f64 / o.n_contact as f64;
    assert_eq!(o.wet_fraction, a_r);
    let total = a_r * o.mu_visc.unwrap() + (1.0 - a_r) * o.mu_dry.unwrap();
    assert!((o.mu_total - total).abs() < 1e-15);
    assert!((o.wet_area_m2 / o.contact_area_m2 - a_r).abs() < 1e-15);
    assert_eq!(o.regime_counts.iter().sum::<usize>(), o.n_wet);
}
