//! `atiim simulate` as a user runs it (docs/formats.md): the JSON keys, where each
//! input comes from, the error for a missing one, and `--out`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn simulate(extra: &[&str]) -> Output {
    simulate_on("B", "-1", extra)
}

fn simulate_at(speed: &str, extra: &[&str]) -> Output {
    simulate_full("B", speed, "-1", extra)
}

fn simulate_on(tire: &str, ice_temp_c: &str, extra: &[&str]) -> Output {
    simulate_full(tire, "5", ice_temp_c, extra)
}

fn simulate_full(tire: &str, speed: &str, ice_temp_c: &str, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_atiim"))
        .arg("simulate")
        .arg("--map")
        .arg(root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv"))
        .arg("--compounds")
        .arg(root().join("datasets/materials/compounds.toml"))
        .args([
            "--tire",
            tire,
            "--speed",
            speed,
            "--slip",
            "0.1",
            "--ice-temp",
            ice_temp_c,
        ])
        .args(extra)
        .output()
        .unwrap()
}

fn json(out: &Output) -> Value {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn json_has_the_interface_keys_and_consistent_values() {
    // At the rig's 0.06 m/s under the default reading (the point source, docs/model.md
    // §3b) the patch is part wet, part dry: every average is defined.
    let v = json(&simulate_at(
        "0.06",
        &["--f", "0.1", "--d", "2e-3", "--json", "--load", "4000"],
    ));
    assert_eq!(v["model"]["thermal"], "point-source");
    assert!(v["n_wet_cells"].as_u64().unwrap() > 0);
    for key in [
        "mu_visc",
        "mu_dry",
        "mu_total",
        "wet_fraction",
        "contact_area_m2",
        "wet_area_m2",
        "dT_wet_C",
        "dT_dry_C",
        "load_from_map_N",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    // Eq. 27 from the printed parts, to the printed precision (JSON keeps f64).
    let a_r = v["wet_fraction"].as_f64().unwrap();
    let total = a_r * v["mu_visc"].as_f64().unwrap() + (1.0 - a_r) * v["mu_dry"].as_f64().unwrap();
    assert!((v["mu_total"].as_f64().unwrap() - total).abs() < 1e-15);
    // The shipped map is synthetic at 4 kN: Σp·A within 1 % (sensor noise).
    assert!((v["load_from_map_N"].as_f64().unwrap() - 4000.0).abs() < 40.0);
    assert_eq!(v["input_sources"]["gradz"], "compound");
    assert_eq!(v["input_sources"]["mu_s"], "default");
}

#[test]
fn a_missing_input_is_an_error_that_names_it() {
    let out = simulate(&["--d", "2e-3"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("input `f` is not given"), "{err}");
}

#[test]
fn flags_override_params_which_override_the_compound() {
    let dir = scratch("params");
    let params = dir.join("params.toml");
    std::fs::write(&params, "[tire.B]\nf = 0.2\nd = 3e-3\ngradz = 0.5\n").unwrap();
    let p = params.to_str().unwrap();
    let v = json(&simulate_at(
        "0.06",
        &["--params", p, "--d", "1e-3", "--json"],
    ));
    assert_eq!(v["inputs"]["f"], 0.2);
    assert_eq!(v["inputs"]["d"], 1e-3);
    assert_eq!(v["inputs"]["gradz"], 0.5);
    assert_eq!(v["input_sources"]["d"], "flag");
    assert_eq!(v["input_sources"]["gradz"], "params");
    assert_eq!(v["input_sources"]["l"], "compound");
    // μ_dry ∝ 1/d exactly: halving d from 2e-3 to 1e-3 doubles it.
    let v2 = json(&simulate_at(
        "0.06",
        &["--params", p, "--d", "2e-3", "--json"],
    ));
    let ratio = v["mu_dry"].as_f64().unwrap() / v2["mu_dry"].as_f64().unwrap();
    assert!((ratio - 2.0).abs() < 1e-12);
    // A params file with an unknown input names the key and its line.
    std::fs::write(&params, "[tire.B]\nf = 0.2\nfoo = 1.0\n").unwrap();
    let out = simulate(&["--params", p]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("params.toml:3: tire.B.foo: unknown model input"),
        "{err}"
    );
}

#[test]
fn bad_compounds_and_unknown_tire_are_named() {
    let dir = scratch("compounds");
    let bad = dir.join("compounds.toml");
    let text = std::fs::read_to_string(root().join("datasets/materials/compounds.toml")).unwrap();
    std::fs::write(
        &bad,
        text.replacen("conductivity_W_mK = 0.3", "conductivity_W_mk = 0.3", 1),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_atiim"))
        .args([
            "simulate",
            "--tire",
            "B",
            "--speed",
            "5",
            "--slip",
            "0.1",
            "--ice-temp",
            "-1",
            "--f",
            "0.1",
            "--d",
            "2e-3",
        ])
        .arg("--map")
        .arg(root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv"))
        .arg("--compounds")
        .arg(&bad)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("compounds.toml:19:") && err.contains("conductivity_W_mk"),
        "{err}"
    );
    let out = simulate_on("Z", "-1", &["--f", "0.1", "--d", "2e-3"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown tire `Z` (known: B, C, G)"), "{err}");
    // Ice at the melting point, or at −41 °C where Eq. 18 gives no quasi-liquid
    // layer, is outside the model: the flag named, before any evaluation, exit 1.
    for ice in ["0", "-41"] {
        let out = simulate_on("B", ice, &["--f", "0.1", "--d", "2e-3"]);
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!(
                "--ice-temp {ice}: the model needs ice below 0 °C and above −41 °C"
            )),
            "{err}"
        );
    }
    // A value at the edge of f64 is quoted as written, on one line.
    let out = simulate_on(
        "B",
        "-1",
        &["--f", "0.1", "--d", "2e-3", "--tire-temp", "1e300"],
    );
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--tire-temp 1e300: a tread temperature must lie in [-60, 100] °C"),
        "{err}"
    );
}

#[test]
fn out_writes_every_field_as_csv_and_picture() {
    let dir = scratch("out");
    let out = simulate(&["--f", "0.1", "--d", "2e-3", "--out", dir.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "pressure_kPa",
        "temperature_rise_K",
        "film_height_nm",
        "mu_visc",
        "wet",
    ] {
        let csv = std::fs::read_to_string(dir.join(format!("{f}.csv"))).unwrap();
        assert_eq!(csv.lines().count(), 44, "{f}.csv has one line per map row");
        let svg = std::fs::read_to_string(dir.join(format!("{f}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<rect"), "{f}.svg");
    }
    // cells.csv: one line per contact cell; its wet count equals the summary's.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let cells = std::fs::read_to_string(dir.join("cells.csv")).unwrap();
    let rows: Vec<&str> = cells.lines().skip(1).collect();
    assert_eq!(
        rows.len() as u64,
        summary["n_contact_cells"].as_u64().unwrap()
    );
    let wet = rows
        .iter()
        .filter(|r| r.split(',').nth(6) == Some("1"))
        .count();
    assert_eq!(wet as u64, summary["n_wet_cells"].as_u64().unwrap());
    // No temporary file is left behind.
    assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains(".tmp-")));
}

#[test]
fn approx_film_warns_beyond_its_melting_index_range() {
    // At 5 m/s the wet cells stay below I_m = 0.1 (no warning); at 10 m/s I_m ∝ v²
    // quadruples past it and the approx solver says so, naming --film ode.
    let quiet = json(&simulate(&["--f", "0.1", "--d", "2e-3", "--json"]));
    assert!(quiet["max_melting_index"].as_f64().unwrap() < 0.1);
    assert_eq!(quiet["warnings"].as_array().unwrap().len(), 0);
    let out = simulate_at("10", &["--f", "0.1", "--d", "2e-3", "--json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("> 0.1") && err.contains("--film ode is the reference"),
        "{err}"
    );
    let v = json(&out);
    let ratio =
        v["max_melting_index"].as_f64().unwrap() / quiet["max_melting_index"].as_f64().unwrap();
    assert!(
        ratio > 3.0 && ratio < 5.0,
        "I_m ∝ v_s² (κ_x moves a little with the wet cells): {ratio}"
    );
}

/// `simulate --json` is the typed record: it reads back into
/// `atiim::simulate::SimulateRecord` and writes out as the same JSON value, and the
/// library's `simulate::run` on the same map gives the same record (the Python
/// module's path), bit for bit.
#[test]
fn json_is_the_typed_record_and_the_library_gives_the_same() {
    use atiim::simulate::{Request, SimulateRecord};
    let out = simulate(&["--f", "2.6e-3", "--d", "7.5e-3", "--json"]);
    let v = json(&out);
    let rec: SimulateRecord = serde_json::from_value(v.clone()).unwrap();
    assert_eq!(serde_json::to_value(&rec).unwrap(), v);

    let map_path = root().join("datasets/maps/synthetic-4kN-144kPa-s010.csv");
    let export = atiim::io::tekscan::read(&map_path).unwrap();
    let map = export
        .pressure_map(atiim::io::tekscan::FrameChoice::Mean, &map_path)
        .unwrap();
    let compounds_path = root().join("datasets/materials/compounds.toml");
    let compounds = atiim::io::compounds::read(&compounds_path).unwrap();
    let tc = compounds.tire("B", &compounds_path).unwrap();
    let given = [
        (atiim::model::inputs::Param::F, 2.6e-3),
        (atiim::model::inputs::Param::D, 7.5e-3),
    ]
    .into_iter()
    .collect();
    let req = Request {
        tire: "B",
        speed_mps: 5.0,
        slip: 0.1,
        ice_temp_c: -1.0,
        tire_temp_c: None,
        threshold_pa: 0.0,
        given,
        params: None,
        // the CLI's flag defaults (`--observation direct`, point source, β a number,
        // area weighting) are the paper's reading, no longer `Variant::default()`
        // (whose observation is the brush since the brush became the default)
        variant: atiim::model::variant::Variant::PAPER,
        film: atiim::model::friction::FilmSolver::Approx,
        fields: false,
        context: "simulate map".into(),
    };
    let sim = atiim::simulate::run(&map, tc, &req, export.warnings.clone()).unwrap();
    assert_eq!(sim.record, rec);
}
