//! Contact-aware reuse of the Newton factor: the stencils of contact-like
//! fields that entered or left contact since the last factorisation are
//! applied to the kept factor as an exact low-rank (capacitance-matrix)
//! correction, so a changing contact set does not force a refactorisation.
//!
//! A time step's modified Newton solves with the factor of `A`, the Hessian
//! of some earlier step (see [`super::TissueSystem::step`]). The fields
//! marked [`ForceField::low_rank`](super::ForceField::low_rank) (instrument
//! contact and friction) add Hessian terms `H_s` on a stencil `s` of at most
//! three nodes, non-zero only while the point is in contact; their stencils
//! are recorded at the assembly the factor is made from and at every
//! gradient evaluation. Where the two sets differ, the matrix solved with is
//! `H = A + E C Eᵀ`, with `E` the unit columns of the `k = 3m` dofs of the
//! `m` nodes the changed stencils touch and `C = Σ_entered H_s(x) −
//! Σ_left H_s(factor)` (dense, `k × k`, indefinite when points left). The
//! Sherman–Morrison–Woodbury identity in its push-through form, which needs
//! no `C⁻¹` (Hager 1989, "Updating the inverse of a matrix", SIAM Review
//! 31(2) 221–239, eq. (1.1) rearranged), gives
//! `H⁻¹ b = y − Z (I + C G)⁻¹ C y_E` with `y = A⁻¹ b`, `Z = A⁻¹ E` and
//! `G = Eᵀ Z`; this is the capacitance-matrix method James & Pai (1999,
//! "ArtDefo", SIGGRAPH '99, §4) use for the changing contact boundary
//! conditions of a real-time deformable model. `Z` is solved for a node the
//! first time one of its stencils changes and kept until the next
//! factorisation, so each step costs one ordinary solve plus a small dense
//! LU (partial pivoting: `I + C G` is not symmetric) and `n·k` multiply-adds.
//! Stencils that stay in contact keep their factorised (stale) blocks like
//! the elastic part does; the convergence test always uses the exact
//! gradient, so the converged answer does not depend on any of this. When
//! the changed stencils touch more than [`MAX_NODES`] nodes the system
//! refactorises instead; and a residual that did not halve is not blamed on
//! the factor when the contact set changed during the last iteration
//! ([`LowRank::contact_moved`]: the new points are corrected for next).

use crate::engine::factor::Factor;
use faer::{Mat, MatMut};

/// Most nodes one correction spans (its rank is at most three times this);
/// a larger change of the contact set is cheaper refactorised.
pub const MAX_NODES: usize = 24;

/// Most nodes in one low-rank stencil (a surface point inside a triangle).
pub const MAX_STENCIL_NODES: usize = 3;

/// Stencil terms in contact the buffers are made for (each point touching
/// an instrument has a contact and a friction term).
pub const TERMS: usize = 512;

const NONE: usize = usize::MAX;

/// The dense Hessian of one stencil of a low-rank field, as assembled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StencilTerm {
    /// (field, stencil): the order terms are recorded and compared in.
    key: (u32, u32),
    nodes: [usize; MAX_STENCIL_NODES],
    len: usize,
    /// Row-major `(3 len)²`.
    block: [f64; 9 * MAX_STENCIL_NODES * MAX_STENCIL_NODES],
}

impl StencilTerm {
    /// The term of stencil `key.1` of field `key.0` over `nodes`, with the
    /// row-major `(3 n)²` Hessian `block` times `scale`.
    pub fn new(key: (u32, u32), nodes: &[usize], block: &[f64], scale: f64) -> Self {
        let len = nodes.len();
        assert!(len <= MAX_STENCIL_NODES, "low-rank stencil of {len} nodes (at most {MAX_STENCIL_NODES})");
        assert_eq!(block.len(), 9 * len * len, "stencil Hessian size");
        let mut t = Self { key, nodes: [0; MAX_STENCIL_NODES], len, block: [0.0; 81] };
        t.nodes[..len].copy_from_slice(nodes);
        for (o, &v) in t.block.iter_mut().zip(block) {
            *o = scale * v;
        }
        t
    }

    fn nodes(&self) -> &[usize] {
        &self.nodes[..self.len]
    }
}

/// Where a sink records the stencils of one low-rank field.
pub struct Recorder<'s> {
    pub(super) field: u32,
    /// The field's stencils (node lists), in [`ForceField::stencils`](super::ForceField::stencils) order.
    pub(super) stencils: &'s [Vec<usize>],
    pub(super) terms: &'s mut Vec<StencilTerm>,
}

impl Recorder<'_> {
    pub(super) fn push(&mut self, stencil: usize, block: &[f64], scale: f64) {
        self.terms.push(StencilTerm::new((self.field, stencil as u32), &self.stencils[stencil], block, scale));
    }
}

/// The low-rank correction of a kept factor (see the module doc).
pub struct LowRank {
    /// Terms in the factor (recorded by the assembly it was made from).
    factored: Vec<StencilTerm>,
    /// Terms of the last full assembly: `factored` once it is factorised.
    pub(super) assembled: Vec<StencilTerm>,
    /// Terms at the current point (the last gradient evaluation).
    pub(super) current: Vec<StencilTerm>,
    /// Per node: the first of its three columns in `z`, or `NONE`.
    node_col: Vec<usize>,
    /// Nodes whose columns `z` holds.
    z_nodes: Vec<usize>,
    /// `A⁻¹ E` for the nodes of `z_nodes` (allocated at the first factorisation).
    z: Mat<f64>,
    /// Changed terms of the current correction: (in `current`?, index, sign).
    changes: Vec<(bool, usize, f64)>,
    /// Free nodes of the current correction, and each node's place there.
    nodes: Vec<usize>,
    local: Vec<usize>,
    /// Rank of the current correction (`3 × nodes.len()`).
    k: usize,
    /// `C`, `G` and the LU factors of `I + C G` (row-major, stride `k`).
    c: Vec<f64>,
    g: Vec<f64>,
    lu: Vec<f64>,
    perm: Vec<usize>,
    t: Vec<f64>,
    /// The stencils in contact at the last correction (or factorisation).
    last_keys: Vec<(u32, u32)>,
}

impl LowRank {
    /// Buffers for a system of `n_nodes` nodes (room for [`TERMS`] terms in
    /// contact; beyond, a term list grows once, then stays).
    pub fn new(n_nodes: usize) -> Self {
        let kk = 3 * MAX_NODES;
        Self {
            factored: Vec::with_capacity(TERMS),
            assembled: Vec::with_capacity(TERMS),
            current: Vec::with_capacity(TERMS),
            node_col: vec![NONE; n_nodes],
            z_nodes: Vec::with_capacity(MAX_NODES),
            z: Mat::zeros(0, 0),
            changes: Vec::with_capacity(2 * TERMS),
            nodes: Vec::with_capacity(MAX_NODES),
            local: vec![NONE; n_nodes],
            k: 0,
            c: vec![0.0; kk * kk],
            g: vec![0.0; kk * kk],
            lu: vec![0.0; kk * kk],
            perm: vec![0; kk],
            t: vec![0.0; kk],
            last_keys: Vec::with_capacity(TERMS),
        }
    }

    /// The last full assembly has been factorised (into a factor of
    /// `n_dof` rows): its terms are the factor's, and no `A⁻¹ E` is known.
    pub fn factorised(&mut self, n_dof: usize) {
        std::mem::swap(&mut self.factored, &mut self.assembled);
        sort_terms(&mut self.factored);
        for &n in &self.z_nodes {
            self.node_col[n] = NONE;
        }
        self.z_nodes.clear();
        self.k = 0;
        self.last_keys.clear();
        self.last_keys.extend(self.factored.iter().map(|t| t.key));
        if self.z.nrows() != n_dof {
            self.z = Mat::zeros(n_dof, 3 * MAX_NODES);
        }
    }

    /// Whether the stencils in contact now (the last gradient evaluation)
    /// differ from those at the last correction or factorisation: a point
    /// came or went during the last Newton iteration.
    pub fn contact_moved(&mut self) -> bool {
        sort_terms(&mut self.current);
        !self.current.iter().map(|t| t.key).eq(self.last_keys.iter().copied())
    }

    /// Rank of the correction the last [`LowRank::prepare`] made.
    pub fn rank(&self) -> usize {
        self.k
    }

    /// Makes the correction from the factor's terms to the current ones,
    /// solving `A⁻¹ E` with `factor` (in single precision if `single`) for
    /// nodes not yet solved for. `false` (and no correction) when the
    /// changed stencils span more than [`MAX_NODES`] nodes, or more than
    /// `z` holds since the factorisation: then refactorise.
    pub fn prepare(&mut self, dof: &[Option<usize>], factor: &mut Factor, single: bool) -> bool {
        sort_terms(&mut self.current);
        self.k = 0;
        self.changes.clear();
        let (f, c) = (&self.factored, &self.current);
        let (mut i, mut j) = (0, 0);
        while i < f.len() || j < c.len() {
            match (f.get(i), c.get(j)) {
                (Some(a), Some(b)) if a.key == b.key => {
                    // A stencil still in contact whose block moved away from the
                    // factor's (normal turned, friction went from stick to slip)
                    // is corrected too: by the difference of the two.
                    if block_changed(a, b) {
                        self.changes.push((false, i, -1.0));
                        self.changes.push((true, j, 1.0));
                    }
                    i += 1;
                    j += 1;
                }
                (Some(a), Some(b)) if a.key < b.key => {
                    self.changes.push((false, i, -1.0));
                    i += 1;
                }
                (Some(_), None) => {
                    self.changes.push((false, i, -1.0));
                    i += 1;
                }
                _ => {
                    self.changes.push((true, j, 1.0));
                    j += 1;
                }
            }
        }
        for &n in &self.nodes {
            self.local[n] = NONE;
        }
        self.nodes.clear();
        for &(in_current, idx, _) in &self.changes {
            let term = if in_current { &self.current[idx] } else { &self.factored[idx] };
            for &n in term.nodes() {
                if dof[n].is_some() && self.local[n] == NONE {
                    if self.nodes.len() == MAX_NODES {
                        return false;
                    }
                    self.local[n] = self.nodes.len();
                    self.nodes.push(n);
                }
            }
        }
        for &n in &self.nodes {
            if self.node_col[n] != NONE {
                continue;
            }
            if self.z_nodes.len() == MAX_NODES {
                return false;
            }
            let (col, d) = (3 * self.z_nodes.len(), dof[n].expect("free node"));
            let mut block = self.z.as_mut().subcols_mut(col, 3);
            block.fill(0.0);
            for i in 0..3 {
                block[(d + i, i)] = 1.0;
            }
            if single {
                factor.solve_in_place_single(block);
            } else {
                factor.solve_in_place(block);
            }
            self.node_col[n] = col;
            self.z_nodes.push(n);
        }
        self.last_keys.clear();
        self.last_keys.extend(self.current.iter().map(|t| t.key));
        let k = 3 * self.nodes.len();
        self.k = k;
        if k == 0 {
            return true;
        }
        let c = &mut self.c[..k * k];
        c.fill(0.0);
        for &(in_current, idx, sign) in &self.changes {
            let term = if in_current { &self.current[idx] } else { &self.factored[idx] };
            let m = 3 * term.len;
            for (a, &na) in term.nodes().iter().enumerate() {
                let la = self.local[na];
                if la == NONE {
                    continue;
                }
                for (b, &nb) in term.nodes().iter().enumerate() {
                    let lb = self.local[nb];
                    if lb == NONE {
                        continue;
                    }
                    for i in 0..3 {
                        for j in 0..3 {
                            c[(3 * la + i) * k + 3 * lb + j] += sign * term.block[(3 * a + i) * m + 3 * b + j];
                        }
                    }
                }
            }
        }
        let g = &mut self.g[..k * k];
        for (la, &na) in self.nodes.iter().enumerate() {
            let d = dof[na].expect("free node");
            for (lb, &nb) in self.nodes.iter().enumerate() {
                let col = self.node_col[nb];
                for i in 0..3 {
                    for j in 0..3 {
                        g[(3 * la + i) * k + 3 * lb + j] = self.z[(d + i, col + j)];
                    }
                }
            }
        }
        let lu = &mut self.lu[..k * k];
        for r in 0..k {
            for s in 0..k {
                let mut v = if r == s { 1.0 } else { 0.0 };
                for q in 0..k {
                    v += c[r * k + q] * g[q * k + s];
                }
                lu[r * k + s] = v;
            }
        }
        lu_factorise(lu, &mut self.perm[..k], k)
    }

    /// Turns `dir = A⁻¹ b` into `H⁻¹ b` for the correction [`LowRank::prepare`] made.
    pub fn correct(&mut self, mut dir: MatMut<'_, f64>, dof: &[Option<usize>]) {
        let k = self.k;
        if k == 0 {
            return;
        }
        let dof_of = |q: usize| dof[self.nodes[q / 3]].expect("free node") + q % 3;
        let t = &mut self.t[..k];
        for (r, tr) in t.iter_mut().enumerate() {
            *tr = (0..k).map(|q| self.c[r * k + q] * dir[(dof_of(q), 0)]).sum();
        }
        lu_solve(&self.lu[..k * k], &self.perm[..k], k, t);
        for (q, &s) in t.iter().enumerate() {
            let col = self.node_col[self.nodes[q / 3]] + q % 3;
            let z = self.z.col(col);
            for r in 0..dir.nrows() {
                dir[(r, 0)] -= z[r] * s;
            }
        }
    }
}

/// How far (max-norm, relative to the factor's block) a stencil's block may
/// move from the one in the factor before it is corrected.
pub const BLOCK_CHANGE: f64 = 0.05;

fn block_changed(factored: &StencilTerm, current: &StencilTerm) -> bool {
    let n = 9 * factored.len * factored.len;
    let (f, c) = (&factored.block[..n], &current.block[..n]);
    let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    f.iter().zip(c).any(|(a, b)| (a - b).abs() > BLOCK_CHANGE * scale)
}

/// Terms are recorded field by field, stencil by stencil (sorted already);
/// sorts only if a field recorded out of order.
fn sort_terms(terms: &mut [StencilTerm]) {
    if !terms.is_sorted_by_key(|t| t.key) {
        terms.sort_unstable_by_key(|t| t.key);
    }
}

/// In-place LU factorisation with partial pivoting of the row-major `k × k`
/// matrix `a` (`P a = L U`, unit `L` below the diagonal); `false` if it is
/// singular.
fn lu_factorise(a: &mut [f64], perm: &mut [usize], k: usize) -> bool {
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for col in 0..k {
        let pivot = (col..k).max_by(|&r, &s| a[r * k + col].abs().total_cmp(&a[s * k + col].abs())).unwrap_or(col);
        if a[pivot * k + col].abs() <= f64::MIN_POSITIVE || !a[pivot * k + col].is_finite() {
            return false;
        }
        if pivot != col {
            for j in 0..k {
                a.swap(pivot * k + j, col * k + j);
            }
            perm.swap(pivot, col);
        }
        let d = a[col * k + col];
        for r in col + 1..k {
            let f = a[r * k + col] / d;
            a[r * k + col] = f;
            if f != 0.0 {
                for j in col + 1..k {
                    a[r * k + j] -= f * a[col * k + j];
                }
            }
        }
    }
    true
}

/// Solves `a x = b` in place with the factors of [`lu_factorise`].
fn lu_solve(lu: &[f64], perm: &[usize], k: usize, b: &mut [f64]) {
    // Apply P: the row swaps, in order, as a permutation of b.
    let mut pb = [0.0; 3 * MAX_NODES];
    for (i, &p) in perm.iter().enumerate() {
        pb[i] = b[p];
    }
    for r in 0..k {
        let mut v = pb[r];
        for j in 0..r {
            v -= lu[r * k + j] * pb[j];
        }
        pb[r] = v;
    }
    for r in (0..k).rev() {
        let mut v = pb[r];
        for j in r + 1..k {
            v -= lu[r * k + j] * pb[j];
        }
        pb[r] = v / lu[r * k + r];
    }
    b.copy_from_slice(&pb[..k]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::factor::FactorKind;
    use faer::sparse::SymbolicSparseColMat;

    /// A small SPD sparse system: `n` nodes in a chain, 3 dofs each, node
    /// blocks `4 I + 0.3 (ones)`, neighbours coupled by `−I`.
    fn chain(n: usize) -> (SymbolicSparseColMat<usize>, Vec<f64>, Vec<f64>) {
        let nd = 3 * n;
        let mut dense = vec![0.0; nd * nd];
        for a in 0..n {
            for i in 0..3 {
                for j in 0..3 {
                    dense[(3 * a + i) * nd + 3 * a + j] = if i == j { 4.3 } else { 0.3 };
                }
                if a + 1 < n {
                    dense[(3 * a + 3 + i) * nd + 3 * a + i] = -1.0;
                    dense[(3 * a + i) * nd + 3 * a + 3 + i] = -1.0;
                }
            }
        }
        // Lower triangle of the whole block-tridiagonal pattern.
        let (mut col_ptr, mut rows, mut vals) = (vec![0], vec![], vec![]);
        for c in 0..nd {
            for r in c..nd {
                if r / 3 <= c / 3 + 1 {
                    rows.push(r);
                    vals.push(dense[r * nd + c]);
                }
            }
            col_ptr.push(rows.len());
        }
        (SymbolicSparseColMat::new_checked(nd, nd, col_ptr, None, rows), vals, dense)
    }

    /// A contact-like PSD stencil term on `nodes` with weights `w`: `k wₐ w_b n nᵀ`.
    fn point_term(key: u32, nodes: &[usize], w: &[f64], normal: [f64; 3], k: f64) -> StencilTerm {
        let m = 3 * nodes.len();
        let mut block = vec![0.0; m * m];
        for a in 0..nodes.len() {
            for b in 0..nodes.len() {
                for i in 0..3 {
                    for j in 0..3 {
                        block[(3 * a + i) * m + 3 * b + j] = k * w[a] * w[b] * normal[i] * normal[j];
                    }
                }
            }
        }
        StencilTerm::new((0, key), nodes, &block, 1.0)
    }

    fn add_term(dense: &mut [f64], nd: usize, dof: &[Option<usize>], t: &StencilTerm, sign: f64) {
        let m = 3 * t.len;
        for (a, &na) in t.nodes().iter().enumerate() {
            for (b, &nb) in t.nodes().iter().enumerate() {
                let (Some(da), Some(db)) = (dof[na], dof[nb]) else { continue };
                for i in 0..3 {
                    for j in 0..3 {
                        dense[(da + i) * nd + db + j] += sign * t.block[(3 * a + i) * m + 3 * b + j];
                    }
                }
            }
        }
    }

    /// Dense Cholesky solve (the independent reference).
    fn dense_solve(a: &[f64], n: usize, b: &[f64]) -> Vec<f64> {
        let mut l = vec![0.0; n * n];
        for j in 0..n {
            let mut d = a[j * n + j];
            for k in 0..j {
                d -= l[j * n + k] * l[j * n + k];
            }
            assert!(d > 0.0, "not positive definite");
            l[j * n + j] = d.sqrt();
            for i in j + 1..n {
                let mut v = a[i * n + j];
                for k in 0..j {
                    v -= l[i * n + k] * l[j * n + k];
                }
                l[i * n + j] = v / l[j * n + j];
            }
        }
        let mut y = b.to_vec();
        for i in 0..n {
            for k in 0..i {
                y[i] -= l[i * n + k] * y[k];
            }
            y[i] /= l[i * n + i];
        }
        for i in (0..n).rev() {
            for k in i + 1..n {
                y[i] -= l[k * n + i] * y[k];
            }
            y[i] /= l[i * n + i];
        }
        y
    }

    /// The factor holds `A` with points 0 and 1 in contact; now point 1 has
    /// left and points 2 (an edge point) and 3 (a triangle point touching a
    /// prescribed node) have entered. The corrected solve equals a direct
    /// factorisation of `A − H₁ + H₂ + H₃`.
    #[test]
    fn the_corrected_solve_equals_a_direct_factorisation_of_the_full_matrix() {
        let n = 12;
        let (pattern, mut lower, base) = chain(n);
        let mut dof: Vec<Option<usize>> = (0..n).map(|a| Some(3 * a)).collect();
        // Node 11 prescribed: its dofs are kept in the chain but never touched by terms.
        dof[11] = None;
        let nd = 3 * n;
        let t0 = point_term(0, &[2], &[1.0], [0.0, 0.0, 1.0], 50.0);
        let t1 = point_term(1, &[4, 5], &[0.5, 0.5], [0.6, 0.0, 0.8], 50.0);
        let t2 = point_term(2, &[7, 8], &[0.3, 0.7], [0.0, 0.6, 0.8], 50.0);
        let t3 = point_term(3, &[9, 10, 11], &[0.2, 0.3, 0.5], [0.48, 0.6, 0.64], 80.0);
        // The factorised matrix A = base + H0 + H1.
        let mut a = base.clone();
        add_term(&mut a, nd, &dof, &t0, 1.0);
        add_term(&mut a, nd, &dof, &t1, 1.0);
        let (col_ptr, rows) = (pattern.col_ptr(), pattern.row_idx());
        for c in 0..nd {
            for p in col_ptr[c]..col_ptr[c + 1] {
                lower[p] = a[rows[p] * nd + c];
            }
        }
        let mut factor = Factor::new(&pattern, FactorKind::Auto).unwrap();
        assert!(factor.factorise(&pattern, &lower));
        let mut lr = LowRank::new(n);
        lr.assembled.extend([t0, t1]);
        lr.factorised(nd);
        lr.current.extend([t0, t2, t3]);
        assert!(lr.prepare(&dof, &mut factor, false));
        // Nodes 4, 5, 7, 8, 9, 10 (11 is prescribed).
        assert_eq!(lr.rank(), 18);
        let b: Vec<f64> = (0..nd).map(|i| (0.7 * i as f64).sin()).collect();
        let mut dir = Mat::from_fn(nd, 1, |i, _| b[i]);
        factor.solve_in_place(dir.as_mut());
        lr.correct(dir.as_mut(), &dof);
        let mut h = a.clone();
        add_term(&mut h, nd, &dof, &t1, -1.0);
        add_term(&mut h, nd, &dof, &t2, 1.0);
        add_term(&mut h, nd, &dof, &t3, 1.0);
        let want = dense_solve(&h, nd, &b);
        let err = (0..nd).map(|i| (dir[(i, 0)] - want[i]).abs()).fold(0.0, f64::max);
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(err <= 1e-10 * scale, "corrected solve off by {err:e} (scale {scale})");
        // Without the correction the answer is visibly different (the test can fail).
        let mut plain = Mat::from_fn(nd, 1, |i, _| b[i]);
        factor.solve_in_place(plain.as_mut());
        let off = (0..nd).map(|i| (plain[(i, 0)] - want[i]).abs()).fold(0.0, f64::max);
        assert!(off > 1e-3 * scale, "the terms changed nothing: {off:e}");
        // Back to the factor's own terms: no correction at all.
        lr.current.clear();
        lr.current.extend([t0, t1]);
        assert!(lr.prepare(&dof, &mut factor, false));
        assert_eq!(lr.rank(), 0);
    }

    /// `contact_moved` compares the contact set with the last correction's
    /// (or the factor's), not with the factor's always.
    #[test]
    fn a_moved_contact_set_is_seen_against_the_last_correction() {
        let n = 6;
        let (pattern, lower, _) = chain(n);
        let dof: Vec<Option<usize>> = (0..n).map(|a| Some(3 * a)).collect();
        let mut factor = Factor::new(&pattern, FactorKind::Auto).unwrap();
        assert!(factor.factorise(&pattern, &lower));
        let t = |key: u32| point_term(key, &[key as usize], &[1.0], [0.0, 0.0, 1.0], 10.0);
        let mut lr = LowRank::new(n);
        lr.assembled.extend([t(0), t(1)]);
        lr.factorised(3 * n);
        lr.current.extend([t(0), t(1)]);
        assert!(!lr.contact_moved());
        lr.current.clear();
        lr.current.extend([t(0), t(2)]);
        assert!(lr.contact_moved());
        assert!(lr.prepare(&dof, &mut factor, false));
        assert_eq!(lr.rank(), 6);
        assert!(!lr.contact_moved(), "same set as the last correction");
    }

    #[test]
    fn too_many_changed_nodes_ask_for_a_refactorisation() {
        let n = MAX_NODES + 2;
        let (pattern, lower, _) = chain(n);
        let dof: Vec<Option<usize>> = (0..n).map(|a| Some(3 * a)).collect();
        let mut factor = Factor::new(&pattern, FactorKind::Auto).unwrap();
        assert!(factor.factorise(&pattern, &lower));
        let mut lr = LowRank::new(n);
        lr.factorised(3 * n);
        lr.current.extend((0..=MAX_NODES).map(|a| point_term(a as u32, &[a], &[1.0], [0.0, 0.0, 1.0], 10.0)));
        assert!(!lr.prepare(&dof, &mut factor, false));
        lr.current.truncate(MAX_NODES);
        assert!(lr.prepare(&dof, &mut factor, false));
        assert_eq!(lr.rank(), 3 * MAX_NODES);
    }

    #[test]
    fn the_small_lu_solves_with_pivoting() {
        // A zero leading entry needs a row swap.
        let mut a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let orig = a.clone();
        let mut perm = [0; 3];
        assert!(lu_factorise(&mut a, &mut perm, 3));
        let mut b = [1.0, 2.0, 3.0];
        lu_solve(&a, &perm, 3, &mut b);
        for r in 0..3 {
            let back: f64 = (0..3).map(|j| orig[r * 3 + j] * b[j]).sum();
            assert!((back - [1.0, 2.0, 3.0][r]).abs() < 1e-12);
        }
        let mut singular = vec![1.0, 2.0, 2.0, 4.0];
        assert!(!lu_factorise(&mut singular, &mut [0; 2], 2));
    }
}
