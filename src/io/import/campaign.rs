//! Records → test rows → a campaign folder (`atiim import`, docs/formats.md "An
//! import recipe").
//!
//! The rule. Each run of a [`Recipe`] becomes one row of `tests.csv`: its record is
//! read into SI channels, the steady window found (or taken as given), and over the
//! window `load_N` is the mean of F_z, `speed_mps` the mean of V, `slip` the mean
//! of the per-sample slip (Eq. 30 from ω, R_e and V, or a slip channel), `fx_N`
//! the mean of F_x with `fx_sigma_N` its σ (autocorrelation time, resolution floor:
//! [`super::stats`]; combined in quadrature with the recipe's stated repeatability,
//! σ² = σ_mean² + (rel·max(|F_x|, 0.01·F_z))² + abs²), and `dT_meas_C`/`dT_sigma_C` the mean and σ of
//! mean(thermocouples) − base where the run has thermocouples. The provenance
//! columns `source_file` (the record, relative to the campaign folder),
//! `window_start_s`, `window_end_s` and `frames` (the map's frame numbers) follow.
//! The map is copied into `maps/TEST_ID.csv`: byte for byte when the run takes the
//! export as it is, else the chosen frame or the mean of the frames inside the
//! window, written as a one-frame Tekscan export.
//!
//! The optional columns `condition` and `nominal_*` follow where a run gives them.
//! Every run is read and checked ([`super::plausible`]) before anything is
//! written; every problem is reported in the user's terms (the recipe's line, the
//! record, the file's channel names; never the hidden folder).
//!
//! Crash safety: the campaign is written into a hidden folder beside the target
//! (`.NAME.import-new`), checked there as a fit loads it, and only then swapped in
//! whole (an atomic exchange on Linux, two renames elsewhere); the old campaign is
//! removed after the swap. A failure at any step — a bad record, a campaign error,
//! a crash — leaves the previous campaign as it was, and the next run removes the
//! hidden folder a crash left. An existing target must be a campaign (it holds
//! `campaign.toml`) or empty, and must not hold any of the recipe's inputs.
//!
//! Ownership: every campaign an import writes holds [`MARKER`], naming the recipe
//! it was imported from. An import replaces an existing campaign only when that
//! marker names this recipe (or the campaign holds `atiim report`'s record of an
//! import, `inputs-import.json`, from before the marker); a campaign `atiim synth`
//! wrote, a measured one, or another recipe's is refused unless `force` — the
//! import replaces the folder whole, so its maps and notes would be lost.

use super::plausible;
use super::recipe::{
    Base, Format, MapFrames, Nominal, Recipe, RollingRadius, Run, SlipSource, WindowChoice,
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

/// The file naming the recipe in every campaign an import writes (module docs).
pub const MARKER: &str = "import-manifest.txt";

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
    /// F_x's window mean and its within-run σ, N
    pub fx: WindowMean,
    /// `fx_sigma_N`: the within-run σ combined with the stated repeatability in
    /// quadrature, √(σ² + σ_rep²); the within-run σ alone without one, N
    pub fx_sigma: f64,
    /// the stated repeatability of this run, σ_rep = √((rel·max(|F_x|, 0.01·F_z))² + abs²), N
    pub repeatability: Option<f64>,
    /// the run's nominal set-points and condition label
    pub nominal: Nominal,
    pub condition: Option<String>,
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
    /// plausibility warnings, as printed
    warnings: Vec<String>,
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
    /// how fx_sigma_N was made, with its numbers (printed and kept in campaign.toml)
    pub summary: Vec<String>,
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

/// A plausibility error of run `run`: at the recipe line of `key`, naming the
/// record's file and `line` and the file's channel.
fn implausible(
    recipe: &Recipe,
    run: &Run,
    key: &str,
    record: &Record,
    line: usize,
    channel: &str,
    message: impl std::fmt::Display,
) -> IoError {
    IoError::at_line(
        &recipe.file,
        run.line_of(key),
        format!(
            "run {} (`{}`), {key}: {}:{line}: channel `{channel}`: {message}",
            run.index,
            run.test_id,
            record.file.display()
        ),
    )
}

/// How a run's slip is named in messages: the slip channel's name, or what it is
/// computed from.
fn slip_label(run: &Run) -> String {
    match &run.slip {
        SlipSource::Channel(c) => c.clone(),
        SlipSource::Omega { channel, .. } => format!("slip (Eq. 30 from {channel})"),
    }
}

/// A series tested for settling: its recipe key, the file's name, its unit, an
/// absolute bound (else relative) and its values over the window.
type Tested<'a> = (&'a str, String, &'a str, Option<f64>, Vec<f64>);

/// The import's plausibility checks of one run ([`plausible`]) over its window:
/// every problem found.
fn plausibility_errors(
    recipe: &Recipe,
    run: &Run,
    record: &Record,
    w: &Window,
    means: (&WindowMean, &WindowMean, f64),
    slip: &[f64],
    warnings: &mut Vec<String>,
) -> Vec<IoError> {
    let b = &recipe.plausibility;
    let (fx, fz, s_eq30) = means;
    let mut out = Vec::new();
    let first_row = record.line_of_row(w.start_index);
    let fx_ch = record.channel(FX).ok();
    let fx_name = record.label(FX);
    let fx_declared = fx_ch.map_or(first_row, |c| c.declared_line);
    if let Some(m) = plausible::force_ratio(fx.mean, fz.mean, s_eq30, b) {
        out.push(implausible(
            recipe,
            run,
            "channels.fx",
            record,
            fx_declared,
            &fx_name,
            format!("{m} (F_z is channel `{}`)", record.label(FZ)),
        ));
    }
    if let Some(m) = plausible::fx_sign(run.mode, fx.mean) {
        out.push(implausible(
            recipe, run, "mode", record, first_row, &fx_name, m,
        ));
    }
    if let Some(m) = crate::io::checks::plausibility::free_rolling_force(
        run.mode,
        fx.mean,
        fz.mean,
        b.free_rolling_fx_fz_max,
    ) {
        let e = implausible(recipe, run, "mode", record, first_row, &fx_name, m);
        if recipe.synthetic {
            // A synthetic set's forces are the model's, whose direct observation
            // gives a free-rolling test μ_total·F_z (docs/model.md §7): a warning,
            // one for the import (`import` counts the others).
            warnings.push(e.to_string());
        } else {
            out.push(e);
        }
    }
    // thermocouples, one by one against the base
    if let Some(th) = &run.thermocouples {
        let base = match &th.base {
            Base::Celsius(c) => Some(*c),
            Base::Channel(_) => record.window_mean(T_BASE, w, 0.0).ok().map(|m| m.mean),
        };
        for k in 0..th.channels.len() {
            let name = thermocouple(k);
            let (Some(base), Ok(c), Ok(m)) = (
                base,
                record.channel(&name),
                record.window_mean(&name, w, 0.0),
            ) else {
                continue;
            };
            if let Some(msg) = plausible::thermocouple_rise(m.mean, base, b) {
                out.push(implausible(
                    recipe,
                    run,
                    "channels.thermocouples",
                    record,
                    c.declared_line,
                    &c.file_name,
                    msg,
                ));
            }
        }
    }
    // settling: F_x always; F_z, V and slip where the window is given by its times
    let Ok(t) = record.time() else {
        return out;
    };
    let t = &t.values[w.start_index..=w.end_index];
    let given = matches!(run.window, WindowChoice::Given { .. });
    let key_of_window = if given {
        "t_start_s"
    } else {
        "window.settling_s"
    };
    let mut series: Vec<Tested> = Vec::new();
    if let Ok(c) = record.channel(FX) {
        series.push((
            "channels.fx",
            c.file_name.clone(),
            " N",
            None,
            c.values[w.start_index..=w.end_index].to_vec(),
        ));
    }
    if given {
        for (key, ours, unit) in [("channels.fz", FZ, " N"), ("channels.v", V, " m/s")] {
            if let Ok(c) = record.channel(ours) {
                series.push((
                    key,
                    c.file_name.clone(),
                    unit,
                    None,
                    c.values[w.start_index..=w.end_index].to_vec(),
                ));
            }
        }
        let key = match run.slip {
            SlipSource::Channel(_) => "channels.slip",
            SlipSource::Omega { .. } => "channels.omega",
        };
        series.push((
            key,
            slip_label(run),
            "",
            Some(b.slip_trend_abs),
            slip[w.start_index..=w.end_index].to_vec(),
        ));
    }
    for (key, name, unit, abs, x) in series {
        let Ok(tr) = super::window::trend(t, &x) else {
            continue;
        };
        if !plausible::settling(&tr, abs, b) {
            continue;
        }
        let share = if abs.is_none() && tr.mean != 0.0 {
            format!(
                " ({:.2} % of its mean {:.6}{unit}, beyond {} %)",
                100.0 * tr.drift.abs() / tr.mean.abs(),
                tr.mean,
                100.0 * b.trend_rel
            )
        } else {
            format!(" (beyond {})", abs.unwrap_or(0.0))
        };
        let how = if given {
            "the window is given by its times (t_start_s, t_end_s), which are not searched for steadiness: start it later"
        } else {
            "start the window later (a longer window.settling_s) or let the run settle"
        };
        out.push(implausible(
            recipe,
            run,
            if key == "channels.fx" { key } else { key_of_window },
            record,
            first_row,
            &name,
            format!(
                "still settling over the window t = {} … {} s: its least-squares trend changes it by {:+.6}{unit}{share}, {:.1} σ of the trend (bound {} σ), so the window mean is no steady value; {how}",
                w.t_start, w.t_end, tr.drift, tr.z(), b.trend_sigmas
            ),
        ));
    }
    out
}

/// Reads one run into its row and its map: Err holds every problem found.
fn import_run(recipe: &Recipe, run: &Run) -> Result<Imported1, Vec<IoError>> {
    let err = |key: &'static str| move |e: IoError| vec![run_error(recipe, run, key, e)];
    let (record, mut notes) = read_record(run).map_err(err("record"))?;
    let slip = slip_of(&record, run).map_err(err("channels"))?;
    let w = match run.window {
        WindowChoice::Detect(rule) => {
            record.steady_window_as(FZ, V, &slip, &slip_label(run), &rule)
        }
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
    let s = series_mean(&record, &slip_label(run), &slip, &w, 0.0).map_err(err("slip"))?;
    if fx.sigma <= 0.0 {
        return Err(vec![run_error(
            recipe,
            run,
            "fx_resolution_N",
            format!(
                "{} is constant over the window t = {} … {} s, so its σ is 0: give the sensor's resolution fx_resolution_N",
                record.label(FX),
                w.t_start,
                w.t_end
            ),
        )]);
    }
    let s_eq30 = match run.slip {
        SlipSource::Omega { .. } => s.mean,
        SlipSource::Channel(_) => recipe.slip_convention.to_eq30(s.mean),
    };
    let mut warnings = Vec::new();
    let problems = plausibility_errors(
        recipe,
        run,
        &record,
        &w,
        (&fx, &load, s_eq30),
        &slip,
        &mut warnings,
    );
    if !problems.is_empty() {
        return Err(problems);
    }
    let dt = match dt_series(&record, run).map_err(err("channels.thermocouples"))? {
        None => None,
        Some(x) => {
            let res = run.thermocouples.as_ref().map_or(0.0, |t| t.resolution);
            let m =
                series_mean(&record, "ΔT", &x, &w, res).map_err(err("channels.thermocouples"))?;
            if m.sigma <= 0.0 {
                return Err(vec![run_error(
                    recipe,
                    run,
                    "thermocouple_resolution_C",
                    "the thermocouples' ΔT is constant over the window, so its σ is 0: give thermocouple_resolution_C",
                )]);
            }
            Some(m)
        }
    };
    let fx_name = record.label(FX);
    for (name, m) in [(fx_name.as_str(), Some(&fx)), ("ΔT", dt.as_ref())] {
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
    let repeatability = run.repeatability.map(|r| r.sigma(fx.mean, load.mean));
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
            fx_sigma: repeatability.map_or(fx.sigma, |r| fx.sigma.hypot(r)),
            fx,
            repeatability,
            nominal: run.nominal,
            condition: run.condition.clone(),
            dt,
            window: w,
            source: run.record.clone(),
            frames,
        },
        map,
        notes,
        warnings,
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

/// The optional columns of the rows: `condition` and the `nominal_*` ones, each
/// only when a row gives it (a campaign without them keeps the header it had).
fn optional_columns(rows: &[TestRow]) -> Vec<&'static str> {
    let mut cols = Vec::new();
    if rows.iter().any(|r| r.condition.is_some()) {
        cols.push("condition");
    }
    for (k, (name, _)) in Nominal::default().columns().iter().enumerate() {
        if rows.iter().any(|r| r.nominal.columns()[k].1.is_some()) {
            cols.push(*name);
        }
    }
    cols
}

/// `tests.csv` of the rows (numbers in Rust's shortest round-trip form).
pub fn tests_csv(rows: &[TestRow], out: &Path) -> String {
    let optional = optional_columns(rows);
    let mut s = String::from(TESTS_HEADER);
    for c in &optional {
        s.push(',');
        s.push_str(c);
    }
    s.push('\n');
    for r in rows {
        let (dt, dts) = r.dt.map_or((String::new(), String::new()), |d| {
            (d.mean.to_string(), d.sigma.to_string())
        });
        let _ = write!(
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
            r.fx_sigma,
            quote(&format!("maps/{}.csv", r.test_id)),
            quote(&rel(&r.source, out)),
            r.window.t_start,
            r.window.t_end,
            quote(&r.frames),
        );
        let nominal = r.nominal.columns();
        for c in &optional {
            let cell = match *c {
                "condition" => r.condition.as_deref().map(quote).unwrap_or_default(),
                name => nominal
                    .iter()
                    .find(|(n, _)| *n == name)
                    .and_then(|(_, v)| *v)
                    .map(|v| v.to_string())
                    .unwrap_or_default(),
            };
            s.push(',');
            s.push_str(&cell);
        }
        s.push('\n');
    }
    s
}

/// The median of `x` (NaN for none).
fn median(x: &mut [f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.sort_by(f64::total_cmp);
    let n = x.len();
    if n % 2 == 1 {
        x[n / 2]
    } else {
        0.5 * (x[n / 2 - 1] + x[n / 2])
    }
}

/// How `fx_sigma_N` was made, with its numbers: the lines the import prints and
/// keeps in campaign.toml, and the one warning when some run states no
/// repeatability.
pub fn sigma_summary(rows: &[TestRow]) -> (Vec<String>, Option<String>) {
    let mut within: Vec<f64> = rows.iter().map(|r| r.fx.sigma).collect();
    let mut lines = vec![format!(
        "fx_sigma_N: the within-run σ of each window's mean F_x (autocorrelation time, fx_resolution_N floor): median {:.4} N over {} runs",
        median(&mut within),
        rows.len()
    )];
    let stated: Vec<&TestRow> = rows.iter().filter(|r| r.repeatability.is_some()).collect();
    if !stated.is_empty() {
        let mut rep: Vec<f64> = stated.iter().filter_map(|r| r.repeatability).collect();
        let mut combined: Vec<f64> = stated.iter().map(|r| r.fx_sigma).collect();
        lines.push(format!(
            "fx_sigma_N: combined with the stated repeatability in quadrature (GUM): σ² = σ_mean² + (rel·max(|F_x|, 0.01·F_z))² + abs_N², for {} of {} runs: repeatability term median {:.4} N, combined σ median {:.4} N",
            stated.len(),
            rows.len(),
            median(&mut rep),
            median(&mut combined)
        ));
    }
    let without = rows.len() - stated.len();
    let warning = (without > 0).then(|| {
        format!(
            "fx_sigma_N of {without} of {} runs holds the within-run noise only (no `repeatability` in the recipe): the scatter between repeated runs is usually larger; state it as repeatability = {{ rel = …, abs_N = … }} in [defaults] or the run",
            rows.len()
        )
    });
    (lines, warning)
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// `campaign.toml` of an imported campaign at `out`, `notes` as comments.
pub fn campaign_toml(recipe: &Recipe, out: &Path, notes: &[String]) -> Result<String, IoError> {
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
    for n in notes {
        let _ = writeln!(s, "# {n}");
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

/// Imports a recipe into the campaign folder `out` (module rule: every run read and
/// checked first, then written beside it, checked, swapped in whole).
/// `progress(k, n)` after each run read.
pub fn import(
    recipe: &Recipe,
    out: &Path,
    force: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Imported, Failed> {
    // one writer of the campaign folder, from this check to the swap (crate::io::lock)
    let _lock = crate::io::lock::FolderLock::acquire(
        out,
        &format!("atiim import {}", recipe.file.display()),
    )?;
    check_out(recipe, out, force)?;
    let n = recipe.runs.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<Imported1, Vec<IoError>>> = recipe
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
    let (mut read, mut notes, mut errors) = (Vec::new(), Vec::new(), Vec::new());
    let (mut warnings, mut free_rolling) = (Vec::new(), Vec::<String>::new());
    for r in results {
        match r {
            Ok(one) => {
                notes.extend(one.notes.iter().cloned());
                free_rolling.extend(one.warnings.iter().cloned());
                read.push(one);
            }
            Err(e) => errors.extend(e.iter().map(ToString::to_string)),
        }
    }
    if !errors.is_empty() {
        warnings.extend(notes.into_iter().map(|n| format!("note: {n}")));
        return Err(Failed { errors, warnings });
    }
    if let Some(first) = free_rolling.first() {
        let more = match free_rolling.len() {
            1 => String::new(),
            n => format!(" (and {} more free-rolling runs)", n - 1),
        };
        warnings.push(format!(
            "warning: {first}{more}; a warning only: the recipe is synthetic, its forces are the model's"
        ));
    }
    let rows: Vec<TestRow> = read.iter().map(|one| one.row.clone()).collect();
    let (summary, sigma_warning) = sigma_summary(&rows);
    if let Some(w) = sigma_warning {
        warnings.push(format!("warning: {}: {w}", recipe.file.display()));
    }
    // Nothing is written before every run has been read and checked.
    let stage = Staging::begin(out)?;
    for one in &read {
        write_atomic(
            &stage.dir.join(format!("maps/{}.csv", one.row.test_id)),
            &one.map,
        )?;
    }
    write_atomic(
        &stage.dir.join("tests.csv"),
        tests_csv(&rows, out).as_bytes(),
    )?;
    write_atomic(
        &stage.dir.join("campaign.toml"),
        campaign_toml(recipe, out, &summary)?.as_bytes(),
    )?;
    write_atomic(&stage.dir.join(MARKER), marker_text(recipe, out).as_bytes())?;
    // As a fit loads it (and `atiim validate` checks it), before it replaces anything.
    let (_, problems) = loader::load_for(&stage.dir, Purpose::Fit);
    let shown = |p: &loader::Problem| in_recipe_terms(p, &stage.dir, recipe, &rows);
    // tydex/series: the readers' warnings (Latin-1, dropouts) join the campaign's
    let (readers, notes): (Vec<String>, Vec<String>) =
        notes.into_iter().partition(|n| series::is_warning(n));
    warnings.extend(readers);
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
        summary,
    })
}

/// A problem of the campaign written in the hidden folder, in the user's terms: a
/// row of `tests.csv` becomes its run's recipe line and record, a map its run's
/// map, `campaign.toml` the recipe (whose keys set it); hints to edit
/// `campaign.toml` point at the recipe. Never a path in the hidden folder.
fn in_recipe_terms(p: &loader::Problem, stage: &Path, recipe: &Recipe, rows: &[TestRow]) -> String {
    let tag = match p.severity {
        loader::Severity::Error => "error",
        loader::Severity::Warning => "warning",
    };
    let recipe_name = recipe
        .file
        .file_name()
        .map_or("the recipe".to_string(), |n| {
            n.to_string_lossy().into_owned()
        });
    let message = p
        .message
        .replace(
            "in campaign.toml",
            &format!("in the recipe ({recipe_name})"),
        )
        .replace("campaign.toml", &format!("the recipe ({recipe_name})"));
    let run_of = |id: &str| recipe.runs.iter().find(|r| r.test_id == id);
    let tail = p.file.strip_prefix(stage).ok().map(Path::to_path_buf);
    let at_run = |run: &Run, what: String| {
        format!(
            "{tag}: {}:{}: run {} (`{}`), {what}: {message}",
            recipe.file.display(),
            run.line,
            run.index,
            run.test_id
        )
    };
    match tail.as_ref().and_then(|t| t.to_str()) {
        Some("tests.csv") => {
            // line 1 is the header; row k (from 0) is at line k + 2
            let run = p
                .line
                .and_then(|l| l.checked_sub(2))
                .and_then(|k| rows.get(k))
                .and_then(|r| run_of(&r.test_id));
            match run {
                Some(run) => at_run(run, format!("record {}", run.record.display())),
                None => format!("{tag}: {}: {message}", recipe.file.display()),
            }
        }
        Some(t) if t.starts_with("maps/") || t.starts_with("maps\\") => {
            let id = Path::new(t)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            match run_of(&id) {
                Some(run) => at_run(run, format!("map {}", run.map.display())),
                None => format!("{tag}: {}: {message}", recipe.file.display()),
            }
        }
        Some(_) => format!("{tag}: {}: {message}", recipe.file.display()),
        // a file outside the campaign (the compounds): as it is
        None => {
            let mut q = p.clone();
            q.message = message;
            q.to_string()
        }
    }
}

/// The checks of `out` an import makes before reading any record: it must not
/// hold one of the recipe's inputs, and must be a campaign folder, an empty folder
/// or nothing yet.
pub fn check_out(recipe: &Recipe, out: &Path, force: bool) -> Result<(), IoError> {
    check_inputs_outside(recipe, out)?;
    if out.file_name().is_none() {
        return Err(IoError::in_file(out, "the output must name a folder"));
    }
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
        if !empty && !force {
            if let Some(why) = not_this_imports(recipe, out) {
                return Err(IoError::in_file(
                    out,
                    format!(
                        "{why}; an import replaces the folder whole, which would delete its files: choose another --out, or pass --force to replace it"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The text of [`MARKER`]: the recipe, relative to the campaign folder.
fn marker_text(recipe: &Recipe, out: &Path) -> String {
    let rel = crate::io::relative_path(&recipe.file, out);
    format!(
        "# Written by `atiim import`, which replaces this folder whole on the next import of\n\
         # the recipe below (another recipe's import, or `atiim synth`, is refused here\n\
         # unless --force).\n\
         recipe = {}\n",
        quote_toml(&rel.to_string_lossy().replace('\\', "/"))
    )
}

/// A TOML basic string.
fn quote_toml(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// Why the existing campaign `out` is not this recipe's import (None: it is): its
/// [`MARKER`] names another recipe, or it has none (and no record of an import by
/// `atiim report`, `inputs-import.json`, which campaigns imported before the marker
/// hold).
fn not_this_imports(recipe: &Recipe, out: &Path) -> Option<String> {
    let marker = out.join(MARKER);
    let Ok(text) = std::fs::read_to_string(&marker) else {
        if out.join("inputs-import.json").is_file() {
            return None;
        }
        let what = if out.join(crate::io::SYNTH_MANIFEST).is_file() {
            "a campaign `atiim synth` wrote"
        } else {
            "a campaign `atiim import` did not write (measured, or written by hand)"
        };
        return Some(format!("holds {what} (no {MARKER})"));
    };
    let named = toml::from_str::<toml::Table>(&text)
        .ok()
        .and_then(|t| t.get("recipe").and_then(|v| v.as_str()).map(String::from));
    let Some(named) = named else {
        return Some(format!(
            "{} does not name the recipe it was imported from",
            marker.display()
        ));
    };
    let theirs = crate::io::comparable_path(&out.join(&named));
    (theirs != crate::io::comparable_path(&recipe.file)).then(|| {
        format!(
            "holds the campaign imported from another recipe, {} ({MARKER})",
            out.join(&named).display()
        )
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
