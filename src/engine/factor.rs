//! The sparse Cholesky factor of the engine's Newton matrix, kept between
//! factorisations and solves.
//!
//! `faer`'s high-level `Llt` allocates its factor and a work buffer on every
//! factorisation and every solve. A time step of the spleen does one or two
//! solves and, now and then, a factorisation, and must not allocate (it runs
//! on the simulator's physics thread at 500 Hz), so this type drives `faer`'s
//! lower-level API with the factor values and the scratch space allocated
//! once, at the first factorisation.
//!
//! It also keeps a single-precision copy of the factor for the solves of
//! time steps ([`Factor::solve_in_place_single`]): triangular solves are
//! bound by memory bandwidth (the default spleen's factor is 4.7 MB, read
//! twice per solve), so half the bytes is close to half the time.
//!
//! The symbolic analysis (approximate-minimum-degree ordering, elimination
//! tree, supernodes) is done once per sparsity pattern. Whether the numeric
//! factor is simplicial or supernodal is `faer`'s choice from its flop-ratio
//! heuristic, unless [`Factor::new`] is told otherwise (the benchmarks
//! compare both).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par, Side};

/// Most right-hand sides one solve takes (the direction, or the three
/// columns of a node's block in [`super::solver`]'s low-rank correction).
pub const MAX_RHS: usize = 3;

/// How the numeric factor is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FactorKind {
    /// `faer`'s flop-ratio heuristic decides.
    #[default]
    Auto,
    /// Column by column (cheaper bookkeeping for small, very sparse factors).
    Simplicial,
    /// Dense blocks of columns with equal structure (BLAS-3 kernels).
    Supernodal,
}

/// A reusable sparse `LLᵀ` factor of one fixed lower-triangular pattern.
pub struct Factor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    factor_scratch: MemBuffer,
    solve_scratch: MemBuffer,
    valid: bool,
    /// `L` rounded to `f32`, and a right-hand side in `f32`.
    single: Vec<f32>,
    rhs_single: Mat<f32>,
}

impl Factor {
    /// Symbolic analysis of `pattern` (its lower triangle) and the buffers
    /// every later factorisation and solve reuses.
    pub fn new(pattern: &SymbolicSparseColMat<usize>, kind: FactorKind) -> Result<Self, String> {
        let threshold = match kind {
            FactorKind::Auto => SupernodalThreshold::AUTO,
            FactorKind::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
            FactorKind::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
        };
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams { supernodal_flop_ratio_threshold: threshold, ..Default::default() },
        )
        .map_err(|e| format!("{e:?}"))?;
        let factor_scratch =
            MemBuffer::try_new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()))
                .map_err(|e| format!("{e:?}"))?;
        let solve_scratch = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(MAX_RHS, Par::Seq))
            .map_err(|e| format!("{e:?}"))?;
        let values = vec![0.0; symbolic.len_val()];
        let single = vec![0.0; symbolic.len_val()];
        let rhs_single = Mat::zeros(pattern.nrows(), MAX_RHS);
        Ok(Self { symbolic, values, factor_scratch, solve_scratch, valid: false, single, rhs_single })
    }

    /// Stored entries of `L` (fill included): what a solve reads twice.
    pub fn nonzeros(&self) -> usize {
        self.values.len()
    }

    /// Whether the factor is supernodal.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.symbolic.raw(), faer::sparse::linalg::cholesky::SymbolicCholeskyRaw::Supernodal(_))
    }

    /// Factorises `A` (lower triangle of the pattern given to [`Factor::new`],
    /// values in `values`). Returns `false`, and leaves no valid factor, when
    /// `A` is not numerically positive definite.
    pub fn factorise(&mut self, pattern: &SymbolicSparseColMat<usize>, values: &[f64]) -> bool {
        let mat = SparseColMatRef::new(pattern.as_ref(), values);
        self.valid = self
            .symbolic
            .factorize_numeric_llt::<f64>(
                &mut self.values,
                mat,
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut self.factor_scratch),
                Default::default(),
            )
            .is_ok();
        if self.valid {
            for (s, &v) in self.single.iter_mut().zip(&self.values) {
                *s = v as f32;
            }
        }
        self.valid
    }

    /// Whether the last factorisation succeeded.
    pub fn is_valid(&self) -> bool {
        self.valid
    }

    /// Solves `A x = rhs` in place with the last (valid) factor (at most
    /// [`MAX_RHS`] columns).
    pub fn solve_in_place(&mut self, rhs: MatMut<'_, f64>) {
        debug_assert!(self.valid, "solve with no valid factor");
        assert!(rhs.ncols() <= MAX_RHS, "at most {MAX_RHS} right-hand sides");
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut self.solve_scratch),
        );
    }

    /// Solves `A x = rhs` in place approximately: with `L` rounded to `f32`
    /// and the solve done in `f32`, a relative error of about
    /// `κ(A) · 6e-8`.
    ///
    /// For the modified-Newton iterations of a time step, whose factor is
    /// already up to ~100 steps old (contraction ≈ 3e-3 per iteration on
    /// the spleen): the rounding is far below that staleness, and the
    /// convergence test uses the `f64` residual, so the answer is as
    /// accurate as before. Measured on the default spleen
    /// (`examples/engine_figures`): Newton iterations per step 1.17 → 1.15,
    /// solve time 0.53–0.75 → 0.36–0.39 ms per step.
    ///
    /// At most [`MAX_RHS`] columns, solved together (one pass over `L` for
    /// all of them).
    pub fn solve_in_place_single(&mut self, mut rhs: MatMut<'_, f64>) {
        debug_assert!(self.valid, "solve with no valid factor");
        let cols = rhs.ncols();
        assert!(cols <= MAX_RHS, "at most {MAX_RHS} right-hand sides");
        for j in 0..cols {
            for i in 0..rhs.nrows() {
                self.rhs_single[(i, j)] = rhs[(i, j)] as f32;
            }
        }
        LltRef::new(&self.symbolic, &self.single).solve_in_place_with_conj(
            Conj::No,
            self.rhs_single.as_mut().subcols_mut(0, cols),
            Par::Seq,
            MemStack::new(&mut self.solve_scratch),
        );
        for j in 0..cols {
            for i in 0..rhs.nrows() {
                rhs[(i, j)] = f64::from(self.rhs_single[(i, j)]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 1-D Laplacian plus a shift (lower triangle), and its dense product.
    fn laplacian(n: usize, shift: f64) -> (SymbolicSparseColMat<usize>, Vec<f64>) {
        let mut col_ptr = vec![0];
        let mut rows = vec![];
        let mut vals = vec![];
        for c in 0..n {
            rows.push(c);
            vals.push(2.0 + shift);
            if c + 1 < n {
                rows.push(c + 1);
                vals.push(-1.0);
            }
            col_ptr.push(rows.len());
        }
        (SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows), vals)
    }

    fn apply(n: usize, shift: f64, x: &[f64]) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let left = if i > 0 { x[i - 1] } else { 0.0 };
                let right = if i + 1 < n { x[i + 1] } else { 0.0 };
                (2.0 + shift) * x[i] - left - right
            })
            .collect()
    }

    #[test]
    fn every_kind_solves_the_system() {
        let n = 200;
        let (pattern, vals) = laplacian(n, 0.01);
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        for kind in [FactorKind::Auto, FactorKind::Simplicial, FactorKind::Supernodal] {
            let mut f = Factor::new(&pattern, kind).unwrap();
            match kind {
                FactorKind::Simplicial => assert!(!f.is_supernodal()),
                FactorKind::Supernodal => assert!(f.is_supernodal()),
                FactorKind::Auto => {}
            }
            assert!(f.factorise(&pattern, &vals));
            // Twice: the buffers are reused.
            for _ in 0..2 {
                let mut x = Mat::from_fn(n, 1, |i, _| rhs[i]);
                f.solve_in_place(x.as_mut());
                let xs: Vec<f64> = (0..n).map(|i| x[(i, 0)]).collect();
                let back = apply(n, 0.01, &xs);
                let err = back.iter().zip(&rhs).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                assert!(err < 1e-10, "{kind:?}: residual {err}");
            }
        }
    }

    #[test]
    fn the_single_precision_solve_is_accurate_to_its_rounding() {
        let n = 200;
        let (pattern, vals) = laplacian(n, 0.01);
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut f = Factor::new(&pattern, FactorKind::Auto).unwrap();
        assert!(f.factorise(&pattern, &vals));
        let mut exact = Mat::from_fn(n, 1, |i, _| rhs[i]);
        f.solve_in_place(exact.as_mut());
        let mut single = Mat::from_fn(n, 1, |i, _| rhs[i]);
        f.solve_in_place_single(single.as_mut());
        let scale = (0..n).map(|i| exact[(i, 0)].abs()).fold(0.0, f64::max);
        let err = (0..n).map(|i| (exact[(i, 0)] - single[(i, 0)]).abs()).fold(0.0, f64::max) / scale;
        // κ ≈ 400 here: a few times κ · 6e-8, and not exact (it is f32).
        assert!(err < 1e-4 && err > 0.0, "relative error {err:e}");
    }

    #[test]
    fn an_indefinite_matrix_is_refused() {
        let (pattern, vals) = laplacian(50, -2.5);
        let mut f = Factor::new(&pattern, FactorKind::Auto).unwrap();
        assert!(!f.factorise(&pattern, &vals));
        assert!(!f.is_valid());
        let (_, good) = laplacian(50, 0.1);
        assert!(f.factorise(&pattern, &good));
    }
}
