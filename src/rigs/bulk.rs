//! Bulk indentation on the engine: a rigid sphere pressed, frictionless and
//! quasi-statically, into a cylindrical specimen of thickness `h` and
//! radius `L` with a bonded or sliding base, meshed with the axisymmetric
//! mean-dilatation rings of [`crate::engine::interior::ring`] and solved by
//! the engine's Newton ([`TissueSystem::equilibrate`]). It is the large-strain
//! reference for the small-strain bulk models of [`crate::mechanics::bulk`]
//! (Hertz with the Dimitriadis et al. 2002 thickness correction): the
//! comparison at d/R = 0.3 and 0.6 and the large-deformation table
//! [`crate::mechanics::bulk::large`] come from here.
//!
//! The mesh is a tensor grid in (r, z), uniform with spacing `fine` under
//! the contact and growing geometrically beyond it. The axis nodes and the
//! out-of-plane coordinate are held by stiff springs ([`Rollers`]); the
//! base nodes are fixed (bonded) or held in z (sliding). Contact is a
//! node-to-sphere pressure penalty on the top surface ([`SphereContact`]):
//! each surface node carries its ring's tributary area `A_i` and
//! energy `½ k A_i g²` when its gap `g = |x − c| − R` is negative, with `k`
//! so large that the penetration is a few 1e-4 of the element size. The
//! force is the penalty's resultant on the sphere; the base reaction is
//! reported beside it as an equilibrium check.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use crate::engine::interior::ring::RingInterior;
use crate::engine::interior::Demiray3d;
use crate::engine::solver::{EngineError, ForceField, HessianSink, NewtonOptions, TissueSystem, V3};
use crate::mechanics::bulk::Base;

/// Largest number of elements in the uniform region under the contact
/// (a 300 × 300 grid; 64 per radius over 1.3 R is 83 × 83).
pub const MAX_FINE_ELEMENTS: usize = 90_000;

/// The rig's geometry, law and mesh. Lengths in mm.
#[derive(Debug, Clone, Copy)]
pub struct BulkRigOptions {
    /// Sphere radius `R`.
    pub radius_mm: f64,
    /// Specimen thickness `h`.
    pub thickness_mm: f64,
    /// Specimen radius `L` (its side is free).
    pub width_mm: f64,
    pub base: Base,
    pub law: Demiray3d,
    /// Element size under the contact.
    pub fine_mm: f64,
    /// Extent of the uniform region, in r and in depth.
    pub fine_extent_mm: f64,
    /// Ratio of successive element sizes beyond it.
    pub growth: f64,
}

impl BulkRigOptions {
    /// A neo-Hookean (γ = 0), nearly incompressible (κ = 1000 μ) specimen
    /// with shear modulus `mu` (N/mm²), a mesh with `per_radius` elements
    /// per sphere radius under the contact out to 1.3 R, growing by 1.12
    /// beyond, and a specimen radius of five thicknesses (at least 20 R).
    pub fn sphere(
        radius_mm: f64,
        thickness_mm: f64,
        base: Base,
        mu: f64,
        per_radius: usize,
    ) -> Result<Self, EngineError> {
        let law = Demiray3d::new(mu, 0.0, 1000.0 * mu)?;
        Ok(Self {
            radius_mm,
            thickness_mm,
            width_mm: (5.0 * thickness_mm).max(20.0 * radius_mm),
            base,
            law,
            fine_mm: radius_mm / per_radius.max(1) as f64,
            fine_extent_mm: (1.3 * radius_mm).min(thickness_mm),
            growth: 1.12,
        })
    }

    fn check(&self) -> Result<(), EngineError> {
        let positive = [
            ("sphere radius", self.radius_mm),
            ("specimen thickness", self.thickness_mm),
            ("specimen radius", self.width_mm),
            ("element size", self.fine_mm),
            ("fine extent", self.fine_extent_mm),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(EngineError::Invalid(format!("bulk rig: {name} must be positive and finite, got {v}")));
            }
        }
        if !(self.growth >= 1.0 && self.growth <= 2.0) {
            return Err(EngineError::Invalid(format!("bulk rig: growth must be in [1, 2], got {}", self.growth)));
        }
        // The uniform region alone bounds the mesh (the graded part adds a
        // logarithmic number of rows).
        let fine = (self.fine_extent_mm.min(self.thickness_mm) / self.fine_mm).powi(2);
        if fine > MAX_FINE_ELEMENTS as f64 {
            return Err(EngineError::Invalid(format!(
                "bulk rig: element size {} mm over {} mm gives {fine:.0} elements under the contact, more than {MAX_FINE_ELEMENTS}",
                self.fine_mm, self.fine_extent_mm
            )));
        }
        Ok(())
    }
}

/// Node coordinates from 0 to `total`: spacing `fine` up to `extent`, then
/// growing by `growth`, the last ones stretched to end at `total`.
pub fn graded(fine: f64, extent: f64, total: f64, growth: f64) -> Vec<f64> {
    let extent = extent.min(total);
    let n_fine = (extent / fine).round().max(1.0) as usize;
    let mut x: Vec<f64> = (0..=n_fine).map(|i| extent * i as f64 / n_fine as f64).collect();
    let mut h = extent / n_fine as f64;
    let mut graded = vec![];
    let mut at = extent;
    while at < total - 1e-12 * total {
        h *= growth;
        at += h;
        graded.push(at);
    }
    if let Some(&last) = graded.last() {
        // Stretch the graded part so that it ends at `total` exactly.
        let s = (total - extent) / (last - extent);
        x.extend(graded.iter().map(|g| extent + (g - extent) * s));
    }
    x
}

/// Stiff springs on single coordinates: `½ k (x_{n,i} − v)²`.
pub struct Rollers {
    pub held: Vec<(usize, usize, f64)>,
    pub stiffness: f64,
}

impl ForceField for Rollers {
    fn stencils(&self) -> Vec<Vec<usize>> {
        vec![]
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(self.held.iter().map(|&(n, i, v)| 0.5 * self.stiffness * (x[n][i] - v).powi(2)).sum())
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], mut hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let mut e = 0.0;
        for &(n, i, v) in &self.held {
            let u = x[n][i] - v;
            e += 0.5 * self.stiffness * u * u;
            grad[n][i] += self.stiffness * u;
            if let Some(h) = hess.as_deref_mut() {
                let mut b = [[0.0; 3]; 3];
                b[i][i] = self.stiffness;
                h.add_block(n, n, &b);
            }
        }
        Ok(e)
    }
}

/// The frictionless rigid sphere: a pressure penalty on the surface nodes.
pub struct SphereContact {
    /// Surface nodes and their tributary ring areas (mm²).
    pub nodes: Vec<(usize, f64)>,
    pub radius: f64,
    /// Pressure per unit penetration (N/mm³).
    pub stiffness: f64,
    /// Indentation depth, as `f64` bits (the field is shared with the solver).
    depth: AtomicU64,
}

impl SphereContact {
    pub fn set_depth(&self, d: f64) {
        self.depth.store(d.to_bits(), Ordering::Relaxed);
    }
    pub fn depth(&self) -> f64 {
        f64::from_bits(self.depth.load(Ordering::Relaxed))
    }
    /// Sphere centre in (r, z): the specimen's top is at z = 0.
    fn centre(&self) -> [f64; 2] {
        [0.0, self.radius - self.depth()]
    }
    /// Gap, unit normal (from the centre) and distance of a node.
    fn gap(&self, p: V3) -> (f64, [f64; 2], f64) {
        let c = self.centre();
        let (dr, dz) = (p[0] - c[0], p[1] - c[1]);
        let dist = dr.hypot(dz).max(1e-300);
        (dist - self.radius, [dr / dist, dz / dist], dist)
    }
    /// The force the sphere exerts on the specimen, downward positive (N),
    /// and the radius of the outermost node in contact (mm).
    pub fn force_and_contact_radius(&self, x: &[V3]) -> (f64, f64) {
        let mut force = 0.0;
        let mut a: f64 = 0.0;
        for &(n, area) in &self.nodes {
            let (g, nrm, _) = self.gap(x[n]);
            if g < 0.0 {
                force += self.stiffness * area * (-g) * (-nrm[1]);
                a = a.max(x[n][0]);
            }
        }
        (force, a)
    }
}

impl ForceField for SphereContact {
    fn stencils(&self) -> Vec<Vec<usize>> {
        vec![]
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(self
            .nodes
            .iter()
            .map(|&(n, area)| {
                let g = self.gap(x[n]).0.min(0.0);
                0.5 * self.stiffness * area * g * g
            })
            .sum())
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], mut hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let mut e = 0.0;
        for &(n, area) in &self.nodes {
            let (g, nrm, dist) = self.gap(x[n]);
            if g >= 0.0 {
                continue;
            }
            let k = self.stiffness * area;
            e += 0.5 * k * g * g;
            grad[n][0] += k * g * nrm[0];
            grad[n][1] += k * g * nrm[1];
            if let Some(h) = hess.as_deref_mut() {
                // k (n nᵀ + g/dist (I − n nᵀ)).
                let s = g / dist;
                let mut b = [[0.0; 3]; 3];
                for i in 0..2 {
                    for j in 0..2 {
                        let id = if i == j { 1.0 } else { 0.0 };
                        b[i][j] = k * (nrm[i] * nrm[j] + s * (id - nrm[i] * nrm[j]));
                    }
                }
                h.add_block(n, n, &b);
            }
        }
        Ok(e)
    }
}

/// One quasi-static state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BulkPoint {
    pub depth_mm: f64,
    /// Force on the sphere (N).
    pub force_n: f64,
    /// Vertical reaction of the base (N); equals `force_n` at equilibrium
    /// for a bonded base (a sliding base's springs carry it instead).
    pub base_reaction_n: f64,
    /// Radius of the outermost surface node in contact (mm).
    pub contact_radius_mm: f64,
    pub newton_iterations: usize,
}

/// The meshed rig and its current state.
pub struct BulkIndentation {
    pub options: BulkRigOptions,
    /// Reference positions `[R, Z, 0]`.
    pub reference: Vec<V3>,
    pub n_elements: usize,
    x: Vec<V3>,
    fixed: Vec<bool>,
    contact: Arc<SphereContact>,
    system: TissueSystem<'static>,
    /// The depth and positions of the state before the current one, for
    /// the predictor.
    last: Option<(f64, Vec<V3>)>,
}

impl BulkIndentation {
    pub fn new(options: BulkRigOptions) -> Result<Self, EngineError> {
        options.check()?;
        let o = &options;
        let rs = graded(o.fine_mm, o.fine_extent_mm, o.width_mm, o.growth);
        let ts = graded(o.fine_mm, o.fine_extent_mm, o.thickness_mm, o.growth);
        // z from the base (−h) up to the top (0).
        let zs: Vec<f64> = ts.iter().rev().map(|t| -t).collect();
        let (nr, nz) = (rs.len(), zs.len());
        let id = |i: usize, j: usize| j * nr + i;
        let mut reference = Vec::with_capacity(nr * nz);
        for &z in &zs {
            for &r in &rs {
                reference.push([r, z, 0.0]);
            }
        }
        let mut quads = vec![];
        for j in 0..nz - 1 {
            for i in 0..nr - 1 {
                quads.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let plane: Vec<[f64; 2]> = reference.iter().map(|p| [p[0], p[1]]).collect();
        let rings = RingInterior::new(o.law, &plane, &quads)?;
        let n = reference.len();
        let mut fixed = vec![false; n];
        let mut held = vec![];
        for (node, p) in reference.iter().enumerate() {
            held.push((node, 2, 0.0));
            if p[0] == 0.0 {
                held.push((node, 0, 0.0));
            }
        }
        for i in 0..nr {
            match o.base {
                Base::Bonded => fixed[id(i, 0)] = true,
                Base::Sliding => held.push((id(i, 0), 1, zs[0])),
            }
        }
        let mu = o.law.mu();
        let rollers = Rollers { held, stiffness: 1e4 * mu * o.radius_mm };
        // Tributary ring areas of the top nodes: 2π ∫ N_i R dR per edge.
        let top = nz - 1;
        let mut area = vec![0.0; nr];
        for i in 0..nr - 1 {
            let (r1, r2) = (rs[i], rs[i + 1]);
            let l = r2 - r1;
            area[i] += 2.0 * std::f64::consts::PI * l * (2.0 * r1 + r2) / 6.0;
            area[i + 1] += 2.0 * std::f64::consts::PI * l * (r1 + 2.0 * r2) / 6.0;
        }
        let reach = 1.5 * o.radius_mm;
        let contact_nodes: Vec<(usize, f64)> =
            (0..nr).filter(|&i| rs[i] <= reach).map(|i| (id(i, top), area[i])).collect();
        let contact = Arc::new(SphereContact {
            nodes: contact_nodes,
            radius: o.radius_mm,
            stiffness: 1e4 * mu / o.fine_mm,
            depth: AtomicU64::new(0f64.to_bits()),
        });
        let fields: Vec<Box<dyn ForceField>> = vec![Box::new(rings), Box::new(rollers), Box::new(contact.clone())];
        let system = TissueSystem::new(&fixed, fields)?;
        Ok(Self {
            options,
            x: reference.clone(),
            reference,
            n_elements: quads.len(),
            fixed,
            contact,
            system,
            last: None,
        })
    }

    /// Number of free unknowns.
    pub fn n_dofs(&self) -> usize {
        self.system.n_free_dofs()
    }

    /// Current node positions.
    pub fn positions(&self) -> &[V3] {
        &self.x
    }

    /// The starting guess at depth `to`: the last two states extrapolated
    /// linearly in depth (a first step from rest starts at rest).
    fn predict(&mut self, to: f64) {
        let now = self.contact.depth();
        if let Some((before, x0)) = &self.last {
            let s = (to - now) / (now - before).max(1e-300);
            for (x, p) in self.x.iter_mut().zip(x0) {
                for i in 0..2 {
                    x[i] += s * (x[i] - p[i]);
                }
            }
        }
    }

    /// Presses to each of `depths` (ascending, mm) in steps of at most
    /// `max_step_mm`, halving a step whose Newton solve fails, and reports
    /// the state at each requested depth.
    pub fn indent(&mut self, depths: &[f64], max_step_mm: f64) -> Result<Vec<BulkPoint>, EngineError> {
        if !(max_step_mm > 0.0 && max_step_mm.is_finite()) {
            return Err(EngineError::Invalid(format!("bulk rig: step must be positive, got {max_step_mm}")));
        }
        let mu = self.options.law.mu();
        let r = self.options.radius_mm;
        // Nodal imbalance allowed: 1e-7 of μR² plus 1e-5 of the force
        // carried. The contact's active set (a node at the edge of the
        // contact going in and out) can stall Newton near 1e-6 of the force;
        // the force, a sum over a few dozen contact nodes, is then still
        // exact to better than 1e-3, and the base reaction checks it.
        let tolerance = |force: f64| 1e-7 * mu * r * r + 1e-5 * force.abs();
        let mut out = vec![];
        for &target in depths {
            if !(target.is_finite() && target >= self.contact.depth()) {
                return Err(EngineError::Invalid(format!(
                    "bulk rig: depths must be finite and ascending, got {target} after {}",
                    self.contact.depth()
                )));
            }
            let mut iterations = 0;
            let mut step = max_step_mm;
            while self.contact.depth() < target {
                let from = self.contact.depth();
                let to = (from + step).min(target);
                let saved = self.x.clone();
                let force = self.contact.force_and_contact_radius(&saved).0;
                self.predict(to);
                self.contact.set_depth(to);
                let opts = NewtonOptions { force_tol: tolerance(force), max_iterations: 80 };
                match self.system.equilibrate(&mut self.x, opts) {
                    Ok(report) => {
                        iterations += report.iterations;
                        self.last = Some((from, saved));
                    }
                    Err(e) => {
                        self.x = saved;
                        self.contact.set_depth(from);
                        step *= 0.5;
                        if step < max_step_mm / 64.0 {
                            return Err(e);
                        }
                    }
                }
            }
            let (force, a) = self.contact.force_and_contact_radius(&self.x);
            let mut grad = vec![[0.0; 3]; self.x.len()];
            self.system.energy_and_forces(&self.x, &mut grad)?;
            let base: f64 = self.fixed.iter().zip(&grad).filter(|(f, _)| **f).map(|(_, g)| g[1]).sum();
            out.push(BulkPoint {
                depth_mm: target,
                force_n: force,
                base_reaction_n: base,
                contact_radius_mm: a,
                newton_iterations: iterations,
            });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn graded_coordinates_are_uniform_then_grow_and_end_at_the_total() {
        let x = graded(0.1, 1.0, 5.0, 1.2);
        assert!((x[10] - 1.0).abs() < 1e-12 && (x[1] - 0.1).abs() < 1e-12);
        assert!((x.last().unwrap() - 5.0).abs() < 1e-12);
        for w in x.windows(3).skip(10) {
            assert!(w[2] - w[1] > w[1] - w[0] - 1e-12, "{w:?}");
        }
    }

    #[test]
    fn the_contact_field_matches_finite_differences() {
        let c = SphereContact {
            nodes: vec![(0, 0.3)],
            radius: 1.0,
            stiffness: 2.0,
            depth: AtomicU64::new(0.2f64.to_bits()),
        };
        let x = vec![[0.3, -0.05, 0.0]];
        let mut g = vec![[0.0; 3]];
        c.accumulate(&x, &mut g, None).unwrap();
        let h = 1e-7;
        for i in 0..2 {
            let (mut p, mut m) = (x.clone(), x.clone());
            p[0][i] += h;
            m[0][i] -= h;
            let fd = (c.energy(&p).unwrap() - c.energy(&m).unwrap()) / (2.0 * h);
            assert!((fd - g[0][i]).abs() < 1e-7, "{fd} vs {}", g[0][i]);
        }
        // The force on the sphere is dE/dd.
        let e = |d: f64| {
            c.set_depth(d);
            c.energy(&x).unwrap()
        };
        let fd = (e(0.2 + h) - e(0.2 - h)) / (2.0 * h);
        c.set_depth(0.2);
        assert!((fd - c.force_and_contact_radius(&x).0).abs() < 1e-7, "{fd}");
    }

    #[test]
    fn bad_options_are_refused() {
        let mut o = BulkRigOptions::sphere(1.0, 5.0, Base::Bonded, 1e-3, 8).unwrap();
        o.growth = 3.0;
        assert!(BulkIndentation::new(o).is_err());
        let mut o = BulkRigOptions::sphere(1.0, 5.0, Base::Bonded, 1e-3, 8).unwrap();
        o.thickness_mm = f64::NAN;
        let err = BulkIndentation::new(o).err().expect("refused");
        assert!(err.to_string().contains("thickness"), "{err}");
    }
}
