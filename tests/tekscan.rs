//! The Tekscan reader and writer (docs/formats.md "Pressure maps"): the sample
//! export, a round trip, and every malformed file of the list, through the library
//! (the line it names) and through the `atiim` binary (exit code 1, file:line).

use atiim::io::tekscan::{self, pressure_unit, FrameChoice};
use atiim::synth::patch::{synthetic_map, PatchSpec};
use std::path::{Path, PathBuf};
use std::process::Command;

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tekscan-export-sample.csv")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-tekscan-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn reads_the_sample_export() {
    let e = tekscan::read(&sample()).unwrap();
    assert_eq!((e.rows, e.cols, e.frames.len()), (10, 12, 2));
    assert!((e.row_spacing - 8.4e-3).abs() < 1e-15 && (e.col_spacing - 8.4e-3).abs() < 1e-15);
    assert_eq!(e.unit.name, "kPa");
    let mean = e.pressure_map(FrameChoice::Mean, &sample()).unwrap();
    // Row 2 (1-based), column 5: 12.3944 and 12.2012 kPa in the two frames.
    assert!((mean.at(1, 4) - (12.3944 + 12.2012) / 2.0 * 1e3).abs() < 1e-9);
    let f2 = e.pressure_map(FrameChoice::Number(2), &sample()).unwrap();
    assert!((f2.at(1, 4) - 12.2012e3).abs() < 1e-9);
    assert_eq!(mean.at(0, 0), 0.0, "a blank sensel is no contact");
    assert!(e.pressure_map(FrameChoice::Number(3), &sample()).is_err());
}

#[test]
fn written_maps_read_back_identically() {
    // The writer prints each value in its shortest round-trip form: reading it back
    // gives the same pressures to 1e-12 relative (the kPa → Pa scaling's rounding).
    let m = synthetic_map(&PatchSpec {
        noise_rel: 0.03,
        threshold: 3e3,
        ..PatchSpec::clean(5600.0, 193e3, -0.12)
    });
    let text = tekscan::to_export_text(
        std::slice::from_ref(&m),
        pressure_unit("kPa").unwrap(),
        "rt.csv",
        "3150",
        3.0,
    );
    let e = tekscan::parse(&text, Path::new("rt.csv")).unwrap();
    let back = e
        .pressure_map(FrameChoice::Mean, Path::new("rt.csv"))
        .unwrap();
    assert_eq!((back.rows, back.cols), (m.rows, m.cols));
    for (a, b) in m.pressure.iter().zip(&back.pressure) {
        assert!((a - b).abs() <= 1e-12 * a.abs(), "{a} vs {b}");
    }
    assert!((back.dx - m.dx).abs() < 1e-15);
}

#[test]
fn mirror_flags_are_recorded_with_a_warning() {
    let text = std::fs::read_to_string(sample())
        .unwrap()
        .replace("MIRROR_ROW 0", "MIRROR_ROW 1");
    let e = tekscan::parse(&text, Path::new("m.csv")).unwrap();
    assert!(e.mirror_row && !e.mirror_col);
    assert!(
        e.warnings[0].contains("m.csv:22: MIRROR_ROW"),
        "{:?}",
        e.warnings
    );
}

#[test]
fn lowercase_blanks_units_and_a_trailing_comma_are_accepted() {
    let text = std::fs::read_to_string(sample())
        .unwrap()
        // (psi, not MPa: the sample's 140 read as MPa is beyond any contact pressure)
        .replace("UNITS kPa", "UNITS psi")
        .replacen("B,B,B,B,12.3944", "b,b,b,b,12.3944", 1)
        .replacen("12.2271,B,B,B,B\n", "12.2271,B,B,B,B,\n", 1);
    let e = tekscan::parse(&text, Path::new("x.csv")).unwrap();
    let m = e
        .pressure_map(FrameChoice::Number(1), Path::new("x.csv"))
        .unwrap();
    assert!((m.at(1, 4) - 12.3944 * atiim::units::PA_PER_PSI).abs() < 1e-6);
}

/// Each malformed variant of the sample: (name, edit, line the error must name,
/// words it must contain).
fn malformed() -> Vec<(&'static str, String, usize, &'static str)> {
    let s = std::fs::read_to_string(sample()).unwrap();
    let lines: Vec<&str> = s.lines().collect();
    let without = |k: usize| {
        let mut l = lines.clone();
        l.remove(k - 1);
        l.join("\n") + "\n"
    };
    let replace_line = |k: usize, new: &str| {
        let mut l: Vec<String> = lines.iter().map(|x| x.to_string()).collect();
        l[k - 1] = new.to_string();
        l.join("\n") + "\n"
    };
    // Line numbers of the sample: header 1–24 (ROWS 7, COLS 8, ROW_SPACING 9,
    // UNITS 21, MIRROR_ROW 22), "Frame 1" at 26, its rows 27–36,
    // "Frame 2" at 38, its rows 39–48.
    vec![
        ("short-frame", without(30), 37, "frame 1 has 9 rows"),
        (
            "short-row",
            replace_line(29, "B,B,140.8,184.8,B,B"),
            29,
            "row has 6 values, COLS says 12",
        ),
        (
            "not-a-number",
            replace_line(29, &lines[28].replacen("140.8140", "14O.8", 1)),
            29,
            "`14O.8` is not a number",
        ),
        (
            "negative",
            replace_line(29, &lines[28].replacen("140.8140", "-140.8140", 1)),
            29,
            "negative pressure",
        ),
        (
            "nan",
            replace_line(29, &lines[28].replacen("140.8140", "NaN", 1)),
            29,
            "not a finite pressure",
        ),
        (
            "unknown-unit",
            s.replace("UNITS kPa", "UNITS furlongs"),
            21,
            "unknown pressure unit `furlongs`",
        ),
        ("no-frame", lines[..24].join("\n") + "\n", 24, "no frame"),
        (
            "too-many-sensels",
            s.replace("ROWS 10", "ROWS 2000")
                .replace("COLS 12", "COLS 600"),
            8,
            "exceeds 1000000 sensels",
        ),
        (
            "spacing-without-unit",
            s.replace("ROW_SPACING 0.840000 cm", "ROW_SPACING 0.84"),
            9,
            "has no unit",
        ),
        ("missing-rows", without(7), 25, "no `ROWS` line"),
        (
            "extra-row",
            replace_line(37, lines[27]),
            37,
            "more than 10 rows",
        ),
        (
            "bad-frame-number",
            s.replace("Frame 2", "Frame two"),
            38,
            "frame number",
        ),
        (
            "garbage-header",
            replace_line(3, "this is not a header"),
            3,
            "expected a header line",
        ),
    ]
}

#[test]
fn every_malformed_export_is_rejected_with_its_line() {
    for (name, text, line, words) in malformed() {
        let err = tekscan::parse(&text, Path::new("bad.csv")).expect_err(name);
        assert_eq!(err.line(), Some(line), "{name}: {err}");
        assert!(err.to_string().contains(words), "{name}: {err}");
        assert!(
            err.to_string().starts_with(&format!("bad.csv:{line}: ")),
            "{name}: {err}"
        );
    }
}

#[test]
fn the_binary_exits_1_naming_file_and_line_for_each_malformed_export() {
    let dir = scratch("cli");
    let compounds = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/materials/compounds.toml");
    for (name, text, line, words) in malformed() {
        let path = dir.join(format!("{name}.csv"));
        std::fs::write(&path, text).unwrap();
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
            ])
            .args(["--f", "0.1", "--d", "2e-3", "--map"])
            .arg(&path)
            .arg("--compounds")
            .arg(&compounds)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("{}:{line}: ", path.display())),
            "{name}: {stderr}"
        );
        assert!(stderr.contains(words), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
