//! Records → test rows → a campaign folder (`atiim import`, docs/formats.md "An
//! import recipe").
//!
//! The rule. Each run of a [`Recipe`] becomes one row of `tests.csv`: its record is
//! read into SI channels, the steady window found (or taken as given), and over the
//! window `load_N` is the mean of F_z, `speed_mps` the mean of V, `slip` the mean
//! of the per-sample slip (Eq. 30 from ω, R_e and V, or a slip channel), `fx_N`
//! the mean of F_x with `fx_sigma_N` its σ (autocorrelation time, resolution floor:
//! [`super::stats`]), and `dT_meas_C`/`dT_sigma_C` the mean and σ of
//! mean(thermocouples) − base where the run has thermocouples. The provenance
//! columns `source_file` (the record, relative to the campaign folder),
//! `window_start_s`, `window_end_s` and `frames` (the map's frame numbers) follow.
//! The map is copied into `maps/TEST_ID.csv`: byte for byte when the run takes the
//! export as it is, else the chosen frame or the mean of the frames inside the
//! window, written as a one-frame Tekscan export.
//!
//! Crash safety: the campaign is written into a hidden folder beside the target
//! (`.NAME.import-new`), checked there as a fit loads it, and only then swapped in
//! whole (an atomic exchange on Linux, two renames elsewhere); the old campaign is
//! removed after the swap. A failure at any step — a bad record, a campaign error,
//! a crash — leaves the previous campaign as it was, and the next run removes the
//! hidden folder a crash left. An existing target must be a campaign (it holds
//! `campaign.toml`) or empty, and must not hold any of the recipe's inputs.

use super::recipe::{
    Base, Format, MapFrames, Recipe, RollingRadius, Run, SlipSource, WindowChoice,
};
use super::stats::{self, WindowMean};
use super::window::Window;
use super::{series, tydex, ChannelMap, Quantity, Record, TIME};
use crate::io::atomic::write_atomic;
use crate::io::campaign::{self as loader, Purpose};
use crate::io::checks::plausibility::SlipConvention;
use crate::io::csv::quote;
use crate::io::tekscan::{self, FrameChoice, TekscanExport};
use crate::io::IoError;
use crate::model::contact::PressureMap;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Our names of the channels a run reads.
pub const FX: &str = "F_x";
pub const FZ: &str = "F_z";
pub const V: &str = "V";
pub const OMEGA: &str = "omega";
pub const SLIP: &str = "slip";
pub const R_E: &str = "R_e";
pub const T_BASE: &str = "T_base";

/// The header of the `tests.csv` an import writes.
pub const TESTS_HEADER: &str = "test_id,tire,mode,load_N,inflation_kPa,tire_temp_C,ice_temp_C,speed_mps,slip,fx_N,fx_sigma_N,map,dT_meas_C,dT_sigma_C,source_file,window_start_s,window_end_s,frames";

/// One imported test: a row of `tests.csv` (SI; temperatures °C) and how it was
/// made.
#[derive(Debug, Clone, PartialEq)]
pub struct TestRow {
    pub test_id: String,
    pub tire: String,
    pub mode: crate::io::campaign::Mode,
    /// N
    pub load: f64,
    /// Pa
    pub inflation: f64,
    pub tire_temp_c: f64,
    pub ice_temp_c: f64,
    /// m/s
    pub speed: f64,
    /// as written: in the recipe's slip convention
    pub slip: f64,
    /// F_x's window mean and σ, N
    pub fx: WindowMean,
    /// ΔT's window mean and σ, K
    pub dt: Option<WindowMean>,
    pub window: Window,
    /// the record, resolved
    pub source: PathBuf,
    /// the map's frame numbers, as written in `frames`
    pub frames: String,
}

/// A run read: its row, its map's bytes and notes for the user.
struct Imported1 {
    row: TestRow,
    map: Vec<u8>,
    notes: Vec<String>,
}

/// What an import wrote.
#[derive(Debug, Clone)]
pub struct Imported {
    pub out: PathBuf,
    pub rows: Vec<TestRow>,
    /// the campaign checks' warnings, as printed
    pub warnings: Vec<String>,
    /// notes on the records (channels skipped, windows too short for τ)
    pub notes: Vec<String>,
}

/// Why an import wrote nothing: every error (as printed), and the warnings seen
/// before.
#[derive(Debug, Clone, Default)]
pub struct Failed {
    pub errors: Vec<String>,
    pub warnings: Vec<String>,
}

impl From<IoError> for Failed {
    fn from(e: IoError) -> Self {
        Failed {
            errors: vec![e.to_string()],
            warnings: Vec::new(),
        }
    }
}

/// The channel map of a run: the file's names to ours.
pub fn channel_map(run: &Run) -> ChannelMap {
    let mut m = ChannelMap::new();
    let mut add = |file: &str, ours: &str, q: Quantity| {
        m.insert(file.to_string(), (ours.to_string(), q));
    };
    let c = &run.channels;
    if let Some(t) = &c.time {
        add(t, TIME, Quantity::Time);
    }
    add(&c.fx, FX, Quantity::Force);
    add(&c.fz, FZ, Quantity::Force);
    add(&c.v, V, Quantity::Speed);
    match &run.slip {
        SlipSource::Omega { channel, r_e } => {
            add(channel, OMEGA, Quantity::AngularSpeed);
            if let RollingRadius::Channel(r) = r_e {
                add(r, R_E, Quantity::Length);
            }
        }
        SlipSource::Channel(s) => add(s, SLIP, Quantity::Ratio),
    }
    if let Some(th) = &run.thermocouples {
        for (k, name) in th.channels.iter().enumerate() {
            add(name, &thermocouple(k), Quantity::Temperature);
        }
        if let Base::Channel(b) = &th.base {
            add(b, T_BASE, Quantity::Temperature);
        }
    }
    m
}

/// Our name of a run's k-th thermocouple (from 0).
pub fn thermocouple(k: usize) -> String {
    format!("T_{}", k + 1)
}

/// Reads a run's record: the record and the reader's messages (its warnings,
/// `warning: …` lines, then its notes).
pub fn read_record(run: &Run) -> Result<(Record, Vec<String>), IoError> {
    let map = channel_map(run);
    match run.format {
        Format::Tydex => tydex::read_with_units(&run.record, &map, run.units.as_ref())
            .map(|t| (t.messages(), t.record))
            .map(|(m, r)| (r, m)),
        Format::Csv => {
            let units = match &run.units {
                Some(u) => series::Units::Given(u),
                None => series::Units::Row,
            };
            series::read(&run.record, &map, units)
                .map(|s| (s.messages(), s.record))
                .map(|(m, r)| (r, m))
        }
    }
}

/// The slip of each sample: Eq. 30's from ω, R_e and V, or the slip channel.
fn slip_of(record: &Record, run: &Run) -> Result<Vec<f64>, IoError> {
    let v = &record.channel(V)?.values;
    match &run.slip {
        SlipSource::Channel(_) => Ok(record.channel(SLIP)?.values.clone()),
        SlipSource::Omega { r_e, .. } => {
            let omega = &record.channel(OMEGA)?.values;
            Ok(match r_e {
                RollingRadius::Metres(r) => stats::slip_series(omega, v, *r),
                RollingRadius::Channel(_) => {
                    let r = &record.channel(R_E)?.values;
                    omega
                        .iter()
                        .zip(v)
                        .zip(r)
                        .map(|((&w, &v), &r)| stats::slip_from(w, v, r))
                        .collect()
                }
            })
        }
    }
}

/// mean(thermocouples) − base, per sample.
fn dt_series(record: &Record, run: &Run) -> Result<Option<Vec<f64>>, IoError> {
    let Some(th) = &run.thermocouples else {
        return Ok(None);
    };
    let channels: Vec<&Vec<f64>> = (0..th.channels.len())
        .map(|k| record.channel(&thermocouple(k)).map(|c| &c.values))
        .collect::<Result<_, _>>()?;
    let base: Vec<f64> = match &th.base {
        Base::Celsius(b) => vec![*b; record.len()],
        Base::Channel(_) => record.channel(T_BASE)?.values.clone(),
    };
    let n = channels.len() as f64;
    Ok(Some(
        (0..record.len())
            .map(|i| channels.iter().map(|c| c[i]).sum::<f64>() / n - base[i])
            .collect(),
    ))
}

/// A window mean of a series that is not a channel (slip, ΔT), errors at the
/// window's first line.
fn series_mean(
    record: &Record,
    name: &str,
    x: &[f64],
    w: &Window,
    resolution: f64,
) -> Result<WindowMean, IoError> {
    stats::window_mean(&x[w.start_index..=w.end_index], resolution).map_err(|m| {
        IoError::at_line(
            &record.file,
            record.line_of_row(w.start_index),
            format!("{name}: {m}"),
        )
    })
}

/// An error of run `run` at its recipe line, under `key`.
fn run_error(recipe: &Recipe, run: &Run, key: &str, e: impl std::fmt::Display) -> IoError {
    IoError::at_line(
        &recipe.file,
        run.line,
        format!("run {} (`{}`), {key}: {e}", run.index, run.test_id),
    )
}

/// Reads one run into its row and its map.
fn import_run(recipe: &Recipe, run: &Run) -> Result<Imported1, IoError> {
    let err = |key: &'static str| move |e: IoError| run_error(recipe, run, key, e);
    let (record, mut notes) = read_record(run).map_err(err("record"))?;
    let slip = slip_of(&record, run).map_err(err("channels"))?;
    let w = match run.window {
        WindowChoice::Detect(rule) => record.steady_window(FZ, V, &slip, &rule),
        WindowChoice::Given { t_start, t_end } => record.given_window(t_start, t_end),
    }
    .map_err(err("window"))?;
    let load = record
        .window_mean(FZ, &w, 0.0)
        .map_err(err("channels.fz"))?;
    let speed = record.window_mean(V, &w, 0.0).map_err(err("channels.v"))?;
    let fx = record
        .window_mean(FX, &w, run.fx_resolution)
        .map_err(err("channels.fx"))?;
    let s = series_mean(&record, "slip", &slip, &w, 0.0).map_err(err("slip"))?;
    if fx.sigma <= 0.0 {
        return Err(run_error(
            recipe,
            run,
            "fx_resolution_N",
            format!(
                "F_x is constant over the window t = {} … {} s, so its σ is 0: give the sensor's resolution fx_resolution_N",
                w.t_start, w.t_end
            ),
        ));
    }
    let dt = match dt_series(&record, run).map_err(err("channels.thermocouples"))? {
        None => None,
        Some(x) => {
            let res = run.thermocouples.as_ref().map_or(0.0, |t| t.resolution);
            let m =
                series_mean(&record, "ΔT", &x, &w, res).map_err(err("channels.thermocouples"))?;
            if m.sigma <= 0.0 {
                return Err(run_error(
                    recipe,
                    run,
                    "thermocouple_resolution_C",
                    "the thermocouples' ΔT is constant over the window, so its σ is 0: give thermocouple_resolution_C",
                ));
            }
            Some(m)
        }
    };
    for (name, m) in [("F_x", Some(&fx)), ("ΔT", dt.as_ref())] {
        if let Some(m) = m.filter(|m| !m.tau.converged) {
            notes.push(format!(
                "{}:{}: run `{}`: the window ({} samples) is short for {name}'s autocorrelation (τ ≈ {:.1} samples, not converged): its σ is rough",
                recipe.file.display(),
                run.line,
                run.test_id,
                m.n,
                m.tau.tau
            ));
        }
    }
    let (map, frames) = campaign_map(run, &w).map_err(err("map"))?;
    let slip_written = match run.slip {
        SlipSource::Omega { .. } => stats::slip_in(recipe.slip_convention, s.mean),
        SlipSource::Channel(_) => s.mean,
    };
    Ok(Imported1 {
        row: TestRow {
            test_id: run.test_id.clone(),
            tire: run.tire.clone(),
            mode: run.mode,
            load: load.mean,
            inflation: run.inflation,
            tire_temp_c: run.tire_temp_c,
            ice_temp_c: run.ice_temp_c,
            speed: speed.mean,
            slip: slip_written,
            fx,
            dt,
            window: w,
            source: run.record.clone(),
            frames,
        },
        map,
        notes,
    })
}

/// Frame numbers as ranges: `3`, `1-40`, `1-3 7`.
pub fn frame_ranges(numbers: &[i64]) -> String {
    let mut v = numbers.to_vec();
    v.sort_unstable();
    v.dedup();
    let mut out: Vec<String> = Vec::new();
    let mut k = 0;
    while k < v.len() {
        let mut j = k;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        out.push(if j == k {
            v[k].to_string()
        } else {
            format!("{}-{}", v[k], v[j])
        });
        k = j + 1;
    }
    out.join(" ")
}

/// A header value of an export (keys compared without case).
fn header<'e>(e: &'e TekscanExport, key: &str) -> Option<&'e str> {
    e.header
        .iter()
        .rev()
        .find(|(k, _)| k.eq_ignore_ascii_case(key))
        .map(|(_, v)| v.as_str())
}

/// The mean of some frames of an export, SI, in the file's row order (a blank
/// counts as zero, as [`TekscanExport::pressure_map`] does).
fn mean_of_frames(e: &TekscanExport, numbers: &[i64]) -> PressureMap {
    let mut pressure = vec![0.0; e.rows * e.cols];
    let chosen: Vec<_> = e
        .frames
        .iter()
        .filter(|f| numbers.contains(&f.number))
        .collect();
    for f in &chosen {
        for (acc, v) in pressure.iter_mut().zip(&f.values) {
            *acc += v.unwrap_or(0.0);
        }
    }
    let scale = e.unit.pascal / chosen.len().max(1) as f64;
    pressure.iter_mut().for_each(|p| *p *= scale);
    PressureMap {
        rows: e.rows,
        cols: e.cols,
        dx: e.row_spacing,
        dy: e.col_spacing,
        pressure,
    }
}

/// The campaign's map of a run and its frame numbers.
fn campaign_map(run: &Run, w: &Window) -> Result<(Vec<u8>, String), IoError> {
    let e = tekscan::read(&run.map)?;
    let numbers: Vec<i64> = e.frames.iter().map(|f| f.number).collect();
    let chosen: Vec<i64> = match run.frames {
        MapFrames::All => {
            // as a campaign reads it: refused here if it would be refused there
            e.pressure_map(FrameChoice::Mean, &run.map)?;
            return Ok((crate::io::read_bytes(&run.map)?, frame_ranges(&numbers)));
        }
        MapFrames::Number(k) => {
            e.pressure_map(FrameChoice::Number(k), &run.map)?;
            vec![k]
        }
        MapFrames::Window { t0 } => {
            let dt: f64 = header(&e, "SECONDS_PER_FRAME")
                .and_then(|s| s.split_whitespace().next())
                .and_then(|s| s.parse().ok())
                .filter(|v: &f64| v.is_finite() && *v > 0.0)
                .ok_or_else(|| {
                    IoError::in_file(
                        &run.map,
                        "frames = \"window\" needs the export's SECONDS_PER_FRAME (a time > 0)",
                    )
                })?;
            let first = numbers.iter().copied().min().unwrap_or(0);
            let at = |k: i64| t0 + (k - first) as f64 * dt;
            let inside: Vec<i64> = numbers
                .iter()
                .copied()
                .filter(|&k| at(k) >= w.t_start && at(k) <= w.t_end)
                .collect();
            if inside.is_empty() {
                return Err(IoError::in_file(
                    &run.map,
                    format!(
                        "no frame lies in the window t = {} … {} s (frames {} at t = {} … {} s, map_t0_s = {t0})",
                        w.t_start,
                        w.t_end,
                        frame_ranges(&numbers),
                        at(first),
                        at(numbers.iter().copied().max().unwrap_or(first))
                    ),
                ));
            }
            // one number twice would make the choice ambiguous, as a campaign says
            e.pressure_map(FrameChoice::Mean, &run.map)?;
            inside
        }
    };
    let map = mean_of_frames(&e, &chosen);
    let noise = header(&e, "NOISE_THRESHOLD")
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(0.0);
    let text = tekscan::to_export_text(
        std::slice::from_ref(&map),
        e.unit,
        &format!("{}.csv", run.test_id),
        header(&e, "SENSOR_TYPE").unwrap_or("unknown"),
        noise,
    );
    Ok((text.into_bytes(), frame_ranges(&chosen)))
}

/// A path relative to the campaign folder, with `/`.
fn rel(p: &Path, out: &Path) -> String {
    crate::io::relative_path(p, out)
        .to_string_lossy()
        .replace('\\', "/")
}

/// `tests.csv` of the rows (numbers in Rust's shortest round-trip form).
pub fn tests_csv(rows: &[TestRow], out: &Path) -> String {
    let mut s = String::from(TESTS_HEADER);
    s.push('\n');
    for r in rows {
        let (dt, dts) = r.dt.map_or((String::new(), String::new()), |d| {
            (d.mean.to_string(), d.sigma.to_string())
        });
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{dt},{dts},{},{},{},{}",
            quote(&r.test_id),
            quote(&r.tire),
            r.mode.name(),
            r.load,
            crate::units::to_kpa(r.inflation),
            r.tire_temp_c,
            r.ice_temp_c,
            r.speed,
            r.slip,
            r.fx.mean,
            r.fx.sigma,
            quote(&format!("maps/{}.csv", r.test_id)),
            quote(&rel(&r.source, out)),
            r.window.t_start,
            r.window.t_end,
            quote(&r.frames),
        );
    }
    s
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// `campaign.toml` of an imported campaign at `out`.
pub fn campaign_toml(recipe: &Recipe, out: &Path) -> Result<String, IoError> {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Campaign written by `atiim import` from {} ({} runs): each row of tests.csv is the",
        rel(&recipe.file, out),
        recipe.runs.len()
    );
    let _ = writeln!(
        s,
        "# steady-window mean of one raw record (source_file, window_start_s … window_end_s)."
    );
    if recipe.synthetic {
        let _ = writeln!(s, "# SYNTHETIC: the records were generated, not measured.");
    }
    let _ = writeln!(s, "name = {}", toml_str(&recipe.name));
    let _ = writeln!(s, "description = {}", toml_str(&recipe.description));
    let _ = writeln!(s, "synthetic = {}", recipe.synthetic);
    let _ = writeln!(s, "leading_edge = \"{}\"", recipe.leading_edge.name());
    let _ = writeln!(s, "compounds = {}", toml_str(&rel(&recipe.compounds, out)));
    let convention = match recipe.slip_convention {
        SlipConvention::Eq30 => "eq30",
        SlipConvention::BrakingPositive => "braking_positive",
    };
    let _ = writeln!(s, "slip_convention = \"{convention}\"");
    if let Some(t) = recipe.load_tolerance {
        let _ = writeln!(s, "load_tolerance = {t:?}");
    }
    if let Some(a) = recipe.allow_load_mismatch {
        let _ = writeln!(s, "allow_load_mismatch = {a}");
    }
    let mut tail = toml::Table::new();
    if let Some(syn) = &recipe.synthesis {
        tail.insert("synthesis".into(), toml::Value::Table(syn.clone()));
    }
    if !recipe.truth.is_empty() {
        let truth: toml::Table = recipe
            .truth
            .iter()
            .map(|(tire, set)| {
                let t: toml::Table = set
                    .iter()
                    .map(|(k, v)| (k.clone(), toml::Value::Float(*v)))
                    .collect();
                (tire.clone(), toml::Value::Table(t))
            })
            .collect();
        tail.insert("truth".into(), toml::Value::Table(truth));
    }
    if !tail.is_empty() {
        let text = toml::to_string(&tail).map_err(|e| {
            IoError::in_file(
                &recipe.file,
                format!("cannot write [synthesis]/[truth]: {e}"),
            )
        })?;
        s.push('\n');
        s.push_str(&text);
    }
    Ok(s)
}

/// Imports a recipe into the campaign folder `out` (module rule: written beside it,
/// checked, swapped in whole). `progress(k, n)` after each run read.
pub fn import(
    recipe: &Recipe,
    out: &Path,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Imported, Failed> {
    check_inputs_outside(recipe, out)?;
    let stage = Staging::begin(out)?;
    let n = recipe.runs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<Imported1, IoError>> = recipe
        .runs
        .par_iter()
        .map(|run| {
            let r = import_run(recipe, run);
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                n,
            );
            r
        })
        .collect();
    let (mut rows, mut notes, mut errors) = (Vec::new(), Vec::new(), Vec::new());
    for r in results {
        match r {
            Ok(one) => {
                write_atomic(
                    &stage.dir.join(format!("maps/{}.csv", one.row.test_id)),
                    &one.map,
                )?;
                rows.push(one.row);
                notes.extend(one.notes);
            }
            Err(e) => errors.push(e.to_string()),
        }
    }
    if !errors.is_empty() {
        return Err(Failed {
            errors,
            warnings: notes,
        });
    }
    write_atomic(
        &stage.dir.join("tests.csv"),
        tests_csv(&rows, out).as_bytes(),
    )?;
    write_atomic(
        &stage.dir.join("campaign.toml"),
        campaign_toml(recipe, out)?.as_bytes(),
    )?;
    // As a fit loads it (and `atiim validate` checks it), before it replaces anything.
    let (_, problems) = loader::load_for(&stage.dir, Purpose::Fit);
    let shown = |p: &loader::Problem| {
        let mut p = p.clone();
        if let Ok(tail) = p.file.strip_prefix(&stage.dir) {
            p.file = out.join(tail);
        }
        p.to_string()
    };
    // tydex/series: the readers' warnings (Latin-1, dropouts) join the campaign's
    let (mut warnings, notes): (Vec<String>, Vec<String>) =
        notes.into_iter().partition(|n| series::is_warning(n));
    warnings.extend(problems.warnings().map(shown));
    if problems.has_errors() {
        return Err(Failed {
            errors: problems.errors().map(shown).collect(),
            warnings,
        });
    }
    stage.commit(out)?;
    Ok(Imported {
        out: out.to_path_buf(),
        rows,
        warnings,
        notes,
    })
}

/// Refuses an `out` that holds one of the recipe's inputs (replacing it would
/// delete them).
fn check_inputs_outside(recipe: &Recipe, out: &Path) -> Result<(), IoError> {
    let inputs = std::iter::once(&recipe.file)
        .chain(std::iter::once(&recipe.compounds))
        .chain(recipe.runs.iter().flat_map(|r| [&r.record, &r.map]));
    for p in inputs {
        if crate::io::is_inside(p, out) {
            return Err(IoError::in_file(
                out,
                format!(
                    "holds the import's input {}: the campaign replaces the folder whole, so write it elsewhere (--out)",
                    p.display()
                ),
            ));
        }
    }
    Ok(())
}

/// The campaign being written beside its target.
struct Staging {
    dir: PathBuf,
    committed: bool,
}

impl Staging {
    /// Checks that `out` may be replaced and opens the hidden folder beside it
    /// (removing a leftover of an interrupted import).
    fn begin(out: &Path) -> Result<Staging, IoError> {
        let name = out
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| IoError::in_file(out, "the output must name a folder"))?;
        if out.exists() {
            if !out.is_dir() {
                return Err(IoError::in_file(out, "exists and is not a folder"));
            }
            let empty = std::fs::read_dir(out)
                .map(|mut d| d.next().is_none())
                .unwrap_or(false);
            if !empty && !out.join("campaign.toml").is_file() {
                return Err(IoError::in_file(
                    out,
                    "exists and is not a campaign (no campaign.toml) nor empty: import replaces only a campaign folder",
                ));
            }
        }
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let dir = parent.join(format!(".{name}.import-new"));
        let os = |action: &'static str, file: &Path| {
            let file = file.to_path_buf();
            move |source| IoError::Os {
                file,
                action,
                source,
            }
        };
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(os(
                "cannot remove the leftover of an interrupted import",
                &dir,
            ))?;
        }
        std::fs::create_dir_all(dir.join("maps")).map_err(os("cannot create", &dir))?;
        Ok(Staging {
            dir,
            committed: false,
        })
    }

    /// Swaps the new campaign in whole and removes the old one.
    fn commit(mut self, out: &Path) -> Result<(), IoError> {
        if !out.exists() {
            std::fs::rename(&self.dir, out).map_err(|source| IoError::Os {
                file: out.to_path_buf(),
                action: "cannot create",
                source,
            })?;
            self.committed = true;
            return Ok(());
        }
        crate::io::atomic::exchange_dirs(&self.dir, out, ".import-old")?;
        self.committed = true;
        // the hidden folder now holds the old campaign
        let _ = std::fs::remove_dir_all(&self.dir);
        Ok(())
    }
}

impl Drop for Staging {
    /// A failed import leaves nothing behind.
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_numbers_as_ranges() {
        assert_eq!(frame_ranges(&[3]), "3");
        assert_eq!(frame_ranges(&[4, 2, 3, 7, 1]), "1-4 7");
        assert_eq!(frame_ranges(&[]), "");
    }
}
