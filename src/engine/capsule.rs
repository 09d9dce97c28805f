//! The capsule force field: the organ's surface triangles as membrane finite
//! elements driven by the law objects of [`crate::mechanics::material`].
//!
//! Each triangle is a constant-strain membrane element. With reference edge
//! matrix `Dm` (2×2, in the triangle's own plane) and current edges
//! `Ds = [x1 − x0, x2 − x0]` (3×2), the deformation gradient is
//! `F = Ds Dm⁻¹` (3×2), `C = FᵀF` (2×2) and the element energy is
//! `A0 · W(C)`, the exact law with no linearisation. Gradient and Hessian
//! follow by the chain rule from the law's tensor form
//! ([`MembraneLaw::tensor`]): with `c = (C11, C22, C12)`,
//! `∂W/∂F0 = 2 g0 F0 + g2 F1`, `∂W/∂F1 = 2 g1 F1 + g2 F0`, and
//! `∂²W/∂F² = Σ H_ij b_i b_jᵀ + S ⊗ I` where `b0 = (2F0, 0)`, `b1 = (0, 2F1)`,
//! `b2 = (F1, F0)` and `S = [[2g0, g2], [g2, 2g1]]` is the second
//! Piola–Kirchhoff tension. Both are checked against finite differences.

use super::mesh::TriMesh;
use super::solver::{EngineError, ForceField, HessianSink};
use crate::math::{cross, dot, norm, scale, sub, V3};
use crate::mechanics::material::{MaterialError, MembraneLaw};

/// Precomputed reference data of one membrane triangle.
#[derive(Debug, Clone, Copy)]
pub struct MembraneElement {
    pub nodes: [usize; 3],
    /// `∂F_a/∂x_n` weights: `F_a = Σ_n x_n d[n][a]`.
    d: [[f64; 2]; 3],
    /// Reference area.
    pub area: f64,
}

/// Why an element could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ElementError {
    #[error("triangle {index} (nodes {nodes:?}) is degenerate: reference area {area:e}")]
    Degenerate { index: usize, nodes: [usize; 3], area: f64 },
}

impl MembraneElement {
    /// Builds the element from its reference (stress-free) node positions.
    pub fn new(index: usize, nodes: [usize; 3], x: [V3; 3]) -> Result<Self, ElementError> {
        let e1 = sub(x[1], x[0]);
        let e2 = sub(x[2], x[0]);
        let n = cross(e1, e2);
        let area = 0.5 * norm(n);
        let l1 = norm(e1);
        if area <= 1e-14 * l1 * l1 || !area.is_finite() {
            return Err(ElementError::Degenerate { index, nodes, area });
        }
        let t1 = scale(e1, 1.0 / l1);
        let t2 = scale(cross(n, e1), 1.0 / (2.0 * area * l1));
        // Dm columns are the reference edges in the (t1, t2) frame.
        let dm = [[dot(e1, t1), dot(e2, t1)], [dot(e1, t2), dot(e2, t2)]];
        let det = dm[0][0] * dm[1][1] - dm[0][1] * dm[1][0];
        let inv = [[dm[1][1] / det, -dm[0][1] / det], [-dm[1][0] / det, dm[0][0] / det]];
        // F_a = e1 inv[0][a] + e2 inv[1][a] with e_k = x_k − x_0.
        let d = [[-(inv[0][0] + inv[1][0]), -(inv[0][1] + inv[1][1])], inv[0], inv[1]];
        Ok(Self { nodes, d, area })
    }

    fn deformation(&self, x: &[V3]) -> [V3; 2] {
        let mut f = [[0.0; 3]; 2];
        for (n, &node) in self.nodes.iter().enumerate() {
            for (a, fa) in f.iter_mut().enumerate() {
                for i in 0..3 {
                    fa[i] += x[node][i] * self.d[n][a];
                }
            }
        }
        f
    }

    /// Energy of the element at current positions `x` (all nodes of the mesh).
    pub fn energy<L: MembraneLaw + ?Sized>(&self, law: &L, x: &[V3]) -> Result<f64, MaterialError> {
        let f = self.deformation(x);
        Ok(self.area * law.tensor([dot(f[0], f[0]), dot(f[1], f[1]), dot(f[0], f[1])])?.w)
    }

    /// Energy, gradient (per node) and, if `hess` is given, the 9×9 Hessian
    /// (node-major, `hess[3n + i][3m + j]`).
    pub fn evaluate<L: MembraneLaw + ?Sized>(
        &self,
        law: &L,
        x: &[V3],
        grad: &mut [V3; 3],
        hess: Option<&mut [[f64; 9]; 9]>,
    ) -> Result<f64, MaterialError> {
        let f = self.deformation(x);
        let c = [dot(f[0], f[0]), dot(f[1], f[1]), dot(f[0], f[1])];
        let (w, g, r) = if hess.is_some() {
            let r = law.tensor(c)?;
            (r.w, r.grad, Some(r))
        } else {
            let (w, g) = law.tensor_gradient(c)?;
            (w, g, None)
        };
        let p = [
            [
                2.0 * g[0] * f[0][0] + g[2] * f[1][0],
                2.0 * g[0] * f[0][1] + g[2] * f[1][1],
                2.0 * g[0] * f[0][2] + g[2] * f[1][2],
            ],
            [
                2.0 * g[1] * f[1][0] + g[2] * f[0][0],
                2.0 * g[1] * f[1][1] + g[2] * f[0][1],
                2.0 * g[1] * f[1][2] + g[2] * f[0][2],
            ],
        ];
        for (gn, dn) in grad.iter_mut().zip(&self.d) {
            for i in 0..3 {
                gn[i] = self.area * (p[0][i] * dn[0] + p[1][i] * dn[1]);
            }
        }
        if let (Some(h), Some(r)) = (hess, r) {
            // b vectors in F-space (6 = F0 then F1).
            let mut b = [[0.0; 6]; 3];
            for i in 0..3 {
                b[0][i] = 2.0 * f[0][i];
                b[1][3 + i] = 2.0 * f[1][i];
                b[2][i] = f[1][i];
                b[2][3 + i] = f[0][i];
            }
            let s = [[2.0 * g[0], g[2]], [g[2], 2.0 * g[1]]];
            let mut hf = [[0.0; 6]; 6];
            for (r6, row) in hf.iter_mut().enumerate() {
                for (c6, v) in row.iter_mut().enumerate() {
                    let mut acc = 0.0;
                    for i in 0..3 {
                        for j in 0..3 {
                            acc += r.hess[i][j] * b[i][r6] * b[j][c6];
                        }
                    }
                    if r6 % 3 == c6 % 3 {
                        acc += s[r6 / 3][c6 / 3];
                    }
                    *v = acc;
                }
            }
            for n in 0..3 {
                for m in 0..3 {
                    for i in 0..3 {
                        for j in 0..3 {
                            let mut acc = 0.0;
                            for a in 0..2 {
                                for bb in 0..2 {
                                    acc += self.d[n][a] * self.d[m][bb] * hf[3 * a + i][3 * bb + j];
                                }
                            }
                            h[3 * n + i][3 * m + j] = self.area * acc;
                        }
                    }
                }
            }
        }
        Ok(self.area * w)
    }
}

/// The capsule as a force field: every surface triangle a membrane element.
pub struct Capsule<'l, L: MembraneLaw + ?Sized> {
    pub law: &'l L,
    pub elements: Vec<MembraneElement>,
    /// Per-element gradients of the parallel pass.
    scratch: std::sync::Mutex<Vec<[V3; 3]>>,
}

impl<'l, L: MembraneLaw + ?Sized> Capsule<'l, L> {
    /// Elements on `mesh`, whose vertices are the stress-free reference state.
    pub fn new(law: &'l L, mesh: &TriMesh) -> Result<Self, ElementError> {
        let elements = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| MembraneElement::new(i, *t, [mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]]))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { law, elements, scratch: Default::default() })
    }
}

impl<L: MembraneLaw + ?Sized> ForceField for Capsule<'_, L> {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.elements.iter().map(|e| e.nodes.to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        super::solver::parallel_energy(&self.elements, |e| Ok(e.energy(self.law, x)?))
    }

    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        super::solver::assemble_elements(
            &self.elements,
            |e| e.nodes,
            |e, g, h| Ok(e.evaluate(self.law, x, g, h)?),
            &self.scratch,
            grad,
            hess,
        )
    }
}

impl From<ElementError> for EngineError {
    fn from(e: ElementError) -> Self {
        EngineError::Element(e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::{FungDemiray, MooneyRivlin, NeoHookean};

    fn reference() -> [V3; 3] {
        [[0.1, -0.2, 0.05], [1.3, 0.1, -0.1], [0.4, 1.1, 0.2]]
    }

    fn deformed() -> Vec<V3> {
        vec![[0.0, -0.1, 0.3], [1.6, 0.3, -0.2], [0.2, 1.5, 0.6]]
    }

    #[test]
    fn rigid_motion_is_stress_free() {
        let x0 = reference();
        let e = MembraneElement::new(0, [0, 1, 2], x0).unwrap();
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        // Rotation about z by 0.7 plus a translation.
        let (c, s) = (0.7f64.cos(), 0.7f64.sin());
        let x: Vec<V3> =
            x0.iter().map(|p| [c * p[0] - s * p[1] + 3.0, s * p[0] + c * p[1] - 1.0, p[2] + 2.0]).collect();
        let mut g = [[0.0; 3]; 3];
        let w = e.evaluate(&law, &x, &mut g, None).unwrap();
        assert!(w.abs() < 1e-14);
        assert!(g.iter().flatten().all(|v| v.abs() < 1e-13));
    }

    #[test]
    fn uniform_stretch_gives_the_law_energy() {
        // Flat triangle stretched by (λ1, λ2) along x and y.
        let x0 = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let e = MembraneElement::new(0, [0, 1, 2], x0).unwrap();
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let (l1, l2) = (1.3, 0.9);
        let x: Vec<V3> = x0.iter().map(|p| [l1 * p[0], l2 * p[1], 0.0]).collect();
        let w = e.energy(&law, &x).unwrap();
        assert!((w - 0.5 * law.energy(l1, l2).unwrap()).abs() < 1e-14);
    }

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let laws: Vec<Box<dyn MembraneLaw>> = vec![
            Box::new(FungDemiray::new(0.17, 2.7).unwrap()),
            Box::new(MooneyRivlin::new(0.04, 0.3).unwrap()),
            Box::new(NeoHookean::new(0.05).unwrap()),
        ];
        let e = MembraneElement::new(0, [0, 1, 2], reference()).unwrap();
        for law in &laws {
            let x = deformed();
            let mut g = [[0.0; 3]; 3];
            let mut h = [[0.0; 9]; 9];
            e.evaluate(law.as_ref(), &x, &mut g, Some(&mut h)).unwrap();
            let step = 1e-6;
            for n in 0..3 {
                for i in 0..3 {
                    let (xp, xm) = crate::testing::nudged(&x, n, i, step);
                    let fd =
                        (e.energy(law.as_ref(), &xp).unwrap() - e.energy(law.as_ref(), &xm).unwrap()) / (2.0 * step);
                    assert!(
                        (fd - g[n][i]).abs() < 1e-7 * (1.0 + g[n][i].abs()),
                        "{} grad {n},{i}: {} vs {fd}",
                        law.name(),
                        g[n][i]
                    );
                    let (mut gp, mut gm) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
                    e.evaluate(law.as_ref(), &xp, &mut gp, None).unwrap();
                    e.evaluate(law.as_ref(), &xm, &mut gm, None).unwrap();
                    for m in 0..3 {
                        for j in 0..3 {
                            let fd = (gp[m][j] - gm[m][j]) / (2.0 * step);
                            let exact = h[3 * m + j][3 * n + i];
                            assert!(
                                (fd - exact).abs() < 1e-6 * (1.0 + exact.abs()),
                                "{} hess: {exact} vs {fd}",
                                law.name()
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn degenerate_triangles_are_rejected() {
        let r = MembraneElement::new(3, [0, 1, 2], [[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]);
        assert!(matches!(r, Err(ElementError::Degenerate { index: 3, .. })));
    }
}
