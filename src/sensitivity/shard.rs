//! Shard files of a split Sobol design (`atiim sensitivity --shard i/n`), and their
//! strict reading for `--merge`.
//!
//! ```text
//! # atiim sensitivity shard 2/8 tire=B rows=128..256 of=1024 design=<sha256>
//! row,mu_total,mu_visc
//! 128,0.0123,0.0045
//! …
//! # end rows=128 sha256=<sha256 of every line above this one>
//! ```
//!
//! The design hash covers everything the rows depend on (the experiment's inputs,
//! the [sensitivity] table, the tire's resolved ranges, the program version), so a
//! shard of another design — a changed seed, range or campaign — is refused rather
//! than merged. Every value must parse exactly as written (`NaN` marks a model
//! error, as the writer writes it); the end line with its row count makes a
//! truncated file an error, not a shorter one, and its checksum of the lines above
//! it makes an edited file (one digit of one value changed after the shard was
//! written) an error naming the file, not a merge of other numbers.

use crate::io::IoError;
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::ops::Range;
use std::path::Path;

/// What a shard must match to be merged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShardHeader {
    pub tire: String,
    /// The design's hash (hex SHA-256)
    pub design: String,
    /// Rows of the whole design
    pub of: usize,
    /// Output names, in the order of the columns
    pub outputs: Vec<String>,
}

/// The hash of a design from the texts that define it.
pub fn design_hash(parts: &[&str]) -> String {
    let mut h = Sha256::new();
    for p in parts {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p.as_bytes());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// The text of shard `i`/`n` holding `rows` (the outputs of design rows `range`).
pub fn to_text(
    h: &ShardHeader,
    i: usize,
    n: usize,
    range: Range<usize>,
    rows: &[Vec<f64>],
) -> String {
    let mut text = format!(
        "# atiim sensitivity shard {i}/{n} tire={} rows={}..{} of={} design={}\nrow,{}\n",
        h.tire,
        range.start,
        range.end,
        h.of,
        h.design,
        h.outputs.join(",")
    );
    for (r, y) in range.zip(rows) {
        let _ = writeln!(
            text,
            "{r},{}",
            y.iter()
                .map(|v| format!("{v}"))
                .collect::<Vec<_>>()
                .join(",")
        );
    }
    let sum = body_hash(&text);
    let _ = writeln!(text, "# end rows={} sha256={sum}", rows.len());
    text
}

/// SHA-256 (hex) of a shard's lines above its end line, as written.
fn body_hash(body: &str) -> String {
    Sha256::digest(body.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The rows of one shard file, checked against the design `want`: its header, its
/// slice, every value, and its end line.
pub fn parse(
    text: &str,
    path: &Path,
    want: &ShardHeader,
) -> Result<Vec<(usize, Vec<f64>)>, IoError> {
    let at = |line: usize, msg: String| IoError::at_line(path, line, msg);
    let mut lines = text
        .split_inclusive('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l));
    let mut next = |what: &str| -> Result<(usize, &str), IoError> {
        let (n, l) = lines.next().ok_or_else(|| {
            IoError::in_file(
                path,
                format!("ends before its {what}: the shard is truncated"),
            )
        })?;
        l.strip_suffix('\n')
            .map(|l| (n, l.strip_suffix('\r').unwrap_or(l)))
            .ok_or_else(|| {
                at(
                    n,
                    format!("{what} is cut off (no line end): the shard is truncated"),
                )
            })
    };
    let (_, head) = next("header")?;
    let field = |key: &str| {
        head.split_whitespace()
            .find_map(|w| w.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
    };
    if !head.starts_with("# atiim sensitivity shard ") {
        return Err(at(
            1,
            "not an atiim sensitivity shard (no header line)".into(),
        ));
    }
    if field("design") != Some(want.design.as_str()) {
        return Err(at(
            1,
            "belongs to another design (the experiment, its campaign, ranges, seed or samples changed since it was written): run the shard again".into(),
        ));
    }
    if field("tire") != Some(want.tire.as_str()) || field("of") != Some(&want.of.to_string()) {
        return Err(at(
            1,
            format!("is not a shard of tire {} with {} rows", want.tire, want.of),
        ));
    }
    let slice = field("rows")
        .and_then(|r| r.split_once(".."))
        .and_then(|(a, b)| Some(a.parse::<usize>().ok()?..b.parse::<usize>().ok()?))
        .filter(|r| r.start <= r.end && r.end <= want.of)
        .ok_or_else(|| at(1, "rows=A..B is missing or outside the design".into()))?;
    let (n, cols) = next("column line")?;
    let expect = format!("row,{}", want.outputs.join(","));
    if cols != expect {
        return Err(at(n, format!("columns `{cols}`, expected `{expect}`")));
    }
    let mut rows = Vec::with_capacity(slice.len());
    loop {
        let (n, line) = next("end line")?;
        if let Some(end) = line.strip_prefix("# end rows=") {
            let (count, sum) = end.split_once(" sha256=").unwrap_or((end, ""));
            // the lines above line n, as written
            let body_len: usize = text.split_inclusive('\n').take(n - 1).map(str::len).sum();
            let body = &text[..body_len];
            if sum != body_hash(body) {
                return Err(at(
                    n,
                    "its checksum (sha256= on the end line) does not match its lines: the shard was changed after it was written; run the shard again".into(),
                ));
            }
            if count.parse::<usize>().ok() != Some(rows.len()) || rows.len() != slice.len() {
                return Err(at(
                    n,
                    format!(
                        "the shard holds {} rows, its header says {} and its end line `{count}`",
                        rows.len(),
                        slice.len()
                    ),
                ));
            }
            break;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != want.outputs.len() + 1 {
            return Err(at(
                n,
                format!(
                    "{} values, expected {}",
                    cells.len(),
                    want.outputs.len() + 1
                ),
            ));
        }
        let r: usize = cells[0]
            .parse()
            .ok()
            .filter(|r| slice.contains(r))
            .ok_or_else(|| {
                at(
                    n,
                    format!("row `{}` is not a row of this shard's slice", cells[0]),
                )
            })?;
        let vals = cells[1..]
            .iter()
            .zip(&want.outputs)
            .map(|(c, o)| {
                c.parse::<f64>()
                    .ok()
                    .filter(|v| !v.is_infinite() && (!v.is_nan() || *c == "NaN"))
                    .ok_or_else(|| at(n, format!("{o} = `{c}` is not a number")))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push((r, vals));
    }
    if let Some((n, _)) = lines.next() {
        return Err(at(n, "text after the end line".into()));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_refuses_truncation() {
        let h = ShardHeader {
            tire: "B".into(),
            design: design_hash(&["x"]),
            of: 4,
            outputs: vec!["mu_total".into()],
        };
        let text = to_text(&h, 1, 2, 0..2, &[vec![0.125], vec![f64::NAN]]);
        let rows = parse(&text, Path::new("s.csv"), &h).unwrap();
        assert_eq!(rows[0], (0, vec![0.125]));
        assert!(rows[1].1[0].is_nan());
        // One changed digit of one value is an error naming the file, not a merge.
        let edited = text.replacen("0.125", "0.126", 1);
        let e = parse(&edited, Path::new("s.csv"), &h)
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.csv") && e.contains("checksum"), "{e}");
        // Any cut of the file is an error, never fewer rows.
        for cut in 1..text.len() {
            assert!(
                parse(&text[..cut], Path::new("s.csv"), &h).is_err(),
                "cut at {cut}"
            );
        }
    }
}
