//! The candidates file of `atiim plan`: `[[conditions]]` blocks exactly as in a
//! synth design (each block a grid: tires × speeds × modes × slips), an optional
//! `[limits]` table of the ranges the rig can reach, and an optional
//! `free_rolling_slip` (default −0.005, as `synth`'s). docs/formats.md "Candidates".

use super::PlanError;
use crate::io::campaign::Mode;
use crate::io::checks::plausibility::{ICE_TEMP_DOMAIN_C, MAX_SPEED_MPS, TIRE_TEMP_LIMITS_C};
use crate::io::{line_of, parse_toml, read_text, IoError};
use crate::synth::campaign::{test_id, ConditionToml};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct CandidatesToml {
    free_rolling_slip: Option<f64>,
    limits: Option<Spanned<LimitsToml>>,
    conditions: Vec<Spanned<ConditionToml>>,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct LimitsToml {
    load_N: Option<[f64; 2]>,
    inflation_kPa: Option<[f64; 2]>,
    tire_temp_C: Option<[f64; 2]>,
    ice_temp_C: Option<[f64; 2]>,
    speed_mps: Option<[f64; 2]>,
    slip: Option<[f64; 2]>,
}

/// The ranges the rig can reach, each `[lo, hi]` inclusive (None: no limit).
/// `slip` bounds the slips as a block writes them (≥ 0; 0 is free rolling).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    pub load_n: Option<(f64, f64)>,
    pub inflation_kpa: Option<(f64, f64)>,
    pub tire_temp_c: Option<(f64, f64)>,
    pub ice_temp_c: Option<(f64, f64)>,
    pub speed_mps: Option<(f64, f64)>,
    pub slip: Option<(f64, f64)>,
}

/// One candidate test.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The id `synth` would give it
    pub id: String,
    /// Its block's label and line in the candidates file
    pub label: String,
    pub line: usize,
    pub tire: String,
    pub mode: Mode,
    /// F_z, N
    pub load_n: f64,
    pub inflation_kpa: f64,
    pub tire_temp_c: f64,
    pub ice_temp_c: f64,
    pub speed_mps: f64,
    /// Signed (Eq. 30): braking < 0 < traction; free rolling at `free_rolling_slip`
    pub slip: f64,
    /// The slip as the block writes it (0 for free rolling)
    pub slip_written: f64,
    pub thermocouple: bool,
}

/// A loaded candidates file.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidates {
    pub file: PathBuf,
    pub free_rolling_slip: f64,
    pub limits: Limits,
    /// The candidates within the limits, in the file's order
    pub tests: Vec<Candidate>,
    /// The ones outside, each with the limit it breaks
    pub excluded: Vec<(Candidate, String)>,
}

impl Limits {
    /// The first limit `c` breaks, in words.
    pub fn broken_by(&self, c: &Candidate) -> Option<String> {
        let checks = [
            ("load_N", self.load_n, c.load_n),
            ("inflation_kPa", self.inflation_kpa, c.inflation_kpa),
            ("tire_temp_C", self.tire_temp_c, c.tire_temp_c),
            ("ice_temp_C", self.ice_temp_c, c.ice_temp_c),
            ("speed_mps", self.speed_mps, c.speed_mps),
            ("slip", self.slip, c.slip_written),
        ];
        checks.into_iter().find_map(|(k, lim, v)| {
            let (lo, hi) = lim?;
            (v < lo || v > hi).then(|| format!("{k} = {v} outside limits.{k} = [{lo}, {hi}]"))
        })
    }
}

/// Reads a candidates file: every block's values checked (errors name the line),
/// tests outside `[limits]` set aside.
pub fn read(path: &Path) -> Result<Candidates, PlanError> {
    let text = read_text(path)?;
    let file: CandidatesToml = parse_toml(path, &text)?;
    let at = |offset: usize, msg: String| IoError::at_line(path, line_of(&text, offset), msg);
    let free_rolling_slip = file.free_rolling_slip.unwrap_or(-0.005);
    if !(free_rolling_slip.is_finite() && free_rolling_slip.abs() <= 0.05) {
        return Err(IoError::in_file(
            path,
            format!("free_rolling_slip = {free_rolling_slip}: a free-rolling slip is within ±0.05"),
        )
        .into());
    }
    let limits = match &file.limits {
        None => Limits::default(),
        Some(l) => {
            let off = l.span().start;
            let l = l.get_ref();
            let check = |k: &str, v: Option<[f64; 2]>| -> Result<Option<(f64, f64)>, IoError> {
                match v {
                    None => Ok(None),
                    Some([a, b]) if a.is_finite() && b.is_finite() && a <= b => Ok(Some((a, b))),
                    Some([a, b]) => Err(at(
                        off,
                        format!("limits.{k} = [{a}, {b}]: give [lo, hi], finite, lo ≤ hi"),
                    )),
                }
            };
            Limits {
                load_n: check("load_N", l.load_N)?,
                inflation_kpa: check("inflation_kPa", l.inflation_kPa)?,
                tire_temp_c: check("tire_temp_C", l.tire_temp_C)?,
                ice_temp_c: check("ice_temp_C", l.ice_temp_C)?,
                speed_mps: check("speed_mps", l.speed_mps)?,
                slip: check("slip", l.slip)?,
            }
        }
    };
    if file.conditions.is_empty() {
        return Err(IoError::in_file(path, "no [[conditions]] block: nothing to plan").into());
    }
    let mut all = Vec::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    for (k, block) in file.conditions.iter().enumerate() {
        let off = block.span().start;
        let line = line_of(&text, off);
        let c = block.get_ref();
        let bad = |m: String| at(off, format!("conditions[{k}] (label {:?}): {m}", c.label));
        check_block(c).map_err(bad)?;
        for (tire, speed, mode, slip) in c.tests(free_rolling_slip).map_err(bad)? {
            let id = test_id(&tire, &c.label, speed, mode, slip);
            if let Some(first) = seen.insert(id.clone(), line) {
                return Err(bad(format!(
                    "test {id} is also made by the block at line {first}: each candidate once"
                ))
                .into());
            }
            all.push(Candidate {
                id,
                label: c.label.clone(),
                line,
                tire,
                mode,
                load_n: c.load_N,
                inflation_kpa: c.inflation_kPa,
                tire_temp_c: c.tire_temp_C,
                ice_temp_c: c.ice_temp_C,
                speed_mps: speed,
                slip,
                slip_written: if mode == Mode::FreeRolling {
                    0.0
                } else {
                    slip.abs()
                },
                thermocouple: c.thermocouple,
            });
        }
    }
    let (mut tests, mut excluded) = (Vec::new(), Vec::new());
    for c in all {
        match limits.broken_by(&c) {
            Some(why) => excluded.push((c, why)),
            None => tests.push(c),
        }
    }
    Ok(Candidates {
        file: path.to_path_buf(),
        free_rolling_slip,
        limits,
        tests,
        excluded,
    })
}

/// The values of one block, as a campaign would accept them.
fn check_block(c: &ConditionToml) -> Result<(), String> {
    crate::io::checks::name(&c.label).map_err(|why| format!("label: {why}"))?;
    for (k, empty) in [
        ("tires", c.tires.is_empty()),
        ("speeds_mps", c.speeds_mps.is_empty()),
        ("slips", c.slips.is_empty()),
        ("modes", c.modes.is_empty()),
    ] {
        if empty {
            return Err(format!("{k} = []: give at least one"));
        }
    }
    for t in &c.tires {
        crate::io::checks::name(t).map_err(|why| format!("tires: {why}"))?;
    }
    if !crate::io::checks::plausibility::load_in_domain(c.load_N) {
        return Err(format!(
            "load_N = {}: {}",
            c.load_N,
            crate::io::checks::plausibility::LOAD_DOMAIN
        ));
    }
    if !(c.inflation_kPa.is_finite() && c.inflation_kPa > 0.0) {
        return Err(format!("inflation_kPa = {}: must be > 0", c.inflation_kPa));
    }
    let (lo, hi) = TIRE_TEMP_LIMITS_C;
    if !(c.tire_temp_C >= lo && c.tire_temp_C <= hi) {
        return Err(format!(
            "tire_temp_C = {}: outside [{lo}, {hi}] °C",
            c.tire_temp_C
        ));
    }
    // The model's ice (ICE_TEMP_DOMAIN_C): at 0 °C every contact cell is wet from the
    // start, at −41 °C Eq. 18 gives no quasi-liquid layer (the model refuses both,
    // later and naming the experiment, not this line).
    let (lo, hi) = ICE_TEMP_DOMAIN_C;
    if !(c.ice_temp_C > lo && c.ice_temp_C < hi) {
        return Err(format!(
            "ice_temp_C = {}: the model needs ice below 0 °C and above −41 °C (Eq. 18)",
            crate::format::written(c.ice_temp_C)
        ));
    }
    if let Some(v) = c
        .speeds_mps
        .iter()
        .find(|v| !(**v > 0.0 && **v <= MAX_SPEED_MPS))
    {
        return Err(format!(
            "speeds_mps: {v} is not in (0, {MAX_SPEED_MPS}] m/s"
        ));
    }
    if let Some(s) = c.slips.iter().find(|s| !(**s >= 0.0 && **s < 1.0)) {
        return Err(format!(
            "slips: {s} is not in [0, 1) (written positive; braking is negative by its mode)"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A candidates file with `text` in a folder of its own (removed on drop).
    struct Temp(PathBuf);
    impl Drop for Temp {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
    fn file(text: &str) -> (Temp, PathBuf) {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "atiim-candidates-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::SeqCst)
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("candidates.toml");
        std::fs::write(&p, text).unwrap();
        (Temp(dir), p)
    }

    const BLOCK: &str = "[[conditions]]\nlabel = \"w\"\ntires = [\"B\"]\nload_N = 4000.0\ninflation_kPa = 144.8\ntire_temp_C = -1.0\nice_temp_C = -1.0\nspeeds_mps = [0.06, 2.0]\nslips = [0.0, 0.1]\nmodes = [\"free_rolling\", \"braking\"]\nthermocouple = true\n";

    #[test]
    fn a_block_is_a_grid_and_limits_set_tests_aside() {
        // 2 speeds × (free rolling at 0, braking at 0.1) = 4 tests; the limit on speed
        // leaves the two at 0.06 m/s.
        let (_d, p) = file(&format!("[limits]\nspeed_mps = [0.01, 1.0]\n{BLOCK}"));
        let c = read(&p).unwrap();
        assert_eq!(c.tests.len(), 2);
        assert_eq!(c.excluded.len(), 2);
        assert!(c.tests.iter().all(|t| t.speed_mps == 0.06));
        assert!(c.excluded[0]
            .1
            .contains("speed_mps = 2 outside limits.speed_mps = [0.01, 1]"));
        let br = c.tests.iter().find(|t| t.mode == Mode::Braking).unwrap();
        assert_eq!((br.slip, br.id.as_str()), (-0.1, "B-w-v0.06-br100"));
        let fr = c
            .tests
            .iter()
            .find(|t| t.mode == Mode::FreeRolling)
            .unwrap();
        assert_eq!(fr.slip, -0.005);
        assert_eq!(br.line, 3);
    }

    #[test]
    fn bad_keys_and_values_are_named_with_their_line() {
        let (_d, p) = file(&format!("{BLOCK}speed = 3.0\n"));
        let e = read(&p).unwrap_err().to_string();
        assert!(
            e.contains("candidates.toml:12") && e.contains("unknown field `speed`"),
            "{e}"
        );
        let (_d, p) = file(&BLOCK.replace("load_N = 4000.0", "load_N = -4000.0"));
        let e = read(&p).unwrap_err().to_string();
        assert!(
            e.contains("candidates.toml:1") && e.contains("load_N = -4000: must be > 0"),
            "{e}"
        );
        let (_d, p) = file(&format!("[limits]\nslips = [0.0, 0.2]\n{BLOCK}"));
        let e = read(&p).unwrap_err().to_string();
        assert!(
            e.contains("candidates.toml:2") && e.contains("unknown field `slips`"),
            "{e}"
        );
        let (_d, p) = file(&BLOCK.replace("\"braking\"", "\"drifting\""));
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("unknown mode `drifting`"), "{e}");
        let (_d, p) = file(&format!("{BLOCK}{BLOCK}"));
        let e = read(&p).unwrap_err().to_string();
        assert!(
            e.contains("candidates.toml:12") && e.contains("also made by the block at line 1"),
            "{e}"
        );
    }
}
