//! TYDEX rig records (`.tdx`), the subset a force/speed log uses (docs/formats.md
//! "Raw rig records", "TYDEX").
//!
//! A file is sections, each opened by a line `**NAME`: `**HEADER`, `**COMMENTS`,
//! `**CONSTANTS`, `**MEASURCHANNELS`, `**MEASURDATA`, and `**END`, after which
//! nothing is read. Lines starting with `!` or `$` are comments and blank lines are
//! skipped, in every section; `**COMMENTS` is free text, not read. Another `**`
//! section is skipped with a note.
//!
//! - `**HEADER`: `NAME rest-of-line`, kept as text (a repeated name: the last).
//! - `**CONSTANTS`: `NAME description… UNIT VALUE`, split at whitespace: the first
//!   field is the name, the last the value, the one before it the unit, the rest
//!   the description (which may hold spaces). Kept as written.
//! - `**MEASURCHANNELS`: `NAME description… UNIT FACTOR`, split the same way; the
//!   numbers recorded for the channel times FACTOR are in UNIT.
//! - `**MEASURDATA`: one row per sample of whitespace-separated numbers, one per
//!   channel in `**MEASURCHANNELS` order.
//!
//! Each channel is converted to the workbench's unit of its quantity: the quantity
//! comes from the caller's channel map (file name → our name, quantity), since
//! writers name channels their own way; an unmapped channel is kept under its file
//! name when its unit names one quantity, else skipped with a note. Refused with
//! file and line: a missing `**MEASURCHANNELS` or `**MEASURDATA` (at the file's
//! last line), an empty data section, an unknown unit of a mapped channel, a row
//! with too few or too many numbers, a field that is not a finite number, no time
//! channel, time not strictly increasing.

use super::{plan_columns, ChannelMap, Declared, Quantity, Record};
use crate::io::{read_text, IoError};
use std::collections::BTreeMap;
use std::path::Path;

/// A line of `**CONSTANTS`, as written.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub description: String,
    pub unit: String,
    pub value: String,
    pub line: usize,
}

/// A parsed TYDEX file.
#[derive(Debug, Clone, PartialEq)]
pub struct Tydex {
    /// `**HEADER` lines: name → the rest of the line
    pub header: BTreeMap<String, String>,
    pub constants: Vec<Constant>,
    pub record: Record,
    /// channels skipped, map names not in the file, sections not read
    pub notes: Vec<String>,
}

impl Tydex {
    /// The constant `name` as a number in the workbench's unit of `quantity`. Err
    /// names the constant, and its line when it is there but not a number in a
    /// known unit.
    pub fn constant_si(&self, name: &str, quantity: Quantity) -> Result<f64, IoError> {
        let file = &self.record.file;
        let c = self
            .constants
            .iter()
            .find(|c| c.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.constants.iter().map(|c| c.name.as_str()).collect();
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
}

/// Reads and parses a TYDEX file.
pub fn read(path: &Path, map: &ChannelMap) -> Result<Tydex, IoError> {
    parse(&read_text(path)?, path, map)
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

/// The lines of each section (comments and blank lines dropped), with their numbers.
#[derive(Default)]
struct Sections<'t> {
    header: Vec<(usize, &'t str)>,
    constants: Vec<(usize, &'t str)>,
    /// the `**MEASURCHANNELS` line and its lines
    channels: Option<(usize, Vec<(usize, &'t str)>)>,
    /// the `**MEASURDATA` line and its lines
    data: Option<(usize, Vec<(usize, &'t str)>)>,
}

fn split_sections<'t>(
    text: &'t str,
    file: &Path,
    notes: &mut Vec<String>,
) -> Result<Sections<'t>, IoError> {
    let mut s = Sections::default();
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
            Section::Constants => s.constants.push((no, t)),
            Section::Channels => s.channels.as_mut().map_or((), |c| c.1.push((no, t))),
            Section::Data => s.data.as_mut().map_or((), |d| d.1.push((no, t))),
            Section::Comments | Section::Other => {}
        }
    }
    Ok(s)
}

/// A `NAME description… UNIT LAST` line: (name, description, unit, last).
fn name_unit_last(t: &str) -> Option<(&str, String, &str, &str)> {
    let fields: Vec<&str> = t.split_whitespace().collect();
    if fields.len() < 3 {
        return None;
    }
    let k = fields.len();
    Some((
        fields[0],
        fields[1..k - 2].join(" "),
        fields[k - 2],
        fields[k - 1],
    ))
}

/// Parses a TYDEX file's text; `file` names it in errors.
pub fn parse(text: &str, file: &Path, map: &ChannelMap) -> Result<Tydex, IoError> {
    let mut notes = Vec::new();
    let sections = split_sections(text, file, &mut notes)?;
    let last_line = text.lines().count().max(1);
    let missing = |name: &str| {
        IoError::at_line(
            file,
            last_line,
            format!("no `**{name}` section (the file ends here)"),
        )
    };
    let (channels_at, channel_lines) =
        sections.channels.ok_or_else(|| missing("MEASURCHANNELS"))?;
    let (data_at, data_lines) = sections.data.ok_or_else(|| missing("MEASURDATA"))?;
    let header = sections
        .header
        .iter()
        .map(|&(_, t)| {
            let (k, v) = t.split_once(char::is_whitespace).unwrap_or((t, ""));
            (k.to_string(), v.trim().to_string())
        })
        .collect();
    let mut constants = Vec::with_capacity(sections.constants.len());
    for &(no, t) in &sections.constants {
        let (name, description, unit, value) = name_unit_last(t).ok_or_else(|| {
            IoError::at_line(
                file,
                no,
                "a constant line is `NAME description UNIT VALUE`: fewer than 3 fields",
            )
        })?;
        constants.push(Constant {
            name: name.to_string(),
            description,
            unit: unit.to_string(),
            value: value.to_string(),
            line: no,
        });
    }
    let declared = declare_channels(&channel_lines, channels_at, file)?;
    let mut columns = plan_columns(&declared, map, file, channels_at, &mut notes)?;
    if data_lines.is_empty() {
        return Err(IoError::at_line(
            file,
            data_at,
            "the `**MEASURDATA` section has no rows",
        ));
    }
    let n = declared.len();
    for &(no, t) in &data_lines {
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
        columns.push(t.split_whitespace(), no, file)?;
    }
    Ok(Tydex {
        header,
        constants,
        record: columns.finish(file)?,
        notes,
    })
}

/// The `**MEASURCHANNELS` lines as columns: name, unit, factor (a finite non-zero
/// number).
fn declare_channels<'t>(
    lines: &[(usize, &'t str)],
    section_at: usize,
    file: &Path,
) -> Result<Vec<Declared<'t>>, IoError> {
    if lines.is_empty() {
        return Err(IoError::at_line(
            file,
            section_at,
            "the `**MEASURCHANNELS` section declares no channel",
        ));
    }
    let mut out = Vec::with_capacity(lines.len());
    for &(no, t) in lines {
        let err = |m: String| IoError::at_line(file, no, m);
        let (name, _, unit, factor) = name_unit_last(t).ok_or_else(|| {
            err("a channel line is `NAME description UNIT FACTOR`: fewer than 3 fields".into())
        })?;
        let factor = match factor.parse::<f64>() {
            Ok(f) if f.is_finite() && f != 0.0 => f,
            _ => {
                return Err(err(format!(
                "channel `{name}`: the last field `{factor}` is not a factor (a finite non-zero \
                     number); a channel line is `NAME description UNIT FACTOR`"
            )))
            }
        };
        if let Some(d) = out.iter().find(|d: &&Declared| d.name == name) {
            return Err(err(format!(
                "channel `{name}` is declared twice (first at line {})",
                d.line
            )));
        }
        out.push(Declared {
            name,
            unit: Some(unit),
            factor,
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
        assert_eq!(t.record.names(), ["time", "FX"]);
        assert_eq!(t.record.channel("FX").unwrap().values, [-1200.0, -1210.0]);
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
}
