//! Issue 20, class 4 (checks that came too late or not at all), the cases done so
//! far, each through the release binary: a `fixed` file that holds only some of the
//! fitted tires (the others were silently unfixed), and a params file that lists an
//! input as not identified yet gives it a value (it was silently held).

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-late-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn atiim(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// An experiment on rig-table3 for `tires`, holding d from `fixed`, f free.
fn experiment(dir: &Path, tires: &str, fixed: &Path) -> PathBuf {
    let p = dir.join("e.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"e\"\ncampaign = {:?}\ntires = {tires}\nout = \"out\"\nfixed = {:?}\n\
             [parameters.f]\ninit = 0.01\nmin = 1e-4\nmax = 1.0\n\
             [parameters.gradz]\ninit = 0.35\nvary = false\n[parameters.l]\ninit = 6.5e-6\nvary = false\n\
             [fit]\nmultistart = 1\nprofiles = false\n",
            root().join("datasets/campaigns/rig-table3").display().to_string(),
            fixed.display().to_string()
        ),
    )
    .unwrap();
    p
}

#[test]
fn a_fixed_file_without_a_fitted_tire_is_refused_naming_it() {
    let dir = scratch("tires");
    let fixed = dir.join("params.toml");
    std::fs::write(&fixed, "[tire.B]\nd = 7.5e-3\n").unwrap();
    let e = experiment(&dir, "[\"B\", \"C\"]", &fixed);
    let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("params.toml")
            && err.contains("no [tire.C] here")
            && err.contains("it holds: B"),
        "{err}"
    );
    // With tire B alone it is accepted and d is held.
    let e = experiment(&dir, "[\"B\"]", &fixed);
    let (code, err) = atiim(&["fit", e.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_input_both_not_identified_and_given_is_refused_at_its_line() {
    let dir = scratch("marked");
    let fixed = dir.join("params.toml");
    std::fs::write(
        &fixed,
        "[tire.B]\nd = 7.5e-3\nl = 5e-5\nnot_identified = [\"l\"]\n",
    )
    .unwrap();
    let e = experiment(&dir, "[\"B\"]", &fixed);
    for args in [
        vec!["fit", e.to_str().unwrap()],
        vec![
            "simulate",
            "--map",
            root()
                .join("datasets/maps/synthetic-4kN-144kPa-s010.csv")
                .to_str()
                .unwrap(),
            "--compounds",
            root()
                .join("datasets/materials/compounds.toml")
                .to_str()
                .unwrap(),
            "--tire",
            "B",
            "--speed",
            "0.06",
            "--slip",
            "-0.1",
            "--ice-temp",
            "-1",
            "--f",
            "0.005",
            "--params",
            fixed.to_str().unwrap(),
        ],
    ] {
        let (code, err) = atiim(&args);
        assert_eq!(code, Some(1), "{}: {err}", args[0]);
        assert!(
            err.contains("params.toml:4:")
                && err.contains(
                    "tire.B.not_identified lists `l`, which the table also gives a value"
                ),
            "{}: {err}",
            args[0]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_n_from_the_command_line_passes_the_files_check() {
    // `atiim plan --n` accepted what `[plan] n` refuses; now one check (1 to 10 000),
    // before any fit, with the flag named.
    let e = root().join("experiments/rig-table3.toml");
    for n in ["0", "20000"] {
        let out = scratch(&format!("plan-{n}"));
        let (code, err) = atiim(&[
            "plan",
            e.to_str().unwrap(),
            "--n",
            n,
            "--out",
            out.join("p").to_str().unwrap(),
        ]);
        assert_eq!(code, Some(1), "{err}");
        assert!(
            err.contains(&format!("--n {n}: between 1 and 10000 tests")),
            "{err}"
        );
        assert!(!out.join("p").exists());
        assert!(!err.contains("fit, tire"), "refused before the fit: {err}");
    }
}
