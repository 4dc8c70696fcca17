//! `params.toml`: identified parameter sets, one table per tire, by the inputs' bare
//! names in SI (docs/formats.md), e.g. `[tire.B] f = 0.12, d = 1.3e-3, gradz = 0.35,
//! l = 6.5e-6`. Written by `atiim fit`; read by `simulate --params` and by an
//! experiment's `fixed = "FILE"`.
//!
//! Inputs a fit could not identify are not written as values: they appear commented
//! out with their reason, and the tire's `not_identified = ["f", …]` names them, so
//! that `fixed =` can refuse the file unless the experiment accepts it
//! (docs/formats.md "params.toml").

use super::{parse_toml, read_text, IoError};
use crate::model::inputs::Param;
use std::collections::BTreeMap;
use std::path::Path;

/// Parameter values per tire.
pub type ParamSets = BTreeMap<String, BTreeMap<Param, f64>>;

/// Inputs a file marks as not identified, per tire, with the line of the mark.
pub type Unidentified = BTreeMap<String, (usize, Vec<Param>)>;

/// The key that lists a tire's inputs the fit could not identify.
pub const NOT_IDENTIFIED: &str = "not_identified";

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    tire: BTreeMap<String, BTreeMap<String, toml::Spanned<toml::Value>>>,
}

/// Reads a params file; an unknown input name or a non-finite value is an error
/// naming the key and its line.
pub fn read(path: &Path) -> Result<ParamSets, IoError> {
    read_marked(path).map(|(sets, _)| sets)
}

/// The warnings of the fit that wrote a params file: its header's `# WARNING, tire
/// T: …` lines (a fit that does not describe its data says so there first), as
/// "WARNING, tire T: …". Whoever takes inputs from the file repeats them.
pub fn fit_warnings(path: &Path) -> Result<Vec<String>, IoError> {
    let text = read_text(path)?;
    Ok(text
        .lines()
        .take_while(|l| l.starts_with('#'))
        .filter_map(|l| l.strip_prefix("# "))
        .filter(|l| l.starts_with("WARNING, "))
        .map(str::to_string)
        .collect())
}

/// Reads a params file with its `not_identified` marks.
pub fn read_marked(path: &Path) -> Result<(ParamSets, Unidentified), IoError> {
    let text = read_text(path)?;
    let file: File = parse_toml(path, &text)?;
    let mut out = ParamSets::new();
    let mut marks = Unidentified::new();
    let lines = super::LineIndex::new(&text);
    for (tire, table) in file.tire {
        let mut set = BTreeMap::new();
        for (key, value) in table {
            let line = lines.line(value.span().start);
            let param_of = |name: &str| {
                Param::from_name(name).ok_or_else(|| {
                    IoError::at_line(
                        path,
                        line,
                        format!("tire.{tire}.{NOT_IDENTIFIED}: `{name}` is not a model input"),
                    )
                })
            };
            if key == NOT_IDENTIFIED {
                let names = value.get_ref().as_array().ok_or_else(|| {
                    IoError::at_line(
                        path,
                        line,
                        format!("tire.{tire}.{NOT_IDENTIFIED}: expected a list of input names"),
                    )
                })?;
                let mut ps = Vec::new();
                for n in names {
                    ps.push(param_of(n.as_str().unwrap_or_default())?);
                }
                marks.insert(tire.clone(), (line, ps));
                continue;
            }
            let number = match value.get_ref() {
                toml::Value::Float(v) => Some(*v),
                toml::Value::Integer(v) => Some(*v as f64),
                _ => None,
            };
            let Some(v) = number else {
                return Err(IoError::at_line(
                    path,
                    line,
                    format!("tire.{tire}.{key}: expected a number"),
                ));
            };
            let param = Param::from_name(&key).ok_or_else(|| {
                let known: Vec<_> = Param::ALL.iter().map(|p| p.name()).collect();
                IoError::at_line(
                    path,
                    line,
                    format!(
                        "tire.{tire}.{key}: unknown model input (known: {})",
                        known.join(", ")
                    ),
                )
            })?;
            if !v.is_finite() {
                return Err(IoError::at_line(
                    path,
                    line,
                    format!("tire.{tire}.{key}: not a finite number"),
                ));
            }
            // Every value a params file gives is physical (a fit's lies within its
            // bounds): a truth, a fixed value or a simulation input outside its domain
            // is refused here, at its line, before anything uses it.
            super::checks::value(param, v)
                .map_err(|why| IoError::at_line(path, line, format!("tire.{tire}.{why}")))?;
            set.insert(param, v);
        }
        // An input both listed as not identified and given a value would be held at
        // that value by `fixed` as if it were fitted: the file contradicts itself.
        if let Some((line, ps)) = marks.get(&tire) {
            if let Some(p) = ps.iter().find(|p| set.contains_key(*p)) {
                return Err(IoError::at_line(
                    path,
                    *line,
                    format!(
                        "tire.{tire}.{NOT_IDENTIFIED} lists `{}`, which the table also gives a \
                         value: comment the value out (the fit did not identify it) or take it off \
                         the list",
                        p.name()
                    ),
                ));
            }
        }
        out.insert(tire, set);
    }
    Ok((out, marks))
}

/// The text of a params file for `sets` (values with 17 significant digits).
pub fn to_text(sets: &ParamSets, header: &str) -> String {
    to_text_marked(sets, &BTreeMap::new(), &BTreeMap::new(), header)
}

/// Per tire, a standard error of each input to show in its comment.
pub type Stderrs = BTreeMap<String, BTreeMap<Param, f64>>;

/// Inputs left out of a tire's set: (input, the value the fit ended at, why).
pub type LeftOut = BTreeMap<String, Vec<(Param, f64, String)>>;

/// As [`to_text`], with each tire's inputs that were not identified written as
/// comments with their reason and listed under `not_identified`.
pub fn to_text_marked(
    sets: &ParamSets,
    left_out: &LeftOut,
    stderr: &Stderrs,
    header: &str,
) -> String {
    let mut s = String::new();
    for line in header.lines() {
        s.push_str(&format!("# {line}\n"));
    }
    for (tire, set) in sets {
        s.push_str(&format!("\n[tire.{}]\n", super::toml_key(tire)));
        for (p, v) in set {
            // the standard error in the comment, in the value's unit (a reader of
            // the file sees how well each value is known; the value is what is read)
            let se = stderr
                .get(tire)
                .and_then(|m| m.get(p))
                .map_or(String::new(), |e| format!(", ± {e:.3e} (stderr)"));
            s.push_str(&format!("{} = {:e}  # {}{se}\n", p.name(), v, p.unit()));
        }
        if let Some(out) = left_out.get(tire).filter(|o| !o.is_empty()) {
            for (p, v, why) in out {
                s.push_str(&format!(
                    "# {} = {:e}  # {}; not identified: {why}\n",
                    p.name(),
                    v,
                    p.unit()
                ));
            }
            let names: Vec<String> = out
                .iter()
                .map(|(p, _, _)| format!("{:?}", p.name()))
                .collect();
            s.push_str(&format!("{NOT_IDENTIFIED} = [{}]\n", names.join(", ")));
        }
    }
    s
}
