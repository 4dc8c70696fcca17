//! The model variants of docs/model.md §10 wired into the workbench: the brush
//! observation through the fit's residuals, the effusivity partition of β, the
//! load-weighted Eq. 27, a fit of the shipped brush campaign, and `synth` with
//! either observation.

use atiim::calibrate::experiment;
use atiim::calibrate::fit::{build_problem, fit_experiment, load_campaigns};
use atiim::calibrate::problem::{ParameterSet, PreparedTest, Residuals, TireProblem};
use atiim::io::campaign::Mode;
use atiim::io::tekscan::{self, FrameChoice};
use atiim::model::contact::{ContactPatch, PressureMap};
use atiim::model::friction::FilmSolver;
use atiim::model::inputs::{defaults, ModelParams, Operation, Param};
use atiim::model::materials::{IceWater, Rubber};
use atiim::model::pipeline::{friction_cells, friction_stage, ThermalStage};
use atiim::model::variant::{HeatPartition, Observation, ThermalReading, Variant, Weighting};
use proptest::prelude::*;

mod common;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Table 1's tire B at −1 °C (the bench's rubber) with the given variant.
fn inputs(variant: Variant) -> ModelParams {
    ModelParams {
        rubber: Rubber {
            density: 1103.0,
            conductivity: 0.3,
            specific_heat: 1871.0,
            youngs_modulus: 3.3783e6,
            poisson: 0.5,
        },
        ice: IceWater::default(),
        f: 0.3,
        d: 1.3e-3,
        gradz: 0.35,
        l: 6.5e-6,
        mu_s: 0.1,
        beta: 1.0,
        k_t: 3e7,
        f_rr: 0.01,
        variant,
    }
}

fn brush() -> Variant {
    Variant {
        observation: Observation::Brush,
        ..Variant::default()
    }
}

/// A rectangular patch w wide and 2a long with Pacejka's parabolic pressure
/// p(ξ) = p_max (ξ/a)(2 − ξ/a) (§3.2) carrying F_z; `rows` cells along x.
fn parabolic(rows: usize, a: f64, w: f64, f_z: f64) -> ContactPatch {
    let cols = 8;
    let dx = 2.0 * a / rows as f64;
    let p_max = 3.0 * f_z / (4.0 * a * w);
    let mut pressure = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        let t = (i as f64 + 0.5) * dx / a;
        pressure.extend(std::iter::repeat_n(p_max * t * (2.0 - t), cols));
    }
    let map = PressureMap {
        rows,
        cols,
        dx,
        dy: w / cols as f64,
        pressure,
    };
    ContactPatch::new(&map, 0.0).unwrap()
}

/// The brush force on `patch` (rows along rolling, the first row leading) with the
/// stress of each cell the MEAN over the cell of min(k_t |σ| ξ, μ p) (the C¹ brush,
/// docs/model.md §10), ξ from the leading edge, μ uniform: per row, the mean of
/// min(c ξ, P) over [ξ0, ξ1] in closed form. In full sliding this is μ F_z less the
/// leading row's adhering part: the map's pressure is constant over a cell while the
/// deflection builds from 0, a deficit ≈ (3/16)(dx/a)²/ψ on a parabolic patch
/// (1e-7 at 2000 rows) where the point-wise Pacejka form has none.
fn cell_mean_brush(rows: usize, a: f64, w: f64, f_z: f64, k_t: f64, sigma: f64, mu: f64) -> f64 {
    // the pressure rows of `parabolic(rows, a, w, f_z)`
    let dx = 2.0 * a / rows as f64;
    let p_max = 3.0 * f_z / (4.0 * a * w);
    let c = k_t * sigma.abs();
    (0..rows)
        .map(|i| {
            let t = (i as f64 + 0.5) * dx / a;
            let big = mu * p_max * t * (2.0 - t);
            let (x0, x1) = (i as f64 * dx, (i + 1) as f64 * dx);
            let mean = if c * x1 <= big {
                c * (x0 + x1) / 2.0
            } else if c * x0 >= big {
                big
            } else {
                let xs = big / c;
                (c / 2.0 * (xs * xs - x0 * x0) + big * (x1 - xs)) / dx
            };
            mean * dx * w
        })
        .sum()
}

/// A test on `patch` at slip s whose measured force is 0 with σ = 1 N, so that its
/// residual is the predicted force in N.
fn probe(patch: &Arc<ContactPatch>, s: f64, mode: Mode, q: ModelParams) -> PreparedTest {
    PreparedTest {
        id: format!("{}-{s}", mode.name()),
        mode,
        patch: patch.clone(),
        // Slow and on cold ice: every cell dry, μ_cell = μ_dry everywhere.
        op: Operation::from_celsius(0.06, s, -10.0),
        ice_temp_c: -10.0,
        inputs: q,
        load: patch.load,
        fx_abs: 0.0,
        fx: 0.0,
        fx_sigma: 1.0,
        dt_meas: None,
        thermal: None,
    }
}

/// The forces the fit's residual path predicts at slips `s` (traction tests), and
/// each test's μ_dry.
fn forces(patch: &Arc<ContactPatch>, slips: &[f64], mode: Mode) -> (Vec<f64>, Vec<f64>) {
    let tests: Vec<PreparedTest> = slips
        .iter()
        .map(|&s| probe(patch, s, mode, inputs(brush())))
        .collect();
    let p = TireProblem::new(tests, ParameterSet::default(), FilmSolver::Approx).unwrap();
    let mut r = vec![0.0; p.n_residuals()];
    p.residuals(&[], &mut r).unwrap();
    let o = p.outcomes(&[]).unwrap();
    assert!(o.iter().all(|o| o.n_wet == 0), "the probe patch is dry");
    (r, o.iter().map(|o| o.mu_dry.unwrap()).collect())
}

#[test]
fn the_wired_brush_observation_matches_pacejkas_closed_form_on_a_parabolic_patch() {
    // Pacejka §3.2 with μ = μ_dry of each test (every cell dry, so μ_cell is
    // uniform): C_κ = 2 k_t w a², F = μ F_z (1 − (1 − ψ)³) with ψ = σ C_κ/(3 μ F_z) up
    // to full sliding, μ F_z beyond; σ = s/(1 + s). Tolerance 0.5 %: the midpoint
    // sums over 2000 cells along x (as in src/model/brush.rs's own test).
    let (a, w, f_z, k_t) = (0.06, 0.15, 4000.0, 3e7);
    let patch = Arc::new(parabolic(2000, a, w, f_z));
    let c_kappa = 2.0 * k_t * w * a * a;
    // The slope at s → 0.
    let s0 = 1e-7;
    let (f, _) = forces(&patch, &[s0], Mode::Traction);
    let slope = f[0] / (s0 / (1.0 + s0));
    assert!((slope / c_kappa - 1.0).abs() < 5e-3, "{slope} vs {c_kappa}");
    // Partial sliding, the onset of full sliding, and full sliding.
    let slips = [0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.3];
    let (f, mu) = forces(&patch, &slips, Mode::Traction);
    for ((&s, &f), &mu) in slips.iter().zip(&f).zip(&mu) {
        let sigma = s / (1.0 + s);
        let psi = sigma * c_kappa / (3.0 * mu * patch.load);
        let closed = if psi < 1.0 {
            mu * patch.load * (1.0 - (1.0 - psi).powi(3))
        } else {
            mu * patch.load
        };
        // the cell means, exactly (the sums differ only by rounding); Pacejka's
        // point-wise form to 0.5 % in partial sliding, and in full sliding to the
        // leading row's deficit (3/16)(dx/a)²/ψ ≈ 1e-7 (at most 2e-7 here)
        let discrete = cell_mean_brush(2000, a, w, f_z, k_t, sigma, mu);
        assert!(
            (f / discrete - 1.0).abs() < 1e-9,
            "s = {s} (ψ = {psi:.3}): {f} vs the cell means {discrete}"
        );
        let tol = if psi < 1.0 { 5e-3 } else { 2e-7 };
        assert!(
            (f / closed - 1.0).abs() < tol,
            "s = {s} (ψ = {psi:.3}): {f} vs {closed}"
        );
    }
    assert!(
        slips.iter().zip(&mu).any(|(&s, &m)| {
            let psi = s / (1.0 + s) * c_kappa / (3.0 * m * patch.load);
            psi > 1.0
        }),
        "the slips reach full sliding"
    );
    // The sliding onset σ_sl = 3 μ F_z / C_κ: just below it part of the patch still
    // adheres (F < μ F_z by about (1 − ψ)³ = 8e-6), just above it all of it slides.
    // (μ_dry moves with s through V_t: the slip at a given ψ is found by iteration.)
    for (psi, full) in [(0.98, false), (1.02, true)] {
        let mut s = 0.03;
        for _ in 0..30 {
            let (_, mu) = forces(&patch, &[s], Mode::Traction);
            let sigma = psi * 3.0 * mu[0] * patch.load / c_kappa;
            s = sigma / (1.0 - sigma);
        }
        let (f, mu) = forces(&patch, &[s], Mode::Traction);
        let ratio = f[0] / (mu[0] * patch.load);
        if full {
            // all of it slides but the leading rows' cell means (see cell_mean_brush:
            // just above the onset a few leading rows partly adhere, 1.3e-6 here,
            // still well apart from the ≥ 4e-6 just below it)
            let discrete = cell_mean_brush(2000, a, w, f_z, k_t, s / (1.0 + s), mu[0]);
            assert!(
                (f[0] / discrete - 1.0).abs() < 1e-9,
                "ψ {psi}: {} vs {discrete}",
                f[0]
            );
            assert!(ratio <= 1.0 && ratio > 1.0 - 2e-6, "ψ {psi}: {ratio}");
        } else {
            assert!(ratio < 1.0 - 4e-6 && ratio > 1.0 - 2e-5, "ψ {psi}: {ratio}");
        }
    }
    // Braking is the mirror image (its μ_dry differs: the tread dwells longer).
    let (fb, mub) = forces(&patch, &[-0.3], Mode::Braking);
    let want = -cell_mean_brush(2000, a, w, f_z, k_t, -0.3 / 0.7, mub[0]);
    assert!(
        (fb[0] - want).abs() < 1e-9 * patch.load,
        "{} vs {want}",
        fb[0]
    );
    assert!((fb[0] + mub[0] * patch.load).abs() < 1e-7 * patch.load);
    // Free rolling adds the rolling resistance −f_rr F_z to the brush force.
    let (ff, _) = forces(&patch, &[-0.005], Mode::FreeRolling);
    let (fbr, _) = forces(&patch, &[-0.005], Mode::Braking);
    assert!((ff[0] - (fbr[0] - 0.01 * patch.load)).abs() < 1e-9 * patch.load);
}

#[test]
fn the_wired_brush_force_is_continuous_in_slip() {
    // Between slips h apart the elastic part moves by at most C_κ h and the friction
    // limit by at most |dμ_dry/ds| F_z h ≤ μ_dry F_z h (μ_dry ∝ (1 + s)^−½); so a jump
    // larger than (C_κ + μ F_z) h would be a discontinuity.
    let (a, w, f_z, k_t) = (0.06, 0.15, 4000.0, 3e7);
    let patch = Arc::new(parabolic(400, a, w, f_z));
    let c_kappa = 2.0 * k_t * w * a * a;
    let h = 2e-5;
    let slips: Vec<f64> = (1..=2500).map(|i| i as f64 * h).collect();
    let (f, mu) = forces(&patch, &slips, Mode::Traction);
    for i in 1..f.len() {
        let bound = (c_kappa + mu[i] * f_z) * h * 1.001;
        assert!(
            (f[i] - f[i - 1]).abs() <= bound,
            "jump of {} N at s = {} (bound {bound})",
            f[i] - f[i - 1],
            slips[i]
        );
    }
}

#[test]
fn the_effusivity_partition_is_the_hand_formula() {
    // e_r = √(0.3 · 1103 · 1871) = 786.8379…, e_ice = √(2.22 · 917 · 2027) = 2031.3653…,
    // β = e_r/(e_r + e_ice) = 0.279198430… (computed by hand from §1's values).
    let q = inputs(Variant {
        beta: HeatPartition::Effusivity,
        ..Variant::default()
    });
    let hand = 0.279_198_430_0;
    assert!(
        (q.heat_partition() - hand).abs() < 1e-10,
        "{}",
        q.heat_partition()
    );
    // The heat source uses it: ΔT equals that of β given as this number.
    let patch = parabolic(50, 0.06, 0.15, 4000.0);
    let op = Operation::from_celsius(0.5, 0.1, -1.0);
    let by_number = ModelParams {
        beta: q.heat_partition(),
        ..inputs(Variant::default())
    };
    let a = ThermalStage::new(&patch, &op, &q).unwrap();
    let b = ThermalStage::new(&patch, &op, &by_number).unwrap();
    assert_eq!(a.field.dt, b.field.dt);
    let one = ThermalStage::new(&patch, &op, &inputs(Variant::default())).unwrap();
    assert!((a.field.mean_dt / one.field.mean_dt - hand).abs() < 1e-10);
}

fn load_weighted(q: ModelParams) -> ModelParams {
    ModelParams {
        variant: Variant {
            weighting: Weighting::Load,
            ..q.variant
        },
        ..q
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn load_weighting_equals_area_weighting_on_a_uniform_patch(
        rows in 4usize..40, cols in 2usize..12, p_kpa in 50.0f64..400.0,
        v in 0.05f64..10.0, s in -0.3f64..0.3, ice in -8.0f64..-0.1, f in 0.05f64..1.0,
    ) {
        // Σ μ_cell p / Σ p with one p is the plain mean over cells, which is
        // A_r μ_visc + (1 − A_r) μ_dry (rounding only: 1e-12 relative).
        let map = PressureMap { rows, cols, dx: 8.4e-3, dy: 8.4e-3, pressure: vec![p_kpa * 1e3; rows * cols] };
        let patch = ContactPatch::new(&map, 0.0).unwrap();
        let op = Operation::from_celsius(v, s, ice);
        let area = ModelParams { f, ..inputs(Variant::default()) };
        let th = ThermalStage::new(&patch, &op, &area).unwrap();
        let a = friction_stage(&patch, &th, &area, &FilmSolver::Approx, None).unwrap();
        let b = friction_stage(&patch, &th, &load_weighted(area), &FilmSolver::Approx, None).unwrap();
        prop_assert!((a.mu_total - b.mu_total).abs() <= 1e-12 * a.mu_total.abs().max(1e-300),
            "{} vs {}", a.mu_total, b.mu_total);
    }
}

#[test]
fn load_weighting_differs_where_pressure_and_friction_vary_together() {
    // The shipped synthetic map at the rig's 0.06 m/s, s = 0.1 on −1 °C ice has wet and
    // dry cells under the default point source (docs/model.md §3b; the wet ones at
    // high pressure, with low viscous friction): the
    // load-weighted mean differs from the area-weighted one by more than 1 %, and
    // equals Σ μ_cell p / Σ p over the cells the stage reports.
    let path = root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv");
    let map = tekscan::read(&path)
        .unwrap()
        .pressure_map(FrameChoice::Mean, &path)
        .unwrap();
    let patch = ContactPatch::new(&map, 0.0).unwrap();
    let op = Operation::from_celsius(0.06, 0.1, -1.0);
    let area = inputs(Variant::default());
    let load = load_weighted(area);
    let th = ThermalStage::new(&patch, &op, &area).unwrap();
    let a = friction_stage(&patch, &th, &area, &FilmSolver::Approx, None).unwrap();
    let (b, cells) = friction_cells(&patch, &th, &load, &FilmSolver::Approx).unwrap();
    assert!(a.n_wet > 0 && a.n_wet < a.n_contact, "wet and dry cells");
    assert!(
        (b.mu_total / a.mu_total - 1.0).abs() > 0.01,
        "{} vs {}",
        b.mu_total,
        a.mu_total
    );
    let (mut sp, mut smp) = (0.0, 0.0);
    for (c, m) in patch.cells.iter().zip(&cells.mu) {
        sp += c.pressure;
        smp += m * c.pressure;
    }
    assert!((b.mu_total - smp / sp).abs() < 1e-14);
    // Dry cells carry μ_dry, wet ones their own viscous friction.
    for (k, m) in cells.mu.iter().enumerate() {
        if !th.field.wet.contains(&k) {
            assert_eq!(*m, b.mu_dry.unwrap());
        }
    }
    // The per-cell values average back to the area-weighted Eq. 27.
    let mean = cells.mu.iter().sum::<f64>() / cells.mu.len() as f64;
    assert!((mean - a.mu_total).abs() < 1e-14);
}

#[test]
fn a_fit_of_the_brush_campaign_with_the_brush_observation_recovers_the_truth() {
    // experiments/brush-brush.toml: d, k_t, f_rr free on the SYNTHETIC brush
    // campaign (truth d = 1.3e-3 m, k_t = 2.5e7 N/m³, f_rr = 0.015). Each estimate
    // within 3 stderr of the truth, the fit converged with χ²_red near 1 (within
    // 0.7–1.3 for ~150 data: the noise is the stated σ).
    let e = experiment::read(&root().join("experiments/brush-brush.toml")).unwrap();
    assert_eq!(e.variant.observation, Observation::Brush);
    let fit = fit_experiment(&e, &|_, _| {}).unwrap();
    let tf = &fit.tires[0];
    assert!(tf.status.is_success(), "{:?}", tf.status);
    let unc = tf.uncertainty.as_ref().unwrap();
    let chi2_red = unc.reduced_chi2;
    assert!((0.7..1.3).contains(&chi2_red), "χ²_red {chi2_red}");
    let truth = &fit.truth["B"];
    for row in tf.rows.iter().filter(|r| r.vary) {
        let t = truth[&row.param];
        let se = row.stderr.unwrap();
        assert!(
            (row.value - t).abs() <= 3.0 * se,
            "{}: {} ± {se} vs truth {t}",
            row.param.name(),
            row.value
        );
    }
    for p in [Param::D, Param::KT, Param::FRr] {
        assert!(tf.rows.iter().any(|r| r.param == p && r.vary));
    }
    // The direct observation on the same data does not describe them (χ²_red ≫ 1).
    let d = experiment::read(&root().join("experiments/brush-direct.toml")).unwrap();
    let fd = fit_experiment(&d, &|_, _| {}).unwrap();
    let chi2_direct = fd.tires[0].uncertainty.as_ref().unwrap().reduced_chi2;
    assert!(chi2_direct > 20.0, "χ²_red direct {chi2_direct}");
}

/// A scratch folder of this process.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-variants-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small design (one condition, six tests) with the given observation and a
/// force noise of 1e-6 F_z.
fn design(dir: &Path, observation: &str) -> PathBuf {
    let compounds = root().join("datasets/materials/compounds.toml");
    let text = format!(
        r#"name = "tiny-{observation}"
description = "SYNTHETIC test design."
out = "camp"
compounds = {compounds:?}
seed = 7
[model]
observation = "{observation}"
[noise]
fx_sigma_rel = 1e-6
dT_sigma_C = 0.0
map_noise_rel = 0.0
map_threshold_kPa = 3.0
saturation_kPa = 1241.0
[truth.B]
f = 0.3
d = 1.3e-3
k_t = 2e7
f_rr = 0.02
[[conditions]]
label = "c"
tires = ["B"]
load_N = 4000.0
inflation_kPa = 144.8
tire_temp_C = -5.0
ice_temp_C = -5.0
speeds_mps = [0.06]
slips = [0.0, 0.01, 0.1]
modes = ["free_rolling", "braking", "traction"]
thermocouple = false
"#
    );
    let p = dir.join("design.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// The weighted residuals of a campaign's tests under an observation at its truth
/// (f, d, k_t, f_rr as the design gives them).
fn residuals_under(camp: &Path, observation: &str) -> Vec<f64> {
    let dir = camp.parent().unwrap();
    let exp = dir.join(format!("{observation}.toml"));
    std::fs::write(
        &exp,
        format!(
            r#"name = "x"
campaign = "camp"
[model]
observation = "{observation}"
[parameters.f]
init = 0.3
vary = false
[parameters.d]
init = 1.3e-3
vary = false
[parameters.k_t]
init = 2e7
vary = false
[parameters.f_rr]
init = 0.02
vary = false
[parameters.gradz]
vary = false
[parameters.l]
vary = false
"#
        ),
    )
    .unwrap();
    let e = experiment::read(&exp).unwrap();
    let camps = load_campaigns(&e).unwrap();
    let p = build_problem(&e, &camps, "B", None, &e.film)
        .unwrap()
        .problem;
    let mut r = vec![0.0; p.n_residuals()];
    p.residuals(&[], &mut r).unwrap();
    r
}

#[test]
fn synth_writes_campaigns_with_either_observation() {
    // A campaign generated with an observation is described by it to the noise
    // (|r| < 5 for σ-weighted residuals of unit-normal noise) and not by the other;
    // campaign.toml records the observation.
    for (gen, other) in [("brush", "direct"), ("direct", "brush")] {
        let dir = scratch(gen);
        let d = design(&dir, gen);
        let summary = atiim::synth::campaign::synthesize(&d, false, &mut |_, _| {}).unwrap();
        assert_eq!(summary.n_tests, 5);
        let meta = std::fs::read_to_string(dir.join("camp/campaign.toml")).unwrap();
        assert!(meta.contains(&format!("observation = \"{gen}\"")), "{meta}");
        let own = residuals_under(&dir.join("camp"), gen);
        assert!(own.iter().all(|r| r.abs() < 5.0), "{gen}: {own:?}");
        let cross = residuals_under(&dir.join("camp"), other);
        assert!(
            cross.iter().any(|r| r.abs() > 1e3),
            "{gen} data under {other}: {cross:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
    // Defaults stated: k_t and f_rr resolve to 3e7 N/m³ and 0.01 when not given.
    assert_eq!(defaults::K_T, 3e7);
    assert_eq!(defaults::F_RR, 0.01);
}

#[test]
fn variant_keys_are_read_and_bad_ones_named() {
    let dir = scratch("keys");
    let camp = root().join("datasets/campaigns/brush");
    let write = |body: &str| {
        let p = dir.join("e.toml");
        std::fs::write(
            &p,
            format!("name = \"k\"\ncampaign = {:?}\n{body}", camp.display()),
        )
        .unwrap();
        experiment::read(&p)
    };
    let e =
        write("[model]\nthermal = \"plane-source\"\nobservation = \"brush\"\nbeta = \"effusivity\"\nweighting = \"load\"\n")
            .unwrap();
    assert_eq!(
        e.variant,
        Variant {
            thermal: ThermalReading::PlaneSource,
            observation: Observation::Brush,
            beta: HeatPartition::Effusivity,
            weighting: Weighting::Load
        }
    );
    assert_eq!(write("").unwrap().variant, Variant::default());
    for (body, names) in [
        (
            "[model]\nobservation = \"pacejka\"\n",
            "model.observation = \"pacejka\"",
        ),
        (
            "[model]\nthermal = \"line-source\"\n",
            "model.thermal = \"line-source\": expected \"point-source\" or \"plane-source\"",
        ),
        (
            "[model]\nweighting = \"mass\"\n",
            "model.weighting = \"mass\"",
        ),
        ("[model]\nbeta = \"ice\"\n", "model.beta = \"ice\""),
        (
            "[model]\nbeta = \"effusivity\"\n[parameters.beta]\nmin = 0.1\nmax = 0.9\n",
            "parameters.beta",
        ),
        ("[parameters.f_rr]\nmin = 0.0\nmax = 2.0\n", "f_rr"),
        ("[parameters.k_t]\nmin = 0.0\nmax = 1e9\n", "k_t"),
    ] {
        let err = write(body).unwrap_err().to_string();
        assert!(err.contains(names) && err.contains("e.toml"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_names_the_variant_and_gives_the_brush_force() {
    // Braking at s = −0.02 on −10 °C ice (dry): the brush force is negative, below
    // μ_total F_z in size (part of the patch still adheres), and the JSON names the
    // variant and the β the heat source used (e_r/(e_r + e_ice) < 1).
    let run = |extra: &[&str]| {
        let map = root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv");
        let compounds = root().join("datasets/materials/compounds.toml");
        let mut args = vec![
            "simulate".to_string(),
            "--map".into(),
            map.display().to_string(),
            "--compounds".into(),
            compounds.display().to_string(),
            "--tire".into(),
            "B".into(),
            "--speed".into(),
            "0.06".into(),
            "--slip".into(),
            "-0.02".into(),
            "--ice-temp".into(),
            "-10".into(),
            "--f".into(),
            "0.3".into(),
            "--d".into(),
            "1.3e-3".into(),
            "--json".into(),
        ];
        args.extend(extra.iter().map(|s| s.to_string()));
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
            .args(&args)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let v = run(&[
        "--observation",
        "brush",
        "--beta-effusivity",
        "--k-t",
        "2e7",
    ]);
    assert_eq!(v["model"]["observation"], "brush");
    assert_eq!(v["model"]["beta"], "effusivity");
    assert_eq!(v["model"]["weighting"], "area");
    assert_eq!(v["inputs"]["k_t"], 2e7);
    assert_eq!(v["input_sources"]["k_t"], "flag");
    assert_eq!(v["input_sources"]["f_rr"], "default");
    let beta = v["beta_used"].as_f64().unwrap();
    assert!(beta > 0.2 && beta < 0.35, "{beta}");
    let fx = v["fx_brush_N"].as_f64().unwrap();
    let mu_fz = v["mu_total"].as_f64().unwrap() * v["load_from_map_N"].as_f64().unwrap();
    assert!(fx < 0.0 && -fx < mu_fz, "{fx} vs {mu_fz}");
    assert_eq!(v["brush_force_N"].as_f64().unwrap(), -fx);
    let d = run(&[]);
    assert_eq!(d["model"]["observation"], "direct");
    assert!(d["brush_force_N"].is_null());
}

#[test]
fn k_t_and_f_rr_are_sensitivity_inputs_through_the_observed_force() {
    // On the brush campaign under the brush observation, the output fx_over_fz (mean
    // |F_x|/F_z as observed) moves with k_t and f_rr; μ_total does not (k_t and f_rr
    // enter only the observation).
    let dir = scratch("sens");
    let p = dir.join("s.toml");
    std::fs::write(
        &p,
        format!(
            r#"name = "s"
campaign = {:?}
[model]
observation = "brush"
[parameters.f]
init = 0.3
vary = false
[parameters.d]
init = 1.3e-3
vary = false
[sensitivity]
outputs = ["mu_total", "fx_over_fz"]
samples = 8
inputs.k_t = {{ min = 1e7, max = 5e7, log = true }}
inputs.f_rr = {{ min = 0.0, max = 0.05 }}
"#,
            root().join("datasets/campaigns/brush").display()
        ),
    )
    .unwrap();
    let e = experiment::read(&p).unwrap();
    let (studies, _) = atiim::sensitivity::studies(&e).unwrap();
    let s = &studies[0];
    let at = |k_t: f64, f_rr: f64| {
        let at: Vec<atiim::sensitivity::Setting> = s
            .inputs
            .iter()
            .map(|i| {
                atiim::sensitivity::Setting::Value(if i.param == Param::KT { k_t } else { f_rr })
            })
            .collect();
        s.eval(&at)
    };
    let (base, stiffer, rolling) = (at(2e7, 0.01), at(4e7, 0.01), at(2e7, 0.04));
    assert_eq!(base[0], stiffer[0]);
    assert_eq!(base[0], rolling[0]);
    assert!(stiffer[1] > base[1] * 1.02, "{stiffer:?} vs {base:?}");
    // Free-rolling tests (8 of 152, measured slip −0.005) gain 0.03 F_z each.
    let expected = 0.03 * 8.0 / 152.0;
    assert!(
        ((rolling[1] - base[1]) / expected - 1.0).abs() < 1e-9,
        "{rolling:?} vs {base:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_brush_observation_refuses_forces_of_the_wrong_sign() {
    // A campaign that records braking forces as positive magnitudes cannot be
    // compared with signed brush forces: the fit says so, naming the test.
    let dir = scratch("sign");
    common::copy_dir(&root().join("datasets/campaigns/brush"), &dir.join("camp"));
    let csv = dir.join("camp/tests.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let flipped: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            if i > 0 && f[2] == "braking" {
                f[9] = f[9].trim_start_matches('-').to_string();
            }
            f.join(",") + "\n"
        })
        .collect();
    std::fs::write(&csv, flipped).unwrap();
    let meta = dir.join("camp/campaign.toml");
    let compounds = root().join("datasets/materials/compounds.toml");
    let m = std::fs::read_to_string(&meta).unwrap().replace(
        "\"../../materials/compounds.toml\"",
        &format!("{compounds:?}"),
    );
    std::fs::write(&meta, m).unwrap();
    let exp = dir.join("e.toml");
    std::fs::write(
        &exp,
        "name = \"e\"\ncampaign = \"camp\"\n[model]\nobservation = \"brush\"\n",
    )
    .unwrap();
    let e = experiment::read(&exp).unwrap();
    let err = fit_experiment(&e, &|_, _| {}).unwrap_err().to_string();
    assert!(
        err.contains("B-light-cold-v0.06-br005") && err.contains("opposite sign"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
