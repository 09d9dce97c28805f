//! The force-field interface: the [`ForceField`] trait, the Hessian sink it
//! writes stiffness into, and the chunked parallel element loops.

use super::low_rank::Recorder;
use super::{EngineError, V3};

/// Marks a Hessian entry that is not stored (upper triangle or prescribed dof).
pub(super) const NO_SLOT: usize = usize::MAX;

/// Receives element Hessians during assembly.
pub struct HessianSink<'s> {
    pub(super) dof: &'s [Option<usize>],
    pub(super) col_ptr: &'s [usize],
    pub(super) row_idx: &'s [usize],
    /// Per stencil of the current force field: the value slot of every entry
    /// of its dense `(3n)×(3n)` Hessian, precomputed once in
    /// [`TissueSystem::new`](super::TissueSystem::new).
    pub(super) stencil_slots: &'s [Vec<usize>],
    pub(super) values: &'s mut [f64],
    /// Factor applied to every entry added (1 unless [`HessianSink::scaled`]).
    pub(super) scale: f64,
    /// Whether entries go into `values` (not for a sink that only records).
    pub(super) write: bool,
    /// Where the stencil Hessians of a [`ForceField::low_rank`] field are
    /// also recorded (see [`super::low_rank`]).
    pub(super) record: Option<Recorder<'s>>,
}

impl HessianSink<'_> {
    /// A sink into the same matrix whose entries are multiplied by `factor`,
    /// for a field that wraps another and scales its stiffness (the
    /// viscoelastic wrapper of [`crate::engine::viscous`]).
    pub fn scaled(&mut self, factor: f64) -> HessianSink<'_> {
        HessianSink {
            dof: self.dof,
            col_ptr: self.col_ptr,
            row_idx: self.row_idx,
            stencil_slots: self.stencil_slots,
            values: self.values,
            scale: self.scale * factor,
            write: self.write,
            record: self.record.as_mut().map(|r| Recorder {
                field: r.field,
                stencils: r.stencils,
                terms: &mut *r.terms,
            }),
        }
    }

    /// Adds the dense, row-major `(3n)×(3n)` Hessian of the field's stencil
    /// number `stencil` (in [`ForceField::stencils`] order). This is the fast
    /// path: no search, one add per stored entry.
    #[inline]
    pub fn add_stencil(&mut self, stencil: usize, hess: &[f64]) {
        if let Some(r) = self.record.as_mut() {
            r.push(stencil, hess, self.scale);
        }
        if !self.write {
            return;
        }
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
    /// Not for [`ForceField::low_rank`] fields (they add whole stencils).
    pub fn add_block(&mut self, a: usize, b: usize, block: &[[f64; 3]; 3]) {
        debug_assert!(self.record.is_none(), "a low-rank field adds whole stencils");
        if !self.write {
            return;
        }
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
/// [`crate::engine::workers::set_threads`] allows more than one thread.
const PARALLEL_MIN_ELEMENTS: usize = 1024;

/// Whether an element loop of `n` elements is spread over threads.
fn run_parallel(n: usize) -> bool {
    n >= PARALLEL_MIN_ELEMENTS && crate::engine::workers::threads() > 1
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
/// engine's helper threads when allowed ([`crate::engine::workers`]), each element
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
        let (slots, grads) =
            (crate::engine::workers::Disjoint::new(partials), crate::engine::workers::Disjoint::new(&mut buf));
        crate::engine::workers::for_each_chunk(n_chunks, &|k| {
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

/// The element loop of a force field whose element `k` is its stencil `k`:
/// without a Hessian, [`parallel_gradient`]; with one, a serial pass that
/// scatters each element's gradient and adds its dense `M × M` Hessian
/// (`M = 3N`) into `hess`. The capsule triangles, the interior tetrahedra
/// and the axisymmetric rings all assemble through it.
pub fn assemble_elements<E, const N: usize, const M: usize>(
    elements: &[E],
    nodes: impl Fn(&E) -> [usize; N],
    eval: impl Fn(&E, &mut [V3; N], Option<&mut [[f64; M]; M]>) -> Result<f64, EngineError> + Sync + Send,
    scratch: &std::sync::Mutex<Vec<[V3; N]>>,
    grad: &mut [V3],
    hess: Option<&mut HessianSink>,
) -> Result<f64, EngineError>
where
    E: Sync,
{
    let Some(sink) = hess else {
        return parallel_gradient(elements, nodes, |e, g| eval(e, g, None), scratch, grad);
    };
    let mut total = 0.0;
    let mut g = [[0.0; 3]; N];
    let mut h = [[0.0; M]; M];
    for (stencil, e) in elements.iter().enumerate() {
        total += eval(e, &mut g, Some(&mut h))?;
        for (k, &n) in nodes(e).iter().enumerate() {
            for i in 0..3 {
                grad[n][i] += g[k][i];
            }
        }
        sink.add_stencil(stencil, h.as_flattened());
    }
    Ok(total)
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
        let slots = crate::engine::workers::Disjoint::new(partials);
        crate::engine::workers::for_each_chunk(n_chunks, &|k| {
            let range = k * len..((k + 1) * len).min(elements.len());
            // SAFETY: chunk k alone touches slot k.
            unsafe { slots.slice(k..k + 1)[0] = chunk_sum(&elements[range]) };
        });
    }
    sum_chunks(partials)
}

/// An energy term over the nodes of a [`TissueSystem`](super::TissueSystem).
pub trait ForceField {
    /// Node sets that couple in the Hessian (one per element), for the
    /// sparsity pattern.
    fn stencils(&self) -> Vec<Vec<usize>>;
    /// Energy only (used by the line search).
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError>;
    /// Adds the gradient into `grad` and, if given, the Hessian into `hess`;
    /// returns the energy.
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError>;
    /// Whether the field's Hessian is a sum of stencil terms of at most
    /// three nodes each, few of them non-zero at a time, that switch on and
    /// off as the state moves (contact, friction). The solver then applies
    /// the stencils that changed since its last factorisation as a low-rank
    /// correction ([`super::low_rank`]) instead of refactorising. Such a
    /// field adds its Hessian with [`HessianSink::add_stencil`] only, and
    /// is asked for it (`hess` given) at gradient evaluations too.
    fn low_rank(&self) -> bool {
        false
    }
}

/// A shared reference or an `Arc` is the same field: a scene can hand the
/// [`TissueSystem`](super::TissueSystem) `&field` (or a clone of its `Arc`)
/// and still reach the field between steps (e.g.
/// [`Viscous::commit_step`](crate::engine::viscous::Viscous::commit_step)).
macro_rules! same_field {
    ($($wrapper:ty),*) => {$(
        impl<T: ForceField + ?Sized> ForceField for $wrapper {
            fn stencils(&self) -> Vec<Vec<usize>> {
                (**self).stencils()
            }
            fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
                (**self).energy(x)
            }
            fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
                (**self).accumulate(x, grad, hess)
            }
            fn low_rank(&self) -> bool {
                (**self).low_rank()
            }
        }
    )*};
}
same_field!(&T, std::sync::Arc<T>);
