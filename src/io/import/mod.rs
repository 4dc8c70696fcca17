//! Raw rig records: the time series a tire rig logs during one run, read into SI
//! channels (docs/formats.md "Raw rig records (for `atiim import`)").
//!
//! A *record* is one run's log: for each sample a time and the channels the rig
//! wrote — Kistler forces F_x and F_z, carriage speed V, wheel angular speed ω,
//! thermocouples, … Each channel is converted on reading to the workbench's units
//! ([`units`]: SI, temperatures in °C). The pipeline from a file to one test point:
//!
//! 1. read: [`tydex`] (TYDEX `.tdx`) or [`series`] (a delimited time series), with a
//!    channel map from the file's channel names to ours and their [`Quantity`];
//! 2. channels in SI ([`Record`]), one of them the time in s, strictly increasing;
//! 3. the steady window ([`window`]): found from F_z, V and slip after a settling
//!    time, or given by its times;
//! 4. each channel's mean over the window and its σ with the window's
//!    autocorrelation ([`stats`]), slip from ω, V and R_e by Eq. 30;
//! 5. the means checked for the slips of a lab's log ([`plausible`]: a unit, a
//!    sign, a channel still settling) before anything is written.
//!
//! Every error names the file, and the line where there is one, and each channel
//! by the file's own name ([`Channel::file_name`], [`Record::label`]); the channel
//! lookup lists the channels the file has.

pub mod campaign;
pub mod plausible;
pub mod recipe;
pub mod series;
pub mod stats;
pub mod tydex;
pub mod units;
pub mod window;

pub use units::{Conversion, Quantity};

use crate::io::IoError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use window::{SteadyRule, Window, WindowError};

/// Our name of the time channel (s). A reader gives it to the channel the channel
/// map names `time`, or else to an unmapped channel the file calls `time` or `t`
/// (any case) whose unit is a time.
pub const TIME: &str = "time";

/// From the file's channel name to ours and what it measures.
pub type ChannelMap = BTreeMap<String, (String, Quantity)>;

/// One channel of a record: values in the workbench's unit of its quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// our name (the channel map's, else the file's)
    pub name: String,
    /// the file's own name of the channel, for messages
    pub file_name: String,
    /// the file line that declares it (its unit's line)
    pub declared_line: usize,
    /// the unit the file gives
    pub unit_as_written: String,
    pub quantity: Quantity,
    /// SI (temperatures °C), one per sample
    pub values: Vec<f64>,
    /// the file line of the first sample
    pub line_of_first_row: usize,
}

/// One run's channels, all of the same length, one of them [`TIME`].
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub file: PathBuf,
    pub channels: Vec<Channel>,
    /// the file line of each sample, for messages
    pub row_lines: Vec<usize>,
    /// our name → the file's name, from the channel map (for channels the file
    /// lacks, so that a message names what the user wrote)
    pub mapped: BTreeMap<String, String>,
}

impl Record {
    /// The channel called `name`. Err names the channel and the file and lists the
    /// channels present.
    pub fn channel(&self, name: &str) -> Result<&Channel, IoError> {
        self.channels
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.channels.iter().map(|c| c.file_name.as_str()).collect();
                IoError::in_file(
                    &self.file,
                    format!(
                        "no channel `{}` (channels: {})",
                        self.label(name),
                        names.join(", ")
                    ),
                )
            })
    }

    /// The file's name of our channel `name`: the channel's own, else the one the
    /// channel map gives, else `name`.
    pub fn label(&self, name: &str) -> String {
        self.channels
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.file_name.clone())
            .or_else(|| self.mapped.get(name).cloned())
            .unwrap_or_else(|| name.to_string())
    }

    /// The time channel, s.
    pub fn time(&self) -> Result<&Channel, IoError> {
        self.channel(TIME)
    }

    /// Our channel names, in file order.
    pub fn names(&self) -> Vec<&str> {
        self.channels.iter().map(|c| c.name.as_str()).collect()
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.row_lines.len()
    }

    pub fn is_empty(&self) -> bool {
        self.row_lines.is_empty()
    }

    /// The file line of sample `i` (the last line for an index past the end).
    pub fn line_of_row(&self, i: usize) -> usize {
        self.row_lines
            .get(i)
            .or(self.row_lines.last())
            .copied()
            .unwrap_or(1)
    }

    /// A window error as a file error, at the line of the sample it names.
    pub fn locate(&self, e: WindowError) -> IoError {
        match e.sample {
            Some(i) => IoError::at_line(&self.file, self.line_of_row(i), e.message),
            None => IoError::in_file(&self.file, e.message),
        }
    }

    /// The steady window ([`window::steady_window`]) from the channels `fz` (N) and
    /// `v` (m/s) and the slip of each sample.
    pub fn steady_window(
        &self,
        fz: &str,
        v: &str,
        slip: &[f64],
        rule: &SteadyRule,
    ) -> Result<Window, IoError> {
        let t = &self.time()?.values;
        let (fz, v) = (&self.channel(fz)?.values, &self.channel(v)?.values);
        window::steady_window(t, fz, v, slip, rule).map_err(|e| self.locate(e))
    }

    /// [`Record::steady_window`] with messages in the file's terms: F_z and V by the
    /// file's channel names, the slip as `slip_label`.
    pub fn steady_window_as(
        &self,
        fz: &str,
        v: &str,
        slip: &[f64],
        slip_label: &str,
        rule: &SteadyRule,
    ) -> Result<Window, IoError> {
        let t = &self.time()?.values;
        let labels = [self.label(fz), self.label(v), slip_label.to_string()];
        let (fz, v) = (&self.channel(fz)?.values, &self.channel(v)?.values);
        window::steady_window_labelled(t, fz, v, slip, rule, &labels).map_err(|e| self.locate(e))
    }

    /// A window given by its times, s ([`window::given_window`]).
    pub fn given_window(&self, t_start: f64, t_end: f64) -> Result<Window, IoError> {
        window::given_window(&self.time()?.values, t_start, t_end).map_err(|e| self.locate(e))
    }

    /// The mean of channel `name` over `w` and its σ ([`stats::window_mean`]);
    /// `resolution` in the channel's (SI) unit.
    pub fn window_mean(
        &self,
        name: &str,
        w: &Window,
        resolution: f64,
    ) -> Result<stats::WindowMean, IoError> {
        let c = self.channel(name)?;
        let x = c.values.get(w.start_index..=w.end_index).ok_or_else(|| {
            IoError::in_file(
                &self.file,
                format!(
                    "window samples {}…{} lie outside the record's {} samples",
                    w.start_index,
                    w.end_index,
                    c.values.len()
                ),
            )
        })?;
        stats::window_mean(x, resolution).map_err(|m| {
            IoError::at_line(
                &self.file,
                self.line_of_row(w.start_index),
                format!("channel `{}`: {m}", c.file_name),
            )
        })
    }
}

/// A column as a file declares it.
struct Declared<'a> {
    name: &'a str,
    /// None: the file gives no unit (and the caller none either)
    unit: Option<&'a str>,
    /// the file's numbers times this are in `unit` (TYDEX), else 1
    factor: f64,
    /// the line that declares it (its unit's line)
    line: usize,
}

/// A column kept: our name, its unit and its conversion.
struct Kept {
    name: String,
    file_name: String,
    declared_line: usize,
    unit: String,
    quantity: Quantity,
    factor: f64,
    conversion: Conversion,
}

/// The columns of a file on their way to a [`Record`]: which are kept and their
/// values so far.
struct Columns {
    names: Vec<String>,
    kept: Vec<Option<Kept>>,
    values: Vec<Vec<f64>>,
    row_lines: Vec<usize>,
    mapped: BTreeMap<String, String>,
}

/// What becomes of each declared column: mapped ones are converted by their
/// quantity (an unknown unit is an error at its line); unmapped ones are kept when
/// their unit names one quantity, else skipped with a note. `declared_at` is the
/// line of the declarations, where a missing time channel is reported.
fn plan_columns(
    declared: &[Declared],
    map: &ChannelMap,
    file: &Path,
    declared_at: usize,
    notes: &mut Vec<String>,
) -> Result<Columns, IoError> {
    let mut kept: Vec<Option<Kept>> = Vec::with_capacity(declared.len());
    let mut ours: BTreeMap<String, &str> = BTreeMap::new();
    for d in declared {
        let err = |m: String| IoError::at_line(file, d.line, m);
        let k = if let Some((our, q)) = map.get(d.name) {
            let Some(unit) = d.unit else {
                return Err(err(format!(
                    "channel `{}` (mapped to `{our}`): no unit given",
                    d.name
                )));
            };
            let conversion = units::to_si(unit, *q)
                .map_err(|m| err(format!("channel `{}` (mapped to `{our}`): {m}", d.name)))?;
            Some((our.clone(), unit, *q, conversion))
        } else {
            match d.unit.map(|u| (u, units::quantity_of(u))) {
                Some((unit, Some(q))) => {
                    let is_time = q == Quantity::Time
                        && (d.name.eq_ignore_ascii_case("time")
                            || d.name.eq_ignore_ascii_case("t"));
                    let our = if is_time {
                        TIME.to_string()
                    } else {
                        d.name.to_string()
                    };
                    let conversion = units::to_si(unit, q).map_err(err)?;
                    Some((our, unit, q, conversion))
                }
                Some((unit, None)) => {
                    notes.push(format!(
                        "{}:{}: channel `{}` ({unit}) skipped: the unit names no quantity \
                         the importer converts; map it to keep it",
                        file.display(),
                        d.line,
                        d.name
                    ));
                    None
                }
                None => {
                    notes.push(format!(
                        "{}:{}: channel `{}` skipped: it has no unit",
                        file.display(),
                        d.line,
                        d.name
                    ));
                    None
                }
            }
        };
        kept.push(k.map(|(name, unit, quantity, conversion)| Kept {
            name,
            file_name: d.name.to_string(),
            declared_line: d.line,
            unit: unit.to_string(),
            quantity,
            factor: d.factor,
            conversion,
        }));
        if let Some(k) = kept.last().and_then(Option::as_ref) {
            if let Some(other) = ours.insert(k.name.clone(), d.name) {
                return Err(IoError::at_line(
                    file,
                    d.line,
                    format!(
                        "channels `{other}` and `{}` would both be `{}`: map one to another name",
                        d.name, k.name
                    ),
                ));
            }
        }
    }
    let in_file: BTreeSet<&str> = declared.iter().map(|d| d.name).collect();
    for name in map.keys() {
        if !in_file.contains(name.as_str()) {
            notes.push(format!(
                "{}: the recipe names channel `{name}`, which the file does not have (channels in the file: {})",
                file.display(),
                declared.iter().map(|d| d.name).collect::<Vec<_>>().join(", ")
            ));
        }
    }
    if !ours.contains_key(TIME) {
        let names: Vec<&str> = declared.iter().map(|d| d.name).collect();
        return Err(IoError::at_line(
            file,
            declared_at,
            format!(
                "no time channel: map one to `{TIME}` (channels in the file: {})",
                names.join(", ")
            ),
        ));
    }
    let n = kept.len();
    Ok(Columns {
        names: declared.iter().map(|d| d.name.to_string()).collect(),
        kept,
        values: vec![Vec::new(); n],
        row_lines: Vec::new(),
        mapped: map
            .iter()
            .map(|(file, (our, _))| (our.clone(), file.clone()))
            .collect(),
    })
}

/// A field of a data row as a number; Err says why not (a decimal comma gets the
/// hint to export with a decimal point).
fn number(field: &str) -> Result<f64, String> {
    match field.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(format!("`{field}` is not a finite number")),
        Err(_) if field.contains(',') && field.replacen(',', ".", 1).parse::<f64>().is_ok() => {
            Err(format!(
                "`{field}` has a decimal comma: only a decimal point is read \
                 (export the file with `.` as the decimal separator)"
            ))
        }
        Err(_) => Err(format!("`{}` is not a number", clip(field))),
    }
}

fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

impl Columns {
    // (data rows are pushed by `series::Rows`, which handles dropouts)

    /// The record, after checking that time increases strictly.
    fn finish(self, file: &Path) -> Result<Record, IoError> {
        let first = self.row_lines.first().copied().unwrap_or(1);
        let channels: Vec<Channel> = self
            .kept
            .into_iter()
            .zip(self.values)
            .filter_map(|(k, values)| {
                k.map(|k| Channel {
                    name: k.name,
                    file_name: k.file_name,
                    declared_line: k.declared_line,
                    unit_as_written: k.unit,
                    quantity: k.quantity,
                    values,
                    line_of_first_row: first,
                })
            })
            .collect();
        let record = Record {
            file: file.to_path_buf(),
            channels,
            row_lines: self.row_lines,
            mapped: self.mapped,
        };
        let t = &record.time()?.values;
        // every value is finite (`number` refuses others), so `<=` is the negation of `>`
        if let Some(k) = (1..t.len()).find(|&k| t[k] <= t[k - 1]) {
            return Err(IoError::at_line(
                file,
                record.row_lines[k],
                format!(
                    "time {} s is not after the previous sample's {} s (line {}): time must increase strictly",
                    t[k],
                    t[k - 1],
                    record.row_lines[k - 1]
                ),
            ));
        }
        Ok(record)
    }
}
