//! The crate's layers point one way (issue 23, DEVELOPERS.md): model → parameters → io
//! → resolve → {synth, calibrate, simulate} → {sensitivity, posterior, plan, compare, predict, table2} →
//! export (which hands predict's curves on as Magic Formula files) → report → cli, with `format` a leaf that any layer may use. This test reads every
//! source file's code (comments left out) for `crate::X` and `super::…::X` paths and
//! fails on any reference from a module to one of the same or a higher layer, naming
//! the file and line; and on any cycle between the files of one module.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layer of each top-level module; a module may use only lower layers.
fn layer(module: &str) -> Option<u32> {
    Some(match module {
        "format" | "units" => 0,
        "model" => 1,
        "parameters" => 2,
        "io" => 3,
        "resolve" => 4,
        "synth" | "calibrate" | "simulate" => 5,
        "sensitivity" | "posterior" | "plan" | "compare" | "predict" | "table2" => 6,
        "export" => 7,
        "report" => 8,
        "cli" => 9,
        _ => return None,
    })
}

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a source file below src/: `calibrate/fit.rs` → [calibrate, fit],
/// `calibrate/mod.rs` → [calibrate].
fn module_of(rel: &Path) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let last = parts.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" {
        parts.push(stem.to_string());
    }
    parts
}

/// Each code line (comments and doc comments removed) with its number.
fn code_lines(text: &str) -> Vec<(usize, String)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            let code = match l.find("//") {
                Some(k) => &l[..k],
                None => l,
            };
            (i + 1, code.to_string())
        })
        .filter(|(_, l)| !l.trim().is_empty())
        .collect()
}

/// The module paths a line names: `crate::a::b`, and `super::…` resolved against
/// `here` (the file's module path). Each as its first two segments.
fn references(line: &str, here: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let bytes = line.as_bytes();
    let ident = |s: &str| -> Vec<String> {
        s.split("::")
            .map(|seg| {
                seg.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect::<String>()
            })
            .take_while(|seg| !seg.is_empty())
            .collect()
    };
    for (k, _) in line.match_indices("crate::") {
        if k > 0
            && (bytes[k - 1].is_ascii_alphanumeric()
                || bytes[k - 1] == b'_'
                || bytes[k - 1] == b'$')
        {
            continue;
        }
        out.push(ident(&line[k + "crate::".len()..]));
    }
    for (k, _) in line.match_indices("super::") {
        if k > 0 && (bytes[k - 1] == b':' || bytes[k - 1].is_ascii_alphanumeric()) {
            continue;
        }
        let mut rest = &line[k..];
        let mut base: Vec<String> = here.to_vec();
        while let Some(r) = rest.strip_prefix("super::") {
            base.pop();
            rest = r;
        }
        let mut path = base;
        path.extend(ident(rest));
        out.push(path);
    }
    out
}

#[test]
fn layers_point_one_way_and_no_module_files_form_a_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    let mut upward = Vec::new();
    // file-level edges inside each top-level module: [top, sub] → [top, sub]
    let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        if rel == Path::new("lib.rs") || rel == Path::new("main.rs") {
            continue; // the crate root and the binary name every module
        }
        let here = module_of(rel);
        let top = here[0].clone();
        let Some(mine) = layer(&top) else {
            panic!(
                "{}: module `{top}` has no layer in this test",
                rel.display()
            );
        };
        let text = std::fs::read_to_string(f).unwrap();
        let in_tests = text.find("#[cfg(test)]");
        for (n, line) in code_lines(&text) {
            // unit tests inside a file may use anything
            if in_tests.is_some_and(|k| text[..k].lines().count() < n) {
                continue;
            }
            for r in references(&line, &here) {
                let Some(target) = r.first() else { continue };
                if *target == top {
                    if here.len() >= 2 && r.len() >= 2 && r[1] != here[1] {
                        let from = here[..2].to_vec();
                        let to = r[..2].to_vec();
                        if std::fs::metadata(src.join(&to[0]).join(format!("{}.rs", to[1]))).is_ok()
                            || src.join(&to[0]).join(&to[1]).is_dir()
                        {
                            edges.entry(from).or_default().insert(to);
                        }
                    }
                    continue;
                }
                if let Some(theirs) = layer(target) {
                    if theirs >= mine {
                        upward.push(format!(
                            "src/{}:{n}: `{top}` (layer {mine}) uses `{target}` (layer {theirs}): {}",
                            rel.display(),
                            line.trim()
                        ));
                    }
                }
            }
        }
    }
    assert!(
        upward.is_empty(),
        "references against the layers:\n{}",
        upward.join("\n")
    );
    // A cycle among the files of a module: depth-first search for a back edge.
    fn visit(
        n: &Vec<String>,
        edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        stack: &mut Vec<Vec<String>>,
        done: &mut BTreeSet<Vec<String>>,
        cycles: &mut Vec<String>,
    ) {
        if done.contains(n) {
            return;
        }
        if let Some(k) = stack.iter().position(|s| s == n) {
            let names: Vec<String> = stack[k..].iter().chain([n]).map(|m| m.join("/")).collect();
            cycles.push(names.join(" → "));
            return;
        }
        stack.push(n.clone());
        for m in edges.get(n).into_iter().flatten() {
            visit(m, edges, stack, done, cycles);
        }
        stack.pop();
        done.insert(n.clone());
    }
    let mut cycles = Vec::new();
    let mut done = BTreeSet::new();
    for n in edges.keys() {
        visit(n, &edges, &mut Vec::new(), &mut done, &mut cycles);
    }
    assert!(
        cycles.is_empty(),
        "files of one module that use each other:\n{}",
        cycles.join("\n")
    );
}
