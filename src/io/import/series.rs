//! Delimited time series (a rig's CSV or text export) (docs/formats.md "Raw rig
//! records", "Delimited time series").
//!
//! The first line that is neither blank nor a comment (`#` first) is the header:
//! one channel name per column. The delimiter is found on it: tab, semicolon or
//! comma, whichever it holds most often (a tie goes in that order); a header with
//! none is refused. Comma-separated lines are split as `crate::io::csv` does
//! (double quotes allowed); tab- and semicolon-separated fields are trimmed and one
//! pair of enclosing double quotes dropped. Units come from the next such line when
//! the caller says so ([`Units::Row`]), else from the caller ([`Units::Given`]).
//! Every further line is a row of numbers, one per column, with a decimal point: a
//! decimal comma (`1,5`, usual with `;`) is refused with a hint. One empty field
//! after a trailing delimiter is ignored, in every line.
//!
//! Channels are mapped and converted as in [`super::tydex`]; refused with file and
//! line: a row with too few or too many fields (naming the expected count and the
//! delimiter), a field that is not a number (naming line and column), no time
//! channel, time not strictly increasing, no data row.

use super::{plan_columns, ChannelMap, Declared, Record};
use crate::io::{csv::split_line, read_text, IoError};
use std::collections::BTreeMap;
use std::path::Path;

/// Where the units of the columns are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Units<'a> {
    /// the line after the header: one unit per column
    Row,
    /// given by the caller: the file's column name → its unit (a column without one
    /// is skipped unless it is mapped, which is an error)
    Given(&'a BTreeMap<String, String>),
}

/// A parsed time series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub record: Record,
    /// the delimiter found on the header: `,`, `;` or `\t`
    pub delimiter: char,
    /// channels skipped, names of the maps not in the file
    pub notes: Vec<String>,
}

/// Reads and parses a delimited time series.
pub fn read(path: &Path, map: &ChannelMap, units: Units) -> Result<Series, IoError> {
    parse(&read_text(path)?, path, map, units)
}

/// The name of a delimiter in messages.
pub fn delimiter_name(d: char) -> &'static str {
    match d {
        '\t' => "tab",
        ';' => "semicolon",
        _ => "comma",
    }
}

/// The delimiter of a header line, if it holds one.
fn detect_delimiter(header: &str) -> Option<char> {
    let count = |c: char| header.matches(c).count();
    ['\t', ';', ',']
        .into_iter()
        .map(|c| (c, count(c)))
        .filter(|&(_, k)| k > 0)
        .fold(None, |best: Option<(char, usize)>, (c, k)| match best {
            Some((_, b)) if b >= k => best,
            _ => Some((c, k)),
        })
        .map(|(c, _)| c)
}

/// A line's fields; one empty field after a trailing delimiter dropped.
fn split(line: &str, d: char) -> Result<Vec<String>, String> {
    let mut fields = if d == ',' {
        split_line(line)?
    } else {
        line.split(d)
            .map(|f| {
                let f = f.trim();
                f.strip_prefix('"')
                    .and_then(|x| x.strip_suffix('"'))
                    .unwrap_or(f)
                    .to_string()
            })
            .collect()
    };
    if fields.len() > 1 && fields.last().is_some_and(String::is_empty) {
        fields.pop();
    }
    Ok(fields)
}

/// Parses a delimited time series' text; `file` names it in errors.
pub fn parse(text: &str, file: &Path, map: &ChannelMap, units: Units) -> Result<Series, IoError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
    let last_line = text.lines().count().max(1);
    let Some((header_at, header_line)) = lines.next() else {
        return Err(IoError::at_line(
            file,
            last_line,
            "no header line (channel names) and no data",
        ));
    };
    let delimiter = detect_delimiter(header_line).ok_or_else(|| {
        IoError::at_line(
            file,
            header_at,
            "the header has one column: no tab, semicolon or comma separates channel names",
        )
    })?;
    let dname = delimiter_name(delimiter);
    let split_at = |no: usize, line: &str| {
        split(line, delimiter)
            .map_err(|m| IoError::at_line(file, no, format!("{m} ({dname}-separated)")))
    };
    let names = split_at(header_at, header_line)?;
    for (c, name) in names.iter().enumerate() {
        if name.is_empty() {
            return Err(IoError::at_line(
                file,
                header_at,
                format!("column {} of the header has no name", c + 1),
            ));
        }
        if let Some(k) = names[..c].iter().position(|x| x == name) {
            return Err(IoError::at_line(
                file,
                header_at,
                format!("columns {} and {} are both called `{name}`", k + 1, c + 1),
            ));
        }
    }
    let n = names.len();
    let mut notes = Vec::new();
    let (unit_cells, units_at): (Vec<Option<String>>, usize) = match units {
        Units::Row => {
            let Some((no, line)) = lines.next() else {
                return Err(IoError::at_line(
                    file,
                    last_line,
                    "no units line after the header (the file ends)",
                ));
            };
            let cells = split_at(no, line)?;
            if cells.len() != n {
                return Err(IoError::at_line(
                    file,
                    no,
                    format!(
                        "units line has {} fields, expected {n} (one per column of the header; delimiter: {dname})",
                        cells.len()
                    ),
                ));
            }
            (
                cells
                    .into_iter()
                    .map(|u| (!u.is_empty()).then_some(u))
                    .collect(),
                no,
            )
        }
        Units::Given(given) => {
            for name in given.keys() {
                if !names.contains(name) {
                    notes.push(format!(
                        "{}: a unit is given for `{name}`, which the file does not have",
                        file.display()
                    ));
                }
            }
            (
                names.iter().map(|name| given.get(name).cloned()).collect(),
                header_at,
            )
        }
    };
    let declared: Vec<Declared> = names
        .iter()
        .zip(&unit_cells)
        .map(|(name, unit)| Declared {
            name,
            unit: unit.as_deref(),
            factor: 1.0,
            line: units_at,
        })
        .collect();
    let mut columns = plan_columns(&declared, map, file, header_at, &mut notes)?;
    for (no, line) in lines {
        let fields = split_at(no, line)?;
        if fields.len() != n {
            return Err(IoError::at_line(
                file,
                no,
                format!(
                    "row has {} fields, expected {n} (the header's columns; delimiter: {dname})",
                    fields.len()
                ),
            ));
        }
        columns.push(fields.iter().map(String::as_str), no, file)?;
    }
    if columns.row_lines.is_empty() {
        return Err(IoError::at_line(
            file,
            last_line,
            "no data row after the header",
        ));
    }
    Ok(Series {
        record: columns.finish(file)?,
        delimiter,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::import::Quantity;

    #[test]
    fn detects_delimiters_and_reads_units_rows() {
        assert_eq!(detect_delimiter("a;b;c"), Some(';'));
        assert_eq!(detect_delimiter("a\tb,c"), Some('\t'));
        assert_eq!(detect_delimiter("a,b;c"), Some(';'));
        assert_eq!(detect_delimiter("abc"), None);
        let text = "# rig 3\ntime;Fx;note\ns;kN;-\n0;1.5;0\n\n0.1;1.25;1;\n";
        let s = parse(text, Path::new("r.csv"), &ChannelMap::new(), Units::Row).unwrap();
        assert_eq!(s.delimiter, ';');
        assert_eq!(s.record.names(), ["time", "Fx", "note"]);
        assert_eq!(s.record.channel("Fx").unwrap().values, [1500.0, 1250.0]);
        assert_eq!(s.record.row_lines, [4, 6]);
    }

    #[test]
    fn units_given_by_the_caller() {
        let text = "\"t\",\"v\",\"w\"\n0,36,1\n1,72,2\n";
        let units: BTreeMap<String, String> = [("t", "ms"), ("v", "km/h")]
            .map(|(a, b)| (a.into(), b.into()))
            .into();
        let mut map = ChannelMap::new();
        map.insert("v".into(), ("speed".into(), Quantity::Speed));
        let s = parse(text, Path::new("g.csv"), &map, Units::Given(&units)).unwrap();
        assert_eq!(s.record.names(), ["time", "speed"]);
        assert_eq!(s.record.time().unwrap().values, [0.0, 0.001]);
        assert!(
            s.notes[0].contains("`w` skipped: it has no unit"),
            "{:?}",
            s.notes
        );
        map.insert("w".into(), ("omega".into(), Quantity::AngularSpeed));
        let e = parse(text, Path::new("g.csv"), &map, Units::Given(&units)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "g.csv:1: channel `w` (mapped to `omega`): no unit given"
        );
    }
}
