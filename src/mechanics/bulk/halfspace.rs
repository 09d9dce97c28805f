//! Indentation of an incompressible elastic half-space (ν = 1/2, so the
//! plane-strain modulus is E* = E/(1 − ν²) = 4E/3).
//!
//! - Rigid sphere, radius R, depth d (Hertz 1882; Johnson, *Contact
//!   Mechanics*, 1985, Eq. 4.22–4.23): F = (4/3) E* √R d^{3/2} = (16/9) E √R d^{3/2},
//!   the leading term of Dimitriadis et al. 2002, Eq. 1 with ν = 1/2.
//! - Rigid flat cylindrical punch, radius a (Sneddon 1965, Int. J. Eng.
//!   Sci. 3:47, Eq. 6.9; Johnson Eq. 3.37): F = 2 a E* d = (8/3) E a d.
//!
//! Units: E in MPa (N/mm²), lengths in mm, force in N.

/// Hertz force (N) of a sphere of radius `r_mm` at depth `d_mm`, modulus `e_mpa`.
pub fn hertz_sphere(e_mpa: f64, r_mm: f64, d_mm: f64) -> f64 {
    16.0 / 9.0 * e_mpa * r_mm.sqrt() * d_mm.max(0.0).powf(1.5)
}

/// Sneddon force (N) of a flat punch of radius `a_mm` at depth `d_mm`.
pub fn sneddon_punch(e_mpa: f64, a_mm: f64, d_mm: f64) -> f64 {
    8.0 / 3.0 * e_mpa * a_mm * d_mm.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hertz from the contact pressure: the resultant of p(r) = p0 √(1 − r²/a²)
    /// with p0 = 2 E* a /(π R) and a² = R d, integrated numerically,
    /// equals the closed form (an independent route to the same force).
    #[test]
    fn hertz_equals_its_integrated_contact_pressure() {
        let (e, r, d): (f64, f64, f64) = (0.02, 3.0, 0.2);
        let e_star = e / 0.75;
        let a = (r * d).sqrt();
        let p0 = 2.0 * e_star * a / (std::f64::consts::PI * r);
        let n = 20_000;
        let mut total = 0.0;
        for i in 0..n {
            let rr = (i as f64 + 0.5) / n as f64 * a;
            total += p0 * (1.0 - (rr / a).powi(2)).sqrt() * 2.0 * std::f64::consts::PI * rr * (a / n as f64);
        }
        assert!((total / hertz_sphere(e, r, d) - 1.0).abs() < 1e-6, "{total}");
    }

    /// Sneddon from its pressure p(r) = p_m / (2 √(1 − r²/a²)), p_m = F/(π a²)
    /// with the displacement d = π p_m a /(2 E*) ⇒ F = 2 a E* d.
    #[test]
    fn sneddon_is_the_rigid_punch_stiffness() {
        let (e, a, d) = (0.05, 1.5, 0.1);
        let e_star = e / 0.75;
        let p_m = 2.0 * e_star * d / (std::f64::consts::PI * a);
        let f = p_m * std::f64::consts::PI * a * a;
        assert!((f / sneddon_punch(e, a, d) - 1.0).abs() < 1e-12);
    }
}
