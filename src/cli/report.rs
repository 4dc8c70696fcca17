//! `atiim report [--root DIR] [--force]`: rebuilds every report under `reports/`
//! whose inputs changed, then writes `reports/index.md` and `reports/index.html`.
//!
//! Each experiment in `DIR/experiments/*.toml` makes a fit report (unless it only
//! has a [sensitivity] table) and, with a [sensitivity] table, a sensitivity report;
//! fits are made first, since a sensitivity study may hold a fit's `params.toml`.
//! A report is rebuilt when its `inputs-KIND.json` (hashes of the experiment, campaign,
//! maps, compounds, fixed parameters and the program version) differs from the
//! current inputs, or with `--force`.

use super::fit::FitArgs;
use super::sensitivity::SensitivityArgs;
use super::CliError;
use crate::io::atomic::write_atomic;
use crate::io::experiment::{self, Experiment};
use crate::report::provenance::{campaign_of, provenance, record, recorded};
use clap::Args;
use serde_json::Value;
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
    status: String,
}

fn experiments(root: &Path) -> Result<Vec<Experiment>, CliError> {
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
    files
        .iter()
        .map(|f| experiment::read(f).map_err(CliError::from))
        .collect()
}

pub fn run(a: &ReportArgs) -> Result<bool, CliError> {
    let exps = experiments(&a.root)?;
    let mut entries = Vec::new();
    let mut ok = true;
    // Fits first, then sensitivity studies.
    for pass in ["fit", "sensitivity"] {
        for e in &exps {
            let (dir, wanted) = match pass {
                "fit" => (e.out.clone(), e.wants_fit),
                _ => (
                    e.sensitivity
                        .as_ref()
                        .map(|s| s.out.clone())
                        .unwrap_or_default(),
                    e.sensitivity.is_some(),
                ),
            };
            if !wanted {
                continue;
            }
            let Some(camp) = campaign_of(e) else {
                eprintln!(
                    "report {}: {pass}: its campaign has errors (atiim validate {})",
                    e.name,
                    e.campaign.display()
                );
                entries.push(Entry {
                    experiment: e.name.clone(),
                    kind: if pass == "fit" { "fit" } else { "sensitivity" },
                    dir,
                    status: "campaign has errors".into(),
                });
                ok = false;
                continue;
            };
            let now = provenance(e, &camp, pass)?;
            let stale = a.force || recorded(&dir, pass).as_ref() != Some(&now);
            let mut status = "up to date".to_string();
            if stale {
                eprintln!(
                    "report {}: {pass}: inputs changed, rebuilding {}",
                    e.name,
                    dir.display()
                );
                let result = match pass {
                    "fit" => super::fit::run(&FitArgs {
                        experiment: e.file.clone(),
                        out: Some(dir.clone()),
                    }),
                    _ => super::sensitivity::run(&SensitivityArgs {
                        experiment: e.file.clone(),
                        shard: None,
                        merge: false,
                        out: Some(dir.clone()),
                    })
                    .map(|()| true),
                };
                match result {
                    Ok(good) => {
                        record(&dir, pass, &now)?;
                        status = if good {
                            "rebuilt".into()
                        } else {
                            "rebuilt (a tire failed)".into()
                        };
                        ok &= good;
                    }
                    Err(err) => {
                        eprintln!("report {}: {pass}: {err}", e.name);
                        status = format!("failed: {err}");
                        ok = false;
                    }
                }
            } else {
                eprintln!("report {}: {pass}: up to date", e.name);
            }
            entries.push(Entry {
                experiment: e.name.clone(),
                kind: if pass == "fit" { "fit" } else { "sensitivity" },
                dir,
                status: status.clone(),
            });
        }
    }
    write_index(&a.root.join("reports"), &entries)?;
    for en in &entries {
        println!("{:<24} {:<12} {}", en.experiment, en.kind, en.status);
    }
    Ok(ok)
}

fn rel(from: &Path, to: &Path) -> String {
    crate::io::relative_path(to, from)
        .to_string_lossy()
        .replace('\\', "/")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Per-tire status and identified inputs of a fit report.
fn fit_summary(dir: &Path) -> Vec<(String, String, Vec<String>)> {
    let Some(v) = std::fs::read_to_string(dir.join("fit.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
    else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let Some(tires) = v["tires"].as_object() {
        for (tire, t) in tires {
            let mut ps = Vec::new();
            if let Some(params) = t["params"].as_object() {
                for (name, p) in params {
                    if p["vary"] != Value::Bool(true) {
                        continue;
                    }
                    let val = p["value"].as_f64().unwrap_or(f64::NAN);
                    let s = match (p["identifiable"].as_bool(), p["stderr"].as_f64()) {
                        (Some(true), Some(se)) => format!("{name} = {val:.4e} ± {se:.2e}"),
                        _ => format!("{name}: not identifiable"),
                    };
                    ps.push(s);
                }
            }
            out.push((
                tire.clone(),
                t["status"].as_str().unwrap_or("?").to_string(),
                ps,
            ));
        }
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

fn write_index(reports: &Path, entries: &[Entry]) -> Result<(), CliError> {
    let mut md = String::from("# atiim reports\n\nMade by `atiim report`; each report is rebuilt when its inputs (`inputs-KIND.json`) change.\n\n");
    let _ = writeln!(
        md,
        "| experiment | kind | status | identified inputs | report |\n|---|---|---|---|---|"
    );
    let mut html = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>atiim reports</title>\n<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:4px 8px;vertical-align:top}img{width:360px;border:1px solid #eee;margin:4px}section{margin-top:2em}</style></head><body>\n<h1>atiim reports</h1>\n<p>Made by <code>atiim report</code>; each report is rebuilt when its inputs change.</p>\n<table><tr><th>experiment</th><th>kind</th><th>status</th><th>identified inputs</th><th>report</th></tr>\n",
    );
    for e in entries {
        let main = if e.kind == "fit" {
            "report.md"
        } else {
            "summary.md"
        };
        let link = rel(reports, &e.dir.join(main));
        // The HTML index links a fit's report.html (pictures in a browser) where it exists.
        let html_main = if e.kind == "fit" && e.dir.join("report.html").is_file() {
            "report.html"
        } else {
            main
        };
        let html_link = rel(reports, &e.dir.join(html_main));
        let ident: Vec<String> = if e.kind == "fit" {
            fit_summary(&e.dir)
                .into_iter()
                .map(|(t, s, ps)| format!("{t} ({s}): {}", ps.join(", ")))
                .collect()
        } else {
            Vec::new()
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | [{main}]({link}) |",
            e.experiment,
            e.kind,
            e.status,
            ident.join("<br>")
        );
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td><a href=\"{}\">{html_main}</a></td></tr>",
            esc(&e.experiment),
            e.kind,
            esc(&e.status),
            ident.iter().map(|s| esc(s)).collect::<Vec<_>>().join("<br>"),
            esc(&html_link)
        );
    }
    html.push_str("</table>\n");
    for e in entries {
        let pics = pictures(&e.dir);
        if pics.is_empty() {
            continue;
        }
        let _ = writeln!(
            html,
            "<section><h2>{} — {}</h2>",
            esc(&e.experiment),
            e.kind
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
    html.push_str(
        "<p id=\"render-check\">(pictures not checked: scripts are off)</p>\n<script>window.addEventListener('load',function(){var i=Array.prototype.slice.call(document.images);var z=i.filter(function(x){var r=x.getBoundingClientRect();return !(x.naturalWidth>0&&r.width>0&&r.height>0);});document.getElementById('render-check').textContent='images='+i.length+' zero='+z.length;});</script>\n</body></html>\n",
    );
    write_atomic(&reports.join("index.md"), md.as_bytes())?;
    write_atomic(&reports.join("index.html"), html.as_bytes())?;
    Ok(())
}
