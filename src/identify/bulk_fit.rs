//! The modulus of a bulk-indentation recording: a rigid sphere or punch on
//! a thick incompressible specimen ([`crate::mechanics::bulk`]), fitted by
//! linear least squares, since the force is linear in Young's modulus E
//! and in a force offset c: F(d) = E g(d) + c with g the force per unit
//! modulus (Hertz or Sneddon times the Dimitriadis et al. 2002
//! finite-thickness factor, and for a sphere the neo-Hookean
//! large-deformation factor of [`crate::mechanics::bulk::large`], which
//! depends on d/R only and so keeps the model linear in E). The fit uses
//! the loading part of the curve (rows up to the first maximum of depth,
//! depth > 0); it reports E, c, their standard errors, the rms residual
//! and the largest χ reached.

use crate::io::recording::{self, BulkRig, BulkShape};
use crate::mechanics::bulk::{self, large, thickness::CHI_VALID, Base, BulkGeometry, Indenter};

/// The mechanics' geometry of a recording's bulk rig.
pub fn geometry_of(rig: &BulkRig) -> BulkGeometry {
    BulkGeometry {
        indenter: match rig.shape {
            BulkShape::Sphere => Indenter::Sphere,
            BulkShape::Punch => Indenter::Punch,
        },
        radius_mm: rig.indenter_radius_mm,
        thickness_mm: rig.specimen_thickness_mm,
        base: match rig.base {
            recording::Base::Bonded => Base::Bonded,
            recording::Base::Sliding => Base::Sliding,
        },
    }
}

/// Why a bulk fit failed.
#[derive(Debug, thiserror::Error)]
pub enum BulkFitError {
    #[error("only {0} loading points with depth > 0; a modulus and an offset need at least 3")]
    TooFewPoints(usize),
    #[error("the loading points do not determine the modulus (all at the same depth?)")]
    Degenerate,
}

/// A fitted bulk modulus.
#[derive(Debug, Clone, PartialEq)]
pub struct BulkFit {
    /// Young's modulus (MPa).
    pub e_mpa: f64,
    pub e_stderr_mpa: f64,
    /// Force offset (N).
    pub offset_n: f64,
    pub offset_stderr_n: f64,
    /// rms residual (N).
    pub rms_n: f64,
    pub n_points: usize,
    /// Largest χ of the thickness correction reached (0 for a half-space).
    pub chi_max: f64,
    /// Row indices used.
    pub used: Vec<usize>,
    /// Cautions (χ beyond the series' range).
    pub warnings: Vec<String>,
}

/// The loading rows: depth > 0, up to the first maximum of depth.
pub fn loading_rows(depth_mm: &[f64]) -> Vec<usize> {
    let peak = (0..depth_mm.len()).fold(0, |best, i| if depth_mm[i] > depth_mm[best] { i } else { best });
    (0..=peak.min(depth_mm.len().saturating_sub(1))).filter(|&i| depth_mm[i] > 0.0).collect()
}

/// Fits E and c to the loading rows of `depth_mm`, `force_n`.
pub fn fit_bulk(g: &BulkGeometry, depth_mm: &[f64], force_n: &[f64]) -> Result<BulkFit, BulkFitError> {
    let used = loading_rows(depth_mm);
    let n = used.len();
    if n < 3 {
        return Err(BulkFitError::TooFewPoints(n));
    }
    let x: Vec<f64> = used.iter().map(|&i| bulk::force_per_modulus(g, depth_mm[i])).collect();
    let y: Vec<f64> = used.iter().map(|&i| force_n[i]).collect();
    let nf = n as f64;
    let (mx, my) = (x.iter().sum::<f64>() / nf, y.iter().sum::<f64>() / nf);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    if sxx <= 0.0 || !sxx.is_finite() {
        return Err(BulkFitError::Degenerate);
    }
    let sxy: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let e = sxy / sxx;
    let c = my - e * mx;
    let ss: f64 = x.iter().zip(&y).map(|(a, b)| (b - e * a - c).powi(2)).sum();
    let s2 = ss / (nf - 2.0).max(1.0);
    let chi_max = match (g.thickness_mm, g.indenter) {
        (None, _) => 0.0,
        (Some(h), Indenter::Sphere) => used.iter().map(|&i| (g.radius_mm * depth_mm[i]).sqrt() / h).fold(0.0, f64::max),
        (Some(h), Indenter::Punch) => g.radius_mm / h,
    };
    let mut warnings = Vec::new();
    let depth_ratio = used.iter().map(|&i| depth_mm[i]).fold(0.0, f64::max) / g.radius_mm;
    if g.indenter == Indenter::Sphere && depth_ratio > large::MAX_DEPTH_RATIO {
        warnings.push(format!(
            "the depth reaches d/R = {depth_ratio:.2}, beyond the large-deformation table (d/R ≤ {}); the modulus is an extrapolation",
            large::MAX_DEPTH_RATIO
        ));
    }
    if chi_max > CHI_VALID {
        warnings.push(format!(
            "the finite-thickness correction reaches χ = {chi_max:.2}, beyond the range of Dimitriadis et al. 2002 (χ ≤ {CHI_VALID}); the modulus is an extrapolation"
        ));
    }
    Ok(BulkFit {
        e_mpa: e,
        e_stderr_mpa: (s2 / sxx).sqrt(),
        offset_n: c,
        offset_stderr_n: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(),
        rms_n: (ss / nf).sqrt(),
        n_points: n,
        chi_max,
        used,
        warnings,
    })
}

/// The log–log slope of force against depth over the first `fraction` of
/// the loading depth (after removing the force at the first point): about
/// 1.5 for a sphere, 1 for a punch, 3 for a clamped membrane under a probe.
pub fn small_depth_power(depth_mm: &[f64], force_n: &[f64], fraction: f64) -> Option<f64> {
    let rows = loading_rows(depth_mm);
    let d_max = rows.iter().map(|&i| depth_mm[i]).fold(0.0, f64::max);
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|&&i| depth_mm[i] <= fraction * d_max && force_n[i] > 0.0)
        .map(|&i| (depth_mm[i].ln(), force_n[i].ln()))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    (sxx > 0.0).then(|| pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(g: &BulkGeometry, e: f64, offset: f64, noise: f64) -> (Vec<f64>, Vec<f64>) {
        let d: Vec<f64> = (0..=200).map(|i| 0.6 * i as f64 / 200.0).collect();
        let f = d
            .iter()
            .enumerate()
            .map(|(i, &x)| bulk::force(g, e, x) + offset + noise * (((i * 7919) % 17) as f64 / 8.0 - 1.0))
            .collect();
        (d, f)
    }

    #[test]
    fn the_fit_recovers_modulus_and_offset_of_a_noisy_curve() {
        for base in [Base::Bonded, Base::Sliding] {
            let g = BulkGeometry { indenter: Indenter::Sphere, radius_mm: 2.5, thickness_mm: Some(5.0), base };
            let (d, f) = curve(&g, 0.012, 0.003, 2e-5);
            let fit = fit_bulk(&g, &d, &f).unwrap();
            assert!((fit.e_mpa / 0.012 - 1.0).abs() < 0.02, "{fit:?}");
            assert!((fit.offset_n - 0.003).abs() < 5e-5, "{fit:?}");
            assert!(fit.e_stderr_mpa > 0.0 && fit.e_stderr_mpa < 1e-3);
        }
    }

    #[test]
    fn fitting_with_the_wrong_base_misses_the_modulus() {
        let g =
            BulkGeometry { indenter: Indenter::Sphere, radius_mm: 2.5, thickness_mm: Some(2.0), base: Base::Bonded };
        let (d, f) = curve(&g, 0.01, 0.0, 0.0);
        let wrong = BulkGeometry { base: Base::Sliding, ..g };
        let fit = fit_bulk(&wrong, &d, &f).unwrap();
        assert!(fit.e_mpa / 0.01 - 1.0 > 0.05, "a sliding model must overestimate E of a bonded layer: {fit:?}");
    }

    #[test]
    fn the_small_depth_power_separates_sphere_punch_and_membrane() {
        let sphere =
            BulkGeometry { indenter: Indenter::Sphere, radius_mm: 2.0, thickness_mm: None, base: Base::Bonded };
        let punch = BulkGeometry { indenter: Indenter::Punch, ..sphere };
        let (d, f) = curve(&sphere, 0.01, 0.0, 0.0);
        assert!((small_depth_power(&d, &f, 0.2).unwrap() - 1.5).abs() < 0.02);
        let (d, f) = curve(&punch, 0.01, 0.0, 0.0);
        assert!((small_depth_power(&d, &f, 0.2).unwrap() - 1.0).abs() < 0.02);
        let f: Vec<f64> = d.iter().map(|x| 0.2 * x.powi(3)).collect();
        assert!((small_depth_power(&d, &f, 0.2).unwrap() - 3.0).abs() < 0.02);
    }
}
