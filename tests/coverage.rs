//! Do the 95 % intervals cover the truth 95 % of the time? (issue 19)
//!
//! R = 40 noise redraws of a one-tire SYNTHETIC campaign (tire B of rig-table3's
//! design at the wet condition c3 and the dry c1, 10 tests with thermocouples; its
//! free inputs f, d and ∇z all identifiable, l held at its truth), each fitted and
//! sampled. For each interval — the fit's linearised 95 % interval, its profile
//! interval, the posterior's 2.5–97.5 % credible interval — the count of redraws
//! whose interval holds the truth must lie inside the 99 % binomial band around
//! 0.95: per input at least 35 of 40 (40·0.95 − 2.576·√(40·0.95·0.05) = 34.4), over
//! the three inputs at least 108 of 120 (114 − 2.576·√(120·0.95·0.05) = 107.8).
//! (The band's upper end lies above R, so only its lower end can fail.)
//!
//! Then again with every σ of tests.csv understated ×3: the fit that scales its
//! covariance by χ²_red and the `noise = "scaled"` posterior still cover; the
//! `"stated"` posterior, whose intervals are then about 3× too narrow (nominal
//! coverage of ±0.65 σ: about 48 %), is shown not to: its overall count lies below
//! the band's lower end.
//!
//! Seeded throughout (design seeds 5000 + r, posterior seed 1), so the counts are
//! the same on every run. Runtime: 120 posterior runs and 80 fits, about 5 minutes
//! in release on 2 cores, so the test is `#[ignore]`d in the plain `cargo test` and
//! `.ci/run` runs it by name (`cargo test --release --test coverage -- --ignored`).

use atiim::calibrate::experiment;
use atiim::posterior::experiment::posterior_experiment;
use atiim::posterior::settings::posterior_settings;
use std::path::{Path, PathBuf};

const R: usize = 40;
const PER_INPUT_MIN: usize = 35;
const OVERALL_MIN: usize = 108;
const INPUTS: [(&str, f64); 3] = [("f", 5e-3), ("d", 7.5e-3), ("gradz", 0.35)];

fn design(dir: &Path, seed: u64) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    format!(
        r#"# SYNTHETIC design of the coverage test (tests/coverage.rs)
name = "coverage"
description = "SYNTHETIC. Tire B of rig-table3's design at c3 (wet) and c1, for the coverage test."
out = {out:?}
compounds = {compounds:?}
seed = {seed}
leading_edge = "first_row"
free_rolling_slip = -0.005
[model]
thermal = "point-source"
mu_s = 0.1
beta = 1.0
# the direct observation this study of f, d and ∇z's intervals was calibrated on
observation = "direct"
[noise]
fx_sigma_rel = 0.005
dT_sigma_C = 0.02
map_noise_rel = 0.03
map_threshold_kPa = 3.0
saturation_kPa = 1241.0
[truth.B]
f = 5e-3
d = 7.5e-3
gradz = 0.35
l = 6.5e-6
[[conditions]]
label = "c3"
tires = ["B"]
load_N = 4000.0
inflation_kPa = 144.8
tire_temp_C = -1.0
ice_temp_C = -1.0
speeds_mps = [0.06]
slips = [0.08, 0.15, 0.30]
modes = ["braking", "traction"]
thermocouple = true
[[conditions]]
label = "c1"
tires = ["B"]
load_N = 5600.0
inflation_kPa = 193.0
tire_temp_C = -1.0
ice_temp_C = -10.0
speeds_mps = [0.06]
slips = [0.04, 0.15]
modes = ["braking", "traction"]
thermocouple = true
"#,
        out = dir.join("campaign").display().to_string(),
        compounds = root
            .join("datasets/materials/compounds.toml")
            .display()
            .to_string(),
    )
}

fn experiment_text(noise: &str) -> String {
    format!(
        r#"name = "coverage"
campaign = "campaign"
out = "out"
[model]
observation = "direct"
[parameters.f]
init = 0.01
min = 1e-4
max = 1.0
[parameters.d]
init = 3e-3
min = 1e-5
max = 5e-2
[parameters.gradz]
init = 0.6
min = 0.05
max = 1.5
[parameters.l]
init = 6.5e-6
vary = false
[fit]
multistart = 2
[posterior]
walkers = 32
steps = 1000
burn_in = 300
until_ess = 1
max_steps = 1000
noise = "{noise}"
"#
    )
}

/// Redraw `r`'s campaign in `dir/campaign`, with its σ divided by `understate`.
fn redraw(dir: &Path, r: usize, understate: f64) {
    std::fs::create_dir_all(dir).unwrap();
    let d = dir.join("design.toml");
    std::fs::write(&d, design(dir, 5000 + r as u64)).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(["synth", d.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    if understate != 1.0 {
        let csv = dir.join("campaign/tests.csv");
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let cols: Vec<usize> = ["fx_sigma_N", "dT_sigma_C"]
            .iter()
            .map(|c| header.iter().position(|h| h == c).unwrap())
            .collect();
        let mut new = header.join(",") + "\n";
        for l in lines {
            let mut cells: Vec<String> = l.split(',').map(str::to_string).collect();
            for &c in &cols {
                if let Ok(v) = cells[c].parse::<f64>() {
                    cells[c] = format!("{}", v / understate);
                }
            }
            new += &(cells.join(",") + "\n");
        }
        std::fs::write(&csv, new).unwrap();
    }
}

/// Whether [lo, hi] holds v (an open end, beyond the profile's grid, holds it).
fn holds(lo: Option<f64>, hi: Option<f64>, v: f64) -> bool {
    lo.is_none_or(|a| a <= v) && hi.is_none_or(|b| v <= b)
}

/// Coverage counts per input: [linearised, profile, posterior].
#[derive(Debug, Default, Clone)]
struct Counts([[usize; 3]; 3]);

/// Fits and samples redraw `dir` under `noise`; adds to `c` where each interval
/// holds the truth. `fit_too`: count the fit's intervals as well.
fn count(dir: &Path, noise: &str, c: &mut Counts, fit_too: bool) {
    let e = dir.join(format!("exp-{noise}.toml"));
    std::fs::write(&e, experiment_text(noise)).unwrap();
    let exp = experiment::read(&e).unwrap();
    let settings = posterior_settings(&exp).unwrap();
    assert_eq!(settings.noise.name(), noise);
    let p = posterior_experiment(&exp, &settings, &|_, _| {}, &|_, _| {}).unwrap();
    let tf = &p.fit.tires[0];
    let g = &p.groups[0];
    for (i, (name, truth)) in INPUTS.iter().enumerate() {
        let row = tf
            .rows
            .iter()
            .find(|r| r.vary && r.name() == *name)
            .unwrap();
        if fit_too {
            let ci = row
                .ci95
                .unwrap_or_else(|| panic!("{name}: no linearised interval"));
            c.0[i][0] += holds(Some(ci.0), Some(ci.1), *truth) as usize;
            let pr = row
                .profile_ci95
                .unwrap_or_else(|| panic!("{name}: no profile"));
            c.0[i][1] += holds(pr.0, pr.1, *truth) as usize;
        }
        let k = g.names.iter().position(|n| n == name).unwrap();
        let q = &g.sampled.params[k];
        c.0[i][2] += holds(Some(q.q025), Some(q.q975), *truth) as usize;
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-coverage-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn assert_covers(c: &Counts, which: usize, label: &str) {
    let mut all = 0;
    for (i, (name, _)) in INPUTS.iter().enumerate() {
        let n = c.0[i][which];
        all += n;
        assert!(
            n >= PER_INPUT_MIN,
            "{label}: {name} covered in {n} of {R} redraws (99 % band from {PER_INPUT_MIN}); {c:?}"
        );
    }
    assert!(
        all >= OVERALL_MIN,
        "{label}: {all} of {} (99 % band from {OVERALL_MIN}); {c:?}",
        3 * R
    );
}

#[test]
#[ignore = "about 5 minutes: .ci/run runs it by name"]
fn ninety_five_percent_intervals_cover_the_truth_and_understated_sigma_is_caught() {
    let base = scratch("all");
    let (mut honest, mut scaled, mut stated) =
        (Counts::default(), Counts::default(), Counts::default());
    for r in 0..R {
        let d = base.join(format!("r{r}"));
        redraw(&d, r, 1.0);
        count(&d, "scaled", &mut honest, true);
        let u = base.join(format!("u{r}"));
        redraw(&u, r, 3.0);
        count(&u, "scaled", &mut scaled, true);
        count(&u, "stated", &mut stated, false);
    }
    eprintln!("stated σ: {honest:?}\nσ understated ×3, scaled: {scaled:?}\nσ understated ×3, stated posterior: {stated:?}");
    assert_covers(&honest, 0, "linearised 95 % interval");
    assert_covers(&honest, 1, "profile 95 % interval");
    assert_covers(
        &honest,
        2,
        "posterior 95 % credible interval (noise = scaled)",
    );
    assert_covers(
        &scaled,
        0,
        "σ understated ×3: linearised, covariance scaled by χ²_red",
    );
    assert_covers(
        &scaled,
        1,
        "σ understated ×3: profile, threshold scaled by χ²_red",
    );
    assert_covers(&scaled, 2, "σ understated ×3: posterior, noise = scaled");
    let all: usize = (0..3).map(|i| stated.0[i][2]).sum();
    assert!(
        all < OVERALL_MIN,
        "σ understated ×3: the stated-noise posterior should under-cover, but it held the truth in {all} of {} ({stated:?})",
        3 * R
    );
    let _ = std::fs::remove_dir_all(&base);
}
