//! `atiim compare A.toml B.toml … [--out DIR]`: fits experiments on one campaign
//! and scores them per tire (χ², reduced χ², AIC, AICc, BIC, leave-one-condition-out
//! cross-validation); writes compare.json, compare.md, compare.html and a panel grid
//! per tire. Exit 0 when written, 1 on bad input (the message names the file).

use super::CliError;
use crate::calibrate::Experiment;
use crate::compare::record::{CompareRecord, Firsts};
use crate::compare::{compare, n_refits, CompareError, Progress};
use crate::report::compare::write_compare_report;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Two or more experiment files on one campaign
    #[arg(required = true)]
    pub experiments: Vec<PathBuf>,
    /// Report folder (default: `compare-<name>-vs-<name>…` beside the first
    /// experiment's `out`; with `--campaign`, `compare-<name>-on-<A>-vs-<B>`)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Compare campaigns instead: one experiment fitted on each of two campaign
    /// folders (`--campaign A --campaign B`, the experiment's own `campaign`
    /// replaced), and per tire and input the shift, its standard error, z and a
    /// verdict
    #[arg(long = "campaign", value_name = "CAMPAIGN")]
    pub campaigns: Vec<PathBuf>,
}

impl From<CompareError> for CliError {
    fn from(e: CompareError) -> Self {
        match e {
            CompareError::Calibration(e) => e.into(),
            CompareError::Io(e) => CliError::Io(e),
            CompareError::Refused(m) => CliError::Input(m),
        }
    }
}

/// The default report folder of these experiments.
pub fn default_out(exps: &[Experiment]) -> PathBuf {
    let names: Vec<&str> = exps.iter().map(|e| e.name.as_str()).collect();
    let base = exps
        .first()
        .and_then(|e| e.out.parent())
        .unwrap_or(Path::new("."));
    base.join(format!("compare-{}", names.join("-vs-")))
}

/// Refuses a report folder `out` that holds an input of a compared experiment (its
/// file, fixed file or a campaign): `compare` and `validate` on a comparison.
pub(crate) fn refuse_out_holding_inputs(exps: &[Experiment], out: &Path) -> Result<(), CliError> {
    for e in exps {
        let held: Vec<String> = [Some(&e.file), e.fixed.as_ref()]
            .into_iter()
            .flatten()
            .chain(&e.campaigns)
            .filter(|input| crate::io::is_inside(input, out))
            .map(|input| input.display().to_string())
            .collect();
        if !held.is_empty() {
            return Err(CliError::Input(format!(
                "{}: the comparison's folder {} holds its input(s) {}: choose a folder of its own",
                e.file.display(),
                out.display(),
                held.join(", ")
            )));
        }
    }
    Ok(())
}

pub fn run(a: &CompareArgs) -> Result<bool, CliError> {
    if !a.campaigns.is_empty() {
        return run_campaigns(a);
    }
    let exps: Vec<Experiment> = a
        .experiments
        .iter()
        .map(|f| super::read_experiment(f))
        .collect::<Result<_, _>>()?;
    let out = a.out.clone().unwrap_or_else(|| default_out(&exps));
    refuse_out_holding_inputs(&exps, &out)?;
    let files: Vec<std::path::PathBuf> = exps.iter().map(|e| e.file.clone()).collect();
    let _lock = super::owners::claim_out(&files[0], "compare", &out, Some(&files))?;
    let started = std::time::Instant::now();
    let bar = super::progress::Progress::new("compare", n_refits(&exps));
    let stage = |m: &str| bar.stage(m);
    let tick = || bar.inc();
    let result = compare(
        &exps,
        &Progress {
            stage: &stage,
            tick: &tick,
        },
    );
    bar.finish();
    let cmp = result?;
    for w in &cmp.warnings {
        eprintln!("warning: {}", w.strip_prefix("warning: ").unwrap_or(w));
    }
    let written = crate::io::atomic::write_folder(&out, |d| write_compare_report(&cmp, d))?;
    eprintln!(
        "compare: {} experiments, {} tire(s) in {:.1} s on {} thread(s); wrote {} files to {}",
        cmp.experiments.len(),
        cmp.tires.len(),
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        written.len(),
        out.display()
    );
    let label = |k: &str| match k {
        "reduced_chi2" => "χ²_red",
        "aic" => "AIC",
        "aicc" => "AICc",
        "bic" => "BIC",
        _ => "CV",
    };
    let show = |best: Vec<(&str, Option<usize>)>| {
        best.iter()
            .map(|(k, i)| {
                format!(
                    "{} {}",
                    label(k),
                    i.map_or("—", |i| cmp.experiments[i].name.as_str())
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (k, t) in cmp.tires.iter().enumerate() {
        println!("tire {t}: first by {}", show(cmp.best_on_tire(k)));
        for e in &cmp.experiments {
            let s = &e.scores[k];
            let c = s.criteria.as_ref();
            println!(
                "  {:<24} χ² = {:<12} AICc = {:<12} BIC = {:<12} CV RMS = {}",
                e.name,
                c.map_or("—".into(), |c| format!("{:.4}", c.chi2)),
                c.and_then(|c| c.aicc)
                    .map_or("—".into(), |v| format!("{v:.4}")),
                c.map_or("—".into(), |c| format!("{:.4}", c.bic)),
                s.cv.rms.map_or("—".into(), |v| format!("{v:.4}"))
            );
        }
    }
    if cmp.experiments.iter().any(|e| e.joint.is_some()) {
        println!("joint: first by {}", show(cmp.best_joint()));
    }
    Ok(true)
}

/// The campaigns of a campaign comparison, checked: one experiment, two campaigns.
fn campaign_pair(a: &CompareArgs) -> Result<[PathBuf; 2], CliError> {
    if a.experiments.len() != 1 {
        return Err(CliError::Input(format!(
            "--campaign compares one experiment on two campaigns; {} experiments were given ({})",
            a.experiments.len(),
            a.experiments
                .iter()
                .map(|e| e.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    match a.campaigns.as_slice() {
        [x, y] => Ok([x.clone(), y.clone()]),
        other => Err(CliError::Input(format!(
            "--campaign given {} time(s): give it twice, the first campaign and the second",
            other.len()
        ))),
    }
}

/// `atiim compare EXP --campaign A --campaign B`: the experiment on each campaign,
/// per tire and input the shift and its verdict (compare::campaigns).
fn run_campaigns(a: &CompareArgs) -> Result<bool, CliError> {
    let pair = campaign_pair(a)?;
    let exp = super::read_experiment(&a.experiments[0])?;
    let stem = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "campaign".into())
    };
    let out = a.out.clone().unwrap_or_else(|| {
        exp.out.parent().unwrap_or(Path::new(".")).join(format!(
            "compare-{}-on-{}-vs-{}",
            exp.name,
            stem(&pair[0]),
            stem(&pair[1])
        ))
    });
    let on: Vec<Experiment> = pair
        .iter()
        .map(|c| crate::compare::campaigns::on_campaign(&exp, c))
        .collect();
    refuse_out_holding_inputs(&on, &out)?;
    let files = vec![exp.file.clone()];
    let _lock = super::owners::claim_out(&exp.file, "compare", &out, Some(&files))?;
    let started = std::time::Instant::now();
    let bar = super::progress::Progress::new("compare", 0);
    let stage = |m: &str| bar.stage(m);
    let result = crate::compare::campaigns::compare_campaigns(&exp, &pair, &stage);
    bar.finish();
    let cmp = result?;
    for w in &cmp.warnings {
        eprintln!("warning: {}", w.strip_prefix("warning: ").unwrap_or(w));
    }
    let written = crate::io::atomic::write_folder(&out, |d| {
        crate::report::campaigns::write_campaigns_report(&cmp, d)
    })?;
    eprintln!(
        "compare: {} on {} and {} in {:.1} s; wrote {} files to {}",
        cmp.experiment,
        cmp.names[0],
        cmp.names[1],
        started.elapsed().as_secs_f64(),
        written.len(),
        out.display()
    );
    let record = crate::compare::record::CampaignsRecord::new(&cmp);
    for l in record.bottom_lines() {
        println!("{l}");
    }
    for (t, tr) in &record.tires {
        for (name, s) in &tr.inputs {
            println!(
                "  {t} {name:<6} {} → {}  shift {} ± {}  z = {}  {}",
                crate::format::sig(s.value[0]),
                crate::format::sig(s.value[1]),
                crate::format::sig(s.shift),
                s.shift_stderr.map_or("—".into(), crate::format::sig),
                s.z.map_or("—".into(), crate::format::short),
                s.reason
                    .as_ref()
                    .map_or(s.verdict.clone(), |r| format!("not compared: {r}"))
            );
        }
    }
    Ok(true)
}

/// One comparison `atiim report` made or found current.
pub(crate) struct Reported {
    pub name: String,
    pub dir: PathBuf,
    /// For the index
    pub status: String,
    /// What this run did
    pub done: String,
    pub ok: bool,
    /// The folder its record names inputs relative to (the comparison's project)
    pub root: PathBuf,
}

/// The comparisons of `root/comparisons/*.toml` (none without that folder), each
/// rebuilt when its inputs changed: the comparison file, and every compared
/// experiment's file, campaigns, maps, compounds and fixed parameters, recorded in
/// `inputs-compare.json` of its folder.
pub(crate) fn report_pass(
    root: &Path,
    force: bool,
    registry: &super::owners::Registry,
) -> Vec<Reported> {
    let files = super::owners::toml_files(&root.join("comparisons"));
    files
        .iter()
        .map(|f| {
            let stem = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let spec = match crate::compare::spec::read(f) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("report {}: {e}", f.display());
                    return failed(stem, PathBuf::new(), &e.to_string());
                }
            };
            if let Some(why) =
                super::owners::owned_by_another(registry, &spec.file, "compare", &spec.out)
            {
                eprintln!("report {}: compare: {why}", spec.name);
                return failed(spec.name, spec.out, &why);
            }
            match rebuild(&spec, force) {
                Ok(rebuilt) => Reported {
                    name: spec.name,
                    dir: spec.out,
                    status: "up to date".into(),
                    done: if rebuilt { "rebuilt" } else { "up to date" }.into(),
                    ok: true,
                    root: crate::report::provenance::project_root(&spec.file),
                },
                Err(e) => {
                    eprintln!("report {}: compare: {e}", spec.name);
                    failed(spec.name, spec.out, &e.to_string())
                }
            }
        })
        .collect()
}

fn failed(name: String, dir: PathBuf, why: &str) -> Reported {
    Reported {
        name,
        dir,
        status: format!("failed: {why}"),
        done: "failed".into(),
        ok: false,
        root: PathBuf::new(),
    }
}

/// Rebuilds one comparison if its inputs changed; true when it was rebuilt.
fn rebuild(spec: &crate::compare::spec::ComparisonSpec, force: bool) -> Result<bool, CliError> {
    use crate::report::provenance::{
        campaigns_of, hash_inputs, input_files, invalidate, program, project_root, record,
        recorded, snapshot, stale_because, Provenance,
    };
    // one writer of the folder from its staleness check to its record
    // (crate::io::lock; `run` below takes it again, on this thread)
    let _lock = crate::io::lock::FolderLock::acquire(
        &spec.out,
        &format!("atiim report (comparison {})", spec.file.display()),
    )?;
    // comparisons/NAME.toml: the project is the folder holding comparisons/
    let root = project_root(&spec.file);
    let mut files = vec![spec.file.clone()];
    for f in &spec.experiments {
        let e = super::read_experiment(f)?;
        for e in spec.fitted(e) {
            let camps = campaigns_of(&e).ok_or_else(|| {
                CliError::Input(format!(
                    "a campaign of {} has errors (atiim validate {})",
                    f.display(),
                    f.display()
                ))
            })?;
            files.extend(input_files(&e, &camps, "compare"));
        }
    }
    let now = Provenance {
        kind: "compare".into(),
        program: program("compare"),
        inputs: hash_inputs(&files, &root)?,
        ok: None,
        outputs: Vec::new(),
        output_sha256: Default::default(),
    };
    let dir = &spec.out;
    let why = if force {
        Some("--force".to_string())
    } else {
        stale_because(dir, recorded(dir, "compare").as_ref(), &now)
    };
    let Some(why) = why else {
        eprintln!("report {}: compare: up to date", spec.name);
        return Ok(false);
    };
    eprintln!(
        "report {}: compare: {why}; rebuilding {}",
        spec.name,
        dir.display()
    );
    invalidate(dir, "compare")?;
    let before = snapshot(dir);
    run(&CompareArgs {
        experiments: spec.experiments.clone(),
        out: Some(dir.clone()),
        campaigns: spec.campaigns.clone(),
    })?;
    record(dir, &now, true, &before)?;
    Ok(true)
}

/// The index's summary of a comparison: per tire (and joint), what AICc and the
/// cross-validation rank first.
pub(crate) fn index_summary(dir: &Path) -> Vec<String> {
    // a comparison of campaigns: per tire, what shifted
    if let Some(r) = std::fs::read_to_string(dir.join("campaigns.json"))
        .ok()
        .and_then(|t| crate::compare::record::CampaignsRecord::from_json(&t).ok())
    {
        return r.bottom_lines();
    }
    let Some(record) = std::fs::read_to_string(dir.join("compare.json"))
        .ok()
        .and_then(|t| CompareRecord::from_json(&t).ok())
    else {
        return Vec::new();
    };
    let line = |who: &str, r: &Firsts| {
        let name = |k: &str| r.get(k).cloned().flatten().unwrap_or_else(|| "—".into());
        format!("{who}: AICc → {}, CV → {}", name("aicc"), name("cv_rms"))
    };
    let mut out: Vec<String> = record
        .warnings
        .iter()
        .filter(|w| w.contains("χ²"))
        .map(|w| format!("⚠ {w}"))
        .collect();
    out.extend(
        record
            .ranked_first
            .tires
            .iter()
            .map(|(t, r)| line(&format!("tire {t}"), r)),
    );
    if let Some(j) = &record.ranked_first.joint {
        out.push(line("joint", j));
    }
    out
}
