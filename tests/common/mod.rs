//! Helpers shared by the integration tests.

use std::path::Path;

/// Copies the folder `from` to `to`, recursively.
#[allow(dead_code)] // (not every test crate that includes this module uses it)
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// The shipped rig-table3 design synthesized under the reading `thermal`
/// (`"point-source"` or `"plane-source"`, docs/model.md §3) into `dir/campaign`, with
/// each `(tire, f, d)` of `truth` replacing the design's f and d for that tire (the
/// design's seed, so the same noise draws). Returns the campaign folder.
#[allow(dead_code)] // (not every test crate that includes this module uses it)
pub fn synth_rig(dir: &Path, thermal: &str, truth: &[(&str, &str, &str)]) -> std::path::PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut design = std::fs::read_to_string(root.join("datasets/designs/rig-table3.toml"))
        .unwrap()
        .replace(
            "thermal = \"point-source\"",
            &format!("thermal = \"{thermal}\""),
        )
        .replace(
            "out = \"../campaigns/rig-table3\"",
            &format!("out = {:?}", dir.join("campaign").display().to_string()),
        )
        .replace(
            "compounds = \"../materials/compounds.toml\"",
            &format!(
                "compounds = {:?}",
                root.join("datasets/materials/compounds.toml")
                    .display()
                    .to_string()
            ),
        );
    assert!(design.contains(&format!("thermal = \"{thermal}\"")));
    for (tire, f, d) in truth {
        let head = format!("[truth.{tire}]\nf = 5e-3\nd = 7.5e-3\n");
        assert!(design.contains(&head), "{head}");
        design = design.replace(&head, &format!("[truth.{tire}]\nf = {f}\nd = {d}\n"));
    }
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("design.toml");
    std::fs::write(&p, design).unwrap();
    atiim::synth::campaign::synthesize(&p, false, &mut |_, _| {}).unwrap();
    dir.join("campaign")
}

/// Runs the release binary with `args` (plain progress): (exit code, stdout,
/// stderr); -1 for a run killed by a signal.
#[allow(dead_code)] // (not every test crate that includes this module uses it)
pub fn atiim_cli(args: &[&str]) -> (i32, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .env("ATIIM_PROGRESS", "plain")
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// An empty scratch folder for one test: `atiim-GROUP-PID-NAME` under the system's
/// temporary folder (a leftover of an earlier run is removed first).
#[allow(dead_code)] // (not every test crate that includes this module uses it)
pub fn scratch(group: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-{group}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every file under `dir` (relative to it) with its bytes: two snapshots are equal
/// when the folder's files and contents are (missing folder: empty).
#[allow(dead_code)] // (not every test crate that includes this module uses it)
pub fn snapshot(dir: &Path) -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}
