//! The enclosed-volume constraint: an incompressible liquid inside a closed
//! membrane (the liquid-filled capsule of seed 001, Section III, after
//! Lardner & Pujara; the spleen's capsule around its pulp).
//!
//! This module owns the exact volume of a closed triangle mesh, its gradient
//! and Hessian, and the force field that holds the volume at its target with
//! the internal pressure as the Lagrange multiplier.
//!
//! # Volume
//! For a closed, consistently outward-oriented mesh the divergence theorem
//! gives the enclosed volume exactly as a sum of signed tetrahedra on an
//! arbitrary point `c`: `V = (1/6) Σ_t y_a·(y_b × y_c)`, `y = x − c`
//! (independent of `c`; `c` is the reference centroid, which keeps the terms
//! small). Per triangle `∂V/∂x_a = (y_b × y_c)/6` (cyclic) and
//! `∂²V/∂x_a∂x_b = −[y_c]_×/6`, `∂²V/∂x_a∂x_c = [y_b]_×/6`, diagonal blocks
//! zero (`[v]_×w = v × w`). Both are checked against finite differences.
//!
//! # Constraint
//! The constrained equilibrium `min E(x)` subject to `V(x) = V0` has the
//! Lagrangian `E(x) − p (V(x) − V0)`: the multiplier `p` is the internal
//! (gauge) pressure and `−p ∂V/∂x` is the pressure load on the nodes. The
//! field [`EnclosedVolume`] is that term at the pressure it currently holds.
//! Its Hessian `−p ∂²V/∂x²` couples only the three nodes of a triangle, so
//! the sparse pattern of the engine is unchanged (an exact penalty
//! `k/2 (V − V0)²` would add the dense rank-one term `k ∇V ∇Vᵀ`, which the
//! sparse Cholesky of [`super::solver`] cannot hold).
//! [`equilibrate_at_volume`] finds the `p` that makes the equilibrium hold
//! `V0`: a secant iteration on `g(p) = V(x*(p)) − V0` around the Newton solve
//! of [`super::solver::TissueSystem::equilibrate`], each solve warm-started from
//! the last. For time stepping (the spleen) [`EnclosedVolume::relax_pressure`]
//! updates the pressure once per step, `p ← p + K (V0 − V)/V0`, a liquid of
//! bulk modulus `K` with the pressure lagged by one step.

use super::mesh::TriMesh;
use super::solver::{EngineError, ForceField, HessianSink, NewtonOptions, SolveReport, TissueSystem};
use crate::math::{cross, dot, sub, V3};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Why a mesh cannot enclose a volume.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VolumeError {
    #[error("the surface is not closed: edge ({0}, {1}) belongs to {2} triangle(s) in that direction and {3} in the other (a closed, consistently oriented surface has exactly one each)")]
    NotClosed(usize, usize, usize, usize),
    #[error(
        "the surface encloses a non-positive volume {0:e} at its reference positions (inward-oriented triangles?)"
    )]
    NotOutward(f64),
    #[error("triangle {0} refers to node {1} but the mesh has {2} vertices")]
    BadNode(usize, usize, usize),
    #[error("target volume {0} must be positive and finite")]
    BadTarget(f64),
}

impl From<VolumeError> for EngineError {
    fn from(e: VolumeError) -> Self {
        EngineError::Invalid(e.to_string())
    }
}

/// A number shared between clones (the copy boxed into a [`TissueSystem`] and
/// the caller's handle): the pressure and the target volume.
#[derive(Debug, Clone, Default)]
struct Shared(Arc<AtomicU64>);

impl Shared {
    fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }
    fn set(&self, p: f64) {
        self.0.store(p.to_bits(), Ordering::Relaxed)
    }
}

/// Liquid of fixed volume inside a closed triangle surface, as the force
/// field `−p (V(x) − V0)`. Clones share the pressure and the target: box
/// one into the [`TissueSystem`] and keep the other to read and set them.
#[derive(Debug, Clone)]
pub struct EnclosedVolume {
    triangles: Vec<[usize; 3]>,
    centre: V3,
    target: Shared,
    pressure: Shared,
}

impl EnclosedVolume {
    /// The volume enclosed by `mesh`, held at its reference value (the
    /// vertices of `mesh`). Checks that the surface is closed and outward.
    pub fn new(mesh: &TriMesh) -> Result<Self, VolumeError> {
        check_closed(mesh)?;
        let n = mesh.vertices.len() as f64;
        let mut centre = [0.0; 3];
        for v in &mesh.vertices {
            for i in 0..3 {
                centre[i] += v[i] / n;
            }
        }
        let field =
            Self { triangles: mesh.triangles.clone(), centre, target: Shared::default(), pressure: Shared::default() };
        let v0 = field.volume(&mesh.vertices);
        if v0.is_nan() || v0 <= 0.0 {
            return Err(VolumeError::NotOutward(v0));
        }
        field.target.set(v0);
        Ok(field)
    }

    /// Holds a different volume (e.g. a pre-inflated capsule, `V0 λs³`).
    pub fn with_target(self, target: f64) -> Result<Self, VolumeError> {
        self.set_target(target)?;
        Ok(self)
    }

    /// Changes the volume held (for this field and its clones).
    pub fn set_target(&self, target: f64) -> Result<(), VolumeError> {
        if !(target > 0.0 && target.is_finite()) {
            return Err(VolumeError::BadTarget(target));
        }
        self.target.set(target);
        Ok(())
    }

    pub fn target(&self) -> f64 {
        self.target.get()
    }

    /// The internal pressure (N/mm² in engine units), the Lagrange multiplier.
    pub fn pressure(&self) -> f64 {
        self.pressure.get()
    }

    pub fn set_pressure(&self, p: f64) {
        self.pressure.set(p)
    }

    /// The exact enclosed volume at positions `x`.
    pub fn volume(&self, x: &[V3]) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|n| sub(x[n], self.centre));
                dot(a, cross(b, c))
            })
            .sum::<f64>()
            / 6.0
    }

    /// `∂V/∂x` at every node.
    pub fn volume_gradient(&self, x: &[V3]) -> Vec<V3> {
        let mut g = vec![[0.0; 3]; x.len()];
        for t in &self.triangles {
            let y = t.map(|n| sub(x[n], self.centre));
            for k in 0..3 {
                let c = cross(y[(k + 1) % 3], y[(k + 2) % 3]);
                for i in 0..3 {
                    g[t[k]][i] += c[i] / 6.0;
                }
            }
        }
        g
    }

    /// The 9×9 Hessian of one triangle's volume term, row-major, node-major
    /// (`[3a + i][3b + j]`).
    fn triangle_hessian(&self, x: &[V3], t: &[usize; 3]) -> [f64; 81] {
        let y = t.map(|n| sub(x[n], self.centre));
        let mut h = [0.0; 81];
        for a in 0..3 {
            // Block (a, a+1) = −[y_{a+2}]×/6, block (a, a+2) = [y_{a+1}]×/6.
            for (b, v, s) in [((a + 1) % 3, y[(a + 2) % 3], -1.0), ((a + 2) % 3, y[(a + 1) % 3], 1.0)] {
                let skew = [[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]];
                for i in 0..3 {
                    for j in 0..3 {
                        h[(3 * a + i) * 9 + 3 * b + j] = s * skew[i][j] / 6.0;
                    }
                }
            }
        }
        h
    }

    /// One lagged pressure update for time stepping: a liquid of bulk
    /// modulus `bulk` (same units as the pressure) answers a relative volume
    /// change with `ΔP = −K ΔV/V0`. Returns the new pressure.
    pub fn relax_pressure(&self, x: &[V3], bulk: f64) -> f64 {
        let v0 = self.target();
        let p = self.pressure() + bulk * (v0 - self.volume(x)) / v0;
        self.set_pressure(p);
        p
    }
}

/// Every directed edge of a closed, consistently oriented surface appears
/// once, and its reverse once.
fn check_closed(mesh: &TriMesh) -> Result<(), VolumeError> {
    let n = mesh.vertices.len();
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
    for (i, t) in mesh.triangles.iter().enumerate() {
        for &v in t {
            if v >= n {
                return Err(VolumeError::BadNode(i, v, n));
            }
        }
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &count) in &edges {
        let back = edges.get(&(b, a)).copied().unwrap_or(0);
        if count != 1 || back != 1 {
            return Err(VolumeError::NotClosed(a, b, count, back));
        }
    }
    Ok(())
}

impl ForceField for EnclosedVolume {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.triangles.iter().map(|t| t.to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(-self.pressure() * (self.volume(x) - self.target()))
    }

    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let p = self.pressure();
        let g = self.volume_gradient(x);
        for (gn, vn) in grad.iter_mut().zip(&g) {
            for i in 0..3 {
                gn[i] -= p * vn[i];
            }
        }
        if let Some(h) = hess {
            for (s, t) in self.triangles.iter().enumerate() {
                let mut block = self.triangle_hessian(x, t);
                block.iter_mut().for_each(|v| *v *= -p);
                h.add_stencil(s, &block);
            }
        }
        self.energy(x)
    }
}

/// Result of [`equilibrate_at_volume`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumeSolve {
    /// The Newton solve at the final pressure.
    pub report: SolveReport,
    /// Internal pressure found (the multiplier).
    pub pressure: f64,
    /// `|V − V0|/V0` at the end.
    pub volume_error: f64,
    /// Pressure iterations (each one Newton solve).
    pub pressure_iterations: usize,
}

/// Constrained equilibrium: Newton solves of `system` (which must contain a
/// clone of `volume`) at trial pressures, secant iteration on the pressure
/// until `|V − V0|/V0 < volume_tol`. `dp` is the first pressure increment
/// (of the order of the expected pressure change; the secant takes over from
/// the second iterate). `x` is the start and receives the solution. The
/// volume tolerance must be compatible with the Newton force tolerance (the
/// volume of a solve is only as exact as its equilibrium); a secant that
/// stalls before reaching it is reported as not converged.
pub fn equilibrate_at_volume(
    system: &mut TissueSystem,
    volume: &EnclosedVolume,
    x: &mut [V3],
    opts: NewtonOptions,
    dp: f64,
    volume_tol: f64,
) -> Result<VolumeSolve, EngineError> {
    const MAX_PRESSURE_ITERATIONS: usize = 40;
    let v0 = volume.target();
    let mut p0 = volume.pressure();
    let mut report = system.equilibrate(x, opts)?;
    let mut g0 = (volume.volume(x) - v0) / v0;
    if g0.abs() < volume_tol {
        return Ok(VolumeSolve { report, pressure: p0, volume_error: g0.abs(), pressure_iterations: 0 });
    }
    // More pressure, more volume: step in the direction that closes the gap.
    let mut p1 = p0 - dp.abs() * g0.signum();
    for it in 1..=MAX_PRESSURE_ITERATIONS {
        volume.set_pressure(p1);
        report = system.equilibrate(x, opts)?;
        let g1 = (volume.volume(x) - v0) / v0;
        if g1.abs() < volume_tol {
            return Ok(VolumeSolve { report, pressure: p1, volume_error: g1.abs(), pressure_iterations: it });
        }
        if p1 == p0 {
            // The secant has stalled at the resolution of the Newton solves:
            // the volume tolerance is tighter than their force tolerance allows.
            break;
        }
        let slope = (g1 - g0) / (p1 - p0);
        let next = if slope > 0.0 && slope.is_finite() { p1 - g1 / slope } else { p1 - dp.abs() * g1.signum() };
        // Bound the step: the equilibrium at a far pressure may not exist.
        let limit = 4.0 * (p1 - p0).abs().max(dp.abs());
        (p0, g0) = (p1, g1);
        p1 = p1 + (next - p1).clamp(-limit, limit);
    }
    Err(EngineError::NoConvergence { iterations: MAX_PRESSURE_ITERATIONS, residual: g0.abs(), tolerance: volume_tol })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A regular octahedron of circumradius `r`, outward oriented.
    fn octahedron(r: f64) -> TriMesh {
        let vertices =
            vec![[r, 0.0, 0.0], [-r, 0.0, 0.0], [0.0, r, 0.0], [0.0, -r, 0.0], [0.0, 0.0, r], [0.0, 0.0, -r]];
        let triangles = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
        TriMesh { vertices, triangles }
    }

    fn perturbed(x: &[V3]) -> Vec<V3> {
        x.iter()
            .enumerate()
            .map(|(n, p)| {
                let s = n as f64;
                [p[0] + 0.13 * (1.7 * s).sin(), p[1] + 0.07 * (2.3 * s).cos(), p[2] - 0.11 * (0.9 * s).sin() + 3.0]
            })
            .collect()
    }

    #[test]
    fn octahedron_volume_is_exact_and_origin_free() {
        let m = octahedron(2.0);
        let v = EnclosedVolume::new(&m).unwrap();
        // (4/3) r³ for the regular octahedron.
        assert!((v.target() - 4.0 / 3.0 * 8.0).abs() < 1e-12);
        let shifted: Vec<V3> = m.vertices.iter().map(|p| [p[0] + 5.0, p[1] - 7.0, p[2] + 1.0]).collect();
        assert!((v.volume(&shifted) - v.target()).abs() < 1e-11);
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let m = octahedron(1.5);
        let field = EnclosedVolume::new(&m).unwrap();
        field.set_pressure(0.7);
        let x = perturbed(&m.vertices);
        let g = field.volume_gradient(&x);
        let h = 1e-6;
        let fd = crate::testing::central_gradient(&x, h, |y| field.volume(y));
        for (n, i) in (0..x.len()).flat_map(|n| (0..3).map(move |i| (n, i))) {
            assert!((fd[n][i] - g[n][i]).abs() < 1e-8, "∂V/∂x[{n}][{i}]: {} vs {}", fd[n][i], g[n][i]);
        }
        // Triangle Hessian against differences of the analytic gradient of
        // that triangle's term alone.
        for t in &m.triangles {
            let hess = field.triangle_hessian(&x, t);
            let tri_grad = |x: &[V3]| -> [f64; 9] {
                let y = t.map(|n| sub(x[n], field.centre));
                let mut out = [0.0; 9];
                for k in 0..3 {
                    let c = cross(y[(k + 1) % 3], y[(k + 2) % 3]);
                    for i in 0..3 {
                        out[3 * k + i] = c[i] / 6.0;
                    }
                }
                out
            };
            for b in 0..3 {
                for j in 0..3 {
                    let (xp, xm) = crate::testing::nudged(&x, t[b], j, h);
                    let (gp, gm) = (tri_grad(&xp), tri_grad(&xm));
                    for r in 0..9 {
                        let fd = (gp[r] - gm[r]) / (2.0 * h);
                        let an = hess[r * 9 + 3 * b + j];
                        assert!((fd - an).abs() < 1e-8, "H[{r}][{}]: {fd} vs {an}", 3 * b + j);
                    }
                }
            }
        }
        // The force field's gradient is −p ∂V/∂x.
        let mut grad = vec![[0.0; 3]; x.len()];
        let e = field.accumulate(&x, &mut grad, None).unwrap();
        assert!((e + 0.7 * (field.volume(&x) - field.target())).abs() < 1e-12);
        assert!((grad[3][1] + 0.7 * g[3][1]).abs() < 1e-14);
    }

    #[test]
    fn open_or_inverted_surfaces_are_rejected() {
        let mut m = octahedron(1.0);
        m.triangles.pop();
        let e = EnclosedVolume::new(&m).unwrap_err();
        assert!(matches!(e, VolumeError::NotClosed(..)), "{e}");
        assert!(e.to_string().contains("not closed"));
        let mut inv = octahedron(1.0);
        inv.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        assert!(matches!(EnclosedVolume::new(&inv), Err(VolumeError::NotOutward(_))));
        let mut bad = octahedron(1.0);
        bad.triangles[0][0] = 17;
        assert!(matches!(EnclosedVolume::new(&bad), Err(VolumeError::BadNode(0, 17, 6))));
        assert!(EnclosedVolume::new(&octahedron(1.0)).unwrap().with_target(-1.0).is_err());
    }

    #[test]
    fn clones_share_the_pressure_and_relaxation_restores_volume_change() {
        let m = octahedron(1.0);
        let a = EnclosedVolume::new(&m).unwrap();
        let b = a.clone();
        a.set_pressure(2.5);
        assert_eq!(b.pressure(), 2.5);
        let squeezed: Vec<V3> = m.vertices.iter().map(|p| [p[0], p[1], 0.9 * p[2]]).collect();
        // 10 % less volume at bulk modulus 100: +10 on the pressure.
        let p = b.relax_pressure(&squeezed, 100.0);
        assert!((p - 12.5).abs() < 1e-9, "{p}");
    }
}
