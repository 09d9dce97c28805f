//! The linear tetrahedron: reference data, deformation gradient, nodal
//! forces and stiffness.

use super::law::cofactor;
use super::*;
use crate::math::{norm, sub, V3};

/// Precomputed reference data of one linear (constant-strain) tetrahedron.
#[derive(Debug, Clone, Copy)]
pub struct TetElement {
    /// Index of the element in its mesh, reported in errors.
    pub index: usize,
    pub nodes: [usize; 4],
    /// `Dm⁻¹`, with `Dm = [X1 − X0, X2 − X0, X3 − X0]` (edges as columns).
    dm_inv: Mat3,
    /// Reference volume `V0 = det(Dm)/6 > 0`.
    pub volume: f64,
}

impl TetElement {
    /// Builds the element from its reference (stress-free) node positions.
    /// Rejects tetrahedra whose volume is tiny relative to the product of
    /// their edge lengths from node 0 ([`InteriorError::Degenerate`]) and
    /// negatively oriented ones ([`InteriorError::InvertedReference`]).
    pub fn new(index: usize, nodes: [usize; 4], x: [V3; 4]) -> Result<Self, InteriorError> {
        let e = [sub(x[1], x[0]), sub(x[2], x[0]), sub(x[3], x[0])];
        // Dm[i][a] = e[a][i].
        let dm = [[e[0][0], e[1][0], e[2][0]], [e[0][1], e[1][1], e[2][1]], [e[0][2], e[1][2], e[2][2]]];
        let cof = cofactor(&dm);
        let det = dm[0][0] * cof[0][0] + dm[0][1] * cof[0][1] + dm[0][2] * cof[0][2];
        let volume = det / 6.0;
        let scale = norm(e[0]) * norm(e[1]) * norm(e[2]);
        if !(det.abs() > 1e-12 * scale && det.is_finite()) {
            return Err(InteriorError::Degenerate { index, nodes, volume });
        }
        if det < 0.0 {
            return Err(InteriorError::InvertedReference { index, nodes, volume });
        }
        // Dm⁻¹ = cof(Dm)ᵀ / det.
        let mut dm_inv = [[0.0; 3]; 3];
        for a in 0..3 {
            for i in 0..3 {
                dm_inv[a][i] = cof[i][a] / det;
            }
        }
        Ok(Self { index, nodes, dm_inv, volume })
    }

    /// `∂F_ij/∂x_{n,k} = δ_ik b[n][j]`: `b[a + 1] = Dm⁻¹[a]`, `b[0] = −Σ_a Dm⁻¹[a]`.
    fn shape_gradients(&self) -> [V3; 4] {
        let d = &self.dm_inv;
        let b0 = [-(d[0][0] + d[1][0] + d[2][0]), -(d[0][1] + d[1][1] + d[2][1]), -(d[0][2] + d[1][2] + d[2][2])];
        [b0, d[0], d[1], d[2]]
    }

    /// Deformation gradient `F = Ds Dm⁻¹` at current positions `x` (all nodes
    /// of the mesh).
    pub fn deformation_gradient(&self, x: &[V3]) -> Mat3 {
        let x0 = x[self.nodes[0]];
        let ds = [sub(x[self.nodes[1]], x0), sub(x[self.nodes[2]], x0), sub(x[self.nodes[3]], x0)];
        let mut f = [[0.0; 3]; 3];
        for (i, fi) in f.iter_mut().enumerate() {
            for (j, fij) in fi.iter_mut().enumerate() {
                *fij = ds[0][i] * self.dm_inv[0][j] + ds[1][i] * self.dm_inv[1][j] + ds[2][i] * self.dm_inv[2][j];
            }
        }
        f
    }

    /// Energy `V0 · W(F)` of the element at current positions `x`.
    pub fn energy(&self, law: &Demiray3d, x: &[V3]) -> Result<f64, InteriorError> {
        let f = self.deformation_gradient(x);
        Ok(self.volume * law.energy_density(&f).map_err(|e| e.at(self.index))?)
    }

    /// Energy `V0 · W`, its gradient per node (`grad[n][i] = ∂E/∂x_{n,i}`,
    /// minus the elastic force) and, if `hess` is given, the 12×12 Hessian
    /// (node-major, `hess[3n + i][3m + j]`). No heap allocation.
    ///
    /// `grad[n][i] = V0 Σ_j P_ij b_nj`,
    /// `hess[3n + i][3m + k] = V0 Σ_jl A_ijkl b_nj b_ml` with `A = ∂P/∂F`.
    pub fn evaluate(
        &self,
        law: &Demiray3d,
        x: &[V3],
        grad: &mut [V3; 4],
        hess: Option<&mut [[f64; 12]; 12]>,
    ) -> Result<f64, InteriorError> {
        let f = self.deformation_gradient(x);
        let b = self.shape_gradients();
        let v = self.volume;
        let (w, p) = match hess {
            None => law.stress(&f).map_err(|e| e.at(self.index))?,
            Some(h) => {
                let (w, p, a) = law.stress_and_tangent(&f).map_err(|e| e.at(self.index))?;
                // t[3i + j][3m + k] = Σ_l A[3i + j][3k + l] b[m][l].
                let mut t = [[0.0; 12]; 9];
                for (trow, arow) in t.iter_mut().zip(&a) {
                    for (m, bm) in b.iter().enumerate() {
                        for kk in 0..3 {
                            trow[3 * m + kk] =
                                arow[3 * kk] * bm[0] + arow[3 * kk + 1] * bm[1] + arow[3 * kk + 2] * bm[2];
                        }
                    }
                }
                // hess[3n + i][c] = V0 Σ_j b[n][j] t[3i + j][c].
                for (n, bn) in b.iter().enumerate() {
                    for i in 0..3 {
                        let (s0, s1, s2) = (v * bn[0], v * bn[1], v * bn[2]);
                        let (t0, t1, t2) = (&t[3 * i], &t[3 * i + 1], &t[3 * i + 2]);
                        for (c, hc) in h[3 * n + i].iter_mut().enumerate() {
                            *hc = s0 * t0[c] + s1 * t1[c] + s2 * t2[c];
                        }
                    }
                }
                (w, p)
            }
        };
        for (gn, bn) in grad.iter_mut().zip(&b) {
            for (i, gi) in gn.iter_mut().enumerate() {
                *gi = v * (p[i][0] * bn[0] + p[i][1] * bn[1] + p[i][2] * bn[2]);
            }
        }
        Ok(v * w)
    }
}
