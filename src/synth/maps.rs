//! The contact patch of a test that has not been run (a plan's candidate, a
//! prediction's grid point): the campaign's measured map of the tire nearest in
//! load and slip, among the maps within the campaign's `load_tolerance` of the
//! test's load and inflation; else the synthetic patch model ([`super::patch`]) at
//! the test's load, inflation and slip, made once per distinct triple.
//!
//! `atiim plan` and `atiim predict` both choose maps so; each output row says which
//! map it ran on ([`MapSource`]).

use super::patch::{synthetic_map, PatchSpec};
use crate::io::campaign::{Campaign, TestPoint};
use crate::model::contact::ContactPatch;
use crate::model::ModelError;
use crate::resolve::PreparedTest;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Where a test's contact patch comes from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MapSource {
    /// A measured map of the campaign: its test and the map as tests.csv names it
    Measured { test: String, map: String },
    /// The synthetic patch model at the test's load, inflation and slip
    Synthetic,
}

impl MapSource {
    /// As the `map` column says it.
    pub fn describe(&self) -> String {
        match self {
            MapSource::Measured { test, map } => format!("measured {map} (test {test})"),
            MapSource::Synthetic => "synthetic patch model".into(),
        }
    }
}

/// One measured test of the tire: as the campaign lists it, its prepared test in
/// the fit problem (which holds its patch), its campaign's load tolerance and its
/// campaign.
pub type Measured<'a> = (&'a TestPoint, &'a PreparedTest, f64, &'a Campaign);

/// A tire's measured maps and the synthetic patches made so far.
pub struct TireMaps<'a> {
    /// In the campaigns' order; only tests the fit problem holds
    pub measured: Vec<Measured<'a>>,
    synthetic: BTreeMap<(u64, u64, u64), Arc<ContactPatch>>,
}

/// The conditions a map is chosen for: F_z (N), inflation (Pa), slip, and, to
/// break ties between maps equally near in load and slip, the tire and ice
/// temperatures (°C) when the caller has them.
#[derive(Debug, Clone, Copy)]
pub struct Wanted {
    pub load: f64,
    pub inflation: f64,
    pub slip: f64,
    pub temperatures_c: Option<(f64, f64)>,
}

impl<'a> TireMaps<'a> {
    /// The tire's tests of `camps` that `problem_tests` (the fit problem's) holds.
    pub fn new(camps: &'a [Campaign], problem_tests: &'a [PreparedTest], tire: &str) -> Self {
        let measured = camps
            .iter()
            .flat_map(|c| {
                c.tests
                    .iter()
                    .filter(move |t| t.tire == tire)
                    .map(move |t| (t, c))
            })
            .filter_map(|(t, c)| {
                let pt = problem_tests.iter().find(|p| p.id == t.id)?;
                Some((t, pt, c.meta.load_tolerance, c))
            })
            .collect();
        TireMaps {
            measured,
            synthetic: BTreeMap::new(),
        }
    }

    /// The measured map nearest to `w` (see the module docs), if one is near enough.
    pub fn nearest(&self, w: &Wanted) -> Option<(Arc<ContactPatch>, MapSource)> {
        self.measured
            .iter()
            .filter(|(t, _, tol, _)| {
                (t.load - w.load).abs() <= tol * w.load
                    && (t.inflation - w.inflation).abs() <= tol * w.inflation
            })
            .min_by(|a, b| {
                let d = |t: &TestPoint| {
                    let near = (t.load - w.load).abs() / w.load + (t.slip - w.slip).abs();
                    match w.temperatures_c {
                        Some((tire_c, ice_c)) => {
                            near + 1e-6
                                * ((t.tire_temp_c - tire_c).abs() + (t.ice_temp_c - ice_c).abs())
                        }
                        None => near,
                    }
                };
                d(a.0).total_cmp(&d(b.0))
            })
            .map(|(t, pt, _, cm)| {
                (
                    pt.patch.clone(),
                    MapSource::Measured {
                        test: t.id.clone(),
                        map: crate::io::relative_path(&t.map, &cm.dir)
                            .to_string_lossy()
                            .replace('\\', "/"),
                    },
                )
            })
    }

    /// The nearest measured map, else the synthetic patch at `w`'s load, inflation
    /// and slip (made once per triple).
    pub fn patch(&mut self, w: &Wanted) -> Result<(Arc<ContactPatch>, MapSource), ModelError> {
        if let Some(m) = self.nearest(w) {
            return Ok(m);
        }
        let key = (w.load.to_bits(), w.inflation.to_bits(), w.slip.to_bits());
        if let Some(p) = self.synthetic.get(&key) {
            return Ok((p.clone(), MapSource::Synthetic));
        }
        let map = synthetic_map(&PatchSpec::clean(w.load, w.inflation, w.slip));
        let p = Arc::new(ContactPatch::new(&map, 0.0)?);
        self.synthetic.insert(key, p.clone());
        Ok((p, MapSource::Synthetic))
    }
}
