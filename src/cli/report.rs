//! `atiim report [--root DIR] [--force]`: rebuilds every report under `reports/`
//! whose inputs changed, then writes `reports/index.md` and `reports/index.html`.
//!
//! Each experiment in `DIR/experiments/*.toml` makes a fit report (unless it only
//! has a [sensitivity] table) and, with a [sensitivity] table, a sensitivity report;
//! fits are made first, since a sensitivity study may hold a fit's `params.toml`.
//! With a [plan] table it also makes a test plan (`atiim plan`; its inputs include
//! the candidates file), after the fits and studies.
//! With a [posterior] table, a posterior report (`atiim posterior`), after the
//! fits and studies. A fit of two tires or more also makes the compounds page (kind
//! `predict`: `atiim predict`'s report with its default sweep, into `OUT-predict`
//! beside the fit's out), last.
//! A report is rebuilt when its `inputs-KIND.json` (hashes of the experiment, campaign,
//! maps, compounds, fixed parameters and the program version) differs from the
//! current inputs, or with `--force`. Then each comparison of
//! `DIR/comparisons/*.toml` (see `atiim compare`), rebuilt the same way.
//!
//! A rebuilt fit is compared with the fit.json it replaces (read before the
//! rebuild): each tire's input shifts in combined standard errors and its tests
//! beyond 4σ go to `changes.json`/`changes.md` and a short block on stdout
//! ([`crate::report::changes`]). The index shows when each report was built, as its
//! record says.

use super::fit::FitArgs;
use super::owners::{owned_by_another, registry, reports_of};
use super::sensitivity::SensitivityArgs;
use super::CliError;
use crate::calibrate::record::FitRecord;
use crate::calibrate::Experiment;
use crate::format::esc;
use crate::io::atomic::write_atomic;
use crate::posterior::record::{PosteriorParamRecord, PosteriorRecord};
use crate::report::changes;
use crate::report::provenance::{
    campaigns_of, hash_file, invalidate, provenance, record, recorded, snapshot, stale_because,
};
use clap::Args;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Project folder holding experiments/ and reports/
    #[arg(long, default_value = ".")]
    pub root: PathBuf,
    /// Rebuild every report
    #[arg(long)]
    pub force: bool,
}

/// One report the index lists.
struct Entry {
    experiment: String,
    kind: &'static str,
    dir: PathBuf,
    /// For the index: the same words whether rebuilt now or earlier
    status: String,
    /// What this run did (printed)
    done: String,
    /// The folder its record names inputs relative to (the project, as its pass saw it)
    root: PathBuf,
}

/// Every experiment file of `root/experiments`, each read or with the error that
/// stopped it (a broken experiment does not stop the others).
type Read = (PathBuf, Result<Experiment, CliError>);

fn experiments(root: &Path) -> Result<Vec<Read>, CliError> {
    let dir = root.join("experiments");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|source| crate::io::IoError::Os {
            file: dir.clone(),
            action: "cannot list experiments",
            source,
        })?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files
        .into_iter()
        .map(|f| {
            // An analysis table with an error fails the experiment's reports as a bad
            // file does: none of them would be built from what it says.
            let e = super::read_experiment(&f).map_err(CliError::from);
            (f, e)
        })
        .collect())
}

pub fn run(a: &ReportArgs) -> Result<bool, CliError> {
    // one `atiim report` of a project at a time: the index and every report folder
    // (each build takes its folder's lock too, so a hand-run command into one of
    // them is refused while the report writes it, and the other way round)
    let _lock = crate::io::lock::FolderLock::acquire(
        &a.root.join("reports"),
        &format!("atiim report {}", a.root.display()),
    )?;
    let mut entries = Vec::new();
    let mut ok = true;
    // Campaigns made from raw records first: a changed record makes its campaign,
    // then every report on it, stale.
    for i in super::report_import::import_pass(&a.root, a.force) {
        ok &= i.ok;
        entries.push(Entry {
            experiment: i.name,
            kind: "import",
            dir: i.dir,
            status: i.status,
            done: i.done,
            root: a.root.clone(),
        });
    }
    let exps = experiments(&a.root)?;
    let mut good: Vec<&Experiment> = Vec::new();
    for (file, e) in &exps {
        match e {
            Ok(e) => good.push(e),
            Err(err) => {
                eprintln!("report {}: {err}", file.display());
                entries.push(Entry {
                    experiment: file
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    kind: "experiment",
                    dir: PathBuf::new(),
                    status: format!("failed: {err}"),
                    done: "failed".into(),
                    root: PathBuf::new(),
                });
                ok = false;
            }
        }
    }
    // Each output folder belongs to one report (fit, study, plan, posterior or
    // comparison): two writing one folder would overwrite each other's files and each
    // rebuild the other on every run, so both are refused.
    let reg = registry(&a.root);
    let shared =
        |e: &Experiment, kind: &str, dir: &Path| owned_by_another(&reg, &e.file, kind, dir);
    // Fits first, then sensitivity studies, posteriors and plans — except that a
    // report reading another's output (a fixed file that is a fit's params.toml, a
    // plan's --truth-from) comes after it.
    let (order, cycles) = build_order(&good);
    for (e, kind, why) in cycles {
        eprintln!("report {}: {}: {why}", e.name, index_kind(kind));
        ok = false;
        entries.push(Entry {
            experiment: e.name.clone(),
            kind,
            dir: PathBuf::new(),
            status: format!("failed: {why}"),
            done: "failed".into(),
            root: PathBuf::new(),
        });
    }
    let mut failed_dirs: Vec<PathBuf> = Vec::new();
    for node in order {
        let (e, kind, dir) = (node.experiment, node.kind, node.dir);
        let failed_source = node
            .after
            .iter()
            .find(|d| failed_dirs.contains(d))
            .map(|d| {
                format!(
                    "its input comes from {}, which failed in this run",
                    d.display()
                )
            });
        let result = match failed_source {
            Some(why) => Err(CliError::Input(why)),
            None => build(a, e, kind, &dir, shared(e, kind, &dir)),
        };
        let (status, done) = match result {
            Ok((good, rebuilt)) => {
                ok &= good;
                let note = if good { "" } else { " (a tire failed)" };
                let done = if rebuilt { "rebuilt" } else { "up to date" };
                (format!("up to date{note}"), format!("{done}{note}"))
            }
            Err(err) => {
                eprintln!("report {}: {}: {err}", e.name, index_kind(kind));
                ok = false;
                failed_dirs.push(crate::io::comparable_path(&dir));
                (format!("failed: {err}"), "failed".to_string())
            }
        };
        entries.push(Entry {
            experiment: e.name.clone(),
            kind,
            dir,
            status,
            done,
            root: crate::report::provenance::project_root(&e.file),
        });
    }
    // Comparisons (comparisons/*.toml, docs/formats.md), after the fits.
    for c in super::compare::report_pass(&a.root, a.force, &reg) {
        ok &= c.ok;
        entries.push(Entry {
            experiment: c.name,
            kind: "compare",
            dir: c.dir,
            status: c.status,
            done: c.done,
            root: c.root,
        });
    }
    // An input changed while this run built or checked a report: the report was made
    // from what the file held before (its record says so, and the next run rebuilds
    // it), so this run calls it stale, not current.
    for en in entries
        .iter_mut()
        .filter(|en| !en.status.starts_with("failed"))
    {
        let changed = changed_since_record(&en.dir, en.kind, &en.root);
        if changed.is_empty() {
            continue;
        }
        let why = format!(
            "stale: inputs changed during this run: {}; run atiim report again",
            changed.join(", ")
        );
        eprintln!("report {}: {}: {why}", en.experiment, index_kind(en.kind));
        ok = false;
        en.status = why.clone();
        en.done = why;
    }
    let reports = a.root.join("reports");
    if write_index(&reports, &entries)? {
        eprintln!("report: wrote {}", reports.join("index.html").display());
    }
    for en in &entries {
        println!(
            "{:<24} {:<12} {}",
            en.experiment,
            index_kind(en.kind),
            en.done
        );
    }
    Ok(ok)
}

/// The inputs of the `kind` report in `dir` whose bytes no longer match its record
/// (changed or gone), as the record names them (relative to `root`); none without
/// a record. The same hashes the up-to-date test compares.
fn changed_since_record(dir: &Path, kind: &str, root: &Path) -> Vec<String> {
    if dir.as_os_str().is_empty() {
        return Vec::new();
    }
    let Some(rec) = recorded(dir, kind) else {
        return Vec::new();
    };
    let slash = Path::new("/");
    rec.inputs
        .iter()
        .filter(|(key, hash)| {
            // the key under its root, `..` taken as written (as the key was made)
            let file = slash.join(crate::io::relative_path(&root.join(key), slash));
            hash_file(&file).ok().as_ref() != Some(*hash)
        })
        .map(|(key, _)| key.clone())
        .collect()
}

/// One report to build, with the report folders whose outputs it reads.
struct Node<'a> {
    experiment: &'a Experiment,
    kind: &'static str,
    dir: PathBuf,
    /// Folders (comparable paths) of the reports that must be built first
    after: Vec<PathBuf>,
}

/// The reports in the order to build them: by kind (fits, studies, posteriors,
/// plans) and name, moved after every report whose folder holds a file they read.
/// Reports on a cycle (each reading the other's output) are returned apart with the
/// cycle named, and are not built.
#[allow(clippy::type_complexity)]
fn build_order<'a>(
    good: &[&'a Experiment],
) -> (Vec<Node<'a>>, Vec<(&'a Experiment, &'static str, String)>) {
    let mut nodes: Vec<Node<'a>> = Vec::new();
    for pass in ["fit", "sensitivity", "posterior", "plan", "predict"] {
        for e in good {
            if let Some((kind, dir)) = reports_of(e).into_iter().find(|r| r.0 == pass) {
                nodes.push(Node {
                    experiment: e,
                    kind,
                    dir,
                    after: Vec::new(),
                });
            }
        }
    }
    let dirs: Vec<PathBuf> = nodes
        .iter()
        .map(|n| crate::io::comparable_path(&n.dir))
        .collect();
    // deps[k]: the nodes whose folder holds an input of node k
    let deps: Vec<Vec<usize>> = nodes
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let files: Vec<PathBuf> = crate::report::provenance::side_inputs(n.experiment, n.kind)
                .iter()
                .map(|f| crate::io::comparable_path(f))
                .collect();
            (0..nodes.len())
                .filter(|&j| j != k && dirs[j] != dirs[k])
                .filter(|&j| files.iter().any(|f| f.starts_with(&dirs[j])))
                .collect()
        })
        .collect();
    for (k, d) in deps.iter().enumerate() {
        nodes[k].after = d.iter().map(|&j| dirs[j].clone()).collect();
    }
    // Kahn's algorithm, always taking the first ready node in pass order.
    let mut done = vec![false; nodes.len()];
    let mut order = Vec::new();
    while let Some(k) = (0..nodes.len()).find(|&k| !done[k] && deps[k].iter().all(|&j| done[j])) {
        done[k] = true;
        order.push(k);
    }
    let label = |k: usize| format!("{} ({})", nodes[k].experiment.name, nodes[k].kind);
    let mut cycles = Vec::new();
    for k in (0..nodes.len()).filter(|&k| !done[k]) {
        // Walk back along unbuilt dependencies until a node repeats: that is the cycle.
        let mut path = vec![k];
        let mut at = k;
        while let Some(&j) = deps[at].iter().find(|&&j| !done[j]) {
            if let Some(p) = path.iter().position(|&x| x == j) {
                path.drain(..p);
                break;
            }
            path.push(j);
            at = j;
        }
        let mut names: Vec<String> = path.iter().rev().map(|&x| label(x)).collect();
        names.push(names[0].clone());
        cycles.push((
            nodes[k].experiment,
            nodes[k].kind,
            format!(
                "its inputs form a cycle: {} (each reads an output of the one before it); none of them is built",
                names.join(" → ")
            ),
        ));
    }
    let mut slots: Vec<Option<Node<'a>>> = nodes.into_iter().map(Some).collect();
    let ordered = order.into_iter().filter_map(|k| slots[k].take()).collect();
    (ordered, cycles)
}

/// Rebuilds one report when its inputs changed (or a file it wrote is gone);
/// returns whether every tire had a result, and whether it was rebuilt now.
fn build(
    a: &ReportArgs,
    e: &Experiment,
    kind: &'static str,
    dir: &Path,
    shared: Option<String>,
) -> Result<(bool, bool), CliError> {
    if let Some(why) = shared {
        return Err(CliError::Input(why));
    }
    // one writer of the folder from its staleness check to its record
    // (crate::io::lock; the command run below takes it again, on this thread)
    let _lock = crate::io::lock::FolderLock::acquire(
        dir,
        &format!("atiim report ({kind} of {})", e.file.display()),
    )?;
    let Some(camps) = campaigns_of(e) else {
        return Err(CliError::Input(format!(
            "a campaign of it has errors (atiim validate {})",
            e.file.display()
        )));
    };
    let now = provenance(e, &camps, kind)?;
    let before = recorded(dir, kind);
    let why = if a.force {
        Some("--force".to_string())
    } else {
        stale_because(dir, before.as_ref(), &now)
    };
    let Some(why) = why else {
        eprintln!("report {}: {}: up to date", e.name, index_kind(kind));
        let good = before.as_ref().is_none_or(|b| b.ok != Some(false));
        return Ok((good, false));
    };
    eprintln!(
        "report {}: {}: {why}; rebuilding {}",
        e.name,
        index_kind(kind),
        dir.display()
    );
    // The previous build's fit, read before the rebuild replaces it.
    let old_fit = (kind == "fit").then(|| changes::previous(dir)).flatten();
    invalidate(dir, kind)?;
    let files_before = snapshot(dir);
    let good = match kind {
        "fit" => {
            let good = super::fit::run(&FitArgs {
                experiment: e.file.clone(),
                out: Some(dir.to_path_buf()),
            })?;
            let c = changes::changes(&e.name, old_fit.as_ref(), dir)?;
            changes::write(&c, dir)?;
            println!(
                "changes in {} (fit){}:",
                e.name,
                if c.previous {
                    ", against the previous build"
                } else {
                    ""
                }
            );
            for line in changes::summary(&c) {
                println!("  {line}");
            }
            good
        }
        "plan" => {
            super::plan::run(&super::plan::PlanArgs {
                experiment: e.file.clone(),
                candidates: None,
                n: None,
                target: None,
                criterion: None,
                out: Some(dir.to_path_buf()),
                truth_from: None,
            })?;
            true
        }
        "posterior" => super::posterior::run(&super::posterior::PosteriorArgs {
            experiment: e.file.clone(),
            out: Some(dir.to_path_buf()),
            until_ess: None,
            seed: None,
        })?,
        "predict" => super::predict::report_run(&e.file, dir)?,
        _ => {
            super::sensitivity::run(&SensitivityArgs {
                experiment: e.file.clone(),
                shard: None,
                merge: false,
                out: Some(dir.to_path_buf()),
            })?;
            true
        }
    };
    record(dir, &now, good, &files_before)?;
    Ok((good, true))
}

fn rel(from: &Path, to: &Path) -> String {
    crate::io::relative_path(to, from)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Per tire: its status, its quality warnings (in the fit's own words: a fit that
/// does not describe its data says so wherever its numbers go) and its inputs.
fn fit_summary(dir: &Path) -> Vec<String> {
    let Some(record) = std::fs::read_to_string(dir.join("fit.json"))
        .ok()
        .and_then(|t| FitRecord::from_json(&t).ok())
    else {
        return Vec::new();
    };
    record
        .tires
        .iter()
        .map(|(tire, t)| {
            let params: Vec<String> = t
                .params
                .iter()
                .filter(|(_, p)| p.vary)
                .map(|(name, p)| match (p.identifiable, p.stderr) {
                    (Some(true), Some(se)) => format!("{name} = {:.4e} ± {se:.2e}", p.value),
                    // as the fit's own report says it: the prior, not the data, gives it
                    (_, Some(se)) if p.identifiability == "prior-determined" => {
                        format!("{name} = {:.4e} ± {se:.2e} (prior-determined)", p.value)
                    }
                    _ => format!("{name}: not identifiable"),
                })
                .collect();
            if t.quality_warnings.is_empty() {
                format!("{tire} ({}): {}", t.status, params.join(", "))
            } else {
                // a count and each warning's head; the text is in the report one click away
                let n = t.quality_warnings.len();
                let heads: Vec<&str> = t.quality_warnings.iter().map(|w| warning_head(w)).collect();
                format!(
                    "{tire} ({}) ⚠ {n} warning{}: {} — {}",
                    t.status,
                    if n == 1 { "" } else { "s" },
                    heads.join("; "),
                    params.join(", ")
                )
            }
        })
        .collect()
}

/// A warning's head, as the index lists it: up to its first ": " (the finding,
/// without the numbers and advice that follow).
fn warning_head(w: &str) -> &str {
    w.split(": ").next().unwrap_or(w).trim()
}

/// The item of the largest `key`, the first of equals (tires with one answer name the
/// first, where `max_by` would name the last).
fn first_largest<T>(items: impl Iterator<Item = T>, key: impl Fn(&T) -> f64) -> Option<T> {
    items.fold(None, |best, c| match best {
        Some(b) if key(&b) >= key(&c) => Some(b),
        _ => Some(c),
    })
}

/// A compounds page's conclusion, from its predict.json: per tire at its held
/// condition, the braking and traction peaks of a slip sweep with their 95 % band
/// (the extremes of μ along any other sweep).
fn compounds_summary(dir: &Path) -> Vec<String> {
    use crate::predict::record::{PointRecord, PredictRecord};
    let Some(p) = std::fs::read_to_string(dir.join("predict.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<PredictRecord>(&t).ok())
    else {
        return Vec::new();
    };
    // two significant digits (the band's width is the precision), minus signs typeset
    let m = |v: f64| crate::format::short(v).replace('-', "−");
    let shown = |q: &PointRecord| format!("{} ({} … {})", m(q.mu), m(q.mu_lo95), m(q.mu_hi95));
    // the held set-point to 4 significant digits, as a title gives it (0.06, not
    // 0.06000000000000004)
    let w = |v: f64| {
        let r = format!("{v:.3e}").parse::<f64>().unwrap_or(v);
        crate::format::written(r).replace('-', "−")
    };
    let slip_sweep = p.sweep.column == "slip";
    p.tires
        .iter()
        .filter_map(|(t, r)| {
            let lowest = r.points.iter().min_by(|a, b| a.mu.total_cmp(&b.mu))?;
            let highest = r.points.iter().max_by(|a, b| a.mu.total_cmp(&b.mu))?;
            let h = &r.held;
            let at = format!(
                "{} kN, {} m/s, {} °C ice",
                w(h.load_N / 1000.0),
                w(h.speed_mps),
                w(h.ice_temp_C)
            );
            Some(if slip_sweep {
                format!(
                    "{t} at {at}: braking peak μ {}, traction peak {}",
                    shown(lowest),
                    shown(highest)
                )
            } else {
                format!(
                    "{t} at {at}: μ from {} to {} over {}",
                    shown(lowest),
                    shown(highest),
                    p.sweep.column
                )
            })
        })
        .collect()
}

/// A plan's conclusion: how many tests it chose by which criterion, how many inputs
/// they bring under the relative-stderr goal, and the least determined after them.
fn plan_summary(dir: &Path) -> Vec<String> {
    let Some(p) = std::fs::read_to_string(dir.join("plan.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<crate::plan::record::PlanRecord>(&t).ok())
    else {
        return Vec::new();
    };
    let criterion = p
        .settings
        .target
        .as_ref()
        .map_or("D-optimal".to_string(), |t| {
            format!("least variance of {t}")
        });
    let rel: Vec<(&String, f64)> = p
        .inputs
        .iter()
        .filter_map(|(n, i)| Some((n, i.rel_stderr_after?)))
        .filter(|(_, r)| r.is_finite())
        .collect();
    let under = rel.iter().filter(|(_, r)| *r <= p.rel_stderr_goal).count();
    let mut out = vec![format!(
        "{} tests chosen ({criterion}){}; after them {under} of {} inputs within {} % relative stderr",
        p.chosen.len(),
        if p.exhausted { ", all that add information" } else { "" },
        rel.len(),
        crate::format::percent(100.0 * p.rel_stderr_goal)
    )];
    if let Some((n, r)) = first_largest(rel.iter().copied(), |c| c.1) {
        out.push(format!(
            "least determined after them: {n} at {} %",
            crate::format::percent(100.0 * r)
        ));
    }
    out
}

/// A sensitivity study's bottom line, from its percent_changes.csv: per tire the
/// change of μ_total for +10 % of each input, then the largest of them.
fn sensitivity_summary(dir: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(dir.join("percent_changes.csv")) else {
        return Vec::new();
    };
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name);
    let (Some(tire), Some(output), Some(input), Some(plus)) =
        (col("tire"), col("output"), col("input"), col("plus10_pct"))
    else {
        return Vec::new();
    };
    let mut per_tire: BTreeMap<String, Vec<(String, f64)>> = BTreeMap::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        if f.get(output) != Some(&"mu_total") {
            continue;
        }
        if let (Some(t), Some(i), Some(Ok(v))) = (
            f.get(tire),
            f.get(input),
            f.get(plus).map(|v| v.parse::<f64>()),
        ) {
            per_tire
                .entry(t.to_string())
                .or_default()
                .push((i.to_string(), v));
        }
    }
    let pct = |v: f64| match v {
        v if v > 0.0 => format!("+{} %", crate::format::percent(v)),
        v if v < 0.0 => format!("−{} %", crate::format::percent(-v)),
        _ => "0 %".to_string(),
    };
    let mut out: Vec<String> = per_tire
        .iter()
        .map(|(t, v)| {
            let parts: Vec<String> = v.iter().map(|(i, x)| format!("{i} {}", pct(*x))).collect();
            format!("{t}: +10 % of each → μ_total {}", parts.join(", "))
        })
        .collect();
    let largest = first_largest(
        per_tire
            .iter()
            .flat_map(|(t, v)| v.iter().map(move |(i, x)| (t, i, *x)))
            .filter(|(_, _, x)| x.is_finite()),
        |c| c.2.abs(),
    );
    if let Some((t, i, x)) = largest {
        out.push(format!(
            "most sensitive: μ_total of {t} to {i} ({})",
            pct(x)
        ));
    }
    out
}

/// Per sampled set its status and each input's median and 95 % credible interval.
fn posterior_summary(dir: &Path) -> Vec<String> {
    let Some(record) = std::fs::read_to_string(dir.join("posterior.json"))
        .ok()
        .and_then(|t| PosteriorRecord::from_json(&t).ok())
    else {
        return Vec::new();
    };
    let line = |name: &str, params: &BTreeMap<String, PosteriorParamRecord>, status: &str| {
        let f = |x: Option<f64>| x.map_or("?".into(), crate::format::sig);
        let ps: Vec<String> = params
            .iter()
            .map(|(n, p)| format!("{n} = {} [{}, {}]", f(p.median), f(p.q025), f(p.q975)))
            .collect();
        format!("{name} ({status}): {}", ps.join(", "))
    };
    let shared_status = record.shared.as_ref().map(|s| s.run.status.as_str());
    let mut out = Vec::new();
    if let Some(sh) = &record.shared {
        out.push(line("shared", &sh.params, &sh.run.status));
    }
    for (tire, t) in &record.tires {
        let status = t
            .run
            .as_ref()
            .map(|r| r.status.as_str())
            .or(shared_status)
            .unwrap_or("?");
        out.push(line(tire, &t.params, status));
    }
    out
}

fn pictures(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    v.sort();
    v
}

/// A kind as the index and the command line name it: the predict report is the
/// compounds page (one name per kind, wherever it is printed).
fn index_kind(kind: &str) -> &str {
    match kind {
        "predict" => "compounds",
        k => k,
    }
}

/// Writes index.md and index.html unless they already hold these bytes; true when
/// either was written.
fn write_index(reports: &Path, entries: &[Entry]) -> Result<bool, CliError> {
    let mut md = String::from("# atiim reports\n\nMade by `atiim report`; each report is rebuilt when its inputs (`inputs-KIND.json`) change.\n\n");
    let _ = writeln!(
        md,
        "| experiment | kind | status | built (UTC) | identified inputs | report |\n|---|---|---|---|---|---|"
    );
    let mut html = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>atiim reports</title>\n<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;vertical-align:top}img{width:360px;border:1px solid #eee;margin:4px}section{margin-top:2em}</style></head><body>\n<h1>atiim reports</h1>\n<p>Made by <code>atiim report</code>; each report is rebuilt when its inputs change.</p>\n<table><tr><th>experiment</th><th>kind</th><th>status</th><th>built (UTC)</th><th>identified inputs</th><th>report</th></tr>\n",
    );
    for e in entries {
        let main = match e.kind {
            "fit" => "report.md",
            "compare" if e.dir.join("campaigns.md").is_file() => "campaigns.md",
            "compare" => "compare.md",
            "plan" => "plan.md",
            "posterior" => "posterior.md",
            "predict" => "predict.md",
            "import" => "tests.csv",
            _ => "summary.md",
        };
        let link = rel(reports, &e.dir.join(main));
        // A failed report's folder holds nothing of this experiment's to show.
        // Nor is a file left there by an earlier run this run's result: no link.
        let failed = e.status.starts_with("failed");
        let (main, link) = if e.kind == "experiment" || e.dir.as_os_str().is_empty() || failed {
            ("", String::new())
        } else {
            (main, link)
        };
        // The HTML index links a fit's report.html (pictures in a browser) where it exists.
        let html_main = if failed {
            ""
        } else if e.kind == "fit" && e.dir.join("report.html").is_file() {
            "report.html"
        } else if e.kind == "compare" && e.dir.join("campaigns.html").is_file() {
            "campaigns.html"
        } else if e.kind == "compare" && e.dir.join("compare.html").is_file() {
            "compare.html"
        } else if e.kind == "plan" && e.dir.join("plan.html").is_file() {
            "plan.html"
        } else if e.kind == "posterior" && e.dir.join("posterior.html").is_file() {
            "posterior.html"
        } else if e.kind == "predict" && e.dir.join("predict.html").is_file() {
            "predict.html"
        } else if e.kind == "sensitivity" && e.dir.join("summary.html").is_file() {
            "summary.html"
        } else {
            main
        };
        let html_link = if html_main.is_empty() {
            String::new()
        } else {
            rel(reports, &e.dir.join(html_main))
        };
        let ident: Vec<String> = if e.kind == "fit" && !failed {
            fit_summary(&e.dir)
        } else if e.kind == "compare" && !failed {
            super::compare::index_summary(&e.dir)
        } else if e.kind == "posterior" && !failed {
            posterior_summary(&e.dir)
        } else if e.kind == "sensitivity" && !failed {
            sensitivity_summary(&e.dir)
        } else if e.kind == "plan" && !failed {
            plan_summary(&e.dir)
        } else if e.kind == "predict" && !failed {
            compounds_summary(&e.dir)
        } else {
            Vec::new()
        };
        // When the report in the folder was built, as its record says: a report not
        // rebuilt keeps its time (and the index its bytes).
        let built = if e.dir.as_os_str().is_empty() || failed {
            None
        } else {
            crate::report::provenance::built(&e.dir, e.kind)
        }
        .map_or("—".to_string(), |t| t.replace('T', " ").replace('Z', ""));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {built} | {} | {} |",
            e.experiment,
            index_kind(e.kind),
            e.status.replace('|', "\\|"),
            // a cell's `|` (|slip|, |z|) would end the Markdown cell
            ident.join("<br>").replace('|', "\\|"),
            if main.is_empty() {
                "—".to_string()
            } else {
                format!("[{main}]({link})")
            }
        );
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&e.experiment),
            index_kind(e.kind),
            esc(&e.status),
            esc(&built),
            ident
                .iter()
                .map(|s| esc(s))
                .collect::<Vec<_>>()
                .join("<br>"),
            if html_main.is_empty() {
                "—".to_string()
            } else {
                format!("<a href=\"{}\">{html_main}</a>", esc(&html_link))
            }
        );
    }
    html.push_str("</table>\n");
    for e in entries {
        if e.kind == "experiment" || e.status.starts_with("failed") {
            continue;
        }
        let pics = pictures(&e.dir);
        if pics.is_empty() {
            continue;
        }
        let _ = writeln!(
            html,
            "<section><h2>{} — {}</h2>",
            esc(&e.experiment),
            index_kind(e.kind)
        );
        for p in pics {
            let src = rel(reports, &e.dir.join(&p));
            let _ = writeln!(
                html,
                "<a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\"></a>",
                esc(&src),
                esc(&p)
            );
        }
        html.push_str("</section>\n");
    }
    // the one render check every page carries (hidden; tests/browser reads it)
    html.push_str(&crate::report::page::foot());
    let mut wrote = false;
    for (name, bytes) in [("index.md", md.as_bytes()), ("index.html", html.as_bytes())] {
        let p = reports.join(name);
        if crate::io::read_bytes(&p).ok().as_deref() != Some(bytes) {
            write_atomic(&p, bytes)?;
            wrote = true;
        }
    }
    Ok(wrote)
}

#[cfg(test)]
mod index_tests {
    /// The index lists a warning by its finding, up to the first ": " (issue 32: the
    /// index was a wall of repeated warning texts).
    #[test]
    fn a_warning_is_listed_by_its_head() {
        let w = "the fit does not describe the data: reduced χ² = 176.36 on 151 degrees of freedom";
        assert_eq!(super::warning_head(w), "the fit does not describe the data");
        assert_eq!(super::warning_head("no colon here"), "no colon here");
    }

    /// A plan row states its conclusion, the numbers those of its plan.json (read
    /// here on their own): the shipped rig-table3 plan.
    #[test]
    fn a_plan_row_states_the_tests_chosen_and_the_least_determined_input() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/rig-table3-plan");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
        let rel: Vec<(String, f64)> = v["inputs"]
            .as_object()
            .unwrap()
            .iter()
            .filter_map(|(k, i)| Some((k.clone(), i["rel_stderr_after"].as_f64()?)))
            .collect();
        let goal = v["rel_stderr_goal"].as_f64().unwrap();
        let under = rel.iter().filter(|(_, r)| *r <= goal).count();
        let worst = rel.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        let got = super::plan_summary(&dir);
        assert!(
            got[0].starts_with(&format!(
                "{} tests chosen",
                v["chosen"].as_array().unwrap().len()
            )) && got[0].contains(&format!("after them {under} of {} inputs", rel.len())),
            "{got:?}"
        );
        assert!(
            got[1].starts_with(&format!("least determined after them: {} at", worst.0)),
            "{got:?}"
        );
    }

    /// A compounds row states each tire's braking and traction peaks along its slip
    /// sweep, the numbers those of its predict.json (read here on their own).
    #[test]
    fn a_compounds_row_states_each_tires_peaks() {
        let dir =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/rig-table3-predict");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("predict.json")).unwrap())
                .unwrap();
        assert_eq!(v["sweep"]["column"], "slip");
        let got = super::compounds_summary(&dir);
        let tires = v["tires"].as_object().unwrap();
        assert_eq!(got.len(), tires.len());
        for (line, (t, r)) in got.iter().zip(tires) {
            let mus: Vec<f64> = r["points"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p["mu"].as_f64().unwrap())
                .collect();
            let lo = mus.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = mus.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let m = |x: f64| crate::format::short(x).replace('-', "−");
            assert!(line.starts_with(&format!("{t} at ")), "{line}");
            assert!(
                line.contains(&format!("braking peak μ {} (", m(lo))),
                "{line}"
            );
            assert!(
                line.contains(&format!("traction peak {} (", m(hi))),
                "{line}"
            );
        }
    }

    /// A sensitivity row states the bottom line: μ_total's change for +10 % of each
    /// input per tire (only μ_total's rows), then the largest (issue 32: the cell was
    /// empty).
    #[test]
    fn a_sensitivity_row_states_its_bottom_line() {
        let dir = std::env::temp_dir().join(format!("atiim-index-sens-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("percent_changes.csv"),
            "tire,output,input,plus10_pct\nB,mu_total,E,-1.9\nB,mu_visc,E,-7.3\nB,mu_total,d,-6.7\nC,mu_total,E,2.5\n",
        )
        .unwrap();
        assert_eq!(
            super::sensitivity_summary(&dir),
            vec![
                "B: +10 % of each → μ_total E −1.9 %, d −6.7 %".to_string(),
                "C: +10 % of each → μ_total E +2.5 %".to_string(),
                "most sensitive: μ_total of B to d (−6.7 %)".to_string(),
            ]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
