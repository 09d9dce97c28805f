//! Nonlinear equilibrium of membrane meshes: Newton's method on the total
//! energy with a sparse Cholesky factorisation (`faer`, approximate-minimum-
//! degree ordering, symbolic analysis reused across iterations), a
//! Levenberg shift when the stiffness is not positive definite, and an
//! Armijo backtracking line search on the energy. Nodes are either free or
//! prescribed (Dirichlet: clamps, stuck probe faces); the reaction on the
//! prescribed nodes is what an instrument or a clamp feels.

use super::capsule::{ElementError, MembraneElement};
use super::mesh::TriMesh;
use crate::material::{MaterialError, MembraneLaw};
use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, Mat, Side};

type V3 = [f64; 3];

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EquilibriumError {
    #[error(transparent)]
    Element(#[from] ElementError),
    #[error("material law failed during the solve: {0}")]
    Material(#[from] MaterialError),
    #[error("sparse factorisation failed: {0}")]
    Factorisation(String),
    #[error("Newton did not reach equilibrium in {iterations} iterations (force residual {residual:.3e} N, tolerance {tolerance:.3e} N)")]
    NoConvergence { iterations: usize, residual: f64, tolerance: f64 },
}

/// Accuracy and effort limits of [`MembraneSystem::equilibrate`].
#[derive(Debug, Clone, Copy)]
pub struct NewtonOptions {
    /// Converged when the largest free nodal force is below this (N).
    pub force_tol: f64,
    pub max_iterations: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self { force_tol: 1e-9, max_iterations: 60 }
    }
}

/// What one equilibrium solve did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquilibriumReport {
    pub iterations: usize,
    pub residual: f64,
    pub energy: f64,
}

/// A membrane mesh with its law, constraints and a reusable sparse pattern.
pub struct MembraneSystem<'l, L: MembraneLaw + ?Sized> {
    law: &'l L,
    elements: Vec<MembraneElement>,
    n_nodes: usize,
    /// First free dof of each node, `None` for prescribed nodes.
    dof: Vec<Option<usize>>,
    n_dof: usize,
    /// Lower-triangular CSC pattern of the free-dof stiffness.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    symbolic: Option<SymbolicLlt<usize>>,
}

impl<'l, L: MembraneLaw + ?Sized> MembraneSystem<'l, L> {
    /// `fixed[n]` marks prescribed nodes. The mesh's vertices are the
    /// stress-free reference configuration.
    pub fn new(law: &'l L, mesh: &TriMesh, fixed: &[bool]) -> Result<Self, EquilibriumError> {
        let elements = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(i, t)| MembraneElement::new(i, *t, [mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]]))
            .collect::<Result<Vec<_>, _>>()?;
        let mut dof = vec![None; mesh.vertices.len()];
        let mut n_dof = 0;
        for (n, d) in dof.iter_mut().enumerate() {
            if !fixed[n] {
                *d = Some(n_dof);
                n_dof += 3;
            }
        }
        let mut cols: Vec<Vec<usize>> = vec![vec![]; n_dof];
        for e in &elements {
            for &a in &e.nodes {
                for &b in &e.nodes {
                    if let (Some(ra), Some(cb)) = (dof[a], dof[b]) {
                        for i in 0..3 {
                            for j in 0..3 {
                                let (r, c) = (ra + i, cb + j);
                                if r >= c {
                                    cols[c].push(r);
                                }
                            }
                        }
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n_dof + 1);
        let mut row_idx = vec![];
        col_ptr.push(0);
        for mut c in cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend(c);
            col_ptr.push(row_idx.len());
        }
        Ok(Self { law, elements, n_nodes: mesh.vertices.len(), dof, n_dof, col_ptr, row_idx, symbolic: None })
    }

    pub fn n_free_dofs(&self) -> usize {
        self.n_dof
    }

    fn slot(&self, row: usize, col: usize) -> usize {
        let range = self.col_ptr[col]..self.col_ptr[col + 1];
        range.start + self.row_idx[range].binary_search(&row).expect("entry in pattern")
    }

    /// Total energy and the gradient at every node (prescribed ones too: there
    /// it is the reaction force the constraint exerts, with opposite sign).
    pub fn energy_and_forces(&self, x: &[V3], grad: &mut [V3]) -> Result<f64, EquilibriumError> {
        grad.iter_mut().for_each(|g| *g = [0.0; 3]);
        let mut e_total = 0.0;
        let mut g = [[0.0; 3]; 3];
        for e in &self.elements {
            e_total += e.evaluate(self.law, x, &mut g, None)?;
            for (k, &n) in e.nodes.iter().enumerate() {
                for i in 0..3 {
                    grad[n][i] += g[k][i];
                }
            }
        }
        Ok(e_total)
    }

    fn energy(&self, x: &[V3]) -> Result<f64, MaterialError> {
        self.elements.iter().map(|e| e.energy(self.law, x)).sum()
    }

    fn assemble(&self, x: &[V3], values: &mut [f64], grad: &mut [V3]) -> Result<f64, EquilibriumError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        grad.iter_mut().for_each(|g| *g = [0.0; 3]);
        let mut e_total = 0.0;
        let mut g = [[0.0; 3]; 3];
        let mut h = [[0.0; 9]; 9];
        for e in &self.elements {
            e_total += e.evaluate(self.law, x, &mut g, Some(&mut h))?;
            for (ka, &a) in e.nodes.iter().enumerate() {
                for i in 0..3 {
                    grad[a][i] += g[ka][i];
                }
                let Some(ra) = self.dof[a] else { continue };
                for (kb, &b) in e.nodes.iter().enumerate() {
                    let Some(cb) = self.dof[b] else { continue };
                    for i in 0..3 {
                        for j in 0..3 {
                            let (r, c) = (ra + i, cb + j);
                            if r >= c {
                                values[self.slot(r, c)] += h[3 * ka + i][3 * kb + j];
                            }
                        }
                    }
                }
            }
        }
        Ok(e_total)
    }

    fn free_residual(&self, grad: &[V3]) -> f64 {
        (0..self.n_nodes).filter(|&n| self.dof[n].is_some()).flat_map(|n| grad[n]).fold(0.0, |m, v| m.max(v.abs()))
    }

    /// Factorises `K + shift·I` (lower triangle in `values`).
    fn factorise(&mut self, values: &[f64], shift: f64) -> Result<Option<Llt<usize, f64>>, EquilibriumError> {
        let mut v = values.to_vec();
        if shift > 0.0 {
            for c in 0..self.n_dof {
                let s = self.slot(c, c);
                v[s] += shift;
            }
        }
        let sym =
            SymbolicSparseColMat::new_checked(self.n_dof, self.n_dof, self.col_ptr.clone(), None, self.row_idx.clone());
        let mat = SparseColMat::new(sym, v);
        if self.symbolic.is_none() {
            self.symbolic = Some(
                SymbolicLlt::try_new(mat.symbolic(), Side::Lower)
                    .map_err(|e| EquilibriumError::Factorisation(format!("{e:?}")))?,
            );
        }
        let symbolic = self.symbolic.clone().expect("set above");
        Ok(Llt::try_new_with_symbolic(symbolic, mat.as_ref(), Side::Lower).ok())
    }

    /// Moves the free nodes of `x` to equilibrium (prescribed nodes keep their
    /// given positions). `x` must be a reasonable starting guess: a flat
    /// membrane has no out-of-plane stiffness at all.
    pub fn equilibrate(&mut self, x: &mut [V3], opts: NewtonOptions) -> Result<EquilibriumReport, EquilibriumError> {
        let mut values = vec![0.0; self.row_idx.len()];
        let mut grad = vec![[0.0; 3]; self.n_nodes];
        let mut residual = f64::INFINITY;
        for it in 0..opts.max_iterations {
            let energy = self.assemble(x, &mut values, &mut grad)?;
            residual = self.free_residual(&grad);
            if residual <= opts.force_tol {
                return Ok(EquilibriumReport { iterations: it, residual, energy });
            }
            let diag_max = (0..self.n_dof).map(|c| values[self.slot(c, c)].abs()).fold(0.0, f64::max);
            let mut shift = 0.0;
            let llt = loop {
                if let Some(l) = self.factorise(&values, shift)? {
                    break l;
                }
                shift = if shift == 0.0 { 1e-8 * diag_max } else { shift * 10.0 };
                if shift > diag_max {
                    return Err(EquilibriumError::Factorisation(
                        "stiffness not positive definite even with a large shift".into(),
                    ));
                }
            };
            let mut rhs = Mat::<f64>::from_fn(self.n_dof, 1, |_, _| 0.0);
            for (g, dof) in grad.iter().zip(&self.dof) {
                if let Some(d) = *dof {
                    for i in 0..3 {
                        rhs[(d + i, 0)] = -g[i];
                    }
                }
            }
            llt.solve_in_place_with_conj(Conj::No, rhs.as_mut());
            let slope: f64 = (0..self.n_nodes)
                .filter_map(|n| self.dof[n].map(|d| (n, d)))
                .map(|(n, d)| (0..3).map(|i| grad[n][i] * rhs[(d + i, 0)]).sum::<f64>())
                .sum();
            // Armijo backtracking on the energy along the Newton direction.
            let x0: Vec<V3> = x.to_vec();
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                self.step(&x0, x, &rhs, alpha);
                match self.energy(x) {
                    Ok(e) if e <= energy + 1e-4 * alpha * slope || (e - energy).abs() <= 1e-14 * energy.abs() => {
                        accepted = true;
                        break;
                    }
                    _ => alpha *= 0.5,
                }
            }
            if !accepted {
                x.copy_from_slice(&x0);
                return Err(EquilibriumError::NoConvergence { iterations: it, residual, tolerance: opts.force_tol });
            }
        }
        Err(EquilibriumError::NoConvergence { iterations: opts.max_iterations, residual, tolerance: opts.force_tol })
    }

    fn step(&self, x0: &[V3], x: &mut [V3], dir: &Mat<f64>, alpha: f64) {
        for n in 0..self.n_nodes {
            if let Some(d) = self.dof[n] {
                for i in 0..3 {
                    x[n][i] = x0[n][i] + alpha * dir[(d + i, 0)];
                }
            }
        }
    }
}
