//! The large-deformation factor of a rigid sphere pressed into a
//! neo-Hookean, incompressible specimen: the engine's force over the
//! small-strain model (Hertz times the Dimitriadis et al. 2002 thickness
//! series, [`super::force_small_strain`]) as a function of d/R alone.
//!
//! Where it comes from: the engine's rig [`crate::rigs::bulk`] (axisymmetric
//! mean-dilatation rings, κ = 1000 μ, frictionless sphere, bonded base)
//! on a thick specimen, h = 20 R and radius 100 R, with 64 elements per
//! sphere radius under the contact (regenerate with `cargo run --release
//! --no-default-features --example bulk_engine -- table 64`, 13.5 min on
//! one core of a 2-core machine). 32 and 64 elements per radius agree to
//! 0.1 % for d/R ≥ 0.05. Shallower, where the contact spans few elements,
//! the rows are not tabulated: at 64 per radius the factor is 0.985 at d/R = 0.03,
//! 0.989 at 0.02 and 0.991 at 0.01, tending to Hertz, and the table runs
//! linearly from 1 at d/R = 0 to its first row (0.3 % from those values).
//!
//! Why a table of d/R alone: a neo-Hookean solid has one modulus, so
//! F / (μ R²) depends only on d/R, h/R and the base; the thickness part is
//! left to the Dimitriadis series, and the factor is taken from one thick
//! specimen. On h = 5 R (not the table's geometry) the product is 0.7 %
//! above the engine at d/R = 0.3 and 1.9 % at 0.6 (`tests/bulk_engine.rs`);
//! the thinner the specimen, the more the two effects interact. On a
//! sliding base (h = 5 R) it is 2.3 % and 3.6 % above the engine there. A
//! tissue that stiffens with strain departs from the neo-Hookean factor at
//! depth.
//!
//! The factor falls nearly linearly, by about 0.2 per unit d/R (0.93 at
//! d/R = 0.3, 0.88 at 0.6, 0.81 at 1): at those depths the small-strain
//! model overestimates the force, and a modulus fitted with it comes out
//! low by several per cent.

/// Deepest tabulated depth ratio d/R.
pub const MAX_DEPTH_RATIO: f64 = 1.0;

/// `(d/R, F_engine / F_small_strain)`, ascending in d/R.
pub const SPHERE_NEO_HOOKEAN: &[(f64, f64)] = &[
    (0.050, 0.9796),
    (0.075, 0.9732),
    (0.100, 0.9685),
    (0.150, 0.9579),
    (0.200, 0.9490),
    (0.250, 0.9399),
    (0.300, 0.9312),
    (0.350, 0.9225),
    (0.400, 0.9139),
    (0.450, 0.9054),
    (0.500, 0.8969),
    (0.550, 0.8884),
    (0.600, 0.8798),
    (0.650, 0.8714),
    (0.700, 0.8628),
    (0.750, 0.8543),
    (0.800, 0.8456),
    (0.850, 0.8369),
    (0.900, 0.8282),
    (0.950, 0.8194),
    (1.000, 0.8106),
];

/// The factor at `d/R`: linear between table rows and from 1 at d/R = 0
/// to the first row, held at the last row beyond the table (a fit that
/// goes deeper is warned).
pub fn sphere_factor(d_over_r: f64) -> f64 {
    let t = SPHERE_NEO_HOOKEAN;
    let (mut x0, mut y0) = (0.0, 1.0);
    if d_over_r.is_nan() || d_over_r <= 0.0 {
        return 1.0;
    }
    for &(x1, y1) in t {
        if d_over_r <= x1 {
            return y0 + (y1 - y0) * (d_over_r - x0) / (x1 - x0);
        }
        (x0, y0) = (x1, y1);
    }
    y0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factor_is_one_at_zero_depth_falls_with_depth_and_is_continuous() {
        assert_eq!(sphere_factor(0.0), 1.0);
        assert!((sphere_factor(1e-4) - 1.0).abs() < 1e-4);
        let mut last = 1.0;
        for k in 1..=120 {
            let f = sphere_factor(0.01 * f64::from(k));
            assert!(f <= last && f > 0.5, "d/R {}: {f}", 0.01 * f64::from(k));
            assert!(last - f < 0.01, "a jump at d/R {}", 0.01 * f64::from(k));
            last = f;
        }
        for w in SPHERE_NEO_HOOKEAN.windows(2) {
            assert!(w[1].0 > w[0].0);
        }
        assert_eq!(SPHERE_NEO_HOOKEAN.last().unwrap().0, MAX_DEPTH_RATIO);
        assert_eq!(sphere_factor(5.0), SPHERE_NEO_HOOKEAN.last().unwrap().1);
    }
}
