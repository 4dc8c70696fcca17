//! Shared inputs: one f for tires B, C and G of the synthetic `shared-f` campaign
//! (truth f = 0.25 for all three), fitted jointly with d, ∇z and l per tire.

use atiim::calibrate::experiment;
use atiim::calibrate::fit::fit_experiment;
use atiim::model::inputs::Param;
use atiim::parameters::Scope;
use atiim::report::fit::fit_json;
use std::path::Path;

fn shared_f() -> experiment::Experiment {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/shared-f.toml");
    let mut e = experiment::read(&path).unwrap();
    e.fit.profiles = false;
    e
}

#[test]
fn one_f_for_three_tires_is_recovered_with_a_smaller_error_than_per_tire_fits() {
    let e = shared_f();
    let f_spec = e.parameters.iter().find(|p| p.param == Param::F).unwrap();
    assert_eq!(f_spec.scope, Scope::Shared);
    let joint = fit_experiment(&e, &|_, _| {}).unwrap();
    let shared = joint.shared.as_ref().expect("a joint fit");
    assert_eq!(shared.status.name(), "converged", "{:?}", shared.status);
    let f = &shared.rows[0];
    assert_eq!(f.param, Param::F);
    let se = f.stderr.expect("f is identifiable jointly");
    // The campaign's truth, one f for all tires, within three standard errors.
    assert_eq!(f.truth, Some(0.25));
    assert!((f.value - 0.25).abs() <= 3.0 * se, "f = {} ± {se}", f.value);
    // Every tire carries the same value and error, marked shared.
    for tf in &joint.tires {
        let r = tf.rows.iter().find(|r| r.param == Param::F).unwrap();
        assert!(r.shared);
        assert_eq!((r.value, r.stderr), (f.value, f.stderr), "tire {}", tf.tire);
    }
    // The joint vector: f once, then d, ∇z, l per tire.
    assert_eq!(shared.free.len(), 1 + 3 * 3);
    // Per-tire fits of f on the same data: each has a larger standard error than
    // the joint one (three tires' tests inform one f).
    let mut per_tire = e.clone();
    for p in &mut per_tire.parameters {
        p.scope = Scope::PerTire;
    }
    let separate = fit_experiment(&per_tire, &|_, _| {}).unwrap();
    assert!(separate.shared.is_none());
    for tf in &separate.tires {
        let r = tf.rows.iter().find(|r| r.param == Param::F).unwrap();
        let s = r.stderr.expect("f identifiable per tire on this campaign");
        assert!(se < s, "tire {}: joint {se} vs per-tire {s}", tf.tire);
    }
    // fit.json: each tire's f with "shared": true, and f once under "shared".
    let j = fit_json(&joint);
    for t in ["B", "C", "G"] {
        assert_eq!(j["tires"][t]["params"]["f"]["shared"], true);
        assert_eq!(j["tires"][t]["params"]["f"]["value"], f.value);
    }
    assert_eq!(j["shared"]["params"]["f"]["value"], f.value);
    assert_eq!(j["shared"]["params"]["f"]["stderr"], se);
    assert_eq!(j["shared"]["n_free"], 10);
}

#[test]
fn per_tire_false_shares_every_fitted_input() {
    let dir = std::env::temp_dir().join(format!("atiim-shared-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("exp.toml");
    std::fs::write(
        &p,
        "name = \"t\"\ncampaign = \"c\"\n[parameters.gradz]\nvary = false\ninit = 0.3\n[fit]\nper_tire = false\n",
    )
    .unwrap();
    let e = experiment::read(&p).unwrap();
    for s in &e.parameters {
        let want = if s.vary {
            Scope::Shared
        } else {
            Scope::PerTire
        };
        assert_eq!(s.scope, want, "{}", s.param.name());
    }
    assert!(e.parameters.iter().any(|s| s.vary));
}

#[test]
fn profile_of_a_shared_input_refits_the_joint_problem() {
    // Profiles on: f's profile pins the one f of all tires and refits every tire's
    // d, ∇z and l with it (the whole joint problem).
    let mut e = shared_f();
    e.fit.profiles = true;
    let joint = fit_experiment(&e, &|_, _| {}).unwrap();
    let shared = joint.shared.as_ref().unwrap();
    let f = &shared.rows[0];
    let (lo, hi) = match f.profile_ci95 {
        Some((Some(lo), Some(hi))) => (lo, hi),
        other => panic!("f's profile interval: {other:?}"),
    };
    // It contains the joint estimate, and (f enters smoothly; its relative error is
    // ~5 %) agrees with the linearised f·exp(±1.96 σ_ln f) within a factor 1.5 in
    // width and 1σ in centre.
    assert!(lo < f.value && f.value < hi, "{lo} < {} < {hi}", f.value);
    let (a, b) = f.ci95.expect("linearised interval");
    let ratio = (hi - lo) / (b - a);
    assert!(
        (1.0 / 1.5..=1.5).contains(&ratio),
        "widths: profile {lo}..{hi}, linearised {a}..{b}"
    );
    let se = f.stderr.unwrap();
    assert!(
        (0.5 * (lo + hi) - 0.5 * (a + b)).abs() <= se,
        "centres {lo}..{hi} vs {a}..{b}"
    );
    // Every tire reports the same interval for the shared f, and a profile for its
    // own inputs too.
    for tf in &joint.tires {
        let r = tf.rows.iter().find(|r| r.param == Param::F).unwrap();
        assert_eq!(r.profile_ci95, f.profile_ci95, "tire {}", tf.tire);
        assert_eq!(tf.profiles.len(), 4, "tire {}: f, d, ∇z, l", tf.tire);
        assert!(tf
            .warnings
            .iter()
            .all(|w| !w.contains("profiles are not computed")));
    }
}
