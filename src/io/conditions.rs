//! Test conditions grouped by set-point: the one place that says which tests of a
//! tire ran at the same condition (docs/formats.md, `tests.csv`, "Condition
//! groups").
//!
//! On a rig a run's mean load and speed are never exactly another run's, so tests
//! are grouped by their *set-point* within tolerances ([`GroupSettings`]: 5 % load,
//! 5 % speed, 5 % inflation, 0.5 K in the tread and ice temperatures by default).
//!
//! - A test's **reference values** are its recorded nominal values (`nominal_load_N`,
//!   `nominal_speed_mps`, `nominal_inflation_kPa`, `nominal_tire_temp_C`,
//!   `nominal_ice_temp_C`) where tests.csv gives them, else its measured values, one
//!   quantity at a time.
//! - **Clustering** (deterministic, in the order the tests come): a test with a
//!   `condition` label joins the group of its tire with that label (tolerances not
//!   consulted), made where the label first appears; a test without one joins the
//!   first unlabelled group of its tire whose reference values — those of the test
//!   that opened the group — it matches within every tolerance, else opens a new
//!   group. Groups are numbered in order of first appearance, per tire.
//! - A group's **nominal value** of each quantity is the mean of its tests' recorded
//!   nominal values where any test records one, else the mean of their measured
//!   values. Titles round it to at most four significant digits: "5.6 kN, 0.06 m/s,
//!   −10 °C ice" (the inflation and the tread temperature are added where the
//!   tire's groups differ in them by more than their tolerance; a label leads:
//!   "C3: 5.6 kN, …").
//!
//! A tolerance is relative for load, speed and inflation (|x − x_ref| ≤ tol·|x_ref|)
//! and absolute (kelvins) for the temperatures.

use super::campaign::{Campaign, Nominal, TestPoint};
use std::collections::HashMap;

/// The tolerances within which two tests are at one set-point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroupSettings {
    /// Relative load tolerance (default 0.05: 5 %)
    pub load_rel: f64,
    /// Relative speed tolerance (default 0.05)
    pub speed_rel: f64,
    /// Relative inflation tolerance (default 0.05)
    pub inflation_rel: f64,
    /// Tread and ice temperature tolerance, K (default 0.5)
    pub temp_k: f64,
}

impl GroupSettings {
    /// The documented defaults: 5 % load, 5 % speed, 5 % inflation, 0.5 K.
    pub const DEFAULT: GroupSettings = GroupSettings {
        load_rel: 0.05,
        speed_rel: 0.05,
        inflation_rel: 0.05,
        temp_k: 0.5,
    };
}

impl Default for GroupSettings {
    fn default() -> Self {
        GroupSettings::DEFAULT
    }
}

/// The conditions of a test or a group, SI (temperatures in °C as in tests.csv).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetPoint {
    /// F_z, N
    pub load: f64,
    /// m/s
    pub speed: f64,
    /// Pa
    pub inflation: f64,
    pub tire_temp_c: f64,
    pub ice_temp_c: f64,
}

impl SetPoint {
    /// A test's measured conditions.
    pub fn measured(t: &TestPoint) -> SetPoint {
        SetPoint {
            load: t.load,
            speed: t.speed,
            inflation: t.inflation,
            tire_temp_c: t.tire_temp_c,
            ice_temp_c: t.ice_temp_c,
        }
    }

    /// These values with each recorded nominal value in place of its measured one.
    pub fn with_nominal(self, n: &Nominal) -> SetPoint {
        SetPoint {
            load: n.load.unwrap_or(self.load),
            speed: n.speed.unwrap_or(self.speed),
            inflation: n.inflation.unwrap_or(self.inflation),
            tire_temp_c: n.tire_temp_c.unwrap_or(self.tire_temp_c),
            ice_temp_c: n.ice_temp_c.unwrap_or(self.ice_temp_c),
        }
    }

    /// Whether these values are within `s` of `reference` in every quantity.
    pub fn matches(&self, reference: &SetPoint, s: &GroupSettings) -> bool {
        let rel = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs();
        rel(self.load, reference.load, s.load_rel)
            && rel(self.speed, reference.speed, s.speed_rel)
            && rel(self.inflation, reference.inflation, s.inflation_rel)
            && (self.tire_temp_c - reference.tire_temp_c).abs() <= s.temp_k
            && (self.ice_temp_c - reference.ice_temp_c).abs() <= s.temp_k
    }
}

/// One test as the grouping takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    pub id: String,
    pub tire: String,
    /// The `condition` label, if any
    pub label: Option<String>,
    pub measured: SetPoint,
    /// The recorded nominal values (none where tests.csv has no such columns)
    pub nominal: Nominal,
}

impl Item {
    pub fn of(t: &TestPoint) -> Item {
        Item {
            id: t.id.clone(),
            tire: t.tire.clone(),
            label: t.condition.clone(),
            measured: SetPoint::measured(t),
            nominal: t.nominal,
        }
    }

    /// The values it is grouped by: nominal where recorded, else measured.
    pub fn reference(&self) -> SetPoint {
        self.measured.with_nominal(&self.nominal)
    }
}

/// One condition group: tests of one tire at one set-point.
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionGroup {
    pub tire: String,
    /// Its number among the tire's groups (order of first appearance)
    pub index: usize,
    /// The `condition` label its tests share, if any
    pub label: Option<String>,
    /// The nominal values (module docs), unrounded
    pub nominal: SetPoint,
    /// Its tests' ids, in the order they came
    pub tests: Vec<String>,
    /// As a panel is titled (module docs)
    pub title: String,
}

/// The condition groups of a set of tests.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConditionGroups {
    /// Every group, tire by tire in order of the tires' first test
    pub groups: Vec<ConditionGroup>,
    /// Test id → position in `groups`
    of_test: HashMap<String, usize>,
}

impl ConditionGroups {
    /// Groups `items` (module docs).
    pub fn new(items: &[Item], s: &GroupSettings) -> ConditionGroups {
        // (tire, label, reference values of the opening test, members)
        struct Open<'a> {
            tire: &'a str,
            label: Option<&'a str>,
            reference: SetPoint,
            members: Vec<&'a Item>,
        }
        let mut open: Vec<Open> = Vec::new();
        for it in items {
            let r = it.reference();
            let found = open.iter_mut().find(|g| {
                g.tire == it.tire
                    && match (&it.label, g.label) {
                        (Some(a), Some(b)) => a == b,
                        (None, None) => r.matches(&g.reference, s),
                        _ => false,
                    }
            });
            match found {
                Some(g) => g.members.push(it),
                None => open.push(Open {
                    tire: &it.tire,
                    label: it.label.as_deref(),
                    reference: r,
                    members: vec![it],
                }),
            }
        }
        // Tire by tire (in order of first appearance), groups in order within each.
        let mut tires: Vec<&str> = Vec::new();
        for g in &open {
            if !tires.contains(&g.tire) {
                tires.push(g.tire);
            }
        }
        let mut groups = Vec::new();
        for tire in tires {
            let of_tire: Vec<&Open> = open.iter().filter(|g| g.tire == tire).collect();
            let nominals: Vec<SetPoint> = of_tire.iter().map(|g| nominal_of(&g.members)).collect();
            // (beyond the grouping tolerance from the first group's: a run's jitter
            // in a quantity the design holds is not worth a title's words)
            let first = nominals[0];
            let show = (
                nominals.iter().any(|n| {
                    (n.inflation - first.inflation).abs() > s.inflation_rel * first.inflation.abs()
                }),
                nominals
                    .iter()
                    .any(|n| (n.tire_temp_c - first.tire_temp_c).abs() > s.temp_k),
            );
            for (k, (g, nominal)) in of_tire.iter().zip(nominals).enumerate() {
                groups.push(ConditionGroup {
                    tire: tire.to_string(),
                    index: k,
                    label: g.label.map(str::to_string),
                    title: title(g.label, &nominal, show),
                    nominal,
                    tests: g.members.iter().map(|m| m.id.clone()).collect(),
                });
            }
        }
        let mut of_test = HashMap::new();
        for (k, g) in groups.iter().enumerate() {
            for id in &g.tests {
                of_test.insert(id.clone(), k);
            }
        }
        ConditionGroups { groups, of_test }
    }

    /// The groups of these tests.
    pub fn of_tests<'a>(
        tests: impl IntoIterator<Item = &'a TestPoint>,
        s: &GroupSettings,
    ) -> ConditionGroups {
        let items: Vec<Item> = tests.into_iter().map(Item::of).collect();
        ConditionGroups::new(&items, s)
    }

    /// The groups of every test of these campaigns (in their order).
    pub fn of_campaigns(camps: &[Campaign], s: &GroupSettings) -> ConditionGroups {
        ConditionGroups::of_tests(camps.iter().flat_map(|c| c.tests.iter()), s)
    }

    /// The group of a test (by id).
    pub fn group_of(&self, test_id: &str) -> Option<&ConditionGroup> {
        self.index_of(test_id).map(|k| &self.groups[k])
    }

    /// The position in `groups` of a test's group (by id).
    pub fn index_of(&self, test_id: &str) -> Option<usize> {
        self.of_test.get(test_id).copied()
    }

    /// The groups of one tire, in order.
    pub fn of_tire<'a>(&'a self, tire: &'a str) -> impl Iterator<Item = &'a ConditionGroup> {
        self.groups.iter().filter(move |g| g.tire == tire)
    }
}

/// For one tire's tests (in their order), the group of each: 0, 1, … in order of
/// first appearance (module docs; tests of several tires are grouped per tire and
/// numbered across them). For estimating between-run scatter from replicates.
pub fn group_indices(tests: &[&TestPoint], s: &GroupSettings) -> Vec<usize> {
    let g = ConditionGroups::of_tests(tests.iter().copied(), s);
    tests
        .iter()
        .map(|t| g.index_of(&t.id).expect("every test is in a group"))
        .collect()
}

/// The nominal values of a group's members (module docs).
fn nominal_of(members: &[&Item]) -> SetPoint {
    let value = |rec: fn(&Nominal) -> Option<f64>, meas: fn(&SetPoint) -> f64| {
        let recorded: Vec<f64> = members.iter().filter_map(|m| rec(&m.nominal)).collect();
        if recorded.is_empty() {
            members.iter().map(|m| meas(&m.measured)).sum::<f64>() / members.len() as f64
        } else {
            recorded.iter().sum::<f64>() / recorded.len() as f64
        }
    };
    SetPoint {
        load: value(|n| n.load, |m| m.load),
        speed: value(|n| n.speed, |m| m.speed),
        inflation: value(|n| n.inflation, |m| m.inflation),
        tire_temp_c: value(|n| n.tire_temp_c, |m| m.tire_temp_c),
        ice_temp_c: value(|n| n.ice_temp_c, |m| m.ice_temp_c),
    }
}

/// `v` rounded to four significant digits.
pub fn rounded(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let e = v.abs().log10().floor() as i32;
    // Multiplying or dividing an integer by an exact power of ten keeps the
    // shortest decimal form (5.6, not 5.6000000000000005).
    if e >= 3 {
        let p = 10f64.powi(e - 3);
        (v / p).round() * p
    } else {
        let p = 10f64.powi(3 - e);
        (v * p).round() / p
    }
}

/// `v` at four significant digits, as written by hand: "5.6", "0.06", "−10" (a
/// typographic minus), never "-0".
pub fn short4(v: f64) -> String {
    let r = rounded(v);
    let r = if r == 0.0 { 0.0 } else { r };
    let s = format!("{}", r.abs());
    if r < 0.0 {
        format!("−{s}")
    } else {
        s
    }
}

/// A group's title: "5.6 kN, 0.06 m/s, −10 °C ice", with the inflation and the
/// tread temperature where `show` says so, and the label first.
fn title(label: Option<&str>, n: &SetPoint, show: (bool, bool)) -> String {
    let mut parts = vec![
        format!("{} kN", short4(crate::units::to_kn(n.load))),
        format!("{} m/s", short4(n.speed)),
        format!("{} °C ice", short4(n.ice_temp_c)),
    ];
    if show.0 {
        parts.push(format!("{} kPa", short4(crate::units::to_kpa(n.inflation))));
    }
    if show.1 {
        parts.push(format!("tire {} °C", short4(n.tire_temp_c)));
    }
    let values = parts.join(", ");
    match label {
        Some(l) => format!("{l}: {values}"),
        None => values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(id: &str, load: f64, speed: f64, ice: f64, label: Option<&str>) -> Item {
        Item {
            id: id.into(),
            tire: "A".into(),
            label: label.map(str::to_string),
            measured: SetPoint {
                load,
                speed,
                inflation: 193e3,
                tire_temp_c: -1.0,
                ice_temp_c: ice,
            },
            nominal: Nominal::default(),
        }
    }

    #[test]
    fn four_significant_digits_without_float_noise() {
        // the titles: 5.5999753684210365 kN and 0.059998657894737045 m/s
        assert_eq!(short4(5.5999753684210365), "5.6");
        assert_eq!(short4(0.059998657894737045), "0.06");
        assert_eq!(short4(-10.0), "−10");
        assert_eq!(short4(12345.0), "12350");
        assert_eq!(short4(-0.00001), "−0.00001");
        assert_eq!(short4(-0.0), "0");
        assert_eq!(short4(193.04999), "193");
    }

    #[test]
    fn the_first_matching_group_in_order_of_appearance() {
        // 4 kN and 4.1 kN (2.5 % apart) share a group; 4.3 kN is 7.5 % from the
        // group's opening test, so opens its own although it is within 5 % of 4.1.
        let items = [
            item("a", 4000.0, 0.06, -10.0, None),
            item("b", 4100.0, 0.0603, -10.2, None),
            item("c", 4300.0, 0.06, -10.0, None),
            item("d", 4000.0, 0.06, -3.0, None),
        ];
        let g = ConditionGroups::new(&items, &GroupSettings::DEFAULT);
        let idx: Vec<usize> = ["a", "b", "c", "d"]
            .iter()
            .map(|i| g.index_of(i).unwrap())
            .collect();
        assert_eq!(idx, [0, 0, 1, 2]);
        // nominal = the members' mean: (4000 + 4100)/2 = 4050 N → "4.05 kN",
        // (0.06 + 0.0603)/2 = 0.06015 m/s (four digits), (−10 − 10.2)/2 = −10.1 °C
        assert_eq!(g.groups[0].nominal.load, 4050.0);
        assert_eq!(g.groups[0].title, "4.05 kN, 0.06015 m/s, −10.1 °C ice");
    }

    #[test]
    fn labels_and_recorded_nominals_decide() {
        let mut items = vec![
            item("a", 4000.0, 0.06, -10.0, Some("C1")),
            item("b", 6000.0, 0.06, -10.0, Some("C1")),
            item("c", 4000.0, 0.06, -10.0, Some("C2")),
            item("d", 3990.0, 0.061, -10.1, None),
        ];
        items[3].nominal = Nominal {
            load: Some(4000.0),
            speed: Some(0.06),
            ice_temp_c: Some(-10.0),
            ..Nominal::default()
        };
        let g = ConditionGroups::new(&items, &GroupSettings::DEFAULT);
        assert_eq!(g.index_of("a"), g.index_of("b"));
        assert_ne!(g.index_of("a"), g.index_of("c"));
        assert_eq!(g.groups.len(), 3);
        assert_eq!(g.group_of("d").unwrap().title, "4 kN, 0.06 m/s, −10 °C ice");
        assert_eq!(
            g.group_of("c").unwrap().title,
            "C2: 4 kN, 0.06 m/s, −10 °C ice"
        );
    }
}
