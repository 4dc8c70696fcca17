//! Tekscan ASCII exports (I-Scan / pressure-mapping software), read and written
//! (docs/formats.md "Pressure maps").
//!
//! A header of `KEY value` lines, then frames: a line `Frame N` followed by ROWS
//! lines of COLS comma-separated values, `B`/`b` for a blank sensel. Values are
//! pressures in UNITS as exported (NOISE_THRESHOLD, SCALE_FACTOR, EXPONENT are
//! recorded, not applied again). ROW_SPACING is Δx (along rolling), COL_SPACING Δy.
//!
//! Leniencies, chosen as a user of real exports would expect: blank lines anywhere
//! are skipped; one trailing comma at the end of a data line is accepted; keys are
//! kept in order and unknown keys are kept, not rejected (exports vary by version).

use super::{read_text, IoError};
use crate::model::contact::PressureMap;
use std::fmt::Write as _;
use std::path::Path;

/// The largest sensel count a header may claim.
pub const MAX_SENSELS: usize = 1_000_000;

/// A pressure unit Tekscan exports use, with its size in Pa.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressureUnit {
    pub name: &'static str,
    pub pascal: f64,
}

/// The units the reader knows (case-insensitive on input).
pub const UNITS: [PressureUnit; 10] = [
    PressureUnit {
        name: "Pa",
        pascal: 1.0,
    },
    PressureUnit {
        name: "kPa",
        pascal: crate::units::PA_PER_KPA,
    },
    PressureUnit {
        name: "MPa",
        pascal: 1e6,
    },
    PressureUnit {
        name: "psi",
        pascal: crate::units::PA_PER_PSI,
    },
    PressureUnit {
        name: "bar",
        pascal: 1e5,
    },
    PressureUnit {
        name: "mbar",
        pascal: 100.0,
    },
    PressureUnit {
        name: "kgf/cm2",
        pascal: 98066.5,
    },
    PressureUnit {
        name: "N/cm2",
        pascal: 1e4,
    },
    PressureUnit {
        name: "mmHg",
        pascal: 133.322387415,
    },
    PressureUnit {
        name: "atm",
        pascal: 101325.0,
    },
];

/// The unit called `name`, if known.
pub fn pressure_unit(name: &str) -> Option<PressureUnit> {
    UNITS
        .iter()
        .copied()
        .find(|u| u.name.eq_ignore_ascii_case(name))
}

/// One frame: values in the export's unit, row-major as in the file, None = blank.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub number: i64,
    /// Line of its `Frame N` header
    pub line: usize,
    pub values: Vec<Option<f64>>,
}

/// A parsed export.
#[derive(Debug, Clone, PartialEq)]
pub struct TekscanExport {
    /// Every header line as (KEY, value), in file order.
    pub header: Vec<(String, String)>,
    pub rows: usize,
    pub cols: usize,
    /// Δx, m
    pub row_spacing: f64,
    /// Δy, m
    pub col_spacing: f64,
    pub unit: PressureUnit,
    pub mirror_row: bool,
    pub mirror_col: bool,
    pub frames: Vec<Frame>,
    /// Warnings a user should see (mirror flags).
    pub warnings: Vec<String>,
}

/// Which frame(s) make the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FrameChoice {
    /// The mean of all frames, a blank counting as zero (the default).
    #[default]
    Mean,
    /// The frame labelled `Frame N`.
    Number(i64),
}

/// Reads and parses an export.
pub fn read(path: &Path) -> Result<TekscanExport, IoError> {
    parse(&read_text(path)?, path)
}

fn parse_spacing(value: &str) -> Result<f64, String> {
    let mut parts = value.split_whitespace();
    let (Some(num), unit) = (parts.next(), parts.next()) else {
        return Err("empty spacing".into());
    };
    let x: f64 = num
        .parse()
        .map_err(|_| format!("spacing `{num}` is not a number"))?;
    let metres = match unit.map(|u| u.to_ascii_lowercase()) {
        Some(u) if u == "mm" => 1e-3,
        Some(u) if u == "cm" => 1e-2,
        Some(u) if u == "m" => 1.0,
        Some(u) if u == "in" || u == "inch" || u == "inches" => 0.0254,
        Some(u) => return Err(format!("unknown length unit `{u}` (mm, cm, m, in)")),
        None => return Err(format!("spacing `{value}` has no unit (e.g. `8.4 mm`)")),
    };
    let m = x * metres;
    if !(m.is_finite() && m > 0.0) {
        return Err(format!("spacing `{value}` must be finite and > 0"));
    }
    Ok(m)
}

fn parse_count(value: &str) -> Result<usize, String> {
    match value.trim().parse::<usize>() {
        Ok(n) if n > 0 => Ok(n),
        _ => Err(format!("`{value}` is not a positive whole number")),
    }
}

fn frame_header(line: &str) -> Option<&str> {
    let t = line.trim();
    let head = t.get(..5)?;
    (head.eq_ignore_ascii_case("frame") && (t.len() == 5 || t[5..].starts_with([' ', '\t'])))
        .then(|| t[5..].trim())
}

/// Parses an export's text; `file` names it in errors.
pub fn parse(text: &str, file: &Path) -> Result<TekscanExport, IoError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l)).peekable();
    let header = read_header(&mut lines, text, file)?;
    let dims = read_dimensions(&header, file)?;
    let mut warnings = Vec::new();
    let mirror_row = read_mirror(&header, "MIRROR_ROW", file, &mut warnings)?;
    let mirror_col = read_mirror(&header, "MIRROR_COL", file, &mut warnings)?;
    let frames = read_frames(lines, &dims, header.end, text, file)?;
    Ok(TekscanExport {
        header: header.lines,
        rows: dims.rows,
        cols: dims.cols,
        row_spacing: dims.row_spacing,
        col_spacing: dims.col_spacing,
        unit: dims.unit,
        mirror_row,
        mirror_col,
        frames,
        warnings,
    })
}

/// An export's header as read: its `KEY value` lines in order, each key's last
/// line, and the line it ends at (the first `Frame` line, else the file's last).
struct Header {
    lines: Vec<(String, String)>,
    key_line: std::collections::HashMap<String, usize>,
    end: usize,
}

impl Header {
    /// A key's last value with its line; a missing key is an error at the header's end.
    fn get(&self, key: &str, file: &Path) -> Result<(usize, &str), IoError> {
        self.lines
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| (self.key_line[key], v.as_str()))
            .ok_or_else(|| IoError::at_line(file, self.end, format!("header has no `{key}` line")))
    }
}

/// The header: `KEY value` lines (numbered `lines`) up to the first `Frame` line,
/// which is left in `lines`.
fn read_header<'t, I: Iterator<Item = (usize, &'t str)>>(
    lines: &mut std::iter::Peekable<I>,
    text: &str,
    file: &Path,
) -> Result<Header, IoError> {
    let err = |line: usize, msg: String| IoError::at_line(file, line, msg);
    let mut header: Vec<(String, String)> = Vec::new();
    let mut key_line = std::collections::HashMap::new();
    while let Some(&(no, line)) = lines.peek() {
        if frame_header(line).is_some() {
            break;
        }
        lines.next();
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        let (key, value) = t.split_once(char::is_whitespace).unwrap_or((t, ""));
        if !key
            .chars()
            .all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
        {
            return Err(err(
                no,
                format!(
                    "expected a header line `KEY value` or `Frame N`, found `{}`",
                    clip(t)
                ),
            ));
        }
        key_line.insert(key.to_string(), no);
        header.push((key.to_string(), value.trim().to_string()));
    }
    let end = lines
        .peek()
        .map_or(text.lines().count().max(1), |&(n, _)| n);
    Ok(Header {
        lines: header,
        key_line,
        end,
    })
}

/// The grid a header declares: sensels (ROWS × COLS), their spacings (m) and the
/// pressure unit.
struct Dimensions {
    rows: usize,
    cols: usize,
    row_spacing: f64,
    col_spacing: f64,
    unit: PressureUnit,
}

/// ROWS, COLS, ROW_SPACING, COL_SPACING and UNITS from the header, each checked.
fn read_dimensions(header: &Header, file: &Path) -> Result<Dimensions, IoError> {
    let err = |line: usize, msg: String| IoError::at_line(file, line, msg);
    let get = |key: &str| header.get(key, file);
    let (l, v) = get("ROWS")?;
    let rows = parse_count(v).map_err(|m| err(l, format!("ROWS: {m}")))?;
    let (l, v) = get("COLS")?;
    let cols = parse_count(v).map_err(|m| err(l, format!("COLS: {m}")))?;
    if rows.saturating_mul(cols) > MAX_SENSELS {
        return Err(err(
            l,
            format!("ROWS × COLS = {rows} × {cols} exceeds {MAX_SENSELS} sensels"),
        ));
    }
    let (l, v) = get("ROW_SPACING")?;
    let row_spacing = parse_spacing(v).map_err(|m| err(l, format!("ROW_SPACING: {m}")))?;
    let (l, v) = get("COL_SPACING")?;
    let col_spacing = parse_spacing(v).map_err(|m| err(l, format!("COL_SPACING: {m}")))?;
    let (l, v) = get("UNITS")?;
    let unit = pressure_unit(v).ok_or_else(|| {
        let known: Vec<_> = UNITS.iter().map(|u| u.name).collect();
        err(
            l,
            format!(
                "UNITS: unknown pressure unit `{v}` (known: {})",
                known.join(", ")
            ),
        )
    })?;
    Ok(Dimensions {
        rows,
        cols,
        row_spacing,
        col_spacing,
        unit,
    })
}

/// A mirror flag (`MIRROR_ROW`, `MIRROR_COL`): 0 or 1, absent as 0; a 1 is recorded
/// in `warnings`, as it is not applied again.
fn read_mirror(
    header: &Header,
    key: &str,
    file: &Path,
    warnings: &mut Vec<String>,
) -> Result<bool, IoError> {
    match header.get(key, file) {
        Err(_) => Ok(false),
        Ok((l, v)) => match v.trim() {
            "0" => Ok(false),
            "1" => {
                warnings.push(format!(
                    "{}:{l}: {key} is 1; orientation comes from the campaign's \
                     leading_edge, the map is not mirrored again",
                    file.display()
                ));
                Ok(true)
            }
            other => Err(IoError::at_line(
                file,
                l,
                format!("{key}: expected 0 or 1, found `{other}`"),
            )),
        },
    }
}

/// The frames after the header (`lines` from the first `Frame` line), each with
/// ROWS rows of COLS values.
fn read_frames<'t>(
    lines: impl Iterator<Item = (usize, &'t str)>,
    dims: &Dimensions,
    header_end: usize,
    text: &str,
    file: &Path,
) -> Result<Vec<Frame>, IoError> {
    let err = |line: usize, msg: String| IoError::at_line(file, line, msg);
    let (rows, cols) = (dims.rows, dims.cols);
    let mut frames: Vec<Frame> = Vec::new();
    let mut current: Option<Frame> = None;
    let mut row_count = 0usize;
    for (no, line) in lines {
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        if let Some(label) = frame_header(t) {
            if let Some(f) = current.take() {
                if row_count != rows {
                    return Err(err(
                        no,
                        format!("frame {} has {row_count} rows, ROWS says {rows}", f.number),
                    ));
                }
                frames.push(f);
            }
            let number = label.parse::<i64>().map_err(|_| {
                err(
                    no,
                    format!("`Frame {label}`: the frame number is not a whole number"),
                )
            })?;
            current = Some(Frame {
                number,
                line: no,
                values: Vec::with_capacity(rows * cols),
            });
            row_count = 0;
            continue;
        }
        let Some(frame) = current.as_mut() else {
            unreachable!("the header loop stops only at a Frame line");
        };
        if row_count == rows {
            return Err(err(
                no,
                format!("frame {} has more than {rows} rows (ROWS)", frame.number),
            ));
        }
        read_frame_row(t, no, cols, dims.unit, frame, file)?;
        row_count += 1;
    }
    match current {
        Some(f) if row_count != rows => {
            return Err(err(
                text.lines().count(),
                format!(
                    "frame {} has {row_count} rows, ROWS says {rows} (file ends)",
                    f.number
                ),
            ))
        }
        Some(f) => frames.push(f),
        None => {
            return Err(err(
                header_end,
                "the file has no frame (`Frame N` line)".into(),
            ))
        }
    }
    Ok(frames)
}

/// The largest sensel pressure a map may hold, Pa: 50 MPa, above any tire's contact
/// pressure (a truck tire's peak is about 1.5 MPa) and above the compressive strength
/// of ice (about 5–25 MPa), so a larger value is a unit slip or a broken export.
pub const MAX_SENSEL_PA: f64 = 50.0e6;

/// One data row `t` (at line `no`) of COLS values, `B` for a blank sensel, appended
/// to `frame`: each a finite pressure ≥ 0 and at most [`MAX_SENSEL_PA`] in `unit`.
fn read_frame_row(
    t: &str,
    no: usize,
    cols: usize,
    unit: PressureUnit,
    frame: &mut Frame,
    file: &Path,
) -> Result<(), IoError> {
    let err = |line: usize, msg: String| IoError::at_line(file, line, msg);
    let mut fields: Vec<&str> = t.split(',').map(str::trim).collect();
    if fields.len() == cols + 1 && fields.last() == Some(&"") {
        fields.pop();
    }
    if fields.len() != cols {
        // a European export writes 109,12 for 109.12: each value splits in two
        let hint = if fields.len() > cols && fields.len() <= 2 * cols && !t.contains('.') {
            ": decimal commas (109,12 for 109.12) split values in two — export with a decimal point"
        } else if fields.len() == 1 && t.contains(';') {
            ": the values are separated by `;` — export comma-separated"
        } else {
            ""
        };
        return Err(err(
            no,
            format!("row has {} values, COLS says {cols}{hint}", fields.len()),
        ));
    }
    for (c, field) in fields.iter().enumerate() {
        if field.eq_ignore_ascii_case("b") {
            frame.values.push(None);
            continue;
        }
        let p: f64 = field.parse().map_err(|_| {
            err(
                no,
                format!("column {}: `{}` is not a number", c + 1, clip(field)),
            )
        })?;
        if !p.is_finite() {
            return Err(err(
                no,
                format!("column {}: `{field}` is not a finite pressure", c + 1),
            ));
        }
        if p < 0.0 {
            return Err(err(
                no,
                format!("column {}: negative pressure {field}", c + 1),
            ));
        }
        if p * unit.pascal > MAX_SENSEL_PA {
            let as_kpa = p * unit.pascal / crate::units::PA_PER_KPA;
            return Err(err(
                no,
                format!(
                    "column {}: {field} {}{} is beyond any tire's contact pressure (at most {} MPa, \
                     above the compressive strength of ice): {}",
                    c + 1,
                    unit.name,
                    if unit.name == "MPa" {
                        String::new()
                    } else {
                        format!(" (= {} MPa)", crate::format::sig(as_kpa / 1e3))
                    },
                    MAX_SENSEL_PA / 1e6,
                    if unit.name != "kPa" && p <= MAX_SENSEL_PA / crate::units::PA_PER_KPA {
                        format!("are the values in kPa under `UNITS {}`?", unit.name)
                    } else {
                        "a unit slip or a broken export?".to_string()
                    }
                ),
            ));
        }
        frame.values.push(Some(p));
    }
    Ok(())
}

fn clip(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

impl TekscanExport {
    /// The map in SI (Pa, m), in the file's row order: the mean of all frames (a
    /// blank counts as zero) or the chosen frame.
    pub fn pressure_map(&self, choice: FrameChoice, file: &Path) -> Result<PressureMap, IoError> {
        let n = self.rows * self.cols;
        // Two blocks with one number: which is meant is unknowable, and averaging
        // them silently would hide a broken export.
        let mut numbers: Vec<i64> = self.frames.iter().map(|f| f.number).collect();
        numbers.sort_unstable();
        if let Some(w) = numbers.windows(2).find(|w| w[0] == w[1]) {
            return Err(IoError::in_file(
                file,
                format!(
                    "`Frame {}` appears more than once: each frame block needs its own number",
                    w[0]
                ),
            ));
        }
        let chosen: Vec<&Frame> = match choice {
            FrameChoice::Mean => self.frames.iter().collect(),
            FrameChoice::Number(k) => {
                let f: Vec<&Frame> = self.frames.iter().filter(|f| f.number == k).collect();
                if f.is_empty() {
                    let have: Vec<String> =
                        self.frames.iter().map(|f| f.number.to_string()).collect();
                    return Err(IoError::in_file(
                        file,
                        format!("no `Frame {k}` (frames: {})", have.join(", ")),
                    ));
                }
                f
            }
        };
        let mut pressure = vec![0.0; n];
        for f in &chosen {
            for (acc, v) in pressure.iter_mut().zip(&f.values) {
                *acc += v.unwrap_or(0.0);
            }
        }
        let scale = self.unit.pascal / chosen.len() as f64;
        pressure.iter_mut().for_each(|p| *p *= scale);
        Ok(PressureMap {
            rows: self.rows,
            cols: self.cols,
            dx: self.row_spacing,
            dy: self.col_spacing,
            pressure,
        })
    }
}

/// Writes maps as a Tekscan export in `unit` (one frame per map, all of the same
/// grid), zero pressures as blanks. `file_name` goes in the FILENAME key and
/// `noise_threshold` (in `unit`, recorded only) in NOISE_THRESHOLD. No clock
/// is written: the same maps give the same bytes.
pub fn to_export_text(
    maps: &[PressureMap],
    unit: PressureUnit,
    file_name: &str,
    sensor: &str,
    noise_threshold: f64,
) -> String {
    let m0 = &maps[0];
    let mut s = String::new();
    let cm = |m: f64| m * 100.0;
    let _ = writeln!(s, "DATA_TYPE MAP");
    let _ = writeln!(s, "VERSION atiim {}", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(s, "MAP_VERSION 1");
    let _ = writeln!(s, "FILENAME {file_name}");
    let _ = writeln!(s, "SENSOR_TYPE {sensor}");
    let _ = writeln!(s, "ROWS {}", m0.rows);
    let _ = writeln!(s, "COLS {}", m0.cols);
    let _ = writeln!(s, "ROW_SPACING {:.6} cm", cm(m0.dx));
    let _ = writeln!(s, "COL_SPACING {:.6} cm", cm(m0.dy));
    let _ = writeln!(s, "SENSEL_AREA {:.6} cm2", cm(m0.dx) * cm(m0.dy));
    let _ = writeln!(s, "NOISE_THRESHOLD {noise_threshold}");
    let _ = writeln!(s, "SCALE_FACTOR 1");
    let _ = writeln!(s, "EXPONENT 1");
    let _ = writeln!(s, "START_FRAME 1");
    let _ = writeln!(s, "END_FRAME {}", maps.len());
    let _ = writeln!(s, "UNITS {}", unit.name);
    let _ = writeln!(s, "MIRROR_ROW 0");
    let _ = writeln!(s, "MIRROR_COL 0");
    let _ = writeln!(s, "ASCII_DATA @@");
    for (k, m) in maps.iter().enumerate() {
        let _ = writeln!(s, "\nFrame {}", k + 1);
        for i in 0..m.rows {
            for j in 0..m.cols {
                if j > 0 {
                    s.push(',');
                }
                let p = m.at(i, j) / unit.pascal;
                if p > 0.0 {
                    let _ = write!(s, "{p}");
                } else {
                    s.push('B');
                }
            }
            s.push('\n');
        }
    }
    s
}
