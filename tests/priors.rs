//! Prior information: extra weighted residual rows (the MAP fit), `prior-determined`
//! inputs, and the statistics with and without the prior rows.

use atiim::calibrate::experiment;
use atiim::calibrate::fit::fit_experiment;
use atiim::calibrate::result::Identifiability;
use atiim::model::inputs::Param;
use atiim::report::fit::fit_json;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn rig_priors_return_the_unidentified_input_and_sharpen_the_identified_one() {
    // rig-table3 under the point source (docs/model.md §3b): the data identify f, d
    // and ∇z, not l (regime 3 is rare at the rig). A profilometer's ∇z 0.35 ± 0.03 and
    // l 6.5 ± 0.5 µm enter as prior rows, covariance unscaled.
    let read = |name: &str| {
        let mut e = experiment::read(&root().join("experiments").join(name)).unwrap();
        e.fit.profiles = false;
        e
    };
    let plain = fit_experiment(&read("rig-table3.toml"), &|_, _| {}).unwrap();
    let with = fit_experiment(&read("rig-table3-priors.toml"), &|_, _| {}).unwrap();
    let json = fit_json(&with);
    for (tp, tw) in plain.tires.iter().zip(&with.tires) {
        let row = |tf: &atiim::calibrate::fit::TireFit, p: Param| {
            tf.rows.iter().find(|r| r.param == p).unwrap().clone()
        };
        // l: the data do not move it, so its posterior is the prior: its mean (the
        // prior row's residual is 0 at the optimum) and, unscaled, its sd
        // (∂r/∂ln θ = θ/sd, so σ_θ = θ σ_lnθ = sd), within 1 %.
        let (mean, sd) = (6.5e-6, 0.5e-6);
        let r = row(tw, Param::L);
        assert!((r.value - mean).abs() <= 1e-2 * mean, "l: {}", r.value);
        let se = r.stderr.expect("a prior-determined input has a stderr");
        assert!((se - sd).abs() <= 1e-2 * sd, "l: stderr {se}");
        assert!(
            matches!(r.identifiability, Identifiability::PriorDetermined(_)),
            "l: {:?}",
            r.identifiability
        );
        let j = &json["tires"][&tw.tire]["params"]["l"];
        assert_eq!(j["identifiable"], false);
        assert_eq!(j["identifiability"], "prior-determined");
        assert_eq!(j["prior"]["mean"], mean);
        assert_eq!(j["prior"]["sd"], sd);
        // ∇z: the data and the prior together. Information adds (1/σ² = 1/σ_data² +
        // 1/σ_prior²), so its stderr is below the prior's sd, and it stays identifiable.
        let g = row(tw, Param::Gradz);
        assert_eq!(g.identifiability, Identifiability::Identifiable);
        assert!(g.stderr.unwrap() < 0.03, "∇z: stderr {:?}", g.stderr);
        assert_eq!(
            json["tires"][&tw.tire]["params"]["gradz"]["prior"]["sd"],
            0.03
        );
        // d: set by the dry tests; the priors move it by less than its stderr.
        let (dp, dw) = (row(tp, Param::D), row(tw, Param::D));
        assert_eq!(dw.identifiability, Identifiability::Identifiable);
        assert!(
            (dp.value - dw.value).abs() <= dw.stderr.unwrap(),
            "tire {}: d {} vs {}",
            tw.tire,
            dp.value,
            dw.value
        );
        // The prior rows add two rows to the count and their squares to χ².
        let uw = tw.uncertainty.as_ref().unwrap();
        let w = uw.with_prior.as_ref().unwrap();
        assert_eq!(w.n_rows, 2);
        assert!(w.chi2 >= uw.chi2);
        // AIC = n ln(χ²/n) + 2p over n data rows, or n + 2 rows with the priors.
        let (n, k) = (uw.n_data as f64, uw.n_free as f64);
        assert!((uw.aic - (n * (uw.chi2 / n).ln() + 2.0 * k)).abs() < 1e-9 * n);
        let n2 = n + 2.0;
        assert!((w.aic - (n2 * (w.chi2 / n2).ln() + 2.0 * k)).abs() < 1e-9 * n2);
        assert!(tp.uncertainty.as_ref().unwrap().with_prior.is_none());
    }
}

#[test]
fn a_bad_prior_names_its_key_and_line() {
    let dir = std::env::temp_dir().join(format!("atiim-priors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (body, want) in [
        ("prior = { mean = 0.35 }", "give either sd"),
        (
            "prior = { mean = 0.35, sd = 0.1, log_sd = 0.1 }",
            "give either sd",
        ),
        (
            "prior = { mean = 0.35, sd = -1.0 }",
            "must be finite and > 0",
        ),
        ("prior = { mean = -0.35, log_sd = 0.1 }", "needs mean > 0"),
        (
            "vary = false\nprior = { mean = 0.35, sd = 0.1 }",
            "needs vary = true",
        ),
    ] {
        let p = dir.join("exp.toml");
        std::fs::write(
            &p,
            format!("name = \"t\"\ncampaign = \"c\"\n[parameters.gradz]\n{body}\n"),
        )
        .unwrap();
        let err = experiment::read(&p).unwrap_err().to_string();
        // at the `prior` key's line (the table's header is line 3)
        let line = 4 + body.lines().position(|l| l.starts_with("prior")).unwrap();
        assert!(
            err.contains("parameters.gradz.prior")
                && err.contains(want)
                && err.contains(&format!(":{line}:")),
            "{body}: {err}"
        );
    }
}

#[test]
fn priors_with_shared_inputs_enter_once_per_entry_of_the_joint_vector() {
    use atiim::parameters::{Prior, Scope};
    // The shared-f campaign (truth f = 0.25): a tight prior on the shared f at 0.3,
    // and a tight prior on each tire's ∇z at 0.4.
    let mut e = experiment::read(&root().join("experiments/shared-f.toml")).unwrap();
    e.fit.profiles = false;
    for p in &mut e.parameters {
        p.prior = match p.param {
            Param::F => Some(Prior::Normal {
                mean: 0.3,
                sd: 1e-4,
            }),
            Param::Gradz => Some(Prior::Normal {
                mean: 0.4,
                sd: 1e-4,
            }),
            _ => None,
        };
    }
    assert_eq!(
        e.parameters
            .iter()
            .find(|p| p.param == Param::F)
            .unwrap()
            .scope,
        Scope::Shared
    );
    let fit = fit_experiment(&e, &|_, _| {}).unwrap();
    let shared = fit.shared.as_ref().expect("a joint fit");
    let unc = shared.uncertainty.as_ref().unwrap();
    // One row for the shared f, one per tire for ∇z.
    assert_eq!(unc.with_prior.as_ref().map(|w| w.n_rows), Some(1 + 3));
    // A prior 1e-4 wide against data that would put f at 0.25 and ∇z elsewhere: the
    // fit returns the priors' means within 1 %.
    let f = &shared.rows[0];
    assert!((f.value - 0.3).abs() <= 1e-2 * 0.3, "f = {}", f.value);
    assert_eq!(
        f.prior,
        Some(Prior::Normal {
            mean: 0.3,
            sd: 1e-4
        })
    );
    for tf in &fit.tires {
        let g = tf.rows.iter().find(|r| r.param == Param::Gradz).unwrap();
        assert!(
            (g.value - 0.4).abs() <= 1e-2 * 0.4,
            "tire {}: ∇z = {}",
            tf.tire,
            g.value
        );
        assert!(g.prior.is_some() && !g.shared);
        // A tire's view: its data rows and the prior rows of its inputs (f and its ∇z)
        let u = tf.uncertainty.as_ref().unwrap();
        assert_eq!(u.with_prior.as_ref().map(|w| w.n_rows), Some(2));
    }
    // fit.json gives the shared f's prior once under `shared`.
    let j = fit_json(&fit);
    assert!(!j["shared"]["params"]["f"]["prior"].is_null());
}
