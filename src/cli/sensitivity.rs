//! `atiim sensitivity EXPERIMENT.toml [--shard i/n | --merge]`: Sobol, Morris and
//! local sensitivities of the [sensitivity] table's outputs to its inputs, per tire.
//!
//! `--shard i/n` evaluates only slice i (1-based) of the Sobol design's rows and
//! writes them to `OUT/shards/`; `--merge` reads all slices, checks that every row
//! is there exactly once, and writes the same results as a single run.

use super::CliError;
use crate::io::atomic::write_atomic;
use crate::io::{read_text, IoError};
use crate::report::provenance::{campaigns_of, provenance};
use crate::report::sensitivity::write_sensitivity;
use crate::sensitivity::{analyse, shard, sobol, sobol_rows, studies};
use clap::Args;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, Args)]
pub struct SensitivityArgs {
    /// The experiment file with a [sensitivity] table
    pub experiment: PathBuf,
    /// Evaluate slice I of N of the Sobol rows (e.g. 2/8) and write it to OUT/shards
    #[arg(long, conflicts_with = "merge", value_parser = shard_arg)]
    pub shard: Option<String>,
    /// Combine the slices in OUT/shards into the results
    #[arg(long)]
    pub merge: bool,
    /// Output folder (default: the table's `out`)
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `--shard` checked by the argument parser, so that `--shard 3/2` is a usage error
/// (exit 2) naming the flag.
fn shard_arg(s: &str) -> Result<String, String> {
    parse_shard(s)
        .map(|_| s.to_string())
        .map_err(|e| e.to_string())
}

fn parse_shard(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || CliError::Input(format!("--shard {s}: expected I/N with 1 ≤ I ≤ N"));
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if i == 0 || i > n {
        return Err(bad());
    }
    Ok((i, n))
}

/// Rows of slice i (1-based) of n over m rows.
pub fn slice(i: usize, n: usize, m: usize) -> std::ops::Range<usize> {
    (i - 1) * m / n..i * m / n
}

pub fn run(a: &SensitivityArgs) -> Result<(), CliError> {
    let exp = super::read_experiment(&a.experiment)?;
    let (studies, spec) = studies(&exp)?;
    // What every shard of this design must carry (see sensitivity::shard).
    let inputs = if a.shard.is_some() || a.merge {
        let camps = campaigns_of(&exp).ok_or_else(|| {
            CliError::Input(format!(
                "{}: a campaign of it has errors",
                exp.file.display()
            ))
        })?;
        // The inputs' contents, not their paths: shards may run from other folders.
        let p = provenance(&exp, &camps, "sensitivity")?;
        let mut hashes: Vec<&str> = p.inputs.values().map(String::as_str).collect();
        hashes.sort_unstable();
        format!("{} {}", p.program, hashes.join(" "))
    } else {
        String::new()
    };
    let header =
        |s: &crate::sensitivity::Study, m: usize| -> Result<shard::ShardHeader, CliError> {
            Ok(shard::ShardHeader {
                tire: s.tire.clone(),
                design: shard::design_hash(&[
                    &inputs,
                    // Without `out`, a path that depends on the working folder
                    &format!(
                        "{:?}",
                        crate::sensitivity::settings::SensitivitySettings {
                            out: PathBuf::new(),
                            ..spec.clone()
                        }
                    ),
                    &s.tire,
                    &format!("{:?} {:?}", s.inputs, s.own),
                ]),
                of: m,
                outputs: s.outputs.iter().map(|o| o.name().to_string()).collect(),
            })
        };
    let out = a.out.clone().unwrap_or_else(|| spec.out.clone());
    let _lock = super::owners::claim_out(&exp.file, "sensitivity", &out, None)?;
    let shards = out.join("shards");
    let mut all_rows = Vec::new();
    for s in &studies {
        let k = s.inputs.len();
        let m = sobol::design_rows(spec.samples, k, spec.replicates);
        let done = AtomicUsize::new(0);
        let report = |tire: &str, range: &std::ops::Range<usize>| {
            eprintln!(
                "sensitivity {}: tire {tire}: rows {}..{} of {m} ({} model runs)",
                exp.name,
                range.start,
                range.end,
                range.len()
            );
        };
        if let Some(sh) = &a.shard {
            let (i, n) = parse_shard(sh)?;
            let range = slice(i, n, m);
            report(&s.tire, &range);
            let rows = sobol_rows(s, &spec, range.clone(), &done);
            write_atomic(
                &shards.join(format!("{}-{i}-of-{n}.csv", s.tire)),
                shard::to_text(&header(s, m)?, i, n, range, &rows).as_bytes(),
            )?;
            continue;
        }
        let rows = if a.merge {
            read_shards(&shards, &header(s, m)?)?
        } else {
            report(&s.tire, &(0..m));
            let bar = super::progress::Progress::new(
                format!("sensitivity {}: tire {}", exp.name, s.tire),
                m as u64,
            );
            let rows = std::thread::scope(|scope| {
                let h = scope.spawn(|| sobol_rows(s, &spec, 0..m, &done));
                while !h.is_finished() {
                    std::thread::sleep(std::time::Duration::from_millis(200));
                    bar.set(done.load(Ordering::Relaxed) as u64);
                }
                h.join().expect("the evaluation thread does not panic")
            });
            bar.finish();
            rows
        };
        all_rows.push(rows);
    }
    if a.shard.is_some() {
        eprintln!(
            "wrote shard {} to {}",
            a.shard.as_deref().unwrap_or(""),
            shards.display()
        );
        return Ok(());
    }
    let results: Vec<_> = studies
        .iter()
        .zip(&all_rows)
        .map(|(s, y)| analyse(s, &spec, y))
        .collect();
    // A study at the inputs of a fit that does not describe its data says so first.
    let held = match &exp.fixed {
        Some(f) => {
            let w = crate::io::params::fit_warnings(f)?;
            for line in &w {
                eprintln!("warning: the held inputs of {}: {line}", f.display());
            }
            Some((f.display().to_string(), w))
        }
        None => None,
    };
    let written = write_sensitivity(&out, &spec, &studies, &results, &held)?;
    eprintln!(
        "wrote {} files to {} (computed on {} thread(s))",
        written.len(),
        out.display(),
        rayon::current_num_threads()
    );
    // the bottom line first: the answer in percent (summary.md opens with it too)
    for l in crate::report::sensitivity::bottom_line(&studies, &results) {
        println!("{l}");
    }
    println!(
        "Sobol indices ± 95 % half-width ({})",
        crate::report::sensitivity::interval_label(&spec)
    );
    for (s, r) in studies.iter().zip(&results) {
        println!("tire {} ({} runs):", s.tire, r.runs);
        for (oi, o) in s.outputs.iter().enumerate() {
            let so = &r.sobol[oi];
            let half = |ci: (f64, f64)| 0.5 * (ci.1 - ci.0);
            let parts: Vec<String> = s
                .inputs
                .iter()
                .enumerate()
                .map(|(j, inp)| {
                    format!(
                        "{} S1 {:.4}±{:.4} ST {:.4}±{:.4}",
                        inp.param.name(),
                        so.first[j],
                        half(so.first_ci[j]),
                        so.total[j],
                        half(so.total_ci[j])
                    )
                })
                .collect();
            println!("  {:<12} {}", o.name(), parts.join(" | "));
        }
    }
    Ok(())
}

/// All rows of a tire's shards, checked: every file parses exactly and belongs to
/// this design, and each row of the design is in exactly one of them.
fn read_shards(
    dir: &std::path::Path,
    want: &shard::ShardHeader,
) -> Result<Vec<Vec<f64>>, CliError> {
    let (tire, m) = (&want.tire, want.of);
    let mut rows: Vec<Option<Vec<f64>>> = vec![None; m];
    let prefix = format!("{tire}-");
    let entries = std::fs::read_dir(dir).map_err(|source| IoError::Os {
        file: dir.to_path_buf(),
        action: "cannot read the shards",
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name().is_some_and(|n| {
                let n = n.to_string_lossy();
                n.starts_with(&prefix) && n.ends_with(".csv")
            })
        })
        .collect();
    files.sort();
    for f in &files {
        let text = read_text(f)?;
        for (r, vals) in shard::parse(&text, f, want)? {
            if rows[r].is_some() {
                return Err(CliError::Io(IoError::in_file(
                    f,
                    format!("row {r} is also in another shard"),
                )));
            }
            rows[r] = Some(vals);
        }
    }
    let missing = rows.iter().filter(|r| r.is_none()).count();
    if missing > 0 {
        return Err(CliError::Input(format!(
            "{}: tire {tire}: {missing} of {m} design rows are in no shard",
            dir.display()
        )));
    }
    Ok(rows.into_iter().map(|r| r.expect("checked")).collect())
}
