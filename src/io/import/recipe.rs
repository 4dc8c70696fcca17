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
//! collected, not only the first.
//!
//! `slip_convention` is applied once: it says how a record's slip channel is
//! signed and how `tests.csv` records slip (it is copied to `campaign.toml`, whose
//! loader converts back). A slip computed from ω, R_e and V is Eq. 30's s and is
//! written in the convention; a slip channel's mean is written as recorded.

use crate::io::campaign::{LeadingEdge, Mode};
use crate::io::checks::plausibility::SlipConvention;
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
    pub runs: Vec<Run>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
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
}

type S<T> = Option<Spanned<T>>;

/// `[defaults]` and each `[[run]]`: every key optional here, required after the
/// merge.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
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
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct WindowToml {
    settling_s: S<f64>,
    fz_rel: S<f64>,
    v_rel: S<f64>,
    slip_abs: S<f64>,
    min_duration_s: S<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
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
        let resolved = RunCheck {
            index: k + 1,
            line,
            run,
            defaults: &r.defaults,
            tires: tires.as_ref(),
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
        runs,
    })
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
        let files = self.files(cx);
        // tydex: a TYDEX record's standard channels and constants fill the keys
        // the run leaves out, and its constants are cross-checked (tydex.rs)
        let record = files
            .as_ref()
            .filter(|f| f.0 == Format::Tydex)
            .and_then(|f| tydex::declarations(&f.1).ok());
        let record = record.as_ref();
        let parts = Parts {
            files,
            conditions: self.conditions(cx, record),
            channels: self.channels(cx, record),
            window: self.window(cx),
            fx_resolution,
        };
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
        })
    }

    /// The record, its format and units, the map and its frames.
    fn files(&self, cx: &mut Ctx) -> Option<Files> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let record_key = self.need(cx, "record", pick(&r.record, &d.record));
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

    /// tydex: a key the run may leave to its TYDEX record ([`tydex::value_for`]):
    /// the run's value (SI) cross-checked against the record's constant, else the
    /// constant; else the key is missing. Errors at the key's line (or the run's).
    fn or_record(
        &self,
        cx: &mut Ctx,
        record: Option<&tydex::Declarations>,
        role: Role,
        key: &str,
        given: Option<(&Spanned<f64>, f64)>,
    ) -> Option<f64> {
        let line = given.map_or(self.line, |(s, _)| cx.line(s));
        let written = given.map(|(s, _)| format!("{key} = {}", s.get_ref()));
        let given = given.zip(written.as_deref()).map(|((_, v), w)| (v, w));
        match tydex::value_for(record, role, given) {
            Ok(Some(v)) => Some(v),
            Ok(None) => {
                self.need::<f64>(cx, key, None);
                None
            }
            Err(m) => {
                cx.error(line, format!("{}{m}", self.what()));
                None
            }
        }
    }

    /// Inflation (Pa), tread and ice temperatures (°C).
    fn conditions(
        &self,
        cx: &mut Ctx,
        record: Option<&tydex::Declarations>,
    ) -> Option<(f64, f64, f64)> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let given = pick(&r.inflation_kPa, &d.inflation_kPa).map(|s| {
            let v = cx.number(&what, "inflation_kPa", s, *s.get_ref() > 0.0, "> 0 kPa");
            (s, crate::units::from_kpa(v))
        });
        let inflation = self.or_record(cx, record, Role::Inflation, "inflation_kPa", given);
        let tire = self
            .need(cx, "tire_temp_C", pick(&r.tire_temp_C, &d.tire_temp_C))
            .map(|s| cx.number(&what, "tire_temp_C", s, true, "a finite °C"));
        let ice = self
            .need(cx, "ice_temp_C", pick(&r.ice_temp_C, &d.ice_temp_C))
            .map(|s| cx.number(&what, "ice_temp_C", s, true, "a finite °C"));
        Some((inflation?, tire?, ice?))
    }

    /// The channel names, the slip's source and the thermocouples.
    fn channels(
        &self,
        cx: &mut Ctx,
        record: Option<&tydex::Declarations>,
    ) -> Option<(ChannelNames, SlipSource, Option<Thermocouples>)> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let empty = ChannelsToml::default();
        let (rc, dc) = (
            r.channels.as_ref().unwrap_or(&empty),
            d.channels.as_ref().unwrap_or(&empty),
        );
        let name = |s: &Spanned<String>| s.get_ref().clone();
        // tydex: the record's channel of a standard name, for a key left out
        let standard = |role| {
            record
                .and_then(|t| t.standard_channel(role))
                .map(|c| c.name.clone())
        };
        let mut need = |key: &str, v: Option<&Spanned<String>>, role| match v {
            None if standard(role).is_some() => standard(role),
            _ => self.need(cx, &format!("channels.{key}"), v).map(name),
        };
        let fx = need("fx", pick(&rc.fx, &dc.fx), Role::Fx);
        let fz = need("fz", pick(&rc.fz, &dc.fz), Role::Fz);
        let v = need("v", pick(&rc.v, &dc.v), Role::V);
        let time = pick(&rc.time, &dc.time)
            .map(name)
            .or_else(|| standard(Role::Time));
        let r_e = match (pick(&r.r_e_m, &d.r_e_m), pick(&rc.r_e, &dc.r_e)) {
            (Some(m), Some(_)) => {
                let l = cx.line(m);
                cx.error(l, format!("{what}give `r_e_m` or `channels.r_e`, not both"));
                None
            }
            (Some(m), None) => {
                let v = cx.number(&what, "r_e_m", m, *m.get_ref() > 0.0, "> 0 m");
                // tydex: cross-checked against the record's R_e constant
                self.or_record(cx, record, Role::RollingRadius, "r_e_m", Some((m, v)))
                    .map(RollingRadius::Metres)
            }
            (None, Some(c)) => Some(RollingRadius::Channel(name(c))),
            // tydex: the record's R_e constant, else its R_e channel
            (None, None) => match tydex::value_for(record, Role::RollingRadius, None) {
                Ok(Some(m)) => Some(RollingRadius::Metres(m)),
                Ok(None) => standard(Role::RollingRadius).map(RollingRadius::Channel),
                Err(m) => {
                    cx.error(self.line, format!("{what}{m}"));
                    None
                }
            },
        };
        let omega = pick(&rc.omega, &dc.omega).map(|o| (cx.line(o), name(o)));
        // tydex: the record's ω of a standard name when the run gives neither
        let omega = match (omega, pick(&rc.slip, &dc.slip)) {
            (None, None) => standard(Role::Omega).map(|o| (self.line, o)),
            (o, _) => o,
        };
        let slip = match (omega, pick(&rc.slip, &dc.slip)) {
            (Some((l, _)), Some(_)) => {
                cx.error(
                    l,
                    format!(
                        "{what}give `channels.omega` (slip by Eq. 30) or `channels.slip`, not both"
                    ),
                );
                None
            }
            (Some((_, o)), None) => match r_e {
                Some(r_e) => Some(SlipSource::Omega { channel: o, r_e }),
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
        let thermocouples = self.thermocouples(cx, rc, dc, record);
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

    /// The thermocouples, if the run has any: Some(None) when it has none, None on
    /// an error.
    fn thermocouples(
        &self,
        cx: &mut Ctx,
        rc: &ChannelsToml,
        dc: &ChannelsToml,
        record: Option<&tydex::Declarations>,
    ) -> Option<Option<Thermocouples>> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        let base_c = pick(&r.thermocouple_base_C, &d.thermocouple_base_C);
        let base_ch = pick(&rc.thermocouple_base, &dc.thermocouple_base);
        // tydex: with a base but no list, the record's thermocouples by standard name
        let standard = record.map(tydex::Declarations::thermocouples);
        let standard =
            standard.filter(|s| !s.is_empty() && (base_c.is_some() || base_ch.is_some()));
        let list = match (pick(&rc.thermocouples, &dc.thermocouples), standard) {
            (Some(list), _) => {
                if list.get_ref().is_empty() {
                    let l = cx.line(list);
                    cx.error(l, format!("{what}channels.thermocouples is empty"));
                    return None;
                }
                list.get_ref().clone()
            }
            (None, Some(standard)) => standard,
            (None, None) => {
                if let Some(b) = base_c {
                    let l = cx.line(b);
                    cx.error(
                        l,
                        format!("{what}thermocouple_base_C without channels.thermocouples"),
                    );
                    return None;
                }
                return Some(None);
            }
        };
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
            channels: list,
            base,
            resolution,
        }))
    }

    /// The window: given by `t_start_s` and `t_end_s`, else found by `window`'s rule.
    fn window(&self, cx: &mut Ctx) -> Option<WindowChoice> {
        let (r, d) = (self.run, self.defaults);
        let what = self.what();
        match (
            pick(&r.t_start_s, &d.t_start_s),
            pick(&r.t_end_s, &d.t_end_s),
        ) {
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

/// A delimited record's units: `[defaults]`' merged with the run's, key by key.
fn units_of(r: &RunToml, d: &RunToml) -> Option<BTreeMap<String, Spanned<String>>> {
    if r.units.is_none() && d.units.is_none() {
        return None;
    }
    let mut u = d.units.clone().unwrap_or_default();
    u.extend(r.units.clone().unwrap_or_default());
    Some(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_headers_are_found_with_comments_and_spaces() {
        let text = "name = 1\n[[run]]\na = 1\n  [[ run ]] # two\n[[runs]]\n";
        assert_eq!(run_headers(text), [2, 4]);
    }
}
