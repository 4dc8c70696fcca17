//! `atiim validate PATH`: checks a campaign (its folder, `campaign.toml` or
//! `tests.csv`), a compounds file, an experiment (and the campaign it names), a
//! comparison (and the experiments it names) or an import recipe (every check
//! `atiim import` makes before it reads a record) and lists every problem with file
//! and line.
//! Exit 1 if any is an error; warnings alone exit 0.

use super::CliError;
use crate::calibrate::experiment;
use crate::io::campaign::{self, Problems};
use crate::io::compounds;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// A campaign folder, its campaign.toml or tests.csv, a compounds file, a params file, a plan's candidates file, an experiment, or a comparison
    pub path: PathBuf,
}

/// What PATH names.
enum Target {
    Campaign(PathBuf),
    Compounds(PathBuf),
    /// A params.toml (`[tire.T]` tables of model inputs, as `atiim fit` writes it)
    Params(PathBuf),
    /// A plan's candidates file (`[[conditions]]` blocks, no `out`)
    Candidates(PathBuf),
    Experiment(PathBuf),
    /// A comparison file (`experiments = [...]`, as `atiim report` reads comparisons/*.toml)
    Comparison(PathBuf),
    /// An import recipe (`[[run]]` tables, as `atiim import` reads it)
    Recipe(PathBuf),
}

fn classify(path: &Path) -> Result<Target, CliError> {
    if path.is_dir() {
        return Ok(Target::Campaign(path.to_path_buf()));
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let parent = || {
        path.parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    };
    if name == "campaign.toml" || name == "tests.csv" {
        return Ok(Target::Campaign(parent()));
    }
    if name.ends_with(".toml") {
        let text = crate::io::read_text(path)?;
        // An import recipe: one `[[run]]` table per test (no other file has them).
        if text.lines().any(|l| {
            l.trim_start()
                .strip_prefix("[[")
                .and_then(|r| r.split_once("]]"))
                .is_some_and(|(n, _)| n.trim() == "run")
        }) {
            return Ok(Target::Recipe(path.to_path_buf()));
        }
        if text.lines().any(|l| l.trim_start().starts_with("[tire.")) {
            // A compounds file describes materials ([tire.T.props] rows, densities);
            // a params file holds model inputs (f = …, d = …, not_identified).
            let compounds = text.contains(".props") || text.contains("density_kg_m3");
            let key = |l: &str| l.split('=').next().map(|k| k.trim().to_string());
            let params = !compounds
                && text
                    .lines()
                    .filter(|l| !l.trim_start().starts_with('#'))
                    .any(|l| {
                        key(l).is_some_and(|k| {
                            k == crate::io::params::NOT_IDENTIFIED
                                || crate::model::inputs::Param::from_name(&k).is_some()
                        })
                    });
            return Ok(if params {
                Target::Params(path.to_path_buf())
            } else {
                Target::Compounds(path.to_path_buf())
            });
        }
        let has = |key: &str| {
            text.lines()
                .any(|l| l.split('=').next().is_some_and(|k| k.trim() == key))
        };
        // A synth design has [[conditions]] too, but also out/[truth].
        if text.lines().any(|l| l.trim() == "[[conditions]]") && !has("out") {
            return Ok(Target::Candidates(path.to_path_buf()));
        }
        // A comparison names experiments, not a campaign.
        if has("experiments") {
            return Ok(Target::Comparison(path.to_path_buf()));
        }
        if text.lines().any(|l| l.trim_start().starts_with("campaign")) {
            return Ok(Target::Experiment(path.to_path_buf()));
        }
    }
    Err(CliError::Input(format!(
        "{}: not a campaign folder, campaign.toml, tests.csv, compounds file, params file, candidates file, experiment, comparison or import recipe",
        path.display()
    )))
}

/// Checks PATH; prints every problem; Ok(true) when there is no error.
pub fn check(path: &Path) -> Result<Problems, CliError> {
    Ok(match classify(path)? {
        // As a fit loads it: what `fit` would refuse (a load in kN against its map, …)
        // is an error here too, not a warning that lets `valid` through.
        Target::Campaign(dir) => {
            let (camp, mut p) = campaign::load_for(&dir, campaign::Purpose::Fit);
            if let Some(c) = &camp {
                free_rolling_problems(c, &mut p);
            }
            p
        }
        Target::Recipe(file) => recipe_problems(&file),
        // A params file as `fixed =` and `simulate --params` read it; inputs it marks
        // as not identified are named (an experiment then needs
        // fixed_allow_unidentified = true to use it as `fixed`).
        Target::Params(file) => {
            let mut p = Problems::default();
            match crate::io::params::read_marked(&file) {
                Err(e) => p.0.push(e.into()),
                Ok((_, marks)) => {
                    for (tire, (line, ps)) in marks.iter().filter(|(_, (_, ps))| !ps.is_empty()) {
                        let names: Vec<&str> = ps.iter().map(|p| p.name()).collect();
                        p.warn(
                            &file,
                            Some(*line),
                            format!(
                                "tire.{tire}: {} not identified by the fit that wrote this file (no value here); an experiment using it as `fixed` needs fixed_allow_unidentified = true",
                                names.join(", ")
                            ),
                        );
                    }
                }
            }
            p
        }
        // Candidates as `atiim plan` reads them: every block's values, the limits.
        Target::Candidates(file) => {
            let mut p = Problems::default();
            match crate::plan::candidates::read(&file) {
                Err(crate::plan::PlanError::Io(e)) => p.0.push(e.into()),
                Err(e) => p.error(&file, None, e.to_string()),
                Ok(_) => {}
            }
            p
        }
        Target::Compounds(file) => {
            let mut p = Problems::default();
            if let Err(e) = compounds::read(&file) {
                p.0.push(e.into());
            }
            p
        }
        // An experiment: the file itself, then the campaigns it names (with their maps).
        Target::Experiment(file) => match experiment::read(&file) {
            Err(e) => Problems(vec![e.into()]),
            Ok(exp) => {
                let (mut p, inputs_read) = experiment_problems(&exp);
                command_checks(&exp, inputs_read, &mut p);
                // Each output folder belongs to one report of the project (`report`
                // refuses both): name the others that write one of this experiment's.
                let reg = super::owners::registry(&crate::report::provenance::project_root(&file));
                for (kind, dir) in super::owners::reports_of(&exp) {
                    if let Some(why) = super::owners::owned_by_another(&reg, &file, kind, &dir) {
                        p.error(&file, None, format!("{kind}: {why}"));
                    }
                }
                p
            }
        },
        Target::Comparison(file) => comparison_problems(&file),
    })
}

/// Free-rolling tests whose |F_x|/F_z is above
/// [`crate::io::checks::plausibility::FREE_ROLLING_FX_FZ_MAX`]: an error each in a
/// measured campaign; one warning in a synthetic one, whose forces are the model's
/// (its direct observation gives a free-rolling test μ_total·F_z, docs/model.md §7).
fn free_rolling_problems(c: &campaign::Campaign, p: &mut Problems) {
    use crate::io::checks::plausibility::{free_rolling_force, FREE_ROLLING_FX_FZ_MAX};
    let file = c.dir.join("tests.csv");
    let found: Vec<(usize, String)> = c
        .tests
        .iter()
        .filter_map(|t| {
            free_rolling_force(t.mode, t.fx, t.load, FREE_ROLLING_FX_FZ_MAX)
                .map(|m| (t.line, format!("test {}: {m}", t.id)))
        })
        .collect();
    campaign::implausible_rows(
        p,
        &file,
        c.meta.synthetic,
        found,
        "free-rolling tests",
        "the campaign is synthetic, its forces are the model's",
    );
}

/// An import recipe: every check `atiim import` makes before it reads a record
/// (the recipe's keys and values, its files, the output folder), and the warning
/// the import gives when no repeatability is stated.
fn recipe_problems(file: &Path) -> Problems {
    let mut p = Problems::default();
    let r = match crate::io::import::recipe::read(file) {
        Ok(r) => r,
        Err(errors) => {
            p.0.extend(errors.into_iter().map(Into::into));
            return p;
        }
    };
    if let Some(out) = &r.out {
        if let Err(e) = crate::io::import::campaign::check_out(&r, out, false) {
            p.0.push(e.into());
        }
    }
    let without = r
        .runs
        .iter()
        .filter(|run| run.repeatability.is_none())
        .count();
    if without > 0 {
        p.warn(
            file,
            None,
            format!(
                "{without} of {} runs state no `repeatability`: their fx_sigma_N will hold the within-run noise only",
                r.runs.len()
            ),
        );
    }
    p
}

/// What an experiment's fit reads and checks before any work: the campaigns it
/// names (with their maps), its analysis tables, something to fit, the solver keys
/// of [fit], the fixed file, the tires it names. Also whether its inputs read
/// without error (the campaigns and the fixed file).
fn experiment_problems(exp: &experiment::Experiment) -> (Problems, bool) {
    let file = &exp.file;
    let mut p = Problems::default();
    let mut camps = Vec::new();
    for c in &exp.campaigns {
        let (camp, q) = campaign::load_for(c, campaign::Purpose::Fit);
        p.0.extend(q.0);
        camps.extend(camp);
    }
    // Each analysis table, checked by the module that reads it.
    for e in analysis_table_errors(exp) {
        p.0.push(e.into());
    }
    // Something to fit, and the solver keys of [fit], checked as the fit will
    // check them.
    if exp.wants_fit {
        if let Err(e) = exp.check_something_to_fit() {
            p.0.push(e.into());
        }
    }
    let free: Vec<_> = exp.parameters.iter().filter(|s| s.vary).copied().collect();
    if let Err(crate::calibrate::CalibrationError::Io(e)) =
        crate::calibrate::settings::lm_settings(exp, &free)
    {
        p.0.push(e.into());
    }
    // The fixed file, checked as fit checks it (tires it lacks, inputs it
    // marks as not identified).
    let mut inputs_read = camps.len() == exp.campaigns.len();
    let tires = exp
        .tires
        .clone()
        .unwrap_or_else(|| crate::calibrate::fit::campaign_tires(&camps));
    let mut sets = crate::io::params::ParamSets::new();
    if exp.fixed.is_some() && inputs_read {
        match exp.fixed_sets_for(&tires) {
            Err(e) => {
                p.0.push(e.into());
                inputs_read = false;
            }
            Ok(held) => {
                // what the fixed file leaves free, and the warnings of the fit that wrote it
                if exp.wants_fit {
                    match exp.free_after_fixed(&held, &tires) {
                        Err(e) => p.0.push(e.into()),
                        Ok(ws) => {
                            for (_, line, w) in ws {
                                p.warn(file, line, w);
                            }
                        }
                    }
                }
                sets = held;
            }
        }
    }
    if let (true, Some(tires)) = (camps.len() == exp.campaigns.len(), &exp.tires) {
        for t in tires
            .iter()
            .filter(|t| !camps.iter().any(|c| c.tests.iter().any(|x| &x.tire == *t)))
        {
            let names: Vec<&str> = camps.iter().map(|c| c.meta.name.as_str()).collect();
            p.error(
                file,
                exp.tires_line,
                format!("tires: `{t}` has no test in campaign {}", names.join(" + ")),
            );
        }
    }
    // With everything above clean, each tire's problem prepared as the fit prepares
    // it (its inputs resolved, free and held split), so that validate says what fit
    // says before its first evaluation: a brush observation's force of the wrong
    // sign, fewer rows than free inputs, a start outside its bounds.
    if exp.wants_fit && inputs_read && p.errors().next().is_none() {
        prepare_problems(exp, &camps, &tires, &sets, &mut p);
    }
    (p, inputs_read)
}

/// [`crate::calibrate::fit::prepare`] for every tire the experiment fits (`tires`,
/// held per the fixed file's `sets` already read), each error a problem of the
/// experiment.
fn prepare_problems(
    exp: &experiment::Experiment,
    camps: &[campaign::Campaign],
    tires: &[String],
    sets: &crate::io::params::ParamSets,
    p: &mut Problems,
) {
    for t in tires {
        match crate::calibrate::fit::prepare(exp, camps, t, sets.get(t)) {
            Ok(prepared) => {
                // what the fit will warn of, said before it runs
                if let Some(w) = crate::calibrate::fit::rolling_sign_warning(exp, &prepared.tests) {
                    p.warn(&exp.file, None, format!("tire {t}: {w}"));
                }
            }
            Err(crate::calibrate::CalibrationError::Io(e)) => p.0.push(e.into()),
            Err(e) => error_in(p, &exp.file, e.to_string()),
        }
    }
}

/// A comparison file as `atiim report` and `atiim compare` take it: the file
/// itself, each experiment it names (read, and what its fit checks first), the
/// comparison's own checks (one campaign, distinct names, a tire every experiment
/// fits), an `out` holding none of its inputs, and an `out` no other report of the
/// project owns.
fn comparison_problems(file: &Path) -> Problems {
    let spec = match crate::compare::spec::read(file) {
        Ok(s) => s,
        Err(e) => return Problems(vec![e.into()]),
    };
    let text = crate::io::read_text(file).unwrap_or_default();
    let mut p = Problems::default();
    let mut exps = Vec::new();
    for f in &spec.experiments {
        match super::read_experiment(f) {
            Err(e) => {
                // the line naming it in the comparison, and the experiment's own error
                let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
                let line = name
                    .and_then(|n| text.find(&n))
                    .or_else(|| text.find("experiments"))
                    .map(|at| crate::io::line_of(&text, at));
                p.error(
                    &spec.file,
                    line,
                    format!("experiments: {} cannot be compared: {e}", f.display()),
                );
            }
            Ok(exp) => {
                for exp in spec.fitted(exp) {
                    let (q, _) = experiment_problems(&exp);
                    // experiments on one campaign report its problems once
                    for x in q.0 {
                        if !p.0.iter().any(|y| y.to_string() == x.to_string()) {
                            p.0.push(x);
                        }
                    }
                    exps.push(exp);
                }
            }
        }
    }
    if spec.campaigns.is_empty()
        && exps.len() == spec.experiments.len()
        && p.errors().next().is_none()
    {
        match crate::compare::check(&exps) {
            Err(crate::compare::CompareError::Io(e)) => p.0.push(e.into()),
            Err(e) => error_in(&mut p, &spec.file, e.to_string()),
            Ok((_, warnings)) => {
                for w in warnings {
                    p.warn(&spec.file, None, w);
                }
            }
        }
    }
    if let Err(e) = super::compare::refuse_out_holding_inputs(&exps, &spec.out) {
        error_in(&mut p, &spec.file, e.to_string());
    }
    let reg = super::owners::registry(&crate::report::provenance::project_root(file));
    if let Some(why) = super::owners::owned_by_another(&reg, file, "compare", &spec.out) {
        p.error(&spec.file, None, format!("compare: {why}"));
    }
    p
}

/// The checks `fit` and `sensitivity` make of an experiment after reading it and
/// before any work, run by the code they run: `fit`'s refusal of an `out` that holds
/// one of its inputs, and the studies as `sensitivity` builds them (each range on
/// each test's own values, the tests it names). The studies read the campaigns and
/// the fixed file again, so they run only when those read without error
/// (`inputs_read`), whose errors are listed already.
fn command_checks(exp: &experiment::Experiment, inputs_read: bool, p: &mut Problems) {
    if exp.wants_fit {
        if let Err(e) = super::fit::refuse_out_holding_inputs(exp, &exp.out) {
            error_in(p, &exp.file, e.to_string());
        }
    }
    let table = crate::sensitivity::settings::SensitivitySettings::read(exp);
    if inputs_read && matches!(table, Ok(Some(_))) {
        match crate::sensitivity::studies(exp) {
            Err(crate::calibrate::CalibrationError::Io(e)) => p.0.push(e.into()),
            Err(e) => error_in(p, &exp.file, e.to_string()),
            Ok(_) => {}
        }
    }
}

/// A command's message about `file` as a problem of it: the message without the
/// `FILE: ` it starts with, which the problem prints.
fn error_in(p: &mut Problems, file: &Path, message: String) {
    let message = match message.strip_prefix(&format!("{}: ", file.display())) {
        Some(rest) => rest.to_string(),
        None => message,
    };
    p.error(file, None, message);
}

/// The errors of an experiment's `[sensitivity]`, `[plan]` and `[posterior]` tables,
/// each found by the parser its command uses (`[fit]`'s stop the read itself).
pub(crate) fn analysis_table_errors(exp: &experiment::Experiment) -> Vec<crate::io::IoError> {
    let mut errors = Vec::new();
    errors.extend(crate::sensitivity::settings::SensitivitySettings::read(exp).err());
    errors.extend(crate::plan::settings::PlanTable::read(exp).err());
    if exp.tables.contains(&"posterior") {
        errors.extend(crate::posterior::settings::posterior_settings(exp).err());
    }
    errors
}

pub fn run(a: &ValidateArgs) -> Result<bool, CliError> {
    let problems = check(&a.path)?;
    for p in &problems.0 {
        eprintln!("{p}");
    }
    let (e, w) = (problems.errors().count(), problems.warnings().count());
    if e == 0 {
        println!(
            "{}: valid ({w} warning{})",
            a.path.display(),
            if w == 1 { "" } else { "s" }
        );
    } else {
        println!(
            "{}: {e} error{}, {w} warning{}",
            a.path.display(),
            if e == 1 { "" } else { "s" },
            if w == 1 { "" } else { "s" }
        );
    }
    Ok(e == 0)
}
