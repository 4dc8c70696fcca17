//! Sensitivity analysis: the estimators against analytic indices, Morris on a
//! linear function, elasticities against a closed form, and shards against a
//! single run.

use atiim::calibrate::experiment;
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

const ISHIGAMI: (f64, f64) = (7.0, 0.1);

/// The Ishigami function (a = 7, b = 0.1) at a unit-cube point mapped to [−π, π]³.
fn ishigami(u: &[f64]) -> f64 {
    let (a, b) = ISHIGAMI;
    let pi = std::f64::consts::PI;
    let x: Vec<f64> = u.iter().map(|t| -pi + 2.0 * pi * t).collect();
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}

/// Its analytic first-order and total indices (closed form in the test below).
fn ishigami_indices() -> ([f64; 3], [f64; 3]) {
    let (a, b) = ISHIGAMI;
    let pi = std::f64::consts::PI;
    let v = a * a / 8.0 + b * pi.powi(4) / 5.0 + b * b * pi.powi(8) / 18.0 + 0.5;
    let v1 = 0.5 * (1.0 + b * pi.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * pi.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v])
}

#[test]
fn ishigami_indices_match_the_analytic_values() {
    // Ishigami (a = 7, b = 0.1) on [−π, π]³. Analytic (Ishigami & Homma 1990; Sobol'
    // & Levitan 1999): V = a²/8 + bπ⁴/5 + b²π⁸/18 + 1/2, V1 = (1 + bπ⁴/5)²/2,
    // V2 = a²/8, V3 = 0, V13 = b²π⁸(1/18 − 1/50); ST1 = (V1 + V13)/V, ST2 = V2/V,
    // ST3 = V13/V. Each estimate must lie in its 95 % bootstrap interval widened by
    // 0.01 (the interval is itself an estimate) and within 0.03 of the truth.
    let (s1, st) = ishigami_indices();
    assert!(
        (s1[0] - 0.3139).abs() < 1e-4 && (st[2] - 0.2437).abs() < 1e-4,
        "the closed form itself"
    );
    let (n, k) = (8192, 3);
    let y: Vec<f64> = (0..sobol::n_rows(n, k))
        .map(|r| ishigami(&sobol::saltelli_point(r, n, k, 42)))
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
    spec.replicates = 2;
    let s = &st[0];
    let r = atiim::sensitivity::analyse(
        s,
        &spec,
        &atiim::sensitivity::sobol_rows(
            s,
            &spec,
            0..sobol::design_rows(2, s.inputs.len(), 2),
            &Default::default(),
        ),
    );
    let j = s
        .inputs
        .iter()
        .position(|i| i.param == atiim::model::inputs::Param::D)
        .unwrap();
    let o = s.outputs.iter().position(|o| o.name() == "mu_dry").unwrap();
    let l = r.local[o][j];
    let el = l.elasticity.unwrap();
    assert!((el + 1.0).abs() < 1e-5, "{el}");
    // The larger step too: for 1/d, ((1 − h)⁻¹ − (1 + h)⁻¹)/(2h) = −1/(1 − h²),
    // −1.0004 at h = 0.02; so the output is flagged smooth. Over the range
    // ×[0.7, 1.3]: Δy/y₀ = 1/1.3 − 1/0.7 and the range elasticity is that / 0.6.
    let e2 = l.elasticity_large.unwrap();
    assert!((e2 + 1.0 / (1.0 - 0.02f64.powi(2))).abs() < 1e-5, "{e2}");
    assert_eq!(l.smooth, Some(true));
    let want = (1.0 / 1.3 - 1.0 / 0.7) / 0.6;
    let re = l.range_elasticity.unwrap();
    assert!((re - want).abs() < 1e-5, "{re} vs {want}");
    // The bottom line's finite change: +10 % d gives μ_dry × 1/1.1, in every test
    // alike (−9.0909 %); −10 % 1/0.9; twice +5 % 2 (1/1.05 − 1); smooth.
    let c = r.plus10[o][j].expect("a change for d");
    let pc = |m: f64| 100.0 * (1.0 / m - 1.0);
    assert!((c.plus - pc(1.1)).abs() < 1e-9, "{}", c.plus);
    assert!((c.minus - pc(0.9)).abs() < 1e-9, "{}", c.minus);
    assert!(
        (c.twice_half - 2.0 * pc(1.05)).abs() < 1e-9,
        "{}",
        c.twice_half
    );
    let (lo, hi) = c.tests.unwrap();
    assert!((lo - pc(1.1)).abs() < 1e-9 && (hi - pc(1.1)).abs() < 1e-9);
    assert!(c.smooth());
}

fn small_experiment(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/compound-sensitivity.toml"))
        .unwrap()
        .replace(
            "campaign = \"../datasets/campaigns/rig-table3\"",
            &format!(
                "campaign = \"{}\"",
                root().join("datasets/campaigns/rig-table3").display()
            ),
        )
        .replace(
            "fixed = \"../reports/rig-table3/params.toml\"",
            &format!(
                "fixed = \"{}\"",
                root().join("reports/rig-table3/params.toml").display()
            ),
        )
        .replace("tires = [\"B\", \"C\", \"G\"]", "tires = [\"B\"]")
        .replace("out = \"../reports/compound-sensitivity\"", "out = \"out\"");
    // A small design whatever the shipped study's size.
    let text: String = text
        .lines()
        .map(|l| {
            if l.starts_with("samples =") {
                "samples = 32\nreplicates = 3\n".to_string()
            } else if l.starts_with("replicates =") {
                String::new()
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert!(text.contains("samples = 32") && text.contains("tires = [\"B\"]"));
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
fn the_summary_and_the_terminal_open_with_the_percent_changes() {
    // issue 32: the answer to "how much does E or c_p change friction" first, in
    // percent per compound, with a sentence naming the most sensitive one
    let dir = scratch("bottom");
    let p = small_experiment(&dir);
    let out = dir.join("out");
    let o = atiim(&[
        "sensitivity",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let first = stdout.lines().next().unwrap();
    assert_eq!(
        first, "| tire | +10 % of | mu_total | mu_visc | wet_fraction |",
        "{stdout}"
    );
    for input in ["E", "c_p"] {
        assert!(
            stdout
                .lines()
                .any(|l| l.starts_with(&format!("| B | {input} | "))),
            "{stdout}"
        );
        assert!(
            stdout.contains(&format!("+10 % {input} moves mu_total of B by ")),
            "{stdout}"
        );
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let at = |s: &str| md.find(s).unwrap_or_else(|| panic!("{s}: {md}"));
    assert!(at("## The bottom line") < at("| tire | +10 % of |"));
    assert!(at("| tire | +10 % of |") < at("## Tire B"));
    let _ = std::fs::remove_dir_all(&dir);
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
    // Three shards: 3 replicates of 32 (4 + 2) rows = 576 rows, slices 0..192,
    // 192..384, 384..576.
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
        let want: Vec<usize> = ((i - 1) * 192..i * 192).collect();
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
    // A shard with one digit of one value changed after it was written (its design
    // hash, slice and end line all still match) is refused, naming the file: its end
    // line's checksum no longer matches its lines.
    let shard1 = sharded.join("shards/B-1-of-3.csv");
    let clean = std::fs::read_to_string(&shard1).unwrap();
    let row = clean.lines().nth(2).unwrap();
    let (head, last) = row.rsplit_once(',').unwrap();
    let digit = last
        .char_indices()
        .rev()
        .find(|(_, c)| c.is_ascii_digit())
        .unwrap();
    let flipped = if digit.1 == '1' { '2' } else { '1' };
    let edited_last = format!("{}{flipped}{}", &last[..digit.0], &last[digit.0 + 1..]);
    std::fs::write(
        &shard1,
        clean.replacen(row, &format!("{head},{edited_last}"), 1),
    )
    .unwrap();
    let out = atiim(&[
        "sensitivity",
        p,
        "--merge",
        "--out",
        sharded.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("B-1-of-3.csv") && err.contains("checksum"),
        "{err}"
    );
    std::fs::write(&shard1, clean).unwrap();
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
    assert!(String::from_utf8_lossy(&out.stderr).contains("192 of 576 design rows are in no shard"));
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

/// One index over the reruns: estimates, stated 95 % half-widths, intervals.
type Reruns = (Vec<f64>, Vec<f64>, Vec<(f64, f64)>);

/// Per index (S1 and ST of each input, in that order): the rerun estimates and
/// the stated 95 % half-widths.
fn collect(runs: &[sobol::SobolIndices]) -> Vec<Reruns> {
    let k = runs[0].first.len();
    let mut out = Vec::new();
    for j in 0..k {
        for total in [false, true] {
            let pick = |r: &sobol::SobolIndices| {
                if total {
                    (r.total[j], r.total_ci[j])
                } else {
                    (r.first[j], r.first_ci[j])
                }
            };
            let est: Vec<f64> = runs.iter().map(|r| pick(r).0).collect();
            let ci: Vec<(f64, f64)> = runs.iter().map(|r| pick(r).1).collect();
            let half: Vec<f64> = ci.iter().map(|(lo, hi)| 0.5 * (hi - lo)).collect();
            out.push((est, half, ci));
        }
    }
    out
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

/// The honesty criterion: the mean stated 95 % half-width h̄ against the spread of
/// independent reruns (their sd s, so 1.96 s is the half-width an exact 95 %
/// interval would have): 0.5 ≤ h̄/(1.96 s) ≤ 10 — the interval covers the spread
/// (h̄ ≥ 0.98 s) without exceeding it tenfold. The lower end leaves room for the
/// noise of s from a few reruns; the old bootstrap intervals exceeded it 10–300×.
/// Returns the ratios.
fn assert_honest(what: &str, runs: &[sobol::SobolIndices]) -> Vec<f64> {
    let mut ratios = Vec::new();
    for (i, (est, half, _)) in collect(runs).iter().enumerate() {
        let (_, s) = mean_sd(est);
        let h = half.iter().sum::<f64>() / half.len() as f64;
        if s == 0.0 && h == 0.0 {
            // An input that does not move the output: every replicate gives exactly
            // 0, so do the reruns.
            continue;
        }
        let ratio = h / (1.96 * s);
        assert!(
            (0.5..=10.0).contains(&ratio),
            "{what}: index {i}: half-width {h:.3e} vs rerun sd {s:.3e}: ratio {ratio:.2}"
        );
        ratios.push(ratio);
    }
    assert!(!ratios.is_empty(), "{what}: no index varies");
    ratios
}

#[test]
fn replicate_intervals_cover_the_spread_of_reruns_on_ishigami() {
    // Ishigami (a = 7, b = 0.1) on [−π, π]³ with the analytic indices above:
    // S1 = (0.3139, 0.4424, 0), ST = (0.5576, 0.4424, 0.2437). 20 reruns with
    // different seeds, each R = 8 scrambles of N = 512.
    let (s1, st) = ishigami_indices();
    // In the order of `collect`: S1_1, ST_1, S1_2, ST_2, S1_3, ST_3.
    let truth = [s1[0], st[0], s1[1], st[1], s1[2], st[2]];
    let (n, k, r) = (512, 3, 8);
    let runs: Vec<sobol::SobolIndices> = (1..=20u64)
        .map(|seed| {
            let y: Vec<f64> = (0..sobol::design_rows(n, k, r))
                .map(|row| ishigami(&sobol::design_point(row, n, k, seed, false)))
                .collect();
            sobol::indices_replicates(&y, n, k, r)
        })
        .collect();
    let ratios = assert_honest("Ishigami", &runs);
    eprintln!("Ishigami: h̄/(1.96 s) per index {ratios:.2?}");
    // Analytic recovery: of the 20 × 6 stated intervals, at least 85 % contain the
    // analytic index (95 % expected; the binomial sd of the fraction is 2 %), and
    // the mean over the reruns is within 0.01 of it.
    let mut inside = 0;
    let mut total = 0;
    for ((est, _, ci), want) in collect(&runs).iter().zip(truth) {
        inside += ci
            .iter()
            .filter(|(lo, hi)| *lo <= want && want <= *hi)
            .count();
        total += ci.len();
        let (m, _) = mean_sd(est);
        assert!((m - want).abs() < 0.01, "{m} vs analytic {want}");
    }
    let frac = inside as f64 / total as f64;
    eprintln!("Ishigami: {inside} of {total} intervals contain the analytic index");
    assert!(
        frac >= 0.85,
        "only {inside} of {total} intervals hold the analytic index"
    );
}

#[test]
fn replicate_intervals_cover_the_spread_of_reruns_on_the_model() {
    // The shipped study's model (tire B, its two tests, E, c_p, d, f over ×[0.7,
    // 1.3]) with R = 8 scrambles of N = 64, rerun with 8 seeds.
    let e = experiment::read(&root().join("experiments/compound-sensitivity.toml")).unwrap();
    let (st, spec) = studies(&e).unwrap();
    let s = &st[0];
    assert_eq!(s.tire, "B");
    let k = s.inputs.len();
    let mut all: Vec<Vec<sobol::SobolIndices>> = vec![Vec::new(); s.outputs.len()];
    for seed in 1..=8u64 {
        let mut spec = spec.clone();
        spec.seed = seed;
        spec.samples = 64;
        spec.replicates = 8;
        let rows = atiim::sensitivity::sobol_rows(
            s,
            &spec,
            0..sobol::design_rows(64, k, 8),
            &Default::default(),
        );
        for (o, runs) in all.iter_mut().enumerate() {
            let y: Vec<f64> = rows.iter().map(|r| r[o]).collect();
            assert!(y.iter().all(|v| v.is_finite()), "a model run failed");
            runs.push(sobol::indices_replicates(&y, 64, k, 8));
        }
    }
    for (o, runs) in s.outputs.iter().zip(&all) {
        let ratios = assert_honest(o.name(), runs);
        eprintln!("model {}: h̄/(1.96 s) per index {ratios:.2?}", o.name());
    }
}

/// The rig-table3 campaign (tire B at −10, −5 and −1 °C) in `dir`, with a
/// compound whose table has rows at −10 and −1 °C (c_p 1500 and 1871 J/(kg K)), and
/// an experiment studying c_p over `rel = [0.7, 1.3]` on one test at each end.
fn temperature_table_experiment(dir: &Path) -> PathBuf {
    let src = root().join("datasets/campaigns/rig-table3");
    let camp = dir.join("campaign");
    std::fs::create_dir_all(camp.join("maps")).unwrap();
    for f in ["tests.csv", "tests.parquet", "synth-manifest.txt"] {
        std::fs::copy(src.join(f), camp.join(f)).unwrap();
    }
    for e in std::fs::read_dir(src.join("maps")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), camp.join("maps").join(e.file_name())).unwrap();
    }
    let toml = std::fs::read_to_string(src.join("campaign.toml"))
        .unwrap()
        .replace(
            "compounds = \"../../materials/compounds.toml\"",
            "compounds = \"../compounds.toml\"",
        );
    std::fs::write(camp.join("campaign.toml"), toml).unwrap();
    // The shipped compounds with a second row for B, at −10 °C.
    let compounds = std::fs::read_to_string(root().join("datasets/materials/compounds.toml"))
        .unwrap()
        .replacen(
            "[[tire.B.props]]\ntemp_C = -1.0\n",
            "[[tire.B.props]]\ntemp_C = -10.0\ndensity_kg_m3 = 1103.0\nconductivity_W_mK = 0.3\n\
             specific_heat_J_kgK = 1500.0\nyoungs_modulus_Pa = 3.3783e6\n\
             [[tire.B.props]]\ntemp_C = -1.0\n",
            1,
        );
    assert!(compounds.contains("temp_C = -10.0"));
    std::fs::write(dir.join("compounds.toml"), compounds).unwrap();
    let p = dir.join("exp.toml");
    std::fs::write(
        &p,
        "name = \"rel\"\ncampaign = \"campaign\"\ntires = [\"B\"]\n\
         [parameters.f]\ninit = 0.3\n[parameters.d]\ninit = 1.3e-3\n\
         [sensitivity]\ntests = [\"B-c1-v0.06-br200\", \"B-c3-v0.06-br200-r1\"]\n\
         samples = 8\nreplicates = 2\nout = \"sens\"\n\
         [sensitivity.inputs.c_p]\nrel = [0.7, 1.3]\n",
    )
    .unwrap();
    p
}

#[test]
fn a_relative_range_scales_each_tests_own_value() {
    // The two tests run at −10 and −1 °C, so the compound's table gives each its
    // own c_p (1500 and 1871 J/(kg K), the table's rows). `rel` must scale each
    // test's own value: at factor 1.2 on c_p the study's μ_total (dry at 0.06 m/s,
    // and the dry friction depends on c_p through the temperature rise) is the mean
    // over the tests of the model with that test's c_p × 1.2 (to 1e-12: the same
    // arithmetic), and it differs from the mean with the first test's c_p × 1.2 in
    // both (the old behaviour) — else this test could not tell them apart.
    use atiim::calibrate::fit::{load_campaigns, prepare};
    use atiim::calibrate::problem::{ParameterSet, TireProblem};
    use atiim::model::inputs::Param;
    use atiim::sensitivity::Setting;
    let dir = scratch("rel");
    let e = experiment::read(&temperature_table_experiment(&dir)).unwrap();
    let (st, _) = studies(&e).unwrap();
    let s = &st[0];
    let j = s
        .inputs
        .iter()
        .position(|i| i.param == Param::SpecificHeat)
        .unwrap();
    let own: Vec<f64> = s.own.iter().map(|o| o[j]).collect();
    // The campaign holds each run's ACTUAL tread temperature (a rig's set-points are
    // inexact: −9.63 and −1.12 °C, not −10 and −1), so each test's c_p is the table's
    // linear interpolation at that temperature, between the rows (−10 °C, 1500) and
    // (−1 °C, 1871); computed here from tests.csv, to 1e-9.
    let csv = std::fs::read_to_string(dir.join("campaign/tests.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "tire_temp_C").unwrap();
    let want_own: Vec<f64> = s
        .test_ids
        .iter()
        .map(|id| {
            let row = csv
                .lines()
                .find(|l| l.split(',').next() == Some(id.as_str()))
                .unwrap();
            let t: f64 = row.split(',').nth(col).unwrap().parse().unwrap();
            assert!((-10.5..=-0.5).contains(&t), "{id}: {t} °C");
            1500.0 + (1871.0 - 1500.0) * (t + 10.0) / 9.0
        })
        .collect();
    assert!(
        (own[0] - want_own[0]).abs() < 1e-9 && (own[1] - want_own[1]).abs() < 1e-9,
        "each test's c_p interpolated in the table at its own temperature: {own:?} vs {want_own:?}"
    );
    assert!(
        own[1] - own[0] > 300.0,
        "the two tests' c_p differ: {own:?}"
    );
    let camps = load_campaigns(&e).unwrap();
    let tests: Vec<_> = prepare(&e, &camps, "B", None)
        .unwrap()
        .tests
        .into_iter()
        .filter(|t| s.test_ids.contains(&t.id))
        .collect();
    assert_eq!(tests.len(), 2);
    let mean_mu = |e_of: &dyn Fn(f64) -> f64| -> f64 {
        tests
            .iter()
            .map(|t| {
                let mut t = t.clone();
                let own = Param::SpecificHeat.get(&t.inputs);
                Param::SpecificHeat.set(&mut t.inputs, e_of(own));
                let p = TireProblem::new(vec![t], ParameterSet(vec![]), e.film).unwrap();
                p.outcomes(&[]).unwrap()[0].mu_total
            })
            .sum::<f64>()
            / tests.len() as f64
    };
    let mu = s
        .outputs
        .iter()
        .position(|o| o.name() == "mu_total")
        .unwrap();
    let base = s.eval(&s.base())[mu];
    let want_base = mean_mu(&|own| own);
    assert!(
        (base - want_base).abs() < 1e-12 * want_base,
        "{base} vs {want_base}"
    );
    let mut at = s.base();
    at[j] = Setting::Scale(1.2);
    let got = s.eval(&at)[mu];
    let want = mean_mu(&|own| 1.2 * own);
    assert!((got - want).abs() < 1e-12 * want, "{got} vs {want}");
    let old = mean_mu(&|_| 1.2 * own[0]);
    assert!(
        (old - want).abs() > 1e-3 * want,
        "the first test's c_p in both gives {old}, each its own {want}"
    );
    // The command runs on it and states each test's own values in the summary.
    run_into(&dir.join("exp.toml"), &dir.join("sens"));
    let md = std::fs::read_to_string(dir.join("sens/summary.md")).unwrap();
    let range = format!(
        "×[0.7, 1.3] of each test's {:.4e} … {:.4e}",
        own[0].min(own[1]),
        own[0].max(own[1])
    );
    assert!(md.contains(&range), "{range}: {md}");
}

/// `atiim sensitivity EXP --out DIR`, which must succeed.
fn run_into(exp: &Path, out: &Path) {
    let r = atiim(&[
        "sensitivity",
        exp.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        r.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
}

#[test]
fn interval_keys_are_checked_at_their_line_and_the_bootstrap_is_labelled() {
    let dir = scratch("keys");
    let p = small_experiment(&dir);
    let text = std::fs::read_to_string(&p).unwrap();
    let line_of = |t: &str, key: &str| t.lines().position(|l| l.starts_with(key)).unwrap() + 1;
    for (from, to, key, why) in [
        (
            "replicates = 3",
            "replicates = 1",
            "replicates =",
            "must be between 2 and 10000",
        ),
        (
            "samples = 32",
            "samples = 70000",
            "samples =",
            "must be between 2 and 65536",
        ),
        (
            "replicates = 3",
            "replicates = 3\ninterval = \"jackknife\"",
            "interval =",
            "expected \"replicates\" or \"bootstrap\"",
        ),
        (
            "replicates = 3",
            "interval = \"bootstrap\"\nreplicates = 3",
            "replicates =",
            "the bootstrap interval uses one design",
        ),
    ] {
        let t = text.replacen(from, to, 1);
        std::fs::write(&p, &t).unwrap();
        let out = atiim(&["sensitivity", p.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        let at = format!("exp.toml:{}:", line_of(&t, key));
        assert_eq!(out.status.code(), Some(1), "{to}: {err}");
        assert!(err.contains(&at) && err.contains(why), "{to}: {err}");
    }
    // The default: Student-t over the replicates, so named in the table and summary.
    std::fs::write(&p, &text).unwrap();
    run_into(&p, &dir.join("t"));
    let csv = std::fs::read_to_string(dir.join("t/sobol.csv")).unwrap();
    assert!(csv
        .lines()
        .skip(1)
        .all(|l| l.ends_with(",Student-t over 3 independent scrambles")));
    let md = std::fs::read_to_string(dir.join("t/summary.md")).unwrap();
    assert!(md.contains("R = 3 independent Owen-scrambled") && md.contains("S1 [95 % t]"));
    // The bootstrap as an option: one design, labelled in the table, summary and
    // pictures.
    std::fs::write(
        &p,
        text.replacen("replicates = 3", "interval = \"bootstrap\"", 1),
    )
    .unwrap();
    run_into(&p, &dir.join("b"));
    let csv = std::fs::read_to_string(dir.join("b/sobol.csv")).unwrap();
    let label = "percentile bootstrap (200 resamples) over one design";
    assert!(csv.lines().skip(1).all(|l| l.ends_with(label)), "{csv}");
    let md = std::fs::read_to_string(dir.join("b/summary.md")).unwrap();
    assert!(
        md.contains("S1 [95 % bootstrap]")
            && md.contains("percentile bootstrap over the design's rows")
    );
    let svg = std::fs::read_to_string(dir.join("b/sobol_B_mu_total.svg")).unwrap();
    assert!(svg.contains(label));
}

#[test]
fn the_papers_conclusions_are_checked_under_each_reading() {
    // At the rig (compound-sensitivity: 12 % braking and traction, −1 °C) under the
    // point source (docs/model.md §3b): E lowers κ (Eq. 12) and with it μ_visc, and
    // ΔT ∝ √(ρ_r c_r) makes the wet area grow with c_p — both claims agree. Under the
    // plane source (§3a) no cell melts at 0.06 m/s: the claims on μ_visc have no
    // effect to check, and the study says why.
    use atiim::model::inputs::Param;
    use atiim::model::variant::ThermalReading;
    use atiim::sensitivity::conclusions::{check, Verdict};
    use atiim::sensitivity::settings::Output;
    let verdicts = |reading: ThermalReading| {
        let mut e =
            experiment::read(&root().join("experiments/compound-sensitivity.toml")).unwrap();
        e.variant.thermal = reading;
        let (st, mut spec) = studies(&e).unwrap();
        spec.samples = 2;
        spec.replicates = 2;
        let s = &st[0];
        let rows = atiim::sensitivity::sobol_rows(
            s,
            &spec,
            0..sobol::design_rows(2, s.inputs.len(), 2),
            &Default::default(),
        );
        check(s, &atiim::sensitivity::analyse(s, &spec, &rows))
    };
    let of = |v: &[atiim::sensitivity::conclusions::Checked], p: Param, o: Output| {
        v.iter()
            .find(|c| c.claim.input == p && c.claim.output == o)
            .unwrap()
            .verdict
            .clone()
    };
    let point = verdicts(ThermalReading::PointSource);
    assert_eq!(point.len(), 5);
    assert_eq!(
        of(&point, Param::YoungsModulus, Output::MuVisc),
        Verdict::Agrees
    );
    assert_eq!(
        of(&point, Param::SpecificHeat, Output::WetFraction),
        Verdict::Agrees
    );
    let plane = verdicts(ThermalReading::PlaneSource);
    assert!(matches!(
        of(&plane, Param::YoungsModulus, Output::MuVisc),
        Verdict::NoEffect(why) if why.contains("no chosen test has wet contact")
    ));
    // μ_dry ∝ 1/e_r under the plane source: a larger c_p lowers μ_total (all dry).
    assert_eq!(
        of(&plane, Param::SpecificHeat, Output::MuTotal),
        Verdict::Agrees
    );
}

/// Issue 32: the curves of every tire on one axis in the input's own unit. B and C
/// (E 3.38 and 4.19 MPa, each swept over its own × 0.7 … 1.3): curves_E.svg holds both
/// tires' lines on an axis in MPa — ticks from 2–2.5 to 5–6 (2.36 … 5.45 MPa), none
/// Pa-sized — and summary.md shows it under "Every tire on one axis".
#[test]
fn every_tires_curves_overlay_in_the_inputs_own_unit() {
    let dir = scratch("overlay");
    let p = small_experiment(&dir);
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("tires = [\"B\"]", "tires = [\"B\", \"C\"]");
    std::fs::write(&p, text).unwrap();
    let out = dir.join("out");
    run_into(&p, &out);
    // the picture's texts (plotters writes each inside <text …>…</text>)
    let texts = |name: &str| -> Vec<String> {
        let svg = std::fs::read_to_string(out.join(name)).unwrap();
        svg.split("<text")
            .skip(1)
            .filter_map(|t| t.split_once('>'))
            .map(|(_, rest)| rest.split("</text>").next().unwrap().trim().to_string())
            .collect()
    };
    let e = texts("curves_E.svg");
    for want in ["E (MPa)", "tire B", "tire C"] {
        assert!(
            e.iter().any(|t| t == want),
            "{want} not in curves_E.svg: {e:?}"
        );
    }
    // the E ticks (the outputs' are below 1): from B's 2.36 to C's 5.45 MPa
    let ticks: Vec<f64> = e
        .iter()
        .filter_map(|t| t.parse::<f64>().ok())
        .filter(|v| *v >= 1.0)
        .collect();
    let lo = ticks.iter().cloned().fold(f64::MAX, f64::min);
    let hi = ticks.iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        (2.0..=2.5).contains(&lo) && (5.0..=6.0).contains(&hi),
        "{ticks:?}"
    );
    let cp = texts("curves_c_p.svg");
    assert!(cp.iter().any(|t| t == "tire B") && cp.iter().any(|t| t == "tire C"));
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let at = |s: &str| md.find(s).unwrap_or_else(|| panic!("{s}: {md}"));
    assert!(at("## Every tire on one axis") < at("![curves_E.svg](curves_E.svg)"));
    assert!(at("![curves_E.svg](curves_E.svg)") < at("## Tire B"));
    let _ = std::fs::remove_dir_all(&dir);
}
