//! How numbers and text are written for people: one leaf module, with no dependency
//! on any other module of the crate, that every layer may use (the calibration's
//! warnings, the reports, the command line), so that a value reads the same wherever
//! it is printed.

/// Significant digits shown for every number of a report (never fixed decimals).
pub const SIGNIFICANT: i32 = 5;

/// `v` with [`SIGNIFICANT`] significant digits: positional for 1e-3 ≤ |v| < 1e5,
/// scientific otherwise; 0 and non-finite values as Rust prints them.
pub fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        format!("{v:.*}", (SIGNIFICANT - 1 - e).max(0) as usize)
    } else {
        format!("{v:.*e}", (SIGNIFICANT - 1) as usize)
    }
}

/// A statistic as [`sig`] writes it, or "—" where there is none to compute (NaN:
/// the reduced χ² of rows without degrees of freedom, the condition number with no
/// input left to judge), so no report prints NaN.
pub fn stat(v: f64) -> String {
    if v.is_nan() {
        "—".to_string()
    } else {
        sig(v)
    }
}

/// `s` with the four characters HTML gives meaning to escaped (`&`, `<`, `>`, `"`).
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A percentage with two significant digits and no padding zeros: 20, 86, 9701,
/// 1.5, 0.15 (a whole number from 10 up), so that a small excess never reads "0 %".
pub fn percent(v: f64) -> String {
    short(v)
}

/// Two significant digits, as [`percent`] writes them: for z-scores and shares,
/// where more digits would claim a precision the statistic does not have.
pub fn short(v: f64) -> String {
    if !v.is_finite() || v == 0.0 || v.abs() >= 10.0 {
        return format!("{v:.0}");
    }
    let decimals = (1.0 - v.abs().log10().floor()).clamp(0.0, 12.0) as usize;
    format!("{v:.decimals$}")
}

/// Now (or `SOURCE_DATE_EPOCH`), UTC, to the second: `2026-12-22T06:30:12Z`.
pub fn utc_now() -> String {
    let secs = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|v| v.trim().parse::<i64>().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs() as i64)
        });
    utc_text(secs)
}

/// Seconds since 1970-01-01 UTC as `YYYY-MM-DDTHH:MM:SSZ` (the proleptic Gregorian
/// calendar; H. Hinnant's days-to-civil algorithm).
pub fn utc_text(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn five_significant_digits_positional_or_scientific() {
        // The rule above, at both ends of the positional range and beyond it.
        assert_eq!(sig(0.28458159), "0.28458");
        assert_eq!(sig(1.3e-3), "0.0013000");
        assert_eq!(sig(12345.678), "12346");
        assert_eq!(sig(6.5e-6), "6.5000e-6");
        assert_eq!(sig(2.5e7), "2.5000e7");
        assert_eq!(sig(0.0), "0");
        assert_eq!(esc("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
    }

    #[test]
    fn percentages_keep_two_significant_digits() {
        // the case: 0.15 % printed as "0 %"
        assert_eq!(percent(0.15), "0.15");
        assert_eq!(percent(1.5), "1.5");
        assert_eq!(percent(20.0), "20");
        assert_eq!(percent(86.4), "86");
        assert_eq!(percent(9701.3), "9701");
        assert_eq!(percent(0.0), "0");
    }
}

/// `v` as a user would write it in a file: Rust's shortest round-trip form
/// (`0.15`, `-10`, `2500`) where that is short, else its shortest scientific form
/// (`1e300`, `1.5e-12`), so that a message quoting a value stays one line.
pub fn written(v: f64) -> String {
    let plain = format!("{v}");
    if plain.len() <= 12 || !v.is_finite() {
        plain
    } else {
        format!("{v:e}")
    }
}

#[cfg(test)]
mod written_tests {
    use super::*;

    /// Both forms read back to the same f64 (round trip), and stay short.
    #[test]
    fn written_is_short_and_round_trips() {
        for (v, want) in [
            (0.15, "0.15"),
            (-10.0, "-10"),
            (1e300, "1e300"),
            (1.5e-12, "1.5e-12"),
            (2500.0, "2500"),
            (f64::INFINITY, "inf"),
        ] {
            let s = written(v);
            assert_eq!(s, want);
            if v.is_finite() {
                assert_eq!(s.parse::<f64>().unwrap(), v);
            }
        }
    }
}
