//! The forward model's identities and the paper's conclusions (docs/model.md §3–8).

use atiim::io::compounds;
use atiim::model::contact::{ContactPatch, PressureMap};
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::{ModelParams, Operation};
use atiim::model::materials::{IceWater, ZERO_CELSIUS_K};
use atiim::model::pipeline::{evaluate, Outcome, ThermalStage};
use atiim::model::thermal::{thermal_field, HeatSource};
use atiim::model::variant::{ThermalReading, Variant};
use atiim::synth::patch::{synthetic_map, PatchSpec};
use std::path::Path;

/// Table 1's tire under the plane-source reading (docs/model.md §3): the identities
/// below were derived for it; [`table1_point`] is the paper's own reading (§3b).
fn table1(tire: &str) -> ModelParams {
    ModelParams {
        variant: Variant {
            thermal: ThermalReading::PlaneSource,
            ..Variant::default()
        },
        ..table1_point(tire)
    }
}

/// Table 1's tire under the default reading, the point source (docs/model.md §3b).
fn table1_point(tire: &str) -> ModelParams {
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
    run_with(map, &table1(tire), v, s, ice_c)
}

fn run_with(map: &PressureMap, params: &ModelParams, v: f64, s: f64, ice_c: f64) -> Outcome {
    let patch = ContactPatch::new(map, 0.0).unwrap();
    evaluate(
        &patch,
        &Operation::from_celsius(v, s, ice_c),
        params,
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
        let r = table1("B").rubber;
        let e_r = r.effusivity();
        let heat = HeatSource {
            mu_s: 0.1,
            beta: 0.8,
            v_s: s.abs() * v,
            v_t: v * (1.0 + s),
            conductivity: r.conductivity,
            heat_capacity: r.density * r.specific_heat,
            reading: ThermalReading::PlaneSource,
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
fn one_cell_of_the_point_source_is_eq_1_at_the_source_by_hand() {
    // docs/model.md §3b, written out from Eq. 1 and Eq. 2 without the code's
    // factorisation: column 1 of a 5 × 2 map has contact cells at rows 1, 2, 4 (a gap
    // at 3: n_j = 3); the cell at row 2 (p = 2.5e5 Pa) releases Q = β μ_s p v_s ΔA t_j
    // over t_j = n_j Δx / V_t, and ΔT = Q /(ρ_r c_r (4π α_r t_j)^{3/2}). 1e-12 relative.
    let dx = 8.4e-3;
    #[rustfmt::skip]
    let pressure = vec![
        1.0e5, 0.0,
        1.2e5, 1.5e5,
        0.9e5, 2.5e5,
        0.0,   0.0,
        0.0,   3.0e5,
    ];
    let map = PressureMap {
        rows: 5,
        cols: 2,
        dx,
        dy: dx,
        pressure,
    };
    let q = table1_point("C");
    let (v, s) = (0.06, -0.08);
    let o = Operation::from_celsius(v, s, -1.0);
    let patch = ContactPatch::new(&map, 0.0).unwrap();
    let stage = ThermalStage::new(&patch, &o, &q).unwrap();
    let k = patch
        .cells
        .iter()
        .position(|c| (c.row, c.col) == (2, 1))
        .unwrap();
    let r = q.rubber;
    let alpha = r.conductivity / (r.density * r.specific_heat);
    let v_t = v * (1.0 + s);
    let t_j = 3.0 * dx / v_t;
    let heat = q.beta * q.mu_s * 2.5e5 * (s.abs() * v) * dx * dx * t_j;
    let want =
        heat / (r.density * r.specific_heat * (4.0 * std::f64::consts::PI * alpha * t_j).powf(1.5));
    let got = stage.field.dt[k];
    assert!(
        (got - want).abs() <= 1e-12 * want,
        "ΔT {got} vs {want} by hand"
    );
    // Column 0 has n_0 = 3 contact cells too: its row-0 cell is the same formula.
    let want0 = want * 1.0e5 / 2.5e5;
    assert!((stage.field.dt[0] - want0).abs() <= 1e-12 * want0);
}

#[test]
fn table1_compounds_under_the_point_source_follow_the_papers_table2() {
    // docs/model.md §3b, §8: on one map at the rig (0.06 m/s, 10 % braking, −1 °C),
    // ΔT ∝ √(ρ_r c_r) (k_r is 0.3 for all three): the wet area and μ_dry rise
    // B < C < G as Table 2 has them, while the larger E lowers μ_visc B > C > G.
    // The rises' ratio is √(ρc) exactly where each cell is compared (1e-12).
    let map = synthetic_map(&PatchSpec::clean(4000.0, 144.8e3, -0.1));
    let o: Vec<Outcome> = ["B", "C", "G"]
        .iter()
        .map(|t| run_with(&map, &table1_point(t), 0.06, -0.1, -1.0))
        .collect();
    assert!(
        o.iter().all(|o| o.n_wet > 0),
        "the point source melts part of the patch"
    );
    assert!(
        o[0].n_wet <= o[1].n_wet && o[1].n_wet <= o[2].n_wet && o[0].n_wet < o[2].n_wet,
        "wet cells B, C, G = {}, {}, {}",
        o[0].n_wet,
        o[1].n_wet,
        o[2].n_wet
    );
    let dry: Vec<f64> = o.iter().map(|o| o.mu_dry.unwrap()).collect();
    assert!(
        dry[0] < dry[1] && dry[1] < dry[2],
        "μ_dry B, C, G = {dry:?}"
    );
    let visc: Vec<f64> = o.iter().map(|o| o.mu_visc.unwrap()).collect();
    assert!(
        visc[0] > visc[1] && visc[1] > visc[2],
        "μ_visc B, C, G = {visc:?}"
    );
    let rc = |t: &str| {
        let r = table1_point(t).rubber;
        (r.density * r.specific_heat).sqrt()
    };
    let ratio = o[2].dt_mean / o[0].dt_mean;
    assert!((ratio - rc("G") / rc("B")).abs() < 1e-12, "ratio {ratio}");
}

#[test]
fn under_the_point_source_braking_heats_less_than_traction() {
    // docs/model.md §3b: ΔT ∝ v_s /√t_j with t_j = n_j Δx / V_t, so at the same |s|
    // the rise scales as √V_t: braking over traction at |s| = 0.1 is √(0.9/1.1)
    // exactly, the opposite of the plane source below.
    let map = synthetic_map(&PatchSpec::clean(4000.0, 144.8e3, 0.1));
    let drive = run_with(&map, &table1_point("B"), 0.06, 0.1, -10.0);
    let brake = run_with(&map, &table1_point("B"), 0.06, -0.1, -10.0);
    let ratio = brake.dt_mean / drive.dt_mean;
    assert!(
        (ratio - (0.9f64 / 1.1).sqrt()).abs() < 1e-12,
        "ratio {ratio}"
    );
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

#[test]
fn mu_total_is_the_same_to_the_last_bit_with_or_without_the_cell_fields() {
    // The hostile pass of issue 31 asked that μ_total not depend on whether the cell
    // fields are kept (a picture must show the number the fit used). Both paths run
    // one friction stage; the sums must not be reordered: bitwise equality, over
    // both readings, both film solvers, wet and dry, braking and traction.
    use atiim::model::pipeline::evaluate_fields;
    let mut checked = 0;
    for &(load, slip) in &[(4000.0, -0.1), (6000.0, 0.05), (2500.0, -0.3)] {
        let map = synthetic_map(&PatchSpec::clean(load, 144.8e3, slip));
        let patch = ContactPatch::new(&map, 0.0).unwrap();
        for params in [table1("B"), table1_point("G")] {
            for solver in [FilmSolver::Approx, FilmSolver::Ode(Default::default())] {
                for &(v, ice) in &[(0.06, -1.0), (5.0, -10.0), (20.0, -30.0)] {
                    let op = Operation::from_celsius(v, slip, ice);
                    let a = evaluate(&patch, &op, &params, &solver).unwrap();
                    let (b, _) = evaluate_fields(&patch, &op, &params, &solver).unwrap();
                    let nan = f64::NAN;
                    for (name, x, y) in [
                        ("mu_total", a.mu_total, b.mu_total),
                        (
                            "mu_visc",
                            a.mu_visc.unwrap_or(nan),
                            b.mu_visc.unwrap_or(nan),
                        ),
                        ("mu_dry", a.mu_dry.unwrap_or(nan), b.mu_dry.unwrap_or(nan)),
                        ("wet_fraction", a.wet_fraction, b.wet_fraction),
                        ("dt_mean", a.dt_mean, b.dt_mean),
                    ] {
                        assert_eq!(
                            x.to_bits(),
                            y.to_bits(),
                            "{name}: {x:e} vs {y:e} (load {load}, slip {slip}, V {v}, ice {ice})"
                        );
                    }
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 36);
}
