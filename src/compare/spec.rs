//! A comparison file (`comparisons/NAME.toml`), which `atiim report` rebuilds like an
//! experiment's report:
//!
//! ```toml
//! name = "brush-vs-direct"
//! experiments = ["../experiments/brush-direct.toml", "../experiments/brush-brush.toml"]
//! out = "../reports/brush-vs-direct"
//! ```
//!
//! Paths are relative to the file. `name` defaults to the file's stem; `out` to
//! `../reports/<name>`.

use crate::io::{line_of, parse_toml, read_text, IoError};
use std::path::{Path, PathBuf};

/// A read comparison file, paths resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct ComparisonSpec {
    pub file: PathBuf,
    pub name: String,
    pub experiments: Vec<PathBuf>,
    pub out: PathBuf,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecToml {
    name: Option<String>,
    experiments: Vec<String>,
    out: Option<String>,
}

/// Reads a comparison file; a missing or short `experiments` list is an error
/// naming the file and line.
pub fn read(path: &Path) -> Result<ComparisonSpec, IoError> {
    let text = read_text(path)?;
    let s: SpecToml = parse_toml(path, &text)?;
    let base = path.parent().unwrap_or(Path::new("."));
    if s.experiments.len() < 2 {
        let line = text
            .find("experiments")
            .map_or(1, |offset| line_of(&text, offset));
        return Err(IoError::at_line(
            path,
            line,
            format!(
                "experiments: {} given; a comparison needs two or more",
                s.experiments.len()
            ),
        ));
    }
    let name = s.name.unwrap_or_else(|| {
        path.file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let out = s
        .out
        .map_or_else(|| base.join("../reports").join(&name), |o| base.join(o));
    Ok(ComparisonSpec {
        file: path.to_path_buf(),
        name,
        experiments: s.experiments.iter().map(|e| clean(&base.join(e))).collect(),
        out: clean(&out),
    })
}

/// `p` without `.` and with each `name/..` pair dropped (as written, no file
/// system lookup): `./comparisons/../experiments/a.toml` → `experiments/a.toml`.
fn clean(p: &Path) -> PathBuf {
    // tidy keeps a leading `.`; a comparison names its files without it.
    let t = crate::io::experiment::tidy(p);
    match t.strip_prefix(".") {
        Ok(rest) if !rest.as_os_str().is_empty() => rest.to_path_buf(),
        _ => t,
    }
}
