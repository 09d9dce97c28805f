//! The axisymmetric ring element: a bilinear quadrilateral in the (r, z)
//! half-plane swept around the z axis, for bodies of revolution under
//! axisymmetric load (a sphere or punch pressed into a thick specimen, see
//! [`crate::rigs::bulk`]).
//!
//! Why a second element beside the tetrahedron: a constant-strain
//! tetrahedron locks when the tissue is nearly incompressible (κ/μ = 1000
//! leaves it several times too stiff under a sphere), and a 3-D mesh fine
//! enough under the contact would cost millions of unknowns. The ring uses
//! the mean-dilatation (Q1/P0) formulation of Nagtegaal, Parks & Rice
//! (1974) and Simo, Taylor & Pister (1985, Comput. Methods Appl. Mech. Eng.
//! 51:177, § 4): the isochoric energy `ψ(Ī1)` of [`Demiray3d`] at 2×2 Gauss
//! points, the volume term `(κ/2)(ln J̄)²` once per element with `J̄` the
//! element's mean volume ratio, so the element does not lock.
//!
//! Nodes are engine nodes `[r, z, y]`: the element reads `r` and `z` and
//! leaves `y` (the out-of-plane coordinate) to the rig, which holds it.
//! With `F` in the (r, z, θ) frame,
//! `F = [[∂r/∂R, ∂r/∂Z, 0], [∂z/∂R, ∂z/∂Z, 0], [0, 0, r/R]]`, and the
//! element energy is `2π [Σ_g c_g ψ(F_g) + V̂ (κ/2)(ln J̄)²]` with
//! `c_g = w_g R_g det J0_g`, `V̂ = Σ_g c_g` and `J̄ = Σ_g c_g J_g / V̂`.
//! Gradient and Hessian are exact (the law's tangent and
//! `∂²J/∂F²`), checked against finite differences in the tests.

use super::*;
use crate::engine::solver::{EngineError, ForceField, HessianSink};
use crate::math::V3;

/// The five non-zero entries of an axisymmetric `F`, as indices into `F`
/// flattened row-major: `F00 F01 F10 F11 F22`.
const ENTRIES: [usize; 5] = [0, 1, 3, 4, 8];

/// Precomputed reference data of one Gauss point.
#[derive(Debug, Clone, Copy)]
struct Gauss {
    /// Shape functions.
    n: [f64; 4],
    /// `∂N_a/∂R`, `∂N_a/∂Z`.
    dn: [[f64; 2]; 4],
    /// Reference radius `R_g`.
    radius: f64,
    /// `w_g R_g det J0_g` (the 2π is applied to the element's total).
    c: f64,
}

/// One axisymmetric bilinear ring.
#[derive(Debug, Clone, Copy)]
pub struct RingElement {
    /// Index in its mesh, reported in errors.
    pub index: usize,
    /// Corners, counter-clockwise in the (R, Z) half-plane.
    pub nodes: [usize; 4],
    gauss: [Gauss; 4],
    /// `Σ_g c_g`: the reference volume over 2π.
    volume: f64,
}

/// The ring's `B`: `∂F_e/∂x_{a,i}` for the five entries `e` of
/// [`ENTRIES`], node `a`, coordinate `i ∈ {r, z}`.
type Bmat = [[[f64; 2]; 4]; 5];

impl RingElement {
    /// Builds the ring from its reference corners `(R, Z)` (counter-clockwise,
    /// `R ≥ 0`). Rejects a ring whose Jacobian is not positive at every
    /// Gauss point (clockwise, degenerate or non-convex corners) and one whose
    /// Gauss points lie on the axis.
    pub fn new(index: usize, nodes: [usize; 4], x: [[f64; 2]; 4]) -> Result<Self, EngineError> {
        const XI: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let q = 1.0 / 3f64.sqrt();
        let mut gauss = [Gauss { n: [0.0; 4], dn: [[0.0; 2]; 4], radius: 0.0, c: 0.0 }; 4];
        for (g, pt) in gauss.iter_mut().zip(XI) {
            let (xi, eta) = (q * pt[0], q * pt[1]);
            let mut n = [0.0; 4];
            let mut dxi = [[0.0; 2]; 4];
            for (a, c) in XI.iter().enumerate() {
                n[a] = 0.25 * (1.0 + c[0] * xi) * (1.0 + c[1] * eta);
                dxi[a] = [0.25 * c[0] * (1.0 + c[1] * eta), 0.25 * c[1] * (1.0 + c[0] * xi)];
            }
            // J0[i][k] = ∂X_i/∂ξ_k.
            let mut j0 = [[0.0; 2]; 2];
            for a in 0..4 {
                for i in 0..2 {
                    for k in 0..2 {
                        j0[i][k] += x[a][i] * dxi[a][k];
                    }
                }
            }
            let det = j0[0][0] * j0[1][1] - j0[0][1] * j0[1][0];
            let radius: f64 = (0..4).map(|a| n[a] * x[a][0]).sum();
            if !(det > 0.0 && det.is_finite()) {
                return Err(EngineError::Element(format!(
                    "ring element {index} (nodes {nodes:?}) has a non-positive reference Jacobian {det:e}: corners must be counter-clockwise in (r, z) and convex"
                )));
            }
            if radius.is_nan() || radius <= 0.0 {
                return Err(EngineError::Element(format!(
                    "ring element {index} (nodes {nodes:?}) has a Gauss point at radius {radius:e}: rings need r ≥ 0 and width"
                )));
            }
            // ∂N/∂X = J0⁻ᵀ ∂N/∂ξ.
            let inv = [[j0[1][1] / det, -j0[0][1] / det], [-j0[1][0] / det, j0[0][0] / det]];
            let mut dn = [[0.0; 2]; 4];
            for a in 0..4 {
                for i in 0..2 {
                    dn[a][i] = dxi[a][0] * inv[0][i] + dxi[a][1] * inv[1][i];
                }
            }
            *g = Gauss { n, dn, radius, c: det * radius };
        }
        let volume = gauss.iter().map(|g| g.c).sum();
        Ok(Self { index, nodes, gauss, volume })
    }

    /// Reference volume of the ring (mm³), `2π Σ_g c_g`.
    pub fn reference_volume(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.volume
    }

    /// `F` at Gauss point `g` and its `B`.
    fn kinematics(&self, g: &Gauss, x: &[V3]) -> (Mat3, Bmat) {
        let mut f = [[0.0; 3]; 3];
        let mut r = 0.0;
        let mut b: Bmat = [[[0.0; 2]; 4]; 5];
        for (a, &node) in self.nodes.iter().enumerate() {
            let p = x[node];
            let d = g.dn[a];
            f[0][0] += p[0] * d[0];
            f[0][1] += p[0] * d[1];
            f[1][0] += p[1] * d[0];
            f[1][1] += p[1] * d[1];
            r += p[0] * g.n[a];
            b[0][a][0] = d[0];
            b[1][a][0] = d[1];
            b[2][a][1] = d[0];
            b[3][a][1] = d[1];
            b[4][a][0] = g.n[a] / g.radius;
        }
        f[2][2] = r / g.radius;
        (f, b)
    }

    fn law_error(&self, e: InteriorError) -> EngineError {
        EngineError::Element(format!("ring element {} (nodes {:?}): {e}", self.index, self.nodes))
    }

    /// Energy of the ring (N·mm) at positions `x`.
    pub fn energy(&self, law: &Demiray3d, x: &[V3]) -> Result<f64, EngineError> {
        let mut iso = 0.0;
        let mut jbar = 0.0;
        for g in &self.gauss {
            let (f, _) = self.kinematics(g, x);
            let j = f[2][2] * (f[0][0] * f[1][1] - f[0][1] * f[1][0]);
            let (psi, _, _) = law.isochoric_stress_and_tangent(&f).map_err(|e| self.law_error(e))?;
            iso += g.c * psi;
            jbar += g.c * j;
        }
        let jbar = jbar / self.volume;
        let ln = self.mean_ln_j(jbar)?;
        Ok(2.0 * std::f64::consts::PI * (iso + self.volume * 0.5 * law.bulk() * ln * ln))
    }

    fn mean_ln_j(&self, jbar: f64) -> Result<f64, EngineError> {
        if jbar > 0.0 && jbar.is_finite() {
            Ok(jbar.ln())
        } else {
            Err(EngineError::Element(format!(
                "ring element {} (nodes {:?}) is inverted or collapsed: mean volume ratio {jbar:e}",
                self.index, self.nodes
            )))
        }
    }

    /// Energy, gradient (`grad[a][i] = ∂E/∂x_{a,i}`, `i` over r and z; the
    /// `y` entries are left at zero) and, if given, the 12×12 Hessian in the
    /// engine's node-major layout.
    pub fn evaluate(
        &self,
        law: &Demiray3d,
        x: &[V3],
        grad: &mut [V3; 4],
        hess: Option<&mut [[f64; 12]; 12]>,
    ) -> Result<f64, EngineError> {
        let two_pi = 2.0 * std::f64::consts::PI;
        *grad = [[0.0; 3]; 4];
        // Element dofs in order (a, i): 8 of them.
        let mut g8 = [0.0; 8];
        let mut h8 = [[0.0; 8]; 8];
        let mut dj8 = [0.0; 8];
        let mut d2j = [[0.0; 8]; 8];
        let mut iso = 0.0;
        let mut jbar = 0.0;
        for g in &self.gauss {
            let (f, b) = self.kinematics(g, x);
            let (psi, p, t) = law.isochoric_stress_and_tangent(&f).map_err(|e| self.law_error(e))?;
            let (f00, f01, f10, f11, f22) = (f[0][0], f[0][1], f[1][0], f[1][1], f[2][2]);
            let det2 = f00 * f11 - f01 * f10;
            let j = f22 * det2;
            iso += g.c * psi;
            jbar += g.c * j;
            let p5: [f64; 5] = ENTRIES.map(|e| p[e / 3][e % 3]);
            let dj5 = [f22 * f11, -f22 * f10, -f22 * f01, f22 * f00, det2];
            // B as 5×8.
            let mut b58 = [[0.0; 8]; 5];
            for (e, row) in b58.iter_mut().enumerate() {
                for a in 0..4 {
                    row[2 * a] = b[e][a][0];
                    row[2 * a + 1] = b[e][a][1];
                }
            }
            for k in 0..8 {
                let mut s = 0.0;
                let mut sj = 0.0;
                for e in 0..5 {
                    s += b58[e][k] * p5[e];
                    sj += b58[e][k] * dj5[e];
                }
                g8[k] += g.c * s;
                dj8[k] += g.c * sj;
            }
            if hess.is_some() {
                // A restricted to the five entries, and ∂²J/∂F² on them.
                let a5: [[f64; 5]; 5] = ENTRIES.map(|e1| ENTRIES.map(|e2| t[e1][e2]));
                let mut j55 = [[0.0; 5]; 5];
                let mut put = |i: usize, k: usize, v: f64| {
                    j55[i][k] = v;
                    j55[k][i] = v;
                };
                put(0, 3, f22);
                put(1, 2, -f22);
                put(0, 4, f11);
                put(3, 4, f00);
                put(1, 4, -f10);
                put(2, 4, -f01);
                // (A B) and (∂²J B), 5×8.
                let mut ab = [[0.0; 8]; 5];
                let mut jb = [[0.0; 8]; 5];
                for e in 0..5 {
                    for k in 0..8 {
                        let (mut s, mut sj) = (0.0, 0.0);
                        for e2 in 0..5 {
                            s += a5[e][e2] * b58[e2][k];
                            sj += j55[e][e2] * b58[e2][k];
                        }
                        ab[e][k] = s;
                        jb[e][k] = sj;
                    }
                }
                for k in 0..8 {
                    for l in 0..8 {
                        let (mut s, mut sj) = (0.0, 0.0);
                        for e in 0..5 {
                            s += b58[e][k] * ab[e][l];
                            sj += b58[e][k] * jb[e][l];
                        }
                        h8[k][l] += g.c * s;
                        d2j[k][l] += g.c * sj;
                    }
                }
            }
        }
        let v = self.volume;
        let jbar = jbar / v;
        let ln = self.mean_ln_j(jbar)?;
        let kappa = law.bulk();
        // U = V̂ κ/2 ln²J̄, J̄ = Σ c J / V̂: ∂U = κ ln J̄ / J̄ Σ c ∂J,
        // ∂²U = κ (1 − ln J̄)/(V̂ J̄²) (Σ c ∂J)⊗(Σ c ∂J) + κ ln J̄ / J̄ Σ c ∂²J.
        let s1 = kappa * ln / jbar;
        for k in 0..8 {
            g8[k] += s1 * dj8[k];
        }
        for (a, ga) in grad.iter_mut().enumerate() {
            ga[0] = two_pi * g8[2 * a];
            ga[1] = two_pi * g8[2 * a + 1];
        }
        if let Some(h) = hess {
            let s2 = kappa * (1.0 - ln) / (v * jbar * jbar);
            *h = [[0.0; 12]; 12];
            for k in 0..8 {
                for l in 0..8 {
                    let val = h8[k][l] + s2 * dj8[k] * dj8[l] + s1 * d2j[k][l];
                    h[3 * (k / 2) + k % 2][3 * (l / 2) + l % 2] = two_pi * val;
                }
            }
        }
        Ok(two_pi * (iso + v * 0.5 * kappa * ln * ln))
    }
}

/// Rings of one law as a force field of the engine.
pub struct RingInterior {
    pub law: Demiray3d,
    pub elements: Vec<RingElement>,
    /// Per-element gradients of the parallel pass.
    scratch: std::sync::Mutex<Vec<[V3; 4]>>,
}

impl RingInterior {
    /// Rings on `quads` (corner indices into `reference`, counter-clockwise
    /// in (r, z); `reference[n] = [R, Z]`).
    pub fn new(law: Demiray3d, reference: &[[f64; 2]], quads: &[[usize; 4]]) -> Result<Self, EngineError> {
        let elements = quads
            .iter()
            .enumerate()
            .map(|(i, q)| {
                if let Some(&bad) = q.iter().find(|&&n| n >= reference.len()) {
                    return Err(EngineError::Invalid(format!(
                        "ring element {i} refers to node {bad} of {}",
                        reference.len()
                    )));
                }
                RingElement::new(i, *q, q.map(|n| reference[n]))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { law, elements, scratch: Default::default() })
    }
}

impl ForceField for RingInterior {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.elements.iter().map(|e| e.nodes.to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        crate::engine::solver::parallel_energy(&self.elements, |e| e.energy(&self.law, x))
    }

    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        crate::engine::solver::assemble_elements(
            &self.elements,
            |e| e.nodes,
            |e, g, h| e.evaluate(&self.law, x, g, h),
            &self.scratch,
            grad,
            hess,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> Demiray3d {
        Demiray3d::new(1.0e-3, 0.7, 0.4).unwrap()
    }

    /// A distorted ring away from the axis and one touching it, deformed.
    fn cases() -> Vec<([[f64; 2]; 4], Vec<V3>)> {
        let off = [[1.0, -0.5], [1.6, -0.45], [1.7, 0.1], [0.95, 0.05]];
        let axis = [[0.0, -0.3], [0.4, -0.3], [0.45, 0.0], [0.0, 0.02]];
        let deform = |x: [[f64; 2]; 4]| -> Vec<V3> {
            x.iter()
                .enumerate()
                .map(|(a, p)| {
                    let s = 0.03 * (a as f64 + 1.0);
                    [p[0] * (1.0 + 0.08) + s * p[1], p[1] * 0.85 - 0.4 * s, 0.0]
                })
                .collect()
        };
        vec![(off, deform(off)), (axis, deform(axis))]
    }

    #[test]
    fn the_gradient_and_hessian_match_finite_differences() {
        let law = law();
        for (reference, x) in cases() {
            let e = RingElement::new(0, [0, 1, 2, 3], reference).unwrap();
            let mut g = [[0.0; 3]; 4];
            let mut h = [[0.0; 12]; 12];
            let w = e.evaluate(&law, &x, &mut g, Some(&mut h)).unwrap();
            assert!((w - e.energy(&law, &x).unwrap()).abs() <= 1e-14 * w.abs().max(1e-12));
            let step = 1e-6;
            for a in 0..4 {
                for i in 0..2 {
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[a][i] += step;
                    xm[a][i] -= step;
                    let fd = (e.energy(&law, &xp).unwrap() - e.energy(&law, &xm).unwrap()) / (2.0 * step);
                    let scale = g.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
                    assert!((fd - g[a][i]).abs() < 1e-6 * scale, "grad {a},{i}: {fd} vs {}", g[a][i]);
                    let (mut gp, mut gm) = ([[0.0; 3]; 4], [[0.0; 3]; 4]);
                    e.evaluate(&law, &xp, &mut gp, None).unwrap();
                    e.evaluate(&law, &xm, &mut gm, None).unwrap();
                    let hscale = h.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
                    for b in 0..4 {
                        for k in 0..2 {
                            let fd = (gp[b][k] - gm[b][k]) / (2.0 * step);
                            let an = h[3 * b + k][3 * a + i];
                            assert!((fd - an).abs() < 1e-6 * hscale, "hess {b},{k} / {a},{i}: {fd} vs {an}");
                        }
                    }
                }
            }
        }
    }

    /// A rigid translation along the axis and the reference state store no
    /// energy; a uniform radial stretch λ gives the exact homogeneous energy
    /// (`F = diag(λ, 1, λ)`) times the ring's volume.
    #[test]
    fn homogeneous_states_give_the_exact_energy() {
        let law = law();
        let reference = [[0.5, -1.0], [1.5, -1.0], [1.5, 0.0], [0.5, 0.0]];
        let e = RingElement::new(0, [0, 1, 2, 3], reference).unwrap();
        let shift: Vec<V3> = reference.iter().map(|p| [p[0], p[1] + 0.3, 0.0]).collect();
        assert!(e.energy(&law, &shift).unwrap().abs() < 1e-15);
        let lambda = 1.1;
        let stretched: Vec<V3> = reference.iter().map(|p| [lambda * p[0], p[1], 0.0]).collect();
        let f = [[lambda, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, lambda]];
        let exact = law.energy_density(&f).unwrap() * std::f64::consts::PI * (1.5f64.powi(2) - 0.5f64.powi(2));
        let got = e.energy(&law, &stretched).unwrap();
        assert!((got / exact - 1.0).abs() < 1e-12, "{got} vs {exact}");
        assert!((e.reference_volume() - std::f64::consts::PI * 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_clockwise_ring_is_refused_with_its_index() {
        let err = RingElement::new(7, [0, 1, 2, 3], [[0.5, 0.0], [1.5, 0.0], [1.5, -1.0], [0.5, -1.0]]).unwrap_err();
        assert!(err.to_string().contains("ring element 7"), "{err}");
    }
}
