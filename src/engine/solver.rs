//! The implicit nonlinear solver of the tissue engine.
//!
//! A [`System`] is a set of nodes (positions in mm, lumped masses in kg, each
//! node free or prescribed) and a list of force fields ([`ForceField`]: the
//! capsule membrane, interior tetrahedra, attachment springs, contact
//! penalties …). It does two things with them:
//! * [`System::equilibrate`] — quasi-static equilibrium, `min E(x)`;
//! * [`System::step`] — one backward-Euler time step posed as the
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
//! contracts the residual fast (modified Newton) and solve with it in single
//! precision (see [`super::factor`]). Prescribed nodes keep the
//! positions given to them; the gradient there is the reaction the
//! constraint (a clamp, a stuck probe face) exerts.
//!
//! Units: mm, N, kg, s, so energy is in N·mm. An inertia energy
//! `m|Δx|²/h²` comes out in kg·mm²/s² = 1e-3 N·mm; [`System::step`] applies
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

/// Marks a Hessian entry that is not stored (upper triangle or prescribed dof).
const NO_SLOT: usize = usize::MAX;

/// Receives element Hessians during assembly.
pub struct HessianSink<'s> {
    dof: &'s [Option<usize>],
    col_ptr: &'s [usize],
    row_idx: &'s [usize],
    /// Per stencil of the current force field: the value slot of every entry
    /// of its dense `(3n)×(3n)` Hessian, precomputed once in [`System::new`].
    stencil_slots: &'s [Vec<usize>],
    values: &'s mut [f64],
    /// Factor applied to every entry added (1 unless [`HessianSink::scaled`]).
    scale: f64,
}

impl HessianSink<'_> {
    /// A sink into the same matrix whose entries are multiplied by `factor`,
    /// for a field that wraps another and scales its stiffness (the
    /// viscoelastic wrapper of [`super::viscous`]).
    pub fn scaled(&mut self, factor: f64) -> HessianSink<'_> {
        HessianSink {
            dof: self.dof,
            col_ptr: self.col_ptr,
            row_idx: self.row_idx,
            stencil_slots: self.stencil_slots,
            values: self.values,
            scale: self.scale * factor,
        }
    }

    /// Adds the dense, row-major `(3n)×(3n)` Hessian of the field's stencil
    /// number `stencil` (in [`ForceField::stencils`] order). This is the fast
    /// path: no search, one add per stored entry.
    #[inline]
    pub fn add_stencil(&mut self, stencil: usize, hess: &[f64]) {
        let slots = &self.stencil_slots[stencil];
        debug_assert_eq!(slots.len(), hess.len());
        for (&s, &v) in slots.iter().zip(hess) {
            if s != NO_SLOT {
                self.values[s] += self.scale * v;
            }
        }
    }

    /// Adds the 3×3 block `∂²E/∂x_a∂x_b` (row-major) for nodes `a`, `b`, for
    /// fields whose coupling is not known in advance. The pair must belong to
    /// one of the field's stencils. Blocks touching prescribed nodes are dropped.
    pub fn add_block(&mut self, a: usize, b: usize, block: &[[f64; 3]; 3]) {
        let (Some(ra), Some(cb)) = (self.dof[a], self.dof[b]) else { return };
        for (i, row) in block.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                let (r, c) = (ra + i, cb + j);
                if r >= c {
                    let range = self.col_ptr[c]..self.col_ptr[c + 1];
                    let k = range.start + self.row_idx[range].binary_search(&r).expect("entry in pattern");
                    self.values[k] += self.scale * v;
                }
            }
        }
    }
}

/// Elements per parallel chunk (at least). Fixed chunks summed in order
/// make every parallel sum independent of thread scheduling, so a run is
/// bit-for-bit reproducible, serial or parallel.
const CHUNK: usize = 256;

/// Most chunks of one loop: their partial sums live on the stack, so a
/// parallel loop allocates nothing.
const MAX_CHUNKS: usize = 64;

/// Chunk length for a loop over `n` elements (a function of `n` only).
fn chunk_len(n: usize) -> usize {
    CHUNK.max(n.div_ceil(MAX_CHUNKS))
}

/// Element loops shorter than this run on the calling thread (same chunks,
/// same order, so the same bits); so do all loops unless
/// [`super::workers::set_threads`] allows more than one thread.
const PARALLEL_MIN_ELEMENTS: usize = 1024;

/// Whether an element loop of `n` elements is spread over threads.
fn run_parallel(n: usize) -> bool {
    n >= PARALLEL_MIN_ELEMENTS && super::workers::threads() > 1
}

/// Sums chunk results in chunk order (the first error wins).
fn sum_chunks(partials: &mut [Result<f64, EngineError>]) -> Result<f64, EngineError> {
    let mut energy = 0.0;
    for p in partials {
        energy += std::mem::replace(p, Ok(0.0))?;
    }
    Ok(energy)
}

/// Element loops without a Hessian (energies, gradients) are the bulk of a
/// time step once factorisations are reused; their chunks run on the
/// engine's helper threads when allowed ([`super::workers`]), each element
/// writing its own slot of `scratch`, and the scatter into the nodal
/// gradient stays serial (deterministic sums).
pub fn parallel_gradient<E, const N: usize>(
    elements: &[E],
    nodes: impl Fn(&E) -> [usize; N],
    eval: impl Fn(&E, &mut [V3; N]) -> Result<f64, EngineError> + Sync + Send,
    scratch: &std::sync::Mutex<Vec<[V3; N]>>,
    grad: &mut [V3],
) -> Result<f64, EngineError>
where
    E: Sync,
{
    let mut buf = scratch.lock().unwrap_or_else(|e| e.into_inner());
    buf.resize(elements.len(), [[0.0; 3]; N]);
    let chunk_sum = |es: &[E], gs: &mut [[V3; N]]| -> Result<f64, EngineError> {
        es.iter().zip(gs.iter_mut()).map(|(e, g)| eval(e, g)).sum()
    };
    let len = chunk_len(elements.len());
    let mut partials: [Result<f64, EngineError>; MAX_CHUNKS] = std::array::from_fn(|_| Ok(0.0));
    let partials = &mut partials[..elements.len().div_ceil(len)];
    if !run_parallel(elements.len()) {
        for (p, (es, gs)) in partials.iter_mut().zip(elements.chunks(len).zip(buf.chunks_mut(len))) {
            *p = chunk_sum(es, gs);
        }
    } else {
        let n_chunks = partials.len();
        let (slots, grads) = (super::workers::Disjoint::new(partials), super::workers::Disjoint::new(&mut buf));
        super::workers::for_each_chunk(n_chunks, &|k| {
            let range = k * len..((k + 1) * len).min(elements.len());
            // SAFETY: chunk k alone touches slot k and its element range.
            let (p, gs) = unsafe { (&mut slots.slice(k..k + 1)[0], grads.slice(range.clone())) };
            *p = chunk_sum(&elements[range], gs);
        });
    }
    let energy = sum_chunks(partials)?;
    for (e, g) in elements.iter().zip(buf.iter()) {
        for (k, &n) in nodes(e).iter().enumerate() {
            for i in 0..3 {
                grad[n][i] += g[k][i];
            }
        }
    }
    Ok(energy)
}

/// Sum of per-element energies, chunked like [`parallel_gradient`].
pub fn parallel_energy<E: Sync>(
    elements: &[E],
    eval: impl Fn(&E) -> Result<f64, EngineError> + Sync + Send,
) -> Result<f64, EngineError> {
    let chunk_sum = |es: &[E]| -> Result<f64, EngineError> { es.iter().map(&eval).sum() };
    let len = chunk_len(elements.len());
    let mut partials: [Result<f64, EngineError>; MAX_CHUNKS] = std::array::from_fn(|_| Ok(0.0));
    let partials = &mut partials[..elements.len().div_ceil(len)];
    if !run_parallel(elements.len()) {
        for (p, chunk) in partials.iter_mut().zip(elements.chunks(len)) {
            *p = chunk_sum(chunk);
        }
    } else {
        let n_chunks = partials.len();
        let slots = super::workers::Disjoint::new(partials);
        super::workers::for_each_chunk(n_chunks, &|k| {
            let range = k * len..((k + 1) * len).min(elements.len());
            // SAFETY: chunk k alone touches slot k.
            unsafe { slots.slice(k..k + 1)[0] = chunk_sum(&elements[range]) };
        });
    }
    sum_chunks(partials)
}

/// An energy term over the nodes of a [`System`].
pub trait ForceField {
    /// Node sets that couple in the Hessian (one per element), for the
    /// sparsity pattern.
    fn stencils(&self) -> Vec<Vec<usize>>;
    /// Energy only (used by the line search).
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError>;
    /// Adds the gradient into `grad` and, if given, the Hessian into `hess`;
    /// returns the energy.
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError>;
}

/// Accuracy and effort limits of a Newton solve.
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

/// What one solve did (the engine reports this every step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveReport {
    pub iterations: usize,
    /// Largest free nodal force imbalance at the end (N).
    pub residual: f64,
    /// Elastic energy at the end (N·mm).
    pub energy: f64,
}

/// Where a system's solves spent their time (wall clock, summed over all
/// solves since [`System::new`] or [`System::reset_timings`]): for the
/// benchmarks' breakdown of a step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolverTimings {
    /// Assembling gradient and Hessian (full Newton iterations).
    pub hessian: std::time::Duration,
    /// Sparse Cholesky factorisations (numeric; the symbolic one is done once).
    pub factorise: std::time::Duration,
    /// Triangular solves for the Newton direction.
    pub solve: std::time::Duration,
    /// Energy and gradient evaluations of reused-factorisation iterations
    /// and of the line search.
    pub evaluate: std::time::Duration,
    /// Number of potential (energy or energy + gradient) evaluations.
    pub evaluations: usize,
    /// Number of direction solves.
    pub solves: usize,
}

/// Nodes, constraints and force fields, with a reusable sparse pattern.
pub struct System<'f> {
    fields: Vec<Box<dyn ForceField + 'f>>,
    n_nodes: usize,
    /// First free dof of each node, `None` for prescribed nodes.
    dof: Vec<Option<usize>>,
    n_dof: usize,
    structure: SymbolicSparseColMat<usize>,
    diag_slots: Vec<usize>,
    /// Per force field, per stencil: value slots of its dense Hessian.
    stencil_slots: Vec<Vec<Vec<usize>>>,
    /// The Cholesky factor, built (symbolic analysis and buffers) at the
    /// first factorisation.
    factor: Option<Factor>,
    factor_kind: FactorKind,
    /// Work buffers reused across iterations and steps (no allocation in the
    /// Newton loop once warm).
    work: Work,
    step_buffers: StepBuffers,
    reuse_factorisation: bool,
}

#[derive(Default)]
struct StepBuffers {
    k_inertia: Vec<f64>,
    k_damping: Vec<f64>,
    previous: Vec<V3>,
    target: Vec<V3>,
    /// `x − x̃` of the last converged step, and the step length it was made
    /// with: the next step's warm start repeats it (see [`System::step`]).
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
    /// The time step the factor in [`System::factor`] was made for (`None`
    /// inside = static); `None` when there is no usable factor.
    cached: Option<Option<f64>>,
    refactorisations: usize,
    timings: SolverTimings,
    /// Newton direction (right-hand side solved in place).
    dir: Option<Mat<f64>>,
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

impl<'f> System<'f> {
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
        };
        Ok(Self {
            fields,
            n_nodes,
            dof,
            n_dof,
            structure,
            diag_slots,
            stencil_slots,
            factor: None,
            factor_kind: FactorKind::Auto,
            work,
            step_buffers: StepBuffers::default(),
            reuse_factorisation: true,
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
        self.assemble(x, &mut values, &mut grad, &mut diag, None)?;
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

    fn assemble(
        &self,
        x: &[V3],
        values: &mut [f64],
        grad: &mut [V3],
        diag: &mut [f64],
        inertia: Option<&Inertia>,
    ) -> Result<f64, EngineError> {
        values.iter_mut().for_each(|v| *v = 0.0);
        grad.iter_mut().for_each(|g| *g = [0.0; 3]);
        let mut e = 0.0;
        for (f, slots) in self.fields.iter().zip(&self.stencil_slots) {
            let mut sink = HessianSink {
                dof: &self.dof,
                col_ptr: self.structure.col_ptr(),
                row_idx: self.structure.row_idx(),
                stencil_slots: slots,
                values,
                scale: 1.0,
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
    /// [`System::factor`]; `false` if it is not positive definite.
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

    /// Quasi-static equilibrium: moves the free nodes of `x` to a minimum of
    /// the elastic energy. `x` must be a reasonable start (a flat membrane has
    /// no out-of-plane stiffness at all).
    pub fn equilibrate(&mut self, x: &mut [V3], opts: NewtonOptions) -> Result<SolveReport, EngineError> {
        self.newton(x, None, opts)
    }

    /// One backward-Euler step of length `h` (s). `x` holds the positions at
    /// the start of the step (prescribed nodes already moved to their
    /// positions at the end of it) and `v` the velocities (mm/s); both are
    /// updated. `mass` is per node (kg), `gravity` in mm/s², `damping` in 1/s.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        x: &mut [V3],
        v: &mut [V3],
        mass: &[f64],
        h: f64,
        gravity: V3,
        damping: f64,
        opts: NewtonOptions,
    ) -> Result<SolveReport, EngineError> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(EngineError::Invalid(format!("time step {h} s must be positive")));
        }
        if mass.len() != self.n_nodes || x.len() != self.n_nodes || v.len() != self.n_nodes {
            return Err(EngineError::Invalid("positions, velocities and masses must have one entry per node".into()));
        }
        // Buffers live in the system between steps: a warm step allocates nothing here.
        let mut b = std::mem::take(&mut self.step_buffers);
        b.k_inertia.clear();
        b.k_damping.clear();
        b.previous.clear();
        b.target.clear();
        // kg·mm/s² = 1e-3 N: the inertia stiffness m/h² in N/mm is 1e-3·m/h².
        b.k_inertia.extend(mass.iter().map(|m| 1e-3 * m / (h * h)));
        b.k_damping.extend(mass.iter().map(|m| 1e-3 * damping * m / h));
        b.previous.extend_from_slice(x);
        b.target.extend(
            (0..self.n_nodes).map(|n| -> V3 { std::array::from_fn(|i| x[n][i] + h * v[n][i] + h * h * gravity[i]) }),
        );
        // Warm start: the inertial prediction x̃ plus the last step's Newton
        // correction. Backward Euler gives `x¹ − x̃ = h² (a¹ − g)`, and the
        // acceleration changes little from one real-time step to the next,
        // so repeating the correction starts Newton much closer to the
        // minimiser than x̃ alone (fewer iterations, same converged answer).
        let repeat = b.correction_h == Some(h) && b.correction.len() == self.n_nodes;
        for (n, (xn, dof)) in x.iter_mut().zip(&self.dof).enumerate() {
            if dof.is_some() {
                *xn = b.target[n];
                if repeat {
                    for (xi, ci) in xn.iter_mut().zip(&b.correction[n]) {
                        *xi += ci;
                    }
                }
            }
        }
        let inertia =
            Inertia { h, k_inertia: &b.k_inertia, k_damping: &b.k_damping, target: &b.target, previous: &b.previous };
        let result = match self.newton(x, Some(&inertia), opts) {
            Ok(r) => Ok(r),
            Err(e) => {
                // The warm start may be unreachable (e.g. it inverts an element): retry from rest.
                x.copy_from_slice(&b.previous);
                self.newton(x, Some(&inertia), opts).map_err(|_| e)
            }
        };
        if result.is_ok() {
            b.correction.resize(self.n_nodes, [0.0; 3]);
            for n in 0..self.n_nodes {
                for i in 0..3 {
                    v[n][i] = (x[n][i] - b.previous[n][i]) / h;
                    b.correction[n][i] = x[n][i] - b.target[n][i];
                }
            }
            b.correction_h = Some(h);
        } else {
            x.copy_from_slice(&b.previous);
            b.correction_h = None;
        }
        self.step_buffers = b;
        result
    }

    fn newton(
        &mut self,
        x: &mut [V3],
        inertia: Option<&Inertia>,
        opts: NewtonOptions,
    ) -> Result<SolveReport, EngineError> {
        let mut work = std::mem::take(&mut self.work);
        let result = self.newton_with(x, inertia, opts, &mut work);
        self.work = work;
        result
    }

    fn newton_with(
        &mut self,
        x: &mut [V3],
        inertia: Option<&Inertia>,
        opts: NewtonOptions,
        work: &mut Work,
    ) -> Result<SolveReport, EngineError> {
        let key = inertia.map(|m| m.h);
        // A factorisation kept from an earlier solve with the same step is
        // reused (modified Newton) until it stops paying: the matrix changes
        // slowly from step to step, and factorising is most of a step's cost.
        let mut use_cached = self.reuse_factorisation && key.is_some() && work.cached == Some(key);
        let Work { values, shifted, grad, x0, diag, cached, refactorisations, timings, dir } = work;
        let clock = std::time::Instant::now;
        let dir = dir.get_or_insert_with(|| Mat::zeros(self.n_dof, 1));
        let mut residual = f64::INFINITY;
        let mut previous_residual = f64::INFINITY;
        // Potential at `x` when `grad` already holds its gradient (the line
        // search evaluated both at the accepted point).
        let mut evaluated: Option<f64> = None;
        let mut it = 0;
        while it <= opts.max_iterations {
            let started = clock();
            let phi = match (use_cached, evaluated.take()) {
                (true, Some(phi)) => phi,
                (true, None) => {
                    timings.evaluations += 1;
                    let phi = self.assemble_gradient(x, grad, inertia)?;
                    timings.evaluate += started.elapsed();
                    phi
                }
                (false, _) => {
                    let phi = self.assemble(x, values, grad, diag, inertia)?;
                    timings.hessian += started.elapsed();
                    phi
                }
            };
            residual = self.free_residual(grad);
            if residual <= opts.force_tol || self.n_dof == 0 {
                // φ at x is known: the elastic energy is φ less the (cheap,
                // exp-free) inertia terms, which saves a pass over the elements.
                let energy = match inertia {
                    Some(m) => phi - self.inertia_terms(x, m, None, None),
                    None => phi,
                };
                return Ok(SolveReport { iterations: it, residual, energy });
            }
            if it == opts.max_iterations {
                break;
            }
            // A stale matrix that no longer contracts the residual fast is replaced.
            if use_cached && residual > 0.5 * previous_residual {
                use_cached = false;
                continue;
            }
            previous_residual = residual;
            if !use_cached {
                let started = clock();
                let diag_max = self.diag_slots.iter().map(|&s| values[s].abs()).fold(0.0, f64::max);
                let mut shift = 0.0;
                *cached = None;
                loop {
                    if self.factorise(values, shifted, shift)? {
                        break;
                    }
                    // Levenberg: growing shifts turn the step from Newton towards
                    // steepest descent, which the line search can always use.
                    shift = if shift == 0.0 { 1e-8 * diag_max.max(1e-300) } else { shift * 10.0 };
                    if shift > 1e8 * diag_max.max(1e-300) {
                        return Err(EngineError::Factorisation(
                            "Hessian not positive definite even with a large shift".into(),
                        ));
                    }
                }
                *cached = Some(key);
                *refactorisations += 1;
                timings.factorise += started.elapsed();
            }
            let started = clock();
            for (g, d) in grad.iter().zip(&self.dof) {
                if let Some(d) = *d {
                    for i in 0..3 {
                        dir[(d + i, 0)] = -g[i];
                    }
                }
            }
            // Time steps solve in single precision (see
            // `Factor::solve_in_place_single`); static solves, whose factor is
            // fresh and whose Newton converges quadratically, in double.
            let factor = self.factor.as_mut().expect("factorised above");
            if inertia.is_some() {
                factor.solve_in_place_single(dir.as_mut());
            } else {
                factor.solve_in_place(dir.as_mut());
            }
            timings.solve += started.elapsed();
            timings.solves += 1;
            let slope: f64 = grad
                .iter()
                .zip(&self.dof)
                .filter_map(|(g, d)| d.map(|d| (0..3).map(|i| g[i] * dir[(d + i, 0)]).sum::<f64>()))
                .sum();
            x0.copy_from_slice(x);
            let mut alpha = 1.0;
            let mut accepted = slope < 0.0;
            if accepted {
                accepted = false;
                for _ in 0..30 {
                    self.apply(x0, x, dir, alpha);
                    let started = clock();
                    timings.evaluations += 1;
                    // With a reused factorisation the next iteration needs only
                    // the gradient, so evaluate it with the trial energy.
                    let trial =
                        if use_cached { self.assemble_gradient(x, grad, inertia) } else { self.potential(x, inertia) };
                    timings.evaluate += started.elapsed();
                    match trial {
                        Ok(p)
                            if p <= phi + 1e-4 * alpha * slope || (p - phi).abs() <= 1e-13 * phi.abs().max(1e-300) =>
                        {
                            accepted = true;
                            if use_cached {
                                evaluated = Some(p);
                            }
                            break;
                        }
                        _ => alpha *= 0.5,
                    }
                }
            }
            if !accepted {
                x.copy_from_slice(x0);
                if use_cached {
                    // `grad` may hold a rejected trial's gradient: re-evaluate at x.
                    use_cached = false;
                    continue;
                }
                return Err(EngineError::NoConvergence { iterations: it, residual, tolerance: opts.force_tol });
            }
            it += 1;
        }
        Err(EngineError::NoConvergence { iterations: opts.max_iterations, residual, tolerance: opts.force_tol })
    }

    /// Gradient of the (incremental) potential only, for modified-Newton
    /// iterations that reuse a factorisation.
    fn assemble_gradient(&self, x: &[V3], grad: &mut [V3], inertia: Option<&Inertia>) -> Result<f64, EngineError> {
        grad.iter_mut().for_each(|g| *g = [0.0; 3]);
        let mut e = 0.0;
        for f in &self.fields {
            e += f.accumulate(x, grad, None)?;
        }
        if let Some(m) = inertia {
            e += self.inertia_terms(x, m, Some(grad), None);
        }
        Ok(e)
    }

    /// Whether time steps may reuse an earlier factorisation (default on).
    /// Quasi-static solves always factorise afresh.
    pub fn set_reuse_factorisation(&mut self, on: bool) {
        self.reuse_factorisation = on;
        if !on {
            self.work.cached = None;
        }
    }

    /// Where the solves since [`System::new`] (or the last
    /// [`System::reset_timings`]) spent their time.
    pub fn timings(&self) -> SolverTimings {
        self.work.timings
    }

    pub fn reset_timings(&mut self) {
        self.work.timings = SolverTimings::default();
    }

    /// How many sparse factorisations the system has done (for reports and
    /// benchmarks: they dominate a step's cost).
    pub fn factorisations(&self) -> usize {
        self.work.refactorisations
    }

    fn apply(&self, x0: &[V3], x: &mut [V3], dir: &Mat<f64>, alpha: f64) {
        for (n, d) in self.dof.iter().enumerate() {
            if let Some(d) = *d {
                for i in 0..3 {
                    x[n][i] = x0[n][i] + alpha * dir[(d + i, 0)];
                }
            }
        }
    }
}

/// Zero-length springs tying nodes to anchor points (attachment of an organ
/// to its surroundings: hilum, ligaments). Energy `k/2 |x_n − p|²`.
pub struct Anchors {
    pub nodes: Vec<usize>,
    pub points: Vec<V3>,
    /// Stiffness per spring (N/mm).
    pub stiffness: f64,
}

impl ForceField for Anchors {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.nodes.iter().map(|&n| vec![n]).collect()
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(self
            .nodes
            .iter()
            .zip(&self.points)
            .map(|(&n, p)| 0.5 * self.stiffness * (0..3).map(|i| (x[n][i] - p[i]).powi(2)).sum::<f64>())
            .sum())
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let k = self.stiffness;
        for (&n, p) in self.nodes.iter().zip(&self.points) {
            for i in 0..3 {
                grad[n][i] += k * (x[n][i] - p[i]);
            }
        }
        if let Some(h) = hess {
            let block = [[k, 0.0, 0.0], [0.0, k, 0.0], [0.0, 0.0, k]];
            for &n in &self.nodes {
                h.add_block(n, n, &block);
            }
        }
        self.energy(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::capsule::Capsule;
    use crate::engine::mesh::annulus;
    use crate::mechanics::material::FungDemiray;

    #[test]
    fn free_fall_is_exact_backward_euler() {
        // One free node tied by nothing: x1 = x0 + h v0 + h² g, v1 = v0 + h g.
        let mut sys = System::new(&[false], vec![]).unwrap();
        let (mut x, mut v) = (vec![[0.0, 0.0, 10.0]], vec![[1.0, 0.0, 0.0]]);
        let g = [0.0, 0.0, -9810.0];
        let h = 0.002;
        sys.step(&mut x, &mut v, &[1e-3], h, g, 0.0, NewtonOptions::default()).unwrap();
        assert!((x[0][2] - (10.0 + h * h * g[2])).abs() < 1e-9);
        assert!((v[0][2] - h * g[2]).abs() < 1e-6 && (v[0][0] - 1.0).abs() < 1e-9);
    }

    #[test]
    fn anchored_node_settles_to_static_sag() {
        // A node on a spring under gravity settles at m g / k below its anchor.
        let anchors = Anchors { nodes: vec![0], points: vec![[0.0; 3]], stiffness: 0.05 };
        let mut sys = System::new(&[false], vec![Box::new(anchors)]).unwrap();
        let (mut x, mut v) = (vec![[0.0; 3]], vec![[0.0; 3]]);
        let m = 2e-3;
        for _ in 0..2000 {
            sys.step(&mut x, &mut v, &[m], 0.002, [0.0, 0.0, -9810.0], 20.0, NewtonOptions::default()).unwrap();
        }
        let sag = 1e-3 * m * 9810.0 / 0.05;
        assert!((x[0][2] + sag).abs() < 1e-6 * sag.max(1.0), "{} vs {}", x[0][2], -sag);
    }

    /// The clamped patch pushed by a stuck probe and stepped in time with
    /// damping reaches the quasi-static equilibrium, with large and small
    /// steps alike (no instability with the stiff exponential law).
    #[test]
    fn damped_dynamics_reaches_the_static_equilibrium_at_any_step() {
        let law = FungDemiray::new(0.174839, 10.0).unwrap();
        let (mesh, ring) = annulus(2.25, 22.35, 24);
        let last = *ring.iter().max().unwrap();
        let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last).collect();
        let d = 8.0;
        let start: Vec<V3> = mesh
            .vertices
            .iter()
            .zip(&ring)
            .map(|(p, &r)| {
                let rr = p[0].hypot(p[1]);
                [p[0], p[1], if r == 0 { d } else { d * (22.35 / rr).ln() / (22.35f64 / 2.25).ln() }]
            })
            .collect();
        let mut statics = System::new(&fixed, vec![Box::new(Capsule::new(&law, &mesh).unwrap())]).unwrap();
        let mut xs = start.clone();
        statics.equilibrate(&mut xs, NewtonOptions { force_tol: 1e-9, max_iterations: 80 }).unwrap();
        let mass = vec![1e-4; mesh.vertices.len()];
        for h in [0.001, 0.016, 0.1] {
            let mut sys = System::new(&fixed, vec![Box::new(Capsule::new(&law, &mesh).unwrap())]).unwrap();
            let (mut x, mut v) = (start.clone(), vec![[0.0; 3]; start.len()]);
            let mut last = None;
            for _ in 0..(2.0 / h) as usize {
                let r = sys
                    .step(
                        &mut x,
                        &mut v,
                        &mass,
                        h,
                        [0.0; 3],
                        30.0,
                        NewtonOptions { force_tol: 1e-9, max_iterations: 40 },
                    )
                    .unwrap();
                assert!(r.energy.is_finite() && r.iterations <= 40);
                last = Some(r);
            }
            let dev = x.iter().zip(&xs).flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs())).fold(0.0, f64::max);
            assert!(dev < 1e-4, "h = {h}: max deviation from equilibrium {dev:e} mm ({last:?})");
        }
    }

    /// Reusing factorisations across steps changes the cost, not the answer:
    /// every step is still converged to the force tolerance.
    #[test]
    fn factorisation_reuse_gives_the_same_trajectory() {
        let law = FungDemiray::new(0.041384, 0.91093).unwrap();
        let (mesh, ring) = annulus(2.25, 22.35, 24);
        let last = *ring.iter().max().unwrap();
        let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last).collect();
        let mass = vec![1e-4; mesh.vertices.len()];
        let run = |reuse: bool| {
            let mut sys = System::new(&fixed, vec![Box::new(Capsule::new(&law, &mesh).unwrap())]).unwrap();
            sys.set_reuse_factorisation(reuse);
            let mut x = mesh.vertices.clone();
            // Start slightly bulged so the membrane has out-of-plane stiffness.
            for (p, &r) in x.iter_mut().zip(&ring) {
                p[2] = 0.5 * (1.0 - r as f64 / last as f64);
            }
            let mut v = vec![[0.0; 3]; x.len()];
            for s in 1..=60 {
                let d = 0.5 + 4.0 * (s as f64 / 60.0);
                for (p, &r) in x.iter_mut().zip(&ring) {
                    if r == 0 {
                        p[2] = d;
                    }
                }
                let opts = NewtonOptions { force_tol: 1e-8, max_iterations: 60 };
                sys.step(&mut x, &mut v, &mass, 0.002, [0.0; 3], 10.0, opts).unwrap();
            }
            (x, sys.factorisations())
        };
        let (a, fa) = run(true);
        let (b, fb) = run(false);
        assert!(fa < fb, "reuse did not save factorisations: {fa} vs {fb}");
        let dev = a.iter().zip(&b).flat_map(|(p, q)| (0..3).map(move |i| (p[i] - q[i]).abs())).fold(0.0, f64::max);
        assert!(dev < 1e-5, "trajectories differ by {dev} mm");
    }
}
