//! Sensitivity analysis: the estimators against analytic indices, Morris on a
//! linear function, elasticities against a closed form, and shards against a
//! single run.

use atiim::io::experiment;
use atiim::sensitivity::{morris, sobol, studies};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-sens-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn ishigami_indices_match_the_analytic_values() {
    // Ishigami (a = 7, b = 0.1) on [−π, π]³. Analytic (Ishigami & Homma 1990; Sobol'
    // & Levitan 1999): V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2, V1 = (1 + bπ⁴/5)²/2,
    // V2 = a²/8, V3 = 0, V13 = b²π⁸(1/18 − 1/50); ST1 = (V1 + V13)/V, ST2 = V2/V,
    // ST3 = V13/V. Each estimate must lie in its 95 % bootstrap interval widened by
    // 0.01 (the interval is itself an estimate) and within 0.03 of the truth.
    let (a, b) = (7.0f64, 0.1f64);
    let pi = std::f64::consts::PI;
    let v = a * a / 8.0 + b * pi.powi(4) / 5.0 + b * b * pi.powi(8) / 18.0 + 0.5;
    let v1 = 0.5 * (1.0 + b * pi.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * pi.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let s1 = [v1 / v, v2 / v, 0.0];
    let st = [(v1 + v13) / v, v2 / v, v13 / v];
    assert!(
        (s1[0] - 0.3139).abs() < 1e-4 && (st[2] - 0.2437).abs() < 1e-4,
        "the closed form itself"
    );
    let (n, k) = (8192, 3);
    let y: Vec<f64> = (0..sobol::n_rows(n, k))
        .map(|r| {
            let u = sobol::saltelli_point(r, n, k, 42);
            let x: Vec<f64> = u.iter().map(|t| -pi + 2.0 * pi * t).collect();
            x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
        })
        .collect();
    let ind = sobol::indices(&y, n, k, 300, 9);
    for j in 0..k {
        let (lo, hi) = ind.first_ci[j];
        assert!(
            lo - 0.01 <= s1[j] && s1[j] <= hi + 0.01,
            "S1[{j}] = {} [{lo}, {hi}], analytic {}",
            ind.first[j],
            s1[j]
        );
        assert!(
            (ind.first[j] - s1[j]).abs() < 0.03,
            "S1[{j}] = {} vs {}",
            ind.first[j],
            s1[j]
        );
        let (lo, hi) = ind.total_ci[j];
        assert!(
            lo - 0.01 <= st[j] && st[j] <= hi + 0.01,
            "ST[{j}] = {} [{lo}, {hi}], analytic {}",
            ind.total[j],
            st[j]
        );
        assert!(
            (ind.total[j] - st[j]).abs() < 0.03,
            "ST[{j}] = {} vs {}",
            ind.total[j],
            st[j]
        );
    }
}

#[test]
fn morris_on_a_linear_function_gives_its_slopes() {
    // f = Σ c_j u_j: every elementary effect is exactly c_j, so μ* = |c_j|, σ = 0
    // (to rounding, 1e-12).
    let c = [3.0, -2.0, 0.5, 0.0];
    let traj = morris::trajectories(4, 15, 4, 3);
    let y: Vec<f64> = traj
        .iter()
        .flat_map(|t| t.0.iter())
        .map(|u| u.iter().zip(&c).map(|(x, c)| x * c).sum())
        .collect();
    for (j, (mu_star, sd, mu)) in morris::effects(4, &traj, &y).into_iter().enumerate() {
        assert!(
            (mu_star - c[j].abs()).abs() < 1e-12 && sd < 1e-12 && (mu - c[j]).abs() < 1e-12,
            "{j}: {mu_star} {sd} {mu}"
        );
    }
}

#[test]
fn dry_friction_has_elasticity_minus_one_in_d() {
    // μ_dry ∝ 1/d (Eqs. 23–26) and d does not move the wet mask: ∂ln μ_dry/∂ln d = −1;
    // central differences with h = 1e-3 are exact for 1/d to h² ≈ 1e-6.
    let e = experiment::read(&root().join("experiments/compound-sensitivity.toml")).unwrap();
    let (st, spec) = studies(&e).unwrap();
    let mut spec = spec;
    spec.samples = 2;
    spec.bootstrap = 0;
    let s = &st[0];
    let r = atiim::sensitivity::analyse(
        s,
        &spec,
        &atiim::sensitivity::sobol_rows(
            s,
            &spec,
            0..sobol::n_rows(2, s.ranges.len()),
            &Default::default(),
        ),
    );
    let j = s
        .ranges
        .iter()
        .position(|r| r.0 == atiim::model::inputs::Param::D)
        .unwrap();
    let o = s.outputs.iter().position(|o| o.name() == "mu_dry").unwrap();
    let el = r.elasticities[o][j].unwrap();
    assert!((el + 1.0).abs() < 1e-5, "{el}");
}

fn small_experiment(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/compound-sensitivity.toml"))
        .unwrap()
        .replace(
            "campaign = \"../datasets/campaigns/outdoor\"",
            &format!(
                "campaign = \"{}\"",
                root().join("datasets/campaigns/outdoor").display()
            ),
        )
        .replace(
            "fixed = \"../reports/outdoor/params.toml\"",
            &format!(
                "fixed = \"{}\"",
                root().join("reports/outdoor/params.toml").display()
            ),
        )
        .replace("tires = [\"B\", \"C\", \"G\"]", "tires = [\"B\"]")
        .replace("samples = 1024", "samples = 64")
        .replace("out = \"../reports/compound-sensitivity\"", "out = \"out\"");
    let p = dir.join("exp.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn atiim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn shards_evaluate_their_slice_and_merge_to_the_single_run() {
    let dir = scratch("shards");
    let p = small_experiment(&dir);
    let p = p.to_str().unwrap();
    // Single run.
    let single = dir.join("single");
    let out = atiim(&["sensitivity", p, "--out", single.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Three shards: 64 (4 + 2) = 384 rows, slices 0..128, 128..256, 256..384.
    let sharded = dir.join("sharded");
    for i in 1..=3 {
        let out = atiim(&[
            "sensitivity",
            p,
            "--shard",
            &format!("{i}/3"),
            "--out",
            sharded.to_str().unwrap(),
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(sharded.join(format!("shards/B-{i}-of-3.csv"))).unwrap();
        let rows: Vec<usize> = text
            .lines()
            .skip(2)
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        let want: Vec<usize> = ((i - 1) * 128..i * 128).collect();
        assert_eq!(rows, want, "shard {i} evaluates exactly its slice");
        assert!(
            !sharded.join("sobol.csv").exists(),
            "a shard writes no results"
        );
    }
    let out = atiim(&[
        "sensitivity",
        p,
        "--merge",
        "--out",
        sharded.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["sobol.csv", "morris.csv", "elasticities.csv", "curves.csv"] {
        assert!(
            std::fs::read(single.join(f)).unwrap() == std::fs::read(sharded.join(f)).unwrap(),
            "{f} differs"
        );
    }
    // A missing shard is an error that says how many rows are missing.
    std::fs::remove_file(sharded.join("shards/B-2-of-3.csv")).unwrap();
    let out = atiim(&[
        "sensitivity",
        p,
        "--merge",
        "--out",
        sharded.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("128 of 384 design rows are in no shard"));
}

#[test]
fn sensitivity_results_are_identical_with_one_and_two_threads() {
    let dir = scratch("threads");
    let p = small_experiment(&dir);
    let mut files = Vec::new();
    for t in ["1", "2"] {
        let o = dir.join(format!("t{t}"));
        let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
            .args([
                "sensitivity",
                p.to_str().unwrap(),
                "--out",
                o.to_str().unwrap(),
            ])
            .env("RAYON_NUM_THREADS", t)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(&format!("on {t} thread")),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        files.push(std::fs::read(o.join("sobol.csv")).unwrap());
    }
    assert!(
        files[0] == files[1],
        "sobol.csv differs between 1 and 2 threads"
    );
}
