//! `atiim synth DESIGN.toml`: writes a synthetic campaign (maps, tests, truth).

use super::CliError;
use crate::synth::campaign::{synthesize, SynthError};
use clap::Args;
use std::io::Write as _;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// The design file (see datasets/designs/)
    pub design: PathBuf,
    /// Write into an `out` that holds files synth did not write: replace only the
    /// files of its earlier run (listed in synth-manifest.txt) and keep the others
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: &SynthArgs) -> Result<(), CliError> {
    let mut last = usize::MAX;
    let mut progress = |k: usize, n: usize| {
        let pct = (100 * k).checked_div(n).unwrap_or(100);
        if pct / 10 != last / 10 || k == n {
            last = pct;
            eprint!("\rsynth: {k}/{n} tests");
            let _ = std::io::stderr().flush();
        }
    };
    let s = synthesize(&a.design, a.force, &mut progress).map_err(|e| match e {
        SynthError::Io(e) => CliError::Io(e),
        SynthError::Model { file, test, source } => CliError::Model {
            context: format!("{file}: test {test}"),
            source,
        },
    })?;
    eprintln!();
    println!(
        "wrote synthetic campaign {} ({} tests, {} with wet contact at the true parameters)",
        s.dir.display(),
        s.n_tests,
        s.wet_tests.len()
    );
    Ok(())
}
