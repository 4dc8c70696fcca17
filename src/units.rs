//! Units: the factors between the units people write (kPa, kN, °C, mm, µm) and the
//! SI the workbench computes in, in one leaf module with no dependency on any other
//! module of the crate. Each edge converts with these — file readers (`io`), the
//! design and candidates files (`synth`, `plan`), command-line flags (`cli`), and
//! the reports' display units (`report`) — and everything between them is SI.

/// 0 °C in kelvin.
pub const ZERO_CELSIUS_K: f64 = 273.15;
/// Pascal per kilopascal.
pub const PA_PER_KPA: f64 = 1e3;
/// Newton per kilonewton.
pub const N_PER_KN: f64 = 1e3;
/// Newton per kilogram-force (standard gravity 9.806 65 m/s², exact by definition).
pub const N_PER_KGF: f64 = 9.80665;
/// Newton per pound-force (exact by definition: 0.453 592 37 kg × 9.806 65 m/s²).
pub const N_PER_LBF: f64 = 4.4482216152605;
/// Pascal per psi (1 lbf per square inch, 0.0254 m exactly).
pub const PA_PER_PSI: f64 = 6894.757293168;
/// Millimetres per metre.
pub const MM_PER_M: f64 = 1e3;
/// Micrometres per metre.
pub const UM_PER_M: f64 = 1e6;

/// A pressure written in kPa, in Pa.
pub fn from_kpa(kpa: f64) -> f64 {
    kpa * PA_PER_KPA
}

/// A pressure in Pa, in kPa.
pub fn to_kpa(pa: f64) -> f64 {
    pa / PA_PER_KPA
}

/// A temperature written in °C, in K.
pub fn from_celsius(c: f64) -> f64 {
    c + ZERO_CELSIUS_K
}

/// A temperature in K, in °C.
pub fn to_celsius(k: f64) -> f64 {
    k - ZERO_CELSIUS_K
}

/// A force in N, in kN.
pub fn to_kn(n: f64) -> f64 {
    n / N_PER_KN
}

/// A length in m, in mm.
pub fn to_mm(m: f64) -> f64 {
    m * MM_PER_M
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each round trip returns the value within 1 ulp (the factors are exact
    /// decimal constants; the conversions are one multiply or add).
    #[test]
    fn conversions_round_trip_and_match_their_definitions() {
        assert_eq!(from_kpa(200.0), 200_000.0);
        assert_eq!(to_kpa(from_kpa(137.9)), 137.9);
        assert_eq!(from_celsius(0.0), 273.15);
        assert!((to_celsius(from_celsius(-3.0)) + 3.0).abs() <= f64::EPSILON * 273.15);
        assert_eq!(to_kn(4500.0), 4.5);
        assert_eq!(to_mm(7.5e-3), 7.5);
        // 1 lbf = 0.45359237 kg × g_n exactly
        assert!((N_PER_LBF - 0.453_592_37 * N_PER_KGF).abs() < 1e-13);
        // 1 psi = 1 lbf / (0.0254 m)²
        assert!((PA_PER_PSI - N_PER_LBF / (0.0254 * 0.0254)).abs() < 1e-8);
    }
}
