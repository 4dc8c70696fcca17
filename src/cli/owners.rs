//! Which report writes which folder: the reports an experiment makes, and one
//! registry of every report folder of a project, which `atiim report`, `atiim
//! validate` and the comparisons' pass check outputs against (each output folder
//! belongs to one report).

use crate::calibrate::experiment::{self, Experiment};
use std::path::{Path, PathBuf};

/// The reports each experiment makes: (kind, folder). A table with errors gives no
/// folder here: `validate` and `report` name its error.
pub(crate) fn reports_of(e: &Experiment) -> Vec<(&'static str, PathBuf)> {
    let mut v = Vec::new();
    if e.wants_fit {
        v.push(("fit", e.out.clone()));
    }
    if let Ok(Some(s)) = crate::sensitivity::settings::SensitivitySettings::read(e) {
        v.push(("sensitivity", s.out));
    }
    if let Ok(Some(p)) = crate::plan::settings::PlanTable::read(e) {
        v.push(("plan", p.out));
    }
    if e.tables.contains(&"posterior") {
        if let Ok(p) = crate::posterior::settings::posterior_settings(e) {
            v.push(("posterior", p.out));
        }
    }
    // The compounds page (`atiim predict`'s report) of a fit of two tires or more,
    // beside the fit's out.
    if e.wants_fit && tire_count(e) >= 2 {
        v.push(("predict", e.beside_out(None, "predict")));
    }
    v
}

/// How many tires the experiment fits: its `tires`, else every tire of its campaigns
/// (0 when a campaign has errors: its reports fail on them, not here).
fn tire_count(e: &Experiment) -> usize {
    if let Some(t) = &e.tires {
        return t.len();
    }
    crate::report::provenance::campaigns_of(e)
        .map_or(0, |c| crate::calibrate::fit::campaign_tires(&c).len())
}

/// One report folder of a project and the report that writes it.
#[derive(Debug, Clone)]
pub(crate) struct Owner {
    /// The experiment or comparison file
    pub file: PathBuf,
    /// Its name (the experiment's or comparison's `name`)
    pub name: String,
    pub kind: &'static str,
    /// The folder, as a comparable path
    pub dir: PathBuf,
}

/// The `*.toml` files of `dir`, sorted (none when it cannot be listed).
pub(crate) fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

/// Every report folder of a project with its owner, and the project's reports
/// folder (where `atiim report` writes index.md and index.html).
#[derive(Debug, Clone, Default)]
pub(crate) struct Registry {
    /// The project's `reports` folder, as a comparable path: None when the root is
    /// no project (a file outside any `experiments/` or `comparisons/` folder)
    pub reports: Option<PathBuf>,
    pub owners: Vec<Owner>,
}

/// Every report folder of the project at `root` (its experiments/*.toml and
/// comparisons/*.toml that read), with its owner: the one registry `atiim report`
/// and `atiim validate` check outputs against.
pub(crate) fn registry(root: &Path) -> Registry {
    let list = |sub: &str| toml_files(&root.join(sub));
    let mut out = Vec::new();
    for f in list("experiments") {
        if let Ok(e) = experiment::read(&f) {
            for (kind, dir) in reports_of(&e) {
                out.push(Owner {
                    file: f.clone(),
                    name: e.name.clone(),
                    kind,
                    dir: crate::io::comparable_path(&dir),
                });
            }
        }
    }
    for f in list("comparisons") {
        if let Ok(c) = crate::compare::spec::read(&f) {
            out.push(Owner {
                file: f.clone(),
                name: c.name.clone(),
                kind: "compare",
                dir: crate::io::comparable_path(&c.out),
            });
        }
    }
    let project = root.join("experiments").is_dir() || root.join("comparisons").is_dir();
    Registry {
        reports: project.then(|| crate::io::comparable_path(&root.join("reports"))),
        owners: out,
    }
}

/// Why the `kind` report of `file` may not write `dir`: it is (or holds) the
/// project's reports folder (index.md, index.html and every report's folder), or another report of
/// the registry owns that folder, one inside it or one holding it. A fit and a
/// sensitivity study of the same experiment may share one folder (their files and
/// records have distinct names); nothing else may share or nest.
pub(crate) fn owned_by_another(
    reg: &Registry,
    file: &Path,
    kind: &str,
    dir: &Path,
) -> Option<String> {
    let me = crate::io::comparable_path(file);
    let dir_c = crate::io::comparable_path(dir);
    if let Some(reports) = reg.reports.as_ref().filter(|r| r.starts_with(&dir_c)) {
        let what = if *reports == dir_c {
            "is the project's reports folder".to_string()
        } else {
            format!("holds the project's reports folder {}", reports.display())
        };
        return Some(format!(
            "out {} {what}, where index.md, index.html and every report's folder go: give the report a folder of its own inside it (e.g. {})",
            dir.display(),
            Path::new("../reports/NAME").display()
        ));
    }
    let label = |o: &Owner| format!("{} ({}, {})", o.name, o.kind, o.file.display());
    // (a report whose out is the reports folder, or holds it, is refused above: it
    // owns no folder that another's could lie inside)
    let others = || {
        reg.owners
            .iter()
            .filter(|o| !(crate::io::comparable_path(&o.file) == me && o.kind == kind))
            .filter(|o| !reg.reports.as_ref().is_some_and(|r| r.starts_with(&o.dir)))
    };
    let same: Vec<String> = others()
        .filter(|o| o.dir == dir_c)
        .filter(|o| {
            let same_exp = crate::io::comparable_path(&o.file) == me;
            let pair = matches!(
                (kind, o.kind),
                ("fit", "sensitivity") | ("sensitivity", "fit")
            );
            !(same_exp && pair)
        })
        .map(label)
        .collect();
    if !same.is_empty() {
        return Some(format!(
            "out {} is also the folder of {}: each report needs a folder of its own (their files would overwrite each other)",
            dir.display(),
            same.join(", ")
        ));
    }
    // A folder inside another's: each rebuild would take the other's files for its
    // own outputs (or lose them with its folder).
    let nested: Vec<String> = others()
        .filter(|o| o.dir != dir_c)
        .filter_map(|o| {
            if dir_c.starts_with(&o.dir) {
                Some(format!(
                    "lies inside {}, the folder of {}",
                    o.dir.display(),
                    label(o)
                ))
            } else if o.dir.starts_with(&dir_c) {
                Some(format!(
                    "holds {}, the folder of {}",
                    o.dir.display(),
                    label(o)
                ))
            } else {
                None
            }
        })
        .collect();
    (!nested.is_empty()).then(|| {
        format!(
            "out {} {}: each report needs a folder of its own, apart from the others' (one report's rebuild would take the other's files for its own)",
            dir.display(),
            nested.join("; ")
        )
    })
}

/// A command run by hand (`fit`, `posterior`, `sensitivity`, `plan`, `compare`,
/// `predict` with or without `--out`) writes only a folder no other report of the
/// project owns: the check `report` and `validate` make, against the registry of
/// the project that holds `file` (the experiment; for `compare`, the first
/// experiment). `same_comparison` accepts a registered comparison's folder when it
/// compares these experiments (its report run by hand).
pub(crate) fn refuse_foreign_out(
    file: &Path,
    kind: &str,
    out: &Path,
    same_comparison: Option<&[PathBuf]>,
) -> Result<(), super::CliError> {
    let mut reg = registry(&crate::report::provenance::project_root(file));
    if let Some(exps) = same_comparison {
        // a registered comparison of these experiments is this run's own
        let paths = |v: &[PathBuf]| -> Vec<PathBuf> {
            v.iter().map(|e| crate::io::comparable_path(e)).collect()
        };
        let ours = paths(exps);
        reg.owners.retain(|o| {
            o.kind != "compare"
                || !crate::compare::spec::read(&o.file).is_ok_and(|c| paths(&c.experiments) == ours)
        });
    }
    // (a comparison run by hand has no file of its own: it is nobody in the registry)
    let me = if same_comparison.is_some() {
        Path::new("")
    } else {
        file
    };
    match owned_by_another(&reg, me, kind, out) {
        None => Ok(()),
        Some(why) => Err(super::CliError::Input(format!(
            "{}: {kind}: {why}",
            file.display()
        ))),
    }
}
