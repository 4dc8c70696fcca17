//! `atiim synth-map`: one synthetic contact patch written as a Tekscan export (the
//! patch model of [`crate::synth::patch`]). The file says it is synthetic.

use super::CliError;
use crate::io::atomic::write_atomic;
use crate::io::tekscan::{pressure_unit, to_export_text};
use crate::synth::patch::{synthetic_map, PatchSpec, TEKSCAN_3150};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct SynthMapArgs {
    /// Normal load F_z (N)
    #[arg(long, allow_hyphen_values = true)]
    pub load_n: f64,
    /// Inflation pressure (kPa)
    #[arg(long, allow_hyphen_values = true)]
    pub inflation_kpa: f64,
    /// Signed slip ratio (sets the leading-edge bias)
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    pub slip: f64,
    /// Relative sensor noise σ
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    pub noise: f64,
    /// Sensor noise threshold (kPa)
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.0)]
    pub threshold_kpa: f64,
    /// Saturation pressure (kPa)
    #[arg(long, allow_hyphen_values = true, default_value_t = 1241.0)]
    pub saturation_kpa: f64,
    /// Random seed of the noise
    #[arg(long, allow_hyphen_values = true, default_value_t = 1)]
    pub seed: u64,
    /// Output file (Tekscan ASCII export, kPa)
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(a: &SynthMapArgs) -> Result<(), CliError> {
    for (name, v, ok) in [
        ("--load-n", a.load_n, a.load_n > 0.0),
        ("--inflation-kpa", a.inflation_kpa, a.inflation_kpa > 0.0),
        ("--slip", a.slip, a.slip > -1.0 && a.slip <= 1.0),
        ("--noise", a.noise, a.noise >= 0.0),
        ("--threshold-kpa", a.threshold_kpa, a.threshold_kpa >= 0.0),
        ("--saturation-kpa", a.saturation_kpa, a.saturation_kpa > 0.0),
    ] {
        if !(v.is_finite() && ok) {
            return Err(CliError::Input(format!("{name} {v}: out of range")));
        }
    }
    let spec = PatchSpec {
        load: a.load_n,
        inflation: crate::units::from_kpa(a.inflation_kpa),
        slip: a.slip,
        grid: TEKSCAN_3150,
        noise_rel: a.noise,
        threshold: crate::units::from_kpa(a.threshold_kpa),
        saturation: crate::units::from_kpa(a.saturation_kpa),
        seed: a.seed,
    };
    let map = synthetic_map(&spec);
    let name = a
        .out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let kpa = pressure_unit("kPa").expect("kPa is a known unit");
    let text = to_export_text(
        &[map],
        kpa,
        &name,
        "3150 (SYNTHETIC: atiim synth-map)",
        a.threshold_kpa,
    );
    write_atomic(&a.out, text.as_bytes())?;
    eprintln!("wrote synthetic map {}", a.out.display());
    Ok(())
}
