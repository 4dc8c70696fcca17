//! Progress as a user sees it: one updating line with an ETA on a terminal (run under
//! `script`, which gives the command a pseudo-terminal), plain lines in a log.

use std::path::Path;
use std::process::Command;

fn experiment(dir: &Path) -> std::path::PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("experiments/compound-sensitivity.toml"))
        .unwrap()
        .replace("../", &format!("{}/", root.display()))
        // rig-table3 runs its c3 condition twice now (ids `…-r1`, `…-r2`): the study's
        // tests are the first runs (a no-op once the shipped study names them so).
        .replace("-c3-v0.06-br120\"", "-c3-v0.06-br120-r1\"")
        .replace("-c3-v0.06-tr120\"", "-c3-v0.06-tr120-r1\"");
    // A design of 2 replicates × 512 × (4 + 2) = 6144 rows per tire, whatever the
    // shipped study's size.
    let text: String = text
        .lines()
        .filter(|l| !l.starts_with("replicates ="))
        .map(|l| {
            if l.starts_with("samples =") {
                "samples = 512\nreplicates = 2\n".to_string()
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert!(text.contains("samples = 512\nreplicates = 2\n"));
    let e = dir.join("e.toml");
    std::fs::write(&e, text).unwrap();
    e
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("progress-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_log_gets_plain_lines_one_per_tenth() {
    let d = scratch("plain");
    let e = experiment(&d);
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["sensitivity", &e.display().to_string(), "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !err.contains('\r') && !err.contains("ETA"),
        "no bar in a log: {err}"
    );
    // Three tires, each with 6144 runs: ten lines of `done/total` per tire at most,
    // the last one complete.
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("/6144")).collect();
    assert!(!lines.is_empty() && lines.len() <= 30, "{err}");
    assert!(err.contains("tire B: 6144/6144"), "{err}");
}

#[test]
fn a_terminal_gets_one_updating_line_with_an_eta() {
    let d = scratch("tty");
    let e = experiment(&d);
    let log = d.join("typescript");
    let cmd = format!(
        "{} sensitivity {} --out {}",
        env!("CARGO_BIN_EXE_atiim"),
        e.display(),
        d.join("out").display()
    );
    let status = Command::new("script")
        .args(["-qfec", &cmd])
        .arg(&log)
        .output()
        .expect("`script` (util-linux) runs the command on a pseudo-terminal");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = String::from_utf8_lossy(&std::fs::read(&log).unwrap()).into_owned();
    assert!(text.contains("ETA"), "a bar with an ETA: {text}");
    assert!(
        text.contains("] 6144/6144"),
        "the bar reaches the total: {text}"
    );
    // No plain `done/total` lines: the bar redraws one line in place.
    assert!(!text.contains("tire B: 6144/6144\n"), "{text}");
}
