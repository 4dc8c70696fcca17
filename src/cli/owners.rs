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

/// The recipes of the project: `datasets/raw/*/recipe.toml`, sorted.
pub fn recipes(root: &Path) -> Vec<PathBuf> {
    let raw = root.join("datasets").join("raw");
    let Ok(entries) = std::fs::read_dir(&raw) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path().join("recipe.toml"))
        .filter(|p| p.is_file())
        .collect();
    out.sort();
    out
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
            // its reports, then its campaigns (a report writes none of them; an import
            // writes only its own, which its marker tells)
            let campaigns = e.campaigns.iter().map(|c| ("campaign", c.clone()));
            for (kind, dir) in reports_of(&e).into_iter().chain(campaigns) {
                out.push(Owner {
                    file: f.clone(),
                    name: e.name.clone(),
                    kind,
                    dir: crate::io::comparable_path(&dir),
                });
            }
        }
    }
    // each import recipe's `out`, a campaign too
    for f in recipes(root) {
        if let Ok(r) = crate::io::import::recipe::read(&f) {
            if let Some(o) = &r.out {
                out.push(Owner {
                    file: f.clone(),
                    name: r.name.clone(),
                    kind: "campaign",
                    dir: crate::io::comparable_path(o),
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
    // A campaign: a report writes none, nor a folder inside or holding one; an import
    // writes its own folder (its marker tells whose it is, `check_out`), and no
    // folder inside or holding another.
    let importer = kind == "import";
    let campaign: Vec<String> = reg
        .owners
        .iter()
        .filter(|o| o.kind == "campaign")
        .filter_map(|o| {
            let whose = format!(
                "the campaign {} of {} ({})",
                o.dir.display(),
                o.name,
                o.file.display()
            );
            if o.dir == dir_c {
                (!importer).then(|| format!("is {whose}"))
            } else if dir_c.starts_with(&o.dir) {
                Some(format!("lies inside {whose}"))
            } else if o.dir.starts_with(&dir_c) {
                Some(format!("holds {whose}"))
            } else {
                None
            }
        })
        .collect();
    if let Some(first) = campaign.first() {
        let more = match campaign.len() {
            1 => String::new(),
            n => format!(" (and {} more)", n - 1),
        };
        return Some(format!(
            "out {} {first}{more}: {} writes only a folder of its own, apart from the campaigns (replacing it would lose their maps and tests)",
            dir.display(),
            if importer { "an import" } else { "a report" }
        ));
    }
    // (a report whose out is the reports folder, or holds it, is refused above: it
    // owns no folder that another's could lie inside)
    let others = || {
        reg.owners
            .iter()
            .filter(|o| o.kind != "campaign")
            .filter(|o| !(crate::io::comparable_path(&o.file) == me && o.kind == kind))
            .filter(|o| !reg.reports.as_ref().is_some_and(|r| r.starts_with(&o.dir)))
    };
    let same: Vec<String> = others()
        .filter(|o| o.dir == dir_c)
        .filter(|o| {
            let same_exp = crate::io::comparable_path(&o.file) == me;
            !(same_exp && may_share(kind, o.kind))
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

/// Takes `out`'s lock ([`crate::io::lock`]: one writer per folder, a second refused
/// naming the first) and then makes [`refuse_foreign_out`]'s check: every command
/// that writes a report folder calls this before its first look at the folder and
/// holds the lock it returns until its last file is written.
pub fn claim_out(
    file: &Path,
    kind: &str,
    out: &Path,
    same_comparison: Option<&[PathBuf]>,
) -> Result<crate::io::lock::FolderLock, super::CliError> {
    let lock =
        crate::io::lock::FolderLock::acquire(out, &format!("atiim {kind} {}", file.display()))?;
    refuse_foreign_out(file, kind, out, same_comparison)?;
    if let Some((other, mark)) = written_by_another_kind(kind, out) {
        return Err(super::CliError::Input(format!(
            "{}: {kind}: out {} holds the report of `atiim {other}` ({mark} is its): give this \
             report a folder of its own (the two would overwrite each other's files), or delete \
             that folder first",
            file.display(),
            out.display()
        )));
    }
    Ok(lock)
}

/// The file each kind of report writes and no other kind does: a folder holding one
/// is that kind's, registered or not (a folder under reports/ that no experiment
/// names is still some command's output).
const SIGNATURES: &[(&str, &str)] = &[
    ("fit", "fit.json"),
    ("plan", "plan.json"),
    ("posterior", "posterior.json"),
    ("predict", "predict.json"),
    ("compare", "compare.json"),
    ("sensitivity", "inputs-sensitivity.json"),
    ("paper-table2", "table2_fit.json"),
    ("simulate", "summary.json"),
    ("export", "export.json"),
    ("import", "inputs-import.json"),
];

/// The other kind whose report `out` holds, with the file that tells, if any. A fit
/// and a sensitivity analysis of one experiment may share a folder (their files
/// differ, and the registry checks whose experiment it is).
fn written_by_another_kind(kind: &str, out: &Path) -> Option<(&'static str, &'static str)> {
    SIGNATURES
        .iter()
        .copied()
        .find(|&(k, mark)| k != kind && !may_share(kind, k) && out.join(mark).is_file())
}

/// The kinds whose reports of one experiment may share a folder: a fit and a
/// sensitivity analysis (their files differ).
fn may_share(a: &str, b: &str) -> bool {
    matches!((a, b), ("fit", "sensitivity") | ("sensitivity", "fit"))
}

/// The project a file of any kind lies in: an experiment's or comparison's as
/// [`crate::report::provenance::project_root`] tells, else the nearest folder above
/// the file holding `experiments/` or `comparisons/` (an import recipe in
/// `datasets/raw/NAME/`, a paper table in `datasets/paper/`), else the file's own
/// folder.
fn enclosing_project(file: &Path) -> PathBuf {
    let root = crate::report::provenance::project_root(file);
    let is_project = |d: &Path| d.join("experiments").is_dir() || d.join("comparisons").is_dir();
    if is_project(&root) {
        return root;
    }
    root.ancestors()
        .find(|d| is_project(d))
        .map_or(root.clone(), Path::to_path_buf)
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
    let mut reg = registry(&enclosing_project(file));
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
    let refused = |why: String| {
        Err(super::CliError::Input(format!(
            "{}: {kind}: {why}",
            file.display()
        )))
    };
    if let Some(why) = owned_by_another(&reg, me, kind, out) {
        return refused(why);
    }
    // An experiment outside a project writing into one (`out` pointing at another
    // project's report): that project's registry is asked too, and this file is
    // nobody in it.
    let mine = crate::io::comparable_path(&enclosing_project(file));
    if let Some(theirs) = project_holding(out).filter(|p| *p != mine) {
        if let Some(why) = owned_by_another(&registry(&theirs), me, kind, out) {
            return refused(format!("in the project {}: {why}", theirs.display()));
        }
    }
    Ok(())
}

/// The project (a folder holding `experiments/` or `comparisons/`) that holds the
/// folder `dir`, looked up from its absolute path; None outside every project.
fn project_holding(dir: &Path) -> Option<PathBuf> {
    let abs = crate::io::comparable_path(dir);
    abs.ancestors()
        .skip(1)
        .find(|d| d.join("experiments").is_dir() || d.join("comparisons").is_dir())
        .map(Path::to_path_buf)
}
