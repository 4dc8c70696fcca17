//! An experiment as the fit sees it: the file's common part ([`Setup`]: campaigns,
//! tires, model, free inputs) composed with its `[fit]` table ([`FitSettings`]).
//! Every analysis built on a fit (posterior, plan, compare) starts from this value,
//! and reads its own table from [`Setup::source`].

use super::settings::FitSettings;
use crate::io::experiment::{self, Setup};
use crate::io::IoError;
use crate::parameters::Scope;
use std::path::Path;

/// An experiment file read for a fit: its common part and its `[fit]` settings.
///
/// It dereferences to the [`Setup`], so `exp.campaigns`, `exp.parameters` read as
/// they do in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub setup: Setup,
    pub fit: FitSettings,
}

impl std::ops::Deref for Experiment {
    type Target = Setup;
    fn deref(&self) -> &Setup {
        &self.setup
    }
}

impl std::ops::DerefMut for Experiment {
    fn deref_mut(&mut self) -> &mut Setup {
        &mut self.setup
    }
}

/// Reads an experiment file: its common part, then `[fit]`; with `per_tire = false`
/// every fitted input is shared across the tires.
pub fn read(path: &Path) -> Result<Experiment, IoError> {
    let mut setup = experiment::read(path)?;
    let fit = FitSettings::read(&setup.source)?;
    if !fit.per_tire {
        // One set for all tires: every fitted input shared.
        for p in setup.parameters.iter_mut().filter(|p| p.vary) {
            p.scope = Scope::Shared;
        }
    }
    Ok(Experiment { setup, fit })
}
