//! An import recipe (`atiim import RECIPE.toml`, docs/formats.md "An import
//! recipe"): which raw records become which rows of a campaign's `tests.csv`.
//!
//! The rule. A recipe is TOML: the campaign's keys (`name`, `description`,
//! `compounds`, `synthetic`, `leading_edge`, `slip_convention`, …), a `[defaults]`
//! table and one `[[run]]` table per test. A run's key is the run's value if it
//! gives one, else `[defaults]`'s; the inline tables `window`, `channels` and
//! `units` are merged key by key the same way (a run overrides single keys). Paths
//! are relative to the recipe's folder. Every key is checked here, before any
//! record is read: an unknown key, a missing required one, a value out of range, a
//! record or map file that does not exist, an unknown tire or mode, two runs with
//! one `test_id` — each an error naming the recipe, the line and the key (a value
//! taken from `[defaults]` is reported at its line there). All errors are
//! collected, not only the first: unknown keys by a pass of their own over the
//! document's keys and positions (`unknown_keys`), so that every one is named.
//! Keys that say one thing two ways (`r_e_m` or `channels.r_e`, `channels.omega`
//! or `channels.slip`, a thermocouple base in °C or as a channel, a window by its
//! times or by its rule) are taken as a pair: the run's when it gives either,
//! else `[defaults]`'.
//!
//! A run may state its between-run scatter (`repeatability`, [`Repeatability`]),
//! its nominal set-points (`nominal`) and a `condition` label; `[plausibility]`
//! sets the bounds of the import's checks ([`crate::io::import::plausible`]).
//!
//! `slip_convention` is applied once: it says how a record's slip channel is
//! signed and how `tests.csv` records slip (it is copied to `campaign.toml`, whose
//! loader converts back). A slip computed from ω, R_e and V is Eq. 30's s and is
//! written in the convention; a slip channel's mean is written as recorded.

use crate::io::campaign::{LeadingEdge, Mode};
use crate::io::checks::plausibility::SlipConvention;
use crate::io::import::plausible::Bounds;
use crate::io::import::tydex::{self, Role};
use crate::io::import::window::SteadyRule;
use crate::io::{parse_toml, read_text, IoError, LineIndex};
use crate::model::inputs::Param;
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A record's file kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Tydex,
    Csv,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Tydex => "tydex",
            Format::Csv => "csv",
        }
    }

    fn parse(s: &str) -> Option<Format> {
        match s {
            "tydex" => Some(Format::Tydex),
            "csv" => Some(Format::Csv),
            _ => None,
        }
    }

    /// The kind a file name suggests: `.tdx` TYDEX; `.csv`, `.tsv`, `.txt`, `.dat` a
    /// delimited series.
    fn of_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
        match ext.as_str() {
            "tdx" => Some(Format::Tydex),
            "csv" | "tsv" | "txt" | "dat" => Some(Format::Csv),
            _ => None,
        }
    }
}

/// Which frames of a run's Tekscan export make the campaign's map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MapFrames {
    /// the export as it is: the mean of all its frames (copied byte for byte)
    All,
    /// the frame labelled `Frame N`
    Number(i64),
    /// the mean of the frames whose time lies inside the steady window; frame k's
    /// time is `t0 + (k − k_first)·SECONDS_PER_FRAME`
    Window { t0: f64 },
}

/// Where a run's steady window comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindowChoice {
    /// found by the rule ([`crate::io::import::window`])
    Detect(SteadyRule),
    /// given by its times, s
    Given { t_start: f64, t_end: f64 },
}

/// Where a run's slip comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum SlipSource {
    /// Eq. 30 from ω and V with R_e in m, or R_e from a channel
    Omega { channel: String, r_e: RollingRadius },
    /// a slip channel, signed as the recipe's `slip_convention`
    Channel(String),
}

/// The effective rolling radius of Eq. 30.
#[derive(Debug, Clone, PartialEq)]
pub enum RollingRadius {
    /// m
    Metres(f64),
    /// a length channel, per sample
    Channel(String),
}

/// The base the thermocouples' rise is taken from.
#[derive(Debug, Clone, PartialEq)]
pub enum Base {
    Celsius(f64),
    Channel(String),
}

/// A run's thermocouples: ΔT = mean of the channels − base, per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Thermocouples {
    pub channels: Vec<String>,
    pub base: Base,
    /// one count of the averaged reading, K (0: no floor)
    pub resolution: f64,
}

/// The file's names of the channels a run reads.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelNames {
    /// None: the file's channel called `time` or `t` with a time unit
    pub time: Option<String>,
    pub fx: String,
    pub fz: String,
    pub v: String,
}

/// One run of a recipe, checked, SI inside (temperatures °C).
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// its position among the `[[run]]` tables, from 1
    pub index: usize,
    /// the line of its `[[run]]` header
    pub line: usize,
    pub test_id: String,
    pub tire: String,
    pub mode: Mode,
    pub format: Format,
    /// resolved against the recipe's folder
    pub record: PathBuf,
    /// resolved against the recipe's folder
    pub map: PathBuf,
    pub frames: MapFrames,
    /// Pa
    pub inflation: f64,
    pub tire_temp_c: f64,
    pub ice_temp_c: f64,
    pub channels: ChannelNames,
    pub slip: SlipSource,
    /// one count of the F_x sensor, N
    pub fx_resolution: f64,
    pub thermocouples: Option<Thermocouples>,
    pub window: WindowChoice,
    /// a delimited file's units by its channel names (None: a units row)
    pub units: Option<BTreeMap<String, String>>,
    /// the between-run scatter the recipe states, if it does
    pub repeatability: Option<Repeatability>,
    /// the run's nominal set-points, as written (any subset)
    pub nominal: Nominal,
    /// the run's condition label
    pub condition: Option<String>,
    /// the recipe line of each key the run took (from the run or `[defaults]`), for
    /// messages: `channels.fx`, `mode`, `record`, …
    pub lines: BTreeMap<String, usize>,
}

impl Run {
    /// The recipe line of `key` as the run took it, else the run's header.
    pub fn line_of(&self, key: &str) -> usize {
        self.lines.get(key).copied().unwrap_or(self.line)
    }
}

/// Between-run scatter (repeatability) a recipe states:
/// σ_rep² = (rel·max(|F_x|, 0.01·F_z))² + abs².
///
/// Relative to the force, as a rig's repeatability is (the friction of a run on
/// fresh ice differs by a few percent from the next run's), and as the synthetic
/// designs' `between_run_rel` and the fit's estimate from replicates
/// (`calibrate::repeatability`) are: the one number means the same everywhere.
/// Floored at 1 % of F_z, where free rolling takes |F_x| towards 0 while the
/// scatter between runs does not vanish.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repeatability {
    /// relative to |F_x| (floored at 0.01·F_z)
    pub rel: f64,
    /// N
    pub abs: f64,
}

/// The force scale a relative repeatability multiplies: |F_x|, floored at 1 % of F_z
/// (free rolling). The same floor as the fit's estimate from replicates.
pub const REPEATABILITY_FLOOR_REL_FZ: f64 = 0.01;

impl Repeatability {
    /// σ_rep of a run whose window mean is `fx` (N) at load `fz` (N).
    pub fn sigma(&self, fx: f64, fz: f64) -> f64 {
        (self.rel * fx.abs().max(REPEATABILITY_FLOOR_REL_FZ * fz)).hypot(self.abs)
    }
}

/// A run's nominal set-points, as the recipe writes them (N, m/s, kPa, °C).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Nominal {
    pub load_n: Option<f64>,
    pub speed_mps: Option<f64>,
    pub inflation_kpa: Option<f64>,
    pub tire_temp_c: Option<f64>,
    pub ice_temp_c: Option<f64>,
}

impl Nominal {
    /// The tests.csv column names, in order, with the values.
    pub fn columns(&self) -> [(&'static str, Option<f64>); 5] {
        [
            ("nominal_load_N", self.load_n),
            ("nominal_speed_mps", self.speed_mps),
            ("nominal_inflation_kPa", self.inflation_kpa),
            ("nominal_tire_temp_C", self.tire_temp_c),
            ("nominal_ice_temp_C", self.ice_temp_c),
        ]
    }
}

/// A checked recipe.
#[derive(Debug, Clone, PartialEq)]
pub struct Recipe {
    pub file: PathBuf,
    pub name: String,
    pub description: String,
    pub synthetic: bool,
    pub leading_edge: LeadingEdge,
    pub slip_convention: SlipConvention,
    /// resolved against the recipe's folder
    pub compounds: PathBuf,
    pub load_tolerance: Option<f64>,
    pub allow_load_mismatch: Option<bool>,
    /// the campaign folder to write (resolved), if the recipe names one
    pub out: Option<PathBuf>,
    /// `[truth.TIRE]`, bare input names, as written
    pub truth: BTreeMap<String, BTreeMap<String, f64>>,
    /// `[synthesis]`, copied to the campaign as written
    pub synthesis: Option<toml::Table>,
    /// the import's plausibility bounds (`[plausibility]` over the constants)
    pub plausibility: Bounds,
    /// the recipe line of each `[plausibility]` key given
    pub plausibility_lines: BTreeMap<String, usize>,
    pub runs: Vec<Run>,
}

#[derive(Deserialize)]
struct RecipeToml {
    name: String,
    description: String,
    compounds: Spanned<String>,
    synthetic: bool,
    leading_edge: Option<Spanned<String>>,
    slip_convention: Option<Spanned<String>>,
    load_tolerance: Option<Spanned<f64>>,
    allow_load_mismatch: Option<bool>,
    out: Option<Spanned<String>>,
    #[serde(default)]
    defaults: RunToml,
    #[serde(default)]
    run: Vec<RunToml>,
    truth: Option<BTreeMap<String, BTreeMap<String, Spanned<f64>>>>,
    synthesis: Option<Spanned<toml::Table>>,
    plausibility: Option<BTreeMap<String, Spanned<f64>>>,
}

type S<T> = Option<Spanned<T>>;

/// `[defaults]` and each `[[run]]`: every key optional here, required after the
/// merge.
#[derive(Deserialize, Default, Clone)]
#[allow(non_snake_case)]
struct RunToml {
    test_id: S<String>,
    tire: S<String>,
    mode: S<String>,
    format: S<String>,
    record: S<String>,
    map: S<String>,
    frame: S<i64>,
    frames: S<String>,
    map_t0_s: S<f64>,
    inflation_kPa: S<f64>,
    tire_temp_C: S<f64>,
    ice_temp_C: S<f64>,
    r_e_m: S<f64>,
    fx_resolution_N: S<f64>,
    thermocouple_base_C: S<f64>,
    thermocouple_resolution_C: S<f64>,
    t_start_s: S<f64>,
    t_end_s: S<f64>,
    window: Option<WindowToml>,
    channels: Option<ChannelsToml>,
    units: Option<BTreeMap<String, Spanned<String>>>,
    repeatability: Option<RepeatabilityToml>,
    nominal: Option<NominalToml>,
    condition: S<String>,
}

#[derive(Deserialize, Default, Clone)]
#[allow(non_snake_case)]
struct RepeatabilityToml {
    rel: S<f64>,
    abs_N: S<f64>,
}

#[derive(Deserialize, Default, Clone)]
#[allow(non_snake_case)]
struct NominalToml {
    load_N: S<f64>,
    speed_mps: S<f64>,
    inflation_kPa: S<f64>,
    tire_temp_C: S<f64>,
    ice_temp_C: S<f64>,
}

#[derive(Deserialize, Default, Clone)]
struct WindowToml {
    settling_s: S<f64>,
    fz_rel: S<f64>,
    v_rel: S<f64>,
    slip_abs: S<f64>,
    min_duration_s: S<f64>,
}

#[derive(Deserialize, Default, Clone)]
struct ChannelsToml {
    time: S<String>,
    fx: S<String>,
    fz: S<String>,
    v: S<String>,
    omega: S<String>,
    slip: S<String>,
    r_e: S<String>,
    thermocouples: S<Vec<String>>,
    thermocouple_base: S<String>,
}

/// The run's value of a key, else the default's.
fn pick<'a, T>(run: &'a Option<T>, defaults: &'a Option<T>) -> Option<&'a T> {
    run.as_ref().or(defaults.as_ref())
}

/// Where errors go while a recipe is checked.
struct Ctx<'a> {
    path: &'a Path,
    base: &'a Path,
    index: LineIndex,
    errors: Vec<IoError>,
}

impl Ctx<'_> {
    fn line<T>(&self, s: &Spanned<T>) -> usize {
        self.index.line(s.span().start)
    }

    fn error(&mut self, line: usize, message: impl Into<String>) {
        self.errors.push(IoError::at_line(self.path, line, message));
    }

    /// A path key: resolved against the recipe's folder; it must be a file.
    fn file(&mut self, key: &str, s: &Spanned<String>, what: &str) -> Option<PathBuf> {
        let p = self.base.join(s.get_ref());
        if p.is_file() {
            Some(p)
        } else {
            let l = self.line(s);
            self.error(
                l,
                format!(
                    "{what}{key} = \"{}\": no such file ({})",
                    s.get_ref(),
                    p.display()
                ),
            );
            None
        }
    }

    /// A number key that must satisfy `ok` (`need` says how).
    fn number(&mut self, what: &str, key: &str, s: &Spanned<f64>, ok: bool, need: &str) -> f64 {
        let v = *s.get_ref();
        if !(v.is_finite() && ok) {
            let l = self.line(s);
            self.error(l, format!("{what}{key} = {v}: must be {need}"));
        }
        v
    }
}

/// Reads and checks a recipe. Err: every problem found, each with the recipe's
/// file and line and the key at fault.
pub fn read(path: &Path) -> Result<Recipe, Vec<IoError>> {
    let text = read_text(path).map_err(|e| vec![e])?;
    let r: RecipeToml = parse_toml(path, &text).map_err(|e| vec![e])?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut cx = Ctx {
        path,
        base,
        index: LineIndex::new(&text),
        errors: Vec::new(),
    };
    for (line, m) in unknown_keys(&text) {
        cx.error(line, m);
    }
    let (plausibility, plausibility_lines) = read_plausibility(&r, &mut cx);
    let leading_edge = match &r.leading_edge {
        None => LeadingEdge::FirstRow,
        Some(s) => LeadingEdge::parse(s.get_ref()).unwrap_or_else(|| {
            let l = cx.line(s);
            cx.error(
                l,
                format!(
                    "leading_edge = \"{}\": expected \"first_row\" or \"last_row\"",
                    s.get_ref()
                ),
            );
            LeadingEdge::FirstRow
        }),
    };
    let slip_convention = match &r.slip_convention {
        None => SlipConvention::Eq30,
        Some(s) => match s.get_ref().as_str() {
            "traction_positive" | "eq30" => SlipConvention::Eq30,
            "braking_positive" => SlipConvention::BrakingPositive,
            other => {
                let l = cx.line(s);
                cx.error(
                    l,
                    format!(
                        "slip_convention = \"{other}\": expected \"traction_positive\" (Eq. 30, \
                         braking < 0 < traction) or \"braking_positive\""
                    ),
                );
                SlipConvention::Eq30
            }
        },
    };
    let load_tolerance = r
        .load_tolerance
        .as_ref()
        .map(|t| cx.number("", "load_tolerance", t, *t.get_ref() > 0.0, "> 0"));
    let compounds = cx.file("compounds", &r.compounds, "");
    let known = compounds.as_ref().and_then(|c| {
        crate::io::compounds::read(c)
            .map_err(|e| {
                let l = cx.line(&r.compounds);
                cx.error(l, format!("compounds: {e}"));
            })
            .ok()
    });
    let tires: Option<BTreeSet<String>> = known.map(|c| c.tires.into_keys().collect());
    let truth = read_truth(&r, &mut cx, tires.as_ref());
    if let Some(s) = &r.synthesis {
        if !r.synthetic {
            let l = cx.line(s);
            cx.error(l, "[synthesis] in a recipe that is not synthetic = true");
        }
    }
    let headers = run_headers(&text);
    if r.run.is_empty() {
        cx.error(
            text.lines().count().max(1),
            "no [[run]] table: a recipe needs one per test",
        );
    }
    let mut runs = Vec::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (k, run) in r.run.iter().enumerate() {
        let line = headers.get(k).copied().unwrap_or(1);
        // tydex: a TYDEX record fills what the run and [defaults] leave out
        let layered = with_record(&mut cx, k + 1, run, &r.defaults);
        let resolved = RunCheck {
            index: k + 1,
            line,
            run,
            defaults: layered.as_ref().unwrap_or(&r.defaults),
            tires: tires.as_ref(),
            lines: Default::default(),
        }
        .check(&mut cx);
        if let Some(run) = resolved {
            if let Some(first) = seen.insert(run.test_id.clone(), line) {
                cx.error(
                    line,
                    format!(
                        "run {}: test_id = \"{}\" is used by the run at line {first} too",
                        k + 1,
                        run.test_id
                    ),
                );
            }
            runs.push(run);
        }
    }
    if !cx.errors.is_empty() {
        return Err(cx.errors);
    }
    Ok(Recipe {
        file: path.to_path_buf(),
        name: r.name,
        description: r.description,
        synthetic: r.synthetic,
        leading_edge,
        slip_convention,
        compounds: crate::io::experiment::tidy(&base.join(r.compounds.get_ref())),
        load_tolerance,
        allow_load_mismatch: r.allow_load_mismatch,
        out: r.out.map(|o| base.join(o.get_ref())),
        truth,
        synthesis: r.synthesis.map(Spanned::into_inner),
        plausibility,
        plausibility_lines,
        runs,
    })
}

/// `[plausibility]` over the constants: each key finite and in its range.
fn read_plausibility(r: &RecipeToml, cx: &mut Ctx) -> (Bounds, BTreeMap<String, usize>) {
    let mut b = Bounds::default();
    let mut lines = BTreeMap::new();
    for (k, v) in r.plausibility.iter().flatten() {
        let (slot, ok, need): (&mut f64, fn(f64) -> bool, &str) = match k.as_str() {
            "fx_fz_min" => (&mut b.fx_fz_min, |x| x >= 0.0, "≥ 0"),
            "fx_fz_min_slip" => (&mut b.fx_fz_min_slip, |x| x >= 0.0, "≥ 0"),
            "fx_fz_max" => (&mut b.fx_fz_max, |x| x > 0.0, "> 0"),
            "thermocouple_rise_max_K" => (&mut b.thermocouple_rise_max_k, |x| x > 0.0, "> 0 K"),
            "trend_rel" => (&mut b.trend_rel, |x| x >= 0.0, "≥ 0"),
            "trend_sigmas" => (&mut b.trend_sigmas, |x| x >= 0.0, "≥ 0"),
            "slip_trend_abs" => (&mut b.slip_trend_abs, |x| x >= 0.0, "≥ 0"),
            "free_rolling_fx_fz_max" => (&mut b.free_rolling_fx_fz_max, |x| x > 0.0, "> 0"),
            _ => continue, // reported by the key pass
        };
        let value = cx.number("", &format!("plausibility.{k}"), v, ok(*v.get_ref()), need);
        *slot = value;
        lines.insert(k.clone(), cx.line(v));
    }
    if b.fx_fz_min > b.fx_fz_max {
        let l = lines
            .get("fx_fz_min")
            .or(lines.get("fx_fz_max"))
            .copied()
            .unwrap_or(1);
        cx.error(
            l,
            format!(
                "plausibility: fx_fz_min = {} is above fx_fz_max = {}",
                b.fx_fz_min, b.fx_fz_max
            ),
        );
    }
    (b, lines)
}

/// The lines of the `[[run]]` headers, in order.
fn run_headers(text: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| {
            let t = l.trim_start();
            t.strip_prefix("[[")
                .and_then(|r| r.split_once("]]"))
                .is_some_and(|(name, _)| name.trim() == "run")
        })
        .map(|(i, _)| i + 1)
        .collect()
}

/// `[truth.TIRE]`: only in a synthetic recipe, each tire known, each key a model
/// input with a finite value.
fn read_truth(
    r: &RecipeToml,
    cx: &mut Ctx,
    tires: Option<&BTreeSet<String>>,
) -> BTreeMap<String, BTreeMap<String, f64>> {
    let mut out = BTreeMap::new();
    for (tire, set) in r.truth.iter().flatten() {
        let mut values = BTreeMap::new();
        for (k, v) in set {
            let l = cx.line(v);
            if !r.synthetic {
                cx.error(
                    l,
                    format!("truth.{tire}.{k}: [truth] needs synthetic = true"),
                );
            } else if Param::from_name(k).is_none() {
                cx.error(l, format!("truth.{tire}.{k}: unknown model input"));
            } else if !v.get_ref().is_finite() {
                cx.error(l, format!("truth.{tire}.{k}: not a finite number"));
            } else if tires.is_some_and(|t| !t.contains(tire)) {
                cx.error(l, format!("truth.{tire}: unknown tire (not in compounds)"));
            }
            values.insert(k.clone(), *v.get_ref());
        }
        out.insert(tire.clone(), values);
    }
    out
}

/// One `[[run]]` being checked against `[defaults]`.
struct RunCheck<'a> {
    index: usize,
    line: usize,
    run: &'a RunToml,
    defaults: &'a RunToml,
    tires: Option<&'a BTreeSet<String>>,
    /// the line of each key taken
    lines: std::cell::RefCell<BTreeMap<String, usize>>,
}

/// A run's files: format, record, map, its frames, the record's units.
type Files = (
    Format,
    PathBuf,
    PathBuf,
    MapFrames,
    Option<BTreeMap<String, String>>,
);

/// The parts of a run, each None where it had an error.
struct Parts {
    files: Option<Files>,
    conditions: Option<(f64, f64, f64)>,
    channels: Option<(ChannelNames, SlipSource, Option<Thermocouples>)>,
    window: Option<WindowChoice>,
    fx_resolution: f64,
}

impl RunCheck<'_> {
    /// `run N (`id`): ` for messages.
    fn what(&self) -> String {
        match self.run.test_id.as_ref() {
            Some(id) => format!("run {} (`{}`): ", self.index, id.get_ref()),
            None => format!("run {}: ", self.index),
        }
    }

    /// Notes the line of `key` as the run takes it.
    fn took<T>(&self, cx: &Ctx, key: &str, v: Option<&Spanned<T>>) {
        if let Some(v) = v {
            self.lines.borrow_mut().insert(key.to_string(), cx.line(v));
        }
    }

    /// A required key, or an error at the run's header naming it.
    fn need<'b, T>(&self, cx: &mut Ctx, key: &str, v: Option<&'b T>) -> Option<&'b T> {
        if v.is_none() {
            cx.error(
                self.line,
                format!(
                    "{}`{key}` is missing (give it in the run or in [defaults])",
                    self.what()
                ),
            );
        }
        v
    }

    fn check(&self, cx: &mut Ctx) -> Option<Run> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let test_id = match &r.test_id {
            None => {
                cx.error(self.line, format!("{what}`test_id` is missing"));
                None
            }
            Some(id) => match crate::io::checks::name(id.get_ref()) {
                Ok(()) => Some(id.get_ref().clone()),
                Err(why) => {
                    let l = cx.line(id);
                    cx.error(l, format!("{what}test_id: {why}"));
                    None
                }
            },
        };
        let tire = self.need(cx, "tire", pick(&r.tire, &d.tire)).and_then(|t| {
            if self.tires.is_some_and(|known| !known.contains(t.get_ref())) {
                let l = cx.line(t);
                let known: Vec<&str> = self
                    .tires
                    .into_iter()
                    .flatten()
                    .map(String::as_str)
                    .collect();
                cx.error(
                    l,
                    format!(
                        "{what}tire = \"{}\": unknown tire (compounds: {})",
                        t.get_ref(),
                        known.join(", ")
                    ),
                );
                return None;
            }
            Some(t.get_ref().clone())
        });
        self.took(cx, "mode", pick(&r.mode, &d.mode));
        self.took(
            cx,
            "fx_resolution_N",
            pick(&r.fx_resolution_N, &d.fx_resolution_N),
        );
        let mode = self.need(cx, "mode", pick(&r.mode, &d.mode)).and_then(|m| {
            let mode = Mode::parse(m.get_ref());
            if mode.is_none() {
                let l = cx.line(m);
                cx.error(
                    l,
                    format!(
                        "{what}mode = \"{}\": unknown mode (free_rolling, traction, braking)",
                        m.get_ref()
                    ),
                );
            }
            mode
        });
        let fx_resolution = pick(&r.fx_resolution_N, &d.fx_resolution_N).map_or(0.0, |s| {
            cx.number(&what, "fx_resolution_N", s, *s.get_ref() >= 0.0, "≥ 0 N")
        });
        let parts = Parts {
            files: self.files(cx),
            conditions: self.conditions(cx),
            channels: self.channels(cx),
            window: self.window(cx),
            fx_resolution,
        };
        let repeatability = self.repeatability(cx);
        let nominal = self.nominal(cx);
        let condition = pick(&r.condition, &d.condition).and_then(|c| {
            let ok = !c.get_ref().trim().is_empty() && !c.get_ref().chars().any(char::is_control);
            if !ok {
                let l = cx.line(c);
                cx.error(
                    l,
                    format!("{what}condition = {:?}: a label, not empty", c.get_ref()),
                );
            }
            ok.then(|| c.get_ref().clone())
        });
        let (Some(test_id), Some(tire), Some(mode)) = (test_id, tire, mode) else {
            return None;
        };
        let (
            Some((format, record, map, frames, units)),
            Some((inflation, tire_temp_c, ice_temp_c)),
            Some((channels, slip, thermocouples)),
            Some(window),
        ) = (parts.files, parts.conditions, parts.channels, parts.window)
        else {
            return None;
        };
        Some(Run {
            index: self.index,
            line: self.line,
            test_id,
            tire,
            mode,
            format,
            record,
            map,
            frames,
            inflation,
            tire_temp_c,
            ice_temp_c,
            channels,
            slip,
            fx_resolution: parts.fx_resolution,
            thermocouples,
            window,
            units,
            repeatability: repeatability?,
            nominal: nominal?,
            condition,
            lines: self.lines.take(),
        })
    }

    /// `repeatability = { rel, abs_N }`, merged key by key: Some(None) when not
    /// stated, None on an error.
    fn repeatability(&self, cx: &mut Ctx) -> Option<Option<Repeatability>> {
        let (r, d) = (self.run, self.defaults);
        if r.repeatability.is_none() && d.repeatability.is_none() {
            return Some(None);
        }
        let what = self.what();
        let empty = RepeatabilityToml::default();
        let (rr, dr) = (
            r.repeatability.as_ref().unwrap_or(&empty),
            d.repeatability.as_ref().unwrap_or(&empty),
        );
        let mut bad = false;
        let mut key = |k: &str, v: Option<&Spanned<f64>>| {
            v.map_or(0.0, |s| {
                self.took(cx, "repeatability", Some(s));
                let x = *s.get_ref();
                let ok = x.is_finite() && x >= 0.0;
                bad |= !ok;
                cx.number(
                    &what,
                    &format!("repeatability.{k}"),
                    s,
                    ok,
                    "finite and ≥ 0",
                )
            })
        };
        let rel = key("rel", pick(&rr.rel, &dr.rel));
        let abs = key("abs_N", pick(&rr.abs_N, &dr.abs_N));
        if rel >= 1.0 && !bad {
            let l = pick(&rr.rel, &dr.rel).map_or(self.line, |s| cx.line(s));
            cx.error(
                l,
                format!(
                    "{what}repeatability.rel = {rel}: a fraction of |F_x|, below 1 (0.02 is 2 %)"
                ),
            );
            return None;
        }
        (!bad).then_some(Some(Repeatability { rel, abs }))
    }

    /// `nominal = { load_N, speed_mps, inflation_kPa, tire_temp_C, ice_temp_C }`,
    /// merged key by key; None on an error.
    fn nominal(&self, cx: &mut Ctx) -> Option<Nominal> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let empty = NominalToml::default();
        let (rn, dn) = (
            r.nominal.as_ref().unwrap_or(&empty),
            d.nominal.as_ref().unwrap_or(&empty),
        );
        let mut bad = false;
        let mut key = |k: &str, run: &S<f64>, def: &S<f64>, positive: bool| {
            pick(run, def).map(|s| {
                let x = *s.get_ref();
                let ok = x.is_finite() && (!positive || x > 0.0);
                bad |= !ok;
                let need = if positive { "finite and > 0" } else { "finite" };
                cx.number(&what, &format!("nominal.{k}"), s, ok, need)
            })
        };
        let n = Nominal {
            load_n: key("load_N", &rn.load_N, &dn.load_N, true),
            speed_mps: key("speed_mps", &rn.speed_mps, &dn.speed_mps, true),
            inflation_kpa: key("inflation_kPa", &rn.inflation_kPa, &dn.inflation_kPa, true),
            tire_temp_c: key("tire_temp_C", &rn.tire_temp_C, &dn.tire_temp_C, false),
            ice_temp_c: key("ice_temp_C", &rn.ice_temp_C, &dn.ice_temp_C, false),
        };
        (!bad).then_some(n)
    }

    /// The record, its format and units, the map and its frames.
    fn files(&self, cx: &mut Ctx) -> Option<Files> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let record_key = self.need(cx, "record", pick(&r.record, &d.record));
        self.took(cx, "record", record_key);
        self.took(cx, "map", pick(&r.map, &d.map));
        let record = record_key.and_then(|s| cx.file("record", s, &what));
        let map = self
            .need(cx, "map", pick(&r.map, &d.map))
            .and_then(|s| cx.file("map", s, &what));
        let format = match pick(&r.format, &d.format) {
            Some(f) => Format::parse(f.get_ref()).or_else(|| {
                let l = cx.line(f);
                cx.error(
                    l,
                    format!(
                        "{what}format = \"{}\": expected \"tydex\" or \"csv\"",
                        f.get_ref()
                    ),
                );
                None
            }),
            None => record_key.and_then(|s| {
                Format::of_extension(Path::new(s.get_ref())).or_else(|| {
                    let l = cx.line(s);
                    cx.error(
                        l,
                        format!(
                            "{what}record = \"{}\": give `format` (\"tydex\" or \"csv\"): the file name does not say (.tdx, .csv, .tsv, .txt, .dat)",
                            s.get_ref()
                        ),
                    );
                    None
                })
            }),
        };
        let units = units_of(r, d);
        let frames = match (pick(&r.frame, &d.frame), pick(&r.frames, &d.frames)) {
            (Some(f), Some(_)) => {
                let l = cx.line(f);
                cx.error(l, format!("{what}give `frame` or `frames`, not both"));
                None
            }
            (Some(f), None) => Some(MapFrames::Number(*f.get_ref())),
            (None, Some(s)) if s.get_ref() == "window" => {
                let t0 = pick(&r.map_t0_s, &d.map_t0_s).map_or(0.0, |t| {
                    cx.number(&what, "map_t0_s", t, true, "a finite time in s")
                });
                Some(MapFrames::Window { t0 })
            }
            (None, Some(s)) => {
                let l = cx.line(s);
                cx.error(
                    l,
                    format!(
                        "{what}frames = \"{}\": the one value is \"window\" (or give `frame = N`)",
                        s.get_ref()
                    ),
                );
                None
            }
            (None, None) => Some(MapFrames::All),
        };
        let units = units.map(|u| u.into_iter().map(|(k, v)| (k, v.into_inner())).collect());
        Some((format?, record?, map?, frames?, units))
    }

    /// Inflation (Pa), tread and ice temperatures (°C).
    fn conditions(&self, cx: &mut Ctx) -> Option<(f64, f64, f64)> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let inflation = self
            .need(
                cx,
                "inflation_kPa",
                pick(&r.inflation_kPa, &d.inflation_kPa),
            )
            .map(|s| cx.number(&what, "inflation_kPa", s, *s.get_ref() > 0.0, "> 0 kPa"));
        let tire = self
            .need(cx, "tire_temp_C", pick(&r.tire_temp_C, &d.tire_temp_C))
            .map(|s| cx.number(&what, "tire_temp_C", s, true, "a finite °C"));
        // the ice the model takes, as tests.csv takes it (refused here at the recipe's
        // line, not at the campaign's row)
        let (lo, hi) = crate::io::checks::plausibility::ICE_TEMP_DOMAIN_C;
        let ice = self
            .need(cx, "ice_temp_C", pick(&r.ice_temp_C, &d.ice_temp_C))
            .map(|s| {
                let v = *s.get_ref();
                cx.number(
                    &what,
                    "ice_temp_C",
                    s,
                    v > lo && v < hi,
                    "below 0 °C and above −41 °C (ice the model takes, Eq. 18)",
                )
            });
        Some((crate::units::from_kpa(inflation?), tire?, ice?))
    }

    /// The channel names, the slip's source and the thermocouples.
    fn channels(&self, cx: &mut Ctx) -> Option<(ChannelNames, SlipSource, Option<Thermocouples>)> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let empty = ChannelsToml::default();
        let (rc, dc) = (
            r.channels.as_ref().unwrap_or(&empty),
            d.channels.as_ref().unwrap_or(&empty),
        );
        let name = |s: &Spanned<String>| s.get_ref().clone();
        let mut need = |key: &str, v: Option<&Spanned<String>>| {
            self.need(cx, &format!("channels.{key}"), v).map(name)
        };
        let fx = need("fx", pick(&rc.fx, &dc.fx));
        let fz = need("fz", pick(&rc.fz, &dc.fz));
        let v = need("v", pick(&rc.v, &dc.v));
        let time = pick(&rc.time, &dc.time).map(name);
        for (k, v) in [
            ("fx", pick(&rc.fx, &dc.fx)),
            ("fz", pick(&rc.fz, &dc.fz)),
            ("v", pick(&rc.v, &dc.v)),
            ("time", pick(&rc.time, &dc.time)),
            ("omega", pick(&rc.omega, &dc.omega)),
            ("slip", pick(&rc.slip, &dc.slip)),
            ("r_e", pick(&rc.r_e, &dc.r_e)),
            (
                "thermocouple_base",
                pick(&rc.thermocouple_base, &dc.thermocouple_base),
            ),
        ] {
            self.took(cx, &format!("channels.{k}"), v);
        }
        self.took(
            cx,
            "channels.thermocouples",
            pick(&rc.thermocouples, &dc.thermocouples),
        );
        self.took(cx, "r_e_m", pick(&r.r_e_m, &d.r_e_m));
        // Two keys that say one thing (R_e in m or a channel; ω or a slip channel):
        // the run's own choice wins over [defaults]' whole, so a run can override a
        // default r_e_m with its channels.r_e.
        let run_r_e = r.r_e_m.is_some() || rc.r_e.is_some();
        let (r_e_m, r_e_ch) = if run_r_e {
            (r.r_e_m.as_ref(), rc.r_e.as_ref())
        } else {
            (d.r_e_m.as_ref(), dc.r_e.as_ref())
        };
        let run_slip = rc.omega.is_some() || rc.slip.is_some();
        let (omega_ch, slip_ch) = if run_slip {
            (rc.omega.as_ref(), rc.slip.as_ref())
        } else {
            (dc.omega.as_ref(), dc.slip.as_ref())
        };
        let r_e = match (r_e_m, r_e_ch) {
            (Some(m), Some(_)) => {
                let l = cx.line(m);
                cx.error(l, format!("{what}give `r_e_m` or `channels.r_e`, not both"));
                None
            }
            (Some(m), None) => Some(RollingRadius::Metres(cx.number(
                &what,
                "r_e_m",
                m,
                *m.get_ref() > 0.0,
                "> 0 m",
            ))),
            (None, Some(c)) => Some(RollingRadius::Channel(name(c))),
            (None, None) => None,
        };
        let slip = match (omega_ch, slip_ch) {
            (Some(o), Some(_)) => {
                let l = cx.line(o);
                cx.error(
                    l,
                    format!(
                        "{what}give `channels.omega` (slip by Eq. 30) or `channels.slip`, not both"
                    ),
                );
                None
            }
            (Some(o), None) => match r_e {
                Some(r_e) => Some(SlipSource::Omega {
                    channel: name(o),
                    r_e,
                }),
                None => {
                    cx.error(
                        self.line,
                        format!("{what}`r_e_m` is missing: slip from channels.omega needs the effective rolling radius (r_e_m, or channels.r_e)"),
                    );
                    None
                }
            },
            (None, Some(s)) => Some(SlipSource::Channel(name(s))),
            (None, None) => {
                cx.error(
                    self.line,
                    format!("{what}`channels.omega` (with r_e_m) or `channels.slip` is missing: the slip comes from one"),
                );
                None
            }
        };
        let thermocouples = self.thermocouples(cx, rc, dc);
        let singles = [
            ("fx", pick(&rc.fx, &dc.fx)),
            ("fz", pick(&rc.fz, &dc.fz)),
            ("v", pick(&rc.v, &dc.v)),
            ("time", pick(&rc.time, &dc.time)),
            ("omega", omega_ch),
            ("slip", slip_ch),
            ("r_e", r_e_ch),
            (
                "thermocouple_base",
                pick(&rc.thermocouple_base, &dc.thermocouple_base),
            ),
        ];
        let list = pick(&rc.thermocouples, &dc.thermocouples);
        if self.channels_clash(cx, &singles, list) {
            return None;
        }
        Some((
            ChannelNames {
                time,
                fx: fx?,
                fz: fz?,
                v: v?,
            },
            slip?,
            thermocouples?,
        ))
    }

    /// Whether two quantities read one channel, or a thermocouple is listed twice
    /// (each an error at its recipe line): one column read as two quantities.
    fn channels_clash(
        &self,
        cx: &mut Ctx,
        singles: &[(&str, Option<&Spanned<String>>)],
        list: Option<&Spanned<Vec<String>>>,
    ) -> bool {
        let what = self.what();
        let mut taken: Vec<(&str, &String)> = Vec::new();
        let mut clash = false;
        for &(key, ch) in singles {
            let Some(ch) = ch else { continue };
            if let Some((first, _)) = taken.iter().find(|(_, n)| *n == ch.get_ref()) {
                let l = cx.line(ch);
                cx.error(
                    l,
                    format!(
                        "{what}channels.{key} = \"{}\" is channels.{first} too: each quantity needs a channel of its own",
                        ch.get_ref()
                    ),
                );
                clash = true;
            } else {
                taken.push((key, ch.get_ref()));
            }
        }
        let Some(list) = list else { return clash };
        let names = list.get_ref();
        for (k, n) in names.iter().enumerate() {
            let other = taken.iter().find(|(_, t)| *t == n).map(|(key, _)| *key);
            let why = match other {
                Some(key) => format!("is channels.{key} too"),
                None if names[..k].contains(n) => "twice".to_string(),
                None => continue,
            };
            let l = cx.line(list);
            cx.error(
                l,
                format!(
                    "{what}channels.thermocouples lists \"{n}\" {why}: each thermocouple needs a channel of its own"
                ),
            );
            return true;
        }
        clash
    }

    /// The thermocouples, if the run has any: Some(None) when it has none, None on
    /// an error.
    fn thermocouples(
        &self,
        cx: &mut Ctx,
        rc: &ChannelsToml,
        dc: &ChannelsToml,
    ) -> Option<Option<Thermocouples>> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let run_base = r.thermocouple_base_C.is_some() || rc.thermocouple_base.is_some();
        let (base_c, base_ch) = if run_base {
            (
                r.thermocouple_base_C.as_ref(),
                rc.thermocouple_base.as_ref(),
            )
        } else {
            (
                d.thermocouple_base_C.as_ref(),
                dc.thermocouple_base.as_ref(),
            )
        };
        self.took(cx, "thermocouple_base_C", base_c);
        let Some(list) = pick(&rc.thermocouples, &dc.thermocouples) else {
            if let Some(b) = base_c {
                let l = cx.line(b);
                cx.error(
                    l,
                    format!("{what}thermocouple_base_C without channels.thermocouples"),
                );
                return None;
            }
            return Some(None);
        };
        if list.get_ref().is_empty() {
            let l = cx.line(list);
            cx.error(l, format!("{what}channels.thermocouples is empty"));
            return None;
        }
        let base = match (base_c, base_ch) {
            (Some(b), Some(_)) => {
                let l = cx.line(b);
                cx.error(
                    l,
                    format!("{what}give `thermocouple_base_C` or `channels.thermocouple_base`, not both"),
                );
                return None;
            }
            (Some(b), None) => {
                Base::Celsius(cx.number(&what, "thermocouple_base_C", b, true, "a finite °C"))
            }
            (None, Some(c)) => Base::Channel(c.get_ref().clone()),
            (None, None) => {
                cx.error(
                    self.line,
                    format!("{what}`thermocouple_base_C` is missing: ΔT = mean(thermocouples) − base needs a base (or channels.thermocouple_base)"),
                );
                return None;
            }
        };
        let resolution =
            pick(&r.thermocouple_resolution_C, &d.thermocouple_resolution_C).map_or(0.0, |s| {
                cx.number(
                    &what,
                    "thermocouple_resolution_C",
                    s,
                    *s.get_ref() >= 0.0,
                    "≥ 0 K",
                )
            });
        Some(Some(Thermocouples {
            channels: list.get_ref().clone(),
            base,
            resolution,
        }))
    }

    /// The window: given by `t_start_s` and `t_end_s`, else found by `window`'s rule.
    fn window(&self, cx: &mut Ctx) -> Option<WindowChoice> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        // The run's own choice wins: its times, else its `window`, else [defaults]'.
        let own_times = r.t_start_s.is_some() || r.t_end_s.is_some();
        let times = if own_times {
            (r.t_start_s.as_ref(), r.t_end_s.as_ref())
        } else if r.window.is_some() {
            (None, None)
        } else {
            (d.t_start_s.as_ref(), d.t_end_s.as_ref())
        };
        self.took(cx, "t_start_s", times.0);
        self.took(cx, "t_end_s", times.1);
        match times {
            (Some(a), Some(b)) => {
                let (t_start, t_end) = (*a.get_ref(), *b.get_ref());
                if !(t_start.is_finite() && t_end.is_finite() && t_start < t_end) {
                    let l = cx.line(a);
                    cx.error(
                        l,
                        format!("{what}t_start_s = {t_start}, t_end_s = {t_end}: finite, with start < end"),
                    );
                    return None;
                }
                return Some(WindowChoice::Given { t_start, t_end });
            }
            (Some(s), None) | (None, Some(s)) => {
                let l = cx.line(s);
                cx.error(
                    l,
                    format!("{what}give both `t_start_s` and `t_end_s`, or neither"),
                );
                return None;
            }
            (None, None) => {}
        }
        let empty = WindowToml::default();
        let (rw, dw) = (
            r.window.as_ref().unwrap_or(&empty),
            d.window.as_ref().unwrap_or(&empty),
        );
        let mut key = |k: &str, run: &S<f64>, def: &S<f64>, ok: fn(f64) -> bool, need: &str| {
            let v = self.need(cx, &format!("window.{k}"), pick(run, def));
            self.took(cx, &format!("window.{k}"), v);
            v.map(|s| cx.number(&what, &format!("window.{k}"), s, ok(*s.get_ref()), need))
        };
        let frac = |v: f64| (0.0..1.0).contains(&v);
        let nonneg = |v: f64| v >= 0.0;
        let settling = key(
            "settling_s",
            &rw.settling_s,
            &dw.settling_s,
            nonneg,
            "≥ 0 s",
        );
        let fz_rel = key("fz_rel", &rw.fz_rel, &dw.fz_rel, frac, "in [0, 1)");
        let v_rel = key("v_rel", &rw.v_rel, &dw.v_rel, frac, "in [0, 1)");
        let slip_abs = key("slip_abs", &rw.slip_abs, &dw.slip_abs, nonneg, "≥ 0");
        let min_duration = key(
            "min_duration_s",
            &rw.min_duration_s,
            &dw.min_duration_s,
            nonneg,
            "≥ 0 s",
        );
        Some(WindowChoice::Detect(SteadyRule {
            settling: settling?,
            fz_rel: fz_rel?,
            v_rel: v_rel?,
            slip_abs: slip_abs?,
            min_duration: min_duration?,
        }))
    }
}

/// tydex: `[defaults]` with, below it, what the run's TYDEX record gives
/// (docs/formats.md "TYDEX", `tydex::Declarations`): the channels of standard
/// names, the thermocouples (when a base is given), R_e (its constant, else its
/// channel) and the inflation pressure (its constant). The run's `inflation_kPa`
/// and `r_e_m` (or `[defaults]`') are checked against the record's constants
/// here ([`tydex::value_for`], errors at their lines). A value taken from the
/// record is reported at the run's `record` key. None: not a TYDEX run, or its
/// record does not read (the import reports why).
fn with_record(cx: &mut Ctx, index: usize, run: &RunToml, d: &RunToml) -> Option<RunToml> {
    let record = pick(&run.record, &d.record)?;
    let format = match pick(&run.format, &d.format) {
        Some(f) => Format::parse(f.get_ref()),
        None => Format::of_extension(Path::new(record.get_ref())),
    };
    if format != Some(Format::Tydex) {
        return None;
    }
    let t = tydex::declarations(&cx.base.join(record.get_ref())).ok()?;
    let what = match &run.test_id {
        Some(id) => format!("run {index} (`{}`): ", id.get_ref()),
        None => format!("run {index}: "),
    };
    let inflation = pick(&run.inflation_kPa, &d.inflation_kPa);
    let r_e_m = pick(&run.r_e_m, &d.r_e_m);
    for (key, role, given, si) in [
        (
            "inflation_kPa",
            Role::Inflation,
            inflation,
            crate::units::PA_PER_KPA,
        ),
        ("r_e_m", Role::RollingRadius, r_e_m, 1.0),
    ] {
        let Some(s) = given else { continue };
        let written = format!("{key} = {}", s.get_ref());
        if let Err(m) = tydex::value_for(Some(&t), role, Some((s.get_ref() * si, &written))) {
            let l = cx.line(s);
            cx.error(l, format!("{what}{m}"));
        }
    }
    let at = record.span();
    let here = |v| Some(Spanned::new(at.clone(), v));
    let standard = |role| t.standard_channel(role).map(|c| c.name.clone());
    let empty = ChannelsToml::default();
    let rc = run.channels.as_ref().unwrap_or(&empty);
    let mut c = d.channels.clone().unwrap_or_default();
    for (mine, run_has, role) in [
        (&mut c.fx, rc.fx.is_some(), Role::Fx),
        (&mut c.fz, rc.fz.is_some(), Role::Fz),
        (&mut c.v, rc.v.is_some(), Role::V),
        (&mut c.time, rc.time.is_some(), Role::Time),
    ] {
        if mine.is_none() && !run_has {
            *mine = standard(role).and_then(here);
        }
    }
    let slip_channel = rc.slip.is_some() || c.slip.is_some();
    if rc.omega.is_none() && c.omega.is_none() && !slip_channel {
        c.omega = standard(Role::Omega).and_then(here);
    }
    let base = pick(&run.thermocouple_base_C, &d.thermocouple_base_C).is_some()
        || rc.thermocouple_base.is_some()
        || c.thermocouple_base.is_some();
    let thermocouples = t.thermocouples();
    if rc.thermocouples.is_none() && c.thermocouples.is_none() && base && !thermocouples.is_empty()
    {
        c.thermocouples = Some(Spanned::new(at.clone(), thermocouples));
    }
    let mut out = RunToml {
        channels: None,
        ..d.clone()
    };
    if r_e_m.is_none() && rc.r_e.is_none() && c.r_e.is_none() && !slip_channel {
        match tydex::value_for(Some(&t), Role::RollingRadius, None) {
            Ok(Some(m)) => out.r_e_m = Some(Spanned::new(at.clone(), m)),
            Ok(None) => c.r_e = standard(Role::RollingRadius).and_then(here),
            Err(m) => {
                let l = cx.line(record);
                cx.error(l, format!("{what}r_e_m: {m}"));
            }
        }
    }
    if inflation.is_none() {
        match tydex::value_for(Some(&t), Role::Inflation, None) {
            Ok(v) => {
                out.inflation_kPa = v.map(|p| Spanned::new(at.clone(), crate::units::to_kpa(p)))
            }
            Err(m) => {
                let l = cx.line(record);
                cx.error(l, format!("{what}inflation_kPa: {m}"));
            }
        }
    }
    out.channels = Some(c);
    Some(out)
}

/// A delimited record's units: `[defaults]`' merged with the run's, key by key.
fn units_of(r: &RunToml, d: &RunToml) -> Option<BTreeMap<String, Spanned<String>>> {
    if r.units.is_none() && d.units.is_none() {
        return None;
    }
    let mut u = d.units.clone().unwrap_or_default();
    u.extend(r.units.clone().unwrap_or_default());
    Some(u)
}

/// The recipe's keys, each table's list: every key not listed is reported, all of
/// them, with its line (serde's `deny_unknown_fields` stops at the first).
const TOP_KEYS: &[&str] = &[
    "name",
    "description",
    "compounds",
    "synthetic",
    "leading_edge",
    "slip_convention",
    "load_tolerance",
    "allow_load_mismatch",
    "out",
    "defaults",
    "run",
    "truth",
    "synthesis",
    "plausibility",
];
const RUN_KEYS: &[&str] = &[
    "test_id",
    "tire",
    "mode",
    "format",
    "record",
    "map",
    "frame",
    "frames",
    "map_t0_s",
    "inflation_kPa",
    "tire_temp_C",
    "ice_temp_C",
    "r_e_m",
    "fx_resolution_N",
    "thermocouple_base_C",
    "thermocouple_resolution_C",
    "t_start_s",
    "t_end_s",
    "window",
    "channels",
    "units",
    "repeatability",
    "nominal",
    "condition",
];
const WINDOW_KEYS: &[&str] = &[
    "settling_s",
    "fz_rel",
    "v_rel",
    "slip_abs",
    "min_duration_s",
];
const CHANNEL_KEYS: &[&str] = &[
    "time",
    "fx",
    "fz",
    "v",
    "omega",
    "slip",
    "r_e",
    "thermocouples",
    "thermocouple_base",
];
const REPEATABILITY_KEYS: &[&str] = &["rel", "abs_N"];
const NOMINAL_KEYS: &[&str] = &[
    "load_N",
    "speed_mps",
    "inflation_kPa",
    "tire_temp_C",
    "ice_temp_C",
];
/// `[plausibility]`'s keys (src/io/import/plausible.rs).
pub const PLAUSIBILITY_KEYS: &[&str] = &[
    "fx_fz_min",
    "fx_fz_min_slip",
    "fx_fz_max",
    "thermocouple_rise_max_K",
    "trend_rel",
    "trend_sigmas",
    "slip_trend_abs",
    "free_rolling_fx_fz_max",
];

/// A table's keys (with their positions) and values.
type Entries = Vec<(Spanned<String>, Node)>;

/// A TOML document's tables with the position of each key, for the key pass.
enum Node {
    Table(Entries),
    Array(Vec<Node>),
    Leaf,
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NodeVisitor)
    }
}

struct NodeVisitor;

impl<'de> serde::de::Visitor<'de> for NodeVisitor {
    type Value = Node;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a TOML value")
    }
    fn visit_bool<E>(self, _: bool) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_str<E>(self, _: &str) -> Result<Node, E> {
        Ok(Node::Leaf)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Node, A::Error> {
        let mut v = Vec::new();
        while let Some(n) = a.next_element::<Node>()? {
            v.push(n);
        }
        Ok(Node::Array(v))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Node, A::Error> {
        let mut v = Vec::new();
        while let Some(k) = a.next_key::<Spanned<String>>()? {
            let n = a.next_value::<Node>()?;
            v.push((k, n));
        }
        Ok(Node::Table(v))
    }
}

/// The closest known key to `key` (at most two edits away), for a hint.
fn closest<'k>(key: &str, known: &[&'k str]) -> Option<&'k str> {
    let d = |a: &str, b: &str| {
        let (a, b): (Vec<char>, Vec<char>) = (
            a.to_lowercase().chars().collect(),
            b.to_lowercase().chars().collect(),
        );
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.iter().enumerate() {
            let mut prev = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let cur = row[j + 1];
                row[j + 1] = (prev + usize::from(ca != cb))
                    .min(row[j] + 1)
                    .min(row[j + 1] + 1);
                prev = cur;
            }
        }
        row[b.len()]
    };
    known
        .iter()
        .map(|k| (d(key, k), *k))
        .filter(|(n, _)| *n <= 2)
        .min()
        .map(|(_, k)| k)
}

/// Every key of the recipe not in its table's list: (line, message), in file order.
/// A document the pass cannot read (which the typed read then reports) gives none.
fn unknown_keys(text: &str) -> Vec<(usize, String)> {
    let Ok(Node::Table(top)) = toml::from_str::<Node>(text) else {
        return Vec::new();
    };
    let index = LineIndex::new(text);
    let mut out = Vec::new();
    let mut check = |entries: &[(Spanned<String>, Node)], known: &[&str], at: &str| {
        for (k, _) in entries {
            if !known.contains(&k.get_ref().as_str()) {
                let hint = closest(k.get_ref(), known)
                    .map_or(String::new(), |c| format!("; did you mean `{c}`?"));
                out.push((
                    index.line(k.span().start),
                    format!("unknown key `{}` in {at}{hint}", k.get_ref()),
                ));
            }
        }
    };
    check(&top, TOP_KEYS, "the recipe");
    let mut runs: Vec<(String, &Entries)> = Vec::new();
    let mut default_id = None;
    for (k, n) in &top {
        match (k.get_ref().as_str(), n) {
            ("defaults", Node::Table(t)) => runs.push(("[defaults]".into(), t)),
            ("run", Node::Array(a)) => {
                for (i, r) in a.iter().enumerate() {
                    if let Node::Table(t) = r {
                        runs.push((format!("[[run]] {}", i + 1), t));
                    }
                }
            }
            ("plausibility", Node::Table(t)) => check(t, PLAUSIBILITY_KEYS, "[plausibility]"),
            _ => {}
        }
    }
    for (at, t) in runs {
        check(t, RUN_KEYS, &at);
        if at == "[defaults]" {
            // a default every run would share: two runs of one id
            if let Some((k, _)) = t.iter().find(|(k, _)| k.get_ref() == "test_id") {
                default_id = Some(index.line(k.span().start));
            }
        }
        for (k, n) in t {
            let known = match k.get_ref().as_str() {
                "window" => WINDOW_KEYS,
                "channels" => CHANNEL_KEYS,
                "repeatability" => REPEATABILITY_KEYS,
                "nominal" => NOMINAL_KEYS,
                _ => continue,
            };
            if let Node::Table(inner) = n {
                check(inner, known, &format!("{at}'s `{}`", k.get_ref()));
            }
        }
    }
    if let Some(line) = default_id {
        out.push((
            line,
            "`test_id` in [defaults]: each [[run]] names its own test_id (no two runs share one)"
                .to_string(),
        ));
    }
    out.sort_by_key(|(l, _)| *l);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_unknown_key_is_found_at_its_line_with_a_hint() {
        let text = "name = \"x\"\nnmae = 1\n[defaults]\nchannels = { fx = \"A\", fzz = \"B\" }\n\
                    [[run]]\ntest_id = \"a\"\n[[run]]\nrepeatability = { rel = 0.1, abs = 2 }\n\
                    [plausibility]\nfx_fz_max = 2.0\nbogus = 1\n";
        let found = unknown_keys(text);
        let lines: Vec<usize> = found.iter().map(|(l, _)| *l).collect();
        assert_eq!(lines, [2, 4, 8, 11], "{found:?}");
        assert!(found[0]
            .1
            .contains("`nmae` in the recipe; did you mean `name`?"));
        assert!(found[1]
            .1
            .contains("`fzz` in [defaults]'s `channels`; did you mean `fz`?"));
        assert!(found[2].1.contains("`abs` in [[run]] 2's `repeatability`"));
        assert!(found[3].1.contains("`bogus` in [plausibility]"));
        assert_eq!(closest("tyre", RUN_KEYS), Some("tire"));
        assert_eq!(closest("zzzzzz", RUN_KEYS), None);
    }

    #[test]
    fn repeatability_is_relative_to_the_force_floored_at_the_load() {
        let r = Repeatability {
            rel: 0.02,
            abs: 5.0,
        };
        // braking at |F_x| = 1500 N: σ_rep = √((0.02·1500)² + 5²) = √(900 + 25)
        assert!((r.sigma(-1500.0, 5000.0) - 925f64.sqrt()).abs() < 1e-12);
        // free rolling (F_x = −40 N < 1 % of 5000 N): the floor, √((0.02·50)² + 5²)
        assert!((r.sigma(-40.0, 5000.0) - 26f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn run_headers_are_found_with_comments_and_spaces() {
        let text = "name = 1\n[[run]]\na = 1\n  [[ run ]] # two\n[[runs]]\n";
        assert_eq!(run_headers(text), [2, 4]);
    }
}
