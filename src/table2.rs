//! The paper's Table 2 reproduced by a fit: the evidence for the reading of Eq. 1
//! (docs/model.md §3, §3b).
//!
//! # The problem
//!
//! Table 2 gives, for tires B, C and G braking at the rig (4 kN, 144.8 kPa,
//! 0.06 m/s, tire and ice at −1 °C, μ_s = 0.1), five numbers each: μ_visc, μ_dry,
//! μ_total, the mean ΔT over the wet region and the wet area (plus the contact area).
//! The paper does not print its maps, the braking slip, f or d. Here
//!
//! - each tire's map is a noise-free synthetic patch ([`crate::synth::patch`]) whose
//!   outline area is Table 2's contact area (inflation F_z/(1.06 A)), at the slip;
//! - ∇z = 0.35 and l = 6.5 µm are kept as the paper fixes them (Table 1), μ_s and β
//!   as stated;
//! - the unknowns are f and d, one value each for all three tires (one ice, one rig),
//!   and the braking slip s, one for all three, within Table 3's 2–15 %:
//!
//! ```text
//! minimise  χ²(f, d, s) = Σ_tires Σ_q ((m_q(f, d, s) − t_q) / σ_q)²
//! ```
//!
//! over the 15 numbers t_q. **Weights**: σ_q is the standard deviation of the rounding
//! of the printed number, u/√12 with u the unit of its last printed digit (0.01 for
//! "0.21", 0.1 for G's "0.3", 0.1 K for "1.1", 1e-5 m² for "0.00388"); a wet area
//! adds in quadrature the quantisation of the synthetic map (ΔA/√12, ΔA = one sensel:
//! the model's wet area moves in whole cells). A quantity the model leaves undefined
//! (no wet cell: μ_visc and ΔT_wet; no dry cell: μ_dry) counts as 0 in χ² and is
//! reported as undefined.
//!
//! **How the slip is fitted.** Neither the map nor the wet set is smooth in s: a cell
//! melts or it does not, so the wet area and ΔT_wet are step functions of s, and a
//! derivative-based solver cannot move s. The slip is therefore profiled on a grid
//! (every `slip_step` from `slip_min` to `slip_max`, braking): at each grid slip the
//! thermal stage is fixed and f and d, in which every number is smooth (μ_dry ∝ 1/d,
//! μ_visc through the film), are fitted by the project's bounded Levenberg–Marquardt
//! solver ([`crate::calibrate::multistart`]). The grid slip of least χ² is the
//! estimate; its interval is the set of grid slips with χ² − χ²_min ≤ χ²_red (the
//! Δχ² = 1 rule with σ scaled by the best fit's reduced χ², as the fit's covariance
//! is), widened to one grid step each side. The stderr of f and d is the scaled
//! covariance at that slip, conditional on it.

use crate::calibrate::lm::LmSettings;
use crate::calibrate::multistart::{multistart, RunResult, StartPlan};
use crate::calibrate::problem::Residuals;
use crate::calibrate::result::reason_text;
use crate::calibrate::uncertainty::{analyse, ParamUncertainty};
use crate::io::compounds::Compounds;
use crate::io::csv::split_line;
use crate::io::{read_text, IoError};
use crate::model::contact::ContactPatch;
use crate::model::friction::FilmSolver;
use crate::model::inputs::{ModelParams, Operation, Param};
use crate::model::pipeline::{friction_stage, Outcome, ThermalStage};
use crate::model::variant::{ThermalReading, Variant};
use crate::model::ModelError;
use crate::parameters::{Loss, Parameter};
use crate::resolve::{Layers, Values};
use crate::synth::patch::{synthetic_map, PatchSpec, CONTACT_PRESSURE_RATIO};
use nalgebra::DMatrix;
use std::path::Path;

/// The five numbers of Table 2 a fit compares, in the table's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    MuVisc,
    MuDry,
    MuTotal,
    DtWet,
    WetArea,
}

impl Quantity {
    pub const ALL: [Quantity; 5] = [
        Quantity::MuVisc,
        Quantity::MuDry,
        Quantity::MuTotal,
        Quantity::DtWet,
        Quantity::WetArea,
    ];
    /// The column of `datasets/paper/table2_braking.csv`.
    pub fn column(self) -> &'static str {
        match self {
            Quantity::MuVisc => "mu_visc",
            Quantity::MuDry => "mu_dry",
            Quantity::MuTotal => "mu_total",
            Quantity::DtWet => "dT_wet_C",
            Quantity::WetArea => "wet_area_m2",
        }
    }
    /// As the paper's Table 2 names it.
    pub fn label(self) -> &'static str {
        match self {
            Quantity::MuVisc => "avg viscous friction",
            Quantity::MuDry => "avg dry friction",
            Quantity::MuTotal => "avg total friction",
            Quantity::DtWet => "avg ΔT in wet region (K)",
            Quantity::WetArea => "area of wet region (m²)",
        }
    }
    /// The model's value (None where it is undefined).
    pub fn of(self, o: &Outcome) -> Option<f64> {
        match self {
            Quantity::MuVisc => o.mu_visc,
            Quantity::MuDry => o.mu_dry,
            Quantity::MuTotal => Some(o.mu_total),
            Quantity::DtWet => o.dt_wet,
            Quantity::WetArea => Some(o.wet_area_m2),
        }
    }
}

/// A number as the paper prints it: its value and the unit of its last digit.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Printed {
    pub value: f64,
    /// 10^(−decimals): 0.01 for "0.21", 0.1 for "0.3"
    pub digit: f64,
}

impl Printed {
    /// Parses "0.21" keeping its printed precision; None if not a plain decimal.
    pub fn parse(text: &str) -> Option<Printed> {
        let t = text.trim();
        let value: f64 = t.parse().ok()?;
        if !value.is_finite() || t.contains(['e', 'E']) {
            return None;
        }
        let decimals = t.split_once('.').map_or(0, |(_, frac)| frac.len());
        Some(Printed {
            value,
            digit: 10f64.powi(-(decimals as i32)),
        })
    }
}

/// One tire's row of Table 2.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperRow {
    pub tire: String,
    /// In [`Quantity::ALL`]'s order
    pub values: [Printed; 5],
    pub contact_area_m2: f64,
}

/// Why a row of Table 2 cannot be a tire's averages (None: it can): a friction
/// coefficient above 2 (rubber on ice stays far below; 21 is 0.21 in percent), a
/// ΔT above 100 K, a contact above 1 m² (257 is 0.0257 m² in cm²) or a wet region
/// larger than the contact it lies in.
fn implausible_row(values: &[Printed; 5], contact_area_m2: f64) -> Option<String> {
    for (q, v) in Quantity::ALL.iter().zip(values) {
        let x = v.value;
        let why = match q {
            Quantity::MuVisc | Quantity::MuDry | Quantity::MuTotal if x > 2.0 => format!(
                "`{}` = {x}: a friction coefficient above 2{}",
                q.column(),
                if x <= 200.0 {
                    format!(" — in percent? ({} as a ratio)", x / 100.0)
                } else {
                    String::new()
                }
            ),
            Quantity::DtWet if x > 100.0 => {
                format!(
                    "`{}` = {x}: a flash temperature rise above 100 K",
                    q.column()
                )
            }
            _ => continue,
        };
        return Some(why);
    }
    if contact_area_m2 > 1.0 {
        return Some(format!(
            "`contact_area_m2` = {contact_area_m2}: above 1 m², no tire's contact — in cm²? ({} m²)",
            contact_area_m2 / 1e4
        ));
    }
    let wet = values[4].value;
    (wet > contact_area_m2).then(|| {
        format!("`wet_area_m2` = {wet} exceeds `contact_area_m2` = {contact_area_m2}: the wet region lies inside the contact")
    })
}

/// Reads `table2_braking.csv` (tire, the five quantities, contact_area_m2); errors
/// name the file and line.
pub fn read_table(path: &Path) -> Result<Vec<PaperRow>, IoError> {
    let text = read_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| IoError::at_line(path, 1, "empty table"))?;
    let names = split_line(header).map_err(|e| IoError::at_line(path, 1, e))?;
    let index = |col: &str| {
        names
            .iter()
            .position(|n| n == col)
            .ok_or_else(|| IoError::at_line(path, 1, format!("no column `{col}`")))
    };
    let mut cols = Vec::new();
    for q in Quantity::ALL {
        cols.push(index(q.column())?);
    }
    let area_col = index("contact_area_m2")?;
    let known: Vec<&str> = std::iter::once("tire")
        .chain(Quantity::ALL.iter().map(|q| q.column()))
        .chain(std::iter::once("contact_area_m2"))
        .collect();
    if let Some(extra) = names.iter().find(|n| !known.contains(&n.as_str())) {
        return Err(IoError::at_line(
            path,
            1,
            format!(
                "unknown column `{extra}` (the table has {})",
                known.join(", ")
            ),
        ));
    }
    let mut rows = Vec::new();
    let mut seen: Vec<(String, usize)> = Vec::new();
    for (i, line) in lines {
        let fields = split_line(line).map_err(|e| IoError::at_line(path, i + 1, e))?;
        if fields.len() != names.len() {
            return Err(IoError::at_line(
                path,
                i + 1,
                format!(
                    "the row has {} fields, the header {}",
                    fields.len(),
                    names.len()
                ),
            ));
        }
        let get = |k: usize, col: &str| {
            fields
                .get(k)
                .and_then(|v| Printed::parse(v))
                .filter(|p| p.value >= 0.0)
                .ok_or_else(|| {
                    IoError::at_line(
                        path,
                        i + 1,
                        format!("`{col}` is not a non-negative decimal number"),
                    )
                })
        };
        let mut values = [Printed {
            value: 0.0,
            digit: 1.0,
        }; 5];
        for (v, (q, &k)) in values.iter_mut().zip(Quantity::ALL.iter().zip(&cols)) {
            *v = get(k, q.column())?;
        }
        let contact_area_m2 = get(area_col, "contact_area_m2")?.value;
        if contact_area_m2 <= 0.0 {
            return Err(IoError::at_line(
                path,
                i + 1,
                "`contact_area_m2` must be > 0",
            ));
        }
        if let Some(why) = implausible_row(&values, contact_area_m2) {
            return Err(IoError::at_line(path, i + 1, why));
        }
        let tire = fields.first().cloned().unwrap_or_default();
        if tire.trim().is_empty() {
            return Err(IoError::at_line(
                path,
                i + 1,
                "no tire name in the first column",
            ));
        }
        // One row per tire: two rows of one tire (contradicting or not) would be
        // fitted as two tires' data under one name.
        if let Some(first) = seen.iter().find(|(t, _)| *t == tire).map(|(_, l)| *l) {
            return Err(IoError::at_line(
                path,
                i + 1,
                format!("tire {tire} has a row already (line {first}): one row per tire"),
            ));
        }
        seen.push((tire.clone(), i + 1));
        rows.push(PaperRow {
            tire,
            values,
            contact_area_m2,
        });
    }
    if rows.is_empty() {
        return Err(IoError::at_line(path, 2, "no tire rows"));
    }
    Ok(rows)
}

/// What the fit holds fixed and where it searches.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table2Settings {
    /// F_z, N (Table 2: 4 kN)
    pub load_n: f64,
    /// V, m/s (the rig's carriage speed, §4.1)
    pub speed_mps: f64,
    /// Tire and ice temperature, °C
    pub temp_c: f64,
    /// ∇z and l, held (Table 1)
    pub gradz: f64,
    pub l_m: f64,
    pub mu_s: f64,
    pub beta: f64,
    /// |s| searched from `slip_min` to `slip_max` every `slip_step` (braking)
    pub slip_min: f64,
    pub slip_max: f64,
    pub slip_step: f64,
    /// Bounds of f and d
    pub f_bounds: (f64, f64),
    pub d_bounds_m: (f64, f64),
    /// LM starts per grid slip
    pub multistart: usize,
    pub seed: u64,
}

impl Default for Table2Settings {
    /// The paper's §4.1 conditions and roughness; Table 3's 2–15 % braking slips every
    /// 0.1 %; f and d over the bounds a rig experiment uses.
    fn default() -> Self {
        Table2Settings {
            load_n: 4000.0,
            speed_mps: 0.06,
            temp_c: -1.0,
            gradz: 0.35,
            l_m: 6.5e-6,
            mu_s: 0.1,
            beta: 1.0,
            slip_min: 0.02,
            slip_max: 0.15,
            slip_step: 0.001,
            f_bounds: (1e-3, 10.0),
            d_bounds_m: (1e-5, 5e-2),
            multistart: 4,
            seed: 1,
        }
    }
}

/// What can stop the fit.
#[derive(Debug, thiserror::Error)]
pub enum Table2Error {
    #[error(transparent)]
    Io(#[from] IoError),
    #[error("{context}: {source}")]
    Model { context: String, source: ModelError },
    #[error("{0}")]
    Input(String),
}

/// One tire at one slip: its synthetic patch and thermal stage (fixed while f and d
/// move) and the inputs without f and d.
struct TireAt {
    patch: ContactPatch,
    thermal: ThermalStage,
    params: ModelParams,
    /// (index into the paper rows, σ per quantity)
    row: usize,
    sigma: [f64; 5],
}

/// The 15-number residual r_q = (m_q − t_q)/σ_q in f and d's fitted coordinates.
struct Problem<'a> {
    paper: &'a [PaperRow],
    /// f and d, in the solver's coordinates
    free: &'a [Parameter; 2],
    tires: Vec<TireAt>,
    solver: FilmSolver,
}

impl Problem<'_> {
    fn outcomes(&self, z: &[f64]) -> Result<Vec<Outcome>, ModelError> {
        self.tires
            .iter()
            .map(|t| {
                let q = ModelParams {
                    f: self.free[0].transform.to_param(z[0]),
                    d: self.free[1].transform.to_param(z[1]),
                    ..t.params
                };
                friction_stage(&t.patch, &t.thermal, &q, &self.solver, None)
            })
            .collect()
    }
}

impl Residuals for Problem<'_> {
    fn n_params(&self) -> usize {
        2
    }
    fn n_residuals(&self) -> usize {
        5 * self.tires.len()
    }
    fn residuals(&self, z: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        for (k, (t, o)) in self.tires.iter().zip(self.outcomes(z)?).enumerate() {
            let row = &self.paper[t.row];
            for (m, q) in Quantity::ALL.iter().enumerate() {
                let model = q.of(&o).unwrap_or(0.0);
                out[5 * k + m] = (model - row.values[m].value) / t.sigma[m];
            }
        }
        Ok(())
    }
}

/// One number of the fit beside the paper's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Compared {
    pub tire: String,
    pub quantity: Quantity,
    pub paper: f64,
    pub sigma: f64,
    /// None where the model leaves it undefined
    pub model: Option<f64>,
}

impl Compared {
    /// model − paper (None where undefined)
    pub fn residual(&self) -> Option<f64> {
        self.model.map(|m| m - self.paper)
    }
}

/// What the fitted model gives for one tire besides Table 2's numbers.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TireDetail {
    pub tire: String,
    pub inflation_kpa: f64,
    pub contact_area_m2: f64,
    pub n_contact: usize,
    pub n_wet: usize,
    /// Largest ΔT over the contact, K
    pub dt_max_k: f64,
    /// Mean ΔT over the dry cells, K
    pub dt_dry_k: Option<f64>,
}

/// A fitted input with its standard error (None: not identifiable, with the reason).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Estimate {
    pub value: f64,
    pub stderr: Option<f64>,
    pub ci95: Option<(f64, f64)>,
    pub at_bound: bool,
    pub not_identifiable: Option<String>,
}

impl Estimate {
    fn of(u: &ParamUncertainty) -> Estimate {
        Estimate {
            value: u.value,
            stderr: u.stderr,
            ci95: u.ci95,
            at_bound: u.at_bound,
            not_identifiable: u
                .not_identifiable
                .as_ref()
                .map(|w| reason_text(w, &["f", "d"])),
        }
    }
}

/// The fit under one reading.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Table2Fit {
    pub reading: String,
    pub settings: Table2Settings,
    /// The fitted braking slip (negative) and its profile interval
    pub slip: f64,
    pub slip_interval: (f64, f64),
    /// The fitted slip is the search grid's first or last point: the optimum may
    /// lie beyond the range searched (flagged as a bound is for f and d)
    #[serde(default)]
    pub slip_at_bound: bool,
    pub f: Estimate,
    pub d_m: Estimate,
    pub chi2: f64,
    pub n_data: usize,
    /// f, d and the slip
    pub n_free: usize,
    pub reduced_chi2: f64,
    /// The solver's outcome at the best slip (`converged: …`)
    pub status: String,
    pub success: bool,
    /// (slip, χ² after fitting f and d) over the grid; χ² is None where the model
    /// failed there
    pub profile: Vec<(f64, Option<f64>)>,
    pub compared: Vec<Compared>,
    pub tires: Vec<TireDetail>,
}

/// An ordering of Table 2 across tires, and whether the fit reproduces it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ordering {
    pub quantity: Quantity,
    /// "B < C < G" or "B > C > G"
    pub paper: String,
    pub model: String,
    pub reproduced: bool,
}

impl Table2Fit {
    /// The model's value of `q` for `tire`.
    pub fn model(&self, tire: &str, q: Quantity) -> Option<f64> {
        self.compared
            .iter()
            .find(|c| c.tire == tire && c.quantity == q)
            .and_then(|c| c.model)
    }

    /// The tire order of `q` under the paper and the fit (`B < C < G` …) in the
    /// table's tire order: `=` where the printed values are equal, `?` where the model
    /// leaves a value undefined. Reproduced when every step of the paper's order that
    /// is strict has the model's direction (a printed tie, as G's and C's μ_dry
    /// "0.3"/"0.30", is equal to the paper's digits and takes either direction).
    pub fn ordering(&self, q: Quantity) -> Ordering {
        let of = |pick: &dyn Fn(&Compared) -> Option<f64>| -> Vec<(String, Option<f64>)> {
            self.compared
                .iter()
                .filter(|c| c.quantity == q)
                .map(|c| (c.tire.clone(), pick(c)))
                .collect()
        };
        let relations = |vals: &[(String, Option<f64>)]| -> Vec<&'static str> {
            vals.windows(2)
                .map(|w| match (w[0].1, w[1].1) {
                    (Some(a), Some(b)) if b > a => "<",
                    (Some(a), Some(b)) if b < a => ">",
                    (Some(_), Some(_)) => "=",
                    _ => "?",
                })
                .collect()
        };
        let text = |vals: &[(String, Option<f64>)], rel: &[&str]| {
            let mut s = vals.first().map(|v| v.0.clone()).unwrap_or_default();
            for (v, r) in vals.iter().skip(1).zip(rel) {
                s.push_str(&format!(" {r} {}", v.0));
            }
            s
        };
        let (paper, model) = (of(&|c| Some(c.paper)), of(&|c| c.model));
        let (rp, rm) = (relations(&paper), relations(&model));
        let reproduced = rp
            .iter()
            .zip(&rm)
            .all(|(p, m)| *m != "?" && (*p == "=" || p == m));
        Ordering {
            quantity: q,
            paper: text(&paper, &rp),
            model: if rm.contains(&"?") {
                "undefined (no wet cell)".into()
            } else {
                text(&model, &rm)
            },
            reproduced,
        }
    }
}

fn tire_at(
    row: usize,
    paper: &PaperRow,
    compounds: &Compounds,
    compounds_path: &Path,
    s: &Table2Settings,
    slip: f64,
    variant: Variant,
) -> Result<TireAt, Table2Error> {
    let tc = compounds.tire(&paper.tire, compounds_path)?;
    let inflation = s.load_n / (CONTACT_PRESSURE_RATIO * paper.contact_area_m2);
    let map = synthetic_map(&PatchSpec::clean(s.load_n, inflation, slip));
    let model_err = |context: String| move |source| Table2Error::Model { context, source };
    let patch = ContactPatch::new(&map, 0.0)
        .map_err(model_err(format!("synthetic map for tire {}", paper.tire)))?;
    let (rubber, _) = tc.compound.at(crate::units::from_celsius(s.temp_c));
    let flags: Values = [
        (Param::F, s.f_bounds.0),
        (Param::D, s.d_bounds_m.0),
        (Param::Gradz, s.gradz),
        (Param::L, s.l_m),
        (Param::MuS, s.mu_s),
        (Param::Beta, s.beta),
    ]
    .into_iter()
    .collect();
    let layers = Layers {
        flags,
        variant,
        ..Layers::default()
    };
    let params = layers
        .resolve(tc, rubber)
        .map_err(|e| Table2Error::Input(format!("tire {}: {e}", paper.tire)))?
        .params;
    let op = Operation::from_celsius(s.speed_mps, slip, s.temp_c);
    let thermal = ThermalStage::new(&patch, &op, &params)
        .map_err(model_err(format!("tire {} at slip {slip}", paper.tire)))?;
    let cell_sd = patch.cell_area() / 12f64.sqrt();
    let mut sigma = [0.0; 5];
    for (m, q) in Quantity::ALL.iter().enumerate() {
        let rounding = paper.values[m].digit / 12f64.sqrt();
        sigma[m] = if *q == Quantity::WetArea {
            rounding.hypot(cell_sd)
        } else {
            rounding
        };
    }
    Ok(TireAt {
        patch,
        thermal,
        params,
        row,
        sigma,
    })
}

/// The grid of braking slips, −slip_min … −slip_max.
fn slip_grid(s: &Table2Settings) -> Vec<f64> {
    let n = ((s.slip_max - s.slip_min) / s.slip_step + 1e-9).floor() as usize;
    (0..=n)
        .map(|k| -(s.slip_min + k as f64 * s.slip_step))
        .collect()
}

/// Checks the settings before any work: each a message naming the setting.
pub fn check(s: &Table2Settings) -> Result<(), Table2Error> {
    let bad = |m: String| Err(Table2Error::Input(m));
    if !(s.slip_min > 0.0 && s.slip_min < s.slip_max && s.slip_max < 1.0) {
        return bad(format!(
            "slip range [{}, {}]: expected 0 < min < max < 1 (braking magnitudes)",
            s.slip_min, s.slip_max
        ));
    }
    if !(s.slip_step > 0.0 && (s.slip_max - s.slip_min) / s.slip_step <= 10_000.0) {
        return bad(format!(
            "slip step {}: expected > 0 and at most 10 000 grid points",
            s.slip_step
        ));
    }
    for (p, v) in [
        (Param::Gradz, s.gradz),
        (Param::L, s.l_m),
        (Param::MuS, s.mu_s),
        (Param::Beta, s.beta),
    ] {
        crate::io::checks::value(p, v).map_err(Table2Error::Input)?;
    }
    crate::io::checks::range(Param::F, s.f_bounds.0, s.f_bounds.1).map_err(Table2Error::Input)?;
    crate::io::checks::range(Param::D, s.d_bounds_m.0, s.d_bounds_m.1)
        .map_err(Table2Error::Input)?;
    if s.multistart == 0 {
        return bad("multistart must be ≥ 1".into());
    }
    Ok(())
}

/// Fits f, d (shared) and the braking slip to Table 2 under `reading`.
pub fn fit(
    paper: &[PaperRow],
    compounds: &Compounds,
    compounds_path: &Path,
    s: &Table2Settings,
    reading: ThermalReading,
) -> Result<Table2Fit, Table2Error> {
    check(s)?;
    let variant = Variant {
        thermal: reading,
        ..Variant::PAPER
    };
    let free = [
        Parameter::free(Param::F, s.f_bounds.0, s.f_bounds.1),
        Parameter::free(Param::D, s.d_bounds_m.0, s.d_bounds_m.1),
    ];
    let lower: Vec<f64> = free.iter().map(Parameter::lower).collect();
    let upper: Vec<f64> = free.iter().map(Parameter::upper).collect();
    // A start inside the box: the geometric middle of each range.
    let z0: Vec<f64> = lower
        .iter()
        .zip(&upper)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    let settings = LmSettings::default();
    let build = |slip: f64| -> Result<Problem<'_>, Table2Error> {
        let tires = paper
            .iter()
            .enumerate()
            .map(|(k, row)| tire_at(k, row, compounds, compounds_path, s, slip, variant))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Problem {
            paper,
            free: &free,
            tires,
            solver: FilmSolver::Approx,
        })
    };
    let mut profile: Vec<(f64, Option<f64>)> = Vec::new();
    // the best grid slip, its run and its problem (kept, not rebuilt)
    let mut best: Option<(f64, RunResult, Problem<'_>)> = None;
    for slip in slip_grid(s) {
        let problem = build(slip)?;
        let (runs, at) = multistart(
            &problem,
            &z0,
            &[],
            &lower,
            &upper,
            StartPlan {
                n: s.multistart,
                seed: s.seed,
                // the paper's Table 2 fit as it always ran: no extra rounds
                max_n: s.multistart,
            },
            Loss::Linear,
            &settings,
        );
        let run = runs.into_iter().nth(at);
        let chi2 = run.as_ref().map(|r| 2.0 * r.cost).filter(|c| c.is_finite());
        profile.push((slip, chi2));
        if let (Some(c), Some(r)) = (chi2, run) {
            if best.as_ref().is_none_or(|(_, b, _)| c < 2.0 * b.cost) {
                best = Some((slip, r, problem));
            }
        }
    }
    let (slip, run, problem) = best.ok_or_else(|| {
        Table2Error::Input(
            "the model failed at every grid slip (no finite χ²): see the settings".into(),
        )
    })?;
    let n = problem.n_residuals();
    let mut r = vec![0.0; n];
    problem
        .residuals(&run.z, &mut r)
        .map_err(|source| Table2Error::Model {
            context: format!("the fit at slip {slip}"),
            source,
        })?;
    let mut j = DMatrix::zeros(n, 2);
    problem
        .jacobian(&run.z, &r, &mut j)
        .map_err(|source| Table2Error::Model {
            context: format!("the Jacobian at slip {slip}"),
            source,
        })?;
    let chi2: f64 = r.iter().map(|v| v * v).sum();
    let n_free = 3;
    let reduced_chi2 = chi2 / (n - n_free) as f64;
    let u = analyse(&free, &run.z, &r, &j, true);
    // (analyse reports values, errors and intervals in SI)
    let si = |k: usize| Estimate::of(&u.params[k]);
    let chi2_min = 2.0 * run.cost;
    let inside: Vec<f64> = profile
        .iter()
        .filter(|(_, c)| c.is_some_and(|c| c - chi2_min <= reduced_chi2))
        .map(|(s, _)| *s)
        .collect();
    let lo = inside.iter().copied().fold(slip, f64::min) - s.slip_step;
    let hi = inside.iter().copied().fold(slip, f64::max) + s.slip_step;
    let outcomes = problem
        .outcomes(&run.z)
        .map_err(|source| Table2Error::Model {
            context: format!("the fit at slip {slip}"),
            source,
        })?;
    let mut compared = Vec::new();
    let mut tires = Vec::new();
    for (t, o) in problem.tires.iter().zip(&outcomes) {
        let row = &paper[t.row];
        for (m, q) in Quantity::ALL.iter().enumerate() {
            compared.push(Compared {
                tire: row.tire.clone(),
                quantity: *q,
                paper: row.values[m].value,
                sigma: t.sigma[m],
                model: q.of(o),
            });
        }
        tires.push(TireDetail {
            tire: row.tire.clone(),
            inflation_kpa: crate::units::to_kpa(
                s.load_n / (CONTACT_PRESSURE_RATIO * row.contact_area_m2),
            ),
            contact_area_m2: o.contact_area_m2,
            n_contact: o.n_contact,
            n_wet: o.n_wet,
            dt_max_k: t.thermal.field.dt.iter().copied().fold(0.0, f64::max),
            dt_dry_k: o.dt_dry,
        });
    }
    Ok(Table2Fit {
        reading: reading.name().to_string(),
        settings: s.clone(),
        slip,
        slip_interval: (lo.max(-s.slip_max), hi.min(-s.slip_min)),
        slip_at_bound: {
            let grid = slip_grid(s);
            let near = |g: Option<&f64>| g.is_some_and(|g| (g - slip).abs() < 0.5 * s.slip_step);
            near(grid.first()) || near(grid.last())
        },
        f: si(0),
        d_m: si(1),
        chi2,
        n_data: n,
        n_free,
        reduced_chi2,
        status: match run.status.reason() {
            Some(why) => format!("{}: {why}", run.status.name()),
            None => run.status.name().to_string(),
        },
        success: run.status.is_success(),
        profile,
        compared,
        tires,
    })
}
