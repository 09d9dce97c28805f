//! Seed 002's first-order problem on the tissue engine: the closed capsule
//! (icosphere of membrane triangles around an incompressible liquid, see
//! [`crate::engine::mesh::icosphere`] and [`crate::engine::volume`]) loaded by the
//! viscous traction of simple shear flow, for the cross-check of its shape
//! against the first-order ellipsoid of [`crate::mechanics::shear`].
//!
//! This module owns the load and the shape measurement.
//!
//! The load, the law's constants, the handling of the free rigid motions,
//! the prestress extrapolation and the shape measurement are derived in
//! `docs/models/shear-flow-engine.md` (§ The load, § The law, § Free rigid
//! motions, § Prestress, § Measurement).

use crate::engine::capsule::Capsule;
use crate::engine::mesh::icosphere;
use crate::engine::solver::{Anchors, EngineError, ForceField, HessianSink, NewtonOptions, TissueSystem, V3};
use crate::engine::volume::{equilibrate_at_volume, EnclosedVolume};
use crate::mechanics::material::MembraneLaw;
use nalgebra::{SMatrix, SVector};

/// The first-order viscous load as a spatial field on the nodes (module
/// doc): `f_a = k_a ê·x_a` with `k_a = 5 ε Eh a_a/d²`, energy
/// `−Σ k_a x_aᵀ ê x_a/2`, Hessian `−k_a ê` per node. `ê·x = (x2, x1, 0)/2`.
pub struct ShearLoad {
    /// `k_a` per node (N/mm).
    pub gains: Vec<f64>,
}

impl ShearLoad {
    /// The load on the capsule of radius `d` (mm) meshed by
    /// `vertices`/`triangles` (reference sphere about the origin).
    pub fn new(vertices: &[V3], triangles: &[[usize; 3]], epsilon: f64, young_thickness: f64, d: f64) -> Self {
        let q = 5.0 * epsilon * young_thickness / (d * d);
        let mut gains = vec![0.0; vertices.len()];
        for t in triangles {
            let [a, b, c] = t.map(|n| vertices[n]);
            let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let cr = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
            let area = 0.5 * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
            for &n in t {
                gains[n] += q * area / 3.0;
            }
        }
        Self { gains }
    }

    /// The nodal forces at positions `x`.
    pub fn forces(&self, x: &[V3]) -> Vec<V3> {
        self.gains.iter().zip(x).map(|(k, p)| [0.5 * k * p[1], 0.5 * k * p[0], 0.0]).collect()
    }
}

impl ForceField for ShearLoad {
    fn stencils(&self) -> Vec<Vec<usize>> {
        (0..self.gains.len()).map(|n| vec![n]).collect()
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(-self.gains.iter().zip(x).map(|(k, p)| 0.5 * k * p[0] * p[1]).sum::<f64>())
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        for ((g, k), p) in grad.iter_mut().zip(&self.gains).zip(x) {
            g[0] -= 0.5 * k * p[1];
            g[1] -= 0.5 * k * p[0];
        }
        if let Some(h) = hess {
            for (n, k) in self.gains.iter().enumerate() {
                let block = [0.0, -0.5 * k, 0.0, -0.5 * k, 0.0, 0.0, 0.0, 0.0, 0.0];
                h.add_stencil(n, &block);
            }
        }
        self.energy(x)
    }
}

/// The fitted shape (lengths over `d`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShearShape {
    pub epsilon: f64,
    /// Mean radius `R` in the shear plane.
    pub radius: f64,
    /// Taylor deformation `D = A/R` in the shear plane.
    pub deformation: f64,
    /// Direction of the long axis from `x1` (rad).
    pub orientation: f64,
    /// Root-mean-square misfit of the `l ≤ 2` fit over the nodes (over `d`).
    pub misfit: f64,
    /// Internal pressure `P d/(Eh)` (the volume multiplier).
    pub pressure: f64,
    pub volume_error: f64,
    /// Largest `|Σ f|` of the load over the total load magnitude (a check).
    pub net_load: f64,
}

/// Radius about the centroid against direction: least squares on the
/// constant and the five `l = 2` harmonics; returns `(R, A, θ_max, rms)`
/// of the shear-plane section.
pub fn fit_shape(x: &[V3]) -> (f64, f64, f64, f64) {
    let n = x.len() as f64;
    let c: V3 = std::array::from_fn(|i| x.iter().map(|p| p[i]).sum::<f64>() / n);
    let basis = |u: V3| -> SVector<f64, 6> {
        SVector::from([
            1.0,
            u[0] * u[1],
            u[0] * u[0] - u[1] * u[1],
            u[0] * u[2],
            u[1] * u[2],
            u[0] * u[0] + u[1] * u[1] - 2.0 * u[2] * u[2],
        ])
    };
    let mut ata = SMatrix::<f64, 6, 6>::zeros();
    let mut atb = SVector::<f64, 6>::zeros();
    let mut samples = Vec::with_capacity(x.len());
    for p in x {
        let y = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let r = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        let b = basis([y[0] / r, y[1] / r, y[2] / r]);
        ata += b * b.transpose();
        atb += b * r;
        samples.push((b, r));
    }
    let coef = ata.lu().solve(&atb).unwrap_or_else(SVector::zeros);
    let rms = (samples.iter().map(|(b, r)| (b.dot(&coef) - r).powi(2)).sum::<f64>() / n).sqrt();
    // In the plane u3 = 0: r = (c0 + c5) + (c1/2) sin 2θ + c2 cos 2θ.
    let big_r = coef[0] + coef[5];
    let (s, k) = (0.5 * coef[1], coef[2]);
    (big_r, s.hypot(k), 0.5 * s.atan2(k), rms)
}

/// Options of the shear-flow scene.
#[derive(Debug, Clone, Copy)]
pub struct ShearFlowOptions {
    /// Icosphere refinement level.
    pub subdivisions: usize,
    pub volume_tol: f64,
}

impl Default for ShearFlowOptions {
    fn default() -> Self {
        Self { subdivisions: 3, volume_tol: 1e-10 }
    }
}

/// Steady shape of the engine's capsule (stress-free radius `d` mm, law
/// `law`) pre-inflated by `prestretch` (`λs ≥ 1`, radius `a = λs d`, the
/// pressure of Laplace's law) under the first-order viscous load at
/// capillary number `epsilon` (relative to `a`).
pub fn deform_prestressed<L: MembraneLaw + ?Sized>(
    law: &L,
    d: f64,
    epsilon: f64,
    prestretch: f64,
    options: ShearFlowOptions,
) -> Result<ShearShape, EngineError> {
    if !(0.0..0.1).contains(&epsilon) {
        return Err(EngineError::Invalid(format!("ε = {epsilon} is outside the first-order range [0, 0.1)")));
    }
    if !(d > 0.0 && d.is_finite()) {
        return Err(EngineError::Invalid(format!("capsule radius {d} mm must be positive")));
    }
    if !(1.0..1.5).contains(&prestretch) {
        return Err(EngineError::Invalid(format!("prestretch {prestretch} must lie in [1, 1.5)")));
    }
    let mesh = icosphere(d, options.subdivisions);
    let a = d * prestretch;
    let x0: Vec<V3> = mesh.vertices.iter().map(|p| p.map(|c| c * prestretch)).collect();
    let eh = 0.75 * law.tensions(1.0, 1.0)?.dt1_dl1;
    let load = ShearLoad::new(&x0, &mesh.triangles, epsilon, eh, a);
    let forces = load.forces(&x0);
    let total: f64 = forces.iter().map(|f| f[0].hypot(f[1])).sum();
    let net: V3 = std::array::from_fn(|i| forces.iter().map(|f| f[i]).sum::<f64>());
    let net_load = if total > 0.0 { (net[0].hypot(net[1]).hypot(net[2])) / total } else { 0.0 };
    let n = mesh.vertices.len();
    let volume = EnclosedVolume::new(&mesh)?;
    let volume = volume.clone().with_target(volume.target() * prestretch.powi(3))?;
    // Laplace's law for the inflated sphere: P = 2 t(λs, λs)/(d λs²).
    let p0 = 2.0 * law.tensions(prestretch, prestretch)?.t1 / (d * prestretch * prestretch);
    volume.set_pressure(p0);
    let fields: Vec<Box<dyn ForceField + '_>> = vec![
        Box::new(Capsule::new(law, &mesh)?),
        Box::new(volume.clone()),
        Box::new(load),
        Box::new(Anchors { nodes: (0..n).collect(), points: x0.clone(), stiffness: 1e-6 * eh }),
    ];
    // The poles of the icosphere (nodes 0 and 11) lie on the vorticity axis.
    let mut fixed = vec![false; n];
    fixed[0] = true;
    fixed[11] = true;
    let mut system = TissueSystem::new(&fixed, fields)?;
    let mut x = x0;
    let opts = NewtonOptions { force_tol: 1e-12 * eh * d, max_iterations: 60 };
    let solve = equilibrate_at_volume(
        &mut system,
        &volume,
        &mut x,
        opts,
        0.1 * epsilon * eh / a + 1e-3 * p0,
        options.volume_tol,
    )?;
    let (r, amp, theta, rms) = fit_shape(&x);
    Ok(ShearShape {
        epsilon,
        radius: r / a,
        deformation: amp / r,
        orientation: theta,
        misfit: rms / a,
        pressure: (solve.pressure - p0) * a / eh,
        volume_error: solve.volume_error,
        net_load,
    })
}

/// The unstressed capsule's shape, from prestressed ones (`docs/models/shear-flow-engine.md` § Prestress):
/// `deformation` and `orientation` extrapolated to `λs → 1`.
#[derive(Debug, Clone, PartialEq)]
pub struct ShearFlowResult {
    pub epsilon: f64,
    /// Taylor deformation of the unstressed capsule: quadratic extrapolation
    /// of the stiffness `1/D` in `λs − 1` through the three samples.
    pub deformation: f64,
    /// Orientation (rad), extrapolated the same way (quadratic in `λs − 1`).
    pub orientation: f64,
    /// The prestressed solutions, `(λs, shape)`.
    pub samples: Vec<(f64, ShearShape)>,
}

/// Pre-inflations the unstressed result is extrapolated from.
pub const PRESTRETCHES: [f64; 3] = [1.01, 1.02, 1.03];

/// Quadratic (Lagrange) extrapolation to 0 of values `f` at equally spaced
/// `h, 2h, 3h`: `3f1 − 3f2 + f3`.
fn extrapolate_to_zero(f: [f64; 3]) -> f64 {
    3.0 * f[0] - 3.0 * f[1] + f[2]
}

/// The engine's capsule in shear at capillary number `epsilon`, unstressed:
/// solved at the pre-inflations [`PRESTRETCHES`] and extrapolated to
/// `λs = 1` (`docs/models/shear-flow-engine.md` § Prestress).
pub fn deform_in_shear<L: MembraneLaw + ?Sized>(
    law: &L,
    d: f64,
    epsilon: f64,
    options: ShearFlowOptions,
) -> Result<ShearFlowResult, EngineError> {
    let mut samples = Vec::with_capacity(3);
    for ls in PRESTRETCHES {
        samples.push((ls, deform_prestressed(law, d, epsilon, ls, options)?));
    }
    let stiffness = extrapolate_to_zero(std::array::from_fn(|k| 1.0 / samples[k].1.deformation));
    let orientation = extrapolate_to_zero(std::array::from_fn(|k| samples[k].1.orientation));
    Ok(ShearFlowResult { epsilon, deformation: 1.0 / stiffness, orientation, samples })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_rotated_ellipse() {
        // r = 1 + a sin 2θ' style surface: points r(n) = 1 + 0.05 n1 n2·2.
        let m = icosphere(1.0, 2);
        let x: Vec<V3> = m
            .vertices
            .iter()
            .map(|p| {
                let r = 1.0 + 0.1 * p[0] * p[1] + 0.3;
                [p[0] * r + 2.0, p[1] * r, p[2] * r]
            })
            .collect();
        let (big_r, a, theta, rms) = fit_shape(&x);
        assert!((big_r - 1.3).abs() < 1e-9, "{big_r}");
        assert!((a - 0.05).abs() < 1e-9, "{a}");
        assert!((theta - std::f64::consts::FRAC_PI_4).abs() < 1e-9, "{theta}");
        assert!(rms < 1e-9);
    }

    #[test]
    fn load_has_no_net_force_and_is_the_gradient_of_its_energy() {
        let m = icosphere(1.0, 2);
        let load = ShearLoad::new(&m.vertices, &m.triangles, 0.01, 1.0, 1.0);
        let f = load.forces(&m.vertices);
        let mut g = vec![[0.0; 3]; m.vertices.len()];
        load.accumulate(&m.vertices, &mut g, None).unwrap();
        let (mut xp, mut xm) = (m.vertices.clone(), m.vertices.clone());
        xp[7][1] += 1e-6;
        xm[7][1] -= 1e-6;
        let fd = (load.energy(&xp).unwrap() - load.energy(&xm).unwrap()) / 2e-6;
        assert!((fd - g[7][1]).abs() < 1e-10 && (g[7][1] + f[7][1]).abs() < 1e-15, "{fd} {}", g[7][1]);
        // Total load: ∫ 5ε|ê·n| dA over the sphere is positive.
        assert!(f.iter().map(|v| v[0].abs()).sum::<f64>() > 0.0);
        let net: V3 = std::array::from_fn(|i| f.iter().map(|v| v[i]).sum::<f64>());
        assert!(net.iter().all(|v| v.abs() < 1e-12), "{net:?}");
        // No torque about the vorticity axis either.
        let torque: f64 = m.vertices.iter().zip(&f).map(|(p, v)| p[0] * v[1] - p[1] * v[0]).sum();
        assert!(torque.abs() < 1e-12, "{torque}");
    }

    #[test]
    fn bad_epsilon_is_a_named_error() {
        let law = crate::mechanics::material::NeoHookean::new(1.0).unwrap();
        let e = deform_in_shear(&law, 1.0, 0.5, ShearFlowOptions::default()).unwrap_err();
        assert!(e.to_string().contains("first-order range"), "{e}");
        let e = deform_prestressed(&law, 1.0, 0.01, 0.9, ShearFlowOptions::default()).unwrap_err();
        assert!(e.to_string().contains("prestretch"), "{e}");
        let e = deform_in_shear(&law, -1.0, 0.01, ShearFlowOptions::default()).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
    }

    #[test]
    fn quadratic_extrapolation_is_exact_for_quadratics() {
        let f = |h: f64| 2.0 - 3.0 * h + 5.0 * h * h;
        assert!((extrapolate_to_zero([f(0.01), f(0.02), f(0.03)]) - 2.0).abs() < 1e-12);
    }
}
