//! The implicit nonlinear solver of the tissue engine.
//!
//! A [`TissueSystem`] is a set of nodes (positions in mm, lumped masses in kg, each
//! node free or prescribed) and a list of force fields ([`ForceField`]: the
//! capsule membrane, interior tetrahedra, attachment springs, contact
//! penalties …). It does two things with them:
//! * [`TissueSystem::equilibrate`] — quasi-static equilibrium, `min E(x)`;
//! * [`TissueSystem::step`] — one backward-Euler time step posed as the
//!   minimisation of the incremental potential
//!   `Φ(x) = Σ m_i/(2h²)|x_i − x̃_i|² + Σ c m_i/(2h)|x_i − x_i⁰|² + E(x)`, with
//!   `x̃ = x⁰ + h v⁰ + h² g` (inertia with gravity `g`) and mass-proportional
//!   damping `c` (1/s). Its minimiser is exactly the backward-Euler update, it
//!   is unconditionally stable for the stiff exponential laws, and the inertia
//!   term makes the Hessian positive definite for any realistic step.
//!
//! Both use Newton's method with a sparse Cholesky factorisation
//! ([`super::factor::Factor`]: `faer`, approximate-minimum-degree ordering,
//! symbolic analysis and buffers made once and reused), a Levenberg shift
//! when the Hessian is not positive definite, and Armijo backtracking on
//! the potential (a step that inverts an element or overflows a law is
//! rejected, never taken). Time steps reuse a factorisation while it still
//! contracts the residual fast (modified Newton), correct it exactly for
//! the contact stencils that came or went since it was made (a low-rank
//! Woodbury correction, [`low_rank`]), and solve with it in single
//! precision (see [`super::factor`]). Prescribed nodes keep the
//! positions given to them; the gradient there is the reaction the
//! constraint (a clamp, a stuck probe face) exerts.
//!
//! Units: mm, N, kg, s, so energy is in N·mm. An inertia energy
//! `m|Δx|²/h²` comes out in kg·mm²/s² = 1e-3 N·mm; [`TissueSystem::step`] applies
//! that factor.

use super::factor::{Factor, FactorKind};
use crate::mechanics::material::MaterialError;
use faer::sparse::SymbolicSparseColMat;
use faer::Mat;

pub use crate::math::V3;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    #[error("{0}")]
    Element(String),
    #[error("material law failed: {0}")]
    Material(#[from] MaterialError),
    #[error("sparse factorisation failed: {0}")]
    Factorisation(String),
    #[error("Newton did not converge in {iterations} iterations (force residual {residual:.3e} N, tolerance {tolerance:.3e} N)")]
    NoConvergence { iterations: usize, residual: f64, tolerance: f64 },
    #[error("invalid system: {0}")]
    Invalid(String),
}

mod anchors;
mod force_field;
pub mod low_rank;
mod newton;
#[cfg(test)]
mod tests;

pub use anchors::Anchors;
use force_field::NO_SLOT;
pub use force_field::{assemble_elements, parallel_energy, parallel_gradient, ForceField, HessianSink};
use low_rank::{LowRank, Recorder, StencilTerm};
pub use newton::{NewtonOptions, SolveReport, SolverTimings};

/// Nodes, constraints and force fields, with a reusable sparse pattern.
pub struct TissueSystem<'f> {
    fields: Vec<Box<dyn ForceField + 'f>>,
    n_nodes: usize,
    /// First free dof of each node, `None` for prescribed nodes.
    dof: Vec<Option<usize>>,
    n_dof: usize,
    structure: SymbolicSparseColMat<usize>,
    diag_slots: Vec<usize>,
    /// Per force field, per stencil: value slots of its dense Hessian.
    stencil_slots: Vec<Vec<Vec<usize>>>,
    /// Per force field: its stencils if it is [`ForceField::low_rank`].
    low_rank_stencils: Vec<Option<Vec<Vec<usize>>>>,
    /// The Cholesky factor, built (symbolic analysis and buffers) at the
    /// first factorisation.
    factor: Option<Factor>,
    factor_kind: FactorKind,
    /// Work buffers reused across iterations and steps (no allocation in the
    /// Newton loop once warm).
    work: Work,
    step_buffers: StepBuffers,
    reuse_factorisation: bool,
    /// Whether reused factors take low-rank corrections for changed
    /// contact stencils ([`low_rank`]).
    low_rank_correction: bool,
}

#[derive(Default)]
struct StepBuffers {
    k_inertia: Vec<f64>,
    k_damping: Vec<f64>,
    previous: Vec<V3>,
    target: Vec<V3>,
    /// `x − x̃` of the last converged step, and the step length it was made
    /// with: the next step's warm start repeats it (see [`TissueSystem::step`]).
    correction: Vec<V3>,
    correction_h: Option<f64>,
}

#[derive(Default)]
struct Work {
    values: Vec<f64>,
    shifted: Vec<f64>,
    grad: Vec<V3>,
    x0: Vec<V3>,
    diag: Vec<f64>,
    /// The time step the factor in [`TissueSystem::factor`] was made for (`None`
    /// inside = static); `None` when there is no usable factor.
    cached: Option<Option<f64>>,
    refactorisations: usize,
    timings: SolverTimings,
    /// Newton direction (right-hand side solved in place).
    dir: Option<Mat<f64>>,
    /// The correction of a reused factor for changed contact stencils
    /// (`None` when no field is [`ForceField::low_rank`]).
    low_rank: Option<LowRank>,
}

/// The inertia and damping part of the incremental potential.
struct Inertia<'a> {
    /// Time step (s).
    h: f64,
    /// `m_i/h²` and `c m_i/h`, already in N/mm.
    k_inertia: &'a [f64],
    k_damping: &'a [f64],
    target: &'a [V3],
    previous: &'a [V3],
}

impl<'f> TissueSystem<'f> {
    /// `fixed[n]` marks prescribed nodes.
    pub fn new(fixed: &[bool], fields: Vec<Box<dyn ForceField + 'f>>) -> Result<Self, EngineError> {
        let n_nodes = fixed.len();
        let mut dof = vec![None; n_nodes];
        let mut n_dof = 0;
        for (n, d) in dof.iter_mut().enumerate() {
            if !fixed[n] {
                *d = Some(n_dof);
                n_dof += 3;
            }
        }
        let mut cols: Vec<Vec<usize>> = vec![vec![]; n_dof];
        for (c, col) in cols.iter_mut().enumerate() {
            // The (lower) 3×3 node block is always present: contact and springs fill it.
            col.extend(c..(c - c % 3 + 3));
        }
        for field in &fields {
            for st in field.stencils() {
                for &a in &st {
                    if a >= n_nodes {
                        return Err(EngineError::Invalid(format!("force field refers to node {a} of {n_nodes}")));
                    }
                    for &b in &st {
                        if let (Some(ra), Some(cb)) = (dof[a], dof[b]) {
                            for i in 0..3 {
                                for j in 0..3 {
                                    if ra + i >= cb + j {
                                        cols[cb + j].push(ra + i);
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n_dof + 1);
        let mut row_idx = vec![];
        let mut diag_slots = Vec::with_capacity(n_dof);
        col_ptr.push(0);
        for (c, mut rows) in cols.into_iter().enumerate() {
            rows.sort_unstable();
            rows.dedup();
            diag_slots.push(row_idx.len() + rows.binary_search(&c).expect("diagonal present"));
            row_idx.extend(rows);
            col_ptr.push(row_idx.len());
        }
        let slot = |r: usize, c: usize| {
            let range = col_ptr[c]..col_ptr[c + 1];
            range.start + row_idx[range].binary_search(&r).expect("entry in pattern")
        };
        let stencil_slots = fields
            .iter()
            .map(|f| {
                f.stencils()
                    .iter()
                    .map(|st| {
                        let m = 3 * st.len();
                        let mut slots = vec![NO_SLOT; m * m];
                        for (ka, &a) in st.iter().enumerate() {
                            for (kb, &b) in st.iter().enumerate() {
                                let (Some(ra), Some(cb)) = (dof[a], dof[b]) else { continue };
                                for i in 0..3 {
                                    for j in 0..3 {
                                        if ra + i >= cb + j {
                                            slots[(3 * ka + i) * m + 3 * kb + j] = slot(ra + i, cb + j);
                                        }
                                    }
                                }
                            }
                        }
                        slots
                    })
                    .collect()
            })
            .collect();
        let mut low_rank_stencils = Vec::with_capacity(fields.len());
        for f in &fields {
            low_rank_stencils.push(if f.low_rank() {
                let stencils = f.stencils();
                if let Some(st) = stencils.iter().find(|st| st.len() > low_rank::MAX_STENCIL_NODES) {
                    return Err(EngineError::Invalid(format!(
                        "a low-rank force field has a stencil of {} nodes (at most {})",
                        st.len(),
                        low_rank::MAX_STENCIL_NODES
                    )));
                }
                Some(stencils)
            } else {
                None
            });
        }
        let any_low_rank = low_rank_stencils.iter().any(Option::is_some);
        let nnz = row_idx.len();
        let structure = SymbolicSparseColMat::new_checked(n_dof, n_dof, col_ptr, None, row_idx);
        let work = Work {
            values: vec![0.0; nnz],
            shifted: vec![0.0; nnz],
            grad: vec![[0.0; 3]; n_nodes],
            x0: vec![[0.0; 3]; n_nodes],
            diag: vec![0.0; n_dof],
            cached: None,
            refactorisations: 0,
            timings: SolverTimings::default(),
            dir: Some(Mat::zeros(n_dof, 1)),
            low_rank: any_low_rank.then(|| LowRank::new(n_nodes)),
        };
        Ok(Self {
            fields,
            n_nodes,
            dof,
            n_dof,
            structure,
            diag_slots,
            stencil_slots,
            low_rank_stencils,
            factor: None,
            factor_kind: FactorKind::Auto,
            work,
            step_buffers: StepBuffers::default(),
            reuse_factorisation: true,
            low_rank_correction: true,
        })
    }

    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    pub fn n_free_dofs(&self) -> usize {
        self.n_dof
    }

    pub fn is_free(&self, node: usize) -> bool {
        self.dof[node].is_some()
    }

    /// The fields' assembled Hessian over the free dofs as a dense symmetric
    /// matrix (row-major, `n_free_dofs()²`). For checks of hand-coded
    /// stiffness against finite differences on small systems, not for solving.
    pub fn dense_hessian(&self, x: &[V3]) -> Result<Vec<f64>, EngineError> {
        let mut values = vec![0.0; self.structure.row_idx().len()];
        let mut grad = vec![[0.0; 3]; self.n_nodes];
        let mut diag = vec![0.0; self.n_dof];
        self.assemble(x, &mut values, &mut grad, &mut diag, None, None)?;
        let n = self.n_dof;
        let mut dense = vec![0.0; n * n];
        let (col_ptr, row_idx) = (self.structure.col_ptr(), self.structure.row_idx());
        for c in 0..n {
            for k in col_ptr[c]..col_ptr[c + 1] {
                let r = row_idx[k];
                dense[r * n + c] = values[k];
                dense[c * n + r] = values[k];
            }
        }
        Ok(dense)
    }

    /// Elastic energy and the gradient at every node (prescribed ones too).
    pub fn energy_and_forces(&self, x: &[V3], grad: &mut [V3]) -> Result<f64, EngineError> {
        grad.iter_mut().for_each(|g| *g = [0.0; 3]);
        let mut e = 0.0;
        for f in &self.fields {
            e += f.accumulate(x, grad, None)?;
        }
        Ok(e)
    }

    fn potential(&self, x: &[V3], inertia: Option<&Inertia>) -> Result<f64, EngineError> {
        let mut e = 0.0;
        for f in &self.fields {
            e += f.energy(x)?;
        }
        if let Some(m) = inertia {
            e += self.inertia_terms(x, m, None, None);
        }
        Ok(e)
    }

    /// Adds the inertia/damping potential, its gradient and its (diagonal) Hessian.
    fn inertia_terms(&self, x: &[V3], m: &Inertia, grad: Option<&mut [V3]>, diag: Option<&mut [f64]>) -> f64 {
        let mut e = 0.0;
        let mut grad = grad;
        let mut diag = diag;
        for n in 0..self.n_nodes {
            let Some(d) = self.dof[n] else { continue };
            let (ki, kd) = (m.k_inertia[n], m.k_damping[n]);
            for i in 0..3 {
                let a = x[n][i] - m.target[n][i];
                let b = x[n][i] - m.previous[n][i];
                e += 0.5 * (ki * a * a + kd * b * b);
                if let Some(g) = grad.as_deref_mut() {
                    g[n][i] += ki * a + kd * b;
                }
                if let Some(v) = diag.as_deref_mut() {
                    v[d + i] += ki + kd;
                }
            }
        }
        e
    }

    /// Gradient and Hessian of the (incremental) potential; the stencils of
    /// low-rank fields are also recorded into `record` when given.
    fn assemble(
        &self,
        x: &[V3],
        values: &mut [f64],
        grad: &mut [V3],
        diag: &mut [f64],
        inertia: Option<&Inertia>,
        mut record: Option<&mut Vec<StencilTerm>>,
    ) -> Result<f64, EngineError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        grad.iter_mut().for_each(|g| *g = [0.0; 3]);
        if let Some(r) = record.as_deref_mut() {
            r.clear();
        }
        let mut e = 0.0;
        for (k, (f, slots)) in self.fields.iter().zip(&self.stencil_slots).enumerate() {
            let recorder = match (record.as_deref_mut(), &self.low_rank_stencils[k]) {
                (Some(terms), Some(stencils)) => Some(Recorder { field: k as u32, stencils, terms }),
                _ => None,
            };
            let mut sink = HessianSink {
                dof: &self.dof,
                col_ptr: self.structure.col_ptr(),
                row_idx: self.structure.row_idx(),
                stencil_slots: slots,
                values,
                scale: 1.0,
                write: true,
                record: recorder,
            };
            e += f.accumulate(x, grad, Some(&mut sink))?;
        }
        if let Some(m) = inertia {
            diag.iter_mut().for_each(|v| *v = 0.0);
            e += self.inertia_terms(x, m, Some(grad), Some(diag));
            for (c, v) in diag.iter().enumerate() {
                values[self.diag_slots[c]] += v;
            }
        }
        Ok(e)
    }

    fn free_residual(&self, grad: &[V3]) -> f64 {
        grad.iter().zip(&self.dof).filter(|(_, d)| d.is_some()).flat_map(|(g, _)| *g).fold(0.0, |m, v| m.max(v.abs()))
    }

    /// Factorises `H + shift·I` (lower triangle in `values`) into
    /// [`TissueSystem::factor`]; `false` if it is not positive definite.
    fn factorise(&mut self, values: &[f64], shifted: &mut [f64], shift: f64) -> Result<bool, EngineError> {
        shifted.copy_from_slice(values);
        for &s in &self.diag_slots {
            shifted[s] += shift;
        }
        if self.factor.is_none() {
            self.factor = Some(Factor::new(&self.structure, self.factor_kind).map_err(EngineError::Factorisation)?);
        }
        Ok(self.factor.as_mut().expect("built above").factorise(&self.structure, shifted))
    }

    /// Chooses the layout of the Cholesky factor (default: `faer`'s
    /// heuristic); for benchmarks. Drops any factor already made.
    pub fn set_factor_kind(&mut self, kind: FactorKind) {
        self.factor_kind = kind;
        self.factor = None;
        self.work.cached = None;
    }

    /// Stored entries of the Cholesky factor (after the first factorisation)
    /// and whether it is supernodal.
    pub fn factor_size(&self) -> Option<(usize, bool)> {
        self.factor.as_ref().map(|f| (f.nonzeros(), f.is_supernodal()))
    }
}
