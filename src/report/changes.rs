//! What changed when `atiim report` rebuilt a fit (docs/formats.md, "Report folders
//! and the index"): per tire, each free input's shift against the previous build in
//! units of the combined standard error, (new − old)/√(σ_old² + σ_new²), and the
//! tests whose weighted residual |z| exceeds [`OUTLIER_Z`]. Written as
//! `changes.json` ([`ChangesRecord`], typed, reads back) and `changes.md` in the
//! report folder, and printed as a short block.

use crate::calibrate::record::FitRecord;
use crate::io::atomic::write_atomic;
use crate::io::IoError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// |z| above which a test is listed as an outlier.
pub const OUTLIER_Z: f64 = 4.0;

/// The file names.
pub const JSON: &str = "changes.json";
pub const MD: &str = "changes.md";

/// `changes.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChangesRecord {
    /// `"changes"`
    pub kind: String,
    pub experiment: String,
    /// Whether there was a previous build (its fit.json) to compare with
    pub previous: bool,
    /// The |z| beyond which a test is an outlier
    pub outlier_z: f64,
    pub tires: BTreeMap<String, TireChanges>,
}

/// One tire's changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TireChanges {
    /// The tire was not in the previous build
    pub new_tire: bool,
    /// Each free input, the largest |shift| first
    pub shifts: Vec<Shift>,
    /// Data rows with |z| > `outlier_z`, the largest first
    pub outliers: Vec<Outlier>,
}

/// One free input's shift.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shift {
    pub param: String,
    /// SI, as fit.json
    pub unit: String,
    /// The previous build's value and stderr (None: not in it)
    pub old: Option<f64>,
    pub old_stderr: Option<f64>,
    pub new: f64,
    pub new_stderr: Option<f64>,
    /// (new − old)/√(σ_old² + σ_new²); None where either stderr is missing
    pub shift_sigma: Option<f64>,
}

/// A data row beyond the outlier threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outlier {
    pub test_id: String,
    /// `fx_N` or `dT_C`
    pub quantity: String,
    /// (predicted − measured)/σ
    pub z: f64,
}

impl ChangesRecord {
    pub fn from_json(text: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(text)
    }
}

/// The previous build's fit.json in `dir`, if any (read before a rebuild replaces
/// it; an unreadable one is none).
pub fn previous(dir: &Path) -> Option<FitRecord> {
    let text = crate::io::read_text(&dir.join("fit.json")).ok()?;
    FitRecord::from_json(&text).ok()
}

/// (tire, test_id, quantity, z) of every row of `dir/residuals.csv`.
fn residual_rows(dir: &Path) -> Result<Vec<(String, String, String, f64)>, IoError> {
    let path = dir.join("residuals.csv");
    let text = crate::io::read_text(&path)?;
    let mut lines = text.lines().enumerate();
    let head = lines
        .next()
        .map(|(_, l)| crate::io::csv::split_line(l))
        .transpose()
        .map_err(|e| IoError::in_file(&path, e))?
        .unwrap_or_default();
    let col = |name: &str| {
        head.iter()
            .position(|h| h == name)
            .ok_or_else(|| IoError::in_file(&path, format!("no column `{name}`")))
    };
    let (tire, id, q, z) = (
        col("tire")?,
        col("test_id")?,
        col("quantity")?,
        col("residual")?,
    );
    let mut out = Vec::new();
    for (i, l) in lines.filter(|(_, l)| !l.trim().is_empty()) {
        let at = |message: String| IoError::AtLine {
            file: path.clone(),
            line: i + 1,
            message,
        };
        let f = crate::io::csv::split_line(l).map_err(at)?;
        let cell = |k: usize| f.get(k).cloned().unwrap_or_default();
        let zv: f64 = cell(z)
            .parse()
            .map_err(|_| at(format!("residual `{}`: not a number", cell(z))))?;
        out.push((cell(tire), cell(id), cell(q), zv));
    }
    Ok(out)
}

/// The changes of the fit now in `dir` against `old` (None: no previous build).
pub fn changes(
    experiment: &str,
    old: Option<&FitRecord>,
    dir: &Path,
) -> Result<ChangesRecord, IoError> {
    // the build's own record: why it does not read, where it does not
    let path = dir.join("fit.json");
    let text = crate::io::read_text(&path)?;
    let new = FitRecord::from_json(&text).map_err(|e| {
        IoError::in_file(
            &path,
            format!("the fit record written by the build does not read back: {e}"),
        )
    })?;
    let rows = residual_rows(dir)?;
    let mut tires = BTreeMap::new();
    for (tire, t) in &new.tires {
        let before = old.and_then(|o| o.tires.get(tire));
        let mut shifts: Vec<Shift> = t
            .params
            .iter()
            .filter(|(_, p)| p.vary)
            .map(|(name, p)| {
                let o = before.and_then(|b| b.params.get(name));
                let shift_sigma = match (o, o.and_then(|o| o.stderr), p.stderr) {
                    (Some(o), Some(so), Some(sn)) if (so * so + sn * sn) > 0.0 => {
                        Some((p.value - o.value) / (so * so + sn * sn).sqrt())
                    }
                    _ => None,
                };
                Shift {
                    param: name.clone(),
                    unit: p.unit.clone(),
                    old: o.map(|o| o.value),
                    old_stderr: o.and_then(|o| o.stderr),
                    new: p.value,
                    new_stderr: p.stderr,
                    shift_sigma: shift_sigma.filter(|s| s.is_finite()),
                }
            })
            .collect();
        shifts.sort_by(|a, b| {
            let m = |s: &Shift| s.shift_sigma.map_or(-1.0, f64::abs);
            m(b).total_cmp(&m(a))
        });
        let mut outliers: Vec<Outlier> = rows
            .iter()
            .filter(|r| &r.0 == tire && r.3.abs() > OUTLIER_Z)
            .map(|r| Outlier {
                test_id: r.1.clone(),
                quantity: r.2.clone(),
                z: r.3,
            })
            .collect();
        outliers.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
        tires.insert(
            tire.clone(),
            TireChanges {
                new_tire: old.is_some() && before.is_none(),
                shifts,
                outliers,
            },
        );
    }
    Ok(ChangesRecord {
        kind: "changes".into(),
        experiment: experiment.to_string(),
        previous: old.is_some(),
        outlier_z: OUTLIER_Z,
        tires,
    })
}

fn signed(v: f64) -> String {
    format!("{v:+.2}")
}

/// Outliers a tire's line of the printed block names (changes.json has them all).
const SHOWN: usize = 5;

/// The short block `atiim report` prints: one line per tire.
pub fn summary(c: &ChangesRecord) -> Vec<String> {
    let mut out = Vec::new();
    for (tire, t) in &c.tires {
        let shifts: Vec<String> = t
            .shifts
            .iter()
            .filter_map(|s| s.shift_sigma.map(|z| format!("{} {}σ", s.param, signed(z))))
            .collect();
        let shifts = if !c.previous {
            "no previous build".to_string()
        } else if t.new_tire {
            "not in the previous build".to_string()
        } else if shifts.is_empty() {
            "no input with a standard error in both builds".to_string()
        } else {
            format!("shifts {}", shifts.join(", "))
        };
        let outliers = if t.outliers.is_empty() {
            format!("no test beyond {}σ", c.outlier_z)
        } else {
            // the five largest on stdout; every one in the files
            let mut ids: Vec<String> = t
                .outliers
                .iter()
                .take(SHOWN)
                .map(|o| format!("{} (z = {})", o.test_id, signed(o.z)))
                .collect();
            if t.outliers.len() > SHOWN {
                ids.push(format!("and {} more in {MD}", t.outliers.len() - SHOWN));
            }
            format!("beyond {}σ: {}", c.outlier_z, ids.join(", "))
        };
        out.push(format!("tire {tire}: {shifts}; {outliers}"));
    }
    out
}

fn cell(v: Option<f64>) -> String {
    v.map_or("—".into(), crate::format::sig)
}

/// changes.md.
fn markdown(c: &ChangesRecord) -> String {
    let mut md = format!("# What changed: {}\n\n", c.experiment);
    if c.previous {
        md.push_str("Against the previous build (the report folder's fit.json before this rebuild). A shift is (new − old)/√(σ_old² + σ_new²), in units of the combined standard error.\n\n");
    } else {
        md.push_str("No previous build in this folder: no shifts.\n\n");
    }
    for (tire, t) in &c.tires {
        let _ = writeln!(md, "## Tire {tire}\n");
        if t.new_tire {
            md.push_str("Not in the previous build.\n\n");
        }
        md.push_str("| input | old | ± | new | ± | shift (σ) |\n|---|---|---|---|---|---|\n");
        for s in &t.shifts {
            let _ = writeln!(
                md,
                "| {} ({}) | {} | {} | {} | {} | {} |",
                s.param,
                s.unit,
                cell(s.old),
                cell(s.old_stderr),
                crate::format::sig(s.new),
                cell(s.new_stderr),
                s.shift_sigma.map_or("—".into(), signed)
            );
        }
        if t.outliers.is_empty() {
            let _ = writeln!(md, "\nNo test with |z| > {}.\n", c.outlier_z);
        } else {
            let _ = writeln!(
                md,
                "\nTests with |z| > {} (z = (predicted − measured)/σ):\n\n| test_id | quantity | z |\n|---|---|---|",
                c.outlier_z
            );
            for o in &t.outliers {
                let _ = writeln!(md, "| {} | {} | {} |", o.test_id, o.quantity, signed(o.z));
            }
            md.push('\n');
        }
    }
    md
}

/// Writes changes.json and changes.md into `dir`; returns their paths.
pub fn write(c: &ChangesRecord, dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let pj = dir.join(JSON);
    let json = super::record_json(c, &pj)?;
    write_atomic(&pj, json.as_bytes())?;
    let pm = dir.join(MD);
    write_atomic(&pm, markdown(c).as_bytes())?;
    Ok(vec![pj, pm])
}
