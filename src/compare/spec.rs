//! A comparison file (`comparisons/NAME.toml`), which `atiim report` rebuilds like an
//! experiment's report:
//!
//! ```toml
//! name = "brush-vs-direct"
//! experiments = ["../experiments/brush-direct.toml", "../experiments/brush-brush.toml"]
//! out = "../reports/brush-vs-direct"
//! ```
//!
//! or one experiment on two campaigns (`atiim compare EXP --campaign A --campaign B`):
//!
//! ```toml
//! experiments = ["../experiments/rig-table3.toml"]
//! campaigns = ["../datasets/campaigns/rig-table3", "../datasets/campaigns/rig-table3-imported"]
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
    /// Two campaigns to fit the one experiment on (empty: experiments compared)
    pub campaigns: Vec<PathBuf>,
    pub out: PathBuf,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecToml {
    name: Option<String>,
    experiments: Vec<String>,
    #[serde(default)]
    campaigns: Vec<String>,
    out: Option<String>,
}

/// Reads a comparison file; a missing or short `experiments` list is an error
/// naming the file and line.
pub fn read(path: &Path) -> Result<ComparisonSpec, IoError> {
    let text = read_text(path)?;
    let s: SpecToml = parse_toml(path, &text)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let at = |key: &str| text.find(key).map_or(1, |offset| line_of(&text, offset));
    if s.campaigns.is_empty() && s.experiments.len() < 2 {
        return Err(IoError::at_line(
            path,
            at("experiments"),
            format!(
                "experiments: {} given; a comparison needs two or more (or one, with `campaigns` naming two)",
                s.experiments.len()
            ),
        ));
    }
    if !s.campaigns.is_empty() && (s.campaigns.len() != 2 || s.experiments.len() != 1) {
        return Err(IoError::at_line(
            path,
            at("campaigns"),
            format!(
                "campaigns: {} given with {} experiment(s); a comparison of campaigns fits one experiment on two campaigns",
                s.campaigns.len(),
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
        campaigns: s.campaigns.iter().map(|c| clean(&base.join(c))).collect(),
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

impl ComparisonSpec {
    /// What the comparison fits of one named experiment: the experiment itself, or in
    /// a comparison of campaigns the experiment on each of them.
    pub fn fitted(&self, exp: crate::calibrate::Experiment) -> Vec<crate::calibrate::Experiment> {
        if self.campaigns.is_empty() {
            vec![exp]
        } else {
            self.campaigns
                .iter()
                .map(|c| super::campaigns::on_campaign(&exp, c))
                .collect()
        }
    }
}
