//! A test campaign: `campaign.toml` and `tests.csv` (docs/formats.md), with the maps
//! its tests name.
//!
//! The loader finds every problem, not the first: `tests.csv` is read line by line
//! and each bad cell is reported with its line; only when the file is clean are its
//! columns handed to polars as a table.

use super::checks::plausibility::{self as checks, SlipConvention};
use super::compounds::{self, Compounds};
use super::csv::split_line;
use super::tekscan::{self, FrameChoice};
use super::{line_of, read_text, IoError};
use crate::model::contact::PressureMap;
use crate::model::inputs::Param;
use polars::prelude::{Column, DataFrame};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// How bad a problem is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Warning,
    Error,
}

/// One problem found in a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub severity: Severity,
    pub file: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let tag = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        match self.line {
            Some(l) => write!(f, "{tag}: {}:{l}: {}", self.file.display(), self.message),
            None => write!(f, "{tag}: {}: {}", self.file.display(), self.message),
        }
    }
}

impl From<IoError> for Problem {
    fn from(e: IoError) -> Self {
        let (file, line, message) = match e {
            IoError::AtLine {
                file,
                line,
                message,
            } => (file, Some(line), message),
            IoError::InFile { file, message } => (file, None, message),
            IoError::Os {
                file,
                action,
                source,
            } => (file, None, format!("{action}: {source}")),
        };
        Problem {
            severity: Severity::Error,
            file,
            line,
            message,
        }
    }
}

/// Problems collected while loading.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Problems(pub Vec<Problem>);

impl Problems {
    pub fn error(&mut self, file: &Path, line: Option<usize>, message: impl Into<String>) {
        self.push(Severity::Error, file, line, message);
    }
    pub fn warn(&mut self, file: &Path, line: Option<usize>, message: impl Into<String>) {
        self.push(Severity::Warning, file, line, message);
    }
    fn push(
        &mut self,
        severity: Severity,
        file: &Path,
        line: Option<usize>,
        message: impl Into<String>,
    ) {
        self.0.push(Problem {
            severity,
            file: file.to_path_buf(),
            line,
            message: message.into(),
        });
    }
    pub fn has_errors(&self) -> bool {
        self.0.iter().any(|p| p.severity == Severity::Error)
    }
    pub fn errors(&self) -> impl Iterator<Item = &Problem> {
        self.0.iter().filter(|p| p.severity == Severity::Error)
    }
    pub fn warnings(&self) -> impl Iterator<Item = &Problem> {
        self.0.iter().filter(|p| p.severity == Severity::Warning)
    }
}

/// Row order of a campaign's maps along rolling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LeadingEdge {
    #[default]
    FirstRow,
    LastRow,
}

impl LeadingEdge {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "first_row" => Some(LeadingEdge::FirstRow),
            "last_row" => Some(LeadingEdge::LastRow),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            LeadingEdge::FirstRow => "first_row",
            LeadingEdge::LastRow => "last_row",
        }
    }
    /// The map with row 0 at the leading edge.
    pub fn orient(self, map: PressureMap) -> PressureMap {
        match self {
            LeadingEdge::FirstRow => map,
            LeadingEdge::LastRow => map.flipped_rows(),
        }
    }
}

pub use super::checks::plausibility::Mode;

/// One steady test point, SI (temperatures in °C as in the file).
#[derive(Debug, Clone, PartialEq)]
pub struct TestPoint {
    pub id: String,
    pub tire: String,
    pub mode: Mode,
    /// F_z, N
    pub load: f64,
    /// Pa
    pub inflation: f64,
    pub tire_temp_c: f64,
    pub ice_temp_c: f64,
    /// V, m/s
    pub speed: f64,
    pub slip: f64,
    /// Measured longitudinal force, N (signed as measured)
    pub fx: f64,
    /// Its σ, N (0.01 F_z where the file leaves it blank)
    pub fx_sigma: f64,
    /// The map's path, resolved against the campaign folder
    pub map: PathBuf,
    /// Mean thermocouple temperature rise and its σ, K
    pub dt_meas: Option<(f64, f64)>,
    /// Line in tests.csv
    pub line: usize,
    /// The `condition` label (tests of one tire with one label share a condition
    /// group, src/io/conditions.rs)
    pub condition: Option<String>,
    /// The set-point as recorded (`nominal_*` columns), where given
    pub nominal: Nominal,
}

/// A test's set-point as tests.csv records it (`nominal_load_N`,
/// `nominal_speed_mps`, `nominal_inflation_kPa`, `nominal_tire_temp_C`,
/// `nominal_ice_temp_C`), SI (temperatures in °C); None where not given. The
/// condition groups are made of these values where present.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Nominal {
    /// N
    pub load: Option<f64>,
    /// m/s
    pub speed: Option<f64>,
    /// Pa
    pub inflation: Option<f64>,
    pub tire_temp_c: Option<f64>,
    pub ice_temp_c: Option<f64>,
}

/// `campaign.toml`.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignMeta {
    pub name: String,
    pub description: String,
    pub synthetic: bool,
    pub leading_edge: LeadingEdge,
    /// Resolved path of the compounds file
    pub compounds: PathBuf,
    /// The line of campaign.toml's `compounds` key, for a file that is not there
    pub compounds_line: Option<usize>,
    /// `[truth.TIRE]` parameter sets of a synthetic campaign
    pub truth: BTreeMap<String, BTreeMap<Param, f64>>,
    /// How tests.csv records slip (`slip_convention`, default Eq. 30's sign)
    pub slip_convention: SlipConvention,
    /// Largest relative |Σp·A − load_N| / load_N before it is a problem (`load_tolerance`)
    pub load_tolerance: f64,
    /// A fit accepts maps beyond the tolerance (`allow_load_mismatch`)
    pub allow_load_mismatch: bool,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct MetaToml {
    name: String,
    description: String,
    synthetic: bool,
    leading_edge: Option<toml::Spanned<String>>,
    compounds: toml::Spanned<String>,
    truth: Option<BTreeMap<String, BTreeMap<String, toml::Spanned<f64>>>>,
    slip_convention: Option<toml::Spanned<String>>,
    load_tolerance: Option<toml::Spanned<f64>>,
    allow_load_mismatch: Option<bool>,
    /// How a synthetic campaign was made (recorded for people, not interpreted)
    #[serde(rename = "synthesis")]
    _synthesis: Option<toml::Table>,
}

/// A loaded campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    pub dir: PathBuf,
    pub meta: CampaignMeta,
    pub compounds: Compounds,
    pub tests: Vec<TestPoint>,
    /// `tests.csv` as a table (polars), SI columns as in the file
    pub table: DataFrame,
    /// Every warning found while loading, as printed (file, line, message), for the
    /// reports of whatever uses the campaign
    pub warnings: Vec<String>,
}

/// What a campaign is loaded for: a load mismatch is a warning when it is only
/// inspected, and an error for a fit unless the campaign allows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// `validate`, `simulate`, provenance: report, refuse nothing extra
    Inspect,
    /// `fit` and `sensitivity`: every map is read and checked against its load
    Fit,
}

impl Campaign {
    /// A test's map, oriented with row 0 at the leading edge.
    pub fn map(&self, t: &TestPoint) -> Result<PressureMap, IoError> {
        let e = tekscan::read(&t.map)?;
        Ok(self
            .meta
            .leading_edge
            .orient(e.pressure_map(FrameChoice::Mean, &t.map)?))
    }
}

/// The required columns of tests.csv, and the optional ones.
pub const REQUIRED: [&str; 11] = [
    "test_id",
    "tire",
    "mode",
    "load_N",
    "inflation_kPa",
    "tire_temp_C",
    "ice_temp_C",
    "speed_mps",
    "slip",
    "fx_N",
    "map",
];
/// (`source_file`, `window_start_s`, `window_end_s` and `frames` are the provenance
/// `atiim import` writes: known, so not warned about, and not read. `condition` and
/// the `nominal_*` set-point columns, which `atiim import` writes too, are read:
/// they decide the condition groups, src/io/conditions.rs.)
pub const OPTIONAL: [&str; 13] = [
    "fx_sigma_N",
    "dT_meas_C",
    "dT_sigma_C",
    "source_file",
    "window_start_s",
    "window_end_s",
    "frames",
    "condition",
    "nominal_load_N",
    "nominal_speed_mps",
    "nominal_inflation_kPa",
    "nominal_tire_temp_C",
    "nominal_ice_temp_C",
];

/// Reads `campaign.toml` of `dir`, adding its problems.
fn read_meta(dir: &Path, problems: &mut Problems) -> Option<CampaignMeta> {
    let path = dir.join("campaign.toml");
    let text = match read_text(&path) {
        Ok(t) => t,
        Err(e) => {
            problems.0.push(e.into());
            return None;
        }
    };
    let m: MetaToml = match super::parse_toml(&path, &text) {
        Ok(m) => m,
        Err(e) => {
            problems.0.push(e.into());
            return None;
        }
    };
    let line = |span: std::ops::Range<usize>| Some(line_of(&text, span.start));
    let leading_edge = match &m.leading_edge {
        None => LeadingEdge::FirstRow,
        Some(s) => LeadingEdge::parse(s.get_ref()).unwrap_or_else(|| {
            problems.error(
                &path,
                line(s.span()),
                format!(
                    "leading_edge = \"{}\": expected \"first_row\" or \"last_row\"",
                    s.get_ref()
                ),
            );
            LeadingEdge::FirstRow
        }),
    };
    let mut truth = BTreeMap::new();
    for (tire, set) in m.truth.unwrap_or_default() {
        let mut out = BTreeMap::new();
        for (k, v) in set {
            match Param::from_name(&k) {
                Some(p) if v.get_ref().is_finite() => {
                    out.insert(p, *v.get_ref());
                }
                Some(_) => problems.error(
                    &path,
                    line(v.span()),
                    format!("truth.{tire}.{k}: not a finite number"),
                ),
                None => problems.error(
                    &path,
                    line(v.span()),
                    format!("truth.{tire}.{k}: unknown model input"),
                ),
            }
        }
        truth.insert(tire, out);
    }
    let slip_convention = match &m.slip_convention {
        None => SlipConvention::default(),
        Some(s) => SlipConvention::parse(s.get_ref()).unwrap_or_else(|| {
            problems.error(
                &path,
                line(s.span()),
                format!(
                    "slip_convention = \"{}\": expected \"eq30\" (braking < 0 < traction) or \"braking_positive\"",
                    s.get_ref()
                ),
            );
            SlipConvention::default()
        }),
    };
    let load_tolerance = match &m.load_tolerance {
        None => checks::DEFAULT_LOAD_TOLERANCE,
        Some(t) if t.get_ref().is_finite() && *t.get_ref() > 0.0 => *t.get_ref(),
        Some(t) => {
            problems.error(
                &path,
                line(t.span()),
                format!(
                    "load_tolerance = {}: a relative tolerance > 0 (0.1 is 10 %)",
                    t.get_ref()
                ),
            );
            checks::DEFAULT_LOAD_TOLERANCE
        }
    };
    if !m.synthetic && !truth.is_empty() {
        problems.warn(&path, None, "[truth] in a campaign that is not synthetic");
    }
    Some(CampaignMeta {
        name: m.name,
        description: m.description,
        synthetic: m.synthetic,
        leading_edge,
        compounds: super::experiment::tidy(&dir.join(m.compounds.get_ref())),
        compounds_line: line(m.compounds.span()),
        truth,
        slip_convention,
        load_tolerance,
        allow_load_mismatch: m.allow_load_mismatch.unwrap_or(false),
    })
}

/// Loads a campaign folder, collecting every problem (errors and warnings).
/// `check_maps` reads every map (to find malformed ones and load mismatches).
pub fn load(dir: &Path, check_maps: bool) -> (Option<Campaign>, Problems) {
    load_inner(dir, check_maps, Purpose::Inspect)
}

/// Loads a campaign for `purpose`: for a fit every map is checked and a load
/// mismatch beyond the campaign's tolerance is an error unless it allows them.
pub fn load_for(dir: &Path, purpose: Purpose) -> (Option<Campaign>, Problems) {
    load_inner(dir, purpose == Purpose::Fit, purpose)
}

fn load_inner(dir: &Path, check_maps: bool, purpose: Purpose) -> (Option<Campaign>, Problems) {
    let mut problems = Problems::default();
    let meta = read_meta(dir, &mut problems);
    let compounds = meta.as_ref().and_then(|m| {
        if !m.compounds.exists() {
            // named where the user wrote it: the campaign's `compounds` key
            problems.error(
                &dir.join("campaign.toml"),
                m.compounds_line,
                format!(
                    "compounds: {} does not exist (the path is relative to the campaign folder)",
                    m.compounds.display()
                ),
            );
            return None;
        }
        match compounds::read(&m.compounds) {
            Ok(c) => Some(c),
            Err(e) => {
                problems.0.push(e.into());
                None
            }
        }
    });
    let tests_path = dir.join("tests.csv");
    let convention = meta.as_ref().map(|m| m.slip_convention).unwrap_or_default();
    let tests = read_tests(
        &tests_path,
        dir,
        compounds.as_ref(),
        convention,
        &mut problems,
    );
    if let (Some(meta), Some(tests)) = (&meta, &tests) {
        if check_maps {
            let strict = purpose == Purpose::Fit && !meta.allow_load_mismatch;
            check_maps_of(tests, meta, strict, &tests_path, &mut problems);
        }
        if let Some(c) = &compounds {
            check_compound_temperatures(tests, c, &meta.compounds, &tests_path, &mut problems);
        }
        check_force_ratios(tests, meta.synthetic, &tests_path, &mut problems);
        for tire in meta.truth.keys() {
            if compounds
                .as_ref()
                .is_some_and(|c| !c.tires.contains_key(tire))
            {
                problems.error(
                    &dir.join("campaign.toml"),
                    None,
                    format!("[truth.{tire}]: unknown tire"),
                );
            }
        }
    }
    if problems.has_errors() {
        return (None, problems);
    }
    let (Some(meta), Some(compounds), Some(tests)) = (meta, compounds, tests) else {
        unreachable!("no errors means every part loaded");
    };
    match table_of(&tests) {
        Ok(table) => (
            Some(Campaign {
                dir: dir.to_path_buf(),
                meta,
                compounds,
                tests,
                table,
                warnings: problems.warnings().map(ToString::to_string).collect(),
            }),
            problems,
        ),
        Err(e) => {
            problems.error(&tests_path, None, format!("cannot build the table: {e}"));
            (None, problems)
        }
    }
}

/// Tests at tread temperatures the compound table cannot tell apart: a one-row table
/// (constant properties) under tests at other temperatures, or tests outside the
/// table's range (its end values are used). One warning per tire, except that the
/// tires whose one-row tables sit at one temperature share one warning (a campaign of
/// three such compounds said the same 270 characters three times).
/// |F_x|/F_z of each test against the bounds the import holds a rig's records to
/// ([`checks::force_ratio`]: below 0.005 at |s| ≥ 2 %, a
/// force in kN under an N header; above 1.5 anywhere). One such row in a fit would
/// not only misfit: with `[fit] repeatability = "auto"` it widens every σ of the
/// tire by the scatter it seems to show, and hides behind them. An error per row in
/// a measured campaign; in a synthetic one (its forces the model's) a warning
/// naming the first.
fn check_force_ratios(tests: &[TestPoint], synthetic: bool, file: &Path, p: &mut Problems) {
    use checks::{force_ratio, FX_FZ_MAX, FX_FZ_MIN, FX_FZ_MIN_SLIP};
    let found: Vec<(usize, String)> = tests
        .iter()
        .filter_map(|t| {
            force_ratio(t.fx, t.load, t.slip, FX_FZ_MIN, FX_FZ_MIN_SLIP, FX_FZ_MAX)
                .map(|m| (t.line, format!("test {}: fx_N = {}: {m}", t.id, t.fx)))
        })
        .collect();
    implausible_rows(
        p,
        file,
        synthetic,
        found,
        "tests",
        "the campaign is synthetic",
    );
}

/// Rows of `file` a plausibility check found (line, message): an error each in a
/// measured campaign; in a synthetic one, whose forces are the model's, one warning
/// naming the first, "(and N more `what`); a warning only: `why`".
pub fn implausible_rows(
    p: &mut Problems,
    file: &Path,
    synthetic: bool,
    found: Vec<(usize, String)>,
    what: &str,
    why: &str,
) {
    if !synthetic {
        for (line, m) in found {
            p.error(file, Some(line), m);
        }
    } else if let Some((line, m)) = found.first() {
        let more = match found.len() {
            1 => String::new(),
            n => format!(" (and {} more {what})", n - 1),
        };
        p.warn(
            file,
            Some(*line),
            format!("{m}{more}; a warning only: {why}"),
        );
    }
}

fn check_compound_temperatures(
    tests: &[TestPoint],
    compounds: &Compounds,
    compounds_file: &Path,
    tests_path: &Path,
    problems: &mut Problems,
) {
    // (tire, tests off the table, tests of the tire, first line, lowest, highest)
    type Off<'a> = (&'a str, usize, usize, usize, f64, f64);
    let mut one_row: Vec<(f64, Vec<Off>)> = Vec::new();
    for (tire, c) in &compounds.tires {
        let temps: Vec<(f64, usize)> = tests
            .iter()
            .filter(|t| &t.tire == tire)
            .map(|t| (t.tire_temp_c, t.line))
            .collect();
        let (lo, hi) = (
            c.compound.temp_range_k.0 - crate::model::materials::ZERO_CELSIUS_K,
            c.compound.temp_range_k.1 - crate::model::materials::ZERO_CELSIUS_K,
        );
        let off: Vec<&(f64, usize)> = temps
            .iter()
            .filter(|(t, _)| *t < lo - 0.05 || *t > hi + 0.05)
            .collect();
        let Some(first) = off.first() else { continue };
        let (tmin, tmax) = off
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (t, _)| {
                (a.min(*t), b.max(*t))
            });
        if lo == hi {
            let o = (tire.as_str(), off.len(), temps.len(), first.1, tmin, tmax);
            match one_row.iter_mut().find(|(at, _)| *at == lo) {
                Some((_, v)) => v.push(o),
                None => one_row.push((lo, vec![o])),
            }
            continue;
        }
        problems.warn(
            tests_path,
            None,
            format!(
                "tire {tire}: {} of {} tests are at tire_temp_C {tmin}…{tmax} (first at line {}), outside compound {tire}'s table [{lo}, {hi}] °C in {}: its end values are used",
                off.len(),
                temps.len(),
                first.1,
                compounds_file.display()
            ),
        );
    }
    for (at, group) in one_row {
        let message = if let [(tire, n, of, line, tmin, tmax)] = group[..] {
            format!(
                "tire {tire}: {n} of {of} tests are at tire_temp_C {tmin}…{tmax} (first at line {line}), but compound {tire} in {} has one property row (at {at} °C): its properties are constant, so the tread temperature has no effect",
                compounds_file.display()
            )
        } else {
            let names: Vec<&str> = group.iter().map(|g| g.0).collect();
            let counts: Vec<String> = group
                .iter()
                .map(|g| format!("{} of {}", g.1, g.2))
                .collect();
            let lines: Vec<String> = group.iter().map(|g| g.3.to_string()).collect();
            let tmin = group.iter().map(|g| g.4).fold(f64::INFINITY, f64::min);
            let tmax = group.iter().map(|g| g.5).fold(f64::NEG_INFINITY, f64::max);
            let counts = if counts.iter().all(|c| *c == counts[0]) {
                format!("{} tests each", counts[0])
            } else {
                format!("{} tests", counts.join(", "))
            };
            format!(
                "tires {}: {counts} are at tire_temp_C {tmin}…{tmax} (first at lines {}), but compounds {} in {} each have one property row (at {at} °C): their properties are constant, so the tread temperature has no effect",
                names.join(", "),
                lines.join(", "),
                names.join(", "),
                compounds_file.display()
            )
        };
        problems.warn(tests_path, None, message);
    }
}

/// Each map read once, however many tests use it: a malformed map is one message
/// naming it and the tests that use it (not one per test), its warnings are given
/// once, and the load each test's row states is checked against its mean frame.
fn check_maps_of(
    tests: &[TestPoint],
    meta: &CampaignMeta,
    strict: bool,
    tests_path: &Path,
    problems: &mut Problems,
) {
    let mut by_map: Vec<(&Path, Vec<&TestPoint>)> = Vec::new();
    for t in tests {
        match by_map.iter_mut().find(|(m, _)| *m == t.map.as_path()) {
            Some((_, ts)) => ts.push(t),
            None => by_map.push((&t.map, vec![t])),
        }
    }
    for (map, users) in by_map {
        let export = match tekscan::read(map) {
            Err(e) => {
                problems.0.push(e.into());
                let first = users[0];
                let named: Vec<String> = users
                    .iter()
                    .take(8)
                    .map(|t| format!("{} (line {})", t.id, t.line))
                    .collect();
                let message = if users.len() == 1 {
                    format!("test {}: its map is malformed (above)", first.id)
                } else {
                    format!(
                        "{} tests use this malformed map (above): {}{}",
                        users.len(),
                        named.join(", "),
                        if users.len() > 8 { ", …" } else { "" }
                    )
                };
                problems.error(tests_path, Some(first.line), message);
                continue;
            }
            Ok(e) => e,
        };
        for w in &export.warnings {
            problems.warn(map, None, w.clone());
        }
        let m = match export.pressure_map(FrameChoice::Mean, map) {
            Err(err) => {
                problems.0.push(err.into());
                continue;
            }
            Ok(m) => m,
        };
        let load = meta.leading_edge.orient(m).load();
        for t in users {
            check_load(
                t,
                load,
                export.unit.name,
                meta,
                strict,
                tests_path,
                problems,
            );
        }
    }
}

/// A test's load_N against Σp·A of its map (`load`), within `load_tolerance`; with
/// the likely unit slip named when the ratio matches one.
fn check_load(
    t: &TestPoint,
    load: f64,
    unit: &str,
    meta: &CampaignMeta,
    strict: bool,
    tests_path: &Path,
    problems: &mut Problems,
) {
    let off = (load - t.load).abs() / t.load;
    if off <= meta.load_tolerance {
        return;
    }
    let guesses = checks::likely_unit_slips(load / t.load, unit);
    let mut message = format!(
        "test {}: its map carries Σp·A = {load:.0} N, {} % off load_N = {} (load_tolerance {})",
        t.id,
        crate::format::percent(100.0 * off),
        t.load,
        meta.load_tolerance
    );
    if !guesses.is_empty() {
        message.push_str(&format!("; likely a unit slip: {}", guesses.join(" or ")));
    }
    if strict {
        message.push_str(
            "; a fit needs the map to carry the load: fix the unit, or set allow_load_mismatch = true (or a larger load_tolerance) in campaign.toml",
        );
        problems.error(tests_path, Some(t.line), message);
    } else {
        problems.warn(tests_path, Some(t.line), message);
    }
}

/// Reads tests.csv row by row; every bad cell becomes a problem with its line.
/// Returns the good rows (None only when the header itself is unusable), so that
/// their maps can be checked too.
fn read_tests(
    path: &Path,
    dir: &Path,
    compounds: Option<&Compounds>,
    convention: SlipConvention,
    problems: &mut Problems,
) -> Option<Vec<TestPoint>> {
    let text = match read_text(path) {
        Ok(t) => t,
        Err(e) => {
            problems.0.push(e.into());
            return None;
        }
    };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((hline, header)) = lines.next() else {
        problems.error(path, Some(1), "empty file: expected a header line");
        return None;
    };
    let names = match split_line(header) {
        Ok(n) => n,
        Err(e) => {
            problems.error(path, Some(hline), e);
            return None;
        }
    };
    let col = read_tests_header(&names, path, hline, problems)?;
    let file = TestsFile {
        path,
        dir,
        compounds,
        convention,
        col: &col,
        width: names.len(),
    };
    let errors_before = problems.errors().count();
    let mut tests = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for (line, raw) in lines {
        if let Some(t) = file.read_row(line, raw, &mut seen, problems) {
            tests.push(t);
        }
    }
    if tests.is_empty() && problems.errors().count() == errors_before {
        problems.error(path, None, "no test rows");
    }
    Some(tests)
}

/// Checks tests.csv's header (`names`, at line `hline`): each column's index, or None
/// where a required column is missing or one is named twice.
fn read_tests_header<'a>(
    names: &'a [String],
    path: &Path,
    hline: usize,
    problems: &mut Problems,
) -> Option<HashMap<&'a str, usize>> {
    // One message per kind of header problem, however many columns have it.
    let mut col: HashMap<&str, usize> = HashMap::new();
    let (mut twice, mut unknown): (Vec<&str>, Vec<&str>) = (Vec::new(), Vec::new());
    for (k, n) in names.iter().enumerate() {
        if col.insert(n.as_str(), k).is_some() && !twice.contains(&n.as_str()) {
            twice.push(n);
        }
        if !REQUIRED.contains(&n.as_str())
            && !OPTIONAL.contains(&n.as_str())
            && !unknown.contains(&n.as_str())
            && unknown.len() <= 10
        {
            unknown.push(n);
        }
    }
    let listed = |v: &[&str]| {
        let mut s: Vec<String> = v.iter().take(10).map(|n| format!("`{n}`")).collect();
        if v.len() > 10 {
            s.push("…".into());
        }
        s.join(", ")
    };
    if !twice.is_empty() {
        problems.error(
            path,
            Some(hline),
            format!("column(s) appearing more than once: {}", listed(&twice)),
        );
    }
    let unusable = !twice.is_empty();
    if !unknown.is_empty() {
        problems.warn(
            path,
            Some(hline),
            format!(
                "column(s) the workbench does not read, ignored: {}",
                listed(&unknown)
            ),
        );
    }
    let missing: Vec<&str> = REQUIRED
        .iter()
        .copied()
        .filter(|c| !col.contains_key(c))
        .collect();
    if !missing.is_empty() {
        let delimiter = match names {
            [one] if one.contains(';') => "; the header has semicolons and no commas: tests.csv is comma-separated (a spreadsheet's ';' export?), save it with ',' and '.' as the decimal point",
            [one] if one.contains('\t') => "; the header has tabs and no commas: tests.csv is comma-separated, save it with ','",
            _ => "",
        };
        problems.error(
            path,
            Some(hline),
            format!("missing column(s): {}{delimiter}", missing.join(", ")),
        );
        return None;
    }
    // A header that names a column twice cannot say which cell is which: its rows
    // are not read (one message for the header, not one per row).
    if unusable {
        return None;
    }
    Some(col)
}

/// tests.csv as its rows are read: where it is, what it is checked against, and
/// its header's columns.
struct TestsFile<'a> {
    path: &'a Path,
    /// The campaign folder, which maps are resolved against
    dir: &'a Path,
    compounds: Option<&'a Compounds>,
    convention: SlipConvention,
    col: &'a HashMap<&'a str, usize>,
    /// Fields in the header
    width: usize,
}

/// The numeric cells of one row of tests.csv (None: blank, absent or bad).
struct RowNumbers {
    load: Option<f64>,
    inflation: Option<f64>,
    tire_temp: Option<f64>,
    ice_temp: Option<f64>,
    speed: Option<f64>,
    /// The file's slip
    slip_file: Option<f64>,
    /// Eq. 30's s, by the campaign's convention
    slip: Option<f64>,
    fx: Option<f64>,
    fx_sigma: Option<f64>,
    dt_meas: Option<f64>,
    dt_sigma: Option<f64>,
    /// The `nominal_*` cells (inflation in kPa, as in the file)
    nominal: Nominal,
}

impl TestsFile<'_> {
    /// Reads the row at `line` (`seen`: the test ids so far, with their lines); its
    /// test, or None where a cell is bad (each a problem).
    fn read_row(
        &self,
        line: usize,
        raw: &str,
        seen: &mut HashMap<String, usize>,
        problems: &mut Problems,
    ) -> Option<TestPoint> {
        let fields = match split_line(raw) {
            Ok(f) => f,
            Err(e) => {
                problems.error(self.path, Some(line), e);
                return None;
            }
        };
        if fields.len() != self.width {
            problems.error(
                self.path,
                Some(line),
                format!("{} fields, the header has {}", fields.len(), self.width),
            );
            return None;
        }
        let mut row = RowReader {
            path: self.path,
            line,
            fields: &fields,
            col: self.col,
            problems,
            bad: false,
        };
        let n = row.numbers(self.convention);
        row.check_blanks(&n);
        if n.dt_meas.is_some() && n.dt_sigma.is_none() && !row.bad {
            row.error("dT_meas_C is given without dT_sigma_C");
        }
        let id = row.test_id(seen);
        let tire = row.tire(self.compounds);
        let mode = row.mode();
        let map = row.map(self.dir);
        if let (Some(m), Some(s), Some(v), false) = (mode, n.slip, n.slip_file, row.bad) {
            if let Some(msg) = checks::slip_against_mode(m, s, v, self.convention) {
                row.error(format!("test {id}: {msg}"));
            }
        }
        if row.bad {
            return None;
        }
        let (
            Some(load),
            Some(inflation),
            Some(tire_temp_c),
            Some(ice_temp_c),
            Some(speed),
            Some(slip),
            Some(fx),
            Some(mode),
        ) = (
            n.load,
            n.inflation,
            n.tire_temp,
            n.ice_temp,
            n.speed,
            n.slip,
            n.fx,
            mode,
        )
        else {
            return None;
        };
        Some(TestPoint {
            id,
            tire,
            mode,
            load,
            inflation: crate::units::from_kpa(inflation),
            tire_temp_c,
            ice_temp_c,
            speed,
            slip,
            fx,
            fx_sigma: n.fx_sigma.unwrap_or(0.01 * load),
            map,
            dt_meas: n.dt_meas.zip(n.dt_sigma),
            line,
            condition: row
                .cell("condition")
                .map(str::trim)
                .filter(|c| !c.is_empty())
                .map(str::to_string),
            nominal: Nominal {
                inflation: n.nominal.inflation.map(crate::units::from_kpa),
                ..n.nominal
            },
        })
    }
}

/// One data row of tests.csv being checked: where it is, its cells, and whether a
/// cell was bad so far.
struct RowReader<'a, 'p> {
    path: &'a Path,
    line: usize,
    fields: &'a [String],
    col: &'a HashMap<&'a str, usize>,
    problems: &'p mut Problems,
    bad: bool,
}

impl<'a> RowReader<'a, '_> {
    /// The cell of a column (None: the header has no such column).
    fn cell(&self, name: &str) -> Option<&'a str> {
        self.col.get(name).map(|&k| self.fields[k].as_str())
    }

    /// A cell as written, empty where the header has no such column.
    fn raw_of(&self, name: &str) -> String {
        self.cell(name).unwrap_or_default().to_string()
    }

    /// An error at this row's line, which makes the row bad.
    fn error(&mut self, message: impl Into<String>) {
        self.problems.error(self.path, Some(self.line), message);
        self.bad = true;
    }

    /// A number cell that must satisfy `ok` (else the error `what`); None where it is
    /// blank, absent or bad.
    fn number(&mut self, name: &str, ok: fn(f64) -> bool, what: &str) -> Option<f64> {
        let raw = self.cell(name)?;
        if raw.is_empty() {
            return None;
        }
        match raw.parse::<f64>() {
            Ok(v) if v.is_finite() && ok(v) => Some(v),
            Ok(v) if !v.is_finite() => {
                self.error(format!("{name} = `{raw}`: not a finite number"));
                None
            }
            Ok(_) => {
                self.error(format!("{name} = `{raw}`: {what}"));
                None
            }
            Err(_) => {
                self.error(format!("{name} = `{raw}`: not a number"));
                None
            }
        }
    }

    /// The row's numbers, each checked, then the temperatures and the slip checked
    /// against their ranges.
    fn numbers(&mut self, convention: SlipConvention) -> RowNumbers {
        let load = self.number("load_N", checks::load_in_domain, checks::LOAD_DOMAIN);
        let inflation = self.number("inflation_kPa", |v| v > 0.0, "must be > 0");
        let tire_temp = self.number("tire_temp_C", |_| true, "");
        let ice_temp = self.number("ice_temp_C", |_| true, "");
        let speed = self.number(
            "speed_mps",
            |v| v > 0.0 && v <= checks::MAX_SPEED_MPS,
            "must be > 0 and at most 100 m/s (360 km/h): the column is in m/s (km/h ÷ 3.6)",
        );
        // The file's value, then Eq. 30's s by the campaign's convention.
        let slip_file = self.number("slip", |_| true, "");
        let slip = slip_file.map(|v| convention.to_eq30(v));
        let fx = self.number("fx_N", |_| true, "");
        let fx_sigma = self.number("fx_sigma_N", |v| v > 0.0, "must be > 0");
        let dt_meas = self.number("dT_meas_C", |_| true, "");
        let dt_sigma = self.number("dT_sigma_C", |v| v > 0.0, "must be > 0");
        let nominal = Nominal {
            load: self.number(
                "nominal_load_N",
                checks::load_in_domain,
                checks::LOAD_DOMAIN,
            ),
            speed: self.number(
                "nominal_speed_mps",
                |v| v > 0.0 && v <= checks::MAX_SPEED_MPS,
                "must be > 0 and at most 100 m/s (360 km/h): the column is in m/s (km/h ÷ 3.6)",
            ),
            inflation: self.number("nominal_inflation_kPa", |v| v > 0.0, "must be > 0"),
            tire_temp_c: self.number(
                "nominal_tire_temp_C",
                |v| (checks::TIRE_TEMP_LIMITS_C.0..=checks::TIRE_TEMP_LIMITS_C.1).contains(&v),
                "a tread temperature must be in [−60, 100] °C",
            ),
            ice_temp_c: self.number(
                "nominal_ice_temp_C",
                |v| v > checks::ICE_TEMP_DOMAIN_C.0 && v < checks::ICE_TEMP_DOMAIN_C.1,
                "ice must be below its melting point 0 °C (and above −41 °C, Eq. 18)",
            ),
        };
        let tire_temp = self.check_tire_temp(tire_temp);
        let ice_temp = self.check_ice_temp(ice_temp);
        let slip = self.check_slip(slip, convention);
        RowNumbers {
            load,
            inflation,
            tire_temp,
            ice_temp,
            speed,
            slip_file,
            slip,
            fx,
            fx_sigma,
            dt_meas,
            dt_sigma,
            nominal,
        }
    }

    /// `; HINT` where a temperature looks like kelvins, else nothing.
    fn hint(v: f64) -> String {
        checks::kelvin_hint(v).map_or(String::new(), |h| format!("; {h}"))
    }

    /// The tread temperature within its limits (a warning where it is unusual).
    fn check_tire_temp(&mut self, tire_temp: Option<f64>) -> Option<f64> {
        let (tmin, tmax) = checks::TIRE_TEMP_LIMITS_C;
        match tire_temp {
            Some(v) if !(tmin..=tmax).contains(&v) => {
                self.error(format!(
                    "tire_temp_C = `{}`: a tread temperature must be in [{tmin}, {tmax}] °C{}",
                    self.raw_of("tire_temp_C"),
                    Self::hint(v)
                ));
                None
            }
            Some(v) => {
                let (a, b) = checks::TIRE_TEMP_USUAL_C;
                if v < a || v > b {
                    self.problems.warn(
                        self.path,
                        Some(self.line),
                        format!("tire_temp_C = {v}: unusual for a tread on ice (usually in [{a}, {b}] °C)"),
                    );
                }
                Some(v)
            }
            None => None,
        }
    }

    /// The ice temperature below melting and above −41 °C (Eq. 18).
    fn check_ice_temp(&mut self, ice_temp: Option<f64>) -> Option<f64> {
        match ice_temp {
            Some(v)
                if !(v > super::checks::plausibility::ICE_TEMP_DOMAIN_C.0
                    && v < super::checks::plausibility::ICE_TEMP_DOMAIN_C.1) =>
            {
                self.error(format!(
                    "ice_temp_C = `{}`: ice must be below its melting point 0 °C (and above −41 °C, Eq. 18){}",
                    self.raw_of("ice_temp_C"),
                    Self::hint(v)
                ));
                None
            }
            other => other,
        }
    }

    /// Eq. 30's s in (−1, 1].
    fn check_slip(&mut self, slip: Option<f64>, convention: SlipConvention) -> Option<f64> {
        match slip {
            Some(s) if !(s > -1.0 && s <= 1.0) => {
                let percent = if s.abs() > 1.0 && s.abs() <= 100.0 {
                    format!(
                        "; a percentage? slip is a fraction here: {} % is {}",
                        self.raw_of("slip"),
                        s.abs() / 100.0
                    )
                } else {
                    String::new()
                };
                self.error(format!(
                    "slip = `{}`: must be in (−1, 1] (≤ −1 is a locked or reversed wheel){}{percent}",
                    self.raw_of("slip"),
                    if convention == SlipConvention::BrakingPositive {
                        " as Eq. 30's s (the file's braking_positive value negated)"
                    } else {
                        ""
                    }
                ));
                None
            }
            other => other,
        }
    }

    /// A required number left blank is an error.
    fn check_blanks(&mut self, n: &RowNumbers) {
        for (name, v) in [
            ("load_N", n.load),
            ("inflation_kPa", n.inflation),
            ("tire_temp_C", n.tire_temp),
            ("ice_temp_C", n.ice_temp),
            ("speed_mps", n.speed),
            ("slip", n.slip),
            ("fx_N", n.fx),
        ] {
            if v.is_none() && self.cell(name) == Some("") {
                self.error(format!("{name} is blank"));
            }
        }
    }

    /// The test id, not blank and not seen before (`seen`: ids with their lines).
    fn test_id(&mut self, seen: &mut HashMap<String, usize>) -> String {
        let id = self.cell("test_id").unwrap_or_default().to_string();
        if id.is_empty() {
            self.error("test_id is blank");
        } else if let Some(first) = seen.insert(id.clone(), self.line) {
            self.error(format!("duplicate test_id `{id}` (first at line {first})"));
        }
        id
    }

    /// The tire, one of the compounds' where there are compounds.
    fn tire(&mut self, compounds: Option<&Compounds>) -> String {
        let tire = self.cell("tire").unwrap_or_default().to_string();
        if let Some(c) = compounds {
            if !c.tires.contains_key(&tire) {
                let known: Vec<&str> = c.tires.keys().map(String::as_str).collect();
                self.error(format!(
                    "unknown tire `{tire}` (compounds: {})",
                    known.join(", ")
                ));
            }
        }
        tire
    }

    /// The mode (None: unknown, an error).
    fn mode(&mut self) -> Option<Mode> {
        let mode_raw = self.cell("mode").unwrap_or_default();
        let mode = Mode::parse(mode_raw);
        if mode.is_none() {
            self.error(format!(
                "unknown mode `{mode_raw}` (free_rolling, traction, braking)"
            ));
        }
        mode
    }

    /// The map's path, resolved against the campaign folder `dir`; it must exist.
    fn map(&mut self, dir: &Path) -> PathBuf {
        let map_raw = self.cell("map").unwrap_or_default();
        let map = dir.join(map_raw);
        if map_raw.is_empty() {
            self.error("map is blank");
        } else if !map.is_file() {
            self.error(format!(
                "map `{map_raw}` does not exist ({})",
                map.display()
            ));
        }
        map
    }
}

/// The clean tests as a polars table (the file's columns, in its units).
pub fn table_of(tests: &[TestPoint]) -> polars::prelude::PolarsResult<DataFrame> {
    let s = |f: fn(&TestPoint) -> String| tests.iter().map(f).collect::<Vec<String>>();
    let n = |f: fn(&TestPoint) -> f64| tests.iter().map(f).collect::<Vec<f64>>();
    let o = |f: fn(&TestPoint) -> Option<f64>| tests.iter().map(f).collect::<Vec<Option<f64>>>();
    DataFrame::new(
        tests.len(),
        vec![
            Column::new("test_id".into(), s(|t| t.id.clone())),
            Column::new("tire".into(), s(|t| t.tire.clone())),
            Column::new("mode".into(), s(|t| t.mode.name().to_string())),
            Column::new("load_N".into(), n(|t| t.load)),
            Column::new(
                "inflation_kPa".into(),
                n(|t| crate::units::to_kpa(t.inflation)),
            ),
            Column::new("tire_temp_C".into(), n(|t| t.tire_temp_c)),
            Column::new("ice_temp_C".into(), n(|t| t.ice_temp_c)),
            Column::new("speed_mps".into(), n(|t| t.speed)),
            Column::new("slip".into(), n(|t| t.slip)),
            Column::new("fx_N".into(), n(|t| t.fx)),
            Column::new("fx_sigma_N".into(), n(|t| t.fx_sigma)),
            Column::new("dT_meas_C".into(), o(|t| t.dt_meas.map(|d| d.0))),
            Column::new("dT_sigma_C".into(), o(|t| t.dt_meas.map(|d| d.1))),
        ],
    )
}
