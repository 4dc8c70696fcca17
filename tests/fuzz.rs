//! A mutation fuzzer for every loader users feed files to: the Tekscan reader, the
//! tests.csv loader, and the TOML loaders (compounds, params, experiment, campaign).
//!
//! It starts from real files (the corpus in `tests/fuzz-corpus/`: the spec's sample
//! export, a shipped map, a shipped campaign's files, the compounds and an
//! experiment) and mutates them a few edits at a time — bytes dropped, lines
//! duplicated or swapped, digits and separators changed, non-finite and huge
//! numbers spliced in, files truncated — so most inputs get past the first header
//! line. Every input must give Ok or an error that names the file; none may panic.
//! A hang or an unbounded allocation would fail the run by its time and memory.
//! Seeded: the same inputs every run.

use atiim::calibrate::experiment;
use atiim::io::{campaign, compounds, params, tekscan};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

fn corpus(name: &str) -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fuzz-corpus")
            .join(name),
    )
    .unwrap()
}

const SPLICE: [&str; 14] = [
    "NaN",
    "inf",
    "-inf",
    "-1",
    "1e308",
    "1e999",
    "0",
    "B",
    ",",
    "\n",
    "\"",
    "=",
    "]",
    "99999999999999999999",
];

/// Applies 1–4 random edits to `text`.
fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..rng.random_range(1..=4) {
        if s.is_empty() {
            break;
        }
        let n = s.len();
        match rng.random_range(0..7) {
            0 => {
                let a = rng.random_range(0..n);
                let b = (a + rng.random_range(1..40)).min(n);
                s.drain(a..b);
            }
            1 => {
                let a = rng.random_range(0..n);
                let c = b"0123456789.,-eEB \nx"[rng.random_range(0..19)] as char;
                s[a] = c;
            }
            2 => {
                let a = rng.random_range(0..=n);
                let w = SPLICE[rng.random_range(0..SPLICE.len())];
                s.splice(a..a, w.chars());
            }
            3 => s.truncate(rng.random_range(0..n)),
            _ => {
                // Line-level: duplicate, drop or swap lines.
                let text: String = s.iter().collect();
                let mut lines: Vec<&str> = text.lines().collect();
                if lines.len() < 2 {
                    continue;
                }
                let i = rng.random_range(0..lines.len());
                let j = rng.random_range(0..lines.len());
                match rng.random_range(0..3) {
                    0 => lines.insert(i, lines[j]),
                    1 => {
                        lines.remove(i);
                    }
                    _ => lines.swap(i, j),
                }
                s = (lines.join("\n") + "\n").chars().collect();
            }
        }
    }
    s.into_iter().collect()
}

/// Runs `check` on `n` mutants of `seed`; returns (inputs, how many `reached` says
/// got past the header).
fn fuzz(
    seed: &str,
    n: usize,
    rng_seed: u64,
    mut check: impl FnMut(&str) -> bool,
) -> (usize, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(rng_seed);
    let mut reached = 0;
    for k in 0..n {
        let input = mutate(seed, &mut rng);
        let r = catch_unwind(AssertUnwindSafe(|| check(&input)));
        match r {
            Ok(deep) => reached += usize::from(deep),
            Err(_) => panic!("input {k} panicked:\n{input}"),
        }
    }
    (n, reached)
}

#[test]
fn tekscan_reader_never_panics() {
    let file = Path::new("fuzzed.csv");
    let mut total = (0, 0);
    for (i, seed) in ["tekscan-export-sample.csv", "map-B-road-v5-br100.csv"]
        .iter()
        .enumerate()
    {
        let text = corpus(seed);
        let (n, deep) = fuzz(&text, 1500, 11 + i as u64, |input| {
            match tekscan::parse(input, file) {
                Ok(e) => {
                    // A parsed export must convert to a finite map.
                    let m = e.pressure_map(tekscan::FrameChoice::Mean, file).unwrap();
                    assert!(m.pressure.iter().all(|p| p.is_finite() && *p >= 0.0));
                    true
                }
                Err(err) => {
                    assert!(err.to_string().starts_with("fuzzed.csv:"), "{err}");
                    // Reached the frame data when the error is past the header.
                    err.line().is_some_and(|l| l > 25)
                }
            }
        });
        total = (total.0 + n, total.1 + deep);
    }
    eprintln!(
        "tekscan: {} inputs, {} reached the frame data",
        total.0, total.1
    );
    assert!(
        total.1 * 2 > total.0,
        "most mutants must get past the header: {total:?}"
    );
}

#[test]
fn toml_loaders_never_panic() {
    let dir = std::env::temp_dir().join(format!("atiim-fuzz-toml-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut total = 0;
    let text = corpus("compounds.toml");
    total += fuzz(&text, 800, 21, |input| {
        compounds::parse(input, Path::new("c.toml")).is_ok()
    })
    .0;
    let p = dir.join("params.toml");
    let text = corpus("params.toml");
    total += fuzz(&text, 500, 22, |input| {
        std::fs::write(&p, input).unwrap();
        params::read(&p).is_ok()
    })
    .0;
    let e = dir.join("exp.toml");
    let text = corpus("experiment.toml");
    total += fuzz(&text, 500, 23, |input| {
        std::fs::write(&e, input).unwrap();
        match experiment::read(&e) {
            Ok(x) => x.parameters.iter().all(|s| s.min < s.max),
            Err(err) => {
                assert!(err.to_string().contains("exp.toml"), "{err}");
                false
            }
        }
    })
    .0;
    eprintln!("TOML loaders: {total} inputs");
}

fn campaign_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("atiim-fuzz-campaign-{}", std::process::id()));
    std::fs::create_dir_all(d.join("maps")).unwrap();
    let compounds = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus/compounds.toml");
    let meta = corpus("campaign.toml").replace(
        "compounds = \"../../materials/compounds.toml\"",
        &format!("compounds = \"{}\"", compounds.display()),
    );
    std::fs::write(d.join("campaign.toml"), meta).unwrap();
    std::fs::write(
        d.join("maps/B-road-v5-br100.csv"),
        corpus("map-B-road-v5-br100.csv"),
    )
    .unwrap();
    d
}

#[test]
fn tests_csv_and_campaign_loader_never_panic() {
    let d = campaign_dir();
    let text = corpus("tests.csv");
    let (n, clean) = fuzz(&text, 1500, 31, |input| {
        std::fs::write(d.join("tests.csv"), input).unwrap();
        let (c, problems) = campaign::load(&d, true);
        for p in &problems.0 {
            assert!(p.file.starts_with(&d), "{p}");
        }
        // A campaign that loads has only finite, in-range tests.
        if let Some(c) = &c {
            assert!(c
                .tests
                .iter()
                .all(|t| t.load > 0.0 && t.slip > -1.0 && t.ice_temp_c < 0.0 && t.fx.is_finite()));
        }
        c.is_some()
    });
    let meta = corpus("campaign.toml");
    std::fs::write(d.join("tests.csv"), &text).unwrap();
    let compounds = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus/compounds.toml");
    let (m, _) = fuzz(&meta, 500, 32, |input| {
        let input = input.replace(
            "compounds = \"../../materials/compounds.toml\"",
            &format!("compounds = \"{}\"", compounds.display()),
        );
        std::fs::write(d.join("campaign.toml"), input).unwrap();
        campaign::load(&d, false).0.is_some()
    });
    eprintln!("tests.csv: {n} inputs ({clean} still loaded clean); campaign.toml: {m} inputs");
}
