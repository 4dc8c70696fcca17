//! `atiim synth`: a synthetic rig campaign with known truth, from a TOML design.
//!
//! For every test of the design's conditions (tires × speeds × modes × slips) it
//! writes a contact-pressure map ([`super::patch`], with sensor noise, threshold and
//! saturation) as a Tekscan export, evaluates the forward model (closed-form film) on
//! that map exactly as the workbench will read it back, at the tire's true
//! parameters, and records the force the design's observation predicts plus seeded
//! Gaussian noise of σ = `fx_sigma_rel` F_z, and, where the condition has
//! thermocouples, the mean ΔT over the contact plus noise of σ = `dT_sigma_C`. The
//! truth and the model variant go into `campaign.toml`.
//!
//! The observation is the design's `[model] observation` (docs/model.md §7, §10):
//! `direct` records |F_x| = μ_total F_z (+ noise) with the test's sign; `brush`
//! records the brush model's signed F_x (sign(s) F_brush, less f_rr F_z when free
//! rolling) + noise. `[model] beta` (a number or `"effusivity"`) and `weighting`
//! choose the rest of the variant.
//!
//! Signs (direct): traction tests record F_x > 0, braking and free-rolling tests
//! F_x < 0 (a resisting force). Table 3's 0 % slip is the free-rolling test, run at the small
//! measured slip `free_rolling_slip`. Every random draw comes from a ChaCha stream
//! seeded by (seed, test index): the same design and seed give the same bytes.

use super::patch::{synthetic_map, PatchSpec, TEKSCAN_3150};
use crate::io::campaign::{LeadingEdge, Mode};
use crate::io::compounds;
use crate::io::csv::quote;
use crate::io::tekscan::{self, pressure_unit, FrameChoice, PressureUnit};
use crate::io::{parse_toml, read_text, IoError};
use crate::model::brush::signed_force;
use crate::model::contact::ContactPatch;
use crate::model::friction::FilmSolver;
use crate::model::inputs::{defaults, Operation, Param};
use crate::model::materials::ZERO_CELSIUS_K;
use crate::model::pipeline::evaluate;
use crate::model::variant::{HeatPartition, Observation, Variant};
use crate::model::ModelError;
use crate::resolve::{Layers, Values};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignToml {
    name: String,
    description: String,
    /// The campaign folder to write, relative to the design file
    out: String,
    /// compounds.toml, relative to the design file
    compounds: String,
    seed: u64,
    leading_edge: Option<String>,
    free_rolling_slip: Option<f64>,
    model: Option<ModelToml>,
    noise: NoiseToml,
    /// What makes a real rig's data real (inexact set-points, run-to-run scatter);
    /// absent: exact set-points and within-run noise only
    rig: Option<RigToml>,
    truth: BTreeMap<String, BTreeMap<String, f64>>,
    conditions: Vec<ConditionToml>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelToml {
    mu_s: Option<f64>,
    /// The reading of Eq. 1 the campaign is synthesized with ("point-source" default)
    thermal: Option<toml::Spanned<String>>,
    beta: Option<toml::Spanned<crate::io::experiment::BetaToml>>,
    observation: Option<toml::Spanned<String>>,
    weighting: Option<toml::Spanned<String>>,
}

/// A design's `[noise]` table ([`super::design`] writes it).
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct NoiseToml {
    pub fx_sigma_rel: f64,
    pub dT_sigma_C: f64,
    pub map_noise_rel: f64,
    pub map_threshold_kPa: f64,
    pub saturation_kPa: f64,
}

/// A design's `[rig]` table: how far a real rig's runs stray from their set-points
/// and from each other (σ of normal draws, one set per run; each 0 when absent).
///
/// A rig holds a set-point only roughly: the run's actual load, speed, temperatures
/// and slip are recorded in tests.csv (as an import would take them from the
/// record's means), and the model is evaluated there. Repeated runs at one
/// set-point scatter by more than their within-run noise (ice preparation, wear,
/// the ice's temperature): F_x of run k is the model's times (1 + ε_k), ε_k of σ
/// `between_run_rel`, plus a normal offset of σ `between_run_abs_N`. The tests.csv
/// σ is the within-run one unless `sigma_includes_between_run = true`, which
/// combines both in quadrature (GUM), as a recipe that states its repeatability does.
#[derive(Debug, Clone, PartialEq, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct RigToml {
    pub setpoint_load_rel: Option<f64>,
    pub setpoint_speed_rel: Option<f64>,
    pub setpoint_temp_K: Option<f64>,
    pub setpoint_slip_abs: Option<f64>,
    pub between_run_rel: Option<f64>,
    pub between_run_abs_N: Option<f64>,
    pub sigma_includes_between_run: Option<bool>,
}

impl RigToml {
    /// The σ's in order (load, speed, temperature, slip, between-run rel and abs),
    /// 0 where absent, with their keys.
    fn sigmas(&self) -> [(&'static str, f64); 6] {
        [
            (
                "rig.setpoint_load_rel",
                self.setpoint_load_rel.unwrap_or(0.0),
            ),
            (
                "rig.setpoint_speed_rel",
                self.setpoint_speed_rel.unwrap_or(0.0),
            ),
            ("rig.setpoint_temp_K", self.setpoint_temp_K.unwrap_or(0.0)),
            (
                "rig.setpoint_slip_abs",
                self.setpoint_slip_abs.unwrap_or(0.0),
            ),
            ("rig.between_run_rel", self.between_run_rel.unwrap_or(0.0)),
            (
                "rig.between_run_abs_N",
                self.between_run_abs_N.unwrap_or(0.0),
            ),
        ]
    }
}

/// One `[[conditions]]` block of a design: a grid of tests (tires × speeds × modes ×
/// slips). `atiim plan` reads its candidates with the same struct.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct ConditionToml {
    pub label: String,
    pub tires: Vec<String>,
    pub load_N: f64,
    pub inflation_kPa: f64,
    pub tire_temp_C: f64,
    pub ice_temp_C: f64,
    pub speeds_mps: Vec<f64>,
    pub slips: Vec<f64>,
    pub modes: Vec<String>,
    pub thermocouple: bool,
    /// Runs per test point (default 1): replicates get ids ending `-r1`, `-r2`, …
    pub replicates: Option<usize>,
}

/// One test of a condition block: (tire, speed m/s, mode, signed slip).
pub type GridTest = (String, f64, Mode, f64);

impl ConditionToml {
    /// The block's tests in a fixed order (tires, speeds, modes, slips): free rolling
    /// only at slip 0, run at `free_slip`; braking and traction at the nonzero slips,
    /// braking negative (Eq. 30). An unknown mode is an error naming it.
    pub fn tests(&self, free_slip: f64) -> Result<Vec<GridTest>, String> {
        let mut out = Vec::new();
        for tire in &self.tires {
            for &speed in &self.speeds_mps {
                for m in &self.modes {
                    let mode = Mode::parse(m)
                        .ok_or_else(|| format!("condition {}: unknown mode `{m}`", self.label))?;
                    for &s in &self.slips {
                        let slip = match mode {
                            Mode::FreeRolling if s == 0.0 => free_slip,
                            Mode::FreeRolling => continue,
                            _ if s == 0.0 => continue,
                            Mode::Traction => s.abs(),
                            Mode::Braking => -s.abs(),
                        };
                        out.push((tire.clone(), speed, mode, slip));
                    }
                }
            }
        }
        Ok(out)
    }
}

/// The id `synth` gives a test: `TIRE-LABEL-vSPEED-{fr,tr,br}SLIP‰`.
pub fn test_id(tire: &str, label: &str, speed: f64, mode: Mode, slip: f64) -> String {
    let short = match mode {
        Mode::FreeRolling => "fr",
        Mode::Traction => "tr",
        Mode::Braking => "br",
    };
    format!(
        "{tire}-{label}-v{speed}-{short}{:03.0}",
        (slip.abs() * 1000.0).round()
    )
}

/// What `synth` wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSummary {
    pub dir: PathBuf,
    pub n_tests: usize,
    /// Test ids whose contact has wet cells at the true parameters
    pub wet_tests: Vec<String>,
}

/// Errors of `synth`: a file problem, or a design the model cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{file}: test {test}: {source}")]
    Model {
        file: String,
        test: String,
        source: ModelError,
    },
}

fn relative(target: &Path, base: &Path) -> PathBuf {
    crate::io::relative_path(target, base)
}

fn fmt_num(v: f64) -> String {
    format!("{v}")
}

/// Generates the campaign a design file describes.
///
/// The campaign is written beside `out` and swapped in whole; an `out` holding files
/// `synth` did not write is refused unless `force` (see [`super::output`]).
pub fn synthesize(
    design_path: &Path,
    force: bool,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SynthSummary, SynthError> {
    let text = read_text(design_path)?;
    let d: DesignToml = parse_toml(design_path, &text)?;
    let base = design_path.parent().unwrap_or(Path::new("."));
    let bad = |msg: String| SynthError::Io(IoError::in_file(design_path, msg));
    let leading_edge = match d.leading_edge.as_deref() {
        None => LeadingEdge::FirstRow,
        Some(s) => LeadingEdge::parse(s)
            .ok_or_else(|| bad(format!("leading_edge = \"{s}\": first_row or last_row")))?,
    };
    check_noise(&d.noise, &bad)?;
    if let Some(rig) = &d.rig {
        for (k, v) in rig.sigmas() {
            if !(v.is_finite() && v >= 0.0) || (k.ends_with("_rel") && v >= 0.5) {
                return Err(bad(format!(
                    "{k} = {v}: expected a σ ≥ 0{}",
                    if k.ends_with("_rel") {
                        " and below 0.5 (a fraction)"
                    } else {
                        ""
                    }
                )));
            }
        }
    }
    let compounds_path = base.join(&d.compounds);
    let compounds = compounds::read(&compounds_path)?;
    let out_dir = base.join(&d.out);
    // one writer of the campaign folder, from here to the swap (crate::io::lock)
    let _lock = crate::io::lock::FolderLock::acquire(
        &out_dir,
        &format!("atiim synth {}", design_path.display()),
    )?;
    let truth = read_truth(&d, &compounds, &compounds_path, &bad)?;
    let mu_s = d
        .model
        .as_ref()
        .and_then(|m| m.mu_s)
        .unwrap_or(defaults::MU_S);
    let at = |offset: usize, msg: String| {
        IoError::at_line(design_path, crate::io::line_of(&text, offset), msg)
    };
    let model = d.model.as_ref();
    let (beta, variant) = crate::io::experiment::model_variant(
        model.and_then(|m| m.thermal.as_ref()),
        model.and_then(|m| m.beta.as_ref()),
        model.and_then(|m| m.observation.as_ref()),
        model.and_then(|m| m.weighting.as_ref()),
        &at,
    )?;
    let free_slip = d.free_rolling_slip.unwrap_or(-0.005);
    let plan = plan_tests(&d.conditions, &truth, free_slip, &bad)?;
    let s = Synth {
        design_path,
        d: &d,
        leading_edge,
        compounds: &compounds,
        compounds_path: &compounds_path,
        truth: &truth,
        mu_s,
        beta,
        variant,
        free_slip,
        kpa: pressure_unit("kPa").expect("kPa is known"),
        normal: Normal::new(0.0, 1.0).expect("unit normal"),
    };
    let mut rows = String::from(
        "test_id,tire,mode,load_N,inflation_kPa,tire_temp_C,ice_temp_C,speed_mps,slip,fx_N,fx_sigma_N,map,dT_meas_C,dT_sigma_C",
    );
    // A rig's runs are off their set-points: each row says which it aimed at
    rows.push_str(if d.rig.is_some() {
        ",condition,nominal_load_N,nominal_speed_mps,nominal_inflation_kPa,nominal_tire_temp_C,nominal_ice_temp_C\n"
    } else {
        "\n"
    });
    let mut wet_tests = Vec::new();
    let mut stage = super::output::Staging::begin(&out_dir, force)?;
    for (k, t) in plan.iter().enumerate() {
        progress(k, plan.len());
        s.synth_test(k, t, &mut rows, &mut wet_tests, &mut stage)?;
    }
    progress(plan.len(), plan.len());
    stage.write("tests.csv", rows.as_bytes())?;
    let meta = s.campaign_toml(&out_dir, &wet_tests, plan.len());
    stage.write("campaign.toml", meta.as_bytes())?;
    write_parquet(&mut stage, &out_dir, &bad)?;
    stage.commit()?;
    Ok(SynthSummary {
        dir: out_dir,
        n_tests: plan.len(),
        wet_tests,
    })
}

/// The `[noise]` table: each σ and threshold finite and ≥ 0, the force σ and the
/// saturation > 0.
fn check_noise(n: &NoiseToml, bad: &dyn Fn(String) -> SynthError) -> Result<(), SynthError> {
    for (k, v) in [
        ("noise.fx_sigma_rel", n.fx_sigma_rel),
        ("noise.dT_sigma_C", n.dT_sigma_C),
        ("noise.map_noise_rel", n.map_noise_rel),
        ("noise.map_threshold_kPa", n.map_threshold_kPa),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(format!("{k} = {v}: must be finite and ≥ 0")));
        }
    }
    if !(n.fx_sigma_rel > 0.0 && n.saturation_kPa > 0.0 && n.saturation_kPa.is_finite()) {
        return Err(bad(
            "noise.fx_sigma_rel and noise.saturation_kPa must be > 0".into(),
        ));
    }
    Ok(())
}

/// The `[truth.TIRE]` tables: each tire in the compounds, each key a model input.
fn read_truth(
    d: &DesignToml,
    compounds: &compounds::Compounds,
    compounds_path: &Path,
    bad: &dyn Fn(String) -> SynthError,
) -> Result<BTreeMap<String, BTreeMap<Param, f64>>, SynthError> {
    let mut truth: BTreeMap<String, BTreeMap<Param, f64>> = BTreeMap::new();
    for (tire, set) in &d.truth {
        compounds.tire(tire, compounds_path)?;
        let mut s = BTreeMap::new();
        for (k, v) in set {
            let p = Param::from_name(k)
                .ok_or_else(|| bad(format!("truth.{tire}.{k}: unknown model input")))?;
            s.insert(p, *v);
        }
        truth.insert(tire.clone(), s);
    }
    Ok(truth)
}

/// One planned test: its condition block, tire, speed (m/s), mode and signed slip
/// (the set-points), and its replicate number (None for a block of one run each).
struct Planned<'a> {
    c: &'a ConditionToml,
    tire: String,
    speed: f64,
    mode: Mode,
    slip: f64,
    replicate: Option<usize>,
}

/// The test list, in a fixed order; every tire of a condition needs its truth.
fn plan_tests<'a>(
    conditions: &'a [ConditionToml],
    truth: &BTreeMap<String, BTreeMap<Param, f64>>,
    free_slip: f64,
    bad: &dyn Fn(String) -> SynthError,
) -> Result<Vec<Planned<'a>>, SynthError> {
    let mut plan = Vec::new();
    for c in conditions {
        if let Some(tire) = c.tires.iter().find(|t| !truth.contains_key(*t)) {
            return Err(bad(format!(
                "condition {}: tire {tire} has no [truth.{tire}]",
                c.label
            )));
        }
        let n = c.replicates.unwrap_or(1);
        if n == 0 || n > 100 {
            return Err(bad(format!(
                "condition {}: replicates = {n}: expected 1 to 100 runs per test point",
                c.label
            )));
        }
        for (tire, speed, mode, slip) in c.tests(free_slip).map_err(bad)? {
            for r in 1..=n {
                plan.push(Planned {
                    c,
                    tire: tire.clone(),
                    speed,
                    mode,
                    slip,
                    replicate: (n > 1).then_some(r),
                });
            }
        }
    }
    Ok(plan)
}

/// A design being synthesized: its file, its checked settings and its truth.
struct Synth<'a> {
    design_path: &'a Path,
    d: &'a DesignToml,
    leading_edge: LeadingEdge,
    compounds: &'a compounds::Compounds,
    compounds_path: &'a Path,
    truth: &'a BTreeMap<String, BTreeMap<Param, f64>>,
    mu_s: f64,
    beta: f64,
    variant: Variant,
    free_slip: f64,
    /// The unit the maps are written in
    kpa: PressureUnit,
    normal: Normal<f64>,
}

/// A run's actual operating point (where a `[rig]` table moves it off the set-point).
struct Actual {
    /// N
    load: f64,
    /// m/s
    speed: f64,
    slip: f64,
    tire_temp_c: f64,
    ice_temp_c: f64,
}

impl Synth<'_> {
    /// The run's actual load, speed, slip and temperatures: the set-points, each moved
    /// by a normal draw of the `[rig]` σ (no draw without the table, so a design
    /// without it writes the bytes it always wrote). The slip keeps the mode's sign
    /// and the ice stays below 0 °C (−0.05 °C at most), as on a rig that holds them.
    fn actual(&self, t: &Planned, rng: &mut ChaCha8Rng) -> Actual {
        let c = t.c;
        let exact = Actual {
            load: c.load_N,
            speed: t.speed,
            slip: t.slip,
            tire_temp_c: c.tire_temp_C,
            ice_temp_c: c.ice_temp_C,
        };
        let Some(rig) = &self.d.rig else {
            return exact;
        };
        let [(_, load), (_, speed), (_, temp), (_, slip), _, _] = rig.sigmas();
        let mut z = || -> f64 { self.normal.sample(rng) };
        let moved_slip = t.slip + slip * z();
        Actual {
            load: c.load_N * (1.0 + load * z()),
            speed: t.speed * (1.0 + speed * z()),
            slip: match t.mode {
                Mode::Braking => moved_slip.min(-1e-4),
                Mode::Traction => moved_slip.max(1e-4),
                Mode::FreeRolling => moved_slip,
            },
            tire_temp_c: c.tire_temp_C + temp * z(),
            ice_temp_c: (c.ice_temp_C + temp * z()).min(-0.05),
        }
    }

    /// An error in the design file.
    fn bad(&self, msg: String) -> SynthError {
        SynthError::Io(IoError::in_file(self.design_path, msg))
    }

    /// Synthesizes test `k` of the plan: its map (staged), its row of tests.csv
    /// (appended to `rows`), and its id in `wet_tests` where its contact is wet.
    fn synth_test(
        &self,
        k: usize,
        t: &Planned,
        rows: &mut String,
        wet_tests: &mut Vec<String>,
        stage: &mut super::output::Staging,
    ) -> Result<(), SynthError> {
        let (d, n, leading_edge) = (self.d, &self.d.noise, self.leading_edge);
        let c = t.c;
        let id = match t.replicate {
            None => test_id(&t.tire, &c.label, t.speed, t.mode, t.slip),
            Some(r) => format!(
                "{}-r{r}",
                test_id(&t.tire, &c.label, t.speed, t.mode, t.slip)
            ),
        };
        // The id names the map file: a label with `/` or `..` may not move it.
        crate::io::checks::name(&id)
            .map_err(|why| self.bad(format!("condition {}: test id: {why}", c.label)))?;
        let mut rng =
            ChaCha8Rng::seed_from_u64(d.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k as u64);
        let actual = self.actual(t, &mut rng);
        let spec = PatchSpec {
            load: actual.load,
            inflation: crate::units::from_kpa(c.inflation_kPa),
            slip: actual.slip,
            grid: TEKSCAN_3150,
            noise_rel: n.map_noise_rel,
            threshold: crate::units::from_kpa(n.map_threshold_kPa),
            saturation: crate::units::from_kpa(n.saturation_kPa),
            seed: rand::RngCore::next_u64(&mut rng),
        };
        let map = leading_edge.orient(synthetic_map(&spec));
        let map_name = format!("maps/{id}.csv");
        let map_text = tekscan::to_export_text(
            std::slice::from_ref(&map),
            self.kpa,
            &format!("{id}.csv"),
            "3150 (SYNTHETIC: atiim synth)",
            n.map_threshold_kPa,
        );
        // The model sees the map exactly as the workbench will read it back.
        let read_back = leading_edge.orient(
            tekscan::parse(&map_text, Path::new(&map_name))?
                .pressure_map(FrameChoice::Mean, Path::new(&map_name))?,
        );
        let model_err = |source| SynthError::Model {
            file: self.design_path.display().to_string(),
            test: id.clone(),
            source,
        };
        let patch = ContactPatch::new(&read_back, 0.0).map_err(model_err)?;
        let tc = self.compounds.tire(&t.tire, self.compounds_path)?;
        let (rubber, _) = tc.compound.at(actual.tire_temp_c + ZERO_CELSIUS_K);
        let set = &self.truth[&t.tire];
        for p in [Param::F, Param::D] {
            if !set.contains_key(&p) {
                return Err(self.bad(format!("truth.{}: needs {}", t.tire, p.name())));
            }
        }
        // The design's [model] and its truth are the experiment layer (truth wins).
        let mut experiment = Values::from([(Param::MuS, self.mu_s), (Param::Beta, self.beta)]);
        experiment.extend(set.iter().map(|(&p, &v)| (p, v)));
        let layers = Layers {
            experiment,
            variant: self.variant,
            ..Layers::default()
        };
        let params = layers
            .resolve(tc, rubber)
            .map_err(|e| self.bad(format!("truth.{}: {e}", t.tire)))?
            .params;
        let op = Operation::from_celsius(actual.speed, actual.slip, actual.ice_temp_c);
        let o = evaluate(&patch, &op, &params, &FilmSolver::Approx).map_err(model_err)?;
        if o.n_wet > 0 {
            wet_tests.push(id.clone());
        }
        let load = actual.load;
        let sigma = n.fx_sigma_rel * load;
        let noise = sigma * self.normal.sample(&mut rng);
        // the run's own force: the model's, off by this run's between-run draw
        let model_fx = match self.variant.observation {
            Observation::Direct => {
                let magnitude = o.mu_total * load;
                if t.mode == Mode::Traction {
                    magnitude
                } else {
                    -magnitude
                }
            }
            Observation::Brush => {
                let f_brush = o.brush_force.unwrap_or(f64::NAN);
                let free = t.mode == Mode::FreeRolling;
                signed_force(actual.slip, f_brush, free, params.f_rr, load)
            }
        };
        // the direct observation's noise is on the magnitude, with the test's sign
        let sign = match self.variant.observation {
            Observation::Direct if t.mode != Mode::Traction => -1.0,
            _ => 1.0,
        };
        let (fx, sigma) = match &d.rig {
            None => (model_fx + sign * noise, sigma),
            Some(rig) => {
                let [_, _, _, _, (_, rel), (_, abs)] = rig.sigmas();
                let eps = rel * self.normal.sample(&mut rng);
                let off = abs * self.normal.sample(&mut rng);
                let fx = model_fx * (1.0 + eps) + sign * (off + noise);
                let sigma = if rig.sigma_includes_between_run == Some(true) {
                    (sigma * sigma + (rel * model_fx).powi(2) + abs * abs).sqrt()
                } else {
                    sigma
                };
                (fx, sigma)
            }
        };
        let (dt_meas, dt_sigma) = if c.thermocouple && n.dT_sigma_C > 0.0 {
            let v = o.dt_mean + n.dT_sigma_C * self.normal.sample(&mut rng);
            (fmt_num(v), fmt_num(n.dT_sigma_C))
        } else {
            (String::new(), String::new())
        };
        let _ = write!(
            rows,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            quote(&id),
            quote(&t.tire),
            t.mode.name(),
            fmt_num(load),
            fmt_num(c.inflation_kPa),
            fmt_num(actual.tire_temp_c),
            fmt_num(actual.ice_temp_c),
            fmt_num(actual.speed),
            fmt_num(actual.slip),
            fmt_num(fx),
            fmt_num(sigma),
            map_name,
            dt_meas,
            dt_sigma
        );
        if d.rig.is_some() {
            let _ = write!(
                rows,
                ",{},{},{},{},{},{}",
                quote(&c.label),
                fmt_num(c.load_N),
                fmt_num(t.speed),
                fmt_num(c.inflation_kPa),
                fmt_num(c.tire_temp_C),
                fmt_num(c.ice_temp_C)
            );
        }
        rows.push('\n');
        stage.write(&map_name, map_text.as_bytes())?;
        Ok(())
    }

    /// campaign.toml: the campaign's keys, the `[synthesis]` settings and the truth
    /// (`n_tests` tests, those in `wet_tests` with wet contact).
    fn campaign_toml(&self, out_dir: &Path, wet_tests: &[String], n_tests: usize) -> String {
        let (d, n, variant, beta) = (self.d, &self.d.noise, self.variant, self.beta);
        let wet_note = if wet_tests.is_empty() {
            format!("No test has wet contact at the true parameters (all {n_tests} tests dry).")
        } else {
            format!(
                "Wet contact at the true parameters in {} of {} tests: {}.",
                wet_tests.len(),
                n_tests,
                wet_tests.join(", ")
            )
        };
        let mut meta = String::new();
        let design_rel = relative(self.design_path, out_dir);
        let _ = writeln!(
            meta,
            "# SYNTHETIC campaign written by `atiim synth` from {}:",
            design_rel.display()
        );
        let _ = writeln!(
            meta,
            "# maps, forces and thermocouple readings are generated, not measured."
        );
        let _ = writeln!(meta, "name = {}", toml_str(&d.name));
        let _ = writeln!(
            meta,
            "description = {}",
            toml_str(&format!("{} {}", d.description.trim(), wet_note))
        );
        let _ = writeln!(meta, "synthetic = true");
        let _ = writeln!(meta, "leading_edge = \"{}\"", self.leading_edge.name());
        let rel = relative(self.compounds_path, out_dir);
        let _ = writeln!(meta, "compounds = {}", toml_str(&rel.to_string_lossy()));
        let _ = writeln!(meta, "\n[synthesis]");
        let _ = writeln!(
            meta,
            "generator = \"atiim {} synth\"",
            env!("CARGO_PKG_VERSION")
        );
        let _ = writeln!(meta, "seed = {}", d.seed);
        let _ = writeln!(meta, "film = \"approx\"");
        let _ = writeln!(meta, "mu_s = {}", fmt_num(self.mu_s));
        match variant.beta {
            HeatPartition::Number => {
                let _ = writeln!(meta, "beta = {}", fmt_num(beta));
            }
            HeatPartition::Effusivity => {
                let _ = writeln!(meta, "beta = \"effusivity\"");
            }
        }
        let _ = writeln!(meta, "thermal = \"{}\"", variant.thermal.name());
        let _ = writeln!(meta, "observation = \"{}\"", variant.observation.name());
        let _ = writeln!(meta, "weighting = \"{}\"", variant.weighting.name());
        let _ = writeln!(meta, "free_rolling_slip = {}", fmt_num(self.free_slip));
        let _ = writeln!(meta, "fx_sigma_rel = {}", fmt_num(n.fx_sigma_rel));
        let _ = writeln!(meta, "dT_sigma_C = {}", fmt_num(n.dT_sigma_C));
        let _ = writeln!(meta, "map_noise_rel = {}", fmt_num(n.map_noise_rel));
        let _ = writeln!(meta, "map_threshold_kPa = {}", fmt_num(n.map_threshold_kPa));
        let _ = writeln!(meta, "saturation_kPa = {}", fmt_num(n.saturation_kPa));
        if let Some(rig) = &d.rig {
            for (k, v) in rig.sigmas() {
                let _ = writeln!(meta, "{} = {}", k.replace('.', "_"), fmt_num(v));
            }
            let _ = writeln!(
                meta,
                "rig_sigma_includes_between_run = {}",
                rig.sigma_includes_between_run == Some(true)
            );
        }
        for (tire, set) in self.truth {
            let _ = writeln!(meta, "\n[truth.{}]", crate::io::toml_key(tire));
            for (p, v) in set {
                let _ = writeln!(meta, "{} = {:e}", p.name(), v);
            }
        }
        meta
    }
}

/// tests.parquet: the staged campaign loaded back (so the table is exactly what the
/// workbench reads) and written as Parquet, for pandas, polars and R.
fn write_parquet(
    stage: &mut super::output::Staging,
    out_dir: &Path,
    bad: &dyn Fn(String) -> SynthError,
) -> Result<(), SynthError> {
    let (camp, problems) = crate::io::campaign::load(stage.path(), false);
    let Some(mut camp) = camp else {
        let first = problems
            .errors()
            .next()
            .map(ToString::to_string)
            .unwrap_or_default();
        return Err(bad(format!(
            "the campaign written does not load back: {first}"
        )));
    };
    let mut bytes = Vec::new();
    polars::prelude::ParquetWriter::new(&mut bytes)
        .finish(&mut camp.table)
        .map_err(|e| {
            IoError::in_file(
                &out_dir.join("tests.parquet"),
                format!("cannot write the table: {e}"),
            )
        })?;
    stage.write("tests.parquet", &bytes)?;
    Ok(())
}

/// A TOML basic string.
fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}
