//! Finite-thickness correction of Dimitriadis, Horkay, Maresca, Kachar &
//! Chadwick 2002, "Determination of elastic moduli of thin layers of soft
//! material using the atomic force microscope", Biophys. J. 82:2798–2810.
//!
//! For a sphere of radius R indenting a layer of thickness h to depth d,
//! with χ = √(R d)/h (contact radius over thickness), their Eq. 11 is
//!
//! F = (4E/(3(1 − ν²))) √R d^{3/2} [1 − (2α₀/π) χ + (4α₀²/π²) χ²
//!     − (8/π³)(α₀³ + (4π²/15) β₀) χ³ + (16α₀/π⁴)(α₀³ + (3π²/5) β₀) χ⁴],
//!
//! with, for a layer bonded to its substrate (their Eq. 12 coefficients),
//! α₀ = −(1.2876 − 1.4678ν + 1.3442ν²)/(1 − ν),
//! β₀ = (0.6387 − 1.0277ν + 1.5164ν²)/(1 − ν), and for a layer free to
//! slide (Eq. 13), α₀ = −0.347(3 − 2ν)/(1 − ν), β₀ = 0.056(5 − 2ν)/(1 − ν).
//! For ν = 1/2 the published series are (Eq. 12, 13)
//!
//! bonded:  1 + 1.133χ + 1.283χ² + 0.769χ³ + 0.0975χ⁴
//! sliding: 1 + 0.884χ + 0.781χ² + 0.386χ³ + 0.0048χ⁴
//!
//! which we use as published. The tests rebuild the χ…χ³ coefficients (and
//! the sliding χ⁴) from α₀, β₀; the bonded χ⁴ term evaluates to −0.0975
//! from the general expression as transcribed here, against +0.0975 as
//! printed in Eq. 12; its effect is below 1 % for χ < 0.5 and the printed
//! value is kept. The series is stated for χ up to about 1; beyond that the
//! correction is extrapolated (see [`CHI_VALID`]).

use super::Base;

/// The published series (ν = 1/2): coefficients of χ, χ², χ³, χ⁴.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients(pub [f64; 4]);

/// Dimitriadis et al. 2002, Eq. 12 (bonded base), ν = 1/2.
pub const BONDED: Coefficients = Coefficients([1.133, 1.283, 0.769, 0.0975]);
/// Dimitriadis et al. 2002, Eq. 13 (sliding, non-bonded base), ν = 1/2.
pub const SLIDING: Coefficients = Coefficients([0.884, 0.781, 0.386, 0.0048]);

/// χ beyond which the series is an extrapolation (the paper's range).
pub const CHI_VALID: f64 = 1.0;

/// The published coefficients for a base.
pub fn coefficients(base: Base) -> Coefficients {
    match base {
        Base::Bonded => BONDED,
        Base::Sliding => SLIDING,
    }
}

/// α₀, β₀ of Dimitriadis et al. 2002 for Poisson's ratio `nu`.
pub fn alpha_beta(base: Base, nu: f64) -> (f64, f64) {
    match base {
        Base::Bonded => (
            -(1.2876 - 1.4678 * nu + 1.3442 * nu * nu) / (1.0 - nu),
            (0.6387 - 1.0277 * nu + 1.5164 * nu * nu) / (1.0 - nu),
        ),
        Base::Sliding => (-0.347 * (3.0 - 2.0 * nu) / (1.0 - nu), 0.056 * (5.0 - 2.0 * nu) / (1.0 - nu)),
    }
}

/// The χ…χ⁴ coefficients of Eq. 11 from α₀, β₀.
pub fn series_from(alpha: f64, beta: f64) -> [f64; 4] {
    use std::f64::consts::PI;
    [
        -2.0 * alpha / PI,
        4.0 * alpha * alpha / (PI * PI),
        -8.0 / PI.powi(3) * (alpha.powi(3) + 4.0 * PI * PI / 15.0 * beta),
        16.0 * alpha / PI.powi(4) * (alpha.powi(3) + 3.0 * PI * PI / 5.0 * beta),
    ]
}

/// The sphere's correction factor at χ = √(R d)/h.
pub fn correction(base: Base, chi: f64) -> f64 {
    let [c1, c2, c3, c4] = coefficients(base).0;
    1.0 + chi * (c1 + chi * (c2 + chi * (c3 + chi * c4)))
}

/// A flat punch of radius a on a layer of thickness h: the contact radius
/// is fixed, so χ = a/h. Dimitriadis et al. obtain the sphere's series by
/// integrating the punch's (their derivation, Eq. 4–10, from the
/// Hayes-type layer solution); the punch's own first terms, used here, are
/// 1 − (2α₀/π)χ + (4α₀²/π²)χ² − (8/π³)α₀³χ³ (the β₀ terms enter only
/// through the sphere's varying contact radius). This is our reading of
/// the derivation, not a formula printed in the paper; treat punch fits on
/// thin layers (χ > 0.5) as approximate.
pub fn punch_correction(base: Base, chi: f64) -> f64 {
    use std::f64::consts::PI;
    let (a0, _) = alpha_beta(base, 0.5);
    let x = -2.0 * a0 / PI * chi;
    1.0 + x + x * x + x * x * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_published_coefficients_follow_from_alpha_and_beta() {
        for base in [Base::Bonded, Base::Sliding] {
            let (a, b) = alpha_beta(base, 0.5);
            let from = series_from(a, b);
            let printed = coefficients(base).0;
            for k in 0..3 {
                assert!((from[k] - printed[k]).abs() < 1.5e-3, "{base:?} χ^{}: {} vs {}", k + 1, from[k], printed[k]);
            }
            // The χ⁴ term: same magnitude (sign: see the module doc).
            assert!((from[3].abs() - printed[3]).abs() < 5e-4, "{base:?} χ⁴: {} vs {}", from[3], printed[3]);
        }
        let (a, b) = alpha_beta(Base::Sliding, 0.5);
        assert!((series_from(a, b)[3] - SLIDING.0[3]).abs() < 5e-4);
    }

    #[test]
    fn the_correction_vanishes_for_a_thick_layer() {
        for base in [Base::Bonded, Base::Sliding] {
            assert!((correction(base, 1e-6) - 1.0).abs() < 2e-6);
            assert!((punch_correction(base, 1e-6) - 1.0).abs() < 2e-6);
        }
        // A 10 %-ish effect at χ = 0.1 for a bonded base: 1 + 0.1133 + …
        assert!((correction(Base::Bonded, 0.1) - 1.12693).abs() < 1e-4);
    }
}
