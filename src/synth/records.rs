//! Synthetic raw rig records with known truth: one time series per test of a
//! synthetic campaign, as a rig would log it, with the recipe that imports them
//! (`atiim import`, docs/formats.md "An import recipe").
//!
//! The rule. The true steady values of a run are the campaign's set-points
//! (`load_N`, `speed_mps`, `slip`, temperatures) and the **noise-free** forward
//! model at the campaign's `[truth]` on its map, with the model variant its
//! `[synthesis]` records (film, thermal reading, observation, weighting, μ_s, β):
//! F_x as the observation predicts it, and the mean ΔT over the contact where the
//! test has thermocouples. Each record samples t_k = k/rate for `duration_s`
//! (k = 0…n−1), with e(t) = exp(−t/τ_settle) the settling transient and
//! d(t) = drift·(t − t_c)/duration a linear drift centred on t_c, the middle of
//! the expected window [`SETTLING_S`, duration]:
//!
//! - F_x = F_true·(1 − e) + a_k, a AR(1): a_k = φ a_{k−1} + ε_k with a stationary
//!   σ = `fx_noise_rel`·F_z (started in its stationary law);
//! - F_z = F_z,true·(1 − 0.05 e)(1 + d) + white noise of σ `fz_noise_rel`·F_z;
//! - V_true = V·(1 − 0.1 e)(1 − d), recorded with relative white noise
//!   `v_noise_rel`;
//! - ω = V_true·(1 + s(1 − e))/R_e with relative white noise `omega_noise_rel`,
//!   so that Eq. 30 gives back s;
//! - thermocouple i of m: T_i = base + ΔT_true·w_i·(1 − e) + white noise
//!   `thermocouple_noise_C`, weights w_i = 1 ± 0.2 spread evenly with mean 1, base
//!   the ice temperature.
//!
//! Runs alternate between three layouts: TYDEX in N, m/s, rad/s, °C (even runs);
//! a comma-separated series with a units row in the same units (runs 1, 5, 9, …);
//! one in kN, km/h, rpm and K (runs 3, 7, …). Every draw comes from a ChaCha
//! stream seeded by (seed, run index): the same campaign and settings give the same
//! bytes. Every file written says SYNTHETIC and how its truth was made.

use super::campaign::SynthError;
use crate::io::atomic::write_atomic;
use crate::io::campaign::{self as loader, Campaign, Mode};
use crate::io::csv::quote;
use crate::io::{line_of, read_text, relative_path, IoError};
use crate::model::brush::signed_force;
use crate::model::contact::ContactPatch;
use crate::model::friction::FilmSolver;
use crate::model::inputs::{defaults, Operation, Param};
use crate::model::pipeline::evaluate;
use crate::model::variant::{Observation, Variant};
use crate::resolve::{Layers, Values};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The settling time the recipe's window rule waits, s (the drift is centred on
/// the middle of [SETTLING_S, duration]).
pub const SETTLING_S: f64 = 2.0;

/// How the records are drawn (SI; relative σ are fractions).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSettings {
    pub seed: u64,
    /// samples per second
    pub rate_hz: f64,
    /// s
    pub duration_s: f64,
    /// the effective rolling radius ω is made with, m
    pub r_e: f64,
    /// time constant of the settling transient, s
    pub settle_tau_s: f64,
    /// AR(1) coefficient of F_x's noise, per sample (the shipped 0.81 at 50 Hz is
    /// 0.9 at 100 Hz: the same correlation time, τ_int ≈ 0.19 s)
    pub fx_phi: f64,
    /// stationary σ of F_x's noise / F_z
    pub fx_noise_rel: f64,
    pub fz_noise_rel: f64,
    pub v_noise_rel: f64,
    pub omega_noise_rel: f64,
    /// relative change of F_z (up) and V (down) over the record
    pub drift_rel: f64,
    /// σ of each thermocouple reading, K
    pub thermocouple_noise_c: f64,
    /// thermocouples per run
    pub thermocouples: usize,
    /// σ of the run-to-run scatter of the steady F_x, relative (a real rig's
    /// repeatability: ice preparation, wear; 0 for none): run k's steady force is
    /// the model's times (1 + ε_k), ε_k drawn from its own stream (seed, k), so the
    /// other draws stay as they were
    pub between_run_rel: f64,
    /// The recipe's `out` (the campaign folder `atiim report` imports it into,
    /// relative to the recipe), or None
    pub recipe_out: Option<String>,
}

impl Default for RecordSettings {
    /// The shipped set's (datasets/raw/rig-table3): 50 Hz over 40 s keeps its 180
    /// records near 19 MB (100 Hz would double that); the seed is the source
    /// campaign's; runs scatter by 2 % (a rig's repeatability).
    fn default() -> Self {
        RecordSettings {
            seed: 20_200_602,
            rate_hz: 50.0,
            duration_s: 40.0,
            r_e: 0.3,
            settle_tau_s: 0.3,
            fx_phi: 0.81,
            fx_noise_rel: 0.003,
            fz_noise_rel: 0.001,
            v_noise_rel: 0.0004,
            omega_noise_rel: 0.0004,
            drift_rel: 0.004,
            thermocouple_noise_c: 0.05,
            thermocouples: 2,
            between_run_rel: 0.02,
            recipe_out: None,
        }
    }
}

/// A run's true steady values: the set-points and the noise-free model values.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueRun {
    pub test_id: String,
    pub tire: String,
    pub mode: Mode,
    /// N
    pub load: f64,
    pub inflation_kpa: f64,
    pub tire_temp_c: f64,
    pub ice_temp_c: f64,
    /// m/s
    pub speed: f64,
    /// Eq. 30's s
    pub slip: f64,
    /// N, signed as measured
    pub fx: f64,
    /// mean ΔT over the contact, K, where the test has thermocouples
    pub dt: Option<f64>,
    /// the campaign's map, resolved
    pub map: PathBuf,
    /// the campaign's condition label and nominal set-points, where it records them
    pub condition: Option<String>,
    pub nominal: loader::Nominal,
}

/// A synthetic campaign read for its records: the campaign, its `[synthesis]`
/// table and each test's true values.
pub struct Source {
    pub campaign: Campaign,
    pub synthesis: toml::Table,
    pub runs: Vec<TrueRun>,
}

#[derive(serde::Deserialize)]
struct SynthesisOnly {
    synthesis: Option<SynthesisModel>,
}

#[derive(serde::Deserialize)]
struct SynthesisModel {
    film: Option<String>,
    mu_s: Option<f64>,
    beta: Option<toml::Spanned<crate::io::experiment::BetaToml>>,
    thermal: Option<toml::Spanned<String>>,
    observation: Option<toml::Spanned<String>>,
    weighting: Option<toml::Spanned<String>>,
}

impl Source {
    /// Reads a synthetic campaign and computes each test's true values (module
    /// rule). Err: the campaign does not load, is not synthetic, lacks a tire's
    /// truth or a `[synthesis]` the model can run, or the model fails on a test.
    pub fn read(dir: &Path) -> Result<Source, SynthError> {
        let (campaign, problems) = loader::load(dir, false);
        let toml_path = dir.join("campaign.toml");
        let bad = |m: String| SynthError::Io(IoError::in_file(&toml_path, m));
        let Some(campaign) = campaign else {
            let first = problems.errors().next().map(ToString::to_string);
            return Err(bad(format!(
                "the campaign does not load: {}",
                first.unwrap_or_default()
            )));
        };
        if !campaign.meta.synthetic {
            return Err(bad(
                "synthetic records need a synthetic campaign (synthetic = true, [truth])".into(),
            ));
        }
        let text = read_text(&toml_path)?;
        let table: toml::Table = crate::io::parse_toml(&toml_path, &text)?;
        let synthesis = match table.get("synthesis") {
            Some(toml::Value::Table(t)) => t.clone(),
            _ => {
                return Err(bad(
                    "no [synthesis] table: the model variant is unknown".into()
                ))
            }
        };
        let only: SynthesisOnly = crate::io::parse_toml(&toml_path, &text)?;
        let model = only
            .synthesis
            .ok_or_else(|| bad("no [synthesis] table".into()))?;
        if model.film.as_deref().is_some_and(|f| f != "approx") {
            return Err(bad(
                "[synthesis] film: only the closed-form film (\"approx\") is supported".into(),
            ));
        }
        let at = |offset: usize, m: String| IoError::at_line(&toml_path, line_of(&text, offset), m);
        let (beta, variant) = crate::io::experiment::model_variant(
            model.thermal.as_ref(),
            model.beta.as_ref(),
            model.observation.as_ref(),
            model.weighting.as_ref(),
            &at,
        )?;
        let mu_s = model.mu_s.unwrap_or(defaults::MU_S);
        let model = Model {
            campaign: &campaign,
            file: &toml_path,
            mu_s,
            beta,
            variant,
        };
        let runs = campaign
            .tests
            .par_iter()
            .map(|t| model.true_run(t))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Source {
            campaign,
            synthesis,
            runs,
        })
    }
}

/// The forward model as the campaign was synthesized with it.
struct Model<'a> {
    campaign: &'a Campaign,
    file: &'a Path,
    mu_s: f64,
    beta: f64,
    variant: Variant,
}

impl Model<'_> {
    fn true_run(&self, t: &loader::TestPoint) -> Result<TrueRun, SynthError> {
        let c = self.campaign;
        let model_err = |source| SynthError::Model {
            file: self.file.display().to_string(),
            test: t.id.clone(),
            source,
        };
        let truth = c.meta.truth.get(&t.tire).ok_or_else(|| {
            SynthError::Io(IoError::in_file(
                self.file,
                format!("no [truth.{}] for test {}", t.tire, t.id),
            ))
        })?;
        let patch = ContactPatch::new(&c.map(t)?, 0.0).map_err(model_err)?;
        let tc = c.compounds.tire(&t.tire, &c.meta.compounds)?;
        let (rubber, _) = tc.compound.at(crate::units::from_celsius(t.tire_temp_c));
        let mut experiment = Values::from([(Param::MuS, self.mu_s), (Param::Beta, self.beta)]);
        experiment.extend(truth.iter().map(|(&p, &v)| (p, v)));
        let layers = Layers {
            experiment,
            variant: self.variant,
            ..Layers::default()
        };
        let params = layers
            .resolve(tc, rubber)
            .map_err(|e| {
                SynthError::Io(IoError::in_file(
                    self.file,
                    format!("truth.{}: {e}", t.tire),
                ))
            })?
            .params;
        let op = Operation::from_celsius(t.speed, t.slip, t.ice_temp_c);
        let o = evaluate(&patch, &op, &params, &FilmSolver::Approx).map_err(model_err)?;
        let fx = match self.variant.observation {
            Observation::Direct => {
                let m = o.mu_total * t.load;
                if t.mode == Mode::Traction {
                    m
                } else {
                    -m
                }
            }
            Observation::Brush => signed_force(
                t.slip,
                o.brush_force.unwrap_or(f64::NAN),
                t.mode == Mode::FreeRolling,
                params.f_rr,
                t.load,
            ),
        };
        Ok(TrueRun {
            test_id: t.id.clone(),
            tire: t.tire.clone(),
            mode: t.mode,
            load: t.load,
            inflation_kpa: crate::units::to_kpa(t.inflation),
            tire_temp_c: t.tire_temp_c,
            ice_temp_c: t.ice_temp_c,
            speed: t.speed,
            slip: t.slip,
            fx,
            dt: t.dt_meas.map(|_| o.dt_mean),
            map: t.map.clone(),
            condition: t.condition.clone(),
            nominal: t.nominal,
        })
    }
}

/// A record's file layout (module rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// TYDEX, N, m/s, rad/s, °C
    Tydex,
    /// comma-separated with a units row, N, m/s, rad/s, °C
    CsvSi,
    /// comma-separated with a units row, kN, km/h, rpm, K
    CsvOther,
}

impl Layout {
    /// The layout of run `k` (from 0).
    pub fn of_run(k: usize) -> Layout {
        match k % 4 {
            0 | 2 => Layout::Tydex,
            1 => Layout::CsvSi,
            _ => Layout::CsvOther,
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            Layout::Tydex => "tdx",
            _ => "csv",
        }
    }
}

/// The samples of one record, SI (temperatures °C).
pub struct Samples {
    pub t: Vec<f64>,
    pub fx: Vec<f64>,
    pub fz: Vec<f64>,
    pub v: Vec<f64>,
    pub omega: Vec<f64>,
    /// one series per thermocouple (none without ΔT)
    pub thermocouples: Vec<Vec<f64>>,
}

/// Run `k`'s steady F_x, N: the model's off by the run's between-run draw.
pub fn run_fx(run: &TrueRun, s: &RecordSettings, k: usize) -> f64 {
    if s.between_run_rel == 0.0 {
        return run.fx;
    }
    let mut rng =
        ChaCha8Rng::seed_from_u64(s.seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ (k as u64 + 1));
    let z: f64 = StandardNormal.sample(&mut rng);
    run.fx * (1.0 + s.between_run_rel * z)
}

/// Draws run `k`'s samples (module rule).
pub fn samples(run: &TrueRun, s: &RecordSettings, k: usize) -> Samples {
    let fx_run = run_fx(run, s, k);
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ k as u64);
    let mut z = || -> f64 { StandardNormal.sample(&mut rng) };
    let n = (s.rate_hz * s.duration_s).round() as usize;
    let t_c = 0.5 * (SETTLING_S + s.duration_s);
    let sd_fx = s.fx_noise_rel * run.load;
    let innovation = sd_fx * (1.0 - s.fx_phi * s.fx_phi).sqrt();
    let m = if run.dt.is_some() { s.thermocouples } else { 0 };
    let weight = |i: usize| {
        if m > 1 {
            1.0 + 0.2 * (2.0 * i as f64 / (m - 1) as f64 - 1.0)
        } else {
            1.0
        }
    };
    let mut out = Samples {
        t: Vec::with_capacity(n),
        fx: Vec::with_capacity(n),
        fz: Vec::with_capacity(n),
        v: Vec::with_capacity(n),
        omega: Vec::with_capacity(n),
        thermocouples: vec![Vec::with_capacity(n); m],
    };
    let mut a = sd_fx * z();
    for i in 0..n {
        let t = i as f64 / s.rate_hz;
        let e = (-t / s.settle_tau_s).exp();
        let d = s.drift_rel * (t - t_c) / s.duration_s;
        let v_true = run.speed * (1.0 - 0.1 * e) * (1.0 - d);
        out.t.push(t);
        out.fx.push(fx_run * (1.0 - e) + a);
        out.fz
            .push(run.load * ((1.0 - 0.05 * e) * (1.0 + d) + s.fz_noise_rel * z()));
        out.v.push(v_true * (1.0 + s.v_noise_rel * z()));
        out.omega
            .push(v_true * (1.0 + run.slip * (1.0 - e)) / s.r_e * (1.0 + s.omega_noise_rel * z()));
        for (j, tc) in out.thermocouples.iter_mut().enumerate() {
            let rise = run.dt.unwrap_or(0.0) * weight(j) * (1.0 - e);
            tc.push(run.ice_temp_c + rise + s.thermocouple_noise_c * z());
        }
        a = s.fx_phi * a + innovation * z();
    }
    out
}

/// The file names of the channels (the same in every layout).
pub const CHANNELS: [&str; 5] = ["TIME", "FX", "FZW", "VX", "OMEGA"];

/// Thermocouple `j`'s file name (from 0).
pub fn thermocouple_name(j: usize) -> String {
    format!("T{}", j + 1)
}

/// The lines that say what a record is (prefixed by the layout's comment mark).
fn provenance(run: &TrueRun, s: &RecordSettings, source: &str) -> Vec<String> {
    vec![
        format!("SYNTHETIC raw rig record of test {} (atiim synth::records, seed {}): generated, not measured.", run.test_id, s.seed),
        format!("True steady values: the set-points of {source} and the noise-free forward model at its [truth] on its map:"),
        format!(
            "F_x = {} N, F_z = {} N, V = {} m/s, slip = {} (Eq. 30, R_e = {} m){}.",
            run.fx,
            run.load,
            run.speed,
            run.slip,
            s.r_e,
            run.dt.map_or(String::new(), |d| format!(", mean ΔT = {d} K"))
        ),
    ]
}

/// The text of run `k`'s record in `layout` (`source`: the campaign, for the
/// header).
pub fn record_text(
    run: &TrueRun,
    layout: Layout,
    s: &RecordSettings,
    k: usize,
    source: &str,
) -> String {
    let x = samples(run, s, k);
    let m = x.thermocouples.len();
    let mut out = String::with_capacity(x.t.len() * 56);
    let rpm = 60.0 / (2.0 * std::f64::consts::PI);
    match layout {
        Layout::Tydex => {
            for l in provenance(run, s, source) {
                let _ = writeln!(out, "! {l}");
            }
            let _ = writeln!(
                out,
                "**HEADER\nRELEASE   TYDEX format 1.3\nMEASID    {}\nSUPPLIER  atiim (SYNTHETIC)",
                run.test_id
            );
            let _ = writeln!(
                out,
                "**CONSTANTS\nRE        Effective rolling radius   m      {}",
                s.r_e
            );
            let _ = writeln!(out, "**MEASURCHANNELS");
            let _ = writeln!(out, "TIME      Time                       s      1");
            let _ = writeln!(out, "FX        Longitudinal force         N      1");
            let _ = writeln!(out, "FZW       Vertical force             N      1");
            let _ = writeln!(out, "VX        Carriage speed             m/s    1");
            let _ = writeln!(out, "OMEGA     Wheel angular speed        rad/s  1");
            for j in 0..m {
                let _ = writeln!(
                    out,
                    "{:<9} Thermocouple {}             degC   1",
                    thermocouple_name(j),
                    j + 1
                );
            }
            let _ = writeln!(out, "**MEASURDATA");
        }
        Layout::CsvSi | Layout::CsvOther => {
            for l in provenance(run, s, source) {
                let _ = writeln!(out, "# {l}");
            }
            let mut names: Vec<String> = CHANNELS.iter().map(|c| c.to_string()).collect();
            names.extend((0..m).map(thermocouple_name));
            let _ = writeln!(out, "{}", names.join(","));
            let units = if layout == Layout::CsvSi {
                ["s", "N", "N", "m/s", "rad/s", "degC"]
            } else {
                ["s", "kN", "kN", "km/h", "rpm", "K"]
            };
            let mut row: Vec<&str> = units[..5].to_vec();
            row.extend(std::iter::repeat_n(units[5], m));
            let _ = writeln!(out, "{}", row.join(","));
        }
    }
    let sep = if layout == Layout::Tydex { ' ' } else { ',' };
    for i in 0..x.t.len() {
        let _ = match layout {
            Layout::Tydex | Layout::CsvSi => write!(
                out,
                "{:.2}{sep}{:.1}{sep}{:.1}{sep}{:.5}{sep}{:.5}",
                x.t[i], x.fx[i], x.fz[i], x.v[i], x.omega[i]
            ),
            Layout::CsvOther => write!(
                out,
                "{:.2}{sep}{:.5}{sep}{:.5}{sep}{:.5}{sep}{:.5}",
                x.t[i],
                x.fx[i] / 1e3,
                x.fz[i] / 1e3,
                x.v[i] * 3.6,
                x.omega[i] * rpm
            ),
        };
        for tc in &x.thermocouples {
            let _ = match layout {
                Layout::CsvOther => write!(out, "{sep}{:.2}", crate::units::from_celsius(tc[i])),
                _ => write!(out, "{sep}{:.2}", tc[i]),
            };
        }
        out.push('\n');
    }
    if layout == Layout::Tydex {
        out.push_str("**END\n");
    }
    out
}

/// Writes the records of `runs` into `out/records/`, with `out/recipe.toml` (the
/// recipe that imports them) and `out/truth.csv` (their true steady values).
/// `runs` is the source's runs or a part of it; run k of the slice gets layout
/// [`Layout::of_run`]`(k)` and stream k.
pub fn write_raw_set(
    src: &Source,
    runs: &[TrueRun],
    out: &Path,
    s: &RecordSettings,
) -> Result<(), SynthError> {
    let source = relative_path(&src.campaign.dir, out)
        .to_string_lossy()
        .replace('\\', "/");
    let texts: Vec<(String, String)> = runs
        .par_iter()
        .enumerate()
        .map(|(k, run)| {
            let layout = Layout::of_run(k);
            (
                format!("records/{}.{}", run.test_id, layout.extension()),
                record_text(run, layout, s, k, &source),
            )
        })
        .collect();
    for (rel, text) in &texts {
        write_atomic(&out.join(rel), text.as_bytes())?;
    }
    write_atomic(
        &out.join("truth.csv"),
        truth_csv(runs, s, &source).as_bytes(),
    )?;
    let files: Vec<&str> = texts.iter().map(|(r, _)| r.as_str()).collect();
    write_atomic(
        &out.join("recipe.toml"),
        recipe_toml(src, runs, &files, out, s, &source)?.as_bytes(),
    )?;
    Ok(())
}

/// `truth.csv`: each run's true steady values.
fn truth_csv(runs: &[TrueRun], s: &RecordSettings, source: &str) -> String {
    let mut t = format!(
        "# SYNTHETIC: the true steady values of the records in records/ (atiim synth::records, seed {}):\n\
         # the set-points of {source} and the noise-free forward model at its [truth] on its maps\n\
         # (fx_N); fx_run_N is the run's own steady force, fx_N off by its between-run draw\n\
         # (relative σ {}).\n\
         test_id,tire,mode,load_N,speed_mps,slip,fx_N,fx_run_N,dT_C\n",
        s.seed, s.between_run_rel
    );
    for (k, r) in runs.iter().enumerate() {
        let _ = writeln!(
            t,
            "{},{},{},{},{},{},{},{},{}",
            quote(&r.test_id),
            quote(&r.tire),
            r.mode.name(),
            r.load,
            r.speed,
            r.slip,
            r.fx,
            run_fx(r, s, k),
            r.dt.map_or(String::new(), |d| d.to_string())
        );
    }
    t
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// The recipe importing the records `files` (relative to `out`) of `runs`.
fn recipe_toml(
    src: &Source,
    runs: &[TrueRun],
    files: &[&str],
    out: &Path,
    s: &RecordSettings,
    source: &str,
) -> Result<String, SynthError> {
    let meta = &src.campaign.meta;
    let rel = |p: &Path| relative_path(p, out).to_string_lossy().replace('\\', "/");
    let mut r = String::new();
    let _ = writeln!(
        r,
        "# SYNTHETIC raw records of the campaign {source}, written by atiim synth::records"
    );
    let _ = writeln!(r, "# (seed {}); regenerate with", s.seed);
    let _ = writeln!(
        r,
        "#   cargo test --release --test import -- --ignored write_shipped_raw_set"
    );
    let _ = writeln!(r, "# and import with");
    let _ = writeln!(r, "#   atiim import datasets/raw/rig-table3/recipe.toml");
    let _ = writeln!(r, "name = {}", toml_str(&format!("{}-raw", meta.name)));
    if let Some(out) = &s.recipe_out {
        let _ = writeln!(
            r,
            "# the campaign `atiim report` imports these records into (again when they change)"
        );
        let _ = writeln!(r, "out = {}", toml_str(out));
    }
    let description = format!(
        "SYNTHETIC. Raw rig records of the synthetic campaign `{}` ({source}), one per test, {} s at {} Hz: \
         the true steady values are that campaign's set-points and the noise-free forward model at its [truth] \
         on its maps (truth.csv), not its tests.csv forces; each run's steady F_x off the model's by a \
         run-to-run scatter of {} % (truth.csv fx_run_N); F_x with AR(1) noise (φ = {}, σ = {} % of F_z), \
         F_z and V with small white noise and a slow linear drift, ω from V and slip by Eq. 30 with R_e = {} m, \
         {} thermocouples; a settling transient over the first {} s. Maps are the campaign's.",
        meta.name,
        s.duration_s,
        s.rate_hz,
        100.0 * s.between_run_rel,
        s.fx_phi,
        100.0 * s.fx_noise_rel,
        s.r_e,
        s.thermocouples,
        SETTLING_S
    );
    let _ = writeln!(r, "description = {}", toml_str(&description));
    let _ = writeln!(r, "compounds = {}", toml_str(&rel(&meta.compounds)));
    let _ = writeln!(r, "synthetic = true");
    let _ = writeln!(r, "leading_edge = \"{}\"", meta.leading_edge.name());
    let _ = writeln!(r, "slip_convention = \"traction_positive\"");
    let all_dt = runs.iter().all(|t| t.dt.is_some());
    let tcs: Vec<String> = (0..s.thermocouples)
        .map(|j| toml_str(&thermocouple_name(j)))
        .collect();
    let tc_list = format!("thermocouples = [{}]", tcs.join(", "));
    let _ = writeln!(r, "\n[defaults]");
    let _ = writeln!(r, "format = \"tydex\"");
    let _ = writeln!(r, "r_e_m = {}", s.r_e);
    let _ = writeln!(
        r,
        "fx_resolution_N = 0.1            # one count as written (0.1 N; 0.01 N in the kN files)"
    );
    let _ = writeln!(r, "thermocouple_resolution_C = 0.01 # one count as written");
    let _ = writeln!(
        r,
        "window = {{ settling_s = {SETTLING_S:?}, fz_rel = 0.02, v_rel = 0.02, slip_abs = 0.005, min_duration_s = 5.0 }}"
    );
    let _ = writeln!(
        r,
        "channels = {{ time = \"TIME\", fx = \"FX\", fz = \"FZW\", v = \"VX\", omega = \"OMEGA\"{} }}",
        if all_dt { format!(", {tc_list}") } else { String::new() }
    );
    for (run, file) in runs.iter().zip(files) {
        let _ = writeln!(r, "\n[[run]]");
        let _ = writeln!(r, "test_id = {}", toml_str(&run.test_id));
        let _ = writeln!(r, "tire = {}", toml_str(&run.tire));
        let _ = writeln!(r, "mode = \"{}\"", run.mode.name());
        let _ = writeln!(r, "record = {}", toml_str(file));
        if file.ends_with(".csv") {
            let _ = writeln!(r, "format = \"csv\"");
        }
        let _ = writeln!(r, "map = {}", toml_str(&rel(&run.map)));
        let _ = writeln!(r, "inflation_kPa = {:?}", run.inflation_kpa);
        let _ = writeln!(r, "tire_temp_C = {:?}", run.tire_temp_c);
        let _ = writeln!(r, "ice_temp_C = {:?}", run.ice_temp_c);
        if let Some(c) = &run.condition {
            let _ = writeln!(r, "condition = {}", toml_str(c));
        }
        let n = &run.nominal;
        let nominal: Vec<String> = [
            ("load_N", n.load),
            ("speed_mps", n.speed),
            ("inflation_kPa", n.inflation.map(crate::units::to_kpa)),
            ("tire_temp_C", n.tire_temp_c),
            ("ice_temp_C", n.ice_temp_c),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| format!("{k} = {v:?}")))
        .collect();
        if !nominal.is_empty() {
            let _ = writeln!(r, "nominal = {{ {} }}", nominal.join(", "));
        }
        if run.dt.is_some() {
            let _ = writeln!(r, "thermocouple_base_C = {:?}", run.ice_temp_c);
            if !all_dt {
                let _ = writeln!(r, "channels = {{ {tc_list} }}");
            }
        }
    }
    let mut tail = toml::Table::new();
    let mut syn = src.synthesis.clone();
    for (k, v) in [
        ("records_generator", toml::Value::String(format!("atiim {} synth::records", env!("CARGO_PKG_VERSION")))),
        ("records_truth", toml::Value::String("noise-free forward model at [truth] on the source campaign's maps, at its set-points".into())),
        ("records_source", toml::Value::String(source.to_string())),
        ("records_seed", toml::Value::Integer(s.seed as i64)),
        ("records_rate_hz", toml::Value::Float(s.rate_hz)),
        ("records_duration_s", toml::Value::Float(s.duration_s)),
        ("records_r_e_m", toml::Value::Float(s.r_e)),
        ("records_settle_tau_s", toml::Value::Float(s.settle_tau_s)),
        ("records_fx_ar1_phi", toml::Value::Float(s.fx_phi)),
        ("records_fx_noise_rel", toml::Value::Float(s.fx_noise_rel)),
        ("records_fz_noise_rel", toml::Value::Float(s.fz_noise_rel)),
        ("records_v_noise_rel", toml::Value::Float(s.v_noise_rel)),
        ("records_omega_noise_rel", toml::Value::Float(s.omega_noise_rel)),
        ("records_drift_rel", toml::Value::Float(s.drift_rel)),
        ("records_thermocouple_noise_C", toml::Value::Float(s.thermocouple_noise_c)),
        ("records_between_run_rel", toml::Value::Float(s.between_run_rel)),
    ] {
        syn.insert(k.into(), v);
    }
    tail.insert("synthesis".into(), toml::Value::Table(syn));
    let truth: toml::Table = meta
        .truth
        .iter()
        .map(|(tire, set)| {
            let t: toml::Table = set
                .iter()
                .map(|(p, v)| (p.name().to_string(), toml::Value::Float(*v)))
                .collect();
            (tire.clone(), toml::Value::Table(t))
        })
        .collect();
    tail.insert("truth".into(), toml::Value::Table(truth));
    let text = toml::to_string(&tail).map_err(|e| {
        SynthError::Io(IoError::in_file(
            &out.join("recipe.toml"),
            format!("cannot write: {e}"),
        ))
    })?;
    r.push('\n');
    r.push_str(&text);
    Ok(r)
}
