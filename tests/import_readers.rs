//! The readers of raw rig records (src/io/import, docs/formats.md "Raw rig
//! records"): the σ of a window mean against an AR(1) process whose
//! autocorrelation time is known, the steady window on a synthetic run, two TYDEX
//! channel-naming conventions that must import to the same SI values, and every
//! malformed input of the list, each refused naming the file and the line.

use atiim::io::import::series::{self, Units};
use atiim::io::import::stats::{slip_series, window_mean};
use atiim::io::import::tydex;
use atiim::io::import::window::{steady_window, SteadyRule};
use atiim::io::import::{ChannelMap, Quantity, Record};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::fmt::Write as _;
use std::path::Path;

/// An AR(1) series x_t = φ x_{t−1} + ε_t, ε ~ N(0, 1), started in its stationary
/// distribution (sd 1/√(1 − φ²)).
fn ar1(rng: &mut ChaCha8Rng, phi: f64, n: usize) -> Vec<f64> {
    let z = |rng: &mut ChaCha8Rng| -> f64 { rng.sample(StandardNormal) };
    let mut x = Vec::with_capacity(n);
    let mut v = z(rng) / (1.0 - phi * phi).sqrt();
    for _ in 0..n {
        x.push(v);
        v = phi * v + z(rng);
    }
    x
}

#[test]
fn the_sigma_of_a_window_mean_matches_an_ar1_process() {
    let (phi, n, draws) = (0.8f64, 5000usize, 200usize);
    let tau = (1.0 + phi) / (1.0 - phi); // 9
    let var_x = 1.0 / (1.0 - phi * phi);
    // The exact variance of the mean of n AR(1) samples:
    // Var(x̄) = (σ_x²/n)·[1 + 2 Σ_{k<n} (1 − k/n) φ^k].
    let sum: f64 = (1..n)
        .map(|k| (1.0 - k as f64 / n as f64) * phi.powi(k as i32))
        .sum();
    let sigma_true = (var_x / n as f64 * (1.0 + 2.0 * sum)).sqrt();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut means, mut sigmas, mut taus) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..draws {
        let w = window_mean(&ar1(&mut rng, phi, n), 0.0).unwrap();
        assert!(w.tau.converged, "n = 5000 is ≫ 5τ = 45");
        means.push(w.mean);
        sigmas.push(w.sigma_mean);
        taus.push(w.tau.tau);
    }
    let avg = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let tau_hat = avg(&taus);
    let sigma_hat = avg(&sigmas);
    let m = avg(&means);
    let spread = (means.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (draws - 1) as f64).sqrt();
    // ±15 %: one draw's τ̂ has a relative sd of about √(2(2M+1)/n) ≈ 0.2 (M ≈ 45),
    // 0.014 for the mean of 200; the bias of the windowed sum (the tail beyond M,
    // φ^46 ≈ 4e-5, and the mean's subtraction, ≈ 2Mτ/n ≈ 0.2 in τ) is a few percent.
    assert!(
        (tau_hat / tau - 1.0).abs() < 0.15,
        "τ̂ = {tau_hat}, τ = {tau}"
    );
    // the estimated σ of the mean against the analytic s·√(τ/n): the same errors, halved
    assert!(
        (sigma_hat / sigma_true - 1.0).abs() < 0.15,
        "σ̂ = {sigma_hat}, analytic {sigma_true}"
    );
    // the empirical spread of the 200 means: an sd from 200 draws has a relative
    // standard error of 1/√398 = 5 %, so ±15 % is three of them
    assert!(
        (spread / sigma_true - 1.0).abs() < 0.15,
        "spread of the means {spread}, analytic {sigma_true}"
    );
    assert!(
        (sigma_hat / spread - 1.0).abs() < 0.15,
        "σ̂ = {sigma_hat}, spread {spread}"
    );
}

#[test]
fn the_steady_window_lies_inside_the_true_steady_stretch() {
    // 60 s at 100 Hz: F_z, V and slip settle exponentially from the start, and F_z
    // steps up by 10 % at 40 s.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut noise = |sd: f64| -> f64 { sd * rng.sample::<f64, _>(StandardNormal) };
    let n = 6000;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
    let fz: Vec<f64> = t
        .iter()
        .map(|&t| {
            let plateau = if t < 40.0 { 4000.0 } else { 4400.0 };
            plateau - 1200.0 * (-t / 2.0).exp() + noise(5.0)
        })
        .collect();
    let v: Vec<f64> = t
        .iter()
        .map(|&t| 5.0 - (-t / 1.5).exp() + noise(0.005))
        .collect();
    let slip: Vec<f64> = t
        .iter()
        .map(|&t| -0.1 + 0.1 * (-t).exp() + noise(0.0005))
        .collect();
    let rule = SteadyRule {
        settling: 1.0,
        fz_rel: 0.02,
        v_rel: 0.01,
        slip_abs: 0.005,
        min_duration: 10.0,
    };
    let w = steady_window(&t, &fz, &v, &slip, &rule).unwrap();
    // The true steady stretch: from where every noise-free transient is within
    // 2·tol of its plateau (the rule lets a window's range reach 2·tol, so no
    // window can start earlier): F_z 1200 e^{−t/2} ≤ 160 N → t ≥ 2 ln 7.5 = 4.03 s
    // (V: 3.45 s, slip: 2.30 s), to the step at 40 s.
    let t_steady = 2.0 * 7.5f64.ln();
    assert!(w.t_start >= t_steady, "{w:?} starts before {t_steady} s");
    assert!(w.t_end < 40.0, "{w:?} crosses the step at 40 s");
    // And it covers the stretch: at 8 s the F_z transient is 22 N and the noise
    // (σ = 5 N, at most ±25 N in 6000 draws) keeps the range well under 160 N, so
    // a window must start by then and run to the last sample before the step.
    assert!(w.t_start <= 8.0, "{w:?}");
    assert!(w.t_end >= 39.99 - 1e-9, "{w:?}");
}

/// The truth of the two TYDEX files: (t s, F_x N, F_z N, V m/s, ω rad/s, T °C).
fn truth() -> Vec<[f64; 6]> {
    (0..50)
        .map(|k| {
            let x = k as f64;
            let v = 5.0 + 0.01 * (2.0 * x).sin();
            [
                0.01 * x,
                -1500.0 + 20.0 * x.sin(),
                4000.0 + 10.0 * x.cos(),
                v,
                v * (1.0 - 0.1 + 0.001 * x.cos()) / 0.3,
                -5.0 + 0.1 * (0.3 * x).sin(),
            ]
        })
        .collect()
}

/// A TYDEX file: channels (name, description, unit, factor) and, per truth row,
/// the numbers to write.
fn tydex_text(channels: &[(&str, &str, &str, f64)], row: impl Fn(&[f64; 6]) -> Vec<f64>) -> String {
    let mut s = String::from(
        "**HEADER\nRELEASE   Release of TYDEX-Format   1.3\nSUPPLIER  ice rig 2\n\
         **COMMENTS\nbraking run, synthetic\n**CONSTANTS\n\
         RE        Effective rolling radius        m      0.3\n**MEASURCHANNELS\n",
    );
    for (name, description, unit, factor) in channels {
        let _ = writeln!(s, "{name:<10}{description:<40}{unit:<8}{factor}");
    }
    s.push_str("**MEASURDATA\n");
    for r in truth() {
        let cells: Vec<String> = row(&r).iter().map(|x| format!("{x}")).collect();
        let _ = writeln!(s, "{}", cells.join("  "));
    }
    s.push_str("**END\n");
    s
}

fn map(entries: &[(&str, &str, Quantity)]) -> ChannelMap {
    entries
        .iter()
        .map(|&(file, ours, q)| (file.to_string(), (ours.to_string(), q)))
        .collect()
}

#[test]
fn two_tydex_naming_conventions_import_to_the_same_si_values() {
    let a = tydex_text(
        &[
            ("TIME", "Time", "s", 1.0),
            ("FX", "Longitudinal force", "N", 1.0),
            ("FZW", "Vertical force, wheel", "N", 1.0),
            ("VX", "Carriage speed", "m/s", 1.0),
            ("OMEGA", "Wheel angular speed", "rad/s", 1.0),
            ("TTREAD", "Tread temperature", "degC", 1.0),
        ],
        |r| r.to_vec(),
    );
    // The other writer: time in ms, forces in kN (F_z recorded in units of 10 N, a
    // factor of 0.01 kN), speed in km/h, wheel speed in rpm, temperature in K, and
    // a slip-angle channel no quantity covers (skipped with a note).
    let b = tydex_text(
        &[
            ("ZEIT", "Time since trigger", "ms", 1.0),
            ("FX_W", "Fx wheel", "kN", 1.0),
            ("FZ_W", "Fz wheel", "kN", 0.01),
            ("V_X", "Speed", "km/h", 1.0),
            ("N_WHEEL", "Wheel speed", "rpm", 1.0),
            ("T_W", "Tread temperature", "K", 1.0),
            ("SA", "Slip angle", "deg", 1.0),
        ],
        |r| {
            vec![
                r[0] * 1e3,
                r[1] / 1e3,
                r[2] / 10.0,
                r[3] * 3.6,
                r[4] * 30.0 / std::f64::consts::PI,
                r[5] + 273.15,
                0.0,
            ]
        },
    );
    let dir = std::env::temp_dir().join(format!("atiim-import-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (pa, pb) = (dir.join("a.tdx"), dir.join("b.tdx"));
    std::fs::write(&pa, &a).unwrap();
    std::fs::write(&pb, &b).unwrap();
    let ours = ["time", "fx", "fz", "v", "omega", "tire_temp"];
    let qs = [
        Quantity::Time,
        Quantity::Force,
        Quantity::Force,
        Quantity::Speed,
        Quantity::AngularSpeed,
        Quantity::Temperature,
    ];
    let build = |names: [&str; 6]| -> ChannelMap {
        let e: Vec<(&str, &str, Quantity)> = (0..6).map(|k| (names[k], ours[k], qs[k])).collect();
        map(&e)
    };
    let ta = tydex::read(&pa, &build(["TIME", "FX", "FZW", "VX", "OMEGA", "TTREAD"])).unwrap();
    let tb = tydex::read(
        &pb,
        &build(["ZEIT", "FX_W", "FZ_W", "V_X", "N_WHEEL", "T_W"]),
    )
    .unwrap();
    assert!(ta.notes.is_empty(), "{:?}", ta.notes);
    assert!(
        tb.notes.iter().any(|n| n.contains("`SA` (deg) skipped")),
        "{:?}",
        tb.notes
    );
    assert_eq!(ta.record.names(), ours);
    assert_eq!(tb.record.names(), ours);
    assert_eq!(tb.header["SUPPLIER"], "ice rig 2");
    assert_eq!(tb.constant_si("RE", Quantity::Length).unwrap(), 0.3);
    let truth = truth();
    for (k, name) in ours.iter().enumerate() {
        let (ca, cb) = (
            ta.record.channel(name).unwrap(),
            tb.record.channel(name).unwrap(),
        );
        // data from line 16 (six channels) and 17 (seven)
        assert_eq!((ca.line_of_first_row, cb.line_of_first_row), (16, 17));
        for (i, (x, y)) in ca.values.iter().zip(&cb.values).enumerate() {
            // 1e-12 relative: each value was printed in its shortest round-trip
            // form and scaled twice (to the writer's unit and back), a few
            // rounding steps of 1.1e-16; the K → °C offset loses at most
            // ulp(273) ≈ 6e-14 absolute, 1e-14 relative near −5 °C.
            let tol = 1e-12 * x.abs().max(y.abs());
            assert!((x - y).abs() <= tol, "{name}[{i}]: {x} vs {y}");
            assert!(
                (x - truth[i][k]).abs() <= 1e-12 * x.abs().max(1e-300),
                "{name}[{i}]"
            );
        }
    }
    // and the slip of Eq. 30 from ω, V and R_e: a braking run near −10 %
    let r = &tb.record;
    let s = slip_series(
        &r.channel("omega").unwrap().values,
        &r.channel("v").unwrap().values,
        0.3,
    );
    assert!(s.iter().all(|s| (s + 0.1).abs() < 0.0011), "{s:?}");
}

/// A TYDEX file for the malformed cases: TIME, FX, FZW (lines 6–8), data at
/// lines 10–13.
const GOOD_TDX: &str = "\
**HEADER
RELEASE  Release  1.3
**CONSTANTS
RE  Effective rolling radius  m  0.3
**MEASURCHANNELS
TIME   Time                s   1
FX     Longitudinal force  N   1
FZW    Vertical force      N   1
**MEASURDATA
0.00  -1500  4000
0.01  -1510  4010
0.02  -1505  3990
0.03  -1500  4000
**END
";

/// A semicolon time series for the malformed cases: header line 2, units line 3,
/// data at lines 4–23, 1/8 s apart (F_z steps from 4000 to 4400 N at line 16,
/// t = 1.5 s).
fn good_series() -> String {
    let mut s = String::from("# rig 3, run 12\ntime;Fx;Fz;V\ns;N;N;m/s\n");
    for k in 0..20 {
        let fz = if k < 12 { 4000 } else { 4400 };
        let _ = writeln!(s, "{};-1500;{fz};5", k as f64 / 8.0);
    }
    s
}

fn replace_line(text: &str, line: usize, new: &str) -> String {
    let mut l: Vec<&str> = text.lines().collect();
    l[line - 1] = new;
    l.join("\n") + "\n"
}

enum Input {
    Tydex(String),
    Series(String),
    /// a series that reads, whose steady window fails
    Unsteady(String),
}

fn tdx_map() -> ChannelMap {
    map(&[
        ("TIME", "time", Quantity::Time),
        ("FX", "fx", Quantity::Force),
        ("FZW", "fz", Quantity::Force),
    ])
}

fn run(input: &Input) -> Result<Record, atiim::io::IoError> {
    let series_map = map(&[("Fz", "fz", Quantity::Force), ("V", "v", Quantity::Speed)]);
    match input {
        Input::Tydex(text) => {
            tydex::parse(text, Path::new("bad.tdx"), &tdx_map()).map(|t| t.record)
        }
        Input::Series(text) => {
            series::parse(text, Path::new("bad.csv"), &series_map, Units::Row).map(|s| s.record)
        }
        Input::Unsteady(text) => {
            let r = series::parse(text, Path::new("bad.csv"), &series_map, Units::Row)?.record;
            let rule = SteadyRule {
                settling: 0.0,
                fz_rel: 0.02,
                v_rel: 0.02,
                slip_abs: 0.01,
                min_duration: 1.5,
            };
            r.steady_window("fz", "v", &vec![-0.1; r.len()], &rule)?;
            Ok(r)
        }
    }
}

/// Each malformed input: (name, input, file, line the error names, phrase).
fn malformed() -> Vec<(&'static str, Input, &'static str, usize, &'static str)> {
    let t = GOOD_TDX;
    let s = good_series();
    let until = |line: usize| t.lines().take(line - 1).collect::<Vec<_>>().join("\n") + "\n";
    vec![
        (
            "tydex without data",
            Input::Tydex(until(9)),
            "bad.tdx",
            8,
            "no `**MEASURDATA` section",
        ),
        (
            "tydex without channels",
            Input::Tydex(t.replace("**MEASURCHANNELS", "**CHANNELS")),
            "bad.tdx",
            14,
            "no `**MEASURCHANNELS` section",
        ),
        (
            "tydex empty data",
            Input::Tydex(until(10) + "**END\n"),
            "bad.tdx",
            9,
            "has no rows",
        ),
        (
            "unknown unit",
            Input::Tydex(t.replace(
                "FZW    Vertical force      N ",
                "FZW    Vertical force      kp ",
            )),
            "bad.tdx",
            8,
            "channel `FZW` (mapped to `fz`): unknown force unit `kp` (accepted: N, kN, daN, lbf)",
        ),
        (
            "tydex short row",
            Input::Tydex(replace_line(t, 11, "0.01  -1510")),
            "bad.tdx",
            11,
            "row has 2 numbers, expected 3",
        ),
        (
            "tydex long row",
            Input::Tydex(replace_line(t, 11, "0.01  -1510  4010  7")),
            "bad.tdx",
            11,
            "row has 4 numbers, expected 3",
        ),
        (
            "tydex non-number",
            Input::Tydex(replace_line(t, 12, "0.02  -15O5  3990")),
            "bad.tdx",
            12,
            "column 2 (`FX`): `-15O5` is not a number",
        ),
        (
            "tydex time not increasing",
            Input::Tydex(replace_line(t, 12, "0.01  -1505  3990")),
            "bad.tdx",
            12,
            "time 0.01 s is not after the previous sample's 0.01 s (line 11)",
        ),
        (
            "series short row",
            Input::Series(replace_line(&s, 7, "0.3;-1500;4000")),
            "bad.csv",
            7,
            "row has 3 fields, expected 4 (the header's columns; delimiter: semicolon)",
        ),
        (
            "series non-number",
            Input::Series(replace_line(&s, 8, "0.4;-1500;n/a;5")),
            "bad.csv",
            8,
            "column 3 (`Fz`): `n/a` is not a number",
        ),
        (
            "series time not increasing",
            Input::Series(replace_line(&s, 9, "0.5;-1500;4000;5")),
            "bad.csv",
            9,
            "time must increase strictly",
        ),
        (
            "comma decimals with semicolons",
            Input::Series(s.replace(";5\n", ";5,0\n")),
            "bad.csv",
            4,
            "`5,0` has a decimal comma: only a decimal point is read",
        ),
        (
            "no steady window",
            Input::Unsteady(s.clone()),
            "bad.csv",
            16,
            "no steady stretch of 1.5 s after the settling time (0 s)",
        ),
        (
            "no time channel",
            Input::Series(s.replace("time;", "clock;")),
            "bad.csv",
            2,
            "no time channel: map one to `time` (channels in the file: clock, Fx, Fz, V)",
        ),
    ]
}

#[test]
fn every_malformed_input_is_refused_naming_file_and_line() {
    // the unmodified inputs read
    run(&Input::Tydex(GOOD_TDX.to_string())).unwrap();
    run(&Input::Series(good_series())).unwrap();
    for (name, input, file, line, phrase) in malformed() {
        let err = run(&input).expect_err(name);
        let text = err.to_string();
        assert_eq!(err.line(), Some(line), "{name}: {text}");
        assert!(
            text.starts_with(&format!("{file}:{line}: ")),
            "{name}: {text}"
        );
        assert!(text.contains(phrase), "{name}: {text}");
    }
    // the steady-window error says which channel broke steadiness, and when
    let err = run(&Input::Unsteady(good_series()))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("steadiness breaks at t = 1.5 s (sample 12): F_z spans 400"),
        "{err}"
    );
}
