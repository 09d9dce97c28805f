//! Bulk indentation: a rigid sphere or flat cylindrical punch pressed into
//! a thick, incompressible, linearly elastic specimen. This room owns the
//! small-strain forward models, Hertz's sphere and Sneddon's punch on a
//! half-space ([`halfspace`]), and the finite-thickness correction of
//! Dimitriadis et al. 2002 for a bonded or sliding base ([`thickness`]),
//! and the large-deformation factor of a sphere on a neo-Hookean specimen
//! ([`large`], tabulated from the engine's [`crate::rigs::bulk`] rig);
//! [`force`] combines them into the force at a depth for a modulus. It
//! depends on nothing else of the crate (the table is data).

pub mod halfspace;
pub mod large;
pub mod thickness;

pub use halfspace::{hertz_sphere, sneddon_punch};
pub use thickness::{correction, Coefficients};

/// The specimen's underside (Dimitriadis et al. 2002 treat both).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Base {
    Bonded,
    Sliding,
}

/// The indenter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Indenter {
    Sphere,
    Punch,
}

/// A bulk-indentation rig: indenter, its radius, specimen thickness
/// (`None`: a half-space) and base. Lengths in mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BulkGeometry {
    pub indenter: Indenter,
    pub radius_mm: f64,
    pub thickness_mm: Option<f64>,
    pub base: Base,
}

/// Force (N) at depth `d_mm` for Young's modulus `e_mpa` (MPa = N/mm²),
/// Poisson's ratio 1/2: the model the fitter uses. A sphere is
/// [`force_small_strain`] times the neo-Hookean large-deformation factor of
/// [`large`] (1 at small depth, 0.88 at d/R = 0.6); a punch is
/// [`force_small_strain`]. Negative depths give zero force.
pub fn force(g: &BulkGeometry, e_mpa: f64, d_mm: f64) -> f64 {
    let f = force_small_strain(g, e_mpa, d_mm);
    match g.indenter {
        Indenter::Sphere if d_mm > 0.0 => f * large::sphere_factor(d_mm / g.radius_mm),
        _ => f,
    }
}

/// What [`force`] is, for reports.
pub fn model_name(g: &BulkGeometry) -> &'static str {
    match (g.indenter, g.thickness_mm) {
        (Indenter::Sphere, Some(_)) => {
            "Hertz × Dimitriadis et al. 2002 thickness factor × neo-Hookean large-deformation factor"
        }
        (Indenter::Sphere, None) => "Hertz × neo-Hookean large-deformation factor",
        (Indenter::Punch, Some(_)) => "Sneddon × thickness factor (small strain)",
        (Indenter::Punch, None) => "Sneddon (small strain)",
    }
}

/// The small-strain force (N): linear elasticity, Poisson's ratio 1/2.
/// Negative depths give zero force.
///
/// Sphere: Hertz times the Dimitriadis correction in `χ = √(R d)/h`.
/// Punch: Sneddon times [`thickness::punch_correction`] in `χ = a/h`
/// (approximate for thin layers, see there).
pub fn force_small_strain(g: &BulkGeometry, e_mpa: f64, d_mm: f64) -> f64 {
    if d_mm <= 0.0 {
        return 0.0;
    }
    let (f0, chi) = match g.indenter {
        Indenter::Sphere => {
            (hertz_sphere(e_mpa, g.radius_mm, d_mm), g.thickness_mm.map(|h| (g.radius_mm * d_mm).sqrt() / h))
        }
        Indenter::Punch => (sneddon_punch(e_mpa, g.radius_mm, d_mm), g.thickness_mm.map(|h| g.radius_mm / h)),
    };
    let k = match (chi, g.indenter) {
        (None, _) => 1.0,
        (Some(chi), Indenter::Sphere) => correction(g.base, chi),
        (Some(chi), Indenter::Punch) => thickness::punch_correction(g.base, chi),
    };
    f0 * k
}

/// Force per unit modulus (N/MPa) at depth `d_mm`: the model is linear in E.
pub fn force_per_modulus(g: &BulkGeometry, d_mm: f64) -> f64 {
    force(g, 1.0, d_mm)
}

/// The power of force against depth at small depth: 1.5 for a sphere, 1
/// for a punch (a clamped membrane under a probe gives 3).
pub fn small_depth_power(indenter: Indenter) -> f64 {
    match indenter {
        Indenter::Sphere => 1.5,
        Indenter::Punch => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thick_specimen_tends_to_the_half_space() {
        for indenter in [Indenter::Sphere, Indenter::Punch] {
            for base in [Base::Bonded, Base::Sliding] {
                let thick = BulkGeometry { indenter, radius_mm: 2.0, thickness_mm: Some(2000.0), base };
                let half = BulkGeometry { thickness_mm: None, ..thick };
                let (a, b) = (force_small_strain(&thick, 0.01, 0.1), force_small_strain(&half, 0.01, 0.1));
                assert!((a / b - 1.0).abs() < 2e-3, "{indenter:?} {base:?}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn a_thin_bonded_layer_is_stiffer_than_a_sliding_one() {
        let g =
            BulkGeometry { indenter: Indenter::Sphere, radius_mm: 2.0, thickness_mm: Some(3.0), base: Base::Bonded };
        let s = BulkGeometry { base: Base::Sliding, ..g };
        let h = BulkGeometry { thickness_mm: None, ..g };
        let (fb, fs, fh) = (force(&g, 0.01, 0.5), force(&s, 0.01, 0.5), force(&h, 0.01, 0.5));
        assert!(fb > fs && fs > fh, "{fb} {fs} {fh}");
    }

    #[test]
    fn the_small_depth_power_is_read_off_the_model() {
        for indenter in [Indenter::Sphere, Indenter::Punch] {
            let g = BulkGeometry { indenter, radius_mm: 1.0, thickness_mm: None, base: Base::Bonded };
            let (d1, d2) = (1e-4, 2e-4);
            let p = (force_small_strain(&g, 1.0, d2) / force_small_strain(&g, 1.0, d1)).ln() / 2f64.ln();
            assert!((p - small_depth_power(indenter)).abs() < 1e-9, "{indenter:?}: {p}");
        }
    }
}
