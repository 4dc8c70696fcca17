//! `atiim predict`: the delta-method band is exactly 1.96 √(J Σ Jᵀ) on a prediction
//! linear in the inputs; on the shipped synthetic rig-table3 campaign the 95 % band
//! holds the noise-free truth curve; delta-method and posterior-draw bands agree
//! where the posterior is near-Gaussian; predict.json reads back into its type; bad
//! flags are refused with exit 1 and the flag named.

mod common;
use atiim::calibrate::fit::{fit_experiment, load_campaigns};
use atiim::calibrate::uncertainty::{ParamUncertainty, Uncertainty, Z95};
use atiim::model::inputs::{Param, Transform};
use atiim::parameters::Parameter;
use atiim::predict::band::{covariance_z, delta_band};
use atiim::predict::record::PredictRecord;
use atiim::predict::{predict, HeldOverrides, PredictSettings, Prediction};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-predict-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn atiim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args(args)
        .output()
        .unwrap()
}

/// rig-table3.toml with its paths made absolute, `extra` appended (a table of its own).
fn rig_experiment(dir: &Path, extra: &str, l_fixed: bool) -> PathBuf {
    let text = std::fs::read_to_string(root().join("experiments/rig-table3.toml")).unwrap();
    let camp = root().join("datasets/campaigns/rig-table3");
    let mut text = text
        .replace(
            "campaign = \"../datasets/campaigns/rig-table3\"",
            &format!("campaign = {:?}", camp.display().to_string()),
        )
        .replace(
            "candidates = \"../datasets/candidates/rig-table3.toml\"",
            &format!(
                "candidates = {:?}",
                root()
                    .join("datasets/candidates/rig-table3.toml")
                    .display()
                    .to_string()
            ),
        )
        .replace(
            "out = \"../reports/rig-table3\"",
            &format!("out = {:?}", dir.join("fit").display().to_string()),
        );
    if extra.contains("[posterior]") {
        // tire B alone: `atiim posterior` samples every fitted tire
        text = text.replace(
            "name = \"rig-table3\"\n",
            "name = \"rig-table3\"\ntires = [\"B\"]\n",
        );
        assert!(text.contains("tires = [\"B\"]"));
    }
    if l_fixed {
        // l at the truth of tire B, not fitted: f, d and ∇z are then well determined
        // (relative errors 0.3–8 %), and their posterior is near-Gaussian.
        let head = "[parameters.l]\ninit = 2e-5\nmin = 5e-7\nmax = 5e-5\n";
        assert!(text.contains(head));
        text = text.replace(head, "[parameters.l]\nvary = false\ninit = 6.5e-6\n");
    }
    let p = dir.join("exp.toml");
    std::fs::write(&p, format!("{text}\n{extra}")).unwrap();
    p
}

/// A prediction y = A z + b, linear in the free inputs, with a covariance Σ built
/// from standard errors and correlations as a fit reports them (one input fitted in
/// log space, one linearly): the band's half-width is 1.96 √(a_i Σ a_iᵀ) computed
/// here independently, to 1e-9 relative — central differences are exact on a
/// linear function up to rounding, ~1e-11 relative at the step 1e-5 (1 + |z|).
#[test]
fn delta_band_is_exact_on_a_prediction_linear_in_the_inputs() {
    let free = vec![
        Parameter::free(Param::D, 1e-5, 5e-2),
        Parameter {
            transform: Transform::Linear,
            ..Parameter::free(Param::MuS, -1.0, 1.0)
        },
        Parameter::free(Param::F, 1e-4, 1.0),
    ];
    assert_eq!(free[0].transform, Transform::Log);
    let values = [7.5e-3, 0.1, 5e-3];
    let stderr = [2e-5, 0.02, 4e-4];
    let rho = 0.6;
    let u = Uncertainty {
        n_data: 10,
        n_free: 3,
        chi2: 8.0,
        reduced_chi2: 8.0 / 7.0,
        aic: 0.0,
        bic: 0.0,
        with_prior: None,
        scale_covar: true,
        unscaled_no_dof: false,
        params: (0..3)
            .map(|k| ParamUncertainty {
                value: values[k],
                stderr: Some(stderr[k]),
                ci95: None,
                at_bound: false,
                not_identifiable: None,
                prior_determined: false,
            })
            .collect(),
        correlation: vec![
            vec![Some(1.0), Some(rho), Some(0.0)],
            vec![Some(rho), Some(1.0), Some(-0.3)],
            vec![Some(0.0), Some(-0.3), Some(1.0)],
        ],
        condition_number: 1.0,
        singular_values: vec![1.0; 3],
        optimality: 0.0,
    };
    let (cov, active) = covariance_z(&free, &u);
    assert_eq!(active, vec![true, true, true]);
    // Σ in the fitted coordinates: σ_z = stderr/θ for log-space inputs.
    let sz = [stderr[0] / values[0], stderr[1], stderr[2] / values[2]];
    let corr = [[1.0, rho, 0.0], [rho, 1.0, -0.3], [0.0, -0.3, 1.0]];
    for a in 0..3 {
        for b in 0..3 {
            let want = corr[a][b] * sz[a] * sz[b];
            assert!((cov[(a, b)] - want).abs() <= 1e-15 * want.abs().max(1e-30));
        }
    }
    let z: Vec<f64> = vec![values[0].ln(), values[1], values[2].ln()];
    let a = DMatrix::from_row_slice(
        4,
        3,
        &[
            0.3, -1.2, 0.05, //
            1.0, 0.0, 2.0, //
            -0.7, 0.4, 0.0, //
            0.0, 0.0, 1.5,
        ],
    );
    let b = DVector::from_column_slice(&[0.2, -0.1, 0.0, 1.0]);
    let f = |z: &[f64]| -> Result<Vec<f64>, ()> {
        Ok((&a * DVector::from_column_slice(z) + &b)
            .as_slice()
            .to_vec())
    };
    let band = delta_band(&f, &z, &cov, &active).unwrap();
    let s = DMatrix::from_fn(3, 3, |i, j| corr[i][j] * sz[i] * sz[j]);
    for (i, &(y, _, half)) in band.iter().enumerate() {
        let ai = a.row(i);
        let var = (ai * &s * ai.transpose())[(0, 0)];
        let want = Z95 * var.sqrt();
        assert!(
            (half - want).abs() <= 1e-9 * want,
            "row {i}: half-width {half} vs 1.96 √(a Σ aᵀ) = {want}"
        );
        let yi = (ai * DVector::from_column_slice(&z))[(0, 0)] + b[i];
        assert!((y - yi).abs() <= 1e-12 * yi.abs().max(1.0));
    }
    // An input without a standard error is held: its column does not enter.
    let mut u2 = u.clone();
    u2.params[2].stderr = None;
    let (cov2, active2) = covariance_z(&free, &u2);
    assert_eq!(active2, vec![true, true, false]);
    assert_eq!(cov2[(2, 2)], 0.0);
    assert_eq!(cov2[(1, 2)], 0.0);
}

fn coverage(p: &Prediction) -> Vec<(String, f64)> {
    p.curves
        .iter()
        .map(|c| {
            let inside = c
                .points
                .iter()
                .filter(|q| {
                    let t = q.truth.expect("a synthetic campaign has its truth");
                    q.lo <= t && t <= q.hi
                })
                .count();
            (c.tire.clone(), inside as f64 / c.points.len() as f64)
        })
        .collect()
}

/// On the shipped synthetic rig-table3 campaign (truth in its campaign.toml), the
/// 95 % delta-method band holds the model at the true parameters at ≥ 90 % of the
/// grid points, for every tire: at the typical conditions (5.6 kN on −10 °C ice,
/// dry contact) and at 4 kN on −1 °C ice (wet contact from ~8 % slip). (l, pinned
/// at its bound by the fit, is held at the estimate there: the truth curve holds the
/// true l.) predict.json reads back into its record type, losing nothing.
#[test]
fn the_band_holds_the_truth_curve_of_a_synthetic_campaign() {
    let dir = scratch("coverage");
    let mut exp =
        atiim::calibrate::experiment::read(&root().join("experiments/rig-table3.toml")).unwrap();
    exp.fit.profiles = false;
    let camps = load_campaigns(&exp).unwrap();
    let fit = fit_experiment(&exp, &|_, _| {}).unwrap();
    let cases = [
        ("typical", HeldOverrides::default()),
        (
            "4 kN on -1 °C ice",
            HeldOverrides {
                load: Some(4000.0),
                ice_temp_k: Some(272.15),
                ..HeldOverrides::default()
            },
        ),
    ];
    for (label, held) in cases {
        let settings = PredictSettings {
            held,
            ..PredictSettings::default()
        };
        let p = predict(&exp, &camps, &fit, &settings, &BTreeMap::new()).unwrap();
        assert_eq!(p.curves.len(), 3);
        for c in &p.curves {
            assert!(
                c.measured.len() >= 10,
                "{label}: tire {}: {} measured points at the held conditions",
                c.tire,
                c.measured.len()
            );
            // braking negative: the measured braking tests and the curve's s < 0 side
            assert!(c.points[0].mu < 0.0 && c.points.last().unwrap().mu > 0.0);
        }
        for (tire, share) in coverage(&p) {
            eprintln!("{label}: tire {tire}: truth inside the band at {share:.3} of the grid");
            assert!(share >= 0.9, "{label}: tire {tire}: {share}");
        }
        let out = dir.join(label.replace([' ', '°'], "-"));
        let record = atiim::calibrate::record::FitRecord::new(&fit);
        atiim::report::predict::write_predict_report(&p, &record, &out).unwrap();
        let text = std::fs::read_to_string(out.join("predict.json")).unwrap();
        let back: PredictRecord = serde_json::from_str(&text).unwrap();
        assert_eq!(back.tires.len(), 3);
        assert_eq!(back.band.method.name(), "delta");
        let written: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_value(&back).unwrap(), written);
        for f in [
            "curves.csv",
            "curves.parquet",
            "predict.svg",
            "predict.md",
            "predict.html",
        ] {
            assert!(out.join(f).is_file(), "{f}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn widths(dir: &Path) -> (PredictRecord, Vec<f64>) {
    let text = std::fs::read_to_string(dir.join("predict.json")).unwrap();
    let r: PredictRecord = serde_json::from_str(&text).unwrap();
    let w = r.tires["B"]
        .points
        .iter()
        .map(|q| q.mu_hi95 - q.mu_lo95)
        .collect();
    (r, w)
}

/// With l held at its truth, f, d and ∇z of tire B are well determined and their
/// posterior near-Gaussian: the posterior-draw band's width is within 10 % of the
/// delta method's at every grid point (Monte-Carlo error of the 2.5 %/97.5 %
/// quantiles over ~16 000 kept draws, a few hundred effective: ~3 %).
#[test]
fn delta_and_posterior_bands_agree_where_the_posterior_is_near_gaussian() {
    let dir = scratch("bands");
    let exp = rig_experiment(
        &dir,
        "[posterior]\nsteps = 600\nburn_in = 200\nseed = 3\n",
        true,
    );
    let e = exp.to_str().unwrap();
    let delta = dir.join("delta");
    let post = dir.join("posterior");
    let o = atiim(&[
        "predict",
        e,
        "--tire",
        "B",
        "--out",
        delta.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let started = std::time::Instant::now();
    let o = atiim(&[
        "predict",
        e,
        "--tire",
        "B",
        "--band",
        "posterior",
        "--out",
        post.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    eprintln!("posterior band in {:.1} s", started.elapsed().as_secs_f64());
    let (rd, wd) = widths(&delta);
    let (rp, wp) = widths(&post);
    assert_eq!(rd.band.method.name(), "delta");
    assert_eq!(rp.band.method.name(), "posterior");
    assert!(rp.tires["B"].posterior_draws.unwrap() >= 500);
    assert!(rd.tires["B"].left_out_of_band.is_empty());
    let ratios: Vec<f64> = wp.iter().zip(&wd).map(|(p, d)| p / d).collect();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    eprintln!("posterior / delta band width: {lo:.3} … {hi:.3}");
    assert!(lo >= 0.9 && hi <= 1.1, "{lo} … {hi}");
    assert!(rp.tires["B"]
        .posterior_draws_from
        .as_deref()
        .unwrap()
        .starts_with("sampled now"));
    // Once `atiim posterior` has written the experiment's posterior folder, the band
    // is made of its draws (sampled from the same fit), and agrees as well. (The
    // campaign a copy here, so that its σ can change below.)
    let camp = dir.join("campaign");
    common::copy_dir(&root().join("datasets/campaigns/rig-table3"), &camp);
    let meta = std::fs::read_to_string(camp.join("campaign.toml")).unwrap();
    let rel = "compounds = \"../../materials/compounds.toml\"";
    assert!(meta.contains(rel));
    let abs = root().join("datasets/materials/compounds.toml");
    std::fs::write(
        camp.join("campaign.toml"),
        meta.replace(rel, &format!("compounds = {:?}", abs.display().to_string())),
    )
    .unwrap();
    let text = std::fs::read_to_string(&exp).unwrap();
    let shipped = format!(
        "campaign = {:?}",
        root()
            .join("datasets/campaigns/rig-table3")
            .display()
            .to_string()
    );
    assert!(text.contains(&shipped));
    std::fs::write(
        &exp,
        text.replace(
            &shipped,
            &format!("campaign = {:?}", camp.display().to_string()),
        ),
    )
    .unwrap();
    let o = atiim(&["posterior", e]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stored = dir.join("stored");
    let o = atiim(&[
        "predict",
        e,
        "--band",
        "posterior",
        "--out",
        stored.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (rs, ws) = widths(&stored);
    let from = rs.tires["B"].posterior_draws_from.clone().unwrap();
    assert!(from.contains("chains_B.parquet"), "{from}");
    let worst = ws
        .iter()
        .zip(&wd)
        .map(|(s, d)| (s / d - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!("stored draws: largest |width ratio − 1| {worst:.3}");
    assert!(worst <= 0.1, "{worst}");
    // The stored draws are keyed by everything the posterior was sampled from, not
    // its estimate alone (issue 31: after every fx_sigma_N × 10 — the same optimum —
    // they were reused, the band 13× narrower than a fresh posterior's): with the
    // campaign's σ scaled, the band is sampled anew, saying why.
    let tests = camp.join("tests.csv");
    let csv = std::fs::read_to_string(&tests).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    let k = header.split(',').position(|c| c == "fx_sigma_N").unwrap();
    let mut scaled = vec![header.to_string()];
    for l in lines {
        let mut cells: Vec<String> = l.split(',').map(String::from).collect();
        let v: f64 = cells[k].parse().unwrap();
        cells[k] = format!("{}", 10.0 * v);
        scaled.push(cells.join(","));
    }
    std::fs::write(&tests, scaled.join("\n") + "\n").unwrap();
    let fresh = dir.join("fresh");
    let o = atiim(&[
        "predict",
        e,
        "--band",
        "posterior",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (rf, _) = widths(&fresh);
    let from = rf.tires["B"].posterior_draws_from.clone().unwrap();
    assert!(
        from.starts_with("sampled now")
            && from.contains("sampled from other inputs")
            && from.contains("tests.csv"),
        "{from}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad flags are refused before any work: exit 1 (not clap's 2, not a panic), the
/// message naming the flag.
#[test]
fn bad_input_is_refused_with_the_flag_named() {
    let dir = scratch("bad");
    let exp = rig_experiment(&dir, "", false);
    let e = exp.to_str().unwrap();
    // (the speed and ice-temperature domains are tests.csv's and simulate's:
    // 1e20 m/s wrote NaN rows and 1e4 m/s μ = −1.04 behind exit 0, issue 31)
    let cases: [(&[&str], &str); 13] = [
        (&["--speed", "1e20"], "--speed 1e20"),
        (&["--speed", "1e4"], "at most 100 m/s"),
        (&["--sweep", "speed=1:1e4:5"], "--sweep"),
        (&["--ice-temp", "-45"], "above −41 °C"),
        (&["--sweep", "ice-temp=-50:-1:5"], "--sweep"),
        (&["--sweep", "slip=0.3:-0.3:0"], "--sweep slip=0.3:-0.3:0"),
        (&["--sweep", "slip=0.3:-0.3:11"], "is not below"),
        (&["--sweep", "grip=0:1:3"], "unknown variable `grip`"),
        (&["--sweep", "slip=-1.2:0:5"], "--sweep"),
        (&["--tire", "Z"], "--tire Z"),
        (&["--band", "bayes"], "--band bayes"),
        (&["--ice-temp", "5"], "--ice-temp 5"),
        (&["--load", "heavy"], "--load heavy"),
    ];
    for (args, want) in cases {
        let mut all = vec!["predict", e];
        all.extend_from_slice(args);
        let o = atiim(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let o = atiim(&["predict", dir.join("missing.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fit report folder predicts as the experiment its inputs-fit.json names.
#[test]
fn a_fit_report_folder_predicts_as_its_experiment() {
    let dir = scratch("fitdir");
    let exp = rig_experiment(&dir, "", false);
    let fit = dir.join("fit");
    let o = atiim(&["fit", exp.to_str().unwrap(), "--out", fit.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("p");
    let o = atiim(&[
        "predict",
        fit.to_str().unwrap(),
        "--sweep",
        "speed=0.02:0.2:10",
        "--tire",
        "B",
        "--seed",
        "7",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a seed with the delta band changes nothing, and says so (issue 31)
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("warning: --seed 7 is ignored: the delta band"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: PredictRecord =
        serde_json::from_str(&std::fs::read_to_string(out.join("predict.json")).unwrap()).unwrap();
    assert!(
        r.experiment_file.ends_with("exp.toml"),
        "{}",
        r.experiment_file
    );
    assert_eq!(r.sweep.points, 10);
    assert_eq!(r.tires.keys().collect::<Vec<_>>(), vec!["B"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// predict.svg of a synthetic campaign under the direct observation (set here: the
/// shipped experiment now reads the rig's force with the default brush observation):
/// each tire's model curve is drawn in two pieces, braking and traction, not through
/// the jump of F_x/F_z's sign at s = 0 (the grid runs from −0.3 to 0.3, 61 points, so
/// each side holds more than 20 of them), and the campaign's truth curve is drawn
/// (dashed) beside it, named in the legend. Under the brush observation the signed
/// force is continuous through s = 0 (it builds up from −f_rr F_z with slip), so the
/// same sweep is drawn as one piece of all 61 points.
#[test]
fn the_picture_breaks_at_the_jump_and_draws_the_truth() {
    let dir = scratch("picture");
    let brush = rig_experiment(&dir, "", false);
    let text = std::fs::read_to_string(&brush).unwrap();
    let head = "observation = \"brush\"";
    assert!(text.contains(head));
    let direct = dir.join("exp-direct.toml");
    std::fs::write(&direct, text.replace(head, "observation = \"direct\"")).unwrap();
    for (exp, pieces) in [(&direct, vec![true, true]), (&brush, vec![true])] {
        let out = dir.join(format!("p-{}", pieces.len()));
        let o = atiim(&[
            "predict",
            exp.to_str().unwrap(),
            "--sweep",
            "slip=-0.3:0.3:61",
            "--tire",
            "B",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let svg = std::fs::read_to_string(out.join("predict.svg")).unwrap();
        assert!(svg.contains("tire B: truth (synthetic campaign)"), "legend");
        // the first palette colour's solid lines of width 2, by their number of points
        let long: Vec<usize> = svg
            .split("<polyline ")
            .filter(|p| p.contains("stroke=\"#1F77B4\" stroke-width=\"2\""))
            .filter_map(|p| p.split("points=\"").nth(1)?.split('"').next())
            .map(|pts| pts.split_whitespace().count())
            .filter(|&n| n > 20)
            .collect();
        if pieces.len() == 2 {
            assert_eq!(
                long.len(),
                2,
                "direct: braking and traction apart: {long:?}"
            );
        } else {
            assert_eq!(long, vec![61], "brush: one piece through s = 0: {long:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 32: a compounds page built by hand (`atiim predict EXP --out DIR`) lacked the
/// profile intervals of the page `atiim report` builds (the hand run fitted without
/// profiles). It now fits as the experiment asks: the compounds table's rows are the
/// shipped report-built page's, profile intervals included.
#[test]
fn a_compounds_page_built_by_hand_holds_the_profile_intervals() {
    let dir = scratch("hand-page");
    let out = dir.join("page");
    let r = atiim(&[
        "predict",
        root().join("experiments/rig-table3.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let rows = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| l.contains("profile ["))
            .map(String::from)
            .collect()
    };
    let hand = rows(&out.join("predict.md"));
    assert!(
        !hand.is_empty(),
        "no profile interval on the hand-built page"
    );
    assert_eq!(
        hand,
        rows(&root().join("reports/rig-table3-predict/predict.md"))
    );
    // Issue 32: the page compares the compounds where they differ. rig-table3 tests
    // every tire at −10 and −1 °C; the page holds the one whose mean spread of F_x/F_z
    // between the tires is larger, computed here from curves.csv of both.
    let spread = |dir: &Path| -> f64 {
        let text = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|c| *c == n).unwrap();
        let mut by_slip: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for l in lines {
            let f: Vec<&str> = l.split(',').collect();
            by_slip
                .entry(f[col("slip")].to_string())
                .or_default()
                .push(f[col("mu")].parse().unwrap());
        }
        let s: Vec<f64> = by_slip
            .values()
            .map(|v| {
                v.iter().cloned().fold(f64::MIN, f64::max)
                    - v.iter().cloned().fold(f64::MAX, f64::min)
            })
            .collect();
        s.iter().sum::<f64>() / s.len() as f64
    };
    let rec: PredictRecord =
        serde_json::from_str(&std::fs::read_to_string(out.join("predict.json")).unwrap()).unwrap();
    let why = rec
        .held_choice
        .expect("the held ice temperature is explained");
    assert!(why.starts_with("the ice is held at -1 °C"), "{why}");
    assert!(rec.tires.values().all(|t| t.held.ice_temp_C == -1.0));
    let other = dir.join("cold");
    let r = atiim(&[
        "predict",
        root().join("experiments/rig-table3.toml").to_str().unwrap(),
        "--ice-temp",
        "-10",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let cold: PredictRecord =
        serde_json::from_str(&std::fs::read_to_string(other.join("predict.json")).unwrap())
            .unwrap();
    assert!(
        cold.held_choice.is_none(),
        "an ice temperature given is held as given"
    );
    let (warm_spread, cold_spread) = (spread(&out), spread(&other));
    assert!(
        warm_spread > cold_spread,
        "{warm_spread} against {cold_spread}"
    );
    // the sentence's numbers are these, to its two digits
    let two = |v: f64| atiim::format::short(v);
    assert!(
        why.contains(&format!(
            "of {} over the grid, against {} at -10 °C",
            two(warm_spread),
            two(cold_spread)
        )),
        "{why}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
