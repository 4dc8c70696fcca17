//! A real `atiim fit` killed with SIGKILL while it writes its report leaves the
//! previous report whole: the report is written into a staging folder beside its
//! folder and swapped in at once (`io::atomic::write_folder`), so after every kill
//! the folder holds, byte for byte, either every file of the previous report or
//! every file of the new one — never a mix (issue 31's hostile pass found the new
//! fit.json beside the old report.md when files were renamed one by one) — and no
//! partial file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

fn restore(dir: &Path, files: &BTreeMap<String, Vec<u8>>) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    for (n, b) in files {
        std::fs::write(dir.join(n), b).unwrap();
    }
}

/// The rig experiment with another start for f, so its fit.json differs.
/// rig-table3 with μ_s = `f_init` (two values give two different fits).
fn variant(dir: &Path, f_init: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/rig-table3.toml"))
        .unwrap()
        .replace(
            "campaign = \"../datasets/campaigns/rig-table3\"",
            &format!(
                "campaign = \"{}\"",
                root().join("datasets/campaigns/rig-table3").display()
            ),
        )
        .replace("mu_s = 0.1", &format!("mu_s = {f_init}"))
        // no profiles and no extra rounds of starts (μ_s = 0.2 is not the campaign's
        // model, so its fit would add starts): the run is mostly writing, so kills
        // land mid-write often
        .replace(
            "[fit]\n",
            "[fit]\nprofiles = false\nmultistart_max = 4\nrepeatability = \"off\"\n",
        )
        // one tire: the fit is short beside its writes
        .replace(
            "name = \"rig-table3\"\n",
            "name = \"rig-table3\"\ntires = [\"B\"]\n",
        );
    let p = dir.join(format!("exp-{f_init}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn fit(exp: &Path, out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["fit", exp.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn sigkill_mid_write_leaves_old_or_new_files_only() {
    let base = std::env::temp_dir().join(format!("atiim-crash-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    let (exp_a, exp_b) = (variant(&base, 0.1), variant(&base, 0.2));
    let (dir_a, dir_b, dir) = (base.join("a"), base.join("b"), base.join("report"));
    assert!(fit(&exp_a, &dir_a).wait().unwrap().success());
    let started = Instant::now();
    assert!(fit(&exp_b, &dir_b).wait().unwrap().success());
    let run_time = started.elapsed();
    let (old, new) = (snapshot(&dir_a), snapshot(&dir_b));
    assert_eq!(
        old.keys().collect::<Vec<_>>(),
        new.keys().collect::<Vec<_>>()
    );
    assert!(
        old["fit.json"] != new["fit.json"],
        "the two versions must differ to tell them apart"
    );
    let (mut mixed, mut staged, mut trials) = (0, 0, 0);
    // Kill at delays sweeping the whole run, until three kills landed while the
    // report was being written (its staging folder left beside it), 300 tries at most.
    let staging_left = || {
        std::fs::read_dir(&base)
            .unwrap()
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with(".report.new-"))
    };
    while staged < 3 && trials < 300 {
        restore(&dir, &old);
        let delay = run_time.mul_f64((trials % 50) as f64 / 45.0);
        let mut child = fit(&exp_b, &dir);
        std::thread::sleep(delay);
        let _ = child.kill(); // SIGKILL on Unix
        let _ = child.wait();
        trials += 1;
        if staging_left() {
            staged += 1;
        }
        let now = snapshot(&dir);
        for (name, bytes) in &now {
            let known = old.get(name).is_some_and(|b| b == bytes)
                || new.get(name).is_some_and(|b| b == bytes);
            assert!(known, "trial {trials}: `{name}` is neither the old nor the new version (a partial or stray file)");
        }
        for name in old.keys() {
            assert!(
                now.contains_key(name),
                "trial {trials}: `{name}` of the previous report was destroyed"
            );
        }
        let changed = now
            .iter()
            .filter(|(n, b)| old.get(*n).is_some_and(|o| o != *b))
            .count();
        let differing = old.iter().filter(|(n, b)| new[*n] != **b).count();
        if changed > 0 && changed < differing {
            mixed += 1;
        }
        assert_eq!(
            mixed, 0,
            "trial {trials}: the folder mixes old and new files"
        );
    }
    assert!(
        staged >= 1,
        "no kill landed while the report was being written in {trials} tries (run {run_time:?})"
    );
    eprintln!("{trials} kills, {staged} of them mid-write; every folder all old or all new");
    let _ = std::fs::remove_dir_all(&base);
}
