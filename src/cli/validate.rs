//! `atiim validate PATH`: checks a campaign (its folder, `campaign.toml` or
//! `tests.csv`), a compounds file, or an experiment (and the campaign it names) and
//! lists every problem with file and line.
//! Exit 1 if any is an error; warnings alone exit 0.

use super::CliError;
use crate::io::campaign::{self, Problems};
use crate::io::{compounds, experiment};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// A campaign folder, its campaign.toml or tests.csv, a compounds file, or an experiment
    pub path: PathBuf,
}

/// What PATH names.
enum Target {
    Campaign(PathBuf),
    Compounds(PathBuf),
    Experiment(PathBuf),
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
        if text.lines().any(|l| l.trim_start().starts_with("[tire.")) {
            return Ok(Target::Compounds(path.to_path_buf()));
        }
        if text.lines().any(|l| l.trim_start().starts_with("campaign")) {
            return Ok(Target::Experiment(path.to_path_buf()));
        }
    }
    Err(CliError::Input(format!(
        "{}: not a campaign folder, campaign.toml, tests.csv, compounds file or experiment",
        path.display()
    )))
}

/// Checks PATH; prints every problem; Ok(true) when there is no error.
pub fn check(path: &Path) -> Result<Problems, CliError> {
    Ok(match classify(path)? {
        Target::Campaign(dir) => campaign::load(&dir, true).1,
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
                // every campaign it names, each with its maps
                let mut p = Problems::default();
                let mut camps = Vec::new();
                for c in &exp.campaigns {
                    let (camp, q) = campaign::load(c, true);
                    p.0.extend(q.0);
                    camps.extend(camp);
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
                    crate::calibrate::settings::lm_settings(&exp, &free)
                {
                    p.0.push(e.into());
                }
                // Each output folder belongs to one report of the project (`report`
                // refuses both): name the others that write one of this experiment's.
                let reg = super::report::registry(&crate::report::provenance::project_root(&file));
                for (kind, dir) in super::report::reports_of(&exp) {
                    if let Some(why) = super::report::owned_by_another(&reg, &file, kind, &dir) {
                        p.error(&file, None, format!("{kind}: {why}"));
                    }
                }
                if let (true, Some(tires)) = (camps.len() == exp.campaigns.len(), &exp.tires) {
                    for t in tires
                        .iter()
                        .filter(|t| !camps.iter().any(|c| c.tests.iter().any(|x| &x.tire == *t)))
                    {
                        let names: Vec<&str> = camps.iter().map(|c| c.meta.name.as_str()).collect();
                        p.error(
                            &file,
                            None,
                            format!("tires: `{t}` has no test in campaign {}", names.join(" + ")),
                        );
                    }
                }
                p
            }
        },
    })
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
