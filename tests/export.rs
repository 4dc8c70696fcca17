//! `atiim export tir`: the Magic Formula 6.1 file of a brush-observation fit,
//! evaluated by an MF 6.1 implementation written here from Pacejka's equations
//! (Tire and Vehicle Dynamics, 3rd ed., §4.3.2, (4.E9)–(4.E18); not the export's
//! own code), follows `atiim predict` at the file's FNOMIN and ice condition within
//! 3 % of the peak |F_x| (RMS over slip −0.3…0.3, the tolerance: a tire
//! model's usual fitting target); export.json reads back into its type; the direct
//! observation, whose F_x jumps at s = 0, is refused with the reason.

mod common;
use atiim::export::TirExport;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// A `.tir` file's `NAME = value` entries (sections and `$` comments dropped,
/// quotes removed).
fn read_tir(path: &Path) -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let line = line.split('$').next().unwrap().trim();
        if line.is_empty() || line.starts_with('[') {
            continue;
        }
        let (k, v) = line.split_once('=').unwrap_or_else(|| panic!("{line}"));
        out.insert(
            k.trim().to_string(),
            v.trim().trim_matches('\'').to_string(),
        );
    }
    out
}

/// Pure-longitudinal MF 6.1, every λ = 1, from the book (see the module docs).
fn mf61_fx(t: &BTreeMap<String, String>, kappa: f64, fz: f64, p: f64) -> f64 {
    let c = |k: &str| -> f64 {
        t.get(k)
            .unwrap_or_else(|| panic!("{k} missing"))
            .parse()
            .unwrap()
    };
    let fz0 = c("FNOMIN");
    let dfz = (fz - fz0) / fz0;
    let dpi = (p - c("NOMPRES")) / c("NOMPRES");
    let shx = c("PHX1") + c("PHX2") * dfz;
    let kx = kappa + shx;
    let cx = c("PCX1");
    let mux = (c("PDX1") + c("PDX2") * dfz) * (1.0 + c("PPX3") * dpi + c("PPX4") * dpi * dpi);
    let dx = mux * fz;
    let ex =
        (c("PEX1") + c("PEX2") * dfz + c("PEX3") * dfz * dfz) * (1.0 - c("PEX4") * kx.signum());
    let kxk = fz
        * (c("PKX1") + c("PKX2") * dfz)
        * (c("PKX3") * dfz).exp()
        * (1.0 + c("PPX1") * dpi + c("PPX2") * dpi * dpi);
    let bx = kxk / (cx * dx + 1e-9);
    let svx = fz * (c("PVX1") + c("PVX2") * dfz);
    dx * (cx * (bx * kx - ex * (bx * kx - (bx * kx).atan())).atan()).sin() + svx
}

#[test]
fn a_tir_of_a_brush_fit_follows_predict_within_3_percent_of_the_peak() {
    let dir = common::scratch("export", "tir");
    let out = dir.join("tir");
    let exp = s(&root().join("experiments/rig-table3.toml"));
    let (code, stdout, err) = common::atiim_cli(&["export", "tir", &exp, "--out", &s(&out)]);
    assert_eq!(code, 0, "{err}");
    let e: TirExport =
        serde_json::from_str(&std::fs::read_to_string(out.join("export.json")).unwrap()).unwrap();
    // three tires × two ice conditions of the campaign (−10 °C at 5.6 kN, −1 °C at 4 kN)
    assert_eq!(e.files.len(), 6, "{stdout}");
    let mut checked = 0;
    for f in &e.files {
        let tir = read_tir(&out.join(&f.file));
        assert_eq!(tir["FITTYP"], "61");
        for section in [
            "[MDI_HEADER]",
            "[UNITS]",
            "[MODEL]",
            "[DIMENSION]",
            "[OPERATING_CONDITIONS]",
            "[VERTICAL]",
            "[LONGITUDINAL_COEFFICIENTS]",
        ] {
            assert!(
                std::fs::read_to_string(out.join(&f.file))
                    .unwrap()
                    .contains(section),
                "{}: {section}",
                f.file
            );
        }
        let fnomin: f64 = tir["FNOMIN"].parse().unwrap();
        let nompres: f64 = tir["NOMPRES"].parse().unwrap();
        let speed: f64 = tir["LONGVL"].parse().unwrap();
        // the model as `atiim predict` gives it at the file's load, ice and speed
        let p = dir.join(format!("predict-{}", f.file));
        let (code, _, err) = common::atiim_cli(&[
            "predict",
            &exp,
            "--tire",
            &f.tire,
            "--load",
            &format!("{fnomin}"),
            "--speed",
            &format!("{speed}"),
            "--ice-temp",
            &format!("{}", f.ice_temp_c),
            "--sweep",
            "slip=-0.3:0.3:61",
            "--out",
            &s(&p),
        ]);
        assert_eq!(code, 0, "{err}");
        let csv = std::fs::read_to_string(p.join("curves.csv")).unwrap();
        let mut lines = csv.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
        let (ks, kf, kl, kp) = (
            col("slip"),
            col("fx_N"),
            col("load_N"),
            col("inflation_kPa"),
        );
        let (mut ss, mut n, mut peak) = (0.0, 0, 0.0f64);
        for l in lines {
            // (the map column holds no comma: "measured maps/… (test …)")
            let c: Vec<&str> = l.split(',').collect();
            let (kappa, fx): (f64, f64) = (c[ks].parse().unwrap(), c[kf].parse().unwrap());
            let load: f64 = c[kl].parse().unwrap();
            assert!((load - fnomin).abs() < 1e-6 * fnomin);
            let pressure = 1e3 * c[kp].parse::<f64>().unwrap();
            ss += (mf61_fx(&tir, kappa, load, pressure) - fx).powi(2);
            n += 1;
            peak = peak.max(fx.abs());
        }
        assert_eq!(n, 61);
        let rms = (ss / n as f64).sqrt() / peak;
        // the export's own figure, from its own formula: the same to rounding
        let own = f
            .curves
            .iter()
            .find(|c| c.load_n == fnomin)
            .unwrap()
            .rms_rel;
        assert!(
            (rms - own).abs() < 1e-6,
            "{}: {rms} vs the export's {own}",
            f.file
        );
        let _ = nompres;
        eprintln!("{}: RMS {:.2} % of the peak |F_x|", f.file, 100.0 * rms);
        if f.ice_temp_c < -5.0 {
            // well below melting the model's curve is MF-shaped
            assert!(rms <= 0.03, "{}: RMS {:.2} %", f.file, 100.0 * rms);
            checked += 1;
        } else if rms > 0.03 {
            // near 0 °C the melting drop is beyond the formula: said in the file
            let text = std::fs::read_to_string(out.join(&f.file)).unwrap();
            assert!(
                text.contains("a shape a Magic Formula cannot take"),
                "{}",
                f.file
            );
        }
    }
    assert_eq!(checked, 3, "one file per tire at −10 °C");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_direct_observation_is_refused_with_the_reason() {
    let dir = common::scratch("export", "direct");
    let exp = s(&root().join("experiments/rig-table3-direct.toml"));
    let (code, _, err) = common::atiim_cli(&["export", "tir", &exp, "--out", &s(&dir.join("t"))]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("jumps from −μ_total F_z to +μ_total F_z at s = 0")
            && err.contains("observation = \"brush\""),
        "{err}"
    );
    assert!(!dir.join("t").join("export.json").exists());
    // bad flags: named, before any work
    for (args, want) in [
        (vec!["--slip-max", "1.5"], "--slip-max 1.5"),
        (vec!["--points", "3"], "--points 3"),
        (vec!["--radius", "-1"], "--radius -1"),
        // extremes a hostile pass tried (issue 31): a grid inside the peak, a radius
        // that printed 320 digits into the file, a diameter in mm
        (vec!["--slip-max", "1e-9"], "give a slip ratio in [0.02, 1)"),
        (
            vec!["--radius", "1e-320"],
            "--radius 1e-320: give the unloaded radius in m",
        ),
        (vec!["--radius", "632"], "a diameter in mm is a slip"),
    ] {
        let rig = s(&root().join("experiments/rig-table3.toml"));
        let mut all = vec!["export", "tir", rig.as_str()];
        all.extend(args);
        let (code, _, err) = common::atiim_cli(&all);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(want), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn params_csv_holds_the_numbers_of_fit_json_and_params_toml_the_stderr() {
    // issue 32: a flat table of the identified inputs (value, stderr, Wald and
    // profile bounds, identifiability) — the same f64 as fit.json, to the bit
    // (both the shortest round-trip text of one number)
    use atiim::calibrate::record::FitRecord;
    let dir = common::scratch("export", "params");
    let exp = s(&root().join("python/tests/data/outdoor-b-small.toml"));
    let out = dir.join("fit");
    let (code, _, err) = common::atiim_cli(&["fit", &exp, "--out", &s(&out)]);
    assert_eq!(code, 0, "{err}");
    let rec: FitRecord =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    let csv = std::fs::read_to_string(out.join("params.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "tire,input,unit,value,stderr,wald_lo95,wald_hi95,profile_lo95,profile_hi95,identifiable,identifiability,reason,vary"
    );
    let num = |c: &str| -> Option<f64> { (!c.is_empty()).then(|| c.parse().unwrap()) };
    let mut n = 0;
    for l in lines {
        // (no reason holds a comma in this fit; a quoted one would)
        let c: Vec<&str> = l.split(',').collect();
        let p = &rec.tires[c[0]].params[c[1]];
        assert_eq!(c[2], p.unit);
        assert_eq!(num(c[3]).unwrap().to_bits(), p.value.to_bits(), "{l}");
        assert_eq!(
            num(c[4]).map(f64::to_bits),
            p.stderr.map(f64::to_bits),
            "{l}"
        );
        assert_eq!(num(c[5]), p.ci95.map(|w| w[0]), "{l}");
        assert_eq!(num(c[6]), p.ci95.map(|w| w[1]), "{l}");
        assert_eq!(num(c[7]), p.profile_ci95.and_then(|w| w[0]), "{l}");
        assert_eq!(num(c[8]), p.profile_ci95.and_then(|w| w[1]), "{l}");
        assert_eq!(c[10], p.identifiability);
        n += 1;
    }
    let want: usize = rec.tires.values().map(|t| t.params.len()).sum();
    assert_eq!(n, want);
    // params.toml: each identified value with its stderr in the comment
    let toml = std::fs::read_to_string(out.join("params.toml")).unwrap();
    for (tire, t) in &rec.tires {
        for (name, p) in &t.params {
            if let (Some(se), true) = (p.stderr, p.identifiability == "identified") {
                let want = format!("± {se:.3e} (stderr)");
                let line = toml
                    .lines()
                    .find(|l| l.starts_with(&format!("{name} = ")))
                    .unwrap_or_else(|| panic!("{tire} {name}: {toml}"));
                assert!(line.contains(&want), "{line} (want {want})");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
