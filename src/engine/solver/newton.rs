//! The Newton iteration: its options and report, quasi-static
//! equilibrium, the backward-Euler step, line search and timings.

use super::*;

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
/// solves since [`TissueSystem::new`] or [`TissueSystem::reset_timings`]): for the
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
    /// Low-rank corrections of reused factors for changed contact stencils
    /// (`A⁻¹ E` solves, the small dense system, applying it).
    pub low_rank: std::time::Duration,
    /// Direction solves with a correction, and the sum of their ranks.
    pub corrected_solves: usize,
    pub correction_rank: usize,
}

impl<'f> TissueSystem<'f> {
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
        let Work { values, shifted, grad, x0, diag, cached, refactorisations, timings, dir, low_rank } = work;
        // The correction for contact stencils that changed since the factorisation.
        let mut low_rank = low_rank.as_mut().filter(|_| self.low_rank_correction && inertia.is_some());
        let clock = std::time::Instant::now;
        let dir = dir.get_or_insert_with(|| Mat::zeros(self.n_dof, 1));
        let mut residual = f64::INFINITY;
        let mut previous_residual = f64::INFINITY;
        // Potential at `x` when `grad` already holds its gradient (the line
        // search evaluated both at the accepted point).
        let mut evaluated: Option<f64> = None;
        // Whether the factor made in this iteration serves the next ones too.
        let mut reuse_fresh = false;
        // Contraction failures put down to a changed contact set.
        const MAX_EXCUSED: usize = 2;
        let mut excused = 0;
        let mut it = 0;
        while it <= opts.max_iterations {
            let started = clock();
            let phi = match (use_cached, evaluated.take()) {
                (true, Some(phi)) => phi,
                (true, None) => {
                    timings.evaluations += 1;
                    let phi =
                        self.assemble_gradient(x, grad, inertia, low_rank.as_deref_mut().map(|l| &mut l.current))?;
                    timings.evaluate += started.elapsed();
                    phi
                }
                (false, _) => {
                    let record = low_rank.as_deref_mut().map(|l| &mut l.assembled);
                    let phi = self.assemble(x, values, grad, diag, inertia, record)?;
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
            // A stale matrix that no longer contracts the residual fast is
            // replaced; unless contact points came or went in the last
            // iteration (twice at most a solve): the residual then grew from
            // the new contact set, which the correction below takes in.
            if use_cached && residual > 0.5 * previous_residual {
                let moved = low_rank.as_deref_mut().is_some_and(|l| l.contact_moved());
                if !(moved && excused < MAX_EXCUSED) {
                    use_cached = false;
                    continue;
                }
                excused += 1;
            }
            // Contact stencils that changed since the factorisation enter the
            // reused factor as a low-rank correction (a large change refactorises).
            if let (true, Some(l)) = (use_cached, low_rank.as_deref_mut()) {
                let started = clock();
                let ok = l.prepare(&self.dof, self.factor.as_mut().expect("cached factor"), true);
                timings.low_rank += started.elapsed();
                if !ok {
                    use_cached = false;
                    continue;
                }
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
                if let Some(l) = low_rank.as_deref_mut() {
                    l.factorised(self.n_dof);
                }
                // A time step goes on with the fresh factor (modified Newton,
                // corrected for contact changes) rather than factorising at
                // every further iteration: it contracts at least as fast as a
                // reused one, and the contraction test still guards it.
                reuse_fresh = self.reuse_factorisation && key.is_some() && low_rank.is_some();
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
            if let (true, Some(l)) = (use_cached, low_rank.as_deref_mut()) {
                if l.rank() > 0 {
                    let started = clock();
                    l.correct(dir.as_mut(), &self.dof);
                    timings.low_rank += started.elapsed();
                    timings.corrected_solves += 1;
                    timings.correction_rank += l.rank();
                }
            }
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
                    let trial = if use_cached {
                        self.assemble_gradient(x, grad, inertia, low_rank.as_deref_mut().map(|l| &mut l.current))
                    } else {
                        self.potential(x, inertia)
                    };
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
            if std::mem::take(&mut reuse_fresh) {
                use_cached = true;
            }
            it += 1;
        }
        Err(EngineError::NoConvergence { iterations: opts.max_iterations, residual, tolerance: opts.force_tol })
    }

    /// Gradient of the (incremental) potential only, for modified-Newton
    /// iterations that reuse a factorisation; with `record`, the stencil
    /// Hessians of the low-rank fields at `x` are recorded there (for the
    /// factor's correction, [`super::low_rank`]).
    fn assemble_gradient(
        &self,
        x: &[V3],
        grad: &mut [V3],
        inertia: Option<&Inertia>,
        mut record: Option<&mut Vec<StencilTerm>>,
    ) -> Result<f64, EngineError> {
        grad.iter_mut().for_each(|g| *g = [0.0; 3]);
        if let Some(r) = record.as_deref_mut() {
            r.clear();
        }
        let mut e = 0.0;
        for (k, f) in self.fields.iter().enumerate() {
            match (record.as_deref_mut(), &self.low_rank_stencils[k]) {
                (Some(terms), Some(stencils)) => {
                    let mut sink = HessianSink {
                        dof: &self.dof,
                        col_ptr: &[],
                        row_idx: &[],
                        stencil_slots: &[],
                        values: &mut [],
                        scale: 1.0,
                        write: false,
                        record: Some(Recorder { field: k as u32, stencils, terms }),
                    };
                    e += f.accumulate(x, grad, Some(&mut sink))?;
                }
                _ => e += f.accumulate(x, grad, None)?,
            }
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

    /// Whether reused factors take the low-rank correction for contact
    /// stencils that changed since their factorisation ([`super::low_rank`];
    /// default on). Off, a changed contact set is left to the stale factor
    /// and the refactorisation test, as before the correction existed.
    pub fn set_low_rank_correction(&mut self, on: bool) {
        self.low_rank_correction = on;
    }

    /// Where the solves since [`TissueSystem::new`] (or the last
    /// [`TissueSystem::reset_timings`]) spent their time.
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
