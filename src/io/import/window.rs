//! The steady window of a rig run: the stretch of samples whose means become one
//! test point (docs/formats.md "Raw rig records", "The steady window").
//!
//! The rule, exactly. Samples are indexed 0…n−1 with strictly increasing times t.
//! A stretch i…j (both included) is *steady* when, for each of F_z, V and slip,
//! every sample of the stretch lies within the channel's tolerance of the
//! stretch's **midrange** m = (max + min)/2, i.e. max − min ≤ 2·tol, where
//!
//! - F_z: tol = `fz_rel`·|m| (relative),
//! - V: tol = `v_rel`·|m| (relative),
//! - slip: tol = `slip_abs` (absolute),
//!
//! and every value is finite. The window is the steady stretch with the largest
//! duration t_j − t_i among those starting at or after t_0 + `settling` (the first
//! such stretch if several tie); it is accepted when that duration is at least
//! `min_duration`.
//!
//! Why the midrange and not the mean or the median: with it a part of a steady
//! stretch is steady too (for relative tolerances below 1, shown in the unit
//! tests' comment), so the longest stretch is found exactly in one pass of two
//! pointers with monotone deques of the running maximum and minimum, O(n). With
//! the mean the condition is not inherited by parts and the longest stretch would
//! need a search. Every sample of the window lies within 2·tol of the window's mean
//! as well (the mean lies between min and max).

use std::collections::VecDeque;
use std::fmt;

/// How steady a run must be, and for how long (SI: s, relative and absolute
/// fractions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyRule {
    /// time after the record's first sample before a window may start, s
    pub settling: f64,
    /// F_z tolerance, relative to the stretch's midrange (0 ≤ · < 1)
    pub fz_rel: f64,
    /// V tolerance, relative to the stretch's midrange (0 ≤ · < 1)
    pub v_rel: f64,
    /// slip tolerance, absolute (≥ 0)
    pub slip_abs: f64,
    /// shortest accepted window, s
    pub min_duration: f64,
}

/// A window of samples: indices `start_index..=end_index` (both included), and the
/// times of its first and last sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    pub start_index: usize,
    pub end_index: usize,
    pub t_start: f64,
    pub t_end: f64,
}

impl Window {
    /// The number of samples in it.
    pub fn len(&self) -> usize {
        self.end_index + 1 - self.start_index
    }

    /// Always false: a window holds at least one sample.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// t_end − t_start, s
    pub fn duration(&self) -> f64 {
        self.t_end - self.t_start
    }
}

/// Why no window: the message, and the sample at fault when there is one (the
/// record turns it into a file line).
#[derive(Debug, Clone, PartialEq)]
pub struct WindowError {
    pub message: String,
    pub sample: Option<usize>,
}

impl fmt::Display for WindowError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl WindowError {
    fn new(message: impl Into<String>, sample: Option<usize>) -> Self {
        WindowError {
            message: message.into(),
            sample,
        }
    }
}

/// One channel of the rule: its values, name, unit and tolerance.
struct Band<'a> {
    name: &'a str,
    unit: &'static str,
    x: &'a [f64],
    /// Some(r): relative r; None: absolute `abs`
    rel: Option<f64>,
    abs: f64,
    max: VecDeque<usize>,
    min: VecDeque<usize>,
}

impl<'a> Band<'a> {
    fn new(name: &'a str, unit: &'static str, x: &'a [f64], rel: Option<f64>, abs: f64) -> Self {
        Band {
            name,
            unit,
            x,
            rel,
            abs,
            max: VecDeque::new(),
            min: VecDeque::new(),
        }
    }

    fn tolerance(&self, hi: f64, lo: f64) -> f64 {
        match self.rel {
            Some(r) => r * (0.5 * (hi + lo)).abs(),
            None => self.abs,
        }
    }

    fn ok(hi: f64, lo: f64, tol: f64) -> bool {
        hi - lo <= 2.0 * tol
    }

    fn push(&mut self, j: usize) {
        let x = self.x;
        while self.max.back().is_some_and(|&k| x[k] <= x[j]) {
            self.max.pop_back();
        }
        self.max.push_back(j);
        while self.min.back().is_some_and(|&k| x[k] >= x[j]) {
            self.min.pop_back();
        }
        self.min.push_back(j);
    }

    /// Drops samples before `i`.
    fn start_at(&mut self, i: usize) {
        while self.max.front().is_some_and(|&k| k < i) {
            self.max.pop_front();
        }
        while self.min.front().is_some_and(|&k| k < i) {
            self.min.pop_front();
        }
    }

    fn clear(&mut self) {
        self.max.clear();
        self.min.clear();
    }

    /// Whether the stretch in the deques is steady for this channel.
    fn steady(&self) -> bool {
        match (self.max.front(), self.min.front()) {
            (Some(&a), Some(&b)) => {
                let (hi, lo) = (self.x[a], self.x[b]);
                Band::ok(hi, lo, self.tolerance(hi, lo))
            }
            _ => true,
        }
    }

    /// Why `i..=j` is not steady for this channel, if it is not (by a scan).
    fn breach(&self, i: usize, j: usize) -> Option<String> {
        let s = &self.x[i..=j];
        if let Some(k) = s.iter().position(|v| !v.is_finite()) {
            return Some(format!(
                "{} is not a finite number at sample {}",
                self.name,
                i + k
            ));
        }
        let hi = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
        let tol = self.tolerance(hi, lo);
        if Band::ok(hi, lo, tol) {
            return None;
        }
        let u = self.unit;
        let band = match self.rel {
            Some(r) => format!("2 × {} % of its midrange = {:.6}{u}", 100.0 * r, 2.0 * tol),
            None => format!("2 × {}{u}", self.abs),
        };
        Some(format!(
            "{} spans {:.6}{u} ({lo:.6} … {hi:.6}), more than {band}",
            self.name,
            hi - lo,
        ))
    }
}

fn check_rule(rule: &SteadyRule) -> Result<(), WindowError> {
    let bad = |what: &str, v: f64, need: &str| {
        Err(WindowError::new(
            format!("steady-window rule: {what} = {v} must be {need}"),
            None,
        ))
    };
    let frac = |v: f64| v.is_finite() && (0.0..1.0).contains(&v);
    if !(rule.settling.is_finite() && rule.settling >= 0.0) {
        return bad("settling time", rule.settling, "finite and ≥ 0 s");
    }
    if !frac(rule.fz_rel) {
        return bad("F_z tolerance", rule.fz_rel, "in [0, 1)");
    }
    if !frac(rule.v_rel) {
        return bad("V tolerance", rule.v_rel, "in [0, 1)");
    }
    if !(rule.slip_abs.is_finite() && rule.slip_abs >= 0.0) {
        return bad("slip tolerance", rule.slip_abs, "finite and ≥ 0");
    }
    if !(rule.min_duration.is_finite() && rule.min_duration >= 0.0) {
        return bad("minimum duration", rule.min_duration, "finite and ≥ 0 s");
    }
    Ok(())
}

/// The steady window of a record by [`SteadyRule`] (the module's rule): `t` in s,
/// `fz` in N, `v` in m/s and `slip` as a ratio, one value per sample. Err: the
/// rule's values are out of range, the slices differ in length, or no steady
/// stretch lasts `min_duration` — then the message names the channel that ended
/// the longest stretch and the time and sample where it did.
pub fn steady_window(
    t: &[f64],
    fz: &[f64],
    v: &[f64],
    slip: &[f64],
    rule: &SteadyRule,
) -> Result<Window, WindowError> {
    let labels = ["F_z".to_string(), "V".to_string(), "slip".to_string()];
    steady_window_labelled(t, fz, v, slip, rule, &labels)
}

/// [`steady_window`] with the names messages give F_z, V and slip (the record
/// file's own channel names).
pub fn steady_window_labelled(
    t: &[f64],
    fz: &[f64],
    v: &[f64],
    slip: &[f64],
    rule: &SteadyRule,
    labels: &[String; 3],
) -> Result<Window, WindowError> {
    check_rule(rule)?;
    let n = t.len();
    if fz.len() != n || v.len() != n || slip.len() != n {
        return Err(WindowError::new(
            format!(
                "t, F_z, V and slip have {n}, {}, {} and {} samples: they must be as many",
                fz.len(),
                v.len(),
                slip.len()
            ),
            None,
        ));
    }
    let Some(&t0) = t.first() else {
        return Err(WindowError::new("the record has no sample", None));
    };
    let settled = t0 + rule.settling;
    let Some(first) = t.iter().position(|&x| x >= settled) else {
        return Err(WindowError::new(
            format!(
                "the settling time ({} s) reaches past the record's end (t = {} … {} s)",
                rule.settling,
                t0,
                t[n - 1]
            ),
            Some(n - 1),
        ));
    };
    let mut bands = [
        Band::new(&labels[0], " N", fz, Some(rule.fz_rel), 0.0),
        Band::new(&labels[1], " m/s", v, Some(rule.v_rel), 0.0),
        Band::new(&labels[2], "", slip, None, rule.slip_abs),
    ];
    let mut best: Option<(usize, usize)> = None;
    let mut i = first;
    for j in first..n {
        if bands.iter().any(|b| !b.x[j].is_finite()) {
            bands.iter_mut().for_each(Band::clear);
            i = j + 1;
            continue;
        }
        bands.iter_mut().for_each(|b| b.push(j));
        // A single sample is always steady, so i never passes j.
        while !bands.iter().all(Band::steady) {
            i += 1;
            bands.iter_mut().for_each(|b| b.start_at(i));
        }
        if best.is_none_or(|(a, b)| t[j] - t[i] > t[b] - t[a]) {
            best = Some((i, j));
        }
    }
    let Some((a, b)) = best else {
        return Err(WindowError::new(
            format!(
                "no sample after the settling time ({} s) has finite {}, {} and {}",
                rule.settling, labels[0], labels[1], labels[2]
            ),
            Some(first),
        ));
    };
    let window = Window {
        start_index: a,
        end_index: b,
        t_start: t[a],
        t_end: t[b],
    };
    if window.duration() >= rule.min_duration {
        return Ok(window);
    }
    let longest = format!(
        "no steady stretch of {} s after the settling time ({} s): the longest, t = {} … {} s, lasts {:.6} s",
        rule.min_duration,
        rule.settling,
        t[a],
        t[b],
        window.duration()
    );
    if b + 1 == n {
        return Err(WindowError::new(
            format!("{longest} and ends with the record"),
            Some(b),
        ));
    }
    let why: Vec<String> = bands
        .iter()
        .filter_map(|band| band.breach(a, b + 1))
        .collect();
    Err(WindowError::new(
        format!(
            "{longest}; steadiness breaks at t = {} s (sample {}): {}",
            t[b + 1],
            b + 1,
            why.join("; ")
        ),
        Some(b + 1),
    ))
}

/// A window given by its times (s): the samples with t_start ≤ t ≤ t_end. Err: the
/// times are not finite and increasing, or reach outside the record, or no sample
/// lies between them.
pub fn given_window(t: &[f64], t_start: f64, t_end: f64) -> Result<Window, WindowError> {
    let (Some(&first), Some(&last)) = (t.first(), t.last()) else {
        return Err(WindowError::new("the record has no sample", None));
    };
    if !(t_start.is_finite() && t_end.is_finite() && t_start < t_end) {
        return Err(WindowError::new(
            format!("the window t = {t_start} … {t_end} s must be finite with start < end"),
            None,
        ));
    }
    if t_start < first || t_end > last {
        let sample = if t_start < first { 0 } else { t.len() - 1 };
        return Err(WindowError::new(
            format!(
                "the window t = {t_start} … {t_end} s is not inside the record (t = {first} … {last} s)"
            ),
            Some(sample),
        ));
    }
    let start = t.partition_point(|&x| x < t_start);
    let after = t.partition_point(|&x| x <= t_end);
    if after == 0 || start >= after {
        return Err(WindowError::new(
            format!("no sample lies in the window t = {t_start} … {t_end} s"),
            Some(start.min(t.len() - 1)),
        ));
    }
    Ok(Window {
        start_index: start,
        end_index: after - 1,
        t_start: t[start],
        t_end: t[after - 1],
    })
}

/// A channel's linear trend over a window: the least-squares line x ≈ a + b·t
/// through the window's samples, its change `drift` = b·(t_end − t_start) over the
/// window, and the standard uncertainty of that change.
///
/// The rule. With Sxx = Σ(t − t̄)², b = Σ(t − t̄)(x − x̄)/Sxx. The noise is taken
/// from the residuals about the line, less their mean in each of [`TREND_BLOCKS`]
/// consecutive blocks of the window (fewer for a window under three samples a
/// block): their standard
/// deviation s_e (divisor n − blocks) and integrated autocorrelation time τ_e
/// ([`super::stats::integrated_time`]). Then σ_b = s_e·√(τ_e/Sxx) and
/// σ_drift = (t_end − t_start)·σ_b; for evenly spaced samples that is
/// ≈ √12·s_e·√(τ_e/n), √12 times the σ of the mean. The block means take out what
/// changes slowly, so a transient's shape (a ramp, an exponential) does not pass
/// for correlated noise and hide itself; only the noise sets the σ.
/// The blocks whose means [`trend`] takes out before it measures the noise.
pub const TREND_BLOCKS: usize = 10;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trend {
    pub mean: f64,
    /// b·(t_end − t_start), in the channel's unit
    pub drift: f64,
    /// the standard uncertainty of `drift`
    pub sigma: f64,
}

impl Trend {
    /// |drift| in units of its σ (∞ for a noise-free drift).
    pub fn z(&self) -> f64 {
        if self.sigma > 0.0 {
            self.drift.abs() / self.sigma
        } else if self.drift == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }
}

/// The trend of `x` over the samples `t` (module doc of [`Trend`]). Err: fewer than
/// three samples, lengths that differ, or a value that is not finite.
pub fn trend(t: &[f64], x: &[f64]) -> Result<Trend, String> {
    let n = x.len();
    if t.len() != n {
        return Err(format!("{} times and {n} values", t.len()));
    }
    if n < 3 {
        return Err(format!(
            "a window of {n} samples has no trend to test: at least 3 are needed"
        ));
    }
    if let Some(k) = x.iter().chain(t).position(|v| !v.is_finite()) {
        return Err(format!(
            "sample {} of the window is not a finite number",
            k % n
        ));
    }
    let nf = n as f64;
    let (tm, xm) = (t.iter().sum::<f64>() / nf, x.iter().sum::<f64>() / nf);
    let sxx: f64 = t.iter().map(|ti| (ti - tm) * (ti - tm)).sum();
    let sxy: f64 = t.iter().zip(x).map(|(ti, xi)| (ti - tm) * (xi - xm)).sum();
    if sxx <= 0.0 {
        return Err("the window's samples share one time".into());
    }
    let b = sxy / sxx;
    let blocks = TREND_BLOCKS.min(n / 3).max(1);
    // about the line, then about each block's mean of what is left
    let line: Vec<f64> = t
        .iter()
        .zip(x)
        .map(|(ti, xi)| xi - xm - b * (ti - tm))
        .collect();
    let mut e = Vec::with_capacity(n);
    for k in 0..blocks {
        let part = &line[k * n / blocks..(k + 1) * n / blocks];
        let m = part.iter().sum::<f64>() / part.len() as f64;
        e.extend(part.iter().map(|v| v - m));
    }
    let se = (e.iter().map(|v| v * v).sum::<f64>() / (n - blocks).max(1) as f64).sqrt();
    let tau = super::stats::integrated_time(&e).tau;
    let span = t[n - 1] - t[0];
    Ok(Trend {
        mean: xm,
        drift: b * span,
        sigma: span * se * (tau / sxx).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // Parts of a steady stretch are steady: for values of one sign and r < 1,
    // max − min ≤ r·|max + min| ⇔ (max − min)(1 − r) ≤ 2r·|min| (|max| for negative
    // values); a part has a smaller range and a larger |min|, so it holds there
    // too. A stretch whose values change sign has max − min > |max + min| and is
    // never steady for r < 1.

    fn rule() -> SteadyRule {
        SteadyRule {
            settling: 1.0,
            fz_rel: 0.05,
            v_rel: 0.05,
            slip_abs: 0.01,
            min_duration: 2.0,
        }
    }

    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64 * 0.5).collect()
    }

    #[test]
    fn finds_the_longest_steady_stretch_after_settling() {
        // samples 0.5 s apart; F_z steady at 1000 from sample 2 to 9, then 1200
        let t = times(14);
        let fz = [
            500.0, 800.0, 1000.0, 1010.0, 990.0, 1000.0, 1020.0, 980.0, 1000.0, 1000.0, 1200.0,
            1200.0, 1210.0, 1190.0,
        ];
        let v = vec![5.0; 14];
        let s = vec![-0.1; 14];
        let w = steady_window(&t, &fz, &v, &s, &rule()).unwrap();
        assert_eq!((w.start_index, w.end_index), (2, 9));
        assert_eq!((w.t_start, w.t_end, w.len()), (1.0, 4.5, 8));
    }

    #[test]
    fn settling_excludes_early_samples_and_ties_go_to_the_first() {
        let t = times(7);
        let fz = vec![1000.0; 7];
        let v = [5.0, 5.0, 5.0, 5.0, 9.0, 9.0, 9.0];
        let s = vec![0.0; 7];
        let r = SteadyRule {
            settling: 0.5,
            min_duration: 1.0,
            ..rule()
        };
        let w = steady_window(&t, &fz, &v, &s, &r).unwrap();
        assert_eq!((w.start_index, w.end_index), (1, 3));
    }

    #[test]
    fn no_window_names_the_channel_time_and_sample() {
        let t = times(10);
        let fz = vec![1000.0; 10];
        let v = vec![5.0; 10];
        let s = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.05, 0.05, 0.0, 0.0];
        let e = steady_window(&t, &fz, &v, &s, &rule()).unwrap_err();
        assert_eq!(e.sample, Some(6), "{e}");
        assert!(e.message.contains("at t = 3 s (sample 6)"), "{e}");
        assert!(e.message.contains("slip spans 0.05"), "{e}");
        let nan = [
            1000.0,
            1000.0,
            1000.0,
            f64::NAN,
            1000.0,
            1000.0,
            1000.0,
            1000.0,
            1000.0,
            1000.0,
        ];
        let w = steady_window(&t, &nan, &v, &[0.0; 10], &rule()).unwrap();
        assert_eq!((w.start_index, w.end_index), (4, 9));
    }

    #[test]
    fn bad_rules_and_lengths_are_refused() {
        let t = times(4);
        let x = vec![1.0; 4];
        let r = SteadyRule {
            fz_rel: 1.5,
            ..rule()
        };
        assert!(steady_window(&t, &x, &x, &x, &r)
            .unwrap_err()
            .message
            .contains("F_z tolerance"));
        assert!(steady_window(&t, &x[..3], &x, &x, &rule()).is_err());
        let r = SteadyRule {
            settling: 10.0,
            ..rule()
        };
        assert!(steady_window(&t, &x, &x, &x, &r)
            .unwrap_err()
            .message
            .contains("settling"));
    }

    #[test]
    fn a_trend_is_exact_on_a_line_and_tells_a_transient_from_noise() {
        // x = 3 + 2t over t = 0 … 9: drift 2·9 = 18, no noise
        let t = times(19);
        let x: Vec<f64> = t.iter().map(|t| 3.0 + 2.0 * t).collect();
        let tr = trend(&t, &x).unwrap();
        assert!((tr.drift - 18.0).abs() < 1e-12 && (tr.mean - 12.0).abs() < 1e-12);
        assert!(tr.sigma < 1e-12 && tr.z() > 1e6);
        // 1000 samples of ±1 noise (a fixed pseudo-random sequence): its drift is
        // within a few σ; the same noise over a ramp from 0 to 100 in the first 15 %
        // then flat drifts by ≈ 40 (≈ 17 σ: the ramp inside the first two blocks
        // still counts as noise), far beyond the import's bound of 5 σ
        let t = times(1000);
        let noise: Vec<f64> = (0..1000u64)
            .map(|k| ((k.wrapping_mul(2654435761) >> 7) % 1000) as f64 / 500.0 - 1.0)
            .collect();
        let tr = trend(&t, &noise).unwrap();
        assert!(tr.z() < 5.0, "{tr:?}");
        let ramp: Vec<f64> = (0..1000)
            .map(|k| 100.0 * (k as f64 / 150.0).min(1.0) + noise[k])
            .collect();
        let tr = trend(&t, &ramp).unwrap();
        assert!(tr.z() > 10.0 && tr.drift > 30.0, "{tr:?}");
        assert!(trend(&t[..2], &noise[..2]).is_err());
    }

    #[test]
    fn a_given_window_must_lie_inside_the_record() {
        let t = times(10);
        let w = given_window(&t, 1.2, 3.0).unwrap();
        assert_eq!(
            (w.start_index, w.end_index, w.t_start, w.t_end),
            (3, 6, 1.5, 3.0)
        );
        let e = given_window(&t, 1.0, 5.0).unwrap_err();
        assert!(e.message.contains("not inside the record"), "{e}");
        assert_eq!(e.sample, Some(9));
        assert!(given_window(&t, 1.1, 1.2)
            .unwrap_err()
            .message
            .contains("no sample"));
        assert!(given_window(&t, 2.0, 1.0).is_err());
    }
}
