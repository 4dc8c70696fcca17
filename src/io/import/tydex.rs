//! TYDEX rig records (`.tdx`), the subset a force/speed log uses, as labs write
//! them (docs/formats.md "Raw rig records", "TYDEX").
//!
//! A file is sections, each opened by a line `**NAME`: `**HEADER`, `**COMMENTS`,
//! `**CONSTANTS`, `**MEASURCHANNELS`, `**MEASURDATA`, and `**END`, after which
//! nothing is read. Lines starting with `!` or `$` are comments and blank lines are
//! skipped, in every section; `**COMMENTS` is free text, not read. Another `**`
//! section is skipped with a note. The text is UTF-8, else Latin-1 with a warning
//! ([`super::series::read_record_text`]).
//!
//! - `**HEADER`: `NAME rest-of-line`, kept as text (a repeated name: the last).
//! - `**CONSTANTS`: `NAME description… UNIT VALUE`.
//! - `**MEASURCHANNELS`: `NAME description… UNIT FACTOR [MEASOFFSET PHYSOFFSET]`:
//!   a recorded number `raw` is `(raw − MEASOFFSET)·FACTOR + PHYSOFFSET` in UNIT
//!   (offsets 0 when the line gives only FACTOR). This is the usual reading of the
//!   TYDEX channel line: MEASOFFSET in the recorded numbers, PHYSOFFSET in UNIT.
//!   One or three numbers after the unit; two (or more than three) is an error
//!   naming the line.
//! - `**MEASURDATA`: one row per sample of whitespace-separated fields, one per
//!   channel in `**MEASURCHANNELS` order; `NOTAVAIL` or another field that is not a
//!   number is a dropout ([`super::series`] "Dropouts": dropped with its sample and
//!   counted, refused above 1 % of a channel's samples, when two are consecutive
//!   or in the time channel).
//!
//! **Splitting a declaration line.** The first field is the name; then come the
//! description (free words), the unit and the numbers. TYDEX files are
//! column-aligned, and a lab may leave the unit field blank, so the unit is found
//! by its column ([`unit_column`]): the lines of a section whose field before the
//! numbers is a unit the importer knows ([`super::units::is_known`]: any
//! quantity's unit or an angle) fix the unit column when they all start that
//! field at the same character column. A line with a field at that column has its
//! unit there (known or not: an unknown unit stays an error of a mapped channel);
//! a line with only whitespace there has a **blank unit** (its last description
//! word is not taken for a unit), unless the field before its numbers is a known
//! unit (a line out of alignment). Without such a column (no known unit, or the
//! lines disagree) the field before the numbers is the unit; a trailing `1`
//! before one or three numbers after a free word is the unit `1` (a ratio). A
//! channel with a blank unit takes the unit the caller gives for it (a recipe's
//! `units`), else it has none: kept when mapped is an error, else it is skipped
//! with a note.
//!
//! **Standard names** ([`STANDARD_NAMES`]): a channel the caller's map does not
//! name, whose name is a standard TYDEX name of a role the map leaves open (no
//! map entry gives that role's name), is read as that role: `FX` is F_x, `FZW`
//! is F_z, `RUNTIME` is the time, and so on. The first name of a role's list that
//! the file has wins; others are kept under their own names. The caller's map
//! always wins. [`Declarations`] gives a recipe the standard channels and the
//! constants, read before the data ([`declarations`]).
//!
//! **Constants and the recipe** ([`value_for`]): the inflation pressure
//! (`INFLPRES`) and the effective rolling radius (`RE`…) of `**CONSTANTS` are
//! used where the recipe is silent and cross-checked where it is not: a
//! disagreement beyond [`CONSTANT_TOLERANCE`] (1 % relative) is an error naming
//! the record's constant (file, line) and the recipe's value.
//!
//! Refused with file and line: a missing `**MEASURCHANNELS` or `**MEASURDATA`
//! (at the file's last line), an empty data section, an unknown unit of a mapped
//! channel, a row with too few or too many fields, dropouts beyond the rule, no
//! time channel, time not strictly increasing.

use super::series::{read_record_text, Rows, Scale};
use super::{plan_columns, ChannelMap, Declared, Quantity, Record, TIME};
use crate::io::IoError;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// What a standard TYDEX name stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    /// the time channel
    Time,
    /// longitudinal force F_x
    Fx,
    /// vertical force F_z
    Fz,
    /// carriage (longitudinal) speed V
    V,
    /// wheel angular speed ω
    Omega,
    /// a tread thermocouple
    Thermocouple,
    /// inflation pressure (a constant, or a channel kept under its name)
    Inflation,
    /// effective rolling radius R_e (a constant, or a channel)
    RollingRadius,
}

/// The standard TYDEX names, one list per [`Role`], in the order they are
/// preferred when a file has more than one (the first the file has wins), with the
/// quantity each measures. Matched without regard to ASCII case; `#` stands for one
/// or more digits (`TC#`: `TC1`, `TC02`, …). docs/formats.md "TYDEX" lists this
/// table; keep the two the same.
///
/// | role | names |
/// |---|---|
/// | time | `RUNTIME`, `MEASTIME`, `TIME` |
/// | F_x | `FX`, `FXW` |
/// | F_z | `FZW`, `FZ` |
/// | V | `VX`, `LONGVEL`, `VXW` |
/// | ω | `OMEGA`, `WHROTSPD` |
/// | thermocouples | `TC#`, `TRDTEMP`, `TRDTEMP#` |
/// | inflation pressure | `INFLPRES` |
/// | effective rolling radius | `RE`, `REFF`, `RDYN` |
pub const STANDARD_NAMES: &[(Role, Quantity, &[&str])] = &[
    (Role::Time, Quantity::Time, &["RUNTIME", "MEASTIME", "TIME"]),
    (Role::Fx, Quantity::Force, &["FX", "FXW"]),
    (Role::Fz, Quantity::Force, &["FZW", "FZ"]),
    (Role::V, Quantity::Speed, &["VX", "LONGVEL", "VXW"]),
    (Role::Omega, Quantity::AngularSpeed, &["OMEGA", "WHROTSPD"]),
    (
        Role::Thermocouple,
        Quantity::Temperature,
        &["TC#", "TRDTEMP", "TRDTEMP#"],
    ),
    (Role::Inflation, Quantity::Pressure, &["INFLPRES"]),
    (
        Role::RollingRadius,
        Quantity::Length,
        &["RE", "REFF", "RDYN"],
    ),
];

/// The relative disagreement allowed between a recipe's value and the record's
/// constant (inflation pressure, R_e) before the import is refused: 1 %. A lab
/// writes both from one set-point; 1 % is above their rounding (a radius to the
/// mm, a pressure to the kPa) and below a wrong tire or a wrong pressure step.
pub const CONSTANT_TOLERANCE: f64 = 0.01;

impl Role {
    /// Our name of the channel this role is read as, if it has one (the
    /// campaign's names, [`super::campaign`]); thermocouples and inflation are kept
    /// under their file names.
    pub fn our_name(self) -> Option<&'static str> {
        use super::campaign::{FX, FZ, OMEGA, R_E, V};
        match self {
            Role::Time => Some(TIME),
            Role::Fx => Some(FX),
            Role::Fz => Some(FZ),
            Role::V => Some(V),
            Role::Omega => Some(OMEGA),
            Role::RollingRadius => Some(R_E),
            Role::Thermocouple | Role::Inflation => None,
        }
    }

    /// Its names and quantity in [`STANDARD_NAMES`].
    fn entry(self) -> (Quantity, &'static [&'static str]) {
        STANDARD_NAMES
            .iter()
            .find(|(r, _, _)| *r == self)
            .map(|&(_, q, names)| (q, names))
            .unwrap_or((Quantity::Ratio, &[]))
    }

    pub fn quantity(self) -> Quantity {
        self.entry().0
    }
}

/// Whether `name` matches a standard-name pattern (module rule: any ASCII case,
/// `#` one or more digits).
fn matches(pattern: &str, name: &str) -> bool {
    match pattern.strip_suffix('#') {
        Some(prefix) => {
            name.len() > prefix.len()
                && name
                    .get(..prefix.len())
                    .is_some_and(|p| p.eq_ignore_ascii_case(prefix))
                && name[prefix.len()..].bytes().all(|b| b.is_ascii_digit())
        }
        None => pattern.eq_ignore_ascii_case(name),
    }
}

/// The role of a standard name and the name's rank in its list, if it is one.
pub fn role_of(name: &str) -> Option<(Role, usize)> {
    STANDARD_NAMES.iter().find_map(|&(role, _, names)| {
        names
            .iter()
            .position(|p| matches(p, name))
            .map(|rank| (role, rank))
    })
}

/// A line of `**CONSTANTS`, as written.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub description: String,
    /// empty when the unit field is blank
    pub unit: String,
    pub value: String,
    pub line: usize,
}

/// A channel as `**MEASURCHANNELS` declares it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelLine {
    pub name: String,
    pub description: String,
    /// None: the unit field is blank
    pub unit: Option<String>,
    pub factor: f64,
    pub meas_offset: f64,
    pub phys_offset: f64,
    pub line: usize,
}

/// What a TYDEX file declares before its data: header, constants, channels.
#[derive(Debug, Clone, PartialEq)]
pub struct Declarations {
    pub file: PathBuf,
    /// `**HEADER` lines: name → the rest of the line
    pub header: BTreeMap<String, String>,
    pub constants: Vec<Constant>,
    pub channels: Vec<ChannelLine>,
}

/// A parsed TYDEX file.
#[derive(Debug, Clone, PartialEq)]
pub struct Tydex {
    /// `**HEADER` lines: name → the rest of the line
    pub header: BTreeMap<String, String>,
    pub constants: Vec<Constant>,
    /// the `**MEASURCHANNELS` lines
    pub channels: Vec<ChannelLine>,
    pub record: Record,
    /// channels skipped, map names not in the file, sections not read
    pub notes: Vec<String>,
    /// each `warning: FILE…` line: read as Latin-1, samples dropped for dropouts
    pub warnings: Vec<String>,
    /// per channel (the file's name) the samples missing in it, in file order
    pub dropouts: Vec<(String, usize)>,
}

/// The constant `name` of `constants` as a number in the workbench's unit of
/// `quantity`. Err names the constant, and its line when it is there but not a
/// number in a known unit.
fn constant_si(
    constants: &[Constant],
    file: &Path,
    name: &str,
    quantity: Quantity,
) -> Result<f64, IoError> {
    let c = constants.iter().find(|c| c.name == name).ok_or_else(|| {
        let names: Vec<&str> = constants.iter().map(|c| c.name.as_str()).collect();
        IoError::in_file(
            file,
            format!("no constant `{name}` (constants: {})", names.join(", ")),
        )
    })?;
    let err = |m: String| IoError::at_line(file, c.line, format!("constant `{name}`: {m}"));
    let x = super::number(&c.value).map_err(err)?;
    let conversion = super::units::to_si(&c.unit, quantity).map_err(err)?;
    Ok(conversion.apply(x))
}

impl Tydex {
    /// The constant `name` as a number in the workbench's unit of `quantity`. Err
    /// names the constant, and its line when it is there but not a number in a
    /// known unit.
    pub fn constant_si(&self, name: &str, quantity: Quantity) -> Result<f64, IoError> {
        constant_si(&self.constants, &self.record.file, name, quantity)
    }

    /// The warnings, then the notes: what a caller prints, each a line.
    pub fn messages(&self) -> Vec<String> {
        self.warnings.iter().chain(&self.notes).cloned().collect()
    }
}

impl Declarations {
    /// As [`Tydex::constant_si`].
    pub fn constant_si(&self, name: &str, quantity: Quantity) -> Result<f64, IoError> {
        constant_si(&self.constants, &self.file, name, quantity)
    }

    /// The channel the file has for `role` (module rule "Standard names": the
    /// first name of the role's list the file has; of a `#` pattern, the first in
    /// file order).
    pub fn standard_channel(&self, role: Role) -> Option<&ChannelLine> {
        let (_, names) = role.entry();
        names
            .iter()
            .find_map(|p| self.channels.iter().find(|c| matches(p, &c.name)))
    }

    /// The thermocouple channels by standard name ([`Role::Thermocouple`]), in file
    /// order.
    pub fn thermocouples(&self) -> Vec<String> {
        self.channels
            .iter()
            .filter(|c| role_of(&c.name).is_some_and(|(r, _)| r == Role::Thermocouple))
            .map(|c| c.name.clone())
            .collect()
    }

    /// The constant the file has for `role`, by the same rule.
    pub fn standard_constant(&self, role: Role) -> Option<&Constant> {
        let (_, names) = role.entry();
        names
            .iter()
            .find_map(|p| self.constants.iter().find(|c| matches(p, &c.name)))
    }
}

/// A value in a unit's own terms, shortest form: `193 kPa`.
fn as_written(c: &Constant) -> String {
    if c.unit.is_empty() {
        c.value.clone()
    } else {
        format!("{} {}", c.value, c.unit)
    }
}

/// The value a recipe key takes from a TYDEX record (module rule "Constants and
/// the recipe"). `given`: the recipe's value in SI and the key as written there
/// (`inflation_kPa = 200`). Ok(Some): the recipe's value when it agrees with the
/// record's constant for `role` within [`CONSTANT_TOLERANCE`] (or the record has
/// none), else the constant; Ok(None): neither gives one. Err: the disagreement,
/// naming the key and the record's constant with its file and line, or a constant
/// that is not a number in a unit of its quantity.
pub fn value_for(
    record: Option<&Declarations>,
    role: Role,
    given: Option<(f64, &str)>,
) -> Result<Option<f64>, String> {
    let Some((d, c)) = record.and_then(|d| d.standard_constant(role).map(|c| (d, c))) else {
        return Ok(given.map(|(v, _)| v));
    };
    let constant = d
        .constant_si(&c.name, role.quantity())
        .map_err(|e| format!("the record's {e}"))?;
    let Some((v, key)) = given else {
        return Ok(Some(constant));
    };
    let rel = (v - constant).abs() / constant.abs();
    if rel.is_nan() || rel > CONSTANT_TOLERANCE {
        return Err(format!(
            "{key} disagrees with the record's constant `{}` = {} ({}:{}): {:.2} % apart, more \
             than the {} % allowed; correct the recipe or the record",
            c.name,
            as_written(c),
            d.file.display(),
            c.line,
            rel * 100.0,
            CONSTANT_TOLERANCE * 100.0
        ));
    }
    Ok(Some(v))
}

/// Reads and parses a TYDEX file.
pub fn read(path: &Path, map: &ChannelMap) -> Result<Tydex, IoError> {
    read_with_units(path, map, None)
}

/// Reads and parses a TYDEX file; `units` gives the unit of a channel whose unit
/// field is blank (by its file name).
pub fn read_with_units(
    path: &Path,
    map: &ChannelMap,
    units: Option<&BTreeMap<String, String>>,
) -> Result<Tydex, IoError> {
    let (text, latin1) = read_record_text(path)?;
    let mut t = parse_with_units(&text, path, map, units)?;
    t.warnings.splice(0..0, latin1);
    Ok(t)
}

/// Reads what a TYDEX file declares before its data (for a recipe: its standard
/// channels and constants).
pub fn declarations(path: &Path) -> Result<Declarations, IoError> {
    let (text, _) = read_record_text(path)?;
    let mut notes = Vec::new();
    let s = split_sections(&text, path, &mut notes)?;
    let (header, constants, channels) = declare(&s, path)?;
    Ok(Declarations {
        file: path.to_path_buf(),
        header,
        constants,
        channels: channels.unwrap_or_default(),
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Section {
    None,
    Header,
    Comments,
    Constants,
    Channels,
    Data,
    Other,
}

/// The lines of each section (comments and blank lines dropped), with their
/// numbers; declaration lines as written (their columns matter), data lines
/// trimmed.
#[derive(Default)]
struct Sections<'t> {
    header: Vec<(usize, &'t str)>,
    constants: Vec<(usize, &'t str)>,
    /// the `**MEASURCHANNELS` line and its lines
    channels: Option<(usize, Vec<(usize, &'t str)>)>,
    /// the `**MEASURDATA` line and its lines
    data: Option<(usize, Vec<(usize, &'t str)>)>,
    last_line: usize,
}

fn split_sections<'t>(
    text: &'t str,
    file: &Path,
    notes: &mut Vec<String>,
) -> Result<Sections<'t>, IoError> {
    let mut s = Sections {
        last_line: text.lines().count().max(1),
        ..Sections::default()
    };
    let mut section = Section::None;
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let no = i + 1;
        let t = line.trim();
        if let Some(name) = t.strip_prefix("**") {
            let name = name
                .split_whitespace()
                .next()
                .unwrap_or("")
                .to_ascii_uppercase();
            if let Some(first) = seen.insert(name.clone(), no) {
                return Err(IoError::at_line(
                    file,
                    no,
                    format!("a second `**{name}` section (the first is at line {first})"),
                ));
            }
            section = match name.as_str() {
                "HEADER" => Section::Header,
                "COMMENTS" => Section::Comments,
                "CONSTANTS" => Section::Constants,
                "MEASURCHANNELS" => {
                    s.channels = Some((no, Vec::new()));
                    Section::Channels
                }
                "MEASURDATA" => {
                    s.data = Some((no, Vec::new()));
                    Section::Data
                }
                "END" => break,
                _ => {
                    notes.push(format!(
                        "{}:{no}: section `**{name}` is not read",
                        file.display()
                    ));
                    Section::Other
                }
            };
            continue;
        }
        if t.is_empty() || t.starts_with('!') || t.starts_with('$') {
            continue;
        }
        match section {
            Section::None => {
                return Err(IoError::at_line(
                    file,
                    no,
                    "expected a section line such as `**HEADER` before any other line",
                ))
            }
            Section::Header => s.header.push((no, t)),
            Section::Constants => s.constants.push((no, line)),
            Section::Channels => s.channels.as_mut().map_or((), |c| c.1.push((no, line))),
            Section::Data => s.data.as_mut().map_or((), |d| d.1.push((no, t))),
            Section::Comments | Section::Other => {}
        }
    }
    Ok(s)
}

/// A field of a line and its character columns, `start..end`.
#[derive(Debug, Clone, Copy)]
struct Field<'t> {
    start: usize,
    end: usize,
    text: &'t str,
}

/// The whitespace-separated fields of a line, with their character columns (a
/// tab counts as one character).
fn fields(line: &str) -> Vec<Field<'_>> {
    let mut out = Vec::new();
    let mut begin: Option<(usize, usize)> = None; // (byte, column)
    let mut col = 0;
    for (byte, ch) in line.char_indices() {
        match (ch.is_whitespace(), begin) {
            (false, None) => begin = Some((byte, col)),
            (true, Some((b, c))) => {
                out.push(Field {
                    start: c,
                    end: col,
                    text: &line[b..byte],
                });
                begin = None;
            }
            _ => {}
        }
        col += 1;
    }
    if let Some((b, c)) = begin {
        out.push(Field {
            start: c,
            end: col,
            text: &line[b..],
        });
    }
    out
}

fn is_number(s: &str) -> bool {
    s.parse::<f64>().is_ok()
}

/// A declaration line split (module rule): the field index of the unit (None:
/// blank) and the index of the first number.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Split {
    unit: Option<usize>,
    numbers: usize,
}

/// The positional reading of a declaration line (no unit column): the field
/// before the trailing numbers is the unit, unless it is a free word and the
/// first trailing number is `1` with one or three numbers after it (the unit
/// `1`). None when the line ends in no number or has no field for a unit.
fn positional(f: &[Field], counts: &[usize]) -> Option<Split> {
    if f.len() < 3 {
        return None;
    }
    let m = f[1..]
        .iter()
        .rev()
        .take_while(|x| is_number(x.text))
        .count();
    if m == 0 {
        return None;
    }
    // the first trailing number
    let first = f.len() - m;
    if first < 2 {
        // a name, then numbers only: the first of them is the unit (`1`)
        return Some(Split {
            unit: Some(1),
            numbers: 2,
        });
    }
    let before = f[first - 1].text;
    if !super::units::is_known(before)
        && m >= 2
        && f[first].text == "1"
        && counts.contains(&(m - 1))
    {
        return Some(Split {
            unit: Some(first),
            numbers: first + 1,
        });
    }
    Some(Split {
        unit: Some(first - 1),
        numbers: first,
    })
}

/// The unit column of a section (module rule): the start column shared by the
/// unit field of every line whose positional unit is a known unit; None when no
/// line has one or two of them disagree.
fn unit_column(lines: &[(usize, &str)], counts: &[usize]) -> Option<usize> {
    let mut column = None;
    for &(_, line) in lines {
        let f = fields(line);
        let Some(Split { unit: Some(u), .. }) = positional(&f, counts) else {
            continue;
        };
        if is_number(f[u].text) || !super::units::is_known(f[u].text) {
            continue;
        }
        match column {
            None => column = Some(f[u].start),
            Some(c) if c == f[u].start => {}
            Some(_) => return None,
        }
    }
    column
}

/// A declaration line split by the unit column `column` (module rule), else
/// positionally. None: fewer than three fields, or no number at the end.
fn split_line(f: &[Field], column: Option<usize>, counts: &[usize]) -> Option<Split> {
    let fits = |s: Split| {
        let n = f.len() - s.numbers;
        counts.contains(&n) && f[s.numbers..].iter().all(|x| is_number(x.text))
    };
    if let Some(a) = column {
        let at = f
            .iter()
            .enumerate()
            .skip(1)
            .find(|(_, x)| x.start <= a && a < x.end)
            .map(|(k, _)| k);
        let s = match at {
            Some(u) if u + 1 < f.len() => Some(Split {
                unit: Some(u),
                numbers: u + 1,
            }),
            Some(_) => None,
            None => f
                .iter()
                .position(|x| x.start > a)
                .filter(|&k| k >= 2 && !super::units::is_known(f[k - 1].text))
                .map(|k| Split {
                    unit: None,
                    numbers: k,
                }),
        };
        if let Some(s) = s.filter(|&s| fits(s)) {
            return Some(s);
        }
    }
    positional(f, counts)
}

/// Header, constants and channels of the sections (channels None when the file
/// has no `**MEASURCHANNELS`).
#[allow(clippy::type_complexity)]
fn declare(
    s: &Sections,
    file: &Path,
) -> Result<
    (
        BTreeMap<String, String>,
        Vec<Constant>,
        Option<Vec<ChannelLine>>,
    ),
    IoError,
> {
    let header = s
        .header
        .iter()
        .map(|&(_, t)| {
            let (k, v) = t.split_once(char::is_whitespace).unwrap_or((t, ""));
            (k.to_string(), v.trim().to_string())
        })
        .collect();
    let column = unit_column(&s.constants, &[1]);
    let mut constants = Vec::with_capacity(s.constants.len());
    for &(no, line) in &s.constants {
        let f = fields(line);
        let bad = || {
            IoError::at_line(
                file,
                no,
                "a constant line is `NAME description UNIT VALUE`: fewer than 3 fields",
            )
        };
        // a value that is not a number (a text constant): the last field, as before
        let split = split_line(&f, column, &[1])
            .or_else(|| {
                (f.len() >= 3).then(|| Split {
                    unit: Some(f.len() - 2),
                    numbers: f.len() - 1,
                })
            })
            .ok_or_else(bad)?;
        let desc_end = split.unit.unwrap_or(split.numbers);
        constants.push(Constant {
            name: f[0].text.to_string(),
            description: join(&f[1..desc_end]),
            unit: split.unit.map_or(String::new(), |u| f[u].text.to_string()),
            value: join(&f[split.numbers..]),
            line: no,
        });
    }
    let channels = match &s.channels {
        None => None,
        Some((at, lines)) => Some(declare_channels(lines, *at, file)?),
    };
    Ok((header, constants, channels))
}

fn join(f: &[Field]) -> String {
    f.iter().map(|x| x.text).collect::<Vec<_>>().join(" ")
}

/// Parses a TYDEX file's text; `file` names it in errors.
pub fn parse(text: &str, file: &Path, map: &ChannelMap) -> Result<Tydex, IoError> {
    parse_with_units(text, file, map, None)
}

/// Parses a TYDEX file's text with units for channels whose unit field is blank
/// ([`read_with_units`]).
pub fn parse_with_units(
    text: &str,
    file: &Path,
    map: &ChannelMap,
    units: Option<&BTreeMap<String, String>>,
) -> Result<Tydex, IoError> {
    let mut notes = Vec::new();
    let sections = split_sections(text, file, &mut notes)?;
    let missing = |name: &str| {
        IoError::at_line(
            file,
            sections.last_line,
            format!("no `**{name}` section (the file ends here)"),
        )
    };
    let (channels_at, _) = sections
        .channels
        .as_ref()
        .ok_or_else(|| missing("MEASURCHANNELS"))?;
    let channels_at = *channels_at;
    let (data_at, data_lines) = sections
        .data
        .as_ref()
        .ok_or_else(|| missing("MEASURDATA"))?;
    let (header, constants, channels) = declare(&sections, file)?;
    let channels = channels.unwrap_or_default();
    let mut declared = Vec::with_capacity(channels.len());
    for c in &channels {
        let given = units.and_then(|u| u.get(&c.name));
        let unit = match (c.unit.as_deref(), given) {
            (None, g) => g.map(String::as_str),
            (Some(u), Some(g)) if u.trim() != g.trim() => {
                return Err(IoError::at_line(
                    file,
                    c.line,
                    format!(
                        "channel `{}`: the file gives the unit `{u}` and the recipe's units `{g}`: \
                         a unit given by the recipe is for a channel whose unit field is blank",
                        c.name
                    ),
                ))
            }
            (Some(u), _) => Some(u),
        };
        declared.push(Declared {
            name: &c.name,
            unit,
            factor: c.factor,
            line: c.line,
        });
    }
    for name in units.into_iter().flat_map(BTreeMap::keys) {
        if !channels.iter().any(|c| &c.name == name) {
            notes.push(format!(
                "{}: a unit is given for `{name}`, which the file does not have",
                file.display()
            ));
        }
    }
    let map = with_standard_names(map, &channels);
    let columns = plan_columns(&declared, &map, file, channels_at, &mut notes)?;
    if data_lines.is_empty() {
        return Err(IoError::at_line(
            file,
            *data_at,
            "the `**MEASURDATA` section has no rows",
        ));
    }
    let scale = channels
        .iter()
        .map(|c| Scale {
            meas_offset: c.meas_offset,
            phys_offset: c.phys_offset,
        })
        .collect();
    let used = channels.iter().map(|c| map.contains_key(&c.name)).collect();
    let mut rows = Rows::new(columns, scale, used);
    let n = channels.len();
    for &(no, t) in data_lines {
        let count = t.split_whitespace().count();
        if count != n {
            return Err(IoError::at_line(
                file,
                no,
                format!(
                    "row has {count} numbers, expected {n} (one per channel of `**MEASURCHANNELS`, line {channels_at})"
                ),
            ));
        }
        rows.push(t.split_whitespace(), no, file)?;
    }
    let mut warnings = Vec::new();
    let (record, dropouts) = rows.finish(file, &mut notes, &mut warnings)?;
    Ok(Tydex {
        header,
        constants,
        channels,
        record,
        notes,
        warnings,
        dropouts,
    })
}

/// The caller's map with the standard names (module rule "Standard names") of
/// the roles it leaves open.
fn with_standard_names(map: &ChannelMap, channels: &[ChannelLine]) -> ChannelMap {
    let mut out = map.clone();
    let taken: BTreeSet<String> = map.values().map(|(ours, _)| ours.clone()).collect();
    for &(role, quantity, names) in STANDARD_NAMES {
        let Some(ours) = role.our_name() else {
            continue;
        };
        if taken.contains(ours) {
            continue;
        }
        let found = names.iter().find_map(|p| {
            channels
                .iter()
                .find(|c| matches(p, &c.name) && !map.contains_key(&c.name))
        });
        if let Some(c) = found {
            out.insert(c.name.clone(), (ours.to_string(), quantity));
        }
    }
    out
}

/// A number of a channel line: finite; the factor also non-zero.
fn channel_number(name: &str, what: &str, field: &str, nonzero: bool) -> Result<f64, String> {
    match field.parse::<f64>() {
        Ok(f) if f.is_finite() && (f != 0.0 || !nonzero) => Ok(f),
        _ => Err(format!(
            "channel `{name}`: {what} `{field}` is not a finite{} number; a channel line is \
             `NAME description UNIT FACTOR [MEASOFFSET PHYSOFFSET]`",
            if nonzero { " non-zero" } else { "" }
        )),
    }
}

/// The `**MEASURCHANNELS` lines (module rule).
fn declare_channels(
    lines: &[(usize, &str)],
    section_at: usize,
    file: &Path,
) -> Result<Vec<ChannelLine>, IoError> {
    if lines.is_empty() {
        return Err(IoError::at_line(
            file,
            section_at,
            "the `**MEASURCHANNELS` section declares no channel",
        ));
    }
    let column = unit_column(lines, &[1, 3]);
    let mut out: Vec<ChannelLine> = Vec::with_capacity(lines.len());
    for &(no, line) in lines {
        let err = |m: String| IoError::at_line(file, no, m);
        let f = fields(line);
        let name = f.first().map_or("", |x| x.text);
        let split = split_line(&f, column, &[1, 3]).ok_or_else(|| {
            err(if f.len() < 3 {
                "a channel line is `NAME description UNIT FACTOR`: fewer than 3 fields".into()
            } else {
                format!(
                    "channel `{name}`: the last field `{}` is not a factor (a finite non-zero \
                     number); a channel line is `NAME description UNIT FACTOR [MEASOFFSET PHYSOFFSET]`",
                    f[f.len() - 1].text
                )
            })
        })?;
        let numbers: Vec<&str> = f[split.numbers..].iter().map(|x| x.text).collect();
        let unit = split.unit.map(|u| f[u].text);
        if numbers.len() != 1 && numbers.len() != 3 {
            return Err(err(format!(
                "channel `{name}`: {} numbers after the unit{} (`{}`): a channel line ends with \
                 FACTOR, or with FACTOR MEASOFFSET PHYSOFFSET",
                numbers.len(),
                unit.map_or(String::new(), |u| format!(" `{u}`")),
                numbers.join(" ")
            )));
        }
        let factor = channel_number(name, "the factor", numbers[0], true).map_err(err)?;
        let (meas_offset, phys_offset) = if numbers.len() == 3 {
            (
                channel_number(name, "MEASOFFSET", numbers[1], false).map_err(err)?,
                channel_number(name, "PHYSOFFSET", numbers[2], false).map_err(err)?,
            )
        } else {
            (0.0, 0.0)
        };
        if let Some(d) = out.iter().find(|d| d.name == name) {
            return Err(err(format!(
                "channel `{name}` is declared twice (first at line {})",
                d.line
            )));
        }
        out.push(ChannelLine {
            name: name.to_string(),
            description: join(&f[1..split.unit.unwrap_or(split.numbers)]),
            unit: unit.map(str::to_string),
            factor,
            meas_offset,
            phys_offset,
            line: no,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "\
**HEADER
RELEASE   Release of TYDEX-Format    1.3
MEASID    run 7
**COMMENTS
free text, not read
**CONSTANTS
! name  description              unit  value
RE        Effective rolling radius  mm   301.5
**MEASURCHANNELS
TIME      Time                      s     1
FX        Longitudinal force        kN    0.001
SA        Slip angle                deg   1
**MEASURDATA
0.0   -1200   0.5
0.01  -1210   0.5
**END
anything
";

    #[test]
    fn reads_the_sections() {
        let map = ChannelMap::new();
        let t = parse(SAMPLE, Path::new("a.tdx"), &map).unwrap();
        assert_eq!(t.header["RELEASE"], "Release of TYDEX-Format    1.3");
        assert_eq!(t.constants[0].description, "Effective rolling radius");
        assert!((t.constant_si("RE", Quantity::Length).unwrap() - 0.3015).abs() < 1e-15);
        // FX is a standard name: read as F_x without a map
        assert_eq!(t.record.names(), ["time", "F_x"]);
        assert_eq!(t.record.channel("F_x").unwrap().values, [-1200.0, -1210.0]);
        assert_eq!(t.record.row_lines, [14, 15]);
        assert!(
            t.notes.iter().any(|n| n.contains("`SA` (deg) skipped")),
            "{:?}",
            t.notes
        );
        let e = t.record.channel("fz").unwrap_err().to_string();
        assert_eq!(e, "a.tdx: no channel `fz` (channels: TIME, FX)");
    }

    #[test]
    fn a_mapped_channel_with_an_unknown_unit_is_an_error() {
        let mut map = ChannelMap::new();
        map.insert("SA".into(), ("slip".into(), Quantity::Ratio));
        let e = parse(SAMPLE, Path::new("a.tdx"), &map)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("a.tdx:12: channel `SA` (mapped to `slip`): unknown ratio unit `deg`"),
            "{e}"
        );
    }

    /// A file with the given channel lines and data rows.
    fn file(channels: &[&str], rows: &[&str]) -> String {
        format!(
            "**HEADER\nRELEASE 1.3\n**MEASURCHANNELS\n{}\n**MEASURDATA\n{}\n**END\n",
            channels.join("\n"),
            rows.join("\n")
        )
    }

    #[test]
    fn standard_names_are_read_without_a_map_and_a_map_wins() {
        let text = file(
            &[
                "RUNTIME   Running time        s      1",
                "FXW       Long. force wheel   N      1",
                "FX        Long. force         kN     1",
                "FZW       Vertical force      N      1",
                "WHROTSPD  Wheel speed         rpm    1",
                "LONGVEL   Speed               km/h   1",
                "TC1       Thermocouple 1      degC   1",
            ],
            &["0 1 2 3 60 36 -5", "0.5 1 2 3 60 36 -5"],
        );
        let t = parse(&text, Path::new("s.tdx"), &ChannelMap::new()).unwrap();
        // FX outranks FXW (the table's order), which keeps its own name
        assert_eq!(
            t.record.names(),
            ["time", "FXW", "F_x", "F_z", "omega", "V", "TC1"]
        );
        assert_eq!(t.record.channel("F_x").unwrap().values, [2000.0, 2000.0]);
        // 60 rpm = 2π rad/s, 36 km/h = 10 m/s: exact to a rounding step
        let w = t.record.channel("omega").unwrap().values[0];
        assert!((w - 2.0 * std::f64::consts::PI).abs() < 1e-15, "{w}");
        assert!((t.record.channel("V").unwrap().values[0] - 10.0).abs() < 1e-14);
        // the caller's map wins: FXW mapped to F_x leaves FX under its name
        let mut map = ChannelMap::new();
        map.insert("FXW".into(), ("F_x".into(), Quantity::Force));
        let t = parse(&text, Path::new("s.tdx"), &map).unwrap();
        assert_eq!(t.record.channel("F_x").unwrap().values, [1.0, 1.0]);
        assert_eq!(t.record.channel("FX").unwrap().values, [2000.0, 2000.0]);
        assert_eq!(role_of("tc02"), Some((Role::Thermocouple, 0)));
        assert_eq!(role_of("TC"), None);
        assert_eq!(role_of("MEASTIME"), Some((Role::Time, 1)));
    }

    #[test]
    fn factor_and_offsets_give_the_physical_value() {
        // physical = (raw − MEASOFFSET)·FACTOR + PHYSOFFSET
        let text = file(
            &[
                "TIME   Time           s     1",
                "FZW    Vertical force N     2.5   100   -40",
                "FX     Long. force    kN    0.001",
            ],
            &["0 300 -1500", "1 1100 -1510"],
        );
        let t = parse(&text, Path::new("o.tdx"), &ChannelMap::new()).unwrap();
        // (300 − 100)·2.5 − 40 = 460; (1100 − 100)·2.5 − 40 = 2460
        assert_eq!(t.record.channel("F_z").unwrap().values, [460.0, 2460.0]);
        assert_eq!(t.channels[1].meas_offset, 100.0);
        assert_eq!(t.channels[1].phys_offset, -40.0);
        // two numbers after the unit: an error naming the line
        let bad = file(
            &["TIME   Time  s  1", "FZW    Vertical force N     2.5   100"],
            &["0 1"],
        );
        let e = parse(&bad, Path::new("o.tdx"), &ChannelMap::new())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("o.tdx:5: channel `FZW`: 2 numbers after the unit `N` (`2.5 100`)"),
            "{e}"
        );
    }

    #[test]
    fn a_blank_unit_field_is_found_by_its_column() {
        let text = file(
            &[
                "TIME      Time                      s        1",
                "FX        Longitudinal force        N        1",
                "SLIP      Longitudinal slip                  1",
                "CAMB      Camber angle              deg      1",
                "T3        Thermocouple 3                     1",
                "RAT       Ratio                     1        1",
            ],
            &["0 1 2 3 4 5", "1 1 2 3 4 5"],
        );
        let t = parse(&text, Path::new("b.tdx"), &ChannelMap::new()).unwrap();
        let units: Vec<Option<&str>> = t.channels.iter().map(|c| c.unit.as_deref()).collect();
        assert_eq!(
            units,
            [Some("s"), Some("N"), None, Some("deg"), None, Some("1")]
        );
        assert_eq!(t.channels[2].description, "Longitudinal slip");
        assert_eq!(t.channels[4].description, "Thermocouple 3");
        assert!(
            t.notes
                .iter()
                .any(|n| n.contains("`SLIP` skipped: it has no unit")),
            "{:?}",
            t.notes
        );
        // a unit from the caller for the blank field
        let mut map = ChannelMap::new();
        map.insert("T3".into(), ("T_1".into(), Quantity::Temperature));
        let e = parse(&text, Path::new("b.tdx"), &map)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "b.tdx:8: channel `T3` (mapped to `T_1`): no unit given");
        let units: BTreeMap<String, String> = [("T3".to_string(), "K".to_string())].into();
        let t = parse_with_units(&text, Path::new("b.tdx"), &map, Some(&units)).unwrap();
        assert!((t.record.channel("T_1").unwrap().values[0] + 269.15).abs() < 1e-12);
        // a unit from the caller for a channel that has its own is refused
        let units: BTreeMap<String, String> = [("FX".to_string(), "kN".to_string())].into();
        let e = parse_with_units(&text, Path::new("b.tdx"), &map, Some(&units))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "b.tdx:5: channel `FX`: the file gives the unit `N` and the recipe's units `kN`"
            ),
            "{e}"
        );
        // without a unit column (nothing aligned), the field before the factor is the unit
        let ragged = file(&["TIME Time s 1", "FX Long force kN 1"], &["0 1", "1 2"]);
        let t = parse(&ragged, Path::new("r.tdx"), &ChannelMap::new()).unwrap();
        assert_eq!(t.channels[1].unit.as_deref(), Some("kN"));
    }

    #[test]
    fn notavail_and_isolated_dropouts_are_dropped_and_counted() {
        let mut rows: Vec<String> = (0..200).map(|k| format!("{}  -1500  4000  7", k)).collect();
        rows[10] = "10  NOTAVAIL  4000  7".into();
        rows[50] = "50  -1500  nan  7".into();
        rows[70] = "70  -1500  4000  x".into(); // an unmapped, unused channel
        let refs: Vec<&str> = rows.iter().map(String::as_str).collect();
        let channels = [
            "TIME   Time   s   1",
            "FX     Fx     N   1",
            "FZW    Fz     N   1",
            "AUX    Aux    N   1",
        ];
        let text = file(&channels, &refs);
        let t = parse(&text, Path::new("d.tdx"), &ChannelMap::new()).unwrap();
        // two samples dropped whole (each ≤ 1 % of 200); AUX is skipped instead
        assert_eq!(t.record.len(), 198);
        assert_eq!(t.record.names(), ["time", "F_x", "F_z"]);
        assert_eq!(t.dropouts, [("FX".into(), 1), ("FZW".into(), 1)]);
        assert!(
            t.warnings[0].starts_with("warning: d.tdx: 2 of 200 samples dropped")
                && t.warnings[0].contains("`FX` 1 (line 19)"),
            "{:?}",
            t.warnings
        );
        assert!(
            t.notes.iter().any(|n| n.contains("`AUX` skipped")),
            "{:?}",
            t.notes
        );
        // three in one channel: 1.5 % > 1 %
        let mut more = rows.clone();
        more[20] = "20  NOTAVAIL  4000  7".into();
        more[30] = "30  NOTAVAIL  4000  7".into();
        let refs: Vec<&str> = more.iter().map(String::as_str).collect();
        let e = parse(
            &file(&channels, &refs),
            Path::new("d.tdx"),
            &ChannelMap::new(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with(
                "d.tdx:19: column 2 (`FX`): `NOTAVAIL` is not a number; 3 of the channel's 200"
            ),
            "{e}"
        );
        // two consecutive
        let mut gap = rows.clone();
        gap[11] = "11  NOTAVAIL  4000  7".into();
        let refs: Vec<&str> = gap.iter().map(String::as_str).collect();
        let e = parse(
            &file(&channels, &refs),
            Path::new("d.tdx"),
            &ChannelMap::new(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("d.tdx:20: column 2 (`FX`)") && e.contains("two consecutive"),
            "{e}"
        );
        // the time channel may not miss one
        let mut t_gap = rows.clone();
        t_gap[5] = "NOTAVAIL  -1500  4000  7".into();
        let refs: Vec<&str> = t_gap.iter().map(String::as_str).collect();
        let e = parse(
            &file(&channels, &refs),
            Path::new("d.tdx"),
            &ChannelMap::new(),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with(
                "d.tdx:14: column 1 (`TIME`): `NOTAVAIL` is not a number: the time channel"
            ),
            "{e}"
        );
    }

    #[test]
    fn constants_fill_and_cross_check_a_recipe() {
        let text = "**CONSTANTS\n\
                    INFLPRES  Inflation pressure   bar    1.93\n\
                    RE        Rolling radius       in     11.811\n\
                    NOTE      A note                      7\n\
                    **MEASURCHANNELS\nTIME Time s 1\n**MEASURDATA\n0\n";
        let dir = std::env::temp_dir().join(format!("atiim-tydex-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("c.tdx");
        std::fs::write(&p, text).unwrap();
        let d = declarations(&p).unwrap();
        assert_eq!(d.constants[2].unit, "");
        assert_eq!(d.constants[2].description, "A note");
        let inflation = value_for(Some(&d), Role::Inflation, None).unwrap().unwrap();
        assert!((inflation - 193e3).abs() < 1e-9, "{inflation}");
        // 11.811 in = 0.29999… m
        let r = value_for(Some(&d), Role::RollingRadius, None)
            .unwrap()
            .unwrap();
        assert!((r - 0.2999994).abs() < 1e-9, "{r}");
        // within 1 %: the recipe's value; beyond: an error naming both
        assert_eq!(
            value_for(
                Some(&d),
                Role::Inflation,
                Some((194e3, "inflation_kPa = 194"))
            ),
            Ok(Some(194e3))
        );
        let e = value_for(
            Some(&d),
            Role::Inflation,
            Some((210e3, "inflation_kPa = 210")),
        )
        .unwrap_err();
        assert!(
            e.starts_with(&format!(
                "inflation_kPa = 210 disagrees with the record's constant `INFLPRES` = 1.93 bar ({}:2): 8.81 % apart",
                p.display()
            )),
            "{e}"
        );
        assert_eq!(value_for(None, Role::Inflation, None), Ok(None));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn latin1_is_read_with_a_warning() {
        let mut bytes =
            b"**MEASURCHANNELS\nTIME Time s 1\nTC1 Tread 1 \xb0C 1\n**MEASURDATA\n0 -5\n1 -5\n"
                .to_vec();
        bytes.extend_from_slice(b"**END\n");
        let dir = std::env::temp_dir().join(format!("atiim-tydex-l1-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("l.tdx");
        std::fs::write(&p, &bytes).unwrap();
        let t = read(&p, &ChannelMap::new()).unwrap();
        assert_eq!(t.channels[1].unit.as_deref(), Some("°C"));
        assert_eq!(t.record.channel("TC1").unwrap().values, [-5.0, -5.0]);
        assert!(
            t.warnings[0].starts_with(&format!(
                "warning: {}:3: not UTF-8 (byte 0xb0): read as Latin-1",
                p.display()
            )),
            "{:?}",
            t.warnings
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
