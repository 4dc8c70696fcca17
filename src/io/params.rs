//! `params.toml`: identified parameter sets, one table per tire, by the inputs' bare
//! names in SI (interfaces.md), e.g. `[tire.B] f = 0.12, d = 1.3e-3, gradz = 0.35,
//! l = 6.5e-6`. Written by `atiim fit`; read by `simulate --params` and by an
//! experiment's `fixed = "FILE"`.

use super::{parse_toml, read_text, IoError};
use crate::model::inputs::Param;
use std::collections::BTreeMap;
use std::path::Path;

/// Parameter values per tire.
pub type ParamSets = BTreeMap<String, BTreeMap<Param, f64>>;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    tire: BTreeMap<String, BTreeMap<String, toml::Spanned<f64>>>,
}

/// Reads a params file; an unknown input name or a non-finite value is an error
/// naming the key and its line.
pub fn read(path: &Path) -> Result<ParamSets, IoError> {
    let text = read_text(path)?;
    let file: File = parse_toml(path, &text)?;
    let mut out = ParamSets::new();
    let lines = super::LineIndex::new(&text);
    for (tire, table) in file.tire {
        let mut set = BTreeMap::new();
        for (key, value) in table {
            let line = lines.line(value.span().start);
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
            let v = *value.get_ref();
            if !v.is_finite() {
                return Err(IoError::at_line(
                    path,
                    line,
                    format!("tire.{tire}.{key}: not a finite number"),
                ));
            }
            set.insert(param, v);
        }
        out.insert(tire, set);
    }
    Ok(out)
}

/// The text of a params file for `sets` (values with 17 significant digits).
pub fn to_text(sets: &ParamSets, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        s.push_str(&format!("# {line}\n"));
    }
    for (tire, set) in sets {
        s.push_str(&format!("\n[tire.{}]\n", super::toml_key(tire)));
        for (p, v) in set {
            s.push_str(&format!("{} = {:e}  # {}\n", p.name(), v, p.unit()));
        }
    }
    s
}
