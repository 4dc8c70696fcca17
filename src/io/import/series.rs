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
//! delimiter), a decimal comma, no time channel, time not strictly increasing, no
//! data row, and dropouts beyond the rule below.
//!
//! Shared with the TYDEX reader (docs/formats.md "Raw rig records", "Encoding",
//! "Dropouts"):
//!
//! - **Encoding** ([`read_record_text`]): a record is UTF-8 (a leading byte-order
//!   mark dropped); a file that is not valid UTF-8 is decoded as Latin-1 (ISO
//!   8859-1, one byte one character, so `°C` written with byte 0xB0 reads as
//!   `°C`), with a warning naming the file and the line of the first such byte.
//! - **Dropouts** ([`Rows`]): a field of a kept channel that is not a finite
//!   number — `NOTAVAIL`, `NaN`, an empty field, any other text — is a dropout,
//!   not an error. A sample (row) with a dropout in a channel the caller maps (or a
//!   TYDEX standard name) is dropped whole, so every channel keeps the same
//!   samples; the count per channel reaches the caller's warnings. Refused, naming
//!   the file, the line and the file's channel name: a dropout in the time channel
//!   (the sample cannot be placed); more than [`MAX_DROPOUT_FRACTION`] (1 %) of
//!   the record's samples missing in one channel; two consecutive samples missing
//!   in one channel (a gap, not an isolated dropout). A channel kept without being
//!   mapped (nothing uses it) that has a dropout is skipped whole, with a note. A
//!   decimal comma stays an error (it is the whole file's format, not a dropout),
//!   and the fields of skipped channels are not read. The steady window and the
//!   σ of the mean (its autocorrelation) then see the remaining samples as
//!   consecutive, without a correction: with isolated dropouts in ≤ 1 % of the
//!   samples a lag is off by one sample in ≤ 1 % of the places.

use super::{clip, plan_columns, ChannelMap, Columns, Declared, Record, TIME};
use crate::io::{csv::split_line, IoError};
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
    /// each `warning: FILE…` line: read as Latin-1, samples dropped for dropouts
    pub warnings: Vec<String>,
    /// per channel (the file's name) the samples missing in it, in file order
    pub dropouts: Vec<(String, usize)>,
}

impl Series {
    /// The warnings, then the notes: what a caller prints, each a line.
    pub fn messages(&self) -> Vec<String> {
        self.warnings.iter().chain(&self.notes).cloned().collect()
    }
}

/// Reads and parses a delimited time series (UTF-8, else Latin-1 with a warning).
pub fn read(path: &Path, map: &ChannelMap, units: Units) -> Result<Series, IoError> {
    let (text, latin1) = read_record_text(path)?;
    let mut s = parse(&text, path, map, units)?;
    s.warnings.splice(0..0, latin1);
    Ok(s)
}

/// Whether a reader's message is a warning (it starts `warning: `), not a note.
pub fn is_warning(message: &str) -> bool {
    message.starts_with("warning: ")
}

/// A record file's text (module rule "Encoding"): UTF-8 with a leading byte-order
/// mark dropped, else Latin-1 with a warning naming the file and the line of the
/// first byte that is not UTF-8.
pub fn read_record_text(path: &Path) -> Result<(String, Option<String>), IoError> {
    let bytes = crate::io::read_bytes(path)?;
    match String::from_utf8(bytes) {
        Ok(text) => Ok((
            text.strip_prefix('\u{feff}')
                .map_or_else(|| text.clone(), str::to_string),
            None,
        )),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let bytes = e.into_bytes();
            let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
            let b = bytes[at];
            let text: String = bytes.iter().map(|&b| char::from(b)).collect();
            let warning = format!(
                "warning: {}:{line}: not UTF-8 (byte 0x{b:02x}): read as Latin-1 (ISO 8859-1), \
                 where that byte is `{}`; save the file as UTF-8 if it is in another encoding",
                path.display(),
                char::from(b)
            );
            Ok((text, Some(warning)))
        }
    }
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
/// A units row in a file whose units the recipe gives (`cells`, the first line
/// after the header, of `n` columns, holding no number): said as such, not as the
/// first data line failing to read.
fn refuse_units_row(file: &Path, no: usize, cells: &[String], n: usize) -> Result<(), IoError> {
    let numbers = cells
        .iter()
        .filter(|c| c.trim().parse::<f64>().is_ok())
        .count();
    if cells.len() != n || numbers > 0 {
        return Ok(());
    }
    let shown: Vec<&str> = cells.iter().take(4).map(String::as_str).collect();
    Err(IoError::at_line(
        file,
        no,
        format!(
            "this line holds no number ({}{}) and reads as a units row, but the recipe gives the units (`units`): remove the recipe's `units` to read the file's own row, or remove the row from the file",
            shown.join(", "),
            if cells.len() > 4 { ", …" } else { "" }
        ),
    ))
}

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
            if let Some((no, line)) = lines.clone().next() {
                refuse_units_row(file, no, &split_at(no, line)?, n)?;
            }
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
    let columns = plan_columns(&declared, map, file, header_at, &mut notes)?;
    let used: Vec<bool> = names.iter().map(|n| map.contains_key(n)).collect();
    let mut columns = Rows::new(columns, vec![Scale::ONE; n], used);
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
    if columns.is_empty() {
        return Err(IoError::at_line(
            file,
            last_line,
            "no data row after the header",
        ));
    }
    let mut warnings = Vec::new();
    let (record, dropouts) = columns.finish(file, &mut notes, &mut warnings)?;
    Ok(Series {
        record,
        delimiter,
        notes,
        warnings,
        dropouts,
    })
}

/// The most of a record's samples one used channel may miss (module rule
/// "Dropouts"): 1 %.
pub const MAX_DROPOUT_FRACTION: f64 = 0.01;

/// The offsets of a column: its numbers `raw` are
/// (raw − `meas_offset`)·FACTOR + `phys_offset` in its unit (TYDEX's MEASOFFSET
/// and PHYSOFFSET, the FACTOR being the column's declared factor; 0 and 0 for a
/// delimited file).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Scale {
    pub meas_offset: f64,
    pub phys_offset: f64,
}

impl Scale {
    pub const ONE: Scale = Scale {
        meas_offset: 0.0,
        phys_offset: 0.0,
    };

    fn apply(&self, raw: f64, factor: f64) -> f64 {
        (raw - self.meas_offset) * factor + self.phys_offset
    }
}

/// Whether a field is a number with a decimal comma (`1,5`).
fn decimal_comma(field: &str) -> bool {
    field.contains(',') && field.replacen(',', ".", 1).parse::<f64>().is_ok()
}

/// Data rows on their way to a [`Record`], with their dropouts (module rule
/// "Dropouts").
pub(super) struct Rows {
    columns: Columns,
    scale: Vec<Scale>,
    /// the column is one the caller uses (mapped): its dropouts drop samples
    used: Vec<bool>,
    /// the time column
    time: usize,
    /// per column, per row: the value in SI, None for a dropout
    cells: Vec<Vec<Option<f64>>>,
    /// per column: (row, the field as written) of each dropout
    missing: Vec<Vec<(usize, String)>>,
    lines: Vec<usize>,
}

impl Rows {
    /// `columns` as planned, each column's scale and whether it is used.
    pub(super) fn new(columns: Columns, scale: Vec<Scale>, used: Vec<bool>) -> Rows {
        let n = columns.kept.len();
        let time = columns
            .kept
            .iter()
            .position(|k| k.as_ref().is_some_and(|k| k.name == TIME))
            .unwrap_or(0);
        Rows {
            columns,
            scale,
            used,
            time,
            cells: vec![Vec::new(); n],
            missing: vec![Vec::new(); n],
            lines: Vec::new(),
        }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.lines.is_empty()
    }

    /// One data row at `line`, already checked to have one field per column.
    pub(super) fn push<'f>(
        &mut self,
        fields: impl Iterator<Item = &'f str>,
        line: usize,
        file: &Path,
    ) -> Result<(), IoError> {
        let row = self.lines.len();
        for (c, field) in fields.enumerate() {
            let Some(k) = &self.columns.kept[c] else {
                continue;
            };
            let at = |m: String| {
                IoError::at_line(
                    file,
                    line,
                    format!("column {} (`{}`): {m}", c + 1, self.columns.names[c]),
                )
            };
            match super::number(field) {
                Ok(x) => self.cells[c].push(Some(
                    k.conversion.apply(self.scale[c].apply(x, k.factor)),
                )),
                Err(m) if decimal_comma(field) => return Err(at(m)),
                Err(m) if c == self.time => {
                    return Err(at(format!(
                        "{m}: the time channel may not miss a sample (a sample without its time cannot be placed)"
                    )))
                }
                Err(_) => {
                    self.cells[c].push(None);
                    self.missing[c].push((row, field.to_string()));
                }
            }
        }
        self.lines.push(line);
        Ok(())
    }

    /// The record, after the dropout rule (module doc), and the dropouts per
    /// channel (the file's names).
    pub(super) fn finish(
        mut self,
        file: &Path,
        notes: &mut Vec<String>,
        warnings: &mut Vec<String>,
    ) -> Result<(Record, Vec<(String, usize)>), IoError> {
        let n = self.lines.len();
        let mut counts = Vec::new();
        for c in 0..self.missing.len() {
            let missing = &self.missing[c];
            let Some((first_row, first_field)) = missing.first() else {
                continue;
            };
            let name = &self.columns.names[c];
            let shown = |f: &str| {
                if f.is_empty() {
                    "an empty field".to_string()
                } else {
                    format!("`{}`", clip(f))
                }
            };
            if !self.used[c] {
                notes.push(format!(
                    "{}:{}: channel `{name}` skipped: {} of its {n} samples are not numbers (first {}) \
                     and nothing maps it; map it to keep it (its dropouts then drop their samples)",
                    file.display(),
                    self.lines[*first_row],
                    missing.len(),
                    shown(first_field)
                ));
                self.columns.kept[c] = None;
                continue;
            }
            let k = missing.len();
            if k as f64 > MAX_DROPOUT_FRACTION * n as f64 {
                return Err(IoError::at_line(
                    file,
                    self.lines[*first_row],
                    format!(
                        "column {} (`{name}`): {} is not a number; {k} of the channel's {n} samples are \
                         missing (NOTAVAIL, empty or not a number), more than the {} % dropped as \
                         isolated dropouts",
                        c + 1,
                        shown(first_field),
                        MAX_DROPOUT_FRACTION * 100.0
                    ),
                ));
            }
            if let Some(w) = missing.windows(2).find(|w| w[1].0 == w[0].0 + 1) {
                return Err(IoError::at_line(
                    file,
                    self.lines[w[1].0],
                    format!(
                        "column {} (`{name}`): {} here and {} at line {} are two consecutive samples \
                         missing: a gap, not an isolated dropout (only single samples are dropped)",
                        c + 1,
                        shown(&w[1].1),
                        shown(&w[0].1),
                        self.lines[w[0].0]
                    ),
                ));
            }
            counts.push((c, k));
        }
        let keep: Vec<bool> = (0..n)
            .map(|i| {
                !self
                    .cells
                    .iter()
                    .zip(&self.columns.kept)
                    .any(|(col, k)| k.is_some() && col.get(i).is_some_and(Option::is_none))
            })
            .collect();
        let dropped = keep.iter().filter(|&&k| !k).count();
        if dropped > 0 {
            let per: Vec<String> = counts
                .iter()
                .map(|&(c, k)| {
                    let lines: Vec<String> = self.missing[c]
                        .iter()
                        .take(5)
                        .map(|(r, _)| self.lines[*r].to_string())
                        .collect();
                    let more = if k > 5 { ", …" } else { "" };
                    format!(
                        "`{}` {k} (line{} {}{more})",
                        self.columns.names[c],
                        if k == 1 { "" } else { "s" },
                        lines.join(", ")
                    )
                })
                .collect();
            warnings.push(format!(
                "warning: {}: {dropped} of {n} samples dropped for dropouts (NOTAVAIL, empty or not a number): {}",
                file.display(),
                per.join(", ")
            ));
        }
        for (c, cells) in self.cells.iter().enumerate() {
            if self.columns.kept[c].is_some() {
                self.columns.values[c] = cells
                    .iter()
                    .zip(&keep)
                    .filter(|(_, &k)| k)
                    .filter_map(|(v, _)| *v)
                    .collect();
            }
        }
        self.columns.row_lines = self
            .lines
            .iter()
            .zip(&keep)
            .filter(|(_, &k)| k)
            .map(|(l, _)| *l)
            .collect();
        let counts = counts
            .into_iter()
            .map(|(c, k)| (self.columns.names[c].clone(), k))
            .collect();
        Ok((self.columns.finish(file)?, counts))
    }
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
    fn a_units_row_beside_given_units_is_named_as_such() {
        // issue 31: the row was read as data ("not a number" at a units cell)
        let text = "t,v\ns,km/h\n0,36\n1,36\n";
        let units: BTreeMap<String, String> = [("t", "s"), ("v", "km/h")]
            .map(|(a, b)| (a.into(), b.into()))
            .into();
        let mut map = ChannelMap::new();
        map.insert("v".into(), ("speed".into(), Quantity::Speed));
        let e = parse(text, Path::new("g.csv"), &map, Units::Given(&units)).unwrap_err();
        assert_eq!(e.line(), Some(2));
        assert!(
            e.to_string()
                .contains("reads as a units row, but the recipe gives the units"),
            "{e}"
        );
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

    #[test]
    fn empty_and_nan_fields_are_dropouts() {
        let text = |bad: &[usize]| {
            let mut text = String::from("t;Fx;Fz\ns;N;N\n");
            for k in 0..250 {
                let fx = match k {
                    _ if !bad.contains(&k) => "-1500",
                    40 => "",
                    _ => "NaN",
                };
                let fz = if k == 7 { "n/a" } else { "4000" };
                text.push_str(&format!("{};{fx};{fz}\n", k as f64 / 10.0));
            }
            text
        };
        let mut map = ChannelMap::new();
        map.insert("Fx".into(), ("F_x".into(), Quantity::Force));
        // 2 of 250 samples (0.8 % ≤ 1 %): dropped; the unmapped Fz is skipped instead
        let s = parse(&text(&[40, 90]), Path::new("d.csv"), &map, Units::Row).unwrap();
        assert_eq!(s.record.len(), 248);
        assert_eq!(s.record.names(), ["time", "F_x"]);
        assert_eq!(s.dropouts, [("Fx".to_string(), 2)]);
        assert!(
            s.warnings[0] == "warning: d.csv: 2 of 250 samples dropped for dropouts (NOTAVAIL, empty or not a number): `Fx` 2 (lines 43, 93)",
            "{:?}",
            s.warnings
        );
        assert!(
            s.notes
                .iter()
                .any(|n| n.starts_with("d.csv:10: channel `Fz` skipped")),
            "{:?}",
            s.notes
        );
        // 3 of 250 = 1.2 %: refused, naming the file, the line and the channel
        let e = parse(&text(&[40, 90, 140]), Path::new("d.csv"), &map, Units::Row)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("d.csv:43: column 2 (`Fx`): an empty field is not a number; 3 of the channel's 250 samples are missing"),
            "{e}"
        );
    }

    #[test]
    fn a_latin1_series_is_read_with_a_warning() {
        let dir = std::env::temp_dir().join(format!("atiim-series-l1-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("l.csv");
        std::fs::write(&p, b"time;T\ns;\xb0C\n0;-5\n1;-4\n").unwrap();
        let s = read(&p, &ChannelMap::new(), Units::Row).unwrap();
        assert_eq!(s.record.channel("T").unwrap().values, [-5.0, -4.0]);
        assert!(
            s.warnings[0].starts_with(&format!(
                "warning: {}:2: not UTF-8 (byte 0xb0): read as Latin-1",
                p.display()
            )),
            "{:?}",
            s.warnings
        );
        // UTF-8 with a byte-order mark: no warning
        std::fs::write(&p, "\u{feff}time;T\ns;°C\n0;-5\n".as_bytes()).unwrap();
        let s = read(&p, &ChannelMap::new(), Units::Row).unwrap();
        assert!(s.warnings.is_empty() && s.record.names() == ["time", "T"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
